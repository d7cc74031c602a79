"""`--trust-links` (`fxc.real_paths.trusting`): a Bazel execroot or sandbox is a forest of
links into the source tree, where every document resolves outside the asset root: each
action failed, FXC007. Seen with Bazel 4.2 (Debian's bazel-bootstrap): the genrule sketch
of docs/build.md failed so; with the flag it built, sandboxed and as a persistent worker."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from build_tree import ALL, make_tree, snapshot
from fxc.cli import main


@pytest.fixture
def forest(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """src/assets (the source tree); exec/assets, a link to it (Bazel's execroot);
    sandbox/assets/..., a real folder of links, one per file (an action's sandbox)."""
    make_tree(tmp_path / "src" / "assets")
    (tmp_path / "exec").mkdir()
    (tmp_path / "exec" / "assets").symlink_to(tmp_path / "src" / "assets")
    for f in (tmp_path / "src" / "assets").rglob("*"):
        if f.is_file():
            link = tmp_path / "sandbox" / f.relative_to(tmp_path / "src")
            link.parent.mkdir(parents=True, exist_ok=True)
            link.symlink_to(f)
    (tmp_path / "secret.png").write_bytes(b"not the assets'")
    return tmp_path


def _compile(where: Path, monkeypatch: pytest.MonkeyPatch, *extra: str) -> int:
    monkeypatch.chdir(where)
    return main(["compile", "assets/wood1.dae", "--root", ".", "-o", "out", "--no-cache",
                 "--depfile", "out/manifest.json.d", *extra])


@pytest.mark.parametrize("place", ["exec", "sandbox"])
def test_a_link_forest_compiles_with_trust_links(forest: Path, monkeypatch, capsys,
                                                 place: str) -> None:
    """Refused without the flag, as before; with it, the same manifest and shaders as a
    compile in the source tree, and a depfile naming the files as the forest has them."""
    assert _compile(forest / place, monkeypatch) == 1
    assert "FXC007: input lies outside the asset root" in capsys.readouterr().err
    assert _compile(forest / place, monkeypatch, "--trust-links") == 0
    assert _compile(forest / "src", monkeypatch) == 0
    def outputs(top: Path) -> dict[str, bytes]:
        return {k: v[0] for k, v in snapshot(top / "out").items() if not k.endswith(".d")}

    assert outputs(forest / place) == outputs(forest / "src") != {}
    dep = (forest / place / "out" / "manifest.json.d").read_text()
    assert " assets/wood1.dae" in dep and " assets/textures/wood.png" in dep


def test_trust_links_still_refuses_what_leaves_the_root(forest: Path, monkeypatch,
                                                        capsys) -> None:
    """Paths are judged as written: an image URI with `..` out of the root is refused
    with the flag too, and a document named outside the root is not an input."""
    doc = forest / "sandbox" / "assets" / "wood1.dae"
    text = doc.read_text().replace("textures/wood.png", "../../secret.png")
    doc.unlink()
    doc.write_text(text)
    assert _compile(forest / "sandbox", monkeypatch, "--trust-links") == 1
    err = capsys.readouterr().err
    assert "'../../secret.png' leaves the asset root; refused" in err
    monkeypatch.chdir(forest / "sandbox")
    assert main(["compile", str(forest / "src" / "assets" / "plain.dae"), "--root", ".",
                 "--trust-links", "-o", "out2", "--no-cache"]) == 1
    assert "FXC007" in capsys.readouterr().err


def test_a_build_in_a_link_forest(forest: Path, monkeypatch, capsys) -> None:
    """`fxc build` there: a tree per document by its path in the forest; a second build
    with nothing changed builds nothing."""
    monkeypatch.chdir(forest / "exec")
    assert main(["build", "assets/", "-o", "out", "--no-cache", "--trust-links"]) == 0
    assert {p.parent.name for p in (forest / "exec" / "out").rglob("manifest.json")} == \
        set(ALL)
    capsys.readouterr()
    assert main(["build", "assets/", "-o", "out", "--no-cache", "--trust-links"]) == 0
    assert f"(0 rebuilt, {len(ALL)} up to date)" in capsys.readouterr().err
    assert os.path.islink(forest / "exec" / "assets")
