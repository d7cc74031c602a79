"""profile_COMMON: the four fixed shading models and their channels, read as written."""

from __future__ import annotations

from lxml import etree

from ..document import Document
from ..model import CHANNELS, FLOAT_CHANNELS, ChannelSource, CommonShading, Technique
from .values import element_children, param_ref, parse_numbers, read_extras, read_params

SHADING_MODELS = ("constant", "lambert", "phong", "blinn")


def read_channel(doc: Document, el: etree._Element, name: str) -> ChannelSource | None:
    """One channel element: its first child decides whether it is a literal, param or texture."""
    opaque = el.get("opaque") if name == "transparent" else None
    for c in element_children(el):
        t = doc.local(c)
        if t == "color":
            nums = parse_numbers(doc, c, "float", (3, 4))
            if nums is None:
                return None
            return ChannelSource("color", value=nums, opaque=opaque, origin=doc.origin(c))
        if t == "float":
            nums = parse_numbers(doc, c, "float", (1,))
            if nums is None:
                return None
            return ChannelSource("float", value=nums, opaque=opaque, origin=doc.origin(c))
        if t == "param":
            return ChannelSource("param", ref=param_ref(doc, c), opaque=opaque,
                                 origin=doc.origin(c))
        if t == "texture":
            return ChannelSource(
                "texture", texture=c.get("texture"), texcoord=c.get("texcoord"),
                opaque=opaque, extras=read_extras(doc, c), origin=doc.origin(c),
            )
        if t == "extra":
            continue
        doc.diag("warning", "FXC021", f"<{name}> holds <{t}>; ignored", c)
    doc.diag("warning", "FXC021", f"<{name}> is empty; treated as absent", el)
    return None


def read_shading(doc: Document, el: etree._Element) -> CommonShading:
    model = doc.local(el)
    channels: dict[str, ChannelSource] = {}
    for c in element_children(el):
        t = doc.local(c)
        if t in CHANNELS:
            src = read_channel(doc, c, t)
            if src is not None:
                if t in FLOAT_CHANNELS and src.kind in ("color", "texture"):
                    doc.diag("warning", "FXC037",
                             f"<{t}> is a float channel but holds a {src.kind}", c)
                channels[t] = src
        elif t != "extra":
            doc.diag("warning", "FXC021", f"<{t}> is not a channel of <{model}>; ignored", c)
    return CommonShading(model=model, channels=channels, origin=doc.origin(el))


def read_common_technique(doc: Document, el: etree._Element) -> Technique:
    shading = None
    for c in element_children(el):
        t = doc.local(c)
        if t in SHADING_MODELS:
            if shading is None:
                shading = read_shading(doc, c)
            else:
                doc.diag("warning", "FXC021", f"second shading element <{t}> ignored", c)
        elif t not in ("asset", "extra", "newparam", "image"):
            doc.diag("warning", "FXC022", f"<{t}> is not a profile_COMMON shading model", c)
    if shading is None:
        doc.diag("warning", "FXC023",
                 f"technique {el.get('sid')!r} has no constant/lambert/phong/blinn", el)
    return Technique(
        sid=el.get("sid"), id=el.get("id"), common=shading,
        params=read_params(doc, el, "technique"), extras=read_extras(doc, el),
        origin=doc.origin(el),
    )
