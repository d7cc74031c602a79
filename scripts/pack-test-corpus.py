#!/usr/bin/env python3
"""Build tests/data/corpus/corpus.tar.xz from the reference corpus folder, reproducibly.

    scripts/pack-test-corpus.py SOURCE           # SOURCE: the reference corpus folder
    scripts/pack-test-corpus.py SOURCE --check   # does the committed archive match it?

SOURCE is named, never assumed: the project reads nothing outside its checkout (the
reference copy lives outside it, only where a maintainer has it).

What goes in (paths relative to SOURCE, layout kept): `pairs.tsv`, `MANIFEST.tsv`,
`README.md`; every file under `cts/` except the `Blessed/` folders (accepted renderings,
which no test reads) and the `judge.py` scripts (the suite's judges: data, not used); every
file under `glsl/` (the RenderMonkey documents). Nothing else; hidden files are skipped.
Plus `INDEX.json`, written here: every file's size and sha256, and the number of `.dae`
documents per top-level folder, which the unpacker (tests/corpus.py) verifies and the
tests count against.

Reproducible: members sorted by path, mtime 0, uid/gid 0, no user or group names, mode
0644, no folder entries, PAX format, xz preset 9e (a 64 MiB dictionary, which spans the
whole ~34 MB of near-identical documents: that is what makes the archive ~0.3 MB). The tar
stream is a pure function of the selected files; `--check` compares that stream, so it
holds even if another liblzma compresses the same stream differently.

Also copies `cts/LICENSE.md` to tests/data/corpus/LICENSE.md, so the licence sits in plain
sight beside the archive as well as inside it.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import lzma
import os
import sys
import tarfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
from corpus import ARCHIVE, INDEX  # noqa: E402  (one definition of the archive's format)

TOP_FILES = ("pairs.tsv", "MANIFEST.tsv", "README.md")
FOLDERS = ("cts", "glsl")
XZ_PRESET = 9 | lzma.PRESET_EXTREME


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
                 "scripts/pack-test-corpus.py; see tests/data/corpus/README.md",
        "documents": documents,
        "files": files,
    }
    return (json.dumps(index, indent=1, sort_keys=True) + "\n").encode()


def tar_stream(source: Path) -> tuple[bytes, dict]:
    """The uncompressed tar of the selection plus its index, and the index as data."""
    names = select(source)
    index = make_index(source, names)
    members = sorted([(n, (source / n).read_bytes()) for n in names] + [(INDEX, index)])
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w", format=tarfile.PAX_FORMAT) as tar:
        for name, data in members:
            info = tarfile.TarInfo(name)
            info.size = len(data)
            info.mtime = 0
            info.mode = 0o644
            info.uid = info.gid = 0
            info.uname = info.gname = ""
            tar.addfile(info, io.BytesIO(data))
    return buf.getvalue(), json.loads(index)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source", type=Path,
                    help="the reference corpus folder (its cts/, glsl/, pairs.tsv layout)")
    ap.add_argument("-o", "--output", type=Path, default=ARCHIVE,
                    help="the archive to write (default: %(default)s)")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if the archive's content differs from SOURCE")
    args = ap.parse_args(argv)
    source = args.source.resolve()
    stream, index = tar_stream(source)

    if args.check:
        current = lzma.decompress(args.output.read_bytes()) if args.output.is_file() else b""
        if current != stream:
            print(f"{args.output} is out of date with {source}: run {sys.argv[0]}",
                  file=sys.stderr)
            return 1
        print(f"{args.output} matches {source}")
        return 0

    packed = lzma.compress(stream, format=lzma.FORMAT_XZ, check=lzma.CHECK_CRC64,
                           preset=XZ_PRESET)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.output.with_name(args.output.name + ".tmp")
    tmp.write_bytes(packed)
    os.replace(tmp, args.output)
    licence = source / "cts" / "LICENSE.md"
    if licence.is_file():
        (args.output.parent / "LICENSE.md").write_bytes(licence.read_bytes())
    print(f"{args.output}: {len(index['files'])} files, documents {index['documents']}, "
          f"{len(stream)} bytes of tar, {len(packed)} bytes packed, "
          f"sha256 {hashlib.sha256(packed).hexdigest()[:16]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
