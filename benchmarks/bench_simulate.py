"""How fast the closed loop runs: the paper's case against real time.

Usage::

    python benchmarks/bench_simulate.py [--scenario paper_case1] [--out FILE.json]

Prints the simulated time, the wall time, how many times faster than real time the run was, the
number of right-hand-side calls and the cost of one call (closed-loop RHS with and without the
planner, B = 1), and writes the numbers as JSON.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from plant.scenario import load_scenario
from plant.simulate import ClosedLoop, initial_state, simulate


def per_call(fn: Callable[[], object], repeat: int = 300) -> float:
    """Mean wall time of one call [s]."""
    fn()
    start = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - start) / repeat


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_case1")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "simulate.json"))
    args = parser.parse_args()

    scenario = load_scenario(args.scenario)
    result = simulate(scenario)
    m = result.metrics

    loop = ClosedLoop.from_scenario(scenario)
    x = initial_state(loop, scenario)
    f = loop.forces(0.0, x)
    costs = {
        "rate_s": per_call(lambda: loop.rate(0.0, x, f)),
        "planner_s": per_call(lambda: loop.forces(0.0, x)),
        "control_s": per_call(lambda: loop.control(x, f)),
        "plant_rate_s": per_call(lambda: loop.plant_rate(0.0, x[:, :6], np.zeros((1, 2)))),
    }
    report = {
        "scenario": scenario.name,
        "status": result.status,
        "simulated_time_s": m.simulated_time_s,
        "wall_time_s": m.wall_time_s,
        "realtime_factor": m.realtime_factor,
        "rhs_calls": m.rhs_calls,
        "rhs_calls_per_simulated_s": m.rhs_calls / m.simulated_time_s,
        "per_call": costs,
        "metrics": m.to_dict(),
        "mode": "digital" if scenario.controller.rate else "continuous",
        "planner_rate_hz": scenario.planner.rate,
        "method": scenario.simulation.method,
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
    print(f"{scenario.name}: {result.status} after {m.simulated_time_s:.2f} s simulated")
    print(f"  wall time        {m.wall_time_s:8.2f} s  ({m.realtime_factor:.2f}x real time)")
    rate = report["rhs_calls_per_simulated_s"]
    print(f"  rhs calls        {m.rhs_calls:8d}    ({rate:.0f} per simulated s)")
    for name, value in costs.items():
        print(f"  {name:<16} {value * 1e6:8.1f} us per call (B = 1)")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"  wrote {out}")


if __name__ == "__main__":
    main()
