"""A persistent, content-addressed cache of glslang and spirv-val results, and of the
program texts fxc generates, shared by runs.

The in-memory cache in fxc.glslang makes a program compile once per process; this one makes
it compile once per machine (or per CI cache folder): a rebuild with nothing changed, or a
new document whose programs other documents already use, runs no glslang at all.

- The key is a SHA-256 of everything that changes the result of checking one stage: the
  text, the stage, the target's name, glslang arguments and SPIR-V flag, fxc's version
  (plus a hash of fxc/glslang.py and of this module, which turn tool output into data:
  an edited parser in a checkout must not be served results of the old one) and
  `glslang.version()` (the native module's glslang/SPIRV-Tools versions, or the CLIs'
  `--version`). A spirv-val result is keyed on the module's hash and the environment.
  A generated text (a profile_COMMON variant's vertex and fragment stage) is keyed on
  the templates' context and fxc's code id (`fxc.code_id`: its code, templates and
  profiles), so that a run whose texts are all here renders none and never imports
  Jinja2 (20-30 ms of a small `fxc compile`).
- An entry is one file, `DIR/v1/<2 hex>/<key>`: a magic line, the payload's SHA-256, the
  payload (JSON; SPIR-V in base64). It is verified on every read; a damaged or truncated
  entry is a miss (counted in `STATS["damaged"]`), compiled again and written over.
- Writers never show a partial entry: each writes a private temporary file in
  `DIR/v1/.tmp/` and `os.replace`s it into place, so two builds filling one cache at once
  at worst both write the same bytes. No locks, no index to corrupt. A writer killed
  between the two (`kill -9`, the OOM killer, a CI timeout) leaves its temporary there,
  which is no entry, and the next process that stores into the cache removes it (once
  per process: `fxc.atomic.remove_stale`, which leaves the temporaries of processes
  still running; one of a writer in another PID namespace, a container sharing the
  folder, may look dead: that writer loses one store, no more). One folder of
  temporaries, not one per entry folder: sweeping those would list every entry (256
  folders, 2.7 ms for 4,000 names).
- The cache is an optimisation, never a cause of failure: any OSError reading or writing
  it is a miss. Results with a tool problem (a missing or failing tool) are never stored.
- Entries nobody uses are removed, as Go's build cache does it (cmd/go/internal/cache):
  a hit refreshes its entry's mtime when that is over an hour old (`USE_RESOLUTION`:
  one `fstat` a hit, a write an hour at most), and the first command to end a day after
  the last trim (`DIR/v1/trim.txt`) removes every entry unused for five days
  (`TRIM_AFTER`). Not a size limit: an entry is a few KB, and what a project's builds
  use stays whatever its size; what goes is what no build asked for all week, the
  entries of an older fxc or glslang, or of shader texts edited since. Deleting the
  folder, whole or in part, at any time is still safe.

The cache is off unless a command turns it on (`fxc compile`/`fxc build` do, in
`default_dir()`, unless `--no-cache`); `using(dir)` does so for one command and restores
the previous state, so library callers and tests are not affected by a CLI run; its
normal end is where a trim that is due runs (`trim_if_due`).
"""

from __future__ import annotations

import base64
import contextvars
import hashlib
import json
import math
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from . import json_text, work_counts
from .atomic import remove_stale, write_atomic

if TYPE_CHECKING:
    from .model import Diagnostic

ENV_DIR = "FXC_CACHE_DIR"
FORMAT = "v1"
_MAGIC = b"fxc-cache 1\n"

#: The active cache folder (None: off), per thread and context, not per process: two
#: threads of a pipeline calling `fxc.build_assets` at once, one with `cache_dir`, one
#: without, each had the other's (the later `using` won, for both). A forked worker has
#: its parent thread's; fxc's compile threads are given theirs (`fxc.glslang`).
_directory: contextvars.ContextVar[Path | None] = contextvars.ContextVar(
    "fxc_cache_directory", default=None)
STATS = {"hits": 0, "misses": 0, "stores": 0, "damaged": 0, "stage_hits": 0}
_fxc_id: list[str] = []


def default_dir() -> Path:
    """$FXC_CACHE_DIR, else $XDG_CACHE_HOME/fxc, else ~/.cache/fxc (the XDG convention)."""
    if os.environ.get(ENV_DIR):
        return Path(os.environ[ENV_DIR])
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".cache"
    return base / "fxc"


def dir_from_args(args) -> Path | None:
    """The cache folder the command-line options name (None: --no-cache)."""
    if getattr(args, "no_cache", False):
        return None
    given = getattr(args, "cache_dir", None)
    return Path(given) if given else default_dir()


def configure(directory: Path | None) -> None:
    """Use `directory` as the cache from now on (None: no persistent cache)."""
    _directory.set(None if directory is None else Path(directory))


def active() -> Path | None:
    return _directory.get()


@contextmanager
def using(directory: Path | None) -> Iterator[None]:
    """The cache in `directory` (None: off) for the duration of a command."""
    token = _directory.set(None if directory is None else Path(directory))
    try:
        yield
    finally:
        _directory.reset(token)
    if directory is not None:  # a command that ended, not one stopped (Ctrl-C) or failing
        trim_if_due(Path(directory))


def fxc_id() -> str:
    """fxc's version and a hash of the code that turns tool output into cached data.

    Read at every call of `key` (cheap after the first): tests monkeypatch fxc.__version__.
    """
    import fxc

    if not _fxc_id:
        h = hashlib.sha256()
        for name in ("glslang.py", "cache.py"):
            try:
                h.update((Path(__file__).parent / name).read_bytes())
            except OSError:
                h.update(name.encode())
        _fxc_id.append(h.hexdigest()[:16])
    return f"{fxc.__version__}+{_fxc_id[0]}"


def key(kind: str, **parts: object) -> str:
    """The entry name for a result of `kind` whose inputs are `parts`."""
    from . import glslang

    doc = {"kind": kind, "format": FORMAT, "fxc": fxc_id(), "glslang": glslang.version(),
           **parts}
    return hashlib.sha256(json_text.canonical(doc).encode("utf-8")).hexdigest()


def entry_path(directory: Path, name: str) -> Path:
    return Path(_entry_file(directory, name))


def _entry_file(directory: Path, name: str) -> str:
    """`entry_path` as text: a build reads or writes an entry per stage, and the three
    Path joins cost more than the system call that finds an entry missing."""
    return f"{directory}/{FORMAT}/{name[:2]}/{name}"


# --------------------------------------------------------------------------- raw entries


def read_entry(name: str) -> dict | None:
    """The payload stored under `name`, verified; None when absent, damaged or off."""
    directory = _directory.get()
    if directory is None:
        return None
    path = _entry_file(directory, name)
    try:
        with open(path, "rb") as f:
            data = f.read()
            used = os.fstat(f.fileno()).st_mtime
    except OSError:
        STATS["misses"] += 1
        return None
    head, _, rest = data.partition(b"\n")
    digest, _, payload = rest.partition(b"\n")
    try:
        ok = (head + b"\n" == _MAGIC and digest.decode("ascii") ==
              hashlib.sha256(payload).hexdigest())
        value = json.loads(payload) if ok else None
    except (UnicodeDecodeError, ValueError):
        value = None
    if not isinstance(value, dict):
        STATS["damaged"] += 1
        STATS["misses"] += 1
        return None
    STATS["hits"] += 1
    if time.time() - used > USE_RESOLUTION:
        _mark_used(path)
    return value


def _mark_used(path: str) -> None:
    """An entry's mtime is when it was last used, to an hour (`trim`'s clock)."""
    try:
        os.utime(path)
    except OSError:  # a read-only cache (CI's, restored): it is trimmed where it is made
        pass


def write_entry(name: str, value: dict) -> None:
    """Store `value` under `name`: a temporary file in `TEMPORARIES`, then os.replace
    (`fxc.atomic.write_atomic`)."""
    directory = _directory.get()
    if directory is None:
        return
    payload = json_text.compact_ascii(value).encode("utf-8")
    data = _MAGIC + hashlib.sha256(payload).hexdigest().encode("ascii") + b"\n" + payload
    temps = f"{directory}/{FORMAT}/{TEMPORARIES}"
    try:  # its folder made when missing; an identical entry (another build's) left alone
        write_atomic(_entry_file(directory, name), data, temp_folder=temps)
        STATS["stores"] += 1
    except OSError as exc:  # a read-only or full cache costs speed, never a build: said
        _unwritable.setdefault(str(directory), exc.strerror or str(exc))  # once (FXC107)
        return
    if temps not in _swept:  # killed writers' temporaries: once per cache and process
        _swept.add(temps)
        remove_stale(Path(temps))


#: Cache folders a result could not be stored in since `unwritable_notes` last asked,
#: with why (the first failure's words).
_unwritable: dict[str, str] = {}


def unwritable_notes() -> list[Diagnostic]:
    """FXC107 (info) for each cache folder a result could not be stored in since the last
    call: a read-only ~/.cache (a CI runner's) made every run compile everything again,
    and nothing said why ("0 from cache" each time)."""
    from .diagnostics import make

    notes = [make("info", "FXC107", f"the persistent cache {folder} cannot be written "
                  f"({why}); results are not kept for later runs (--cache-dir DIR names "
                  "another, --no-cache silences this)") for folder, why in _unwritable.items()]
    _unwritable.clear()
    return notes


#: Where writers keep their temporaries, beside the entry folders (`<2 hex>`): a folder no
#: key names, small (what is being written now, and what killed writers left).
TEMPORARIES = ".tmp"
#: The caches whose temporaries this process has swept (a forked worker inherits its
#: parent's: swept already).
_swept: set[str] = set()


# --------------------------------------------------------------------------- trimming

#: An entry not used for this long is removed by the next trim (Go's build cache: 5 days).
TRIM_AFTER = 5 * 86400
#: A trim runs at most this often (a walk of every entry: 256 folders).
TRIM_EVERY = 86400
#: How precisely an entry's mtime says when it was last used: a hit older than this
#: writes it again (`_mark_used`), one at most per entry and hour.
USE_RESOLUTION = 3600
#: In DIR/v1/: when the last trim started, in seconds since the epoch (its text, not its
#: mtime, which a copy of the folder resets).
TRIM_STAMP = "trim.txt"


def trim_if_due(directory: Path, now: float | None = None) -> int | None:
    """Trim the cache in `directory` when its last trim is TRIM_EVERY old; the number of
    entries removed, or None when none was due (or it could not be claimed).

    A cache without a stamp (new, or made by an fxc before trimming) gets one, and its
    first trim a day later: a cold build walks nothing. The stamp is written before the
    walk, so a command ending at the same time sees the trim taken; one that cannot be
    written (a read-only cache) stops the walk, which could not delete anything either.
    Never raises: the cache is an optimisation."""
    now = time.time() if now is None else now
    stamp = f"{directory}/{FORMAT}/{TRIM_STAMP}"
    try:
        with open(stamp, "rb") as f:
            text = f.read(64)
    except FileNotFoundError:
        if os.path.isdir(os.path.dirname(stamp)):  # entries, and no stamp: the clock starts
            _write_stamp(stamp, now)
        return None
    except OSError:
        text = b""  # unreadable: trimmed now, as Go does
    try:
        since = now - float(text.decode("ascii"))
    except (UnicodeDecodeError, ValueError):
        since = math.inf
    # a stamp from the future (a clock set back) is not trusted either
    if -USE_RESOLUTION < since < TRIM_EVERY or not _write_stamp(stamp, now):
        return None
    return trim(directory, now - TRIM_AFTER - USE_RESOLUTION)


def _write_stamp(stamp: str, now: float) -> bool:
    temps = f"{os.path.dirname(stamp)}/{TEMPORARIES}"  # a killed writer's: swept there
    try:
        write_atomic(stamp, b"%d\n" % now, temp_folder=temps)
    except OSError:
        return False
    return True


def trim(directory: Path, cutoff: float) -> int:
    """Remove the entries of the cache in `directory` last used before `cutoff` (seconds
    since the epoch); how many. Safe beside running builds: a reader that opened an entry
    first reads it whole, one that comes after misses and compiles again; new entries and
    the writers' temporaries (`.tmp`, swept by `remove_stale`) are not touched."""
    try:
        with os.scandir(f"{directory}/{FORMAT}") as it:
            folders = [e.path for e in it
                       if len(e.name) == 2 and e.is_dir(follow_symlinks=False)]
    except OSError:
        return 0
    removed = 0
    for folder in folders:
        try:
            with os.scandir(folder) as it:
                entries = list(it)
        except OSError:
            continue
        for entry in entries:
            try:
                if entry.is_file(follow_symlinks=False) and entry.stat().st_mtime < cutoff:
                    os.unlink(entry.path)
                    removed += 1
            except OSError:  # gone already (another trim), or a folder we may not write
                pass
    return removed


# --------------------------------------------------------------------------- glslang results


def _stage_key(text: str, ext: str, tname: str, args: tuple[str, ...], spirv: bool) -> str:
    """The entry name of a stage's result. The last one is kept: a compile that misses
    asks it again to store its result (the key is the stage text's canonical JSON
    hashed, a few percent of a small stage's compile)."""
    from . import glslang

    parts = (text, ext, tname, args, spirv, glslang.version(), fxc_id())
    last = _LAST_STAGE_KEY[0]  # one read: another thread may replace it meanwhile
    if last is not None and last[0] == parts:
        return last[1]
    name = key("stage", text=text, stage=ext, target=tname, args=list(args), spirv=spirv)
    _LAST_STAGE_KEY[0] = (parts, name)
    return name


_LAST_STAGE_KEY: list[tuple[tuple, str] | None] = [None]


def _messages_json(msgs) -> list:
    return [[m.severity, m.line, m.text, m.string, list(m.detail)] for m in msgs]


def _messages(data: list):
    from .glslang import _Message

    return tuple(_Message(sev, line, text, string, tuple(map(str, detail)))
                 for sev, line, text, string, detail in data)


def _reflection_json(r) -> dict | None:
    if r is None:
        return None
    return {"uniforms": [[u.name, u.type, u.block, u.offset, u.array_size, u.active]
                         for u in r.uniforms],
            "blocks": [[b.name, b.size, b.set, b.binding] for b in r.blocks],
            "samplers": [[s.name, s.type, s.set, s.binding] for s in r.samplers],
            "inputs": [[v.name, v.type, v.location, v.index] for v in r.inputs],
            "outputs": [[v.name, v.type, v.location, v.index] for v in r.outputs]}


def _reflection(data: dict | None):
    from .glslang import (
        ReflectedBlock,
        ReflectedSampler,
        ReflectedUniform,
        ReflectedVariable,
        Reflection,
    )

    if data is None:
        return None
    return Reflection(tuple(ReflectedUniform(*u) for u in data["uniforms"]),
                      tuple(ReflectedBlock(*b) for b in data["blocks"]),
                      tuple(ReflectedSampler(*s) for s in data["samplers"]),
                      tuple(ReflectedVariable(*v) for v in data["inputs"]),
                      tuple(ReflectedVariable(*v) for v in data["outputs"]))


def load_stage(text: str, ext: str, tname: str, args: tuple[str, ...], spirv: bool):
    """A stored glslang result (fxc.glslang._Result) for one stage, or None."""
    if _directory.get() is None:
        return None
    value = read_entry(_stage_key(text, ext, tname, args, spirv))
    if value is None:
        return None
    from .glslang import _Result

    try:
        blob = value["spirv"]
        result = _Result(bool(value["ok"]), _messages(value["messages"]),
                         None if blob is None else base64.b64decode(blob, validate=True),
                         _reflection(value["reflection"]))
        STATS["stage_hits"] += 1
        work_counts.add("stage_hits")
        return result
    except (KeyError, TypeError, ValueError):  # a valid entry of another shape: a miss
        STATS["damaged"] += 1
        return None


def store_stage(text: str, ext: str, tname: str, args: tuple[str, ...], spirv: bool,
                result) -> None:
    """Store a glslang result that had no tool problem (those are never cached)."""
    if _directory.get() is None or result.tool_problem is not None or result.extra:
        return
    write_entry(_stage_key(text, ext, tname, args, spirv), {
        "ok": result.ok, "messages": _messages_json(result.messages),
        "spirv": None if result.spirv is None else base64.b64encode(result.spirv).decode(),
        "reflection": _reflection_json(result.reflection)})


def load_validation(module_sha256: str, env: str):
    """A stored spirv-val result: (ok, messages), or None."""
    if _directory.get() is None:
        return None
    value = read_entry(key("spirv-val", module=module_sha256, env=env))
    try:
        return None if value is None else (bool(value["ok"]), _messages(value["messages"]))
    except (KeyError, TypeError, ValueError):
        STATS["damaged"] += 1
        return None


def store_validation(module_sha256: str, env: str, ok: bool, msgs) -> None:
    if _directory.get() is None:
        return
    write_entry(key("spirv-val", module=module_sha256, env=env),
                {"ok": ok, "messages": _messages_json(msgs)})


# --------------------------------------------------------------------------- generated texts


def text_key(spec: str) -> str | None:
    """A generated variant's entry name, None with no cache: its inputs (`spec`, the
    templates' context as `fxc.generate._text` spells it) and fxc's code id, which covers
    the templates, the profiles and the generator (an edited template in a checkout is not
    served the text of the one before). Found once for the lookup and the store."""
    if _directory.get() is None:
        return None
    from .code_id import code_id

    return key("text", code=code_id(), spec=spec)


def load_text(name: str | None) -> tuple[str, str] | None:
    """The (vertex, fragment) text stored under `name` (`text_key`'s), or None."""
    value = None if name is None else read_entry(name)
    if value is None:
        return None
    vertex, fragment = value.get("vertex"), value.get("fragment")
    if not isinstance(vertex, str) or not isinstance(fragment, str):
        STATS["damaged"] += 1  # a valid entry of another shape: a miss
        return None
    return vertex, fragment


def store_text(name: str | None, vertex: str, fragment: str) -> None:
    if name is not None:
        write_entry(name, {"vertex": vertex, "fragment": fragment})
