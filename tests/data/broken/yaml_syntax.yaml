# expect: 8:7: did not find expected
name: broken
inputs:
  d:
    range: [-2.8, 2.8]
    terms: [
      FL: {type: trapezoid, a: -.inf, b: -.inf, c: -1.8, d: -1.0}
      CL: {type: triangle, a: -1.8, b: -0.4, c: 0.0}
      CR: {type: triangle, a: 0.0, b: 0.4, c: 1.8}
