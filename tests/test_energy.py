"""The electrical energy of a run (``Metrics.energy_J``): hand values, independent quadratures."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import simpson

from plant.results import SimResult, compute_metrics, electrical_energy
from plant.scenario import load_scenario
from plant.simulate import simulate
from plant.sweep import SweepPlan, run_sweep
from plant.tune.objective import METRICS, row_costs

SCENARIO = load_scenario("paper_case1")


@pytest.fixture(scope="module")
def run() -> SimResult:
    return simulate(SCENARIO, duration=2.0)


def test_energy_of_constant_power_is_power_times_time(run: SimResult) -> None:
    k = len(run.time)
    # joint 1 drives 3 V x 2 A, joint 2 regenerates -3 V x 2 A: |.| counts both, 12 W
    steady = replace(run, voltage=np.tile([3.0, -3.0], (k, 1)), current=np.full((k, 2), 2.0))
    metrics = compute_metrics(steady, SCENARIO, ())
    assert metrics.energy_J == pytest.approx(12.0 * (run.time[-1] - run.time[0]), rel=1e-12)


def test_energy_is_the_integral_of_the_recorded_power(run: SimResult) -> None:
    power = np.abs(run.voltage * run.current).sum(axis=1)
    assert run.metrics.energy_J > 0
    assert run.metrics.energy_J == pytest.approx(simpson(power, x=run.time), rel=1e-3)


def test_energy_barely_changes_with_a_ten_times_finer_recording(run: SimResult) -> None:
    fine = SCENARIO.model_copy(update={"simulation": SCENARIO.simulation.model_copy(
        update={"output_rate": 10 * SCENARIO.simulation.output_rate})})
    assert simulate(fine, duration=2.0).metrics.energy_J == pytest.approx(
        run.metrics.energy_J, rel=5e-3)


def test_energy_is_in_the_sweep_rows_and_weighs_in_the_tuning_cost() -> None:
    plan = SweepPlan.create(SCENARIO, samples=1, seed=0, duration=2.0)
    (row,) = run_sweep(plan, workers=1).rows
    assert row["energy_J"] == pytest.approx(simulate(SCENARIO, duration=2.0).metrics.energy_J)
    cost = row_costs([row], {"energy": 2.0}, 40.0)
    assert cost.tolist() == pytest.approx([2.0 * row["energy_J"] / METRICS["energy"]])


def test_electrical_energy_of_one_sample_is_zero() -> None:
    assert electrical_energy(np.zeros(1), np.ones((1, 2)), np.ones((1, 2))) == 0.0
