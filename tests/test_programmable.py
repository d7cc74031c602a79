"""Hand-written shaders (profile_GLSL 1.4.1/1.5, profile_GLES2) compiled for every target.

Real tools only: glslangValidator compiles every text (the user's in its own language,
then the rewrite for each target), spirv-val validates every module, and the emitted
stages of each pass are linked together by glslang to prove the interfaces match.

Data: `tests/data/programmable/` (positive effects, with includes and a texture) and
`tests/data/programmable/negative/` (one problem per document, the expected diagnostics
beside it in `<name>.expected.txt`, one `file:line: severity CODE: message` per line).
Snapshots of the positive manifests and the emitted shader texts are in
`tests/snapshots/programmable/`. After an intended change, regenerate both kinds with

    FXC_UPDATE_SNAPSHOTS=1 .venv/bin/python -m pytest tests/test_programmable.py
    git diff tests/snapshots/programmable tests/data/programmable   # review what changed
"""

from __future__ import annotations

import json
import os
import re
import zipfile
from pathlib import Path

import pytest
from lxml import etree

from corpus import corpus_dir
from docs import write
from fxc import glslang
from fxc.compile import compile_materials
from fxc.document import NAMESPACES, Loader
from fxc.inspect_report import inspect_json, inspect_text
from fxc.manifest import expand
from fxc.model import Diagnostic, Origin, SourcePiece
from fxc.pipeline import resolve_files
from fxc.programmable import data
from fxc.programmable.glsl_text import global_declarations
from fxc.programmable.sources import StageSource, render
from fxc.read import read_document
from fxc.resources import collada_schema, data_dir

HERE = Path(__file__).resolve().parent
DATA = HERE / "data" / "programmable"
NEGATIVE = DATA / "negative"
SNAPSHOTS = HERE / "snapshots" / "programmable"
UPDATE = os.environ.get("FXC_UPDATE_SNAPSHOTS") == "1"
POSITIVE = ("glsl141_toon.dae", "glsl15_program.dae", "gles2_15.dae")
ALL = ["glsl", "gles2", "vulkan"]


def compile_docs(root: Path, names, out: Path, targets=ALL
                 ) -> tuple[dict, list[Diagnostic]]:
    docs = resolve_files([root / n for n in names], root)
    items = [(d.source, d.collada_version, list(d.materials), list(d.diagnostics))
             for d in docs]
    manifest, diags = compile_materials(items, out, targets)
    return expand(manifest), diags  # every material with its full passes


def one_pass_effect(code: str) -> str:
    """A 1.4.1 profile_GLSL effect `fx` whose code blocks (`<code>`/`<include>` with sids
    vs and fs, and any newparams) feed one pass of technique t."""
    return f"""
<library_effects><effect id="fx"><profile_GLSL>
{code}
  <technique sid="t"><pass sid="p">
    <shader stage="VERTEXPROGRAM"><name source="vs">main</name></shader>
    <shader stage="FRAGMENTPROGRAM"><name source="fs">main</name></shader>
  </pass></technique>
</profile_GLSL></effect></library_effects>"""


def material(manifest: dict, mid: str) -> dict:
    return next(m for d in manifest["documents"] for m in d["materials"] if m["id"] == mid)


def by(items, key="name") -> dict:
    return {x[key]: x for x in items}


def linked(out: Path, p: dict, target: str) -> None:
    """Both stages of a pass, as emitted, link with glslang (interfaces match)."""
    vert = (out / p["stages"]["vertex"]["source"]).read_text()
    frag = (out / p["stages"]["fragment"]["source"]).read_text()
    ok, diags = glslang.link_program(vert, frag, target)
    assert ok, [d.format() for d in diags]


def line_of(path: Path, needle: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if needle in line)


# --------------------------------------------------------------------------- RenderMonkey


@pytest.fixture(scope="module")
def rendermonkey(tmp_path_factory):
    root = corpus_dir()
    out = tmp_path_factory.mktemp("rendermonkey")
    names = [f"glsl/rendermonkey-{v}/glsl_example.dae" for v in ("1.4.1", "1.5.0")]
    manifest, diags = compile_docs(root, names, out)
    return root, out, manifest, diags


@pytest.mark.parametrize("version", ["1.4.1", "1.5.0"])
def test_rendermonkey_compiles_for_glsl_and_vulkan(rendermonkey, version):
    root, out, manifest, diags = rendermonkey
    doc = next(d for d in manifest["documents"] if version in d["source"])
    assert not [d for d in doc["diagnostics"] if d["severity"] == "error"]
    codes = [d["code"] for d in doc["diagnostics"] if d["severity"] == "warning"]
    assert codes.count("FXC033") == 2  # the two textures are missing: warnings
    assert "FXC315" in codes  # profile_GLSL only: nothing for gles2 (no GLES2, no COMMON)
    (mat,) = doc["materials"]
    assert set(mat["targets"]) == {"glsl", "vulkan"}
    dae = root / doc["source"]
    setparam_line = line_of(dae, '<setparam ref="fSpecularPower_E0_P0">')
    for tname, tgt in mat["targets"].items():
        assert tgt["technique"]["technique"] == "Textured_Bump_E0_MP_TECH"
        assert "technique_hint" in tgt["technique"]["reason"]
        (p,) = tgt["passes"]
        uni = by(p["uniforms"])
        # the material's setparam is the value that won
        assert uni["fSpecularPower"]["value"] == [25.0]
        assert uni["fSpecularPower"]["value_from"]["line"] == setparam_line
        assert uni["fvLightPosition"]["value"] == [-100.0, 100.0, 100.0]
        assert uni["fx_world_view"]["source"] == {"scene": "world_view"}
        attrs = by(p["attributes"])
        assert (attrs["rm_Tangent"]["semantic"], attrs["rm_Tangent"]["input_set"]) == \
            ("TANGENT", 1)
        assert (attrs["rm_Binormal"]["semantic"], attrs["rm_Binormal"]["input_set"]) == \
            ("BINORMAL", 2)
        assert (attrs["fx_position"]["location"], attrs["fx_normal"]["location"],
                attrs["fx_texcoord0"]["location"]) == (0, 1, 2)
        assert len({a["location"] for a in p["attributes"]}) == len(p["attributes"])
        built = p["builtins"]
        assert built["vertex"]["ftransform()"].startswith("(fx_projection")
        assert built["vertex"]["gl_NormalMatrix"] == "mat3(fx_world_view_it)"
        assert built["fragment"]["gl_FragColor"] == "fx_frag_color"
        samplers = by(p["samplers"])
        assert set(samplers) == {"baseMap", "bumpMap"}
        assert samplers["baseMap"]["image"]["exists"] is False
        bindings = by([b for b in p["bindings"] if b["kind"] != "attribute"], "symbol")
        assert set(bindings) == {"fSpecularPower", "fvAmbient", "fvDiffuse", "fvSpecular",
                                 "fvEyePosition", "fvLightPosition", "baseMap", "bumpMap"}
        if tname == "vulkan":
            for sym in ("fSpecularPower", "fvAmbient", "fvEyePosition"):
                b = bindings[sym]
                assert (b["block"], b["set"], b["binding"]) == ("FxParams", 1, 0)
                assert isinstance(b["offset"], int) and b["offset"] % 4 == 0
            assert [(samplers[s]["set"], samplers[s]["binding"]) for s in
                    ("baseMap", "bumpMap")] == [(1, 1), (1, 2)]
            assert all("spirv" in st for st in p["stages"].values())
            blocks = by(p["blocks"])
            assert blocks["FxParams"]["size"] >= 80 and blocks["FxTransforms"]["size"] == 192
        else:
            assert [samplers[s]["unit"] for s in ("baseMap", "bumpMap")] == [0, 1]
        linked(out, p, tname)


def test_rendermonkey_source_is_checked_as_glsl_110(rendermonkey):
    _, _, manifest, _ = rendermonkey
    p = material(manifest, "Textured_Bump_E0_MP_MAT")["targets"]["glsl"]["passes"][0]
    assert p["source_language"] == {"vertex": "GLSL 1.10", "fragment": "GLSL 1.10"}


def test_passes_feed_the_preview_engine(rendermonkey):
    """The renderer's engine prepares these passes as it prepares profile_COMMON ones."""
    from fxc.render.engine import Engine, RenderJob

    root, out, manifest, _ = rendermonkey
    mat = material(manifest, "Textured_Bump_E0_MP_MAT")
    for tname, clip in (("glsl", "gl"), ("vulkan", "vulkan")):
        job = RenderJob(passes=tuple(mat["targets"][tname]["passes"]), target=tname,
                        build_dir=str(out), asset_root=str(root), width=32, height=32)
        frame, diags = Engine(clip=clip).prepare(job)
        assert len(frame.passes) == 1
        assert not [d for d in diags if d.severity == "error"], diags
        (pp,) = frame.passes
        assert {b.name for b in pp.blocks} >= ({"FxTransforms", "FxParams"}
                                              if tname == "vulkan" else {"FxTransforms"})


# --------------------------------------------------------------------------- our suite


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite")
    manifest, diags = compile_docs(DATA, POSITIVE, out)
    return out, manifest, diags


def test_suite_compiles_without_errors(suite):
    _, manifest, diags = suite
    assert [d.format() for d in diags if d.severity == "error"] == []
    warnings = sorted({(d.code, d.file) for d in diags if d.severity == "warning"})
    assert warnings == [("FXC111", "gles2_15.dae"), ("FXC310", "gles2_15.dae"),
                        ("FXC315", "glsl15_program.dae")]


def _snapshot_path(name: str) -> Path:
    return SNAPSHOTS / f"{name}.manifest.json"


def test_suite_manifest_snapshots(suite):
    out, manifest, _ = suite
    stale = []
    if UPDATE and (SNAPSHOTS / "shaders").is_dir():
        for old in (SNAPSHOTS / "shaders").iterdir():
            old.unlink()
    for doc in manifest["documents"]:
        name = Path(doc["source"]).stem
        text = json.dumps(doc, sort_keys=True, indent=2) + "\n"
        shaders = sorted({st[k] for m in doc["materials"] for t in m["targets"].values()
                          for p in t["passes"] for st in p["stages"].values()
                          for k in ("source",)})
        path = _snapshot_path(name)
        if UPDATE:
            SNAPSHOTS.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
            for rel in shaders:
                (SNAPSHOTS / "shaders").mkdir(exist_ok=True)
                (SNAPSHOTS / "shaders" / Path(rel).name).write_text((out / rel).read_text())
            continue
        assert path.is_file(), f"no snapshot {path}: run with FXC_UPDATE_SNAPSHOTS=1"
        if path.read_text() != text:
            stale.append(path.name)
        for rel in shaders:
            snap = SNAPSHOTS / "shaders" / Path(rel).name
            if not snap.is_file() or snap.read_text() != (out / rel).read_text():
                stale.append(snap.name)
    assert stale == [], "snapshots differ; see the module docstring to regenerate"


def test_suite_every_pass_links_and_validates(suite):
    out, manifest, _ = suite
    count = 0
    for doc in manifest["documents"]:
        for m in doc["materials"]:
            for tname, t in m["targets"].items():
                for p in t["passes"]:
                    linked(out, p, tname)
                    if tname == "vulkan":
                        for st in p["stages"].values():
                            ok, vd = glslang.validate_spirv((out / st["spirv"]).read_bytes())
                            assert ok, vd
                    count += 1
    assert count >= 14


def test_suite_techniques_per_target(suite):
    _, manifest, _ = suite

    def chosen(mid):
        return {t: (v["technique"]["profile"], v["technique"]["technique"], len(v["passes"]))
                for t, v in material(manifest, mid)["targets"].items()}

    assert chosen("toon_red") == {"glsl": ("GLSL", "toon", 2), "vulkan": ("GLSL", "toon", 2),
                                  "gles2": ("COMMON", "common", 1)}
    assert chosen("flat_default") == {"glsl": ("GLSL", "flat", 1),
                                      "vulkan": ("GLSL", "flat", 1),
                                      "gles2": ("COMMON", "common", 1)}
    assert chosen("glass") == {"glsl": ("GLSL", "two_pass", 2),
                               "vulkan": ("GLSL", "two_pass", 2)}
    lo = {t: ("GLES2", "lo", 1) for t in ALL}
    assert chosen("mobile_lo") == lo
    assert chosen("mobile_hi") == {t: ("GLES2", "hi", 1) for t in ALL}
    # the material-level keys of the profile_COMMON manifest are kept as they were
    flat = material(manifest, "flat_default")
    assert (flat["profile"], flat["shading"]) == ("COMMON", "lambert") and "values" in flat


def test_suite_values_scopes_and_bindings(suite):
    _, manifest, _ = suite
    red = material(manifest, "toon_red")
    for tname in ("glsl", "vulkan"):
        base, outline = red["targets"][tname]["passes"]
        assert (base["sid"], outline["sid"]) == ("base", "outline")
        uni = by(base["uniforms"])
        assert uni["tint"]["value"] == [1.0, 0.5, 0.25, 1.0]  # material over technique param
        assert uni["levels"]["value"] == [4.0]  # the technique's setparam
        assert uni["wvp"]["source"] == {"param": "wvpParam", "scene": "world_view_projection"}
        (s,) = base["samplers"]
        assert s["image"]["path"] == "textures/checker.png" and s["image"]["exists"]
        assert s["collada_states"]["wrap_s"] == "CLAMP"
        if tname == "glsl":
            assert s["unit"] == 0 and s["states"]["GL_TEXTURE_WRAP_S"] == "GL_CLAMP_TO_EDGE"
        ouni = by(outline["uniforms"])
        assert ouni["outlineAlpha"]["source"] == {"literal": True}
        assert ouni["outlineAlpha"]["value"] == [0.5]
        attrs = by(base["attributes"])
        assert (attrs["tangent"]["semantic"], attrs["tangent"]["input_set"]) == \
            ("TEXTANGENT", 1)
    glass = material(manifest, "glass")["targets"]["vulkan"]["passes"][0]
    attrs = by(glass["attributes"])
    assert [(attrs[n]["semantic"], attrs[n]["input_set"], attrs[n]["location"])
            for n in ("inPosition", "inNormal", "inUV")] == \
        [("POSITION", 0, 0), ("NORMAL", 0, 1), ("TEXCOORD", 0, 2)]
    uni = by(glass["uniforms"])
    assert uni["baseColor"]["value"] == [0.9, 0.3, 0.1]  # the material's setparam
    assert uni["gain"]["source"] == {"literal": True}
    assert uni["normalMatrix"]["source"]["scene"] == "world_view_inverse_transpose"
    assert glass["evaluate"]["color_clear"][0]["text"] == "0 0 0 1"
    hi = material(manifest, "mobile_hi")["targets"]
    (gp,) = hi["gles2"]["passes"]
    assert by(gp["uniforms"])["u_time"]["semantic"] == "TIME"
    assert [o["name"] for o in gp["outputs"]] == ["gl_FragColor"]


def test_suite_states(suite):
    _, manifest, _ = suite
    red = material(manifest, "toon_red")["targets"]
    outline = red["vulkan"]["passes"][1]["states"]
    assert outline["blend"]["enable"] is True
    assert outline["blend"]["constant"] == [0.1, 0.1, 0.1, 0.5]  # blend_color param=
    assert outline["blend"]["vk"]["colorWriteMask"] == \
        "VK_COLOR_COMPONENT_R_BIT|VK_COLOR_COMPONENT_G_BIT|VK_COLOR_COMPONENT_B_BIT"
    assert outline["raster"]["vk"]["cullMode"] == "VK_CULL_MODE_FRONT_BIT"
    vk = outline["vulkan"]
    assert vk["VkPipelineRasterizationStateCreateInfo"]["depthBiasEnable"] is True
    assert vk["VkPipelineDepthStencilStateCreateInfo"]["front"]["compareOp"] == \
        "VK_COMPARE_OP_NOT_EQUAL"
    assert red["vulkan"]["passes"][1]["requires"] == ["wideLines"]
    assert "glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA)" in outline["gl_calls"]
    base_gl = red["glsl"]["passes"][0]["states"]
    assert base_gl["depth"]["func"] == "GL_LEQUAL" and "vk" not in base_gl["depth"]
    assert "glActiveTexture(GL_TEXTURE0)" in base_gl["gl_calls"]
    glass = material(manifest, "glass")["targets"]["vulkan"]["passes"][0]["states"]
    # states from params: useBlend is the material's false, srcFactor the enum param
    assert glass["blend"]["enable"] is False
    assert glass["blend"]["src_color"] == "GL_SRC_ALPHA"
    assert glass["blend"]["op_alpha"] == "GL_MAX"
    assert by(glass["collada"])["blend_enable"]["params"] == {"value": "useBlend"}
    assert glass["vulkan"]["VkPipelineRasterizationStateCreateInfo"]["depthClampEnable"]
    hi = material(manifest, "mobile_hi")["targets"]
    vk_states = hi["vulkan"]["passes"][0]["states"]
    assert vk_states["unsupported"] == ["dither_enable"]
    assert hi["gles2"]["passes"][0]["states"]["unsupported"] == []
    assert "glDisable(GL_DITHER)" in hi["gles2"]["passes"][0]["states"]["gl_calls"]
    assert vk_states["vulkan"]["VkPipelineViewportStateCreateInfo"]["scissor"] == \
        {"offset": {"x": 0, "y": 0}, "extent": {"width": 256, "height": 256}}
    assert vk_states["stencil"]["back"]["write_mask"] == 15
    assert vk_states["stencil"]["front"]["write_mask"] == 255


def test_gles2_is_carried_as_written_for_gles2(suite):
    out, manifest, _ = suite
    (p,) = material(manifest, "mobile_hi")["targets"]["gles2"]["passes"]
    text = (out / p["stages"]["fragment"]["source"]).read_text()
    assert text.startswith("#version 100\n#line ") and "texture2D(u_tex" in text
    assert "gl_FragColor = c * u_tint;" in text
    (pv,) = material(manifest, "mobile_hi")["targets"]["vulkan"]["passes"]
    vtext = (out / pv["stages"]["fragment"]["source"]).read_text()
    assert "texture(u_tex" in vtext and "fx_frag_color = c * u_tint;" in vtext


def test_inspect_says_what_each_target_picks():
    docs = resolve_files([DATA / "glsl141_toon.dae"], DATA)
    (doc,) = inspect_json(docs)["documents"]
    red = next(m for m in doc["materials"] if m["id"] == "toon_red")
    assert red["technique"] == "toon" and red["technique_reason"]  # the existing keys
    assert red["targets"]["gles2"]["profile"] == "COMMON"
    assert red["targets"]["glsl"] == {"profile": "GLSL", "technique": "toon",
                                      "reason": "technique_hint ref='toon' platform='PC-OGL'"}


def test_inspect_text_shows_hand_written_values():
    """The text report lists a hand-written technique's params once per material, with the
    setparam's value and line, and engine-fed params without their placeholder value."""
    root = HERE.parent
    text = inspect_text(resolve_files([root / "examples/hand-written-1.5.0.dae"], root))
    teal = text[text.index("material mat-rim-teal"):text.index("material mat-rim-common")]
    assert "target gles2: profile_GLES2/gles2-rim" in teal
    doc = root / "examples/hand-written-1.5.0.dae"
    setparam = line_of(doc, "<float4>0.3 0.85 0.8 1</float4>") - 1
    assert re.search(rf"^ +tint +float4 0.3 0.85 0.8 1  @{setparam}$", teal, re.M), teal
    assert re.search(r"^ +mvp +float4x4 from the engine \(WORLDVIEWPROJECTION\)", teal, re.M)
    assert teal.count(" tint ") == 1  # GLSL and GLES2 bind the same values: listed once


# --------------------------------------------------------------------------- negatives


NEGATIVES = sorted(p.stem for p in NEGATIVE.glob("*.dae"))


@pytest.fixture(scope="module")
def negatives(tmp_path_factory):
    out = tmp_path_factory.mktemp("negative")
    _, diags = compile_docs(DATA, [f"negative/{n}.dae" for n in NEGATIVES], out,
                            ["glsl", "vulkan"])
    return diags


@pytest.mark.parametrize("name", NEGATIVES)
def test_negative_diagnostics(negatives, name):
    mine = [d for d in negatives if d.severity != "info" and d.file and (
        d.file == f"negative/{name}.dae" or d.file.startswith("negative/shaders/"))]
    if name != "include_cycle":
        mine = [d for d in mine if d.file == f"negative/{name}.dae"]
    got = "".join(d.format() + "\n" for d in mine)
    expected = NEGATIVE / f"{name}.expected.txt"
    if UPDATE:
        expected.write_text(got)
    assert expected.is_file(), f"{expected} missing: run with FXC_UPDATE_SNAPSHOTS=1"
    assert got == expected.read_text()
    assert got, "a negative case must produce a diagnostic"


def test_syntax_error_points_at_the_inline_line(negatives):
    dae = NEGATIVE / "syntax_inline.dae"
    (err,) = [d for d in negatives if d.code == "FXC304"]
    assert (err.file, err.line) == ("negative/syntax_inline.dae",
                                    line_of(dae, "gl_FragColor = color +;"))
    assert "syntax error" in err.message


# --------------------------------------------------------------------------- pieces


@pytest.mark.parametrize("version", ["#version 100", "#version 110", "#version 330 core",
                                     "#version 450", "#version 300 es"])
def test_line_directives_map_errors_for_every_version(version):
    """`#line` means N or N+1 depending on the version: the mapped line is right for all."""
    body = ("precision mediump float;\n" if "es" in version or "100" in version else "")
    piece = SourcePiece("\nvoid main() {\n  float x = 1.0 +;\n}\n", Origin("a.dae", 40))
    src = StageSource("fragment", f"#line 40 1\n{piece.text}", ("a.dae",), 110, False, None,
                      (), None)
    text = render(src, version, [body] if body else None)
    res = glslang.compile_stage(text, "fragment", glslang_target(version))
    errors = [(m.string, m.line) for m in res.messages if m.severity == "error"]
    assert errors and errors[0] == (1, 42), (text, res.messages)


def glslang_target(version: str):
    from fxc.programmable.compile import SourceLanguage

    return SourceLanguage(f"test {version}")


def test_includes_inside_a_zae(tmp_path):
    doc = write(tmp_path, """
<library_effects><effect id="fx"><profile_GLSL>
  <include sid="lib" url="shaders/lib.glsl"/>
  <code sid="fs">
#include "shaders/color.glsl"
void main() { gl_FragColor = libColor() * extra(); }
</code>
  <technique sid="t"><pass sid="p">
    <shader stage="VERTEXPROGRAM"><name source="lib">main</name></shader>
    <shader stage="FRAGMENTPROGRAM"><name source="fs">main</name></shader>
  </pass></technique>
</profile_GLSL></effect></library_effects>""", name="doc.dae")
    zae = tmp_path / "pack.zae"
    with zipfile.ZipFile(zae, "w") as z:
        z.writestr("manifest.xml", "<dae_root>./scene/doc.dae</dae_root>")
        z.write(doc, "scene/doc.dae")
        z.writestr("scene/shaders/lib.glsl",
                   '#include "more.glsl"\nvoid main() { gl_Position = ftransform(); }\n')
        z.writestr("scene/shaders/more.glsl", "float extra() { return 1.0; }\n")
        z.writestr("scene/shaders/color.glsl",
                   '#include "more.glsl"\nvec4 libColor() { return vec4(1.0); }\n')
    doc.unlink()
    loader = Loader(tmp_path)
    model = read_document(loader.load(zae))
    (prof,) = model.effects[0].profiles
    lib, fs = prof.code
    assert [p.start.file for p in lib.pieces] == ["pack.zae/scene/shaders/more.glsl",
                                                   "pack.zae/scene/shaders/lib.glsl"]
    assert [p.start for p in fs.pieces][1] == Origin("pack.zae/scene/shaders/more.glsl", 1)
    assert not [d for d in loader.diagnostics if d.severity == "error"]
    manifest, diags = compile_docs(tmp_path, ["pack.zae"], tmp_path / "out", ["vulkan"])
    assert not [d.format() for d in diags if d.severity == "error"]
    (mat,) = manifest["documents"][0]["materials"]
    assert len(mat["targets"]["vulkan"]["passes"]) == 1


def test_profile_cg_listed_and_common_used(tmp_path):
    doc = write(tmp_path, """
<library_materials><material id="m"><instance_effect url="#fx">
  <technique_hint platform="PC-OGL" profile="CG" ref="cgt"/>
</instance_effect></material></library_materials>
<library_effects><effect id="fx">
  <profile_CG><technique sid="cgt"><pass sid="p"/></technique></profile_CG>
  <profile_GLES><technique sid="ff"><pass sid="p"/></technique></profile_GLES>
  <profile_COMMON><technique sid="common"><constant><emission><color>1 0 0 1</color>
  </emission></constant></technique></profile_COMMON>
</effect></library_effects>""")
    manifest, diags = compile_docs(tmp_path, [doc.name], tmp_path / "out")
    (mat,) = manifest["documents"][0]["materials"]
    assert {t: v["technique"]["profile"] for t, v in mat["targets"].items()} == \
        {t: "COMMON" for t in ALL}
    listed = [d.message for d in diags if d.code == "FXC041"]
    assert any("profile_CG technique(s) 'cgt'" in m for m in listed)
    assert any("profile_GLES technique(s) 'ff'" in m for m in listed)


# --------------------------------------------------------------------------- data checks


def _schema_states(xsd: Path, group: str) -> dict[str, list[str]]:
    xs = "{http://www.w3.org/2001/XMLSchema}"
    g = etree.parse(str(xsd)).find(f".//{xs}group[@name='{group}']")
    out = {}
    for el in g.find(f"{xs}choice"):
        name = el.get("name")
        if not name or name == "gl_hook_abstract":
            continue
        kids = [k.get("name") for k in el.iter(f"{xs}element") if k is not el]
        out[name] = kids or ["value"]
    return out


@pytest.mark.parametrize("xsd,group", [
    ("collada_schema_1_4_1.xsd", "gl_pipeline_settings"),
    ("collada_schema_1_5.xsd", "gl_pipeline_settings_group"),
    ("collada_schema_1_5.xsd", "gles2_pipeline_settings_group"),
])
def test_state_table_has_every_schema_state(xsd, group):
    schema = _schema_states(data_dir("schemas") / xsd, group)
    table = data.states()["state"]
    assert sorted(set(schema) - set(table)) == []
    for name, fields in schema.items():
        mine = [f[0] for f in table[name]["fields"]]
        if name.startswith("texture") and not name.endswith(("_enable", "_env_color",
                                                               "_env_mode")):
            assert mine == ["value"]  # <value> sampler or <param>
        else:
            assert mine == fields, name


def test_test_documents_are_valid_collada():
    schemas = {}
    for p in sorted(DATA.glob("*.dae")) + sorted(NEGATIVE.glob("*.dae")):
        tree = etree.parse(str(p))
        ns = etree.QName(tree.getroot()).namespace
        if ns not in schemas:
            schemas[ns] = etree.XMLSchema(etree.parse(str(collada_schema(NAMESPACES[ns]))))
        assert schemas[ns].validate(tree), (p.name, str(schemas[ns].error_log)[:500])


def test_scanner_reads_declarations():
    decls = global_declarations("""
// uniform float not_this;
uniform vec3 a, b[2];
uniform mediump vec4 c = vec4(1.0, 2.0, 3.0, 4.0);
invariant varying vec3 v;
layout(std140) uniform Blk { mat4 m; vec4 q; } inst;
struct S { float f; };
float f(float x) { return x; }
""")
    kinds = [(d.kind, d.storage, d.type, [x.name for x in d.declarators]) for d in decls]
    assert kinds[0] == ("variable", "uniform", "vec3", ["a", "b"])
    assert decls[1].declarators[0].init == "vec4(1.0, 2.0, 3.0, 4.0)"
    assert kinds[2] == ("variable", "varying", "vec3", ["v"]) and decls[2].qualifiers == \
        ("invariant",)
    assert decls[3].kind == "block" and [m.type for m in decls[3].members] == ["mat4", "vec4"]
    assert [d.kind for d in decls[4:]] == ["struct", "function"]
    assert re.search(r"not_this", "".join(d.type for d in decls)) is None


COMPAT = """
<library_effects><effect id="fx"><profile_GLSL>
  <code sid="vs">
uniform sampler2D texture;
varying float sample;
void main()
{
    gl_TexCoord[0] = gl_MultiTexCoord0;
    gl_TexCoord[1] = gl_MultiTexCoord1 * 2.0;
    gl_FrontColor = gl_Color;
    sample = texture2D(texture, gl_MultiTexCoord0.st).r;
    gl_Position = gl_ProjectionMatrix * gl_ModelViewMatrix * gl_Vertex;
}
</code>
  <code sid="fs">
uniform sampler2DShadow shadowMap;
uniform sampler2D texture;
varying float sample;
void main()
{
    vec4 s = shadow2D(shadowMap, gl_TexCoord[1].xyz);
    gl_FragData[0] = gl_Color * texture2D(texture, gl_TexCoord[0].st) * s * sample;
}
</code>
  <newparam sid="tex"><sampler2D><source>surf</source></sampler2D></newparam>
  <newparam sid="surf"><surface type="2D"><init_from>img</init_from></surface></newparam>
  <newparam sid="shadow"><samplerDEPTH><source>surf</source></samplerDEPTH></newparam>
  <technique sid="t"><pass sid="p">
    <shader stage="VERTEXPROGRAM"><name source="vs">main</name>
      <bind symbol="texture"><param ref="tex"/></bind></shader>
    <shader stage="FRAGMENTPROGRAM"><name source="fs">main</name>
      <bind symbol="shadowMap"><param ref="shadow"/></bind></shader>
  </pass></technique>
</profile_GLSL></effect></library_effects>
<library_images><image id="img"><init_from>img.png</init_from></image></library_images>"""


def test_compatibility_corner_cases(tmp_path):
    """Varying built-ins, indexed outputs, shadow lookups, names reserved in 4.50."""
    doc = write(tmp_path, COMPAT)
    out = tmp_path / "out"
    manifest, diags = compile_docs(tmp_path, [doc.name], out, ["glsl", "vulkan"])
    assert [d.format() for d in diags if d.severity == "error"] == []
    (mat,) = manifest["documents"][0]["materials"]
    vk = mat["targets"]["vulkan"]["passes"][0]
    assert vk["renamed"] == {"sample": "c_sample", "texture": "c_texture"}
    assert vk["builtins"]["fragment"]["shadow2D"] == "texture"
    assert vk["builtins"]["vertex"]["gl_TexCoord"] == "fxv_tex_coord"
    frag = (out / vk["stages"]["fragment"]["source"]).read_text()
    assert "vec4(texture(shadowMap, fxv_tex_coord[1].xyz))" in frag
    assert "in vec4 fxv_tex_coord[2];" in frag and "out vec4 fx_frag_data[1];" in frag
    attrs = by(vk["attributes"])
    assert (attrs["fx_texcoord1"]["location"], attrs["fx_color"]["location"]) == (3, 10)
    varyings = by(vk["varyings"])
    assert set(varyings) == {"c_sample", "fxv_tex_coord", "fxv_front_color"}
    assert len({v["location"] for v in varyings.values()}) == 3
    samplers = by(vk["samplers"])
    assert samplers["c_texture"]["stages"] == ["vertex", "fragment"]
    assert samplers["shadowMap"]["collada_type"] == "samplerDEPTH"
    glsl = mat["targets"]["glsl"]["passes"][0]
    assert "sample" not in glsl["renamed"]  # not reserved in GLSL 3.30
    for tname, p in (("vulkan", vk), ("glsl", glsl)):
        linked(out, p, tname)


def test_reader_gaps_found_against_the_schema(tmp_path):
    """profile_GLES2's GLSL-named values, a texture state's inline sampler, 1.4.1
    technique-level images: read, not dropped."""
    gles2 = write(tmp_path, """
<library_effects><effect id="fx"><profile_GLES2 language="GLSL">
  <newparam sid="v"><vec4>1 2 3 4</vec4></newparam>
  <newparam sid="m"><mat2>1 0 0 1</mat2></newparam>
  <newparam sid="i"><ivec2>3 4</ivec2></newparam>
  <technique sid="t"><pass sid="p"/></technique>
</profile_GLES2></effect></library_effects>""", "1.5.0", name="gles2.dae")
    glsl = write(tmp_path, """
<library_effects><effect id="fx"><profile_GLSL>
  <technique sid="t">
    <image id="local"><init_from>local.png</init_from></image>
    <pass sid="p">
      <texture2D index="1"><value><source>surf</source><wrap_s>CLAMP</wrap_s></value></texture2D>
    </pass>
  </technique>
</profile_GLSL></effect></library_effects>""", name="glsl.dae")
    loader = Loader(tmp_path)
    (p2,) = read_document(loader.load(gles2)).effects[0].profiles
    assert [(p.sid, p.value.type, p.value.data) for p in p2.params] == [
        ("v", "float4", (1.0, 2.0, 3.0, 4.0)), ("m", "float2x2", (1.0, 0.0, 0.0, 1.0)),
        ("i", "int2", (3, 4))]
    (p1,) = read_document(loader.load(glsl)).effects[0].profiles
    assert [i.id for i in p1.images] == ["local"]
    (state,) = p1.techniques[0].passes[0].states
    assert (state.name, state.index, state.sampler.type, state.sampler.source,
            state.sampler.states.wrap_s) == ("texture2D", 1, "sampler2D", "surf", "CLAMP")


ONE_SIDED = one_pass_effect("""
  <code sid="vs">
varying vec2 v_written_only;
varying vec3 v_shared;
void main()
{
    v_written_only = gl_MultiTexCoord0.st;
    v_shared = gl_Normal;
    gl_Position = ftransform();
}
</code>
  <code sid="fs">
varying vec3 v_shared;
varying float v_read_only;
void main()
{
    gl_FragColor = vec4(v_shared, 1.0);
}
</code>""")


def test_varyings_declared_by_one_stage_become_private(tmp_path):
    """Legal GLSL (a fragment stage that ignores a varying) must not become a Vulkan
    interface mismatch: the validation layer reports OutputNotConsumed for it."""
    doc = write(tmp_path, ONE_SIDED)
    out = tmp_path / "out"
    manifest, diags = compile_docs(tmp_path, [doc.name], out, ["glsl", "vulkan"])
    assert [d.format() for d in diags if d.severity == "error"] == []
    (warn,) = [d for d in diags if d.code == "FXC318"]
    assert "v_read_only" in warn.message and warn.line == line_of(doc, "float v_read_only")
    (mat,) = manifest["documents"][0]["materials"]
    for tname in ("glsl", "vulkan"):
        p = mat["targets"][tname]["passes"][0]
        assert [v["name"] for v in p["varyings"]] == ["v_shared"]
        vert = (out / p["stages"]["vertex"]["source"]).read_text()
        frag = (out / p["stages"]["fragment"]["source"]).read_text()
        assert re.search(r"^vec2 v_written_only;", vert, re.M), vert
        assert re.search(r"^float v_read_only;", frag, re.M), frag
        assert re.search(r"\bout vec3 v_shared;", vert) and re.search(r"\bin vec3 v_shared;",
                                                                      frag)
        linked(out, p, tname)


def test_suite_renders_clean_under_vulkan_validation(tmp_path):
    """Our programmable suite, and the one-sided varyings, on lavapipe with
    VK_LAYER_KHRONOS_validation: no validation message, no backend failure."""
    from fxc.preview import render_items

    write(tmp_path, ONE_SIDED, name="one_sided.dae")
    items = []
    for root, names in ((DATA, POSITIVE), (tmp_path, ("one_sided.dae",))):
        docs = resolve_files([root / n for n in names], root)
        items += [(d.source, d.collada_version, list(d.materials), list(d.diagnostics))
                  for d in docs]
    env = {**os.environ, "VK_INSTANCE_LAYERS": "VK_LAYER_KHRONOS_validation"}
    rendered, diags = render_items(items, DATA, ["vulkan"], 32, env=env)
    bad = [d.format() for d in diags if d.code in ("FXC210", "FXC211", "FXC212")]
    assert not bad, bad
    assert len([r for r in rendered if r.image is not None]) >= len(POSITIVE)


def test_non_finite_state_values_are_diagnosed(tmp_path):
    """`1e999` or `nan` in a state is malformed (FXC311, schema default), not a crash."""
    doc = write(tmp_path, ONE_SIDED.replace(
        '<technique sid="t"><pass sid="p">',
        '<technique sid="t"><pass sid="p"><stencil_mask value="1e999"/>'
        '<line_width value="inf"/><polygon_offset value="nan 1"/>'))
    manifest, diags = compile_docs(tmp_path, [doc.name], tmp_path / "out", ["glsl"])
    bad = [d for d in diags if d.code == "FXC311"]
    assert sorted(m for d in bad for m in ("stencil_mask", "line_width", "polygon_offset")
                  if m in d.message) == ["line_width", "polygon_offset", "stencil_mask"]
    assert all(d.line == line_of(doc, "stencil_mask") for d in bad), [d.format() for d in bad]
    (mat,) = manifest["documents"][0]["materials"]
    assert mat["targets"]["glsl"]["passes"][0]["stages"]["fragment"]["source"]


def test_hand_written_example(tmp_path):
    """examples/hand-written-1.5.0.dae: each target picks its own technique, the setparam
    material shares the text and differs in values, the hint forces profile_COMMON, and a
    clean example has no warning at all."""
    root = HERE.parent
    manifest, diags = compile_docs(root, ["examples/hand-written-1.5.0.dae"], tmp_path)
    assert [d.format() for d in diags if d.severity != "info"] == []
    rim, teal, common = manifest["documents"][0]["materials"]
    picked = {t: v["technique"]["technique"] for t, v in rim["targets"].items()}
    assert picked == {"glsl": "glsl-rim", "gles2": "gles2-rim", "vulkan": "glsl-rim"}
    assert {v["technique"]["profile"] for v in common["targets"].values()} == {"COMMON"}
    for t in ALL:
        a, b = rim["targets"][t]["passes"][0], teal["targets"][t]["passes"][0]
        assert a["stages"] == b["stages"]  # one text, compiled once
        values = {u["name"]: u.get("value") for u in b["uniforms"]}
        assert values["tint"] == [0.3, 0.85, 0.8, 1.0] and values["rimPower"] == [1.5]
        attrs = by(a["attributes"])
        assert (attrs["uv"]["semantic"], attrs["uv"]["input_set"]) == ("TEXCOORD", 1)
        linked(tmp_path, a, t)


def test_crlf_shader_files(tmp_path):
    """Shader files saved on Windows (CRLF, or old Mac CR) keep their #version and #include
    directives, and errors in them keep their line numbers."""
    (tmp_path / "common.glsl").write_bytes(b"vec4 tint() { return vec4(1.0); }\r\n")
    (tmp_path / "shader.vert").write_bytes(
        b"#version 120\r\n#include \"common.glsl\"\r\nvoid main() { gl_Position = tint(); }\r\n")
    (tmp_path / "shader.frag").write_bytes(b"#version 120\rvoid main()\r{\r  oops;\r}\r")
    doc = write(tmp_path, one_pass_effect("""
  <include sid="vs" url="shader.vert"/>
  <include sid="fs" url="shader.frag"/>"""))
    _, diags = compile_docs(tmp_path, [doc.name], tmp_path / "out", ["glsl"])
    errors = [(d.code, d.file, d.line) for d in diags if d.severity == "error"]
    assert errors == [("FXC304", "shader.frag", 4)], [d.format() for d in diags]


LINK_VS = """
  <code sid="vs">attribute vec3 pos;
void main() { gl_Position = vec4(pos, 1.0); }
</code>"""


@pytest.mark.parametrize("fragment,code,at", [
    # a prototype whose body is in no <code> the shader imports: at the prototype
    ("vec4 shade(vec4 c);\nvoid main() { gl_FragColor = shade(vec4(1.0)); }",
     "FXC304", "vec4 shade(vec4 c);"),
    # recursion: at the function's first line outside a comment
    ("// shade(c) calls itself\nvec4 shade(vec4 c) { return shade(c); }\n"
     "void main() { gl_FragColor = shade(vec4(1.0)); }", "FXC304", "vec4 shade(vec4 c) {"),
    # no main(): nothing to name, so at the fragment <shader> element
    ("void shade() { gl_FragColor = vec4(1.0); }", "FXC304", 'stage="FRAGMENTPROGRAM"'),
    # fine in GLSL 1.10, but the body is not there in the 3.30/4.50 rewrite
    ("vec4 shade(vec4 c);\n#if __VERSION__ &lt; 130\nvec4 shade(vec4 c) { return c; }\n"
     "#endif\nvoid main() { gl_FragColor = shade(vec4(1.0)); }", "FXC314",
     "vec4 shade(vec4 c);"),
])
def test_link_errors_are_at_a_document_line(tmp_path, fragment, code, at):
    """glslang's link messages (`Linking fragment stage: ...`) name no string or line: fxc
    puts them at the first line of the stage's text naming the function they name (the
    indented line under the message), else at the <shader> element, never at <fxc> or
    the generated shaders/ file."""
    doc = write(tmp_path, one_pass_effect(LINK_VS + f"""
  <code sid="fs">
{fragment}
</code>"""))
    _, diags = compile_docs(tmp_path, [doc.name], tmp_path / "out", ["glsl", "vulkan"])
    errors = [(d.code, d.file, d.line, d.message.split("): ", 1)[1][:24])
              for d in diags if d.severity == "error"]
    want = ("Linking fragment stage: ",) * (2 if code == "FXC314" else 1)
    assert errors == [(code, doc.name, line_of(doc, at), m) for m in want], \
        [d.format() for d in diags]


def test_an_unsupported_version_is_at_its_version_line(tmp_path):
    """glslang says `version not supported` with no string or line (fxc writes the
    #version first): it is put at the text's own #version line, not at the <shader>."""
    doc = write(tmp_path, one_pass_effect(LINK_VS + """
  <code sid="fs">
#version 999
void main() { gl_FragColor = vec4(1.0); }
</code>"""))
    _, diags = compile_docs(tmp_path, [doc.name], tmp_path / "out", ["glsl"])
    (d,) = [d for d in diags if "version not supported" in d.message]
    assert (d.code, d.file, d.line) == ("FXC304", doc.name, line_of(doc, "#version 999"))


PORTABLE = one_pass_effect("""
  <code sid="vs">
#ifdef GL_ES
#define LOWP lowp
#else
#define LOWP
#endif
#define N 2
const int M = N * 2;
uniform vec4 weights[M];
varying vec4 gl_TexCoord[N];
varying LOWP vec4 v_color;
void main()
{
    gl_TexCoord[1] = gl_MultiTexCoord1;
    v_color = weights[0] + weights[3];
    gl_Position = ftransform();
}
</code>
  <code sid="fs">
#define LOWP
varying LOWP vec4 v_color;
varying vec4 gl_TexCoord[2];
void main() { gl_FragColor = v_color * gl_TexCoord[1]; }
</code>
  <newparam sid="w"><float4>1 2 3 4</float4></newparam>""")


def test_portable_legacy_idioms(tmp_path):
    """What cross-platform GLSL 1.10 does: qualifier macros, array sizes from #define and
    const, redeclared gl_TexCoord. Each once broke the rewrite: a macro deleted the
    declaration, `[M]` lost its array in FxParams (silently reading a vec4 component),
    and the redeclaration was taken for a user varying named gl_*."""
    doc = write(tmp_path, PORTABLE)
    out = tmp_path / "out"
    manifest, diags = compile_docs(tmp_path, [doc.name], out, ["glsl", "vulkan"])
    assert [d.format() for d in diags if d.severity == "error"] == []
    assert not [d for d in diags if d.code in ("FXC313", "FXC318")], diags
    unbound = next(d for d in diags if d.code == "FXC308")
    assert unbound.line == line_of(doc, "uniform vec4 weights[M];")
    (mat,) = manifest["documents"][0]["materials"]
    vk = mat["targets"]["vulkan"]["passes"][0]
    weights = by(vk["uniforms"])["weights"]
    assert (weights["array_size"], weights["block"]) == (4, "FxParams")
    vert = (out / vk["stages"]["vertex"]["source"]).read_text()
    assert "FxParams { vec4 weights[4]; }" in vert
    assert [v["name"] for v in vk["varyings"]] == ["v_color", "fxv_tex_coord"]
    assert "gl_TexCoord" not in vert
    for tname in ("glsl", "vulkan"):
        linked(out, mat["targets"][tname]["passes"][0], tname)


def test_dual_source_outputs_keep_their_index(tmp_path):
    doc = write(tmp_path, one_pass_effect("""
  <code sid="vs">#version 330
in vec3 POSITION;
void main() { gl_Position = vec4(POSITION, 1.0); }
</code>
  <code sid="fs">#version 330
layout(location = 0, index = 0) out vec4 color;
layout(location = 0, index = 1) out vec4 factor;
void main() { color = vec4(1.0); factor = vec4(0.5); }
</code>"""))
    out = tmp_path / "out"
    manifest, diags = compile_docs(tmp_path, [doc.name], out, ["glsl", "vulkan"])
    assert [d.format() for d in diags if d.severity == "error"] == []
    (mat,) = manifest["documents"][0]["materials"]
    for tname in ("glsl", "vulkan"):
        p = mat["targets"][tname]["passes"][0]
        assert [(o["name"], o["location"], o.get("index")) for o in p["outputs"]] == [
            ("color", 0, 0), ("factor", 0, 1)]
        frag = (out / p["stages"]["fragment"]["source"]).read_text()
        assert "layout(location = 0, index = 1) out vec4 factor;" in frag


def test_renamed_struct_members_and_odd_include_names(tmp_path):
    """A struct member named like a 4.50 built-in is renamed where it is used too; an
    #include names a file, so '#' and ' ' in it are part of the name, not a URI fragment."""
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "a#b c.glsl").write_text("vec4 half_of(vec4 v) { return v * 0.5; }\n")
    doc = write(tmp_path, one_pass_effect("""
  <code sid="vs">void main() { gl_Position = ftransform(); }</code>
  <code sid="fs">#include "sub/a#b c.glsl"
struct Layer { vec4 texture; float weight; };
void main() { Layer l; l.texture = vec4(1.0); l.weight = 0.5;
  gl_FragColor = half_of(l.texture * l.weight); }</code>"""))
    out = tmp_path / "out"
    manifest, diags = compile_docs(tmp_path, [doc.name], out, ["glsl", "vulkan"])
    assert [d.format() for d in diags if d.severity == "error"] == []
    (mat,) = manifest["documents"][0]["materials"]
    frag = (out / mat["targets"]["vulkan"]["passes"][0]["stages"]["fragment"]["source"]
            ).read_text()
    assert "l.c_texture = vec4(1.0)" in frag and "half_of(l.c_texture * l.weight)" in frag


def test_uniform_blocks_with_an_instance_name(tmp_path):
    """`uniform Scene { ... } scene;` reflects as Scene.member: the members are active,
    with offsets and the FXC308 check, and the block's set/binding is what fxc wrote."""
    doc = write(tmp_path, one_pass_effect("""
  <code sid="vs">#version 140
in vec4 POSITION;
layout(std140) uniform Scene { mat4 mvp; vec4 tint; } scene;
out vec4 c;
void main() { c = scene.tint; gl_Position = scene.mvp * POSITION; }
</code>
  <code sid="fs">#version 140
in vec4 c;
out vec4 color;
void main() { color = c; }
</code>"""))
    out = tmp_path / "out"
    manifest, diags = compile_docs(tmp_path, [doc.name], out, ["glsl", "vulkan"])
    assert [d.format() for d in diags if d.severity == "error"] == []
    assert [d.message.split(" is ")[0] for d in diags if d.code == "FXC308"] == [
        "uniform vec4 tint"]
    (mat,) = manifest["documents"][0]["materials"]
    for tname in ("glsl", "vulkan"):
        p = mat["targets"][tname]["passes"][0]
        assert [(u["name"], u["block"], u["offset"], u["active"]) for u in p["uniforms"]] == [
            ("mvp", "Scene", 0, True), ("tint", "Scene", 64, True)]
        (scene,) = [b for b in p["blocks"] if b["name"] == "Scene"]
        vert = (out / p["stages"]["vertex"]["source"]).read_text()
        if tname == "vulkan":
            assert f"set = {scene['set']}, binding = {scene['binding']}" in vert
            assert scene["set"] is not None and scene["binding"] is not None
        linked(out, p, tname)


@pytest.mark.parametrize("fragment,renamed_on_vulkan", [
    # version-portable legacy code: `texture` in a directive is the built-in, not a name
    ("""#if __VERSION__ >= 130
#define TEX2D texture
#else
#define TEX2D texture2D
#endif
uniform sampler2D tex;
varying vec2 uv;
void main() { gl_FragColor = TEX2D(tex, uv); }""", {}),
    # GLSL 1.30 code naming variables after keywords of GLSL 4.00
    ("""#version 130
uniform sampler2D tex;
in vec2 uv;
out vec4 color;
void main() { vec4 sample = texture(tex, uv); float patch = 1.0; color = sample * patch; }""",
     {"sample": "c_sample", "patch": "c_patch"}),
])
def test_reserved_words_by_version(tmp_path, fragment, renamed_on_vulkan):
    version = "#version 130\n" if fragment.startswith("#version") else ""
    vertex = (f"{version}{'in' if version else 'attribute'} vec4 POSITION;\n"
              f"{'out' if version else 'varying'} vec2 uv;\n"
              "void main() { uv = POSITION.xy; gl_Position = POSITION; }")
    doc = write(tmp_path, one_pass_effect(f"""
  <code sid="vs">{vertex}</code>
  <code sid="fs">{fragment}</code>"""))
    out = tmp_path / "out"
    manifest, diags = compile_docs(tmp_path, [doc.name], out, ["glsl", "vulkan"])
    assert [d.format() for d in diags if d.severity == "error"] == []
    (mat,) = manifest["documents"][0]["materials"]
    assert mat["targets"]["vulkan"]["passes"][0]["renamed"] == renamed_on_vulkan
    assert mat["targets"]["glsl"]["passes"][0]["renamed"] == {}  # 3.30 has neither keyword


def test_interface_blocks_and_vertex_index_on_vulkan(tmp_path):
    """GLSL 1.50 interface blocks get one location run per block name on vulkan, and
    gl_VertexID/gl_InstanceID become gl_VertexIndex/gl_InstanceIndex there."""
    doc = write(tmp_path, one_pass_effect("""
  <code sid="vs">#version 150
in vec4 POSITION;
out float id;
out VS_OUT { vec2 uv; vec3 n; } vs_out;
void main() { vs_out.uv = POSITION.xy; vs_out.n = POSITION.xyz;
  id = float(gl_VertexID + gl_InstanceID); gl_Position = POSITION; }
</code>
  <code sid="fs">#version 150
in VS_OUT { vec2 uv; vec3 n; } fs_in;
in float id;
out vec4 color;
void main() { color = vec4(fs_in.uv, fs_in.n.x, id); }
</code>"""))
    out = tmp_path / "out"
    manifest, diags = compile_docs(tmp_path, [doc.name], out, ["glsl", "vulkan"])
    assert [d.format() for d in diags if d.severity == "error"] == []
    (mat,) = manifest["documents"][0]["materials"]
    vk = mat["targets"]["vulkan"]["passes"][0]
    assert [(v["name"], v["location"]) for v in vk["varyings"]] == [("id", 0), ("VS_OUT", 1)]
    vert = (out / vk["stages"]["vertex"]["source"]).read_text()
    assert "layout(location = 1) out VS_OUT" in vert and "gl_VertexIndex + gl_InstanceIndex" in vert
    assert vk["builtins"]["vertex"]["gl_VertexID"] == "gl_VertexIndex"
    glsl_vert = (out / mat["targets"]["glsl"]["passes"][0]["stages"]["vertex"]["source"]
                 ).read_text()
    assert "gl_VertexID" in glsl_vert
    for tname in ("glsl", "vulkan"):
        linked(out, mat["targets"][tname]["passes"][0], tname)


def test_backslash_include_url_resolves_nested_includes(tmp_path):
    """`<include url="shaders\\a.h">` (a Windows exporter): a.h's own #include "b.h" is next
    to it, not next to the document."""
    (tmp_path / "shaders").mkdir()
    (tmp_path / "shaders" / "a.h").write_text(
        '#include "b.h"\nvoid main() { gl_FragColor = f(); }\n')
    (tmp_path / "shaders" / "b.h").write_text("vec4 f() { return vec4(1.0); }\n")
    doc = write(tmp_path, one_pass_effect("""
  <code sid="vs">void main() { gl_Position = ftransform(); }</code>
  <include sid="fs" url="shaders\\a.h"/>"""))
    _, diags = compile_docs(tmp_path, [doc.name], tmp_path / "out", ["glsl"])
    assert [d.format() for d in diags if d.severity == "error"] == []


def test_alternative_declarations_take_the_active_type(tmp_path):
    """`#ifdef A uniform vec4 tint; #else uniform vec3 tint; #endif`: the scan sees both,
    glslang's reflection knows which one is compiled; the binding is checked against it."""
    doc = write(tmp_path, one_pass_effect("""
  <code sid="vs">void main() { gl_Position = ftransform(); }</code>
  <code sid="fs">#ifdef USE_RGBA
uniform vec4 tint;
#else
uniform vec3 tint;
#endif
void main() { gl_FragColor = vec4(tint, 1.0); }</code>
  <newparam sid="tintp"><float3>1 0 0</float3></newparam>""").replace(
        '<name source="fs">main</name>',
        '<name source="fs">main</name><bind symbol="tint"><param ref="tintp"/></bind>'))
    out = tmp_path / "out"
    manifest, diags = compile_docs(tmp_path, [doc.name], out, ["glsl", "vulkan"])
    assert [d.format() for d in diags if d.severity == "error"] == []
    (mat,) = manifest["documents"][0]["materials"]
    for tname in ("glsl", "vulkan"):
        tint = by(mat["targets"][tname]["passes"][0]["uniforms"])["tint"]
        assert (tint["type"], tint["value"]) == ("vec3", [1.0, 0.0, 0.0])


def test_geometry_semantics_split_their_set_digits() -> None:
    """The set number of an effect-side semantic (TEXCOORD1, TEXCOORD0001), a huge one
    refused rather than given to int(), and a message quotes a long word cut short."""
    from fxc.programmable.bindings import _shown, geometry_semantic

    assert geometry_semantic("TEXCOORD1") == ("TEXCOORD", 1)
    assert geometry_semantic("texcoord0003") == ("TEXCOORD", 3)
    assert geometry_semantic("NORMAL") == ("NORMAL", 0)
    assert geometry_semantic("TEXCOORD" + "0" * 5000 + "7") == ("TEXCOORD", 7)
    assert geometry_semantic("TEXCOORD" + "1" * 20000) is None
    assert geometry_semantic("NOT_A_SEMANTIC12") is None
    assert len(_shown("N" + "1" * 20000)) < 100 and "20001 chars" in _shown("N" + "1" * 20000)
