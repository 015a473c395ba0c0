"""A quick study of the paper's robustness claim: a sweep's samples run in-process, failures listed.

``PYTHONPATH=. python benchmarks/claims_study.py SCENARIO [SAMPLES] [VARY] [KEY=VALUE ...]``
prints the success rate and each failure's status, final errors, least clearance and message.
``KEY=VALUE`` overrides a scenario field before the draw (``controller.kd=[60,20]``,
``planner.ruleset=/tmp/candidate.yaml``; values are YAML).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from plant.scenario import load_scenario
from plant.simulate import simulate_members
from plant.sweep.plan import SweepPlan
from plant.sweep.vary import parse_vary

PAPER_VARY = ("payload=0:1,mass=±20%,R=±10%,L=±10%,obstacle.position=±0.1,"
              "obstacle.velocity=±20%")


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "paper_case1"
    samples = int(sys.argv[2]) if len(sys.argv) > 2 else 64
    spec = sys.argv[3] if len(sys.argv) > 3 and sys.argv[3] != "-" else PAPER_VARY
    scenario = load_scenario(name)
    if len(sys.argv) > 4:
        import yaml

        from plant.scenario import Scenario

        tree = scenario.model_dump()
        for item in sys.argv[4:]:
            key, value = item.split("=", 1)
            *path, last = key.split(".")
            node = tree
            for part in path:
                node = node[part]
            node[last] = yaml.safe_load(value)
        scenario = Scenario.model_validate(tree).with_source(scenario.source)
    plan = SweepPlan.create(scenario, vary=parse_vary(spec, scenario), samples=samples, seed=0)
    values = plan.values()
    planner = plan.planner()
    started = time.perf_counter()
    members = [plan.sample_scenario(i, values[i]) for i in range(samples)]
    results = simulate_members(members, planner=planner)
    wall = time.perf_counter() - started
    ok = 0
    for i, r in enumerate(results):
        m = r.metrics
        good = m.reached_goal and not m.collided
        ok += good
        if not good:
            err = np.round(np.abs(m.final_error_deg), 2)
            print(f"#{i:03d} {m.status:9s} err {err} clr {m.min_clearance_m:.3f} "
                  f"V {m.peak_voltage_V:.0f} I {m.peak_current_A:.1f} {r.message[:90]}")
    t = [r.metrics.time_to_goal_s for r in results if r.metrics.time_to_goal_s is not None]
    clr = [r.metrics.min_clearance_m for r in results]
    volt = [r.metrics.peak_voltage_V for r in results]
    print(f"{name}: {ok}/{samples} = {100 * ok / samples:.1f} %  goal time median "
          f"{np.median(t) if t else float('nan'):.2f} s  min clearance {min(clr):.3f}  "
          f"peak V max {max(volt):.0f}  ({wall:.1f} s)")


if __name__ == "__main__":
    main()
