"""`fxc build --depfile FILE`: one depfile for a whole build, so that a build engine runs
the whole asset tree as one edge (`OUTDIR/index.json` its output) and fxc's own
incremental build does the rest.

Why: a Ninja or Make edge per document (`fxc compile --depfile`) starts a process per
document, 0.1-0.3 s each before any work: measured, the CTS corpus's 430 documents as
430 Ninja edges took 53-56 s with `-j 2` (a warm cache or none), where `fxc build` takes
1.2 s cold and 0.2 s with nothing changed. One edge keeps the build engine's part (run
it only when an input changed, order it before what packages OUTDIR) at fxc build's
speed.

What it lists: every file any document read (each document's depfile, in input order,
each file once), then every folder the inputs' walk listed: a document added to or
removed from a folder changes that folder's mtime, so the engine runs the build again
and it builds the new document's tree or removes the old one's. The target is
OUTDIR/index.json, touched after each build (`fxc compile --depfile` touches its
manifest): fxc leaves an index whose bytes did not change alone, and an engine comparing
mtimes would take it for older than the file just edited and run the build every time.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..diagnostics import not_written
from ..model import Diagnostic


@dataclass(frozen=True)
class BuildDepfile:
    """Where the build's depfile goes, and the folders the inputs' walk listed."""

    path: Path
    folders: tuple[str, ...] = ()


def write(asked: BuildDepfile, outdir: Path, trees: dict[str, str],
          states: dict[str, dict]) -> Diagnostic | None:
    """Write the depfile of a build whose document trees are `trees` (each folder with
    its document's real path, in input order), then touch the index; `states`: the
    states the build already read (the documents that were up to date), by tree folder;
    the others are read here. The FXC117 of a depfile that could not be written, or
    None."""
    from .. import depfile
    from . import INDEX

    files: list[str] = []  # text, not Path: a build of 5,136 documents names 21,000
    for folder, real in trees.items():
        files += _deps(states.get(folder) or _state_at(folder), real)
    # not stat'ed again: each was there when its document was judged or built just now (a
    # file deleted since makes the engine run the build once more, which leaves it out)
    try:
        depfile.write_checked(asked.path, depfile.as_run(outdir / INDEX),
                              [*files, *asked.folders])
    except (depfile.DepfileError, OSError) as exc:
        return not_written(asked.path, exc, "the depfile")
    if os.path.exists(outdir / INDEX):
        depfile.touch(outdir / INDEX)
    return None


def _state_at(folder: str) -> dict | None:
    from . import STATE, _read_state

    return _read_state(f"{folder}/{STATE}")


def _deps(state: dict | None, real: str) -> Sequence[str]:
    """The files a document read, as its state has them; the document alone where there
    is no state of its own (not written, or another document's tree at its place)."""
    from . import _source_of

    if state is None or _source_of(state) != real:
        return [real] if os.path.isfile(real) else []
    return [d["path"] for d in state["deps"]]
