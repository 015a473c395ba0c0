"""Watching a run from inside the integration: samples, the goal, collisions, the extrema.

At every output sample (:func:`sample`) the kernels record the planner's distances, the
clearance and the force in effect, and decide whether the run stops: a clearance ``≤ 0`` (with
``stop_on_collision``) or both ``|e_i|`` below the tolerance with ``‖q̇‖`` below the speed
tolerance for ``settle_time`` (with ``stop_at_goal``). After every accepted integrator step (or
controller sample, in the digital mode) :func:`at_step` tracks the least clearance and the peak
voltage and current, and stops the run at a contact there too: the safety metrics come from the
integration, not from the recorded samples, so they do not depend on ``output_rate``. The state
of the watch is one record of dtype :data:`WATCH`.
"""

from __future__ import annotations

import math

import numpy as np

from fuzzyrled.jit import kernel
from plant.kernels.control import control
from plant.kernels.planner import forces
from plant.kernels.radau import collocation
from plant.kernels.sonar import sense

NONE, GOAL, COLLISION = 0, 1, 2
"""What stopped the run (:data:`WATCH`'s ``event``)."""

WATCH = np.dtype([
    ("goal_since", "f8"), ("event", "i8"), ("event_time", "f8"), ("event_clearance", "f8"),
    ("min_clearance", "f8"), ("min_clearance_time", "f8"), ("peak_voltage", "f8"),
    ("peak_current", "f8"), ("checks", "i8"), ("last_time", "f8"), ("last_clearance", "f8"),
    ("last_speed", "f8"), ("sweeps", "i8"), ("saturated_time", "f8"), ("step_time", "f8"),
])  # fmt: skip
"""The watch: since when the arm is in the goal region (NaN: it is not), what stopped the run,
when and at which clearance [m], the least clearance and when, the peak ``|u_e|`` [V] and
``|I|`` [A], how many states were checked; the last checked step end (time, clearance, the
bound of the links' speed [m/s]) and how many steps needed the swept test; the time [s] an
amplifier spent at its voltage or current limit and the time of the last step checked."""


def new_watch() -> np.ndarray:
    """A fresh :data:`WATCH` record (a one-element array)."""
    w = np.zeros(1, dtype=WATCH)
    w[0]["goal_since"] = w[0]["event_time"] = w[0]["event_clearance"] = math.nan
    w[0]["last_time"] = w[0]["last_clearance"] = w[0]["step_time"] = math.nan
    w[0]["min_clearance"] = math.inf
    w[0]["min_clearance_time"] = math.nan
    return w


@kernel
def sample(row, goal, w, held, t, x, k, d, clearance, force, tol):
    """Record output sample ``k`` (state ``x (8,)`` at ``t``); True if the run stops at it.

    ``d (M, 2)``, ``clearance (M,)`` and ``force (M, 2)`` receive the planner's distances, the
    clearance and the force in effect (``held`` when it holds numbers, else the planner's).
    """
    f1, f2, d1, d2, _, _, c = forces(row, x[0], x[1], t)
    if held[0] == held[0]:
        f1, f2 = held[0], held[1]
    d[k, 0], d[k, 1], clearance[k], force[k, 0], force[k, 1] = d1, d2, c, f1, f2
    in_goal = (
        abs(x[0] - goal.q[0]) < goal.tolerance
        and abs(x[1] - goal.q[1]) < goal.tolerance
        and math.sqrt(x[2] * x[2] + x[3] * x[3]) < goal.speed_tolerance
    )
    if not in_goal:
        w.goal_since = math.nan
    elif w.goal_since != w.goal_since:
        w.goal_since = t
    if c <= 0.0 and goal.stop_on_collision:
        w.event, w.event_time, w.event_clearance = COLLISION, t, c
        return True
    if in_goal and goal.stop_at_goal and t - w.goal_since >= goal.settle_time - tol:
        w.event, w.event_time = GOAL, t
        return True
    return False


@kernel
def at_step(motor, goal, w, t, x, u1, u2, id1, id2, c):
    """The extrema after a step: state ``x`` at ``t``, voltage ``u``, ``I_d``, clearance ``c``.

    ``motor`` is the controller's nominal :class:`plant.params.MotorRecord` (its limits). The
    step counts as saturated when a voltage or desired current is at its limit at its end.
    True if the run stops there (a contact, with ``stop_on_collision``).
    """
    w.checks += 1
    volts, amps = motor.voltage_limit, motor.current_limit
    if max(abs(u1), abs(u2)) >= volts or max(abs(id1), abs(id2)) >= amps:
        if w.step_time == w.step_time:
            w.saturated_time += t - w.step_time
    w.step_time = t
    if c < w.min_clearance:
        w.min_clearance, w.min_clearance_time = c, t
    w.peak_voltage = max(w.peak_voltage, abs(u1), abs(u2))
    w.peak_current = max(w.peak_current, abs(x[4]), abs(x[5]))
    if c <= 0.0 and goal.stop_on_collision:
        w.event, w.event_time, w.event_clearance = COLLISION, t, c
        return True
    return False


@kernel
def _link_speed(sensor, x):
    """A bound of the speed of every link point [m/s] at state ``x``: ``(l1 + l2)(|q̇1| + |q̇2|)``."""
    return (sensor.l1 + sensor.l2) * (abs(x[2]) + abs(x[3]))


@kernel
def _obstacle_speed(obstacles):
    """The fastest obstacle's speed [m/s]."""
    v = 0.0
    for i in range(obstacles.shape[0]):
        o = obstacles[i]
        v = max(v, math.sqrt(o.vel_x * o.vel_x + o.vel_y * o.vel_y))
    return v


@kernel
def _appearing(obstacles, a, b):
    """The latest time in ``(a, b]`` at which an obstacle appears (NaN: none does)."""
    latest = math.nan
    for i in range(obstacles.shape[0]):
        t = obstacles[i].appear_at
        if a < t <= b and not latest >= t:
            latest = t
    return latest


@kernel
def _clearance_at(sensor, obstacles, work, t_old, h_old, t, state):
    """The clearance at time ``t`` inside the last step, from its collocation polynomial."""
    collocation(work, (t - t_old) / h_old, state)
    return sense(sensor, obstacles, state[0], state[1], t)[4]


@kernel
def _swept(sensor, obstacles, goal, w, work, t_old, h_old, a, ca, t1, c1, rate):
    """Look for a contact inside ``[a, t1]`` of the last step that its ends do not show.

    The clearance changes no faster than ``rate``, so an interval ``[a, b]`` with
    ``c(a) + c(b) > rate (b − a)`` holds no contact; others are halved (the state from the
    step's collocation polynomial) down to 1e-9 of the step, 256 times at most. A contact
    stops the run there; the least clearance seen is kept.
    """
    state = np.empty(8)
    w.sweeps += 1
    stack_a, stack_ca = np.empty(64), np.empty(64)
    stack_b, stack_cb = np.empty(64), np.empty(64)
    stack_a[0], stack_ca[0], stack_b[0], stack_cb[0] = a, ca, t1, c1
    top = 1
    floor = 1e-9 * (t1 - a)
    budget = 256  # evaluations per step at most (a grazing contact is not chased further)
    while top > 0 and budget > 0:
        top -= 1
        lo, c_lo, hi, c_hi = stack_a[top], stack_ca[top], stack_b[top], stack_cb[top]
        # no contact possible inside, too short, or an end already in contact: nothing to find
        if c_lo + c_hi > rate * (hi - lo) or hi - lo < floor or c_lo <= 0.0 or c_hi <= 0.0:
            continue
        budget -= 1
        mid = 0.5 * (lo + hi)
        c_mid = _clearance_at(sensor, obstacles, work, t_old, h_old, mid, state)
        if c_mid < w.min_clearance:
            w.min_clearance, w.min_clearance_time = c_mid, mid
        if c_mid <= 0.0 and goal.stop_on_collision:
            w.event, w.event_time, w.event_clearance = COLLISION, mid, c_mid
            return True
        if top + 2 > 64:
            continue
        # the later half below the earlier one: the earliest contact is found first
        stack_a[top], stack_ca[top], stack_b[top], stack_cb[top] = mid, c_mid, hi, c_hi
        stack_a[top + 1], stack_ca[top + 1] = lo, c_lo
        stack_b[top + 1], stack_cb[top + 1] = mid, c_mid
        top += 2
    return False


@kernel
def check_step(sensor, obstacles, ctl, source, goal, w, held, t, x, work, t_old, h_old):
    """:func:`at_step` for the end ``(t, x)`` of an accepted step, and the swept test inside it.

    ``sensor``, ``obstacles`` and ``ctl`` (a :class:`plant.params.ControllerRecord`) are the
    row's; the planner's force is ``held`` when ``source`` is None, else the planner's of the
    row ``source``. ``t_old``, ``h_old``: the step's start and size (its collocation polynomial
    is ``work``'s).

    The swept test looks inside the part ``[a, t]`` of the step after the last check ``a``
    (or after an obstacle appears) unless the ends' clearances rule a contact out: the
    clearance changes no faster than the fastest obstacle plus the links' speed bound (1.5
    times the larger of the step's ends: a margin for the speed inside the step). This is what
    catches an obstacle that crosses a link between two steps (or two output samples).
    """
    if source is None:  # a held force: the sonar's clearance alone (no table look-ups)
        f1, f2 = held[0], held[1]
        c = sense(sensor, obstacles, x[0], x[1], t)[4]
    else:
        f1, f2, _, _, _, _, c = forces(source, x[0], x[1], t)
    u1, u2, id1, id2 = control(ctl, x, f1, f2)[:4]
    rate = _obstacle_speed(obstacles) + 1.5 * max(_link_speed(sensor, x), w.last_speed)
    a, ca = w.last_time, w.last_clearance
    if a == a and t > a and math.isfinite(c):
        appear = _appearing(obstacles, a, t)
        if appear == appear:  # an obstacle appears inside: the interval starts there
            state = np.empty(8)
            a, ca = appear, _clearance_at(sensor, obstacles, work, t_old, h_old, appear, state)
        if math.isfinite(ca) and not ca + c > rate * (t - a):
            if _swept(sensor, obstacles, goal, w, work, t_old, h_old, a, ca, t, c, rate):
                return True
    w.last_time, w.last_clearance = t, c
    w.last_speed = _link_speed(sensor, x)
    return at_step(ctl.nominal_motor, goal, w, t, x, u1, u2, id1, id2, c)
