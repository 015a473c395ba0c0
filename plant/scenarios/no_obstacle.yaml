# The paper's case without any obstacle: the reference for the time to goal and the speed.
# Every number as in paper_case1.yaml ("paper" = fixed by the paper, "ours" = chosen by us).
name: no_obstacle
description: >-
  The paper's start and goal, nothing in the workspace: the arm swings straight to the goal.
arm:
  lengths: [1.2, 1.1]          # [m] ours; the paper fixes l1 + l2 = 2.3 m
  masses: [0.8, 2.3]           # [kg] ours (point masses at the link ends)
  model: point_masses          # ours
  payload: 0.5                 # [kg] ours: an unknown load at the tip
  g: 9.8                       # [m/s^2]
  viscous: [2.0, 1.0]          # [N m s/rad] ours
  coulomb: [1.0, 0.5]          # [N m] ours
  coulomb_velocity: 0.01       # [rad/s] ours: smoothing of the Coulomb term
  half_width: 0.02             # [m] paper: link half-width d_a = 20 mm
motors:
  gear: [107.815, 53.7063]     # [-] ours: PUMA 560 joints 2 and 3
  kt: [0.26, 0.26]             # [N m/A] ours
  ke: [0.26, 0.26]             # [V s/rad] ours
  resistance: [1.6, 1.6]       # [ohm] ours
  inductance: [4.8e-3, 4.8e-3] # [H] ours (L/R = 3 ms: the loop is stiff)
  voltage_limit: 48.0          # [V] ours: a 48 V supply (an AMC 12A8-class brush PWM amplifier takes 20-80 V)
  current_limit: 12.0          # [A] that amplifier's peak current (I_d is clipped there)
nominal:                       # what the controller believes (all ours)
  mass_scale: 0.95             # link masses 5 % low
  payload: 0.5                 # the max payload the controller is designed for
  resistance_scale: 1.1        # R 10 % high
  inductance_scale: 0.9        # L 10 % low
  ke_scale: 1.05               # K_e 5 % high
  friction_scale: 0.8          # friction 20 % low
controller:                    # robust two-step controller, eqs. 18-27 (gains ours)
  kd: [60.0, 20.0]             # [N m s/rad] ours: damping ratio >= 0.7 with the planner's goal stiffness
  kp: [20.0, 20.0]             # [V/A]
  rho1: [30.0, 13.0]           # [N m] ours: above |f~_1| over the declared uncertainty (see README)
  rho2: 3.0                    # [V]
  eps1: 2.0                    # ours: boundary layer of gamma_1 (0.5 damps the final approach 4x slower)
  eps2: 0.5                    # ours
  coupling: false              # paper eq. 23 has no K_1^T a in u_e (true: our option)
  tracking: null               # paper: a = -qd (no planned trajectory)
  id_filter: 0.002             # [s] ours: filter giving dI_d/dt
  rate: null                   # continuous controller
planner:
  ruleset: rled_avoidance      # the 30-rule table (built-in)
  f_max: [150.0, 60.0]         # [N m] ours
  rate: null                   # ours: planner evaluated continuously (a number = sampled sonar [Hz], ZOH)
  sonar_range: 2.8             # [m] paper: delta
  zeta: 0.4                    # [m] paper: safety distance
start:
  q_deg: [91.6732, 5.7296]     # [deg] paper: q(0) = (1.6, 0.1) rad
  qd: [0.0, 0.0]               # [rad/s] at rest
goal:
  q_deg: [-73.5211, 11.4592]   # [deg] paper: q_d = (-1.2832, 0.2) rad
  tolerance_deg: 1.0           # [deg] ours
  speed_tolerance: 0.02        # [rad/s] ours
  settle_time: 0.5             # [s] ours
obstacles: []                  # none
disturbances:                  # sinusoidal tau_d, u_d (ours)
  torque_amplitude: [1.0, 0.5]   # [N m]
  torque_frequency: [0.5, 0.8]   # [Hz]
  voltage_amplitude: [0.5, 0.5]  # [V]
  voltage_frequency: [2.0, 3.0]  # [Hz]
simulation:
  duration: 40.0               # [s]
  method: RADAU5               # Radau IIA of order 5, compiled with the loop (plant.kernels)
  rtol: 1.0e-5                 # ours: q within 4e-7 rad of a rtol-1e-9 run (tolerance_study)
  atol: 1.0e-7
  output_rate: 100             # [Hz]
  stop_on_collision: true
  stop_at_goal: true
