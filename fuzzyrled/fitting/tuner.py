"""``fuzzyrled.tune``: tune a ruleset's numbers against a user's cost over a sample axis.

The free numbers are those of :func:`fuzzyrled.fitting.params.parameterise` (term breakpoints,
widths and output levels of the chosen variables, ordered and covering whatever the optimiser
proposes; optionally mirrored, which keeps an antisymmetric table antisymmetric; frozen terms
stay; rule weights). Each candidate is the original ruleset *text* with the changed numbers
replaced in place (:func:`fuzzyrled.io.patch.patch_numbers`), so what the cost scores is exactly
the file written, comments and layout included. The cost (:data:`~fuzzyrled.fitting.racing.Cost`)
scores candidates on a sample axis with racing (:class:`~fuzzyrled.fitting.racing.Racing`); the
optimiser (:func:`fuzzyrled.fitting.search.minimise`: CMA-ES or differential evolution) is
seeded, so a run is deterministic given the seed and the number of generations.

What to tune comes from :class:`TuneSettings`; each of its ``None`` fields is taken from the
ruleset's ``tuning:`` block (:class:`fuzzyrled.model.Tuning`), else from the block's defaults.

With an output folder every evaluation is appended to ``OUT/evaluations.jsonl`` after each
generation and ``OUT/state.json`` records the elapsed time; ``resume=True`` reads them back and
replays the run: the cached generations cost nothing and lead to the same optimiser state, so an
interrupted run resumed ends exactly as the uninterrupted one (for a budget in generations; a
budget in time ends where the clock says). ``plant.tune`` builds the closed-loop cost on this.

Examples
--------
>>> import numpy as np, fuzzyrled
>>> rs = fuzzyrled.load("rled_avoidance")
>>> def cost(candidates, indices):  # pull output level LS towards 0.6 (one sample)
...     return Scores(np.array([[abs(c.ruleset.outputs["F"].terms["LS"].value - 0.6)]
...                             for c in candidates]))
>>> result = tune(rs, cost, TuneSettings(tune=("outputs.F.terms",), samples=1, race=1,
...                                      generations=40, budget_s=None, seed=1))
>>> round(result.ruleset.outputs["F"].terms["LS"].value, 2)
0.6
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, ClassVar, Generic, TypeVar

import numpy as np

from fuzzyrled.errors import FuzzyError
from fuzzyrled.fitting.params import Parameterisation, parameterise
from fuzzyrled.fitting.racing import Candidate, Cost, Evaluation, Racing, Scores
from fuzzyrled.fitting.search import METHODS, SearchTrace, minimise
from fuzzyrled.io.patch import patch_numbers
from fuzzyrled.model import Ruleset, Tuning
from fuzzyrled.types import FloatArray

__all__ = [
    "Candidate", "Cost", "Evaluation", "Progress", "Scores", "TuneError", "TuneResult",
    "TuneSettings", "parse_budget", "tune",
]

_FORMAT = "fuzzyrled-tune/2"


S = TypeVar("S", bound="TuneSettings")


class TuneError(FuzzyError, ValueError):
    """A tuning request that cannot run (the message names the option and the value)."""


@dataclass(frozen=True)
class TuneSettings:
    """What to tune and how (``None``: from the ruleset's ``tuning:`` block, else its default).

    Attributes
    ----------
    tune : tuple of str or None
        ``inputs.NAME.terms`` / ``outputs.NAME.terms`` / ``rules.weights`` items (default: every
        variable's terms).
    freeze : tuple of str or None
        ``inputs.NAME.terms.TERM`` items (default none).
    symmetric : bool or None
        Mirror symmetric variables (keeps an antisymmetric table antisymmetric; default True).
    method : {"cmaes", "de"} or None
        The optimiser (default ``cmaes``).
    seed : int
        Seeds the optimiser (and, in ``plant.tune``, the samples).
    samples : int
        Samples per candidate (N).
    race : int
        Samples of the first racing stage.
    generations : int
        Most generations.
    budget_s : float or None
        Wall-time budget [s]; no generation starts after it.
    population : int or None
        Candidates per generation (default: the optimiser's).
    sigma : float
        Initial step in the encoded space (0.3 ≈ ±30 % of each gap).
    """

    RUNTIME: ClassVar[tuple[str, ...]] = ("budget_s", "generations")
    """Fields a resume may change (they do not change the run's sequence of candidates)."""

    tune: tuple[str, ...] | None = None
    freeze: tuple[str, ...] | None = None
    symmetric: bool | None = None
    method: str | None = None
    seed: int = 0
    samples: int = 32
    race: int = 8
    generations: int = 1000
    budget_s: float | None = 600.0
    population: int | None = None
    sigma: float = 0.3

    def resolved(self: S, ruleset: Ruleset) -> S:
        """These settings with every ``None`` filled from ``ruleset.tuning`` or the defaults."""
        block = ruleset.tuning or Tuning()
        every = tuple(f"{g}.{n}.terms" for g in ("inputs", "outputs") for n in getattr(ruleset, g))
        return replace(
            self,
            tune=self.tune if self.tune is not None else (block.tune or every),
            freeze=self.freeze if self.freeze is not None else block.freeze,
            symmetric=self.symmetric if self.symmetric is not None else block.symmetric,
            method=self.method if self.method is not None else block.method,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: what ``--resume`` compares (not :attr:`RUNTIME`)."""
        return {f.name: (list(v) if isinstance(v, tuple) else v)
                for f in fields(self) if f.name not in self.RUNTIME
                for v in [getattr(self, f.name)]}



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
class TuneResult(Generic[S]):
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
        Resolved (no ``None`` left of what to tune).
    params : Parameterisation
    """

    text: str
    ruleset: Ruleset
    start: Evaluation
    best: Evaluation
    changed: dict[str, tuple[float, float]]
    trace: SearchTrace
    elapsed_s: float
    settings: S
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
    ruleset: Ruleset | str | os.PathLike[str],
    cost: Cost,
    settings: S,
    *,
    identity: Mapping[str, Any] | None = None,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
) -> TuneResult[S]:
    """Tune the numbers of ``ruleset`` to minimise ``cost`` over ``settings.samples`` samples.

    Parameters
    ----------
    ruleset : Ruleset or path-like
        A ruleset, or the path of its YAML file (whose text is kept: only changed numbers are
        replaced, comments and layout stay).
    cost : callable
        ``cost(candidates, indices) -> Scores`` (:data:`~fuzzyrled.fitting.racing.Cost`): each
        candidate's cost (and failures) on the samples ``indices`` (an int array within
        ``0 .. samples - 1``), the same for every candidate; deterministic.
    settings : TuneSettings
    identity : mapping, optional
        JSON-ready description of the cost and its samples; ``resume`` refuses a folder whose
        run had another.
    out : path-like, optional
        Folder for ``evaluations.jsonl`` and ``state.json`` (what ``resume`` reads).
    resume : bool
        Continue the run in ``out`` (refused when its settings or identity differ).
    progress : callable, optional
        Called with a :class:`Progress` after each generation.

    Returns
    -------
    TuneResult
        ``settings`` resolved against the ruleset's ``tuning:`` block.

    Raises
    ------
    TuneError
        Bad settings, nothing to tune, or ``out`` holding another run.
    """
    original, filename, base = _source(ruleset)
    settings = settings.resolved(base)
    params = _check(base, settings)
    racing = Racing(cost, settings.samples, min(settings.race, settings.samples))
    folder = Path(out) if out is not None else None
    header = {"format": _FORMAT, "cost": dict(identity or {}), "settings": settings.to_dict()}
    elapsed_before = _prepare(folder, header, racing, resume)
    texts = _CandidateTexts(original, params, filename)
    started = time.perf_counter()
    budget = settings.budget_s
    deadline = None if budget is None else started + max(budget - elapsed_before, 0.0)
    written = set(racing.cache)

    def evaluate(zs: FloatArray) -> FloatArray:
        return racing.values([texts(z) for z in zs])

    def on_generation(trace: SearchTrace) -> None:
        elapsed = elapsed_before + time.perf_counter() - started
        if folder is not None:
            _save(folder, racing, written, elapsed, trace.generations)
        if progress is not None:
            best = racing.cache[texts(trace.best_z).key]
            wall = time.perf_counter() - started
            per_minute = 60.0 * len(trace.values) / wall if wall > 0 else 0.0
            left = None if budget is None else max(budget - elapsed, 0.0)
            progress(Progress(trace.generations, len(trace.values), best, settings.samples,
                              per_minute, elapsed, left))

    racing.evaluate([texts(params.start)])  # the incumbent racing starts from
    trace = minimise(
        evaluate, params.start, method=settings.method,  # type: ignore[arg-type]
        seed=settings.seed, sigma=settings.sigma, population=settings.population,
        generations=settings.generations, deadline=deadline, on_generation=on_generation,
    )
    best = texts(trace.best_z)
    return TuneResult(
        best.text, best.ruleset, racing.cache[texts(params.start).key], racing.cache[best.key],
        _changes(params, trace.best_z), trace, elapsed_before + time.perf_counter() - started,
        settings, params,
    )


def _source(ruleset: Ruleset | str | os.PathLike[str]) -> tuple[str, str | None, Ruleset]:
    """The original text, its file name and the ruleset."""
    from fuzzyrled.io.yaml import dumps, loads

    if isinstance(ruleset, Ruleset):
        return dumps(ruleset), None, ruleset
    path = Path(ruleset)
    text = path.read_text(encoding="utf-8")
    return text, str(path), loads(text, filename=str(path))


def _check(base: Ruleset, settings: TuneSettings) -> Parameterisation:
    """The parameterisation of resolved settings; a TuneError names a bad option."""
    if settings.method not in METHODS:
        raise TuneError(f"--method: expected one of {', '.join(METHODS)}, got {settings.method!r}")
    if settings.method == "cmaes" and settings.population is not None and settings.population < 4:
        raise TuneError(f"--population: expected at least 4 for cmaes, got {settings.population}")
    for name in ("race", "samples"):
        value = getattr(settings, name)
        if not (isinstance(value, int) and value >= 1):
            raise TuneError(f"--{name}: expected a whole number >= 1, got {value!r}")
    try:
        return parameterise(base, settings.tune or (), freeze=settings.freeze or (),
                            symmetric=bool(settings.symmetric))
    except ValueError as exc:
        raise TuneError(str(exc)) from exc


class _CandidateTexts:
    """z -> the candidate: the original text with the numbers that changed replaced (memoised)."""

    def __init__(self, original: str, params: Parameterisation, filename: str | None) -> None:
        self.original, self.params, self.filename = original, params, filename
        self.base = params.values(params.start)
        self.memo: dict[bytes, Candidate] = {}

    def __call__(self, z: FloatArray) -> Candidate:
        key = np.asarray(z, float).tobytes()
        if key not in self.memo:
            new = self.params.values(z)
            changed = {p: v for p, v in new.items() if v != self.base[p]}
            text = patch_numbers(self.original, changed, filename=self.filename)
            self.memo[key] = Candidate(text, self.filename)
        return self.memo[key]


def _changes(params: Parameterisation, z: FloatArray) -> dict[str, tuple[float, float]]:
    base, new = params.values(params.start), params.values(z)
    return {".".join(map(str, p)): (base[p], v) for p, v in new.items() if v != base[p]}


def _prepare(
    folder: Path | None, header: dict[str, Any], racing: Racing, resume: bool
) -> float:
    """Check or create the output folder; with ``resume`` load its cache. Returns elapsed s."""
    if folder is None:
        if resume:
            raise TuneError("--resume needs --out (the folder of the run to continue)")
        return 0.0
    state_file = folder / "state.json"
    if state_file.exists():
        state = json.loads(state_file.read_text(encoding="utf-8"))
        if not resume:
            raise TuneError(f"{folder}: holds a tuning run already (use --resume, or another "
                            "--out)")
        if {k: state.get(k) for k in header} != json.loads(json.dumps(header)):
            raise TuneError(f"{folder}: --resume: the run there has other settings or samples")
        for line in (folder / "evaluations.jsonl").read_text(encoding="utf-8").splitlines():
            record = json.loads(line)
            racing.cache[record["key"]] = Evaluation(**record["evaluation"])
        return float(state["elapsed_s"])
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "evaluations.jsonl").write_text("", encoding="utf-8")
    state_file.write_text(json.dumps(header | {"elapsed_s": 0.0, "generations": 0}) + "\n",
                          encoding="utf-8")
    return 0.0


def _save(
    folder: Path, racing: Racing, written: set[str], elapsed: float, generations: int
) -> None:
    """Append the new evaluations, then record the elapsed time (after each generation)."""
    new = [k for k in racing.cache if k not in written]
    with (folder / "evaluations.jsonl").open("a", encoding="utf-8") as f:
        for k in new:
            f.write(json.dumps({"key": k, "evaluation": racing.cache[k].to_dict()}) + "\n")
    written.update(new)
    state_file = folder / "state.json"
    state = json.loads(state_file.read_text(encoding="utf-8"))
    state |= {"elapsed_s": elapsed, "generations": generations}
    tmp = state_file.with_suffix(".tmp")
    tmp.write_text(json.dumps(state) + "\n", encoding="utf-8")
    tmp.replace(state_file)
