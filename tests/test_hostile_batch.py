"""Issue 11: every hostile input of the issue mixed into one batch of good documents.

The rows of issue 11 each have a test of their own (test_hostile_inputs.py, test_limits.py,
test_document.py, test_batch_isolation.py); here they all go into one folder beside a few
good documents, and each command (`inspect`, `compile`, `lint`, `preview`) runs once over
the good documents alone and once over the whole folder, in one invocation. The mixed run
must exit 1 (an input error, not 3, no traceback), name every hostile input in a
diagnostic, and give the good documents exactly the output they get alone.

The commands run as a user runs them, in a child process (`python -m fxc`, what the `fxc`
command runs): a crash in the native glslang, or a traceback, then shows as what a user
sees, not a dead pytest.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import pytest

from test_batch_isolation import _corrupt_deflate_zae
from test_document import BILLION_LAUGHS, _zip_with_info, dae
from test_limits import _common, _hand_written, input_set_document

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
COMMANDS = ("inspect", "compile", "lint", "preview")
SIZE = 16  # preview tiles: small, the identity is what matters

#: The good documents (paths relative to the root): profile_COMMON with a texture
#: (spheres), hand-written profile_GLSL with a texture too, one with lenient readings (its
#: warnings are output to compare) and a one-material profile_COMMON.
GOOD = ("decimal-comma.dae", "hand-written-1.5.0.dae", "plain.dae", "spheres-1.4.1.dae")


def _macro_bomb_fragment(levels: int = 40) -> str:
    """test_limits._macro_bomb's nested doubling #defines, as a function of a fragment
    shader (that helper writes a whole shader; here _hand_written writes the rest)."""
    lines = ["#define M0 1.0", *(f"#define M{i + 1} (M{i} + M{i})" for i in range(levels))]
    return "\n".join([*lines, f"float bomb() {{ return M{levels}; }}"])


def _input_set(value: str) -> str:
    """test_limits' out-of-range input_set document (a texture bound to input_set=value)."""
    return input_set_document(value)


def _decoy_doctype() -> str:
    """A DOCTYPE in a comment before the real one, whose ATTLIST renames the material."""
    subset = ('<!DOCTYPE COLLADA [\n<!ATTLIST material name CDATA "evil">\n'
              '<!ATTLIST image xml:base CDATA "file:///etc/">\n]>')
    return _common().replace("<COLLADA", f"<!-- <!DOCTYPE COLLADA> -->\n{subset}\n<COLLADA", 1)


@dataclass(frozen=True)
class Hostile:
    """One hostile input: its file (relative to the root), the files of its own that a
    diagnostic about it may name instead (an include file), and the commands that must
    report it (those whose work reaches the part of fxc that refuses it)."""

    name: str
    owns: tuple[str, ...] = ()
    commands: tuple[str, ...] = COMMANDS


GENERATED = ("compile", "lint", "preview")  # found when the shaders are compiled

HOSTILE = (
    Hostile("decoy-doctype.dae"),
    Hostile("billion-laughs.dae"),
    Hostile("external-entity.dae"),
    Hostile("corrupt-deflate.zae"),
    Hostile("zip-slip.zae"),
    Hostile("include-bomb.dae", owns=tuple(f"include-bomb/f{i}.glsl" for i in range(16))),
    Hostile("long-literal.dae", commands=GENERATED),
    Hostile("huge-array.dae", commands=GENERATED),
    Hostile("macro-bomb.dae", commands=GENERATED),
    Hostile("blend-overflow.dae", commands=GENERATED),
    Hostile("input-set.dae"),
    Hostile("stencil-mask.dae", commands=GENERATED),
    Hostile("truncated.dae"),
    Hostile("empty.dae"),
    Hostile("escaping-link.dae"),
    Hostile("not-utf8.dae"),
)


def build_batch(base: Path) -> Path:
    """The asset root `base/root` with the good documents and every hostile input, and
    `base/outside` (what the link and the external entity point at). Returns the root."""
    root, outside = base / "root", base / "outside"
    root.mkdir()
    outside.mkdir()
    # the good documents
    for name in ("hand-written-1.5.0.dae", "spheres-1.4.1.dae"):
        shutil.copyfile(EXAMPLES / name, root / name)
    shutil.copytree(EXAMPLES / "textures", root / "textures")
    (root / "plain.dae").write_text(_common())
    shutil.copyfile(REPO / "tests" / "data" / "lenient" / "decimal_comma.dae",
                    root / "decimal-comma.dae")

    # hostile XML (test_limits, test_document)
    (root / "decoy-doctype.dae").write_text(_decoy_doctype())
    (root / "billion-laughs.dae").write_text(BILLION_LAUGHS)
    secret = outside / "secret.txt"
    secret.write_text("TOPSECRET-42")
    (root / "external-entity.dae").write_text(dae(
        "<asset><title>&xxe;</title></asset>",
        head=f'<!DOCTYPE COLLADA [<!ENTITY xxe SYSTEM "{secret.as_uri()}">]>\n'))
    # archives (test_batch_isolation, test_document)
    _corrupt_deflate_zae(root / "corrupt-deflate.zae")
    _zip_with_info(root / "zip-slip.zae", zipfile.ZipInfo("../evil.dae"), b"x")
    # includes: 16 files each including the next four times (test_limits)
    inc = root / "include-bomb"
    inc.mkdir()
    for i in range(16):
        nxt = "\n".join([f'#include "f{i + 1}.glsl"'] * 4) if i < 15 else ""
        (inc / f"f{i}.glsl").write_text(f"// file {i}\n{nxt}\n")
    (root / "include-bomb.dae").write_text(
        _hand_written(fragment='#include "include-bomb/f0.glsl"'))
    # shader text (test_limits)
    (root / "long-literal.dae").write_text(
        _hand_written(vertex="uniform vec4 big[" + "9" * 5000 + "];"))
    (root / "huge-array.dae").write_text(_hand_written(vertex="in vec4 big[1000000000];"))
    (root / "macro-bomb.dae").write_text(_hand_written(fragment=_macro_bomb_fragment()))
    # numbers (test_limits)
    (root / "blend-overflow.dae").write_text(_common(
        '<constant><transparent opaque="RGB_ZERO"><color>1e300 0.5 0 1</color>'
        "</transparent><transparency><float>1e300</float></transparency></constant>"))
    (root / "input-set.dae").write_text(_input_set("-5"))
    (root / "stencil-mask.dae").write_text(_hand_written(states='<stencil_mask value="1e30"/>'))
    # broken files (test_document, test_hostile_inputs)
    spheres = (EXAMPLES / "spheres-1.4.1.dae").read_bytes()
    (root / "truncated.dae").write_bytes(spheres[: len(spheres) // 2])
    (root / "empty.dae").write_bytes(b"")
    (outside / "doc.dae").write_bytes(spheres)
    (root / "escaping-link.dae").symlink_to(outside / "doc.dae")
    (root / "not-utf8.dae").write_bytes(
        dae('<asset id="x"/>').encode().replace(b'"x"', b'"\xff\xfe"'))
    return root


# --------------------------------------------------------------------------- the runs


@dataclass(frozen=True)
class Run:
    code: int
    stdout: str
    stderr: str
    out: Path  # -o / --out-dir of compile and preview (unused by inspect and lint)

    @property
    def text(self) -> str:
        return self.stdout + self.stderr


def _args(command: str, out: Path) -> list[str]:
    """The command's options: JSON where it has it, no persistent glslang cache (each run
    compiles what it reports, so a cached result cannot hide a difference), the cheapest
    preview (one software backend, small tiles)."""
    return {
        "inspect": ["inspect", "--json"],
        "compile": ["compile", "--no-cache", "-o", str(out)],
        "lint": ["lint", "--no-cache", "--format", "json"],
        "preview": ["preview", "--backend", "gl", "--size", str(SIZE), "--out-dir", str(out)],
    }[command]


def _fxc(command: str, root: Path, inputs: list[Path], out: Path) -> Run:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.run(
        [sys.executable, "-m", "fxc", *_args(command, out), "--root", str(root),
         *map(str, inputs)], capture_output=True, text=True, cwd=REPO, env=env, check=False)
    return Run(proc.returncode, proc.stdout, proc.stderr, out)


@pytest.fixture(scope="module")
def batch(tmp_path_factory) -> Path:
    return build_batch(tmp_path_factory.mktemp("hostile-batch"))


@pytest.fixture(scope="module")
def runs(batch):
    """runs(command) -> (the good documents alone, the whole folder): each run once."""
    done: dict[str, tuple[Run, Run]] = {}

    def get(command: str) -> tuple[Run, Run]:
        if command not in done:
            runs_dir = batch.parent / "runs"
            alone = _fxc(command, batch, [batch / g for g in GOOD], runs_dir / f"{command}-good")
            mixed = _fxc(command, batch, [batch], runs_dir / f"{command}-mixed")
            done[command] = (alone, mixed)
        return done[command]

    return get


def test_the_folder_holds_every_input(batch) -> None:
    """The mixed runs are given the folder: it must stand for every good and hostile input."""
    from fxc.inputs import find_inputs

    found = [p.relative_to(batch).as_posix() for p in find_inputs([batch])]
    assert sorted(found) == sorted([*GOOD, *(h.name for h in HOSTILE)])


# --------------------------------------------------------------------------- what was said

_LINE = re.compile(r"^(?P<file>.+?)(?::(?P<line>\d+))?: (?P<severity>error|warning|info) "
                   r"(?P<code>FXC\d+): ", re.M)


def _reported(command: str, run: Run) -> list[dict]:
    """Every diagnostic of a run as {file, severity, code, ...}: from the JSON report of
    inspect and lint, from the stderr lines of compile and preview."""
    if command == "inspect":
        return [d for doc in json.loads(run.stdout)["documents"] for d in doc["diagnostics"]]
    if command == "lint":
        return json.loads(run.stdout)
    return [m.groupdict() for m in _LINE.finditer(run.stderr)]


def _belongs(file: str | None, h: Hostile) -> bool:
    """Whether a diagnostic's file is the hostile input: the file (as the root shows it,
    or the full path of one outside the root), a member of it, or a file of its own."""
    return file is not None and (h.name in Path(file).parts or file in h.owns)


def _is_good(file: str | None) -> bool:
    return file is not None and file in GOOD


@pytest.mark.parametrize("command", COMMANDS)
def test_the_good_documents_alone_are_clean(runs, command) -> None:
    alone, _ = runs(command)
    assert alone.code == 0, alone.text[-3000:]
    assert "Traceback" not in alone.stderr and "internal error" not in alone.stderr
    assert all(d["severity"] != "error" for d in _reported(command, alone))


@pytest.mark.parametrize("command", COMMANDS)
def test_the_mixed_run_exits_1_without_an_internal_error(runs, batch, command) -> None:
    _, mixed = runs(command)
    assert mixed.code == 1, (mixed.code, mixed.text[-3000:])
    assert "Traceback" not in mixed.stderr and "internal error" not in mixed.stderr, \
        mixed.stderr[-3000:]
    assert "FXC090" not in mixed.text, mixed.text[-3000:]  # a bug caught per document
    assert "TOPSECRET" not in mixed.text  # the external entity was never read
    assert not (batch.parent / "evil.dae").exists()  # the zip-slip member went nowhere


@pytest.mark.parametrize("command, hostile", [
    pytest.param(c, h, id=f"{c}-{h.name}") for c in COMMANDS for h in HOSTILE
    if c in h.commands])
def test_every_hostile_input_is_named_by_an_error(runs, command, hostile) -> None:
    _, mixed = runs(command)
    reported = _reported(command, mixed)
    named = [d for d in reported if _belongs(d["file"], hostile)]
    assert any(d["severity"] == "error" for d in named), (hostile.name, mixed.text[-4000:])
    # and the input itself is named in what the run gave (preview's stderr names only the
    # include file of the include bomb, f14.glsl; its index.json names the document)
    assert hostile.name in mixed.text + _written(mixed)


def _written(run: Run) -> str:
    """The report files a run wrote (compile's manifest.json, preview's index.json)."""
    return "".join(p.read_text(encoding="utf-8") for name in ("manifest.json", "index.json")
                   if (p := run.out / name).is_file())


# --------------------------------------------------------------------------- what was made


def _good_documents(docs: list[dict]) -> list[dict]:
    return [d for d in docs if d["source"] in GOOD]


def _good_lines(command: str, run: Run) -> list[dict]:
    return [d for d in _reported(command, run) if _is_good(d["file"])]


def test_inspect_gives_the_good_documents_what_they_get_alone(runs) -> None:
    alone, mixed = runs("inspect")
    a, m = json.loads(alone.stdout), json.loads(mixed.stdout)
    assert [d["source"] for d in a["documents"]] == list(GOOD)
    assert all(d["materials"] for d in a["documents"])
    assert _good_documents(m["documents"]) == a["documents"]
    assert {k: v for k, v in m.items() if k != "documents"} == \
        {k: v for k, v in a.items() if k != "documents"}


def _programs(entry: dict) -> set[str]:
    """The program ids a manifest document entry names (its materials' targets)."""
    return {t["program"] for mat in entry["materials"] for t in (mat.get("targets") or {})
            .values() if t.get("program")}


def _files(value) -> set[str]:
    """Every output file (shaders/...) a part of the manifest names, at any depth."""
    if isinstance(value, dict):
        return set().union(*map(_files, value.values())) if value else set()
    if isinstance(value, list):
        return set().union(*map(_files, value)) if value else set()
    return {value} if isinstance(value, str) and value.startswith("shaders/") else set()


def _compiled(run: Run) -> tuple[list[dict], dict, dict[str, bytes], dict]:
    """(the good documents' entries, the programs they name, the files those name, the
    manifest's other fields, of `techniques`, `sampler_states`, `images` and
    `sampler_spellings` those they name) of one compile run."""
    manifest = json.loads((run.out / "manifest.json").read_text(encoding="utf-8"))
    docs = _good_documents(manifest["documents"])
    ids = set().union(*map(_programs, docs))
    programs = {i: manifest["programs"][i] for i in sorted(ids)}
    files = {f: (run.out / f).read_bytes() for f in sorted(_files(programs) | _files(docs))}
    targets = [t for d in docs for mat in d["materials"]
               for t in (mat.get("targets") or {}).values()]
    named = {t["technique"] for t in targets if t.get("technique")}
    # what names a sampler state set or an image: a texture's channel value, a sampler's
    # own part (its states in the target's spelling; a hand-written one's image, COLLADA's)
    parts = [v for d in docs for mat in d["materials"]
             for v in (mat.get("values") or {}).values()]
    parts += [e for t in targets for p in t.get("passes") or ()
              for e in (p.get("samplers") or {}).values()]
    states = {e[k] for e in parts for k in ("states", "collada_states")
              if isinstance(e.get(k), str)}
    images = {e["image"] for e in parts if isinstance(e.get("image"), str)}
    # a sampler a texture channel feeds takes its target states from sampler_spellings,
    # by the channel's COLLADA states: "<their id>/<target>"
    spellings = {}
    for d in docs:
        for mat in d["materials"]:
            for tname, t in (mat.get("targets") or {}).items():
                for ps in manifest["programs"][t["program"]]["passes"] if t.get("program") \
                        else ():
                    for e in ps.get("samplers") or ():
                        v = (mat.get("values") or {}).get((e.get("channels") or [None])[0])
                        key = f"{(v or {}).get('collada_states')}/{tname}"
                        if key in manifest["sampler_spellings"]:
                            spellings[key] = manifest["sampler_spellings"][key]
    states |= set(spellings.values())
    head = {k: v for k, v in manifest.items() if k not in ("documents", "programs",
                                                           "techniques", "sampler_states",
                                                           "images", "sampler_spellings")}
    head["sampler_spellings"] = dict(sorted(spellings.items()))
    head["techniques"] = {i: manifest["techniques"][i] for i in sorted(named)}
    head["sampler_states"] = {i: manifest["sampler_states"][i] for i in sorted(states)}
    head["images"] = {i: manifest["images"][i] for i in sorted(images)}
    return docs, programs, files, head


def test_compile_gives_the_good_documents_what_they_get_alone(runs) -> None:
    alone, mixed = runs("compile")
    docs, programs, files, head = _compiled(alone)
    assert [d["source"] for d in docs] == list(GOOD)
    for doc in docs:  # complete: every material compiled for some target
        assert doc["materials"] and all(m["targets"] for m in doc["materials"]), doc["source"]
    assert programs and files and any(f.endswith(".spv") for f in files)
    assert _compiled(mixed) == (docs, programs, files, head)
    assert _good_lines("compile", mixed) == _good_lines("compile", alone)


def test_lint_gives_the_good_documents_what_they_get_alone(runs) -> None:
    alone, mixed = runs("lint")
    findings = json.loads(alone.stdout)
    assert findings and {f["file"] for f in findings} == {"decimal-comma.dae"}
    assert [f for f in json.loads(mixed.stdout) if _is_good(f["file"])] == findings
    assert "4 document(s), 10 material(s)" in alone.stderr, alone.stderr


def _previews(run: Run) -> tuple[list[dict], dict[str, bytes]]:
    index = json.loads((run.out / "index.json").read_text(encoding="utf-8"))
    good = [e for e in index if e["source"] in GOOD]
    return good, {e["image"]: (run.out / e["image"]).read_bytes() for e in good
                  if e["image"] is not None}


def test_preview_gives_the_good_materials_the_tiles_they_get_alone(runs) -> None:
    alone, mixed = runs("preview")
    index, tiles = _previews(alone)
    assert {e["source"] for e in index} == set(GOOD)
    assert all(e["image"] for e in index) and len(tiles) == len(index) == 10
    assert _previews(mixed) == (index, tiles)
    assert _good_lines("preview", mixed) == _good_lines("preview", alone)
