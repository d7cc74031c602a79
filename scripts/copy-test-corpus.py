#!/usr/bin/env python3
"""Copy the tests' corpus from the reference corpus folder into tests/data/corpus/tree/.

    scripts/copy-test-corpus.py SOURCE           # SOURCE: the reference corpus folder
    scripts/copy-test-corpus.py SOURCE --check   # does the committed tree match it?

SOURCE is named, never assumed: the project reads nothing outside its checkout (the
reference copy lives outside it, only where a maintainer has it).

What goes in (paths relative to SOURCE, layout kept): `pairs.tsv`, `MANIFEST.tsv`,
`README.md`; every file under `cts/` except the `Blessed/` folders (accepted renderings,
which no test reads) and the `judge.py` scripts (the suite's judges: data, not used); every
file under `glsl/` (the RenderMonkey documents). Nothing else; hidden files are skipped.
Plus `INDEX.json`, written here: every file's size and sha256, and the number of `.dae`
documents per top-level folder, which tests/corpus.py checks the tree against and the
tests count with. A file of the tree that is no longer selected is removed; the result is
a pure function of the selected files, so `--check` compares bytes.

Also copies `cts/LICENSE.md` to tests/data/corpus/LICENSE.md, so the licence sits in plain
sight beside the tree as well as inside it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
from corpus import INDEX, TREE  # noqa: E402  (one definition of the tree's format)

TOP_FILES = ("pairs.tsv", "MANIFEST.tsv", "README.md")
FOLDERS = ("cts", "glsl")


def select(source: Path) -> list[str]:
    """The relative POSIX paths to carry, sorted."""
    names = [n for n in TOP_FILES if (source / n).is_file()]
    for folder in FOLDERS:
        base = source / folder
        if not base.is_dir():
            raise SystemExit(f"{base} is missing: is {source} a reference corpus folder?")
        for dirpath, dirnames, filenames in os.walk(base):
            dirnames[:] = [d for d in dirnames if d != "Blessed" and not d.startswith(".")]
            for f in filenames:
                if f == "judge.py" or f.startswith("."):
                    continue
                names.append((Path(dirpath) / f).relative_to(source).as_posix())
    if INDEX in names:
        raise SystemExit(f"{source / INDEX} exists: that name is reserved for the index")
    return sorted(names)


def make_index(source: Path, names: list[str]) -> bytes:
    files = {}
    for n in names:
        data = (source / n).read_bytes()
        files[n] = {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    documents = {f: sum(1 for n in names if n.startswith(f"{f}/") and n.lower().endswith(".dae"))
                 for f in FOLDERS}
    index = {
        "format": 1,
        "about": "fxc test corpus: a selection of the reference corpus (the COLLADA "
                 "conformance suite's effect cases and more), made by "
                 "scripts/copy-test-corpus.py; see tests/data/corpus/README.md",
        "documents": documents,
        "files": files,
    }
    return (json.dumps(index, indent=1, sort_keys=True) + "\n").encode()


def wanted(source: Path) -> dict[str, bytes]:
    """Every file of the tree, relative POSIX path -> bytes: the selection and its index."""
    names = select(source)
    out = {n: (source / n).read_bytes() for n in names}
    out[INDEX] = make_index(source, names)
    return out


def _current(tree: Path) -> dict[str, Path]:
    if not tree.is_dir():
        return {}
    return {p.relative_to(tree).as_posix(): p for p in tree.rglob("*") if p.is_file()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source", type=Path,
                    help="the reference corpus folder (its cts/, glsl/, pairs.tsv layout)")
    ap.add_argument("-o", "--output", type=Path, default=TREE,
                    help="the tree to write (default: %(default)s)")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if the tree's content differs from SOURCE")
    args = ap.parse_args(argv)
    source, tree = args.source.resolve(), args.output
    files, have = wanted(source), _current(tree)

    if args.check:
        stale = sorted(set(have) ^ set(files))
        stale += sorted(n for n in set(have) & set(files) if have[n].read_bytes() != files[n])
        if stale:
            print(f"{tree} is out of date with {source} ({len(stale)} file(s), first "
                  f"{stale[0]}): run {sys.argv[0]}", file=sys.stderr)
            return 1
        print(f"{tree} matches {source}")
        return 0

    for rel in sorted(set(have) - set(files)):
        have[rel].unlink()
    for folder in sorted((p for p in tree.rglob("*") if p.is_dir()), reverse=True):
        if not any(folder.iterdir()):
            folder.rmdir()
    for rel, data in files.items():
        path = tree / rel
        if have.get(rel) is None or path.read_bytes() != data:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
    licence = source / "cts" / "LICENSE.md"
    if licence.is_file():
        (tree.parent / "LICENSE.md").write_bytes(licence.read_bytes())
    index = json.loads(files[INDEX])
    print(f"{tree}: {len(index['files'])} files, documents {index['documents']}, "
          f"{sum(map(len, files.values()))} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
