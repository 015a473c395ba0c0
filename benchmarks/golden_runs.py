"""Golden runs: the built-in scenarios under every controller and mode, against a recording.

Usage::

    python benchmarks/golden_runs.py [--record FILE.json] [--against RECORDING.json]

Runs each built-in scenario (25 s at most) with each controller kind, and the paper's case with
tracking gains, a 100 Hz sampled planner and the 10 kHz digital mode; prints status, time to
goal, minimum clearance, peak voltage and the final joint angles, and the largest difference of
the final angles from the recording's ``before`` runs: main after issue 13 (the paper's claims:
the planner's derived e terms, the two-sided sonar reading, eq. 23 without the coupling term;
made with ``--record`` and wrapped as ``{"before": ...}``). A change that should not alter the
numbers keeps the statuses and times to goal and the final angles within 1e-6 rad (issue 12's
sampled-planner restarts moved them by 5.5e-11 rad). The default recording is
``benchmarks/results/redesign_golden.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from plant.scenario import Scenario, load_scenario
from plant.simulate import simulate

BUILT_IN = ("paper_case1", "static_only", "crossing", "appearing", "no_obstacle")


def _with(scenario: Scenario, section: str, **values: Any) -> Scenario:
    part = getattr(scenario, section).model_copy(update=values)
    return scenario.model_copy(update={section: part})


def variants() -> dict[str, Scenario]:
    """Every configuration run, by name."""
    out: dict[str, Scenario] = {}
    for name in BUILT_IN:
        scenario = load_scenario(name)
        out[name] = scenario
        for kind in ("apf", "torque_only", "attraction_only"):
            out[f"{name}:{kind}"] = _with(scenario, "controller", kind=kind)
    paper = load_scenario("paper_case1")
    out["paper_case1:tracking"] = _with(paper, "controller", tracking=[0.2, 0.2])
    out["paper_case1:planner100"] = _with(paper, "planner", rate=100.0)
    out["paper_case1:digital"] = _with(paper, "controller", rate=10000.0)
    return out


def run(scenario: Scenario) -> dict[str, Any]:
    """One run's metrics and final angles."""
    started = time.perf_counter()
    r = simulate(scenario, duration=min(scenario.simulation.duration, 25.0))
    m = r.metrics
    return {
        "status": r.status, "t_goal": m.time_to_goal_s, "err": list(m.final_error_deg),
        "clear": m.min_clearance_m, "vmax": m.peak_voltage_V, "imax": m.peak_current_A,
        "n": len(r.time), "q_end": r.q[-1].tolist(), "wall": time.perf_counter() - started,
    }  # fmt: skip


def main() -> None:
    """Run every configuration; compare with the recording."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = Path(__file__).parent / "results/redesign_golden.json"
    parser.add_argument("--against", type=Path, default=here)
    parser.add_argument("--record", type=Path, default=None)
    args = parser.parse_args()
    before = json.loads(args.against.read_text())["before"] if args.against.exists() else {}
    results: dict[str, Any] = {}
    worst = 0.0
    for key, scenario in variants().items():
        now = results[key] = run(scenario)
        line = (f"{key:30s} {now['status']:9s} at goal {now['t_goal']} s, clearance "
                f"{now['clear']:.4f} m, peak {now['vmax']:.2f} V")  # fmt: skip
        if key in before:
            diff = max(abs(a - b) for a, b in zip(now["q_end"], before[key]["q_end"], strict=True))
            same = now["status"] == before[key]["status"] and now["t_goal"] == before[key]["t_goal"]
            worst = max(worst, diff)
            line += f"; final angles {diff:.1e} rad from the recording{'' if same else ' (!)'}"
        print(line, flush=True)
    print(f"largest difference of the final angles: {worst:.2e} rad")
    if args.record is not None:
        args.record.write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
