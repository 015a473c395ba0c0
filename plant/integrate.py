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

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fuzzyrled._types import BoolArray, FloatArray

__all__ = ["RODAS4", "MemberRosenbrock", "Tableau"]

Rhs = Callable[[FloatArray, FloatArray], FloatArray]
"""``f(t, y)``: ``y (R, B, n)`` and ``t (R, B)`` (a time per row and member); returns ``ẏ``."""

_FAC_MIN, _FAC_MAX, _FAC_REJECT, _SAFETY = 0.2, 6.0, 0.1, 0.9
_SQRT_EPS = 1.4901161193847656e-08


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
        n, y = self.n, self.y
        dy = _SQRT_EPS * np.maximum(np.abs(y), 1.0)
        dt = _SQRT_EPS * np.maximum(np.abs(self.t), 1e-3)
        rows = np.broadcast_to(y, (n + 2, *y.shape)).copy()
        idx = np.arange(n)
        rows[1 + idx, :, idx] += dy.T
        times = np.broadcast_to(self.t, (n + 2, self.batch)).copy()
        times[n + 1] += dt
        with np.errstate(all="ignore"):
            out = self._call(times, rows)
            f0 = out[0]
            # jac[b, i, k] = ∂f_i/∂y_k of member b
            self._jac = np.moveaxis((out[1 : n + 1] - f0) / dy.T[:, :, None], 0, -1)
            self._f_t = (out[n + 1] - f0) / dt[:, None]
        self.f = f0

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
