"""`fxc build` when the asset root moves with its OUTDIR: a checkout moved or cloned to
another path, an OUTDIR restored from a CI cache into a workspace at another path
(`fxc.build.relocation`). Every tree was built again and rewritten ("the asset root
changed"); a tree whose files are the same at the same places is now kept."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

import fxc
from build_tree import ALL, IMAGE_USERS, make_tree, snapshot
from fxc import build as fxbuild
from fxc.build.relocation import moved_state
from fxc.cli import main

ABSOLUTE = "absolute.dae"  # names its image by an absolute path inside the root


@pytest.fixture
def checkout(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """tmp/ws1/repo: the asset tree, plus a document whose image URI is absolute."""
    repo = tmp_path / "ws1" / "repo"
    make_tree(repo / "assets")
    wood = (repo / "assets" / "wood1.dae").read_text()
    (repo / "assets" / ABSOLUTE).write_text(wood.replace(
        "<init_from>textures/wood.png</init_from>",
        f"<init_from>file://{repo}/assets/textures/wood.png</init_from>"))
    monkeypatch.chdir(repo)
    return repo


def build(*extra: str) -> int:
    return main(["build", "assets", "-o", "out", "--no-cache", "-v", *extra])


def _moved(checkout: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The checkout, OUTDIR with it, moved to tmp/ws2/repo (its files' mtimes kept, as a
    restored cache keeps them or not: both are judged by their digests)."""
    new = checkout.parent.parent / "ws2" / "repo"
    new.parent.mkdir()
    os.rename(checkout, new)
    monkeypatch.chdir(new)
    return new


def _states(out: Path) -> dict[str, dict]:
    """Each tree's state, without when it was taken (a build's own moment)."""
    return {str(p.parent.relative_to(out)): {k: v for k, v in json.loads(p.read_bytes()).items()
                                             if k != "taken_ns"}
            for p in sorted(out.rglob(fxbuild.STATE))}


def test_a_moved_checkout_keeps_its_trees(checkout: Path, monkeypatch, capsys) -> None:
    """Moved with its OUTDIR, the trees are what a build there writes: kept, manifests and
    shaders not rewritten (their mtimes too), states naming the new root; only the
    document with an absolute path is built again. A second build writes nothing."""
    assert build() == 0
    before = snapshot(checkout / "out")
    capsys.readouterr()
    new = _moved(checkout, monkeypatch)
    assert build("--explain") == 0
    err = capsys.readouterr().err
    assert f"(1 rebuilt, {len(ALL)} up to date)" in err, err
    assert f"explain: assets/{ABSOLUTE}: the asset root changed ({checkout} -> {new})" in err
    assert (f"out: info FXC094: {len(ALL)} document tree(s) taken over from asset root "
            f"{checkout}: their files are the same at the same places below this build's "
            f"root, {new}, so nothing was built again for them") in err
    after = snapshot(new / "out")
    for name, (data, mtime) in before.items():
        if not name.endswith(fxbuild.STATE) and ABSOLUTE not in name and name != "index.json":
            assert after[name] == (data, mtime), name  # the same bytes, not even touched
    kept = _states(new / "out")
    for folder, state in kept.items():
        assert state["config"]["root"] == str(new), folder
        assert all(d["path"].startswith(f"{new}/") for d in state["deps"]), folder
    # what a build from nothing at the new place writes: the same trees, the same states
    shutil.rmtree(new / "out")
    assert build() == 0
    fresh = snapshot(new / "out")
    assert {n: v[0] for n, v in fresh.items() if not n.endswith(fxbuild.STATE)} == \
        {n: v[0] for n, v in after.items() if not n.endswith(fxbuild.STATE)}
    assert _states(new / "out") == kept
    capsys.readouterr()
    assert build() == 0
    assert "FXC094" not in capsys.readouterr().err
    assert snapshot(new / "out") == fresh


def test_a_file_changed_in_the_move_rebuilds_its_documents(checkout: Path, monkeypatch,
                                                           capsys) -> None:
    """A tree is kept only where every file its document read has the same bytes at the
    new place: an image changed on the way rebuilds the documents that use it."""
    assert build() == 0
    new = _moved(checkout, monkeypatch)
    image = new / "assets" / "textures" / "wood.png"
    image.write_bytes(image.read_bytes() + b"\0")
    capsys.readouterr()
    assert build("--explain") == 0
    err = capsys.readouterr().err
    rebuilt = {line.split(": ")[2] for line in err.splitlines() if "explain: " in line}
    assert rebuilt == {f"assets/{n}" for n in (*IMAGE_USERS, ABSOLUTE)}, err
    assert f"FXC094: {len(ALL) - len(IMAGE_USERS)} document tree(s) taken over" in err


def test_a_partial_build_after_the_move_keeps_the_other_trees(checkout: Path, monkeypatch,
                                                              capsys) -> None:
    """A partial build after the move (one document) took every other tree for one whose
    document is gone (its state named the old place) and removed it. A tree whose
    document is at its place below the new root stays; one whose document is gone there
    still goes."""
    assert build() == 0
    new = _moved(checkout, monkeypatch)
    (new / "assets" / "wood2.dae").unlink()
    assert main(["build", "assets/plain.dae", "-o", "out", "--no-cache"]) == 0
    trees = {p.parent.name for p in (new / "out").rglob("manifest.json")}
    assert trees == {*ALL, ABSOLUTE} - {"wood2.dae"}
    assert not (new / "out" / "assets" / "wood2.dae").exists()
    capsys.readouterr()
    assert build() == 0  # the rest taken over then, but the absolute one
    assert f"(1 rebuilt, {len(ALL) - 1} up to date)" in capsys.readouterr().err


def test_a_depfile_that_names_the_old_place_is_rewritten(tmp_path: Path, monkeypatch,
                                                         capsys) -> None:
    """Built from a folder above the checkout, the depfiles name its files through its
    path (ws1/repo/assets/...): a tree kept after the move gets its depfile rewritten to
    name the files where they are now, as a build there writes it; its manifest stays."""
    make_tree(tmp_path / "ws1" / "repo" / "assets")
    monkeypatch.chdir(tmp_path)
    assert main(["build", "ws1/repo/assets", "--root", "ws1/repo", "-o", "out",
                 "--no-cache"]) == 0
    dep = tmp_path / "out" / "assets" / "wood1.dae" / "manifest.json.d"
    manifest = dep.with_name("manifest.json")
    assert "ws1/repo/assets/textures/wood.png" in dep.read_text()
    kept = (manifest.read_bytes(), manifest.stat().st_mtime_ns)
    (tmp_path / "ws2").mkdir()
    os.rename(tmp_path / "ws1" / "repo", tmp_path / "ws2" / "repo")
    capsys.readouterr()
    assert main(["build", "ws2/repo/assets", "--root", "ws2/repo", "-o", "out",
                 "--no-cache"]) == 0
    assert f"(0 rebuilt, {len(ALL)} up to date)" in capsys.readouterr().err
    assert (manifest.read_bytes(), manifest.stat().st_mtime_ns) == kept
    moved = dep.read_text()
    shutil.rmtree(tmp_path / "out")
    assert main(["build", "ws2/repo/assets", "--root", "ws2/repo", "-o", "out",
                 "--no-cache"]) == 0
    assert moved == dep.read_text() and "ws2/repo/assets/textures/wood.png" in moved


def test_a_dry_run_says_which_trees_it_would_take_over(checkout: Path, monkeypatch,
                                                       capsys) -> None:
    """`-n` after the move: the trees it would keep, the one it would build; nothing
    written. Then the build does just that."""
    assert build() == 0
    new = _moved(checkout, monkeypatch)
    before = snapshot(new / "out")
    capsys.readouterr()
    assert build("-n") == 1  # the absolute one is to build
    lines = capsys.readouterr().err.splitlines()
    assert snapshot(new / "out") == before
    assert lines[-1] == (f"fxc build: dry run: 1 of {len(ALL) + 1} document(s) would be "
                         f"built, 0 tree(s) removed, 0 refused, {len(ALL)} taken over; "
                         "nothing was written")
    assert sorted(ln for ln in lines if "would take over" in ln) == sorted(
        f"fxc build: would take over: assets/{n} (built at asset root {checkout}, the same "
        "files below this one)" for n in ALL)
    plan = fxc.plan_build("assets", "out")
    assert len(plan.taken_over) == len(ALL) and [s for s, _ in plan.stale] == \
        [f"assets/{ABSOLUTE}"]
    (new / "assets" / ABSOLUTE).unlink()
    assert main(["build", "assets", "-o", "out", "--no-cache", "-n"]) == 1  # its tree goes
    assert build() == 0
    assert fxc.plan_build("assets", "out").up_to_date


def _state(root: str, **extra) -> dict:
    return {"config": {"fxc": "f", "glslang": "g", "targets": ["glsl"], "root": root,
                       "limits": ""},
            "deps": [{"path": f"{root}/a.dae", "size": 1, "mtime_ns": 1, "xxh3_128": "x"}],
            "missing": [f"{root}/textures/gone.png"], "diagnostics": [],
            "absolute_paths": False, **extra}


def test_what_ties_a_tree_to_its_old_root() -> None:
    """`moved_state` refuses each thing that makes a tree depend on where the root was."""
    config = {**_state("/new")["config"]}
    moved = moved_state(_state("/old"), config)
    assert moved is not None and moved["deps"][0]["path"] == "/new/a.dae" \
        and moved["missing"] == ["/new/textures/gone.png"] and moved["config"] == config
    assert moved_state(_state("/new"), config) is None  # not moved: stale for another reason
    assert moved_state(_state("/old", absolute_paths=True), config) is None
    assert moved_state({**_state("/old"), "absolute_paths": None}, config) is None
    other = _state("/old")
    other["config"]["targets"] = ["vulkan"]
    assert moved_state(other, config) is None  # the targets changed too
    outside = _state("/old")
    outside["deps"].append({**outside["deps"][0], "path": "/elsewhere/b.dae"})
    assert moved_state(outside, config) is None
    assert moved_state(_state("/old", missing=["/elsewhere/c.png"]), config) is None
    named = _state("/old", diagnostics=[{"severity": "error", "code": "FXC007", "file": "a.dae",
                                         "line": 1, "message": "/old/../x leaves the root"}])
    assert moved_state(named, config) is None
    prefix = _state("/old")
    prefix["deps"][0]["path"] = "/older/a.dae"  # below /older, not below /old
    assert moved_state(prefix, config) is None
