#!/usr/bin/env bash
# Install the Debian 12 packages fxc needs, and only those that are missing.
#
#   glslang-tools, spirv-tools       glslangValidator, spirv-val (and, in spirv-tools,
#                                    SPIRV-Tools' headers and static libraries; the tests
#                                    hold fxc's SPIR-V reader to its spirv-dis)
#   glslang-dev, g++, python3-dev    to build fxc's in-process glslang (fxc/_glslang*.so)
#   mesa-vulkan-drivers, libvulkan1  lavapipe (software Vulkan) and the Vulkan loader
#   vulkan-validationlayers          VK_LAYER_KHRONOS_validation for render tests
#   libosmesa6                       OSMesa off-screen GL (PyOpenGL, PYOPENGL_PLATFORM=osmesa)
#   libegl1, libegl-mesa0, libgbm1   EGL (glvnd loader + Mesa vendor) for surfaceless contexts
#   libgl1, libopengl0, libglx-mesa0 glvnd libGL/libOpenGL and Mesa's GLX vendor (moderngl)
#   libgles2                         glvnd libGLESv2 for the GLES2 backend
#   libgl1-mesa-dri                  the llvmpipe driver itself (swrast_dri.so, kms_swrast)
#   python3-venv                     `python3 -m venv` for Debian's own python3
#   make                             to run the Makefile on a bare system
#
# A second run does no apt work: every package is checked with dpkg-query first.
# As root it runs apt-get directly; otherwise through sudo when that exists; otherwise it
# prints the exact command to run and fails. FXC_SKIP_SYSTEM_PACKAGES=1 skips it all (for
# systems that are not Debian and provide the same libraries some other way).
set -euo pipefail

PACKAGES=(
    glslang-tools
    spirv-tools
    glslang-dev
    g++
    python3-dev
    mesa-vulkan-drivers
    libvulkan1
    vulkan-validationlayers
    libosmesa6
    libegl1
    libegl-mesa0
    libgbm1
    libgl1
    libopengl0
    libglx-mesa0
    libgles2
    libgl1-mesa-dri
    python3-venv
    make
)

if [[ "${1:-}" == "--list" ]]; then
    printf '%s\n' "${PACKAGES[@]}"
    exit 0
fi

if [[ "${FXC_SKIP_SYSTEM_PACKAGES:-0}" == "1" ]]; then
    echo "setup-system: FXC_SKIP_SYSTEM_PACKAGES=1, not checking system packages"
    exit 0
fi

if ! command -v dpkg-query >/dev/null 2>&1; then
    echo "setup-system: dpkg-query not found: this script expects Debian 12." >&2
    echo "Install the equivalents of: ${PACKAGES[*]}" >&2
    echo "then rerun with FXC_SKIP_SYSTEM_PACKAGES=1." >&2
    exit 1
fi

missing=()
for pkg in "${PACKAGES[@]}"; do
    status="$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)"
    if [[ "$status" != "install ok installed" ]]; then
        missing+=("$pkg")
    fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
    echo "setup-system: all ${#PACKAGES[@]} system packages present"
    exit 0
fi

echo "setup-system: missing: ${missing[*]}"

apt_env=(env DEBIAN_FRONTEND=noninteractive)
install_cmd=(apt-get install -y --no-install-recommends "${missing[@]}")

if [[ "$(id -u)" -eq 0 ]]; then
    sudo=()
elif command -v sudo >/dev/null 2>&1; then
    sudo=(sudo)
else
    echo "setup-system: not root and no sudo. As root, run:" >&2
    echo "  apt-get update && DEBIAN_FRONTEND=noninteractive ${install_cmd[*]}" >&2
    exit 1
fi

"${sudo[@]}" "${apt_env[@]}" apt-get update
"${sudo[@]}" "${apt_env[@]}" "${install_cmd[@]}"

# Check that apt really delivered everything (a typo'd or unavailable name would not
# always fail the install above loudly enough).
for pkg in "${missing[@]}"; do
    status="$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)"
    if [[ "$status" != "install ok installed" ]]; then
        echo "setup-system: $pkg is still not installed" >&2
        exit 1
    fi
done
echo "setup-system: installed ${missing[*]}"
