"""The closed loop of one row: its right-hand side and what is recorded at a sample.

State ``x (8,) = [q1, q2, q̇1, q̇2, I1, I2, z1, z2]``: joint angles [rad] and velocities
[rad/s], armature currents [A], and the state ``z`` [A] of the filter that gives ``İ_d``. A row
is a :class:`plant.params.Row`: its :class:`plant.params.Dynamics` (true arm and motors, the
controller with its nominal model, disturbances), sensor, obstacles and planner tables::

    q̈ = M⁻¹(τ − C q̇ − G − F − τ_d),  τ = N K_T I        (kernels.arm, kernels.motor)
    İ = (u_e − u_d − R I − N K_e q̇)/L
    ż = İ_d = (I_d − z)/τ_f                               (kernels.control)

with ``τ_d = A_τ sin(2π f_τ t)`` and ``u_d = A_u sin(2π f_u t)`` per joint.
"""

from __future__ import annotations

import math

from fuzzyrled.jit import inline_kernel, kernel
from plant.kernels import arm as arm_k
from plant.kernels import motor as motor_k
from plant.kernels.control import control
from plant.kernels.planner import forces

_TWO_PI = 2.0 * math.pi


@inline_kernel
def disturbance(dist, t):
    """``(τ_d1, τ_d2, u_d1, u_d2)`` at time ``t`` [s]."""
    return (
        dist.torque_amplitude[0] * math.sin(_TWO_PI * dist.torque_frequency[0] * t),
        dist.torque_amplitude[1] * math.sin(_TWO_PI * dist.torque_frequency[1] * t),
        dist.voltage_amplitude[0] * math.sin(_TWO_PI * dist.voltage_frequency[0] * t),
        dist.voltage_amplitude[1] * math.sin(_TWO_PI * dist.voltage_frequency[1] * t),
    )


@inline_kernel
def plant_rate(arm, motor, dist, t, y, u1, u2):
    """Derivative ``(q̇1, q̇2, q̈1, q̈2, İ1, İ2)`` of the plant ``y = [q, q̇, I]`` under voltage ``u``.

    ``y``: the state's first six entries (an array or a tuple). The records of a
    :class:`plant.params.Dynamics`: ``arm``, ``motor``, ``dist`` (its disturbances).
    """
    tau_d1, tau_d2, u_d1, u_d2 = disturbance(dist, t)
    tau1, tau2 = motor_k.torque(motor, y[4], y[5])
    acc1, acc2 = arm_k.forward_dynamics(arm, y[0], y[1], y[2], y[3], tau1 - tau_d1, tau2 - tau_d2)
    di1, di2 = motor_k.current_rate(motor, y[4], y[5], y[2], y[3], u1, u2, u_d1, u_d2)
    return y[2], y[3], acc1, acc2, di1, di2


@inline_kernel
def rate(arm, motor, dist, ctl, t, x, f1, f2):
    """Continuous closed-loop derivative (8 values) at ``x`` (8 values), ``t`` with force ``f``."""
    u1, u2, _, _, idr1, idr2, _, _, _, _, _, _ = control(ctl, x, f1, f2)
    return plant_rate(arm, motor, dist, t, x, u1, u2) + (idr1, idr2)


@inline_kernel
def _state(states, r):
    """Row ``r`` of ``states (R, 8)`` as a tuple, each entry read once and no view made.

    The controller and the plant then share ``cos q1`` and ``cos(q1 + q2)`` (the compiler
    evaluates a cosine of the same value once), and no reference count of a view is kept.
    """
    return (
        states[r, 0], states[r, 1], states[r, 2], states[r, 3], states[r, 4], states[r, 5],
        states[r, 6], states[r, 7],
    )  # fmt: skip


@kernel
def rates(dyn, source, held, times, states, out):
    """:func:`rate` of every state ``states (R, 8)`` at ``times (R,)`` into ``out (R, 8)``.

    ``dyn`` is the row's :class:`plant.params.Dynamics`. The planner's force comes from
    ``source``: the :class:`plant.params.Row`, whose planner is evaluated at each state, or
    None, and then it is ``held (2,)`` (a sampled planner; the right-hand side, and the solver
    that calls it, then carry none of the row's arrays). A state with a non-finite entry gets
    NaN.
    """
    arm, motor, dist, ctl = dyn.arm, dyn.motor, dyn.disturbance, dyn.controller
    for r in range(states.shape[0]):
        finite = True
        for k in range(8):
            if not math.isfinite(states[r, k]):
                finite = False
        if not finite:
            out[r, :] = math.nan
            continue
        x = _state(states, r)
        if source is None:
            f1, f2 = held[0], held[1]
        else:
            f1, f2 = forces(source, x[0], x[1], times[r])[:2]
        d = rate(arm, motor, dist, ctl, times[r], x, f1, f2)
        out[r, 0], out[r, 1], out[r, 2], out[r, 3] = d[0], d[1], d[2], d[3]
        out[r, 4], out[r, 5], out[r, 6], out[r, 7] = d[4], d[5], d[6], d[7]


@kernel
def observe(row, held, times, states, d, nearest, clearance, force):
    """Readings and forces at output samples ``states (K, 8)``, ``times (K,)``."""
    for k in range(states.shape[0]):
        x = states[k]
        f1, f2, d1, d2, k1, k2, c = forces(row, x[0], x[1], times[k])
        d[k, 0], d[k, 1], nearest[k, 0], nearest[k, 1], clearance[k] = d1, d2, k1, k2, c
        if held[0] == held[0]:
            f1, f2 = held[0], held[1]
        force[k, 0], force[k, 1] = f1, f2


@kernel
def record(row, states, forces_in, out):
    """Controller signals at samples: ``out (K, 12)`` = :func:`plant.kernels.control.control`."""
    for k in range(states.shape[0]):
        values = control(row.dynamics.controller, states[k], forces_in[k, 0], forces_in[k, 1])
        for j in range(12):
            out[k, j] = values[j]

