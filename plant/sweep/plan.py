"""The plan of a sweep: everything its results depend on, and its samples.

:class:`SweepPlan` holds the base scenario, the ruleset (its YAML text, so that remote workers
need no files), the perturbations (:mod:`plant.sweep.vary`), ``N``, the seed and the chunk
size. Sample ``i`` is the same whatever the chunking, the scheduler, ``N`` (a longer sweep
extends a shorter one) and the other perturbations, and the same seed gives every controller
the same samples (common random numbers). :meth:`SweepPlan.sample_scenario` returns sample
``i`` as an ordinary :class:`~plant.scenario.Scenario` (``fuzzyrled simulate`` can rerun it).
Samples ``[c·size, (c+1)·size)`` form chunk ``c``, the unit of work and of ``--resume``.

Examples
--------
>>> from plant.scenario import Scenario
>>> from plant.sweep.vary import parse_vary
>>> base = Scenario(name="demo", arm={"payload": 0.5})
>>> vary = parse_vary("payload=0:2,mass=±20%", base)
>>> plan = SweepPlan.create(base, vary=vary, samples=4, seed=1)
>>> plan.values().shape, plan.columns()
((4, 3), ['payload', 'mass[0]', 'mass[1]'])
>>> plan.sample_scenario(0).nominal.masses == base.build_nominal().arm.masses
True
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.errors import expected_one_of
from fuzzyrled.types import FloatArray
from plant.sweep.errors import SweepError
from plant.sweep.vary import Vary, apply

if TYPE_CHECKING:
    from plant.planner import FuzzyPlanner
    from plant.scenario import Scenario

__all__ = ["DEFAULT_CHUNK_SIZE", "SweepPlan"]

DEFAULT_CHUNK_SIZE = 8
"""Samples per chunk unless told otherwise (part of the plan and its fingerprint: where samples
run as batches, their numbers depend on it at the solver's tolerance, see
:mod:`plant.sweep.run`)."""
_FORMAT = "fuzzyrled-sweep/1"

MAX_SAMPLES = 100_000
"""Most samples one sweep takes (each is a run of its own: 100,000 runs of the paper's case are
about a day of one core); a larger ``N`` is refused before anything is drawn."""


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
        from plant.sections import CONTROLLER_KINDS

        problems = []
        if not (isinstance(samples, int) and 1 <= samples <= MAX_SAMPLES):
            problems.append(
                f"samples: expected a whole number from 1 to {MAX_SAMPLES:,}, got {samples!r}"
            )
        if not (isinstance(seed, int) and seed >= 0):
            problems.append(f"seed: expected a whole number >= 0, got {seed!r}")
        if not (isinstance(chunk_size, int) and 1 <= chunk_size <= MAX_SAMPLES):
            problems.append(
                f"chunk size: expected a whole number from 1 to {MAX_SAMPLES:,}, "
                f"got {chunk_size!r}"
            )
        if duration is not None and not (math.isfinite(duration) and duration > 0):
            problems.append(f"duration: expected a positive number of seconds, got {duration}")
        if controller is not None and controller not in CONTROLLER_KINDS:
            problems.append(expected_one_of("controller", controller, list(CONTROLLER_KINDS)))
        if problems:
            raise SweepError("\n".join(problems))
        base = _frozen_nominal(scenario, controller)
        import fuzzyrled
        from fuzzyrled.io import formats

        scenario.check_planner(scenario.ruleset_path())
        ruleset = fuzzyrled.dumps(formats.load(scenario.ruleset_path()))  # any format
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
            apply(tree, v, row[start : start + k])
            start += k
        return Scenario.model_validate(tree).with_source(self.scenario.source)

    def check(self) -> None:
        """Build every sample once, before anything runs.

        Raises
        ------
        SweepError
            Naming the first samples that make an invalid scenario or, for a digital
            controller, an unstable sampled loop.
        """
        import pydantic

        from plant.digital import check_digital
        from plant.loop import ClosedLoop, SimulationConfigError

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

    def bound_warnings(self) -> list[str]:
        """Where ``controller.rho1`` is below the model error the samples declare.

        See :func:`plant.bounds.robust_bound_warnings` (over every sample).
        """
        from plant.bounds import robust_bound_warnings

        values = self.values()
        samples = [self.sample_scenario(i, values[i]) for i in range(self.samples)]
        return robust_bound_warnings(samples)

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
        """Inverse of :meth:`to_json`.

        Raises
        ------
        SweepError
            The text is not a plan :meth:`to_json` wrote: not JSON, another format, a missing
            or mistyped field (named), an invalid scenario.
        """
        import pydantic

        try:
            doc = json.loads(text)
        except ValueError as exc:
            raise SweepError(f"not a sweep plan: not JSON ({exc})") from None
        if not isinstance(doc, dict):
            raise SweepError(f"not a sweep plan: expected a JSON object, got {type(doc).__name__}")
        if doc.get("format") != _FORMAT:
            raise SweepError(f"not a sweep plan (format {doc.get('format')!r}, expected {_FORMAT})")
        try:
            return cls._from_doc(doc)
        except pydantic.ValidationError as exc:
            first = exc.errors()[0]
            where = ".".join(str(p) for p in first["loc"])
            raise SweepError(f"scenario.{where}: {first['msg']}") from None
        except _BadField as exc:
            raise SweepError(str(exc)) from None

    @classmethod
    def _from_doc(cls, doc: dict[str, Any]) -> SweepPlan:
        from plant.scenario import Scenario

        scenario = Scenario.model_validate(_field(doc, "scenario", dict))
        source = doc.get("source")
        if source:
            scenario = scenario.with_source(Path(_field(doc, "source", str)))
        vary = []
        for k, v in enumerate(_field(doc, "vary", list)):
            where = f"vary[{k}]"
            if not isinstance(v, dict):
                raise _BadField(f"{where}: expected a JSON object, got {type(v).__name__}")
            low, high = _field(v, "low", list, where), _field(v, "high", list, where)
            if not all(isinstance(x, int | float) for x in [*low, *high]):
                raise _BadField(f"{where}: low and high: expected lists of numbers")
            obstacle = v.get("obstacle")
            if obstacle is not None and not isinstance(obstacle, int):
                raise _BadField(f"{where}.obstacle: expected a whole number or null")
            vary.append(
                Vary(
                    _field(v, "name", str, where), _field(v, "parameter", str, where), obstacle,
                    _field(v, "mode", str, where), tuple(low), tuple(high),
                    _field(v, "spec", str, where),
                )
            )
        duration = doc.get("duration")
        if duration is not None and not isinstance(duration, int | float):
            raise _BadField(f"duration: expected a number or null, got {duration!r}")
        return cls(
            scenario, _field(doc, "ruleset", str), tuple(vary), _field(doc, "samples", int),
            _field(doc, "seed", int), _field(doc, "chunk_size", int), duration,
        )  # fmt: skip

    def fingerprint(self) -> str:
        """SHA-256 of :meth:`to_json` without the source path (what the results depend on)."""
        doc = json.loads(self.to_json())
        doc.pop("source", None)
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


class _BadField(ValueError):
    """A field of a plan file that is missing or of the wrong type."""


def _field(doc: dict[str, Any], key: str, kind: type, where: str = "") -> Any:
    """``doc[key]``, checked to be a ``kind`` (a missing or mistyped field names itself)."""
    name = f"{where}.{key}" if where else key
    if key not in doc:
        raise _BadField(f"{name}: missing")
    value = doc[key]
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise _BadField(f"{name}: expected {kind.__name__}, got {value!r:.60}")
    return value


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
    return type(scenario).model_validate(tree).with_source(scenario.source)
