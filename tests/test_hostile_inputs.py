"""Issue 11's security rows: inputs and outputs that must be refused, each with its own input.

(The classic attacks — entities, zip tricks, root escapes — are in test_document.py.)
"""

from __future__ import annotations

import json
import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from fxc.cli import main
from fxc.compile import write_atomic

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "spheres-1.4.1.dae"


def test_symlinked_input_does_not_move_the_asset_root(tmp_path, monkeypatch, capsys) -> None:
    """A link inside the cwd to a document elsewhere: the root stays the cwd, so neither
    the target nor the files next to it are read unless --root says so."""
    project, elsewhere = tmp_path / "project", tmp_path / "elsewhere"
    project.mkdir()
    elsewhere.mkdir()
    (elsewhere / "doc.dae").write_bytes(EXAMPLE.read_bytes())
    (project / "link.dae").symlink_to(elsewhere / "doc.dae")
    monkeypatch.chdir(project)
    assert main(["inspect", "--json", "link.dae"]) == 1
    out = capsys.readouterr().out
    assert '"FXC007"' in out and "outside the asset root" in out
    assert main(["inspect", "--json", "--root", str(tmp_path), "link.dae"]) == 0
    assert '"elsewhere/doc.dae"' in capsys.readouterr().out


def test_outputs_never_replace_a_fifo_or_device(tmp_path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(OSError, match="not a regular file"):
        write_atomic(fifo, b"data")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    with pytest.raises(OSError, match="not a regular file"):
        write_atomic(Path("/dev/null"), b"data")
    assert stat.S_ISCHR(os.lstat("/dev/null").st_mode)
    link = tmp_path / "link"  # a symlink is replaced by the file, never written through
    target = tmp_path / "target"
    target.write_bytes(b"old")
    link.symlink_to(target)
    write_atomic(link, b"new")
    assert link.read_bytes() == b"new" and not link.is_symlink() and target.read_bytes() == b"old"


def test_preview_o_to_a_fifo_is_a_diagnostic(tmp_path, capsys) -> None:
    fifo = tmp_path / "sheet.png"
    os.mkfifo(fifo)
    assert main(["preview", str(EXAMPLE), "--root", str(REPO), "-o", str(fifo),
                 "--size", "16"]) == 1
    err = capsys.readouterr().err
    assert "FXC220" in err and "not a regular file" in err and str(fifo) in err
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def _fxc(*args: str, cwd: Path) -> tuple[int, str]:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.run([sys.executable, "-m", "fxc", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, check=False)
    return proc.returncode, proc.stdout + proc.stderr  # inspect and lint report on stdout


@pytest.mark.parametrize("command", [
    ("inspect",), ("compile", "--no-cache", "-o", "out"), ("lint", "--no-cache"),
    ("build", "--no-cache", "-o", "out", "-j", "1"), ("build", "--no-cache", "-o", "out")])
def test_names_past_the_systems_limits_are_diagnostics(tmp_path, command) -> None:
    """A path longer than the system takes (ENAMETOOLONG: over 4,096 bytes, or a part over
    255), as an input argument or as a document's image: Python's Path.exists and is_dir
    raise for it where os.path's say False. The argument was `fxc: internal error` in
    every command, the run lost; the image made `fxc build` stop the whole batch with
    "error: OUTDIR: File name too long" (-j 1) or FXC090 (in a worker). Now the argument
    is the input FXC003 names, the image a missing one (FXC033), and the batch is built."""
    root = tmp_path / "root"
    (root / "textures").mkdir(parents=True)
    good = EXAMPLE.read_text()
    (root / "good.dae").write_text(good)
    (root / "long-image.dae").write_text(
        good.replace("textures/checker.png", "textures/checker.png" + "9" * 4400, 1))
    long_input = "a" * 300 + ".dae"
    code, err = _fxc(*command, "--root", ".", ".", long_input, cwd=root)
    assert code == 1, err[-3000:]
    assert "internal error" not in err and "Traceback" not in err and "FXC090" not in err, \
        err[-3000:]
    # (lint's text lines have no colon after the code)
    assert re.search(f"^ *{long_input}: error FXC003:? ", err, re.M), err[-3000:]
    assert re.search(r"^ *long-image\.dae:\d+: warning FXC033:? image 'brick': file "
                     r"'textures/checker\.png9{4400}' does not exist", err, re.M), err[-3000:]
    if command[0] == "build":
        for name in ("good.dae", "long-image.dae"):
            assert (root / "out" / name / "manifest.json").is_file()
    code, err = _fxc("inspect", "--root", "r" * 300, "good.dae", cwd=root)
    assert code == 2 and err.startswith("fxc: error: --root rrr"), err[-3000:]


def test_a_line_break_in_a_file_name_keeps_each_diagnostic_on_one_line(tmp_path) -> None:
    """`a<LF>b.dae` is a legal name. In the `file:line: severity CODE: message` lines of
    compile, build and lint's text format the break is shown as \\x0a: it split one
    diagnostic over two lines, which an editor's problem matcher or a CI log parser then
    read as two (one naming a file `a`). The JSON report keeps the name as it is."""
    root = tmp_path / "root"
    root.mkdir()
    good = EXAMPLE.read_text()  # its missing texture: one FXC033 warning per document
    (root / "a\nb.dae").write_text(good)
    for args in (("compile", "-o", "out", "--no-cache"), ("lint", "--no-cache"),
                 ("build", "-o", "out", "--no-cache", "-j", "1")):
        _code, text = _fxc(*args, ".", cwd=root)
        lines = [x for x in text.splitlines() if "FXC033" in x]
        assert len(lines) == 1 and lines[0].startswith("a\\x0ab.dae:"), text[-2000:]
    code, text = _fxc("lint", "--no-cache", "--format", "json", ".", cwd=root)
    assert {f["file"] for f in json.loads(text.split("\nfxc lint:")[0])} == {"a\nb.dae"}
