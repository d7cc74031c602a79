"""glslang's built-in symbol tables, built on a thread before the first compile needs them.

The first compile of a GLSL version builds its tables: about 0.2 s for fxc's three targets,
Vulkan's SPIR-V 4.50 most of it (`fxc.glslang` has the numbers). That is the longest step
of a cold `fxc compile` of a small document, and glslang does it in C++ with the GIL
released, so it can overlap Python reading, resolving and generating on another core.

Why a module of its own, importing only the native module (and the target profiles the
first time, `_known_jobs`): the `fxc` command (`fxc.__main__`) starts the warm-up first
thing, from its raw arguments (`for_command`), before the rest of fxc loads (the model,
lxml, Jinja2: 0.1-0.3 s that the tables are then built alongside). `fxc.glslang.warm_up`
is the same start for Python callers and for the commands themselves (a second start is
a no-op).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence

from . import pycache_files

#: FXC_WARM_UP=0: no warm-up thread (to time or profile a command without it; whether
#: the command exits through Python's shutdown is fxc.cli.run's, by tracer and profiler).
ENV_WARM_UP = "FXC_WARM_UP"
ENV_BACKEND = "FXC_GLSLANG"  # cli | native; unset or anything else: native when built
BODY = "void main() { gl_Position = vec4(0.0); }\n"
#: Besides the targets', the GLSL whose tables a build makes before it reads: 1.10, a
#: profile_GLSL text's language when it has no #version.
BUILD_LANGUAGES = ("#version 110",)
#: What `fxc build` writes last in OUTDIR: where it is missing, the build is a first one
#: and its stages are likely not cached (`fxc.build` warms up then, and only then).
BUILD_INDEX = "index.json"

_threads: list = []

# glslang's EShClient / EShTargetClientVersion / EShTargetLanguageVersion values for the
# --target-env values fxc's profiles may name (ShaderLang.h, glslang 12)
_VULKAN_ENVS = {"vulkan1.0": (1 << 22, 1 << 16), "vulkan1.1": ((1 << 22) | (1 << 12), 0x10300),
                "vulkan1.2": ((1 << 22) | (2 << 12), 0x10500),
                "vulkan1.3": ((1 << 22) | (3 << 12), 0x10600)}
_CLIENT_VULKAN = 1  # EShClientVulkan


def native_options(args: Sequence[str]) -> tuple[int, int, int] | None:
    """(client, client version, SPIR-V version) for glslangValidator `args`, or None when
    they ask for something the extension does not do (that job then runs the CLI)."""
    if not args:
        return 0, 0, 0
    vulkan, env = False, "vulkan1.0"
    it = iter(args)
    for a in it:
        if a == "-V":
            vulkan = True
        elif a == "--target-env":
            env = next(it, "")
            if env not in _VULKAN_ENVS:
                return None
        else:
            return None
    if not vulkan:
        return None
    return (_CLIENT_VULKAN, *_VULKAN_ENVS[env])


def cpus() -> int:
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _native_module():
    if os.environ.get(ENV_BACKEND, "").strip().lower() == "cli":
        return None  # the tool processes build their own tables
    try:
        from . import _glslang  # type: ignore[attr-defined]
    except ImportError:
        return None
    return _glslang


def start(targets: Iterable, languages: Sequence[str] = ()) -> None:
    """Build the tables of `targets` (Targets or names) and of the desktop GLSL of each
    `#version` line of `languages` on a thread of their own, now, once per process.

    Nothing is cached or reported. Native backend and two cores or more only. The thread
    is joined at exit, as glslang must not be running while the process tears down its
    static objects; the `fxc` command does not wait for it (`fxc.cli.run`): when every
    stage was cached, the tables were never needed. A process that forks after it
    (`fxc build`'s workers, after `wait`) hands the tables built to its children."""
    if _threads or os.environ.get(ENV_WARM_UP, "").strip() == "0" or cpus() < 2:
        return
    mod = _native_module()
    if mod is None:
        return
    targets = list(targets)
    names = all(isinstance(t, str) for t in targets)  # Target objects: a caller's own
    known = _read_known() if names else {}
    jobs = _known_jobs(known, targets) if names else None
    made = None
    if jobs is None:
        made = {_name(t): _target_job(t) for t in targets}
        jobs = [job for job in made.values() if job is not None]
    jobs += [(f"{line}\n{BODY}", (0, 0, 0), False) for line in languages]
    if jobs:
        import atexit
        import threading

        def run() -> None:
            for text, opts, spirv in jobs:  # not through fxc.glslang: not a counted run
                try:
                    mod.compile([("warm-up.vert", "vert", text)], *opts, -1, spirv)
                except Exception:  # noqa: BLE001 - a head start only: the compiles report it
                    return

        thread = threading.Thread(target=run, name="fxc-glslang-warm-up", daemon=True)
        thread.start()
        _threads.append(thread)
        atexit.register(thread.join)
    if names and made is not None:
        _remember(known, made)


# What a target's warm-up is, kept beside this module's bytecode (`fxc.pycache_files`)
# with the (mtime_ns, size) of the profile it came from: with it the `fxc` command starts
# the thread before it imports the targets (the profiles' TOML, dataclasses: 20-40 ms
# that the tables then wait on no longer). Only a head start: a job out of date builds
# tables nobody needs, and each compile still builds what it needs.
_JOBS_SUFFIX = ".warm-up"
_JOBS_KEY = ""  # not a target's name: what else a job is made of (this module's parts)


def _jobs_key() -> tuple:
    return BODY, tuple(sorted(_VULKAN_ENVS.items())), _CLIENT_VULKAN


def _name(target) -> str:
    return target if isinstance(target, str) else target.name


def _target_job(target) -> tuple | None:
    """The warm-up compile of `target` (a Target or a name), or None (a CLI-only one)."""
    from .targets import load_target

    t = load_target(target) if isinstance(target, str) else target
    opts = native_options(t.glslang_args)
    return None if opts is None else (f"{t.version_line}\n{BODY}", opts, t.spirv)


def _read_known() -> dict:
    """This module's file, when it was written by this module as it is now; else {}."""
    known = pycache_files.read(pycache_files.path_for(globals(), _JOBS_SUFFIX))
    if isinstance(known, dict) and known.get(_JOBS_KEY) == _jobs_key():
        return known
    return {}


def _known_jobs(known: dict, names: list[str]) -> list | None:
    """The jobs of `names` from `known`, when every profile is as it was then; else None."""
    jobs = []
    for name in names:
        try:
            path, stamp, job = known[name]
            now = pycache_files.stamp(path)
        except (KeyError, TypeError, ValueError, OSError):
            return None
        if stamp != now:
            return None
        if job is not None:
            jobs.append(job)
    return jobs


def _remember(known: dict, made: dict[str, tuple | None]) -> None:
    from .resources import data_dir

    known = {**known, _JOBS_KEY: _jobs_key()}
    for name, job in made.items():
        profile = str(data_dir("profiles") / f"{name}.toml")
        try:
            known[name] = (profile, pycache_files.stamp(profile), job)
        except OSError:
            return
    pycache_files.write(pycache_files.path_for(globals(), _JOBS_SUFFIX), known)


def warming() -> bool:
    """Whether a warm-up is still building glslang's tables."""
    return any(thread.is_alive() for thread in _threads)


def wait() -> None:
    """Wait for a warm-up still running: before a fork (a child must not inherit glslang's
    lock held by a thread it does not have)."""
    for thread in _threads:
        thread.join()


_COMPILING = ("compile", "lint", "build")


def command_plan(argv: Sequence[str]) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    """(targets, languages) to warm up for an `fxc` command line, or None: the commands
    that compile (compile, lint, build), their `--target`s (default: every target), and
    for a build only when OUTDIR has no index yet, as `fxc.build.build` decides. Read from
    the raw arguments, before argparse (which needs the rest of fxc): anything this does not
    understand warms up all targets or nothing; the command parses it properly anyway."""
    if not argv or argv[0] not in _COMPILING or any(a in ("-h", "--help") for a in argv):
        return None
    targets: list[str] = []
    output: str | None = None
    it = iter(argv[1:])
    for a in it:
        if a == "--":
            break
        if a == "--target" or a.startswith("--target="):
            targets.append(a.partition("=")[2] if "=" in a else next(it, ""))
        elif a in ("-o", "--output"):
            output = next(it, None)
        elif a.startswith("--output="):
            output = a.partition("=")[2]
        elif a.startswith("-o") and len(a) > 2:
            output = a[2:]
    if argv[0] == "build" and (not output or os.path.exists(os.path.join(output, BUILD_INDEX))):
        return None  # checked first: a no-change build needs no target profile loaded
    from .target_names import TARGET_NAMES

    if any(t not in TARGET_NAMES for t in targets):
        return None  # a usage error, which argparse reports
    chosen = tuple(dict.fromkeys(targets)) or TARGET_NAMES
    return chosen, BUILD_LANGUAGES if argv[0] == "build" else ()


def for_command(argv: Sequence[str]) -> None:
    """`start` for an `fxc` command line that compiles (`command_plan`)."""
    plan = command_plan(argv)
    if plan is not None:
        start(*plan)
