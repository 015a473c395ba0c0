"""MATLAB .fis files in and out: hand-checked imports, MATLAB's conventions, round trips."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from oracles import example_engines, requires_fuzzylite
from test_fll import broken_files, check_broken_file  # tests/ is on sys.path under pytest

import fuzzyrled
from fuzzyrled.errors import RulesetError
from fuzzyrled.io import fis, fld, fll
from fuzzyrled.io import yaml as fyaml
from fuzzyrled.io.foreign import ConversionWarning, canonical
from fuzzyrled.model import Ruleset
from fuzzyrled.rules import And, Or, Rule, format_rule

SUGENO = """\
[System]
Name='hand'
Type='sugeno'
Version=2.0
NumInputs=1
NumOutputs=1
NumRules=2
AndMethod='prod'
OrMethod='probor'
DefuzzMethod='wtaver'

[Input1]
Name='x'
Range=[0 10]
NumMFs=2
MF1='low':'trimf',[-10 0 10]
MF2='high':'trimf',[0 10 20]

[Output1]
Name='y'
Range=[0 100]
NumMFs=2
MF1='a':'constant',[20]
MF2='b':'linear',[3 5]

[Rules]
1, 1 (1) : 1
2, 2 (0.5) : 1
"""

MAMDANI = """\
[System]
Name='gap'
Type='mamdani'
NumInputs=2
NumOutputs=1
NumRules=2
AndMethod='min'
OrMethod='max'
ImpMethod='prod'
AggMethod='sum'
DefuzzMethod='centroid'

[Input1]
Name='x'
Range=[0 10]
NumMFs=1
MF1='low':'trimf',[0 2 4]

[Input2]
Name='v'
Range=[-1 1]
NumMFs=2
MF1='neg':'zmf',[-1 0]
MF2='pos':'smf',[0 1]

[Output1]
Name='y'
Range=[0 30]
NumMFs=2
MF1='small':'gaussmf',[2 5]
MF2='big':'gbellmf',[4 2 25]

[Rules]
1 1, 1 (1) : 1
-1 2, 2 (1) : 2
"""


def same_model(a: Ruleset, b: Ruleset) -> bool:
    return fyaml.dumps(canonical(a)) == fyaml.dumps(canonical(b))


def input_ordered(rs: Ruleset) -> Ruleset:
    """Rules with and/or operands in input order (FIS rows list the inputs in order)."""
    order = {name: k for k, name in enumerate(rs.inputs)}
    sentences = []
    for sourced in rs.parsed_rules:
        rule, ante = sourced.rule, sourced.rule.antecedent
        if isinstance(ante, (And, Or)):
            ops = sorted(ante.operands, key=lambda p: order[p.variable])  # type: ignore[union-attr]
            ante = type(ante)(tuple(ops))
        sentences.append(format_rule(Rule(ante, rule.consequents, weight=rule.weight)))
    data = rs.to_data()
    data["rules"] = {"list": sentences}
    return Ruleset.model_validate(data)


def test_sugeno_fis_is_the_hand_weighted_average() -> None:
    rs = fis.loads(SUGENO)
    assert rs.operators.and_ == "product" and rs.operators.or_ == "probabilistic_sum"
    assert rs.outputs["y"].terms["b"].model_dump() == {
        "type": "linear", "coefficients": {"x": 3.0}, "constant": 5.0}  # fmt: skip
    # x = 4: low 0.6 -> 20; high 0.4 with weight 0.5 -> 3 * 4 + 5 = 17
    expected = (0.6 * 20 + 0.2 * 17) / 0.8
    assert fuzzyrled.compile(rs)({"x": 4.0})["y"] == pytest.approx(expected, rel=1e-14)


def test_mamdani_fis_maps_matlab_names_and_conventions() -> None:
    rs = fis.loads(MAMDANI)
    ops = rs.operators
    assert (ops.implication, ops.aggregation) == ("product", "unbounded_sum")
    assert rs.defuzzifier.resolution == 101  # MATLAB's sample count
    small, big = rs.outputs["y"].terms.values()
    assert (small.type, small.mean, small.sigma) == ("gaussian", 5.0, 2.0)  # type: ignore[union-attr]
    assert (big.type, big.width, big.slope, big.center) == ("bell", 4.0, 2.0, 25.0)  # type: ignore[union-attr]
    assert rs.rules.sentences[1] == "if x is not low or v is pos then y is big"
    # x = 8 is not low at all, so rule 2 fires fully: y is the centroid of 'big' (near 25)
    out = fuzzyrled.compile(rs)({"x": [8.0], "v": [-1.0]})["y"]
    assert 22.0 < out[0] < 26.0


def test_an_output_no_rule_fires_for_is_the_middle_of_its_range() -> None:
    text = MAMDANI.replace("-1 2, 2 (1) : 2", "1 2, 2 (1) : 1")
    ctl = fuzzyrled.compile(fis.loads(text))
    assert ctl({"x": 8.0, "v": 0.5})["y"] == 15.0  # nothing fires: MATLAB gives (0 + 30) / 2


def test_fis_numbers_and_operators_agree_with_fll_after_conversion() -> None:
    # the same engine through FIS and through FLL evaluates identically
    rs = fis.loads(MAMDANI)
    other = fll.loads(fll.dumps(rs))
    rng = np.random.default_rng(0)
    inputs = {"x": rng.uniform(0, 10, 100), "v": rng.uniform(-1, 1, 100)}
    np.testing.assert_array_equal(
        fuzzyrled.compile(rs)(inputs)["y"], fuzzyrled.compile(other)(inputs)["y"]
    )


@pytest.mark.parametrize("name", fuzzyrled.builtin_names())
def test_builtin_rulesets_round_trip_through_fis(name: str) -> None:
    rs = fuzzyrled.load_builtin(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConversionWarning)
        back = fis.loads(fis.dumps(rs))
    assert same_model(input_ordered(back), input_ordered(rs))
    rng = np.random.default_rng(0)
    inputs = {n: rng.uniform(*v.range, 300) for n, v in rs.inputs.items()}
    first, again = fuzzyrled.compile(rs)(inputs), fuzzyrled.compile(back)(inputs)
    for out in rs.outputs:
        np.testing.assert_array_equal(again[out], first[out])


EXAMPLES = example_engines()


def _expressible(path: Path) -> Ruleset | None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConversionWarning)
        rs = fll.load(path)
        try:
            fis.dumps(rs)
        except RulesetError:
            return None
    return rs


@requires_fuzzylite
def test_most_conformance_engines_can_be_written_as_fis() -> None:
    assert sum(_expressible(p) is not None for p in EXAMPLES) == 50


@requires_fuzzylite
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_conformance_engines_round_trip_through_fis(path: Path) -> None:
    rs = _expressible(path)
    if rs is None:
        pytest.skip("not expressible in FIS (an error names the construct)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConversionWarning)
        back = fis.loads(fis.dumps(rs))
    assert same_model(input_ordered(back), input_ordered(rs))
    data = fld.load(path.with_suffix(".fld"))
    a = fld.evaluate(fuzzyrled.compile(rs), data).values
    b = fld.evaluate(fuzzyrled.compile(back), data).values
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    ("sentence", "message"),
    [
        ("if service is very poor then tip is cheap", "only express 'x is T' and 'x is not T'"),
        ("if (service is poor or food is rancid) and service is good then tip is cheap",
         "nested 'and'/'or'"),
        ("if service is poor then tip is cheap with 0.5 with 1", "weights on a consequent"),
    ],
)  # fmt: skip
def test_rules_fis_cannot_express_are_errors_naming_them(sentence: str, message: str) -> None:
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["rules"] = {"list": [sentence]}
    with pytest.raises(RulesetError, match=rf"rules.list\[0\]: .*{message}"):
        fis.dumps(Ruleset.model_validate(data))


def test_non_matlab_operators_are_written_by_name_with_a_warning() -> None:
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["operators"]["and"] = "einstein_product"
    rs = Ruleset.model_validate(data)
    with pytest.warns(ConversionWarning, match="'einstein_product' is not a MATLAB method"):
        text = fis.dumps(rs)
    assert "AndMethod='einstein_product'" in text
    assert fis.loads(text).operators.and_ == "einstein_product"


@pytest.mark.parametrize("path", broken_files(".fis"), ids=lambda p: p.stem)
def test_broken_fis_file_fails_with_located_message(path: Path) -> None:
    check_broken_file(path)


def test_an_input_without_a_name_is_reported_once() -> None:
    text = "[System]\nName='x'\nType='mamdani'\nNumInputs=1\n[Input1]\nRange=[0 1]\n"
    with pytest.raises(RulesetError) as info:
        fis.loads(text, filename="x.fis")
    messages = [str(issue) for issue in info.value.issues]
    assert sum("[Input1] has no Name" in m for m in messages) == 1, messages
