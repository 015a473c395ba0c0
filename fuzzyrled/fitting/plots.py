"""Plots of a fit: predicted against true values, and the error per epoch (matplotlib, Agg-safe)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from fuzzyrled.fitting.api import FitResult

__all__ = ["plot_error_curve", "plot_predicted"]


def plot_predicted(result: FitResult, ax: Axes | None = None) -> Axes:
    """Target and prediction against the row index; checking rows shaded."""
    import matplotlib.pyplot as plt

    ax = ax or plt.gca()
    rows = np.arange(len(result.target))
    ax.plot(rows, result.target, color="0.2", lw=1.6, label="true")
    ax.plot(rows, result.predicted, color="tab:orange", lw=1.0, ls="--", label="predicted")
    if len(result.check_rows):
        ax.axvspan(result.check_rows[0], result.check_rows[-1], color="tab:blue", alpha=0.08,
                   label="checking rows")
    twin = ax.twinx()
    twin.plot(rows, result.predicted - result.target, color="tab:red", lw=0.6, alpha=0.6)
    twin.set_ylabel("error", color="tab:red")
    ax.set_xlabel("row")
    ax.set_ylabel(next(iter(result.ruleset.outputs)))
    check = "-" if not np.isfinite(result.check_rmse) else f"{result.check_rmse:.3g}"
    ax.set_title(f"{result.ruleset.name}: training RMSE {result.train_rmse:.3g}, checking {check}")
    ax.legend(loc="upper left", fontsize=8)
    return ax


def plot_error_curve(result: FitResult, ax: Axes | None = None) -> Axes:
    """Training (and checking) RMSE per epoch or generation, log scale."""
    import matplotlib.pyplot as plt

    ax = ax or plt.gca()
    unit = "epoch" if result.method == "hybrid" else "generation"
    ax.semilogy(np.arange(len(result.curve_train)), result.curve_train, label="training")
    if result.curve_check:
        ax.semilogy(np.arange(len(result.curve_check)), result.curve_check, label="checking")
    ax.set_xlabel(unit)
    ax.set_ylabel("RMSE")
    ax.set_title(f"{result.method}: RMSE per {unit}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return ax
