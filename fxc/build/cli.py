"""`fxc build`'s command line, and the cache options `fxc compile` (and `fxc lint`) share.

Progress: on a terminal, one line rewritten with `\\r` (documents done of all, rate, how
many rebuilt, the current file), at most every `TTY_EVERY` seconds (cargo's and rich's
ten a second): it was redrawn at every document, 5,136 times in a no-change build of
that many, 1.3 MB to the terminal and 0.80-0.86 s where the same build piped took
0.52 s. Elsewhere (a CI log, a pipe) a plain line of the same
counts at most every `PLAIN_EVERY` seconds, so a long build shows it is alive and how far
it got, while a CI log of ten thousand documents still holds the problems rather than a
line per document; a build shorter than that prints only the diagnostics and the summary.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import cache, glslang
from ..diagnostics import printable
from ..progress import ProgressLine
from . import BuildResult, DocumentResult, build, outdir_lock, without_cycle_collector
from .build_depfile import BuildDepfile


def add_cache_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--cache-dir", metavar="DIR",
                       help="the persistent glslang result cache (default: $FXC_CACHE_DIR, "
                            "else $XDG_CACHE_HOME/fxc, else ~/.cache/fxc)")
    group.add_argument("--no-cache", action="store_true",
                       help="no persistent cache: compile every distinct stage again")


class _Targets(argparse.Action):
    """`--target T`, repeatable, each target once (`--target glsl --target glsl`: a script
    adding the targets it needs, twice, is glsl once), in the order first named."""

    def __call__(self, parser, namespace, value, option_string=None) -> None:
        named = getattr(namespace, self.dest) or []
        if value not in named:
            setattr(namespace, self.dest, [*named, value])


def add_target_option(parser: argparse.ArgumentParser, targets, help_text: str) -> None:
    """compile's, build's and lint's `--target` (their default, every target, is theirs)."""
    parser.add_argument("--target", action=_Targets, choices=targets, help=help_text)


cache_dir = cache.dir_from_args  # the cache folder the options name (None: --no-cache)


def add_parser(sub, common: argparse.ArgumentParser, lenient: argparse.ArgumentParser,
               inputs_help: str, targets: tuple[str, ...]) -> None:
    p = sub.add_parser(
        "build", parents=[common, lenient],
        help="incrementally compile an asset tree: one output tree per document",
        description="Compile every .dae/.zae under SRC into OUTDIR/<document>/ (manifest.json, "
                    "shaders/, manifest.json.d depfile) plus OUTDIR/index.json; a document "
                    "whose files did not change is not read again (docs/build.md).")
    p.add_argument("inputs", nargs="+", metavar="SRC", help=inputs_help)
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR")
    add_target_option(p, targets, "a target to generate for (repeatable; default: all three)")
    p.add_argument("-j", "--jobs", type=_jobs, metavar="N",
                   help="build N documents (and compile N shaders) at once (default: the "
                        "number of CPUs)")
    p.add_argument("-v", "--verbose", action="store_true", help="also print info diagnostics")
    p.add_argument("-n", "--dry-run", action="store_true",
                   help="say what a build would do (each document out of date and why, "
                   "trees to remove), write nothing; exit 0 when OUTDIR is up to date, 1 "
                   "when it is not (as make -q)")
    p.add_argument("--explain", action="store_true",
                   help="say why each document built is out of date, before building "
                        "(as ninja -d explain)")
    p.add_argument("--depfile", metavar="FILE",
                   help="also write one depfile for the whole build: OUTDIR/index.json "
                        "depends on every file a document read and every folder walked "
                        "(one Ninja/Make edge for the whole tree; docs/build.md)")
    add_cache_options(p)
    p.set_defaults(func=cmd_build, all_targets=targets)


def _jobs(value: str) -> int:
    from ..cli import _jobs as parse

    return parse(value)


class _Progress:
    """`fxc build`'s progress (`fxc.progress`): the documents done, their rate, how many
    were rebuilt, and the one just done."""

    def __init__(self, stream=None, every: float | None = None,
                 redraw: float | None = None) -> None:
        self.line = ProgressLine("fxc build", stream, every, redraw)
        self.rebuilt = 0

    @property
    def redraw(self) -> float:
        return self.line.redraw

    def __call__(self, done: int, total: int, doc: DocumentResult) -> None:
        self.rebuilt += doc.rebuilt
        if self.line.due(last=done == total):
            self.line.show(f"[{done}/{total}] {self.line.rate(done):.1f} doc/s, "
                           f"{self.rebuilt} rebuilt  {doc.source}")

    def clear(self) -> None:
        self.line.clear()


def summary(result: BuildResult) -> str:
    docs = result.documents
    rebuilt = sum(d.rebuilt for d in docs)
    not_built = sum(not d.built for d in docs)
    return (f"fxc build: {len(docs)} document(s) ({rebuilt} rebuilt, "
            f"{len(docs) - rebuilt - not_built} up to date"
            f"{f', {not_built} not built' if not_built else ''}), "
            f"{sum(d.materials for d in docs)} material(s), "
            f"{len({p for d in docs for p in d.programs})} distinct program(s), "
            f"{result.compiled} compiled, "
            f"{result.from_cache} from cache, {sum(d.warnings for d in docs)} warning(s), "
            f"{sum(d.errors for d in docs)} error(s), {result.seconds:.2f} s")


def _say_waiting(outdir: str) -> None:
    """Why a build seems to hang: another one holds OUTDIR (`fxc.build.outdir_lock`)."""
    try:
        sys.stderr.write(f"fxc build: waiting for another build of {outdir} to finish "
                         f"(it holds {outdir}/{outdir_lock.LOCK})\n")
        sys.stderr.flush()
    except (OSError, ValueError):  # a reader gone: the build waits all the same
        pass


def _say_why(source: str, why: str) -> None:
    """`--explain`'s line for a document about to be built (`fxc.build._why_stale`)."""
    sys.stderr.write(f"fxc build: explain: {source}: {why}\n")


def cmd_build(args: argparse.Namespace) -> int:
    from ..cli import _inputs, _report, _root
    from . import refusal

    walked: list[str] = []
    inputs = _inputs(args.inputs, args.output, walked)
    root = _root(args, inputs)
    if args.dry_run:
        return _dry_run(args, inputs, root)
    whole = None if args.depfile is None else BuildDepfile(Path(args.depfile), tuple(walked))
    glslang.set_workers(args.jobs)
    progress = _Progress()
    with cache.using(cache_dir(args)), without_cycle_collector():
        try:
            result = build(inputs, Path(args.output), root, args.target or args.all_targets,
                           strict=args.strict, progress=progress, jobs=args.jobs,
                           waiting=lambda: _say_waiting(args.output),
                           explain=_say_why if args.explain else None, depfile=whole)
        except OSError as exc:
            progress.clear()
            sys.stderr.write(f"fxc build: error: {args.output}: {exc.strerror or exc}\n")
            return 1
        except ValueError as exc:  # arguments that cannot work together: a usage error
            sys.stderr.write(f"fxc build: error: {exc}\n")
            return 2
        finally:
            progress.clear()
    _report(list(result.notes), args.verbose)
    for doc in result.documents:  # those the file system refused: one note says so for all
        if not refusal.counted(doc):
            _report(doc.diagnostics, args.verbose)
    sys.stderr.write(summary(result) + "\n")
    return 0 if result.ok else 1


def _dry_run(args: argparse.Namespace, inputs: list[Path], root: Path) -> int:
    """`fxc build --dry-run`: the plan's lines (`fxc.build.plan`), and whether OUTDIR is
    up to date as the exit status."""
    from ..cli import _report
    from .plan import plan

    try:
        p = plan(inputs, Path(args.output), root, args.target or args.all_targets)
    except OSError as exc:
        sys.stderr.write(f"fxc build: error: {args.output}: {exc.strerror or exc}\n")
        return 2
    except ValueError as exc:
        sys.stderr.write(f"fxc build: error: {exc}\n")
        return 2
    out = sys.stderr
    for source, why in p.stale:
        out.write(f"fxc build: would build: {printable(source)}: {why}\n")
    for tree, why in p.removed:
        out.write(f"fxc build: would remove: {printable(tree)}/ ({printable(why)})\n")
    for source, was in p.taken_over:
        out.write(f"fxc build: would take over: {printable(source)} (built at asset root "
                  f"{printable(was)}, the same files below this one)\n")
    for doc in p.refused:
        _report(doc.diagnostics, args.verbose)
    taken = f", {len(p.taken_over)} taken over" if p.taken_over else ""
    out.write(f"fxc build: dry run: {len(p.stale)} of {p.documents} document(s) would be "
              f"built, {len(p.removed)} tree(s) removed, {len(p.refused)} refused{taken}; "
              "nothing was written\n")
    return 0 if p.up_to_date else 1
