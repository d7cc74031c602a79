"""Resolution rules of collada-fx.md §3 on small documents written for each rule."""

from __future__ import annotations

from pathlib import Path

from PIL import Image

from docs import write
from fxc.pipeline import resolve_files


def resolve(path: Path):
    (doc,) = resolve_files([path], path.parent)
    return doc


def codes(doc) -> list[str]:
    return [d.code for d in doc.diagnostics]


def line_of(path: Path, text: str) -> int:
    """The 1-based line of the first occurrence of `text` in the file."""
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if text in line:
            return n
    raise AssertionError(f"{text!r} not in {path}")


def by_id(doc, mid):
    return next(m for m in doc.materials if m.id == mid)


SCOPES = """
<library_materials>
  <material id="m1"><instance_effect url="#fx"/></material>
  <material id="m2"><instance_effect url="#fx">
    <setparam ref="c"><float4>0 0 1 1</float4></setparam>
  </instance_effect></material>
</library_materials>
<library_effects><effect id="fx">
  <newparam sid="c"><float4>1 0 0 1</float4></newparam>
  <newparam sid="s"><float>7</float></newparam>
  <profile_COMMON>
    <newparam sid="c"><float4>0 1 0 1</float4></newparam>
    <technique sid="t">
      <phong>
        <diffuse><param ref="c"/></diffuse>
        <shininess><param ref="s"/></shininess>
      </phong>
    </technique>
  </profile_COMMON>
</effect></library_effects>
"""


def test_nearest_scope_wins_and_setparam_is_per_material(tmp_path):
    path = write(tmp_path, SCOPES)
    doc = resolve(path)
    m1, m2 = by_id(doc, "m1"), by_id(doc, "m2")
    assert m1.channels["diffuse"].value == (0.0, 1.0, 0.0, 1.0)  # profile's, not effect's
    assert m1.channels["shininess"].value == (7.0,)  # from the effect scope
    assert m2.channels["diffuse"].value == (0.0, 0.0, 1.0, 1.0)  # the material's setparam
    # the value remembers the declaration that won: m2's from the setparam line
    assert m2.channels["diffuse"].origin.line == line_of(path, '<setparam ref="c">')
    assert m1.channels["diffuse"].origin.line == line_of(path, "<float4>0 1 0 1")
    assert m2.channels["diffuse"].param == "c"


MULTI_PROFILE = """
<library_effects><effect id="fx">
  <profile_GLES><newparam sid="p"><float>0.5</float></newparam>
    <technique sid="gles"><pass/></technique></profile_GLES>
  <profile_COMMON><newparam sid="p"><float4>0 0 0.5 1</float4></newparam>
    <technique sid="common"><lambert><diffuse><param ref="p"/></diffuse></lambert></technique>
  </profile_COMMON>
  <profile_CG><newparam sid="p"><float>0.25</float></newparam>
    <technique sid="cg"><pass/></technique></profile_CG>
</effect></library_effects>
"""


def test_other_profiles_never_shadow_common(tmp_path):
    doc = resolve(write(tmp_path, MULTI_PROFILE))
    (m,) = doc.materials
    assert m.id is None and m.effect == "fx"  # an effect no material uses is still listed
    assert m.profile == "COMMON"
    assert m.channels["diffuse"].value == (0.0, 0.0, 0.5, 1.0)
    assert "portable fallback" in m.technique_reason


HINT = """
<library_materials>
  <material id="a"><instance_effect url="#fx">
    <technique_hint platform="PC-OGL" profile="GLSL" ref="second"/></instance_effect></material>
  <material id="b"><instance_effect url="#fx"/></material>
  <material id="c"><instance_effect url="#fx">
    <technique_hint ref="nope"/></instance_effect></material>
</library_materials>
<library_effects><effect id="fx">
  <profile_GLSL>
    <technique sid="first"><pass sid="p"/></technique>
    <technique sid="second"><pass sid="p"/></technique>
  </profile_GLSL>
  <profile_COMMON><technique sid="common"><constant/></technique></profile_COMMON>
</effect></library_effects>
"""


def test_technique_hint(tmp_path):
    doc = resolve(write(tmp_path, HINT))
    a, b, c = doc.materials
    assert (a.profile, a.technique) == ("GLSL", "second")
    assert "technique_hint" in a.technique_reason
    assert (b.profile, b.technique) == ("COMMON", "common")
    assert (c.profile, c.technique) == ("COMMON", "common")
    assert "FXC042" in codes(doc)


def _png(path: Path, color=(255, 0, 0, 255)) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.new("RGBA", (4, 4), color).save(path)


CHAIN_141 = """
<library_images><image id="img"><init_from>tex/red.png</init_from></image></library_images>
<library_materials><material id="m"><instance_effect url="#fx"/></material></library_materials>
<library_effects><effect id="fx"><profile_COMMON>
  <newparam sid="surf"><surface type="2D"><init_from>img</init_from></surface></newparam>
  <newparam sid="samp"><sampler2D><source>surf</source><wrap_s>CLAMP</wrap_s>
    <minfilter>LINEAR_MIPMAP_LINEAR</minfilter></sampler2D></newparam>
  <technique sid="t"><lambert><diffuse><texture texture="samp" texcoord="UV0"/></diffuse>
  </lambert></technique>
</profile_COMMON></effect></library_effects>
<library_visual_scenes><visual_scene id="s"><node id="n">
  <instance_geometry url="#g"><bind_material><technique_common>
    <instance_material symbol="x" target="#m">
      <bind_vertex_input semantic="UV0" input_semantic="TEXCOORD" input_set="1"/>
    </instance_material></technique_common></bind_material></instance_geometry>
</node></visual_scene></library_visual_scenes>
"""


def test_141_surface_sampler_image_chain(tmp_path):
    _png(tmp_path / "tex" / "red.png")
    doc = resolve(write(tmp_path, CHAIN_141))
    ch = doc.materials[0].channels["diffuse"]
    assert ch.kind == "texture"
    assert ch.texture.image.id == "img" and ch.texture.image.exists
    assert ch.texture.image.path == "tex/red.png"
    s = ch.texture.states
    assert (s.wrap_s, s.wrap_t, s.minfilter, s.magfilter) == ("CLAMP", "WRAP",
                                                              "LINEAR_MIPMAP_LINEAR", "NONE")
    assert ch.input_set == 1 and ch.texcoord == "UV0"
    assert not [c for c in codes(doc) if c.startswith("FXC03")]


CHAIN_15 = """
<library_images><image id="img"><init_from><ref>tex/red.png</ref></init_from></image>
</library_images>
<library_materials><material id="m"><instance_effect url="#fx"/></material></library_materials>
<library_effects><effect id="fx"><profile_COMMON>
  <newparam sid="samp"><sampler2D><instance_image url="#img"/><wrap_t>MIRROR</wrap_t>
  </sampler2D></newparam>
  <technique sid="t"><blinn><emission><texture texture="samp" texcoord="UV0"/></emission>
  </blinn></technique>
</profile_COMMON></effect></library_effects>
"""


def test_15_instance_image_chain_and_defaults(tmp_path):
    _png(tmp_path / "tex" / "red.png")
    doc = resolve(write(tmp_path, CHAIN_15, "1.5.0"))
    assert doc.collada_version == "1.5.0"
    ch = doc.materials[0].channels["emission"]
    assert ch.texture.image.id == "img" and ch.texture.image.exists
    s = ch.texture.states
    assert (s.wrap_s, s.wrap_t, s.minfilter, s.mipfilter) == ("WRAP", "MIRROR", "LINEAR",
                                                              "LINEAR")
    # no instance binds UV0: set 0 and a warning
    assert ch.input_set == 0 and "FXC035" in codes(doc)


LENIENT = """
<library_images><image id="img"><init_from>missing.png</init_from></image></library_images>
<library_materials><material id="m"><instance_effect url="#fx"/></material></library_materials>
<library_effects><effect id="fx"><profile_COMMON><technique sid="t"><phong>
  <diffuse><texture texture="img" texcoord="T"/></diffuse>
  <specular><texture texture="ghost" texcoord="T"/></specular>
  <ambient><color>0.1 0.2 0.3</color></ambient>
  <transparent><color>0 0 0 0.5</color></transparent>
</phong></technique></profile_COMMON></effect></library_effects>
"""


def test_exporter_mistakes_are_warnings(tmp_path):
    doc = resolve(write(tmp_path, LENIENT))
    m = doc.materials[0]
    found = codes(doc)
    for code in ("FXC031", "FXC032", "FXC033", "FXC034"):
        assert code in found, (code, found)
    assert not [d for d in doc.diagnostics if d.severity == "error"]
    assert m.channels["diffuse"].texture.image.id == "img"
    assert not m.channels["diffuse"].texture.image.exists
    assert m.channels["specular"].texture.image is None
    assert m.channels["ambient"].value == (0.1, 0.2, 0.3, 1.0)  # float3 → float4
    assert m.transparent_mode == "A_ONE"
    assert doc.images[0].to_json() == {"id": "img", "path": "missing.png", "exists": False}


def test_unresolved_param_is_an_error_with_a_line(tmp_path):
    body = """<library_effects><effect id="fx"><profile_COMMON><technique sid="t">
      <lambert><diffuse><param ref="nowhere"/></diffuse></lambert>
    </technique></profile_COMMON></effect></library_effects>"""
    path = write(tmp_path, body)
    doc = resolve(path)
    (err,) = [d for d in doc.diagnostics if d.severity == "error"]
    assert err.code == "FXC030" and err.file == "doc.dae"
    assert err.line == line_of(path, '<param ref="nowhere"/>')
    assert "diffuse" not in doc.materials[0].channels


def test_opaque_modes_by_version(tmp_path):
    body = """<library_effects><effect id="fx"><profile_COMMON><technique sid="t">
      <constant><transparent opaque="RGB_ONE"><color>1 0.5 0 1</color></transparent>
      <transparency><float>0.5</float></transparency></constant>
    </technique></profile_COMMON></effect></library_effects>"""
    d15 = resolve(write(tmp_path, body, "1.5.0", "a.dae"))
    d14 = resolve(write(tmp_path, body, "1.4.1", "b.dae"))
    assert d15.materials[0].transparent_mode == "RGB_ONE" and "FXC044" not in codes(d15)
    assert d14.materials[0].transparent_mode == "RGB_ONE" and "FXC044" in codes(d14)
    assert d15.materials[0].channels["transparency"].value == (0.5,)


def test_embedded_hex_image(tmp_path):
    body = """<library_images><image id="h"><init_from><hex format="PNG">89504E47</hex>
      </init_from></image></library_images>"""
    doc = resolve(write(tmp_path, body, "1.5.0"))
    (img,) = doc.images
    assert img.embedded and img.exists and img.path is None


def test_short_colours_are_opaque_and_mip_min_level_is_kept(tmp_path):
    """A one-value colour is a grey and a short one is padded black, alpha 1 either way
    (padding (v, 0, 0, 0) made the material invisible); 1.5's <mip_min_level> is read."""
    path = write(tmp_path, """
<library_images><image id="img"><init_from><ref>t.png</ref></init_from></image></library_images>
<library_effects><effect id="fx"><profile_COMMON>
  <newparam sid="f"><float>0.5</float></newparam>
  <newparam sid="s"><sampler2D><instance_image url="#img"/><mip_min_level>3</mip_min_level>
  </sampler2D></newparam>
  <technique sid="t"><lambert>
    <emission><color>0.2 0.4</color></emission>
    <ambient><texture texture="s" texcoord="UV"/></ambient>
    <diffuse><param ref="f"/></diffuse>
  </lambert></technique></profile_COMMON></effect></library_effects>
<library_materials><material id="m"><instance_effect url="#fx"/></material></library_materials>""",
                 "1.5.0")
    (doc,) = resolve_files([path], tmp_path)
    (m,) = doc.materials
    assert m.channels["diffuse"].value == (0.5, 0.5, 0.5, 1.0)
    assert m.channels["emission"].value == (0.2, 0.4, 0.0, 1.0)
    assert m.channels["ambient"].texture.states.mipmap_minlevel == 3


def test_scope_order_unreadable_setparams_and_duplicate_effects(tmp_path):
    """A technique's setparam retargets what is declared out to it, so a pass's own newparam
    still shadows it; an unreadable setparam keeps the declaration; of two effects with one
    id the first is used, as FXC012 says."""
    path = write(tmp_path, """
<library_effects>
 <effect id="fx"><profile_GLSL>
  <newparam sid="c"><float4>1 1 1 1</float4></newparam>
  <technique sid="t">
   <setparam ref="c"><float4>0 1 0 1</float4></setparam>
   <pass sid="p"><newparam sid="c"><float4>0 0 1 1</float4></newparam></pass>
   <pass sid="q"/>
  </technique></profile_GLSL></effect>
 <effect id="fx2"><profile_COMMON>
  <newparam sid="d"><float4>0.1 0.2 0.3 1</float4></newparam>
  <technique sid="t"><lambert><diffuse><param ref="d"/></diffuse></lambert></technique>
 </profile_COMMON></effect>
 <effect id="fx2"><profile_COMMON><technique sid="second"><constant/></technique>
 </profile_COMMON></effect>
</library_effects>
<library_materials>
 <material id="m"><instance_effect url="#fx"/></material>
 <material id="m2"><instance_effect url="#fx2">
  <setparam ref="d"><float4>0 1 x 1</float4></setparam></instance_effect></material>
</library_materials>""")
    doc = resolve(path)
    program = by_id(doc, "m").for_target("glsl").program
    (p, q) = program.passes
    assert p.params["c"].value.data == (0.0, 0.0, 1.0, 1.0)  # the pass's own
    assert q.params["c"].value.data == (0.0, 1.0, 0.0, 1.0)  # the technique's setparam
    m2 = by_id(doc, "m2")
    assert m2.technique == "t" and m2.channels["diffuse"].value == (0.1, 0.2, 0.3, 1.0)
    assert "FXC020" in codes(doc)


def test_effects_of_other_documents(tmp_path):
    """`sub/fx.dae#fx` resolves its image ids in sub/fx.dae (not in the referencing
    document), honours the xml:base in force, and a URL naming no effect is FXC040."""
    (tmp_path / "sub").mkdir()
    write(tmp_path / "sub", """
<library_images><image id="img"><init_from><ref>red.png</ref></init_from></image></library_images>
<library_effects><effect id="fx"><profile_COMMON>
  <newparam sid="s"><sampler2D><instance_image url="#img"/></sampler2D></newparam>
  <technique sid="t"><lambert><diffuse><texture texture="s" texcoord="UV"/></diffuse></lambert>
  </technique></profile_COMMON></effect></library_effects>""", "1.5.0", name="fx.dae")
    main = write(tmp_path, """
<library_images><image id="img"><init_from><ref>blue.png</ref></init_from></image></library_images>
<library_materials>
  <material id="m"><instance_effect url="sub/fx.dae#fx"/></material>
  <material id="nofx"><instance_effect url="sub/fx.dae#img"/></material>
</library_materials>
<library_materials xml:base="sub/">
  <material id="m2"><instance_effect url="fx.dae#fx"/></material>
</library_materials>""", "1.5.0", name="main.dae")
    doc = resolve(main)
    for mid in ("m", "m2"):
        assert by_id(doc, mid).channels["diffuse"].texture.image.path == "sub/red.png", mid
    assert by_id(doc, "nofx").profile is None
    assert any(d.code == "FXC040" and "<image>" in d.message for d in doc.diagnostics)
