"""fxc: a COLLADA FX effects compiler.

The Python API (`fxc.api`, re-exported here): `load`, `compile_documents`, `build_assets`,
`plan_build`, `lint_assets`, `render_preview`, `render_previews`, `find_inputs`, `asset_root`,
and the result types
`CompileResult`, `Program`, `Material`, `Diagnostic`. The submodules are imported on first
use, so `import fxc` stays cheap for the CLI.
"""

from __future__ import annotations

from . import dataclass_code

dataclass_code.install()  # before any fxc module makes its dataclasses

__version__ = "0.1.0"

_API = ("load", "compile_documents", "build_assets", "plan_build", "lint_assets",
        "render_preview", "render_previews", "find_inputs", "asset_root", "CompileResult",
        "Program", "Material", "TARGETS")

__all__ = [*_API, "Diagnostic", "__version__"]


def __getattr__(name: str):
    if name in _API:
        from . import api

        return getattr(api, name)
    if name == "Diagnostic":
        from .model import Diagnostic

        return Diagnostic
    raise AttributeError(f"module 'fxc' has no attribute {name!r}")
