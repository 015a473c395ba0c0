"""``fuzzyrled bench``: runs in-process and reports its numbers (not checked for speed)."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from cli.main import app


def test_bench_quick_json_reports_engine_loop_and_simulation_numbers() -> None:
    result = CliRunner().invoke(app, ["bench", "--quick", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert set(report) == {"engine", "closed_loop", "simulation", "machine"}
    assert all(v > 0 for v in report["engine"].values())
    sim = report["simulation"]
    loop = report["closed_loop"]
    assert set(loop) == {
        f"{name}_us_B{batch}" for name in ("planner", "rate", "rate_held") for batch in (1, 256)
    }
    for batch in (1, 256):  # the planner's share is part of the right-hand side that contains it
        assert 0 <= loop[f"planner_us_B{batch}"] <= loop[f"rate_us_B{batch}"]
        assert loop[f"planner_us_B{batch}"] + loop[f"rate_held_us_B{batch}"] == pytest.approx(
            loop[f"rate_us_B{batch}"]
        )
    assert (sim["scenario"], sim["status"]) == ("paper_case1", "goal")  # a whole run, even --quick
    assert sim["realtime_factor"] == sim["simulated_s"] / sim["wall_s"]
    assert sim["rhs_calls"] > 0
    assert sim["first_run_wall_s"] > 0


def test_bench_prints_a_table_with_the_simulation_line() -> None:
    result = CliRunner().invoke(app, ["bench", "--quick"])
    assert result.exit_code == 0, result.output
    assert "points/s" in result.output
    assert "simulation of paper_case1 (RADAU5): " in result.output
    assert "(goal)" in result.output and "timeout" not in result.output
    assert "right-hand side" in result.output and "+ planner and sonar" in result.output
