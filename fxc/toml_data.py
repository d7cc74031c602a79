"""fxc's TOML data files (the target profiles, the programmable path's tables), parsed once
and kept beside this module's bytecode (`fxc.pycache_files`), as Python keeps a .pyc.

Why: tomllib is pure Python. The profiles took 0.7-1.2 ms each to parse and states.toml
(33 KB) 5.4 ms, plus 3 ms to import tomllib, in every process that compiles; `fxc build`
parses the targets before its workers fork, where nothing runs beside it. Stored as
marshal data with the (mtime_ns, size) each file had, they read back in a few hundred
microseconds; a file edited since (another mtime or size) is parsed again, and a damaged
or missing store is only a miss.
"""

from __future__ import annotations

import marshal
from pathlib import Path

from . import pycache_files

_SUFFIX = ".toml-data"
# {path: ((mtime_ns, size), the data as marshal bytes)}, read once per process; bytes, so
# that each call gets objects of its own (a caller that changes them changes no other's)
_store: list[dict] = []


def _stored() -> dict:
    if not _store:
        found = pycache_files.read(pycache_files.path_for(globals(), _SUFFIX))
        _store.append(found if isinstance(found, dict) else {})
    return _store[0]


def load(path: Path) -> dict:
    """The TOML file at `path` as a dict (a new one at each call)."""
    key = str(path)
    stamp = pycache_files.stamp(key)
    stored = _stored()
    hit = stored.get(key)
    if isinstance(hit, tuple) and len(hit) == 2 and hit[0] == stamp:
        try:
            data = marshal.loads(hit[1])
        except (EOFError, ValueError, TypeError):
            data = None
        if isinstance(data, dict):
            return data
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib  # type: ignore[no-redef]
    with open(key, "rb") as f:
        data = tomllib.load(f)
    try:
        stored[key] = (stamp, marshal.dumps(data))
    except ValueError:  # a value marshal cannot keep (a TOML date): parsed each time
        return data
    pycache_files.write(pycache_files.path_for(globals(), _SUFFIX), stored)
    return data
