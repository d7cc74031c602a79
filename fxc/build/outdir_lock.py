"""One `fxc build` per OUTDIR at a time: a second one waits for the first, as Cargo does
with its target folder ("Blocking waiting for file lock on build directory").

Why: two builds writing one OUTDIR at once (an editor's build-on-save beside one in a
terminal, two CI steps) each replace whole files, but each also prunes what its own
targets do not name and writes its own state last. Measured before this lock, two
concurrent builds of the CTS corpus into one OUTDIR, one `--target vulkan` and one of
all targets: in 3 of 4 tries manifests named shader files the other build had just
pruned (12 to 1,194 of 4,656), and a state of one build over a tree of the other can
leave that so until an input changes. Waiting costs the second build the first one's
time; it then finds what the first built up to date.

`flock` on a file in OUTDIR, not a pid file: the kernel releases it when its holder
exits, however it exits (`kill -9`, the OOM killer), so no stale lock is ever left to
clear by hand. It is held by the open file, which the workers inherit when they fork:
a build's lock lasts until its last worker is gone. Where there is no `flock` (Windows)
or the file system refuses it (some network mounts), or OUTDIR cannot be written (each
write then fails with its own FXC117), the build goes on unlocked, as before.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

try:
    import fcntl
except ImportError:  # no flock (Windows): one build at a time is the user's to keep
    fcntl = None  # type: ignore[assignment]

#: In OUTDIR, beside index.json: empty (a pid in it would make two identical builds'
#: OUTDIRs differ); who holds it is the kernel's to know (`fuser`, `lsof`).
LOCK = ".fxc-build.lock"


@contextmanager
def exclusive(outdir: Path, waiting: Callable[[], None] | None = None) -> Iterator[bool]:
    """Hold OUTDIR's lock for the duration; `waiting` is called once before blocking when
    another build holds it. Yields whether this build had to wait (then OUTDIR holds what
    that build wrote, whatever it was before)."""
    fd = _open(outdir)
    if fd is None:
        yield False
        return
    try:
        yield _lock(fd, waiting)
    finally:
        os.close(fd)


def _open(outdir: Path) -> int | None:
    """The lock file, made when missing; None: no lock to take here."""
    if fcntl is None:
        return None
    try:  # read-only: flock needs no more, and another user's lock file (0644 by the
        # umask) in a shared OUTDIR opens so too
        return os.open(os.path.join(outdir, LOCK), os.O_RDONLY | os.O_CREAT | os.O_CLOEXEC,
                       0o666)
    except OSError:  # an OUTDIR this build may not write: nothing to keep another from
        return None


def _lock(fd: int, waiting: Callable[[], None] | None) -> bool:
    """Lock `fd`, waiting for another holder; whether there was one."""
    assert fcntl is not None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except BlockingIOError:
        pass
    except OSError:  # a file system without locks: unlocked, as before
        return False
    if waiting is not None:
        waiting()
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # Ctrl-C here: KeyboardInterrupt, as anywhere
    except OSError:
        pass
    return True
