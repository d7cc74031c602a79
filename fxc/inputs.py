"""Which files a command reads, and under which asset root: one rule for the CLI and the
Python API (fxc.api re-exports both functions), kept light so `fxc inspect` starts fast."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

from .document import default_root

DOCUMENT_SUFFIXES = (".dae", ".zae")


def find_inputs(given: Iterable[str | Path]) -> list[Path]:
    """The input paths, a folder standing for the .dae/.zae files below it (any case).

    An asset build points fxc at its asset folder; the files are taken in sorted path
    order, hidden folders skipped, so that outputs and diagnostics keep a stable order
    however the file system lists them. ValueError for a folder without documents.
    """
    out: list[Path] = []
    for g in given:
        p = Path(g)
        if not p.is_dir():
            out.append(p)
            continue
        found = sorted(f for f in p.rglob("*") if f.suffix.lower() in DOCUMENT_SUFFIXES
                       and f.is_file() and not any(part.startswith(".") for part in
                                                   f.relative_to(p).parts))
        if not found:
            raise ValueError(f"{g}: a folder without .dae or .zae files")
        out += found
    return out


def asset_root(given: Sequence[str | Path], root: str | Path | None = None) -> Path:
    """The asset root: `root` if given (it must be a folder), else the default (the cwd,
    or the inputs' common folder when they lie outside it). ValueError otherwise."""
    if root is not None:
        r = Path(root)
        if not r.is_dir():
            raise ValueError(f"--root {root}: not a directory")
        return r.resolve()
    return default_root([Path(g) for g in given], Path.cwd())  # folders as given
