"""Files fxc keeps beside a module's bytecode, the way Python keeps the .pyc itself.

What fxc works out again in every process and that only its own code and data decide (the
code of the dataclasses' methods, `fxc.dataclass_code`; the warm-up's glslang jobs,
`fxc.glslang_warm`) is kept in `<the module's __cached__ less .pyc><suffix>`: marshal
data after Python's magic number, so a file of another Python is not read; a damaged or
missing one is None (the caller works it out again and rewrites it). Written as Python
writes bytecode: not under -B / PYTHONDONTWRITEBYTECODE, atomically (`fxc.atomic`), and
silently not where the folder cannot be written.
"""

from __future__ import annotations

import marshal
import os
import sys
from importlib._bootstrap_external import MAGIC_NUMBER  # importlib.util's: 6 ms to import

_MAGIC = MAGIC_NUMBER + b"fxc-pycache 1\n"


def path_for(module_globals: dict, suffix: str) -> str | None:
    """The file for the module whose globals these are, or None (no bytecode path)."""
    cached = module_globals.get("__cached__")
    if isinstance(cached, str) and cached.endswith(".pyc"):
        return cached[:-4] + suffix
    return None


def stamp(path: str | os.PathLike) -> tuple[int, int]:
    """What tells a source file changed since data was worked out from it: its
    (mtime_ns, size), kept with that data (OSError when it cannot be stat'ed)."""
    st = os.stat(path)
    return st.st_mtime_ns, st.st_size


def read(path: str | None) -> object | None:
    if path is None:
        return None
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return None
    if not data.startswith(_MAGIC):
        return None
    try:
        return marshal.loads(data[len(_MAGIC):])
    except (EOFError, ValueError, TypeError):
        return None


def write(path: str | None, value: object) -> None:
    if path is None or sys.dont_write_bytecode:
        return
    from .atomic import write_atomic  # only when there is something to write: not at start-up

    try:
        write_atomic(path, _MAGIC + marshal.dumps(value))
    except OSError:
        pass  # a read-only or missing folder, as Python's own bytecode
