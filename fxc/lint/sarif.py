"""SARIF 2.1.0: one run whose rules are the whole diagnostic catalogue.

Rules are listed in catalogue order, so a code's `ruleIndex` is the same in every log of
one fxc version. Locations are relative to the `SRCROOT` base (the asset root, named in
`originalUriBaseIds`), which is what lets GitHub code scanning and SARIF viewers map them
to the checkout. `partialFingerprints` carries the line-independent fingerprint
(`finding.fingerprint`), so a finding keeps its identity across commits that move it.
A finding with no file (a tool that is missing, fxc's own failure) is a tool execution
notification of the invocation, not a result: it has no place in the sources, and GitHub
code scanning rejects a result without a location.
"""

from __future__ import annotations

import json
from urllib.parse import quote

from .. import __version__
from ..diagnostic_help import SEVERITY, help_text
from ..diagnostics import CODES
from .finding import Finding
from .run import LintResult

SCHEMA_URI = "https://json.schemastore.org/sarif-2.1.0.json"
FINGERPRINT_KEY = "fxcFingerprint/v1"
_LEVEL = {"error": "error", "warning": "warning", "info": "note"}


def default_severity(code: str) -> str:
    """The severity a code is usually reported with (the catalogue's help table lists
    them, the usual first); the rule's default, every result still says its own."""
    return SEVERITY.get(code, ("warning",))[0]


def rules() -> list[dict]:
    """A reportingDescriptor per catalogue code: summary, help and default level."""
    out = []
    for code, summary in CODES.items():
        helptext = help_text(code)
        out.append({"id": code, "shortDescription": {"text": summary},
                    "fullDescription": {"text": helptext}, "help": {"text": helptext},
                    "defaultConfiguration": {"level": _LEVEL[default_severity(code)]}})
    return out


def _location(f: Finding) -> list[dict]:
    physical: dict = {"artifactLocation": {"uri": quote(f.file, safe="/"),
                                           "uriBaseId": "SRCROOT"}}
    if f.line is not None and f.line >= 1:
        region = {"startLine": f.line}
        if f.column is not None and f.column >= 1:
            region["startColumn"] = f.column
        physical["region"] = region
    return [{"physicalLocation": physical}]


def result(f: Finding, index: dict[str, int]) -> dict:
    out = {"ruleId": f.code, "level": _LEVEL[f.severity], "message": {"text": f.message},
           "partialFingerprints": {FINGERPRINT_KEY: f.fingerprint}}
    if f.code in index:
        out["ruleIndex"] = index[f.code]
    out["locations"] = _location(f)
    return out


def notification(f: Finding, index: dict[str, int]) -> dict:
    descriptor: dict = {"id": f.code}
    if f.code in index:
        descriptor["index"] = index[f.code]
    return {"level": _LEVEL[f.severity], "message": {"text": f.message},
            "associatedRule": descriptor}


def sarif_log(result_: LintResult) -> dict:
    index = {code: i for i, code in enumerate(CODES)}
    root = result_.root.rstrip("/") + "/"
    placed = [f for f in result_.findings if f.file]
    unplaced = [f for f in result_.findings if not f.file]
    invocation: dict = {"executionSuccessful": not any(f.severity == "error"
                                                       for f in unplaced)}
    if unplaced:
        invocation["toolExecutionNotifications"] = [notification(f, index) for f in unplaced]
    run = {
        "tool": {"driver": {"name": "fxc", "version": __version__,
                            "semanticVersion": __version__, "rules": rules()}},
        "originalUriBaseIds": {"SRCROOT": {"uri": "file://" + quote(root, safe="/")}},
        "columnKind": "unicodeCodePoints",
        "invocations": [invocation],
        "results": [result(f, index) for f in placed],
    }
    return {"$schema": SCHEMA_URI, "version": "2.1.0", "runs": [run]}


def sarif(result_: LintResult) -> str:
    return json.dumps(sarif_log(result_), indent=2, ensure_ascii=False) + "\n"
