"""The front half of every command: load → read → resolve, one input at a time.

A failing input yields a ResolvedDocument with no materials and its diagnostics, so the
batch goes on and the output keeps one entry per input, in input order.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from .diagnostics import make
from .document import Loader
from .inputs import printable_path
from .model import Diagnostic, Effect, Origin, ResolvedDocument
from .read import read_document, read_effect, read_library_images
from .resolve import resolve_document


def display_name(path: Path, root: Path) -> str:
    """An input as diagnostics and outputs name it: relative to the asset root when below
    it, else as given."""
    try:
        shown = path.resolve().relative_to(root).as_posix()
    except ValueError:
        shown = path.as_posix()
    return printable_path(shown)  # a name that is not UTF-8 (FXC003), as UTF-8 outputs hold it


def internal_error(exc: BaseException, stage: str, file: str | None) -> Diagnostic:
    """A bug met while handling one input, as that input's diagnostic (the batch goes on)."""
    return make("error", "FXC090", f"internal error while {stage} ({type(exc).__name__}: "
                f"{exc}); please report it with this input", file=file)


def resolve_file(loader: Loader, path: Path) -> ResolvedDocument:
    """Load, read and resolve one input; all diagnostics it caused are in the result.

    An exception from a bug is caught here, per input, and becomes FXC090 for that input
    alone: one document that trips a bug must not cost the rest of an asset build.
    """
    start = len(loader.diagnostics)
    try:
        return _resolve_file(loader, path, start)
    except Exception as exc:  # noqa: BLE001 - the per-input last line of defence
        source = display_name(path, loader.root)
        diags = tuple(loader.diagnostics[start:]) + (
            internal_error(exc, "reading and resolving", source),)
        return ResolvedDocument(source, "", (), (), (), diags)


def _resolve_file(loader: Loader, path: Path, start: int) -> ResolvedDocument:
    doc = loader.load(path)
    if doc is None:
        diags = tuple(loader.diagnostics[start:])
        return ResolvedDocument(display_name(path, loader.root), "", (), (), (), diags)
    model = read_document(doc)
    effect_cache: dict[str, Effect | None] = {}

    def find_effect(url: str, origin: Origin | None) -> Effect | None:
        if url not in effect_cache:
            before = len(loader.diagnostics)
            hit = doc.resolve_element(url)
            _at_origin(loader.diagnostics, before, doc.display, origin)
            if hit and hit[0].local(hit[1]) != "effect":
                loader.diagnostics.append(make("error", "FXC040", f"instance_effect url={url!r}"
                                               f" names a <{hit[0].local(hit[1])}>, not an "
                                               "effect", origin))
                hit = None
            fx = read_effect(hit[0], hit[1]) if hit else None
            if fx is not None and hit[0] is not doc:  # resolved against its own document
                fx = replace(fx, home_images=read_library_images(hit[0]),
                             home_version=hit[0].version)
            effect_cache[url] = fx
        return effect_cache[url]

    diags: list[Diagnostic] = list(loader.diagnostics[start:])
    mark = len(loader.diagnostics)
    resolved = resolve_document(model, diags, find_effect)
    seen = set(resolved.diagnostics)  # from documents loaded (or met again) while resolving
    extra = [d for d in dict.fromkeys(loader.diagnostics[mark:]) if d not in seen]
    if extra:
        resolved = ResolvedDocument(resolved.source, resolved.collada_version,
                                    resolved.materials, resolved.effects, resolved.images,
                                    resolved.diagnostics + tuple(extra))
    return resolved


def _at_origin(diags: list[Diagnostic], start: int, source: str,
               origin: Origin | None) -> None:
    """Give diags[start:] about `source` without a line the line of `origin`: the URI of
    an <instance_effect> is resolved without its element, so a missing or refused
    document it names would otherwise be reported at no line."""
    if origin is None or origin.line is None:
        return
    for k in range(start, len(diags)):
        d = diags[k]
        if d.line is None and d.file in (None, source):
            diags[k] = replace(d, file=source, line=origin.line)


def resolve_files(paths: list[Path], root: Path) -> list[ResolvedDocument]:
    loader = Loader(root)
    return [resolve_file(loader, p) for p in paths]
