"""Longer help texts for the diagnostic catalogue (`fxc.diagnostics.CODES`).

The one-line summary in CODES says what happened; the help text here says why fxc
treats it so and what the author can do about it. SARIF rules and `fxc lint --explain`
read it; a test asserts every catalogue code has one (tests/test_diagnostic_catalogue.py).

`SEVERITY` says which severities a code is reported with, the usual one first (a code
may be an error in one reading and a warning or info in a milder one). `markdown()` is
the catalogue as the table of docs/diagnostics.md; `python -m fxc.diagnostic_help`
prints it (`make diagnostic-goldens` rewrites the file, and a test checks it is current).
"""

from __future__ import annotations

import sys

from .diagnostics import CODES

HELP: dict[str, str] = {
    # ------------------------------------------------------------------ FXC00x loading
    "FXC001": (
        "The input is not well-formed XML, so nothing of it can be read; the line is where "
        "the XML parser gave up, which may be after the actual mistake (an unclosed "
        "element is only noticed at the end tag that does not match). Fix the XML "
        "(an unescaped '&' or '<' in text, a truncated file and a mismatched tag are the "
        "usual causes) and run fxc again."
    ),
    "FXC002": (
        "A <!DOCTYPE> that declares entities, or any external entity or DTD, can make a "
        "parser expand text without bound or read files and URLs (the billion-laughs and "
        "XXE attacks), so fxc refuses the whole document before parsing it. COLLADA "
        "documents need no DTD: delete the <!DOCTYPE ...> block and write the entity "
        "text out."
    ),
    "FXC003": (
        "fxc could not open an input it was given (or an archive or document on the way): "
        "the path does not exist, is a link to nothing (a moved asset), a folder, a FIFO "
        "or a device (never opened), or cannot be read. A folder's walk takes such a "
        ".dae/.zae entry as an input too, so that it is reported, not skipped. Check the "
        "path and the file's permissions; inputs that are folders stand for the .dae/.zae "
        "files below them only when given as folders on the command line. A file whose name is not "
        "UTF-8 (Latin-1 bytes from an old archive, shown as \\xNN) is refused too: the "
        "manifests and reports that would name it are UTF-8; rename it (convmv does a "
        "whole tree). As a warning: a folder below an input folder could not be listed "
        "(no permission), so whatever documents it holds were not read; give fxc the "
        "right to list it, or leave it out."
    ),
    "FXC004": (
        "The XML is well formed but its root element is not <COLLADA> in the COLLADA 1.4 "
        "(http://www.collada.org/2005/11/COLLADASchema) or 1.5 "
        "(http://www.collada.org/2008/03/COLLADASchema) namespace, so fxc does not know how "
        "to read it. Add the xmlns attribute to <COLLADA>, or leave the file out of the "
        "inputs if it is not a COLLADA document."
    ),
    "FXC005": (
        "The namespace of <COLLADA> decides which schema a document follows, so when its "
        "version attribute names another version (or is missing) fxc reads the document "
        "by its namespace. Make the two agree: version=\"1.4.1\" with the 2005/11 "
        "namespace, version=\"1.5.0\" with the 2008/03 one."
    ),
    "FXC006": (
        "A .zae archive is read only when it is a plain zip whose manifest.xml names the "
        "root document in <dae_root>; archives that are not zips, name members outside "
        "themselves, are encrypted, or expand beyond fxc's size limits (zip bombs) are "
        "refused. Rebuild the archive with a manifest.xml; a warning means there was no "
        "manifest and the only top-level .dae was used as the root."
    ),
    "FXC007": (
        "fxc reads nothing outside the asset root (--root, by default the current folder "
        "or the input's own folder), so a texture, include or document URI that resolves "
        "outside it, or to a non-file scheme such as http:, is refused. Make the path "
        "relative and keep the file under the root, or name a wider --root."
    ),
    "FXC008": (
        "The document a URI names was loaded, but it has no element with the id after the "
        "'#' (ids are case sensitive). Fix the fragment of the url/source/target attribute, "
        "or add the id to the element it should name."
    ),
    "FXC009": (
        "COLLADA references are URIs (RFC 3986), but exporters often write OS paths "
        "instead: backslashes, Windows drive letters, a missing '#' before an id, spaces. "
        "fxc reads them as meant where it can and says so; an info means the URI names "
        "another machine or a query that cannot apply here. Write relative URIs with '/' "
        "and '%20', and '#id' for fragments."
    ),
    "FXC010": (
        "A URI names another document (other.dae#id, or an archive) that does not exist "
        "under the asset root or could not be loaded, so whatever it points at (an effect "
        "for <instance_effect url>) is missing. Check the relative path against the "
        "referencing document's folder and any xml:base; an error about the other file "
        "itself is reported beside this one."
    ),
    "FXC011": (
        "COLLADA documents should be UTF-8 (or UTF-16). A document declared in another "
        "encoding is read by its XML declaration with a warning; bytes that are not valid "
        "in the declared encoding are an error, and the document is not read. Save the "
        "file as UTF-8 and write encoding=\"utf-8\" in the XML declaration."
    ),
    "FXC012": (
        "An id must be unique within a document; when it is not, every URI '#id' resolves "
        "to the first element with it, as most importers do, and the later ones can only "
        "be reached by accident. Rename the duplicate (the line shown) and update the "
        "references that meant it."
    ),
    "FXC013": (
        "A SID path (id/sid/sid.member, or ./sid) must start at an existing id and walk "
        "sid attributes down to an element; this one is malformed or stops at a sid that "
        "does not exist in that scope. Check the spelling and the nesting of the sid "
        "attributes along the path."
    ),
    "FXC014": (
        "The document names a file by a path on the machine it was exported on (a drive "
        "letter such as C:/Users/..., or a network host, file://server/...). That path "
        "cannot exist here, so fxc looks for the same file name beside the document and "
        "in its textures/ and images/ folders, and uses the file it finds there. Rewrite "
        "the <init_from> or url as a relative path to make the reference portable."
    ),
    "FXC015": (
        "fxc bounds what one input may make it spend, so that a batch over files from "
        "anywhere stays under about 1 GB; a document whose XML text is larger than the "
        "document_bytes limit (256 MiB by default) is refused before it is parsed. If the "
        "document is genuine, raise the limit for the run with --limit "
        "document_bytes=1GiB (docs/limits.md lists every limit)."
    ),
    # ------------------------------------------------------------------ FXC02x reading
    "FXC020": (
        "A value's text could not be read as the numbers its element's type needs (a word "
        "in a <float3>, INF or NaN, a <hex> image that is not hexadecimal, an attribute "
        "that is not an integer), or holds the wrong count of them. As an error the value "
        "is dropped (the channel or param counts as absent); as a warning the values "
        "present are used. Write the values in xs:double / xs:int syntax, as many as the "
        "type has."
    ),
    "FXC021": (
        "An element stands where the COLLADA schema does not allow it (a channel holding "
        "something other than <color>/<float>/<param>/<texture>, an empty channel, a "
        "second shading element, a <newparam> without sid, a <setparam> without ref, an "
        "unknown profile_*), so fxc ignores it rather than guess what it means. Move or "
        "remove the element; exporter extensions belong in <extra>, which fxc never "
        "reports."
    ),
    "FXC022": (
        "A profile_COMMON <technique> holds an element that is not one of the four shading "
        "models <constant>, <lambert>, <phong> and <blinn>, so it is ignored. Use one of "
        "those four; other shading (toon, PBR) is written as a profile_GLSL or "
        "profile_GLES2 technique, with profile_COMMON as the portable fallback."
    ),
    "FXC023": (
        "A profile_COMMON <technique> must hold exactly one shading element, and the "
        "profile exactly one technique. Without a shading element the material has nothing "
        "to generate (the generator then reports FXC115); with several techniques the "
        "first is used. Give the technique one of <constant>, <lambert>, <phong> or "
        "<blinn>."
    ),
    "FXC024": (
        "A shader source file named by <include url> or by an #include directive in the "
        "shader text does not exist or cannot be read, so the shader is compiled without "
        "it (and usually fails). Paths are relative to the including file; check the name "
        "and ship the file under the asset root."
    ),
    "FXC025": (
        "Numbers written with a decimal comma (0,5 instead of 0.5) come from exporters "
        "running under a comma locale; where the count of values makes the meaning plain, "
        "fxc reads the commas as decimal points. COLLADA numbers are xs:double: re-export "
        "with a '.' decimal separator (--strict makes this an error)."
    ),
    "FXC026": (
        "Some exporters write <param>name</param> where COLLADA has <param ref=\"name\"/>; "
        "fxc reads the text as the ref, as other importers do. Write the ref attribute "
        "(--strict makes this an error)."
    ),
    "FXC027": (
        "A <pass> without shaders in a technique that no material uses (a stub some tools "
        "write) cannot compile, but nothing asks for it, so fxc skips it instead of "
        "reporting errors. Delete the empty pass or give it a <program> with vertex and "
        "fragment shaders."
    ),
    "FXC028": (
        "Shader sources are bounded like documents: #include nesting (include_depth), "
        "the #include directives expanded for one source (include_count), and the bytes "
        "of a source after expansion (shader_source_bytes). Past a limit the rest of the "
        "source is not expanded (or read), so the shader usually fails to compile. Include "
        "each header once (with an #ifndef guard), or raise the limit with --limit."
    ),
    "FXC029": (
        "A number that counts or indexes something (a <bind_vertex_input input_set>, a "
        "texcoord set) is negative or beyond what any geometry has (0 to 255), which no "
        "exporter means; fxc ignores it rather than allocate for it. Write the set number "
        "the geometry's <input semantic=\"TEXCOORD\" set=...> uses."
    ),
    # ------------------------------------------------------------------ FXC03x resolution
    "FXC030": (
        "A <param ref> (or texture=, or a 1.4.1 sampler <source>) is resolved to the "
        "<newparam sid> of the nearest enclosing scope (pass, technique, profile, effect); "
        "none of them declares this sid, so the channel or binding has no value. Declare "
        "the <newparam>, or fix the ref's spelling (sids are case sensitive)."
    ),
    "FXC031": (
        "In profile_COMMON, texture= should name a sampler <newparam> (and a 1.4.1 "
        "<sampler2D><source> a <surface> newparam), but many exporters name the <image> "
        "id directly. fxc reads the image with default sampler states (WRAP, schema "
        "default filters). Declare a <sampler2D> newparam for the image and name it "
        "instead, to make the states explicit."
    ),
    "FXC032": (
        "The texture chain ends at an image id that no <library_images>/<image> declares, "
        "or texture= names nothing a sampler can be found from; the channel is rendered "
        "as a missing image (a placeholder). Declare the <image>, or fix the id in "
        "<init_from>, <instance_image url> or texture=."
    ),
    "FXC033": (
        "The <image>'s <init_from> names a file that does not exist under the asset root "
        "(or names no file at all). Exporters often ship documents without their "
        "textures, so this is a warning: shaders are still generated and the manifest "
        "records the path, and previews show a placeholder. Ship the file, or fix the "
        "relative path."
    ),
    "FXC034": (
        "A <transparent> without opaque= means A_ONE, the schema's default; fxc says so "
        "because exporters that omit it sometimes meant RGB_ZERO, and the two blend "
        "differently. Write opaque=\"A_ONE\" (or the mode you mean) to make it explicit."
    ),
    "FXC035": (
        "A <texture texcoord=\"NAME\"> is fed by the geometry input set that a "
        "<bind_vertex_input semantic=\"NAME\" input_set=\"N\"> in the scene's "
        "<instance_material> names; without one fxc assumes set 0 (or the set the name "
        "ends with), and when two instances bind the name to different sets the first is "
        "used. Add a <bind_vertex_input> for each texcoord name, the same in every "
        "instance of the material."
    ),
    "FXC036": (
        "A value of another shape was fitted to its channel: an RGB <color> gets alpha 1 "
        "(info, as COLLADA intends), a float channel given several numbers uses the "
        "first. Write the shape the channel takes: four numbers for a colour channel, "
        "one <float> for shininess, transparency, reflectivity and index_of_refraction."
    ),
    "FXC037": (
        "A value's type does not fit where it is used: a float channel holding a "
        "<color> or <texture>, a colour with too few numbers, a param of a type that is "
        "neither colour nor float (the channel is then treated as absent), a <setparam> "
        "of another type than the newparam it overrides. Give the channel or setparam a "
        "value of the newparam's type."
    ),
    "FXC038": (
        "A sampler's chain ends before an image: the <sampler2D> has no <source> or "
        "<instance_image>, the source is no <surface> newparam, or the <surface> has no "
        "<init_from>. The texture is rendered as a missing image. Complete the chain "
        "(1.4.1: sampler <source> -> <surface><init_from> -> <image>; 1.5: "
        "<instance_image url=\"#image\"/>)."
    ),
    "FXC039": (
        "A <setparam ref> in <instance_effect> (or in a pass) overrides a <newparam> of "
        "the effect; no newparam of the effect has that sid, so the value is not used. "
        "Fix the ref, or declare the <newparam> in the effect."
    ),
    "FXC040": (
        "A <material> must instantiate an effect: <instance_effect url=\"#effect-id\"/>. "
        "This one has no <instance_effect>, no url, or a url that names something other "
        "than an <effect>, so the material has nothing to compile. Point the url at an "
        "<effect> of <library_effects>."
    ),
    "FXC041": (
        "profile_CG, profile_GLES (fixed function) and profile_BRIDGE are recognised and "
        "listed, but fxc compiles only profile_COMMON, profile_GLSL and profile_GLES2, so "
        "each target falls back to one of those where the effect has it. Add a "
        "profile_COMMON (or GLSL/GLES2) technique if the effect should compile."
    ),
    "FXC042": (
        "A <technique_hint> in <instance_effect> picks a technique by profile and ref; "
        "none of the effect's techniques matches, so fxc chooses as it would without the "
        "hint. Fix the hint's ref (a technique sid) or profile (GLSL, GLES2, COMMON)."
    ),
    "FXC043": (
        "The effect has no <technique> in any profile, so no target can compile its "
        "materials. Add a profile_COMMON technique (the portable one) or a hand-written "
        "profile_GLSL/profile_GLES2 technique."
    ),
    "FXC044": (
        "opaque=\"A_ZERO\" and opaque=\"RGB_ONE\" were added by COLLADA 1.5; in a 1.4 "
        "document they are not defined, but their meaning is plain, so fxc applies them "
        "anyway. Declare the document as COLLADA 1.5 if you use them, or use A_ONE or "
        "RGB_ZERO with an inverted <transparent>."
    ),
    "FXC045": (
        "opaque= takes A_ONE, RGB_ZERO (1.4 and 1.5), A_ZERO or RGB_ONE (1.5); any other "
        "value has no defined blending, so fxc uses A_ONE, the default. Write one of the "
        "four modes."
    ),
    "FXC046": (
        "A <bind_vertex_input input_set> names a texcoord set that the bound geometry does "
        "not have, so the material would sample an input that is never fed; fxc uses a "
        "set the geometry has, as the conformance suite expects. Fix input_set to one of "
        "the geometry's <input semantic=\"TEXCOORD\" set=...> sets."
    ),
    # ------------------------------------------------------------------ FXC05x lint
    "FXC050": (
        "fxc lint validates each document against the COLLADA XSD of its namespace "
        "(schemas/); the message is the schema validator's, at the line it names. fxc "
        "compile reads many invalid documents leniently, but other tools may not. Fix the "
        "element or attribute the message points at."
    ),
    "FXC051": (
        "An inline suppression comment ('fxc: ignore FXC0NN') must name diagnostic codes "
        "of the catalogue; this one names something else, so it suppresses nothing. Fix "
        "the code in the comment (see docs/diagnostics.md) or remove the comment."
    ),
    "FXC052": (
        "Schema validation needs the COLLADA XSD files, and they are missing or do not "
        "compile with the installed lxml/libxml2, so fxc lint skipped it (other checks "
        "still ran). Restore schemas/ from the fxc source, or reinstall fxc."
    ),
    # ------------------------------------------------------------------ FXC09x fxc itself
    "FXC090": (
        "fxc failed on this input with an unexpected exception, or the worker process of "
        "fxc build or fxc lint -j that was on it died (a native library crashing, the "
        "kernel's OOM killer): this is a bug in fxc, not in the document. The other inputs "
        "are still processed. Please report it with the input file and the message, which "
        "names the stage and the exception, or how the process ended."
    ),
    "FXC091": (
        "fxc build -j N forks worker processes, and none could be kept running: fork "
        "failed (a process limit, no memory) or each worker died before it took a "
        "document (the message says how). The build is not lost: the documents left were "
        "built in fxc's own process, with the same output, only without the parallelism. "
        "Check the process and memory limits of the environment (ulimit -u, a container's "
        "pids limit), or build with -j 1 to silence this."
    ),
    "FXC092": (
        "fxc build puts each document's tree at its path below the asset root "
        "(OUTDIR/<path>/), and this build's root is not the one the trees in OUTDIR were "
        "built with, so every tree moved: each was built again at its new place and "
        "removed from the old one, and OUTDIR holds one layout. The default root is the "
        "current folder, or the inputs' folder when they lie outside it, so running the "
        "same command from another folder changes it. Give every build of one OUTDIR the "
        "same --root (a build engine runs from one folder, so its builds do already)."
    ),
    "FXC093": (
        "fxc build puts each document's tree at its path below the asset root "
        "(OUTDIR/<path>/), and the default root is the input's folder when it lies outside "
        "the current one, so /art/chars/hero.dae and /art/props/hero.dae, each built alone "
        "into one OUTDIR, both map to OUTDIR/hero.dae/. The second would replace the "
        "first's manifest and shaders, and an engine reading OUTDIR would load one asset's "
        "materials for the other's, so it is not built and the first tree stays as it was. "
        "A place is taken over only from a document that is gone, has the same bytes (the "
        "same asset in another checkout) or is in the same build. Build both under one "
        "asset root that holds them (the message names one: --root), or into another "
        "OUTDIR; deleting the other tree by hand also frees the place."
    ),
    "FXC094": (
        "A document's outputs depend on the files below the asset root, not on where the "
        "root is, so when a checkout moves, or a CI job restores OUTDIR from a cache into "
        "a workspace at another path, a tree whose document read the same files at the "
        "same places below the new root (their bytes compared, mtimes aside) is what a "
        "build would write again: it is kept with its mtimes, and only its state and its "
        "depfile are rewritten to name the new root. A document that named a file by an "
        "absolute path (file:///home/..., which reads another file once the root moves) "
        "is built again. Nothing to fix: this note says why nothing was rebuilt."
    ),
    # ------------------------------------------------------------------ FXC1xx generation
    "FXC100": (
        "glslangValidator rejected a shader that fxc generated from profile_COMMON, which "
        "should never happen whatever the document says: it is a bug in fxc's templates "
        "or target data. Please report it with the document; the file named is the "
        "generated shader in OUTDIR/shaders/."
    ),
    "FXC101": (
        "glslangValidator printed a warning for a shader fxc generated; the shader is "
        "still used. Generated shaders should compile cleanly, so please report it with "
        "the document."
    ),
    "FXC102": (
        "fxc checks every shader with glslang and spirv-val, in process through its native "
        "extension or through the glslangValidator and spirv-val programs, and "
        "writes no unchecked output, so the tools must be there. Install the Debian "
        "packages glslang-tools and spirv-tools (make setup does), or build the extension "
        "with make setup when FXC_GLSLANG=native asks for it; it is reported once per run."
    ),
    "FXC103": (
        "spirv-val rejected a SPIR-V module that glslangValidator produced for the vulkan "
        "target. That is a bug in fxc (or glslang), not in the document; please report "
        "it with the document and the spirv-val message."
    ),
    "FXC104": (
        "glslangValidator or spirv-val was found but failed: it crashed, timed out, "
        "printed output fxc cannot read or wrote SPIR-V fxc cannot read. Check the tool "
        "runs on its own "
        "(glslangValidator --version), and reinstall glslang-tools / spirv-tools if not; "
        "it is reported once per run."
    ),
    "FXC105": (
        "After compiling a generated shader, fxc compares glslang's reflection (uniform "
        "offsets, block sizes, bindings, attribute locations) with the interface the "
        "manifest promises; a difference means an engine following the manifest would "
        "feed wrong data. It is a bug in fxc: please report it with the document."
    ),
    "FXC106": (
        "fxc compiles and validates shaders in process with its native glslang extension "
        "(fxc._glslang, built by make setup) when it is there, and otherwise runs the "
        "glslangValidator and spirv-val programs, which gives the same results more "
        "slowly. The info says which is used, once per run. Run make setup (it needs g++ "
        "and Debian's glslang-dev and spirv-tools) to build the extension, or set "
        "FXC_GLSLANG=cli to choose the programs and silence this."
    ),
    "FXC107": (
        "compile, lint and build keep glslang's results in a persistent cache (by default "
        "~/.cache/fxc, or $XDG_CACHE_HOME/fxc, $FXC_CACHE_DIR, --cache-dir) so that a "
        "shader is compiled once per machine; this one could not be written (read-only, "
        "full, a file where the folder should be), so every run compiles everything "
        "again. The outputs are the same. Give a writable --cache-dir (a CI cache "
        "folder), or --no-cache to run without one and silence this."
    ),
    "FXC110": (
        "RGB_ZERO and RGB_ONE transparency with a textured <transparent> needs a blend "
        "factor per colour channel taken from the shader (dual-source blending), which "
        "OpenGL ES 2.0 lacks; fxc blends with one factor, the texture's luminance, so "
        "grey texels are exact and coloured ones tint by luminance. Use a <color> for "
        "<transparent>, A_ONE, or a target with dual-source blending if the colour "
        "matters."
    ),
    "FXC111": (
        "A sampler state (<wrap_s>/<wrap_t> BORDER or MIRROR_ONCE, a filter) has no "
        "equivalent on the target, so the nearest state it has is used and named in the "
        "message and in the manifest. Choose a state every target supports (WRAP, "
        "MIRROR, CLAMP; the common filters) if the look must match everywhere."
    ),
    "FXC112": (
        "profile_COMMON channels are sampled with 2D texture coordinates, so a "
        "<samplerCUBE>, <sampler3D> or other non-2D sampler used by a channel is bound as "
        "a sampler2D and its image read as a 2D texture. Use a <sampler2D> for "
        "profile_COMMON channels, or a hand-written profile_GLSL technique for other "
        "lookups."
    ),
    "FXC113": (
        "The channel is not part of the technique's shading model (shininess on "
        "<lambert>, diffuse on <constant>...), so the generated shader does not read it; "
        "its value is still written to the manifest, as COLLADA asks. Move it to a shading "
        "model that has it, or ignore this info."
    ),
    "FXC114": (
        "Texcoord set N is fed at attribute location 2 + N, and a set that high exceeds "
        "the target's vertex attribute limit (8 on gles2), so fxc moves it to a free "
        "location, listed in the manifest's attributes; an engine that assumes 2 + N "
        "would feed the wrong stream. Bind the texcoord to a low set with "
        "<bind_vertex_input input_set>; an error means no free location was left."
    ),
    "FXC115": (
        "fxc's generator writes shaders for profile_COMMON techniques with a shading "
        "model. As an info the material uses another profile (or found no effect) and "
        "gets no program from the generator; as an error its technique has no shading "
        "element, and constant shading was generated so the material still has a "
        "program. Give the technique <constant>, <lambert>, <phong> or <blinn>."
    ),
    "FXC116": (
        "The target is not one of fxc's: glsl (OpenGL 3.3 core), gles2 (OpenGL ES 2.0) "
        "and vulkan (SPIR-V). The command line only accepts those; this comes from a "
        "library caller or a profiles/ file that is missing."
    ),
    "FXC117": (
        "fxc writes every output file atomically (a temporary file, then a rename) in "
        "OUTDIR; this one could not be written (the folder is not writable, a file stands "
        "where a folder must go, the disk is full). Where the manifest cannot be, its "
        "shaders are not written either (one FXC117 says so for all). Where the cause is a "
        "folder above the file (one that could not be made, a file standing in a folder's "
        "place), the message names it. Fix the -o folder's permissions or free space; the "
        "previous output is left intact. Where the file system refuses writes as a whole "
        "(a full disk, a quota, a read-only mount), fxc build stops starting documents: "
        "one FXC117 counts those not built, which the next build builds."
    ),
    "FXC118": (
        "shininess, reflectivity, transparency and index_of_refraction are floats; given a "
        "<texture>, the generated shader reads its red component. Use a <float> or "
        "<param> for the channel, or put the value in the texture's red channel on "
        "purpose."
    ),
    "FXC119": (
        "RGB_ZERO and RGB_ONE blend with the factors <transparent> x <transparency> per "
        "channel; values so large that the product overflows a floating-point number (or "
        "is NaN) give no usable blend factor, so fxc clamps each to 0..1. The "
        "transparency factors are meant to lie in 0..1: write values in that range."
    ),
    "FXC121": (
        "A sampler state such as <max_anisotropy> needs an extension (OpenGL: "
        "GL_EXT_texture_filter_anisotropic) or a device feature (Vulkan: "
        "samplerAnisotropy) on the target; the manifest lists it under requires, so an "
        "engine can check before binding. Nothing to fix unless the engine lacks it."
    ),
    # ------------------------------------------------------------------ FXC3xx hand-written
    "FXC300": (
        "An #include directive in a shader source (or <include>) leads back to a file "
        "already being included, or nests too deep; the directive is ignored so the "
        "expansion ends. Guard shared headers with #ifndef or remove the cycle."
    ),
    "FXC301": (
        "A shader's <import ref> (1.5) or <name source> (1.4.1) must name the sid of a "
        "<code> or <include> of the same profile; none has it, so that part of the source "
        "is missing. Fix the ref, or add the <code>/<include> with that sid."
    ),
    "FXC302": (
        "fxc compiles a pass that has exactly one vertex and one fragment shader: a stage "
        "other than VERTEX/FRAGMENT (GEOMETRY, TESSELLATION...), a missing stage, a second "
        "shader of a stage or a shader without source text stops the pass (a second "
        "shader of a stage is ignored). Give the pass one vertex and one fragment "
        "<shader>."
    ),
    "FXC303": (
        "GLSL programs always start at main(); the entry point named by <sources "
        "entry> (1.5) or <name> (1.4.1) is a Cg/HLSL idea that GLSL cannot honour, so "
        "fxc compiles the shader's main(). Name the entry main, or rename the function "
        "to main."
    ),
    "FXC304": (
        "glslang rejected the shader source in its own language (the #version it "
        "declares, GLSL 1.10 or GLSL ES 1.00 without one), before any rewriting; the line "
        "is mapped back to the .dae line or included file. A link message (no main(), a "
        "function declared but never defined, recursion) is at the first line naming the "
        "function or variable it names, else at the <shader> element. Fix the shader "
        "text; the pass is not compiled for any target. When glslangValidator was "
        "stopped by one of fxc's tool limits (a macro bomb), the message names the limit, "
        "its value and the --limit that raises it."
    ),
    "FXC305": (
        "glslang warned about the shader source (a warning when checking it in its own "
        "language, an info when checking fxc's rewrite for a target). The shader is still "
        "used; read the message, which often points at portability problems."
    ),
    "FXC306": (
        "A <bind_uniform>/<bind> names a uniform the program does not declare (or a "
        "<bind_attribute> an attribute the vertex shader does not declare), so the "
        "binding has nothing to set and is ignored; an info means the uniform is declared "
        "but unused, and its binding is kept in the manifest. Fix the symbol's spelling "
        "or remove the binding."
    ),
    "FXC307": (
        "The bound value's type does not match the uniform's GLSL type (a float3 param "
        "for a vec4, a float for a sampler), so the value is not used (error); an array "
        "bound to more values than the uniform holds uses the first ones (warning). Bind "
        "a <newparam> of the matching type (float4 for vec4, sampler2D for sampler2D)."
    ),
    "FXC308": (
        "An active uniform has no <bind_uniform> and its name or <semantic> is none of "
        "the semantics fxc's engine interface feeds (docs/shader-interface.md), so nothing "
        "sets it and it keeps its initial value. Bind it to a <newparam>, or give the "
        "newparam a known <semantic> such as WORLDVIEWPROJECTION."
    ),
    "FXC309": (
        "A vertex attribute the shader uses has no <bind_attribute><semantic>, no "
        "<bind_vertex_input> in the material instance, and its name is no COLLADA input "
        "semantic, so the engine does not know which geometry stream to feed and feeds "
        "zeros. Add <bind_attribute symbol=\"...\"><semantic>POSITION</semantic> (or "
        "NORMAL, TEXCOORD...)."
    ),
    "FXC310": (
        "A pass render state in <states> (or 1.4.1 pass states) has no equivalent on the "
        "target (fixed-function fog and alpha test, polygon mode per face, colour-index "
        "logic op...), so it is not applied there, never silently dropped; the manifest "
        "records why. Do it in the shader, or use a state every target has."
    ),
    "FXC311": (
        "A render state is not one COLLADA FX defines, or its value (or the param it "
        "refers to) is malformed or of the wrong type; unknown states are ignored and bad "
        "values replaced by the schema default named in the message. Check the state's "
        "name and value against gl_pipeline_settings (1.4.1) or the pass <states> (1.5)."
    ),
    "FXC312": (
        "The render state works on the target only with a device feature or extension "
        "(logicOp, depthClamp, depthBounds on Vulkan...); the manifest lists it under "
        "requires so an engine can check before drawing. Nothing to fix unless the engine "
        "lacks the feature."
    ),
    "FXC313": (
        "The shader uses something that does not carry over to the target's language or "
        "fxc's interface: a compatibility built-in with no equivalent (gl_LightSource), a "
        "GLSL version beyond the target's, a struct uniform or an initialiser on Vulkan, "
        "a declaration behind a macro. As an error the material is not compiled for that "
        "target; as a warning fxc approximated. Rewrite the construct as the message "
        "says."
    ),
    "FXC314": (
        "fxc rewrote the hand-written shader into the target's language and interface, "
        "and glslang rejected the result, although the original compiled in its own "
        "language. Usually the shader does something fxc's rewrite cannot see (a "
        "declaration behind a #define); otherwise it is a bug in fxc's rewrite. The line "
        "is the .dae line where mappable (a link message: the first line naming what it "
        "names, else the <shader> element); simplify the construct or report it."
    ),
    "FXC315": (
        "Each target compiles the technique it picks (technique_hint, then its profile "
        "order: GLES2 then COMMON for gles2; GLSL, GLES2, COMMON for glsl and vulkan); "
        "this effect has none a target can use, so that target gets no program while the "
        "others do. Add a profile_COMMON fallback (or a profile_GLES2 technique for "
        "gles2)."
    ),
    "FXC316": (
        "An identifier of an old (GLSL 1.10/1.20, ES 1.00) source is a keyword or built-in "
        "of the target's newer language (sample, texture, ...) or one of fxc's own fx_ "
        "names, so fxc writes it as c_<name> in the rewritten shader. Nothing breaks; "
        "rename it in the source to keep the names in the output the same."
    ),
    "FXC317": (
        "The same uniform symbol is bound twice in one pass with different values or "
        "params; the first binding wins, as in a GL program where the last glUniform "
        "would win instead, so the result depends on the reader. Remove one of the "
        "bindings."
    ),
    "FXC318": (
        "The fragment stage declares a varying (in) that the vertex stage does not "
        "declare or write, so it reads an undefined value (GL links it anyway on some "
        "drivers, Vulkan does not). Write it in the vertex shader, or remove it from the "
        "fragment shader."
    ),
    "FXC319": (
        "An array declared in a hand-written shader with more elements than the "
        "shader_array_elements limit (65536 by default) would make glslang and the "
        "drivers allocate without bound, so that shader is not compiled. Declare the size "
        "the shader needs (uniform arrays that large exceed every GPU's uniform space), or "
        "raise the limit with --limit shader_array_elements=...."
    ),
    "FXC320": (
        "fxc inserts #line directives of its own to map glslang's messages back to the "
        ".dae line or included file, so a #line written in the shader would make those "
        "lines wrong; fxc removes it and keeps the text otherwise as written. Remove the "
        "#line directive from the source (generators of shader text often add them)."
    ),
    # ------------------------------------------------------------------ FXC2xx previews
    "FXC200": (
        "The preview could not read the image file a sampler names, so it shows fxc's "
        "magenta/black placeholder checker instead; compiled shaders are unaffected. Ship "
        "the file under the asset root (FXC033 reports the same at compile time)."
    ),
    "FXC201": (
        "A sampler has no image the preview can read: none at all, or embedded <hex> data "
        "the preview does not decode; the placeholder checker is shown instead. Give the "
        "sampler an <image> whose <init_from> names a file."
    ),
    "FXC202": (
        "The image file exists but Pillow cannot decode it (an unknown format, a "
        "truncated or corrupt file), so the preview shows the placeholder. Re-save the "
        "image as PNG or JPEG."
    ),
    "FXC203": (
        "OpenGL ES 2.0 wraps and mipmaps only power-of-two textures, so the preview "
        "resamples every image to a power-of-two size on all backends alike, and the "
        "backends agree. Nothing to fix; use power-of-two images to preview them exactly."
    ),
    "FXC204": (
        "The preview uploads 8 bits per channel on every backend, so an image with 16-bit "
        "or floating-point samples is scaled to 8 bits first; banding may show in "
        "gradients. Nothing to fix; an engine may upload the image at full depth."
    ),
    "FXC205": (
        "An image file (or embedded <hex> data) larger than the image_bytes limit, or "
        "with more pixels than image_pixels (read from its header), is not decoded, so a "
        "decompression bomb cannot exhaust memory: the compile warns, embedded data is "
        "not read, and the preview shows the placeholder. Use a smaller image, or raise "
        "the limit with --limit image_bytes=... (or image_pixels=...)."
    ),
    "FXC210": (
        "The render backend cannot start on this machine because a driver or library is "
        "missing (EGL, OSMesa, a Vulkan loader or lavapipe). Install the Debian packages "
        "make setup lists (libegl-mesa0, libosmesa6, mesa-vulkan-drivers...), or choose "
        "another --backend."
    ),
    "FXC211": (
        "The backend started but failed on this material: context or program creation, "
        "pipeline creation, a GL or Vulkan error, or its worker process died (the next "
        "material starts a new one). The material is not rendered; please report it "
        "with the document and backend, since fxc's programs should render everywhere."
    ),
    "FXC212": (
        "With the Khronos validation layer enabled (VK_INSTANCE_LAYERS), every message "
        "it prints about fxc's Vulkan renderer or shaders is reported; a message means "
        "fxc used Vulkan wrongly, not that the document is wrong. Please report it with "
        "the document."
    ),
    "FXC213": (
        "The backend renders the program compiled for its target (gl, osmesa: glsl; "
        "gles2: gles2; vulkan: vulkan), and this material has none (its profile is not "
        "compiled, the compile step failed, or the output cannot be read). The message "
        "says which: no technique for the target (see FXC315), or a program that did not "
        "compile, with the codes of its errors. Fix the compile diagnostics for that "
        "target first."
    ),
    "FXC214": (
        "A render or sampler state of the pass cannot be set by this backend's API or "
        "driver (a missing device feature, a state GL ES lacks, a sampler type the "
        "preview cannot feed), so its default is used in the preview, or the pass is not "
        "drawn. The compiled output still carries the state; an engine may support it."
    ),
    "FXC215": (
        "The program reads an attribute or uniform the preview does not supply (a "
        "texcoord set beyond the sphere's sets 0 and 1, an engine value fxc does not "
        "compute, a uniform with no value in the manifest), so zeros are fed and the "
        "preview may look wrong where a real engine would not. Bind texcoords to sets 0 "
        "and 1 to preview them faithfully; the compiled output is unaffected."
    ),
    "FXC220": (
        "The preview image or index.json could not be written (the folder is not "
        "writable, or a file stands where a folder must go), or --out-dir names an fxc "
        "build's OUTDIR, whose index.json the batch's would replace (nothing is rendered). "
        "Check the -o / --out-dir path and its permissions; give previews a folder of "
        "their own."
    ),
    "FXC221": (
        "fxc preview --material names a material id that the document does not have; "
        "the message lists the ids it has. Use one of those (ids, not names), or leave "
        "out --material to render a contact sheet of all of them."
    ),
    "FXC222": (
        "The backend named is not one of gl, osmesa, gles2 and vulkan. The command line "
        "only accepts those; this comes from a library caller."
    ),
    "FXC223": (
        "Nothing rendered for the requested image (every material failed, or none could "
        "be drawn on the backend), so no PNG was written rather than an empty sheet. "
        "Read the diagnostics above it for why each material did not render."
    ),
    "FXC224": (
        "fxc preview -o makes one contact sheet of every material of the document, held "
        "whole in memory while it is drawn, and this document has more materials than fit "
        "in sheet_pixels (8192 x 8192 by default: about a thousand 256-pixel tiles). "
        "Nothing was rendered. Preview them with --out-dir DIR (an image each, in bounded "
        "memory), one with --material ID, smaller tiles with --size, or raise the bound "
        "with --limit sheet_pixels=..."
    ),
}

#: Severities a code is reported with, the usual one first.
SEVERITY: dict[str, tuple[str, ...]] = {
    "FXC001": ("error",),
    "FXC002": ("error",),
    "FXC003": ("error", "warning"),
    "FXC004": ("error",),
    "FXC005": ("warning",),
    "FXC006": ("error", "warning"),
    "FXC007": ("error",),
    "FXC008": ("error",),
    "FXC009": ("warning", "info", "error"),
    "FXC010": ("error",),
    "FXC011": ("warning", "error"),
    "FXC012": ("warning",),
    "FXC013": ("error",),
    "FXC014": ("warning",),
    "FXC015": ("error",),
    "FXC020": ("error", "warning"),
    "FXC021": ("warning",),
    "FXC022": ("warning",),
    "FXC023": ("warning",),
    "FXC024": ("error",),
    "FXC025": ("warning",),
    "FXC026": ("warning",),
    "FXC027": ("warning",),
    "FXC028": ("error",),
    "FXC029": ("error",),
    "FXC030": ("error",),
    "FXC031": ("warning",),
    "FXC032": ("warning",),
    "FXC033": ("warning",),
    "FXC034": ("warning",),
    "FXC035": ("warning",),
    "FXC036": ("warning", "info"),
    "FXC037": ("warning",),
    "FXC038": ("warning",),
    "FXC039": ("warning",),
    "FXC040": ("error", "warning"),
    "FXC041": ("info",),
    "FXC042": ("warning",),
    "FXC043": ("warning",),
    "FXC044": ("warning",),
    "FXC045": ("warning",),
    "FXC046": ("warning",),
    "FXC050": ("error",),
    "FXC051": ("warning",),
    "FXC052": ("error",),
    "FXC090": ("error",),
    "FXC091": ("warning",),
    "FXC092": ("warning",),
    "FXC093": ("error",),
    "FXC094": ("info",),
    "FXC100": ("error",),
    "FXC101": ("warning",),
    "FXC102": ("error",),
    "FXC103": ("error",),
    "FXC104": ("error",),
    "FXC105": ("error",),
    "FXC106": ("info",),
    "FXC107": ("info",),
    "FXC110": ("warning",),
    "FXC111": ("warning",),
    "FXC112": ("warning",),
    "FXC113": ("info",),
    "FXC114": ("warning", "error"),
    "FXC115": ("info", "error", "warning"),
    "FXC116": ("error",),
    "FXC117": ("error",),
    "FXC118": ("warning",),
    "FXC119": ("error",),
    "FXC121": ("info",),
    "FXC300": ("error",),
    "FXC301": ("error",),
    "FXC302": ("error",),
    "FXC303": ("warning",),
    "FXC304": ("error",),
    "FXC305": ("warning", "info"),
    "FXC306": ("warning", "info"),
    "FXC307": ("error", "warning"),
    "FXC308": ("warning",),
    "FXC309": ("warning",),
    "FXC310": ("warning",),
    "FXC311": ("warning", "error"),
    "FXC312": ("info",),
    "FXC313": ("error", "warning"),
    "FXC314": ("error",),
    "FXC315": ("warning",),
    "FXC316": ("info",),
    "FXC317": ("warning",),
    "FXC318": ("warning",),
    "FXC319": ("error",),
    "FXC320": ("warning",),
    "FXC200": ("warning",),
    "FXC201": ("warning",),
    "FXC202": ("warning",),
    "FXC203": ("info",),
    "FXC204": ("info",),
    "FXC205": ("warning",),
    "FXC210": ("error",),
    "FXC211": ("error",),
    "FXC212": ("error", "warning"),
    "FXC213": ("warning", "error"),
    "FXC214": ("warning", "info"),
    "FXC215": ("warning",),
    "FXC220": ("error",),
    "FXC221": ("error",),
    "FXC222": ("error",),
    "FXC223": ("error",),
    "FXC224": ("error",),
}


def help_text(code: str) -> str:
    """The help text of a code (its summary until one is written); KeyError for a typo."""
    summary = CODES[code]
    return HELP.get(code, summary)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("<", "&lt;").replace(">", "&gt;")


def markdown() -> str:
    """docs/diagnostics.md: every catalogue code with its severities, summary and help."""
    out = [
        "# Diagnostic codes",
        "",
        "<!-- Generated from fxc/diagnostics.py (CODES) and fxc/diagnostic_help.py (HELP,",
        "     SEVERITY) by `make diagnostic-goldens`; do not edit by hand. -->",
        "",
        "Every problem fxc reports has a stable code, a severity, the file and the line:",
        "`file:line: severity CODE: message`. Codes are never renumbered; a retired code",
        "stays listed. Ranges: FXC00x loading, FXC01x URIs and archives, FXC02x reading,",
        "FXC03x/FXC04x resolution, FXC05x lint, FXC09x fxc's own failures, FXC1xx code",
        "generation and tools, FXC2xx previews, FXC3xx hand-written shaders. The severity",
        "column gives the usual severity first; some codes are milder (or harsher) in some",
        "readings, as their help says. Examples of most codes, with the exact messages, are",
        "the documents in `tests/data/diagnostics/` and their `.expected.txt` files.",
        "",
        "| code | severity | summary | help |",
        "|---|---|---|---|",
    ]
    for code, summary in CODES.items():
        sev = " / ".join(SEVERITY.get(code, ()))
        out.append(f"| {code} | {sev} | {_cell(summary)} | "
                   f"{_cell(HELP.get(code, summary))} |")
    return "\n".join(out) + "\n"


if __name__ == "__main__":  # python -m fxc.diagnostic_help > docs/diagnostics.md
    sys.stdout.write(markdown())
