"""Delta debugging for failing inputs: keep removing parts while it still fails the same way.

For XML: the prolog (declaration, DOCTYPE, comments before the root) is kept as bytes,
then subtrees are removed one at a time, largest first, repeating until no removal keeps
the failure; then attributes, then texts are cut: the result stays well-formed. Anything
that does not parse (or whose re-serialised form no longer fails) is minimised line by
line instead (ddmin over lines).
`still_fails(candidate)` says whether a candidate fails the same way; it is called at
most `budget` times.
"""

from __future__ import annotations

from collections.abc import Callable

from lxml import etree

Oracle = Callable[[bytes], bool]


class _Budget:
    def __init__(self, oracle: Oracle, budget: int) -> None:
        self.oracle, self.left = oracle, budget

    def __call__(self, data: bytes) -> bool:
        if self.left <= 0:
            return False
        self.left -= 1
        return self.oracle(data)


def _split(data: bytes) -> tuple[bytes, etree._Element] | None:
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                             huge_tree=True)
    try:
        root = etree.fromstring(data, parser)
    except (etree.XMLSyntaxError, ValueError):
        return None
    # the prolog: everything before the root's start tag, as written
    tag = root.prefix + ":" if root.prefix else ""
    start = data.find(b"<" + (tag + etree.QName(root).localname).encode())
    return (data[:start] if start > 0 else b""), root


def _serialise(prolog: bytes, root: etree._Element) -> bytes:
    body = etree.tostring(root, encoding="utf-8")
    if body.startswith(b"<?xml"):
        body = body[body.find(b"?>") + 2:].lstrip()
    return prolog + body


def _tree(data: bytes, check: _Budget) -> bytes:
    split = _split(data)
    if split is None:
        return data
    prolog, root = split
    if not check(_serialise(prolog, root)):
        return data
    changed = True
    while changed and check.left > 0:
        changed = False
        elements = sorted((e for e in root.iter() if e is not root and e.getparent() is not None),
                          key=lambda e: -len(etree.tostring(e)))
        for el in elements:
            parent = el.getparent()
            if parent is None or check.left <= 0:
                continue
            index = parent.index(el)
            tail = el.tail
            parent.remove(el)
            if check(_serialise(prolog, root)):
                changed = True
            else:
                parent.insert(index, el)
                el.tail = tail
        for el in list(root.iter()):
            if not isinstance(el.tag, str):
                continue
            for name in list(el.attrib):
                value = el.attrib.pop(name)
                if check(_serialise(prolog, root)):
                    changed = True
                    continue
                el.set(name, value)
                while len(value) > 1 and check.left > 0:  # a long value: halve it
                    el.set(name, value[:len(value) // 2])
                    if not check(_serialise(prolog, root)):
                        el.set(name, value)
                        break
                    value, changed = value[:len(value) // 2], True
            while el.text and len(el.text) > 1 and check.left > 0:
                text = el.text
                el.text = text[:len(text) // 2]
                if not check(_serialise(prolog, root)):
                    el.text = text
                    break
                changed = True
    return _serialise(prolog, root)


def _lines(data: bytes, check: _Budget) -> bytes:
    """ddmin over lines: remove chunks of halving size while the failure stays."""
    lines = data.splitlines(keepends=True)
    n = 2
    while len(lines) >= 2 and check.left > 0:
        size = max(1, len(lines) // n)
        removed = False
        for start in range(0, len(lines), size):
            candidate = lines[:start] + lines[start + size:]
            if candidate and check(b"".join(candidate)):
                lines, n, removed = candidate, max(n - 1, 2), True
                break
        if not removed:
            if size == 1:
                break
            n = min(len(lines), n * 2)
    return b"".join(lines)


def minimise(data: bytes, still_fails: Oracle, budget: int = 400) -> bytes:
    """The smallest input found (within `budget` checks) that still fails the same way."""
    check = _Budget(still_fails, budget)
    out = _tree(data, check) if _split(data) is not None else data
    if out == data:  # not XML, or its re-serialised form fails otherwise: by lines
        out = _lines(data, check)
    return out if len(out) <= len(data) else data
