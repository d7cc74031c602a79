"""The Python API: what an asset pipeline written in Python calls instead of the CLI.

Asset pipelines are mostly Python; shelling out to `fxc compile` and parsing its output
costs a process start per call and loses the objects. This module is small on purpose:
find inputs, load and resolve them, compile them (to a folder or in memory), read the
result as objects or JSON, build an OUTDIR (or ask what a build would do), lint (a CI
script's findings, in any of lint's report formats), and render a preview or a folder
of them (drawing again only what changed). The CLI is
built on the same functions, so the two never disagree. Everything is re-exported from
`fxc` itself (the names avoid the submodules `fxc.compile` and `fxc.preview`):

    import fxc
    docs = fxc.load(["assets/"])                  # resolved documents, with diagnostics
    result = fxc.compile_documents(docs, targets=["vulkan"], output="build/shaders")
    for mat in result.materials():
        program = result.program(mat, "vulkan")   # shared by every material like it
        passes = result.passes(mat, "vulkan")     # full passes, the material's values in
    if not result.ok:
        print("\\n".join(d.format() for d in result.diagnostics))
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from .compile import compile_materials, item_of, manifest_bytes
from .diagnostics import has_errors
from .inputs import asset_root, find_inputs
from .manifest import material_passes
from .model import Diagnostic, ResolvedDocument
from .pipeline import resolve_files

if TYPE_CHECKING:
    from .build import BuildResult
    from .build.plan import BuildPlan
    from .lint.run import LintResult
    from .preview import Batch as PreviewBatch

TARGETS: tuple[str, ...] = ("glsl", "gles2", "vulkan")

#: What the functions take as their inputs: files and folders, or one of them.
Inputs = Iterable[str | Path] | str | Path


def _given(values: Iterable[str | Path] | str | Path) -> list:
    """Several values, or one given alone, as a list: a path or a string alone is that one,
    not its characters (`fxc.load("assets/")` loaded "a", "s", "s"..., an FXC003 each;
    `targets="vulkan"` compiled for "v", "u", "l"..., an FXC116 each, and nothing)."""
    return [values] if isinstance(values, (str, os.PathLike)) else list(values)


def _targets(targets: Sequence[str] | str | None) -> list[str]:
    """The targets asked for (default: all three)."""
    return _given(targets or TARGETS)


def _jobs(jobs: object) -> int | None:
    """`jobs` checked: None (one per CPU) or a whole number of at least 1; ValueError
    otherwise (`jobs="2"` was a TypeError deep in the worker pool)."""
    if jobs is None or (isinstance(jobs, int) and not isinstance(jobs, bool) and jobs >= 1):
        return jobs
    raise ValueError(f"jobs must be a whole number of at least 1 (or None: one per CPU), "
                     f"not {jobs!r}")


def load(inputs: Inputs, root: str | Path | None = None
         ) -> list[ResolvedDocument]:
    """Load, read and resolve every input (files or folders), one result per document.

    Never raises for a bad document: its problems are in its `diagnostics`. ValueError
    only for unusable arguments (a folder without documents, no common asset root).
    """
    given = _given(inputs)
    paths = find_inputs(given)
    return resolve_files(paths, asset_root(given, root))


@dataclass(frozen=True)
class Program:
    """One distinct program of a target: shared by every material with its features."""

    id: str
    target: str
    passes: tuple[dict, ...]


@dataclass(frozen=True)
class Material:
    """A compiled material: where it comes from and the program it draws with per target."""

    document: str
    index: int
    id: str | None
    name: str | None
    effect: str | None
    profile: str | None
    entry: dict  # its manifest entry (values, techniques, per-pass values)

    @property
    def programs(self) -> dict[str, str | None]:
        """Target -> program id (None: nothing compiled there)."""
        return {t: e.get("program") for t, e in self.entry["targets"].items()}


@dataclass(frozen=True)
class CompileResult:
    """What `compile_documents` made: the manifest (written or not) and every diagnostic."""

    manifest: dict
    diagnostics: tuple[Diagnostic, ...]

    @property
    def ok(self) -> bool:
        return not has_errors(self.diagnostics)

    def programs(self) -> dict[str, Program]:
        return {pid: Program(pid, p["target"], tuple(p["passes"]))
                for pid, p in self.manifest["programs"].items()}

    def materials(self) -> list[Material]:
        out = []
        for doc in self.manifest["documents"]:
            for i, m in enumerate(doc["materials"]):
                out.append(Material(doc["source"], i, m.get("id"), m.get("name"),
                                    m.get("effect"), m.get("profile"), m))
        return out

    def program(self, material: Material, target: str) -> Program | None:
        pid = material.programs.get(target)
        if pid is None:
            return None
        p = self.manifest["programs"][pid]  # one lookup, not every program rebuilt
        return Program(pid, p["target"], tuple(p["passes"]))

    def technique(self, material: Material, target: str) -> dict | None:
        """Which technique `target` compiles for the material (profile, technique, why)."""
        tid = (material.entry.get("targets") or {}).get(target, {}).get("technique")
        return self.manifest["techniques"].get(tid) if isinstance(tid, str) else None

    def passes(self, material: Material, target: str) -> list[dict]:
        """The material's full passes on `target`: the program's with its values merged."""
        return material_passes(self.manifest, material.entry, target)

    def manifest_json(self) -> str:
        """The manifest exactly as `fxc compile` writes it."""
        return manifest_bytes(self.manifest).decode("utf-8")

    def diagnostics_json(self) -> str:
        return json.dumps([d.to_json() for d in self.diagnostics], sort_keys=True)


def compile_documents(documents: Sequence[ResolvedDocument],
                      targets: Sequence[str] | str | None = None,
                      output: str | Path | None = None) -> CompileResult:
    """Compile every material of `documents` for `targets` (default: all three).

    With `output`, writes `output/shaders/*` and `output/manifest.json` atomically, as
    `fxc compile -o output` does; without, checks everything and writes nothing.
    """
    items = [item_of(d) for d in documents]
    manifest, diags = compile_materials(items, None if output is None else Path(output),
                                        _targets(targets))
    return CompileResult(manifest, tuple(diags))


def build_assets(inputs: Inputs, output: str | Path, *,
                 root: str | Path | None = None, targets: Sequence[str] | str | None = None,
                 strict: bool = False, cache_dir: str | Path | None = None,
                 explain: Callable[[str, str], None] | None = None,
                 jobs: int | None = None, depfile: str | Path | None = None) -> BuildResult:
    """`fxc build`: bring `output` up to date with every document of `inputs`, incrementally
    (one tree per document, depfiles, index.json; docs/build.md); while another build of
    `output` runs (another thread's, another process's), it waits for that one to end.
    `cache_dir` turns the persistent glslang cache on for this call; `explain(source,
    why)` is called, before anything is built, for each document out of date (`fxc
    build --explain`'s lines); `jobs`: worker processes (default: one per CPU, as `-j`);
    `depfile`: one depfile for the whole build written there (`--depfile`). Returns a
    `fxc.build.BuildResult`; a bad document is its diagnostics, never an exception.
    OSError where `output` cannot be made, or nothing can be written in it and a
    document is out of date (nothing is built then)."""
    from . import cache
    from .build import build
    from .build.build_depfile import BuildDepfile

    given = _given(inputs)
    jobs = _jobs(jobs)
    walked: list[str] = []
    paths = find_inputs(given, skip=output, walked=walked)
    whole = None if depfile is None else BuildDepfile(Path(depfile), tuple(walked))
    with cache.using(None if cache_dir is None else Path(cache_dir)):
        return build(paths, Path(output), asset_root(given, root), _targets(targets),
                     strict=strict, explain=explain, jobs=jobs, depfile=whole)


def plan_build(inputs: Inputs, output: str | Path, *, root: str | Path | None = None,
               targets: Sequence[str] | str | None = None) -> BuildPlan:
    """`fxc build --dry-run`: what `build_assets(inputs, output, ...)` would do now, with
    nothing written and no document parsed (the states, the files' stamps and, where a
    stamp changed, their hashes: what a build judges by): a
    `fxc.build.plan.BuildPlan` (`stale`: each document it would build, and why;
    `removed`: trees it would remove; `refused`: FXC093; `taken_over`: trees built at
    another asset root that it would keep, `fxc.build.relocation`; `up_to_date`).
    ValueError where `output` is the asset root, OSError where it is a file."""
    from .build.plan import plan

    given = _given(inputs)
    return plan(find_inputs(given, skip=output), Path(output), asset_root(given, root),
                _targets(targets))


def lint_assets(inputs: Inputs, *, root: str | Path | None = None,
                targets: Sequence[str] | str | None = None, schema: bool = False,
                strict: bool = False, select: Iterable[str] | str = (),
                ignore: Iterable[str] | str = (), baseline: str | Path | None = None,
                jobs: int | None = None, cache_dir: str | Path | None = None) -> LintResult:
    """`fxc lint`: compile every material of `inputs` for `targets` as `fxc compile` does,
    write nothing, and return the findings (a `fxc.lint.run.LintResult`: `findings`,
    `ok`, `counts()`, `render(format)` for text, json, github, sarif or junit, and
    `baseline_json()`, what `--write-baseline` writes). `select`/`ignore`: codes or
    prefixes (`"FXC03"`, `["FXC034", "FXC115"]`); `baseline`: a baseline file, whose
    findings are then left out; `jobs`: worker processes (default: one per CPU, as the
    CLI); `cache_dir` turns the persistent glslang cache on for this call. A bad document
    is findings, never an exception; ValueError for unusable arguments (a code pattern,
    a baseline that cannot be read, no documents)."""
    from . import cache, glslang
    from .lint.baseline import read_baseline
    from .lint.run import LintOptions, lint
    from .lint.suppress import parse_patterns

    jobs = _jobs(jobs)
    opts = LintOptions(targets=tuple(dict.fromkeys(_targets(targets))), schema=schema,
                       strict=strict, select=parse_patterns(_given(select)),
                       ignore=parse_patterns(_given(ignore)),
                       baseline=None if baseline is None else read_baseline(Path(baseline)))
    given = _given(inputs)
    paths = find_inputs(given)
    where = asset_root(given, root)
    glslang.warm_up(opts.targets)  # its tables built while the documents are read
    with cache.using(None if cache_dir is None else Path(cache_dir)):
        return lint(paths, where, opts, jobs)


def render_preview(path: str | Path, output: str | Path, *, material: str | None = None,
            backend: str = "gl", size: int = 256, root: str | Path | None = None
            ) -> tuple[Diagnostic, ...]:
    """Render one material, or a contact sheet of a document's materials, to a PNG.
    ValueError for a `size` that is no tile size (8 to 4096 pixels, as `--size`)."""
    from .preview import preview_single, size_problem

    if size_problem(size) is not None:
        raise ValueError(size_problem(size))

    return tuple(preview_single(Path(path), material, backend, size, output,
                                root=asset_root([path], root)))


def render_previews(inputs: Inputs, output: str | Path, *,
                    backends: Sequence[str] | str = ("gl", "osmesa", "gles2", "vulkan"),
                    size: int = 256, root: str | Path | None = None, reuse: bool = True,
                    jobs: int | None = None, depfile: str | Path | None = None
                    ) -> PreviewBatch:
    """`fxc preview --out-dir`: every material of `inputs` (files or folders) on each
    backend, a PNG each and `output`/index.json. An image the last batch into `output`
    drew from the same job by the same driver is left as it is (`fxc.preview_reuse`;
    `reuse=False`, `--rerender`: every image drawn); `jobs`: the most worker processes
    each backend draws in at once (`-j`; default one per CPU); `depfile`: a depfile for
    the batch written there (`--depfile`: `output`/index.json depends on every file the
    documents read and the folders listed). A `fxc.preview.Batch`:
    `index` (the index's entries), `diagnostics`, `drawn`, `reused`. ValueError for a
    `size` that is no tile size or a folder without documents."""
    from .preview import preview_batch, size_problem

    if size_problem(size) is not None:
        raise ValueError(size_problem(size))
    from .build.build_depfile import BuildDepfile

    given = _given(inputs)
    walked: list[str] = []
    paths = find_inputs(given, skip=output, walked=walked)
    whole = None if depfile is None else BuildDepfile(Path(depfile), tuple(walked))
    return preview_batch(paths, asset_root(given, root), _given(backends), size, output,
                         reuse=reuse, workers=_jobs(jobs), depfile=whole)
