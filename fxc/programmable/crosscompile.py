"""Hand-written GLSL (1.10–4.x, or GLSL ES 1.00) rewritten for the `glsl` and `vulkan` targets.

The choice, and why: Debian's glslang (12) has `-R` (relaxed Vulkan rules: loose uniforms
go to a `gl_DefaultUniformBlock`), `--amb` and `--aml` (automatic bindings and locations).
fxc does not use them, because `--aml` numbers each stage's inputs and outputs in its own
declaration order — a varying declared in a different order in the two stages gets
different locations, a silently broken program — and because the default block of `-R`
only gets one layout for both stages when both are linked in the same glslang call,
which fxc's per-stage, per-text compile cache does not do. Instead fxc rewrites the text
itself, so every number is chosen once per pass and written into both stages:

- version line: the target's (`#version 330 core`, `#version 440`; a higher user version
  is kept for Vulkan, refused for glsl), the user's `#extension`s after it;
- `attribute`/`varying` become `in`/`out`; vertex inputs get explicit locations (fxc's
  interface: fx_position 0, fx_normal 1, fx_texcoordN 2+N, other semantics by
  `[attribute_locations]` of profiles/glsl_compat.toml), varyings get one location per
  name shared by both stages where the target writes them (Vulkan), fragment outputs too;
- loose uniforms: kept on `glsl` (set by name); on `vulkan`, which has none, they become
  the members of one std140 block `FxParams` (set 1, binding 0) declared identically in
  both stages, and samplers get `layout(set = 1, binding = 1 + i)`; user uniform blocks
  get std140 and a binding;
- compatibility built-ins (`ftransform()`, `gl_Vertex`, `gl_ModelViewMatrix`,
  `gl_FragColor`, ...) become fxc's interface (fx_position, the FxTransforms block,
  fx_frag_color ...), old texture functions the 1.30 names (profiles/glsl_compat.toml);
  a built-in without an equivalent is FXC313;
- identifiers of an old source that are reserved in the new language are renamed c_<name>
  (FXC316), and so are user names that collide with fxc's own.

Every replacement keeps the line structure, so the `#line` directives of the source
still hold and glslang's messages on the rewritten text point at the `.dae` too.
"""

from __future__ import annotations

import bisect
import functools
import re
from collections.abc import Callable
from dataclasses import dataclass, field

from ..diagnostics import make
from ..limits import current as current_limits
from ..model import Diagnostic
from ..targets import Target, load_target
from . import data
from .bindings import Analysis, BoundAttribute, is_opaque
from .glsl_text import (
    HUGE,
    Decl,
    Ident,
    global_declarations,
    identifiers,
    location_slots,
    mask_comments,
    mask_directives,
    matching_paren,
    oversized,
)
from .sources import StageSource, origin_at, render

PARAMS_BLOCK = "FxParams"
ENGINE_BLOCK = "FxTransforms"
_GLSL_TYPES = re.compile(r"^(?:[biud]?vec[234]|float|int|uint|bool|double|d?mat[234](?:x[234])?)$")


@dataclass(frozen=True)
class Translation:
    """Both stages' text for one target, and every number fxc chose for them."""

    texts: dict[str, str]
    attributes: tuple[dict, ...]  # name, symbol, type, location, semantic, input_set
    varyings: tuple[dict, ...]  # name, type, location (None where the target matches names)
    outputs: tuple[dict, ...]  # name, location
    params_block: dict | None  # {"name", "set", "binding", "members": [...]} (vulkan)
    engine_block: dict | None  # FxTransforms when a built-in needs it
    samplers: dict[str, dict]  # symbol → {"unit"|"set","binding"}
    builtins: dict[str, dict[str, str]]  # stage → {built-in: what it became}
    renamed: dict[str, str]  # user identifier → name in the text
    blocked: frozenset[str] = frozenset()  # stages that cannot be compiled (FXC313 errors)
    diagnostics: tuple[Diagnostic, ...] = ()
    block_bindings: dict[str, tuple[int | None, int | None]] = field(default_factory=dict)


@dataclass
class _Stage:
    src: StageSource
    decls: list[Decl]
    needs: list[str] = field(default_factory=list)
    builtins: dict[str, str] = field(default_factory=dict)
    arrays: dict[str, int] = field(default_factory=dict)  # array built-in → size


def _vk(target: Target) -> bool:
    return target.descriptor_sets


def _max_version(target: Target) -> int:
    return int(re.search(r"\d+", target.version_line).group(0))


def _version_line(src: StageSource, target: Target, diags: list[Diagnostic]) -> str | None:
    base = _max_version(target)
    if src.es or src.version <= base:
        return target.version_line
    if _vk(target) and src.version <= 460:
        return f"#version {src.version}"
    diags.append(make("error", "FXC313", f"the {src.stage} shader needs GLSL {src.version}; "
                      f"{target.description} has GLSL {base // 100}.{base % 100:02d}",
                      src.origin))
    return None


def _legacy(src: StageSource) -> bool:
    return src.es and src.version < 300 or (not src.es and src.version < 130)


def _reserved(target: Target) -> frozenset[str]:
    old = load_target("gles2")
    legacy = old.reserved_words | frozenset(data.compat()["legacy"]["words"])
    return target.reserved_words - legacy


def _fx_names() -> frozenset[str]:
    names = {PARAMS_BLOCK, ENGINE_BLOCK}
    for k, v in data.interface().items():
        names.add(k.replace("{N}", ""))
        for m in v.get("members", []):
            names.add(m["name"])
    return frozenset(names)


@functools.lru_cache(maxsize=4096)
def _builtin_entry(stage: str, name: str) -> tuple[dict, str] | None:
    """(table entry, N or "") for a built-in name in `stage` (asked once per identifier of
    a text: cached, the table is data that does not change during a run)."""
    table = data.compat()["builtins"]
    for section in (stage, "any"):
        entries = table.get(section, {})
        if name in entries:
            return entries[name], ""
        for key, entry in entries.items():
            if "{N}" in key:
                m = re.fullmatch(re.escape(key).replace(r"\{N\}", r"(\d)"), name)
                if m:
                    return entry, m.group(1)
    return None


def _span_test(spans: list[tuple[int, int]]) -> Callable[[int], bool]:
    """Whether a position lies in one of `spans`, by binary search over the merged spans:
    asked once per identifier, a linear scan made 10,000 declarations quadratic."""
    merged: list[list[int]] = []
    for a, b in sorted(spans):
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    starts = [a for a, _ in merged]

    def inside(pos: int) -> bool:
        i = bisect.bisect_right(starts, pos) - 1
        return i >= 0 and pos < merged[i][1]

    return inside


def _rewrite_identifiers(st: _Stage, masked: str, spans: list[tuple[int, int]],
                         target: Target, renames: dict[str, str], diags: list[Diagnostic]
                         ) -> list[tuple[int, int, str]]:
    """Edits (start, end, text) for built-ins, functions and renamed identifiers."""
    edits: list[tuple[int, int, str]] = []
    functions = data.compat()["functions"]
    unsupported = frozenset(data.compat()["unsupported"]["names"])
    reported: set[str] = set()
    inside = _span_test(spans)

    spelled = target.builtin_names
    for ident in identifiers(masked):
        name = ident.name
        if inside(ident.start):
            continue
        if name in spelled:  # the target's own name for the same built-in
            st.builtins[name] = spelled[name]
            edits.append((ident.start, ident.end, spelled[name]))
            continue
        hit = _builtin_entry(st.src.stage, name)
        if hit is not None:
            edits += _builtin_edit(st, masked, ident, hit, reported, diags)
        elif name in unsupported:
            if name not in reported:
                reported.add(name)
                diags.append(make("error", "FXC313", f"{name} (a compatibility built-in) has "
                                  f"no equivalent in fxc's shader interface on "
                                  f"{target.name}; rewrite the shader without it",
                                  origin_at(st.src, ident.start)))
        elif name in functions:
            edits += _function_edits(st, masked, ident, functions[name])
        elif name in renames:
            edits.append((ident.start, ident.end, renames[name]))
    for m in re.finditer(r"\.\s*([A-Za-z_]\w*)", masked):  # a renamed struct member's uses
        if m.group(1) in renames and not inside(m.start(1)):
            edits.append((m.start(1), m.end(1), renames[m.group(1)]))
    return edits


def _builtin_edit(st: _Stage, masked: str, ident: Ident, hit: tuple[dict, str],
                  reported: set[str], diags: list[Diagnostic]) -> list[tuple[int, int, str]]:
    """A compatibility built-in's use replaced by fxc's interface (a call with its
    arguments, where the entry is one: none when they cannot be found), what it needs
    (the prelude declares it) and, for an array (gl_TexCoord[i]), the size it is used at
    (8 for a non-constant index, FXC313 once)."""
    entry, n = hit
    name, text, end = ident.name, entry["text"].replace("{N}", n), ident.end
    if entry.get("call"):
        m = re.match(r"\s*\(", masked[end:])
        close = matching_paren(masked, end + m.end() - 1) if m else -1
        if close < 0:
            return []
        end = close + 1
    if entry.get("array"):
        m = re.match(r"\s*\[\s*(\d{1,4})\s*\]", masked[end:])
        size = int(m.group(1)) + 1 if m else 8
        if not m and name not in reported:
            diags.append(make("warning", "FXC313", f"{name} is indexed by a "
                              f"non-constant expression; {text}[8] declared",
                              origin_at(st.src, ident.start)))
            reported.add(name)
        st.arrays[text] = max(st.arrays.get(text, 0), size)
    for need in entry.get("needs", []):
        need = need.replace("{N}", n)
        if need not in st.needs:
            st.needs.append(need)
    st.builtins[name + ("()" if entry.get("call") else "")] = text
    return [(ident.start, end, text)]


def _function_edits(st: _Stage, masked: str, ident: Ident, fn: dict
                    ) -> list[tuple[int, int, str]]:
    """An old texture function's call under its 1.30 name (`fn["to"]`), wrapped where the
    entry says so (its closing parenthesis doubled)."""
    st.builtins[ident.name] = fn["to"]
    if fn.get("wrap"):
        m = re.match(r"\s*\(", masked[ident.end:])
        close = matching_paren(masked, ident.end + m.end() - 1) if m else -1
        if close >= 0:
            return [(ident.start, ident.end, f"{fn['wrap']}({fn['to']}"), (close, close + 1, "))")]
    return [(ident.start, ident.end, fn["to"])]


def _apply(text: str, edits: list[tuple[int, int, str]]) -> str:
    out = []
    pos = 0
    for start, end, new in sorted(edits, key=lambda e: (e[0], e[1])):
        if start < pos:
            continue
        out.append(text[pos:start])
        out.append(new)
        pos = end
    out.append(text[pos:])
    return "".join(out)


def _pad(new: str, old: str) -> str:
    """`new` with as many line breaks as `old`, so later lines keep their numbers."""
    lines = old.count("\n")
    new = new.replace("\n", " ")
    return new + "\n" * lines


def _words(text: str, renames: dict[str, str]) -> str:
    return re.sub(r"[A-Za-z_]\w*", lambda m: renames.get(m.group(0), m.group(0)), text)


def _qualifiers(d: Decl, storage: str) -> str:
    order = ["invariant", "precise", "flat", "smooth", "noperspective", "centroid", "sample",
             "patch"]
    quals = [q for q in order if q in d.qualifiers]
    prec = [q for q in d.qualifiers if q in ("highp", "mediump", "lowp")]
    return " ".join([*quals, storage, *prec])


@dataclass
class _Work:
    """One `translate` call: its inputs, and what its phases found so far that later ones
    read (the diagnostics in the order the phases append them, the stages that cannot be
    compiled, the user identifiers written under another name)."""

    srcs: dict[str, StageSource]
    analysis: Analysis
    t: Target
    rewrite: bool
    stages: dict[str, _Stage]
    diags: list[Diagnostic] = field(default_factory=list)
    blocked: set[str] = field(default_factory=set)
    renames: dict[str, str] = field(default_factory=dict)

    @property
    def vk(self) -> bool:
        return _vk(self.t)


@dataclass
class _UserDecls:
    """The user's global declarations that fxc numbers: vertex inputs (decl, name, type,
    array), varyings by name (type, array; the vertex stage's order first; those only
    one stage declares are taken out, `_private_varyings`) and each stage's varying
    declarations by name."""

    vertex_inputs: list[tuple[Decl, str, str, str]]
    varyings: dict[str, tuple[str, str]]
    declared: dict[str, dict[str, Decl]]


@dataclass(frozen=True)
class _Numbers:
    """Every number chosen for the pass, which the rewritten declarations are written with
    (`_declaration`)."""

    user_locations: dict[str, int]
    var_loc: dict[str, int]
    explicit_varyings: bool
    out_loc: dict[str, int]
    samplers: dict[str, dict]
    params_block: dict | None
    block_binding: dict[str, tuple[int | None, int | None]]


def translate(srcs: dict[str, StageSource], analysis: Analysis, target: Target | str,
              rewrite: bool = True) -> Translation:
    """Both stages of a pass rewritten for `target` (see the module doc).

    With `rewrite` False (profile_GLES2 on gles2) the text is carried over as written and
    only the numbers the engine needs (attribute locations, texture units) are chosen.
    """
    t = load_target(target) if isinstance(target, str) else target
    w = _Work(srcs, analysis, t, rewrite,
              {s: _Stage(src, global_declarations(src.body)) for s, src in srcs.items()})
    _refuse_oversized(w.stages, w.diags, w.blocked)
    if rewrite:
        _find_renames(w)
    decls = _user_declarations(w.stages)
    private = _private_varyings(w, decls)
    _unreadable_declarations(w)
    ident_edits = _identifier_edits(w) if rewrite else {s: [] for s in w.stages}
    _share_interface_needs(w.stages)
    attributes, user_locations = _attribute_locations(w, decls.vertex_inputs)
    explicit = t.explicit_varying_locations
    var_loc, out_varyings = _varying_locations(w, decls.varyings, explicit)
    outputs, out_loc = _fragment_outputs(w)
    params_block = _params_block(w)
    samplers = _sampler_bindings(w)
    numbers = _Numbers(user_locations, var_loc, explicit, out_loc, samplers, params_block,
                       _user_block_bindings(w))
    engine_block = _engine_block(w)
    if rewrite:
        texts = _rewritten_texts(w, ident_edits, private, numbers)
    else:
        texts = {s: render(st.src, st.src.version_line()) for s, st in w.stages.items()}
        if "fragment" in w.stages:
            outputs = [{"name": "gl_FragColor", "location": 0}]
    return Translation(texts, tuple(attributes), out_varyings, tuple(outputs), params_block,
                       engine_block, samplers,
                       {s: st.builtins for s, st in w.stages.items()}, w.renames,
                       frozenset(w.blocked), tuple(w.diags), numbers.block_binding)


def _find_renames(w: _Work) -> None:
    """User identifiers reserved in the target language (a word an old GLSL left free), or
    fxc's own names: each is written c_<name> (FXC316)."""
    fx_names = _fx_names()
    reserved = _reserved(w.t)
    since = data.compat().get("reserved_since", {})
    for st in w.stages.values():
        legacy = _legacy(st.src)
        out_version = max(_max_version(w.t), st.src.version)
        newer = {n for n, v in since.items() if not st.src.es and st.src.version < v <=
                 out_version}
        # what the code names outside directives: `#define TEX2D texture` beside
        # `#if __VERSION__ >= 130` means the built-in, not a user identifier
        for ident in identifiers(mask_directives(mask_comments(st.src.body))):
            n = ident.name
            if n in w.renames or n.startswith("gl_") or _builtin_entry(st.src.stage, n):
                continue
            if n in fx_names or n in newer or (legacy and n in reserved and n not in
                                               data.compat()["functions"]):
                w.renames[n] = f"c_{n}"
                w.diags.append(make("info", "FXC316", f"identifier {n!r} is reserved in "
                                    f"{w.t.description} (or is fxc's own); written as c_{n}",
                                    origin_at(st.src, ident.start)))


def _user_declarations(stages: dict[str, _Stage]) -> _UserDecls:
    """The vertex inputs and varyings the user declared, per stage."""
    vertex_inputs: list[tuple[Decl, str, str, str]] = []
    varyings: dict[str, tuple[str, str]] = {}
    declared: dict[str, dict[str, Decl]] = {s: {} for s in stages}
    for stage in ("vertex", "fragment"):
        st = stages.get(stage)
        if st is None:
            continue
        for d in st.decls:
            if d.kind != "variable":
                continue
            for dec in d.declarators:
                if stage == "vertex" and d.storage in ("attribute", "in"):
                    vertex_inputs.append((d, dec.name, d.type, dec.array))
                elif dec.name.startswith("gl_"):
                    continue  # a redeclared built-in: no user varying
                elif (stage == "vertex" and d.storage in ("varying", "out")) or (
                        stage == "fragment" and d.storage in ("varying", "in")):
                    varyings.setdefault(dec.name, (d.type, dec.array))
                    declared[stage][dec.name] = d
    return _UserDecls(vertex_inputs, varyings, declared)


def _private_varyings(w: _Work, decls: _UserDecls) -> dict[str, set[str]]:
    """Per stage, the varyings only it declares (dropped from `decls.varyings`).

    A varying only one stage declares is legal GLSL when the fragment stage does not read
    it, but a Vulkan interface mismatch (the validation layer's OutputNotConsumed /
    InputNotProduced): it becomes a private variable of its stage on every rewritten
    target, so the text means the same everywhere (FXC318 where the fragment stage reads
    what nothing writes)."""
    private: dict[str, set[str]] = {s: set() for s in w.stages}
    if not (w.rewrite and "vertex" in w.stages and "fragment" in w.stages):
        return private
    declared = decls.declared
    private["vertex"] = set(declared["vertex"]) - set(declared["fragment"])
    private["fragment"] = set(declared["fragment"]) - set(declared["vertex"])
    for name, d in declared["fragment"].items():
        if name in private["fragment"]:
            w.diags.append(make("warning", "FXC318", f"the fragment stage declares varying "
                                f"{name}, which the vertex stage does not write; it reads "
                                f"an undefined value", origin_at(w.srcs["fragment"], d.start)))
    for name in private["vertex"] | private["fragment"]:
        decls.varyings.pop(name, None)
    return private


def _unreadable_declarations(w: _Work) -> None:
    """FXC313 for a uniform or interface declaration fxc could not parse (a macro in its
    type or qualifiers): it is left as written, with no number of fxc's."""
    for st in w.stages.values():
        for d in st.decls:
            if d.kind == "variable" and not d.declarators and d.storage in (
                    "uniform", "attribute", "varying", "in", "out"):
                w.diags.append(make("warning", "FXC313", f"a {d.storage} declaration fxc "
                                    "cannot read (a macro in its type or qualifiers?) is left "
                                    f"as written for {w.t.name}: no location, binding or "
                                    "block member is given to it", origin_at(st.src, d.start)))


def _identifier_edits(w: _Work) -> dict[str, list]:
    """Per stage, the edits for built-ins, functions and renamed identifiers outside the
    declarations fxc rewrites (built-ins first: they decide what the prelude declares); a
    stage with an error among them is blocked."""
    edits: dict[str, list] = {}
    for s, st in w.stages.items():
        spans = [(d.start, d.end) for d in st.decls if _rewritten(d, s, w.vk)]
        before = len(w.diags)
        edits[s] = _rewrite_identifiers(st, mask_comments(st.src.body), spans, w.t,
                                        w.renames, w.diags)
        if any(d.severity == "error" for d in w.diags[before:]):
            w.blocked.add(s)
    return edits


def _share_interface_needs(stages: dict[str, _Stage]) -> None:
    """The other stage must see the interface varyings one stage's built-ins write."""
    for st in stages.values():
        for need in st.needs:
            entry = data.interface().get(need)
            if entry and entry["kind"] == "varying":
                for other in stages.values():
                    if need not in other.needs:
                        other.needs.append(need)
                    if need in st.arrays:
                        other.arrays[need] = max(other.arrays.get(need, 0), st.arrays[need])


def _attribute_locations(w: _Work, vertex_inputs: list[tuple[Decl, str, str, str]]
                         ) -> tuple[list[dict], dict[str, int]]:
    """(the attributes, sorted by location; each user input's location): fxc's interface
    ones first, then the user's by their layout, by semantic, or the lowest free; FXC313
    for one past the target's vertex attribute limit."""
    limit = w.t.max_vertex_attribs
    taken: dict[int, str] = {}
    attributes: list[dict] = []
    vst = w.stages.get("vertex")
    for need in (vst.needs if vst else []):
        entry, n = _interface(need)
        if entry is not None and entry["kind"] == "attribute":
            loc = entry["location"] + (int(n) if n else 0)
            taken[loc] = need
            attributes.append({"name": need, "symbol": None, "type": entry["type"],
                               "location": loc, "semantic": entry["semantic"],
                               "input_set": int(n) if n else 0})
    bound = {a.symbol: a for a in w.analysis.attributes}
    user_locations: dict[str, int] = {}
    for d, name, typ, array in vertex_inputs:
        a = bound.get(name)
        slots = location_slots(typ, array)
        loc = _user_attribute_location(d, a, slots, taken, limit)
        if loc + slots > limit:
            w.diags.append(make("error", "FXC313", f"attribute {name} needs location {loc}, "
                                f"beyond {w.t.name}'s {limit} vertex attributes",
                                origin_at(w.srcs["vertex"], d.start)))
        for j in range(slots):
            taken[loc + j] = name
        user_locations[name] = loc
        attributes.append({"name": w.renames.get(name, name), "symbol": name, "type": typ,
                           "location": loc, "semantic": a.semantic if a else None,
                           "input_set": a.input_set if a else 0})
    attributes.sort(key=lambda x: x["location"])
    return attributes, user_locations


def _user_attribute_location(d: Decl, a: BoundAttribute | None, slots: int,
                             taken: dict[int, str], limit: int) -> int:
    """A user vertex input's first location: its layout's, else its semantic's
    (`[attribute_locations]`, plus the input set) where all its slots are free and fit,
    else the lowest run of free ones."""
    loc = _layout_number(d, "location")
    prefer = data.compat()["attribute_locations"]
    if loc is None and a is not None and a.semantic in prefer:
        want = prefer[a.semantic] + a.input_set
        if all(want + i not in taken for i in range(slots)) and want + slots <= limit:
            loc = want
    if loc is None:
        loc = next(i for i in range(0, 1 << 12)
                   if all(i + j not in taken for j in range(slots)))
    return loc


def _varying_locations(w: _Work, varyings: dict[str, tuple[str, str]], explicit: bool
                       ) -> tuple[dict[str, int], tuple[dict, ...]]:
    """(location by varying name, and by `block:<name>` for an interface block; the
    varyings as the manifest lists them): one location per name, shared by the stages,
    the user's first, then fxc's interface ones; each interface block (`out VS_OUT { ... }
    vs_out;`, GLSL 1.50) a run of its members' slots. `explicit`: the target writes them
    (Vulkan), else the manifest's locations are None."""
    var_list: list[tuple[str, str, str]] = [(n, ty, ar) for n, (ty, ar) in varyings.items()]
    for st in w.stages.values():
        for need in st.needs:
            entry, _ = _interface(need)
            if entry and entry["kind"] == "varying" and all(v[0] != need for v in var_list):
                size = st.arrays.get(need)
                var_list.append((need, entry["type"], f"[{size}]" if size else ""))
    var_loc: dict[str, int] = {}
    nxt = 0
    for name, typ, array in var_list:
        var_loc[name] = nxt
        nxt += location_slots(typ, array)
    out_varyings = tuple({"name": w.renames.get(n, n), "type": ty,
                          "location": var_loc[n] if explicit else None}
                         for n, ty, _ in var_list)
    io_blocks: dict[str, int] = {}
    for stage, storage in (("vertex", "out"), ("fragment", "in")):
        for d in w.stages[stage].decls if stage in w.stages else ():
            if d.kind == "block" and d.storage == storage and d.name and \
                    f"block:{d.name}" not in var_loc:
                slots = sum(location_slots(m.type, dec.array) for m in d.members
                            for dec in m.declarators)
                var_loc[f"block:{d.name}"] = nxt
                io_blocks[d.name] = nxt
                nxt += max(1, slots)
    out_varyings += tuple({"name": n, "type": "block", "location": loc if explicit
                           else None} for n, loc in io_blocks.items())
    return var_loc, out_varyings


def _fragment_outputs(w: _Work) -> tuple[list[dict], dict[str, int]]:
    """(the fragment outputs, location by name): fxc's interface output at 0, then the
    user's by their layout or the next free."""
    outputs: list[dict] = []
    out_loc: dict[str, int] = {}
    fst = w.stages.get("fragment")
    if fst is None:
        return outputs, out_loc
    nxt = 0
    for need in fst.needs:
        entry, _ = _interface(need)
        if entry and entry["kind"] == "output":
            out_loc[need] = 0
            outputs.append({"name": need, "location": 0})
            nxt = max(nxt, fst.arrays.get(need, 1))
    for d in fst.decls:
        if d.kind == "variable" and d.storage == "out":
            for dec in d.declarators:
                loc = _layout_number(d, "location")
                loc = nxt if loc is None else loc
                index = _layout_number(d, "index")
                out_loc[dec.name] = loc
                nxt = max(nxt, loc + location_slots(d.type, dec.array))
                outputs.append({"name": w.renames.get(dec.name, dec.name), "location": loc,
                                **({"index": index} if index is not None else {})})
    return outputs, out_loc


def _params_block(w: _Work) -> dict | None:
    """Vulkan has no loose uniforms: they become the members of FxParams, where basic
    types can go (FXC313 for a struct, which blocks its stages; an initialiser's value is
    the manifest's)."""
    loose = [u for u in w.analysis.uniforms if u.block is None and not u.opaque]
    if not (w.vk and loose):
        return None
    members = []
    for u in loose:
        if not _GLSL_TYPES.match(re.sub(r"\[.*", "", u.type)):
            w.diags.append(make("error", "FXC313", f"uniform {u.type} {u.symbol}: a struct "
                                f"uniform cannot be moved into the {PARAMS_BLOCK} block "
                                "fxc writes for Vulkan; use basic types", u.origin))
            w.blocked.update(u.stages)
            continue
        if u.init is not None:
            w.diags.append(make("warning", "FXC313", f"uniform {u.symbol}'s initialiser "
                                f"({u.init}) cannot stay in the {PARAMS_BLOCK} block; "
                                "the manifest carries the value instead", u.origin))
        members.append(u)
    set_, binding = w.t.params_block_binding
    return {"name": PARAMS_BLOCK, "set": set_, "binding": binding,
            "members": [u.symbol for u in members]}


def _sampler_bindings(w: _Work) -> dict[str, dict]:
    """Each sampler's set and binding (Vulkan), or texture unit: the one the effect's
    parameters chose, else the lowest free."""
    samplers: dict[str, dict] = {}
    opaque = [u for u in w.analysis.uniforms if u.opaque]
    units = w.analysis.units
    used_units = {units[u.param] for u in opaque if u.param in units}
    next_unit = 0
    for i, u in enumerate(opaque):
        if w.vk:
            _unit, set_, binding = w.t.sampler_binding(i)
            samplers[u.symbol] = {"set": set_, "binding": binding}
            continue
        unit = units.get(u.param or "")
        if unit is None:
            while next_unit in used_units:
                next_unit += 1
            unit = next_unit
            used_units.add(unit)
        samplers[u.symbol] = {"unit": unit}
    return samplers


def _user_block_bindings(w: _Work) -> dict[str, tuple[int | None, int | None]]:
    """The user's uniform blocks: after the samplers in set 1 (Vulkan); glsl sets block
    binding points through the API."""
    samplers = sum(1 for u in w.analysis.uniforms if u.opaque)
    names = sorted({u.block for u in w.analysis.uniforms if u.block})
    return {name: w.t.sampler_binding(samplers + i)[1:] if w.vk else (None, None)
            for i, name in enumerate(names)}


def _engine_block(w: _Work) -> dict | None:
    """FxTransforms, where a compatibility built-in (gl_ModelViewMatrix...) needs it."""
    if not any(ENGINE_BLOCK in st.needs for st in w.stages.values()):
        return None
    s_, b_ = w.t.block_binding(ENGINE_BLOCK)
    return {"name": ENGINE_BLOCK, "set": s_, "binding": b_,
            "stages": [s for s, st in w.stages.items() if ENGINE_BLOCK in st.needs]}


def _rewritten_texts(w: _Work, ident_edits: dict[str, list], private: dict[str, set[str]],
                     n: _Numbers) -> dict[str, str]:
    """Each stage's text: the target's version line, fxc's prelude, the body with every
    edit applied (a stage whose GLSL the target cannot take is blocked, FXC313)."""
    member_set = frozenset(n.params_block["members"]) if n.params_block else frozenset()
    texts: dict[str, str] = {}
    for s, st in w.stages.items():
        version = _version_line(st.src, w.t, w.diags)
        if version is None:
            w.blocked.add(s)
            continue
        edits = list(ident_edits[s])
        for d in st.decls:
            if _rewritten(d, s, w.vk):
                old = st.src.body[d.start:d.end]
                new = _declaration(d, old, s, w.t, w.renames, n.user_locations, n.var_loc,
                                   n.explicit_varyings, n.out_loc, n.samplers,
                                   n.params_block, n.block_binding, private[s],
                                   in_block=member_set)
                edits.append((d.start, d.end, _pad(new, old)))
        body = _apply(st.src.body, edits)
        prelude = _prelude(st, w.t, n.var_loc if n.explicit_varyings else None,
                           n.params_block, w.analysis, w.renames)
        texts[s] = render(st.src, version, prelude, body)
    return texts


def _refuse_oversized(stages: dict[str, _Stage], diags: list[Diagnostic], blocked: set[str]
                      ) -> None:
    """Drop declarations with arrays past the shader_array_elements limit, with FXC319,
    and block their stage: `in vec4 big[1000000000];` would otherwise be counted a location
    slot at a time (gigabytes), and no GPU has that many anyway."""
    limit = current_limits().shader_array_elements
    for s, st in stages.items():
        keep = []
        for d in st.decls:
            big = oversized(d, limit)
            for name, n in big:
                count = f"{n}" if n < HUGE else "more than 2^63"
                diags.append(make("error", "FXC319", f"{name}: an array of {count} elements, "
                                  f"more than the limit shader_array_elements={limit} (raise "
                                  "it with --limit shader_array_elements=...); the "
                                  f"{s} shader is not compiled", origin_at(st.src, d.start)))
            if big:
                blocked.add(s)
            else:
                keep.append(d)
        st.decls = keep


def _interface(need: str) -> tuple[dict | None, str]:
    table = data.interface()
    if need in table:
        return table[need], ""
    m = re.fullmatch(r"(.*?)(\d+)", need)
    if m and f"{m.group(1)}{{N}}" in table:
        return table[f"{m.group(1)}{{N}}"], m.group(2)
    return None, ""


def _layout_number(d: Decl, key: str) -> int | None:
    """`location = 3` / `index = 1` of a declaration's own layout qualifier."""
    m = re.search(rf"\b{key}\s*=\s*(\d{{1,9}})\b", d.layout or "")
    return int(m.group(1)) if m else None


def _rewritten(d: Decl, stage: str, vk: bool) -> bool:
    """Whether fxc rewrites this global declaration for a core/Vulkan target."""
    if d.kind == "block":
        return d.storage == "uniform" or (vk and d.storage in ("in", "out") and bool(d.name))
    if d.kind != "variable" or not d.declarators:  # unparsed (a macro in it): as written
        return False
    if d.storage in ("attribute", "varying", "in", "out"):
        return True
    return d.storage == "uniform" and vk  # loose uniforms move into FxParams


def _declaration(d: Decl, text: str, stage: str, t: Target, renames: dict[str, str],
                 attr_loc: dict[str, int], var_loc: dict[str, int], explicit_varyings: bool,
                 out_loc: dict[str, int], samplers: dict[str, dict],
                 params_block: dict | None, block_binding: dict, private: set[str],
                 in_block: frozenset[str] = frozenset()) -> str:
    typ = _words(d.type, renames)
    if d.kind == "block" and d.storage in ("in", "out"):  # an interface block (vulkan)
        loc = var_loc.get(f"block:{d.name}")
        rest = re.sub(r"^\s*layout\s*\([^)]*\)\s*", "", mask_comments(text))
        lay = f"layout(location = {loc}) " if loc is not None and explicit_varyings else ""
        return lay + _words(rest, renames)
    if d.kind == "block":
        s_, b_ = block_binding.get(d.name, (None, None))
        parts = ["std140"]
        if t.descriptor_sets:
            parts += [f"set = {s_}", f"binding = {b_}"]
        old = d.layout[len("layout("):-1] if d.layout else ""
        keep = [p.strip() for p in old.split(",") if p.strip() and
                p.strip().split("=")[0].strip() not in ("std140", "shared", "packed", "set",
                                                        "binding", "std430")]
        rest = re.sub(r"^\s*layout\s*\([^)]*\)\s*", "", mask_comments(text))
        return f"layout({', '.join([*parts, *keep])}) " + _words(rest, renames)
    out = []
    for dec in d.declarators:
        name = renames.get(dec.name, dec.name)
        tail = f"{name}{dec.array}"
        if d.storage == "uniform":
            if d.type and is_opaque(d.type):
                sb = samplers.get(dec.name, {})
                lay = f"layout(set = {sb.get('set')}, binding = {sb.get('binding')}) " \
                    if "binding" in sb else ""
                out.append(f"{lay}{_qualifiers(d, 'uniform')} {typ} {tail};")
            elif params_block is None or dec.name not in in_block:
                init = f" = {_words(dec.init, renames)}" if dec.init else ""
                out.append(f"{_qualifiers(d, 'uniform')} {typ} {tail}{init};")
            # else: a member of FxParams now (declared in the prelude)
            continue
        if stage == "vertex" and d.storage in ("attribute", "in"):
            lay = f"layout(location = {attr_loc[dec.name]}) " \
                if t.explicit_attribute_locations else ""
            out.append(f"{lay}{_qualifiers(d, 'in')} {typ} {tail};")
        elif dec.name.startswith("gl_"):  # a redeclared built-in (1.10's gl_TexCoord[n])
            if dec.name in data.compat()["builtins"][stage]:
                continue  # fxc's own interface replaces it (sized by its uses)
            storage = d.storage if d.storage in ("in", "out") else (
                "out" if stage == "vertex" else "in")
            lay = f"{d.layout} " if d.layout else ""
            out.append(f"{lay}{_qualifiers(d, storage)} {typ} {tail};")
        elif d.storage in ("varying", "in", "out") and not (stage == "fragment" and
                                                           d.storage == "out"):
            if dec.name in private:  # the other stage does not declare it
                prec = [q for q in d.qualifiers if q in ("highp", "mediump", "lowp")]
                out.append(" ".join([*prec, f"{typ} {tail};"]))
                continue
            storage = "out" if stage == "vertex" else "in"
            lay = f"layout(location = {var_loc[dec.name]}) " \
                if explicit_varyings and dec.name in var_loc else ""
            out.append(f"{lay}{_qualifiers(d, storage)} {typ} {tail};")
        else:  # fragment outputs (a dual-source `index` kept)
            n = _layout_number(d, "index")
            index = f", index = {n}" if n is not None else ""
            lay = f"layout(location = {out_loc[dec.name]}{index}) " \
                if t.explicit_output_locations else ""
            out.append(f"{lay}{_qualifiers(d, 'out')} {typ} {tail};")
    return " ".join(out)


def _prelude(st: _Stage, t: Target, var_loc: dict[str, int] | None,
             params_block: dict | None, analysis: Analysis, renames: dict[str, str]
             ) -> list[str]:
    """fxc's declarations for one stage: interface pieces the built-ins need, FxParams."""
    lines: list[str] = []
    stage = st.src.stage
    for need in st.needs:
        entry, n = _interface(need)
        if entry is None:
            continue
        kind = entry["kind"]
        if kind == "attribute" and stage == "vertex":
            loc = entry["location"] + (int(n) if n else 0)
            lay = f"layout(location = {loc}) " \
                if t.explicit_attribute_locations else ""
            lines.append(f"{lay}in {entry['type']} {need};")
        elif kind == "block":
            members = " ".join(f"{m['type']} {m['name']};" for m in entry["members"])
            if t.uniform_blocks:
                lines.append(f"{t.stage(stage).block_qualifier(need)}uniform {need} "
                             f"{{ {members} }};")
            else:
                lines += [f"uniform {m['type']} {m['name']};" for m in entry["members"]]
        elif kind == "output" and stage == "fragment":
            size = st.arrays.get(need)
            lay = "layout(location = 0) " if t.explicit_output_locations else ""
            lines.append(f"{lay}out {entry['type']} {need}{f'[{size}]' if size else ''};")
        elif kind == "varying":
            size = st.arrays.get(need)
            storage = "out" if stage == "vertex" else "in"
            lay = f"layout(location = {var_loc[need]}) " if var_loc and need in var_loc else ""
            lines.append(f"{lay}{storage} {entry['type']} {need}{f'[{size}]' if size else ''};")
    by = {u.symbol: u for u in analysis.uniforms}
    if params_block is not None and any(stage in by[m].stages for m in params_block["members"]):
        # only where the stage declares one of its uniforms: another stage's globals may be
        # named like the uniforms of this one
        members = " ".join(
            f"{_words(by[m].type, renames)} {renames.get(m, m)}"
            f"{'[' + str(by[m].array_size) + ']' if by[m].array_size else ''};"
            for m in params_block["members"])
        lines.append(f"layout(std140, set = {params_block['set']}, binding = "
                     f"{params_block['binding']}) uniform {PARAMS_BLOCK} {{ {members} }};")
    return lines

