"""`fxc build`: incremental rebuilds, per-document outputs, depfiles, hermetic compiles."""

from __future__ import annotations

import errno
import gc
import io
import json
import os
import re
import shutil
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest

import fxc
from build_tree import ALL, IMAGE_USERS, INCLUDE_USERS, make_tree, snapshot
from fxc import build as fxbuild
from fxc import depfile, digest, glslang
from fxc.cli import main
from fxc.code_id import _code_files as code_files
from fxc.document import Loader
from fxc.inputs import find_inputs
from fxc.manifest import program_files
from fxc.pipeline import resolve_file

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def tree(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    make_tree(tmp_path / "assets")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def run_build(*extra: str) -> int:
    return main(["build", "assets", "-o", "out", "--no-cache", *extra])


def rebuilt(capsys: pytest.CaptureFixture) -> str:
    return capsys.readouterr().err.strip().splitlines()[-1]


def test_overlapping_folders_build_each_document_once(tree: Path, capsys) -> None:
    """`fxc build assets assets/wood1.dae assets -o out`, a link to wood1.dae among the
    assets: each document once, in the index, the summary and the builds. Every naming of
    it counted, compiled and built its tree again (two workers could build one tree at
    once)."""
    (tree / "assets" / "alias.dae").symlink_to("wood1.dae")
    assert main(["build", "assets", "assets/wood1.dae", "./assets", "-o", "out",
                 "--no-cache"]) == 0
    summary = rebuilt(capsys)
    assert summary.startswith(f"fxc build: {len(ALL)} document(s) ({len(ALL)} rebuilt, 0 up")
    index = json.loads((tree / "out" / fxbuild.INDEX).read_text())["documents"]
    assert sorted(d["source"] for d in index) == sorted(f"assets/{n}" for n in ALL)


@pytest.fixture
def deny_writes(monkeypatch: pytest.MonkeyPatch):
    """`deny_writes(folder)`: nothing can be made in `folder` or below it from now on, as
    on a read-only mount. As root, whom permissions do not stop, the file system's answer
    to every open that creates and every mkdir there (what a build and its check ask)."""
    real_open, real_mkdir = os.open, os.mkdir
    denied: list[str] = []

    def inside(path) -> bool:
        path = os.path.abspath(os.fspath(path))
        return any(path == d or path.startswith(d + os.sep) for d in denied)

    def open_(path, flags, *args, **kwargs):
        if flags & (os.O_CREAT | os.O_WRONLY | os.O_RDWR) and inside(path):
            raise PermissionError(13, "Permission denied", os.fspath(path))
        return real_open(path, flags, *args, **kwargs)

    def mkdir(path, *args, **kwargs):
        if inside(path):
            raise PermissionError(13, "Permission denied", os.fspath(path))
        return real_mkdir(path, *args, **kwargs)

    def deny(folder: Path) -> None:
        denied.append(str(folder.resolve()))
        if os.geteuid() != 0:
            for here, _dirs, _files in os.walk(folder):
                os.chmod(here, 0o555)
        else:
            monkeypatch.setattr(os, "open", open_)
            monkeypatch.setattr(os, "mkdir", mkdir)

    yield deny
    monkeypatch.undo()
    for folder in denied:  # writable again, for tmp_path's removal
        for here, _dirs, _files in os.walk(folder):
            os.chmod(here, 0o755)


def test_an_outdir_that_cannot_be_written_is_one_error_and_nothing_built(
        tree: Path, capsys, deny_writes) -> None:
    """An OUTDIR nothing can be written in (a read-only mount, another user's folder):
    one error, and nothing compiled. Every document was built, then each got an FXC117
    of its own: 10,000 errors for one cause, after minutes of compiling. An up-to-date
    OUTDIR there still works (a build with nothing to do writes nothing); one with a
    changed document stops the same way, its old tree left as it was."""
    out = tree / "out"
    out.mkdir()
    deny_writes(out)
    assert run_build("-j", "2") == 1
    assert capsys.readouterr().err.splitlines() == [
        "fxc build: error: out: cannot write into it (Permission denied); nothing was built"]
    assert os.listdir(out) == []

    writable = tree / "out2"
    assert main(["build", "assets", "-o", "out2", "--no-cache"]) == 0
    before = snapshot(writable)
    capsys.readouterr()
    deny_writes(writable)
    assert main(["build", "assets", "-o", "out2", "--no-cache"]) == 0
    assert rebuilt(capsys).startswith(f"fxc build: {len(ALL)} document(s) (0 rebuilt")
    doc = tree / "assets" / ALL[0]
    doc.write_bytes(doc.read_bytes().replace(b"</COLLADA>", b"<!-- edited --></COLLADA>"))
    assert main(["build", "assets", "-o", "out2", "--no-cache"]) == 1
    assert capsys.readouterr().err.splitlines() == [
        "fxc build: error: out2: cannot write into it (Permission denied); nothing was built"]
    assert snapshot(writable) == before


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_full_disk_stops_the_build_with_one_error_and_the_next_build_finishes(
        tree: Path, capsys, monkeypatch, jobs: str) -> None:
    """The file system fills while a build runs (ENOSPC: a full disk, a quota): the first
    document it refuses says so with its own FXC117s, the build starts no other, and one
    error says how many were not built. Each document after was compiled and then got
    three FXC117s (manifest, depfile, state): the CTS corpus into a full 3 MB tmpfs
    printed 1,444. With room again, the next build builds exactly those, and the outputs
    are a clean build's. Simulated: past a budget of files, every file created in OUTDIR
    is refused as a full disk refuses it (each worker has the budget, forked)."""
    from fxc import compile as fxcompile
    from fxc import pipeline
    from fxc.build import workers

    monkeypatch.setattr(workers, "MIN_DOCUMENTS", 1)  # -j 2: workers even for these
    monkeypatch.setattr(fxcompile, "GROUP_MATERIALS", 2)  # -j 1: groups of 2, not all
    reads = tree / "reads.txt"  # a line per document read, by any process
    resolve = pipeline.resolve_file

    def counted(loader, path):
        with open(reads, "a") as f:
            f.write(f"{path}\n")
        return resolve(loader, path)

    monkeypatch.setattr(pipeline, "resolve_file", counted)
    for n in range(12):
        shutil.copy(tree / "assets" / "plain.dae", tree / "assets" / f"more{n:02}.dae")
    docs = len(ALL) + 12
    out = str((tree / "out").resolve()) + os.sep
    room = {"files": 30}
    real_open = os.open

    def open_(path, flags, *args, **kwargs):
        if flags & os.O_CREAT and os.path.abspath(os.fspath(path)).startswith(out):
            if room["files"] <= 0:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), os.fspath(path))
            room["files"] -= 1
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", open_)
    assert run_build("-j", jobs) == 1
    lines = capsys.readouterr().err.splitlines()
    refused = {x.split(": error FXC117")[0].rsplit("/", 1)[0].split("/shaders")[0]
               for x in lines if "FXC117" in x and "not built" not in x
               and not x.startswith("out/index.json")}
    assert len(refused) == 1, lines  # one document's writes, then no other's
    (note,) = [x for x in lines if "FXC117" in x and "not built" in x]
    stopped = re.fullmatch(r"out: error FXC117: (\d+) more document\(s\) not built: the file "
                           r"system refused this build's writes \(No space left on device\), "
                           r"first (\S+)'s, and the build stopped there; make room and build "
                           r"again: the next build takes them up", note)
    assert stopped and f"out/{stopped[2]}" in refused, note
    not_built = int(stopped[1])
    assert 0 < not_built < docs - 1
    assert f", {not_built} not built)" in lines[-1], lines[-1]
    assert len(reads.read_text().splitlines()) < docs  # some were never started
    reads.unlink()

    room["files"] = 10 ** 9  # room again
    assert run_build("-j", jobs) == 0
    assert rebuilt(capsys).startswith(f"fxc build: {docs} document(s) ({not_built + 1} "
                                      f"rebuilt, {docs - not_built - 1} up to date)")
    assert main(["build", "assets", "-o", "clean", "--no-cache"]) == 0
    mine, clean = snapshot(tree / "out"), snapshot(tree / "clean")
    assert {k: v[0] for k, v in mine.items() if not k.endswith((".d", ".json"))
            and "/." not in k} == \
        {k: v[0] for k, v in clean.items() if not k.endswith((".d", ".json")) and "/." not in k}
    assert json.loads((tree / "out" / fxbuild.INDEX).read_text())["documents"] == \
        json.loads((tree / "clean" / fxbuild.INDEX).read_text())["documents"]


def test_a_state_that_cannot_be_written_is_its_documents_error(tree: Path, capsys) -> None:
    """A document whose state cannot be written (a full disk; here a folder in its way)
    gets FXC117 and the rest of the batch is built: the write raised, and the whole build
    stopped with one line about OUTDIR. Without a state, the next build takes it up."""
    blocker = tree / "out" / "assets" / "wood1.dae" / fxbuild.STATE
    blocker.mkdir(parents=True)
    assert run_build() == 1
    err = capsys.readouterr().err
    (line,) = [x for x in err.splitlines() if "FXC117" in x]
    assert line == (f"out/assets/wood1.dae/{fxbuild.STATE}: error FXC117: could not write "
                    "the build state: exists and is not a regular file (a device, FIFO, "
                    "socket or folder); refused")
    assert err.splitlines()[-1].startswith(f"fxc build: {len(ALL)} document(s)")
    for name in ALL:
        assert (tree / "out" / "assets" / name / "manifest.json").is_file()
        assert (tree / "out" / "assets" / name / fxbuild.STATE).is_file() == (name != "wood1.dae")
    blocker.rmdir()
    assert run_build() == 0
    assert rebuilt(capsys).startswith(f"fxc build: {len(ALL)} document(s) (1 rebuilt, ")


def test_an_index_that_cannot_be_written_leaves_the_documents_reported(tree: Path, capsys
                                                                      ) -> None:
    """The index is written last; when it cannot be (a full disk: every document's
    FXC117s came before it), that is one more FXC117 and exit status 1, the documents'
    diagnostics and the summary still printed. It raised, and the build said one line
    about OUTDIR and nothing of what went wrong in the documents."""
    (tree / "out" / fxbuild.INDEX).mkdir(parents=True)
    assert run_build() == 1
    err = capsys.readouterr().err.splitlines()
    assert err[0] == (f"out/{fxbuild.INDEX}: error FXC117: could not write the build index: "
                      "exists and is not a regular file (a device, FIFO, socket or folder); "
                      "refused")
    assert err[-1].startswith(f"fxc build: {len(ALL)} document(s) ({len(ALL)} rebuilt")
    assert all((tree / "out" / "assets" / n / "manifest.json").is_file() for n in ALL)
    result = fxc.build_assets(["assets"], "out")
    assert not result.ok and [n.code for n in result.notes] == ["FXC117"]


def _strict_json(path: Path):
    """The file as a strict JSON reader takes it: UTF-8, no lone surrogate in a string
    (Python's json module lets `\\udce9` through; serde_json, Go's and others refuse it)."""
    data = json.loads(path.read_bytes().decode("utf-8"))
    json.dumps(data, ensure_ascii=False).encode("utf-8")  # raises on a lone surrogate
    return data


def test_a_file_name_that_is_not_utf8_is_refused_and_the_batch_goes_on(tree: Path,
                                                                        capsys) -> None:
    """A Latin-1 name (an old archive unpacked here) came into Python as a surrogate: the
    first UTF-8 write of it raised, and fxc build and fxc compile stopped with one line (an
    "internal error" for compile), fxc lint wrote no report. Now that document is FXC003,
    named with its byte as \\xe9, and everything written is strict UTF-8 JSON; the
    depfile names the file by its own bytes, which is what a build engine stats."""
    bad = os.fsdecode(b"assets/caf\xe9.dae")
    shutil.copy(tree / "assets" / "plain.dae", bad)
    shown = "assets/caf\\xe9.dae"
    # and an image of such a name, named in its document by its percent-escaped bytes
    shutil.copy(tree / "assets" / "textures" / "wood.png",
                os.fsdecode(b"assets/textures/caf\xe9.png"))
    wood = (tree / "assets" / "wood1.dae").read_text()
    assert "textures/wood.png" in wood
    (tree / "assets" / "wood3.dae").write_text(wood.replace("textures/wood.png",
                                                            "textures/caf%E9.png"))
    assert main(["build", "assets", "-o", "out", "--no-cache"]) == 1
    err = capsys.readouterr().err
    assert f"{shown}: error FXC003: its file name is not UTF-8" in err
    assert ("warning FXC009: 'textures/caf%E9.png' names assets/textures/caf\\xe9.png, whose "
            "name is not UTF-8") in err
    assert err.splitlines()[-1].startswith(f"fxc build: {len(ALL) + 2} document(s)")
    index = _strict_json(tree / "out" / fxbuild.INDEX)["documents"]
    _strict_json(tree / "out" / "assets" / "wood3.dae" / "manifest.json")
    assert {d["source"]: d["errors"] for d in index}[shown] == 1
    assert all(d["errors"] == 0 for d in index if d["source"] != shown)
    depfile_bytes = (tree / "out" / shown / "manifest.json.d").read_bytes()  # its tree
    assert os.fsencode(bad) in depfile_bytes.split()
    assert main(["build", "assets", "-o", "out", "--no-cache"]) == 1  # up to date, said again
    assert "(0 rebuilt" in capsys.readouterr().err.splitlines()[-1]
    assert main(["compile", "assets", "-o", "o", "--depfile", "o.d", "--no-cache"]) == 1
    assert f"{shown}: error FXC003" in capsys.readouterr().err
    manifest = _strict_json(tree / "o" / "manifest.json")
    assert shown in [d["source"] for d in manifest["documents"]]
    assert main(["lint", "assets", "--no-cache", "--format", "sarif", "--output",
                 "lint.sarif"]) == 1
    assert _strict_json(tree / "lint.sarif")["runs"][0]["results"]


def test_a_project_folder_whose_name_is_not_utf8_builds(tmp_path: Path, monkeypatch,
                                                         capsys) -> None:
    """The asset root inside a folder named in Latin-1 (a user's home on an old share):
    every document was FXC090, an internal error, as its file URI was made from the
    folder's name as text. Now only names below the root matter: the documents build,
    their images are found, and what is written is strict UTF-8 JSON."""
    project = tmp_path / os.fsdecode(b"proj\xe9")
    make_tree(project / "assets")
    monkeypatch.chdir(project)
    for given in ("assets", str(project / "assets")):
        assert main(["build", given, "-o", "out", "--no-cache"]) == 0, capsys.readouterr().err
        assert " error " not in capsys.readouterr().err
    for name in IMAGE_USERS:
        manifest = _strict_json(project / "out" / "assets" / name / "manifest.json")
        assert "textures/wood.png" in json.dumps(manifest)
    _strict_json(project / "out" / fxbuild.INDEX)


def test_outdir_at_the_asset_root_is_refused(tree: Path, capsys) -> None:
    """`fxc build . -o .`: every tree would be where its document is (OUTDIR/<document>/);
    a usage error that says so, and not a byte of the sources touched. It was one line,
    "fxc build: error: .: Not a directory", about a folder that is one."""
    before = {p: p.read_bytes() for p in (tree / "assets").rglob("*") if p.is_file()}
    os.chdir(tree / "assets")
    assert main(["build", ".", "-o", ".", "--no-cache"]) == 2
    assert "OUTDIR is the asset root" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in (tree / "assets").rglob("*") if p.is_file()} == before
    with pytest.raises(ValueError, match="OUTDIR is the asset root"):
        fxc.build_assets(["."], ".")


def test_outdir_that_is_a_file_is_one_error(tree: Path, capsys) -> None:
    """`-o` naming a file (a typo, or the input itself): one line that says so, exit 1,
    the file untouched. It was an FXC117 for every file of every tree (62 for two
    documents: each manifest, shader, depfile and state) and one for the index."""
    blocker = tree / "out"
    blocker.write_text("a file")
    assert run_build() == 1
    err = capsys.readouterr().err.splitlines()
    assert err == ["fxc build: error: out: exists and is not a folder"]
    assert blocker.read_text() == "a file"
    assert main(["build", "assets", "-o", "out/sub", "--no-cache"]) == 1
    assert capsys.readouterr().err.splitlines() == ["fxc build: error: out/sub: Not a directory"]
    with pytest.raises(NotADirectoryError, match="exists and is not a folder"):
        fxc.build_assets(["assets"], "out")
    assert sorted(p.name for p in tree.iterdir()) == ["assets", "out"]


def test_a_file_above_the_trees_is_named_by_each_documents_error(tree: Path, capsys
                                                               ) -> None:
    """A file where OUTDIR's first folder goes (`out/assets`): each document's FXC117
    names it, the one thing to fix (it said only "Not a directory" at a manifest path
    that does not exist), and the file is left alone."""
    (tree / "out").mkdir()
    (tree / "out" / "assets").write_text("in the way")
    assert run_build() == 1
    err = [x for x in capsys.readouterr().err.splitlines() if "FXC117" in x]
    assert err == [f"out/assets/{name}/manifest.json: error FXC117: could not write the "
                   "manifest or its shaders: out/assets: Not a directory"
                   for name in sorted(ALL)]
    assert (tree / "out" / "assets").read_text() == "in the way"


def test_a_tree_folder_that_is_a_file_is_one_error_for_its_document(tree: Path, capsys
                                                                    ) -> None:
    """A file where one document's tree would go: one FXC117 for that document, at its
    manifest (not one more per shader, nor for its depfile and its state), the rest of
    the batch built, and the next build, the file gone, builds it."""
    blocker = tree / "out" / "assets" / "wood1.dae"
    blocker.parent.mkdir(parents=True)
    blocker.write_text("in the way")
    assert run_build() == 1
    err = capsys.readouterr().err.splitlines()
    assert [x for x in err if "FXC117" in x] == [
        "out/assets/wood1.dae/manifest.json: error FXC117: could not write the manifest or "
        "its shaders: out/assets/wood1.dae: Not a directory"]
    assert err[-1].startswith(f"fxc build: {len(ALL)} document(s) ({len(ALL)} rebuilt")
    for name in ALL:
        assert (tree / "out" / "assets" / name / fxbuild.STATE).is_file() == (name != "wood1.dae")
    assert blocker.read_text() == "in the way"
    blocker.unlink()
    assert run_build() == 0
    assert rebuilt(capsys).startswith(f"fxc build: {len(ALL)} document(s) (1 rebuilt, ")
    assert (tree / "out" / "assets" / "wood1.dae" / "manifest.json").is_file()


def test_outdir_inside_src_is_not_scanned(tree: Path, capsys) -> None:
    """`fxc build assets -o assets/build`: the build's own OUTDIR is not looked into for
    documents (its trees are walked on every run otherwise, and a .dae left there became
    an input), however OUTDIR is spelled; a document in it named as such still is one."""
    out = tree / "assets" / "build"
    assert main(["build", "assets", "-o", "assets/build", "--no-cache"]) == 0
    first = rebuilt(capsys)
    assert first.startswith(f"fxc build: {len(ALL)} document(s) ({len(ALL)} rebuilt")
    shutil.copy(tree / "assets" / "wood1.dae", out / "stray.dae")
    for spelling in ("assets/build", "assets/./build", str(out), "assets/../assets/build"):
        assert main(["build", "assets", "-o", spelling, "--no-cache"]) == 0
        assert rebuilt(capsys).startswith(f"fxc build: {len(ALL)} document(s) (0 rebuilt, "
                                          f"{len(ALL)} up to date)"), spelling
    (tree / "link").symlink_to(out)
    assert [p for p in fxc.find_inputs(["assets"], skip="link") if "build" in p.parts] == []
    assert main(["build", "assets", "assets/build/stray.dae", "-o", "assets/build",
                 "--no-cache"]) == 0
    assert rebuilt(capsys).startswith(f"fxc build: {len(ALL) + 1} document(s) (1 rebuilt")
    assert (out / "assets" / "build" / "stray.dae" / "manifest.json").is_file()


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_an_image_that_cannot_be_read_is_retried_not_an_internal_error(
        tree: Path, capsys, monkeypatch, jobs: str) -> None:
    """An image the build cannot read (no permission: it hashes each image for the
    state): the documents using it are built, and built again by the next build, since
    making it readable changes neither its size nor its mtime. Its hash raised: FXC090 for
    each document using it, and in the build's own process the batch stopped ("fxc build:
    error: out: Permission denied"). As root, whom permissions do not stop, the denial is
    the file system's answer for that one file."""
    from fxc.build import workers

    monkeypatch.setattr(workers, "MIN_DOCUMENTS", 1)  # -j 2: workers even for five
    image = tree / "assets" / "textures" / "wood.png"
    real = digest.of_file
    if os.geteuid() != 0:
        image.chmod(0)
    else:
        def denied(path):
            if Path(path) == image:
                raise PermissionError(13, "Permission denied", str(path))
            return real(path)

        monkeypatch.setattr(digest, "of_file", denied)
    try:
        for again in (len(ALL), len(IMAGE_USERS)):  # cold, then the image's users again
            assert run_build("-j", jobs) == 0
            err = capsys.readouterr().err
            assert "FXC090" not in err and "fxc build: error" not in err, err
            assert err.splitlines()[-1].startswith(
                f"fxc build: {len(ALL)} document(s) ({again} rebuilt")
    finally:  # readable again
        image.chmod(0o644)
        monkeypatch.setattr(digest, "of_file", real)
    assert run_build("-j", jobs) == 0
    assert rebuilt(capsys).startswith(f"fxc build: {len(ALL)} document(s) "
                                      f"({len(IMAGE_USERS)} rebuilt")
    assert run_build("-j", jobs) == 0
    assert rebuilt(capsys).startswith(f"fxc build: {len(ALL)} document(s) (0 rebuilt")


def test_the_tree_of_an_input_that_never_existed_goes_with_it(tree: Path, capsys) -> None:
    """An input named that does not exist gets its tree (a manifest with FXC003, so the
    index and a build engine see it); a later build without it removes that tree, as it
    removes a deleted document's. Its state names no file it depended on, and the tree
    stayed for good."""
    assert main(["build", "assets", "gone.dae", "-o", "out", "--no-cache"]) == 1
    assert (tree / "out" / "gone.dae" / "manifest.json").is_file()
    capsys.readouterr()
    assert run_build() == 0
    assert not (tree / "out" / "gone.dae").exists()
    assert all((tree / "out" / "assets" / n / "manifest.json").is_file() for n in ALL)


def test_cold_then_nothing_changed(tree: Path, capsys: pytest.CaptureFixture) -> None:
    assert run_build() == 0
    assert f"{len(ALL)} rebuilt" in rebuilt(capsys)
    text = (tree / "out" / "index.json").read_text()
    index = json.loads(text)
    assert [d["source"] for d in index["documents"]] == sorted(f"assets/{n}" for n in ALL)
    assert all(d["status"] in ("ok", "warnings") for d in index["documents"])
    assert index["format"] == "fxc-build-index" and index["version"] == 1
    # a line per document, each one of them whole
    assert [json.loads(line.rstrip(",")) for line in text.splitlines()[1:-1]] == \
        index["documents"]
    before = snapshot(tree / "out")
    assert run_build() == 0
    line = rebuilt(capsys)
    assert "0 rebuilt" in line and " 0 compiled" in line
    assert snapshot(tree / "out") == before  # bytes and mtimes untouched


def test_document_output_equals_fxc_compile(tree: Path) -> None:
    assert run_build() == 0
    for name in ("toon1.dae", "wood1.dae"):
        assert main(["compile", f"assets/{name}", "-o", f"single/{name}", "--no-cache"]) == 0
        mine, theirs = tree / "out" / "assets" / name, tree / "single" / name
        assert (mine / "manifest.json").read_bytes() == (theirs / "manifest.json").read_bytes()
        shaders = sorted(p.name for p in (theirs / "shaders").iterdir())
        assert sorted(p.name for p in (mine / "shaders").iterdir()) == shaders


def test_documents_sharing_a_shader_share_one_file(tree: Path) -> None:
    """The stale documents compile in one run: a shader two documents use is written once
    and hard-linked into the other tree (same bytes as compiling each alone, above), and
    every document's every shader file is whole and named by its content."""
    assert run_build() == 0
    inodes: dict[str, set[int]] = {}
    for manifest in (tree / "out").rglob("manifest.json"):
        for p in (manifest.parent / "shaders").iterdir():
            inodes.setdefault(p.name, set()).add(p.stat().st_ino)
    shared = {name: ino for name, ino in inodes.items()
              if sum(1 for _ in (tree / "out").rglob(f"shaders/{name}")) > 1}
    assert shared, "the test tree's documents share no shader"
    assert all(len(ino) == 1 for ino in shared.values()), shared


def test_changed_include_rebuilds_its_users_only(tree: Path,
                                                 capsys: pytest.CaptureFixture) -> None:
    run_build()
    before = snapshot(tree / "out")
    inc = tree / "assets" / "shaders" / "common.glsl"
    inc.write_text(inc.read_text() + "\n// changed\n")
    run_build()
    assert f"{len(INCLUDE_USERS)} rebuilt" in rebuilt(capsys)
    after = snapshot(tree / "out")
    for name in ALL:
        key = f"assets/{name}/.fxc-build.json"
        assert (after[key] != before[key]) == (name in INCLUDE_USERS)
    # the old shader files of a rebuilt document are pruned, the new ones are named
    for name in INCLUDE_USERS:
        folder = tree / "out" / "assets" / name
        named = program_files(json.loads((folder / "manifest.json").read_bytes())["programs"])
        assert {f"shaders/{p.name}" for p in (folder / "shaders").iterdir()} == named


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_rebuilt_tree_keeps_the_files_that_came_out_the_same(
        tree: Path, capsys: pytest.CaptureFixture, jobs: str) -> None:
    """A new tree's files are written without looking for old ones (its folder was just
    made: `write_atomic`'s `fresh`); a tree rebuilt where it already is must still leave
    each file whose bytes did not change alone, its mtime too, and replace the others:
    an image edited (its users rebuilt) changes their depfile-listed digests in the state
    only, not their manifests, shaders or depfiles."""
    run_build("-j", jobs)
    before = snapshot(tree / "out")
    img = tree / "assets" / "textures" / "wood.png"
    img.write_bytes(img.read_bytes() + b"\0")
    run_build("-j", jobs)
    assert f"{len(IMAGE_USERS)} rebuilt" in rebuilt(capsys)
    after = snapshot(tree / "out")
    assert after.keys() == before.keys()
    changed = {k for k in after if after[k] != before[k]}
    assert changed == {f"assets/{n}/{fxbuild.STATE}" for n in IMAGE_USERS}


def test_same_bytes_new_mtime_is_not_a_change(tree: Path, capsys: pytest.CaptureFixture
                                              ) -> None:
    run_build()
    img = tree / "assets" / "textures" / "wood.png"
    st = img.stat()
    img.write_bytes(img.read_bytes())
    os.utime(img, ns=(st.st_atime_ns, st.st_mtime_ns + 5_000_000_000))
    run_build()
    assert "0 rebuilt" in rebuilt(capsys)
    img.write_bytes(img.read_bytes() + b"\0")
    run_build()
    assert f"{len(IMAGE_USERS)} rebuilt" in rebuilt(capsys)


def test_a_shared_image_is_hashed_once_a_build_and_again_when_it_changes(
        tree: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    """The documents that use one image record its digest, read and hashed once per
    build process (it was once per document); an image rewritten between two builds,
    even with its size and mtime kept, is hashed again (its ctime moved), and the
    states say the new bytes' digest."""
    hashed: list[str] = []
    real = digest.of_file

    def counted(path):
        hashed.append(os.path.basename(path))
        return real(path)

    monkeypatch.setattr(digest, "of_file", counted)
    monkeypatch.setattr(fxbuild, "_DIGESTS", {})
    img = tree / "assets" / "textures" / "wood.png"
    run_build("-j", "1")
    assert len(IMAGE_USERS) > 1 and hashed.count("wood.png") == 1

    def recorded() -> set[str]:
        return {d[digest.NAME] for doc in IMAGE_USERS for d in json.loads(
            (tree / "out" / "assets" / doc / fxbuild.STATE).read_bytes())["deps"]
            if d["path"] == str(img)}

    assert recorded() == {digest.of_bytes(img.read_bytes())}
    st = img.stat()
    new = bytes(reversed(img.read_bytes()))  # the same size
    img.write_bytes(new)
    os.utime(img, ns=(st.st_atime_ns, st.st_mtime_ns))
    for doc in IMAGE_USERS:  # rebuilt (their states gone), in this process
        (tree / "out" / "assets" / doc / fxbuild.STATE).unlink()
    run_build("-j", "1")
    assert f"{len(IMAGE_USERS)} rebuilt" in rebuilt(capsys)
    assert hashed.count("wood.png") == 2 and recorded() == {digest.of_bytes(new)}


@pytest.mark.parametrize("older", [False, True], ids=["now", "mtime-kept"])
def test_a_state_records_the_bytes_the_document_was_made_from(tree: Path, capsys,
                                                             monkeypatch, older: bool) -> None:
    """A dependency's hash in a state is of the bytes the Loader read and compiled, not
    read again afterwards: a document edited while it was being built keeps the hash of
    what its output reflects, its state says to retry, and the next build rebuilds it.
    Also when the new file carries an mtime from before the build (`cp -p`, `rsync -t`,
    `tar x`; or the kernel's coarse clock, a tick behind, for an edit right after the
    read): the state once said "fresh" then, with the new file's mtime and size and the
    old bytes' hash, and no later build rebuilt it."""
    from fxc.document import Loader

    doc = tree / "assets" / "plain.dae"
    before = doc.read_bytes()
    real_read = Loader._read_loc

    def read_then_edit(self, loc):
        data = real_read(self, loc)
        if loc.disk.name == "plain.dae" and doc.read_bytes() == before:
            doc.write_bytes(before + b"<!-- edited while it was built -->\n")
            if older:
                hour_ago = time.time() - 3600
                os.utime(doc, (hour_ago, hour_ago))
        return data

    monkeypatch.setattr(Loader, "_read_loc", read_then_edit)
    run_build()
    state = json.loads((tree / "out" / "assets" / "plain.dae" / fxbuild.STATE).read_bytes())
    assert state["deps"][0]["path"].endswith("plain.dae")
    assert state["deps"][0][digest.NAME] == digest.of_bytes(before)
    assert state["retry"] is True
    other = json.loads((tree / "out" / "assets" / "wood1.dae" / fxbuild.STATE).read_bytes())
    assert other["retry"] is False and other["deps"][0][digest.NAME] == digest.of_bytes(
        (tree / "assets" / "wood1.dae").read_bytes())
    monkeypatch.setattr(Loader, "_read_loc", real_read)
    capsys.readouterr()
    run_build()
    assert "1 rebuilt" in rebuilt(capsys)


def test_a_missing_file_that_appears_rebuilds(tree: Path, capsys: pytest.CaptureFixture
                                              ) -> None:
    doc = tree / "assets" / "late.dae"
    from build_tree import common_doc

    doc.write_text(common_doc("1 1 1", "textures/late.png"))
    run_build()
    state = json.loads((tree / "out" / "assets" / "late.dae" / ".fxc-build.json").read_bytes())
    assert any(p.endswith("late.png") for p in state["missing"])
    dep = (tree / "out" / "assets" / "late.dae" / "manifest.json.d").read_text()
    assert "late.png" not in dep  # Ninja would rebuild it forever
    shutil.copy(tree / "assets" / "textures" / "wood.png", tree / "assets" / "textures" /
                "late.png")
    run_build()
    assert "1 rebuilt" in rebuilt(capsys)


def test_fxc_version_or_targets_change_rebuilds_all(tree: Path, capsys, monkeypatch) -> None:
    run_build()
    capsys.readouterr()
    monkeypatch.setattr(fxc, "__version__", fxc.__version__ + ".post1")
    run_build()
    assert f"{len(ALL)} rebuilt" in rebuilt(capsys)
    run_build("--target", "glsl")
    assert f"{len(ALL)} rebuilt" in rebuilt(capsys)


def test_code_id_hashes_code_and_data_files_in_path_order(tmp_path: Path) -> None:
    """The files fxc's code id hashes below each of its folders: all but bytecode and
    native modules, in the order Path sorts them, by parts ("a/z.py" before "a-b.txt",
    which the paths' text puts first), as the id was made before it walked with os.walk
    (the same order, the same id)."""
    for rel in ("a/z.py", "a-b.txt", "a/__pycache__/z.cpython-311.pyc", "m.so", "t/x.j2"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(rel)
    found = code_files(str(tmp_path))
    assert [parts for parts, _path in found] == [("a", "z.py"), ("a-b.txt",), ("t", "x.j2")]
    assert found[0][1] == str(tmp_path / "a" / "z.py")
    assert sorted(Path(p) for _parts, p in found) == [Path(p) for _parts, p in found]


def test_errors_are_reported_again_when_up_to_date(tree: Path, capsys) -> None:
    (tree / "assets" / "broken.dae").write_text("<COLLADA")
    assert run_build() == 1
    first = capsys.readouterr().err
    assert run_build() == 1
    second = capsys.readouterr().err
    assert "broken.dae" in second and "1 error(s)" in second and "1 error(s)" in first
    index = json.loads((tree / "out" / "index.json").read_bytes())
    assert {d["source"]: d["status"] for d in index["documents"]}["assets/broken.dae"] == \
        "errors"


def test_depfile_syntax() -> None:
    text = depfile.render("out dir/manifest.json", ["a b.dae", "c$d.png", "e#f.glsl",
                                                    "a b.dae", "g:h.png"]).decode()
    assert text == ("out\\ dir/manifest.json: \\\n a\\ b.dae \\\n c$$d.png \\\n"
                    " e\\#f.glsl \\\n g\\:h.png\n\nc$$d.png:\ne\\#f.glsl:\ng\\:h.png:\n")
    assert depfile.render("o/manifest.json", ["a.dae"]) == b"o/manifest.json: \\\n a.dae\n"
    with pytest.raises(depfile.DepfileError):
        depfile.escape("new\nline")


def test_depfile_paths_outside_cwd_are_absolute(tmp_path: Path, monkeypatch) -> None:
    (tmp_path / "here").mkdir()
    monkeypatch.chdir(tmp_path / "here")
    assert depfile.as_run(tmp_path / "here" / "x.dae") == "x.dae"
    assert depfile.as_run(tmp_path / "y.dae") == (tmp_path / "y.dae").as_posix()


def test_real_paths_are_realpath(tmp_path: Path, monkeypatch) -> None:
    """The scan's cached realpath names what os.path.realpath names: through linked
    folders and files, `..` after a link, paths that do not exist, relative ones."""
    (tmp_path / "a" / "b").mkdir(parents=True)
    (tmp_path / "a" / "b" / "x.dae").write_text("x")
    (tmp_path / "elsewhere" / "deep").mkdir(parents=True)
    (tmp_path / "elsewhere" / "deep" / "y.dae").write_text("y")
    (tmp_path / "a" / "linked").symlink_to(tmp_path / "elsewhere" / "deep")
    (tmp_path / "a" / "b" / "file-link.dae").symlink_to(tmp_path / "a" / "b" / "x.dae")
    (tmp_path / "a" / "loop").symlink_to(tmp_path / "a" / "loop")
    monkeypatch.chdir(tmp_path / "a")
    paths = ["b/x.dae", "./b//x.dae", "linked/y.dae", "linked/../deep/y.dae",
             "b/file-link.dae", "b/none.dae", "linked/none/z.dae", "loop/x.dae",
             str(tmp_path / "a" / "linked" / "y.dae"), "../a/b/x.dae",
             "/" + str(tmp_path / "a" / "b" / "x.dae")]  # POSIX keeps a leading //
    real = fxbuild.RealPaths()
    for p in paths * 2:  # the second time from what the first found
        assert real.real(p) == os.path.realpath(p), p
    assert real.real("linked/y.dae") == str(tmp_path.resolve() / "elsewhere" / "deep" /
                                            "y.dae")
    for bad in ("b/\0x.dae", "linked/\0"):  # refused alike (the Loader: FXC003, "bad")
        with pytest.raises(ValueError):
            os.path.realpath(bad)
        with pytest.raises(ValueError):
            real.real(bad)


def test_a_document_outside_the_root_gets_fxc007_and_a_home(tree: Path, capsys) -> None:
    """--root narrower than the inputs: the document outside it is refused (FXC007), its
    result still has a place in OUTDIR (`_outside/<hash of its path>/NAME`), and the others
    build."""
    (tree / "elsewhere").mkdir()
    shutil.copy(tree / "assets" / "plain.dae", tree / "elsewhere" / "stray.dae")
    rc = main(["build", "assets", "elsewhere/stray.dae", "-o", "out", "--no-cache",
               "--root", "assets"])
    assert rc == 1
    assert "FXC007" in capsys.readouterr().err
    index = json.loads((tree / "out" / fxbuild.INDEX).read_bytes())
    homes = {d["manifest"]: d["status"] for d in index["documents"]}
    (home,) = [h for h in homes if h.startswith("_outside/")]
    assert re.fullmatch(r"_outside/[0-9a-f]{12}/stray\.dae/manifest\.json", home)
    assert homes.pop(home) == "errors"
    assert sorted(homes) == sorted(f"{name}/manifest.json" for name in ALL)
    assert set(homes.values()) <= {"ok", "warnings"}


def test_documents_outside_the_root_of_one_name_get_a_home_each(tree: Path) -> None:
    """`other/a/x.dae` and `other/b/x.dae` outside --root both had `_outside/x.dae/`: one
    manifest written over the other, the index naming that one tree twice. Each has its
    own now, the same from build to build."""
    for folder in ("a", "b"):
        (tree / "other" / folder).mkdir(parents=True)
        shutil.copy(tree / "assets" / "plain.dae", tree / "other" / folder / "x.dae")
    args = ["build", "assets", "other/a/x.dae", "other/b/x.dae", "-o", "out", "--no-cache",
            "--root", "assets"]
    assert main(args) == 1

    def homes() -> dict[str, str]:
        index = json.loads((tree / "out" / fxbuild.INDEX).read_bytes())
        return {d["source"]: d["manifest"] for d in index["documents"]
                if d["manifest"].startswith("_outside/")}

    first = homes()
    assert sorted(first) == ["other/a/x.dae", "other/b/x.dae"]
    assert len(set(first.values())) == 2
    for source, manifest in first.items():
        written = json.loads((tree / "out" / manifest).read_bytes())
        assert [d["source"] for d in written["documents"]] == [source]
    assert main(args) == 1 and homes() == first


def _deps(path: Path) -> list[str]:
    """The dependencies a depfile lists (this writer's one-per-line layout; the empty
    rules after the blank line are the same files, for Make)."""
    lines = path.read_text().split("\n\n")[0].splitlines()[1:]
    return [ln.strip().removesuffix("\\").strip().replace("\\ ", " ") for ln in lines]


def test_compile_depfile_names_what_was_read(tree: Path) -> None:
    assert main(["compile", "assets/toon1.dae", "-o", "o", "--depfile", "o.d",
                 "--no-cache"]) == 0
    assert _deps(tree / "o.d") == ["assets/toon1.dae", "assets/textures/checker.png",
                                   "assets/shaders/outline.vert", "assets/shaders/common.glsl",
                                   "assets/shaders/lighting.glsl"]
    assert (tree / "o.d").read_text().startswith("o/manifest.json:")


def test_a_manifest_that_could_not_be_written_is_not_touched(tree: Path, capsys,
                                                            monkeypatch) -> None:
    """`fxc compile --depfile` bumps its manifest's mtime for Make and Ninja. When the new
    manifest could not be written (a full disk), the old one stays: it was touched all the
    same, so Make took it as newer than the edit it does not reflect, and the summary
    named it as written. Now it keeps its mtime, and FXC117 and the summary say so."""
    from fxc import manifest_stream

    args = ["compile", "assets/wood1.dae", "-o", "o", "--depfile", "o.d", "--no-cache"]
    assert main(args) == 0
    old = tree / "o" / "manifest.json"
    os.utime(old, ns=(1_000_000_000, 1_000_000_000))
    before = old.read_bytes()
    capsys.readouterr()

    def full(self, *a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(manifest_stream.ManifestStream, "finish", full)
    assert main(args) == 1
    err = capsys.readouterr().err.splitlines()
    assert "o/manifest.json: error FXC117: could not write the manifest: No space left on " \
           "device" in err
    assert err[-1].endswith("-> o/manifest.json NOT written (FXC117)")
    assert old.read_bytes() == before and old.stat().st_mtime_ns == 1_000_000_000


@pytest.mark.parametrize("name", ["toon1.dae", "wood2.dae", "plain.dae"])
def test_hermetic_compile_from_depfile_inputs(tree: Path, name: str) -> None:
    """What remote execution (Bazel, Buck2) does: ship only the named inputs, compile."""
    assert main(["compile", f"assets/{name}", "-o", "o", "--depfile", "o.d",
                 "--no-cache"]) == 0
    sandbox = tree / "sandbox"
    for dep in _deps(tree / "o.d"):
        (sandbox / dep).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(dep, sandbox / dep)
    proc = subprocess.run([sys.executable, "-m", "fxc", "compile", f"assets/{name}",
                           "-o", "o", "--depfile", "o.d", "--no-cache"], cwd=sandbox,
                          capture_output=True, env={**os.environ,
                                                    "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stderr.decode()
    assert snapshot(sandbox / "o") .keys() == snapshot(tree / "o").keys()
    for rel, (data, _) in snapshot(tree / "o").items():
        assert (sandbox / "o" / rel).read_bytes() == data, rel
    assert (sandbox / "o.d").read_bytes() == (tree / "o.d").read_bytes()


def test_build_uses_and_fills_the_cache(tree: Path, capsys) -> None:
    glslang.clear_cache()  # what earlier tests compiled in this process is not on disk
    assert main(["build", "assets", "-o", "out", "--cache-dir", "c"]) == 0
    capsys.readouterr()
    glslang.clear_cache()  # as a new process starts: only the cache on disk knows
    assert main(["build", "assets", "-o", "out2", "--cache-dir", "c"]) == 0
    line = rebuilt(capsys)
    assert f"{len(ALL)} rebuilt" in line and " 0 compiled" in line
    assert ", 0 from cache" not in line


def _unreachable_after(argv: list[str]) -> Counter:
    """The objects a build through the command leaves in reference cycles, by type: built
    with the cycle collector off (as `fxc build` runs, `fxbuild.without_cycle_collector`),
    then found by one collection that keeps them to be counted."""
    gc.collect()
    gc.disable()  # so that no collection runs between the build and the count
    try:
        assert main(argv) in (0, 1)
        gc.set_debug(gc.DEBUG_SAVEALL)
        gc.collect()
        return Counter(type(o).__qualname__ for o in gc.garbage)
    finally:
        gc.set_debug(0)
        gc.garbage.clear()
        gc.enable()


def test_a_build_leaves_no_reference_cycles_per_document(tmp_path: Path, monkeypatch,
                                                         capsys) -> None:
    """`fxc build` runs with the cycle collector off: sound only while what it makes for
    a document is freed by reference counting. A cycle per document (a Loader and the
    documents it holds, a closure kept on an object it closes over) would stay until the
    process ends, and a build of thousands of documents would grow by all of them. The
    same documents built once and three times over, in this process (`-j 1`): the build
    tree (includes, images, profile_GLSL) and the diagnostics corpus (documents with
    errors, refused and broken ones). After the larger build a collection must find
    fewer than one more object per extra document (measured: the same number), which any
    cycle made per document would exceed."""
    monkeypatch.chdir(tmp_path)
    docs = sorted((REPO / "tests" / "data" / "diagnostics").glob("*.dae"))
    for name, copies in (("once", 1), ("thrice", 3)):
        for k in range(copies):
            make_tree(tmp_path / name / f"c{k}")
            shutil.copytree(REPO / "tests" / "data" / "diagnostics",
                            tmp_path / name / f"c{k}" / "diagnostics")
    per_copy = len(ALL) + len(docs)
    common = ["-j", "1", "--no-cache", "--root", "."]
    _unreachable_after(["build", "once", "-o", "warm", *common])  # first-use objects
    once = _unreachable_after(["build", "once", "-o", "out1", *common])
    thrice = _unreachable_after(["build", "thrice", "-o", "out3", *common])
    capsys.readouterr()
    grown = thrice - once
    assert sum(grown.values()) < 2 * per_copy, (grown, once)


def test_python_api_build(tree: Path) -> None:
    result = fxc.build_assets(["assets"], "api-out")
    assert result.ok and len(result.documents) == len(ALL)
    assert all(d.rebuilt for d in result.documents)
    why: list[tuple[str, str]] = []
    again = fxc.build_assets(["assets"], "api-out", explain=lambda *told: why.append(told))
    assert not any(d.rebuilt for d in again.documents) and again.compiled == 0 and not why
    (tree / "assets" / "plain.dae").write_text(
        (tree / "assets" / "plain.dae").read_text() + "<!-- edited -->\n")
    fxc.build_assets(["assets"], "api-out", explain=lambda *told: why.append(told))
    assert why == [("assets/plain.dae", "the document changed")]


def test_a_second_build_of_one_outdir_waits_for_the_first(tree: Path) -> None:
    """Two builds into one OUTDIR at once left manifests naming shaders the other had
    pruned (one `--target vulkan`, one of all targets: 12-1,194 of the CTS's 4,656 in 3
    of 4 tries); now the second says why it waits, writes nothing meanwhile, then builds."""
    from fxc.build import outdir_lock

    (tree / "out").mkdir()
    with outdir_lock.exclusive(tree / "out") as waited:  # the first build, holding OUTDIR
        assert not waited
        proc = subprocess.Popen([sys.executable, "-m", "fxc", "build", "assets", "-o", "out",
                                 "--no-cache"], stderr=subprocess.PIPE, text=True,
                                stdout=subprocess.DEVNULL,
                                env={**os.environ, "PYTHONPATH": str(REPO)})
        assert proc.stderr is not None
        line = proc.stderr.readline()  # '' at its end: it did not wait
        assert line == ("fxc build: waiting for another build of out to finish (it holds "
                        f"out/{outdir_lock.LOCK})\n")
        assert proc.poll() is None
        assert sorted(p.name for p in (tree / "out").iterdir()) == [outdir_lock.LOCK]
    rest = proc.stderr.read()
    assert proc.wait() == 0, rest
    index = json.loads((tree / "out" / fxbuild.INDEX).read_text())["documents"]
    assert len(index) == len(ALL)
    assert f"({len(ALL)} rebuilt, 0 up to date)" in rest.splitlines()[-1]


def test_a_build_through_the_api_waits_for_one_on_another_thread(tree: Path) -> None:
    """The lock is the open file's (flock), not the process's: a pipeline building one
    OUTDIR from two threads gets one build after the other, and the second, finding the
    first's trees, rebuilds nothing."""
    import threading

    from fxc.build import outdir_lock

    first = fxc.build_assets(["assets"], "api-out")
    (tree / "assets" / ALL[0]).write_bytes((tree / "assets" / ALL[0]).read_bytes() + b" ")
    waited = threading.Event()
    results = []

    def second() -> None:
        results.append(fxbuild.build(find_inputs(["assets"], skip="api-out"),
                                     Path("api-out"), tree, waiting=waited.set))

    with outdir_lock.exclusive(tree / "api-out"):
        thread = threading.Thread(target=second)
        thread.start()
        while thread.is_alive() and not waited.is_set():  # no time limit: it waits or ends
            waited.wait(0.01)
        assert waited.is_set() and thread.is_alive() and not results
    thread.join()
    (result,) = results
    assert first.ok and result.ok
    assert [d.source for d in result.documents if d.rebuilt] == [f"assets/{ALL[0]}"]


def test_progress_on_a_terminal_is_one_line(tree: Path) -> None:
    import pty

    leader, follower = pty.openpty()
    proc = subprocess.run([sys.executable, "-m", "fxc", "build", "assets", "-o", "tty",
                           "--no-cache"], stderr=follower, stdout=subprocess.DEVNULL,
                          env={**os.environ, "PYTHONPATH": str(REPO)}, timeout=300)
    os.close(follower)
    chunks = []
    while True:
        try:
            data = os.read(leader, 65536)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    os.close(leader)
    text = b"".join(chunks).decode()
    assert proc.returncode == 0
    assert f"[1/{len(ALL)}]" in text and "\r" in text and "doc/s" in text
    assert text.rstrip().splitlines()[-1].lstrip("\r ").startswith("fxc build:")


def test_progress_on_a_terminal_is_redrawn_ten_times_a_second_at_most() -> None:
    """Redrawn at every document, the line cost a no-change build of 5,136 documents on a
    terminal 0.3 s of its 0.8 (piped: 0.52 s) and wrote 1.3 MB there. The first document
    is shown at once, then a redraw at most every `redraw` seconds."""
    from fxc.build import cli as build_cli
    from fxc.progress import TTY_EVERY

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    doc = fxbuild.DocumentResult("a.dae", "a.dae/manifest.json", True, 1, (), ())
    for redraw, drawn in ((3600.0, ["[1/5]"]), (0.0, [f"[{k}/5]" for k in range(1, 6)])):
        stream = Terminal()
        progress = build_cli._Progress(stream, redraw=redraw)
        for k in range(1, 6):
            progress(k, 5, doc)
        assert [part.split()[0] for part in stream.getvalue().split("\r") if part] == drawn
    assert build_cli._Progress(Terminal()).redraw == TTY_EVERY > 0  # the default


def test_progress_elsewhere_is_a_plain_line_now_and_then(tree: Path, capsys,
                                                         monkeypatch) -> None:
    """Not on a terminal (a CI log): a plain line with the counts at most every
    PLAIN_EVERY seconds, none for the last document (the summary follows), none at all in a
    build shorter than that."""
    from fxc import progress
    from fxc.build import cli as build_cli

    monkeypatch.setattr(progress, "PLAIN_EVERY", 3600.0)  # a build shorter than that
    run_build()
    quiet = capsys.readouterr().err.splitlines()
    assert not any("doc/s" in line for line in quiet) and quiet[-1].startswith("fxc build:")
    monkeypatch.setattr(progress, "PLAIN_EVERY", 0.0)  # a line at every document
    assert main(["build", "assets", "-o", "out2", "--no-cache", "-j", "1"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "doc/s" in line]
    n = len(ALL)
    assert [line.split()[2] for line in lines] == [f"[{k}/{n}]" for k in range(1, n)]
    assert all(line.startswith("fxc build: [") and "\r" not in line and " rebuilt  assets/"
               in line for line in lines), lines
    stream = io.StringIO()  # the same, driven by hand: `every` apart
    progress = build_cli._Progress(stream, every=3600.0)
    doc = fxbuild.DocumentResult("a.dae", "a.dae/manifest.json", True, 1, (), ())
    for k in range(1, 4):
        progress(k, 5, doc)
    assert stream.getvalue() == ""


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_progress_reader_that_goes_away_does_not_stop_the_build(tree: Path,
                                                                  monkeypatch, jobs) -> None:
    """stderr's reader gone mid-build (`fxc build ... 2>&1 | head` on a build that prints
    progress lines): the progress stops and the build goes on to its end, index and all.
    With workers the broken pipe stopped the build where it was, nothing indexed (exit
    status 1, its message written to the reader that was gone); in the build's own
    process it cost each document a second build."""
    from fxc import progress
    from fxc.build import workers

    monkeypatch.setattr(workers, "MIN_DOCUMENTS", 1)  # -j 2: workers even for five
    monkeypatch.setattr(progress, "PLAIN_EVERY", 0.0)  # a progress line at every document
    read, write = os.pipe()
    os.close(read)  # the reader went away: every write is EPIPE (Python ignores SIGPIPE)
    broken = os.fdopen(write, "w")
    original = sys.stderr
    monkeypatch.setattr(sys, "stderr", broken)
    try:
        assert main(["build", "assets", "-o", "out", "--no-cache", "-j", jobs]) == 0
    finally:
        monkeypatch.setattr(sys, "stderr", original)
        try:
            broken.close()
        except OSError:
            pass
    index = json.loads((tree / "out" / fxbuild.INDEX).read_bytes())
    assert sorted(d["source"] for d in index["documents"]) == sorted(f"assets/{n}" for n in ALL)
    assert all((tree / "out" / "assets" / n / fxbuild.STATE).is_file() for n in ALL)


@pytest.mark.parametrize("output", ["shader", "manifest.json", "manifest.json.d",
                                    "shaders"])
def test_a_deleted_output_is_written_again(tree: Path, capsys, output: str) -> None:
    run_build()
    folder = tree / "out" / "assets" / "wood1.dae"
    gone = next((folder / "shaders").iterdir()) if output == "shader" else folder / output
    data = snapshot(folder)
    if gone.is_dir():
        shutil.rmtree(gone)
    else:
        gone.unlink()
    run_build()
    assert "1 rebuilt" in rebuilt(capsys)

    def outputs(snap: dict) -> dict:  # the state says when it was taken: not an output
        return {k: v[0] for k, v in snap.items() if k != fxbuild.STATE}

    assert outputs(snapshot(folder)) == outputs(data)


def test_a_deleted_document_loses_its_tree(tree: Path) -> None:
    run_build()
    (tree / "assets" / "wood2.dae").unlink()
    run_build()
    assert not (tree / "out" / "assets" / "wood2.dae").exists()
    index = json.loads((tree / "out" / "index.json").read_bytes())
    assert "assets/wood2.dae" not in [d["source"] for d in index["documents"]]
    # a build of a part of the tree keeps the other documents' outputs
    assert main(["build", "assets/plain.dae", "-o", "out", "--no-cache"]) == 0
    assert (tree / "out" / "assets" / "wood1.dae" / "manifest.json").is_file()


def test_a_deleted_documents_tree_leaves_no_empty_folders(tree: Path) -> None:
    """A document deep in the assets takes its tree's folders with it, up to the first
    that still holds something (the folders of the path below the root were left, empty)."""
    deep = tree / "assets" / "props" / "crates"
    deep.mkdir(parents=True)
    shutil.copy(tree / "assets" / "plain.dae", deep / "crate.dae")
    run_build()
    assert (tree / "out" / "assets" / "props" / "crates" / "crate.dae" / "manifest.json").is_file()
    shutil.rmtree(tree / "assets" / "props")
    run_build()
    assert not (tree / "out" / "assets" / "props").exists()
    assert (tree / "out" / "assets" / "plain.dae" / "manifest.json").is_file()


def test_a_moved_asset_root_moves_the_trees_and_says_so(tree: Path, capsys) -> None:
    """The same build from another folder has another default asset root, so every tree's
    path moved (OUTDIR/assets/wood1.dae/ becomes OUTDIR/wood1.dae/): the trees at the old
    paths were left beside the new ones, stale and in no index, for ever. They are removed,
    and one warning says why everything was built again."""
    assert run_build() == 0
    old = snapshot(tree / "out" / "assets" / "wood1.dae")
    capsys.readouterr()
    assert run_build("--root", "assets") == 0
    err = capsys.readouterr().err
    moved = [line for line in err.splitlines() if "FXC092" in line]
    assert len(moved) == 1, err
    assert moved[0].startswith("out: warning FXC092: 5 document tree(s) moved")
    assert f"root is {tree / 'assets'}, the build that made them had {tree} " in moved[0]
    assert "(5 rebuilt, 0 up to date)" in err
    assert not (tree / "out" / "assets").exists()  # no tree there, nor an empty folder
    assert _recorded(tree) == set(ALL)
    index = json.loads((tree / "out" / "index.json").read_bytes())
    assert sorted(d["source"] for d in index["documents"]) == sorted(ALL)
    new = snapshot(tree / "out" / "wood1.dae")  # the same shaders (the manifest names
    # the document by its path below the root)
    assert {k: v[0] for k, v in new.items() if k.startswith("shaders/")} \
        == {k: v[0] for k, v in old.items() if k.startswith("shaders/")} != {}
    assert run_build("--root", "assets") == 0  # one layout now: nothing to move, or build
    err = capsys.readouterr().err
    assert "FXC092" not in err and "(0 rebuilt, 5 up to date)" in err


def test_a_partial_build_under_another_root_moves_only_its_own_trees(tree: Path,
                                                                      capsys) -> None:
    """A tree moves only for a document the build took: a partial build under the new root
    keeps the other documents' trees where they are, as any partial build does."""
    assert run_build() == 0
    assert main(["build", "assets/plain.dae", "--root", "assets", "-o", "out",
                 "--no-cache"]) == 0
    assert "FXC092: 1 document tree(s) moved" in capsys.readouterr().err
    assert (tree / "out" / "plain.dae" / "manifest.json").is_file()
    assert not (tree / "out" / "assets" / "plain.dae").exists()
    for name in ALL[:-1]:
        assert (tree / "out" / "assets" / name / "manifest.json").is_file()


def test_explain_says_why_each_document_is_built(tree: Path, capsys) -> None:
    """`--explain` (ninja -d explain, make --debug=b): "why did it rebuild everything?"
    answered per document, before it is built: the first reason in the order a build
    checks them, and nothing for a document up to date."""
    def explained(*extra: str) -> dict[str, str]:
        assert main(["build", "assets", "-o", "out", "--no-cache", "--explain", *extra]) == 0
        lines = [line for line in capsys.readouterr().err.splitlines()
                 if line.startswith("fxc build: explain: ")]
        return dict(line[len("fxc build: explain: "):].split(": ", 1) for line in lines)

    docs = [f"assets/{n}" for n in ALL]
    assert explained() == dict.fromkeys(docs, "no state: not built before (or its state "
                                              "is damaged, or an older fxc's)")
    assert explained() == {}  # up to date: nothing to say
    include = tree / "assets" / "shaders" / "common.glsl"
    include.write_text(include.read_text() + "\n// edited\n")
    assert explained() == {f"assets/{n}": "assets/shaders/common.glsl changed"
                           for n in INCLUDE_USERS}
    (tree / "assets" / "textures" / "wood.png").unlink()
    (tree / "assets" / "plain.dae").write_text(
        (tree / "assets" / "plain.dae").read_text() + "<!-- edited -->\n")
    (tree / "out" / "assets" / ALL[0] / "manifest.json.d").unlink()
    assert explained() == {"assets/wood1.dae": "assets/textures/wood.png is gone",
                           "assets/wood2.dae": "assets/textures/wood.png is gone",
                           "assets/plain.dae": "the document changed",
                           f"assets/{ALL[0]}": "its output manifest.json.d was deleted"}
    assert explained("--target", "vulkan") == dict.fromkeys(
        docs, "the targets changed (glsl, gles2, vulkan -> vulkan)")
    shutil.copy(tree / "assets" / "textures" / "checker.png",
                tree / "assets" / "textures" / "wood.png")
    assert explained("--target", "vulkan") == {
        "assets/wood1.dae": "assets/textures/wood.png appeared (it was missing)",
        "assets/wood2.dae": "assets/textures/wood.png appeared (it was missing)"}
    assert explained("--target", "vulkan", "--limit", "include_depth=9") == dict.fromkeys(
        docs, "the limits changed")
    assert set(fxbuild._config(tree, ["glsl"])) == set(fxbuild._CONFIG_NAMES)  # each named


def test_a_broken_link_and_a_fifo_in_an_asset_folder_are_errors(tree: Path, capsys) -> None:
    """A folder's walk skipped a `.dae` link whose target was moved, and a FIFO, without a
    word: the build said nothing was wrong and built nothing for them. Now each is an input
    the Loader refuses, saying what stands there (the FIFO is not opened, which would wait
    for a writer); the other documents build; a second build tries them again and
    `--explain` says why (it said "its tree holds another document's outputs")."""
    (tree / "assets" / "moved.dae").symlink_to("gone/moved.dae")
    os.mkfifo(tree / "assets" / "pipe.dae")
    assert run_build("--explain") == 1
    err = capsys.readouterr().err
    assert "assets/moved.dae: error FXC003: a link to gone/moved.dae, which does not " \
        "exist" in err
    assert "assets/pipe.dae: error FXC003: is a FIFO, not a .dae or .zae file" in err
    assert f"{len(ALL) + 2} document(s) ({len(ALL) + 2} rebuilt" in err
    assert run_build("--explain") == 1
    why = ("it could not be read when last built (not there, not a file, or outside the "
           "asset root)")
    err = capsys.readouterr().err
    assert f"explain: assets/pipe.dae: {why}" in err and "explain: assets/gone/moved.dae: " \
        f"{why}" in err and "(2 rebuilt" in err


def test_a_dry_run_says_what_the_build_would_do_and_writes_nothing(tree: Path,
                                                                   capsys) -> None:
    """`fxc build -n` (ninja -n, make -q): each document a build would read again, with
    `--explain`'s reason, and each tree it would remove; exit 1 while OUTDIR is not up to
    date, 0 once it is; no OUTDIR made, no file in it touched. What it lists is what the
    next build then builds, and the API's `plan_build` says the same."""
    def dry() -> tuple[int, list[str]]:
        rc = main(["build", "assets", "-o", "out", "--no-cache", "-n"])
        return rc, capsys.readouterr().err.splitlines()

    rc, lines = dry()
    assert rc == 1 and not (tree / "out").exists()
    assert lines[-1] == (f"fxc build: dry run: {len(ALL)} of {len(ALL)} document(s) would be "
                         "built, 0 tree(s) removed, 0 refused; nothing was written")
    assert run_build() == 0
    capsys.readouterr()
    assert dry() == (0, ["fxc build: dry run: 0 of 5 document(s) would be built, 0 tree(s) "
                         "removed, 0 refused; nothing was written"])
    include = tree / "assets" / "shaders" / "common.glsl"
    include.write_text(include.read_text() + "\n// edited\n")
    (tree / "assets" / "plain.dae").unlink()
    before = snapshot(tree / "out")
    rc, lines = dry()
    assert rc == 1 and snapshot(tree / "out") == before
    assert lines == [*(f"fxc build: would build: assets/{n}: assets/shaders/common.glsl "
                       "changed" for n in INCLUDE_USERS),
                     "fxc build: would remove: out/assets/plain.dae/ (its document "
                     "assets/plain.dae is gone)",
                     "fxc build: dry run: 2 of 4 document(s) would be built, 1 tree(s) "
                     "removed, 0 refused; nothing was written"]
    plan = fxc.plan_build("assets", "out")
    assert [s for s, _why in plan.stale] == [f"assets/{n}" for n in INCLUDE_USERS]
    assert not plan.up_to_date and plan.removed == (
        ("out/assets/plain.dae", "its document assets/plain.dae is gone"),)
    assert main(["build", "assets", "-o", "out", "--no-cache", "--explain"]) == 0
    built = [ln.split(": ")[2] for ln in capsys.readouterr().err.splitlines()
             if ln.startswith("fxc build: explain: ")]
    assert built == [s for s, _why in plan.stale]
    assert not (tree / "out" / "assets" / "plain.dae").exists()
    assert dry()[0] == 0 and fxc.plan_build("assets", "out").up_to_date


def test_a_build_counts_its_own_compiles_not_another_threads(tree: Path) -> None:
    """A build's "N compiled, M from cache" were the process's counters read before and
    after it: a pipeline compiling in another thread meanwhile (`fxc.work_counts`) added
    its stages to them."""
    import threading

    glslang.clear_cache()
    alone = fxc.build_assets("assets", "alone", jobs=1)
    assert alone.compiled > 0
    stop, compiled = threading.Event(), []

    def other_pipeline() -> None:
        while not stop.is_set():  # a new text each time: compiled, never found
            glslang.check_glsl(f"#version 330\nvoid main() {{ float x{len(compiled)}; }}\n",
                               "frag", "glsl")
            compiled.append(1)

    thread = threading.Thread(target=other_pipeline)
    thread.start()
    try:
        while not compiled:
            time.sleep(0.01)
        glslang.clear_cache()
        before = len(compiled)
        together = fxc.build_assets("assets", "together", jobs=1)
        assert len(compiled) > before  # the other thread compiled while the build ran
    finally:
        stop.set()
        thread.join()
    assert (together.compiled, together.from_cache) == (alone.compiled, alone.from_cache)


def test_a_second_build_in_one_process_counts_what_it_had_in_memory(tree: Path) -> None:
    """A pipeline that builds again (a watch loop, a second OUTDIR) has its stages in
    memory already: its summary said "0 compiled, 0 from cache" for every document it
    built. Those now count as from the cache, once per stage, as a build from a persistent
    cache counts them."""
    glslang.clear_cache()
    first = fxc.build_assets("assets", "first", jobs=1)
    assert first.compiled > 0 and first.from_cache == 0
    again = fxc.build_assets("assets", "again", jobs=1)
    assert sum(d.rebuilt for d in again.documents) == len(ALL)
    assert (again.compiled, again.from_cache) == (0, first.compiled)
    with_disk = fxc.build_assets("assets", "disk", jobs=1, cache_dir=tree / "cache")
    assert (with_disk.compiled, with_disk.from_cache) == (0, first.compiled)


def test_a_whole_build_depfile_names_every_file_and_folder(tree: Path) -> None:
    """`--depfile` (`fxc.build.build_depfile`): OUTDIR/index.json depends on every file a
    document read, each once, then on every folder walked; the documents up to date
    (their states read by the scan) and those rebuilt alike, the index touched."""
    (tree / "assets" / "empty").mkdir()
    result = fxc.build_assets("assets", "out", depfile="out/index.json.d", jobs=1)
    assert result.ok
    text = (tree / "out" / "index.json.d").read_text()
    head = text.split("\n\n")[0].splitlines()
    assert head[0] == "out/index.json: \\"
    named = [line.strip(" \\") for line in head[1:]]
    files = [*(f"assets/{n}" for n in ALL), "assets/textures/checker.png",
             "assets/textures/wood.png",
             *(f"assets/shaders/{n}" for n in ("common.glsl", "lighting.glsl", "outline.vert"))]
    folders = {"assets", "assets/shaders", "assets/textures", "assets/empty"}
    assert len(named) == len(set(named))
    assert set(named[:-4]) == set(files) and set(named[-4:]) == folders, named  # files first
    assert named[0] == f"assets/{min(ALL)}" and named[-4] == "assets"  # input, walk order
    index = (tree / "out" / "index.json").stat().st_mtime_ns
    plain = tree / "assets" / "plain.dae"
    plain.write_text(plain.read_text() + "<!-- edited -->\n")
    again = fxc.build_assets("assets", "out", depfile="out/index.json.d", jobs=1)
    assert sum(d.rebuilt for d in again.documents) == 1
    assert (tree / "out" / "index.json.d").read_text() == text
    assert (tree / "out" / "index.json").stat().st_mtime_ns > index  # same bytes, touched


def test_two_documents_never_share_a_tree(tree: Path, capsys,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """`chars/hero.dae` and `props/hero.dae`, each built alone from its own folder (a
    script building one document at a time), both mapped to OUTDIR/hero.dae/: the second
    replaced the first's tree without a word, and each build of one undid the other's.
    Now the later one is not built (FXC093, the rest of the batch is), the first tree
    stays as it was, and a place is taken over only from a document that is gone or has
    the same bytes."""
    from build_tree import common_doc

    for kind, colour in (("chars", "0.9 0.1 0.1"), ("props", "0.1 0.9 0.1")):
        (tree / kind).mkdir()
        (tree / kind / "hero.dae").write_text(common_doc(colour, None))
    shutil.copy(tree / "assets" / "plain.dae", tree / "props" / "box.dae")
    out = tree / "out"

    def build_in(folder: str, *docs: str) -> int:
        monkeypatch.chdir(tree / folder)
        return main(["build", *docs, "-o", "../out", "--no-cache"])

    def built_from() -> str:
        return json.loads((out / "hero.dae" / fxbuild.STATE).read_bytes())["deps"][0]["path"]

    assert build_in("chars", "hero.dae") == 0
    first = snapshot(out / "hero.dae")
    capsys.readouterr()
    assert build_in("props", "hero.dae", "box.dae") == 1
    err = capsys.readouterr().err
    clash = [line for line in err.splitlines() if "FXC093" in line]
    assert clash == [f"hero.dae: error FXC093: not built: its tree ../out/hero.dae/ holds "
                     f"another document's outputs, {tree / 'chars' / 'hero.dae'}'s (built "
                     f"with asset root {tree / 'chars'}; this build's is {tree / 'props'}), "
                     "and two documents cannot share one; build both under one asset root "
                     f"that holds them (--root {tree}), or into another OUTDIR"], err
    assert "(1 rebuilt, 0 up to date, 1 not built)" in err
    assert snapshot(out / "hero.dae") == first  # not a byte, not a time changed
    assert (out / "box.dae" / "manifest.json").is_file()  # the rest of the batch: built
    index = {d["source"]: d for d in json.loads((out / "index.json").read_bytes())["documents"]}
    assert index["hero.dae"]["status"] == "errors" and index["box.dae"]["status"] == "ok"
    assert index["hero.dae"]["manifest"] is None  # the manifest there is the other's
    assert build_in("props", "hero.dae") == 1  # every time, and the first stays up to date
    assert build_in("chars", "hero.dae") == 0 and snapshot(out / "hero.dae") == first
    assert "(0 rebuilt, 1 up to date)" in capsys.readouterr().err
    # the same bytes (the same asset in another checkout) take the place over
    shutil.copy(tree / "chars" / "hero.dae", tree / "props" / "hero.dae")
    assert build_in("props", "hero.dae") == 0
    assert "FXC093" not in capsys.readouterr().err
    assert built_from() == str(tree / "props" / "hero.dae")
    # ... and so does a document where the other is gone
    (tree / "chars" / "hero.dae").write_text(common_doc("0.2 0.2 0.9", None))
    assert build_in("chars", "hero.dae") == 1  # props' tree is there now
    (tree / "props" / "hero.dae").unlink()
    assert build_in("chars", "hero.dae") == 0
    assert built_from() == str(tree / "chars" / "hero.dae")


def _recorded(tree: Path) -> set[str]:
    from fxc.build import trees

    recorded = trees.read(tree / "out")
    assert recorded is not None
    return recorded


def test_a_no_change_build_finds_the_trees_without_walking_outdir(
        tree: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The trees builds made are recorded (`fxc.build.trees`): a third of a no-change
    build of 5,136 documents was the walk of OUTDIR that found them."""
    from fxc.build import trees

    run_build()
    walked = trees.walk(tree / "out", fxbuild.STATE)
    assert walked == {f"assets/{n}" for n in ALL} == _recorded(tree)

    def no_walk(*_args):
        raise AssertionError("OUTDIR walked")

    monkeypatch.setattr(trees, "walk", no_walk)
    before = (tree / "out" / trees.RECORD).stat().st_mtime_ns
    assert run_build() == 0
    (tree / "assets" / "wood2.dae").unlink()  # a deleted document is still found
    assert run_build() == 0
    assert not (tree / "out" / "assets" / "wood2.dae").exists()
    assert _recorded(tree) == {f"assets/{n}" for n in ALL if n != "wood2.dae"}
    assert (tree / "out" / trees.RECORD).stat().st_mtime_ns != before


def test_an_outdir_without_the_record_is_walked_once(tree: Path) -> None:
    """An OUTDIR an older fxc built (or one copied without its hidden files)."""
    from fxc.build import trees

    run_build()
    (tree / "out" / trees.RECORD).unlink()
    (tree / "assets" / "plain.dae").unlink()
    assert run_build() == 0
    assert not (tree / "out" / "assets" / "plain.dae").exists()
    assert _recorded(tree) == {f"assets/{n}" for n in ALL if n != "plain.dae"}


def test_a_partial_builds_trees_are_recorded_for_the_next_build(tree: Path) -> None:
    """The record is the union over the builds into OUTDIR: a tree a partial build made
    is forgotten by a later build once its document is gone."""
    assert main(["build", "assets/wood1.dae", "-o", "out", "--no-cache"]) == 0
    assert main(["build", "assets/plain.dae", "-o", "out", "--no-cache"]) == 0
    assert _recorded(tree) == {"assets/wood1.dae", "assets/plain.dae"}
    (tree / "assets" / "wood1.dae").unlink()
    assert main(["build", "assets/plain.dae", "-o", "out", "--no-cache"]) == 0
    assert not (tree / "out" / "assets" / "wood1.dae").exists()
    assert _recorded(tree) == {"assets/plain.dae"}
    shutil.rmtree(tree / "out" / "assets" / "plain.dae")  # removed by hand: no longer a tree
    assert main(["build", "assets/wood2.dae", "-o", "out", "--no-cache"]) == 0
    assert _recorded(tree) == {"assets/wood2.dae"}
    state = tree / "out" / "assets" / "wood2.dae" / fxbuild.STATE  # another fxc's state:
    state.write_text('{"version": 99}')  # still a tree, whose source it can say next time
    assert main(["build", "assets/toon1.dae", "-o", "out", "--no-cache"]) == 0
    assert _recorded(tree) == {"assets/wood2.dae", "assets/toon1.dae"}


def test_the_record_lists_a_builds_trees_before_it_writes_them(
        tree: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Written ahead: a build killed part-way has recorded every tree it may have made,
    so none is left behind unknown when its document goes."""
    seen = []
    original = fxbuild._build_here

    def building(stale, *args):
        seen.append((_recorded(tree), {s.rel for s in stale}))
        return original(stale, *args)

    monkeypatch.setattr(fxbuild, "_build_here", building)
    assert run_build("-j", "1") == 0
    ((recorded, stale),) = seen
    assert stale == {f"assets/{n}" for n in ALL} and stale <= recorded


def test_a_poisoned_outdir_cannot_make_a_build_delete_outside_it(tree: Path) -> None:
    """OUTDIR restored from a CI cache that an untrusted change could fill: a state whose
    outputs climb out of its tree, a record naming a folder above OUTDIR or reached
    through a link, each with a state whose source is gone. A build removed what they
    named (`../../../victim.txt` was unlinked); now only a tree's own files go."""
    from fxc.build import trees

    run_build()
    out = tree / "out"
    victim = tree / "victim.txt"
    victim.write_text("keep me")
    state_path = out / "assets" / "wood2.dae" / fxbuild.STATE
    state = json.loads(state_path.read_text())
    state["outputs"] = [*state["outputs"], "../../../victim.txt", "shaders/../../../victim.txt"]
    state_path.write_text(json.dumps(state))
    (tree / "assets" / "wood2.dae").unlink()
    outside = []
    for name in ("above", "linked"):  # a folder above OUTDIR with a state fxc would act on
        folder = tree / name
        folder.mkdir()
        (folder / "manifest.json").write_text("{}")
        (folder / fxbuild.STATE).write_text(json.dumps(
            {**state, "deps": [{**state["deps"][0], "path": str(tree / "gone.dae")}],
             "outputs": []}))
        outside.append(folder / "manifest.json")
    (out / "link").symlink_to(tree / "linked")
    trees.write(out, {*_recorded(tree), "../above", "link"})
    assert run_build() == 0
    assert victim.read_text() == "keep me"
    assert all(m.exists() for m in outside)
    assert not (out / "assets" / "wood2.dae").exists()  # its own files did go
    assert _recorded(tree) == {f"assets/{n}" for n in ALL if n != "wood2.dae"}


def test_a_poisoned_state_cannot_put_escape_sequences_on_the_terminal(tree: Path,
                                                                      capsys) -> None:
    """An up-to-date document's diagnostics are replayed from its state: one restored from
    a cache others could fill wrote ESC sequences (a window title, a cleared screen) to
    the user's terminal raw; they come out as \\xNN, as a document's own names do."""
    run_build()
    capsys.readouterr()
    state_path = tree / "out" / "assets" / "plain.dae" / fxbuild.STATE
    state = json.loads(state_path.read_text())
    state["diagnostics"] = [{"severity": "warning", "code": "FXC113", "line": 1,
                             "message": "m \x1b]0;pwned\x07 \x1b[31mred",
                             "file": "assets/x\x1b[2J.dae"}]
    state_path.write_text(json.dumps(state))
    assert run_build() == 0
    err = capsys.readouterr().err
    assert "\x1b" not in err and "\x07" not in err
    assert "assets/x\\x1b[2J.dae:1: warning FXC113: m \\x1b]0;pwned\\x07 \\x1b[31mred" in err


@pytest.mark.parametrize("damage", [
    {"diagnostics": [{}]}, {"diagnostics": 5}, {"deps": [{"path": 1}]}, {"materials": "x"},
    {"outputs": [None]}, {"config": {"root": 5}}, {"retry": "no"}])
def test_a_damaged_state_costs_its_document_a_build_not_the_batch(tree: Path, capsys,
                                                                  damage: dict) -> None:
    """A state of this fxc's version but not its shape (a disk, a hand edit, an OUTDIR
    restored from a cache others could fill) made the whole build an internal error
    (`diagnostics: [{}]`: KeyError, exit 3, nothing indexed); now that document is built
    again and the others stay up to date."""
    run_build()
    capsys.readouterr()
    state_path = tree / "out" / "assets" / "plain.dae" / fxbuild.STATE
    state_path.write_text(json.dumps({**json.loads(state_path.read_text()), **damage}))
    assert run_build() == 0
    assert f"(1 rebuilt, {len(ALL) - 1} up to date)" in rebuilt(capsys)
    assert json.loads(state_path.read_text())["version"] == fxbuild.STATE_VERSION


def test_other_limits_rebuild(tree: Path, capsys) -> None:
    run_build()
    capsys.readouterr()
    run_build("--limit", "include_depth=32")
    assert f"{len(ALL)} rebuilt" in rebuilt(capsys)


def test_a_limit_on_how_fxc_works_rebuilds_nothing(tree: Path, capsys) -> None:
    """render_worker_bytes bounds a preview's worker, not what a document yields: a build
    script that passes one --limit list to every command does not rebuild for it."""
    from fxc.limits import NAMES, NOT_IN_OUTPUTS

    assert NOT_IN_OUTPUTS <= set(NAMES)
    run_build()
    capsys.readouterr()
    run_build("--limit", "render_worker_bytes=2GiB")
    assert "(0 rebuilt" in rebuilt(capsys)
    run_build("--limit", "render_worker_bytes=2GiB,include_depth=32")
    assert f"({len(ALL)} rebuilt" in rebuilt(capsys)


def test_stale_documents_are_compiled_without_their_parse_trees(tree: Path) -> None:
    """A build compiles a group of documents at once; each document's Loader keeps what
    it found (the depfile's input) but lets the parse trees go once it is resolved, so a
    group of many small documents does not hold them all (CTS corpus: 188 -> 88 MiB)."""
    docs = sorted((tree / "assets").rglob("*.dae"))
    stale = [fxbuild.Stale(k, p, p.name, p.resolve()) for k, p in enumerate(docs)]
    pending: dict = {}
    root = (tree / "assets").resolve()
    items = list(fxbuild._read_stale(stale, root, pending, fxbuild.RealPaths()))
    assert len(items) == len(docs) == len(pending) and any(it[2] for it in items)
    for p in pending.values():
        assert not p.loader._docs and not p.loader._parsed
        assert Path(os.path.realpath(p.stale.path)) in p.loader.found
        # the build's cached realpath finds what a Loader with os.path.realpath finds
        plain = Loader(root)
        resolve_file(plain, p.stale.path)
        assert list(plain.found) == list(p.loader.found) and plain.found
        assert list(plain.missing) == list(p.loader.missing)
        assert plain.diagnostics == p.loader.diagnostics


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_outputs_take_their_mode_from_the_umask(tree: Path, umask: int) -> None:
    """As a compiler's or `cp`'s do: 0666 less the umask (fxc made every file 0644, and
    the temporaries it renamed into place 0600)."""
    old = os.umask(umask)
    try:
        assert run_build() == 0
    finally:
        os.umask(old)
    files = [p for p in (tree / "out").rglob("*") if p.is_file()]
    assert len(files) > len(ALL) * 3  # manifests, depfiles, states, shaders, the index
    assert {p.stat().st_mode & 0o777 for p in files} == {0o666 & ~umask}
