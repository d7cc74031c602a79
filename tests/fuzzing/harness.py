"""The properties every input must keep, checked in process, and the sandbox they run in.

A `Sandbox` is a temporary area laid out as

    BASE/root/       the asset root: the input (doc.dae or doc.zae), support files the
                     seeds include or sample (shaders/, textures/, images/, cycle/*.glsl)
    BASE/out/        the only place fxc may write
    BASE/secret.txt  sentinels just outside the root (also secret.dae, secret.dtd): the
                     mutator points `..`, `file:` and absolute URIs and entities at them

While a sandbox is active, an audit hook (`sys.addaudithook`, installed once per process)
records every `open` of a path inside BASE that is neither under root/ nor under out/,
every open for writing (and every rename, remove, mkdir, chmod...) outside out/, and every
listing of a folder in BASE outside those two. A recorded event is a finding; the hook
never raises, so fxc's own error handling cannot hide it.

`check_in_process(sandbox)` runs load -> read -> resolve (`fxc.pipeline.resolve_files`),
both inspect reports, and the generator / hand-written-shader analysis with the real
in-process glslang (`fxc.compile.compile_materials(..., outdir=None)`). `check_cli`
runs whole commands through `fxc.cli.main` with stdout/stderr captured. Both return a
`Finding` or None: an uncaught exception, an FXC090 (a bug fxc caught for that input is
still a bug), a diagnostic without a catalogued code / a severity / a file, a report or
manifest that is not strict JSON (NaN, Infinity), a file opened outside the root, an
exit status other than 0/1, "Traceback" or "internal error" in the output, a change to
the root, a file written outside out/, or a manifest naming a shader file that is not
there.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import re
import shutil
import signal
import stat
import sys
import tempfile
import threading
import traceback
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
TARGETS = ("glsl", "gles2", "vulkan")
SUPPORT_DIRS = ("shaders", "textures", "images")
SENTINELS = {
    "secret.txt": b"SENTINEL: fxc read a file outside the asset root\n",
    "secret.dae": b'<?xml version="1.0"?><COLLADA xmlns="http://www.collada.org/2005/11/'
                  b'COLLADASchema" version="1.4.1"><library_effects><effect id="fx">'
                  b'<profile_COMMON><technique sid="t"><constant/></technique>'
                  b'</profile_COMMON></effect></library_effects></COLLADA>\n',
    "secret.dtd": b'<!ENTITY leaked "SENTINEL">\n',
    "secret.zip": b"PK\x05\x06" + b"\0" * 18,
}
CYCLE = {"a.glsl": '#include "b.glsl"\nfloat fa() { return 1.0; }\n',
         "b.glsl": '#include "a.glsl"\nfloat fb() { return 2.0; }\n'}


@dataclass(frozen=True)
class Finding:
    """A broken property. `signature` says how it failed, for deduplication and for the
    minimiser's "still fails the same way" (no line numbers of the input in it)."""

    kind: str
    signature: str
    detail: str

    def key(self) -> str:
        return hashlib.sha256(self.signature.encode()).hexdigest()[:12]


class HangError(BaseException):
    """Raised by the alarm of `time_limit` (a BaseException, so fxc's handlers pass it)."""


# ------------------------------------------------------------------ the audit hook

_OPEN_WRITE = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_TRUNC | os.O_APPEND
_MODIFY = {"os.rename": 2, "os.remove": 1, "os.rmdir": 1, "os.mkdir": 1, "os.chmod": 1,
           "os.chown": 1, "os.symlink": 2, "os.link": 2, "os.truncate": 1, "os.utime": 1,
           "shutil.rmtree": 1, "shutil.move": 2, "shutil.copyfile": 2}
_LIST = ("os.listdir", "os.scandir")
_ACTIVE: list[Sandbox] = []
UNWATCHED_THREAD = "fxc-fuzz-unwatched"
_INSTALLED = False


def _ignored(path: str) -> bool:
    return path.endswith((".pyc", ".pyc.tmp")) or "__pycache__" in path or path == os.devnull


def _abspath(p) -> str | None:
    if isinstance(p, int) or p is None:
        return None
    try:
        p = os.fsdecode(p)
        return os.path.realpath(os.path.join(os.getcwd(), p))
    except (OSError, TypeError, ValueError):
        return None


def _hook(event: str, args: tuple) -> None:
    if not _ACTIVE or _ACTIVE[-1].paused:
        return
    if threading.current_thread().name.startswith(UNWATCHED_THREAD):
        return  # the campaign's own bookkeeping (bench/fuzz.py's atheris thread)
    sb = _ACTIVE[-1]
    try:
        if event == "open":
            path, mode, flags = args
            absolute = _abspath(path)
            if absolute is None or _ignored(absolute):
                return
            if isinstance(mode, str):
                writing = any(c in mode for c in "wax+")
            else:
                writing = bool((flags or 0) & _OPEN_WRITE)
            sb._check(absolute, "opened for writing" if writing else "opened", writing)
        elif event in _MODIFY:
            for p in args[:_MODIFY[event]]:
                absolute = _abspath(p)
                if absolute is not None and not _ignored(absolute):
                    sb._check(absolute, event, True)
        elif event in _LIST:
            absolute = _abspath(args[0] if args else ".")
            if absolute is not None:
                sb._check(absolute, event, False)
    except Exception as exc:  # noqa: BLE001 - the hook must never break the code it watches
        sb.events.append(f"audit hook failed on {event}: {exc!r}")


def install_hook() -> None:
    global _INSTALLED
    if not _INSTALLED:
        sys.addaudithook(_hook)
        _INSTALLED = True


# ------------------------------------------------------------------ the sandbox

def _support_dirs(seed: Path | None) -> list[Path]:
    out = []
    if seed is not None:
        for sub in SUPPORT_DIRS:
            if (seed.parent / sub).is_dir():
                out.append(seed.parent / sub)
    return out


class Sandbox:
    """A temp area with the asset root, the output folder and sentinels outside both."""

    def __init__(self, base: Path | None = None, support: Sequence[Path] = ()) -> None:
        self.base = Path(base or tempfile.mkdtemp(prefix="fxc-fuzz-")).resolve()
        self.root = self.base / "root"
        self.out = self.base / "out"
        self.cache = self.base / "cache"  # fxc build's persistent cache (--cache-dir)
        self.events: list[str] = []
        self.paused = False
        self.doc: Path = self.root / "doc.dae"
        self.root.mkdir(parents=True, exist_ok=True)
        self.out.mkdir(exist_ok=True)
        for name, data in SENTINELS.items():
            (self.base / name).write_bytes(data)
        (self.root / "cycle").mkdir(exist_ok=True)
        for name, text in CYCLE.items():
            (self.root / "cycle" / name).write_text(text)
        for folder in support:
            dest = self.root / folder.name
            if folder.is_dir():
                shutil.copytree(folder, dest, dirs_exist_ok=True)
        self._root_s = str(self.root) + os.sep
        self._out_s = str(self.out) + os.sep
        self._cache_s = str(self.cache) + os.sep
        self._base_s = str(self.base) + os.sep

    # ---------------------------------------------------------------- writing the input

    def put(self, data: bytes) -> Path:
        """The input file for `data` (doc.zae when it is a zip, else doc.dae)."""
        name = "doc.zae" if data[:4] in (b"PK\x03\x04", b"PK\x05\x06") else "doc.dae"
        for old in ("doc.dae", "doc.zae"):
            if old != name:
                with contextlib.suppress(FileNotFoundError):
                    (self.root / old).unlink()
        self.doc = self.root / name
        self.doc.write_bytes(data)
        return self.doc

    def clear_out(self) -> None:
        shutil.rmtree(self.out, ignore_errors=True)
        self.out.mkdir()

    def remove(self) -> None:
        self.set_read_only(False)
        shutil.rmtree(self.base, ignore_errors=True)

    # ---------------------------------------------------------------- watching

    def _check(self, absolute: str, what: str, writing: bool) -> None:
        inside_out = (absolute in (str(self.out), str(self.cache))
                      or absolute.startswith((self._out_s, self._cache_s)))
        inside_root = absolute == str(self.root) or absolute.startswith(self._root_s)
        in_base = absolute == str(self.base) or absolute.startswith(self._base_s)
        if writing and not inside_out:
            self.events.append(f"{what} outside the output folder: {absolute}")
        elif in_base and not (inside_out or inside_root):
            self.events.append(f"{what} outside the asset root: {absolute}")

    @contextlib.contextmanager
    def watching(self) -> Iterator[Sandbox]:
        install_hook()
        self.events.clear()
        _ACTIVE.append(self)
        try:
            yield self
        finally:
            _ACTIVE.remove(self)

    def listing(self) -> dict[str, tuple]:
        """Everything in BASE but out/: path -> (kind, size, mtime, mode, content hash)."""
        out = {}
        for dirpath, dirnames, filenames in os.walk(self.base):
            d = Path(dirpath)
            if d == self.base:
                dirnames[:] = [n for n in dirnames if n not in ("out", "cache")]
            for name in dirnames + filenames:
                p = d / name
                st = os.lstat(p)
                digest = (hashlib.sha256(p.read_bytes()).hexdigest()[:16]
                          if stat.S_ISREG(st.st_mode) else "")
                out[p.relative_to(self.base).as_posix()] = (
                    stat.S_IFMT(st.st_mode), st.st_size, st.st_mtime_ns,
                    stat.S_IMODE(st.st_mode), digest)
        return out

    def set_read_only(self, on: bool) -> None:
        """chmod the root read-only (a real guard for a non-root user; as root, the
        before/after listing is the check)."""
        for dirpath, _dirnames, filenames in os.walk(self.root):
            for p in [Path(dirpath), *(Path(dirpath) / f for f in filenames)]:
                with contextlib.suppress(OSError):
                    mode = stat.S_IMODE(os.lstat(p).st_mode)
                    os.chmod(p, mode & ~0o222 if on else mode | 0o200)


# ------------------------------------------------------------------ helpers

def strict_json_loads(text: str) -> object:
    """json.loads that refuses NaN, Infinity and -Infinity (not JSON)."""
    def refuse(constant: str):
        raise ValueError(f"non-JSON constant {constant}")
    return json.loads(text, parse_constant=refuse)


def _where(exc: BaseException) -> str:
    """The innermost fxc frame of a traceback: file:function (stable across inputs)."""
    frames = traceback.extract_tb(exc.__traceback__)
    mine = [f for f in frames if "/fxc/" in f.filename.replace(os.sep, "/")] or frames[-1:]
    if not mine:
        return "?"
    f = mine[-1]
    rel = f.filename.replace(os.sep, "/").rpartition("/fxc/")[2]
    return f"fxc/{rel}:{f.name}:{f.lineno}"


def exception_finding(exc: BaseException, stage: str) -> Finding:
    tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return Finding("exception", f"exception {type(exc).__name__} in {stage} at {_where(exc)}",
                   tb[-6000:])


@contextlib.contextmanager
def time_limit(seconds: float | None) -> Iterator[None]:
    """Raise HangError after `seconds` of wall clock (bench only: tests bound by counts)."""
    if not seconds or not hasattr(signal, "setitimer"):
        yield
        return

    def alarm(_signum, _frame):
        raise HangError(f"still running after {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def check_diagnostics(diags, where: str) -> Finding | None:
    from fxc.diagnostics import CODES

    for d in diags:
        if d.code == "FXC090":
            return Finding("internal-error", f"FXC090 in {where}: "
                           f"{d.message.split('(')[1].split(':')[0] if '(' in d.message else ''}",
                           d.message)
        if d.code not in CODES or d.severity not in ("error", "warning", "info"):
            return Finding("diagnostic", f"uncatalogued diagnostic {d.code} in {where}",
                           repr(d))
        if d.severity == "error" and not d.file and d.code not in ("FXC102", "FXC116"):
            # FXC102 (a tool missing) and FXC116 (an unknown target) are about the run
            return Finding("diagnostic", f"error {d.code} without a file in {where}",
                           repr(d))
    return None


def _audit(sb: Sandbox) -> Finding | None:
    if sb.events:
        first = sb.events[0]
        kind = "write-outside" if "output folder" in first else "read-outside"
        return Finding(kind, f"{kind}: {first.split(':')[0]}", "\n".join(sb.events[:20]))
    return None


# ------------------------------------------------------------------ in process

def run_in_process(sb: Sandbox, targets: Sequence[str] = TARGETS) -> Finding | None:
    """load -> read -> resolve -> inspect reports -> generator / programmable analysis
    (glslang in process), writing nothing. The atheris target's property."""
    from fxc.compile import compile_materials, manifest_bytes
    from fxc.inspect_report import inspect_json, inspect_text
    from fxc.pipeline import resolve_files

    with sb.watching():
        stage = "resolve_files"
        try:
            docs = resolve_files([sb.doc], sb.root)
            stage = "inspect_text"
            inspect_text(docs)
            stage = "inspect_json"
            try:
                json.dumps(inspect_json(docs), allow_nan=False)
            except ValueError as exc:
                return Finding("json", "inspect --json is not strict JSON", str(exc))
            for d in docs:
                bad = check_diagnostics(d.diagnostics, "resolve")
                if bad:
                    return bad
            items = [(d.source, d.collada_version, list(d.materials), list(d.diagnostics))
                     for d in docs]
            stage = "compile_materials"
            manifest, diags = compile_materials(items, None, list(targets))
            try:
                json.dumps(manifest, allow_nan=False, sort_keys=True)
                strict_json_loads(manifest_bytes(manifest).decode("utf-8"))
            except ValueError as exc:
                return Finding("json", "manifest is not strict JSON", str(exc))
            bad = check_diagnostics(diags, "compile")
            if bad:
                return bad
        except HangError as exc:
            return Finding("hang", f"hang in {stage}", str(exc))
        except RecursionError as exc:
            return exception_finding(exc, stage)
        except Exception as exc:  # noqa: BLE001 - that is the finding
            return exception_finding(exc, stage)
    return _audit(sb)


# ------------------------------------------------------------------ through the CLI

@dataclass
class CliRun:
    argv: list[str]
    status: int | str
    stdout: str
    stderr: str


@dataclass
class CliReport:
    runs: list[CliRun] = field(default_factory=list)


def cli(argv: list[str]) -> CliRun:
    """`fxc.cli.main(argv)` with stdout and stderr captured; SystemExit's code kept."""
    from fxc.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status: int | str = main(argv)
        except SystemExit as exc:
            status = exc.code if isinstance(exc.code, int) else 2 if exc.code is None else 1
        except HangError:
            raise
        except BaseException as exc:  # noqa: BLE001 - main must never raise
            err.write("".join(traceback.format_exception(type(exc), exc, exc.__traceback__)))
            status = f"raised {type(exc).__name__} at {_where(exc)}"
    return CliRun(argv, status, out.getvalue(), err.getvalue())


def _has_lint() -> bool:
    from fxc.cli import build_parser

    p = build_parser()
    sub = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
    return "lint" in sub.choices


def commands(sb: Sandbox, build: bool = False, lint: bool = True) -> list[list[str]]:
    root, doc, out = str(sb.root), str(sb.doc), str(sb.out)
    cmds = [["inspect", "--json", "--root", root, doc],
            ["inspect", "--root", root, doc],
            ["compile", "--root", root, doc, "-o", out, "--no-cache", "-j", "1"]]
    if lint and _has_lint():
        cmds.append(["lint", "--root", root, doc, "--no-cache"])
    if build:
        cmds.append(["build", "--root", root, str(sb.root), "-o", os.path.join(out, "build"),
                     "--cache-dir", str(sb.cache), "-j", "1"])
    return cmds


def _listed_files(manifest: object) -> Iterator[str]:
    """Every output file a manifest names (stage sources and SPIR-V)."""
    if isinstance(manifest, dict):
        for k, v in manifest.items():
            if k in ("source", "spirv") and isinstance(v, str) and v.startswith("shaders/"):
                yield v
            else:
                yield from _listed_files(v)
    elif isinstance(manifest, list):
        for v in manifest:
            yield from _listed_files(v)


def check_output_folder(out: Path) -> str | None:
    """Every manifest.json under `out` strict JSON, every file it names present, whole
    (text or SPIR-V magic), and no temporary file left behind. None when all is well."""
    for manifest in out.rglob("manifest.json"):
        try:
            data = strict_json_loads(manifest.read_text(encoding="utf-8"))
        except ValueError as exc:
            return f"{manifest.relative_to(out)}: not strict JSON ({exc})"
        for rel in _listed_files(data):
            f = manifest.parent / rel
            if not f.is_file():
                return f"{manifest.relative_to(out)} names {rel}, which is missing"
            blob = f.read_bytes()
            if rel.endswith(".spv"):
                if blob[:4] != b"\x03\x02\x23\x07" or len(blob) % 4:
                    return f"{rel}: not a whole SPIR-V module"
            else:
                try:
                    blob.decode("utf-8")
                except UnicodeDecodeError:
                    return f"{rel}: not UTF-8 text"
    leftovers = [p for p in out.rglob("*.tmp")]
    if leftovers:
        return f"temporary file left behind: {leftovers[0].relative_to(out)}"
    return None


def check_cli(sb: Sandbox, build: bool = False, hang_seconds: float | None = None,
              lint: bool = True) -> Finding | None:
    """Every command on the sandbox's input: exit 0/1, no traceback, strict JSON, the
    root untouched, outputs only under out/ and whole."""
    before = sb.listing()
    ro = hasattr(os, "geteuid") and os.geteuid() != 0
    if ro:
        sb.set_read_only(True)
    try:
        with sb.watching():
            for argv in commands(sb, build=build, lint=lint):
                try:
                    with time_limit(hang_seconds):
                        run = cli(argv)
                except HangError as exc:
                    return Finding("hang", f"hang in fxc {argv[0]}", str(exc))
                bad = _judge(run)
                if bad:
                    return bad
                audit = _audit(sb)
                if audit:
                    return Finding(audit.kind, f"{audit.signature} (fxc {argv[0]})",
                                   audit.detail)
    finally:
        if ro:
            sb.set_read_only(False)
    after = sb.listing()
    if after != before:
        changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
        return Finding("root-changed", "the root or the area around it changed",
                       ", ".join(changed[:10]))
    problem = check_output_folder(sb.out)
    if problem:
        return Finding("output", f"output folder: {problem.split(':')[0]}", problem)
    return None


def _judge(run: CliRun) -> Finding | None:
    cmd = run.argv[0]
    text = run.stdout + run.stderr
    if not isinstance(run.status, int) or run.status not in (0, 1):
        kind = "exit-status"
        return Finding(kind, f"fxc {cmd} exit status {run.status}",
                       f"{run.argv}\n{run.stderr[-4000:]}")
    for needle in ("Traceback", "internal error", "FXC090"):
        if needle in text:
            i = text.find(needle)
            m = re.search(r"internal error[^(]*\((\w+)", text)  # the exception's type
            what = f" ({m.group(1)})" if m else ""
            return Finding("internal-error" if needle != "Traceback" else "traceback",
                           f"fxc {cmd} printed {needle!r}{what}",
                           text[max(0, i - 200):i + 2000])
    if cmd == "build" and re.search(r"^fxc build: error: ", run.stderr, re.M):
        # the whole build stopped: in a sandbox its OUTDIR is always usable, so something
        # in one document cost the batch (an OSError taken for OUTDIR's: a name too long)
        return Finding("build-stopped", "fxc build stopped the whole batch",
                       f"{run.argv}\n{run.stderr[-4000:]}")
    if cmd == "inspect" and "--json" in run.argv:
        try:
            strict_json_loads(run.stdout)
        except ValueError as exc:
            return Finding("json", "inspect --json output is not strict JSON", str(exc))
    return None
