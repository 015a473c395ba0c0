"""``fuzzyrled bench``: runs in-process and reports its numbers (not checked for speed)."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from cli.main import app


def test_bench_quick_json_reports_engine_loop_and_simulation_numbers() -> None:
    result = CliRunner().invoke(app, ["bench", "--quick", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert set(report) == {"engine", "closed_loop", "simulation", "machine"}
    assert all(v > 0 for v in report["engine"].values())
    sim = report["simulation"]
    assert set(report["closed_loop"]) == {
        "planner_us_B1", "rate_us_B1", "planner_us_B256", "rate_us_B256"
    }
    assert (sim["scenario"], sim["status"], sim["simulated_s"]) == ("paper_case1", "timeout", 3.0)
    assert sim["realtime_factor"] == sim["simulated_s"] / sim["wall_s"]
    assert sim["rhs_calls"] > 0
    assert sim["first_run_wall_s"] > 0


def test_bench_prints_a_table_with_the_simulation_line() -> None:
    result = CliRunner().invoke(app, ["bench", "--quick"])
    assert result.exit_code == 0, result.output
    assert "points/s" in result.output
    assert "simulation of paper_case1 (RADAU5): 3.00 s simulated" in result.output
