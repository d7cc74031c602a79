"""The data tables of the programmable path, loaded once per process.

`profiles/states.toml` (render states), `profiles/glsl_compat.toml` (built-ins and fxc's
interface pieces for rewritten shaders) and `profiles/semantics.toml` (semantics fxc's
engine interface knows) are data, shipped with the package like the target profiles:
target and state differences live there, not in if-chains.
"""

from __future__ import annotations

from functools import cache

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from ..resources import data_dir


@cache
def table(name: str) -> dict:
    """`profiles/<name>.toml` as a dict (read once)."""
    with (data_dir("profiles") / f"{name}.toml").open("rb") as f:
        return tomllib.load(f)


def states() -> dict:
    return table("states")


def compat() -> dict:
    return table("glsl_compat")


def semantics() -> dict:
    return table("semantics")


def semantic_key(word: str) -> str:
    """How semantics are compared: upper case, '_' removed (WorldViewProjection, WORLD_VIEW)."""
    return word.upper().replace("_", "")


def scene_value(semantic: str | None) -> str | None:
    """The engine value (`{"scene": ...}`) a uniform semantic names, or None."""
    if not semantic:
        return None
    table_ = {semantic_key(k): v for k, v in semantics()["uniform"].items()}
    return table_.get(semantic_key(semantic))
