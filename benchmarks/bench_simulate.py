"""How fast the closed loop runs: the paper's case against real time, and batched.

Usage::

    python benchmarks/bench_simulate.py [--scenario paper_case1] [--method BDF]
        [--batch 256] [--separate 3] [--duration S] [--repeat 5] [--out FILE.json]

Prints and writes as JSON:

- the paper's case (B = 1): simulated time, wall time (median of ``--repeat`` warm runs; the
  first run of the process, which loads the compiled kernels, apart), how many times faster than
  real time, right-hand-side calls, the same run on the numpy path (``FUZZYRLED_JIT=0``), and
  the cost of one numpy call of each part of the right-hand side (the planner = sonar + fuzzy
  controller, the robust controller, the plant) at B = 1 and B = 256;
- a batch of ``--batch`` perturbed copies (initial angles moved by N(0, 0.01 rad)) run together
  by :func:`plant.simulate.simulate_batch`, against ``--separate`` of the same copies run one by
  one: wall time per scenario of each and the ratio (256 separate runs would take too long to
  time every time; the separate runs' median is the per-scenario cost);
- the batch runs with ``simulation.batch_method`` (RODAS4 on per-member steps by default, the
  compiled right-hand side under it); the separate runs are timed with the scenario's
  ``method`` (compiled), the same on the numpy path, and with RODAS4;
- ``--method`` overrides the scenario's solver (e.g. LSODA, whose steps cost a tenth of BDF's).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import statistics
import time
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from plant.compiled import ENV_VAR, compiled_loop
from plant.scenario import Scenario, load_scenario
from plant.simulate import ClosedLoop, initial_state, simulate, simulate_batch


def per_call(fn: Callable[[], object], repeat: int = 300, reps: int = 5) -> float:
    """Median over ``reps`` of the mean wall time of ``repeat`` calls [s]."""
    fn()
    samples = []
    for _ in range(reps):
        start = time.perf_counter()
        for _ in range(repeat):
            fn()
        samples.append((time.perf_counter() - start) / repeat)
    return statistics.median(samples)


def call_costs(loop: ClosedLoop, x: np.ndarray, repeat: int) -> dict[str, float]:
    """Cost of one call of each part of the right-hand side at the states ``x (B, 8)`` [s]."""
    f = loop.forces(0.0, x)
    voltage = loop.control(x, f).voltage
    return {
        "rate_s": per_call(lambda: loop.rate(0.0, x, f), repeat),
        "planner_s": per_call(lambda: loop.forces(0.0, x), repeat),
        "sense_s": per_call(lambda: loop.sense(0.0, x), repeat),
        "control_s": per_call(lambda: loop.control(x, f), repeat),
        "plant_rate_s": per_call(lambda: loop.plant_rate(0.0, x[:, :6], voltage), repeat),
    }


def perturbed(loop: ClosedLoop, scenario: Scenario, batch: int) -> np.ndarray:
    """``batch`` initial states: the scenario's, angles moved by N(0, 0.01 rad) (seeded)."""
    x0 = initial_state(loop, scenario)
    states = np.repeat(x0, batch, axis=0)
    states[1:, 0:2] += np.random.default_rng(0).normal(0.0, 0.01, (batch - 1, 2))
    return states


@contextlib.contextmanager
def _jit_off() -> Iterator[None]:
    """Runs inside take the numpy path (``FUZZYRLED_JIT=0``)."""
    saved = os.environ.get(ENV_VAR)
    os.environ[ENV_VAR] = "0"
    try:
        yield
    finally:
        if saved is None:
            del os.environ[ENV_VAR]
        else:
            os.environ[ENV_VAR] = saved


def _with_method(scenario: Scenario, method: str) -> Scenario:
    simulation = scenario.simulation.model_copy(update={"method": method})
    return scenario.model_copy(update={"simulation": simulation})


def batch_section(
    scenario: Scenario, batch: int, separate: int, duration: float | None
) -> dict[str, Any]:
    """The batch (``simulation.batch_method``) against separate runs of its first members.

    Separate runs are timed with the scenario's ``method`` (the way a single run is made) and
    with RODAS4 (the batch's own integrator, so the ratio shows the vectorisation alone).
    """
    loop = ClosedLoop.from_scenario(scenario)
    states = perturbed(loop, scenario, batch)
    start = time.perf_counter()
    results = simulate_batch(scenario, states, duration=duration)
    batch_wall = time.perf_counter() - start
    numpy_name = f"{scenario.simulation.method} numpy"
    singles: dict[str, list[float]] = {scenario.simulation.method: [], numpy_name: [], "RODAS4": []}
    for b in range(separate):  # interleaved
        for name, walls in singles.items():
            method = name.split()[0]
            with _jit_off() if name == numpy_name else contextlib.nullcontext():
                start = time.perf_counter()
                simulate_batch(_with_method(scenario, method), states[b : b + 1], duration=duration)
                walls.append(time.perf_counter() - start)
    per_separate = statistics.median(singles[scenario.simulation.method])
    per_numpy = statistics.median(singles[numpy_name])
    per_rodas = statistics.median(singles["RODAS4"])
    per_batch = batch_wall / batch
    return {
        "members": batch,
        "batch_method": scenario.simulation.batch_method,
        "wall_time_s": batch_wall,
        "per_scenario_s": per_batch,
        "rhs_calls": results[0].metrics.rhs_calls,
        "simulated_time_s": max(r.metrics.simulated_time_s for r in results),
        "statuses": dict(Counter(r.status for r in results)),
        "separate_runs_timed": separate,
        "separate_method": scenario.simulation.method,
        "separate_per_scenario_s": per_separate,
        "separate_wall_times_s": singles[scenario.simulation.method],
        "separate_rodas4_per_scenario_s": per_rodas,
        "separate_rodas4_wall_times_s": singles["RODAS4"],
        "separate_numpy_per_scenario_s": per_numpy,
        "separate_numpy_wall_times_s": singles[numpy_name],
        "speedup_per_scenario": per_separate / per_batch,
        "speedup_vs_separate_numpy": per_numpy / per_batch,
        "speedup_vs_separate_rodas4": per_rodas / per_batch,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_case1")
    parser.add_argument("--method", default=None, help="override simulation.method")
    parser.add_argument("--batch", type=int, default=256, help="batch size (0: skip)")
    parser.add_argument("--separate", type=int, default=3, help="separate runs to time")
    parser.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    parser.add_argument("--repeat", type=int, default=5, help="warm single runs to time")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "simulate.json"))
    args = parser.parse_args()

    scenario = load_scenario(args.scenario)
    if args.method is not None:
        simulation = scenario.simulation.model_copy(update={"method": args.method})
        scenario = scenario.model_copy(update={"simulation": simulation})
    # the first run in a process loads the compiled kernels (and compiles them once after an
    # install): timed apart; the real-time factor is the median of warm runs
    first = simulate(scenario, duration=args.duration)
    warm = [simulate(scenario, duration=args.duration) for _ in range(args.repeat)]
    result = sorted(warm, key=lambda r: r.metrics.wall_time_s)[len(warm) // 2]
    m = result.metrics
    with _jit_off():
        numpy_run = simulate(scenario, duration=args.duration).metrics

    loop = ClosedLoop.from_scenario(scenario)
    x1 = initial_state(loop, scenario)
    costs = call_costs(loop, x1, 300)
    costs_256 = call_costs(loop, perturbed(loop, scenario, 256), 30)
    report: dict[str, Any] = {
        "scenario": scenario.name,
        "status": result.status,
        "simulated_time_s": m.simulated_time_s,
        "wall_time_s": m.wall_time_s,
        "realtime_factor": m.realtime_factor,
        "warm_wall_times_s": [r.metrics.wall_time_s for r in warm],
        "compiled": compiled_loop(ClosedLoop.from_scenario(scenario)) is not None,
        "first_run_wall_s": first.metrics.wall_time_s,
        "numpy_path_wall_s": numpy_run.wall_time_s,
        "numpy_path_realtime_factor": numpy_run.realtime_factor,
        "numpy_path_rhs_calls": numpy_run.rhs_calls,
        "rhs_calls": m.rhs_calls,
        "rhs_calls_per_simulated_s": m.rhs_calls / m.simulated_time_s,
        "per_call": costs,
        "per_call_B256": costs_256,
        "metrics": m.to_dict(),
        "mode": "digital" if scenario.controller.rate else "continuous",
        "planner_rate_hz": scenario.planner.rate,
        "method": scenario.simulation.method,
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
    print(f"{scenario.name}: {result.status} after {m.simulated_time_s:.2f} s simulated "
          f"({scenario.simulation.method})")
    how = "compiled" if report["compiled"] else "numpy"
    print(f"  wall time        {m.wall_time_s:8.3f} s  ({m.realtime_factor:.1f}x real time, {how}; "
          f"median of {args.repeat} warm runs; first run in the process "
          f"{report['first_run_wall_s']:.2f} s)")
    print(f"  numpy path       {numpy_run.wall_time_s:8.3f} s  "
          f"({numpy_run.realtime_factor:.1f}x real time, {numpy_run.rhs_calls} calls)")
    rate = report["rhs_calls_per_simulated_s"]
    print(f"  rhs calls        {m.rhs_calls:8d}    ({rate:.0f} per simulated s)")
    for name, value in costs.items():
        print(f"  {name:<16} {value * 1e6:8.1f} us per call (B = 1)   "
              f"{costs_256[name] * 1e6:8.1f} us (B = 256)")
    if args.batch > 0:
        b = batch_section(scenario, args.batch, args.separate, args.duration)
        report["batch"] = b
        print(f"  batch of {b['members']}: {b['wall_time_s']:.2f} s wall, "
              f"{b['per_scenario_s']:.3f} s per scenario ({b['statuses']}); "
              f"separate runs (medians of {b['separate_runs_timed']}) "
              f"{b['separate_per_scenario_s']:.3f} s each with {b['separate_method']} "
              f"compiled, {b['separate_numpy_per_scenario_s']:.2f} s on numpy, "
              f"{b['separate_rodas4_per_scenario_s']:.2f} s with RODAS4: batched per scenario "
              f"{b['speedup_per_scenario']:.1f}x / {b['speedup_vs_separate_numpy']:.1f}x / "
              f"{b['speedup_vs_separate_rodas4']:.1f}x faster")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"  wrote {out}")


if __name__ == "__main__":
    main()
