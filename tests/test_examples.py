"""The hand-written documents in examples/ are valid COLLADA and internally consistent."""

from __future__ import annotations

import functools
import runpy
from pathlib import Path

import pytest
from lxml import etree

from fxc.document import NAMESPACES
from fxc.resources import collada_schema

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

NS_141 = "http://www.collada.org/2005/11/COLLADASchema"
NS_150 = "http://www.collada.org/2008/03/COLLADASchema"

EXPECTED = {
    "spheres-1.4.1.dae": (NS_141, "1.4.1"),
    "spheres-1.5.0.dae": (NS_150, "1.5.0"),
    "hand-written-1.5.0.dae": (NS_150, "1.5.0"),
}
DOCS = sorted(EXAMPLES.glob("*.dae"))


@functools.cache
def schema(namespace: str) -> etree.XMLSchema:
    """The shipped XSD of the namespace (fxc's own copy: `schemas/`, the wheel's data)."""
    return etree.XMLSchema(etree.parse(str(collada_schema(NAMESPACES[namespace]))))


def test_the_expected_examples_exist():
    assert sorted(p.name for p in DOCS) == sorted(EXPECTED)


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_example_validates_against_its_namespace_schema(doc: Path):
    tree = etree.parse(str(doc))
    root = tree.getroot()
    namespace = etree.QName(root).namespace
    assert (namespace, root.get("version")) == EXPECTED[doc.name]
    xsd = schema(namespace)
    if not xsd.validate(tree):
        errors = "\n".join(str(e) for e in xsd.error_log)
        xsd_name = collada_schema(NAMESPACES[namespace]).name
        pytest.fail(f"{doc.name} is not valid against {xsd_name}:\n{errors}")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_example_references_resolve(doc: Path):
    root = etree.parse(str(doc)).getroot()
    ns = {"c": etree.QName(root).namespace}
    ids = {e.get("id") for e in root.iter() if e.get("id")}
    for attr in ("url", "target", "source"):
        for el in root.xpath(f"//*[@{attr}]"):
            ref = el.get(attr)
            assert ref.startswith("#") and ref[1:] in ids, (doc.name, el.sourceline, ref)

    for img in root.xpath("//c:library_images/c:image", namespaces=ns):
        path = "".join(img.xpath("c:init_from//text()", namespaces=ns)).strip()
        assert (doc.parent / path).is_file(), (doc.name, img.get("id"), path)

    # every material's <setparam ref> names a newparam of the effect it instances
    for inst in root.xpath("//c:material/c:instance_effect", namespaces=ns):
        effect = root.xpath("//c:effect[@id=$id]", id=inst.get("url")[1:], namespaces=ns)[0]
        sids = set(effect.xpath(".//c:newparam/@sid", namespaces=ns))
        for sp in inst.xpath("c:setparam", namespaces=ns):
            assert sp.get("ref") in sids, (doc.name, sp.sourceline, sp.get("ref"))


def test_both_versions_define_the_same_shared_materials():
    def materials(name: str) -> set[str]:
        root = etree.parse(str(EXAMPLES / name)).getroot()
        return {m.get("id") for m in root.iter("{*}material")}

    old, new = materials("spheres-1.4.1.dae"), materials("spheres-1.5.0.dae")
    assert old <= new
    assert new - old == {"mat-smoke"}


def test_checker_texture_is_what_the_script_makes(tmp_path: Path):
    script = runpy.run_path(str(ROOT / "scripts" / "make-example-textures.py"))
    made = tmp_path / "checker.png"
    script["save_checker"](made)
    assert made.read_bytes() == (EXAMPLES / "textures" / "checker.png").read_bytes()
