"""The manifest's pass, as one set of types both back ends build.

fxc has two back ends: the profile_COMMON generator (`fxc.generate`) and the compiler of
hand-written profile_GLSL / profile_GLES2 shaders (`fxc.programmable`). An engine reads
their passes with one piece of code (docs/shader-interface.md, docs/programmable.md), so
they must have one shape. They used to build it twice — frozen dataclasses in one,
raw dicts in the other, with copies of the sampler-state mapping, the image entry, the
stage-file writing and the reflection cross-check — and the copies had drifted (the
two FXC111/FXC121 messages named a sampler differently). Here is the one copy:

- the types of a pass (`PassInfo` and its `UniformInfo`, `BlockInfo`, `SamplerInfo`,
  `AttributeInfo`, `OutputInfo`, `StageFile`), each with the one `to_json` that turns it
  into the manifest's JSON. What only a hand-written pass has is an optional typed part
  (`Declared` on a uniform or sampler, `HandWritten` on the pass), written when present;
  an optional key that is None is left out where the manifest leaves it out;
- the helpers both back ends call: `image_json`, `target_sampler_states` (with its
  FXC111/FXC121 diagnostics), `build_stage` (a stage's file: its content-hash path, the
  write, glslang, SPIR-V and spirv-val) and `cross_check` (FXC105: glslang's reflection
  against the pass).

`fxc.manifest` splits the full passes into program and material parts; the JSON shape is
unchanged by this module (`schemas/fxc-manifest.schema.json`).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from . import glslang
from .diagnostics import make
from .model import Diagnostic, Origin, ResolvedImage, SamplerStates
from .targets import Target

# --------------------------------------------------------------------------- the types


@dataclass(frozen=True)
class Declared:
    """Where a hand-written program's text declares a uniform or sampler: its name there
    (the manifest's `name` is the one the target's text uses, maybe renamed), the stages
    that declare it and whether the program uses it (glslang's reflection)."""

    symbol: str
    stages: tuple[str, ...]
    active: bool


@dataclass(frozen=True)
class UniformInfo:
    """One uniform (or uniform-block member): what it is and where its value comes from.

    source: {"channel": name, "param": sid|None} for profile_COMMON material values,
            {"scene": what} for values the engine computes (transforms, lights), and for
            a hand-written uniform what its binding says ({"param": sid}, {"literal":
            true}, {"unbound": true}...). `block` and `offset` are written together:
            a block member's offset is null where no reflection gave one.
    """

    name: str
    type: str
    block: str | None
    offset: int | None
    array_size: int | None = None
    source: dict = field(default_factory=dict)
    semantic: str | None = None
    value: tuple | None = None
    texture: str | None = None  # the sampler that replaces this value, if any
    applied: bool | None = None  # a channel's: whether this program's shading reads it
    default: tuple | None = None  # a channel's: the value where the material sets none
    declared: Declared | None = None  # a hand-written uniform's declaration
    value_from: dict | None = None  # a hand-written value's origin (declaration/setparam)
    initializer: str | None = None  # a hand-written declaration's initializer, as written

    def to_json(self) -> dict:
        """Optional keys that would be null are left out (the manifest repeats this a lot)."""
        d = self.declared
        out: dict = {"name": self.name}
        if d is not None:
            out["symbol"] = d.symbol
        out["type"] = self.type
        out["source"] = dict(self.source)
        if d is not None:
            out["stages"] = list(d.stages)
            out["active"] = d.active
        if self.block is not None:
            out["block"] = self.block
            out["offset"] = self.offset
        optional = {"array_size": self.array_size, "semantic": self.semantic,
                    "texture": self.texture, "applied": self.applied,
                    "default": None if self.default is None else list(self.default),
                    "value": None if self.value is None else list(self.value),
                    "value_from": self.value_from, "initializer": self.initializer}
        out.update({k: v for k, v in optional.items() if v is not None})
        return out


@dataclass(frozen=True)
class BlockInfo:
    """One std140 uniform block. `size` is null where no stage's reflection has it;
    `stages` (every stage declaring it) is a hand-written pass's, left out otherwise."""

    name: str
    stage: str  # the (first) stage that declares it
    size: int | None
    set: int | None
    binding: int | None
    stages: tuple[str, ...] | None = None

    def to_json(self) -> dict:
        out: dict = {"name": self.name, "stage": self.stage}
        if self.stages is not None:
            out["stages"] = list(self.stages)
        out.update({"size": self.size, "set": self.set, "binding": self.binding,
                    "layout": "std140"})
        return out


@dataclass(frozen=True)
class SamplerValues:
    """A sampler's material part (`fxc.manifest.MATERIAL_FIELDS["samplers"]`): the
    COLLADA sampler's sid, its image, its states as written and in the target's spelling."""

    sid: str | None = None
    image: dict | None = None
    collada_states: dict | None = field(default_factory=dict)
    states: dict = field(default_factory=dict)  # the target's spelling (GL / Vulkan)


@dataclass(frozen=True)
class SamplerInfo:
    """One sampler of a pass. The first six fields are every pass's; `channels` and
    `texcoord_sets` a profile_COMMON sampler's (what it feeds), `declared`, `param` and
    `source` a hand-written one's (`param` and `source` are written, null or not, with
    `declared`). `values` is the material's part: None in a `ProgramVariant` (the
    program every material of a feature set shares), set in a material's full pass."""

    name: str
    type: str  # GLSL type
    collada_type: str | None
    unit: int | None
    set: int | None
    binding: int | None
    channels: tuple[str, ...] | None = None
    texcoord_sets: tuple[int, ...] | None = None
    values: SamplerValues | None = None
    declared: Declared | None = None
    param: str | None = None  # the newparam bound to a hand-written sampler
    source: dict | None = None  # where a hand-written sampler's binding comes from

    @property
    def sid(self) -> str | None:
        return self.values.sid if self.values is not None else None

    @property
    def states(self) -> dict:
        return self.values.states if self.values is not None else {}

    def program_key(self) -> tuple:
        """What a program depends on (two samplers with equal keys bind alike)."""
        return (self.name, self.type, self.collada_type, self.unit, self.set, self.binding,
                self.channels, self.texcoord_sets)

    def to_json(self) -> dict:
        d, v = self.declared, self.values
        out: dict = {"name": self.name}
        if d is not None:
            out["symbol"] = d.symbol
        out.update({"type": self.type, "collada_type": self.collada_type, "unit": self.unit,
                    "set": self.set, "binding": self.binding})
        if self.channels is not None:
            out["channels"] = list(self.channels)
            out["texcoord_sets"] = list(self.texcoord_sets or ())
        if v is not None:
            out["sid"] = v.sid
        if d is not None:
            out["param"] = self.param
        if v is not None:
            out.update({"image": v.image, "collada_states": v.collada_states,
                        "states": v.states})
        if d is not None:
            out.update({"stages": list(d.stages), "active": d.active, "source": self.source})
        return out


@dataclass(frozen=True)
class AttributeInfo:
    """One vertex input; `symbol` is a hand-written attribute's name in the effect's text
    (left out where there is none: fxc's own inputs, profile_COMMON's)."""

    name: str
    type: str
    location: int | None
    semantic: str | None  # COLLADA input semantic: POSITION, NORMAL, TEXCOORD
    input_set: int | None
    symbol: str | None = None

    def to_json(self) -> dict:
        out: dict = {"name": self.name, "type": self.type, "location": self.location,
                     "semantic": self.semantic, "input_set": self.input_set}
        if self.symbol:
            out["symbol"] = self.symbol
        return out


@dataclass(frozen=True)
class OutputInfo:
    name: str
    location: int | None
    index: int | None
    role: str  # color | blend_factor

    def to_json(self) -> dict:
        return {"name": self.name, "location": self.location, "index": self.index,
                "role": self.role}


@dataclass(frozen=True)
class StageFile:
    """A stage's files, relative to the output folder: the text, and its SPIR-V."""

    source: str
    spirv: str | None = None

    def to_json(self) -> dict:
        return {"source": self.source} if self.spirv is None else \
            {"source": self.source, "spirv": self.spirv}


@dataclass(frozen=True)
class HandWritten:
    """What only a hand-written pass has (docs/programmable.md): where each binding
    ended up, the varyings, the built-ins rewritten, the identifiers renamed, the effect's
    own language per stage and the COLLADA 1.5 `<evaluate>` as read."""

    varyings: tuple[dict, ...]
    bindings: tuple[dict, ...]
    builtins: dict[str, dict[str, str]]
    renamed: dict[str, str]
    source_language: dict[str, str]
    evaluate: dict


@dataclass(frozen=True)
class PassInfo:
    """One pass of a program on one target, whichever back end built it."""

    sid: str | None
    stages: dict[str, StageFile]
    uniforms: tuple[UniformInfo, ...]
    blocks: tuple[BlockInfo, ...]
    samplers: tuple[SamplerInfo, ...]
    attributes: tuple[AttributeInfo, ...]
    outputs: tuple[OutputInfo, ...]
    states: dict
    requires: tuple[str, ...]
    hand_written: HandWritten | None = None

    def to_json(self) -> dict:
        """The manifest's pass entry (`fxc.manifest.split_pass` splits it)."""
        h = self.hand_written
        out: dict = {
            "sid": self.sid,
            "stages": {s: f.to_json() for s, f in self.stages.items()},
            "uniforms": [u.to_json() for u in self.uniforms],
            "blocks": [b.to_json() for b in self.blocks],
            "samplers": [s.to_json() for s in self.samplers],
            "attributes": [a.to_json() for a in self.attributes],
            "outputs": [o.to_json() for o in self.outputs],
        }
        if h is not None:
            out["varyings"] = list(h.varyings)
        out["states"] = self.states
        out["requires"] = list(self.requires)
        if h is not None:
            out.update({"bindings": list(h.bindings), "builtins": h.builtins,
                        "renamed": h.renamed, "source_language": h.source_language,
                        "evaluate": h.evaluate})
        return out


# --------------------------------------------------------------------------- samplers


def image_json(image: ResolvedImage | None) -> dict | None:
    """A sampler's image as the manifest gives it (None: the sampler names none)."""
    if image is None:
        return None
    return {"id": image.id, "uri": image.uri, "path": image.path, "exists": image.exists,
            "embedded": image.embedded}


_STATE_MAPS: dict[tuple, tuple[dict, list]] = {}
_MAX_STATE_MAPS = 4096  # a hostile library cannot grow the process without bound


def target_sampler_states(target: Target, states: SamplerStates, *, name: str,
                          origin: Origin | None, requires: list[str]
                          ) -> tuple[dict, list[Diagnostic]]:
    """Filled-in COLLADA sampler `states` in `target`'s spelling, and what it could not
    express: FXC111 (a state replaced by the nearest one the target has) or FXC121 (a
    state that needs an extension or device feature, added to `requires`).

    `name` is how the messages name the sampler: its COLLADA sid, else the name the
    manifest gives it; `origin` is where they point (the sampler's own, else the place
    that uses it). The mapping is computed once per target and distinct states (a library
    repeats a handful); the dict returned is a copy, the manifest's own.
    """
    key = (target.name, states)
    hit = _STATE_MAPS.get(key)
    if hit is None:
        if len(_STATE_MAPS) >= _MAX_STATE_MAPS:
            _STATE_MAPS.clear()
        hit = _STATE_MAPS[key] = target.sampler_states(states)
    mapped, issues = hit
    diags = []
    for issue in issues:
        if issue.kind == "requires":
            if issue.used not in requires:
                requires.append(issue.used)
            diags.append(make("info", "FXC121", f"sampler {name}: {issue.state} "
                              f"{issue.wanted} needs {issue.used} on {target.name}", origin))
        else:
            diags.append(make("warning", "FXC111", f"sampler {name}: {issue.state} "
                              f"{issue.wanted} is not supported by {target.description}; "
                              f"{issue.used} used instead", origin))
    return dict(mapped), diags


# --------------------------------------------------------------------------- stage files

Write = Callable[[str, bytes, list], None]  # (relative path, bytes, diagnostics) → written
Messages = Callable[[glslang.CompileOutcome, str], list[Diagnostic]]  # (outcome, path)


def stage_path(text: str, stage: str, target: Target) -> str:
    """`shaders/<hash>.<target>.<vert|frag>`: named by the text, so equal texts share it."""
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
    return f"shaders/{digest}.{target.name}.{glslang.STAGES[stage]}"


def build_stage(text: str, stage: str, target: Target, write: Write, messages: Messages,
                *, trusted: bool) -> tuple[StageFile | None, glslang.Reflection | None,
                                           list[Diagnostic]]:
    """One stage's file: written (through `write`), compiled by glslang for `target`,
    and for a SPIR-V target its module validated and written beside it.

    Returns the file (None when nothing was written), the reflection (None when it did
    not compile) and the diagnostics: the tools' own problems at the file, then what
    `messages` makes of glslang's messages (the generator's text is reported at the file
    written, a hand-written one at the document's lines), then the writes' and
    spirv-val's. A `trusted` text (the generator's) is written before it is compiled,
    whether or not the tools can check it (a missing glslang must not lose the output);
    an untrusted one (the effect's own) only once it compiles.
    """
    rel = stage_path(text, stage, target)
    data = text.encode("utf-8")
    diags: list[Diagnostic] = []
    if trusted:
        write(rel, data, diags)
    res = glslang.compile_stage(text, stage, target)
    diags += [d if d.file else replace(d, file=rel) for d in res.problems]
    diags += messages(res, rel)
    if not res.ok:
        return (StageFile(rel) if trusted else None), None, diags
    if not trusted:
        write(rel, data, diags)
    spirv = None
    if target.spirv and res.spirv is not None:
        _ok, vdiags = glslang.validate_spirv(res.spirv, file=rel + ".spv")
        diags += vdiags
        write(rel + ".spv", res.spirv, diags)
        spirv = rel + ".spv"
    return StageFile(rel, spirv), res.reflection, diags


# --------------------------------------------------------------------------- FXC105


def cross_check(info: PassInfo, stage: str, refl: glslang.Reflection, target: Target,
                file: str) -> list[Diagnostic]:
    """Compare glslang's reflection of one stage (at `file`) with the pass the manifest
    gives: block members' offsets, blocks' sizes and, where the target has descriptor
    sets, the set and binding of every block and sampler and the location of every
    vertex input (a sampler or input the pass lacks is a difference too). A difference
    is FXC105, a bug in fxc (the manifest would lie). Both back ends' passes are held to
    the same rules."""
    problems = []
    reflected: dict = {}
    for r in refl.uniforms:  # indexed: a program may have 20,000 uniforms
        reflected.setdefault(r.name, r)
    for u in info.uniforms:
        r = reflected.get(u.name)
        if r is None or u.offset is None:
            continue
        if r.offset != u.offset or (u.block and r.block != u.block):
            problems.append(f"{u.name}: offset {r.offset} in {r.block}, manifest says "
                            f"{u.offset} in {u.block}")
    blocks: dict = {}
    for rb in refl.blocks:
        blocks.setdefault(rb.name, rb)
    for b in info.blocks:
        rb = blocks.get(b.name)
        if rb is not None and (rb.size != b.size or (target.descriptor_sets and _differ(
                (rb.set, rb.binding), (b.set, b.binding)))):
            problems.append(f"block {b.name}: size {rb.size} set {rb.set} binding "
                            f"{rb.binding}")
    if target.descriptor_sets:
        problems += _bindings_checked(info, stage, refl)
    return [make("error", "FXC105", f"{target.name} {stage}: {p}", file=file)
            for p in problems]


def _bindings_checked(info: PassInfo, stage: str, refl: glslang.Reflection) -> list[str]:
    problems = []
    samplers: dict = {}
    for s in info.samplers:
        samplers.setdefault(s.name, s)
    for rs in refl.samplers:
        mine = samplers.get(rs.name)
        if mine is None or _differ((rs.set, rs.binding), (mine.set, mine.binding)):
            problems.append(f"sampler {rs.name}: set {rs.set} binding {rs.binding}")
    if stage == "vertex":
        attributes: dict = {}
        for a in info.attributes:
            attributes.setdefault(a.name, a)
        for v in refl.inputs:
            mine_a = attributes.get(v.name)
            if mine_a is None or _differ((v.location,), (mine_a.location,)):
                problems.append(f"attribute {v.name}: location {v.location}")
    return problems


def _differ(reflected: tuple, manifest: tuple) -> bool:
    """Whether a number the reflection gives differs from the manifest's. One it does not
    give (None: SPIR-V's decorations of a block with an instance name are not mapped back
    to the block) is unknown, not a difference."""
    return any(r is not None and r != m for r, m in zip(reflected, manifest))
