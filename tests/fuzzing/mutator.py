"""A structure-aware mutator for COLLADA documents, seeded and lxml-based.

`mutate(data, rng)` parses the document (leniently: a seed that is not well-formed XML is
mutated as bytes), applies a few operations and serialises it again. The operations are
what breaks readers and resolvers in practice:

- structure: delete, duplicate or swap elements; move an element under another parent;
  rename an element to a sibling kind (lambert -> phong, profile_GLSL -> profile_GLES2);
- references: retarget `url`, `ref`, `sid`, `texture`, `source`, `target`, `symbol`,
  `semantic`, `texcoord` attributes (and `<source>`/`<init_from>`/`<surface>` texts) to
  other names that exist in the document, or to bogus ones;
- numbers: one token of a number list or a numeric attribute made NaN, INF, huge,
  negative, a comma decimal, non-ASCII digits, hex, empty;
- hostile snippets (`HOSTILE`): a DOCTYPE with entities, an ATTLIST after a comment
  decoy, external entities, `file:`/absolute/`..` URIs (the sandbox puts a sentinel file
  just outside the root), deep nesting, very long attribute values, include cycles,
  `[99999999999999999999]` array sizes and `#define N 65536*65536` in shader code.

Everything is drawn from `rng` only, so `mutate(seed_bytes, random.Random(k))` is a fixed
function of its inputs (tests/test_fuzz.py depends on it).
"""

from __future__ import annotations

import io
import random
import re
import warnings
import zipfile
from collections.abc import Callable
from copy import deepcopy

from lxml import etree

REF_ATTRS = ("url", "ref", "sid", "texture", "source", "target", "symbol", "semantic",
             "texcoord", "input_semantic", "name", "id", "program", "profile", "platform")
REF_TEXTS = ("source", "init_from", "surface", "instance_image", "ref", "param")
NUMERIC_ATTRS = ("value", "count", "stride", "input_set", "set", "offset", "index",
                 "opaque", "stage", "sid")
BOGUS_NAMES = ("", "#", "#nope", "nope", "#../x", "x y", "#%00", "#\u00e9\u0301",
               "../secret.txt", "../secret.dae#fx", "/etc/passwd", "file:///etc/passwd",
               "file:../secret.txt", "file://localhost/etc/passwd", "C:\\secret.txt",
               "\\\\server\\share\\x.png", "%2e%2e/secret.txt", "shaders/../../secret.txt",
               "./", ".", "..", "a" * 300, "#" + "b" * 5000, "http://example.com/x.dae#fx",
               "zip:../secret.zip!/x", "#fx#fx", "?q#fx", "\t#fx\n", "$0", "%s%s%n",
               "./COLLADA/library_effects", "#root.sid.x(1)(2)", "secret.txt")
ODD_NUMBERS = ("NaN", "nan", "INF", "-INF", "inf", "1e999", "-1e999", "1e-320", "1e308",
               "99999999999999999999", "-99999999999999999999", "4294967296", "-1", "-0",
               "0,5", "1,5 2,5 3,5 1", "\u0661\u066b\u0665", "\uff11", "\u0967\u0968",
               "0x10", "1_000", "", " ", "+", "-", ".", "e", "1e", "1.2.3", "\u00bd",
               "2147483648", "-2147483649", "18446744073709551616", "1" * 400, "TRUE",
               "0.5f", "1d", "\u22121", "１.５", "\u00b2", "\u2460", "1\u00b2")
ODD_TEXTS = ("", " ", "abc", "\u00e9", ";;;{", "<", "]]>", "\x7f", "\u202e", "\U0001f600",
             "\\", "%", "${x}", "{{ x }}", "{% raw %}", "'\"", "\ufeff")
GLSL_SNIPPETS = (
    "uniform float big[99999999999999999999];\n",
    "#define N 65536*65536\nuniform float a[N];\n",
    "#define N 65536*65536\nfloat f() { float a[N]; return a[0]; }\n",
    "uniform vec4 arr[2147483647];\n",
    "uniform float z[-1];\n",
    "#include \"cycle/a.glsl\"\n",
    "#include \"../secret.txt\"\n",
    "#include \"/etc/passwd\"\n",
    "#include <file:///etc/passwd>\n",
    "#line 99999999999999999999\n",
    "#version 99999999999999999999\n",
    "#extension GL_GOOGLE_include_directive : enable\n#include \"x\"\n",
    "#pragma optimize(off)\n" * 50,
    "#if 1\n" * 300 + "#endif\n" * 300,
    "void main() { gl_FragColor = vec4(1.0/0.0); }\n",
)
SHADING = ("constant", "lambert", "phong", "blinn")
PROFILES = ("profile_COMMON", "profile_GLSL", "profile_GLES2", "profile_GLES", "profile_CG")
_NUMBER_TOKEN = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_NUMERIC_TEXT = re.compile(r"\s*[-+]?(?:\d|\.\d)[\s0-9eE+.,-]*")

Tree = etree._ElementTree


def _parse(data: bytes) -> Tree | None:
    # recover=False: a seed that is not XML is mutated as bytes. No entities are resolved
    # and nothing is fetched: the mutator must never be the one reading outside the root.
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                             huge_tree=False, remove_blank_text=False)
    try:
        return etree.ElementTree(etree.fromstring(data, parser))
    except (etree.XMLSyntaxError, ValueError):
        return None


def _elements(tree: Tree) -> list[etree._Element]:
    return [e for e in tree.getroot().iter() if isinstance(e.tag, str)]


def _local(el: etree._Element) -> str:
    return etree.QName(el).localname


def _names(tree: Tree) -> list[str]:
    """Every id (as `#id` and bare) and sid of the document: the plausible retargets."""
    out = []
    for e in _elements(tree):
        if e.get("id"):
            out += [e.get("id"), "#" + e.get("id")]
        if e.get("sid"):
            out.append(e.get("sid"))
    return out


def _number(rng: random.Random, text: str) -> str:
    tokens = list(_NUMBER_TOKEN.finditer(text))
    odd = rng.choice(ODD_NUMBERS)
    if not tokens or rng.random() < 0.2:
        return odd
    m = rng.choice(tokens)
    return text[:m.start()] + odd + text[m.end():]


# ---------------------------------------------------------------- tree operations

def _delete(tree: Tree, rng: random.Random) -> None:
    el = rng.choice(_elements(tree)[1:] or [None])
    if el is not None and el.getparent() is not None:
        el.getparent().remove(el)


def _duplicate(tree: Tree, rng: random.Random) -> None:
    el = rng.choice(_elements(tree)[1:] or [None])
    if el is not None and el.getparent() is not None:
        copy = deepcopy(el)
        copy.tail = el.tail
        el.addnext(copy)


def _swap(tree: Tree, rng: random.Random) -> None:
    els = _elements(tree)[1:]
    if len(els) < 2:
        return
    a, b = rng.sample(els, 2)
    if a in b.iterancestors() or b in a.iterancestors():
        return
    pa, pb = a.getparent(), b.getparent()
    placeholder = etree.Element("placeholder")
    pa.replace(a, placeholder)
    pb.replace(b, a)
    pa.replace(placeholder, b)


def _move(tree: Tree, rng: random.Random) -> None:
    els = _elements(tree)
    if len(els) < 3:
        return
    el, parent = rng.sample(els[1:], 1)[0], rng.choice(els)
    if el is parent or el in parent.iterancestors():
        return
    parent.insert(rng.randint(0, len(parent)), el)


def _rename(tree: Tree, rng: random.Random) -> None:
    els = [e for e in _elements(tree) if _local(e) in SHADING + PROFILES]
    if not els:
        els = _elements(tree)[1:]
    if not els:
        return
    el = rng.choice(els)
    ns = etree.QName(el).namespace
    pool = SHADING if _local(el) in SHADING else PROFILES if _local(el) in PROFILES else (
        [_local(e) for e in _elements(tree)] + ["extra", "technique", "newparam", "bogus"])
    new = rng.choice(pool)
    el.tag = f"{{{ns}}}{new}" if ns else new


def _retarget(tree: Tree, rng: random.Random) -> None:
    names = _names(tree)
    attrs = [(e, a) for e in _elements(tree) for a in e.attrib if a in REF_ATTRS]
    texts = [e for e in _elements(tree) if _local(e) in REF_TEXTS and (e.text or "").strip()]
    pick = (rng.choice(names) if names and rng.random() < 0.6 else rng.choice(BOGUS_NAMES))
    if attrs and (not texts or rng.random() < 0.7):
        el, attr = rng.choice(attrs)
        el.set(attr, pick)
    elif texts:
        rng.choice(texts).text = pick.lstrip("#") if rng.random() < 0.5 else pick


def _numbers(tree: Tree, rng: random.Random) -> None:
    els = _elements(tree)
    numeric = [e for e in els if e.text and _NUMERIC_TEXT.fullmatch(e.text)]
    attrs = [(e, a) for e in els for a in e.attrib if a in NUMERIC_ATTRS]
    if attrs and (not numeric or rng.random() < 0.3):
        el, attr = rng.choice(attrs)
        el.set(attr, _number(rng, el.get(attr)))
    elif numeric:
        el = rng.choice(numeric)
        el.text = _number(rng, el.text)


def _text(tree: Tree, rng: random.Random) -> None:
    el = rng.choice(_elements(tree))
    el.text = rng.choice(ODD_TEXTS + ODD_NUMBERS)


def _shader_code(tree: Tree, rng: random.Random) -> None:
    """A hostile line into the text of a `<code>`/`<inline>`, or a new `<code>` where the
    document has none (profile_COMMON seeds)."""
    els = [e for e in _elements(tree) if _local(e) in ("code", "inline")]
    snippet = rng.choice(GLSL_SNIPPETS)
    if els:
        el = rng.choice(els)
        lines = (el.text or "").split("\n")
        lines.insert(rng.randint(0, len(lines)), snippet.rstrip("\n"))
        el.text = "\n".join(lines)
    else:
        hosts = [e for e in _elements(tree) if _local(e).startswith("profile_")]
        if hosts:
            host = rng.choice(hosts)
            ns = etree.QName(host).namespace
            code = etree.SubElement(host, f"{{{ns}}}code" if ns else "code", sid="fuzz")
            code.text = snippet
            host.insert(0, code)


def _uri(tree: Tree, rng: random.Random) -> None:
    """A `file:`, absolute or `..` URI where a document names a file or another document."""
    els = _elements(tree)
    spots = [e for e in els if _local(e) in ("init_from", "ref")]
    spots_attr = [(e, a) for e in els for a in ("url", "source") if a in e.attrib]
    uri = rng.choice([b for b in BOGUS_NAMES if "/" in b or ":" in b or "\\" in b])
    if spots and (not spots_attr or rng.random() < 0.5):
        rng.choice(spots).text = uri
    elif spots_attr:
        el, attr = rng.choice(spots_attr)
        el.set(attr, uri)
    if rng.random() < 0.3:  # and an xml:base to join it against
        rng.choice(els).set("{http://www.w3.org/XML/1998/namespace}base",
                            rng.choice(("../", "/", "file:///etc/", "..\\", "x/../../")))


def _digits(tree: Tree, rng: random.Random) -> None:
    """A name or number that ends in thousands of digits (TEXCOORD999..., set="999...",
    `#version 999...`): Python's int() refuses more than 4,300 digits with ValueError."""
    n = rng.choice((4400, 20_000, 200_000))
    run = rng.choice(("9" * n, "1" * n, "0" * n + "1"))  # leading zeros count for int() too
    els = _elements(tree)
    attrs = [(e, a) for e in els for a in e.attrib
             if a in REF_ATTRS + NUMERIC_ATTRS or a.endswith("set")]
    texts = [e for e in els if (e.text or "").strip() and len(e) == 0]
    if attrs and (not texts or rng.random() < 0.5):
        el, attr = rng.choice(attrs)
        el.set(attr, el.get(attr).rstrip("0123456789") + run)
    elif texts:
        el = rng.choice(texts)
        if _local(el) in ("code", "inline"):
            el.text = f"#version {run}\n{el.text}"
        else:
            el.text = el.text.strip().rstrip("0123456789") + run


def _deep(tree: Tree, rng: random.Random) -> None:
    el = rng.choice(_elements(tree))
    depth = rng.choice((50, 300, 3000))
    ns = etree.QName(el).namespace
    tag = rng.choice(("extra", "technique", "newparam", "annotate", "float"))
    top = cur = etree.Element(f"{{{ns}}}{tag}" if ns else tag)
    for _ in range(depth):
        cur = etree.SubElement(cur, cur.tag)
    el.append(top)


def _long_attr(tree: Tree, rng: random.Random) -> None:
    el = rng.choice(_elements(tree))
    attrs = [a for a in el.attrib] or ["sid"]
    n = rng.choice((10_000, 200_000, 1_000_000))
    el.set(rng.choice(attrs), rng.choice(("#", "", "../")) + rng.choice("ax.9") * n)


TREE_OPS: tuple[Callable[[Tree, random.Random], None], ...] = (
    _delete, _delete, _duplicate, _duplicate, _swap, _move, _rename, _retarget, _retarget,
    _retarget, _numbers, _numbers, _numbers, _text, _shader_code, _shader_code, _uri, _uri,
    _deep, _long_attr, _digits, _digits,
)

# ---------------------------------------------------------------- byte-level snippets

_ENTITY_DOCTYPE = (b'<!DOCTYPE COLLADA [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;">'
                   b'<!ENTITY c "&b;&b;&b;&b;&b;">]>')
HOSTILE_PROLOGS = (
    _ENTITY_DOCTYPE,
    b'<!DOCTYPE COLLADA [<!ENTITY x SYSTEM "file:///etc/passwd">]>',
    b'<!DOCTYPE COLLADA [<!ENTITY x SYSTEM "../secret.txt">]>',
    b'<!DOCTYPE COLLADA SYSTEM "../secret.dtd">',
    b'<!DOCTYPE COLLADA PUBLIC "-//x//EN" "http://example.com/x.dtd">',
    # a comment that looks like the end of the internal subset, then an ATTLIST whose
    # default attribute values would land on every element
    b'<!DOCTYPE COLLADA [<!-- ]> <!ENTITY decoy "x"> --><!ATTLIST init_from '
    b'xml:base CDATA "file:///etc/">]>',
    b'<!-- <!DOCTYPE COLLADA [ --><!DOCTYPE COLLADA [<!ATTLIST effect id ID "fx">]>',
    b'<!DOCTYPE COLLADA [<!ENTITY % p SYSTEM "../secret.txt"> %p;]>',
    b"<?xml-stylesheet href='../secret.txt'?>",
    b'<!DOCTYPE COLLADA [<!ELEMENT COLLADA ANY>]>',
)
HOSTILE_REFS = (b"&c;", b"&x;", b"&a;", b"&#0;", b"&#x110000;", b"&undefined;")


def _inject_prolog(data: bytes, rng: random.Random) -> bytes:
    prolog = rng.choice(HOSTILE_PROLOGS)
    decl_end = data.find(b"?>") + 2 if data.startswith(b"<?xml") else 0
    out = data[:decl_end] + prolog + data[decl_end:]
    if rng.random() < 0.7:  # and use an entity in some text
        spots = [m.end() for m in re.finditer(rb">[^<\s]", out)]
        if spots:
            k = rng.choice(spots) - 1
            out = out[:k] + rng.choice(HOSTILE_REFS) + out[k:]
    return out


def _bytes(data: bytes, rng: random.Random) -> bytes:
    """Byte-level damage to serialised XML: truncation, a stray byte, another encoding."""
    op = rng.randrange(5)
    if op == 0 and data:
        return data[:rng.randrange(len(data))]
    if op == 1 and data:
        k = rng.randrange(len(data))
        return data[:k] + bytes([rng.randrange(256)]) + data[k + 1:]
    if op == 2:
        text = data.decode("utf-8", "replace").replace('encoding="utf-8"', "", 1)
        return text.encode(rng.choice(("utf-16", "utf-16-be", "latin-1", "cp1252")),
                           "replace")
    if op == 3:
        return b"\xef\xbb\xbf" + data
    return data.replace(b"COLLADASchema", rng.choice((b"COLLADASchemaX", b"", b"2008/03/"
                                                      b"COLLADASchema")), 1)


_MEMBER_NAMES = ("doc.dae", "dir/doc.dae", "../doc.dae", "/abs/doc.dae", "dir\\..\\doc.dae",
                 "C:/doc.dae", "doc.dae/", "./doc.dae", "d\u00e9/doc.dae", "a" * 300 + ".dae")


def _member(name: str, method: int) -> zipfile.ZipInfo:
    """A member dated 1980-01-01 (ZipInfo's default): a name given as text is dated now,
    and a mutant made twice across a two-second tick differed in its header."""
    info = zipfile.ZipInfo(name)
    info.compress_type = method
    info.external_attr = 0o600 << 16  # what writestr gives a member named by text
    return info


def zae(data: bytes, rng: random.Random) -> bytes:
    """The document inside a .zae, with an odd manifest or hostile members at times:
    escaping and absolute names, a symlink entry, a duplicate name, a nested zip, a member
    of zeros that compresses 1000:1, a header asking for zip version 10.9."""
    buf = io.BytesIO()
    method = rng.choice((zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED))
    name = rng.choice(_MEMBER_NAMES) if rng.random() < 0.4 else "doc.dae"
    root = rng.choice((f"./{name}", name, "../secret.dae", "missing.dae", "", "a" * 5000,
                       "file:///etc/passwd", f"inner.zip/{name}", "/doc.dae", name.upper()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # duplicate names: that is the point
        with zipfile.ZipFile(buf, "w", method) as zf:
            if rng.random() < 0.9:
                zf.writestr(_member("manifest.xml", method), f"<dae_root>{root}</dae_root>")
            zf.writestr(_member(name, method), data)
            extra = rng.randrange(6)
            if extra == 0:
                link = zipfile.ZipInfo("link.dae")
                link.external_attr = 0o120777 << 16
                zf.writestr(link, "../secret.dae")
            elif extra == 1:
                zf.writestr(_member(name, method), b"<COLLADA/>")
            elif extra == 2:
                inner = io.BytesIO()
                with zipfile.ZipFile(inner, "w") as iz:
                    iz.writestr(_member(name, zipfile.ZIP_STORED), data)
                zf.writestr(_member("inner.zip", method), inner.getvalue())
            elif extra == 3:
                zf.writestr(zipfile.ZipInfo("zeros.glsl"), b"\0" * (4 << 20),
                            compress_type=zipfile.ZIP_DEFLATED)
            elif extra == 4:  # a header asking for a zip version no reader has
                future = zipfile.ZipInfo("future.glsl")
                future.extract_version = rng.choice((64, 109, 255))
                zf.writestr(future, b"float f;")
    return buf.getvalue()


def mutate(data: bytes, rng: random.Random, ops: int | None = None) -> bytes:
    """A mutant of `data`: `ops` (default 1-4) tree operations, then, sometimes, a hostile
    prolog or byte-level damage. Deterministic in (data, rng's state)."""
    tree = _parse(data)
    n = ops if ops is not None else rng.randint(1, 4)
    if tree is None:  # not XML: byte-level only
        for _ in range(n):
            data = _bytes(data, rng)
        return data
    for _ in range(n):
        try:
            rng.choice(TREE_OPS)(tree, rng)
        except (ValueError, etree.LxmlError):  # a text lxml refuses: that op is skipped
            pass
    out = etree.tostring(tree, xml_declaration=True, encoding="utf-8")
    r = rng.random()
    if r < 0.08:
        out = _inject_prolog(out, rng)
    elif r < 0.12:
        out = _bytes(out, rng)
    elif r < 0.16:
        out = zae(out, rng)
    return out
