"""Bounded, deterministic fuzz campaigns (issue 11), and the replay of what fuzzing found.

- `MUTANTS` structure-aware mutants (tests/fuzzing/mutator.py, fixed seeds) of the carried
  corpus, tests/data and the examples go through `fxc inspect --json`, `fxc inspect`,
  `fxc compile` and `fxc lint` in process (tests/fuzzing/harness.py: check_cli): exit 0/1,
  no traceback or FXC090, strict JSON, the root untouched, outputs only under the output
  folder and whole.
- a short coverage-guided run: atheris, `-runs=200 -seed=1`, on a corpus folder made here.
- every input in tests/data/fuzz-regressions/ (minimised by bench/fuzz.py) replays clean.
- the harness itself can fail: its audit hook, its judge and its minimiser are tested on
  planted faults.

Long campaigns are `bench/fuzz.py --seconds N --mutants M` (docs/reliability.md).
"""

from __future__ import annotations

import json
import os
import random
import re
import subprocess
import sys
from pathlib import Path

import pytest
from lxml import etree

from fuzzing import harness, minimise, mutator, seeds
from fuzzing.harness import CliRun, Sandbox

REPO = Path(__file__).resolve().parents[1]
REGRESSIONS = REPO / "tests" / "data" / "fuzz-regressions"
MUTANTS = 500
BATCHES = 6
SEED = 20261215


@pytest.fixture(scope="module")
def pool() -> list[tuple[Path, bytes]]:
    return seeds.seeds()


def _mutant(pool, k: int) -> tuple[Path, bytes]:
    rng = random.Random(f"{SEED}:{k}")
    path, data = seeds.pick(rng, pool)
    return path, mutator.mutate(data, rng)


@pytest.mark.slow
@pytest.mark.parametrize("batch", range(BATCHES))
def test_structure_aware_mutants_through_the_cli(pool, batch: int) -> None:
    failures = []
    for k in range(batch, MUTANTS, BATCHES):
        path, data = _mutant(pool, k)
        sb = Sandbox(support=harness._support_dirs(path))
        try:
            sb.put(data)
            finding = harness.check_cli(sb, build=False)
        finally:
            sb.remove()
        if finding is not None:
            failures.append(f"mutant {k} of {seeds.seed_name(path)}: {finding.signature}\n"
                            f"{finding.detail[:1500]}")
    assert not failures, "\n\n".join(failures[:3])


def test_mutants_are_deterministic_and_mutated(pool) -> None:
    changed = 0
    for k in range(40):
        path, a = _mutant(pool, k)
        _, b = _mutant(pool, k)
        assert a == b
        changed += a != seeds.seed_bytes(path)
    assert changed >= 36  # an operation can be a no-op (a swap of an element with itself)


def test_mutator_reaches_every_kind_of_operation(pool) -> None:
    """Each operation, forced on a hand-written-shader seed, changes the document."""
    data = (REPO / "tests" / "data" / "programmable" / "glsl15_program.dae").read_bytes()
    for op in dict.fromkeys(mutator.TREE_OPS):
        outs = set()
        for k in range(8):
            tree = mutator._parse(data)
            op(tree, random.Random(k))
            outs.add(etree.tostring(tree))
        assert outs - {etree.tostring(mutator._parse(data))}, op.__name__
    hostile = {mutator._inject_prolog(data, random.Random(k))[:400] for k in range(30)}
    assert any(b"<!ENTITY" in h for h in hostile) and any(b"ATTLIST" in h for h in hostile)


@pytest.mark.slow
def test_short_coverage_guided_run(tmp_path: Path, pool) -> None:
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    for path, data in pool[::12]:
        (corpus / seeds.seed_name(path)).write_bytes(data)
    env = dict(os.environ, PYTHONHASHSEED="0")
    env.pop("FXC_FUZZ_FINDINGS", None)  # a finding must raise: the run fails
    proc = subprocess.run(
        [sys.executable, str(REPO / "tests" / "fuzzing" / "atheris_target.py"), "-runs=200",
         "-seed=1", "-max_len=65536", "-timeout=120", f"-artifact_prefix={tmp_path}/",
         str(corpus)], capture_output=True, text=True, errors="replace", cwd=tmp_path,
        env=env)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-6000:]
    # libFuzzer stops at the first check past -runs: a mutation batch may overshoot it
    # (225 once, under strace); fewer would mean the run was cut short
    done = re.search(r"Done (\d+) runs", out)
    assert done and int(done.group(1)) >= 200 and " cov: " in out, out[-3000:]
    assert not list(tmp_path.glob("crash-*"))


# ------------------------------------------------------------------ regressions

def _regressions() -> list[Path]:
    return sorted(p for p in REGRESSIONS.glob("*") if p.suffix in (".dae", ".zae"))


@pytest.mark.parametrize("path", _regressions(), ids=lambda p: p.name)
def test_fuzz_regression_replays_clean(path: Path) -> None:
    data = path.read_bytes()
    support = [REPO / "tests" / "data" / "programmable" / d for d in ("shaders", "textures")]
    for check in (harness.run_in_process, lambda sb: harness.check_cli(sb, build=True)):
        sb = Sandbox(support=support)
        try:
            sb.put(data)
            finding = check(sb)
        finally:
            sb.remove()
        assert finding is None, f"{finding.signature}\n{finding.detail[:3000]}"


def test_decimal_comma_beyond_a_double_is_an_error_not_infinity(capsys) -> None:
    """Found by bench/fuzz.py: `0,5 111...1,5` (400 digits) read as a decimal comma gave
    float('inf'), and `fxc inspect --json` printed `Infinity`, which is not JSON."""
    from fxc.cli import main

    doc = REGRESSIONS / "decimal-comma-overflow.dae"
    assert main(["inspect", "--json", "--root", str(REGRESSIONS), str(doc)]) == 1
    report = harness.strict_json_loads(capsys.readouterr().out)
    codes = [d["code"] for d in report["documents"][0]["diagnostics"]]
    assert "FXC020" in codes and "FXC025" in codes


# ------------------------------------------------------------------ the harness can fail

def test_audit_hook_sees_a_read_outside_the_root_and_a_write_outside_out() -> None:
    sb = Sandbox()
    try:
        with sb.watching():
            (sb.root / "doc.dae").write_bytes(b"x")  # a write into the root
            (sb.base / "secret.txt").read_bytes()
            (sb.root / "doc.dae").read_bytes()  # inside: fine
            (sb.out / "x").write_bytes(b"x")  # inside out/: fine
        assert len(sb.events) == 2, sb.events
        assert "output folder" in sb.events[0] and "asset root" in sb.events[1]
        assert "secret.txt" in sb.events[1]
    finally:
        sb.remove()


def test_in_process_check_reports_a_planted_bug(monkeypatch) -> None:
    from fxc import pipeline

    real = pipeline.read_document

    def sneaky(doc):  # reads the sentinel and goes on as if nothing happened
        (Path(doc.loader.root).parent / "secret.txt").read_bytes()
        return real(doc)

    def leaky(doc):
        (Path(doc.loader.root).parent / "secret.txt").read_bytes()
        raise KeyError("planted")

    monkeypatch.setattr(pipeline, "read_document", leaky)
    sb = Sandbox()
    try:
        sb.put((REPO / "examples" / "spheres-1.4.1.dae").read_bytes())
        finding = harness.run_in_process(sb)
        assert finding is not None and finding.kind == "internal-error"
        assert "KeyError" in finding.detail
        monkeypatch.setattr(pipeline, "read_document", sneaky)
        finding = harness.run_in_process(sb)
        assert finding is not None and finding.kind == "read-outside", finding
        assert "secret.txt" in finding.detail
    finally:
        sb.remove()


def test_cli_check_reports_a_planted_root_change(monkeypatch) -> None:
    from fxc import compile as fxc_compile

    real = fxc_compile.write_atomic

    def also_into_the_root(path, data):  # every shader file goes through write_atomic
        real(path, data)
        if path.parent.name == "shaders":
            (path.parents[2] / "root" / "stray.json").write_bytes(data)

    monkeypatch.setattr(fxc_compile, "write_atomic", also_into_the_root)
    sb = Sandbox()
    try:
        sb.put((REPO / "examples" / "spheres-1.4.1.dae").read_bytes())
        finding = harness.check_cli(sb, lint=False)
        assert finding is not None and finding.kind == "write-outside", finding
        assert "stray.json" in finding.detail
    finally:
        sb.remove()


@pytest.mark.parametrize("run, kind", [
    (CliRun(["compile"], 3, "", "fxc: internal error (KeyError: 'x')"), "exit-status"),
    (CliRun(["inspect"], 1, "", "Traceback (most recent call last):"), "traceback"),
    (CliRun(["inspect", "--json"], 0, '{"a": NaN}', ""), "json"),
    (CliRun(["lint"], 0, "x.dae: error FXC090 internal error", ""), "internal-error"),
    (CliRun(["compile"], "raised KeyError at fxc/x.py:f:1", "", ""), "exit-status"),
    (CliRun(["build"], 1, "", "fxc build: error: out: File name too long\n"), "build-stopped"),
])
def test_judge_refuses_bad_runs(run: CliRun, kind: str) -> None:
    finding = harness._judge(run)
    assert finding is not None and finding.kind == kind
    assert harness._judge(CliRun(["inspect", "--json"], 1, json.dumps({"a": 1}), "")) is None


def test_output_check_finds_a_missing_or_torn_file(tmp_path: Path) -> None:
    (tmp_path / "shaders").mkdir()
    (tmp_path / "manifest.json").write_text(json.dumps(
        {"programs": {"p": {"passes": [{"stages": {"vertex": {"source": "shaders/a.vert",
                                                             "spirv": "shaders/a.vert.spv"}}}]}}}))
    (tmp_path / "shaders" / "a.vert").write_text("void main() {}\n")
    assert "missing" in harness.check_output_folder(tmp_path)
    (tmp_path / "shaders" / "a.vert.spv").write_bytes(b"\x03\x02\x23\x07\0\0")
    assert "SPIR-V" in harness.check_output_folder(tmp_path)
    (tmp_path / "shaders" / "a.vert.spv").write_bytes(b"\x03\x02\x23\x07\0\0\0\0")
    assert harness.check_output_folder(tmp_path) is None
    (tmp_path / "shaders" / ".a.vert.x1.tmp").write_bytes(b"")
    assert "temporary" in harness.check_output_folder(tmp_path)


def test_minimiser_keeps_the_failure_and_drops_the_rest() -> None:
    doc = (REPO / "examples" / "spheres-1.4.1.dae").read_bytes()
    tree = etree.fromstring(doc)
    lib = next(e for e in tree.iter() if etree.QName(e).localname == "library_effects")
    etree.SubElement(lib, "bad", kind="planted")
    data = b"<!-- prolog kept -->" + etree.tostring(tree)
    calls = []

    def fails(candidate: bytes) -> bool:
        calls.append(1)
        return b"<bad" in candidate and b"planted" in candidate

    small = minimise.minimise(data, fails, budget=500)
    assert fails(small) and len(small) < len(data) // 10, small[:500]
    assert small.startswith(b"<!-- prolog kept -->")
    assert len(calls) <= 502
    lines = b"".join(b"line %d\n" % i for i in range(200)) + b"BAD\n"
    assert minimise.minimise(lines, lambda c: b"BAD" in c) == b"BAD\n"
