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


DOCUMENT_SUFFIXES = (".dae", ".zae")
INPUTS_HELP = ".dae or .zae files, or folders of them"


def _inputs(given: list[str]) -> list[Path]:
    """The input paths, a folder standing for the .dae/.zae files below it.

    An asset build points fxc at its asset folder; the files are taken in sorted path order
    (hidden folders skipped) so that output and diagnostics keep a stable order.
    """
    out: list[Path] = []
    for g in given:
        p = Path(g)
        if not p.is_dir():
            out.append(p)
            continue
        found = sorted(f for f in p.rglob("*") if f.suffix.lower() in DOCUMENT_SUFFIXES
                       and f.is_file() and not any(part.startswith(".") for part in
                                                   f.relative_to(p).parts))
        if not found:
            sys.stderr.write(f"fxc: error: {g}: a folder without .dae or .zae files\n")
            raise SystemExit(2)
        out += found
    return out


def _root(args: argparse.Namespace, inputs: list[Path]) -> Path:
    if args.root:
        root = Path(args.root)
        if not root.is_dir():
            sys.stderr.write(f"fxc: error: --root {args.root}: not a directory\n")
            raise SystemExit(2)
        return root.resolve()
    try:
        return default_root([Path(g) for g in args.inputs], Path.cwd())  # folders as given
    except ValueError as exc:
        sys.stderr.write(f"fxc: error: {exc}\n")
        raise SystemExit(2) from None


def cmd_inspect(args: argparse.Namespace) -> int:
    from .inspect_report import inspect_json, inspect_text
    from .pipeline import resolve_files

    inputs = _inputs(args.inputs)
    docs = resolve_files(inputs, _root(args, inputs))
    if args.json:
        sys.stdout.write(json.dumps(inspect_json(docs), indent=2) + "\n")
    else:
        sys.stdout.write(inspect_text(docs))
    return 1 if any(has_errors(d.diagnostics) for d in docs) else 0


def cmd_compile(args: argparse.Namespace) -> int:
    from .compile import compile_materials
    from .pipeline import resolve_files

    inputs = _inputs(args.inputs)
    docs = resolve_files(inputs, _root(args, inputs))
    items = [(d.source, d.collada_version, list(d.materials), list(d.diagnostics)) for d in docs]
    targets = args.target or list(TARGETS)
    _, diags = compile_materials(items, Path(args.output), targets)
    _report(diags, args.verbose)
    n = sum(len(d.materials) for d in docs)
    sys.stderr.write(f"fxc: {n} material(s) of {len(docs)} document(s) for "
                     f"{', '.join(targets)} -> {args.output}/manifest.json\n")
    return 1 if has_errors(diags) else 0


TARGETS = ("glsl", "gles2", "vulkan")
BACKENDS = ("gl", "osmesa", "gles2", "vulkan")  # fxc.render.BACKENDS, without importing it


def _report(diags, verbose: bool) -> None:
    for d in diags:
        if d.severity != "info" or verbose:
            sys.stderr.write(d.format() + "\n")


def _usage_error(message: str) -> int:
    sys.stderr.write(f"fxc preview: error: {message}\n")
    return 2


def cmd_preview(args: argparse.Namespace) -> int:
    from .preview import preview_documents, preview_single

    inputs = _inputs(args.inputs)
    if (args.output is None) == (args.out_dir is None):
        return _usage_error("give either -o OUT.png (one document) or --out-dir DIR (batch)")
    if args.size < 8 or args.size > 4096:
        return _usage_error("--size must be between 8 and 4096")
    root = _root(args, inputs)
    if args.output is not None:
        if len(inputs) != 1 or (args.backend and len(args.backend) > 1):
            return _usage_error("-o renders one document on one backend; use --out-dir")
        diags = preview_single(inputs[0], args.material, (args.backend or ["gl"])[0],
                               args.size, args.output, root=root)
        _report(diags, args.verbose)
        if not has_errors(diags):
            sys.stdout.write(f"{args.output}\n")
        return 1 if has_errors(diags) else 0
    if args.material is not None:
        return _usage_error("--material goes with -o; --out-dir renders every material")
    index, diags = preview_documents(inputs, root, args.backend or list(BACKENDS), args.size,
                                     args.out_dir)
    _report(diags, args.verbose)
    sys.stdout.write(f"{Path(args.out_dir) / 'index.json'} ({len(index)} previews)\n")
    return 1 if has_errors(diags) else 0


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
    ins.add_argument("inputs", nargs="+", metavar="FILE", help=INPUTS_HELP)
    ins.add_argument("--json", action="store_true", help="print one JSON object")
    ins.set_defaults(func=cmd_inspect)

    comp = sub.add_parser("compile", parents=[common],
                          help="generate and check shaders; write OUTDIR/manifest.json")
    comp.add_argument("inputs", nargs="+", metavar="INPUT", help=INPUTS_HELP)
    comp.add_argument("-o", "--output", required=True, metavar="OUTDIR")
    comp.add_argument("--target", action="append", choices=TARGETS,
                      help="a target to generate for (repeatable; default: all three)")
    comp.add_argument("-v", "--verbose", action="store_true", help="also print info diagnostics")
    comp.set_defaults(func=cmd_compile)

    prev = sub.add_parser(
        "preview", parents=[common],
        help="render materials on a reference sphere (Mesa llvmpipe / lavapipe)",
        description="One material, or a labelled contact sheet of all of a document's "
                    "materials (-o OUT.png); or every material of every input on each "
                    "backend, with DIR/index.json (--out-dir DIR).")
    prev.add_argument("inputs", nargs="+", metavar="INPUT", help=INPUTS_HELP)
    prev.add_argument("-o", "--output", metavar="OUT.png", help="one image (or contact sheet)")
    prev.add_argument("--out-dir", metavar="DIR", help="batch: images and index.json")
    prev.add_argument("--material", metavar="ID", help="with -o: just this material")
    prev.add_argument("--backend", action="append", choices=BACKENDS,
                      help="gl (EGL), osmesa, gles2 or vulkan (lavapipe); repeatable with "
                           "--out-dir (default: gl for -o, all four for --out-dir)")
    prev.add_argument("--size", type=int, default=256, help="tile size in pixels (256)")
    prev.add_argument("-v", "--verbose", action="store_true", help="also print info diagnostics")
    prev.set_defaults(func=cmd_preview)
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
