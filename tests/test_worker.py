"""`fxc worker`: Bazel's persistent-worker protocol (JSON), spoken as Bazel documents it
(bazel.build/remote/creating): a process fed WorkRequests on stdin, answering each with
a WorkResponse on stdout and nothing else there (`fxc.worker`)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from build_tree import ALL, make_tree, snapshot

REPO = Path(__file__).resolve().parent.parent


def _fxc() -> list[str]:
    exe = Path(sys.executable).parent / "fxc"
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "fxc"]


class Worker:
    """`fxc worker --persistent_worker` in `cwd`, as Bazel runs it."""

    def __init__(self, cwd: Path) -> None:
        self.proc = subprocess.Popen([*_fxc(), "worker", "--persistent_worker"], cwd=cwd,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True,
                                     env={**os.environ, "PYTHONPATH": str(REPO)})

    def send(self, text: str) -> dict:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(text)
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        assert line, self.close()[1]
        return json.loads(line)  # one response, one line: nothing else on stdout

    def ask(self, arguments: list[str], request_id: int = 0) -> dict:
        return self.send(json.dumps({"arguments": arguments, "inputs": [],
                                     "requestId": request_id}) + "\n")

    def close(self) -> tuple[int, str, str]:
        out, err = self.proc.communicate(timeout=120)
        return self.proc.returncode, out, err


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    make_tree(tmp_path / "assets")
    return tmp_path


def test_requests_give_what_each_command_gives(tree: Path) -> None:
    """Each request is `fxc compile` of one document: the same tree, byte for byte, as
    the command run on its own; its exit status and what it printed are the response's,
    with the request's id; the worker ends, status 0, when stdin does."""
    worker = Worker(tree)
    for k, name in enumerate(ALL):
        response = worker.ask(["compile", f"assets/{name}", "-o", f"worker/{name}",
                               "--no-cache"], request_id=k + 1)
        assert response["exitCode"] == 0 and response["requestId"] == k + 1, response
        assert f"-> worker/{name}/manifest.json" in response["output"]
    rc, out, _err = worker.close()
    assert (rc, out) == (0, "")
    for name in ALL:
        alone = subprocess.run([*_fxc(), "compile", f"assets/{name}", "-o", f"alone/{name}",
                                "--no-cache"], cwd=tree, capture_output=True, text=True,
                               env={**os.environ, "PYTHONPATH": str(REPO)})
        assert alone.returncode == 0, alone.stderr
        assert {k: v[0] for k, v in snapshot(tree / "worker" / name).items()} == \
            {k: v[0] for k, v in snapshot(tree / "alone" / name).items()} != {}


def test_failures_and_printed_output_stay_in_their_response(tree: Path) -> None:
    """A document's error is exit 1, a usage error exit 2 (argparse's message in the
    output), and a command that prints to stdout (`inspect`) prints into its response:
    the worker goes on serving after each."""
    worker = Worker(tree)
    missing = worker.ask(["compile", "assets/none.dae", "-o", "out"], 7)
    assert missing["exitCode"] == 1 and "FXC003" in missing["output"], missing
    usage = worker.ask(["compile", "assets/plain.dae"], 8)
    assert usage["exitCode"] == 2 and "-o/--output" in usage["output"], usage
    inspected = worker.ask(["inspect", "--json", "assets/plain.dae"], 9)
    assert inspected["exitCode"] == 0
    assert json.loads(inspected["output"])["documents"][0]["source"] == "assets/plain.dae"
    nested = worker.ask(["worker", "--persistent_worker"])
    assert nested["exitCode"] == 2
    pretty = worker.send(json.dumps({"arguments": ["inspect", "assets/plain.dae"],
                                     "requestId": 10}, indent=2) + "\n")
    assert pretty["exitCode"] == 0 and pretty["requestId"] == 10
    # as Bazel writes one: no newline after the closing brace, and waits for the answer
    bare = worker.send(json.dumps({"arguments": ["inspect", "assets/plain.dae"],
                                   "requestId": 11}))
    assert bare["exitCode"] == 0 and bare["requestId"] == 11
    assert worker.close()[:2] == (0, "")


def test_what_is_not_a_request_stops_the_worker(tree: Path) -> None:
    worker = Worker(tree)
    assert worker.proc.stdin is not None
    worker.proc.stdin.write("[1, 2]\n")
    rc, out, err = worker.close()
    assert (rc, out) == (2, "") and "not a stream of JSON objects" in err


def test_without_persistent_worker_it_runs_the_one_command(tree: Path) -> None:
    """Where Bazel runs the action as a process (workers off, remote execution), the
    worker's command line is the command, its arguments in a flagfile a line each."""
    flagfile = tree / "args.txt"
    flagfile.write_text("compile\nassets/wood1.dae\n-o\nonce\n--no-cache\n")
    proc = subprocess.run([*_fxc(), "worker", f"@{flagfile}"], cwd=tree, capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stderr
    assert (tree / "once" / "manifest.json").is_file()
    flagfile.write_text("compile\nassets/none.dae\n-o\nonce\n")
    proc = subprocess.run([*_fxc(), "worker", f"@{flagfile}"], cwd=tree, capture_output=True,
                          text=True, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 1 and "FXC003" in proc.stderr


def test_the_worker_starts_again_when_fxc_changes(tree: Path, tmp_path: Path) -> None:
    """Bazel keeps a worker for hours and starts it again only when the tool's own files
    change, which a wrapper around an installed fxc does not: the worker answered with
    the code it started with after fxc was upgraded. It now looks at fxc's files as a
    request arrives and starts itself again in place (the same process, stdin and
    stdout), handing the request over: the new code answers it."""
    import shutil
    import time

    copy = tmp_path / "fxc-copy"
    for name in ("fxc", "profiles", "templates", "schemas"):
        shutil.copytree(REPO / name, copy / name, ignore=shutil.ignore_patterns("__pycache__"))
    proc = subprocess.Popen([sys.executable, "-m", "fxc", "worker", "--persistent_worker"],
                            cwd=tree, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(copy)})
    worker = Worker.__new__(Worker)
    worker.proc = proc
    first = worker.ask(["--version"], 1)
    assert first["exitCode"] == 0 and "upgraded" not in first["output"], first
    pid = proc.pid
    init = copy / "fxc" / "__init__.py"
    text = init.read_text()
    assert text.count('__version__ = "') == 1
    init.write_text(text.replace('__version__ = "', '__version__ = "upgraded-'))
    time.sleep(1.1)  # its looks are a second apart at most (fxc.worker.RECHECK_S)
    second = worker.ask(["--version"], 2)
    assert second["exitCode"] == 0 and second["requestId"] == 2
    assert "fxc upgraded-" in second["output"], second  # the new code answered
    assert worker.ask(["inspect", "assets/plain.dae"], 3)["exitCode"] == 0
    rc, out, err = worker.close()
    assert (rc, out, proc.pid) == (0, "", pid)
    assert err.count("fxc's files changed since this worker started; starting it again") == 1
