"""Images for the preview: decoded by Pillow, made power-of-two, mipmapped, or a placeholder.

Every backend uploads exactly the texels made here (the same mip chain, computed on the
CPU) so that the backends agree: no glGenerateMipmap on one and vkCmdBlitImage on another.

- Formats: whatever Pillow reads (PNG, JPEG, TGA, BMP, GIF, TIFF, DDS, ...), converted to
  8-bit RGBA, display-referred (no sRGB decoding, see `fxc.render.scene`).
- Orientation: the returned level data is **bottom-up** (first row = the image's bottom
  row), because texture coordinate v = 0 addresses the first row in memory on OpenGL and
  on Vulkan alike, and COLLADA, like OpenGL, puts v = 0 at the bottom of the image.
- Size: OpenGL ES 2.0 allows REPEAT/MIRRORED_REPEAT and mipmaps only on power-of-two
  textures, so every image is resampled to the nearest power of two per axis (at most
  2048), on every backend, with an info diagnostic. Most conformance-suite images are
  300 x 300.
- Mipmaps: the full chain down to 1 x 1, each level a box filter of the previous one.
- A missing, unreadable or undecodable image becomes a magenta/black checker (32 x 32
  texels in 4 x 4 squares) and a warning: loud on the sphere, never a crash.
"""

from __future__ import annotations

import hashlib
import io
import re
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np
from PIL import Image, UnidentifiedImageError

from ..diagnostics import make
from ..limits import Limits
from ..limits import current as current_limits
from ..model import Diagnostic

MAX_SIZE = 2048
PLACEHOLDER_SIZE = 32
PLACEHOLDER_SQUARE = 4
PLACEHOLDER_COLORS = ((255, 0, 255, 255), (0, 0, 0, 255))
_ARCHIVES = (".zae", ".zip")


@dataclass(frozen=True, eq=False)
class TextureData:
    """RGBA8 texels of a mip chain, level 0 first, each level bottom-up rows."""

    key: str  # what backends cache uploads by: the content's hash, or "placeholder"
    levels: tuple[bytes, ...]
    sizes: tuple[tuple[int, int], ...]  # (width, height) per level
    source: str | None  # the path it came from, relative to the asset root
    placeholder: bool = False

    @property
    def width(self) -> int:
        return self.sizes[0][0]

    @property
    def height(self) -> int:
        return self.sizes[0][1]


def nearest_power_of_two(n: int) -> int:
    """The power of two closest to n (ties go up), at least 1 and at most MAX_SIZE."""
    if n <= 1:
        return 1
    low = 1 << (n.bit_length() - 1)
    high = low << 1
    return min(MAX_SIZE, low if n - low < high - n else high)


def mip_chain(img: Image.Image) -> tuple[tuple[bytes, ...], tuple[tuple[int, int], ...]]:
    """Level data (bottom-up rows) and sizes of the full chain of an RGBA image."""
    levels, sizes = [], []
    level = img
    while True:
        levels.append(level.transpose(Image.Transpose.FLIP_TOP_BOTTOM).tobytes())
        sizes.append(level.size)
        w, h = level.size
        if w == 1 and h == 1:
            break
        level = level.resize((max(1, w // 2), max(1, h // 2)), Image.Resampling.BOX)
    return tuple(levels), tuple(sizes)


def placeholder() -> TextureData:
    """The texture shown where an image is missing: a magenta/black checker."""
    global _PLACEHOLDER
    if _PLACEHOLDER is None:
        img = Image.new("RGBA", (PLACEHOLDER_SIZE, PLACEHOLDER_SIZE))
        px = img.load()
        for y in range(PLACEHOLDER_SIZE):
            for x in range(PLACEHOLDER_SIZE):
                px[x, y] = PLACEHOLDER_COLORS[(x // PLACEHOLDER_SQUARE +
                                               y // PLACEHOLDER_SQUARE) % 2]
        levels, sizes = mip_chain(img)
        _PLACEHOLDER = TextureData("placeholder", levels, sizes, None, placeholder=True)
    return _PLACEHOLDER


_PLACEHOLDER: TextureData | None = None


class TooLarge(OSError):
    """An image (or the archive holding it) beyond a limit of fxc.limits: not read."""


def read_asset(root: Path, rel: str, max_bytes: int | None = None) -> bytes:
    """The bytes of `rel` (relative to the asset root), walking into .zae/.zip archives.

    The size is checked before anything is read (`max_bytes`, default the image_bytes
    limit): a 3 GB file behind a material is refused, not loaded. Archive member names are
    normalised by fxc.document's one function, so `./tex/a.png` is the member that inspect
    reported as `tex/a.png`, and an archive with two members of one normal name is refused.
    Raises OSError (FileNotFoundError, PermissionError, TooLarge) or zipfile.BadZipFile.
    """
    lim = current_limits()
    limit = max_bytes or lim.image_bytes
    parts = PurePosixPath(rel).parts
    if not parts or any(p == ".." for p in parts) or PurePosixPath(rel).is_absolute():
        raise PermissionError(f"{rel}: not a path inside the asset root")
    root = Path(root)
    plain = root.joinpath(*parts)
    if plain.is_file():
        _check_size(plain.stat().st_size, limit, "image_bytes")
        return plain.read_bytes()
    for i in range(1, len(parts)):
        head = root.joinpath(*parts[:i])
        if head.suffix.lower() in _ARCHIVES and head.is_file():
            _check_size(head.stat().st_size, lim.file_bytes, "file_bytes")
            return _read_member(head.read_bytes(), list(parts[i:]), rel, limit)
    raise FileNotFoundError(f"{rel}: no such file")


def _check_size(size: int, limit: int, name: str) -> None:
    if size > limit:
        from ..document import over

        raise TooLarge(over("the file", size, name, limit))


def _read_member(data: bytes, rest: list[str], rel: str, limit: int) -> bytes:
    from ..document import _Refuse, member_name, open_zip

    try:
        arch = open_zip(data)
        for i in range(len(rest), 0, -1):
            name = member_name("/".join(rest[:i]))
            info = arch.files.get(name or "")
            if info is None:
                continue
            if i == len(rest):
                _check_size(info.file_size, limit, "image_bytes")
                return arch.zf.read(info)
            return _read_member(arch.zf.read(info), rest[i:], rel, limit)
    except _Refuse as exc:
        raise PermissionError(f"{rel}: archive refused: {exc}") from None
    raise FileNotFoundError(f"{rel}: no such archive member")


MAX_PIXELS = Limits().image_pixels  # the default; Limits.image_pixels is the one in force


class TextureLoader:
    """Loads each image once per process (backends keep one loader for a whole run)."""

    def __init__(self) -> None:
        self._cache: dict[tuple[str, str], tuple[TextureData, tuple[Diagnostic, ...]]] = {}

    def load(self, image: dict | None, root: Path, *, sampler: str = "",
             file: str | None = None, square: bool = False
             ) -> tuple[TextureData, list[Diagnostic]]:
        """The texture of a manifest sampler's `image` entry, or the placeholder.

        Diagnostics name the sampler and the image; a cached result repeats them, so that
        every material that uses a missing image says so. `square` (cube faces) resamples
        to the larger side.
        """
        who = f"sampler {sampler}: " if sampler else ""
        if image is None:
            return placeholder(), [make("warning", "FXC201", f"{who}no image; the preview "
                                        "shows the magenta/black placeholder", file=file)]
        label = image.get("id") or image.get("uri") or "?"
        path = image.get("path")
        if not path:
            why = "embedded <hex> data" if image.get("embedded") else "no file path"
            return placeholder(), [make("warning", "FXC201", f"{who}image {label} has {why}, "
                                        "which the preview cannot read; placeholder shown",
                                        file=file)]
        key = (str(root), path, square)
        if key not in self._cache:
            self._cache[key] = self._decode(root, path, label, square)
        tex, diags = self._cache[key]
        return tex, [_named(d, who, file) for d in diags]

    def _decode(self, root: Path, path: str, label: str, square: bool = False
                ) -> tuple[TextureData, tuple[Diagnostic, ...]]:
        try:
            data = read_asset(root, path)
        except TooLarge as exc:
            return placeholder(), (make("warning", "FXC205", f"image {label} ({path}): {exc}; "
                                        "not decoded, the placeholder shown"),)
        except (OSError, zipfile.BadZipFile) as exc:
            reason = "does not exist" if isinstance(exc, FileNotFoundError) else \
                f"cannot be read ({exc})"
            return placeholder(), (make("warning", "FXC200", f"image {label} ({path}) {reason}; "
                                        "the preview shows the magenta/black placeholder"),)
        diags: list[Diagnostic] = []
        pixels = current_limits().image_pixels
        try:
            with warnings.catch_warnings():  # our own limit decides, not Pillow's global one
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                with Image.open(io.BytesIO(data)) as im:
                    w, h = im.size  # from the header: nothing is decoded yet
                    if w * h > pixels:
                        return placeholder(), (make(
                            "warning", "FXC205", f"image {label} ({path}) is {w}x{h}, "
                            f"{w * h} pixels, more than the limit image_pixels={pixels} "
                            "(raise it with --limit image_pixels=...); not decoded, the "
                            "placeholder shown"),)
                    im.load()
                    rgba, deep = to_rgba(im)
        except Image.DecompressionBombError as exc:  # past twice Pillow's own limit
            return placeholder(), (make("warning", "FXC205", f"image {label} ({path}): {exc}; "
                                        "not decoded, the placeholder shown"),)
        except Exception as exc:  # a decoder may raise anything: the batch goes on
            why = "not an image format Pillow reads" if isinstance(
                exc, UnidentifiedImageError) else re.sub(r" at 0x[0-9a-fA-F]+", "",
                                                         f"{type(exc).__name__}: {exc}")
            return placeholder(), (make("warning", "FXC202", f"image {label} ({path}) cannot be "
                                        f"decoded ({why}); placeholder shown"),)
        if deep:
            diags.append(make("info", "FXC204", f"image {label} ({path}) has {deep} samples; "
                              "the preview scales them to 8 bits per channel"))
        w, h = rgba.size
        pw, ph = nearest_power_of_two(w), nearest_power_of_two(h)
        if square:
            pw = ph = max(pw, ph)
        if (pw, ph) != (w, h):
            rgba = rgba.resize((pw, ph), Image.Resampling.LANCZOS)
            diags.append(make("info", "FXC203", f"image {label} ({path}) is {w}x{h}; resampled "
                              f"to {pw}x{ph} for the preview (OpenGL ES 2.0 wraps and mipmaps "
                              "only power-of-two textures)"))
        levels, sizes = mip_chain(rgba)
        digest = hashlib.sha256(levels[0]).hexdigest()[:16]
        return TextureData(f"{digest}-{pw}x{ph}", levels, sizes, path), tuple(diags)


def to_rgba(im: Image.Image) -> tuple[Image.Image, str | None]:
    """`im` as 8-bit RGBA, and the sample format it was scaled from, if any.

    Pillow's `convert` clips 16-bit and float samples instead of scaling them (a 16-bit
    grey PNG turns white), so they are scaled here first.
    """
    mode = im.mode
    if mode.startswith("I;16") or mode == "I":
        a = np.asarray(im).astype(np.int64)
        if mode == "I" and a.max(initial=0) <= 255:
            return Image.fromarray(a.clip(0, 255).astype(np.uint8), "L").convert("RGBA"), None
        a8 = (a.clip(0, 65535) >> 8).astype(np.uint8)
        return Image.fromarray(a8, "L").convert("RGBA"), "16-bit"
    if mode == "F":
        a = np.nan_to_num(np.asarray(im, dtype=np.float64), nan=0.0, posinf=1.0, neginf=0.0)
        a8 = (a.clip(0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        return Image.fromarray(a8, "L").convert("RGBA"), "floating-point"
    return im.convert("RGBA"), None


def _named(d: Diagnostic, who: str, file: str | None) -> Diagnostic:
    return Diagnostic(d.severity, d.code, who + d.message, d.file or file, d.line, d.path)
