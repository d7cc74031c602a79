"""One process per backend: why, and the small protocol between it and the caller.

PyOpenGL binds its platform (EGL, OSMesa, GLX) when `OpenGL` is first imported, from
`PYOPENGL_PLATFORM`, and cannot switch afterwards; `osmesa` needs the OSMesa platform and
`gles2` the EGL one, so no single process can host every backend. Rather than make import
order a rule for the whole program, each backend runs in a worker process started with its
environment decided before anything imports OpenGL (`environment()`, which also sets
`EGL_PLATFORM=surfaceless` and `GALLIVM_PERF=nopt` unless they are set). That also means a
driver crash (a segfault in Mesa) costs one frame and a diagnostic, not the batch: the
next frame starts a fresh worker. Workers run side by side, so rendering for several
backends uses several cores.

Protocol: the parent writes length-prefixed pickles to the worker's stdin and reads them
from a private copy of its stdout (the worker points file descriptor 1 at stderr, so a
driver that prints cannot corrupt the stream); stderr goes to a temporary file whose tail
is quoted when a worker dies. Messages:

    worker -> ("ready", info) | ("unavailable", message)          once, at start
    parent -> ("render", RenderJob) ; worker -> ("frame", rgba | None, shape, diagnostics)
    parent -> ("close",)            ; worker -> ("closed", diagnostics, libraries)

`info["libraries"]` and the closing `libraries` are the shared libraries the worker has
mapped then (its driver, LLVM, the loaders, a texture decoder loaded at a first
textured frame): what a preview batch keys its earlier images on (`fxc.preview_reuse`).

Run as `python -m fxc.render BACKEND` (fxc/render/__main__.py).
"""

from __future__ import annotations

import os
import pickle
import struct
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import BinaryIO

import numpy as np

from .. import limits
from ..diagnostics import make
from ..model import Diagnostic
from .engine import BackendUnavailable, Engine, RenderJob
from .libraries import mapped_libraries

BACKENDS: tuple[str, ...] = ("gl", "osmesa", "gles2", "vulkan")
#: The compile target whose shaders each backend draws.
TARGET_OF = {"gl": "glsl", "osmesa": "glsl", "gles2": "gles2", "vulkan": "vulkan"}
CLIP_OF = {"gl": "gl", "osmesa": "gl", "gles2": "gl", "vulkan": "vulkan"}
#: What to install when a backend cannot start (Debian 12 package names).
PACKAGES = {"gl": "libegl-mesa0 libegl1 libgl1-mesa-dri", "osmesa": "libosmesa6",
            "gles2": "libgles2 libegl-mesa0", "vulkan": "mesa-vulkan-drivers libvulkan1"}
_PYOPENGL = {"gl": "egl", "osmesa": "osmesa", "gles2": "egl"}
_HEADER = struct.Struct("<Q")
_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


def environment(backend: str, base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment a backend's worker starts with."""
    env = dict(os.environ if base is None else base)
    platform = _PYOPENGL.get(backend)
    if platform is not None:
        env["PYOPENGL_PLATFORM"] = platform
    if platform == "egl":
        env.setdefault("EGL_PLATFORM", "surfaceless")
    # llvmpipe/lavapipe JIT-compile a shader variant per program and state; for previews of
    # a few thousand pixels that compile time is nearly all the time. Skipping LLVM's
    # optimisation passes halves a cold run and gave bit-identical images over the whole
    # conformance suite. Set GALLIVM_PERF yourself to choose otherwise.
    env.setdefault("GALLIVM_PERF", "nopt")
    # Mesa caches compiled shaders under ~/.cache/mesa_shader_cache by default: a preview
    # run must write nothing outside its output (and a cache there grows without bound)
    env.setdefault("MESA_SHADER_CACHE_DISABLE", "true")
    env.setdefault("MESA_GLSL_CACHE_DISABLE", "true")  # the name older Mesa reads
    # image limits for the texture decoder: the caller's (its thread's `limits.use`), never
    # an FXC_LIMITS this process was started with or another thread's
    env[limits.ENV] = limits.env_value()
    package_root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (package_root, env.get("PYTHONPATH")) if p)
    return env


def make_renderer(backend: str):
    """The backend's renderer, in this process (its PyOpenGL platform must be free or right)."""
    if backend in ("gl", "osmesa"):
        from .gl import GLRenderer

        return GLRenderer(backend)
    if backend == "gles2":
        from .gles2 import GLES2Renderer

        return GLES2Renderer()
    if backend == "vulkan":
        from .vulkan import VulkanRenderer

        return VulkanRenderer()
    raise KeyError(backend)


def _send(stream: BinaryIO, message: object) -> None:
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def _recv(stream: BinaryIO) -> object | None:
    head = stream.read(_HEADER.size)
    if len(head) < _HEADER.size:
        return None
    (n,) = _HEADER.unpack(head)
    data = stream.read(n)
    if len(data) < n:
        return None
    return pickle.loads(data)


# --------------------------------------------------------------------------- parent side


class WorkerDied(Exception):
    pass


class BackendProcess:
    """A backend in its own process. `render` never raises: failures are diagnostics."""

    def __init__(self, backend: str, env: dict[str, str] | None = None) -> None:
        if backend not in BACKENDS:
            raise KeyError(backend)
        self.backend = backend
        self._env = environment(backend, env)
        self._proc: subprocess.Popen | None = None
        self._log: tempfile._TemporaryFileWrapper | None = None
        self.info: dict = {}
        self.unavailable: str | None = None
        self._pending = False
        self.started = 0  # worker processes started: more than one after a recycle
        #: the shared libraries its workers reported (`fxc.preview_reuse`)
        self.libraries: set[str] = set()
        self._leftover: list[Diagnostic] = []  # what recycled workers said on their way out

    def _start(self) -> None:
        self.started += 1
        self._log = tempfile.TemporaryFile()
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "fxc.render", self.backend],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log, env=self._env)
        msg = _recv(self._proc.stdout)
        if msg is None:
            self._fail_start("the worker exited before it was ready")
        elif msg[0] == "unavailable":
            self.unavailable = msg[1]
            self._stop()
        else:
            self.info = msg[1]
            self.libraries.update(self.info.get("libraries") or ())

    def _fail_start(self, why: str) -> None:
        tail = self._stderr_tail()
        self._stop()
        self.unavailable = f"{why}{tail} (install the Debian packages {PACKAGES[self.backend]})"

    def _stderr_tail(self) -> str:
        if self._log is None:
            return ""
        try:
            self._log.seek(0)
            text = self._log.read().decode("utf-8", "replace").strip()
        except (OSError, ValueError):
            return ""
        lines = [x for x in text.splitlines() if x.strip()][-3:]
        return f": {' | '.join(lines)}" if lines else ""

    def _stop(self) -> None:
        if self._proc is not None:
            for stream in (self._proc.stdin, self._proc.stdout):
                try:
                    stream.close()
                except OSError:
                    pass
            try:
                self._proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
            self._proc = None
        if self._log is not None:
            self._log.close()
            self._log = None

    def available(self) -> bool:
        if self._proc is None and self.unavailable is None:
            self._start()
        return self.unavailable is None

    def submit(self, job: RenderJob) -> None:
        """Send a job without waiting (pair with `result`), so workers render side by side."""
        if not self.available():
            self._pending = False
            return
        try:
            _send(self._proc.stdin, ("render", job))
            self._pending = True
        except (BrokenPipeError, OSError):
            self._pending = True  # result() reports the death

    def result(self, job: RenderJob) -> tuple[np.ndarray | None, list[Diagnostic]]:
        if self.unavailable is not None:
            return None, [make("error", "FXC210", f"{self.backend}: backend unavailable: "
                               f"{self.unavailable}", file=job.source)]
        if not self._pending:
            return None, []
        self._pending = False
        msg = _recv(self._proc.stdout) if self._proc is not None else None
        if msg is None or msg[0] != "frame":
            code = None
            if self._proc is not None:
                try:  # reaped, so that the exit status is known
                    code = self._proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    code = None
            tail = self._stderr_tail()
            self._stop()
            return None, [make("error", "FXC211", f"{self.backend}: the worker process died "
                               f"while rendering {job.label or 'a material'} (exit status "
                               f"{code}){tail}; the next material starts a new one",
                               file=job.source)]
        _kind, data, shape, diags = msg
        image = None if data is None else np.frombuffer(data, dtype=np.uint8).reshape(shape)
        self._recycle_if_grown()
        return image, list(diags)

    def _recycle_if_grown(self) -> None:
        """End the worker when its memory grew past `render_worker_bytes`; the next frame
        starts a fresh one, which renders the same pixels (a frame depends on its job
        only). Why: a driver may keep memory for every frame. Debian 12's lavapipe
        (Mesa 22.3) compiles a shader whose loop is bounded by a uniform (every lit
        material's light loop) again at each draw, with the uniform's value inlined, and
        never frees the compile: 1.6 MB a lit frame, 1.28 GB for a preview of a
        2,000-material library (some 5 GB for 10,000). Its resident size is read from
        /proc after each frame (a few microseconds); where there is none, nothing is
        recycled."""
        if self._proc is None:
            return
        try:
            with open(f"/proc/{self._proc.pid}/statm", "rb") as f:
                resident = int(f.read().split()[1]) * _PAGE
        except (OSError, ValueError, IndexError):
            return
        if resident > limits.current().render_worker_bytes:
            self._leftover += self.close()

    @property
    def busy(self) -> bool:
        """A job was sent and its frame not taken yet (`result`)."""
        return self._pending

    def render(self, job: RenderJob) -> tuple[np.ndarray | None, list[Diagnostic]]:
        self.submit(job)
        return self.result(job)

    def close(self) -> list[Diagnostic]:
        """Stop the worker; returns what it reported on the way out (validation messages),
        and what the workers recycled before it did."""
        diags, self._leftover = self._leftover, []
        if self._proc is not None:
            try:
                _send(self._proc.stdin, ("close",))
                msg = _recv(self._proc.stdout)
                if msg is not None and msg[0] == "closed":
                    diags += list(msg[1])
                    self.libraries.update(msg[2])
            except (BrokenPipeError, OSError):
                pass
        self._stop()
        return diags

    def __enter__(self) -> BackendProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


#: Frames a backend is to draw per worker its pool may have (`BackendPool.expect`). A
#: worker's start and its first compiles cost about half a second of the cores, which a
#: batch that draws frames here and there (an edited texture's materials among thousands
#: that stood) paid for nothing: 368 of 8,000 previews on four backends (92 a backend)
#: took 13.4 s with two workers a backend, 10.6-11.3 s with one.
FRAMES_PER_WORKER = 100


class BackendPool:
    """Up to `workers` processes of one backend, each started when a frame finds all the
    others busy, and no more than the frames to draw are worth (`expect`): a batch draws
    as many frames at once as its slowest backend needs and the cores allow (lavapipe's
    frames cost several times llvmpipe's, so a batch of both grows more Vulkan workers
    than GL ones), and a backend whose every frame stood (`fxc.preview_reuse`) starts
    none. A frame depends on its job only, so the images are the same for any number of
    workers; each worker holds one frame at a time, so its memory check
    (`render_worker_bytes`) and a death are each one frame's matter, as with one
    process."""

    def __init__(self, backend: str, env: dict[str, str] | None = None, workers: int = 1
                 ) -> None:
        self.backend = backend
        self._env = env
        self.workers = max(1, workers)
        self.procs: list[BackendProcess] = []
        self._worth = self.workers  # the most workers the frames ahead are worth

    def expect(self, frames: int) -> None:
        """`frames` are to be drawn next (a chunk's): workers are started for them only
        up to one per `FRAMES_PER_WORKER` (one at least); those running stay."""
        self._worth = max(1, -(-frames // FRAMES_PER_WORKER))

    def ready(self) -> bool:
        """Whether a frame can be sent now (`submit`) without one being taken first."""
        return self._idle() is not None or self._may_grow()

    def submit(self, job: RenderJob) -> BackendProcess:
        """Send `job` to an idle worker, or to a new one (`ready` said there is room); the
        worker whose `result` gives its frame. A backend that cannot start is never busy:
        its one worker answers every job with FXC210, and no second one is tried."""
        proc = self._idle()
        if proc is None:
            proc = BackendProcess(self.backend, self._env)
            self.procs.append(proc)
        proc.submit(job)
        return proc

    def _idle(self) -> BackendProcess | None:
        return next((p for p in self.procs if not p.busy), None)

    def _may_grow(self) -> bool:
        return len(self.procs) < min(self.workers, self._worth)

    @property
    def started(self) -> int:
        return sum(p.started for p in self.procs)

    @property
    def libraries(self) -> set[str]:
        return set().union(*(p.libraries for p in self.procs))

    def close(self) -> list[Diagnostic]:
        return [d for p in self.procs for d in p.close()]


# --------------------------------------------------------------------------- worker side


def _serve(backend: str, proto_in: BinaryIO, proto_out: BinaryIO) -> int:
    try:
        renderer = make_renderer(backend)
    except BackendUnavailable as exc:
        _send(proto_out, ("unavailable", str(exc)))
        return 0
    except Exception as exc:  # an unexpected failure is still an answer, not a traceback
        _send(proto_out, ("unavailable", f"{type(exc).__name__}: {exc} (install the Debian "
                                         f"packages {PACKAGES[backend]})"))
        return 0
    _send(proto_out, ("ready", {"backend": backend,
                                "renderer": getattr(renderer, "renderer_string", "?"),
                                "context": getattr(renderer, "context_kind", "?"),
                                "pid": os.getpid(), "libraries": mapped_libraries()}))
    engine = Engine(CLIP_OF[backend])
    while True:
        msg = _recv(proto_in)
        if msg is None or msg[0] == "close":
            break
        job: RenderJob = msg[1]
        diags: list[Diagnostic] = []
        try:
            frame, diags = engine.prepare(job)
            image, rdiags = renderer.render(frame)
            diags += rdiags
            _send(proto_out, ("frame", image.tobytes(), image.shape, diags))
        except Exception as exc:
            diags.append(make("error", "FXC211", f"{backend}: {job.label or 'frame'}: "
                              f"{type(exc).__name__}: {exc}", file=job.source))
            _send(proto_out, ("frame", None, None, diags))
    leftover: list[Diagnostic] = []
    try:
        renderer.close()
        drain = getattr(renderer, "drain_messages", None)
        if drain is not None:
            leftover = drain()
    except Exception as exc:
        leftover.append(make("error", "FXC211", f"{backend}: closing failed: {exc}"))
    if msg is not None:
        try:
            _send(proto_out, ("closed", leftover, mapped_libraries()))
        except (BrokenPipeError, OSError):
            pass
    return 0


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1 or args[0] not in BACKENDS:
        sys.stderr.write(f"usage: python -m fxc.render {{{','.join(BACKENDS)}}}\n")
        return 2
    proto_out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # anything a driver prints goes to stderr, never into the protocol
    return _serve(args[0], sys.stdin.buffer, proto_out)


if __name__ == "__main__":
    sys.exit(main())
