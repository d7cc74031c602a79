"""`fxc inspect` as a user runs it: the installed console script, exit codes, JSON shape."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from corpus import all_documents, corpus_dir
from docs import write

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((REPO / "examples").glob("*.dae"))


def fxc(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-m", "fxc", *args], capture_output=True,
                          text=True, cwd=cwd or REPO, env=env, check=False)


def test_examples_inspect_json():
    assert len(EXAMPLES) >= 2, "examples/ should hold a 1.4.1 and a 1.5.0 document"
    r = fxc("inspect", "--json", *[str(p.relative_to(REPO)) for p in EXAMPLES])
    assert r.returncode == 0, r.stdout + r.stderr
    data = json.loads(r.stdout)
    versions = {d["collada_version"] for d in data["documents"]}
    assert versions == {"1.4.1", "1.5.0"}
    for d in data["documents"]:
        assert d["materials"], d["source"]
        assert not d["source"].startswith("/")
        kinds = {ch["kind"] for m in d["materials"] for ch in m.get("channels", {}).values()}
        assert kinds >= {"color", "texture"}
        for img in d["images"]:
            assert img["exists"], img
        for m in d["materials"]:
            for ch in m.get("channels", {}).values():
                assert ch["origin"]["file"] == d["source"] and ch["origin"]["line"] > 0


def test_text_output_names_materials():
    r = fxc("inspect", str(EXAMPLES[0].relative_to(REPO)))
    assert r.returncode == 0, r.stderr
    assert "material" in r.stdout and "diffuse" in r.stdout


def test_exit_codes(tmp_path):
    ok = write(tmp_path, "")
    bad = tmp_path / "bad.dae"
    bad.write_text("<COLLADA><unclosed></COLLADA>")
    r = fxc("inspect", "--json", str(ok), str(bad), cwd=tmp_path)
    assert r.returncode == 1
    docs = json.loads(r.stdout)["documents"]
    assert [d["source"] for d in docs] == ["doc.dae", "bad.dae"]  # the batch went on
    (diag,) = docs[1]["diagnostics"]
    assert diag["code"] == "FXC001" and diag["file"] == "bad.dae" and diag["line"] == 1
    assert "Traceback" not in r.stderr
    assert fxc("inspect", str(ok), cwd=tmp_path).returncode == 0
    assert fxc("inspect", cwd=tmp_path).returncode == 2
    assert fxc("frobnicate", cwd=tmp_path).returncode == 2
    assert fxc("inspect", "--root", str(tmp_path / "nope"), str(ok)).returncode == 2


def test_root_refuses_escaping_image(tmp_path):
    (tmp_path / "secret.png").write_bytes(b"x")
    proj = tmp_path / "proj"
    proj.mkdir()
    body = '<library_images><image id="i"><init_from>../secret.png</init_from></image>' \
           "</library_images>"
    doc = write(proj, body)
    r = fxc("inspect", "--json", "--root", str(proj), str(doc), cwd=proj)
    data = json.loads(r.stdout)["documents"][0]
    assert "FXC007" in [d["code"] for d in data["diagnostics"]]
    assert data["images"] == [{"id": "i", "path": None, "exists": False}]


def test_every_corpus_document_inspects_without_error():
    from fxc.pipeline import resolve_files

    docs = all_documents()
    assert len(docs) >= 430
    results = resolve_files(docs, corpus_dir())
    errors = [d.format() for r in results for d in r.diagnostics if d.severity == "error"]
    assert errors == []
    assert all(r.collada_version in ("1.4.1", "1.5.0") for r in results)
    from fxc.inspect_report import inspect_json

    json.dumps(inspect_json(results))  # every value is JSON-serialisable


def test_folder_inputs(tmp_path):
    """A folder stands for its .dae/.zae files (sorted, hidden folders skipped) and, when it
    lies outside the cwd, is the asset root: a sibling ../textures/ of a document in a
    subfolder is reachable, as it is when fxc runs inside the project."""
    assets = tmp_path / "assets"
    for sub in ("b", "a", ".hidden", "textures"):
        (assets / sub).mkdir(parents=True)
    (assets / "textures" / "t.png").write_bytes((REPO / "examples/textures/checker.png")
                                                .read_bytes())
    image = ('<library_images><image id="i"><init_from>../textures/t.png</init_from>'
             '</image></library_images>')
    write(assets / "a", image, name="one.DAE")
    write(assets / "b", "", name="two.dae")
    write(assets / ".hidden", "", name="skip.dae")
    (assets / "notes.txt").write_text("not a document")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    r = fxc("inspect", "--json", str(assets), cwd=elsewhere)
    assert r.returncode == 0, r.stdout + r.stderr
    docs = json.loads(r.stdout)["documents"]
    assert [d["source"] for d in docs] == ["a/one.DAE", "b/two.dae"]
    assert docs[0]["images"] == [{"id": "i", "path": "textures/t.png", "exists": True}]
    assert not [x for d in docs for x in d["diagnostics"]]

    (tmp_path / "empty").mkdir()
    r = fxc("inspect", str(tmp_path / "empty"), cwd=elsewhere)
    assert r.returncode == 2 and "without .dae or .zae" in r.stderr, r.stderr


def _rglob_documents(folder: Path) -> list[Path]:
    """What find_inputs returned when it was Path.rglob: the reference for the walk."""
    return sorted(f for f in folder.rglob("*") if f.suffix.lower() in (".dae", ".zae")
                  and f.is_file() and not any(part.startswith(".") for part in
                                              f.relative_to(folder).parts))


def test_a_folder_walk_finds_what_rglob_found_in_its_order(tmp_path):
    """find_inputs walks folders with os.scandir: the same files as rglob, in the same
    (Path) order, which is not the order of their texts ("a-c" < "a/b" as text, but
    the folder a sorts before a-c), links to folders not followed, links to files
    taken, hidden files and folders skipped, any case of the suffix; and, unlike rglob, a
    link to nothing and a FIFO named as documents are taken, for the Loader to refuse
    (FXC003), not left out in silence."""
    from fxc.inputs import find_inputs

    root = tmp_path / "assets"
    for rel in ("a/b/x.dae", "a-c/y.DAE", "a/z.zae", "a.dae/inner.dae", "b/.hidden.dae",
                ".git/objects/k.dae", "b/.cache/c.dae", "b/w.dae.txt", "c/v.Zae",
                "outside/o.dae"):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text("<COLLADA/>")
    (root / "link-to-folder").symlink_to(root / "outside", target_is_directory=True)
    (root / "c" / "link.dae").symlink_to(root / "a" / "z.zae")
    (root / "c" / "broken.dae").symlink_to(root / "nowhere.dae")
    os.mkfifo(root / "c" / "pipe.dae")
    found = find_inputs([root])
    assert found == sorted([*_rglob_documents(root), root / "c" / "broken.dae",
                            root / "c" / "pipe.dae"])
    assert [p.relative_to(root).as_posix() for p in found] == [
        "a/b/x.dae", "a/z.zae", "a-c/y.DAE", "a.dae/inner.dae", "c/broken.dae", "c/link.dae",
        "c/pipe.dae", "c/v.Zae", "outside/o.dae"]
    corpus = corpus_dir()
    assert find_inputs([corpus]) == _rglob_documents(corpus)


def test_a_file_named_twice_is_an_input_once(tmp_path):
    """Repeated arguments and overlapping folders give each file once, where it first
    appears; a link to a file is an input of its own (the user named it)."""
    from fxc.inputs import find_inputs

    root = tmp_path / "assets"
    for rel in ("a/x.dae", "a/b/y.dae", "c/z.dae"):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text("<COLLADA/>")
    (root / "c" / "l.dae").symlink_to(root / "a" / "x.dae")
    found = find_inputs([root / "a", root / "a" / "b", root / "a" / "x.dae",
                         f"{root}/c/../a/x.dae", root / "c", root / "c" / "l.dae"])
    assert [p.relative_to(root).as_posix() for p in found] == [
        "a/b/y.dae", "a/x.dae", "c/l.dae", "c/z.dae"]


def test_a_folder_given_to_the_loader_is_named_as_such(tmp_path):
    from fxc.document import Loader

    loader = Loader(tmp_path)
    (tmp_path / "sub").mkdir()
    assert loader.load(tmp_path / "sub") is None
    (d,) = loader.diagnostics
    assert d.code == "FXC003" and "is a folder" in d.message


def test_unrelated_inputs_need_a_root(tmp_path):
    """Inputs whose only common folder is '/' would make '/' the asset root (and let any
    reference read anything): fxc asks for --root instead."""
    import pytest

    from fxc.inputs import default_root

    with pytest.raises(ValueError, match="--root"):
        default_root([Path("/usr/share/a.dae"), Path("/etc/b.dae")], Path("/var"))
    assert default_root([tmp_path / "a" / "x.dae", tmp_path / "b" / "y.dae"],
                        Path("/var")) == tmp_path.resolve()
    r = fxc("inspect", "/usr/share/a.dae", str(tmp_path / "x.dae"), cwd=tmp_path / ".." / "..")
    if Path("/usr/share").resolve().parts[1] != tmp_path.resolve().parts[1]:
        assert r.returncode == 2 and "--root" in r.stderr, r.stderr


def test_streamed_report_is_the_whole_report() -> None:
    """inspect writes each document as it is read (and releases it); the bytes are those
    of the one-shot report over the whole list, JSON and text, errors included."""
    from fxc.inspect_report import inspect_json, inspect_text
    from fxc.pipeline import resolve_files

    root = corpus_dir()
    paths = [root / p for p in all_documents()][:40]
    docs = resolve_files(paths, root)
    assert any(d.diagnostics for d in docs)
    args = ("inspect", "--root", str(root), *map(str, paths))
    assert fxc(*args, "--json").stdout == json.dumps(inspect_json(docs), indent=2) + "\n"
    assert fxc(*args).stdout == inspect_text(docs)


@pytest.mark.parametrize("command", [
    ("inspect",), ("compile", "-o", "out", "--no-cache"), ("lint", "--no-cache"),
    ("build", "-o", "out", "--no-cache", "-j", "1")])
def test_a_folder_that_cannot_be_listed_is_a_warning_not_a_silence(
        tmp_path, monkeypatch, capsys, command) -> None:
    """A folder below an input folder that cannot be listed (no permission) was skipped in
    silence: its documents missing from a lint or a build that said nothing. It is
    FXC003 now, a warning (it may hold no document: a locked textures/), in its place
    among the inputs; the rest is read as before; named itself, it is a usage error. A
    build forgets the folder's entry once the folder can be listed and its documents are
    built. As root, whom permissions do not stop, the denial is the file system's answer
    for that one folder."""
    from fxc.cli import main

    root = tmp_path / "assets"
    shutil.copytree(REPO / "examples" / "textures", root / "textures")
    shutil.copy(REPO / "examples" / "spheres-1.4.1.dae", root / "spheres.dae")
    locked = root / "locked"
    locked.mkdir()
    shutil.copy(REPO / "examples" / "spheres-1.4.1.dae", locked / "hidden.dae")
    monkeypatch.chdir(tmp_path)
    real = os.scandir
    if os.geteuid() != 0:
        locked.chmod(0)
    else:
        def scandir(path="."):
            if os.path.abspath(path) == str(locked):
                raise PermissionError(13, "Permission denied", str(path))
            return real(path)

        monkeypatch.setattr(os, "scandir", scandir)
    try:
        assert main([*command[:1], "assets", *command[1:]]) == 0
        out = capsys.readouterr()
        text = out.out + out.err
        assert re.search(r"^ *assets/locked: warning FXC003:? a folder that cannot be listed "
                         r"\(Permission denied\): the \.dae and \.zae files in it, if any, "
                         r"were not read$", text, re.M), text[-3000:]
        assert "hidden.dae" not in text
        # the document and the folder (inspect reports each; the others count them)
        assert "spheres.dae  (COLLADA 1.4.1)" in text if command[0] == "inspect" else \
            "2 document(s)" in text, text[-3000:]
        with pytest.raises(SystemExit) as stop:
            main(["inspect", "assets/locked"])
        assert stop.value.code == 2
        assert "assets/locked: a folder that cannot be listed (Permission denied)" in \
            capsys.readouterr().err
        if command[0] == "build":  # a partial build keeps the locked folder's entry
            assert main(["build", "assets/spheres.dae", *command[1:]]) == 0
            assert (tmp_path / "out" / "assets" / "locked" / "manifest.json").is_file()
    finally:
        locked.chmod(0o755)
        monkeypatch.setattr(os, "scandir", real)
    if command[0] == "build":
        assert (tmp_path / "out" / "assets" / "locked" / "manifest.json").is_file()
        assert main(["build", "assets", *command[1:]]) == 0
        index = json.loads((tmp_path / "out" / "index.json").read_bytes())
        assert [d["source"] for d in index["documents"]] == ["assets/locked/hidden.dae",
                                                             "assets/spheres.dae"]
        assert not (tmp_path / "out" / "assets" / "locked" / "manifest.json").exists()
        assert (tmp_path / "out" / "assets" / "locked" / "hidden.dae" / "manifest.json").is_file()
