"""Defuzzifiers: geometric hand values and agreement with pyfuzzylite on the same aggregates."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from oracles import fuzzylite as fl  # tests/ is on sys.path under pytest
from oracles import requires_fuzzylite

from fuzzyrled.defuzzify import (
    INTEGRAL_DEFUZZIFIERS,
    WEIGHTED_DEFUZZIFIERS,
    bisector,
    centroid,
    lom,
    mom,
    som,
    universe,
    weighted_average,
    weighted_sum,
)
from fuzzyrled.errors import InputError
from fuzzyrled.norms import reduce_snorm
from fuzzyrled.terms import Trapezoid, Triangle

pytestmark = pytest.mark.filterwarnings("error")

FL_INTEGRAL: dict[str, Any] = (
    {
        "centroid": fl.Centroid,
        "bisector": fl.Bisector,
        "mom": fl.MeanOfMaximum,
        "som": fl.SmallestOfMaximum,
        "lom": fl.LargestOfMaximum,
    }
    if fl is not None
    else {}
)
FL_WEIGHTED: dict[str, Any] = (
    {"weighted_average": fl.WeightedAverage, "weighted_sum": fl.WeightedSum}
    if fl is not None
    else {}
)


def _sampled(mu: np.ndarray) -> Any:
    """A fuzzylite term whose membership is a fixed (N, R) matrix: the aggregate we sampled."""
    assert fl is not None

    class Sampled(fl.Term):  # type: ignore[misc]
        def membership(self, x: Any) -> Any:
            return mu

    return Sampled("sampled")


def _fuzzylite_integral(name: str, lo: float, hi: float, mu: np.ndarray) -> np.ndarray:
    with np.errstate(all="ignore"):
        out = FL_INTEGRAL[name](mu.shape[-1]).defuzzify(_sampled(mu), lo, hi)
    return np.atleast_1d(out)


def test_registries_have_the_documented_names() -> None:
    assert list(INTEGRAL_DEFUZZIFIERS) == ["centroid", "bisector", "mom", "som", "lom"]
    assert list(WEIGHTED_DEFUZZIFIERS) == ["weighted_average", "weighted_sum"]


@requires_fuzzylite
def test_universe_is_the_midpoints_pyfuzzylite_samples() -> None:
    np.testing.assert_array_equal(universe(0.0, 1.0, 4), [0.125, 0.375, 0.625, 0.875])
    np.testing.assert_array_equal(universe(-2.8, 2.8, 1000), fl.Op.midpoints(-2.8, 2.8, 1000))


def test_universe_rejects_empty_ranges_and_resolutions() -> None:
    with pytest.raises(InputError, match="lo < hi, got lo=1.0, hi=1.0"):
        universe(1.0, 1.0, 10)
    with pytest.raises(InputError, match="resolution >= 1, got 0"):
        universe(0.0, 1.0, 0)


# ----------------------------------------------------------------------------- geometry


def test_centroid_of_symmetric_triangle_is_its_peak() -> None:
    x = universe(0.3 - 2.0, 0.3 + 2.0, 1000)
    mu = Triangle(a=-1.0, b=0.3, c=1.6).membership(x)[None, :]
    np.testing.assert_allclose(centroid(x, mu), [0.3], atol=1e-12)


def test_centroid_of_right_triangle_is_a_third_of_the_way_from_the_vertical_side() -> None:
    x = universe(0.0, 3.0, 30000)
    mu = Triangle(a=0.0, b=0.0, c=3.0).membership(x)[None, :]
    np.testing.assert_allclose(centroid(x, mu), [1.0], atol=1e-6)


def test_bisector_splits_the_area_in_halves() -> None:
    # mu = 1 - x on [0, 1]: area t - t^2/2 to the left of t is 1/4 at t = 1 - 1/sqrt(2)
    x = universe(0.0, 1.0, 10000)
    mu = Triangle(a=0.0, b=0.0, c=1.0).membership(x)[None, :]
    z = bisector(x, mu)
    np.testing.assert_allclose(z, [1.0 - 1.0 / np.sqrt(2.0)], atol=1e-4)
    left = mu[0, x <= z[0]].sum() / mu.sum()
    assert abs(left - 0.5) < 1e-3


def test_bisector_of_symmetric_set_is_its_centre() -> None:
    x = universe(-1.0, 1.0, 2000)
    mu = Trapezoid(a=-0.6, b=-0.2, c=0.2, d=0.6).membership(x)[None, :]
    np.testing.assert_allclose(bisector(x, mu), [0.0], atol=1e-3)


def test_maxima_of_a_trapezoid_plateau_are_its_ends_and_middle() -> None:
    # samples at 0.005 + 0.01 i; the plateau [2, 3] holds 2.005 ... 2.995
    x = universe(0.0, 6.0, 600)
    mu = Trapezoid(a=1.0, b=2.0, c=3.0, d=5.0).membership(x)[None, :]
    np.testing.assert_allclose(som(x, mu), [2.005], atol=1e-12)
    np.testing.assert_allclose(lom(x, mu), [2.995], atol=1e-12)
    np.testing.assert_allclose(mom(x, mu), [2.5], atol=1e-12)


def test_maxima_of_a_clipped_triangle_span_the_clip_plateau() -> None:
    # min(0.6, triangle(0, 1, 2)) is 0.6 on [0.6, 1.4]
    x = universe(0.0, 2.0, 200)
    mu = np.minimum(0.6, Triangle(a=0.0, b=1.0, c=2.0).membership(x))[None, :]
    np.testing.assert_allclose(som(x, mu), [0.605], atol=1e-12)
    np.testing.assert_allclose(lom(x, mu), [1.395], atol=1e-12)
    np.testing.assert_allclose(mom(x, mu), [1.0], atol=1e-12)


@pytest.mark.parametrize("name", list(INTEGRAL_DEFUZZIFIERS))
def test_all_zero_and_nan_rows_give_nan(name: str) -> None:
    x = universe(0.0, 1.0, 5)
    mu = np.array([[0.0] * 5, [0.0, 0.5, 1.0, 0.5, 0.0], [0.0, np.nan, 1.0, 0.5, 0.0]])
    out = INTEGRAL_DEFUZZIFIERS[name](x, mu)
    assert out.shape == (3,)
    assert np.isnan(out[0]) and np.isnan(out[2])
    assert np.isfinite(out[1])


@pytest.mark.parametrize("name", list(INTEGRAL_DEFUZZIFIERS))
def test_single_row_is_a_batch_of_one(name: str) -> None:
    x = universe(0.0, 1.0, 5)
    assert INTEGRAL_DEFUZZIFIERS[name](x, np.array([0.0, 0.5, 1.0, 0.5, 0.0])).shape == (1,)


def test_mismatched_shapes_raise_input_error() -> None:
    with pytest.raises(InputError, match=r"got \(4,\) and \(2, 5\)"):
        centroid(universe(0.0, 1.0, 4), np.zeros((2, 5)))
    with pytest.raises(InputError, match=r"got \(2, 3\) and \(2,\)"):
        weighted_average(np.ones((2, 3)), np.ones(2))


# ------------------------------------------------------------------ agreement with fuzzylite


def _random_aggregates(rng: np.random.Generator, n: int, res: int) -> np.ndarray:
    """Rows of smooth random data, quantised rows (ties at the maximum) and all-zero rows."""
    smooth = rng.uniform(0, 1, (n, res)) * (rng.uniform(0, 1, (n, 1)) < 0.9)
    quantised = rng.integers(0, 5, (n, res)) / 4.0
    return np.concatenate([smooth, quantised, np.zeros((2, res))])


@requires_fuzzylite
@pytest.mark.parametrize("name", list(INTEGRAL_DEFUZZIFIERS))
def test_integral_defuzzifier_agrees_with_pyfuzzylite_on_random_aggregates(name: str) -> None:
    rng = np.random.default_rng(0)
    lo, hi, res = -2.0, 3.0, 257
    mu = _random_aggregates(rng, 30, res)
    ours = INTEGRAL_DEFUZZIFIERS[name](universe(lo, hi, res), mu)
    np.testing.assert_allclose(ours, _fuzzylite_integral(name, lo, hi, mu), rtol=1e-12, atol=1e-12)


@requires_fuzzylite
@pytest.mark.parametrize("name", list(INTEGRAL_DEFUZZIFIERS))
def test_integral_defuzzifier_agrees_with_pyfuzzylite_on_mamdani_aggregates(name: str) -> None:
    # max-min aggregate of three triangles with random activation degrees, built both ways
    rng = np.random.default_rng(0)
    lo, hi, res = -1.0, 1.0, 500
    peaks = [(-1.0, -0.5, 0.0), (-0.5, 0.0, 0.5), (0.0, 0.5, 1.0)]
    x = universe(lo, hi, res)
    for _ in range(10):
        w = rng.uniform(0, 1, 3) * (rng.uniform(0, 1, 3) < 0.8)
        stacked = np.stack(
            [
                np.minimum(wk, Triangle(a=a, b=b, c=c).membership(x))
                for wk, (a, b, c) in zip(w, peaks, strict=True)
            ],
            axis=-1,
        )
        mu = reduce_snorm("max", stacked, axis=-1)[None, :]
        activated = [
            fl.Activated(fl.Triangle(f"t{k}", *p), float(wk), fl.Minimum())
            for k, (wk, p) in enumerate(zip(w, peaks, strict=True))
        ]
        aggregate = fl.Aggregated("F", lo, hi, fl.Maximum(), activated)
        with np.errstate(all="ignore"):
            expected = FL_INTEGRAL[name](res).defuzzify(aggregate, lo, hi)
        np.testing.assert_allclose(
            INTEGRAL_DEFUZZIFIERS[name](x, mu), [expected], rtol=1e-12, atol=1e-12
        )


def _fuzzylite_weighted(kind: Any, w: np.ndarray, z: np.ndarray) -> float:
    activated = [
        fl.Activated(fl.Constant(f"z{k}", float(zk)), float(wk))
        for k, (wk, zk) in enumerate(zip(w, z, strict=True))
    ]
    with np.errstate(all="ignore"):
        return float(kind().defuzzify(fl.Aggregated("F", terms=activated)))


@requires_fuzzylite
@pytest.mark.parametrize("name", list(WEIGHTED_DEFUZZIFIERS))
def test_weighted_defuzzifier_agrees_with_pyfuzzylite(name: str) -> None:
    kind = FL_WEIGHTED[name]
    rng = np.random.default_rng(0)
    w = rng.uniform(0, 1, (25, 6)) * (rng.uniform(0, 1, (25, 6)) < 0.6)
    w[0] = 0.0
    z = rng.uniform(-10, 10, (25, 6))
    ours = WEIGHTED_DEFUZZIFIERS[name](w, z)
    expected = [_fuzzylite_weighted(kind, wi, zi) for wi, zi in zip(w, z, strict=True)]
    np.testing.assert_allclose(ours, expected, rtol=1e-12, atol=1e-12)
    assert np.isnan(ours[0])


def test_weighted_average_and_sum_match_hand_values() -> None:
    w = np.array([[0.5, 0.25], [0.0, 0.0], [1.0, 0.0]])
    z = np.array([1.0, 4.0])  # constant levels broadcast over the batch
    np.testing.assert_allclose(weighted_average(w, z), [2.0, np.nan, 1.0])
    np.testing.assert_allclose(weighted_sum(w, z), [1.5, np.nan, 1.0])
    assert np.isnan(weighted_average(np.zeros((3, 0)), np.zeros((3, 0)))).all()
