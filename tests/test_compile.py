"""compile_materials: files, manifest shape, sharing, determinism, atomic writes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

from factories import color, material
from fxc.compile import compile_materials
from fxc.manifest import compact, expand
from fxc.targets import TARGET_NAMES


def _items():
    red = material("phong", id_="red", mode="A_ONE")
    blue = replace(red, id=None, name=None,  # an effect no material uses
                   channels={**red.channels, "diffuse": color("diffuse", (0, 0, 1, 1))})
    tex = material("blinn", id_="tex", textured=True, mode="RGB_ZERO")
    glsl = replace(material("lambert", id_="prog"), profile="GLSL", shading=None)
    return [("scenes/a.dae", "1.4.1", [red, blue, tex], []),
            ("b.dae", "1.5.0", [glsl, material("constant", id_="c")], [])]


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def test_manifest_shape_and_files(tmp_path: Path) -> None:
    out = tmp_path / "out"
    written, diags = compile_materials(_items(), out, list(TARGET_NAMES))
    assert json.loads((out / "manifest.json").read_text()) == written
    assert (written["format"], written["version"]) == ("fxc-manifest", 4)
    manifest = expand(written)
    assert compact(manifest) == written  # the material/program split loses nothing
    assert manifest["fxc"]["version"] and manifest["targets"] == list(TARGET_NAMES)
    doc_a, doc_b = manifest["documents"]
    assert (doc_a["source"], doc_a["collada_version"]) == ("scenes/a.dae", "1.4.1")
    red, blue, tex = doc_a["materials"]
    assert (red["id"], red["effect"], red["profile"], red["technique"]) == \
        ("red", "fx", "COMMON", "common")
    assert blue["id"] is None
    for m in (red, blue, tex):
        assert set(m["targets"]) == set(TARGET_NAMES)
        for tname, tgt in m["targets"].items():
            (p,) = tgt["passes"]
            assert set(p) >= {"sid", "stages", "uniforms", "samplers", "attributes", "states"}
            for stage in ("vertex", "fragment"):
                st = p["stages"][stage]
                assert (out / st["source"]).is_file() and not Path(st["source"]).is_absolute()
                assert ("spirv" in st) == (tname == "vulkan")
                if "spirv" in st:
                    assert (out / st["spirv"]).read_bytes()[:4] == b"\x03\x02\x23\x07"
    # materials of one effect (same features) share one program, values differ
    w_red, w_blue = written["documents"][0]["materials"][:2]
    for tname in TARGET_NAMES:
        pid = w_red["targets"][tname]["program"]
        assert pid == w_blue["targets"][tname]["program"]
        assert written["programs"][pid]["target"] == tname
        (own,) = w_red["targets"][tname].get("passes", [{}])  # left out when empty
        assert set(own) <= {"samplers", "states"}  # the values are the material's `values`
        assert "uniforms" not in own and "semantic" not in json.dumps(own)
    assert w_red["values"] != w_blue["values"]
    assert red["targets"]["glsl"]["passes"][0]["stages"] == \
        blue["targets"]["glsl"]["passes"][0]["stages"]
    assert red["values"]["diffuse"]["value"] != blue["values"]["diffuse"]["value"]
    # every value is kept, used by the shading or not
    assert red["values"]["index_of_refraction"]["value"] == 1.5
    uni = {u["name"]: u for u in red["targets"]["vulkan"]["passes"][0]["uniforms"]}
    assert uni["fx_reflective"]["applied"] is False and uni["fx_diffuse"]["applied"] is True
    assert uni["fx_reflectivity"]["value"] == [0.25]
    assert uni["fx_world_view"]["semantic"] == "WORLDVIEW"
    assert uni["fx_light_color"]["array_size"] == 8
    # samplers carry states and image path
    (s1, s2) = tex["targets"]["glsl"]["passes"][0]["samplers"]
    assert s1["image"]["path"] == "textures/img.png" and s1["unit"] == 0
    assert s2["collada_states"]["wrap_s"] == "WRAP" and s2["states"]["GL_TEXTURE_WRAP_S"]
    assert tex["targets"]["gles2"]["passes"][0]["states"]["transparency"]["method"] == \
        "luminance_alpha"
    # a profile_GLSL material is reported, not generated
    prog, const = doc_b["materials"]
    assert prog["targets"] == {} and const["targets"]
    assert any(d["code"] == "FXC115" for d in doc_b["diagnostics"])
    assert any(d["code"] == "FXC110" for d in doc_a["diagnostics"])
    assert not [d for d in diags if d.severity == "error"]
    # no stray temp files
    assert not [p for p in out.rglob("*") if p.name.startswith(".")]


def test_deterministic_byte_identical(tmp_path: Path) -> None:
    a, b = tmp_path / "one", tmp_path / "two"
    compile_materials(_items(), a, list(TARGET_NAMES))
    compile_materials(_items(), b, list(TARGET_NAMES))
    ta, tb = _tree(a), _tree(b)
    assert ta == tb and len(ta) > 10
    assert str(tmp_path) not in (a / "manifest.json").read_text()
    compile_materials(_items(), a, list(TARGET_NAMES))  # rerun in place: unchanged
    assert _tree(a) == ta


def test_deterministic_across_processes(tmp_path: Path) -> None:
    """Hash seeds differ between processes: nothing may depend on set or dict-hash order."""
    repo = Path(__file__).resolve().parent.parent
    script = (
        "import sys; sys.path.insert(0, {tests!r}); from pathlib import Path; "
        "from test_compile import _items; from fxc.compile import compile_materials; "
        "compile_materials(_items(), Path(sys.argv[1]), ['gles2', 'vulkan'])"
    ).format(tests=str(repo / "tests"))
    for seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed,
               "PYTHONPATH": str(repo) + os.pathsep + os.environ.get("PYTHONPATH", "")}
        subprocess.run([sys.executable, "-c", script, str(tmp_path / seed)], env=env,
                       check=True)
    assert _tree(tmp_path / "1") == _tree(tmp_path / "2")


def test_unknown_target_is_a_diagnostic(tmp_path: Path) -> None:
    manifest, diags = compile_materials(_items()[1:], tmp_path, ["gles2", "metal"])
    assert [d.code for d in diags if d.severity == "error"] == ["FXC116"]
    assert manifest["targets"] == ["gles2"]


def test_double_sided_extra_turns_culling_off() -> None:
    """Exporters' double_sided extras (by exporter profile) decide back-face culling."""
    from dataclasses import replace

    from factories import material
    from fxc.generate import generate

    base = material("lambert")
    for extras, cull in (({}, True), ({"double_sided": {"MAX3D": False}}, True),
                         ({"double_sided": {"MAX3D": False, "GOOGLEEARTH": True}}, False)):
        prog = generate(replace(base, extras=extras), "glsl")
        assert prog.info.states["raster"]["cull_enable"] is cull, extras


def test_a_target_named_twice_is_named_once(tmp_path: Path, monkeypatch) -> None:
    """`--target glsl --target glsl` (a script that adds the targets it needs, twice):
    compile, build and lint raised KeyError (an internal error, FXC090 for each document
    of a build), and so did the API. It is the one target: the same outputs, reports and
    build state (the next build with it once is up to date)."""
    import shutil

    import fxc
    from fxc.cli import main

    example = Path(__file__).resolve().parents[1] / "examples" / "spheres-1.4.1.dae"
    (tmp_path / "a").mkdir()
    shutil.copy(example, tmp_path / "a" / "s.dae")
    monkeypatch.chdir(tmp_path)
    twice, once = ["--target", "glsl", "--target", "vulkan", "--target", "glsl"], \
        ["--target", "glsl", "--target", "vulkan"]
    for name, targets in (("twice", twice), ("once", once)):
        assert main(["compile", "a/s.dae", "-o", f"c-{name}", "--no-cache", *targets]) == 0
    assert _tree(tmp_path / "c-twice") == _tree(tmp_path / "c-once")
    manifest = json.loads((tmp_path / "c-twice" / "manifest.json").read_bytes())
    assert manifest["targets"] == ["glsl", "vulkan"]
    assert main(["build", "a", "-o", "b", "--no-cache", *twice]) == 0
    state = json.loads((tmp_path / "b" / "a" / "s.dae" / ".fxc-build.json").read_bytes())
    assert state["config"]["targets"] == ["glsl", "vulkan"] and not any(
        d["code"] == "FXC090" for d in state["diagnostics"])
    assert (tmp_path / "b" / "a" / "s.dae" / "manifest.json").read_bytes() == \
        (tmp_path / "c-once" / "manifest.json").read_bytes()
    reports = {}
    for name, targets in (("twice", twice), ("once", once)):
        out = tmp_path / f"lint-{name}.json"
        assert main(["lint", "a/s.dae", "--no-cache", "--format", "json", "-o", str(out),
                     *targets]) == 0
        reports[name] = out.read_bytes()
    assert reports["twice"] == reports["once"]
    docs = fxc.load(["a/s.dae"])
    assert fxc.compile_documents(docs, targets=["glsl", "glsl"]).manifest_json() == \
        fxc.compile_documents(docs, targets=["glsl"]).manifest_json()


def test_a_second_compile_into_one_folder_leaves_only_its_own_shaders(tmp_path: Path,
                                                                      monkeypatch) -> None:
    """`fxc compile a.dae -o out`, then `fxc compile b.dae -o out`: a.dae's shaders stayed
    beside b.dae's manifest, and a package made of `out/` shipped them. After a manifest
    is written, the shader files it does not name go; a hidden file stays; a run whose
    manifest could not be written removes nothing (the old manifest names them)."""
    from fxc import manifest_stream
    from fxc.manifest import program_files

    out = tmp_path / "out"
    first, _ = compile_materials(_items()[:1], out, ["glsl", "vulkan"])
    before = _tree(out)
    (out / "shaders" / ".keep").write_text("mine")

    def refused(self, *args, **kwargs):
        raise OSError(28, "No space left on device")

    with monkeypatch.context() as m:
        m.setattr(manifest_stream.ManifestStream, "finish", refused)
        _, diags = compile_materials(_items()[1:], out, ["glsl"])
    assert any(d.code == "FXC117" for d in diags)
    assert {k: v for k, v in _tree(out).items() if k in before} == before  # all still there
    second, _ = compile_materials(_items()[1:], out, ["glsl"])
    named = program_files(second["programs"])
    assert {f"shaders/{p.name}" for p in (out / "shaders").iterdir()} == named | {"shaders/.keep"}
    gone = program_files(first["programs"]) - named
    assert gone and not any((out / f).exists() for f in gone)  # the first run's own
