"""One lint run: the compile pipeline in check-only mode, its diagnostics made findings.

Loading, resolving and compiling are `fxc compile`'s own code (`fxc.pipeline.resolve_file`,
`fxc.compile.compile_materials` with no output directory), so lint reports exactly what a
build would, for the same inputs and targets, and costs no more (nothing is written).
What lint adds is bookkeeping: per material × target ownership for JUnit, the schema check,
columns and fingerprints, selection, inline suppression and the baseline.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from .. import diagnostics as catalogue
from ..compile import compile_materials
from ..diagnostics import make
from ..document import Document, Loader
from ..model import Diagnostic, ResolvedDocument
from ..pipeline import display_name, resolve_file
from . import baseline as baselines
from . import schema as xsd
from . import suppress
from .finding import Finding, finding
from .sources import Sources

Owner = tuple[int, str | None]  # (material index, target or None for all its targets)


@dataclass(frozen=True)
class LintOptions:
    targets: tuple[str, ...]
    schema: bool = False
    strict: bool = False
    select: tuple[str, ...] = ()
    ignore: tuple[str, ...] = ()
    baseline: Counter[str] | None = None


@dataclass
class Case:
    """A JUnit test case: one material on one target, or a document's own findings."""

    name: str
    target: str | None
    findings: list[Finding] = field(default_factory=list)


@dataclass
class DocumentReport:
    source: str
    cases: list[Case]


@dataclass
class LintResult:
    findings: list[Finding]  # what is reported: sorted, selected, unsuppressed, new
    documents: list[DocumentReport]
    recorded: list[Finding]  # the same before the baseline (what --write-baseline writes)
    suppressed: int = 0  # by inline comments
    baselined: int = 0
    materials: int = 0
    targets: tuple[str, ...] = ()
    root: str = ""  # the asset root, absolute (SARIF's SRCROOT)

    def counts(self) -> Counter[str]:
        return Counter(f.severity for f in self.findings)

    @property
    def ok(self) -> bool:
        """No error reported: `fxc lint`'s exit status 0."""
        return not self.counts()["error"]

    def render(self, format: str = "text") -> str:
        """The report in `format` (text, json, github, sarif, junit), as `fxc lint
        --format` writes it (text without colour). ValueError for another name."""
        from . import FORMATS
        from .formats import formatter

        if format not in FORMATS:
            raise ValueError(f"no lint report format {format!r} (one of "
                             f"{', '.join(FORMATS)})")
        return formatter(format)(self)

    def baseline_json(self) -> str:
        """What `--write-baseline` writes: every finding before the baseline, so that a
        later run given it reports only new ones."""
        return baselines.baseline_bytes(self.recorded).decode("utf-8")


#: Documents linted at once: read and resolved, compiled, made findings, then let go, so
#: that a lint's memory does not grow with the inputs (it held every resolved document
#: until the report: 22 KB each, a gigabyte for an asset tree of 50,000).
CHUNK_DOCUMENTS = 256


@dataclass(frozen=True)
class LintedDocument:
    """What the report takes of a resolved document: its name, its materials' labels
    (a JUnit case each per target) and its own diagnostics. Not the document: a chunk
    linted in a worker process (`fxc.lint.workers`) comes back as these, a tenth of the
    bytes."""

    source: str
    labels: tuple[str, ...]
    diagnostics: tuple[Diagnostic, ...]


@dataclass(frozen=True)
class Chunk:
    """One chunk of documents linted (`_chunk`), in this process or a worker's: what the
    report (`_Report.add`) makes its findings from."""

    documents: list[LintedDocument]
    spans: list[list[list[tuple]]]  # per document, its materials' line spans
    owners: dict[tuple[int, int, str | None], list[Diagnostic]]  # per material × target
    every: list[Diagnostic]  # every diagnostic, the run's own included
    columns: dict[Diagnostic, int]  # the schema check's columns


def lint(inputs: list[Path], root: Path, opts: LintOptions, jobs: int = 1) -> LintResult:
    """Lint every input for every target in `opts`; nothing is written anywhere. `jobs`:
    worker processes (`fxc.lint.workers`), 1 for this one; the result is the same."""
    from .workers import chunks_linted

    loader = Loader(root)
    report = _Report(Sources(loader), opts)
    for chunk in chunks_linted(inputs, lambda paths: _chunk(loader, paths, opts), jobs,
                               lambda path: display_name(path, loader.root),
                               _compile_schemas if opts.schema else lambda: None):
        report.add(chunk)
        del chunk  # not held while the next one is linted
    result = report.result()
    result.root = loader.root.as_posix()
    return result


def _chunk(loader: Loader, paths: list[Path], opts: LintOptions) -> Chunk:
    """Some documents read, resolved and compiled."""
    documents: list[LintedDocument] = []
    spans: list[list[list[tuple]]] = []
    columns: dict[Diagnostic, int] = {}
    items = []
    for path in paths:
        doc = resolve_file(loader, path)
        # the tree just parsed, kept by the loader (not read again), where it is needed
        tree = _tree(loader, path) if opts.schema else None
        diags = doc.diagnostics
        if tree is not None:
            diags += tuple(xsd.validate(tree.root, tree.version, doc.source, columns))
        placed = any(d.file == doc.source and d.line for d in diags)
        spans.append(_material_spans(doc, tree if opts.schema else _tree(loader, path))
                     if placed and doc.materials else [])
        documents.append(LintedDocument(doc.source, tuple(map(_label, doc.materials)),
                                        diags))
        items.append((doc.source, doc.collada_version, list(doc.materials), list(diags)))
    owners: dict[tuple[int, int, str | None], list[Diagnostic]] = {}
    _, every = compile_materials(items, None, list(opts.targets), owners, keep_documents=False)
    return Chunk(documents, spans, owners, every, columns)


def _compile_schemas() -> None:
    """Both XSDs compiled (0.2 s), once for every worker process that inherits them."""
    for version in ("1.4.1", "1.5.0"):
        try:
            xsd.compiled(version)
        except xsd.SchemaUnavailable:  # each document's FXC052 says so
            pass


def _tree(loader: Loader, path: Path) -> Document | None:
    """The input's parsed document, as the loader already holds it (no second parse)."""
    mark = len(loader.diagnostics)
    doc = loader.load(path)  # cached: the same Document resolve_file used
    del loader.diagnostics[mark:]  # a reload replays its diagnostics: already counted
    return doc


# --------------------------------------------------------------------------- ownership


def _span(el) -> tuple[int, float]:
    """Lines an element covers: its start to the start of the element after it."""
    nxt = el.xpath("following::*[1]")
    return el.sourceline or 0, (nxt[0].sourceline if nxt else float("inf"))


def _material_spans(doc: ResolvedDocument, tree: Document | None) -> list[list[tuple]]:
    """Per material: the line spans of its <material> and its (local) <effect>."""
    out: list[list[tuple]] = []
    for mat in doc.materials:
        spans = []
        if tree is not None:
            for ident, kind in ((mat.id, "material"), ((mat.effect or "").lstrip("#"),
                                                       "effect")):
                el = tree.by_id(ident) if ident else None
                if el is not None and tree.local(el) == kind:
                    spans.append(_span(el))
        out.append(spans)
    return out


def _owned(doc: LintedDocument, spans: list[list[tuple]],
           owned: list[tuple[int, str | None, list[Diagnostic]]]
           ) -> list[tuple[Diagnostic, Owner | None]]:
    """Every diagnostic of a document with its owner (None: the document's own); `spans`:
    its materials' (`_material_spans`), [] where none of its diagnostics has a line."""
    out: list[tuple[Diagnostic, Owner | None]] = []
    for d in doc.diagnostics:  # load/read/resolve: owned by the material whose lines hold it
        hits = [j for j, sp in enumerate(spans) if d.file == doc.source and d.line
                and any(a <= d.line < b for a, b in sp)]
        out += [(d, (j, None)) for j in hits] or [(d, None)]
    for j, target, diags in owned:
        out += [(d, (j, target)) for d in diags]
    return out


# --------------------------------------------------------------------------- findings


class _Filter:
    """Selection and inline suppression, with the per-file comment scan cached."""

    def __init__(self, sources: Sources, opts: LintOptions) -> None:
        self.sources, self.opts = sources, opts
        self.comments: dict[str, dict[int, tuple[str, ...]]] = {}
        self.bad: list[Diagnostic] = []  # FXC051, until a report takes them
        self.suppressed: set[Finding] = set()

    def _comments(self, file: str | None) -> dict[int, tuple[str, ...]]:
        if not file:
            return {}
        if file not in self.comments:
            by_line, bad = suppress.inline_suppressions(self.sources.lines(file))
            self.comments[file] = by_line
            self.bad += [make("warning", "FXC051", f"'fxc: ignore {item}': {item!r} is not a "
                              "diagnostic code or code prefix", file=file, line=n)
                         for n, item in bad]
        return self.comments[file]

    def bad_comments(self, file: str) -> list[Diagnostic]:
        """FXC051 for the file's comments that name no code, handed out once, if its
        comments were read: only a file with findings is scanned (a clean file's text is
        never read, which keeps lint as cheap as compile; a stray comment there is moot)."""
        mine = [d for d in self.bad if d.file == file]
        self.bad = [d for d in self.bad if d.file != file]
        return mine

    def keep(self, f: Finding) -> bool:
        if not suppress.selected(f.code, self.opts.select, self.opts.ignore):
            return False
        if suppress.suppressed(f.code, f.line, self._comments(f.file)):
            self.suppressed.add(f)
            return False
        return True


def _findings(diags: list[Diagnostic], sources: Sources, columns: dict[Diagnostic, int],
              strict: bool) -> list[Finding]:
    if strict:
        diags = catalogue.strict(diags)
    return [finding(d, sources.line(d.file, d.line), column=columns.get(d)) for d in diags]


class _Report:
    """The findings of a lint, taken chunk by chunk in input order (`add`), then sorted,
    filtered and split by the baseline (`result`)."""

    def __init__(self, sources: Sources, opts: LintOptions) -> None:
        self.sources, self.opts = sources, opts
        self.columns: dict[Diagnostic, int] = {}
        self.filt = _Filter(sources, opts)
        self.documents: list[DocumentReport] = []
        self.stray: dict[Diagnostic, None] = {}  # run-level, or other files': in order
        self.materials = 0

    def add(self, chunk: Chunk) -> None:
        """One chunk's documents (`_chunk`'s), each its report."""
        filt, sources, columns = self.filt, self.sources, self.columns
        columns.update(chunk.columns)
        seen: set[Diagnostic] = set()
        by_doc: dict[int, list[tuple[int, str | None, list[Diagnostic]]]] = {}
        for (i, j, target), diags in chunk.owners.items():
            by_doc.setdefault(i, []).append((j, target, diags))
        for i, doc in enumerate(chunk.documents):
            pairs = _owned(doc, chunk.spans[i], by_doc.get(i, []))
            seen.update(d for d, _ in pairs)
            report = _cases(doc, pairs, sources, columns, self.opts, filt)
            bad = filt.bad_comments(doc.source)
            report.cases[0].findings += [f for f in _findings(bad, sources, columns, False)
                                         if filt.keep(f)]
            report.cases[0].findings.sort(key=Finding.sort_key)
            self.documents.append(report)
        self.stray.update(dict.fromkeys(d for d in chunk.every if d not in seen))
        self.materials += sum(len(d.labels) for d in chunk.documents)

    def result(self) -> LintResult:
        filt, opts, documents = self.filt, self.opts, self.documents
        stray = list(self.stray) + filt.bad
        if stray:
            documents.append(_cases(LintedDocument("fxc", (), ()),
                                    [(d, None) for d in stray], self.sources, self.columns,
                                    opts, filt))
        flat = sorted({f for r in documents for c in r.cases for f in c.findings},
                      key=Finding.sort_key)
        new, baselined = (flat, 0) if opts.baseline is None else baselines.split_new(
            flat, opts.baseline)
        if baselined:
            keep = set(new)
            for r in documents:
                for c in r.cases:
                    c.findings = [f for f in c.findings if f in keep]
        documents = [r for r in documents if r.source != "fxc" or any(c.findings
                                                                      for c in r.cases)]
        return LintResult(new, documents, flat, len(filt.suppressed), baselined,
                          self.materials, opts.targets)


def _cases(doc: LintedDocument, pairs: list[tuple[Diagnostic, Owner | None]],
           sources: Sources, columns: dict[Diagnostic, int], opts: LintOptions,
           filt: _Filter) -> DocumentReport:
    """The document's cases: its own findings first, then one per material × target."""
    own = Case("document", None)
    cases = {(j, t): Case(label, t) for j, label in enumerate(doc.labels)
             for t in opts.targets}
    diags = [d for d, _ in pairs]
    for (_, owner), f in zip(pairs, _findings(diags, sources, columns, opts.strict)):
        if not filt.keep(f):
            continue
        if owner is None:
            targets = [own]
        else:
            j, t = owner
            targets = [cases[j, x] for x in opts.targets if t in (None, x) and (j, x) in cases]
        for c in targets or [own]:
            if f not in c.findings:
                c.findings.append(f)
    for c in (own, *cases.values()):
        c.findings.sort(key=Finding.sort_key)
    return DocumentReport(doc.source, [own, *cases.values()])


def _label(mat) -> str:
    return f"material {mat.id}" if mat.id else f"effect {mat.effect}"
