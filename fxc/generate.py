"""profile_COMMON → shader text for one target, with the interface an engine binds to.

The shader text depends only on the effect's *features*: the shading model, which
channels are textures (and from which texcoord set and sampler), and how transparency is
blended. Colours and floats are uniforms, so every material of an effect, and every effect
with the same features, shares one program; the values an engine uploads are in
`GeneratedProgram.uniforms` (and `values`). The uniform and attribute names are a contract,
documented in docs/shader-interface.md; every name is the same on every target.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from functools import lru_cache

import jinja2

from .blend import MODES, BlendPlan, plan_blend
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
from .resources import data_dir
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


@dataclass(frozen=True)
class UniformInfo:
    """One uniform (or uniform-block member): what it is and where its value comes from.

    source: {"channel": name, "param": sid|None} for material values,
            {"scene": what} for values the engine computes (transforms, lights).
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

    def to_json(self) -> dict:
        """Optional keys that would be null are left out (the manifest repeats this a lot)."""
        out: dict = {"name": self.name, "type": self.type, "source": dict(self.source)}
        optional = {"block": self.block, "offset": self.offset, "array_size": self.array_size,
                    "semantic": self.semantic, "texture": self.texture}
        out.update({k: v for k, v in optional.items() if v is not None})
        if self.value is not None:
            out["value"] = list(self.value)
        return out


@dataclass(frozen=True)
class BlockInfo:
    name: str
    stage: str  # the stage that declares it
    size: int
    set: int | None
    binding: int | None

    def to_json(self) -> dict:
        return {"name": self.name, "stage": self.stage, "size": self.size, "set": self.set,
                "binding": self.binding, "layout": "std140"}


@dataclass(frozen=True)
class SamplerInfo:
    name: str
    type: str  # GLSL type
    collada_type: str
    unit: int | None
    set: int | None
    binding: int | None
    sid: str | None
    channels: tuple[str, ...]
    texcoord_sets: tuple[int, ...]
    image: dict | None
    collada_states: dict
    states: dict  # the target's spelling (GL texture parameters / VkSamplerCreateInfo)

    def to_json(self) -> dict:
        return {"name": self.name, "type": self.type, "collada_type": self.collada_type,
                "unit": self.unit, "set": self.set, "binding": self.binding, "sid": self.sid,
                "channels": list(self.channels), "texcoord_sets": list(self.texcoord_sets),
                "image": self.image, "collada_states": self.collada_states,
                "states": self.states}


@dataclass(frozen=True)
class AttributeInfo:
    name: str
    type: str
    location: int
    semantic: str  # COLLADA input semantic: POSITION, NORMAL, TEXCOORD
    input_set: int

    def to_json(self) -> dict:
        return {"name": self.name, "type": self.type, "location": self.location,
                "semantic": self.semantic, "input_set": self.input_set}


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
class GeneratedProgram:
    """Shader text for both stages of one material on one target, and its interface."""

    target: str
    vertex: str
    fragment: str
    uniforms: tuple[UniformInfo, ...]
    blocks: tuple[BlockInfo, ...]
    samplers: tuple[SamplerInfo, ...]
    attributes: tuple[AttributeInfo, ...]
    outputs: tuple[OutputInfo, ...]
    states: dict
    requires: tuple[str, ...]
    values: dict
    diagnostics: tuple[Diagnostic, ...] = ()

    def interface_json(self) -> dict:
        """The pass description of the manifest, less the stage file paths."""
        return {
            "uniforms": [u.to_json() for u in self.uniforms],
            "blocks": [b.to_json() for b in self.blocks],
            "samplers": [s.to_json() for s in self.samplers],
            "attributes": [a.to_json() for a in self.attributes],
            "outputs": [o.to_json() for o in self.outputs],
            "states": self.states,
            "requires": list(self.requires),
        }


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


def _filled(states: SamplerStates | None) -> SamplerStates:
    """Defaults for any field left None (the resolver fills them; be safe anyway)."""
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
            # sets that fit keep 2 + N: a relocated one takes none of their slots
            fitting = {FIRST_TEXCOORD_LOCATION + (c.input_set or 0)
                       for c in self.m.channels.values() if c.kind == "texture" and
                       FIRST_TEXCOORD_LOCATION + (c.input_set or 0) < self.t.max_vertex_attribs}
            used = set(self.texcoord_locations.values()) | fitting | {POSITION_LOCATION,
                                                                     NORMAL_LOCATION}
            if loc >= self.t.max_vertex_attribs:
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
        states = _filled(rs.states)
        mapped, issues = self.t.sampler_states(states)
        for issue in issues:
            if issue.kind == "requires":
                if issue.used not in self.requires:
                    self.requires.append(issue.used)
                self.warn("FXC121",
                          f"sampler {rs.sid or name}: {issue.state} {issue.wanted} needs "
                          f"{issue.used} on {self.t.name}", "info", origin=rs.origin)
            else:
                self.warn("FXC111",
                          f"sampler {rs.sid or name}: {issue.state} {issue.wanted} is not "
                          f"supported by {self.t.description}; {issue.used} used instead",
                          origin=rs.origin or ch.origin)
        img = rs.image
        image = None if img is None else {"id": img.id, "uri": img.uri, "path": img.path,
                                          "exists": img.exists, "embedded": img.embedded}
        s = ch.input_set if ch.input_set is not None else 0
        info = SamplerInfo(name=name, type="sampler2D", collada_type=rs.type, unit=unit,
                           set=set_, binding=binding, sid=rs.sid, channels=(ch.name,),
                           texcoord_sets=(s,), image=image,
                           collada_states=states.to_json(), states=mapped)
        self._sampler_by_key[key] = index
        self.samplers.append(info)
        return info


# --------------------------------------------------------------------------- templates


@lru_cache(maxsize=1)
def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(data_dir("templates"))),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


_TEXTS: dict[tuple, tuple[str, str]] = {}


def _text(t: Target, fx: Features, vertex_blocks: tuple[BlockDecl, ...],
          fragment_blocks: tuple[BlockDecl, ...]) -> tuple[str, str]:
    """(vertex, fragment) text of a variant, rendered once per process.

    A library of thousands of materials has a few dozen variants; rendering the Jinja
    templates per material was 40% of a large compile. The templates see only these
    hashable, value-free inputs, so a cached text can never carry another material's sid.
    """
    key = (t.name, fx, vertex_blocks, fragment_blocks)
    hit = _TEXTS.get(key)
    if hit is None:
        vertex = _render("common.vert.j2", t=t.stage("vertex"), fx=fx,
                         blocks=vertex_blocks)
        fragment = _render("common.frag.j2", t=t.stage("fragment"), fx=fx,
                           blocks=fragment_blocks, max_lights=t.max_lights,
                           light_types=LIGHT_TYPES)
        hit = _TEXTS[key] = (vertex, fragment)
    return hit


def _render(name: str, **context) -> str:
    text = _environment().get_template(name).render(**context)
    # One blank line at most, no trailing blanks: templates stay readable, output stays tidy.
    text = re.sub(r"[ \t]+\n", "\n", text)
    text = re.sub(r"\n{3,}", "\n\n", text)
    return text.strip("\n") + "\n"


# --------------------------------------------------------------------------- blocks


def _engine_members(block: Block, n_lights: int = 0
                    ) -> list[tuple[str, str, int | None, dict, str | None]]:
    return [(m.name, m.type, n_lights if m.per_light else None, {"scene": m.scene},
             m.semantic) for m in block.members]


def _material_members(m: ResolvedMaterial) -> list[tuple[str, str, int | None, dict, str | None]]:
    out = []
    for ch in CHANNELS:
        c = m.channels.get(ch)
        param = c.param if c is not None else None
        semantic = None
        if param and param in m.params:
            semantic = m.params[param].semantic
        out.append((f"fx_{ch}", "float" if ch in FLOAT_CHANNELS else "vec4", None,
                    {"channel": ch, "param": param}, semantic))
    # std140 wants the floats after the vec4s; CHANNELS interleaves them.
    out.sort(key=lambda r: r[1] == "float")
    return out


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


def generate(material: ResolvedMaterial, target: Target | str) -> GeneratedProgram:  # noqa: C901
    """Generate the program of a profile_COMMON material for `target`.

    Never raises for a material the resolver produced: problems become diagnostics (a
    material without a shading model gets constant shading and an error).
    """
    t = load_target(target) if isinstance(target, str) else target
    b = _Builder(material, t)
    shading = material.shading
    if shading not in SHADING_CHANNELS:
        b.warn("FXC115", f"material has no profile_COMMON shading model ({shading!r}); "
               "constant shading generated", "error")
        shading = "constant"
    lit = shading != "constant"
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
    plan: BlendPlan = plan_blend(
        mode, t, per_pixel=per_pixel, transparent=_color_value(tch),
        transparency=_float_value("transparency", trch), origin=tch.origin if tch else None)
    b.diags.extend(plan.diagnostics)

    applied = list(SHADED_CHANNELS[shading])
    if plan.uses_transparent:
        applied += ["transparent", "transparency"]

    for name, ch in chans.items():
        if name not in SHADING_CHANNELS[shading] and name in CHANNELS:
            b.warn("FXC113", f"channel {name} is not part of {shading} shading; its value is "
                   "kept in the manifest only", "info", origin=ch.origin)

    uses: list[ChannelUse] = []
    for name in applied:
        ch = chans.get(name)
        typ = "float" if name in FLOAT_CHANNELS else "vec4"
        if ch is not None and ch.kind == "texture" and ch.texture is not None:
            sinfo = b.sampler(ch)
            uv = b.texcoord(ch)
            swz = ""
            if typ == "float":
                swz = ".r"
                b.warn("FXC118", f"float channel {name} is given as a texture; its red "
                       "component is used", origin=ch.origin)
            uses.append(ChannelUse(name, _local(name), typ, f"fx_{name}", sinfo.name,
                                   sinfo.type, uv, swz))
        else:
            uses.append(ChannelUse(name, _local(name), typ, f"fx_{name}"))
    # Textures of channels the shading does not apply still appear in the manifest values.

    texcoord_sets = tuple(sorted(b.texcoord_locations))
    features = Features(
        shading=shading, lit=lit, specular=shading if shading in ("phong", "blinn") else None,
        channels=tuple(uses), texcoord_sets=texcoord_sets,
        texcoord_locations=tuple(sorted(b.texcoord_locations.items())),
        samplers=tuple(SamplerSlot(x.name, x.type, x.set, x.binding) for x in b.samplers),
        alpha=plan.alpha, factor=plan.factor)

    transforms = _block(TRANSFORMS.name, TRANSFORMS.stage, _engine_members(TRANSFORMS))
    lights = _block(LIGHTS.name, LIGHTS.stage, _engine_members(LIGHTS, t.max_lights))
    mat_block = _block(MATERIAL_BLOCK, "fragment", _material_members(material))
    frag_blocks = [lights, mat_block] if lit else [mat_block]

    vertex, fragment = _text(t, features, (transforms.declaration(),),
                             tuple(blk.declaration() for blk in frag_blocks))

    # -- interface
    values = _values(material, applied, b)
    uniforms: list[UniformInfo] = []
    blocks: list[BlockInfo] = []
    for blk in [transforms, *frag_blocks]:
        set_, binding = t.block_binding(blk.name)
        in_block = t.uniform_blocks
        if in_block:
            blocks.append(BlockInfo(blk.name, blk.stage, blk.size, set_, binding))
        for (name, typ, arr, src, sem), off in zip(blk.members, blk.offsets):
            value = None
            tex = None
            if "channel" in src:
                v = values[src["channel"]]
                value = tuple(v["value"]) if isinstance(v["value"], list) else (v["value"],)
                tex = v.get("sampler")
            uniforms.append(UniformInfo(name, typ, blk.name if in_block else None,
                                        off if in_block else None, arr, src, sem, value, tex))
    samplers = tuple(b.samplers)
    attributes = [AttributeInfo(POSITION.name, POSITION.type, POSITION.location,
                                POSITION.semantic, 0)]
    if lit:
        attributes.append(AttributeInfo(NORMAL.name, NORMAL.type, NORMAL.location,
                                        NORMAL.semantic, 0))
    for s in texcoord_sets:
        attributes.append(AttributeInfo(f"fx_texcoord{s}", "vec2", b.texcoord_locations[s],
                                        "TEXCOORD", s))
    sp = t.stage("fragment")
    if sp.declare_outputs:
        outputs = [OutputInfo(sp.frag_color, 0, 0, "color")]
        if plan.factor:
            outputs.append(OutputInfo(sp.frag_factor, 0, 1, "blend_factor"))
    else:
        outputs = [OutputInfo(sp.frag_color, None, None, "color")]
    requires = list(b.requires)
    if plan.state["dual_source"] and t.data["blend"].get("dual_source_feature"):
        requires.append(t.data["blend"]["dual_source_feature"])
    blended = plan.state["enable"]
    # extras: {"double_sided": {exporter profile: bool}}; any exporter saying so wins
    double_sided = any(material.extras.get("double_sided", {}).values())
    states = {
        "transparency": {"mode": mode, "method": plan.method},
        "blend": t.blend_json(plan.state),
        "depth": t.depth_json({"test_enable": True, "func": "GL_LESS",
                               "write_enable": not blended}),
        "raster": t.raster_json({"cull_enable": not double_sided, "cull_face": "GL_BACK",
                                 "front_face": "GL_CCW"}),
    }
    return GeneratedProgram(
        target=t.name, vertex=vertex, fragment=fragment, uniforms=tuple(uniforms),
        blocks=tuple(blocks), samplers=samplers, attributes=tuple(attributes),
        outputs=tuple(outputs), states=states, requires=tuple(sorted(set(requires))),
        values=values, diagnostics=tuple(b.diags))


def _values(material: ResolvedMaterial, applied: list[str], b: _Builder) -> dict:
    """Every channel's value as the manifest records it, applied by the shader or not."""
    out: dict = {}
    by_channel = {c: s.name for s in b.samplers for c in s.channels}
    for name in CHANNELS:
        ch = material.channels.get(name)
        is_float = name in FLOAT_CHANNELS
        entry: dict = {
            "uniform": f"fx_{name}",
            "kind": ch.kind if ch is not None else ("float" if is_float else "color"),
            "value": _float_value(name, ch) if is_float else list(_color_value(ch)),
            "default": ch is None,
            "applied": name in applied,
            "param": ch.param if ch is not None else None,
        }
        if ch is not None and ch.kind == "texture":
            entry["value"] = FLOAT_DEFAULTS[name] if is_float else list(COLOR_DEFAULT)
            entry["texcoord"] = ch.texcoord
            entry["input_set"] = ch.input_set if ch.input_set is not None else 0
            rs = ch.texture
            if name in by_channel:
                entry["sampler"] = by_channel[name]
            elif rs is not None:
                img = rs.image
                entry["image"] = None if img is None else {
                    "id": img.id, "uri": img.uri, "path": img.path, "exists": img.exists}
                entry["sampler_sid"] = rs.sid
                entry["collada_states"] = _filled(rs.states).to_json()
        if ch is not None and ch.param and ch.param in material.params:
            entry["semantic"] = material.params[ch.param].semantic
        out[name] = entry
    return out
