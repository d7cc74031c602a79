"""Each render backend makes its context, draws, reads back, right side up; Vulkan is clean
under the validation layer. Backends run in their worker processes (fxc.render.worker),
the way fxc uses them; none of these tests skips: a missing driver fails with the Debian
package to install.

The plumbing tests draw the preview sphere with tiny shaders of their own (not fxc's
generated ones): red where the sphere's y > 0, green where x > 0, so the four quadrants of
the image tell top from bottom and left from right on every backend.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from factories import image, material, sampler, texture
from fxc import glslang
from fxc.model import DEFAULT_SAMPLER_STATES
from fxc.preview import render_items
from fxc.render import BACKENDS, TARGET_OF, BackendProcess
from fxc.render.engine import RenderJob
from fxc.render.scene import checker_background
from fxc.render.textures import PLACEHOLDER_COLORS
from fxc.render.worker import PACKAGES

ROOT = Path(__file__).resolve().parents[1]
VALIDATION = {**os.environ, "VK_INSTANCE_LAYERS": "VK_LAYER_KHRONOS_validation",
              # synchronization validation too: it found an upload/readback hazard once
              "VK_LAYER_ENABLES": "VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT"}
SIZE = 64

# --------------------------------------------------------------------------- own shaders

_TRANSFORMS = """{
    mat4 fx_world_view;
    mat4 fx_projection;
    mat4 fx_world_view_it;
}"""
_COLOR = "vec4(step(0.0, fxv_p.y), step(0.0, fxv_p.x), 0.25, 1.0)"
SHADERS = {
    "glsl": (
        f"#version 330 core\nlayout(std140) uniform FxTransforms {_TRANSFORMS};\n"
        "layout(location = 0) in vec3 fx_position;\nout vec3 fxv_p;\n"
        "void main() { fxv_p = fx_position; "
        "gl_Position = fx_projection * fx_world_view * vec4(fx_position, 1.0); }\n",
        f"#version 330 core\nin vec3 fxv_p;\nlayout(location = 0) out vec4 c;\n"
        f"void main() {{ c = {_COLOR}; }}\n"),
    "gles2": (
        "#version 100\nprecision highp float;\nuniform mat4 fx_world_view;\n"
        "uniform mat4 fx_projection;\nattribute vec3 fx_position;\nvarying vec3 fxv_p;\n"
        "void main() { fxv_p = fx_position; "
        "gl_Position = fx_projection * fx_world_view * vec4(fx_position, 1.0); }\n",
        "#version 100\nprecision mediump float;\nvarying vec3 fxv_p;\n"
        f"void main() {{ gl_FragColor = {_COLOR}; }}\n"),
    "vulkan": (
        f"#version 450\nlayout(std140, set = 0, binding = 0) uniform FxTransforms "
        f"{_TRANSFORMS};\nlayout(location = 0) in vec3 fx_position;\n"
        "layout(location = 0) out vec3 fxv_p;\nvoid main() { fxv_p = fx_position; "
        "gl_Position = fx_projection * fx_world_view * vec4(fx_position, 1.0); }\n",
        "#version 450\nlayout(location = 0) in vec3 fxv_p;\n"
        f"layout(location = 0) out vec4 c;\nvoid main() {{ c = {_COLOR}; }}\n"),
}


def _pass(target: str, build: Path) -> dict:
    """A manifest pass (as fxc.compile writes them) for the test shaders."""
    vert, frag = SHADERS[target]
    stages = {}
    for stage, text in (("vertex", vert), ("fragment", frag)):
        rel = f"quadrants.{target}.{stage}"
        (build / rel).write_text(text, encoding="utf-8")
        stages[stage] = {"source": rel}
        if target == "vulkan":
            blob, diags = glslang.compile_spirv(text, stage, file=rel)
            assert blob is not None, [d.format() for d in diags]
            (build / (rel + ".spv")).write_bytes(blob)
            stages[stage]["spirv"] = rel + ".spv"
    blocked = target != "gles2"
    uniforms = [{"name": n, "type": "mat4", "source": {"scene": s},
                 **({"block": "FxTransforms", "offset": o} if blocked else {})}
                for n, s, o in (("fx_world_view", "world_view", 0),
                                ("fx_projection", "projection", 64),
                                ("fx_world_view_it", "world_view_inverse_transpose", 128))]
    blocks = [{"name": "FxTransforms", "stage": "vertex", "size": 192,
               "set": 0 if target == "vulkan" else None, "binding": 0}] if blocked else []
    return {"stages": stages, "uniforms": uniforms, "blocks": blocks, "samplers": [],
            "attributes": [{"name": "fx_position", "type": "vec3", "location": 0,
                            "semantic": "POSITION", "input_set": 0}],
            "states": {}, "requires": []}


def _start(backend: str, env=None) -> BackendProcess:
    proc = BackendProcess(backend, env)
    assert proc.available(), (
        f"render backend {backend} cannot start: {proc.unavailable}. Install the Debian "
        f"packages {PACKAGES[backend]} (scripts/setup-system.sh installs them all)")
    return proc


# --------------------------------------------------------------------------- tests


@pytest.mark.parametrize("backend", BACKENDS)
def test_context_draw_readback_orientation(backend: str, tmp_path: Path) -> None:
    target = TARGET_OF[backend]
    job = RenderJob((_pass(target, tmp_path),), target, str(tmp_path), str(ROOT), SIZE, SIZE,
                    "test", "quadrants")
    with _start(backend, VALIDATION) as proc:
        img, diags = proc.render(job)
        assert not diags, [d.format() for d in diags]
        info = proc.info
    assert img is not None and img.shape == (SIZE, SIZE, 4) and img.dtype == np.uint8
    q = SIZE // 4
    expect = {  # (row, column) of each quadrant's middle: (red, green)
        (q, q): (255, 0), (q, 3 * q): (255, 255), (3 * q, q): (0, 0), (3 * q, 3 * q): (0, 255)}
    for (y, x), (r, g) in expect.items():
        assert tuple(img[y, x, :2]) == (r, g), (
            f"{backend}: pixel at row {y}, column {x} is {tuple(img[y, x, :3])}; row 0 must "
            "be the top of the image and +x the right")
    corner = img[0, 0]
    assert tuple(corner) == tuple(checker_background(SIZE)[0, 0]), "background missing"
    if backend == "osmesa":
        assert info["context"].startswith("OSMesa"), info
    if backend == "gl":
        assert info["context"].startswith("EGL"), info
    if backend == "gles2":
        assert "EGL_CONTEXT_CLIENT_VERSION 2" in info["context"], info
        assert "OpenGL ES" in info["context"], info


def _example_items():
    from fxc.pipeline import resolve_files

    docs = resolve_files(sorted((ROOT / "examples").glob("*.dae")), ROOT)
    return [(d.source, d.collada_version, list(d.materials), list(d.diagnostics))
            for d in docs]


def test_vulkan_validation_clean_on_examples() -> None:
    """Every example material on Vulkan with VK_LAYER_KHRONOS_validation: no message."""
    rendered, diags = render_items(_example_items(), ROOT, ["vulkan"], SIZE, env=VALIDATION)
    bad = [d.format() for d in diags if d.code in ("FXC210", "FXC211", "FXC212")]
    assert not bad, bad
    assert rendered and all(r.image is not None for r in rendered)


def test_vulkan_messenger_reports_validation_errors() -> None:
    """The messenger works: a deliberately invalid call is reported as FXC212.

    Runs in this process: the Vulkan backend does not use PyOpenGL, so it needs no worker.
    """
    from fxc.render.engine import Frame
    from fxc.render.vulkan import VulkanRenderer

    r = VulkanRenderer(validate=True)
    try:
        vk = r.vk
        frame = Frame(4, 4, checker_background(4))
        r._ensure_device(set(), [], frame)  # no samplerAnisotropy enabled
        bad = vk.vkCreateSampler(r._device, vk.VkSamplerCreateInfo(
            magFilter=vk.VK_FILTER_LINEAR, minFilter=vk.VK_FILTER_LINEAR,
            anisotropyEnable=vk.VK_TRUE, maxAnisotropy=4.0, maxLod=1.0), None)
        vk.vkDestroySampler(r._device, bad, None)
        diags = r.drain_messages(frame)
    finally:
        r.close()
    assert diags and all(d.code == "FXC212" and d.severity == "error" for d in diags)
    assert any("anisotrop" in d.message.lower() for d in diags), [d.message for d in diags]


@pytest.mark.parametrize("backend", BACKENDS)
def test_missing_image_shows_placeholder(backend: str) -> None:
    missing = sampler("gone-sampler", img=image("gone", "examples/textures/gone.png",
                                                exists=False))
    mat = material("constant", extra={"emission": texture("emission", missing)})
    rendered, diags = render_items([("test.dae", "1.5.0", [mat], [])], ROOT, [backend], SIZE)
    assert [d.code for d in diags if d.code == "FXC200"], [d.format() for d in diags]
    (r,) = rendered
    assert r.image is not None
    centre = r.image[SIZE // 4: 3 * SIZE // 4, SIZE // 4: 3 * SIZE // 4, :3].reshape(-1, 3)
    colours = {tuple(int(c) for c in p) for p in centre}
    magenta, black = (tuple(c[:3]) for c in PLACEHOLDER_COLORS)
    assert magenta in colours and black in colours, "placeholder checker not visible"


def test_sampler_states_reach_every_backend() -> None:
    """WRAP, MIRROR, CLAMP and BORDER on texcoord set 1 render four different spheres, and
    each backend renders each alike (within the agreement tolerance)."""
    from fxc.compare import BACKENDS as AGREE
    from fxc.compare import PAIR_DIFFERENT, compare

    checker = image("checker", "examples/textures/checker.png")
    mats = []
    for mode in ("WRAP", "MIRROR", "CLAMP", "BORDER"):
        states = DEFAULT_SAMPLER_STATES.__class__(**{
            **DEFAULT_SAMPLER_STATES.__dict__, "wrap_s": mode, "wrap_t": mode,
            "border_color": (1.0, 1.0, 1.0, 1.0)})  # a colour Vulkan 1.0 has
        mats.append(material("constant", id_=mode, extra={
            "emission": texture("emission", sampler(f"{mode}-s", img=checker, states=states),
                                input_set=1)}))
    rendered, diags = render_items([("test.dae", "1.5.0", mats, [])], ROOT, list(BACKENDS),
                                   SIZE)
    assert not [d for d in diags if d.severity == "error"], [d.format() for d in diags]
    by = {(r.material, r.backend): r.image for r in rendered}
    for b in BACKENDS:
        for i, m in enumerate(("WRAP", "MIRROR", "CLAMP")):  # gles2 has no BORDER: CLAMP
            for n in ("WRAP", "MIRROR", "CLAMP", "BORDER")[i + 1:]:
                if b == "gles2" and (m, n) == ("CLAMP", "BORDER"):
                    continue
                assert compare(by[m, b], by[n, b], PAIR_DIFFERENT).clearly_different, (b, m, n)
        for m in ("WRAP", "MIRROR", "CLAMP", "BORDER"):
            if b != "gles2" or m != "BORDER":
                assert compare(by[m, "gl"], by[m, b], AGREE).same, (m, b)


def test_worker_death_is_a_diagnostic_and_the_next_frame_recovers(tmp_path: Path) -> None:
    target = TARGET_OF["gl"]
    job = RenderJob((_pass(target, tmp_path),), target, str(tmp_path), str(ROOT), 16, 16,
                    "test", "quadrants")
    with _start("gl") as proc:
        proc._proc.kill()
        proc._proc.wait()
        img, diags = proc.render(job)
        assert img is None and [d.code for d in diags] == ["FXC211"], diags
        assert "exit status -9" in diags[0].message, diags[0].message
        assert "RuntimeWarning" not in diags[0].message  # the worker starts cleanly
        img, diags = proc.render(job)
        assert img is not None and not diags


@pytest.mark.parametrize("backend", ["gl", "vulkan"])
def test_a_worker_past_its_memory_limit_is_recycled_with_the_same_pixels(backend: str
                                                                          ) -> None:
    """`render_worker_bytes`: a worker whose memory grew past it after a frame is ended,
    and the next frame starts a fresh one. Debian 12's lavapipe keeps a compile of every
    lit frame (1.6 MB each), so a batch's Vulkan worker grew without bound. At a limit of
    one byte every frame has a worker of its own: the same images, every worker's
    validation messages still reported (none), and one start per frame."""
    from fxc import limits

    items = _example_items()
    plain, _ = render_items(items, ROOT, [backend], 32, env=VALIDATION)
    started: list[int] = []
    close = BackendProcess.close

    def counted(self):
        started.append(self.started)
        return close(self)

    with limits.use(limits.Limits(render_worker_bytes=1)):
        BackendProcess.close = counted
        try:
            recycled, diags = render_items(items, ROOT, [backend], 32, env=VALIDATION)
        finally:
            BackendProcess.close = close
    frames = sum(r.image is not None for r in plain)
    assert frames >= 10 and max(started) == frames, (frames, started)
    assert [(r.source, r.label, r.diagnostics) for r in recycled] == \
        [(r.source, r.label, r.diagnostics) for r in plain]
    for a, b in zip(plain, recycled):
        assert (a.image is None and b.image is None) or np.array_equal(a.image, b.image)
    assert not [d.format() for d in diags if d.code in ("FXC210", "FXC211", "FXC212")]


def test_a_pool_of_workers_draws_the_frames_of_one_worker_in_the_same_order(monkeypatch
                                                                           ) -> None:
    """`BackendPool`: a frame goes to a free worker of its backend, a new one where all
    are busy, up to `workers`; the frames come back in the batch's order, the same
    pixels and diagnostics as one worker draws. A worker that dies costs its own frame
    only (FXC211), and the next frame of that worker starts a fresh one."""
    from fxc.render import worker as worker_module

    items = _example_items()
    backends = ["gl", "vulkan"]
    plain, plain_diags = render_items(items, ROOT, backends, 32, env=VALIDATION)
    procs: dict[str, set[int]] = {b: set() for b in backends}
    start, submit = BackendProcess._start, BackendProcess.submit
    doomed = next(r.label for r in plain if r.image is not None and r.backend == "vulkan")
    killed: list[str] = []

    def counted(self):
        procs[self.backend].add(id(self))
        return start(self)

    def submitted(self, job):  # one Vulkan worker dies with the frame of `doomed`
        submit(self, job)
        if job.label == doomed and self.backend == "vulkan" and not killed:
            killed.append(job.label)
            self._proc.kill()

    monkeypatch.setattr(BackendProcess, "_start", counted)
    monkeypatch.setattr(BackendProcess, "submit", submitted)
    monkeypatch.setattr(worker_module, "FRAMES_PER_WORKER", 1)  # a worker a frame is worth
    pooled, diags = render_items(items, ROOT, backends, 32, env=VALIDATION, workers=3)
    frames = sum(r.image is not None for r in plain)
    assert frames >= 10 and killed == [doomed]
    assert {b: len(p) for b, p in procs.items()} == {"gl": 3, "vulkan": 3}
    assert [(r.source, r.label, r.backend) for r in pooled] == \
        [(r.source, r.label, r.backend) for r in plain]
    for a, b in zip(plain, pooled):
        if (b.label, b.backend) == (doomed, "vulkan"):
            assert b.image is None and [d.code for d in b.diagnostics] == ["FXC211"]
            continue
        assert a.diagnostics == b.diagnostics
        assert (a.image is None and b.image is None) or np.array_equal(a.image, b.image)
    assert [d for d in diags if d.code != "FXC211"] == plain_diags


def test_pyopengl_platform_is_fixed_per_process() -> None:
    """Asking one process for osmesa after gl (EGL) is refused with a clear reason, which is
    why every backend runs in a worker of its own."""
    code = ("from fxc.render.gl import GLRenderer\n"
            "from fxc.render.engine import BackendUnavailable\n"
            "r = GLRenderer('gl')\n"
            "try:\n    GLRenderer('osmesa')\nexcept BackendUnavailable as e:\n"
            "    print('refused:', e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert "refused:" in out.stdout and "process of its own" in out.stdout, out


# --------------------------------------------------------------------------- engine units


def test_std140_packing_and_matrix_order() -> None:
    """Row-major manifest matrices go up column-major, columns and array elements 16 bytes
    apart (std140), ints as ints."""
    from fxc.render.engine import _as_floats, pack_std140

    m3 = _as_floats(list(range(1, 10)), "mat3", 1)
    arr = _as_floats([[1, 2, 3, 4], [5, 6, 7, 8]], "vec4", 2)
    data = pack_std140(96, [(0, "mat3", None, m3), (48, "vec4", 2, arr),
                            (80, "int", None, np.array([3]))])
    f = np.frombuffer(data, dtype=np.float32)
    assert f[:12].reshape(3, 4)[:, :3].tolist() == [[1, 4, 7], [2, 5, 8], [3, 6, 9]]
    assert f[12:20].tolist() == [1, 2, 3, 4, 5, 6, 7, 8]
    assert np.frombuffer(data[80:84], dtype=np.int32)[0] == 3


def test_textures_power_of_two_bottom_up_and_archives(tmp_path: Path) -> None:
    import zipfile

    from PIL import Image

    from fxc.render.textures import TextureLoader, nearest_power_of_two

    assert [nearest_power_of_two(n) for n in (1, 3, 300, 384, 717, 5000)] == \
        [1, 4, 256, 512, 512, 2048]
    img = Image.new("RGBA", (4, 2), (0, 0, 255, 255))
    img.putpixel((0, 0), (255, 0, 0, 255))  # top-left red
    img.save(tmp_path / "t.png")
    with zipfile.ZipFile(tmp_path / "a.zae", "w") as zf:
        zf.write(tmp_path / "t.png", "dir/t.png")
    loader = TextureLoader()
    for rel in ("t.png", "a.zae/dir/t.png"):
        tex, diags = loader.load({"id": "t", "path": rel}, tmp_path)
        assert not diags and not tex.placeholder and tex.sizes[0] == (4, 2)
        level0 = np.frombuffer(tex.levels[0], dtype=np.uint8).reshape(2, 4, 4)
        assert tuple(level0[1, 0]) == (255, 0, 0, 255), "first row in memory = image bottom"
        assert tex.sizes[-1] == (1, 1)


def test_textures_deep_samples_and_undecodable_files(tmp_path: Path) -> None:
    """16-bit and float images are scaled, not clipped (Pillow's convert turns a 16-bit
    grey PNG white); any decoder failure, a header claiming billions of pixels included,
    is the placeholder with a message that holds no memory address."""
    from PIL import Image

    from fxc.render.textures import MAX_PIXELS, TextureLoader

    ramp8 = np.tile(np.arange(0, 256, 16, dtype=np.uint8), (4, 1))  # 16 x 4
    Image.fromarray(ramp8, "L").save(tmp_path / "g8.png")
    Image.fromarray(ramp8.astype(np.uint16) * 257).save(tmp_path / "g16.png")
    Image.fromarray(ramp8.astype(np.float32) / 255.0, "F").save(tmp_path / "f.tif")
    (tmp_path / "junk.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(200)))
    big = Image.new("L", (1, 1))
    big.save(tmp_path / "big.png")
    data = bytearray((tmp_path / "big.png").read_bytes())  # IHDR: claim 65536 x 65536
    data[16:24] = (65536).to_bytes(4, "big") * 2
    (tmp_path / "big.png").write_bytes(bytes(data))
    assert 65536 * 65536 > MAX_PIXELS
    loader = TextureLoader()
    levels = {}
    for name in ("g8.png", "g16.png", "f.tif"):
        tex, diags = loader.load({"id": name, "path": name}, tmp_path)
        assert not tex.placeholder
        assert [d.code for d in diags] == ([] if name == "g8.png" else ["FXC204"])
        levels[name] = np.frombuffer(tex.levels[0], dtype=np.uint8)
    assert np.array_equal(levels["g16.png"], levels["g8.png"])
    assert np.abs(levels["f.tif"].astype(int) - levels["g8.png"]).max() <= 1
    for name in ("junk.png", "big.png"):
        tex, diags = loader.load({"id": name, "path": name}, tmp_path)
        (d,) = diags
        assert tex.placeholder and d.code == "FXC202" and " at 0x" not in d.message, d.message


def test_engine_matrix_fed_to_smaller_matrices() -> None:
    """A 4x4 engine value bound to a mat2/mat3 uniform is its upper-left corner, column-major
    (16 values divide into 2x2 blocks too: that once took four mat2s' worth of it)."""
    from fxc.render.engine import _as_floats

    m = np.arange(16.0).reshape(4, 4)  # row-major, as COLLADA and the engine write it
    assert list(_as_floats(m, "mat2", 1)) == [0, 4, 1, 5]
    assert list(_as_floats(m, "mat3", 1)) == [0, 4, 8, 1, 5, 9, 2, 6, 10]
    two = np.array([[1.0, 2.0], [3.0, 4.0]] * 4)  # four mat2 values of a mat2[4]
    assert list(_as_floats(two, "mat2", 4)[:4]) == [1, 3, 2, 4]
