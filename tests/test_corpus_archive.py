"""The carried corpus archive: packed reproducibly, unpacked safely and atomically.

`tests/corpus.py` unpacks `tests/data/corpus/corpus.tar.xz`, which
`scripts/pack-test-corpus.py` builds; these tests hold both to their promises with small
archives made here, and check the real one against the index the pack script wrote.
"""

from __future__ import annotations

import hashlib
import importlib.util
import io
import lzma
import tarfile
from pathlib import Path

import pytest

import corpus
from corpus import INDEX, UnsafeArchive, all_documents, corpus_dir, read_index, unpack

REPO = Path(__file__).resolve().parents[1]


def _load_pack_script():
    spec = importlib.util.spec_from_file_location(
        "pack_test_corpus", REPO / "scripts" / "pack-test-corpus.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


pack = _load_pack_script()


def fake_corpus(root: Path) -> Path:
    """A miniature reference corpus (the reference corpus's layout), with what the pack
    script must leave out."""
    files = {
        "pairs.tsv": "case_local_path\tcompare\ncts/A/a\tequal\n",
        "MANIFEST.tsv": "local_path\n",
        "cts/LICENSE.md": "licence text\n",
        "cts/A/a/a.dae": "<COLLADA/>\n",
        "cts/A/a/tex/t.png": "png",
        "cts/A/a/judge.py": "print('judge')\n",
        "cts/A/a/Blessed/png/a.png": "blessed",
        "cts/A/b/EFFECT~1.DAE": "<COLLADA/>\n",
        "glsl/g/g.dae": "<COLLADA/>\n",
        "other/ignored.dae": "<COLLADA/>\n",
    }
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root


def hostile_archive(path: Path, name: str, kind: bytes = tarfile.REGTYPE,
                    linkname: str = "") -> Path:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tar:
        ok = tarfile.TarInfo("fine.txt")
        ok.size = 2
        tar.addfile(ok, io.BytesIO(b"ok"))
        bad = tarfile.TarInfo(name)
        bad.type = kind
        bad.linkname = linkname
        data = b"" if kind != tarfile.REGTYPE else b"pwned"
        bad.size = len(data)
        tar.addfile(bad, io.BytesIO(data))
    path.write_bytes(lzma.compress(buf.getvalue()))
    return path


@pytest.fixture
def packed(tmp_path: Path) -> Path:
    source = fake_corpus(tmp_path / "reference" / "corpus")
    out = tmp_path / "data" / "corpus.tar.xz"
    assert pack.main([str(source), "-o", str(out)]) == 0
    return out


# --------------------------------------------------------------------------- safety


@pytest.mark.parametrize("name,kind,linkname", [
    ("../x", tarfile.REGTYPE, ""),
    ("a/../../x", tarfile.REGTYPE, ""),
    ("/tmp/fxc-hostile-x", tarfile.REGTYPE, ""),
    ("C:x", tarfile.REGTYPE, ""),
    ("a\\..\\x", tarfile.REGTYPE, ""),
    ("link", tarfile.SYMTYPE, "../../x"),
    ("hard", tarfile.LNKTYPE, "fine.txt"),
    ("dev", tarfile.CHRTYPE, ""),
])
@pytest.mark.parametrize("data_filter", [True, False], ids=["data-filter", "no-data-filter"])
def test_hostile_member_is_refused_before_anything_is_written(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, name: str, kind: bytes,
        linkname: str, data_filter: bool):
    if not data_filter and hasattr(tarfile, "data_filter"):
        monkeypatch.delattr(tarfile, "data_filter")  # as on 3.10 / 3.11 before the backport
    work = tmp_path / "work"
    work.mkdir()
    archive = hostile_archive(tmp_path / "hostile.tar.xz", name, kind, linkname)
    dest = work / "cache" / "corpus-x"
    with pytest.raises(UnsafeArchive, match="not a"):
        unpack(archive, dest)
    assert not dest.exists()
    assert list(dest.parent.iterdir()) == []  # the temporary folder is gone too
    assert not (tmp_path / "x").exists() and not (work / "x").exists()


def test_duplicate_member_is_refused(tmp_path: Path):
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tar:
        for data in (b"a", b"b"):
            info = tarfile.TarInfo("same.txt")
            info.size = 1
            tar.addfile(info, io.BytesIO(data))
    archive = tmp_path / "dup.tar.xz"
    archive.write_bytes(lzma.compress(buf.getvalue()))
    with pytest.raises(UnsafeArchive, match="twice"):
        unpack(archive, tmp_path / "corpus-x")


def test_content_that_disagrees_with_the_index_is_refused(tmp_path: Path, packed: Path):
    with tarfile.open(packed) as tar:
        members = [(m, tar.extractfile(m).read()) for m in tar.getmembers()]
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tar:
        for m, data in members:
            if m.name == "pairs.tsv":
                data = data.replace(b"equal", b"EQUAL")
            tar.addfile(m, io.BytesIO(data))
    tampered = tmp_path / "tampered.tar.xz"
    tampered.write_bytes(lzma.compress(buf.getvalue()))
    with pytest.raises(UnsafeArchive, match="pairs.tsv"):
        unpack(tampered, tmp_path / "cache" / "corpus-x")
    assert list((tmp_path / "cache").iterdir()) == []


# --------------------------------------------------------------------------- atomicity


def test_interrupted_unpack_leaves_no_corpus(tmp_path: Path, packed: Path,
                                             monkeypatch: pytest.MonkeyPatch):
    def interrupted(root: Path) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(corpus, "_verify", interrupted)
    dest = tmp_path / "cache" / "corpus-x"
    with pytest.raises(KeyboardInterrupt):
        unpack(packed, dest)
    assert list(dest.parent.iterdir()) == []
    monkeypatch.undo()
    assert unpack(packed, dest) == dest and (dest / INDEX).is_file()


def test_losing_the_race_to_another_process_uses_its_copy(tmp_path: Path, packed: Path,
                                                          monkeypatch: pytest.MonkeyPatch):
    real_verify = corpus._verify
    dest = tmp_path / "cache" / "corpus-x"
    raced = []

    def verify_then_other_process_wins(root: Path) -> None:
        real_verify(root)
        if not raced:  # while we verify, "another process" renames its own copy into place
            raced.append(root)
            unpack(packed, dest)

    monkeypatch.setattr(corpus, "_verify", verify_then_other_process_wins)
    assert unpack(packed, dest) == dest
    assert raced
    assert [p.name for p in dest.parent.iterdir()] == ["corpus-x"]
    assert (dest / "cts" / "A" / "a" / "a.dae").is_file()


# --------------------------------------------------------------------------- packing


def test_pack_selects_the_cases_and_leaves_out_judges_and_renderings(tmp_path: Path,
                                                                      packed: Path):
    with tarfile.open(packed) as tar:
        members = tar.getmembers()
    names = [m.name for m in members]
    assert names == sorted(names)
    assert names == ["INDEX.json", "MANIFEST.tsv", "cts/A/a/a.dae", "cts/A/a/tex/t.png",
                     "cts/A/b/EFFECT~1.DAE", "cts/LICENSE.md", "glsl/g/g.dae", "pairs.tsv"]
    assert {(m.mtime, m.uid, m.gid, m.uname, m.gname, m.mode) for m in members} == {
        (0, 0, 0, "", "", 0o644)}
    assert (packed.parent / "LICENSE.md").read_text() == "licence text\n"
    dest = unpack(packed, tmp_path / "corpus-x")
    assert read_index(dest)["documents"] == {"cts": 2, "glsl": 1}


def test_pack_is_reproducible_and_check_sees_changes(tmp_path: Path, packed: Path,
                                                     capsys: pytest.CaptureFixture):
    source = tmp_path / "reference" / "corpus"
    again = tmp_path / "again.tar.xz"
    assert pack.main([str(source), "-o", str(again)]) == 0
    assert again.read_bytes() == packed.read_bytes()
    assert pack.main([str(source), "-o", str(packed), "--check"]) == 0
    (source / "cts" / "A" / "a" / "a.dae").write_text("<COLLADA version='changed'/>\n")
    assert pack.main([str(source), "-o", str(packed), "--check"]) == 1
    assert "out of date" in capsys.readouterr().err


# --------------------------------------------------------------------------- the real one


def test_carried_corpus_matches_its_index():
    root = corpus_dir()
    index = read_index(root)
    docs = all_documents()
    counts = {folder: sum(1 for p in docs if p.relative_to(root).parts[0] == folder)
              for folder in index["documents"]}
    assert counts == index["documents"]
    assert len(docs) == sum(index["documents"].values())
    assert index["documents"]["cts"] > 0 and index["documents"]["glsl"] > 0
    assert (root / "pairs.tsv").is_file() and (root / "cts" / "LICENSE.md").is_file()
    assert not any(p.name == "judge.py" or "Blessed" in p.parts for p in root.rglob("*"))
    assert corpus_dir() == root  # unpacked once per process


def test_carried_corpus_is_keyed_by_the_archive_hash():
    digest = hashlib.sha256(corpus.ARCHIVE.read_bytes()).hexdigest()[:16]
    assert corpus_dir() == corpus.CACHE / f"corpus-{digest}"
