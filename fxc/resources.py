"""Locating the data directories (`profiles/`, `templates/`, `schemas/`) in a checkout or a wheel.

The wheel carries them under `fxc/_data/` (see pyproject's force-include); an editable
install or a plain checkout finds them at the repository's top level. One function, so
that no module guesses paths of its own.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


@cache  # an installation does not move while it runs; a build asks once per template
def data_dir(name: str) -> Path:
    """The directory `name` (e.g. "profiles"), wherever this installation keeps it."""
    for candidate in (_PACKAGE / "_data" / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"fxc data directory {name!r} is missing from this installation")


# The COLLADA XSD per document version (the values of `fxc.document.NAMESPACES`, so the
# choice follows the root element's namespace, never the `version` attribute alone).
_COLLADA_SCHEMAS = {"1.4.1": "collada_schema_1_4_1.xsd", "1.5.0": "collada_schema_1_5.xsd"}


def collada_schema(version: str) -> Path:
    """The XSD for COLLADA `version` ("1.4.1" or "1.5.0", as `fxc.document.NAMESPACES`
    maps a namespace), from the shipped `schemas/` folder.

    The files import `xml.xsd` by a relative path, so callers must parse them from this
    path (not from a copy of the text), which keeps validation offline.
    """
    try:
        name = _COLLADA_SCHEMAS[version]
    except KeyError:
        raise ValueError(f"no COLLADA schema for version {version!r}") from None
    path = data_dir("schemas") / name
    if not path.is_file():
        raise FileNotFoundError(f"fxc schema {name!r} is missing from this installation")
    return path
