"""What identifies this fxc: its version plus a digest of its code and data.

A build's states (`fxc.build`) and the persistent cache's generated texts
(`fxc.cache.load_text`) are keyed on it, so that whatever fxc changed (a release, an
edited module, template or profile in a checkout being worked on) is not served what an
older one made.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

from . import digest
from .resources import data_dir

_code_id: list[str] = []


def code_id() -> str:
    """fxc's version plus a digest of its code and data (templates, profiles): a rebuild
    of everything after fxc changed, in a release or in a checkout being worked on. (XXH3,
    `fxc.digest`, as the states' other digests: every build waits for this, and SHA-256
    of fxc's 0.9 MB was 3 of its 4 ms.)"""
    import fxc

    if not _code_id:
        _code_id.append(digest.of_parts(_code_parts(_roots()))[:16])
    return f"{fxc.__version__}+{_code_id[0]}"


def _roots() -> list[Path]:
    return [Path(__file__).parent] + [data_dir(n) for n in ("profiles", "templates")]


def code_stamp() -> tuple[tuple[str, int, int], ...]:
    """The files `code_id` reads, as they are now (path, size, mtime_ns), without reading
    them: what a long-lived process (`fxc worker`) compares to learn that fxc changed
    under it, for about a millisecond."""
    stamps = []
    for base in _roots():
        for _parts, path in _code_files(str(base)):
            try:
                st = os.stat(path)
            except OSError:
                continue
            stamps.append((path, st.st_size, st.st_mtime_ns))
    return tuple(stamps)


def _code_parts(roots: list[Path]) -> Iterator[bytes]:
    for base in roots:
        for parts, path in _code_files(str(base)):
            yield "/".join(parts).encode() + b"\0"
            with open(path, "rb") as f:
                yield f.read()


def _code_files(base: str) -> list[tuple[tuple[str, ...], str]]:
    """(path parts below `base`, path) of its files but bytecode and native modules, in
    the order Path sorts them (by parts). os.walk, not Path.rglob: the build's start waits
    for this, and rglob's Path objects made it 3.4 ms of 5 (now 0.6)."""
    found = []
    for here, folders, files in os.walk(base):
        folders[:] = [d for d in folders if d != "__pycache__"]
        rel = os.path.relpath(here, base)
        prefix = () if rel == "." else tuple(rel.split(os.sep))
        for name in files:
            path = os.path.join(here, name)
            if os.path.splitext(name)[1] not in (".pyc", ".so") and os.path.isfile(path):
                found.append(((*prefix, name), path))
    found.sort(key=lambda item: item[0])
    return found
