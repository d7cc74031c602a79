"""`fxc build`: an incremental build of an asset tree, one output tree per document.

    OUTDIR/index.json                         every document: manifest, status, counts
    OUTDIR/<doc path>/manifest.json           exactly what `fxc compile <doc> -o ...` writes
    OUTDIR/<doc path>/shaders/...             its shader files (named by content hash)
    OUTDIR/<doc path>/manifest.json.d         a depfile: every file the document read
    OUTDIR/<doc path>/.fxc-build.json         the state that makes the next build incremental

Why one self-contained tree per document rather than one shared shader pool: each tree is
byte for byte what `fxc compile` makes for that document alone, so a document's output
can be shipped, diffed or produced by a Ninja/Bazel edge of its own with the same result;
stale files are pruned per document with no pool-wide garbage collection. The stale
documents are compiled in one run (`fxc.compile.compile_each`): each distinct text is
generated, compiled and checked once, written once, and hard-linked into every other
document tree that uses it (a copy where the file system has no links), so a shared
shader costs one inode, and the persistent cache (fxc.cache) keeps it from being
compiled again in later builds.

A document is rebuilt when its state is missing, was made by another fxc (version and
code), glslang, target list or asset root (but a tree whose files are all the same at the
same places below a moved root is taken over, `fxc.build.relocation`), or one of its
dependencies changed: every file the Loader found (the document, external documents,
includes, images) or a path it looked for in vain that now exists. A dependency is
fingerprinted by size + mtime_ns, with an XXH3-128 digest of its bytes as the judge when
those differ: a stat costs microseconds and a hash of a large document milliseconds, and
a `touch` or a checkout that rewrites identical bytes must not rebuild (git-style "racily
clean" files, modified in the same instant the state was written, are always hashed). A
document that is up to date is not read at all; its stored diagnostics are reported
again, so the exit status of a build does not depend on what was built before it.
"""

from __future__ import annotations

import gc
import json
import os
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from .. import __version__, depfile, digest, glslang, glslang_warm, json_text, work_counts
from ..code_id import code_id
from ..diagnostics import make, not_written, replayed
from ..diagnostics import strict as strict_diags
from ..inputs import printable_path, unlistable
from ..model import Diagnostic, ResolvedDocument
from ..real_paths import RealPaths
from . import outdir_lock, trees
from .relocation import TakenOver, at_root

if TYPE_CHECKING:
    from ..compile import DocumentOutput
    from ..document import Loader
    from .build_depfile import BuildDepfile

# fxc.compile and fxc.pipeline (Jinja2, the readers) load when a build runs, not when the
# command line is parsed: `fxc inspect` must not pay for them.

STATE = ".fxc-build.json"
INDEX = glslang_warm.BUILD_INDEX  # "index.json" (the `fxc` command's warm-up checks it too)
STATE_VERSION = 4  # 4: `absolute_paths` (`fxc.build.relocation`); 3: dependencies'
# digests are XXH3-128 (`fxc.digest`), not SHA-256
RACY_NS = 2_000_000_000  # a file changed this close to when its fingerprint was taken
#: Besides the targets', the GLSL whose glslang tables a build makes before it reads: 1.10,
#: a profile_GLSL text's language when it has no #version (`glslang.warm_up`).
WARM_LANGUAGES = glslang_warm.BUILD_LANGUAGES


@dataclass(frozen=True)
class DocumentResult:
    """One document of a build: where its manifest is and what happened to it."""

    source: str  # as the manifest names it (relative to the asset root)
    manifest: str | None  # relative to OUTDIR; None: no tree of its own (FXC093's)
    rebuilt: bool
    materials: int
    programs: tuple[str, ...]  # the ids of its distinct programs (shared ids: same program)
    diagnostics: tuple[Diagnostic, ...]
    # False: this build did not build it, though it is out of date (the file system
    # refused the build's writes: `fxc.build.refusal`); its outputs are an earlier build's
    built: bool = True

    # counted once (the index, the summary and the exit status each ask, per document):
    # kept in the instance's __dict__, which a frozen dataclass allows to cached_property
    @cached_property
    def errors(self) -> int:
        return sum(d.severity == "error" for d in self.diagnostics)

    @cached_property
    def warnings(self) -> int:
        return sum(d.severity == "warning" for d in self.diagnostics)

    @property
    def status(self) -> str:
        return "errors" if self.errors else "warnings" if self.warnings else "ok"


@dataclass(frozen=True)
class BuildResult:
    documents: tuple[DocumentResult, ...]
    compiled: int  # stages glslang compiled (in process or not) in this build
    from_cache: int  # stage results read back from the persistent cache instead
    seconds: float
    notes: tuple[Diagnostic, ...] = ()  # about the run, not a document (FXC106...)

    @property
    def ok(self) -> bool:
        return not any(d.errors for d in self.documents) and \
            not any(n.severity == "error" for n in self.notes)


Progress = Callable[[int, int, DocumentResult], None]
Explain = Callable[[str, str], None]  # a document to build (as the index names it), and why
Finished = Callable[[int, DocumentResult], None]  # a document done: its input place, result


@contextmanager
def without_cycle_collector() -> Iterator[None]:
    """Python's cycle collector off while a build runs: around `fxc build`'s command and
    each worker process's whole life, not inside `build()` (a pipeline calling it through
    the API keeps its GC as it set it), and on again after as it was.

    Why it is safe: a build's objects are freed by reference counting as soon as their
    document is written. Measured: after building the CTS corpus, the 10,000-material
    library or the hostile batch with the collector off, a collection finds the same ~400
    unreachable objects that starting the interpreter leaves, none per document
    (`tests/test_build.py::test_a_build_leaves_no_reference_cycles_per_document` keeps it
    so). Why it pays: the collector's passes went over the objects that live for the whole
    build (its variants and compiled stages, a library's materials), once each at least,
    every 100,000 allocations: 27-43 ms of the CTS build's 1.5-1.7 s with `-j 1`,
    155-190 ms of the 10,000-material library's 4-5 s (timed inside the collector with
    `gc.callbacks`)."""
    was_on = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_on:
            gc.enable()


# --------------------------------------------------------------------------- fingerprints


def fingerprint(path: Path, hashed: str | None = None, st: os.stat_result | None = None
                ) -> dict:
    """What a state records of a dependency: its size and mtime now (`st`: what os.stat
    of it said just now, else asked here), and the digest of its bytes (`fxc.digest`;
    `hashed`: of the bytes the document was made from, when the Loader read it whole;
    else read here)."""
    st = path.stat() if st is None else st
    return {"path": str(path), "size": st.st_size, "mtime_ns": st.st_mtime_ns,
            digest.NAME: hashed or _file_digest(path, st)}


#: The digests of files no document read whole (images), by path and what os.stat said of
#: it: a build of many documents that share an image reads and hashes it once, not once
#: per document. An entry goes stale as soon as the file changes in any way the kernel
#: records (size, mtime, ctime, inode).
_DIGESTS: dict[tuple, str] = {}
_DIGESTS_MAX = 1 << 16


def _file_digest(path: Path, st: os.stat_result) -> str | None:
    """None for a file that cannot be read (no permission): its document's state then
    asks for a retry (`_record`), since making it readable changes neither its size nor
    its mtime. It raised, and the build cost the document (FXC090) or, in the build's own
    process, the batch."""
    key = (str(path), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
    found = _DIGESTS.get(key)
    if found is None:
        try:
            found = digest.of_file(path)
        except OSError:
            return None
        if len(_DIGESTS) >= _DIGESTS_MAX:
            _DIGESTS.clear()
        _DIGESTS[key] = found
    return found


def _unchanged(dep: dict, taken_ns: int) -> bool:
    try:
        st = os.stat(dep["path"])
    except OSError:
        return False
    if (st.st_size == dep["size"] and st.st_mtime_ns == dep["mtime_ns"]
            and st.st_mtime_ns < taken_ns - RACY_NS):
        return True
    try:
        return st.st_size == dep["size"] and digest.of_file(dep["path"]) == dep[digest.NAME]
    except OSError:
        return False


def _config(root: Path, targets: Sequence[str]) -> dict:
    from ..limits import NOT_IN_OUTPUTS, current  # --limit / FXC_LIMITS change what a
    # document yields (but those of NOT_IN_OUTPUTS)

    return {"fxc": code_id(), "glslang": glslang.version(), "targets": list(targets),
            "root": str(root), "limits": current().to_env(skip=NOT_IN_OUTPUTS)}


def _read_state(path: str | Path) -> dict | None:
    """The state at `path`, or None: missing, another fxc's, or not of the shape this fxc
    writes (`_well_formed`: then its document is built again)."""
    try:
        with open(path, "rb") as f:
            state = json.loads(f.read())
    except (OSError, ValueError):
        return None
    return state if _well_formed(state) else None


_NONE = type(None)
#: What `_record` writes, field by field: what every reader of a state may then take as
#: given (`_fresh`, `_from_state`, `_forget_deleted`, a dead worker's `_Pool`).
_STATE_FIELDS = {"config": dict, "taken_ns": int, "deps": list, "missing": list,
                 "retry": bool, "outputs": list, "source": str, "materials": int,
                 "programs": list, "diagnostics": list, "absolute_paths": bool}
_DEP_FIELDS = {"path": str, "size": int, "mtime_ns": int, digest.NAME: (str, _NONE)}
_DIAG_FIELDS = {"severity": str, "code": str, "message": str, "file": (str, _NONE),
                "line": (int, _NONE)}


def _fields(d: object, fields: dict) -> bool:
    return isinstance(d, dict) and all(isinstance(d.get(k), t) for k, t in fields.items())


def _well_formed(state: object) -> bool:
    """Whether `state` is a state of this fxc, of the shape it writes, checked once where it
    is read. A damaged one (a disk, a hand edit, an OUTDIR restored from a cache others
    could fill) made the whole build an internal error (`diagnostics: [{}]`: KeyError);
    now its document is built again."""
    if not isinstance(state, dict) or not _fields(state, {"version": int, **_STATE_FIELDS}):
        return False
    return (state["version"] == STATE_VERSION and isinstance(state["config"].get("root"), str)
            and all(_fields(d, _DEP_FIELDS) for d in state["deps"])
            and all(_fields(d, _DIAG_FIELDS) for d in state["diagnostics"])
            and all(isinstance(x, str) for key in ("missing", "outputs", "programs")
                    for x in state[key]))


def _why_stale(state: dict | None, config: dict, source: str, folder: str) -> str | None:
    """None where the outputs `state` describes are still what a build would write; else
    why not, in words (`fxc build --explain`: the first reason found, in the order a
    build checks them, as ninja -d explain says one per edge)."""
    if state is None:
        return "no state: not built before (or its state is damaged, or an older fxc's)"
    if state.get("config") != config:
        return _config_change(state.get("config") or {}, config)
    if state.get("retry"):
        return "the last build of it could not read all of its files"
    deps = state.get("deps") or []
    if not deps:  # the document itself was not there to read (FXC003): tried each build
        return ("it could not be read when last built (not there, not a file, or outside "
                "the asset root)")
    if deps[0]["path"] != str(source):
        return "its tree holds another document's outputs"
    taken = state.get("taken_ns", 0)
    changed = next((d["path"] for d in deps if not _unchanged(d, taken)), None)
    if changed == deps[0]["path"]:
        return "the document changed"
    if changed is not None:
        return f"{_shown(changed, config)} {'changed' if os.path.lexists(changed) else 'is gone'}"
    gone = _first_missing(folder, ("manifest.json", "manifest.json.d",
                                   *state.get("outputs", ())))
    if gone is not None:
        return f"its output {gone} was deleted"
    appeared = next((p for p in state.get("missing", ()) if os.path.lexists(p)), None)
    return None if appeared is None else f"{_shown(appeared, config)} appeared (it was missing)"


#: What each part of a build's configuration (`_config`) is, for `_config_change`.
_CONFIG_NAMES = {"fxc": "fxc's version or code", "glslang": "glslang", "targets": "the targets",
                 "root": "the asset root", "limits": "the limits"}


def _config_change(was: dict, now: dict) -> str:
    """The first part of the configuration that differs from the one a state was made with,
    both values shown where they are short (a code id is a hash: said, not shown)."""
    key = next((k for k in now if was.get(k) != now[k]), None) or next(iter(now))
    old, new = was.get(key), now[key]
    if key in ("targets", "root", "glslang") and old is not None:
        show = (lambda v: ", ".join(v)) if key == "targets" else str
        return f"{_CONFIG_NAMES[key]} changed ({show(old)} -> {show(new)})"
    return f"{_CONFIG_NAMES.get(key, key)} changed"


def _shown(path: str, config: dict) -> str:
    """A dependency's path as a user reads it: below the asset root relative to it."""
    inside = config["root"].rstrip("/") + "/"
    return printable_path(path[len(inside):] if path.startswith(inside) else path)


def _first_missing(folder: str, rels: Iterable[str]) -> str | None:
    """The first file of `rels` (relative to `folder`) that is not there, or None: a
    listing per folder they are in, not a stat per file (a document's tree is two folders
    and a dozen files; a no-change build of 5,136 documents stat'ed 60,000 paths 16
    folders deep, a fifth of its time)."""
    listed: dict[str, set[str]] = {}
    for rel in rels:
        sub, _, name = rel.rpartition("/")
        names = listed.get(sub)
        if names is None:
            names = listed[sub] = _files_in(f"{folder}/{sub}" if sub else folder)
        if name not in names:
            return rel
    return None


def _files_in(folder: str) -> set[str]:
    """The names of the files in `folder` (links to files included), none where it cannot
    be listed."""
    try:
        with os.scandir(folder) as listing:
            return {e.name for e in listing if e.is_file()}
    except OSError:
        return set()


# --------------------------------------------------------------------------- one document


class Stale(NamedTuple):
    """A document this build must compile (its state is missing or out of date)."""

    k: int  # its place among the inputs
    path: Path  # as given
    rel: str  # its folder in OUTDIR
    real: str  # its path with links resolved, found once (`RealPaths`), as text


@dataclass(frozen=True)
class Job:
    """What a build's documents are built with, one build's and fixed: in its own process
    (`_build_here`) and in every worker, which inherits it through the fork (not pickled:
    `fxc.build.workers`)."""

    root: Path  # the asset root, links resolved
    outdir: Path
    targets: list[str]
    config: dict  # the states' configuration (`_config`)
    real_paths: RealPaths  # the scan's, its folders already resolved
    since_ns: int  # time.time_ns() when the build started: a state since is this build's


@dataclass
class _Pending:
    """A stale document between being read and its output being done."""

    stale: Stale
    loader: Loader  # what it found is the document's dependencies
    taken: int  # time.time_ns() before it was read
    doc: ResolvedDocument


def _read_stale(stale: Iterable[Stale | None], root: Path, pending: dict[int, _Pending],
                real_paths: RealPaths):
    """The stale documents as compile items, each read when the compile asks for it, and
    GROUP_END passed on where `stale` has it (`root`: the asset root, links resolved;
    `real_paths`: the scan's, which knows the documents' folders already, and the images
    beside them are in the same ones)."""
    from ..compile import GROUP_END, item_of
    from ..document import Loader
    from ..pipeline import resolve_file

    n = -1  # the compile's index of the document: GROUP_END is not one
    for s in stale:
        if s is GROUP_END:  # passed on: the compile's group ends there (a worker's share)
            yield GROUP_END
            continue
        n += 1
        taken = time.time_ns()
        # one per document: what it found is this document's deps
        loader = Loader(root, root_is_real=True, digests=True, realpath=real_paths.real)
        doc = resolve_file(loader, s.path)
        loader.forget_documents()  # its parse trees: a group holds many documents
        pending[n] = _Pending(s, loader, taken, doc)
        yield item_of(doc)


def _record(p: _Pending, out: DocumentOutput, config: dict, outdir_run: str
            ) -> tuple[DocumentResult, list[Diagnostic]]:
    """After a document's tree is written (`out`: a compile.DocumentOutput): prune what an
    earlier build left there, write its depfile and its state. `outdir_run`: OUTDIR as the
    depfile names it (`depfile.as_run`, found once per build, not once per document)."""
    from ..atomic import write_atomic
    from ..compile import prune_shaders

    notes = [d for d in out.diagnostics if d.file is None and d.severity == "info"]
    mine = [d for d in out.diagnostics if d not in notes]
    folder, real, loader, rel = out.folder, Path(p.stale.real), p.loader, p.stale.rel
    result = DocumentResult(p.doc.source, f"{rel}/manifest.json", True,
                            len(p.doc.materials), out.programs, tuple(mine))
    if any(d.code == "FXC117" for d in mine) and not os.path.isdir(folder):
        return result, notes  # no folder (a file stands there): the manifest's FXC117 says
        # so once, not again for its depfile and state (without one it is built again)
    if not out.new_folder:  # else nothing an earlier build wrote is there
        prune_shaders(folder, set(out.outputs))
    existing = depfile.existing_stats([real, *loader.found])  # the document first
    found = list(existing)
    unwritten = write_tree_depfile(folder, outdir_run, rel, found, fresh=out.new_folder)
    if unwritten is not None:
        mine.append(unwritten)
        result = replace(result, diagnostics=tuple(mine))
    digests = loader.digests or {}
    deps = [fingerprint(q, digests.get(q), existing[q]) for q in found]
    # a file changed while this build read it: its hash may be of bytes the output does not
    # reflect, so the next build must not trust it (nor a tool problem, nor a failed write).
    # Changed since it was read, when it was (an mtime is stamped by the kernel's coarse
    # clock, a tick behind time_ns: one edited right after the read can carry an mtime
    # before `taken`, seen once under load), else stamped since the build took it up.
    read = loader.read_stats
    moved = any((d["mtime_ns"], d["size"]) != read[q] if q in read else d["mtime_ns"] > p.taken
                for q, d in zip(found, deps))
    state = {"version": STATE_VERSION, "config": config, "taken_ns": p.taken, "deps": deps,
             "missing": sorted(str(q) for q in loader.missing if not os.path.exists(q)),
             "retry": moved or any(d[digest.NAME] is None for d in deps)
                      or any(d.code in ("FXC102", "FXC104", "FXC117")
                             for d in [*out.diagnostics, *mine]),
             "outputs": sorted(out.outputs), "source": p.doc.source,
             "materials": result.materials, "programs": list(result.programs),
             "diagnostics": [d.to_json() for d in mine],
             "absolute_paths": loader.absolute_paths}
    try:
        write_atomic(folder / STATE, state_bytes(state), fresh=out.new_folder)
    except OSError as exc:  # a full disk, say: this document's problem, not the batch's
        # (without a state the next build takes it up again)
        mine.append(not_written(folder / STATE, exc, "the build state"))
        result = replace(result, diagnostics=tuple(mine))
    return result, notes


def write_tree_depfile(folder: str | Path, outdir_run: str, rel: str,
                       files: Iterable[str | Path], fresh: bool = False) -> Diagnostic | None:
    """A document tree's depfile, `folder`/manifest.json.d: its manifest (`rel`/manifest.json
    in OUTDIR, which the build names `outdir_run`) depends on `files`, found to exist. Its
    FXC117 where it cannot be written, else None. What a build writes for a document it
    built and for one it took over (`fxc.build.relocation`)."""
    path = os.path.join(folder, "manifest.json.d")
    try:
        depfile.write_checked(Path(path), depfile.under(outdir_run, f"{rel}/manifest.json"),
                              files, fresh=fresh)
    except (depfile.DepfileError, OSError) as exc:
        return depfile.problem(path, exc)
    return None


def state_bytes(state: dict) -> bytes:
    """A state as its file holds it: compact, json's C encoder (indent= takes the
    pure-Python one, 4x slower); a person reads it with `python3 -m json.tool`."""
    return json_text.compact_ascii(state).encode() + b"\n"


def compile_run(items: Iterable[Stale | None], job: Job,
                on_done: Callable[[int, DocumentResult, list[Diagnostic]], None]
                ) -> list[Diagnostic]:
    """One `compile_each` over stale documents (GROUP_END passed on where `items` says
    it), each document's tree, depfile and state written as it is done and handed to
    `on_done` (its input place, result, notes about the run); the run's own notes are
    returned. What the build's process and each worker run alike."""
    from ..compile import compile_each

    pending: dict[int, _Pending] = {}
    outdir_run = depfile.as_run(job.outdir)

    def done(out: DocumentOutput) -> None:
        p = pending.pop(out.index)
        res, notes = _record(p, out, job.config, outdir_run)
        on_done(p.stale.k, res, notes)

    return compile_each(_read_stale(items, job.root, pending, job.real_paths),
                        lambda n, _source: job.outdir / pending[n].stale.rel, job.targets,
                        done)


def _from_state(state: dict, rel: str) -> DocumentResult:
    return DocumentResult(state["source"], f"{rel}/manifest.json", False, state["materials"],
                          tuple(state["programs"]),
                          tuple(replayed(d) for d in state["diagnostics"]))


def _rel(real: str, path: Path, inside: str) -> str:
    """Where a document's tree goes in OUTDIR (`real`: its path with links resolved;
    `inside`: the asset root's, ending in /). A name that is not UTF-8 (refused, FXC003)
    as `\\xNN`: the tree, the index and the depfile's target then name one folder, which
    a strict JSON reader takes."""
    if real.startswith(inside):
        return printable_path(real[len(inside):])
    # compile reports FXC007; its output has a home, one per document: `other/a/x.dae` and
    # `other/b/x.dae` both had `_outside/x.dae/`, one manifest over the other, and the
    # index named it twice. A folder per real path (a hash: stable from build to build),
    # the document's name below it as every tree has.
    where = digest.of_bytes(real.encode("utf-8", "surrogateescape"))[:12]
    return f"_outside/{where}/{printable_path(Path(path).name)}"


# --------------------------------------------------------------------------- the build


def build(inputs: Sequence[Path], outdir: Path, root: Path,
          targets: Sequence[str] = ("glsl", "gles2", "vulkan"), *, strict: bool = False,
          progress: Progress | None = None, jobs: int | None = None,
          waiting: Callable[[], None] | None = None,
          explain: Explain | None = None, depfile: BuildDepfile | None = None
          ) -> BuildResult:
    """Bring OUTDIR up to date with `inputs` (document files), incrementally, in `jobs`
    processes (default: `fxc.glslang.WORKERS`, else one per CPU; `fxc.build.workers`),
    one build per OUTDIR at a time: `waiting` is called when another holds it, before
    this one waits for it to end (`fxc.build.outdir_lock`). `explain` is told, before
    anything is built, why each document it builds is out of date. `depfile`: one
    depfile for the whole build to write (`fxc.build.build_depfile`).

    Never raises for a bad document (its problems are its diagnostics, a tree or state it
    could not write among them: FXC117; an index it could not write is a note, FXC117);
    OSError only when OUTDIR itself cannot be made, or nothing can be written in it
    while a document must be built; ValueError when it is the asset root.
    """
    from ..atomic import make_folder

    root = Path(root).resolve()
    outdir = Path(outdir)
    targets = list(dict.fromkeys(targets))  # named twice, once: the same build, state too
    refuse_root_outdir(outdir, root)
    had_outdir = outdir.exists()  # else no earlier build left trees to forget
    refuse_preview_folder(outdir)
    make_folder(outdir)  # OUTDIR a file (a typo'd -o): one error, not one per output
    with outdir_lock.exclusive(outdir, waiting) as waited:  # then another build's are there
        with work_counts.counting() as counts:  # this build's, not the process's
            return _build_locked(inputs, outdir, root,
                                 _Asked(targets, strict, progress, jobs, explain,
                                        depfile),
                                 had_outdir or waited, counts)


def refuse_root_outdir(outdir: Path, root: Path) -> None:
    """ValueError where OUTDIR is the asset root (`root`, resolved): `fxc build . -o .`,
    where each document's tree would be where its document is."""
    if outdir.resolve() == root:
        raise ValueError(f"{outdir}: OUTDIR is the asset root, where each document's tree "
                         "(OUTDIR/<document>/) would take the document's own place; name "
                         "another folder (-o build/, say)")


def refuse_preview_folder(outdir: Path) -> None:
    """ValueError where OUTDIR holds an `fxc preview --out-dir` batch and no build (its
    index.json, a list, would be replaced by the build's, and its images left beside
    document trees). Asked only where no build's lock is there: one lstat per build."""
    if (outdir / outdir_lock.LOCK).exists():
        return
    try:
        with open(outdir / INDEX, "rb") as f:
            head = f.read(64).lstrip()
    except OSError:
        return
    if head.startswith(b"["):
        raise ValueError(f"{outdir}: holds an fxc preview batch (an index.json that is a "
                         "list), which the build's index.json would replace; build into "
                         "another folder")


@dataclass(frozen=True)
class _Asked:
    """What the caller of `build` asked for besides the inputs, OUTDIR and the root."""

    targets: Sequence[str]
    strict: bool
    progress: Progress | None
    jobs: int | None
    explain: Explain | None
    depfile: BuildDepfile | None = None


def _build_locked(inputs: Sequence[Path], outdir: Path, root: Path, asked: _Asked,
                  had_outdir: bool, counts: Counter) -> BuildResult:
    """`build` once it holds OUTDIR (`root` resolved; `had_outdir`: an earlier build may
    have left trees and states there; `counts`: what this process compiles for it,
    `fxc.work_counts`)."""
    from ..atomic import remove_stale
    from .refusal import Refusal  # (it builds this module's DocumentResult)

    start = time.perf_counter()
    since_ns = time.time_ns()  # a state written from now on is this build's
    targets, progress = asked.targets, asked.progress
    config = _config(root, targets)
    results: dict[int, DocumentResult] = {}
    notes: dict[Diagnostic, None] = {}

    expected = len(inputs)  # documents this build reports, for the progress display

    refusal = Refusal(outdir)  # a file system refusing all writes stops the build

    def finished(k: int, res: DocumentResult) -> None:
        res = refusal.seen(res)
        if asked.strict:
            res = replace(res, diagnostics=tuple(strict_diags(res.diagnostics)))
        results[k] = res
        if progress is not None:
            progress(len(results), expected, res)  # its value when called: set below

    real_paths = RealPaths()  # the scan's, then the readers' (a worker inherits it)
    kept: dict[str, dict] | None = {} if asked.depfile is not None else None
    stale, new, folders, taken = _scan(inputs, outdir, root, config, finished, real_paths,
                                       states=had_outdir, explain=asked.explain, keep=kept)
    if stale:
        _check_writable(outdir)
    taken_note = _take_over(taken, outdir, root, results)
    known = _record_trees(outdir, folders, had_outdir)  # before any is built
    expected = len(results) + len(stale)  # links to one document: it is built once
    if new:  # a document never built: its stages are likely not cached. The tables are
        # built while the documents are read, or before the workers fork, who inherit them
        glslang.warm_up(targets, languages=WARM_LANGUAGES)
    in_workers: tuple[int, int] = (0, 0)  # stages compiled, read from the cache: workers'
    exiting: list = []  # worker processes done and still exiting, joined after the index
    if stale:
        job = Job(root, outdir, list(targets), config, real_paths, since_ns)
        here = _Here(job, finished, notes, refusal.stopped)
        in_workers, exiting = _build_stale(stale, here, asked.jobs)
        if refusal.stopped():  # those not started (or lost) after it: not built
            for s in stale:
                if s.k not in results:
                    finished(s.k, refusal.not_built(s.rel, f"{s.rel}/manifest.json"))
    results_list = [results[k] for k in sorted(results)]
    moved = _forget_deleted(outdir, folders, known, root) if had_outdir else None
    remove_stale(outdir)  # a killed build's index temporary (document folders: compile's)
    try:
        index = _write_index(outdir, results_list)
        if asked.depfile is not None:
            from .build_depfile import write

            whole = write(asked.depfile, outdir, folders, kept or {})
            index += (whole,) if whole is not None else ()
    finally:
        for process in exiting:
            process.join()
    return BuildResult(tuple(results_list),
                       work_counts.compiled(counts) + in_workers[0],
                       work_counts.from_cache(counts) + in_workers[1],
                       time.perf_counter() - start,
                       tuple(d for d in notes if d.file is None)
                       + tuple(d for d in [refusal.note(), moved, taken_note] if d is not None)
                       + index)


def _take_over(taken: list[TakenOver], outdir: Path, root: Path,
               results: dict[int, DocumentResult]) -> Diagnostic | None:
    """Write the states (and depfiles) of the trees this build keeps from another asset
    root (`fxc.build.relocation`); a depfile's FXC117 goes to its document's result.
    Returns FXC094, which says so, or None."""
    if not taken:
        return None
    from .relocation import take_over, taken_note

    for k, d in take_over(taken, outdir).items():
        results[k] = replace(results[k], diagnostics=(*results[k].diagnostics, d))
    return taken_note(outdir, root, taken)


def _write_index(outdir: Path, results: list[DocumentResult]) -> tuple[Diagnostic, ...]:
    """`index.json`; where it cannot be written, its FXC117 (a full disk: the documents'
    own diagnostics still reach the user)."""
    from ..atomic import write_atomic

    try:
        write_atomic(outdir / INDEX, _index(results))
    except OSError as exc:
        return (not_written(outdir / INDEX, exc, "the build index"),)
    return ()


def _build_stale(stale: list[Stale], here: _Here, jobs: int | None
                 ) -> tuple[tuple[int, int], list]:
    """Build the `stale` documents, in worker processes where there are enough of them
    (`fxc.build.workers`), else here: (the stages the workers compiled and read from the
    cache, the workers still exiting)."""
    from .workers import build_in_workers, workers_for

    n = workers_for(jobs or glslang.WORKERS, len(stale))
    if n < 2:
        _build_here(stale, here)
        return (0, 0), []
    totals = build_in_workers(stale, n, here.job, here.finished, here.stopped)
    here.notes.update(dict.fromkeys(totals.ordered_notes()))
    if totals.left and not here.stopped():  # no worker could be kept running: the rest
        # here, as -j 1
        here.notes[make("warning", "FXC091", f"the build's worker processes "
                        f"{totals.start_failure}; its other {len(totals.left)} "
                        "document(s) were built in this process")] = None
        _build_here(totals.left, here)
    return (totals.compiled, totals.from_cache), totals.exiting


class Scan(NamedTuple):
    """What a build's scan of its inputs found (`_scan`)."""

    stale: list[Stale]  # the documents to build
    new: bool  # whether one of them was never built: its stages are likely not cached
    folders: dict[str, str]  # every input's output folder, with its document's real path
    taken: list[TakenOver]  # up to date, built at another asset root: states to rewrite


def _scan(inputs: Sequence[Path], outdir: Path, root: Path, config: dict,
          finished: Finished, real_paths: RealPaths, states: bool = True,
          explain: Explain | None = None, keep: dict[str, dict] | None = None) -> Scan:
    """Each input up to date (`finished` with its stored result, and its state put in
    `keep` by its tree's folder where one is given; a tree built at another asset root
    with the same files below it is `taken`) or stale. `states`
    False: OUTDIR is new, there is no state to read. Paths are text here: Python 3.11's
    pathlib parses a deep path into parts each time one is made, several per document.
    An input that is an earlier one's document (a link to it: trees go by the document's
    real path) is that document: built, counted and listed once. `explain` is told why
    each document to build is stale, in input order (`--explain`)."""
    stale: list[Stale] = []
    new = False  # a document built for the first time: its stages are likely not cached
    folders: dict[str, str] = {}
    taken: list[TakenOver] = []
    reals: set[str] = set()
    claimed: list[tuple[Stale, dict]] = []  # stale, and another document's tree is there
    why: dict[int, str] = {}  # per stale document (its input place), why
    out, inside = str(outdir), str(root).rstrip("/") + "/"
    for k, path in enumerate(inputs):
        real = real_paths.real(path)  # once per document, its folders once per build
        if real in reals:
            continue
        reals.add(real)
        rel = _rel(real, path, inside)
        folder = f"{out}/{rel}"
        folders[folder] = real
        state = _read_state(f"{folder}/{STATE}") if states else None
        reason = _why_stale(state, config, real, folder)
        moved = None if reason is None or state is None else _moved(state, config, real, folder)
        if moved is not None:
            taken.append(TakenOver(k, folder, rel, moved, state["config"]["root"]))
            state, reason = moved, None
        if reason is None:
            finished(k, _from_state(state, rel))
            if keep is not None:
                keep[folder] = state
            continue
        why[k] = reason
        if state is not None and _source_of(state) not in (real, None):
            claimed.append((Stale(k, path, rel, real), state))  # another's tree is there
        else:
            stale.append(Stale(k, path, rel, real))
            new = new or state is None
    if claimed:
        stale = _take_places(claimed, stale, reals, (outdir, root), finished)
    for s in stale if explain is not None else ():
        explain(s.rel, why[s.k])
    return Scan(stale, new, folders, taken)


def _moved(state: dict, config: dict, real: str, folder: str) -> dict | None:
    """The state of a tree built at another asset root, moved to this build's, where the
    tree is what this build would write (`fxc.build.relocation`); else None."""
    if state["config"]["root"] == config["root"]:
        return None  # the common case: stale for another reason
    from .relocation import moved_state

    moved = moved_state(state, config)
    return moved if moved is not None and _why_stale(moved, config, real, folder) is None \
        else None


def _take_places(claimed: list[tuple[Stale, dict]], stale: list[Stale], reals: set[str],
                 where: tuple[Path, Path], finished: Finished) -> list[Stale]:
    """`stale` with the `claimed` documents (each with the state of another document's
    tree at its place) that may take that place (`fxc.build.clash`: it is gone, has the
    same bytes, or is one of this build's, `reals`); the others are `finished`, FXC093."""
    from .clash import other_document, refused

    for s, state in claimed:
        source = _source_of(state)
        other = None if source in reals else other_document(state, s.real, source)
        if other is None:
            stale.append(s)
        else:
            finished(s.k, refused(s, other, state, *where))
    return sorted(stale, key=lambda s: s.k)


def lost(s: Stale, how: str) -> DocumentResult:
    """A document a bug cost (`how`: what happened while it was built): FXC090, its output
    and state not updated, so the next build tries it again; the rest of the batch goes
    on. One shape for the workers (a worker that died or raised) and this process."""
    d = make("error", "FXC090", f"internal error: {how}; its output was not updated (the "
             "next build tries again); please report it with this input", file=s.rel)
    return DocumentResult(s.rel, f"{s.rel}/manifest.json", True, 0, (), (d,))


@dataclass(frozen=True)
class _Here:
    """A build's documents in its own process (`_build_here`): what with, and where to."""

    job: Job
    finished: Finished
    notes: dict[Diagnostic, None]  # about the run: this process's are added here
    stopped: Callable[[], bool]  # True: start no other document (`fxc.build.refusal`)


def _build_here(stale: list[Stale], here: _Here) -> None:
    """The stale documents compiled in this process, in one run (`_compile_here`). A bug
    (an exception: `fxc build` said "error: OUTDIR: <what>" for an OSError anywhere, the
    batch lost) costs the document it is in, as in a worker (`fxc.build.workers`): which
    one is not known in a run that reads a group before it writes any, so each document
    not finished is built again alone, and the one that raises again gets FXC090."""
    done: set[int] = set()

    def finish(k: int, res: DocumentResult) -> None:
        done.add(k)
        here.finished(k, res)

    try:
        return _compile_here(stale, here, finish)
    except Exception:  # noqa: BLE001 - a bug: reported per document below
        pass
    for s in [s for s in stale if s.k not in done]:
        try:
            _compile_here([s], here, finish)
        except Exception as exc:  # noqa: BLE001 - the document's FXC090
            if s.k not in done:
                finish(s.k, lost(s, f"building this document raised {type(exc).__name__}: "
                                    f"{exc}"))
    return None


def _compile_here(stale: list[Stale], here: _Here, finished: Finished) -> None:
    """`_build_here`'s one run: the documents `stale` through one `compile_run`, until
    `here.stopped()` says to start no other (checked as each is read: a group read is
    built)."""

    def done(k: int, res: DocumentResult, notes: list[Diagnostic]) -> None:
        here.notes.update(dict.fromkeys(notes))
        finished(k, res)

    todo = (s for s in stale if not here.stopped())
    here.notes.update(dict.fromkeys(compile_run(todo, here.job, done)))


def _check_writable(outdir: Path) -> None:
    """OSError, nothing built, where no file can be made in OUTDIR (a read-only mount,
    another user's folder): each stale document was built and then got an FXC117 of its
    own, thousands of errors for one cause after minutes of compiling. Asked only when
    something is stale: a build with nothing to do writes nothing, and works there."""
    from ..atomic import check_writable

    try:
        check_writable(outdir)
    except OSError as exc:
        raise OSError(exc.errno, f"cannot write into it ({exc.strerror or exc}); nothing "
                      "was built", str(outdir)) from None


def _record_trees(outdir: Path, folders: Iterable[str], had_outdir: bool) -> set[str]:
    """The trees earlier builds made in OUTDIR (relative to it: `fxc.build.trees`), with
    this build's `folders` (full paths) recorded before it builds any of them."""
    recorded, known = _known_trees(outdir, had_outdir)
    mine = _relative(outdir, folders)
    if recorded is None or not mine <= recorded:
        try:
            trees.write(outdir, known | mine)
        except OSError:  # OUTDIR not writable: each tree reports its own FXC117
            pass
    return known | mine


def _known_trees(outdir: Path, had_outdir: bool) -> tuple[set[str] | None, set[str]]:
    """(The record of trees earlier builds made in OUTDIR, None where there is none to
    trust; the trees known: the record, else what a walk finds.)"""
    recorded = trees.read(outdir) if had_outdir else None
    if recorded is not None:
        return recorded, recorded
    # a new OUTDIR, or no record to trust (an older fxc's OUTDIR): what is there
    return None, trees.walk(outdir, STATE) if had_outdir else set()


def _relative(outdir: Path, folders: Iterable[str]) -> set[str]:
    n = len(str(outdir)) + 1
    return {folder[n:] for folder in folders}


def _forget_deleted(outdir: Path, kept: dict[str, str], known: set[str], root: Path
                    ) -> Diagnostic | None:
    """Remove the output tree of every document an earlier build made (`known`, relative
    to OUTDIR) that `_deleted` finds gone; the record of trees loses those, and any
    folder that no longer holds a tree. Returns the warning that says trees moved (the
    asset root did), or None."""
    forgotten, doomed, moved = _deleted(outdir, kept, known, root)
    for folder, state in doomed:
        _remove_tree(folder, state, outdir)
    if forgotten:
        try:
            trees.write(outdir, known - forgotten)
        except OSError:
            pass
    return _moved_note(outdir, root, moved) if moved else None


def _deleted(outdir: Path, kept: dict[str, str], known: set[str], root: Path
             ) -> tuple[set[str], list[tuple[Path, dict]], dict[str, int]]:
    """Of the trees earlier builds made (`known`, relative to OUTDIR), those to forget:
    a tree whose source file is gone (not merely left out of this build's inputs, `kept`,
    this build's folders with their documents' real paths: a partial build keeps the
    rest), or is a folder that can be listed now (one a folder input's walk could not
    list, once its documents are what a build takes), or is one of this build's
    documents, whose tree is now elsewhere: the asset root moved, so every path below it
    did (another working folder, whose default root is another, or another --root). A
    tree built at another asset root whose document is at its place below this one
    (`root`) is there too: a checkout that moved (`fxc.build.relocation`), which a partial
    build must not strip of every tree it did not take. Returns (every record to drop,
    relative; the trees among them to remove, with their states: only files fxc wrote are
    removed, `_remove_tree`; per earlier asset root, how many trees moved away from it).
    Nothing is changed here: `fxc build --dry-run` asks it too."""
    gone = set()
    doomed: list[tuple[Path, dict]] = []
    moved: dict[str, int] = {}  # the asset roots trees were moved away from: how many
    built = set(kept.values())
    real = RealPaths()  # each folder of the trees resolved once: a partial build's are many
    inside = real.real(outdir) + os.sep
    for rel in sorted(known - _relative(outdir, kept)):
        folder = outdir / rel
        if not real.real(folder).startswith(inside):
            gone.add(rel)  # a record naming a folder outside OUTDIR (`..`, a link) is not
            continue  # fxc's: a poisoned OUTDIR (a CI cache restored) must not reach out
        state = _read_state(folder / STATE)
        source = _source_of(state)
        if state is None or source is None:  # a state of another fxc's stays recorded
            if not os.path.lexists(folder / STATE):
                gone.add(rel)  # no tree there now (removed by hand, or never finished)
            continue
        if source in built:  # this build wrote its tree elsewhere: this one is stale
            was = str(state["config"].get("root"))
            moved[was] = moved.get(was, 0) + 1
        elif _there(source) or _there(at_root(source, state["config"]["root"], str(root))):
            continue  # there, or a folder still unlistable (a partial build keeps it)
        gone.add(rel)
        doomed.append((folder, state))
    return gone, doomed, moved


def _there(source: str | None) -> bool:
    """Whether a tree's document is there still: a file, or a folder that is still
    unlistable (a partial build keeps its tree)."""
    return source is not None and os.path.lexists(source) and (
        not os.path.isdir(source) or unlistable(source) is not None)


def _moved_note(outdir: Path, root: Path, moved: dict[str, int]) -> Diagnostic:
    """FXC092: trees moved because the asset root did (`moved`: the earlier roots, with
    how many trees each had that this build wrote elsewhere). A warning, not a note: what
    reads OUTDIR by path (a packaging step, an engine's asset table) finds nothing where
    it looked, and a root that changes with the working folder is a build run two ways."""
    was = ", ".join(sorted(moved))
    return make("warning", "FXC092", f"{sum(moved.values())} document tree(s) moved: this "
                f"build's asset root is {printable_path(str(root))}, the build that made them "
                f"had {printable_path(was)} (the default root is the current folder, or the "
                "inputs' folder when they lie outside it); each was built again at its new "
                "place and removed from the old one. Give every build of one OUTDIR the same "
                "--root to keep one layout", file=str(outdir))


def _remove_tree(folder: Path, state: dict, outdir: Path) -> None:
    """The files a build wrote in `folder` (`state`'s), and the folders they leave empty,
    up to OUTDIR (`outdir`): a deleted document's tree leaves no folder of its path behind,
    nor do the trees the asset root moved (`_forget_deleted`), which are all of them."""
    for name in ["manifest.json", "manifest.json.d", *_own_outputs(state), STATE]:
        try:
            (folder / name).unlink()
        except OSError:
            pass
    try:
        (folder / "shaders").rmdir()
    except OSError:
        pass
    while folder != outdir and outdir in folder.parents and ".." not in folder.parts:
        try:
            folder.rmdir()
        except OSError:  # not empty (another tree, files not fxc's): it stays, and above it
            return
        folder = folder.parent


def _own_outputs(state: dict) -> list[str]:
    """The shader files a state names that a build may have written: `shaders/<name>`,
    nothing else. A state is fxc's own file, but OUTDIR may not be fxc's alone (restored
    from a CI cache an untrusted change could fill): one naming `../../.bashrc` must not
    make a build delete it."""
    return [rel for rel in state["outputs"] if rel.startswith("shaders/")
            and rel.count("/") == 1 and rel[8:] not in ("", ".", "..") and "\0" not in rel]


def _source_of(state: dict | None) -> str | None:
    """The path of the input a state was made for: its first dependency, or, where none
    was found (nothing there, or a folder: no file to depend on), its name under the
    asset root it was built with; None where the state does not say."""
    if state is None:
        return None
    if state.get("deps"):
        return state["deps"][0]["path"]
    root, source = state.get("config", {}).get("root"), state.get("source")
    return os.path.join(root, source) if root and source else None


def _index(results: Sequence[DocumentResult]) -> bytes:
    """`index.json`, sorted keys, one document a line: json's C encoder per document (an
    indent= takes the pure-Python one, several times slower, after the last document is
    built), and still a line each for a person or grep."""
    docs = ",\n".join(json_text.sorted_keys(
        {"source": r.source, "manifest": r.manifest, "status": r.status,
         "materials": r.materials, "programs": len(r.programs), "warnings": r.warnings,
         "errors": r.errors}) for r in results)
    head = json_text.sorted_keys({"format": "fxc-build-index", "version": 1,
                                  "fxc": __version__})
    return ('{"documents": [' + (f"\n{docs}\n" if docs else "") + "], " + head[1:] + "\n"
            ).encode()

