"""Render states of a programmable pass → a portable state block for one target.

Every state of the 1.4.1 `gl_pipeline_settings` group and the 1.5 `<states>` groups is a row
of `profiles/states.toml`: its fields (type and schema default), the GL calls it means, the
portable-state fields it sets and which targets can express it. This module only walks
that table. For one pass and target it gives:

- `collada`: each state as written, its values resolved (a `param=` goes through the pass
  scope, a missing value takes the schema default), its GL calls, whether the target can
  express it (and why not), and what it requires (a Vulkan device feature...);
- `gl_calls`: the calls of the states the target expresses, in document order;
- the portable state (fxc's defaults, then each expressed state in order), from which come
  the `blend`/`depth`/`raster` blocks in the shape of profile_COMMON passes (so one engine
  reads both) plus `stencil`, `multisample`, `scissor`, `clear`, `textures`;
- `vulkan`: the Vulkan pipeline create-info fields of that portable state (blend
  attachment, colour blend, depth/stencil, rasterisation, multisample, viewport).

A state the target cannot express is FXC310 and never silently dropped: it stays in
`collada` with `"supported": false` and its reason. A bad value is FXC311; a needed
device feature FXC312.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field

from ..diagnostics import make
from ..model import Diagnostic, PassScope, RenderState, Sampler, Surface, Value
from ..read.values import XS_DOUBLE, XS_INT, xml_words
from ..targets import Target
from . import data

_NUMERIC = {"float": (float, 1), "float2": (float, 2), "float3": (float, 3),
            "float4": (float, 4), "float4x4": (float, 16), "int": (int, 1), "int2": (int, 2),
            "int4": (int, 4), "uint": (int, 1), "ubyte": (int, 1)}
#: The range of each integer field type: GL takes masks as GLuint, stencil references and
#: masks of the 1.4.1 schema as xs:unsignedByte, the rest as GLint.
_INT_RANGE = {"int": (-(1 << 31), (1 << 31) - 1), "int2": (-(1 << 31), (1 << 31) - 1),
              "int4": (-(1 << 31), (1 << 31) - 1), "uint": (0, (1 << 32) - 1),
              "ubyte": (0, 255)}
#: States whose float value has a narrower range than "finite" (GL errors, or a size that
#: means nothing, outside it): name -> (low, high, whether low itself is allowed).
_FLOAT_RANGE = {"point_size": (0.0, math.inf, False), "line_width": (0.0, math.inf, False),
                "point_size_min": (0.0, math.inf, True), "point_size_max": (0.0, math.inf, True),
                "point_fade_threshold_size": (0.0, math.inf, True),
                "fog_density": (0.0, math.inf, True), "clear_depth": (0.0, 1.0, True),
                "sample_coverage": (0.0, 1.0, True), "alpha_func": (0.0, 1.0, True),
                "light_spot_exponent": (0.0, 128.0, True),
                "material_shininess": (0.0, 128.0, True)}
_IGNORED = frozenset({"gl_hook_abstract", "extra"})


@dataclass(frozen=True)
class StateBlock:
    collada: tuple[dict, ...]
    gl_calls: tuple[str, ...]
    portable: dict
    vulkan: dict
    requires: tuple[str, ...]
    diagnostics: tuple[Diagnostic, ...]

    def manifest(self, target: Target) -> dict:
        """The pass's `states` entry: COMMON-shaped blend/depth/raster, then the rest."""
        p = self.portable
        vk = self.vulkan
        blend = {**p["blend"], "dual_source": False}
        depth = {k: p["depth"][k] for k in ("test_enable", "write_enable", "func")}
        depth.update({k: v for k, v in p["depth"].items() if k not in depth})
        raster = dict(p["raster"])
        if target.descriptor_sets:  # the Vulkan target: vk fields beside, like profile_COMMON
            blend["vk"] = {**vk["VkPipelineColorBlendAttachmentState"],
                           "blendConstants": p["blend"]["constant"]}
            ds = vk["VkPipelineDepthStencilStateCreateInfo"]
            depth["vk"] = {k: ds[k] for k in ("depthTestEnable", "depthWriteEnable",
                                              "depthCompareOp")}
            rs = vk["VkPipelineRasterizationStateCreateInfo"]
            raster["vk"] = {"cullMode": rs["cullMode"], "frontFace": rs["frontFace"]}
        return {"blend": blend, "depth": depth, "raster": raster, "stencil": p["stencil"],
                "multisample": p["multisample"], "scissor": p["scissor"],
                "clear": p["clear"], "textures": p["textures"], "dither": p["dither"],
                "collada": list(self.collada), "gl_calls": list(self.gl_calls),
                "vulkan": vk, "unsupported": [e["name"] for e in self.collada
                                              if not e["supported"]]}


def _word(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and v.is_integer():
        return str(int(v))
    return str(v)


def _param_text(value) -> str | None:
    if isinstance(value, Value):
        return " ".join(_word(x) for x in value.data)
    return None


def _parse(ftype: str, text: str, name: str) -> tuple[object, str | None]:
    """(typed value, problem) for one field's text."""
    tables = data.states()["enums"]
    words = text.split()
    if ftype in tables:
        key = text.strip().upper()
        key = key[3:] if key.startswith("GL_") else key
        if key not in tables[ftype]:
            return None, f"{text!r} is not a {ftype} value ({', '.join(tables[ftype])})"
        return tables[ftype][key], None
    if ftype in ("bool", "bool4"):
        want = 4 if ftype == "bool4" else 1
        vals = []
        for w in words:
            lw = w.lower()
            if lw not in ("true", "false", "1", "0"):
                return None, f"{text!r} is not a list of {want} bool(s)"
            vals.append(lw in ("true", "1"))
        if len(vals) != want:
            return None, f"{text!r} is not a list of {want} bool(s)"
        return (vals[0] if want == 1 else vals), None
    if ftype in _NUMERIC:
        return _number(ftype, text, name)
    return text, None  # string, sampler


def _number(ftype: str, text: str, name: str) -> tuple[object, str | None]:
    """A numeric field by the value reader's grammar (xs:int / xs:double, XML whitespace
    only), range-checked by its type: `1_0` and Arabic-Indic digits are no numbers, 1.9 is
    no mask, 1e30 no uint32, and a point size is positive."""
    conv, want = _NUMERIC[ftype]
    words = xml_words(text)
    shown = text.strip()[:40]
    if conv is int:
        if not all(XS_INT.fullmatch(w) and len(w) <= 12 for w in words):
            return None, f"{shown!r} is not {want} whole number(s)"
        vals: list = [int(w) for w in words]
        low, high = _INT_RANGE[ftype]
        if not all(low <= v <= high for v in vals):
            return None, f"{shown!r} is outside {ftype}'s range {low} to {high}"
    else:
        if not all(XS_DOUBLE.fullmatch(w) for w in words):
            return None, f"{shown!r} is not {want} number(s)"
        vals = [float(w) for w in words]
        if not all(math.isfinite(v) for v in vals):
            return None, f"{shown!r} is not {want} finite number(s)"
        low, high, closed = _FLOAT_RANGE.get(name, (-math.inf, math.inf, True))
        if not all((low <= v if closed else low < v) and v <= high for v in vals):
            lo = f"[{low:g}" if closed else f"({low:g}"
            return None, f"{shown!r} is outside <{name}>'s range {lo}, {high:g}]"
    if len(vals) != want:
        return None, f"{shown!r} holds {len(vals)} value(s), {ftype} takes {want}"
    return (vals[0] if want == 1 else vals), None


def _gl_text(ftype: str, value) -> str:
    if isinstance(value, bool):
        return "GL_TRUE" if value else "GL_FALSE"
    if isinstance(value, list):
        return ", ".join(_gl_text(ftype, v) for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _collada_word(ftype: str, value) -> str:
    """The COLLADA spelling of a typed value, for `excluded`/`fixed` comparisons."""
    if ftype in data.states()["enums"] and isinstance(value, str):
        return value[3:] if value.startswith("GL_") else value
    if isinstance(value, list):
        return " ".join(_collada_word(ftype, v) for v in value)
    return _word(value)


def _calls(spec: dict, fields: dict, gl_fields: dict, index: int | None) -> list[str]:
    idx = str(index if index is not None else 0)
    if "cap" in spec:
        cap = spec["cap"].replace("{index}", idx)
        calls = [f"gl{'Enable' if fields.get('value') else 'Disable'}({cap})"]
    else:
        calls = [c.replace("{index}", idx).format(**gl_fields) for c in spec.get("gl", [])]
    # GL_LIGHT0 + 2 → GL_LIGHT2, as the GL headers name them
    return [re.sub(r"\b(GL_[A-Z_]*?)0 \+ (\d+)\b", r"\g<1>\2", c) for c in calls]


def _set(portable: dict, path: str, value) -> None:
    parts = path.split(".")
    node = portable
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = copy.deepcopy(value)


@dataclass
class _Plan:
    """The block being built, state by state; `plan_states` freezes it into a StateBlock."""
    portable: dict
    collada: list[dict] = field(default_factory=list)
    calls: list[str] = field(default_factory=list)
    requires: list[str] = field(default_factory=list)
    diags: list[Diagnostic] = field(default_factory=list)


def plan_states(states: tuple[RenderState, ...], scope: PassScope, target: Target
                ) -> StateBlock:
    """The state block of one pass for `target` (see the module doc)."""
    table = data.states()
    plan = _Plan(copy.deepcopy(table["defaults"]))
    for st in states:
        if st.name in _IGNORED:
            continue
        spec = table["state"].get(st.name)
        if spec is None:
            _unknown_state(st, plan)
        else:
            _plan_state(st, spec, scope, target, plan)
    return StateBlock(tuple(plan.collada), tuple(plan.calls), plan.portable,
                      vulkan_fields(plan.portable), tuple(plan.requires), tuple(plan.diags))


def _unknown_state(st: RenderState, plan: _Plan) -> None:
    """An element no row of the table names: FXC311, and kept in `collada` as unsupported
    so it is never silently dropped."""
    plan.diags.append(make("warning", "FXC311", f"<{st.name}> is no render state of "
                           "COLLADA FX; ignored", st.origin))
    plan.collada.append({"name": st.name, "supported": False, "line": st.origin.line
                         if st.origin else None, "reason": "unknown state"})


def _plan_state(st: RenderState, spec: dict, scope: PassScope, target: Target,
                plan: _Plan) -> None:
    """One known state: its values resolved, then either refused on `target` (FXC310, kept
    in `collada` with its reason) or applied to the calls, requirements and portable state."""
    tname = target.name
    fields, words, gl_fields, params = _resolve_fields(st, spec, scope, plan.diags)
    entry = _entry(st, spec, fields, words, gl_fields, params)
    reason, implicit = _refusal(st, spec, words, target)
    if reason is not None:
        why = data.states()["reasons"].get(reason, reason)
        entry.update(supported=False, reason=why)
        plan.diags.append(make("warning", "FXC310", f"<{st.name}> cannot be expressed on "
                               f"{tname}: {why}; not applied", st.origin))
        plan.collada.append(entry)
        return
    entry["supported"] = True
    if implicit:
        entry["implicit"] = True
        entry["gl"] = []
    feature = _feature(spec, words, tname)
    if feature:
        entry["requires"] = feature
        if feature not in plan.requires:
            plan.requires.append(feature)
        plan.diags.append(make("info", "FXC312", f"<{st.name}> needs {feature} on {tname}",
                               st.origin))
    plan.calls += entry["gl"]
    _apply(plan.portable, spec, st, fields, words)
    plan.collada.append(entry)


def _resolve_fields(st: RenderState, spec: dict, scope: PassScope, diags: list[Diagnostic]
                    ) -> tuple[dict, dict[str, str], dict[str, str], dict[str, str]]:
    """Each field of the state's row typed: as written, through a `param=`, from the state's
    own sampler, or the schema default; a bad value is FXC311 and takes the default. Gives
    (typed values, COLLADA words, GL texts, the params named) by field name."""
    fields: dict = {}
    words: dict[str, str] = {}
    gl_fields: dict[str, str] = {}
    params: dict[str, str] = {}
    for fname, ftype, default in spec["fields"]:
        text = st.values.get(fname)
        if fname in st.params:
            params[fname] = st.params[fname]
            text = _param_field_text(st, fname, ftype, scope, text, diags)
        if ftype == "sampler" and text is None and st.sampler is not None:
            text = f"state:{st.name}:{st.index}"
        if text is None:
            text = default
        value, problem = _parse(ftype, text, st.name)
        if problem is not None:
            diags.append(make("error", "FXC311", f"<{st.name}> {fname}: {problem}; the "
                              f"schema default {default!r} is used", st.origin))
            value, _ = _parse(ftype, default, st.name)
        fields[fname] = value
        words[fname] = _collada_word(ftype, value)
        gl_fields[fname] = _gl_text(ftype, value)
    return fields, words, gl_fields, params


def _param_field_text(st: RenderState, fname: str, ftype: str, scope: PassScope,
                      text: str | None, diags: list[Diagnostic]) -> str | None:
    """A field given by `param=`, through the pass scope: a sampler field takes the sid of
    a sampler param, any other the param's value as text. A sid that names nothing, or a
    param of the wrong kind, is an error (FXC030/FXC311); `text` (as written) stays, except
    for a sampler field, which then has none."""
    sid = st.params[fname]
    p = scope.params.get(sid)
    if ftype == "sampler":
        text = sid if sid in scope.samplers or (
            p is not None and isinstance(p.value, Sampler)) else None
        if text is None:
            diags.append(make("error", "FXC030", f"<{st.name} param={sid!r}> "
                              "names no sampler param in any enclosing scope", st.origin))
    elif p is None:
        diags.append(make("error", "FXC030", f"<{st.name}> {fname} param={sid!r}"
                          " names no newparam in any enclosing scope; the "
                          "schema default is used", st.origin))
    else:
        text = _param_text(p.value)
        if text is None:
            kind = "surface" if isinstance(p.value, Surface) else type(p.value).__name__
            diags.append(make("error", "FXC311", f"<{st.name}> {fname} "
                              f"param={sid!r} holds a {kind}, not a {ftype}", st.origin))
    return text


def _entry(st: RenderState, spec: dict, fields: dict, words: dict[str, str],
           gl_fields: dict[str, str], params: dict[str, str]) -> dict:
    """The state's `collada` entry as written: its words, line, index, params and GL calls
    (`supported` and the rest follow once the target has judged it)."""
    entry: dict = {"name": st.name, "values": words, "line": st.origin.line
                   if st.origin else None}
    if st.index is not None:
        entry["index"] = st.index
    if params:
        entry["params"] = params
    entry["gl"] = _calls(spec, fields, gl_fields, st.index)
    return entry


def _refusal(st: RenderState, spec: dict, words: dict[str, str], target: Target
             ) -> tuple[str | None, bool]:
    """(why `target` cannot express the state or None, whether it is implicit there): the
    row's `unsupported` and `excluded` values, and a `fixed` behaviour the target always
    has, which the state either restates (implicit, no calls) or contradicts."""
    tname = target.name
    reason = spec.get("unsupported", {}).get(tname)
    for fname, bad in spec.get("excluded", {}).get(tname, {}).items():
        if words.get(fname) in bad:
            why = spec.get("excluded_reason", {}).get(tname, "not available there")
            reason = f"{fname} {words[fname]}: {why}"
    fixed = spec.get("fixed", {}).get(tname)
    implicit = False
    if fixed is not None:
        if words.get("value") == fixed:
            implicit = True
        else:
            reason = f"{target.description} always behaves as {st.name} {fixed}"
    return reason, implicit


def _feature(spec: dict, words: dict[str, str], tname: str) -> str | None:
    """The device feature the state needs on `tname` (FXC312), or None: always, or only
    for some values (`requires_values`), or for all but some (`requires_unless`)."""
    feature = spec.get("requires", {}).get(tname)
    if not feature:
        return None
    only, unless = spec.get("requires_values"), spec.get("requires_unless")
    if only is None and unless is None:
        return feature
    vals = words.values()
    if only is not None and any(w in only for w in vals):
        return feature
    if unless is not None and not all(w in unless for w in vals):
        return feature
    return None


def _apply(portable: dict, spec: dict, st: RenderState, fields: dict,
           words: dict[str, str]) -> None:
    """The expressed state's fields into the portable state, by the row's `set` paths; a
    `{face}` path sets front, back or both, an `{index}` path the state's index."""
    for path, fname in spec.get("set", {}).items():
        value = fields[fname]
        if "{face}" in path:
            face = words.get("face", "FRONT_AND_BACK")
            for f in (("front", "back") if face == "FRONT_AND_BACK" else (face.lower(),)):
                _set(portable, path.replace("{face}", f), value)
        else:
            _set(portable, path.replace("{index}", str(st.index or 0)), value)


def _lookup(portable: dict, path: str):
    m = re.fullmatch(r"(.*?)(?:\[(\d+)\])?", path)
    node = portable
    for p in m.group(1).split("."):
        node = node[p]
    return node[int(m.group(2))] if m.group(2) is not None else node


def vulkan_fields(portable: dict) -> dict:
    """The Vulkan pipeline fields of a portable state, by the [vulkan] table."""
    table = data.states()
    vk = table["vk"]
    out: dict = {}
    for struct, fields in table["vulkan"].items():
        out[struct] = {}
        for fname, spec in fields.items():
            path, _, conv = spec.partition(":")
            out[struct][fname] = _vk_value(portable, path, conv, vk)
    return out


def _vk_value(portable: dict, path: str, conv: str, vk: dict):
    if path == "raster.cull":
        r = portable["raster"]
        return vk["cull"][r["cull_face"]] if r["cull_enable"] else "VK_CULL_MODE_NONE"
    if path == "blend.color_mask":
        bits = [f"VK_COLOR_COMPONENT_{c}_BIT"
                for c, on in zip("RGBA", portable["blend"]["color_mask"]) if on]
        return "|".join(bits) or "0"
    if path in ("stencil.front", "stencil.back"):
        s = _lookup(portable, path)
        return {"failOp": vk["stencil_op"][s["fail"]], "passOp": vk["stencil_op"][s["zpass"]],
                "depthFailOp": vk["stencil_op"][s["zfail"]],
                "compareOp": vk["compare"][s["func"]], "compareMask": s["mask"],
                "writeMask": s["write_mask"], "reference": s["ref"]}
    if path == "scissor":
        s = portable["scissor"]
        if not s["test_enable"]:
            return None
        x, y, w, h = s["rect"]
        return {"offset": {"x": x, "y": y}, "extent": {"width": w, "height": h}}
    if path == "clear":
        c = portable["clear"]
        if not c:
            return None
        out: dict = {}
        if "color" in c:
            out["color"] = {"float32": c["color"]}
        if "depth" in c or "stencil" in c:
            out["depthStencil"] = {"depth": c.get("depth", 1.0),
                                   "stencil": c.get("stencil", 0)}
        return out
    value = _lookup(portable, path)
    return vk[conv][value] if conv else value
