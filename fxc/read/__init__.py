"""Reading: a loaded Document → DocumentModel (effects, images, materials, instances).

Values stay as written; `fxc.resolve` applies COLLADA's scoping and override rules.
"""

from __future__ import annotations

from urllib.parse import urljoin

from lxml import etree

from ..document import Document
from ..model import (
    PROFILE_KINDS,
    DocumentModel,
    Effect,
    Image,
    Material,
    MaterialInstance,
    Profile,
    TechniqueHint,
    VertexInputBinding,
)
from .common import read_common_technique
from .programmable import read_code, read_programmable_technique
from .values import (
    element_children,
    int_attr,
    read_extras,
    read_params,
    read_setparams,
    text_of,
)

__all__ = ["read_document"]


def read_image(doc: Document, el: etree._Element) -> Image:
    uri = None
    hex_format = None
    hex_data = None
    context = el  # the element whose xml:base chain the URI is relative to
    init = el.find(doc.q("init_from"))
    if init is not None:
        ref = init.find(doc.q("ref"))
        hexel = init.find(doc.q("hex"))
        context = init
        if ref is not None:
            uri = text_of(ref)
            context = ref
        elif hexel is not None:
            hex_format = hexel.get("format")
            hex_data = _hex(doc, hexel)
        else:
            uri = text_of(init) or None
    else:
        data = el.find(doc.q("data"))  # 1.4.1 embedded data
        if data is not None:
            hex_format = el.get("format")
            hex_data = _hex(doc, data)
    path = None
    exists = hex_data is not None
    if uri and uri.split("#", 1)[0].strip() == "":  # '#frag': the document itself, no image
        doc.diag("warning", "FXC033", f"image {el.get('id')!r}: {uri!r} names no file",
                 init)
        exists = False
    elif uri:
        res = doc.resolve_resource(uri, context)
        path, exists = res.display, res.exists and not res.refused
        if not exists and not res.refused:
            doc.diag("warning", "FXC033",
                     f"image {el.get('id')!r}: file {uri!r} does not exist", init)
    return Image(id=el.get("id"), name=el.get("name"), uri=uri, hex_format=hex_format,
                 hex_data=hex_data, path=path, exists=exists, origin=doc.origin(el))


def _hex(doc: Document, el: etree._Element) -> bytes | None:
    try:
        return bytes.fromhex("".join((el.text or "").split()))
    except ValueError:
        doc.diag("error", "FXC020", "embedded image data is not hexadecimal", el)
        return None


def read_profile(doc: Document, el: etree._Element) -> Profile:
    kind = doc.local(el)[len("profile_"):]
    techniques = []
    for t in el.findall(doc.q("technique")):
        if kind == "COMMON":
            techniques.append(read_common_technique(doc, t))
        else:
            techniques.append(read_programmable_technique(doc, t))
    if kind == "COMMON" and len(techniques) != 1:
        doc.diag("warning", "FXC023",
                 f"profile_COMMON should hold exactly one technique, it holds {len(techniques)}",
                 el)
    return Profile(
        kind=kind, id=el.get("id"), platform=el.get("platform") or el.get("platforms"),
        language=el.get("language"),
        params=read_params(doc, el, "profile"), techniques=tuple(techniques),
        # 1.4.1 programmable techniques may declare images too; ids are document-wide
        images=tuple(read_image(doc, i) for i in [*el.findall(doc.q("image")), *(
            i for t in el.findall(doc.q("technique")) for i in t.findall(doc.q("image")))]),
        code=read_code(doc, el) if kind != "COMMON" else (),
        extras=read_extras(doc, el), origin=doc.origin(el),
    )


def read_effect(doc: Document, el: etree._Element) -> Effect:
    profiles = []
    for c in element_children(el):
        t = doc.local(c)
        if t.startswith("profile_"):
            if t[len("profile_"):] not in PROFILE_KINDS:
                doc.diag("warning", "FXC021", f"unknown profile <{t}>; ignored", c)
                continue
            profiles.append(read_profile(doc, c))
    return Effect(
        id=el.get("id"), name=el.get("name"), params=read_params(doc, el, "effect"),
        profiles=tuple(profiles),
        images=tuple(read_image(doc, i) for i in el.findall(doc.q("image"))),
        extras=read_extras(doc, el), origin=doc.origin(el),
    )


def read_material(doc: Document, el: etree._Element) -> Material:
    ie = el.find(doc.q("instance_effect"))
    if ie is None:
        doc.diag("warning", "FXC040", f"material {el.get('id')!r} has no <instance_effect>", el)
        return Material(el.get("id"), el.get("name"), None, origin=doc.origin(el))
    hints = tuple(
        TechniqueHint(h.get("platform"), h.get("profile"), h.get("ref"), doc.origin(h))
        for h in ie.findall(doc.q("technique_hint"))
    )
    url = ie.get("url")
    if not url:
        doc.diag("error", "FXC040", f"material {el.get('id')!r}: <instance_effect> has no url",
                 ie)
    elif not url.startswith("#"):  # another document: relative to the xml:base in force
        for base in reversed(doc.xml_bases(ie)):
            url = urljoin(base, url)
    return Material(
        id=el.get("id"), name=el.get("name"), effect_url=url,
        setparams=read_setparams(doc, ie), hints=hints, origin=doc.origin(el),
    )


def read_instance(doc: Document, el: etree._Element) -> MaterialInstance:
    inputs = []
    for b in el.findall(doc.q("bind_vertex_input")):
        inputs.append(VertexInputBinding(b.get("semantic") or "", b.get("input_semantic"),
                                         int_attr(doc, b, "input_set"), doc.origin(b)))
    binds = tuple((b.get("semantic") or "", b.get("target") or "")
                  for b in el.findall(doc.q("bind")))
    return MaterialInstance(el.get("symbol"), el.get("target") or "", tuple(inputs), binds,
                            doc.origin(el))


def read_library_images(doc: Document) -> tuple[Image, ...]:
    """The images of every <library_images>, in document order."""
    return tuple(read_image(doc, i) for lib in doc.root.iter(doc.q("library_images"))
                 for i in lib.findall(doc.q("image")))


def read_document(doc: Document) -> DocumentModel:
    """Read every effect, image, material and material instance, in document order."""
    root = doc.root
    images = read_library_images(doc)
    effects = [read_effect(doc, e)
               for lib in root.iter(doc.q("library_effects")) for e in lib.findall(doc.q("effect"))]
    materials = [read_material(doc, m) for lib in root.iter(doc.q("library_materials"))
                 for m in lib.findall(doc.q("material"))]
    extra = doc.q("extra")
    instances = [read_instance(doc, i) for i in root.iter(doc.q("instance_material"))
                 if not any(a.tag == extra for a in i.iterancestors())]  # extras are not scene
    return DocumentModel(
        source=doc.display, collada_version=doc.version, images=images,
        effects=tuple(effects), materials=tuple(materials), instances=tuple(instances),
    )
