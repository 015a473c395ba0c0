"""The paper's claims, measured: robust reaching, the planner's signal, the paper's controller.

Usage::

    PYTHONPATH=. python benchmarks/paper_claims.py [--samples 256] [--figures docs]

1. Robustness: the sweep of issue 13 (``paper_case1``, 256 samples, seed 0, ``payload=0:1,
   mass=±20%,R=±10%,L=±10%,obstacle.position=±0.1,obstacle.velocity=±20%``) under each controller
   kind; success with its Wilson interval, collisions, saturated runs, each failure's status.
2. Every built-in scenario: status, time to goal, least clearance, peak voltage, saturated time,
   the largest change of ``F_art`` between consecutive 100 Hz samples over ``F_max`` (outside
   an obstacle's appearance) and the slowdown ratio.
3. The coupling term ``K_1ᵀ a`` off (the paper's eq. 23, the default) and on: V(t) of both.

Writes ``benchmarks/results/claims.json`` and, with ``--figures``, ``paper_case1_d_force.png``
(the planner's d and F_art per joint) and ``paper_case1_coupling.png`` (V(t) both ways).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from plant.scenario import Scenario, builtin_scenarios, load_scenario
from plant.simulate import simulate, simulate_members
from plant.sweep.plan import SweepPlan
from plant.sweep.report import wilson_interval
from plant.sweep.vary import parse_vary

VARY = ("payload=0:1,mass=±20%,R=±10%,L=±10%,obstacle.position=±0.1,"
        "obstacle.velocity=±20%")  # fmt: skip
CONTROLLERS = ("paper", "attraction_only", "apf", "torque_only")


def robustness(samples: int, controller: str) -> dict[str, Any]:
    """The sweep's samples under one controller kind, run in-process as `fuzzyrled sweep` does."""
    base = load_scenario("paper_case1")
    plan = SweepPlan.create(
        base, vary=parse_vary(VARY, base), samples=samples, seed=0, controller=controller
    )
    values = plan.values()
    members = [plan.sample_scenario(i, values[i]) for i in range(samples)]
    started = time.perf_counter()
    results = simulate_members(members, planner=plan.planner())
    wall = time.perf_counter() - started
    ok = [r.metrics.reached_goal and not r.metrics.collided for r in results]
    rate = wilson_interval(sum(ok), samples)
    failures = [
        {"sample": i, "status": r.status, "message": r.message,
         "final_error_deg": [round(float(e), 3) for e in r.metrics.final_error_deg]}
        for i, r in enumerate(results) if not ok[i]
    ]  # fmt: skip
    goal_times = [r.metrics.time_to_goal_s for r in results if r.metrics.time_to_goal_s]
    return {
        "controller": controller,
        "samples": samples,
        "success": sum(ok),
        "rate": rate.rate,
        "wilson_low": rate.low,
        "wilson_high": rate.high,
        "collisions": sum(r.metrics.collided for r in results),
        "saturated_runs": sum(r.metrics.saturated_s > 0.0 for r in results),
        "statuses": {s: sum(r.status == s for r in results) for s in {r.status for r in results}},
        "median_time_to_goal_s": float(np.median(goal_times)) if goal_times else None,
        "min_clearance_m": float(min(r.metrics.min_clearance_m for r in results)),
        "peak_voltage_V": float(max(r.metrics.peak_voltage_V for r in results)),
        "failures": failures[:20],
        "wall_s": wall,
    }


def scenario_row(name: str) -> dict[str, Any]:
    """One built-in scenario's run and the planner-signal numbers."""
    m = simulate(load_scenario(name)).metrics
    return {
        "scenario": name,
        "status": m.status,
        "time_to_goal_s": m.time_to_goal_s,
        "min_clearance_m": m.min_clearance_m,
        "peak_voltage_V": m.peak_voltage_V,
        "peak_current_A": m.peak_current_A,
        "saturated_s": m.saturated_s,
        "force_step": list(m.force_step),
        "slowdown_ratio": m.slowdown_ratio,
        "final_error_deg": list(m.final_error_deg),
    }


def _coupled(scenario: Scenario, on: bool) -> Scenario:
    ctl = scenario.controller.model_copy(update={"coupling": on})
    return scenario.model_copy(update={"controller": ctl})


def figures(folder: Path) -> list[Path]:
    """The d / F_art series of the paper case and V(t) with the coupling term off and on."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    base = load_scenario("paper_case1")
    off, on = simulate(_coupled(base, False)), simulate(_coupled(base, True))
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    fig, axes = plt.subplots(2, 2, figsize=(10, 5.5), sharex=True, constrained_layout=True)
    for j in (0, 1):
        axes[0, j].plot(off.time, off.d[:, j], color="tab:blue")
        axes[0, j].axhline(0.0, color="0.6", lw=0.8)
        axes[0, j].set_ylabel(f"$d_{j + 1}$ [m]")
        axes[0, j].set_title(f"joint {j + 1}")
        axes[1, j].plot(off.time, off.f_art[:, j], color="tab:red")
        axes[1, j].set_ylabel(rf"$F_{{art,{j + 1}}}$ [N m]")
        axes[1, j].set_xlabel("time [s]")
    fig.suptitle("paper_case1: the planner's distance (+2.8 m: nothing in range) and force")
    out.append(folder / "paper_case1_d_force.png")
    fig.savefig(out[-1], dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 3.6), constrained_layout=True)
    ax.semilogy(off.time, np.maximum(off.lyapunov, 1e-6), label="eq. 23 (no $K_1^T a$, default)")
    ax.semilogy(on.time, np.maximum(on.lyapunov, 1e-6), label="with $K_1^T a$ (option)", ls="--")
    ax.set_ylim(1e-6, None)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(r"$V = \frac{1}{2}a^T M a + \frac{1}{2}\eta^T L \eta$ [J]")
    ax.set_title("paper_case1: Lyapunov function, coupling term off and on")
    ax.legend()
    out.append(folder / "paper_case1_coupling.png")
    fig.savefig(out[-1], dpi=110)
    plt.close(fig)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--samples", type=int, default=256)
    parser.add_argument("--figures", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/claims.json"))
    parser.add_argument(
        "--figures-only", action="store_true", help="only redraw the figures into docs/"
    )
    args = parser.parse_args()
    if args.figures_only:
        for path in figures(Path(__file__).resolve().parents[1] / "docs"):
            print("wrote", path)
        return
    report: dict[str, Any] = {"vary": VARY, "sweeps": [], "scenarios": []}
    for controller in CONTROLLERS:
        row = robustness(args.samples, controller)
        report["sweeps"].append(row)
        print(f"{controller:16s} success {row['success']}/{row['samples']} "
              f"{100 * row['rate']:.1f} % [{100 * row['wilson_low']:.1f}, "
              f"{100 * row['wilson_high']:.1f}]  collisions {row['collisions']}  "
              f"saturated {row['saturated_runs']}  {row['statuses']}  ({row['wall_s']:.0f} s)")
    for name in builtin_scenarios():
        row = scenario_row(name)
        report["scenarios"].append(row)
        ratio = row["slowdown_ratio"]
        print(f"{name:17s} {row['status']:8s} goal {row['time_to_goal_s']}  clearance "
              f"{row['min_clearance_m']:.3f}  V {row['peak_voltage_V']:.0f}  saturated "
              f"{row['saturated_s']:.2f} s  dF/F_max {np.round(row['force_step'], 3).tolist()}  "
              f"slowdown {'-' if ratio is None else f'{ratio:.2f}'}")
    for off_on in (False, True):
        m = simulate(_coupled(load_scenario("paper_case1"), off_on)).metrics
        report[f"coupling_{'on' if off_on else 'off'}"] = {
            "status": m.status, "time_to_goal_s": m.time_to_goal_s,
            "peak_voltage_V": m.peak_voltage_V,
        }  # fmt: skip
    if args.figures is not None:
        for path in figures(args.figures):
            print("wrote", path)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2, default=float) + "\n")
    print("wrote", args.out)


if __name__ == "__main__":
    main()
