"""The document trees builds made in OUTDIR, recorded so that a build need not walk OUTDIR
to find the trees of deleted documents.

Why: `fxc build` removes the tree of a document whose source is gone, and only an
earlier build knows that tree. It found them by walking OUTDIR for state files, every
build, a no-change one too: for the CTS corpus twelve times over (5,136 documents,
17,500 folders), a third of a no-change build's time. The record is the walk's answer,
kept: `OUTDIR/.fxc-trees.json`, the folders (relative to OUTDIR) that hold a tree, the
union over every build into OUTDIR, partial ones included.

Written ahead: a build adds its inputs' folders before it builds any, so a build killed
part-way has recorded every tree it may have made. It holds more than the trees there
are, never fewer (a folder without a state is dropped when met). Where it is missing
(an OUTDIR of an older fxc, or a copy without hidden files) or unreadable, the walk
gives it again. A tree copied into OUTDIR by hand is not in it: it is left alone.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path

from .. import json_text
from ..atomic import write_atomic

RECORD = ".fxc-trees.json"
FORMAT = "fxc-build-trees"
VERSION = 1


def read(outdir: Path) -> set[str] | None:
    """The recorded tree folders, relative to `outdir`; None where there is no record to
    trust (then `walk` finds them)."""
    try:
        with open(os.path.join(outdir, RECORD), "rb") as f:
            data = json.loads(f.read())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != FORMAT or \
            data.get("version") != VERSION or not isinstance(data.get("trees"), list):
        return None
    trees = data["trees"]
    return set(trees) if all(isinstance(t, str) for t in trees) else None


def write(outdir: Path, trees: Iterable[str]) -> None:
    """Record `trees` (OSError: a build that cannot write OUTDIR reports its own writes)."""
    body = json_text.compact_ascii({"format": FORMAT, "version": VERSION,
                                    "trees": sorted(trees)})
    write_atomic(os.path.join(outdir, RECORD), body.encode() + b"\n")


def walk(outdir: Path, state: str) -> set[str]:
    """Every folder below `outdir` that holds a file named `state`, relative to it."""
    top = os.fspath(outdir)
    return {os.path.relpath(here, top) for here, _dirs, files in os.walk(top)
            if state in files}
