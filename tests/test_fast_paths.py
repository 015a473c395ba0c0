"""The table path gives the numbers of the reference path (exactness, not speed).

- the table path against the engine's reference (rule-strength) path, on the paper's table;
- piecewise-linear membership tables against the terms of pyfuzzylite's example engines;
- a scalar call and a batch call, and a batch and its rows, give the same bits;
- the planner refuses non-finite inputs, the controller wrapper broadcasts, the sonar's batch
  reading is its single readings.
"""

from __future__ import annotations

import importlib.util
import math
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fuzzyrled
from fuzzyrled import InputError
from fuzzyrled.errors import NonFiniteWarning
from fuzzyrled.piecewise import PiecewiseLinearTable
from plant.arm import TwoLinkArm
from plant.motor import Motors
from plant.obstacles import Disc, Segment
from plant.planner import FuzzyPlanner
from plant.robust import NominalModel, RobustGains, control
from plant.sensing import sense

pytestmark = pytest.mark.filterwarnings("ignore::fuzzyrled.errors.RangeWarning")  # clamps

PAPER = fuzzyrled.load_builtin("rled_avoidance")
CTL = fuzzyrled.compile(PAPER)


def _paper_points(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Random points over (and beyond) both ranges, plus every pair of breakpoints."""
    table = CTL.table("F")
    rng = np.random.default_rng(seed)
    grid_d, grid_e = (g.ravel() for g in np.meshgrid(table.row_breakpoints, table.col_breakpoints))
    d = np.concatenate([rng.uniform(-3.0, 3.0, n), grid_d, np.nextafter(grid_d, 9.0)])
    e = np.concatenate([rng.uniform(-3.3, 3.3, n), grid_e, np.nextafter(grid_e, -9.0)])
    return d, e


# ------------------------------------------------------------------ the table path


def test_paper_table_path_equals_the_reference_path_to_1e_12() -> None:
    assert CTL.factorised  # the call takes the table path, evaluate the reference path
    d, e = _paper_points(100_000)
    reference = CTL.evaluate({"d": d, "e": e}).outputs["F"]
    np.testing.assert_allclose(CTL({"d": d, "e": e})["F"], reference, rtol=0, atol=1e-12)


def test_paper_table_path_keeps_the_table_antisymmetry() -> None:
    d, e = _paper_points(5_000, seed=2)
    np.testing.assert_allclose(
        CTL({"d": -d, "e": -e})["F"], -CTL({"d": d, "e": e})["F"], rtol=0, atol=1e-15
    )


@pytest.mark.parametrize("no_fire", ["default", "nan", "hold"])
def test_policies_on_the_table_path_equal_the_reference_path(no_fire: str) -> None:
    data = _two_inputs().to_data()
    data["outputs"]["z"]["no_fire"] = no_fire
    data["inputs"]["y"]["out_of_range"] = "ignore"
    ctl = fuzzyrled.compile(fuzzyrled.Ruleset.model_validate(data))
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-1, 2, 400), rng.uniform(-1, 2, 400)
    x[::7] = np.nan
    previous = {"z": rng.uniform(-1, 1, 400)}
    for kwargs in ({}, {"previous": previous}, {"sequence": True}):
        got = ctl({"x": x, "y": y}, allow_nan=True, **kwargs)["z"]  # type: ignore[arg-type]
        want = ctl.evaluate({"x": x, "y": y}, allow_nan=True, **kwargs)  # type: ignore[arg-type]
        want = want.outputs["z"]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-15, err_msg=str(kwargs))


def _fll_examples() -> list[Path]:
    spec = importlib.util.find_spec("fuzzylite")
    if spec is None or spec.origin is None:
        return []
    return sorted((Path(spec.origin).parent / "examples").rglob("*.fll"))


def test_membership_tables_match_the_terms_of_the_conformance_engines() -> None:
    files = _fll_examples()
    if not files:
        pytest.skip("pyfuzzylite's example engines are not installed")
    from fuzzyrled.io import fll

    checked = 0
    rng = np.random.default_rng(0)
    for path in files:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ruleset = fll.load(path)
        for var in ruleset.inputs.values():
            terms = list(var.terms.values())
            table = PiecewiseLinearTable.from_terms(terms)
            if table is None:
                continue
            lo, hi = var.range
            x = np.concatenate([rng.uniform(lo, hi, 500), table.breakpoints, [lo, hi]])
            want = np.stack([t.membership(x) for t in terms], axis=-1)
            np.testing.assert_allclose(table.memberships(x), want, rtol=0, atol=1e-12)
            checked += 1
    assert checked >= 20  # 46 piecewise-linear input variables in pyfuzzylite 8.0.6


# ------------------------------------------------------------------ the planner


class _Through:
    """Stand-in that forwards to the compiled controller (so the planner cannot bypass it)."""

    def __init__(self) -> None:
        self.inputs, self.outputs = CTL.inputs, CTL.outputs

    def __call__(self, inputs: Mapping[str, npt.ArrayLike]) -> Mapping[str, np.ndarray]:
        return CTL(inputs)


def test_planner_still_refuses_non_finite_inputs_through_the_controller() -> None:
    planner = FuzzyPlanner.from_ruleset("rled_avoidance", f_max=(150.0, 60.0))
    with pytest.raises(InputError, match="finite"):
        planner([math.nan, 0.0], [0.0, 0.0])


# ------------------------------------------------------------------ robust controller


def test_control_fields_take_the_broadcast_shape_of_all_inputs() -> None:
    nominal = NominalModel(TwoLinkArm(), Motors())
    out = control(np.zeros((4, 2)), [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
                  nominal=nominal, gains=RobustGains())
    assert all(getattr(out, k).shape == (4, 2) for k in ("a", "eta", "voltage", "gamma1"))


# ------------------------------------------------------------------ sonar


OBSTACLES = (
    Disc(center=(1.9, 1.4), radius=0.15, velocity=(0.0, -0.3)),
    Disc(center=(3.4, 0.2), radius=0.15),
    Segment(start=(-1.0, -1.0), end=(-1.0, 1.0), thickness=0.05, appear_at=1.0),
)


class _Arm:
    lengths = (1.2, 1.1)


def test_a_batch_reading_equals_the_single_readings() -> None:
    rng = np.random.default_rng(0)
    q = rng.uniform(-math.pi, math.pi, (50, 2))
    t = rng.uniform(0.0, 3.0, 50)
    batch = sense(_Arm(), q, OBSTACLES, t)
    for b in range(0, 50, 7):
        one = sense(_Arm(), q[b], OBSTACLES, t[b])
        np.testing.assert_array_equal(batch.d[b], one.d)
        np.testing.assert_array_equal(batch.nearest[b], one.nearest)
        assert batch.clearance[b] == one.clearance


# ------------------------------------------------------------------ the controller's call: scalars


def _two_inputs(**overrides: object) -> fuzzyrled.Ruleset:
    """x, y on [0, 1] (a range bound at zero), z clipped to [-0.5, 0.75], default 0.25."""
    tri = {"lo": {"type": "triangle", "a": 0, "b": 0, "c": 1},
           "hi": {"type": "triangle", "a": 0, "b": 1, "c": 1}}
    data: dict = {
        "name": "t",
        "inputs": {"x": {"range": [0, 1], "terms": tri}, "y": {"range": [0, 1], "terms": tri}},
        "outputs": {"z": {"range": [-0.5, 0.75], "clip": True, "no_fire": "default",
                          "default": 0.25, "terms": {"neg": {"type": "constant", "value": -1},
                                                     "pos": {"type": "constant", "value": 1}}}},
        "operators": {"and": "product"},
        "defuzzifier": "weighted_average",
        "rules": {"list": ["if x is lo and y is lo then z is neg",
                           "if x is hi and y is hi then z is pos with 0.5"]},
    }
    data.update(overrides)
    return fuzzyrled.Ruleset.model_validate(data)


TWO = fuzzyrled.compile(_two_inputs())
_edge = st.sampled_from([-0.0, 0.0, 1.0, -1e-300, 5e-324, 1.0000000000000002, 3.0, -7.0])


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.one_of(st.floats(-2, 3), _edge), st.one_of(st.floats(-2, 3), _edge)),
             min_size=1, max_size=30),
    st.data(),
)
def test_scalar_call_gives_the_bits_of_its_row_with_clamp_default_and_clip(
    points: list[tuple[float, float]], data: st.DataObject
) -> None:
    assert TWO.factorised
    x, y = (np.array(v) for v in zip(*points, strict=True))
    batch = TWO({"x": x, "y": y})["z"]
    i = data.draw(st.integers(0, len(x) - 1))
    alone = TWO({"x": float(x[i]), "y": float(y[i])})["z"]
    assert type(alone) is float
    assert alone == batch[i] and math.copysign(1, alone) == math.copysign(1, batch[i])
    # 0-d arrays and one-element lists take the array path: the same bits, as an array
    for xi, yi in ((np.array(x[i]), np.array(y[i])), (np.float64(x[i]), [y[i]])):
        assert TWO({"x": xi, "y": yi})["z"].tolist() == [alone]


def test_scalar_call_checks_like_an_array_call() -> None:
    for d in (math.nan, math.inf, -math.inf):
        for value in (d, np.array([d])):
            with pytest.raises(InputError, match=r"input 'd' row 0: expected a finite number"):
                CTL({"d": value, "e": 0.0})
    with pytest.raises(InputError, match=r"input 'e' row 0: expected a finite number, got inf"):
        CTL({"d": 0.0, "e": math.inf}, allow_nan=True)
    # NaN let through: nothing fires, the default (0.0); the same through the array path
    assert CTL({"d": math.nan, "e": 0.5}, allow_nan=True)["F"] == 0.0
    assert CTL({"d": [math.nan], "e": [0.5]}, allow_nan=True)["F"].tolist() == [0.0]
    with pytest.raises(InputError, match=r"missing input\(s\) 'e' \(expected d, e\)"):
        CTL({"d": 0.0})
    with pytest.raises(InputError, match=r"unknown input 'dd'.*did you mean 'd'"):
        CTL({"dd": 0.0, "e": 0.0})
    with pytest.raises(InputError, match=r"unknown input 'f'"):
        CTL({"d": 0.0, "e": 0.0, "f": 1.0})
    with pytest.raises(InputError, match="input 'e': expected numbers, got 'abc'"):
        CTL({"d": 0.0, "e": "abc"})
    with pytest.raises(InputError, match=r"input shapes do not broadcast \(d: \(2,\), e: \(3,\)\)"):
        CTL({"d": [0.0, 1.0], "e": [0.0, 1.0, 2.0]})


def test_error_policy_and_hold_take_the_checked_path_for_scalars_too() -> None:
    strict = _two_inputs().to_data()
    strict["inputs"]["x"]["out_of_range"] = "error"
    ctl = fuzzyrled.compile(fuzzyrled.Ruleset.model_validate(strict))
    assert ctl.factorised
    with pytest.raises(InputError, match=r"input 'x' row 0: 1.5 is outside its range \[0, 1\]"):
        ctl({"x": 1.5, "y": 0.5})
    assert ctl({"x": 0.5, "y": 0.5})["z"] == TWO({"x": 0.5, "y": 0.5})["z"]
    hold = _two_inputs().to_data()
    hold["outputs"]["z"]["no_fire"] = "hold"
    held = fuzzyrled.compile(fuzzyrled.Ruleset.model_validate(hold))
    # x = 1, y = 0: no rule fires -> the previous value
    assert held({"x": 1.0, "y": 0.0}, previous={"z": 0.125})["z"] == 0.125


# ------------------------------------------------------------------ the general path


def _general_engines() -> list[tuple[str, fuzzyrled.Ruleset]]:
    """Mamdani, Sugeno, Tsukamoto, chained, aggregated and hedged engines."""
    engines = [("tipper", fuzzyrled.load_builtin("tipper")),
               ("sugeno_linear", fuzzyrled.load_builtin("sugeno_linear"))]
    wanted = ("mamdani/simple_dimmer_chained", "mamdani/octave/mamdani_tip_calculator",
              "tsukamoto/tsukamoto", "takagi_sugeno/octave/linear_tip_calculator",
              "mamdani/laundry", "takagi_sugeno/matlab/slcpp1", "hybrid/tipper")
    from fuzzyrled.io import fll

    for path in _fll_examples():
        name = next((w for w in wanted if path.as_posix().endswith(f"/{w}.fll")), None)
        if name is not None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                engines.append((name, fll.load(path)))
    return engines


GENERAL = [(name, fuzzyrled.compile(rs)) for name, rs in _general_engines()]


@pytest.mark.parametrize(("name", "ctl"), GENERAL, ids=[n for n, _ in GENERAL])
def test_general_path_rows_alone_give_their_bits_inside_the_batch(name: str, ctl: object) -> None:
    assert isinstance(ctl, fuzzyrled.Controller) and not ctl.factorised
    rng = np.random.default_rng(0)
    n = 300  # above the Mamdani chunk for a resolution of 1000: several chunks
    inputs = {k: rng.uniform(*v.range, n) for k, v in ctl.ruleset.inputs.items()}
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        batch = ctl(inputs)
        for i in (0, 1, 137, n - 1):
            alone = ctl({k: float(v[i]) for k, v in inputs.items()})
            for out in ctl.outputs:
                assert type(alone[out]) is float
                np.testing.assert_array_equal(alone[out], batch[out][i], err_msg=f"{out} {i}")


def test_piecewise_linear_memberships_in_the_strengths_equal_the_terms() -> None:
    terms = {
        "a": {"type": "trapezoid", "a": "-inf", "b": "-inf", "c": 0.2, "d": 0.4},
        "b": {"type": "triangle", "a": 0.2, "b": 0.5, "c": 0.5},
        "c": {"type": "points", "points": [[0.3, 0.0], [0.6, 0.8], [0.6, 0.3], [0.9, 1.0]]},
        "d": {"type": "trapezoid", "a": 0.6, "b": 0.9, "c": "inf", "d": "inf", "height": 0.7},
    }
    rs = fuzzyrled.Ruleset.model_validate({
        "name": "pl", "inputs": {"x": {"range": [0, 1], "terms": terms}},
        "outputs": {"y": {"range": [0, 1], "terms": {"k": {"type": "constant", "value": 1}}}},
        "defuzzifier": "weighted_average",
        "rules": {"list": ["if x is a then y is k", "if x is b then y is k",
                           "if x is very c then y is k", "if x is d then y is k",
                           "if x is not b then y is k"]},
    })
    ctl = fuzzyrled.compile(rs)
    assert ctl._rules.plans[0].table is not None  # type: ignore[attr-defined]
    x = np.concatenate([np.random.default_rng(0).uniform(-0.5, 1.5, 2000),
                        [0.2, 0.4, 0.5, np.nextafter(0.5, 1), 0.6, np.nextafter(0.6, 0), 0.9]])
    s = ctl.firing_strengths({"x": x})
    t = rs.inputs["x"].terms
    want = np.stack([t["a"].membership(x), t["b"].membership(x), t["c"].membership(x) ** 2,
                     t["d"].membership(x), 1.0 - t["b"].membership(x)], axis=-1)
    np.testing.assert_allclose(s, want, rtol=0, atol=1e-15)


@pytest.mark.parametrize("implication", ["min", "product"])
@pytest.mark.parametrize(
    "aggregation", ["max", "probabilistic_sum", "bounded_sum", "unbounded_sum"]
)
def test_in_place_aggregation_equals_the_norm_functions(implication: str, aggregation: str) -> None:
    from fuzzyrled.inference import aggregate

    data = fuzzyrled.load_builtin("tipper").to_data()
    data["operators"].update(implication=implication, aggregation=aggregation)
    data["outputs"]["tip"]["terms"]["wild"] = {"type": "function", "formula": "x / 15 - 0.5"}
    data["rules"]["list"].append("if service is poor then tip is wild")
    with pytest.warns(NonFiniteWarning, match=r"outputs.tip.terms.wild: formula 'x / 15 - 0.5'"):
        ctl = fuzzyrled.compile(fuzzyrled.Ruleset.model_validate(data))
    out = ctl._outs[0]  # type: ignore[attr-defined]
    assert not out.unit_mu  # the formula term leaves [0, 1]: the accumulator starts from zeros
    rng = np.random.default_rng(1)
    deg = rng.uniform(0.0, 1.0, (len(out.term), 64))  # one row per consequent
    deg[:, :5] = 0.0
    reference = aggregate(out, deg, keep=[])  # the norms' own functions, one array each
    work = tuple(np.full((100, out.x.size), np.nan) for _ in range(3))
    np.testing.assert_array_equal(aggregate(out, deg, work=work), reference)
    plain = fuzzyrled.load_builtin("tipper").to_data()
    plain["operators"].update(implication=implication, aggregation=aggregation)
    out2 = fuzzyrled.compile(fuzzyrled.Ruleset.model_validate(plain))._outs[0]  # type: ignore[attr-defined]
    assert out2.unit_mu  # memberships in [0, 1]: the accumulator starts from the first set
    deg2 = deg[:3]
    np.testing.assert_array_equal(aggregate(out2, deg2, work=work), aggregate(out2, deg2, keep=[]))


def test_batch_weighted_defuzzifiers_equal_the_reference_functions() -> None:
    from fuzzyrled.defuzzify import weighted_average, weighted_sum
    from fuzzyrled.inference import weighted

    rng = np.random.default_rng(2)
    for k in (1, 3, 8, 33, 50):
        w = rng.uniform(0, 1, (200, k))
        w[:3] = 0.0
        z = rng.uniform(-5, 5, (200, k))
        wt, zt = w.T.copy(), z.T.copy()  # one row per consequent
        for got, want in ((weighted("weighted_average", wt, zt), weighted_average(w, z)),
                          (weighted("weighted_sum", wt, zt), weighted_sum(w, z)),
                          (weighted("weighted_average", wt, zt[:, :1]),
                           weighted_average(w, z[0]))):
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)
            assert np.isnan(got[:3]).all() and not np.isnan(got[3:]).any()
    with pytest.raises(ValueError, match="not a weighted defuzzifier: 'centroid'"):
        weighted("centroid", w, z)
