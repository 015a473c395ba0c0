"""Monte Carlo sweeps: perturbed copies of a scenario, run in chunks, summarised with intervals.

A sweep draws ``N`` scenarios around a base one, simulates them and reports how often the arm
reaches its goal without collision. Four steps, each a function of plain data:

1. **What varies** -- :func:`parse_vary` reads ``--vary`` items ``NAME=SPEC`` (comma-separated)
   and checks them against the base scenario. ``NAME`` is one of :data:`PARAMETERS`:

   ================================ ============================== ====== ===================
   name                             field                          unit   per
   ================================ ============================== ====== ===================
   ``payload``                      ``arm.payload`` (true)         kg     --
   ``mass``                         ``arm.masses`` (true)          kg     link
   ``R``                            ``motors.resistance`` (true)   ohm    joint
   ``L``                            ``motors.inductance`` (true)   H      joint
   ``start.q``                      ``start.q_deg``                deg    joint
   ``obstacle.position``            ``obstacles[k].center``        m      x, y
   ``obstacle.velocity``            ``obstacles[k].velocity``      m/s    x, y
   ================================ ============================== ====== ===================

   ``obstacle.*`` applies to every obstacle, ``obstacle[k].*`` to obstacle ``k`` (file
   order); a segment's position is its ``start`` (its ``end`` moves with it). ``SPEC`` is
   ``LOW:HIGH`` (uniform on that interval), ``±X`` or ``+-X`` (uniform within ``X`` of the base
   value, in the field's unit), ``±X%`` (within ``X`` per cent of it) or a number (that value
   in every sample). Every component (link, joint, coordinate) is drawn independently. A range
   that leaves the field's domain (a mass at or below 0, a negative payload) is refused before
   anything runs. Only the *true* plant varies: the controller's nominal model is frozen at the
   base scenario's (``nominal.masses``, ``nominal.resistance``, ``nominal.inductance`` are
   written into every sample), which is what structured uncertainty means.

2. **Samples** -- :class:`SweepPlan` holds the base scenario, the controller, the ruleset (its
   YAML text, so that remote workers need no files), the perturbations, ``N``, the seed and
   the chunk size. Each perturbation draws from its own stream,
   ``numpy.random.default_rng([seed, crc32(name)])``, all ``N`` rows at once: sample ``i`` is
   the same whatever the chunking, the scheduler, ``N`` (a longer sweep extends a shorter one)
   and the other perturbations, and the same seed gives every controller the same samples
   (common random numbers). :meth:`SweepPlan.sample_scenario` returns sample ``i`` as an
   ordinary :class:`~plant.scenario.Scenario` (``fuzzyrled simulate`` can rerun it).

3. **Runs** -- samples ``[c·size, (c+1)·size)`` form chunk ``c`` (:func:`run_chunk`, the unit
   of work for processes and Dask workers). Inside a chunk of a plan that does not run
   compiled (see below), the samples that share their obstacles run as one batch
   (:func:`plant.simulate.simulate_members`: one stiff solver, the plant, controller and
   planner vectorised over the members); samples whose obstacles differ
   run one by one, since the sensor is evaluated per obstacle set. Measured on a loaded 2-core
   machine: 6 members of a near-goal case, 1 s each, run as one batch in 6.3 s against 14.0 s
   one by one when they share their obstacles (19.1 s against 15.9 s when each has its own);
   8 samples of ``tests/data/sweep_smoke.yaml`` (4 s, ``payload, mass, R, L`` varied) in
   16.0 s as one chunk of 8 against 28.4 s in chunks of 1, the same statuses. A batch member that
   diverges is rerun alone (the shared solver fails for all when one member blows up); a
   sample whose run raises is reported with status ``"error"``. Neither stops the sweep.
   When a single run of the plan's configuration is compiled (:mod:`plant.compiled`: the
   paper's controller, continuous mode, RADAU5 -- the built-in scenarios), every sample runs
   alone, compiled: ~0.13 s for the paper's 16.8 s against ~1.5 s per member in a numpy batch
   of 8 (16 samples of ``sweep_smoke.yaml``, ``payload, mass, R, L`` varied, one worker: 4.0 s
   against 34.0 s as batches, the same summary). A sample's numbers are then those of
   ``fuzzyrled simulate`` on its scenario, bit for bit. Otherwise, with the default
   ``simulation.batch_method: RODAS4`` every member steps on its own (see
   :mod:`plant.integrate`), so a sample's numbers are the ones it has alone with RODAS4 (to
   round-off: a batch of different plants evaluates their dynamics in another arrangement),
   whatever its chunk mates and the chunk size; with ``batch_method: method`` the members share
   one scipy solver and its error control, and then depend on their chunk mates at the
   tolerance level (``rtol``). Either way the results are identical whichever process or
   scheduler runs the chunks (given the same numpy, scipy and numba builds).
   :func:`run_sweep` runs the chunks in this process, in a pool of processes
   (``workers``), on a Dask ``LocalCluster`` (``scheduler="local"``) or on an existing Dask
   cluster (``scheduler="tcp://HOST:PORT"``); with an output folder every finished chunk is
   written to ``OUT/chunks/chunk_XXXX.json`` at once, and ``resume=True`` skips the chunks
   already there.

4. **Report** -- :mod:`plant.sweep_report`: success and collision rates with Wilson
   intervals, distributions of clearance, time to goal and final error with intervals for
   their medians, ``samples.csv`` / ``samples.json`` / ``summary.json`` and figures.

Examples
--------
>>> from plant.scenario import Scenario
>>> base = Scenario(name="demo", arm={"payload": 0.5})
>>> vary = parse_vary("payload=0:2,mass=±20%", base)
>>> plan = SweepPlan.create(base, vary=vary, samples=4, seed=1)
>>> plan.values().shape, plan.columns()
((4, 3), ['payload', 'mass[0]', 'mass[1]'])
>>> plan.sample_scenario(0).nominal.masses == base.build_nominal().arm.masses
True
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import re
import time
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from fuzzyrled._types import FloatArray
from fuzzyrled.errors import FuzzyError, expected_one_of

if TYPE_CHECKING:

    from plant.planner import FuzzyPlanner
    from plant.scenario import Scenario
    from plant.simulate import SimResult

__all__ = [
    "PARAMETERS",
    "STATUSES",
    "SweepError",
    "SweepPlan",
    "SweepResult",
    "Vary",
    "parse_vary",
    "run_chunk",
    "run_sweep",
]

STATUSES = ("goal", "collision", "timeout", "diverged", "error")
"""Statuses a sample can end with (``"error"``: its run raised)."""
DEFAULT_CHUNK_SIZE = 8
"""Samples per chunk unless told otherwise (part of the plan: with ``batch_method: method`` the
results depend on it)."""
_FORMAT = "fuzzyrled-sweep/1"


class SweepError(FuzzyError, ValueError):
    """A sweep that cannot run: a bad ``--vary``, an impossible range, a foreign output folder."""


# ------------------------------------------------------------------------------ the grammar


@dataclass(frozen=True)
class _Parameter:
    """One name of the ``--vary`` grammar."""

    field: str  # where it goes (for messages and docs)
    unit: str
    components: int
    lower: float | None  # domain: values > lower (strict) or >= lower
    strict: bool
    per_obstacle: bool = False


PARAMETERS: dict[str, _Parameter] = {
    "payload": _Parameter("arm.payload", "kg", 1, 0.0, strict=False),
    "mass": _Parameter("arm.masses", "kg", 2, 0.0, strict=True),
    "R": _Parameter("motors.resistance", "ohm", 2, 0.0, strict=True),
    "L": _Parameter("motors.inductance", "H", 2, 0.0, strict=True),
    "start.q": _Parameter("start.q_deg", "deg", 2, None, strict=False),
    "obstacle.position": _Parameter("obstacles[k].center", "m", 2, None, False, True),
    "obstacle.velocity": _Parameter("obstacles[k].velocity", "m/s", 2, None, False, True),
}
"""The names ``--vary`` accepts (see the module docstring)."""

_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_PLUS_MINUS = r"(?:±|\+-|\+/-)"
_SPECS: tuple[tuple[str, re.Pattern[str]], ...] = (
    ("percent", re.compile(rf"^{_PLUS_MINUS}\s*({_NUMBER})\s*%$")),
    ("plus_minus", re.compile(rf"^{_PLUS_MINUS}\s*({_NUMBER})$")),
    ("range", re.compile(rf"^({_NUMBER})\s*:\s*({_NUMBER})$")),
    ("fixed", re.compile(rf"^({_NUMBER})$")),
)
_NAME = re.compile(r"^obstacle\[(\d+)\]\.(\w+)$")
Mode = Literal["percent", "plus_minus", "range", "fixed"]


@dataclass(frozen=True)
class Vary:
    """One perturbation, resolved against a base scenario.

    Attributes
    ----------
    name : str
        ``"mass"``, ``"obstacle[0].velocity"``, ... (``obstacle.*`` is expanded per obstacle).
    parameter : str
        Its key in :data:`PARAMETERS`.
    obstacle : int or None
        Obstacle index for ``obstacle.*``.
    mode : str
        ``"percent" | "plus_minus" | "range" | "fixed"``.
    low, high : tuple of float
        Bounds of the uniform draw per component, in the field's unit.
    spec : str
        The ``SPEC`` as written (canonical: ``±`` for ``+-``).
    """

    name: str
    parameter: str
    obstacle: int | None
    mode: Mode
    low: tuple[float, ...]
    high: tuple[float, ...]
    spec: str

    def columns(self) -> list[str]:
        """Column names of its drawn values: ``name`` or ``name[j]`` per component."""
        k = len(self.low)
        return [self.name] if k == 1 else [f"{self.name}[{j}]" for j in range(k)]

    def draw(self, samples: int, seed: int) -> FloatArray:
        """Values of ``samples`` samples, shape (samples, components), from its own stream.

        Examples
        --------
        >>> v = Vary("payload", "payload", None, "range", (0.0,), (2.0,), "0:2")
        >>> bool(np.all(v.draw(3, seed=0)[:2] == v.draw(2, seed=0)))
        True
        """
        rng = np.random.default_rng([seed, zlib.crc32(self.name.encode())])
        u = rng.random((samples, len(self.low)))
        low, high = np.asarray(self.low), np.asarray(self.high)
        out: FloatArray = low + (high - low) * u
        return out


def _base_values(scenario: Scenario, parameter: str, obstacle: int | None) -> tuple[float, ...]:
    """Value of a parameter in the base scenario (per component)."""
    if parameter == "payload":
        return (scenario.arm.payload,)
    if parameter == "mass":
        return tuple(scenario.arm.masses)
    if parameter == "R":
        return tuple(scenario.motors.resistance)
    if parameter == "L":
        return tuple(scenario.motors.inductance)
    if parameter == "start.q":
        return tuple(scenario.start.q_deg)
    from plant.scenario import SegmentSpec

    spec = scenario.obstacles[obstacle or 0]
    if parameter == "obstacle.velocity":
        return tuple(spec.velocity)
    return tuple(spec.start if isinstance(spec, SegmentSpec) else spec.center)


def _split_items(text: str | Sequence[str]) -> list[str]:
    parts = [text] if isinstance(text, str) else list(text)
    return [item.strip() for part in parts for item in part.split(",") if item.strip()]


def _parse_spec(item: str, spec: str) -> tuple[Mode, float, float] | str:
    """``(mode, a, b)`` of a SPEC, or an error message."""
    for mode, pattern in _SPECS:
        match = pattern.match(spec)
        if match is None:
            continue
        numbers = [float(g) for g in match.groups()]
        a, b = numbers[0], numbers[-1]
        if mode in ("percent", "plus_minus") and a < 0:
            return f"{item}: expected a non-negative spread after ±, got {a:g}"
        if mode == "range" and a > b:
            return f"{item}: the range {spec} is empty (expected LOW:HIGH with LOW <= HIGH)"
        return mode, a, b  # type: ignore[return-value]
    return (
        f"{item}: cannot read {spec!r} (expected LOW:HIGH, ±X, ±X% or a number, e.g. "
        "payload=0:2, mass=±20%, obstacle.velocity=±0.1)"
    )


def _bounds(mode: Mode, a: float, b: float, base: tuple[float, ...]) -> tuple[FloatArray, ...]:
    v = np.asarray(base, dtype=float)
    if mode == "percent":
        return v - np.abs(v) * a / 100.0, v + np.abs(v) * a / 100.0
    if mode == "plus_minus":
        return v - a, v + a
    return np.full(v.shape, a), np.full(v.shape, b)


def _domain_issue(item: str, p: _Parameter, name: str, low: FloatArray) -> str | None:
    if p.lower is None:
        return None
    bad = bool(np.any(low <= p.lower)) if p.strict else bool(np.any(low < p.lower))
    if not bad:
        return None
    relation = ">" if p.strict else ">="
    return (
        f"{item}: gives {name} down to {float(np.min(low)):g} {p.unit}, but {name} must stay "
        f"{relation} {p.lower:g} {p.unit} (narrow the range, e.g. a relative spread below ±100%)"
    )


def _resolve(item: str, scenario: Scenario) -> tuple[list[Vary], list[str]]:
    """The perturbations one ``NAME=SPEC`` item stands for, and its problems."""
    name, sep, spec = (s.strip() for s in item.partition("="))
    if not sep or not spec:
        return [], [f"{item!r}: expected NAME=SPEC (e.g. payload=0:2, mass=±20%)"]
    parameter, indices = name, list[int | None]([None])
    match = _NAME.match(name)
    if match is not None:
        parameter, indices = f"obstacle.{match.group(2)}", [int(match.group(1))]
    if parameter not in PARAMETERS:
        valid = [*PARAMETERS, "obstacle[k].position", "obstacle[k].velocity"]
        return [], [f"{item}: " + expected_one_of("parameter", name, valid)]
    p = PARAMETERS[parameter]
    if p.per_obstacle:
        n_obs = len(scenario.obstacles)
        if n_obs == 0:
            return [], [f"{item}: scenario {scenario.name!r} has no obstacles"]
        if match is None:
            indices = list(range(n_obs))
        elif indices[0] is not None and indices[0] >= n_obs:
            return [], [
                f"{item}: no obstacle {indices[0]} in scenario {scenario.name!r} "
                f"(expected an index 0..{n_obs - 1})"
            ]
    parsed = _parse_spec(item, spec)
    if isinstance(parsed, str):
        return [], [parsed]
    mode, a, b = parsed
    out, problems = [], []
    for k in indices:
        label = parameter if k is None else parameter.replace("obstacle.", f"obstacle[{k}].")
        low, high = _bounds(mode, a, b, _base_values(scenario, parameter, k))
        issue = _domain_issue(item, p, label, low)
        if issue:
            problems.append(issue)
        canonical = re.sub(rf"^{_PLUS_MINUS}", "±", spec)
        out.append(Vary(label, parameter, k, mode, tuple(low), tuple(high), canonical))
    return out, problems


def parse_vary(text: str | Sequence[str], scenario: Scenario) -> tuple[Vary, ...]:
    """Read ``--vary`` items (``NAME=SPEC``, comma-separated) against a base scenario.

    Parameters
    ----------
    text : str or sequence of str
        E.g. ``"payload=0:2,mass=±20%,R=±10%,L=±10%,obstacle.velocity=±0.1"``; several
        strings are joined.
    scenario : Scenario
        The base: ``±`` spreads are taken around its values, obstacle indices checked.

    Returns
    -------
    tuple of Vary
        In the order given, ``obstacle.*`` expanded per obstacle.

    Raises
    ------
    SweepError
        Listing every problem: an unknown name (with the valid ones and the nearest), an
        unreadable SPEC, an empty or impossible range, an obstacle that does not exist, the
        same field twice.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> [v.name for v in parse_vary("R=±10%", Scenario(name="x"))]
    ['R']
    >>> parse_vary("mas=±20%", Scenario(name="x"))
    Traceback (most recent call last):
    ...
    plant.sweep.SweepError: --vary: mas=±20%: unknown parameter 'mas' (expected one of ...)
    """
    out: list[Vary] = []
    problems: list[str] = []
    for item in _split_items(text):
        found, issues = _resolve(item, scenario)
        problems += issues
        for v in found:
            if any(o.name == v.name for o in out):
                problems.append(f"{item}: {v.name} is varied twice")
            else:
                out.append(v)
    if problems:
        raise SweepError("\n".join(f"--vary: {p}" for p in problems))
    return tuple(out)


# ------------------------------------------------------------------------------ the plan


def _apply(tree: dict[str, Any], vary: Vary, values: FloatArray) -> None:
    """Write one perturbation's values into a scenario tree (``model_dump()``)."""
    v = [float(x) for x in values]
    p = vary.parameter
    if p == "payload":
        tree["arm"]["payload"] = v[0]
    elif p == "mass":
        tree["arm"]["masses"] = v
    elif p == "R":
        tree["motors"]["resistance"] = v
    elif p == "L":
        tree["motors"]["inductance"] = v
    elif p == "start.q":
        tree["start"]["q_deg"] = v
    elif p == "obstacle.velocity":
        tree["obstacles"][vary.obstacle]["velocity"] = v
    else:
        obstacle = tree["obstacles"][vary.obstacle]
        if obstacle["shape"] == "segment":
            shift = (v[0] - obstacle["start"][0], v[1] - obstacle["start"][1])
            obstacle["end"] = [obstacle["end"][0] + shift[0], obstacle["end"][1] + shift[1]]
            obstacle["start"] = v
        else:
            obstacle["center"] = v


@dataclass(frozen=True)
class SweepPlan:
    """Everything that determines a sweep's results (and nothing that does not).

    Build with :meth:`create`; :meth:`to_json` / :meth:`from_json` carry it to workers and into
    ``OUT/plan.json`` (its :meth:`fingerprint` guards ``--resume``).

    Attributes
    ----------
    scenario : Scenario
        The base scenario, with the controller kind chosen and the nominal model frozen.
    ruleset : str
        The planner's ruleset as YAML text (:func:`fuzzyrled.dumps` of the validated model:
        workers need no files).
    vary : tuple of Vary
    samples : int
        ``N``, at least 1.
    seed : int
        Non-negative.
    chunk_size : int
        Samples per chunk, at least 1.
    duration : float or None
        Simulated time [s] (None: the scenario's).
    """

    scenario: Scenario
    ruleset: str
    vary: tuple[Vary, ...]
    samples: int
    seed: int
    chunk_size: int = DEFAULT_CHUNK_SIZE
    duration: float | None = None

    @classmethod
    def create(
        cls,
        scenario: Scenario,
        *,
        vary: Sequence[Vary] = (),
        samples: int,
        seed: int,
        controller: str | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        duration: float | None = None,
    ) -> SweepPlan:
        """Check the inputs, freeze the nominal model and load the ruleset.

        Raises
        ------
        SweepError
            A bad count, seed, chunk size, duration or controller.
        fuzzyrled.errors.RulesetError
            The scenario's ruleset cannot be found or is invalid.
        """
        from plant.scenario import CONTROLLER_KINDS

        problems = []
        if not (isinstance(samples, int) and samples >= 1):
            problems.append(f"samples: expected a whole number >= 1, got {samples!r}")
        if not (isinstance(seed, int) and seed >= 0):
            problems.append(f"seed: expected a whole number >= 0, got {seed!r}")
        if not (isinstance(chunk_size, int) and chunk_size >= 1):
            problems.append(f"chunk size: expected a whole number >= 1, got {chunk_size!r}")
        if duration is not None and not (math.isfinite(duration) and duration > 0):
            problems.append(f"duration: expected a positive number of seconds, got {duration}")
        if controller is not None and controller not in CONTROLLER_KINDS:
            problems.append(expected_one_of("controller", controller, list(CONTROLLER_KINDS)))
        if problems:
            raise SweepError("\n".join(problems))
        base = _frozen_nominal(scenario, controller)
        import fuzzyrled

        ruleset = fuzzyrled.dumps(fuzzyrled.load(scenario.ruleset_path()))
        return cls(base, ruleset, tuple(vary), samples, seed, chunk_size, duration)

    @property
    def chunks(self) -> int:
        """Number of chunks."""
        return -(-self.samples // self.chunk_size)

    def chunk_range(self, chunk: int) -> range:
        """Sample indices of chunk ``chunk``."""
        return range(chunk * self.chunk_size, min(self.samples, (chunk + 1) * self.chunk_size))

    def columns(self) -> list[str]:
        """Names of the drawn values, in :meth:`values` column order."""
        return [c for v in self.vary for c in v.columns()]

    def values(self) -> FloatArray:
        """Drawn values of every sample, shape (samples, len(columns())), field units."""
        blocks = [v.draw(self.samples, self.seed) for v in self.vary]
        return np.concatenate(blocks, axis=1) if blocks else np.zeros((self.samples, 0))

    def sample_scenario(self, index: int, values: FloatArray | None = None) -> Scenario:
        """Sample ``index`` as a scenario (``values``: its row of :meth:`values`, if at hand).

        Raises
        ------
        pydantic.ValidationError
            When the drawn values make an invalid scenario (ruled out by :func:`parse_vary`).
        """
        from plant.scenario import Scenario

        row = self.values()[index] if values is None else values
        tree = self.scenario.model_dump()
        tree["name"] = f"{self.scenario.name}#{index:04d}"
        start = 0
        for v in self.vary:
            k = len(v.low)
            _apply(tree, v, row[start : start + k])
            start += k
        sample = Scenario.model_validate(tree)
        sample._source = self.scenario.source
        return sample

    def check(self) -> None:
        """Build every sample once, before anything runs.

        Raises
        ------
        SweepError
            Naming the first samples that make an invalid scenario or, for a digital
            controller, an unstable sampled loop.
        """
        import pydantic

        from plant.simulate import ClosedLoop, SimulationConfigError, check_digital

        values, problems = self.values(), []
        planner = self.planner() if self.scenario.controller.rate is not None else None
        for i in range(self.samples):
            try:
                sample = self.sample_scenario(i, values[i])
                if planner is not None:
                    check_digital(sample, ClosedLoop.from_scenario(sample, planner=planner))
            except pydantic.ValidationError as exc:
                first = exc.errors()[0]
                where = ".".join(str(p) for p in first["loc"])
                problems.append(f"sample {i}: {where}: {first['msg']}")
            except SimulationConfigError as exc:
                problems.append(f"sample {i}: {exc}")
            if len(problems) == 5:
                break
        if problems:
            raise SweepError("\n".join(problems))

    def planner(self) -> FuzzyPlanner:
        """The planner compiled from the embedded ruleset."""
        import fuzzyrled
        from plant.planner import FuzzyPlanner

        model = fuzzyrled.loads(self.ruleset)
        return FuzzyPlanner.from_ruleset(model, f_max=self.scenario.planner.f_max)

    def to_json(self) -> str:
        """Canonical JSON text (sorted keys)."""
        doc = {
            "format": _FORMAT,
            "scenario": self.scenario.model_dump(mode="json"),
            "source": str(self.scenario.source) if self.scenario.source else None,
            "ruleset": self.ruleset,
            "vary": [
                {
                    "name": v.name,
                    "parameter": v.parameter,
                    "obstacle": v.obstacle,
                    "mode": v.mode,
                    "low": list(v.low),
                    "high": list(v.high),
                    "spec": v.spec,
                }
                for v in self.vary
            ],
            "samples": self.samples,
            "seed": self.seed,
            "chunk_size": self.chunk_size,
            "duration": self.duration,
        }
        return json.dumps(doc, sort_keys=True, allow_nan=False)

    @classmethod
    def from_json(cls, text: str) -> SweepPlan:
        """Inverse of :meth:`to_json`."""
        from plant.scenario import Scenario

        doc = json.loads(text)
        if doc.get("format") != _FORMAT:
            raise SweepError(f"not a sweep plan (format {doc.get('format')!r}, expected {_FORMAT})")
        scenario = Scenario.model_validate(doc["scenario"])
        if doc.get("source"):
            scenario._source = Path(doc["source"])
        vary = tuple(
            Vary(
                v["name"], v["parameter"], v["obstacle"], v["mode"],
                tuple(v["low"]), tuple(v["high"]), v["spec"],
            )
            for v in doc["vary"]
        )
        return cls(
            scenario, doc["ruleset"], vary, doc["samples"], doc["seed"], doc["chunk_size"],
            doc["duration"],
        )

    def fingerprint(self) -> str:
        """SHA-256 of :meth:`to_json` without the source path (what the results depend on)."""
        doc = json.loads(self.to_json())
        doc.pop("source", None)
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _frozen_nominal(scenario: Scenario, controller: str | None) -> Scenario:
    """The scenario with its nominal masses, R̂, L̂ written out (and the controller chosen)."""
    nominal = scenario.build_nominal()
    update: dict[str, Any] = {
        "masses": nominal.arm.masses,
        "resistance": nominal.motors.resistance,
        "inductance": nominal.motors.inductance,
    }
    # the written values replace the scales: keep the other scales, reset these three
    update |= {"mass_scale": 1.0, "resistance_scale": 1.0, "inductance_scale": 1.0}
    tree = scenario.model_dump()
    tree["nominal"].update(update)
    if controller is not None:
        tree["controller"]["kind"] = controller
    out = type(scenario).model_validate(tree)
    out._source = scenario.source
    return out


# ------------------------------------------------------------------------------ running chunks


@functools.lru_cache(maxsize=4)
def _worker_plan(plan_json: str) -> tuple[SweepPlan, FuzzyPlanner, FloatArray]:
    """Parsed plan, compiled planner and drawn values, once per worker process."""
    plan = SweepPlan.from_json(plan_json)
    return plan, plan.planner(), plan.values()


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _obstacle_speed(scenario: Scenario) -> float:
    speeds = [math.hypot(*o.velocity) for o in scenario.obstacles]
    return max(speeds) if speeds else 0.0


def _row(
    index: int, chunk: int, values: dict[str, float], scenario: Scenario,
    result: SimResult | None, batch: int, error: str = "",
) -> dict[str, Any]:
    """One sample's line of the results table."""
    row: dict[str, Any] = {"index": index, "chunk": chunk, **values}
    row["obstacle_speed_mps"] = _obstacle_speed(scenario)
    if result is None:
        empty = dict.fromkeys(_RESULT_COLUMNS)
        return row | empty | {"status": "error", "success": False, "batch_size": batch,
                              "message": error}
    m = result.metrics
    errors = [abs(e) for e in m.final_error_deg]
    row |= {
        "status": m.status,
        "success": bool(m.reached_goal and not m.collided),
        "collided": bool(m.collided),
        "min_clearance_m": _clean(m.min_clearance_m),
        "time_to_goal_s": m.time_to_goal_s,
        "final_error_deg": _clean(max(errors)),
        "final_error_deg_1": _clean(errors[0]),
        "final_error_deg_2": _clean(errors[1]),
        "peak_voltage_V": _clean(m.peak_voltage_V),
        "peak_current_A": _clean(m.peak_current_A),
        "simulated_time_s": m.simulated_time_s,
        "rhs_calls": m.rhs_calls,
        "batch_size": batch,
        "message": result.message,
    }
    return row


_RESULT_COLUMNS = (
    "status", "success", "collided", "min_clearance_m", "time_to_goal_s", "final_error_deg",
    "final_error_deg_1", "final_error_deg_2", "peak_voltage_V", "peak_current_A",
    "simulated_time_s", "rhs_calls", "batch_size", "message",
)


def _simulate_alone(
    scenario: Scenario, plan: SweepPlan, planner: FuzzyPlanner
) -> tuple[SimResult | None, str]:
    from plant.simulate import simulate_members

    try:
        return simulate_members([scenario], duration=plan.duration, planner=planner)[0], ""
    except Exception as exc:  # noqa: BLE001 - one failing sample must not stop the sweep
        return None, f"{type(exc).__name__}: {exc}"


def _runs_compiled(scenario: Scenario, planner: FuzzyPlanner) -> bool:
    """Every run is compiled (:mod:`plant.kernels`): each sample runs alone."""
    return True


def _run_group(
    members: list[Scenario], plan: SweepPlan, planner: FuzzyPlanner
) -> list[tuple[SimResult | None, str, int]]:
    """Run samples that share their obstacles as one batch (one by one as a fallback).

    Samples whose single run is compiled (:func:`_runs_compiled`) run one by one: that is
    several times faster than any batch of a chunk's size.
    """
    from plant.simulate import simulate_members

    if len(members) > 1 and not _runs_compiled(members[0], planner):
        try:
            batch = simulate_members(members, duration=plan.duration, planner=planner)
        except Exception:  # noqa: BLE001 - fall back to one run per sample
            batch = None
        if batch is not None:
            out: list[tuple[SimResult | None, str, int]] = []
            for scenario, result in zip(members, batch, strict=True):
                if result.status == "diverged":  # confirm alone: the shared solver fails for all
                    alone, error = _simulate_alone(scenario, plan, planner)
                    out.append((alone, error, 1))
                else:
                    out.append((result, "", len(members)))
            return out
    return [(*_simulate_alone(s, plan, planner), 1) for s in members]


def run_chunk(plan_json: str, chunk: int) -> dict[str, Any]:
    """Run chunk ``chunk`` of a plan; the unit of work for processes and Dask workers.

    Parameters
    ----------
    plan_json : str
        :meth:`SweepPlan.to_json` (parsed once per process).
    chunk : int
        Chunk index.

    Returns
    -------
    dict
        JSON-ready record: ``fingerprint``, ``chunk``, ``rows`` (one per sample, in order),
        ``wall_time_s``, ``host``.
    """
    started = time.perf_counter()
    plan, planner, values = _worker_plan(plan_json)
    columns = plan.columns()
    indices = list(plan.chunk_range(chunk))
    scenarios = [plan.sample_scenario(i, values[i]) for i in indices]
    groups: dict[str, list[int]] = {}
    for j, s in enumerate(scenarios):
        key = json.dumps([o.model_dump(mode="json") for o in s.obstacles], sort_keys=True)
        groups.setdefault(key, []).append(j)
    outcome: dict[int, tuple[SimResult | None, str, int]] = {}
    for members in groups.values():
        for j, res in zip(members, _run_group([scenarios[j] for j in members], plan, planner),
                          strict=True):
            outcome[j] = res
    rows = []
    for j, i in enumerate(indices):
        result, error, batch = outcome[j]
        drawn = {c: float(v) for c, v in zip(columns, values[i], strict=True)}
        rows.append(_row(i, chunk, drawn, scenarios[j], result, batch, error))
    return {
        "fingerprint": plan.fingerprint(),
        "chunk": chunk,
        "rows": rows,
        "wall_time_s": time.perf_counter() - started,
        "host": f"{os.uname().nodename}:{os.getpid()}",
    }


# ------------------------------------------------------------------------------ the sweep


@dataclass(frozen=True)
class SweepResult:
    """Rows of every sample (in index order) and the chunk records they came from.

    Attributes
    ----------
    plan : SweepPlan
    rows : list of dict
        One per sample: ``index``, ``chunk``, the drawn values, ``obstacle_speed_mps``,
        ``status``, ``success``, ``collided``, ``min_clearance_m``, ``time_to_goal_s``,
        ``final_error_deg`` (and per joint), peaks, ``simulated_time_s``, ``rhs_calls``,
        ``batch_size``, ``message``.
    wall_time_s : float
        Sum of the chunks' wall times [s] (those run now and those resumed).
    resumed : int
        Chunks read back from ``OUT/chunks`` instead of run.
    """

    plan: SweepPlan
    rows: list[dict[str, Any]]
    wall_time_s: float = 0.0
    resumed: int = 0
    chunk_files: list[Path] = field(default_factory=list)


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _chunk_path(out: Path, chunk: int) -> Path:
    return out / "chunks" / f"chunk_{chunk:04d}.json"


def _prepare_output(plan: SweepPlan, out: Path, resume: bool) -> dict[int, dict[str, Any]]:
    """Create ``out`` (or check it holds this sweep) and return the chunks already written."""
    plan_file = out / "plan.json"
    if plan_file.exists():
        try:
            old = SweepPlan.from_json(plan_file.read_text(encoding="utf-8"))
        except (ValueError, KeyError, TypeError) as exc:
            raise SweepError(f"{plan_file}: not a readable sweep plan ({exc})") from None
        if not resume:
            raise SweepError(
                f"{out} already holds a sweep; pass --resume to continue it, or choose another "
                "--out"
            )
        if old.fingerprint() != plan.fingerprint():
            from plant.loop import _differences

            a, b = json.loads(old.to_json()), json.loads(plan.to_json())
            a["source"] = b["source"] = None
            raise SweepError(
                f"{out} holds a different sweep (it differs in {', '.join(_differences(a, b))}); "
                "resume with the same scenario, options and seed, or choose another --out"
            )
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    _atomic_write(plan_file, json.dumps(json.loads(plan.to_json()), indent=1) + "\n")
    done: dict[int, dict[str, Any]] = {}
    if resume:
        wanted = plan.fingerprint()
        for chunk in range(plan.chunks):
            path = _chunk_path(out, chunk)
            try:
                record = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue  # not written (or cut short): run it again
            rows = record.get("rows") if isinstance(record, dict) else None
            complete = isinstance(rows, list) and len(rows) == len(plan.chunk_range(chunk))
            if complete and record["fingerprint"] == wanted and record.get("chunk") == chunk:
                done[chunk] = record
    return done


def _check_scheduler(scheduler: str | None) -> None:
    if scheduler is None or scheduler == "local":
        pass
    elif not re.match(r"^(tcp|tls)://[^/\s:]+:\d+$", scheduler):
        raise SweepError(
            f"--scheduler: expected 'local' or the address of a Dask scheduler "
            f"(tcp://HOST:PORT), got {scheduler!r}"
        )
    if scheduler is not None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise SweepError(
                "--scheduler needs dask.distributed, which is not installed; install the "
                "optional extra: pip install 'fuzzyrled[distributed]'"
            ) from None


ChunkCallback = Callable[[dict[str, Any]], None]


def _run_in_process(plan_json: str, pending: Sequence[int], done: ChunkCallback) -> None:
    for chunk in pending:
        done(run_chunk(plan_json, chunk))


def _run_in_pool(
    plan_json: str, pending: Sequence[int], done: ChunkCallback, workers: int
) -> None:
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(max_workers=min(workers, len(pending)))
    try:
        futures = [pool.submit(run_chunk, plan_json, chunk) for chunk in pending]
        for future in as_completed(futures):
            done(future.result())
    except BaseException:  # Ctrl-C or a failed chunk: do not wait for the queued ones
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def _run_on_dask(
    plan_json: str, pending: Sequence[int], done: ChunkCallback, workers: int, scheduler: str
) -> None:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True,
                dashboard_address=None,
            )
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except OSError as exc:
                raise SweepError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        with client:
            futures = [client.submit(run_chunk, plan_json, c, pure=False) for c in pending]
            for future in as_completed(futures):
                done(future.result())
    finally:
        if cluster is not None:
            cluster.close()


def run_sweep(
    plan: SweepPlan,
    out: str | os.PathLike[str] | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run every chunk of a plan (those not yet written, with ``resume``).

    Parameters
    ----------
    plan : SweepPlan
    out : path-like, optional
        Folder for ``plan.json`` and ``chunks/chunk_XXXX.json`` (each written as soon as its
        chunk completes); None keeps everything in memory.
    workers : int, optional
        Processes (or Dask workers of a LocalCluster); default ``os.cpu_count()``. With 1 and no
        scheduler the chunks run in this process.
    scheduler : str, optional
        None (this machine), ``"local"`` (a Dask LocalCluster) or ``"tcp://HOST:PORT"`` (an
        existing Dask scheduler; its workers need this package installed).
    resume : bool
        Reuse the chunks of the same plan already in ``out``; without it an ``out`` that already
        holds a sweep is refused.
    progress : callable, optional
        Called as ``progress(done, total)`` (chunks) when one completes (resumed ones count at
        the start).

    Returns
    -------
    SweepResult

    Raises
    ------
    SweepError
        A bad scheduler or worker count, dask missing, an ``out`` holding another sweep (all
        checked before anything runs), an unreachable scheduler.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> plan = SweepPlan.create(Scenario(name="x"), samples=2, seed=0, duration=0.02)
    >>> [row["status"] for row in run_sweep(plan, workers=1).rows]
    ['timeout', 'timeout']
    """
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise SweepError(f"--workers: expected a whole number >= 1, got {workers!r}")
    _check_scheduler(scheduler)
    n_workers = workers or os.cpu_count() or 1
    folder = Path(out) if out is not None else None
    records = _prepare_output(plan, folder, resume) if folder is not None else {}
    resumed = len(records)
    total = plan.chunks
    if progress is not None and records:
        progress(len(records), total)
    plan_json = plan.to_json()
    fingerprint = plan.fingerprint()

    def done(record: dict[str, Any]) -> None:
        if record["fingerprint"] != fingerprint:  # a worker running other code
            raise SweepError(f"chunk {record['chunk']}: came back from a different plan")
        records[record["chunk"]] = record
        if folder is not None:
            _atomic_write(_chunk_path(folder, record["chunk"]), json.dumps(record) + "\n")
        if progress is not None:
            progress(len(records), total)

    pending = [c for c in range(total) if c not in records]
    if pending:
        if scheduler is not None:
            _run_on_dask(plan_json, pending, done, n_workers, scheduler)
        elif n_workers == 1 or len(pending) == 1:
            _run_in_process(plan_json, pending, done)
        else:
            _run_in_pool(plan_json, pending, done, n_workers)
    rows = [row for c in range(total) for row in records[c]["rows"]]
    return SweepResult(
        plan=plan,
        rows=rows,
        wall_time_s=float(sum(r["wall_time_s"] for r in records.values())),
        resumed=resumed,
        chunk_files=[_chunk_path(folder, c) for c in range(total)] if folder else [],
    )
