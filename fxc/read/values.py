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


def param_ref(doc: Document, el: etree._Element) -> str | None:
    """The sid a `<param>` names: its ref=, or (FCollada-era documents) its text.

    `<param>myAmbient</param>` says plainly which newparam it means, and the importers of
    its day read it so; fxc does too, with a warning (FXC026), rather than fail the channel.
    """
    ref = el.get("ref")
    if ref is None and text_of(el):
        ref = text_of(el)
        doc.diag("warning", "FXC026", f"<param>{ref}</param> has no ref=; read as "
                 f"<param ref={ref!r}/>", el)
    return ref


#: The largest index an integer attribute may hold: texcoord sets and state indices count
#: things a GPU has a handful of; beyond this a number is a mistake (or an attack on the
#: location arithmetic: `fx_texcoord99999999999`), never a choice.
MAX_INDEX = 255


def int_attr(doc: Document, el: etree._Element, name: str) -> int | None:
    """A non-negative integer attribute (input_set, index) as xs:nonNegativeInteger says.

    Text that is no integer is a warning and reads as absent; a negative or huge number
    (past MAX_INDEX) is an error, FXC029, and reads as absent too: `input_set="-5"` would
    otherwise become the shader name `fx_texcoord-5`, which only glslang notices.
    """
    raw = el.get(name)
    if raw is None:
        return None
    text = raw.strip(XML_SPACE)
    if not _XS_INT.fullmatch(text):
        doc.diag("warning", "FXC020", f"<{doc.local(el)} {name}={raw!r}> is not an integer", el)
        return None
    value = int(text) if len(text) <= 20 else MAX_INDEX + 1
    if not 0 <= value <= MAX_INDEX:
        doc.diag("error", "FXC029", f"<{doc.local(el)} {name}={raw[:30]!r}> is out of range "
                 f"(0 to {MAX_INDEX}); ignored", el)
        return None
    return value


_XS_INT = re.compile(r"[+-]?[0-9]+")
#: XML's whitespace (production S): a list splits only at these. str.split() also splits
#: at a no-break space, U+2028 and the like, which a list of numbers must not contain.
XML_SPACE = " \t\r\n"
_XML_SPLIT = re.compile(r"[ \t\r\n]+")


def xml_words(text: str | None) -> list[str]:
    """The items of an XML list value: split at XML whitespace only."""
    return [w for w in _XML_SPLIT.split(text or "") if w]
_XS_DOUBLE = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?INF|NaN")
#: The strict number grammar, shared with the render-state reader (fxc.programmable.states).
XS_INT, XS_DOUBLE = _XS_INT, _XS_DOUBLE


_DECIMAL_COMMA = re.compile(r"[+-]?[0-9]+,[0-9]+(?:[eE][+-]?[0-9]+)?")


def decimal_commas(words: list[str], counts: tuple[int, ...] = ()) -> tuple[float, ...] | None:
    """The floats a comma-locale exporter meant (`0,588235 1,000000`), or None.

    Only when every item is digits,digits: one comma each, so none can be a separator
    between values (`1,2,3` is refused). Where the element's size is known (`counts`), the
    decimal reading must give that many values, for `1,5 2,5` could also be four values
    written with separators: in a <float2> it is two decimals, in a <float4> it is refused.
    """
    if not words or not all(_DECIMAL_COMMA.fullmatch(w) for w in words):
        return None
    if counts and len(words) not in counts:
        return None
    return tuple(float(w.replace(",", ".")) for w in words)


def parse_numbers(doc: Document, el: etree._Element, kind: str, counts: tuple[int, ...] = ()
                  ) -> tuple | None:
    """The whitespace-separated list in `el`, as bools, ints or floats; None on bad text.

    `counts` are the sizes the element may have (none: any); they decide whether commas in
    a float list are decimal commas (FXC025, a lenient reading) or an unreadable list.
    """
    words = xml_words(el.text)
    if kind == "float" and not all(_XS_DOUBLE.fullmatch(w) for w in words):
        comma = decimal_commas(words, counts)
        if comma is not None:
            doc.diag("warning", "FXC025", f"<{doc.local(el)}> holds {' '.join(words)[:60]!r}:"
                     " decimal commas read as decimal points", el)
            if all(math.isfinite(v) for v in comma):  # 1111...1,5: beyond a double
                return comma
            doc.diag("error", "FXC020", f"<{doc.local(el)}> holds {' '.join(words)[:60]!r}: "
                     "numbers beyond a double are no usable value", el)
            return None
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
        comma = kind == "float" and "," in (el.text or "")
        hint = ("; commas are read as decimal commas only when every item is digits,digits "
                "and the count fits the element" if comma else "")
        odd = sorted({f"U+{ord(c):04X}" for c in (el.text or "") if c.isspace()
                      and c not in XML_SPACE})
        if odd:
            hint += (f"; it holds {', '.join(odd)}, which is not XML whitespace (only space, "
                     "tab, CR and LF separate values)")
        doc.diag("error", "FXC020", f"<{doc.local(el)}> holds {' '.join(words)[:60]!r}, "
                 f"which is not a list of {kind} values{hint}", el)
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
        want = expected_count(m.group(2))
        nums = parse_numbers(doc, el, "bool" if kind == "bool" else
                             "int" if kind == "int" else "float", (want,))
        if nums is None:
            return None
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
        nums = parse_numbers(doc, el, "float", (3, 4))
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
            nums = parse_numbers(doc, c, "float", (3, 4))
            if nums is not None:
                states["border_color"] = tuple(nums) + (0.0,) * max(0, 4 - len(nums))
        elif t in ("mipmap_maxlevel", "mip_max_level"):
            states["mipmap_maxlevel"] = _int_or_none(doc, c)
        elif t == "mip_min_level":
            states["mipmap_minlevel"] = _int_or_none(doc, c)
        elif t in ("mipmap_bias", "mip_bias"):
            nums = parse_numbers(doc, c, "float", (1,))
            states["mipmap_bias"] = nums[0] if nums else None
        elif t == "max_anisotropy":
            states["max_anisotropy"] = _int_or_none(doc, c)
    return Sampler(type=doc.local(el), source=source, image_url=image_url,
                   states=SamplerStates(**states), origin=doc.origin(el))


def _int_or_none(doc: Document, el: etree._Element) -> int | None:
    nums = parse_numbers(doc, el, "int")
    if nums and nums[0] > 0xFFFFFFFF:  # xs:unsignedInt at most; float() of 10**400 raises
        doc.diag("error", "FXC029", f"<{doc.local(el)}>{str(nums[0])[:20]}...</"
                 f"{doc.local(el)}> is out of range (at most 4294967295); ignored", el)
        return None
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
    said = len(doc.loader.diagnostics)
    value = read_value(doc, vel) if vel is not None else None
    # no value and nothing said why (a refused text says so itself: FXC020): an element
    # fxc does not read
    if vel is not None and value is None and doc.local(vel) not in ("extra",) and \
            len(doc.loader.diagnostics) == said:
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
                            "line": doc.line(c),
                        }
    return out
