"""``fuzzyrled simulate``: files, JSON metrics, errors, in-process."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from cli.main import app
from plant.results import SimResult

RUNNER = CliRunner()
METRICS = {
    "reached_goal",
    "final_error_deg",
    "time_to_goal_s",
    "min_clearance_m",
    "collided",
    "slowdown",
    "saturated_s",
    "force_step",
    "slowdown_ratio",
    "peak_voltage_V",
    "peak_current_A",
    "energy_J",
    "simulated_time_s",
    "wall_time_s",
    "rhs_calls",
    "status",
}


def test_simulate_writes_data_metrics_and_figures(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = RUNNER.invoke(
        app, ["simulate", "--duration", "0.3", "--out", str(out), "--json", "--no-animation"]
    )
    assert result.exit_code == 3, result.output  # a timeout: the goal was not reached
    metrics = json.loads(result.stdout)
    assert set(metrics) == METRICS
    assert metrics["simulated_time_s"] == 0.3 and metrics["status"] == "timeout"
    for name in (
        "result.npz",
        "result.csv",
        "metrics.json",
        "workspace.png",
        "time_series.png",
        "energy.png",
    ):
        assert (out / name).stat().st_size > 0, name
    assert not (out / "run.gif").exists()
    assert json.loads((out / "metrics.json").read_text()) == metrics
    loaded = SimResult.load_npz(out / "result.npz")
    assert loaded.time[-1] == 0.3 and loaded.q.shape[1] == 2
    header = (out / "result.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["t", "q1", "q2"]


def test_simulate_prints_a_readable_summary_when_not_json(tmp_path: Path) -> None:
    result = RUNNER.invoke(
        app,
        ["simulate", "no_obstacle", "--duration", "0.2", "--out", str(tmp_path), "--no-figures"],
    )
    assert result.exit_code == 3, result.output
    assert "scenario no_obstacle: timeout" in result.stdout
    assert "min_clearance_m" in result.stdout and "results in" in result.stdout
    assert "simulating" not in result.stdout  # no progress bar when not on a terminal


def test_simulate_with_a_broken_scenario_names_file_and_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nobstacles:\n  - shape: disc\n    center: [1, 1]\n    radius: -1\n")
    result = RUNNER.invoke(app, ["simulate", str(bad), "--out", str(tmp_path / "o")])
    assert result.exit_code == 1
    assert f"{bad}:5:13: obstacles[0].radius" in result.stderr
    assert "Traceback" not in result.output


def test_simulate_with_an_unknown_scenario_name_suggests_one(tmp_path: Path) -> None:
    result = RUNNER.invoke(app, ["simulate", "paper_case", "--out", str(tmp_path)])
    assert result.exit_code == 1
    assert "paper_case1" in result.stderr


def test_simulate_rejects_a_non_positive_duration() -> None:
    result = RUNNER.invoke(app, ["simulate", "--duration", "-1"])
    assert result.exit_code == 2
    assert "--duration" in result.stderr


def test_simulate_with_another_ruleset(tmp_path: Path) -> None:
    from fuzzyrled.io.yaml import builtin_path

    result = RUNNER.invoke(
        app,
        [
            "simulate",
            "no_obstacle",
            "--ruleset",
            str(builtin_path("rled_avoidance")),
            "--duration",
            "0.2",
            "--out",
            str(tmp_path),
            "--no-figures",
            "--json",
        ],
    )
    assert result.exit_code == 3, result.output


def test_simulate_exits_0_when_the_goal_is_reached_and_says_so_in_its_help(
    tmp_path: Path,
) -> None:
    result = RUNNER.invoke(
        app, ["simulate", "no_obstacle", "--out", str(tmp_path), "--no-figures", "--json", "-q"]
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["status"] == "goal"
    assert result.stderr == ""  # --quiet: no progress
    help_text = RUNNER.invoke(app, ["simulate", "-h"]).stdout
    assert "Exit status: 0 the arm reached the goal; 3 it did not" in " ".join(help_text.split())
