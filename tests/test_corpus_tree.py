"""The carried corpus: copied from the reference corpus by a script, checked by its index.

`scripts/copy-test-corpus.py` writes `tests/data/corpus/tree/` (the selection and its
`INDEX.json`); these tests hold the script to its promises on a small corpus made here,
and the real tree to the index it wrote.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

import corpus
from corpus import INDEX, all_documents, corpus_dir, differences, read_index

REPO = Path(__file__).resolve().parents[1]


def _load_copy_script():
    spec = importlib.util.spec_from_file_location(
        "copy_test_corpus", REPO / "scripts" / "copy-test-corpus.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


copy = _load_copy_script()


def fake_corpus(root: Path) -> Path:
    """A miniature reference corpus (the reference corpus's layout), with what the copy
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


def _files(tree: Path) -> list[str]:
    return sorted(p.relative_to(tree).as_posix() for p in tree.rglob("*") if p.is_file())


@pytest.fixture
def copied(tmp_path: Path) -> Path:
    source = fake_corpus(tmp_path / "reference" / "corpus")
    tree = tmp_path / "data" / "tree"
    assert copy.main([str(source), "-o", str(tree)]) == 0
    return tree


def test_copy_selects_the_cases_and_leaves_out_judges_and_renderings(copied: Path):
    assert _files(copied) == ["INDEX.json", "MANIFEST.tsv", "cts/A/a/a.dae",
                              "cts/A/a/tex/t.png", "cts/A/b/EFFECT~1.DAE", "cts/LICENSE.md",
                              "glsl/g/g.dae", "pairs.tsv"]
    assert (copied.parent / "LICENSE.md").read_text() == "licence text\n"
    index = read_index(copied)
    assert index["documents"] == {"cts": 2, "glsl": 1}
    assert set(index["files"]) == set(_files(copied)) - {INDEX}
    assert differences(copied) == []


def test_copy_again_removes_what_left_the_selection(tmp_path: Path, copied: Path):
    source = tmp_path / "reference" / "corpus"
    (source / "cts" / "A" / "b" / "EFFECT~1.DAE").unlink()
    (copied / "cts" / "A" / "stray.txt").write_text("not selected")
    assert copy.main([str(source), "-o", str(copied)]) == 0
    assert "cts/A/b/EFFECT~1.DAE" not in _files(copied)
    assert "cts/A/stray.txt" not in _files(copied) and not (copied / "cts/A/b").exists()
    assert read_index(copied)["documents"] == {"cts": 1, "glsl": 1}
    assert differences(copied) == []


def test_check_sees_every_kind_of_change(tmp_path: Path, copied: Path,
                                         capsys: pytest.CaptureFixture):
    source = tmp_path / "reference" / "corpus"
    assert copy.main([str(source), "-o", str(copied), "--check"]) == 0
    doc = copied / "cts" / "A" / "a" / "a.dae"
    for change in ("edit", "extra", "missing"):
        before = doc.read_bytes()
        if change == "edit":
            doc.write_text("<COLLADA version='changed'/>\n")
        elif change == "extra":
            (copied / "extra.dae").write_text("<COLLADA/>\n")
        else:
            doc.unlink()
        assert copy.main([str(source), "-o", str(copied), "--check"]) == 1, change
        assert "out of date" in capsys.readouterr().err
        assert differences(copied), change  # the index sees it too
        (copied / "extra.dae").unlink(missing_ok=True)
        doc.write_bytes(before)
    assert copy.main([str(source), "-o", str(copied), "--check"]) == 0


def test_differences_names_each_file(copied: Path):
    (copied / "pairs.tsv").write_text("changed\n")
    (copied / "glsl" / "g" / "g.dae").unlink()
    (copied / "new.txt").write_text("x")
    assert differences(copied) == ["extra new.txt", "missing glsl/g/g.dae",
                                   "changed pairs.tsv"]


# --------------------------------------------------------------------------- the real one


def test_carried_corpus_matches_its_index():
    root = corpus_dir()
    assert root == corpus.TREE and root.is_relative_to(REPO)  # inside the repository
    assert differences(root) == []
    index = read_index(root)
    docs = all_documents()
    counts = {folder: sum(1 for p in docs if p.relative_to(root).parts[0] == folder)
              for folder in index["documents"]}
    assert counts == index["documents"]
    assert len(docs) == sum(index["documents"].values())
    assert index["documents"]["cts"] > 0 and index["documents"]["glsl"] > 0
    assert (root / "pairs.tsv").is_file() and (root / "cts" / "LICENSE.md").is_file()
    assert not any(p.name == "judge.py" or "Blessed" in p.parts for p in root.rglob("*"))
    assert json.loads((root / INDEX).read_text())["format"] == 1
