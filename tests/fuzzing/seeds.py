"""Seed documents: the carried conformance corpus, tests/data/**/*.dae and examples/*.dae.

Corpus documents carry geometry (the median one is ~100 KB of float arrays fxc never
reads); `shrink` cuts every number array to a few values (the `count` attributes kept),
so a seed is a few KB and a fuzzer spends its time on effects and materials.
"""

from __future__ import annotations

import functools
import re
import sys
from pathlib import Path

from lxml import etree

REPO = Path(__file__).resolve().parents[2]
TESTS = REPO / "tests"
_ARRAYS = ("float_array", "int_array", "p", "v", "vcount", "Name_array", "bool_array",
           "IDREF_array", "SIDREF_array", "token_array")
_KEEP_TOKENS = 12
MAX_SEED_BYTES = 48 * 1024


def _corpus_documents() -> list[Path]:
    if str(TESTS) not in sys.path:
        sys.path.insert(0, str(TESTS))
    from corpus import all_documents

    return all_documents()


@functools.cache
def seed_paths() -> tuple[Path, ...]:
    """Every seed document, in a fixed order (the carried corpus, then tests/data, then
    examples/)."""
    data = sorted(p for p in (TESTS / "data").rglob("*.dae")
                  if "fuzz-regressions" not in p.parts)
    return (*_corpus_documents(), *data, *sorted((REPO / "examples").glob("*.dae")))


def shrink(data: bytes) -> bytes:
    """The document with its number arrays cut short and animations dropped; unchanged when
    it does not parse (a deliberately malformed seed stays malformed)."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    try:
        root = etree.fromstring(data, parser)
    except (etree.XMLSyntaxError, ValueError):
        return data
    changed = False
    for el in list(root.iter()):
        if not isinstance(el.tag, str):
            continue
        local = etree.QName(el).localname
        if local == "library_animations" and el.getparent() is not None:
            el.getparent().remove(el)
            changed = True
        elif local in _ARRAYS and el.text and len(el.text) > 200:
            el.text = " ".join(el.text.split()[:_KEEP_TOKENS])
            changed = True
    if not changed:
        return data
    return etree.tostring(root.getroottree(), xml_declaration=True, encoding="utf-8")


@functools.cache
def seed_bytes(path: Path) -> bytes:
    return shrink(path.read_bytes())


def seeds(max_bytes: int = MAX_SEED_BYTES) -> list[tuple[Path, bytes]]:
    """(path, shrunk bytes) of every seed no larger than `max_bytes` after shrinking."""
    out = []
    for p in seed_paths():
        b = seed_bytes(p)
        if len(b) <= max_bytes:
            out.append((p, b))
    return out


_RE_NAME = re.compile(r"[^A-Za-z0-9_.-]+")


def seed_name(path: Path) -> str:
    """A flat file name for a seed (for a libFuzzer corpus folder)."""
    try:
        rel = path.relative_to(REPO).as_posix()
    except ValueError:
        rel = path.as_posix()
    rel = rel.split("/_output/", 1)[-1]
    return _RE_NAME.sub("_", rel)[-120:]


def pick(rng, pool: list[tuple[Path, bytes]]) -> tuple[Path, bytes]:
    """A seed for a mutant: half the time one of the repository's own documents (hand-written
    shaders, lenient readings, diagnostics cases: few, but each reaches other code), else
    any seed (mostly the CTS's profile_COMMON cases)."""
    own = [s for s in pool if "_output" not in s[0].parts]
    return rng.choice(own if own and rng.random() < 0.5 else pool)
