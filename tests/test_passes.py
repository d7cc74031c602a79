"""Both back ends build one pass shape (`fxc.passes`).

The profile_COMMON generator and the hand-written profile_GLSL path used to build the
"same" manifest pass twice, one from dataclasses and one from dicts, and the copies drifted
(FXC111 named a sampler by its sid in one, by its GLSL name in the other; the FxTransforms
uniforms had their keys in another order). These tests compile one document holding one
effect of each kind, with the same sampler (sid, image, states), and hold the two passes
to each other: the same types, the same keys where they share fields (and only the
documented extras beside), the same messages for the same unsupported sampler state.
"""

from __future__ import annotations

import dataclasses

import pytest

from docs import write
from fxc import passes
from fxc.compile import compile_materials
from fxc.generate import SamplerInfo as GeneratedSamplerInfo
from fxc.generate import UniformInfo as GeneratedUniformInfo
from fxc.generate import generate_parts
from fxc.interface import TRANSFORMS
from fxc.manifest import expand
from fxc.pipeline import resolve_files

TARGETS = ["glsl", "vulkan"]  # profile_GLSL is not compiled for gles2 (FXC315)

# One sampler, `tex`, for both effects: wrap_t MIRROR_ONCE is not on glsl or vulkan
# (FXC111), max_anisotropy 8 needs an extension / device feature there (FXC121).
SAMPLER = """
      <newparam sid="tex">
        <sampler2D>
          <instance_image url="#checker"/>
          <wrap_s>BORDER</wrap_s>
          <wrap_t>MIRROR_ONCE</wrap_t>
          <max_anisotropy>8</max_anisotropy>
        </sampler2D>
      </newparam>"""

DOCUMENT = f"""
<library_images>
  <image id="checker"><init_from><ref>checker.png</ref></init_from></image>
</library_images>
<library_effects>
  <effect id="fx_common">
    <profile_COMMON>{SAMPLER}
      <technique sid="t">
        <lambert><diffuse><texture texture="tex" texcoord="UV0"/></diffuse></lambert>
      </technique>
    </profile_COMMON>
  </effect>
  <effect id="fx_hand">
    <profile_GLSL>
      <code sid="vs">
varying vec2 v_uv;
void main() {{ v_uv = gl_MultiTexCoord0.xy; gl_Position = ftransform(); }}
</code>
      <code sid="fs">
uniform sampler2D u_tex;
uniform vec4 u_tint;
varying vec2 v_uv;
void main() {{ gl_FragColor = texture2D(u_tex, v_uv) * u_tint; }}
</code>{SAMPLER}
      <newparam sid="tint"><float4>1 0.5 0.25 1</float4></newparam>
      <technique sid="t">
        <pass sid="p">
          <program>
            <shader stage="VERTEX"><sources><import ref="vs"/></sources></shader>
            <shader stage="FRAGMENT"><sources><import ref="fs"/></sources></shader>
            <bind_uniform symbol="u_tex"><param ref="tex"/></bind_uniform>
            <bind_uniform symbol="u_tint"><param ref="tint"/></bind_uniform>
          </program>
        </pass>
      </technique>
    </profile_GLSL>
  </effect>
</library_effects>
<library_materials>
  <material id="m_common"><instance_effect url="#fx_common"/></material>
  <material id="m_hand"><instance_effect url="#fx_hand"/></material>
</library_materials>"""

COMMON, HAND = 0, 1  # the materials' indices in the document


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    """(the document's path, resolved document, expanded manifest, diagnostics by
    (document, material, target), the typed passes the compile turned into JSON)."""
    tmp = tmp_path_factory.mktemp("passes")
    path = write(tmp, DOCUMENT, "1.5.0")
    (doc,) = resolve_files([path], tmp)
    items = [(doc.source, doc.collada_version, list(doc.materials), list(doc.diagnostics))]
    owners: dict = {}
    typed: list[passes.PassInfo] = []
    real = passes.PassInfo.to_json

    def spy(self: passes.PassInfo) -> dict:
        typed.append(self)
        return real(self)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(passes.PassInfo, "to_json", spy)
        manifest, diags = compile_materials(items, tmp / "out", TARGETS, owners)
    assert [d.format() for d in diags if d.severity == "error"] == []
    return path, doc, expand(manifest), owners, typed


def _pass(manifest: dict, index: int, target: str) -> dict:
    material = manifest["documents"][0]["materials"][index]
    (p,) = material["targets"][target]["passes"]
    return p


def test_the_generators_names_are_the_shared_types() -> None:
    """fxc.generate's UniformInfo, SamplerInfo... are fxc.passes', not copies."""
    assert GeneratedUniformInfo is passes.UniformInfo
    assert GeneratedSamplerInfo is passes.SamplerInfo


def test_both_back_ends_build_fxc_passes_types(compiled) -> None:
    _path, doc, manifest, _owners, typed = compiled
    variant, _binding = generate_parts(doc.materials[COMMON].for_target("vulkan"), "vulkan")
    generated = variant.info
    hand = [p for p in typed if p.hand_written is not None]
    assert hand, "the hand-written path wrote no fxc.passes.PassInfo"
    for info in (generated, *hand):
        assert isinstance(info, passes.PassInfo)
        for kind, items in (("uniforms", info.uniforms), ("blocks", info.blocks),
                            ("samplers", info.samplers), ("attributes", info.attributes),
                            ("outputs", info.outputs)):
            want = {"uniforms": passes.UniformInfo, "blocks": passes.BlockInfo,
                    "samplers": passes.SamplerInfo, "attributes": passes.AttributeInfo,
                    "outputs": passes.OutputInfo}[kind]
            assert items and all(type(x) is want for x in items), kind
    # what the manifest has of the hand-written pass is that type's JSON, nothing else
    written = {p.stages["vertex"].source: p.to_json() for p in hand}
    for target in TARGETS:
        entry = _pass(manifest, HAND, target)
        assert entry == written[entry["stages"]["vertex"]["source"]]


def _shared(a: dict, b: dict) -> list[str]:
    """a's keys that b has too, in a's order."""
    return [k for k in a if k in b]


HAND_WRITTEN_PASS_KEYS = {f.name for f in dataclasses.fields(passes.HandWritten)}


@pytest.mark.parametrize("target", TARGETS)
def test_a_generated_and_a_hand_written_pass_have_one_shape(compiled, target) -> None:
    _path, _doc, manifest, _owners, _typed = compiled
    gen, hand = _pass(manifest, COMMON, target), _pass(manifest, HAND, target)
    # the pass: the profile_COMMON keys, plus the hand-written extras only
    assert set(hand) - set(gen) == HAND_WRITTEN_PASS_KEYS
    assert set(gen) <= set(hand)
    # a sampler: the same program and material fields, plus each back end's own
    (gs,), (hs,) = gen["samplers"], hand["samplers"]
    assert set(gs) - {"channels", "texcoord_sets"} == \
        set(hs) - {"symbol", "param", "stages", "active", "source"}
    assert _shared(gs, hs) == _shared(hs, gs)
    assert (gs["sid"], gs["image"], gs["collada_states"], gs["states"]) == \
        (hs["sid"], hs["image"], hs["collada_states"], hs["states"])
    # the engine's FxTransforms (ftransform() needs it): the same members, the same keys
    # in the same order, the same block
    names = [m.name for m in TRANSFORMS.members]
    g_tr = [u for u in gen["uniforms"] if u["name"] in names]
    h_tr = [u for u in hand["uniforms"] if u["name"] in names]
    assert [u["name"] for u in g_tr] == [u["name"] for u in h_tr] == names
    for g, h in zip(g_tr, h_tr):
        assert list(g) == list(h), g["name"]
        assert g["block"] == h["block"] == TRANSFORMS.name
    g_block, h_block = (next(b for b in p["blocks"] if b["name"] == TRANSFORMS.name)
                        for p in (gen, hand))
    assert set(h_block) - set(g_block) == {"stages"} and _shared(h_block, g_block) == \
        list(g_block)
    assert all(set(h) == set(h_block) for h in hand["blocks"])
    # attributes and outputs: the same keys (a hand-written input's symbol beside)
    g_attr = by_name(gen["attributes"])
    for h in hand["attributes"]:
        g = g_attr[h["name"]]
        assert set(h) - {"symbol"} == set(g) and _shared(h, g) == list(g)
        assert h == {**g, **({"symbol": h["symbol"]} if "symbol" in h else {})}
    assert [list(o) for o in gen["outputs"]] == [list(o) for o in hand["outputs"]]


def by_name(items: list[dict]) -> dict[str, dict]:
    return {x["name"]: x for x in items}


def test_every_key_a_back_end_writes_is_its_types(compiled) -> None:
    """No entry of either pass has a key its `fxc.passes` type does not write."""
    _path, _doc, manifest, _owners, _typed = compiled
    full = {"uniforms": _keys(passes.UniformInfo("u", "vec4", "B", 0, 1, {}, "S", (1.0,),
                                                 "t", True, (0.0,),
                                                 passes.Declared("u", ("vertex",), True),
                                                 {}, "1.0")),
            "blocks": _keys(passes.BlockInfo("B", "vertex", 16, 0, 0, ("vertex",))),
            "samplers": _keys(passes.SamplerInfo("s", "sampler2D", "sampler2D", 0, 0, 0,
                                                 ("diffuse",), (0,), passes.SamplerValues(),
                                                 passes.Declared("s", ("fragment",), True),
                                                 "tex", {})),
            "attributes": _keys(passes.AttributeInfo("a", "vec4", 0, "POSITION", 0, "a")),
            "outputs": _keys(passes.OutputInfo("o", 0, 0, "color"))}
    for index in (COMMON, HAND):
        for target in TARGETS:
            p = _pass(manifest, index, target)
            for kind, known in full.items():
                for entry in p[kind]:
                    assert set(entry) <= known, (index, target, kind, entry)


def _keys(item) -> set[str]:
    return set(item.to_json())


@pytest.mark.parametrize("target", TARGETS)
def test_fxc111_and_fxc121_read_the_same_from_both_back_ends(compiled, target) -> None:
    """The same sampler (sid `tex`, the same states) on the same target: word for word the
    same messages, each at its own effect's newparam."""
    path, _doc, _manifest, owners, _typed = compiled

    def sampler_diags(index: int) -> list:
        return [d for d in owners[0, index, target] if d.code in ("FXC111", "FXC121")]

    gen, hand = sampler_diags(COMMON), sampler_diags(HAND)
    assert {d.code for d in gen} == {"FXC111", "FXC121"}
    assert [(d.severity, d.code, d.message) for d in gen] == \
        [(d.severity, d.code, d.message) for d in hand]
    assert all(d.message.startswith("sampler tex: ") for d in gen + hand)
    lines = path.read_text().splitlines()
    newparams = [i for i, line in enumerate(lines, 1) if '<newparam sid="tex">' in line]
    assert len(newparams) == 2
    assert {d.line for d in gen} == {newparams[COMMON]}
    assert {d.line for d in hand} == {newparams[HAND]}
