"""Tests for fxc.document: safe loading, URIs, archives, ids and SID paths."""

from __future__ import annotations

import io
import os
import stat
import zipfile
from pathlib import Path

import pytest

from corpus import corpus_dir
from fxc import document
from fxc.document import (
    Document,
    Loader,
    Resource,
    SidPath,
    find_by_sid,
    parse_sid_path,
    resolve_sid_path,
)
from fxc.inputs import default_root
from fxc.limits import Limits

NS14 = "http://www.collada.org/2005/11/COLLADASchema"
NS15 = "http://www.collada.org/2008/03/COLLADASchema"
DATA = Path(__file__).resolve().parent / "data" / "document"


def dae(body: str = "", ns: str = NS14, version: str | None = "1.4.1", head: str = "") -> str:
    ver = f' version="{version}"' if version is not None else ""
    return (f'<?xml version="1.0" encoding="utf-8"?>\n{head}'
            f'<COLLADA xmlns="{ns}"{ver}>\n{body}\n</COLLADA>\n')


def write(path: Path, text: str | bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, str):
        path.write_text(text, encoding="utf-8")
    else:
        path.write_bytes(text)
    return path


def codes(loader: Loader, severity: str | None = None) -> list[str]:
    return [d.code for d in loader.diagnostics if severity is None or d.severity == severity]


@pytest.fixture
def root(tmp_path: Path) -> Path:
    r = tmp_path / "root"
    r.mkdir()
    return r


IMAGE_DOC = dae("""<library_images>
  <image id="img"><init_from>PLACEHOLDER</init_from></image>
</library_images>""")


def image_el(doc: Document):
    return doc.root.find(f".//{doc.q('image')}")


# --------------------------------------------------------------------------- loading


def test_load_basic_and_cached(root: Path) -> None:
    p = write(root / "models" / "a.dae", dae('<asset/>\n<library_effects id="lib"/>'))
    loader = Loader(root)
    doc = loader.load(p)
    assert doc is not None
    assert doc.display == "models/a.dae"
    assert doc.version == "1.4.1" and doc.namespace == NS14
    assert doc.local(doc.root) == "COLLADA"
    assert doc.q("asset") == f"{{{NS14}}}asset"
    lib = doc.by_id("lib")
    assert lib is not None and doc.line(lib) == 4
    assert doc.origin(lib).file == "models/a.dae" and doc.origin(lib).line == 4
    assert doc.by_id("nope") is None
    assert loader.load(p) is doc
    assert loader.load(str(p)) is doc
    assert loader.diagnostics == []


def test_load_relative_to_cwd(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    write(root / "a.dae", dae())
    monkeypatch.chdir(root)
    loader = Loader(".")
    doc = loader.load("a.dae")
    assert doc is not None and doc.display == "a.dae"
    assert loader.load(root / "a.dae") is doc


def test_missing_input(root: Path) -> None:
    loader = Loader(root)
    assert loader.load(root / "nope.dae") is None
    (d,) = loader.diagnostics
    assert d.code == "FXC003" and d.severity == "error" and d.file == "nope.dae"


def test_input_outside_root_is_refused(tmp_path: Path, root: Path) -> None:
    p = write(tmp_path / "outside.dae", dae())
    loader = Loader(root)
    assert loader.load(p) is None
    assert codes(loader) == ["FXC007"]


def test_input_symlink_escaping_root_is_refused(tmp_path: Path, root: Path) -> None:
    target = write(tmp_path / "outside.dae", dae())
    (root / "link.dae").symlink_to(target)
    loader = Loader(root)
    assert loader.load(root / "link.dae") is None
    assert codes(loader) == ["FXC007"]


def test_symlink_inside_root_is_fine(root: Path) -> None:
    target = write(root / "real" / "a.dae", dae())
    (root / "link.dae").symlink_to(target)
    loader = Loader(root)
    doc = loader.load(root / "link.dae")
    assert doc is not None and loader.load(target) is doc
    assert doc.display == "real/a.dae"


def test_comment_local_name_and_id_index(root: Path) -> None:
    p = write(root / "a.dae", dae('<!-- c --><asset id="x"/>\n<library_images id="x"/>'))
    loader = Loader(root)
    doc = loader.load(p)
    assert doc is not None
    comment = doc.root[0]
    assert doc.local(comment) == ""
    assert doc.local(doc.by_id("x")) == "asset"  # first one wins
    assert [(d.code, d.severity, d.line) for d in loader.diagnostics] == [
        ("FXC012", "warning", 4)]


def test_diag_appends_to_loader(root: Path) -> None:
    loader = Loader(root)
    doc = loader.load(write(root / "a.dae", dae("<asset/>")))
    assert doc is not None
    d = doc.diag("warning", "FXC021", "hello", doc.root[0])
    assert loader.diagnostics == [d]
    assert (d.file, d.line, d.code) == ("a.dae", 3, "FXC021")
    with pytest.raises(KeyError):
        doc.diag("warning", "FXC999", "typo")


# --------------------------------------------------------------------------- namespaces


def test_version_by_namespace(root: Path) -> None:
    loader = Loader(root)
    d15 = loader.load(write(root / "a15.dae", dae(ns=NS15, version="1.5.0")))
    d140 = loader.load(write(root / "a140.dae", dae(version="1.4.0")))
    assert d15 is not None and d15.version == "1.5.0"
    assert d140 is not None and d140.version == "1.4.1"
    assert loader.diagnostics == []


def test_namespace_version_mismatch_warns(root: Path) -> None:
    loader = Loader(root)
    doc = loader.load(write(root / "a.dae", dae(ns=NS15, version="1.4.1")))
    assert doc is not None and doc.version == "1.5.0"
    (d,) = loader.diagnostics
    assert (d.code, d.severity, d.line) == ("FXC005", "warning", 2)
    doc2 = loader.load(write(root / "b.dae", dae(version=None)))
    assert doc2 is not None and doc2.version == "1.4.1"
    assert codes(loader) == ["FXC005", "FXC005"]


@pytest.mark.parametrize("text", [
    '<?xml version="1.0"?><COLLADA version="1.4.1"/>',
    '<?xml version="1.0"?><COLLADA xmlns="http://example.com/x" version="1.4.1"/>',
    f'<?xml version="1.0"?><collada xmlns="{NS14}" version="1.4.1"/>',
    '<?xml version="1.0"?><html/>',
])
def test_not_collada(root: Path, text: str) -> None:
    loader = Loader(root)
    assert loader.load(write(root / "a.dae", text)) is None
    assert codes(loader) == ["FXC004"]


# --------------------------------------------------------------------------- encodings


@pytest.mark.parametrize("encoding,bom,decl", [
    ("utf-8", b"\xef\xbb\xbf", "UTF-8"),
    ("utf-16-le", b"\xff\xfe", "UTF-16"),
    ("utf-16-be", b"\xfe\xff", "UTF-16"),
    ("utf-16-le", b"\xff\xfe", None),
    ("utf-16-be", b"\xfe\xff", None),
])
def test_bom_and_utf16(root: Path, encoding: str, bom: bytes, decl: str | None) -> None:
    head = f'<?xml version="1.0" encoding="{decl}"?>\n' if decl else ""
    text = f'{head}<COLLADA xmlns="{NS15}" version="1.5.0">\n<asset id="é€"/></COLLADA>'
    loader = Loader(root)
    doc = loader.load(write(root / "a.dae", bom + text.encode(encoding)))
    assert doc is not None, loader.diagnostics
    assert doc.version == "1.5.0"
    assert doc.by_id("é€") is not None
    assert loader.diagnostics == []


def test_latin1_is_read_with_a_warning(root: Path) -> None:
    text = f'<?xml version="1.0" encoding="ISO-8859-1"?>\n<COLLADA xmlns="{NS14}" ' \
           f'version="1.4.1"><asset id="caf\xe9"/></COLLADA>'
    loader = Loader(root)
    doc = loader.load(write(root / "a.dae", text.encode("latin-1")))
    assert doc is not None and doc.by_id("café") is not None
    assert [(d.code, d.severity) for d in loader.diagnostics] == [("FXC011", "warning")]


def test_invalid_utf8_is_an_encoding_error(root: Path) -> None:
    loader = Loader(root)
    data = dae('<asset id="x"/>').encode().replace(b'"x"', b'"\xff\xfe"')
    assert loader.load(write(root / "a.dae", data)) is None
    (d,) = loader.diagnostics
    assert d.code == "FXC011" and d.severity == "error" and d.line == 3


# --------------------------------------------------------------------------- malformed


def test_malformed_xml_reports_line(root: Path) -> None:
    text = dae("<asset>\n<contributor>\n</asset>")
    loader = Loader(root)
    assert loader.load(write(root / "bad.dae", text)) is None
    (d,) = loader.diagnostics
    assert (d.code, d.severity, d.file, d.line) == ("FXC001", "error", "bad.dae", 5)
    assert "mismatch" in d.message


@pytest.mark.parametrize("data", [b"", b"   ", b"<?xml version='1.0'?>", b"\x00\x01garbage"])
def test_empty_or_garbage(root: Path, data: bytes) -> None:
    loader = Loader(root)
    assert loader.load(write(root / "a.dae", data)) is None
    assert codes(loader, "error") and set(codes(loader)) <= {"FXC001", "FXC011"}


# --------------------------------------------------------------------------- hostile XML

BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE COLLADA [
 <!ENTITY lol "lol">
 <!ENTITY lol1 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol2 "&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
 <!ENTITY lol5 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
 <!ENTITY lol6 "&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;">
 <!ENTITY lol7 "&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;">
 <!ENTITY lol8 "&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;">
 <!ENTITY lol9 "&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;">
]>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><title a="&lol9;">&lol9;</title></asset>
</COLLADA>
"""


@pytest.mark.parametrize("encoding", ["utf-8", "utf-16"])
def test_billion_laughs_refused(root: Path, encoding: str) -> None:
    loader = Loader(root)
    assert loader.load(write(root / "lol.dae", BILLION_LAUGHS.encode(encoding))) is None
    assert codes(loader) == ["FXC002"]


def test_billion_laughs_fixture_refused() -> None:
    loader = Loader(DATA)
    assert loader.load(DATA / "billion_laughs.dae") is None
    assert codes(loader) == ["FXC002"]


def _secret(tmp_path: Path) -> Path:
    return write(tmp_path / "secret.txt", "TOPSECRET-42")


@pytest.mark.parametrize("kind", ["general", "parameter", "external_dtd", "public_dtd",
                                  "utf16"])
def test_external_entities_refused(tmp_path: Path, root: Path, kind: str) -> None:
    secret = _secret(tmp_path).as_uri()
    body = "<asset><title>&xxe;</title></asset>"
    heads = {
        "general": f'<!DOCTYPE COLLADA [<!ENTITY xxe SYSTEM "{secret}">]>\n',
        "parameter": f'<!DOCTYPE COLLADA [<!ENTITY % p SYSTEM "{secret}"> %p;]>\n',
        "external_dtd": f'<!DOCTYPE COLLADA SYSTEM "{secret}">\n',
        "public_dtd": f'<!DOCTYPE COLLADA PUBLIC "-//x//y" "{secret}">\n',
        "utf16": f'<!DOCTYPE COLLADA [<!ENTITY xxe SYSTEM "{secret}">]>\n',
    }
    if kind in ("parameter", "external_dtd", "public_dtd"):
        body = "<asset/>"
    text = dae(body, head=heads[kind])
    data = text.replace("utf-8", "utf-16").encode("utf-16") if kind == "utf16" else text.encode()
    loader = Loader(root)
    assert loader.load(write(root / "xxe.dae", data)) is None
    assert codes(loader) == ["FXC002"]
    assert all("TOPSECRET" not in d.message for d in loader.diagnostics)


def test_entity_refusal_is_checked_after_parse_too(tmp_path: Path, root: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """Even if the textual pre-check missed a DOCTYPE, the parsed result is vetted."""
    secret = _secret(tmp_path).as_uri()
    monkeypatch.setattr(document, "_doctype_refusal", lambda data: None)
    text = dae("<asset><title>&xxe;</title></asset>",
               head=f'<!DOCTYPE COLLADA [<!ENTITY xxe SYSTEM "{secret}">]>\n')
    loader = Loader(root)
    assert loader.load(write(root / "xxe.dae", text)) is None
    assert codes(loader) == ["FXC002"]
    assert all("TOPSECRET" not in d.message for d in loader.diagnostics)


def test_plain_doctype_is_allowed(root: Path) -> None:
    loader = Loader(root)
    doc = loader.load(write(root / "a.dae", dae("<asset/>", head="<!DOCTYPE COLLADA>\n")))
    assert doc is not None and loader.diagnostics == []


# --------------------------------------------------------------------------- resources


def image_doc(root: Path, uri: str, name: str = "doc.dae", base: str | None = None,
              outer_base: str | None = None) -> Path:
    inner = f' xml:base="{base}"' if base is not None else ""
    outer = f' xml:base="{outer_base}"' if outer_base is not None else ""
    body = (f'<library_images{outer}>\n  <image id="img"{inner}><init_from>{uri}</init_from>'
            '</image>\n</library_images>')
    return write(root / name, dae(body))


def resource(root: Path, uri: str, **kw) -> tuple[Resource, Loader]:
    loader = Loader(root)
    doc = loader.load(image_doc(root, uri, **kw))
    assert doc is not None
    return doc.resolve_resource(uri, image_el(doc)), loader


@pytest.mark.parametrize("uri,display", [
    ("tex/a.png", "models/tex/a.png"),
    ("./tex/a.png", "models/tex/a.png"),
    ("../common/b.png", "common/b.png"),
    ("tex/my%20file.png", "models/tex/my file.png"),
    ("tex/my file.png", "models/tex/my file.png"),
    ("tex/a.png#frag", "models/tex/a.png"),
    ("file:tex/a.png", "models/tex/a.png"),
])
def test_relative_resources(root: Path, uri: str, display: str) -> None:
    for rel in ("models/tex/a.png", "common/b.png", "models/tex/my file.png"):
        write(root / rel, b"PNG:" + rel.encode())
    res, loader = resource(root, uri, name="models/doc.dae")
    assert res.display == display
    assert res.exists and not res.refused
    assert res.uri == uri
    assert res.read_bytes() == b"PNG:" + display.encode()
    assert loader.diagnostics == []


def test_absolute_file_uri_inside_root(root: Path) -> None:
    png = write(root / "t" / "a.png", b"x")
    res, loader = resource(root, png.as_uri())
    assert res.exists and res.display == "t/a.png" and loader.diagnostics == []
    res2, _ = resource(root, str(png))
    assert res2.exists and res2.display == "t/a.png"


def test_missing_resource(root: Path) -> None:
    res, loader = resource(root, "nope.png")
    assert (res.exists, res.refused, res.display) == (False, False, "nope.png")
    assert loader.diagnostics == []  # the reader reports a missing image, not the loader
    with pytest.raises(FileNotFoundError):
        res.read_bytes()


def test_xml_base(root: Path) -> None:
    write(root / "assets" / "textures" / "a.png", b"x")
    res, loader = resource(root, "a.png", base="textures/", outer_base="assets/")
    assert res.exists and res.display == "assets/textures/a.png"
    res2, _ = resource(root, "a.png", base="../assets/textures/", name="sub/doc.dae")
    assert res2.exists and res2.display == "assets/textures/a.png"
    res3, _ = resource(root, "a.png", base=(root / "assets" / "textures").as_uri() + "/")
    assert res3.exists and res3.display == "assets/textures/a.png"


def test_backslashes_read_leniently(root: Path) -> None:
    write(root / "tex" / "a.png", b"x")
    res, loader = resource(root, "tex\\a.png")
    assert res.exists and res.display == "tex/a.png"
    assert [(d.code, d.severity) for d in loader.diagnostics] == [("FXC009", "warning")]
    assert loader.diagnostics[0].line == 4


@pytest.mark.parametrize("uri,display", [
    ("C:/textures/a.png", "C:/textures/a.png"),
    ("/C:/textures/a.png", "C:/textures/a.png"),
    ("file:///C:/textures/a.png", "C:/textures/a.png"),
    ("file://C:/textures/a.png", "C:/textures/a.png"),
    ("file:/C:/textures/a%20b.png", "C:/textures/a b.png"),
    ("C:\\textures\\a.png", "C:/textures/a.png"),
    ("file:///R:/AVC/Users/x/sourceimages/checkerRGB.jpg",
     "R:/AVC/Users/x/sourceimages/checkerRGB.jpg"),
])
def test_windows_drive_paths_do_not_exist(root: Path, uri: str, display: str) -> None:
    res, loader = resource(root, uri)
    assert (res.exists, res.refused, res.display) == (False, False, display)
    assert "FXC009" in codes(loader)
    assert not codes(loader, "error")
    with pytest.raises(FileNotFoundError):
        res.read_bytes()


def test_unc_path_does_not_exist(root: Path) -> None:
    res, loader = resource(root, "\\\\server\\share\\a.png")
    assert not res.exists and not res.refused
    assert codes(loader) == ["FXC009", "FXC009"] and not codes(loader, "error")


@pytest.mark.parametrize("uri", ["../outside.png", "../../outside.png", "/etc/passwd",
                                 "file:///etc/passwd", "tex/../../outside.png",
                                 "%2e%2e/outside.png", "http://example.com/a.png"])
def test_resources_leaving_the_root_are_refused(tmp_path: Path, root: Path, uri: str) -> None:
    write(tmp_path / "outside.png", b"secret")
    res, loader = resource(root, uri)
    assert res.refused and not res.exists and res.display is None
    assert [(d.code, d.severity, d.line) for d in loader.diagnostics] == [
        ("FXC007", "error", 4)]
    with pytest.raises(PermissionError):
        res.read_bytes()


def test_odd_paths_do_not_crash(root: Path) -> None:
    (root / "loop").symlink_to(root / "loop")
    for uri in ("loop/a.png", "a%00b.png", "a.png?q"):
        res, loader = resource(root, uri)
        assert not res.exists and not codes(loader, "error"), (uri, loader.diagnostics)
    res, loader = resource(root, "file://localhost/x.png")
    assert res.refused and codes(loader) == ["FXC007"]
    res, loader = resource(root, "")
    assert not res.exists and codes(loader) == ["FXC009"]


def test_symlink_escaping_root_is_refused(tmp_path: Path, root: Path) -> None:
    write(tmp_path / "outside" / "a.png", b"secret")
    (root / "tex").symlink_to(tmp_path / "outside")
    (root / "b.png").symlink_to(tmp_path / "outside" / "a.png")
    for uri in ("tex/a.png", "b.png"):
        res, loader = resource(root, uri)
        assert res.refused and codes(loader) == ["FXC007"]


def test_refused_paths_are_never_opened(tmp_path: Path, root: Path,
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """Beyond resolving them, nothing outside the root is stat'ed or opened."""
    outside = write(tmp_path / "outside" / "a.png", b"secret")
    (root / "tex").symlink_to(outside.parent)
    loader = Loader(root)
    doc = loader.load(image_doc(root, "x"))
    assert doc is not None
    touched: list[str] = []
    real_stat, real_open = os.stat, io.open

    def spy_stat(p, *a, **kw):
        touched.append(os.fspath(p))
        return real_stat(p, *a, **kw)

    def spy_open(p, *a, **kw):
        touched.append(os.fspath(p) if not isinstance(p, int) else "")
        return real_open(p, *a, **kw)

    monkeypatch.setattr(os, "stat", spy_stat)
    monkeypatch.setattr(io, "open", spy_open)
    for uri in ("tex/a.png", "../outside/a.png", outside.as_uri()):
        assert doc.resolve_resource(uri, image_el(doc)).refused
    assert doc.resolve_element("../outside/a.dae#x") is None
    assert not [t for t in touched if str(tmp_path / "outside") in t]


# --------------------------------------------------------------------------- elements


def test_resolve_element_local_and_missing(root: Path) -> None:
    loader = Loader(root)
    doc = loader.load(write(root / "a.dae", dae(
        '<library_effects>\n<effect id="fx"/>\n</library_effects>\n'
        '<library_materials>\n<material id="m"><instance_effect url="#nope"/></material>\n'
        '</library_materials>')))
    assert doc is not None
    hit = doc.resolve_element("#fx")
    assert hit is not None and hit[0] is doc and hit[1].get("id") == "fx"
    inst = doc.root.find(f".//{doc.q('instance_effect')}")
    assert doc.resolve_element(inst.get("url"), inst) is None
    (d,) = loader.diagnostics
    assert (d.code, d.severity, d.line, d.file) == ("FXC008", "error", 7, "a.dae")


def test_resolve_element_bare_id_is_lenient(root: Path) -> None:
    loader = Loader(root)
    doc = loader.load(write(root / "a.dae", dae('<library_effects><effect id="fx"/>'
                                                 '</library_effects>')))
    assert doc is not None
    hit = doc.resolve_element("fx")
    assert hit is not None and hit[1].get("id") == "fx"
    assert [(d.code, d.severity) for d in loader.diagnostics] == [("FXC009", "warning")]


def test_external_document_loaded_once(root: Path) -> None:
    write(root / "lib" / "effects.dae", dae(
        '<library_effects><effect id="fx1"/><effect id="fx 2"/></library_effects>', ns=NS15,
        version="1.5.0"))
    main = write(root / "scenes" / "main.dae", dae('<asset id="self"/>'))
    loader = Loader(root)
    doc = loader.load(main)
    assert doc is not None
    a = doc.resolve_element("../lib/effects.dae#fx1")
    b = doc.resolve_element("../lib/effects.dae#fx%202")
    c = doc.resolve_element((root / "lib" / "effects.dae").as_uri() + "#fx1")
    assert a is not None and b is not None and c is not None
    assert a[0] is b[0] is c[0] and a[1] is c[1]
    other = a[0]
    assert other.display == "lib/effects.dae" and other.version == "1.5.0"
    assert loader.load(root / "lib" / "effects.dae") is other
    assert doc.resolve_element("main.dae#self")[0] is doc  # type: ignore[index]
    whole = doc.resolve_element("../lib/effects.dae")
    assert whole is not None and whole[1] is other.root
    assert loader.diagnostics == []
    assert doc.resolve_element("../lib/effects.dae#none") is None
    (d,) = loader.diagnostics
    assert d.code == "FXC008" and "lib/effects.dae" in d.message and d.file == "scenes/main.dae"


def test_external_document_failures(tmp_path: Path, root: Path) -> None:
    write(tmp_path / "outside.dae", dae('<asset id="x"/>'))
    write(root / "broken.dae", "<COLLADA")
    loader = Loader(root)
    doc = loader.load(write(root / "a.dae", dae()))
    assert doc is not None
    assert doc.resolve_element("missing.dae#x") is None
    assert codes(loader) == ["FXC010"]
    assert doc.resolve_element("../outside.dae#x") is None
    assert codes(loader) == ["FXC010", "FXC007"]
    assert doc.resolve_element("broken.dae#x") is None
    assert doc.resolve_element("broken.dae#y") is None  # failure remembered, parsed once,
    # its FXC001 said again to whoever asks again (the pipeline keeps one per input)
    assert codes(loader) == ["FXC010", "FXC007", "FXC001", "FXC010", "FXC001", "FXC010"]
    assert doc.resolve_element("C:/lib/x.dae#fx") is None
    assert codes(loader)[-2:] == ["FXC009", "FXC010"]


# --------------------------------------------------------------------------- archives


MANIFEST = '<?xml version="1.0" encoding="utf-8"?>\n<dae_root>{}</dae_root>\n'


def make_zip(path: Path, members: dict[str, bytes | str], compression: int = zipfile.ZIP_DEFLATED,
             ) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    path.write_bytes(buf.getvalue())
    return path


def zae_doc_body() -> str:
    return dae('<library_images>\n<image id="img"><init_from>../tex/a.png</init_from></image>'
               '\n</library_images>\n<library_effects><effect id="fx"/></library_effects>')


def test_zae_with_manifest(root: Path) -> None:
    z = make_zip(root / "models" / "a.zae", {
        "manifest.xml": MANIFEST.format("./dir/doc.dae"),
        "dir/doc.dae": zae_doc_body(),
        "dir/other.dae": dae('<library_effects><effect id="fx2"/></library_effects>'),
        "tex/a.png": b"PNGDATA",
    })
    loader = Loader(root)
    doc = loader.load(z)
    assert doc is not None, loader.diagnostics
    assert doc.display == "models/a.zae/dir/doc.dae"
    assert loader.load(z) is doc
    assert loader.load(root / "models" / "a.zae" / "dir" / "doc.dae") is doc
    res = doc.resolve_resource("../tex/a.png", image_el(doc))
    assert res.exists and res.display == "models/a.zae/tex/a.png"
    assert res.read_bytes() == b"PNGDATA"
    missing = doc.resolve_resource("../tex/b.png", image_el(doc))
    assert not missing.exists and missing.display == "models/a.zae/tex/b.png"
    with pytest.raises(FileNotFoundError):
        missing.read_bytes()
    hit = doc.resolve_element("other.dae#fx2")
    assert hit is not None and hit[0].display == "models/a.zae/dir/other.dae"
    assert doc.resolve_element("other.dae#fx2")[0] is hit[0]  # type: ignore[index]
    assert loader.diagnostics == []


def test_zae_uris_may_leave_the_archive_but_not_the_root(tmp_path: Path, root: Path) -> None:
    write(root / "models" / "beside.png", b"B")
    write(tmp_path / "outside.png", b"S")
    z = make_zip(root / "models" / "a.zae", {"manifest.xml": MANIFEST.format("doc.dae"),
                                             "doc.dae": zae_doc_body()})
    loader = Loader(root)
    doc = loader.load(z)
    assert doc is not None
    beside = doc.resolve_resource("../beside.png", image_el(doc))
    assert beside.exists and beside.display == "models/beside.png"
    out = doc.resolve_resource("../../../outside.png", image_el(doc))
    assert out.refused and codes(loader) == ["FXC007"]


def test_zae_manifest_escaped_and_namespaced(root: Path) -> None:
    manifest = ('<?xml version="1.0"?><dae_root xmlns="urn:x">\n  my%20doc.dae\n</dae_root>')
    z = make_zip(root / "a.zae", {"manifest.xml": manifest, "my doc.dae": dae()})
    loader = Loader(root)
    doc = loader.load(z)
    assert doc is not None and doc.display == "a.zae/my doc.dae"


def test_zae_without_manifest_single_dae(root: Path) -> None:
    z = make_zip(root / "a.zae", {"scene.dae": dae(), "tex/a.png": b"x"})
    loader = Loader(root)
    doc = loader.load(z)
    assert doc is not None and doc.display == "a.zae/scene.dae"
    assert [(d.code, d.severity) for d in loader.diagnostics] == [("FXC006", "warning")]


@pytest.mark.parametrize("members", [
    {"a.dae": dae(), "b.dae": dae()},
    {"sub/a.dae": dae()},
    {"manifest.xml": "<dae_root></dae_root>", "a.dae": dae()},
    {"manifest.xml": MANIFEST.format("missing.dae"), "a.dae": dae()},
    {"manifest.xml": MANIFEST.format("../outside.dae"), "a.dae": dae()},
])
def test_zae_without_usable_root(root: Path, members: dict) -> None:
    write(root / "outside.dae", dae())
    loader = Loader(root)
    assert loader.load(make_zip(root / "a.zae", members)) is None
    assert codes(loader, "error") == ["FXC006"]


def test_zae_manifest_is_hardened(root: Path) -> None:
    manifest = ('<?xml version="1.0"?><!DOCTYPE dae_root [<!ENTITY x SYSTEM '
                '"file:///etc/passwd">]><dae_root>&x;</dae_root>')
    loader = Loader(root)
    assert loader.load(make_zip(root / "a.zae", {"manifest.xml": manifest,
                                                 "a.dae": dae()})) is None
    assert codes(loader) == ["FXC002"]


def test_not_a_zip(root: Path) -> None:
    loader = Loader(root)
    assert loader.load(write(root / "a.zae", "hello")) is None
    assert codes(loader) == ["FXC006"]


def _zip_with_info(path: Path, info: zipfile.ZipInfo, data: bytes, extra: dict | None = None,
                   ) -> Path:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("manifest.xml", MANIFEST.format("a.dae"))
        zf.writestr("a.dae", dae())
        zf.writestr(info, data)
        for k, v in (extra or {}).items():
            zf.writestr(k, v)
    path.write_bytes(buf.getvalue())
    return path


@pytest.mark.parametrize("name", ["../evil.dae", "dir/../../evil.dae", "/etc/evil.dae",
                                  "C:/evil.dae", "..\\evil.dae"])
def test_zip_slip_members_refuse_the_archive(root: Path, name: str) -> None:
    loader = Loader(root)
    z = _zip_with_info(root / "a.zae", zipfile.ZipInfo(name), b"x")
    assert loader.load(z) is None
    assert codes(loader) == ["FXC006"]
    assert not (root.parent / "evil.dae").exists()


def test_harmless_dotdot_member_is_allowed(root: Path) -> None:
    loader = Loader(root)
    z = _zip_with_info(root / "a.zae", zipfile.ZipInfo("dir/../ok.png"), b"x")
    assert loader.load(z) is not None and loader.diagnostics == []


def test_symlink_member_refuses_the_archive(root: Path) -> None:
    info = zipfile.ZipInfo("link.png")
    info.create_system = 3
    info.external_attr = (stat.S_IFLNK | 0o777) << 16
    loader = Loader(root)
    assert loader.load(_zip_with_info(root / "a.zae", info, b"/etc/passwd")) is None
    assert codes(loader) == ["FXC006"]


def test_zip_bomb_ratio_refused(root: Path) -> None:
    z = make_zip(root / "a.zae", {"manifest.xml": MANIFEST.format("a.dae"), "a.dae": dae(),
                                  "bomb.png": b"\0" * (4 * 1024 * 1024)})
    loader = Loader(root)
    assert loader.load(z) is None
    (d,) = loader.diagnostics
    assert d.code == "FXC006" and "bomb.png" in d.message and d.file == "a.zae"


def test_oversized_member_refused(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    z = make_zip(root / "a.zae", {"manifest.xml": MANIFEST.format("a.dae"), "a.dae": dae(),
                                  "big.png": os.urandom(5000)}, zipfile.ZIP_STORED)
    loader = Loader(root, Limits(member_bytes=4096))
    assert loader.load(z) is None
    assert codes(loader) == ["FXC006"]


def test_member_larger_than_its_header_is_refused(root: Path) -> None:
    """A header that lies about the size is caught when the member is read."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as zf:
        zf.writestr("manifest.xml", MANIFEST.format("a.dae"))
        zf.writestr("a.dae", dae())
        zf.writestr("tex.png", b"A" * 100)
    data = bytearray(buf.getvalue())
    # shrink tex.png's uncompressed size in the central directory (offset 24 of its entry)
    cd = data.rfind(b"PK\x01\x02", 0, data.rfind(b"PK\x05\x06"))
    assert data[cd + 46:cd + 53] == b"tex.png"
    data[cd + 24:cd + 28] = (10).to_bytes(4, "little")
    z = write(root / "a.zae", bytes(data))
    loader = Loader(root)
    doc = loader.load(z)
    assert doc is not None
    res = doc.resolve_resource("tex.png")
    assert res.exists
    with pytest.raises(OSError):
        res.read_bytes()


def test_too_many_members_refused(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    members: dict[str, bytes | str] = {f"m{i}.png": b"x" for i in range(6)}
    members.update({"manifest.xml": MANIFEST.format("a.dae"), "a.dae": dae()})
    loader = Loader(root, Limits(archive_members=5))
    assert loader.load(make_zip(root / "a.zae", members)) is None
    assert codes(loader) == ["FXC006"]


def test_nested_archive(root: Path) -> None:
    inner = io.BytesIO()
    with zipfile.ZipFile(inner, "w") as zf:
        zf.writestr("dir/doc.dae", zae_doc_body())
        zf.writestr("tex/a.png", b"INNER")
    z = make_zip(root / "outer.zae", {"manifest.xml": MANIFEST.format("./inner.zip/dir/doc.dae"),
                                      "inner.zip": inner.getvalue()})
    loader = Loader(root)
    doc = loader.load(z)
    assert doc is not None, loader.diagnostics
    assert doc.display == "outer.zae/inner.zip/dir/doc.dae"
    res = doc.resolve_resource("../tex/a.png", image_el(doc))
    assert res.exists and res.read_bytes() == b"INNER"
    assert res.display == "outer.zae/inner.zip/tex/a.png"


def test_archive_nesting_is_limited(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    inner = io.BytesIO()
    with zipfile.ZipFile(inner, "w") as zf:
        zf.writestr("doc.dae", dae())
    z = make_zip(root / "outer.zae", {"manifest.xml": MANIFEST.format("inner.zip/doc.dae"),
                                      "inner.zip": inner.getvalue()})
    loader = Loader(root, Limits(archive_nesting=1))
    assert loader.load(z) is None
    assert "FXC006" in codes(loader, "error")


def test_document_references_into_an_archive(root: Path) -> None:
    make_zip(root / "lib.zae", {"manifest.xml": MANIFEST.format("fx.dae"),
                                "fx.dae": dae('<library_effects><effect id="fx"/>'
                                              '</library_effects>')})
    loader = Loader(root)
    doc = loader.load(write(root / "a.dae", dae()))
    assert doc is not None
    a = doc.resolve_element("lib.zae#fx")
    b = doc.resolve_element("lib.zae/fx.dae#fx")
    assert a is not None and b is not None and a[0] is b[0]
    assert a[0].display == "lib.zae/fx.dae" and loader.diagnostics == []


# --------------------------------------------------------------------------- SID paths


@pytest.mark.parametrize("text,expected", [
    ("Camera01/YFOV", SidPath("Camera01", ("YFOV",))),
    ("./here/trans.X", SidPath(".", ("here", "trans"), "X")),
    ("here/rot.ANGLE", SidPath("here", ("rot",), "ANGLE")),
    ("here/mat(3)(2)", SidPath("here", ("mat",), None, (3, 2))),
    ("here/rot(3)", SidPath("here", ("rot",), None, (3,))),
    ("trans.X", SidPath(".", ("trans",), "X")),
    ("YFOV", SidPath(".", ("YFOV",))),
    ("./a", SidPath(".", ("a",))),
    ("node.1/a.b.TIME", SidPath("node.1", ("a.b",), "TIME")),
    (" n/s ", SidPath("n", ("s",))),
    ("a/b.X(1)", SidPath("a", ("b.X",), None, (1,))),  # NCName sids may hold dots
])
def test_parse_sid_path(text: str, expected: SidPath) -> None:
    assert parse_sid_path(text) == expected


@pytest.mark.parametrize("text", ["", "/a", "a//b", "a/", "a/b(1)(2)(3)", "a/b.", "a/(1)",
                                  "a/b(x)", "a/b.1"])
def test_parse_sid_path_rejects(text: str) -> None:
    with pytest.raises(ValueError):
        parse_sid_path(text)


SID_DOC = dae("""<library_cameras>
  <camera id="Camera01"><optics><technique_common><perspective>
    <yfov sid="YFOV">45</yfov>
  </perspective></technique_common></optics></camera>
</library_cameras>
<library_visual_scenes><visual_scene id="scene">
  <node id="here">
    <translate sid="trans">1 2 3</translate>
    <rotate sid="rot.x">0 0 1 0</rotate>
    <node sid="child"><translate sid="trans">9 9 9</translate><scale sid="deep">1 1 1</scale>
    </node>
    <node id="other"><scale sid="hidden">1 1 1</scale></node>
    <extra><technique profile="x"><param sid="shallow"/><a><scale sid="deep">2 2 2</scale></a>
    </technique></extra>
    <instance_geometry><bind_material><technique_common>
      <instance_material symbol="s" target="#m"><bind semantic="S" target="./trans.X"/>
      </instance_material></technique_common></bind_material></instance_geometry>
  </node>
</visual_scene></library_visual_scenes>""")


@pytest.fixture
def sid_doc(root: Path) -> Document:
    doc = Loader(root).load(write(root / "sid.dae", SID_DOC))
    assert doc is not None
    return doc


def test_find_by_sid_scoping(sid_doc: Document) -> None:
    doc = sid_doc
    here = doc.by_id("here")
    trans = find_by_sid(doc, here, "trans")
    assert trans is not None and trans.text == "1 2 3"  # not the child node's trans
    child = find_by_sid(doc, here, "child")
    assert child is not None
    assert find_by_sid(doc, child, "trans").text == "9 9 9"  # type: ignore[union-attr]
    assert find_by_sid(doc, here, "hidden") is None  # below <node id="other">
    assert find_by_sid(doc, doc.by_id("other"), "hidden") is not None
    deep = find_by_sid(doc, here, "deep")  # the one in <extra>: <node sid="child"> is a scope
    assert deep is not None and deep.text == "2 2 2"
    assert find_by_sid(doc, here, "here") is None  # start itself is not a candidate
    assert find_by_sid(doc, doc.by_id("Camera01"), "YFOV").text == "45"  # type: ignore


def test_resolve_sid_path(sid_doc: Document) -> None:
    doc = sid_doc
    el, sp = resolve_sid_path(doc, "Camera01/YFOV")  # type: ignore[misc]
    assert el.text == "45" and sp.sids == ("YFOV",)
    el, sp = resolve_sid_path(doc, "here/child/trans(1)")  # type: ignore[misc]
    assert el.text == "9 9 9" and sp.indices == (1,)
    el, sp = resolve_sid_path(doc, "here/rot.x")  # type: ignore[misc]
    assert el.get("sid") == "rot.x" and sp.member is None and sp.sids == ("rot.x",)
    el, sp = resolve_sid_path(doc, "here/rot.x.ANGLE")  # type: ignore[misc]
    assert el.get("sid") == "rot.x" and sp.member == "ANGLE"
    bind = doc.root.find(f".//{doc.q('bind')}")
    el, sp = resolve_sid_path(doc, bind.get("target"), bind)  # type: ignore[misc]
    assert el.text == "1 2 3" and sp.member == "X" and sp.start == "."
    assert doc.loader.diagnostics == []


@pytest.mark.parametrize("path", ["nope/YFOV", "Camera01/nope", "here/hidden", "a//b", "./x"])
def test_resolve_sid_path_failures(sid_doc: Document, path: str) -> None:
    assert resolve_sid_path(sid_doc, path) is None
    (d,) = sid_doc.loader.diagnostics
    assert d.code == "FXC013" and d.severity == "error"


# --------------------------------------------------------------------------- default root


def test_default_root(tmp_path: Path) -> None:
    cwd = tmp_path / "work"
    (cwd / "m").mkdir(parents=True)
    (tmp_path / "else" / "a").mkdir(parents=True)
    (tmp_path / "else" / "b").mkdir(parents=True)
    a = tmp_path / "else" / "a" / "x.dae"
    b = tmp_path / "else" / "b" / "y.dae"
    assert default_root([Path("m/x.dae"), Path("y.dae")], cwd) == cwd.resolve()
    assert default_root([], cwd) == cwd.resolve()
    assert default_root([a], cwd) == a.parent.resolve()
    assert default_root([Path("../else/a/x.dae")], cwd) == a.parent.resolve()
    assert default_root([a, b], cwd) == (tmp_path / "else").resolve()
    assert default_root([a, Path("m/x.dae")], cwd) == tmp_path.resolve()
    # a folder beside the cwd whose name starts with the cwd's is not inside it
    (tmp_path / "workshop").mkdir()
    assert default_root([Path("../workshop/z.dae")], cwd) == (tmp_path / "workshop").resolve()


# --------------------------------------------------------------------------- corpus


def test_every_corpus_document_loads() -> None:
    corpus = corpus_dir()
    files = sorted(p for p in corpus.rglob("*") if p.suffix.lower() in (".dae", ".zae"))
    assert files, f"no .dae files under {corpus}"
    loader = Loader(corpus)
    failures = []
    for p in files:
        doc = loader.load(p)
        if doc is None or doc.version not in ("1.4.1", "1.5.0"):
            failures.append(p.relative_to(corpus).as_posix())
            continue
        for image in doc.root.iter(doc.q("image")):
            for init in image.iter(doc.q("init_from"), doc.q("ref")):
                if init.text and init.text.strip() and not len(init):
                    res = doc.resolve_resource(init.text.strip(), init)
                    assert not res.refused, (doc.display, init.text)
    errors = [d.format() for d in loader.diagnostics if d.severity == "error"]
    assert not failures and not errors, (failures, errors)


def test_doctype_internal_subset_and_utf32_entities_are_refused(root: Path) -> None:
    """An internal subset can give attributes defaults (xml:base, version) that change what
    the document says; UTF-32 text hid its entities from the pre-parse check."""
    attl = dae("", head='<!DOCTYPE COLLADA [<!ATTLIST image xml:base CDATA "sub/">]>\n')
    loader = Loader(root)
    assert loader.load(write(root / "attl.dae", attl)) is None
    lol = dae("<asset>&a;</asset>", head='<!DOCTYPE COLLADA [<!ENTITY a "aaaa">]>\n')
    assert loader.load(write(root / "u32.dae", lol.encode("utf-32"))) is None
    assert codes(loader) == ["FXC002", "FXC002"]
    assert "internal subset" in loader.diagnostics[0].message
    assert loader.load(write(root / "plain.dae", dae("", head="<!DOCTYPE COLLADA>\n")))


def test_a_document_met_again_reports_its_load_diagnostics_again(root: Path) -> None:
    """Each input's report is whole, whatever was loaded before it."""
    from fxc.pipeline import resolve_files

    write(root / "bad.dae", "<COLLADA")
    a = write(root / "a.dae", dae('<asset id="x"/><asset id="x"/>'))
    docs = resolve_files([a, root / "bad.dae", a, root / "bad.dae"], root)
    assert [[d.code for d in doc.diagnostics] for doc in docs] == [
        ["FXC012"], ["FXC001"], ["FXC012"], ["FXC001"]]


def test_loader_keeps_only_the_documents_used_last(tmp_path: Path, monkeypatch) -> None:
    """A batch of many inputs does not keep every parse tree: past KEEP_DOCUMENTS the
    least recently used go (bounded memory); one asked for again is parsed again, and
    one used again recently is kept."""
    import gc
    import weakref

    monkeypatch.setattr(document, "KEEP_DOCUMENTS", 2)
    paths = [write(tmp_path / f"d{k}.dae", dae('<library_images><image id="i">'
                                             '<init_from>none.png</init_from></image>'
                                             "</library_images>")) for k in range(5)]
    loader = Loader(tmp_path)
    first = loader.load(paths[0])
    gone = weakref.ref(first)
    assert loader.load(paths[1]) is not None
    assert loader.load(paths[0]) is first  # used again: now the most recent
    assert loader.load(paths[2]) is not None  # one more: d1, the least recent, goes
    assert loader.load(paths[0]) is first  # d0 was used since: kept
    for p in paths[2:]:
        assert loader.load(p) is not None
    del first
    gc.collect()
    assert gone() is None  # let go: nothing holds the tree
    kept = loader.load(paths[-1])
    assert kept is loader.load(paths[-1])  # the last ones stay parsed
    again = loader.load(paths[0])  # parsed again, whole
    assert again is not None and again.by_id("i") is not None
    assert sum(d is not None for d in loader._docs.values()) == 2
