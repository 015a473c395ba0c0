"""The continuous mode's inner loop: RADAU5 steps until a block of outputs is covered.

One call of :func:`advance` takes many steps, samples the output times each step covers from
its collocation polynomial, holds the planner's force between its samples when the planner has
a rate (the solver restarts at each: the right-hand side jumps there), and returns at the first
of: a block of new samples, a number of steps (a call takes a bounded time), the end, a failed
step, a state outside the absurdity limits, or a planner sample whose force must be computed
outside the kernels.
"""

from __future__ import annotations

import math

import numpy as np

from fuzzyrled.jit import kernel
from plant.kernels.planner import forces
from plant.kernels.radau import FAILED, FINISHED, RUNNING, collocation, step
from plant.kernels.watch import check_step, sample

BLOCK, END, FAILURE, UNHEALTHY, PLAN, STOP = 0, 1, 2, 3, 4, 5
"""Why :func:`advance` returned (``STOP``: the watch stopped the run, its ``event`` says why)."""

RESTART_ERROR = 0.7
"""The error estimate a planner interval's first step aims at (1: the limit of acceptance)."""
HOLD = (0.9, 1.3)
"""A new first step within these factors of the last restart's is the last restart's exactly:
its LU decompositions are then still there (:func:`plant.kernels.radau._matrices`)."""
STRETCH = 1.8
"""After its first step, a planner interval's rest is split into equal steps of at most this
many predicted steps (its error estimate decides, as for any step): without it the interval
ends in a sliver of a step that costs a whole one, and the rest's steps repeat from interval to
interval, with their LU decompositions (1 kHz sampled planner, with the restart above: 56.8k
steps -> 43.8k, 46.4k LU decompositions -> 6.3k)."""

PLANNER = np.dtype([
    ("period", "f8"), ("next", "f8"), ("index", "i8"), ("in_kernel", "b1"), ("pending", "b1"),
])  # fmt: skip
"""The planner's schedule: sample period [s] (0: evaluated inside the right-hand side), the next
sample's time and index, whether the kernels compute its force (else :data:`PLAN` is returned
and the caller writes ``held``), and whether a sample is due before the next step."""


@kernel
def _restart_step(h_first, err_first, period):
    """The first step after a planner sample: the last restart's, scaled to :data:`RESTART_ERROR`.

    Each sample excites the same fast transient (the force jumps, the currents follow within
    ~0.1 ms), so a restart's first step has about the error estimate ``err_first`` the last one
    had at ``h_first``; the estimate grows as ``h⁴``. At most a period, and within the step-size
    controller's limits (0.2 to 10 times); a step that fails the estimate is rejected as any.
    """
    grow = (RESTART_ERROR / err_first) ** 0.25 if err_first > 0.0 else 10.0
    return min(period, h_first * min(10.0, max(0.2, grow)))


@kernel
def _start_interval(row, held, s, y, plan, t_end, tol):
    """At a planner sample: the held force, the next sample, a restarted solver. False: PLAN."""
    if not plan.in_kernel and not plan.pending:
        plan.pending = True
        return False
    if plan.in_kernel:
        f1, f2 = forces(row, y[0], y[1], s.t)[:2]
        held[0], held[1] = f1, f2
    plan.pending = False
    plan.index += 1
    plan.next = plan.index * plan.period
    s.t_bound = min(plan.next, t_end) if plan.next < t_end - tol else t_end
    s.has_f = False  # the right-hand side jumped: a fresh start there (the Jacobian is kept: the
    s.has_q = False  # state is continuous across the jump)
    s.h_old = s.err_old = math.nan
    if s.h_restart == s.h_restart:  # begin where the last restart's first step says
        h = _restart_step(s.h_restart, s.err_restart, plan.period)
        s.h = s.h_restart if HOLD[0] * s.h_restart <= h <= HOLD[1] * s.h_restart else h
    s.fresh = True
    s.status = RUNNING
    return True


@kernel
def advance(row, source, held, st, y, work, outputs, out, limits, plan, goal, watch, t_end, first,
            block, tol, max_steps):  # fmt: skip
    """Step ``y (8,)`` until ``block`` new output samples, ``max_steps`` steps, the end, or a stop.

    Parameters
    ----------
    row : plant.params.Row
    source : plant.params.Row or None
        Where the right-hand side takes the planner's force from: ``row`` (evaluated at each
        state: the planner has no rate) or None (``held``: a sampled planner, whose solver
        steps then carry none of the row's arrays).
    held : ndarray, shape (2,)
        The planner's force while it is sampled (NaN when it is not).
    st : ndarray of plant.kernels.radau.SOLVER, shape (1,)
        The solver; its ``t_bound`` is the current planner interval's end.
    y : ndarray, shape (8,)
        The state, advanced in place.
    work : plant.params.RadauWork
    outputs : ndarray, shape (M,)
        Output times [s].
    out : plant.params.Samples
        Receives, per output, the state, the force in effect, the distances and the clearance.
    limits : ndarray, shape (8,)
        A state beyond ``±limits`` (or not finite) is unhealthy.
    plan : ndarray of PLANNER, shape (1,)
    goal : plant.params.GoalRecord
    watch : ndarray of plant.kernels.watch.WATCH, shape (1,)
    t_end : float
        End of the run [s].
    first : int
        The next output to sample.
    block : int
        Return once this many outputs are sampled.
    tol : float
        Time tolerance [s].
    max_steps : int
        Return (as :data:`BLOCK`) after this many steps even if fewer outputs are sampled, so
        that one call takes a bounded time; calling again continues where it left off.

    Returns
    -------
    (event, next_output)
        Why it returned (:data:`BLOCK`, :data:`END`, :data:`FAILURE`, :data:`UNHEALTHY`,
        :data:`PLAN`, :data:`STOP`) and one past the last output sampled.
    """
    s, p, w = st[0], plan[0], watch[0]
    dyn, sensor, obstacles = row.dynamics, row.sensor, row.obstacles
    n = y.shape[0]
    nxt = first
    steps = 0
    while True:
        if p.period > 0.0 and (p.pending or s.t >= p.next - tol) and s.t < t_end - tol:
            if not _start_interval(row, held, s, y, p, t_end, tol):
                return PLAN, nxt
        # the samples at the interval's start (a planner sample: after its force is known)
        while nxt < outputs.shape[0] and abs(outputs[nxt] - s.t) <= tol:
            out.state[nxt] = y
            nxt += 1
            if sample(row, goal, w, held, outputs[nxt - 1], y, nxt - 1, out.d, out.clearance,
                      out.force, tol):  # fmt: skip
                return STOP, nxt
        if s.status == FINISHED:
            return END, nxt
        if nxt - first >= block or steps >= max_steps:
            return BLOCK, nxt
        if p.period > 0.0 and not s.fresh:  # the interval's rest in equal steps
            rest = s.t_bound - s.t
            s.h = rest / math.ceil(rest / (STRETCH * s.h))
        step(dyn, source, held, s, y, work)
        steps += 1
        if s.status == FAILED:
            return FAILURE, nxt
        t = s.t
        for k in range(n):
            if not abs(y[k]) <= limits[k]:
                return UNHEALTHY, nxt
        ends_run = s.t_bound >= t_end - tol
        while nxt < outputs.shape[0] and outputs[nxt] < t - tol:
            collocation(work, (outputs[nxt] - s.t_old) / s.h_old, out.state[nxt])
            nxt += 1
            if sample(row, goal, w, held, outputs[nxt - 1], out.state[nxt - 1], nxt - 1, out.d,
                      out.clearance, out.force, tol):  # fmt: skip
                return STOP, nxt
        if check_step(sensor, obstacles, dyn.controller, source, goal, w, held, t, y, work, s.t_old,
                      s.h_old):  # fmt: skip
            return STOP, nxt
        if s.status == FINISHED and not ends_run:
            s.status = RUNNING  # the end of a planner interval, not of the run
            s.t = s.t_bound
        if not math.isfinite(s.t):
            return FAILURE, nxt
