"""Resolved materials → shader files, SPIR-V and `manifest.json` in an output directory.

The output is a build artefact other tools cache and diff, so it is deterministic: shader
files are named by a hash of their text (materials with the same features share one
file), JSON keys are sorted, paths are relative to the output directory, nothing records a
time or an absolute path, and every file is written atomically (a temporary file in the
same directory, then `os.replace`), so a reader never sees half a file and an interrupted
run leaves the previous output intact. Errors never stop the batch: a material that fails
becomes diagnostics and the others still compile.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from . import __version__, cache, glslang
from .atomic import link_atomic, remove_stale, write_atomic
from .diagnostics import make, not_written
from .generate import MaterialBinding, ProgramVariant, generate_parts
from .manifest import TABLES, ProgramTable, canonical_json, program_files
from .manifest_stream import EncodedTables, ManifestStream
from .model import PROGRAMMABLE_PROFILES, Diagnostic, ResolvedDocument, ResolvedMaterial
from .passes import build_stage, cross_check, stage_path
from .targets import Target, load_target

Item = tuple[str, str, list[ResolvedMaterial], list[Diagnostic]]


def item_of(doc: ResolvedDocument) -> Item:
    """A resolved document as `compile_materials` takes it: (source as displayed, COLLADA
    version, materials, diagnostics so far). One place for the five callers that made it."""
    return doc.source, doc.collada_version, list(doc.materials), list(doc.diagnostics)


def manifest_bytes(manifest: dict) -> bytes:
    """Sorted keys and no indentation: a tenth of the pretty form's bytes and encode time
    at a library's scale, still deterministic (`python3 -m json.tool` shows it indented)."""
    return (canonical_json(manifest) + "\n").encode()


class _Writer:
    """Writes each distinct shader once per run and checks it with the tools once.

    With one output folder, a file is written when it is first made. With a folder per
    document (`fxc build`), the files are kept (`blobs`) and each document's are placed in
    its folder when it is done (`place`): written once, hard-linked into the others."""

    def __init__(self, outdir: Path | None, per_document: bool = False) -> None:
        self.outdir = outdir  # None: check only (`fxc lint`), nothing is written
        self.done: dict[str, tuple[dict, list[Diagnostic]]] = {}
        self.reported: set[tuple[str, str]] = set()
        self.blobs: dict[str, bytes] | None = {} if per_document else None
        self.placed: dict[str, str] = {}  # a file's first copy in this run

    def _write(self, rel: str, data: bytes, diags: list[Diagnostic]) -> None:
        if self.blobs is not None:
            self.blobs[rel] = data
        if self.outdir is None:
            return
        path = self.outdir / rel
        try:
            write_atomic(path, data)
        except OSError as exc:
            diags.append(not_written(path, exc))

    def place(self, folder: Path, rels: Iterable[str], diags: list[Diagnostic],
              fresh: bool = False) -> None:
        """Put the files `rels` (made in this run) into a document's `folder` (`fresh`:
        made by this run, empty)."""
        assert self.blobs is not None
        rels = sorted(rels)
        made = {"": fresh}  # the folders made here: their files need no check first
        for sub in dict.fromkeys(rel.rpartition("/")[0] for rel in rels if "/" in rel):
            try:  # made once here, not found missing by the first link into it
                os.mkdir(f"{folder}/{sub}")
                made[sub] = True
            except OSError:
                pass  # there already (a rebuilt tree), or no folder: the writes report it
        for rel in rels:
            first = self.placed.get(rel)
            path = f"{folder}/{rel}"  # text: thousands of links, a Path each cost more
            try:
                if first is not None:  # on disk already: the bytes are not kept
                    link_atomic(first, path)
                elif rel in self.blobs:
                    write_atomic(path, self.blobs[rel],
                                 fresh=made.get(rel.rpartition("/")[0], False))
                    self.placed[rel] = path
                    del self.blobs[rel]  # a build holds each file only until it is written
            except OSError as exc:
                diags.append(not_written(path, exc))


    def stage(self, text: str, stage: str, target: Target, prog: ProgramVariant
              ) -> tuple[dict, list[Diagnostic]]:
        """A generated stage's file entry and the tools' diagnostics, once per text."""
        rel = stage_path(text, stage, target)
        if rel in self.done:
            return self.done[rel]
        file, refl, diags = build_stage(
            text, stage, target, self._write, trusted=True,
            messages=lambda res, path: glslang.message_diagnostics(res, stage, target,
                                                                   file=path))
        assert file is not None  # a trusted text is always written
        if refl is not None:
            diags += cross_check(prog.info, stage, refl, target, rel)
        self.done[rel] = (file.to_json(), diags)
        return self.done[rel]

    def once(self, diags: list[Diagnostic]) -> list[Diagnostic]:
        """Tool-missing errors are reported once per run, not once per shader."""
        out = []
        for d in diags:
            if d.code in ("FXC102", "FXC104"):
                key = (d.code, d.message)
                if key in self.reported:
                    continue
                self.reported.add(key)
                d = Diagnostic(d.severity, d.code, d.message, None, None)
            out.append(d)
        return out


def _own(owners: dict | None, key: tuple, diags: list[Diagnostic], mark: int) -> None:
    """Note that diags[mark:] belong to `key` (a material and target), if asked to."""
    if owners is not None:
        owners.setdefault(key, []).extend(diags[mark:])


def _with_file(diags, source: str) -> list[Diagnostic]:
    return [d if d.file else Diagnostic(d.severity, d.code, d.message, source, d.line, d.path)
            for d in diags]


class _Compilation:
    """One compile run's state, phase by phase: generate every program (and compile the
    hand-written ones), check the distinct texts in parallel, then write each material's
    entry, split into program and values as it goes (`ProgramTable`)."""

    def __init__(self, targets: list[Target], writer: _Writer,
                 owners: dict[tuple[int, int, str | None], list[Diagnostic]] | None) -> None:
        self.targets = targets
        self.writer = writer
        self.owners = owners
        self.programs: dict[tuple[int, int, str],
                            tuple[ProgramVariant, MaterialBinding] | Diagnostic] = {}
        self.by_hand: dict = {}
        self.table = ProgramTable()
        # per variant (by identity, holding it so the id stays its own): its program id
        # and the tools' diagnostics of its stages, found once and shared by its materials
        self.variants: dict[int, tuple[ProgramVariant, str, list[Diagnostic]]] = {}
        self._seen_for: list[Diagnostic] | None = None  # see _seen
        self._seen_set: set[Diagnostic] = set()
        self._seen_n = 0

    def generate_all(self, group: list[Slice]) -> None:
        """Generate (or compile by hand) every material of a group of document slices,
        then check the group's distinct new texts in parallel (glslang.prefetch)."""
        hand_written = []  # profile_GLSL / profile_GLES2: fxc.programmable
        for i, (source, _version, materials, _diags), lo, hi in group:
            for j in range(lo, hi):
                mat = materials[j]
                for t in self.targets:  # each target compiles the technique it picks
                    tm = mat.for_target(t.name)
                    if tm.profile == "COMMON":
                        self.programs[i, j, t.name] = _generate_one(tm, t, source)
                    elif tm.program is not None and tm.profile in PROGRAMMABLE_PROFILES:
                        # programmable.handles, without importing fxc.programmable
                        # (60 ms) for a batch that has no hand-written technique
                        hand_written.append(((i, j, t.name), tm, t))
        self.by_hand = self._hand_written(hand_written, {i: item[0] for i, item, *_ in group})
        distinct = {id(p[0]): p[0] for p in self.programs.values() if isinstance(p, tuple)}
        glslang.prefetch((text, stage, load_target(v.target))
                         for v in distinct.values()
                         for stage, text in (("vertex", v.vertex), ("fragment", v.fragment)))

    def _hand_written(self, jobs: list, sources: dict[int, str]) -> dict:
        """programmable.compile_jobs, all at once (the prefetch runs in parallel); when it
        meets a bug, again one job at a time, so the bug is FXC090 for its material alone."""
        if not jobs:
            return {}
        from . import programmable
        try:
            return programmable.compile_jobs(jobs, self.writer._write)
        except Exception:  # noqa: BLE001 - isolate below
            pass
        out: dict = {}
        for job in jobs:
            key, tm, t = job
            try:
                out.update(programmable.compile_jobs([job], self.writer._write))
            except Exception as exc:  # noqa: BLE001 - per-material isolation
                d = make("error", "FXC090", f"internal error while compiling material "
                         f"{tm.id or tm.effect} for {t.name} ({type(exc).__name__}: {exc}); "
                         "please report it with this input", tm.origin, file=sources[key[0]])
                out[key] = ({"passes": [], "technique": {
                    "profile": tm.profile, "technique": tm.technique,
                    "reason": tm.technique_reason}}, [d])
        return out

    def _own(self, key: tuple, diags: list[Diagnostic], mark: int) -> None:
        _own(self.owners, key, diags, mark)

    def _seen(self, doc_diags: list[Diagnostic]) -> set[Diagnostic]:
        """A document's diagnostics so far as a set, kept up to date as they come (a set
        made anew per material was quadratic in a document of many materials)."""
        if self._seen_for is not doc_diags:
            self._seen_for, self._seen_set, self._seen_n = doc_diags, set(), 0
        self._seen_set.update(doc_diags[self._seen_n:])
        self._seen_n = len(doc_diags)
        return self._seen_set

    def material(self, i: int, j: int, mat: ResolvedMaterial, source: str,
                 doc_diags: list[Diagnostic]) -> dict:
        """The manifest entry of material j of document i (its diagnostics to doc_diags)."""
        entry = {"id": mat.id, "name": mat.name, "effect": mat.effect,
                 "profile": mat.profile, "technique": mat.technique,
                 "shading": mat.shading, "transparent_mode": mat.transparent_mode,
                 "targets": {}}
        mine = [t for t in self.targets
                if (i, j, t.name) in self.programs or (i, j, t.name) in self.by_hand]
        mark = len(doc_diags)
        if not mine and not (mat.variants and mat.profile in PROGRAMMABLE_PROFILES):
            what = (f"profile_{mat.profile} is not generated by fxc's profile_COMMON "
                    "generator" if mat.profile else
                    f"nothing to generate ({mat.technique_reason or 'no effect to compile'})")
            doc_diags.append(make("info", "FXC115", f"material {mat.id or mat.effect}: {what}",
                                  mat.origin, file=source))
            self._own((i, j, None), doc_diags, mark)
            return self.table.add(entry)
        for t in self.targets:
            if t not in mine:  # another target compiles it, this one has no technique
                doc_diags.append(make("warning", "FXC315", f"material {mat.id or mat.effect}"
                                      f": {mat.for_target(t.name).technique_reason}; "
                                      f"nothing compiled for {t.name}", mat.origin,
                                      file=source))
                self._own((i, j, t.name), doc_diags, mark)
                mark = len(doc_diags)
        split: dict = {}  # generated targets, already split into program and values
        for t in mine:
            mark = len(doc_diags)
            if (i, j, t.name) in self.by_hand:
                entry["targets"][t.name], pdiags = self.by_hand[i, j, t.name]
                seen = self._seen(doc_diags)  # a material's own text: reported once
                doc_diags += [d for d in _with_file(pdiags, source) if d not in seen]
            else:
                self._generated(entry, split, mat.for_target(t.name), t,
                                self.programs.pop((i, j, t.name)), source, doc_diags)
            self._own((i, j, t.name), doc_diags, mark)
        out = self.table.add(entry)
        if split:  # in target order, as the hand-written ones
            out["targets"] = {t.name: split.get(t.name) or out["targets"][t.name]
                              for t in mine if t.name in split or t.name in out["targets"]}
        return out

    def _generated(self, entry: dict, split: dict, tm: ResolvedMaterial, t: Target,
                   prog: tuple[ProgramVariant, MaterialBinding] | Diagnostic, source: str,
                   doc_diags: list[Diagnostic]) -> None:
        """A generated material's target entry, already split into program and values:
        `split[t.name]` (the ProgramTable has its program)."""
        if isinstance(prog, Diagnostic):  # generating it met a bug: this material only
            doc_diags.append(prog)
            return
        variant, binding = prog
        doc_diags += _with_file(binding.diagnostics, source)
        pid, tool_diags = self._program(variant, t)
        doc_diags += self.writer.once(tool_diags)
        entry["values"] = binding.values
        split[t.name] = self.table.target(
            {"technique": self.table.chosen(tm.profile, tm.technique, tm.technique_reason)},
            pid, [binding.pass_json()], t.name, binding.values)

    def _program(self, variant: ProgramVariant, t: Target) -> tuple[str, list[Diagnostic]]:
        """The variant's program id (listed in the table once) and its stages' checks."""
        hit = self.variants.get(id(variant))
        if hit is not None and hit[0] is variant:
            return hit[1], hit[2]
        stages, diags = {}, []
        for stage, text in (("vertex", variant.vertex), ("fragment", variant.fragment)):
            stages[stage], sdiags = self.writer.stage(text, stage, t, variant)
            diags += sdiags
        pass_json = {"sid": None, "stages": stages, **variant.interface_json()}
        pid = self.table.program(t.name, [pass_json], seen=False)  # once per variant
        self.variants[id(variant)] = (variant, pid, diags)
        return pid, diags


def _generate_one(tm: ResolvedMaterial, t: Target, source: str
                  ) -> tuple[ProgramVariant, MaterialBinding] | Diagnostic:
    """generate_parts(), a bug in it being FXC090 for this material alone (the batch goes
    on)."""
    try:
        return generate_parts(tm, t)
    except Exception as exc:  # noqa: BLE001 - per-material isolation
        return make("error", "FXC090", f"internal error while generating material "
                    f"{tm.id or tm.effect} for {t.name} ({type(exc).__name__}: {exc}); "
                    "please report it with this input", tm.origin, file=source)


#: Materials generated before they are written and released: a batch holds one group's
#: parts at a time (and the documents the caller still holds), not the whole batch's;
#: large enough that a group's distinct texts still fill every core.
GROUP_MATERIALS = 2000

Slice = tuple[int, Item, int, int]  # document index, item, materials [lo, hi)
#: Among the items: the group so far is compiled before the next item is read (a build
#: worker's end of each share the parent gave it, `fxc.build.workers._Feed`).
GROUP_END = None


def _groups(items: Iterable[Item | None], per_group: int | None = None
            ) -> Iterator[list[Slice]]:
    """Slices of documents, about `per_group` (GROUP_MATERIALS) materials a group, or fewer
    where the items say GROUP_END; a large document is cut into several, a document
    without materials is a slice of its own and counts as one (so a group of empty
    documents is bounded too)."""
    limit = per_group or GROUP_MATERIALS
    group: list[Slice] = []
    size = 0
    i = -1
    for item in items:
        if item is GROUP_END:
            if group:
                yield group
                group, size = [], 0
            continue
        i += 1
        n = len(item[2])
        lo = 0
        while True:
            hi = min(n, lo + limit - size)
            group.append((i, item, lo, hi))
            size += max(hi - lo, 1 if n == 0 else 0)
            if size >= limit:
                yield group
                group, size = [], 0
            if hi >= n:
                break
            lo = hi
    if group:
        yield group


def _start(targets: list[str], writer: _Writer, owners) -> tuple[_Compilation, dict,
                                                                  list[Diagnostic]]:
    all_diags: list[Diagnostic] = glslang.backend_notes()  # FXC106: CLI fallback, once
    resolved: list[Target] = []
    for name in dict.fromkeys(targets):  # a target named twice is one (`--target glsl`
        # twice): each material's program per target is keyed by its name
        try:
            resolved.append(load_target(name))
        except KeyError as exc:
            all_diags.append(make("error", "FXC116", str(exc.args[0])))
    head = {"fxc": {"version": __version__}, "targets": [t.name for t in resolved]}
    return _Compilation(resolved, writer, owners), head, all_diags


def _documents(run: _Compilation, items: Iterable[Item | None],
               opened: Callable[[int, Item], _Document], per_group: int | None = None
               ) -> Iterator[_Document]:
    """Every document compiled, group by group, each yielded when its last slice is done."""
    doc: _Document | None = None
    for group in _groups(items, per_group):
        run.generate_all(group)
        for i, item, lo, hi in group:
            if lo == 0:
                doc = opened(i, item)
            assert doc is not None
            doc.add(run, i, lo, hi)
            if hi == len(item[2]):
                yield doc


def compile_materials(
    items: Iterable[Item], outdir: Path | None, targets: list[str],
    owners: dict[tuple[int, int, str | None], list[Diagnostic]] | None = None,
    *, keep_documents: bool = True,
) -> tuple[dict, list[Diagnostic]]:
    """Compile every profile_COMMON material of every document for every target.

    `items` are (source as displayed, COLLADA version, resolved materials, diagnostics so
    far), read one group of documents at a time (`GROUP_MATERIALS`), so a generator of
    them keeps a large batch in bounded memory. Writes `outdir/shaders/*` and
    `outdir/manifest.json` (streamed, `fxc.manifest_stream`); returns the manifest and all
    diagnostics (the input ones included, in document order). `outdir` None checks
    without writing anything (`fxc lint`); `owners`, when given, receives the diagnostics
    each (document index, material index, target or None) caused, for per-material reports.
    With `keep_documents` False the returned manifest has no `documents` (the file has
    them): what the command line needs, at a fraction of the memory.
    """
    outdir = Path(outdir) if outdir is not None else None
    writer = _Writer(outdir)
    run, head, all_diags = _start(targets, writer, owners)
    stream = _open_stream(outdir, all_diags)
    if stream is None:  # no manifest to name them (OUTDIR a file, say): one FXC117 says so,
        writer.outdir = None  # not one more per shader; the shaders are still checked
    documents: list[dict] = []
    try:
        for doc in _documents(run, items, lambda i, item: _Document(item, stream,
                                                                    keep_documents)):
            entry = doc.end()
            if keep_documents:
                documents.append(entry)
            all_diags += doc.diags
    except BaseException:
        if stream is not None:
            stream.abort()
        raise
    # one shape whether written or not (the Python API returns it)
    manifest = run.table.manifest(head, documents)
    if not keep_documents:
        del manifest["documents"]
    if stream is not None and _finish(
            stream, {k: v for k, v in manifest.items() if k != "documents"}, all_diags):
        prune_shaders(outdir, program_files(manifest["programs"]))
    all_diags += cache.unwritable_notes()  # about the run (FXC107), not in its manifest
    return manifest, all_diags


@dataclass(frozen=True)
class DocumentOutput:
    """What `compile_each` wrote for one document (what `fxc build` records of it)."""

    index: int
    folder: Path
    programs: tuple[str, ...]  # the ids its materials name
    outputs: frozenset[str]  # its shader files, relative to `folder`
    diagnostics: tuple[Diagnostic, ...]  # its own (the run's notes are returned instead)
    new_folder: bool = False  # `folder` was made by this run: no earlier files in it


def compile_each(items: Iterable[Item | None], folder_of: Callable[[int, str], Path],
                 targets: list[str], on_document: Callable[[DocumentOutput], None],
                 per_group: int | None = None) -> list[Diagnostic]:
    """Compile each document into a folder of its own, `folder_of(index, source)`: exactly
    the files `compile_materials([item], folder, ...)` writes for it alone, in one run for
    all of them (each distinct text generated, compiled and checked once, written once
    and hard-linked into the other folders that need it). `on_document` is called as each
    is done; returns the diagnostics about the run rather than a document (FXC106...).
    `per_group`: materials read before they are generated (default GROUP_MATERIALS);
    `items` may say GROUP_END where a group ends sooner (a build worker's, after each share
    of documents, so that it asks for documents only as it needs them)."""
    writer = _Writer(None, per_document=True)
    run, head, notes = _start(targets, writer, None)
    run_errors = [d for d in notes if d.severity == "error"]  # FXC116: each document's too
    # a program many documents name is encoded once, by the table that gave its id
    encoded = EncodedTables(run.table.texts)

    def opened(i: int, item: Item) -> _Document:
        writer.reported.clear()  # tool-missing errors once per document, as alone
        return _Document.in_folder(item, folder_of(i, item[0]))

    for doc in _documents(run, items, opened, per_group):
        # the document's subset of every table: what its materials name, as alone
        manifest = run.table.manifest(head, [], only=doc.named)
        programs = manifest["programs"]
        outputs = program_files(programs)
        if doc.stream is not None:  # else its FXC117 says none was written (see above)
            writer.place(doc.folder, outputs, doc.diags, fresh=doc.new_folder)
        doc.end()
        if doc.stream is not None:
            _finish(doc.stream, manifest, doc.diags, skip=("documents",), encoded=encoded)
        on_document(DocumentOutput(doc.index, doc.folder, tuple(programs), frozenset(outputs),
                                   tuple(run_errors + doc.diags), doc.new_folder))
    return notes + cache.unwritable_notes()


def _finish(stream: ManifestStream, manifest: dict, diags: list[Diagnostic],
            skip: tuple[str, ...] = (), encoded: EncodedTables | None = None) -> bool:
    """Whether the manifest was written (else its FXC117 is in `diags`)."""
    try:
        stream.finish({k: v for k, v in manifest.items() if k not in skip}, encoded)
    except OSError as exc:
        stream.abort()
        diags.append(not_written(stream.path, exc, "the manifest"))  # see fxc.cli.cmd_compile
        return False
    return True


def prune_shaders(folder: Path, keep: set[str]) -> None:
    """Remove the shader files in `folder/shaders/` that its manifest, just written, does
    not name (`keep`: `shaders/<name>`, as the manifest names them), an earlier run's:
    `fxc compile a.dae -o out` and then `fxc compile b.dae -o out` left a.dae's shaders
    beside b.dae's manifest, and a package made of `out/` shipped them. Hidden files
    (a temporary being written) stay. (os.scandir: a file's kind comes with its name.)"""
    try:
        entries = list(os.scandir(folder / "shaders"))
    except OSError:  # none, or not a folder
        return
    for f in entries:
        if f.is_file() and f"shaders/{f.name}" not in keep and not f.name.startswith("."):
            try:
                os.unlink(f.path)
            except OSError:
                pass


def _made(folder: Path) -> bool:
    """Make a document's `folder` when it is not there; whether this call made it (then
    nothing an earlier run wrote is in it, and its files need no check before they are
    written: `fxc.atomic.write_atomic`'s `fresh`). Else the manifest's writer makes it, or
    says why it cannot."""
    try:  # the mkdir is the test: one system call where the folder's parent exists
        os.mkdir(folder)
        return True
    except FileNotFoundError:  # its parent is new too (a first build of a deep tree)
        pass
    except OSError:  # there already (an earlier build's), or cannot be: as an old folder
        return False
    try:
        os.makedirs(os.path.dirname(folder), exist_ok=True)
        os.mkdir(folder)
    except OSError:  # made by another build just now, or cannot be: as an old folder
        return False
    return True


def _open_stream(outdir: Path | None, diags: list[Diagnostic], new: bool = False
                 ) -> ManifestStream | None:
    """`new`: this run made the folder (nothing a killed run left in it to remove)."""
    if outdir is None:  # check only (`fxc lint`, the API without an output folder)
        return None
    for folder in () if new else (outdir, outdir / "shaders"):  # what a killed run left
        remove_stale(folder)
    try:
        return ManifestStream(outdir / "manifest.json", fresh=new)
    except OSError as exc:  # its shaders are not written either: they would name nothing
        diags.append(not_written(outdir / "manifest.json", exc, "the manifest or its shaders"))
        return None


class _Document:
    """One document's manifest entry as its slices come, each material streamed out."""

    def __init__(self, item: Item, stream: ManifestStream | None, keep: bool) -> None:
        self.source, self.version, self.materials, diags = item
        self.diags = list(diags)
        self.stream = stream
        self.entries: list[dict] | None = [] if keep else None
        self.index = -1
        self.folder: Path | None = None  # where a document of its own goes (`in_folder`)
        self.new_folder = False  # `folder` was not there before this run
        # the ids its materials name, per table (`fxc.manifest.referenced`)
        self.named: dict[str, set[str]] = {name: set() for name in TABLES}

    @classmethod
    def in_folder(cls, item: Item, folder: Path) -> _Document:
        """A document whose manifest is a stream of its own into `folder` (`compile_each`);
        a problem opening it is the document's first diagnostic after the reader's."""
        doc = cls(item, None, False)
        doc.folder = folder
        doc.new_folder = _made(folder)  # a first build: thousands of new ones
        doc.stream = _open_stream(folder, doc.diags, new=doc.new_folder)
        return doc

    def add(self, run: _Compilation, i: int, lo: int, hi: int) -> None:
        self.index = i
        for j in range(lo, hi):
            entry = run.material(i, j, self.materials[j], self.source, self.diags)
            if self.folder is not None:  # a manifest of its own: the tables' subset it names
                run.table.referenced(entry, self.named)
            if self.stream is not None:
                self.stream.material(entry)
            if self.entries is not None:
                self.entries.append(entry)

    def end(self) -> dict:
        diag_json = [d.to_json() for d in self.diags]
        if self.stream is not None:
            self.stream.end_document(self.source, self.version, diag_json)
        return {"source": self.source, "collada_version": self.version,
                "materials": self.entries or [], "diagnostics": diag_json}
