"""Golden images: every example material and a handful of test materials, per backend.

Each backend is compared with its own golden image (`golden_images/<backend>/<name>.png`)
under `fxc.compare.GOLDEN`; a failure writes expected, actual and a magnified difference
under `tests/_output/test_render_golden/<backend>/` and names them. Regenerate (only the
images that no longer match are rewritten) and then look at the changes:

    FXC_UPDATE_GOLDEN=1 .venv/bin/python -m pytest tests/test_render_golden.py
    git status golden_images/
"""

from __future__ import annotations

import os
from dataclasses import replace
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from factories import color, image, material, number, sampler, texture
from fxc.compare import GOLDEN, assert_same, compare
from fxc.compile import write_atomic
from fxc.model import DEFAULT_SAMPLER_STATES, SamplerStates
from fxc.pipeline import resolve_files
from fxc.preview import png_bytes, render_items
from fxc.render import BACKENDS

ROOT = Path(__file__).resolve().parents[1]
GOLDEN_DIR = ROOT / "golden_images"
OUTPUT = ROOT / "tests" / "_output" / "test_render_golden"
UPDATE = os.environ.get("FXC_UPDATE_GOLDEN") == "1"
SIZE = 128
TEST_SOURCE = "tests/golden-materials"  # a name for the hand-built materials below

CHECKER = image("checker", "examples/textures/checker.png")


def _states(**kw) -> SamplerStates:
    return replace(DEFAULT_SAMPLER_STATES, **kw)


def golden_materials():
    """Materials the examples do not cover: wrap modes, the per-channel transparency
    modes (dual-source / constant colour), a missing image, a double-sided glass."""
    def wrapped(mode: str):
        s = sampler(f"{mode.lower()}-sampler", img=CHECKER,
                    states=_states(wrap_s=mode, wrap_t=mode, border_color=(1.0, 1.0, 1.0, 1.0)))
        return material("lambert", id_=f"wrap-{mode.lower()}", extra={
            "diffuse": texture("diffuse", s, input_set=1),
            "ambient": color("ambient", (0.4, 0.4, 0.4, 1.0))})

    mats = [wrapped(m) for m in ("MIRROR", "CLAMP", "BORDER")]
    mats.append(material("blinn", id_="rgb-zero-texture", mode="RGB_ZERO", extra={
        "transparent": texture("transparent", sampler("t-sampler", img=CHECKER)),
        "transparency": number("transparency", 0.8)}))
    mats.append(material("phong", id_="rgb-one-color", mode="RGB_ONE",
                         transparent=(0.9, 0.5, 0.1, 1.0), transparency=1.0))
    mats.append(material("lambert", id_="a-zero-texture", mode="A_ZERO", extra={
        "transparent": texture("transparent", sampler("a-sampler", img=CHECKER)),
        "transparency": number("transparency", 0.4)}))
    mats.append(material("constant", id_="missing-image", extra={
        "emission": texture("emission", sampler("gone-sampler", img=image(
            "gone", "examples/textures/does-not-exist.png", exists=False)))}))
    glass = material("blinn", id_="double-sided-glass", mode="A_ONE",
                     transparent=(1.0, 1.0, 1.0, 0.35), transparency=1.0)
    mats.append(replace(glass, extras={"double_sided": {"MAYA": True}}))
    return mats


def _name(source: str, material_id: str | None) -> str:
    return f"{Path(source).stem}.{material_id}"


@cache
def renders() -> tuple[dict[tuple[str, str], np.ndarray], tuple]:
    docs = resolve_files(sorted((ROOT / "examples").glob("*.dae")), ROOT)
    items = [(d.source, d.collada_version, list(d.materials), list(d.diagnostics))
             for d in docs]
    items.append((TEST_SOURCE, "1.5.0", golden_materials(), []))
    rendered, diags = render_items(items, ROOT, list(BACKENDS), SIZE)
    images = {(r.backend, _name(r.source, r.material)): r.image for r in rendered}
    return images, tuple(diags)


def _names() -> list[str]:
    docs = resolve_files(sorted((ROOT / "examples").glob("*.dae")), ROOT)
    names = [_name(d.source, m.id) for d in docs for m in d.materials]
    return names + [_name(TEST_SOURCE, m.id) for m in golden_materials()]


NAMES = _names()


def test_golden_renders_have_no_errors() -> None:
    _images, diags = renders()
    errors = [d.format() for d in diags if d.severity == "error"]
    assert not errors, errors


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", NAMES)
def test_golden(name: str, backend: str) -> None:
    images, _diags = renders()
    actual = images.get((backend, name))
    assert actual is not None, f"{name} did not render on {backend} (see the diagnostics test)"
    path = GOLDEN_DIR / backend / f"{name}.png"
    if UPDATE:
        old = _load(path)
        if old is None or old.shape[:2] != actual.shape[:2] or not compare(
                old, actual, GOLDEN).same:
            write_atomic(path, png_bytes(actual))
        return
    expected = _load(path)
    assert expected is not None, (f"missing golden image {path.relative_to(ROOT)}; "
                                  "regenerate it (see this module's docstring)")
    assert_same(actual, expected, GOLDEN, OUTPUT / backend, name,
                f"{name} on {backend} vs {path.relative_to(ROOT)}")


def test_no_stale_golden_images() -> None:
    expected = {f"{b}/{n}.png" for b in BACKENDS for n in NAMES}
    present = {p.relative_to(GOLDEN_DIR).as_posix() for p in GOLDEN_DIR.glob("*/*.png")}
    stale = present - expected
    if UPDATE:
        for rel in stale:
            (GOLDEN_DIR / rel).unlink()
        return
    assert not stale, f"golden images no case produces: {sorted(stale)}"


def _load(path: Path) -> np.ndarray | None:
    if not path.is_file():
        return None
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))
