"""Render and sampler state from the manifest as OpenGL calls, shared by `gl` and `gles2`.

Both backends hand in a PyOpenGL module (`OpenGL.GL` or `OpenGL.GLES2`): the two have the
same entry points for everything used here, so the state code exists once. Enum names come
from the manifest spelled as in the GL headers (`GL_ONE_MINUS_SRC_ALPHA`); a name the API
lacks (GL_SRC1_COLOR on ES 2.0) is a diagnostic and the default is kept.
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType

from ..diagnostics import make
from ..model import Diagnostic
from .engine import BackendError, BlendState, DepthState, Frame, PreparedPass, RasterState

# Extension enums PyOpenGL keeps in extension modules rather than the core namespace.
_EXTRA_ENUMS = {
    "GL_TEXTURE_MAX_ANISOTROPY_EXT": 0x84FE,
    "GL_TEXTURE_MAX_ANISOTROPY": 0x84FE,
    "GL_MAX_TEXTURE_MAX_ANISOTROPY_EXT": 0x84FF,
    "GL_DEPTH_COMPONENT24_OES": 0x81A6,
    "GL_CLAMP_TO_BORDER": 0x812D,
    "GL_TEXTURE_BORDER_COLOR": 0x1004,
}

#: Texture parameters reset before each use, so that one material's state never leaks into
#: the next through a texture object they share. (pname, GL default) per API.
GL_TEXTURE_DEFAULTS: dict[str, object] = {
    "GL_TEXTURE_WRAP_S": "GL_REPEAT", "GL_TEXTURE_WRAP_T": "GL_REPEAT",
    "GL_TEXTURE_WRAP_R": "GL_REPEAT",
    "GL_TEXTURE_MIN_FILTER": "GL_NEAREST_MIPMAP_LINEAR", "GL_TEXTURE_MAG_FILTER": "GL_LINEAR",
    "GL_TEXTURE_BORDER_COLOR": [0.0, 0.0, 0.0, 0.0], "GL_TEXTURE_LOD_BIAS": 0.0,
    "GL_TEXTURE_MIN_LOD": -1000.0,
    "GL_TEXTURE_MAX_LEVEL": 1000, "GL_TEXTURE_MAX_ANISOTROPY_EXT": 1.0,
}
GLES2_TEXTURE_DEFAULTS: dict[str, object] = {
    "GL_TEXTURE_WRAP_S": "GL_REPEAT", "GL_TEXTURE_WRAP_T": "GL_REPEAT",
    "GL_TEXTURE_MIN_FILTER": "GL_NEAREST_MIPMAP_LINEAR", "GL_TEXTURE_MAG_FILTER": "GL_LINEAR",
    "GL_TEXTURE_MAX_ANISOTROPY_EXT": 1.0,
}
_ANISOTROPY = "GL_TEXTURE_MAX_ANISOTROPY_EXT"
#: Parameters that mean nothing to a 2D texture: skipped quietly where the API lacks them
#: (ES 2.0 has no GL_TEXTURE_WRAP_R; the gles2 manifest leaves it out, but a hand-edited or
#: older manifest may still carry it).
_IRRELEVANT_2D = frozenset({"GL_TEXTURE_WRAP_R"})


class StateError(Exception):
    """A state the API cannot express; the message is for a diagnostic."""


def enum(gl: ModuleType, name: str) -> int:
    value = getattr(gl, name, None)
    if value is None:
        value = _EXTRA_ENUMS.get(name)
    if value is None:
        raise StateError(f"{name} does not exist in {gl.__name__}")
    return int(value)


def _set(gl: ModuleType, cap: str, on: bool) -> None:
    (gl.glEnable if on else gl.glDisable)(enum(gl, cap))


def apply_blend(gl: ModuleType, b: BlendState) -> list[str]:
    problems: list[str] = []
    gl.glColorMask(*(bool(x) for x in b.color_mask))
    _set(gl, "GL_BLEND", b.enable)
    if not b.enable:
        return problems
    try:
        gl.glBlendFuncSeparate(enum(gl, b.src_color), enum(gl, b.dst_color),
                               enum(gl, b.src_alpha), enum(gl, b.dst_alpha))
        gl.glBlendEquationSeparate(enum(gl, b.op), enum(gl, b.op_alpha or b.op))
    except StateError as exc:
        problems.append(f"blend: {exc}; blending disabled")
        _set(gl, "GL_BLEND", False)
    gl.glBlendColor(*(b.constant or (0.0, 0.0, 0.0, 0.0)))
    return problems


def apply_depth(gl: ModuleType, d: DepthState) -> list[str]:
    _set(gl, "GL_DEPTH_TEST", d.test_enable)
    try:
        gl.glDepthFunc(enum(gl, d.func))
    except StateError as exc:
        gl.glDepthFunc(enum(gl, "GL_LESS"))
        return [f"depth: {exc}; GL_LESS used"]
    gl.glDepthMask(bool(d.write_enable))
    return []


def apply_raster(gl: ModuleType, r: RasterState) -> list[str]:
    _set(gl, "GL_CULL_FACE", r.cull_enable)
    problems = []
    try:
        gl.glCullFace(enum(gl, r.cull_face))
        gl.glFrontFace(enum(gl, r.front_face))
    except StateError as exc:
        problems.append(f"raster: {exc}")
    return problems


def apply_pass_state(gl: ModuleType, p: PreparedPass) -> list[str]:
    """Blend, depth and raster state of a pass; returns what could not be applied."""
    return apply_blend(gl, p.blend) + apply_depth(gl, p.depth) + apply_raster(gl, p.raster)


def apply_texture_parameters(gl: ModuleType, states: dict, defaults: dict, *,
                             anisotropy: bool, target: str = "GL_TEXTURE_2D") -> list[str]:
    """glTexParameter* for the bound `target` texture: the defaults, then the manifest's.

    Values: an enum name (glTexParameteri), an int (glTexParameteri), a float
    (glTexParameterf) or a list (glTexParameterfv).
    """
    problems: list[str] = []
    target = enum(gl, target)
    merged = dict(defaults)
    for k, v in states.items():
        if k not in defaults and k != _ANISOTROPY:
            if k in _IRRELEVANT_2D:
                continue
            problems.append(f"texture parameter {k} is not available; ignored")
            continue
        merged[k] = v
    for pname, value in merged.items():
        if pname == _ANISOTROPY and not anisotropy:
            if pname in states and float(states[pname]) > 1.0:
                problems.append("anisotropic filtering is not available; ignored")
            continue
        try:
            p = enum(gl, pname)
            if isinstance(value, str):
                gl.glTexParameteri(target, p, enum(gl, value))
            elif isinstance(value, bool) or isinstance(value, int):
                gl.glTexParameteri(target, p, int(value))
            elif isinstance(value, float):
                gl.glTexParameterf(target, p, value)
            else:
                gl.glTexParameterfv(target, p, [float(x) for x in value])
        except StateError as exc:
            if pname in states:
                problems.append(f"{pname} = {value}: {exc}; default kept")
    return problems


def upload_cube(gl: ModuleType, tex) -> int:
    """A cube map with `tex` (square) on all six faces, every mip level; returns its name.

    With the texture bound to GL_TEXTURE_CUBE_MAP on the active unit.
    """
    name = int(gl.glGenTextures(1))
    cube = enum(gl, "GL_TEXTURE_CUBE_MAP")
    gl.glBindTexture(cube, name)
    gl.glPixelStorei(enum(gl, "GL_UNPACK_ALIGNMENT"), 1)
    first = enum(gl, "GL_TEXTURE_CUBE_MAP_POSITIVE_X")
    rgba, ubyte = enum(gl, "GL_RGBA"), enum(gl, "GL_UNSIGNED_BYTE")
    for face in range(6):
        for level, ((w, h), data) in enumerate(zip(tex.sizes, tex.levels)):
            gl.glTexImage2D(first + face, level, rgba, w, h, 0, rgba, ubyte, data)
    return name


def draw_passes(frame: Frame, draw: Callable[[PreparedPass, Frame, list[Diagnostic]], None],
                backend: str, diags: list[Diagnostic]) -> None:
    """Every pass of `frame` through `draw`; a pass that fails is an FXC211 and the others
    still draw (PyOpenGL's GLError included: the GL renderers share this)."""
    for p in frame.passes:
        try:
            draw(p, frame, diags)
        except BackendError as exc:
            diags.append(make("error", "FXC211", f"{backend}: {frame.label}: {exc}",
                              file=frame.source))
        except Exception as exc:
            if type(exc).__name__ != "GLError":
                raise
            diags.append(make("error", "FXC211", f"{backend}: {frame.label}: GL error {exc}",
                              file=frame.source))
