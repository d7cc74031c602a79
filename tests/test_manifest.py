"""The manifest format (fxc.manifest, schemas/fxc-manifest.schema.json): programs listed
once, materials naming theirs with only their own values.

A library written like a real exporter's (bench/library.py: every material its own effect
and sampler sids) must compile to as many programs as it has feature combinations, and
the written manifest must validate against the schema and expand back losslessly.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import jsonschema
import pytest

from fxc.compile import compile_materials, manifest_bytes
from fxc.manifest import compact, expand, join_pass, material_passes, split_pass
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
    entry["passes"][0]["attributes"] = [{"name": "fx_position", "type": "vec4", "location": 0}]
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
    sids = set()
    for m in mats:
        for tname in TARGETS:
            own = m["targets"][tname]["passes"][0]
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
