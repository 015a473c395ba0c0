"""How the paper's case converges with the integrator's tolerances.

Usage::

    python benchmarks/tolerance_study.py [--scenario paper_case1] [--out FILE.json]

Runs the scenario with RADAU5 (the simulator's integrator) at relative tolerances 1e-3 … 1e-7
(``atol = rtol / 100``) and against a reference run (RADAU5 at rtol 1e-10, atol 1e-12; the
integrator itself is checked against scipy's Radau in ``tests/test_simulate.py``) prints and
writes, per run: the
right-hand-side calls, the wall time, the largest joint-angle difference over the recorded
samples [rad], and the differences of the metrics a user reads (final error [deg], time to goal
[s], minimum clearance [m], slowdown [rad/s], peak voltage [V]). This is the evidence for the
tolerances a scenario file sets.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from plant.results import SimResult
from plant.scenario import Scenario, load_scenario
from plant.simulate import simulate

RUNS = [("RADAU5", r) for r in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7)]
REFERENCE = ("RADAU5", 1e-10)


def run(scenario: Scenario, method: str, rtol: float) -> tuple[SimResult, float]:
    """The scenario with ``method`` at ``rtol`` (``atol = rtol / 100``); result and wall time."""
    update = {"method": method, "rtol": rtol, "atol": rtol / 100}
    sim = scenario.simulation.model_copy(update=update)
    start = time.perf_counter()
    result = simulate(scenario.model_copy(update={"simulation": sim}))
    return result, time.perf_counter() - start


def compare(result: SimResult, ref: SimResult) -> dict[str, Any]:
    """Differences of ``result`` from the reference run."""
    n = min(len(result.time), len(ref.time))
    m, r = result.metrics, ref.metrics

    def diff(a: float | None, b: float | None) -> float | None:
        return None if a is None or b is None else abs(a - b)

    return {
        "max_q_difference_rad": float(np.max(np.abs(result.q[:n] - ref.q[:n]))),
        "final_error_deg": float(np.max(np.abs(np.subtract(m.final_error_deg, r.final_error_deg)))),
        "time_to_goal_s": diff(m.time_to_goal_s, r.time_to_goal_s),
        "min_clearance_m": diff(m.min_clearance_m, r.min_clearance_m),
        "slowdown_rad_s": diff(m.slowdown, r.slowdown),
        "peak_voltage_V": diff(m.peak_voltage_V, r.peak_voltage_V),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_case1")
    parser.add_argument(
        "--out", default=str(Path(__file__).parent / "results" / "tolerance.json")
    )
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    ref, ref_wall = run(scenario, *REFERENCE)
    rows = []
    print(f"{scenario.name}: reference {REFERENCE[0]} rtol {REFERENCE[1]:g}: "
          f"{ref.metrics.rhs_calls} calls, {ref_wall:.1f} s, {ref.status}")
    print(f"{'method':<8}{'rtol':>7}{'calls':>8}{'wall s':>8}{'max |dq| rad':>14}"
          f"{'final deg':>11}{'goal s':>9}{'clear m':>10}{'peak V':>9}")
    for method, rtol in RUNS:
        result, wall = run(scenario, method, rtol)
        d = compare(result, ref)
        rows.append({"method": method, "rtol": rtol, "atol": rtol / 100,
                     "rhs_calls": result.metrics.rhs_calls, "wall_time_s": wall,
                     "status": result.status, "differences": d})  # fmt: skip

        def fmt(v: float | None) -> str:
            return "n/a" if v is None else f"{v:.1e}"

        print(f"{method:<8}{rtol:>7.0e}{result.metrics.rhs_calls:>8}{wall:>8.2f}"
              f"{d['max_q_difference_rad']:>14.1e}{d['final_error_deg']:>11.1e}"
              f"{fmt(d['time_to_goal_s']):>9}{fmt(d['min_clearance_m']):>10}"
              f"{fmt(d['peak_voltage_V']):>9}", flush=True)
    report = {
        "scenario": scenario.name,
        "reference": {"method": REFERENCE[0], "rtol": REFERENCE[1], "atol": REFERENCE[1] / 100,
                      "rhs_calls": ref.metrics.rhs_calls, "wall_time_s": ref_wall,
                      "metrics": ref.metrics.to_dict()},
        "runs": rows,
    }  # fmt: skip
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
