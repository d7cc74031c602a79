"""`fxc compile --depfile` under a real Ninja (the PyPI `ninja` package's binary), and
under GNU Make.

One edge per document with `deps = gcc`: after a first build, changing a shared include or
a shared image must rebuild exactly the documents that read it, and a build with nothing
changed must be a no-op. Under Make, a dependency deleted must not stop the build.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image, ImageOps

from build_tree import ALL, IMAGE_USERS, INCLUDE_USERS, make_tree

REPO = Path(__file__).resolve().parent.parent


def _ninja() -> str:
    found = shutil.which("ninja", path=str(Path(sys.executable).parent)) or shutil.which("ninja")
    if found is None:
        pytest.fail("ninja not found: it is a test extra (pip install -e '.[test]', or make "
                    "setup)")
    return found


def _fxc() -> str:
    exe = Path(sys.executable).parent / "fxc"
    return str(exe) if exe.is_file() else f"{sys.executable} -m fxc.cli"


def write_build_ninja(folder: Path) -> None:
    """One `fxc compile DOC -o out/DOC --depfile out/DOC/manifest.json.d` edge per document."""
    edges = "".join(f"build out/{name}/manifest.json: fxc assets/{name}\n"
                    f"  outdir = out/{name}\n" for name in ALL)
    (folder / "build.ninja").write_text(
        "rule fxc\n"
        f"  command = {_fxc()} compile $in -o $outdir --depfile $out.d --no-cache\n"
        "  depfile = $out.d\n"
        "  deps = gcc\n"
        "  description = FXC $in\n" + edges)


def ninja(folder: Path, *args: str) -> str:
    proc = subprocess.run([_ninja(), *args], cwd=folder, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


def built(output: str) -> set[str]:
    """The documents an ninja run compiled, from its `[k/n] FXC assets/NAME` lines."""
    return set(re.findall(r"FXC assets/(\S+)", output))


def _make() -> str:
    found = shutil.which("make")
    if found is None:
        pytest.fail("make not found: install it (apt-get install make; scripts/setup-system.sh)")
    return found


def run_make(folder: Path) -> str:
    """`make` in `folder`, which must succeed: what it printed, stdout then stderr."""
    proc = subprocess.run([_make()], cwd=folder, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout + proc.stderr


@pytest.fixture(scope="module")
def project(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("ninja")
    make_tree(folder / "assets")
    write_build_ninja(folder)
    assert built(ninja(folder)) == set(ALL)
    return folder


def test_second_run_is_a_no_op(project: Path) -> None:
    out = ninja(project)
    assert "no work to do" in out and not built(out)
    explain = subprocess.run([_ninja(), "-n", "-d", "explain"], cwd=project,
                             capture_output=True, text=True)
    assert "is dirty" not in explain.stderr


def test_changed_include_rebuilds_its_users_only(project: Path) -> None:
    inc = project / "assets" / "shaders" / "common.glsl"
    inc.write_text(inc.read_text() + "\n// a change\n")
    assert built(ninja(project)) == set(INCLUDE_USERS)
    assert "no work to do" in ninja(project)


def test_changed_image_rebuilds_its_users_only(project: Path) -> None:
    img = project / "assets" / "textures" / "wood.png"
    img.write_bytes(img.read_bytes() + b"\0")
    assert built(ninja(project)) == set(IMAGE_USERS)
    # the manifest names the image but not its bytes: unchanged outputs keep their mtime,
    # and Ninja's log (the command's start time) still makes the next run a no-op
    assert "no work to do" in ninja(project)


def test_untouched_documents_never_rebuild(project: Path) -> None:
    plain = project / "out" / "plain.dae" / "manifest.json"
    before = plain.stat().st_mtime_ns
    (project / "assets" / "textures" / "checker.png").write_bytes(
        (project / "assets" / "textures" / "checker.png").read_bytes() + b"\0")
    assert built(ninja(project)) == set(INCLUDE_USERS)  # the toon documents use checker.png
    assert plain.stat().st_mtime_ns == before


def test_make_goes_on_when_a_dependency_is_deleted(tmp_path: Path) -> None:
    """Make reads the depfiles with `-include`; a texture deleted (the document no longer
    names it, or an artist removed it) stopped every later build with "No rule to make
    target 'assets/textures/wood.png'" until the depfiles were deleted by hand. The empty
    rule per dependency (`gcc -MP`'s) makes a missing one a reason to rebuild, not an
    error; and, as under Ninja, a second run does nothing."""
    make_tree(tmp_path / "assets")
    (tmp_path / "Makefile").write_text(
        f"DOCS := {' '.join(ALL)}\n"
        "all: $(DOCS:%=out/%/manifest.json)\n"
        "out/%/manifest.json: assets/%\n"
        f"\t@echo FXC $<; {_fxc()} compile $< -o out/$* --depfile $@.d --no-cache\n"
        "-include $(DOCS:%=out/%/manifest.json.d)\n")


    assert built(run_make(tmp_path)) == set(ALL)
    assert not built(run_make(tmp_path))
    (tmp_path / "assets" / "textures" / "wood.png").unlink()
    assert built(run_make(tmp_path)) == set(IMAGE_USERS)


ODD = "a:b#c$d"  # a folder name with the characters a depfile escapes (a space: the unit test)


def test_odd_file_names_under_make_and_ninja(tmp_path: Path) -> None:
    """A document in a folder named with `:`, `#` and `$`: both engines read its depfile,
    a second run does nothing and an edited image rebuilds it. A bare colon (GCC's way)
    made Make read a second rule, and every run after the first stopped with "target
    pattern contains no '%'"."""
    make_tree(tmp_path / "assets" / ODD)
    image = tmp_path / "assets" / ODD / "textures" / "wood.png"
    make_escaped = ODD.replace(":", "\\:").replace("#", "\\#").replace("$", "$$")
    (tmp_path / "Makefile").write_text(
        f"out/w/manifest.json: assets/{make_escaped}/wood1.dae\n"
        f"\t@echo FXC wood1.dae; {_fxc()} compile 'assets/{ODD.replace('$', '$$')}/wood1.dae'"
        " -o out/w --depfile $@.d --no-cache\n"
        "-include out/w/manifest.json.d\n")
    ninja_escaped = ODD.replace("$", "$$").replace(":", "$:")
    (tmp_path / "build.ninja").write_text(
        "rule fxc\n"
        f"  command = {_fxc()} compile $in -o $outdir --depfile $out.d --no-cache\n"
        "  depfile = $out.d\n  deps = gcc\n  description = FXC $in\n"
        f"build n/w/manifest.json: fxc assets/{ninja_escaped}/wood1.dae\n  outdir = n/w\n")


    assert "FXC wood1.dae" in run_make(tmp_path)
    assert "FXC" not in run_make(tmp_path)
    assert "FXC 'assets/" in ninja(tmp_path)  # ninja quotes $in for the shell
    assert "no work to do" in ninja(tmp_path)
    deps = [ln.strip() for ln in ninja(tmp_path, "-t", "deps").splitlines()[1:]]
    assert f"assets/{ODD}/textures/wood.png" in deps and f"assets/{ODD}/wood1.dae" in deps
    time_ns = image.stat().st_mtime_ns + 2_000_000_000
    os.utime(image, ns=(time_ns, time_ns))
    assert "FXC wood1.dae" in run_make(tmp_path)
    assert "FXC 'assets/" in ninja(tmp_path)


def _build_edge(folder: Path) -> None:
    """The whole asset tree as one edge: `fxc build --depfile`, OUTDIR/index.json its
    output (fxc.build.build_depfile)."""
    (folder / "build.ninja").write_text(
        "rule fxcbuild\n"
        f"  command = {_fxc()} build assets -o out --depfile out/index.json.d --no-cache "
        "--explain\n"
        "  depfile = out/index.json.d\n"
        "  deps = gcc\n"
        "  description = FXC BUILD\n"
        "build out/index.json: fxcbuild\n")


def _explained(output: str) -> set[str]:
    """The documents a run's `fxc build --explain` says it builds."""
    return set(re.findall(r"explain: assets/(\S+):", output))


def test_one_edge_for_the_whole_tree(tmp_path: Path) -> None:
    """Under Ninja, one `fxc build --depfile` edge: run again only when a file a document
    read changed (then fxc rebuilds just its users), or a document was added or removed
    (its folder's mtime: the new tree built, the old one removed); a no-op otherwise."""
    make_tree(tmp_path / "assets")
    _build_edge(tmp_path)
    first = ninja(tmp_path)
    assert _explained(first) == set(ALL)
    assert "no work to do" in ninja(tmp_path)
    inc = tmp_path / "assets" / "shaders" / "common.glsl"
    inc.write_text(inc.read_text() + "\n// edited\n")
    assert _explained(ninja(tmp_path)) == set(INCLUDE_USERS)
    assert "no work to do" in ninja(tmp_path)
    image = tmp_path / "assets" / "textures" / "wood.png"  # its bytes reach no manifest,
    image.write_bytes(image.read_bytes() + b"\0")  # nor the index: touched all the same
    assert _explained(ninja(tmp_path)) == set(IMAGE_USERS)
    assert "no work to do" in ninja(tmp_path)
    new = tmp_path / "assets" / "props" / "crate.dae"  # a folder no document was in
    new.parent.mkdir()  # assets/ changed: run, nothing to build, and props/ now listed
    out = ninja(tmp_path)
    assert "FXC BUILD" in out and not _explained(out)
    assert "no work to do" in ninja(tmp_path)
    shutil.copy(tmp_path / "assets" / "plain.dae", new)
    assert _explained(ninja(tmp_path)) == {"props/crate.dae"}
    assert (tmp_path / "out" / "assets" / "props" / "crate.dae" / "manifest.json").is_file()
    assert "no work to do" in ninja(tmp_path)
    (tmp_path / "assets" / "wood2.dae").unlink()
    out = ninja(tmp_path)
    assert "FXC BUILD" in out and not _explained(out)
    assert not (tmp_path / "out" / "assets" / "wood2.dae").exists()
    assert "no work to do" in ninja(tmp_path)


def test_one_make_rule_for_the_whole_tree(tmp_path: Path) -> None:
    """The same under Make, which reads the build's depfile with `-include`: a folder as
    a prerequisite is judged by its mtime too, so an added document runs the build."""
    make_tree(tmp_path / "assets")
    (tmp_path / "Makefile").write_text(
        "out/index.json:\n"
        f"\t@echo FXC BUILD; {_fxc()} build assets -o out --depfile $@.d --no-cache "
        "--explain\n"
        "-include out/index.json.d\n")


    assert _explained(run_make(tmp_path)) == set(ALL)
    assert "FXC BUILD" not in run_make(tmp_path)
    inc = tmp_path / "assets" / "shaders" / "common.glsl"
    inc.write_text(inc.read_text() + "\n// edited\n")
    assert _explained(run_make(tmp_path)) == set(INCLUDE_USERS)
    assert "FXC BUILD" not in run_make(tmp_path)
    shutil.copy(tmp_path / "assets" / "plain.dae", tmp_path / "assets" / "shaders" / "x.dae")
    assert _explained(run_make(tmp_path)) == {"shaders/x.dae"}
    assert "FXC BUILD" not in run_make(tmp_path)
    (tmp_path / "assets" / "textures" / "wood.png").unlink()  # its empty rule: no error
    assert _explained(run_make(tmp_path)) == set(IMAGE_USERS)
    assert "FXC BUILD" not in run_make(tmp_path)


def test_a_texture_named_with_a_percent_under_make_and_ninja(tmp_path: Path) -> None:
    """`50%grey.png`: its empty rule (`gcc -MP`'s) was a pattern rule to Make, so once the
    texture was deleted every later build stopped with "No rule to make target". Written
    `\\%` there, Make rebuilds the document; Ninja lists the file as it is named."""
    make_tree(tmp_path / "assets")
    image = tmp_path / "assets" / "textures" / "50%grey.png"
    shutil.copy(tmp_path / "assets" / "textures" / "wood.png", image)
    doc = tmp_path / "assets" / "wood1.dae"
    doc.write_text(doc.read_text().replace("textures/wood.png", "textures/50%25grey.png"))
    (tmp_path / "Makefile").write_text(
        "out/w/manifest.json: assets/wood1.dae\n"
        f"\t@echo FXC wood1.dae; {_fxc()} compile assets/wood1.dae -o out/w --depfile $@.d "
        "--no-cache\n"
        "-include out/w/manifest.json.d\n")
    (tmp_path / "build.ninja").write_text(
        "rule fxc\n"
        f"  command = {_fxc()} compile $in -o $outdir --depfile $out.d --no-cache\n"
        "  depfile = $out.d\n  deps = gcc\n  description = FXC $in\n"
        "build n/w/manifest.json: fxc assets/wood1.dae\n  outdir = n/w\n")


    assert "FXC wood1.dae" in run_make(tmp_path)
    assert "textures/50%grey.png" in (tmp_path / "out" / "w" / "manifest.json.d").read_text()
    assert "FXC" not in run_make(tmp_path)
    assert "FXC assets/wood1.dae" in ninja(tmp_path)
    assert "no work to do" in ninja(tmp_path)
    deps = [ln.strip() for ln in ninja(tmp_path, "-t", "deps").splitlines()[1:]]
    assert "assets/textures/50%grey.png" in deps
    image.unlink()
    assert "FXC wood1.dae" in run_make(tmp_path)
    assert "FXC assets/wood1.dae" in ninja(tmp_path)


def test_a_preview_batch_as_one_edge(tmp_path: Path) -> None:
    """`fxc preview --out-dir out --depfile`: run again only when a file the documents
    read changed (an include, an image) or a document came or went, then drawing only the
    previews it changed (`fxc.preview_reuse`); a no-op otherwise."""
    make_tree(tmp_path / "assets")
    (tmp_path / "build.ninja").write_text(
        "rule preview\n"
        f"  command = {_fxc()} preview assets --out-dir out --depfile out/index.json.d "
        "--backend gl --size 16\n"
        "  depfile = out/index.json.d\n"
        "  deps = gcc\n"
        "  description = PREVIEW\n"
        "build out/index.json: preview\n")

    def drawn(output: str) -> tuple[int, int]:
        """(drawn, unchanged) from the batch's summary line."""
        found = re.search(r"\((\d+) previews: (\d+) drawn, (\d+) unchanged\)", output)
        assert found, output
        return int(found[2]), int(found[3])

    def of(*docs: str, material: str | None = None) -> int:  # those previews, by the index
        index = json.loads((tmp_path / "out" / "index.json").read_text())
        return sum(e["source"] in {f"assets/{d}" for d in docs}
                   and material in (None, e["material"]) for e in index)

    first = drawn(ninja(tmp_path))
    total = of(*ALL)
    assert first == (total, 0) and total > len(ALL)  # the toons have more than one
    assert "no work to do" in ninja(tmp_path)
    image = tmp_path / "assets" / "textures" / "wood.png"
    with Image.open(image) as im:
        ImageOps.invert(im.convert("RGB")).save(image)  # other pixels for the woods
    assert drawn(ninja(tmp_path)) == (of(*IMAGE_USERS), total - of(*IMAGE_USERS))
    assert "no work to do" in ninja(tmp_path)
    inc = tmp_path / "assets" / "shaders" / "common.glsl"  # toon_red's technique has it
    inc.write_text(inc.read_text() + "\n// edited\n")  # (flat_default's has not)
    toon_red = of(*INCLUDE_USERS, material="toon_red")
    assert toon_red == len(INCLUDE_USERS) < of(*INCLUDE_USERS)
    assert drawn(ninja(tmp_path)) == (toon_red, total - toon_red)
    assert "no work to do" in ninja(tmp_path)
    shutil.copy(tmp_path / "assets" / "plain.dae", tmp_path / "assets" / "plain2.dae")
    assert drawn(ninja(tmp_path)) == (1, total)  # the folder's mtime: the new one drawn
    assert "no work to do" in ninja(tmp_path)
