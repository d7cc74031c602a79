"""How many stages a block of work compiled, or read back from the cache: per block.

`fxc.glslang.RUNS` and `fxc.cache.STATS` count for the whole process. A build read them
before and after it ran, and so counted in its summary ("N compiled, M from cache") the
compiles of any other thread of the process: a pipeline building two OUTDIRs at once
from a thread pool got each build's counts wrong. A build now counts into its own
`Counter` (`counting`), which the places that compile or hit the cache add to (`add`)
through the context: glslang's compile threads run in copies of their caller's
(`fxc.glslang.prefetch`), so what they compile counts for the block that asked.

A stage this process already had in memory (`fxc.glslang`'s, from an earlier build of a
pipeline that builds again: a watch loop, a second OUTDIR) was counted as neither: the
second build said "0 compiled, 0 from cache" for the 430 documents it built. It counts
as from the cache now, once per stage and block (`reused`): a build asks for one stage
several times, and a stage it compiled or read from disk itself is counted as that.
"""

from __future__ import annotations

import contextlib
import contextvars
import threading
from collections import Counter
from collections.abc import Iterator

#: The counters of the blocks running in this context, innermost last.
_ACTIVE: contextvars.ContextVar[tuple[Counter, ...]] = contextvars.ContextVar(
    "fxc_work_counts", default=())


#: `counts[name] += 1` is a read and a write: two compile threads of one block (they
#: share its counter) could lose one of their adds between them.
_LOCK = threading.Lock()


class Counts(Counter):
    """A block's counts, and the stages it has met (`met`, `reused`)."""

    def __init__(self) -> None:
        super().__init__()
        self.stages: set = set()


def add(name: str) -> None:
    """One more `name` (a tool's name, "native glslang", "stage_hits") for every block
    counting in this context."""
    active = _ACTIVE.get()
    if active:
        with _LOCK:
            for counts in active:
                counts[name] += 1


def met(stage: object) -> None:
    """`stage` (a key: fxc.glslang's) was compiled or read from the persistent cache for
    every block counting in this context (counted as such): not `reused` then."""
    active = _ACTIVE.get()
    if active:
        with _LOCK:
            for counts in active:
                counts.stages.add(stage)


def reused(stage: object) -> None:
    """`stage` came from this process's memory: one more from the cache for each block
    counting here that has not met it yet."""
    active = _ACTIVE.get()
    if active:
        with _LOCK:
            for counts in active:
                if stage not in counts.stages:
                    counts.stages.add(stage)
                    counts["memory_hits"] += 1


@contextlib.contextmanager
def counting() -> Iterator[Counts]:
    """A counter of what is done in this block (and the threads it hands work to)."""
    counts = Counts()
    token = _ACTIVE.set((*_ACTIVE.get(), counts))
    try:
        yield counts
    finally:
        _ACTIVE.reset(token)


def compiled(counts: Counter) -> int:
    """The stages glslang compiled (in this process or as a tool) among `counts`."""
    return counts["glslangValidator"] + counts["native glslang"]


def from_cache(counts: Counter) -> int:
    """The stage results read back from the persistent cache among `counts`, and those
    this process had in memory that the block did not compile or read itself."""
    return counts["stage_hits"] + counts["memory_hits"]
