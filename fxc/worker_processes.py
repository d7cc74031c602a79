"""What `fxc build -j` and `fxc lint -j` share about their forked worker processes: how
many to start, how a worker ends with its parent, and how its end is told.

A module of its own, importing nothing heavy, so that a command deciding whether to fork
at all (a lint of one file: none) pays nothing for the answer.
"""

from __future__ import annotations

import os
import signal
import sys

from . import glslang_warm

PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def workers_for(jobs: int | None, items: int, least: int) -> int:
    """How many worker processes `items` documents with `-j jobs` (None: one per CPU) are
    given, each at least `least` of them (fewer are not worth a worker's start); 1: none,
    the parent does them."""
    jobs = jobs or glslang_warm.cpus()
    if jobs < 2 or sys.platform != "linux":  # Linux: fork is there
        return 1
    return max(1, min(jobs, items // least))


def die_with_parent(parent: int) -> None:
    """A worker must not outlive its build. A parent killed with SIGKILL (a build engine's
    or CI's timeout, the OOM killer) cannot stop its workers: they went on writing into
    OUTDIR, then waited forever for their next documents, holding the build's stdout and
    stderr open, so whoever read those to the end (a pipeline's `subprocess.run`, ninja)
    waited forever too. The kernel kills the worker when the parent goes (Linux, where
    workers are used; strictly, when the thread that forked it ends: the one running the
    build, which joins its workers first); a parent gone before this call is seen by
    `getppid`. Where prctl is refused (a seccomp sandbox) or ctypes is missing (a Python
    without libffi), the worker still ends at its next message to the parent, its pipe's
    other end closed."""
    try:
        import ctypes  # imported by the parent before it forks: no cost here
    except ImportError:
        ctypes = None
    if ctypes is not None:
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            arg = ctypes.c_ulong  # prctl(int option, unsigned long arg2, ...): registers
            libc.prctl(PR_SET_PDEATHSIG, arg(signal.SIGKILL), arg(0), arg(0), arg(0))
        except (OSError, AttributeError):  # no C library to load, or no prctl in it
            pass
    if os.getppid() != parent:
        os._exit(1)


def ended(exitcode: int | None) -> str:
    """How a worker process ended, as its documents' FXC090 tells it."""
    if exitcode is not None and exitcode < 0:
        return f"stopped by signal {-exitcode}"
    return f"exited with status {exitcode}"
