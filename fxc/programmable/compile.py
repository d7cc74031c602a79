"""profile_GLSL / profile_GLES2 materials × targets → the manifest's pass entries.

Per pass, in order:

1. each stage's source is assembled from its pieces with `#line` directives (`sources`);
2. glslang compiles it in the effect's own language — GLSL ES 1.00 for profile_GLES2, the
   `#version` of the text (default 1.10) for profile_GLSL — so the author's errors are
   reported at the `.dae` line (FXC304) and the reflection says what the program uses;
3. the bindings are checked against that reflection (`bindings`), the render states
   turned into the target's state block (`states`);
4. the text is carried over as written (profile_GLES2 on gles2) or rewritten for the
   target (`crosscompile`), compiled again (SPIR-V plus spirv-val for vulkan; errors
   there are FXC314, still mapped to the `.dae`), and written like every other shader
   (`fxc.passes.build_stage`, the generator's too): `shaders/<hash>.<target>.<vert|frag>`,
   identical text shared.

Every glslang run goes through `fxc.glslang`'s cache and is prefetched in parallel, in
two rounds (the users' texts, then the targets'), so a batch costs little more than its
distinct texts. The pass is built as `fxc.passes` types, the generator's, so it has the
profile_COMMON shape (`sid`, `stages`, `uniforms`, `blocks`, `samplers`, `attributes`,
`outputs`, `states`, `requires`) by construction, plus its `HandWritten` part (`bindings`,
`varyings`, `builtins`, `renamed`, `source_language`, `evaluate`) and, per uniform and
sampler, its `Declared` one; docs/programmable.md has them. The sampler states and their
FXC111/FXC121, the stage files and the FXC105 check are `fxc.passes`' too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .. import glslang
from ..diagnostics import make
from ..model import (
    DEFAULT_SAMPLER_STATES,
    PROGRAMMABLE_PROFILES,
    Diagnostic,
    Pass,
    ResolvedMaterial,
)
from ..passes import (
    AttributeInfo,
    BlockInfo,
    Declared,
    HandWritten,
    OutputInfo,
    PassInfo,
    SamplerInfo,
    SamplerValues,
    StageFile,
    UniformInfo,
    Write,
    build_stage,
    cross_check,
    image_json,
    target_sampler_states,
)
from ..targets import Target
from . import crosscompile, sources
from .bindings import Analysis, BoundUniform, analyse
from .glsl_text import global_declarations
from .states import plan_states

Emit = Write  # (relative path, bytes, diagnostics) → written


def handles(material: ResolvedMaterial) -> bool:
    """Whether a (target's variant of a) material goes through this path."""
    return material.program is not None and material.profile in PROGRAMMABLE_PROFILES


@dataclass(frozen=True)
class SourceLanguage:
    """The effect's own language, as `fxc.glslang` wants a target: name, arguments."""

    name: str
    glslang_args: tuple[str, ...] = ()
    spirv: bool = False

    @property
    def description(self) -> str:
        return self.name


def _language(src: sources.StageSource) -> SourceLanguage:
    if src.es:
        return SourceLanguage(f"GLSL ES {src.version // 100}.{src.version % 100:02d}")
    prof = f" {src.profile}" if src.profile else ""
    return SourceLanguage(f"GLSL {src.version // 100}.{src.version % 100:02d}{prof}")


@dataclass
class _Pass:
    """The target-independent work of one pass (shared by a material's targets)."""

    ps: Pass
    index: int
    srcs: dict[str, sources.StageSource] = field(default_factory=dict)
    checks: dict[str, str] = field(default_factory=dict)  # stage → text in its own language
    diags: list[Diagnostic] = field(default_factory=list)
    ok: bool = True
    analysis: Analysis | None = None


@dataclass
class _Material:
    material: ResolvedMaterial
    passes: list[_Pass]


def _prepare(m: ResolvedMaterial) -> _Material:
    prog = m.program
    assert prog is not None
    out = []
    for k, ps in enumerate(prog.technique.passes):
        p = _Pass(ps, k)
        if not ps.shaders and m.id is None:  # a stub <pass/> of an effect no material uses
            p.diags.append(make("warning", "FXC027", f"pass {ps.sid!r} has no shaders; no "
                                "material uses its technique, so it is skipped",
                                ps.origin or m.origin))
            p.ok = False
            out.append(p)
            continue
        seen: set[str] = set()
        for sh in ps.shaders:
            stage = sources.STAGE_NAMES.get(sh.stage.upper())
            if stage is None:
                p.diags.append(make("error", "FXC302", f"<shader stage={sh.stage!r}>: fxc "
                                    "compiles vertex and fragment shaders only", sh.origin))
                p.ok = False
                continue
            if stage in seen:
                p.diags.append(make("error", "FXC302", f"pass {ps.sid!r} has two {stage} "
                                    "shaders; the first one is used", sh.origin))
                continue
            seen.add(stage)
            if sh.entry and sh.entry != "main":
                p.diags.append(make("warning", "FXC303", f"entry point {sh.entry!r}: GLSL "
                                    "always starts at main()", sh.origin))
            src = sources.assemble(sh, prog.profile.code, prog.profile.kind, p.diags)
            if src is None:
                p.ok = False
                continue
            p.srcs[stage] = src
            p.checks[stage] = sources.render(src, src.version_line())
        for stage in ("vertex", "fragment"):
            if stage not in seen:
                p.diags.append(make("error", "FXC302", f"pass {ps.sid!r} has no {stage} "
                                    "shader", ps.origin or m.origin))
                p.ok = False
        out.append(p)
    return _Material(m, out)


def _user_name(name: str, back: dict[str, str]) -> str:
    """A name a message gives (`f(` for a function) as the user's text spells it."""
    base = name.removesuffix("(")
    return back.get(base, base) + name[len(base):]


def _map(msgs, src: sources.StageSource, generated: str, code_error: str, what: str,
         renamed: dict[str, str] | None = None) -> list[Diagnostic]:
    """glslang's messages on a stage's text (the user's, or the rewrite for a target, whose
    `renamed` maps user symbols to the names written) at the document's lines. Only on
    the user's own text (`renamed` None) is the #version the user's."""
    back = {new: old for old, new in (renamed or {}).items()}
    out = []
    for msg in msgs:
        names = tuple(_user_name(n, back) for n in sources.link_names(msg.text, msg.detail))
        at = sources.where(src, msg.string, msg.line, generated, names,
                           about_version=renamed is None and sources.about_version(msg.text))
        if msg.severity == "error":
            out.append(make("error", code_error, f"glslang ({what}, {src.stage}): {msg.text}",
                            at))
        else:
            out.append(make("warning" if code_error == "FXC304" else "info", "FXC305",
                            f"glslang ({what}, {src.stage}): {msg.text}", at))
    return out


def _check(p: _Pass, m: ResolvedMaterial) -> None:
    """Round 1 results: the users' texts in their own language, then the bindings."""
    reflections = {}
    for stage, text in p.checks.items():
        src = p.srcs[stage]
        lang = _language(src)
        res = glslang.compile_stage(text, stage, lang)
        p.diags += list(res.problems)
        p.diags += _map(res.messages, src, "<fxc>", "FXC304", lang.name)
        if not res.ok:
            p.ok = False
        reflections[stage] = res.reflection
    if not p.ok or m.program is None:
        return
    decls = {s: global_declarations(src.body) for s, src in p.srcs.items()}
    scope = m.program.passes[p.index]
    p.analysis = analyse(p.ps, scope, p.srcs, decls, reflections, m.vertex_inputs)
    p.diags += list(p.analysis.diagnostics)


def _translate(p: _Pass, m: ResolvedMaterial, t: Target) -> crosscompile.Translation:
    assert p.analysis is not None
    carry = m.profile == "GLES2" and t.name == "gles2"
    return crosscompile.translate(p.srcs, p.analysis, t, rewrite=not carry)


def compile_jobs(jobs: list[tuple[object, ResolvedMaterial, Target]], emit: Emit
                 ) -> dict[object, tuple[dict, list[Diagnostic]]]:
    """Compile every (key, material variant, target) job; returns key → (entry, diags).

    `entry` is the manifest's `targets[<target>]` object: `technique` (profile, technique,
    reason) and `passes`. Diagnostics about the effect's own text come with every job of
    that material; the caller reports each once per document.
    """
    prepared: dict[int, _Material] = {}
    for _key, m, _t in jobs:
        if id(m.program) not in prepared:
            prepared[id(m.program)] = _prepare(m)
    glslang.prefetch((text, stage, _language(p.srcs[stage]))
                     for pm in prepared.values() for p in pm.passes
                     for stage, text in p.checks.items())
    for pm in prepared.values():
        for p in pm.passes:
            if p.ok:
                _check(p, pm.material)
    plans: dict[tuple[int, str], list[crosscompile.Translation | None]] = {}
    for _key, m, t in jobs:
        pm = prepared[id(m.program)]
        plans[id(m.program), t.name] = [
            _translate(p, m, t) if p.ok and p.analysis is not None else None
            for p in pm.passes]
    glslang.prefetch((text, stage, t) for _key, m, t in jobs
                     for tr in plans[id(m.program), t.name] if tr is not None
                     for stage, text in tr.texts.items()
                     if stage not in tr.blocked)
    out: dict[object, tuple[dict, list[Diagnostic]]] = {}
    for key, m, t in jobs:
        pm = prepared[id(m.program)]
        diags: list[Diagnostic] = []
        passes = []
        for p, tr in zip(pm.passes, plans[id(m.program), t.name]):
            diags += p.diags
            if tr is None:
                continue
            entry, pdiags = _pass_entry(p, m, t, tr, emit)
            diags += pdiags
            if entry is not None:
                passes.append(entry)
        out[key] = ({"technique": {"profile": m.profile, "technique": m.technique,
                                   "reason": m.technique_reason},
                     "passes": passes}, diags)
    return out


def _stage_files(p: _Pass, t: Target, tr: crosscompile.Translation, emit: Emit,
                 diags: list[Diagnostic]) -> tuple[dict[str, StageFile], dict]:
    """Each stage's file (`fxc.passes.build_stage`, as the generator's), glslang's
    messages on the target's text mapped back to the document's lines (FXC314)."""
    stages: dict[str, StageFile] = {}
    reflections: dict = {}
    for stage, text in tr.texts.items():
        if stage in tr.blocked:
            continue
        src = p.srcs[stage]

        def messages(res: glslang.CompileOutcome, rel: str,
                     src: sources.StageSource = src) -> list[Diagnostic]:
            return _map(res.messages, src, rel, "FXC314", t.description, tr.renamed)

        file, refl, sdiags = build_stage(text, stage, t, emit, messages, trusted=False)
        diags += sdiags
        if file is not None:
            stages[stage] = file
            reflections[stage] = refl
    return stages, reflections


def _pass_entry(p: _Pass, m: ResolvedMaterial, t: Target, tr: crosscompile.Translation,
                emit: Emit) -> tuple[dict | None, list[Diagnostic]]:
    """The manifest's entry of one pass on one target (None: a stage did not compile)."""
    assert p.analysis is not None and m.program is not None
    diags = list(tr.diagnostics)
    stages, refl = _stage_files(p, t, tr, emit, diags)
    if set(stages) != {"vertex", "fragment"}:
        return None, diags
    block = plan_states(p.ps.states, m.program.passes[p.index], t)
    diags += list(block.diagnostics)
    requires = list(block.requires)  # and what the samplers' states need (FXC121)
    parts = _Parts(p, t, tr, _Reflected(refl), requires)
    for u in p.analysis.uniforms:
        parts.add(u)
    diags += parts.diags
    info = PassInfo(
        sid=p.ps.sid, stages=stages, uniforms=tuple(parts.uniforms),
        blocks=tuple(parts.blocks + list(parts.user_blocks.values())),
        samplers=tuple(parts.samplers), attributes=_attributes(tr), outputs=_outputs(tr),
        states=block.manifest(t), requires=tuple(requires),
        hand_written=HandWritten(
            varyings=tuple(tr.varyings), bindings=tuple(parts.bindings + _attribute_bindings(tr)),
            builtins={s: b for s, b in tr.builtins.items() if b}, renamed=tr.renamed,
            source_language={s: _language(src).name for s, src in p.srcs.items()},
            evaluate=p.ps.evaluate))
    for stage, file in stages.items():
        if refl[stage] is not None:
            diags += cross_check(info, stage, refl[stage], t, file.source)
    return info.to_json(), diags


class _Reflected:
    """Both stages' reflections by name, first stage first: asked once per uniform, so an
    index (Reflection.uniform is a linear search: 20,000 uniforms were quadratic)."""

    def __init__(self, refl: dict) -> None:
        self.uniforms: dict = {}
        self.blocks: dict = {}
        for r in refl.values():
            if r is not None:
                for u in r.uniforms:
                    self.uniforms.setdefault(u.name, u)
                for b in r.blocks:
                    self.blocks.setdefault(b.name, b)

    def member(self, name: str, block: str | None = None):
        """A uniform's reflection; a block with an instance name reflects its members as
        Block.member."""
        for key in (name, f"{block}.{name}") if block else (name,):
            if key in self.uniforms:
                return self.uniforms[key]
        return None

    def size(self, block: str) -> int | None:
        b = self.blocks.get(block)
        return b.size if b is not None else None


class _Parts:
    """A hand-written pass's uniforms, blocks, samplers and bindings, one analysed uniform
    at a time (`add`), as `fxc.passes` types; FXC111/FXC121 in `diags`."""

    def __init__(self, p: _Pass, t: Target, tr: crosscompile.Translation, ix: _Reflected,
                 requires: list[str]) -> None:
        self.t, self.tr, self.ix, self.requires = t, tr, ix, requires
        self.uniforms: list[UniformInfo] = []
        self.blocks: list[BlockInfo] = []
        self.user_blocks: dict[str, BlockInfo] = {}
        self.samplers: list[SamplerInfo] = []
        self.bindings: list[dict] = []
        self.diags: list[Diagnostic] = []
        self.pb = tr.params_block
        self.in_params = frozenset(self.pb["members"]) if self.pb is not None else frozenset()
        if tr.engine_block is not None:
            self._engine_block(tr.engine_block)
        if self.pb is not None and self.pb["members"]:
            assert p.analysis is not None
            declared_in = {s for u in p.analysis.uniforms if u.symbol in self.in_params
                           for s in u.stages}
            used = tuple(s for s in ("vertex", "fragment") if s in p.srcs and s in declared_in)
            self.blocks.append(BlockInfo(self.pb["name"], used[0], ix.size(self.pb["name"]),
                                         self.pb["set"], self.pb["binding"], stages=used))

    def _engine_block(self, eb: dict) -> None:
        from . import data

        self.blocks.append(BlockInfo(eb["name"], eb["stages"][0], self.ix.size(eb["name"]),
                                     eb["set"], eb["binding"], stages=tuple(eb["stages"])))
        for mem in data.interface()[eb["name"]]["members"]:
            r = self.ix.member(mem["name"])
            self.uniforms.append(UniformInfo(
                mem["name"], mem["type"], eb["name"], r.offset if r else None,
                source={"scene": mem["scene"]}, semantic=mem["semantic"]))

    def add(self, u: BoundUniform) -> None:
        name = self.tr.renamed.get(u.symbol, u.symbol)
        if u.opaque:
            self._sampler(u, name)
        else:
            self._uniform(u, name)

    def _sampler(self, u: BoundUniform, name: str) -> None:
        where = self.tr.samplers.get(u.symbol, {})
        rs = u.sampler
        states = rs.states if rs is not None else DEFAULT_SAMPLER_STATES  # the 1.5 defaults
        mapped, diags = target_sampler_states(
            self.t, states, name=(rs.sid if rs is not None else None) or name,
            origin=(rs.origin if rs is not None else None) or u.origin,
            requires=self.requires)
        self.diags += diags
        self.samplers.append(SamplerInfo(
            name, u.type, rs.type if rs else None, where.get("unit"), where.get("set"),
            where.get("binding"),
            values=SamplerValues(rs.sid if rs else None, image_json(rs.image if rs else None),
                                 states.to_json(), mapped),
            declared=Declared(u.symbol, tuple(u.stages), u.active), param=u.param,
            source=u.source))
        if u.param is not None or "literal" in u.source:
            self.bindings.append({"symbol": u.symbol, "name": name, "kind": "sampler",
                                  **_origin_of(u.source), "unit": where.get("unit"),
                                  "set": where.get("set"), "binding": where.get("binding")})

    def _uniform(self, u: BoundUniform, name: str) -> None:
        pb = self.pb if u.symbol in self.in_params else None  # moved into FxParams
        blk = pb["name"] if pb is not None else u.block
        r = self.ix.member(name, u.block) if blk else None
        uni = UniformInfo(
            name, u.type, blk or None, r.offset if r is not None else None,
            array_size=u.array_size or None, source=u.source, semantic=u.semantic or None,
            value=None if u.value is None else tuple(u.value),
            declared=Declared(u.symbol, tuple(u.stages), u.active),
            value_from=(u.value_origin.to_json() if u.value is not None
                        and u.value_origin is not None else None),
            initializer=u.init)
        self.uniforms.append(uni)
        if u.block and u.block not in self.user_blocks:
            self.user_blocks[u.block] = self._user_block(u.block, u.stages)
        if u.param is not None or "literal" in u.source:
            self.bindings.append({"symbol": u.symbol, "name": name, "kind": "uniform",
                                  **_origin_of(u.source), "block": blk,
                                  "offset": uni.offset,
                                  "set": pb["set"] if pb is not None else None,
                                  "binding": pb["binding"] if pb is not None else None})

    def _user_block(self, name: str, stages: tuple[str, ...]) -> BlockInfo:
        """A block of the user's text: its set and binding as the text gives them, else
        what fxc wrote (`Translation.block_bindings`)."""
        info = self.ix.blocks.get(name)
        chosen = self.tr.block_bindings.get(name, (None, None))
        return BlockInfo(name, stages[0], info.size if info else None,
                         info.set if info and info.set is not None else chosen[0],
                         info.binding if info and info.binding is not None else chosen[1],
                         stages=tuple(stages))


def _attributes(tr: crosscompile.Translation) -> tuple[AttributeInfo, ...]:
    return tuple(AttributeInfo(a["name"], a["type"], a["location"], a["semantic"],
                               a["input_set"], symbol=a["symbol"]) for a in tr.attributes)


def _outputs(tr: crosscompile.Translation) -> tuple[OutputInfo, ...]:
    return tuple(OutputInfo(o["name"], o["location"], o.get("index"),
                            "blend_factor" if o.get("index") == 1 else "color")
                 for o in tr.outputs)


def _attribute_bindings(tr: crosscompile.Translation) -> list[dict]:
    return [{"symbol": a["symbol"], "name": a["name"], "kind": "attribute",
             "semantic": a["semantic"], "input_set": a["input_set"],
             "location": a["location"]} for a in tr.attributes if a["symbol"] is not None]


def _origin_of(source: dict) -> dict:
    if "param" in source:
        return {"param": source["param"]}
    return {"literal": True}
