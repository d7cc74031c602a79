"""Benchmark: `fxc preview --out-dir` of a material library, cold and again.

On a generated library (bench/library.py, seeded; every material its own effect, 30%
textured from eight shared images), measured in this run, round by round (each round a
copy of the library and a new folder of its own):
(cold)    the batch into an empty folder: every image drawn;
(again)   the same command again, nothing changed: every image stands (fxc.preview_reuse);
(edited)  one of the eight images edited, then the batch: only its materials drawn;
(inspect) `fxc inspect` of the library: the parse-and-resolve floor.
It prints the median seconds of each row, its ratio to (cold) and to (inspect), the peak
memory of the largest process, and how many images each batch drew. Not a test.

Run: `.venv/bin/python bench/preview_bench.py [--materials N] [--backend B ...] [--times N]`
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
from build_bench import FXC, _env, measure, row, warm_bytecode  # noqa: E402
from library import write_library  # noqa: E402
from PIL import Image, ImageOps  # noqa: E402


def _edit(image: Path) -> None:
    """The image's colours inverted in place, as an artist's edit would leave it."""
    with Image.open(image) as im:
        edited = ImageOps.invert(im.convert("RGB"))
    edited.save(image)


def _preview(doc: Path, out: Path, backends: list[str], size: int) -> list[str]:
    return [*FXC, "preview", str(doc), "--out-dir", str(out), "--size", str(size),
            *[a for b in backends for a in ("--backend", b)]]


def _summary(argv: list[str], cwd: Path) -> str:
    """The batch's own line: `index.json (N previews: D drawn, U unchanged)`."""
    r = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, env=_env(),
                       check=False)
    return r.stdout.strip().rpartition("(")[2].rstrip(")")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--materials", type=int, default=500)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--backend", action="append", help="default: all four")
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--times", type=int, default=3, help="rounds (median)")
    args = ap.parse_args()
    backends = args.backend or ["gl", "osmesa", "gles2", "vulkan"]
    warm_bytecode()
    runs: dict[str, list[dict]] = {"cold": [], "again": [], "edited": [], "inspect": []}
    with tempfile.TemporaryDirectory(prefix="fxc-preview-bench-") as tmp:
        base = Path(tmp) / "library"
        write_library(base, args.materials, args.seed)
        doc = base / "library.dae"
        for k in range(args.times + 1):  # the last round: the counts, not timed
            lib = Path(tmp) / f"lib{k}"
            shutil.copytree(base, lib)
            out = Path(tmp) / f"out{k}"
            argv = _preview(lib / doc.name, out, backends, args.size)
            image = sorted((lib / "textures").iterdir())[0]
            if k == args.times:
                counts = {"cold": _summary(argv, lib), "again": _summary(argv, lib)}
                _edit(image)
                counts["edited"] = _summary(argv, lib)
                break
            runs["cold"].append(measure([argv], lib))
            runs["again"].append(measure([argv], lib))
            _edit(image)
            runs["edited"].append(measure([argv], lib))
            runs["inspect"].append(measure([[*FXC, "inspect", str(lib / doc.name)]], lib))
    rows = {name: {"seconds": statistics.median(r["seconds"] for r in rs),
                   "peak_kib": max(r["peak_kib"] for r in rs),
                   "rc": max(r["rc"] for r in rs),
                   "steals": [r.get("steal") for r in rs]} for name, rs in runs.items()}
    print(f"== library: {args.materials} materials, backends {', '.join(backends)}, "
          f"{args.size} px; median of {args.times} ==")
    print(row("(inspect) fxc inspect (the floor)", rows["inspect"]))
    print(row("(cold) fxc preview --out-dir, empty folder", rows["cold"], rows["inspect"]))
    for name, label in (("again", "(again) the same, nothing changed"),
                        ("edited", "(edited) one of 8 images edited")):
        print(row(label, rows[name], rows["inspect"]) +
              f"  {rows[name]['seconds'] / rows['cold']['seconds']:.3f}x cold")
    for name in ("cold", "again", "edited"):
        print(f"  {name}: {counts[name]}")


if __name__ == "__main__":
    main()
