"""Benchmark data sets of the fuzzy-modelling literature, generated in code.

:func:`mackey_glass` integrates the Mackey–Glass delay equation
``dx/dt = 0.2 x(t - τ) / (1 + x(t - τ)^10) - 0.1 x(t)`` (τ = 17, x(0) = 1.2, x(t) = 0 for
t < 0) by the classical 4th-order Runge–Kutta method with step 0.1, as Jang (1993) did for
ANFIS; the delayed value at the half steps is the mean of its two neighbours on the grid.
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
    x[0] = x0

    def rhs(xt: float, xd: float) -> float:
        return 0.2 * xd / (1.0 + xd**10) - 0.1 * xt

    for k in range(n):
        d0 = x[k - lag] if k >= lag else 0.0
        d1 = x[k + 1 - lag] if k + 1 >= lag else 0.0
        dh = 0.5 * (d0 + d1)
        k1 = rhs(x[k], d0)
        k2 = rhs(x[k] + 0.5 * step * k1, dh)
        k3 = rhs(x[k] + 0.5 * step * k2, dh)
        k4 = rhs(x[k] + step * k3, d1)
        x[k + 1] = x[k] + step / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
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
