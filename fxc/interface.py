"""The shader-interface contract: what an engine feeds every program fxc emits.

Attribute names and locations, the engine's uniform blocks and their members, light
types, fragment outputs and the luminance weights — in one place, because four parties
must agree on them: the profile_COMMON generator (fxc.generate and its templates), the
rewriter of hand-written shaders (fxc.programmable, which maps GL built-ins such as
`gl_Vertex` onto these names), fxc's own preview renderer (fxc.render.engine), and
docs/shader-interface.md, which a test checks against this module. Before, the renderer
imported light types from the generator and profiles/glsl_compat.toml repeated the
attributes and the transform block.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Attribute:
    """A vertex input fed from a COLLADA `<input semantic>`; `{N}` names carry a set."""

    name: str
    type: str
    location: int  # for a `{N}` name: the location of set 0; set N is at location + N
    semantic: str


@dataclass(frozen=True)
class Member:
    """A uniform-block member the engine fills from its scene (`{"scene": ...}`)."""

    name: str
    type: str
    scene: str
    semantic: str | None = None
    per_light: bool = False  # an array of the target's max_lights


@dataclass(frozen=True)
class Block:
    name: str
    stage: str
    members: tuple[Member, ...]


POSITION = Attribute("fx_position", "vec3", 0, "POSITION")
NORMAL = Attribute("fx_normal", "vec3", 1, "NORMAL")
TEXCOORD = Attribute("fx_texcoord{N}", "vec2", 2, "TEXCOORD")
COLOR = Attribute("fx_color", "vec4", 10, "COLOR")
ATTRIBUTES: tuple[Attribute, ...] = (POSITION, NORMAL, TEXCOORD, COLOR)


def texcoord_name(input_set: int) -> str:
    return TEXCOORD.name.replace("{N}", str(input_set))


TRANSFORMS = Block("FxTransforms", "vertex", (
    Member("fx_world_view", "mat4", "world_view", "WORLDVIEW"),
    Member("fx_projection", "mat4", "projection", "PROJECTION"),
    Member("fx_world_view_it", "mat4", "world_view_inverse_transpose",
           "WORLDVIEWINVERSETRANSPOSE"),
))
LIGHTS = Block("FxLights", "fragment", (
    Member("fx_light_color", "vec4", "light.color", per_light=True),
    Member("fx_light_position", "vec4", "light.position", per_light=True),
    Member("fx_light_direction", "vec4", "light.direction", per_light=True),
    Member("fx_light_attenuation", "vec4", "light.attenuation", per_light=True),
    Member("fx_light_count", "int", "light.count"),
))
MATERIAL_BLOCK = "FxMaterial"  # members: fx_<channel>, one per profile_COMMON channel

#: The `a` component of `fx_light_color[i]`: which kind of light slot i holds.
LIGHT_TYPES: dict[str, int] = {"none": 0, "ambient": 1, "directional": 2, "point": 3,
                               "spot": 4}

FRAG_COLOR = "fx_frag_color"    # location 0, index 0
FRAG_FACTOR = "fx_frag_factor"  # location 0, index 1: the dual-source blend factor

#: Rec. 709 / sRGB luminance weights, for one blend factor standing for three (gles2's
#: textured RGB transparency) and the alpha of RGB transparency.
LUMINANCE: tuple[float, float, float] = (0.212671, 0.715160, 0.072169)

#: Names only the rewriter of hand-written shaders introduces, for legacy built-ins that
#: have no engine value (gl_FragData, gl_FrontColor, gl_TexCoord[]).
_REWRITE_ONLY = {
    "fx_frag_data": {"kind": "output", "type": "vec4"},
    "fxv_front_color": {"kind": "varying", "type": "vec4"},
    "fxv_tex_coord": {"kind": "varying", "type": "vec4"},
}


def rewrite_table() -> dict[str, dict]:
    """The interface pieces a rewritten hand-written shader may need, by name.

    attribute: {kind, type, location, semantic}; block: {kind, members: [{name, type,
    scene, semantic}]}; output / varying: {kind, type}. Its set and binding come from the
    target (profiles/<target>.toml [binding.blocks]).
    """
    table: dict[str, dict] = {
        a.name: {"kind": "attribute", "type": a.type, "location": a.location,
                 "semantic": a.semantic} for a in ATTRIBUTES}
    table[TRANSFORMS.name] = {"kind": "block", "members": [
        {"name": m.name, "type": m.type, "scene": m.scene, "semantic": m.semantic}
        for m in TRANSFORMS.members]}
    table[FRAG_COLOR] = {"kind": "output", "type": "vec4"}
    table.update(_REWRITE_ONLY)
    return table
