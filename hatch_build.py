"""The wheel's build hook: fxc's in-process glslang built into every wheel that can have it.

Without it a `pip install .` (a CI job, an asset pipeline's own venv) got a fxc that ran
a glslangValidator process per stage, 12-137 ms each against a millisecond in process,
and said so only in an info diagnostic. The hook compiles `fxc/_glslang<EXT_SUFFIX>` with
native/build.py (what `make setup` runs too) for the interpreter building the wheel and
tags the wheel for it (cp311-cp311-linux_x86_64: it is no longer pure Python).

Where the extension cannot be built (no g++, glslang-dev, spirv-tools or python3-dev) the
wheel is built without it and the hook says so and what to install: the installed fxc
then falls back to the CLIs, as it says itself (info FXC106). `FXC_NATIVE=required` makes
that a failed build instead (what a pipeline that needs the speed wants), `FXC_NATIVE=off`
skips the extension. The editable install (`make setup`) is left alone: the Makefile
builds the module beside the sources, where that install imports it.
"""

from __future__ import annotations

import importlib.util
import os
import tempfile
from pathlib import Path

from hatchling.builders.hooks.plugin.interface import BuildHookInterface

ROOT = Path(__file__).resolve().parent


def _native_build():
    """native/build.py as a module (it is a script of the checkout, not part of fxc)."""
    spec = importlib.util.spec_from_file_location("fxc_native_build", ROOT / "native" / "build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class NativeGlslangHook(BuildHookInterface):
    PLUGIN_NAME = "custom"

    def initialize(self, version: str, build_data: dict) -> None:
        if self.target_name != "wheel" or version == "editable":
            return
        mode = os.environ.get("FXC_NATIVE", "auto").lower()
        if mode == "off":
            self.app.display_info("fxc: FXC_NATIVE=off, wheel built without the in-process "
                                  "glslang")
            return
        native = _native_build()
        self._tmp = tempfile.TemporaryDirectory(prefix="fxc-native-")
        out = Path(self._tmp.name) / native.module_name()
        try:
            native.build(out)
        except native.NativeBuildError as exc:
            if mode == "required":
                raise RuntimeError(f"fxc: FXC_NATIVE=required and the in-process glslang "
                                   f"cannot be built: {exc}") from None
            self.app.display_warning(
                f"fxc: wheel built WITHOUT the in-process glslang (fxc will run "
                f"glslangValidator/spirv-val per stage, much slower): {exc}")
            return
        build_data["force_include"][str(out)] = f"fxc/{out.name}"
        build_data["pure_python"] = False
        build_data["infer_tag"] = True
        self.app.display_info(f"fxc: in-process glslang built into the wheel ({out.name})")

    def finalize(self, version: str, build_data: dict, artifact_path: str) -> None:
        tmp = getattr(self, "_tmp", None)
        if tmp is not None:
            tmp.cleanup()
