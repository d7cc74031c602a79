"""`fxc build --dry-run`: what a build would do, found the way a build finds it, with
nothing written (as `ninja -n`, `make -n`): no OUTDIR made, no lock taken, no document
parsed (a file whose stamp changed is hashed, as a build judges it), the cache untouched.

A dry run is the same scan as a build's (`fxc.build._scan`: each document's state, its
files' sizes, times and hashes) and the same question about trees whose documents are
gone (`fxc.build._deleted`), so its answer is the build's: a document it lists is one
the build would read again, for the reason `--explain` gives. Its exit status answers
"is OUTDIR up to date?" for a CI job that keeps outputs (as `make -q`): 0 when a build
would do nothing, 1 when it would build or remove something, or refuse a document
(FXC093: another document's tree is at its place)."""

from __future__ import annotations

import errno
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..inputs import printable_path
from ..real_paths import RealPaths
from . import (
    DocumentResult,
    _config,
    _deleted,
    _known_trees,
    _scan,
    _shown,
    _source_of,
    refuse_preview_folder,
    refuse_root_outdir,
)


@dataclass(frozen=True)
class BuildPlan:
    """What a build of OUTDIR would do now."""

    documents: int  # the documents the inputs name (a link to one counted once)
    stale: tuple[tuple[str, str], ...]  # (document as the index names it, why), input order
    removed: tuple[tuple[str, str], ...]  # (tree, as OUTDIR/..., why it would go)
    refused: tuple[DocumentResult, ...]  # not built: FXC093, another's tree at its place
    #: (document, the asset root its tree was built at): kept, up to date, its state and
    #: depfile rewritten for this root (`fxc.build.relocation`): nothing built
    taken_over: tuple[tuple[str, str], ...] = ()

    @property
    def up_to_date(self) -> bool:
        """Whether a build would neither build, remove nor refuse anything (a tree it
        takes over from another asset root is up to date: only its state is rewritten)."""
        return not (self.stale or self.removed or self.refused)


def plan(inputs: Sequence[Path], outdir: Path, root: Path,
         targets: Sequence[str] = ("glsl", "gles2", "vulkan")) -> BuildPlan:
    """What `fxc.build.build(inputs, outdir, root, targets)` would do now. ValueError where
    OUTDIR is the asset root (as the build); OSError where OUTDIR is a file."""
    root = Path(root).resolve()
    outdir = Path(outdir)
    targets = list(dict.fromkeys(targets))
    refuse_root_outdir(outdir, root)
    refuse_preview_folder(outdir)
    had_outdir = outdir.is_dir()
    if outdir.exists() and not had_outdir:
        raise NotADirectoryError(errno.ENOTDIR, "exists and is not a folder", str(outdir))
    results: dict[int, DocumentResult] = {}
    why: list[tuple[str, str]] = []

    def finished(k: int, res: DocumentResult) -> None:
        results[k] = res

    config = _config(root, targets)
    stale, _new, folders, taken = _scan(inputs, outdir, root, config, finished,
                                        RealPaths(), states=had_outdir,
                                        explain=lambda rel, reason: why.append((rel, reason)))
    removed: list[tuple[str, str]] = []
    if had_outdir:
        built = set(folders.values())
        known = _known_trees(outdir, True)[1]
        for folder, state in _deleted(outdir, folders, known, root)[1]:
            real = _source_of(state)
            source = _shown(real or "?", config)
            removed.append((printable_path(str(folder)), f"{source} is built at another "
                            "place now (another asset root)" if real in built
                            else f"its document {source} is gone"))
    refused = tuple(r for r in results.values() if any(d.code == "FXC093"
                                                       for d in r.diagnostics))
    return BuildPlan(len(results) + len(stale), tuple(why), tuple(removed), refused,
                     tuple((t.rel, t.was) for t in taken))
