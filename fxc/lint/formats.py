"""Report formats: text, JSON and GitHub annotations here; SARIF and JUnit beside it.

Every format renders a finished `LintResult` to a string; none decides what is reported
(that is `run.py`'s job), so the formats agree on the findings by construction.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable

from ..model import one_line
from .finding import Finding
from .run import LintResult

_COLOURS = {"error": "\033[31;1m", "warning": "\033[33;1m", "info": "\033[36m"}
_BOLD, _RESET = "\033[1m", "\033[0m"


def where(f: Finding) -> str:
    """`file:line:col` with the parts that are known (a compiler's usual prefix)."""
    out = one_line(f.file) if f.file else "<input>"
    if f.line is not None:
        out += f":{f.line}"
        if f.column is not None:
            out += f":{f.column}"
    return out


def summary(result: LintResult) -> str:
    """One line: counts by severity, what was linted, what was left out and why."""
    n = result.counts()
    docs = sum(1 for d in result.documents if d.source != "fxc")
    parts = [f"{n['error']} error(s), {n['warning']} warning(s), {n['info']} info",
             f"{docs} document(s), {result.materials} material(s), "
             f"targets {', '.join(result.targets) or 'none'}"]
    if result.suppressed:
        parts.append(f"{result.suppressed} suppressed inline")
    if result.baselined:
        parts.append(f"{result.baselined} baselined not shown")
    return "fxc lint: " + "; ".join(parts)


def text(result: LintResult, colour: bool = False) -> str:
    """`file:line:col: severity CODE message`, sorted by file and line, then the summary."""
    lines = []
    for f in result.findings:
        sev, code = f.severity, f.code
        if colour:
            sev, code = f"{_COLOURS[sev]}{sev}{_RESET}", f"{_BOLD}{code}{_RESET}"
        lines.append(f"{where(f)}: {sev} {code} {f.message}")
    lines.append(summary(result))
    return "\n".join(lines) + "\n"


def json_report(result: LintResult) -> str:
    """The findings as a list of objects, with inspect/compile's diagnostic field names."""
    return json.dumps([f.to_json() for f in result.findings], indent=2,
                      ensure_ascii=False) + "\n"


# --------------------------------------------------------------------------- GitHub

_GITHUB_COMMAND = {"error": "error", "warning": "warning", "info": "notice"}


def escape_data(s: str) -> str:
    """A workflow command's message, escaped as the Actions runner unescapes it."""
    return s.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def escape_property(s: str) -> str:
    """A workflow command's property value: the data escapes plus ':' and ','."""
    return escape_data(s).replace(":", "%3A").replace(",", "%2C")


def github_line(f: Finding) -> str:
    props = []
    if f.file:
        props.append(f"file={escape_property(f.file)}")
    if f.line is not None:
        props.append(f"line={f.line}")
        if f.column is not None:
            props.append(f"col={f.column}")
    props.append(f"title={escape_property(f.code)}")
    return f"::{_GITHUB_COMMAND[f.severity]} {','.join(props)}::{escape_data(f.message)}"


#: Annotations of each kind (error, warning, notice) GitHub Actions shows for a step; the
#: rest are in the step's log only (actions/toolkit, docs/problem-matchers.md).
GITHUB_SHOWN = 10


def github(result: LintResult) -> str:
    """One workflow command per finding: annotations on the files of a pull request. When
    a kind has more than GitHub shows, a notice first says so: the rest were dropped
    without a word, and a pull request with 400 warnings looked like one with ten."""
    lines = [github_line(f) + "\n" for f in result.findings]
    n = Counter(_GITHUB_COMMAND[f.severity] for f in result.findings)
    over = [f"{n[kind]} {kind}s" for kind in ("error", "warning", "notice")
            if n[kind] > GITHUB_SHOWN]
    if over:
        lines.insert(0, f"::notice title=fxc lint::{escape_data(', '.join(over))}: GitHub "
                        f"shows {GITHUB_SHOWN} annotations of each kind a step; every finding "
                        "is in this step's log (and in --format sarif, for code scanning)\n")
    return "".join(lines)


def formatter(name: str) -> Callable[[LintResult], str]:
    """The renderer of a --format name (text without colour; the CLI adds colour)."""
    from .junit import junit
    from .sarif import sarif

    return {"text": text, "json": json_report, "github": github, "sarif": sarif,
            "junit": junit}[name]

