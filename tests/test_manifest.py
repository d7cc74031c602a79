"""The manifest format (fxc.manifest, schemas/fxc-manifest.schema.json): programs listed
once, materials naming theirs with only their own values.

A library written like a real exporter's (bench/library.py: every material its own effect
and sampler sids) must compile to as many programs as it has feature combinations, and
the written manifest must validate against the schema and expand back losslessly.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import jsonschema
import pytest

from fxc.compile import compile_materials, manifest_bytes
from fxc.generate import generate_parts
from fxc.manifest import (
    ProgramTable,
    compact,
    expand,
    join_pass,
    material_passes,
    material_values,
    referenced,
    split_pass,
)
from fxc.pipeline import resolve_files
from fxc.resources import data_dir

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
import library  # noqa: E402  (bench/library.py: the seeded exporter-like library)

TARGETS = ["glsl", "gles2", "vulkan"]
SCHEMA = json.loads((data_dir("schemas") / "fxc-manifest.schema.json").read_text())


def _compile(paths: list[Path], root: Path, out: Path | None) -> tuple[dict, list]:
    docs = resolve_files(paths, root)
    items = [(d.source, d.collada_version, list(d.materials), list(d.diagnostics))
             for d in docs]
    return compile_materials(items, out, TARGETS)


@pytest.fixture(scope="module")
def library_build(tmp_path_factory) -> tuple[Path, dict, int, int]:
    folder = tmp_path_factory.mktemp("library")
    n, seed = 90, 7
    path = library.write_library(folder, n, seed)
    manifest, _ = _compile([path], folder, folder / "out")
    return folder / "out", manifest, n, library.features(n, seed)


def _validate(manifest: dict) -> None:
    jsonschema.validate(manifest, SCHEMA, cls=jsonschema.Draft202012Validator)
    used = {t["program"] for d in manifest["documents"] for m in d["materials"]
            for t in m["targets"].values() if t["program"] is not None}
    assert used == set(manifest["programs"]), "every program is used, every use exists"


def test_examples_manifest_validates_and_expands_losslessly(tmp_path) -> None:
    examples = sorted((REPO / "examples").glob("*.dae"))
    manifest, _ = _compile(examples, REPO, tmp_path)
    written = json.loads((tmp_path / "manifest.json").read_text())
    assert written == manifest and manifest_bytes(manifest) == \
        (tmp_path / "manifest.json").read_bytes()
    _validate(manifest)
    assert compact(expand(manifest)) == manifest


def test_schema_rejects_interface_repeated_under_a_material(tmp_path) -> None:
    """The schema is the contract: a material carrying a program's interface fails it."""
    manifest, _ = _compile([REPO / "examples" / "spheres-1.4.1.dae"], REPO, None)
    bad = json.loads(json.dumps(manifest))
    entry = bad["documents"][0]["materials"][0]["targets"]["glsl"]
    entry.setdefault("passes", [{}])[0]["attributes"] = [
        {"name": "fx_position", "type": "vec4", "location": 0}]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, SCHEMA, cls=jsonschema.Draft202012Validator)
    bad = json.loads(json.dumps(manifest))
    program = next(iter(bad["programs"].values()))
    program["passes"][0]["uniforms"][0]["value"] = [1.0]  # a value inside a program
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, SCHEMA, cls=jsonschema.Draft202012Validator)


def test_one_program_per_feature_combination(library_build) -> None:
    out, manifest, n, combos = library_build
    _validate(manifest)
    assert len(manifest["documents"][0]["materials"]) == n
    per_target = {t: sum(p["target"] == t for p in manifest["programs"].values())
                  for t in TARGETS}
    assert per_target == {t: combos for t in TARGETS}, (per_target, combos)
    stages = {st["source"] for p in manifest["programs"].values() for ps in p["passes"]
              for st in ps["stages"].values()}
    assert stages == {f"shaders/{f.name}" for f in (out / "shaders").iterdir()
                      if f.suffix != ".spv"}
    assert len(stages) <= 2 * len(manifest["programs"])


def test_materials_carry_their_own_values_only(library_build) -> None:
    _, manifest, n, _ = library_build
    mats = manifest["documents"][0]["materials"]
    sizes = [len(json.dumps(m, sort_keys=True, separators=(",", ":"))) for m in mats]
    # the channel values once; per target the program, technique and sampler states by id
    assert sum(sizes) / n < 1500, sum(sizes) / n
    assert len(manifest["sampler_states"]) < 20 and len(manifest["techniques"]) == 3
    assert 0 < len(manifest["images"]) <= 8  # bench/library.py's images, each listed once
    sids = set()
    for m in mats:
        for tname in TARGETS:
            (own,) = m["targets"][tname].get("passes", [{}])  # left out when empty
            assert "uniforms" not in own
            assert all(set(e) == {"states"} and e["states"] in manifest["sampler_states"]
                       for e in own.get("samplers", {}).values())
            (full,) = material_passes(manifest, m, tname)
            for s in full["samplers"]:
                assert s["sid"].startswith("file") and s["image"]["exists"], s
                sids.add(s["sid"])
            values = {u["name"]: u["value"] for u in full["uniforms"] if "value" in u}
            assert values["fx_emission"][:3] == m["values"]["emission"]["value"][:3] or \
                m["values"]["emission"]["kind"] == "texture"
    assert len(sids) > 20  # every textured material its own sid, yet shared programs


def test_split_and_join_are_inverse_and_keep_blend_constants() -> None:
    full = {"sid": None, "stages": {"vertex": {"source": "a"}, "fragment": {"source": "b"}},
            "uniforms": [{"name": "u", "type": "vec4", "value": [1, 2, 3, 4]},
                         {"name": "w", "type": "float"}],
            "samplers": [{"name": "s", "type": "sampler2D", "unit": 0, "sid": "x",
                          "image": None, "collada_states": {}, "states": {"a": 1}}],
            "states": {"blend": {"enable": True, "constant": [0.5, 0.5, 0.5, 1.0],
                                 "vk": {"blendConstants": [0.5] * 4, "blendEnable": True}}}}
    program, own = split_pass(full)
    assert "constant" not in program["states"]["blend"]
    assert "blendConstants" not in program["states"]["blend"]["vk"]
    assert program["uniforms"][0] == {"name": "u", "type": "vec4"}
    assert own["uniforms"] == {"u": {"value": [1, 2, 3, 4]}}
    assert own["samplers"]["s"]["sid"] == "x"
    assert join_pass(program, own) == full
    assert full["states"]["blend"]["constant"] == [0.5, 0.5, 0.5, 1.0]  # input untouched



def test_channel_entries_come_from_the_values_and_disagreement_is_kept_whole() -> None:
    """Version 3: a channel-fed uniform and sampler store nothing per target when the
    material's values say it all; one whose value disagrees (a later writer, a bug) is
    stored whole and marked, so the join gives back exactly what was split."""
    values = {"diffuse": {"kind": "texture", "value": [0.0, 0.0, 0.0, 1.0], "param": "p",
                          "semantic": "DIFFUSE", "sampler": "fx_diffuse_sampler",
                          "sampler_sid": "file1-sampler", "image": {"id": "i"},
                          "collada_states": {"wrap_s": "WRAP"}},
              "shininess": {"kind": "float", "value": 8.0}}
    full = {"sid": None, "stages": {},
            "uniforms": [{"name": "fx_diffuse", "type": "vec4", "value": [0.0, 0.0, 0.0, 1.0],
                          "source": {"channel": "diffuse", "param": "p"},
                          "semantic": "DIFFUSE"},
                         {"name": "fx_shininess", "type": "float", "value": [9.0],
                          "source": {"channel": "shininess", "param": None}}],
            "samplers": [{"name": "fx_diffuse_sampler", "type": "sampler2D",
                          "channels": ["diffuse"], "sid": "file1-sampler",
                          "image": {"id": "i"}, "collada_states": {"wrap_s": "WRAP"},
                          "states": {"GL_TEXTURE_WRAP_S": "GL_REPEAT"}}],
            "states": {"blend": {"constant": None}}}
    program, own = split_pass(full, values)
    assert "fx_diffuse" not in own["uniforms"]  # all of it is in values["diffuse"]
    assert own["uniforms"]["fx_shininess"] == {"value": [9.0], "derived": False}
    assert own["samplers"] == {"fx_diffuse_sampler": {
        "states": {"GL_TEXTURE_WRAP_S": "GL_REPEAT"}}}
    assert "states" not in own and program["states"] == {"blend": {"constant": None}}
    assert join_pass(program, own, values) == full
    assert join_pass(program, own) != full  # the values are needed to read it back


def _shared_texture_library(n: int) -> str:
    """n materials as an exporter writes them (each its own effect, surface and sampler
    sids, colours) whose diffuse textures all read one image with the same states."""
    shadings = ("lambert", "phong", "blinn")
    effects, materials = [], []
    for i in range(n):
        sh = shadings[i % 3]
        effects.append(
            f'<effect id="fx{i}"><profile_COMMON>'
            f'<newparam sid="file{i}-surface"><surface type="2D"><init_from>shared'
            f'</init_from></surface></newparam>'
            f'<newparam sid="file{i}-sampler"><sampler2D><source>file{i}-surface</source>'
            '<wrap_s>CLAMP</wrap_s><wrap_t>MIRROR</wrap_t><minfilter>LINEAR</minfilter>'
            '</sampler2D></newparam>'
            f'<technique sid="common"><{sh}>'
            f'<emission><color>{i / n:.3f} 0.1 0.2 1</color></emission>'
            f'<diffuse><texture texture="file{i}-sampler" texcoord="UVSET0"/></diffuse>'
            f'</{sh}></technique></profile_COMMON></effect>')
        materials.append(f'<material id="m{i}" name="m{i}"><instance_effect url="#fx{i}"/>'
                         "</material>")
    return ('<?xml version="1.0"?>\n<COLLADA xmlns="http://www.collada.org/2005/11/'
            'COLLADASchema" version="1.4.1">\n<library_images><image id="shared">'
            "<init_from>textures/shared.png</init_from></image></library_images>\n"
            f"<library_effects>{''.join(effects)}</library_effects>\n"
            f"<library_materials>{''.join(materials)}</library_materials>\n</COLLADA>\n")


def test_a_shared_image_and_sampler_states_are_listed_once_and_expand_whole(tmp_path) -> None:
    """Version 4: a texture's image and COLLADA sampler states are ids into `images` and
    `sampler_states`, each listed once however many materials read them, and every
    material's full passes read back are exactly those the compiler built (the
    generator's joined program, version 3's shape), its values those it bound."""
    n = 30
    (tmp_path / "textures").mkdir()
    (tmp_path / "textures" / "shared.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    (tmp_path / "lib.dae").write_text(_shared_texture_library(n))
    (doc,) = resolve_files([tmp_path / "lib.dae"], tmp_path)
    manifest, _ = _compile([tmp_path / "lib.dae"], tmp_path, tmp_path / "out")
    _validate(manifest)
    text = (tmp_path / "out" / "manifest.json").read_text()
    assert text.count('"textures/shared.png"') == 2  # one image entry: its uri and path
    assert text.count('"wrap_s"') == 1 and text.count('"MIRROR"') == 1  # one COLLADA set
    (image_id,) = manifest["images"]
    assert manifest["images"][image_id]["path"] == "textures/shared.png"
    mats = manifest["documents"][0]["materials"]
    assert len(mats) == n
    (collada_id,) = {m["values"]["diffuse"]["collada_states"] for m in mats}
    assert manifest["sampler_states"][collada_id]["wrap_t"] == "MIRROR"
    assert {m["values"]["diffuse"]["image"] for m in mats} == {image_id}
    # the targets' spellings of that set: once each in sampler_spellings, not per material
    assert all("passes" not in t for m in mats for t in m["targets"].values())
    assert set(manifest["sampler_spellings"]) == {f"{collada_id}/{t}" for t in TARGETS}
    spelled = set(manifest["sampler_spellings"].values())
    assert len(manifest["sampler_states"]) == 1 + len(spelled) and len(spelled) == 3
    full = expand(manifest)
    checked = 0
    for mat, written, expanded in zip(doc.materials, mats, full["documents"][0]["materials"]):
        for t in TARGETS:
            variant, binding = generate_parts(mat.for_target(t), t)
            program = manifest["programs"][written["targets"][t]["program"]]
            built = {"sid": None, "stages": program["passes"][0]["stages"],
                     **variant.joined(binding).interface_json()}
            assert expanded["targets"][t]["passes"] == [built], (mat.id, t)
            assert material_passes(manifest, written, t) == [built]
            assert expanded["values"] == material_values(manifest, written) == \
                binding.values
            (sampler,) = built["samplers"]
            assert sampler["image"]["path"] == "textures/shared.png"
            assert sampler["collada_states"]["wrap_s"] == "CLAMP"
            assert sampler["sid"] == f"{mat.id.replace('m', 'file')}-sampler"
            checked += 1
    assert checked == n * len(TARGETS)
    assert compact(full) == manifest
    assert referenced(mats[0])["images"] == {image_id}
    assert referenced(mats[0])["sampler_states"] == {collada_id}
    named = referenced(mats[0], tables=manifest)
    assert named["sampler_states"] == {collada_id} | spelled
    assert named["sampler_spellings"] == set(manifest["sampler_spellings"])


def test_own_passes_are_left_out_only_when_all_empty() -> None:
    """A target whose own parts are all empty writes no `passes` (one `{}` per program
    pass is read back); one non-empty part keeps them all, in pass order."""
    table = ProgramTable()
    assert table.target({"technique": "t"}, "p", [{}, {}]) == {"technique": "t",
                                                                "program": "p"}
    assert table.target({}, None, []) == {"program": None}
    constant = {"states": {"blend": {"constant": [0.5, 0.5, 0.5, 1.0]}}}
    assert table.target({}, "p", [{}, constant]) == {"program": "p",
                                                     "passes": [{}, constant]}
    a = {"sid": "a", "stages": {}, "uniforms": [], "samplers": [],
         "states": {"blend": {"enable": False}}}
    b = {**a, "sid": "b", "states": {"blend": {"enable": True,
                                              "constant": [0.5, 0.5, 0.5, 1.0]}}}
    for passes in ([a, {**a, "sid": "b"}], [a, b]):
        full = {"format": "fxc-manifest", "version": 4, "documents": [{"materials": [
            {"id": "m", "targets": {"glsl": {"technique": None, "passes": passes}}}]}]}
        written = compact(full)
        entry = written["documents"][0]["materials"][0]["targets"]["glsl"]
        assert ("passes" in entry) == (passes[1] is b)
        if passes[1] is b:
            assert entry["passes"] == [{}, {"states": {"blend": {
                "constant": [0.5, 0.5, 0.5, 1.0]}}}]
        mat = written["documents"][0]["materials"][0]
        assert material_passes(written, mat, "glsl") == passes
        assert compact(expand(written)) == written


BLEND_CONSTANT = """<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
<library_effects>
 <effect id="glass"><profile_COMMON><technique sid="t"><lambert>
  <diffuse><color>0.2 0.4 0.6 1</color></diffuse>
  <transparent opaque="RGB_ZERO"><color>0.5 0.5 0.5 1</color></transparent>
  <transparency><float>0.8</float></transparency>
 </lambert></technique></profile_COMMON></effect>
 <effect id="matte"><profile_COMMON><technique sid="t"><lambert>
  <diffuse><color>0.2 0.4 0.6 1</color></diffuse>
 </lambert></technique></profile_COMMON></effect>
</library_effects>
<library_materials>
 <material id="glass"><instance_effect url="#glass"/></material>
 <material id="matte"><instance_effect url="#matte"/></material>
</library_materials>
</COLLADA>
"""


def test_a_blend_constant_keeps_the_own_passes(tmp_path) -> None:
    """A transparent colour's blend constant is the material's own on every target:
    `passes` stays there; a material with nothing of its own writes none."""
    (tmp_path / "b.dae").write_text(BLEND_CONSTANT)
    manifest, _ = _compile([tmp_path / "b.dae"], tmp_path, None)
    _validate(manifest)
    glass, matte = manifest["documents"][0]["materials"]
    for t in TARGETS:
        (own,) = glass["targets"][t]["passes"]
        assert own["states"]["blend"]["constant"] == pytest.approx([0.4] * 4)  # t.rgb·tr, lum·tr
        assert "passes" not in matte["targets"][t]
        (full,) = material_passes(manifest, glass, t)
        assert full["states"]["blend"]["constant"] == own["states"]["blend"]["constant"]
        (plain,) = material_passes(manifest, matte, t)
        assert plain["stages"] and "uniforms" in plain
    assert compact(expand(manifest)) == manifest


def test_a_library_material_costs_a_few_hundred_bytes(tmp_path) -> None:
    """bench/library.py's 2000-material seed-1 library (as the issue measures it): a
    material entry of compact JSON averaged 917 bytes in version 3 (its textures' image
    and COLLADA states repeated, an empty own pass per target), 785 in version 4 as first
    written, 710 since a sampler's target states are listed once per state set and target
    (`sampler_spellings`): 656 untextured, 846 textured."""
    path = library.write_library(tmp_path, 2000, 1)
    manifest, _ = _compile([path], tmp_path, None)
    mats = manifest["documents"][0]["materials"]
    sizes = [len(json.dumps(m, sort_keys=True, separators=(",", ":"), ensure_ascii=False))
             for m in mats]
    assert len(mats) == 2000
    assert sum(sizes) / len(mats) < 730, sum(sizes) / len(mats)


PARAMS = """<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
<library_effects>
 <effect id="a"><profile_COMMON>
  <newparam sid="a-diffuse"><semantic>DIFFUSE_A</semantic><float4>1 0 0 1</float4></newparam>
  <technique sid="t"><lambert><diffuse><param ref="a-diffuse"/></diffuse></lambert>
  </technique></profile_COMMON></effect>
 <effect id="b"><profile_COMMON>
  <newparam sid="b-colour"><float4>0 0 1 1</float4></newparam>
  <technique sid="t"><lambert><diffuse><param ref="b-colour"/></diffuse></lambert>
  </technique></profile_COMMON></effect>
</library_effects>
<library_materials>
 <material id="ma"><instance_effect url="#a"/></material>
 <material id="mb"><instance_effect url="#b"/></material>
</library_materials>
</COLLADA>
"""


def test_newparam_sids_and_semantics_are_the_materials(tmp_path) -> None:
    """Exporters give every material's colour its own newparam: programs must not care."""
    (tmp_path / "p.dae").write_text(PARAMS)
    manifest, _ = _compile([tmp_path / "p.dae"], tmp_path, None)
    _validate(manifest)
    ma, mb = manifest["documents"][0]["materials"]
    for t in TARGETS:
        assert ma["targets"][t]["program"] == mb["targets"][t]["program"], t
        (pa,), (pb,) = material_passes(manifest, ma, t), material_passes(manifest, mb, t)
        ua = {u["name"]: u for u in pa["uniforms"]}["fx_diffuse"]
        ub = {u["name"]: u for u in pb["uniforms"]}["fx_diffuse"]
        assert ua["source"] == {"channel": "diffuse", "param": "a-diffuse"}
        assert ua["semantic"] == "DIFFUSE_A" and ua["value"] == [1.0, 0.0, 0.0, 1.0]
        assert ub["source"] == {"channel": "diffuse", "param": "b-colour"}
        assert "semantic" not in ub and ub["value"] == [0.0, 0.0, 1.0, 1.0]
    assert len(manifest["programs"]) == len(TARGETS)


# --------------------------------------------------------------------------- streaming


def _corpus_items() -> list:
    from corpus import all_documents, corpus_dir

    docs = resolve_files([corpus_dir() / p for p in all_documents()], corpus_dir())
    return [(d.source, d.collada_version, list(d.materials), list(d.diagnostics))
            for d in docs]


def test_streamed_manifest_is_the_manifest_bytes_whatever_the_grouping(tmp_path,
                                                                         monkeypatch) -> None:
    """The manifest is written a material at a time (fxc.manifest_stream); its bytes must
    be exactly manifest_bytes of the returned manifest, for the whole conformance corpus,
    with the default groups and with groups of 2 materials (documents cut in slices,
    several documents a group, documents without materials)."""
    import fxc.compile

    items = _corpus_items()
    items.insert(3, ("empty.dae", "1.4.1", [], []))  # a document without materials
    assert max(len(it[2]) for it in items) > 2  # some cut into slices
    manifest, _ = compile_materials(items, tmp_path / "a", TARGETS)
    written = (tmp_path / "a" / "manifest.json").read_bytes()
    assert written == manifest_bytes(manifest)
    monkeypatch.setattr(fxc.compile, "GROUP_MATERIALS", 2)
    again, _ = compile_materials(items, tmp_path / "b", TARGETS)
    assert (tmp_path / "b" / "manifest.json").read_bytes() == written
    assert again == manifest
    lean, _ = compile_materials(items, tmp_path / "c", TARGETS, keep_documents=False)
    assert "documents" not in lean and lean["programs"] == manifest["programs"]
    assert (tmp_path / "c" / "manifest.json").read_bytes() == written


def test_a_generator_of_documents_is_read_a_group_at_a_time(tmp_path, monkeypatch) -> None:
    """Bounded memory: when a group is generated, the documents of later groups have not
    been asked for yet (the CLI resolves them in that generator)."""
    import fxc.compile

    items = _corpus_items()
    monkeypatch.setattr(fxc.compile, "GROUP_MATERIALS", 50)
    asked: list[int] = []

    def lazily():
        for i, item in enumerate(items):
            asked.append(i)
            yield item

    seen: list[tuple[int, int]] = []  # (last index asked, last index in the group)
    real = fxc.compile._Compilation.generate_all

    def spy(self, group):
        seen.append((asked[-1], group[-1][0]))
        return real(self, group)

    monkeypatch.setattr(fxc.compile._Compilation, "generate_all", spy)
    compile_materials(lazily(), tmp_path, TARGETS, keep_documents=False)
    assert len(seen) > 5 and asked == list(range(len(items)))
    assert all(last_asked == last_in_group for last_asked, last_in_group in seen)


def test_tables_encoded_once_are_the_same_bytes(tmp_path) -> None:
    """`fxc build` encodes each table entry once per run (EncodedTables) and splices the
    texts into every document's manifest: the result must be `dumps`' bytes exactly, on
    the whole corpus's tables, asked twice (the second time every text is a hit) and for
    a subset of them."""
    from fxc.manifest_stream import EncodedTables, dumps

    manifest, _ = compile_materials(_corpus_items(), None, TARGETS)
    rest = {k: v for k, v in manifest.items() if k != "documents"}
    assert len(rest["programs"]) > 100 and rest["images"] and rest["sampler_states"]
    encoded = EncodedTables()
    assert encoded.object(rest) == dumps(rest)
    assert encoded.object(rest) == dumps(rest)
    some = {**rest, "programs": dict(list(rest["programs"].items())[::3]), "images": {}}
    assert encoded.object(some) == dumps(some)


def test_the_texts_kept_for_ids_are_the_entries_bytes(monkeypatch) -> None:
    """The canonical JSON a ProgramTable hashed for each id is kept (`texts`) and spliced
    into the build's manifests instead of encoding the entry again: over the corpus's
    tables, every kept text is `dumps` of the entry listed under its id, every entry of
    the four content-id tables has one, and the id is that text's hash. (Kept before
    anything else could change the entry: one changed later would be written stale.)"""
    from fxc.manifest_stream import EncodedTables, dumps

    tables: list[ProgramTable] = []
    real_init = ProgramTable.__init__

    def spy(self) -> None:
        real_init(self)
        tables.append(self)

    monkeypatch.setattr(ProgramTable, "__init__", spy)
    manifest, _ = compile_materials(_corpus_items(), None, TARGETS)
    (table,) = tables
    listed = {"programs": table.programs, "sampler_states": table.states,
              "techniques": table.techniques, "images": table.images}
    assert {name for name, _id in table.texts} == set(listed)
    for name, entries in listed.items():
        assert entries and {i for n, i in table.texts if n == name} == set(entries)
        for pid, entry in entries.items():
            text = table.texts[name, pid]
            assert text == dumps(entry) == dumps(manifest[name][pid])
            assert pid == hashlib.sha256(text.encode()).hexdigest()[:16]
    rest = {k: v for k, v in manifest.items() if k != "documents"}
    assert EncodedTables(dict(table.texts)).object(rest) == dumps(rest)


def test_look_alike_values_get_tables_entries_of_their_own() -> None:
    """Values Python holds equal but JSON writes apart (True and 1, 0.0 and -0.0, 1 and
    1.0) are listed apart: a cheaper key that merged them once gave one the other's id,
    and the manifest would have listed the other's content under it."""
    table = ProgramTable()
    pairs = [({"enable": True}, {"enable": 1}), ({"bias": 0.0}, {"bias": -0.0}),
             ({"bias": 1}, {"bias": 1.0})]
    for a, b in pairs:
        ia, ib = table.sampler_states(a), table.sampler_states(b)
        assert ia != ib
        assert json.dumps(table.states[ia]) == json.dumps(a)
        assert json.dumps(table.states[ib]) == json.dumps(b)
        assert table.technique(dict(a)) != table.technique(dict(b))
