"""Diagnostic goldens: what `fxc compile` reports for small documents, message and line.

Each `tests/data/diagnostics/<name>.dae` is a hand-written document exercising one or a
few diagnostic codes of the reader, resolver, generator or hand-written shader compiler;
its leading comment says which (every FXCnnn the comment names, and no other, must be
among what the document produces, so the comments stay true). Beside it,
`<name>.expected.txt` holds what `fxc compile -v --root tests/data/diagnostics <name>.dae
-o TMP` prints, all three targets: one `file:line: severity CODE: message` per line
(`Diagnostic.format()`), in the order fxc reports them. Files those documents reference
live in `refs/` and `textures/` (not test inputs themselves). The one line about the
machine rather than the document, FXC106 (fxc's native glslang not built), is left out.
A document that needs other resource limits than the defaults (fxc/limits.py) has a
`<name>.limits` beside it: one `NAME=VALUE` per line (`#` comments), passed as `--limit`.

After an intended change to a message or a new document, regenerate with

    make diagnostic-goldens          # FXC_UPDATE_DIAGNOSTICS=1, this file and the catalogue
    git diff tests/data/diagnostics  # review every changed message
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from fxc.cli import main

HERE = Path(__file__).resolve().parent
DATA = HERE / "data" / "diagnostics"
NAMES = sorted(p.stem for p in DATA.glob("*.dae"))
UPDATE = os.environ.get("FXC_UPDATE_DIAGNOSTICS") == "1"
CODE = re.compile(r"\bFXC\d{3}\b")
LINE = re.compile(r"^(?P<where>[^ ]+?)(?::(?P<line>\d+))?: (?P<severity>error|warning|info) "
                  r"(?P<code>FXC\d{3}): (?P<message>.+)$")


def limit_settings(dae: Path) -> list[str]:
    """The `NAME=VALUE` resource limits a document is compiled with (its `.limits` file)."""
    path = dae.with_suffix(".limits")
    if not path.is_file():
        return []
    return [line.strip() for line in path.read_text(encoding="utf-8").splitlines()
            if line.strip() and not line.lstrip().startswith("#")]


def run_compile(name: str, out: Path, capsys) -> tuple[int, str]:
    """`fxc compile -v` of one document, all targets: (exit status, diagnostic lines)."""
    capsys.readouterr()
    dae = DATA / f"{name}.dae"
    flags = [f"--limit={s}" for s in limit_settings(dae)]
    status = main(["compile", "-v", *flags, "--root", str(DATA), str(dae), "-o", str(out)])
    lines = capsys.readouterr().err.splitlines(keepends=True)
    assert lines and lines[-1].startswith("fxc: "), lines  # the summary: not a diagnostic
    return status, "".join(line for line in lines[:-1] if ": info FXC106: " not in line)


def header_codes(dae: Path) -> set[str]:
    """The codes the document's leading comment names."""
    text = dae.read_text(encoding="utf-8", errors="replace")
    m = re.search(r"<!--(.*?)-->", text, re.S)
    assert m, f"{dae.name}: no leading comment saying what it tests"
    return set(CODE.findall(m.group(1)))


def test_there_are_goldens():
    assert len(NAMES) >= 10, NAMES
    stale = sorted(p.name for p in DATA.glob("*.expected.txt")
                   if p.name.removesuffix(".expected.txt") not in NAMES)
    stale += sorted(p.name for p in DATA.glob("*.limits") if p.stem not in NAMES)
    assert not stale, f"goldens or limits without a document: {stale}"


@pytest.mark.parametrize("name", NAMES)
def test_diagnostic_golden(name, tmp_path, capsys):
    status, got = run_compile(name, tmp_path / "out", capsys)
    expected = DATA / f"{name}.expected.txt"
    if UPDATE:
        expected.write_text(got, encoding="utf-8")
    assert expected.is_file(), f"{expected} missing: run `make diagnostic-goldens`"
    assert got == expected.read_text(encoding="utf-8"), (
        f"{name}: diagnostics changed; if intended, run `make diagnostic-goldens` and "
        "review `git diff tests/data/diagnostics`")
    assert got, "a diagnostics document must produce a diagnostic"
    parsed = [LINE.match(line) for line in got.splitlines()]
    assert all(parsed), [line for line, m in zip(got.splitlines(), parsed) if not m]
    # exit status 1 exactly when something is an error, as the CLI promises
    assert status == (1 if any(m["severity"] == "error" for m in parsed) else 0)
    for m in parsed:  # a line fxc names is a line of the file it names
        path = DATA / m["where"]
        if m["line"] is not None and path.suffix == ".dae" and path.is_file():
            count = len(path.read_bytes().splitlines())
            assert 1 <= int(m["line"]) <= count, m.group(0)
    produced = {m["code"] for m in parsed}
    named = header_codes(DATA / f"{name}.dae")
    assert named == produced, (f"{name}.dae's comment names {sorted(named - produced)} that "
                               f"it does not produce, and not {sorted(produced - named)} "
                               "that it does; keep the comment true")

