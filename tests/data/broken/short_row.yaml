# expect: 31:10: rules.table.cells.P: expected 3 cells
name: broken
inputs:
  d:
    range: [-2.8, 2.8]
    terms:
      FL: {type: trapezoid, a: -.inf, b: -.inf, c: -1.8, d: -1.0}
      CL: {type: triangle, a: -1.8, b: -0.4, c: 0.0}
      CR: {type: triangle, a: 0.0, b: 0.4, c: 1.8}
  e:
    range: [-3, 3]
    terms:
      N: {type: triangle, a: -3, b: -3, c: 0}
      P: {type: triangle, a: 0, b: 3, c: 3}
outputs:
  F:
    range: [-1, 1]
    terms:
      LB: {type: constant, value: 1}
      Z: {type: constant, value: 0}
      RB: {type: constant, value: -1}
operators: {and: product}
defuzzifier: weighted_average
rules:
  table:
    rows: e
    columns: d
    output: F
    cells:
      N: [LB, Z, RB]
      P: [Z, LB]
