"""Make/Ninja depfiles: which files an output was made from, for a build engine to watch.

A build engine (Ninja with `deps = gcc`, Make with `-include`, Bazel/Buck2 to know what to
ship to a remote worker) needs the exact set of files a compile read: the document itself,
the documents its URIs reach, `#include`d and `<include>`d shader files, images. The
Loader records every file it found inside the asset root (`Loader.found`, read or only
checked for, as images are), so the list is complete by construction, not re-derived.

Missing files are left out on purpose: Ninja treats a dependency that does not exist as
dirty on every run, so listing a missing texture would rebuild that document forever.
(`fxc build` remembers the missing paths in its own state and rebuilds when one appears.)

Paths are written as the build runs them: relative to the current directory when inside
it, else absolute. Syntax: `OUT: dep1 dep2 \\` continued lines; a space is `\\ `, `#` is
`\\#`, `$` is `$$` (what GCC writes and Ninja's and Make's depfile parsers read), and `:` is
`\\:`, which GCC leaves bare: Make took a bare one inside a name for a second rule
("target pattern contains no '%'", every later build stopped), and Ninja (1.11 and 1.13 tried)
and Make both read `\\:` as the colon; then an empty rule per dependency but the document
(`dep2:`), as `gcc -MP` adds, with a `%` there written `\\%`: Make took `50%grey.png:`
for a pattern rule, so once that texture was deleted every build stopped with "No rule
to make target"; Ninja reads those rules as nothing, so the `\\%` costs it nothing.
(A `%` stays bare in the rule itself: in a prerequisite Make takes it as it is, in the
target Make would want `\\%`, which Ninja keeps as two characters; a name ending in `:`
is read by Ninja with its backslash.)

`fxc compile --depfile` also bumps the manifest's mtime (`touch`): fxc leaves outputs whose
bytes did not change alone, which an engine comparing mtimes would take for "still stale".
"""

from __future__ import annotations

import errno
import os
import re
import stat
from collections.abc import Iterable
from pathlib import Path

_SPECIAL = re.compile(r"[ #$:\n\r]")  # what `escape` changes or refuses


class DepfileError(ValueError):
    """A path no depfile syntax can hold (a newline in a file name)."""


def escape(path: str) -> str:
    """One path in depfile syntax."""
    if not _SPECIAL.search(path):
        return path  # the common case: nothing to escape (a build writes thousands)
    if "\n" in path or "\r" in path:
        raise DepfileError(f"{path!r}: a file name with a line break cannot be in a depfile")
    out = []
    for i, ch in enumerate(path):
        if ch == " ":
            # GCC's rule: backslashes before a space are doubled, then the space escaped
            j = i
            while j > 0 and path[j - 1] == "\\":
                j -= 1
            out.append("\\" * (i - j) + "\\ ")
        elif ch == "#":
            out.append("\\#")
        elif ch == "$":
            out.append("$$")
        elif ch == ":":
            out.append("\\:")
        else:
            out.append(ch)
    return "".join(out)


def as_run(path: Path, cwd: Path | None = None) -> str:
    """`path` as the build names it: relative to `cwd` (default: the current directory)
    when it lies inside it, else absolute."""
    return _as_run(path, _here(cwd))


_REAL_CWD: dict[str, Path] = {}


def _here(cwd: Path | None) -> Path:
    """The real path of `cwd` (default: the current directory), looked up once per
    directory: a build names thousands of files relative to it."""
    where = str(cwd or os.getcwd())
    found = _REAL_CWD.get(where)
    if found is None:
        if len(_REAL_CWD) > 64:
            _REAL_CWD.clear()
        found = _REAL_CWD[where] = Path(os.path.realpath(where))
    return found


def _as_run(path: str | Path, here: Path) -> str:
    a, h = os.path.abspath(path), str(here)
    if a.startswith(h) and a[len(h):len(h) + 1] == "/":  # the common case, as text (a
        return a[len(h) + 1:]  # build names thousands: a PurePath made each was most of it)
    p = Path(a)
    try:
        return p.relative_to(here).as_posix()
    except ValueError:
        try:
            return Path(os.path.realpath(p)).relative_to(here).as_posix()
        except ValueError:
            return p.as_posix()


def render(target: str, deps: Iterable[str]) -> bytes:
    """The depfile text for one output `target` (a path as the build names it): the rule,
    then an empty rule for each dependency but the first, as `gcc -MP` writes them, so
    that Make does not stop with "No rule to make target 'textures/wood.png'" once a
    dependency is deleted (a texture the document no longer names; Ninja takes a missing
    one as dirty, and reads the empty rules as nothing)."""
    lines = [escape(target) + ":"]
    named = [escape(dep) for dep in dict.fromkeys(deps)]  # order kept, duplicates dropped
    for dep in named:
        lines[-1] += " \\"
        lines.append(" " + dep)
    if len(named) > 1:  # a target here: Make's pattern character quoted (Ninja ignores them)
        lines += ["", *(_make_target(dep) + ":" for dep in named[1:])]
    # a name that is not UTF-8 as its own bytes (PEP 383): what the engine stats
    return ("\n".join(lines) + "\n").encode("utf-8", "surrogateescape")


def _make_target(dep: str) -> str:
    """`dep` (escaped) as the target of an empty rule: `%` quoted, else Make takes the rule
    for a pattern rule."""
    return dep.replace("%", "\\%")


_NO_FILE = (errno.ENOENT, errno.ENOTDIR, errno.EBADF, errno.ELOOP)


def existing(files: Iterable[Path]) -> list[Path]:
    """The files that exist now, in the order given (the Loader's found list, re-checked:
    a file deleted after it was read must not become a forever-dirty dependency)."""
    return list(existing_stats(files))


def existing_stats(files: Iterable[Path]) -> dict[Path, os.stat_result]:
    """`existing`, once each, with what os.stat said of each: `fxc build` fingerprints
    them from the same system call."""
    out: dict[Path, os.stat_result] = {}
    for f in files:
        if f not in out:
            try:
                st = os.stat(f)
            except OSError as exc:  # what Path.is_file() takes for "no file"; others raise
                if exc.errno in _NO_FILE:
                    continue
                raise
            except ValueError:
                continue
            if stat.S_ISREG(st.st_mode):
                out[f] = st
    return out


def under(folder_run: str, rel: str) -> str:
    """The name of `rel` (a relative POSIX path without links) inside a folder the build
    names `folder_run` (`as_run` of it): one realpath per build instead of one per file
    when the folder lies outside the current directory."""
    return rel if folder_run == "." else f"{folder_run.rstrip('/')}/{rel}"


def write(depfile: Path, target: str, files: Iterable[Path], cwd: Path | None = None) -> None:
    """Write the depfile for `target` listing `files` (missing ones left out), atomically."""
    write_checked(depfile, target, existing(files), cwd)


def write_checked(depfile: Path, target: str, files: Iterable[str | Path],
                  cwd: Path | None = None, fresh: bool = False) -> None:
    """`write` of files the caller has just found to exist (`existing`): not checked again.
    `fresh`: the depfile's folder was just made by this process (`write_atomic`'s)."""
    from .atomic import write_atomic

    here = _here(cwd)  # once, not per file
    write_atomic(depfile, render(target, (_as_run(f, here) for f in files)), fresh=fresh)


def touch(target: Path) -> None:
    """Make `target` newer than everything it was made from, as a build engine expects.

    fxc leaves an output whose bytes did not change untouched; an engine that compares
    mtimes (Make; Ninja without `restat = 1`) would then see it older than the image that
    was just edited and rebuild it on every run. So a compile that writes a depfile also
    bumps its target's mtime. (Shader files keep theirs: no engine is told about them.)
    """
    try:
        os.utime(target)
    except OSError:
        pass  # nothing was written (an error already reported): nothing to touch


def problem(path: str | Path, exc: Exception):
    """The error diagnostic for a depfile that could not be written (FXC117)."""
    from .diagnostics import not_written

    return not_written(path, exc, "the depfile")
