#!/usr/bin/env python3
"""Regenerate examples/textures/*.png, byte for byte the same on every run.

checker.png: 64x64 RGB, an 8x8 board of 8-pixel squares, warm brick red and pale stone;
the top-left square is red. Written without timestamps or other chunks that vary.
"""

from __future__ import annotations

import sys
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "examples" / "textures"

SIZE = 64
SQUARES = 8
RED = (178, 34, 34)
STONE = (230, 224, 208)


def checker() -> Image.Image:
    cell = SIZE // SQUARES
    img = Image.new("RGB", (SIZE, SIZE))
    img.putdata(
        [
            RED if ((x // cell) + (y // cell)) % 2 == 0 else STONE
            for y in range(SIZE)
            for x in range(SIZE)
        ]
    )
    return img


def save_checker(path: Path) -> None:
    checker().save(path, format="PNG", optimize=False, compress_level=9)


def main() -> int:
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "checker.png"
    save_checker(path)
    print(path.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    sys.exit(main())
