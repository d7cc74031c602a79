"""Baselines: today's findings recorded by fingerprint, so later runs report new ones only.

A baseline is JSON: `{"version": 1, "findings": [{"fingerprint", "code", "file",
"message"}...]}`, sorted, one entry per finding (a finding that occurs twice is there
twice). It names no line numbers: the fingerprint is made from the code, file, normalised
message and the text of the offending line, so edits that move lines leave a recorded
finding recorded. Code and message are there for the people reading a diff of it.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

from .finding import Finding

VERSION = 1


class BaselineError(ValueError):
    """A baseline file that cannot be used (a usage error: exit 2)."""


def baseline_bytes(findings: list[Finding]) -> bytes:
    entries = sorted(({"fingerprint": f.fingerprint, "code": f.code, "file": f.file,
                       "message": f.message} for f in findings),
                     key=lambda e: (e["file"] or "", e["code"], e["fingerprint"], e["message"]))
    doc = {"version": VERSION, "tool": "fxc lint", "findings": entries}
    return (json.dumps(doc, indent=2, sort_keys=True, ensure_ascii=False) + "\n").encode()


def read_baseline(path: Path) -> Counter[str]:
    """The fingerprints a baseline records, with how often each occurs."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise BaselineError(f"--baseline {path}: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise BaselineError(f"--baseline {path}: not JSON ({exc})") from None
    if not isinstance(doc, dict) or doc.get("version") != VERSION:
        raise BaselineError(f"--baseline {path}: not an fxc lint baseline of version "
                            f"{VERSION}")
    entries = doc.get("findings")
    if not isinstance(entries, list) or not all(
            isinstance(e, dict) and isinstance(e.get("fingerprint"), str) for e in entries):
        raise BaselineError(f"--baseline {path}: 'findings' must be a list of objects with "
                            "a fingerprint")
    return Counter(e["fingerprint"] for e in entries)


def split_new(findings: list[Finding], known: Counter[str]) -> tuple[list[Finding], int]:
    """The findings the baseline does not account for, and how many it did."""
    left = Counter(known)
    new: list[Finding] = []
    for f in findings:
        if left[f.fingerprint] > 0:
            left[f.fingerprint] -= 1
        else:
            new.append(f)
    return new, len(findings) - len(new)
