"""Where the shared corpus lives, for the tests that read it (it is never copied here)."""

from __future__ import annotations

import csv
from pathlib import Path

SHARED = Path(__file__).resolve().parents[2] / "shared"
CORPUS = SHARED / "corpus"


def corpus_dir() -> Path:
    if not (CORPUS / "pairs.tsv").is_file():
        raise AssertionError(
            f"the shared corpus is missing: expected {CORPUS} beside the checkout "
            "(../shared/corpus); the corpus tests cannot run without it"
        )
    return CORPUS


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
