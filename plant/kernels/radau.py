"""RADAU5 for the closed loop of one row: step, dense output, and many steps per call.

Radau IIA of order 5 (Hairer & Wanner, *Solving Ordinary Differential Equations II*, §IV.8; the
scheme and step-size control of :class:`scipy.integrate.Radau`): three collocation stages at
``c = ((4 − √6)/10, (4 + √6)/10, 1)`` solved by simplified Newton iterations with a frozen
forward-difference Jacobian, an embedded third-order error estimate filtered through
``(μ/h − J)⁻¹``, and a predictive step-size controller. The solver's scalars live in one record
of dtype :data:`SOLVER` (a one-element structured array, changed in place), its arrays in a
:class:`plant.params.RadauWork`. The right-hand side is :func:`plant.kernels.loop.rates` of the
row's ``dyn`` (:class:`plant.params.Dynamics`) with the planner's force from ``source``: the
row (its planner evaluated at each state) or None (the force ``held (2,)``, a sampled planner).
"""

from __future__ import annotations

import math

import numpy as np

from fuzzyrled.jit import inline_kernel, kernel
from plant.kernels.loop import rates

_S6 = 6.0**0.5
C = np.array([(4.0 - _S6) / 10.0, (4.0 + _S6) / 10.0, 1.0])
"""Stage abscissae."""
A = np.array([
    [(88.0 - 7.0 * _S6) / 360.0, (296.0 - 169.0 * _S6) / 1800.0, (-2.0 + 3.0 * _S6) / 225.0],
    [(296.0 + 169.0 * _S6) / 1800.0, (88.0 + 7.0 * _S6) / 360.0, (-2.0 - 3.0 * _S6) / 225.0],
    [(16.0 - _S6) / 36.0, (16.0 + _S6) / 36.0, 1.0 / 9.0],
])  # fmt: skip
"""The Butcher matrix."""
E = np.array([-13.0 - 7.0 * _S6, -13.0 + 7.0 * _S6, -1.0]) / 3.0
"""Weights of the embedded error estimate."""
MU_REAL = 3.0 + 3.0 ** (2.0 / 3.0) - 3.0 ** (1.0 / 3.0)
"""The real eigenvalue of ``A⁻¹``."""
P = np.linalg.inv(np.array([C, C**2, C**3]))
"""Collocation polynomial ``y₀ + Σ_k Q_k x^k`` through the stages: ``Q = Zᵀ P``."""
MU_COMPLEX = 3.0 + 0.5 * (3.0 ** (1.0 / 3.0) - 3.0 ** (2.0 / 3.0)) - 0.5j * (
    3.0 ** (5.0 / 6.0) + 3.0 ** (7.0 / 6.0)
)
"""The complex eigenvalue of ``A⁻¹`` (with its conjugate)."""
_EIGEN = np.linalg.eig(np.linalg.inv(A))
_ORDER = np.argsort(_EIGEN[0].imag)  # α − iβ, μ_r, α + iβ
T = np.empty((3, 3))
"""``A⁻¹ = T diag(μ_r, [[α, β], [−β, α]]) T⁻¹`` (Hairer & Wanner §IV.8): in the eigenbasis of
``A⁻¹`` the stages decouple into a real system and a complex one (``μ_c = α − iβ``) of the
state's size."""
_REAL_VECTOR = _EIGEN[1][:, _ORDER[1]].real
_COMPLEX_VECTOR = _EIGEN[1][:, _ORDER[2]]  # of α + iβ: its real and imaginary parts
T[:, 0] = _REAL_VECTOR / _REAL_VECTOR[2]
_COMPLEX_VECTOR = _COMPLEX_VECTOR / _COMPLEX_VECTOR[2]
T[:, 1], T[:, 2] = _COMPLEX_VECTOR.real, _COMPLEX_VECTOR.imag
TI = np.linalg.inv(T)
TI_COMPLEX = TI[1] + 1j * TI[2]
MAXITER = 6
# The small helpers (a right-hand-side call, the LU decompositions and solves, the norm, the
# dense output, the step-size factor) are inlined into the step: the same arithmetic, without a
# call's overhead per use (a few per Newton iteration); 4-8 % of a 1 kHz sampled planner's run.
_SQRT_EPS = 1.4901161193847656e-08

SOLVER = np.dtype([
    ("t", "f8"), ("t_bound", "f8"), ("h", "f8"), ("h_old", "f8"), ("err_old", "f8"),
    ("inverted_at", "f8"), ("t_old", "f8"), ("has_f", "b1"), ("jac_current", "b1"),
    ("has_q", "b1"), ("rtol", "f8"), ("atol", "f8"), ("newton_tol", "f8"), ("calls", "i8"),
    ("step", "f8"), ("status", "i8"), ("steps", "i8"), ("rejected", "i8"), ("jacobians", "i8"),
    ("factorisations", "i8"), ("fresh", "b1"), ("h_restart", "f8"), ("err_restart", "f8"),
    ("spare_at", "f8"), ("slot", "i8"),
])  # fmt: skip
"""The solver's scalars: time, end, next and last step sizes, the last error, the step size the
inverses were made for (NaN: none), the last step's start, flags (f at ``y`` known, Jacobian
current, a collocation polynomial exists), tolerances, right-hand-side calls (a stacked call
counts once), the last accepted step and the status (:data:`RUNNING`, ...); counts of accepted
and rejected steps, Jacobians and matrix inversions; whether the solver was just restarted (a
planner sample), the size of the first step accepted after the last restart and its error
estimate (where :mod:`plant.kernels.advance` begins the next restart); the step size the
spare LU decompositions were made for and which slot of ``work``'s holds the current ones."""
RUNNING, FINISHED, FAILED = 0, 1, 2


def new_solver(t0: float, t_bound: float, rtol: float, atol: float) -> np.ndarray:
    """A fresh :data:`SOLVER` record (a one-element array) for a run from ``t0`` to ``t_bound``."""
    st = np.zeros(1, dtype=SOLVER)
    s = st[0]
    s["t"], s["t_bound"], s["t_old"] = t0, t_bound, t0
    s["h_old"] = s["err_old"] = s["inverted_at"] = math.nan
    s["rtol"], s["atol"] = rtol, atol
    s["newton_tol"] = max(10 * np.finfo(float).eps / rtol, min(0.03, rtol**0.5))
    s["h_restart"] = s["err_restart"] = s["spare_at"] = math.nan
    return st


@inline_kernel
def _call(dyn, source, held, s, times, states, out):
    s.calls += 1
    rates(dyn, source, held, times, states, out)


@kernel
def linearise(dyn, source, held, s, y, work):
    """``f`` (unless known) and ``∂f/∂y`` by forward differences, in one stacked call."""
    n = y.shape[0]
    states = np.empty((n + 1, n))
    dy = np.empty(n)
    for k in range(n):
        dy[k] = _SQRT_EPS * max(abs(y[k]), 1.0)
    for r in range(n + 1):
        states[r] = y
    for k in range(n):
        states[1 + k, k] += dy[k]
    times = np.full(n + 1, s.t)
    out = np.empty((n + 1, n))
    _call(dyn, source, held, s, times, states, out)
    if not s.has_f:
        work.f[:] = out[0]
        s.has_f = True
    for i in range(n):
        for k in range(n):
            work.jac[i, k] = (out[1 + k, i] - out[0, i]) / dy[k]
    s.jac_current = True
    s.jacobians += 1
    s.inverted_at = s.spare_at = math.nan


@inline_kernel
def lu_factor(a, pivots):
    """LU decomposition of ``a (n, n)`` in place, with partial pivoting (as LAPACK's getrf).

    Row ``k`` is swapped with row ``pivots[k]``; real or complex matrices. Returns False for a
    singular matrix (the Newton iteration then fails and the step is cut).
    """
    n = a.shape[0]
    for col in range(n):
        pivot, best = col, abs(a[col, col])
        for r in range(col + 1, n):
            if abs(a[r, col]) > best:
                pivot, best = r, abs(a[r, col])
        pivots[col] = pivot
        if not best > 0.0:
            return False
        if pivot != col:
            for c in range(n):
                a[col, c], a[pivot, c] = a[pivot, c], a[col, c]
        d = a[col, col]
        for r in range(col + 1, n):
            a[r, col] /= d
            factor = a[r, col]
            if factor != 0.0:
                for c in range(col + 1, n):
                    a[r, c] -= factor * a[col, c]
    return True


@inline_kernel
def lu_solve(lu, pivots, b, out):
    """``out = a⁻¹ b`` from :func:`lu_factor`'s ``lu`` and ``pivots`` (``b`` is not changed)."""
    n = lu.shape[0]
    for k in range(n):
        out[k] = b[k]
    for k in range(n):  # the row swaps, in order
        p = pivots[k]
        if p != k:
            out[k], out[p] = out[p], out[k]
    for r in range(n):  # L y = P b, unit diagonal
        acc = out[r]
        for c in range(r):
            acc -= lu[r, c] * out[c]
        out[r] = acc
    for r in range(n - 1, -1, -1):  # U x = y
        acc = out[r]
        for c in range(r + 1, n):
            acc -= lu[r, c] * out[c]
        out[r] = acc / lu[r, r]


@inline_kernel
def _matrices(s, work, h):
    """LU decompositions of ``μ_r/h − J`` and ``μ_c/h − J`` for step size ``h``, in slot ``s.slot``.

    Kept while ``h`` stays within a relative 1e-9 of the size they were made for: a step cut
    to an interval's end (a planner sample) differs from the last one by rounding only, and the
    simplified Newton iteration does not need the matrices exact. The decompositions for the
    size before stay in the other slot (until the Jacobian changes): a sampled planner's
    intervals take the same two step sizes again and again (:mod:`plant.kernels.advance`), so
    most of its steps find theirs (1 kHz: 36k -> 6k decompositions).
    """
    if abs(s.inverted_at - h) <= 1e-9 * h:
        return
    s.slot = 1 - s.slot
    if abs(s.spare_at - h) <= 1e-9 * h:  # the other slot's
        s.spare_at, s.inverted_at = s.inverted_at, s.spare_at
        return
    s.spare_at = s.inverted_at
    jac, real, cplx = work.jac, work.real_lu[s.slot], work.complex_lu[s.slot]
    n = jac.shape[0]
    mu_r, mu_c = MU_REAL / h, MU_COMPLEX / h
    for k in range(n):
        for m in range(n):
            real[k, m] = (mu_r if k == m else 0.0) - jac[k, m]
            cplx[k, m] = (mu_c if k == m else 0.0) - jac[k, m]
    ok = lu_factor(real, work.real_pivots[s.slot]) and lu_factor(cplx, work.complex_pivots[s.slot])
    if not ok:  # singular: NaN solutions make the Newton iteration fail and the step shrink
        real[:, :] = math.nan
    s.factorisations += 1
    s.inverted_at = h


@inline_kernel
def _rms(v, scale):
    """RMS of ``v (m, n) / scale (n,)`` over every entry; inf if it is not finite."""
    total = 0.0
    m, n = v.shape
    for i in range(m):
        for k in range(n):
            w = v[i, k] / scale[k]
            total += w * w
    out = math.sqrt(total / (m * n))
    return out if math.isfinite(out) else math.inf


@kernel
def _newton(dyn, source, held, s, h, y0, z, need_f, work):
    """Simplified Newton iterations on ``z (3, n)``; returns (converged, iterations, rate).

    In the eigenbasis of ``A⁻¹`` (``W = T⁻¹ Z``): one real and one complex linear system of
    the state's size per iteration (Hairer & Wanner §IV.8, as :class:`scipy.integrate.Radau`).
    """
    n = y0.shape[0]
    t = s.t
    sc, times = work.scratch, work.times  # rows 0-15 are this function's
    scale, states, out, w, dw, f_real = sc[0], sc[1:5], sc[5:9], sc[9:12], sc[12:15], sc[15]
    f_cplx, d_cplx = work.complex_scratch[0], work.complex_scratch[1]
    for k in range(n):
        scale[k] = s.atol + abs(y0[k]) * s.rtol
    for i in range(3):
        times[i] = t + C[i] * h
    times[3] = t
    mu_r, mu_c = MU_REAL / h, MU_COMPLEX / h
    for i in range(3):
        for k in range(n):
            w[i, k] = TI[i, 0] * z[0, k] + TI[i, 1] * z[1, k] + TI[i, 2] * z[2, k]
    rate = math.nan
    old = math.nan
    for it in range(MAXITER):
        for i in range(3):
            for k in range(n):
                states[i, k] = y0[k] + z[i, k]
        if need_f:  # f at the step's start rides along as a fourth row
            states[3] = y0
            _call(dyn, source, held, s, times, states, out)
            work.f[:] = out[3]
            s.has_f = True
            need_f = False
        else:
            _call(dyn, source, held, s, times[:3], states[:3], out[:3])
        for i in range(3):
            for k in range(n):
                if not math.isfinite(out[i, k]):
                    return False, it + 1, rate
        for k in range(n):
            f_real[k] = TI[0, 0] * out[0, k] + TI[0, 1] * out[1, k] + TI[0, 2] * out[2, k]
            f_real[k] -= mu_r * w[0, k]
            fc = TI_COMPLEX[0] * out[0, k] + TI_COMPLEX[1] * out[1, k] + TI_COMPLEX[2] * out[2, k]
            f_cplx[k] = fc - mu_c * (w[1, k] + 1j * w[2, k])
        lu_solve(work.real_lu[s.slot], work.real_pivots[s.slot], f_real, dw[0])
        lu_solve(work.complex_lu[s.slot], work.complex_pivots[s.slot], f_cplx, d_cplx)
        for k in range(n):
            dw[1, k], dw[2, k] = d_cplx[k].real, d_cplx[k].imag
        norm = _rms(dw, scale)
        if old == old:
            rate = norm / old
            if rate >= 1.0 or rate ** (MAXITER - it) / (1.0 - rate) * norm > s.newton_tol:
                return False, it + 1, rate
        for i in range(3):
            for k in range(n):
                w[i, k] += dw[i, k]
        for i in range(3):
            for k in range(n):
                z[i, k] = T[i, 0] * w[0, k] + T[i, 1] * w[1, k] + T[i, 2] * w[2, k]
        if norm == 0.0 or (rate == rate and rate / (1.0 - rate) * norm < s.newton_tol):
            return True, it + 1, rate
        old = norm
    return False, MAXITER, rate


@inline_kernel
def collocation(work, x, out):
    """The last step's collocation polynomial ``y_old + Σ_k q_k x^k`` at ``x`` (step units)."""
    q, y_old = work.q, work.y_old
    x2, x3 = x * x, math.pow(x, 3.0)
    for k in range(y_old.shape[0]):
        out[k] = q[0, k] * x + q[1, k] * x2 + q[2, k] * x3 + y_old[k]


@inline_kernel
def _factor(s, h, err):
    if s.err_old != s.err_old or s.h_old != s.h_old or err == 0.0:
        multiplier = 1.0
    else:
        multiplier = h / s.h_old * (s.err_old / err) ** 0.25
    return min(1.0, multiplier) * err**-0.25 if err > 0.0 else math.inf


@kernel
def step(dyn, source, held, s, y, work):
    """One accepted RADAU5 step of ``y (n,)`` in place (or ``s.status = FAILED``)."""
    n = y.shape[0]
    t = s.t
    h = min(s.h, s.t_bound - t)
    need_f = not s.has_f
    rejected = False
    sc = work.scratch  # rows 16-26 are this function's
    z, y0, y1, g, error = sc[16:19], sc[19], sc[20], sc[21], sc[22:23]
    scale, ze, state, f_e, tt = sc[23], sc[24], sc[25:26], sc[26:27], work.times[:1]
    y0[:] = y
    n_iter = 0
    rate = math.nan
    err = 0.0
    safety = 0.0
    while True:
        if h < 16.0 * np.spacing(max(abs(t), 1.0)):
            s.status = FAILED
            s.step = h
            return
        if not s.has_q or s.h_old != s.h_old:
            z[:, :] = 0.0
        else:  # the previous step's polynomial extrapolated
            for c in range(3):
                collocation(work, (t + h * C[c] - s.t_old) / s.h_old, z[c])
                for k in range(n):
                    z[c, k] -= y0[k]
        _matrices(s, work, h)
        converged, n_iter, rate = _newton(dyn, source, held, s, h, y0, z, need_f, work)
        need_f = not s.has_f
        if not converged:
            if not s.jac_current:
                linearise(dyn, source, held, s, y0, work)
            else:
                h *= 0.5
                s.inverted_at = math.nan
            continue
        _matrices(s, work, h)
        f = work.f
        for k in range(n):
            y1[k] = y0[k] + z[2, k]
            ze[k] = (E[0] * z[0, k] + E[1] * z[1, k] + E[2] * z[2, k]) / h
            g[k] = f[k] + ze[k]
            scale[k] = s.atol + max(abs(y0[k]), abs(y1[k])) * s.rtol
        lu_solve(work.real_lu[s.slot], work.real_pivots[s.slot], g, error[0])
        err = _rms(error, scale)
        safety = 0.9 * (2 * MAXITER + 1) / (2 * MAXITER + n_iter)
        if rejected and err > 1.0:
            for k in range(n):
                state[0, k] = y0[k] + error[0, k]
            tt[0] = t
            _call(dyn, source, held, s, tt, state, f_e)
            for k in range(n):
                g[k] = f_e[0, k] + ze[k]
            lu_solve(work.real_lu[s.slot], work.real_pivots[s.slot], g, error[0])
            err = _rms(error, scale)
        if err <= 1.0:
            break
        h *= max(0.2, safety * _factor(s, h, err))
        s.inverted_at = math.nan
        s.rejected += 1
        rejected = True
    recompute = n_iter > 2 and rate == rate and rate > 1e-3
    factor = min(10.0, safety * _factor(s, h, err))
    if not recompute and factor < 1.2:
        factor = 1.0
    s.h_old, s.err_old = h, err
    s.t_old = t
    work.y_old[:] = y0
    for j in range(3):
        for k in range(n):
            work.q[j, k] = z[0, k] * P[0, j] + z[1, k] * P[1, j] + z[2, k] * P[2, j]
    s.has_q = True
    s.steps += 1
    if s.fresh:  # the step a restart's transient allowed: where the next restart begins
        s.h_restart, s.err_restart, s.fresh = h, err, False
    s.t = t + h if h < s.t_bound - t else s.t_bound
    y[:] = y1
    s.step = h
    s.h = h * factor
    s.has_f = False
    if recompute:
        linearise(dyn, source, held, s, y, work)
    else:
        s.jac_current = False
    if s.t >= s.t_bound:
        s.status = FINISHED
