"""`pip install <checkout>` (not editable) gives a working fxc outside the checkout.

Builds the wheel with hatchling, installs it and its dependencies into a fresh venv under
tmp_path (about 15 s with a warm pip cache: the venv is made without pip and filled by
this interpreter's pip through `pip --python`), then runs the installed code from a
directory outside the checkout, so the data directories must come from the wheel's
`fxc/_data/`, never from the checkout's top level.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(args: list[str | Path], cwd: Path) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    proc = subprocess.run(
        [str(a) for a in args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        pytest.fail(
            f"{' '.join(map(str, args))} exited {proc.returncode}\n"
            f"--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}",
            pytrace=False,
        )
    return proc.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv with `pip install <checkout>` in it; returns the venv's directory."""
    work = tmp_path_factory.mktemp("install")
    venv = work / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=work)
    python = venv / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", python, "install", "--quiet", ROOT], cwd=work)
    return venv


def _site_packages(venv: Path) -> Path:
    out = _run(
        [venv / "bin" / "python", "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
        cwd=venv.parent,
    )
    return Path(out.strip()).resolve()


def test_installed_data_dirs_come_from_site_packages(installed: Path):
    site = _site_packages(installed)
    code = (
        "import fxc; from fxc.resources import data_dir; "
        "print(fxc.__file__); print(data_dir('profiles')); print(data_dir('templates')); "
        "print(data_dir('schemas'))"
    )
    out = _run([installed / "bin" / "python", "-c", code], cwd=installed.parent)
    package, profiles, templates, schemas = (Path(line).resolve() for line in out.splitlines())

    for path in (package, profiles, templates, schemas):
        assert path.is_relative_to(site), f"{path} is not inside {site}"
        assert not path.is_relative_to(ROOT), f"{path} comes from the checkout"
    assert profiles == site / "fxc" / "_data" / "profiles"
    assert templates == site / "fxc" / "_data" / "templates"
    assert schemas == site / "fxc" / "_data" / "schemas"
    # every file of the checkout's data dirs made it into the wheel (not what a run
    # compiled there: templates/__pycache__, as a module's .pyc files)
    for name, installed_dir in (("profiles", profiles), ("templates", templates),
                                ("schemas", schemas)):
        want = sorted(p.relative_to(ROOT / name) for p in (ROOT / name).rglob("*")
                      if p.is_file() and "__pycache__" not in p.parts)
        have = sorted(p.relative_to(installed_dir) for p in installed_dir.rglob("*") if p.is_file())
        assert have == want, name


def test_installed_collada_schemas_validate_offline(installed: Path):
    """The shipped XSDs import xml.xsd by a relative path: it must resolve inside the
    wheel, with no network, for both versions."""
    code = (
        "from lxml import etree; from fxc.resources import collada_schema; "
        "[print(etree.XMLSchema(etree.parse(str(collada_schema(v)))) is not None) "
        "for v in ('1.4.1', '1.5.0')]"
    )
    out = _run([installed / "bin" / "python", "-c", code], cwd=installed.parent)
    assert out.split() == ["True", "True"]


def test_installed_fxc_version(installed: Path):
    from fxc import __version__

    out = _run([installed / "bin" / "fxc", "--version"], cwd=installed.parent)
    assert __version__ in out


def test_installed_fxc_compiles_outside_the_checkout(installed: Path, tmp_path: Path):
    """The wheel's data at work: templates (profile_COMMON), profiles and the state and
    semantics tables (hand-written effects), for every target, from a folder input."""
    assets = tmp_path / "assets"
    shutil.copytree(ROOT / "examples", assets)
    _run([installed / "bin" / "fxc", "compile", "assets", "-o", "out"], cwd=tmp_path)
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    mats = {m["id"]: m for d in manifest["documents"] for m in d["materials"]}
    picked = {t: manifest["techniques"][v["technique"]]
              for t, v in mats["mat-rim"]["targets"].items()}
    assert {t: v["profile"] for t, v in picked.items()} == {
        "glsl": "GLSL", "gles2": "GLES2", "vulkan": "GLSL"}
    assert set(mats["mat-brick"]["targets"]) == {"glsl", "gles2", "vulkan"}
    text = _run([installed / "bin" / "fxc", "inspect", "assets"], cwd=tmp_path)
    assert "target gles2: profile_GLES2/gles2-rim" in text


def test_this_interpreter_is_not_the_installed_one(installed: Path):
    # guards the test itself: the fresh venv must not share site-packages with ours
    assert _site_packages(installed) != Path(sysconfig.get_path("purelib")).resolve()


def test_installed_fxc_compiles_in_process(installed: Path, tmp_path: Path):
    """The wheel carries the in-process glslang (hatch_build.py builds it with
    native/build.py): the installed fxc imports it from site-packages, says nothing of a
    fallback to the CLIs (FXC106), and writes what the checkout's fxc writes. Without
    the hook the wheel was pure Python and every stage cost a glslangValidator process."""
    site = _site_packages(installed)
    out = _run([installed / "bin" / "python", "-c",
                "import fxc._glslang as g; print(g.__file__)"], cwd=tmp_path)
    assert Path(out.strip()).resolve().is_relative_to(site / "fxc")
    assets = tmp_path / "assets"
    shutil.copytree(ROOT / "examples", assets)
    said = _run([installed / "bin" / "fxc", "compile", "assets", "-v", "-o", "wheel-out"],
                cwd=tmp_path)
    assert "FXC106" not in said
    env = {**os.environ, "FXC_GLSLANG": "native"}  # forced: an error if it is missing
    proc = subprocess.run([installed / "bin" / "fxc", "compile", "assets", "-o", "forced"],
                          cwd=tmp_path, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    subprocess.run([sys.executable, "-m", "fxc", "compile", "assets", "-o", "checkout-out",
                    "--no-cache"], cwd=tmp_path, check=True, capture_output=True,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
    files = sorted(p.relative_to(tmp_path / "checkout-out")
                   for p in (tmp_path / "checkout-out").rglob("*") if p.is_file())
    assert files, "the checkout's fxc wrote nothing"
    assert sorted(p.relative_to(tmp_path / "wheel-out")
                  for p in (tmp_path / "wheel-out").rglob("*") if p.is_file()) == files
    for rel in files:
        assert (tmp_path / "wheel-out" / rel).read_bytes() == \
            (tmp_path / "checkout-out" / rel).read_bytes(), rel
