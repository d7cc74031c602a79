"""`fxc build -j N`: stale documents spread over worker processes (fxc.build.workers).

The workers are real forked processes; the tests lower `MIN_DOCUMENTS` so the small test
tree is spread over them (a fork inherits the patched module), and make a worker die or
fail by patching what it runs, the way a crash in a native library would look.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
from pathlib import Path

import pytest

from build_tree import ALL, make_tree
from fxc import build as fxbuild
from fxc import glslang
from fxc.build import shares, workers
from fxc.cli import main


@pytest.fixture
def tree(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    # more documents than workers, several chunks each
    return _copies(tmp_path, monkeypatch, copies=6, max_chunk=2)


def _copies(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, copies: int, max_chunk: int
            ) -> Path:
    """The build tree and `copies` more documents (copy<n>.dae), in the cwd, every stale
    document a worker's (no minimum) and shares of at most `max_chunk`."""
    make_tree(tmp_path / "assets")
    for n in range(copies):
        shutil.copy(tmp_path / "assets" / ALL[n % len(ALL)], tmp_path / "assets" / f"copy{n}.dae")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(workers, "MIN_DOCUMENTS", 1)
    monkeypatch.setattr(shares, "MAX_CHUNK", max_chunk)
    return tmp_path


def _build(out: str, jobs: int, capsys: pytest.CaptureFixture) -> tuple[int, str]:
    capsys.readouterr()
    rc = main(["build", "assets", "-o", out, "--no-cache", "-j", str(jobs)])
    err = capsys.readouterr().err
    return rc, "\n".join(line for line in err.splitlines() if not line.startswith("fxc build:"))


def _files(out: Path) -> dict[str, bytes]:
    """Every file of a build, less what names the run (the state's time, the depfile's
    target path)."""
    files = {}
    for f in sorted(out.rglob("*")):
        if not f.is_file():
            continue
        data = f.read_bytes()
        if f.name == fxbuild.STATE:
            state = json.loads(data)
            del state["taken_ns"]
            data = json.dumps(state, sort_keys=True).encode()
        elif f.name == "manifest.json.d":
            data = data.split(b":", 1)[1]
        files[f.relative_to(out).as_posix()] = data
    return files


def test_workers_write_what_one_process_writes(tree: Path, capsys) -> None:
    assert workers.workers_for(2, 11) == 2 and workers.workers_for(1, 11) == 1
    rc1, err1 = _build("one", 1, capsys)
    rc2, err2 = _build("two", 2, capsys)
    assert (rc1, err1) == (rc2, err2)
    one, two = _files(tree / "one"), _files(tree / "two")
    assert len(one) > 11 * 3 and one == two
    # the second build in the same place is still a no-op
    capsys.readouterr()
    rc = main(["build", "assets", "-o", "two", "--no-cache", "-j", "2"])
    summary = capsys.readouterr().err.strip().splitlines()[-1]
    assert rc == rc2 and "(0 rebuilt, 11 up to date)" in summary, summary
    assert _files(tree / "two") == two


def _summary(out: str, jobs: int, capsys) -> str:
    glslang.clear_cache()  # what earlier builds in this process compiled
    main(["build", "assets", "-o", out, "--no-cache", "-j", str(jobs)])
    line = capsys.readouterr().err.strip().splitlines()[-1]
    return line.split(" compiled")[0]


def test_the_summary_counts_the_workers_compiles(tree: Path, capsys) -> None:
    """The stages the workers compiled are counted (the parent compiles none itself);
    workers may compile a shared stage each, so at least what one process compiles."""
    one = _summary("one", 1, capsys)
    two = _summary("two", 2, capsys)
    assert "11 rebuilt" in two
    n1, n2 = (int(s.rsplit(" ", 1)[1]) for s in (one, two))
    assert 0 < n1 <= n2, (one, two)


@pytest.mark.parametrize("reports", ["each", "none before it dies"])
@pytest.mark.parametrize("earlier", [False, True])
def test_a_worker_that_dies_costs_its_document_only(tree: Path, capsys, monkeypatch,
                                                    reports: str, earlier: bool) -> None:
    """The document it was on gets FXC090; the others are built, the ones the dead worker
    finished and had not reported included (read back from the states they wrote in this
    build; `earlier`: every document also has an older state, which does not count)."""
    if earlier:  # a build with another configuration: its states are all out of date
        assert main(["build", "assets", "-o", "out", "--no-cache", "-j", "2",
                     "--limit", "include_depth=32"]) == 0
    if reports != "each":  # a worker holds every report until it is done
        monkeypatch.setattr(workers, "REPORT_EVERY", 1000)
        monkeypatch.setattr(workers, "REPORT_SECONDS", 1000.0)
    else:
        monkeypatch.setattr(workers, "REPORT_EVERY", 1)
    record = fxbuild._record
    state = tree / "out" / "assets" / "copy3.dae" / fxbuild.STATE
    old = state.read_bytes() if earlier else None
    me = os.getpid()

    def dying(p, out, *args):  # in a worker (forked: it has the patch), never this process
        if p.stale.path.name == "copy3.dae" and os.getpid() != me:
            os.kill(os.getpid(), signal.SIGKILL)
        return record(p, out, *args)

    monkeypatch.setattr(fxbuild, "_record", dying)
    capsys.readouterr()
    rc = main(["build", "assets", "-o", "out", "--no-cache", "-j", "2"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "(11 rebuilt, 0 up to date)" in err.strip().splitlines()[-1]
    index = json.loads((tree / "out" / "index.json").read_bytes())
    status = {d["source"]: d["status"] for d in index["documents"]}
    assert status.pop("assets/copy3.dae") == "errors"
    assert len(status) == 10 and set(status.values()) <= {"ok", "warnings"}, status
    assert err.count("FXC090") == 1 and "stopped by signal 9" in err and "copy3.dae" in err
    assert "Traceback" not in err
    assert (state.read_bytes() if state.exists() else None) == old  # none written now
    monkeypatch.setattr(fxbuild, "_record", record)  # fixed: the next build retries it
    capsys.readouterr()
    assert main(["build", "assets", "-o", "out", "--no-cache", "-j", "2"]) == 0
    assert "1 rebuilt" in capsys.readouterr().err.strip().splitlines()[-1]


@pytest.mark.parametrize("jobs", [2, 1])
def test_a_bug_in_a_worker_is_fxc090_for_its_document(tree: Path, capsys, monkeypatch,
                                                     jobs: int) -> None:
    """compile_each raising in a worker costs the document it was on: what else it had
    been given (the rest of its chunk, the chunk it asked for ahead) goes back to the
    parent; the worker starts again and the other documents are built. The same in the
    build's own process (-j 1, or fewer stale documents than a worker is worth), where
    the exception left `fxc build` (an OSError as "error: OUTDIR: <what>"), the batch lost."""
    import fxc.compile

    real = fxc.compile.compile_each

    def buggy(items, folder_of, targets, on_document, **options):
        def watched():
            for item in items:
                if item is not fxc.compile.GROUP_END and item[0].endswith("copy1.dae"):
                    raise RuntimeError("a bug")
                yield item
        return real(watched(), folder_of, targets, on_document, **options)

    monkeypatch.setattr(fxc.compile, "compile_each", buggy)
    rc, err = _build("out", jobs, capsys)
    assert rc == 1 and "Traceback" not in err and "fxc build: error" not in err
    index = json.loads((tree / "out" / "index.json").read_bytes())
    assert len(index["documents"]) == 11  # every document finished, failed or not
    failed = {d["source"] for d in index["documents"] if d["status"] == "errors"}
    assert failed == {"assets/copy1.dae"}
    assert "raised RuntimeError: a bug" in err and err.count("FXC090") == 1
    for d in index["documents"]:
        assert (tree / "out" / d["source"] / fxbuild.STATE).is_file() == (d["source"] not in
                                                                          failed)


_KILLS_ITS_PARENT = """
import os, signal, sys, time
import fxc.build
from fxc.build import shares, workers
workers.MIN_DOCUMENTS, shares.MAX_CHUNK = 1, 2
record, work = fxc.build._record, workers._work

def started(*args):  # every worker, so the test can clean up what outlives the build
    with open("workers.txt", "a") as f:
        f.write(f"{os.getpid()}\\n")
    return work(*args)

def dying(p, out, *args):  # the build's parent SIGKILLed, as a build engine's timeout does
    if p.stale.path.name == "copy3.dae":
        parent = os.getppid()
        os.kill(parent, signal.SIGKILL)
        while os.getppid() == parent:  # it is gone once this worker is someone else's
            time.sleep(0.001)
    return record(p, out, *args)

workers._work, fxc.build._record = started, dying
from fxc.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_workers_do_not_outlive_a_killed_build(tree: Path) -> None:
    """A build whose parent is SIGKILLed leaves no worker behind: before, they went on
    writing into OUTDIR, then waited forever for documents, holding the build's stderr
    open, so reading it to the end (what subprocess.run and ninja do) never returned."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-c", _KILLS_ITS_PARENT, "build", "assets", "-o",
                             "out", "--no-cache", "-j", "2"], cwd=tree,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        _out, err = proc.communicate(timeout=120)  # EOF: every holder of the pipe is gone
    except subprocess.TimeoutExpired:
        err = None
    finally:
        proc.kill()
        pids = [int(p) for p in (tree / "workers.txt").read_text().split()]
        alive = _still_running(pids)
        for p in alive:
            os.kill(p, signal.SIGKILL)
    assert err is not None and not alive, f"workers {alive} outlived their build"
    # (a worker the kill came before its first step may have written no pid: the EOF
    # above is the check that covers every one)
    assert proc.returncode == -signal.SIGKILL and pids
    assert b"Traceback" not in err
    # the worker died with its parent: it did not go on to write the document's state
    assert not (tree / "out" / "assets" / "copy3.dae" / fxbuild.STATE).exists()


_INTERRUPTS_ITS_PARENT = """
import os, signal, sys
# Ctrl-C as a terminal delivers it: a shell starts a background job (`make test &` in a
# script) with SIGINT ignored, which Python keeps, and then the build rightly ignores it
signal.signal(signal.SIGINT, signal.default_int_handler)
import fxc.build
from fxc.build import shares, workers
workers.MIN_DOCUMENTS, shares.MAX_CHUNK = 1, 2
record = fxc.build._record

def interrupting(p, out, *args):  # Ctrl-C while a worker builds copy3.dae
    if p.stale.path.name == "copy3.dae":
        os.kill(os.getppid(), signal.SIGINT)
    return record(p, out, *args)

fxc.build._record = interrupting
from fxc.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_an_interrupted_build_says_so_and_the_next_one_finishes_it(tree: Path, capsys
                                                                   ) -> None:
    """Ctrl-C: exit status 130 and one line saying so (no traceback), the workers gone
    with the build (its stderr reaches EOF), and the next build writes what an
    uninterrupted one does."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _INTERRUPTS_ITS_PARENT, "build", "assets",
                           "-o", "out", "--no-cache", "-j", "2"], cwd=tree,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 130
    assert proc.stderr.splitlines()[-1].startswith("fxc: interrupted; every file written")
    assert "Traceback" not in proc.stderr
    rc, _ = _build("out", 2, capsys)
    assert rc == 0
    assert _build("whole", 1, capsys)[0] == 0
    assert _files(tree / "out") == _files(tree / "whole")


def _still_running(pids: list[int]) -> list[int]:
    """Those of `pids` still running after a minute: a worker being killed has closed its
    files (the EOF) a moment before it is a zombie, longer on a loaded machine."""
    import time

    for _ in range(600):
        alive = [p for p in pids if _running(p)]
        if not alive:
            break
        time.sleep(0.1)
    return alive


def _running(pid: int) -> bool:
    """Whether `pid` runs (a zombie waiting for init to reap it does not)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.parametrize("shares_held", ["one document each", "two in one"])
def test_a_worker_that_died_after_asking_ahead(tmp_path: Path, monkeypatch,
                                               shares_held: str) -> None:
    """A worker asks for its next share ahead, then dies before the parent answers: the
    answer meets a closed pipe (EPIPE), which is the worker's death as at its EOF (the
    document it was on FXC090, the rest to another worker), not the build's error (it
    was `fxc build: error: out: Broken pipe`, one run in ~40 of the death test). A share
    of several documents is compiled as one group: which of them it died on is not
    known, so none is blamed yet, and each is given out again alone, before the rest."""
    import multiprocessing
    import selectors

    ctx = multiprocessing.get_context("fork")
    proc = ctx.Process(target=os._exit, args=(0,))
    proc.start()
    proc.join()  # dead, as a worker killed after its message
    mine, theirs = ctx.Pipe()
    theirs.send(("next", []))
    theirs.close()
    given = [fxbuild.Stale(k, tmp_path / f"d{k}.dae", f"d{k}.dae", f"/d{k}.dae")
             for k in range(4)]
    pool = object.__new__(workers._Pool)
    pool.todo = shares.Shares(given[2:], 1)
    pool.job = fxbuild.Job(tmp_path, tmp_path / "out", ["glsl"], {}, None, 0)
    results: dict[int, object] = {}
    pool.finished = lambda k, res: results.__setitem__(k, res)
    pool.stopped = lambda: False
    pool.totals = workers.Totals()
    pool.selector = selectors.PollSelector()
    held = [[given[0]], [given[1]]] if shares_held == "one document each" else [given[:2]]
    w = workers._Worker(proc, mine, 0, sent=held)
    pool.live = [w]
    pool.selector.register(mine, selectors.EVENT_READ, w)
    started: list[int] = []
    monkeypatch.setattr(pool, "_start", lambda: started.append(1), raising=False)
    pool._take(w)  # reads "next", answers it: EPIPE
    assert pool.live == [] and started == [1]  # it left; another starts for the rest
    if shares_held == "two in one":
        assert results == {}
        assert [s.k for s in pool.todo.suspects] == [0, 1]
        assert [pool.todo.take(0, 1), pool.todo.take(0, 1)] == [[given[0]], [given[1]]]
        assert [s.k for s in pool.todo.ranges[0]] == [2, 3]
        return
    (lost,) = results.values()
    assert list(results) == [0] and "FXC090" in str(lost.diagnostics[0].code)
    assert [s.k for s in pool.todo.ranges[0]] == [1, 2, 3]  # what it held after that, first


@pytest.mark.parametrize("how", ["fork refused", "each dies starting"])
def test_workers_that_cannot_run(tree: Path, capsys, monkeypatch, how: str) -> None:
    """Workers that cannot be kept running: fork refused (EAGAIN: a process limit), or each
    one dying before it takes a document, which the pool used to answer with another
    worker, for ever. The build goes on in its own process: warning FXC091 once, and
    the same output and status as -j 1."""
    rc1, err1 = _build("one", 1, capsys)
    starts: list[int] = []
    real_start = workers._Pool._start

    def counted(self):
        starts.append(1)
        assert len(starts) < 50, "the pool keeps starting workers that die"
        return real_start(self)

    monkeypatch.setattr(workers._Pool, "_start", counted)
    if how == "fork refused":
        def refused(self):
            raise OSError(11, "Resource temporarily unavailable")
        monkeypatch.setattr(workers.multiprocessing.process.BaseProcess, "start", refused)
    else:  # in the worker, as a broken environment would: before its first message
        monkeypatch.setattr(workers, "_die_with_parent", lambda parent: os._exit(3))
    rc2, err2 = _build("two", 2, capsys)
    notes = [line for line in err2.splitlines() if "FXC091" in line]
    rest = "\n".join(line for line in err2.splitlines() if "FXC091" not in line)
    assert (rc2, rest) == (rc1, err1)
    assert len(notes) == 1 and "11 document(s) were built in this process" in notes[0]
    assert ("could not be started" if how == "fork refused"
            else "exited with status 3 before taking a document") in notes[0]
    assert _files(tree / "two") == _files(tree / "one")
    # the two -j asked for, none after (the first refused: no second try)
    assert len(starts) == (1 if how == "fork refused" else 2)


@pytest.fixture
def many(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Enough documents that the shares hold several each (a share is a quarter of a
    worker's part of what is left, at most MAX_CHUNK), so each is compiled as a group."""
    return _copies(tmp_path, monkeypatch, copies=24, max_chunk=4)


def _shares_given(monkeypatch) -> list[list[str]]:
    """The shares the parent hands out, as document names, in the order it does."""
    given: list[list[str]] = []
    take = shares.Shares.take

    def noted(self, slot, n):
        chunk = take(self, slot, n)
        if chunk:
            given.append([s.path.name for s in chunk])
        return chunk

    monkeypatch.setattr(shares.Shares, "take", noted)
    return given


def test_shares_of_several_documents_build_what_one_process_does(many: Path, capsys,
                                                                  monkeypatch) -> None:
    given = _shares_given(monkeypatch)
    rc1, err1 = _build("one", 1, capsys)
    rc2, err2 = _build("two", 2, capsys)
    assert max(len(g) for g in given) > 1  # groups of several documents were compiled
    assert (rc1, err1) == (rc2, err2) and _files(many / "one") == _files(many / "two")


@pytest.mark.parametrize("how", ["killed", "raises"])
def test_a_document_that_kills_its_share_costs_itself_only(many: Path, capsys, monkeypatch,
                                                           how: str) -> None:
    """A worker compiles a share of documents as one group: it reads them all before it
    writes any, so when it dies (or its compile raises) reading the third, the first two
    are not finished either, and which one did it is not known. Only that one gets
    FXC090: the share's unfinished documents are built again one share each."""
    import fxc.pipeline

    given = _shares_given(monkeypatch)
    real = fxc.pipeline.resolve_file
    victim: list[str] = []

    def reading(loader, path, *args, **kwargs):
        if path.name == victim[0]:
            if how == "killed":
                os.kill(os.getpid(), signal.SIGKILL)
            raise RuntimeError("a bug")
        return real(loader, path, *args, **kwargs)

    _build("probe", 2, capsys)  # where the shares fall: the victim is third in one
    victim.append(next(g[2] for g in given if len(g) > 2))
    assert victim[0].startswith("copy")
    given.clear()
    monkeypatch.setattr(fxc.pipeline, "resolve_file", reading)
    rc, err = _build("out", 2, capsys)
    assert rc == 1 and "Traceback" not in err
    index = json.loads((many / "out" / "index.json").read_bytes())
    assert len(index["documents"]) == 29
    failed = {d["source"] for d in index["documents"] if d["status"] == "errors"}
    assert failed == {f"assets/{victim[0]}"}
    assert err.count("FXC090") == 1
    assert ("stopped by signal 9" if how == "killed" else "raised RuntimeError: a bug") in err
    assert [victim[0]] in given  # it was built again alone, and did it again


def test_a_shares_reports_ride_on_the_next_request(monkeypatch) -> None:
    """A worker's finished documents go to the parent with its request for the share
    after next (by then the share is done: a share is a group), one message where there
    were two, each waking the parent on the cores the workers share; only the last
    share's are a report of their own, before "done". `REPORT_SECONDS` pushed out of
    reach: the time rule would flush a slow share on its own."""
    from fxc.compile import GROUP_END

    monkeypatch.setattr(workers, "REPORT_SECONDS", 1e9)

    class Conn:
        def __init__(self, chunks):
            self.chunks, self.sent = list(chunks), []

        def send(self, msg):
            self.sent.append(msg)

        def recv(self):
            return self.chunks.pop(0)

    share_a, share_b = ["a1", "a2", "a3"], ["b1", "b2"]
    conn = Conn([share_a, share_b, None])
    reports = workers._Reports(conn)
    feed = workers._Feed(conn, reports)
    group: list[str] = []
    for item in feed.documents():
        if item is GROUP_END:  # the compile writes the group, each document reported
            for doc in group:
                reports.add(doc, f"result of {doc}", [])
            group = []
        else:
            group.append(item)
    reports.flush()
    assert [(m[0], [k for k, _r, _n in m[1]]) for m in conn.sent] == [
        ("next", []), ("next", []), ("next", share_a), ("documents", share_b)]
    assert workers.REPORT_EVERY > shares.MAX_CHUNK  # a share's reports wait for it
