"""Every resource bound fxc puts on an input, in one place, with its default.

fxc runs unattended over files from anywhere, so each thing an input can make it spend
(bytes read, bytes inflated, include expansions, array slots, pixels, a tool's memory and
time) has a limit here. A limit that is hit is a diagnostic for that document or material
only; the batch goes on. The defaults keep one fxc process under 1 GB whatever the input
(docs/limits.md has the measurements); `--limit NAME=VALUE` changes one for a run.

The limits in force are a context variable, set once by the CLI (`use`), so that deep
readers (an include expander, a texture decoder) need no extra parameter threaded through
modules other people own. Render workers are separate processes: they read the same
limits from the `FXC_LIMITS` environment variable that each is started with
(`env_value`: its caller's context's limits, not the process's environment).
"""

from __future__ import annotations

import argparse
import contextlib
import contextvars
import dataclasses
import os
import re
import resource
import shutil
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, fields
from pathlib import Path

MiB = 1024 * 1024
ENV = "FXC_LIMITS"


@dataclass(frozen=True)
class Limits:
    """The bounds of one run. Sizes are bytes; `--limit` takes 256MiB, 4k, 1e6 and so on."""

    #: a file read from disk (a .dae, a .zae, an image, an included shader file)
    file_bytes: int = 512 * MiB
    #: the XML text of one document (a .dae, or a .dae member of an archive): lxml needs
    #: about 5 bytes of memory per byte of text, so 256 MiB stays under the 1 GB budget
    document_bytes: int = 256 * MiB
    #: elements and attributes of one document, counted in the raw text before parsing
    #: (`<` not followed by `/`, and `=`: an upper bound). lxml and fxc's id index take
    #: about 300 bytes per element and 250 per attribute, so a 20 MB file of `<a/>` cost
    #: 1.6 GB; 2 million stay near 600 MB
    document_nodes: int = 2_000_000
    #: one archive member, inflated
    member_bytes: int = 256 * MiB
    #: all members of one archive, inflated: by the headers when it is opened, and as
    #: actually read (a member read twice counts twice)
    archive_bytes: int = 512 * MiB
    #: uncompressed/compressed, for a member (or a whole archive) over 1 MiB inflated
    compression_ratio: int = 200
    #: members of one archive
    archive_members: int = 10000
    #: archives inside archives
    archive_nesting: int = 4
    #: `#include` levels inside one shader source
    include_depth: int = 16
    #: `#include` directives expanded for one shader source (a <code>, <inline>, <include>)
    include_count: int = 1000
    #: bytes of one shader source after its includes are expanded
    shader_source_bytes: int = 4 * MiB
    #: bytes of included files read for one document, all its sources together
    document_include_bytes: int = 64 * MiB
    #: elements of one array declared in a hand-written shader (`vec4 big[N]`)
    shader_array_elements: int = 65536
    #: bytes of one image file (or archive member) behind a material
    image_bytes: int = 256 * MiB
    #: pixels (width x height) of one image, read from its header before decoding
    image_pixels: int = 8192 * 8192
    #: address space of one glslangValidator / spirv-val process (a 4 MiB shader, the
    #: largest shader_source_bytes allows, takes glslangValidator 180 MB)
    tool_memory_bytes: int = 512 * MiB
    #: CPU seconds of one tool process
    tool_cpu_seconds: int = 60
    #: wall-clock seconds of one tool process (then it is killed: FXC104)
    tool_wall_seconds: int = 120
    #: resident memory of one render backend's worker process, checked after each frame:
    #: past it the worker is ended and the next frame starts a fresh one (Debian 12's
    #: lavapipe compiles a lit shader again at every draw and keeps it: 1.6 MB a frame)
    render_worker_bytes: int = 1024 * MiB
    #: pixels of one contact sheet (`preview -o`, all of a document's materials), held whole
    #: while it is drawn: a document with more materials than fit is refused before any
    #: is rendered (FXC224); 2,000 materials at 256 px made an 11,520 x 12,330 image
    sheet_pixels: int = 8192 * 8192

    def to_env(self, skip: frozenset[str] = frozenset()) -> str:
        """The limits as `NAME=VALUE,...` (only those that differ from the defaults, and
        not those named in `skip`)."""
        default = Limits()
        return ",".join(f"{f.name}={getattr(self, f.name)}" for f in fields(self)
                        if f.name not in skip and getattr(self, f.name) != getattr(default,
                                                                                   f.name))


#: Limits that bound how fxc works, never what a document yields: a build's states do not
#: record them, so changing one (a build script passing one --limit list to every command)
#: rebuilds nothing.
NOT_IN_OUTPUTS = frozenset({"render_worker_bytes", "sheet_pixels"})


NAMES: tuple[str, ...] = tuple(f.name for f in fields(Limits))
_SUFFIX = {"": 1, "k": 1024, "kib": 1024, "m": MiB, "mib": MiB, "g": 1024 * MiB,
           "gib": 1024 * MiB}
_VALUE = re.compile(r"([0-9]+(?:\.[0-9]+)?(?:[eE][0-9]+)?)\s*([A-Za-z]*)")


def parse_value(text: str) -> int:
    """A limit value: a whole number with an optional binary unit (`64MiB`, `4k`, `1e6`)."""
    m = _VALUE.fullmatch(text.strip())
    if not m or m.group(2).lower() not in _SUFFIX:
        raise ValueError(f"{text!r} is not a number (with an optional k, MiB or GiB)")
    value = float(m.group(1)) * _SUFFIX[m.group(2).lower()]
    if not value.is_integer() or value < 1 or value > 1 << 62:
        raise ValueError(f"{text!r} is not a whole number between 1 and 2^62")
    return int(value)


def with_settings(base: Limits, settings: list[str]) -> Limits:
    """`base` with `NAME=VALUE` settings applied; ValueError names a bad one."""
    changes: dict[str, int] = {}
    for item in settings:
        for part in filter(None, (p.strip() for p in item.split(","))):
            name, eq, value = part.partition("=")
            name = name.strip().replace("-", "_")
            if not eq or name not in NAMES:
                raise ValueError(f"--limit {part!r}: expected NAME=VALUE with NAME one of "
                                 f"{', '.join(NAMES)}")
            try:
                changes[name] = parse_value(value)
            except ValueError as exc:
                raise ValueError(f"--limit {name}: {exc}") from None
    return dataclasses.replace(base, **changes)


def from_env(environ: dict[str, str] | None = None) -> Limits:
    """The limits a parent process passed in FXC_LIMITS (bad text: the defaults)."""
    text = (os.environ if environ is None else environ).get(ENV, "")
    try:
        return with_settings(Limits(), [text]) if text else Limits()
    except ValueError:
        return Limits()


_CURRENT: contextvars.ContextVar[Limits | None] = contextvars.ContextVar("fxc_limits",
                                                                          default=None)


def current() -> Limits:
    """The limits in force: those `use` set, else FXC_LIMITS's, else the defaults."""
    value = _CURRENT.get()
    return value if value is not None else from_env()


@contextlib.contextmanager
def use(limits: Limits) -> Iterator[Limits]:
    """Run a block under `limits`: this context's (a thread's own; the worker processes
    a build or lint forks from it have them too), never the process's environment. It
    once set FXC_LIMITS as well, which every other thread without limits of its own then
    read, and a render worker started from another thread inherited; a process fxc
    starts is given its caller's limits (`env_value`)."""
    token = _CURRENT.set(limits)
    try:
        yield limits
    finally:
        _CURRENT.reset(token)


def env_value() -> str:
    """What a child process's FXC_LIMITS must hold for it to run under `current()`."""
    return current().to_env()


# --------------------------------------------------------------------------- CLI


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """One repeatable `--limit NAME=VALUE` flag: a flag per limit would drown --help,
    and a build script passes the same list to every command."""
    parser.add_argument("--limit", action="append", default=[], metavar="NAME=VALUE",
                        help="change a resource limit (repeatable; e.g. document_bytes=1GiB, "
                             "include_depth=32); the names and defaults are in "
                             "docs/limits.md")


def from_args(args: argparse.Namespace) -> Limits:
    """The limits a command line asks for; raises ValueError with a usage message."""
    return with_settings(Limits(), list(getattr(args, "limit", None) or []))


# --------------------------------------------------------------------------- tools


def tool_preexec(limits: Limits | None = None) -> Callable[[], None]:
    """A `preexec_fn` for subprocess.run/Popen that caps the child's memory and CPU time.

    glslangValidator expands macros without bound (40 nested doubling macros grow it past
    3.8 GB); RLIMIT_AS turns that into an allocation failure of the child alone, and
    RLIMIT_CPU into SIGXCPU. Pass `timeout=limits.tool_wall_seconds` beside it: a child
    blocked without using CPU is the wall clock's to stop.
    """
    lim = limits or current()
    memory, cpu = lim.tool_memory_bytes, lim.tool_cpu_seconds

    def preexec() -> None:  # runs in the child between fork and exec: no allocation-heavy work
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 1))

    return preexec


def limit_child(pid: int, limits: Limits | None = None) -> None:
    """The same caps as `tool_preexec`, set on a child that is already running.

    Python warns that `preexec_fn` can deadlock a child forked while other threads run,
    and fxc checks shaders from a thread pool: there, start the tool with Popen and call
    this at once (resource.prlimit works on another process). A child that exits first
    is no error.
    """
    lim = limits or current()
    try:
        resource.prlimit(pid, resource.RLIMIT_AS, (lim.tool_memory_bytes,) * 2)
        resource.prlimit(pid, resource.RLIMIT_CPU, (lim.tool_cpu_seconds,
                                                    lim.tool_cpu_seconds + 1))
    except (ProcessLookupError, PermissionError, OSError):
        pass


def temp_prefix(kind: str) -> str:
    """The prefix of a temporary folder fxc makes (`fxc-glslang-<pid>-`): the pid in it
    lets `clean_stale_temp_dirs` tell a dead run's folder from a live one."""
    return f"fxc-{kind}-{os.getpid()}-"


_PID = re.compile(r"^fxc-(?:glslang|spirv)-(\d+)-")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale_temp_dirs(prefixes: tuple[str, ...] = ("fxc-glslang-", "fxc-spirv-"),
                          min_age_s: float = 3600.0, base: str | None = None) -> int:
    """Remove fxc's temporary folders left behind by killed runs; returns how many.

    A run killed with SIGKILL cannot clean its TemporaryDirectory. Only folders owned by
    this user with fxc's prefixes are looked at: one named with a pid (`temp_prefix`) is
    removed when that process is gone; one without a pid when it is older than
    `min_age_s` (no live run keeps one that long: a tool's wall limit is far shorter).
    """
    import time

    root = Path(base or tempfile.gettempdir())
    now, removed = time.time(), 0
    try:
        entries = list(root.iterdir())
    except OSError:
        return 0
    for p in entries:
        if not p.name.startswith(prefixes):
            continue
        try:
            st = p.lstat()
            if not p.is_dir() or p.is_symlink() or st.st_uid != os.getuid():
                continue
            m = _PID.match(p.name)
            if m and int(m.group(1)) != os.getpid():
                if _alive(int(m.group(1))):
                    continue
            elif m or now - st.st_mtime < min_age_s:
                continue
        except OSError:
            continue
        shutil.rmtree(p, ignore_errors=True)
        removed += 1
    return removed
