# A ruleset with two mistakes, for `fuzzyrled validate examples/broken.yaml`: two cells of the
# rule table name terms that output F does not have. Both are reported at once, with line,
# column, the field, the valid names and the nearest one.
name: broken
inputs:
  d:
    range: [-2.8, 2.8]
    terms:
      L: {type: triangle, a: -2.8, b: -1.4, c: 0.0}
      Z: {type: triangle, a: -1.4, b: 0.0, c: 1.4}
      R: {type: triangle, a: 0.0, b: 1.4, c: 2.8}
  e:
    range: [-3.1416, 3.1416]
    terms:
      N: {type: trapezoid, a: -.inf, b: -.inf, c: -1.0, d: 0.0}
      P: {type: trapezoid, a: 0.0, b: 1.0, c: .inf, d: .inf}
outputs:
  F:
    range: [-1, 1]
    terms:
      LB: {type: constant, value: 0.75}
      Z:  {type: constant, value: 0.0}
      RB: {type: constant, value: -0.75}
defuzzifier: weighted_average
rules:
  table:
    rows: e
    columns: d
    output: F
    cells:
      N: [Z, LBB, RB]
      P: [LB, Z, R]
