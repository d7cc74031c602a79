"""The command line: argument parsing and output formatting, nothing else.

Exit codes: 0 no errors, 1 an error diagnostic in some input (the rest still ran),
2 usage errors. No traceback reaches a user: an internal failure is reported as one
line naming the bug, with exit 3.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from . import __version__, limits, real_paths
from .diagnostics import has_errors, strict
from .inputs import asset_root, find_inputs

if TYPE_CHECKING:
    from .preview import Rendered


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse exits 2 on usage errors: keep that contract
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


INPUTS_HELP = ".dae or .zae files, or folders of them"


def _inputs(given: list[str], output: str | None = None,
            walked: list[str] | None = None) -> list[Path]:
    """fxc.inputs.find_inputs (`output`: the command's OUTDIR, not looked into; `walked`:
    the folders listed), a folder without documents being a usage error (exit 2)."""
    try:
        return find_inputs(given, skip=output, walked=walked)
    except ValueError as exc:
        sys.stderr.write(f"fxc: error: {exc}\n")
        raise SystemExit(2) from None


def _root(args: argparse.Namespace, inputs: list[Path]) -> Path:
    """fxc.inputs.asset_root of the inputs as given (folders too), or a usage error."""
    try:
        return asset_root(args.inputs, args.root)
    except ValueError as exc:
        sys.stderr.write(f"fxc: error: {exc}\n")
        raise SystemExit(2) from None


def cmd_inspect(args: argparse.Namespace) -> int:
    """Each document is read, reported and released in turn (bounded memory for a batch
    of any size); the JSON is written a document at a time, the same bytes as one
    json.dumps(inspect_json(docs), indent=2)."""
    from .document import Loader
    from .inspect_report import document_json, inspect_text
    from .pipeline import resolve_file

    inputs = _inputs(args.inputs)
    loader = Loader(_root(args, inputs))
    errors = False
    out = sys.stdout
    if args.json:
        out.write('{\n  "documents": [' if inputs else '{\n  "documents": []')
    for k, p in enumerate(inputs):
        d = resolve_file(loader, p)
        if args.strict:
            d = replace(d, diagnostics=tuple(strict(d.diagnostics)))
        errors = errors or has_errors(d.diagnostics)
        if args.json:
            text = json.dumps(document_json(d), indent=2).replace("\n", "\n    ")
            out.write(("," if k else "") + "\n    " + text)
        else:
            out.write(inspect_text([d]))
    if args.json:
        out.write("\n  ]\n}\n" if inputs else "\n}\n")
    return 1 if errors else 0


def cmd_compile(args: argparse.Namespace) -> int:
    from . import cache, glslang

    glslang.warm_up(args.target or TARGETS)  # first: it overlaps everything below
    from .compile import compile_materials, item_of
    from .document import Loader
    from .pipeline import resolve_file

    inputs = _inputs(args.inputs, args.output)
    loader = Loader(_root(args, inputs))  # what it found is what --depfile lists
    counted = [0]

    def items():  # resolved as compile_materials asks, released after: bounded memory
        for p in inputs:
            d = resolve_file(loader, p)
            counted[0] += len(d.materials)
            yield item_of(d)

    targets = args.target or list(TARGETS)
    glslang.set_workers(args.jobs)
    with cache.using(cache.dir_from_args(args)):  # fxc/cache.py: earlier runs' results
        _, diags = compile_materials(items(), Path(args.output), targets,
                                     keep_documents=False)
    manifest = Path(args.output) / "manifest.json"
    # a manifest fxc.compile could not write is FXC117 at its path; an old one is left there
    written = not any(d.code == "FXC117" and d.file == str(manifest) for d in diags)
    if args.depfile:  # fxc/depfile.py: for Ninja's deps = gcc, Make, Bazel
        from . import depfile

        try:
            depfile.write(Path(args.depfile), depfile.as_run(manifest), list(loader.found))
        except (depfile.DepfileError, OSError) as exc:
            diags.append(depfile.problem(args.depfile, exc))
        if written:  # an old manifest left there must not look newer than its inputs
            depfile.touch(manifest)
    if args.strict:  # after compiling: a lenient reading changes the report, not the output
        diags = strict(diags)
    _report(diags, args.verbose)
    sys.stderr.write(f"fxc: {counted[0]} material(s) of {len(inputs)} document(s) for "
                     f"{', '.join(targets)} -> {manifest}"
                     f"{'' if written else ' NOT written (FXC117)'}\n")
    return 1 if has_errors(diags) else 0


TARGETS = ("glsl", "gles2", "vulkan")


def _jobs(value: str) -> int:
    """-j N: a whole number of jobs, at least 1 (compile, build and lint parse it so)."""
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of jobs >= 1, not {value!r}")
    return n


BACKENDS = ("gl", "osmesa", "gles2", "vulkan")  # fxc.render.BACKENDS, without importing it


def _report(diags, verbose: bool) -> None:
    for d in diags:
        if d.severity != "info" or verbose:
            sys.stderr.write(d.format() + "\n")


def _usage_error(message: str) -> int:
    sys.stderr.write(f"fxc preview: error: {message}\n")
    return 2


class _PreviewProgress:
    """`fxc preview --out-dir`'s progress (`fxc.progress`): the documents reached of the
    inputs, the previews so far, drawn and unchanged, their rate, and the document."""

    def __init__(self, documents: int) -> None:
        from .progress import ProgressLine

        self.line = ProgressLine("fxc preview")
        self.documents, self.seen, self.source = documents, 0, None
        self.previews = self.drawn = self.reused = 0

    def __call__(self, r: Rendered) -> None:
        if r.source != self.source:
            self.source, self.seen = r.source, self.seen + 1
        self.previews += 1
        self.drawn += r.image is not None
        self.reused += r.reused
        if self.line.due():
            self.line.show(f"[{self.seen}/{self.documents}] {self.previews} previews "
                           f"({self.drawn} drawn, {self.reused} unchanged), "
                           f"{self.line.rate(self.previews):.1f}/s  {r.source}")


def cmd_preview(args: argparse.Namespace) -> int:
    from .preview import preview_batch, preview_single, size_problem

    walked: list[str] = []  # the folders listed: what --depfile adds
    inputs = _inputs(args.inputs, args.out_dir, walked)
    if (args.output is None) == (args.out_dir is None):
        return _usage_error("give either -o OUT.png (one document) or --out-dir DIR (batch)")
    if size_problem(args.size) is not None:
        return _usage_error(f"--{size_problem(args.size)}")
    root = _root(args, inputs)
    if args.output is not None:
        if len(inputs) != 1 or (args.backend and len(args.backend) > 1):
            return _usage_error("-o renders one document on one backend; use --out-dir")
        batch_only = [flag for flag, given in (("--depfile", args.depfile),
                                               ("--rerender", args.rerender),
                                               ("-j", args.jobs)) if given]
        if batch_only:
            return _usage_error(f"{', '.join(batch_only)}: with --out-dir only (-o draws "
                                "its one image every time)")
        diags = preview_single(inputs[0], args.material, (args.backend or ["gl"])[0],
                               args.size, args.output, root=root)
        _report(diags, args.verbose)
        if not has_errors(diags):
            sys.stdout.write(f"{args.output}\n")
        return 1 if has_errors(diags) else 0
    if args.material is not None:
        return _usage_error("--material goes with -o; --out-dir renders every material")
    whole = None
    if args.depfile is not None:
        from .build.build_depfile import BuildDepfile

        whole = BuildDepfile(Path(args.depfile), tuple(walked))
    progress = _PreviewProgress(len(inputs))
    try:
        batch = preview_batch(inputs, root, args.backend or list(BACKENDS), args.size,
                              args.out_dir, reuse=not args.rerender, workers=args.jobs,
                              progress=progress, depfile=whole)
    finally:
        progress.line.clear()
    diags = batch.diagnostics
    _report(diags, args.verbose)
    out = Path(args.out_dir)  # as preview_batch names it (`dir/` is `dir`)
    written = out / "index.json"
    if not any(d.code == "FXC220" and d.file in (str(written), str(out)) for d in diags):
        # else: not written, said
        sys.stdout.write(f"{written} ({len(batch.index)} previews: {batch.drawn} drawn, "
                         f"{batch.reused} unchanged)\n")
    return 1 if has_errors(diags) else 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="fxc", description="COLLADA FX effects compiler")
    p.add_argument("--version", action="version", version=f"fxc {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    common = _Parser(add_help=False)
    common.add_argument("--root", metavar="DIR",
                        help="asset root: nothing outside it is read (default: the current "
                             "directory, or the input's folder when the input lies outside it)")
    common.add_argument("--trust-links", action="store_true",
                        help="take a symbolic link below the asset root for its file, "
                             "wherever it points (a Bazel execroot or sandbox, made of "
                             "links to the source tree); paths are still checked against "
                             "the root as written")
    limits.add_arguments(common)

    lenient = _Parser(add_help=False)
    lenient.add_argument("--strict", action="store_true",
                         help="make lenient readings errors (a document written as an exporter "
                              "does, not as COLLADA says: decimal commas, Windows paths...); "
                              "exit 1 if one happened (docs/lenient-readings.md)")

    ins = sub.add_parser("inspect", parents=[common, lenient],
                         help="show the resolved materials of COLLADA documents")
    ins.add_argument("inputs", nargs="+", metavar="FILE", help=INPUTS_HELP)
    ins.add_argument("--json", action="store_true", help="print one JSON object")
    ins.set_defaults(func=cmd_inspect)

    comp = sub.add_parser("compile", parents=[common, lenient],
                          help="generate and check shaders; write OUTDIR/manifest.json")
    comp.add_argument("inputs", nargs="+", metavar="INPUT", help=INPUTS_HELP)
    comp.add_argument("-o", "--output", required=True, metavar="OUTDIR")
    from .build.cli import add_cache_options, add_target_option
    from .build.cli import add_parser as add_build

    add_target_option(comp, TARGETS, "a target to generate for (repeatable; default: all "
                                     "three)")
    comp.add_argument("-v", "--verbose", action="store_true", help="also print info diagnostics")
    comp.add_argument("-j", "--jobs", type=_jobs, metavar="N",
                      help="compile N shaders at once (default: the number of CPUs); the "
                           "output is the same for every N")
    comp.add_argument("--depfile", metavar="FILE",
                      help="also write a Make/Ninja depfile: every file the inputs read")
    add_cache_options(comp)
    comp.set_defaults(func=cmd_compile)
    add_build(sub, common, lenient, INPUTS_HELP, TARGETS)

    from .lint.cli import add_parser as add_lint  # light: the linter loads when it runs

    add_lint(sub, common, INPUTS_HELP, TARGETS)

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
    prev.add_argument("-j", "--jobs", type=_jobs, metavar="N",
                      help="with --out-dir: the most worker processes each backend draws "
                           "in at once (default: one per CPU, started as the frames need "
                           "them)")
    prev.add_argument("--depfile", metavar="FILE",
                      help="with --out-dir: also write a Make/Ninja depfile, DIR/index.json "
                           "depending on every file the documents read (includes, images) "
                           "and the folders listed")
    prev.add_argument("--rerender", action="store_true",
                      help="with --out-dir: draw every image again, even those the last "
                           "batch into DIR drew from the same shaders, values, images and "
                           "driver (by default those are left as they are)")
    prev.add_argument("-v", "--verbose", action="store_true", help="also print info diagnostics")
    prev.set_defaults(func=cmd_preview)

    work = sub.add_parser(
        "worker", help="a Bazel persistent worker: fxc commands read from stdin",
        description="With --persistent_worker: read Bazel WorkRequests (JSON) from stdin, "
                    "each an fxc command line, and answer each on stdout with its exit "
                    "status and output (docs/build.md). Else run the one command ARGS "
                    "(@FILE: its arguments a line each).")
    work.add_argument("--persistent_worker", action="store_true",
                      help="serve requests until stdin ends")
    work.add_argument("command_line", nargs=argparse.REMAINDER, metavar="ARGS")
    work.set_defaults(func=cmd_worker)
    return p


def cmd_worker(args: argparse.Namespace) -> int:
    from . import worker

    if args.persistent_worker:
        return worker.persistent()
    if not args.command_line:
        sys.stderr.write("fxc worker: error: give --persistent_worker, or a command line "
                         "(ARGS or @FILE)\n")
        return 2
    return worker.run_one(args.command_line)


# Collect young objects every 100,000 allocations, not every 700: a library's resolved
# materials and their manifest parts are many small objects that live for the whole run,
# and CPython's default thresholds traversed them again and again (measured on 10,000
# materials: 40% of `fxc compile` and of `fxc inspect`). Reference cycles are still
# collected; the CLI sets this, the library (`import fxc`) leaves its host's GC alone.
GC_THRESHOLD = (100_000, 50, 100)


def main(argv: list[str] | None = None) -> int:
    gc.set_threshold(*GC_THRESHOLD)
    args = build_parser().parse_args(argv)
    try:
        bounds = limits.from_args(args)
    except ValueError as exc:
        sys.stderr.write(f"fxc: error: {exc}\n")
        return 2
    try:
        with limits.use(bounds), real_paths.trusting(getattr(args, "trust_links", False)):
            return args.func(args)
    except SystemExit:
        raise
    except KeyboardInterrupt:  # Ctrl-C: said in one line, as make and ninja do
        sys.stderr.write("fxc: interrupted; every file written so far is whole, and the "
                         "next run does the rest\n")
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:  # the last line of defence: a bug must not print a traceback
        sys.stderr.write(f"fxc: internal error ({type(exc).__name__}: {exc}); "
                         "please report it with the input file\n")
        return 3


def run() -> None:
    """`main()`, then leave with `os._exit` once the streams are flushed: the command's
    outputs are all whole and closed by then (written atomically), and Python's teardown,
    freeing every object of a build one at a time, took 40-60 ms that nothing needs. It
    also does not wait for a glslang warm-up (`fxc.glslang_warm`) still building tables
    that nothing needed (all cached), which must not be running while the process tears
    down glslang's static objects. The ordinary exit stays where something is watching
    the process from inside (coverage, cProfile: a trace or profile function is set),
    whose data the teardown writes, and for Python callers of `main()`. The `fxc` command
    is `fxc.__main__.run`, which starts the warm-up first."""
    try:
        rc = main()
    except SystemExit as exc:  # argparse: a usage error (2) or --help (0)
        if not isinstance(exc.code, int | None):
            raise
        rc = exc.code or 0
    if sys.gettrace() is None and sys.getprofile() is None:
        from . import dataclass_code

        dataclass_code.save()  # what atexit would have done
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(rc)
    warm = sys.modules.get("fxc.glslang_warm")  # not imported by `inspect`
    if warm is not None:
        warm.wait()  # the ordinary exit tears glslang down: no table may be building
    sys.exit(rc)


if __name__ == "__main__":
    run()
