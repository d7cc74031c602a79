"""OpenGL ES 2.0 through EGL on Mesa llvmpipe: backend `gles2`, drawing the `gles2` target.

The context: PyOpenGL's EGL binding (`PYOPENGL_PLATFORM=egl`) opens Mesa's surfaceless
platform display (`EGL_PLATFORM_SURFACELESS_MESA`, or the default display with
`EGL_PLATFORM=surfaceless`), chooses a config with `EGL_OPENGL_ES2_BIT` and
`EGL_PBUFFER_BIT`, binds `EGL_OPENGL_ES_API` and creates a context with
`EGL_CONTEXT_CLIENT_VERSION 2` made current on a small pbuffer; frames are drawn into a
framebuffer object. Mesa answers a version-2 request with the newest compatible ES
context (3.2 on Mesa 22): every ES 2.0 entry point and GLSL ES 1.00 behave as in 2.0, and
this backend calls nothing beyond ES 2.0 (plus OES_depth24 where offered), uploads only
power-of-two textures (`fxc.render.textures`) and uses 16-bit indices.

Uniforms are loose (`glUniform*` by the manifest's names), attribute locations are bound
with `glBindAttribLocation` before linking, samplers get their texture unit with
`glUniform1i`. State goes through `fxc.render.glstate`, shared with the desktop backend.
Like `osmesa`, this backend needs PyOpenGL's platform fixed before the first OpenGL import,
so `fxc.render.worker` runs it in a process of its own.
"""

from __future__ import annotations

import ctypes

import numpy as np

from ..diagnostics import make
from ..model import Diagnostic
from . import glstate
from .engine import BackendError, BackendUnavailable, Frame, PreparedPass
from .gl import select_pyopengl_platform

PACKAGE = "libgles2 and libegl-mesa0"
EGL_PLATFORM_SURFACELESS_MESA = 0x31DD


class GLES2Renderer:
    name = "gles2"

    def __init__(self) -> None:
        select_pyopengl_platform("egl")
        try:
            from OpenGL import EGL
            from OpenGL import GLES2 as GL
        except Exception as exc:
            raise BackendUnavailable(f"PyOpenGL cannot load EGL / GLES2 ({exc})",
                                     PACKAGE) from None
        self.EGL, self.GL = EGL, GL
        try:
            self._make_context()
        except BackendUnavailable:
            raise
        except Exception as exc:
            raise BackendUnavailable(f"cannot create an OpenGL ES 2.0 context ({exc})",
                                     PACKAGE) from None
        exts = self._string(GL.GL_EXTENSIONS).split()
        self.renderer_string = self._string(GL.GL_RENDERER)
        self.version_string = self._string(GL.GL_VERSION)
        self.context_kind = f"EGL pbuffer, EGL_CONTEXT_CLIENT_VERSION 2: {self.version_string}"
        self._depth24 = "GL_OES_depth24" in exts
        self._anisotropy = "GL_EXT_texture_filter_anisotropic" in exts
        self._programs: dict[str, tuple[int, dict[str, int]]] = {}
        self._textures: dict[str, int] = {}
        self._buffers: dict[bytes, int] = {}
        self._targets: dict[tuple[int, int], tuple[int, int, int]] = {}

    # ------------------------------------------------------------------ context

    def _make_context(self) -> None:
        EGL = self.EGL
        display = None
        get_platform = getattr(EGL, "eglGetPlatformDisplayEXT", None)
        if get_platform is not None:
            try:
                display = get_platform(EGL_PLATFORM_SURFACELESS_MESA, EGL.EGL_DEFAULT_DISPLAY,
                                       None)
            except Exception:
                display = None
        if not display:
            display = EGL.eglGetDisplay(EGL.EGL_DEFAULT_DISPLAY)
        major, minor = EGL.EGLint(), EGL.EGLint()
        if not display or not EGL.eglInitialize(display, ctypes.pointer(major),
                                                ctypes.pointer(minor)):
            raise BackendUnavailable("no EGL display (eglInitialize failed)", PACKAGE)
        attrs = [EGL.EGL_SURFACE_TYPE, EGL.EGL_PBUFFER_BIT,
                 EGL.EGL_RENDERABLE_TYPE, EGL.EGL_OPENGL_ES2_BIT,
                 EGL.EGL_RED_SIZE, 8, EGL.EGL_GREEN_SIZE, 8, EGL.EGL_BLUE_SIZE, 8,
                 EGL.EGL_ALPHA_SIZE, 8, EGL.EGL_NONE]
        config = EGL.EGLConfig()
        count = EGL.EGLint()
        if not EGL.eglChooseConfig(display, (EGL.EGLint * len(attrs))(*attrs),
                                   ctypes.pointer(config), 1, ctypes.pointer(count)) \
                or count.value < 1:
            raise BackendUnavailable("no EGL config with EGL_OPENGL_ES2_BIT", PACKAGE)
        if not EGL.eglBindAPI(EGL.EGL_OPENGL_ES_API):
            raise BackendUnavailable("eglBindAPI(EGL_OPENGL_ES_API) failed", PACKAGE)
        ctx_attrs = (EGL.EGLint * 3)(EGL.EGL_CONTEXT_CLIENT_VERSION, 2, EGL.EGL_NONE)
        context = EGL.eglCreateContext(display, config, EGL.EGL_NO_CONTEXT, ctx_attrs)
        if not context:
            raise BackendUnavailable("eglCreateContext for ES 2 failed", PACKAGE)
        pb = (EGL.EGLint * 5)(EGL.EGL_WIDTH, 4, EGL.EGL_HEIGHT, 4, EGL.EGL_NONE)
        surface = EGL.eglCreatePbufferSurface(display, config, pb)
        if not surface or not EGL.eglMakeCurrent(display, surface, surface, context):
            raise BackendUnavailable("cannot make the ES 2 context current", PACKAGE)
        self._display, self._context, self._surface = display, context, surface

    def _string(self, name: int) -> str:
        raw = self.GL.glGetString(name)
        return ctypes.string_at(raw).decode("latin-1") if raw else ""

    # ------------------------------------------------------------------ frame

    def render(self, frame: Frame) -> tuple[np.ndarray, list[Diagnostic]]:
        GL = self.GL
        diags: list[Diagnostic] = []
        fbo, color, _depth = self._target(frame.width, frame.height)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)
        GL.glViewport(0, 0, frame.width, frame.height)
        GL.glDepthMask(True)
        GL.glClearDepthf(1.0)
        GL.glClear(GL.GL_DEPTH_BUFFER_BIT)
        GL.glBindTexture(GL.GL_TEXTURE_2D, color)
        GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
        GL.glTexSubImage2D(GL.GL_TEXTURE_2D, 0, 0, 0, frame.width, frame.height, GL.GL_RGBA,
                           GL.GL_UNSIGNED_BYTE,
                           np.ascontiguousarray(frame.background[::-1]).tobytes())
        glstate.draw_passes(frame, self._draw, "gles2", diags)
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
        out = np.zeros((frame.height, frame.width, 4), dtype=np.uint8)
        GL.glReadPixels(0, 0, frame.width, frame.height, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE, out)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
        return np.ascontiguousarray(out[::-1]), diags

    def _target(self, w: int, h: int) -> tuple[int, int, int]:
        GL = self.GL
        if (w, h) in self._targets:
            return self._targets[(w, h)]
        color = int(GL.glGenTextures(1))
        GL.glBindTexture(GL.GL_TEXTURE_2D, color)
        GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA, w, h, 0, GL.GL_RGBA,
                        GL.GL_UNSIGNED_BYTE, None)
        for pname, value in ((GL.GL_TEXTURE_MIN_FILTER, GL.GL_NEAREST),
                             (GL.GL_TEXTURE_MAG_FILTER, GL.GL_NEAREST),
                             (GL.GL_TEXTURE_WRAP_S, GL.GL_CLAMP_TO_EDGE),
                             (GL.GL_TEXTURE_WRAP_T, GL.GL_CLAMP_TO_EDGE)):
            GL.glTexParameteri(GL.GL_TEXTURE_2D, pname, value)
        depth = int(GL.glGenRenderbuffers(1))
        GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, depth)
        fmt = glstate.enum(GL, "GL_DEPTH_COMPONENT24_OES") if self._depth24 \
            else GL.GL_DEPTH_COMPONENT16
        GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, fmt, w, h)
        fbo = int(GL.glGenFramebuffers(1))
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)
        GL.glFramebufferTexture2D(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_TEXTURE_2D,
                                  color, 0)
        GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT,
                                     GL.GL_RENDERBUFFER, depth)
        status = GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER)
        if status != GL.GL_FRAMEBUFFER_COMPLETE:
            raise BackendError(f"framebuffer incomplete (0x{int(status):04x})")
        self._targets[(w, h)] = (fbo, color, depth)
        return fbo, color, depth

    def _shader(self, kind: int, text: str) -> int:
        GL = self.GL
        sh = GL.glCreateShader(kind)
        GL.glShaderSource(sh, text)
        GL.glCompileShader(sh)
        if not GL.glGetShaderiv(sh, GL.GL_COMPILE_STATUS):
            log = GL.glGetShaderInfoLog(sh)
            GL.glDeleteShader(sh)
            raise BackendError(f"shader does not compile: {_text(log)}")
        return sh

    def _program(self, p: PreparedPass) -> tuple[int, dict[str, int]]:
        cached = self._programs.get(p.program_key)
        if cached is not None:
            return cached
        GL = self.GL
        vs = self._shader(GL.GL_VERTEX_SHADER, p.vertex)
        fs = self._shader(GL.GL_FRAGMENT_SHADER, p.fragment)
        prog = GL.glCreateProgram()
        GL.glAttachShader(prog, vs)
        GL.glAttachShader(prog, fs)
        for a in p.attributes:
            GL.glBindAttribLocation(prog, a.location, a.name)
        GL.glLinkProgram(prog)
        GL.glDeleteShader(vs)
        GL.glDeleteShader(fs)
        if not GL.glGetProgramiv(prog, GL.GL_LINK_STATUS):
            log = GL.glGetProgramInfoLog(prog)
            GL.glDeleteProgram(prog)
            raise BackendError(f"program does not link: {_text(log)}")
        names = [u.name for u in p.uniforms] + [s.name for s in p.samplers]
        locations = {n: int(GL.glGetUniformLocation(prog, n)) for n in names}
        self._programs[p.program_key] = (int(prog), locations)
        return self._programs[p.program_key]

    def _buffer(self, target: int, data: np.ndarray) -> int:
        GL = self.GL
        raw = np.ascontiguousarray(data).tobytes()
        key = bytes(str(data.dtype), "ascii") + raw
        buf = self._buffers.get(key)
        if buf is None:
            buf = int(GL.glGenBuffers(1))
            GL.glBindBuffer(target, buf)
            GL.glBufferData(target, len(raw), raw, GL.GL_STATIC_DRAW)
            self._buffers[key] = buf
        GL.glBindBuffer(target, buf)
        return buf

    def _cube(self, tex) -> int:
        key = "cube:" + tex.key
        name = self._textures.get(key)
        if name is None:
            name = glstate.upload_cube(self.GL, tex)
            self._textures[key] = name
        return name

    def _texture(self, tex) -> int:
        GL = self.GL
        name = self._textures.get(tex.key)
        if name is None:
            name = int(GL.glGenTextures(1))
            GL.glBindTexture(GL.GL_TEXTURE_2D, name)
            GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
            for level, ((w, h), data) in enumerate(zip(tex.sizes, tex.levels)):
                GL.glTexImage2D(GL.GL_TEXTURE_2D, level, GL.GL_RGBA, w, h, 0, GL.GL_RGBA,
                                GL.GL_UNSIGNED_BYTE, data)
            self._textures[tex.key] = name
        return name

    def _draw(self, p: PreparedPass, frame: Frame, diags: list[Diagnostic]) -> None:
        GL = self.GL
        prog, locations = self._program(p)
        GL.glUseProgram(prog)
        for u in p.uniforms:
            loc = locations.get(u.name, -1)
            if loc >= 0:
                _uniform(GL, loc, u.type, u.array_size or 1, u.value)
        for i, s in enumerate(p.samplers):
            unit = s.unit if s.unit is not None else i
            GL.glActiveTexture(GL.GL_TEXTURE0 + unit)
            if s.kind == "cube":
                GL.glBindTexture(GL.GL_TEXTURE_CUBE_MAP, self._cube(s.texture))
            else:
                GL.glBindTexture(GL.GL_TEXTURE_2D, self._texture(s.texture))
            for msg in glstate.apply_texture_parameters(
                    GL, s.states, glstate.GLES2_TEXTURE_DEFAULTS, anisotropy=self._anisotropy,
                    target="GL_TEXTURE_CUBE_MAP" if s.kind == "cube" else "GL_TEXTURE_2D"):
                diags.append(make("warning", "FXC214", f"gles2: sampler {s.name}: {msg}",
                                  file=frame.source))
            loc = locations.get(s.name, -1)
            if loc >= 0:
                GL.glUniform1i(loc, unit)
        GL.glActiveTexture(GL.GL_TEXTURE0)
        used = []
        for a in p.attributes:
            self._buffer(GL.GL_ARRAY_BUFFER, a.data)
            GL.glEnableVertexAttribArray(a.location)
            GL.glVertexAttribPointer(a.location, a.data.shape[1], GL.GL_FLOAT, GL.GL_FALSE, 0,
                                     None)
            used.append(a.location)
        for msg in glstate.apply_pass_state(GL, p):
            diags.append(make("warning", "FXC214", f"gles2: {msg}", file=frame.source))
        self._buffer(GL.GL_ELEMENT_ARRAY_BUFFER, p.indices)
        GL.glDrawElements(GL.GL_TRIANGLES, int(p.indices.size), GL.GL_UNSIGNED_SHORT, None)
        for loc in used:
            GL.glDisableVertexAttribArray(loc)

    def close(self) -> None:
        GL, EGL = self.GL, self.EGL
        try:
            for prog, _locs in self._programs.values():
                GL.glDeleteProgram(prog)
            for tex in self._textures.values():
                GL.glDeleteTextures(1, [tex])
            for buf in self._buffers.values():
                GL.glDeleteBuffers(1, [buf])
            for fbo, color, depth in self._targets.values():
                GL.glDeleteFramebuffers(1, [fbo])
                GL.glDeleteTextures(1, [color])
                GL.glDeleteRenderbuffers(1, [depth])
        finally:
            self._programs.clear()
            self._textures.clear()
            self._buffers.clear()
            self._targets.clear()
            EGL.eglMakeCurrent(self._display, EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE,
                               EGL.EGL_NO_CONTEXT)
            EGL.eglDestroySurface(self._display, self._surface)
            EGL.eglDestroyContext(self._display, self._context)
            EGL.eglTerminate(self._display)


def _text(log) -> str:
    if isinstance(log, bytes):
        return log.decode("utf-8", "replace").strip()
    return str(log).strip()


def _uniform(GL, loc: int, typ: str, count: int, value: np.ndarray) -> None:
    """glUniform* for a loose uniform; matrices are column-major already (transpose off,
    as ES 2.0 requires)."""
    matrix = {"mat2": GL.glUniformMatrix2fv, "mat3": GL.glUniformMatrix3fv,
              "mat4": GL.glUniformMatrix4fv}.get(typ)
    if matrix is not None:
        matrix(loc, count, GL.GL_FALSE, value.astype(np.float32))
        return
    ints = {"int": GL.glUniform1iv, "bool": GL.glUniform1iv, "ivec2": GL.glUniform2iv,
            "bvec2": GL.glUniform2iv, "ivec3": GL.glUniform3iv, "bvec3": GL.glUniform3iv,
            "ivec4": GL.glUniform4iv, "bvec4": GL.glUniform4iv}.get(typ)
    if ints is not None:
        ints(loc, count, value.astype(np.int32))
        return
    fn = {"float": GL.glUniform1fv, "vec2": GL.glUniform2fv, "vec3": GL.glUniform3fv,
          "vec4": GL.glUniform4fv}[typ]
    fn(loc, count, value.astype(np.float32))
