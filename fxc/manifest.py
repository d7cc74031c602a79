"""The manifest's shape: each distinct program listed once, materials naming theirs.

An asset library has thousands of materials and dozens of programs. Repeating a program's
interface (uniforms, blocks, attributes, outputs, states) under every material made the
manifest 35 KB a material and its `json.dumps` half of a large compile, so the compiler's
full per-material passes are split here, in one place, into

- `programs[id]`: a target and its passes with everything that depends on the program's
  features only (stage files, interface, render states), shared by every material whose
  features are the same; the id is a hash of that content, so it is stable across runs
  and inputs;
- per material and target: `program` (the id) and, per pass, only its own values: the
  uniform values, each sampler's COLLADA sid, image and states (`MATERIAL_FIELDS`), the
  newparam (sid, semantic) a profile_COMMON channel's value came from, and the blend
  constant a transparent colour sets (`MATERIAL_STATES`).

Version 3: what a profile_COMMON channel feeds is not repeated per target either. A
uniform whose `source` is a channel, and a sampler whose first `channels` entry is one,
take their material part from the material's `values[channel]` (`derived`): the value,
the newparam and its semantic; the sampler's sid, image and COLLADA states. Only what
differs per target stays in the target's passes (a sampler's states in the target's
spelling, the blend constant), and a channel the material does not set is not in its
values at all: the program's uniform has its `default`. The techniques the targets chose
(profile, technique, why) and the sampler states in each target's spelling are listed
once too (`techniques`, `sampler_states`), materials naming them by id. A library
material went from 4.3 KB (version 2) to 0.9 KB on average (700 bytes untextured, 1.5 KB
textured, most of that its image and COLLADA sampler states).

Version 4: what a library repeats over thousands of materials although it has a handful
of distinct ones is listed once too. A texture's image and its COLLADA sampler states (in
`values[channel]`, and in a sampler's own part where it has them: a hand-written
technique's, one stored whole) are content ids: `image` into `images` (null stays null),
`collada_states` into `sampler_states`, the table of the target-spelled states already:
one table of sampler state sets whatever their spelling, which the field naming one says
(`collada_states` or `states`). A target whose own parts are all empty leaves out
`passes` (a reader takes one empty own part per program pass, `{}`); one non-empty part
keeps them all. A sampler a texture channel feeds writes no target states either: they
follow from the channel's COLLADA states, so `sampler_spellings` lists each state set's
spelling once per target ("<COLLADA states id>/<target>": the spelling's id), which is
what leaves most targets' own parts empty. `referenced` lists the ids a written material
names per table, so that a subset of the materials goes with its subset of the tables
(`fxc.compile.compile_each`). bench/library.py's 2000-material seed-1 library went from
917 to 710 bytes a material on average (textured 1475 to 846, untextured 694 to 656).

`material_passes` joins them back into the full pass dicts an engine (or fxc's own
renderer) binds, every id resolved (`material_values`: the values with theirs), exactly
as version 3 gave them. The format is `schemas/fxc-manifest.schema.json`, version
`VERSION`; docs/shader-interface.md says how an engine reads it.
"""

from __future__ import annotations

import hashlib

from . import json_text

FORMAT = "fxc-manifest"
VERSION = 4

#: Per pass list (by entry name): the fields that belong to the material, not the program.
MATERIAL_FIELDS: dict[str, tuple[str, ...]] = {
    "uniforms": ("value", "value_from"),
    "samplers": ("sid", "image", "collada_states", "states"),
}


#: The fields of a channel value or a sampler's own part that name an entry of a table.
_TABLE_FIELDS: tuple[tuple[str, str], ...] = (
    ("image", "images"), ("collada_states", "sampler_states"), ("states", "sampler_states"))

_TABLE_FIELD_NAMES = frozenset(key for key, _ in _TABLE_FIELDS)

#: The manifest's tables by id (what `referenced` collects, `ProgramTable.tables` lists).
TABLES: tuple[str, ...] = ("programs", "techniques", "sampler_states", "images",
                           "sampler_spellings")


#: Render state that is a material's value, not a feature: the blend constant a
#: transparent colour sets (glBlendColor / Vulkan's dynamic blend constants).
MATERIAL_STATES: tuple[tuple[str, ...], ...] = (("blend", "constant"),
                                                ("blend", "vk", "blendConstants"))


def split_states(states: dict) -> tuple[dict, dict]:
    """(the program's part, the material's part) of a pass's render states. A blend
    constant that is null (no constant blending) stays with the program."""
    program = states
    for path in MATERIAL_STATES:
        if _leaf(states, path) not in (_ABSENT, None):
            program = _without(program, path)
    return program, material_states(states)


_ABSENT = object()


def _leaf(tree: dict, path: tuple[str, ...]):
    node = tree
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return _ABSENT
        node = node[key]
    return node


def material_states(states: dict) -> dict:
    """The material's part of a pass's render states alone (`split_states`' second)."""
    own: dict = {}
    for path in MATERIAL_STATES:
        value = _leaf(states, path)
        if value is _ABSENT or value is None:
            continue
        dest = own
        for key in path[:-1]:
            dest = dest.setdefault(key, {})
        dest[path[-1]] = value
    return own


def _without(tree: dict, path: tuple[str, ...]) -> dict:
    """A copy of `tree` without the leaf at `path` (the copies only along the path)."""
    if len(path) == 1:
        return {k: v for k, v in tree.items() if k != path[0]}
    return {**tree, path[0]: _without(tree[path[0]], path[1:])}


def merge_tree(tree: dict, extra: dict) -> dict:
    """`tree` with `extra`'s leaves put in (copies along the way, `tree` is not changed)."""
    out = dict(tree)
    for key, value in extra.items():
        out[key] = merge_tree(out.get(key, {}), value) if isinstance(value, dict) else value
    return out


def _split_entry(e: dict, fields: tuple[str, ...]) -> tuple[dict, dict]:
    program = {k: v for k, v in e.items() if k not in fields}
    own = {k: e[k] for k in fields if k in e}
    source = e.get("source")
    if isinstance(source, dict) and "channel" in source:
        # a profile_COMMON channel's newparam (its sid and semantic) is the material's:
        # exporters name one per material, and the program must not depend on it
        program["source"] = {"channel": source["channel"], "param": None}
        param = {k: v for k, v in source.items() if k != "channel" and v is not None}
        if param:
            own["source"] = param
        if "semantic" in program:
            own["semantic"] = program.pop("semantic")
    return program, own


def derived_uniform(entry: dict, values: dict) -> dict | None:
    """What a uniform fed by a profile_COMMON channel takes from the material's values:
    the value (the uniform's `default` where the material does not set the channel), and
    the newparam and semantic it came from."""
    source = entry.get("source")
    if not isinstance(source, dict) or "channel" not in source:
        return None
    v = values.get(source["channel"])
    if not isinstance(v, dict) or "value" not in v:  # a channel the material lacks
        return {"value": list(entry["default"])} if "default" in entry else None
    value = v["value"]
    out: dict = {"value": list(value) if isinstance(value, list) else [value]}
    if v.get("param") is not None:
        out["source"] = {"param": v["param"]}
    if v.get("semantic") is not None:
        out["semantic"] = v["semantic"]
    return out


def derived_sampler(entry: dict, values: dict) -> dict | None:
    """What a sampler feeding a profile_COMMON channel (its first) takes from the
    material's values: the COLLADA sampler's sid, its image and its states."""
    channels = entry.get("channels")
    v = values.get(channels[0]) if isinstance(channels, list) and channels else None
    if not isinstance(v, dict) or "sampler_sid" not in v:
        return None
    return {"sid": v["sampler_sid"], "image": v.get("image"),
            "collada_states": v.get("collada_states")}


#: Per pass list that takes a material part from the values: how (`derived`).
_DERIVED = {"uniforms": derived_uniform, "samplers": derived_sampler}


def derived(kind: str, entry: dict, values: dict | None) -> dict | None:
    """The material part a program's uniform or sampler (`kind`: the pass list it is in)
    takes from the material's profile_COMMON `values` (None when it takes none): version
    3's one copy of them. `values` are whole, their ids resolved (`material_values`), as
    the compiler has them."""
    how = _DERIVED.get(kind)
    return None if values is None or how is None else how(entry, values)


def _less_derived(mine: dict, from_values: dict | None) -> dict | None:
    """`mine` without what `from_values` restores; None when nothing need be stored."""
    if from_values is None:
        return mine or None
    if any(k not in mine or mine[k] != v for k, v in from_values.items()):
        return {**mine, "derived": False}  # not what the values say: stored whole
    rest = {k: v for k, v in mine.items() if k not in from_values}
    return rest or None


def _split_list(kind: str, entries: list[dict], fields: tuple[str, ...],
                values: dict | None) -> tuple[list[dict], dict]:
    names = [e.get("name") for e in entries]
    if None in names or len(set(names)) != len(names):  # not addressable by name: keep whole
        return entries, {}
    program, own = [], {}
    for e in entries:
        prog, mine = _split_entry(e, fields)
        program.append(prog)
        mine = _less_derived(mine, derived(kind, prog, values))
        if mine:
            own[e["name"]] = mine
    return program, own


def split_pass(full: dict, values: dict | None = None) -> tuple[dict, dict]:
    """(the program's part, the material's part) of one full pass dict; with the
    material's profile_COMMON `values`, the material part leaves out what they hold."""
    program: dict = {}
    own: dict = {}
    for key, value in full.items():
        if key == "states" and isinstance(value, dict):
            program[key], mine = split_states(value)
            if mine:
                own[key] = mine
            continue
        fields = MATERIAL_FIELDS.get(key)
        if fields is None or not isinstance(value, list):
            program[key] = value
            continue
        program[key], mine = _split_list(key, value, fields, values)
        if mine:
            own[key] = mine
    return program, own


def _joined_entry(kind: str, e: dict, mine: dict | None, values: dict | None) -> dict:
    if mine is not None and mine.get("derived") is False:
        return merge_tree(e, {k: v for k, v in mine.items() if k != "derived"})
    from_values = derived(kind, e, values)
    if from_values is not None:
        e = merge_tree(e, from_values)
    return merge_tree(e, mine) if mine else e


def join_pass(program: dict, own: dict, values: dict | None = None) -> dict:
    """The full pass dict again: `join_pass(*split_pass(p, v), v) == p`."""
    full = dict(program)
    for key in ("uniforms", "samplers"):
        if isinstance(program.get(key), list) and (key in own or values):
            mine = own.get(key, {})
            full[key] = [_joined_entry(key, e, mine.get(e.get("name")), values)
                         for e in program[key]]
    if "states" in own:
        full["states"] = merge_tree(program["states"], own["states"])
    return full


#: Sorted keys, compact separators, UTF-8 as is: the text an id hashes, which is also
#: exactly how the manifest spells the entry (`fxc.manifest_stream` writes it so).
canonical_json = json_text.canonical


def _text_id(text: str) -> str:
    """A table entry's id: the first 16 hex digits of its canonical JSON's SHA-256."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def _listed(value: dict | str | None, ids: dict[str, str], table: dict[str, dict],
            texts: dict[tuple[str, str], str] | None = None, name: str = "") -> str | None:
    """The content id of a flat dict, listed once in `table`; an id (or None) as it is.
    `ids` maps the dict's repr, far cheaper than its canonical JSON, to the id found;
    `texts` keeps that JSON under (`name`, id), the entry as the manifest spells it."""
    if not isinstance(value, dict):
        return value
    quick = repr(sorted(value.items()))
    found = ids.get(quick)
    if found is None:
        text = canonical_json(value)
        found = ids[quick] = _text_id(text)
        if table.setdefault(found, value) is value and texts is not None:
            texts[name, found] = text
    return found


class ProgramTable:
    """The programs met so far; splits each material as it comes (`add`).

    A compile adds its materials one at a time, so only the small material parts and one
    copy of each program stay in memory, never every material's full passes. The id is
    the canonical JSON's hash; `repr` of the same dicts built by the same code is a far
    cheaper key to find an id already computed.
    """

    def __init__(self) -> None:
        self.programs: dict[str, dict] = {}
        self.techniques: dict[str, dict] = {}
        self.states: dict[str, dict] = {}  # the manifest's sampler_states
        self.images: dict[str, dict] = {}
        # "<COLLADA states id>/<target>" -> that target's spelling of them (a states id)
        self.spellings: dict[str, str] = {}
        self._ids: dict[str, str] = {}
        # (table, id) -> the entry's canonical JSON, found for its id: the manifest's
        # text of it (`fxc.manifest_stream.EncodedTables`), not encoded a second time
        self.texts: dict[tuple[str, str], str] = {}
        self._technique_ids: dict[str, str] = {}
        self._chosen: dict[tuple, str] = {}  # `chosen`'s
        self._state_ids: dict[str, str] = {}
        self._image_ids: dict[str, str] = {}

    def program(self, target: str, passes: list[dict], seen: bool = True) -> str:
        """The id of a program (its passes' program parts), listed once in `programs`.
        `seen` False: the caller asks once per program it makes (a generated variant,
        `fxc.compile`), so the cheaper key that finds an id found before (`repr` of the
        passes, most of the cost of hashing them) is not made."""
        if seen:
            return self._id(target, passes)
        return self._program_id({"target": target, "passes": passes})

    def sampler_states(self, states: dict | str) -> str:
        """The id of a sampler's states, in a target's spelling or COLLADA's, listed once
        in `sampler_states` (a library repeats a handful over thousands of materials)."""
        return _listed(states, self._state_ids, self.states, self.texts, "sampler_states")

    def image(self, image: dict | str | None) -> str | None:
        """The id of a sampler's image (id, uri, path, exists...), listed once in `images`."""
        return _listed(image, self._image_ids, self.images, self.texts, "images")

    def _named(self, e: dict) -> dict:
        """A channel value or a sampler's own part with its image and states named by id."""
        if not e.keys() & _TABLE_FIELD_NAMES:  # most values (colours, floats): at C speed
            return e
        if not any(isinstance(e.get(k), dict) for k, _ in _TABLE_FIELDS):
            return e
        out = dict(e)
        for key, table in _TABLE_FIELDS:
            if isinstance(out.get(key), dict):
                out[key] = (self.image if table == "images" else self.sampler_states)(out[key])
        return out

    def values(self, values: dict | None) -> dict | None:
        """A material's profile_COMMON values as written: each texture's image and COLLADA
        sampler states named by id (`material_values` reads them back)."""
        if not values:
            return values
        return {name: self._named(v) if isinstance(v, dict) else v
                for name, v in values.items()}

    def own_pass(self, own: dict) -> dict:
        """A material's part of a pass with its samplers' images and states named by id."""
        samplers = own.get("samplers")
        if not samplers:
            return own
        named = {name: self._named(e) if isinstance(e, dict) else e
                 for name, e in samplers.items()}
        return {**own, "samplers": named}

    def target(self, rest: dict, program: str | None, owns: list[dict],
               tname: str | None = None, values: dict | None = None) -> dict:
        """A material target entry as written: `rest` (its technique) and the program id;
        its own pass parts only where one of them is not empty (a reader takes `{}` for
        each program pass where `passes` is left out). With the target's name and the
        material's profile_COMMON `values`, a channel-fed sampler's states in the
        target's spelling are left out too (`_spelled`)."""
        if program is not None and tname is not None and values:
            passes = self.programs[program]["passes"]
            owns = [self._spelled(tname, p, o, values) for p, o in zip(passes, owns)]
        owns = [self.own_pass(o) for o in owns]
        if any(owns):
            return {**rest, "program": program, "passes": owns}
        return {**rest, "program": program}

    def _spelled(self, tname: str, program_pass: dict, own: dict, values: dict) -> dict:
        """`own` less the target-spelled states of each sampler a texture channel feeds:
        they follow from the channel's COLLADA states, so they are listed once per state
        set and target in `sampler_spellings` ("<COLLADA states id>/<target>": the
        spelling's id), not per material. Where the table already says otherwise, the
        sampler keeps its own (it never does: the mapping is fxc's, per target)."""
        samplers = own.get("samplers")
        if not samplers:
            return own
        kept = dict(samplers)
        for e, v in _channel_samplers(program_pass, values):
            mine = kept.get(e.get("name"))
            if not isinstance(mine, dict) or mine.get("derived") is False or \
                    not isinstance(mine.get("states"), (dict, str)):
                continue
            key = f"{self.sampler_states(v['collada_states'])}/{tname}"
            sid = self.sampler_states(mine["states"])
            if self.spellings.setdefault(key, sid) != sid:
                continue
            rest = {k: x for k, x in mine.items() if k != "states"}
            if rest:
                kept[e["name"]] = rest
            else:
                del kept[e["name"]]
        out = {k: x for k, x in own.items() if k != "samplers"}
        if kept:
            out["samplers"] = kept
        return out

    def referenced(self, material: dict, into: dict[str, set[str]] | None = None
                   ) -> dict[str, set[str]]:
        """`referenced` of a material this table wrote, its spellings included."""
        return referenced(material, into, {"programs": self.programs,
                                           "sampler_spellings": self.spellings})

    def technique(self, technique: dict | str | None) -> str | None:
        """The id of a target's technique choice, listed once in `techniques`."""
        return _listed(technique, self._technique_ids, self.techniques, self.texts,
                       "techniques")

    def chosen(self, profile: str | None, technique: str | None, reason: str | None) -> str:
        """`technique({"profile": ..., "technique": ..., "reason": ...})`, found by the
        three texts: a generated material asks it for every target (its dict and that
        dict's repr made each time were most of the cost)."""
        key = (profile, technique, reason)
        found = self._chosen.get(key)
        if found is None:
            found = self._chosen[key] = self.technique(
                {"profile": profile, "technique": technique, "reason": reason})
        return found

    def _id(self, target: str, passes: list[dict]) -> str:
        quick = repr((target, passes))
        pid = self._ids.get(quick)
        if pid is None:
            pid = self._ids[quick] = self._program_id({"target": target, "passes": passes})
        return pid

    def _program_id(self, entry: dict) -> str:
        """A content hash (of the canonical JSON of {"target", "passes"}): the same program
        gets the same id in every run and every build."""
        text = canonical_json(entry)
        pid = _text_id(text)
        if self.programs.setdefault(pid, entry) is entry:
            self.texts["programs", pid] = text
        return pid

    def add(self, material: dict) -> dict:
        """The material entry as written: per target its program id and own values."""
        targets = {}
        for tname, entry in material.get("targets", {}).items():
            rest = {k: v for k, v in entry.items() if k != "passes"}
            if "technique" in rest:
                rest["technique"] = self.technique(rest["technique"])
            parts = [split_pass(p, material.get("values")) for p in entry.get("passes", [])]
            if not parts:  # nothing compiled (errors): no program to name
                targets[tname] = self.target(rest, None, [])
                continue
            pid = self.program(tname, [p for p, _ in parts])
            targets[tname] = self.target(rest, pid, [o for _, o in parts], tname,
                                         material.get("values"))
        out = {**material, "targets": targets}
        if material.get("values"):
            out["values"] = self.values(material["values"])
        return out

    def tables(self, only: dict[str, set[str]] | None = None) -> dict[str, dict]:
        """The manifest's tables by id, sorted; with `only` (`referenced`'s sets), just
        the ids in them (a document's own subset, `fxc.compile.compile_each`)."""
        out = {}
        for name, table in (("programs", self.programs), ("sampler_states", self.states),
                            ("techniques", self.techniques), ("images", self.images),
                            ("sampler_spellings", self.spellings)):
            keys = sorted(table if only is None else only.get(name, ()))
            out[name] = {k: table[k] for k in keys}
        return out

    def manifest(self, head: dict, documents: list[dict],
                 only: dict[str, set[str]] | None = None) -> dict:
        """The whole manifest: `head` (fxc, targets), the tables, the documents."""
        return {**head, "format": FORMAT, "version": VERSION, **self.tables(only),
                "documents": documents}


def _channel_samplers(program_pass: dict, values: dict):
    """(program sampler, channel value) for each sampler of a pass that a texture channel
    feeds, whose value carries the COLLADA sampler (sid and states): the samplers whose
    material part the values give (`derived_sampler`), target-spelled states included."""
    for e in program_pass.get("samplers") or ():
        chans = e.get("channels") if isinstance(e, dict) else None
        if isinstance(chans, list) and chans:
            v = values.get(chans[0])
            if isinstance(v, dict) and "sampler_sid" in v and v.get("collada_states"):
                yield e, v


def referenced(material: dict, into: dict[str, set[str]] | None = None,
               tables: dict | None = None) -> dict[str, set[str]]:
    """The ids a written material entry names, per table (`TABLES`), added to `into`;
    with the `programs` and `sampler_spellings` they are in (`tables`), its spellings."""
    found = into if into is not None else {name: set() for name in TABLES}
    if tables is not None and tables.get("sampler_spellings"):
        _referenced_spellings(material, found, tables)
    for v in (material.get("values") or {}).values():
        if isinstance(v, dict):
            _referenced_fields(v, found)
    for t in (material.get("targets") or {}).values():
        if t.get("program") is not None:
            found["programs"].add(t["program"])
        if isinstance(t.get("technique"), str):
            found["techniques"].add(t["technique"])
        for own in t.get("passes") or ():
            for e in (own.get("samplers") or {}).values():
                _referenced_fields(e, found)
    return found


def _referenced_spellings(material: dict, found: dict[str, set[str]], tables: dict) -> None:
    values = material.get("values") or {}
    for tname, t in (material.get("targets") or {}).items():
        if t.get("program") is None:
            continue
        owns = t.get("passes")
        for k, p in enumerate(tables["programs"][t["program"]]["passes"]):
            own = owns[k] if owns is not None else {}
            for _name, key in _spelling_keys(p, own, values, tname):
                sid = tables["sampler_spellings"].get(key)
                if sid is not None:
                    found["sampler_spellings"].add(key)
                    found["sampler_states"].add(sid)


def _spelling_keys(program_pass: dict, own: dict, values: dict, tname: str):
    """(sampler name, `sampler_spellings` key) of each sampler of a written pass whose
    target-spelled states were left out (`ProgramTable._spelled`)."""
    samplers = own.get("samplers") or {}
    for e, v in _channel_samplers(program_pass, values):
        mine = samplers.get(e.get("name")) or {}
        if "states" not in mine and mine.get("derived") is not False and \
                isinstance(v["collada_states"], str):
            yield e["name"], f"{v['collada_states']}/{tname}"


def _referenced_fields(e: dict, found: dict[str, set[str]]) -> None:
    if not e.keys() & _TABLE_FIELD_NAMES:
        return
    for key, table in _TABLE_FIELDS:
        if isinstance(e.get(key), str):
            found[table].add(e[key])


def program_files(programs: dict) -> set[str]:
    """Every shader file `programs` (a manifest's, or part of one) names, relative to the
    manifest's folder: the stage files, the only place compact manifests keep them."""
    found: set[str] = set()
    for program in programs.values():
        for p in program.get("passes", ()):
            for stage in (p.get("stages") or {}).values():
                if isinstance(stage, dict):
                    found.update(v for k, v in stage.items() if k in ("source", "spirv")
                                 and isinstance(v, str))
    return found


def compact(full: dict) -> dict:
    """The written manifest from one whose material targets carry full `passes`."""
    table = ProgramTable()
    documents = [{**doc, "materials": [table.add(m) for m in doc["materials"]]}
                 for doc in full["documents"]]
    return table.manifest({k: v for k, v in full.items() if k != "documents"}, documents)


def material_passes(manifest: dict, material: dict, target: str) -> list[dict]:
    """The full passes a material draws with on `target` ([] when it has none there)."""
    entry = (material.get("targets") or {}).get(target)
    if not entry or entry.get("program") is None:
        return []
    program = manifest["programs"][entry["program"]]
    values = material_values(manifest, material)
    owns = entry.get("passes")
    if owns is None:  # every own part empty: left out
        owns = [{}] * len(program["passes"])
    written = material.get("values") or {}
    return [join_pass(p, _own_in(_respelled(o, p, written, manifest, target), manifest),
                      values)
            for p, o in zip(program["passes"], owns)]


def _respelled(own: dict, program_pass: dict, values: dict, manifest: dict,
               target: str) -> dict:
    """`own` with the target-spelled sampler states `ProgramTable._spelled` left out put
    back, as ids (`_own_in` resolves them), from `sampler_spellings`."""
    spellings = manifest.get("sampler_spellings")
    if not spellings:
        return own
    samplers = None
    for name, key in _spelling_keys(program_pass, own, values, target):
        if key in spellings:
            if samplers is None:
                samplers = dict(own.get("samplers") or {})
            samplers[name] = {**samplers.get(name, {}), "states": spellings[key]}
    return own if samplers is None else {**own, "samplers": samplers}


def material_values(manifest: dict, material: dict) -> dict | None:
    """A material's profile_COMMON `values` with each texture's `image` and
    `collada_states` ids replaced by their entries (None when it has no values)."""
    values = material.get("values")
    if not values:
        return values
    return {name: _resolved(v, manifest) if isinstance(v, dict) else v
            for name, v in values.items()}


def _resolved(e: dict, manifest: dict) -> dict:
    """A channel value or a sampler's own part with its ids replaced by (copies of) the
    entries they name in the manifest's tables."""
    out = e
    for key, table in _TABLE_FIELDS:
        ref = e.get(key)
        if isinstance(ref, str):
            if out is e:
                out = dict(e)
            out[key] = dict(manifest[table][ref])
    return out


def _own_in(own: dict, manifest: dict) -> dict:
    """A material's pass part with its samplers' ids replaced by what they name."""
    samplers = own.get("samplers")
    if not samplers:
        return own
    return {**own, "samplers": {name: _resolved(e, manifest) if isinstance(e, dict) else e
                                for name, e in samplers.items()}}


def expand(manifest: dict) -> dict:
    """The manifest with every material target's full passes and values (every id
    resolved), and none of the tables.

    The view for reading one material at a time (a tool, a test, a person): `compact`
    of it gives the written manifest back.
    """
    documents = []
    for doc in manifest["documents"]:
        materials = []
        for mat in doc["materials"]:
            targets = {}
            for tname, entry in (mat.get("targets") or {}).items():
                rest = {k: v for k, v in entry.items() if k not in ("program", "passes")}
                if isinstance(rest.get("technique"), str):
                    rest["technique"] = manifest["techniques"][rest["technique"]]
                targets[tname] = {**rest, "passes": material_passes(manifest, mat, tname)}
            full = {**mat, "targets": targets}
            if mat.get("values"):
                full["values"] = material_values(manifest, mat)
            materials.append(full)
        documents.append({**doc, "materials": materials})
    head = {k: v for k, v in manifest.items()
            if k not in (*TABLES, "documents", "format", "version")}
    return {**head, "documents": documents}
