"""profile_GLSL and profile_GLES2 (and the structure of CG, GLES, BRIDGE): read as written.

Both COLLADA versions are read into one model:

- 1.4.1: `<technique><pass>` holds render states as direct children and
  `<shader stage="VERTEXPROGRAM|FRAGMENTPROGRAM">` with `<name source="code-sid">entry`,
  `<compiler_target>`, `<compiler_options>` and `<bind symbol>`.
- 1.5: `<pass>` holds `<states>`, `<program>` with `<shader stage><sources entry>` of
  `<inline>`/`<import ref>`, `<bind_attribute>` and `<bind_uniform>`, and `<evaluate>`.

profile_CG shares 1.4.1's pass shape, so it is read the same way (fxc lists it but does
not compile it). Nothing inside these profiles may break reading the rest: unknown
elements are kept as render states or ignored, never raised.

Shader text (`<code>`, `<inline>`, `<include>`d files) is also split into `SourcePiece`s
with `#include` directives expanded (`fxc.read.includes`), because later stages must not
touch files. A texture state's inline `<value>` sampler is kept as `RenderState.sampler`.
"""

from __future__ import annotations

from dataclasses import replace

from lxml import etree

from ..document import Document, over
from ..model import (
    AttributeBinding,
    CodeBlock,
    Origin,
    Pass,
    RenderState,
    Shader,
    SourceRef,
    Technique,
    UniformBinding,
)
from .includes import expand, shader_file_text
from .values import (
    element_children,
    int_attr,
    param_ref,
    read_annotations,
    read_extras,
    read_params,
    read_sampler,
    read_setparams,
    read_value,
    text_of,
)

# Pass children that are not render states (both versions).
_NOT_STATES = frozenset({"annotate", "extra", "newparam", "setparam", "asset", "program",
                         "shader", "states", "evaluate", "color_target", "depth_target",
                         "stencil_target", "color_clear", "depth_clear", "stencil_clear",
                         "draw"})
_EVALUATE = ("color_target", "depth_target", "stencil_target", "color_clear",
             "depth_clear", "stencil_clear", "draw")
_TEXTURE_STATES = frozenset({"texture1D", "texture2D", "texture3D", "textureCUBE",
                             "textureRECT", "textureDEPTH"})


def code_text(el: etree._Element) -> str:
    """The shader text of a `<code>`/`<inline>`: an XML comment inside it is dropped but its
    line breaks kept (`.text` alone stopped at the comment and lost the rest)."""
    parts = [el.text or ""]
    for child in el:
        if isinstance(child.tag, str):
            parts.append("".join(child.itertext()))
        else:  # a comment or processing instruction
            parts.append("\n" * (child.text or "").count("\n"))
        parts.append(child.tail or "")
    return "".join(parts)


def read_state(doc: Document, el: etree._Element) -> RenderState:
    values: dict[str, str] = {}
    params: dict[str, str] = {}
    sampler = None
    if el.get("value") is not None:
        values["value"] = el.get("value")
    if el.get("param") is not None:
        params["value"] = el.get("param")
    for c in element_children(el):
        name = doc.local(c)
        if name == "param":  # 1.4.1 texture states hold <param>sampler</param>
            params["value"] = text_of(c) or c.get("ref") or ""
            continue
        if name == "value" and doc.local(el) in _TEXTURE_STATES:  # an inline sampler
            kind = "sampler" + doc.local(el)[len("texture"):]
            sampler = replace(read_sampler(doc, c), type=kind)
            continue
        if c.get("value") is not None:
            values[name] = c.get("value")
        elif text_of(c):
            values[name] = text_of(c)
        if c.get("param") is not None:
            params[name] = c.get("param")
    return RenderState(doc.local(el), values, params, int_attr(doc, el, "index"),
                       doc.origin(el), sampler)


def read_binding(doc: Document, el: etree._Element) -> UniformBinding | None:
    symbol = el.get("symbol")
    if not symbol:
        doc.diag("warning", "FXC021", f"<{doc.local(el)}> without symbol; ignored", el)
        return None
    for c in element_children(el):
        if doc.local(c) == "param":
            return UniformBinding(symbol, param=param_ref(doc, c), origin=doc.origin(el))
        value = read_value(doc, c)
        if value is not None:
            return UniformBinding(symbol, value=value, origin=doc.origin(el))
    doc.diag("warning", "FXC021", f"<{doc.local(el)} symbol={symbol!r}> binds nothing", el)
    return UniformBinding(symbol, origin=doc.origin(el))


def _bindings(doc: Document, el: etree._Element, tag: str) -> tuple[UniformBinding, ...]:
    out = []
    for b in el.findall(doc.q(tag)):
        ub = read_binding(doc, b)
        if ub is not None:
            out.append(ub)
    return tuple(out)


def read_shader(doc: Document, el: etree._Element) -> Shader:
    sources = el.find(doc.q("sources"))
    if sources is not None:  # 1.5
        refs = []
        for c in element_children(sources):
            t = doc.local(c)
            if t == "inline":
                text = code_text(c)
                refs.append(SourceRef("inline", text=text, origin=doc.origin(c),
                                      pieces=expand(doc, text, doc.origin(c), c)))
            elif t == "import":
                refs.append(SourceRef("import", ref=c.get("ref"), origin=doc.origin(c)))
        compiler = el.find(doc.q("compiler"))
        return Shader(
            stage=el.get("stage") or "", entry=sources.get("entry") or "main",
            sources=tuple(refs),
            compiler_target=compiler.get("target") if compiler is not None else None,
            compiler_options=compiler.get("options") if compiler is not None else None,
            bindings=_bindings(doc, el, "bind_uniform"), origin=doc.origin(el),
        )
    name = el.find(doc.q("name"))
    refs = (SourceRef("import", ref=name.get("source"), origin=doc.origin(name)),) \
        if name is not None and name.get("source") else ()
    return Shader(
        stage=el.get("stage") or "", entry=text_of(name) or "main", sources=refs,
        compiler_target=text_of(el.find(doc.q("compiler_target"))) or None,
        compiler_options=text_of(el.find(doc.q("compiler_options"))) or None,
        bindings=_bindings(doc, el, "bind"), origin=doc.origin(el),
    )


def _evaluate(doc: Document, el: etree._Element) -> dict:
    holder = el.find(doc.q("evaluate"))
    holder = holder if holder is not None else el  # 1.4.1 puts targets in the pass itself
    out: dict = {}
    for c in element_children(holder):
        t = doc.local(c)
        if t in _EVALUATE:
            out.setdefault(t, []).append({**dict(c.attrib), "text": text_of(c) or None,
                                          "line": doc.line(c)})
    return out


def read_pass(doc: Document, el: etree._Element) -> Pass:
    states_el = el.find(doc.q("states"))
    state_elems = element_children(states_el) if states_el is not None else [
        c for c in element_children(el) if doc.local(c) not in _NOT_STATES]
    program = el.find(doc.q("program"))
    if program is not None:  # 1.5
        shaders = tuple(read_shader(doc, s) for s in program.findall(doc.q("shader")))
        attributes = tuple(
            AttributeBinding(b.get("symbol") or "", text_of(b.find(doc.q("semantic"))) or None,
                             doc.origin(b))
            for b in program.findall(doc.q("bind_attribute")))
        bindings = _bindings(doc, program, "bind_uniform")
    else:
        shaders = tuple(read_shader(doc, s) for s in el.findall(doc.q("shader")))
        attributes = ()
        bindings = ()
    return Pass(
        sid=el.get("sid"), params=read_params(doc, el, "pass"),
        setparams=read_setparams(doc, el),
        states=tuple(read_state(doc, s) for s in state_elems if doc.local(s) != "extra"),
        shaders=shaders, attributes=attributes, bindings=bindings,
        evaluate=_evaluate(doc, el), annotations=read_annotations(doc, el),
        origin=doc.origin(el),
    )


def read_programmable_technique(doc: Document, el: etree._Element) -> Technique:
    return Technique(
        sid=el.get("sid"), id=el.get("id"),
        params=read_params(doc, el, "technique"), setparams=read_setparams(doc, el),
        passes=tuple(read_pass(doc, p) for p in el.findall(doc.q("pass"))),
        extras=read_extras(doc, el), origin=doc.origin(el),
    )


def _include_file_text(doc: Document, res, el: etree._Element) -> str | None:
    """An `<include url>`'s file text, or None (FXC028) when it is larger than a shader
    source may be: its size is checked before it is read."""
    limit = doc.loader.limits.shader_source_bytes
    size = res.size()
    if size > limit:
        doc.diag("error", "FXC028", over(f"<include> {res.display}", size,
                                         "shader_source_bytes", limit) + "; not read", el)
        return None
    return shader_file_text(res.read_bytes())


def read_code(doc: Document, profile: etree._Element) -> tuple[CodeBlock, ...]:
    """`<code>` and `<include>` of a profile (1.4.1 also allows them in techniques)."""
    out = []
    holders = [profile, *profile.findall(doc.q("technique"))]
    for holder in holders:
        for c in element_children(holder):
            t = doc.local(c)
            if t == "code":
                text = code_text(c)
                out.append(CodeBlock("code", c.get("sid"), text=text, origin=doc.origin(c),
                                     pieces=expand(doc, text, doc.origin(c), c)))
            elif t == "include":
                url = c.get("url") or ""
                res = doc.resolve_resource(url, c) if url else None
                exists = bool(res and res.exists and not res.refused)
                text = None
                if res is not None and exists:
                    try:
                        text = _include_file_text(doc, res, c)
                        exists = text is not None
                    except OSError as exc:
                        doc.diag("error", "FXC024", f"include {c.get('sid')!r}: {url!r} "
                                 f"cannot be read ({exc})", c)
                        exists = False
                elif res is not None and not res.refused:
                    doc.diag("error", "FXC024", f"include {c.get('sid')!r}: {url!r} "
                             "does not exist", c)
                pieces = ()
                if text is not None and res is not None and res.display:
                    base = url.replace("\\", "/")  # a Windows path: nested includes resolve too
                    pieces = expand(doc, text, Origin(res.display, 1), c, base, (res.display,))
                out.append(CodeBlock("include", c.get("sid"), text=text, url=url,
                                     path=res.display if res else None, exists=exists,
                                     origin=doc.origin(c), pieces=pieces))
    return tuple(out)

