"""Hand-written shaders: profile_GLSL and profile_GLES2 techniques compiled for each target.

Modules, one job each: `sources` (a stage's text from its COLLADA pieces, with `#line`),
`glsl_text` (comments, directives and global declarations of GLSL text), `bindings`
(the program's uniforms and attributes against the effect's bindings), `states` (render
states → GL calls and Vulkan pipeline fields, from profiles/states.toml), `crosscompile`
(the text rewritten for a target's language) and `compile` (material × target → the
manifest's passes). `fxc.compile` calls `compile_jobs` for every material whose chosen
technique for a target is profile_GLSL or profile_GLES2. docs/programmable.md has the
contract.
"""

from .compile import compile_jobs, handles

__all__ = ["compile_jobs", "handles"]
