"""Blend tests: the emitted blend state, evaluated in numpy the way GL/Vulkan blend, on
sample framebuffer and material colours, must give collada-fx.md §4's formula.

What the shader writes (output 0, and output 1 for dual-source blending) is computed here
in Python from the plan, and the plan's words are checked against the generated text, so
the chain formula ← blend state ← shader outputs ← shader text is closed.
"""

from __future__ import annotations

import numpy as np
import pytest

from factories import material
from fxc.blend import LUMINANCE, MODES, plan_blend
from fxc.generate import generate
from fxc.targets import TARGET_NAMES, load_target
from fxc.targets.vulkan import vk_blend_factor

RNG = np.random.default_rng(1234)
N = 64
LUM = np.array(LUMINANCE)


def _factor(name: str, src0, src1, dst, const):
    one = np.ones_like(src0)
    a = lambda v: np.repeat(v[:, 3:4], 4, axis=1)  # noqa: E731
    table = {
        "GL_ZERO": 0 * one, "GL_ONE": one,
        "GL_SRC_COLOR": src0, "GL_ONE_MINUS_SRC_COLOR": one - src0,
        "GL_SRC_ALPHA": a(src0), "GL_ONE_MINUS_SRC_ALPHA": one - a(src0),
        "GL_DST_COLOR": dst, "GL_ONE_MINUS_DST_COLOR": one - dst,
        "GL_DST_ALPHA": a(dst), "GL_ONE_MINUS_DST_ALPHA": one - a(dst),
        "GL_SRC1_COLOR": src1, "GL_ONE_MINUS_SRC1_COLOR": one - src1,
        "GL_SRC1_ALPHA": a(src1), "GL_ONE_MINUS_SRC1_ALPHA": one - a(src1),
    }
    if const is not None:
        c = np.broadcast_to(np.array(const, dtype=float), src0.shape)
        table.update({"GL_CONSTANT_COLOR": c, "GL_ONE_MINUS_CONSTANT_COLOR": one - c,
                      "GL_CONSTANT_ALPHA": a(c), "GL_ONE_MINUS_CONSTANT_ALPHA": one - a(c)})
    return table[name]


def evaluate(state: dict, src0, src1, dst):
    """The fixed-function blend: rgb with the colour factors, alpha with the alpha ones."""
    if not state["enable"]:
        return src0.copy()
    assert state["op"] == "GL_FUNC_ADD"
    k = state["constant"]
    sc, dc = _factor(state["src_color"], src0, src1, dst, k), _factor(state["dst_color"],
                                                                     src0, src1, dst, k)
    sa, da = _factor(state["src_alpha"], src0, src1, dst, k), _factor(state["dst_alpha"],
                                                                     src0, src1, dst, k)
    out = np.empty_like(src0)
    out[:, :3] = src0[:, :3] * sc[:, :3] + dst[:, :3] * dc[:, :3]
    out[:, 3] = src0[:, 3] * sa[:, 3] + dst[:, 3] * da[:, 3]
    return np.clip(out, 0.0, 1.0)


def shader_outputs(plan, mat_rgb, t, tr):
    """What the generated fragment shader writes for this plan (see common.frag.j2)."""
    lum = np.clip((t[:, :3] @ LUM) * tr, 0, 1)
    opacity = np.clip(t[:, 3] * tr, 0, 1)
    alpha = {"one": np.ones(len(t)), "opacity": opacity, "inverse_opacity": 1 - opacity,
             "luminance": lum, "inverse_luminance": 1 - lum}[plan.alpha]
    src0 = np.column_stack([mat_rgb, alpha])
    src1 = np.zeros_like(src0)
    if plan.factor == "transparent":
        src1 = np.column_stack([np.clip(t[:, :3] * tr, 0, 1), lum])
    return src0, src1


def formula(mode: str, fb, mat_rgb, t, tr):
    """collada-fx.md §4, rgb (and alpha for the RGB modes), mat.a = 1."""
    rgb = {
        "A_ONE": lambda: fb[:, :3] * (1 - t[:, 3:4] * tr) + mat_rgb * (t[:, 3:4] * tr),
        "A_ZERO": lambda: fb[:, :3] * (t[:, 3:4] * tr) + mat_rgb * (1 - t[:, 3:4] * tr),
        "RGB_ZERO": lambda: fb[:, :3] * (t[:, :3] * tr) + mat_rgb * (1 - t[:, :3] * tr),
        "RGB_ONE": lambda: fb[:, :3] * (1 - t[:, :3] * tr) + mat_rgb * (t[:, :3] * tr),
    }[mode]()
    lum = (t[:, :3] @ LUM) * tr
    alpha = {"RGB_ZERO": fb[:, 3] * lum + (1 - lum), "RGB_ONE": fb[:, 3] * (1 - lum) + lum}
    return rgb, alpha.get(mode)


def _samples(grey: bool = False):
    fb = RNG.random((N, 4))
    mat = RNG.random((N, 3))
    t = RNG.random((N, 4))
    if grey:
        t[:, 1] = t[:, 2] = t[:, 0]
    return fb, mat, t


ALPHA_LINES = {
    "one": "float fxAlpha = 1.0;",
    "opacity": "float fxAlpha = clamp(fxTransparent.a * fxTransparency, 0.0, 1.0);",
    "inverse_opacity": "float fxAlpha = 1.0 - clamp(fxTransparent.a * fxTransparency",
    "luminance": "float fxAlpha = clamp(fx_luminance(fxTransparent.rgb) * fxTransparency",
    "inverse_luminance": "float fxAlpha = 1.0 - clamp(fx_luminance(fxTransparent.rgb) *",
}


@pytest.mark.parametrize("target", TARGET_NAMES)
@pytest.mark.parametrize("textured", [False, True], ids=["color", "texture"])
@pytest.mark.parametrize("mode", MODES)
def test_blend_matches_formula(mode: str, textured: bool, target: str) -> None:
    t_obj = load_target(target)
    tr = 0.8
    exact = not (textured and mode.startswith("RGB") and not t_obj.dual_source_blend)
    fb, mat, t = _samples()
    if not textured:
        t[:] = (0.2, 0.4, 0.6, 0.7)  # one colour: what a <color> t gives every fragment
    prog = generate(material("phong", textured=textured, mode=mode,
                             transparent=(0.2, 0.4, 0.6, 0.7), transparency=tr), target)
    plan = plan_blend(mode, t_obj, per_pixel=textured, transparent=(0.2, 0.4, 0.6, 0.7),
                      transparency=tr)
    blend = prog.info.states["blend"]
    assert {k: v for k, v in blend.items() if k != "vk"} == plan.state
    assert ALPHA_LINES[plan.alpha] in prog.fragment
    assert ("fx_frag_factor = vec4(fxFactor" in prog.fragment) == (plan.factor is not None)
    src0, src1 = shader_outputs(plan, mat, t, tr)
    got = evaluate(blend, src0, src1, fb)
    want_rgb, want_alpha = formula(mode, fb, mat, t, tr)
    codes = {d.code for d in prog.diagnostics}
    if exact:
        np.testing.assert_allclose(got[:, :3], want_rgb, atol=1e-6)
        assert "FXC110" not in codes
    else:
        # gles2 without dual-source: one luminance factor for all channels
        lum = (t[:, :3] @ LUM)[:, None] * tr
        approx = fb[:, :3] * lum + mat * (1 - lum) if mode == "RGB_ZERO" else \
            fb[:, :3] * (1 - lum) + mat * lum
        np.testing.assert_allclose(got[:, :3], approx, atol=1e-6)
        assert np.abs(got[:, :3] - want_rgb).max() > 1e-3  # coloured texels do differ
        assert "FXC110" in codes
        gfb, gmat, gt = _samples(grey=True)  # ... and grey ones do not
        g0, g1 = shader_outputs(plan, gmat, gt, tr)
        np.testing.assert_allclose(evaluate(blend, g0, g1, gfb)[:, :3],
                                   formula(mode, gfb, gmat, gt, tr)[0], atol=1e-6)
    if want_alpha is not None:
        np.testing.assert_allclose(got[:, 3], want_alpha, atol=1e-6)
    elif mode in ("A_ONE", "A_ZERO"):
        a = src0[:, 3]
        np.testing.assert_allclose(got[:, 3], np.clip(a + fb[:, 3] * (1 - a), 0, 1), atol=1e-6)
    if target == "vulkan":
        vk = blend["vk"]
        assert vk["srcColorBlendFactor"] == vk_blend_factor(blend["src_color"])
        assert vk["dstAlphaBlendFactor"] == vk_blend_factor(blend["dst_alpha"])
        if blend["dual_source"]:
            assert "dualSrcBlend" in prog.info.requires


@pytest.mark.parametrize("target", TARGET_NAMES)
def test_opaque_is_not_blended(target: str) -> None:
    prog = generate(material("lambert"), target)
    assert prog.info.states["blend"]["enable"] is False
    assert prog.info.states["depth"]["write_enable"] is True
    assert prog.info.states["transparency"] == {"mode": None, "method": "opaque"}


def test_rgb_colour_uses_constant_blend_colour() -> None:
    prog = generate(material("lambert", mode="RGB_ONE", transparent=(0.2, 0.4, 0.6, 0.7),
                             transparency=0.5), "gles2")
    k = prog.info.states["blend"]["constant"]
    np.testing.assert_allclose(k[:3], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(k[3], np.dot([0.1, 0.2, 0.3], LUM))
    assert prog.info.states["transparency"]["method"] == "constant"
    assert "fxTransparent" not in prog.fragment  # the blend unit does it all
    assert not prog.diagnostics


def test_methods_per_target() -> None:
    want = {
        ("glsl", "RGB_ZERO", True): "dual_source", ("vulkan", "RGB_ONE", True): "dual_source",
        ("gles2", "RGB_ZERO", True): "luminance_alpha", ("gles2", "RGB_ONE", False): "constant",
        ("gles2", "A_ONE", True): "alpha", ("vulkan", "A_ZERO", False): "alpha",
    }
    for (target, mode, textured), method in want.items():
        prog = generate(material("blinn", textured=textured, mode=mode), target)
        assert prog.info.states["transparency"]["method"] == method, (target, mode, textured)
