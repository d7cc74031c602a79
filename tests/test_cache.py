"""The persistent glslang result cache (fxc/cache.py): hits, keys, damage, concurrency."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import fxc
from fxc import cache, glslang

FRAG = ("#version 450\nlayout(location = 0) out vec4 colour;\n"
        "layout(set = 1, binding = 0) uniform M { vec4 tint; } m;\n"
        "void main() { colour = m.tint * VALUE; }\n")
REPO = Path(__file__).resolve().parent.parent


def runs() -> int:
    """glslang runs, whichever backend makes them."""
    return glslang.RUNS["glslangValidator"] + glslang.RUNS["native glslang"]


def compile_fresh(text: str):
    """One stage through the cache, the in-memory cache emptied first (a new process)."""
    glslang.clear_cache()
    return glslang.compile_stage(text, "fragment", "vulkan")


@pytest.fixture
def cdir(tmp_path: Path):
    with cache.using(tmp_path / "cache"):
        yield tmp_path / "cache"
    glslang.clear_cache()


def entries(directory: Path) -> list[Path]:
    return sorted(p for p in directory.rglob("*") if p.is_file())


def test_hit_runs_no_glslang_and_gives_the_same_result(cdir: Path) -> None:
    text = FRAG.replace("VALUE", "0.5")
    first = compile_fresh(text)
    assert first.ok and first.spirv
    before = runs()
    again = compile_fresh(text)
    assert runs() == before and again == first
    assert len(entries(cdir)) == 1  # one stage entry (validation is stored separately)


def test_no_cache_configured_stores_nothing(tmp_path: Path) -> None:
    text = FRAG.replace("VALUE", "0.125")
    before = runs()
    compile_fresh(text)
    compile_fresh(text)
    assert runs() == before + 2 and cache.active() is None


def test_diagnostics_are_cached_too(cdir: Path) -> None:
    text = FRAG.replace("VALUE", "undeclared")
    bad = compile_fresh(text)
    before = runs()
    assert compile_fresh(text) == bad and not bad.ok and bad.messages
    assert runs() == before


@pytest.mark.parametrize("change", ["text", "fxc", "glslang"])
def test_key_changes_invalidate(cdir: Path, monkeypatch: pytest.MonkeyPatch,
                                change: str) -> None:
    text = FRAG.replace("VALUE", "0.25")
    compile_fresh(text)
    before = runs()
    if change == "text":
        text = FRAG.replace("VALUE", "0.75")
    elif change == "fxc":
        monkeypatch.setattr(fxc, "__version__", fxc.__version__ + ".post1")
    else:
        real = glslang.version()
        monkeypatch.setattr(glslang, "version", lambda: real + " (patched)")
    compile_fresh(text)
    assert runs() == before + 1
    assert len(entries(cdir)) == 2


@pytest.mark.parametrize("damage", ["truncate", "flip", "empty", "garbage"])
def test_damaged_entry_is_recompiled_and_rewritten(cdir: Path, damage: str) -> None:
    text = FRAG.replace("VALUE", "0.375")
    good = compile_fresh(text)
    (entry,) = entries(cdir)
    data = entry.read_bytes()
    if damage == "truncate":
        entry.write_bytes(data[: len(data) // 2])
    elif damage == "flip":
        i = len(data) - 10
        entry.write_bytes(data[:i] + bytes([data[i] ^ 0x20]) + data[i + 1:])
    elif damage == "empty":
        entry.write_bytes(b"")
    else:
        entry.write_bytes(b"\x00\xff" * 100)
    damaged, before = cache.STATS["damaged"], runs()
    again = compile_fresh(text)
    assert again == good
    assert runs() == before + 1 and cache.STATS["damaged"] == damaged + 1
    assert entry.read_bytes() == data  # rewritten whole
    before = runs()
    assert compile_fresh(text) == good and runs() == before


def test_unwritable_cache_is_only_slower(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with cache.using(blocker / "cache"):
        assert compile_fresh(FRAG.replace("VALUE", "0.625")).ok
    glslang.clear_cache()


_CHILD = """
import json, sys
from pathlib import Path
import fxc
from fxc import cache, glslang
with cache.using(Path(sys.argv[1])):
    docs = fxc.load([sys.argv[2]], root=sys.argv[2])
    result = fxc.compile_documents(docs, output=sys.argv[3])
print(json.dumps({"runs": glslang.RUNS["glslangValidator"] + glslang.RUNS["native glslang"],
                  "hits": cache.STATS["hits"], "damaged": cache.STATS["damaged"]}))
"""


def _children(n: int, cdir: Path, src: Path, out: Path) -> list[dict]:
    procs = [subprocess.Popen([sys.executable, "-c", _CHILD, str(cdir), str(src),
                               str(out / str(k))], stdout=subprocess.PIPE, cwd=REPO)
             for k in range(n)]
    results = []
    for p in procs:
        stdout, _ = p.communicate(timeout=300)
        assert p.returncode == 0
        results.append(json.loads(stdout))
    return results


def test_processes_filling_one_cache_at_once(tmp_path: Path) -> None:
    src = REPO / "tests" / "data" / "programmable"
    cdir = tmp_path / "cache"
    first = _children(3, cdir, src, tmp_path / "a")
    assert all(r["damaged"] == 0 for r in first)
    manifests = {(tmp_path / "a" / str(k) / "manifest.json").read_bytes() for k in range(3)}
    assert len(manifests) == 1
    assert not [p for p in cdir.rglob(".*.tmp")]  # no temporary file left behind
    (warm,) = _children(1, cdir, src, tmp_path / "b")
    assert warm["runs"] == 0 and warm["hits"] > 0 and warm["damaged"] == 0
    assert (tmp_path / "b" / "0" / "manifest.json").read_bytes() in manifests


_KILLED_WRITER = """
import os, signal, sys
from pathlib import Path
from fxc import cache
cache.configure(Path(sys.argv[1]))
os.replace = lambda *a: os.kill(os.getpid(), signal.SIGKILL)  # killed before the rename
cache.write_entry(sys.argv[2], {"value": 1})
"""


def test_a_killed_writers_temporary_is_removed_by_the_next_store(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A writer killed between its temporary and the rename leaves the temporary (no
    entry); the next process storing into the cache removes it, and leaves alone the
    temporary of a writer still running (here: this process's own)."""
    cdir = tmp_path / "cache"
    temps = cdir / cache.FORMAT / cache.TEMPORARIES
    proc = subprocess.run([sys.executable, "-c", _KILLED_WRITER, str(cdir), "ab" + "0" * 62],
                          cwd=REPO)
    assert proc.returncode == -9
    (left,) = temps.glob(".*.tmp")
    assert not cache.entry_path(cdir, "ab" + "0" * 62).exists()
    running = temps / f".{'cd' + '2' * 62}.{os.getpid()}.0a1b2c3d0.tmp"
    running.write_bytes(b"half")
    monkeypatch.setattr(cache, "_swept", set())  # a new process
    with cache.using(cdir):
        cache.write_entry("ef" + "1" * 62, {"value": 2})  # another entry folder
        assert cache.read_entry("ef" + "1" * 62) == {"value": 2}
    assert not left.exists() and running.exists()


def test_default_folder_follows_the_environment(monkeypatch: pytest.MonkeyPatch,
                                                tmp_path: Path) -> None:
    monkeypatch.delenv(cache.ENV_DIR, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.default_dir() == tmp_path / "xdg" / "fxc"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")  # the XDG spec: absolute only
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache.default_dir() == tmp_path / "home" / ".cache" / "fxc"
    monkeypatch.setenv(cache.ENV_DIR, str(tmp_path / "mine"))
    assert cache.default_dir() == tmp_path / "mine"
