"""The generic tuner ``fuzzyrled.tune``: known optima, racing, the ``tuning:`` block, resume."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import fuzzyrled
from fuzzyrled.fitting.racing import Candidate, Racing, Scores
from fuzzyrled.fitting.tuner import TuneError, TuneSettings, tune
from fuzzyrled.types import IntArray


def _toy(peak: float, levels: tuple[float, float, float], tuning: str = "") -> str:
    """One input, three triangles sharing the breakpoint ``peak``; three output levels."""
    lo, mid, hi = levels
    return f"""\
name: toy   # a comment the tuner keeps
inputs:
  x:
    range: [0, 1]
    terms:
      lo:  {{type: triangle, a: 0, b: 0, c: {peak}}}
      mid: {{type: triangle, a: 0, b: {peak}, c: 1}}
      hi:  {{type: triangle, a: {peak}, b: 1, c: 1}}
outputs:
  y:
    range: [0, 1]
    terms:
      a: {{type: constant, value: {lo}}}
      b: {{type: constant, value: {mid}}}
      c: {{type: constant, value: {hi}}}
defuzzifier: weighted_average
rules:
  list: [if x is lo then y is a, if x is mid then y is b, if x is hi then y is c]
{tuning}"""


XS = np.linspace(0.0, 1.0, 41)
TRUTH = fuzzyrled.loads(_toy(0.35, (0.2, 0.7, 0.8)))
YS = fuzzyrled.compile(TRUTH)({"x": XS})["y"]


def squared_error(candidates: Sequence[Candidate], indices: IntArray) -> Scores:
    """Cost of each data row (the sample axis): the candidate's squared error there."""
    rows = []
    for c in candidates:
        pred = fuzzyrled.compile(c.ruleset)({"x": XS[indices]})["y"]
        rows.append((pred - YS[indices]) ** 2)
    return Scores(np.array(rows))


def _settings(**kw: Any) -> TuneSettings:
    base: dict[str, Any] = dict(samples=len(XS), race=len(XS), generations=60, budget_s=None,
                                seed=2, symmetric=False, sigma=0.5)
    return TuneSettings(**(base | kw))


def test_tune_recovers_the_ruleset_that_generated_the_data(tmp_path: Path) -> None:
    path = tmp_path / "toy.yaml"
    path.write_text(_toy(0.5, (0.1, 0.4, 0.9)))
    result = tune(path, squared_error, _settings())
    rs = result.ruleset
    levels = [t.value for t in rs.outputs["y"].terms.values()]  # type: ignore[union-attr]
    assert levels == pytest.approx([0.2, 0.7, 0.8], abs=5e-3)
    assert rs.inputs["x"].terms["mid"].b == pytest.approx(0.35, abs=5e-3)  # type: ignore[union-attr]
    # the shared breakpoint moved as one: lo.c == mid.b == hi.a
    terms = rs.inputs["x"].terms
    assert terms["lo"].c == terms["mid"].b == terms["hi"].a  # type: ignore[union-attr]
    assert result.best.cost < 1e-5 < result.start.cost
    assert "# a comment the tuner keeps" in result.text
    again = tune(path, squared_error, _settings())
    assert again.trace.values == result.trace.values  # deterministic given the seed


def test_racing_rejects_after_the_first_stage_only_when_already_worse() -> None:
    calls: list[list[int]] = []

    def cost(candidates: Sequence[Candidate], indices: IntArray) -> Scores:
        calls.append([int(i) for i in indices])
        # candidate "k" fails its samples below k
        failed = np.array([[i < int(c.text) for i in indices] for c in candidates])
        return Scores(np.zeros(failed.shape), failed)

    racing = Racing(cost, samples=10, race=4)
    (first,) = racing.evaluate([Candidate("2")])
    assert (first.failures, first.samples, first.raced) == (2, 10, False)
    worse, tie = racing.evaluate([Candidate("3"), Candidate("1")])
    assert worse.raced and worse.samples == 4 and worse.value == pytest.approx(3 / 4 + 1 / 10)
    assert not tie.raced and tie.failures == 1
    assert calls == [[0, 1, 2, 3], list(range(4, 10)), [0, 1, 2, 3], list(range(4, 10))]
    assert racing.incumbent == (tie.value, 1)


def test_a_cost_of_the_wrong_shape_or_not_finite_is_refused() -> None:
    def short(candidates: Sequence[Candidate], indices: IntArray) -> Scores:
        return Scores(np.zeros((len(candidates), len(indices) - 1)))

    def nan(candidates: Sequence[Candidate], indices: IntArray) -> Scores:
        return Scores(np.full((len(candidates), len(indices)), np.nan))

    with pytest.raises(ValueError, match=r"expected scores of shape \(1, 3\)"):
        Racing(short, samples=3, race=3).evaluate([Candidate("x")])
    with pytest.raises(ValueError, match="expected finite costs >= 0, got nan for sample 0"):
        Racing(nan, samples=3, race=3).evaluate([Candidate("x")])


def test_the_tuning_block_chooses_what_changes_and_settings_override_it(tmp_path: Path) -> None:
    block = "tuning:\n  tune: [outputs.y.terms]\n  symmetric: false\n  method: de\n"
    path = tmp_path / "toy.yaml"
    path.write_text(_toy(0.5, (0.1, 0.4, 0.9), block))
    base = fuzzyrled.load(path)
    assert base.tuning is not None and base.tuning.method == "de"
    by_block = tune(path, squared_error, TuneSettings(samples=41, race=41, generations=3,
                                                      budget_s=None, population=6))
    assert by_block.settings.tune == ("outputs.y.terms",) and by_block.settings.method == "de"
    assert by_block.changed and all(k.startswith("outputs.y") for k in by_block.changed)
    overridden = tune(path, squared_error, TuneSettings(
        tune=("inputs.x.terms",), method="cmaes", samples=41, race=41, generations=3,
        budget_s=None))
    assert overridden.settings.method == "cmaes"
    assert overridden.changed and all(k.startswith("inputs.x") for k in overridden.changed)
    assert "tuning:\n  tune: [outputs.y.terms]" in overridden.text  # the block is kept


def test_resume_equals_uninterrupted_and_refuses_another_cost(tmp_path: Path) -> None:
    rs = fuzzyrled.loads(_toy(0.5, (0.1, 0.4, 0.9)))
    whole = tune(rs, squared_error, _settings(generations=4))
    tune(rs, squared_error, _settings(generations=2), out=tmp_path, identity={"data": 1})
    with pytest.raises(TuneError, match="other settings or samples"):
        tune(rs, squared_error, _settings(generations=4), out=tmp_path, identity={"data": 2},
             resume=True)
    resumed = tune(rs, squared_error, _settings(generations=4), out=tmp_path,
                   identity={"data": 1}, resume=True)
    assert resumed.trace.values == whole.trace.values and resumed.text == whole.text


def test_bad_settings_name_the_option() -> None:
    rs = fuzzyrled.loads(_toy(0.5, (0.1, 0.4, 0.9)))
    with pytest.raises(TuneError, match="--method: expected one of cmaes, de, got 'ga'"):
        tune(rs, squared_error, _settings(method="ga"))
    with pytest.raises(TuneError, match="--race: expected a whole number >= 1, got 0"):
        tune(rs, squared_error, _settings(race=0))
    with pytest.raises(TuneError, match="unknown term 'mi'.*did you mean 'mid'"):
        tune(rs, squared_error, _settings(freeze=("inputs.x.terms.mi",)))


BLOCK = """tuning:
  tune: [inputs.x.terms, outputs.y.terms]
  freeze: [inputs.x.terms.lo]
  symmetric: false
  method: de
  weights: {time: 1, energy: 0.25}
"""


def test_the_tuning_block_round_trips_and_inference_ignores_it() -> None:
    with_block = fuzzyrled.loads(_toy(0.5, (0.1, 0.4, 0.9), BLOCK))
    plain = fuzzyrled.loads(_toy(0.5, (0.1, 0.4, 0.9)))
    assert with_block.tuning is not None and plain.tuning is None
    assert with_block.tuning.freeze == ("inputs.x.terms.lo",)
    assert with_block.tuning.weights == {"time": 1.0, "energy": 0.25}
    assert fuzzyrled.loads(fuzzyrled.dumps(with_block)) == with_block
    xs = {"x": np.linspace(0, 1, 11)}
    assert np.array_equal(fuzzyrled.compile(with_block)(xs)["y"],
                          fuzzyrled.compile(plain)(xs)["y"])


@pytest.mark.parametrize(("line", "message"), [
    ("  tune: [inputs.z.terms]\n",
     "t.yaml:20:10: tuning.tune[0]: unknown input 'z' (expected one of x)"),
    ("  tune: [inputs.x]\n", "t.yaml:20:10: tuning.tune[0]: expected inputs.NAME.terms, "
     "outputs.NAME.terms or rules.weights, got 'inputs.x'"),
    ("  tune: [rules.weights]\n",
     "t.yaml:20:10: tuning.tune[0]: rules.weights: no rule sentence ends in 'with WEIGHT'"),
    ("  freeze: [outputs.y.terms.d]\n",
     "t.yaml:20:12: tuning.freeze[0]: unknown term 'd' (expected one of a, b, c"),
    ("  method: ga\n", "t.yaml:20:11: tuning.method: unknown value 'ga' (expected one of "
     "cmaes, de)"),
    ("  weights: {time: -1}\n", "t.yaml:20:19: tuning.weights.time: Input should be greater "
     "than or equal to 0 (got -1)"),
    ("  budget: 10m\n", "t.yaml:20:3: tuning.budget: unknown field 'budget' (expected one of "
     "tune, freeze, symmetric, method, weights)"),
])
def test_a_bad_tuning_block_is_named_at_its_line(line: str, message: str) -> None:
    with pytest.raises(fuzzyrled.RulesetError) as info:
        fuzzyrled.loads(_toy(0.5, (0.1, 0.4, 0.9), "tuning:\n" + line), filename="t.yaml")
    assert message in str(info.value)


def test_the_schema_describes_the_tuning_block() -> None:
    from fuzzyrled.schema import ruleset_schema

    schema = ruleset_schema()
    block = schema["definitions"]["Tuning"]
    assert set(block["properties"]) == {"tune", "freeze", "symmetric", "method", "weights"}
    assert block["properties"]["method"]["enum"] == ["cmaes", "de"]
    assert block["properties"]["weights"]["additionalProperties"]["minimum"] == 0.0
    assert "ignored by inference" in schema["properties"]["tuning"]["description"]


def test_the_generic_tuner_imports_nothing_of_the_plant() -> None:
    import subprocess
    import sys

    code = ("import sys, fuzzyrled; fuzzyrled.tune, fuzzyrled.TuneSettings; "
            "print(sorted(m for m in sys.modules if m == 'plant' or m.startswith('plant.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=Path(__file__).resolve().parents[1])
    assert out.stdout.strip() == "[]"
