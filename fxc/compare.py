"""Image comparison for render tests: thresholds named by what they threshold, in one place.

Images are uint8 arrays (height, width, 3 or 4), row 0 = top; only RGB is compared (the
previews' alpha carries nothing, see `fxc.render.scene`).

Two measures:

- `max_channel_diff_exceeding(a, b, channel_tol)`: how many pixels have some RGB channel
  differing by more than `channel_tol` (0-255). Cheap, exact, and what catches a wrong
  colour, a missing highlight or a wrong wrap mode.
- `mean_flip(a, b)`: the mean of NVIDIA's FLIP perceptual error map (0 = identical, 1 =
  as different as can be), from the `flip-evaluator` package. FLIP costs about 40 ms per
  64 x 64 pair, so `compare` computes it only when some pixel is beyond the channel
  tolerance. Where the package is missing, a documented substitute is used: the mean CIE76
  colour difference (Delta E*ab of the sRGB values taken as display-referred) divided by
  100, clipped to 1; `FLIP_AVAILABLE` says which one ran.

A `Tolerance` says when two pictures are "the same": at most `max_failing` of the pixels
beyond `channel`, and if any pixel is beyond it, mean FLIP at most `max_mean_flip` (a few
outlying pixels are accepted only when the picture as a whole is perceptually the same).
"Clearly different" is the reverse: at least `min_failing` of the pixels beyond `channel`.
The tolerances the tests use are the constants below, with the reason for each value.
On failure `assert_same` / `assert_different` write the expected, the actual and a
magnified difference image next to the test's output and name them in the message.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

try:  # pragma: no cover - which branch runs depends on the installation
    import flip_evaluator as _flip

    FLIP_AVAILABLE = True
except ImportError:  # pragma: no cover
    _flip = None
    FLIP_AVAILABLE = False

DIFF_GAIN = 8  # the difference image shows |a - b| * DIFF_GAIN
DIFF_MIN_SIZE = 256  # small images are scaled up (nearest) to at least this for looking


@dataclass(frozen=True)
class Tolerance:
    name: str
    channel: int  # a pixel fails when some RGB channel differs by more than this (0-255)
    max_failing: float = 0.0  # fraction of pixels that may fail ("same")
    max_mean_flip: float = 0.0  # mean FLIP allowed when some pixel fails ("same")
    min_failing: float = 0.0  # fraction of pixels that must fail ("clearly different")
    why: str = ""


#: A backend against its own golden image (same driver, same scene).
GOLDEN = Tolerance(
    "golden", channel=4, max_failing=0.005, max_mean_flip=0.01,
    why="Mesa renders these bit-exactly run to run; 4/255 and 0.5% of the pixels leave room "
        "for another Mesa/LLVM version's rounding, not for a changed colour or highlight")
#: Two backends against each other (same scene, same material, different API/shaders).
BACKENDS = Tolerance(
    "backends", channel=8, max_failing=0.005, max_mean_flip=0.01,
    why="measured over every example and conformance-suite material at 64x64: osmesa "
        "matches gl exactly, gles2 within 2/255, vulkan within 4/255 but for one pixel at "
        "9 (texture LOD selection, SPIR-V vs GLSL arithmetic); 8/255 with 0.5% outliers "
        "allowed, if perceptually negligible, is still far below a visible change")
#: Two materials the suite says must look the same, on one backend.
PAIR_EQUAL = Tolerance(
    "pair_equal", channel=5, max_failing=0.002, max_mean_flip=0.01,
    why="the suite's own max_difference is 5 (on 0-255); the two sides differ only in how "
        "a value is spelled, so they should render (nearly) bit-identically")
#: Two materials the suite says must differ, on one backend.
PAIR_DIFFERENT = Tolerance(
    "pair_different", channel=16, min_failing=0.01,
    why="16/255 is four times the backends' noise; 1% of the frame (41 pixels at 64x64) is "
        "a visible patch, the least a 'must differ' judgement should mean")

TOLERANCES = {t.name: t for t in (GOLDEN, BACKENDS, PAIR_EQUAL, PAIR_DIFFERENT)}


@dataclass(frozen=True)
class Comparison:
    tolerance: Tolerance
    pixels: int
    failing: int
    max_diff: int
    mean_flip: float | None  # None when not computed (no pixel beyond the tolerance)

    @property
    def failing_fraction(self) -> float:
        return self.failing / self.pixels if self.pixels else 0.0

    @property
    def same(self) -> bool:
        t = self.tolerance
        if self.failing == 0:
            return True
        return self.failing_fraction <= t.max_failing and (self.mean_flip or 0.0) <= \
            t.max_mean_flip

    @property
    def clearly_different(self) -> bool:
        return self.failing > 0 and self.failing_fraction >= self.tolerance.min_failing

    def describe(self) -> str:
        flip = "not computed" if self.mean_flip is None else f"{self.mean_flip:.4f}"
        return (f"{self.failing} of {self.pixels} pixels ({100 * self.failing_fraction:.2f}%) "
                f"differ by more than {self.tolerance.channel}/255 (max {self.max_diff}); "
                f"mean FLIP {flip} [tolerance {self.tolerance.name}: {self.tolerance.why}]")


def _rgb(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 3 or a.shape[2] < 3:
        raise ValueError(f"expected an (h, w, 3|4) image, got shape {a.shape}")
    return a[..., :3].astype(np.int16)


def _check_shapes(a: np.ndarray, b: np.ndarray) -> None:
    if a.shape[:2] != b.shape[:2]:
        raise ValueError(f"image sizes differ: {a.shape[:2]} vs {b.shape[:2]}")


def max_channel_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per pixel, the largest RGB channel difference (0-255), shape (h, w)."""
    _check_shapes(a, b)
    return np.abs(_rgb(a) - _rgb(b)).max(axis=-1)


def max_channel_diff_exceeding(a: np.ndarray, b: np.ndarray, channel_tol: int) -> int:
    """The number of pixels whose largest RGB channel difference exceeds `channel_tol`."""
    return int((max_channel_diff(a, b) > channel_tol).sum())


def mean_flip(a: np.ndarray, b: np.ndarray) -> float:
    """Mean FLIP error of `b` against reference `a` (LDR, sRGB), or the substitute."""
    _check_shapes(a, b)
    ref = (_rgb(a) / 255.0).astype(np.float32)
    test = (_rgb(b) / 255.0).astype(np.float32)
    if _flip is not None:
        _map, mean, _params = _flip.evaluate(ref, test, "LDR", applyMagma=False)
        return float(mean)
    return mean_delta_e(ref, test) / 100.0


def mean_delta_e(ref: np.ndarray, test: np.ndarray) -> float:
    """Mean CIE76 Delta E*ab of two float RGB images in [0, 1] (the FLIP substitute)."""
    return float(np.minimum(np.linalg.norm(_lab(ref) - _lab(test), axis=-1), 100.0).mean())


def _lab(rgb: np.ndarray) -> np.ndarray:
    c = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    m = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722],
                  [0.0193, 0.1192, 0.9505]])
    xyz = c @ m.T / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]),
                     200 * (f[..., 1] - f[..., 2])], axis=-1)


def compare(a: np.ndarray, b: np.ndarray, tol: Tolerance, *, flip: bool | None = None
            ) -> Comparison:
    """Measure `b` against `a` under `tol`. FLIP runs when some pixel fails (or `flip`)."""
    d = max_channel_diff(a, b)
    failing = int((d > tol.channel).sum())
    need = failing > 0 if flip is None else flip
    return Comparison(tol, int(d.size), failing, int(d.max()) if d.size else 0,
                      mean_flip(a, b) if need else None)


# --------------------------------------------------------------------------- failures


def difference_image(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| * DIFF_GAIN as RGB, scaled up (nearest) so a small image can be looked at."""
    d = np.clip(np.abs(_rgb(a) - _rgb(b)) * DIFF_GAIN, 0, 255).astype(np.uint8)
    return _enlarged(d)


def _enlarged(img: np.ndarray) -> np.ndarray:
    h, w = img.shape[:2]
    k = max(1, -(-DIFF_MIN_SIZE // max(h, w)))
    return np.repeat(np.repeat(img, k, axis=0), k, axis=1) if k > 1 else img


def write_failure_images(expected: np.ndarray, actual: np.ndarray, out_dir: Path | str,
                         name: str) -> tuple[Path, Path, Path]:
    """`<name>.expected.png`, `<name>.actual.png`, `<name>.diff.png` in `out_dir`."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = (out / f"{name}.expected.png", out / f"{name}.actual.png", out / f"{name}.diff.png")
    for path, img in zip(paths, (_enlarged(_rgb(expected).astype(np.uint8)),
                                 _enlarged(_rgb(actual).astype(np.uint8)),
                                 difference_image(expected, actual))):
        Image.fromarray(np.ascontiguousarray(img)).save(path)
    return paths


def assert_same(actual: np.ndarray, expected: np.ndarray, tol: Tolerance, out_dir: Path | str,
                name: str, what: str = "") -> Comparison:
    """Raise AssertionError (naming the images written) unless the two are the same."""
    c = compare(expected, actual, tol)
    if not c.same:
        paths = write_failure_images(expected, actual, out_dir, name)
        raise AssertionError(f"{what or name}: images differ: {c.describe()}\n  expected: "
                             f"{paths[0]}\n  actual:   {paths[1]}\n  diff x{DIFF_GAIN}:  "
                             f"{paths[2]}")
    return c


def assert_different(actual: np.ndarray, other: np.ndarray, tol: Tolerance,
                     out_dir: Path | str, name: str, what: str = "") -> Comparison:
    """Raise AssertionError (naming the images written) unless the two clearly differ."""
    c = compare(other, actual, tol, flip=False)
    if not c.clearly_different:
        paths = write_failure_images(other, actual, out_dir, name)
        raise AssertionError(f"{what or name}: images should differ but do not: "
                             f"{c.describe()}; at least {100 * tol.min_failing:.1f}% needed"
                             f"\n  other:  {paths[0]}\n  actual: {paths[1]}\n  diff x"
                             f"{DIFF_GAIN}: {paths[2]}")
    return c
