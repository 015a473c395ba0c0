"""Closed-loop tuning: numbers changed in place, racing, determinism, resume, the command."""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import fuzzyrled
from cli.main import app
from fuzzyrled.fitting.params import parameterise
from fuzzyrled.fitting.racing import Candidate, Racing
from fuzzyrled.fitting.tuner import TuneError, parse_budget
from fuzzyrled.io.patch import patch_numbers
from fuzzyrled.io.yaml import builtin_path
from plant.scenario import load_scenario
from plant.sweep.errors import SweepError
from plant.sweep.plan import SweepPlan
from plant.tune import objective as objective_module
from plant.tune.objective import Objective, cost_of_rows
from plant.tune.run import TuneSettings, tune

RUNNER = CliRunner()
PAPER = builtin_path("rled_avoidance")
SPECS = ("inputs.d.terms", "inputs.e.terms", "outputs.F.terms")


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-4, 4), min_size=11, max_size=11))
def test_patched_text_is_the_candidate_and_keeps_every_other_character(z: list[float]) -> None:
    text = PAPER.read_text()
    base = fuzzyrled.loads(text)
    p = parameterise(base, SPECS, symmetric=True)
    values = p.values(z)
    patched = patch_numbers(text, values)
    got, want = fuzzyrled.loads(patched), p.ruleset(z)
    for name in ("d", "e"):
        for t_got, t_want in zip(got.inputs[name].terms.values(),
                                 want.inputs[name].terms.values(), strict=True):
            a, b = t_got.to_params(), t_want.to_params()
            assert all(np.isclose(a[k], b[k], rtol=1e-5, atol=1e-9) for k in a if k != "type")
    # outside the numbers and the spaces before a comment, nothing moved
    number = re.compile(r"-?\d+\.\d+(e-?\d+)?")
    assert re.sub(r" +", " ", number.sub("N", patched)) == re.sub(r" +", " ", number.sub("N", text))
    for old, new in zip(text.splitlines(), patched.splitlines(), strict=True):
        if "#" in old:  # the comment is kept, at its column unless the code grew past it
            at = old.index("#")
            assert new[new.index("#"):] == old[at:]
            code = new[: new.index("#")].rstrip()
            assert new.index("#") == (max(at, len(code) + 1) if code else at)


def test_patch_refuses_missing_and_non_numeric_values() -> None:
    text = PAPER.read_text()
    with pytest.raises(ValueError, match="no such value"):
        patch_numbers(text, {("inputs", "d", "terms", "XX", "a"): 1.0})
    with pytest.raises(ValueError, match="expected a plain number, got 'trapezoid'"):
        patch_numbers(text, {("inputs", "d", "terms", "FL", "type"): 1.0})


def test_cost_of_rows_by_hand() -> None:
    rows = [
        {"success": True, "time_to_goal_s": 12.0, "final_error_deg": 0.5, "min_clearance_m": 0.2,
         "peak_current_A": 5.0},
        {"success": False, "time_to_goal_s": None, "final_error_deg": 3.0,
         "min_clearance_m": 0.1, "peak_current_A": 15.0},
    ]
    # time: (12 + 40) / 2 / 10; error: 1.75 / 1; clearance: (5 + 10) / 2 / 10; current: 1.0
    weights = {"time": 1.0, "error": 2.0, "clearance": 1.0, "current": 0.5}
    assert cost_of_rows(rows, weights, 40.0) == pytest.approx(2.6 + 3.5 + 0.75 + 0.5)


def _fake_chunk(calls: list[tuple[str, int]]) -> Any:
    """A run_chunk whose samples succeed where their index is below the ruleset's 'score'."""

    def run_chunk(plan_json: str, chunk: int) -> Mapping[str, Any]:
        plan = json.loads(plan_json)
        score = int(re.search(r"score: (\d+)", plan["ruleset"]).group(1))  # type: ignore[union-attr]
        size = plan["chunk_size"]
        idx = range(chunk * size, min(plan["samples"], (chunk + 1) * size))
        calls.append((str(score), chunk))
        rows = [{"success": i < score, "time_to_goal_s": 1.0, "final_error_deg": 0.0,
                 "min_clearance_m": None, "peak_current_A": 0.0} for i in idx]
        return {"rows": rows}

    return run_chunk


def test_racing_stops_a_candidate_already_worse_than_the_incumbent(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls: list[tuple[str, int]] = []
    monkeypatch.setattr(objective_module, "run_chunk", _fake_chunk(calls))
    scenario = load_scenario("no_obstacle")
    plan = SweepPlan.create(scenario, samples=8, seed=0, chunk_size=2, duration=0.1)
    obj = Racing(Objective(plan, {"time": 1.0}), samples=8, race=2)
    text = "name: x\n# score: {}\n"
    first = obj.evaluate([Candidate(text.format(6))])[0]  # 2 failures of 8: the incumbent
    assert (first.failures, first.samples, first.raced) == (2, 8, False)
    # score 0 fails 2 of its first 2 samples: not worse than 2 in all 8 -> runs on
    # score -> a text failing 2 in chunk 0 ... make one that fails more in its first chunk:
    obj.incumbent = (first.value, 1)  # pretend the best failed once in all 8
    worse, better = obj.evaluate([Candidate(text.format(0)), Candidate(text.format(8))])
    assert worse.raced and worse.samples == 2 and worse.failures == 2
    assert not better.raced and better.failures == 0 and better.samples == 8
    assert ("0", 1) not in calls  # the raced candidate's later chunks never ran
    assert worse.value > first.value > better.value
    n = len(calls)
    obj.evaluate([Candidate(text.format(8))])  # cached: nothing runs
    assert len(calls) == n


def _settings(**kw: Any) -> TuneSettings:
    base = dict(tune=SPECS, samples=2, race=1, generations=2, population=4, budget_s=None,
                duration=0.3, workers=1, seed=4)
    return TuneSettings(**(base | kw))


@pytest.mark.parametrize("method", ["cmaes", "de"])
def test_tuning_is_deterministic_and_resume_equals_uninterrupted(
    tmp_path: Path, method: str
) -> None:
    scenario = load_scenario("paper_case1")
    whole = tune(PAPER, scenario, _settings(method=method), out=tmp_path / "whole")
    again = tune(PAPER, scenario, _settings(method=method))
    assert whole.trace.values == again.trace.values and whole.text == again.text
    part = tmp_path / "part"
    tune(PAPER, scenario, _settings(generations=1, method=method), out=part)
    state = json.loads((part / "state.json").read_text())
    assert state["generations"] == 1
    with pytest.raises(TuneError, match="other settings"):
        tune(PAPER, scenario, _settings(seed=5, method=method), out=part, resume=True)
    resumed = tune(PAPER, scenario, _settings(method=method), out=part, resume=True)
    assert resumed.trace.values == whole.trace.values
    assert resumed.text == whole.text
    lines = (part / "evaluations.jsonl").read_text().splitlines()
    assert len(lines) == len({json.loads(line)["key"] for line in lines})  # each stored once


def test_every_candidate_text_validates(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[str] = []
    original = objective_module.run_chunk

    def spy(plan_json: str, chunk: int) -> Any:
        seen.append(json.loads(plan_json)["ruleset"])
        return original(plan_json, chunk)

    monkeypatch.setattr(objective_module, "run_chunk", spy)
    tune(PAPER, load_scenario("paper_case1"), _settings(sigma=2.0, generations=2, population=4))
    assert len(set(seen)) >= 5
    for text in set(seen):
        rs = fuzzyrled.loads(text)  # validates
        cells = rs.rules.table.cells  # type: ignore[union-attr]
        assert cells == fuzzyrled.loads(PAPER.read_text()).rules.table.cells  # type: ignore[union-attr]


def test_budget_text() -> None:
    assert parse_budget("2m") == 120.0
    with pytest.raises(TuneError, match="--budget"):
        parse_budget("soon")


def test_tune_command_writes_its_files_and_names_bad_options(tmp_path: Path) -> None:
    out = tmp_path / "t"
    args = ["tune", "rled_avoidance", "--out", str(out), "--samples", "2", "--race", "1",
            "--generations", "1", "--population", "4", "--duration", "0.3",
            "--holdout-samples", "2", "--workers", "1", "--quiet", "--tune", "outputs.F.terms"]
    res = RUNNER.invoke(app, args)
    assert res.exit_code == 0, res.output
    for name in ("rled_avoidance.tuned.yaml", "report.json", "table.md", "convergence.png",
                 "terms.png"):
        assert (out / name).exists(), name
    assert "| rled_avoidance.tuned |" in (out / "table.md").read_text()
    fuzzyrled.load(out / "rled_avoidance.tuned.yaml")
    res = RUNNER.invoke(app, args)  # the folder holds a run now
    assert res.exit_code == 1 and "--resume" in res.output
    bad = [*args[:3], str(tmp_path / "u"), *args[4:-1], "inputs.x.terms"]
    res = RUNNER.invoke(app, bad)
    assert res.exit_code == 1 and "expected one of d, e" in res.output


def test_tuning_on_a_dask_cluster_equals_tuning_on_threads() -> None:
    from distributed import LocalCluster

    scenario = load_scenario("paper_case1")
    threads = tune(PAPER, scenario, _settings(workers=2))
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp",
                      dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://")
        dask = tune(PAPER, scenario, _settings(workers=2, scheduler=address))
    assert dask.trace.values == threads.trace.values and dask.text == threads.text
    assert dask.best == threads.best and dask.start == threads.start


def test_tune_refuses_a_bad_scheduler_before_running(tmp_path: Path) -> None:
    with pytest.raises(SweepError, match="--scheduler: expected 'local' or the address"):
        tune(PAPER, load_scenario("paper_case1"), _settings(scheduler="bogus"))
    res = RUNNER.invoke(app, ["tune", "rled_avoidance", "--out", str(tmp_path / "t"),
                              "--scheduler", "tcp://nowhere", "--quiet"])
    assert res.exit_code == 1
    assert "--scheduler: expected 'local' or the address of a Dask scheduler" in res.output
    assert not (tmp_path / "t").exists()  # refused before anything was written


def test_the_rulesets_tuning_block_sets_the_defaults_and_options_override_it(
    tmp_path: Path,
) -> None:
    block = "tuning:\n  tune: [outputs.F.terms]\n  weights: {time: 1, energy: 0.5}\n"
    path = tmp_path / "planner.yaml"
    path.write_text(PAPER.read_text() + block)
    scenario = load_scenario("paper_case1")
    by_block = tune(path, scenario, _settings(tune=None, generations=1))
    assert by_block.settings.tune == ("outputs.F.terms",)
    assert by_block.settings.weights == {"time": 1.0, "energy": 0.5}
    assert all(k.startswith("outputs.F") for k in by_block.changed)
    args = ["tune", str(path), "--samples", "2", "--race", "1", "--generations", "1",
            "--population", "4", "--duration", "0.3", "--holdout-samples", "0", "--workers", "1",
            "--quiet", "--tune", "inputs.e.terms", "--weights", "time=2"]
    res = RUNNER.invoke(app, [*args, "--out", str(tmp_path / "cli")])
    assert res.exit_code == 0, res.output
    report = json.loads((tmp_path / "cli" / "report.json").read_text())
    assert report["settings"]["tune"] == ["inputs.e.terms"]
    assert report["settings"]["weights"] == {"time": 2.0}
    assert all(k.startswith("inputs.e") for k in report["changed"])
    tuned = (tmp_path / "cli" / "planner.tuned.yaml").read_text()
    assert tuned.endswith(block)  # the block is kept as written
    path.write_text(PAPER.read_text() + "tuning:\n  weights: {tme: 1}\n")
    res = RUNNER.invoke(app, [*args[:-2], "--out", str(tmp_path / "bad")])
    assert res.exit_code == 1
    assert f"{path}:94:13: tuning.weights.tme: unknown metric 'tme'" in res.output
    assert "did you mean 'time'?" in res.output


def test_terms_figure_says_so_when_only_rule_weights_were_tuned() -> None:
    import matplotlib

    matplotlib.use("Agg")
    from fuzzyrled.fitting.racing import Scores
    from fuzzyrled.fitting.tuner import tune as generic_tune
    from plant.tune.report import plot_terms

    def cost(candidates: Any, indices: Any) -> Scores:
        return Scores(np.zeros((len(candidates), len(indices))))

    result = generic_tune(builtin_path("sugeno_linear"), cost, _settings(
        tune=("rules.weights",), generations=1))
    fig = plot_terms(result)
    (ax,) = fig.axes
    assert "rule weights only" in ax.texts[0].get_text()
