"""The digital mode: a sampled controller, its voltage held, the plant integrated by ETDRK4.

At every controller sample ``t_k = k T_s`` (the kernel :func:`advance_digital`): the planner's
force is refreshed when a planner sample is due, the output is recorded when one is due, the
controller's voltage is computed and held, the plant ``[q, q̇, I]`` is integrated over the sample
with ``substeps`` steps of the exponential Runge-Kutta scheme ETDRK4 (Cox & Matthews 2002; the
stiff linear part ``−(R/L) I`` of the armature circuit integrated exactly, the coefficients
``coeffs`` from :func:`plant.digital.etd_coefficients`), and the filter state takes its exact
discretisation ``z ← I_d + (z − I_d) e^{−T_s/τ_f}``.
"""

from __future__ import annotations

import math

import numpy as np

from fuzzyrled.jit import inline_kernel, kernel
from plant.kernels.control import control
from plant.kernels.loop import plant_rate
from plant.kernels.planner import forces
from plant.kernels.sonar import sense
from plant.kernels.watch import at_step, sample

BLOCK, END, UNHEALTHY, PLAN, STOP = 0, 1, 3, 4, 5
"""Why :func:`advance_digital` returned (the codes of :mod:`plant.kernels.advance`)."""

DIGITAL = np.dtype([
    ("k", "i8"), ("n_samples", "i8"), ("ts", "f8"), ("substeps", "i8"), ("decay", "f8"),
    ("plan_period", "f8"), ("next_plan", "f8"), ("out_period", "f8"), ("next_out", "f8"),
    ("in_kernel", "b1"), ("pending", "b1"), ("calls", "i8"),
])  # fmt: skip
"""The digital run's scalars: the next controller sample ``k`` of ``n_samples``, ``T_s`` [s],
plant substeps per sample, the filter's decay per sample, the planner's period (0: at every
controller sample) and next sample time, the output period and next time, whether the kernels
compute the planner's force (else :data:`PLAN` is returned and the caller writes ``held``),
whether a planner sample waits for it, and plant-rate calls so far."""


@inline_kernel
def _nonlinear(arm, motor, dist, t, y, u1, u2, lam, out):
    """``N(t, y) = f(t, y) − λ y``: the plant rate less its stiff linear part."""
    d = plant_rate(arm, motor, dist, t, y, u1, u2)
    out[0], out[1], out[2] = d[0] - lam[0] * y[0], d[1] - lam[1] * y[1], d[2] - lam[2] * y[2]
    out[3], out[4], out[5] = d[3] - lam[3] * y[3], d[4] - lam[4] * y[4], d[5] - lam[5] * y[5]


@inline_kernel
def etdrk4_step(arm, motor, dist, t, h, y, u1, u2, coeffs, scratch, out):
    """One ETDRK4 substep of the plant ``y (6,)`` over ``h`` with the voltage ``u`` held.

    ``scratch (7, 6)`` holds the stages and their nonlinear parts.
    """
    e, e2, q, f1, f2, f3, lam = coeffs
    nv, na, nb, nc = scratch[0], scratch[1], scratch[2], scratch[3]
    a, b, c = scratch[4], scratch[5], scratch[6]
    _nonlinear(arm, motor, dist, t, y, u1, u2, lam, nv)
    for k in range(6):
        a[k] = e2[k] * y[k] + q[k] * nv[k]
    _nonlinear(arm, motor, dist, t + h / 2, a, u1, u2, lam, na)
    for k in range(6):
        b[k] = e2[k] * y[k] + q[k] * na[k]
    _nonlinear(arm, motor, dist, t + h / 2, b, u1, u2, lam, nb)
    for k in range(6):
        c[k] = e2[k] * a[k] + q[k] * (2 * nb[k] - nv[k])
    _nonlinear(arm, motor, dist, t + h, c, u1, u2, lam, nc)
    for k in range(6):
        out[k] = e[k] * y[k] + f1[k] * nv[k] + 2 * f2[k] * (na[k] + nb[k]) + f3[k] * nc[k]


@kernel
def advance_digital(row, held, st, x, coeffs, times, out, limits, goal, watch, first, block, tol,
                    bad, max_samples):  # fmt: skip
    """Run controller samples on ``x (8,)`` until ``block`` outputs, the end, or trouble.

    Parameters
    ----------
    row : plant.params.Row
    held : ndarray, shape (2,)
        The planner's force in effect (written here when the kernels compute it).
    st : ndarray of DIGITAL, shape (1,)
    x : ndarray, shape (8,)
        The state at sample ``st.k``, advanced in place.
    coeffs : tuple of ndarray, each shape (6,)
        ETDRK4's ``(e^{λh}, e^{λh/2}, Q, f1, f2, f3, λ)`` per plant component.
    times : ndarray, shape (M,)
        Receives the times of the recorded outputs.
    out : plant.params.Samples
        Receives, per output, the state, the force in effect, the distances and the clearance.
    limits : ndarray, shape (8,)
        A state beyond ``±limits`` (or not finite) is unhealthy.
    goal : plant.params.GoalRecord
    watch : ndarray of plant.kernels.watch.WATCH, shape (1,)
        Checked at every controller sample (:func:`plant.kernels.watch.at_step`).
    first : int
        The next output index.
    block : int
        Return once this many outputs are recorded.
    tol : float
        Time tolerance [s].
    bad : ndarray, shape (8,)
        Receives the unhealthy state (``x`` keeps the last healthy one).
    max_samples : int
        Return (as ``BLOCK``) after this many controller samples even if fewer outputs are
        recorded, so that one call takes a bounded time; calling again continues.

    Returns
    -------
    (event, next_output)
    """
    s, w = st[0], watch[0]
    dyn = row.dynamics
    arm, motor, dist, ctl = dyn.arm, dyn.motor, dyn.disturbance, dyn.controller
    m = first
    y = np.empty(6)
    y_new = np.empty(6)
    scratch = np.empty((7, 6))
    k0 = s.k
    while True:
        if m - first >= block or s.k - k0 >= max_samples:
            return BLOCK, m
        t = s.k * s.ts
        c = math.nan
        if t >= s.next_plan - tol or s.pending:
            if s.in_kernel:
                f1, f2, _, _, _, _, c = forces(row, x[0], x[1], t)
                held[0], held[1] = f1, f2
            elif not s.pending:
                s.pending = True
                return PLAN, m
            s.pending = False
            while s.next_plan <= t + tol and s.plan_period > 0.0:
                s.next_plan += s.plan_period
        if t >= s.next_out - tol or s.k == s.n_samples:
            times[m] = t
            out.state[m] = x
            m += 1
            while s.next_out <= t + tol:
                s.next_out += s.out_period
            if sample(row, goal, w, held, t, x, m - 1, out.d, out.clearance, out.force, tol):
                return STOP, m
        if s.k == s.n_samples:
            return END, m
        u1, u2, id1, id2, _, _, _, _, _, _, _, _ = control(ctl, x, held[0], held[1])
        if c != c:
            c = sense(row.sensor, row.obstacles, x[0], x[1], t)[4]
        if at_step(ctl.nominal_motor, goal, w, t, x, u1, u2, id1, id2, c):
            return STOP, m
        h = s.ts / s.substeps
        for k in range(6):
            y[k] = x[k]
        for j in range(s.substeps):
            etdrk4_step(arm, motor, dist, t + j * h, h, y, u1, u2, coeffs, scratch, y_new)
            y[:] = y_new
        s.calls += 4 * s.substeps
        healthy = True
        for k in range(6):
            bad[k] = y[k]
            if not abs(y[k]) <= limits[k]:
                healthy = False
        bad[6] = id1 + (x[6] - id1) * s.decay
        bad[7] = id2 + (x[7] - id2) * s.decay
        for k in range(6, 8):
            if not abs(bad[k]) <= limits[k]:
                healthy = False
        if not healthy:
            return UNHEALTHY, m
        x[:] = bad
        s.k += 1
