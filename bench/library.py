"""A seeded material library like a real exporter writes it, for benchmarks and scale tests.

Every material has its own effect and, when textured, its own image, surface and sampler
sids (`file12-surface`, `file12-sampler`), as 3ds Max, Maya and Blender write them; a mix
of shading models and transparency modes; about `textured` of them with a diffuse texture
(and some of those a transparent or specular texture too). Values are random, so no two
materials are equal, but the features repeat: the programs fxc needs are the distinct
feature combinations, which `features()` counts independently of fxc.

    python bench/library.py OUTDIR --materials 10000 --seed 1
"""

from __future__ import annotations

import argparse
import random
from dataclasses import dataclass
from pathlib import Path

SHADINGS = ("constant", "lambert", "phong", "blinn")
OPAQUE = (None, "A_ONE", "RGB_ZERO")  # None: no <transparent>
IMAGES = 8


@dataclass(frozen=True)
class Spec:
    """The features of one generated material (what its program depends on)."""

    shading: str
    textured: tuple[str, ...]  # channels given as textures
    opaque: str | None

    def key(self) -> tuple:
        return (self.shading, self.textured, self.opaque)


def _spec(rng: random.Random, textured: float) -> Spec:
    shading = rng.choice(SHADINGS)
    opaque = rng.choices(OPAQUE, weights=(6, 3, 1))[0]
    channels: tuple[str, ...] = ()
    if rng.random() < textured:
        channels = ("emission",) if shading == "constant" else ("diffuse",)
        if opaque is not None and rng.random() < 0.3:
            channels += ("transparent",)
        if shading in ("phong", "blinn") and rng.random() < 0.2:
            channels += ("specular",)
    return Spec(shading, channels, opaque)


def specs(n: int, seed: int, textured: float = 0.3) -> list[Spec]:
    rng = random.Random(seed)
    return [_spec(rng, textured) for _ in range(n)]


def features(n: int, seed: int, textured: float = 0.3) -> int:
    """How many distinct feature combinations the library has (the programs per target)."""
    return len({s.key() for s in specs(n, seed, textured)})


def _color(rng: random.Random) -> str:
    return " ".join(f"{rng.random():.4f}" for _ in range(3)) + " 1"


def _channel(name: str, i: int, spec: Spec, rng: random.Random) -> str:
    if name in spec.textured:
        return (f'<{name}><texture texture="file{i}-{name}-sampler" texcoord="UVSET0"/>'
                f"</{name}>")
    return f"<{name}><color>{_color(rng)}</color></{name}>"


def _effect(i: int, spec: Spec, rng: random.Random) -> str:
    params = []
    for ch in spec.textured:
        img = f"image{rng.randrange(IMAGES)}"
        params.append(
            f'<newparam sid="file{i}-{ch}-surface"><surface type="2D"><init_from>{img}'
            f'</init_from></surface></newparam><newparam sid="file{i}-{ch}-sampler">'
            f"<sampler2D><source>file{i}-{ch}-surface</source><minfilter>LINEAR_MIPMAP_LINEAR"
            "</minfilter><magfilter>LINEAR</magfilter></sampler2D></newparam>")
    body = [_channel("emission", i, spec, rng)]
    if spec.shading != "constant":
        body += [_channel("ambient", i, spec, rng), _channel("diffuse", i, spec, rng)]
    if spec.shading in ("phong", "blinn"):
        body += [_channel("specular", i, spec, rng),
                 f"<shininess><float>{rng.uniform(2, 80):.2f}</float></shininess>"]
    if spec.opaque is not None:
        transparent = _channel("transparent", i, spec, rng)
        body += [transparent.replace("<transparent>", f'<transparent opaque="{spec.opaque}">'),
                 f"<transparency><float>{rng.random():.3f}</float></transparency>"]
    return (f'<effect id="fx{i}"><profile_COMMON>{"".join(params)}<technique sid="common">'
            f'<{spec.shading}>{"".join(body)}</{spec.shading}></technique></profile_COMMON>'
            "</effect>")


#: One triangle with positions, normals and texcoord set 0, that every node instances.
_GEOMETRY = (
    '<library_geometries><geometry id="tri"><mesh>'
    '<source id="p"><float_array id="pa" count="9">-1 -1 0 1 -1 0 0 1 0</float_array>'
    '<technique_common><accessor source="#pa" count="3" stride="3"><param name="X" '
    'type="float"/><param name="Y" type="float"/><param name="Z" type="float"/></accessor>'
    '</technique_common></source>'
    '<source id="nrm"><float_array id="na" count="9">0 0 1 0 0 1 0 0 1</float_array>'
    '<technique_common><accessor source="#na" count="3" stride="3"><param name="X" '
    'type="float"/><param name="Y" type="float"/><param name="Z" type="float"/></accessor>'
    '</technique_common></source>'
    '<source id="uv"><float_array id="uva" count="6">0 0 1 0 0.5 1</float_array>'
    '<technique_common><accessor source="#uva" count="3" stride="2"><param name="S" '
    'type="float"/><param name="T" type="float"/></accessor></technique_common></source>'
    '<vertices id="v"><input semantic="POSITION" source="#p"/></vertices>'
    '<triangles material="surface" count="1"><input semantic="VERTEX" source="#v" '
    'offset="0"/><input semantic="NORMAL" source="#nrm" offset="0"/><input '
    'semantic="TEXCOORD" source="#uv" offset="0" set="0"/><p>0 1 2</p></triangles>'
    "</mesh></geometry></library_geometries>\n")


def document(n: int, seed: int, textured: float = 0.3) -> str:
    """The library as one COLLADA 1.4.1 document (images under textures/)."""
    rng = random.Random(seed + 1)
    all_specs = specs(n, seed, textured)
    images = "".join(f'<image id="image{k}"><init_from>textures/image{k}.png</init_from>'
                     "</image>" for k in range(IMAGES))
    effects = "\n".join(_effect(i, s, rng) for i, s in enumerate(all_specs))
    materials = "\n".join(f'<material id="mat{i}" name="mat{i}"><instance_effect url="#fx{i}"/>'
                          "</material>" for i in range(n))
    nodes = "\n".join(
        f'<node id="n{i}"><instance_geometry url="#tri"><bind_material><technique_common>'
        f'<instance_material symbol="surface" target="#mat{i}"><bind_vertex_input '
        'semantic="UVSET0" input_semantic="TEXCOORD" input_set="0"/></instance_material>'
        "</technique_common></bind_material></instance_geometry></node>" for i in range(n))
    return ('<?xml version="1.0" encoding="utf-8"?>\n'
            '<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">\n'
            "<asset><created>2024-01-01T00:00:00Z</created>"
            "<modified>2024-01-01T00:00:00Z</modified></asset>\n"
            f"<library_images>{images}</library_images>\n"
            f"<library_effects>\n{effects}\n</library_effects>\n"
            f"<library_materials>\n{materials}\n</library_materials>\n"
            f"{_GEOMETRY}<library_visual_scenes><visual_scene id=\"scene\">\n{nodes}\n"
            '</visual_scene></library_visual_scenes><scene><instance_visual_scene url="#scene"/>'
            "</scene>\n</COLLADA>\n")


def write_library(folder: Path, n: int, seed: int, textured: float = 0.3,
                  name: str = "library.dae") -> Path:
    """Write the document and its (tiny, valid) PNG images into `folder`."""
    from PIL import Image

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "textures").mkdir(exist_ok=True)
    for k in range(IMAGES):
        png = folder / "textures" / f"image{k}.png"
        if not png.is_file():
            Image.new("RGB", (4, 4), (30 * k, 255 - 30 * k, 128)).save(png)
    path = folder / name
    path.write_text(document(n, seed, textured), encoding="utf-8")
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("outdir", type=Path)
    ap.add_argument("--materials", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--textured", type=float, default=0.3)
    a = ap.parse_args()
    path = write_library(a.outdir, a.materials, a.seed, a.textured)
    print(f"{path}: {a.materials} materials, "
          f"{features(a.materials, a.seed, a.textured)} feature combinations")


if __name__ == "__main__":
    main()
