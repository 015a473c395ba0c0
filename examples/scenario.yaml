# A custom scenario. Every section left out takes the paper case's value (plant/scenarios/
# paper_case1.yaml; `fuzzyrled schema --scenario` describes every field).
name: example
description: >-
  The paper's start and goal, a static box on the left of the start and a disc that drifts
  slowly across, far below the goal pose (ours).
start:
  q_deg: [91.6732, 5.7296]     # [deg] the paper's q(0) = (1.6, 0.1) rad
goal:
  q_deg: [-73.5211, 11.4592]   # [deg] the paper's q_d = (-1.2832, 0.2) rad
  tolerance_deg: 1.0
obstacles:
  - shape: box
    name: box
    center: [-1.9, 1.8]        # [m]
    size: [0.4, 0.6]           # [m]
    angle_deg: 20.0
  - shape: disc
    name: drifting disc
    center: [-2.0, -2.9]       # [m] at t = 0
    radius: 0.15               # [m]
    velocity: [0.1, 0.0]       # [m/s]
simulation:
  duration: 20.0               # [s]
