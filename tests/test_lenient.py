"""Documents as real exporters write them: each lenient reading, normal and --strict.

Every reading is tested twice from a small document in `tests/data/lenient/`: as fxc reads
it (the document compiles, the value is the one the exporter meant, a warning with its code
and line says what was assumed) and under `--strict` (the same diagnostic is an error, exit
status 1). The documents and the table of readings are described in
docs/lenient-readings.md.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from docs import write
from fxc.cli import main
from fxc.diagnostics import CODES, LENIENT, make, strict
from fxc.document import Loader
from fxc.read.values import decimal_commas

DATA = Path(__file__).resolve().parent / "data" / "lenient"


def inspect(capsys: pytest.CaptureFixture, path: Path, *flags: str, root: Path = DATA
            ) -> tuple[int, dict]:
    """`fxc inspect --json` in-process: exit status and the one document's JSON."""
    rc = main(["inspect", "--json", "--root", str(root), *flags, str(path)])
    out = capsys.readouterr().out
    (doc,) = json.loads(out)["documents"]
    return rc, doc


def diags(doc: dict, code: str) -> list[tuple[str, int | None]]:
    return [(d["severity"], d["line"]) for d in doc["diagnostics"] if d["code"] == code]


def material(doc: dict, mid: str | None) -> dict:
    return next(m for m in doc["materials"] if m["id"] == mid)


def strict_fails(capsys: pytest.CaptureFixture, name: str, code: str) -> None:
    """The --strict form: every warning `code` of the document is an error, exit 1."""
    rc, normal = inspect(capsys, DATA / name)
    assert rc == 0 and diags(normal, code) and all(s == "warning" for s, _ in
                                                   diags(normal, code))
    rc, doc = inspect(capsys, DATA / name, "--strict")
    assert rc == 1
    assert diags(doc, code) == [("error", line) for _, line in diags(normal, code)]
    assert [d["message"] for d in doc["diagnostics"]] == [
        d["message"] for d in normal["diagnostics"]]  # the same report, severities aside


# ----------------------------------------------------------------------- the mechanism


def test_strict_turns_only_lenient_warnings_into_errors() -> None:
    given = [make("warning", "FXC025", "commas", file="a.dae", line=3),
             make("warning", "FXC033", "missing image", file="a.dae", line=4),
             make("info", "FXC009", "a Windows path", file="a.dae", line=5),
             make("error", "FXC020", "bad number", file="a.dae", line=6)]
    out = strict(given)
    assert [(d.severity, d.code, d.line) for d in out] == [
        ("error", "FXC025", 3), ("warning", "FXC033", 4), ("info", "FXC009", 5),
        ("error", "FXC020", 6)]
    assert given[0].severity == "warning"  # a new list; Diagnostic stays frozen


def test_lenient_codes_are_catalogued_and_exclude_schema_defaults() -> None:
    assert LENIENT <= CODES.keys()
    assert {"FXC025", "FXC026", "FXC027", "FXC014", "FXC012", "FXC009", "FXC031",
            "FXC046"} <= LENIENT
    assert "FXC034" not in LENIENT  # opaque= defaults to A_ONE in the schema itself
    assert "FXC033" not in LENIENT  # a missing file is a missing file, not a reading


def test_strict_exit_status_only_when_a_lenient_reading_happened(tmp_path, capsys) -> None:
    path = write(tmp_path, "")  # a clean document: nothing lenient
    assert inspect(capsys, path, "--strict", root=tmp_path)[0] == 0


# ----------------------------------------------------------------------- decimal commas


def test_decimal_commas_read_as_decimal_points(capsys) -> None:
    rc, doc = inspect(capsys, DATA / "decimal_comma.dae")
    assert rc == 0
    ch = material(doc, "grey")["channels"]
    assert ch["diffuse"]["value"] == [0.588235, 0.588235, 0.588235, 1.0]
    assert ch["specular"]["value"] == [0.5, 0.5, 0.5, 1.0]
    assert ch["shininess"]["value"] == [0.5]  # a single 0,5 in <float>
    assert diags(doc, "FXC025") == [("warning", 21), ("warning", 24), ("warning", 27)]


def test_decimal_commas_strict(capsys) -> None:
    strict_fails(capsys, "decimal_comma.dae", "FXC025")


@pytest.mark.parametrize("words,counts,want", [
    (["0,588235", "1,000000"], (), (0.588235, 1.0)),
    (["0,5"], (1,), (0.5,)),
    (["-1,5e-3"], (1,), (-0.0015,)),
    (["1,5", "2,5"], (2,), (1.5, 2.5)),
    (["1,5", "2,5"], (4,), None),  # or four values with separators: not guessed
    (["1,2,3"], (3,), None),  # separators, not decimals
    (["1,2,3"], (), None),
    (["0,5", "1"], (), None),  # not every item has the shape
    (["0.5", "1"], (), None),
    ([], (), None),
])
def test_when_commas_are_decimal(words, counts, want) -> None:
    assert decimal_commas(words, counts) == want


def test_separator_commas_stay_errors(tmp_path) -> None:
    path = write(tmp_path, """<library_effects><effect id="fx"><profile_COMMON>
<newparam sid="a"><float3>1,2,3</float3></newparam>
<newparam sid="b"><float4>1,5 2,5</float4></newparam>
<newparam sid="c"><float2>1,5 2,5</float2></newparam>
<technique sid="t"><constant><emission><color>1,2,3,4</color></emission></constant></technique>
</profile_COMMON></effect></library_effects>""")
    loader = Loader(tmp_path)
    from fxc.read import read_document

    model = read_document(loader.load(path))
    got = [(d.code, d.severity, d.line) for d in loader.diagnostics
           if d.code in ("FXC020", "FXC025")]
    assert sorted(got) == [("FXC020", "error", 5), ("FXC020", "error", 6),
                           ("FXC020", "error", 8), ("FXC025", "warning", 7)]
    assert all("decimal commas only when" in d.message for d in loader.diagnostics
               if d.code == "FXC020")
    params = {p.sid: p.value for p in model.effects[0].profiles[0].params}
    assert params["c"].data == (1.5, 2.5) and params["a"] is None


# ----------------------------------------------------------------------- <param>name</param>


def test_param_text_read_as_ref(capsys) -> None:
    rc, doc = inspect(capsys, DATA / "param_text.dae")
    assert rc == 0
    amb = material(doc, "mat")["channels"]["ambient"]
    assert amb["kind"] == "color" and amb["value"] == [0.25, 0.5, 0.75, 1.0]
    assert diags(doc, "FXC026") == [("warning", 23)]
    assert not [d for d in doc["diagnostics"] if d["code"] == "FXC030"]


def test_param_text_strict(capsys) -> None:
    strict_fails(capsys, "param_text.dae", "FXC026")


# ----------------------------------------------------------------------- Windows paths


def test_windows_image_paths(capsys) -> None:
    rc, doc = inspect(capsys, DATA / "windows_paths.dae")
    assert rc == 0
    images = {i["id"]: (i["path"], i["exists"]) for i in doc["images"]}
    assert images == {"relative": ("textures/wall.jpg", True),
                      "rooted": ("textures/wall.jpg", True),
                      "drive": ("images/horizon.png", True),
                      "no_slash": ("name.jpg", True)}
    assert diags(doc, "FXC009") == [("warning", 13), ("warning", 16), ("warning", 22)]
    assert diags(doc, "FXC014") == [("warning", 16), ("warning", 19)]
    found = [d["message"] for d in doc["diagnostics"] if d["code"] == "FXC014"]
    assert "images/horizon.png" in found[1] and "images/ folder" in found[1]
    assert not diags(doc, "FXC007") and not diags(doc, "FXC033")
    ch = material(doc, "mat")["channels"]
    assert ch["emission"]["image"] == "drive" and ch["diffuse"]["image"] == "rooted"


def test_windows_image_paths_strict(capsys) -> None:
    strict_fails(capsys, "windows_paths.dae", "FXC014")
    rc, doc = inspect(capsys, DATA / "windows_paths.dae", "--strict")
    assert {s for s, _ in diags(doc, "FXC009")} == {"error"}


def image_doc(folder: Path, *uris: str) -> Path:
    imgs = "".join(f'<image id="i{k}"><init_from>{u}</init_from></image>\n'
                   for k, u in enumerate(uris))
    return write(folder, f"<library_images>\n{imgs}</library_images>")


def test_file_slash_slash_relative(tmp_path, capsys) -> None:
    root = tmp_path / "root"
    (root / "textures").mkdir(parents=True)
    (root / "textures" / "wall.jpg").write_bytes(b"x")
    (root / "models").mkdir()
    path = image_doc(root / "models", "file://..\\textures\\wall.jpg")
    rc, doc = inspect(capsys, path, root=root)
    assert rc == 0 and doc["images"] == [{"id": "i0", "path": "textures/wall.jpg",
                                          "exists": True}]
    assert diags(doc, "FXC009") == [("warning", 5), ("warning", 5)]  # backslashes, file://


def test_fallback_never_finds_a_file_outside_the_root(tmp_path, capsys) -> None:
    """By name means beside the document, inside the root: not the root's parent, not a
    link that leads out, and not the absolute path itself when it exists outside."""
    outside = tmp_path / "outside"
    (outside / "images").mkdir(parents=True)
    secret = outside / "images" / "secret.png"
    secret.write_bytes(b"secret")
    (tmp_path / "secret.png").write_bytes(b"secret")  # the root's parent
    root = tmp_path / "root"
    root.mkdir()
    (root / "images").symlink_to(outside / "images")  # a link out of the root
    path = image_doc(root, "file:///C:/export/images/secret.png", secret.as_posix(),
                     "\\\\server\\share\\secret.png")
    rc, doc = inspect(capsys, path, root=root)
    assert [(i["path"], i["exists"]) for i in doc["images"]] == [
        ("C:/export/images/secret.png", False), (None, False),
        ("//server/share/secret.png", False)]
    assert not diags(doc, "FXC014")
    assert diags(doc, "FXC007") == [("error", 6)]  # the existing absolute path: refused
    assert rc == 1


def test_escaping_backslash_path_is_still_refused(tmp_path, capsys) -> None:
    (tmp_path / "textures").mkdir()
    (tmp_path / "textures" / "wall.jpg").write_bytes(b"x")
    root = tmp_path / "root"
    (root / "textures").mkdir(parents=True)
    (root / "textures" / "wall.jpg").write_bytes(b"x")  # same name, inside: not used
    path = image_doc(root, "..\\textures\\wall.jpg", "file://..\\textures\\wall.jpg")
    rc, doc = inspect(capsys, path, root=root)
    assert rc == 1
    assert [(i["path"], i["exists"]) for i in doc["images"]] == [(None, False)] * 2
    assert diags(doc, "FXC007") == [("error", 5), ("error", 6)]
    assert not diags(doc, "FXC014")


# ----------------------------------------------------------------------- ids inside <extra>


def test_extra_ids_are_not_document_ids(capsys) -> None:
    rc, doc = inspect(capsys, DATA / "extra_ids.dae")
    assert rc == 0
    assert [m["id"] for m in doc["materials"]] == ["mat"]  # the copy is not a material
    assert material(doc, "mat")["channels"]["emission"]["value"] == [1.0, 0.0, 0.0, 1.0]
    assert not diags(doc, "FXC012")
    rc, doc = inspect(capsys, DATA / "extra_ids.dae", "--strict")
    assert rc == 0  # the right reading, not a lenient one: nothing to fail


def test_extra_ids_answer_no_uri(tmp_path) -> None:
    path = write(tmp_path, '<extra><technique profile="APP"><library_images>'
                           '<image id="private"/></library_images></technique></extra>')
    loader = Loader(tmp_path)
    doc = loader.load(path)
    assert doc is not None and doc.by_id("private") is None
    assert doc.resolve_element("#private") is None
    (d,) = loader.diagnostics
    assert (d.code, d.severity, d.line) == ("FXC008", "error", None)
    assert "inside an <extra>" in d.message


def test_an_extra_and_all_inside_it_have_no_document_ids(tmp_path) -> None:
    """The <extra> element's own id too, nested extras, and a document id that repeats one
    of theirs is the document's, without FXC012."""
    path = write(tmp_path, '<extra id="ex"><technique profile="APP"><extra id="inner">'
                           '<image id="dup"/></extra><image id="dup2"/></technique></extra>'
                           '<library_images><image id="dup"/><image id="dup2"/>'
                           '</library_images>')
    loader = Loader(tmp_path)
    doc = loader.load(path)
    assert doc is not None
    for ident in ("ex", "inner"):
        assert doc.by_id(ident) is None
    for ident in ("dup", "dup2"):
        found = doc.by_id(ident)
        assert found is not None and found.getparent().tag.endswith("library_images")
    assert not [d for d in loader.diagnostics if d.code == "FXC012"]


# ----------------------------------------------------------------------- repeated <image id>


def test_duplicate_image_first_used_one_warning(capsys) -> None:
    rc, doc = inspect(capsys, DATA / "duplicate_image.dae")
    assert rc == 0
    assert doc["images"] == [{"id": "wall_jpg", "path": "textures/wall.jpg", "exists": True}]
    assert diags(doc, "FXC012") == [("warning", 13)]  # one per id, at its first copy
    assert "2 more times" in next(d["message"] for d in doc["diagnostics"]
                                  if d["code"] == "FXC012")
    assert not diags(doc, "FXC033")  # the copies' missing file is not looked for
    for mid in ("bricks", "bricks2"):
        for ch in ("diffuse", "specular"):
            assert material(doc, mid)["channels"][ch]["image"] == "wall_jpg"


def test_duplicate_image_strict(capsys) -> None:
    strict_fails(capsys, "duplicate_image.dae", "FXC012")


# ----------------------------------------------------------------------- stub <pass/>


def compile_(capsys, path: Path, out: Path, *flags: str, root: Path = DATA
             ) -> tuple[int, str]:
    rc = main(["compile", "--root", str(root), "-o", str(out), "--target", "glsl",
               *flags, str(path)])
    return rc, capsys.readouterr().err


def test_unused_empty_pass_is_a_warning(tmp_path, capsys) -> None:
    rc, err = compile_(capsys, DATA / "empty_pass.dae", tmp_path / "out")
    assert rc == 0, err
    assert "empty_pass.dae:30: warning FXC027:" in err
    assert "FXC302" not in err
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest  # the material that is used compiled


def test_unused_empty_pass_strict(tmp_path, capsys) -> None:
    rc, err = compile_(capsys, DATA / "empty_pass.dae", tmp_path / "out", "--strict")
    assert rc == 1
    assert "empty_pass.dae:30: error FXC027:" in err


def test_used_empty_pass_stays_an_error(tmp_path, capsys) -> None:
    text = (DATA / "empty_pass.dae").read_text().replace('url="#fx_used"', 'url="#fx_stub"')
    path = tmp_path / "used.dae"
    path.write_text(text)
    rc, err = compile_(capsys, path, tmp_path / "out", root=tmp_path)
    assert rc == 1
    assert "used.dae:30: error FXC302:" in err and "FXC027" not in err


# ----------------------------------------------------------------------- texcoord sets


def test_bind_vertex_input_set_the_geometry_lacks_strict(capsys) -> None:
    """FXC046 (tests/test_resolve.py checks the sets chosen): an error under --strict."""
    rc, doc = inspect(capsys, DATA / "bvi_missing_set.dae")
    assert rc == 0 and len(diags(doc, "FXC046")) == 3
    strict_fails(capsys, "bvi_missing_set.dae", "FXC046")


UNBOUND_TEX1 = """
<library_images><image id="img"><init_from>t.png</init_from></image></library_images>
<library_effects><effect id="fx"><profile_COMMON>
  <newparam sid="s"><sampler2D><instance_image url="#img"/></sampler2D></newparam>
  <technique sid="t"><lambert><diffuse><texture texture="s" texcoord="TEX1"/></diffuse>
  </lambert></technique></profile_COMMON></effect></library_effects>
<library_materials><material id="m"><instance_effect url="#fx"/></material>
</library_materials>"""


def test_unbound_texcoord_name_strict(tmp_path, capsys) -> None:
    """A texcoord name nothing binds (the CTS twoImages cases): FXC035, set 0 here (no
    geometry is bound), and an error under --strict."""
    path = write(tmp_path, UNBOUND_TEX1, version="1.5.0")
    (tmp_path / "t.png").write_bytes(b"")
    rc, doc = inspect(capsys, path, root=tmp_path)
    assert rc == 0
    (ch,) = [c for n, c in material(doc, "m")["channels"].items() if n == "diffuse"]
    assert ch["input_set"] == 0 and [s for s, _ in diags(doc, "FXC035")] == ["warning"]
    rc, doc = inspect(capsys, path, "--strict", root=tmp_path)
    assert rc == 1 and [s for s, _ in diags(doc, "FXC035")] == ["error"]
