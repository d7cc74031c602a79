"""The preview scene: a UV sphere, a fixed camera, a COLLADA light rig, a checker background.

What a preview shows (docs/preview.md repeats this for people):

- **Geometry.** A unit sphere at the origin (`uv_sphere`), seen from the front. Every vertex
  has POSITION, NORMAL, TEXTANGENT, TEXBINORMAL and two TEXCOORD sets:

  - set 0: u runs -1..3 once around the sphere and v 0..2 from the south pole (v = 0)
    to the north pole (v = 2), and the view is centred on (1, 1): the front of the sphere
    shows u 0..2 and v 0..2, the conformance suite's own cube texcoords (its wrap cases
    need them: a wrap mode only shows outside [0, 1]). The seam (u = -1 = 3) is right
    behind the sphere. The front is four quadrants: the lower left is the texture itself (u and
    v inside [0, 1]); in the other three u or v (or both) is beyond 1, and the wrap
    modes alone decide what is seen: WRAP repeats the texture (2 x 2 tiles), MIRROR
    mirrors it, CLAMP smears its right column (lower right) and top row (upper left)
    with the top right texel in the upper right, BORDER shows the border colour in all
    three. So wrap_s and wrap_t both show on set 0, as on set 1. A tile is about as wide
    as it is tall on the front.
  - set 1: `2 * set0 - (1.5, 1.5)`, so u runs -3.5..4.5 and v -1.5..2.5. The front
    centre is (0.5, 0.5): the [0,1]^2 tile sits in the middle of the view (about 40% of
    the sphere's width and height), surrounded on all four sides by coordinates outside
    it, so WRAP (a 4 x 4 grid of tiles), MIRROR, CLAMP (smeared edge texels) and BORDER
    (the border colour around one tile) look different on both axes.

  A texture's row 0 (its top row in the file) is at v = 1, as COLLADA and OpenGL assume: an
  image appears upright on the sphere.
- **Camera.** At (0, 0, 3) looking at the origin, +Y up, 45 degree vertical field of view,
  near 1, far 10; the sphere fills about 85% of the frame's height.
- **Lights** (COLLADA `<light>` kinds, world space): an ambient light (0.15 grey), a
  directional key light travelling along (1, -1, -1) (from the upper left, in front) of
  colour 0.7, and a point light at (2.5, 1.5, 2.0) (upper right, in front) of colour 0.3
  with constant attenuation 1 (no fall-off). The engine hands them to the shaders in view
  space.
- **Background.** An opaque checkerboard of 8 x 8 squares, grey 0.75 and 0.45, written
  into the colour buffer before the material is drawn, so that transparency is visible.

Conventions, the same on every backend:

- **Colour encoding: display-referred.** Every value is stored as it is computed: colours
  in the document, texels of images, the framebuffer and the PNGs are 8-bit UNORM with no
  sRGB conversion anywhere (no sRGB formats, no GL_FRAMEBUFFER_SRGB), and blending happens
  on those stored values. A material colour of 0.5 is byte 128 in the PNG. PNGs are RGB:
  the background is opaque, so the framebuffer's alpha carries no information.
- **Orientation: row 0 = top** in every image fxc writes or returns. OpenGL reads back
  bottom-up; the GL backends flip. Vulkan's projection includes the y flip below, so its
  framebuffer is already top-down.
- **Depth.** Depth is cleared to 1.0 and tested with the manifest's function (LESS for
  profile_COMMON). OpenGL's clip space has z in [-w, w], Vulkan's z in [0, w] and y
  pointing down; `projection(clip="vulkan")` is the OpenGL matrix premultiplied by the
  usual correction (y negated, z mapped to [0, 1]), so the depth values and the front-face
  winding (counter-clockwise, as the manifest says) mean the same thing on every backend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

Clip = Literal["gl", "vulkan"]

#: Texcoord set 0 = TEXCOORD0_SCALE * (longitude, latitude) - TEXCOORD0_OFFSET, with
#: longitude 0..1 around from the back and latitude 0..1 south to north (see the module
#: docstring): the front shows u 0..2 and v 0..2, the seam is right behind.
TEXCOORD0_SCALE = (4.0, 2.0)
TEXCOORD0_OFFSET = (1.0, 0.0)
#: Texcoord set 1 = TEXCOORD1_SCALE * set 0 - TEXCOORD1_OFFSET (see the module docstring).
TEXCOORD1_SCALE = (2.0, 2.0)
TEXCOORD1_OFFSET = (1.5, 1.5)
#: Set 0's u at the centre of the view.
FRONT_U = 1.0
TEXCOORD_SETS = 2

CHECKER_SQUARES = 8
CHECKER_LIGHT = 0.75
CHECKER_DARK = 0.45


@dataclass(frozen=True, eq=False)
class Mesh:
    """Indexed triangles; every array has one row per vertex, float32, C order.

    `indices` are uint16 (the only index type OpenGL ES 2.0 has without an extension).
    """

    positions: np.ndarray
    normals: np.ndarray
    tangents: np.ndarray
    binormals: np.ndarray
    texcoords: tuple[np.ndarray, ...]
    indices: np.ndarray

    @property
    def vertex_count(self) -> int:
        return int(self.positions.shape[0])

    def stream(self, semantic: str, input_set: int = 0) -> np.ndarray | None:
        """The per-vertex data for a COLLADA input semantic, or None if the mesh lacks it."""
        if semantic in ("POSITION", "VERTEX"):
            return self.positions
        if semantic == "NORMAL":
            return self.normals
        if semantic in ("TEXTANGENT", "TANGENT"):
            return self.tangents
        if semantic in ("TEXBINORMAL", "BINORMAL"):
            return self.binormals
        if semantic in ("TEXCOORD", "UV") and 0 <= input_set < len(self.texcoords):
            return self.texcoords[input_set]
        return None


def uv_sphere(segments: int = 48, rings: int = 24) -> Mesh:
    """The reference sphere (radius 1), counter-clockwise seen from outside.

    Longitude grows with u; the meridian u = FRONT_U (set 0) faces the camera (+Z), and u
    grows left to right across the visible front; v grows upwards. The seam column is
    duplicated (u = -1 and u = 3) and the pole triangles that would be degenerate are left
    out.
    """
    cols, rows = segments + 1, rings + 1
    i = np.arange(cols, dtype=np.float64)
    j = np.arange(rows, dtype=np.float64)
    u = i / segments  # 0..1 around
    v = j / rings  # 0..1 bottom to top
    # 0 faces -Z, pi faces +Z: the longitude where set 0's u is FRONT_U faces the camera
    front = (FRONT_U + TEXCOORD0_OFFSET[0]) / TEXCOORD0_SCALE[0]
    phi = u[None, :] * 2.0 * math.pi + math.pi - 2.0 * math.pi * front
    theta = v[:, None] * math.pi
    ring = np.sin(theta)
    x = -np.sin(phi) * ring
    y = -np.cos(theta) * np.ones_like(phi)
    z = -np.cos(phi) * ring
    pos = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    normals = pos.copy()
    tangent = np.stack([-np.cos(phi), np.zeros_like(phi), np.sin(phi)], axis=-1)
    tangent = np.broadcast_to(tangent, (rows, cols, 3)).reshape(-1, 3)
    # d(position)/d(theta): the direction of growing v, unit length, defined at the poles too.
    binormal = np.stack([-np.sin(phi) * np.cos(theta), np.sin(theta) * np.ones_like(phi),
                         -np.cos(phi) * np.cos(theta)], axis=-1).reshape(-1, 3)
    tc0 = np.stack(np.broadcast_arrays(u[None, :] * TEXCOORD0_SCALE[0] - TEXCOORD0_OFFSET[0],
                                       v[:, None] * TEXCOORD0_SCALE[1] - TEXCOORD0_OFFSET[1]),
                   axis=-1).reshape(-1, 2)
    scale = np.array(TEXCOORD1_SCALE)
    offset = np.array(TEXCOORD1_OFFSET)
    tc1 = tc0 * scale - offset
    tris = []
    for r in range(rings):
        for s in range(segments):
            a = r * cols + s
            b = a + 1
            c = a + cols
            d = c + 1
            if r != 0:
                tris.append((a, b, d))
            if r != rings - 1:
                tris.append((a, d, c))
    f32 = np.float32
    return Mesh(
        positions=np.ascontiguousarray(pos, f32),
        normals=np.ascontiguousarray(normals, f32),
        tangents=np.ascontiguousarray(tangent, f32),
        binormals=np.ascontiguousarray(binormal, f32),
        texcoords=(np.ascontiguousarray(tc0, f32), np.ascontiguousarray(tc1, f32)),
        indices=np.asarray(tris, dtype=np.uint16).reshape(-1),
    )


# --------------------------------------------------------------------------- camera


@dataclass(frozen=True)
class Camera:
    """A COLLADA perspective camera placed by a look-at transform."""

    eye: tuple[float, float, float] = (0.0, 0.0, 3.0)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    yfov: float = 45.0  # degrees, as COLLADA's <yfov>
    znear: float = 1.0
    zfar: float = 10.0

    def view(self) -> np.ndarray:
        eye, target, up = (np.asarray(x, dtype=np.float64) for x in (self.eye, self.target,
                                                                    self.up))
        f = target - eye
        f /= np.linalg.norm(f)
        s = np.cross(f, up)
        s /= np.linalg.norm(s)
        u = np.cross(s, f)
        m = np.identity(4)
        m[0, :3], m[1, :3], m[2, :3] = s, u, -f
        m[:3, 3] = -m[:3, :3] @ eye
        return m

    def projection(self, aspect: float = 1.0, clip: Clip = "gl") -> np.ndarray:
        """OpenGL's perspective matrix, or Vulkan's (y down, z in [0, 1]) for clip="vulkan"."""
        t = 1.0 / math.tan(math.radians(self.yfov) / 2.0)
        n, f = self.znear, self.zfar
        p = np.zeros((4, 4))
        p[0, 0] = t / aspect
        p[1, 1] = t
        p[2, 2] = (f + n) / (n - f)
        p[2, 3] = 2.0 * f * n / (n - f)
        p[3, 2] = -1.0
        if clip == "vulkan":
            correction = np.array([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, 0.5, 0.5],
                                   [0, 0, 0, 1.0]])
            p = correction @ p
        return p


# --------------------------------------------------------------------------- lights


@dataclass(frozen=True)
class Light:
    """A COLLADA `<light>` in world space. `direction` is where the light travels."""

    kind: Literal["ambient", "directional", "point", "spot"]
    color: tuple[float, float, float]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    direction: tuple[float, float, float] = (0.0, 0.0, -1.0)
    constant_attenuation: float = 1.0
    linear_attenuation: float = 0.0
    quadratic_attenuation: float = 0.0
    falloff_angle: float = 180.0  # degrees, spot only: the half angle (GL_SPOT_CUTOFF)
    falloff_exponent: float = 0.0


DEFAULT_LIGHTS: tuple[Light, ...] = (
    Light("ambient", (0.15, 0.15, 0.15)),
    Light("directional", (0.7, 0.7, 0.7), direction=(1.0, -1.0, -1.0)),
    Light("point", (0.3, 0.3, 0.3), position=(2.5, 1.5, 2.0)),
)


# --------------------------------------------------------------------------- scene


@dataclass(frozen=True, eq=False)
class Scene:
    mesh: Mesh = field(default_factory=uv_sphere)
    camera: Camera = Camera()
    lights: tuple[Light, ...] = DEFAULT_LIGHTS
    world: tuple[tuple[float, ...], ...] = tuple(tuple(r) for r in np.identity(4).tolist())

    def world_view(self) -> np.ndarray:
        return self.camera.view() @ np.asarray(self.world, dtype=np.float64)


_DEFAULT_SCENE: Scene | None = None


def default_scene() -> Scene:
    """The one preview scene (built once per process: the sphere takes a few milliseconds)."""
    global _DEFAULT_SCENE
    if _DEFAULT_SCENE is None:
        _DEFAULT_SCENE = Scene()
    return _DEFAULT_SCENE


def checker_background(width: int, height: int | None = None) -> np.ndarray:
    """The background as RGBA uint8, shape (height, width, 4), row 0 = top.

    8 x 8 squares (at least one pixel each), the top-left square light.
    """
    height = width if height is None else height
    sq = max(1, min(width, height) // CHECKER_SQUARES)
    yy, xx = np.mgrid[0:height, 0:width]
    light = ((yy // sq + xx // sq) % 2) == 0
    grey = np.where(light, round(CHECKER_LIGHT * 255), round(CHECKER_DARK * 255))
    out = np.empty((height, width, 4), dtype=np.uint8)
    out[..., 0] = out[..., 1] = out[..., 2] = grey
    out[..., 3] = 255
    return out
