"""The catalogue of diagnostic codes.

Codes are stable: tools grep for them, CI annotations link them, suppressions name them.
Never renumber; retire a code by leaving it here with "(retired)" in its summary.
Ranges: FXC00x loading, FXC01x URIs and archives, FXC02x reading, FXC03x resolution,
FXC04x profiles and techniques, FXC05x lint, FXC1xx code generation and glslang, FXC2xx preview
rendering, FXC09x fxc's own failures, FXC3xx hand-written shaders (profile_GLSL,
profile_GLES2: fxc.programmable).
"""

from __future__ import annotations

import errno
import os
import re
from collections.abc import Iterable
from dataclasses import replace

from .model import Diagnostic, Origin, Severity

CODES: dict[str, str] = {
    "FXC001": "malformed XML",
    "FXC002": "DTD, entity declaration or external entity refused",
    "FXC003": "input file missing or unreadable",
    "FXC004": "not a COLLADA document (unknown root element or namespace)",
    "FXC005": "namespace and version attribute disagree; the namespace wins",
    "FXC006": "bad .zae archive (not a zip, no manifest, unsafe or oversized member)",
    "FXC007": "path leaves the asset root; refused",
    "FXC008": "URI names an id that does not exist",
    "FXC009": "URI is not well formed; read leniently",
    "FXC010": "referenced document could not be loaded",
    "FXC011": "document is not UTF-8/UTF-16 or has an encoding error",
    "FXC012": "id used more than once in a document; the first one is used",
    "FXC013": "SID path is malformed or names no element",
    "FXC014": "absolute path not found here; the file of that name in the document's "
              "folder (or its textures/, images/) used",
    "FXC015": "document larger than a resource limit (fxc.limits: --limit); not read",
    "FXC020": "number or value text could not be parsed",
    "FXC021": "element not allowed here; ignored",
    "FXC022": "unknown profile_COMMON shading element",
    "FXC023": "profile_COMMON technique without a shading element",
    "FXC024": "include file missing or unreadable",
    "FXC025": "decimal commas (a comma-locale exporter) read as decimal points",
    "FXC026": "<param> names its newparam as text instead of ref=; the text read as ref",
    "FXC027": "pass without shaders in a technique no material uses; skipped",
    "FXC028": "shader source beyond a resource limit (include depth, count or bytes); the "
              "rest of it not expanded",
    "FXC029": "number out of range for what it counts (a negative or huge input_set...)",
    "FXC030": "param ref names no newparam in any enclosing scope",
    "FXC031": "texture= names an image id instead of a sampler param",
    "FXC032": "image not declared",
    "FXC033": "image file does not exist",
    "FXC034": "<transparent> without opaque=; A_ONE assumed",
    "FXC035": "texcoord has no bind_vertex_input; the set its name ends with used if the "
    "geometry has it, else set 0",
    "FXC036": "value coerced to the channel's type",
    "FXC037": "value type does not fit the channel",
    "FXC038": "sampler without an image",
    "FXC039": "setparam names no newparam",
    "FXC040": "material names an effect that does not exist",
    "FXC041": "profile recognised but not compiled by fxc",
    "FXC042": "technique_hint matches no technique",
    "FXC043": "effect has no technique fxc can use",
    "FXC044": "opaque mode not defined in this COLLADA version",
    "FXC045": "unknown opaque mode",
    "FXC046": "bind_vertex_input names a texcoord set the bound geometry lacks; a set it "
    "has used",
    # FXC05x: fxc lint (fxc.lint): schema validation and suppressions
    "FXC050": "document does not validate against the COLLADA XSD of its namespace",
    "FXC051": "inline suppression names no diagnostic code; ignored",
    "FXC052": "COLLADA XSD missing or not compilable; schema validation skipped",
    # FXC09x: fxc itself
    "FXC090": "internal error while processing this input (a bug in fxc: please report it)",
    "FXC091": "fxc build's worker processes could not run; the build went on in one process",
    "FXC092": "fxc build's document trees moved in OUTDIR: the asset root changed",
    "FXC093": "fxc build: another document's tree holds this document's place in OUTDIR",
    "FXC094": "fxc build kept document trees built at another asset root: the same files "
              "at the same places below this one",
    # FXC1xx: code generation (fxc.generate, fxc.blend, fxc.compile) and tools (fxc.glslang)
    "FXC100": "generated shader rejected by glslang (a bug in fxc: please report it)",
    "FXC101": "glslang warning on a generated shader",
    "FXC102": "required tool not found (glslangValidator / spirv-val); install it",
    "FXC103": "SPIR-V failed spirv-val validation",
    "FXC104": "tool failed to run (crashed, timed out or printed something unexpected)",
    "FXC105": "shader reflection disagrees with the generated interface (a bug in fxc)",
    "FXC106": "native glslang extension not built; glslangValidator/spirv-val used instead",
    "FXC107": "persistent cache folder cannot be written; results not kept",
    "FXC110": "per-channel transparency approximated: target has no dual-source blending",
    "FXC111": "sampler state not supported by the target; nearest supported state used",
    "FXC112": "sampler type used by a profile_COMMON channel bound as sampler2D",
    "FXC113": "channel not used by the shading model; value kept in the manifest only",
    "FXC114": "texcoord set beyond the target's vertex attribute limit; location moved",
    "FXC115": "material not generated as asked (no shading model, or not profile_COMMON)",
    "FXC116": "unknown target",
    "FXC117": "output file could not be written",
    "FXC118": "float channel given as a texture; red component used",
    "FXC119": "blend factor or constant colour not finite (values overflow); clamped",
    "FXC121": "sampler state needs an extension or device feature on the target",
    # FXC3xx: hand-written shaders (fxc.read.includes, fxc.programmable)
    "FXC300": "#include cycle: a file includes itself, directly or through others",
    "FXC301": "shader source names no <code>/<include> of the profile",
    "FXC302": "pass without a vertex or fragment shader, or with a stage fxc does not compile",
    "FXC303": "shader entry point other than main (GLSL always starts at main)",
    "FXC304": "shader source rejected by glslang in its own language (at the .dae line)",
    "FXC305": "glslang warning on a shader source",
    "FXC306": "binding names a symbol the program does not declare (or does not use)",
    "FXC307": "bound param's type does not match the uniform's type",
    "FXC308": "uniform used by the program has no binding and no known semantic",
    "FXC309": "vertex attribute without a semantic fxc can feed",
    "FXC310": "render state the target cannot express; not applied",
    "FXC311": "render state or value unknown or malformed; schema default used",
    "FXC312": "render state needs a device feature or extension on the target",
    "FXC313": "shader construct that does not translate to the target's language",
    "FXC314": "shader rewritten for the target rejected by glslang (at the .dae line)",
    "FXC315": "no technique for the target (other targets compile the material)",
    "FXC316": "identifier reserved in the target's language renamed c_<name>",
    "FXC317": "symbol bound twice to different values; the first binding is used",
    "FXC318": "varying declared by the fragment stage only; it reads an undefined value",
    "FXC319": "array in a hand-written shader larger than the shader_array_elements limit",
    "FXC320": "#line directive in a hand-written shader removed (fxc maps lines itself)",
    # FXC2xx: preview rendering (fxc.render, fxc.preview) and image comparison
    "FXC200": "image file missing or unreadable; the preview shows a placeholder texture",
    "FXC201": "sampler without a readable image (none, or embedded data); placeholder shown",
    "FXC202": "image cannot be decoded; the preview shows a placeholder texture",
    "FXC203": "image resampled to a power-of-two size for the preview",
    "FXC204": "image with 16-bit or float samples scaled to 8 bits for the preview",
    "FXC205": "image larger than the image_bytes or image_pixels limit; not decoded",
    "FXC210": "render backend unavailable (a driver or library is missing); install it",
    "FXC211": "render backend failed (context, program, pipeline, or its worker process)",
    "FXC212": "Vulkan validation layer message (a bug in fxc's renderer or shaders)",
    "FXC213": "material has no compiled program for the backend's target; not rendered",
    "FXC214": "render or sampler state the backend cannot set; its default used",
    "FXC215": "shader input the preview mesh or engine does not provide; zeros fed",
    "FXC220": "preview output could not be written",
    "FXC221": "no such material in the document",
    "FXC222": "unknown render backend",
    "FXC223": "the requested preview has no image to write (nothing rendered)",
    "FXC224": "contact sheet too large for sheet_pixels; nothing rendered",
}


def make(
    severity: Severity,
    code: str,
    message: str,
    origin: Origin | None = None,
    *,
    file: str | None = None,
    line: int | None = None,
) -> Diagnostic:
    """Build a Diagnostic, refusing codes that are not in the catalogue (a typo is a bug)."""
    if code not in CODES:
        raise KeyError(f"unknown diagnostic code {code}")
    if origin is not None:
        file = origin.file if file is None else file
        line = origin.line if line is None else line
    return Diagnostic(severity, code, printable(message), file and printable(file), line)


_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]")


def not_written(file: str | os.PathLike, exc: Exception, what: str | None = None
                ) -> Diagnostic:
    """FXC117 at the output `file` that could not be written (`what`: how the message
    names it, the file itself by default): every writer's one shape (a shader, the
    manifest, a depfile, a build's state and index). Where the call that failed named a
    path outside `file`'s folder (a folder above it that could not be made: an OUTDIR
    that is not writable), the message names that path: it is what the user must fix,
    and no file at `file` exists to look at. (A path inside the folder is a temporary's
    or a shader's, which `what` already covers.)"""
    if not isinstance(exc, OSError) or not exc.strerror:
        return make("error", "FXC117", f"could not write {what or file}: {exc}", file=str(file))
    failed, file = _text(exc.filename), os.fspath(file)
    where = None if failed is None or failed == file or _inside(failed, os.path.dirname(file)) \
        else failed
    if exc.errno == errno.ENOTDIR:  # which file stands where a folder must be
        where = _not_a_folder(failed or file) or where
    why = f"{where}: {exc.strerror}" if where else exc.strerror
    return make("error", "FXC117", f"could not write {what or file}: {why}", file=file)


#: What a write says when the file system refuses every write, not one file's: a full
#: disk, a quota, a mount gone read-only. A build stops at it (`fxc.build`): each document
#: after would be compiled only to fail the same way, and say so three times.
FILE_SYSTEM_REFUSALS = tuple(os.strerror(e) for e in (errno.ENOSPC, errno.EDQUOT, errno.EROFS))


def file_system_refusal(d: Diagnostic) -> str | None:
    """The reason (`os.strerror`'s text), where `d` is an FXC117 (`not_written`'s) that the
    file system as a whole refused; None for any other."""
    if d.code == "FXC117":
        for why in FILE_SYSTEM_REFUSALS:
            if d.message.endswith(": " + why):
                return why
    return None


def _text(path) -> str | None:
    """An OSError's filename as text; None where there is none (or bytes, a descriptor)."""
    path = os.fspath(path) if isinstance(path, os.PathLike) else path
    return path if isinstance(path, str) else None


def _not_a_folder(path: str) -> str | None:
    """The nearest folder above `path` that is something else (a file), if any."""
    here = os.path.dirname(path)
    while here and here != os.path.dirname(here):
        if os.path.lexists(here):
            return None if os.path.isdir(here) else here
        here = os.path.dirname(here)
    return None


def _inside(path: str, folder: str) -> bool:
    path, folder = os.path.normpath(path), os.path.normpath(folder or ".")
    if folder == ".":  # a relative `file` with no folder: any relative path below the cwd
        return not os.path.isabs(path) and path != os.pardir \
            and not path.startswith(os.pardir + os.sep)
    return path.startswith(folder + os.sep)


def printable(text: str) -> str:
    """`text` with control characters written as \\xNN: a member name or path from an
    archive may hold ESC sequences, which must not reach a terminal raw."""
    return _CONTROL.sub(lambda m: f"\\x{ord(m.group(0)):02x}", text)


def replayed(d: dict) -> Diagnostic:
    """A diagnostic read back from a file fxc wrote (a build's state, a preview batch's),
    its text made printable again: fxc wrote it so, but a folder restored from a cache
    others could fill must not put ESC sequences on the user's terminal through it."""
    file = d["file"]
    return Diagnostic(printable(d["severity"]), printable(d["code"]), printable(d["message"]),
                      file and printable(file), d["line"])


def has_errors(diagnostics) -> bool:
    return any(d.severity == "error" for d in diagnostics)


#: Codes whose warnings are lenient readings: the document is not written as COLLADA says,
#: but what it means is plain (other importers read it so), and fxc read it that way.
#: `--strict` turns exactly these warnings into errors; docs/lenient-readings.md lists them.
#: Left out on purpose: warnings that something is missing or unusable and was dropped or
#: defaulted (FXC020 counts, FXC021, FXC032/FXC033 missing images, FXC045 unknown opaque
#: mode), FXC011 (a non-UTF-8 encoding is legal XML), and FXC034: the schema itself makes
#: A_ONE the default of `opaque=`, so a `<transparent>` without it is valid COLLADA.
LENIENT: frozenset[str] = frozenset({
    "FXC005",  # version attribute disagrees with the namespace: the namespace is read
    "FXC006",  # (warning only) a .zae without manifest.xml: its only .dae is the root
    "FXC009",  # URI written as an OS path (backslashes, drive letters, file://name, no '#')
    "FXC012",  # an id written twice (Illusoft's repeated <image>): the first is used
    "FXC014",  # an absolute path from another machine: the same file name found here
    "FXC025",  # decimal commas
    "FXC026",  # <param>name</param> for <param ref="name"/>
    "FXC027",  # a stub <pass/> no material uses
    "FXC031",  # texture= names an image: read as a sampler with default states
    "FXC035",  # texcoord without bind_vertex_input: a set assumed
    "FXC036",  # a value of another shape coerced to the channel's (first float used)
    "FXC044",  # a COLLADA 1.5 opaque mode in a 1.4 document, applied anyway
    "FXC046",  # bind_vertex_input names a set the geometry lacks: another set used
})


def strict(diagnostics: Iterable[Diagnostic]) -> list[Diagnostic]:
    """The diagnostics with every lenient-reading warning made an error (`--strict`).

    A pipeline that must only accept documents as COLLADA writes them (an asset check in
    CI) wants to fail where fxc guessed what an exporter meant; everything else, messages
    and order included, stays as it was, so the report reads the same either way.
    """
    return [replace(d, severity="error") if d.severity == "warning" and d.code in LENIENT
            else d for d in diagnostics]
