"""Reading: a loaded Document → DocumentModel (effects, images, materials, instances).

Values stay as written; `fxc.resolve` applies COLLADA's scoping and override rules.
"""

from __future__ import annotations

from urllib.parse import urljoin

from lxml import etree

from ..document import Document, Resource, over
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
        elif exists:
            _check_image_size(doc, res, el)
    return Image(id=el.get("id"), name=el.get("name"), uri=uri, hex_format=hex_format,
                 hex_data=hex_data, path=path, exists=exists, origin=doc.origin(el))


def _check_image_size(doc: Document, res: Resource, el: etree._Element) -> None:
    """Say at the `<image>` when its file is larger than a preview may read (image_bytes):
    inspect and compile do not decode images, but the engine that will is told here."""
    limit = doc.loader.limits.image_bytes
    try:
        size = res.size()
    except OSError:
        return
    if size > limit:
        doc.diag("warning", "FXC205", over(f"image {el.get('id')!r} ({res.display})", size,
                                           "image_bytes", limit)
                 + "; the preview will not decode it", el)


def _hex(doc: Document, el: etree._Element) -> bytes | None:
    if len(el.text or "") > 2 * doc.loader.limits.image_bytes:
        doc.diag("warning", "FXC205", over("embedded <hex> image data", len(el.text or "") // 2,
                                           "image_bytes", doc.loader.limits.image_bytes)
                 + "; not read", el)
        return None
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
        images=read_images(doc, [*el.findall(doc.q("image")), *(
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
        images=read_images(doc, el.findall(doc.q("image"))),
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
    geometry, sets = _bound_texcoord_sets(doc, el)
    return MaterialInstance(el.get("symbol"), el.get("target") or "", tuple(inputs), binds,
                            doc.origin(el), geometry=geometry, texcoord_sets=sets)


def _bound_texcoord_sets(doc: Document, el: etree._Element
                         ) -> tuple[str | None, tuple[int, ...] | None]:
    """(geometry id, its TEXCOORD sets) for an instance_material, or (id, None) if unknown.

    The resolver needs them to choose a set for a texcoord name nothing binds, and to
    check that a bind_vertex_input names a set the mesh has (collada-fx.md §3). The
    geometry is the enclosing instance_geometry's, or the one an instance_controller's
    skin or morph names (followed through controllers). Only this document's ids are
    followed (quietly: an unresolved URI is reported by whoever reads the scene); the
    mesh primitives whose `material` is this instance's `symbol` count (all of them when
    none is), plus TEXCOORD inputs of <vertices>. An input without `set` is set 0.
    """
    bind = el.getparent().getparent() if el.getparent() is not None else None
    holder = bind.getparent() if bind is not None else None
    if holder is None or doc.local(bind) != "bind_material":
        return None, None
    url = holder.get("url") or ""
    target = doc.by_id(url[1:]) if url.startswith("#") else None
    for _hop in range(8):  # controllers name a geometry (or another controller)
        if target is None or doc.local(target) != "controller":
            break
        src = next((c.get("source") for c in target if doc.local(c) in ("skin", "morph")), "")
        target = doc.by_id(src[1:]) if src and src.startswith("#") else None
    if target is None or doc.local(target) != "geometry":
        return (url[1:] if url.startswith("#") else url) or None, None
    gid = target.get("id")
    mesh = next((c for c in target if doc.local(c) in ("mesh", "convex_mesh")), None)
    if mesh is None:
        return gid, None
    prims = [c for c in mesh if doc.local(c) in (
        "triangles", "trifans", "tristrips", "polylist", "polygons", "lines", "linestrips")]
    symbol = el.get("symbol")
    mine = [c for c in prims if symbol is not None and c.get("material") == symbol] or prims
    inputs = [i for c in mine for i in c.findall(doc.q("input"))]
    inputs += [i for v in mesh.findall(doc.q("vertices")) for i in v.findall(doc.q("input"))]
    sets: set[int] = set()
    for i in inputs:
        if i.get("semantic") == "TEXCOORD":
            raw = (i.get("set") or "").strip()  # int() refuses '²' (isdigit() takes it)
            ok = raw.isascii() and raw.isdigit() and len(raw) <= 9  # and 4,300+ digits
            sets.add(int(raw) if ok else 0)
    return gid, tuple(sorted(sets))


def read_images(doc: Document, els: list[etree._Element]) -> tuple[Image, ...]:
    """The `<image>`s among `els`, each id once: a later copy of an image id is not read.

    Blender's Illusoft exporter writes the same `<image id>` once per use; the first one
    is the image (FXC012 says so once per id), and its copies must not report a missing
    file again or be listed as images of their own.
    """
    out = []
    for el in els:
        ident = el.get("id")
        first = doc.by_id(ident) if ident else None
        if first is not None and first is not el and doc.local(first) == "image":
            continue
        out.append(read_image(doc, el))
    return tuple(out)


def _outside_extras(doc: Document, local: str) -> list[etree._Element]:
    """Elements named `local`, in document order, except those inside an `<extra>` (an
    application's private copy of a library is not part of the document)."""
    extra = doc.q("extra")
    return [el for el in doc.root.iter(doc.q(local))
            if not any(a.tag == extra for a in el.iterancestors())]


def read_library_images(doc: Document) -> tuple[Image, ...]:
    """The images of every <library_images>, in document order."""
    return read_images(doc, [i for lib in _outside_extras(doc, "library_images")
                             for i in lib.findall(doc.q("image"))])


def read_document(doc: Document) -> DocumentModel:
    """Read every effect, image, material and material instance, in document order."""
    images = read_library_images(doc)
    effects = [read_effect(doc, e) for lib in _outside_extras(doc, "library_effects")
               for e in lib.findall(doc.q("effect"))]
    materials = [read_material(doc, m) for lib in _outside_extras(doc, "library_materials")
                 for m in lib.findall(doc.q("material"))]
    instances = [read_instance(doc, i) for i in _outside_extras(doc, "instance_material")]
    return DocumentModel(
        source=doc.display, collada_version=doc.version, images=images,
        effects=tuple(effects), materials=tuple(materials), instances=tuple(instances),
    )
