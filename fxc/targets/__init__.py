"""Output targets: one profile file each under `profiles/`, loaded into `Target` objects.

`load_target("gles2")` reads `profiles/gles2.toml` once per process. Targets whose
behaviour is more than data get a subclass here; the rest use `Target` itself.
"""

from __future__ import annotations

from functools import cache

from .. import toml_data
from ..resources import data_dir
from ..target_names import TARGET_NAMES
from .base import SamplerIssue, StageSpelling, Target
from .vulkan import VulkanTarget

_CLASSES: dict[str, type[Target]] = {"vulkan": VulkanTarget}

__all__ = ["TARGET_NAMES", "SamplerIssue", "StageSpelling", "Target", "load_target",
           "reserved_identifiers", "reserved_prefixes"]


@cache
def load_target(name: str) -> Target:
    """The target called `name`; KeyError if there is no profile of that name."""
    path = data_dir("profiles") / f"{name}.toml"
    if not path.is_file():
        raise KeyError(f"unknown target {name!r} (known: {', '.join(TARGET_NAMES)})")
    return _CLASSES.get(name, Target)(name=name, data=toml_data.load(path))


@cache
def reserved_identifiers() -> frozenset[str]:
    """Keywords and built-ins of every target's language: what a generated name must avoid.

    The union, so that a name is the same on every target and the manifests agree.
    """
    out: frozenset[str] = frozenset()
    for name in TARGET_NAMES:
        out |= load_target(name).reserved_words
    return out


@cache
def reserved_prefixes() -> tuple[str, ...]:
    seen: list[str] = []
    for name in TARGET_NAMES:
        for p in load_target(name).reserved_prefixes:
            if p not in seen:
                seen.append(p)
    return tuple(seen)
