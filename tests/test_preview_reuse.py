"""`fxc preview --out-dir` draws again only the images whose job or driver changed
(`fxc.preview_reuse`), and what it leaves is what drawing everything would have made."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from fxc import preview
from fxc.glslang_warm import cpus
from fxc.preview_reuse import STATE, driver_key
from fxc.render.worker import BackendProcess, environment

REPO = Path(__file__).resolve().parents[1]
#: Vulkan under the Khronos validation layer: a validation message is an error (FXC212)
VALIDATION = {**os.environ, "VK_INSTANCE_LAYERS": "VK_LAYER_KHRONOS_validation"}
BACKENDS = ["gl", "vulkan"]
SIZE = 16

EFFECT = """<effect id="{name}-fx"><profile_COMMON>
  <newparam sid="{name}-surface"><surface type="2D">
    <init_from>{name}-img</init_from></surface></newparam>
  <newparam sid="{name}-sampler"><sampler2D>
    <source>{name}-surface</source></sampler2D></newparam>
  <technique sid="common"><{shading}><diffuse>
    <texture texture="{name}-sampler" texcoord="TEX0"/></diffuse></{shading}></technique>
</profile_COMMON></effect>"""
DOCUMENT = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="1"/><up_axis>Y_UP</up_axis></asset>
  <library_images>
    <image id="wood-img"><init_from>tex/wood.png</init_from></image>
    <image id="stone-img"><init_from>tex/stone.png</init_from></image>
    <image id="gone-img"><init_from>tex/gone.png</init_from></image>
  </library_images>
  <library_effects>
    {wood}
    {stone}
    {gone}
    <effect id="paint-fx"><profile_COMMON><technique sid="common"><blinn>
      <diffuse><color>{paint} 1</color></diffuse></blinn></technique></profile_COMMON></effect>
  </library_effects>
  <library_materials>
    <material id="wood"><instance_effect url="#wood-fx"/></material>
    <material id="stone"><instance_effect url="#stone-fx"/></material>
    <material id="gone"><instance_effect url="#gone-fx"/></material>
    <material id="paint"><instance_effect url="#paint-fx"/></material>
  </library_materials>
</COLLADA>
"""


def _assets(folder: Path, paint: str = "0.8 0.2 0.1") -> Path:
    """A document of four materials: two textured from their own image, one whose image
    is missing (its previews say FXC200), one plain colour."""
    (folder / "tex").mkdir(parents=True, exist_ok=True)
    _paint(folder / "tex/wood.png", (150, 90, 40))
    _paint(folder / "tex/stone.png", (120, 120, 130))
    doc = folder / "lib.dae"
    doc.write_text(DOCUMENT.format(wood=EFFECT.format(name="wood", shading="lambert"),
                                   stone=EFFECT.format(name="stone", shading="phong"),
                                   gone=EFFECT.format(name="gone", shading="lambert"),
                                   paint=paint))
    return doc


def _paint(path: Path, rgb: tuple[int, int, int]) -> None:
    Image.new("RGB", (8, 8), rgb).save(path)


def _batch(doc: Path, out: Path, *, size: int = SIZE, reuse: bool = True,
           backends: list[str] = BACKENDS, workers: int | None = None) -> preview.Batch:
    batch = preview.preview_batch([doc], doc.parent, backends, size, out, env=VALIDATION,
                                  reuse=reuse, workers=workers)
    broken = [d.format() for d in batch.diagnostics if d.severity == "error"]
    assert not broken, broken  # validation messages, a backend that did not start
    return batch


def _files(out: Path) -> dict[str, tuple[bytes, int]]:
    """Each file the batch leaves but its state: bytes and mtime."""
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(out.iterdir())
            if p.name != STATE}


def _drawn_again(before: dict, after: dict) -> set[str]:
    """The PNGs written again (an unchanged file keeps its mtime)."""
    return {name for name in after if name.endswith(".png")
            and after[name][1] != before.get(name, (b"", None))[1]}


def _images_of(out: Path, material: str) -> set[str]:
    return {e["image"] for e in json.loads((out / "index.json").read_text())
            if e["material"] == material}


@pytest.fixture
def started(monkeypatch):
    """The render worker processes started, by backend."""
    count: list[str] = []
    start = BackendProcess._start

    def counted(self):
        count.append(self.backend)
        return start(self)

    monkeypatch.setattr(BackendProcess, "_start", counted)
    return count


def test_a_second_batch_draws_nothing_starts_no_worker_and_changes_no_file(tmp_path, started,
                                                                             monkeypatch):
    from fxc.render import worker

    doc = _assets(tmp_path / "assets")
    out = tmp_path / "out"
    monkeypatch.setattr(worker, "FRAMES_PER_WORKER", 1)  # a worker a frame is worth it
    first = _batch(doc, out)
    assert (first.drawn, first.reused) == (8, 0)
    # a worker per CPU at most, each started when the frames found the others busy
    k = min(cpus(), 4)
    assert {b: started.count(b) for b in started} == {"gl": k, "vulkan": k}
    before = _files(out)
    started.clear()
    again = _batch(doc, out)
    assert (again.drawn, again.reused) == (0, 8)
    assert started == []  # every image stood: no driver was even loaded
    assert _files(out) == before  # the images and the index: bytes and mtimes
    assert again.index == first.index
    # the missing image's FXC200 (a render's own diagnostic) is said again, as drawn
    assert [d.format() for d in again.diagnostics] == [d.format() for d in first.diagnostics]
    assert any(d.code == "FXC200" for d in again.diagnostics)
    state = json.loads((out / STATE).read_text())
    assert sorted(state["drivers"]) == BACKENDS
    for b in BACKENDS:  # the driver a worker had mapped is what the images are keyed on
        libraries = state["drivers"][b]["libraries"]
        assert any("mesa" in p or "dri" in p or "lvp" in p for p in libraries), libraries


def test_an_edited_texture_or_value_redraws_exactly_its_materials(tmp_path):
    doc = _assets(tmp_path / "assets")
    out = tmp_path / "out"
    _batch(doc, out)
    before = _files(out)
    _paint(doc.parent / "tex/wood.png", (20, 200, 20))  # edited in place
    batch = _batch(doc, out)
    assert (batch.drawn, batch.reused) == (2, 6)
    assert _drawn_again(before, _files(out)) == _images_of(out, "wood")

    before = _files(out)
    doc.write_text(doc.read_text().replace("0.8 0.2 0.1", "0.1 0.2 0.8"))  # paint's colour
    batch = _batch(doc, out)
    assert (batch.drawn, batch.reused) == (2, 6)
    assert _drawn_again(before, _files(out)) == _images_of(out, "paint")

    before = _files(out)
    _paint(doc.parent / "tex/gone.png", (10, 10, 200))  # the missing image appears
    batch = _batch(doc, out)
    assert (batch.drawn, batch.reused) == (2, 6)
    assert _drawn_again(before, _files(out)) == _images_of(out, "gone")
    assert not any(d.code == "FXC200" for d in batch.diagnostics)

    # what the batch left is what drawing everything gives, with any number of workers
    fresh = tmp_path / "fresh"
    drawn = _batch(doc, fresh, reuse=False, workers=1)
    assert drawn.drawn == 8
    assert {n: b for n, (b, _) in _files(out).items()} == \
        {n: b for n, (b, _) in _files(fresh).items()}


def test_another_size_or_backend_set_is_drawn_and_the_rest_removed(tmp_path):
    doc = _assets(tmp_path / "assets")
    out = tmp_path / "out"
    _batch(doc, out)
    assert _batch(doc, out, size=SIZE * 2).drawn == 8
    gl = _batch(doc, out, size=SIZE * 2, backends=["gl"])
    assert (gl.drawn, gl.reused) == (0, 4)
    assert sorted(p.name for p in out.glob("*.png")) == sorted(e["image"] for e in gl.index)
    assert _batch(doc, out, size=SIZE * 2).drawn == 4  # vulkan's were removed


def test_a_changed_driver_library_redraws_that_backend_only(tmp_path, started):
    """The libraries a worker had mapped are checked with a stat each: one replaced (an
    upgrade of Mesa or LLVM) makes every image of its backend drawn again. A library of
    the test's own stands for the driver's here, listed in the state as a worker would."""
    doc = _assets(tmp_path / "assets")
    out = tmp_path / "out"
    _batch(doc, out)
    fake = tmp_path / "libfake_driver.so"
    fake.write_bytes(b"\x7fELF one")
    state = json.loads((out / STATE).read_text())
    gl = state["drivers"]["gl"]
    gl["libraries"] = sorted([*gl["libraries"], str(fake)])
    gl["key"] = driver_key("gl", environment("gl", VALIDATION), gl["libraries"])
    (out / STATE).write_text(json.dumps(state))
    assert _batch(doc, out).drawn == 0  # the state as a worker would have left it

    fake.write_bytes(b"\x7fELF two, upgraded")
    started.clear()
    batch = _batch(doc, out)
    assert (batch.drawn, batch.reused) == (4, 4)
    assert set(started) == {"gl"}  # the same pixels, so the files stay; not vulkan's

    # a worker that does not map a listed library (one a textured frame loads, say) keeps
    # it listed: the images drawn with it are still keyed on it
    _paint(doc.parent / "tex/wood.png", (20, 200, 20))
    assert _batch(doc, out).drawn == 2
    assert str(fake) in json.loads((out / STATE).read_text())["drivers"]["gl"]["libraries"]
    fake.write_bytes(b"\x7fELF three")
    assert _batch(doc, out).drawn == 4


def test_an_edited_png_or_a_damaged_state_is_not_trusted(tmp_path):
    doc = _assets(tmp_path / "assets")
    out = tmp_path / "out"
    _batch(doc, out)
    before = _files(out)
    name = sorted(_images_of(out, "stone"))[0]
    (out / name).write_bytes(b"not the picture")
    batch = _batch(doc, out)
    assert (batch.drawn, batch.reused) == (1, 7)
    assert (out / name).read_bytes() == before[name][0]

    state = json.loads((out / STATE).read_text())  # an entry whose diagnostics are not
    for e in state["images"].values():  # diagnostics (a cache others fill): not reused
        e["diagnostics"] = [1, {"severity": "error"}]
    (out / STATE).write_text(json.dumps(state))
    batch = _batch(doc, out)
    assert batch.drawn == 8 and "Traceback" not in str(batch.diagnostics)

    state = json.loads((out / STATE).read_text())  # a library os.stat refuses (a NUL):
    state["drivers"]["gl"]["libraries"].append("/lib/x\0.so")  # another driver
    (out / STATE).write_text(json.dumps(state))
    batch = _batch(doc, out)
    assert (batch.drawn, batch.reused) == (4, 4)

    for junk in ("{", '{"version": 1, "drivers": [], "images": 3}', '{"version": 99}'):
        (out / STATE).write_text(junk)
        batch = _batch(doc, out)
        assert batch.drawn == 8, junk
        assert {n: b for n, (b, _) in _files(out).items()} == \
            {n: b for n, (b, _) in before.items()}


def test_rerender_on_the_command_line_draws_everything(tmp_path):
    doc = _assets(tmp_path / "assets")
    out = tmp_path / "out"

    def run(*extra: str) -> str:
        r = subprocess.run([sys.executable, "-m", "fxc", "preview", str(doc), "--out-dir",
                            str(out), "--backend", "gl", "--size", str(SIZE), *extra],
                           capture_output=True, text=True, cwd=doc.parent, check=False,
                           env={**os.environ, "PYTHONPATH": str(REPO)})
        assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
        return r.stdout

    assert run() == f"{out}/index.json (4 previews: 4 drawn, 0 unchanged)\n"
    assert run() == f"{out}/index.json (4 previews: 0 drawn, 4 unchanged)\n"
    assert run("--rerender") == f"{out}/index.json (4 previews: 4 drawn, 0 unchanged)\n"
    for flag in (["--rerender"], ["-j", "2"], ["--depfile", "d"]):  # a batch's, not -o's
        r = subprocess.run([sys.executable, "-m", "fxc", "preview", str(doc), "-o",
                            str(tmp_path / "one.png"), *flag], capture_output=True,
                           text=True, cwd=doc.parent, check=False,
                           env={**os.environ, "PYTHONPATH": str(REPO)})
        assert r.returncode == 2 and f"{flag[0]}: with --out-dir only" in r.stderr, r.stderr
        assert not (tmp_path / "one.png").exists()


def test_the_python_api_previews_a_folder_and_draws_again_only_what_changed(tmp_path):
    import fxc

    doc = _assets(tmp_path / "assets")
    out = tmp_path / "out"
    first = fxc.render_previews(doc.parent, out, backends="gl", size=SIZE, root=doc.parent)
    assert (first.drawn, first.reused, len(first.index)) == (4, 0, 4)
    assert [e["material"] for e in first.index] == ["wood", "stone", "gone", "paint"]
    _paint(doc.parent / "tex/stone.png", (200, 10, 10))
    again = fxc.render_previews(doc.parent, out, backends="gl", size=SIZE, root=doc.parent)
    assert (again.drawn, again.reused) == (1, 3)
    assert again.index[1]["image"] == first.index[1]["image"]
    with pytest.raises(ValueError):
        fxc.render_previews(doc.parent, out, backends="gl", size=3)
    deps = out / "index.json.d"
    fxc.render_previews(doc.parent, out, backends="gl", size=SIZE, root=doc.parent,
                        depfile=deps)
    listed = deps.read_text()
    assert listed.startswith(f"{out}/index.json:") and "tex/stone.png" in listed
    assert f" {doc.parent}\n" in listed or f" {doc.parent} " in listed  # the folder walked


def test_a_batch_shows_its_progress(tmp_path, capsys, monkeypatch):
    """Not on a terminal (a CI log): a plain line now and then (`fxc.progress`), here at
    every preview, with the documents reached, the previews drawn and unchanged so far."""
    from fxc import progress
    from fxc.cli import main

    doc = _assets(tmp_path / "assets")
    out = tmp_path / "out"
    args = ["preview", str(doc), "--root", str(doc.parent), "--out-dir", str(out),
            "--backend", "gl", "--size", str(SIZE)]
    monkeypatch.setattr(progress, "PLAIN_EVERY", 3600.0)  # a batch shorter than that
    assert main(args) == 0
    assert "fxc preview: [" not in capsys.readouterr().err  # says none
    monkeypatch.setattr(progress, "PLAIN_EVERY", 0.0)
    for rerender in (False, True):
        assert main(args + (["--rerender"] if rerender else [])) == 0
        lines = [line for line in capsys.readouterr().err.splitlines()
                 if line.startswith("fxc preview: [")]
        assert [line.split("/s")[0].rsplit(", ", 1)[0] for line in lines] == \
            [f"fxc preview: [1/1] {k} previews ({k if rerender else 0} drawn, "
             f"{0 if rerender else k} unchanged)" for k in range(1, 5)]
        assert all(line.endswith("  lib.dae") for line in lines), lines  # as the index names it


def test_other_spirv_for_the_same_text_redraws_the_vulkan_previews(tmp_path, monkeypatch,
                                                                    started):
    """The SPIR-V is glslang's, and fxc's code id leaves its native module out: another
    glslang may write other words for the same shader text. The key holds the shader
    files' bytes, so the Vulkan previews are drawn again and the GL ones stand. Here the
    module's generator word (its header's third: no meaning to a driver) stands for it."""
    from dataclasses import replace

    from fxc import glslang

    doc = _assets(tmp_path / "assets")
    out = tmp_path / "out"
    _batch(doc, out)
    compile_stage = glslang.compile_stage

    def other_generator(text, stage, target):
        res = compile_stage(text, stage, target)
        if res.spirv is None:
            return res
        words = bytearray(res.spirv)
        words[8:12] = (0x7E570000).to_bytes(4, "little")  # another generator
        return replace(res, spirv=bytes(words))

    monkeypatch.setattr(glslang, "compile_stage", other_generator)
    started.clear()
    batch = _batch(doc, out)
    assert (batch.drawn, batch.reused) == (4, 4)
    assert set(started) == {"vulkan"}  # the GL previews stood


def test_a_few_frames_are_drawn_by_one_worker_a_backend(tmp_path, started):
    """A worker's start costs about half a second of the cores: a pool starts one for
    each `FRAMES_PER_WORKER` frames it is to draw, so a batch that draws a few (an edit
    among previews that stand) starts one a backend, whatever -j allows."""
    from fxc.render import worker

    doc = _assets(tmp_path / "assets")
    assert worker.FRAMES_PER_WORKER >= 4
    batch = _batch(doc, tmp_path / "out", workers=4)
    assert batch.drawn == 8 and sorted(started) == ["gl", "vulkan"]
