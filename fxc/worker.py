"""`fxc worker`: a Bazel persistent worker (its JSON protocol), so that an action per
document costs the document's work, not a process's start.

Why: under a build engine each action is a process, and an fxc process spends 0.1-0.3 s
starting (Python, lxml, the generator's modules, glslang's symbol tables) before a small
document's few milliseconds of work: the CTS corpus's 430 documents as one action each
took 53-56 s on two cores, where one `fxc build` takes 1.2 s. Bazel keeps a persistent
worker process and sends it one request per action; fxc's modules, glslang's tables and
the stages it compiled stay loaded between them.

The protocol (bazel.build/remote/creating, "JSON"): Bazel starts `fxc worker
--persistent_worker` (the action's arguments before its flagfile, then that flag) and
writes WorkRequests to its stdin, JSON objects one after another
(`{"arguments": [...], "inputs": [...], "requestId": 0}`); the worker answers each on
stdout with a WorkResponse (`{"exitCode": N, "output": "...", "requestId": N}`), and
writes nothing else there. The request's arguments are an fxc command line
(`compile DOC -o OUT ...`), run as `fxc` runs it: the same outputs, byte for byte, and
its exit status and everything it printed in the response. Anything else that reaches
the process's stdout (a native library's print) is sent to stderr, Bazel's worker log,
so that it cannot break a response.

Without `--persistent_worker` (Bazel runs an action so where workers are off, or
remotely), `fxc worker ARGS...` runs the one command, a flagfile (`@FILE`, an argument a
line) expanded, and exits with its status.

A worker lives as long as Bazel's server, hours; Bazel starts it again only when the
tool's own files change, which a wrapper script around an installed fxc does not. So
when a request arrives (at most once a second, `RECHECK_S`) the worker looks at fxc's
files (`fxc.code_id.code_stamp`), and where one changed (an upgrade, an edit in a
checkout) it starts itself again in place (`os.execv`: the same process for Bazel, the
same stdin and stdout) and hands the new one the request (`HANDED`), so that no request
is answered by code that is gone.
"""

from __future__ import annotations

import codecs
import contextlib
import io
import json
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from typing import IO

#: A request larger than this that is still not one JSON object is not Bazel's: the
#: worker stops (exit 2) rather than grow without end.
MAX_REQUEST = 64 << 20
#: Seconds between two looks at fxc's files (a look is about a millisecond of stats).
RECHECK_S = 1.0
#: The environment variable a worker started again in place finds its first input in.
HANDED = "FXC_WORKER_HANDED"


def persistent() -> int:
    """`fxc worker --persistent_worker`: serve this process's stdin until it ends."""
    stdin = _Input(sys.stdin.fileno(), _Restart(_protocol_stream()))
    return serve(stdin, stdin.restart.protocol, stdin.between_requests)


def run_one(args: list[str]) -> int:
    """One fxc command line, its flagfiles expanded (`@FILE`: an argument a line)."""
    from .cli import main as fxc_main

    try:
        expanded = expand_flagfiles(args)
    except OSError as exc:
        sys.stderr.write(f"fxc worker: error: {exc.filename}: {exc.strerror or exc}\n")
        return 2
    if expanded[:1] == ["worker"]:
        sys.stderr.write("fxc worker: error: a request cannot start another worker\n")
        return 2
    try:
        return fxc_main(expanded)
    except SystemExit as exc:  # argparse: a usage error (2), or --help (0)
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)


def expand_flagfiles(args: list[str]) -> list[str]:
    """`args` with each `@FILE` (and `--flagfile=FILE`) replaced by the lines of FILE, as
    Bazel writes a param file in its "multiline" format."""
    out: list[str] = []
    for arg in args:
        name = arg[1:] if arg.startswith("@") else arg[11:] \
            if arg.startswith("--flagfile=") else None
        if name is None:
            out.append(arg)
            continue
        with open(name, encoding="utf-8") as f:
            out += f.read().splitlines()
    return out


def serve(requests: Iterable[str], responses: IO[str],
          idle: Callable[[], None] | None = None) -> int:
    """Answer each WorkRequest read from `requests` (text as it arrives) on `responses`,
    until it ends; `idle` is called whenever nothing of a request is read but not
    answered (before the first, after each answer)."""
    for request in read_requests(requests, idle):
        if request is None:
            sys.stderr.write("fxc worker: error: stdin is not a stream of JSON objects\n")
            return 2
        responses.write(json.dumps(handle(request)) + "\n")
        responses.flush()
    return 0


class _Input:
    """stdin as it arrives, as soon as it does: Bazel ends a request with its closing
    brace, no newline, and waits for the answer, so a reader of lines (Python's file
    iteration, readline) would wait for the next request before answering this one (the
    last never: seen with Bazel 4.2, every action hung). A worker started again in place
    reads first what the one before it handed over (`HANDED`)."""

    def __init__(self, fd: int, restart: _Restart) -> None:
        self.fd, self.restart = fd, restart
        self.idle = False  # nothing of a request read and not answered

    def between_requests(self) -> None:
        self.idle = True

    def __iter__(self) -> Iterator[str]:
        handed = os.environ.pop(HANDED, None)
        if handed:
            yield handed
        decoder = codecs.getincrementaldecoder("utf-8")("replace")
        while True:
            data = os.read(self.fd, 1 << 16)
            text = decoder.decode(data, final=not data)
            if self.idle and text.strip() and not decoder.getstate()[0]:
                self.restart.if_changed(text)  # a new request begins: by fxc as it is now
            self.idle = False
            if text:
                yield text
            if not data:
                return


def read_requests(chunks: Iterable[str], idle: Callable[[], None] | None = None
                  ) -> Iterator[dict | None]:
    """The JSON objects in `chunks` (text as it arrives), one after another, however it is
    split (one a line, a pretty-printed one, none ending in a newline); None, then the
    end, where what is there cannot become one. `idle` is called before each wait for
    more text while none is pending."""
    decoder = json.JSONDecoder()
    pending = ""
    source = iter(chunks)
    while True:
        if idle is not None and not pending.strip():
            idle()
        chunk = next(source, None)
        if chunk is None:
            break
        pending += chunk
        while pending.strip():
            text = pending.lstrip()
            try:
                value, end = decoder.raw_decode(text)
            except ValueError:
                if len(pending) > MAX_REQUEST:
                    yield None
                    return
                break  # not whole yet: more lines
            pending = text[end:]
            yield value if isinstance(value, dict) else None
            if not isinstance(value, dict):
                return
    if pending.strip():
        yield None


def handle(request: dict) -> dict:
    """One WorkRequest's WorkResponse: the command's exit status and all it printed."""
    request_id = request.get("requestId", 0)
    arguments = request.get("arguments", [])
    if not isinstance(arguments, list) or not all(isinstance(a, str) for a in arguments):
        return {"exitCode": 2, "output": "fxc worker: error: the request's arguments are "
                "not a list of strings\n", "requestId": request_id}
    printed = _Captured()
    with printed.streams():
        code = run_one(arguments)
    return {"exitCode": code, "output": printed.text(), "requestId": request_id}


class _Captured:
    """stdout and stderr of one request, in the order written, as text and as bytes (a
    command may write either way)."""

    def __init__(self) -> None:
        self.raw = io.BytesIO()
        self.stream = io.TextIOWrapper(self.raw, encoding="utf-8", errors="replace",
                                       write_through=True)

    @contextlib.contextmanager
    def streams(self) -> Iterator[None]:
        with contextlib.redirect_stdout(self.stream), contextlib.redirect_stderr(self.stream):
            yield

    def text(self) -> str:
        self.stream.flush()
        return self.raw.getvalue().decode("utf-8", errors="replace")


class _Restart:
    """The worker started again in place once fxc's files changed (`code_stamp`)."""

    def __init__(self, protocol: IO[str]) -> None:
        from .code_id import code_stamp

        self.protocol = protocol
        self.stamp = code_stamp()
        self.looked = time.monotonic()

    def if_changed(self, arrived: str) -> None:
        """Start again in place, handing over `arrived` (all that was read of the next
        request), where fxc's files changed; else nothing."""
        from .code_id import code_stamp

        if time.monotonic() - self.looked < RECHECK_S or len(arrived) > 1 << 16:
            return  # (a request that large waits for the next look: the environment's)
        self.looked = time.monotonic()
        if code_stamp() == self.stamp:
            return
        sys.stderr.write("fxc worker: fxc's files changed since this worker started; "
                         "starting it again\n")
        sys.stderr.flush()
        self.protocol.flush()
        os.dup2(self.protocol.fileno(), 1)  # the protocol's stdout, as Bazel gave it
        os.environ[HANDED] = arrived
        os.execv(sys.executable, [sys.executable, *sys.orig_argv[1:]])


def _protocol_stream() -> IO[str]:
    """The responses' stream: the process's stdout as it was, and file descriptor 1 made
    stderr's from now on, so that nothing but a response ever reaches Bazel there."""
    sys.stdout.flush()
    protocol = os.fdopen(os.dup(1), "w", encoding="utf-8")
    os.dup2(2, 1)
    return protocol
