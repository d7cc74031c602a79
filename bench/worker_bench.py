"""Benchmark: a build engine's action per document, as a process each against `fxc worker`
(Bazel's persistent worker, fxc.worker), with one `fxc build` of the same documents.

On the CTS corpus the tests carry (every document), each with an empty cache of its own,
measured in this run:
(a) `fxc compile DOC -o OUT --depfile ...` as one process per document, `--jobs` of them
    at a time (what Ninja, Make or Bazel without workers run);
(b) the same command lines as WorkRequests to `--jobs` persistent workers, each request
    to the worker that is free (what Bazel does with `supports-workers`);
(c) one `fxc build` of the same documents into one OUTDIR (one edge for the tree).
It prints each row's seconds, its ratio to (a), and the peak memory of its largest
process (a worker's, for (b)). Not a test.

Run: `.venv/bin/python bench/worker_bench.py [--jobs N] [--limit N]`.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
from corpus import all_documents, corpus_dir  # noqa: E402  (the tests' corpus)

FXC = [sys.executable, "-m", "fxc"]


def _env() -> dict:
    env = dict(os.environ)  # the bytecode cache on, as an installed fxc has it
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def compile_args(doc: str, out: Path, cache: Path) -> list[str]:
    return ["compile", doc, "-o", str(out / doc), "--depfile", str(out / doc / "manifest.json.d"),
            "--cache-dir", str(cache)]


def processes(docs: list[str], cwd: Path, out: Path, cache: Path, jobs: int) -> float:
    """(a): a process per document, `jobs` at a time."""
    def one(doc: str) -> int:
        return subprocess.run([*FXC, *compile_args(doc, out, cache)], cwd=cwd, env=_env(),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode

    t = time.perf_counter()
    with ThreadPoolExecutor(jobs) as pool:
        codes = list(pool.map(one, docs))
    assert max(codes) <= 1, codes
    return time.perf_counter() - t


def workers(docs: list[str], cwd: Path, out: Path, cache: Path, jobs: int
            ) -> tuple[float, int]:
    """(b): the same through `jobs` persistent workers; (seconds, largest peak KiB)."""
    t = time.perf_counter()
    procs = [subprocess.Popen([*FXC, "worker", "--persistent_worker"], cwd=cwd, env=_env(),
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
             for _ in range(jobs)]
    free: queue.Queue = queue.Queue()
    for p in procs:
        free.put(p)
    lock = threading.Lock()
    codes: list[int] = []

    def one(doc: str) -> None:
        p = free.get()
        p.stdin.write(json.dumps({"arguments": compile_args(doc, out, cache),
                                  "requestId": 0}) + "\n")
        p.stdin.flush()
        response = json.loads(p.stdout.readline())
        with lock:
            codes.append(response["exitCode"])
        free.put(p)

    with ThreadPoolExecutor(jobs) as pool:
        list(pool.map(one, docs))
    peak = max(_peak_kib(p.pid) for p in procs)
    for p in procs:
        p.stdin.close()
        p.wait()
    assert max(codes) <= 1, codes
    return time.perf_counter() - t, peak


def _peak_kib(pid: int) -> int:
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmHWM:"))


def one_build(docs: list[str], cwd: Path, out: Path, cache: Path) -> float:
    """(c): one `fxc build` of the documents."""
    t = time.perf_counter()
    subprocess.run([*FXC, "build", *docs, "-o", str(out), "--cache-dir", str(cache)],
                   cwd=cwd, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--limit", type=int, help="only the first N documents")
    args = ap.parse_args()
    root = corpus_dir()
    docs = [str(Path(d).relative_to(root)) for d in all_documents()][:args.limit]
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(REPO / "fxc")],
                   env=_env(), check=True, stdout=subprocess.DEVNULL)
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        print(f"CTS corpus: {len(docs)} documents, {args.jobs} at a time, empty caches")
        a = processes(docs, root, base / "a", base / "ca", args.jobs)
        print(f"  (a) a process per document (fxc compile)   {a:7.2f} s")
        b, peak = workers(docs, root, base / "b", base / "cb", args.jobs)
        print(f"  (b) {args.jobs} persistent workers (fxc worker)   {b:7.2f} s  {a / b:5.1f}x "
              f"faster than (a)  peak {peak / 1024:.0f} MiB a worker")
        c = one_build(docs, root, base / "c", base / "cc")
        print(f"  (c) one fxc build                          {c:7.2f} s  {a / c:5.1f}x "
              f"faster than (a)")
        peak_children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        print(f"  largest process of all three: {peak_children / 1024:.0f} MiB")
        same = _same_outputs(base / "a", base / "b")
        print(f"  (a) and (b) wrote the same files, byte for byte: {same}")
        shutil.rmtree(base, ignore_errors=True)


def _same_outputs(one: Path, other: Path) -> bool:
    def files(top: Path) -> dict[str, bytes]:
        return {str(p.relative_to(top)): p.read_bytes() for p in top.rglob("*")
                if p.is_file() and not p.name.endswith(".d")}

    return files(one) == files(other)


if __name__ == "__main__":
    main()
