"""gl, osmesa, gles2 and vulkan render every material alike: the examples and every
document of the conformance suite (`cts/` of the carried corpus, tests/corpus.py).

Each backend draws its own target's compile output (glsl for gl and osmesa, gles2, vulkan
SPIR-V), so this checks the three generated programs and the four engines against each
other. Tolerance: `fxc.compare.BACKENDS` (the reason is in its `why`). Images are 64 x 64,
rendered once per test session (`cts_previews`, shared with test_render_pairs.py); Vulkan
runs under VK_LAYER_KHRONOS_validation, and any validation message fails its document.
On a failure the three images are under `tests/_output/test_render_agreement/`.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from corpus import all_documents, corpus_dir
from fxc.compare import BACKENDS as AGREE
from fxc.compare import assert_same
from fxc.model import Diagnostic
from fxc.pipeline import resolve_files
from fxc.preview import render_documents
from fxc.render import BACKENDS
from fxc.render.worker import PACKAGES

ROOT = Path(__file__).resolve().parents[1]
OUTPUT = ROOT / "tests" / "_output" / "test_render_agreement"
SIZE = 64
REFERENCE = "gl"
VALIDATION = {**os.environ, "VK_INSTANCE_LAYERS": "VK_LAYER_KHRONOS_validation"}
BROKEN = ("FXC210", "FXC211", "FXC212")  # backend missing, failing, or validation message


@dataclass(frozen=True, eq=False)
class Previews:
    """Renders of a set of documents: images by (source, material index, backend)."""

    images: dict[tuple[str, int, str], np.ndarray | None]
    diagnostics: dict[tuple[str, int, str], tuple[Diagnostic, ...]]
    materials: dict[str, list[tuple[str | None, bool]]]  # source -> [(id, instanced)]
    all_diagnostics: tuple[Diagnostic, ...]

    def drawn(self, source: str) -> list[int]:
        """What a viewer of the case draws: the materials the scene binds, in document
        order (all of them when it binds none) — as tests/test_corpus_pairs.py decides."""
        mats = self.materials[source]
        return [i for i, (_id, inst) in enumerate(mats) if inst] or list(range(len(mats)))


def render(paths: list[Path], root: Path) -> Previews:
    docs = resolve_files(paths, root)
    rendered, diags = render_documents(docs, root, list(BACKENDS), SIZE, env=VALIDATION)
    unavailable = [d for d in diags if d.code == "FXC210"]
    assert not unavailable, (
        f"a render backend cannot start: {unavailable[0].message}. Debian packages: "
        + "; ".join(f"{b}: {p}" for b, p in PACKAGES.items()))
    return Previews(
        images={(r.source, r.index, r.backend): r.image for r in rendered},
        diagnostics={(r.source, r.index, r.backend): r.diagnostics for r in rendered},
        materials={d.source: [(m.id, m.instanced) for m in d.materials] for d in docs},
        all_diagnostics=tuple(diags))


@cache
def cts_previews() -> Previews:
    root = corpus_dir()
    return render([p for p in all_documents() if "/cts/" in p.as_posix()], root)


@cache
def example_previews() -> Previews:
    return render(sorted((ROOT / "examples").glob("*.dae")), ROOT)


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text)[-120:]


def check_agreement(p: Previews, source: str) -> None:
    mats = p.materials[source]
    for i, (mid, _inst) in enumerate(mats):
        broken = [d.format() for b in BACKENDS for d in p.diagnostics.get((source, i, b), ())
                  if d.code in BROKEN]
        assert not broken, broken
        ref = p.images.get((source, i, REFERENCE))
        for b in BACKENDS:
            img = p.images.get((source, i, b))
            if ref is None or img is None:
                assert ref is None and img is None, (
                    f"{source} material {mid}: rendered on {REFERENCE if ref is not None else b}"
                    f" but not on {b if ref is not None else REFERENCE}")
                codes = {d.code for d in p.diagnostics.get((source, i, b), ())}
                assert "FXC213" in codes, (source, mid, b, codes)  # no program: said so
                continue
            if b == REFERENCE:
                continue
            assert_same(img, ref, AGREE, OUTPUT / _safe(source), f"{_safe(str(mid))}.{b}",
                        f"{source} material {mid}: {b} vs {REFERENCE}")


def _cts_sources() -> list[str]:
    """The CTS documents as their ResolvedDocument.source (relative to the corpus)."""
    root = corpus_dir().resolve()
    return [p.resolve().relative_to(root).as_posix()
            for p in all_documents() if "/cts/" in p.as_posix()]


CTS = _cts_sources()


@pytest.mark.parametrize("source", sorted((ROOT / "examples").glob("*.dae")),
                         ids=lambda p: p.name)
def test_examples_agree(source: Path) -> None:
    p = example_previews()
    (key,) = [s for s in p.materials if s.endswith(source.name)]
    assert p.materials[key], f"{key} has no materials"
    check_agreement(p, key)


@pytest.mark.parametrize("source", CTS)
def test_cts_agree(source: str) -> None:
    check_agreement(cts_previews(), source)


def test_every_cts_document_was_rendered() -> None:
    p = cts_previews()
    assert sorted(p.materials) == sorted(CTS)
    rendered = sum(1 for (_s, _i, b), img in p.images.items() if b == REFERENCE and
                   img is not None)
    assert rendered >= 700, f"only {rendered} CTS materials rendered"
