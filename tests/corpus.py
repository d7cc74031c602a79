"""The conformance corpus the tests read, carried in the repository as plain files.

`tests/data/corpus/tree/` (copied by `scripts/copy-test-corpus.py` from the reference
corpus, kept outside the repository; see `tests/data/corpus/README.md`) holds the CTS
effect cases, the two RenderMonkey documents, `pairs.tsv` and `MANIFEST.tsv`, laid out
as in the reference corpus, plus `INDEX.json` (every file's size and sha256, and the
number of documents per top-level folder). The tests read that folder where it is: the
files are tracked like any other test data (git's packs delta-compress the near-identical
documents to ~0.5 MB), so a clone holds them, a change to them shows in `git diff`, and
nothing is unpacked or copied before a test can read them.

`bench/` imports this module too: one corpus, one layout.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import json
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TREE = REPO / "tests" / "data" / "corpus" / "tree"
INDEX = "INDEX.json"  # written into the tree's root by scripts/copy-test-corpus.py


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_index(root: Path) -> dict:
    """The tree's `INDEX.json`: {"files": {path: {"bytes", "sha256"}}, "documents":
    {top-level folder: number of .dae files}, ...}."""
    return json.loads((root / INDEX).read_text(encoding="utf-8"))


def differences(root: Path) -> list[str]:
    """How the tree at `root` differs from its index, file by file (empty: not at all)."""
    index = read_index(root)
    have = {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}
    want = set(index["files"]) | {INDEX}
    out = [f"extra {rel}" for rel in sorted(have - want)]
    out += [f"missing {rel}" for rel in sorted(want - have)]
    for rel in sorted(have & set(index["files"])):
        meta, p = index["files"][rel], root / rel
        if p.stat().st_size != meta["bytes"] or _sha256(p) != meta["sha256"]:
            out.append(f"changed {rel}")
    return out


@functools.cache
def corpus_dir() -> Path:
    """The corpus, laid out as the reference corpus (`cts/StandardDataSets/...`,
    `glsl/...`, `pairs.tsv`)."""
    if not (TREE / INDEX).is_file():
        raise AssertionError(f"the test corpus {TREE} is missing; copy it with "
                             "scripts/copy-test-corpus.py (see tests/data/corpus/README.md)")
    return TREE


def all_documents() -> list[Path]:
    root = corpus_dir()
    return sorted(p for p in root.rglob("*") if p.suffix.lower() == ".dae" and p.is_file())


def case_document(case_dir: str) -> Path:
    """The `.dae` of a case folder named in pairs.tsv (the one named like the folder)."""
    folder = corpus_dir() / case_dir
    named = folder / f"{folder.name}.dae"
    if named.is_file():
        return named
    docs = sorted(p for p in folder.iterdir() if p.suffix.lower() == ".dae")
    if len(docs) != 1:
        raise AssertionError(f"case folder {folder} holds {len(docs)} documents")
    return docs[0]


def pairs() -> list[dict]:
    with open(corpus_dir() / "pairs.tsv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f, delimiter="\t"))
