"""`fxc preview`: every material of some documents on the preview sphere, per backend.

The renderer consumes the compile output: the documents are resolved and compiled
(`fxc.compile.compile_materials`, into a temporary build directory) for the targets the
backends draw, and each backend renders the manifest's passes with the manifest's values
(`fxc.render`). Nothing here generates a shader. What a preview shows, and its colour,
orientation and depth conventions, are in `fxc.render.scene` and docs/preview.md.

Two entry points, one per CLI form:

- `preview_documents(paths, root, backends, size, out_dir)`: a PNG per (document,
  material, backend) and `out_dir/index.json`, in document and material order (the order
  of `fxc inspect`).
- `preview_single(path, material_id, backend, size, out_png)`: one material, or a labelled
  contact sheet of all of a document's materials.

Errors never stop the batch (a material that does not render has `image` null and says why
in its diagnostics), and every file is written atomically.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import re
import tempfile
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .compile import compile_materials, item_of, write_atomic
from .diagnostics import make, replayed
from .document import Loader
from .glslang_warm import cpus
from .manifest import material_passes
from .model import PROGRAMMABLE_PROFILES, Diagnostic, ResolvedDocument, ResolvedMaterial
from .pipeline import resolve_file, resolve_files
from .preview_reuse import STATE, Frame, Reuse
from .render.engine import RenderJob
from .render.worker import BACKENDS, TARGET_OF, BackendPool, BackendProcess, environment

if TYPE_CHECKING:
    from .build.build_depfile import BuildDepfile

DEFAULT_SIZE = 256
#: The tile sizes a preview takes (`--size`, `render_preview(size=)`): below 8 a sphere is
#: no picture (0 divided by zero in every material's camera, as an FXC211 each), above
#: 4096 one tile is 64 MB of pixels before anything is drawn.
SIZES = range(8, 4097)
LABEL_HEIGHT = 18
SHEET_BACKGROUND = (32, 32, 32)
LABEL_COLOR = (235, 235, 235)
MISSING_TILE = (64, 64, 64)


@dataclass(frozen=True, eq=False)
class Rendered:
    """One (document, material, backend) preview."""

    source: str
    material: str | None  # the material id; None for an effect no material uses
    effect: str | None
    index: int  # the material's place in its document
    backend: str
    image: np.ndarray | None  # RGBA uint8, row 0 = top; None when nothing was rendered
    diagnostics: tuple[Diagnostic, ...]  # what rendering it said (FXC2xx)
    #: what reading and compiling its document said about it for the backend's target
    #: (`_Owners.of`), included files' diagnostics too; the run reports these already,
    #: they are repeated in its index entry
    compiled: tuple[Diagnostic, ...] = ()
    #: its file's name without `.png` (`stable_name`, `-2`... for an id met twice), given
    #: to every preview that had something to draw
    name: str | None = None
    #: not drawn: the image a batch into the same folder drew from the same job stands
    #: for it (`fxc.preview_reuse`); `image` is None, `diagnostics` that render's
    reused: bool = False

    @property
    def label(self) -> str:
        return self.material if self.material is not None else f"(effect {self.effect})"


def size_problem(size: object) -> str | None:
    """Why `size` is no tile size (a message naming `size`), or None where it is one."""
    if isinstance(size, int) and not isinstance(size, bool) and size in SIZES:
        return None
    return f"size must be a whole number between {SIZES.start} and {SIZES.stop - 1}, not {size!r}"


def render_documents(docs: list[ResolvedDocument], root: Path, backends: Sequence[str],
                     size: int, *, env: dict[str, str] | None = None
                     ) -> tuple[list[Rendered], list[Diagnostic]]:
    """Compile and render every material of `docs` on every backend, in document order.

    Returns the previews and every diagnostic (resolution, compilation, rendering). `env`
    is the environment of the backend workers (default: this process's).
    """
    return render_items(map(item_of, docs), root, backends, size, env=env)


def render_items(items, root: Path, backends: Sequence[str], size: int, *,
                 env: dict[str, str] | None = None, workers: int = 1
                 ) -> tuple[list[Rendered], list[Diagnostic]]:
    """`render_documents` for compile items (source, version, materials, diagnostics)."""
    diags: list[Diagnostic] = []
    return list(rendered_items(items, root, backends, size, diags, env=env,
                               workers=workers)), diags


#: Documents a batch compiles and renders at a time: its memory does not grow with the
#: batch (every document resolved and one manifest of them all were held before the first
#: frame). The previews, the index and each preview's diagnostics are the same for any
#: size; in the run's diagnostics, a chunk's compile comes before its frames.
CHUNK_DOCUMENTS = 256


def known_backends(backends: Sequence[str], diags: list[Diagnostic]) -> list[str]:
    """`backends` once each, in order; FXC222 for a name that is none."""
    wanted = []
    for b in backends:
        if b not in BACKENDS:
            diags.append(make("error", "FXC222", f"unknown render backend {b!r} (known: "
                              f"{', '.join(BACKENDS)})"))
        elif b not in wanted:
            wanted.append(b)
    return wanted


def rendered_items(items, root: Path, backends: Sequence[str], size: int,
                   diags: list[Diagnostic], *, env: dict[str, str] | None = None,
                   reuse: Reuse | None = None, workers: int = 1) -> Iterator[Rendered]:
    """Each preview of `render_items` as it is rendered, its diagnostics and the run's
    added to `diags` as they come (the backends' last words when the last one is taken).
    `items` are taken `CHUNK_DOCUMENTS` at a time (a generator of them is read as the
    batch goes). A batch writes each image as it comes and lets it go: held until the
    end, the images of 10,000 materials on four backends at 256 px took 10 GB. `reuse`:
    asked before each frame whether an earlier image stands for it (then not drawn), and
    told the libraries each backend's workers had mapped. `workers`: the most processes
    a backend draws in at once (`BackendPool`); the previews are the same for any."""
    wanted = known_backends(backends, diags)
    targets = sorted({TARGET_OF[b] for b in wanted})
    names = _Names()
    run_notes: set[Diagnostic] = set()  # about the run (FXC106...): once, not once a chunk
    with tempfile.TemporaryDirectory(prefix="fxc-preview-") as build:
        pools = {b: BackendPool(b, env, workers) for b in wanted}
        try:
            for chunk in _chunks(items, CHUNK_DOCUMENTS):
                owners: dict[tuple[int, int, str | None], list[Diagnostic]] = {}
                manifest, cdiags = compile_materials(chunk, Path(build), targets, owners)
                for d in cdiags:
                    if d.file is None:
                        if d in run_notes:
                            continue
                        run_notes.add(d)
                    diags.append(d)
                frames = _Frames(manifest, _Owners(chunk, owners), build, Path(root), size,
                                 names, reuse)
                for r in frames.rendered(pools):
                    diags += r.diagnostics
                    yield r
        finally:
            for b, pool in pools.items():
                diags += pool.close()
                if reuse is not None and pool.started:
                    reuse.worker_libraries(b, pool.libraries)


def _chunks(items, n: int) -> Iterator[list]:
    chunk: list = []
    for item in items:
        chunk.append(item)
        if len(chunk) >= n:
            yield chunk
            chunk = []
    if chunk:
        yield chunk


class _Owners:
    """Which of a document's diagnostics concern one of its materials on one target.

    Compile's own (`compile_materials(owners=...)`, per document, material and target or
    None) and, of those found while the document was read, the ones at another file than
    the document itself (an `#include`d or `<include>`d shader file: nothing else names
    the document): given to the materials whose shader sources were read from that file,
    to every material of the document when none was. (The reader's diagnostics at the
    document's own lines name it already and stay out of the entries, as before.)

    Compile reports a diagnostic about an effect's own text once per document, under the
    first material and target that met it; a program that did not compile and has no
    error of its own gets those (`errors`): its other targets', else those of the
    document's other materials of the same effect.
    """

    def __init__(self, items: list, owners: dict[tuple[int, int, str | None],
                                                 list[Diagnostic]]) -> None:
        self.items = items
        self.owned: dict[tuple[int, int], dict[str | None, list[Diagnostic]]] = {}
        for (i, j, target), diags in owners.items():
            self.owned.setdefault((i, j), {}).setdefault(target, []).extend(diags)
        self._read: dict[int, tuple[list[Diagnostic], set[str]]] = {}
        self._effects: dict[int, dict[str, list[int]]] = {}

    def _read_diags(self, i: int) -> tuple[list[Diagnostic], set[str]]:
        """Document i's reader diagnostics at other files, and those files no material
        read from; worked out once per document."""
        if i not in self._read:
            source, _version, materials, diags = self.items[i]
            other = [d for d in diags if d.file and d.file != source]
            read = set().union(*(_files_read(m) for m in materials)) if other else set()
            self._read[i] = (other, {d.file for d in other if d.file not in read})
        return self._read[i]

    def of(self, i: int, j: int, target: str, failed: bool) -> tuple[Diagnostic, ...]:
        """Material j of document i on `target` (`failed`: its program there did not
        compile): the diagnostics its index entry lists, in order, each once."""
        other, unclaimed = self._read_diags(i)
        out: list[Diagnostic] = []
        if other:
            mine = unclaimed | _files_read(self.items[i][2][j], target)
            out += [d for d in other if d.file in mine]
        own = self.compiled(i, j, target)
        out += own
        if failed and not any(d.severity == "error" for d in own):
            out += self.errors(i, j, target)
        return tuple(dict.fromkeys(out))

    def compiled(self, i: int, j: int, target: str) -> list[Diagnostic]:
        """What compile said about material j of document i on `target` (and on none)."""
        own = self.owned.get((i, j), {})
        return [*own.get(None, ()), *own.get(target, ())]

    def errors(self, i: int, j: int, target: str) -> list[Diagnostic]:
        """The errors reported for the effect of material j where compile put them (see
        the class)."""
        if i not in self._effects:
            by_effect: dict[str, list[int]] = {}
            for k, m in enumerate(self.items[i][2]):
                if m.effect is not None:
                    by_effect.setdefault(m.effect, []).append(k)
            self._effects[i] = by_effect
        effect = self.items[i][2][j].effect
        same = [j, *(k for k in self._effects[i].get(effect or "", ()) if k != j)]
        for k in same:
            own = self.owned.get((i, k), {})
            for group in (own.get(target, ()), *(ds for t, ds in own.items()
                                                 if t not in (None, target))):
                errors = [d for d in group if d.severity == "error"]
                if errors:
                    return errors
        return []


def _files_read(mat: ResolvedMaterial, target: str | None = None) -> set[str]:
    """The files a material's hand-written shader text was read from (its document
    excluded only by the caller): `<include>`d files and `#include`d ones. For `target`,
    the program that target compiles; without, those of every target."""
    variants = [mat.for_target(target)] if target else [mat, *mat.variants.values()]
    files: set[str] = set()
    for m in variants:
        prog = m.program
        if prog is None:
            continue
        for block in prog.profile.code:
            if block.path:
                files.add(block.path)
            files.update(piece.start.file for piece in block.pieces if piece.start.file)
        for p in prog.technique.passes:
            for shader in p.shaders:
                for ref in shader.sources:
                    files.update(piece.start.file for piece in ref.pieces
                                 if piece.start.file)
    return files


def _nothing_to_render(mat: dict, target: str, owned: list[Diagnostic],
                       listed: tuple[Diagnostic, ...]) -> str:
    """Why material `mat` (its manifest entry) has nothing to render on `target`:
    `owned` is what compile said about it there, `listed` its index entry's list."""
    if any(d.code == "FXC315" for d in owned):
        return "the effect has no technique for it, see FXC315"
    if target in (mat.get("targets") or {}) or any(d.severity == "error" for d in owned):
        codes = list(dict.fromkeys(d.code for d in listed if d.severity == "error"))
        see = f"see the errors above: {', '.join(codes)}" if codes else "see the errors above"
        return f"its program for {target} did not compile; {see}"
    if mat.get("profile") in PROGRAMMABLE_PROFILES:  # per-target choice
        return "the effect has no technique for it, see FXC315"
    if mat.get("profile") != "COMMON":
        return f"profile_{mat.get('profile')} is not compiled by fxc"
    return "the compile step made no program for it"


class _Names:
    """Each preview's file name, in the batch's order: `stable_name`, with `-2`, `-3`...
    for an id met again in one document (document order kept)."""

    def __init__(self) -> None:
        self.taken: set[str] = set()

    def take(self, source: str, material: str | None, effect: str | None, backend: str
             ) -> str:
        base = stable_name(source, material, effect, backend)
        name, n = base, 2
        while name in self.taken:
            name, n = f"{base}-{n}", n + 1
        self.taken.add(name)
        return name


@dataclass
class _Frames:
    """One chunk's compile output drawn. Each material's frames go to a free worker of
    every backend at once (the workers draw side by side), and the materials after it
    are sent while those are drawn, as long as every backend they need has a free
    worker (`BackendPool`); the frames are taken back in the batch's order."""

    manifest: dict
    owners: _Owners
    build: str
    root: Path
    size: int
    names: _Names
    reuse: Reuse | None

    def rendered(self, pools: dict[str, BackendPool]) -> Iterator[Rendered]:
        planned = [(i, index, doc["source"], mat, self._planned(doc["source"], mat, pools))
                   for i, doc in enumerate(self.manifest["documents"])
                   for index, mat in enumerate(doc["materials"])]
        for b, pool in pools.items():  # as many workers as the frames to draw are worth
            pool.expect(sum(jobs[b] is not None and jobs[b].drawn for *_, jobs in planned))
        sent: deque[tuple[int, int, str, dict, dict[str, _Sent | None]]] = deque()
        for i, index, source, mat, jobs in planned:
            drawn = [b for b, job in jobs.items() if job is not None and job.drawn]
            while sent and not all(pools[b].ready() for b in drawn):
                yield from self._taken(*sent.popleft())  # the oldest: a worker freed
            for b in drawn:
                job = self._job(mat, b, source)
                jobs[b] = replace(jobs[b], job=job, worker=pools[b].submit(job))
            sent.append((i, index, source, mat, jobs))
        while sent:
            yield from self._taken(*sent.popleft())

    def _planned(self, source: str, mat: dict, pools: dict[str, BackendPool]
                 ) -> dict[str, _Sent | None]:
        """Per backend: None (nothing to draw), else its name and, where an earlier image
        stands for it, that render's diagnostics (then it is not drawn). No pass is
        joined here: a chunk is planned whole before its frames are sent."""
        jobs: dict[str, _Sent | None] = {}
        for b in pools:
            target = TARGET_OF[b]
            if not _has_passes(self.manifest, mat, target):
                jobs[b] = None
                continue
            name = self.names.take(source, mat.get("id"), mat.get("effect"), b)
            earlier = None if self.reuse is None else self.reuse.earlier_image(
                name, Frame(self.manifest, mat, target, b, source, _label(mat), self.size,
                            self.build, str(self.root)))
            jobs[b] = _Sent(name, earlier)
        return jobs

    def _job(self, mat: dict, backend: str, source: str) -> RenderJob:
        """What a worker is sent: the material's passes joined, for a frame to draw."""
        target = TARGET_OF[backend]
        return RenderJob(tuple(material_passes(self.manifest, mat, target)), target,
                         self.build, str(self.root), self.size, self.size, source,
                         _label(mat))

    def _taken(self, i: int, index: int, source: str, mat: dict,
               jobs: dict[str, _Sent | None]) -> Iterator[Rendered]:
        for b, sent in jobs.items():
            target = TARGET_OF[b]
            failed = sent is None and target in (mat.get("targets") or {})
            compiled = self.owners.of(i, index, target, failed)
            made = partial(Rendered, source, mat.get("id"), mat.get("effect"), index, b)
            if sent is None:
                why = _nothing_to_render(mat, target, self.owners.compiled(i, index, target),
                                         compiled)
                d = make("warning", "FXC213", f"{b}: material {_label(mat)}: nothing to "
                         f"render for target {target} ({why})", file=source)
                yield made(None, (d,), compiled)
            elif sent.earlier is not None:
                yield made(None, tuple(replayed(d) for d in sent.earlier), compiled,
                           sent.name, True)
            else:
                image, rdiags = sent.worker.result(sent.job)
                yield made(image, tuple(rdiags), compiled, sent.name)


@dataclass(frozen=True)
class _Sent:
    """A preview with something to draw: its file name; `earlier`: the render diagnostics
    (JSON) of the earlier image that stands for it, else None, and once sent, `worker`
    is drawing `job`."""

    name: str
    earlier: list[dict] | None
    job: RenderJob | None = None
    worker: BackendProcess | None = None

    @property
    def drawn(self) -> bool:
        return self.earlier is None


def _has_passes(manifest: dict, mat: dict, target: str) -> bool:
    """Whether `material_passes` would give the material any pass on `target`, without
    joining them."""
    program = ((mat.get("targets") or {}).get(target) or {}).get("program")
    return program is not None and bool(manifest["programs"][program]["passes"])


def _label(mat: dict) -> str:
    return mat.get("id") or f"effect {mat.get('effect')}"


# --------------------------------------------------------------------------- files


def png_bytes(image: np.ndarray) -> bytes:
    """A deterministic RGB PNG of an RGBA (or RGB) image, row 0 = top."""
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image[..., :3])).save(buf, format="PNG")
    return buf.getvalue()


def _safe(text: str) -> str:
    s = re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("._") or "x"
    return s[:60]


def stable_name(source: str, material: str | None, effect: str | None, backend: str) -> str:
    """`<document stem>-<hash of its path>.<material>.<backend>`: readable and unique.

    The hash tells apart documents with the same name in different folders (the
    conformance suite has many); a material id that sanitising changed gets a hash too, so
    that `a b` and `a_b` stay apart.
    """
    stem = _safe(Path(source).stem)
    doc = hashlib.sha1(source.encode("utf-8")).hexdigest()[:8]
    key = material if material is not None else f"effect-{effect}"
    name = _safe(key)
    if name != key:
        name += "-" + hashlib.sha1(key.encode("utf-8")).hexdigest()[:6]
    return f"{stem}-{doc}.{name}.{backend}"


def _unwritable(out: Path) -> Diagnostic | None:
    """FXC220 where `out` cannot be made or nothing can be written in it (a file stands
    there, a read-only mount), else None: `--out-dir /dev/null` rendered all its
    materials and then said so once per image and for the index."""
    from .atomic import writable_folder

    try:
        writable_folder(out)
    except OSError as exc:
        return make("error", "FXC220", f"could not write into {out}: "
                    f"{exc.strerror or exc}; nothing was rendered", file=str(out))
    return None


def _build_outdir(out: Path) -> Diagnostic | None:
    """FXC220 where `out` is an `fxc build` OUTDIR (its lock file is there): the batch's
    index.json would replace the build's, which everything reading that OUTDIR goes by."""
    from .build.outdir_lock import LOCK

    if not (out / LOCK).exists():
        return None
    return make("error", "FXC220", f"{out} is an fxc build's OUTDIR: this batch's index.json "
                "would replace the build's; nothing was rendered: give the previews a folder "
                "of their own", file=str(out))


def _write(path: Path, data: bytes, diags: list[Diagnostic]) -> bool:
    try:
        write_atomic(path, data)
        return True
    except OSError as exc:
        diags.append(make("error", "FXC220", f"could not write {path}: {exc.strerror or exc}",
                          file=str(path)))
        return False


@dataclass(frozen=True)
class Batch:
    """What a preview batch into a folder did (`preview_batch`)."""

    index: list[dict]  # index.json's entries
    diagnostics: list[Diagnostic]  # resolution, compilation and rendering, each once
    drawn: int  # images rendered now
    reused: int  # earlier images that stood for this batch's (`fxc.preview_reuse`)


def preview_documents(paths: Sequence[Path | str], root: Path | str,
                      backends: Sequence[str] = BACKENDS, size: int = DEFAULT_SIZE,
                      out_dir: Path | str = "preview", *, env: dict[str, str] | None = None,
                      reuse: bool = True, workers: int | None = None
                      ) -> tuple[list[dict], list[Diagnostic]]:
    """`preview_batch`'s index entries and diagnostics."""
    batch = preview_batch(paths, root, backends, size, out_dir, env=env, reuse=reuse,
                          workers=workers)
    return batch.index, batch.diagnostics


def preview_batch(paths: Sequence[Path | str], root: Path | str,
                  backends: Sequence[str] = BACKENDS, size: int = DEFAULT_SIZE,
                  out_dir: Path | str = "preview", *, env: dict[str, str] | None = None,
                  reuse: bool = True, workers: int | None = None,
                  progress: Callable[[Rendered], None] | None = None,
                  depfile: BuildDepfile | None = None) -> Batch:
    """Preview every material of `paths` on every backend into `out_dir`.

    Writes `out_dir/<stable_name>.png` per (document, material, backend) that rendered
    and `out_dir/index.json`: a list, in document and material order and then `backends`
    order, of `{"source", "material", "backend", "image", "diagnostics"}` with `image` the
    PNG's path relative to `out_dir` (null when nothing was rendered) and `diagnostics`
    (JSON) what compiling its document said about that material on the backend's target
    (those at the document's included files too, `_Owners`), then that preview's render
    diagnostics. An image the last batch into `out_dir` drew from the same job, by the same
    driver, is left as it is and not drawn again (`fxc.preview_reuse`; `reuse=False`:
    every image is drawn); the index and the diagnostics are the same either way.
    `workers`: the most processes each backend draws in at once (default: one per CPU,
    started only as frames find the others busy); the images are the same for any.
    `progress` is told each preview when its file is written (or stood). `depfile`: also
    a Make/Ninja depfile there, `out_dir`/index.json depending on every file the
    documents read (their includes and images too) and on the folders the inputs' walk
    listed, as `fxc build --depfile` writes; the index is touched after it.
    """
    out = Path(out_dir)
    refused = _build_outdir(out) or _unwritable(out)
    if refused is not None:  # before any frame: every image and the index would fail
        return Batch([], [refused], 0, 0)
    earlier = _earlier_images(out)  # before this run's index replaces the last one's
    diags: list[Diagnostic] = []
    wanted = known_backends(backends, [])  # rendered_items reports the unknown ones
    keeper = Reuse(out, {b: environment(b, env) for b in wanted}, enabled=reuse)
    where = Path(root).resolve()
    loader = Loader(where)  # what it found is what `depfile` lists
    items = _items([Path(p) for p in paths], loader)
    unwritten: list[Diagnostic] = []  # after the run's own, as when they were written last
    index: list[dict] = []
    drawn = 0
    for r in rendered_items(items, where, backends, size, diags, env=env,
                            reuse=keeper, workers=workers or cpus()):
        rel = None
        if r.reused:
            rel = f"{r.name}.png"
        elif r.image is not None:
            drawn += 1
            if _write(out / f"{r.name}.png", png_bytes(r.image), unwritten):
                rel = f"{r.name}.png"
                keeper.rendered(r.name, [d.to_json() for d in r.diagnostics])
        shown = dict.fromkeys((*r.compiled, *r.diagnostics))
        index.append({"source": r.source, "material": r.material, "backend": r.backend,
                      "image": rel, "diagnostics": [d.to_json() for d in shown]})
        if progress is not None:
            progress(r)
    diags += unwritten
    text = json.dumps(index, indent=2, ensure_ascii=False) + "\n"
    if _write(out / "index.json", text.encode("utf-8"), diags):
        _remove_images(out, earlier - {e["image"] for e in index})
        _write(out / STATE, keeper.state(), diags)
        if depfile is not None:
            diags += _write_depfile(depfile, out / "index.json", loader)
    return Batch(index, diags, drawn, keeper.reused)


def _write_depfile(asked: BuildDepfile, index: Path, loader: Loader) -> list[Diagnostic]:
    """The batch's depfile (`preview_batch`), then the index touched: fxc leaves an index
    whose bytes did not change alone, and an engine comparing mtimes would take it for
    older than the image just edited and run the batch every time."""
    from . import depfile

    try:
        depfile.write_checked(asked.path, depfile.as_run(index),
                              [*depfile.existing(loader.found), *asked.folders])
    except (depfile.DepfileError, OSError) as exc:
        return [depfile.problem(str(asked.path), exc)]
    depfile.touch(index)
    return []


def _earlier_images(out: Path) -> set[str]:
    """The images the last batch into `out` wrote, as its index names them: those this
    one does not write again are removed once its own index is written. A material
    deleted from its document, or one that no longer renders (its `image` null), left
    its last picture there, which a folder viewer or a published page of previews still
    showed. Only names an index of fxc's could hold (`<stable_name>.png`, no folder): the
    folder may hold a person's files, and an index is not proof it is fxc's."""
    try:
        earlier = json.loads((out / "index.json").read_bytes())
    except (OSError, ValueError):
        return set()
    if not isinstance(earlier, list):
        return set()
    return {name for e in earlier if isinstance(e, dict)
            and isinstance(name := e.get("image"), str) and _IMAGE_NAME.fullmatch(name)}


#: What `stable_name` and the batch make, `.png` added (`-2`... for an id met twice).
_IMAGE_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]*\.png")


def _remove_images(out: Path, names: set[str]) -> None:
    for name in names:
        try:
            (out / name).unlink()
        except OSError:  # gone already, or not ours to remove: left
            pass


def _items(paths: list[Path], loader: Loader) -> Iterator[tuple]:
    """Each input resolved as the batch reaches it (`rendered_items`' chunks), as compile
    items."""
    for path in paths:
        d = resolve_file(loader, path)
        yield item_of(d)


def preview_single(path: Path | str, material_id: str | None, backend: str = "gl",
                   size: int = DEFAULT_SIZE, out_png: Path | str = "preview.png", *,
                   root: Path | str | None = None, env: dict[str, str] | None = None
                   ) -> list[Diagnostic]:
    """One material of `path` (by id) into `out_png`, or with `material_id` None a contact
    sheet of all its materials (tiles of `size`, the material id under each).

    `root` is the asset root (default: the document's folder). Returns all diagnostics; an
    unknown material id is an FXC221 error and writes nothing.
    """
    if backend not in BACKENDS:
        return [make("error", "FXC222", f"unknown render backend {backend!r} (known: "
                     f"{', '.join(BACKENDS)})")]
    path = Path(path)
    asset_root = Path(root).resolve() if root is not None else path.resolve().parent
    docs = resolve_files([path], asset_root)
    diags: list[Diagnostic] = []
    if material_id is not None:
        ids = [m.id for d in docs for m in d.materials]
        if material_id not in ids:
            known = ", ".join(i for i in ids if i) or "none"
            return list(docs[0].diagnostics) + [make(
                "error", "FXC221", f"no material {material_id!r} in {docs[0].source} "
                f"(materials: {known})", file=docs[0].source)]
        docs = [ResolvedDocument(d.source, d.collada_version,
                                 tuple(m for m in d.materials if m.id == material_id),
                                 d.effects, d.images, d.diagnostics) for d in docs]
    if material_id is None:
        too_big = _sheet_too_big(docs[0], size)
        if too_big is not None:
            return list(docs[0].diagnostics) + [too_big]
    rendered, rdiags = render_documents(docs, asset_root, [backend], size, env=env)
    diags += rdiags
    if material_id is not None:
        image = next((r.image for r in rendered if r.image is not None), None)
        if image is not None:
            _write(Path(out_png), png_bytes(image), diags)
        else:
            diags.append(make("error", "FXC223", f"material {material_id!r} did not render on "
                              f"{backend} (see above); {out_png} not written", file=docs[0].source))
        return diags
    if not any(r.image is not None for r in rendered):
        diags.append(make("error", "FXC223", f"no material of {docs[0].source} rendered on "
                          f"{backend}; {out_png} not written", file=docs[0].source))
        return diags
    sheet = contact_sheet([(r.label, r.image) for r in rendered], size)
    _write(Path(out_png), png_bytes(sheet), diags)
    return diags


def _sheet_too_big(doc: ResolvedDocument, size: int) -> Diagnostic | None:
    """FXC224 when a contact sheet of every material of `doc` would pass `sheet_pixels`
    (found before anything is rendered: the sheet is held whole while it is drawn)."""
    from .limits import current

    width, height = sheet_size(len(doc.materials), size)
    bound = current().sheet_pixels
    if width * height <= bound:
        return None
    return make("error", "FXC224", f"{len(doc.materials)} materials make a contact sheet of "
                f"{width} x {height} pixels, past sheet_pixels={bound} (--limit "
                "sheet_pixels=...); nothing rendered: preview them with --out-dir DIR (an "
                "image each), one with --material ID, or smaller tiles with --size",
                file=doc.source)


def _columns(tiles: int) -> int:
    """A contact sheet's columns: a near-square grid (one place for the sheet's size,
    checked before rendering, and its drawing)."""
    return math.ceil(math.sqrt(max(1, tiles)))


def sheet_size(tiles: int, size: int) -> tuple[int, int]:
    """(width, height) of a contact sheet of `tiles` tiles of `size` pixels."""
    cols = _columns(tiles)
    return cols * size, math.ceil(max(1, tiles) / cols) * (size + LABEL_HEIGHT)


def contact_sheet(tiles: list[tuple[str, np.ndarray | None]], size: int) -> np.ndarray:
    """Tiles in a near-square grid, each labelled underneath; a missing image is grey."""
    cols = _columns(len(tiles))
    cell_h = size + LABEL_HEIGHT
    sheet = Image.new("RGB", sheet_size(len(tiles), size), SHEET_BACKGROUND)
    draw = ImageDraw.Draw(sheet)
    font = _font()
    for i, (label, image) in enumerate(tiles):
        x, y = (i % cols) * size, (i // cols) * cell_h
        if image is not None:
            sheet.paste(Image.fromarray(np.ascontiguousarray(image[..., :3])), (x, y))
        else:
            draw.rectangle([x, y, x + size - 1, y + size - 1], fill=MISSING_TILE)
            _centred(draw, "not rendered", x, y + size // 2 - 6, size, font)
        _centred(draw, _fit(draw, label, size - 4, font), x, y + size + 3, size, font)
    return np.asarray(sheet)


def _font():
    try:
        return ImageFont.load_default(size=12)
    except TypeError:  # Pillow < 10.1: the bitmap font only
        return ImageFont.load_default()


def _width(draw: ImageDraw.ImageDraw, text: str, font) -> float:
    return draw.textlength(text, font=font)


def _fit(draw: ImageDraw.ImageDraw, text: str, width: int, font) -> str:
    if _width(draw, text, font) <= width:
        return text
    while text and _width(draw, text + "…", font) > width:
        text = text[:-1]
    return text + "…"


def _centred(draw: ImageDraw.ImageDraw, text: str, x: int, y: int, width: int, font) -> None:
    w = _width(draw, text, font)
    draw.text((x + max(0, (width - w) / 2), y), text, fill=LABEL_COLOR, font=font)
