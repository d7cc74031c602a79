"""Preview rendering of compiled materials on Mesa's software drivers.

Modules, one job each:

- `scene`: the reference sphere, camera, light rig and checker background, and the
  conventions every preview follows (colour encoding, orientation, depth);
- `textures`: images to mip chains (or a placeholder), identical for every backend;
- `engine`: the compile output's pass interface turned into bytes a backend uploads;
- `gl` (backends `gl` and `osmesa`), `gles2`, `vulkan`: one renderer class per API;
- `glstate`: manifest states as OpenGL calls, shared by `gl` and `gles2`;
- `worker`: each backend in a process of its own (PyOpenGL fixes its platform at import).

Callers use `BackendProcess` (or `fxc.preview`); `make_renderer` is for code already running
in a process prepared for one backend.
"""

from .worker import BACKENDS, TARGET_OF, BackendProcess, make_renderer

__all__ = ["BACKENDS", "TARGET_OF", "BackendProcess", "make_renderer"]
