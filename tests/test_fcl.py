"""IEC 61131-7 FCL in and out (jFuzzyLogic's dialect): hand-checked imports and round trips."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from oracles import example_engines, requires_fuzzylite
from test_fll import broken_files, check_broken_file  # tests/ is on sys.path under pytest

import fuzzyrled
from fuzzyrled.errors import RulesetError
from fuzzyrled.io import fcl, fld, fll
from fuzzyrled.io import yaml as fyaml
from fuzzyrled.io.foreign import ConversionWarning, canonical
from fuzzyrled.model import Ruleset

SINGLETONS = """\
(* a zero-order Sugeno controller written by hand *)
FUNCTION_BLOCK hand

VAR_INPUT
    x : REAL;
END_VAR

VAR_OUTPUT
    y : REAL;
END_VAR

FUZZIFY x
    TERM low := (0, 1) (10, 0);
    TERM high := (0, 0) (10, 1);   // no RANGE: the span of the points
END_FUZZIFY

DEFUZZIFY y
    TERM a := 20;
    TERM b := 60;
    METHOD : COGS;
    DEFAULT := 0;
END_DEFUZZIFY

RULEBLOCK No1
    AND : MIN;
    ACT : MIN;
    RULE 1 : IF x IS low THEN y IS a;
    RULE 2 : IF x IS high THEN y IS b WITH 0.5;
END_RULEBLOCK

END_FUNCTION_BLOCK
"""

MAMDANI = """\
FUNCTION_BLOCK tip
VAR_INPUT service : REAL; food : REAL; END_VAR
VAR_OUTPUT tip : REAL; END_VAR
FUZZIFY service
    TERM poor := trian 0 0 4;
    TERM good := gauss 5 1.5;
    RANGE := (0 .. 10);
    LOCK : RANGE;
END_FUZZIFY
FUZZIFY food
    TERM rancid := trape 0 0 1 3;
    TERM tasty := Ramp 5 9;
    RANGE := (0 .. 10);
END_FUZZIFY
DEFUZZIFY tip
    TERM cheap := trian 0 5 10;
    TERM generous := trian 15 22.5 30;
    RANGE := (0 .. 30);
    METHOD : COA;
    DEFAULT := NC;
    LOCK : RANGE;
END_DEFUZZIFY
RULEBLOCK first
    OR : ASUM;
    ACT : PROD;
    ACCU : MAX;
    RULE 1 : IF service IS poor OR food IS rancid THEN tip IS cheap;
    RULE 2 : IF service IS good AND food IS NOT rancid THEN tip IS generous;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""


def same_model(a: Ruleset, b: Ruleset) -> bool:
    return fyaml.dumps(canonical(a)) == fyaml.dumps(canonical(b))


def test_singleton_fcl_is_the_hand_weighted_average() -> None:
    rs = fcl.loads(SINGLETONS)
    assert rs.inputs["x"].range == (0.0, 10.0) and rs.inputs["x"].out_of_range == "ignore"
    assert rs.defuzzifier.type == "weighted_average"
    assert (rs.outputs["y"].no_fire, rs.outputs["y"].default) == ("default", 0.0)
    # x = 4: low 0.6 -> 20; high 0.4 * 0.5 -> 60
    assert fuzzyrled.compile(rs)({"x": 4.0})["y"] == pytest.approx(30.0, rel=1e-14)


def test_fcl_blocks_map_onto_the_model() -> None:
    rs = fcl.loads(MAMDANI, "tip.fcl")
    ops = rs.operators
    assert (ops.or_, ops.implication, ops.aggregation) == ("probabilistic_sum", "product", "max")
    assert rs.defuzzifier.type == "bisector"
    assert (
        rs.inputs["service"].out_of_range == "clamp" and rs.inputs["food"].out_of_range == "ignore"
    )
    tip = rs.outputs["tip"]
    assert (tip.no_fire, tip.clip) == ("hold", True)
    assert rs.inputs["food"].terms["tasty"].type == "ramp"
    assert rs.rules.sentences[1] == "IF service IS good AND food IS NOT rancid THEN tip IS generous"
    out = fuzzyrled.compile(rs)({"service": [5.0], "food": [8.0]})["tip"]
    # only rule 2 fires (good = 1, not rancid = 1), so the aggregate is 'generous', symmetric
    # about 22.5; sampled at the midpoints 0.15 + 0.3 k, half its area lies at or left of 22.35
    assert out[0] == pytest.approx(22.35, abs=1e-12)


def test_fcl_and_fll_of_the_same_ruleset_evaluate_identically() -> None:
    rs = fcl.loads(MAMDANI)
    other = fll.loads(fll.dumps(rs))
    rng = np.random.default_rng(0)
    inputs = {"service": rng.uniform(-2, 12, 200), "food": rng.uniform(0, 10, 200)}
    a, b = fuzzyrled.compile(rs)(inputs), fuzzyrled.compile(other)(inputs)
    np.testing.assert_array_equal(a["tip"], b["tip"])


@pytest.mark.parametrize("name", fuzzyrled.builtin_names())
def test_builtin_rulesets_round_trip_through_fcl(name: str) -> None:
    rs = fuzzyrled.load_builtin(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConversionWarning)
        back = fcl.loads(fcl.dumps(rs))
    assert same_model(back, rs)
    rng = np.random.default_rng(0)
    inputs = {n: rng.uniform(*v.range, 300) for n, v in rs.inputs.items()}
    first, again = fuzzyrled.compile(rs)(inputs), fuzzyrled.compile(back)(inputs)
    for out in rs.outputs:
        np.testing.assert_array_equal(again[out], first[out])


EXAMPLES = example_engines()


@requires_fuzzylite
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_conformance_engines_round_trip_through_fcl(path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConversionWarning)
        rs = fll.load(path)
        try:
            text = fcl.dumps(rs)
        except RulesetError as exc:
            assert "formula" in str(exc)  # approximation, function: formula terms
            pytest.skip("formula terms are not expressible in FCL")
        back = fcl.loads(text)
    assert same_model(back, rs)
    data = fld.load(path.with_suffix(".fld"))
    a = fld.evaluate(fuzzyrled.compile(rs), data).values
    b = fld.evaluate(fuzzyrled.compile(back), data).values
    np.testing.assert_array_equal(a, b)


def test_terms_outside_jfuzzylogic_are_written_with_a_warning() -> None:
    rs = fcl.loads(MAMDANI)
    with pytest.warns(ConversionWarning, match="'ramp' is written as fuzzylite's FCL extension"):
        text = fcl.dumps(rs)
    assert "TERM tasty := Ramp 5 9;" in text


def test_fcl_cannot_express_an_activation_method() -> None:
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["operators"]["activation"] = "highest"
    with pytest.raises(RulesetError, match="FCL cannot express an activation method"):
        fcl.dumps(Ruleset.model_validate(data))


@pytest.mark.parametrize("path", broken_files(".fcl"), ids=lambda p: p.stem)
def test_broken_fcl_file_fails_with_located_message(path: Path) -> None:
    check_broken_file(path)


@pytest.mark.parametrize(
    ("points", "column", "message"),
    [
        ("(0, 1) (10, 0;", 29, "the last point is not closed with ')'"),
        ("(0, 1) (10 0);", 28, "',' here, got '0'"),
        ("(0, 1)) (10, 0);", 23, "'(' here, got ')'"),
        ("(0, 1) (10, );", 29, "a number here, got ')'"),
    ],
)
def test_a_malformed_point_list_is_reported_where_it_breaks(
    points: str, column: int, message: str
) -> None:
    text = SINGLETONS.replace("(0, 1) (10, 0);", points, 1)
    with pytest.raises(RulesetError) as info:
        fcl.loads(text, "hand.fcl")
    assert f"hand.fcl:13:{column}: expected points (x, y) (x, y) ...: {message}" in str(info.value)
