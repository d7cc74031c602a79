"""Which files a command reads, and under which asset root: one rule for the CLI and the
Python API (fxc.api re-exports both functions), kept light so `fxc inspect` starts fast."""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

DOCUMENT_SUFFIXES = (".dae", ".zae")


def find_inputs(given: Iterable[str | Path], skip: str | Path | None = None,
                walked: list[str] | None = None) -> list[Path]:
    """The input paths, a folder standing for the .dae/.zae files below it (any case).

    An asset build points fxc at its asset folder; the files are taken in sorted path
    order, hidden folders skipped, so that outputs and diagnostics keep a stable order
    however the file system lists them. A file met again (an argument repeated, folders
    that overlap: `assets/ assets/cars/`) is taken once, where it first appears: it was
    compiled, listed and counted as often as it was named, and `fxc build` built its
    tree that many times. The same path, not the same file: a link is an input of its
    own, as the user named it. ValueError for a folder without documents, or one that
    cannot be listed (a folder below it that cannot be is an input: `_documents_below`).

    `skip`: a folder not looked into (the command's OUTDIR: `fxc build . -o build` must
    not walk its own earlier trees on every run, 1,468 folders for the CTS corpus, which
    took the scan from 16 to 39 ms of a 0.18 s no-change build, nor take a .dae left
    there for an input); a file in it named as such is still an input.

    `walked`: every folder listed is added to it, named as the walk reached it (`fxc
    build --depfile` lists them: a document added or removed changes its folder's mtime,
    which a build engine then sees).
    """
    out: list[Path] = []
    seen: set[str] = set()
    cwd = os.getcwd()  # once: os.path.abspath asks for it again for every path
    skipped = _Folder.of(skip)
    for g in given:
        p = Path(g)
        if not os.path.isdir(p):  # (Path.is_dir raises for a name too long: not a folder)
            found = [p]
        else:
            why = unlistable(p)
            if why is not None:  # named, as a folder with documents must be
                raise ValueError(f"{g}: a folder that cannot be listed ({why})")
            found = _documents_below(p, skipped, walked)
            if not found:
                raise ValueError(f"{g}: a folder without .dae or .zae files")
        for f in found:
            key = os.path.normpath(os.path.join(cwd, f))
            if key not in seen:
                seen.add(key)
                out.append(f)
    return out


class _Folder:
    """A folder known by its name and its file system identity: found in a walk by a
    name compared first (text, no system call), then by what it is (links, `..`, a path
    given another way all name the same one)."""

    def __init__(self, name: str, st: os.stat_result) -> None:
        self.name, self.st = name, st

    @classmethod
    def of(cls, path: str | Path | None) -> _Folder | None:
        if path is None:
            return None
        try:
            st = os.stat(path)
        except OSError:  # not there (yet): nothing of it to walk into
            return None
        # a walk does not follow links: the folder it meets has its real path's name
        name = os.path.basename(os.path.realpath(path))
        return cls(name, st) if name else None

    def is_(self, entry: os.DirEntry) -> bool:
        try:
            return entry.name == self.name and os.path.samestat(entry.stat(), self.st)
        except OSError:
            return False


def _documents_below(folder: Path, skip: _Folder | None = None,
                     walked: list[str] | None = None) -> list[Path]:
    """The documents below `folder` in the order Path sorts them (by their parts).

    One os.scandir per folder, on text, not Path.rglob: rglob made a Path of every file
    and folder, and walked into hidden folders (a .git, a .venv) only to drop what it
    found there. The test corpus (610 folders) took 27-41 ms, now 13-17; this project's
    checkout 341 ms, now 57. A link to a folder is not followed (as rglob); a link to a
    file is a file. A folder that cannot be listed (no permission; deeper than a path
    may be) is listed itself, in its place, so that its documents are not skipped in
    silence: the Loader reports it, FXC003 (`unlistable`), as any input it cannot read."""
    found: list[tuple[tuple[str, ...], str]] = []
    todo: list[tuple[str, tuple[str, ...]]] = [(os.fspath(folder), ())]
    while todo:
        here, parts = todo.pop()
        try:
            with os.scandir(here) as listing:
                entries = list(listing)
        except (FileNotFoundError, NotADirectoryError):  # gone since its parent was listed
            continue
        except OSError:
            found.append((parts, here))
            continue
        if walked is not None:
            walked.append(here)
        for entry in entries:
            name = entry.name
            if name.startswith("."):
                continue
            try:
                if entry.is_dir(follow_symlinks=False):
                    if skip is None or not skip.is_(entry):
                        todo.append((entry.path, (*parts, name)))
                elif name[-4:].lower() in DOCUMENT_SUFFIXES and not entry.is_dir():
                    # a file, a link to one, and also a link to nothing or a FIFO: an
                    # input the Loader says it cannot read (FXC003), not one left out in
                    # silence (a moved asset's link, a build of nothing for it)
                    found.append(((*parts, name), entry.path))
            except OSError:  # gone, or not ours to look at, since the folder was listed
                continue
    found.sort(key=lambda item: item[0])
    return [folder.joinpath(*parts) for parts, _path in found]


def unlistable(folder: str | Path) -> str | None:
    """Why `folder` cannot be listed (its error's words), or None when it can."""
    try:
        with os.scandir(folder):
            return None
    except OSError as exc:
        return exc.strerror or str(exc)


def is_utf8(text: str) -> bool:
    """Whether a path as Python has it names a file whose name is UTF-8: a name that is not
    (Latin-1 bytes from an old archive) comes as surrogates (PEP 383), which no UTF-8
    output (a manifest, an index, a SARIF log) can hold. (A depfile, read by build
    engines as bytes, names such a file by its own bytes.)"""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def printable_path(text: str) -> str:
    """`text` with each byte of a name that is not UTF-8 written as `\\xNN`, so that a
    diagnostic or manifest can name it (`caf\\xe9.dae`)."""
    if is_utf8(text):
        return text
    return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def asset_root(given: Sequence[str | Path], root: str | Path | None = None) -> Path:
    """The asset root: `root` if given (it must be a folder), else the default (the cwd,
    or the inputs' common folder when they lie outside it). ValueError otherwise."""
    if root is not None:
        r = Path(root)
        if not os.path.isdir(r):  # (os.path's: Path.is_dir raises for a name too long)
            raise ValueError(f"--root {root}: not a directory")
        return r.resolve()
    return default_root([Path(g) for g in given], Path.cwd())  # folders as given


def default_root(inputs: list[Path], cwd: Path) -> Path:
    """The asset root when none is given: the cwd, unless inputs lie outside it.

    Then it is the folder of such an input (the common folder of several, and of the cwd too
    when other inputs lie inside it), so that naming a file elsewhere works and its
    neighbours are reachable, but nothing above what the user pointed at.
    """
    cwd = Path(cwd).resolve()
    here = str(cwd)
    below = here.rstrip("/") + "/"  # what a path inside the cwd starts with
    folders: list[str] = []
    inside = False
    for p in inputs:
        # The path as given, not the file a symlink points at: a link inside the cwd to a
        # document elsewhere must not move the root to the link target's folder (which
        # would let that document read its neighbours); the loader then refuses the
        # target itself (FXC007) unless --root names a wider root. As text: a Path of
        # each input and its comparisons were 17 us an input, 7.5 ms of every command
        # given the CTS corpus's 430 documents (a normalised absolute path is inside the
        # cwd exactly when it is the cwd or starts with it and a slash)
        text = os.path.normpath(os.path.join(here, p))
        if text == here or text.startswith(below):
            inside = True
            continue
        r = Path(text)
        folder = r if os.path.isdir(r) else r.parent  # a folder input is its own root
        while not os.path.isdir(folder) and folder != folder.parent:  # a .zae member path
            folder = folder.parent
        folders.append(str(folder))
    if not folders:
        return cwd
    if inside:
        folders.append(str(cwd))
    root = Path(os.path.commonpath(folders)).resolve()
    if root == root.parent:  # unrelated places: '/' would let any reference read anything
        raise ValueError("the inputs share no folder below the file system's root; give "
                         "--root DIR (the asset root every input lies in)")
    return root
