"""Benchmark: `fxc lint` against `fxc compile` over the CTS corpus, in the same run.

`fxc lint` runs compile's own pipeline without writing anything, so it must cost no more
than `fxc compile` of the same inputs (issue 10); `--schema` adds XSD validation, which is
measured too so that its price is a number, not a guess. Every side runs in its own
process (glslang's cache is per process, so no side warms another), the sides alternate
within each repetition so that a noisy neighbour hurts them alike, and the median of the
repetitions is reported.

`fxc lint` is measured with `-j 1` too: its default, one worker process per CPU
(`fxc.lint.workers`), is no longer compile's one process, so `-j 1` is the like-for-like
side and the default is what a CI job gets. Both are measured twice: with no persistent
cache (`--no-cache`: what checking costs) and with one warm cache shared by every side
(what a CI re-run costs). Run:
`.venv/bin/python bench/lint_vs_compile.py [--repeat N]`; it prints wall and CPU seconds
per side and the ratios lint/compile and lint --schema/compile.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
from corpus import corpus_dir  # noqa: E402  (the tests' corpus)


def documents(root: Path) -> list[str]:
    """The CTS corpus's documents, relative to the corpus root, in sorted order."""
    cts = root / "cts"
    return sorted(str(p.relative_to(root)) for p in cts.rglob("*")
                  if p.suffix.lower() in (".dae", ".zae") and p.is_file())


def _cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)  # fxc and the tools it waited for
    return ru.ru_utime + ru.ru_stime


def timed(args: list[str], cwd: Path, product: Path) -> tuple[float, float]:
    """(wall seconds, CPU seconds) of one fxc run that must leave `product` behind; CPU
    time is the steadier number on a shared machine, wall time is what a user waits."""
    product.unlink(missing_ok=True)
    t0, c0 = time.perf_counter(), _cpu()
    r = subprocess.run([sys.executable, "-m", "fxc.cli", *args], cwd=cwd,
                       capture_output=True, check=False)
    elapsed, cpu = time.perf_counter() - t0, _cpu() - c0
    # 1: the corpus has documents with errors, on purpose; but a crash exits 1 too
    if r.returncode not in (0, 1) or not product.is_file():
        sys.exit(f"fxc {args[0]} failed ({r.returncode}): {r.stderr.decode()[-2000:]}")
    return elapsed, cpu


def measure(root: Path, docs: list[str], repeat: int, cache: list[str]
            ) -> dict[str, list[tuple[float, float]]]:
    """Each side `repeat` times, the order rotated, with the cache options `cache`."""
    sides: dict[str, list[tuple[float, float]]] = {"compile": [], "lint -j 1": [],
                                                   "lint": [], "lint --schema": []}
    for rep in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            report = Path(tmp) / "lint.json"
            lint = ["lint", *cache, "--format", "json", "--output", str(report)]
            commands = {
                "compile": (["compile", *cache, *docs, "-o", tmp], Path(tmp) / "manifest.json"),
                "lint -j 1": ([*lint, "-j", "1", *docs], report),
                "lint": ([*lint, *docs], report),
                "lint --schema": ([*lint, "--schema", *docs], report)}
            names = list(commands)
            k = rep % len(names)
            for name in names[k:] + names[:k]:  # rotate: no side always first
                args_, product = commands[name]
                sides[name].append(timed(args_, root, product))
    return sides


def show(title: str, sides: dict[str, list[tuple[float, float]]]) -> None:
    wall = {k: statistics.median(w for w, _ in v) for k, v in sides.items()}
    cpu = {k: statistics.median(c for _, c in v) for k, v in sides.items()}
    print(title)
    for k in sides:
        runs = ", ".join(f"{w:.2f}" for w, _ in sides[k])
        print(f"  fxc {k:<15}: {wall[k]:6.2f} s wall, {cpu[k]:6.2f} s CPU   (wall: {runs})")
    for k in ("lint -j 1", "lint", "lint --schema"):
        print(f"  ratio {k + ' / compile':<24}: {wall[k] / wall['compile']:5.2f} wall, "
              f"{cpu[k] / cpu['compile']:5.2f} CPU")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    root = corpus_dir()
    docs = documents(root)
    print(f"CTS corpus: {len(docs)} documents, 3 targets, median of {args.repeat}")
    show("no persistent cache (--no-cache: every stage through glslang):",
         measure(root, docs, args.repeat, ["--no-cache"]))
    with tempfile.TemporaryDirectory() as warm:  # one cache, filled before the timing
        timed(["compile", "--cache-dir", warm, *docs, "-o", warm + "/o"], root,
              Path(warm) / "o" / "manifest.json")
        show("warm shared cache (--cache-dir, filled by one compile first):",
             measure(root, docs, args.repeat, ["--cache-dir", warm]))


if __name__ == "__main__":
    main()
