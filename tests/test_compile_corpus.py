"""`fxc compile` over the whole test corpus, checked by the real tools from outside fxc.

Every profile_COMMON material of the conformance suite must compile for all three targets
without an error; every emitted GLSL / GLSL ES source must pass a plain
`glslangValidator`, every `.spv` a plain `spirv-val`; and two runs must write
byte-identical trees (what makes caching and distributed builds possible).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from corpus import all_documents, corpus_dir
from fxc.manifest import expand

REPO = Path(__file__).resolve().parents[1]


def tool(name: str, package: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise AssertionError(f"{name} is not installed: run `make setup` "
                             f"(Debian package {package})")
    return path


@pytest.fixture(scope="module")
def corpus_builds(tmp_path_factory) -> tuple[Path, Path, subprocess.CompletedProcess]:
    docs = [str(p.relative_to(corpus_dir())) for p in all_documents()]
    outs = []
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONHASHSEED="random")
    result = None
    for run in ("a", "b"):
        out = tmp_path_factory.mktemp(f"corpus-{run}")
        result = subprocess.run([sys.executable, "-m", "fxc", "compile", *docs, "-o",
                                 str(out)], cwd=corpus_dir(), env=env, capture_output=True,
                                text=True, check=False)
        outs.append(out)
    return outs[0], outs[1], result


def tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_corpus_compiles_without_errors(corpus_builds):
    out, _, result = corpus_builds
    assert result.returncode == 0, result.stderr[-3000:]
    manifest = expand(json.loads((out / "manifest.json").read_text()))
    errors = [d for doc in manifest["documents"] for d in doc["diagnostics"]
              if d["severity"] == "error"]
    assert errors == []
    common = [m for doc in manifest["documents"] if doc["source"].startswith("cts/")
              for m in doc["materials"] if m["profile"] == "COMMON"]
    assert len(common) > 700
    for m in common:
        assert set(m["targets"]) == {"glsl", "gles2", "vulkan"}, m["id"]
        for t in m["targets"].values():
            for p in t["passes"]:
                for stage in p["stages"].values():
                    assert (out / stage["source"]).is_file()


def test_two_runs_are_byte_identical(corpus_builds):
    a, b, _ = corpus_builds
    ta, tb = tree(a), tree(b)
    assert ta.keys() == tb.keys()
    assert [k for k in ta if ta[k] != tb[k]] == []
    assert str(a) not in ta["manifest.json"].decode()  # no absolute paths


def test_emitted_sources_pass_plain_glslang_and_spirv_val(corpus_builds):
    out, _, _ = corpus_builds
    glslang = tool("glslangValidator", "glslang-tools")
    spirv_val = tool("spirv-val", "spirv-tools")
    stages = [p for p in sorted((out / "shaders").iterdir()) if p.suffix in (".vert", ".frag")]
    sources = [p for p in stages if ".vulkan." not in p.name]
    vulkan = [p for p in stages if ".vulkan." in p.name]
    spvs = sorted((out / "shaders").glob("*.spv"))
    assert sources and vulkan and len(spvs) == len(vulkan)

    def check(cmd: list[str]) -> tuple[list[str], subprocess.CompletedProcess]:
        return cmd, subprocess.run(cmd, capture_output=True, text=True, check=False)

    cmds = [[glslang, str(p)] for p in sources]
    cmds += [[glslang, "-V", "--target-env", "vulkan1.0", "-o", os.devnull, str(p)]
             for p in vulkan]
    cmds += [[spirv_val, "--target-env", "vulkan1.0", str(p)] for p in spvs]
    with ThreadPoolExecutor(max_workers=4) as pool:
        failed = [(c, r.stdout + r.stderr) for c, r in pool.map(check, cmds) if r.returncode]
    assert failed == []
