"""Derivative-free minimisation of a batch objective, seeded and deterministic given the seed.

The optimisers: CMA-ES (the ``cmaes`` package) and scipy's differential evolution.

:func:`minimise` asks ``evaluate`` for a whole generation at once (an array of candidates), so the
caller can run the candidates in parallel. Both optimisers work in the unconstrained space of a
:class:`~fuzzyrled.fitting.params.Parameterisation`, where every point is a valid ruleset; the
differential evolution's box is the start ± ``3 sigma``.

Given the seed, the sequence of candidates depends only on the values ``evaluate`` returns: an
objective that caches its values on disk makes a run resumable (replaying the cached
generations costs nothing and leads to the same state), which is how ``fuzzyrled tune --resume``
works.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from fuzzyrled.types import FloatArray

__all__ = ["METHODS", "SearchTrace", "minimise"]

METHODS = ("cmaes", "de")
Method = Literal["cmaes", "de"]
BatchObjective = Callable[[FloatArray], FloatArray]


@dataclass
class SearchTrace:
    """The best point and every evaluation, in order.

    Attributes
    ----------
    best_z : ndarray, shape (n,)
    best_value : float
    values : list of float
        Every evaluation's value, in evaluation order.
    generation_of : list of int
        The generation of each evaluation.
    stopped : str
        ``"generations"``, ``"deadline"`` or ``"converged"``.
    """

    best_z: FloatArray
    best_value: float
    values: list[float] = field(default_factory=list)
    generation_of: list[int] = field(default_factory=list)
    stopped: str = "generations"

    def record(self, generation: int, zs: FloatArray, values: FloatArray) -> None:
        """Note one generation's evaluations."""
        for z, v in zip(zs, values, strict=True):
            self.values.append(float(v))
            self.generation_of.append(generation)
            if v < self.best_value:
                self.best_value, self.best_z = float(v), np.array(z, float)

    @property
    def generations(self) -> int:
        """Generations evaluated."""
        return self.generation_of[-1] + 1 if self.generation_of else 0


def minimise(
    evaluate: BatchObjective,
    start: FloatArray,
    *,
    method: Method = "cmaes",
    seed: int = 0,
    sigma: float = 0.5,
    population: int | None = None,
    generations: int = 50,
    deadline: float | None = None,
    on_generation: Callable[[SearchTrace], None] | None = None,
) -> SearchTrace:
    """Minimise ``evaluate`` from ``start``.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(zs)`` with ``zs`` of shape (P, n) returns the P values (lower is better).
    start : ndarray, shape (n,)
        The starting point (CMA-ES mean; one member of the differential evolution's first
        population).
    method : {"cmaes", "de"}
    seed : int
    sigma : float
        CMA-ES step size; the differential evolution's box half-width is ``3 sigma``.
    population : int, optional
        Candidates per generation (default: CMA-ES's ``4 + 3 ln n``; ``15`` for DE, at least 5).
    generations : int
        Most generations.
    deadline : float, optional
        ``time.perf_counter()`` after which no new generation starts.
    on_generation : callable, optional
        Called with the trace after each generation.

    Returns
    -------
    SearchTrace

    Examples
    --------
    >>> f = lambda zs: np.sum((zs - 1.0) ** 2, axis=1)
    >>> trace = minimise(f, np.zeros(2), seed=1, generations=60)
    >>> np.round(trace.best_z, 3).tolist()
    [1.0, 1.0]
    """
    start = np.asarray(start, float)
    trace = SearchTrace(start.copy(), np.inf)
    runs = {"cmaes": _cmaes, "de": _de}
    if method not in runs:
        raise ValueError(f"--method: expected one of {', '.join(METHODS)}, got {method!r}")
    runs[method](evaluate, start, seed, sigma, population, generations, deadline, on_generation,
                 trace)
    return trace


def _past(deadline: float | None) -> bool:
    return deadline is not None and time.perf_counter() >= deadline


def _cmaes(
    evaluate: BatchObjective, start: FloatArray, seed: int, sigma: float,
    population: int | None, generations: int, deadline: float | None,
    on_generation: Callable[[SearchTrace], None] | None, trace: SearchTrace,
) -> None:
    from cmaes import CMA

    opt = CMA(mean=start, sigma=sigma, seed=seed, population_size=population)
    for g in range(generations):
        if _past(deadline):
            trace.stopped = "deadline"
            return
        zs = np.array([opt.ask() for _ in range(opt.population_size)])
        if g == 0:
            zs[0] = start  # the start itself is always evaluated
        values = np.asarray(evaluate(zs), float)
        trace.record(g, zs, values)
        opt.tell(list(zip(zs, values, strict=True)))
        if on_generation is not None:
            on_generation(trace)
        if opt.should_stop():
            trace.stopped = "converged"
            return


class _Stop(Exception):
    """Raised inside the differential evolution's map to end it at the deadline."""


def _de(
    evaluate: BatchObjective, start: FloatArray, seed: int, sigma: float,
    population: int | None, generations: int, deadline: float | None,
    on_generation: Callable[[SearchTrace], None] | None, trace: SearchTrace,
) -> None:
    from scipy.optimize import differential_evolution

    size = max(population or 15, 5)
    n = len(start)
    rng = np.random.default_rng(seed)
    init = start + rng.uniform(-3 * sigma, 3 * sigma, (size, n))
    init[0] = start
    bounds = list(zip(start - 3 * sigma, start + 3 * sigma, strict=True))

    def mapper(func: Callable[[FloatArray], float], points: Iterable[FloatArray]) -> list[float]:
        del func  # the batch objective replaces it
        zs = np.array(list(points), float)
        if _past(deadline):
            raise _Stop
        values = np.asarray(evaluate(zs), float)
        trace.record(trace.generations, zs, values)
        if on_generation is not None:
            on_generation(trace)
        return [float(v) for v in values]

    try:
        differential_evolution(
            _unused, bounds, init=init, seed=seed, maxiter=generations - 1, polish=False,
            updating="deferred", workers=mapper, tol=0.0, atol=0.0,
        )
    except _Stop:
        trace.stopped = "deadline"


def _unused(z: FloatArray) -> float:  # pragma: no cover - never called: the map evaluates
    raise AssertionError("the batch objective evaluates")
