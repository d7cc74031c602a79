"""Issue 11's security rows: inputs and outputs that must be refused, each with its own input.

(The classic attacks — entities, zip tricks, root escapes — are in test_document.py.)
"""

from __future__ import annotations

import os
import stat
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
