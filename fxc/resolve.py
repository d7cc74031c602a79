"""Resolution: COLLADA's parameter rules applied, one ResolvedMaterial per material.

The rules are those of `collada-fx.md` §3: a reference names the nearest enclosing
`<newparam>` (technique → profile → effect; passes come with the programmable
profiles), a material's `<setparam>` overrides that value for that material only, and
`technique_hint` picks the technique. Only the chosen profile's scopes are searched, so
a same-sid param in profile_GLES or profile_CG never shadows profile_COMMON's.

Each output target also gets its own choice (`ResolvedMaterial.variants`): a hint counts
for a target when it names a profile the target compiles (or no profile), and without one
the target takes the first technique of the first profile in its `technique_order`
(`profiles/<target>.toml`: GLES2 then COMMON for gles2; GLSL, GLES2, COMMON for glsl and
vulkan). A programmable technique's passes get their own scopes (pass → technique →
profile → effect, setparams of technique, pass and material applied in that order) with
the samplers their bindings and states name resolved to images (`ResolvedProgram`).

Texcoord sets: a `<texture texcoord="NAME">` reads the geometry set that a
`<bind_vertex_input semantic="NAME">` of the material's instances names — checked against
the TEXCOORD sets of the bound geometry (a set it lacks: the one it has, FXC046) — and
without one the set NAME ends with when the geometry has it, else set 0 (FXC035).

This module never touches XML: it works on the model the readers built, and reports
through the diagnostics list it is given.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, replace

from .diagnostics import make
from .model import (
    DEFAULT_SAMPLER_STATES,
    DEFAULT_SAMPLER_STATES_141,
    FLOAT_CHANNELS,
    PROGRAMMABLE_PROFILES,
    SHADING_CHANNELS,
    ChannelSource,
    Diagnostic,
    DocumentModel,
    Effect,
    Image,
    Material,
    MaterialInstance,
    Origin,
    Param,
    PassScope,
    Profile,
    ResolvedChannel,
    ResolvedDocument,
    ResolvedImage,
    ResolvedMaterial,
    ResolvedParam,
    ResolvedProgram,
    ResolvedSampler,
    Sampler,
    SamplerStates,
    SetParam,
    Surface,
    Technique,
    Value,
    VertexInputBinding,
)
from .targets import TARGET_NAMES, load_target

OPAQUE_MODES = {"A_ONE": "1.4.1", "RGB_ZERO": "1.4.1", "A_ZERO": "1.5.0", "RGB_ONE": "1.5.0"}
#: Profiles fxc generates code for, in the order it prefers them without a hint.
COMPILED_PROFILES = ("COMMON", "GLSL", "GLES2")

EffectLookup = Callable[[str, Origin | None], Effect | None]


@dataclass(frozen=True)
class _Scope:
    """The params visible from a technique: sid → (Param, value, origin of the value)."""

    entries: dict[str, tuple[Param, object, Origin | None]]


_TRAILING_NUMBER = re.compile(r"([0-9]+)$")


def set_named_by(texcoord: str | None) -> int | None:
    """The set number a texcoord name ends with (TEX1, UV1, CHANNEL1, TEXCOORD1 → 1), or
    None when it ends in no number. Exporters number their texcoord names after the
    geometry set they mean; the conformance suite relies on it (collada-fx.md §3)."""
    m = _TRAILING_NUMBER.search(texcoord or "")
    if not m:
        return None
    digits = m.group(1).lstrip("0") or "0"  # TEX999...9 (a million digits): int() refuses
    return int(digits) if len(digits) <= 9 else None  # it, and no geometry has such a set


def _fallback_set(sets: tuple[int, ...]) -> int:
    """The set to use when the wanted one is missing from a geometry with `sets`: its only
    set when it has exactly one (what an engine can feed), else set 0."""
    return sets[0] if len(sets) == 1 else 0


def _strip_fragment(url: str | None) -> str | None:
    if not url:
        return None
    return url[1:] if url.startswith("#") else url


def _merge_extras(*holders) -> dict:
    """Exporter extras of effect, profile and technique: per kind, per exporter profile."""
    out: dict = {}
    for h in holders:
        for kind, by_profile in (h.extras if h is not None else {}).items():
            out.setdefault(kind, {}).update(by_profile)
    return out


def _image_index(library: tuple[Image, ...], *effects: Effect) -> dict[str, Image]:
    """Image ids of a document: its libraries' first, then those declared in effects and
    profiles (ids are document-wide; the first declaration of an id wins)."""
    out: dict[str, Image] = {}
    for img in (*library, *(i for fx in effects
                            for i in (*fx.images, *(j for p in fx.profiles for j in p.images)))):
        if img.id:
            out.setdefault(img.id, img)
    return out


class _Resolver:
    def __init__(self, model: DocumentModel, diagnostics: list[Diagnostic],
                 find_effect: EffectLookup | None) -> None:
        self.model = model
        self.diags = diagnostics
        self.find_effect = find_effect
        self.v15 = model.collada_version.startswith("1.5")
        self.images = _image_index(model.images, *model.effects)
        self.effects: dict[str, Effect] = {}
        for fx in model.effects:  # a duplicate id: the first one, as FXC012 says
            if fx.id:
                self.effects.setdefault(fx.id, fx)
        self.seen: set[Diagnostic] = set(diagnostics)
        self.listed: set[str] = set()  # effects whose uncompiled profiles were reported
        self.fallback = False  # resolving a target's variant, not the main choice
        # the instances binding the material being resolved (for unbound texcoord names)
        self.bound: tuple[MaterialInstance, ...] = ()
        # by material id, built once: a scan per material was quadratic in a library's
        # size (10,000 materials instanced once each: 10^8 comparisons)
        self._instances: dict[str, list[MaterialInstance]] = {}
        for inst in model.instances:
            target = _strip_fragment(inst.target)
            if target is not None:
                self._instances.setdefault(target, []).append(inst)

    # ------------------------------------------------------------------ diagnostics

    def diag(self, severity, code, message, origin: Origin | None) -> None:
        d = make(severity, code, message, origin, file=None if origin else self.model.source)
        # per-target variants and pass scopes look at the same declarations again: say once
        if d not in self.seen:
            self.seen.add(d)
            self.diags.append(d)

    # ------------------------------------------------------------------ technique choice

    def choose(self, effect: Effect, material: Material | None
               ) -> tuple[Profile | None, Technique | None, str]:
        hints = material.hints if material else ()
        for hint in hints:
            for profile in effect.profiles:
                if hint.profile and hint.profile.upper() != profile.kind:
                    continue
                for tech in profile.techniques:
                    if hint.ref and tech.sid == hint.ref:
                        return profile, tech, (f"technique_hint ref={hint.ref!r}"
                                               + (f" platform={hint.platform!r}"
                                                  if hint.platform else ""))
                if not hint.ref and profile.techniques:
                    return profile, profile.techniques[0], (
                        f"technique_hint profile={hint.profile!r}: first technique")
            self.diag("warning", "FXC042",
                      f"technique_hint ref={hint.ref!r} profile={hint.profile!r} matches no "
                      f"technique of effect {effect.id!r}", hint.origin)
        by_kind = {p.kind: p for p in reversed(effect.profiles)}
        for kind in COMPILED_PROFILES:
            p = by_kind.get(kind)
            if p is not None and p.techniques:
                why = ("profile_COMMON, the portable fallback" if kind == "COMMON"
                       else f"first technique of profile_{kind}")
                return p, p.techniques[0], why + (" (no technique_hint)" if not hints else "")
        for p in effect.profiles:
            if p.techniques:
                return p, p.techniques[0], f"first technique of profile_{p.kind}"
        return None, None, "no technique"

    def choose_for(self, effect: Effect, material: Material | None, target: str
                   ) -> tuple[Profile | None, Technique | None, str]:
        """The technique `target` compiles: its hints first, then its profile order."""
        order = load_target(target).technique_order
        for hint in material.hints if material else ():
            kinds = [hint.profile.upper()] if hint.profile else list(order)
            for kind in (k for k in kinds if k in order):
                for profile in (p for p in effect.profiles if p.kind == kind):
                    for tech in profile.techniques:
                        if (hint.ref and tech.sid == hint.ref) or (
                                not hint.ref and tech is profile.techniques[0]):
                            what = f"ref={hint.ref!r}" if hint.ref else \
                                f"profile={hint.profile!r}: first technique"
                            where = f" platform={hint.platform!r}" if hint.platform else ""
                            return profile, tech, f"technique_hint {what}{where}"
        hinted = " (no technique_hint for it)" if material and material.hints else ""
        for kind in order:
            for profile in (p for p in effect.profiles if p.kind == kind):
                if profile.techniques:
                    why = (f"first technique of profile_{kind}, the first profile in "
                           f"{target}'s order {' > '.join(order)}{hinted}")
                    return profile, profile.techniques[0], why
        return None, None, f"no technique for {target} (it compiles {', '.join(order)})"

    # ------------------------------------------------------------------ scopes

    def scope(self, effect: Effect, profile: Profile | None, tech: Technique | None,
              material: Material | None, pass_=None) -> _Scope:
        entries: dict[str, tuple[Param, object, Origin | None]] = {}

        def declare(layer) -> None:  # inner declarations replace outer ones
            for p in layer:
                entries[p.sid] = (p, p.value, p.origin)

        def override(setparams) -> None:
            for sp in setparams:
                hit = entries.get(sp.ref)
                if hit is None and self.fallback and self.declared_anywhere(effect, sp.ref):
                    continue  # a target's fallback technique: the setparam is for another one
                if hit is None:
                    self.diag("warning", "FXC039", f"setparam ref={sp.ref!r} names no "
                              f"newparam of effect {effect.id!r}", sp.origin)
                    continue
                if sp.value is None:  # unreadable (FXC020 said so): the declaration holds
                    continue
                entries[sp.ref] = (hit[0], self.coerce_override(hit[0], sp), sp.origin)

        # outermost first; a technique's setparams retarget what is declared out to it, so
        # a pass's own newparam of the same sid still shadows them (collada-fx.md §3)
        declare(effect.params)
        if profile is not None:
            declare(profile.params)
        if tech is not None:
            declare(tech.params)
            override(tech.setparams)
        if pass_ is not None:
            declare(pass_.params)
            override(pass_.setparams)
        if material is not None:
            override(material.setparams)
        return _Scope(entries)

    def coerce_override(self, param: Param, sp: SetParam) -> object:
        old, new = param.value, sp.value
        if isinstance(old, Value) and isinstance(new, Value) and old.type != new.type:
            self.diag("warning", "FXC037",
                      f"setparam ref={sp.ref!r} gives a {new.type} for a {old.type} param",
                      sp.origin)
        return new

    # ------------------------------------------------------------------ channels

    def image(self, image_id: str | None, origin: Origin | None) -> ResolvedImage | None:
        if not image_id:
            return None
        img = self.images.get(image_id)
        if img is None:
            self.diag("warning", "FXC032", f"image {image_id!r} is not declared", origin)
            return ResolvedImage(image_id, None, None, False, origin=origin)
        return ResolvedImage(img.id, img.uri, img.path, img.exists,
                             embedded=img.hex_data is not None, origin=img.origin)

    def states(self, written: SamplerStates) -> SamplerStates:
        base = DEFAULT_SAMPLER_STATES if self.v15 else DEFAULT_SAMPLER_STATES_141
        filled = {k: v for k, v in written.__dict__.items() if v is not None}
        return replace(base, **filled)

    def sampler(self, sid: str, sampler: Sampler, scope: _Scope,
                origin: Origin | None) -> ResolvedSampler:
        image = None
        if sampler.image_url:
            image = self.image(_strip_fragment(sampler.image_url), sampler.origin)
        elif sampler.source:
            hit = scope.entries.get(sampler.source)
            surface = hit[1] if hit else None
            if isinstance(surface, Surface):
                image = self.image(surface.init_from, surface.origin)
                if surface.init_from is None:
                    self.diag("warning", "FXC038",
                              f"surface {sampler.source!r} is initialised from no image",
                              surface.origin)
            elif sampler.source in self.images:
                self.diag("warning", "FXC031",
                          f"sampler {sid!r} <source> names image {sampler.source!r} "
                          "instead of a surface param", sampler.origin)
                image = self.image(sampler.source, sampler.origin)
            else:
                self.diag("warning", "FXC038",
                          f"sampler {sid!r}: source {sampler.source!r} is no surface param",
                          sampler.origin)
        else:
            self.diag("warning", "FXC038", f"sampler {sid!r} names no image", sampler.origin)
        return ResolvedSampler(sampler.type, image, self.states(sampler.states), sid, origin)

    def texture(self, name: str, src: ChannelSource, scope: _Scope,
                input_sets: dict[str, int]) -> ResolvedChannel:
        sid = src.texture or ""
        hit = scope.entries.get(sid)
        if hit is not None and isinstance(hit[1], Sampler):
            tex = self.sampler(sid, hit[1], scope, hit[2])
        elif sid in self.images:
            self.diag("warning", "FXC031",
                      f"<{name}> texture={sid!r} names an image, not a sampler param; "
                      "read with default sampler states", src.origin)
            tex = ResolvedSampler("sampler2D", self.image(sid, src.origin),
                                  self.states(SamplerStates()), None, src.origin)
        else:
            what = "a non-sampler param" if hit is not None else "nothing declared"
            self.diag("warning", "FXC032",
                      f"<{name}> texture={sid!r} names {what}; rendered as a missing image",
                      src.origin)
            tex = ResolvedSampler("sampler2D", None, self.states(SamplerStates()), None,
                                  src.origin)
        input_set = input_sets.get(src.texcoord or "")
        if input_set is None:
            input_set, why = self.unbound_set(src.texcoord)
            self.diag("warning", "FXC035",
                      f"<{name}> texcoord={src.texcoord!r} has no bind_vertex_input; "
                      f"texcoord set {input_set} used: {why}", src.origin)
        return ResolvedChannel(name, "texture", texture=tex, texcoord=src.texcoord,
                               input_set=input_set, origin=src.origin)

    def unbound_set(self, texcoord: str | None) -> tuple[int, str]:
        """(set, why) for a texcoord name that no bind_vertex_input binds.

        The set the name ends with when every geometry the material is bound to (whose
        sets are known) has it — the conformance suite's `twoImages` leaves TEX1 unbound
        and expects set 1 — else the geometry's only set, else set 0 (collada-fx.md §3).
        """
        named = set_named_by(texcoord)
        want = 0 if named is None else named
        known = [(i.geometry, i.texcoord_sets) for i in self.bound
                 if i.texcoord_sets is not None]
        origin = (f"the name ends in {named}" if named is not None
                  else "the name ends in no number")
        if not known:
            where = "no geometry is bound to the material" if not self.bound else \
                "the bound geometry's TEXCOORD sets are not known"
            return 0, f"{origin}, and {where}" if want else where
        names = ", ".join(repr(g) for g, _sets in known)
        if all(want in sets for _g, sets in known):
            return want, f"{origin} and geometry {names} has set {want}"
        sets = known[0][1]
        have = ", ".join(str(x) for x in sets) or "none"
        used = _fallback_set(sets)
        return used, (f"{origin}, but geometry {names} has no set {want} (its sets: {have}"
                      f"{'; the only one used' if len(sets) == 1 else ''})")

    def literal(self, name: str, nums: tuple, origin: Origin | None,
                param: str | None = None) -> ResolvedChannel:
        if name in FLOAT_CHANNELS:
            if len(nums) != 1:
                self.diag("warning", "FXC036",
                          f"<{name}> takes one float; the first of {len(nums)} values is used",
                          origin)
            return ResolvedChannel(name, "float", value=(float(nums[0]) if nums else 0.0,),
                                   param=param, origin=origin)
        vals = tuple(float(x) for x in nums)
        if len(vals) == 3:
            self.diag("info", "FXC036", f"<{name}>: RGB colour given, alpha 1 added", origin)
            vals += (1.0,)
        elif len(vals) != 4:
            self.diag("warning", "FXC037",
                      f"<{name}> needs an RGBA colour, got {len(vals)} value(s)", origin)
            # one value is a grey (as a float channel would be); missing ones black, alpha 1
            vals = (vals * 3 + (1.0,)) if len(vals) == 1 else \
                (vals + (0.0, 0.0, 0.0, 1.0)[len(vals):])[:4]
        return ResolvedChannel(name, "color", value=vals, param=param, origin=origin)

    def channel(self, name: str, src: ChannelSource, scope: _Scope,
                input_sets: dict[str, int]) -> ResolvedChannel | None:
        if src.kind in ("color", "float"):
            return self.literal(name, src.value or (), src.origin)
        if src.kind == "texture":
            return self.texture(name, src, scope, input_sets)
        hit = scope.entries.get(src.ref or "")
        if hit is None:
            self.diag("error", "FXC030",
                      f"<{name}><param ref={src.ref!r}/> names no newparam in any enclosing "
                      "scope", src.origin)
            return None
        value, origin = hit[1], hit[2]
        if isinstance(value, Value) and value.type.startswith("float"):
            return self.literal(name, value.data, origin, param=src.ref)
        if isinstance(value, Sampler):
            tex_src = replace(src, kind="texture", texture=src.ref)
            return self.texture(name, tex_src, scope, input_sets)
        if value is None:  # its <newparam>'s value could not be read (said there)
            what = "holds no value that could be read"
        else:
            kind = value.type if isinstance(value, Value) else type(value).__name__
            what = f"holds a {kind}, which is no colour or float"
        self.diag("warning", "FXC037", f"<{name}> param {src.ref!r} {what}; channel treated "
                  "as absent", src.origin)
        return None

    # ------------------------------------------------------------------ materials

    def instances_of(self, material_id: str | None) -> tuple[MaterialInstance, ...]:
        if material_id is None:
            return ()
        return tuple(self._instances.get(material_id, ()))

    def bound_set(self, material_id: str | None, inst: MaterialInstance,
                  b: VertexInputBinding) -> int | None:
        """The set a bind_vertex_input gives, checked against the bound geometry.

        A set the geometry lacks (Blender binds CHANNEL1 to set 1 on meshes whose one
        TEXCOORD input has no set number) cannot be fed by any engine: warning FXC046
        (a lenient reading, an error under --strict), and the set that exists is used —
        the geometry's only one, else set 0.
        """
        if b.input_set is None:
            return None
        sets = inst.texcoord_sets
        if sets is None or b.input_set in sets or (
                b.input_semantic not in (None, "TEXCOORD", "UV")):
            return b.input_set
        used = _fallback_set(sets)
        have = ", ".join(str(x) for x in sets) or "none"
        self.diag("warning", "FXC046",
                  f"material {material_id!r}: bind_vertex_input semantic={b.semantic!r} "
                  f"input_set={b.input_set} names a TEXCOORD set geometry "
                  f"{inst.geometry!r} does not have (its sets: {have}); set {used} used",
                  b.origin)
        return used

    def input_sets(self, material_id: str | None) -> dict[str, int]:
        out: dict[str, int] = {}
        for inst in self.instances_of(material_id):
            for b in inst.vertex_inputs:
                input_set = self.bound_set(material_id, inst, b)
                if input_set is None:
                    continue
                prev = out.setdefault(b.semantic, input_set)
                if prev != input_set:
                    self.diag("warning", "FXC035",
                              f"material {material_id!r}: instances bind {b.semantic!r} to "
                              f"sets {prev} and {input_set}; set {prev} used", b.origin)
        return out

    def effect_of(self, material: Material) -> Effect | None:
        url = material.effect_url
        if not url:
            return None
        if url.startswith("#"):
            fx = self.effects.get(url[1:])
        elif "#" not in url and url in self.effects:
            self.diag("warning", "FXC009", f"instance_effect url={url!r} lacks '#'; read as "
                      "a fragment", material.origin)
            fx = self.effects[url]
        else:
            fx = self.find_effect(url, material.origin) if self.find_effect else None
            if fx is None and not self.find_effect:
                self.diag("error", "FXC010", f"effect {url!r} is in another document",
                          material.origin)
            return fx
        if fx is None:
            self.diag("error", "FXC040", f"material {material.id!r} instantiates {url!r}, "
                      "which is no effect", material.origin)
        return fx

    def material(self, effect: Effect, material: Material | None) -> ResolvedMaterial:
        """The material with the target-independent choice, and a variant per target."""
        if effect.home_images is None:
            return self._material(effect, material)
        saved = self.images, self.v15  # another document's effect: its ids, its defaults
        self.images = _image_index(effect.home_images, effect)
        self.v15 = (effect.home_version or "").startswith("1.5")
        try:
            return self._material(effect, material)
        finally:
            self.images, self.v15 = saved

    def _material(self, effect: Effect, material: Material | None) -> ResolvedMaterial:
        main = self.resolved(effect, material, self.choose(effect, material))
        variants: dict[str, ResolvedMaterial] = {}
        for target in TARGET_NAMES:
            profile, tech, why = self.choose_for(effect, material, target)
            if profile is not None and (profile.kind, tech.sid) == (main.profile,
                                                                      main.technique):
                variants[target] = replace(main, technique_reason=why)
            elif profile is None:  # nothing to compile: no scope, no setparam warnings
                variants[target] = ResolvedMaterial(
                    id=main.id, name=main.name, effect=main.effect, profile=None,
                    technique=None, technique_reason=why, instanced=main.instanced,
                    origin=main.origin)
            else:
                self.fallback = True
                try:
                    variants[target] = self.resolved(effect, material, (profile, tech, why))
                finally:
                    self.fallback = False
        self.list_uncompiled(effect, variants)
        return replace(main, variants=variants)

    @staticmethod
    def declared_anywhere(effect: Effect, sid: str) -> bool:
        layers = [effect.params, *(p.params for p in effect.profiles),
                  *(t.params for p in effect.profiles for t in p.techniques),
                  *(ps.params for p in effect.profiles for t in p.techniques for ps in t.passes)]
        return any(x.sid == sid for layer in layers for x in layer)

    def list_uncompiled(self, effect: Effect, variants: dict[str, ResolvedMaterial]) -> None:
        """profile_CG / GLES / BRIDGE techniques: named once per effect, with what is used."""
        if effect.id in self.listed:
            return
        self.listed.add(effect.id or "")
        used = ", ".join(f"{t}: " + (f"profile_{v.profile}/{v.technique}" if v.profile
                                      else "nothing") for t, v in variants.items())
        for p in effect.profiles:
            if p.kind not in COMPILED_PROFILES and p.techniques:
                sids = ", ".join(repr(t.sid) for t in p.techniques)
                self.diag("info", "FXC041", f"effect {effect.id!r}: profile_{p.kind} "
                          f"technique(s) {sids} are listed but not compiled ({used})",
                          p.origin)

    def program(self, effect: Effect, profile: Profile, tech: Technique,
                material: Material | None) -> ResolvedProgram:
        passes = []
        for ps in tech.passes:
            scope = self.scope(effect, profile, tech, material, ps)
            params = {sid: ResolvedParam(sid, value, p.semantic, p.modifier, p.annotations, o)
                      for sid, (p, value, o) in scope.entries.items()}
            samplers: dict = {}
            refs = [(b.param, b.value, f"bind:{b.symbol}", b.origin)
                    for sh in ps.shaders for b in sh.bindings] + \
                   [(b.param, b.value, f"bind:{b.symbol}", b.origin) for b in ps.bindings]
            for st in ps.states:
                refs += [(sid, None, "", st.origin) for sid in st.params.values()]
                if st.sampler is not None:
                    refs.append((None, st.sampler, f"state:{st.name}:{st.index}", st.origin))
            for sid, literal, key, origin in refs:
                if sid is not None and sid not in samplers:
                    hit = scope.entries.get(sid)
                    if hit is not None and isinstance(hit[1], Sampler):
                        samplers[sid] = self.sampler(sid, hit[1], scope, hit[2])
                elif isinstance(literal, Sampler) and key not in samplers:
                    samplers[key] = self.sampler(key, literal, scope, origin)
            passes.append(PassScope(params, samplers))
        return ResolvedProgram(profile, tech, tuple(passes))

    def vertex_inputs(self, material_id: str | None) -> dict:
        out: dict[str, tuple[str | None, int | None]] = {}
        for inst in self.instances_of(material_id):
            for b in inst.vertex_inputs:
                out.setdefault(b.semantic, (b.input_semantic,
                                            self.bound_set(material_id, inst, b)))
        return out

    def resolved(self, effect: Effect, material: Material | None, choice
                 ) -> ResolvedMaterial:
        profile, tech, why = choice
        scope = self.scope(effect, profile, tech, material)
        params = {
            sid: ResolvedParam(sid, value, p.semantic, p.modifier, p.annotations, origin)
            for sid, (p, value, origin) in scope.entries.items()
        }
        mid = material.id if material else None
        instanced = mid in self._instances
        base = dict(
            instanced=instanced and mid is not None,
            id=mid, name=material.name if material else None, effect=effect.id,
            profile=profile.kind if profile else None, technique=tech.sid if tech else None,
            technique_reason=why, params=params,
            extras=_merge_extras(effect, profile, tech),
            origin=material.origin if material else effect.origin,
        )
        if tech is None or tech.common is None:
            program = None
            if tech is not None and profile.kind in PROGRAMMABLE_PROFILES:
                program = self.program(effect, profile, tech, material)
            return ResolvedMaterial(**base, program=program,
                                    vertex_inputs=self.vertex_inputs(mid))
        shading = tech.common
        input_sets = self.input_sets(mid)
        self.bound = self.instances_of(mid)
        channels: dict[str, ResolvedChannel] = {}
        for name, src in shading.channels.items():
            if name not in SHADING_CHANNELS[shading.model]:
                self.diag("warning", "FXC021",
                          f"<{name}> is not a channel of <{shading.model}>; kept, unused",
                          src.origin)
            ch = self.channel(name, src, scope, input_sets)
            if ch is not None:
                channels[name] = ch
        return ResolvedMaterial(**base, shading=shading.model, channels=channels,
                                transparent_mode=self.opaque_mode(shading.channels))

    def opaque_mode(self, channels: dict[str, ChannelSource]) -> str | None:
        src = channels.get("transparent")
        if src is None:
            return None
        mode = src.opaque
        if mode is None:
            self.diag("warning", "FXC034", "<transparent> without opaque=; A_ONE assumed",
                      src.origin)
            return "A_ONE"
        if mode not in OPAQUE_MODES:
            self.diag("warning", "FXC045", f"opaque={mode!r} is no COLLADA mode; A_ONE used",
                      src.origin)
            return "A_ONE"
        if OPAQUE_MODES[mode] == "1.5.0" and not self.v15:
            self.diag("warning", "FXC044",
                      f"opaque={mode!r} is COLLADA 1.5; applied in this 1.4 document anyway",
                      src.origin)
        return mode

    def run(self) -> tuple[ResolvedMaterial, ...]:
        out = []
        used: set[str] = set()
        for m in self.model.materials:
            fx = self.effect_of(m)
            if fx is None:
                out.append(ResolvedMaterial(id=m.id, name=m.name, effect=_strip_fragment(
                    m.effect_url), profile=None, technique=None,
                    technique_reason="effect not found", origin=m.origin))
                continue
            used.add(fx.id or "")
            out.append(self.material(fx, m))
        for fx in self.model.effects:
            if (fx.id or "") not in used:
                out.append(self.material(fx, None))
        for r in out:
            if r.profile is not None and r.profile not in COMPILED_PROFILES:
                self.diag("info", "FXC041", f"material {r.id!r} uses profile_{r.profile}, "
                          "which fxc lists but does not compile", r.origin)
            elif r.profile is None and r.technique_reason == "no technique":
                self.diag("warning", "FXC043", f"effect {r.effect!r} has no technique",
                          r.origin)
        return tuple(out)


def resolve_document(model: DocumentModel, diagnostics: list[Diagnostic],
                     find_effect: EffectLookup | None = None) -> ResolvedDocument:
    """Resolve every material of `model` (then every effect no material uses).

    `diagnostics` is the document's list so far (from loading and reading); resolution
    appends to it, and the ResolvedDocument carries the whole list.
    """
    materials = _Resolver(model, diagnostics, find_effect).run()
    images = []
    seen = set()
    for img in model.images + tuple(i for fx in model.effects for i in fx.images) + tuple(
            i for fx in model.effects for p in fx.profiles for i in p.images):
        key = (img.id, img.origin)
        if key in seen:
            continue
        seen.add(key)
        images.append(ResolvedImage(img.id, img.uri, img.path, img.exists,
                                    embedded=img.hex_data is not None, origin=img.origin))
    return ResolvedDocument(model.source, model.collada_version, materials, model.effects,
                            tuple(images), tuple(diagnostics))
