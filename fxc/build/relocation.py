"""Trees that stay where they are when the asset root moves: a checkout moved or cloned
to another path, an OUTDIR restored from a CI cache onto a runner whose workspace path
is another (GitLab's `/builds/<runner>/<n>/`, Jenkins' `workspace@2`).

A document's outputs depend on what lies below the asset root (the bytes of the files
it reads, at their paths relative to the root) and on the build's configuration, not on
where the root is: a manifest names files relative to it, shaders are named by their
content. Only the state names the root (its paths are absolute, to be stat'ed), and the
depfile names files as the build runs them. So a tree built at root A is the tree a
build at root B writes when everything its document read is at the same place below B
with the same bytes, the configuration is otherwise the same, and nothing ties the
document to A itself:
- a URI or xml:base with an absolute local path (`file:///home/artist/wood.png`, which
  exporters write) reads another file, or none, once the root moves (`Loader`'s
  `absolute_paths`; a Windows or network path, which cannot exist here, does not count);
- a diagnostic that names A would be replayed naming it.

Such a tree is taken over (ccache's `base_dir` for compiler caches, the same idea): its
state is rewritten with its paths moved from A to B and its stamps kept (a file whose
mtime a fresh checkout changed is judged by its digest, as after a `touch`), its depfile
rewritten where its text changes (an unchanged one is left alone, `write_atomic`), its
manifest and shaders left as they are, with their mtimes: a packaging step downstream
sees nothing new. Before, every tree was built again and rewritten ("the asset root
changed"). Any other tree is built again, as before; where its place moved too it is
FXC092's."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import NamedTuple

from ..diagnostics import make
from ..inputs import printable_path
from ..model import Diagnostic


class TakenOver(NamedTuple):
    """A tree an earlier build made at another asset root that this build keeps."""

    k: int  # its document's place among the inputs
    folder: str  # the tree, OUTDIR/<path below the root>
    rel: str  # its path below the root (the index's, the depfile target's)
    state: dict  # its state at this build's root (`moved_state`), to write
    was: str  # the asset root it was built at


def moved_state(state: dict, config: dict) -> dict | None:
    """`state` as this build (`config`: its configuration, `fxc.build._config`) would have
    written it for the same files below its root; None where the tree cannot be taken
    over: the root did not move, or something else of the configuration changed, or the
    document named an absolute path, or a file it read (or looked for) lay outside the old
    root, or one of its diagnostics names that root. Whether the files are still the same
    is for the caller to ask, with the state this returns (`fxc.build._why_stale`)."""
    was = state["config"]
    old, new = was.get("root"), config["root"]
    if (old == new or not isinstance(old, str) or {**was, "root": new} != config
            or state.get("absolute_paths") is not False):
        return None
    if any(old in d["message"] or old in (d["file"] or "") for d in state["diagnostics"]):
        return None
    deps = [{**d, "path": at_root(d["path"], old, new)} for d in state["deps"]]
    missing = [at_root(p, old, new) for p in state["missing"]]
    if any(d["path"] is None for d in deps) or None in missing:
        return None
    return {**state, "config": config, "deps": deps, "missing": missing}


def at_root(path: str, was: str, root: str) -> str | None:
    """`path`, below the asset root `was`, at its place below `root`; None where it lies
    outside `was` or the two are one (a tree whose document is there is not gone, for a
    partial build after the move: `fxc.build._deleted`)."""
    before, after = _inside(was), _inside(root)
    return after + path[len(before):] if path.startswith(before) and before != after \
        else None


def _inside(root: str) -> str:
    return root.rstrip("/") + "/"


def take_over(taken: Iterable[TakenOver], outdir: Path) -> dict[int, Diagnostic]:
    """Write each taken-over tree's depfile (where its text changes) and then its state;
    the FXC117 of a depfile that could not be written, by its document's input place. A
    state that cannot be written is left as it was: the next build takes the tree over
    again."""
    from .. import depfile
    from ..atomic import write_atomic
    from . import STATE, state_bytes, write_tree_depfile

    outdir_run = depfile.as_run(outdir)
    failed: dict[int, Diagnostic] = {}
    for t in taken:
        unwritten = write_tree_depfile(t.folder, outdir_run, t.rel,
                                       [d["path"] for d in t.state["deps"]])
        if unwritten is not None:
            failed[t.k] = unwritten
            continue  # its old state stays: the next build tries again
        try:
            write_atomic(os.path.join(t.folder, STATE), state_bytes(t.state))
        except OSError:
            pass
    return failed


def taken_note(outdir: Path, root: Path, taken: Iterable[TakenOver]) -> Diagnostic | None:
    """FXC094 (info): how many trees this build took over, from which asset roots."""
    roots: dict[str, int] = {}
    for t in taken:
        roots[t.was] = roots.get(t.was, 0) + 1
    if not roots:
        return None
    was = ", ".join(printable_path(r) for r in sorted(roots))
    return make("info", "FXC094", f"{sum(roots.values())} document tree(s) taken over from "
                f"asset root {was}: their files are the same at the same places below this "
                f"build's root, {printable_path(str(root))}, so nothing was built again for "
                "them; their states and depfiles now name it", file=str(outdir))
