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


def _mesh(gid: str, symbol: str, sets: list[str | None]) -> str:
    """A one-triangle geometry whose primitive for `symbol` has a TEXCOORD input per entry
    of `sets` (the `set` attribute's text; None writes no attribute)."""
    inputs = "".join(
        f'<input semantic="TEXCOORD" source="#{gid}-uv" offset="1"'
        + ("" if s is None else f' set="{s}"') + "/>" for s in sets)
    return f"""
<geometry id="{gid}"><mesh>
  <source id="{gid}-p"><float_array id="{gid}-pa" count="9">0 0 0 1 0 0 0 1 0</float_array>
    <technique_common><accessor source="#{gid}-pa" count="3" stride="3"><param name="X"
    type="float"/><param name="Y" type="float"/><param name="Z" type="float"/></accessor>
    </technique_common></source>
  <source id="{gid}-uv"><float_array id="{gid}-uva" count="6">0 0 1 0 0 1</float_array>
    <technique_common><accessor source="#{gid}-uva" count="3" stride="2"><param name="S"
    type="float"/><param name="T" type="float"/></accessor></technique_common></source>
  <vertices id="{gid}-v"><input semantic="POSITION" source="#{gid}-p"/></vertices>
  <triangles material="{symbol}" count="1"><input semantic="VERTEX" source="#{gid}-v"
    offset="0"/>{inputs}<p>0 0 1 1 2 2</p></triangles>
</mesh></geometry>"""


UNBOUND = f"""
<library_images><image id="img"><init_from>tex/red.png</init_from></image></library_images>
<library_materials>
  <material id="two"><instance_effect url="#fx"/></material>
  <material id="one"><instance_effect url="#fx"/></material>
  <material id="skinned"><instance_effect url="#fx"/></material>
  <material id="loose"><instance_effect url="#fx"/></material>
</library_materials>
<library_effects><effect id="fx"><profile_COMMON>
  <newparam sid="surf"><surface type="2D"><init_from>img</init_from></surface></newparam>
  <newparam sid="samp"><sampler2D><source>surf</source></sampler2D></newparam>
  <technique sid="t"><blinn>
    <emission><texture texture="samp" texcoord="UV"/></emission>
    <diffuse><texture texture="samp" texcoord="TEX1"/></diffuse>
    <specular><texture texture="samp" texcoord="CHANNEL3"/></specular>
  </blinn></technique>
</profile_COMMON></effect></library_effects>
<library_geometries>{_mesh("g01", "a", ["0", "1"])}{_mesh("g2", "b", ["2"])}
  {_mesh("g1", "c", ["0", "1", "3"])}
</library_geometries>
<library_controllers><controller id="ctl"><skin source="#g1"/></controller>
</library_controllers>
<library_visual_scenes><visual_scene id="s">
  <node id="n1"><instance_geometry url="#g01"><bind_material><technique_common>
    <instance_material symbol="a" target="#two"/></technique_common></bind_material>
  </instance_geometry></node>
  <node id="n2"><instance_geometry url="#g2"><bind_material><technique_common>
    <instance_material symbol="b" target="#one"/></technique_common></bind_material>
  </instance_geometry></node>
  <node id="n3"><instance_controller url="#ctl"><bind_material><technique_common>
    <instance_material symbol="c" target="#skinned"/></technique_common></bind_material>
  </instance_controller></node>
</visual_scene></library_visual_scenes>
"""


def test_unbound_texcoord_reads_the_set_its_name_ends_with(tmp_path):
    """collada-fx.md §3: a texcoord name nothing binds reads the set its name ends with
    when the bound geometry has it (the CTS `twoImages` case expects TEX1 → set 1), else
    the geometry's only set, else set 0; FXC035 says which set and why."""
    _png(tmp_path / "tex" / "red.png")
    path = write(tmp_path, UNBOUND)
    doc = resolve(path)
    sets = {mid: {n: ch.input_set for n, ch in by_id(doc, mid).channels.items()}
            for mid in ("two", "one", "skinned", "loose")}
    assert sets["two"] == {"emission": 0, "diffuse": 1, "specular": 0}  # g01 has 0 and 1
    assert sets["one"] == {"emission": 2, "diffuse": 2, "specular": 2}  # g2 has only 2
    assert sets["skinned"] == {"emission": 0, "diffuse": 1, "specular": 3}  # via the skin
    assert sets["loose"] == {"emission": 0, "diffuse": 0, "specular": 0}  # no geometry
    msgs = [d for d in doc.diagnostics if d.code == "FXC035"]
    assert all(d.severity == "warning" for d in msgs)
    line = line_of(path, 'texcoord="TEX1"')
    tex1 = [d.message for d in msgs if d.line == line]
    assert any("set 1 used: the name ends in 1 and geometry 'g01' has set 1" in m
               for m in tex1), tex1
    assert any("set 2 used" in m and "'g2' has no set 1" in m and "only one" in m
               for m in tex1), tex1
    assert any("set 0 used" in m and "no geometry is bound" in m for m in tex1), tex1
    ch3 = [d.message for d in msgs if d.line == line_of(path, 'texcoord="CHANNEL3"')]
    assert any("set 0 used" in m and "'g01' has no set 3 (its sets: 0, 1)" in m
               for m in ch3), ch3


LENIENT_DATA = Path(__file__).parent / "data" / "lenient"


def test_bind_vertex_input_naming_a_set_the_geometry_lacks(tmp_path):
    """Blender binds CHANNEL1 to set 1 on meshes whose one TEXCOORD input has no set: the
    set the geometry has is used (its only one, else set 0), with warning FXC046 naming
    the geometry at the bind_vertex_input's line — a lenient reading (`--strict`)."""
    from fxc.diagnostics import CODES, LENIENT

    path = LENIENT_DATA / "bvi_missing_set.dae"
    doc = resolve(path)
    got = {m.id: m.channels["diffuse"].input_set for m in doc.materials}
    assert got == {"blender": 0, "only-one": 1, "two-sets": 0}
    found = [d for d in doc.diagnostics if d.code == "FXC046"]
    assert [d.severity for d in found] == ["warning"] * 3
    text = path.read_text().splitlines()
    for d, geometry, wrote, used in ((found[0], "plane", 1, 0), (found[1], "strip", 0, 1),
                                     (found[2], "pair", 5, 0)):
        assert f"geometry {geometry!r}" in d.message and f"set {used} used" in d.message, d
        assert f'input_set="{wrote}"' in text[d.line - 1], (d.line, text[d.line - 1])
    assert "FXC046" in CODES and "FXC046" in LENIENT
    assert not [d for d in doc.diagnostics if d.code == "FXC035"]  # CHANNEL1 is bound
    assert not [d for d in doc.diagnostics if d.severity == "error"]


def test_default_and_none_filters_mean_linear_mipmapped():
    """1.4.1's absent filters (NONE) sample as LINEAR_MIPMAP_LINEAR / LINEAR on every
    target (the CTS `singleImage` case must look like `_reference_oneImage`); the written
    word is kept. 1.5's explicit mip filter NONE turns mipmapping off."""
    from dataclasses import replace

    from fxc.model import DEFAULT_SAMPLER_STATES, DEFAULT_SAMPLER_STATES_141
    from fxc.targets import load_target

    s141 = DEFAULT_SAMPLER_STATES_141
    assert (s141.minfilter, s141.magfilter, s141.mipfilter) == ("NONE", "NONE", "NONE")
    assert s141.filters_meant() == ("LINEAR", "LINEAR", "LINEAR")
    assert replace(s141, minfilter="NEAREST").filters_meant() == ("NEAREST", "LINEAR",
                                                                   "LINEAR")
    assert replace(s141, minfilter="LINEAR_MIPMAP_NEAREST").filters_meant()[2] == "NEAREST"
    for target in ("glsl", "gles2"):
        st, _issues = load_target(target).sampler_states(s141)
        assert st["GL_TEXTURE_MIN_FILTER"] == "GL_LINEAR_MIPMAP_LINEAR", target
        assert st["GL_TEXTURE_MAG_FILTER"] == "GL_LINEAR", target
    vk, _issues = load_target("vulkan").sampler_states(s141)
    assert (vk["minFilter"], vk["magFilter"], vk["mipmapMode"], vk["maxLod"]) == (
        "VK_FILTER_LINEAR", "VK_FILTER_LINEAR", "VK_SAMPLER_MIPMAP_MODE_LINEAR",
        "VK_LOD_CLAMP_NONE")
    off = replace(DEFAULT_SAMPLER_STATES, mipfilter="NONE")
    assert off.filters_meant() == ("LINEAR", "LINEAR", None)
    st, _issues = load_target("glsl").sampler_states(off)
    assert st["GL_TEXTURE_MIN_FILTER"] == "GL_LINEAR"
