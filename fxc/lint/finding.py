"""A finding: one diagnostic as a linter reports it, with column and fingerprint.

`fxc.model.Diagnostic` has no column and no identity that survives an edit; lint adds
both here rather than widening the model every stage builds.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass

from ..model import Diagnostic

SEVERITY_RANK = {"error": 0, "warning": 1, "info": 2}
_COLUMN_IN_MESSAGE = re.compile(r"\(column (\d+)\)")
_NUMBERS_AFTER = re.compile(r"\b(line|lines|column|col)\s+\d+", re.IGNORECASE)
_SPACE = re.compile(r"\s+")


@dataclass(frozen=True)
class Finding:
    """A diagnostic plus what a report needs: column and a line-independent fingerprint."""

    severity: str
    code: str
    message: str
    file: str | None
    line: int | None
    column: int | None
    fingerprint: str

    def to_json(self) -> dict:
        """The inspect/compile diagnostic fields, plus column and fingerprint."""
        return {"severity": self.severity, "code": self.code, "message": self.message,
                "file": self.file, "line": self.line, "column": self.column,
                "fingerprint": self.fingerprint}

    def sort_key(self) -> tuple:
        return (self.file or "", self.line or 0, self.column or 0, self.code, self.message)


def column_of(d: Diagnostic) -> int | None:
    """The column where the stage that made the diagnostic knew it (lxml syntax errors
    carry it in the message), else None."""
    m = _COLUMN_IN_MESSAGE.search(d.message)
    return int(m.group(1)) if m else None


def normalise_message(message: str) -> str:
    """The message with line/column numbers and spacing folded, so that a finding keeps
    its identity when lines move ("first at line 12" names another line after an edit)."""
    return _SPACE.sub(" ", _NUMBERS_AFTER.sub(r"\1 #", message)).strip()


def fingerprint(code: str, file: str | None, message: str, line_text: str) -> str:
    """A stable id: code, file, normalised message and the offending line's own text.

    The line number is left out on purpose, so that inserting lines above a finding does
    not make it new for a baseline or for code scanning.
    """
    parts = (code, file or "", normalise_message(message), _SPACE.sub(" ", line_text).strip())
    return hashlib.sha256("\x1f".join(parts).encode("utf-8")).hexdigest()[:32]


def finding(d: Diagnostic, line_text: str, severity: str | None = None,
            column: int | None = None) -> Finding:
    """The Finding of a diagnostic, given the text of its line (empty when unknown)."""
    return Finding(severity or d.severity, d.code, d.message, d.file, d.line,
                   column if column is not None else column_of(d),
                   fingerprint(d.code, d.file, d.message, line_text))
