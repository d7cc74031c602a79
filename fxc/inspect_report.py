"""`fxc inspect` output: the resolved documents as JSON data or as text for a person."""

from __future__ import annotations

from .model import Effect, Pass, ResolvedDocument, ResolvedMaterial, Sampler, Surface, Value


def material_json(m: ResolvedMaterial) -> dict:
    out: dict = {
        "id": m.id, "name": m.name, "effect": m.effect, "profile": m.profile,
        "technique": m.technique, "technique_reason": m.technique_reason,
        "instanced": m.instanced,
    }
    if m.shading is not None:
        out["shading"] = m.shading
        out["channels"] = {name: ch.to_json() for name, ch in m.channels.items()}
    if m.transparent_mode is not None:
        out["transparent_mode"] = m.transparent_mode
    out["params"] = {sid: p.to_json() for sid, p in m.params.items()}
    if m.variants:  # what each output target compiles, and why (its own profile order)
        out["targets"] = {t: {"profile": v.profile, "technique": v.technique,
                              "reason": v.technique_reason} for t, v in m.variants.items()}
    if m.extras:
        out["extras"] = m.extras
    return out


def pass_json(ps: Pass) -> dict:
    return {
        "sid": ps.sid,
        "states": [st.name for st in ps.states],
        "shaders": [{"stage": sh.stage, "entry": sh.entry,
                     "sources": [s.ref if s.kind == "import" else "<inline>"
                                 for s in sh.sources],
                     "bindings": [b.symbol for b in sh.bindings]} for sh in ps.shaders],
        "attributes": {a.symbol: a.semantic for a in ps.attributes},
        "bindings": [b.symbol for b in ps.bindings],
    }


def effect_json(fx: Effect) -> dict:
    profiles = []
    for p in fx.profiles:
        techniques = []
        for t in p.techniques:
            tj: dict = {"sid": t.sid}
            if t.common is not None:
                tj["shading"] = t.common.model
            if t.passes:
                tj["passes"] = [pass_json(ps) for ps in t.passes]
            techniques.append(tj)
        pj: dict = {"profile": p.kind, "techniques": techniques,
                    "params": [x.sid for x in p.params]}
        if p.platform:
            pj["platform"] = p.platform
        if p.code:
            pj["code"] = [{"kind": c.kind, "sid": c.sid, "url": c.url, "path": c.path,
                           "line": c.origin.line if c.origin else None} for c in p.code]
        if p.language:
            pj["language"] = p.language
        profiles.append(pj)
    return {"id": fx.id, "name": fx.name, "params": [x.sid for x in fx.params],
            "profiles": profiles}


def document_json(d: ResolvedDocument) -> dict:
    return {
        "source": d.source,
        "collada_version": d.collada_version or None,
        "materials": [material_json(m) for m in d.materials],
        "effects": [effect_json(fx) for fx in d.effects],
        "images": [i.to_json() for i in d.images],
        "diagnostics": [x.to_json() for x in d.diagnostics],
    }


def inspect_json(docs: list[ResolvedDocument]) -> dict:
    return {"documents": [document_json(d) for d in docs]}


def _value_text(ch) -> str:
    if ch.kind == "texture":
        img = ch.texture.image
        name = img.id if img else "<none>"
        state = "" if img is None or img.exists else " (missing)"
        s = ch.texture.states
        return (f"texture {name}{state} via {ch.texture.sid or '-'} texcoord {ch.texcoord} "
                f"set {ch.input_set} [{s.wrap_s}/{s.wrap_t} {s.minfilter}/{s.magfilter}/"
                f"{s.mipfilter}]")
    vals = " ".join(f"{v:g}" for v in ch.value or ())
    return f"{ch.kind} {vals}" + (f" (param {ch.param})" if ch.param else "")


def _params_text(params: dict) -> list[str]:
    out = []
    for sid, p in params.items():
        v = p.value
        if isinstance(v, Value) and p.semantic:
            text = f"{v.type} from the engine"
        elif isinstance(v, Value):
            text = f"{v.type} " + " ".join(f"{x:g}" if isinstance(x, float) else str(x)
                                           for x in v.data)
        elif isinstance(v, Sampler):
            text = f"{v.type} {v.image_url or v.source or '<no image>'}"
        elif isinstance(v, Surface):
            text = f"surface {v.type} {v.init_from or ''}".rstrip()
        else:
            text = "?"
        sem = f" ({p.semantic})" if p.semantic else ""
        where = f"  @{p.origin.line}" if p.origin and p.origin.line else ""
        out.append(f"      {sid:<18} {text}{sem}{where}")
    return out


def inspect_text(docs: list[ResolvedDocument]) -> str:
    lines: list[str] = []
    for d in docs:
        lines.append(f"{d.source}  (COLLADA {d.collada_version or '?'})")
        for m in d.materials:
            label = m.id if m.id is not None else "(no material)"
            what = f"profile_{m.profile}/{m.technique}" if m.profile else "no technique"
            shading = f" {m.shading}" if m.shading else ""
            lines.append(f"  material {label}: effect {m.effect}, {what}{shading}"
                         f"  [{m.technique_reason}]")
            for name, ch in m.channels.items():
                where = f"  @{ch.origin.line}" if ch.origin and ch.origin.line else ""
                lines.append(f"    {name:<20} {_value_text(ch)}{where}")
            if m.transparent_mode:
                lines.append(f"    {'opaque mode':<20} {m.transparent_mode}")
            shown = set()
            for t, v in m.variants.items():
                if (v.profile, v.technique) != (m.profile, m.technique):
                    what = f"profile_{v.profile}/{v.technique}" if v.profile else "nothing"
                    lines.append(f"    target {t}: {what}  [{v.technique_reason}]")
                    params = _params_text(v.params) if v.profile != "COMMON" else []
                    if params and tuple(params) not in shown:  # a hand-written technique's
                        shown.add(tuple(params))  # values (what setparam changed), once
                        lines += params
            if m.shading is None and m.params:
                lines.append(f"    params: {', '.join(m.params)}")
        for img in d.images:
            where = img.path or ("(embedded)" if img.embedded else
                                 f"{img.uri!r} (refused or unreadable)" if img.uri else "(none)")
            lines.append(f"  image {img.id}: {where}"
                         f"{'' if img.exists else '  MISSING'}")
        for x in d.diagnostics:
            lines.append(f"  {x.format()}")
    return "\n".join(lines) + "\n"
