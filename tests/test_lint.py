"""`fxc lint`: formats, suppression, selection, baselines, schema check, exit codes.

Most tests run the command in-process (`fxc.cli.main`, with the asset root given) so that
glslang's per-process cache is shared; one runs the installed entry point as a user would.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import jsonschema
import pytest
from junitparser import Failure, JUnitXml

from corpus import all_documents, corpus_dir
from fxc.cli import main
from fxc.diagnostics import CODES
from fxc.lint import formats
from fxc.lint.finding import finding, fingerprint
from fxc.lint.run import LintResult
from fxc.lint.suppress import inline_suppressions
from fxc.model import Diagnostic

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data" / "lint"
SARIF_SCHEMA = REPO / "tests" / "data" / "schemas" / "sarif-schema-2.1.0.json"

# A handful of conformance documents: 1.4.1 and 1.5 profile_COMMON cases (textures,
# transparency, newparam) and a hand-written profile_GLSL effect.
CTS_CASES = (
    "cts/StandardDataSets/collada/library_effects/effect/newparam/float3/mixed/mixed.dae",
    "cts/StandardDataSets/collada/library_effects/effect/image/2Images/2Images.dae",
    "cts/StandardDataSets/1_5/collada/library_effects/effect/profile_COMMON/technique/blinn/"
    "emission/effect_blinn_emission_texture/effect_blinn_emission_texture.dae",
    "glsl/rendermonkey-1.5.0/glsl_example.dae",
)


def run(*args: str, root: Path) -> tuple[int, str, str]:
    """`fxc lint ARGS --root ROOT` in this process: (exit status, stdout, stderr).

    --no-cache: the tests check what glslang says now, not what a cache in $HOME recorded.
    """
    import io
    from contextlib import redirect_stderr, redirect_stdout

    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            rc = main(["lint", "--no-cache", "--root", str(root), *args])
        except SystemExit as exc:  # argparse's usage errors
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


def line_of(path: Path, needle: str, nth: int = 1) -> int:
    """The 1-based line of the nth line of `path` holding `needle`."""
    hits = [i for i, text in enumerate(path.read_text().splitlines(), 1) if needle in text]
    return hits[nth - 1]


@pytest.fixture
def docs(tmp_path: Path) -> Path:
    """A private copy of tests/data/lint (tests edit documents)."""
    dst = tmp_path / "docs"
    shutil.copytree(DATA, dst)
    return dst


def cts_inputs() -> list[str]:
    root = corpus_dir()
    paths = [root / rel for rel in CTS_CASES]
    assert all(p in set(all_documents()) for p in paths), "the corpus lacks a chosen case"
    return [str(p) for p in paths]


def cts_json() -> list[dict]:
    rc, out, _ = run("--format", "json", *cts_inputs(), root=corpus_dir())
    assert rc in (0, 1)
    return json.loads(out)


# --------------------------------------------------------------------------- formats


def test_text_is_sorted_with_summary(docs: Path):
    rc, out, _ = run(str(docs), root=docs)
    lines = out.splitlines()
    assert rc == 1  # findings.dae has an error
    assert lines[-1].startswith("fxc lint: ") and "error(s)" in lines[-1]
    body = lines[:-1]
    pat = re.compile(r"^(?P<file>[^:]+):(?P<line>\d+)(:\d+)?: (error|warning|info) "
                     r"(?P<code>FXC\d{3}) .+")
    keys = []
    for text in body:
        m = pat.match(text)
        assert m, text
        keys.append((m["file"], int(m["line"])))
    assert keys == sorted(keys)
    broken = line_of(docs / "findings.dae", '<material id="broken">')
    assert f"findings.dae:{broken}: error FXC040 " in out
    assert "\033[" not in out  # not a terminal: no colour


def test_text_colour_only_on_a_terminal(monkeypatch):
    from fxc.lint import cli as lint_cli

    class Tty:
        def isatty(self) -> bool:
            return True

    monkeypatch.delenv("NO_COLOR", raising=False)
    monkeypatch.setenv("TERM", "xterm")
    assert lint_cli._colour(Tty())
    monkeypatch.setenv("NO_COLOR", "1")
    assert not lint_cli._colour(Tty())
    result = LintResult([finding(Diagnostic("error", "FXC030", "m", "a.dae", 3), "")], [], [])
    assert "\033[31;1merror\033[0m" in formats.text(result, colour=True)


def test_json_matches_inspect_fields():
    data = cts_json()
    assert isinstance(data, list) and data
    for d in data:
        assert {"severity", "code", "message", "file", "line"} <= d.keys()
        assert d["code"] in CODES and d["severity"] in ("error", "warning", "info")
        assert not (d["file"] or "").startswith("/")
    files = {d["file"] for d in data}
    assert any(f.endswith("mixed.dae") for f in files)
    assert any(d["code"] == "FXC034" for d in data)


@pytest.mark.parametrize("fmt", ["text", "github", "sarif", "junit"])
def test_every_format_reports_the_same_findings(fmt: str):
    """Over the CTS cases, each format carries exactly the findings the JSON lists."""
    expected = cts_json()
    rc, out, _ = run("--format", fmt, *cts_inputs(), root=corpus_dir())
    assert rc == (1 if any(d["severity"] == "error" for d in expected) else 0)
    if fmt == "text":
        got = [ln for ln in out.splitlines() if re.search(r" (error|warning|info) FXC", ln)]
        assert len(got) == len(expected) and out.splitlines()[-1].startswith("fxc lint:")
    elif fmt == "github":
        assert len(out.splitlines()) == len(expected)
    elif fmt == "sarif":
        results = json.loads(out)["runs"][0]["results"]
        assert sorted(r["partialFingerprints"]["fxcFingerprint/v1"] for r in results) == \
            sorted(d["fingerprint"] for d in expected if d["file"])
    else:
        xml = JUnitXml.fromstring(out.encode())
        errors = {f"{d['code']}: {d['message']}" for d in expected if d["severity"] == "error"}
        failed = {r.message for s in xml for c in s for r in c.result if isinstance(r, Failure)}
        assert failed == errors and len(list(xml)) == len(CTS_CASES)


def test_json_agrees_with_inspect_on_reading_diagnostics():
    """Lint reports what inspect reports for the same document (and compile's on top)."""
    doc = cts_inputs()[0]
    rc, out, _ = run("--format", "json", doc, root=corpus_dir())
    mine = {(d["code"], d["line"], d["message"]) for d in json.loads(out)}
    r = subprocess.run([sys.executable, "-m", "fxc", "inspect", "--json", "--root",
                        str(corpus_dir()), doc], capture_output=True, text=True, check=False,
                       env=dict(os.environ, PYTHONPATH=str(REPO)))
    theirs = {(d["code"], d["line"], d["message"])
              for d in json.loads(r.stdout)["documents"][0]["diagnostics"]}
    assert theirs and theirs <= mine


def test_lint_reports_what_compile_reports(tmp_path: Path):
    """The same pipeline: compile's manifest diagnostics are lint's findings, one for one."""
    import io
    from contextlib import redirect_stderr

    out = tmp_path / "out"
    with redirect_stderr(io.StringIO()):
        rc = main(["compile", "--no-cache", "--root", str(corpus_dir()), "-o", str(out),
                   *cts_inputs()])
    assert rc in (0, 1)
    manifest = json.loads((out / "manifest.json").read_text())
    compiled = {(d["severity"], d["code"], d["file"], d["line"], d["message"])
                for doc in manifest["documents"] for d in doc["diagnostics"]}
    linted = {(d["severity"], d["code"], d["file"], d["line"], d["message"])
              for d in cts_json()}
    assert compiled and compiled == linted


def test_sarif_validates_against_the_official_schema():
    rc, out, _ = run("--format", "sarif", *cts_inputs(), root=corpus_dir())
    log = json.loads(out)
    schema = json.loads(SARIF_SCHEMA.read_text(encoding="utf-8"))
    jsonschema.Draft7Validator(schema).validate(log)
    (run_,) = log["runs"]
    rules = run_["tool"]["driver"]["rules"]
    assert [r["id"] for r in rules] == list(CODES)
    assert run_["originalUriBaseIds"]["SRCROOT"]["uri"].endswith("/")
    results = run_["results"]
    assert results
    for res in results:
        assert rules[res["ruleIndex"]]["id"] == res["ruleId"]
        loc = res["locations"][0]["physicalLocation"]
        assert loc["artifactLocation"]["uriBaseId"] == "SRCROOT"
        assert not loc["artifactLocation"]["uri"].startswith(("/", "file:"))
        assert loc["region"]["startLine"] >= 1
        assert re.fullmatch(r"[0-9a-f]{32}", res["partialFingerprints"]["fxcFingerprint/v1"])
    levels = {r["level"] for r in results}
    assert levels <= {"error", "warning", "note"} and "warning" in levels


def test_sarif_finding_without_a_file_is_a_notification():
    """GitHub rejects a result without a location: a file-less finding (a missing tool)
    is a tool execution notification, and the run says it did not succeed."""
    from fxc.lint.sarif import sarif_log

    placed = finding(Diagnostic("warning", "FXC034", "m", "a b.dae", 4), "<x/>", column=2)
    tool = finding(Diagnostic("error", "FXC102", "glslangValidator not found"), "")
    log = sarif_log(LintResult([placed, tool], [], [], root="/work/x y"))
    jsonschema.Draft7Validator(json.loads(SARIF_SCHEMA.read_text())).validate(log)
    (run_,) = log["runs"]
    (res,) = run_["results"]
    assert res["locations"][0]["physicalLocation"] == {
        "artifactLocation": {"uri": "a%20b.dae", "uriBaseId": "SRCROOT"},
        "region": {"startLine": 4, "startColumn": 2}}
    (inv,) = run_["invocations"]
    assert inv["executionSuccessful"] is False
    (note,) = inv["toolExecutionNotifications"]
    assert note["associatedRule"]["id"] == "FXC102" and note["level"] == "error"
    assert run_["originalUriBaseIds"]["SRCROOT"]["uri"] == "file:///work/x%20y/"


def test_sarif_fingerprints_survive_moved_lines(docs: Path):
    def prints() -> dict[str, int]:
        _, out, _ = run("--format", "sarif", str(docs / "findings.dae"), root=docs)
        return {r["partialFingerprints"]["fxcFingerprint/v1"]:
                r["locations"][0]["physicalLocation"]["region"]["startLine"]
                for r in json.loads(out)["runs"][0]["results"]}

    before = prints()
    insert_above_root(docs / "findings.dae", "\n\n<!-- moved -->\n")
    after = prints()
    assert before.keys() == after.keys()
    assert all(after[k] == before[k] + 3 for k in before)


def test_junit_suites_cases_and_failures(docs: Path):
    rc, out, _ = run("--format", "junit", "--target", "glsl", "--target", "vulkan",
                     str(docs / "clean.dae"), str(docs / "findings.dae"), root=docs)
    xml = JUnitXml.fromstring(out.encode())
    suites = {s.name: s for s in xml}
    assert set(suites) == {"clean.dae", "findings.dae"}
    cases = {c.name: c for c in suites["findings.dae"]}
    # a document case, then material × target (the unused red-fx effect counts too)
    assert set(cases) == {"document", "material glass [glsl]", "material glass [vulkan]",
                          "material broken [glsl]", "material broken [vulkan]",
                          "effect red-fx [glsl]", "effect red-fx [vulkan]"}
    for name in ("material broken [glsl]", "material broken [vulkan]"):
        failures = [r for r in cases[name].result if isinstance(r, Failure)]
        assert [f.type for f in failures] == ["FXC040"], name
    for name in ("material glass [glsl]", "material glass [vulkan]"):
        assert not cases[name].result, name  # FXC034 is a warning: not a failure
        assert "FXC034" in (cases[name].system_out or "")
    assert suites["findings.dae"].failures == 2 and suites["clean.dae"].failures == 0
    assert {c.name for c in suites["clean.dae"]} == {"document", "material red [glsl]",
                                                     "material red [vulkan]"}


def test_junit_document_case_and_strict(docs: Path):
    _, out, _ = run("--format", "junit", "--schema", str(docs / "schema_error.dae"),
                    root=docs)
    (suite,) = JUnitXml.fromstring(out.encode())
    doc_case = next(c for c in suite if c.name == "document")
    assert [r.type for r in doc_case.result] == ["FXC050"]  # no material: the document's
    _, out, _ = run("--format", "junit", str(docs / "lenient.dae"), root=docs)
    assert JUnitXml.fromstring(out.encode()).failures == 0
    _, out, _ = run("--format", "junit", "--strict", str(docs / "lenient.dae"), root=docs)
    (suite,) = JUnitXml.fromstring(out.encode())
    assert suite.failures == 3  # FXC009 fails material red on each of the three targets


def test_junit_over_corpus_cases():
    _, out, _ = run("--format", "junit", "--target", "glsl", *cts_inputs(), root=corpus_dir())
    xml = JUnitXml.fromstring(out.encode())
    assert len(list(xml)) == len(CTS_CASES)
    for suite in xml:
        names = [c.name for c in suite]
        assert names[0] == "document" and len(names) >= 2
        assert all(n.endswith("[glsl]") for n in names[1:])


# --------------------------------------------------------------------------- GitHub


def test_github_escaping_unit():
    d = Diagnostic("error", "FXC030", "100% a:b, c\nnext\rend", "dir,x/a:b.dae", 7)
    line = formats.github_line(finding(d, "", column=3))
    assert line == ("::error file=dir%2Cx/a%3Ab.dae,line=7,col=3,title=FXC030::"
                    "100%25 a:b, c%0Anext%0Dend")
    assert formats.escape_property("50%,\r\n:") == "50%25%2C%0D%0A%3A"
    assert formats.escape_data("50%,\r\n:") == "50%25,%0D%0A:"
    info = formats.github_line(finding(Diagnostic("info", "FXC115", "x"), ""))
    warn = formats.github_line(finding(Diagnostic("warning", "FXC034", "x", "a.dae"), ""))
    assert info == "::notice title=FXC115::x" and warn == "::warning file=a.dae,title=FXC034::x"


def test_github_says_when_annotations_are_more_than_shown():
    """Actions shows ten annotations of each kind a step and drops the rest silently: a
    notice first says how many there are, only when a kind is past that."""
    from fxc.lint.run import LintResult

    def report(warnings: int, errors: int) -> list[str]:
        found = [finding(Diagnostic("warning", "FXC034", f"w{k}", "a.dae", k), "")
                 for k in range(warnings)]
        found += [finding(Diagnostic("error", "FXC040", f"e{k}", "b.dae", k), "")
                  for k in range(errors)]
        return formats.github(LintResult(found, [], found)).splitlines()

    shown = formats.GITHUB_SHOWN
    assert len(report(shown, shown)) == 2 * shown and report(shown, 0)[0].startswith("::warn")
    lines = report(shown + 1, 3)
    assert lines[0] == (f"::notice title=fxc lint::{shown + 1} warnings: GitHub shows {shown} "
                        "annotations of each kind a step; every finding is in this step's "
                        "log (and in --format sarif, for code scanning)")
    assert len(lines) == shown + 1 + 3 + 1 and lines[1].startswith("::warning file=a.dae")
    assert report(shown + 1, shown + 2)[0].startswith(
        f"::notice title=fxc lint::{shown + 2} errors, {shown + 1} warnings: ")


def test_github_end_to_end(docs: Path):
    odd = docs / "odd,name:1.dae"
    shutil.copy(docs / "findings.dae", odd)
    rc, out, _ = run("--format", "github", str(odd), root=docs)
    assert rc == 1
    broken = line_of(odd, '<material id="broken">')
    assert (f"::error file=odd%2Cname%3A1.dae,line={broken},title=FXC040::material "
            "'broken' instantiates '#no:such,effect%25', which is no effect") in out.splitlines()
    for text in out.splitlines():
        assert re.match(r"^::(error|warning|notice) [^:]*::", text), text


# --------------------------------------------------------------------------- selection


def codes(out: str) -> Counter[str]:
    return Counter(d["code"] for d in json.loads(out))


def test_select_and_ignore(docs: Path):
    _, out, _ = run("--format", "json", str(docs), root=docs)
    every = codes(out)
    assert {"FXC034", "FXC040", "FXC009"} <= every.keys()
    _, out, _ = run("--format", "json", "--select", "FXC03", str(docs), root=docs)
    assert set(codes(out)) == {c for c in every if c.startswith("FXC03")}
    _, out, _ = run("--format", "json", "--ignore", "FXC034,FXC115", "--ignore", "FXC009",
                    str(docs), root=docs)
    # suppressed.dae's FXC051 goes too: comments are read only where a finding is left
    assert set(codes(out)) == set(every) - {"FXC034", "FXC115", "FXC009", "FXC051"}
    rc, out, _ = run("--select", "FXC03", "--ignore", "FXC034", str(docs / "findings.dae"),
                     root=docs)
    assert rc == 0 and len(out.splitlines()) == 1  # nothing left but the summary
    rc, _, err = run("--select", "FXCX", str(docs), root=docs)
    assert rc == 2 and "FXCX" in err
    rc, _, err = run("--ignore", "FXC9", str(docs), root=docs)
    assert rc == 2  # a prefix that names no code is a typo


def test_inline_suppression(docs: Path):
    path = docs / "suppressed.dae"
    rc, out, _ = run("--format", "json", str(path), root=docs)
    found = json.loads(out)
    loud = line_of(path, "<color>", 2)
    assert [(d["code"], d["line"]) for d in found if d["code"] == "FXC034"] == [("FXC034", loud)]
    bad = [d for d in found if d["code"] == "FXC051"]
    assert len(bad) == 1 and "NOTACODE" in bad[0]["message"]
    assert bad[0]["line"] == line_of(path, "NOTACODE")
    _, out, _ = run(str(path), root=docs)
    assert "1 suppressed inline" in out.splitlines()[-1]


def test_inline_suppression_parsing():
    lines = ["<a/>", "<!-- fxc: ignore FXC034 FXC1,fxc031 -->", "<b/>", "<c/>",
             "<!-- fxc:ignore", "FXC033 -->", "<d/>", "<!-- fxc: ignore oops -->"]
    by_line, bad = inline_suppressions(lines)
    assert by_line[2] == by_line[3] == ("FXC034", "FXC1", "FXC031")
    assert 4 not in by_line and 1 not in by_line
    assert by_line[5] == by_line[6] == by_line[7] == ("FXC033",)
    assert bad == [(8, "oops")]


def test_zae_member_text_is_read_for_suppression(docs: Path):
    """Inside a .zae the document's text is the member's: suppression and line text work."""
    import zipfile

    with zipfile.ZipFile(docs / "pack.zae", "w") as z:
        z.writestr("manifest.xml", '<?xml version="1.0"?><dae_root>./inner/suppressed.dae'
                   "</dae_root>")
        z.write(docs / "suppressed.dae", "inner/suppressed.dae")
    rc, out, _ = run("--format", "json", str(docs / "pack.zae"), root=docs)
    found = json.loads(out)
    assert {d["file"] for d in found} == {"pack.zae/inner/suppressed.dae"}
    assert [d["line"] for d in found if d["code"] == "FXC034"] == [
        line_of(docs / "suppressed.dae", "<color>", 2)]
    _, plain, _ = run("--format", "json", str(docs / "suppressed.dae"), root=docs)
    assert ({(d["code"], d["line"]) for d in json.loads(plain)}
            == {(d["code"], d["line"]) for d in found})


# --------------------------------------------------------------------------- baseline


def insert_above_root(path: Path, text: str) -> None:
    """Insert `text` right after the XML declaration: every line below moves down."""
    head, rest = path.read_text().split("\n", 1)
    path.write_text(head + "\n" + text + rest)


def test_baseline_reports_only_new_findings(docs: Path, tmp_path: Path):
    base = tmp_path / "baseline.json"
    rc, _, err = run("--write-baseline", str(base), str(docs), root=docs)
    assert rc == 0 and "recorded" in err
    recorded = json.loads(base.read_text())
    assert recorded["version"] == 1
    entries = recorded["findings"]
    assert entries == sorted(entries, key=lambda e: (e["file"], e["code"], e["fingerprint"],
                                                     e["message"]))
    assert all("line" not in e for e in entries)
    rc, out, _ = run("--baseline", str(base), str(docs), root=docs)
    assert rc == 0 and out.splitlines()[0].startswith("fxc lint: 0 error(s), 0 warning(s)")
    assert f"{len(entries)} baselined not shown" in out
    # lines move: blank lines and a comment above everything, nothing new
    for name in ("findings.dae", "suppressed.dae", "lenient.dae"):
        insert_above_root(docs / name, "\n\n<!-- a comment that moves every line -->\n\n")
    rc, out, _ = run("--baseline", str(base), "--schema", "--ignore", "FXC05", str(docs),
                     root=docs)
    assert rc == 0 and out.splitlines()[0].startswith("fxc lint: 0 error(s), 0 warning(s)")
    # a new problem: only it is reported
    text = (docs / "clean.dae").read_text().replace(
        "</library_materials>", '  <material id="gone">\n      <instance_effect '
        'url="#missing-fx"/>\n    </material>\n  </library_materials>')
    (docs / "clean.dae").write_text(text)
    rc, out, _ = run("--format", "json", "--baseline", str(base), str(docs), root=docs)
    new = json.loads(out)
    assert rc == 1
    assert {(d["file"], d["code"]) for d in new} <= {("clean.dae", "FXC040"),
                                                    ("clean.dae", "FXC115")}
    assert ("clean.dae", "FXC040") in {(d["file"], d["code"]) for d in new}


def test_baseline_counts_repeats(docs: Path, tmp_path: Path):
    """Two identical findings, one recorded: the second is new."""
    base = tmp_path / "b.json"
    run("--write-baseline", str(base), str(docs / "findings.dae"), root=docs)
    data = json.loads(base.read_text())
    data["findings"] = [e for e in data["findings"] if e["code"] != "FXC034"]
    base.write_text(json.dumps(data))
    _, out, _ = run("--format", "json", "--baseline", str(base), str(docs / "findings.dae"),
                    root=docs)
    assert [d["code"] for d in json.loads(out)] == ["FXC034"]


def test_bad_baseline_is_a_usage_error(docs: Path, tmp_path: Path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"version": 99, "findings": []}')
    assert run("--baseline", str(bad), str(docs), root=docs)[0] == 2
    bad.write_text("not json")
    assert run("--baseline", str(bad), str(docs), root=docs)[0] == 2
    assert run("--baseline", str(tmp_path / "none.json"), str(docs), root=docs)[0] == 2


def test_fingerprint_ignores_line_numbers_but_not_text():
    a = fingerprint("FXC012", "a.dae", "id 'x' is used again (first at line 12)", "  <x id='x'/>")
    b = fingerprint("FXC012", "a.dae", "id 'x' is used again (first at line 40)", "<x id='x'/>")
    c = fingerprint("FXC012", "a.dae", "id 'x' is used again (first at line 40)", "<y id='x'/>")
    assert a == b != c
    assert fingerprint("FXC012", "b.dae", "m", "") != fingerprint("FXC012", "a.dae", "m", "")


# --------------------------------------------------------------------------- schema


def test_schema_error_at_its_line(docs: Path):
    path = docs / "schema_error.dae"
    rc, out, _ = run(str(path), root=docs)
    assert rc == 0 and "FXC050" not in out  # off by default; fxc itself reads it fine
    rc, out, _ = run("--format", "json", "--schema", str(path), root=docs)
    (d,) = json.loads(out)
    assert rc == 1 and d["code"] == "FXC050" and d["severity"] == "error"
    assert d["line"] == line_of(path, "<extra_stuff/>")
    assert "extra_stuff" in d["message"] and "{" not in d["message"]
    rc, out, _ = run("--schema", str(docs / "clean.dae"), root=docs)
    assert rc == 0 and "FXC050" not in out


def test_schema_passes_the_carried_cts_cases():
    rc, out, _ = run("--format", "json", "--schema", "--select", "FXC05", *cts_inputs()[:3],
                     root=corpus_dir())
    assert json.loads(out) == []


def test_column_from_syntax_error(docs: Path):
    (docs / "bad.dae").write_text('<?xml version="1.0"?>\n<COLLADA><a></b></COLLADA>\n')
    rc, out, _ = run("--format", "json", str(docs / "bad.dae"), root=docs)
    (d,) = json.loads(out)
    assert rc == 1 and d["code"] == "FXC001" and d["line"] == 2 and d["column"] > 0
    rc, out, _ = run(str(docs / "bad.dae"), root=docs)
    assert f"bad.dae:2:{d['column']}: error FXC001" in out


# --------------------------------------------------------------------------- CLI


def test_exit_codes(docs: Path, tmp_path: Path):
    assert run(str(docs / "clean.dae"), root=docs)[0] == 0
    assert run(str(docs / "findings.dae"), root=docs)[0] == 1
    assert run(str(docs / "lenient.dae"), root=docs)[0] == 0
    assert run("--strict", str(docs / "lenient.dae"), root=docs)[0] == 1
    assert run(root=docs)[0] == 2  # no input
    assert run("--format", "xml", str(docs), root=docs)[0] == 2
    assert run("--target", "metal", str(docs), root=docs)[0] == 2
    assert run("-j", "0", str(docs), root=docs)[0] == 2
    assert run("-j", "1", str(docs / "clean.dae"), root=docs)[0] == 0
    out = tmp_path / "report.sarif"
    rc, stdout, err = run("--format", "sarif", "--output", str(out), str(docs), root=docs)
    assert rc == 1 and stdout == "" and json.loads(out.read_text())["version"] == "2.1.0"
    assert err.startswith("fxc lint: ")


def test_a_report_that_cannot_be_written_names_the_file_asked_for(docs: Path, tmp_path,
                                                                   monkeypatch) -> None:
    """`--output DIR/report.sarif` in a folder fxc may not write (as a user: a read-only
    checkout): exit 2 and a line that names the report. It named the temporary file the
    report is written through (`.report.sarif.<pid>.<token>.tmp`), a file the user never
    asked for. (As root, whom permissions do not stop, the file system's answer is the
    denial of that temporary.)"""
    from fxc import atomic

    out = tmp_path / "locked" / "report.sarif"
    out.parent.mkdir()
    real = atomic._open_temporary

    def denied(path, folder=None):
        if os.path.dirname(os.fspath(path)) == str(out.parent):
            tmp = atomic._temporary_name(path, folder)
            raise PermissionError(13, "Permission denied", tmp)
        return real(path, folder)

    monkeypatch.setattr(atomic, "_open_temporary", denied)
    for flag in ("--output", "--write-baseline"):
        rc, _stdout, err = run("--format", "sarif", flag, str(out), str(docs), root=docs)
        assert rc == 2 and err.splitlines()[-1] == f"fxc lint: error: cannot write {out}: " \
            "Permission denied", err
    assert list(out.parent.iterdir()) == []


def test_a_report_that_cannot_be_written_is_said_before_linting(docs: Path, tmp_path: Path,
                                                                 monkeypatch) -> None:
    """`-o` or `--write-baseline` where no file can be made (a file where its folder would
    be, a read-only mount): a lint of thousands of documents ran to its end, then said
    so. Now exit 2 at once, naming what is in the way, and nothing is linted."""
    from fxc.lint import run as lint_run

    monkeypatch.setattr(lint_run, "lint", lambda *a, **k: pytest.fail("linted"))
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("x")
    for flag in ("-o", "--write-baseline"):
        rc, _stdout, err = run(flag, str(blocker / "report.json"), str(docs), root=docs)
        assert rc == 2 and err.splitlines() == [
            f"fxc lint: error: cannot write {blocker / 'report.json'}: {blocker}: exists and "
            "is not a folder"], err


def test_a_full_standard_output_is_a_clear_error(docs: Path) -> None:
    """`fxc lint ... > file` on a full disk (/dev/full): exit 2 and a line that says the
    standard output could not be written (it named `None`)."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "fxc", "lint", "--no-cache", "--root",
                               str(docs), str(docs / "clean.dae")], stdout=full,
                              stderr=subprocess.PIPE, text=True, env=env, check=False)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.splitlines()[-1] == ("fxc lint: error: cannot write the standard "
                                            "output: No space left on device")


def test_writes_nothing(docs: Path):
    before = sorted(p.relative_to(docs) for p in docs.rglob("*"))
    run("--schema", str(docs), root=docs)
    assert sorted(p.relative_to(docs) for p in docs.rglob("*")) == before


def test_explain():
    rc, out, _ = run("--explain", "fxc034", root=REPO)
    assert rc == 0 and out.startswith("FXC034: " + CODES["FXC034"])
    rc, out, err = run("--explain", "FXC999", root=REPO)
    assert rc == 2 and out == "" and "FXC999" in err


def test_console_script(docs: Path):
    env = dict(os.environ, PYTHONPATH=str(REPO), NO_COLOR="1")
    r = subprocess.run([sys.executable, "-m", "fxc", "lint", "--no-cache", "--format",
                        "github", "clean.dae", "findings.dae"], cwd=docs, capture_output=True,
                       text=True, env=env, check=False)
    assert r.returncode == 1, r.stderr
    assert "::error file=findings.dae," in r.stdout and r.stderr.startswith("fxc lint: ")


def test_pre_commit_hook_manifest():
    text = (REPO / ".pre-commit-hooks.yaml").read_text()
    assert "id: fxc-lint" in text and "entry: fxc lint" in text
    assert "language: python" in text and r"files: \.(dae|zae)$" in text


def test_sarif_rule_levels_follow_the_catalogue():
    from fxc.diagnostic_help import SEVERITY
    from fxc.lint.sarif import rules

    levels = {r["id"]: r["defaultConfiguration"]["level"] for r in rules()}
    assert levels["FXC034"] == "warning" and levels["FXC001"] == "error"
    assert levels["FXC041"] == "note"
    assert all(levels[c] == {"info": "note"}.get(s[0], s[0]) for c, s in SEVERITY.items()
               if c in levels)


# --------------------------------------------------------------------------- scale


def test_a_large_lint_holds_a_chunk_of_documents_not_all(tmp_path: Path, monkeypatch):
    """Lint takes its inputs a chunk at a time (`CHUNK_DOCUMENTS`) and keeps the text of
    the last few files its findings point at (`KEEP_FILES`), so its memory does not grow
    with the inputs: it held every resolved document and every file with a finding, all
    its lines, until the report (a lint of 5,136 documents: 427 MB, now 129 MB). The
    report is the same as with everything held at once: every format, inline
    suppressions and the schema check included."""
    import weakref

    from fxc.lint import run as lint_run
    from fxc.lint import sources

    root = tmp_path / "assets"
    for n in range(40):  # documents with findings, suppressions and schema errors
        for name in ("findings.dae", "suppressed.dae", "schema_error.dae", "clean.dae"):
            (root / f"d{n:02}").mkdir(parents=True, exist_ok=True)
            shutil.copy(DATA / name, root / f"d{n:02}" / name)
    reports = {}
    for chunk, keep in ((10 ** 6, 10 ** 6), (8, 4)):  # all at once, then bounded
        monkeypatch.setattr(lint_run, "CHUNK_DOCUMENTS", chunk)
        monkeypatch.setattr(sources, "KEEP_FILES", keep)
        alive: list[weakref.ref] = []  # the resolved documents of the chunks so far
        most = {"documents": 0, "earlier": 0, "files": 0}
        chunk_of, lines = lint_run._chunk, sources.Sources.lines

        def resolved(*args, alive=alive, most=most, chunk_of=chunk_of):
            most["earlier"] = max(most["earlier"], sum(r() is not None for r in alive))
            out = chunk_of(*args)
            alive.extend(weakref.ref(doc) for doc in out.documents)
            most["documents"] = max(most["documents"], sum(r() is not None for r in alive))
            return out

        def kept(self, display, most=most, lines=lines):
            out = lines(self, display)
            most["files"] = max(most["files"], len(self._lines))
            return out

        monkeypatch.setattr(lint_run, "_chunk", resolved)
        monkeypatch.setattr(sources.Sources, "lines", kept)
        reports[chunk] = [run("--format", fmt, "--schema", "-j", "1", str(root), root=root)
                          for fmt in ("json", "sarif", "junit", "text")]
        if chunk == 8:  # a chunk's documents, none of an earlier chunk's; a few files
            assert most == {"documents": 8, "earlier": 0, "files": 4}, most
        else:  # what it held before
            assert most["documents"] == 160 and most["files"] >= 80, most
    assert reports[8] == reports[10 ** 6]
    assert reports[8][0][0] == 1 and len(json.loads(reports[8][0][1])) >= 160


# --------------------------------------------------------------------------- -j N


def _lint_tree(root: Path, copies: int) -> Path:
    """`copies` folders of the lint documents (findings, suppressions, a schema error)."""
    for n in range(copies):
        for name in ("findings.dae", "suppressed.dae", "schema_error.dae", "clean.dae"):
            (root / f"d{n:02}").mkdir(parents=True, exist_ok=True)
            shutil.copy(DATA / name, root / f"d{n:02}" / name)
    return root


def _chunks_in(monkeypatch, log: Path, action=None) -> None:
    """Each chunk linted appends its process id to `log` (workers are processes: a list
    here would stay empty); `action(paths)` runs first."""
    from fxc.lint import run as lint_run

    chunk_of = lint_run._chunk

    def logged(loader, paths, opts):
        if action is not None:
            action(paths)
        with open(log, "a") as f:
            f.write(f"{os.getpid()} {len(paths)}\n")
        return chunk_of(loader, paths, opts)

    monkeypatch.setattr(lint_run, "_chunk", logged)


def test_lint_in_worker_processes_gives_the_same_report(tmp_path: Path, monkeypatch):
    """`-j N` lints chunks of documents in N processes (fxc.lint.workers) and takes them
    back in input order: every format's report, the baseline and the exit status are
    those of `-j 1`, and the chunks were linted by several processes, none by this one."""
    from fxc.lint import workers

    root = _lint_tree(tmp_path / "assets", 12)
    log = tmp_path / "chunks.log"
    _chunks_in(monkeypatch, log)
    monkeypatch.setattr(workers, "CHUNKS_PER_WORKER", 4)
    reports: dict[str, list] = {}

    def linted(jobs: str, *args: str):
        log.write_text("")
        rc, out, err = run(*args, "-j", jobs, str(root), root=root)
        pids = Counter(line.split()[0] for line in log.read_text().splitlines())
        if jobs == "1":  # one chunk, here
            assert pids == {str(os.getpid()): 1}, pids
        else:  # 48 documents, 3 workers: 12 chunks of 4, spread over them
            assert len(pids) == 3 and str(os.getpid()) not in pids, pids
            assert sum(pids.values()) == 12, pids
        return rc, out, err

    for jobs in ("1", "3"):
        reports[jobs] = [linted(jobs, "--format", fmt, "--schema")
                         for fmt in ("json", "sarif", "junit", "text", "github")]
        reports[jobs].append(linted(jobs, "--write-baseline",
                                    str(tmp_path / f"b{jobs}.json"))[:2])  # (err names it)
    assert reports["3"] == reports["1"]
    assert reports["1"][0][0] == 1 and len(json.loads(reports["1"][0][1])) >= 48
    assert (tmp_path / "b3.json").read_bytes() == (tmp_path / "b1.json").read_bytes()


@pytest.mark.parametrize("how", ["dies", "raises"])
def test_a_lint_worker_that_fails_costs_only_its_document(tmp_path: Path, monkeypatch,
                                                          how: str):
    """A worker that dies on a document (a native crash on a hostile input: SIGKILL
    here) or raises in it costs that document alone: FXC090, exit status 1, and every
    other document's findings as a lint without it reports them. Before workers, a
    crash took the whole lint down, report and all."""
    import signal

    root = _lint_tree(tmp_path / "assets", 6)
    rc, out, _ = run("--format", "json", "-j", "2", str(root), root=root)
    expected = json.loads(out)
    shutil.copy(DATA / "clean.dae", root / "d03" / "crash.dae")

    def fail(paths):
        if any(p.name == "crash.dae" for p in paths):
            if how == "dies":
                os.kill(os.getpid(), signal.SIGKILL)
            raise RuntimeError("boom")

    _chunks_in(monkeypatch, tmp_path / "chunks.log", fail)
    rc2, out2, err2 = run("--format", "json", "-j", "2", str(root), root=root)
    got = json.loads(out2)
    lost = [f for f in got if f["code"] == "FXC090"]
    assert len(lost) == 1 and lost[0]["file"] == "d03/crash.dae", lost
    assert ("stopped by signal 9" if how == "dies" else "raised RuntimeError: boom") \
        in lost[0]["message"]
    assert [f for f in got if f["code"] != "FXC090"] == expected
    errors = sum(f["severity"] == "error" for f in expected) + 1
    assert rc2 == 1 and f"fxc lint: {errors} error(s)" in err2


def test_o_names_the_report_file_as_output_does(tmp_path: Path):
    """`-o FILE`, as `fxc compile -o` and most linters take it, is `--output FILE`."""
    a, b = tmp_path / "a.sarif", tmp_path / "b.sarif"
    assert run("--format", "sarif", "-o", str(a), str(DATA / "findings.dae"), root=REPO)[0] == 1
    assert run("--format", "sarif", "--output", str(b), str(DATA / "findings.dae"),
               root=REPO)[0] == 1
    assert a.read_bytes() == b.read_bytes() and b"FXC040" in a.read_bytes()


def test_lint_workers_that_die_at_start_still_give_the_whole_report(tmp_path: Path,
                                                                    monkeypatch):
    """Workers that end before they lint anything (killed as they start, a sandbox's
    limits) lose nothing: what they were given is linted again, and the report is -j 1's,
    without an FXC090 (no document did it)."""
    from fxc.lint import workers

    root = _lint_tree(tmp_path / "assets", 3)
    expected = run("--format", "json", "-j", "1", str(root), root=root)
    monkeypatch.setattr(workers, "_work", lambda *args: os._exit(1))
    assert run("--format", "json", "-j", "2", str(root), root=root) == expected
