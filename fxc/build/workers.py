"""`fxc build -j N`: the stale documents of a build spread over N worker processes.

Why processes and not only glslang's threads: in a build of many documents most of the
time is Python (reading, resolving, generating, writing each document's tree, depfile and
state), which holds the GIL; threads overlap glslang only. A document's output does not
depend on which worker builds it (its tree is what `fxc compile` writes for it alone), so
every N gives the same files; the parent takes the results back in the documents' order,
so the index, the diagnostics and the exit status are the same too.

Workers are forked (fxc already imported, the configuration and limits in place, no
threads running yet, glslang's tables built) and fed documents as they ask, a share of
what is left that shrinks toward the end, so a slow document does not hold the others back
and the workers finish together; each runs one compile for all it is given, so a program
is generated, compiled and written once per worker. Where fork is not the platform's way
(Windows, macOS), one process builds everything. A worker that dies (a native library
crashing on a hostile input, the kernel's OOM killer) costs only the document it was on:
it gets FXC090, writes no state, so the next build tries it again; the documents it
finished and had not reported yet (a worker reports a few at a time) are taken from the
states they wrote, and the rest of what it was given goes to another worker.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import selectors
import signal
import sys
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path

from .. import cache, depfile, glslang, glslang_warm
from ..diagnostics import make
from ..model import Diagnostic
from . import (
    STATE,
    DocumentResult,
    Finished,
    RealPaths,
    Stale,
    _from_state,
    _Pending,
    _read_stale,
    _read_state,
    _record,
    _stage_runs,
)

#: Fewer stale documents a worker than this are not worth its start (a fork, and the
#: variants and compiles each worker does for itself): they are built in the parent.
MIN_DOCUMENTS = 8
#: Documents handed to a worker at a time: small enough to balance, large enough that
#: the distinct texts of a chunk still share their compiles.
MAX_CHUNK = 16
#: A worker reports the documents it finished together: when it has this many, or when
#: the first of them waited REPORT_SECONDS (a progress bar stays current). Each message
#: wakes the parent, which shares the cores with the workers: one per document cost the
#: CTS build 450 wake-ups and 75 ms of the parent's CPU, taken from the workers (now
#: 70-80 wake-ups and 30 ms).
REPORT_EVERY = 16
REPORT_SECONDS = 0.1
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def workers_for(jobs: int | None, stale: int) -> int:
    """How many worker processes a build of `stale` documents with `-j jobs` (None: one
    per CPU) uses; 1: none, the parent builds them."""
    jobs = jobs or glslang_warm.cpus()
    if jobs < 2 or sys.platform != "linux":  # Linux: fork is there
        return 1
    return max(1, min(jobs, stale // MIN_DOCUMENTS))


@dataclass
class Totals:
    """What the workers did, summed: for the build's summary and notes."""

    compiled: int = 0
    from_cache: int = 0
    notes: dict[Diagnostic, None] = field(default_factory=dict)  # about the run
    doc_notes: dict[int, list[Diagnostic]] = field(default_factory=dict)  # by input place
    # the workers that reported all and are still exiting: the caller joins them when it
    # has written what it writes (a worker's exit, its memory given back, takes ~10 ms)
    exiting: list[multiprocessing.process.BaseProcess] = field(default_factory=list)
    # no worker could be kept running (each one died before it took a document, or fork
    # failed): what was left, for the caller to build in its own process, and why
    left: list[Stale] = field(default_factory=list)
    start_failure: str | None = None

    def ordered_notes(self) -> list[Diagnostic]:
        """Each document's notes in input order, then the runs' (as one process has them)."""
        out = dict.fromkeys(d for k in sorted(self.doc_notes) for d in self.doc_notes[k])
        out.update(self.notes)
        return list(out)


def _next_chunk(todo: deque[Stale], workers: int) -> list[Stale] | None:
    """The next documents for a worker that asks: a share of what is left that shrinks as
    the build nears its end (at most MAX_CHUNK, a quarter of each worker's share of the
    rest), so the workers finish together instead of one waiting on another's last
    chunk; None when nothing is left."""
    if not todo:
        return None
    size = max(1, min(MAX_CHUNK, len(todo) // (max(workers, 1) * 4)))
    return [todo.popleft() for _ in range(min(size, len(todo)))]


class _Feed:
    """A worker's documents, asked of the parent a share at a time, the next share asked
    for as soon as one arrives: it is there when this one is done, instead of the worker
    waiting a round trip for each (1-2 ms, the parent sharing the cores with the workers).
    The parent keeps what it gave in order (`_Worker.sent`), so the first it has not been
    told about is still the one the worker is on."""

    def __init__(self, conn) -> None:
        self.conn = conn
        self.asked = False  # a request the parent has not answered yet

    def documents(self) -> Iterator[Stale]:
        while True:
            if not self.asked:
                self.conn.send(("next",))
            chunk = self.conn.recv()
            if chunk is None:
                self.asked = False
                return
            self.conn.send(("next",))
            self.asked = True
            yield from chunk

    def drop(self) -> None:
        """Forget the share asked for ahead (a run that raised): the parent takes it back."""
        if self.asked:
            self.conn.recv()
            self.asked = False


class _Reports:
    """A worker's finished documents, sent to the parent a few at a time ("documents").

    Nothing is lost to a worker that dies before it sends them: each was reported to
    disk first, by its state, which the parent reads back (`_Pool._recovered`)."""

    def __init__(self, conn) -> None:
        self.conn = conn
        self.batch: list[tuple[int, DocumentResult, list[Diagnostic]]] = []
        self.first = 0.0  # when the oldest in the batch was done

    def add(self, k: int, res: DocumentResult, notes: list[Diagnostic]) -> None:
        if not self.batch:
            self.first = time.monotonic()
        self.batch.append((k, res, notes))
        if len(self.batch) >= REPORT_EVERY or time.monotonic() - self.first >= REPORT_SECONDS:
            self.flush()

    def flush(self) -> None:
        if self.batch:
            self.conn.send(("documents", self.batch))
            self.batch = []


@dataclass(frozen=True)
class _Job:
    """What every worker of one build is given, inherited through the fork (not pickled)."""

    root: Path  # the asset root, links resolved
    outdir: Path
    targets: list[str]
    config: dict  # the states' configuration (`fxc.build._config`)
    real_paths: RealPaths  # the scan's, its folders already resolved
    since_ns: int  # time.time_ns() when the build started: a state since is this build's


def _die_with_parent(parent: int) -> None:
    """A worker must not outlive its build. A parent killed with SIGKILL (a build engine's
    or CI's timeout, the OOM killer) cannot stop its workers: they went on writing into
    OUTDIR, then waited forever for their next documents, holding the build's stdout and
    stderr open, so whoever read those to the end (a pipeline's `subprocess.run`, ninja)
    waited forever too. The kernel kills the worker when the parent goes (Linux, where
    workers are used; strictly, when the thread that forked it ends: the one running the
    build, which joins its workers first); a parent gone before this call is seen by
    `getppid`. Where prctl is refused (a seccomp sandbox) or ctypes is missing (a Python
    without libffi), the worker still ends at its next message to the parent, its pipe's
    other end closed (`_work`)."""
    try:
        import ctypes  # imported by the parent before it forks (`_Pool`): no cost here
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


def _work(conn, job: _Job, parent: int, inherited: list) -> None:
    """A worker: one `compile_each` for its whole life (each distinct program generated,
    compiled and written once per worker, whatever the chunks), its documents asked from
    the parent a chunk at a time, one ahead (`_Feed`; "next", None: no more), the ones it
    finished reported a few at a time (`_Reports`), one message at the end ("done").
    `inherited`: the parent's ends of its own pipe and of the workers forked before it,
    which the fork copied: closed, so only the parent holds them and its death is EOF."""
    _die_with_parent(parent)
    for c in inherited:
        c.close()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the build
    if glslang.backend() == "native":  # the other cores are the other workers'
        glslang.set_workers(1)  # (tool processes, the fallback, mostly wait: not limited)
    try:
        _serve(conn, job)
    except (EOFError, BrokenPipeError, ConnectionResetError):
        os._exit(1)  # the parent is gone: no one to tell, and nothing for stderr


def _serve(conn, job: _Job) -> None:
    """`_work`'s loop, for as long as the parent has documents."""
    from .. import compile as fxcompile

    feed = _Feed(conn)
    reports = _Reports(conn)
    outdir_run = depfile.as_run(job.outdir)
    while True:  # again after a bug, with the documents still to come
        runs, hits = _stage_runs(), cache.STATS["stage_hits"]
        pending: dict[int, _Pending] = {}

        def done(out, pending=pending) -> None:
            p = pending.pop(out.index)
            res, notes = _record(p, out, job.config, outdir_run)
            reports.add(p.stale.k, res, notes)

        # per_group=1, a material at a time: a crash is then its document's alone (with 16
        # a group, 2-3% less time, a crash in a group's compiles could not be told from
        # its neighbours'), and a group does not sit on chunks another worker could take
        try:
            notes = fxcompile.compile_each(
                _read_stale(feed.documents(), job.root, pending, job.real_paths),
                lambda n, _s, pending=pending: job.outdir / pending[n].stale.rel,
                job.targets, done, per_group=1)
        except Exception as exc:  # noqa: BLE001 - a bug: the parent reports it per document
            reports.flush()  # then the first the parent has not been told of is this one
            feed.drop()  # the parent gives what this run did not start to whoever asks
            conn.send(("failed", f"{type(exc).__name__}: {exc}"))
            continue
        reports.flush()
        conn.send(("done", notes, _stage_runs() - runs, cache.STATS["stage_hits"] - hits))
        return


@dataclass(eq=False)  # each is itself: found in `live` by identity
class _Worker:
    process: multiprocessing.process.BaseProcess
    conn: object
    sent: list[Stale] = field(default_factory=list)  # given it, not reported yet, in order
    took: bool = False  # was given documents: it ran, so another may take its place


class _Pool:
    """The parent's side: start workers, feed them documents, take their results."""

    def __init__(self, stale: list[Stale], n: int, job: _Job, finished: Finished) -> None:
        self.ctx = multiprocessing.get_context("fork")
        # imported once here, not once per worker (Jinja2, the generator, the readers,
        # the hand-written path: 0.1-0.2 s each worker would spend before its first
        # document), while a warm-up the build started runs
        from .. import compile, pipeline, programmable  # noqa: F401
        try:  # and what _die_with_parent calls prctl with
            import ctypes  # noqa: F401
        except ImportError:
            pass
        # no glslang thread may be running in a process that forks; the tables it built
        # are every worker's
        glslang.warmed()
        self.todo: deque[Stale] = deque(stale)  # not yet given to a worker, in order
        self.job = job
        self.finished = finished
        self.totals = Totals()
        self.live: list[_Worker] = []
        # one selector for the whole build, each worker's end registered while it lives:
        # the parent wakes once per document a worker reports, and building a selector
        # per wake (multiprocessing.connection.wait) cost it more than reading the message
        # (poll: no kernel object a worker forked later would inherit, as epoll's fd)
        self.selector = selectors.PollSelector()
        # what is here now lives as long as the workers: out of their garbage collector's
        # sight, whose passes over it would copy every page of it into each of them; the
        # parent (a pipeline's own Python process, through the API) collects it as before
        gc.freeze()
        try:
            for _ in range(min(n, len(self.todo))):
                if not self._start():
                    break
        finally:
            gc.unfreeze()

    def _start(self) -> bool:
        """One more worker; False when fork failed (EAGAIN: a process limit, no memory)."""
        mine, theirs = self.ctx.Pipe()
        inherited = [mine, *(w.conn for w in self.live)]
        proc = self.ctx.Process(target=_work, args=(theirs, self.job, os.getpid(), inherited),
                                daemon=True)
        try:
            proc.start()
        except OSError as exc:
            mine.close()
            theirs.close()
            self.totals.start_failure = f"could not be started ({exc.strerror or exc})"
            return False
        theirs.close()  # only the worker holds its end: its death is EOF here
        w = _Worker(proc, mine)
        self.live.append(w)
        self.selector.register(mine, selectors.EVENT_READ, w)
        return True

    def run(self) -> Totals:
        try:
            while self.live:
                for key, _events in self.selector.select():
                    if key.data in self.live:  # not one that left earlier in this round
                        self._take(key.data)
        finally:
            for w in self.live:
                w.process.terminate()
            for w in self.live:
                w.process.join()
            self.selector.close()
        self.totals.left = list(self.todo)  # only where no worker was left to take it
        return self.totals

    def _take(self, w: _Worker) -> None:
        try:
            msg = w.conn.recv()
        except (EOFError, OSError):
            return self._died(w)
        kind = msg[0]
        if kind == "next":
            chunk = _next_chunk(self.todo, len(self.live))
            w.sent += chunk or []
            w.took = w.took or bool(chunk)
            try:
                w.conn.send(chunk)
            except OSError:  # it asked ahead, then died (EPIPE): as at its EOF
                return self._died(w)
        elif kind == "documents":
            reported = {k for k, _res, _notes in msg[1]}
            w.sent = [s for s in w.sent if s.k not in reported]
            for k, res, notes in msg[1]:
                self.totals.doc_notes[k] = notes
                self.finished(k, res)
        elif kind == "failed":  # compile_each raised on the first document not reported;
            # the rest it was given (the share asked for ahead too) goes to whoever asks
            self._lost(w.sent[:1], f"raised {msg[1]}")
            self.todo.extendleft(reversed(w.sent[1:]))
            w.sent = []
        else:  # done
            _, notes, compiled, hits = msg
            self._lost(w.sent, "did not report it")  # none, unless compile_each has a bug
            self.totals.notes.update(dict.fromkeys(notes))
            self.totals.compiled += compiled
            self.totals.from_cache += hits
            self.totals.exiting.append(w.process)
            self._leave(w)
        return None

    def _died(self, w: _Worker) -> None:
        w.process.join()
        self._leave(w)
        code = w.process.exitcode
        how = (f"stopped by signal {-code}" if code is not None and code < 0
               else f"exited with status {code}")
        # documents are built in the order given: those it finished and had not reported
        # yet have this build's state, and the first without one is the one it was on
        done = self._recovered(w.sent)
        if w.sent[done:]:
            self._lost(w.sent[done:done + 1], how)
            self.todo.extendleft(reversed(w.sent[done + 1:]))
        if not w.took:  # it died starting: so would the next (and the next, for ever)
            self.totals.start_failure = f"{how} before taking a document"
        elif self.todo:
            self._start()

    def _recovered(self, sent: list[Stale]) -> int:
        """How many of `sent`, from the first, were finished by a worker that died before
        it reported them: each is `finished` from the state it wrote in this build."""
        n = 0
        for s in sent:
            state = _read_state(f"{self.job.outdir}/{s.rel}/{STATE}")
            if state is None or state.get("taken_ns", 0) < self.job.since_ns:
                break
            self.finished(s.k, replace(_from_state(state, s.rel), rebuilt=True))
            n += 1
        return n

    def _leave(self, w: _Worker) -> None:
        self.selector.unregister(w.conn)
        w.conn.close()
        self.live.remove(w)

    def _lost(self, docs: list[Stale], how: str) -> None:
        for k, _path, rel, _real in docs:
            d = make("error", "FXC090", f"internal error: the worker process building this "
                     f"document {how}; its output was not updated (the next build tries "
                     "again); please report it with this input", file=rel)
            self.finished(k, DocumentResult(rel, f"{rel}/manifest.json", True, 0, (), (d,)))


def build_in_workers(stale: list[Stale], n: int, root: Path, outdir: Path,
                     targets: list[str], config: dict, finished: Finished,
                     real_paths: RealPaths, since_ns: int) -> Totals:
    """Build the `stale` documents in `n` worker processes; `finished` is called in the
    parent as each is done (in the order they finish: the caller orders by input place).
    A glslang warm-up running (`glslang.warm_up`) is waited for before the workers start,
    which inherit its tables, as they do the folders `real_paths` resolved (the scan's).
    `since_ns`: time.time_ns() when the build started (a state written since is this
    build's). The caller joins `Totals.exiting`."""
    job = _Job(root, outdir, targets, config, real_paths, since_ns)
    return _Pool(stale, n, job, finished).run()
