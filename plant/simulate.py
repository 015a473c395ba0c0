"""Running the closed loop of the RLED arm: the entry points.

Every run goes through the kernels of :mod:`plant.kernels` (one implementation of the closed
loop): :func:`simulate` runs one scenario, :func:`simulate_batch` copies of it from different
initial states, :func:`simulate_members` scenarios that differ in anything but the simulation
settings. A batch is a loop over rows, each with its own parameters and its own solver
(:class:`plant.runner.RowRun`), run on all cores (threads: the kernels release the GIL), so a
member gives the same bits alone and in any batch.

Continuous mode (``controller.rate: null``, the paper's analysis): the robust controller is part
of the right-hand side, integrated by RADAU5 (:mod:`plant.kernels.radau`); the fuzzy planner is
evaluated inside the right-hand side, or sampled at ``planner.rate`` with a zero-order hold (the
solver restarts at each sample: the force jumps there). Digital mode (``controller.rate`` set,
:mod:`plant.digital`): the controller is sampled too, the plant integrated by ETDRK4 substeps.

Cost: the stiff modes (current loop ``(R + K_P + ρ₂²/ε₂)/L`` ≈ 8,000 1/s, the robust damping
``M⁻¹ρ₁²/ε₁`` up to ≈ 1,000 1/s) make an explicit method useless. RADAU5 takes ~240
right-hand-side calls per simulated second of the paper's case at rtol 1e-5
(``benchmarks/tolerance_study.py``), a few microseconds each.
"""

from __future__ import annotations

import math
import os
import threading
import time as _time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fuzzyrled.types import FloatArray
from plant.digital import check_digital
from plant.loop import ClosedLoop, SimulationConfigError, initial_state
from plant.monitor import healthy
from plant.results import SimResult, assemble
from plant.runner import RowRun

if TYPE_CHECKING:
    from plant.planner import FuzzyPlanner
    from plant.scenario import Scenario

__all__ = ["simulate", "simulate_batch", "simulate_members"]

# --------------------------------------------------------------------- the entry point


def simulate(
    scenario: Scenario,
    *,
    duration: float | None = None,
    progress: Callable[[float], None] | bool | None = None,
) -> SimResult:
    """Run the closed loop of a scenario.

    Parameters
    ----------
    scenario : Scenario
        The experiment (see :mod:`plant.scenario`).
    duration : float, optional
        Simulated time [s]; overrides ``simulation.duration``.
    progress : callable or bool, optional
        Called with the simulated time [s] at every recorded sample; ``True`` shows a bar over
        the simulated time (a notebook's bar in Jupyter, see :class:`fuzzyrled.progress.Progress`).

    Returns
    -------
    SimResult
        With ``status`` one of ``"goal" | "collision" | "diverged" | "stalled" | "timeout"``;
        never NaN. With a moving obstacle, ``metrics.slowdown_ratio`` compares the run with the
        same scenario without obstacles (run here too, on a second thread at the same time; see
        :func:`plant.results.slowdown_ratio`).

    Raises
    ------
    SimulationConfigError
        A digital configuration that cannot be stable (checked before running).

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> result = simulate(Scenario(name="demo"), duration=0.05)
    >>> result.status, result.q.shape
    ('timeout', (6, 2))
    """
    planner = scenario.build_planner()  # compiled once, for the run without obstacles too
    if not any(o.velocity != (0.0, 0.0) for o in scenario.obstacles):
        return _simulate_one(scenario, duration, progress, planner)
    from plant.results import slowdown_ratio

    # The same scenario without obstacles, for the slowdown ratio, on a second thread while
    # the scenario runs (the kernels release the GIL; each run is a row of its own, so the
    # numbers are those of the two runs one after the other).
    free_scenario = scenario.model_copy(update={"obstacles": []})
    stop = threading.Event()
    with ThreadPoolExecutor(max_workers=1) as pool:
        free_run = pool.submit(
            simulate_members, [free_scenario], duration=duration, planner=planner, stop=stop
        )
        try:
            result = _simulate_one(scenario, duration, progress, planner)
        except BaseException:  # a bad setting or Ctrl-C: the other run ends at its next call
            stop.set()
            raise
        free = free_run.result()[0]
    ratio = slowdown_ratio(result, free, scenario)
    return replace(result, metrics=replace(result.metrics, slowdown_ratio=ratio))


def _simulate_one(
    scenario: Scenario,
    duration: float | None,
    progress: Callable[[float], None] | bool | None,
    planner: FuzzyPlanner,
) -> SimResult:
    """:func:`simulate`'s run of ``scenario`` itself, with its progress report."""
    if progress is True:
        from fuzzyrled.progress import Progress

        label = f"simulating {scenario.name}"
        with Progress(_end_time(scenario, duration), label, unit="s") as bar:
            result = simulate_members(
                [scenario], duration=duration, progress=bar.update_to, planner=planner
            )[0]
            bar.finish()  # a run that stopped at its goal is complete
            return result
    report = progress if callable(progress) else None
    return simulate_members([scenario], duration=duration, progress=report, planner=planner)[0]


def simulate_batch(
    scenario: Scenario,
    initial_states: npt.ArrayLike | None = None,
    *,
    duration: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> list[SimResult]:
    """Run B copies of a scenario's closed loop, from different initial states, on all cores.

    Each copy is a row of its own (its own solver and step sizes, see :mod:`plant.runner`): a
    copy's result is bit for bit the one it has alone.

    Parameters
    ----------
    scenario : Scenario
        The experiment.
    initial_states : array_like, shape (B, 8), optional
        ``[q, q̇, I, z]`` per member (see :mod:`plant.loop`); default: the scenario's own
        initial state (:func:`initial_state`), a batch of one.
    duration : float, optional
        Simulated time [s]; overrides ``simulation.duration``.
    progress : callable, optional
        Called with the simulated time [s] at every recorded sample.

    Returns
    -------
    list of SimResult
        One per member; ``wall_time_s`` is that of the whole batch.

    Raises
    ------
    SimulationConfigError
        A bad duration, badly shaped initial states, an unstable digital configuration.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> s = Scenario(name="demo")
    >>> x0 = initial_state(ClosedLoop.from_scenario(s), s)
    >>> pair = simulate_batch(s, np.concatenate([x0, x0 + 0.01]), duration=0.02)
    >>> [r.status for r in pair]
    ['timeout', 'timeout']
    """
    t_end = _end_time(scenario, duration)
    started = _time.perf_counter()
    loop = ClosedLoop.from_scenario(scenario)
    if initial_states is None:
        x0 = initial_state(loop, scenario)
    else:
        x0 = np.array(initial_states, dtype=float)
        if x0.ndim != 2 or x0.shape[1] != 8 or x0.shape[0] == 0 or not np.all(healthy(x0)):
            raise SimulationConfigError(
                f"initial_states: expected finite states of shape (B, 8), got shape {x0.shape}"
            )
    return _run([loop] * x0.shape[0], [scenario] * x0.shape[0], x0, t_end, progress, started)


def simulate_members(
    scenarios: Sequence[Scenario],
    *,
    duration: float | None = None,
    progress: Callable[[float], None] | None = None,
    planner: FuzzyPlanner | None = None,
    stop: threading.Event | None = None,
) -> list[SimResult]:
    """Run B scenarios as one batch, on all cores.

    Each member is a row of its own (its own parameters, solver and step sizes), so it gives
    the bits it gives alone, whatever its batch mates. Members whose planner section equals the
    first member's share ``planner`` (compiled once).

    Parameters
    ----------
    scenarios : sequence of Scenario, length B
        The members.
    duration : float, optional
        Simulated time [s]; overrides ``simulation.duration``.
    progress : callable, optional
        Called with the simulated time [s] at every recorded sample.
    planner : FuzzyPlanner, optional
        An already compiled planner for the members whose planner section is the first
        member's (default: compile the first scenario's).
    stop : threading.Event, optional
        Set from another thread to end the runs between two kernel calls: they raise
        :class:`plant.runner.Cancelled`.

    Returns
    -------
    list of SimResult
        One per member, in order; ``wall_time_s`` is that of the batch.

    Raises
    ------
    SimulationConfigError
        Members that differ in a shared field, a bad duration, an unstable digital setting.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> light, heavy = Scenario(name="light"), Scenario(name="heavy", arm={"payload": 2.0})
    >>> [r.scenario_name for r in simulate_members([light, heavy], duration=0.02)]
    ['light', 'heavy']
    """
    if not scenarios:
        raise SimulationConfigError("simulate_members: expected at least one scenario, got none")
    t_end = _end_time(scenarios[0], duration)
    started = _time.perf_counter()
    first = scenarios[0]
    shared = planner if planner is not None else first.build_planner()
    loops = [
        ClosedLoop.from_scenario(
            s, planner=shared if s.planner == first.planner else None
        )
        for s in scenarios
    ]
    x0 = np.concatenate([initial_state(loop, s) for loop, s in zip(loops, scenarios, strict=True)])
    return _run(loops, scenarios, x0, t_end, progress, started, stop)


def _end_time(scenario: Scenario, duration: float | None) -> float:
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise SimulationConfigError(f"duration: expected a positive number [s], got {duration!r}")
    return float(duration if duration is not None else scenario.simulation.duration)


class _Progress:
    """A batch's progress: the least time every member has recorded, reported as it grows."""

    def __init__(self, callback: Callable[[float], None], batch: int) -> None:
        self.callback, self.times, self.lock = callback, [0.0] * batch, threading.Lock()
        self.reported = -math.inf

    def member(self, b: int) -> Callable[[float], None]:
        def report(t: float) -> None:
            with self.lock:
                self.times[b] = t
                least = min(self.times)
                if least > self.reported:
                    self.reported = least
                    self.callback(least)

        return report


def _run(
    loops: Sequence[ClosedLoop],
    scenarios: Sequence[Scenario],
    x0: FloatArray,
    t_end: float,
    progress: Callable[[float], None] | None,
    started: float,
    stop: threading.Event | None = None,
) -> list[SimResult]:
    """Run member ``b`` (``loops[b]``, ``scenarios[b]``, from ``x0[b]``); assemble results."""
    batch = x0.shape[0]
    substeps = [
        check_digital(s, loop) if s.controller.rate is not None else 1
        for loop, s in zip(loops, scenarios, strict=True)
    ]
    if batch == 1 or progress is None:
        reporters: list[Callable[[float], None] | None] = [progress] * batch
    else:
        tracker = _Progress(progress, batch)
        reporters = [tracker.member(b) for b in range(batch)]
    stop = stop if stop is not None else threading.Event()
    runs = [
        RowRun(loops[b], scenarios[b], x0[b], t_end, reporters[b], substeps[b], stop)
        for b in range(batch)
    ]
    if batch == 1:
        runs[0].run()
    else:
        with ThreadPoolExecutor(max_workers=min(batch, os.cpu_count() or 1)) as pool:
            try:
                list(pool.map(RowRun.run, runs))
            except BaseException:  # Ctrl-C: the members end at their next kernel call
                stop.set()
                raise
    wall = _time.perf_counter() - started
    return [
        replace(
            assemble(run.row, loops[b], scenarios[b], run.monitor, run.calls, wall, run.extrema),
            scenario=scenarios[b],
        )
        for b, run in enumerate(runs)
    ]
