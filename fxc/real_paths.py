"""Resolving links in many paths at the cost of their distinct folders."""

from __future__ import annotations

import os
from pathlib import Path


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
        """os.path.realpath(path)."""
        text = os.fspath(path)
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
