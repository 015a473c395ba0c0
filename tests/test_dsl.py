"""The Python DSL builds the same model as YAML."""

from __future__ import annotations

import math

import numpy as np
import pytest

import fuzzyrled
from fuzzyrled import dsl
from fuzzyrled.errors import RulesetError


def paper_via_dsl() -> fuzzyrled.Ruleset:
    inf = math.inf
    d = dsl.Antecedent(
        "d",
        (-2.8, 2.8),
        units="m",
        description="signed clearance to the nearest sensed obstacle (negative = on the left)",
    )
    d["FL"] = dsl.trapezoid(-inf, -inf, -1.8, -1.0)
    d["L"] = dsl.triangle(-1.8, -1.0, -0.4)
    d["CL"] = dsl.trapezoid(-1.0, -0.4, 0.0, 0.0)
    d["CR"] = dsl.trapezoid(0.0, 0.0, 0.4, 1.0)
    d["R"] = dsl.triangle(0.4, 1.0, 1.8)
    d["FR"] = dsl.trapezoid(1.0, 1.8, inf, inf)
    e = dsl.Antecedent("e", (-3.1416, 3.1416), units="rad")
    e["BN"] = dsl.trapezoid(-inf, -inf, -1.0, -0.02)
    e["SN"] = dsl.triangle(-1.0, -0.02, 0.0)
    e["Z"] = dsl.triangle(-0.02, 0.0, 0.02)
    e["SP"] = dsl.triangle(0.0, 0.02, 1.0)
    e["BP"] = dsl.trapezoid(0.02, 1.0, inf, inf)
    f = dsl.Consequent("F", (-1.0, 1.0))
    levels = {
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
    for name, value in levels.items():
        f[name] = dsl.constant(value)
    table = fuzzyrled.load_builtin("rled_avoidance").rules.table
    assert table is not None
    rules = [
        dsl.Rule(e[row] & d[col], f[cell])
        for row, cells in table.cells.items()
        for col, cell in zip(d.terms, cells, strict=True)
    ]
    return dsl.ControlSystem("rled", rules, and_="product", defuzzifier="weighted_average").ruleset


def test_dsl_paper_ruleset_evaluates_like_the_yaml_one() -> None:
    ours = fuzzyrled.compile(paper_via_dsl())
    yaml_ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
    rng = np.random.default_rng(0)
    pts = {"d": rng.uniform(-2.8, 2.8, 400), "e": rng.uniform(-3, 3, 400)}
    assert ours.factorised
    np.testing.assert_allclose(ours(pts)["F"], yaml_ctl(pts)["F"], atol=1e-12)


def test_dsl_model_dumps_to_yaml_and_loads_back_equal() -> None:
    rs = paper_via_dsl()
    assert fuzzyrled.loads(fuzzyrled.dumps(rs)) == rs


def test_operators_hedges_and_weights_become_sentences() -> None:
    x = dsl.Antecedent("x", (0, 1))
    x["lo"] = dsl.triangle(0, 0, 1)
    x["hi"] = dsl.triangle(0, 1, 1)
    v = dsl.Antecedent("v", (0, 1))
    v["slow"] = dsl.gaussian(0, 0.3)
    y = dsl.Consequent("y", (0, 1))
    y["a"] = dsl.triangle(0, 0, 1)
    y["b"] = dsl.triangle(0, 1, 1)
    rules = [
        dsl.Rule((x["lo"] | x["hi"].very) & ~v["slow"], y["a"], weight=0.5),
        dsl.Rule(x["hi"].hedged("not"), [y["b"]]),
    ]
    rs = dsl.ControlSystem("h", rules, aggregation="max").ruleset
    assert rs.rules.sentences == (
        "if (x is lo or x is very hi) and not v is slow then y is a with 0.5",
        "if x is not hi then y is b",
    )
    assert set(rs.inputs) == {"x", "v"} and set(rs.outputs) == {"y"}


def test_dsl_errors_are_ruleset_errors_with_paths() -> None:
    x = dsl.Antecedent("x", (0, 1))
    x["lo"] = dsl.triangle(0, 0, 1)
    y = dsl.Consequent("y", (0, 1))
    y["a"] = dsl.constant(0.2)
    with pytest.raises(RulesetError, match=r"rules.list\[0\]: unknown term of input 'x' 'low'"):
        _ = dsl.ControlSystem(
            "bad", [dsl.Rule(x["low"], y["a"])], defuzzifier="weighted_average"
        ).ruleset


def test_assigning_a_non_term_is_a_type_error() -> None:
    x = dsl.Antecedent("x", (0, 1))
    with pytest.raises(RulesetError, match="expected a term"):
        x["lo"] = (0, 0, 1)  # type: ignore[assignment]


def test_a_numpy_universe_gives_the_range_and_the_resolution_as_scikit_fuzzy_writes_it() -> None:
    service = dsl.Antecedent("service", np.arange(0, 11, 1))
    assert service.range == (0.0, 10.0)
    service["poor"] = dsl.triangle(0, 0, 5)
    tip = dsl.Consequent("tip", np.arange(0, 26, 0.5))  # 52 points
    tip["low"] = dsl.triangle(0, 0, 25)
    system = dsl.ControlSystem("t", [dsl.Rule(service["poor"], tip["low"])])
    ruleset = system.ruleset
    assert ruleset.inputs["service"].range == (0.0, 10.0)
    assert ruleset.outputs["tip"].range == (0.0, 25.5)
    assert ruleset.defuzzifier.resolution == 52
    # an explicit resolution wins
    assert dsl.ControlSystem("t", system.rules, resolution=7).ruleset.defuzzifier.resolution == 7


@pytest.mark.parametrize(
    ("universe", "message"),
    [
        (np.array([3, 2, 1]), r"x.range: expected increasing numbers, got \[3.0, 2.0, 1.0\]"),
        (5, r"x.range: expected a range \(low, high\) or a universe .*got 5$"),
        ((0, float("nan")), r"x.range: expected a range"),
        ("abc", r"x.range: expected a range"),
    ],
)
def test_a_bad_universe_is_refused_at_once(universe: object, message: str) -> None:
    with pytest.raises(RulesetError, match=message):
        dsl.Antecedent("x", universe)  # type: ignore[arg-type]


def test_term_and_system_mistakes_are_our_errors_without_pydantic_links() -> None:
    with pytest.raises(RulesetError) as caught:
        dsl.gaussian(0, -1)
    assert str(caught.value) == "gaussian(0, -1).sigma: expected sigma > 0, got -1.0"
    assert caught.value.__cause__ is None and caught.value.__suppress_context__
    x = dsl.Antecedent("x", (0, 1))
    x["a"] = dsl.triangle(0, 0, 1)
    y = dsl.Consequent("y", (0, 1))
    y["b"] = dsl.triangle(0, 0, 1)
    system = dsl.ControlSystem("s", [dsl.Rule(x["a"], y["b"])], and_="minn")
    message = r"^s.operators.and: unknown value 'minn' .*did you mean 'min'"
    with pytest.raises(RulesetError, match=message) as caught:
        _ = system.ruleset
    assert "pydantic" not in str(caught.value)
