"""T-norms, s-norms and hedges: algebraic laws, fuzzylite agreement, hand values."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from oracles import fuzzylite as fl  # tests/ is on sys.path under pytest
from oracles import requires_fuzzylite

from fuzzyrled.norms import HEDGES, SNORMS, TNORMS, reduce_snorm, reduce_tnorm

pytestmark = pytest.mark.filterwarnings("error")

# our names -> pyfuzzylite class names (the list of names holds without pyfuzzylite)
FL_TNORMS: dict[str, str] = {
    "min": "Minimum",
    "product": "AlgebraicProduct",
    "bounded_difference": "BoundedDifference",
    "drastic_product": "DrasticProduct",
    "einstein_product": "EinsteinProduct",
    "hamacher_product": "HamacherProduct",
    "nilpotent_min": "NilpotentMinimum",
}
FL_SNORMS: dict[str, str] = {
    "max": "Maximum",
    "probabilistic_sum": "AlgebraicSum",
    "bounded_sum": "BoundedSum",
    "drastic_sum": "DrasticSum",
    "einstein_sum": "EinsteinSum",
    "hamacher_sum": "HamacherSum",
    "nilpotent_max": "NilpotentMaximum",
    "normalized_sum": "NormalizedSum",
    "unbounded_sum": "UnboundedSum",
}
FL_HEDGES: dict[str, str] = {
    "not": "Not",
    "very": "Very",
    "somewhat": "Somewhat",
    "extremely": "Extremely",
    "seldom": "Seldom",
    "any": "Any",
}


def theirs(table: dict[str, str], name: str) -> Any:
    """pyfuzzylite's object for one of our names."""
    return getattr(fl, table[name])()


PROPER_SNORMS = [n for n in SNORMS if n != "unbounded_sum"]  # S(a, 1) = 1 fails for a + b

# degrees in [0, 1] with the edge values 0, 1/2 and 1 drawn often
degree = st.one_of(st.sampled_from([0.0, 0.5, 1.0]), st.floats(0, 1))
degrees = hnp.arrays(np.float64, st.integers(1, 20), elements=degree)


def _random_degrees(shape: tuple[int, ...]) -> np.ndarray:
    rng = np.random.default_rng(0)
    values = rng.uniform(0, 1, shape)
    edge = rng.uniform(0, 1, shape) < 0.3
    return np.where(edge, rng.choice([0.0, 0.5, 1.0], shape), values)


def test_registries_have_the_documented_names() -> None:
    assert set(TNORMS) == set(FL_TNORMS)
    assert set(SNORMS) == set(FL_SNORMS)
    assert set(HEDGES) == set(FL_HEDGES)


# ----------------------------------------------------------------------------- laws


ALL_NORMS = {**TNORMS, **SNORMS}
pairs = st.integers(1, 20).flatmap(
    lambda n: st.tuples(*(hnp.arrays(np.float64, n, elements=degree) for _ in range(3)))
)


@settings(max_examples=100, deadline=None)
@given(a=degrees)
def test_tnorms_have_identity_one_and_absorbing_zero(a: np.ndarray) -> None:
    for t in TNORMS.values():
        np.testing.assert_allclose(t(a, np.ones_like(a)), a, atol=1e-15)
        np.testing.assert_array_equal(t(a, np.zeros_like(a)), 0.0)


@settings(max_examples=100, deadline=None)
@given(a=degrees)
def test_snorms_have_identity_zero_and_proper_ones_absorbing_one(a: np.ndarray) -> None:
    for name, s in SNORMS.items():
        np.testing.assert_allclose(s(a, np.zeros_like(a)), a, atol=1e-15)
        if name in PROPER_SNORMS:
            np.testing.assert_allclose(s(a, np.ones_like(a)), 1.0, atol=1e-15)


@settings(max_examples=100, deadline=None)
@given(abc=pairs)
def test_norms_are_commutative(abc: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    a, b, _ = abc
    for norm in ALL_NORMS.values():
        np.testing.assert_allclose(norm(a, b), norm(b, a), rtol=1e-15, atol=1e-15)


@settings(max_examples=100, deadline=None)
@given(abc=pairs)
def test_norms_are_monotone_in_each_argument(
    abc: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> None:
    a, b, c = abc
    bigger = np.maximum(a, c)
    for norm in ALL_NORMS.values():
        # fuzzylite's formulas lose a few ulps near their singular points (Hamacher: ab -> 1)
        assert np.all(norm(bigger, b) >= norm(a, b) - 1e-9)


@settings(max_examples=100, deadline=None)
@given(abc=pairs)
def test_tnorms_lie_below_min_below_max_below_snorms(
    abc: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> None:
    a, b, _ = abc
    low, high = np.minimum(a, b), np.maximum(a, b)
    for t in TNORMS.values():
        assert np.all(t(a, b) <= low + 1e-9)
    for s in SNORMS.values():
        assert np.all(s(a, b) >= high - 1e-9)


# ----------------------------------------------------------------------------- fuzzylite


@requires_fuzzylite
@pytest.mark.parametrize("name", list(TNORMS) + list(SNORMS))
def test_norm_agrees_with_pyfuzzylite_on_random_arrays(name: str) -> None:
    a, b = _random_degrees((2, 500))
    ours = {**TNORMS, **SNORMS}[name]
    their = theirs({**FL_TNORMS, **FL_SNORMS}, name)
    with np.errstate(all="ignore"):
        expected = their.compute(a, b)
    np.testing.assert_allclose(ours(a, b), expected, rtol=1e-15, atol=0)


def test_norms_broadcast_a_column_against_a_row() -> None:
    a, b = np.array([[0.2], [0.8]]), np.array([0.5, 1.0, 0.0])
    for norm in {**TNORMS, **SNORMS}.values():
        assert norm(a, b).shape == (2, 3)


def test_hamacher_product_of_zeros_is_zero_without_warning() -> None:
    np.testing.assert_array_equal(TNORMS["hamacher_product"](np.zeros(3), np.zeros(3)), 0.0)
    np.testing.assert_array_equal(SNORMS["hamacher_sum"](np.ones(3), np.ones(3)), 1.0)


def test_hamacher_sum_stays_at_most_one_next_to_its_singular_point() -> None:
    # regression: fuzzylite's (a + b - 2ab) / (1 - ab) gives 2 for a = 1 - 2**-53, b = 1
    a = np.array([1 - 2**-53, 1 - 2**-52, 1 - 1e-9])
    out = SNORMS["hamacher_sum"](a, np.ones(3))
    np.testing.assert_array_equal(out, 1.0)
    np.testing.assert_allclose(SNORMS["hamacher_sum"](a, a), 1.0, atol=1e-15)


@settings(max_examples=100, deadline=None)
@given(abc=pairs)
def test_proper_norms_of_degrees_are_degrees(
    abc: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> None:
    a, b, _ = abc
    for name, norm in ALL_NORMS.items():
        if name != "unbounded_sum":
            y = norm(a, b)
            assert np.all((y >= 0.0) & (y <= 1.0)), name


@pytest.mark.parametrize("name", list(TNORMS) + list(SNORMS))
def test_nan_in_either_argument_gives_nan(name: str) -> None:
    norm = {**TNORMS, **SNORMS}[name]
    out = norm(np.array([np.nan, 0.0, 1.0, 0.5]), np.array([0.5, np.nan, np.nan, 0.5]))
    assert np.isnan(out[:3]).all()
    assert not np.isnan(out[3])


# ----------------------------------------------------------------------------- reductions


def _fuzzylite_fold(norm: Any, values: np.ndarray, start: float | None) -> np.ndarray:
    """Fold along the last axis the way fuzzylite does (aggregation starts from 0)."""
    columns = list(np.moveaxis(values, -1, 0))
    acc = columns.pop(0) if start is None else np.full(values.shape[:-1], start)
    for column in columns:
        acc = norm.compute(acc, column)
    return acc


@requires_fuzzylite
@pytest.mark.parametrize("name", list(TNORMS))
def test_reduce_tnorm_folds_like_pyfuzzylite(name: str) -> None:
    values = _random_degrees((40, 5))
    with np.errstate(all="ignore"):
        expected = _fuzzylite_fold(theirs(FL_TNORMS, name), values, None)
    np.testing.assert_allclose(reduce_tnorm(name, values), expected, rtol=1e-14, atol=1e-300)


@requires_fuzzylite
@pytest.mark.parametrize("name", list(SNORMS))
def test_reduce_snorm_folds_like_pyfuzzylite_aggregation(name: str) -> None:
    values = _random_degrees((40, 5))
    with np.errstate(all="ignore"):
        expected = _fuzzylite_fold(theirs(FL_SNORMS, name), values, 0.0)
    np.testing.assert_allclose(reduce_snorm(name, values), expected, rtol=1e-14, atol=1e-300)


def test_normalized_sum_reduction_is_the_running_sum_capped_at_one() -> None:
    # pairwise (a + b) / max(1, a + b): 0.75 + 0.75 -> 1, then (1 + 0.5) / 1.5 = 1;
    # 0.25 + 0.25 = 0.5, then 0.75
    out = reduce_snorm("normalized_sum", np.array([[0.75, 0.75, 0.5], [0.25, 0.25, 0.25]]))
    np.testing.assert_allclose(out, [1.0, 0.75])


def test_reduce_along_another_axis_and_empty_axis() -> None:
    values = _random_degrees((4, 6))
    np.testing.assert_allclose(
        reduce_tnorm("einstein_product", values, axis=0),
        reduce_tnorm("einstein_product", values.T, axis=-1),
    )
    np.testing.assert_array_equal(reduce_tnorm("min", np.zeros((3, 0))), np.ones(3))
    np.testing.assert_array_equal(reduce_snorm("drastic_sum", np.zeros((3, 0))), np.zeros(3))
    np.testing.assert_array_equal(reduce_snorm("max", np.array([[0.2, 0.9]])), [0.9])


def test_reduce_with_unknown_norm_suggests_the_nearest_name() -> None:
    with pytest.raises(ValueError, match="unknown t-norm 'mini'.*did you mean 'min'"):
        reduce_tnorm("mini", np.ones((1, 2)))
    with pytest.raises(ValueError, match="unknown s-norm 'bounded_summ'.*'bounded_sum'"):
        reduce_snorm("bounded_summ", np.ones((1, 2)))


# ----------------------------------------------------------------------------- hedges


@pytest.mark.parametrize(
    ("name", "x", "expected"),
    [
        ("not", [0.0, 0.25, 1.0], [1.0, 0.75, 0.0]),
        ("very", [0.0, 0.5, 1.0], [0.0, 0.25, 1.0]),
        ("somewhat", [0.0, 0.25, 1.0], [0.0, 0.5, 1.0]),
        ("extremely", [0.0, 0.25, 0.5, 0.75, 1.0], [0.0, 0.125, 0.5, 0.875, 1.0]),
        ("seldom", [0.0, 0.125, 0.5, 0.875, 1.0], [0.0, 0.25, 0.5, 0.75, 1.0]),
        ("any", [0.0, 0.3, 1.0], [1.0, 1.0, 1.0]),
    ],
)
def test_hedge_matches_hand_values(name: str, x: list[float], expected: list[float]) -> None:
    np.testing.assert_allclose(HEDGES[name](np.array(x)), expected, rtol=1e-15)


@requires_fuzzylite
@pytest.mark.parametrize("name", list(HEDGES))
def test_hedge_agrees_with_pyfuzzylite_and_keeps_shape(name: str) -> None:
    x = _random_degrees((7, 30))
    out = HEDGES[name](x)
    assert out.shape == x.shape
    np.testing.assert_allclose(out, theirs(FL_HEDGES, name).hedge(x), rtol=1e-15)
    assert np.isnan(HEDGES[name](np.array([np.nan]))).all()
