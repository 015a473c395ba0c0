# A Mamdani ruleset: a room heater's power from the temperature error and its trend.
# Fuzzy output sets, min implication, max aggregation, centroid over 201 points. Numbers are ours.
name: heater
description: Heater power from the temperature error and how fast the room warms (Mamdani).
inputs:
  error:                          # set point minus room temperature
    units: K
    range: [-5, 5]
    terms:
      hot:  {type: trapezoid, a: -.inf, b: -.inf, c: -2.0, d: 0.0}
      ok:   {type: triangle, a: -2.0, b: 0.0, c: 2.0}
      cold: {type: trapezoid, a: 0.0, b: 2.0, c: .inf, d: .inf}
  trend:                          # how fast the room warms
    units: K/min
    range: [-1, 1]
    terms:
      cooling: {type: sigmoid, center: -0.3, slope: -10}
      steady:  {type: gaussian, mean: 0.0, sigma: 0.25}
      warming: {type: sigmoid, center: 0.3, slope: 10}
outputs:
  power:
    units: "%"
    range: [0, 100]
    terms:
      none: {type: trapezoid, a: -.inf, b: -.inf, c: 0, d: 25}
      low:  {type: triangle, a: 0, b: 30, c: 60}
      high: {type: trapezoid, a: 40, b: 80, c: .inf, d: .inf}
operators: {and: min, or: max, implication: min, aggregation: max}
defuzzifier: {type: centroid, resolution: 201}
rules:
  list:
    - if error is hot then power is none
    - if error is ok and trend is cooling then power is low
    - if error is ok and trend is steady then power is low with 0.5
    - if error is ok and trend is warming then power is none
    - if error is cold and not trend is warming then power is high
    - if error is cold and trend is warming then power is low
