"""The conformance corpus the tests read, carried in the repository as one archive.

`tests/data/corpus/corpus.tar.xz` (built by `scripts/pack-test-corpus.py` from the
reference corpus, kept outside the repository; see `tests/data/corpus/README.md`) holds
the CTS effect cases, the two RenderMonkey documents, `pairs.tsv` and `MANIFEST.tsv`,
laid out as in the reference corpus, plus `INDEX.json` (every file's size and sha256,
and the number of documents per top-level folder). The `.dae` files are ~34 MB as files
but share most of their bytes, so the archive is ~0.3 MB: committing the files
themselves would bloat every clone for no gain.

`corpus_dir()` unpacks it once into `tests/_output/corpus-<sha256 prefix>/` (git-ignored)
and returns that folder. Unpacking is safe (members must be plain files or folders with
relative paths and no `..`; tarfile's `data` filter where this Python has it) and atomic
(into a temporary sibling, checked against the index, then renamed), so concurrent pytest
processes, or one that was killed halfway, never see a partial corpus. A new archive has
a new hash, hence a new folder: a stale cache can never be read.

`bench/compile_corpus.py` imports this module too: one unpacker, one layout.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import json
import os
import shutil
import tarfile
import tempfile
from pathlib import Path, PurePosixPath

REPO = Path(__file__).resolve().parents[1]
ARCHIVE = REPO / "tests" / "data" / "corpus" / "corpus.tar.xz"
CACHE = REPO / "tests" / "_output"
INDEX = "INDEX.json"  # written into the archive's root by scripts/pack-test-corpus.py


class UnsafeArchive(ValueError):
    """An archive member that could write outside the target folder, or is not data."""


def check_member(member: tarfile.TarInfo) -> PurePosixPath:
    """The member's relative path, or UnsafeArchive.

    Checked before anything is written, on every Python: the `data` filter (3.12, and
    backported to 3.10.12 / 3.11.4) is a second guard where it exists, not the only one.
    Links, devices and fifos are refused outright: the corpus has none, so any is hostile.
    """
    name = member.name
    if not (member.isfile() or member.isdir()):
        raise UnsafeArchive(f"{name!r}: not a regular file or folder")
    path = PurePosixPath(name)
    if (not name or "\\" in name or "\0" in name or path.is_absolute()
            or ".." in path.parts or (path.parts and ":" in path.parts[0])):
        raise UnsafeArchive(f"{name!r}: not a plain relative path")
    return path


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_index(root: Path) -> dict:
    """The archive's `INDEX.json`: {"files": {path: {"bytes", "sha256"}}, "documents":
    {top-level folder: number of .dae files}, ...}."""
    return json.loads((root / INDEX).read_text(encoding="utf-8"))


def _verify(root: Path) -> None:
    """The unpacked tree is exactly what the index lists, byte for byte."""
    index = read_index(root)
    have = {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}
    want = set(index["files"]) | {INDEX}
    if have != want:
        raise UnsafeArchive(f"archive and index disagree: extra {sorted(have - want)[:5]}, "
                            f"missing {sorted(want - have)[:5]}")
    for rel, meta in index["files"].items():
        p = root / rel
        if p.stat().st_size != meta["bytes"] or _sha256(p) != meta["sha256"]:
            raise UnsafeArchive(f"{rel}: content differs from the index")


def unpack(archive: Path, dest: Path) -> Path:
    """Unpack `archive` into `dest` unless already done; returns `dest`.

    `dest` appears only complete: the tree is built in a temporary sibling, verified and
    renamed. If another process renamed its own copy first, ours is thrown away and theirs
    used (same archive, same content). A killed run leaves at most a `.corpus-*` temporary
    folder behind, never a half-filled `dest`.
    """
    if (dest / INDEX).is_file():
        return dest
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
    try:
        tmp.chmod(0o755)  # mkdtemp's 0o700 would survive the rename
        with tarfile.open(archive, "r:xz") as tar:
            members = tar.getmembers()
            seen: set[PurePosixPath] = set()
            for m in members:
                path = check_member(m)
                if path in seen:
                    raise UnsafeArchive(f"{m.name!r}: appears twice")
                seen.add(path)
            if hasattr(tarfile, "data_filter"):
                tar.extractall(tmp, members=members, filter="data")
            else:  # older 3.10/3.11: every member was checked above
                tar.extractall(tmp, members=members)
        _verify(tmp)
        try:
            os.rename(tmp, dest)
        except OSError:
            if not (dest / INDEX).is_file():
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return dest


@functools.cache
def corpus_dir() -> Path:
    """The unpacked corpus, laid out as the reference corpus (`cts/StandardDataSets/...`,
    `glsl/...`, `pairs.tsv`), unpacked on first use."""
    if not ARCHIVE.is_file():
        raise AssertionError(f"the test corpus {ARCHIVE} is missing; rebuild it with "
                             "scripts/pack-test-corpus.py (see tests/data/corpus/README.md)")
    digest = _sha256(ARCHIVE)[:16]
    return unpack(ARCHIVE, CACHE / f"corpus-{digest}")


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
