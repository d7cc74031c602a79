"""The readers: every newparam value form, profiles listed, extras kept, nothing breaks."""

from __future__ import annotations

import json
import zipfile

from docs import collada, write
from fxc.document import Loader
from fxc.inspect_report import inspect_json
from fxc.model import Sampler, Surface, Value
from fxc.pipeline import resolve_files
from fxc.read import read_document

VALUES = """
<library_effects><effect id="fx">
  <newparam sid="b"><bool>true</bool></newparam>
  <newparam sid="b3"><bool3>true false 1</bool3></newparam>
  <newparam sid="i2"><int2>3 -4</int2></newparam>
  <newparam sid="f"><float>0.5</float></newparam>
  <newparam sid="m"><semantic>WORLDVIEWPROJECTION</semantic><modifier>UNIFORM</modifier>
    <annotate name="UIName"><string>World view projection</string></annotate>
    <float4x4>1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1</float4x4></newparam>
  <newparam sid="m23"><float2x3>1 2 3 4 5 6</float2x3></newparam>
  <newparam sid="e"><enum>SRC_ALPHA</enum></newparam>
  <profile_COMMON>
    <newparam sid="surf"><surface type="CUBE"><init_from>img</init_from>
      <format>R8G8B8A8</format></surface></newparam>
    <newparam sid="s1"><sampler1D><source>surf</source></sampler1D></newparam>
    <newparam sid="s3"><sampler3D><source>surf</source><wrap_p>MIRROR</wrap_p></sampler3D>
    </newparam>
    <newparam sid="sc"><samplerCUBE><source>surf</source><border_color>1 0 0 1</border_color>
      <mipmap_maxlevel>4</mipmap_maxlevel><mipmap_bias>-0.5</mipmap_bias></samplerCUBE>
    </newparam>
    <newparam sid="sr"><samplerRECT><source>surf</source></samplerRECT></newparam>
    <newparam sid="sd"><samplerDEPTH><source>surf</source></samplerDEPTH></newparam>
    <technique sid="t"><constant><emission><color>1 1 1 1</color></emission></constant>
    </technique>
  </profile_COMMON>
</effect></library_effects>
"""


def test_every_value_form(tmp_path):
    path = write(tmp_path, VALUES)
    loader = Loader(tmp_path)
    model = read_document(loader.load(path))
    (fx,) = model.effects
    p = {x.sid: x for x in fx.params + fx.profiles[0].params}
    assert p["b"].value == Value("bool", (True,))
    assert p["b3"].value == Value("bool3", (True, False, True))
    assert p["i2"].value == Value("int2", (3, -4))
    assert p["m"].value.type == "float4x4" and len(p["m"].value.data) == 16
    assert (p["m"].semantic, p["m"].modifier) == ("WORLDVIEWPROJECTION", "UNIFORM")
    (ann,) = p["m"].annotations
    assert ann.name == "UIName" and ann.value == Value("string", ("World view projection",))
    assert p["m23"].value == Value("float2x3", (1.0, 2.0, 3.0, 4.0, 5.0, 6.0))
    assert p["e"].value == Value("enum", ("SRC_ALPHA",))
    assert p["surf"].value == Surface("CUBE", "img", "R8G8B8A8", p["surf"].value.origin)
    types = {sid: p[sid].value.type for sid in ("s1", "s3", "sc", "sr", "sd")}
    assert types == {"s1": "sampler1D", "s3": "sampler3D", "sc": "samplerCUBE",
                     "sr": "samplerRECT", "sd": "samplerDEPTH"}
    sc = p["sc"].value
    assert isinstance(sc, Sampler) and sc.states.border_color == (1.0, 0.0, 0.0, 1.0)
    assert (sc.states.mipmap_maxlevel, sc.states.mipmap_bias) == (4, -0.5)
    assert p["s3"].value.states.wrap_p == "MIRROR"
    # scopes are recorded
    assert p["f"].scope == "effect" and p["surf"].scope == "profile"
    assert not loader.diagnostics


def test_bad_numbers_are_diagnostics_not_crashes(tmp_path):
    body = """<library_effects><effect id="fx"><newparam sid="f"><float3>1 x 2</float3>
      </newparam><newparam sid="g"><float>INF</float></newparam>
      <profile_COMMON><technique sid="t"><lambert>
      <diffuse><color>0.1 0.2</color></diffuse></lambert></technique></profile_COMMON>
      </effect></library_effects>"""
    (doc,) = resolve_files([write(tmp_path, body)], tmp_path)
    found = {(d.code, d.severity) for d in doc.diagnostics}
    assert ("FXC020", "error") in found  # "x" is no float, INF no value
    assert ("FXC037", "warning") in found  # two values are no colour
    # the refused text is reported once: not again as an element fxc does not read
    assert [d.line for d in doc.diagnostics if d.code == "FXC020"] == [4, 5]
    assert not any(d.code == "FXC021" for d in doc.diagnostics), \
        [d.format() for d in doc.diagnostics]


def test_non_finite_numbers_are_refused(tmp_path):
    """xs:double spells INF and NaN, and 1e999 overflows to INF: none is a shader value,
    and none may reach the manifest (strict JSON has no Infinity or NaN)."""
    body = """<library_effects><effect id="fx"><profile_COMMON><technique sid="t"><phong>
      <diffuse><color>1e999 0 0 1</color></diffuse>
      <shininess><float>NaN</float></shininess>
      <transparency><float>-INF</float></transparency></phong></technique></profile_COMMON>
      </effect></library_effects>"""
    (doc,) = resolve_files([write(tmp_path, body)], tmp_path)
    bad = [d for d in doc.diagnostics if d.code == "FXC020"]
    assert [(d.severity, d.line) for d in bad] == [("error", 5), ("error", 6), ("error", 7)]
    (mat,) = doc.materials
    values = json.dumps(inspect_json([doc]), allow_nan=False)  # raises on inf/nan
    assert "1e999" in values and "diffuse" not in mat.channels  # dropped: its default holds


PROFILES = """
<library_effects><effect id="fx">
  <extra><technique profile="GOOGLEEARTH"><double_sided>1</double_sided></technique></extra>
  <profile_GLSL>
    <code sid="vs">void main() { gl_Position = vec4(0.0); }</code>
    <technique sid="glsl-t"><pass sid="p0"><depth_test_enable value="true"/>
      <shader stage="VERTEXPROGRAM"><name source="vs">main</name></shader></pass>
      <pass sid="p1"/></technique>
  </profile_GLSL>
  <profile_CG platform="PC-OGL"><technique sid="cg-t"><pass sid="p"/></technique></profile_CG>
  <profile_GLES platform="PS3"><technique sid="gles-t"><pass/></technique></profile_GLES>
  <profile_COMMON>
    <technique sid="common">
      <phong><diffuse><texture texture="s" texcoord="T"><extra><technique profile="MAYA">
        <wrapU>1</wrapU></technique></extra></texture></diffuse></phong>
      <extra>
        <technique profile="FCOLLADA"><bump><texture texture="n" texcoord="T"/></bump></technique>
        <technique profile="MAX3D"><double_sided>0</double_sided><anything><deep/></anything>
        </technique>
      </extra>
    </technique>
    <extra><technique profile="X"><whatever/></technique></extra>
  </profile_COMMON>
</effect></library_effects>
"""


def test_profiles_listed_and_extras_kept(tmp_path):
    (doc,) = resolve_files([write(tmp_path, PROFILES)], tmp_path)
    (fx,) = doc.effects
    assert [p.kind for p in fx.profiles] == ["GLSL", "CG", "GLES", "COMMON"]
    glsl = fx.profiles[0]
    assert [t.sid for t in glsl.techniques] == ["glsl-t"]
    assert [ps.sid for ps in glsl.techniques[0].passes] == ["p0", "p1"]
    (state,) = glsl.techniques[0].passes[0].states
    assert (state.name, state.values) == ("depth_test_enable", {"value": "true"})
    assert glsl.code[0].sid == "vs" and "gl_Position" in glsl.code[0].text
    (shader,) = glsl.techniques[0].passes[0].shaders
    assert (shader.stage, shader.entry, shader.sources[0].ref) == ("VERTEXPROGRAM", "main", "vs")
    (m,) = doc.materials
    assert m.profile == "COMMON" and m.shading == "phong"
    assert m.extras["double_sided"] == {"GOOGLEEARTH": True, "MAX3D": False}
    assert m.extras["bump"]["FCOLLADA"]["texture"] == "n"
    listed = inspect_json([doc])["documents"][0]["effects"][0]
    assert [p["profile"] for p in listed["profiles"]] == ["GLSL", "CG", "GLES", "COMMON"]
    assert listed["profiles"][0]["techniques"][0]["passes"][0]["states"] == ["depth_test_enable"]
    assert not [d for d in doc.diagnostics if d.severity == "error"]


def test_zae_archive_images_resolve_inside(tmp_path):
    body = """<library_images><image id="i"><init_from>tex/a.png</init_from></image>
      </library_images>"""
    zae = tmp_path / "model.zae"
    with zipfile.ZipFile(zae, "w") as z:
        z.writestr("manifest.xml", "<dae_root>./scene/doc.dae</dae_root>")
        z.writestr("scene/doc.dae", collada(body))
        z.writestr("scene/tex/a.png", b"\x89PNG")
    (doc,) = resolve_files([zae], tmp_path)
    assert doc.source == "model.zae/scene/doc.dae"
    assert doc.images[0].to_json() == {"id": "i", "path": "model.zae/scene/tex/a.png",
                                       "exists": True}
    json.dumps(inspect_json([doc]))


def test_hostile_documents_refused_through_the_pipeline(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOPSECRET")
    xxe = tmp_path / "xxe.dae"
    xxe.write_text(f'<?xml version="1.0"?><!DOCTYPE COLLADA [<!ENTITY x SYSTEM '
                   f'"file://{secret}">]><COLLADA xmlns="http://www.collada.org/2005/11/'
                   'COLLADASchema" version="1.4.1"><asset><contributor><author>&x;</author>'
                   "</contributor></asset></COLLADA>")
    lol = tmp_path / "lol.dae"
    lol.write_text('<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY a "aaaaaaaaaa">'
                   '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
                   '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">]><COLLADA>&c;</COLLADA>')
    docs = resolve_files([xxe, lol, write(tmp_path, "")], tmp_path)
    for d in docs[:2]:
        assert [x.code for x in d.diagnostics] == ["FXC002"]
        assert d.diagnostics[0].severity == "error"
    assert "TOPSECRET" not in json.dumps(inspect_json(docs))
    assert docs[2].collada_version == "1.4.1"  # the batch went on


def _rendermonkey(version: str):
    from corpus import corpus_dir

    path = corpus_dir() / "glsl" / f"rendermonkey-{version}" / "glsl_example.dae"
    loader = Loader(corpus_dir())
    return read_document(loader.load(path)), loader.diagnostics


def test_rendermonkey_141_glsl_structure():
    model, diags = _rendermonkey("1.4.1")
    (fx,) = model.effects
    (glsl,) = [p for p in fx.profiles if p.kind == "GLSL"]
    assert [c.sid for c in glsl.code] == ["Vertex_Program_E0_P0_VP", "Fragment_Program_E0_P0_FP"]
    (tech,) = glsl.techniques
    (ps,) = tech.passes
    vs, fs = ps.shaders
    assert (vs.stage, vs.entry, vs.compiler_target) == ("VERTEXPROGRAM", "main", "110")
    assert [s.ref for s in vs.sources] == ["Vertex_Program_E0_P0_VP"]
    assert [b.symbol for b in vs.bindings] == ["fvEyePosition", "fvLightPosition"]
    assert [(b.symbol, b.param) for b in fs.bindings][-1] == ("bumpMap", "bumpMap_Sampler")
    # the code text's first line maps back to the <code> element's line
    code = glsl.code[0]
    assert code.text_start().line == code.origin.line
    assert not [d for d in diags if d.severity == "error"]


def test_rendermonkey_15_program_structure():
    model, _ = _rendermonkey("1.5.0")
    (fx,) = model.effects
    (glsl,) = [p for p in fx.profiles if p.kind == "GLSL"]
    (ps,) = glsl.techniques[0].passes
    assert [s.stage for s in ps.shaders] == ["VERTEX", "FRAGMENT"]
    assert [s.sources[0].kind for s in ps.shaders] == ["import", "import"]
    assert len(ps.bindings) == 8 and ps.bindings[0].param == "fSpecularPower_E0_P0"


GLES2 = """
<library_effects><effect id="fx"><profile_GLES2 language="GLSLES" platforms="PC">
  <include sid="lib" url="shaders/lib.glsl"/>
  <include sid="gone" url="shaders/missing.glsl"/>
  <newparam sid="tint"><float4>1 0 0 1</float4></newparam>
  <technique sid="t"><pass sid="p">
    <states><blend_enable value="true"/>
      <blend_func><src value="SRC_ALPHA"/><dest value="ONE_MINUS_SRC_ALPHA"/></blend_func>
      <depth_mask param="dm"/></states>
    <program>
      <shader stage="VERTEX"><sources entry="main"><import ref="lib"/><inline>
void main() { gl_Position = vec4(0.0); }</inline></sources></shader>
      <shader stage="FRAGMENT"><sources entry="main"><inline>uniform lowp vec4 u_tint;
void main() { gl_FragColor = u_tint; }</inline></sources></shader>
      <bind_attribute symbol="a_pos"><semantic>POSITION</semantic></bind_attribute>
      <bind_uniform symbol="u_tint"><param ref="tint"/></bind_uniform>
      <bind_uniform symbol="u_k"><float>2</float></bind_uniform>
    </program>
    <evaluate><color_clear index="0">0 0 0 1</color_clear></evaluate>
  </pass></technique>
</profile_GLES2></effect></library_effects>
"""


def test_gles2_15_full_reading(tmp_path):
    (tmp_path / "shaders").mkdir()
    (tmp_path / "shaders" / "lib.glsl").write_text("attribute vec4 a_pos;\n")
    path = write(tmp_path, GLES2, "1.5.0")
    loader = Loader(tmp_path)
    model = read_document(loader.load(path))
    (prof,) = model.effects[0].profiles
    assert (prof.kind, prof.language, prof.platform) == ("GLES2", "GLSLES", "PC")
    lib, gone = prof.code
    assert lib.text == "attribute vec4 a_pos;\n" and lib.text_start().file == "shaders/lib.glsl"
    assert not gone.exists
    assert [d.code for d in loader.diagnostics] == ["FXC024"]
    (ps,) = prof.techniques[0].passes
    names = [s.name for s in ps.states]
    assert names == ["blend_enable", "blend_func", "depth_mask"]
    assert ps.states[1].values == {"src": "SRC_ALPHA", "dest": "ONE_MINUS_SRC_ALPHA"}
    assert ps.states[2].params == {"value": "dm"}
    vs, fs = ps.shaders
    assert [s.kind for s in vs.sources] == ["import", "inline"]
    assert vs.sources[1].text.strip().startswith("void main()")
    assert ps.attributes[0].symbol == "a_pos" and ps.attributes[0].semantic == "POSITION"
    assert [(b.symbol, b.param) for b in ps.bindings][0] == ("u_tint", "tint")
    assert ps.bindings[1].value == Value("float", (2.0,))
    assert ps.evaluate["color_clear"][0]["index"] == "0"


def test_arrays_sampler_annotations_and_comments_in_code(tmp_path):
    """`inspect --json` crashed (exit 3) on a newparam <array> and on a sampler annotation;
    an XML comment inside <code> cut the shader text short."""
    body = """<library_effects><effect id="fx"><profile_GLSL>
  <code sid="x">uniform vec4 c;
<!-- exporter note
     over two lines -->
void main() { gl_FragColor = c; }</code>
  <newparam sid="arr"><array length="2"><float>1</float><float>2</float></array></newparam>
  <newparam sid="s">
    <annotate name="preview"><string>a</string></annotate>
    <annotate name="preview"><string>b</string></annotate>
    <float>1</float></newparam>
  <technique sid="t"><pass sid="p"/></technique>
</profile_GLSL></effect></library_effects>
<library_materials><material id="m"><instance_effect url="#fx"/></material></library_materials>"""
    (doc,) = resolve_files([write(tmp_path, body, "1.5.0")], tmp_path)
    data = json.loads(json.dumps(inspect_json([doc])))
    params = data["documents"][0]["materials"][0]["params"]
    assert params["s"]["annotations"]["preview"] == [
        {"type": "string", "value": ["a"]}, {"type": "string", "value": ["b"]}]
    arr = """<library_effects><effect id="fx"><profile_COMMON>
  <newparam sid="a"><array length="2"><float>1</float><float>2</float></array></newparam>
  <newparam sid="b"><annotate name="s"><sampler2D><source>x</source></sampler2D></annotate>
    <float>1</float></newparam>
  <technique sid="t"><constant/></technique></profile_COMMON></effect></library_effects>
<library_materials><material id="m"><instance_effect url="#fx"/></material></library_materials>"""
    (doc,) = resolve_files([write(tmp_path, arr, name="arr.dae")], tmp_path)
    params = json.loads(json.dumps(inspect_json([doc])))["documents"][0]["materials"][0][
        "params"]
    assert params["a"]["value"] == {"type": "array", "value": [
        {"type": "float", "value": [1.0]}, {"type": "float", "value": [2.0]}]}
    assert params["b"]["annotations"]["s"] == {"type": "sampler2D", "source": "x",
                                               "image_url": None}
    loader = Loader(tmp_path)
    (profile,) = read_document(loader.load(tmp_path / "doc.dae")).effects[0].profiles
    code = profile.code[0].text
    assert code.endswith("void main() { gl_FragColor = c; }")
    assert code.count("\n") == 3  # the comment's lines kept: the shader's lines are the .dae's


def test_planar_surfaces_strict_numbers_and_missing_urls(tmp_path):
    """1.4.1 <init_planar><all ref="img"/> names the image; numbers follow xs:double
    (Python's float() also takes '1_0' and Arabic digits); <instance_effect> without url
    is an error, not a silent 'effect not found'."""
    body = """<library_images><image id="img"><init_from>t.png</init_from></image></library_images>
<library_effects><effect id="fx"><profile_COMMON>
  <newparam sid="surf"><surface type="2D"><init_planar><all ref="img"/></init_planar></surface>
  </newparam>
  <newparam sid="samp"><sampler2D><source>surf</source></sampler2D></newparam>
  <technique sid="t"><lambert>
    <emission><color>1_0 \u0661 0 1</color></emission>
    <diffuse><texture texture="samp" texcoord="UV"/></diffuse></lambert></technique>
</profile_COMMON></effect></library_effects>
<library_materials><material id="m"><instance_effect url="#fx"/></material>
<material id="n"><instance_effect/></material></library_materials>"""
    (doc,) = resolve_files([write(tmp_path, body)], tmp_path)
    m = doc.materials[0]
    assert m.channels["diffuse"].texture.image.id == "img"
    assert "emission" not in m.channels
    found = [(d.code, d.line) for d in doc.diagnostics if d.severity == "error"]
    assert found == [("FXC020", 10), ("FXC040", 14)], found  # collada() adds 3 lines


def test_image_uri_context(tmp_path):
    """xml:base on <init_from> counts; '#frag' names no file (it was the document itself)."""
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "t.png").write_bytes(b"not read here, only found")
    body = """<library_images>
  <image id="a"><init_from xml:base="sub/"><ref>t.png</ref></init_from></image>
  <image id="b"><init_from><ref>#frag</ref></init_from></image>
</library_images>"""
    (doc,) = resolve_files([write(tmp_path, body, "1.5.0")], tmp_path)
    images = {i.id: i for i in doc.images}
    assert (images["a"].path, images["a"].exists) == ("sub/t.png", True)
    assert images["b"].exists is False
    assert any(d.code == "FXC033" and "names no file" in d.message for d in doc.diagnostics)
