"""The conformance suite's render equivalences, decided where resolution alone can.

Each row of pairs.tsv says two cases must look the same (or not). Many differ only in
how a value is spelled (param vs colour, newparam at another scope, image in another
library): their resolved materials must then be the same. We compare what a renderer
would draw: per shading model the channels it uses (missing = black/0), a texture by its
pixels (a texture of one solid colour *is* that colour) and sampler states, and
transparency by the per-channel weight the blend formula of collada-fx.md §4 gives the
material colour. Sampler filters are compared by what they mean
(`SamplerStates.filters_meant`: 1.4.1's NONE samples as LINEAR_MIPMAP_LINEAR / LINEAR),
and a texture's texcoord set by the set fxc feeds it (an unbound name ending in 1 reads
set 1 when the geometry has it). Rows whose answer depends on how geometry samples a
texture (wrap vs clamp) are listed in RENDER_ONLY and left to the renderer tests.

The suite rows fxc departs from (docs/conformance.md): the errata (ERRATA) and the
diffuse-alpha rows (DIFFUSE_ALPHA).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import pytest
from PIL import Image

from corpus import case_document, corpus_dir, pairs
from fxc.model import SHADING_CHANNELS, ResolvedChannel, ResolvedMaterial
from fxc.pipeline import resolve_files

UNLIT = frozenset({"reflective", "reflectivity", "index_of_refraction", "transparent",
                   "transparency"})
TOL = 2.5 / 255

WRAP = ("wrap", "wrap vs clamp only shows where texcoords leave [0,1]")
#: Rows that cannot be decided without rendering: the two sides differ only in the named
#: sampler states. Keyed by the case's folder name and the reference name of pairs.tsv.
RENDER_ONLY = {
    ("clamp", "_reference_wrap"): WRAP,
    ("wrap_clamp", "_reference_wrap"): WRAP,
    ("wrap_clamp", "clamp"): WRAP,
}

#: Rows that hold only because an unbound texcoord name ending in 1 reads set 1 when the
#: bound geometry has it (collada-fx.md §3): the cases leave TEX1 unbound, the reference
#: binds it to set 1. Checked below to really be unbound (FXC035 says which set and why).
UNBOUND_TEXCOORD = {("twoImages", "_reference_twoImages"),
                    ("twoImagesDiffDir", "_reference_twoImages")}
#: Rows that hold only because 1.4.1's absent filters (NONE) sample like
#: LINEAR_MIPMAP_LINEAR / LINEAR, which the references write.
DEFAULT_FILTER = {("singleImage", "_reference_oneImage"),
                  ("imageDiffDir", "_reference_oneImage"),
                  ("2Images", "_reference_twoImages"),
                  ("2ImagesDiffDir", "_reference_twoImages")}

#: A departure from the suite (docs/conformance.md): it expects a diffuse colour's alpha
#: to show. fxc never lets diffuse alpha affect opacity, <transparent> declared or not:
#: real exporters write diffuse alpha 0 on opaque materials, and collada-fx.md §4's
#: formulas never read it, so fxc resolves (and renders) these pairs the same.
DIFFUSE_ALPHA = {("alpha", "_reference_alpha")}

#: The suite's errata (corpus README): these documents declare another opaque mode than
#: their names say. fxc follows the document, so these `equal` rows come out different.
ERRATA = {
    "effect_blinn_transparent_a_zero", "effect_phong_transparent_a_zero",
    "effect_blinn_transparent_rgb_one", "effect_phong_transparent_rgb_one",
    "effect_blinn_transparent_texture_azero", "effect_phong_transparent_texture_azero",
    "effect_blinn_transparent_texture_rgbone", "effect_phong_transparent_texture_rgbone",
}


@cache
def resolved(path: Path) -> tuple[ResolvedMaterial, ...]:
    """The materials a viewer of the case draws: those the scene binds, in document order
    (all of them when the scene binds none)."""
    (doc,) = resolve_files([path], corpus_dir())
    assert not [d for d in doc.diagnostics if d.severity == "error"], doc.diagnostics
    drawn = tuple(m for m in doc.materials if m.instanced)
    return drawn or doc.materials


@cache
def texels(path: str) -> tuple[tuple[float, ...] | None, bytes]:
    """(the colour when every pixel is the same, else None; the pixel bytes)."""
    with Image.open(corpus_dir() / path) as im:
        rgba = im.convert("RGBA")
    colors = rgba.getcolors(maxcolors=1)
    solid = tuple(c / 255 for c in colors[0][1]) if colors else None
    return solid, rgba.tobytes()


def channel_look(ch: ResolvedChannel | None, default: tuple, rgb_only: bool = False) -> tuple:
    """What a renderer draws for a channel; `rgb_only` for the lit colours, whose alpha
    the shading formulas of collada-fx.md §4 never read."""
    keep = slice(0, 3) if rgb_only else slice(None)
    if ch is None:
        return ("value", default[keep])
    if ch.kind != "texture":
        return ("value", ch.value[keep])
    img = ch.texture.image
    if img is None or not img.exists:
        return ("missing", img.id if img else None)
    solid, data = texels(img.path)
    if solid is not None:
        return ("value", solid[keep])
    s = ch.texture.states
    return ("texture", data, {"input_set": ch.input_set, "wrap": (s.wrap_s, s.wrap_t),
                              "filter": s.filters_meant()})


def opacity(m: ResolvedMaterial) -> tuple:
    """Per-channel weight of the material colour in the blended result (1 = opaque)."""
    if m.transparent_mode is None:
        return ("value", (1.0, 1.0, 1.0))
    t = channel_look(m.channels.get("transparent"), (0.0, 0.0, 0.0, 1.0))
    tr_ch = m.channels.get("transparency")
    tr = tr_ch.value[0] if tr_ch is not None and tr_ch.value else 1.0
    if t[0] != "value":
        return (m.transparent_mode, t, tr)
    r, g, b, a = (tuple(t[1]) + (1.0,) * 4)[:4]
    mode = m.transparent_mode
    if mode == "A_ONE":
        w = (a * tr,) * 3
    elif mode == "A_ZERO":
        w = (1 - a * tr,) * 3
    elif mode == "RGB_ZERO":
        w = tuple(1 - c * tr for c in (r, g, b))
    else:  # RGB_ONE
        w = tuple(c * tr for c in (r, g, b))
    return ("value", w)


def look(m: ResolvedMaterial) -> dict:
    out: dict = {"shading": m.shading, "opacity": opacity(m)}
    for name in SHADING_CHANNELS.get(m.shading or "", ()):
        if name in UNLIT:
            continue
        default = (0.0,) if name == "shininess" else (0.0, 0.0, 0.0, 1.0)
        out[name] = channel_look(m.channels.get(name), default, rgb_only=name != "shininess")
    return out


def same(a, b, ignore: str | None = None) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k], ignore) for k in a if k != ignore)
    if isinstance(a, tuple | list) and isinstance(b, tuple | list):
        return len(a) == len(b) and all(same(x, y, ignore) for x, y in zip(a, b, strict=True))
    if isinstance(a, float | int) and isinstance(b, float | int):
        return abs(a - b) <= TOL
    return a == b


def looks_equal(ma, mb, ignore: str | None = None) -> bool:
    return len(ma) == len(mb) and all(
        same(look(a), look(b), ignore) for a, b in zip(ma, mb, strict=True))


ROWS = pairs()


def _id(row: dict) -> str:
    return f"{row['case_local_path'].split('StandardDataSets/')[-1]}~{row['reference_case_name_X']}"


def test_pairs_table_is_what_the_readme_says():
    assert sum(r["compare"] == "equal" for r in ROWS) == 178
    assert sum(r["compare"] == "different" for r in ROWS) == 76


@pytest.mark.parametrize("row", ROWS, ids=[_id(r) for r in ROWS])
def test_pair(row):
    case = row["case_local_path"].rstrip("/").split("/")[-1]
    key = (case, row["reference_case_name_X"])
    a = resolved(case_document(row["case_local_path"]))
    b = resolved(case_document(row["reference_case_local_path"]))
    verdict = "equal" if looks_equal(a, b) else "different"
    if key in RENDER_ONLY:
        # These differ only in sampler state: the renderer decides. Check here that the
        # difference is there and that nothing else differs.
        field, reason = RENDER_ONLY[key]
        assert verdict == "different", reason
        assert looks_equal(a, b, ignore=field), f"{case}: more than {field} differs"
        return
    expected = row["compare"]
    if key in UNBOUND_TEXCOORD:
        unbound = [ch for m in a for ch in m.channels.values() if ch.texcoord == "TEX1"]
        assert unbound and all(ch.input_set == 1 for ch in unbound), unbound
    if key in DEFAULT_FILTER:
        written = {ch.texture.states.minfilter for m in a for ch in m.channels.values()
                   if ch.texture is not None}
        assert written == {"NONE"}, f"{case}: expected 1.4.1's default filter, got {written}"
    if key in DIFFUSE_ALPHA:
        expected = "equal"
        assert [m.channels["diffuse"].value[3] for m in a] != [
            m.channels["diffuse"].value[3] for m in b], "the alpha should differ"
    if case in ERRATA and "1_5" in row["case_local_path"]:
        expected = "different"  # suite erratum: the document, not the file name, decides
    assert verdict == expected, (
        f"{case} vs {row['reference_case_name_X']}: resolved materials look {verdict}, "
        f"the suite says {row['compare']}\n a={[look(m) for m in a]}\n b={[look(m) for m in b]}"
    )
