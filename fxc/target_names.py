"""The names of fxc's output targets, one profile each under `profiles/` (`fxc.targets`).

A module of its own so that what only needs the names (the `fxc` command's glslang
warm-up, which validates `--target` before anything else is imported) does not load the
profiles, their TOML parser and the Target classes with them.
"""

TARGET_NAMES: tuple[str, ...] = ("glsl", "gles2", "vulkan")
