"""The code of the methods @dataclass writes for fxc's classes, kept across runs like a .pyc.

Why: @dataclass writes each class's `__init__`, `__repr__`, `__eq__`, `__hash__` and, for a
frozen one, `__setattr__`/`__delattr__` as Python source and compiles it when the class is
made, at import. A frozen class of six fields costs 0.84 ms, three quarters of it that
compiling, and fxc has about 130 dataclasses: 30-40 ms of every command's start (a third of
`fxc inspect` of a small document), every time, for the same source.

How: the dataclasses module calls the built-in `exec` by name, so `install` gives that
module a global `exec` of its own. For source whose globals are an fxc module's, it runs
the code object compiled from exactly that text, kept in a file beside the module's own
bytecode (its `__cached__` with `.dataclasses` for `.pyc`), compiling what is missing; any
other source (another library's dataclasses) goes to the built-in unchanged. Keyed on the
whole text, an entry cannot be stale: an edited class is a new text. `save` (the `fxc`
command before it leaves, atexit otherwise) rewrites the file of each module that missed,
with the entries its import used: a module makes all its classes when it is imported, so
the file stays what the module needs. Written the way Python writes bytecode: not under
-B / PYTHONDONTWRITEBYTECODE, atomically, silently not where the folder is read-only; a
file of another Python (its magic number) or a damaged one is ignored and replaced.
"""

from __future__ import annotations

import builtins
import marshal
import os
import sys
from importlib._bootstrap_external import MAGIC_NUMBER  # importlib.util's: 6 ms to import
from types import CodeType

_MAGIC = MAGIC_NUMBER + b"fxc-dataclass-code 1\n"
_SUFFIX = ".dataclasses"
_builtin_exec = builtins.exec


class _Table:
    """One module's entries: those in its file, those this process used."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.stored: dict[str, object] = _read(path)
        self.used: dict[str, object] = {}
        self.missed = False


_tables: dict[str, _Table] = {}  # by module bytecode path
STATS = {"compiled": 0, "cached": 0}


def _read(path: str) -> dict[str, object]:
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return {}
    if not data.startswith(_MAGIC):
        return {}
    try:
        table = marshal.loads(data[len(_MAGIC):])
    except (EOFError, ValueError, TypeError):
        return {}
    if not isinstance(table, dict):
        return {}
    return {k: v for k, v in table.items() if isinstance(k, str) and isinstance(v, CodeType)}


def _exec(source, globals=None, locals=None, **kwargs):  # noqa: A002 - exec's names
    """`exec` as the dataclasses module sees it."""
    if type(source) is str and type(globals) is dict and not kwargs:
        name, cached = globals.get("__name__"), globals.get("__cached__")
        if (isinstance(name, str) and (name == "fxc" or name.startswith("fxc."))
                and isinstance(cached, str) and cached.endswith(".pyc")):
            return _builtin_exec(_code(source, cached[:-4] + _SUFFIX), globals, locals)
    return _builtin_exec(source, globals, locals, **kwargs)


def _code(source: str, path: str):
    table = _tables.get(path)
    if table is None:
        table = _tables[path] = _Table(path)
    code = table.stored.get(source)
    if code is None:
        code = compile(source, "<string>", "exec")  # what exec(source) compiles
        table.missed = True
        STATS["compiled"] += 1
    else:
        STATS["cached"] += 1
    table.used[source] = code
    return code


def install() -> None:
    """Route dataclass method source through the cache (idempotent)."""
    import atexit
    import dataclasses

    if getattr(dataclasses, "exec", None) is not _exec:
        dataclasses.exec = _exec  # a module global: found before the built-in
        atexit.register(save)


def save() -> None:
    """Write the file of each module whose import compiled something (once: a second
    call writes only what was compiled since)."""
    if sys.dont_write_bytecode:
        return
    for table in _tables.values():
        if not table.missed:
            continue
        table.missed = False
        table.stored = dict(table.used)
        _write(table.path, _MAGIC + marshal.dumps(table.stored))


def _write(path: str, data: bytes) -> None:
    tmp = f"{path}.{os.getpid()}.tmp"
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except OSError:
        try:
            os.unlink(tmp)
        except OSError:
            pass
