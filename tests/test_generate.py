"""Generator tests: snapshots of the shader text per target, each compiled by glslang, and
the interface contract (names, layout, locations, samplers, sampler states).

Regenerate the snapshots (then review with `git diff tests/snapshots`):

    FXC_UPDATE_SNAPSHOTS=1 python -m pytest tests/test_generate.py
"""

from __future__ import annotations

import os
import re
from dataclasses import replace
from pathlib import Path

import pytest

from factories import image, material, number, sampler, snapshot_cases, texture
from fxc import glslang
from fxc.generate import generate, std140_offsets
from fxc.model import CHANNELS, DEFAULT_SAMPLER_STATES
from fxc.resources import data_dir
from fxc.targets import TARGET_NAMES, load_target, reserved_identifiers

SNAPSHOTS = Path(__file__).resolve().parent / "snapshots"
UPDATE = os.environ.get("FXC_UPDATE_SNAPSHOTS") == "1"
CASES = snapshot_cases()
STAGES = (("vertex", "vert"), ("fragment", "frag"))


# --------------------------------------------------------------------------- snapshots


@pytest.mark.parametrize("target", TARGET_NAMES)
@pytest.mark.parametrize("name", sorted(CASES))
def test_snapshot(name: str, target: str) -> None:
    prog = generate(CASES[name], target)
    for stage, ext in STAGES:
        text = getattr(prog, stage)
        path = SNAPSHOTS / f"{name}.{target}.{ext}"
        if UPDATE:
            SNAPSHOTS.mkdir(exist_ok=True)
            if not path.is_file() or path.read_text(encoding="utf-8") != text:
                path.write_text(text, encoding="utf-8")
        else:
            assert path.is_file(), f"missing snapshot {path.name}; regenerate (module doc)"
            assert text == path.read_text(encoding="utf-8"), (
                f"{path.name} differs from the generated text; if the change is intended, "
                "regenerate with FXC_UPDATE_SNAPSHOTS=1 and review the diff")
        ok, diags = glslang.check_glsl(text, stage, target, file=str(path))
        assert ok, [d.format() for d in diags]
        assert not diags, [d.format() for d in diags]  # not even a warning
        if load_target(target).spirv:
            blob, sdiags = glslang.compile_spirv(text, stage, file=str(path))
            assert blob is not None, sdiags
            ok, vdiags = glslang.validate_spirv(blob)
            assert ok, [d.format() for d in vdiags]
    ok, ldiags = glslang.link_program(prog.vertex, prog.fragment, target)
    assert ok, [d.format() for d in ldiags]


def test_no_stale_snapshots() -> None:
    expected = {f"{n}.{t}.{e}" for n in CASES for t in TARGET_NAMES for _s, e in STAGES}
    present = {p.name for p in SNAPSHOTS.iterdir() if p.is_file()}
    stale = present - expected
    if UPDATE:
        for name in stale:
            (SNAPSHOTS / name).unlink()
        return
    assert not stale, f"snapshots no case produces: {sorted(stale)}"


def test_templates_never_name_a_target() -> None:
    """Templates branch on effect features only; spelling comes from the target object."""
    for path in data_dir("templates").glob("*.j2"):
        text = path.read_text(encoding="utf-8")
        for tname in TARGET_NAMES:
            assert not re.search(rf"\b{tname}\b", text), f"{path.name} mentions {tname}"
        assert not re.search(r"\bt\.(name|target|data)\b", text), path.name


def test_same_features_same_text_different_values() -> None:
    a = material("phong", mode="A_ONE", transparent=(1, 0, 0, 0.3))
    b = material("phong", mode="A_ONE", transparent=(0, 1, 0, 0.9), transparency=0.5)
    for t in TARGET_NAMES:
        pa, pb = generate(a, t), generate(b, t)
        assert (pa.vertex, pa.fragment) == (pb.vertex, pb.fragment)
        ua = {u.name: u.value for u in pa.info.uniforms}
        ub = {u.name: u.value for u in pb.info.uniforms}
        assert ua["fx_transparent"] == (1.0, 0.0, 0.0, 0.3)
        assert ub["fx_transparency"] == (0.5,)


# --------------------------------------------------------------------------- identifiers


def test_reserved_words_cover_every_language() -> None:
    r = reserved_identifiers()
    # one keyword only each language has: ES 1.00 `superp`, 3.30 `sampler2DMS`, Vulkan
    # `texture2D` (a type there, a function in ES) and `subpassInput`
    assert {"superp", "sampler2DMS", "texture2D", "subpassInput", "texture", "pow"} <= r


def test_sampler_names_come_from_channels_not_sids() -> None:
    prog = generate(CASES["lambert_reserved_names"], "vulkan")
    names = [s.name for s in prog.info.samplers]
    assert names == ["fx_emission_sampler", "fx_ambient_sampler", "fx_diffuse_sampler"]
    assert [s.sid for s in prog.info.samplers] == ["fx_emission", "a__b-c", "texture2D"]
    for n in names:
        assert f"uniform sampler2D {n};" in prog.fragment
    assert "texture2D;" not in prog.fragment and "a__b" not in prog.fragment


def test_materials_differing_in_sids_and_values_share_one_program() -> None:
    """Exporters give every material its own sampler sid: the text must not depend on it."""
    a = material("phong", extra={"diffuse": texture("diffuse", sampler("samp624")),
                                 "shininess": number("shininess", 7.0)})
    b = material("phong", extra={"diffuse": texture("diffuse", sampler("file9-sampler",
                                                                       img=image("w", "w.png"))),
                                 "shininess": number("shininess", 40.0)})
    for target in TARGET_NAMES:
        pa, pb = generate(a, target), generate(b, target)
        assert (pa.vertex, pa.fragment) == (pb.vertex, pb.fragment), target
        assert pa.info.samplers[0].sid == "samp624" and pb.info.samplers[0].sid == "file9-sampler"
        assert pa.values != pb.values


# --------------------------------------------------------------------------- interface


def test_material_block_layout_is_fixed() -> None:
    prog = generate(material("constant"), "glsl")
    mat = [u for u in prog.info.uniforms if u.block == "FxMaterial"]
    assert [u.name for u in mat] == [
        "fx_emission", "fx_ambient", "fx_diffuse", "fx_specular", "fx_reflective",
        "fx_transparent", "fx_shininess", "fx_reflectivity", "fx_transparency",
        "fx_index_of_refraction"]
    assert [u.offset for u in mat] == [0, 16, 32, 48, 64, 80, 96, 100, 104, 108]
    assert {u.source["channel"] for u in mat} == set(CHANNELS)
    assert std140_offsets([("a", "float", None), ("b", "vec4", 3), ("c", "int", None)]) == \
        ([0, 16, 64], 68)


def test_values_kept_even_where_unused() -> None:
    m = material("lambert", extra={"specular": texture("specular"),
                                   "shininess": number("shininess", 7.0)})
    prog = generate(m, "gles2")
    v = prog.values
    applied = {u.source["channel"]: u.applied for u in prog.info.uniforms if "channel" in u.source}
    assert v["reflective"]["value"] == [0.9, 0.9, 0.9, 1.0] and not applied["reflective"]
    assert v["reflectivity"]["value"] == 0.25 and v["index_of_refraction"]["value"] == 1.5
    assert v["shininess"]["value"] == 7.0 and not applied["shininess"]
    assert applied["diffuse"] and applied["ambient"] and applied["emission"]
    assert v["specular"]["kind"] == "texture" and v["specular"]["image"]["path"]
    # a channel the material does not set is not in its values; the uniform has the default
    uni = {u.name: u for u in prog.info.uniforms}
    assert "transparency" not in v and uni["fx_transparency"].value == (1.0,)
    assert uni["fx_transparency"].default == (1.0,) and uni["fx_reflective"].default == \
        (0.0, 0.0, 0.0, 1.0)
    assert {d.code for d in prog.diagnostics} == {"FXC113"}
    assert not prog.info.samplers  # specular is not part of lambert: nothing sampled


def test_attributes_and_locations() -> None:
    prog = generate(CASES["phong_two_sets_shared_sampler"], "vulkan")
    assert [(a.name, a.location, a.semantic, a.input_set) for a in prog.info.attributes] == [
        ("fx_position", 0, "POSITION", 0), ("fx_normal", 1, "NORMAL", 0),
        ("fx_texcoord0", 2, "TEXCOORD", 0), ("fx_texcoord1", 3, "TEXCOORD", 1)]
    # samplers in channel order (emission, ambient, diffuse, ...), one per distinct sampler
    ambient, shared = prog.info.samplers
    assert ambient.name == "fx_ambient_sampler" and (ambient.set, ambient.binding) == (1, 1)
    assert ambient.sid == "gl_Ambient map"
    assert shared.name == "fx_diffuse_sampler" and shared.channels == ("diffuse", "specular")
    assert shared.texcoord_sets == (0, 1) and (shared.set, shared.binding) == (1, 2)
    assert "layout(location = 3) in vec2 fx_texcoord1;" in prog.vertex
    constant = generate(material("constant"), "glsl")
    assert [a.name for a in constant.info.attributes] == ["fx_position"]


def test_texcoord_set_beyond_attribute_limit() -> None:
    m = material("lambert", extra={"diffuse": texture("diffuse", input_set=7)})
    prog = generate(m, "gles2")  # 8 attributes: 2 + 7 does not fit
    assert [a.location for a in prog.info.attributes] == [0, 1, 2]
    assert "FXC114" in {d.code for d in prog.diagnostics}
    assert [a.location for a in generate(m, "glsl").info.attributes] == [0, 1, 9]


def test_gles2_sampler_state_fallbacks() -> None:
    states = replace(DEFAULT_SAMPLER_STATES, wrap_s="BORDER", wrap_t="MIRROR_ONCE",
                     mipmap_bias=0.5, border_color=(1.0, 0.0, 0.0, 1.0))
    m = material("lambert", extra={"diffuse": texture("diffuse", sampler("s", states=states))})
    gl = generate(m, "glsl")
    assert gl.info.samplers[0].states["GL_TEXTURE_WRAP_S"] == "GL_CLAMP_TO_BORDER"
    assert gl.info.samplers[0].states["GL_TEXTURE_BORDER_COLOR"] == [1.0, 0.0, 0.0, 1.0]
    assert gl.info.samplers[0].states["GL_TEXTURE_LOD_BIAS"] == 0.5
    es = generate(m, "gles2")
    st = es.info.samplers[0].states
    assert st["GL_TEXTURE_WRAP_S"] == "GL_CLAMP_TO_EDGE"
    assert st["GL_TEXTURE_WRAP_T"] == "GL_MIRRORED_REPEAT"
    assert "GL_TEXTURE_LOD_BIAS" not in st
    assert "GL_TEXTURE_WRAP_R" not in st  # not an ES 2.0 enum: GL_INVALID_ENUM if set
    assert gl.info.samplers[0].states["GL_TEXTURE_WRAP_R"] == "GL_REPEAT"
    msgs = [d.message for d in es.diagnostics if d.code == "FXC111"]
    assert len(msgs) == 3 and any("BORDER" in m for m in msgs)
    vk = generate(m, "vulkan")
    vs = vk.info.samplers[0].states
    assert vs["addressModeU"] == "VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_BORDER"
    assert vs["borderColor"] == "VK_BORDER_COLOR_FLOAT_OPAQUE_BLACK"  # nearest fixed colour
    assert {d.code for d in vk.diagnostics} == {"FXC111"}  # custom border + mirror once


def test_filters_and_anisotropy() -> None:
    states = replace(DEFAULT_SAMPLER_STATES, minfilter="ANISOTROPIC", mipfilter="NONE",
                     magfilter="NEAREST", max_anisotropy=8)
    m = material("lambert", extra={"diffuse": texture("diffuse", sampler("s", states=states))})
    gl = generate(m, "glsl")
    st = gl.info.samplers[0].states
    assert st["GL_TEXTURE_MIN_FILTER"] == "GL_LINEAR" and st["GL_TEXTURE_MAG_FILTER"] == \
        "GL_NEAREST"
    assert st["GL_TEXTURE_MAX_ANISOTROPY_EXT"] == 8.0
    assert gl.info.requires == ("GL_EXT_texture_filter_anisotropic",)
    vk = generate(m, "vulkan").info.samplers[0].states
    assert vk["anisotropyEnable"] and vk["maxLod"] == 0.25
    default = generate(material("lambert", textured=True), "glsl").info.samplers[0].states
    assert default["GL_TEXTURE_MIN_FILTER"] == "GL_LINEAR_MIPMAP_LINEAR"


def test_non_2d_sampler_and_float_texture() -> None:
    m = material("phong", extra={
        "diffuse": texture("diffuse", sampler("cube", type_="samplerCUBE")),
        "shininess": texture("shininess", sampler("shine"))})
    prog = generate(m, "glsl")
    codes = [d.code for d in prog.diagnostics]
    assert "FXC112" in codes and "FXC118" in codes
    assert "texture(fx_shininess_sampler, fxv_texcoord0).r" in prog.fragment
    ok, diags = glslang.check_glsl(prog.fragment, "fragment", "glsl")
    assert ok, diags


def test_unknown_mode_falls_back_to_a_one() -> None:
    prog = generate(replace(material("lambert", mode="A_ONE"), transparent_mode="A_HALF"),
                    "glsl")
    assert [d.code for d in prog.diagnostics] == ["FXC115"]
    assert prog.info.states["transparency"]["mode"] == "A_ONE"


def test_no_shading_model_is_an_error_not_a_crash() -> None:
    m = replace(material("constant"), shading=None)
    prog = generate(m, "gles2")
    assert [d.code for d in prog.diagnostics] == ["FXC115"]
    assert "gl_FragColor" in prog.fragment


def test_relocated_texcoord_sets_take_no_fitting_sets_slot() -> None:
    """Set 14 does not fit (2 + 14 >= 16 attributes): it moves to a free location, never to
    the 2 + N of a set that does fit and is handled later (set 0 here)."""
    m = material("lambert", extra={"emission": texture("emission", input_set=14),
                                   "diffuse": texture("diffuse", input_set=0)})
    for tname in TARGET_NAMES:
        prog = generate(m, tname)
        locs = [a.location for a in prog.info.attributes]
        assert len(locs) == len(set(locs)), (tname, [(a.name, a.location)
                                                     for a in prog.attributes])
        assert {a.name: a.location for a in prog.info.attributes}["fx_texcoord0"] == 2


def test_predefined_macros_never_reach_the_text() -> None:
    """GL_KHR_vulkan_glsl defines VULKAN as 100: a sampler sid `VULKAN` must not be a name."""
    m = material("lambert", extra={"diffuse": texture("diffuse", sampler("VULKAN"))})
    prog = generate(m, "vulkan")
    assert "VULKAN" not in prog.fragment and "sampler2D fx_diffuse_sampler;" in prog.fragment
    ok, diags = glslang.check_glsl(prog.fragment, "fragment", "vulkan")
    assert ok, [d.format() for d in diags]


def test_mip_min_level_reaches_every_target() -> None:
    states = replace(DEFAULT_SAMPLER_STATES, mipmap_minlevel=2)
    m = material("lambert", extra={"diffuse": texture("diffuse", sampler("s", states=states))})
    assert generate(m, "glsl").info.samplers[0].states["GL_TEXTURE_MIN_LOD"] == 2.0
    assert generate(m, "vulkan").info.samplers[0].states["minLod"] == 2.0
    es = generate(m, "gles2")
    assert "GL_TEXTURE_MIN_LOD" not in es.info.samplers[0].states
    assert any("mipmap_minlevel" in d.message for d in es.diagnostics if d.code == "FXC111")


# --------------------------------------------------------------------------- variants


def _corpus_materials() -> list:
    from corpus import all_documents, corpus_dir
    from fxc.pipeline import resolve_files

    docs = resolve_files([corpus_dir() / p for p in all_documents()], corpus_dir())
    return [m for d in docs for m in d.materials]


def test_variant_and_binding_are_the_manifests_split_of_the_joined_pass() -> None:
    """The compiler writes `generate_parts`' two halves straight into the manifest; they
    must be exactly what `fxc.manifest.split_pass` makes of the whole program, for every
    profile_COMMON material of the conformance corpus and every target, or a material's
    value would leak into a shared program (or a program's field be lost)."""
    from fxc.generate import generate_parts
    from fxc.manifest import split_pass

    checked = 0
    for mat in _corpus_materials():
        for t in TARGET_NAMES:
            tm = mat.for_target(t)
            if tm.profile != "COMMON":
                continue
            variant, binding = generate_parts(tm, t)
            full = {"sid": None, "stages": {}, **variant.joined(binding).interface_json()}
            program, own = split_pass(full, binding.values)
            assert program == {"sid": None, "stages": {}, **variant.interface_json()}, tm.id
            assert own == binding.pass_json(), tm.id
            checked += 1
    assert checked > 1000


def test_materials_with_the_same_features_share_one_variant_object() -> None:
    """Different values and sampler sids, same features: one ProgramVariant, built once;
    a different feature (a textured channel) is another."""
    from fxc.generate import generate_parts

    a = material("phong", extra={"diffuse": texture("diffuse", sampler("samp1"))},
                 transparent=(1, 0, 0, 1))
    b = material("phong", extra={"diffuse": texture("diffuse", sampler("file9-sampler"))},
                 transparent=(0, 1, 0, 1))
    c = material("phong")
    for t in TARGET_NAMES:
        (va, ba), (vb, bb), (vc, _) = (generate_parts(m, t) for m in (a, b, c))
        assert va is vb and va is not vc
        assert ba.values["diffuse"]["sampler_sid"] == "samp1"
        assert bb.values["diffuse"]["sampler_sid"] == "file9-sampler"
        assert va.joined(bb).info.samplers[0].sid == "file9-sampler"
        assert "samp1" not in repr(va.interface_json()) and "file9" not in repr(vb.interface_json())
