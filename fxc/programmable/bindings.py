"""A program's interface checked against the effect's bindings.

glslang's reflection of the user's shaders (compiled in their own language) says which
uniforms and attributes the program really uses; fxc's scan of the text (`glsl_text`)
says what it declares. Against them stand the effect's `<bind>`/`<bind_uniform>` (a param
or a literal per symbol), `<bind_attribute>` (a semantic per attribute) and the material
instance's `<bind_vertex_input>`. Each mismatch is a diagnostic with its own code:

- FXC306: a binding names a symbol the program does not declare (a declared but unused
  uniform is fine: the compiler may drop it; it is reported at info level);
- FXC307: the bound param's type does not fit the uniform's (float3 to a vec4, a surface to
  a sampler...); the value is not given to the uniform;
- FXC308: a uniform the program uses has no binding and no known semantic (gl_ built-ins
  are known, and so is a uniform named by a semantic of profiles/semantics.toml);
- FXC309: an attribute the vertex stage uses has no semantic fxc can feed;
- FXC317: a symbol bound twice to different values (the first one is used).

The result is target-independent: which value each uniform gets and where it comes from
(`{"param": sid}`, `{"scene": value, "param": sid}` when the param carries an engine
semantic, `{"literal": true}`, `{"unbound": true}`), and which COLLADA input feeds each
attribute. The per-target placement (block offsets, units, locations) happens later.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field, replace

from ..diagnostics import make
from ..glslang import Reflection
from ..model import (
    Diagnostic,
    Origin,
    Pass,
    PassScope,
    ResolvedParam,
    ResolvedSampler,
    Sampler,
    Surface,
    UniformBinding,
    Value,
)
from . import data
from .glsl_text import Decl, array_length
from .sources import StageSource, origin_at

# COLLADA value types → the GLSL types they can feed.
_SCALARS = {"float": "float", "half": "float", "fixed": "float", "int": "int",
            "bool": "bool"}
_VEC = {"float": "vec", "half": "vec", "fixed": "vec", "int": "ivec", "bool": "bvec"}
_SAMPLERS = {"sampler1D": ("sampler1D", "sampler1DShadow"), "sampler2D": ("sampler2D",
             "sampler2DShadow"), "sampler3D": ("sampler3D",), "samplerCUBE": ("samplerCube",),
             "samplerRECT": ("sampler2DRect", "sampler2DRectShadow"),
             "samplerDEPTH": ("sampler2DShadow", "sampler2D")}
_TYPE = re.compile(r"^(bool|int|float|half|fixed)([1-4])?(?:x([1-4]))?$")


def glsl_types(collada_type: str) -> tuple[str, ...]:
    """The GLSL types a COLLADA value type can be bound to (empty: none)."""
    if collada_type in _SAMPLERS:
        return _SAMPLERS[collada_type]
    m = _TYPE.match(collada_type)
    if not m:
        return ()
    base, rows, cols = m.group(1), m.group(2), m.group(3)
    if cols:  # COLLADA floatRxC has R rows and C columns; GLSL matCxR has C columns
        if base not in ("float", "half", "fixed"):
            return ()
        r, c = int(rows), int(cols)
        return (f"mat{c}",) if r == c else (f"mat{c}x{r}",)
    if not rows or rows == "1":
        return (_SCALARS[base],)
    return (f"{_VEC[base]}{rows}",)


def _base_type(t: str) -> str:
    return {"mat2x2": "mat2", "mat3x3": "mat3", "mat4x4": "mat4"}.get(t, t)


@dataclass(frozen=True)
class DeclaredUniform:
    """A uniform as the text declares it (one declarator), in the stages that declare it."""

    name: str
    type: str
    array: str
    stages: tuple[str, ...]
    block: str | None = None  # the user's uniform block, for block members
    init: str | None = None
    opaque: bool = False  # a sampler (or image): no block member, a unit/binding
    origin: Origin | None = None  # the declaration's file and line


@dataclass(frozen=True)
class BoundUniform:
    symbol: str
    type: str
    array_size: int | None
    stages: tuple[str, ...]
    active: bool
    source: dict
    value: list | None = None
    semantic: str | None = None
    param: str | None = None
    sampler: ResolvedSampler | None = None
    block: str | None = None
    init: str | None = None
    origin: Origin | None = None
    value_origin: Origin | None = None  # the declaration or setparam whose value won

    @property
    def opaque(self) -> bool:
        return self.type.startswith(("sampler", "isampler", "usampler"))


@dataclass(frozen=True)
class BoundAttribute:
    symbol: str
    type: str
    semantic: str | None  # the COLLADA input semantic (POSITION, TEXCOORD, ...)
    input_set: int
    how: str  # bind_attribute | bind_vertex_input | name
    effect_semantic: str | None = None


@dataclass(frozen=True)
class Analysis:
    uniforms: tuple[BoundUniform, ...]
    attributes: tuple[BoundAttribute, ...]
    units: dict[str, int] = field(default_factory=dict)  # sampler param sid → texture unit
    diagnostics: tuple[Diagnostic, ...] = ()


def declared_uniforms(decls: dict[str, list[Decl]], srcs: dict[str, StageSource]
                      ) -> list[DeclaredUniform]:
    """Every uniform the stages declare, vertex first, merged by name."""
    out: dict[str, DeclaredUniform] = {}
    for stage, items in decls.items():
        for d in items:
            if d.storage != "uniform":
                continue
            at = origin_at(srcs[stage], d.start) if stage in srcs else None
            if d.kind == "variable":
                for dec in d.declarators:
                    _merge(out, DeclaredUniform(dec.name, d.type, dec.array, (stage,),
                                                init=dec.init, origin=at,
                                                opaque=is_opaque(d.type)))
            elif d.kind == "block":
                for m in d.members:
                    for dec in m.declarators:
                        _merge(out, DeclaredUniform(dec.name, m.type, dec.array, (stage,),
                                                    block=d.name, origin=at))
    return list(out.values())


def is_opaque(glsl_type: str) -> bool:
    return bool(re.match(r"^[iu]?(sampler|image)", glsl_type))


def _merge(out: dict[str, DeclaredUniform], u: DeclaredUniform) -> None:
    old = out.get(u.name)
    if old is None:
        out[u.name] = u
    elif u.stages[0] not in old.stages:
        out[u.name] = DeclaredUniform(old.name, old.type, old.array, old.stages + u.stages,
                                      old.block, old.init or u.init, old.opaque, old.origin)


def _flat(value) -> list | None:
    if isinstance(value, Value):
        if value.type == "array":
            out: list = []
            for v in value.data:
                f = _flat(v)
                out += f or []
            return out
        return list(value.data)
    return None


def _value_type(value) -> str:
    if isinstance(value, Value):
        if value.type == "array" and value.data:
            return _value_type(value.data[0])
        return value.type
    if isinstance(value, Sampler):
        return value.type
    if isinstance(value, Surface):
        return "surface"
    return "nothing"


_LITERAL_ARRAY = re.compile(r"(?:\[\d+\])+")


def _symbol_key(symbol: str) -> str:
    return re.sub(r"\[0\]$", "", symbol)


@dataclass
class _Interface:
    """The program's uniforms as the binding phases read them: the text's declarations
    (corrected by reflection), the names glslang reports used, and the types it reflects."""

    declared: dict[str, DeclaredUniform]  # by name, declaration order, vertex first
    active: set[str]
    reflected: dict[str, tuple[str, int]]  # name → (GLSL type, array size)
    stages: tuple[str, ...]  # every stage with a text: a uniform only reflection sees


def analyse(ps: Pass, scope: PassScope, srcs: dict[str, StageSource],
            decls: dict[str, list[Decl]], reflections: dict[str, Reflection | None],
            vertex_inputs: dict[str, tuple[str | None, int | None]]) -> Analysis:
    """Bind every declared uniform and used attribute of one pass; see the module doc."""
    diags: list[Diagnostic] = []
    iface = _interface_of(decls, srcs, reflections, diags)
    bindings = _uniform_bindings(ps, diags)
    units = _texture_units(ps)
    uniforms = _bound_uniforms(iface, bindings, scope, diags)
    uniforms += _unbound_uniforms(iface, {u.symbol for u in uniforms}, ps.origin, diags)
    order = {name: k for k, name in enumerate(iface.declared)}  # declaration order, vertex first
    uniforms.sort(key=lambda u: order.get(u.symbol, len(order)))
    attributes = _attributes(ps, srcs, decls, reflections, vertex_inputs, diags)
    return Analysis(tuple(uniforms), tuple(attributes), units, tuple(diags))


def _interface_of(decls: dict[str, list[Decl]], srcs: dict[str, StageSource],
                  reflections: dict[str, Reflection | None],
                  diags: list[Diagnostic]) -> _Interface:
    """What the text declares, checked against what glslang reflects: the scan sees every
    `#if` alternative and cannot evaluate every array size; reflection settles both."""
    active, reflected = _reflected(reflections)
    iface = _Interface({u.name: u for u in declared_uniforms(decls, srcs)}, active, reflected,
                       tuple(decls))
    _reflected_types(iface)
    _reflected_sizes(iface, diags)
    return iface


def _reflected(reflections: dict[str, Reflection | None]
               ) -> tuple[set[str], dict[str, tuple[str, int]]]:
    """The uniforms and samplers glslang reports used, with the type (and array size) of the
    first stage that reports each; a block member under its instance name and as declared."""
    active: set[str] = set()
    reflected: dict[str, tuple[str, int]] = {}
    for refl in reflections.values():
        if refl is None:
            continue
        for u in refl.uniforms:
            keys = [_symbol_key(u.name)]
            if u.block and keys[0].startswith(f"{u.block}."):  # Block.member (an instance
                keys.append(keys[0][len(u.block) + 1:])  # name): the member as declared
            for key in keys:
                active.add(key)
                reflected.setdefault(key, (u.type, u.array_size))
        for s in refl.samplers:
            active.add(_symbol_key(s.name))
            reflected.setdefault(_symbol_key(s.name), (s.type, 1))
    return active, reflected


def _reflected_types(iface: _Interface) -> None:
    """`#if`/`#else` alternatives: the scan saw all of them, glslang the active one, whose
    type (outside a block) replaces the one the scan kept."""
    for name, u in list(iface.declared.items()):
        rtype = iface.reflected.get(name, ("", 0))[0]
        if rtype[:1].isalpha() and u.block is None and rtype != u.type:
            iface.declared[name] = replace(u, type=rtype)


def _reflected_sizes(iface: _Interface, diags: list[Diagnostic]) -> None:
    """A size glsl_text could not evaluate (FXC313): reflection's size where it has one
    (a warning: it leaves out unused trailing elements), an error where it has none."""
    for name, u in list(iface.declared.items()):
        if not u.array or _LITERAL_ARRAY.fullmatch(u.array):
            continue
        size = iface.reflected.get(name, (None, 0))[1]
        if size > 0 and u.array.count("[") == 1:
            iface.declared[name] = replace(u, array=f"[{size}]")
            diags.append(make("warning", "FXC313", f"uniform {u.type} {name}{u.array}: "
                              f"fxc cannot evaluate the array size; it uses glslang's "
                              f"reflection, {size}, which leaves out unused trailing "
                              "elements; write the size as a number", u.origin))
        else:
            diags.append(make("error", "FXC313", f"uniform {u.type} {name}{u.array}: fxc "
                              "cannot evaluate the array size (and glslang reports none "
                              "for an unused uniform); write the size as a number",
                              u.origin))


def _uniform_bindings(ps: Pass, diags: list[Diagnostic]) -> dict[str, UniformBinding]:
    """One binding per symbol: shader-level (1.4.1 <bind>, 1.5 per-shader) then
    program-level (1.5); the first one wins, a different second one is FXC317."""
    bindings: dict[str, UniformBinding] = {}
    for b in [*(b for sh in ps.shaders for b in sh.bindings), *ps.bindings]:
        old = bindings.get(b.symbol)
        if old is None:
            bindings[b.symbol] = b
        elif (old.param, old.value) != (b.param, b.value):
            diags.append(make("warning", "FXC317", f"uniform {b.symbol!r} is bound twice "
                              f"(line {old.origin.line if old.origin else '?'} and here); the "
                              "first binding is used", b.origin))
    return bindings


def _texture_units(ps: Pass) -> dict[str, int]:
    """The texture unit each sampler param gets from the pass's texture states (the first
    state that names it)."""
    units: dict[str, int] = {}
    for st in ps.states:
        if st.name.startswith("texture") and not st.name.endswith("_enable") and \
                st.params.get("value") and st.index is not None:
            units.setdefault(st.params["value"], st.index)
    return units


def _bound_uniforms(iface: _Interface, bindings: dict[str, UniformBinding], scope: PassScope,
                    diags: list[Diagnostic]) -> list[BoundUniform]:
    """The uniforms the effect binds, in binding order, each given its bound value."""
    uniforms: list[BoundUniform] = []
    for sym, b in bindings.items():
        decl = _bound_declaration(iface, sym, b, diags)
        if decl is not None:
            uniforms.append(_bind(decl, b, scope, decl.name in iface.active, diags))
    return uniforms


def _bound_declaration(iface: _Interface, sym: str, b: UniformBinding,
                       diags: list[Diagnostic]) -> DeclaredUniform | None:
    """The declaration a binding names (by name or as Block.member), else the one reflection
    implies; None, and FXC306, where the program has no such uniform. A declared but unused
    one is FXC306 at info level: the compiler may drop it."""
    key = _symbol_key(sym)
    decl = iface.declared.get(key) or next((u for u in iface.declared.values()
                                            if u.block and f"{u.block}.{u.name}" == key), None)
    if decl is None and key not in iface.active:
        diags.append(make("warning", "FXC306", f"binding names uniform {sym!r}, which the "
                          "program does not declare; the binding is ignored", b.origin))
        return None
    if decl is None:  # declared in a way fxc's scan does not see (a macro): reflection
        rtype, size = iface.reflected[key]
        decl = DeclaredUniform(key, rtype, f"[{size}]" if size > 1 else "",
                               iface.stages, opaque=rtype.startswith("sampler"))
    if decl.name not in iface.active:
        diags.append(make("info", "FXC306", f"uniform {sym!r} is declared but not used by "
                          "the program; its binding is kept in the manifest", b.origin))
    return decl


def _unbound_uniforms(iface: _Interface, bound: set[str], where: Origin | None,
                      diags: list[Diagnostic]) -> list[BoundUniform]:
    """The declared uniforms no binding names: a scene value where the name is a known
    semantic, else unbound (FXC308 where the program uses it)."""
    uniforms: list[BoundUniform] = []
    for name, decl in iface.declared.items():
        if name in bound:
            continue
        scene = data.scene_value(name)
        is_active = name in iface.active
        if scene is not None:
            src: dict = {"scene": scene, "semantic_from": "name"}
        else:
            src = {"unbound": True}
            if is_active:
                diags.append(make("warning", "FXC308", f"uniform {decl.type} {name} is used "
                                  "but has no binding and no known semantic; it keeps its "
                                  "initial value (zero unless the shader initialises it)",
                                  decl.origin or where))
        uniforms.append(BoundUniform(name, decl.type, array_length(decl.array), decl.stages,
                                     is_active, src, block=decl.block, init=decl.init,
                                     origin=decl.origin))
    return uniforms


def _bind(decl: DeclaredUniform, b: UniformBinding, scope: PassScope, active: bool,
          diags: list[Diagnostic]) -> BoundUniform:
    common = dict(symbol=decl.name, type=decl.type, array_size=array_length(decl.array),
                  stages=decl.stages, active=active, block=decl.block, init=decl.init,
                  origin=b.origin)
    if b.param is not None:
        p: ResolvedParam | None = scope.params.get(b.param)
        if p is None:
            diags.append(make("error", "FXC030", f"binding of {decl.name!r}: param "
                              f"{b.param!r} names no newparam in any enclosing scope",
                              b.origin))
            return BoundUniform(**common, source={"unbound": True, "param": b.param})
        value, semantic = p.value, p.semantic
        source: dict = {"param": b.param}
        scene = data.scene_value(semantic)
        if scene is not None:
            source["scene"] = scene
        sampler = scope.samplers.get(b.param) if isinstance(value, Sampler) else None
    else:
        p = None
        value, semantic, source = b.value, None, {"literal": True}
        sampler = scope.samplers.get(f"bind:{b.symbol}") if isinstance(value, Sampler) \
            else None
    vtype = _value_type(value)
    want = _base_type(re.sub(r"\[.*", "", decl.type))
    if want not in glsl_types(vtype) and not (value is None and "scene" in source):
        what = f"param {b.param!r}" if b.param else "the literal"
        holds = "no value fxc could read" if vtype == "nothing" else f"a {vtype}"
        diags.append(make("error", "FXC307", f"uniform {decl.type} {decl.name} is bound to "
                          f"{what}, which holds {holds}; the value is not used", b.origin))
        return BoundUniform(**common, source={**source, "mismatch": vtype}, semantic=semantic,
                            param=b.param)
    values = _flat(value)
    n = array_length(decl.array)
    if n is not None and isinstance(value, Value) and value.type == "array" and \
            len(value.data) > n:
        diags.append(make("warning", "FXC307", f"uniform {decl.name}{decl.array} is bound to "
                          f"{len(value.data)} values; the first {n} are used", b.origin))
    return BoundUniform(**common, source=source, value=values, semantic=semantic,
                        param=b.param, sampler=sampler,
                        value_origin=p.origin if p is not None else b.origin)


_DIGITS = "0123456789"


@functools.cache
def _attribute_semantics() -> dict[str, str]:
    return {data.semantic_key(k): v for k, v in data.semantics()["attribute"].items()}


def geometry_semantic(word: str) -> tuple[str, int] | None:
    r"""A COLLADA input semantic and set from an effect-side word (TEXCOORD1, NORMAL...).

    The trailing digits are split off with rstrip, not a regex: `^(.*?)(\d+)$` backtracked
    quadratically, and a fuzzed 20,000-digit semantic took 8 s."""
    table = _attribute_semantics()
    key = data.semantic_key(word)
    if key in table:
        return table[key], 0
    stem = key.rstrip(_DIGITS)
    digits = key[len(stem):].lstrip("0") or "0"  # TEXCOORD7777... or 0000...1:
    if stem != key and stem in table and len(digits) <= 9:  # int() refuses 4,300+ digits
        return table[stem], int(digits)
    return None


def _shown(word: str, most: int = 64) -> str:
    """A word from the document as a message quotes it: at most `most` characters."""
    return repr(word) if len(word) <= most else repr(word[:most]) + f"... ({len(word)} chars)"


def _attributes(ps: Pass, srcs: dict[str, StageSource], decls: dict[str, list[Decl]],
                reflections: dict[str, Reflection | None],
                vertex_inputs: dict[str, tuple[str | None, int | None]],
                diags: list[Diagnostic]) -> list[BoundAttribute]:
    declared: dict[str, str] = {}
    at: dict[str, Origin | None] = {}
    for d in decls.get("vertex", []):
        if d.kind == "variable" and d.storage in ("attribute", "in"):
            for dec in d.declarators:
                declared[dec.name] = d.type
                at[dec.name] = origin_at(srcs["vertex"], d.start) if "vertex" in srcs \
                    else None
    refl = reflections.get("vertex")
    used = [v.name for v in refl.inputs if not v.name.startswith("gl_")] if refl else \
        list(declared)
    explicit = {a.symbol: a for a in ps.attributes}
    for sym, a in explicit.items():
        if sym not in declared and sym not in used:
            diags.append(make("warning", "FXC306", f"<bind_attribute symbol={sym!r}> names an "
                              "attribute the vertex shader does not declare", a.origin))
    out = []
    for name in [*used, *(n for n in declared if n not in used)]:
        a = explicit.get(name)
        effect_sem = (a.semantic if a is not None and a.semantic else
                      re.sub(r"^(gl_|sv_)", "", name))
        how = "bind_attribute" if a is not None and a.semantic else "name"
        hit: tuple[str, int] | None = None
        vi = vertex_inputs.get(effect_sem)
        if vi is not None and vi[0]:
            hit = (geometry_semantic(vi[0]) or (vi[0], 0))[0], vi[1] or 0
            how = "bind_vertex_input"
        else:
            hit = geometry_semantic(effect_sem)
        if hit is None and name in used:
            diags.append(make("warning", "FXC309", f"attribute {declared.get(name, '')} "
                              f"{name} has no semantic: no <bind_attribute>, no "
                              f"<bind_vertex_input semantic={_shown(effect_sem)}>, and the "
                              "name is "
                              "no COLLADA input semantic; the engine feeds zeros",
                              a.origin if a is not None else at.get(name) or ps.origin))
        out.append(BoundAttribute(name, declared.get(name, "vec4"), hit[0] if hit else None,
                                  hit[1] if hit else 0, how, effect_sem))
    return out
