"""Benchmark: `fxc compile` over the test corpus against bare glslangValidator.

Both sides are measured in this run, on this machine, so the ratio means something even
on a shared, noisy box:

- fxc: the whole job (load, read, resolve, generate, compile, validate, reflect, write)
  for every document of the carried test corpus (tests/data/corpus/tree/, through
  tests/corpus.py, the same files the tests read), all three targets, in one process;
- baseline: what a build would spend just running the tools once per distinct shader that
  fxc emitted — `glslangValidator FILE` for each GLSL / GLSL ES stage,
  `glslangValidator -V` for each Vulkan stage and `spirv-val` for each module — in
  sequence, as a shell loop would.

Run: `.venv/bin/python bench/compile_corpus.py [--repeat N]`. It prints seconds and the
ratio fxc/baseline (below 1 means fxc, with its per-text compile cache and parallel
prefetch, costs less than invoking the tools naively once per shader).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
from corpus import all_documents, corpus_dir  # noqa: E402  (the tests' corpus)


def run_fxc(out: Path) -> float:
    root = corpus_dir()
    docs = [str(p.relative_to(root)) for p in all_documents()]
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "fxc.cli", "compile", *docs, "-o", str(out)],
                   cwd=root, check=True, capture_output=True)
    return time.perf_counter() - t0


def run_baseline(shaders: Path) -> tuple[float, int]:
    cmds = []
    for p in sorted(shaders.iterdir()):
        if p.suffix == ".spv":
            cmds.append(["spirv-val", "--target-env", "vulkan1.0", str(p)])
        elif ".vulkan." in p.name:
            cmds.append(["glslangValidator", "-V", "--target-env", "vulkan1.0", "-o",
                         "/dev/null", str(p)])
        else:
            cmds.append(["glslangValidator", str(p)])
    t0 = time.perf_counter()
    for c in cmds:
        subprocess.run(c, check=True, capture_output=True)
    return time.perf_counter() - t0, len(cmds)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    fx, base = [], []
    n_tools = 0
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp)
            fx.append(run_fxc(out))
            t, n_tools = run_baseline(out / "shaders")
            base.append(t)
    f, b = statistics.median(fx), statistics.median(base)
    print(f"fxc compile, whole corpus, 3 targets : {f:7.2f} s (median of {args.repeat})")
    print(f"bare tools on its {n_tools:4d} outputs    : {b:7.2f} s (median of {args.repeat})")
    print(f"ratio fxc / bare tools               : {f / b:7.2f}")


if __name__ == "__main__":
    main()
