"""fxc._glslang (glslang and SPIRV-Tools in process) against glslangValidator / spirv-val.

Both backends must give the same diagnostics (codes, files, lines, messages), the same
reflection and the same SPIR-V bytes, on every snapshot shader and through the whole
`fxc compile` path on the hand-written test effects (output trees byte-identical). The
extension is built by `make setup`; without it these tests fail, they do not skip.
Real tools only: FXC_GLSLANG picks the backend, nothing is mocked.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from fxc import build as fxbuild
from fxc import glslang, glslang_warm
from fxc.compile import compile_materials
from fxc.pipeline import resolve_files

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
SNAPSHOTS = HERE / "snapshots"
PROGRAMMABLE = HERE / "data" / "programmable"
TARGETS = ["glsl", "gles2", "vulkan"]


@pytest.fixture(scope="module", autouse=True)
def native_built():
    if glslang._native_module() is None:
        pytest.fail("the native glslang extension fxc._glslang is not built "
                    f"({glslang._native_state[1]}): run make setup", pytrace=False)


@pytest.fixture
def use(monkeypatch):
    """use("cli") / use("native"): force a backend, with a cold cache."""
    def _use(which: str) -> None:
        monkeypatch.setenv(glslang.ENV_BACKEND, which)
        glslang.clear_cache()
        assert glslang.backend() == which
    yield _use
    glslang.clear_cache()


def _snapshot_jobs() -> list[tuple[str, str, str, str]]:
    jobs = []
    for p in sorted(SNAPSHOTS.rglob("*")):
        if p.suffix in (".vert", ".frag"):
            target = p.name.split(".")[-2]
            stage = "vertex" if p.suffix == ".vert" else "fragment"
            jobs.append((str(p.relative_to(SNAPSHOTS)), p.read_text(encoding="utf-8"), stage,
                         target))
    return jobs


def _everything(jobs) -> dict:
    """Per snapshot: diagnostics, reflection, SPIR-V and its validation, via the public API."""
    glslang.prefetch((text, stage, target) for _n, text, stage, target in jobs)
    out = {}
    for name, text, stage, target in jobs:
        ok, diags = glslang.check_glsl(text, stage, target, file=name)
        refl, _ = glslang.reflect(text, stage, target, file=name)
        res = glslang.compile_stage(text, stage, target)
        entry = {"ok": ok, "diags": diags, "reflection": refl, "messages": res.messages,
                 "problems": res.problems, "spirv": res.spirv}
        if target == "vulkan":
            blob, sdiags = glslang.compile_spirv(text, stage, file=name)
            entry["compile_spirv"] = (blob, sdiags)
            if blob is not None:
                entry["valid"] = glslang.validate_spirv(blob, file=name + ".spv")
        out[name] = entry
    return out


@pytest.mark.slow
def test_snapshot_shaders_identical_both_ways(use) -> None:
    jobs = _snapshot_jobs()
    assert len(jobs) > 200
    use("cli")
    cli = _everything(jobs)
    runs = glslang.RUNS["native glslang"]
    use("native")
    native = _everything(jobs)
    assert glslang.RUNS["native glslang"] - runs == len({(t, s, g) for _n, t, s, g in jobs})
    assert set(cli) == set(native)
    for name in cli:
        assert native[name] == cli[name], name
    spirv = [e for e in native.values() if e["spirv"] is not None]
    assert len(spirv) > 80 and all(e["valid"] == (True, []) for e in spirv)
    assert all(e["reflection"] is not None for e in native.values())


BROKEN = {
    "undeclared": ("fragment", "glsl", "#version 330 core\nout vec4 c;\nvoid main()\n{\n"
                   "    c = vec4(undeclared_thing);\n}\n"),
    "line_strings": ("vertex", "gles2", "#version 100\n#line 40 3\nattribute vec4 p;\n"
                     "void main() { gl_Position = p * nothing; }\n"),
    "warning": ("fragment", "GLSL 1.10", "#version 110\n#extension GL_EXT_nonsense : warn\n"
                "void main() { gl_FragColor = vec4(1.0); }\n"),
    "vulkan_error": ("fragment", "vulkan", "#version 450\nuniform float loose;\n"
                     "layout(location = 0) out vec4 c;\nvoid main() { c = vec4(loose); }\n"),
    "es_in_desktop": ("fragment", "gles2", "#version 100\nvoid main() { gl_FragColor = 1; }\n"),
    "no_main": ("vertex", "glsl", "#version 330 core\nvoid f() {}\n"),
    "nul": ("vertex", "glsl", "#version 330 core\nvoid main() {}\n\0 garbage after a NUL"),
    "include": ("fragment", "GLSL 1.10", "#version 110\n#extension GL_GOOGLE_include_directive"
                " : require\n#include \"nowhere.glsl\"\nvoid main() {}\n"),
}


class _Lang:
    """A source language as fxc.programmable passes it: a name and no arguments."""

    def __init__(self, name: str) -> None:
        self.name, self.glslang_args, self.spirv = name, (), False


def _target(t: str):
    return t if t in TARGETS else _Lang(t)


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_raw_output_and_messages_identical(case: str, use) -> None:
    """What glslangValidator prints, byte for byte, and what fxc makes of it."""
    stage, target, text = BROKEN[case]
    _, args, spirv = glslang._target_args(_target(target))
    units = [(f"shader.{glslang.STAGES[stage]}", text)]
    cli = glslang._glslang_cli(units, args, spirv, reflect=True)
    native = glslang._glslang_native(units, glslang._native_options(args), spirv, reflect=True)
    assert (native.status, native.out, native.spirv) == (cli.status, cli.out, cli.spirv)
    use("cli")
    want = glslang.compile_stage(text, stage, _target(target))
    use("native")
    got = glslang.compile_stage(text, stage, _target(target))
    assert got == want
    if case != "nul":
        assert got.messages, case


def test_link_identical_both_ways(use) -> None:
    vert = "#version 330 core\nout vec3 v_a;\nvoid main() { v_a = vec3(1.0); gl_Position = " \
           "vec4(0.0); }\n"
    frag = "#version 330 core\nin vec4 v_a;\nout vec4 c;\nvoid main() { c = v_a; }\n"
    good = frag.replace("vec4 v_a", "vec3 v_a").replace("c = v_a", "c = vec4(v_a, 1.0)")
    vk = {s: t.replace("330 core", "450").replace("out vec3", "layout(location = 0) out vec3")
          .replace("in vec", "layout(location = 0) in vec")
          .replace("out vec4 c", "layout(location = 0) out vec4 c") for s, t in
          (("v", vert), ("f", frag), ("g", good))}
    for target, v, f, ok in (("glsl", vert, frag, False), ("glsl", vert, good, True),
                             ("vulkan", vk["v"], vk["f"], False),
                             ("vulkan", vk["v"], vk["g"], True)):
        use("cli")
        want = glslang.link_program(v, f, target)
        use("native")
        got = glslang.link_program(v, f, target)
        assert got == want and got[0] is ok, (target, got)
        if not ok:
            assert any(d.code == "FXC100" and "link" in d.message for d in got[1]), got


@pytest.mark.parametrize("blob", [b"\x03\x02\x23\x07" + b"\0" * 16, b"\0" * 20, b"",
                                  b"\x03\x02\x23\x07\0\0\1\0\0\0\0\0\1\0\0\0\0\0\0\0\0",
                                  b"\x03\x02\x23\x07\0\0\1\0\0\0\0\0\x20\0\0\0\0\0\0\0"
                                  b"\x11\0\2\0\1\0\0\0"])
def test_validation_identical_both_ways(blob: bytes, use) -> None:
    use("cli")
    want = glslang.validate_spirv(blob, file="m.spv")
    use("native")
    got = glslang.validate_spirv(blob, file="m.spv")
    assert got == want and not got[0] and got[1][0].code == "FXC103"


def test_validation_names_ids_as_spirv_val_does(use) -> None:
    """The extension validates without the validator's friendly names first (it then
    skips naming every id), and a module it has anything to say about again with them:
    a module made invalid by hand (an OpLoad's result type changed) reads the same both
    ways, ids named as spirv-val names them (`'11[%colour]'`, `%float`), and a valid one
    still validates."""
    import struct

    text = ("#version 440\nlayout(location = 0) in vec4 colour;\n"
            "layout(location = 0) out vec4 result;\nvoid main() { result = colour * 2.0; }\n")
    use("native")
    run = glslang._glslang([("shader.frag", text)], ("-V", "--target-env", "vulkan1.0"),
                           True, reflect=False)
    blob = run.spirv[0]
    words = list(struct.unpack(f"<{len(blob) // 4}I", blob))
    i, float_type = 5, None
    while i < len(words):
        size, op = words[i] >> 16, words[i] & 0xFFFF
        if op == 22:  # OpTypeFloat
            float_type = words[i + 1]
        elif op == 61:  # OpLoad: result type, result, pointer
            words[i + 1] = float_type
            break
        i += size
    bad = struct.pack(f"<{len(words)}I", *words)
    assert glslang.validate_spirv(blob, file="ok.spv") == (True, [])
    use("cli")
    want = glslang.validate_spirv(bad, file="m.spv")
    use("native")
    got = glslang.validate_spirv(bad, file="m.spv")
    assert got == want and not got[0]
    assert "'11[%colour]'" in got[1][0].message and "%float" in got[1][0].message


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def _compile(names: list[Path], out: Path):
    docs = resolve_files(names, PROGRAMMABLE)
    items = [(d.source, d.collada_version, list(d.materials), list(d.diagnostics))
             for d in docs]
    _, diags = compile_materials(items, out, TARGETS)
    return [(d.severity, d.code, d.file, d.line, d.message) for d in diags]


@pytest.mark.slow
def test_hand_written_effects_compile_identically(use, tmp_path: Path) -> None:
    names = sorted(PROGRAMMABLE.glob("*.dae")) + sorted((PROGRAMMABLE / "negative").glob("*.dae"))
    assert len(names) >= 10
    use("cli")
    want = _compile(names, tmp_path / "cli")
    use("native")
    got = _compile(names, tmp_path / "native")
    assert got == want
    assert any(c.startswith("FXC30") for _s, c, *_ in got)  # the negative ones say something
    assert not any(c in ("FXC102", "FXC104", "FXC106") for _s, c, *_ in got)
    cli_tree, native_tree = _tree(tmp_path / "cli"), _tree(tmp_path / "native")
    assert native_tree == cli_tree
    assert any(n.endswith(".spv") for n in native_tree)


@pytest.mark.slow
def test_output_does_not_depend_on_jobs(tmp_path: Path) -> None:
    """`fxc compile -j 1` and `-j 8` (native, GIL released) write the same bytes."""
    names = [str(p) for p in sorted(PROGRAMMABLE.glob("*.dae"))] + [str(REPO / "examples")]
    for n in ("1", "8"):  # each with a cold persistent cache of its own (fxc/cache.py)
        env = dict(os.environ, PYTHONPATH=str(REPO), FXC_GLSLANG="native",
                   FXC_CACHE_DIR=str(tmp_path / f"cache-{n}"))
        proc = subprocess.run([sys.executable, "-m", "fxc", "compile", *names, "-j", n,
                               "-o", str(tmp_path / n), "--root", str(REPO)], env=env,
                              capture_output=True, text=True, check=False, cwd=REPO)
        assert "Traceback" not in proc.stderr, proc.stderr
    assert _tree(tmp_path / "1") == _tree(tmp_path / "8")
    assert (tmp_path / "1" / "manifest.json").is_file()


def test_threads_give_the_cached_answer(use) -> None:
    """Many threads compiling the same texts at once agree with one thread."""
    jobs = [j for j in _snapshot_jobs() if j[3] == "vulkan"][:24]
    use("native")
    serial = {n: glslang.compile_stage(t, s, g) for n, t, s, g in jobs}
    glslang.clear_cache()
    with ThreadPoolExecutor(max_workers=8) as pool:
        results = list(pool.map(lambda j: (j[0], glslang._compile(j[1], j[2], j[3])),
                                jobs * 4))
    for name, r in results:
        assert (r.ok, r.spirv, r.reflection) == (serial[name].ok, serial[name].spirv,
                                                   serial[name].reflection), name


def test_fallback_note_and_forced_backends(monkeypatch) -> None:
    monkeypatch.delenv(glslang.ENV_BACKEND, raising=False)
    assert glslang.backend() == "native" and glslang.backend_notes() == []
    monkeypatch.setenv(glslang.ENV_BACKEND, "cli")
    assert glslang.backend() == "cli" and glslang.backend_notes() == []
    # as if the extension were not built (the module is there: pretend it failed to import)
    monkeypatch.setattr(glslang, "_native_state", [None, "No module named 'fxc._glslang'"])
    monkeypatch.delenv(glslang.ENV_BACKEND)
    assert glslang.backend() == "cli"
    [note] = glslang.backend_notes()
    assert (note.severity, note.code) == ("info", "FXC106")
    assert "native glslang extension not built" in note.message
    monkeypatch.setenv(glslang.ENV_BACKEND, "native")
    glslang.clear_cache()
    ok, diags = glslang.check_glsl("#version 100\nvoid main() {}\n", "vertex", "gles2")
    assert not ok and [d.code for d in diags] == ["FXC102"] and "make setup" in diags[0].message
    glslang.clear_cache()


def test_cli_prints_the_note_once_with_v(tmp_path: Path) -> None:
    """Without the extension (hidden from the import system here), -v shows FXC106 once."""
    script = ("import sys; sys.modules['fxc._glslang'] = None\n"
              "from fxc.cli import main\nsys.exit(main())\n")
    env = {k: v for k, v in os.environ.items() if k != glslang.ENV_BACKEND}
    env["PYTHONPATH"] = str(REPO)
    env["FXC_CACHE_DIR"] = str(tmp_path / "cache")
    proc = subprocess.run([sys.executable, "-c", script, "compile", "-v",
                           str(PROGRAMMABLE / "gles2_15.dae"), "-o", str(tmp_path / "o")],
                          env=env, capture_output=True, text=True, check=False)
    assert proc.stderr.count("FXC106") == 1, proc.stderr
    assert proc.returncode == 0, proc.stderr


def _chain(terms: int) -> str:
    """A fragment shader whose one expression is `terms` deep: x+x+...+x."""
    return ("#version 330 core\nout vec4 c;\nvoid main() { float x = 1.0; c = vec4("
            + "+".join(["x"] * terms) + "); }\n")


def test_deep_expressions_do_not_crash_the_process(use) -> None:
    """glslang recurses per tree level: 60 000 levels overflow glslangValidator's 8 MiB
    stack (it crashes), not the extension's 512 MiB one; a text long enough to overflow
    that goes to the CLI, whose crash is one diagnostic."""
    use("native")
    deep = _chain(60_000)
    assert len(deep) < glslang.NATIVE_MAX_TEXT
    ok, diags = glslang.check_glsl(deep, "fragment", "glsl")
    assert ok, diags
    huge = _chain(glslang.NATIVE_MAX_TEXT // 2 + 10)
    assert len(huge) > glslang.NATIVE_MAX_TEXT
    before = glslang.RUNS["glslangValidator"]
    ok, diags = glslang.check_glsl(huge, "fragment", "glsl")
    assert glslang.RUNS["glslangValidator"] == before + 1
    assert not ok and [d.code for d in diags] == ["FXC100"], diags
    assert "exited with status" in diags[0].message


def test_a_compile_on_a_small_stack_moves_to_a_big_one(use) -> None:
    """The extension compiles on the calling thread when what is left of its stack is
    ample for the text, else on a 512 MiB thread of its own: a Python thread with a 256 KiB
    stack takes a 3 000-level expression (about 0.7 MiB of glslang's stack) and a short
    shader alike. Run in a child process: a compile that stayed on the small stack
    crashes it, which this test then reports."""
    use("native")
    script = (
        "import threading\n"
        "from fxc import glslang\n"
        f"deep = {_chain(3_000)!r}\n"
        "short = '#version 330 core\\nout vec4 c;\\nvoid main() { c = vec4(1.0); }\\n'\n"
        "out = []\n"
        "threading.stack_size(256 << 10)\n"
        "t = threading.Thread(target=lambda: out.extend(\n"
        "    glslang.check_glsl(s, 'fragment', 'glsl')[0] for s in (deep, short)))\n"
        "t.start(); t.join()\n"
        "print(out)\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env={**os.environ, glslang.ENV_BACKEND: "native"})
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert proc.stdout.strip() == "[True, True]", proc.stdout


def test_native_reads_no_include_files(use) -> None:
    """glslangValidator resolves `#include` against its working folder (a private temporary
    one, so `../../etc/...` leaves it); the extension refuses every include."""
    use("native")
    text = ("#version 110\n#extension GL_GOOGLE_include_directive : require\n"
            "#include \"../../../../../../etc/hostname\"\nvoid main() {}\n")
    ok, diags = glslang.check_glsl(text, "fragment", "gles2")
    assert not ok and diags[0].line == 3
    assert "Could not process include directive" in diags[0].message


def test_warm_up_counts_and_caches_nothing(monkeypatch, tmp_path: Path) -> None:
    """glslang.warm_up builds the tables on a thread: no compile counted, no result kept
    (in memory or on disk), and it runs once per process at most."""
    from fxc import cache

    monkeypatch.setattr(glslang_warm, "_threads", [])
    monkeypatch.setattr(glslang_warm, "cpus", lambda: 2)
    runs = dict(glslang.RUNS)
    glslang.clear_cache()
    with cache.using(tmp_path / "cache"):
        glslang.warm_up(TARGETS)
        assert len(glslang_warm._threads) == 1
        glslang.warm_up(TARGETS)  # once
        assert len(glslang_warm._threads) == 1
        glslang.warmed()
        assert not glslang.warming()
    assert glslang.RUNS == runs
    assert not (tmp_path / "cache").exists()


def test_the_command_warms_up_for_what_it_compiles(tmp_path: Path) -> None:
    """`fxc.__main__` starts the warm-up from the raw arguments (glslang_warm.command_plan)
    for the commands that compile and their targets, a build only into an OUTDIR without an
    index (as fxc.build decides), and never for help, other commands or a usage error."""
    plan = glslang_warm.command_plan
    every = tuple(TARGETS)
    assert plan(["compile", "a.dae", "-o", "out"]) == (every, ())
    assert plan(["lint", "a.dae", "--target", "gles2"]) == (("gles2",), ())
    assert plan(["compile", "a.dae", "--target=vulkan", "--target", "glsl"]) == \
        (("vulkan", "glsl"), ())
    out = tmp_path / "out"
    assert plan(["build", "assets", "-o", str(out)]) == (every, glslang_warm.BUILD_LANGUAGES)
    assert plan(["build", "assets", f"--output={out}", "--target", "glsl"]) == \
        (("glsl",), glslang_warm.BUILD_LANGUAGES)
    out.mkdir()
    (out / fxbuild.INDEX).write_text("{}")  # built before: its stages are likely cached
    assert plan(["build", "assets", f"-o{out}"]) is None
    for argv in ([], ["inspect", "a.dae"], ["preview", "a.dae"], ["--version"],
                 ["compile", "--help"], ["compile", "a.dae", "--target", "metal"],
                 ["build", "assets"]):
        assert plan(argv) is None, argv


def test_the_command_keeps_its_usage_errors_with_a_warm_up_running(tmp_path: Path) -> None:
    """`fxc compile` without its arguments starts the warm-up (the plan sees a compile) and
    then fails argparse: exit 2 and argparse's message, as without the warm-up; --help 0."""
    for argv, rc, text in ((["compile"], 2, b"the following arguments are required"),
                           (["compile", "--help"], 0, b"usage: fxc compile")):
        proc = subprocess.run([sys.executable, "-m", "fxc", *argv], capture_output=True,
                              cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)},
                              check=False)
        assert proc.returncode == rc and text in proc.stderr + proc.stdout, proc
        assert b"Traceback" not in proc.stderr


def test_fxc_command_exits_with_a_warm_up_running(tmp_path: Path) -> None:
    """`fxc compile` of a document whose stages are all cached need not wait for the
    warm-up (`fxc.__main__` starts it first; fxc.cli.run leaves with os._exit once the
    streams are flushed): its output,
    messages and exit status are those of the cold run, which needed the tables."""
    doc = REPO / "examples" / "spheres-1.4.1.dae"
    env = {**os.environ, "FXC_CACHE_DIR": str(tmp_path / "cache")}
    runs = []
    for k in range(2):  # cold, then every stage cached
        runs.append(subprocess.run(
            [sys.executable, "-m", "fxc", "compile", str(doc), "-o", str(tmp_path / f"o{k}")],
            capture_output=True, env=env, cwd=REPO, check=False))
    assert [r.returncode for r in runs] == [0, 0]
    assert runs[0].stderr.replace(b"o0", b"o1") == runs[1].stderr
    assert (tmp_path / "o0" / "manifest.json").read_bytes() == \
        (tmp_path / "o1" / "manifest.json").read_bytes()


_STARTS = r"""
import json, sys
from fxc import glslang_warm
glslang_warm.for_command(sys.argv[1:])
print(json.dumps({"thread": bool(glslang_warm._threads),
                  "profiles_loaded": "fxc.targets" in sys.modules,
                  "dataclasses_loaded": "dataclasses" in sys.modules}))
glslang_warm.wait()
"""


def _start(prefix: Path, *argv: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONPYCACHEPREFIX": str(prefix)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env.pop(glslang_warm.ENV_WARM_UP, None)
    proc = subprocess.run([sys.executable, "-c", _STARTS, *argv], capture_output=True,
                          text=True, env=env, check=False)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_the_warm_up_starts_from_its_remembered_jobs(tmp_path: Path, monkeypatch) -> None:
    """The first `fxc compile` works out the warm-up's jobs from the target profiles and
    keeps them beside glslang_warm's bytecode; the next starts its thread from them
    before the profiles (and their TOML parser, the dataclasses) are loaded. A profile
    that changed since (its mtime or size) makes it work them out again."""
    prefix = tmp_path / "pycache"
    first = _start(prefix, "compile", "a.dae")
    if glslang_warm.cpus() < 2:  # no warm-up on one core, nothing to remember
        assert not first["thread"] and not list(prefix.rglob("*.warm-up"))
        return
    assert first["thread"] and first["profiles_loaded"]
    (kept,) = prefix.rglob("glslang_warm.*.warm-up")
    second = _start(prefix, "compile", "a.dae")
    assert second == {"thread": True, "profiles_loaded": False, "dataclasses_loaded": False}

    from fxc import pycache_files

    known = pycache_files.read(str(kept))
    assert set(known) == {*TARGETS, glslang_warm._JOBS_KEY}
    assert known[glslang_warm._JOBS_KEY] == glslang_warm._jobs_key()
    for name in TARGETS:  # what was kept is what the profiles say now
        assert known[name][2] == glslang_warm._target_job(name)
    path, (mtime_ns, size), job = known["vulkan"]
    assert path.endswith("vulkan.toml") and size == os.stat(path).st_size
    known["vulkan"] = (path, (mtime_ns - 1, size), job)  # as if the profile was edited
    monkeypatch.setattr(sys, "dont_write_bytecode", False)  # this process's: as make's
    pycache_files.write(str(kept), known)
    assert _start(prefix, "compile", "a.dae")["profiles_loaded"]
    assert not _start(prefix, "compile", "a.dae")["profiles_loaded"]  # written again
    known = pycache_files.read(str(kept))
    known[glslang_warm._JOBS_KEY] = ("an older fxc's warm-up shader",)
    pycache_files.write(str(kept), known)
    assert _start(prefix, "compile", "a.dae")["profiles_loaded"]
