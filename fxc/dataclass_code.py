"""The code of the methods @dataclass writes for fxc's classes, kept across runs like a .pyc.

Why: @dataclass writes each class's `__init__`, `__repr__`, `__eq__`, `__hash__` and, for a
frozen one, `__setattr__`/`__delattr__` as Python source and compiles it when the class is
made, at import. A frozen class of six fields costs 0.84 ms, three quarters of it that
compiling, and fxc has about 130 dataclasses: 30-40 ms of every command's start (a third of
`fxc inspect` of a small document), every time, for the same source.

How: the dataclasses module calls the built-in `exec` by name, so `install` has that
module given a global `exec` of its own (at once if it is loaded, else as soon as its
first import has run: that import is 20 ms, inspect and re with it, which the `fxc`
command's glslang warm-up need not wait for). For source whose globals are an fxc module's, it runs
the code object compiled from exactly that text, kept in a file beside the module's own
bytecode (its `__cached__` with `.dataclasses` for `.pyc`), compiling what is missing; any
other source (another library's dataclasses) goes to the built-in unchanged. Keyed on the
whole text, an entry cannot be stale: an edited class is a new text. `save` (the `fxc`
command before it leaves, atexit otherwise) rewrites the file of each module that missed,
with the entries its import used: a module makes all its classes when it is imported, so
the file stays what the module needs (`fxc.pycache_files`: written as bytecode is, a
file of another Python or a damaged one ignored and replaced).
"""

from __future__ import annotations

import builtins
import sys
from types import CodeType

from . import pycache_files

_SUFFIX = ".dataclasses"
_builtin_exec = builtins.exec


class _Table:
    """One module's entries: those in its file, those this process used."""

    def __init__(self, path: str) -> None:
        self.path = path
        stored = pycache_files.read(path)
        self.stored: dict[str, CodeType] = (
            {k: v for k, v in stored.items() if isinstance(k, str) and isinstance(v, CodeType)}
            if isinstance(stored, dict) else {})
        self.used: dict[str, CodeType] = {}
        self.missed = False


_tables: dict[str, _Table] = {}  # by file
STATS = {"compiled": 0, "cached": 0}


def _exec(source, globals=None, locals=None, **kwargs):  # noqa: A002 - exec's names
    """`exec` as the dataclasses module sees it."""
    if type(source) is str and type(globals) is dict and not kwargs:
        name = globals.get("__name__")
        if isinstance(name, str) and (name == "fxc" or name.startswith("fxc.")):
            path = pycache_files.path_for(globals, _SUFFIX)
            if path:
                return _builtin_exec(_code(source, path), globals, locals)
    return _builtin_exec(source, globals, locals, **kwargs)


def _code(source: str, path: str) -> CodeType:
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


class _OnImport:
    """A finder that only watches for the dataclasses module's first import, to give it
    its `exec` as soon as it has run. It finds nothing itself (PathFinder does, as it
    would next), and leaves `sys.meta_path` once the module has run, not while the
    import system walks that list."""

    seen = False

    @classmethod
    def find_spec(cls, name, path=None, target=None):
        if name != "dataclasses" or cls.seen:
            return None
        cls.seen = True
        from importlib.machinery import PathFinder

        spec = PathFinder.find_spec(name, path, target)
        loader = getattr(spec, "loader", None)
        if loader is not None and hasattr(loader, "exec_module"):
            run = loader.exec_module

            def exec_module(module) -> None:
                run(module)
                _patch(module)
                if cls in sys.meta_path:
                    sys.meta_path.remove(cls)

            loader.exec_module = exec_module  # this spec's own loader
        return spec


def _patch(dataclasses) -> None:
    if getattr(dataclasses, "exec", None) is not _exec:
        dataclasses.exec = _exec  # a module global: found before the built-in


def install() -> None:
    """Route fxc's dataclass method source through the cache (idempotent): now if the
    dataclasses module is loaded, else when it is."""
    import atexit

    if "dataclasses" in sys.modules:
        _patch(sys.modules["dataclasses"])
    elif _OnImport not in sys.meta_path:
        sys.meta_path.insert(0, _OnImport)
    else:
        return
    atexit.register(save)


def save() -> None:
    """Write the file of each module whose import compiled something (once: a second
    call writes only what was compiled since; `pycache_files.write` honours -B)."""
    for table in _tables.values():
        if table.missed:
            table.missed = False
            table.stored = dict(table.used)
            pycache_files.write(table.path, table.stored)
