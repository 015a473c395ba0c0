# A short case for sweeps and their tests (a candidate built-in): the paper's goal, started
# 11.5 and 6.5 degrees away, a disc leaving the goal pose to the right. Everything else as in
# paper_case1.yaml ("paper" = fixed by the paper, "ours" = chosen by us).
name: sweep_smoke
description: >-
  Short (4 s) case for Monte Carlo sweeps: the paper's goal from (-62, 18) deg, with the
  uncertain plant of paper_case1 and a disc (r = 0.15 m) that starts 0.28 m from link 2 and
  moves away at 0.6 m/s. The paper's controller reaches the goal in about 2.7 s.
arm:
  payload: 0.5                 # [kg] ours: an unknown load at the tip
  viscous: [2.0, 1.0]          # [N m s/rad] ours
  coulomb: [1.0, 0.5]          # [N m] ours
nominal:                       # what the controller believes (all ours, as in paper_case1)
  mass_scale: 0.95
  payload: 0.5
  resistance_scale: 1.1
  inductance_scale: 0.9
  ke_scale: 1.05
  friction_scale: 0.8
controller:
  eps1: 2.0                    # ours, as in paper_case1
planner:
  ruleset: rled_avoidance
start:
  q_deg: [-62.0, 18.0]         # [deg] ours: near the goal
goal:
  q_deg: [-73.5211, 11.4592]   # [deg] paper
obstacles:
  - shape: disc
    name: leaving disc
    center: [1.6, -2.2]        # [m] ours
    radius: 0.15               # [m] ours
    velocity: [0.6, 0.0]       # [m/s] ours
disturbances:                  # as in paper_case1 (ours)
  torque_amplitude: [1.0, 0.5]
  torque_frequency: [0.5, 0.8]
  voltage_amplitude: [0.5, 0.5]
  voltage_frequency: [2.0, 3.0]
simulation:
  duration: 4.0                # [s]
