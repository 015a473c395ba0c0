"""Fast kernels: piecewise-linear membership tables and the factorised weighted average.

Oracles: each term's own ``membership`` formula (terms.py), ``np.searchsorted``, and a plain
outer-product weighted average written here from those memberships.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fuzzyrled
from fuzzyrled.kernels import (
    BilinearTable,
    FactorisedRuleset,
    PiecewiseLinearTable,
    bilinear_weighted_average,
    locate,
)
from fuzzyrled.model import Ruleset
from fuzzyrled.terms import Gaussian, Points, Trapezoid, Triangle
from fuzzyrled.terms_base import MembershipTerm

PAPER = fuzzyrled.load_builtin("rled_avoidance")
D_TERMS = list(PAPER.inputs["d"].terms.values())
E_TERMS = list(PAPER.inputs["e"].terms.values())


def _probe(table: PiecewiseLinearTable, lo: float, hi: float, n: int = 2001) -> np.ndarray:
    """Random points, every breakpoint, its float neighbours and points far outside."""
    rng = np.random.default_rng(0)
    bp = table.breakpoints
    special = np.concatenate(
        [bp, np.nextafter(bp, -np.inf), np.nextafter(bp, np.inf), [-1e9, 1e9, -0.0]]
    )
    return np.concatenate([rng.uniform(lo, hi, n), special])


def _reference(terms: list[MembershipTerm], x: np.ndarray) -> np.ndarray:
    return np.stack([t.membership(x) for t in terms], axis=-1)


def _outer_average(
    rows: list[MembershipTerm], cols: list[MembershipTerm], w: np.ndarray, f: np.ndarray,
    xr: np.ndarray, xc: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The textbook ``μ_rᵀ F μ_c / μ_rᵀ W μ_c`` from the terms' own memberships."""
    mr, mc = _reference(rows, xr), _reference(cols, xc)
    num = np.einsum("ni,ij,nj->n", mr, f, mc)
    den = np.einsum("ni,ij,nj->n", mr, w, mc)
    return num, den


# ------------------------------------------------------------------ memberships


def test_paper_memberships_match_each_terms_formula_everywhere() -> None:
    for terms, lo, hi in ((D_TERMS, -3.0, 3.0), (E_TERMS, -3.5, 3.5)):
        table = PiecewiseLinearTable.from_terms(terms)
        assert table is not None
        x = _probe(table, lo, hi)
        np.testing.assert_allclose(table.memberships(x), _reference(terms, x), rtol=0, atol=1e-15)


def test_vertical_sides_give_the_step_value_at_the_breakpoint_itself() -> None:
    # CL = trapezoid(-1, -0.4, 0, 0): 1 at d = 0, 0 just above; CR = trapezoid(0, 0, .4, 1)
    table = PiecewiseLinearTable.from_terms([PAPER.inputs["d"].terms[k] for k in ("CL", "CR")])
    assert table is not None
    x = np.array([np.nextafter(0.0, -1.0), 0.0, -0.0, np.nextafter(0.0, 1.0)])
    expected = [[1.0, 0.0], [1.0, 1.0], [1.0, 1.0], [0.0, 1.0]]
    assert table.memberships(x).tolist() == expected


def test_points_with_a_repeated_x_and_heights_are_reproduced() -> None:
    terms = [
        Points(points=[(0, 0.2), (1, 1), (1, 0.4), (3, 0.5)]),
        Triangle(a=0, b=2, c=2, height=0.5),
        Trapezoid(a=0.5, b=1, c=1, d=2.5, height=0.8),
    ]
    table = PiecewiseLinearTable.from_terms(terms)
    assert table is not None
    x = _probe(table, -1.0, 4.0)
    np.testing.assert_allclose(table.memberships(x), _reference(terms, x), rtol=0, atol=1e-15)


def test_curved_or_missing_terms_have_no_table() -> None:
    assert PiecewiseLinearTable.from_terms([Gaussian(mean=0, sigma=1)]) is None
    assert PiecewiseLinearTable.from_terms([]) is None


def _triangles() -> st.SearchStrategy[Triangle]:
    # corners on a 1e-6 grid: sides are vertical or at least 1e-6 wide (a cell narrower than
    # the smallest normal float counts as one point, see PiecewiseLinearTable)
    corner = st.integers(-5_000_000, 5_000_000).map(lambda i: i * 1e-6)
    return st.tuples(corner, corner, corner, st.floats(0.0, 1.0)).filter(
        lambda v: min(v[:3]) < max(v[:3])
    ).map(lambda v: Triangle(a=min(v[:3]), b=sorted(v[:3])[1], c=max(v[:3]), height=v[3]))


@settings(max_examples=150, deadline=None)
@given(st.lists(_triangles(), min_size=1, max_size=6))
def test_random_triangles_match_their_formula(terms: list[Triangle]) -> None:
    table = PiecewiseLinearTable.from_terms(terms)
    assert table is not None
    x = _probe(table, -6.0, 6.0, n=300)
    got, want = table.memberships(x), _reference(list(terms), x)
    assert np.all((got >= 0.0) & (got <= 1.0))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


# ------------------------------------------------------------------ cell location


@pytest.mark.parametrize("n", [1, 5, 63, 64, 1000])
def test_cells_are_searchsorted_right_for_small_and_large_batches(n: int) -> None:
    rng = np.random.default_rng(0)
    bp = np.unique(np.concatenate([rng.uniform(-2, 2, 9), [0.0, 5e-324]]))
    x = rng.uniform(-3, 3, n)
    x[: min(n, bp.size)] = bp[: min(n, bp.size)]
    np.testing.assert_array_equal(locate(bp, x), np.searchsorted(bp, x, side="right"))


def test_many_breakpoints_use_the_binary_search_and_agree() -> None:
    bp = np.linspace(-1, 1, 40)
    x = np.random.default_rng(0).uniform(-2, 2, 500)
    np.testing.assert_array_equal(locate(bp, x), np.searchsorted(bp, x, side="right"))


# ------------------------------------------------------------------ the factorised form


def _random_table(seed: int, zero_cells: bool) -> tuple[BilinearTable, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.1, 1.0, (len(E_TERMS), len(D_TERMS)))
    if zero_cells:  # some term pairs without rules: rows where nothing fires
        w[rng.random(w.shape) < 0.5] = 0.0
    f = w * rng.uniform(-1.0, 1.0, w.shape)
    rows = PiecewiseLinearTable.from_terms(E_TERMS)
    cols = PiecewiseLinearTable.from_terms(D_TERMS)
    assert rows is not None and cols is not None
    return BilinearTable.from_arrays(rows, cols, weights=w, levels=f), w, f


@pytest.mark.parametrize(("seed", "zero_cells"), [(0, False), (1, True), (2, True)])
def test_factorised_average_equals_the_outer_product_form(seed: int, zero_cells: bool) -> None:
    table, w, f = _random_table(seed, zero_cells)
    rng = np.random.default_rng(seed)
    xe = np.concatenate([rng.uniform(-3.5, 3.5, 40_000), table.rows.breakpoints])
    xd = np.concatenate([rng.uniform(-3.0, 3.0, 40_000), table.cols.breakpoints[:5]])
    value, fired = bilinear_weighted_average(table, xe, xd)
    num, den = _outer_average(E_TERMS, D_TERMS, w, f, xe, xd)
    np.testing.assert_array_equal(fired[0], den > 0.0)
    ok = den > 0.0
    np.testing.assert_allclose(value[0][ok], num[ok] / den[ok], rtol=0, atol=1e-12)
    assert np.all(np.isnan(value[0][~fired[0]]))
    if zero_cells:
        assert not fired.all()


def test_weighted_sum_kind_returns_the_numerator() -> None:
    table, w, f = _random_table(3, False)
    summed = BilinearTable.from_arrays(table.rows, table.cols, weights=w, levels=f, kinds=["sum"])
    rng = np.random.default_rng(0)
    xe, xd = rng.uniform(-3, 3, 500), rng.uniform(-3, 3, 500)
    value, _ = bilinear_weighted_average(summed, xe, xd)
    num, _ = _outer_average(E_TERMS, D_TERMS, w, f, xe, xd)
    np.testing.assert_allclose(value[0], num, rtol=0, atol=1e-12)


def test_partition_of_unity_with_unit_weights_has_a_constant_denominator() -> None:
    terms = [
        Trapezoid(a="-inf", b="-inf", c=0, d=1),
        Triangle(a=0, b=1, c=2),
        Trapezoid(a=1, b=2, c="inf", d="inf"),
    ]
    t = PiecewiseLinearTable.from_terms(terms)
    assert t is not None
    table = BilinearTable.from_arrays(t, t, weights=np.ones((3, 3)), levels=np.eye(3))
    assert table.den_kinds == ("constant",)
    # the paper's d terms overlap at d = 0 (CL and CR are both 1): constant per cell only
    paper = FactorisedRuleset.from_ruleset(PAPER)
    assert paper is not None and paper.table.den_kinds == ("cell",)


def test_a_point_gives_the_same_bits_alone_as_inside_any_batch_or_chunk() -> None:
    table, _, _ = _random_table(4, True)
    rng = np.random.default_rng(0)
    xe, xd = rng.uniform(-3, 3, 300), rng.uniform(-3, 3, 300)
    whole, _ = bilinear_weighted_average(table, xe, xd)
    chunked, _ = bilinear_weighted_average(table, xe, xd, chunk=7)
    alone = np.concatenate([bilinear_weighted_average(table, xe[i], xd[i])[0][0] for i in range(5)])
    np.testing.assert_array_equal(whole, chunked)
    np.testing.assert_array_equal(whole[0, :5], alone)


def test_nan_inputs_fire_nothing() -> None:
    fr = FactorisedRuleset.from_ruleset(PAPER)
    assert fr is not None
    value, fired = fr.evaluate(np.array([np.nan, 0.1] * 40), np.array([0.0, np.nan] * 40))
    assert not fired.any() and np.isnan(value).all()


def test_empty_batch_gives_empty_outputs() -> None:
    fr = FactorisedRuleset.from_ruleset(PAPER)
    assert fr is not None
    value, fired = fr.evaluate(np.empty(0), np.empty(0))
    assert value.shape == (1, 0) and fired.shape == (1, 0)


# ------------------------------------------------------------------ from a ruleset


def _minimal(**overrides: object) -> Ruleset:
    data: dict = {
        "name": "t",
        "inputs": {
            "x": {"range": [0, 1], "terms": {
                "lo": {"type": "triangle", "a": 0, "b": 0, "c": 1},
                "hi": {"type": "triangle", "a": 0, "b": 1, "c": 1}}},
            "y": {"range": [0, 1], "terms": {
                "lo": {"type": "triangle", "a": 0, "b": 0, "c": 1},
                "hi": {"type": "triangle", "a": 0, "b": 1, "c": 1}}},
        },
        "outputs": {"z": {"range": [-1, 1], "terms": {
            "neg": {"type": "constant", "value": -1}, "pos": {"type": "constant", "value": 1}}}},
        "operators": {"and": "product"},
        "defuzzifier": "weighted_average",
        "rules": {"list": [
            "if x is lo and y is lo then z is neg",
            "if x is hi and y is hi then z is pos with 0.5",
        ]},
    }
    data.update(overrides)
    return Ruleset.model_validate(data)


def test_paper_and_two_input_tables_qualify_and_others_do_not() -> None:
    assert FactorisedRuleset.from_ruleset(PAPER) is not None
    assert FactorisedRuleset.from_ruleset(_minimal()) is not None
    assert FactorisedRuleset.from_ruleset(fuzzyrled.load_builtin("tipper")) is None
    or_rule = {"list": ["if x is lo or y is lo then z is neg"]}
    assert FactorisedRuleset.from_ruleset(_minimal(rules=or_rule)) is None
    one_input = {"list": ["if x is lo then z is neg"]}
    assert FactorisedRuleset.from_ruleset(_minimal(rules=one_input)) is None
    curved = _minimal()
    data = curved.to_data()
    data["inputs"]["x"]["terms"]["lo"] = {"type": "gaussian", "mean": 0, "sigma": 0.3}
    assert FactorisedRuleset.from_ruleset(Ruleset.model_validate(data)) is None


def test_rule_and_consequent_weights_enter_the_tables() -> None:
    fr = FactorisedRuleset.from_ruleset(_minimal())
    assert fr is not None
    # at x = y = 0.5 both rules fire 0.25: (0.25·(−1) + 0.125·1) / (0.25 + 0.125) = −1/3
    value, fired = fr.evaluate(np.array([0.5]), np.array([0.5]))
    assert fired.all() and value[0, 0] == pytest.approx(-1.0 / 3.0, abs=1e-15)
    # at x = 1, y = 0 no rule fires
    value, fired = fr.evaluate(np.array([1.0]), np.array([0.0]))
    assert not fired.any() and math.isnan(value[0, 0])


def test_call_applies_clamp_default_and_clip_like_the_controller() -> None:
    ruleset = _minimal(
        outputs={"z": {"range": [-0.5, 1], "clip": True, "no_fire": "default", "default": 0.25,
                       "terms": {"neg": {"type": "constant", "value": -1},
                                 "pos": {"type": "constant", "value": 1}}}},
    )
    fr = FactorisedRuleset.from_ruleset(ruleset)
    assert fr is not None and fr.policy_lean
    ctl = fuzzyrled.compile(ruleset)
    x = np.array([-3.0, 0.0, 0.5, 1.0, 0.2, 7.0])
    y = np.array([0.0, 0.0, 0.5, 0.0, 0.9, 9.0])
    np.testing.assert_allclose(fr(x, y)[0], ctl({"x": x, "y": y})["z"], rtol=0, atol=1e-15)


def test_error_and_hold_policies_are_not_lean() -> None:
    strict = _minimal().to_data()
    strict["inputs"]["x"]["out_of_range"] = "error"
    fr = FactorisedRuleset.from_ruleset(Ruleset.model_validate(strict))
    assert fr is not None and not fr.policy_lean
    hold = _minimal().to_data()
    hold["outputs"]["z"]["no_fire"] = "hold"
    fr = FactorisedRuleset.from_ruleset(Ruleset.model_validate(hold))
    assert fr is not None and not fr.policy_lean


# ------------------------------------------------------------------ few, small, chunked


def _two_output_table(seed: int) -> BilinearTable:
    """An average output with a bilinear denominator and a weighted-sum output (O = 2)."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.1, 1.0, (2, len(E_TERMS), len(D_TERMS)))
    w[0][rng.random(w[0].shape) < 0.3] = 0.0
    f = w * rng.uniform(-1.0, 1.0, w.shape)
    rows = PiecewiseLinearTable.from_terms(E_TERMS)
    cols = PiecewiseLinearTable.from_terms(D_TERMS)
    assert rows is not None and cols is not None
    return BilinearTable.from_arrays(rows, cols, weights=w, levels=f, kinds=["average", "sum"])


def _special_points(table: BilinearTable, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random points, every breakpoint and its neighbours, far outside, signed zeros, NaN."""
    rng = np.random.default_rng(seed)
    br, bc = table.rows.breakpoints, table.cols.breakpoints
    xr = np.concatenate([rng.uniform(-3.5, 3.5, n), br, np.nextafter(br, -9), np.nextafter(br, 9),
                         [-1e9, 1e9, -0.0, 0.0, np.nan, 0.3]])
    xc = np.concatenate([rng.uniform(-3.0, 3.0, n), rng.choice(bc, 3 * br.size),
                         [1e9, -1e9, 0.0, -0.0, 0.1, np.nan]])
    return xr, xc


def _same_bits(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_array_equal(a, b)  # NaN equals NaN here, anything else bit for bit
    same_sign = np.signbit(a) == np.signbit(b)
    assert np.all(same_sign | np.isnan(a)), "signed zeros differ"


@pytest.mark.parametrize("table_kind", ["paper", "two_outputs", "partition"])
def test_few_point_small_batch_and_chunked_paths_give_the_same_bits(table_kind: str) -> None:
    if table_kind == "paper":
        fr = FactorisedRuleset.from_ruleset(PAPER)
        assert fr is not None
        table = fr.table
        assert table.den_kinds == ("cell",)
    elif table_kind == "two_outputs":
        table = _two_output_table(5)
        assert table.den_kinds == ("bilinear", "bilinear") and table.kinds == ("average", "sum")
    else:
        t = PiecewiseLinearTable.from_terms(
            [Trapezoid(a="-inf", b="-inf", c=0, d=1), Trapezoid(a=0, b=1, c="inf", d="inf")]
        )
        assert t is not None
        table = BilinearTable.from_arrays(t, t, weights=np.ones((2, 2)), levels=np.eye(2))
        assert table.den_kinds == ("constant",)
    xr, xc = _special_points(table, 5000, seed=1)  # > the fresh-temporaries limit: chunked
    chunked, fired_c = bilinear_weighted_average(table, xr, xc, chunk=1024)
    small, fired_s = bilinear_weighted_average(table, xr[:3000], xc[:3000])  # fresh temporaries
    _same_bits(small, chunked[:, :3000])
    np.testing.assert_array_equal(fired_s, fired_c[:, :3000])
    tail = slice(len(xr) - 40, len(xr))  # the special points, a few at a time (Python floats)
    for start in range(tail.start, tail.stop, 4):
        part = slice(start, start + 4)
        few, fired_f = bilinear_weighted_average(table, xr[part], xc[part])
        _same_bits(few, chunked[:, part])
        np.testing.assert_array_equal(fired_f, fired_c[:, part])
    assert np.isnan(chunked[:, -1]).all() and not fired_c[:, -1].any()  # NaN input: no rule


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.one_of(st.floats(-4.0, 4.0), st.sampled_from([-0.0, 0.0, -1.0, 0.4, 1.8, 9.0])),
            st.one_of(st.floats(-4.0, 4.0), st.sampled_from([-0.0, 0.0, -0.3, 0.3, 1.0])),
        ),
        min_size=1,
        max_size=30,
    ),
    st.data(),
)
def test_any_point_alone_gives_its_bits_inside_a_batch(
    points: list[tuple[float, float]], data: st.DataObject
) -> None:
    table = _two_output_table(7)
    xr, xc = (np.array(v) for v in zip(*points, strict=True))
    batch, fired = bilinear_weighted_average(table, xr, xc)
    i = data.draw(st.integers(0, len(xr) - 1))
    alone, fired_alone = bilinear_weighted_average(table, xr[i], xc[i])
    _same_bits(alone[:, 0], batch[:, i])
    assert fired_alone[:, 0].tolist() == fired[:, i].tolist()


def _clipped_ruleset() -> Ruleset:
    """x and y clamp to [0, 1] (a bound at zero); z clips to [-0.5, 0.75], default 0.25."""
    return _minimal(
        outputs={"z": {"range": [-0.5, 0.75], "clip": True, "no_fire": "default", "default": 0.25,
                       "terms": {"neg": {"type": "constant", "value": -1},
                                 "pos": {"type": "constant", "value": 1}}}},
    )


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.one_of(st.floats(-2.0, 3.0), st.sampled_from([-0.0, 0.0, 1.0, -1e-300, np.nan])),
            st.one_of(st.floats(-2.0, 3.0), st.sampled_from([-0.0, 0.0, 1.0, 5e-324, np.nan])),
        ),
        min_size=1,
        max_size=8,
    )
)
def test_few_point_clamp_default_and_clip_match_the_numpy_path_bit_for_bit(
    points: list[tuple[float, float]],
) -> None:
    fr = FactorisedRuleset.from_ruleset(_clipped_ruleset())
    assert fr is not None and fr.clamp == ((0.0, 1.0), (0.0, 1.0))
    xr, xc = (np.array(v) for v in zip(*points, strict=True))
    pad = np.full(20, 0.5)  # more than FEW points: the numpy path
    numpy_path = fr(np.concatenate([xr, pad]), np.concatenate([xc, pad]))[:, : len(xr)]
    _same_bits(fr(xr, xc), numpy_path)
    _same_bits(np.array(fr.few_outputs(xr.tolist(), xc.tolist())), numpy_path)


def test_few_outputs_clamp_default_and_clip_by_hand() -> None:
    fr = FactorisedRuleset.from_ruleset(_clipped_ruleset())
    assert fr is not None
    # x = -3 clamps to 0 (lo fully), y = 0: rule 1 alone -> -1, clipped to -0.5;
    # x = y = 1: rule 2 alone (weight 0.5) -> 1, clipped to 0.75; x = 1, y = 0: nothing fires
    assert fr.few_outputs([-3.0, 1.0, 1.0], [0.0, 1.0, 0.0]) == [[-0.5, 0.75, 0.25]]
    assert fr.with_policies([np.nan], [0.5]).tolist() == [[0.25]]  # NaN: nothing fires


def test_a_scalar_and_an_array_broadcast_in_the_kernel() -> None:
    table = _two_output_table(3)
    xr = np.linspace(-2.0, 2.0, 12)
    value, _ = bilinear_weighted_average(table, xr, 0.25)
    expected, _ = bilinear_weighted_average(table, xr, np.full(12, 0.25))
    _same_bits(value, expected)


def test_locate_agrees_with_searchsorted_across_its_thresholds() -> None:
    rng = np.random.default_rng(3)
    bp = np.unique(rng.uniform(-2, 2, 12))
    for n in (1, 8, 9, 2047, 2048, 5000):
        x = rng.uniform(-3, 3, n)
        x[: min(n, bp.size)] = bp[: min(n, bp.size)]
        np.testing.assert_array_equal(locate(bp, x), np.searchsorted(bp, x, side="right"))
