"""The diagnostic catalogue (fxc/diagnostics.py) against what fxc really reports.

- every code has a help text (fxc/diagnostic_help.py: HELP) and documented severities
  (SEVERITY), and docs/diagnostics.md is the table generated from them;
- every live code is produced by a test input: `fxc compile` (in process, the library
  functions the CLI uses, all three targets) over the documents of REGISTRY collects the
  codes, and what no document can produce is in ENVIRONMENT, each with the test that
  produces it (whose source must name the code, so the table cannot rot);
- every diagnostic a document produces carries its file and line, except the gaps listed
  in NO_LINE_YET (each must still happen: a fixed gap is removed from the table);
- the severities fxc reports are the ones SEVERITY documents.

`make diagnostic-goldens` (FXC_UPDATE_DIAGNOSTICS=1) rewrites docs/diagnostics.md as well
as the goldens of tests/test_diagnostic_goldens.py.
"""

from __future__ import annotations

import ast
import errno
import os
import re
import shutil
import stat
from pathlib import Path

import pytest

from fxc import glslang, limits
from fxc.compile import compile_materials
from fxc.diagnostic_help import HELP, SEVERITY, markdown
from fxc.diagnostics import CODES, not_written
from fxc.generate import generate
from fxc.glslang import ReflectedBlock, Reflection
from fxc.model import Diagnostic
from fxc.passes import cross_check
from fxc.pipeline import resolve_files
from fxc.targets import load_target

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
DATA = HERE / "data"
DOC = REPO / "docs" / "diagnostics.md"
UPDATE = os.environ.get("FXC_UPDATE_DIAGNOSTICS") == "1"
TARGETS = ["glsl", "gles2", "vulkan"]

#: The test inputs: (folder whose *.dae are compiled, the asset root they are read under).
REGISTRY = [
    (DATA / "diagnostics", DATA / "diagnostics"),        # tests/test_diagnostic_goldens.py
    (DATA / "programmable" / "negative", DATA / "programmable"),  # test_programmable.py
    (DATA / "lenient", DATA / "lenient"),                 # lenient readings
]

#: Codes no document can produce: they need an environment (a missing tool, a render
#: backend, an unwritable output), another command (fxc preview, fxc lint) or a library
#: caller. Each names the test that produces it; that test's source names the code.
ENVIRONMENT: dict[str, str] = {
    "FXC003": "tests/test_document.py::test_missing_input",  # an input path, not a document
    # fxc.document.resolve_sid_path has no caller in fxc yet: only the library test reaches it
    "FXC013": "tests/test_document.py::test_resolve_sid_path_failures",
    # fxc lint
    "FXC050": "tests/test_lint.py::test_schema_error_at_its_line",
    "FXC051": "tests/test_lint.py::test_inline_suppression",
    "FXC052": "tests/test_diagnostic_catalogue.py::test_fxc052_schema_unavailable",
    "FXC090": "tests/test_batch_isolation.py::"
              "test_a_bug_in_one_document_is_that_documents_diagnostic",  # a bug, injected
    # fxc build's workers that cannot run (fork refused, or dying as they start)
    "FXC091": "tests/test_build_workers.py::test_workers_that_cannot_run",
    "FXC092": "tests/test_build.py::test_a_moved_asset_root_moves_the_trees_and_says_so",
    "FXC093": "tests/test_build.py::test_two_documents_never_share_a_tree",
    "FXC094": "tests/test_build_relocation.py::test_a_moved_checkout_keeps_its_trees",
    # generated shaders are correct by construction: a tool's complaint is a bug, injected
    "FXC100": "tests/test_glslang.py::test_error_points_at_file_and_line",
    "FXC101": "tests/test_diagnostic_catalogue.py::test_fxc101_glslang_warning",
    "FXC102": "tests/test_glslang.py::test_missing_glslang_is_one_clear_error",
    "FXC103": "tests/test_glslang.py::test_validate_spirv_rejects_garbage",
    "FXC104": "tests/test_diagnostic_catalogue.py::test_fxc104_tool_that_misbehaves",
    "FXC105": "tests/test_diagnostic_catalogue.py::test_fxc105_reflection_disagrees",
    "FXC106": "tests/test_diagnostic_catalogue.py::test_fxc106_native_glslang_missing",
    "FXC107": "tests/test_diagnostic_catalogue.py::test_fxc107_cache_not_writable",
    "FXC116": "tests/test_compile.py::test_unknown_target_is_a_diagnostic",  # CLI: choices
    "FXC117": "tests/test_diagnostic_catalogue.py::test_fxc117_output_not_writable",
    # fxc preview
    "FXC200": "tests/test_render_backends.py::test_missing_image_shows_placeholder",
    "FXC201": "tests/test_diagnostic_catalogue.py::test_fxc201_fxc203_preview_textures",
    "FXC202": "tests/test_render_backends.py::test_textures_deep_samples_and_undecodable_files",
    "FXC203": "tests/test_diagnostic_catalogue.py::test_fxc201_fxc203_preview_textures",
    "FXC204": "tests/test_render_backends.py::test_textures_deep_samples_and_undecodable_files",
    "FXC210": "tests/test_diagnostic_catalogue.py::test_fxc210_backend_unavailable",
    "FXC211": "tests/test_render_backends.py::"
              "test_worker_death_is_a_diagnostic_and_the_next_frame_recovers",
    "FXC212": "tests/test_render_backends.py::test_vulkan_messenger_reports_validation_errors",
    "FXC213": "tests/test_diagnostic_catalogue.py::test_fxc213_fxc214_fxc215_preview_inputs",
    "FXC214": "tests/test_diagnostic_catalogue.py::test_fxc213_fxc214_fxc215_preview_inputs",
    "FXC215": "tests/test_diagnostic_catalogue.py::test_fxc213_fxc214_fxc215_preview_inputs",
    "FXC220": "tests/test_hostile_inputs.py::test_preview_o_to_a_fifo_is_a_diagnostic",
    "FXC221": "tests/test_cli_preview.py::test_failures_write_nothing_and_exit_1",
    "FXC222": "tests/test_diagnostic_catalogue.py::test_fxc222_unknown_backend",
    "FXC223": "tests/test_cli_preview.py::test_failures_write_nothing_and_exit_1",
    "FXC224": "tests/test_cli_preview.py::"
              "test_a_contact_sheet_past_sheet_pixels_is_refused_before_rendering",
}

#: Codes about a run, not a document: reported without a file on purpose.
RUN_LEVEL = {"FXC102", "FXC104", "FXC106", "FXC107", "FXC116", "FXC117"}

#: Diagnostics documents produce without a file or line today (reported to be fixed);
#: code -> where it is made. Each must still happen, so a fixed gap leaves this table.
NO_LINE_YET: dict[str, str] = {}


def _retired(code: str) -> bool:
    return "(retired)" in CODES[code]


# --------------------------------------------------------------------------- the registry


def _limits_of(dae: Path) -> tuple[str, ...]:
    """A document's own resource limits (`<name>.limits`, NAME=VALUE lines), as the
    goldens pass them to `--limit`."""
    path = dae.with_suffix(".limits")
    if not path.is_file():
        return ()
    return tuple(line.strip() for line in path.read_text(encoding="utf-8").splitlines()
                 if line.strip() and not line.lstrip().startswith("#"))


@pytest.fixture(scope="module")
def registry(tmp_path_factory) -> list[Diagnostic]:
    """Every diagnostic `fxc compile` reports for the documents of REGISTRY."""
    out: list[Diagnostic] = []
    for folder, root in REGISTRY:
        groups: dict[tuple[str, ...], list[Path]] = {}
        for dae in sorted(folder.glob("*.dae")):
            groups.setdefault(_limits_of(dae), []).append(dae)
        for settings, paths in groups.items():
            with limits.use(limits.with_settings(limits.Limits(), list(settings))):
                docs = resolve_files(paths, root)
                items = [(d.source, d.collada_version, list(d.materials), list(d.diagnostics))
                         for d in docs]
                _, diags = compile_materials(items, tmp_path_factory.mktemp("registry"),
                                             TARGETS)
            out += diags
    assert out
    return out


def test_every_code_is_produced(registry):
    produced = {d.code for d in registry}
    live = {c for c in CODES if not _retired(c)}
    missing = sorted(live - produced - set(ENVIRONMENT))
    assert not missing, (f"codes no test input produces: {missing}; add a document to "
                         "tests/data/diagnostics/ (or, for an environment, a test to "
                         "ENVIRONMENT)")


def test_environment_table_is_needed(registry):
    """A code a document produces leaves ENVIRONMENT; retired or unknown codes are no
    entries either."""
    produced = {d.code for d in registry} - RUN_LEVEL  # those depend on the machine
    assert not sorted(set(ENVIRONMENT) & produced)
    assert not [c for c in ENVIRONMENT if c not in CODES or _retired(c)]


def _test_source(nodeid: str) -> str:
    file, func = nodeid.split("::")
    path = REPO / file
    assert path.is_file(), f"{nodeid}: no file {file}"
    src = path.read_text(encoding="utf-8")
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, ast.FunctionDef) and node.name == func:
            return ast.get_source_segment(src, node) or ""
    raise AssertionError(f"{nodeid}: no test function {func} in {file}")


@pytest.mark.parametrize("code", sorted(ENVIRONMENT))
def test_environment_test_names_the_code(code):
    assert code in _test_source(ENVIRONMENT[code]), (
        f"{ENVIRONMENT[code]} does not mention {code}: fix ENVIRONMENT")


def test_document_diagnostics_carry_file_and_line(registry):
    lacking = {}
    for d in registry:
        if d.code in RUN_LEVEL:
            continue
        if not d.file or d.line is None or d.file == "<fxc>":
            lacking.setdefault(d.code, d.format())
    unexplained = {c: f for c, f in lacking.items() if c not in NO_LINE_YET}
    assert not unexplained, f"diagnostics without a file or line: {unexplained}"
    fixed = sorted(set(NO_LINE_YET) - set(lacking))
    assert not fixed, f"{fixed} now carry a file and line: remove them from NO_LINE_YET"


def test_reported_severities_are_documented(registry):
    wrong = sorted({(d.code, d.severity) for d in registry
                    if d.severity not in SEVERITY.get(d.code, ())})
    assert not wrong, f"severities SEVERITY does not list: {wrong}"


# --------------------------------------------------------------------------- help texts


def test_help_covers_the_catalogue():
    assert sorted(HELP) == sorted(CODES), (
        f"without help: {sorted(set(CODES) - set(HELP))}, "
        f"help for no code: {sorted(set(HELP) - set(CODES))}")
    assert sorted(SEVERITY) == sorted(CODES), (
        f"without severity: {sorted(set(CODES) - set(SEVERITY))}, "
        f"severity for no code: {sorted(set(SEVERITY) - set(CODES))}")


def _words(text: str) -> str:
    return " ".join(re.findall(r"[a-z0-9_]+", text.lower()))


@pytest.mark.parametrize("code", sorted(CODES))
def test_help_says_more_than_the_summary(code):
    summary, text = CODES[code], HELP.get(code, "")
    assert _words(summary) not in _words(text), f"{code}: help repeats the summary"
    assert len(text) >= len(summary) + 60, f"{code}: help is hardly longer than the summary"
    sentences = [s for s in re.split(r"(?<=[.!?])\s+(?=[A-Z(<'\"-])", text.strip()) if s]
    assert 2 <= len(sentences) <= 5, f"{code}: {len(sentences)} sentences (2-5 wanted)"
    assert text.rstrip().endswith((".", ")")), f"{code}: help ends mid-sentence"
    assert set(SEVERITY.get(code, ())) <= {"error", "warning", "info"} and SEVERITY[code]


def test_docs_table_is_current():
    text = markdown()
    if UPDATE:
        DOC.write_text(text, encoding="utf-8")
    assert DOC.is_file() and DOC.read_text(encoding="utf-8") == text, (
        "docs/diagnostics.md is out of date: run `make diagnostic-goldens`")
    for code in CODES:
        assert f"| {code} |" in text


# --------------------------------------------------------------------------- environments


FRAGMENT_330 = "#version 330 core\nout vec4 c;\nvoid main() { c = vec4(1.0); }\n"


def test_fxc052_schema_unavailable():
    """No XSD for the version: FXC052 for the document, and validation skipped."""
    from lxml import etree

    from fxc.lint.schema import validate

    root = etree.fromstring(b"<COLLADA/>")
    (d,) = validate(root, "0.9", "a.dae", {})
    assert (d.code, d.severity, d.file) == ("FXC052", "error", "a.dae")


def test_fxc101_glslang_warning():
    """A glslang warning on a generated shader is FXC101, at the file and line."""
    text = "#version 330 core\n#extension GL_FXC_catalogue_test : warn\n" + \
        FRAGMENT_330.split("\n", 1)[1]
    ok, diags = glslang.check_glsl(text, "fragment", "glsl", file="shaders/x.glsl.frag")
    assert ok
    (d,) = [d for d in diags if d.code == "FXC101"]
    assert (d.severity, d.file, d.line) == ("warning", "shaders/x.glsl.frag", 2)


def test_fxc104_tool_that_misbehaves(tmp_path, monkeypatch):
    """A glslangValidator that runs but writes no SPIR-V: FXC104, not a crash."""
    fake = tmp_path / "bin" / "glslangValidator"
    fake.parent.mkdir()
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(fake.stat().st_mode | stat.S_IXUSR)
    monkeypatch.setenv("PATH", f"{fake.parent}{os.pathsep}{os.environ.get('PATH', '')}")
    monkeypatch.setenv(glslang.ENV_BACKEND, "cli")
    text = "#version 450\nvoid main() { gl_Position = vec4(0.0104); }\n"
    blob, diags = glslang.compile_spirv(text, "vertex", file="shaders/x.vulkan.vert")
    assert blob is None
    assert [d.code for d in diags] == ["FXC104"], diags
    assert "wrote no SPIR-V" in diags[0].message
    glslang.clear_cache()


def test_fxc105_reflection_disagrees():
    """glslang's reflection of a block size other than the manifest's: FXC105."""
    docs = resolve_files([DATA / "diagnostics" / "load_version_mismatch.dae"],
                         DATA / "diagnostics")
    (mat,) = docs[0].materials
    target = load_target("vulkan")
    prog = generate(mat.for_target("vulkan"), target)
    block = prog.info.blocks[0]
    refl = Reflection(blocks=(ReflectedBlock(block.name, block.size + 16, block.set,
                                             block.binding),))
    (d,) = cross_check(prog.info, "fragment", refl, target, "shaders/x.vulkan.frag")
    assert (d.code, d.severity, d.file) == ("FXC105", "error", "shaders/x.vulkan.frag")
    assert block.name in d.message


def test_fxc106_native_glslang_missing(monkeypatch):
    """Without the native extension fxc says once that it uses the programs: FXC106."""
    monkeypatch.delenv(glslang.ENV_BACKEND, raising=False)
    monkeypatch.setattr(glslang, "_native_state", [None, "not built (test)"])
    (d,) = glslang.backend_notes()
    assert d.code == "FXC106" and "glslangValidator" in d.message


def test_fxc117_names_a_folder_above_that_could_not_be_made():
    """A folder above the output that could not be made (an OUTDIR the user may not
    write: EACCES at `ro/src`) is named; a temporary's or a shader's name inside the
    output's own folder is not (pid-stamped noise; the message's subject covers it)."""
    denied = OSError(errno.EACCES, "Permission denied", "ro/src")
    assert not_written("ro/src/a.dae/manifest.json", denied, "the manifest").message == \
        "could not write the manifest: ro/src: Permission denied"
    temp = OSError(errno.ENOSPC, "No space left on device", "ro/src/a.dae/.m.json.1.tmp")
    assert not_written("ro/src/a.dae/manifest.json", temp, "the manifest").message == \
        "could not write the manifest: No space left on device"
    assert not_written("o/d.d", OSError(errno.EACCES, "Permission denied", "o/d.d")
                       ).message == "could not write o/d.d: Permission denied"
    assert not_written("d.d", OSError(errno.EACCES, "Permission denied", ".d.d.7.tmp")
                       ).message == "could not write d.d: Permission denied"


def test_fxc117_output_not_writable(tmp_path):
    """An output folder where a file stands: one FXC117, at the manifest, that says its
    shaders were not written either (not one more per shader, as it was), no exception;
    the shaders are still checked. Where only a shader cannot be written, its FXC117
    names it by its path (it said `shaders/<name>`, relative to nothing the user ran)."""
    blocker = tmp_path / "out"
    blocker.write_text("a file, not a folder")
    docs = resolve_files([DATA / "diagnostics" / "load_version_mismatch.dae"],
                         DATA / "diagnostics")
    items = [(d.source, d.collada_version, list(d.materials), list(d.diagnostics))
             for d in docs]
    manifest, diags = compile_materials(items, blocker, ["glsl"])
    bad = [d for d in diags if d.code == "FXC117"]
    assert [(d.severity, d.file, d.message) for d in bad] == [
        ("error", str(blocker / "manifest.json"),
         f"could not write the manifest or its shaders: {blocker}: Not a directory")]
    assert manifest["programs"] and blocker.read_text() == "a file, not a folder"
    out = tmp_path / "out2"
    (out / "shaders").parent.mkdir()
    (out / "shaders").write_text("a file, not a folder")
    _, diags = compile_materials(items, out, ["glsl"])
    bad = [d for d in diags if d.code == "FXC117"]
    assert len(bad) == 2 and all(d.severity == "error" for d in bad)  # a .vert, a .frag
    assert all(d.file.startswith(f"{out}/shaders/") and d.message.startswith(
        f"could not write {d.file}: ") for d in bad)
    assert (out / "manifest.json").is_file()


@pytest.mark.parametrize("command", [("compile", "-o", "out"), ("lint",),
                                     ("build", "-o", "out", "-j", "1"),
                                     ("build", "-o", "out", "-j", "2")])
def test_fxc107_cache_not_writable(tmp_path, monkeypatch, capsys, command):
    """A persistent cache that cannot be written (here a file stands where its folder
    would be; a read-only ~/.cache on a CI runner) costs speed, never a build: the
    outputs are made, and one info FXC107 says why nothing was kept, where every run
    compiled everything again in silence. Workers' notes are the build's, once."""
    from fxc.build import workers
    from fxc.cli import main

    monkeypatch.setattr(workers, "MIN_DOCUMENTS", 1)
    # this process's own memory of earlier tests' compiles would leave nothing to store
    monkeypatch.setattr(glslang, "_compile_cache", {})
    monkeypatch.setattr(glslang, "_validate_cache", {})
    monkeypatch.chdir(tmp_path)
    shutil.copytree(REPO / "examples", tmp_path / "assets")
    blocker = tmp_path / "cache"
    blocker.write_text("not a folder")
    args = [*command[:1], "assets", *command[1:], "--cache-dir", str(blocker)]
    verbose = [] if command[0] == "lint" else ["-v"]  # lint reports infos as they are
    assert main([*args, *verbose]) == 0
    got = capsys.readouterr()
    err = got.out + got.err  # lint's report is on stdout
    lines = [x for x in err.splitlines() if "FXC107" in x]
    assert len(lines) == 1 and re.search(  # (lint's lines have no colon after the code)
        f"info FXC107:? the persistent cache {blocker} cannot be written \\(", lines[0]), \
        err[-2000:]
    assert blocker.read_text() == "not a folder"
    if command[0] != "lint":
        assert (tmp_path / "out").is_dir()
    if verbose:
        assert main(args) == 0 and "FXC107" not in capsys.readouterr().err  # an info: -v
    monkeypatch.setattr(glslang, "_compile_cache", {})
    assert main([*args[:-1], str(tmp_path / "writable"), *verbose]) == 0
    out = capsys.readouterr()
    assert "FXC107" not in out.out + out.err


def test_fxc201_fxc203_preview_textures(tmp_path):
    """The preview's texture loader: no image (FXC201), not a power of two (FXC203)."""
    from PIL import Image

    from fxc.render.textures import TextureLoader

    loader = TextureLoader()
    _, diags = loader.load(None, tmp_path, sampler="s", file="a.dae")
    assert [(d.code, d.severity, d.file) for d in diags] == [("FXC201", "warning", "a.dae")]
    _, diags = loader.load({"id": "hex", "embedded": True}, tmp_path, sampler="s")
    assert [d.code for d in diags] == ["FXC201"] and "<hex>" in diags[0].message
    Image.new("RGBA", (3, 5), (255, 0, 0, 255)).save(tmp_path / "odd.png")
    tex, diags = loader.load({"id": "odd", "path": "odd.png"}, tmp_path, sampler="s")
    assert [(d.code, d.severity) for d in diags] == [("FXC203", "info")]
    assert (tex.width, tex.height) == (4, 4)


def test_fxc210_backend_unavailable(tmp_path):
    """Vulkan with no driver to load: FXC210, and nothing written (FXC223)."""
    from fxc.preview import preview_single

    env = {**os.environ, "VK_ICD_FILENAMES": str(tmp_path / "none.json"),
           "VK_DRIVER_FILES": str(tmp_path / "none.json")}
    diags = preview_single(DATA / "diagnostics" / "load_version_mismatch.dae", None,
                           "vulkan", 16, tmp_path / "x.png", root=DATA / "diagnostics",
                           env=env)
    codes = [d.code for d in diags if d.severity == "error"]
    assert "FXC210" in codes and "FXC223" in codes, diags
    assert not (tmp_path / "x.png").exists()


def test_fxc213_fxc214_fxc215_preview_inputs(tmp_path):
    """What the preview cannot feed: a material with no program (FXC213), a samplerCube
    (FXC214, info: one image on six faces), texcoord set 9 (FXC215: the sphere has 0, 1)."""
    from fxc.preview import preview_documents

    root = DATA / "diagnostics"
    inputs = [root / "techniques.dae", root / "generator_common.dae",
              root / "refs" / "preview_cube.dae"]
    index, diags = preview_documents(inputs, root, ["gl"], 16, tmp_path)
    got = {(d.code, d.severity) for d in diags}
    assert {("FXC213", "warning"), ("FXC214", "info"), ("FXC215", "warning")} <= got, diags
    assert not [d for d in diags if d.code in ("FXC210", "FXC211")], diags
    fed = [d for d in diags if d.code == "FXC215"]
    assert any("set 9" in d.message for d in fed)
    assert any(e["image"] for e in index)


def test_fxc222_unknown_backend(tmp_path):
    from fxc.preview import preview_documents, preview_single

    diags = preview_single(DATA / "diagnostics" / "load_version_mismatch.dae", None, "metal",
                           16, tmp_path / "x.png")
    assert [(d.code, d.severity) for d in diags] == [("FXC222", "error")]
    _, diags = preview_documents([], DATA / "diagnostics", ["metal"], 16, tmp_path)
    assert "FXC222" in {d.code for d in diags}
