"""`fxc lint -j N`: a lint's documents, chunk by chunk, over N worker processes.

Why: nine tenths of a lint is reading, resolving and compiling its documents
(`fxc.lint.run._chunk`), Python that holds the GIL, so glslang's threads alone left a CI
runner's other cores idle: the CTS corpus twelve times over (5,136 documents) took 12 s
on one core of two. A chunk's findings do not depend on which process makes them (a
chunk starts from what the documents say, not from what the process saw before: the
reports are the same for any chunk size, and with any -j), and the parent takes the
chunks back in input order, so the report, the exit status and the baseline are the same
as with `-j 1`.

Workers are forked as `fxc build`'s are (`fxc.build.workers`: fxc imported, glslang's
tables built, the parent's objects out of the collector's sight), are given a chunk at a
time as they finish one, and send back what the report takes of it (`run.Chunk`: the
documents' names, labels and diagnostics, not the resolved documents). A worker that
dies (a native library crashing on a hostile input, the OOM killer) or raises costs only
the document it was on: its chunk is linted again a document at a time, each in a process
of its own, and a document that kills or raises again is an FXC090 finding of its own;
the other documents' findings are all there. Where fork is not the platform's way, or the
documents are few, the lint runs in this process.
"""

from __future__ import annotations

import gc
import os
import selectors
import signal
from collections.abc import Callable, Iterator
from pathlib import Path

from .. import glslang, worker_processes
from ..diagnostics import make
from . import run

#: Fewer documents per worker than this are not worth its start: linted here.
MIN_DOCUMENTS = 8
#: Chunks per worker at least, where the documents are few enough to cut finer than
#: `run.CHUNK_DOCUMENTS`: the workers then finish together.
CHUNKS_PER_WORKER = 8

LintChunk = Callable[[list[Path]], "run.Chunk"]
Named = Callable[[Path], str]  # an input's name as its findings give it


def workers_for(jobs: int | None, documents: int) -> int:
    """How many worker processes a lint of `documents` with `-j jobs` (None: one per
    CPU) uses; 1: none, this process lints them."""
    return worker_processes.workers_for(jobs, documents, MIN_DOCUMENTS)


def chunks_linted(inputs: list[Path], lint_chunk: LintChunk, jobs: int | None,
                  named: Named, prepare: Callable[[], None] = lambda: None
                  ) -> Iterator[run.Chunk]:
    """Each chunk of `inputs` linted (`lint_chunk`), in input order, by `jobs` processes
    (`named`: what a document a bug cost is called in its FXC090; `prepare`: what every
    worker would do first, done once here before they fork)."""
    n = workers_for(jobs, len(inputs))
    size = run.CHUNK_DOCUMENTS
    if n >= 2:
        size = max(1, min(size, -(-len(inputs) // (n * CHUNKS_PER_WORKER))))
    chunks = [inputs[lo:lo + size] for lo in range(0, len(inputs), size)]
    if n < 2:
        yield from map(lint_chunk, chunks)
        return
    prepare()
    yield from _Pool(chunks, lint_chunk, named, min(n, len(chunks))).results()


def _work(conn, chunks: list[list[Path]], lint_chunk: LintChunk, parent: int,
          inherited: list) -> None:
    """A worker: a chunk index from the parent, its chunk linted back, until None."""
    worker_processes.die_with_parent(parent)
    for c in inherited:
        c.close()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the lint
    if glslang.backend() == "native":
        glslang.set_workers(1)  # the other cores are the other workers'
    try:
        while (i := conn.recv()) is not None:
            try:
                conn.send(("ok", i, lint_chunk(chunks[i])))
            except Exception as exc:  # noqa: BLE001 - a bug: the parent isolates it
                conn.send(("failed", i, f"{type(exc).__name__}: {exc}"))
    except (EOFError, BrokenPipeError, ConnectionResetError):
        os._exit(1)  # the parent is gone


class _Pool:
    """The parent's side: workers started, fed chunk indices, their chunks taken back."""

    def __init__(self, chunks: list[list[Path]], lint_chunk: LintChunk, named: Named,
                 n: int) -> None:
        import multiprocessing  # here: a lint of a file or two (a pre-commit hook) has none

        self.ctx = multiprocessing.get_context("fork")
        self.chunks, self.lint_chunk, self.named = chunks, lint_chunk, named
        self.exiting: list = []  # workers told to end: joined when the lint is done
        self.next = 0  # the first chunk no worker was given
        self.done: dict[int, run.Chunk] = {}  # linted, not yet taken in order
        self.live: dict[object, tuple[object, int]] = {}  # conn -> (process, its chunk)
        self.selector = selectors.PollSelector()
        glslang.warmed()  # no glslang thread may run in a process that forks
        gc.freeze()  # the parent's objects: not copied into each worker by its collector
        try:
            for _ in range(n):
                self._start()
        finally:
            gc.unfreeze()

    def _start(self) -> None:
        """One more worker, given the next chunk (none left: not started)."""
        if self.next >= len(self.chunks):
            return
        mine, theirs = self.ctx.Pipe()
        proc = self.ctx.Process(target=_work, daemon=True, args=(
            theirs, self.chunks, self.lint_chunk, os.getpid(), [mine, *self.live]))
        try:
            proc.start()
        except OSError:  # fork failed (a process limit, no memory): the others go on,
            mine.close()  # or this process lints what is left (`results`)
            theirs.close()
            return
        theirs.close()  # only the worker holds its end: its death is EOF here
        self.selector.register(mine, selectors.EVENT_READ)
        self.live[mine] = (proc, -1)
        self._feed(mine)

    def _feed(self, conn) -> None:
        """The worker at `conn` its next chunk, or None (it ends) when none is left."""
        proc, _ = self.live[conn]
        i = self.next if self.next < len(self.chunks) else None
        try:
            conn.send(i)
        except OSError:  # it died already: as at its EOF
            return self._lost(conn)
        if i is None:
            self._leave(conn, wait=False)
        else:
            self.next += 1
            self.live[conn] = (proc, i)
        return None

    def results(self) -> Iterator[run.Chunk]:
        try:
            for want in range(len(self.chunks)):
                while want not in self.done:
                    if not self.live:  # no worker could be started or kept: here
                        self.done[self.next] = self.lint_chunk(self.chunks[self.next])
                        self.next += 1
                        continue
                    for key, _events in self.selector.select():
                        self._take(key.fileobj)
                yield self.done.pop(want)
        finally:
            for conn, (proc, _) in list(self.live.items()):
                proc.terminate()
                self._leave(conn)
            for proc in self.exiting:
                proc.join()
            self.selector.close()

    def _take(self, conn) -> None:
        try:
            kind, i, value = conn.recv()
        except (EOFError, OSError):
            return self._lost(conn)
        self.done[i] = value if kind == "ok" else self._alone(i)
        return self._feed(conn)

    def _lost(self, conn) -> None:
        """A worker died (EOF): its chunk linted a document at a time, and another started
        in its place; not for one that died before it took a chunk (so would the next, for
        ever): when none is left, this process lints the rest (`results`)."""
        _, i = self.live[conn]
        self._leave(conn)
        if i >= 0:
            if i not in self.done:
                self.done[i] = self._alone(i)
            self._start()

    def _leave(self, conn, wait: bool = True) -> None:
        proc, _ = self.live.pop(conn)
        self.selector.unregister(conn)
        conn.close()
        if wait:
            proc.join()
        else:
            self.exiting.append(proc)

    def _alone(self, i: int) -> run.Chunk:
        """Chunk `i`, a worker died or raised in, linted again a document at a time, each
        in a process of its own: the document that does it again is FXC090 alone."""
        return _joined([_in_child(path, self.lint_chunk, self.named, self.ctx)
                        for path in self.chunks[i]])


def _joined(parts: list[run.Chunk]) -> run.Chunk:
    """Chunks of one document each as one chunk of them all."""
    return run.Chunk([d for p in parts for d in p.documents],
                     [s for p in parts for s in p.spans],
                     {(i, j, t): diags for i, p in enumerate(parts)
                      for (_, j, t), diags in p.owners.items()},
                     list(dict.fromkeys(d for p in parts for d in p.every)),
                     {k: v for p in parts for k, v in p.columns.items()})


def _in_child(path: Path, lint_chunk: LintChunk, named: Named, ctx) -> run.Chunk:
    mine, theirs = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_one, args=(theirs, path, lint_chunk), daemon=True)
    how = None
    try:
        proc.start()
        theirs.close()
        try:
            kind, value = mine.recv()
        except (EOFError, OSError):
            kind, value = "died", None
    except OSError as exc:  # no process for it: the chunk's error says so
        kind, value = "failed", f"could not start a process for it ({exc.strerror or exc})"
    finally:
        mine.close()
        if proc.pid is not None:
            proc.join()
            how = worker_processes.ended(proc.exitcode)
    if kind == "ok":
        return value
    if kind == "died":
        value = f"the worker process linting this document {how}"
    return _lost_document(named(path), value)


def _one(conn, path: Path, lint_chunk: LintChunk) -> None:
    try:
        conn.send(("ok", lint_chunk([path])))
    except Exception as exc:  # noqa: BLE001 - the document's FXC090
        conn.send(("failed", f"linting this document raised {type(exc).__name__}: {exc}"))


def _lost_document(source: str, how: str) -> run.Chunk:
    """A document a bug cost (`how`: what happened while it was linted): FXC090, its only
    finding; the lint goes on."""
    d = make("error", "FXC090", f"internal error: {how}; its findings are not known; "
             "please report it with this input", file=source)
    return run.Chunk([run.LintedDocument(source, (), (d,))], [[]], {}, [d], {})
