"""FLL in and out: hand-checked imports, located errors, round trips, pyfuzzylite as an oracle."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from oracles import example_engines, requires_fuzzylite  # tests/ is on sys.path under pytest
from oracles import fuzzylite as fl
from typer.testing import CliRunner

import fuzzyrled
from cli.main import app
from fuzzyrled.errors import RulesetError
from fuzzyrled.io import fld, fll
from fuzzyrled.io import yaml as fyaml
from fuzzyrled.io.foreign import ConversionWarning, canonical
from fuzzyrled.model import Ruleset

EXAMPLES = Path(fl.__file__).parent / "examples" if fl is not None else Path("no-fuzzylite")
BUILTINS = fuzzyrled.builtin_names()

DIMMER = """\
Engine: dimmer
  description: a two-rule dimmer
InputVariable: ambient
  enabled: true
  range: 0.000 1.000
  lock-range: true
  term: dark Ramp 1 0
  term: bright Ramp 0 1
OutputVariable: power
  enabled: true
  range: 0 1
  lock-range: false
  aggregation: none
  defuzzifier: WeightedAverage TakagiSugeno
  default: 0.25
  lock-previous: false
  term: low Constant 0.2
  term: high Constant 0.9
OutputVariable: level
  enabled: true
  range: 0 1
  lock-range: true
  aggregation: Maximum
  defuzzifier: Centroid 200
  default: nan
  lock-previous: true
  term: low Triangle 0 0.25 0.5
  term: high Triangle 0.5 0.75 1 0.5
RuleBlock: main
  enabled: true
  conjunction: none
  disjunction: none
  implication: AlgebraicProduct
  activation: General
  rule: if ambient is dark then power is high and level is high
  rule: if ambient is bright then power is low and level is low with 0.5
"""


def same_model(a: Ruleset, b: Ruleset) -> bool:
    """Equal models: the same YAML once rules are canonical sentences (NaN equals NaN there)."""
    return fyaml.dumps(canonical(a)) == fyaml.dumps(canonical(b))


def _random_inputs(rs: Ruleset, n: int = 200) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {name: rng.uniform(*var.range, n) for name, var in rs.inputs.items()}


def _fuzzylite_eval(text: str, inputs: dict[str, np.ndarray], *, rowwise: bool = False) -> Any:
    engine = fl.FllImporter().from_string(text)
    x = np.stack([inputs[v.name] for v in engine.input_variables], axis=-1)
    with np.errstate(all="ignore"):
        if not rowwise:
            engine.input_values = x
            engine.process()
            return np.asarray(engine.output_values, dtype=float).reshape(len(x), -1)
        rows = []
        for row in x:
            engine.input_values = row[None, :]
            engine.process()
            rows.append(np.asarray(engine.output_values, dtype=float).reshape(-1))
        return np.array(rows)


# ---------------------------------------------------------------------------- reading


def test_fll_fields_map_onto_the_model() -> None:
    rs = fll.loads(DIMMER, "dimmer.fll")
    assert rs.name == "dimmer" and rs.description == "a two-rule dimmer"
    ambient = rs.inputs["ambient"]
    assert ambient.out_of_range == "clamp" and ambient.range == (0.0, 1.0)
    assert ambient.terms["dark"].model_dump() == {"type": "ramp", "start": 1.0, "end": 0.0,
                                                  "height": 1.0}  # fmt: skip
    power, level = rs.outputs["power"], rs.outputs["level"]
    assert (power.no_fire, power.default, power.clip) == ("default", 0.25, False)
    assert (level.no_fire, math.isnan(level.default), level.clip) == ("hold", True, True)
    # the first output's defuzzifier is the ruleset's; the Mamdani one keeps its own
    assert rs.defuzzifier.type == "weighted_average" and level.defuzzifier is not None
    assert (level.defuzzifier.type, level.defuzzifier.resolution) == ("centroid", 200)
    assert rs.operators.aggregation is None and level.aggregation is None  # None is max there
    assert rs.operators.implication == "product"
    assert level.terms["high"].height == 0.5  # type: ignore[union-attr]
    assert rs.rules.sentences[1].endswith("with 0.5")


def test_weighted_output_of_an_import_is_the_hand_average() -> None:
    ctl = fuzzyrled.compile(fll.loads(DIMMER))
    # ambient 0.25: dark 0.75 -> high 0.9, bright 0.25 * 0.5 -> low 0.2
    expected = (0.75 * 0.9 + 0.125 * 0.2) / (0.75 + 0.125)
    assert ctl({"ambient": 0.25})["power"] == pytest.approx(expected, rel=1e-15)
    # out of range: clamped (lock-range: true), so 2.0 reads as 1.0 -> only "low"
    assert ctl({"ambient": 2.0})["power"] == pytest.approx(0.2, rel=1e-15)


@requires_fuzzylite
def test_import_agrees_with_pyfuzzylite_on_a_hybrid_engine() -> None:
    rs = fll.loads(DIMMER)
    inputs = {"ambient": np.linspace(-0.5, 1.5, 101)}
    ours = fuzzyrled.compile(rs)(inputs, sequence=True)
    theirs = _fuzzylite_eval(DIMMER, inputs)
    np.testing.assert_allclose(ours["power"], theirs[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours["level"], theirs[:, 1], rtol=0, atol=1e-12)


@requires_fuzzylite
def test_tsukamoto_none_aggregation_is_fuzzylites_unbounded_sum() -> None:
    text = DIMMER.replace("Constant 0.2", "Ramp 0 0.4").replace("Constant 0.9", "Ramp 1 0.5")
    text = text.replace("WeightedAverage TakagiSugeno", "WeightedAverage Tsukamoto")
    rs = fll.loads(text)
    assert rs.output_aggregation("power") == "unbounded_sum"
    inputs = {"ambient": np.linspace(0.01, 0.99, 50)}
    ours = fuzzyrled.compile(rs)(inputs)["power"]
    np.testing.assert_allclose(ours, _fuzzylite_eval(text, inputs)[:, 0], rtol=0, atol=1e-12)


def test_a_term_defined_twice_keeps_the_last_definition_with_a_warning() -> None:
    text = DIMMER.replace(
        "term: high Constant 0.9", "term: high Constant 0.1\n  term: high Constant 0.9"
    )
    with pytest.warns(ConversionWarning, match=r":19: term 'high' of 'power' is defined again"):
        rs = fll.loads(text)
    assert rs.outputs["power"].terms["high"].model_dump()["value"] == 0.9


@requires_fuzzylite
def test_hedges_leaking_into_later_consequents_are_made_explicit() -> None:
    text = DIMMER.replace(
        "then power is high and level is high", "then power is very high and level is high"
    )
    with pytest.warns(ConversionWarning, match="applies a consequent's hedges"):
        rs = fll.loads(text)
    assert (
        rs.rules.sentences[0] == "if ambient is dark then power is very high and level is very high"
    )
    inputs = {"ambient": np.linspace(0.0, 1.0, 41)}
    ours = fuzzyrled.compile(rs)(inputs, sequence=True)
    theirs = _fuzzylite_eval(text, inputs)
    np.testing.assert_allclose(ours["level"], theirs[:, 1], rtol=0, atol=1e-12)


# pyfuzzylite 8.0.6's Proportional fails on one row (a shape bug): checked by hand below
ACTIVATIONS = ["First 2 0.1", "Last 1 0.0", "Highest 2", "Lowest 1", "Threshold >= 0.3",
               "Threshold < 0.6"]  # fmt: skip


@requires_fuzzylite
@pytest.mark.parametrize("activation", ACTIVATIONS)
def test_activation_methods_agree_with_pyfuzzylite(activation: str) -> None:
    text = (EXAMPLES / "mamdani" / "matlab" / "tipper1.fll").read_text()
    text = text.replace("activation: General", f"activation: {activation}")
    rs = fll.loads(text)
    inputs = _random_inputs(rs, 40)
    ours = fuzzyrled.compile(rs)(inputs)
    theirs = _fuzzylite_eval(text, inputs, rowwise=True)
    for k, name in enumerate(rs.outputs):
        np.testing.assert_allclose(ours[name], theirs[:, k], rtol=0, atol=1e-12)


def test_proportional_activation_divides_strengths_by_their_sum() -> None:
    text = DIMMER.replace("activation: General", "activation: Proportional")
    ctl = fuzzyrled.compile(fll.loads(text))
    # ambient 0.25: strengths 0.75 and 0.125 (weight 0.5) -> 0.75/0.875, 0.125/0.875
    s = ctl.firing_strengths({"ambient": 0.25})
    np.testing.assert_allclose(s, [[0.75 / 0.875, 0.125 / 0.875]], rtol=1e-15)
    assert ctl.factorised is False


def _issue_lines(text: str) -> list[str]:
    with pytest.raises(RulesetError) as info:
        fll.loads(text, "bad.fll")
    return [str(i) for i in info.value.issues]


@pytest.mark.parametrize(
    ("old", "new", "where", "message"),
    [
        ("term: dark Ramp 1 0", "term: dark Rampe 1 0", "bad.fll:7:", "unknown term family 'Rampe'"),  # noqa: E501
        ("term: dark Ramp 1 0", "term: dark Ramp 1 x", "bad.fll:7:", "expected a number, got 'x'"),
        ("term: dark Ramp 1 0", "term: dark Ramp 1", "bad.fll:7:", "Ramp expects 2 parameters"),
        ("term: dark Ramp 1 0", "term: dark Ramp 1 1", "bad.fll:7:", "start != end"),
        ("  enabled: true\n  range: 0.000 1.000", "  enabled: true\n  rang: 0 1", "bad.fll:5:",
         "unknown key of InputVariable 'rang'"),
        ("then power is high", "then power is hgh", "bad.fll:35:42:", "unknown term of output"),
        ("conjunction: none", "conjunction: none",  "bad.fll:33:", ""),
        ("defuzzifier: Centroid 200", "defuzzifier: Centroyd", "bad.fll:24:16:", "unknown defuzzifier"),  # noqa: E501
    ],
)  # fmt: skip
def test_fll_errors_name_file_line_and_column(old: str, new: str, where: str, message: str) -> None:
    if old == new:  # a rule with 'and' under conjunction: none
        text = DIMMER.replace(
            "if ambient is dark then", "if ambient is dark and ambient is dark then"
        )
        lines = _issue_lines(text)
        assert any("need a conjunction" in line and line.startswith("bad.fll:") for line in lines)
        return
    lines = _issue_lines(DIMMER.replace(old, new))
    assert any(line.startswith(where) and message in line for line in lines), lines


def test_rule_blocks_with_different_needed_operators_are_an_error() -> None:
    text = DIMMER.replace("  rule: if ambient is bright", "RuleBlock: other\n  implication: Minimum\n"  # noqa: E501
                          "  rule: if ambient is bright")  # fmt: skip
    lines = _issue_lines(text)
    assert any("use different implications" in line for line in lines), lines


# ---------------------------------------------------------------------------- writing


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_rulesets_round_trip_through_fll(name: str) -> None:
    rs = fuzzyrled.load_builtin(name)
    back = fll.loads(fll.dumps(rs))
    assert same_model(back, rs)
    inputs = _random_inputs(rs)
    ours, again = fuzzyrled.compile(rs)(inputs), fuzzyrled.compile(back)(inputs)
    for out in rs.outputs:
        np.testing.assert_array_equal(again[out], ours[out])


@requires_fuzzylite
@pytest.mark.parametrize("name", BUILTINS)
def test_pyfuzzylite_reads_our_fll_with_the_same_meaning(name: str) -> None:
    rs = fuzzyrled.load_builtin(name)
    inputs = _random_inputs(rs)
    ours = fuzzyrled.compile(rs)(inputs)
    theirs = _fuzzylite_eval(fll.dumps(rs), inputs)
    for k, out in enumerate(rs.outputs):
        np.testing.assert_allclose(ours[out], theirs[:, k], rtol=0, atol=1e-12)


EXAMPLE_FILES = example_engines()


@requires_fuzzylite
@pytest.mark.parametrize("path", EXAMPLE_FILES, ids=[p.stem for p in EXAMPLE_FILES])
def test_example_engines_round_trip_through_fll(path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConversionWarning)
        rs = fll.load(path)
        back = fll.loads(fll.dumps(rs))
    assert same_model(back, rs)
    data = fld.load(path.with_suffix(".fld"))
    first, again = (
        fld.evaluate(fuzzyrled.compile(rs), data),
        fld.evaluate(fuzzyrled.compile(back), data),
    )
    np.testing.assert_array_equal(again.values, first.values)


@requires_fuzzylite
def test_fuzzylites_own_exporter_is_read_with_the_same_meaning() -> None:
    for path in EXAMPLE_FILES[::6]:
        text = fl.FllExporter().to_string(fl.FllImporter().from_file(path))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConversionWarning)
            rs = fll.loads(text)
        inputs = _random_inputs(rs, 50)
        ours = fuzzyrled.compile(rs)(inputs, sequence=True, allow_nan=True)
        theirs = _fuzzylite_eval(text, inputs)
        for k, out in enumerate(rs.outputs):
            np.testing.assert_allclose(
                ours[out], theirs[:, k], rtol=0, atol=1e-9, err_msg=str(path)
            )


def test_unwritable_constructs_are_errors_naming_them() -> None:
    base = fuzzyrled.load_builtin("tipper").to_data()
    base["rules"] = {"list": ["if service is poor then tip is cheap with 0.5 with 1"]}
    with pytest.raises(
        RulesetError, match=r"rules.list\[0\]: FLL cannot express a consequent weight"
    ):
        fll.dumps(Ruleset.model_validate(base))
    base["rules"] = {"list": ["if not (service is poor or food is rancid) then tip is cheap"]}
    with pytest.raises(RulesetError, match="FLL cannot express 'not' before a parenthesis"):
        fll.dumps(Ruleset.model_validate(base))


def test_prefix_not_of_a_proposition_is_written_as_the_not_hedge() -> None:
    base = fuzzyrled.load_builtin("tipper").to_data()
    base["rules"] = {"list": ["if not service is very poor then tip is cheap"]}
    text = fll.dumps(Ruleset.model_validate(base))
    assert "rule: if service is not very poor then tip is cheap" in text


def test_policies_fll_lacks_are_written_with_a_warning() -> None:
    data = fuzzyrled.load_builtin("tipper").to_data()
    data["inputs"]["food"]["out_of_range"] = "error"
    data["outputs"]["tip"]["no_fire"] = "error"
    with pytest.warns(ConversionWarning) as caught:
        text = fll.dumps(Ruleset.model_validate(data))
    messages = " ".join(str(w.message) for w in caught)
    assert "out_of_range: error" in messages and "no_fire: error" in messages
    assert "default: nan" in text


@requires_fuzzylite
def test_hedged_consequent_before_another_is_split_for_fuzzylite() -> None:
    data = fll.loads(DIMMER).to_data()
    data["rules"]["list"][0] = "if ambient is dark then power is very high and level is high"
    rs = Ruleset.model_validate(data)
    with pytest.warns(ConversionWarning, match="one FLL rule per consequent"):
        text = fll.dumps(rs)
    inputs = {"ambient": np.linspace(0.0, 1.0, 21)}
    ours = fuzzyrled.compile(rs)(inputs, sequence=True)
    theirs = _fuzzylite_eval(text, inputs)
    np.testing.assert_allclose(ours["level"], theirs[:, 1], rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------- the CLI


def test_convert_yaml_to_fll_and_back(tmp_path: Path) -> None:
    runner = CliRunner()
    target = tmp_path / "tipper.fll"
    result = runner.invoke(app, ["convert", "tipper", str(target)])
    assert result.exit_code == 0, result.output
    assert target.read_text().startswith("Engine: tipper")
    back = tmp_path / "tipper.yaml"
    assert runner.invoke(app, ["convert", str(target), str(back)]).exit_code == 0
    assert same_model(fuzzyrled.load(back), fuzzyrled.load_builtin("tipper"))
    again = runner.invoke(app, ["convert", "tipper", str(target)])
    assert again.exit_code == 2 and "exists" in again.stderr


def test_validate_and_eval_read_fll_files(tmp_path: Path) -> None:
    path = tmp_path / "dimmer.fll"
    path.write_text(DIMMER)
    runner = CliRunner()
    ok = runner.invoke(app, ["validate", str(path)])
    assert ok.exit_code == 0 and "ruleset 'dimmer'" in ok.output
    bad = tmp_path / "bad.fll"
    bad.write_text(DIMMER.replace("Ramp 1 0", "Rampe 1 0"))
    result = runner.invoke(app, ["validate", str(bad)])
    assert result.exit_code == 1 and f"{bad}:7:" in result.stderr


def test_convert_to_an_unknown_extension_is_an_input_error(tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["convert", "tipper", str(tmp_path / "t.json")])
    assert result.exit_code == 1 and "unknown ruleset file extension '.json'" in result.stderr


# ---------------------------------------------------------------------------- broken files

BROKEN = Path(__file__).parent / "data" / "broken_foreign"


def broken_files(suffix: str) -> list[Path]:
    """The broken foreign files of one format (shared with test_fis and test_fcl)."""
    return sorted(BROKEN.glob(f"*{suffix}"))


def check_broken_file(path: Path) -> None:
    """``fuzzyrled validate`` exits 1 with the position and message of the first line's
    ``expect: LINE:COL: text`` (after the format's comment marker)."""
    first = path.read_text(encoding="utf-8").splitlines()[0]
    where, _, text = first.split("expect: ", 1)[1].partition(": ")
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output
    lines = [line for line in result.stderr.splitlines() if line.startswith(f"{path}:{where}:")]
    assert any(text in line for line in lines), result.stderr


def test_the_broken_foreign_corpus_covers_every_format() -> None:
    assert all(len(broken_files(s)) >= 3 for s in (".fll", ".fis", ".fcl"))


@pytest.mark.parametrize("path", broken_files(".fll"), ids=lambda p: p.stem)
def test_broken_fll_file_fails_with_located_message(path: Path) -> None:
    check_broken_file(path)


# ------------------------------------------------------------- fuzzylite's families and semantics

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from fuzzyrled.errors import InputError, RuleSyntaxError  # noqa: E402
from fuzzyrled.formula import parse_formula  # noqa: E402
from fuzzyrled.terms import TERM_TYPES, MembershipTerm  # noqa: E402

FAMILY_SAMPLES = [
    ("Ramp 0.2 0.8", "ramp"), ("Ramp 0.8 0.2 0.5", "ramp"), ("Rectangle 0.2 0.6", "rectangle"),
    ("SShape 0.1 0.9", "s_shape"), ("ZShape 0.1 0.9", "z_shape"), ("PiShape 0 0.3 0.5 0.9", "pi_shape"),  # noqa: E501
    ("Cosine 0.5 0.4", "cosine"), ("Concave 0.3 0.7", "concave"), ("Concave 0.7 0.3", "concave"),
    ("Spike 0.5 0.3", "spike"), ("Binary 0.4 inf", "binary"), ("Binary 0.4 -inf", "binary"),
    ("GaussianProduct 0.3 0.1 0.6 0.2", "gaussian_product"),
    ("SigmoidDifference 0.3 20 30 0.7", "sigmoid_difference"),
    ("SigmoidProduct 0.3 20 -30 0.7", "sigmoid_product"), ("Arc 0.2 0.9", "arc"),
    ("Arc 0.9 0.2", "arc"), ("SemiEllipse 0.1 0.7", "semi_ellipse"),
    ("Function 1 - abs(x - 0.5) ^ 2", "function"),
]  # fmt: skip


def _family_text(spec: str) -> str:
    return DIMMER.replace("term: dark Ramp 1 0", f"term: dark {spec}")


def _our_family_term(spec: str) -> MembershipTerm:
    ours = fll.loads(_family_text(spec)).inputs["ambient"].terms["dark"]
    assert isinstance(ours, MembershipTerm)
    return ours


def _family_pair(spec: str) -> tuple[MembershipTerm, Any]:
    theirs = fl.FllImporter().from_string(_family_text(spec)).input_variable(0).term("dark")
    return _our_family_term(spec), theirs


@requires_fuzzylite
@pytest.mark.parametrize(("spec", "kind"), FAMILY_SAMPLES, ids=[s for s, _ in FAMILY_SAMPLES])
def test_extra_family_memberships_agree_with_pyfuzzylite(spec: str, kind: str) -> None:
    ours, theirs = _family_pair(spec)
    assert ours.type == kind and kind in TERM_TYPES
    x = np.concatenate([np.linspace(-0.5, 1.5, 401), [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]])
    with np.errstate(all="ignore"):
        expected = np.asarray(theirs.membership(x), dtype=float)
    np.testing.assert_allclose(ours.membership(x), expected, rtol=1e-12, atol=1e-15)
    assert np.isnan(ours.membership(np.nan)[0])


MONOTONIC = [s for s, k in FAMILY_SAMPLES if k in ("ramp", "s_shape", "z_shape", "concave", "arc")]


@requires_fuzzylite
@pytest.mark.parametrize("spec", MONOTONIC)
def test_tsukamoto_inverse_agrees_with_pyfuzzylite_and_inverts_the_membership(spec: str) -> None:
    ours, theirs = _family_pair(spec)
    assert ours.monotonic
    y = np.linspace(0.01, 0.99, 99) * ours.height
    with np.errstate(all="ignore"):
        expected = np.asarray(theirs.tsukamoto(y), dtype=float)
    np.testing.assert_allclose(ours.tsukamoto(y), expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ours.membership(ours.tsukamoto(y)), y, rtol=1e-9, atol=1e-12)


def test_non_monotonic_families_have_no_tsukamoto_inverse() -> None:
    ours = _our_family_term("Cosine 0.5 0.4")
    with pytest.raises(TypeError, match="not monotonic"):
        ours.tsukamoto(0.5)


@settings(max_examples=100, deadline=None)
@given(a=st.floats(-1e3, 1e3), b=st.floats(-1e3, 1e3))
def test_formulas_evaluate_like_the_arithmetic_they_spell(a: float, b: float) -> None:
    env = {"a": np.array([a]), "b": np.array([b])}
    f = parse_formula("a * 2 - b / 4 + max(a, b) ^ 2 - -b")
    expected = a * 2 - b / 4 + max(a, b) ** 2 + b
    np.testing.assert_allclose(f.evaluate(env), [expected], rtol=1e-12, atol=1e-9)
    assert parse_formula("2 ^ 3 ^ 2").evaluate({})[()] == 512.0  # right-associative
    assert parse_formula("lt(a, b) + eq(a, a) + ge(b, b)").evaluate(env)[0] == float(a < b) + 2


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("__import__('os')", "unexpected character"),
        ("sin x", "needs arguments"),
        ("frobnicate(x)", "unknown function 'frobnicate'"),
        ("max(x)", "takes 2 argument"),
        ("(x + 1", r"expected '\)'"),
        ("x +", "got end of formula"),
        ("(" * 50 + "x" + ")" * 50, "nested too deeply"),
    ],
)
def test_formula_errors_are_located_and_nothing_is_evaluated(text: str, message: str) -> None:
    with pytest.raises(RuleSyntaxError, match=message):
        parse_formula(text)


def test_a_dotted_name_in_a_formula_is_a_variable_never_an_attribute() -> None:
    f = parse_formula("x.__class__ + 1")
    assert f.variables == {"x.__class__"}
    with pytest.raises(KeyError):
        f.evaluate({"x": np.array([1.0])})


def test_a_formula_of_an_input_may_read_only_x() -> None:
    text = DIMMER.replace("term: dark Ramp 1 0", "term: dark Function ambient * 2")
    lines = _issue_lines(text)
    assert any("unknown variable 'ambient' in formula" in line for line in lines), lines


def _chain(order: list[str]) -> Ruleset:
    return Ruleset.model_validate({
        "name": "chain",
        "inputs": {"x": {"range": [0, 1], "terms": {
            "lo": {"type": "ramp", "start": 1, "end": 0}, "hi": {"type": "ramp", "start": 0, "end": 1}}}},  # noqa: E501
        "outputs": {
            "a": {"range": [0, 1], "terms": {"z": {"type": "constant", "value": 0.0},
                                             "o": {"type": "constant", "value": 1.0}}},
            "b": {"range": [0, 1], "terms": {"z": {"type": "constant", "value": 0.0},
                                             "o": {"type": "constant", "value": 1.0}}}},
        "defuzzifier": "weighted_average",
        "rules": {"list": order},
    })  # fmt: skip


def test_an_output_read_in_an_antecedent_is_the_degree_of_earlier_rules() -> None:
    rs = _chain(["if x is lo then a is z", "if x is hi then a is o",
                 "if a is o then b is o", "if a is z then b is z"])  # fmt: skip
    out = fuzzyrled.compile(rs)({"x": [0.25]})
    # b's rules read a's term degrees: o 0.25, z 0.75 -> b = 0.25
    assert out["b"][0] == pytest.approx(0.25, rel=1e-15)


def test_reading_an_output_before_any_rule_assigns_it_is_an_error() -> None:
    with pytest.raises(
        RulesetError, match=r"rules.list\[0\]: output variable 'a' used in the antecedent"
    ):
        _chain(["if a is o then b is o", "if x is hi then a is o"])


def test_hold_carries_the_previous_row_in_a_sequence() -> None:
    # a gap between the terms (0.4, 0.6) where no rule fires; 'level' holds there
    text = DIMMER.replace("term: dark Ramp 1 0", "term: dark Ramp 0.4 0").replace(
        "term: bright Ramp 0 1", "term: bright Ramp 0.6 1"
    )
    ctl = fuzzyrled.compile(fll.loads(text))
    x = np.array([0.5, 0.2, 0.5, 0.5, 0.9])
    seq = ctl({"ambient": x}, sequence=True)["level"]
    assert np.isnan(seq[0]) and seq[2] == seq[3] == seq[1] and seq[4] != seq[1]
    free = ctl({"ambient": x})["level"]
    assert np.isnan(free[2]) and np.isnan(free[3])  # without sequence: the default (nan)


def test_nan_inputs_activate_nothing_only_when_allowed() -> None:
    ctl = fuzzyrled.compile(fll.loads(DIMMER))
    with pytest.raises(InputError, match="expected a finite number, got nan"):
        ctl({"ambient": [np.nan]})
    out = ctl({"ambient": [np.nan, 0.25]}, allow_nan=True)
    assert out["power"][0] == 0.25 and np.isfinite(
        out["power"][1]
    )  # default 0.25 where nothing fired
