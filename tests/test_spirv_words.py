"""fxc.spirv_words against spirv-dis: the interface read from a module's words is the one
the real disassembler's text states, on every Vulkan module fxc makes from the snapshot
shaders and the hand-written test effects.

The reference is `spirv-dis --raw-id` (Debian's spirv-tools, installed by make setup),
parsed the way fxc read it before it read the words itself.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from fxc import glslang, spirv_words
from fxc.compile import compile_materials
from fxc.pipeline import resolve_files

HERE = Path(__file__).resolve().parent
SNAPSHOTS = HERE / "snapshots"
PROGRAMMABLE = HERE / "data" / "programmable"

_DIS = re.compile(r"^\s*(?:%(\d+) = )?(Op\w+)\s*(.*)$")


def _dis_parse(text: str) -> dict:
    """Names, decorations, pointer types and variables from spirv-dis --raw-id text."""
    names: dict[int, str] = {}
    deco: dict[int, dict[str, int]] = {}
    pointers: dict[int, int] = {}
    variables: list[tuple[int, int, str]] = []
    for raw in text.splitlines():
        m = _DIS.match(raw)
        if not m:
            continue
        rid, op, rest = m.groups()
        args = rest.split()
        if op == "OpName":
            names[int(args[0][1:])] = rest.split(" ", 1)[1].strip().strip('"')
        elif op == "OpDecorate" and len(args) >= 3 and args[1] in (
                "Location", "Binding", "DescriptorSet", "Index"):
            deco.setdefault(int(args[0][1:]), {})[args[1]] = int(args[2])
        elif op == "OpTypePointer":
            pointers[int(rid)] = int(args[1][1:])
        elif op == "OpVariable":
            variables.append((int(rid), int(args[0][1:]), args[1]))
    return {"names": names, "deco": deco, "pointers": pointers, "variables": variables}


def _spirv_dis(blob: bytes, tmp: Path) -> str:
    exe = shutil.which("spirv-dis")
    if exe is None:
        pytest.fail("spirv-dis is missing: install Debian's spirv-tools (make setup does)",
                    pytrace=False)
    (tmp / "m.spv").write_bytes(blob)
    return subprocess.run([exe, "--raw-id", str(tmp / "m.spv")], capture_output=True,
                          text=True, check=True).stdout


def _modules(tmp: Path) -> dict[str, bytes]:
    """Every Vulkan module of the snapshot shaders and of the hand-written test effects."""
    out = {}
    for p in sorted(SNAPSHOTS.glob("*.vulkan.*")):
        stage = "vertex" if p.suffix == ".vert" else "fragment"
        res = glslang.compile_stage(p.read_text(encoding="utf-8"), stage, "vulkan")
        assert res.ok and res.spirv, p.name
        out[p.name] = res.spirv
    docs = resolve_files(sorted(PROGRAMMABLE.glob("*.dae")), PROGRAMMABLE)
    compile_materials([(d.source, d.collada_version, list(d.materials), list(d.diagnostics))
                       for d in docs], tmp / "out", ["vulkan"])
    for p in sorted((tmp / "out" / "shaders").glob("*.spv")):
        out[p.name] = p.read_bytes()
    return out


def test_the_words_say_what_spirv_dis_says(tmp_path: Path) -> None:
    modules = _modules(tmp_path)
    hand_written = [n for n in modules if n.endswith(".spv")]
    assert len(modules) >= 50 and len(hand_written) >= 4, sorted(modules)
    seen = {"resources": 0, "inputs": 0, "outputs": 0, "unnamed block": 0}
    for name, blob in modules.items():
        expected = _dis_parse(_spirv_dis(blob, tmp_path))
        assert spirv_words.parse(blob) == expected, name
        resources, ins, outs = spirv_words.interface(blob)
        seen["resources"] += bool(resources)
        seen["inputs"] += bool(ins)
        seen["outputs"] += bool(outs)
        seen["unnamed block"] += any(not expected["names"].get(v) and
                                     expected["names"].get(expected["pointers"].get(p))
                                     for v, p, _c in expected["variables"])
    # every kind the interface reads was met, on many modules
    assert all(n >= 4 for n in seen.values()), seen


def test_a_module_in_the_other_byte_order_reads_the_same() -> None:
    text = (SNAPSHOTS / "phong_texture_a_one.vulkan.frag").read_text(encoding="utf-8")
    blob = glslang.compile_stage(text, "fragment", "vulkan").spirv
    swapped = b"".join(blob[i:i + 4][::-1] for i in range(0, len(blob), 4))
    assert swapped != blob
    assert spirv_words.interface(swapped) == spirv_words.interface(blob)
    resources, ins, outs = spirv_words.interface(blob)
    assert resources and ins and outs


@pytest.mark.parametrize("bad", [b"", b"\x03\x02\x23\x07" * 3, b"not spirv at all....",
                                 b"\x03\x02\x23\x07" + b"\0" * 15])
def test_what_is_not_spirv_is_refused(bad: bytes) -> None:
    with pytest.raises(ValueError):
        spirv_words.interface(bad)


def test_an_instruction_past_the_end_is_refused() -> None:
    text = (SNAPSHOTS / "phong_texture_a_one.vulkan.frag").read_text(encoding="utf-8")
    blob = glslang.compile_stage(text, "fragment", "vulkan").spirv
    with pytest.raises(ValueError, match="past the module's end"):
        spirv_words.interface(blob[:len(blob) - 8])
