"""Mutated documents never crash fxc: every problem is a diagnostic, every output strict JSON.

Deterministic mutations (fixed seeds) of our own documents and the RenderMonkey effects:
elements removed or duplicated, attributes dropped or set to odd values, texts replaced by
malformed, empty, huge or non-finite numbers. Each mutant goes through reading, resolving,
`fxc inspect`'s reports and `fxc compile` for all three targets (real glslang and spirv-val).
The cases that once escaped as exceptions (an `OverflowError` on `1e999` in a state, NaN in
the manifest) are among the texts.
"""

from __future__ import annotations

import json
import random
import re
import shutil
from pathlib import Path

import pytest
from lxml import etree

from corpus import corpus_dir
from fxc.compile import compile_materials
from fxc.inspect_report import inspect_json, inspect_text
from fxc.pipeline import resolve_files

HERE = Path(__file__).resolve().parent
SEEDS = [*sorted((HERE / "data" / "programmable").glob("*.dae")),
         *sorted((HERE.parent / "examples").glob("*.dae"))]
TEXTS = ["", "abc", "1 2", "nan inf", "1e999", "-1e999 0 0 1", " ", "TRUE", "\u00e9",
         ";;;{", "0", "-5", "99999999999999999999"]
NUMBERS = ["1e999", "-INF 0 0 1", "NaN", "1 2 x", "", "0 0", "-1", "4294967296", "1e-320",
           "1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1"]
_NUMBERS = re.compile(r"[\s0-9eE+.-]*")
ATTRS = ["", "x", "#nope", "-1", "999999", "1e999", "NaN", "../../x", "#"]
CASES = 60


def _strict(text: str) -> object:
    def refuse(constant: str):
        raise ValueError(f"non-JSON constant {constant}")
    return json.loads(text, parse_constant=refuse)


def mutate(src: Path, rng: random.Random) -> bytes:
    tree = etree.parse(str(src))
    elements = [e for e in tree.iter() if isinstance(e.tag, str)][1:]
    numeric = [e for e in elements if _NUMBERS.fullmatch(e.text or "") and (e.text or "").strip()]
    valued = [e for e in elements if "value" in e.attrib]  # render states
    for _ in range(rng.randint(2, 6)):
        e = rng.choice(elements)
        op = rng.randrange(7)
        if op == 5 and numeric:  # a number list made odd: the readers' and resolvers' case
            rng.choice(numeric).text = rng.choice(NUMBERS)
            continue
        if op == 6 and valued:  # a state value made odd: the state table's case
            rng.choice(valued).attrib["value"] = rng.choice(NUMBERS)
            continue
        parent = e.getparent()
        if op == 0 and parent is not None:
            parent.remove(e)
        elif op == 1 and e.attrib:
            del e.attrib[rng.choice(sorted(e.attrib))]
        elif op == 2 and e.attrib:
            e.attrib[rng.choice(sorted(e.attrib))] = rng.choice(ATTRS)
        elif op == 3:
            e.text = rng.choice(TEXTS)
        elif op == 4 and parent is not None:
            parent.append(etree.fromstring(etree.tostring(e)))
    return etree.tostring(tree, xml_declaration=True, encoding="utf-8")


@pytest.mark.parametrize("case", range(CASES))
def test_mutant_is_diagnosed_not_crashed(case: int, tmp_path: Path) -> None:
    rng = random.Random(case)
    seeds = [*SEEDS, *sorted((corpus_dir() / "glsl").rglob("*.dae"))]
    src = rng.choice(seeds)
    for sub in ("shaders", "textures"):  # what the document includes or samples
        if (src.parent / sub).is_dir():
            shutil.copytree(src.parent / sub, tmp_path / sub)
    doc = tmp_path / src.name
    doc.write_bytes(mutate(src, rng))

    docs = resolve_files([doc], tmp_path)
    inspect_text(docs)
    _strict(json.dumps(inspect_json(docs)))
    items = [(d.source, d.collada_version, list(d.materials), list(d.diagnostics))
             for d in docs]
    manifest, diags = compile_materials(items, tmp_path / "out", ["glsl", "gles2", "vulkan"])
    written = _strict((tmp_path / "out" / "manifest.json").read_text(encoding="utf-8"))
    assert written == json.loads(json.dumps(manifest))
    assert all(d.code and d.severity in ("error", "warning", "info") for d in diags)
