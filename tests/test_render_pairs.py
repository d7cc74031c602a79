"""The conformance suite's render equivalences (the carried corpus's `pairs.tsv`), on the
preview sphere, on every backend.

For each row, the case and its reference are compared material by material — the
materials each scene instantiates, in document order, as tests/test_corpus_pairs.py
decides — on the same backend: `equal` rows must be the same under
`fxc.compare.PAIR_EQUAL` for every material, `different` rows clearly different under
`fxc.compare.PAIR_DIFFERENT` for at least one (a case usually draws a second, unchanged
object beside the one it tests). The previews are the 64 x 64 ones of
test_render_agreement.py, rendered once per session.

Where the expected answer is not the suite's (docs/conformance.md lists and explains
every such row), the test says so by name:

- the suite's errata (test_corpus_pairs.ERRATA, 8 rows): the documents declare another
  opaque mode than their names, and fxc follows the document, so these `equal` rows
  render different — what the suite's own README says a correct reader does;
- DEPARTURES (4 rows): the diffuse-alpha rows, which fxc renders equal by decision.

Every other row (242 of 254) renders as pairs.tsv says, on every backend; with the
errata that is 250 of 254 rows right. test_only_the_named_rows_depart_from_the_suite
counts them.
"""

from __future__ import annotations

import pytest

from corpus import case_document, corpus_dir, pairs
from factories import image, material, sampler, texture
from fxc.compare import PAIR_DIFFERENT, PAIR_EQUAL, compare, write_failure_images
from fxc.model import DEFAULT_SAMPLER_STATES, SamplerStates
from fxc.preview import render_items
from fxc.render import BACKENDS
from test_corpus_pairs import DIFFUSE_ALPHA, ERRATA
from test_render_agreement import ROOT, _safe, cts_previews

OUTPUT = ROOT / "tests" / "_output" / "test_render_pairs"

_DIFFUSE_ALPHA = ("equal", "departure (docs/conformance.md): the two differ only in the "
                  "diffuse colour's alpha (0.5 vs 1), and fxc never lets diffuse alpha "
                  "affect opacity, <transparent> declared or not — real exporters write "
                  "diffuse alpha 0 on opaque materials, others write <transparent> on "
                  "every material, and collada-fx.md §4's formulas never read it")
#: Rows fxc renders otherwise than the suite says, by decision: (case folder, reference
#: name) -> (what fxc renders, why).
DEPARTURES = {key: _DIFFUSE_ALPHA for key in DIFFUSE_ALPHA}
_ERRATUM = ("different", "suite erratum: the document declares another opaque mode than "
            "its name (corpus README); fxc follows the document")

ROWS = pairs()


def _id(row: dict) -> str:
    return f"{row['case_local_path'].split('StandardDataSets/')[-1]}~{row['reference_case_name_X']}"


def _key(row: dict) -> tuple[str, str]:
    return row["case_local_path"].rstrip("/").split("/")[-1], row["reference_case_name_X"]


def _is_erratum(row: dict) -> bool:
    """One of the 8 `equal` rows the suite's errata break (corpus README). The `different`
    rows of the same cases hold either way and are the suite's judgements."""
    return (_key(row)[0] in ERRATA and "1_5" in row["case_local_path"]
            and row["compare"] == "equal")


def expected_verdict(row: dict) -> tuple[str, str]:
    """(equal | different, why) for a row: the suite's, or the named departure."""
    key = _key(row)
    if key in DEPARTURES:
        return DEPARTURES[key]
    if _is_erratum(row):
        return _ERRATUM
    return row["compare"], "the suite's judgement"


def _source(case_dir: str) -> str:
    return case_document(case_dir).resolve().relative_to(corpus_dir().resolve()).as_posix()


def test_only_the_named_rows_depart_from_the_suite() -> None:
    """250 of the 254 rows come out as they should: 242 as pairs.tsv says, the 8 errata
    as their documents say; the 4 diffuse-alpha rows are fxc's named departures."""
    assert set(DEPARTURES) <= {_key(r) for r in ROWS}, set(DEPARTURES) - {_key(r) for r in ROWS}
    as_suite = [r for r in ROWS if expected_verdict(r)[0] == r["compare"]]
    errata = [r for r in ROWS if _is_erratum(r)]
    departures = [r for r in ROWS if _key(r) in DEPARTURES]
    assert len(ROWS) == 254
    assert len(errata) == 8 and all(r["compare"] == "equal" for r in errata)
    assert len(departures) == 4 and all(r["compare"] == "different" for r in departures)
    assert len(as_suite) == 242, len(as_suite)
    assert {id(r) for r in ROWS} - {id(r) for r in as_suite} == {
        id(r) for r in errata + departures}
    print(f"pairs.tsv: {len(as_suite)} rows as the suite says, {len(errata)} errata as "
          f"the documents say, {len(departures)} departures (docs/conformance.md)")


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


WRAP_MODES = ("WRAP", "MIRROR", "CLAMP", "BORDER")


def _set0_material(id_: str, wrap_s: str, wrap_t: str):
    states = SamplerStates(**{**DEFAULT_SAMPLER_STATES.__dict__, "wrap_s": wrap_s,
                              "wrap_t": wrap_t, "border_color": (1.0, 1.0, 1.0, 1.0)})
    checker = image("checker", "examples/textures/checker.png")
    return material("constant", id_=id_, extra={"emission": texture(
        "emission", sampler(f"{id_}-s", img=checker, states=states), input_set=0)})


def test_wrap_modes_show_on_texcoord_set_0() -> None:
    """Set 0 leaves [0, 1] on both axes (docs/preview.md), so WRAP, MIRROR, CLAMP and
    BORDER render four clearly different spheres on every backend, and a wrap_t of its
    own (the CTS `wrap_clamp` case) shows in the upper half, where v > 1."""
    mats = [_set0_material(m, m, m) for m in WRAP_MODES]
    mats.append(_set0_material("WRAP_CLAMP", "WRAP", "CLAMP"))
    rendered, diags = render_items([("set0.dae", "1.5.0", mats, [])], ROOT, list(BACKENDS),
                                   64)
    assert not [d for d in diags if d.severity == "error"], [d.format() for d in diags]
    by = {(r.material, r.backend): r.image for r in rendered}
    for b in BACKENDS:
        for i, m in enumerate(WRAP_MODES):
            for n in WRAP_MODES[i + 1:]:
                if b == "gles2" and (m, n) == ("CLAMP", "BORDER"):
                    continue  # ES 2.0 has no CLAMP_TO_BORDER: CLAMP, with warning FXC111
                c = compare(by[m, b], by[n, b], PAIR_DIFFERENT)
                assert c.clearly_different, (b, m, n, c.describe())
        upper, lower = slice(0, 28), slice(36, 64)  # rows above / below the equator
        wrap, mixed = by["WRAP", b], by["WRAP_CLAMP", b]
        assert compare(wrap[upper], mixed[upper], PAIR_DIFFERENT).clearly_different, b
        assert compare(wrap[lower], mixed[lower], PAIR_EQUAL).same, b
