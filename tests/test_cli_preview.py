"""`fxc preview` as a user runs it: one image, a contact sheet, the batch index, exit codes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from PIL import Image

from fxc.preview import LABEL_HEIGHT

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = "examples/spheres-1.5.0.dae"


def fxc(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-m", "fxc", *args], capture_output=True,
                          text=True, cwd=REPO, env=env, check=False)


def inspect_order(*docs: str) -> list[tuple[str, str]]:
    r = fxc("inspect", "--json", *docs)
    return [(d["source"], m["id"]) for d in json.loads(r.stdout)["documents"]
            for m in d["materials"]]


def test_contact_sheet_and_single_material(tmp_path):
    sheet = tmp_path / "sheet.png"
    r = fxc("preview", EXAMPLE, "--size", "40", "-o", str(sheet))
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(sheet) and "Traceback" not in r.stderr
    n = len(inspect_order(EXAMPLE))  # six materials: a 3 x 2 grid of labelled tiles
    assert n == 6 and Image.open(sheet).size == (3 * 40, 2 * (40 + LABEL_HEIGHT))

    one = tmp_path / "one.png"
    r = fxc("preview", EXAMPLE, "--material", "mat-clay", "--backend", "vulkan",
            "--size", "48", "-o", str(one))
    assert r.returncode == 0, r.stderr
    img = Image.open(one)
    assert img.size == (48, 48)
    r, g, b = img.convert("RGB").getpixel((24, 24))  # the terracotta clay in the middle
    assert r > g > b, (r, g, b)


def test_batch_index_follows_inspect_order(tmp_path):
    docs = ("examples/spheres-1.4.1.dae", "examples/hand-written-1.5.0.dae")
    out = tmp_path / "previews"
    r = fxc("preview", *docs, "--out-dir", str(out), "--backend", "gl", "--backend", "gles2",
            "--size", "32")
    assert r.returncode == 0, r.stderr
    index = json.loads((out / "index.json").read_text())
    order = inspect_order(*docs)
    assert [(e["source"], e["material"]) for e in index] == [x for x in order for _ in (0, 1)]
    assert [e["backend"] for e in index] == ["gl", "gles2"] * len(order)
    for e in index:
        assert not Path(e["image"]).is_absolute()
        assert Image.open(out / e["image"]).size == (32, 32)  # no label in the batch form
        assert isinstance(e["diagnostics"], list)


def test_failures_write_nothing_and_exit_1(tmp_path):
    png = tmp_path / "x.png"
    r = fxc("preview", EXAMPLE, "--material", "nope", "-o", str(png))
    assert r.returncode == 1 and "FXC221" in r.stderr and "mat-clay" in r.stderr
    assert not png.exists()
    # glsl15_program's effect has no technique gles2 compiles
    r = fxc("preview", "tests/data/programmable/glsl15_program.dae", "--material", "glass",
            "--backend", "gles2", "-o", str(png))
    assert r.returncode == 1 and "FXC315" in r.stderr and "FXC223" in r.stderr, r.stderr
    assert not png.exists() and r.stdout == ""
    r = fxc("preview", EXAMPLE, "-o", str(png), "--out-dir", str(tmp_path))
    assert r.returncode == 2 and "Traceback" not in r.stderr


# --------------------------------------------------------------------------- what entries say


def _hostile_root(tmp_path: Path) -> Path:
    """A root with a plain document, the include bomb (16 files each including the next
    four times), a shader array past shader_array_elements (two materials of one effect)
    and a macro bomb: test_limits' and test_hostile_batch's inputs."""
    from test_hostile_batch import _macro_bomb_fragment
    from test_limits import _common, _hand_written

    root = tmp_path / "root"
    inc = root / "include-bomb"
    inc.mkdir(parents=True)
    for i in range(16):
        nxt = "\n".join([f'#include "f{i + 1}.glsl"'] * 4) if i < 15 else ""
        (inc / f"f{i}.glsl").write_text(f"// file {i}\n{nxt}\n")
    one = '<material id="m"><instance_effect url="#fx"/></material>'
    clean = ('<effect id="fx2"><profile_COMMON><technique sid="t"><constant><emission>'
             "<color>1 0 0 1</color></emission></constant></technique></profile_COMMON>"
             "</effect></library_effects>")
    (root / "include-bomb.dae").write_text(  # and a material of a clean effect
        _hand_written(fragment='#include "include-bomb/f0.glsl"')
        .replace(one, one + '<material id="clean"><instance_effect url="#fx2"/></material>')
        .replace("</library_effects>", clean))
    (root / "plain.dae").write_text(_common())
    (root / "huge-array.dae").write_text(_hand_written(vertex="in vec4 big[1000000000];")
                                         .replace(one, one + one.replace('"m"', '"m2"')))
    (root / "macro-bomb.dae").write_text(_hand_written(fragment=_macro_bomb_fragment()))
    return root


def _entries(out: Path) -> dict[tuple[str, str, str], list[dict]]:
    index = json.loads((out / "index.json").read_text())
    return {(e["source"], e["material"], e["backend"]): e["diagnostics"] for e in index}


def test_an_entry_holds_its_documents_diagnostics_at_included_files(tmp_path):
    """The include bomb's FXC028 is at include-bomb/f14.glsl, which names no document:
    the entry of the material whose shader read that file lists it (it was `[]`); the
    document's other material, of another effect, and the other document do not."""
    root = _hostile_root(tmp_path)
    out = tmp_path / "previews"
    r = fxc("preview", "--root", str(root), str(root / "include-bomb.dae"),
            str(root / "plain.dae"), "--out-dir", str(out), "--backend", "gl", "--size", "16")
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert "include-bomb/f14.glsl:3: error FXC028" in r.stderr
    assert r.stderr.count("FXC028") == 1  # reported once, as before
    entries = _entries(out)
    bomb = entries["include-bomb.dae", "m", "gl"]
    assert [(d["code"], d["file"], d["line"]) for d in bomb] == \
        [("FXC028", "include-bomb/f14.glsl", 3)], bomb
    assert entries["include-bomb.dae", "clean", "gl"] == []
    assert entries["plain.dae", "m", "gl"] == []


def test_nothing_to_render_says_why_per_target(tmp_path):
    """FXC213 for a material whose technique for the target exists but did not compile
    names the errors it had there (it said "the effect has no technique for it, see
    FXC315", and that FXC315 was about gles2); gles2, which has no technique, keeps that
    wording. The second material of the same effect, whose errors compile reports once
    under the first, and vulkan, whose are under glsl, name them too."""
    root = _hostile_root(tmp_path)
    out = tmp_path / "previews"
    r = fxc("preview", "--root", str(root), str(root / "huge-array.dae"),
            str(root / "macro-bomb.dae"), "--out-dir", str(out), "--backend", "gl",
            "--backend", "gles2", "--backend", "vulkan", "--size", "16",
            "--limit", "tool_memory_bytes=256MiB")
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    entries = _entries(out)
    for (source, code), mat, (backend, target) in (
            (pair, m, bt) for pair in (("huge-array.dae", "FXC319"), ("macro-bomb.dae",
                                                                      "FXC304"))
            for m in (("m", "m2") if pair[0] == "huge-array.dae" else ("m",))
            for bt in (("gl", "glsl"), ("vulkan", "vulkan"))):
        diags = entries[source, mat, backend]
        said = [d["message"] for d in diags if d["code"] == "FXC213"]
        assert said == [f"{backend}: material {mat}: nothing to render for target {target} "
                        f"(its program for {target} did not compile; see the errors above: "
                        f"{code})"], (source, mat, backend, diags)
        assert [d["code"] for d in diags] == [code, "FXC213"], diags  # the error, listed
        gles2 = entries[source, mat, "gles2"]
        assert [d["code"] for d in gles2] == ["FXC315", "FXC213"], gles2
        assert gles2[1]["message"].endswith(
            "nothing to render for target gles2 (the effect has no technique for it, see "
            "FXC315)")
    # the macro bomb: glslangValidator stopped by the memory limit, said as such
    assert ("macro-bomb.dae:60: error FXC304: glslang (GLSL 3.30, fragment): glslangValidator"
            " was stopped (SIGABRT, out of memory) after exceeding fxc's tool memory limit of "
            "256 MiB (raise it with --limit tool_memory_bytes=512MiB)") in r.stderr, r.stderr


def test_a_batch_writes_each_image_as_it_comes_and_lets_it_go(tmp_path, monkeypatch):
    """`--out-dir`: each preview's PNG is written when it is rendered and its pixels let
    go; the batch held every image until the end (256 KB each at 256 px: 10 GB for 10,000
    materials on four backends). The index and the files are what they were."""
    import weakref

    from fxc import preview

    alive: list[weakref.ref] = []
    most = [0]
    rendered_items, png_bytes = preview.rendered_items, preview.png_bytes

    def watched(*args, **kwargs):
        for r in rendered_items(*args, **kwargs):
            if r.image is not None:
                alive.append(weakref.ref(r.image))
            yield r

    def encoded(image):
        most[0] = max(most[0], sum(ref() is not None for ref in alive))
        return png_bytes(image)

    monkeypatch.setattr(preview, "rendered_items", watched)
    monkeypatch.setattr(preview, "png_bytes", encoded)
    docs = [str(REPO / "examples" / n) for n in ("spheres-1.4.1.dae", "spheres-1.5.0.dae")]
    index, _ = preview.preview_documents(docs, REPO, ["gl", "gles2"], 16, tmp_path / "out")
    images = [e["image"] for e in index if e["image"]]
    assert len(images) >= 10 and len(alive) == len(images)
    assert most[0] == 1  # the one being written, no earlier one
    assert sorted(p.name for p in (tmp_path / "out").glob("*.png")) == sorted(images)
    assert json.loads((tmp_path / "out" / "index.json").read_text()) == index


def test_a_batch_is_compiled_and_rendered_a_chunk_of_documents_at_a_time(tmp_path,
                                                                          monkeypatch):
    """`--out-dir` takes its documents `CHUNK_DOCUMENTS` at a time (resolved, compiled,
    rendered, let go): every document resolved and one manifest of them all were held
    before the first frame. Any chunk size gives the same images, index and diagnostics
    (the run's notes once, not once a chunk)."""
    from corpus import all_documents
    from fxc import preview
    from fxc.diagnostics import make
    from fxc.preview_reuse import STATE

    docs = [str(p) for p in all_documents()[:12]] + [str(REPO / EXAMPLE)]
    note = make("info", "FXC107", "cache not written")  # about the run: each compile says it
    runs = {}
    for chunk in (1000, 5):
        monkeypatch.setattr(preview, "CHUNK_DOCUMENTS", chunk)
        compiled: list[int] = []
        compile_materials = preview.compile_materials

        def counted(items, *args, compiled=compiled, compile_materials=compile_materials,
                    **kwargs):
            compiled.append(len(items))
            manifest, diags = compile_materials(items, *args, **kwargs)
            return manifest, [*diags, note]

        monkeypatch.setattr(preview, "compile_materials", counted)
        out = tmp_path / str(chunk)
        index, diags = preview.preview_documents(docs, REPO, ["gl"], 16, out)
        runs[chunk] = (index, {p.name: p.read_bytes() for p in out.iterdir()
                               if p.name != STATE},  # its images' mtimes differ
                       sorted(d.format() for d in diags))
        assert compiled == ([13] if chunk == 1000 else [5, 5, 3]), compiled
        assert len(set(runs[chunk][2])) == len(runs[chunk][2])  # each once
        assert sum("FXC107" in d for d in runs[chunk][2]) == 1
    assert runs[5] == runs[1000]
    assert len(runs[5][0]) > 13


def test_a_contact_sheet_past_sheet_pixels_is_refused_before_rendering(tmp_path,
                                                                       monkeypatch):
    """`-o` of a document with more materials than `sheet_pixels` holds: FXC224, exit 1,
    nothing rendered and nothing written (2,000 materials made an 11,520 x 12,330 sheet,
    held whole); `--material ID` or a larger limit renders as before."""
    from fxc.render import worker

    starts: list[str] = []
    start = worker.BackendProcess._start
    monkeypatch.setattr(worker.BackendProcess, "_start",
                        lambda self: (starts.append(self.backend), start(self))[1])
    from fxc.cli import main

    png = tmp_path / "sheet.png"
    assert main(["preview", str(REPO / EXAMPLE), "-o", str(png), "--size", "16",
                 "--limit", "sheet_pixels=100"]) == 1
    assert not png.exists() and starts == []
    assert main(["preview", str(REPO / EXAMPLE), "-o", str(png), "--size", "16"]) == 0
    assert png.is_file() and starts == ["gl"]


def test_a_size_that_is_no_tile_is_a_usage_error(tmp_path, capsys):
    """--size out of 8-4096 (or not a whole number): exit status 2, one line, nothing
    rendered; the Python API raises ValueError with the same words."""
    from fxc.cli import main

    png = tmp_path / "p.png"
    for size in ("0", "7", "4097"):
        assert main(["preview", str(REPO / EXAMPLE), "-o", str(png), "--size", size]) == 2
        assert capsys.readouterr().err == (f"fxc preview: error: --size must be a whole "
                                           f"number between 8 and 4096, not {size}\n")
    assert not png.exists()


def test_an_out_dir_that_cannot_be_written_is_one_error_and_nothing_rendered(
        tmp_path, monkeypatch, capsys):
    """`--out-dir` where a file stands (or a read-only mount): every material rendered,
    then an FXC220 per image and one for the index, and still "index.json (N previews)"
    on stdout. Now one error, exit 1, no frame, no success line."""
    from fxc.cli import main
    from fxc.render import worker

    starts: list[str] = []
    start = worker.BackendProcess._start
    monkeypatch.setattr(worker.BackendProcess, "_start",
                        lambda self: (starts.append(self.backend), start(self))[1])
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    assert main(["preview", str(REPO / EXAMPLE), "--out-dir", str(blocked), "--size", "16",
                 "--backend", "gl"]) == 1
    out, err = capsys.readouterr()
    assert out == "" and starts == []
    assert err.splitlines() == [f"{blocked}: error FXC220: could not write into {blocked}: "
                                "exists and is not a folder; nothing was rendered"]
    # named with a trailing slash: still no success line (the error names `file`)
    assert main(["preview", str(REPO / EXAMPLE), "--out-dir", f"{blocked}/", "--size", "16",
                 "--backend", "gl"]) == 1
    assert capsys.readouterr().out == ""
    assert main(["preview", str(REPO / EXAMPLE), "--out-dir", str(tmp_path / "ok"),
                 "--size", "16", "--backend", "gl"]) == 0
    assert capsys.readouterr().out.startswith(f"{tmp_path / 'ok' / 'index.json'} (")


def test_a_batch_removes_the_images_of_the_last_batch_it_does_not_make(tmp_path):
    """`--out-dir` again with fewer materials (a document dropped, a material deleted, one
    that no longer renders): the last batch's pictures of those stayed beside the new
    index, and a folder viewer or a published page still showed them. Now the images
    the last index named and this one does not are removed once this index is written;
    nothing else is (a person's file, a name no fxc index holds, a path out of the
    folder that a damaged index names)."""
    from fxc import preview

    out = tmp_path / "out"
    docs = [str(REPO / "examples" / n) for n in ("spheres-1.4.1.dae", "spheres-1.5.0.dae")]
    first, _ = preview.preview_documents(docs, REPO, ["gl"], 16, out)
    (out / "notes.png").write_bytes(b"mine")
    kept, _ = preview.preview_documents(docs[:1], REPO, ["gl"], 16, out)
    images = {e["image"] for e in kept}
    assert images and images < {e["image"] for e in first}
    assert {p.name for p in out.glob("*.png")} == images | {"notes.png"}
    (tmp_path / "outside.png").write_bytes(b"not fxc's")
    (out / "index.json").write_text(json.dumps(
        [{"image": "../outside.png"}, {"image": "sub/x.png"}, {"image": 3}, "x"]))
    preview.preview_documents(docs[:1], REPO, ["gl"], 16, out)
    assert (tmp_path / "outside.png").read_bytes() == b"not fxc's"
    assert {p.name for p in out.glob("*.png")} == images | {"notes.png"}


def test_a_batch_and_a_build_do_not_take_each_others_folder(tmp_path):
    """`fxc preview --out-dir OUT` into a build's OUTDIR replaced the build's index.json
    (what everything reading OUTDIR goes by), and `fxc build -o DIR` into a preview
    folder replaced the preview's: each is now refused before it writes anything."""
    from fxc import build as fxbuild
    from fxc import preview
    from fxc.inputs import asset_root

    doc = REPO / "examples" / "spheres-1.4.1.dae"
    built = tmp_path / "built"
    fxbuild.build([doc], built, asset_root([doc]), ["glsl"])
    index = (built / "index.json").read_bytes()
    images, diags = preview.preview_documents([doc], REPO, ["gl"], 16, built)
    assert images == [] and [d.code for d in diags] == ["FXC220"]
    assert "build's OUTDIR" in diags[0].message
    assert (built / "index.json").read_bytes() == index and not list(built.glob("*.png"))

    shown = tmp_path / "shown"
    preview.preview_documents([doc], REPO, ["gl"], 16, shown)
    before = sorted(p.name for p in shown.iterdir())
    r = fxc("build", str(doc), "-o", str(shown), "--no-cache")
    assert r.returncode == 2 and "holds an fxc preview batch" in r.stderr, r.stderr
    assert sorted(p.name for p in shown.iterdir()) == before
