"""Which findings a run reports: --select/--ignore code patterns and inline comments.

A pattern is a catalogue code (`FXC034`) or a prefix of some (`FXC03`, `FXC1`), so a team
can switch a whole range on or off. An inline suppression is an XML comment in the
document, on the finding's line or on the line directly above it:

    <!-- fxc: ignore FXC034 -->
    <!-- fxc: ignore FXC031, FXC033 -->

Comments are found in the document's raw text, by line, so they work wherever XML allows a
comment (not inside a CDATA shader text: put the comment above the element instead).
"""

from __future__ import annotations

import re
from collections.abc import Iterable

from ..diagnostics import CODES

_PATTERN = re.compile(r"^FXC\d{1,3}$")
_COMMENT = re.compile(r"<!--\s*fxc:\s*ignore\b(.*?)-->", re.DOTALL | re.IGNORECASE)
_SPLIT = re.compile(r"[\s,]+")


def parse_patterns(values: Iterable[str] | None) -> tuple[str, ...]:
    """Comma/space separated codes or prefixes, upper-cased; ValueError names a bad one."""
    out: list[str] = []
    for value in values or ():
        for item in _SPLIT.split(value.strip()):
            if not item:
                continue
            item = item.upper()
            if not valid_pattern(item):
                raise ValueError(f"{item!r} is not a diagnostic code or code prefix (FXC034, "
                                 "FXC03)")
            out.append(item)
    return tuple(out)


def valid_pattern(item: str) -> bool:
    """A code or prefix that names at least one catalogue code."""
    return bool(_PATTERN.match(item)) and any(code.startswith(item) for code in CODES)


def matches(code: str, patterns: Iterable[str]) -> bool:
    return any(code.startswith(p) for p in patterns)


def selected(code: str, select: tuple[str, ...], ignore: tuple[str, ...]) -> bool:
    """--select keeps only matching codes (all when empty); --ignore then drops matches."""
    return (not select or matches(code, select)) and not matches(code, ignore)


def inline_suppressions(lines: list[str]
                        ) -> tuple[dict[int, tuple[str, ...]], list[tuple[int, str]]]:
    """Line → patterns suppressed there, and (line, item) of items that name no code.

    A comment covers the lines it spans and the line after it ends, which is what "on the
    finding's line or directly above it" means for a comment of one or more lines.
    """
    text = "\n".join(lines)
    if "fxc" not in text:  # most documents: no comment to look for
        return {}, []
    by_line: dict[int, tuple[str, ...]] = {}
    bad: list[tuple[int, str]] = []
    for m in _COMMENT.finditer(text):
        first = text.count("\n", 0, m.start()) + 1
        last = first + m.group(0).count("\n")
        codes = []
        for item in _SPLIT.split(m.group(1).strip()):
            if not item:
                continue
            if valid_pattern(item.upper()):
                codes.append(item.upper())
            else:
                bad.append((first, item))
        for n in range(first, last + 2):
            by_line[n] = by_line.get(n, ()) + tuple(codes)
    return by_line, bad


def suppressed(code: str, line: int | None, by_line: dict[int, tuple[str, ...]]) -> bool:
    return line is not None and matches(code, by_line.get(line, ()))
