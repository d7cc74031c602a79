"""The Python API as a pipeline author uses it: `import fxc`, nothing else of the package."""

from __future__ import annotations

import json
import os
from pathlib import Path

import fxc

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"

TWINS = """<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
<library_effects>
 <effect id="a"><profile_COMMON><technique sid="t"><lambert>
  <diffuse><color>1 0 0 1</color></diffuse></lambert></technique></profile_COMMON></effect>
 <effect id="b"><profile_COMMON><technique sid="t"><lambert>
  <diffuse><color>0 0 1 1</color></diffuse></lambert></technique></profile_COMMON></effect>
 <effect id="c"><profile_COMMON><technique sid="t"><lambert>
  <diffuse><color>0 1 0 1</color></diffuse></lambert></technique></profile_COMMON></effect>
</library_effects>
<library_materials>
 <material id="red"><instance_effect url="#a"/></material>
 <material id="blue"><instance_effect url="#b"/></material>
 <material id="broken"><instance_effect url="#nowhere"/></material>
</library_materials>
</COLLADA>
"""


def test_load_compile_and_read_objects(tmp_path: Path) -> None:
    (tmp_path / "twins.dae").write_text(TWINS)
    docs = fxc.load([tmp_path])
    assert [d.source for d in docs] == ["twins.dae"]
    result = fxc.compile_documents(docs, targets=["glsl", "vulkan"], output=tmp_path / "out")
    assert not result.ok  # the broken material is an error, the others still compiled
    (err,) = [d for d in result.diagnostics if d.severity == "error"]
    assert isinstance(err, fxc.Diagnostic) and err.code == "FXC040"
    assert (err.file, err.line) == ("twins.dae", 14)
    red, blue, broken, unused = result.materials()  # an effect no material uses: listed too
    assert (red.id, blue.id, broken.id, unused.id, unused.effect) == \
        ("red", "blue", "broken", None, "c")
    assert not broken.programs
    for target in ("glsl", "vulkan"):
        program = result.program(red, target)
        assert program is not None and program == result.program(blue, target)
        assert program.target == target and len(program.passes) == 1
        values = {u["name"]: u.get("value") for u in result.passes(red, target)[0]["uniforms"]}
        assert values["fx_diffuse"] == [1.0, 0.0, 0.0, 1.0]
        values = {u["name"]: u.get("value") for u in result.passes(blue, target)[0]["uniforms"]}
        assert values["fx_diffuse"] == [0.0, 0.0, 1.0, 1.0]
        picked = result.technique(red, target)
        assert picked is not None and picked["profile"] == "COMMON" and picked["reason"]
    assert result.technique(broken, "glsl") is None
    assert result.program(unused, "glsl") == result.program(red, "glsl")
    assert len(result.programs()) == 2  # one per target, shared by red, blue and c
    written = (tmp_path / "out" / "manifest.json").read_text()
    assert result.manifest_json() == written
    assert json.loads(result.diagnostics_json())[0]["code"] == "FXC040"


def test_compile_without_output_writes_nothing(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    docs = fxc.load([EXAMPLES / "spheres-1.5.0.dae"])
    result = fxc.compile_documents(docs)
    assert result.ok and set(result.manifest["targets"]) == set(fxc.TARGETS)
    assert list(tmp_path.iterdir()) == []
    assert {p.target for p in result.programs().values()} == set(fxc.TARGETS)


def test_one_input_given_alone_is_that_input(tmp_path: Path) -> None:
    """`fxc.load("examples")` (a path where a list of them is expected, the usual slip)
    loaded "e", "x", "a"...: an FXC003 for each character. A path alone is one input."""
    as_list = [d.source for d in fxc.load([EXAMPLES])]
    assert [d.source for d in fxc.load(str(EXAMPLES))] == as_list
    assert [d.source for d in fxc.load(EXAMPLES)] == as_list and len(as_list) > 1
    built = fxc.build_assets(str(EXAMPLES / "spheres-1.4.1.dae"), tmp_path / "out")
    assert [Path(d.source).name for d in built.documents] == ["spheres-1.4.1.dae"]
    linted = fxc.lint_assets(str(EXAMPLES / "spheres-1.4.1.dae"), jobs=1)
    assert linted.ok and not [f for f in linted.findings if f.code == "FXC003"]


def test_one_target_named_alone_is_that_target(tmp_path: Path) -> None:
    """`targets="vulkan"` compiled for "v", "u", "l"...: an FXC116 each, nothing else."""
    docs = fxc.load(EXAMPLES / "spheres-1.4.1.dae")
    result = fxc.compile_documents(docs, targets="vulkan")
    assert result.ok and result.manifest["targets"] == ["vulkan"]
    assert fxc.lint_assets(EXAMPLES / "spheres-1.4.1.dae", targets="gles2",
                           jobs=1).targets == ("gles2",)
    built = fxc.build_assets(EXAMPLES / "spheres-1.4.1.dae", tmp_path / "out", targets="glsl")
    assert built.ok and {p.rsplit(".", 2)[1] for p in os.listdir(
        tmp_path / "out" / built.documents[0].source / "shaders")} == {"glsl"}


def test_plan_build_says_what_build_assets_would_do(tmp_path: Path) -> None:
    """A pipeline asks whether OUTDIR is current before it packages it."""
    (tmp_path / "twins.dae").write_text(TWINS)
    out = tmp_path / "out"
    plan = fxc.plan_build(tmp_path / "twins.dae", out, targets="glsl")
    assert not plan.up_to_date and plan.documents == 1 and not out.exists()
    assert fxc.build_assets(tmp_path / "twins.dae", out, targets="glsl").documents
    assert fxc.plan_build(tmp_path / "twins.dae", out, targets="glsl").up_to_date
    plan = fxc.plan_build(tmp_path / "twins.dae", out, targets=["glsl", "vulkan"])
    assert plan.stale == (("twins.dae", "the targets changed (glsl -> glsl, vulkan)"),)


def test_bad_arguments_are_value_errors(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    for call in (lambda: fxc.load([tmp_path / "empty"]),
                 lambda: fxc.load([EXAMPLES], root=tmp_path / "missing")):
        try:
            call()
        except ValueError as exc:
            assert str(exc)
        else:
            raise AssertionError("expected ValueError")


def test_jobs_are_taken_by_build_and_lint_and_checked(tmp_path: Path) -> None:
    """`build_assets` had no `jobs` (a pipeline could not choose the worker processes of
    its build) and `lint_assets(jobs="2")` was a TypeError deep in its pool. Every N gives
    the same build; a value that is no count is a ValueError naming it."""
    doc = EXAMPLES / "spheres-1.4.1.dae"
    one = fxc.build_assets(doc, tmp_path / "one", jobs=1)
    two = fxc.build_assets(doc, tmp_path / "two", jobs=2)
    assert one.ok and [d.manifest for d in one.documents] == [d.manifest for d in two.documents]
    name = one.documents[0].manifest
    assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes()
    for bad in ("2", 0, -1, 1.5, True):
        for call in (lambda n=bad: fxc.build_assets(doc, tmp_path / "bad", jobs=n),
                     lambda n=bad: fxc.lint_assets(doc, jobs=n)):
            try:
                call()
            except ValueError as exc:
                assert repr(bad) in str(exc)
            else:
                raise AssertionError(f"jobs={bad!r} taken")
    assert not (tmp_path / "bad").exists()


def test_render_preview_refuses_a_size_that_is_no_tile(tmp_path: Path) -> None:
    """The CLI bounds --size (8-4096); the API took any: 0 was a ZeroDivisionError per
    material (FXC211 each), -5 "negative dimensions", 30000 one 3.6 GB tile."""
    for size in (0, -5, 7, 4097, 30000, 2.5, True):
        try:
            fxc.render_preview(EXAMPLES / "spheres-1.4.1.dae", tmp_path / "p.png", size=size)
        except ValueError as exc:
            assert "between 8 and 4096" in str(exc)
        else:
            raise AssertionError(f"size={size!r} taken")
    assert not (tmp_path / "p.png").exists()


def test_render_preview_writes_a_png(tmp_path: Path) -> None:
    out = tmp_path / "sheet.png"
    diags = fxc.render_preview(EXAMPLES / "spheres-1.4.1.dae", out, material="mat-brick",
                               size=32, root=REPO)
    assert not [d for d in diags if d.severity == "error"], diags
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_lint_assets_reports_findings_in_every_format(tmp_path: Path) -> None:
    """A CI script in Python lints without a process per call: the findings as objects,
    the report in lint's formats, selection and a baseline, as `fxc lint` gives them."""
    (tmp_path / "twins.dae").write_text(TWINS)
    (tmp_path / "fine.dae").write_text(TWINS.replace('url="#nowhere"', 'url="#c"'))
    result = fxc.lint_assets([tmp_path], root=tmp_path, targets=["glsl"], jobs=1)
    assert not result.ok and result.counts()["error"] == 1
    (err,) = [f for f in result.findings if f.severity == "error"]
    assert (err.code, err.file, err.line) == ("FXC040", "twins.dae", 14)
    assert len(err.fingerprint) == 32
    assert result.materials == 7 and result.targets == ("glsl",)  # twins.dae: 3 and c unused
    assert result.render().splitlines()[0] == f"twins.dae:14: error FXC040 {err.message}"
    sarif = json.loads(result.render("sarif"))
    assert sarif["version"] == "2.1.0"
    assert [r["ruleId"] for r in sarif["runs"][0]["results"]] == \
        [f.code for f in result.findings]
    assert json.loads(result.render("json"))[0]["fingerprint"] == result.findings[0].fingerprint
    assert result.render("junit").startswith("<?xml")
    assert result.render("github").startswith("::")
    only = fxc.lint_assets([tmp_path], root=tmp_path, targets=["glsl"], select="FXC04", jobs=1)
    assert {f.code[:5] for f in only.findings} == {"FXC04"}
    rest = fxc.lint_assets([tmp_path], root=tmp_path, targets=["glsl"], ignore=["FXC040"],
                           jobs=1)
    assert rest.ok and "FXC040" not in {f.code for f in rest.findings}
    known = tmp_path / "baseline.json"
    known.write_text(result.baseline_json())
    again = fxc.lint_assets([tmp_path], root=tmp_path, targets=["glsl"], baseline=known,
                            jobs=1)
    assert again.ok and again.findings == [] and again.baselined == len(result.findings) > 0
    for bad in (lambda: fxc.lint_assets([tmp_path], select="FXC0X4"),
                lambda: fxc.lint_assets([tmp_path], baseline=tmp_path / "none.json"),
                lambda: result.render("xml")):
        try:
            bad()
        except ValueError as exc:
            assert str(exc)
        else:
            raise AssertionError("expected ValueError")
