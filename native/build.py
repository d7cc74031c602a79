"""Build fxc's in-process glslang, `fxc/_glslang<EXT_SUFFIX>`, from native/glslang_ext.cpp.

One definition of how it is compiled, for the two places that build it: `make setup`
(into the package sources, where the editable install imports it) and the wheel's build
hook (`hatch_build.py`: `pip install .` or `pip wheel .` put it in the wheel, so an
installed fxc compiles in process too instead of running glslangValidator per stage).

It links Debian 12's static glslang 12 and SPIRV-Tools (glslang-dev, spirv-tools) with
g++ (`CXX`), against the headers of the Python that runs this file. The module exports
`PyInit__glslang` only (-fvisibility=hidden, --exclude-libs): its copies of glslang and
SPIRV-Tools never clash with another library's, such as a Vulkan layer's.

Run: `python3 native/build.py OUT` (OUT: the .so to write, atomically; the default is
the package's own, `fxc/_glslang<EXT_SUFFIX>`). Exits 1 with what is missing.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "glslang_ext.cpp"
LIBRARIES = ("glslang", "MachineIndependent", "GenericCodeGen", "OSDependent", "OGLCompiler",
             "SPIRV", "SPIRV-Tools-opt", "SPIRV-Tools", "glslang-default-resource-limits")
#: what to install where something is missing (scripts/setup-system.sh installs them all)
PACKAGES = "glslang-dev spirv-tools g++ python3-dev"


class NativeBuildError(RuntimeError):
    """The extension cannot be built here; the message says what is missing."""


def module_name() -> str:
    """The extension's file name for this interpreter (`_glslang.cpython-311-...so`)."""
    return "_glslang" + sysconfig.get_config_var("EXT_SUFFIX")


def command(out: Path) -> list[str]:
    """The compiler's command line writing the module to `out`."""
    include = sysconfig.get_paths()["include"]
    if not (Path(include) / "Python.h").is_file():
        raise NativeBuildError(f"no Python.h in {include}; install python3-dev for "
                               f"{sys.executable}")
    cxx = shlex.split(os.environ.get("CXX") or "g++")
    if shutil.which(cxx[0]) is None:
        raise NativeBuildError(f"no C++ compiler {cxx[0]!r}; install g++ (or set CXX)")
    return [*cxx, "-std=c++17", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall",
            "-Wextra", f"-I{include}", str(SOURCE), "-o", str(out),
            "-Wl,--start-group", *(f"-l{lib}" for lib in LIBRARIES), "-Wl,--end-group",
            "-Wl,--exclude-libs,ALL", "-lpthread"]


def build(out: Path) -> Path:
    """Compile and link the module into `out` (through `out`.tmp, then a rename: a
    killed build leaves no half module for Python to import); returns `out`."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    try:
        proc = subprocess.run(command(tmp), capture_output=True, text=True)
    except OSError as exc:  # found on PATH but cannot run (permissions, a broken link)
        raise NativeBuildError(f"the C++ compiler does not run: {exc}") from None
    if proc.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise NativeBuildError(f"{proc.stderr.strip()[-2000:]}\n(the in-process glslang "
                               f"needs {PACKAGES}: scripts/setup-system.sh installs them)")
    os.replace(tmp, out)
    return out


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else HERE.parent / "fxc" / module_name()
    try:
        build(out)
    except NativeBuildError as exc:
        print(f"native/build.py: {exc}", file=sys.stderr)
        return 1
    print(f"setup: built {out} (in-process glslang)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
