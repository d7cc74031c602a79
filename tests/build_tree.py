"""A small asset tree for the build, cache and Ninja tests.

    toon1.dae, toon2.dae   profile_GLSL with `#include "shaders/common.glsl"` (and
                           checker.png), copies of tests/data/programmable/glsl141_toon.dae
    wood1.dae, wood2.dae   profile_COMMON, both textured with textures/wood.png
    plain.dae              profile_COMMON, no image, no include
"""

from __future__ import annotations

import shutil
from pathlib import Path

DATA = Path(__file__).parent / "data" / "programmable"

INCLUDE_USERS = ("toon1.dae", "toon2.dae")
IMAGE_USERS = ("wood1.dae", "wood2.dae")
ALL = (*INCLUDE_USERS, *IMAGE_USERS, "plain.dae")


def common_doc(color: str, image: str | None) -> str:
    """A profile_COMMON document: one lambert material, textured when `image` is given."""
    images = params = ""
    diffuse = f"<color>{color} 1</color>"
    if image:
        images = (f'<library_images><image id="img"><init_from>{image}</init_from></image>'
                  "</library_images>")
        params = ('<newparam sid="img-surface"><surface type="2D"><init_from>img</init_from>'
                  '</surface></newparam><newparam sid="img-sampler"><sampler2D><source>'
                  "img-surface</source></sampler2D></newparam>")
        diffuse = '<texture texture="img-sampler" texcoord="UVSET0"/>'
    return ('<?xml version="1.0" encoding="utf-8"?>\n'
            '<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">\n'
            "<asset><created>2026-01-01T00:00:00Z</created>"
            "<modified>2026-01-01T00:00:00Z</modified></asset>\n"
            f'{images}<library_effects><effect id="fx"><profile_COMMON>{params}'
            f'<technique sid="common"><lambert><diffuse>{diffuse}</diffuse></lambert>'
            "</technique></profile_COMMON></effect></library_effects>\n"
            '<library_materials><material id="m" name="m"><instance_effect url="#fx"/>'
            "</material></library_materials>\n</COLLADA>\n")


def make_tree(folder: Path) -> Path:
    """Write the tree into `folder` (created) and return it."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copytree(DATA / "shaders", folder / "shaders")
    shutil.copytree(DATA / "textures", folder / "textures")
    toon = (DATA / "glsl141_toon.dae").read_text(encoding="utf-8")
    for name in INCLUDE_USERS:
        (folder / name).write_text(toon, encoding="utf-8")
    shutil.copy(folder / "textures" / "checker.png", folder / "textures" / "wood.png")
    (folder / "wood1.dae").write_text(common_doc("0.5 0.3 0.1", "textures/wood.png"))
    (folder / "wood2.dae").write_text(common_doc("0.4 0.2 0.1", "textures/wood.png"))
    (folder / "plain.dae").write_text(common_doc("0.1 0.2 0.3", None))
    return folder


def snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    """Every file under `folder`: its bytes and mtime_ns."""
    return {f.relative_to(folder).as_posix(): (f.read_bytes(), f.stat().st_mtime_ns)
            for f in sorted(folder.rglob("*")) if f.is_file()}
