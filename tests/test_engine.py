"""The compiled engine: hand-derived points, invariants, the fast path, policies, peers."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fuzzyrled
from fuzzyrled import InputError, NoRuleFiredError
from fuzzyrled.errors import RangeWarning
from fuzzyrled.model import Ruleset

PAPER = fuzzyrled.load_builtin("rled_avoidance")
CTL = fuzzyrled.compile(PAPER)
LEVELS = {
    "LVB": 1.0,
    "LB": 0.75,
    "LS": 0.5,
    "LVS": 0.25,
    "Z": 0.0,
    "RVS": -0.25,
    "RS": -0.5,
    "RB": -0.75,
    "RVB": -1.0,
}


def minimal(**overrides: object) -> Ruleset:
    data: dict = {
        "name": "t",
        "inputs": {
            "x": {
                "range": [0, 1],
                "terms": {
                    "lo": {"type": "triangle", "a": 0, "b": 0, "c": 1},
                    "hi": {"type": "triangle", "a": 0, "b": 1, "c": 1},
                },
            }
        },
        "outputs": {
            "y": {
                "range": [-1, 1],
                "terms": {
                    "neg": {"type": "constant", "value": -1},
                    "pos": {"type": "constant", "value": 1},
                },
            }
        },
        "defuzzifier": "weighted_average",
        "rules": {"list": ["if x is lo then y is neg", "if x is hi then y is pos"]},
    }
    data.update(overrides)
    return Ruleset.model_validate(data)


# ------------------------------------------------------------------ the paper's ruleset


def test_paper_ruleset_uses_the_factorised_path_and_has_30_rules() -> None:
    assert CTL.factorised
    assert CTL.n_rules == 30
    assert CTL.inputs == ("d", "e") and CTL.outputs == ("F",)


def test_rule_1_far_left_and_big_negative_gives_exactly_ls() -> None:
    # d = -2.5 lies in FL's core (FL = 1, all other d terms 0); e = -2 in BN's core.
    out = CTL({"d": -2.5, "e": -2.0})["F"]
    assert type(out) is float  # scalars in, a Python float out
    assert out == 0.5


def test_four_rules_at_equal_strength_average_their_levels() -> None:
    # d = -0.7: L = CL = 0.5; e = -0.01: SN = Z = 0.5 -> cells RVS, RB, RS, RVB, each 0.25.
    out = CTL({"d": -0.7, "e": -0.01})["F"]
    assert out == pytest.approx((-0.25 - 0.75 - 0.5 - 1.0) / 4, abs=1e-15)


def test_nothing_sensed_gives_pure_attraction() -> None:
    # d = +2.8 (FR = 1); e = 0.5: SP = (1 - 0.5) / 0.98 = 25/49, BP = 24/49 -> RVS and RS.
    out = CTL({"d": 2.8, "e": 0.5})["F"]
    assert out == pytest.approx(-0.25 * 25 / 49 - 0.5 * 24 / 49, abs=1e-15)


def test_every_cell_core_gives_its_level() -> None:
    d_core = {"FL": -2.5, "L": -1.0, "CL": -0.2, "CR": 0.2, "R": 1.0, "FR": 2.5}
    e_core = {"BN": -2.0, "SN": -0.02, "Z": 0.0, "SP": 0.02, "BP": 2.0}
    table = PAPER.rules.table
    assert table is not None
    for e_term, cells in table.cells.items():
        for d_term, cell in zip(PAPER.inputs["d"].term_names, cells, strict=True):
            got = CTL({"d": d_core[d_term], "e": e_core[e_term]})["F"]
            assert got == LEVELS[cell], (e_term, d_term)


def test_paper_table_is_antisymmetric() -> None:
    rng = np.random.default_rng(0)
    d = rng.uniform(-2.8, 2.8, 500)
    e = rng.uniform(-1.5, 1.5, 500)
    np.testing.assert_allclose(
        CTL({"d": d, "e": e})["F"], -CTL({"d": -d, "e": -e})["F"], atol=1e-12
    )


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.floats(-2.8, 2.8), min_size=1, max_size=20),
    st.floats(-3.0, 3.0),
)
def test_weighted_average_lies_in_the_hull_of_fired_consequents(ds: list[float], e: float) -> None:
    d = np.array(ds)
    ev = CTL.evaluate({"d": d, "e": np.full_like(d, e)})
    levels = np.array([LEVELS[t.split()[-1]] for t in CTL.rule_texts])
    for i in range(len(d)):
        fired = ev.strengths[i] > 0
        assert fired.any()
        assert levels[fired].min() - 1e-12 <= ev.outputs["F"][i] <= levels[fired].max() + 1e-12


def test_outputs_keep_the_broadcast_input_shape() -> None:
    d, e = np.meshgrid(np.linspace(-2, 2, 7), np.linspace(-1, 1, 4))
    out = CTL({"d": d, "e": e})["F"]
    assert out.shape == (4, 7)
    assert CTL({"d": np.linspace(-2, 2, 7), "e": 0.0})["F"].shape == (7,)


def test_firing_strengths_have_one_column_per_rule() -> None:
    s = CTL.firing_strengths({"d": [-0.7, 2.8], "e": [-0.01, 0.5]})
    assert s.shape == (2, 30)
    assert s[0].sum() == pytest.approx(1.0)
    np.testing.assert_allclose(np.sort(s[0])[-4:], 0.25)


# ------------------------------------------------------------------ inputs


def test_out_of_range_inputs_are_clamped_by_default_with_one_warning() -> None:
    message = r"1 input value clamped .*\(d 1 of 1 outside \[-2.8, 2.8\]\)$"
    with pytest.warns(RangeWarning, match=message):
        clamped = CTL({"d": 10.0, "e": 0.0})["F"]
    assert clamped == CTL({"d": 2.8, "e": 0.0})["F"]


def test_out_of_range_policy_error_names_input_and_row() -> None:
    rs = minimal(
        inputs={
            "x": {
                "range": [0, 1],
                "out_of_range": "error",
                "terms": {
                    "lo": {"type": "triangle", "a": 0, "b": 0, "c": 1},
                    "hi": {"type": "triangle", "a": 0, "b": 1, "c": 1},
                },
            }
        }
    )
    ctl = fuzzyrled.compile(rs)
    with pytest.raises(InputError, match=r"input 'x' row 2: 1.5 is outside its range \[0, 1\]"):
        ctl({"x": [0.1, 0.2, 1.5]})


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_is_an_error_naming_input_and_row(bad: float) -> None:
    with pytest.raises(InputError, match=r"input 'e' row 1: expected a finite number"):
        CTL({"d": [0.0, 0.0], "e": [0.0, bad]})


def test_missing_and_unknown_inputs_are_named() -> None:
    with pytest.raises(InputError, match="missing input.*'e'"):
        CTL({"d": 0.0})
    with pytest.raises(InputError, match="unknown input 'ee'.*did you mean 'e'"):
        CTL({"d": 0.0, "e": 0.0, "ee": 1.0})


def test_non_numeric_input_is_an_error() -> None:
    with pytest.raises(InputError, match="input 'd': expected numbers"):
        CTL({"d": "left", "e": 0.0})


# ------------------------------------------------------------------ no-fire policies


def _gap_ruleset(policy: str, default: float = 0.0) -> Ruleset:
    # x in (0.4, 0.6) fires no rule.
    return minimal(
        inputs={
            "x": {
                "range": [0, 1],
                "terms": {
                    "lo": {"type": "trapezoid", "a": 0, "b": 0, "c": 0.2, "d": 0.4},
                    "hi": {"type": "trapezoid", "a": 0.6, "b": 0.8, "c": 1, "d": 1},
                },
            }
        },
        outputs={
            "y": {
                "range": [-1, 1],
                "no_fire": policy,
                "default": default,
                "terms": {
                    "neg": {"type": "constant", "value": -1},
                    "pos": {"type": "constant", "value": 1},
                },
            }
        },
    )


def test_no_fire_default_value() -> None:
    out = fuzzyrled.compile(_gap_ruleset("default", 0.25))({"x": [0.1, 0.5, 0.9]})["y"]
    assert out.tolist() == [-1.0, 0.25, 1.0]


def test_no_fire_nan_is_explicit() -> None:
    out = fuzzyrled.compile(_gap_ruleset("nan"))({"x": [0.5]})["y"]
    assert np.isnan(out[0])


def test_no_fire_hold_keeps_each_rows_previous_value() -> None:
    ctl = fuzzyrled.compile(_gap_ruleset("hold", 0.125))
    out = ctl({"x": [0.5, 0.5, 0.9]}, previous={"y": [0.3, np.nan, 0.7]})["y"]
    assert out.tolist() == [0.3, 0.125, 1.0]
    assert ctl({"x": [0.5]})["y"].tolist() == [0.125]


def test_no_fire_error_raises() -> None:
    with pytest.raises(NoRuleFiredError, match="no rule fired for output 'y' at row 1"):
        fuzzyrled.compile(_gap_ruleset("error"))({"x": [0.1, 0.5]})


# ------------------------------------------------------------------ general rules


def test_or_not_hedges_and_weights_by_hand() -> None:
    rs = minimal(
        operators={"and": "min", "or": "max"},
        rules={
            "list": [
                "if x is very lo or x is hi then y is pos with 0.5",
                "if not (x is hi) then y is neg",
            ]
        },
    )
    ctl = fuzzyrled.compile(rs)
    assert not ctl.factorised
    x = 0.25  # lo = 0.75, hi = 0.25
    w1 = 0.5 * max(0.75**2, 0.25)
    w2 = 1 - 0.25
    assert ctl({"x": x})["y"] == pytest.approx((w1 - w2) / (w1 + w2), abs=1e-15)


def test_first_order_sugeno_by_hand() -> None:
    rs = fuzzyrled.load_builtin("sugeno_linear")
    ctl = fuzzyrled.compile(rs)
    x, v = 3.0, 0.2
    terms_x = rs.inputs["x"].terms
    terms_v = rs.inputs["v"].terms
    neg = terms_x["negative"].membership(x)[0]
    zero = terms_x["zero"].membership(x)[0]
    pos = terms_x["positive"].membership(x)[0]
    slow = terms_v["slow"].membership(v)[0]
    fast = terms_v["fast"].membership(v)[0]
    w = np.array([neg, min(zero, slow), 0.5 * min(zero, fast), pos])
    z = np.array([x + 0.5 * v - 2.0, 0.2 * x, 0.0, x - 0.5 * v + 2.0])
    assert ctl({"x": x, "v": v})["y"] == pytest.approx(float(w @ z / w.sum()), rel=1e-14)


def test_weighted_sum_of_the_paper_table_equals_general_path() -> None:
    data = PAPER.to_data()
    data["defuzzifier"] = {"type": "weighted_sum"}
    ctl = fuzzyrled.compile(Ruleset.model_validate(data))
    assert ctl.factorised
    rng = np.random.default_rng(3)
    pts = {"d": rng.uniform(-2.8, 2.8, 300), "e": rng.uniform(-3, 3, 300)}
    np.testing.assert_allclose(ctl(pts)["F"], ctl.evaluate(pts).outputs["F"], atol=1e-12)
    # with full-coverage (sum-to-one) partitions the weighted sum equals the weighted average
    np.testing.assert_allclose(ctl(pts)["F"], CTL(pts)["F"], atol=1e-12)


def test_output_clip_limits_first_order_outputs() -> None:
    data = fuzzyrled.load_builtin("sugeno_linear").to_data()
    data["outputs"]["y"]["range"] = [-1, 1]
    data["outputs"]["y"]["clip"] = True
    ctl = fuzzyrled.compile(Ruleset.model_validate(data))
    out = ctl({"x": np.linspace(-5, 5, 50), "v": 0.0})["y"]
    assert out.min() >= -1 and out.max() <= 1 and (np.abs(out) == 1).any()


# ------------------------------------------------------------------ peers


def _fll_paper() -> str:
    lines = [
        "Engine: rled",
        "InputVariable: d",
        "  enabled: true",
        "  range: -2.8 2.8",
        "  lock-range: true",
    ]
    lines += [
        "  term: FL Trapezoid -2.8 -2.8 -1.8 -1.0",
        "  term: L Triangle -1.8 -1.0 -0.4",
        "  term: CL Trapezoid -1.0 -0.4 0.0 0.0",
        "  term: CR Trapezoid 0.0 0.0 0.4 1.0",
        "  term: R Triangle 0.4 1.0 1.8",
        "  term: FR Trapezoid 1.0 1.8 2.8 2.8",
        "InputVariable: e",
        "  enabled: true",
        "  range: -3.1416 3.1416",
        "  lock-range: true",
        "  term: BN Trapezoid -3.1416 -3.1416 -1.0 -0.02",
        "  term: SN Triangle -1.0 -0.02 0.0",
        "  term: Z Triangle -0.02 0.0 0.02",
        "  term: SP Triangle 0.0 0.02 1.0",
        "  term: BP Trapezoid 0.02 1.0 3.1416 3.1416",
        "OutputVariable: F",
        "  enabled: true",
        "  range: -1 1",
        "  lock-range: false",
        "  aggregation: none",
        "  defuzzifier: WeightedAverage Automatic",
        "  default: nan",
    ]
    lines += [f"  term: {k} Constant {v}" for k, v in LEVELS.items()]
    lines += [
        "RuleBlock: r",
        "  conjunction: AlgebraicProduct",
        "  disjunction: none",
        "  implication: none",
        "  activation: General",
    ]
    lines += [f"  rule: {t}" for t in CTL.rule_texts]
    return "\n".join(lines) + "\n"


def test_paper_ruleset_agrees_with_pyfuzzylite() -> None:
    fl = pytest.importorskip("fuzzylite")
    engine = fl.FllImporter().from_string(_fll_paper())
    rng = np.random.default_rng(0)
    d = rng.uniform(-2.8, 2.8, 2000)
    e = rng.uniform(-3.1, 3.1, 2000)
    engine.input_variable("d").value = d
    engine.input_variable("e").value = e
    engine.process()
    theirs = np.asarray(engine.output_variable("F").value)
    np.testing.assert_allclose(CTL({"d": d, "e": e})["F"], theirs, rtol=0, atol=1e-12)


_TIPPER_FLL = """Engine: tipper
InputVariable: service
  enabled: true
  range: 0 10
  lock-range: true
  term: poor Gaussian 0 1.5
  term: good Gaussian 5 1.5
  term: excellent Gaussian 10 1.5
InputVariable: food
  enabled: true
  range: 0 10
  lock-range: true
  term: rancid Trapezoid -1 -1 1 3
  term: delicious Trapezoid 7 9 11 11
OutputVariable: tip
  enabled: true
  range: 0 30
  lock-range: false
  aggregation: Maximum
  defuzzifier: {defuzzifier} 200
  default: nan
  term: cheap Triangle 0 5 10
  term: average Triangle 10 15 20
  term: generous Triangle 20 25 30
RuleBlock: r
  conjunction: Minimum
  disjunction: Maximum
  implication: Minimum
  activation: General
  rule: if service is poor or food is rancid then tip is cheap
  rule: if service is good then tip is average
  rule: if service is excellent or food is delicious then tip is generous
"""


@pytest.mark.parametrize(
    ("ours", "theirs"),
    [
        ("centroid", "Centroid"),
        ("bisector", "Bisector"),
        ("mom", "MeanOfMaximum"),
        ("som", "SmallestOfMaximum"),
        ("lom", "LargestOfMaximum"),
    ],
)
def test_mamdani_tipper_agrees_with_pyfuzzylite(ours: str, theirs: str) -> None:
    fl = pytest.importorskip("fuzzylite")
    engine = fl.FllImporter().from_string(_TIPPER_FLL.replace("{defuzzifier}", theirs))
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["defuzzifier"] = {"type": ours, "resolution": 200}
    ctl = fuzzyrled.compile(Ruleset.model_validate(data))
    rng = np.random.default_rng(0)
    service = rng.uniform(0, 10, 500)
    food = rng.uniform(0, 10, 500)
    engine.input_variable("service").value = service
    engine.input_variable("food").value = food
    engine.process()
    expected = np.asarray(engine.output_variable("tip").value)
    np.testing.assert_allclose(
        ctl({"service": service, "food": food})["tip"], expected, rtol=0, atol=1e-9
    )


def test_mamdani_tipper_agrees_with_scikit_fuzzy_centroid() -> None:
    skfuzzy = pytest.importorskip("skfuzzy")
    rs = fuzzyrled.load_builtin("tipper")
    ctl = fuzzyrled.compile(rs)
    x = np.linspace(0, 30, 3001)
    tip = rs.outputs["tip"].terms
    for service, food in [(2.0, 5.0), (6.5, 9.8), (9.0, 1.0)]:
        svc = {k: float(t.membership(service)[0]) for k, t in rs.inputs["service"].terms.items()}
        fd = {k: float(t.membership(food)[0]) for k, t in rs.inputs["food"].terms.items()}
        w = [max(svc["poor"], fd["rancid"]), svc["good"], max(svc["excellent"], fd["delicious"])]
        agg = np.max(
            [
                np.fmin(wi, tip[n].membership(x))
                for wi, n in zip(w, ["cheap", "average", "generous"], strict=True)
            ],
            axis=0,
        )
        reference = skfuzzy.defuzz(x, agg, "centroid")
        # ours samples 200 midpoints, skfuzzy integrates piecewise-linearly on 3001 points
        assert ctl({"service": service, "food": food})["tip"] == pytest.approx(
            reference, abs=0.05
        )
