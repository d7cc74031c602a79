"""`--schema`: validate documents against the COLLADA 1.4.1 / 1.5 XSD of their namespace.

The schemas ship with fxc (`fxc.resources.collada_schema`), so validation is offline: the
XSDs import each other by local path and are parsed with entities and network off. Each
XSD is compiled once per process (a compile is most of the cost of a small run), and a
document is validated as the tree fxc already parsed with its safe loader, never parsed
again. The schema is chosen by the root element's namespace (`Document.version` is what
the namespace says), never by the `version=` attribute.
"""

from __future__ import annotations

import functools
import re

from lxml import etree

from ..diagnostics import make
from ..model import Diagnostic

MAX_ERRORS = 100  # per document: a wrong-namespace file would otherwise give thousands
_CLARK = re.compile(r"\{[^}]*\}")


class SchemaUnavailable(Exception):
    """The XSD for a namespace is missing from this installation or does not compile."""


@functools.cache
def compiled(version: str) -> etree.XMLSchema:
    """The compiled XSD for a COLLADA version as its namespace names it (cached)."""
    from ..resources import collada_schema

    try:
        path = collada_schema(version)
        parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                                 huge_tree=False)
        return etree.XMLSchema(etree.parse(str(path), parser))
    except (OSError, ValueError, etree.LxmlError) as exc:
        raise SchemaUnavailable(f"COLLADA {version} schema: {exc}") from None


def validate(root: etree._Element, version: str, file: str,
             column_of: dict[Diagnostic, int]) -> list[Diagnostic]:
    """FXC050 per schema error at its line (columns go into `column_of`); FXC052 when the
    schema cannot be had."""
    try:
        schema = compiled(version)
    except SchemaUnavailable as exc:
        return [make("error", "FXC052", str(exc), file=file)]
    if schema.validate(root.getroottree()):
        return []
    errors = list(schema.error_log)
    out: list[Diagnostic] = []
    for e in errors[:MAX_ERRORS]:
        d = make("error", "FXC050", f"schema: {_CLARK.sub('', e.message)}", file=file,
                 line=e.line or None)
        if e.column:
            column_of[d] = e.column
        out.append(d)
    if len(errors) > MAX_ERRORS:
        out.append(make("error", "FXC050", f"schema: {len(errors) - MAX_ERRORS} more schema "
                        f"errors not shown (first {MAX_ERRORS} reported)", file=file))
    return out
