"""Locating the data directories (`profiles/`, `templates/`) in a checkout or a wheel.

The wheel carries them under `fxc/_data/` (see pyproject's force-include); an editable
install or a plain checkout finds them at the repository's top level. One function, so
that no module guesses paths of its own.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """The directory `name` (e.g. "profiles"), wherever this installation keeps it."""
    for candidate in (_PACKAGE / "_data" / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"fxc data directory {name!r} is missing from this installation")
