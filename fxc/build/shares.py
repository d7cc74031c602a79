"""Which stale documents a build worker gets next: contiguous runs of similar documents.

Each worker generates, compiles (or reads from the cache) and encodes every program its
documents use once for itself, so a program two workers both meet costs twice. Handing
chunks from the front of one queue in turn interleaves the input: each worker meets
nearly every program. Here the documents are put in a locality order and cut into one
contiguous range per worker; a worker takes its chunks from the front of its own range,
and one whose range is done takes from the back of the longest other range, so the
workers still finish together, and each one's documents stay neighbours.

The locality order puts documents of one file name next to each other (then by path):
the same asset in several versions, platforms or copies, which use the same programs,
like the conformance suite's 1.4.1 and 1.5 trees of every case. Measured on that corpus
(430 documents, 145 programs), summed over the workers: turns at one queue in input
order 217 programs for 2 workers, 313 for 4, 667 for 16; these ranges 178, 223, 340. The
order changes only who builds what: every document's output, the index and the
diagnostics are the same.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

from . import Stale

#: Documents handed to a worker at a time: small enough to balance, large enough that
#: the distinct texts of a chunk still share their compiles.
MAX_CHUNK = 16


def locality_key(s: Stale) -> tuple[str, str]:
    """Documents of one name together, then in path order."""
    return s.rel.rpartition("/")[2].lower(), s.rel


class Shares:
    """The documents not given to a worker yet: one contiguous range per worker slot."""

    def __init__(self, stale: Iterable[Stale], slots: int) -> None:
        ordered = sorted(stale, key=locality_key)
        slots = max(1, slots)
        cut = [len(ordered) * i // slots for i in range(slots + 1)]
        self.ranges = [deque(ordered[a:b]) for a, b in zip(cut, cut[1:])]
        self.suspects: deque[Stale] = deque()  # each a share of its own (`alone`)

    def __len__(self) -> int:
        return sum(len(r) for r in self.ranges) + len(self.suspects)

    def take(self, slot: int, workers: int) -> list[Stale] | None:
        """The next chunk for the worker in `slot`: a share of what is left that shrinks
        as the build nears its end (at most MAX_CHUNK, a quarter of each of the
        `workers`' share of the rest), so the workers finish together instead of one
        waiting on another's last chunk; None when nothing is left."""
        if self.suspects:
            return [self.suspects.popleft()]
        left = len(self)
        if not left:
            return None
        size = max(1, min(MAX_CHUNK, left // (max(workers, 1) * 4)))
        own = self.ranges[slot % len(self.ranges)]
        if own:
            return [own.popleft() for _ in range(min(size, len(own)))]
        other = max(self.ranges, key=len)  # its owner goes on from the front
        chunk = [other.pop() for _ in range(min(size, len(other)))]
        return chunk[::-1]

    def give_back(self, slot: int, docs: list[Stale]) -> None:
        """Documents a worker was given and did not build: first in its slot's range."""
        self.ranges[slot % len(self.ranges)].extendleft(reversed(docs))

    def alone(self, docs: list[Stale]) -> None:
        """The documents of a share a worker died or raised in: given out before the
        others, each as a share of its own."""
        self.suspects.extend(docs)

    def left(self) -> list[Stale]:
        """What is left, in input order."""
        return sorted((s for r in [*self.ranges, self.suspects] for s in r), key=lambda s: s.k)
