"""profile_GLSL, GLES2, GLES, CG and BRIDGE: techniques, passes and params, listed.

The shader content of GLSL and GLES2 is read fully by the programmable-profile work;
here the structure is taken so that `fxc inspect` can list it and resolution can
choose a technique, and nothing inside these profiles can break reading the rest.
"""

from __future__ import annotations

from lxml import etree

from ..document import Document
from ..model import Pass, Technique
from .values import element_children, read_extras, read_params, read_setparams, text_of

_PASS_SKIP = frozenset({"annotate", "extra", "newparam", "setparam", "asset", "program",
                        "shader", "states", "evaluate", "color_target", "depth_target",
                        "stencil_target", "color_clear", "depth_clear", "stencil_clear",
                        "draw", "texture_pipeline"})


def _states(doc: Document, el: etree._Element) -> tuple[tuple[str, dict], ...]:
    holder = el.find(doc.q("states"))
    elems = element_children(holder) if holder is not None else [
        c for c in element_children(el) if doc.local(c) not in _PASS_SKIP
    ]
    return tuple((doc.local(c), dict(c.attrib)) for c in elems)


def _shaders(doc: Document, el: etree._Element) -> tuple[dict, ...]:
    out = []
    for sh in el.iter(doc.q("shader")):
        name = sh.find(doc.q("name"))
        sources = sh.find(doc.q("sources"))
        out.append({
            "stage": sh.get("stage"),
            "entry": (sources.get("entry") if sources is not None else text_of(name)) or None,
            "source": name.get("source") if name is not None else None,
            "line": sh.sourceline,
        })
    return tuple(out)


def read_pass(doc: Document, el: etree._Element) -> Pass:
    return Pass(
        sid=el.get("sid"), params=read_params(doc, el, "pass"), setparams=read_setparams(doc, el),
        states=_states(doc, el), shaders=_shaders(doc, el), origin=doc.origin(el),
    )


def read_programmable_technique(doc: Document, el: etree._Element) -> Technique:
    return Technique(
        sid=el.get("sid"), id=el.get("id"),
        params=read_params(doc, el, "technique"), setparams=read_setparams(doc, el),
        passes=tuple(read_pass(doc, p) for p in el.findall(doc.q("pass"))),
        extras=read_extras(doc, el), origin=doc.origin(el),
    )


def read_code(doc: Document, profile: etree._Element) -> tuple[dict, ...]:
    out = []
    for c in element_children(profile):
        t = doc.local(c)
        if t == "code":
            out.append({"kind": "code", "sid": c.get("sid"), "text": c.text or "",
                        "line": c.sourceline})
        elif t == "include":
            out.append({"kind": "include", "sid": c.get("sid"), "url": c.get("url"),
                        "line": c.sourceline})
    return tuple(out)
