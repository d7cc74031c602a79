"""A SPIR-V module's interface read from its words: resources with set and binding,
inputs and outputs with locations.

Why not from `spirv-dis`: what the interface needs is four instructions (OpName,
OpDecorate, OpTypePointer, OpVariable), and the binary form states them in a few words
each. Disassembling a module to text and parsing the text back cost about 1 ms a stage
(SPIRV-Tools' disassembler, then a regular expression per line), more than compiling
it; walking the instruction heads costs a tenth of that, needs no tool in the CLI
fallback, and reads the same bytes the disassembler does (tests/test_spirv_words.py
holds it to spirv-dis's own output on every shader the snapshots have).

The layout (SPIR-V 1.x, section 2.3 and 3 of the specification): five header words, the
first the magic number, which also tells the byte order; then instructions, each a word
of (word count << 16 | opcode) followed by its operands.
"""

from __future__ import annotations

import struct

MAGIC = 0x07230203

_OP_NAME, _OP_TYPE_POINTER, _OP_VARIABLE, _OP_DECORATE = 5, 32, 59, 71
#: the decorations the interface reads, by their numbers in the specification
_DECORATIONS = {30: "Location", 32: "Index", 33: "Binding", 34: "DescriptorSet"}
#: storage classes by number, spelled as spirv-dis spells them
_STORAGE = {0: "UniformConstant", 1: "Input", 2: "Uniform", 3: "Output", 4: "Workgroup",
            5: "CrossWorkgroup", 6: "Private", 7: "Function", 8: "Generic",
            9: "PushConstant", 10: "AtomicCounter", 11: "Image", 12: "StorageBuffer"}
_RESOURCES = ("Uniform", "UniformConstant", "StorageBuffer", "PushConstant")

Variable = tuple[str, int, int | None]  # name, location, index


def words(blob: bytes) -> tuple[int, ...]:
    """The module's words in the host's integers; ValueError if it is not SPIR-V."""
    if len(blob) % 4 or len(blob) < 20:
        raise ValueError("a SPIR-V module is a whole number of words, five of them a header")
    for order in ("<", ">"):
        out = struct.unpack(f"{order}{len(blob) // 4}I", blob)
        if out[0] == MAGIC:
            return out
    raise ValueError("not a SPIR-V module (its first word is not the magic number)")


def _string(ws: tuple[int, ...], start: int, end: int) -> str:
    """A literal string: UTF-8 bytes packed little end first, ended by a NUL."""
    raw = struct.pack(f"<{end - start}I", *ws[start:end])
    return raw.split(b"\0", 1)[0].decode("utf-8", "replace")


def parse(blob: bytes) -> dict:
    """Names, decorations, pointer types and variables, by result id: what `interface`
    reads. ValueError for a module cut short."""
    ws = words(blob)
    names: dict[int, str] = {}
    deco: dict[int, dict[str, int]] = {}
    pointers: dict[int, int] = {}
    variables: list[tuple[int, int, str]] = []
    i, n = 5, len(ws)
    while i < n:
        count, op = ws[i] >> 16, ws[i] & 0xFFFF
        if count == 0 or i + count > n:
            raise ValueError(f"SPIR-V instruction at word {i} runs past the module's end")
        if op == _OP_NAME and count >= 3:
            names[ws[i + 1]] = _string(ws, i + 2, i + count)
        elif op == _OP_DECORATE and count >= 4 and ws[i + 2] in _DECORATIONS:
            deco.setdefault(ws[i + 1], {})[_DECORATIONS[ws[i + 2]]] = ws[i + 3]
        elif op == _OP_TYPE_POINTER and count >= 4:
            pointers[ws[i + 1]] = ws[i + 3]
        elif op == _OP_VARIABLE and count >= 4:
            variables.append((ws[i + 2], ws[i + 1],
                              _STORAGE.get(ws[i + 3], f"StorageClass{ws[i + 3]}")))
        i += count
    return {"names": names, "deco": deco, "pointers": pointers, "variables": variables}


def interface(blob: bytes) -> tuple[dict[str, tuple[int | None, int | None]],
                                    list[Variable], list[Variable]]:
    """(set and binding by resource name, inputs, outputs) of a module. A resource without
    a name of its own (a uniform block's variable) goes by its type's name; inputs sort by
    location, outputs by location and index. ValueError if `blob` is not SPIR-V."""
    found = parse(blob)
    names, deco, pointers = found["names"], found["deco"], found["pointers"]
    resources: dict[str, tuple[int | None, int | None]] = {}
    ins: list[Variable] = []
    outs: list[Variable] = []
    for var, ptr, storage in found["variables"]:
        name = names.get(var, "")
        d = deco.get(var, {})
        if storage in _RESOURCES:
            if not name:
                name = names.get(pointers.get(ptr, -1), "")
            resources[name] = (d.get("DescriptorSet"), d.get("Binding"))
        elif storage == "Input" and "Location" in d:
            ins.append((name, d["Location"], d.get("Index")))
        elif storage == "Output" and "Location" in d:
            outs.append((name, d["Location"], d.get("Index")))
    return (resources, sorted(ins, key=lambda v: (v[1], v[0])),
            sorted(outs, key=lambda v: (v[1], v[2] or 0, v[0])))
