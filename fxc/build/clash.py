"""Two documents whose trees would take one place in OUTDIR: the later one is not built.

Why: a tree is where its document lies below the asset root (OUTDIR/<path>/), and the
default root is the input's folder when it lies outside the current one. So
`fxc build /art/chars/hero.dae -o out` and then `fxc build /art/props/hero.dae -o out`
(a script building one document at a time, `fxc.build_assets([doc], OUTDIR)`) both
wrote `out/hero.dae/`: the second replaced the first's manifest and shaders without a
word, the next build of the first replaced them back, and whatever read OUTDIR in
between (an engine's asset table, a packaging step) took one asset's materials for the
other's. FXC092 (trees moved) did not see it: the sources differ.

A tree's state names the document it was built from (its real path and the digest of
its bytes). Its place is taken over without a word when that document is gone (its
tree is stale), when it has the same bytes as the one being built (the same asset in
another checkout: the outputs are the same but for the path the manifest names), or
when it is one of this build's documents too (then it moves, FXC092). Otherwise the
document is not built, error FXC093, and the other's tree stays as it was; the rest of
the batch is built. Give every build of one OUTDIR one asset root that holds all its
documents (`--root`), or build into another OUTDIR.
"""

from __future__ import annotations

import os
from pathlib import Path

from .. import digest
from ..diagnostics import make
from ..inputs import printable_path
from . import DocumentResult, Stale


def other_document(state: dict | None, real: str, source: str | None) -> str | None:
    """The real path of the document whose tree `state` describes (`source`, what
    `_source_of` says of it) where it is not `real`'s and still there with other bytes
    than `real`'s: the place is not free. None where it is (no state, the same document,
    one gone or a folder now, the same bytes)."""
    if state is None or source is None or source == real:
        return None
    if not os.path.lexists(source) or os.path.isdir(source):
        return None
    had = state["deps"][0][digest.NAME] if state["deps"] else None
    try:
        return None if had is not None and digest.of_file(real) == had else source
    except OSError:  # unreadable: the build reports it (FXC003); the place is still taken
        return source


def refused(s: Stale, other: str, state: dict, outdir: Path, root: Path) -> DocumentResult:
    """FXC093 for `s`, a document whose tree place holds `other`'s (its `state`)."""
    was = str(state["config"].get("root"))
    both = os.path.commonpath([was, str(root)])
    d = make("error", "FXC093", f"not built: its tree {printable_path(str(outdir))}/{s.rel}/ "
             f"holds another document's outputs, {printable_path(other)}'s (built with asset "
             f"root {printable_path(was)}; this build's is {printable_path(str(root))}), and "
             "two documents cannot share one; build both under one asset root that holds "
             f"them (--root {printable_path(both)}), or into another OUTDIR", file=s.rel)
    return DocumentResult(s.rel, None, False, 0, (), (d,), built=False)  # the manifest
    # there is the other's: an index naming it would give a reader the wrong materials
