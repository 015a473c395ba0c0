# A first-order Takagi-Sugeno system: three local linear models of y(x, v) blended by gaussian
# memberships of x, to exercise linear consequents. Numbers are ours.
name: sugeno_linear
description: First-order Sugeno blend of three local linear models (weighted average).
inputs:
  x:
    range: [-5, 5]
    terms:
      negative: {type: sigmoid, center: -2.0, slope: -2.0}
      zero:     {type: gaussian, mean: 0.0, sigma: 1.2}
      positive: {type: sigmoid, center: 2.0, slope: 2.0}
  v:
    range: [-1, 1]
    terms:
      slow: {type: bell, center: 0.0, width: 0.5, slope: 2.0}
      fast: {type: points, points: [[-1, 1], [-0.5, 0], [0.5, 0], [1, 1]]}
outputs:
  y:
    range: [-10, 10]
    terms:
      left:   {type: linear, coefficients: {x: 1.0, v: 0.5}, constant: -2.0}
      flat:   {type: linear, coefficients: {x: 0.2}, constant: 0.0}
      right:  {type: linear, coefficients: {x: 1.0, v: -0.5}, constant: 2.0}
      brake:  {type: constant, value: 0.0}
defuzzifier: weighted_average
rules:
  list:
    - if x is negative then y is left
    - if x is zero and v is slow then y is flat
    - if x is zero and v is fast then y is brake with 0.5
    - if x is positive then y is right
