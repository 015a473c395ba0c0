"""Sweep figures: the clearance figure draws against what varies, statuses read in words."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from typer.testing import CliRunner

from cli.main import app
from plant.scenario import Scenario, load_scenario
from plant.sweep import SweepPlan, parse_vary, summarize, write_report
from plant.sweep.report import clearance_axis, plot_clearance_vs_speed, plot_distributions
from plant.sweep.run import SweepResult

SMOKE = Path(__file__).parent / "data" / "sweep_smoke.yaml"


@pytest.fixture(scope="module")
def smoke() -> Scenario:
    return load_scenario(SMOKE)  # one disc moving at 0.6 m/s


def rows_of(
    plan: SweepPlan, clearance: Any, statuses: list[str], speed: Any = 0.6
) -> list[dict[str, Any]]:
    """Sample rows as the runner writes them, with the plan's drawn values and given outcomes."""
    drawn, columns = plan.values(), plan.columns()
    speeds = np.broadcast_to(speed, len(statuses))
    return [
        {
            "index": i, "chunk": 0, **{c: float(drawn[i, j]) for j, c in enumerate(columns)},
            "obstacle_speed_mps": float(speeds[i]), "status": status,
            "success": status == "goal", "collided": status == "collision",
            "min_clearance_m": float(clearance[i]),
            "time_to_goal_s": 1.0 if status == "goal" else None,
            "final_error_deg": 0.5,
        }
        for i, status in enumerate(statuses)
    ]  # fmt: skip


def test_clearance_figure_goes_against_the_drawn_value_that_matters_when_speed_is_fixed(
    smoke: Scenario, tmp_path: Path
) -> None:
    plan = SweepPlan.create(smoke, vary=parse_vary("payload=0:2,R=±10%", smoke), samples=8, seed=1)
    r2 = plan.values()[:, plan.columns().index("R[1]")]
    clearance = 0.5 - 2.0 * (r2 - r2.mean())  # falls with R[1] only: |rho| = 1 for R[1]
    result = SweepResult(plan, rows_of(plan, clearance, ["goal"] * 6 + ["timeout", "stalled"]))
    axis = clearance_axis(result)
    assert (axis.column, axis.file) == ("R[1]", "clearance_vs_R_1.png")
    assert "|Spearman ρ| 1.00" in axis.note and "same in every sample" in axis.note
    files = [p.name for p in write_report(result, tmp_path)]
    assert files[-2:] == ["histograms.png", "clearance_vs_R_1.png"]
    assert (tmp_path / "clearance_vs_R_1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["clearance_figure"]["column"] == "R[1]"
    assert summary["statuses"]["timeout"] == 1 and summary["statuses"]["stalled"] == 1
    ax = plot_clearance_vs_speed(result)
    assert ax.get_xlabel() == "R[1] [ohm] (drawn)"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == [
        "goal reached (6)", "still moving at the end (1)", "stalled (1)", "contact"
    ]  # fmt: skip
    x, y = ax.collections[0].get_offsets().T
    np.testing.assert_allclose(x, r2[:6])
    np.testing.assert_allclose(y, clearance[:6])


def test_clearance_figure_goes_against_speed_when_the_obstacle_speed_varies(
    smoke: Scenario, tmp_path: Path
) -> None:
    plan = SweepPlan.create(
        smoke, vary=parse_vary("obstacle.velocity=±0.2", smoke), samples=5, seed=0
    )
    speed = np.linspace(0.4, 0.8, 5)
    result = SweepResult(plan, rows_of(plan, 1.0 - speed, ["goal"] * 4 + ["collision"], speed))
    axis = clearance_axis(result)
    assert (axis.column, axis.file) == ("obstacle_speed_mps", "clearance_vs_speed.png")
    assert plot_clearance_vs_speed(result).get_xlabel() == "obstacle speed [m/s] (fastest obstacle)"
    assert [p.name for p in write_report(result, tmp_path)][-1] == "clearance_vs_speed.png"


def test_no_clearance_figure_when_nothing_varies_and_the_summary_says_why(
    smoke: Scenario, tmp_path: Path
) -> None:
    plan = SweepPlan.create(smoke, vary=parse_vary("payload=1", smoke), samples=4, seed=0)
    result = SweepResult(plan, rows_of(plan, np.full(4, 0.3), ["goal"] * 4))
    axis = clearance_axis(result)
    assert axis.column is None and axis.file is None and "nothing drawn varies" in axis.note
    files = [p.name for p in write_report(result, tmp_path)]
    assert files[-1] == "histograms.png" and not list(tmp_path.glob("clearance_vs_*.png"))
    assert (
        json.loads((tmp_path / "summary.json").read_text())["clearance_figure"]["note"] == axis.note
    )
    assert summarize(result)["clearance_figure"]["file"] is None


def test_histograms_name_statuses_in_words(smoke: Scenario) -> None:
    plan = SweepPlan.create(smoke, vary=parse_vary("payload=0:2", smoke), samples=6, seed=0)
    statuses = ["goal", "goal", "timeout", "timeout", "collision", "stalled"]
    result = SweepResult(plan, rows_of(plan, np.linspace(0.1, 0.6, 6), statuses))
    clearance_panel = plot_distributions(result)[0]
    labels = [t.get_text() for t in clearance_panel.get_legend().get_texts()]
    assert labels[:4] == [
        "goal reached", "collision", "still moving at the end", "stalled"
    ]  # fmt: skip
    assert "timeout" not in labels


def test_cli_summary_says_statuses_in_words_and_what_the_clearance_figure_shows(
    tmp_path: Path,
) -> None:
    args = ["sweep", str(SMOKE), "--samples", "3", "--vary", "payload=0:1", "--duration", "0.05",
            "--workers", "1", "--out", str(tmp_path / "s")]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "still moving at the end 3" in result.stdout and "timeout" not in result.stdout
    assert "clearance figure     against payload" in result.stdout
    assert (tmp_path / "s" / "clearance_vs_payload.png").exists()
