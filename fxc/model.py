"""The effect model: what a COLLADA document says about effects, as frozen data.

Two layers live here. The *read* layer (Effect, Profile, Technique, Param, ...) mirrors
the document: values are as written, references are still sids and URIs, and every
object remembers the file and line it came from. The *resolved* layer (ResolvedMaterial
and friends) is what `fxc.resolve` makes of it: one entry per material, every channel
turned into a colour, a float or a texture with its image and sampler states, and every
value tagged with the declaration that won. Later stages (generators, the renderer) only
ever see the resolved layer, so they never need to know COLLADA's scoping rules.

Mappings are plain dicts inside frozen dataclasses: the objects are never mutated after
construction and never hashed, and dicts keep document order, which the output relies on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

Severity = Literal["error", "warning", "info"]


@dataclass(frozen=True)
class Origin:
    """Where a thing was declared: the document (as displayed) and its 1-based line."""

    file: str
    line: int | None = None

    def to_json(self) -> dict:
        return {"file": self.file, "line": self.line}


@dataclass(frozen=True)
class Diagnostic:
    """One finding, with a stable code from `fxc.diagnostics.CODES`.

    `path` is an element path inside the document (e.g. `effect[@id='fx']/profile_COMMON`)
    for the tools that want more than a line number.
    """

    severity: Severity
    code: str
    message: str
    file: str | None = None
    line: int | None = None
    path: str | None = None

    def to_json(self) -> dict:
        return {
            "severity": self.severity,
            "code": self.code,
            "message": self.message,
            "file": self.file,
            "line": self.line,
        }

    def format(self) -> str:
        where = one_line(self.file) if self.file else "<input>"
        if self.line is not None:
            where = f"{where}:{self.line}"
        return f"{where}: {self.severity} {self.code}: {self.message}"


_LINE_BREAKS = str.maketrans({"\n": "\\x0a", "\r": "\\x0d"})


def one_line(path: str) -> str:
    """A file name as a `file:line: ...` line shows it: a line break in it (a legal name)
    as \\x0a, so that one diagnostic stays one line to whatever parses them (an editor's
    problem matcher, CI). JSON and SARIF keep the name as it is."""
    return path.translate(_LINE_BREAKS)


# --------------------------------------------------------------------------- values


@dataclass(frozen=True)
class Value:
    """A typed literal as the schemas spell it: `float3`, `bool2`, `int4x4`, `enum`...

    `data` is flat, row-major for matrices (COLLADA writes matrices row by row).
    Strings (enum, string) keep their text as the single item.
    """

    type: str
    data: tuple

    @property
    def floats(self) -> tuple[float, ...]:
        return tuple(float(x) for x in self.data)

    def to_json(self) -> dict:
        return {"type": self.type, "value": [param_value_json(x) if not isinstance(
            x, (bool, int, float, str)) else x for x in self.data]}


@dataclass(frozen=True)
class SamplerStates:
    """Sampler state as written; None means "not written", defaults apply at resolution."""

    wrap_s: str | None = None
    wrap_t: str | None = None
    wrap_p: str | None = None
    minfilter: str | None = None
    magfilter: str | None = None
    mipfilter: str | None = None
    border_color: tuple[float, ...] | None = None
    mipmap_maxlevel: int | None = None
    mipmap_bias: float | None = None
    max_anisotropy: int | None = None
    mipmap_minlevel: int | None = None  # 1.5's <mip_min_level>
    # The COLLADA version whose vocabulary the filter words are in (the resolver fills it
    # with the document's): 1.4.1's NONE is "the default", 1.5's mip NONE is "no mipmaps".
    # Not part of to_json: the manifest's target states say what the words mean.
    version: str | None = None

    def filters_meant(self) -> tuple[str, str, str | None]:
        """(min, mag, mip) filter as sampled: NEAREST or LINEAR each; mip None = no mipmaps.

        Why NONE (and an absent filter) is read as linear: 1.4.1's schema default for all
        three filters is NONE, which says nothing about how to minify or magnify, and the
        conformance suite renders it like LINEAR_MIPMAP_LINEAR / LINEAR (its `singleImage`
        case, which writes no filters, must look like `_reference_oneImage`, which writes
        those). So min and mag NONE are LINEAR, and a 1.4.1 NONE or absent mip filter is
        what a renderer does by default for a mipmapped image: linear between levels.
        1.5 has no NONE for min and mag; its mip filter vocabulary is NONE / NEAREST /
        LINEAR (Direct3D's MipFilter, default LINEAR), where NONE is chosen on purpose and
        turns mipmapping off: level 0 only. 1.4.1's combined spellings
        (LINEAR_MIPMAP_NEAREST...) carry their own mip filter and win over `mipfilter`.
        The words stay as written in the fields (and in the manifest's `collada_states`);
        the targets' sampler states (`Target.sampler_states`) say what they mean.
        """
        def base(word: str | None) -> str:
            return "NEAREST" if (word or "").startswith("NEAREST") else "LINEAR"

        mip: str | None = self.mipfilter or "LINEAR"
        if mip == "NONE":
            mip = None if (self.version or "").startswith("1.5") else "LINEAR"
        if self.minfilter and "_MIPMAP_" in self.minfilter:
            mip = self.minfilter.rsplit("_", 1)[1]
        if mip not in (None, "NEAREST", "LINEAR"):
            mip = "LINEAR"  # an unknown word: the default
        return base(self.minfilter), base(self.magfilter), mip

    def to_json(self) -> dict:
        return {"wrap_s": self.wrap_s, "wrap_t": self.wrap_t, "wrap_p": self.wrap_p,
                "minfilter": self.minfilter, "magfilter": self.magfilter,
                "mipfilter": self.mipfilter,
                "border_color": list(self.border_color) if self.border_color is not None
                else None,
                "mipmap_maxlevel": self.mipmap_maxlevel, "mipmap_minlevel": self.mipmap_minlevel,
                "mipmap_bias": self.mipmap_bias, "max_anisotropy": self.max_anisotropy}


@dataclass(frozen=True)
class Sampler:
    """A `<samplerXX>` newparam value.

    1.4.1 samplers name a surface param by sid in `source`; 1.5 samplers hold an
    `<instance_image url>` in `image_url`. Exporters mix them up, so both are kept.
    """

    type: str  # sampler1D, sampler2D, sampler3D, samplerCUBE, samplerRECT, samplerDEPTH
    source: str | None = None
    image_url: str | None = None
    states: SamplerStates = SamplerStates()
    origin: Origin | None = None


@dataclass(frozen=True)
class Surface:
    """A 1.4.1 `<surface type>` newparam: which image(s) it is initialised from."""

    type: str
    init_from: str | None = None  # an image id
    format: str | None = None
    origin: Origin | None = None


@dataclass(frozen=True)
class Annotation:
    name: str
    value: Value | None


ParamValue = Value | Sampler | Surface | None


@dataclass(frozen=True)
class Param:
    """A `<newparam>`: a declaration in one scope (effect, profile, technique or pass)."""

    sid: str
    value: ParamValue
    semantic: str | None = None
    modifier: str | None = None
    annotations: tuple[Annotation, ...] = ()
    scope: str = "effect"  # effect | profile | technique | pass
    origin: Origin | None = None


@dataclass(frozen=True)
class SetParam:
    """A `<setparam ref>`: a new value for a param declared further out."""

    ref: str
    value: ParamValue
    origin: Origin | None = None


# --------------------------------------------------------------------------- images


@dataclass(frozen=True)
class Image:
    """An `<image>`: a file reference (URI as written) or embedded hex data."""

    id: str | None
    name: str | None = None
    uri: str | None = None
    hex_format: str | None = None
    hex_data: bytes | None = None
    path: str | None = None  # where the file was looked for, relative to the asset root
    exists: bool = False  # the file is there (or the data is embedded)
    origin: Origin | None = None


# --------------------------------------------------------------------------- profile_COMMON

CHANNELS = (
    "emission",
    "ambient",
    "diffuse",
    "specular",
    "shininess",
    "reflective",
    "reflectivity",
    "transparent",
    "transparency",
    "index_of_refraction",
)
FLOAT_CHANNELS = frozenset({"shininess", "reflectivity", "transparency", "index_of_refraction"})
SHADING_CHANNELS = {
    "constant": ("emission", "reflective", "reflectivity", "transparent", "transparency",
                 "index_of_refraction"),
    "lambert": ("emission", "ambient", "diffuse", "reflective", "reflectivity", "transparent",
                "transparency", "index_of_refraction"),
    "phong": CHANNELS,
    "blinn": CHANNELS,
}


@dataclass(frozen=True)
class ChannelSource:
    """One profile_COMMON channel as written: a literal, a `<param ref>` or a `<texture>`."""

    kind: Literal["color", "float", "param", "texture"]
    value: tuple[float, ...] | None = None
    ref: str | None = None
    texture: str | None = None
    texcoord: str | None = None
    opaque: str | None = None  # only on <transparent>; None when the attribute is absent
    extras: dict = field(default_factory=dict)
    origin: Origin | None = None


@dataclass(frozen=True)
class CommonShading:
    """The single shading element of a profile_COMMON technique."""

    model: Literal["constant", "lambert", "phong", "blinn"]
    channels: dict[str, ChannelSource] = field(default_factory=dict)
    origin: Origin | None = None


# --------------------------------------------------------------------------- programmable


@dataclass(frozen=True)
class SourcePiece:
    """A run of shader text and where its line 0 stands (file as displayed, 1-based line).

    `#include "file"` directives inside code text are expanded when the document is read
    (later stages never touch files), so one `<code>` or `<inline>` can become several
    pieces: its own text up to the directive, the included file's pieces, then the rest.
    Line k of `text` (0-based) is line `start.line + k` of `start.file`.
    """

    text: str
    start: Origin


@dataclass(frozen=True)
class CodeBlock:
    """A profile's `<code sid>` text or `<include sid url>` reference.

    `origin.line` is the line on which the text starts, so that shader compiler messages
    can be mapped back to the `.dae`: line k of `text` (0-based) is `origin.line + k`.
    """

    kind: Literal["code", "include"]
    sid: str | None
    text: str | None = None  # code: the text as written; include: the file's text
    url: str | None = None  # include: the URI as written
    path: str | None = None  # include: where it was looked for (relative to the asset root)
    exists: bool = False
    origin: Origin | None = None
    pieces: tuple[SourcePiece, ...] = ()  # `text` with its #include directives expanded

    def text_start(self) -> Origin | None:
        """Where line 0 of `text` stands: the include file's first line, or the `<code>`
        element's line (its text starts right after the start tag)."""
        if self.kind == "include":
            return Origin(self.path, 1) if self.path else None
        return self.origin


@dataclass(frozen=True)
class SourceRef:
    """One piece of a shader's source: inline text (1.5 `<inline>`) or a code/include sid."""

    kind: Literal["inline", "import"]
    text: str | None = None
    ref: str | None = None
    origin: Origin | None = None
    pieces: tuple[SourcePiece, ...] = ()  # inline: `text` with #include directives expanded


@dataclass(frozen=True)
class UniformBinding:
    """`<bind symbol>` (1.4.1) or `<bind_uniform symbol>` (1.5): a uniform's value source."""

    symbol: str
    param: str | None = None  # a param ref
    value: ParamValue = None  # or a literal value
    origin: Origin | None = None


@dataclass(frozen=True)
class AttributeBinding:
    """1.5 `<bind_attribute symbol><semantic>`: which geometry input feeds an attribute."""

    symbol: str
    semantic: str | None
    origin: Origin | None = None


@dataclass(frozen=True)
class Shader:
    """One `<shader stage>`: the stage name as written, its entry point and sources."""

    stage: str  # VERTEXPROGRAM, FRAGMENTPROGRAM (1.4.1) or VERTEX, FRAGMENT, ... (1.5)
    entry: str | None = None
    sources: tuple[SourceRef, ...] = ()
    compiler_target: str | None = None
    compiler_options: str | None = None
    bindings: tuple[UniformBinding, ...] = ()
    origin: Origin | None = None


@dataclass(frozen=True)
class RenderState:
    """One render state of a pass, e.g. `blend_func` with `{"src": ..., "dest": ...}`.

    `values` holds `value` attributes (the state's own under the key "value", those of
    compound children under the child's name); `params` holds `param` references the same
    way; `index` is the state's index attribute (lights, texture units, clip planes).
    """

    name: str
    values: dict[str, str] = field(default_factory=dict)
    params: dict[str, str] = field(default_factory=dict)
    index: int | None = None
    origin: Origin | None = None
    sampler: Sampler | None = None  # texture1D..textureDEPTH: an inline <value> sampler


@dataclass(frozen=True)
class Pass:
    sid: str | None
    params: tuple[Param, ...] = ()
    setparams: tuple[SetParam, ...] = ()
    states: tuple[RenderState, ...] = ()  # in document order
    shaders: tuple[Shader, ...] = ()
    attributes: tuple[AttributeBinding, ...] = ()
    bindings: tuple[UniformBinding, ...] = ()  # 1.5 <program>-level bind_uniform
    evaluate: dict = field(default_factory=dict)  # 1.5 <evaluate>: render targets, clears
    annotations: tuple[Annotation, ...] = ()
    origin: Origin | None = None


@dataclass(frozen=True)
class Technique:
    sid: str | None
    id: str | None = None
    common: CommonShading | None = None
    params: tuple[Param, ...] = ()
    setparams: tuple[SetParam, ...] = ()
    passes: tuple[Pass, ...] = ()
    extras: dict = field(default_factory=dict)
    origin: Origin | None = None


PROFILE_KINDS = ("COMMON", "GLSL", "GLES2", "GLES", "CG", "BRIDGE")
#: The profiles whose shaders are written by hand (fxc.programmable compiles them).
PROGRAMMABLE_PROFILES = ("GLSL", "GLES2")


@dataclass(frozen=True)
class Profile:
    """A `<profile_XXX>` of an effect. `kind` is the suffix: COMMON, GLSL, GLES2, ..."""

    kind: str
    id: str | None = None
    platform: str | None = None  # platform= (GLSL, CG, GLES) or platforms= (GLES2)
    language: str | None = None  # profile_GLES2's language= (GLSL or GLSLES)
    params: tuple[Param, ...] = ()
    techniques: tuple[Technique, ...] = ()
    images: tuple[Image, ...] = ()
    code: tuple[CodeBlock, ...] = ()  # <code>/<include> in document order
    extras: dict = field(default_factory=dict)
    origin: Origin | None = None


@dataclass(frozen=True)
class Effect:
    id: str | None
    name: str | None = None
    params: tuple[Param, ...] = ()
    profiles: tuple[Profile, ...] = ()
    images: tuple[Image, ...] = ()
    extras: dict = field(default_factory=dict)
    origin: Origin | None = None
    # an effect of another document (`other.dae#fx`): that document's library images and
    # version, which its image ids and sampler defaults refer to; None for a local effect
    home_images: tuple[Image, ...] | None = None
    home_version: str | None = None


# --------------------------------------------------------------------------- materials


@dataclass(frozen=True)
class TechniqueHint:
    platform: str | None
    profile: str | None
    ref: str | None
    origin: Origin | None = None


@dataclass(frozen=True)
class Material:
    id: str | None
    name: str | None
    effect_url: str | None
    setparams: tuple[SetParam, ...] = ()
    hints: tuple[TechniqueHint, ...] = ()
    origin: Origin | None = None


@dataclass(frozen=True)
class VertexInputBinding:
    """`<bind_vertex_input semantic input_semantic input_set>` of an instance_material."""

    semantic: str
    input_semantic: str | None
    input_set: int | None
    origin: Origin | None = None


@dataclass(frozen=True)
class MaterialInstance:
    """A scene's `<instance_material symbol target>`: how geometry feeds a material."""

    symbol: str | None
    target: str  # the material URI as written
    vertex_inputs: tuple[VertexInputBinding, ...] = ()
    binds: tuple[tuple[str, str], ...] = ()  # (semantic, target SID path)
    origin: Origin | None = None
    # The geometry this instance binds the material to (the instance_geometry url, or the
    # geometry an instance_controller's skin/morph names) and the TEXCOORD sets its mesh
    # primitives for `symbol` have (an input without `set` counts as set 0). None: not
    # known (another document's geometry, no mesh), so the resolver cannot check sets.
    geometry: str | None = None
    texcoord_sets: tuple[int, ...] | None = None


@dataclass(frozen=True)
class DocumentModel:
    """Everything the readers took from one document, in document order."""

    source: str
    collada_version: str
    images: tuple[Image, ...] = ()
    effects: tuple[Effect, ...] = ()
    materials: tuple[Material, ...] = ()
    instances: tuple[MaterialInstance, ...] = ()


# --------------------------------------------------------------------------- resolved


@dataclass(frozen=True)
class ResolvedImage:
    id: str | None
    uri: str | None  # as written
    path: str | None  # where it was looked for, relative to the asset root (or archive)
    exists: bool
    embedded: bool = False
    origin: Origin | None = None

    def to_json(self) -> dict:
        return {"id": self.id, "path": self.path, "exists": self.exists}


# The schemas' defaults differ by version: 1.5 says LINEAR filtering and no level cap
# (mip_max_level 0); 1.4.1 says NONE for the filters and 255 for mipmap_maxlevel. NONE
# is kept as written; 1.4.1's is sampled as LINEAR_MIPMAP_LINEAR / LINEAR
# (`SamplerStates.filters_meant` says why).
DEFAULT_SAMPLER_STATES = SamplerStates(
    wrap_s="WRAP", wrap_t="WRAP", wrap_p="WRAP", minfilter="LINEAR", magfilter="LINEAR",
    mipfilter="LINEAR", border_color=(0.0, 0.0, 0.0, 0.0), mipmap_maxlevel=0,
    mipmap_bias=0.0, max_anisotropy=1, mipmap_minlevel=0, version="1.5.0",
)
DEFAULT_SAMPLER_STATES_141 = SamplerStates(
    wrap_s="WRAP", wrap_t="WRAP", wrap_p="WRAP", minfilter="NONE", magfilter="NONE",
    mipfilter="NONE", border_color=(0.0, 0.0, 0.0, 0.0), mipmap_maxlevel=255,
    mipmap_bias=0.0, max_anisotropy=1, mipmap_minlevel=0, version="1.4.1",
)


@dataclass(frozen=True)
class ResolvedSampler:
    type: str
    image: ResolvedImage | None
    states: SamplerStates  # every field filled (defaults applied)
    sid: str | None = None
    origin: Origin | None = None

    def states_json(self) -> dict:
        s = self.states
        return {
            "wrap_s": s.wrap_s, "wrap_t": s.wrap_t, "minfilter": s.minfilter,
            "magfilter": s.magfilter, "mipfilter": s.mipfilter,
            "border_color": list(s.border_color or ()),
        }


@dataclass(frozen=True)
class ResolvedChannel:
    """A profile_COMMON channel after resolution: exactly one of value / texture is set."""

    name: str
    kind: Literal["color", "float", "texture"]
    value: tuple[float, ...] | None = None
    texture: ResolvedSampler | None = None
    texcoord: str | None = None
    input_set: int | None = None
    param: str | None = None  # the sid that supplied it, when it came through a param
    origin: Origin | None = None

    def to_json(self) -> dict:
        out: dict = {"kind": self.kind, "origin": self.origin.to_json() if self.origin else None}
        if self.value is not None:
            out["value"] = list(self.value)
        if self.texture is not None:
            out["image"] = self.texture.image.id if self.texture.image else None
            out["texcoord"] = self.texcoord
            out["input_set"] = self.input_set
            out["sampler"] = self.texture.states_json()
        if self.param is not None:
            out["param"] = self.param
        return out


@dataclass(frozen=True)
class ResolvedParam:
    sid: str
    value: ParamValue
    semantic: str | None
    modifier: str | None
    annotations: tuple[Annotation, ...]
    origin: Origin | None  # the declaration or override that won

    def to_json(self) -> dict:
        out = {"value": param_value_json(self.value),
               "origin": self.origin.to_json() if self.origin else None}
        if self.semantic:
            out["semantic"] = self.semantic
        if self.modifier:
            out["modifier"] = self.modifier
        if self.annotations:
            by_name: dict[str, list] = {}
            for a in self.annotations:
                by_name.setdefault(a.name, []).append(param_value_json(a.value))
            # several of one name: a list, in document order
            out["annotations"] = {k: v[0] if len(v) == 1 else v for k, v in by_name.items()}
        return out


def param_value_json(v: object) -> object:
    """Any value a param, an annotation or an array element can hold, as JSON."""
    if isinstance(v, Value):
        return v.to_json()
    if isinstance(v, Sampler):
        return {"type": v.type, "source": v.source, "image_url": v.image_url}
    if isinstance(v, Surface):
        return {"type": "surface", "surface_type": v.type, "init_from": v.init_from}
    return None


@dataclass(frozen=True)
class PassScope:
    """What a programmable pass sees: its params (pass → technique → profile → effect, the
    material's setparams applied) and the samplers its bindings and states use, resolved
    to images. Sampler keys: the param sid; `bind:<symbol>` for a literal sampler in a
    binding; `state:<name>:<index>` for a texture state's inline sampler."""

    params: dict[str, ResolvedParam] = field(default_factory=dict)
    samplers: dict[str, ResolvedSampler] = field(default_factory=dict)


@dataclass(frozen=True)
class ResolvedProgram:
    """A chosen profile_GLSL / profile_GLES2 technique: the model objects the compiler
    needs (code blocks, passes, shaders, states as read) and one PassScope per pass."""

    profile: Profile
    technique: Technique
    passes: tuple[PassScope, ...] = ()


@dataclass(frozen=True)
class ResolvedMaterial:
    """One material (or an effect no material uses, with `id` None), fully resolved.

    `profile`/`technique` are the target-independent choice (`fxc inspect`'s summary);
    `variants` holds, per output target, the material resolved with the technique that
    target picks (its own profile order, see `profiles/<target>.toml`), so a material can
    be profile_GLSL on `glsl` and profile_COMMON on `gles2`. `for_target` reads it.
    """

    id: str | None
    name: str | None
    effect: str | None
    profile: str | None  # COMMON, GLSL, ...
    technique: str | None  # technique sid
    technique_reason: str = ""
    shading: str | None = None  # constant | lambert | phong | blinn for COMMON
    channels: dict[str, ResolvedChannel] = field(default_factory=dict)
    transparent_mode: str | None = None  # A_ONE, RGB_ZERO, A_ZERO, RGB_ONE when transparent
    params: dict[str, ResolvedParam] = field(default_factory=dict)
    extras: dict = field(default_factory=dict)
    instanced: bool = False  # some scene node binds this material (what a viewer would draw)
    origin: Origin | None = None
    program: ResolvedProgram | None = None  # profile_GLSL / profile_GLES2 techniques
    # bind_vertex_input of the instances: effect semantic → (input_semantic, input_set)
    vertex_inputs: dict[str, tuple[str | None, int | None]] = field(default_factory=dict)
    variants: dict[str, ResolvedMaterial] = field(default_factory=dict)

    def for_target(self, target: str) -> ResolvedMaterial:
        """The material as `target` compiles it (itself when no per-target choice exists)."""
        return self.variants.get(target, self)


@dataclass(frozen=True)
class ResolvedDocument:
    source: str
    collada_version: str
    materials: tuple[ResolvedMaterial, ...]
    effects: tuple[Effect, ...]
    images: tuple[ResolvedImage, ...]
    diagnostics: tuple[Diagnostic, ...]
