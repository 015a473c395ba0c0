"""The closed-loop tuning cost: a candidate's Monte Carlo runs scored per sample.

:class:`Objective` is a :data:`fuzzyrled.fitting.racing.Cost`: every candidate ruleset runs on
the same Monte Carlo samples (one :class:`~plant.sweep.SweepPlan` whose ruleset text is swapped:
common random numbers), chunk by chunk through the sweep's own
:func:`~plant.sweep.run.run_chunk`, candidates × chunks in a pool of threads or on a Dask
cluster (:func:`plant.sweep.schedulers.map_chunks`). The generic tuner
(:func:`fuzzyrled.fitting.tuner.tune`) races them: success first, then the mean sample cost.

A sample fails unless it reached the goal without collision; its cost is::

    c = Σ_k w_k · m_k / ref_k

over the metrics ``m_k`` of :data:`METRICS`: time to goal (a failed sample counts the
scenario's duration), final error, ``1 / min clearance`` (a small clearance costs), peak
current, and the electrical energy ``∫ Σ_j |u_e,j · I_j| dt`` of the run
(:func:`plant.results.electrical_energy`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.fitting.racing import Candidate, Scores
from fuzzyrled.types import FloatArray, IntArray
from plant.sweep.plan import SweepPlan
from plant.sweep.run import run_chunk
from plant.sweep.schedulers import map_chunks

if TYPE_CHECKING:
    from distributed import Client

__all__ = ["METRICS", "Objective", "cost_of_rows", "row_costs"]

METRICS: dict[str, float] = {
    "time": 10.0,  # time to goal [s] per 10 s
    "error": 1.0,  # final error [deg] per degree
    "clearance": 10.0,  # 1 / min clearance [1/m] per 1 / (0.1 m)
    "current": 10.0,  # peak current [A] per 10 A
    "energy": 100.0,  # electrical energy [J] per 100 J
}
"""Cost metrics and their reference values (each metric is divided by its reference)."""


def row_costs(
    rows: Sequence[Mapping[str, Any]], weights: Mapping[str, float], duration: float
) -> FloatArray:
    """The cost ``c`` of each sample row (see the module docstring); shape (len(rows),)."""
    total = np.zeros(len(rows))
    for name, weight in weights.items():
        if weight != 0.0:
            values = np.array([_metric(r, name, duration) for r in rows], dtype=float)
            total += weight * values / METRICS[name]
    return total


def cost_of_rows(
    rows: Sequence[Mapping[str, Any]], weights: Mapping[str, float], duration: float
) -> float:
    """The mean cost of some sample rows (:func:`row_costs`)."""
    return float(np.mean(row_costs(rows, weights, duration)))


def _metric(row: Mapping[str, Any], name: str, duration: float) -> float:
    ok = bool(row.get("success"))
    if name == "time":
        t = row.get("time_to_goal_s")
        return float(t) if ok and t is not None else duration
    if name == "error":
        e = row.get("final_error_deg")
        return float(e) if e is not None else 180.0
    if name == "clearance":
        c = row.get("min_clearance_m")
        return 0.0 if c is None else 1.0 / max(float(c), 1e-3)
    if name == "energy":
        energy = row.get("energy_J")
        return float(energy) if energy is not None else 1e6
    i = row.get("peak_current_A")
    return float(i) if i is not None else 1e3


@dataclass
class Objective:
    """Scores candidate rulesets on the plan's samples (a :data:`~fuzzyrled.fitting.racing.Cost`).

    Attributes
    ----------
    plan : SweepPlan
        The samples; its ruleset text is replaced per candidate. The tuner asks for whole
        chunks (its ``race`` is the plan's ``chunk_size``).
    weights : mapping of str to float
        Cost weights by :data:`METRICS` name.
    workers : int
        Threads running chunks (without ``client``).
    client : distributed.Client or None
        A Dask client to run the chunks on instead.
    simulated : int
        Samples this object simulated.
    """

    plan: SweepPlan
    weights: Mapping[str, float]
    workers: int = 1
    client: Client | None = None
    simulated: int = 0

    @property
    def duration(self) -> float:
        """Simulated time of each sample [s]."""
        return float(self.plan.duration or self.plan.scenario.simulation.duration)

    def __call__(self, candidates: Sequence[Candidate], indices: IntArray) -> Scores:
        """Each candidate's cost and failures on the samples ``indices`` (whole chunks)."""
        size = self.plan.chunk_size
        chunks = sorted({int(i) // size for i in indices})
        covered = [i for c in chunks for i in self.plan.chunk_range(c)]
        if covered != [int(i) for i in indices]:
            raise ValueError(f"expected whole chunks of {size} samples, got {list(indices)}")
        plans = [replace(self.plan, ruleset=c.text).to_json() for c in candidates]
        jobs = [(p, c) for p in plans for c in chunks]
        records = map_chunks(jobs, workers=max(1, self.workers), client=self.client,
                             runner=run_chunk)
        cost = np.empty((len(candidates), len(covered)))
        failed = np.empty((len(candidates), len(covered)), dtype=bool)
        for j in range(len(candidates)):
            rows = [r for rec in records[j * len(chunks):(j + 1) * len(chunks)]
                    for r in rec["rows"]]
            self.simulated += len(rows)
            cost[j] = row_costs(rows, self.weights, self.duration)
            failed[j] = [not bool(r.get("success")) for r in rows]
        return Scores(cost, failed)
