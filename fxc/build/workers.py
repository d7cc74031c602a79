"""`fxc build -j N`: the stale documents of a build spread over N worker processes.

Why processes and not only glslang's threads: in a build of many documents most of the
time is Python (reading, resolving, generating, writing each document's tree, depfile and
state), which holds the GIL; threads overlap glslang only. A document's output does not
depend on which worker builds it (its tree is what `fxc compile` writes for it alone), so
every N gives the same files; the parent takes the results back in the documents' order,
so the index, the diagnostics and the exit status are the same too.

Workers are forked (fxc already imported, the configuration and limits in place, no
threads running yet) and fed chunks of documents as they ask, so a slow document does not
hold the others back. Where fork is not the platform's way (Windows, macOS), one process
builds everything. A worker that dies (a native library crashing on a hostile input, the
kernel's OOM killer) costs only the document it was on: it gets FXC090, writes no state,
so the next build tries it again; the rest of its chunk goes to another worker.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .. import cache, glslang
from ..diagnostics import make
from ..model import Diagnostic
from . import DocumentResult, _Pending, _read_stale, _record, _stage_runs

#: Fewer stale documents a worker than this are not worth its start (its own glslang
#: symbol tables, its own generated variants): they are built in the parent.
MIN_DOCUMENTS = 8
#: Documents handed to a worker at a time: small enough to balance, large enough that
#: the distinct texts of a chunk still share their compiles.
MAX_CHUNK = 16

Stale = tuple[int, Path, str]  # its place among the inputs, its path, its folder in OUTDIR
Finished = Callable[[int, DocumentResult], None]


def workers_for(jobs: int | None, stale: int) -> int:
    """How many worker processes a build of `stale` documents with `-j jobs` (None: one
    per CPU) uses; 1: none, the parent builds them."""
    jobs = jobs or _cpus()
    if jobs < 2 or sys.platform != "linux" or "fork" not in \
            multiprocessing.get_all_start_methods():
        return 1
    return max(1, min(jobs, stale // MIN_DOCUMENTS))


@dataclass
class Totals:
    """What the workers did, summed: for the build's summary and notes."""

    compiled: int = 0
    from_cache: int = 0
    notes: dict[Diagnostic, None] = field(default_factory=dict)  # about the run
    doc_notes: dict[int, list[Diagnostic]] = field(default_factory=dict)  # by input place

    def ordered_notes(self) -> list[Diagnostic]:
        """Each document's notes in input order, then the runs' (as one process has them)."""
        out = dict.fromkeys(d for k in sorted(self.doc_notes) for d in self.doc_notes[k])
        out.update(self.notes)
        return list(out)


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _chunks(stale: list[Stale], workers: int) -> deque[list[Stale]]:
    size = max(1, min(MAX_CHUNK, len(stale) // (workers * 4)))
    return deque(stale[i:i + size] for i in range(0, len(stale), size))


def _work(conn, root: Path, outdir: Path, targets: list[str], config: dict,
          warm_up: bool) -> None:
    """A worker: build each chunk the parent sends, one message per document as it is
    done, then one for the chunk; until the parent sends None."""
    from ..compile import compile_each

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the build
    glslang.set_workers(1)  # the other cores are the other workers'
    if warm_up:
        glslang.warm_up(targets)
    while True:
        chunk = conn.recv()
        if chunk is None:
            return
        runs, hits = _stage_runs(), cache.STATS["stage_hits"]
        pending: dict[int, _Pending] = {}

        def done(out, pending=pending) -> None:
            p = pending.pop(out.index)
            res, notes = _record(p, out, config)
            conn.send(("document", p.k, res, notes))

        try:
            notes = compile_each(_read_stale(chunk, root, pending),
                                 lambda n, _s, pending=pending: outdir / pending[n].rel,
                                 targets, done)
        except Exception as exc:  # noqa: BLE001 - a bug: the parent reports it per document
            conn.send(("failed", f"{type(exc).__name__}: {exc}"))
            continue
        conn.send(("chunk", notes, _stage_runs() - runs, cache.STATS["stage_hits"] - hits))


@dataclass
class _Worker:
    process: multiprocessing.process.BaseProcess
    conn: object
    chunk: list[Stale] = field(default_factory=list)  # what it has not reported yet


class _Pool:
    """The parent's side: start workers, feed them chunks, take their results."""

    def __init__(self, stale: list[Stale], n: int, args: tuple, finished: Finished) -> None:
        self.ctx = multiprocessing.get_context("fork")
        glslang.warmed()  # no glslang thread may be running in a process that forks
        # imported once here, not once per worker (Jinja2, the generator, the readers,
        # the hand-written path: 0.1-0.2 s each worker would spend before its first document)
        from .. import compile, pipeline, programmable  # noqa: F401
        self.chunks = _chunks(stale, n)
        self.args = args
        self.finished = finished
        self.totals = Totals()
        self.live: list[_Worker] = []
        for _ in range(min(n, len(self.chunks))):
            self._start()

    def _start(self) -> None:
        mine, theirs = self.ctx.Pipe()
        proc = self.ctx.Process(target=_work, args=(theirs, *self.args), daemon=True)
        proc.start()
        theirs.close()  # only the worker holds its end: its death is EOF here
        w = _Worker(proc, mine)
        self.live.append(w)
        self._feed(w)

    def _feed(self, w: _Worker) -> None:
        w.chunk = self.chunks.popleft() if self.chunks else []
        w.conn.send(w.chunk or None)

    def run(self) -> Totals:
        from multiprocessing.connection import wait

        try:
            while self.live:
                for conn in wait([w.conn for w in self.live]):
                    w = next(w for w in self.live if w.conn is conn)
                    self._take(w)
        finally:
            for w in self.live:
                w.process.terminate()
            for w in self.live:
                w.process.join()
        return self.totals

    def _take(self, w: _Worker) -> None:
        try:
            msg = w.conn.recv()
        except (EOFError, OSError):
            return self._died(w)
        if msg[0] == "document":
            _, k, res, notes = msg
            w.chunk = [s for s in w.chunk if s[0] != k]
            self.totals.doc_notes[k] = notes
            self.finished(k, res)
            return None
        if msg[0] == "failed":
            self._lost(w.chunk, f"raised {msg[1]}")
        else:
            self._lost(w.chunk, "did not report it")  # none, unless compile_each has a bug
            _, notes, compiled, hits = msg
            self.totals.notes.update(dict.fromkeys(notes))
            self.totals.compiled += compiled
            self.totals.from_cache += hits
        w.chunk = []
        if not self.chunks:
            w.conn.send(None)
            w.process.join()
            w.conn.close()
            self.live.remove(w)
        else:
            self._feed(w)
        return None

    def _died(self, w: _Worker) -> None:
        w.process.join()
        self.live.remove(w)
        w.conn.close()
        code = w.process.exitcode
        how = (f"stopped by signal {-code}" if code is not None and code < 0
               else f"exited with status {code}")
        if w.chunk:  # the first unreported document is the one it was on
            self._lost(w.chunk[:1], how)
            if w.chunk[1:]:
                self.chunks.appendleft(w.chunk[1:])
        if self.chunks:
            self._start()

    def _lost(self, docs: list[Stale], how: str) -> None:
        for k, _path, rel in docs:
            d = make("error", "FXC090", f"internal error: the worker process building this "
                     f"document {how}; its output was not updated (the next build tries "
                     "again); please report it with this input", file=rel)
            self.finished(k, DocumentResult(rel, f"{rel}/manifest.json", True, 0, (), (d,)))


def build_in_workers(stale: list[Stale], n: int, root: Path, outdir: Path,
                     targets: list[str], config: dict, finished: Finished, *,
                     warm_up: bool = False) -> Totals:
    """Build the `stale` documents in `n` worker processes; `finished` is called in the
    parent as each is done (in the order they finish: the caller orders by input place).
    `warm_up`: each worker builds glslang's tables while it reads (`glslang.warm_up`)."""
    return _Pool(stale, n, (root, outdir, targets, config, warm_up), finished).run()
