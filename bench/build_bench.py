"""Benchmark: `fxc build` (cold, no change, -j 1 / -j N) against the tools and `fxc inspect`.

Everything is measured in this run, on this machine, as child processes (each through a
small wrapper that reports its children's peak memory, so memory is per step, not the
high-water mark of the whole benchmark), for two input sets:

- the CTS corpus the tests carry (tests/corpus.py's corpus_dir(), every document);
- a generated library of `--materials` (10,000) materials (bench/library.py, seeded).

Steps per set: (a) each distinct stage fxc emitted through its own glslangValidator
process (and each SPIR-V module through spirv-val); (b) the same stages through `glslc`,
one process per (target, stage kind), where glslc is installed; glslc compiles no ES
below 3.10, so the GLSL ES 1.00 stages go through one glslangValidator per stage kind
(printed apart and with the rest: the target compares the same stages); (c) `fxc build`
cold, empty cache; (d) `fxc build` again, nothing changed; (e) cold with `-j 1` and with
`-j` every core; (f) `fxc inspect` of the same inputs, the parse-and-resolve floor; and
two `fxc inspect` at once, which shows how much two processes really get of this machine
(what bounds `-j`). Then
one small document through `fxc compile`, cold and with its programs cached, against
`fxc inspect` of it.

Run: `.venv/bin/python bench/build_bench.py [--materials N] [--seed S] [--times 5]` (each fxc
row, and (b), is the median of `--times` runs, taken in rounds: one run of every row, then
the next, so that the machine's drift falls on every row alike, and the CTS margin,
(c) - (f) against (b), is printed round by round too; the peak memory of a
build's process tree comes from one more round, sampled and not timed: see `measure`).
Each row also says how much of the machine's CPU time the hypervisor took during its
runs (`steal`, the median; round by round for the CTS margin's rows): on a shared VM
that, not the command, is often what moved a figure.
Not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO / "bench"))
from library import write_library  # noqa: E402

from corpus import all_documents, corpus_dir  # noqa: E402  (the tests' corpus)

FXC = [sys.executable, "-m", "fxc"]  # what the `fxc` command runs (fxc.__main__)
_WRAP = """
import json, os, resource, subprocess, sys, threading, time

def tree_pss_kib(top):
    # the summed proportional set size of `top` and its descendants: a forked worker's
    # pages shared with its parent count once, a worker's own pages all count
    total, todo = 0, [top]
    while todo:
        pid = todo.pop()
        try:
            with open(f"/proc/{pid}/task/{pid}/children") as f:
                todo += [int(k) for k in f.read().split()]
            with open(f"/proc/{pid}/smaps_rollup") as f:
                total += next(int(line.split()[1]) for line in f if line.startswith("Pss:"))
        except (OSError, StopIteration, ValueError):
            pass
    return total

def cpu_ticks():
    # (ticks stolen by the hypervisor, all ticks) over every CPU since boot: /proc/stat's
    # first line, user nice system idle iowait irq softirq steal; None off Linux
    try:
        with open("/proc/stat") as f:
            ticks = [int(x) for x in f.readline().split()[1:9]]
        return ticks[7], sum(ticks)
    except (OSError, ValueError, IndexError):
        return None

cmds = json.load(open(sys.argv[1]))
ticks0 = cpu_ticks()
t0 = time.perf_counter()
rc, tree_peak = 0, 0
for c in cmds["argv"]:
    proc = subprocess.Popen(c, cwd=cmds["cwd"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    while cmds["sample"]:
        tree_peak = max(tree_peak, tree_pss_kib(proc.pid))
        try:
            proc.wait(timeout=0.05)  # returns as soon as it ends: no latency per command
            break
        except subprocess.TimeoutExpired:
            pass
    proc.wait()
    rc = max(rc, proc.returncode)
dt = time.perf_counter() - t0
ticks1 = cpu_ticks()
steal = None
if ticks0 and ticks1 and ticks1[1] > ticks0[1]:
    steal = (ticks1[0] - ticks0[0]) / (ticks1[1] - ticks0[1])
peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
# the largest one process reached (exact) or, when sampled, all of a build's processes at
# once (every 50 ms), whichever is more
json.dump({"seconds": dt, "peak_kib": max(peak, tree_peak), "rc": rc, "steal": steal},
          open(sys.argv[2], "w"))
"""

def _env() -> dict:
    """The children's environment: Python's bytecode cache on, as an installed fxc has it
    (pip compiles a wheel's modules at install). With PYTHONDONTWRITEBYTECODE=1, as on
    this project's machines, every command would first compile fxc's sources again: 0.15 s
    for `inspect`, 0.25 s for `compile`, which is most of a small document's time."""
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def warm_bytecode() -> None:
    """Compile fxc's modules once, before anything is measured (see _env)."""
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(REPO / "fxc")], env=_env(),
                   check=True, stdout=subprocess.DEVNULL)


def measure(argvs: list[list[str]], cwd: Path, sample: bool = False) -> dict:
    """Run commands in sequence in a wrapper process: wall seconds, peak memory (the
    largest child's peak RSS; with `sample`, also the PSS of a command's whole process
    tree, such as `fxc build`'s workers, read every 50 ms, when that is more) and the
    share of the machine's CPU time the hypervisor took meanwhile ("steal", from
    /proc/stat; None where there is none to read): on a shared VM a run that lost a fifth
    of its CPU says more about the host than about the command, and the reader can see it.

    Why timing runs do not sample: reading /proc/PID/smaps_rollup of three processes 20
    times a second takes CPU from what it measures, and on two cores a build that keeps
    both busy pays for it (0.2 s, 12%, on the CTS build) while a one-process `inspect`
    does not (the sampler has the other core). `interleaved` takes the memory in a round
    of its own."""
    with tempfile.TemporaryDirectory() as tmp:
        spec, out = Path(tmp) / "cmds.json", Path(tmp) / "out.json"
        spec.write_text(json.dumps({"argv": argvs, "cwd": str(cwd), "sample": sample}))
        subprocess.run([sys.executable, "-c", _WRAP, str(spec), str(out)], check=True,
                       env=_env())
        return json.loads(out.read_text())


Row = tuple[list[list[str]], Path]  # the commands of one measurement and their folder


def interleaved(rows: dict[str, Callable[[int], Row]], times: int) -> dict[str, dict]:
    """Each row's commands `make(k)` measured `times` times (k = 0, 1...: each its own
    folders), run k of every row before run k + 1 of any: the machine is shared and its
    speed drifts by tens of percent within a minute, so a row's runs taken together at
    one moment would compare moments rather than commands. Then one more round, k =
    `times`, sampled for memory (`measure`), not timed. Per row: the median wall time of
    the timed runs (and each run's, in round order), the highest peak memory of all."""
    runs: dict[str, list[dict]] = {name: [] for name in rows}
    for k in range(times):
        for name, make in rows.items():
            runs[name].append(measure(*make(k)))
    peaks = {name: measure(*make(times), sample=True) for name, make in rows.items()}
    return {name: {"seconds": statistics.median(r["seconds"] for r in rs),
                   "runs": [r["seconds"] for r in rs],
                   "steals": [r.get("steal") for r in rs],
                   "peak_kib": max(r["peak_kib"] for r in [*rs, peaks[name]]),
                   "rc": max(r["rc"] for r in [*rs, peaks[name]])}
            for name, rs in runs.items()}


def shaders_of(outdir: Path) -> list[Path]:
    """One file per distinct shader (content-named) across every document's tree."""
    seen: dict[str, Path] = {}
    for p in sorted(outdir.rglob("shaders/*")):
        seen.setdefault(p.name, p)
    return list(seen.values())


def tool_commands(shaders: list[Path]) -> list[list[str]]:
    cmds = []
    for p in shaders:
        if p.suffix == ".spv":
            cmds.append(["spirv-val", "--target-env", "vulkan1.0", str(p)])
        elif ".vulkan." in p.name:
            cmds.append(["glslangValidator", "-V", "--target-env", "vulkan1.0", "-o",
                         os.devnull, str(p)])
        else:
            cmds.append(["glslangValidator", str(p)])
    return cmds


def glslc_commands(shaders: list[Path], tmp: Path
                   ) -> tuple[list[list[str]], int, list[list[str]], int]:
    """One glslc per (target, stage kind), and for the GLSL ES 1.00 stages glslc cannot
    take one glslangValidator per stage kind (it compiles each file given as a unit of its
    own): (glslc commands, their stages, glslangValidator commands, their stages)."""
    groups: dict[tuple[str, str], list[str]] = {}
    es: dict[str, list[str]] = {}
    for p in shaders:
        if p.suffix == ".spv":
            continue
        target, ext = p.name.split(".")[1], p.suffix[1:]
        if target == "gles2":
            es.setdefault(ext, []).append(str(p))
            continue
        groups.setdefault((target, ext), []).append(str(p))
    es_cmds = [["glslangValidator", *files] for _ext, files in sorted(es.items())]
    cmds = []
    for (target, ext), files in sorted(groups.items()):
        env = "vulkan1.0" if target == "vulkan" else "opengl"
        folder = tmp / f"glslc-{target}-{ext}"
        folder.mkdir(parents=True, exist_ok=True)
        # -c writes one .spv per input into the cwd-relative names; keep them apart
        cmds.append(["sh", "-c", f"cd {folder} && glslc --target-env={env} -fshader-stage="
                     f"{'vertex' if ext == 'vert' else 'fragment'} -fauto-bind-uniforms "
                     f"-fauto-map-locations -c " + " ".join(files)])
    return cmds, sum(len(f) for f in groups.values()), es_cmds, sum(len(f) for f in es.values())


def two_at_once(argv: list[str]) -> list[str]:
    """One command that runs `argv` twice at the same time and waits for both."""
    one = shlex.join(argv)
    return ["sh", "-c", f"{one} >/dev/null 2>&1 & {one} >/dev/null 2>&1 & wait"]


def counts(outdir: Path) -> tuple[int, int, int]:
    """(materials, distinct programs, manifest bytes) over a build's output."""
    index = json.loads((outdir / "index.json").read_bytes())
    materials = sum(d["materials"] for d in index["documents"])
    programs: set[str] = set()
    size = 0
    for d in index["documents"]:
        path = outdir / d["manifest"]
        size += path.stat().st_size
        programs.update(json.loads(path.read_bytes()).get("programs", {}))
    return materials, len(programs), size


def row(label: str, m: dict, floor: dict | None = None) -> str:
    ratio = f"{m['seconds'] / floor['seconds']:6.2f}x" if floor else "       "
    mem = f"{m['peak_kib'] / 1024:7.0f} MiB"
    mem_ratio = f" ({m['peak_kib'] / floor['peak_kib']:4.2f}x mem)" if floor else ""
    steals = [x for x in m.get("steals", [m.get("steal")]) if x is not None]
    steal = f"  steal {100 * statistics.median(steals):.0f}%" if steals else ""
    return (f"  {label:<44} {m['seconds']:8.2f} s {ratio}  peak {mem}{mem_ratio}  "
            f"rc {m['rc']}{steal}")


def bench_set(title: str, name: str, docs: list[str], cwd: Path, tmp: Path,
              times: int) -> None:
    cores = len(os.sched_getaffinity(0))
    print(f"\n== {title}: {len(docs)} document(s), {cores} core(s); fxc rows: median of "
          f"{times} ==", flush=True)
    rows, glslc, out = set_rows(name, docs, cwd, tmp, cores)
    m = interleaved(rows, times)
    shaders = shaders_of(out)
    m["tools"] = measure(tool_commands(shaders), cwd)  # once: the slow baseline
    materials, programs, size = counts(out)
    print(f"  materials {materials}, distinct programs {programs} (all targets), distinct "
          f"stage files {len(shaders)}, manifest {size / max(materials, 1):.0f} bytes/material")
    report_fxc_rows(m, cores, len(shaders))
    report_glslc(m, glslc)
    inspect, cold, again = m["inspect"], m["cold"], m["again"]
    if name == "cts":
        cts_targets(inspect, cold, again, m["tools"], m.get("glslc+es"), m["jn"])
    else:
        print(f"  targets: cold/inspect {cold['seconds'] / inspect['seconds']:.2f} (<= 2), "
              f"cold mem/inspect mem {cold['peak_kib'] / inspect['peak_kib']:.2f} (<= 2), "
              f"{programs} programs for {materials} materials (dozens), "
              f"no-change/inspect {again['seconds'] / inspect['seconds']:.2f} (<= 0.5)")


def set_rows(name: str, docs: list[str], cwd: Path, tmp: Path, cores: int
             ) -> tuple[dict, list, Path]:
    """The rows to take in rounds (`interleaved`), the glslc commands (made once the first
    cold build wrote the shaders) and the first cold build's OUTDIR."""
    def build(out: str, cache: str, *extra: str) -> Callable[[int], Row]:
        return lambda k: ([[*FXC, "build", *docs, "-o", str(tmp / f"{out}{k}"),
                            "--cache-dir", str(tmp / f"{cache}{k}"), *extra]], cwd)

    out, cache = tmp / f"{name}-out0", tmp / f"{name}-cache0"
    glslc: list = []

    def with_glslc(k: int, es: bool = False) -> Row:
        if not glslc:
            glslc.extend(glslc_commands(shaders_of(out), tmp / name))
        return glslc[0] + (glslc[2] if es else []), cwd

    rows = {
        "inspect": lambda k: ([[*FXC, "inspect", *docs]], cwd),
        "cold": build(f"{name}-out", f"{name}-cache"),
        "again": lambda k: ([[*FXC, "build", *docs, "-o", str(out), "--cache-dir",
                              str(cache)]], cwd),
        "j1": build(f"{name}-j1-", f"{name}-c1-", "-j", "1"),
        "jn": build(f"{name}-jn-", f"{name}-cn-", "-j", str(cores)),
        "warm": lambda k: ([[*FXC, "build", *docs, "-o", str(tmp / f"{name}-w{k}"),
                             "--cache-dir", str(cache)]], cwd),
        "both": lambda k: ([two_at_once([*FXC, "inspect", *docs])], cwd),
    }
    if shutil.which("glslc"):
        rows["glslc"] = with_glslc
        rows["glslc+es"] = lambda k: with_glslc(k, es=True)
    return rows, glslc, out


def report_fxc_rows(m: dict, cores: int, stage_files: int) -> None:
    inspect, j1, jn, both = m["inspect"], m["j1"], m["jn"], m["both"]
    print(row("(f) fxc inspect (the floor)", inspect))
    print(row("(c) fxc build, cold, empty cache", m["cold"], inspect))
    print(row("(d) fxc build, nothing changed", m["again"], inspect))
    print(row("    fxc build, new OUTDIR, warm cache", m["warm"], inspect))
    print(row("(e) fxc build, cold, -j 1", j1, inspect))
    print(row(f"(e) fxc build, cold, -j {cores}", jn, inspect))
    print(f"      -j 1 / -j {cores}: {j1['seconds'] / jn['seconds']:.2f}")
    print(row(f"(a) {stage_files} tool processes (glslangValidator/spirv-val)", m["tools"],
              inspect))
    print(row("    two `fxc inspect` at once (the machine)", both, inspect))
    print("      two processes at once give here: "
          f"{2 * inspect['seconds'] / both['seconds']:.2f}x the work of one in the same time "
          "(2.00 where two cores are really free); -j's gain is bounded by it")


def report_glslc(m: dict, glslc: list) -> None:
    if "glslc" not in m:
        print("  (b) skipped: glslc not installed (Debian 12: apt-get install glslc)")
        return
    cmds, n, es_cmds, n_es = glslc
    print(row(f"(b) glslc, {len(cmds)} processes, {n} stages", m["glslc"], m["inspect"]))
    print(row(f"    and the {n_es} GLSL ES 1.00 stages glslc has no ES < 3.10 for: "
              f"{len(es_cmds)} glslangValidator", m["glslc+es"], m["inspect"]))
    print("      (rc != 0 means a tool refused some stages fxc's glslang accepts)")


def cts_targets(inspect: dict, cold: dict, again: dict, tools: dict, b: dict | None,
                jn: dict) -> None:
    """The issue's targets on the CTS corpus: what compiling costs beyond parsing and
    resolving ((c) - (f)) below (b), the whole build 3x faster than (a), no-change at
    most half of (f). (c) and the `-j N` row (N the cores) are the same command, `-j`'s
    default being the CPU count, timed in the same rounds: the margin is also given from
    both rows' runs together, a median of twice as many (within one run the same
    command's medians differed by up to 0.09 s on this shared machine, the margin's
    size)."""
    beyond = cold["seconds"] - inspect["seconds"]
    against_b = (f"{beyond / b['seconds']:.2f}x (b)'s {b['seconds']:.2f} s (< 1)" if b
                 else "(b) not measured")
    print(f"  targets: (c) - (f) {beyond:.2f} s, {against_b}; (a)/(c) "
          f"{tools['seconds'] / cold['seconds']:.1f}x (>= 3); no-change/inspect "
          f"{again['seconds'] / inspect['seconds']:.2f} (<= 0.5)")
    if b and "runs" in b:  # the same ratio round by round: how much of it is the moment
        pooled = statistics.median([*cold["runs"], *jn["runs"]]) - inspect["seconds"]
        print(f"      with the -j row's runs, the same command, pooled: (c) - (f) "
              f"{pooled:.2f} s, {pooled / b['seconds']:.2f}x (b) (< 1)")
        for label, row_ in (("(c)", cold), ("-j", jn)):
            rounds = [(c - f) / g for c, f, g in zip(row_["runs"], inspect["runs"], b["runs"])]
            print(f"      {label} - (f) against (b) round by round: "
                  f"{', '.join(f'{r:.2f}' for r in rounds)} (below 1 in "
                  f"{sum(r < 1 for r in rounds)} of {len(rounds)}); host steal in "
                  f"{label}'s runs: {_percents(row_['steals'])}")
        print(f"      host steal in (f)'s runs: {_percents(inspect['steals'])}, in (b)'s: "
              f"{_percents(b['steals'])}")


def _percents(steals: list[float | None]) -> str:
    """The hypervisor's share of the CPU time during each run, as percentages."""
    if not steals or any(s is None for s in steals):
        return "not known here"
    return ", ".join(f"{100 * s:.0f}%" for s in steals)


def small_document(tmp: Path) -> None:
    doc = REPO / "examples" / "spheres-1.4.1.dae"
    cwd = doc.parent
    print(f"\n== one small document: {doc.relative_to(REPO)} (median of 5) ==")
    measure([[*FXC, "compile", doc.name, "-o", str(tmp / "sw"), "--cache-dir",
              str(tmp / "swc")]], cwd)
    m = interleaved({
        "inspect": lambda k: ([[*FXC, "inspect", doc.name]], cwd),
        "cold": lambda k: ([[*FXC, "compile", doc.name, "-o", str(tmp / f"s{k}"),
                             "--cache-dir", str(tmp / f"sc{k}")]], cwd),
        "warm": lambda k: ([[*FXC, "compile", doc.name, "-o", str(tmp / f"w{k}"),
                             "--cache-dir", str(tmp / "swc")]], cwd)}, 5)
    inspect, cold, warm = m["inspect"], m["cold"], m["warm"]
    print(row("fxc inspect", inspect))
    print(row("fxc compile, cold (empty cache)", cold, inspect) + "   (target <= 3x)")
    print(row("fxc compile, programs cached", warm, inspect) + "   (target <= 2x)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--materials", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--skip-corpus", action="store_true")
    ap.add_argument("--skip-library", action="store_true")
    ap.add_argument("--times", type=int, default=5, help="runs of each fxc row (median)")
    a = ap.parse_args()
    warm_bytecode()
    env = subprocess.run([*FXC, "--version"], capture_output=True, text=True).stdout.strip()
    print(f"{env}; python {sys.version.split()[0]}; glslang backend: "
          f"{os.environ.get('FXC_GLSLANG', 'default (native when built)')}; "
          "bytecode cache on")
    with tempfile.TemporaryDirectory(prefix="fxc-bench-") as t:
        tmp = Path(t)
        if not a.skip_corpus:
            root = corpus_dir()
            bench_set("CTS corpus", "cts", [str(p.relative_to(root)) for p in all_documents()],
                      root, tmp, a.times)
        if not a.skip_library:
            lib = tmp / "library"
            write_library(lib, a.materials, a.seed)
            bench_set(f"library of {a.materials} materials (seed {a.seed})", "library",
                      ["library.dae"], lib, tmp, a.times)
        small_document(tmp)


if __name__ == "__main__":
    main()
