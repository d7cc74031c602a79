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
- Bounded (fxc.limits): include depth, directives expanded and bytes after expansion per
  source, and bytes included per document. 16 files each including the next four times
  would otherwise expand 4^15 times; a 1 MiB file included 2,000 times would take gigabytes.
  Past a limit the directive is dropped with FXC028 at its line, and so is every later one
  of that source: the text as far as it got is what glslang sees, and the material fails.
- A user `#line` directive is blanked with FXC320: fxc writes its own `#line`s to map
  glslang's messages to the `.dae`, and a user one would shift every later line number.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from urllib.parse import quote, urljoin

from lxml import etree

from ..document import Document, Resource, over
from ..limits import Limits
from ..model import Origin, SourcePiece

_LINE = re.compile(r"^[ \t]*#[ \t]*line\b")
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


@dataclass
class Budget:
    """What one shader source has spent so far: directives expanded and bytes of text.

    `spent` is set once a limit was hit, so that one diagnostic says so and every later
    directive of the source is dropped without another.
    """

    limits: Limits
    includes: int = 0
    bytes: int = 0
    spent: bool = False


def _refuse(doc: Document, budget: Budget, message: str, where: Origin) -> tuple:
    if not budget.spent:
        # at the directive, which may be in a shared included file: then the document
        # whose source it was is named too (a batch's log lists many documents)
        of = "" if where.file == doc.display else f", in a source of {doc.display}"
        doc.diag_at("error", "FXC028", f"{message}{of}; this and later #include directives "
                    "of the source are not expanded", where)
    budget.spent = True
    return ()


def expand(doc: Document, text: str, start: Origin, context: etree._Element | None,
           base: str | None = None, stack: tuple[str, ...] = (),
           budget: Budget | None = None) -> tuple[SourcePiece, ...]:
    """`text` (whose line 0 is `start`) as pieces, its `#include` directives expanded.

    `base` is the URI (relative to the document) of the file that holds `text`, or None
    for text inside the document itself; `stack` the files being expanded (for cycles);
    `budget` what the source this text belongs to has spent (a new one: `text` is a
    whole source).
    """
    if budget is None:
        budget = Budget(doc.loader.limits, bytes=len(text))
        if budget.bytes > budget.limits.shader_source_bytes:
            doc.diag_at("error", "FXC028", over("the shader source", budget.bytes,
                                                "shader_source_bytes",
                                                budget.limits.shader_source_bytes)
                        + "; not compiled", start)
            return (SourcePiece("", start),)
    pieces: list[SourcePiece] = []
    lines = text.split("\n")
    run_start = 0
    in_comment = False
    for k, line in enumerate(lines):
        m = None if in_comment else _DIRECTIVE.match(line)
        if m is None and not in_comment and _LINE.match(line):
            doc.diag_at("warning", "FXC320", f"{line.strip()[:60]!r}: a #line directive of "
                        "the shader's own would shift the lines of glslang's messages; "
                        "removed (fxc maps lines to the .dae itself)",
                        Origin(start.file, (start.line or 1) + k))
            lines[k] = ""
            continue
        in_comment = _comment_state(line, in_comment)
        if m is None:
            continue
        if k > run_start:
            pieces.append(SourcePiece("\n".join(lines[run_start:k]) + "\n",
                                      Origin(start.file, (start.line or 1) + run_start)))
        run_start = k + 1
        where = Origin(start.file, (start.line or 1) + k)
        pieces += _include(doc, m.group(1) if m.group(1) is not None else m.group(2),
                           where, context, base, stack, budget)
    if run_start < len(lines):
        rest = "\n".join(lines[run_start:])
        if rest or not pieces:
            pieces.append(SourcePiece(rest, Origin(start.file, (start.line or 1) + run_start)))
    return tuple(pieces)


def read_limited(doc: Document, res: Resource, shown: str, budget: Budget, where: Origin
                 ) -> str | None:
    """An included file's text, if the source's and the document's budgets allow it (None
    after FXC028); its size is checked before a byte of it is read or inflated."""
    lim = budget.limits
    size = res.size()
    if budget.bytes + size > lim.shader_source_bytes:
        why = over("the source", budget.bytes + size, "shader_source_bytes",
                   lim.shader_source_bytes)
        _refuse(doc, budget, f"including {shown}: {why}", where)
        return None
    spent = doc.loader.include_bytes.get(doc._loc, 0)
    if spent + size > lim.document_include_bytes:
        why = over("the files the document includes", spent + size,
                   "document_include_bytes", lim.document_include_bytes)
        _refuse(doc, budget, f"including {shown}: {why}", where)
        return None
    doc.loader.include_bytes[doc._loc] = spent + size
    text = shader_file_text(res.read_bytes())
    budget.bytes += len(text)
    return text


def _include(doc: Document, path: str, where: Origin, context: etree._Element | None,
             base: str | None, stack: tuple[str, ...], budget: Budget
             ) -> tuple[SourcePiece, ...]:
    if budget.spent:
        return ()
    lim = budget.limits
    budget.includes += 1
    if budget.includes > lim.include_count:
        return _refuse(doc, budget, f"#include \"{path}\": more than {lim.include_count} "
                       "#include directives expanded for one source (limit include_count)",
                       where)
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
    if shown in stack:
        chain = " -> ".join((*stack, shown))
        doc.diag_at("error", "FXC300", f'#include "{path}" makes a cycle ({chain}); '
                    "directive ignored", where)
        return ()
    if len(stack) >= lim.include_depth:
        return _refuse(doc, budget, f'#include "{path}": includes nested more than '
                       f"{lim.include_depth} deep (limit include_depth)", where)
    try:
        data = read_limited(doc, res, shown, budget, where)
    except OSError as exc:
        doc.diag_at("error", "FXC024", f'#include "{path}": {shown} cannot be read ({exc})',
                    where)
        return ()
    if data is None:
        return ()
    return expand(doc, data, Origin(shown, 1), context, uri, (*stack, shown), budget)
