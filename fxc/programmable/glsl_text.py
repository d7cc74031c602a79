"""Just enough GLSL lexing to rewrite a shader's interface: comments, directives, globals.

fxc does not parse GLSL: glslang does that, and is the judge of every text fxc writes.
What fxc needs to move a shader between language versions is smaller: where comments and
preprocessor lines are (so nothing inside them is touched), the identifiers of the code
with their positions, and the *global declarations* — `uniform`, `attribute`, `varying`,
`in`, `out`, interface blocks, structs and functions — with their qualifiers, type and
declarators. Everything here is position-preserving: masks have the text's length, and
every span indexes the original text, so a rewrite can keep each line where it was.
"""

from __future__ import annotations

import ast
import functools
import operator
import re
from dataclasses import dataclass, replace
from typing import NamedTuple

_IDENT = re.compile(r"[A-Za-z_]\w*")
_TOKEN = re.compile(r"[A-Za-z_]\w*|\d[\w.]*|\S")
QUALIFIERS = frozenset({
    "const", "uniform", "attribute", "varying", "in", "out", "inout", "buffer", "shared",
    "centroid", "flat", "smooth", "noperspective", "invariant", "highp", "mediump", "lowp",
    "patch", "sample", "coherent", "volatile", "restrict", "readonly", "writeonly",
    "precise",
})
STORAGE = ("uniform", "attribute", "varying", "in", "out", "buffer", "const")


def _blank(s: str) -> str:
    """`s` with every character but newlines turned into a space."""
    return re.sub(r"[^\n]", " ", s)


_COMMENT = re.compile(r"//[^\n]*|/\*.*?(?:\*/|\Z)", re.S)


def mask_comments(text: str) -> str:
    """The text with comments blanked (same length, newlines kept).

    One regular expression scan (a `//` or `/*` found leftmost first, as a lexer would):
    the character loop it replaces took seconds on a few megabytes of declarations.
    """
    return _COMMENT.sub(lambda m: _blank(m.group(0)), text)


def mask_directives(masked: str) -> str:
    """`mask_comments` output with preprocessor lines (and their continuations) blanked."""
    lines = masked.split("\n")
    out = []
    cont = False
    for line in lines:
        if cont or line.lstrip().startswith("#"):
            cont = line.rstrip().endswith("\\")
            out.append(" " * len(line))
        else:
            out.append(line)
    return "\n".join(out)


class Ident(NamedTuple):
    """An identifier of the code (not in a comment) and where it stands (a tuple: a text
    of megabytes has a million of them)."""

    name: str
    start: int
    end: int


#: An identifier not preceded by '.', '_' or a letter or digit (a member, a swizzle, the
#: tail of a number such as `1.0e5`, `0xff`, `2u`): the lookbehind does in C what a
#: per-match test did in Python.
_CODE_IDENT = re.compile(r"(?<![.\w])[A-Za-z_]\w*")


def identifiers(masked: str) -> list[Ident]:
    """Every identifier outside comments, preprocessor lines included (macro bodies), but
    not members and swizzles (`v.xyz`) nor the tails of numbers (`1.0e5`, `0xff`, `2u`)."""
    return [Ident(m.group(0), m.start(), m.end()) for m in _CODE_IDENT.finditer(masked)]


def matching_paren(masked: str, open_at: int) -> int:
    """Index of the ')' matching the '(' at `open_at`, or -1."""
    depth = 0
    for i in range(open_at, len(masked)):
        c = masked[i]
        if c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
            if depth == 0:
                return i
    return -1


# --------------------------------------------------------------------------- declarations


@dataclass(frozen=True)
class Declarator:
    name: str
    array: str = ""  # "[4]" as written, or ""
    init: str | None = None  # initializer text (after '='), or None


@dataclass(frozen=True)
class Decl:
    """One global statement. `kind`: variable, block, struct, function, precision, other.

    For a variable: `storage` (uniform, attribute, varying, in, out, const, buffer or None),
    the other `qualifiers` as written, `layout` (the `layout(...)` text or None), `type`
    (with a type-level array suffix) and `declarators`. For a block: `name` (the block
    name), `members` (variable Decls) and `declarators` (the instance name, if any).
    """

    kind: str
    start: int
    end: int  # exclusive; includes the ';' (or the function's closing brace)
    storage: str | None = None
    qualifiers: tuple[str, ...] = ()
    layout: str | None = None
    type: str = ""
    declarators: tuple[Declarator, ...] = ()
    name: str | None = None
    members: tuple[Decl, ...] = ()


def _statements(code: str, start: int = 0, end: int | None = None):
    """(start, end, has_body) of each statement at brace depth 0 of code[start:end]."""
    end = len(code) if end is None else end
    i = start
    while i < end:
        while i < end and code[i].isspace():
            i += 1
        if i >= end:
            return
        s = i
        paren = 0
        while i < end:
            c = code[i]
            if c == "(":
                paren += 1
            elif c == ")":
                paren -= 1
            elif c == ";" and paren <= 0:
                yield s, i + 1, False
                i += 1
                break
            elif c == "{" and paren <= 0:
                close = _matching_brace(code, i, end)
                head = code[s:i]
                if ")" in head and not re.search(r"\b(struct|uniform|buffer|in|out)\b"
                                                 r"\s+\w*\s*$", head):
                    yield s, close + 1, True  # a function definition
                    i = close + 1
                    break
                i = close + 1  # a struct or block: the statement ends at the next ';'
                continue
            i += 1
        else:
            yield s, end, False
            return


def _matching_brace(code: str, open_at: int, end: int) -> int:
    depth = 0
    for i in range(open_at, end):
        if code[i] == "{":
            depth += 1
        elif code[i] == "}":
            depth -= 1
            if depth == 0:
                return i
    return end - 1


def _split_top(s: str, sep: str = ",") -> list[str]:
    parts, depth, cur = [], 0, []
    for c in s:
        if c in "([{":
            depth += 1
        elif c in ")]}":
            depth -= 1
        if c == sep and depth == 0:
            parts.append("".join(cur))
            cur = []
        else:
            cur.append(c)
    parts.append("".join(cur))
    return parts


def _declarators(text: str) -> tuple[Declarator, ...]:
    out = []
    for part in _split_top(text):
        name_part, eq, init = part.partition("=")
        m = re.match(r"\s*([A-Za-z_]\w*)\s*((?:\[[^\]]*\]\s*)*)$", name_part)
        if not m:
            continue
        out.append(Declarator(m.group(1), re.sub(r"\s+", "", m.group(2)),
                              init.strip() if eq else None))
    return tuple(out)


def parse_statement(code: str, start: int, end: int, has_body: bool) -> Decl:
    text = code[start:end]
    if has_body:
        m = re.search(r"([A-Za-z_]\w*)\s*\(", text)
        return Decl("function", start, end, name=m.group(1) if m else None)
    body = text.rstrip().rstrip(";")
    toks = _TOKEN.findall(body)
    if not toks:
        return Decl("other", start, end)
    if toks[0] == "precision":
        return Decl("precision", start, end)
    pos = 0
    layout = None
    lm = re.match(r"\s*layout\s*\(([^)]*)\)", body)
    if lm:
        layout = f"layout({lm.group(1).strip()})"
        pos = lm.end()
    rest = body[pos:]
    quals: list[str] = []
    storage = None
    while True:
        qm = re.match(r"\s*([A-Za-z_]\w*)", rest)
        if not qm or qm.group(1) not in QUALIFIERS:
            break
        word = qm.group(1)
        if storage is None and word in STORAGE:
            storage = word
        else:
            quals.append(word)
        rest = rest[qm.end():]
        lm2 = re.match(r"\s*layout\s*\(([^)]*)\)", rest)  # layout after a qualifier
        if lm2:
            layout = f"layout({lm2.group(1).strip()})"
            rest = rest[lm2.end():]
    if "{" in rest:
        head, _, tail = rest.partition("{")
        inner, _, after = tail.rpartition("}")
        hm = re.match(r"\s*(struct)?\s*([A-Za-z_]\w*)?\s*$", head)
        if hm is None:
            return Decl("other", start, end)
        if hm.group(1) == "struct":
            return Decl("struct", start, end, storage=storage, qualifiers=tuple(quals),
                        name=hm.group(2), declarators=_declarators(after))
        base = start + (len(text) - len(text.lstrip())) + text.lstrip().find("{") + 1
        members = tuple(parse_statement(code, s, e, b) for s, e, b in
                        _statements(code, base, base + len(inner)))
        return Decl("block", start, end, storage=storage, qualifiers=tuple(quals),
                    layout=layout, name=hm.group(2), members=members,
                    declarators=_declarators(after))
    tm = re.match(r"\s*([A-Za-z_]\w*)\s*((?:\[[^\]]*\]\s*)*)", rest)
    if not tm:
        return Decl("other", start, end, storage=storage)
    return Decl("variable", start, end, storage=storage, qualifiers=tuple(quals),
                layout=layout, type=tm.group(1) + re.sub(r"\s+", "", tm.group(2)),
                declarators=_declarators(rest[tm.end():]))


def global_declarations(text: str) -> list[Decl]:
    """The global statements of a shader text, in order (comments and directives skipped).

    Array sizes written with a `#define`d name or a global `const int` (`[N]`, `[N * 2]`)
    are evaluated, so that locations and block members get their real size: fxc moves
    declarations (into FxParams, say) where those names are not defined. A text is scanned
    once per run, however many targets rewrite it.
    """
    return list(_declarations(text))


@functools.lru_cache(maxsize=512)
def _declarations(text: str) -> tuple[Decl, ...]:
    masked = mask_comments(text)
    code = mask_directives(masked)
    # `#define LOWP lowp` / `#define LOWP` (per #if branch): qualifiers to the scanner, which
    # blanks their uses; rewritten declarations then carry the qualifiers they parsed
    quals = {m.group(1) for m in _DEFINE.finditer(masked)
             if all(w in QUALIFIERS for w in m.group(2).split())}
    if quals:
        code = re.sub(r"\b(" + "|".join(map(re.escape, sorted(quals))) + r")\b",
                      lambda m: " " * len(m.group(0)), code)
    decls = [parse_statement(code, s, e, b) for s, e, b in _statements(code)]
    consts = _integer_constants(masked, decls)
    return tuple(_sized(d, consts) for d in decls) if consts else tuple(decls)


#: An object-like macro (a function-like one, `F(x)`, is not matched) and its body.
_DEFINE = re.compile(r"^[ \t]*#[ \t]*define[ \t]+([A-Za-z_]\w*)(?![\w(])[ \t]*(.*?)[ \t]*$",
                     re.M)
_ARITHMETIC = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
               ast.Div: operator.floordiv, ast.FloorDiv: operator.floordiv}


def _integer_constants(masked: str, decls: list[Decl]) -> dict[str, int]:
    raw = {m.group(1): m.group(2) for m in _DEFINE.finditer(masked)}
    raw.update({dec.name: dec.init for d in decls if d.kind == "variable" and
                d.storage == "const" and d.type in ("int", "uint") for dec in d.declarators
                if dec.init})
    out: dict[str, int] = {}
    for _ in range(4):  # names defined through other names
        for name, expr in raw.items():
            value = _evaluate(expr, out)
            if value is not None:
                out[name] = value
    return out


#: What an array size beyond any limit evaluates to: a product of names defined through
#: names can reach millions of digits (and Python refuses to print an int of over 4,300),
#: so evaluation stops at 2^63 and the size reads as this, which every limit refuses.
HUGE = 1 << 63


def _evaluate(expr: str, consts: dict[str, int]) -> int | None:
    """An integer constant expression of literals, known names and + - * / ( ), or None;
    HUGE when its value passes 2^63."""
    expr = re.sub(r"\b(\d+)[uU]\b", r"\1", expr)  # 4u
    if len(expr) > 64:
        return None
    try:
        value = _integer(ast.parse(expr.strip(), mode="eval").body, consts)
    except OverflowError:
        return HUGE
    except (SyntaxError, ValueError, ArithmeticError, RecursionError):
        return None
    return value if value >= 0 else None


def _integer(node: ast.expr, consts: dict[str, int]) -> int:
    """The value of an integer expression node; OverflowError past +-2^63."""
    if isinstance(node, ast.Constant) and type(node.value) is int:
        return _bounded(node.value)
    if isinstance(node, ast.Name) and node.id in consts:
        return _bounded(consts[node.id])
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _integer(node.operand, consts)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.BinOp) and type(node.op) in _ARITHMETIC:
        return _bounded(_ARITHMETIC[type(node.op)](_integer(node.left, consts),
                                                   _integer(node.right, consts)))
    raise ValueError(node)


def _bounded(value: int) -> int:
    if abs(value) >= HUGE:
        raise OverflowError(value)
    return value


def _sized_array(array: str, consts: dict[str, int]) -> str:
    def one(m: re.Match) -> str:
        inner = m.group(1)
        if not inner or inner.isdigit():
            return m.group(0)
        value = _evaluate(inner, consts)
        return f"[{value}]" if value is not None else m.group(0)
    return re.sub(r"\[([^\]]*)\]", one, array)


def _sized(d: Decl, consts: dict[str, int]) -> Decl:
    decls = tuple(replace(x, array=_sized_array(x.array, consts)) for x in d.declarators)
    members = tuple(_sized(m, consts) for m in d.members)
    return replace(d, type=_sized_array(d.type, consts), declarators=decls, members=members)


# --------------------------------------------------------------------------- sizes

_VEC = re.compile(r"^(?:[biud]?vec([234])|(float|int|uint|bool|double))$")
_MAT = re.compile(r"^d?mat([234])(?:x([234]))?$")


def _size(digits: str) -> int:
    """An array size as written; HUGE for one of more than 18 digits (int() of a literal
    of over 4,300 digits raises, and no limit is that large)."""
    return int(digits) if len(digits) <= 18 else HUGE


def location_slots(type_: str, array: str = "") -> int:
    """Interface locations a variable of `type_` takes (matrices one per column)."""
    base = re.sub(r"\[.*", "", type_)
    count = 1
    for n in re.findall(r"\[(\d+)\]", type_ + array):
        count = min(HUGE, count * _size(n))
    m = _MAT.match(base)
    cols = int(m.group(1)) if m else 1
    return cols * count


def array_length(array: str) -> int | None:
    """The element count of an array suffix ("[4]" → 4), None when not an array."""
    nums = re.findall(r"\[(\d*)\]", array)
    if not nums:
        return None
    total = 1
    for n in nums:
        total = min(HUGE, total * (_size(n) if n else 1))
    return total


def oversized(d: Decl, limit: int) -> list[tuple[str, int]]:
    """(name, element count) of each array of a declaration (block members included)
    with more than `limit` elements: fxc keeps a record per location slot, so such a
    declaration is refused (FXC319) before anything is counted."""
    out = []
    for dec in d.declarators:
        n = array_length(d.type[len(re.sub(r"\[.*", "", d.type)):] + dec.array)
        if n is not None and n > limit:
            out.append((dec.name, n))
    for m in d.members:
        out += oversized(m, limit)
    return out
