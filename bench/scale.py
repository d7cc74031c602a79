"""Benchmark: how time and peak memory grow with the number of materials.

For 1,000, 10,000 and 100,000 materials (bench/library.py, seeded, exporter-like), in two
shapes:

- one document holding every material (the worst case for memory: the document is parsed
  and resolved whole; 100,000 materials are over the default `document_nodes` limit, so
  that row runs once with the defaults, which refuse it with FXC015, and once with the
  limit raised);
- documents of 1,000 materials each (an asset tree: `fxc compile DIR` reads, compiles,
  writes and releases them a group at a time, so peak memory should not grow with their
  number).

Each row runs `fxc inspect` (the parse-and-resolve floor) and `fxc compile` (all three
targets, no cache) as child processes in this run, and prints seconds, peak RSS, the
ratios to inspect, and MiB per 1,000 materials.

Run: `.venv/bin/python bench/scale.py [--sizes 1000,10000,100000] [--seed S]`. Not a test.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
from build_bench import FXC, measure, warm_bytecode  # noqa: E402  (one way to measure)
from library import write_library  # noqa: E402

PER_DOCUMENT = 1000


def _row(label: str, n: int, inspect: dict, compile_: dict) -> str:
    mib = compile_["peak_kib"] / 1024
    return (f"  {label:<34} inspect {inspect['seconds']:7.2f} s {inspect['peak_kib'] / 1024:6.0f}"
            f" MiB rc {inspect['rc']} | compile {compile_['seconds']:7.2f} s "
            f"({compile_['seconds'] / inspect['seconds']:4.2f}x) {mib:6.0f} MiB "
            f"({compile_['peak_kib'] / inspect['peak_kib']:4.2f}x, "
            f"{mib / (n / 1000):6.1f} MiB per 1k) rc {compile_['rc']}")


def _run(folder: Path, inputs: list[str], extra: list[str]) -> tuple[dict, dict]:
    inspect = measure([[*FXC, "inspect", *extra, *inputs]], folder)
    compile_ = measure([[*FXC, "compile", *extra, *inputs, "-o", str(folder / "out"),
                         "--no-cache"]], folder)
    return inspect, compile_


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="1000,10000,100000")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    sizes = [int(x) for x in a.sizes.split(",")]
    warm_bytecode()
    print(f"fxc scale benchmark; python {sys.version.split()[0]}; seed {a.seed}")
    with tempfile.TemporaryDirectory(prefix="fxc-scale-") as tmp:
        for n in sizes:
            one = Path(tmp) / f"one-{n}"
            write_library(one, n, a.seed)
            print(f"== {n} materials ==")
            if n > 50_000:
                i, c = _run(one, ["library.dae"], [])
                print(_row("one document, default limits", n, i, c))
                i, c = _run(one, ["library.dae"], ["--limit", "document_nodes=20000000"])
                print(_row("one document, document_nodes raised", n, i, c))
            else:
                i, c = _run(one, ["library.dae"], [])
                print(_row("one document", n, i, c))
            many = Path(tmp) / f"many-{n}"
            for k in range(max(1, n // PER_DOCUMENT)):
                write_library(many / f"d{k:04d}", min(n, PER_DOCUMENT), a.seed + k)
            i, c = _run(many, ["."], [])
            print(_row(f"{max(1, n // PER_DOCUMENT)} documents of {min(n, PER_DOCUMENT)}", n,
                       i, c))
            sys.stdout.flush()


if __name__ == "__main__":
    main()
