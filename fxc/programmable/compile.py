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
   there are FXC314, still mapped to the `.dae`), and written like every other shader:
   `shaders/<hash>.<target>.<vert|frag>`, identical text shared.

Every glslang run goes through `fxc.glslang`'s cache and is prefetched in parallel, in
two rounds (the users' texts, then the targets'), so a batch costs little more than its
distinct texts. The pass entry has the profile_COMMON shape (`sid`, `stages`, `uniforms`,
`blocks`, `samplers`, `attributes`, `outputs`, `states`, `requires`) plus `bindings`,
`varyings`, `builtins`, `renamed` and `source_language`; docs/programmable.md has them.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, field

from .. import glslang
from ..diagnostics import make
from ..model import (
    DEFAULT_SAMPLER_STATES,
    PROGRAMMABLE_PROFILES,
    Diagnostic,
    Origin,
    Pass,
    ResolvedMaterial,
)
from ..targets import Target
from . import crosscompile, sources
from .bindings import Analysis, analyse
from .glsl_text import global_declarations
from .states import plan_states

Emit = Callable[[str, bytes, list], None]  # (relative path, bytes, diagnostics) → written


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
    `renamed` maps user symbols to the names written) at the document's lines."""
    back = {new: old for old, new in (renamed or {}).items()}
    out = []
    for msg in msgs:
        names = tuple(_user_name(n, back) for n in sources.link_names(msg.text, msg.detail))
        at = sources.where(src, msg.string, msg.line, generated, names)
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
                 diags: list[Diagnostic]) -> tuple[dict, dict]:
    stages: dict[str, dict] = {}
    reflections: dict = {}
    for stage, text in tr.texts.items():
        if stage in tr.blocked:
            continue
        ext = glslang.STAGES[stage]
        digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
        rel = f"shaders/{digest}.{t.name}.{ext}"
        res = glslang.compile_stage(text, stage, t)
        diags += [d if d.file else make(d.severity, d.code, d.message, file=rel)
                  for d in res.problems]
        diags += _map(res.messages, p.srcs[stage], rel, "FXC314", t.description,
                      tr.renamed)
        if not res.ok:
            continue
        emit(rel, text.encode("utf-8"), diags)
        entry = {"source": rel}
        if t.spirv and res.spirv is not None:
            ok, vdiags = glslang.validate_spirv(res.spirv, file=rel + ".spv")
            diags += vdiags
            emit(rel + ".spv", res.spirv, diags)
            entry["spirv"] = rel + ".spv"
        stages[stage] = entry
        reflections[stage] = res.reflection
    return stages, reflections


def _pass_entry(p: _Pass, m: ResolvedMaterial, t: Target, tr: crosscompile.Translation,  # noqa: C901
                emit: Emit) -> tuple[dict | None, list[Diagnostic]]:
    assert p.analysis is not None and m.program is not None
    diags = list(tr.diagnostics)
    stages, refl = _stage_files(p, t, tr, emit, diags)
    if set(stages) != {"vertex", "fragment"}:
        return None, diags
    scope = m.program.passes[p.index]
    block = plan_states(p.ps.states, scope, t)
    diags += list(block.diagnostics)
    requires = list(block.requires)

    # name -> reflected uniform/block, first stage first: asked once per uniform, so an
    # index (Reflection.uniform is a linear search: 20,000 uniforms were quadratic)
    by_name: dict = {}
    by_block: dict = {}
    for r in refl.values():
        if r is not None:
            for u in r.uniforms:
                by_name.setdefault(u.name, u)
            for b in r.blocks:
                by_block.setdefault(b.name, b)

    def member(name: str, block: str | None = None):
        # a block with an instance name reflects its members as Block.member
        for key in (name, f"{block}.{name}") if block else (name,):
            if key in by_name:
                return by_name[key]
        return None

    def block_info(name: str):
        return by_block.get(name)

    uniforms, blocks, samplers, bindings = [], [], [], []
    if tr.engine_block is not None:
        from . import data
        eb = tr.engine_block
        info = block_info(eb["name"])
        blocks.append({"name": eb["name"], "stage": eb["stages"][0], "stages": eb["stages"],
                       "size": info.size if info else None, "set": eb["set"],
                       "binding": eb["binding"], "layout": "std140"})
        for mem in data.interface()[eb["name"]]["members"]:
            r = member(mem["name"])
            uniforms.append({"name": mem["name"], "type": mem["type"], "block": eb["name"],
                             "offset": r.offset if r else None,
                             "source": {"scene": mem["scene"]}, "semantic": mem["semantic"]})
    pb = tr.params_block
    in_block = frozenset(pb["members"]) if pb is not None else frozenset()
    if pb is not None and pb["members"]:
        info = block_info(pb["name"])
        declared_in = {s for u in p.analysis.uniforms if u.symbol in in_block
                       for s in u.stages}
        used = [s for s in ("vertex", "fragment") if s in p.srcs and s in declared_in]
        blocks.append({"name": pb["name"], "stage": used[0], "stages": used,
                       "size": info.size if info else None, "set": pb["set"],
                       "binding": pb["binding"], "layout": "std140"})
    user_blocks: dict[str, dict] = {}
    sampler_index = 0
    base = DEFAULT_SAMPLER_STATES  # for a sampler nothing binds: the 1.5 defaults
    for u in p.analysis.uniforms:
        name = tr.renamed.get(u.symbol, u.symbol)
        if u.opaque:
            where = tr.samplers.get(u.symbol, {})
            rs = u.sampler
            states = rs.states if rs is not None else base
            mapped, issues = t.sampler_states(states)
            for issue in issues:
                if issue.kind == "requires":
                    if issue.used not in requires:
                        requires.append(issue.used)
                    diags.append(make("info", "FXC121", f"sampler {name}: {issue.state} "
                                      f"{issue.wanted} needs {issue.used} on {t.name}",
                                      rs.origin if rs else u.origin))
                else:
                    diags.append(make("warning", "FXC111", f"sampler {name}: {issue.state} "
                                      f"{issue.wanted} is not supported by {t.description}; "
                                      f"{issue.used} used instead", rs.origin if rs else
                                      u.origin))
            img = rs.image if rs is not None else None
            image = None if img is None else {"id": img.id, "uri": img.uri, "path": img.path,
                                              "exists": img.exists, "embedded": img.embedded}
            entry = {"name": name, "symbol": u.symbol, "type": u.type,
                     "collada_type": rs.type if rs else None, "unit": where.get("unit"),
                     "set": where.get("set"), "binding": where.get("binding"),
                     "sid": rs.sid if rs else None, "param": u.param, "image": image,
                     "collada_states": states.to_json(), "states": mapped,
                     "stages": list(u.stages), "active": u.active, "source": u.source}
            samplers.append(entry)
            sampler_index += 1
            if u.param is not None or "literal" in u.source:
                bindings.append({"symbol": u.symbol, "name": name, "kind": "sampler",
                                 **_origin_of(u.source), "unit": where.get("unit"),
                                 "set": where.get("set"), "binding": where.get("binding")})
            continue
        in_params = u.symbol in in_block
        blk = pb["name"] if in_params else u.block
        r = member(name, u.block) if blk else None
        entry = {"name": name, "symbol": u.symbol, "type": u.type, "source": u.source,
                 "stages": list(u.stages), "active": u.active}
        if blk:
            entry["block"] = blk
            entry["offset"] = r.offset if r is not None else None
        if u.array_size:
            entry["array_size"] = u.array_size
        if u.semantic:
            entry["semantic"] = u.semantic
        if u.value is not None:
            entry["value"] = u.value
            if u.value_origin is not None:
                entry["value_from"] = u.value_origin.to_json()
        if u.init is not None:
            entry["initializer"] = u.init
        uniforms.append(entry)
        if u.block and u.block not in user_blocks:
            info = block_info(u.block)
            chosen = tr.block_bindings.get(u.block, (None, None))  # what fxc wrote
            user_blocks[u.block] = {"name": u.block, "stage": u.stages[0],
                                    "stages": list(u.stages),
                                    "size": info.size if info else None,
                                    "set": info.set if info and info.set is not None
                                    else chosen[0],
                                    "binding": info.binding if info and info.binding
                                    is not None else chosen[1],
                                    "layout": "std140"}
        if u.param is not None or "literal" in u.source:
            bindings.append({"symbol": u.symbol, "name": name, "kind": "uniform",
                             **_origin_of(u.source), "block": blk,
                             "offset": entry.get("offset"),
                             "set": pb["set"] if in_params else None,
                             "binding": pb["binding"] if in_params else None})
    blocks += list(user_blocks.values())
    for a in tr.attributes:
        if a["symbol"] is not None:
            bindings.append({"symbol": a["symbol"], "name": a["name"], "kind": "attribute",
                             "semantic": a["semantic"], "input_set": a["input_set"],
                             "location": a["location"]})
    diags += _cross_check(t, tr, refl, stages)
    entry = {
        "sid": p.ps.sid, "stages": stages, "uniforms": uniforms, "blocks": blocks,
        "samplers": samplers,
        "attributes": [{"name": a["name"], "type": a["type"], "location": a["location"],
                        "semantic": a["semantic"], "input_set": a["input_set"],
                        **({"symbol": a["symbol"]} if a["symbol"] else {})}
                       for a in tr.attributes],
        "outputs": [{"name": o["name"], "location": o["location"], "index": o.get("index"),
                     "role": "blend_factor" if o.get("index") == 1 else "color"}
                    for o in tr.outputs],
        "varyings": list(tr.varyings), "states": block.manifest(t), "requires": requires,
        "bindings": bindings, "builtins": {s: b for s, b in tr.builtins.items() if b},
        "renamed": tr.renamed,
        "source_language": {s: _language(src).name for s, src in p.srcs.items()},
        "evaluate": p.ps.evaluate,
    }
    return entry, diags


def _origin_of(source: dict) -> dict:
    if "param" in source:
        return {"param": source["param"]}
    return {"literal": True}


def _cross_check(t: Target, tr: crosscompile.Translation, refl: dict, stages: dict
                 ) -> list[Diagnostic]:
    """SPIR-V's decorations must be the numbers the manifest gives (else a bug in fxc)."""
    if not t.descriptor_sets:
        return []
    problems = []
    vr = refl.get("vertex")
    if vr is not None:
        want = {a["name"]: a["location"] for a in tr.attributes}
        for v in vr.inputs:
            if v.name in want and want[v.name] != v.location:
                problems.append(f"attribute {v.name}: location {v.location}, manifest "
                                f"{want[v.name]}")
    for r in refl.values():
        if r is None:
            continue
        for s in r.samplers:
            mine = tr.samplers.get(next((k for k, v in tr.renamed.items() if v == s.name),
                                        s.name))
            if mine and (mine.get("set"), mine.get("binding")) != (s.set, s.binding):
                problems.append(f"sampler {s.name}: set {s.set} binding {s.binding}")
    where = stages.get("vertex", {}).get("source")
    return [make("error", "FXC105", f"{t.name}: {msg}", Origin(where or "", None))
            for msg in problems]

