"""A long command's progress on stderr: `fxc build`'s documents, `fxc preview`'s images.

On a terminal, one line redrawn in place, at most every `TTY_EVERY` seconds (the first at
once): redrawn at every document, the line cost a no-change build of 5,136 documents 0.3 s
of its 0.8 and wrote 1.3 MB to the terminal. Elsewhere (a CI log, a file), a plain line
`<command>: <text>` at most every `PLAIN_EVERY` seconds, none for the last item (the
command's summary follows it), so a short run prints none. A reader that goes away
(`2>&1 | head`) ends the display, never the command.
"""

from __future__ import annotations

import shutil
import sys
import time

#: Seconds between two plain progress lines when stderr is not a terminal.
PLAIN_EVERY = 10.0
#: Seconds between two redraws of the terminal's progress line (the first is at once).
TTY_EVERY = 0.1


class ProgressLine:
    """`command`'s line on `stream` (default stderr); `every` and `redraw` as the module
    says, by default its constants as they are when the line is made."""

    def __init__(self, command: str, stream=None, every: float | None = None,
                 redraw: float | None = None) -> None:
        self.command = command
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.start = self.last = time.perf_counter()
        self.every = PLAIN_EVERY if every is None else every
        self.redraw = TTY_EVERY if redraw is None else redraw
        self.shown = False

    def due(self, last: bool = False) -> bool:
        """Whether a line is shown now (`last`: the command's last item); asked before the
        line's text is made, which costs more than the question."""
        if self.stream is None:
            return False
        now = time.perf_counter()
        if not self.tty:
            return not last and now - self.last >= self.every
        return not self.shown or now - self.last >= self.redraw

    def show(self, text: str) -> None:
        if self.tty:
            width = shutil.get_terminal_size((80, 20)).columns - 1
            self._write("\r" + text[:width].ljust(width))
            self.shown = True
        else:
            self._write(f"{self.command}: {text}\n")
        self.last = time.perf_counter()

    def rate(self, done: int) -> float:
        """Items a second since the line was made."""
        return done / max(time.perf_counter() - self.start, 1e-9)

    def clear(self) -> None:
        if self.shown:
            width = shutil.get_terminal_size((80, 20)).columns - 1
            self._write("\r" + " " * width + "\r")

    def _write(self, text: str) -> None:
        """A line of progress, unless its reader is gone: then none, and the command goes
        on to its end (the broken pipe, raised in `fxc build`'s parent between two
        documents, stopped a build with workers unindexed, and in the build's own process
        cost each document a second build)."""
        if self.stream is None:
            return
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # a broken pipe, a closed stream
            self.stream, self.shown = None, False
