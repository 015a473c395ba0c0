"""Adaptive Rosenbrock integration of a batch of independent stiff systems, each on its own steps.

The closed loop of the RLED arm is stiff (the current loop near 8,000 1/s), small (8 states per
batch member), and every function of :mod:`plant` takes a leading batch axis. A batch integrated
by one of scipy's solvers shares one step size and one error norm: every member's kinks (the
fuzzy table's breakpoints, an obstacle entering the sonar range) then cut the step of all, and a
member's result depends on the others. Here each member keeps its own time and step size and
its own error control, while the evaluations stay vectorised: every call of the right-hand side
evaluates all members at once, each at its own time and state. A member's result is the one it
would have alone.

The scheme is RODAS4 (Hairer & Wanner, *Solving Ordinary Differential Equations II*, 2nd ed.,
Springer 1996, §IV.7: 6 stages, order 4 with an embedded order-3 estimate, L-stable and stiffly
accurate), in the form of Sandu et al., *Atmos. Environ.* 31 (1997) 3459–3472::

    G = I / (h γ₁) − J
    G k_i = f(t + α_i h, y + Σ_j a_ij k_j) + Σ_j (c_ij / h) k_j + h γ_i ∂f/∂t
    y₁ = y + Σ_i m_i k_i,      error estimate  Σ_i e_i k_i

``J`` and ``∂f/∂t`` are forward differences that cost a single call: the ``n`` perturbed states,
the unperturbed one and a time-shifted one are stacked as ``n + 2`` rows of the batch.

Step size per member: ``h ← h · min(6, max(0.2, 0.9 · err^(−1/4)))``, ``err`` the RMS of the error
estimate scaled by ``atol + rtol · max(|y₀|, |y₁|)``; no increase right after a rejection, a
tenfold cut after two in a row. Between steps, states are interpolated by the cubic Hermite
polynomial through both ends and their derivatives.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fuzzyrled._types import BoolArray, FloatArray

__all__ = [
    "RODAS4",
    "MemberRosenbrock",
    "StackedRadau",
    "Tableau",
    "jacobian_from_rows",
    "perturbed_rows",
]

Rhs = Callable[[FloatArray, FloatArray], FloatArray]
"""``f(t, y)``: ``y (R, B, n)`` and ``t (R, B)`` (a time per row and member); returns ``ẏ``."""

_FAC_MIN, _FAC_MAX, _FAC_REJECT, _SAFETY = 0.2, 6.0, 0.1, 0.9
_SQRT_EPS = 1.4901161193847656e-08


def perturbed_rows(y: FloatArray, extra: int = 0) -> tuple[FloatArray, FloatArray]:
    """Rows for a forward-difference Jacobian of ``B`` independent systems in one call.

    Parameters
    ----------
    y : ndarray, shape (B, n)
        The states.
    extra : int
        Unperturbed rows to append (e.g. one to shift in time for ``∂f/∂t``).

    Returns
    -------
    rows : ndarray, shape (n + 1 + extra, B, n)
        Row 0 is ``y``, row ``1 + k`` is ``y`` with component ``k`` of every member moved by
        ``dy``, the rest are ``y``.
    dy : ndarray, shape (B, n)
        The steps ``√eps · max(|y|, 1)``.

    Examples
    --------
    >>> rows, dy = perturbed_rows(np.array([[1.0, 2.0]]))
    >>> rows.shape, bool(rows[2, 0, 1] - rows[0, 0, 1] == dy[0, 1])
    ((3, 1, 2), True)
    """
    n = y.shape[-1]
    dy = _SQRT_EPS * np.maximum(np.abs(y), 1.0)
    rows = np.broadcast_to(y, (n + 1 + extra, *y.shape)).copy()
    idx = np.arange(n)
    rows[1 + idx, :, idx] += dy.T
    return rows, dy


def jacobian_from_rows(out: FloatArray, dy: FloatArray) -> FloatArray:
    """``∂f/∂y`` of every member, shape (B, n, n), from ``f`` at :func:`perturbed_rows`."""
    n = dy.shape[-1]
    with np.errstate(all="ignore"):
        jac: FloatArray = np.moveaxis((out[1 : n + 1] - out[0]) / dy.T[:, :, None], 0, -1)
    return jac


@dataclass(frozen=True, eq=False)
class Tableau:
    """Coefficients of an ``s``-stage Rosenbrock method (see the module docstring).

    Attributes
    ----------
    name : str
    a, c : ndarray, shape (s, s)
        Strictly lower triangular stage coefficients.
    m, e : ndarray, shape (s,)
        Weights of the solution and of the error estimate.
    alpha, gamma : ndarray, shape (s,)
        Stage times and the sums ``γ_i = Σ_j γ_ij`` multiplying ``h ∂f/∂t``.
    order : float
        Exponent of the step-size controller: the embedded order plus one.
    """

    name: str
    a: FloatArray
    c: FloatArray
    m: FloatArray
    e: FloatArray
    alpha: FloatArray
    gamma: FloatArray
    order: float

    @property
    def stages(self) -> int:
        """Number of stages ``s``."""
        return len(self.m)


def _lower(values: list[float], s: int) -> FloatArray:
    out = np.zeros((s, s))
    out[np.tril_indices(s, -1)] = values
    return out


_R4 = [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895]

RODAS4 = Tableau(
    name="RODAS4",
    a=_lower([1.544, 0.9466785280815826, 0.2557011698983284, 3.314825187068521,
              2.896124015972201, 0.9986419139977817, *_R4, *_R4, 1.0], 6),
    c=_lower([-5.6688, -2.430093356833875, -0.2063599157091915, -0.1073529058151375,
              -9.594562251023355, -20.47028614809616, 7.496443313967647, -10.24680431464352,
              -33.99990352819905, 11.7089089320616, 8.083246795921522, -7.981132988064893,
              -31.52159432874371, 16.31930543123136, -6.058818238834054], 6),
    m=np.array([*_R4, 1.0, 1.0]),
    e=np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
    alpha=np.array([0.0, 0.386, 0.21, 0.63, 1.0, 1.0]),
    gamma=np.array([0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0]),
    order=4.0,
)  # fmt: skip
"""RODAS4: 6 stages, order 4(3), L-stable, stiffly accurate."""


def _combine(coef: FloatArray, k: FloatArray) -> FloatArray:
    """``Σ_j coef_j k_j`` over the first axis, in a fixed order for every member.

    A reduction over the outer axis adds the terms one after the other, whatever the batch size
    (BLAS, which ``tensordot`` would call, may group them differently for another size): a
    member's result does not depend on the batch it is in.
    """
    out: FloatArray = (coef[:, None, None] * k).sum(axis=0)
    return out


class MemberRosenbrock:
    """Rosenbrock stepper for ``B`` independent systems of ``n`` states, each on its own steps.

    Parameters
    ----------
    fun : callable
        ``fun(t, y)``, ``y`` of shape ``(R, B, n)`` and ``t`` of shape ``(R, B)``; returns ``ẏ``
        of the shape of ``y``. Rows and members must be independent evaluations.
    t0 : float
        Start time of every member [s].
    y0 : ndarray, shape (B, n)
        Start states.
    rtol, atol : float
        Tolerances of each member's error control.
    first_step : float
        Initial step size [s] (the controller adapts it within a few steps).
    tableau : Tableau
        The scheme.

    Attributes
    ----------
    t, h : ndarray, shape (B,)
        Each member's time [s] and next step size [s].
    y, f : ndarray, shape (B, n)
        Each member's state and its derivative.
    t_old, y_old, f_old : ndarray
        The same at the start of each member's last accepted step (for :meth:`interpolate`).
    calls, attempts : int
        Calls of ``fun`` and lockstep attempts so far.
    steps, rejected : ndarray of int, shape (B,)
        Accepted and rejected steps per member.

    Examples
    --------
    Two members of ``ẏ = −λ (y − cos t)`` with λ = 10 and 10,000 (the second one stiff):

    >>> lam = np.array([10.0, 1e4])
    >>> def fun(t, y):
    ...     return -lam[:, None] * (y - np.cos(t)[..., None])
    >>> ros = MemberRosenbrock(fun, 0.0, np.ones((2, 1)), rtol=1e-8, atol=1e-10)
    >>> while (ros.t < 1.0).any():
    ...     _ = ros.step(np.ones(2), ros.t < 1.0)
    >>> exact = (lam**2 * np.cos(1) + lam * np.sin(1) + np.exp(-lam)) / (lam**2 + 1)
    >>> bool(np.all(np.abs(ros.y[:, 0] - exact) < 1e-7))
    True
    """

    def __init__(
        self,
        fun: Rhs,
        t0: float,
        y0: FloatArray,
        *,
        rtol: float,
        atol: float,
        first_step: float = 1e-5,
        tableau: Tableau = RODAS4,
    ) -> None:
        self.fun = fun
        self.tableau = tableau
        self.rtol, self.atol = float(rtol), float(atol)
        self.y = np.array(y0, dtype=float)
        self.batch, self.n = self.y.shape
        self.t = np.full(self.batch, float(t0))
        self.h = np.full(self.batch, float(first_step))
        self.steps = np.zeros(self.batch, dtype=int)
        self.rejected = np.zeros(self.batch, dtype=int)
        self.calls = self.attempts = 0
        self._reject_last = np.zeros(self.batch, dtype=bool)
        self._reject_more = np.zeros(self.batch, dtype=bool)
        self.f = np.zeros_like(self.y)
        self._jac = np.zeros((self.batch, self.n, self.n))
        self._f_t = np.zeros_like(self.y)
        self._linearise()
        self.t_old, self.y_old, self.f_old = self.t.copy(), self.y.copy(), self.f.copy()

    def _call(self, t: FloatArray, y: FloatArray) -> FloatArray:
        self.calls += 1
        return self.fun(t, y)

    def _linearise(self) -> None:
        """``f``, ``∂f/∂y`` and ``∂f/∂t`` of every member at its point, in one stacked call."""
        n = self.n
        rows, dy = perturbed_rows(self.y, extra=1)
        dt = _SQRT_EPS * np.maximum(np.abs(self.t), 1e-3)
        times = np.broadcast_to(self.t, (n + 2, self.batch)).copy()
        times[n + 1] += dt
        with np.errstate(all="ignore"):
            out = self._call(times, rows)
            self._f_t = (out[n + 1] - out[0]) / dt[:, None]
        self._jac = jacobian_from_rows(out, dy)  # jac[b, i, k] = ∂f_i/∂y_k of member b
        self.f = out[0]

    def relinearise(self) -> None:
        """Recompute ``f``, ``J`` and ``∂f/∂t`` (after the right-hand side changed)."""
        self._linearise()

    def step(self, t_bound: FloatArray, active: BoolArray) -> BoolArray:
        """One attempt for every active member: each accepts its step or shrinks it.

        Parameters
        ----------
        t_bound : ndarray, shape (B,)
            No member steps past its bound [s].
        active : ndarray of bool, shape (B,)
            Members to advance; the others keep their state.

        Returns
        -------
        ndarray of bool, shape (B,)
            Members whose step was accepted (their ``t_old``, ``y_old``, ``f_old`` now hold the
            step's start). A member whose step size fell below round-off is not accepted and
            is left with ``h = 0``: :attr:`stalled` reports it.
        """
        tab = self.tableau
        self.attempts += 1
        room = t_bound - self.t
        h = np.where(active, np.minimum(self.h, room), 1.0)
        tiny = 16 * np.spacing(np.maximum(np.abs(self.t), 1.0))
        live = active & (h > tiny)
        h = np.where(live, h, 1.0)
        with np.errstate(all="ignore"):
            k, y1 = self._stages(h, tab)
            err_vec = _combine(tab.e, k)
            scale = self.atol + self.rtol * np.maximum(np.abs(self.y), np.abs(y1))
            err = np.sqrt(np.mean((err_vec / scale) ** 2, axis=-1))
            err = np.where(np.isfinite(err) & np.isfinite(y1).all(axis=-1), err, 1e10)
            err = np.maximum(err, 1e-10)
            fac = np.minimum(_FAC_MAX, np.maximum(_FAC_MIN, _SAFETY * err ** (-1.0 / tab.order)))
        accept = live & (err <= 1.0)
        reject = live & ~accept
        # step sizes: no growth right after a rejection, a tenfold cut after two in a row
        grown = h * np.where(self._reject_last, np.minimum(fac, 1.0), fac)
        shrunk = h * np.where(self._reject_more, _FAC_REJECT, fac)
        self.h = np.where(accept, grown, np.where(reject, shrunk, self.h))
        self.h = np.where(active & ~live, 0.0, self.h)
        self._reject_more = np.where(reject, self._reject_last, self._reject_more & ~accept)
        self._reject_last = np.where(reject, True, self._reject_last & ~accept)
        self.rejected += reject
        self.steps += accept
        if accept.any():
            self.t_old = np.where(accept, self.t, self.t_old)
            self.y_old = np.where(accept[:, None], self.y, self.y_old)
            self.f_old = np.where(accept[:, None], self.f, self.f_old)
            at_bound = accept & (h >= room)
            self.t = np.where(at_bound, t_bound, np.where(accept, self.t + h, self.t))
            self.y = np.where(accept[:, None], y1, self.y)
            self._linearise()
        return accept

    @property
    def stalled(self) -> BoolArray:
        """Members whose step size fell below round-off."""
        stalled: BoolArray = self.h <= 0.0
        return stalled

    def _stages(self, h: FloatArray, tab: Tableau) -> tuple[FloatArray, FloatArray]:
        y0, hc = self.y, h[:, None]
        g_inv = np.linalg.inv(np.eye(self.n) / (h * tab.gamma[0])[:, None, None] - self._jac)
        k = np.empty((tab.stages, *y0.shape))
        f = self.f
        for i in range(tab.stages):
            if i > 0:
                yi = y0 + _combine(tab.a[i, :i], k[:i])
                f = self._call((self.t + tab.alpha[i] * h)[None], yi[None])[0]
            rhs = f + _combine(tab.c[i, :i], k[:i]) / hc + (hc * tab.gamma[i]) * self._f_t
            k[i] = (g_inv * rhs[:, None, :]).sum(axis=-1)
        y1 = y0 + _combine(tab.m, k)
        return k, y1

    def interpolate(self, members: np.ndarray, times: FloatArray) -> FloatArray:
        """States of ``members (K,)`` at ``times (K,)`` within their last step, shape (K, n).

        Cubic Hermite interpolation through both ends of the step and their derivatives.
        """
        t0, t1 = self.t_old[members], self.t[members]
        y0, y1 = self.y_old[members], self.y[members]
        f0, f1 = self.f_old[members], self.f[members]
        h = (t1 - t0)[:, None]
        s = np.where(h > 0, (times[:, None] - t0[:, None]) / np.where(h > 0, h, 1.0), 1.0)
        s2, s3 = s * s, s * s * s
        out: FloatArray = (
            (2 * s3 - 3 * s2 + 1) * y0
            + (s3 - 2 * s2 + s) * h * f0
            + (-2 * s3 + 3 * s2) * y1
            + (s3 - s2) * h * f1
        )
        return out


# ------------------------------------------------------------------ Radau IIA, stages stacked

_S6 = 6.0**0.5
_RADAU_C = np.array([(4.0 - _S6) / 10.0, (4.0 + _S6) / 10.0, 1.0])
_RADAU_A = np.array([
    [(88.0 - 7.0 * _S6) / 360.0, (296.0 - 169.0 * _S6) / 1800.0, (-2.0 + 3.0 * _S6) / 225.0],
    [(296.0 + 169.0 * _S6) / 1800.0, (88.0 + 7.0 * _S6) / 360.0, (-2.0 - 3.0 * _S6) / 225.0],
    [(16.0 - _S6) / 36.0, (16.0 + _S6) / 36.0, 1.0 / 9.0],
])  # fmt: skip
_RADAU_E = np.array([-13.0 - 7.0 * _S6, -13.0 + 7.0 * _S6, -1.0]) / 3.0
_MU_REAL = 3.0 + 3.0 ** (2.0 / 3.0) - 3.0 ** (1.0 / 3.0)  # the real eigenvalue of A⁻¹
_RADAU_P = np.linalg.inv(np.array([_RADAU_C, _RADAU_C**2, _RADAU_C**3]))
"""Collocation polynomial ``y₀ + Σ_k Q_k x^k`` through the stages: ``Q = Zᵀ P``."""
_NEWTON_MAXITER = 6


class StackedRadau:
    """Radau IIA of order 5 whose three stages are evaluated in one stacked call.

    The scheme and its step-size control are Hairer & Wanner's RADAU5 (*Solving ODEs II*,
    §IV.8; as in :class:`scipy.integrate.Radau`): three collocation stages at
    ``c = ((4 − √6)/10, (4 + √6)/10, 1)`` solved by simplified Newton iterations with a frozen
    Jacobian, an embedded third-order error estimate filtered through ``(μ/h − J)⁻¹``, and a
    predictive step-size controller. What differs is the cost model of this package, where a call
    costs about the same for one row or thirty: every Newton iteration evaluates the three stages
    as three rows of one call, the derivative at the new point rides along as a fourth row of
    the next step's first iteration, and the Jacobian of the ``B`` independent members (block
    diagonal) is one call of ``n + 1`` stacked rows. Members share one step size; the error and
    the Newton increments are measured per member and the worst member decides.

    The interface is the part of :class:`scipy.integrate.OdeSolver` the simulator uses:
    :meth:`step`, ``t``, ``y`` (flattened ``(B·n,)``), ``status``, ``message``, ``step_size``,
    :meth:`dense_output`.

    Parameters
    ----------
    fun : callable
        ``fun(t, y)`` with ``y`` of shape ``(R, B, n)`` and ``t`` of shape ``(R, 1)``.
    t0, t_bound : float
        Start and end [s].
    y0 : ndarray, shape (B, n)
    rtol, atol : float
    first_step : float, optional

    Examples
    --------
    >>> lam = np.array([[-1.0], [-1e4]])
    >>> def fun(t, y):
    ...     return lam * (y - np.cos(t)[..., None])
    >>> ros = StackedRadau(fun, 0.0, np.ones((2, 1)), 1.0, rtol=1e-8, atol=1e-10)
    >>> while ros.status == "running":
    ...     ros.step()
    >>> exact = (lam[:, 0]**2 * np.cos(1) - lam[:, 0] * np.sin(1)
    ...          + np.exp(lam[:, 0])) / (lam[:, 0]**2 + 1)
    >>> bool(np.all(np.abs(ros.y - exact) < 1e-8))
    True
    """

    def __init__(
        self,
        fun: Rhs,
        t0: float,
        y0: FloatArray,
        t_bound: float,
        *,
        rtol: float,
        atol: float,
        first_step: float | None = None,
    ) -> None:
        self.fun = fun
        self.rtol, self.atol = float(rtol), float(atol)
        self.t, self.t_bound = float(t0), float(t_bound)
        self._y = np.array(y0, dtype=float)
        self.batch, self.n = self._y.shape
        self.calls = 0
        self.status = "running"
        self.message = ""
        self.step_size: float | None = None
        self.newton_tol = max(10 * np.finfo(float).eps / self.rtol, min(0.03, self.rtol**0.5))
        self._f: FloatArray | None = None
        self._jac = np.zeros((self.batch, self.n, self.n))
        self._jac_current = False
        self._linearise()
        self.h = min(1e-5 if first_step is None else float(first_step), self.t_bound - self.t)
        self._h_old: float | None = None
        self._err_old: float | None = None
        self._inverse: tuple[float, FloatArray, FloatArray] | None = None
        self._q: FloatArray | None = None  # collocation polynomial of the last step, (3, B, n)
        self._t_old = self.t
        self._y_old = self._y.copy()

    @property
    def y(self) -> FloatArray:
        """Current states, flattened ``(B·n,)``."""
        out: FloatArray = self._y.reshape(-1)
        return out

    def _call(self, t: FloatArray, rows: FloatArray) -> FloatArray:
        self.calls += 1
        with np.errstate(all="ignore"):
            return self.fun(t[:, None], rows)

    def _linearise(self, f0: FloatArray | None = None) -> None:
        """``f`` and the block-diagonal ``∂f/∂y`` at the current point, in one stacked call."""
        rows, dy = perturbed_rows(self._y)
        out = self._call(np.full(self.n + 1, self.t), rows)
        self._f = out[0] if f0 is None else f0
        self._jac = jacobian_from_rows(out, dy)
        self._jac_current = True
        self._inverse = None

    def _matrices(self, h: float) -> tuple[FloatArray, FloatArray]:
        """``(I − h A⊗J)⁻¹`` (B, 3n, 3n) and ``(μ/h − J)⁻¹`` (B, n, n), kept while h and J are."""
        if self._inverse is None or self._inverse[0] != h:
            n = self.n
            big = np.eye(3 * n) - h * np.einsum("ij,bkl->bikjl", _RADAU_A, self._jac).reshape(
                self.batch, 3 * n, 3 * n
            )
            real = (_MU_REAL / h) * np.eye(n) - self._jac
            big_inv: FloatArray = np.linalg.inv(big)
            real_inv: FloatArray = np.asarray(np.linalg.inv(real), dtype=float)
            self._inverse = (h, big_inv, real_inv)
        return self._inverse[1], self._inverse[2]

    def _norm(self, v: FloatArray, scale: FloatArray) -> float:
        """The worst member's RMS of ``v / scale`` (``v`` of shape (..., B, n))."""
        axes = tuple(i for i in range(v.ndim) if i != v.ndim - 2)
        per = np.sqrt(np.mean((v / scale) ** 2, axis=axes))
        worst = float(np.max(per))
        return worst if np.isfinite(worst) else math.inf

    def _newton(
        self, h: float, z: FloatArray, need_f: bool
    ) -> tuple[bool, int, FloatArray, float | None]:
        """Simplified Newton iterations for the stage increments ``z (3, B, n)``."""
        y0, big = self._y, self._matrices(h)[0]
        times = self.t + _RADAU_C * h
        scale = self.atol + np.abs(y0) * self.rtol
        rate: float | None = None
        old: float | None = None
        for k in range(_NEWTON_MAXITER):
            rows = y0 + z
            if need_f:  # the derivative at the step's start rides along
                out = self._call(np.append(times, self.t), np.concatenate([rows, y0[None]]))
                self._f, need_f = out[3], False
                f = out[:3]
            else:
                f = self._call(times, rows)
            if not np.all(np.isfinite(f)):
                return False, k + 1, z, rate
            residual = h * np.einsum("ij,jbn->ibn", _RADAU_A, f) - z  # (3, B, n)
            flat = np.moveaxis(residual, 0, 1).reshape(self.batch, 3 * self.n)
            step = (big * flat[:, None, :]).sum(axis=-1).reshape(self.batch, 3, self.n)
            dz = np.moveaxis(step, 1, 0)
            norm = self._norm(dz, scale)
            if old is not None:
                rate = norm / old
                if rate >= 1 or rate ** (_NEWTON_MAXITER - k) / (1 - rate) * norm > self.newton_tol:
                    return False, k + 1, z, rate
            z = z + dz
            if norm == 0 or (rate is not None and rate / (1 - rate) * norm < self.newton_tol):
                return True, k + 1, z, rate
            old = norm
        return False, _NEWTON_MAXITER, z, rate

    def _factor(self, h: float, err: float) -> float:
        if self._err_old is None or self._h_old is None or err == 0:
            multiplier = 1.0
        else:
            multiplier = h / self._h_old * (self._err_old / err) ** 0.25
        return min(1.0, multiplier) * err**-0.25 if err > 0 else math.inf

    def step(self) -> None:
        """Advance by one accepted step (or set ``status`` to ``"failed"``)."""
        t, y0 = self.t, self._y
        h = min(self.h, self.t_bound - t)
        need_f = self._f is None
        rejected = False
        while True:
            if h < 16 * np.spacing(max(abs(t), 1.0)):
                self.status, self.message = "failed", f"step size {h:.3g} s below round-off"
                return
            if self._q is None or self._h_old is None:
                z = np.zeros((3, *y0.shape))
            else:  # extrapolate the last step's collocation polynomial
                x = (t + h * _RADAU_C - self._t_old) / self._h_old
                z = np.einsum("kbn,kc->cbn", self._q, np.array([x, x**2, x**3])) + self._y_old - y0
            converged, n_iter, z, rate = self._newton(h, z, need_f)
            need_f = self._f is None
            if not converged:
                if not self._jac_current:
                    self._linearise(self._f)
                else:
                    h *= 0.5
                    self._inverse = None
                continue
            assert self._f is not None
            real = self._matrices(h)[1]
            y1 = y0 + z[2]
            ze = np.einsum("k,kbn->bn", _RADAU_E, z) / h
            error = np.einsum("bij,bj->bi", real, self._f + ze)
            scale = self.atol + np.maximum(np.abs(y0), np.abs(y1)) * self.rtol
            err = self._norm(error[None], scale)
            safety = 0.9 * (2 * _NEWTON_MAXITER + 1) / (2 * _NEWTON_MAXITER + n_iter)
            if rejected and err > 1:  # a second estimate, better for stiff components
                f_e = self._call(np.array([t]), (y0 + error)[None])[0]
                error = np.einsum("bij,bj->bi", real, f_e + ze)
                err = self._norm(error[None], scale)
            if err <= 1:
                break
            h *= max(0.2, safety * self._factor(h, err))
            self._inverse = None
            rejected = True
        recompute_jac = n_iter > 2 and rate is not None and rate > 1e-3
        factor = min(10.0, safety * self._factor(h, err))
        if not recompute_jac and factor < 1.2:
            factor = 1.0
        self._h_old, self._err_old = h, err
        self._t_old, self._y_old = t, y0
        self._q = np.einsum("kbn,kj->jbn", z, _RADAU_P)
        self.t = t + h if h < self.t_bound - t else self.t_bound
        self._y = y1
        self.step_size = h
        self.h = h * factor
        if recompute_jac:
            self._linearise()
        else:
            self._jac_current = False
            self._f = None  # computed with the next step's first Newton iteration
        if self.t >= self.t_bound:
            self.status = "finished"

    def dense_output(self) -> Callable[[npt.ArrayLike], FloatArray]:
        """The last step's collocation polynomial: ``sol(t)`` of shape (B·n,) or (B·n, K)."""
        if self._q is None or self._h_old is None:
            raise RuntimeError("no step taken yet")
        q, t_old, h, y_old = self._q, self._t_old, self._h_old, self._y_old

        def sol(t: npt.ArrayLike) -> FloatArray:
            tt = np.asarray(t, dtype=float)
            x = ((tt - t_old) / h).reshape(-1)
            vals = np.einsum("kbn,kc->cbn", q, np.array([x, x**2, x**3])) + y_old
            flat = vals.reshape(len(x), -1).T
            out: FloatArray = flat[:, 0] if tt.ndim == 0 else flat
            return out

        return sol
