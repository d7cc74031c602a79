"""`fxc preview --out-dir`: an image rendered by an earlier batch into the folder stands
for this batch's when nothing it was drawn from changed.

Why: a batch renders every image again, about 30 ms an image a backend here; a library of
10,000 materials on four backends is some twenty minutes each time a pipeline or an artist
asks for its pictures, most of them the same pixels as the last time. A frame depends
only on its job (`fxc.render.worker`: a recycled worker draws the same pixels), so an
image is reused when the key of its job matches the one it was rendered from and the PNG
is still the file that batch wrote (its size and mtime). The key holds:

- what the material is drawn with: its manifest entry on the target (its values, and
  its program, states, images and technique by the content hashes that name them: what
  the passes are joined from), the bytes of its program's shader files and of every
  image it names (a texture edited in place changes the key; a missing one is keyed as
  missing), the size, the target and the backend, and the document and label that its
  diagnostics name;
- what draws it: fxc's code (`fxc.code_id`: the scene, the renderer), the limits the
  texture decoder runs under, the environment variables that steer Mesa and the loaders,
  the CPU (llvmpipe's and lavapipe's code is generated for the host's instruction set),
  and every shared library the backend's worker process had mapped (Mesa's driver, LLVM,
  the Vulkan loader, PyOpenGL's and numpy's native parts), as path, size and mtime.

The libraries are learnt from a worker (`/proc/self/maps`, sent when it is ready and when
it closes) and recorded in `STATE`; the next batch checks them with a `stat` each, so a
batch that reuses every image of a backend starts no worker for it. A Debian upgrade of
Mesa or LLVM changes a library's mtime, and every image of that backend is drawn again.
`--rerender` ignores what is there. The state is written after the index, atomically;
a state that cannot be read is ignored (everything is rendered again), never trusted.
"""

from __future__ import annotations

import json
import os
import platform
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

from . import digest, limits
from .code_id import code_id
from .json_text import canonical
from .manifest import referenced

#: Beside the images and index.json in the batch's folder.
STATE = ".fxc-preview.json"
STATE_VERSION = 1
#: What the key of a job starts with: a new spelling of the key is a new version.
KEY_VERSION = 2
#: Environment variables that change what a backend draws or which driver draws it.
_ENV_PREFIXES = ("MESA_", "GALLIUM_", "GALLIVM_", "LP_", "LIBGL_", "VK_", "EGL_",
                 "__EGL_", "__GLX_", "PYOPENGL_", "LD_")


def _stamp(path: str) -> list:
    """[path, size, mtime_ns] as the file is now; a missing one has size -1."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):  # ValueError: a NUL in a path a damaged state names
        return [path, -1, 0]
    return [path, st.st_size, st.st_mtime_ns]


@cache
def _cpu() -> str:
    """The host's CPU as far as generated code depends on it: its model and flags."""
    model = flags = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                name, _, value = line.partition(":")
                name = name.strip()
                if name == "model name" and not model:
                    model = value.strip()
                elif name == "flags" and not flags:
                    flags = value.strip()
                if model and flags:
                    break
    except OSError:
        pass
    return f"{platform.machine()}|{model}|{flags}"


def driver_key(backend: str, env: dict[str, str], libraries: Iterable[str]) -> str:
    """What draws `backend`'s images (module docstring), as a digest."""
    steering = sorted((k, v) for k, v in env.items() if k.startswith(_ENV_PREFIXES))
    parts = {"backend": backend, "fxc": code_id(), "limits": limits.env_value(),
             "cpu": _cpu(), "env": steering, "libraries": [_stamp(p) for p in libraries]}
    return digest.of_bytes(canonical(parts).encode("utf-8"))


class _FileDigests:
    """Each file's digest read once per batch (a texture many materials share)."""

    def __init__(self) -> None:
        self._known: dict[tuple[str, str], str] = {}

    def shader(self, build_dir: str, rel: str) -> str:
        return self._of(build_dir, rel, lambda: digest.of_file(os.path.join(build_dir, rel)))

    def image(self, root: str, rel: str) -> str:
        from .render.textures import read_asset

        # as the texture decoder reads it (archives walked into), never more than it would
        return self._of(root, rel, lambda: digest.of_bytes(read_asset(Path(root), rel)))

    def _of(self, base: str, rel: str, read) -> str:
        key = (base, rel)
        if key not in self._known:
            try:
                self._known[key] = read()
            except (OSError, zipfile.BadZipFile) as exc:  # what the texture decoder meets
                self._known[key] = f"unreadable:{type(exc).__name__}"  # the render says why
        return self._known[key]


def _files_of(manifest: dict, material: dict, target: str, build_dir: str, root: str,
              files: _FileDigests) -> list:
    """The digests of the shader files of `material`'s program on `target` and of every
    image the material names (any target's: a superset is only stricter), in order."""
    out: list = []
    entry = (material.get("targets") or {}).get(target) or {}
    program = manifest["programs"].get(entry.get("program")) or {}
    for p in program.get("passes") or ():
        for stage, where in sorted((p.get("stages") or {}).items()):
            for kind in ("source", "spirv"):
                rel = (where or {}).get(kind)
                if isinstance(rel, str):
                    out.append([stage, kind, files.shader(build_dir, rel)])
    for image_id in sorted(referenced(material)["images"]):
        path = (manifest["images"].get(image_id) or {}).get("path")
        if isinstance(path, str) and path:
            out.append([image_id, files.image(root, path)])
    return out


@dataclass(frozen=True)
class Frame:
    """One preview to draw, as the batch knows it before it joins the passes: its
    material's manifest entry, the target and backend, the document and label its
    diagnostics name, the tile size, and where the shader files and images are."""

    manifest: dict
    material: dict
    target: str
    backend: str
    source: str
    label: str
    size: int
    build_dir: str
    root: str


@dataclass
class Earlier:
    """What the last batch into a folder recorded (`STATE`): per backend the libraries
    its worker had mapped and the driver key they made, per image the job key, the PNG's
    size and mtime, and the render's diagnostics (JSON) that its index entry repeats."""

    drivers: dict[str, dict] = field(default_factory=dict)
    images: dict[str, dict] = field(default_factory=dict)

    @classmethod
    def read(cls, out: Path) -> Earlier:
        try:
            data = json.loads((out / STATE).read_bytes())
        except (OSError, ValueError):
            return cls()
        if not isinstance(data, dict) or data.get("version") != STATE_VERSION:
            return cls()
        drivers, images = data.get("drivers"), data.get("images")
        if not isinstance(drivers, dict) or not isinstance(images, dict):
            return cls()
        return cls({b: d for b, d in drivers.items() if _driver_entry(d)},
                   {n: e for n, e in images.items() if _image_entry(e)})


def _driver_entry(d: object) -> bool:
    return isinstance(d, dict) and isinstance(d.get("key"), str) \
        and isinstance(d.get("libraries"), list) \
        and all(isinstance(p, str) for p in d["libraries"])


def _image_entry(e: object) -> bool:
    return isinstance(e, dict) and isinstance(e.get("key"), str) \
        and isinstance(e.get("backend"), str) \
        and isinstance(e.get("size"), int) and isinstance(e.get("mtime_ns"), int) \
        and isinstance(e.get("diagnostics"), list) and all(map(_diagnostic, e["diagnostics"]))


def _diagnostic(d: object) -> bool:
    """A diagnostic as `Diagnostic.to_json` spells it: what a reused preview says again
    (`fxc.diagnostics.replayed`). A folder restored from a cache others fill may hold
    anything; an entry that is not one is not reused."""
    return isinstance(d, dict) and all(isinstance(d.get(k), str)
                                       for k in ("severity", "code", "message")) \
        and isinstance(d.get("file"), (str, type(None))) \
        and (d.get("line") is None or type(d.get("line")) is int)


class Reuse:
    """One batch's decisions: which images stand as they are, and the state it leaves.

    `env`: each backend's worker environment (`fxc.render.worker.environment`). With
    `enabled` False (`--rerender`) nothing is reused, and the state is written afresh.
    """

    def __init__(self, out: Path, envs: dict[str, dict[str, str]], enabled: bool = True
                 ) -> None:
        self.out = out
        self.envs = envs
        self.earlier = Earlier.read(out) if enabled else Earlier()
        self._files = _FileDigests()
        self._same: dict[str, bool] = {}  # backend -> its driver is the last batch's
        self.images: dict[str, dict] = {}  # this batch's entries, for STATE
        self.libraries: dict[str, list[str]] = {}  # backend -> what its worker mapped
        self.reused = 0

    def _same_driver(self, backend: str) -> bool:
        """Whether what draws `backend` is what drew the last batch's images of it: the
        libraries its state lists, a stat each, make the key it recorded."""
        if backend not in self._same:
            d = self.earlier.drivers.get(backend)
            if d is not None:
                self.libraries[backend] = list(d["libraries"])
            self._same[backend] = d is not None and \
                driver_key(backend, self.envs[backend], d["libraries"]) == d["key"]
        return self._same[backend]

    def key(self, frame: Frame) -> str:
        """The key of what `frame` draws. Its material's manifest entry on the target
        stands for the passes it joins: every table entry it names (program, states,
        images, techniques) is named by a hash of its content, and the joining is fxc's
        code (in the driver key). So the entry is hashed, not the joined passes: joining
        and hashing them was more than half of a batch that draws nothing."""
        m = frame.material
        mine = {**{k: v for k, v in m.items() if k != "targets"},
                "target": (m.get("targets") or {}).get(frame.target)}
        parts = {"v": KEY_VERSION, "backend": frame.backend, "target": frame.target,
                 "size": frame.size, "source": frame.source, "label": frame.label,
                 "material": mine,
                 "files": _files_of(frame.manifest, m, frame.target, frame.build_dir,
                                    frame.root, self._files)}
        return digest.of_bytes(canonical(parts).encode("utf-8"))

    def earlier_image(self, name: str, frame: Frame) -> list[dict] | None:
        """The render diagnostics (JSON) of `name`'s earlier image where it stands for
        `frame`, else None (draw it). Either way `name` is noted for the state."""
        key, backend = self.key(frame), frame.backend
        self.images[name] = {"key": key, "backend": backend}
        e = self.earlier.images.get(name)
        if e is None or e["key"] != key or e["backend"] != backend \
                or not self._same_driver(backend):
            return None
        try:
            st = os.stat(self.out / f"{name}.png")
        except OSError:
            return None
        if (st.st_size, st.st_mtime_ns) != (e["size"], e["mtime_ns"]):
            return None  # replaced or edited since: drawn again
        self.images[name] = dict(e)
        self.reused += 1
        return list(e["diagnostics"])

    def rendered(self, name: str, diagnostics: list[dict]) -> None:
        """`name` was drawn now and its PNG written, the render saying `diagnostics`."""
        entry = self.images[name]
        try:
            st = os.stat(self.out / f"{name}.png")
        except OSError:
            return
        entry.update(size=st.st_size, mtime_ns=st.st_mtime_ns, diagnostics=diagnostics)

    def worker_libraries(self, backend: str, libraries: Iterable[str]) -> None:
        """What `backend`'s workers had mapped in this batch: with those of the last batch
        that still exist, what its images are keyed on from now (a library only a
        textured frame loads stays listed through a batch that drew none)."""
        kept = [p for p in self.libraries.get(backend, ()) if os.path.exists(p)]
        self.libraries[backend] = sorted({*kept, *libraries})

    def state(self) -> bytes:
        """The state this batch leaves: per backend the libraries and the driver key they
        make now, and the images it wrote or kept, all of a backend's keyed on its driver
        (an image kept was drawn by the libraries of the last batch, all still as they
        were, and a list with more in it only asks more of the next batch)."""
        drivers = {b: {"libraries": libs, "key": driver_key(b, self.envs[b], libs)}
                   for b, libs in sorted(self.libraries.items())}
        images = {name: e for name, e in sorted(self.images.items())
                  if "size" in e and e["backend"] in drivers}
        return (canonical({"version": STATE_VERSION, "drivers": drivers, "images": images})
                + "\n").encode("utf-8")
