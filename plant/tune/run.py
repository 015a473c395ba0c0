"""``plant.tune.tune``: tune a planner ruleset's numbers against closed-loop Monte Carlo runs.

The generic tuner (:func:`fuzzyrled.fitting.tuner.tune`: parameterisation, CMA-ES or
differential evolution, racing over the sample axis, the resume log) runs on the closed-loop
cost of :class:`plant.tune.objective.Objective`: the samples are those of one seeded
:class:`~plant.sweep.SweepPlan` (common random numbers), run in chunks of ``race`` samples on
threads of this process or on a Dask cluster (``scheduler``). The plan's fingerprint is the
cost's identity, so ``--resume`` refuses a folder whose samples differ.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar, TypeVar

import fuzzyrled.fitting.tuner as generic
from fuzzyrled.errors import Issue, expected_one_of
from fuzzyrled.fitting.tuner import Progress, TuneError, TuneResult
from plant.tune.objective import METRICS, Objective

if TYPE_CHECKING:
    from distributed import Client

    from fuzzyrled.model import Ruleset
    from plant.scenario import Scenario
    from plant.sweep.vary import Vary

__all__ = ["TuneSettings", "tune"]

_S = TypeVar("_S", bound="TuneSettings")


@dataclass(frozen=True)
class TuneSettings(generic.TuneSettings):
    """What to tune and how: :class:`fuzzyrled.fitting.tuner.TuneSettings` and the closed loop's.

    ``seed`` seeds the Monte Carlo samples too; ``race`` is the plan's chunk size.

    Attributes
    ----------
    weights : dict of str to float or None
        Cost weights by :data:`plant.tune.objective.METRICS` name (None: the ruleset's
        ``tuning.weights``, else ``{"time": 1}``).
    workers : int
        Threads running the candidates' chunks (or LocalCluster processes with ``scheduler``).
    scheduler : str or None
        None (threads of this process), ``"local"`` (a Dask LocalCluster) or the address of a
        Dask scheduler (``tcp://HOST:PORT``).
    duration : float or None
        Simulated time per sample [s] (None: the scenario's).
    """

    RUNTIME: ClassVar[tuple[str, ...]] = ("budget_s", "generations", "workers", "scheduler")

    weights: dict[str, float] | None = None
    workers: int = 1
    scheduler: str | None = None
    duration: float | None = None

    def resolved(self: _S, ruleset: Ruleset) -> _S:
        """Every ``None`` filled from ``ruleset.tuning`` or the defaults."""
        block = ruleset.tuning
        weights = self.weights
        if weights is None:
            weights = dict(block.weights) if block is not None and block.weights else {"time": 1.0}
        return replace(super().resolved(ruleset), weights=weights)


def tune(
    ruleset_file: str | os.PathLike[str],
    scenario: Scenario,
    settings: TuneSettings,
    *,
    vary: Sequence[Vary] = (),
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
) -> TuneResult[TuneSettings]:
    """Tune the numbers of the ruleset in ``ruleset_file`` on ``scenario``'s Monte Carlo samples.

    Parameters
    ----------
    ruleset_file : path-like
        The planner ruleset (YAML); its text is kept, only changed numbers are replaced. Its
        ``tuning:`` block fills the settings left ``None``.
    scenario : Scenario
        The base scenario (its planner settings, its obstacles; the ruleset is replaced).
    settings : TuneSettings
    vary : sequence of Vary
        What the samples vary (:func:`plant.sweep.vary.parse_vary`).
    out : path-like, optional
        Folder for ``evaluations.jsonl`` and ``state.json`` (what ``resume`` reads).
    resume : bool
        Continue the run in ``out`` (refused when its settings differ).
    progress : callable, optional
        Called with a :class:`~fuzzyrled.fitting.tuner.Progress` after each generation.

    Returns
    -------
    TuneResult

    Raises
    ------
    TuneError
        Bad settings, nothing to tune, or ``out`` holding another run.
    """
    import fuzzyrled
    from plant.sweep.plan import SweepPlan
    from plant.sweep.schedulers import check_scheduler

    path = Path(ruleset_file)
    original = path.read_text(encoding="utf-8")
    resolved = settings.resolved(fuzzyrled.loads(original, filename=str(path)))
    weights = resolved.weights or {}
    _check_weights(weights, None if settings.weights is not None else (original, str(path)))
    if not (isinstance(settings.race, int) and 1 <= settings.race):
        raise TuneError(f"--race: expected a whole number >= 1, got {settings.race!r}")
    check_scheduler(settings.scheduler)
    plan = SweepPlan.create(
        scenario, vary=vary, samples=settings.samples, seed=settings.seed,
        chunk_size=min(settings.race, settings.samples), duration=settings.duration,
    )
    plan.check()  # every sample builds (and a digital loop is stable) before anything runs
    plan = replace(plan, ruleset=original)
    with _client(settings.scheduler, settings.workers) as client:
        objective = Objective(plan, weights, workers=settings.workers, client=client)
        return generic.tune(
            path, objective, resolved, identity={"plan": plan.fingerprint()}, out=out,
            resume=resume, progress=progress,
        )


def _check_weights(weights: Mapping[str, float], block: tuple[str, str] | None) -> None:
    """Refuse an unknown metric (one of ``tuning.weights``, from ``block``, named at its line).

    ``block``: the ruleset's text and file name when the weights came from its ``tuning:`` block.
    """
    unknown = sorted(set(weights) - set(METRICS))
    if not unknown:
        return
    message = expected_one_of("metric", unknown[0], list(METRICS))
    if block is None:
        raise TuneError(f"--weights: {message}")
    from fuzzyrled.io.yamlreader import read_yaml

    path = ("tuning", "weights", unknown[0])
    mark = read_yaml(block[0], block[1]).locate(path, key=True)
    issue = Issue(message, path, value=unknown[0])
    raise TuneError(str(issue.located(block[1], *(mark or (None, None)))))


@contextmanager
def _client(scheduler: str | None, workers: int) -> Iterator[Client | None]:
    """The Dask client for ``scheduler`` for the whole run (None: threads of this process)."""
    if scheduler is None:
        yield None
        return
    from plant.sweep.schedulers import dask_client

    with dask_client(scheduler, workers) as client:
        yield client
