"""The command line: argument parsing and output formatting, nothing else.

Exit codes: 0 no errors, 1 an error diagnostic in some input (the rest still ran),
2 usage errors. No traceback reaches a user: an internal failure is reported as one
line naming the bug, with exit 3.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import __version__
from .diagnostics import has_errors
from .document import default_root


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse exits 2 on usage errors: keep that contract
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _root(args: argparse.Namespace, inputs: list[Path]) -> Path:
    if args.root:
        root = Path(args.root)
        if not root.is_dir():
            sys.stderr.write(f"fxc: error: --root {args.root}: not a directory\n")
            raise SystemExit(2)
        return root.resolve()
    return default_root(inputs, Path.cwd())


def cmd_inspect(args: argparse.Namespace) -> int:
    from .inspect_report import inspect_json, inspect_text
    from .pipeline import resolve_files

    inputs = [Path(p) for p in args.inputs]
    docs = resolve_files(inputs, _root(args, inputs))
    if args.json:
        sys.stdout.write(json.dumps(inspect_json(docs), indent=2) + "\n")
    else:
        sys.stdout.write(inspect_text(docs))
    return 1 if any(has_errors(d.diagnostics) for d in docs) else 0


def cmd_compile(args: argparse.Namespace) -> int:
    from .compile import compile_materials
    from .pipeline import resolve_files

    inputs = [Path(p) for p in args.inputs]
    docs = resolve_files(inputs, _root(args, inputs))
    items = [(d.source, d.collada_version, list(d.materials), list(d.diagnostics)) for d in docs]
    targets = args.target or list(TARGETS)
    _, diags = compile_materials(items, Path(args.output), targets)
    for d in diags:
        if d.severity != "info" or args.verbose:
            sys.stderr.write(d.format() + "\n")
    n = sum(len(d.materials) for d in docs)
    sys.stderr.write(f"fxc: {n} material(s) of {len(docs)} document(s) for "
                     f"{', '.join(targets)} -> {args.output}/manifest.json\n")
    return 1 if has_errors(diags) else 0


TARGETS = ("glsl", "gles2", "vulkan")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="fxc", description="COLLADA FX effects compiler")
    p.add_argument("--version", action="version", version=f"fxc {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    common = _Parser(add_help=False)
    common.add_argument("--root", metavar="DIR",
                        help="asset root: nothing outside it is read (default: the current "
                             "directory, or the input's folder when the input lies outside it)")

    ins = sub.add_parser("inspect", parents=[common],
                         help="show the resolved materials of COLLADA documents")
    ins.add_argument("inputs", nargs="+", metavar="FILE", help=".dae or .zae files")
    ins.add_argument("--json", action="store_true", help="print one JSON object")
    ins.set_defaults(func=cmd_inspect)

    comp = sub.add_parser("compile", parents=[common],
                          help="generate and check shaders; write OUTDIR/manifest.json")
    comp.add_argument("inputs", nargs="+", metavar="INPUT", help=".dae or .zae files")
    comp.add_argument("-o", "--output", required=True, metavar="OUTDIR")
    comp.add_argument("--target", action="append", choices=TARGETS,
                      help="a target to generate for (repeatable; default: all three)")
    comp.add_argument("-v", "--verbose", action="store_true", help="also print info diagnostics")
    comp.set_defaults(func=cmd_compile)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except SystemExit:
        raise
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:  # the last line of defence: a bug must not print a traceback
        sys.stderr.write(f"fxc: internal error ({type(exc).__name__}: {exc}); "
                         "please report it with the input file\n")
        return 3


if __name__ == "__main__":
    sys.exit(main())
