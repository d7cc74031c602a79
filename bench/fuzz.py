"""Long fuzz campaigns: coverage-guided (atheris) for N seconds and M structure-aware
mutants through the whole CLI, each distinct failure minimised and written out.

    python bench/fuzz.py --seconds 1800 --mutants 10000 [--out DIR] [--seed S]

- atheris runs `tests/fuzzing/atheris_target.py` in a subprocess (niced), from a snapshot
  of the sources (WORK/snapshot: fxc/, templates/, profiles/... copied at its start, so
  that others editing the working tree cannot change the code under it), on a corpus
  folder seeded from the carried conformance corpus, tests/data/**/*.dae and examples/
  (shrunk: number arrays cut), for `--seconds` in all; a run that stops early (a hang past
  libFuzzer's -timeout, an out-of-memory) is recorded and restarted for the time left.
  Its findings (FXC_FUZZ_FINDINGS) are re-checked and minimised here afterwards.
- meanwhile this process runs `--mutants` mutants (`tests/fuzzing/mutator.py`, mutant k
  drawn from random.Random(f"{seed}:{k}")) through `fxc inspect --json`, `fxc inspect`,
  `fxc compile`, `fxc lint` and, every fifth, `fxc build`, in process
  (`tests/fuzzing/harness.py: check_cli`). `--sequential` runs the mutants after atheris.
- every distinct failure (by signature) is minimised (delta debugging over elements,
  then lines: tests/fuzzing/minimise.py) and written to DIR (default
  tests/data/fuzz-regressions/new/) as <key>.dae (or .zae) and <key>.txt (how it failed,
  the traceback, how to reproduce it). tests/test_fuzz.py replays every input in
  tests/data/fuzz-regressions/: move a new one there once it is fixed.

Prints the counts, the seeds, and libFuzzer's final coverage (`cov:` edges, `ft:` features).
Every finding is replayed in a fresh process at the end (`--replay FILE...` does that by
hand): in a working tree others edit, a module changed under a running campaign can fail
inputs that the code on disk handles; the target restarts itself when fxc's sources change.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

from fuzzing import harness, minimise, mutator, seeds  # noqa: E402

TARGET = REPO / "tests" / "fuzzing" / "atheris_target.py"
SELF_CHECK_FAILED = 17  # tests/fuzzing/atheris_target.py: fxc fails on a good document
TREE_CHANGED = 18  # tests/fuzzing/atheris_target.py: fxc's sources changed under the run
_COV = re.compile(r"#(\d+)\s+\w+\s+cov: (\d+) ft: (\d+) corp: (\d+)/")
_STAT = re.compile(r"stat::(\w+):\s+(\d+)")


# ------------------------------------------------------------------ atheris

#: what the coverage-guided run needs of the tree, copied so that edits made to the working
#: tree during a campaign (it is shared) cannot change the code under a running fuzzer
SNAPSHOT = ("fxc", "templates", "profiles", "schemas", "examples", "tests/fuzzing",
            "tests/data/programmable", "tests/data/lenient")


def snapshot(dest: Path) -> str:
    """Copy the sources into `dest`; returns a hash of the Python, template and profile
    files copied (the code the campaign fuzzed, for its summary)."""
    import hashlib

    if dest.exists():
        shutil.rmtree(dest)
    for rel in SNAPSHOT:
        shutil.copytree(REPO / rel, dest / rel,
                        ignore=shutil.ignore_patterns("__pycache__", "_output", "*.tmp"))
    h = hashlib.sha256()
    for f in sorted(dest.rglob("*")):
        if f.suffix in (".py", ".j2", ".toml") and f.is_file():
            h.update(f.relative_to(dest).as_posix().encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:16]


class Atheris:
    """The coverage-guided half, in a subprocess, restarted until its time is spent."""

    def __init__(self, seconds: int, seed: int, work: Path, corpus: Path,
                 log: Path) -> None:
        self.seconds, self.seed, self.work, self.corpus, self.log = (
            seconds, seed, work, corpus, log)
        self.findings = work / "atheris-findings"
        self.artifacts = work / "artifacts"
        self.runs = 0
        self.cov = self.ft = self.corp = 0
        self.starts = 0
        self.stops: list[str] = []
        self.stats: dict[str, int] = {}
        self.broken = 0  # starts refused by the target's self-check
        self.tree_changes = 0  # runs ended because fxc's sources changed under them
        self.sources: list[str] = []  # hash of the snapshot each run fuzzed

    def seed_corpus(self) -> int:
        self.corpus.mkdir(parents=True, exist_ok=True)
        n = 0
        for path, data in seeds.seeds():
            dest = self.corpus / seeds.seed_name(path)
            if not dest.exists():
                dest.write_bytes(data)
            n += 1
        return n

    def run(self) -> None:
        self.findings.mkdir(parents=True, exist_ok=True)
        self.artifacts.mkdir(parents=True, exist_ok=True)
        deadline = time.monotonic() + self.seconds
        env = dict(os.environ, FXC_FUZZ_FINDINGS=str(self.findings), PYTHONHASHSEED="0")
        with self.log.open("a", encoding="utf-8") as log:
            while (left := int(deadline - time.monotonic())) > 5:
                seed = self.seed + self.starts
                self.starts += 1
                snap = self.work / "snapshot"
                self.sources.append(snapshot(snap))
                target = snap / TARGET.relative_to(REPO)
                cmd = ["nice", "-n", "10", sys.executable, str(target),
                       f"-max_total_time={left}", f"-seed={seed}", "-max_len=65536",
                       "-timeout=60", "-rss_limit_mb=4096", "-print_final_stats=1",
                       f"-artifact_prefix={self.artifacts}/", str(self.corpus)]
                log.write(f"$ {' '.join(cmd)}\n")
                log.flush()
                proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                        text=True, errors="replace", env=env, cwd=self.work)
                assert proc.stdout is not None
                last = 0  # inputs this run executed (libFuzzer counts per run)
                for line in proc.stdout:
                    log.write(line)
                    m = _COV.search(line)
                    if m:
                        last = int(m.group(1))
                        self.cov, self.ft = max(self.cov, int(m.group(2))), max(
                            self.ft, int(m.group(3)))
                        self.corp = int(m.group(4))
                    s = _STAT.search(line)
                    if s:
                        self.stats[s.group(1)] = self.stats.get(s.group(1), 0) + int(s.group(2))
                        if s.group(1) == "number_of_executed_units":
                            last = int(s.group(2))
                    if "ERROR: libFuzzer" in line or "==ERROR" in line:
                        self.stops.append(line.strip())
                rc = proc.wait()
                self.runs += last
                log.write(f"[exit {rc}]\n")
                log.flush()
                if rc == SELF_CHECK_FAILED:  # fxc broken before fuzzing (a tree mid-edit)
                    self.broken += 1
                    time.sleep(20)
                    continue
                if rc == TREE_CHANGED:  # sources edited under the run: go on with new code
                    self.tree_changes += 1
                    continue
                if rc != 0:
                    self.stops.append(f"exit status {rc}")


# ------------------------------------------------------------------ CLI mutants

def _support(path: Path) -> list[Path]:
    return harness._support_dirs(path)


def _cli_finding(data: bytes, support: list[Path], build: bool) -> harness.Finding | None:
    sb = harness.Sandbox(support=support)
    try:
        sb.put(data)
        return harness.check_cli(sb, build=build, hang_seconds=120)
    finally:
        sb.remove()


def _inproc_finding(data: bytes, support: list[Path]) -> harness.Finding | None:
    sb = harness.Sandbox(support=support)
    try:
        sb.put(data)
        with harness.time_limit(120):
            return harness.run_in_process(sb)
    except harness.HangError as exc:
        return harness.Finding("hang", "hang in process", str(exc))
    finally:
        sb.remove()


def _write(out: Path, finding: harness.Finding, data: bytes, small: bytes, how: str) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    suffix = ".zae" if small[:2] == b"PK" else ".dae"
    path = out / f"{finding.key()}{suffix}"
    path.write_bytes(small)
    (out / f"{finding.key()}.txt").write_text(
        f"kind: {finding.kind}\nsignature: {finding.signature}\nfound by: {how}\n"
        f"original: {len(data)} bytes, minimised: {len(small)} bytes\n\n{finding.detail}\n",
        encoding="utf-8")
    return path


def run_mutants(n: int, seed: int, out: Path, found: dict, progress: bool = True,
                minimise_budget: int = 300) -> int:
    pool = seeds.seeds()
    start = time.monotonic()
    for k in range(n):
        rng = random.Random(f"{seed}:{k}")
        path, data = seeds.pick(rng, pool)
        mutant = mutator.mutate(data, rng)
        build = k % 5 == 0
        support = _support(path)
        finding = _cli_finding(mutant, support, build)
        if finding is not None:
            how = f"CLI mutant {k} of seed {seed} ({seeds.seed_name(path)}; build={build})"
            check = _cli_finding
            # the CLI only says "internal error (ValueError: ...)"; the same input in
            # process names the place, so two bugs with one message stay two findings
            inproc = _inproc_finding(mutant, support)
            if inproc is not None:
                finding, check = inproc, (lambda d, s, _b: _inproc_finding(d, s))
            if finding.signature not in found:
                sig = finding.signature

                def same(candidate: bytes, sig=sig, support=support, build=build,
                         check=check) -> bool:
                    f = check(candidate, support, build)
                    return f is not None and f.signature == sig

                small = minimise.minimise(mutant, same, budget=minimise_budget)
                written = _write(out, finding, mutant, small, how)
                found[sig] = {"kind": finding.kind, "count": 1, "first": how,
                              "file": str(written), "mutants": [k]}
                print(f"FINDING {finding.key()}: {sig} -> {written}", flush=True)
            else:
                found[finding.signature]["count"] += 1
                if len(found[finding.signature].setdefault("mutants", [])) < 50:
                    found[finding.signature]["mutants"].append(k)
        if progress and (k + 1) % 500 == 0:
            rate = (k + 1) / (time.monotonic() - start)
            print(f"mutants: {k + 1}/{n} ({rate:.1f}/s), {len(found)} distinct finding(s)",
                  flush=True)
        if (k + 1) % 1000 == 0:
            from fxc import glslang

            glslang.clear_cache()
    return n


def triage_atheris(folder: Path, out: Path, found: dict) -> None:
    support = [REPO / "tests" / "data" / "programmable" / "shaders",
               REPO / "tests" / "data" / "programmable" / "textures"]
    for raw in sorted(folder.glob("*.input")):
        data = raw.read_bytes()
        finding = _inproc_finding(data, support)
        if finding is None:
            print(f"atheris finding {raw.name} no longer fails in a fresh process", flush=True)
            continue
        if finding.signature in found:
            found[finding.signature]["count"] += 1
            continue
        sig = finding.signature

        def same(candidate: bytes, sig=sig) -> bool:
            f = _inproc_finding(candidate, support)
            return f is not None and f.signature == sig

        small = minimise.minimise(data, same)
        written = _write(out, finding, data, small, f"atheris ({raw.name})")
        found[sig] = {"kind": finding.kind, "count": 1, "first": f"atheris {raw.name}",
                      "file": str(written)}
        print(f"FINDING {finding.key()}: {sig} -> {written}", flush=True)


def replay(paths: list[Path]) -> int:
    """Each input through the in-process check and the CLI check, in this (fresh)
    process: prints `clean` or the signature. Exit 1 if any still fails."""
    support = [REPO / "tests" / "data" / "programmable" / "shaders",
               REPO / "tests" / "data" / "programmable" / "textures"]
    bad = 0
    for path in paths:
        data = path.read_bytes()
        finding = _inproc_finding(data, support) or _cli_finding(data, support, True)
        print(f"{path}: {'clean' if finding is None else finding.signature}", flush=True)
        bad += finding is not None
    return 1 if bad else 0


def confirm(found: dict) -> None:
    """Replay each written finding in a new process, on the sources as they are now: one
    that passes there was fixed during the campaign, or came from sources edited under
    the running campaign (a shared working tree) rather than from the input."""
    for info in found.values():
        r = subprocess.run([sys.executable, __file__, "--replay", info["file"]],
                           capture_output=True, text=True, cwd=REPO)
        info["still_fails_in_a_fresh_process"] = r.returncode == 1
        print(f"confirm {info['file']}: {r.stdout.strip()}", flush=True)


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    if argv[:1] == ["--replay"]:
        return replay([Path(a) for a in argv[1:]])
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=int, default=60, help="coverage-guided time (atheris)")
    ap.add_argument("--mutants", type=int, default=1000, help="structure-aware CLI mutants")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=REPO / "tests" / "data" / "fuzz-regressions"
                    / "new", help="where minimised failing inputs go")
    ap.add_argument("--work", type=Path, help="libFuzzer corpus, logs, raw findings "
                    "(default: a new folder under the temp dir)")
    ap.add_argument("--sequential", action="store_true",
                    help="run the CLI mutants after atheris, not alongside it")
    args = ap.parse_args(argv)

    work = (args.work or Path(tempfile.mkdtemp(prefix="fxc-fuzz-campaign-"))).resolve()
    work.mkdir(parents=True, exist_ok=True)
    out = args.out.resolve()
    found: dict[str, dict] = {}
    t0 = time.monotonic()
    fuzzer = Atheris(args.seconds, args.seed, work, work / "corpus", work / "atheris.log")
    n_seeds = fuzzer.seed_corpus() if args.seconds > 0 else len(seeds.seeds())
    print(f"work: {work}\nseeds: {n_seeds} documents (of {len(seeds.seed_paths())}; "
          f"<= {seeds.MAX_SEED_BYTES} bytes after shrinking)\nseed: {args.seed}", flush=True)
    thread = None
    if args.seconds > 0:
        thread = threading.Thread(target=fuzzer.run, daemon=True,
                                  name=harness.UNWATCHED_THREAD)
        thread.start()
        if args.sequential:
            thread.join()
    mutants = run_mutants(args.mutants, args.seed, out, found) if args.mutants else 0
    t_mutants = time.monotonic() - t0
    if thread is not None:
        thread.join()
        triage_atheris(fuzzer.findings, out, found)
        for art in sorted(fuzzer.artifacts.glob("*")):  # crash-/timeout-/oom- of libFuzzer
            out.mkdir(parents=True, exist_ok=True)
            shutil.copy(art, out / f"libfuzzer-{art.name}.input")
            print(f"libFuzzer artifact {art.name} -> {out}", flush=True)
    confirm(found)
    summary = {
        "seed": args.seed, "seed_documents": n_seeds,
        "atheris": {"seconds": args.seconds, "runs": fuzzer.runs, "cov": fuzzer.cov,
                    "ft": fuzzer.ft, "corpus": fuzzer.corp, "starts": fuzzer.starts,
                    "self_check_failures": fuzzer.broken,
                    "restarts_for_edited_sources": fuzzer.tree_changes,
                    "sources": fuzzer.sources,
                    "stops": fuzzer.stops, "stats": fuzzer.stats,
                    "log": str(fuzzer.log)},
        "mutants": {"count": mutants, "seconds": round(t_mutants, 1)},
        "findings": found, "out": str(out), "work": str(work),
        "seconds": round(time.monotonic() - t0, 1),
    }
    (work / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    print(json.dumps(summary, indent=2))
    return 1 if any(f.get("still_fails_in_a_fresh_process") for f in found.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
