# A classic Mamdani controller (the restaurant tipping problem), here to exercise the Mamdani path
# of the engine: min implication, max aggregation, centroid over 200 points. Numbers are ours.
name: tipper
description: How much to tip, from the quality of the service and of the food (Mamdani).
inputs:
  service:
    units: score
    range: [0, 10]
    terms:
      poor:      {type: gaussian, mean: 0.0, sigma: 1.5}
      good:      {type: gaussian, mean: 5.0, sigma: 1.5}
      excellent: {type: gaussian, mean: 10.0, sigma: 1.5}
  food:
    units: score
    range: [0, 10]
    terms:
      rancid:    {type: trapezoid, a: -.inf, b: -.inf, c: 1.0, d: 3.0}
      delicious: {type: trapezoid, a: 7.0, b: 9.0, c: .inf, d: .inf}
outputs:
  tip:
    units: "%"
    range: [0, 30]
    terms:
      cheap:    {type: triangle, a: 0, b: 5, c: 10}
      average:  {type: triangle, a: 10, b: 15, c: 20}
      generous: {type: triangle, a: 20, b: 25, c: 30}
operators:
  and: min
  or: max
  implication: min
  aggregation: max
defuzzifier: {type: centroid, resolution: 200}
rules:
  list:
    - if service is poor or food is rancid then tip is cheap
    - if service is good then tip is average
    - if service is excellent or food is delicious then tip is generous
