"""Transparency as blend state: COLLADA's four opaque modes on each target.

collada-fx.md §4 defines the result of each mode (fb = framebuffer, mat = shaded colour,
t = <transparent>, tr = <transparency>):

    A_ONE     fb*(1 - t.a*tr) + mat*(t.a*tr)
    A_ZERO    fb*(t.a*tr)     + mat*(1 - t.a*tr)
    RGB_ZERO  fb.c*(t.c*tr)   + mat.c*(1 - t.c*tr)     alpha: luminance(t.rgb)*tr
    RGB_ONE   fb.c*(1 - t.c*tr) + mat.c*(t.c*tr)

A blend plan is the pair (what the fragment shader writes, which fixed-function blend state
combines it with the framebuffer). The shader side is named by two words the templates
branch on: `alpha` (what output 0's alpha holds) and `factor` (whether output 1 of
dual-source blending holds the per-channel factor). How each target does each mode:

- A_ONE / A_ZERO, colour or texture t, every target: ordinary alpha blending
  (SRC_ALPHA, ONE_MINUS_SRC_ALPHA); the shader writes alpha t.a*tr or 1 - t.a*tr.
- RGB_ZERO / RGB_ONE, colour t, every target: constant blend colour
  (ONE_MINUS_CONSTANT_COLOR / CONSTANT_COLOR or the reverse) with the blend colour
  (t.rgb*tr, luminance(t.rgb)*tr) computed from the material's values; the shader writes mat.
- RGB_ZERO / RGB_ONE, texture t (or a per-pixel transparency), targets with dual-source
  blending (glsl, vulkan): the shader writes the factor (t.rgb*tr, luminance*tr) to the
  second output and the blend uses SRC1_COLOR / ONE_MINUS_SRC1_COLOR.
- The same on a target without dual-source blending (gles2): one factor for all three
  channels, luminance(t.rgb)*tr, through ordinary alpha blending; exact only where t is grey,
  and reported with FXC110.

Alpha of the framebuffer: A modes and the gles2 approximation composite coverage
(ONE, ONE_MINUS_SRC_ALPHA, so fb.a' = a + fb.a*(1 - a)); the RGB modes blend alpha with
the luminance factor as the table says.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .diagnostics import make
from .interface import LUMINANCE
from .model import Diagnostic, Origin
from .targets import Target

MODES = ("A_ONE", "RGB_ZERO", "A_ZERO", "RGB_ONE")

OPAQUE_STATE = {
    "enable": False, "src_color": "GL_ONE", "dst_color": "GL_ZERO", "src_alpha": "GL_ONE",
    "dst_alpha": "GL_ZERO", "op": "GL_FUNC_ADD", "constant": None, "dual_source": False,
}


@dataclass(frozen=True)
class BlendPlan:
    """The shader's side and the blend state's side of one transparency mode on one target.

    alpha: one | opacity (t.a*tr) | inverse_opacity (1 - t.a*tr) |
           luminance (lum(t.rgb)*tr) | inverse_luminance (1 - lum(t.rgb)*tr)
    factor: None, or "transparent": output 1 = (t.rgb*tr, lum(t.rgb)*tr), clamped to [0, 1]
    uses_transparent: whether the shader reads t and tr at all
    state: the blend state with GL enum names (see OPAQUE_STATE for the keys)
    method: a word for the manifest and docs: opaque | alpha | constant | dual_source |
            luminance_alpha
    """

    mode: str | None
    alpha: str
    factor: str | None
    uses_transparent: bool
    state: dict
    method: str
    diagnostics: tuple[Diagnostic, ...] = ()


def luminance(rgb) -> float:
    return sum(c * w for c, w in zip(rgb, LUMINANCE))


def blend_constant(transparent: tuple[float, ...], transparency: float, mode: str,
                   origin: Origin | None) -> tuple[list[float], tuple[Diagnostic, ...]]:
    """The constant blend colour (t.rgb*tr, luminance(t.rgb)*tr) of an RGB mode.

    Each value is finite, but their product need not be: `<transparent>` 1e300 times
    `<transparency>` 1e300 is inf, and JSON has no inf. Such a factor is an error, FXC119,
    and is clamped to [0, 1] (what a fixed-point framebuffer does with any blend factor),
    so that the manifest stays JSON and the other materials are written.
    """
    k = [float(c) * float(transparency) for c in transparent[:3]]
    k.append(luminance(k))
    if all(math.isfinite(x) for x in k):
        return k, ()
    clamped = [0.0 if math.isnan(x) else min(1.0, max(0.0, x)) for x in k]
    diag = make("error", "FXC119", f"{mode}: the blend factors t.rgb*tr = <transparent> "
                f"{tuple(transparent[:3])} x <transparency> {transparency} overflow a number "
                f"(luminance {k[3]}); clamped to {clamped}", origin)
    return clamped, (diag,)


def _state(src_c: str, dst_c: str, src_a: str, dst_a: str, *, constant=None,
           dual: bool = False) -> dict:
    return {
        "enable": True, "src_color": src_c, "dst_color": dst_c, "src_alpha": src_a,
        "dst_alpha": dst_a, "op": "GL_FUNC_ADD",
        "constant": None if constant is None else [float(x) for x in constant],
        "dual_source": dual,
    }


def plan_blend(
    mode: str | None,
    target: Target,
    *,
    per_pixel: bool = False,
    transparent: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0),
    transparency: float = 1.0,
    origin: Origin | None = None,
) -> BlendPlan:
    """The blend plan for `mode` on `target`.

    `per_pixel` is true when t (or tr) comes from a texture; otherwise `transparent` and
    `transparency` are the material's values, used for the constant blend colour.
    """
    if mode is None:
        return BlendPlan(None, "one", None, False, dict(OPAQUE_STATE), "opaque")
    if mode not in MODES:
        raise ValueError(f"unknown transparency mode {mode!r}")
    if mode in ("A_ONE", "A_ZERO"):
        alpha = "opacity" if mode == "A_ONE" else "inverse_opacity"
        state = _state("GL_SRC_ALPHA", "GL_ONE_MINUS_SRC_ALPHA", "GL_ONE",
                       "GL_ONE_MINUS_SRC_ALPHA")
        return BlendPlan(mode, alpha, None, True, state, "alpha")
    zero = mode == "RGB_ZERO"
    if not per_pixel and target.constant_blend:
        k, problem = blend_constant(transparent, transparency, mode, origin)
        if zero:  # fb*k + mat*(1-k)
            state = _state("GL_ONE_MINUS_CONSTANT_COLOR", "GL_CONSTANT_COLOR",
                           "GL_ONE_MINUS_CONSTANT_ALPHA", "GL_CONSTANT_ALPHA", constant=k)
        else:  # fb*(1-k) + mat*k
            state = _state("GL_CONSTANT_COLOR", "GL_ONE_MINUS_CONSTANT_COLOR",
                           "GL_CONSTANT_ALPHA", "GL_ONE_MINUS_CONSTANT_ALPHA", constant=k)
        return BlendPlan(mode, "one", None, False, state, "constant", problem)
    if target.dual_source_blend:
        if zero:
            state = _state("GL_ONE_MINUS_SRC1_COLOR", "GL_SRC1_COLOR",
                           "GL_ONE_MINUS_SRC1_ALPHA", "GL_SRC1_ALPHA", dual=True)
        else:
            state = _state("GL_SRC1_COLOR", "GL_ONE_MINUS_SRC1_COLOR",
                           "GL_SRC1_ALPHA", "GL_ONE_MINUS_SRC1_ALPHA", dual=True)
        return BlendPlan(mode, "one", "transparent", True, state, "dual_source")
    # No per-channel factor from the shader: one factor, the luminance, for all channels.
    state = _state("GL_SRC_ALPHA", "GL_ONE_MINUS_SRC_ALPHA", "GL_ONE", "GL_ONE_MINUS_SRC_ALPHA")
    if zero:
        alpha = "inverse_luminance"
        exact = "fb.c*(t.c*tr) + mat.c*(1 - t.c*tr)"
        used = "fb.c*L + mat.c*(1 - L)"
    else:
        alpha = "luminance"
        exact = "fb.c*(1 - t.c*tr) + mat.c*(t.c*tr)"
        used = "fb.c*(1 - L) + mat.c*L"
    diag = make(
        "warning", "FXC110",
        f"{mode} with a textured <transparent> needs a per-channel blend factor, which "
        f"{target.name} cannot take from a shader (no dual-source blending in "
        f"{target.description}); approximated with one factor for all channels, "
        f"L = luminance(t.rgb)*tr: {used} instead of {exact}. The colour is exact where the "
        "texture is grey (r = g = b) and the alpha channel is exact everywhere; coloured "
        "texels tint the background by their luminance instead of their colour.",
        origin,
    )
    return BlendPlan(mode, alpha, None, True, state, "luminance_alpha", (diag,))
