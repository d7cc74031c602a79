"""Vulkan: the parts of a target that are shapes rather than spellings.

A Vulkan pipeline and sampler are described by create-info structures, not by GL calls, so
the manifest gives their field names and Vk enum names beside the GL names every target
carries. Everything else about Vulkan is data in `profiles/vulkan.toml`.
"""

from __future__ import annotations

from typing import Any

from .base import _FIXED_BORDERS, SamplerIssue, Target, _max_level

_VK_FACTOR = {
    "GL_ZERO": "VK_BLEND_FACTOR_ZERO",
    "GL_ONE": "VK_BLEND_FACTOR_ONE",
    "GL_SRC_COLOR": "VK_BLEND_FACTOR_SRC_COLOR",
    "GL_ONE_MINUS_SRC_COLOR": "VK_BLEND_FACTOR_ONE_MINUS_SRC_COLOR",
    "GL_DST_COLOR": "VK_BLEND_FACTOR_DST_COLOR",
    "GL_ONE_MINUS_DST_COLOR": "VK_BLEND_FACTOR_ONE_MINUS_DST_COLOR",
    "GL_SRC_ALPHA": "VK_BLEND_FACTOR_SRC_ALPHA",
    "GL_ONE_MINUS_SRC_ALPHA": "VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA",
    "GL_DST_ALPHA": "VK_BLEND_FACTOR_DST_ALPHA",
    "GL_ONE_MINUS_DST_ALPHA": "VK_BLEND_FACTOR_ONE_MINUS_DST_ALPHA",
    "GL_CONSTANT_COLOR": "VK_BLEND_FACTOR_CONSTANT_COLOR",
    "GL_ONE_MINUS_CONSTANT_COLOR": "VK_BLEND_FACTOR_ONE_MINUS_CONSTANT_COLOR",
    "GL_CONSTANT_ALPHA": "VK_BLEND_FACTOR_CONSTANT_ALPHA",
    "GL_ONE_MINUS_CONSTANT_ALPHA": "VK_BLEND_FACTOR_ONE_MINUS_CONSTANT_ALPHA",
    "GL_SRC1_COLOR": "VK_BLEND_FACTOR_SRC1_COLOR",
    "GL_ONE_MINUS_SRC1_COLOR": "VK_BLEND_FACTOR_ONE_MINUS_SRC1_COLOR",
    "GL_SRC1_ALPHA": "VK_BLEND_FACTOR_SRC1_ALPHA",
    "GL_ONE_MINUS_SRC1_ALPHA": "VK_BLEND_FACTOR_ONE_MINUS_SRC1_ALPHA",
}
_VK_OP = {"GL_FUNC_ADD": "VK_BLEND_OP_ADD", "GL_FUNC_SUBTRACT": "VK_BLEND_OP_SUBTRACT",
          "GL_FUNC_REVERSE_SUBTRACT": "VK_BLEND_OP_REVERSE_SUBTRACT",
          "GL_MIN": "VK_BLEND_OP_MIN", "GL_MAX": "VK_BLEND_OP_MAX"}
_VK_COMPARE = {"GL_NEVER": "VK_COMPARE_OP_NEVER", "GL_LESS": "VK_COMPARE_OP_LESS",
               "GL_EQUAL": "VK_COMPARE_OP_EQUAL", "GL_LEQUAL": "VK_COMPARE_OP_LESS_OR_EQUAL",
               "GL_GREATER": "VK_COMPARE_OP_GREATER", "GL_NOTEQUAL": "VK_COMPARE_OP_NOT_EQUAL",
               "GL_GEQUAL": "VK_COMPARE_OP_GREATER_OR_EQUAL", "GL_ALWAYS": "VK_COMPARE_OP_ALWAYS"}
_VK_CULL = {"GL_BACK": "VK_CULL_MODE_BACK_BIT", "GL_FRONT": "VK_CULL_MODE_FRONT_BIT",
            "GL_FRONT_AND_BACK": "VK_CULL_MODE_FRONT_AND_BACK"}
_VK_FRONT = {"GL_CCW": "VK_FRONT_FACE_COUNTER_CLOCKWISE", "GL_CW": "VK_FRONT_FACE_CLOCKWISE"}


def vk_blend_factor(gl_name: str) -> str:
    return _VK_FACTOR[gl_name]


class VulkanTarget(Target):
    """Adds `vk` create-info fields to the states; maps samplers to VkSamplerCreateInfo."""

    def blend_json(self, blend: dict) -> dict:
        out = dict(blend)
        out["vk"] = {
            "blendEnable": bool(blend["enable"]),
            "srcColorBlendFactor": _VK_FACTOR[blend["src_color"]],
            "dstColorBlendFactor": _VK_FACTOR[blend["dst_color"]],
            "colorBlendOp": _VK_OP[blend["op"]],
            "srcAlphaBlendFactor": _VK_FACTOR[blend["src_alpha"]],
            "dstAlphaBlendFactor": _VK_FACTOR[blend["dst_alpha"]],
            "alphaBlendOp": _VK_OP[blend["op"]],
            "blendConstants": blend["constant"],
        }
        return out

    def depth_json(self, depth: dict) -> dict:
        out = dict(depth)
        out["vk"] = {"depthTestEnable": depth["test_enable"],
                     "depthWriteEnable": depth["write_enable"],
                     "depthCompareOp": _VK_COMPARE[depth["func"]]}
        return out

    def raster_json(self, raster: dict) -> dict:
        out = dict(raster)
        out["vk"] = {
            "cullMode": _VK_CULL[raster["cull_face"]] if raster["cull_enable"]
            else "VK_CULL_MODE_NONE",
            "frontFace": _VK_FRONT[raster["front_face"]],
        }
        return out

    def sampler_states(self, states) -> tuple[dict, list[SamplerIssue]]:
        """VkSamplerCreateInfo fields (names as in the Vulkan spec) for COLLADA states."""
        issues: list[SamplerIssue] = []
        # 1.4.1's NONE means LINEAR_MIPMAP_LINEAR / LINEAR (filters_meant says why)
        base_min, mag, mip = states.filters_meant()
        out: dict[str, Any] = {
            "magFilter": f"VK_FILTER_{mag}",
            "minFilter": f"VK_FILTER_{base_min}",
            "mipmapMode": f"VK_SAMPLER_MIPMAP_MODE_{mip or 'NEAREST'}",
            "addressModeU": self._wrap(states.wrap_s or "WRAP", "wrap_s", issues),
            "addressModeV": self._wrap(states.wrap_t or "WRAP", "wrap_t", issues),
            "addressModeW": self._wrap(states.wrap_p or "WRAP", "wrap_p", issues),
            "mipLodBias": 0.0,
            "anisotropyEnable": False,
            "maxAnisotropy": 1.0,
            "minLod": 0.0,
            # No mip filter: sample level 0 only (the Vulkan spec's recommended 0.25).
            "maxLod": 0.25 if mip is None else "VK_LOD_CLAMP_NONE",
        }
        level = _max_level(states.mipmap_maxlevel)
        if level is not None and mip is not None:
            out["maxLod"] = float(level)
        if states.mipmap_minlevel and mip is not None:
            out["minLod"] = float(states.mipmap_minlevel)
        out["mipLodBias"] = float(states.mipmap_bias or 0.0)
        extra: dict = {}
        self._anisotropy(states, extra, issues, key="maxAnisotropy")
        if extra:
            out["anisotropyEnable"] = True
            out["maxAnisotropy"] = extra["maxAnisotropy"]
        if any(out[k] == "VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_BORDER"
               for k in ("addressModeU", "addressModeV", "addressModeW")):
            border = tuple(float(x) for x in (states.border_color or (0.0, 0.0, 0.0, 0.0)))
            fixed = _FIXED_BORDERS.get(border)
            if fixed is None:
                fixed = _nearest_border(border)
                issues.append(SamplerIssue("border_color", " ".join(f"{x:g}" for x in border),
                                           fixed))
            out["borderColor"] = fixed
        return out, issues


def _nearest_border(color: tuple[float, ...]) -> str:
    def dist(c: tuple[float, ...]) -> float:
        return sum((a - b) ** 2 for a, b in zip(c, color))

    return _FIXED_BORDERS[min(sorted(_FIXED_BORDERS), key=dist)]
