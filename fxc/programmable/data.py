"""The data tables of the programmable path, loaded once per process.

`profiles/states.toml` (render states), `profiles/glsl_compat.toml` (built-ins) and
`profiles/semantics.toml` (semantics fxc's engine interface knows) are data, shipped with
the package like the target profiles: target and state differences live there, not in
if-chains. The interface pieces a rewritten shader may need are the engine contract,
`fxc.interface`.
"""

from __future__ import annotations

from functools import cache

from .. import toml_data
from ..resources import data_dir


@cache
def table(name: str) -> dict:
    """`profiles/<name>.toml` as a dict (read once)."""
    return toml_data.load(data_dir("profiles") / f"{name}.toml")


def states() -> dict:
    return table("states")


def compat() -> dict:
    return table("glsl_compat")


@cache
def interface() -> dict[str, dict]:
    """fxc's interface pieces by name (fxc.interface, the engine contract), read once."""
    from ..interface import rewrite_table

    return rewrite_table()


def semantics() -> dict:
    return table("semantics")


def semantic_key(word: str) -> str:
    """How semantics are compared: upper case, '_' removed (WorldViewProjection, WORLD_VIEW)."""
    return word.upper().replace("_", "")


def scene_value(semantic: str | None) -> str | None:
    """The engine value (`{"scene": ...}`) a uniform semantic names, or None."""
    if not semantic:
        return None
    return _scene_values().get(semantic_key(semantic))


@cache
def _scene_values() -> dict:
    """The uniform semantics by their compared key, built once (asked once per uniform)."""
    return {semantic_key(k): v for k, v in semantics()["uniform"].items()}
