"""Monte Carlo sweeps: perturbed copies of a scenario, run in chunks, summarised with intervals.

A sweep draws ``N`` scenarios around a base one, simulates them and reports how often the arm
reaches its goal without collision. Each step is a module, each a function of plain data:

1. :mod:`~plant.sweep.vary` -- what varies: :func:`parse_vary` reads ``--vary`` items
   ``NAME=SPEC`` against the base scenario (:data:`PARAMETERS`: payload, masses, motors' ``R``
   and ``L``, start, obstacles' positions and velocities); every problem is reported before
   anything runs. Only the true plant varies, never the controller's nominal model.
2. :mod:`~plant.sweep.plan` -- the samples: :class:`SweepPlan` holds everything the results
   depend on (the base scenario, the ruleset's text, the perturbations, ``N``, the seed, the
   chunk size); each perturbation draws from its own seeded stream, so sample ``i`` is the same
   whatever the chunking, the scheduler and the other perturbations.
3. :mod:`~plant.sweep.run` -- one chunk: :func:`run_chunk` runs its samples (alone where single
   runs are compiled, else as batches of the samples that share their obstacles) into rows;
   a sample whose run raises is reported with status ``"error"``.
4. :mod:`~plant.sweep.schedulers` and :mod:`~plant.sweep.store` -- every chunk:
   :func:`run_sweep` runs them in this process, a pool of processes or on Dask, writes each to
   ``OUT/chunks/chunk_XXXX.json`` as it finishes and, with ``resume``, skips those written.
5. :mod:`~plant.sweep.report` -- the summary: success and collision rates with Wilson
   intervals, distributions of clearance, time to goal and final error with intervals for their
   medians, ``samples.csv`` / ``samples.json`` / ``summary.json`` and figures.

Examples
--------
>>> from plant.scenario import Scenario
>>> base = Scenario(name="demo", arm={"payload": 0.5})
>>> plan = SweepPlan.create(base, vary=parse_vary("payload=0:2", base), samples=2, seed=1,
...                         duration=0.02)
>>> result = run_sweep(plan, workers=1)
>>> [row["status"] for row in result.rows], summarize(result)["success"]["n"]
(['timeout', 'timeout'], 2)
"""

from plant.sweep.errors import SweepError
from plant.sweep.plan import DEFAULT_CHUNK_SIZE, SweepPlan
from plant.sweep.report import (
    Distribution,
    Rate,
    median_interval,
    plot_clearance_vs_speed,
    plot_distributions,
    summarize,
    wilson_interval,
    write_report,
)
from plant.sweep.run import STATUSES, SweepResult, run_chunk
from plant.sweep.schedulers import run_sweep
from plant.sweep.vary import PARAMETERS, Vary, parse_vary

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "PARAMETERS",
    "STATUSES",
    "Distribution",
    "Rate",
    "SweepError",
    "SweepPlan",
    "SweepResult",
    "Vary",
    "median_interval",
    "parse_vary",
    "plot_clearance_vs_speed",
    "plot_distributions",
    "run_chunk",
    "run_sweep",
    "summarize",
    "wilson_interval",
    "write_report",
]
