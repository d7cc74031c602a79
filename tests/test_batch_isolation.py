"""One broken input never costs the rest of a batch (issue 11: batch isolation).

Each test mixes one bad input among good documents and checks that the good ones come out
exactly as they do alone, and that the bad one is named by a diagnostic with its file.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import pytest

from fxc import pipeline
from fxc.cli import main
from fxc.pipeline import resolve_files

REPO = Path(__file__).resolve().parents[1]
GOOD = REPO / "examples" / "spheres-1.4.1.dae"


def _corrupt_deflate_zae(path: Path) -> None:
    """A .zae whose document member's deflate stream is damaged (the CRC check never runs)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("manifest.xml", "<dae_root>./doc.dae</dae_root>")
        zf.writestr("doc.dae", GOOD.read_bytes())
    data = bytearray(buf.getvalue())
    start = data.find(b"doc.dae") + len("doc.dae") + 40
    for k in range(start, start + 200):
        data[k] ^= 0x5A
    path.write_bytes(bytes(data))


def _inspect(tmp_path: Path, *names: str, capsys) -> dict:
    code = main(["inspect", "--json", "--root", str(tmp_path),
                 *[str(tmp_path / n) for n in names]])
    out = json.loads(capsys.readouterr().out)
    out["exit"] = code
    return out


def test_corrupt_deflate_archive_is_a_diagnostic_not_a_lost_batch(tmp_path, capsys) -> None:
    (tmp_path / "good.dae").write_bytes(GOOD.read_bytes())
    _corrupt_deflate_zae(tmp_path / "bad.zae")
    alone = _inspect(tmp_path, "good.dae", capsys=capsys)
    mixed = _inspect(tmp_path, "good.dae", "bad.zae", capsys=capsys)
    assert mixed["exit"] == 1 and alone["exit"] == 0
    assert mixed["documents"][0] == alone["documents"][0]
    bad = mixed["documents"][1]
    assert [(d["code"], d["file"]) for d in bad["diagnostics"]] == [("FXC006", "bad.zae/doc.dae")]
    assert "decompressing" in bad["diagnostics"][0]["message"]


def test_a_bug_in_one_document_is_that_documents_diagnostic(tmp_path, monkeypatch) -> None:
    """Fault injection: the reader raises for one input; the others resolve as alone."""
    for name in ("a.dae", "b.dae", "c.dae"):
        (tmp_path / name).write_bytes(GOOD.read_bytes())
    alone = resolve_files([tmp_path / "a.dae", tmp_path / "c.dae"], tmp_path)
    real = pipeline.read_document

    def flaky(doc):
        if doc.display == "b.dae":
            raise RecursionError("maximum recursion depth exceeded")
        return real(doc)

    monkeypatch.setattr(pipeline, "read_document", flaky)
    docs = resolve_files([tmp_path / n for n in ("a.dae", "b.dae", "c.dae")], tmp_path)
    assert [d.source for d in docs] == ["a.dae", "b.dae", "c.dae"]
    assert docs[0].materials and not docs[1].materials
    assert (docs[0], docs[2]) == tuple(alone)
    (internal,) = [d for d in docs[1].diagnostics if d.code == "FXC090"]
    assert internal.severity == "error" and internal.file == "b.dae"
    assert "RecursionError" in internal.message


@pytest.mark.parametrize("command", ["inspect", "compile"])
def test_internal_error_exits_1_and_writes_the_rest(tmp_path, monkeypatch, capsys,
                                                    command) -> None:
    for name in ("a.dae", "b.dae"):
        (tmp_path / name).write_bytes(GOOD.read_bytes())
    real = pipeline.read_document
    monkeypatch.setattr(pipeline, "read_document",
                        lambda doc: (_ for _ in ()).throw(KeyError("boom"))
                        if doc.display == "a.dae" else real(doc))
    args = [command, "--root", str(tmp_path), str(tmp_path / "a.dae"), str(tmp_path / "b.dae")]
    if command == "compile":
        args += ["-o", str(tmp_path / "out"), "--target", "glsl"]
    assert main(args) == 1
    captured = capsys.readouterr()
    assert "FXC090" in captured.out + captured.err and "Traceback" not in captured.err
    if command == "compile":
        manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
        a, b = manifest["documents"]
        assert not a["materials"] and b["materials"]
        assert all(m["targets"]["glsl"]["program"] in manifest["programs"]
                   for m in b["materials"])


def test_a_bug_generating_one_material_costs_that_material_only(tmp_path, monkeypatch,
                                                                 capsys) -> None:
    """Fault injection in the generator: FXC090 for one material, every other written."""
    import fxc.compile

    (tmp_path / "a.dae").write_bytes(GOOD.read_bytes())
    real = fxc.compile.generate_parts

    def flaky(material, target):
        if material.id == "mat-glass" and getattr(target, "name", target) == "vulkan":
            raise ZeroDivisionError("boom")
        return real(material, target)

    monkeypatch.setattr(fxc.compile, "generate_parts", flaky)
    out = tmp_path / "out"
    assert main(["compile", "--root", str(tmp_path), str(tmp_path / "a.dae"), "-o",
                 str(out)]) == 1
    err = capsys.readouterr().err
    assert "FXC090" in err and "mat-glass" in err and "ZeroDivisionError" in err
    manifest = json.loads((out / "manifest.json").read_text())
    mats = {m["id"]: m for m in manifest["documents"][0]["materials"]}
    assert "vulkan" not in mats["mat-glass"]["targets"]
    assert mats["mat-glass"]["targets"]["glsl"]["program"] in manifest["programs"]
    others = [m for mid, m in mats.items() if mid != "mat-glass" and m["targets"]]
    assert others and all(m["targets"]["vulkan"]["program"] for m in others)


def test_a_bug_in_the_hand_written_analysis_costs_that_document_only(tmp_path, monkeypatch,
                                                                     capsys) -> None:
    import fxc.programmable.compile as pcompile

    hand = REPO / "examples" / "hand-written-1.5.0.dae"
    for name in ("a.dae", "b.dae"):
        (tmp_path / name).write_bytes(hand.read_bytes())
    real = pcompile._prepare

    def flaky(m):
        if m.origin is not None and m.origin.file == "b.dae":
            raise IndexError("planted")
        return real(m)

    monkeypatch.setattr(pcompile, "_prepare", flaky)
    out = tmp_path / "out"
    assert main(["compile", "--root", str(tmp_path), str(tmp_path / "a.dae"),
                 str(tmp_path / "b.dae"), "-o", str(out), "--target", "glsl"]) == 1
    err = capsys.readouterr().err
    assert "b.dae" in err and "FXC090" in err and "IndexError" in err
    a, b = json.loads((out / "manifest.json").read_text())["documents"]
    assert all(m["targets"]["glsl"]["program"] for m in a["materials"])
    assert any(d["code"] == "FXC090" and d["file"] == "b.dae" for d in b["diagnostics"])
    assert not any(d["code"] == "FXC090" for d in a["diagnostics"])
