"""Reading typed values, samplers, surfaces and newparam/setparam declarations.

Every profile shares these element forms, so they live in one place; the per-profile
readers only decide *where* such declarations may stand.
"""

from __future__ import annotations

import math
import re

from lxml import etree

from ..document import Document
from ..model import Annotation, Param, ParamValue, Sampler, SamplerStates, SetParam, Surface, Value

_NUMERIC = re.compile(r"^(bool|int|float|half|fixed)([1-4](?:x[1-4])?)?$")
_SAMPLERS = frozenset(
    {"sampler1D", "sampler2D", "sampler3D", "samplerCUBE", "samplerRECT", "samplerDEPTH",
     "sampler_states", "texture_pipeline", "sampler_state", "texture_unit"}
)
_STRINGS = frozenset({"enum", "string", "SIDREF", "token"})
_DECL_CHILDREN = frozenset({"annotate", "semantic", "modifier", "extra"})


def element_children(el: etree._Element) -> list[etree._Element]:
    """Child elements only: comments and processing instructions are not content."""
    return [c for c in el if isinstance(c.tag, str)]


def text_of(el: etree._Element | None) -> str:
    return (el.text or "").strip() if el is not None else ""


def int_attr(doc: Document, el: etree._Element, name: str) -> int | None:
    """An integer attribute (input_set, index); bad text is a warning and reads as absent."""
    raw = el.get(name)
    try:
        return int(raw) if raw is not None else None
    except ValueError:
        doc.diag("warning", "FXC020", f"<{doc.local(el)} {name}={raw!r}> is not an integer", el)
        return None


_XS_INT = re.compile(r"[+-]?[0-9]+")
_XS_DOUBLE = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?INF|NaN")


def parse_numbers(doc: Document, el: etree._Element, kind: str) -> tuple | None:
    """The whitespace-separated list in `el`, as bools, ints or floats; None on bad text."""
    words = (el.text or "").split()
    try:
        if kind == "bool":
            out = []
            for w in words:
                lw = w.lower()
                if lw not in ("true", "false", "1", "0"):
                    raise ValueError(w)
                out.append(lw in ("true", "1"))
            return tuple(out)
        if kind == "int":
            if not all(_XS_INT.fullmatch(w) for w in words):
                raise ValueError(words)
            return tuple(int(w) for w in words)
        if not all(_XS_DOUBLE.fullmatch(w) for w in words):  # Python's float() takes more:
            raise ValueError(words)  # '1_0', Arabic digits, 'infinity'
        out = tuple(float(w) for w in words)
    except ValueError:
        doc.diag("error", "FXC020", f"<{doc.local(el)}> holds {' '.join(words)[:60]!r}, "
                 f"which is not a list of {kind} values", el)
        return None
    if not all(math.isfinite(v) for v in out):  # xs:double's INF/NaN: no shader value
        doc.diag("error", "FXC020", f"<{doc.local(el)}> holds {' '.join(words)[:60]!r}: "
                 f"INF and NaN (or numbers beyond a double) are no usable value", el)
        return None
    return out


def expected_count(shape: str | None) -> int:
    if not shape:
        return 1
    if "x" in shape:
        rows, cols = shape.split("x")
        return int(rows) * int(cols)
    return int(shape)


# profile_GLES2 (1.5) spells its value elements as GLSL types; fxc keeps one vocabulary.
_GLES2_ALIASES = {"bvec2": "bool2", "bvec3": "bool3", "bvec4": "bool4", "vec2": "float2",
                  "vec3": "float3", "vec4": "float4", "ivec2": "int2", "ivec3": "int3",
                  "ivec4": "int4", "mat2": "float2x2", "mat3": "float3x3",
                  "mat4": "float4x4"}


def read_value(doc: Document, el: etree._Element) -> ParamValue:
    """Turn a value element (`<float3>`, `<sampler2D>`, `<surface>`, `<enum>`, ...) into data.

    profile_GLES2's GLSL-named elements (`<vec4>`, `<mat4>`, `<ivec2>`...) are read as the
    COLLADA types they stand for (float4, float4x4, int2...).
    """
    tag = doc.local(el)
    tag = _GLES2_ALIASES.get(tag, tag)
    m = _NUMERIC.match(tag)
    if m:
        kind = m.group(1)
        nums = parse_numbers(doc, el, "bool" if kind == "bool" else
                             "int" if kind == "int" else "float")
        if nums is None:
            return None
        want = expected_count(m.group(2))
        if len(nums) != want:
            doc.diag("warning", "FXC020",
                     f"<{tag}> should hold {want} value(s) but holds {len(nums)}", el)
        return Value(tag, nums)
    if tag in _SAMPLERS:
        return read_sampler(doc, el)
    if tag == "surface":
        return read_surface(doc, el)
    if tag in _STRINGS:
        return Value(tag, (text_of(el),))
    if tag == "array":
        return Value("array", tuple(read_value(doc, c) for c in element_children(el)))
    if tag == "usertype":
        return Value("usertype", (el.get("typename"),))
    if tag == "color":  # 1.4.1 profile_COMMON setparams sometimes write <color>
        nums = parse_numbers(doc, el, "float")
        return Value("float4", nums) if nums is not None else None
    return None


def read_sampler(doc: Document, el: etree._Element) -> Sampler:
    states: dict = {}
    source = image_url = None
    for c in element_children(el):
        t = doc.local(c)
        if t == "source":
            source = text_of(c)
        elif t == "instance_image":
            image_url = c.get("url")
        elif t in ("wrap_s", "wrap_t", "wrap_p", "minfilter", "magfilter", "mipfilter"):
            states[t] = text_of(c).upper()
        elif t == "border_color":
            nums = parse_numbers(doc, c, "float")
            if nums is not None:
                states["border_color"] = tuple(nums) + (0.0,) * max(0, 4 - len(nums))
        elif t in ("mipmap_maxlevel", "mip_max_level"):
            states["mipmap_maxlevel"] = _int_or_none(doc, c)
        elif t == "mip_min_level":
            states["mipmap_minlevel"] = _int_or_none(doc, c)
        elif t in ("mipmap_bias", "mip_bias"):
            nums = parse_numbers(doc, c, "float")
            states["mipmap_bias"] = nums[0] if nums else None
        elif t == "max_anisotropy":
            states["max_anisotropy"] = _int_or_none(doc, c)
    return Sampler(type=doc.local(el), source=source, image_url=image_url,
                   states=SamplerStates(**states), origin=doc.origin(el))


def _int_or_none(doc: Document, el: etree._Element) -> int | None:
    nums = parse_numbers(doc, el, "int")
    return nums[0] if nums else None


def read_surface(doc: Document, el: etree._Element) -> Surface:
    init = None
    fmt = None
    for c in element_children(el):
        t = doc.local(c)
        if t == "init_from" and init is None:
            init = text_of(c)
        elif t in ("init_as_null", "init_as_target"):
            init = None
        elif t in ("init_planar", "init_cube", "init_volume") and init is None:
            # <init_from> (some exporters), or the schema's <all|primary|face ref="img"/>
            for inner in c.iter(doc.q("init_from"), doc.q("all"), doc.q("primary"),
                                doc.q("face")):
                init = text_of(inner) or inner.get("ref")
                if init:
                    break
        elif t == "format":
            fmt = text_of(c)
    return Surface(type=el.get("type") or "2D", init_from=init, format=fmt,
                   origin=doc.origin(el))


def read_annotations(doc: Document, el: etree._Element) -> tuple[Annotation, ...]:
    out = []
    for a in el.findall(doc.q("annotate")):
        kids = element_children(a)
        out.append(Annotation(a.get("name") or "", read_value(doc, kids[0]) if kids else None))
    return tuple(out)


def _value_child(doc: Document, el: etree._Element) -> etree._Element | None:
    for c in element_children(el):
        if doc.local(c) not in _DECL_CHILDREN:
            return c
    return None


def read_newparam(doc: Document, el: etree._Element, scope: str) -> Param | None:
    sid = el.get("sid")
    if not sid:
        doc.diag("warning", "FXC021", "<newparam> without a sid cannot be referenced; ignored", el)
        return None
    vel = _value_child(doc, el)
    value = read_value(doc, vel) if vel is not None else None
    if vel is not None and value is None and doc.local(vel) not in ("extra",):
        doc.diag("warning", "FXC021", f"<newparam sid={sid!r}> holds <{doc.local(vel)}>, "
                 "which fxc does not read as a value", vel)
    return Param(
        sid=sid,
        value=value,
        semantic=text_of(el.find(doc.q("semantic"))) or None,
        modifier=text_of(el.find(doc.q("modifier"))) or None,
        annotations=read_annotations(doc, el),
        scope=scope,
        origin=doc.origin(el),
    )


def read_setparam(doc: Document, el: etree._Element) -> SetParam | None:
    ref = el.get("ref")
    if not ref:
        doc.diag("warning", "FXC021", "<setparam> without ref; ignored", el)
        return None
    vel = _value_child(doc, el)
    return SetParam(ref=ref, value=read_value(doc, vel) if vel is not None else None,
                    origin=doc.origin(el))


def read_params(doc: Document, el: etree._Element, scope: str) -> tuple[Param, ...]:
    out = []
    for c in el.findall(doc.q("newparam")):
        p = read_newparam(doc, c, scope)
        if p is not None:
            out.append(p)
    return tuple(out)


def read_setparams(doc: Document, el: etree._Element) -> tuple[SetParam, ...]:
    out = []
    for c in el.findall(doc.q("setparam")):
        p = read_setparam(doc, c)
        if p is not None:
            out.append(p)
    return tuple(out)


def read_extras(doc: Document, el: etree._Element) -> dict:
    """Known exporter extras kept as data: double_sided and bump maps, by technique profile.

    Everything else inside `<extra>` is legal and ignored; nothing here may fail a parse.
    """
    out: dict = {}
    for extra in el.findall(doc.q("extra")):
        for tech in extra.findall(doc.q("technique")):
            profile = tech.get("profile") or ""
            for c in tech.iter():
                if not isinstance(c.tag, str):
                    continue
                name = etree.QName(c).localname
                if name == "double_sided":
                    out.setdefault("double_sided", {})[profile] = text_of(c) in ("1", "true")
                elif name == "bump":
                    tex = c.find(doc.q("texture"))
                    if tex is not None:
                        out.setdefault("bump", {})[profile] = {
                            "texture": tex.get("texture"), "texcoord": tex.get("texcoord"),
                            "line": c.sourceline,
                        }
    return out
