"""Running the closed loop of the RLED arm: the entry points.

The state ``x (B, 8) = [q, q̇, I, z]`` (one row per batch member), the right-hand side and the
batches of different plants are described in :mod:`plant.loop`; the continuous mode's runs live
in :mod:`plant.continuous`, the digital mode (``controller.rate`` set) in :mod:`plant.digital`;
the statuses a run stops with in :mod:`plant.monitor`; the results and metrics in
:mod:`plant.results`. Every public name of
those modules that users import from here (``ClosedLoop``, ``SimResult``, ``check_digital``, ...)
is re-exported.

Continuous mode (``controller.rate: null``, the paper's analysis): the robust controller is part
of the right-hand side. The fuzzy planner is sampled at ``planner.rate`` (zero-order hold): each
planner interval is integrated by the solver ``simulation.method`` — RADAU5 by default
(:class:`plant.integrate.StackedRadau`: Radau IIA of order 5 whose three stages go through the
closed loop as three rows of one call), RODAS4 (:class:`plant.integrate.MemberRosenbrock`), or
one of scipy's :class:`~scipy.integrate.OdeSolver` classes (BDF, LSODA, Radau, ...) — driven
step by step so that each restart gets the previous interval's step size as ``first_step``.
With ``planner.rate: null`` the planner is evaluated inside the right-hand side too. The
Jacobian is a forward difference whose 9 rows (the state and its 8 perturbations, for the whole
batch) go through the closed loop in one call.

In a batch (:func:`simulate_batch`) a member that stops at the goal or in a collision is no
longer recorded but goes on being integrated, so that the solver keeps its history (a restart
costs a stiff solver dozens of small steps); a diverged member is frozen and the solver
restarted without it; a failed solver step stops every member.

Batches (``simulation.batch_method``): by default a batch of two or more members is integrated
by RODAS4 on per-member steps (:mod:`plant.integrate`): each member keeps its own time, step
size and error control while every right-hand-side call evaluates all of them, so a member's
result is bit for bit the one it has alone with ``method: RODAS4``, and one member's kinks do not
cut the others' steps. ``batch_method: method`` integrates the flattened batch with ``method``
on one shared step instead (what the members' results then depend on: the whole batch).
Members may differ in their true plant (:func:`simulate_members`, :class:`plant.loop.Members`).

Cost: the stiff modes (current loop ``(R + K_P + ρ₂²/ε₂)/L`` ≈ 8,000 1/s, the robust damping
``M⁻¹ρ₁²/ε₁`` up to ≈ 1,000 1/s) make an explicit method useless. Right-hand-side calls per
simulated second on the paper's case with the planner inside the right-hand side, and the
largest joint-angle deviation from a reference run (BDF at rtol 1e-9), at ``atol = rtol/100``
(``benchmarks/tolerance_study.py``): RADAU5 240 calls/s at rtol 1e-5 (4e-7 rad), 390 at 1e-6
(3e-8 rad); BDF 660 at 1e-6 (1.4e-6 rad); RODAS4 840 at 1e-5 (9e-8 rad) — but for a batch they
are calls for every member at once, each on its own steps. A 100-Hz zero-order-held planner
costs ~10x more: each sample restarts the solver and its force step excites the current loop,
which must be resolved again.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fuzzyrled._types import FloatArray
from plant.continuous import _ContinuousRun, _MemberRun
from plant.digital import _run_digital, check_digital

# STATE_NAMES, compute_metrics: public but not in __all__, re-exported by the ``X as X`` form
from plant.loop import STATE_NAMES as STATE_NAMES
from plant.loop import (
    ClosedLoop,
    Disturbance,
    Members,
    SimulationConfigError,
    initial_state,
    initial_states,
)
from plant.monitor import _Counter, _healthy, _Monitor
from plant.results import Metrics, SimResult, _assemble
from plant.results import compute_metrics as compute_metrics

if TYPE_CHECKING:
    from plant.planner import FuzzyPlanner
    from plant.scenario import Scenario

__all__ = [
    "ClosedLoop",
    "Disturbance",
    "Members",
    "Metrics",
    "SimResult",
    "SimulationConfigError",
    "check_digital",
    "initial_state",
    "initial_states",
    "simulate",
    "simulate_batch",
    "simulate_members",
]

# --------------------------------------------------------------------- the entry point


def simulate(
    scenario: Scenario,
    *,
    duration: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimResult:
    """Run the closed loop of a scenario.

    Parameters
    ----------
    scenario : Scenario
        The experiment (see :mod:`plant.scenario`).
    duration : float, optional
        Simulated time [s]; overrides ``simulation.duration``.
    progress : callable, optional
        Called with the simulated time [s] at every recorded sample.

    Returns
    -------
    SimResult
        With ``status`` one of ``"goal" | "collision" | "diverged" | "timeout"``; never NaN.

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
    return simulate_batch(scenario, duration=duration, progress=progress)[0]


def simulate_batch(
    scenario: Scenario,
    initial_states: npt.ArrayLike | None = None,
    *,
    duration: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> list[SimResult]:
    """Run B copies of a scenario's closed loop together, from different initial states.

    The copies share one integrator (one step-size sequence, a block-diagonal Jacobian): each
    right-hand-side call evaluates the whole batch at once. A member that stops (goal,
    collision, divergence) is frozen while the others go on.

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
        One per member; ``rhs_calls`` and ``wall_time_s`` are those of the whole batch.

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
        if x0.ndim != 2 or x0.shape[1] != 8 or x0.shape[0] == 0 or not np.all(_healthy(x0)):
            raise SimulationConfigError(
                f"initial_states: expected finite states of shape (B, 8), got shape {x0.shape}"
            )
    return _run(loop, [scenario] * x0.shape[0], x0, t_end, progress, started)


def simulate_members(
    scenarios: Sequence[Scenario],
    *,
    duration: float | None = None,
    progress: Callable[[float], None] | None = None,
    planner: FuzzyPlanner | None = None,
) -> list[SimResult]:
    """Run B scenarios that differ in their true plant, obstacles or start, as one batch.

    The members may differ in their true link masses and payload, their motors' ``R`` and
    ``L``, their obstacles and their start (:meth:`ClosedLoop.from_scenarios` lists the
    fields); the controller, its nominal model, the planner, the goal and the simulation
    settings are shared. As in :func:`simulate_batch`, one stiff solver integrates the batch
    (one step-size sequence, the error norm taken over the whole batch), so a member's result
    agrees with its own run to the solver's tolerance, not bit for bit, and depends on its
    batch mates at that level.

    Parameters
    ----------
    scenarios : sequence of Scenario, length B
        The members.
    duration : float, optional
        Simulated time [s]; overrides ``simulation.duration``.
    progress : callable, optional
        Called with the simulated time [s] at every recorded sample.
    planner : FuzzyPlanner, optional
        An already compiled planner for the shared ruleset (default: compile the first
        scenario's).

    Returns
    -------
    list of SimResult
        One per member, in order; ``rhs_calls`` and ``wall_time_s`` are those of the batch.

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
    loop = ClosedLoop.from_scenarios(scenarios, planner=planner)
    return _run(loop, scenarios, initial_states(loop, scenarios), t_end, progress, started)


def _end_time(scenario: Scenario, duration: float | None) -> float:
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise SimulationConfigError(f"duration: expected a positive number [s], got {duration!r}")
    return float(duration if duration is not None else scenario.simulation.duration)


def _run(
    loop: ClosedLoop,
    scenarios: Sequence[Scenario],
    x0: FloatArray,
    t_end: float,
    progress: Callable[[float], None] | None,
    started: float,
) -> list[SimResult]:
    """Integrate a batch (member ``b`` described by ``scenarios[b]``) and assemble results."""
    scenario = scenarios[0]
    monitor = _Monitor(loop, scenario, batch=x0.shape[0])
    counter = _Counter()
    if scenario.controller.rate is not None:
        if loop.members is None:
            substeps = check_digital(scenario, loop)
        else:
            substeps = max(check_digital(s, loop.member(b)) for b, s in enumerate(scenarios))
        _run_digital(loop, scenario, x0, t_end, monitor, counter, progress, substeps)
    elif _per_member(scenario, x0.shape[0]):
        _MemberRun(loop, scenario, x0, t_end, monitor, counter, progress).run()
    else:
        _ContinuousRun(loop, scenario, x0, t_end, monitor, counter, progress).run()
    monitor.finish(monitor.times[-1] if monitor.times else 0.0)
    wall = _time.perf_counter() - started
    return [
        _assemble(loop.member(b), scenarios[b], monitor, counter.calls, wall, member=b)
        for b in range(x0.shape[0])
    ]


def _per_member(scenario: Scenario, batch: int) -> bool:
    """Whether the continuous mode runs on per-member RODAS4 steps."""
    sim = scenario.simulation
    return sim.method == "RODAS4" or (batch > 1 and sim.batch_method == "RODAS4")
