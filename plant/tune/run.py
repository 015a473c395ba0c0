"""``plant.tune.tune``: tune a planner ruleset's numbers against closed-loop Monte Carlo runs.

The free numbers are those of :func:`fuzzyrled.fitting.params.parameterise` (term breakpoints and
output levels of the chosen variables, ordered and covering whatever the optimiser proposes;
optionally mirrored, which keeps an antisymmetric table antisymmetric; frozen terms stay). Each
candidate is the original ruleset *text* with the changed numbers replaced in place
(:func:`fuzzyrled.io.patch.patch_numbers`), so what is evaluated is exactly the file written,
comments and layout included. The objective (:mod:`plant.tune.objective`) runs every candidate
on the same seeded samples with racing; the optimiser (:func:`fuzzyrled.fitting.search.minimise`:
CMA-ES or differential evolution) is seeded, so a run is deterministic given the seed and the
number of generations.

With an output folder every evaluation is appended to ``OUT/evaluations.jsonl`` after each
generation and ``OUT/state.json`` records the elapsed time; ``resume=True`` reads them back and
replays the run: the cached generations cost nothing and lead to the same optimiser state, so an
interrupted run resumed ends exactly as the uninterrupted one (for a budget in generations; a
budget in time ends where the clock says).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.errors import FuzzyError
from fuzzyrled.fitting.params import Parameterisation, parameterise
from fuzzyrled.fitting.search import SearchTrace, minimise
from fuzzyrled.io.patch import patch_numbers
from fuzzyrled.types import FloatArray
from plant.tune.objective import METRICS, Evaluation, Objective, ruleset_key

if TYPE_CHECKING:
    from fuzzyrled.model import Ruleset
    from plant.scenario import Scenario
    from plant.sweep.vary import Vary

__all__ = ["Progress", "TuneError", "TuneResult", "TuneSettings", "parse_budget", "tune"]

_FORMAT = "fuzzyrled-tune/1"


class TuneError(FuzzyError, ValueError):
    """A tuning request that cannot run (the message names the option and the value)."""


@dataclass(frozen=True)
class TuneSettings:
    """What to tune and how.

    Attributes
    ----------
    tune : tuple of str
        ``inputs.NAME.terms`` / ``outputs.NAME.terms`` items.
    freeze : tuple of str
        ``inputs.NAME.terms.TERM`` items.
    symmetric : bool
        Mirror symmetric variables (keeps an antisymmetric table antisymmetric).
    method : {"cmaes", "de"}
    seed : int
        Seeds the samples and the optimiser.
    samples : int
        Monte Carlo samples per candidate (N).
    race : int
        Samples of the first racing stage (the plan's chunk size).
    generations : int
        Most generations.
    budget_s : float or None
        Wall-time budget [s]; no generation starts after it.
    population : int or None
        Candidates per generation (default: the optimiser's).
    sigma : float
        Initial step in the encoded space (0.3 ≈ ±30 % of each gap).
    weights : dict of str to float
        Cost weights by :data:`plant.tune.objective.METRICS` name.
    workers : int
        Threads running the candidates' chunks.
    duration : float or None
        Simulated time per sample [s] (None: the scenario's).
    """

    tune: tuple[str, ...]
    freeze: tuple[str, ...] = ()
    symmetric: bool = True
    method: str = "cmaes"
    seed: int = 0
    samples: int = 32
    race: int = 8
    generations: int = 1000
    budget_s: float | None = 600.0
    population: int | None = None
    sigma: float = 0.3
    weights: dict[str, float] = field(default_factory=lambda: {"time": 1.0})
    workers: int = 1
    duration: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: what ``--resume`` compares (not the budgets, which a resume may extend)."""
        budgets = ("workers", "budget_s", "generations")
        return {k: (list(v) if isinstance(v, tuple) else v)
                for k, v in self.__dict__.items() if k not in budgets}


@dataclass(frozen=True)
class Progress:
    """What a progress callback receives after each generation."""

    generation: int
    evaluations: int
    best: Evaluation
    samples: int
    per_minute: float  # candidates per minute (this process's wall time)
    elapsed_s: float
    left_s: float | None


@dataclass(frozen=True)
class TuneResult:
    """The tuned ruleset and how it was found.

    Attributes
    ----------
    text : str
        The tuned ruleset file's text (the original with the changed numbers replaced).
    ruleset : Ruleset
        The same, validated.
    start, best : Evaluation
        The original's and the tuned ruleset's evaluation on the tuning samples.
    changed : dict of str to (float, float)
        Each changed number's field path (dotted) and its (old, new) value.
    trace : SearchTrace
        Every candidate's value in evaluation order, with its generation.
    elapsed_s : float
        Wall time, resumed parts included.
    settings : TuneSettings
    params : Parameterisation
    """

    text: str
    ruleset: Ruleset
    start: Evaluation
    best: Evaluation
    changed: dict[str, tuple[float, float]]
    trace: SearchTrace
    elapsed_s: float
    settings: TuneSettings
    params: Parameterisation


def parse_budget(text: str) -> float:
    """``"10m"``, ``"90s"``, ``"1.5h"`` or a number of seconds -> seconds.

    Examples
    --------
    >>> parse_budget("10m"), parse_budget("45"), parse_budget("1h")
    (600.0, 45.0, 3600.0)
    """
    units = {"s": 1.0, "m": 60.0, "h": 3600.0}
    raw = text.strip().lower()
    scale = units.get(raw[-1:], None) if raw else None
    number = raw[:-1] if scale is not None else raw
    try:
        value = float(number) * (scale or 1.0)
    except ValueError:
        raise TuneError(f"--budget: expected a time such as 90s, 10m or 1h, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise TuneError(f"--budget: expected a positive time, got {text!r}")
    return value


def tune(
    ruleset_file: str | os.PathLike[str],
    scenario: Scenario,
    settings: TuneSettings,
    *,
    vary: Sequence[Vary] = (),
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
) -> TuneResult:
    """Tune the numbers of the ruleset in ``ruleset_file`` on ``scenario``'s Monte Carlo samples.

    Parameters
    ----------
    ruleset_file : path-like
        The planner ruleset (YAML); its text is kept, only changed numbers are replaced.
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
        Called with a :class:`Progress` after each generation.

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

    path = Path(ruleset_file)
    original = path.read_text(encoding="utf-8")
    base = fuzzyrled.loads(original, filename=str(path))
    try:
        params = parameterise(
            base, settings.tune, freeze=settings.freeze, symmetric=settings.symmetric
        )
    except ValueError as exc:
        raise TuneError(str(exc)) from exc
    unknown = sorted(set(settings.weights) - set(METRICS))
    if unknown:
        raise TuneError(f"--weights: unknown metric {unknown[0]!r} (expected one of "
                        f"{', '.join(METRICS)})")
    if settings.method == "cmaes" and settings.population is not None and settings.population < 4:
        raise TuneError(f"--population: expected at least 4 for cmaes, got {settings.population}")
    if not (isinstance(settings.race, int) and 1 <= settings.race):
        raise TuneError(f"--race: expected a whole number >= 1, got {settings.race!r}")
    plan = SweepPlan.create(
        scenario, vary=vary, samples=settings.samples, seed=settings.seed,
        chunk_size=min(settings.race, settings.samples), duration=settings.duration,
    )
    plan.check()  # every sample builds (and a digital loop is stable) before anything runs
    plan = replace(plan, ruleset=original)
    objective = Objective(plan, settings.weights, workers=settings.workers)
    folder = Path(out) if out is not None else None
    elapsed_before = _prepare(folder, plan.fingerprint(), settings, objective, resume)
    texts = _CandidateTexts(original, params, str(path))
    started = time.perf_counter()
    budget = settings.budget_s
    deadline = None if budget is None else started + max(budget - elapsed_before, 0.0)
    written = set(objective.cache)

    def evaluate(zs: FloatArray) -> FloatArray:
        return objective.values([texts(z) for z in zs])

    def on_generation(trace: SearchTrace) -> None:
        elapsed = elapsed_before + time.perf_counter() - started
        if folder is not None:
            _save(folder, objective, written, elapsed, trace.generations)
        if progress is not None:
            best = objective.cache[ruleset_key(texts(trace.best_z))]
            wall = time.perf_counter() - started
            per_minute = 60.0 * len(trace.values) / wall if wall > 0 else 0.0
            left = None if budget is None else max(budget - elapsed, 0.0)
            progress(Progress(trace.generations, len(trace.values), best, plan.samples,
                              per_minute, elapsed, left))

    objective.evaluate([texts(params.start)])  # the incumbent racing starts from
    trace = minimise(
        evaluate, params.start, method=settings.method,  # type: ignore[arg-type]
        seed=settings.seed, sigma=settings.sigma, population=settings.population,
        generations=settings.generations, deadline=deadline, on_generation=on_generation,
    )
    best_text = texts(trace.best_z)
    start_eval = objective.cache[ruleset_key(texts(params.start))]
    return TuneResult(
        best_text, fuzzyrled.loads(best_text, filename=str(path)), start_eval,
        objective.cache[ruleset_key(best_text)], _changes(params, trace.best_z), trace,
        elapsed_before + time.perf_counter() - started, settings, params,
    )


class _CandidateTexts:
    """z -> the original text with the numbers that changed replaced (memoised)."""

    def __init__(self, original: str, params: Parameterisation, filename: str) -> None:
        self.original, self.params, self.filename = original, params, filename
        self.base = params.values(params.start)
        self.memo: dict[bytes, str] = {}

    def __call__(self, z: FloatArray) -> str:
        key = np.asarray(z, float).tobytes()
        if key not in self.memo:
            new = self.params.values(z)
            changed = {p: v for p, v in new.items() if v != self.base[p]}
            self.memo[key] = patch_numbers(self.original, changed, filename=self.filename)
        return self.memo[key]


def _changes(params: Parameterisation, z: FloatArray) -> dict[str, tuple[float, float]]:
    base, new = params.values(params.start), params.values(z)
    return {".".join(map(str, p)): (base[p], v) for p, v in new.items() if v != base[p]}


def _prepare(
    folder: Path | None, fingerprint: str, settings: TuneSettings, objective: Objective,
    resume: bool,
) -> float:
    """Check or create the output folder; with ``resume`` load its cache. Returns elapsed s."""
    if folder is None:
        if resume:
            raise TuneError("--resume needs --out (the folder of the run to continue)")
        return 0.0
    state_file = folder / "state.json"
    header = {"format": _FORMAT, "plan": fingerprint, "settings": settings.to_dict()}
    if state_file.exists():
        state = json.loads(state_file.read_text(encoding="utf-8"))
        if not resume:
            raise TuneError(f"{folder}: holds a tuning run already (use --resume, or another "
                            "--out)")
        if {k: state.get(k) for k in header} != json.loads(json.dumps(header)):
            raise TuneError(f"{folder}: --resume: the run there has other settings or samples")
        for line in (folder / "evaluations.jsonl").read_text(encoding="utf-8").splitlines():
            record = json.loads(line)
            objective.cache[record["key"]] = Evaluation(**record["evaluation"])
        return float(state["elapsed_s"])
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "evaluations.jsonl").write_text("", encoding="utf-8")
    state_file.write_text(json.dumps(header | {"elapsed_s": 0.0, "generations": 0}) + "\n",
                          encoding="utf-8")
    return 0.0


def _save(
    folder: Path, objective: Objective, written: set[str], elapsed: float, generations: int
) -> None:
    """Append the new evaluations, then record the elapsed time (after each generation)."""
    new = [k for k in objective.cache if k not in written]
    with (folder / "evaluations.jsonl").open("a", encoding="utf-8") as f:
        for k in new:
            f.write(json.dumps({"key": k, "evaluation": objective.cache[k].to_dict()}) + "\n")
    written.update(new)
    state_file = folder / "state.json"
    state = json.loads(state_file.read_text(encoding="utf-8"))
    state |= {"elapsed_s": elapsed, "generations": generations}
    tmp = state_file.with_suffix(".tmp")
    tmp.write_text(json.dumps(state) + "\n", encoding="utf-8")
    tmp.replace(state_file)

