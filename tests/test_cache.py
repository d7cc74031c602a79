"""The persistent glslang result cache (fxc/cache.py): hits, keys, damage, concurrency."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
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
    # said once, and taken by whoever asks next: left here, it reached the next test's
    # compile (the diagnostic goldens, run after this file alone)
    assert [n.code for n in cache.unwritable_notes()] == ["FXC107"]
    assert cache.unwritable_notes() == []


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


# --------------------------------------------------------------------------- trimming

DAY = 86400


def _stored(cdir: Path, *values: str) -> list[Path]:
    """An entry per value, each compiled and stored (in the order given)."""
    made = []
    for value in values:
        before = set(entries(cdir))
        assert compile_fresh(FRAG.replace("VALUE", value)).ok
        (new,) = set(entries(cdir)) - before
        made.append(new)
    return made


def _age(path: Path, seconds: float, now: float) -> None:
    os.utime(path, (now - seconds, now - seconds))


def _stamp(cdir: Path) -> Path:
    return cdir / cache.FORMAT / cache.TRIM_STAMP


def test_an_entry_unused_for_five_days_is_trimmed_and_the_others_kept(cdir: Path) -> None:
    """Go's policy: what no build used for five days goes, at the first command to end a
    day after the last trim; what was used this week stays, and compiles nothing."""
    now = time.time()
    old, recent, new = _stored(cdir, "0.01", "0.02", "0.03")
    _age(old, 6 * DAY, now)
    _age(recent, 4 * DAY, now)
    _stamp(cdir).write_text(f"{int(now - 2 * DAY)}\n")
    assert cache.trim_if_due(cdir, now) == 1
    assert not old.exists() and recent.exists() and new.exists()
    assert int(_stamp(cdir).read_text()) == int(now)
    before = runs()  # the kept ones still serve; the trimmed one compiles again
    compile_fresh(FRAG.replace("VALUE", "0.02"))
    assert runs() == before
    compile_fresh(FRAG.replace("VALUE", "0.01"))
    assert runs() == before + 1 and old.exists()


def test_a_trim_runs_at_most_once_a_day(cdir: Path) -> None:
    now = time.time()
    (old,) = _stored(cdir, "0.04")
    _age(old, 30 * DAY, now)
    _stamp(cdir).write_text(f"{int(now - DAY + 60)}\n")  # 23 h 59 min ago
    assert cache.trim_if_due(cdir, now) is None and old.exists()
    assert cache.trim_if_due(cdir, now + 120) == 1 and not old.exists()


def test_a_stamp_from_the_future_or_unreadable_is_not_trusted(cdir: Path) -> None:
    """A clock set back (or a stamp written by a skewed machine sharing the folder) would
    otherwise stop trimming until that date; a damaged stamp, forever."""
    now = time.time()
    for stamp in (f"{int(now + 30 * DAY)}\n", "not a time\n"):
        (old,) = _stored(cdir, "0.05")
        _age(old, 6 * DAY, now)
        _stamp(cdir).write_text(stamp)
        assert cache.trim_if_due(cdir, now) == 1 and not old.exists()
        assert int(_stamp(cdir).read_text()) == int(now)


def test_a_hit_marks_its_entry_used_once_an_hour(cdir: Path) -> None:
    """The mtime is the entry's last use: refreshed by a hit when over an hour old, so a
    program every build reads is never trimmed; not written again on every hit."""
    now = time.time()
    (entry,) = _stored(cdir, "0.06")
    _age(entry, 2 * 3600, now)
    compile_fresh(FRAG.replace("VALUE", "0.06"))
    assert entry.stat().st_mtime >= now - 1
    _age(entry, 600, now)
    recent = entry.stat().st_mtime
    compile_fresh(FRAG.replace("VALUE", "0.06"))
    assert entry.stat().st_mtime == recent


def test_a_new_cache_starts_the_clock_without_a_walk(cdir: Path) -> None:
    """A cache without a stamp (new, or filled by an fxc before trimming) gets one and is
    first trimmed a day later, so a cold build walks nothing; no folder, no stamp."""
    now = time.time()
    assert cache.trim_if_due(cdir, now) is None and not cdir.exists()
    (old,) = _stored(cdir, "0.07")
    _age(old, 60 * DAY, now)
    assert cache.trim_if_due(cdir, now) is None and old.exists()
    assert int(_stamp(cdir).read_text()) == int(now)
    assert cache.trim_if_due(cdir, now + DAY + 1) == 1 and not old.exists()


def test_a_stamp_that_cannot_be_written_stops_the_trim(cdir: Path) -> None:
    """A cache this process may not write (here a folder where the stamp goes) is not
    walked on every command: the stamp is claimed before the walk."""
    now = time.time()
    (old,) = _stored(cdir, "0.08")
    _age(old, 6 * DAY, now)
    _stamp(cdir).mkdir()
    assert cache.trim_if_due(cdir, now) is None and old.exists()


def test_a_command_ends_with_the_trim_it_is_due(tmp_path: Path) -> None:
    """`fxc compile` (through `cache.using`, as every command and the API) trims at its
    end; its own entries, just used, stay."""
    now = time.time()
    cdir = tmp_path / "cache"
    src = REPO / "examples" / "spheres-1.4.1.dae"
    stale = cdir / cache.FORMAT / "ab" / ("ab" + "0" * 62)  # an older fxc's entry
    stale.parent.mkdir(parents=True)
    stale.write_bytes(b"fxc-cache 1\n")
    _age(stale, 10 * DAY, now)
    _stamp(cdir).write_text(f"{int(now - 3 * DAY)}\n")
    proc = subprocess.run([sys.executable, "-m", "fxc", "compile", str(src), "-o",
                           str(tmp_path / "out"), "--cache-dir", str(cdir)],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert not stale.exists()
    assert int(_stamp(cdir).read_text()) >= int(now)  # the trim ran, and said when
    kept = [p for p in entries(cdir) if p.parent.name != cache.TEMPORARIES and p.name !=
            cache.TRIM_STAMP]
    assert kept  # the compile's own entries


def test_a_command_stopped_does_not_trim(tmp_path: Path) -> None:
    """Ctrl-C (or a failure) ends the command now, not after a walk of every entry."""
    now = time.time()
    cdir = tmp_path / "cache"
    stale = cdir / cache.FORMAT / "cd" / ("cd" + "0" * 62)
    stale.parent.mkdir(parents=True)
    stale.write_bytes(b"fxc-cache 1\n")
    _age(stale, 10 * DAY, now)
    _stamp(cdir).write_text(f"{int(now - 3 * DAY)}\n")
    with pytest.raises(KeyboardInterrupt), cache.using(cdir):
        raise KeyboardInterrupt
    assert stale.exists() and cache.active() is None
    with cache.using(cdir):
        pass
    assert not stale.exists()


# --------------------------------------------------------------------------- generated texts


def compile_example(out: Path, cache_dir: Path) -> tuple[subprocess.CompletedProcess, dict]:
    """`fxc compile examples/spheres-1.4.1.dae` in a fresh process: (the run, with the
    modules it imported in its stderr (-X importtime), the files it wrote)."""
    run = subprocess.run([sys.executable, "-X", "importtime", "-m", "fxc", "compile",
                          str(REPO / "examples" / "spheres-1.4.1.dae"), "-o", str(out),
                          "--cache-dir", str(cache_dir)], capture_output=True, text=True,
                         cwd=REPO)
    assert run.returncode == 0, run.stderr[-2000:]
    return run, {p.relative_to(out).as_posix(): p.read_bytes()
                 for p in sorted(out.rglob("*")) if p.is_file()}


def imported(run: subprocess.CompletedProcess, module: str) -> bool:
    return any(line.rsplit("|", 1)[-1].strip() == module for line in run.stderr.splitlines()
               if line.startswith("import time:"))


def text_entries(directory: Path) -> list[Path]:
    """The cache's generated-text entries (a payload with a vertex and a fragment)."""
    out = []
    for p in entries(directory):
        try:
            value = json.loads(p.read_bytes().split(b"\n", 2)[2])
        except (IndexError, ValueError):
            continue
        if isinstance(value, dict) and "vertex" in value and "fragment" in value:
            out.append(p)
    return out


def test_generated_texts_are_cached_so_a_warm_compile_renders_none(tmp_path: Path) -> None:
    """A compile whose program texts the cache holds renders no template and never imports
    Jinja2, the largest import of a small compile (20-30 ms of 0.2 s): what each `fxc
    compile` under a build engine and each small incremental `fxc build` pays again. Its
    outputs are the cold compile's, byte for byte; a damaged text entry is a miss, rendered
    and written again."""
    cold, first = compile_example(tmp_path / "cold", tmp_path / "c")
    assert imported(cold, "jinja2")
    stored = text_entries(tmp_path / "c")
    assert stored  # a text per variant, with the stages' results
    warm, again = compile_example(tmp_path / "warm", tmp_path / "c")
    assert not imported(warm, "jinja2") and again == first
    for entry in stored:  # damaged: flipped bytes in the payload
        data = bytearray(entry.read_bytes())
        data[-3] ^= 0x20
        entry.write_bytes(bytes(data))
    damaged, third = compile_example(tmp_path / "damaged", tmp_path / "c")
    assert imported(damaged, "jinja2") and third == first
    for entry in stored:  # written again, whole
        _magic, digest, payload = entry.read_bytes().split(b"\n", 2)
        assert digest.decode() == hashlib.sha256(payload).hexdigest()


def test_a_generated_text_is_keyed_on_fxcs_code(cdir: Path, monkeypatch) -> None:
    """The text cache's key holds fxc's code id (its code, templates and profiles): an
    edited template in a checkout, or another fxc, renders again instead of being served
    the old text."""
    from fxc import code_id, generate, templating
    from fxc.document import Loader
    from fxc.pipeline import resolve_file

    doc = resolve_file(Loader(REPO / "examples"), REPO / "examples" / "spheres-1.4.1.dae")
    renders = []
    real = templating.render

    def counted(name, **context):
        renders.append(name)
        return real(name, **context)

    monkeypatch.setattr(templating, "render", counted)

    def generate_all() -> list:
        generate._TEXTS.clear()  # as a new process
        generate._VARIANTS.clear()
        return [generate.generate(m, t) for m in doc.materials for t in ("glsl", "vulkan")]

    first = generate_all()
    assert renders
    done = len(renders)
    assert generate_all() == first and len(renders) == done  # from the cache
    monkeypatch.setattr(code_id, "_code_id", ["another-fxc"])
    assert generate_all() == first and len(renders) == 2 * done  # rendered again


def test_each_thread_has_its_own_cache(tmp_path: Path) -> None:
    """Two threads of a pipeline, one calling `fxc.build_assets(..., cache_dir=D)` and one
    without: the cache was the process's, so the later `using` set it for both (the first
    build's cache was never written, the second's "no cache" used one). A thread keeps
    its own while another changes its."""
    import threading

    mine = tmp_path / "mine"
    inside, changed, looked = threading.Event(), threading.Event(), threading.Event()
    seen: dict[str, object] = {}

    def first() -> None:
        with cache.using(mine):
            inside.set()
            changed.wait()  # the second's `using(None)` is in force now
            seen["first"] = cache.active()
            looked.set()

    def second() -> None:
        inside.wait()
        with cache.using(None):
            seen["second"] = cache.active()
            changed.set()
            looked.wait()  # and stays in force until the first has looked

    threads = [threading.Thread(target=first), threading.Thread(target=second)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert seen == {"first": mine, "second": None}
    assert cache.active() is None  # this thread's own: neither's
