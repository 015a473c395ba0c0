"""Membership-function families: hand values, properties, validation, agreement with fuzzylite."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from oracles import fuzzylite as fl  # tests/ is on sys.path under pytest
from oracles import requires_fuzzylite
from pydantic import TypeAdapter, ValidationError

from fuzzyrled.errors import InputError
from fuzzyrled.terms import (
    SUPPORT_TOLERANCE,
    TERM_TYPES,
    Bell,
    Constant,
    Gaussian,
    Linear,
    MembershipTerm,
    Points,
    Sigmoid,
    Term,
    TermBase,
    Trapezoid,
    Triangle,
    is_sugeno_term,
)

pytestmark = pytest.mark.filterwarnings("error")

TERM = TypeAdapter(Term)
INF = math.inf
E = math.e

# ----------------------------------------------------------------------------- hand values

HAND_VALUES: list[tuple[TermBase, list[float], list[float]]] = [
    # triangle: outside, feet, sides, peak
    (Triangle(a=0, b=1, c=3), [-1, 0, 0.5, 1, 2, 3, 4], [0, 0, 0.5, 1, 0.5, 0, 0]),
    # vertical left side: 1 at x == a, 0 just left of it
    (Triangle(a=1, b=1, c=3), [0.999, 1, 2, 3], [0, 1, 0.5, 0]),
    # vertical right side: 1 at x == c, 0 just right of it
    (Triangle(a=0, b=2, c=2), [1, 2, 2.001], [0.5, 1, 0]),
    (Triangle(a=0, b=1, c=2, height=0.5), [0.5, 1, 1.5], [0.25, 0.5, 0.25]),
    # trapezoid: feet, plateau ends, sides
    (
        Trapezoid(a=0, b=1, c=2, d=4),
        [-1, 0, 0.5, 1, 1.5, 2, 3, 4, 5],
        [0, 0, 0.5, 1, 1, 1, 0.5, 0, 0],
    ),
    (Trapezoid(a=1, b=1, c=2, d=3), [0.999, 1, 2.5], [0, 1, 0.5]),
    (Trapezoid(a=0, b=1, c=2, d=2), [0.5, 2, 2.001], [0.5, 1, 0]),
    # open shoulders
    (Trapezoid(a=-INF, b=-INF, c=0, d=1), [-INF, -1e300, 0, 0.25, 1, 2], [1, 1, 1, 0.75, 0, 0]),
    (Trapezoid(a=0, b=1, c=INF, d=INF), [-1, 0.5, 1, 1e300, INF], [0, 0.5, 1, 1, 1]),
    (Trapezoid(a=-INF, b=0, c=1, d=2), [-5, 0.5, 1.5], [1, 1, 0.5]),
    # gaussian: exp(-1/2) one sigma away
    (Gaussian(mean=1, sigma=2), [1, 3, -1, INF], [1, math.exp(-0.5), math.exp(-0.5), 0]),
    # bell: 1/2 at |x - c| = w; 1/(1 + 2^(2s)) at 2w
    (Bell(center=0, width=2, slope=1), [0, 2, -2, 4], [1, 0.5, 0.5, 0.2]),
    (Bell(center=1, width=1, slope=2), [1, 3, 2], [1, 1 / 17, 0.5]),
    # sigmoid: 1/2 at the centre, logistic elsewhere, no overflow far out
    (
        Sigmoid(center=0, slope=2),
        [0, 1, -1, -1e6, 1e6],
        [0.5, 1 / (1 + E**-2), 1 / (1 + E**2), 0, 1],
    ),
    (Sigmoid(center=1, slope=-1), [1, 2, -INF], [0.5, 1 / (1 + E), 1]),
    # points: interpolation, ends held, vertical step
    (
        Points(points=[(0, 0), (1, 1), (3, 0.5)]),
        [-5, 0, 0.5, 1, 2, 3, 9],
        [0, 0, 0.5, 1, 0.75, 0.5, 0.5],
    ),
    (Points(points=[(0, 0), (1, 0), (1, 1), (2, 1)]), [0.999, 1, 1.5, 7], [0, 1, 1, 1]),
    # constant: not clipped to [0, 1]
    (Constant(value=3.5), [-1e9, 0, 2], [3.5, 3.5, 3.5]),
]


@pytest.mark.parametrize(("term", "x", "expected"), HAND_VALUES, ids=lambda v: str(v)[:40])
def test_membership_matches_hand_derived_values(
    term: TermBase, x: list[float], expected: list[float]
) -> None:
    np.testing.assert_allclose(term.membership(x), expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("term", [t for t, _, _ in HAND_VALUES], ids=lambda t: t.type)
def test_nan_input_gives_nan_membership(term: TermBase) -> None:
    y = term.membership([np.nan, 0.5])
    assert np.isnan(y[0])
    assert not np.isnan(y[1])


@pytest.mark.parametrize("term", [t for t, _, _ in HAND_VALUES], ids=lambda t: t.type)
def test_membership_keeps_the_shape_of_at_least_1d_input(term: TermBase) -> None:
    assert term.membership(0.5).shape == (1,)
    assert term.membership(np.zeros((2, 3))).shape == (2, 3)
    assert term.membership([]).shape == (0,)


def test_linear_evaluates_weighted_sum_of_inputs_plus_constant() -> None:
    term = Linear(coefficients={"d": 2.0, "e": -1.0}, constant=0.5)
    out = term.evaluate({"d": np.array([1.0, 2.0]), "e": np.array([0.0, 3.0]), "x": [9, 9]}, 2)
    np.testing.assert_allclose(out, [2.5, 1.5])
    np.testing.assert_allclose(Linear(constant=-1.0).evaluate({}, 3), [-1.0, -1.0, -1.0])


def test_linear_broadcasts_scalar_inputs_to_the_batch() -> None:
    out = Linear(coefficients={"d": 3.0}).evaluate({"d": 2.0}, 4)
    np.testing.assert_allclose(out, [6.0] * 4)


def test_linear_with_missing_input_raises_input_error_naming_it() -> None:
    term = Linear(coefficients={"d": 2.0, "e": -1.0})
    with pytest.raises(InputError, match=r"\['e'\].*got inputs \['d'\]"):
        term.evaluate({"d": [1.0]}, 1)


def test_linear_has_no_membership() -> None:
    with pytest.raises(TypeError, match="no membership"):
        Linear(coefficients={"d": 1.0}).membership([0.0])


def test_constant_evaluates_to_its_value_for_the_batch() -> None:
    np.testing.assert_array_equal(Constant(value=-2.0).evaluate({"d": [1, 2]}, 2), [-2.0, -2.0])


def test_sugeno_terms_are_constant_and_linear_only() -> None:
    sugeno = {name for name, cls in TERM_TYPES.items() if not issubclass(cls, MembershipTerm)}
    assert sugeno == {"constant", "linear"}
    assert is_sugeno_term(Constant(value=1.0))
    assert is_sugeno_term(Linear())
    assert not any(is_sugeno_term(t) for t, _, _ in HAND_VALUES if t.type != "constant")


# ------------------------------------------------------------------------------ strategies

coord = st.floats(-100, 100, allow_nan=False)
positive = st.floats(1e-3, 100)


def _spaced(values: list[float]) -> bool:
    """Vertices either coincide or are at least 1e-3 apart (keeps slopes well conditioned)."""
    gaps = np.diff(values)
    return bool(np.all((gaps == 0) | (gaps >= 1e-3)))


@st.composite
def triangles(draw: st.DrawFn) -> Triangle:
    a, b, c = sorted(draw(st.lists(coord, min_size=3, max_size=3)))
    assume(a < c and _spaced([a, b, c]))
    return Triangle(a=a, b=b, c=c, height=draw(st.sampled_from([1.0, 0.5])))


@st.composite
def trapezoids(draw: st.DrawFn) -> Trapezoid:
    a, b, c, d = sorted(draw(st.lists(coord, min_size=4, max_size=4)))
    assume(a < d and _spaced([a, b, c, d]))
    if draw(st.booleans()):
        a, b = -INF, -INF
    if draw(st.booleans()):
        c, d = INF, INF
    return Trapezoid(a=a, b=b, c=c, d=d)


@st.composite
def points_terms(draw: st.DrawFn) -> Points:
    xs = sorted(draw(st.lists(coord, min_size=2, max_size=8)))
    assume(_spaced(xs))
    ys = draw(st.lists(st.floats(0, 1), min_size=len(xs), max_size=len(xs)))
    return Points(points=list(zip(xs, ys, strict=True)))


gaussians = st.builds(Gaussian, mean=coord, sigma=positive)
bells = st.builds(Bell, center=coord, width=positive, slope=st.floats(0.1, 10))
sigmoids = st.builds(
    Sigmoid, center=coord, slope=st.one_of(st.floats(-50, -1e-3), st.floats(1e-3, 50))
)
piecewise = st.one_of(triangles(), trapezoids(), points_terms())
membership_terms = st.one_of(piecewise, gaussians, bells, sigmoids)
xs_arrays = st.lists(
    st.one_of(st.floats(-300, 300), st.sampled_from([-INF, INF, 0.0])), min_size=1, max_size=30
)


# ------------------------------------------------------------------------------ properties


@settings(max_examples=200, deadline=None)
@given(term=membership_terms, x=xs_arrays)
def test_memberships_lie_in_unit_interval(term: MembershipTerm, x: list[float]) -> None:
    y = term.membership(x)
    assert np.all((y >= 0.0) & (y <= 1.0))


@settings(max_examples=100, deadline=None)
@given(term=membership_terms, x=xs_arrays)
def test_membership_of_a_scalar_equals_that_element_of_an_array_call(
    term: MembershipTerm, x: list[float]
) -> None:
    batch = term.membership(np.array(x))
    singles = np.concatenate([term.membership(v) for v in x])
    np.testing.assert_array_equal(singles, batch)


@settings(max_examples=200, deadline=None)
@given(term=piecewise, x=xs_arrays)
def test_piecewise_linear_breakpoints_interpolate_to_membership(
    term: MembershipTerm, x: list[float]
) -> None:
    pl = term.piecewise_linear()
    assert pl is not None
    xs, ys = pl
    assert np.all(np.diff(xs) >= 0) and np.all(np.isfinite(xs))
    # probe the vertices themselves and their neighbours too
    probe = np.concatenate([x, xs, np.nextafter(xs, -INF), np.nextafter(xs, INF)])
    np.testing.assert_allclose(np.interp(probe, xs, ys), term.membership(probe), atol=1e-9)


def test_curved_and_sugeno_families_have_no_breakpoints() -> None:
    for term in (
        Gaussian(mean=0, sigma=1),
        Bell(center=0, width=1, slope=1),
        Sigmoid(center=0, slope=1),
        Constant(value=1),
        Linear(),
    ):
        assert term.piecewise_linear() is None


@settings(max_examples=100, deadline=None)
@given(term=membership_terms, x=xs_arrays)
def test_membership_vanishes_outside_the_support(term: MembershipTerm, x: list[float]) -> None:
    lo, hi = term.support()
    xa = np.array(x)
    outside = (xa < lo) | (xa > hi)
    assert np.all(term.membership(xa)[outside] <= SUPPORT_TOLERANCE * (1 + 1e-9))


def test_support_of_curved_families_is_where_membership_reaches_tolerance() -> None:
    for term in (Gaussian(mean=1, sigma=2), Bell(center=-1, width=0.5, slope=3)):
        lo, hi = term.support()
        np.testing.assert_allclose(term.membership([lo, hi]), SUPPORT_TOLERANCE, rtol=1e-6)
    lo, hi = Sigmoid(center=2, slope=4).support()
    assert hi == INF
    np.testing.assert_allclose(Sigmoid(center=2, slope=4).membership(lo), SUPPORT_TOLERANCE)
    lo, hi = Sigmoid(center=2, slope=-4).support()
    assert lo == -INF
    np.testing.assert_allclose(Sigmoid(center=2, slope=-4).membership(hi), SUPPORT_TOLERANCE)


def test_support_of_piecewise_families() -> None:
    assert Triangle(a=0, b=1, c=3).support() == (0, 3)
    assert Trapezoid(a=-INF, b=-INF, c=0, d=1).support() == (-INF, 1)
    assert Points(points=[(0, 0), (1, 0), (2, 1), (3, 0), (4, 0)]).support() == (1, 3)
    assert Points(points=[(0, 1), (1, 0)]).support() == (-INF, 1)
    lo, hi = Points(points=[(0, 0), (1, 0)]).support()
    assert math.isnan(lo) and math.isnan(hi)
    assert Constant(value=2).support() == (-INF, INF)


# --------------------------------------------------------------- agreement with fuzzylite


def _fuzzylite(term: MembershipTerm) -> Any:
    h = term.height
    if isinstance(term, Triangle):
        return fl.Triangle("t", term.a, term.b, term.c, h)
    if isinstance(term, Trapezoid):
        return fl.Trapezoid("t", term.a, term.b, term.c, term.d, h)
    if isinstance(term, Gaussian):
        return fl.Gaussian("t", term.mean, term.sigma, h)
    if isinstance(term, Bell):
        return fl.Bell("t", term.center, term.width, term.slope, h)
    if isinstance(term, Sigmoid):
        return fl.Sigmoid("t", term.center, term.slope, h)
    assert isinstance(term, Points)
    return fl.Discrete("t", np.array(term.points, dtype=float), h)


@requires_fuzzylite
@settings(max_examples=200, deadline=None)
@given(term=membership_terms, x=xs_arrays)
def test_membership_agrees_with_pyfuzzylite(term: MembershipTerm, x: list[float]) -> None:
    probe = np.array([*x, np.nan])
    with np.errstate(all="ignore"):
        expected = _fuzzylite(term).membership(probe)
    np.testing.assert_allclose(term.membership(probe), expected, rtol=1e-12, atol=1e-300)


@requires_fuzzylite
def test_constant_and_linear_agree_with_pyfuzzylite() -> None:
    rng = np.random.default_rng(0)
    d, e = rng.uniform(-5, 5, (2, 50))
    engine = fl.Engine(input_variables=[fl.InputVariable("d", -5, 5), fl.InputVariable("e", -5, 5)])
    engine.input_variables[0].value, engine.input_variables[1].value = d, e
    expected = fl.Linear("z", [1.5, -0.25, 2.0], engine).membership(0.0)
    ours = Linear(coefficients={"d": 1.5, "e": -0.25}, constant=2.0).evaluate({"d": d, "e": e}, 50)
    np.testing.assert_allclose(ours, expected, rtol=1e-12)
    np.testing.assert_array_equal(
        Constant(value=0.7).membership(d), fl.Constant("c", 0.7).membership(d)
    )


# ------------------------------------------------------------------------------ validation


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"type": "triangle", "a": 2, "b": 1, "c": 3}, r"a <= b <= c.*a=2.0, b=1.0, c=3.0"),
        ({"type": "triangle", "a": 1, "b": 1, "c": 1}, r"a < c"),
        ({"type": "triangle", "a": 0, "b": INF, "c": 3}, r"b\n.*expected a finite number, got inf"),
        ({"type": "triangle", "a": 0, "b": math.nan, "c": 3}, r"b\n.*finite number, got nan"),
        ({"type": "triangle", "a": 0, "b": 1, "c": 3, "d": 4}, r"d\n.*Extra inputs"),
        ({"type": "triangle", "a": 0, "b": True, "c": 3}, r"b\n.*expected a number, got True"),
        ({"type": "triangle", "a": 0, "b": "1", "c": 3}, r"b\n.*expected a number, got '1'"),
        ({"type": "triangle", "a": 0, "c": 3}, r"b\n.*Field required"),
        ({"type": "trapezoid", "a": 0, "b": 2, "c": 1, "d": 4}, r"a <= b <= c <= d.*b=2.0, c=1.0"),
        ({"type": "trapezoid", "a": 0, "b": 1, "c": 2, "d": -INF}, r"got d=-inf"),
        ({"type": "trapezoid", "a": INF, "b": INF, "c": INF, "d": INF}, r"got a=inf, b=inf"),
        ({"type": "trapezoid", "a": 0, "b": 1, "c": 2, "d": math.nan}, r"d\n.*got nan"),
        ({"type": "gaussian", "mean": 0, "sigma": 0}, r"sigma\n.*expected sigma > 0, got 0.0"),
        ({"type": "gaussian", "mean": 0, "sigma": -1}, r"sigma\n.*got -1.0"),
        ({"type": "bell", "center": 0, "width": -1, "slope": 1}, r"width\n.*> 0, got -1.0"),
        ({"type": "bell", "center": 0, "width": 1, "slope": 0}, r"slope\n.*> 0, got 0.0"),
        ({"type": "sigmoid", "center": 0, "slope": 0}, r"slope\n.*non-zero slope, got 0.0"),
        ({"type": "points", "points": [[0, 0]]}, r"points\n.*at least 2 points, got 1"),
        (
            {"type": "points", "points": [[1, 0], [0, 1]]},
            r"non-decreasing x, got x=0.0 at points\[1\]",
        ),
        (
            {"type": "points", "points": [[0, 0], [1, 1.5]]},
            r"y in \[0, 1\], got y=1.5 at points\[1\]",
        ),
        ({"type": "triangle", "a": 0, "b": 1, "c": 2, "height": 2}, r"height\n.*\[0, 1\], got 2.0"),
        ({"type": "constant", "value": INF}, r"value\n.*finite number"),
        ({"type": "linear", "coefficients": {"d": "x"}}, r"coefficients.d\n.*expected a number"),
        ({"type": "triangel", "a": 0, "b": 1, "c": 2}, r"does not match any of the expected tags"),
    ],
)
def test_invalid_parameters_raise_validation_error_naming_the_fields(
    data: dict[str, Any], match: str
) -> None:
    with pytest.raises(ValidationError, match=match):
        TERM.validate_python(data)


def test_spelled_out_infinities_make_open_shoulders() -> None:
    term = TERM.validate_python({"type": "trapezoid", "a": "-inf", "b": "-.inf", "c": 0, "d": 1})
    assert term == Trapezoid(a=-INF, b=-INF, c=0, d=1)


def test_terms_are_frozen_and_hashable() -> None:
    term = Triangle(a=0, b=1, c=2)
    with pytest.raises(ValidationError, match="frozen"):
        term.a = 5  # type: ignore[misc]
    lin = Linear(coefficients={"d": 1.0})
    assert len({term, Triangle(a=0, b=1, c=2), lin, Linear(coefficients={"d": 1.0})}) == 2


def test_numeric_parameters_are_keyword_only() -> None:
    with pytest.raises(TypeError):
        Triangle(0, 1, 2)  # type: ignore[misc]


# ------------------------------------------------------------------------ registry, params


def test_registry_lists_families_in_order_under_their_type_names() -> None:
    assert list(TERM_TYPES) == [
        "triangle",
        "trapezoid",
        "gaussian",
        "bell",
        "sigmoid",
        "constant",
        "linear",
        "points",
        # fuzzylite's further families (fuzzyrled.terms_extra)
        "ramp",
        "rectangle",
        "s_shape",
        "z_shape",
        "pi_shape",
        "cosine",
        "concave",
        "spike",
        "binary",
        "gaussian_product",
        "sigmoid_difference",
        "sigmoid_product",
        "arc",
        "semi_ellipse",
        "function",
    ]
    for name, cls in TERM_TYPES.items():
        assert cls.model_fields["type"].default == name
        assert issubclass(cls, TermBase)


@pytest.mark.parametrize(
    "term",
    [t for t, _, _ in HAND_VALUES] + [Linear(coefficients={"d": 2.0}, constant=1.0)],
    ids=lambda t: t.type,
)
def test_to_params_round_trips_through_the_discriminated_union(term: TermBase) -> None:
    params = term.to_params()
    assert next(iter(params)) == "type"
    assert TERM.validate_python(params) == term


def test_to_params_omits_defaults_and_uses_lists() -> None:
    assert Triangle(a=0, b=1, c=2).to_params() == {"type": "triangle", "a": 0, "b": 1, "c": 2}
    assert list(Triangle(a=0, b=1, c=2, height=0.5).to_params().items())[-1] == ("height", 0.5)
    assert Points(points=[(0, 0), (1, 1)]).to_params() == {
        "type": "points",
        "points": [[0, 0], [1, 1]],
    }
    assert Linear(coefficients={"d": 2}).to_params() == {"type": "linear", "coefficients": {"d": 2}}


def test_union_has_a_json_schema_with_every_family() -> None:
    schema = TERM.json_schema()
    assert set(schema["discriminator"]["mapping"]) == set(TERM_TYPES)
