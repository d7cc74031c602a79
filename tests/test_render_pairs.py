"""The conformance suite's render equivalences (`../shared/corpus/pairs.tsv`), on the
preview sphere, on every backend.

For each row, the case and its reference are compared material by material — the
materials each scene instantiates, in document order, as tests/test_corpus_pairs.py
decides — on the same backend: `equal` rows must be the same under
`fxc.compare.PAIR_EQUAL` for every material, `different` rows clearly different under
`fxc.compare.PAIR_DIFFERENT` for at least one (a case usually draws a second, unchanged
object beside the one it tests). The previews are the 64 x 64 ones of
test_render_agreement.py, rendered once per session.

Where the expected answer is not the suite's:

- the suite's errata and the unbound-texcoord rows (test_corpus_pairs.ERRATA,
  UNBOUND_TEXCOORD): the document's behaviour is asserted, as the static test does;
- SPHERE rows, which cannot hold on fxc's sphere, each with the reason: the renders are
  asserted to come out the way the reason says.
"""

from __future__ import annotations

import pytest

from corpus import case_document, corpus_dir, pairs
from fxc.compare import PAIR_DIFFERENT, PAIR_EQUAL, compare, write_failure_images
from fxc.render import BACKENDS
from test_corpus_pairs import ERRATA, UNBOUND_TEXCOORD
from test_render_agreement import ROOT, _safe, cts_previews

OUTPUT = ROOT / "tests" / "_output" / "test_render_pairs"

_WRAP_T = ("equal", "the two differ only in wrap_t (WRAP vs CLAMP); texcoord set 0 of the "
           "sphere keeps v inside [0, 1] (docs/preview.md), so t's wrap mode never shows")
_FILTER = ("different", "1.4.1's default filters (NONE: nearest, no mipmaps) against "
           "LINEAR_MIPMAP_LINEAR; fxc honours both, and a 300x300 image minified onto a "
           "64x64 sphere aliases visibly with nearest sampling; the suite's 512x512 torus "
           "hid it")
_DIFFUSE_ALPHA = ("equal", "the two differ only in the diffuse colour's alpha (0.5 vs 1); "
                  "collada-fx.md §4's colour and transparency formulas never read it (only "
                  "<transparent>/<transparency> make a material transparent), so the renders "
                  "are equal")
#: Rows that cannot hold on the sphere: (case folder, reference name) -> (what the sphere
#: shows instead, why).
SPHERE = {
    ("wrap_clamp", "_reference_wrap"): _WRAP_T,
    ("singleImage", "_reference_oneImage"): _FILTER,
    ("imageDiffDir", "_reference_oneImage"): _FILTER,
    ("2Images", "_reference_twoImages"): _FILTER,
    ("2ImagesDiffDir", "_reference_twoImages"): _FILTER,
    ("alpha", "_reference_alpha"): _DIFFUSE_ALPHA,
}

ROWS = pairs()


def _id(row: dict) -> str:
    return f"{row['case_local_path'].split('StandardDataSets/')[-1]}~{row['reference_case_name_X']}"


def expected_verdict(row: dict) -> tuple[str, str]:
    """(equal | different, why) for a row: the suite's, or the documented exception."""
    case = row["case_local_path"].rstrip("/").split("/")[-1]
    key = (case, row["reference_case_name_X"])
    if key in SPHERE:
        return SPHERE[key]
    if key in UNBOUND_TEXCOORD:
        return "different", "texcoord TEX1 is unbound, so set 0 is read (FXC035); the " \
                            "reference binds set 1 (test_corpus_pairs.UNBOUND_TEXCOORD)"
    if case in ERRATA and "1_5" in row["case_local_path"]:
        return "different", "suite erratum: the document declares another opaque mode than " \
                            "its name (corpus README); fxc follows the document"
    return row["compare"], "the suite's judgement"


def _source(case_dir: str) -> str:
    return case_document(case_dir).resolve().relative_to(corpus_dir().resolve()).as_posix()


def test_sphere_exceptions_name_existing_rows() -> None:
    keys = {(r["case_local_path"].rstrip("/").split("/")[-1], r["reference_case_name_X"])
            for r in ROWS}
    assert set(SPHERE) <= keys, set(SPHERE) - keys


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("row", ROWS, ids=[_id(r) for r in ROWS])
def test_pair_renders(row: dict, backend: str) -> None:
    p = cts_previews()
    a, b = _source(row["case_local_path"]), _source(row["reference_case_local_path"])
    ia, ib = p.drawn(a), p.drawn(b)
    verdict, why = expected_verdict(row)
    assert len(ia) == len(ib), f"{a} draws {len(ia)} materials, {b} draws {len(ib)}"
    results = []
    for i, j in zip(ia, ib):
        x, y = p.images[(a, i, backend)], p.images[(b, j, backend)]
        assert x is not None and y is not None, (a, i, b, j, backend, "not rendered")
        tol = PAIR_EQUAL if verdict == "equal" else PAIR_DIFFERENT
        results.append((compare(y, x, tol, flip=None if verdict == "equal" else False), x, y))
    if verdict == "equal":
        bad = [(c, x, y) for c, x, y in results if not c.same]
    else:
        bad = [] if any(c.clearly_different for c, _x, _y in results) else results
    if bad:
        c, x, y = bad[0]
        name = f"{_safe(_id(row))}.{backend}"
        paths = write_failure_images(y, x, OUTPUT, name)
        pytest.fail(f"{a} vs {b} on {backend}: expected {verdict} ({why}); {c.describe()}"
                    f"\n  reference: {paths[0]}\n  case:      {paths[1]}\n  diff:      "
                    f"{paths[2]}")
