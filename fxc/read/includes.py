"""`#include "file"` directives inside shader text, expanded while the document is read.

GLSL has no #include of its own (glslang refuses one without GL_GOOGLE_include_directive),
but shader code in COLLADA documents uses it, and only the reading stage may touch files.
So the text of a `<code>`, an `<inline>` or an `<include>`d file is split here into
`SourcePiece`s, each with the file and line its text comes from; the later stages join
the pieces with `#line` directives and never see a directive or a path.

Rules:
- `#include "path"` (or `<path>`) resolves relative to the file that holds the directive:
  the document (honouring `xml:base`), or the included file's own place, inside a `.zae`
  archive too. Everything goes through `Document.resolve_resource`, so nothing outside the
  asset root is read (FXC007, reported at the directive's line).
- A file that does not exist or cannot be read is FXC024; a file that includes itself,
  directly or through others, is FXC300. Either way the directive's line is dropped and
  the rest of the text is kept, so the shader still compiles as far as it can.
- Directives inside block comments are not directives. `#include` inside `#if 0` is
  expanded anyway (fxc does not run the preprocessor); that is harmless for existing files.
"""

from __future__ import annotations

import re
from urllib.parse import quote, urljoin

from lxml import etree

from ..document import Document
from ..model import Origin, SourcePiece

MAX_DEPTH = 16
_DIRECTIVE = re.compile(r'^[ \t]*#[ \t]*include[ \t]*(?:"([^"\n]*)"|<([^>\n]*)>)[ \t]*'
                        r'(?://.*|/\*.*\*/[ \t]*)?$')


def shader_file_text(data: bytes) -> str:
    """A shader file's text: UTF-8 (BOM dropped), CRLF and CR line ends made LF.

    XML already normalises the line ends of `<code>`/`<inline>` text; files written on
    Windows would otherwise keep a `\r` that hides `#version` and `#include` directives.
    """
    text = data.decode("utf-8-sig", errors="replace")
    return text.replace("\r\n", "\n").replace("\r", "\n")


def _comment_state(line: str, in_comment: bool) -> bool:
    """Whether a block comment is open at the end of `line`, given the state at its start."""
    i = 0
    while i < len(line):
        if in_comment:
            end = line.find("*/", i)
            if end < 0:
                return True
            in_comment, i = False, end + 2
            continue
        two = line[i:i + 2]
        if two == "//":
            return False
        if two == "/*":
            in_comment, i = True, i + 2
            continue
        i += 1
    return in_comment


def expand(doc: Document, text: str, start: Origin, context: etree._Element | None,
           base: str | None = None, stack: tuple[str, ...] = ()) -> tuple[SourcePiece, ...]:
    """`text` (whose line 0 is `start`) as pieces, its `#include` directives expanded.

    `base` is the URI (relative to the document) of the file that holds `text`, or None
    for text inside the document itself; `stack` the files being expanded (for cycles).
    """
    pieces: list[SourcePiece] = []
    lines = text.split("\n")
    run_start = 0
    in_comment = False
    for k, line in enumerate(lines):
        m = None if in_comment else _DIRECTIVE.match(line)
        in_comment = _comment_state(line, in_comment)
        if m is None:
            continue
        if k > run_start:
            pieces.append(SourcePiece("\n".join(lines[run_start:k]) + "\n",
                                      Origin(start.file, (start.line or 1) + run_start)))
        run_start = k + 1
        where = Origin(start.file, (start.line or 1) + k)
        pieces += _include(doc, m.group(1) if m.group(1) is not None else m.group(2),
                           where, context, base, stack)
    if run_start < len(lines):
        rest = "\n".join(lines[run_start:])
        if rest or not pieces:
            pieces.append(SourcePiece(rest, Origin(start.file, (start.line or 1) + run_start)))
    return tuple(pieces)


def _include(doc: Document, path: str, where: Origin, context: etree._Element | None,
             base: str | None, stack: tuple[str, ...]) -> tuple[SourcePiece, ...]:
    ref = quote(path, safe="/\\:")  # a file path, not a URI: '#', '?', '%' are its own
    uri = urljoin(base, ref) if base else ref
    mark = len(doc.loader.diagnostics)
    res = doc.resolve_resource(uri, context)
    # what resolving said (FXC007 leaving the root, FXC009 odd URIs) belongs to the directive
    for i in range(mark, len(doc.loader.diagnostics)):
        d = doc.loader.diagnostics[i]
        doc.loader.diagnostics[i] = type(d)(d.severity, d.code, f"#include {path!r}: "
                                            f"{d.message}", where.file, where.line, d.path)
    if res.refused:
        return ()
    shown = res.display or path
    if not res.exists:
        doc.diag_at("error", "FXC024", f'#include "{path}": {shown} does not exist', where)
        return ()
    if shown in stack or len(stack) >= MAX_DEPTH:
        chain = " -> ".join((*stack, shown)) if shown in stack else f"{len(stack)} levels"
        doc.diag_at("error", "FXC300", f'#include "{path}" makes a cycle ({chain}); '
                    "directive ignored", where)
        return ()
    try:
        data = shader_file_text(res.read_bytes())
    except OSError as exc:
        doc.diag_at("error", "FXC024", f'#include "{path}": {shown} cannot be read ({exc})',
                    where)
        return ()
    return expand(doc, data, Origin(shown, 1), context, uri, (*stack, shown))
