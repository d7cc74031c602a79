"""A shader stage's source, assembled from its COLLADA pieces with `#line` directives.

A stage's text is the `<import>`ed `<code>`/`<include>` blocks and `<inline>` texts of its
`<sources>` (1.5) or the `<code>` its `<name source>` names (1.4.1), each already split into
pieces by the reader (`#include` expanded). Every piece is preceded by `#line L K`: K is a
source-string number standing for the piece's file (1, 2, ... in order of first use; 0 is
text fxc writes itself) and L its first line, so glslang's messages (`ERROR: K:L: ...`)
name the `.dae` (or included file) and line directly, and so does any GL driver that
compiles the emitted file later.

`#line L` means "the next line is L" in GLSL ES (every version) and from GLSL 3.30 on, and
"the next line is L + 1" in desktop GLSL before 3.30 — glslang's rule
(`lineDirectiveShouldSetNextLine`), measured in tests — so the number written depends on
the version line of the text it ends up in: `render` writes it for that version.

The `#version` line of the user's text is taken out (its line left empty), and so are
`#extension` lines outside conditionals: they are put back after the version line of
whatever text is rendered, each after its own `#line`, because they must come before
any code fxc adds.
"""

from __future__ import annotations

import bisect
import functools
import re
from dataclasses import dataclass

from ..diagnostics import make
from ..model import CodeBlock, Diagnostic, Origin, Shader, SourcePiece
from .glsl_text import mask_comments, mask_directives

_VERSION = re.compile(r"^[ \t]*#[ \t]*version[ \t]+(\d+)(?:[ \t]+(\w+))?[ \t]*(?://.*)?$")
_EXTENSION = re.compile(r"^[ \t]*#[ \t]*extension\b.*$")
_IF = re.compile(r"^[ \t]*#[ \t]*(if|ifdef|ifndef)\b")
_ENDIF = re.compile(r"^[ \t]*#[ \t]*endif\b")
_LINE = re.compile(r"^#line (\d+) (\d+)$", re.M)
STAGE_NAMES = {"VERTEX": "vertex", "VERTEXPROGRAM": "vertex", "FRAGMENT": "fragment",
               "FRAGMENTPROGRAM": "fragment"}


@dataclass(frozen=True)
class StageSource:
    """One stage's user text, ready to be compiled as written or rewritten for a target.

    `body` holds the pieces, each after a `#line L K` in "next line is L" form; `files[K-1]`
    is string K's file. `version`/`es`/`profile` come from the text's `#version` (or the
    profile's default: 110 for profile_GLSL, 100 for profile_GLES2).
    """

    stage: str  # vertex | fragment
    body: str
    files: tuple[str, ...]
    version: int
    es: bool
    profile: str | None  # core | compatibility | es | None, as the #version line says
    extensions: tuple[tuple[str, Origin], ...]
    origin: Origin | None  # the <shader> element
    # the text's own #version line: fxc writes the version first, so glslang's messages
    # about it ("version not supported") come without a line of their own
    version_at: Origin | None = None

    def version_line(self) -> str:
        if self.es and self.version >= 300:
            return f"#version {self.version} es"
        suffix = f" {self.profile}" if self.profile and self.profile != "es" else ""
        return f"#version {self.version}{suffix}"


def next_line_is_n(version: int, es: bool) -> bool:
    """Whether `#line N` makes the next line N (GLSL ES, GLSL 3.30+) rather than N + 1."""
    return es or version >= 330


def _pieces(shader: Shader, code: dict[str, CodeBlock], diags: list[Diagnostic]
            ) -> list[SourcePiece]:
    out: list[SourcePiece] = []
    for ref in shader.sources:
        if ref.kind == "inline":
            if ref.pieces:
                out += ref.pieces
            elif ref.text:
                out.append(SourcePiece(ref.text, ref.origin or Origin("", 1)))
            continue
        block = code.get(ref.ref or "")
        if block is None:
            diags.append(make("error", "FXC301", f"<{shader.stage}> source {ref.ref!r} names "
                              "no <code> or <include> of the profile", ref.origin))
            continue
        if block.pieces:
            out += block.pieces
        elif block.kind == "code" and block.text:
            out.append(SourcePiece(block.text, block.text_start() or Origin("", 1)))
        # a missing include was reported when it was read (FXC024)
    return out


def assemble(shader: Shader, code: tuple[CodeBlock, ...], profile_kind: str,
             diags: list[Diagnostic]) -> StageSource | None:
    """Join a shader's pieces; None (with a diagnostic) when it has no text at all."""
    stage = STAGE_NAMES.get(shader.stage.upper())
    by_sid = {c.sid: c for c in code if c.sid}
    pieces = _pieces(shader, by_sid, diags)
    if not pieces:
        diags.append(make("error", "FXC302", f"<shader stage={shader.stage!r}> has no source "
                          "text", shader.origin))
        return None
    files: list[str] = []
    lines: list[str] = []
    version = None
    extensions: list[tuple[str, Origin]] = []
    depth = 0
    for piece in pieces:
        if piece.start.file not in files:
            files.append(piece.start.file)
        k = files.index(piece.start.file) + 1
        lines.append(f"#line {piece.start.line or 1} {k}")
        text = piece.text[:-1] if piece.text.endswith("\n") else piece.text
        for n, line in enumerate(text.split("\n")):
            where = Origin(piece.start.file, (piece.start.line or 1) + n)
            m = _VERSION.match(line)
            if m and version is None:
                digits = m.group(1).lstrip("0") or "0"  # int() refuses 4,300+ digits
                number = int(digits) if len(digits) <= 9 else 999_999_999  # no GLSL's
                version = (number, (m.group(2) or "").lower() or None, where)
                line = ""
            elif _EXTENSION.match(line) and depth == 0:
                extensions.append((line.strip(), where))
                line = ""
            elif _IF.match(line):
                depth += 1
            elif _ENDIF.match(line):
                depth = max(0, depth - 1)
            lines.append(line)
    es = profile_kind == "GLES2"
    if version is None:
        number, prof = (100, None) if es else (110, None)
    else:
        number, prof, where = version
        es = prof == "es" or (number == 100)
        if profile_kind == "GLES2" and not es:
            diags.append(make("warning", "FXC313", f"profile_GLES2 shader declares "
                              f"#version {number} {prof or ''}".rstrip() + "; compiled as "
                              "desktop GLSL", where))
    return StageSource(stage or shader.stage.lower(), "\n".join(lines) + "\n", tuple(files),
                       number, es, prof, tuple(extensions), shader.origin,
                       version[2] if version is not None else None)


def render(src: StageSource, version_line: str, prelude: list[str] | None = None,
           body: str | None = None) -> str:
    """The text to compile: `version_line`, the hoisted `#extension`s, fxc's `prelude`
    (source string 0) and the body, with `#line` numbers for that version's rule."""
    m = re.match(r"#version (\d+)(?: (\w+))?", version_line)
    version = int(m.group(1)) if m else src.version
    es = (m.group(2) == "es" or version == 100) if m else src.es
    shift = 0 if next_line_is_n(version, es) else -1
    out = [version_line]
    for text, where in src.extensions:
        k = src.files.index(where.file) + 1 if where.file in src.files else 0
        out.append(f"#line {(where.line or 1) + shift} {k}")
        out.append(text)
    if prelude:
        out.append(f"#line {len(out) + 2 + shift} 0")
        out += prelude
    text = body if body is not None else src.body
    if shift:
        text = _LINE.sub(lambda mm: f"#line {int(mm.group(1)) + shift} {mm.group(2)}", text)
    return "\n".join(out) + "\n" + text


def where(src: StageSource, string: int | None, line: int | None, generated: str,
          names: tuple[str, ...] = (), about_version: bool = False) -> Origin:
    """The file and line a glslang message (string K, line N) is about.

    A message about the user's `#version` (`about_version`: `version not supported`) has
    neither: it is put at the text's own `#version` line. A link message (`Linking
    fragment stage: ...`) has neither either: it is about the stage as a whole, so it is
    put at the first line of the stage's own text that has one of `names` (`f(` for a
    function name, the identifier for others: what the message names), else at the
    `<shader>` element.
    """
    if string is not None and 1 <= string <= len(src.files):
        return Origin(src.files[string - 1], line)
    if string is None and line is None:
        if about_version and src.version_at is not None:
            return src.version_at
        return _link_origin(src, names) or Origin(generated, line)
    return Origin(generated, line)


def about_version(text: str) -> bool:
    """Whether a glslang message is about the text's #version line."""
    return text.startswith(("version not supported", "#version"))


def link_names(text: str, detail: tuple[str, ...] = ()) -> tuple[str, ...]:
    """What a glslang link message names, most specific first: the functions of its
    indented lines (`g(vf4; calling g(vf4;` is `g(`), then the `gl_` variables of its text
    (`Cannot use both gl_FragColor and gl_FragData`)."""
    out: list[str] = []
    for line in detail:
        out += [f"{m}(" for m in re.findall(r"([A-Za-z_]\w*)\(", line)]
    out += re.findall(r"\bgl_\w+", text)
    return tuple(dict.fromkeys(out))


def _link_origin(src: StageSource, names: tuple[str, ...]) -> Origin | None:
    if names:
        code = mask_directives(mask_comments(src.body))
        for name in names:
            ident = re.escape(name[:-1]) + r"\s*\(" if name.endswith("(") else \
                re.escape(name) + r"(?!\w)"
            m = re.search(r"(?<![.\w])" + ident, code)
            at = origin_at(src, m.start()) if m else None
            if at is not None and at.file:
                return at
    return src.origin if src.origin is not None and src.origin.file else None


def origin_at(src: StageSource, offset: int) -> Origin | None:
    """The file and line of the body character at `offset` (through the `#line`s).

    Called once per declaration and identifier that gets a diagnostic: the body's `#line`
    marks and line starts are indexed once (`_line_index`), so each call is a binary search,
    not a scan of the text before `offset` (10,000 uniforms took seconds that way).
    """
    marks, newlines = _line_index(src.body)
    i = bisect.bisect_right(marks, (offset, -1, -1, -1)) - 1
    while i >= 0 and marks[i][1] > offset:  # a mark whose line reaches past `offset`
        i -= 1
    if i < 0:
        return src.origin
    _start, end, line, k = marks[i]
    n = bisect.bisect_left(newlines, offset) - bisect.bisect_left(newlines, end + 1)
    file = src.files[k - 1] if 1 <= k <= len(src.files) else ""
    return Origin(file, line + n)


@functools.lru_cache(maxsize=32)
def _line_index(body: str) -> tuple[list[tuple[int, int, int, int]], list[int]]:
    """(start, end, line, file number) of each `#line` mark, and the newline offsets."""
    marks = [(m.start(), m.end(), int(m.group(1)), int(m.group(2)))
             for m in _LINE.finditer(body)]
    return marks, [m.start() for m in re.finditer("\n", body)]
