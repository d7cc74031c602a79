"""profile_COMMON → shader text for one target, with the interface an engine binds to.

The shader text depends only on the effect's *features*: the shading model, which
channels are textures (and from which texcoord set and sampler), and how transparency is
blended. Colours and floats are uniforms, so every material of an effect, and every effect
with the same features, shares one program; the values an engine uploads are in
`GeneratedProgram.info.uniforms` (and `values`). The uniform and attribute names are a contract,
documented in docs/shader-interface.md; every name is the same on every target. A program's
pass is `fxc.passes`' types, the ones the hand-written path (`fxc.programmable`) builds
too; its names (`UniformInfo`, `SamplerInfo`...) are importable from here as before.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache, lru_cache

from .blend import MODES, BlendPlan, plan_blend
from .cache import load_text, store_text, text_key
from .diagnostics import make
from .interface import (
    LIGHT_TYPES,
    LIGHTS,
    MATERIAL_BLOCK,
    NORMAL,
    POSITION,
    TEXCOORD,
    TRANSFORMS,
    Block,
)
from .manifest import derived_sampler, derived_uniform, material_states, merge_tree, split_states
from .model import (
    CHANNELS,
    DEFAULT_SAMPLER_STATES,
    FLOAT_CHANNELS,
    SHADING_CHANNELS,
    Diagnostic,
    ResolvedChannel,
    ResolvedMaterial,
    ResolvedSampler,
    SamplerStates,
)
from .passes import (
    AttributeInfo,
    BlockInfo,
    OutputInfo,
    PassInfo,
    SamplerInfo,
    SamplerValues,
    UniformInfo,
    image_json,
    target_sampler_states,
)
from .targets import Target, load_target

# --------------------------------------------------------------------------- the interface

# Channels the lighting equations use, per model; the others (reflective, reflectivity,
# index_of_refraction) are kept as uniforms for a renderer with an environment.
SHADED_CHANNELS = {
    "constant": ("emission",),
    "lambert": ("emission", "ambient", "diffuse"),
    "phong": ("emission", "ambient", "diffuse", "specular", "shininess"),
    "blinn": ("emission", "ambient", "diffuse", "specular", "shininess"),
}
COLOR_DEFAULT = (0.0, 0.0, 0.0, 1.0)
FLOAT_DEFAULTS = {"shininess": 0.0, "reflectivity": 0.0, "transparency": 1.0,
                  "index_of_refraction": 0.0}

POSITION_LOCATION = POSITION.location
NORMAL_LOCATION = NORMAL.location
FIRST_TEXCOORD_LOCATION = TEXCOORD.location


@dataclass(frozen=True, eq=False)
class _Program:
    """What a program is on one target: both stages' text and its pass (`fxc.passes`, the
    shape the hand-written path builds too), less the stage files the compiler writes."""

    target: str
    vertex: str
    fragment: str
    info: PassInfo

    def interface_json(self) -> dict:
        """The pass's manifest JSON less its sid and stage files (the compiler adds those)."""
        return {k: v for k, v in self.info.to_json().items() if k not in ("sid", "stages")}


@dataclass(frozen=True)
class GeneratedProgram(_Program):
    """One material's program on one target, its values in (`ProgramVariant.joined`)."""

    values: dict
    diagnostics: tuple[Diagnostic, ...] = ()


@dataclass(frozen=True, eq=False)
class ProgramVariant(_Program):
    """A program as every material with the same features shares it: both stages' text and
    the value-free interface (uniforms without values or newparams, samplers without sids,
    images or states, render states without the blend constant).

    Built once per distinct variant (`generate_parts` keeps them), so a library of
    thousands of materials builds a few dozen. Its `interface_json` is the manifest's
    program part of the pass, less its stage files: what `fxc.manifest.split_pass` leaves
    in the program for the joined pass (a test holds the two to each other). Compared by
    identity.
    """

    def joined(self, binding: MaterialBinding) -> GeneratedProgram:
        """The one material's full program: this variant with `binding`'s values put in."""
        uniforms = []
        for u in self.info.uniforms:
            own = derived_uniform(u.to_json(), binding.values)
            if own is not None:
                u = replace(u, value=tuple(own["value"]),
                            source={**u.source, "param": own.get("source", {}).get("param")},
                            semantic=own.get("semantic"))
            uniforms.append(u)
        samplers = tuple(replace(s, values=SamplerValues(
            **(derived_sampler(s.to_json(), binding.values) or {}),
            **binding.samplers[s.name])) for s in self.info.samplers)
        info = replace(self.info, uniforms=tuple(uniforms), samplers=samplers,
                       states=merge_tree(self.info.states, binding.states))
        return GeneratedProgram(target=self.target, vertex=self.vertex,
                                fragment=self.fragment, info=info, values=binding.values,
                                diagnostics=binding.diagnostics)


@dataclass(frozen=True)
class MaterialBinding:
    """One material's side of a `ProgramVariant`: what it uploads and binds, and what was
    found generating it. `values` holds every channel's value, newparam, and for a
    texture its sampler's sid, image and COLLADA states: the program's uniforms and
    samplers take theirs from it (`fxc.manifest.derived`). `samplers` (by name: the
    states in the target's spelling) and `states` (the blend constant) are the rest, in
    the shape of the manifest's material part of a pass."""

    values: dict
    samplers: dict[str, dict]
    states: dict
    diagnostics: tuple[Diagnostic, ...] = ()

    def pass_json(self) -> dict:
        """The material's part of the manifest pass (empty parts left out, as split_pass)."""
        return {k: v for k, v in (("samplers", self.samplers), ("states", self.states)) if v}


# --------------------------------------------------------------------------- std140


_SIZES = {"float": (4, 4), "int": (4, 4), "vec2": (8, 8), "vec3": (12, 16), "vec4": (16, 16),
          "mat4": (64, 16)}


def std140_offsets(members: list[tuple[str, str, int | None]]) -> tuple[list[int], int]:
    """Offsets of (name, type, array_size) members under std140, and the block's size."""
    offsets, pos = [], 0
    for _name, typ, array in members:
        size, align = _SIZES[typ]
        if array:
            align = max(align, 16)
            stride = max(size, 16) if typ != "mat4" else 64
            size = stride * array
        pos = (pos + align - 1) // align * align
        offsets.append(pos)
        pos += size
    return offsets, pos


# --------------------------------------------------------------------------- features


@dataclass(frozen=True)
class ChannelUse:
    """One channel the fragment shader reads, as the template needs it."""

    name: str
    local: str  # fxDiffuse
    type: str  # vec4 | float
    uniform: str  # fx_diffuse
    sampler: str | None = None
    sampler_type: str = "sampler2D"
    texcoord: str | None = None  # the varying
    swizzle: str = ""


@dataclass(frozen=True)
class SamplerSlot:
    """What the templates know of a sampler: its declaration, never its COLLADA values."""

    name: str
    type: str
    set: int | None
    binding: int | None


@dataclass(frozen=True)
class BlockDecl:
    """What the templates know of a uniform block: its name and member declarations."""

    name: str
    decls: tuple[str, ...]


@dataclass(frozen=True)
class Features:
    """Everything the templates read: a program's text is a function of this and the
    target alone, so it is rendered once per distinct value (`_text`), not per material."""

    shading: str
    lit: bool
    specular: str | None  # phong | blinn | None
    channels: tuple[ChannelUse, ...]
    texcoord_sets: tuple[int, ...]
    texcoord_locations: tuple[tuple[int, int], ...]  # (set, location)
    samplers: tuple[SamplerSlot, ...]
    alpha: str
    factor: str | None

    def location(self, input_set: int) -> int:
        """The attribute location of texcoord set `input_set` (templates ask this)."""
        return dict(self.texcoord_locations)[input_set]


@cache
def _local(channel: str) -> str:
    return "fx" + "".join(p.capitalize() for p in channel.split("_"))


def _color_value(ch: ResolvedChannel | None) -> tuple[float, ...]:
    if ch is None or ch.value is None:
        return COLOR_DEFAULT
    v = tuple(float(x) for x in ch.value)
    if len(v) == 1:
        return (v[0], v[0], v[0], 1.0)
    if len(v) == 3:
        return v + (1.0,)
    return (v + COLOR_DEFAULT[len(v):])[:4]


def _float_value(name: str, ch: ResolvedChannel | None) -> float:
    if ch is None or ch.value is None or not ch.value:
        return FLOAT_DEFAULTS[name]
    return float(ch.value[0])


@lru_cache(maxsize=4096)
def _filled(states: SamplerStates | None) -> SamplerStates:
    """Defaults for any field left None (the resolver fills them; be safe anyway). Once
    per distinct states (they are immutable): a textured material asks it twice per
    sampler and target, and making a new SamplerStates field by field was a tenth of
    planning it."""
    if states is None:
        return DEFAULT_SAMPLER_STATES
    kw = {k: (getattr(states, k) if getattr(states, k) is not None
              else getattr(DEFAULT_SAMPLER_STATES, k))
          for k in DEFAULT_SAMPLER_STATES.__dataclass_fields__}
    return SamplerStates(**kw)


def _sampler_key(s: ResolvedSampler) -> tuple:
    img = s.image
    return (s.sid, s.type, img.id if img else None, img.path if img else None,
            _filled(s.states))


@lru_cache(maxsize=4096)
def _collada_states(states: SamplerStates) -> dict:
    return states.to_json()


def _collada_json(states: SamplerStates) -> dict:
    """states.to_json(), once per distinct states; a copy, the manifest's own."""
    return dict(_collada_states(states))


class _Builder:
    """Collects names, samplers and diagnostics while one program is generated."""

    def __init__(self, material: ResolvedMaterial, target: Target) -> None:
        self.m = material
        self.t = target
        self.diags: list[Diagnostic] = []
        self.samplers: list[SamplerInfo] = []
        self._sampler_by_key: dict[tuple, int] = {}
        self.texcoord_locations: dict[int, int] = {}
        self.requires: list[str] = []

    def warn(self, code: str, message: str, severity: str = "warning",
             origin=None) -> None:
        self.diags.append(make(severity, code, message, origin or self.m.origin))

    # -- texcoords
    def texcoord(self, ch: ResolvedChannel) -> str:
        s = ch.input_set if ch.input_set is not None else 0
        if s not in self.texcoord_locations:
            loc = FIRST_TEXCOORD_LOCATION + s
            if loc >= self.t.max_vertex_attribs:  # rare: what is taken, asked only then
                # sets that fit keep 2 + N: a relocated one takes none of their slots
                fitting = {FIRST_TEXCOORD_LOCATION + (c.input_set or 0)
                           for c in self.m.channels.values() if c.kind == "texture" and
                           FIRST_TEXCOORD_LOCATION + (c.input_set or 0)
                           < self.t.max_vertex_attribs}
                used = set(self.texcoord_locations.values()) | fitting | {POSITION_LOCATION,
                                                                         NORMAL_LOCATION}
                loc = next(i for i in range(FIRST_TEXCOORD_LOCATION, 1 << 16) if i not in used)
                self.warn("FXC114",
                          f"texcoord set {s} of channel {ch.name} would be attribute location "
                          f"{FIRST_TEXCOORD_LOCATION + s}, beyond {self.t.name}'s "
                          f"{self.t.max_vertex_attribs} vertex attributes; location {loc} "
                          "used instead (see the manifest's attributes)", origin=ch.origin)
                if loc >= self.t.max_vertex_attribs:
                    self.warn("FXC114", f"too many texcoord sets for {self.t.name}",
                              "error", origin=ch.origin)
            self.texcoord_locations[s] = loc
        return f"fxv_texcoord{s}"

    # -- samplers
    def sampler(self, ch: ResolvedChannel) -> SamplerInfo:
        rs = ch.texture
        assert rs is not None
        key = _sampler_key(rs)
        if key in self._sampler_by_key:
            i = self._sampler_by_key[key]
            old = self.samplers[i]
            s = ch.input_set if ch.input_set is not None else 0
            self.samplers[i] = replace(
                old, channels=old.channels + (ch.name,),
                texcoord_sets=tuple(sorted(set(old.texcoord_sets) | {s})))
            return self.samplers[i]
        if rs.type != "sampler2D":
            self.warn("FXC112",
                      f"channel {ch.name} uses a {rs.type}; profile_COMMON channels are "
                      "sampled with 2D texture coordinates, so it is bound as a sampler2D",
                      origin=ch.origin)
        index = len(self.samplers)
        # Named by the first channel it feeds, never by the COLLADA sid: the program text
        # then depends on features only, so materials that differ in sids share a program.
        name = f"fx_{ch.name}_sampler"
        unit, set_, binding = self.t.sampler_binding(index)
        mapped, diags = target_sampler_states(
            self.t, _filled(rs.states), name=rs.sid or name,
            origin=rs.origin or ch.origin or self.m.origin, requires=self.requires)
        self.diags += diags
        # its sid, image and COLLADA states are the material's values (`_values`); the
        # states in the target's spelling its `MaterialBinding`'s
        s = ch.input_set if ch.input_set is not None else 0
        info = SamplerInfo(name=name, type="sampler2D", collada_type=rs.type, unit=unit,
                           set=set_, binding=binding, channels=(ch.name,),
                           texcoord_sets=(s,), values=SamplerValues(states=mapped))
        self._sampler_by_key[key] = index
        self.samplers.append(info)
        return info


# --------------------------------------------------------------------------- templates


_TEXTS: dict[tuple, tuple[str, str]] = {}


def _text(t: Target, fx: Features, vertex_blocks: tuple[BlockDecl, ...],
          fragment_blocks: tuple[BlockDecl, ...]) -> tuple[str, str]:
    """(vertex, fragment) text of a variant, rendered once per process, and once per
    machine where the persistent cache is on (`fxc.cache.load_text`; then a process whose
    texts are all there never imports Jinja2, `fxc.templating`).

    A library of thousands of materials has a few dozen variants; rendering the Jinja
    templates per material was 40% of a large compile. The templates see only these
    hashable, value-free inputs, so a cached text can never carry another material's sid.
    """
    key = (t.name, fx, vertex_blocks, fragment_blocks)
    hit = _TEXTS.get(key)
    if hit is None:
        name = text_key(repr(key))  # its fields' values, in order: the same each run
        hit = load_text(name)
        if hit is None:
            hit = _render_variant(t, fx, vertex_blocks, fragment_blocks)
            store_text(name, *hit)
        _TEXTS[key] = hit
    return hit


def _render_variant(t: Target, fx: Features, vertex_blocks: tuple[BlockDecl, ...],
                    fragment_blocks: tuple[BlockDecl, ...]) -> tuple[str, str]:
    from .templating import render

    return (render("common.vert.j2", t=t.stage("vertex"), fx=fx, blocks=vertex_blocks),
            render("common.frag.j2", t=t.stage("fragment"), fx=fx, blocks=fragment_blocks,
                   max_lights=t.max_lights, light_types=LIGHT_TYPES))


# --------------------------------------------------------------------------- blocks


def _engine_members(block: Block, n_lights: int = 0
                    ) -> list[tuple[str, str, int | None, dict, str | None]]:
    return [(m.name, m.type, n_lights if m.per_light else None, {"scene": m.scene},
             m.semantic) for m in block.members]


def _material_members() -> tuple[tuple[str, str, int | None, dict, str | None], ...]:
    """The FxMaterial block: one member per channel, the same for every material (which
    newparam a value comes from is the material's, in `MaterialBinding.values`)."""
    out = [(f"fx_{ch}", "float" if ch in FLOAT_CHANNELS else "vec4", None,
            {"channel": ch, "param": None}, None) for ch in CHANNELS]
    # std140 wants the floats after the vec4s; CHANNELS interleaves them.
    out.sort(key=lambda r: r[1] == "float")
    return tuple(out)


MATERIAL_MEMBERS = _material_members()


@dataclass(frozen=True)
class _Block:
    name: str
    stage: str
    members: tuple[tuple[str, str, int | None, dict, str | None], ...]
    offsets: tuple[int, ...]
    size: int

    def declaration(self) -> BlockDecl:
        return BlockDecl(self.name, tuple(f"{typ} {name}" + (f"[{arr}]" if arr else "")
                                          for name, typ, arr, _src, _sem in self.members))


def _block(name: str, stage: str, members) -> _Block:
    offsets, size = std140_offsets([(n, t, a) for n, t, a, _s, _m in members])
    return _Block(name, stage, tuple(members), tuple(offsets), size)


# --------------------------------------------------------------------------- generate


def generate(material: ResolvedMaterial, target: Target | str) -> GeneratedProgram:
    """Generate the program of a profile_COMMON material for `target`.

    Never raises for a material the resolver produced: problems become diagnostics (a
    material without a shading model gets constant shading and an error).
    """
    variant, binding = generate_parts(material, target)
    return variant.joined(binding)


def generate_parts(material: ResolvedMaterial, target: Target | str
                   ) -> tuple[ProgramVariant, MaterialBinding]:
    """The material's program as (the variant it shares, its own values).

    What a compile of a library uses: the variant is built once per distinct feature set
    and target, and only the small `MaterialBinding` is made per material.
    """
    t = load_target(target) if isinstance(target, str) else target
    plan = _plan(material, t)
    return _variant(plan), _binding(plan)


@dataclass
class _Plan:
    """One material's decisions on one target: everything its variant and values need."""

    material: ResolvedMaterial
    t: Target
    b: _Builder
    mode: str | None
    blend: BlendPlan
    applied: list[str]
    features: Features
    double_sided: bool

    def key(self) -> tuple:
        """Everything `_build_variant` reads: equal keys, equal variants."""
        state = tuple(sorted((k, v) for k, v in self.blend.state.items() if k != "constant"))
        return (self.t.name, self.features, self.mode, self.blend.method, state,
                tuple(s.program_key() for s in self.b.samplers), tuple(self.b.requires),
                self.double_sided)


def _plan(material: ResolvedMaterial, t: Target) -> _Plan:
    b = _Builder(material, t)
    shading = material.shading
    if shading not in SHADING_CHANNELS:
        b.warn("FXC115", f"material has no profile_COMMON shading model ({shading!r}); "
               "constant shading generated", "error")
        shading = "constant"
    chans = material.channels

    # Transparency first: it decides whether the shader reads <transparent>.
    mode = material.transparent_mode
    if mode is not None and mode not in MODES:
        b.warn("FXC115", f"unknown transparency mode {mode!r}; A_ONE (the default) used",
               origin=material.channels["transparent"].origin
               if "transparent" in material.channels else None)
        mode = "A_ONE"
    tch = chans.get("transparent")
    trch = chans.get("transparency")
    per_pixel = any(c is not None and c.kind == "texture" for c in (tch, trch))
    blend: BlendPlan = plan_blend(
        mode, t, per_pixel=per_pixel, transparent=_color_value(tch),
        transparency=_float_value("transparency", trch), origin=tch.origin if tch else None)
    b.diags.extend(blend.diagnostics)

    applied = list(SHADED_CHANNELS[shading])
    if blend.uses_transparent:
        applied += ["transparent", "transparency"]

    for name, ch in chans.items():
        if name not in SHADING_CHANNELS[shading] and name in CHANNELS:
            b.warn("FXC113", f"channel {name} is not part of {shading} shading; its value is "
                   "kept in the manifest only", "info", origin=ch.origin)
    uses = [_channel_use(b, name, chans.get(name)) for name in applied]
    # Textures of channels the shading does not apply still appear in the manifest values.
    features = Features(
        shading=shading, lit=shading != "constant",
        specular=shading if shading in ("phong", "blinn") else None,
        channels=tuple(uses), texcoord_sets=tuple(sorted(b.texcoord_locations)),
        texcoord_locations=tuple(sorted(b.texcoord_locations.items())),
        samplers=tuple(SamplerSlot(x.name, x.type, x.set, x.binding) for x in b.samplers),
        alpha=blend.alpha, factor=blend.factor)
    # extras: {"double_sided": {exporter profile: bool}}; any exporter saying so wins
    double_sided = any(material.extras.get("double_sided", {}).values())
    return _Plan(material, t, b, mode, blend, applied, features, double_sided)


@cache
def _plain_use(name: str) -> ChannelUse:
    return ChannelUse(name, _local(name), "float" if name in FLOAT_CHANNELS else "vec4",
                      f"fx_{name}")


def _channel_use(b: _Builder, name: str, ch: ResolvedChannel | None) -> ChannelUse:
    if ch is None or ch.kind != "texture" or ch.texture is None:
        return _plain_use(name)  # one object per channel: Features hash and compare fast
    typ = "float" if name in FLOAT_CHANNELS else "vec4"
    sinfo = b.sampler(ch)
    uv = b.texcoord(ch)
    swz = ""
    if typ == "float":
        swz = ".r"
        b.warn("FXC118", f"float channel {name} is given as a texture; its red "
               "component is used", origin=ch.origin)
    return ChannelUse(name, _local(name), typ, f"fx_{name}", sinfo.name, sinfo.type, uv, swz)


_VARIANTS: dict[tuple, ProgramVariant] = {}
_MAX_VARIANTS = 4096  # a hostile library cannot grow the process without bound


def _variant(plan: _Plan) -> ProgramVariant:
    key = plan.key()
    hit = _VARIANTS.get(key)
    if hit is None:
        if len(_VARIANTS) >= _MAX_VARIANTS:
            _VARIANTS.clear()
        hit = _VARIANTS[key] = _build_variant(plan)
    return hit


def _build_variant(plan: _Plan) -> ProgramVariant:
    t, fx = plan.t, plan.features
    transforms = _block(TRANSFORMS.name, TRANSFORMS.stage, _engine_members(TRANSFORMS))
    lights = _block(LIGHTS.name, LIGHTS.stage, _engine_members(LIGHTS, t.max_lights))
    mat_block = _block(MATERIAL_BLOCK, "fragment", MATERIAL_MEMBERS)
    frag_blocks = [lights, mat_block] if fx.lit else [mat_block]
    vertex, fragment = _text(t, fx, (transforms.declaration(),),
                             tuple(blk.declaration() for blk in frag_blocks))
    samplers = tuple(replace(s, values=None) for s in plan.b.samplers)  # the program's
    by_channel = {c: s.name for s in samplers for c in s.channels}
    applied = {use.name for use in fx.channels}
    uniforms: list[UniformInfo] = []
    blocks: list[BlockInfo] = []
    for blk in [transforms, *frag_blocks]:
        set_, binding = t.block_binding(blk.name)
        in_block = t.uniform_blocks
        if in_block:
            blocks.append(BlockInfo(blk.name, blk.stage, blk.size, set_, binding))
        for (name, typ, arr, src, sem), off in zip(blk.members, blk.offsets):
            channel = src.get("channel")
            uniforms.append(UniformInfo(name, typ, blk.name if in_block else None,
                                        off if in_block else None, arr, src, sem,
                                        texture=by_channel.get(channel),
                                        applied=None if channel is None else
                                        channel in applied,
                                        default=None if channel is None else
                                        _default(channel)))
    attributes = _attributes(fx)
    outputs = _outputs(t, plan.blend)
    requires = list(plan.b.requires)
    if plan.blend.state["dual_source"] and t.dual_source_feature:
        requires.append(t.dual_source_feature)
    blended = plan.blend.state["enable"]
    states, _ = split_states({
        "transparency": {"mode": plan.mode, "method": plan.blend.method},
        "blend": t.blend_json(plan.blend.state),
        "depth": t.depth_json({"test_enable": True, "func": "GL_LESS",
                               "write_enable": not blended}),
        "raster": t.raster_json({"cull_enable": not plan.double_sided,
                                 "cull_face": "GL_BACK", "front_face": "GL_CCW"}),
    })
    info = PassInfo(None, {}, tuple(uniforms), tuple(blocks), samplers, attributes, outputs,
                    states, tuple(sorted(set(requires))))
    return ProgramVariant(t.name, vertex, fragment, info)


def _default(channel: str) -> tuple:
    """A channel's value where the material sets none (black, or the float's default)."""
    if channel in FLOAT_CHANNELS:
        return (FLOAT_DEFAULTS[channel],)
    return COLOR_DEFAULT


def _attributes(fx: Features) -> tuple[AttributeInfo, ...]:
    out = [AttributeInfo(POSITION.name, POSITION.type, POSITION.location, POSITION.semantic, 0)]
    if fx.lit:
        out.append(AttributeInfo(NORMAL.name, NORMAL.type, NORMAL.location, NORMAL.semantic, 0))
    out += [AttributeInfo(f"fx_texcoord{s}", "vec2", loc, "TEXCOORD", s)
            for s, loc in fx.texcoord_locations]
    return tuple(out)


def _outputs(t: Target, blend: BlendPlan) -> tuple[OutputInfo, ...]:
    sp = t.stage("fragment")
    if not sp.declare_outputs:
        return (OutputInfo(sp.frag_color, None, None, "color"),)
    if blend.factor:
        return (OutputInfo(sp.frag_color, 0, 0, "color"),
                OutputInfo(sp.frag_factor, 0, 1, "blend_factor"))
    return (OutputInfo(sp.frag_color, 0, 0, "color"),)


# The last material's values. They read only its channels and params, which its
# per-target variants share (the resolver's `replace`), and a compile asks for a
# material's targets one after another: computed once, not once per target.
_LAST_VALUES: list[tuple[ResolvedMaterial, tuple, dict]] = []


def _binding(plan: _Plan) -> MaterialBinding:
    m, b = plan.material, plan.b
    by_channel = {c: s.name for s in b.samplers for c in s.channels}
    key = tuple(by_channel.items())
    last = _LAST_VALUES[0] if _LAST_VALUES else None
    if (last is not None and last[0].channels is m.channels and last[0].params is m.params
            and last[1] == key):
        values = last[2]
    else:
        values = _values(m, by_channel)
        _LAST_VALUES[:] = [(m, key, values)]
    states = material_states({"blend": plan.t.blend_json(plan.blend.state)})
    return MaterialBinding(values, {s.name: {"states": s.states} for s in b.samplers},
                           states, tuple(b.diags))


def _values(material: ResolvedMaterial, by_channel: dict[str, str]) -> dict:
    """Every channel the material sets, as the manifest records it, applied by the shader
    or not: its kind and value, the newparam and semantic it came from, and for a texture
    its texcoord set and its sampler's name (where the program samples it), sid, image and
    COLLADA states. A channel it does not set is not here: the program's uniform carries
    its `default`."""
    out: dict = {}
    for name in CHANNELS:
        ch = material.channels.get(name)
        if ch is None:
            continue
        is_float = name in FLOAT_CHANNELS
        entry: dict = {
            "kind": ch.kind,
            "value": _float_value(name, ch) if is_float else list(_color_value(ch)),
        }
        if ch.param is not None:
            entry["param"] = ch.param
        if ch.kind == "texture":
            entry["value"] = FLOAT_DEFAULTS[name] if is_float else list(COLOR_DEFAULT)
            entry["texcoord"] = ch.texcoord
            entry["input_set"] = ch.input_set if ch.input_set is not None else 0
            if name in by_channel:
                entry["sampler"] = by_channel[name]
            rs = ch.texture
            if rs is not None:
                entry["image"] = image_json(rs.image)
                entry["sampler_sid"] = rs.sid
                entry["collada_states"] = _collada_json(_filled(rs.states))
        if ch.param and ch.param in material.params:
            semantic = material.params[ch.param].semantic
            if semantic is not None:
                entry["semantic"] = semantic
        out[name] = entry
    return out
