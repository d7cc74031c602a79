"""The raw text of the files findings point at, read once each through the Loader.

Lint needs a document's own text for two things the parsed tree does not give: the text
of a finding's line (its fingerprint) and the comments that suppress findings by line.
Files are read through the same Loader that loaded them, so the asset-root and archive
rules of `fxc.document` apply unchanged (a display path names a file or an archive member
under the root; anything else reads as no text).
"""

from __future__ import annotations

from ..document import Loader, sniff_encoding


def decode(data: bytes) -> str:
    """Bytes as text, by BOM/first bytes as fxc.document sniffs them, else UTF-8."""
    return data.decode(sniff_encoding(data), errors="replace")


class Sources:
    """Display path → lines of text, cached for the run."""

    def __init__(self, loader: Loader) -> None:
        self.loader = loader
        self._lines: dict[str, list[str]] = {}

    def lines(self, display: str | None) -> list[str]:
        """The file's lines (no line ends); [] when it cannot be read under the root."""
        if not display:
            return []
        if display not in self._lines:
            self._lines[display] = self._read(display)
        return self._lines[display]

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
