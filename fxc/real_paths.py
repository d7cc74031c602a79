"""Resolving links in many paths at the cost of their distinct folders; or not resolving
them, where links are what the asset root is made of (`trusting`)."""

from __future__ import annotations

import contextlib
import contextvars
import os
from collections.abc import Iterator
from pathlib import Path

#: `--trust-links`: a link below the asset root stands for its file wherever it points.
_TRUSTED: contextvars.ContextVar[bool] = contextvars.ContextVar("fxc_trust_links",
                                                                default=False)


@contextlib.contextmanager
def trusting(trust: bool = True) -> Iterator[None]:
    """Within: paths are judged as written, `..` and all, not by where their links lead
    (`RealPaths.real` is then `os.path.normpath` of the absolute path).

    Why: a Bazel execroot, and each action's sandbox, is a forest of links into the
    source tree (`execroot/_main/assets -> /src/assets`, or a link per declared input).
    Every document there resolves outside the asset root, so every action failed, FXC007
    ("input lies outside the asset root"). The build system made those links; inside
    them, a document's URIs are still checked against the root, a `..` that leaves it
    refused as before. Asked for by name only: by default a link that leads out of the
    root is refused (what a hostile archive or checkout would plant). A forked build
    worker inherits it; the other threads of a pipeline do not."""
    token = _TRUSTED.set(trust)
    try:
        yield
    finally:
        _TRUSTED.reset(token)


class RealPaths:
    """`os.path.realpath` of a run's many paths, each folder resolved once: a Loader's
    (every document, image and external document it looks up), a build's (its scan's
    inputs, then what their readers look up; a worker inherits the scan's folders).
    A snapshot: a link made or changed while it lives is seen only in folders it had not
    resolved yet, as a run that read a file before it changed.

    Why: realpath costs an lstat and some string work per component of a path, a deep
    asset path has a dozen, and a build's documents share most of their folders (the CTS
    corpus: 430 documents, 4 times fewer distinct folders than components to resolve). A
    path with `..` goes to realpath itself: there a link before the `..` changes what it
    names; so does one with a NUL, which realpath refuses as it does."""

    def __init__(self) -> None:
        self.known: dict[str, str] = {"/": "/"}

    def real(self, path: str | Path) -> str:
        """os.path.realpath(path) (within `trusting`: the path normalized, links kept)."""
        text = os.fspath(path)
        if _TRUSTED.get():
            return os.path.normpath(os.path.abspath(text))
        if "/../" in f"/{text}/" or "\0" in text:
            return os.path.realpath(text)
        folder, name = os.path.split(os.path.abspath(text))
        return self._resolve(self._folder(folder), name)

    def _folder(self, folder: str) -> str:
        hit = self.known.get(folder)
        if hit is None:
            parent, name = os.path.split(folder)
            hit = self.known[folder] = (os.path.realpath(folder) if parent == folder  # "//"
                                        else self._resolve(self._folder(parent), name))
        return hit

    @staticmethod
    def _resolve(real_parent: str, name: str) -> str:
        path = os.path.join(real_parent, name)
        return os.path.realpath(path) if os.path.islink(path) else path
