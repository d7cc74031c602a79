"""Desktop OpenGL 3.3 core through moderngl, on Mesa llvmpipe: backends `gl` and `osmesa`.

One renderer class, two ways to get a context:

- `gl`: `moderngl.create_context(standalone=True, backend="egl")`, an EGL context with no
  window (Mesa's surfaceless platform; `EGL_PLATFORM=surfaceless` is set when unset).
- `osmesa`: PyOpenGL's OSMesa binding makes a 3.3 core context current on an off-screen
  buffer (`OSMesaCreateContextAttribs`), and moderngl attaches to it, loading its entry
  points through `OSMesaGetProcAddress`.

Everything after the context is the same code. moderngl creates programs, buffers,
textures, vertex arrays and the framebuffer; the few calls it does not wrap (glBlendColor,
glBlendFuncSeparate with dual-source factors, per-texture parameters such as
GL_MIRRORED_REPEAT) go through PyOpenGL's `OpenGL.GL` (`fxc.render.glstate`, shared with the
ES 2.0 backend).

PyOpenGL picks its platform (EGL or OSMesa) when `OpenGL` is first imported, from
`PYOPENGL_PLATFORM`, and cannot change it afterwards. So one process can host `gl` or
`osmesa`, not both (nor `osmesa` and `gles2`): `fxc.render.worker` runs every backend in a
process of its own with the environment set before anything imports OpenGL. Constructing a
renderer in a process whose PyOpenGL already has another platform raises
BackendUnavailable saying so.
"""

from __future__ import annotations

import ctypes
import os
import sys

import numpy as np

from ..diagnostics import make
from ..model import Diagnostic
from . import glstate
from .engine import BackendError, BackendUnavailable, Frame, PreparedPass

PACKAGES = {"gl": "libegl-mesa0 (with libegl1, libgl1-mesa-dri)", "osmesa": "libosmesa6"}
_PLATFORM = {"gl": "egl", "osmesa": "osmesa"}
_PLATFORM_CLASS = {"egl": "EGLPlatform", "osmesa": "OSMesaPlatform"}


def select_pyopengl_platform(platform: str) -> None:
    """Make sure `import OpenGL` gives `platform`; refuse if it already gave another."""
    mod = sys.modules.get("OpenGL.platform")
    if mod is not None and getattr(mod, "PLATFORM", None) is not None:
        have = type(mod.PLATFORM).__name__
        if have != _PLATFORM_CLASS[platform]:
            raise BackendUnavailable(
                f"PyOpenGL is already loaded in this process with {have}; the {platform} "
                "backend needs a process of its own (use fxc.render.worker)", "python3-opengl")
        return
    os.environ["PYOPENGL_PLATFORM"] = platform
    if platform == "egl":
        os.environ.setdefault("EGL_PLATFORM", "surfaceless")


class _OSMesaLoader:
    """moderngl's loader protocol over OSMesaGetProcAddress."""

    def __init__(self) -> None:
        from OpenGL import platform

        self._proc = platform.PLATFORM.getExtensionProcedure

    def load_opengl_function(self, name: str) -> int:
        return int(self._proc(name.encode("ascii")) or 0)

    def release(self) -> None:
        """moderngl calls this on Context.release(); the OSMesa context is ours to destroy."""


class GLRenderer:
    """OpenGL 3.3 core renderer; `context` is "gl" (EGL) or "osmesa"."""

    def __init__(self, context: str = "gl") -> None:
        if context not in _PLATFORM:
            raise ValueError(f"unknown GL context kind {context!r}")
        self.name = context
        select_pyopengl_platform(_PLATFORM[context])
        try:
            import moderngl
        except ImportError as exc:  # pragma: no cover - a dependency of fxc
            raise BackendUnavailable(f"moderngl cannot be imported ({exc})",
                                     "python3-moderngl, or pip install moderngl") from None
        self._mgl = moderngl
        self._osmesa = None
        try:
            if context == "gl":
                self.ctx = moderngl.create_context(standalone=True, backend="egl", require=330)
            else:
                self.ctx = self._osmesa_context()
            from OpenGL import GL
        except BackendUnavailable:
            raise
        except Exception as exc:
            raise BackendUnavailable(f"cannot create an OpenGL 3.3 context through "
                                     f"{'EGL' if context == 'gl' else 'OSMesa'} ({exc})",
                                     PACKAGES[context]) from None
        self.GL = GL
        self.renderer_string = self.ctx.info.get("GL_RENDERER", "?")
        api = "EGL (moderngl standalone)" if context == "gl" else "OSMesa (PyOpenGL)"
        self.context_kind = f"{api}: OpenGL {self.ctx.info.get('GL_VERSION', '?')}"
        exts = self.ctx.extensions
        self._anisotropy = ("GL_EXT_texture_filter_anisotropic" in exts or
                            "GL_ARB_texture_filter_anisotropic" in exts)
        self._programs: dict[str, object] = {}
        self._textures: dict[str, object] = {}
        self._cubes: dict[tuple[str, str], int] = {}
        self._buffers: dict[bytes, object] = {}
        self._vaos: dict[tuple, object] = {}
        self._ubos: dict[str, object] = {}
        self._targets: dict[tuple[int, int], tuple] = {}

    def _osmesa_context(self):
        try:
            from OpenGL import GL, osmesa
        except Exception as exc:
            raise BackendUnavailable(f"PyOpenGL cannot load libOSMesa ({exc})",
                                     PACKAGES["osmesa"]) from None
        attrs = [osmesa.OSMESA_FORMAT, osmesa.OSMESA_RGBA, osmesa.OSMESA_DEPTH_BITS, 24,
                 osmesa.OSMESA_PROFILE, osmesa.OSMESA_CORE_PROFILE,
                 osmesa.OSMESA_CONTEXT_MAJOR_VERSION, 3, osmesa.OSMESA_CONTEXT_MINOR_VERSION, 3,
                 0]
        ctx = osmesa.OSMesaCreateContextAttribs(attrs, None)
        if not ctx:
            raise BackendUnavailable("OSMesaCreateContextAttribs gave no 3.3 core context",
                                     PACKAGES["osmesa"])
        # The default framebuffer is never drawn to (frames go to an FBO); it only has to exist.
        self._osmesa_buffer = (ctypes.c_ubyte * (4 * 4 * 4))()
        if not osmesa.OSMesaMakeCurrent(ctx, self._osmesa_buffer, GL.GL_UNSIGNED_BYTE, 4, 4):
            raise BackendUnavailable("OSMesaMakeCurrent failed", PACKAGES["osmesa"])
        self._osmesa = ctx
        return self._mgl.create_context(context=_OSMesaLoader(), require=330)

    # ------------------------------------------------------------------ frame

    def render(self, frame: Frame) -> tuple[np.ndarray, list[Diagnostic]]:
        diags: list[Diagnostic] = []
        fbo, color = self._target(frame.width, frame.height)
        fbo.use()
        self.ctx.viewport = (0, 0, frame.width, frame.height)
        gl = self.GL
        gl.glDepthMask(True)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        color.write(np.ascontiguousarray(frame.background[::-1]).tobytes(), alignment=1)
        glstate.draw_passes(frame, self._draw, self.name, diags)
        err = gl.glGetError()
        if err:
            diags.append(make("error", "FXC211", f"{self.name}: {frame.label}: GL error "
                              f"0x{err:04x} after the frame", file=frame.source))
        data = fbo.read(components=4, alignment=1)
        image = np.frombuffer(data, dtype=np.uint8).reshape(frame.height, frame.width, 4)
        return np.ascontiguousarray(image[::-1]), diags

    def _target(self, w: int, h: int):
        if (w, h) not in self._targets:
            color = self.ctx.texture((w, h), 4)
            depth = self.ctx.depth_renderbuffer((w, h))
            self._targets[(w, h)] = (self.ctx.framebuffer([color], depth), color)
        return self._targets[(w, h)]

    def _program(self, p: PreparedPass):
        prog = self._programs.get(p.program_key)
        if prog is None:
            try:
                prog = self.ctx.program(vertex_shader=p.vertex, fragment_shader=p.fragment)
            except self._mgl.Error as exc:
                raise BackendError(f"program does not compile or link: {exc}") from None
            self._programs[p.program_key] = prog
        return prog

    def _buffer(self, data: np.ndarray):
        raw = np.ascontiguousarray(data).tobytes()
        key = bytes(str(data.dtype), "ascii") + raw
        buf = self._buffers.get(key)
        if buf is None:
            buf = self.ctx.buffer(raw)
            self._buffers[key] = buf
        return buf

    def _vao(self, prog, p: PreparedPass):
        content = [(self._buffer(a.data), f"{a.data.shape[1]}f", a.name) for a in p.attributes]
        index = self._buffer(p.indices)
        key = (p.program_key, tuple((name, id(buf)) for buf, _fmt, name in content), id(index))
        vao = self._vaos.get(key)
        if vao is None:
            vao = self.ctx.vertex_array(prog, content, index_buffer=index,
                                        index_element_size=2, skip_errors=True)
            self._vaos[key] = vao
        return vao

    def _cube(self, tex) -> int:
        key = ("cube", tex.key)
        name = self._cubes.get(key)
        if name is None:
            name = glstate.upload_cube(self.GL, tex)
            self._cubes[key] = name
        return name

    def _texture(self, tex):
        t = self._textures.get(tex.key)
        if t is None:
            t = self.ctx.texture(tex.sizes[0], 4, data=tex.levels[0], alignment=1)
            if len(tex.levels) > 1:
                t.build_mipmaps()  # allocates every level; the data is replaced below
                for level, data in enumerate(tex.levels[1:], start=1):
                    t.write(data, level=level, alignment=1)
            self._textures[tex.key] = t
        return t

    def _draw(self, p: PreparedPass, frame: Frame, diags: list[Diagnostic]) -> None:
        gl = self.GL
        prog = self._program(p)
        try:
            for b in p.blocks:
                if b.name not in prog:
                    continue
                ubo = self._ubos.get(b.name)
                if ubo is None or ubo.size != len(b.data):
                    if ubo is not None:
                        ubo.release()  # moderngl frees nothing on garbage collection
                    ubo = self.ctx.buffer(reserve=len(b.data))
                    self._ubos[b.name] = ubo
                ubo.write(b.data)
                binding = b.binding if b.binding is not None else 0
                prog[b.name].binding = binding
                ubo.bind_to_uniform_block(binding)
            for u in p.uniforms:  # loose uniforms (none on the glsl target, but allowed)
                if u.name in prog:
                    prog[u.name].write(u.value.tobytes())
            for i, s in enumerate(p.samplers):
                unit = s.unit if s.unit is not None else i
                if s.kind == "cube":
                    gl.glActiveTexture(gl.GL_TEXTURE0 + unit)
                    gl.glBindTexture(gl.GL_TEXTURE_CUBE_MAP, self._cube(s.texture))
                    gl.glEnable(gl.GL_TEXTURE_CUBE_MAP_SEAMLESS)
                else:
                    self._texture(s.texture).use(location=unit)
                problems = glstate.apply_texture_parameters(
                    gl, s.states, glstate.GL_TEXTURE_DEFAULTS, anisotropy=self._anisotropy,
                    target="GL_TEXTURE_CUBE_MAP" if s.kind == "cube" else "GL_TEXTURE_2D")
                for msg in problems:
                    diags.append(make("warning", "FXC214", f"{self.name}: sampler {s.name}: {msg}",
                                      file=frame.source))
                if s.name in prog:
                    prog[s.name].value = unit
            for msg in glstate.apply_pass_state(gl, p):
                diags.append(make("warning", "FXC214", f"{self.name}: {msg}", file=frame.source))
            self._vao(prog, p).render(self._mgl.TRIANGLES)
        except (self._mgl.Error, KeyError) as exc:
            raise BackendError(f"draw failed: {exc}") from None
        except Exception as exc:
            if type(exc).__name__ == "GLError":
                raise BackendError(f"GL error: {exc}") from None
            raise

    def close(self) -> None:
        for group in (self._vaos, self._programs, self._textures, self._buffers, self._ubos):
            for obj in group.values():
                try:
                    obj.release()
                except Exception:
                    pass
            group.clear()
        if self._cubes:
            self.GL.glDeleteTextures(list(self._cubes.values()))
            self._cubes.clear()
        for fbo, color in self._targets.values():
            fbo.release()
            color.release()
        self._targets.clear()
        self.ctx.release()
        if self._osmesa is not None:
            from OpenGL import osmesa

            osmesa.OSMesaDestroyContext(self._osmesa)
            self._osmesa = None
