"""Racing over a sample axis: success first, then cost, on the same samples for every candidate.

A tuning cost (:data:`Cost`) scores candidate rulesets on samples ``0 .. N - 1`` of a sample
axis the user defines (Monte Carlo draws, data rows, scenarios): ``cost(candidates, indices)``
returns :class:`Scores`, a cost per candidate and sample and, optionally, which samples failed.
Every candidate is asked for the same indices (common random numbers: the cost must depend on
nothing but the candidate and the index), so candidates are compared on equal terms.

Value of a candidate (lower is better)::

    V = failures / N + (1 / N) · c / (1 + c),   c = mean over samples of the sample costs

so one more failure always outweighs any cost (the cost term is below ``1 / N``); a cost without
failures is minimised as ``c`` itself (``V`` is increasing in ``c``).

Racing: the first ``race`` samples run for every candidate; one whose failures there already
exceed the incumbent's over all N samples cannot have a better success rate, so it is rejected
with the value ``f₁ / n₁ + 1 / N`` (worse than any fully evaluated candidate with that failure
rate) and its other samples never run. Every evaluated candidate is cached by its ruleset text.

Examples
--------
>>> import numpy as np
>>> def cost(candidates, indices):  # a sample fails where its index is below the text's length
...     return Scores(np.ones((len(candidates), len(indices))),
...                   np.array([[i < len(c.text) for i in indices] for c in candidates]))
>>> racing = Racing(cost, samples=4, race=2)
>>> [(e.failures, e.samples, e.raced) for e in racing.evaluate([Candidate("x")])]
[(1, 4, False)]
>>> [(e.failures, e.samples, e.raced) for e in racing.evaluate([Candidate("xxx")])]
[(2, 2, True)]
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from fuzzyrled.types import BoolArray, FloatArray, IntArray

if TYPE_CHECKING:
    from fuzzyrled.model import Ruleset

__all__ = ["Candidate", "Cost", "Evaluation", "Racing", "Scores", "ruleset_key"]


def ruleset_key(text: str) -> str:
    """Cache key of a candidate: SHA-256 of its ruleset text."""
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class Candidate:
    """One candidate ruleset, as the text of its YAML file.

    Attributes
    ----------
    text : str
        The ruleset's YAML (the original file with the tuned numbers replaced in place).
    filename : str or None
        Named in error messages.
    """

    text: str
    filename: str | None = None

    @cached_property
    def ruleset(self) -> Ruleset:
        """The validated ruleset (parsed on first use)."""
        from fuzzyrled.io.yaml import loads

        return loads(self.text, filename=self.filename)

    @cached_property
    def key(self) -> str:
        """:func:`ruleset_key` of the text."""
        return ruleset_key(self.text)


class Scores(NamedTuple):
    """What a cost returns for some candidates on some samples.

    Attributes
    ----------
    cost : ndarray, shape (P, n)
        Cost of each candidate on each sample (finite, >= 0, lower is better).
    failed : ndarray of bool, shape (P, n), or None
        Which samples failed (None: none did).
    """

    cost: FloatArray
    failed: BoolArray | None = None


Cost = Callable[[Sequence[Candidate], IntArray], Scores]
"""``cost(candidates, indices) -> Scores``: the candidates scored on the samples ``indices``."""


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
        The mean sample cost ``c`` over the samples run.
    raced : bool
        Rejected after the first ``race`` samples.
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


@dataclass
class Racing:
    """Evaluates candidates on samples ``0 .. samples - 1`` with racing and a cache.

    Attributes
    ----------
    cost : Cost
    samples : int
        N, the samples of a full evaluation.
    race : int
        Samples of the first stage (all of them when ``race >= samples``).
    cache : dict of str to Evaluation
        By :func:`ruleset_key`.
    incumbent : (float, int) or None
        Value and failures of the best fully evaluated candidate so far (what racing compares
        with).
    scored : int
        Candidate-samples the cost was asked for (cached candidates cost none).
    """

    cost: Cost
    samples: int
    race: int
    cache: dict[str, Evaluation] = field(default_factory=dict)
    incumbent: tuple[float, int] | None = None
    scored: int = 0

    def evaluate(self, candidates: Sequence[Candidate]) -> list[Evaluation]:
        """Evaluate a generation (cached candidates are not scored again)."""
        todo = list({c.key: c for c in candidates if c.key not in self.cache}.values())
        if todo:
            split = min(self.race, self.samples)
            first = self._score(todo, np.arange(split))
            limit = None if self.incumbent is None else self.incumbent[1]
            survivors = [c for c in todo if limit is None or int(first[c.key][1].sum()) <= limit]
            rest = self._score(survivors, np.arange(split, self.samples))
            for c in todo:
                cost, failed = first[c.key]
                if c.key in rest:
                    cost = np.concatenate([cost, rest[c.key][0]])
                    failed = np.concatenate([failed, rest[c.key][1]])
                self.cache[c.key] = self._value(cost, failed, raced=len(cost) < self.samples)
        for c in candidates:
            ev = self.cache[c.key]
            if not ev.raced and (self.incumbent is None or ev.value < self.incumbent[0]):
                self.incumbent = (ev.value, ev.failures)
        return [self.cache[c.key] for c in candidates]

    def values(self, candidates: Sequence[Candidate]) -> FloatArray:
        """:meth:`evaluate`'s values as an array (what the optimisers minimise)."""
        return np.array([e.value for e in self.evaluate(candidates)])

    def _score(
        self, candidates: list[Candidate], indices: IntArray
    ) -> dict[str, tuple[FloatArray, BoolArray]]:
        """Cost and failures by candidate key; checks the cost's shapes and values."""
        if not candidates or not len(indices):
            return {}
        scores = self.cost(candidates, indices)
        shape = (len(candidates), len(indices))
        cost = np.asarray(scores.cost, dtype=float)
        failed = (np.zeros(shape, bool) if scores.failed is None
                  else np.asarray(scores.failed, dtype=bool))
        if cost.shape != shape or failed.shape != shape:
            raise ValueError(f"tuning cost: expected scores of shape {shape} (candidates, "
                             f"samples), got {cost.shape} and {failed.shape}")
        bad = np.argwhere(~(np.isfinite(cost) & (cost >= 0)))
        if len(bad):
            at = bad[0]
            raise ValueError(f"tuning cost: expected finite costs >= 0, got {cost[tuple(at)]} "
                             f"for sample {int(indices[at[1]])}")
        self.scored += cost.size
        return {c.key: (cost[j], failed[j]) for j, c in enumerate(candidates)}

    def _value(self, cost: FloatArray, failed: BoolArray, raced: bool) -> Evaluation:
        n_total, failures = self.samples, int(failed.sum())
        c = float(np.mean(cost))
        if raced:
            value = failures / len(cost) + 1.0 / n_total
        else:
            value = failures / n_total + (c / (1.0 + c)) / n_total
        return Evaluation(value, failures, len(cost), c, raced)
