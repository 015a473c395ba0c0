"""Closed-loop tuning of a planner ruleset: ``fuzzyrled tune`` and its Python API.

- :mod:`~plant.tune.run`: :func:`tune` (the run: parameterisation, optimiser, resumable state),
  :class:`TuneSettings`, :class:`TuneResult`;
- :mod:`~plant.tune.objective`: success rate first, then a weighted cost, over common random
  numbers, with racing;
- :mod:`~plant.tune.report`: the holdout comparison, the README table, the figures.

Examples
--------
>>> from plant.scenario import load_scenario
>>> from fuzzyrled.io.yaml import builtin_path
>>> settings = TuneSettings(tune=("outputs.F.terms",), samples=2, race=1, generations=1,
...                         population=4, budget_s=None, duration=0.2)
>>> result = tune(builtin_path("rled_avoidance"), load_scenario("paper_case1"), settings)
>>> len(result.trace.values), result.best.samples
(4, 2)
"""

from plant.tune.run import TuneResult, TuneSettings, tune

__all__ = ["TuneResult", "TuneSettings", "tune"]
