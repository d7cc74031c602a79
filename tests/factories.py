"""Hand-built ResolvedMaterial objects, so generator tests need no COLLADA reader."""

from __future__ import annotations

from fxc.model import (
    DEFAULT_SAMPLER_STATES,
    Origin,
    ResolvedChannel,
    ResolvedImage,
    ResolvedMaterial,
    ResolvedSampler,
    SamplerStates,
)

SHADINGS = ("constant", "lambert", "phong", "blinn")
MODES = (None, "A_ONE", "RGB_ZERO", "A_ZERO", "RGB_ONE")


def image(id_: str = "img", path: str = "textures/img.png", exists: bool = True
          ) -> ResolvedImage:
    return ResolvedImage(id=id_, uri=path, path=path, exists=exists)


def sampler(sid: str | None = "file1-sampler", *, img: ResolvedImage | None = None,
            states: SamplerStates = DEFAULT_SAMPLER_STATES, type_: str = "sampler2D"
            ) -> ResolvedSampler:
    return ResolvedSampler(type=type_, image=img if img is not None else image(),
                           states=states, sid=sid)


def color(name: str, rgba=(0.5, 0.5, 0.5, 1.0), param: str | None = None) -> ResolvedChannel:
    return ResolvedChannel(name, "color", tuple(float(x) for x in rgba), param=param,
                           origin=Origin("test.dae", 10))


def number(name: str, value: float, param: str | None = None) -> ResolvedChannel:
    return ResolvedChannel(name, "float", (float(value),), param=param,
                           origin=Origin("test.dae", 11))


def texture(name: str, samp: ResolvedSampler | None = None, *, texcoord: str = "TEX0",
            input_set: int = 0) -> ResolvedChannel:
    return ResolvedChannel(name, "texture", texture=samp or sampler(), texcoord=texcoord,
                           input_set=input_set, origin=Origin("test.dae", 12))


def material(shading: str = "blinn", *, textured: bool = False, mode: str | None = None,
             id_: str | None = "mat", effect: str = "fx", transparent=(0.2, 0.4, 0.6, 0.7),
             transparency: float = 0.8, extra: dict | None = None) -> ResolvedMaterial:
    """A representative material: every channel its model has, optionally textured.

    `textured` makes the main colour channel (emission for constant, diffuse otherwise) a
    texture, and <transparent> too when `mode` is set.
    """
    ch: dict[str, ResolvedChannel] = {
        "emission": color("emission", (0.05, 0.05, 0.05, 1.0)),
        "reflective": color("reflective", (0.9, 0.9, 0.9, 1.0)),
        "reflectivity": number("reflectivity", 0.25),
        "index_of_refraction": number("index_of_refraction", 1.5),
    }
    if shading != "constant":
        ch["ambient"] = color("ambient", (0.1, 0.1, 0.1, 1.0))
        ch["diffuse"] = color("diffuse", (0.8, 0.2, 0.1, 1.0))
    if shading in ("phong", "blinn"):
        ch["specular"] = color("specular", (1.0, 1.0, 1.0, 1.0))
        ch["shininess"] = number("shininess", 20.0)
    if textured:
        main = "emission" if shading == "constant" else "diffuse"
        ch[main] = texture(main, sampler("file1-sampler"))
    if mode is not None:
        ch["transparent"] = (texture("transparent", sampler("file2-sampler",
                                                            img=image("img2", "alpha.png")))
                             if textured else color("transparent", transparent))
        ch["transparency"] = number("transparency", transparency)
    ch.update(extra or {})
    return ResolvedMaterial(id=id_, name=id_, effect=effect, profile="COMMON",
                            technique="common", shading=shading, channels=ch,
                            transparent_mode=mode, origin=Origin("test.dae", 5))


def snapshot_cases() -> dict[str, ResolvedMaterial]:
    """The representative set the snapshot tests pin: model × colour/texture × mode."""
    cases = {}
    for shading in SHADINGS:
        for textured in (False, True):
            for mode in MODES:
                name = f"{shading}_{'texture' if textured else 'color'}_" \
                       f"{(mode or 'opaque').lower()}"
                cases[name] = material(shading, textured=textured, mode=mode)
    # Two texcoord sets, one sampler shared by two channels, sids that need sanitising.
    shared = sampler("diffuse-sampler")
    cases["phong_two_sets_shared_sampler"] = material("phong", extra={
        "diffuse": texture("diffuse", shared, texcoord="UV0", input_set=0),
        "specular": texture("specular", shared, texcoord="UV1", input_set=1),
        "ambient": texture("ambient", sampler("gl_Ambient map"), texcoord="UV1",
                           input_set=1),
    })
    cases["lambert_reserved_names"] = material("lambert", extra={
        "diffuse": texture("diffuse", sampler("texture2D")),
        "emission": texture("emission", sampler("fx_emission", img=image("e", "e.png")),
                            input_set=2),
        "ambient": texture("ambient", sampler("a__b-c", img=image("a", "a.png"))),
    })
    return cases
