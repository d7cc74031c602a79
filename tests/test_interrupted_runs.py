"""Interrupted and concurrent runs (issue 11): kill -9 mid-run, two writers on one folder,
an output folder that cannot be written, a full disk.

fxc writes every output file atomically (`fxc.atomic`: a temporary
`.<name>.<pid>.<random>.tmp` in the same folder, then `os.replace`; the manifest is
streamed into one and moved last), so:

- a run killed at any point leaves only whole files: each file present is byte-identical to
  the one an uninterrupted run writes at that path, the manifest is absent (a fresh folder)
  or still the previous run's, intact, naming files that exist; the only debris allowed is
  fxc's own temporary pattern, which no manifest names and the next run into the folder
  removes (its writer's pid is gone; see docs/reliability.md);
- rerunning completes and gives output identical to an uninterrupted run;
- two runs writing one folder at once leave a valid manifest, every file it names present
  and matching;
- an output folder under a regular file (ENOTDIR) or a full disk (RLIMIT_FSIZE: writes
  fail with EFBIG, as on a full disk with ENOSPC) is a clear FXC117 error, exit 1, no
  traceback, no partial file.

Kill points are drawn from a fixed seed and measured in output files that have appeared,
never in seconds: the assertions hold whenever the kill lands.
"""

from __future__ import annotations

import hashlib
import json
import os
import random
import re
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))

import library  # noqa: E402 - bench/library.py: a seeded material library

from fxc.preview_reuse import STATE as PREVIEW_STATE  # noqa: E402

SEED = 11
DOCS, MATERIALS = 4, 300
# fxc.atomic's temporaries: .<name>.<writer's pid>.<a token drawn per process, a count>.tmp
TMP = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.[0-9a-f]{9,}\.tmp$")
STATE = ".fxc-build.json"  # fxc.build's per-document state
pytestmark = pytest.mark.slow


def fxc(*args: str, **kw) -> list[str]:
    return [sys.executable, "-m", "fxc", *args]


def _env() -> dict:
    env = dict(os.environ)
    env.pop("FXC_CACHE_DIR", None)
    return env


@pytest.fixture(scope="module")
def lib(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("lib")
    for i in range(DOCS):
        library.write_library(folder, MATERIALS, SEED + i, name=f"lib{i}.dae")
    return folder


def tree(folder: Path) -> dict[str, bytes]:
    """Every file below `folder`, by relative path (fxc's temporaries left out), with the
    folder's own path in a file (a depfile names its target absolutely) as `<OUT>`.

    `fxc build`'s own state file (.fxc-build.json: when it read each input) is not output:
    it must parse, but its time stamps differ from run to run."""
    out = {}
    me = str(folder).encode()
    for p in sorted(folder.rglob("*")):
        if p.name == STATE and p.is_file():
            json.loads(p.read_text(encoding="utf-8"))
        elif p.is_file() and not TMP.match(p.name):
            out[p.relative_to(folder).as_posix()] = p.read_bytes().replace(me, b"<OUT>")
    return out


def leftovers(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*.tmp"))


def run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, env=_env(), **kw)


def count_files(folder: Path) -> int:
    n = 0
    for _dirpath, _dirnames, filenames in os.walk(folder):
        n += len(filenames)
    return n


def kill_after_files(cmd: list[str], folder: Path, k: int) -> tuple[bool, int]:
    """Start `cmd`; SIGKILL it once `k` files exist under `folder`. (killed?, files seen)"""
    proc = subprocess.Popen(cmd, cwd=REPO, env=_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    seen = 0
    try:
        while proc.poll() is None:
            seen = count_files(folder) if folder.exists() else 0
            if seen >= k:
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                return proc.returncode == -signal.SIGKILL, seen
            time.sleep(0.001)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return False, seen


def check_whole(out: Path, reference: dict[str, bytes], previous: dict[str, bytes] | None
                ) -> None:
    """What a killed run left: only whole files, each as an uninterrupted run writes it;
    the manifest missing (fresh folder) or the previous one, intact; debris only of
    write_atomic's own temporary pattern."""
    for rel, data in tree(out).items():
        if previous is not None and rel in previous and data == previous[rel]:
            continue  # the previous run's file, untouched
        assert rel in reference, f"{rel}: a file no uninterrupted run writes"
        assert data == reference[rel], f"{rel}: torn or different from an uninterrupted run"
    for manifest in out.rglob("manifest.json"):
        data = json.loads(manifest.read_text(encoding="utf-8"))  # whole, or this raises
        for rel in _named(data):
            assert (manifest.parent / rel).is_file(), f"{manifest} names missing {rel}"
    for tmp in leftovers(out):
        m = TMP.match(tmp.name)
        assert m, f"{tmp}: not fxc's temporary pattern"
        target = (tmp.parent / m["name"]).relative_to(out).as_posix()
        # fxc build's state is written atomically too, though tree() leaves it out
        is_state = m["name"] == STATE
        assert target in reference or is_state, f"{tmp}: the temporary of no output file"


def _named(manifest) -> list[str]:
    out = []
    if isinstance(manifest, dict):
        for k, v in manifest.items():
            if k in ("source", "spirv") and isinstance(v, str) and v.startswith("shaders/"):
                out.append(v)
            else:
                out += _named(v)
    elif isinstance(manifest, list):
        for v in manifest:
            out += _named(v)
    return out


def check_text_names(out: Path) -> None:
    """A shader text file is named by its own hash: a torn one cannot pass."""
    for p in out.rglob("shaders/*"):
        if p.suffix in (".vert", ".frag") and not TMP.match(p.name):
            digest = hashlib.sha256(p.read_bytes()).hexdigest()[:16]
            assert p.name.startswith(digest), f"{p}: content does not match its name"
        elif p.suffix == ".spv":
            blob = p.read_bytes()
            assert blob[:4] == b"\x03\x02\x23\x07" and len(blob) % 4 == 0, p


# ------------------------------------------------------------------ fxc compile

@pytest.fixture(scope="module")
def compiled(lib, tmp_path_factory) -> dict[str, bytes]:
    out = tmp_path_factory.mktemp("reference") / "out"
    r = run(fxc("compile", str(lib), "-o", str(out), "--no-cache"))
    assert r.returncode == 0, r.stderr[-3000:]
    ref = tree(out)
    assert "manifest.json" in ref and len(ref) > 100
    return ref


@pytest.mark.parametrize("point", range(3))
def test_compile_killed_then_rerun(lib, compiled, tmp_path, point: int) -> None:
    out = tmp_path / "out"
    rng = random.Random(f"{SEED}:compile:{point}")
    k = 0 if point == 0 else rng.randrange(1, len(compiled))
    killed, seen = kill_after_files(fxc("compile", str(lib), "-o", str(out), "--no-cache"),
                                    out, k)
    check_whole(out, compiled, None)
    check_text_names(out)
    r = run(fxc("compile", str(lib), "-o", str(out), "--no-cache"))
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-3000:]
    assert tree(out) == compiled, f"rerun after a kill at {seen} files differs"
    assert killed or seen >= 0  # a run that finished before the kill is fine too


def test_compile_killed_over_a_previous_output_keeps_it(lib, compiled, tmp_path) -> None:
    """A run killed in a folder that holds another run's output: the old manifest stays
    valid and names files that are all still there."""
    other = tmp_path / "other"
    library.write_library(other, 60, 99, name="small.dae")
    out = tmp_path / "out"
    r = run(fxc("compile", str(other), "-o", str(out), "--no-cache"))
    assert r.returncode == 0, r.stderr[-3000:]
    previous = tree(out)
    k = len(previous) + random.Random(f"{SEED}:over").randrange(1, len(compiled) // 2)
    kill_after_files(fxc("compile", str(lib), "-o", str(out), "--no-cache"), out, k)
    check_whole(out, compiled, previous)
    manifest = (out / "manifest.json").read_bytes()
    assert manifest in (previous["manifest.json"], compiled["manifest.json"])
    r = run(fxc("compile", str(lib), "-o", str(out), "--no-cache"))
    assert r.returncode == 0, r.stderr[-3000:]
    after = tree(out)
    assert after["manifest.json"] == compiled["manifest.json"]
    assert {k: v for k, v in after.items() if k in compiled} == compiled


def test_two_compiles_on_one_folder(lib, compiled, tmp_path) -> None:
    """Same inputs, same -o, at once: both succeed and the output is the reference."""
    out = tmp_path / "out"
    cmd = fxc("compile", str(lib), "-o", str(out), "--no-cache")
    procs = [subprocess.Popen(cmd, cwd=REPO, env=_env(), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    errs = [p.communicate()[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    assert tree(out) == compiled
    assert not leftovers(out)


def test_two_compiles_of_different_inputs_on_one_folder(lib, compiled, tmp_path) -> None:
    """Different inputs, same -o, at once: the manifest is one run's, whole, and every
    file it names is there and matches (each run writes its own files; the last manifest
    wins; files are never deleted, so none it names can be missing)."""
    other = tmp_path / "other"
    library.write_library(other, 200, 7, name="other.dae")
    ref_other = tmp_path / "ref-other"
    assert run(fxc("compile", str(other), "-o", str(ref_other), "--no-cache")).returncode == 0
    other_tree = tree(ref_other)
    out = tmp_path / "out"
    procs = [subprocess.Popen(fxc("compile", str(src), "-o", str(out), "--no-cache"),
                              cwd=REPO, env=_env(), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True) for src in (lib, other)]
    errs = [p.communicate()[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    got = tree(out)
    winner = compiled if got["manifest.json"] == compiled["manifest.json"] else other_tree
    assert got["manifest.json"] == winner["manifest.json"]
    for rel in _named(json.loads(got["manifest.json"])):
        assert got[rel] == winner[rel], rel
    check_text_names(out)


_DIE_IN_REPLACE = """
import os, signal, sys
real, calls = os.replace, [0]
def replace(src, dst):  # fxc.compile.write_atomic's last step: die just before it
    calls[0] += 1
    if calls[0] == {k}:
        os.kill(os.getpid(), signal.SIGKILL)
    return real(src, dst)
os.replace = replace
from fxc.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_kill_inside_write_atomic_leaves_only_a_hidden_temporary(lib, compiled,
                                                                tmp_path) -> None:
    """A kill between write_atomic's write and its os.replace (the one point where fxc
    leaves debris): a whole `.<name>.<pid>.<random>.tmp` stays, no manifest names it; the
    rerun removes it (its pid is dead) and its output is the reference."""
    out = tmp_path / "out"
    k = random.Random(f"{SEED}:replace").randrange(2, len(compiled) - 1)
    r = run([sys.executable, "-c", _DIE_IN_REPLACE.format(k=k), "compile", str(lib), "-o",
             str(out), "--no-cache"])
    assert r.returncode == -signal.SIGKILL, r.stderr[-2000:]
    # the shader being replaced, and the manifest being streamed (moved only at the end)
    temps = {TMP.match(t.name)["name"]: t for t in leftovers(out)}
    assert len(temps) == 2 and "manifest.json" in temps, temps
    (tmp,) = (t for name, t in temps.items() if name != "manifest.json")
    name = TMP.match(tmp.name)["name"]
    assert tmp.read_bytes() == compiled[f"shaders/{name}"]  # whole: it was written out
    check_whole(out, compiled, None)
    assert run(fxc("compile", str(lib), "-o", str(out), "--no-cache")).returncode == 0
    assert tree(out) == compiled
    assert leftovers(out) == []


# ------------------------------------------------------------------ fxc build

@pytest.fixture(scope="module")
def built(lib, tmp_path_factory) -> dict[str, bytes]:
    base = tmp_path_factory.mktemp("built")
    out = base / "out"
    r = run(fxc("build", str(lib), "-o", str(out), "--cache-dir", str(base / "cache")))
    assert r.returncode == 0, r.stderr[-3000:]
    return tree(out)


@pytest.mark.parametrize("point", range(2))
def test_build_killed_then_rerun(lib, built, tmp_path, point: int) -> None:
    out, cache = tmp_path / "out", tmp_path / "cache"
    k = random.Random(f"{SEED}:build:{point}").randrange(1, len(built))
    cmd = fxc("build", str(lib), "-o", str(out), "--cache-dir", str(cache))
    _killed, seen = kill_after_files(cmd, out, k)
    check_whole(out, built, None)
    check_text_names(out)
    r = run(cmd)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-3000:]
    assert tree(out) == built, f"rerun after a kill at {seen} files differs"
    assert leftovers(out) == []


_DIE_REPLACING_STATE = """
import os, signal, sys
real = os.replace
def replace(src, dst):  # a worker, or the parent: the whole build dies at its first state
    if os.path.basename(dst) == {state!r}:
        os.killpg(os.getpgid(0), signal.SIGKILL)
    return real(src, dst)
os.replace = replace
from fxc.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_build_killed_writing_its_state(lib, built, tmp_path) -> None:
    """The kill lands between a document's state temporary and its os.replace (CI drew
    this point once by file count): the temporary is fxc's pattern, the document's
    outputs are whole, and the rerun removes it and gives the reference."""
    out, cache = tmp_path / "out", tmp_path / "cache"
    script = _DIE_REPLACING_STATE.format(state=STATE)
    proc = subprocess.run([sys.executable, "-c", script, "build", str(lib), "-o", str(out),
                           "--cache-dir", str(cache)], cwd=REPO, env=_env(),
                          capture_output=True, start_new_session=True)
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
    states = [t for t in leftovers(out) if TMP.match(t.name)["name"] == STATE]
    assert states, leftovers(out)
    json.loads(states[0].read_text(encoding="utf-8"))  # whole: written out before the kill
    check_whole(out, built, None)
    r = run(fxc("build", str(lib), "-o", str(out), "--cache-dir", str(cache)))
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-3000:]
    assert tree(out) == built
    assert leftovers(out) == []


# ------------------------------------------------------------------ fxc preview --out-dir

PREVIEW_DOCS = [REPO / "examples" / "spheres-1.4.1.dae", REPO / "examples" / "spheres-1.5.0.dae"]


def _preview(out: Path) -> list[str]:
    return fxc("preview", *map(str, PREVIEW_DOCS), "--root", str(REPO), "--out-dir", str(out),
               "--backend", "gl", "--size", "32")


def test_preview_killed_then_rerun(tmp_path) -> None:
    from PIL import Image

    ref = tmp_path / "ref"
    r = run(_preview(ref))
    assert r.returncode == 0, r.stderr[-3000:]
    reference = tree(ref)
    out = tmp_path / "out"
    k = random.Random(f"{SEED}:preview").randrange(1, len(reference))
    kill_after_files(_preview(out), out, k)
    for rel, data in tree(out).items():
        if rel == PREVIEW_STATE:  # whole, though not the reference's bytes: it holds mtimes
            assert json.loads(data)["images"].keys() <= _state(reference)["images"].keys()
            continue
        assert data == reference[rel], f"{rel}: torn"
        if rel.endswith(".png"):
            with Image.open(out / rel) as im:
                im.verify()
    assert all(TMP.match(p.name) for p in leftovers(out))
    r = run(_preview(out))
    assert r.returncode == 0, r.stderr[-3000:]
    again = tree(out)
    assert _state(again)["images"].keys() == _state(reference)["images"].keys()
    assert {k: v for k, v in again.items() if k != PREVIEW_STATE} == \
        {k: v for k, v in reference.items() if k != PREVIEW_STATE}


def _state(files: dict[str, bytes]) -> dict:
    """A preview folder's `fxc.preview_reuse` state, read."""
    return json.loads(files[PREVIEW_STATE])


# ------------------------------------------------------------------ unwritable outputs

def test_output_under_a_regular_file_is_a_clear_error(tmp_path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    doc = REPO / "examples" / "spheres-1.4.1.dae"
    r = run(fxc("compile", str(doc), "--root", str(REPO), "-o", str(blocker / "out"),
                "--target", "glsl", "--no-cache"))
    assert r.returncode == 1, r.stderr[-3000:]
    assert "FXC117" in r.stderr and "Not a directory" in r.stderr
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr
    assert blocker.read_text() == "not a folder"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


_FSIZE = """
import os, resource, sys
from pathlib import Path
resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))
sys.exit(__import__("fxc.cli").cli.main(sys.argv[1:]))
"""


def test_full_disk_is_a_clear_error_and_leaves_no_partial_file(tmp_path) -> None:
    """RLIMIT_FSIZE makes every write past the limit fail with EFBIG (CPython ignores
    SIGXFSZ), as a full disk fails with ENOSPC: the manifest (and any shader larger than
    the limit) is FXC117, nothing is left half written, and nothing of fxc's temporaries."""
    doc = REPO / "examples" / "spheres-1.4.1.dae"
    out = tmp_path / "out"
    limit = 2048
    r = run([sys.executable, "-c", _FSIZE.format(limit=limit), "compile", str(doc), "--root",
             str(REPO), "-o", str(out), "--no-cache"])
    assert r.returncode == 1, r.stderr[-3000:]
    assert "FXC117" in r.stderr and "manifest.json" in r.stderr
    assert "File too large" in r.stderr
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr
    assert not (out / "manifest.json").exists()
    assert not leftovers(out)
    for p in out.rglob("*"):
        if p.is_file():
            assert p.stat().st_size <= limit
    check_text_names(out)


def test_write_atomic_on_a_full_disk_keeps_the_old_file(tmp_path) -> None:
    target = tmp_path / "manifest.json"
    target.write_bytes(b'{"old": true}\n')
    code = (f"import resource; resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))\n"
            f"from pathlib import Path; from fxc.compile import write_atomic\n"
            f"try:\n    write_atomic(Path({str(target)!r}), b'x' * 100000)\n"
            f"except OSError as exc:\n    print('errno', exc.errno)\n")
    r = run([sys.executable, "-c", code])
    assert r.stdout.strip() == "errno 27", r.stdout + r.stderr  # EFBIG
    assert target.read_bytes() == b'{"old": true}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["manifest.json"]


def test_rlimit_is_available_here() -> None:
    """The full-disk tests above depend on RLIMIT_FSIZE: a platform without it fails here
    rather than skipping them silently."""
    assert hasattr(resource, "RLIMIT_FSIZE")


def test_a_forked_writer_names_temporaries_by_its_own_pid(tmp_path: Path):
    """A temporary's name is the writer's pid and a token drawn once per process, then a
    count: a build's forked workers must draw theirs anew, or their debris would carry the
    parent's pid and `remove_stale` would keep it while the parent runs."""
    from fxc import atomic

    target = tmp_path / "manifest.json"
    r, w = os.pipe()
    child = os.fork()
    if child == 0:  # the child only names a temporary and leaves
        os.close(r)
        os.write(w, atomic._temporary_name(target).encode())
        os._exit(0)
    os.close(w)
    theirs = os.read(r, 4096).decode()
    os.close(r)
    os.waitpid(child, 0)
    first, second = (atomic._temporary_name(target) for _ in range(2))
    for name, pid in ((theirs, child), (first, os.getpid()), (second, os.getpid())):
        m = TMP.match(Path(name).name)
        assert m and m.group("name") == "manifest.json" and m.group("pid") == str(pid), name
    assert len({theirs, first, second}) == 3
    assert theirs.rsplit(".", 2)[1][:8] != first.rsplit(".", 2)[1][:8]  # its own token
