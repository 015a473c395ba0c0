"""The table path: piecewise-linear membership tables and the factorised look-up kernel.

Oracles: each term's own ``membership`` formula (terms.py), ``np.searchsorted`` and
``bisect.bisect_right``, a plain outer-product weighted average written here from those
memberships, the reference (rule-strength) path, hand-derived values. (pyfuzzylite on the
paper's table: ``tests/test_engine.py``.)
"""

from __future__ import annotations

import bisect
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fuzzyrled
from fuzzyrled import table as tbl
from fuzzyrled.compiler import table_ineligibility
from fuzzyrled.engine import NotFactorisedError
from fuzzyrled.model import Ruleset
from fuzzyrled.piecewise import PiecewiseLinearTable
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


@pytest.mark.parametrize("n", [1, 5, 1000])
def test_cells_are_searchsorted_right(n: int) -> None:
    rng = np.random.default_rng(0)
    bp = np.unique(np.concatenate([rng.uniform(-2, 2, 9), [0.0, 5e-324]]))
    x = rng.uniform(-3, 3, n)
    x[: min(n, bp.size)] = bp[: min(n, bp.size)]
    table = PiecewiseLinearTable.from_points([(bp, np.linspace(0.0, 1.0, bp.size))])
    cell, _ = table.locate(x)
    np.testing.assert_array_equal(cell, np.searchsorted(bp, x, side="right"))


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-5, 5), min_size=1, max_size=40, unique=True),
    st.one_of(st.floats(-6, 6), st.sampled_from([-0.0, 0.0, 5e-324])),
)
def test_the_kernels_cell_count_is_bisect_right(points: list[float], x: float) -> None:
    bp = np.array(sorted(points))
    assert tbl._cell(bp, x) == bisect.bisect_right(bp.tolist(), x)
    on = float(bp[len(bp) // 2])  # on a breakpoint: counted
    assert tbl._cell(bp, on) == bisect.bisect_right(bp.tolist(), on)


# ------------------------------------------------------------------ the look-up kernel


def _random_tables(seed: int, zero_cells: bool) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.1, 1.0, (len(E_TERMS), len(D_TERMS)))
    if zero_cells:  # some term pairs without rules: rows where nothing fires
        w[rng.random(w.shape) < 0.5] = 0.0
    return w, w * rng.uniform(-1.0, 1.0, w.shape)


def _build(w: np.ndarray, f: np.ndarray, **policies: object) -> tbl.Table:
    rows = PiecewiseLinearTable.from_terms(E_TERMS)
    cols = PiecewiseLinearTable.from_terms(D_TERMS)
    assert rows is not None and cols is not None
    return tbl.build(rows, cols, weights=w, levels=f, **policies)  # type: ignore[arg-type]


def _batch(table: tbl.Table, xr: np.ndarray, xc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    value, fired = np.empty(len(xr)), np.empty(len(xr), dtype=bool)
    tbl.lookup_batch(table, np.ascontiguousarray(xr), np.ascontiguousarray(xc), value, fired)
    return value, fired


@pytest.mark.parametrize(("seed", "zero_cells"), [(0, False), (1, True), (2, True)])
def test_lookup_equals_the_outer_product_form(seed: int, zero_cells: bool) -> None:
    w, f = _random_tables(seed, zero_cells)
    table = _build(w, f)
    rng = np.random.default_rng(seed)
    xe = np.concatenate([rng.uniform(-3.5, 3.5, 40_000), table.row_breakpoints])
    xd = np.concatenate([rng.uniform(-3.0, 3.0, 40_000), table.col_breakpoints[:5]])
    value, fired = _batch(table, xe, xd)
    num, den = _outer_average(E_TERMS, D_TERMS, w, f, xe, xd)
    np.testing.assert_array_equal(fired, den > 0.0)
    np.testing.assert_allclose(value[fired], num[fired] / den[fired], rtol=0, atol=1e-12)
    assert np.isnan(value[~fired]).all()
    assert fired.all() != zero_cells


def test_weighted_sum_returns_the_numerator() -> None:
    w, f = _random_tables(3, False)
    table = _build(w, f, average=False)
    rng = np.random.default_rng(0)
    xe, xd = rng.uniform(-3, 3, 500), rng.uniform(-3, 3, 500)
    num, _ = _outer_average(E_TERMS, D_TERMS, w, f, xe, xd)
    np.testing.assert_allclose(_batch(table, xe, xd)[0], num, rtol=0, atol=1e-12)


def test_a_partition_of_unity_gives_each_cells_level_exactly_at_its_core() -> None:
    terms = [
        Trapezoid(a="-inf", b="-inf", c=0, d=1),
        Triangle(a=0, b=1, c=2),
        Trapezoid(a=1, b=2, c="inf", d="inf"),
    ]
    t = PiecewiseLinearTable.from_terms(terms)
    assert t is not None
    levels = np.arange(9.0).reshape(3, 3) / 8
    table = tbl.build(t, t, weights=np.ones((3, 3)), levels=levels)
    assert (table.den == 1.0).all()  # memberships sum to 1 everywhere: den = 1 exactly
    cores = [-0.5, 1.0, 2.5]
    for i, a in enumerate(cores):
        for j, b in enumerate(cores):
            assert tbl.lookup(table, a, b) == (levels[i, j], True)
    # halfway between two cores along one axis: the mean of the two levels
    assert tbl.lookup(table, 0.5, 2.5)[0] == pytest.approx((levels[0, 2] + levels[1, 2]) / 2)


def test_nan_inputs_fire_nothing_and_an_empty_batch_is_empty() -> None:
    table = fuzzyrled.compile(_minimal()).table("z")
    value, fired = _batch(table, np.array([np.nan, 0.1] * 4), np.array([0.0, np.nan] * 4))
    assert not fired.any() and np.isnan(value).all()
    value, fired = _batch(table, np.empty(0), np.empty(0))
    assert value.shape == (0,) and fired.shape == (0,)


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
)
def test_outputs_lie_in_the_hull_of_the_levels_of_the_cells_that_fire(
    points: list[tuple[float, float]],
) -> None:
    w, f = _random_tables(7, True)
    table = _build(w, f)
    xe, xd = (np.array(v) for v in zip(*points, strict=True))
    value, fired = _batch(table, xe, xd)
    mr, mc = _reference(E_TERMS, xe), _reference(D_TERMS, xd)
    with np.errstate(invalid="ignore", divide="ignore"):
        level = f / w  # NaN where no rule
    for n in np.flatnonzero(fired):
        active = (np.outer(mr[n], mc[n]) * w) > 0.0
        lo, hi = level[active].min(), level[active].max()
        assert lo - 1e-12 <= value[n] <= hi + 1e-12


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
        "outputs": {"z": {"range": [-1, 1], "no_fire": "nan", "terms": {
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


def _modified(path: tuple[str, ...], value: object) -> Ruleset:
    data = _minimal().to_data()
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return Ruleset.model_validate(data)


@pytest.mark.parametrize(
    ("ruleset", "reason"),
    [
        (fuzzyrled.load_builtin("tipper"), r"operators.and is 'min' \(the table needs 'product'\)"),
        (_minimal(rules={"list": ["if x is lo or y is lo then z is neg"]}),
         r"rule 1 is not a conjunction of one term of each input"),
        (_minimal(rules={"list": ["if x is lo then z is neg"]}),
         r"rule 1 is not a conjunction of one term of each input"),
        (_modified(("inputs", "x", "terms", "lo"), {"type": "gaussian", "mean": 0, "sigma": 0.3}),
         r"input 'x' has terms that are not piecewise linear \(lo\)"),
        (_modified(("operators", "activation"), {"type": "highest", "rules": 1}),
         r"the activation is 'highest'"),
        (_modified(("outputs", "z", "terms", "pos"), {"type": "linear", "coefficients": {"x": 1}}),
         r"output 'z' has terms that are not constants"),
    ],
)
def test_rulesets_that_do_not_qualify_say_why(ruleset: Ruleset, reason: str) -> None:
    ctl = fuzzyrled.compile(ruleset)
    assert not ctl.factorised
    assert table_ineligibility(ruleset) is not None
    message = rf"ruleset '{ruleset.name}' has no table .*{reason}"
    with pytest.raises(NotFactorisedError, match=message):
        ctl.table(ctl.outputs[0])


def test_the_paper_and_two_input_tables_qualify() -> None:
    assert table_ineligibility(PAPER) is None and table_ineligibility(_minimal()) is None
    assert fuzzyrled.compile(PAPER).factorised


def test_rule_and_consequent_weights_enter_the_tables() -> None:
    table = fuzzyrled.compile(_minimal()).table("z")
    # at x = y = 0.5 both rules fire 0.25: (0.25·(−1) + 0.125·1) / (0.25 + 0.125) = −1/3
    value, fired = tbl.lookup(table, 0.5, 0.5)
    assert fired and value == pytest.approx(-1.0 / 3.0, abs=1e-15)
    # at x = 1, y = 0 no rule fires: NaN (no_fire: nan)
    value, fired = tbl.lookup(table, 1.0, 0.0)
    assert not fired and math.isnan(value)


def _clipped(no_fire: str = "default") -> Ruleset:
    """x and y clamp to [0, 1] (a bound at zero); z clips to [-0.5, 0.75], default 0.25."""
    return _minimal(
        outputs={"z": {"range": [-0.5, 0.75], "clip": True, "no_fire": no_fire, "default": 0.25,
                       "terms": {"neg": {"type": "constant", "value": -1},
                                 "pos": {"type": "constant", "value": 1}}}},
    )


def test_clamp_default_and_clip_by_hand() -> None:
    table = fuzzyrled.compile(_clipped()).table("z")
    assert (table.row_lo, table.row_hi, table.clip_lo, table.clip_hi) == (0.0, 1.0, -0.5, 0.75)
    # x = -3 clamps to 0 (lo fully), y = 0: rule 1 alone -> -1, clipped to -0.5
    assert tbl.lookup(table, -3.0, 0.0) == (-0.5, True)
    # x = y = 1: rule 2 alone (weight 0.5) -> 1, clipped to 0.75
    assert tbl.lookup(table, 1.0, 7.0) == (0.75, True)
    # x = 1, y = 0: nothing fires -> the default; NaN: nothing fires either
    assert tbl.lookup(table, 1.0, 0.0) == (0.25, False)
    assert tbl.lookup(table, math.nan, 0.5) == (0.25, False)


@settings(max_examples=300, deadline=None)
@given(
    st.one_of(st.floats(-3.0, 4.0), st.sampled_from([-0.0, 0.0, 1.0, -1e-300, math.nan])),
    st.one_of(st.floats(-3.0, 4.0), st.sampled_from([-0.0, 0.0, 1.0, 5e-324, math.nan])),
)
def test_policies_clamp_the_inputs_fill_where_nothing_fires_and_clip(x: float, y: float) -> None:
    clipped = fuzzyrled.compile(_clipped()).table("z")
    raw = fuzzyrled.compile(_minimal()).table("z")  # the same rules: no clamp, NaN, no clip
    value, fired = tbl.lookup(clipped, x, y)
    inside = (float(np.clip(x, 0.0, 1.0)), float(np.clip(y, 0.0, 1.0)))
    raw_value, raw_fired = tbl.lookup(raw, *inside)
    assert fired == raw_fired
    if not fired:
        assert value == 0.25  # the default
    else:
        assert value == float(np.clip(raw_value, -0.5, 0.75))
    assert -0.5 <= value <= 0.75


@pytest.mark.parametrize(
    ("no_fire", "fill", "hold", "error"),
    [("default", 0.25, False, False), ("hold", 0.25, True, False),
     ("nan", math.nan, False, False), ("error", math.nan, False, True)],
)
def test_the_no_fire_policy_is_in_the_record(
    no_fire: str, fill: float, hold: bool, error: bool
) -> None:
    table = fuzzyrled.compile(_clipped(no_fire)).table("z")
    assert (table.no_fire_hold, table.no_fire_error) == (hold, error)
    value, fired = tbl.lookup(table, 1.0, 0.0)  # no rule fires
    assert not fired
    assert value == fill or (math.isnan(fill) and math.isnan(value))


def test_inputs_that_ignore_their_range_are_not_clamped() -> None:
    data = _clipped().to_data()
    data["inputs"]["x"]["out_of_range"] = "ignore"
    table = fuzzyrled.compile(Ruleset.model_validate(data)).table("z")
    assert (table.row_lo, table.row_hi) == (-math.inf, math.inf)
    assert (table.col_lo, table.col_hi) == (0.0, 1.0)


# ------------------------------------------------------------------ the public export


def test_the_table_record_is_read_only_float64_of_documented_shapes() -> None:
    table = fuzzyrled.compile(PAPER).table("F")
    p, q = table.row_breakpoints.size, table.col_breakpoints.size
    assert (p, q) == (8, 5)  # d's breakpoints (with the nextafter of 0), e's
    assert table.num.shape == table.den.shape == (p + 1, q + 1, 2, 2)
    assert table.row_origin.shape == table.row_inv_width.shape == (p + 1,)
    for name in table._fields:
        field = getattr(table, name)
        if isinstance(field, np.ndarray):
            assert field.dtype == np.float64 and not field.flags.writeable, name
            assert field.flags.c_contiguous, name


def test_the_row_is_chosen_by_name() -> None:
    ctl = fuzzyrled.compile(PAPER)
    by_d, by_e = ctl.table("F"), ctl.table("F", row="e")
    assert ctl.table("F", row="d") is by_d
    rng = np.random.default_rng(0)
    d, e = rng.uniform(-3, 3, 2000), rng.uniform(-3.5, 3.5, 2000)
    np.testing.assert_allclose(_batch(by_e, e, d)[0], _batch(by_d, d, e)[0], rtol=0, atol=1e-15)
    with pytest.raises(fuzzyrled.InputError, match=r"unknown input 'x' \(expected one of d, e"):
        ctl.table("F", row="x")
    with pytest.raises(fuzzyrled.InputError, match=r"unknown output 'G' \(expected one of F"):
        ctl.table("G")


def test_lookup_is_callable_from_another_numba_kernel() -> None:
    from numba import njit

    @njit
    def forces(table: tbl.Table, d: np.ndarray, e: np.ndarray, f_max: float) -> np.ndarray:
        out = np.empty(d.shape[0])
        for k in range(d.shape[0]):
            value, fired = tbl.lookup(table, d[k], e[k])
            out[k] = f_max * value if fired else 0.0
        return out

    ctl = fuzzyrled.compile(PAPER)
    d, e = np.array([-2.5, 2.8, 0.3]), np.array([-2.0, 0.5, -0.2])
    want = 150.0 * ctl({"d": d, "e": e})["F"]
    np.testing.assert_array_equal(forces(ctl.table("F"), d, e, 150.0), want)


def test_no_fire_error_on_the_table_path_names_the_output_and_row() -> None:
    ctl = fuzzyrled.compile(_clipped("error"))
    assert ctl.factorised
    assert ctl({"x": [0.5], "y": [0.5]})["z"].tolist() == pytest.approx([-1 / 3])
    with pytest.raises(fuzzyrled.NoRuleFiredError, match="no rule fired for output 'z' at row 1"):
        ctl({"x": [0.5, 1.0], "y": [0.5, 0.0]})


def test_compiling_a_ruleset_off_the_table_path_imports_no_numba() -> None:
    code = (
        "import sys, fuzzyrled\n"
        "before = 'numba' in sys.modules\n"
        "ctl = fuzzyrled.compile(fuzzyrled.load_builtin('tipper'))\n"
        "ctl({'service': 3.0, 'food': 8.0})\n"
        "after = 'numba' in sys.modules\n"
        "fuzzyrled.compile(fuzzyrled.load_builtin('rled_avoidance'))\n"
        "print(before, after, 'numba' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False", "True"]

