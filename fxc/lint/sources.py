"""The raw text of the files findings point at, read once each through the Loader.

Lint needs a document's own text for two things the parsed tree does not give: the text
of a finding's line (its fingerprint) and the comments that suppress findings by line.
Files are read through the same Loader that loaded them, so the asset-root and archive
rules of `fxc.document` apply unchanged (a display path names a file or an archive member
under the root; anything else reads as no text).
"""

from __future__ import annotations

from collections import OrderedDict

from ..document import Loader, sniff_encoding

#: Files whose lines are kept at once. Findings come document by document, and a
#: document's point at its own file and a few it shares (an include, an external
#: document): the last few files read are what the next findings ask for. Every file
#: was kept for the run, all of its lines: a lint of 5,136 documents held 940 files'
#: text per 1,712 documents, 82 of its 128 MB, and grew by that with every document.
KEEP_FILES = 32


def decode(data: bytes) -> str:
    """Bytes as text, by BOM/first bytes as fxc.document sniffs them, else UTF-8."""
    return data.decode(sniff_encoding(data), errors="replace")


class Sources:
    """Display path → lines of text, the `KEEP_FILES` used last kept (a file asked for
    again after that is read again: the same bytes, through the same Loader)."""

    def __init__(self, loader: Loader) -> None:
        self.loader = loader
        self._lines: OrderedDict[str, list[str]] = OrderedDict()

    def lines(self, display: str | None) -> list[str]:
        """The file's lines (no line ends); [] when it cannot be read under the root."""
        if not display:
            return []
        kept = self._lines.get(display)
        if kept is None:
            kept = self._lines[display] = self._read(display)
            if len(self._lines) > KEEP_FILES:
                self._lines.popitem(last=False)
        else:
            self._lines.move_to_end(display)
        return kept

    def line(self, display: str | None, number: int | None) -> str:
        """The text of 1-based line `number`, '' when unknown."""
        lines = self.lines(display)
        if number is None or not 1 <= number <= len(lines):
            return ""
        return lines[number - 1]

    def _read(self, display: str) -> list[str]:
        data = self.loader.read_display(display)
        if data is None:
            return []  # no text: the finding keeps its code and message
        if b"\x00" in data[:4096] and not data.startswith((b"\xff\xfe", b"\xfe\xff", b"<\x00",
                                                            b"\x00<")):
            return []  # binary (an image): no lines
        return decode(data).splitlines()
