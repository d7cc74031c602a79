"""`fxc preview` as a user runs it: one image, a contact sheet, the batch index, exit codes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from PIL import Image

from fxc.preview import LABEL_HEIGHT

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = "examples/spheres-1.5.0.dae"


def fxc(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-m", "fxc.cli", *args], capture_output=True,
                          text=True, cwd=REPO, env=env, check=False)


def inspect_order(*docs: str) -> list[tuple[str, str]]:
    r = fxc("inspect", "--json", *docs)
    return [(d["source"], m["id"]) for d in json.loads(r.stdout)["documents"]
            for m in d["materials"]]


def test_contact_sheet_and_single_material(tmp_path):
    sheet = tmp_path / "sheet.png"
    r = fxc("preview", EXAMPLE, "--size", "40", "-o", str(sheet))
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(sheet) and "Traceback" not in r.stderr
    n = len(inspect_order(EXAMPLE))  # six materials: a 3 x 2 grid of labelled tiles
    assert n == 6 and Image.open(sheet).size == (3 * 40, 2 * (40 + LABEL_HEIGHT))

    one = tmp_path / "one.png"
    r = fxc("preview", EXAMPLE, "--material", "mat-clay", "--backend", "vulkan",
            "--size", "48", "-o", str(one))
    assert r.returncode == 0, r.stderr
    img = Image.open(one)
    assert img.size == (48, 48)
    r, g, b = img.convert("RGB").getpixel((24, 24))  # the terracotta clay in the middle
    assert r > g > b, (r, g, b)


def test_batch_index_follows_inspect_order(tmp_path):
    docs = ("examples/spheres-1.4.1.dae", "examples/hand-written-1.5.0.dae")
    out = tmp_path / "previews"
    r = fxc("preview", *docs, "--out-dir", str(out), "--backend", "gl", "--backend", "gles2",
            "--size", "32")
    assert r.returncode == 0, r.stderr
    index = json.loads((out / "index.json").read_text())
    order = inspect_order(*docs)
    assert [(e["source"], e["material"]) for e in index] == [x for x in order for _ in (0, 1)]
    assert [e["backend"] for e in index] == ["gl", "gles2"] * len(order)
    for e in index:
        assert not Path(e["image"]).is_absolute()
        assert Image.open(out / e["image"]).size == (32, 32)  # no label in the batch form
        assert isinstance(e["diagnostics"], list)


def test_failures_write_nothing_and_exit_1(tmp_path):
    png = tmp_path / "x.png"
    r = fxc("preview", EXAMPLE, "--material", "nope", "-o", str(png))
    assert r.returncode == 1 and "FXC221" in r.stderr and "mat-clay" in r.stderr
    assert not png.exists()
    # glsl15_program's effect has no technique gles2 compiles
    r = fxc("preview", "tests/data/programmable/glsl15_program.dae", "--material", "glass",
            "--backend", "gles2", "-o", str(png))
    assert r.returncode == 1 and "FXC315" in r.stderr and "FXC223" in r.stderr, r.stderr
    assert not png.exists() and r.stdout == ""
    r = fxc("preview", EXAMPLE, "-o", str(png), "--out-dir", str(tmp_path))
    assert r.returncode == 2 and "Traceback" not in r.stderr
