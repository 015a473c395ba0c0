"""Fitting a ruleset's numbers to data (``fuzzyrled fit``) and the shared tuning machinery.

- :mod:`~fuzzyrled.fitting.api`: :func:`fit` and :func:`write_fit` (also ``fuzzyrled.fit``);
- :mod:`~fuzzyrled.fitting.anfis`: the hybrid rule of ANFIS for Takagi–Sugeno rulesets;
- :mod:`~fuzzyrled.fitting.params`: free numbers as an unconstrained vector (no invalid point);
- :mod:`~fuzzyrled.fitting.search`: CMA-ES and differential evolution over such vectors;
- :mod:`~fuzzyrled.fitting.tuner`: :func:`~fuzzyrled.fitting.tuner.tune` (also
  ``fuzzyrled.tune``): those optimisers on a user's cost over a sample axis, with racing
  (:mod:`~fuzzyrled.fitting.racing`) and a resume log; ``plant.tune`` builds on it;
- :mod:`~fuzzyrled.fitting.genfis`: a grid-partition start from data (``new --from-data``);
- :mod:`~fuzzyrled.fitting.data`, :mod:`~fuzzyrled.fitting.series`: CSV data, splits, and the
  Mackey–Glass and sin(x)/x benchmarks.
"""
