"""The coverage-guided target: `python tests/fuzzing/atheris_target.py [libFuzzer args] DIR`.

Coverage counts fxc's own code: every fxc module but the renderer (fxc.render, fxc.preview,
fxc.compare: GL and Vulkan, not what an input reaches here) is imported inside
`atheris.instrument_imports(include=["fxc"])`. One input is one document, written into a
sandbox root (doc.zae when it starts like a zip) and run through
`harness.run_in_process`: load -> read -> resolve -> both inspect reports -> generator and
hand-written-shader analysis with the in-process glslang (native, a millisecond a stage;
its result cache is cleared every 500 inputs so memory stays flat).

Half the mutations are libFuzzer's byte mutations, half `mutator.mutate` (structure-aware),
through atheris's custom-mutator hook.

A finding raises (libFuzzer writes crash-<sha1> and stops) unless FXC_FUZZ_FINDINGS names a
folder: then each distinct finding (by signature) is written there once, as
<key>.input and <key>.txt, and the campaign goes on.
"""

from __future__ import annotations

import atexit
import os
import pkgutil
import random
import sys
from pathlib import Path

import atheris

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE.parents[1]))
_SKIP = ("fxc.render", "fxc.preview", "fxc.compare")

with atheris.instrument_imports(include=["fxc"]):
    import fxc

    for _info in pkgutil.walk_packages(fxc.__path__, "fxc."):
        if not _info.name.startswith(_SKIP):
            __import__(_info.name)

from fuzzing import harness, mutator  # noqa: E402 - after the instrumented imports

SUPPORT = [HERE.parent / "data" / "programmable" / "shaders",
           HERE.parent / "data" / "programmable" / "textures",
           HERE.parent / "data" / "lenient" / "images",
           HERE.parent / "data" / "lenient" / "textures"]
FINDINGS = os.environ.get("FXC_FUZZ_FINDINGS")
_seen: set[str] = set()
_count = [0]
SANDBOX: harness.Sandbox | None = None


class FuzzFinding(Exception):
    """A broken property (atheris reports it as a crash)."""


def _sandbox() -> harness.Sandbox:
    global SANDBOX
    if SANDBOX is None:
        SANDBOX = harness.Sandbox(support=[p for p in SUPPORT if p.is_dir()])
    return SANDBOX


TREE_CHANGED = 18  # exit status: fxc's sources changed under the running fuzzer
_WATCHED = [HERE.parents[1] / d for d in ("fxc", "templates", "profiles")]


def _fingerprint() -> tuple:
    """(path, mtime) of every source fxc runs from: Python modules and the templates and
    profiles it reads at run time."""
    return tuple(sorted((str(p), p.stat().st_mtime_ns) for d in _WATCHED for p in d.rglob("*")
                        if p.suffix in (".py", ".j2", ".toml", ".glsl") and p.is_file()))


_START = _fingerprint()


def test_one_input(data: bytes) -> None:
    sb = _sandbox()
    sb.put(data)
    _count[0] += 1
    if _count[0] % 500 == 0:
        from fxc import glslang

        glslang.clear_cache()
    if _count[0] % 200 == 0 and _fingerprint() != _START:
        # a shared working tree edited while we run: the modules in memory and the
        # templates on disk disagree, and every input would be a false finding.
        # bench/fuzz.py restarts the run (same corpus folder) on the new code.
        sys.stderr.write("TREE CHANGED: fxc's sources changed; exiting to be restarted\n")
        sys.stderr.flush()
        os._exit(TREE_CHANGED)
    finding = harness.run_in_process(sb)
    if finding is None:
        return
    if not FINDINGS:
        raise FuzzFinding(f"{finding.signature}\n{finding.detail}")
    key = finding.key()
    if key in _seen:
        return
    _seen.add(key)
    folder = Path(FINDINGS)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{key}.input").write_bytes(data)
    (folder / f"{key}.txt").write_text(f"{finding.kind}\n{finding.signature}\n\n"
                                       f"{finding.detail}\n", encoding="utf-8")
    sys.stderr.write(f"FINDING {key}: {finding.signature}\n")


def custom_mutator(data: bytes, max_size: int, seed: int) -> bytes:
    rng = random.Random(seed)
    if rng.random() < 0.5:
        out = mutator.mutate(data, rng, ops=rng.randint(1, 2))
        if len(out) <= max_size:
            return out
    return atheris.Mutate(data, max_size)


SELF_CHECK = HERE.parents[1] / "examples" / "spheres-1.4.1.dae"
SELF_CHECK_FAILED = 17  # exit status: fxc fails on a known-good document before fuzzing


def self_check() -> None:
    """A known-good document must pass before fuzzing: a checkout caught mid-edit (one
    module changed, another not yet) would make every input a finding and the campaign
    worthless. Exit SELF_CHECK_FAILED so bench/fuzz.py waits and starts again."""
    sb = harness.Sandbox()
    try:
        sb.put(SELF_CHECK.read_bytes())
        finding = harness.run_in_process(sb)
    finally:
        sb.remove()
    if finding is not None:
        sys.stderr.write(f"SELF-CHECK FAILED on {SELF_CHECK.name}: {finding.signature}\n"
                         f"{finding.detail}\n")
        sys.exit(SELF_CHECK_FAILED)


def main() -> None:
    self_check()
    atheris.Setup(sys.argv, test_one_input, custom_mutator=custom_mutator)
    atexit.register(lambda: SANDBOX is not None and SANDBOX.remove())
    atheris.Fuzz()


if __name__ == "__main__":
    main()
