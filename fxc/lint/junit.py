"""JUnit XML: a testsuite per document, a testcase per material × target.

CI dashboards read JUnit; a material that fails on one target shows as that one red test.
An error is a <failure> (one per finding); a warning or info goes to the case's
<system-out>, since it does not fail the build (under --strict the lenient warnings are
already errors, so they are failures). A document's findings that belong to no material
(it failed to load, a schema error, an image) are its `document` testcase.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from .formats import where
from .run import Case, LintResult

_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff]")


def _clean(s: str) -> str:
    """Text XML 1.0 can hold (a message may quote control characters from a document)."""
    return _NOT_XML.sub("\ufffd", s)


def _case(suite: ET.Element, classname: str, case: Case) -> tuple[int, int]:
    name = case.name if case.target is None else f"{case.name} [{case.target}]"
    el = ET.SubElement(suite, "testcase", name=name, classname=classname, time="0")
    failures, out = 0, []
    for f in case.findings:
        line = f"{where(f)}: {f.severity} {f.code} {f.message}"
        if f.severity == "error":
            failure = ET.SubElement(el, "failure", message=_clean(f"{f.code}: {f.message}"),
                                    type=f.code)
            failure.text = _clean(line)
            failures += 1
        else:
            out.append(line)
    if out:
        ET.SubElement(el, "system-out").text = _clean("\n".join(out))
    return 1, failures


def junit(result: LintResult) -> str:
    root = ET.Element("testsuites", name="fxc lint")
    total = total_failures = 0
    for doc in result.documents:
        suite = ET.SubElement(root, "testsuite", name=doc.source)
        tests = failures = 0
        for case in doc.cases:
            t, f = _case(suite, doc.source, case)
            tests, failures = tests + t, failures + f
        suite.set("tests", str(tests))
        suite.set("failures", str(failures))
        suite.set("errors", "0")
        suite.set("skipped", "0")
        suite.set("time", "0")
        total, total_failures = total + tests, total_failures + failures
    root.set("tests", str(total))
    root.set("failures", str(total_failures))
    root.set("errors", "0")
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(
        root, encoding="unicode") + "\n"
