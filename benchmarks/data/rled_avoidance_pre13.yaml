# The reactive planner of Wei, Mbede and Huang, "Fuzzy and Robust Control System of Intelligent
# RLED Arm Manipulators for Dynamic Obstacles": one fuzzy controller per joint, evaluated on line.
#
# FROM THE PAPER: the two inputs and their term names (d: FL L CL CR R FR; e: BN SN Z SP BP),
# the 9 output terms (LVB LB LS LVS Z RVS RS RB RVB; positive = move the link left, i.e.
# counter-clockwise), 30 rules, the product t-norm, weighted-average defuzzification, the sonar
# range delta = 2.8 m (the range of d) and zeta = 0.4 m (the core edge of CL / CR), and rule 1
# (if d is FL and e is BN then F is LS).
#
# OURS (the paper publishes neither its table nor its breakpoints): the table below follows
#   level = clip(A(e) + Rp(d), -4, 4),  A(BN, SN, Z, SP, BP) = (2, 1, 0, -1, -2),
#   Rp(FL, L, CL, CR, R, FR) = (0, -2, -4, 4, 2, 0),  LVB = 4 ... Z = 0 ... RVB = -4,
# which keeps rule 1, is antisymmetric (mirroring the scene flips the output) and lets far
# obstacles add nothing; the breakpoints of every term; and the output levels level / 4, so F is
# a fraction of the per-joint F_max the simulator scales it by.
#
# Sign conventions: e = q - q_goal [rad] (BN: the goal lies to the left, so push left);
# d = signed clearance [m] from the links this joint moves to the nearest sensed obstacle,
# negative when the obstacle is on the left; d = +2.8 when nothing is in range.
name: rled_avoidance
description: >-
  Reactive obstacle-avoidance planner of one joint of the RLED arm (Wei, Mbede, Huang): a 6 x 5
  rule table over the signed obstacle distance d and the position error e; output F_art as a
  fraction of F_max.
inputs:
  d:
    description: signed clearance to the nearest sensed obstacle (negative = on the left)
    units: m
    range: [-2.8, 2.8]          # paper: sonar range delta = 2.8 m
    terms:
      FL: {type: trapezoid, a: -.inf, b: -.inf, c: -1.8, d: -1.0}   # far left (ours)
      L:  {type: triangle, a: -1.8, b: -1.0, c: -0.4}                # left (ours)
      CL: {type: trapezoid, a: -1.0, b: -0.4, c: 0.0, d: 0.0}       # close left; -0.4 = -zeta (paper)
      CR: {type: trapezoid, a: 0.0, b: 0.0, c: 0.4, d: 1.0}         # close right; 0.4 = zeta (paper)
      R:  {type: triangle, a: 0.4, b: 1.0, c: 1.8}                   # right (ours)
      FR: {type: trapezoid, a: 1.0, b: 1.8, c: .inf, d: .inf}       # far right (ours)
  e:
    description: joint position error q - q_goal
    units: rad
    range: [-3.1416, 3.1416]
    terms:
      BN: {type: trapezoid, a: -.inf, b: -.inf, c: -1.0, d: -0.3}   # big negative (ours)
      SN: {type: triangle, a: -1.0, b: -0.3, c: 0.0}                 # small negative (ours)
      Z:  {type: triangle, a: -0.3, b: 0.0, c: 0.3}                  # zero (ours)
      SP: {type: triangle, a: 0.0, b: 0.3, c: 1.0}                   # small positive (ours)
      BP: {type: trapezoid, a: 0.3, b: 1.0, c: .inf, d: .inf}       # big positive (ours)
outputs:
  F:
    description: artificial force F_art as a fraction of the joint's F_max (positive = left / CCW)
    units: F_max
    range: [-1.0, 1.0]
    no_fire: default             # cannot happen: the d and e terms cover their ranges
    default: 0.0
    terms:                       # level / 4 (ours)
      LVB: {type: constant, value: 1.0}     # left very big
      LB:  {type: constant, value: 0.75}    # left big
      LS:  {type: constant, value: 0.5}     # left small
      LVS: {type: constant, value: 0.25}    # left very small
      Z:   {type: constant, value: 0.0}     # zero
      RVS: {type: constant, value: -0.25}   # right very small
      RS:  {type: constant, value: -0.5}    # right small
      RB:  {type: constant, value: -0.75}   # right big
      RVB: {type: constant, value: -1.0}    # right very big
operators:
  and: product                   # paper: product t-norm
defuzzifier: weighted_average    # paper: weighted average
rules:
  table:
    rows: e
    columns: d                   # columns in d's term order: FL, L, CL, CR, R, FR
    output: F
    cells:
      #     FL    L     CL    CR    R     FR
      BN: [LS,   Z,    RS,   LVB,  LVB,  LS ]    # rule 1 (paper): d FL and e BN -> LS
      SN: [LVS,  RVS,  RB,   LVB,  LB,   LVS]
      Z:  [Z,    RS,   RVB,  LVB,  LS,   Z  ]
      SP: [RVS,  RB,   RVB,  LB,   LVS,  RVS]
      BP: [RS,   RVB,  RVB,  LS,   Z,    RS ]
