"""The engine side of the shader interface: what a backend must feed a compiled pass.

`fxc.compile` writes, per material, target and pass, the shader files and an interface in
`manifest.json` (docs/shader-interface.md): attributes by COLLADA semantic and input set,
uniforms with their source (`{"scene": ...}` for values the engine computes, `{"channel":
...}` with the material's value), std140 blocks with offsets, samplers with their image and
sampler states in the target's spelling, and blend/depth/raster states. `Engine.prepare`
turns one such pass, plus the preview scene, into a `PreparedPass` of plain bytes and
arrays, so that the backends only upload and draw: none of them interprets COLLADA or
the manifest, and all of them are fed the same numbers.

Engine values (`{"scene": name}`), computed from `fxc.render.scene`:

- `world_view`, `projection`, `world_view_inverse_transpose` (and `world`, `view`,
  `view_projection`, `world_view_projection` for programs that ask): 4x4 matrices. The
  projection follows the backend's clip-space convention (`Clip`).
- `light.color` = (r, g, b, type) with type from `fxc.interface.LIGHT_TYPES`;
  `light.position` = view-space position, w = 1; `light.direction` = view-space direction
  the light travels, w = cos(falloff_angle) for spots (COLLADA's falloff_angle read like
  GL_SPOT_CUTOFF: the half angle, 180 = no cone); `light.attenuation` = (constant, linear,
  quadratic, falloff_exponent); `light.count`.

Matrices in the manifest are row-major (COLLADA writes them row by row) and are uploaded
column-major, as GLSL expects; std140 pads every matrix column and array element to 16
bytes. The sphere has no vertex colours: COLOR is fed white; a texcoord set beyond 1 is
fed set 0 and any other missing input zeros, each with a warning (FXC215).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from ..diagnostics import make
from ..interface import LIGHT_TYPES
from ..model import Diagnostic
from .scene import Clip, Scene, checker_background, default_scene
from .textures import TextureData, TextureLoader

_COMPONENTS = {"float": 1, "int": 1, "bool": 1, "vec2": 2, "vec3": 3, "vec4": 4,
               "ivec2": 2, "ivec3": 3, "ivec4": 4, "bvec2": 2, "bvec3": 3, "bvec4": 4,
               "mat2": 4, "mat3": 9, "mat4": 16}
_INT_TYPES = {"int", "bool", "ivec2", "ivec3", "ivec4", "bvec2", "bvec3", "bvec4"}
_MATRIX_SIZE = {"mat2": 2, "mat3": 3, "mat4": 4}
_SAMPLER_KINDS = {"sampler2D": "2d", "samplerCube": "cube"}


# --------------------------------------------------------------------------- prepared data


@dataclass(frozen=True)
class RenderJob:
    """What a backend is asked to draw: the passes of one material for one target.

    `passes` are the manifest's pass dicts; shader paths in them are relative to
    `build_dir` (the compile output), image paths to `asset_root`.
    """

    passes: tuple[dict, ...]
    target: str
    build_dir: str
    asset_root: str
    width: int
    height: int
    source: str | None = None  # the document, for diagnostics
    label: str = ""  # material id, for diagnostics


@dataclass(frozen=True)
class BlendState:
    enable: bool = False
    src_color: str = "GL_ONE"
    dst_color: str = "GL_ZERO"
    src_alpha: str = "GL_ONE"
    dst_alpha: str = "GL_ZERO"
    op: str = "GL_FUNC_ADD"
    constant: tuple[float, float, float, float] | None = None
    dual_source: bool = False
    vk: dict | None = None
    op_alpha: str | None = None  # None: the same as `op`
    color_mask: tuple[bool, bool, bool, bool] = (True, True, True, True)


@dataclass(frozen=True)
class DepthState:
    test_enable: bool = True
    func: str = "GL_LESS"
    write_enable: bool = True
    vk: dict | None = None


@dataclass(frozen=True)
class RasterState:
    cull_enable: bool = True
    cull_face: str = "GL_BACK"
    front_face: str = "GL_CCW"
    vk: dict | None = None


@dataclass(frozen=True, eq=False)
class AttributeFeed:
    name: str
    location: int
    data: np.ndarray  # (vertices, components) float32


@dataclass(frozen=True, eq=False)
class BlockFeed:
    name: str
    set: int | None
    binding: int | None
    stage: str
    data: bytes  # std140, exactly the block's size


@dataclass(frozen=True, eq=False)
class UniformFeed:
    """A loose uniform (targets without blocks): the value for glUniform*."""

    name: str
    type: str
    array_size: int | None
    value: np.ndarray  # float32 or int32, flat; matrices column-major


@dataclass(frozen=True, eq=False)
class SamplerFeed:
    name: str
    unit: int | None
    set: int | None
    binding: int | None
    texture: TextureData
    states: dict  # the target's spelling: GL texture parameters or VkSamplerCreateInfo fields
    kind: str = "2d"  # 2d | cube (the image on all six faces, square)


@dataclass(frozen=True, eq=False)
class PreparedPass:
    program_key: str  # equal keys = the same shader files: backends cache programs by it
    vertex: str
    fragment: str
    vertex_spirv: bytes | None
    fragment_spirv: bytes | None
    attributes: tuple[AttributeFeed, ...]
    indices: np.ndarray  # uint16 triangle list
    blocks: tuple[BlockFeed, ...] = ()
    uniforms: tuple[UniformFeed, ...] = ()
    samplers: tuple[SamplerFeed, ...] = ()
    blend: BlendState = BlendState()
    depth: DepthState = DepthState()
    raster: RasterState = RasterState()
    requires: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class Frame:
    """One image to render: background, then each pass in order, then read back."""

    width: int
    height: int
    background: np.ndarray  # (height, width, 4) uint8, row 0 = top
    passes: tuple[PreparedPass, ...] = ()
    label: str = ""
    source: str | None = None


class Renderer(Protocol):
    """A backend: keeps its context and program/pipeline caches across frames."""

    name: str

    def render(self, frame: Frame) -> tuple[np.ndarray, list[Diagnostic]]:
        """The frame as RGBA uint8, shape (height, width, 4), row 0 = top."""
        ...

    def close(self) -> None: ...


# --------------------------------------------------------------------------- engine values


def _normalized(v) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(a)
    return a / n if n > 0 else a


def scene_values(scene: Scene, clip: Clip, aspect: float, max_lights: int
                 ) -> dict[str, np.ndarray]:
    """Every engine value by its manifest name (`{"scene": name}`), as float64 arrays."""
    world = np.asarray(scene.world, dtype=np.float64)
    view = scene.camera.view()
    wv = view @ world
    proj = scene.camera.projection(aspect, clip)
    out: dict[str, np.ndarray] = {
        "world": world, "view": view, "world_view": wv, "projection": proj,
        "view_projection": proj @ view, "world_view_projection": proj @ wv,
        "world_view_inverse_transpose": np.linalg.inv(wv).T,
        "world_inverse_transpose": np.linalg.inv(world).T,
    }
    lights = scene.lights[:max_lights]
    color = np.zeros((max_lights, 4))
    position = np.zeros((max_lights, 4))
    direction = np.zeros((max_lights, 4))
    attenuation = np.zeros((max_lights, 4))
    for i, light in enumerate(lights):
        color[i] = (*light.color, LIGHT_TYPES[light.kind])
        p = view @ np.array([*light.position, 1.0])
        position[i] = (*p[:3], 1.0)
        d = _normalized(view[:3, :3] @ np.asarray(light.direction, dtype=np.float64))
        cutoff = np.cos(np.radians(light.falloff_angle)) if light.kind == "spot" else 0.0
        direction[i] = (*d, cutoff)
        attenuation[i] = (light.constant_attenuation, light.linear_attenuation,
                          light.quadratic_attenuation, light.falloff_exponent)
    out["light.color"] = color
    out["light.position"] = position
    out["light.direction"] = direction
    out["light.attenuation"] = attenuation
    out["light.count"] = np.array([len(lights)])
    return out


def _as_floats(value, typ: str, count: int) -> np.ndarray:
    """A value as `count` elements of `typ`, flat; matrices transposed to column-major."""
    comps = _COMPONENTS[typ]
    a = np.asarray(value, dtype=np.float64)
    n = _MATRIX_SIZE.get(typ)
    if n is not None:
        if n < 4 and a.size == 16 * count:  # an engine 4x4 fed to a smaller matrix
            a = a.reshape(-1, 4, 4)[:, :n, :n].transpose(0, 2, 1)  # (16 divides by 2x2 too)
        elif a.size % (n * n) == 0 and a.size >= n * n:
            a = a.reshape(-1, n, n).transpose(0, 2, 1)
    flat = a.reshape(-1)
    want = comps * count
    if flat.size < want:
        flat = np.concatenate([flat, np.zeros(want - flat.size)])
    return flat[:want]


def pack_std140(size: int, members: list[tuple[int, str, int | None, np.ndarray]]) -> bytes:
    """A std140 block of `size` bytes from (offset, type, array_size, flat value) members.

    Array elements (and matrix columns) are 16 bytes apart, as std140 says.
    """
    buf = bytearray(size)
    for offset, typ, array, flat in members:
        comps = _COMPONENTS[typ]
        dtype = np.int32 if typ in _INT_TYPES else np.float32
        n = _MATRIX_SIZE.get(typ)
        if n is not None:  # a column per element, each column padded to 16 bytes
            elems, stride, per = (array or 1) * n, 16, n
        else:
            elems, stride, per = (array or 1), 16, comps
        data = np.asarray(flat).astype(dtype).reshape(elems, per)
        for i in range(elems):
            start = offset + i * stride
            raw = data[i].tobytes()
            if start + len(raw) > size:
                break
            buf[start:start + len(raw)] = raw
    return bytes(buf)


# --------------------------------------------------------------------------- the engine


@dataclass
class Engine:
    """Prepares render jobs for one backend; keeps the texture cache across materials."""

    clip: Clip
    scene: Scene = field(default_factory=default_scene)
    textures: TextureLoader = field(default_factory=TextureLoader)

    def prepare(self, job: RenderJob) -> tuple[Frame, list[Diagnostic]]:
        diags: list[Diagnostic] = []
        passes = []
        for p in job.passes:
            prepared = self._prepare_pass(p, job, diags)
            if prepared is not None:
                passes.append(prepared)
        frame = Frame(job.width, job.height, checker_background(job.width, job.height),
                      tuple(passes), job.label, job.source)
        return frame, diags

    def _diag(self, diags: list[Diagnostic], severity: str, code: str, message: str,
              job: RenderJob) -> None:
        who = f"material {job.label}, {job.target}: " if job.label else f"{job.target}: "
        diags.append(make(severity, code, who + message, file=job.source))

    def _prepare_pass(self, p: dict, job: RenderJob, diags: list[Diagnostic]
                      ) -> PreparedPass | None:
        build = Path(job.build_dir)
        stages = p.get("stages") or {}
        texts: dict[str, str] = {}
        blobs: dict[str, bytes | None] = {}
        for stage in ("vertex", "fragment"):
            entry = stages.get(stage) or {}
            try:
                texts[stage] = (build / entry["source"]).read_text(encoding="utf-8")
                spv = entry.get("spirv")
                blobs[stage] = (build / spv).read_bytes() if spv else None
            except (KeyError, OSError) as exc:
                self._diag(diags, "error", "FXC213", f"the {stage} shader of the compile output "
                           f"cannot be read ({exc}); not rendered", job)
                return None
        key = "|".join(str((stages.get(s) or {}).get("spirv") or
                           (stages.get(s) or {}).get("source")) for s in ("vertex", "fragment"))

        uniforms_json = p.get("uniforms") or []
        max_lights = max([u.get("array_size") or 0 for u in uniforms_json
                          if (u.get("source") or {}).get("scene", "").startswith("light.")]
                         + [1])
        engine = scene_values(self.scene, self.clip, job.width / job.height, max_lights)
        values: dict[str, np.ndarray] = {}
        for u in uniforms_json:
            values[u["name"]] = self._value(u, engine, job, diags)

        blocks = []
        for b in p.get("blocks") or []:
            members = [(u["offset"], u["type"], u.get("array_size"), values[u["name"]])
                       for u in uniforms_json
                       if u.get("block") == b["name"] and u.get("offset") is not None]
            blocks.append(BlockFeed(b["name"], b.get("set"), b.get("binding"), b.get("stage", ""),
                                    pack_std140(int(b["size"]), members)))
        loose = tuple(UniformFeed(u["name"], u["type"], u.get("array_size"),
                                  values[u["name"]].astype(
                                      np.int32 if u["type"] in _INT_TYPES else np.float32))
                      for u in uniforms_json if not u.get("block"))

        samplers = []
        root = Path(job.asset_root)
        for s in p.get("samplers") or []:
            kind = _SAMPLER_KINDS.get(s.get("type", "sampler2D"))
            if kind is None:
                self._diag(diags, "warning", "FXC214", f"sampler {s['name']} is a "
                           f"{s.get('type')}, which the preview cannot feed (2D and cube "
                           "textures only); the pass is not drawn", job)
                return None
            if kind == "cube":
                self._diag(diags, "info", "FXC214", f"sampler {s['name']} is a samplerCube: "
                           "the preview puts its image on all six faces", job)
            tex, tdiags = self.textures.load(s.get("image"), root, sampler=s["name"],
                                             file=job.source, square=kind == "cube")
            diags.extend(tdiags)
            samplers.append(SamplerFeed(s["name"], s.get("unit"), s.get("set"), s.get("binding"),
                                        tex, dict(s.get("states") or {}), kind))

        attributes = []
        mesh = self.scene.mesh
        for a in p.get("attributes") or []:
            semantic, input_set = a.get("semantic", ""), int(a.get("input_set") or 0)
            data = mesh.stream(semantic, input_set)
            comps = _COMPONENTS.get(a.get("type", "vec4"), 4)
            if data is None and semantic == "COLOR":
                data = np.ones((mesh.vertex_count, 4), dtype=np.float32)
            if data is None and semantic == "TEXCOORD":
                self._diag(diags, "warning", "FXC215", f"attribute {a['name']} wants texcoord "
                           f"set {input_set}; the preview sphere has sets 0 and 1, set 0 fed",
                           job)
                data = mesh.stream("TEXCOORD", 0)
            if data is None:
                self._diag(diags, "warning", "FXC215", f"attribute {a['name']} ({semantic}) is "
                           "not provided by the preview sphere; zeros fed", job)
                data = np.zeros((mesh.vertex_count, comps), dtype=np.float32)
            if data.shape[1] != comps:
                fixed = np.zeros((mesh.vertex_count, comps), dtype=np.float32)
                n = min(comps, data.shape[1])
                fixed[:, :n] = data[:, :n]
                if comps == 4 and data.shape[1] < 4:
                    fixed[:, 3] = 1.0
                data = fixed
            attributes.append(AttributeFeed(a["name"], int(a["location"]),
                                            np.ascontiguousarray(data, dtype=np.float32)))

        states = p.get("states") or {}
        return PreparedPass(
            program_key=key, vertex=texts["vertex"], fragment=texts["fragment"],
            vertex_spirv=blobs["vertex"], fragment_spirv=blobs["fragment"],
            attributes=tuple(attributes), indices=mesh.indices, blocks=tuple(blocks),
            uniforms=loose, samplers=tuple(samplers), blend=_blend(states.get("blend")),
            depth=_depth(states.get("depth")), raster=_raster(states.get("raster")),
            requires=tuple(p.get("requires") or ()))

    def _value(self, u: dict, engine: dict[str, np.ndarray], job: RenderJob,
               diags: list[Diagnostic]) -> np.ndarray:
        typ = u["type"]
        count = u.get("array_size") or 1
        if typ not in _COMPONENTS:
            self._diag(diags, "warning", "FXC215", f"uniform {u['name']} has type {typ}, which "
                       "the preview engine cannot feed; zeros fed", job)
            return np.zeros(1)
        src = u.get("source") or {}
        if "scene" in src:
            v = engine.get(src["scene"])
            if v is None:
                self._diag(diags, "warning", "FXC215", f"uniform {u['name']} wants engine value "
                           f"{src['scene']!r}, which the preview does not compute; zeros fed",
                           job)
                v = np.zeros(1)
            return _as_floats(v, typ, count)
        if "value" in u and u["value"] is not None:
            return _as_floats(u["value"], typ, count)
        self._diag(diags, "warning", "FXC215", f"uniform {u['name']} has no value in the "
                   "manifest; zeros fed", job)
        return _as_floats(0.0, typ, count)


def _tuple4(v) -> tuple[float, float, float, float] | None:
    if v is None:
        return None
    vals = [float(x) for x in v] + [0.0] * 4
    return (vals[0], vals[1], vals[2], vals[3])


def _blend(b: dict | None) -> BlendState:
    if not b:
        return BlendState()
    mask = b.get("color_mask") or (True, True, True, True)
    return BlendState(bool(b.get("enable")), b.get("src_color", "GL_ONE"),
                      b.get("dst_color", "GL_ZERO"), b.get("src_alpha", "GL_ONE"),
                      b.get("dst_alpha", "GL_ZERO"), b.get("op", "GL_FUNC_ADD"),
                      _tuple4(b.get("constant")), bool(b.get("dual_source")), b.get("vk"),
                      b.get("op_alpha"), tuple(bool(x) for x in (list(mask) + [True] * 4)[:4]))


def _depth(d: dict | None) -> DepthState:
    if not d:
        return DepthState()
    return DepthState(bool(d.get("test_enable", True)), d.get("func", "GL_LESS"),
                      bool(d.get("write_enable", True)), d.get("vk"))


def _raster(r: dict | None) -> RasterState:
    if not r:
        return RasterState()
    return RasterState(bool(r.get("cull_enable", True)), r.get("cull_face", "GL_BACK"),
                       r.get("front_face", "GL_CCW"), r.get("vk"))


# --------------------------------------------------------------------------- failures


class BackendUnavailable(Exception):
    """A backend cannot start here: a library or driver is missing. `package` says which
    Debian package provides it, so the message can tell the user what to install."""

    def __init__(self, message: str, package: str) -> None:
        super().__init__(f"{message} (install the Debian package {package})")
        self.package = package


class BackendError(Exception):
    """A backend failed on one frame (a program that does not link, a driver error)."""
