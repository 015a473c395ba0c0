"""Running one chunk of a sweep: its samples, one run each, and their rows.

:func:`run_chunk` is the unit of work for processes and Dask workers (:mod:`plant.sweep.schedulers`
sends it the plan as JSON). Every sample is its own run of the compiled closed loop
(:func:`plant.simulate.simulate_members` of one scenario), so a sample's numbers are those of
``fuzzyrled simulate`` on its scenario, bit for bit, whatever the chunk size, the number of
workers or the scheduler (given the same numpy, scipy and numba builds). A sample whose run
raises is reported with status ``"error"`` and its message; it does not stop the sweep.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from fuzzyrled.types import FloatArray
from plant.sweep.plan import SweepPlan

if TYPE_CHECKING:
    from plant.planner import FuzzyPlanner
    from plant.results import SimResult
    from plant.scenario import Scenario

__all__ = ["STATUSES", "SweepResult", "rows_digest", "run_chunk"]


STATUSES = ("goal", "collision", "timeout", "stalled", "diverged", "error")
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
    notes : list of str
        Chunk files found in ``OUT/chunks`` but not trusted, and why (they were run again).
    """

    plan: SweepPlan
    rows: list[dict[str, Any]]
    wall_time_s: float = 0.0
    resumed: int = 0
    chunk_files: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def rows_digest(rows: list[dict[str, Any]]) -> str:
    """SHA-256 of a chunk's rows as canonical JSON (sorted keys; a NaN raises ValueError)."""
    text = json.dumps(rows, sort_keys=True, allow_nan=False, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


class _Outcome(NamedTuple):
    """How one sample ran."""

    result: SimResult | None  # None: its run raised
    error: str  # the exception, when it raised
    batch: int  # members of the batch it ran in (always 1: every sample runs alone)


def run_chunk(
    plan_json: str,
    chunk: int,
    stop: threading.Event | None = None,
    on_sample: Callable[[], None] | None = None,
) -> dict[str, Any]:
    """Run chunk ``chunk`` of a plan; the unit of work for processes and Dask workers.

    Parameters
    ----------
    plan_json : str
        :meth:`SweepPlan.to_json` (parsed once per process).
    chunk : int
        Chunk index.
    stop : threading.Event, optional
        Set from another thread to end the chunk's runs between two kernel calls (they raise
        :class:`plant.runner.Cancelled`; the chunk is not finished).
    on_sample : callable, optional
        Called (no arguments) as each sample's run ends, in this process (progress per sample).

    Returns
    -------
    dict
        JSON-ready record: ``fingerprint``, ``chunk``, ``rows`` (one per sample, in order),
        ``rows_sha256`` (:func:`rows_digest`), ``wall_time_s``, ``host``.
    """
    started = time.perf_counter()
    plan, planner, values = _worker_plan(plan_json)
    columns = plan.columns()
    indices = list(plan.chunk_range(chunk))
    scenarios = [plan.sample_scenario(i, values[i]) for i in indices]
    outcome = []
    for scenario in scenarios:
        outcome.append(_simulate_alone(scenario, plan, planner, stop))
        if on_sample is not None:
            on_sample()
    rows = []
    for j, i in enumerate(indices):
        drawn = {c: float(v) for c, v in zip(columns, values[i], strict=True)}
        rows.append(_row(i, chunk, drawn, scenarios[j], outcome[j]))
    return {
        "fingerprint": plan.fingerprint(),
        "chunk": chunk,
        "rows": rows,
        "rows_sha256": rows_digest(rows),
        "wall_time_s": time.perf_counter() - started,
        "host": f"{os.uname().nodename}:{os.getpid()}",
    }


@functools.lru_cache(maxsize=4)
def _worker_plan(plan_json: str) -> tuple[SweepPlan, FuzzyPlanner, FloatArray]:
    """Parsed plan, compiled planner and drawn values, once per worker process."""
    plan = SweepPlan.from_json(plan_json)
    return plan, plan.planner(), plan.values()


def _simulate_alone(
    scenario: Scenario, plan: SweepPlan, planner: FuzzyPlanner, stop: threading.Event | None
) -> _Outcome:
    """One sample's own run; a run that raises is reported, not raised (a stop is raised)."""
    from plant.simulate import simulate_members

    try:
        result = simulate_members(
            [scenario], duration=plan.duration, planner=planner, stop=stop
        )[0]
    except Exception as exc:  # noqa: BLE001 - one failing sample must not stop the sweep
        return _Outcome(None, f"{type(exc).__name__}: {exc}", 1)
    return _Outcome(result, "", 1)


# ------------------------------------------------------------------------------ rows


_RESULT_COLUMNS = (
    "status", "success", "collided", "min_clearance_m", "time_to_goal_s", "final_error_deg",
    "final_error_deg_1", "final_error_deg_2", "peak_voltage_V", "peak_current_A",
    "energy_J", "simulated_time_s", "rhs_calls", "batch_size", "message",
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
        "energy_J": _clean(m.energy_J),
        "simulated_time_s": m.simulated_time_s,
        "rhs_calls": m.rhs_calls,
        "batch_size": outcome.batch,
        "message": result.message,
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
