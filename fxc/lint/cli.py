"""The `fxc lint` subcommand: its arguments, its exit status, where its report goes.

Exit status: 0 nothing failed, 1 an error was reported (under --strict the lenient-reading
warnings are errors too), 2 usage errors (bad code pattern, unreadable baseline, unknown
--explain code). `--write-baseline` records the findings and exits 0: everything reported
is then known.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..diagnostics import CODES
from . import FORMATS
from . import baseline as baselines
from .suppress import parse_patterns


def add_parser(sub, common: argparse.ArgumentParser, inputs_help: str,
               targets: tuple[str, ...]) -> argparse.ArgumentParser:
    """Register `fxc lint` on the subparsers `sub` (fxc.cli owns the shared options)."""
    p = sub.add_parser(
        "lint", parents=[common],
        help="report every diagnostic (CI formats), write nothing",
        description="Load, resolve and compile every material for every target as `fxc "
                    "compile` does, write no shader, and report every diagnostic. Inline "
                    "suppression: <!-- fxc: ignore FXC034 --> on the finding's line or the "
                    "line above.")
    p.add_argument("inputs", nargs="*", metavar="INPUT", help=inputs_help)
    p.add_argument("--format", choices=FORMATS, default="text",
                   help="report format (default: text)")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="write the report to FILE, not stdout")
    if not any("--strict" in a.option_strings for a in common._actions):
        p.add_argument("--strict", action="store_true",
                       help="make lenient readings errors (decimal commas, Windows paths...):"
                            " exit 1 if one happened (docs/lenient-readings.md)")
    p.add_argument("--select", action="append", metavar="CODES",
                   help="report only these codes or prefixes (FXC03,FXC101); repeatable")
    p.add_argument("--ignore", action="append", metavar="CODES",
                   help="do not report these codes or prefixes; repeatable")
    p.add_argument("--baseline", metavar="FILE",
                   help="report only findings this baseline does not record")
    p.add_argument("--write-baseline", metavar="FILE",
                   help="record today's findings in FILE (by fingerprint) and exit 0")
    p.add_argument("--schema", action="store_true",
                   help="also validate each document against its COLLADA XSD (slower)")
    from ..build.cli import add_cache_options, add_target_option  # compile's, shared

    add_target_option(p, targets, "a target to compile for (repeatable; default: all)")
    p.add_argument("--explain", metavar="CODE", help="print a code's summary and help, exit 0")
    p.add_argument("-j", "--jobs", type=_jobs, metavar="N",
                   help="lint N documents at once, in N processes (and compile N shaders "
                        "at once); the report is the same for every N (default: the CPUs)")
    add_cache_options(p)  # compile's persistent glslang cache
    p.set_defaults(func=cmd_lint, all_targets=targets)
    return p


def _jobs(value: str) -> int:
    """-j N, parsed as `fxc compile -j` parses it (imported late: fxc.cli imports this)."""
    from ..cli import _jobs as parse

    return parse(value)


def _usage(message: str) -> int:
    sys.stderr.write(f"fxc lint: error: {message}\n")
    return 2


def explain(code: str) -> int:
    from ..diagnostic_help import help_text

    code = code.strip().upper()
    if code not in CODES:
        return _usage(f"--explain {code}: no such diagnostic code")
    sys.stdout.write(f"{code}: {CODES[code]}\n\n{help_text(code)}\n")
    return 0


def _colour(stream) -> bool:
    """Colour only for a person at a terminal who has not asked for none (NO_COLOR)."""
    return (not os.environ.get("NO_COLOR") and hasattr(stream, "isatty") and stream.isatty()
            and os.environ.get("TERM") != "dumb")


def _options(args: argparse.Namespace):
    """LintOptions from the arguments; ValueError (a usage error) names what is wrong."""
    from .run import LintOptions

    known = baselines.read_baseline(Path(args.baseline)) if args.baseline else None
    return LintOptions(targets=tuple(args.target or args.all_targets), schema=args.schema,
                       strict=bool(getattr(args, "strict", False)),
                       select=parse_patterns(args.select), ignore=parse_patterns(args.ignore),
                       baseline=known)


def _unwritable(path: str | None) -> str | None:
    """Why no report could be written at `path` (its folder cannot be made or written in:
    a read-only mount, a file where the folder would be), or None: a lint of thousands of
    documents ran to its end before it said so. Anything but a folder already at `path`
    (a device, a pipe) is written as it is, so it is not asked here."""
    from ..atomic import writable_folder

    if path is None or os.path.exists(path):
        return None
    try:
        writable_folder(os.path.dirname(path) or ".")
    except OSError as exc:  # a folder in the way is named; a refused temporary is not
        named = exc.filename if isinstance(exc.filename, str) else None
        why = exc.strerror or str(exc)
        return why if named is None or os.path.basename(named).startswith(".") else \
            f"{named}: {why}"
    return None


def _emit(report: str, output: str | None) -> None:
    """The report to stdout or FILE: a regular file atomically, anything else (/dev/null,
    a pipe) written as it is, never replaced."""
    if output is None:
        sys.stdout.write(report)
        return
    from ..compile import write_atomic

    path = Path(output)
    if path.exists() and not path.is_file():
        with open(path, "w", encoding="utf-8") as f:
            f.write(report)
        return
    write_atomic(path, report.encode("utf-8"))


def _render(result, args: argparse.Namespace) -> str:
    from . import formats

    if args.format == "text":
        return formats.text(result, colour=args.output is None and _colour(sys.stdout))
    return result.render(args.format)


def cmd_lint(args: argparse.Namespace) -> int:
    from .. import cache, glslang
    from ..cli import _inputs, _root
    from ..compile import write_atomic
    from .formats import summary
    from .run import lint

    if args.explain:
        return explain(args.explain)
    if not args.inputs:
        return _usage("give at least one INPUT (or --explain CODE)")
    try:
        opts = _options(args)
    except ValueError as exc:  # BaselineError too
        return _usage(str(exc))
    for report in (args.output, args.write_baseline):
        refused = _unwritable(report)
        if refused is not None:  # said before the lint, not after all of it
            return _usage(f"cannot write {report}: {refused}")
    inputs = _inputs(args.inputs)
    glslang.set_workers(args.jobs)
    glslang.warm_up(opts.targets)  # glslang's tables built while the documents are read
    with cache.using(cache.dir_from_args(args)):  # the results compile stored serve lint, and back
        result = lint(inputs, _root(args, inputs), opts, args.jobs)
    target = args.output
    try:
        _emit(_render(result, args), args.output)
        if args.write_baseline:
            target = args.write_baseline
            write_atomic(Path(args.write_baseline), result.baseline_json().encode())
    except BrokenPipeError:
        if target is None:  # stdout's reader went away: fxc.cli's, as for every command
            raise
        return _usage(f"cannot write {target}: broken pipe")
    except OSError as exc:  # the file asked for, not the temporary beside it that failed
        return _usage(f"cannot write {target or 'the standard output'}: "
                      f"{exc.strerror or exc}")
    if args.format != "text" or args.output is not None:
        sys.stderr.write(summary(result) + "\n")
    if args.write_baseline:
        sys.stderr.write(f"fxc lint: {len(result.recorded)} finding(s) recorded in "
                         f"{args.write_baseline}\n")
        return 0
    return 1 if result.counts()["error"] else 0
