"""The tuning objective: success rate first, then a weighted cost, over common random numbers.

Every candidate ruleset runs on the same Monte Carlo samples (one :class:`~plant.sweep.SweepPlan`
whose ruleset text is swapped: common random numbers), in chunks of ``race`` samples through the
sweep's own :func:`~plant.sweep.run.run_chunk`, candidates × chunks in a pool of threads.

Value of a candidate (lower is better)::

    V = failures / N + (1 / N) · c / (1 + c),   c = Σ_k w_k · mean over samples of m_k / ref_k

so one more failure always outweighs any cost (the cost term is below ``1 / N``). The metrics
``m_k`` (:data:`METRICS`) are time to goal (a failed sample counts the scenario's duration),
final error, ``1 / min clearance`` (a small clearance costs), and peak current; energy is not among
them (a sweep's rows do not carry it).

Racing: after its first chunk a candidate whose failures already exceed the incumbent's over
all N samples cannot have a better success rate; it is rejected with the value
``f₁ / n₁ + 1 / N`` (worse than any fully evaluated candidate with that failure rate) and its
remaining chunks never run.

Every evaluated candidate is cached by its ruleset text (and written to ``evaluations.jsonl``
by :mod:`plant.tune.run` after each generation), which makes a tuning run resumable.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from fuzzyrled.types import FloatArray
from plant.sweep.plan import SweepPlan
from plant.sweep.run import run_chunk

__all__ = ["METRICS", "Evaluation", "Objective", "cost_of_rows", "ruleset_key"]

METRICS: dict[str, float] = {
    "time": 10.0,  # time to goal [s] per 10 s
    "error": 1.0,  # final error [deg] per degree
    "clearance": 10.0,  # 1 / min clearance [1/m] per 1 / (0.1 m)
    "current": 10.0,  # peak current [A] per 10 A
}
"""Cost metrics and their reference values (each metric is divided by its reference)."""


def ruleset_key(text: str) -> str:
    """Cache key of a candidate: SHA-256 of its ruleset text."""
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class Evaluation:
    """One candidate's outcome.

    Attributes
    ----------
    value : float
        The objective (see the module docstring).
    failures : int
        Failed samples among those run.
    samples : int
        Samples run (``race`` when rejected early, else N).
    cost : float
        The weighted cost ``c`` over the samples run.
    raced : bool
        Rejected after the first chunk.
    """

    value: float
    failures: int
    samples: int
    cost: float
    raced: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"value": self.value, "failures": self.failures, "samples": self.samples,
                "cost": self.cost, "raced": self.raced}


def cost_of_rows(
    rows: Sequence[Mapping[str, Any]], weights: Mapping[str, float], duration: float
) -> float:
    """The weighted cost ``c`` of some sample rows (see the module docstring)."""
    total = 0.0
    for name, weight in weights.items():
        if weight == 0.0:
            continue
        values = [_metric(r, name, duration) for r in rows]
        total += weight * float(np.mean(values)) / METRICS[name]
    return total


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
    i = row.get("peak_current_A")
    return float(i) if i is not None else 1e3


@dataclass
class Objective:
    """Evaluates candidate ruleset texts on the plan's samples, with racing and a cache.

    Attributes
    ----------
    plan : SweepPlan
        The samples (its ``chunk_size`` is the racing stage); its ruleset text is replaced per
        candidate.
    weights : mapping of str to float
        Cost weights by :data:`METRICS` name.
    workers : int
        Threads running chunks.
    cache : dict of str to Evaluation
        By :func:`ruleset_key`.
    incumbent : (float, int) or None
        Value and failures of the best fully evaluated candidate so far (what racing compares
        with).
    simulated : int
        Samples this object simulated (cached candidates cost none).
    """

    plan: SweepPlan
    weights: Mapping[str, float]
    workers: int = 1
    cache: dict[str, Evaluation] = field(default_factory=dict)
    incumbent: tuple[float, int] | None = None
    simulated: int = 0

    @property
    def duration(self) -> float:
        """Simulated time of each sample [s]."""
        return float(self.plan.duration or self.plan.scenario.simulation.duration)

    def evaluate(self, texts: Sequence[str]) -> list[Evaluation]:
        """Evaluate a generation of candidate ruleset texts (cached ones are not rerun)."""
        keys = [ruleset_key(t) for t in texts]
        todo = list(dict.fromkeys(k for k in keys if k not in self.cache))
        by_key = dict(zip(keys, texts, strict=True))
        if todo:
            plans = {k: replace(self.plan, ruleset=by_key[k]).to_json() for k in todo}
            first = self._run([(k, plans[k], 0) for k in todo])
            limit = None if self.incumbent is None else self.incumbent[1]
            survivors = [k for k in todo if limit is None or _failures(first[k]) <= limit]
            rest = self._run(
                [(k, plans[k], c) for k in survivors for c in range(1, self.plan.chunks)]
            )
            for k in todo:
                rows = first[k] + rest.get(k, [])
                self.cache[k] = self._score(rows, raced=k not in survivors)
        for k in keys:
            ev = self.cache[k]
            if not ev.raced and (self.incumbent is None or ev.value < self.incumbent[0]):
                self.incumbent = (ev.value, ev.failures)
        return [self.cache[k] for k in keys]

    def _run(self, jobs: list[tuple[str, str, int]]) -> dict[str, list[dict[str, Any]]]:
        """Run (key, plan JSON, chunk) jobs; rows per key in chunk order."""
        out: dict[str, list[tuple[int, list[dict[str, Any]]]]] = {}
        if not jobs:
            return {}
        with ThreadPoolExecutor(max_workers=max(1, self.workers)) as pool:
            records = list(pool.map(lambda job: run_chunk(job[1], job[2]), jobs))
        for (key, _, chunk), record in zip(jobs, records, strict=True):
            out.setdefault(key, []).append((chunk, record["rows"]))
            self.simulated += len(record["rows"])
        return {k: [r for _, rows in sorted(v, key=lambda p: p[0]) for r in rows]
                for k, v in out.items()}

    def _score(self, rows: list[dict[str, Any]], raced: bool) -> Evaluation:
        n_total = self.plan.samples
        failures = _failures(rows)
        cost = cost_of_rows(rows, self.weights, self.duration)
        if raced:
            value = failures / len(rows) + 1.0 / n_total
        else:
            value = failures / n_total + (cost / (1.0 + cost)) / n_total
        return Evaluation(value, failures, len(rows), cost, raced)

    def values(self, texts: Sequence[str]) -> FloatArray:
        """:meth:`evaluate`'s values as an array (what the optimisers minimise)."""
        return np.array([e.value for e in self.evaluate(texts)])


def _failures(rows: Sequence[Mapping[str, Any]]) -> int:
    return sum(not bool(r.get("success")) for r in rows)

