import json, sys, time
import numpy as np
from plant.scenario import load_scenario
from plant.simulate import simulate
out = {}
variants = {}
for name in ["paper_case1", "static_only", "crossing", "appearing", "no_obstacle"]:
    sc = load_scenario(name)
    variants[name] = sc
    for kind in ["apf", "torque_only", "attraction_only"]:
        c = sc.controller.model_copy(update={"kind": kind})
        variants[f"{name}:{kind}"] = sc.model_copy(update={"controller": c})
sc = load_scenario("paper_case1")
variants["paper_case1:tracking"] = sc.model_copy(update={"controller": sc.controller.model_copy(update={"tracking": [1.0, 1.0]})})
variants["paper_case1:planner100"] = sc.model_copy(update={"planner": sc.planner.model_copy(update={"rate": 100.0})})
variants["paper_case1:digital"] = sc.model_copy(update={"controller": sc.controller.model_copy(update={"rate": 10000.0})})
only = sys.argv[2:] 
for key, sc in variants.items():
    if only and key not in only: continue
    t = time.time()
    r = simulate(sc, duration=min(sc.simulation.duration, 25.0))
    m = r.metrics
    out[key] = dict(status=r.status, t_goal=m.time_to_goal_s, err=list(m.final_error_deg), clear=m.min_clearance_m,
                    vmax=m.peak_voltage_V, imax=m.peak_current_A, n=len(r.time), q_end=r.q[-1].tolist(), wall=time.time()-t)
    print(key, out[key], flush=True)
json.dump(out, open(sys.argv[1], "w"), indent=1)
