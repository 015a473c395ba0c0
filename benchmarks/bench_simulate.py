"""How fast the closed loop runs: each configuration against real time, batches, sweeps.

Usage::

    python benchmarks/bench_simulate.py [--repeat 5] [--batch 64] [--sweep 48] [--out FILE.json]

Prints and writes as JSON (default ``benchmarks/results/simulate.json``):

- the first run in this process (numba loads the cached kernels; on a fresh install it
  compiles them first) and, per configuration, the median wall time of ``--repeat`` warm runs
  and how many times faster than real time (and the same from the process's CPU time: with a
  moving obstacle :func:`plant.simulate.simulate` runs the obstacle-free reference run on a
  second thread, so the wall time is less than the CPU time where a second core is free): the
  paper's case; the ``apf`` baseline; tracking gains ``Λ = (0.2, 0.2)`` (with K_D = (60, 20),
  (1, 1) pulls the arm into the disc); the planner sampled at 1 kHz; the digital mode at
  10 kHz;
- a batch of ``--batch`` perturbed copies of the paper's case (initial angles moved by
  N(0, 0.01 rad)) run by :func:`plant.simulate.simulate_batch` (rows on threads) against the
  same copies run one by one, and whether each member's result is bit for bit its own run's;
- a ``--sweep``-sample sweep of the paper's case (payload, masses, R, L varied) on 1 and on 2
  worker processes, and the speed-up.

Issue 12's targets: paper case >= 100x, each other configuration >= 50x, 48-sample sweep
on 2 workers >= 1.7x faster than on 1.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from plant.loop import ClosedLoop, initial_state
from plant.scenario import Scenario, load_scenario
from plant.simulate import simulate, simulate_batch

TARGETS = {"paper_case1": 100.0, "apf": 50.0, "tracking": 50.0, "planner_1kHz": 50.0,
           "digital_10kHz": 50.0}  # fmt: skip


def configurations() -> dict[str, Scenario]:
    """The configurations timed, by name."""
    paper = load_scenario("paper_case1")

    def with_(section: str, **values: Any) -> Scenario:
        part = getattr(paper, section).model_copy(update=values)
        return paper.model_copy(update={section: part})

    return {
        "paper_case1": paper,
        "apf": with_("controller", kind="apf"),
        "tracking": with_("controller", tracking=(0.2, 0.2)),
        "planner_1kHz": with_("planner", rate=1000.0),
        "digital_10kHz": with_("controller", rate=10000.0),
    }


def time_runs(scenario: Scenario, repeat: int) -> dict[str, Any]:
    """Median warm wall and CPU times of ``repeat`` runs and the real-time factors."""
    walls, cpus, result = [], [], None
    for _ in range(repeat):
        started, cpu_started = time.perf_counter(), time.process_time()
        result = simulate(scenario)
        walls.append(time.perf_counter() - started)
        cpus.append(time.process_time() - cpu_started)
    assert result is not None
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    simulated = result.metrics.simulated_time_s
    return {
        "status": result.status,
        "simulated_s": simulated,
        "wall_s": wall,
        "realtime_factor": simulated / wall,
        "cpu_s": cpu,
        "cpu_realtime_factor": simulated / cpu,
        "rhs_calls": result.metrics.rhs_calls,
    }


def time_batch(batch: int) -> dict[str, Any]:
    """A batch of perturbed copies against the same copies one by one."""
    scenario = load_scenario("paper_case1")
    loop = ClosedLoop.from_scenario(scenario)
    x0 = np.repeat(initial_state(loop, scenario), batch, axis=0)
    x0[1:, 0:2] += np.random.default_rng(0).normal(0.0, 0.01, (batch - 1, 2))
    started = time.perf_counter()
    together = simulate_batch(scenario, x0)
    batch_wall = time.perf_counter() - started
    started = time.perf_counter()
    alone = [simulate_batch(scenario, x0[b : b + 1])[0] for b in range(batch)]
    separate_wall = time.perf_counter() - started
    same = all(np.array_equal(a.q, b.q) for a, b in zip(together, alone, strict=True))
    return {
        "members": batch,
        "batch_wall_s": batch_wall,
        "separate_wall_s": separate_wall,
        "speedup": separate_wall / batch_wall,
        "members_bit_identical_to_their_own_runs": same,
        "statuses": sorted({r.status for r in together}),
    }


def time_sweep(samples: int) -> dict[str, Any]:
    """A sweep of the paper's case on 1 and on 2 worker processes."""
    from plant.sweep import SweepPlan, parse_vary, run_sweep

    scenario = load_scenario("paper_case1")
    vary = parse_vary("payload=0:1,mass=±20%,R=±10%,L=±10%", scenario)
    plan = SweepPlan.create(scenario, vary=vary, samples=samples, seed=0, chunk_size=4)
    out: dict[str, Any] = {"samples": samples}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as folder:
            started = time.perf_counter()
            result = run_sweep(plan, Path(folder), workers=workers)
            out[f"workers_{workers}_wall_s"] = time.perf_counter() - started
        out[f"workers_{workers}_success"] = sum(bool(r["success"]) for r in result.rows)
    out["speedup_2_over_1"] = out["workers_1_wall_s"] / out["workers_2_wall_s"]
    return out


def main() -> None:
    """Run the benchmark, print the numbers and write them as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--sweep", type=int, default=48)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results/simulate.json")
    args = parser.parse_args()

    report: dict[str, Any] = {
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "cores": os.cpu_count(), "machine": platform.machine()},
    }  # fmt: skip
    started = time.perf_counter()
    simulate(load_scenario("paper_case1"), duration=0.1)
    report["first_run_s"] = time.perf_counter() - started
    print(f"first run in this process (kernels loaded): {report['first_run_s']:.2f} s")
    runs = {}
    for name, scenario in configurations().items():
        simulate(scenario, duration=0.1)  # its kernels' specialisations loaded
        runs[name] = time_runs(scenario, args.repeat) | {"target": TARGETS[name]}
        r = runs[name]
        print(f"{name:15s} {r['simulated_s']:6.2f} s simulated in {r['wall_s']:.3f} s: "
              f"{r['realtime_factor']:6.1f}x real time (target {r['target']:g}x; CPU "
              f"{r['cpu_s']:.3f} s, {r['cpu_realtime_factor']:.1f}x), {r['rhs_calls']} calls, "
              f"{r['status']}")  # fmt: skip
    report["runs"] = runs
    report["batch"] = time_batch(args.batch)
    b = report["batch"]
    print(f"batch of {b['members']}: {b['batch_wall_s']:.2f} s together, "
          f"{b['separate_wall_s']:.2f} s one by one ({b['speedup']:.2f}x); members identical "
          f"to their own runs: {b['members_bit_identical_to_their_own_runs']}")  # fmt: skip
    if args.sweep:
        report["sweep"] = time_sweep(args.sweep)
        s = report["sweep"]
        print(f"sweep of {s['samples']}: {s['workers_1_wall_s']:.2f} s on 1 worker, "
              f"{s['workers_2_wall_s']:.2f} s on 2 ({s['speedup_2_over_1']:.2f}x)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
