"""A target profile as an object: the data of `profiles/<name>.toml` plus its spelling rules.

Templates never ask "which target is this?"; they ask a `StageSpelling` how to write an
input, an output, a texture lookup or a uniform block, and the answer comes from the
profile's data. Behaviour that is not data (the shape of a Vulkan sampler description)
lives in a small subclass (`fxc.targets.vulkan`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

# The GL texture parameter of each COLLADA wrap axis (a target lists the axes it has).
_GL_WRAP_AXES = {"wrap_s": "GL_TEXTURE_WRAP_S", "wrap_t": "GL_TEXTURE_WRAP_T",
                 "wrap_p": "GL_TEXTURE_WRAP_R"}
_FIXED_BORDERS = {
    (0.0, 0.0, 0.0, 0.0): "VK_BORDER_COLOR_FLOAT_TRANSPARENT_BLACK",
    (0.0, 0.0, 0.0, 1.0): "VK_BORDER_COLOR_FLOAT_OPAQUE_BLACK",
    (1.0, 1.0, 1.0, 1.0): "VK_BORDER_COLOR_FLOAT_OPAQUE_WHITE",
}


@dataclass(frozen=True)
class SamplerIssue:
    """A sampler state the target cannot express, and what was used instead."""

    state: str
    wanted: str
    used: str
    kind: str = "unsupported"  # unsupported | requires


@dataclass(frozen=True)
class Target:
    """One output target, built from its profile data (see `fxc.targets.load_target`)."""

    name: str
    data: dict[str, Any] = field(repr=False)

    # ------------------------------------------------------------------ plain data
    @property
    def description(self) -> str:
        return self.data["description"]

    @property
    def version_line(self) -> str:
        return self.data["version_line"]

    @property
    def spirv(self) -> bool:
        return bool(self.data["spirv"])

    @property
    def glslang_args(self) -> tuple[str, ...]:
        return tuple(self.data["glslang_args"])

    @property
    def max_lights(self) -> int:
        return int(self.data["limits"]["max_lights"])

    @property
    def max_vertex_attribs(self) -> int:
        return int(self.data["limits"]["max_vertex_attribs"])

    @property
    def dual_source_blend(self) -> bool:
        return bool(self.data["blend"]["dual_source"])

    @property
    def constant_blend(self) -> bool:
        return bool(self.data["blend"]["constant_color"])

    @property
    def uniform_blocks(self) -> bool:
        return bool(self.data["binding"]["uniform_blocks"])

    @property
    def descriptor_sets(self) -> bool:
        return bool(self.data["binding"]["descriptor_sets"])

    @property
    def explicit_attribute_locations(self) -> bool:
        """Whether vertex inputs are written with `layout(location = N)`."""
        return bool(self.data["binding"]["explicit_attribute_locations"])

    @property
    def explicit_varying_locations(self) -> bool:
        """Whether varyings are matched by location (Vulkan) rather than by name."""
        return bool(self.data["binding"]["explicit_varying_locations"])

    @property
    def explicit_output_locations(self) -> bool:
        """Whether fragment outputs are written with `layout(location = N)`."""
        return bool(self.data["binding"]["explicit_output_locations"])

    @property
    def dual_source_feature(self) -> str | None:
        """The device feature dual-source blending needs (Vulkan's dualSrcBlend), if any."""
        return self.data["blend"].get("dual_source_feature")

    @property
    def technique_order(self) -> tuple[str, ...]:
        """The profiles whose techniques this target compiles, in the order it prefers."""
        return tuple(self.data["programmable"]["technique_order"])

    @property
    def builtin_names(self) -> dict[str, str]:
        """Hand-written GLSL built-ins the target spells otherwise (gl_VertexID ->
        gl_VertexIndex on Vulkan)."""
        return self.data.get("programmable", {}).get("builtin_names", {})

    @property
    def params_block_binding(self) -> tuple[int, int]:
        """(set, binding) of FxParams, the block loose hand-written uniforms move into."""
        pb = self.data.get("programmable", {}).get("params_block", {"set": 1, "binding": 0})
        return pb["set"], pb["binding"]

    @property
    def sampler_types(self) -> tuple[str, ...]:
        return tuple(self.data["sampler"]["sampler_types"])

    @property
    def reserved_prefixes(self) -> tuple[str, ...]:
        return tuple(self.data["identifiers"]["reserved_prefixes"])

    @property
    def reserved_words(self) -> frozenset[str]:
        ids = self.data["identifiers"]
        return frozenset(ids["keywords"]) | frozenset(ids["builtins"]) | frozenset(
            ids.get("macros", ()))

    def stage(self, stage: str) -> StageSpelling:
        """The spelling helper the templates get as `t` for one stage."""
        return StageSpelling(self, stage)

    # ------------------------------------------------------------------ resources
    def block_binding(self, block: str) -> tuple[int | None, int | None]:
        """(set, binding) of a uniform block; set is None where the target has no sets."""
        entry = self.data["binding"]["blocks"].get(block)
        if entry is None:
            return None, None
        s = entry.get("set") if self.descriptor_sets else None
        return s, entry.get("binding")

    def sampler_binding(self, index: int) -> tuple[int | None, int | None, int | None]:
        """(unit, set, binding) for the index-th sampler of a program."""
        b = self.data["binding"]
        if self.descriptor_sets:
            return None, b["sampler_set"], b["first_sampler_binding"] + index
        return b["first_sampler_unit"] + index, None, None

    def texture_fn(self, sampler_type: str) -> str:
        return self.data["spelling"]["texture"][sampler_type]

    # ------------------------------------------------------------------ states
    def blend_json(self, blend: dict) -> dict:
        """The blend state as the manifest writes it for this target (GL enum names)."""
        return dict(blend)

    def depth_json(self, depth: dict) -> dict:
        return dict(depth)

    def raster_json(self, raster: dict) -> dict:
        return dict(raster)

    def sampler_states(self, states) -> tuple[dict, list[SamplerIssue]]:
        """Map filled-in COLLADA `SamplerStates` to GL texture parameters for this target.

        Returns the parameters (GL enum names) and the states the target could not express,
        each with what was used instead, so that the caller can report them.
        """
        issues: list[SamplerIssue] = []
        wraps = {}
        axes = self.data["sampler"].get("wrap_axes", list(_GL_WRAP_AXES))
        for axis in axes:  # ES 2.0 has no GL_TEXTURE_WRAP_R (no 3D textures)
            wraps[_GL_WRAP_AXES[axis]] = self._wrap(getattr(states, axis) or "WRAP", axis,
                                                    issues)
        # 1.4.1's NONE means LINEAR_MIPMAP_LINEAR / LINEAR (filters_meant says why)
        base_min, mag, mip = states.filters_meant()
        out: dict[str, Any] = dict(wraps)
        out["GL_TEXTURE_MIN_FILTER"] = f"GL_{base_min}" if mip is None else \
            f"GL_{base_min}_MIPMAP_{mip}"
        out["GL_TEXTURE_MAG_FILTER"] = f"GL_{mag}"
        border = tuple(float(x) for x in (states.border_color or (0.0, 0.0, 0.0, 0.0)))
        uses_border = any(v == "GL_CLAMP_TO_BORDER" for v in wraps.values())
        if uses_border:
            out["GL_TEXTURE_BORDER_COLOR"] = list(border)
        self._lod(states, out, issues, bias_key="GL_TEXTURE_LOD_BIAS",
                  level_key="GL_TEXTURE_MAX_LEVEL")
        self._anisotropy(states, out, issues, key="GL_TEXTURE_MAX_ANISOTROPY_EXT")
        return out, issues

    # helpers shared with subclasses
    def _wrap(self, mode: str, axis: str, issues: list[SamplerIssue]) -> str:
        s = self.data["sampler"]
        if mode in s["wrap"]:
            return s["wrap"][mode]
        fallback = s["wrap_fallback"].get(mode, "WRAP")
        used = s["wrap"][fallback]
        issues.append(SamplerIssue(axis, mode, used))
        return used

    def _lod(self, states, out: dict, issues: list[SamplerIssue], *, bias_key: str,
             level_key: str) -> None:
        s = self.data["sampler"]
        bias = float(states.mipmap_bias or 0.0)
        if bias:
            if s["lod_bias"]:
                out[bias_key] = bias
            else:
                issues.append(SamplerIssue("mipmap_bias", repr(bias), "0.0"))
        level = _max_level(states.mipmap_maxlevel)
        if level is not None:
            if s["max_level"]:
                out[level_key] = level
            else:
                issues.append(SamplerIssue("mipmap_maxlevel", str(level), "no limit"))
        low = int(states.mipmap_minlevel or 0)
        if low > 0:
            if s.get("min_lod"):
                out["GL_TEXTURE_MIN_LOD"] = float(low)  # clamps the level, as Vulkan's minLod
            else:
                issues.append(SamplerIssue("mipmap_minlevel", str(low), "0"))

    def _anisotropy(self, states, out: dict, issues: list[SamplerIssue], *, key: str) -> None:
        s = self.data["sampler"]
        aniso = int(states.max_anisotropy or 1)
        if states.minfilter == "ANISOTROPIC" and aniso <= 1:
            aniso = 16
        if aniso > 1:
            out[key] = float(aniso)
            if s["anisotropy"] != "core":
                issues.append(SamplerIssue("max_anisotropy", str(aniso), s["anisotropy"],
                                           kind="requires"))


def _max_level(level: int | None) -> int | None:
    """COLLADA's mipmap_maxlevel as a GL/Vulkan limit; None means "no limit".

    The 1.4.1 schema's default for sampler2D is 255 (no limit) and fxc's resolver fills 0
    when nothing is written, so both 0 and 255 mean "no limit" here.
    """
    if level is None or int(level) in (0, 255):
        return None
    return int(level)


@dataclass(frozen=True)
class StageSpelling:
    """What a template for one stage needs to know about the target, as strings."""

    target: Target
    stage: str

    @property
    def _s(self) -> dict:
        return self.target.data["stages"][self.stage]

    @property
    def _b(self) -> dict:
        return self.target.data["binding"]

    @property
    def version(self) -> str:
        return self.target.version_line

    @property
    def precision(self) -> list[str]:
        return list(self._s["precision"])

    @property
    def in_(self) -> str:
        return self._s["in"]

    @property
    def out_(self) -> str:
        return self._s["out"]

    @property
    def uniform_blocks(self) -> bool:
        return self.target.uniform_blocks

    @property
    def declare_outputs(self) -> bool:
        return bool(self.target.data["spelling"]["declare_outputs"])

    @property
    def frag_color(self) -> str:
        return self.target.data["spelling"]["frag_color"]

    @property
    def frag_factor(self) -> str:
        return self.target.data["spelling"]["frag_factor"]

    def texture(self, sampler_type: str) -> str:
        return self.target.texture_fn(sampler_type)

    def loc_in(self, location: int) -> str:
        """`layout(location = N) ` for a stage input where the target writes locations."""
        t = self.target
        explicit = t.explicit_attribute_locations if self.stage == "vertex" \
            else t.explicit_varying_locations
        return f"layout(location = {location}) " if explicit else ""

    def loc_out(self, location: int) -> str:
        t = self.target
        explicit = t.explicit_varying_locations if self.stage == "vertex" \
            else t.explicit_output_locations
        return f"layout(location = {location}) " if explicit else ""

    def dual_out(self, index: int) -> str:
        """The qualifier of the fragment outputs of dual-source blending."""
        return self._b["dual_source_output"].format(index=index)

    def block_qualifier(self, block: str) -> str:
        """`layout(std140[, set = S, binding = B]) ` before `uniform Block {`."""
        parts = [self._b["block_layout"]]
        s, b = self.target.block_binding(block)
        if self.target.descriptor_sets:
            parts += [f"set = {s}", f"binding = {b}"]
        return f"layout({', '.join(parts)}) "

    def sampler_qualifier(self, set_: int | None, binding: int | None) -> str:
        if self.target.descriptor_sets:
            return f"layout(set = {set_}, binding = {binding}) "
        return ""
