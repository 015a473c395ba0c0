"""Closed-loop tuning of a planner ruleset: ``fuzzyrled tune`` and its Python API.

- :mod:`~plant.tune.run`: :func:`tune` (the generic :func:`fuzzyrled.tune` on the closed-loop
  cost, with the Monte Carlo plan and its scheduler) and :class:`TuneSettings`; it returns a
  :class:`fuzzyrled.fitting.tuner.TuneResult`;
- :mod:`~plant.tune.objective`: the closed-loop cost (success, then a weighted cost per sample);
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

from fuzzyrled.fitting.tuner import TuneResult
from plant.tune.run import TuneSettings, tune

__all__ = ["TuneResult", "TuneSettings", "tune"]
