"""docs/shader-interface.md and fxc.interface say the same (the contract lives in one module)."""

from __future__ import annotations

import re
from pathlib import Path

from factories import material, texture
from fxc import interface
from fxc.generate import generate
from fxc.programmable import data

DOC = (Path(__file__).resolve().parents[1] / "docs" / "shader-interface.md").read_text()


def _rows(heading: str) -> list[list[str]]:
    """The table rows under a markdown heading, cells stripped of backticks."""
    section = DOC.split(heading, 1)[1].split("\n#", 1)[0]
    rows = [[c.strip().strip("`") for c in line.strip().strip("|").split("|")]
            for line in section.splitlines() if line.startswith("| ")]
    return rows[1:]  # the header


def test_attribute_table_matches_the_contract() -> None:
    rows = {r[0]: r for r in _rows("## Attributes (vertex stage)")}
    for a in (interface.POSITION, interface.NORMAL, interface.TEXCOORD):
        name = a.name.replace("{N}", "<N>")
        assert rows[name][1] == a.type, name
        assert rows[name][2] == (f"{a.location} + N" if "{N}" in a.name else str(a.location))
        assert rows[name][3].startswith(a.semantic)


def test_engine_blocks_match_the_contract() -> None:
    transforms = _rows("### `FxTransforms`")
    assert [(r[0], r[1], r[3]) for r in transforms] == \
        [(m.name, m.type, m.semantic) for m in interface.TRANSFORMS.members]
    lights = _rows("### `FxLights`")
    assert [r[0].replace("[M]", "") for r in lights] == \
        [m.name for m in interface.LIGHTS.members]
    types = re.findall(r"(\d) (none|ambient|directional|point|spot)", lights[0][2])
    assert {k: int(v) for v, k in types} == interface.LIGHT_TYPES


def test_generated_and_rewritten_programs_use_the_contract() -> None:
    prog = generate(material("phong", extra={"diffuse": texture("diffuse")}), "vulkan")
    assert [(a.name, a.location) for a in prog.info.attributes] == [
        (interface.POSITION.name, interface.POSITION.location),
        (interface.NORMAL.name, interface.NORMAL.location),
        (interface.texcoord_name(0), interface.TEXCOORD.location)]
    blocks = {b.name: b for b in prog.info.blocks}
    assert {interface.TRANSFORMS.name, interface.LIGHTS.name, interface.MATERIAL_BLOCK} <= \
        set(blocks)
    members = [u.name for u in prog.info.uniforms if u.block == interface.TRANSFORMS.name]
    assert members == [m.name for m in interface.TRANSFORMS.members]
    table = data.interface()
    assert table[interface.TRANSFORMS.name]["members"][0]["name"] == "fx_world_view"
    assert table["fx_texcoord{N}"]["location"] == interface.TEXCOORD.location
