"""Benchmark: the in-process glslang (fxc._glslang) against glslangValidator / spirv-val.

Both sides are measured in this run, on this machine, so the ratios mean something even on
a shared, noisy box:

- per stage: every distinct shader text of tests/snapshots/ compiled one after another,
  cold cache, through fxc.glslang's own compile step (glslang, -q reflection, SPIR-V and
  its disassembly for vulkan): FXC_GLSLANG=cli against =native, per target; then
  spirv-val on every module both ways. The native side is warmed first (glslang builds a
  version's built-in symbol table once per process, 20-70 ms; that cost is printed too);
- whole run: `fxc compile` of every document of the carried test corpus (the COLLADA CTS
  effects and more, tests/corpus.py), all three targets, each backend in a fresh process,
  default -j (the CPU count), best of --repeat; plus native at -j 1. Every run gets an
  empty persistent cache (FXC_CACHE_DIR), so each one really compiles every stage.

Run: `.venv/bin/python bench/glslang_native.py [--repeat N] [--skip-corpus]`. Ratios are
cli/native: above 1 means the native backend is that many times faster.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))
from fxc import glslang  # noqa: E402

TARGETS = ("glsl", "gles2", "vulkan")


def stage_texts() -> dict[str, list[tuple[str, str]]]:
    """target → distinct (stage, text) of the snapshot shaders."""
    out: dict[str, set[tuple[str, str]]] = {t: set() for t in TARGETS}
    for p in sorted((REPO / "tests" / "snapshots").rglob("*")):
        if p.suffix in (".vert", ".frag") and p.name.split(".")[-2] in out:
            stage = "vertex" if p.suffix == ".vert" else "fragment"
            out[p.name.split(".")[-2]].add((stage, p.read_text(encoding="utf-8")))
    return {t: sorted(v) for t, v in out.items()}


def time_stages(which: str, jobs: list[tuple[str, str]], target: str) -> float:
    os.environ[glslang.ENV_BACKEND] = which
    glslang.clear_cache()
    t0 = time.perf_counter()
    for stage, text in jobs:
        r = glslang._compile(text, stage, target)
        assert r.ok and r.tool_problem is None and not r.extra, (which, target, r.messages)
    return time.perf_counter() - t0


def time_validate(which: str, blobs: list[bytes]) -> float:
    os.environ[glslang.ENV_BACKEND] = which
    glslang.clear_cache()
    t0 = time.perf_counter()
    for b in blobs:
        ok, diags = glslang.validate_spirv(b)
        assert ok, diags
    return time.perf_counter() - t0


def first_compile_cost() -> float:
    """A fresh process's first native compile (built-in symbol tables), in seconds."""
    code = ("import time; from fxc import _glslang as g; t = time.perf_counter(); "
            "g.compile([('shader.frag', 'frag', '#version 330 core\\nout vec4 c;\\n"
            "void main() { c = vec4(1.0); }\\n')], 0, 0, 0, 16, False); "
            "print(time.perf_counter() - t)")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, check=True,
                         capture_output=True, text=True, env={**os.environ,
                                                              "PYTHONPATH": str(REPO)})
    return float(out.stdout)


def run_fxc(which: str, out: Path, jobs: str | None) -> float:
    from corpus import all_documents, corpus_dir  # the tests' corpus

    root = corpus_dir()
    docs = [str(p.relative_to(root)) for p in all_documents()]
    # a cold persistent cache (fxc/cache.py) of its own, so every run compiles everything
    env = {**os.environ, glslang.ENV_BACKEND: which, "PYTHONPATH": str(REPO),
           "FXC_CACHE_DIR": str(out) + "-cache"}
    argv = [sys.executable, "-m", "fxc.cli", "compile", *docs, "-o", str(out)]
    if jobs:
        argv += ["-j", jobs]
    t0 = time.perf_counter()
    subprocess.run(argv, cwd=root, check=False, capture_output=True, env=env)
    return time.perf_counter() - t0


def tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="corpus runs per side (best kept)")
    ap.add_argument("--skip-corpus", action="store_true", help="per-stage numbers only")
    args = ap.parse_args()
    if glslang._native_module() is None:
        sys.exit(f"fxc._glslang is not built ({glslang._native_state[1]}): run make setup")
    print(f"cpus: {glslang._workers_default()}; first native compile in a fresh process: "
          f"{first_compile_cost() * 1000:.1f} ms")

    texts = stage_texts()
    for target in TARGETS:  # warm the native side: one compile per language version
        time_stages("native", texts[target][:1], target)
    print(f"{'per stage':<12}{'stages':>7}{'cli ms':>10}{'native ms':>11}{'ratio':>8}")
    blobs: list[bytes] = []
    for target in TARGETS:
        jobs = texts[target]
        cli = time_stages("cli", jobs, target)
        native = time_stages("native", jobs, target)
        if target == "vulkan":
            blobs = [glslang._compile(t, s, target).spirv for s, t in jobs]
        print(f"{target:<12}{len(jobs):>7}{cli / len(jobs) * 1000:>10.2f}"
              f"{native / len(jobs) * 1000:>11.3f}{cli / native:>8.1f}")
    cli = time_validate("cli", blobs)
    native = time_validate("native", blobs)
    print(f"{'spirv-val':<12}{len(blobs):>7}{cli / len(blobs) * 1000:>10.2f}"
          f"{native / len(blobs) * 1000:>11.3f}{cli / native:>8.1f}")
    if args.skip_corpus:
        return

    with tempfile.TemporaryDirectory(prefix="fxc-bench-") as tmp:
        d = Path(tmp)
        best: dict[str, float] = {}
        for k in range(args.repeat):  # alternate, so drift on a shared box hits both
            for which, jobs in (("cli", None), ("native", None), ("native -j1", "1")):
                t = run_fxc(which.split()[0], d / f"{which.replace(' ', '')}-{k}", jobs)
                best[which] = min(best.get(which, t), t)
        same = tree(d / "cli-0") == tree(d / "native-0") == tree(d / "native-j1-0")
    print(f"fxc compile, corpus: cli {best['cli']:.2f} s, native {best['native']:.2f} s, "
          f"ratio {best['cli'] / best['native']:.2f}; native -j1 {best['native -j1']:.2f} s "
          f"(parallel speed-up {best['native -j1'] / best['native']:.2f}); output trees "
          f"{'identical' if same else 'DIFFER'}")


if __name__ == "__main__":
    main()
