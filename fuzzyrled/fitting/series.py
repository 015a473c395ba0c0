"""Benchmark data sets of the fuzzy-modelling literature, generated in code.

:func:`mackey_glass` integrates the Mackey–Glass delay equation
``dx/dt = 0.2 x(t - τ) / (1 + x(t - τ)^10) - 0.1 x(t)`` (τ = 17, x(0) = 1.2, x(t) = 0 for
t < 0) by the classical 4th-order Runge–Kutta method with step 0.1, as Jang (1993) did for
ANFIS. The history is exactly the definition's: every Runge–Kutta stage whose delayed time is
before 0, including the end of the step that lands on t = τ (the left limit), sees 0; so on
[0, τ] the series is ``1.2 exp(-0.1 t)`` and x(18) = 0.244884 (the integral form on [17, 18]).
A delayed value at a half step is the cubic Hermite interpolant of the stored values and
slopes at its two neighbours on the grid (the slope at t = τ taken from the side of the
interval; linear interpolation would err at second order and dominate RK4's error). The
step-0.1 series agrees with the step-0.01 one to 2e-9 up to t = 200 and to 3e-6 up to
t = 1200 (the equation is chaotic: small differences grow).

MATLAB's ``mgdata.dat`` is not this solution: it agrees up to t = 17 and has x(18) = 0.24646,
x(100) = 0.94543 where the definition gives 0.24488, 0.94486; from there on its trajectory is
another one of the same attractor.

:func:`mackey_glass_dataset` builds the ANFIS benchmark from it: inputs x(t-18), x(t-12),
x(t-6), x(t), output x(t+6), for t = 118 .. 1117 (1000 rows: the first 500 train, the last 500
check). :func:`sinc_dataset` samples sin(x)/x on [-10, 10].
"""

from __future__ import annotations

import numpy as np

from fuzzyrled.fitting.data import Dataset
from fuzzyrled.types import FloatArray

__all__ = ["mackey_glass", "mackey_glass_dataset", "sinc_dataset"]


def mackey_glass(t_end: float = 1200.0, *, tau: float = 17.0, x0: float = 1.2,
                 step: float = 0.1) -> FloatArray:
    """The Mackey–Glass series at the integer times 0, 1, ..., ``t_end``.

    Parameters
    ----------
    t_end : float
        Last time (a whole number of time units).
    tau : float
        Delay (a whole number of steps).
    x0 : float
        x(0); the history before 0 is 0.
    step : float
        Runge–Kutta step (1 / step a whole number).

    Returns
    -------
    ndarray, shape (int(t_end) + 1,)

    Examples
    --------
    >>> x = mackey_glass(200.0)
    >>> x.shape, float(x[0])
    ((201,), 1.2)
    """
    n = round(t_end / step)
    lag = round(tau / step)
    x = np.zeros(n + 1)
    slope_start = np.zeros(n + 1)  # x'(t_k) from the right (the step's first stage)
    slope_end = np.zeros(n + 1)  # x'(t_k) from the left (the previous step's end)
    x[0] = x0

    def rhs(xt: float, xd: float) -> float:
        return 0.2 * xd / (1.0 + xd**10) - 0.1 * xt

    for k in range(n):
        j = k - lag  # grid index of the delayed time at the step's start
        if j < 0:  # the whole step [t_k, t_k+1] delays into t < 0 (or lands on 0 from the left)
            d0 = dh = d1 = 0.0
        else:
            d0, d1 = x[j], x[j + 1]
            dh = 0.5 * (d0 + d1) + step / 8.0 * (slope_start[j] - slope_end[j + 1])
        k1 = rhs(x[k], d0)
        k2 = rhs(x[k] + 0.5 * step * k1, dh)
        k3 = rhs(x[k] + 0.5 * step * k2, dh)
        k4 = rhs(x[k] + step * k3, d1)
        x[k + 1] = x[k] + step / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        slope_start[k] = k1
        slope_end[k + 1] = rhs(x[k + 1], d1)
    per_unit = round(1.0 / step)
    return x[::per_unit].copy()


def mackey_glass_dataset() -> Dataset:
    """The ANFIS benchmark rows (t = 118 .. 1117): x(t-18), x(t-12), x(t-6), x(t) -> x(t+6)."""
    x = mackey_glass(1200.0)
    t = np.arange(118, 1118)
    cols = {"x_18": x[t - 18], "x_12": x[t - 12], "x_6": x[t - 6], "x_0": x[t], "x_p6": x[t + 6]}
    return Dataset(cols, "mackey_glass")


def sinc_dataset(n: int = 201) -> Dataset:
    """``y = sin(x)/x`` at ``n`` evenly spaced points of [-10, 10] (y = 1 at x = 0)."""
    x = np.linspace(-10.0, 10.0, n)
    return Dataset({"x": x, "y": np.sinc(x / np.pi)}, "sinc")
