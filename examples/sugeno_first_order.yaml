# A first-order Takagi-Sugeno ruleset: a line follower's steering from the lateral offset and
# the heading error, one local linear law per region, blended by a weighted average. Numbers ours.
name: line_follower
description: Steering rate from the lateral offset and heading error (first-order Sugeno).
inputs:
  offset:                         # left of the line is negative
    units: m
    range: [-0.5, 0.5]
    terms:
      left:   {type: sigmoid, center: -0.15, slope: -30}
      centre: {type: gaussian, mean: 0.0, sigma: 0.08}
      right:  {type: sigmoid, center: 0.15, slope: 30}
  heading:
    units: rad
    range: [-1, 1]
    terms:
      small: {type: gaussian, mean: 0.0, sigma: 0.3}
      large: {type: points, points: [[-1, 1], [-0.3, 0], [0.3, 0], [1, 1]]}
outputs:
  steer:
    units: rad/s
    range: [-2, 2]
    clip: true                    # the linear laws may leave the range at the corners
    terms:
      back_right: {type: linear, coefficients: {offset: -3.0, heading: -1.0}, constant: 0.3}
      hold:       {type: linear, coefficients: {offset: -2.0, heading: -1.5}, constant: 0.0}
      back_left:  {type: linear, coefficients: {offset: -3.0, heading: -1.0}, constant: -0.3}
      damp:       {type: linear, coefficients: {heading: -2.0}, constant: 0.0}
defuzzifier: weighted_average
rules:
  list:
    - if offset is left then steer is back_right
    - if offset is centre and heading is small then steer is hold
    - if offset is centre and heading is large then steer is damp
    - if offset is right then steer is back_left
