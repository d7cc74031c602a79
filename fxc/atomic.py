"""Whole files only: every output fxc writes goes through a temporary file and os.replace.

A reader, a build engine or a run killed part-way (`kill -9`, a full disk) sees the old
file or the new one, never half of either. Two runs writing one folder at once each
replace whole files (the last one wins per file); nothing is locked. A temporary file is
named after the file it will become and the process writing it
(`.manifest.json.<pid>.<random>.tmp`), so a later run can remove the ones a killed
process left (`remove_stale`) without touching those of a run still going.
"""

from __future__ import annotations

import errno
import filecmp
import itertools
import os
import re
import stat
from pathlib import Path
from typing import BinaryIO

_TEMP = re.compile(r"^\..+\.(\d+)\.[^.]+\.tmp$")  # .<name>.<pid>.<random>.tmp


def check_replaceable(path: str | Path) -> os.stat_result | None:
    """Refuse to replace anything but a regular file (or a link, or nothing); what is
    there now (`os.lstat`), None when nothing is."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode)):
        # os.replace would swap a FIFO or a device node (as root: -o /dev/null) for a file
        raise OSError(errno.EEXIST, "exists and is not a regular file (a device, FIFO, "
                      "socket or folder); refused", str(path))
    return st


def make_folder(path: str | Path) -> None:
    """`path` and its parents as folders (there already is fine). OSError where one cannot
    be, as os.makedirs says it, except a file (or anything but a folder) standing at
    `path` itself, which os.makedirs calls only "File exists": that is said plainly."""
    try:
        os.makedirs(path, exist_ok=True)
    except FileExistsError:
        raise NotADirectoryError(errno.ENOTDIR, "exists and is not a folder",
                                 str(path)) from None


_CREATE = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)


def temporary_for(path: Path) -> tuple[str, BinaryIO]:
    """A new temporary file beside `path`, open for writing, with the mode the finished
    file keeps: what a new file gets here (0666 less the umask, as a compiler's or `cp`'s
    outputs; fxc once set 0644 whatever the umask said, a system call per file). Named by
    hand, not by `tempfile.mkstemp` (which also makes it 0600), which costs several times
    the system call in Python (a build writes thousands); its folder is made only when
    missing, for the same reason."""
    tmp, fd = _open_temporary(path)
    # a buffer size given: no isatty and fstat to choose one (a build opens thousands)
    return tmp, os.fdopen(fd, "wb", buffering=1 << 16)


def _open_temporary(path: str | Path, folder: str | Path | None = None) -> tuple[str, int]:
    """`temporary_for`'s file as a descriptor (in `folder` when given, else beside `path`)."""
    made = False
    for _ in range(100):
        tmp = _temporary_name(path, folder)
        try:
            return tmp, os.open(tmp, _CREATE, 0o666)  # less the umask
        except FileExistsError:
            continue
        except FileNotFoundError:
            if made:
                raise
            os.makedirs(os.path.dirname(tmp), exist_ok=True)
            made = True
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(path))


class _Names:
    """This process's part of a temporary's name: its pid and a random token drawn once,
    then a count (a build names thousands; a getpid and a getrandom each were two of the
    nine system calls of writing a small file). Drawn again in a forked child, which has
    a pid of its own; the token keeps a reused pid's names apart from what its killed
    owner left."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.prefix = f"{os.getpid()}.{os.urandom(4).hex()}"
        self.count = itertools.count()

    def next(self) -> str:
        return f"{self.prefix}{next(self.count):x}"


_NAMES = _Names()
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_NAMES.reset)


def _temporary_name(path: str | Path, folder: str | Path | None = None) -> str:
    """`.<name>.<pid>.<random>.tmp` beside `path` (or in `folder`): what `remove_stale`
    knows (`_TEMP`)."""
    beside, name = os.path.split(os.fspath(path))
    return f"{os.fspath(folder) if folder is not None else beside or '.'}/.{name}." \
           f"{_NAMES.next()}.tmp"


def writable_folder(folder: str | Path) -> None:
    """`folder` made where it is missing, and a file made and removed in it: OSError (as
    `make_folder` or the file's creation says it) where a run could write nothing there.
    What a command asks of the one folder all its outputs go to (`fxc preview --out-dir`,
    a lint report's), before the work, so that one cause is one error."""
    make_folder(folder)
    check_writable(folder)


def check_writable(folder: str | Path) -> None:
    """OSError (as creating a file says it) where no file can be made in `folder`, an
    existing folder: a read-only mount, another user's folder. Asked by a batch before it
    builds anything, so that one cause is one error, not one per document after all of
    them were compiled. A temporary file is made and removed, not `os.access` asked,
    which says yes where the server refuses (NFS squashing root, a FUSE mount); it is
    named like the others, so a run killed between the two leaves what `remove_stale`
    sweeps."""
    tmp, fd = _open_temporary(os.path.join(os.fspath(folder), ".fxc-write-check"))
    os.close(fd)
    discard(tmp)


def discard(tmp: str) -> None:
    try:
        os.unlink(tmp)
    except OSError:
        pass


def write_atomic(path: str | Path, data: bytes, *, temp_folder: str | Path | None = None,
                 fresh: bool = False) -> None:
    """Write `data` to `path` via a temporary file in the same directory and os.replace.

    An identical existing file is left alone (its mtime too), which keeps incremental
    builds quiet. (Descriptors, not file objects: a build writes thousands of small
    files, and a Python file object costs more than the system calls.) `temp_folder`: the
    temporary goes there instead, on the same file system (the cache's: one small
    folder to sweep of killed writers' temporaries, not every entry folder); `path`'s
    folder is made when missing. `fresh`: `path`'s folder was made by this process just
    now (`fxc build`'s new trees), so nothing is there to keep or to refuse: the lstat
    that finds nothing (an exception raised and caught, a tenth of writing a small file)
    is not made.
    """
    if not fresh and _unchanged_file(path, data):
        return
    tmp, fd = _open_temporary(path, temp_folder)
    try:
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
        finally:
            os.close(fd)
        try:
            os.replace(tmp, path)
        except FileNotFoundError:
            if temp_folder is None:
                raise
            os.makedirs(os.path.dirname(path) or ".", exist_ok=True)  # its folder's first
            os.replace(tmp, path)
    except BaseException:
        discard(tmp)
        raise


def _unchanged_file(path: str | Path, data: bytes) -> bool:
    """Whether `path` holds `data` already; OSError when it is not a file to replace."""
    st = check_replaceable(path)
    try:
        if st is not None and stat.S_ISLNK(st.st_mode):
            st = os.stat(path)  # what the link names
        return st is not None and stat.S_ISREG(st.st_mode) and st.st_size == len(data) \
            and Path(path).read_bytes() == data
    except OSError:
        return False


def link_atomic(first: str | Path, path: str | Path) -> None:
    """`path` as a hard link to `first`, a whole file already written (a build writes one
    shader into many document trees: one inode, one write), atomically like write_atomic;
    a copy of `first`'s bytes where links are not possible."""
    try:
        os.link(first, path)  # a new name: whole at once (one system call, the common case)
        return
    except FileNotFoundError:
        if not os.path.exists(first):
            raise
        os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
        return link_atomic(first, path)
    except FileExistsError:
        pass
    except OSError:  # no links here (another file system, EPERM, EMLINK): a copy
        write_atomic(path, Path(first).read_bytes())
        return
    check_replaceable(path)
    try:
        if os.path.samefile(first, path) or filecmp.cmp(first, path, shallow=False):
            return  # already this file, or the same bytes: left alone, its mtime too
    except OSError:
        pass
    tmp = _temporary_name(path)
    try:
        os.link(first, tmp)
    except OSError:
        write_atomic(path, Path(first).read_bytes())
        return
    try:
        os.replace(tmp, path)
    except BaseException:
        discard(tmp)
        raise


def remove_stale(folder: Path) -> int:
    """Remove the temporary files of processes that no longer run; how many went."""
    removed = 0
    try:
        names = os.listdir(folder)
    except OSError:
        return 0
    for name in names:
        m = _TEMP.match(name)
        if m is None or _alive(int(m.group(1))):
            continue
        try:
            os.unlink(folder / name)
            removed += 1
        except OSError:
            pass
    return removed


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's: alive
        return True
    except OverflowError:
        return False
    return True
