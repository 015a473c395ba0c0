"""Running one chunk of a sweep: its samples, alone or as batches, and their rows.

:func:`run_chunk` is the unit of work for processes and Dask workers (:mod:`plant.sweep.schedulers`
sends it the plan as JSON). Inside a chunk, how samples run is decided by :func:`_runs_alone`,
whose answer is the same for every sample of a plan:

- when a single run of the plan's configuration is compiled (:mod:`plant.compiled`: the
  paper's controller, continuous mode, RADAU5 -- the built-in scenarios), every sample runs
  alone, compiled: ~0.13 s for the paper's 16.8 s against ~1.5 s per member in a numpy batch
  of 8 (16 samples of ``sweep_smoke.yaml``, ``payload, mass, R, L`` varied, one worker: 4.0 s
  against 34.0 s as batches, the same summary). A sample's numbers are then those of
  ``fuzzyrled simulate`` on its scenario, bit for bit;
- otherwise the samples that share their obstacles run as one batch
  (:func:`plant.simulate.simulate_members`: the plant, controller and planner vectorised over
  the members); samples whose obstacles differ run one by one, since the sensor is evaluated
  per obstacle set. Measured on a loaded 2-core machine: 6 members of a near-goal case, 1 s
  each, as one batch in 6.3 s against 14.0 s one by one when they share their obstacles
  (19.1 s against 15.9 s when each has its own); 8 samples of ``tests/data/sweep_smoke.yaml``
  (4 s, ``payload, mass, R, L`` varied) in 16.0 s as one chunk of 8 against 28.4 s in chunks
  of 1, the same statuses. With the default ``simulation.batch_method: RODAS4`` every member
  of a batch steps on its own (see :mod:`plant.integrate`), so a sample's numbers are the ones
  it has alone with RODAS4 (to round-off: a batch of different plants evaluates their dynamics
  in another arrangement), whatever its chunk mates; with ``batch_method: method`` the members
  share one scipy solver and its error control, and then depend on their chunk mates at the
  tolerance level (``rtol``). A sample with no chunk mate sharing its obstacles runs alone,
  with the scenario's own ``method``. So in these plans a sample's numbers depend on the chunk
  size at the solver's tolerance (``rhs_calls`` and ``batch_size`` are its batch's); measured:
  4 samples of ``sweep_smoke.yaml`` with ``apf`` for 1 s, chunks of 1 against one chunk of 4,
  the same statuses and final errors within 2e-7 deg.

Either way the results are identical whichever process or scheduler runs the chunks (given the
same numpy, scipy and numba builds). A batch member that diverges is rerun alone (the shared
solver fails for all when one member blows up); a batch that raises is rerun member by member
(:func:`_rerun_alone`: its error does not say which member raised it); a sample whose run
raises is reported with status ``"error"``. None of them stops the sweep.
"""

from __future__ import annotations

import functools
import json
import logging
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from fuzzyrled._types import FloatArray
from plant.sweep.plan import SweepPlan

if TYPE_CHECKING:
    from plant.planner import FuzzyPlanner
    from plant.scenario import Scenario
    from plant.simulate import SimResult

__all__ = ["STATUSES", "SweepResult", "run_chunk"]

logger = logging.getLogger(__name__)

STATUSES = ("goal", "collision", "timeout", "diverged", "error")
"""Statuses a sample can end with (``"error"``: its run raised)."""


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
    chunk_files : list of Path
        ``OUT/chunks/chunk_XXXX.json`` of every chunk (empty without an output folder).
    """

    plan: SweepPlan
    rows: list[dict[str, Any]]
    wall_time_s: float = 0.0
    resumed: int = 0
    chunk_files: list[Path] = field(default_factory=list)


class _Outcome(NamedTuple):
    """How one sample ran."""

    result: SimResult | None  # None: its run raised
    error: str  # the exception, when it raised
    batch: int  # members of the batch it ran in (1: alone)
    note: str = ""  # why it ran alone, when that was not the plan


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
    outcome: dict[int, _Outcome] = {}
    for members in _by_obstacles(scenarios):
        ran = _run_group([scenarios[j] for j in members], plan, planner)
        outcome.update(zip(members, ran, strict=True))
    rows = []
    for j, i in enumerate(indices):
        drawn = {c: float(v) for c, v in zip(columns, values[i], strict=True)}
        rows.append(_row(i, chunk, drawn, scenarios[j], outcome[j]))
    return {
        "fingerprint": plan.fingerprint(),
        "chunk": chunk,
        "rows": rows,
        "wall_time_s": time.perf_counter() - started,
        "host": f"{os.uname().nodename}:{os.getpid()}",
    }


@functools.lru_cache(maxsize=4)
def _worker_plan(plan_json: str) -> tuple[SweepPlan, FuzzyPlanner, FloatArray]:
    """Parsed plan, compiled planner and drawn values, once per worker process."""
    plan = SweepPlan.from_json(plan_json)
    return plan, plan.planner(), plan.values()


def _by_obstacles(scenarios: list[Scenario]) -> list[list[int]]:
    """Positions of the samples that share their obstacles, group by group (first seen first)."""
    groups: dict[str, list[int]] = {}
    for j, s in enumerate(scenarios):
        key = json.dumps([o.model_dump(mode="json") for o in s.obstacles], sort_keys=True)
        groups.setdefault(key, []).append(j)
    return list(groups.values())


# ------------------------------------------------------------------------------ runs


def _runs_alone(scenario: Scenario, planner: FuzzyPlanner) -> bool:
    """Whether the samples of a plan run one by one, never as numpy batches.

    Today: when a single run of ``scenario`` takes the compiled path (continuous, RADAU5 and
    :func:`plant.compiled.compiled_loop` covers it), since one compiled run is several times
    faster than a member of any batch of a chunk's size. What decides it (the controller, its
    gains, the ruleset, the mode, the method) is shared by every sample of a plan, so either
    all samples of a plan run alone or none does. The one place the sweep asks which path a
    run takes: once every run is compiled, it is always True.
    """
    from plant.compiled import compiled_loop
    from plant.simulate import ClosedLoop

    if scenario.controller.rate is not None or scenario.simulation.method != "RADAU5":
        return False
    return compiled_loop(ClosedLoop.from_scenario(scenario, planner=planner)) is not None


def _run_group(members: list[Scenario], plan: SweepPlan, planner: FuzzyPlanner) -> list[_Outcome]:
    """Run samples that share their obstacles: as one batch, or alone (:func:`_runs_alone`)."""
    from plant.simulate import simulate_members

    if len(members) == 1 or _runs_alone(members[0], planner):
        return [_simulate_alone(s, plan, planner) for s in members]
    try:
        batch = simulate_members(members, duration=plan.duration, planner=planner)
    except Exception as exc:  # noqa: BLE001 - which member raised it: see _rerun_alone
        return _rerun_alone(members, plan, planner, exc)
    return [
        # a diverging member is confirmed alone: the shared solver fails for all when one blows up
        _simulate_alone(s, plan, planner) if r.status == "diverged" else _Outcome(r, "", len(batch))
        for s, r in zip(members, batch, strict=True)
    ]


def _rerun_alone(
    members: list[Scenario], plan: SweepPlan, planner: FuzzyPlanner, exc: Exception
) -> list[_Outcome]:
    """Run the members of a batch that raised ``exc`` one by one, to find which of them raise.

    The batch's error does not say which member caused it, so each member runs alone: one
    that raises again is reported with its own error (status ``"error"``); one that runs is
    reported with its result, its message saying that its batch raised (and a warning is
    logged), so the change of path shows in ``samples.csv``.
    """
    cause = f"{type(exc).__name__}: {exc}"
    names = ", ".join(s.name for s in members)
    logger.warning("batch of %d samples (%s) raised %s; running them one by one", len(members),
                   names, cause)
    note = f"ran alone: its batch of {len(members)} raised {cause}"
    out = []
    for scenario in members:
        alone = _simulate_alone(scenario, plan, planner)
        out.append(alone if alone.result is None else alone._replace(note=note))
    return out


def _simulate_alone(scenario: Scenario, plan: SweepPlan, planner: FuzzyPlanner) -> _Outcome:
    """One sample's own run; a run that raises is reported, not raised."""
    from plant.simulate import simulate_members

    try:
        result = simulate_members([scenario], duration=plan.duration, planner=planner)[0]
    except Exception as exc:  # noqa: BLE001 - one failing sample must not stop the sweep
        return _Outcome(None, f"{type(exc).__name__}: {exc}", 1)
    return _Outcome(result, "", 1)


# ------------------------------------------------------------------------------ rows


_RESULT_COLUMNS = (
    "status", "success", "collided", "min_clearance_m", "time_to_goal_s", "final_error_deg",
    "final_error_deg_1", "final_error_deg_2", "peak_voltage_V", "peak_current_A",
    "simulated_time_s", "rhs_calls", "batch_size", "message",
)


def _row(
    index: int, chunk: int, values: dict[str, float], scenario: Scenario, outcome: _Outcome
) -> dict[str, Any]:
    """One sample's line of the results table."""
    row: dict[str, Any] = {"index": index, "chunk": chunk, **values}
    row["obstacle_speed_mps"] = _obstacle_speed(scenario)
    result = outcome.result
    if result is None:
        empty = dict.fromkeys(_RESULT_COLUMNS)
        return row | empty | {"status": "error", "success": False, "batch_size": outcome.batch,
                              "message": outcome.error}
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
        "batch_size": outcome.batch,
        "message": "; ".join(filter(None, [result.message, outcome.note])),
    }
    return row


def _clean(value: Any) -> Any:
    """A number for JSON: None for a non-finite float."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _obstacle_speed(scenario: Scenario) -> float:
    """The fastest obstacle's speed [m/s] (0 without obstacles)."""
    speeds = [math.hypot(*o.velocity) for o in scenario.obstacles]
    return max(speeds) if speeds else 0.0
