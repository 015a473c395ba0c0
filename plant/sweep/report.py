"""Summaries of a Monte Carlo sweep: rates and medians with intervals, tables, figures.

:func:`summarize` turns the rows of a :class:`~plant.sweep.run.SweepResult` into:

- the success rate (status ``"goal"`` and no collision) and the collision rate, each with its
  95 % Wilson score interval (:func:`wilson_interval`);
- the distributions of the minimum clearance (samples with obstacles), the time to goal (samples
  that reached it) and the final error (``max_i |q_i − q_d,i|`` at the end, every sample that
  ran): median with a 95 % distribution-free interval from order statistics
  (:func:`median_interval`), quartiles, 5 % and 95 % quantiles, extremes.

Samples whose run raised (status ``"error"``) are left out of the rates and distributions and
counted apart. :func:`write_report` writes ``samples.csv`` (one row per sample: index, chunk,
drawn values, obstacle speed, status, metrics), ``samples.json`` (the same rows),
``summary.json`` and the figures :func:`plot_distributions` (``histograms.png``) and
:func:`plot_clearance_vs_speed` (``clearance_vs_speed.png``).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.types import FloatArray
from plant.sweep.run import STATUSES, SweepResult

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = [
    "Distribution",
    "Rate",
    "median_interval",
    "plot_clearance_vs_speed",
    "plot_distributions",
    "summarize",
    "wilson_interval",
    "write_report",
]

_Z95 = 1.959963984540054
"""Standard normal quantile of 97.5 %."""


# ------------------------------------------------------------------------------ statistics


@dataclass(frozen=True)
class Rate:
    """A proportion with its 95 % Wilson score interval.

    Attributes
    ----------
    count, n : int
        Successes and trials.
    rate, low, high : float or None
        ``count / n`` and the interval (None when ``n == 0``).
    """

    count: int
    n: int
    rate: float | None
    low: float | None
    high: float | None


def wilson_interval(count: int, n: int, z: float = _Z95) -> Rate:
    """Wilson score interval of a binomial proportion (Wilson 1927; Brown, Cai & DasGupta 2001).

    ``(p̂ + z²/2n ± z √(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n)``: unlike the normal approximation it
    stays inside [0, 1] and keeps its coverage near 0 % and 100 %.

    Examples
    --------
    >>> r = wilson_interval(0, 10)
    >>> r.rate, round(r.low, 6), round(r.high, 4)
    (0.0, 0.0, 0.2775)
    """
    if n == 0:
        return Rate(count, n, None, None, None)
    p = count / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / denom
    # the interval always holds p̂ (at 0 and n exactly at its end): keep rounding from moving it
    low, high = min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half))
    return Rate(count, n, p, low, high)


@dataclass(frozen=True)
class Distribution:
    """Summary of a sample of numbers: median with a 95 % interval, quantiles, extremes.

    Attributes
    ----------
    n : int
    median, median_low, median_high : float or None
        Median and its distribution-free interval (:func:`median_interval`; None below 6).
    q05, q25, q75, q95, min, max : float or None
        Quantiles (linear interpolation) and extremes.
    """

    n: int
    median: float | None
    median_low: float | None
    median_high: float | None
    q05: float | None
    q25: float | None
    q75: float | None
    q95: float | None
    min: float | None
    max: float | None

    @classmethod
    def of(cls, values: Iterable[float | None]) -> Distribution:
        """Summarise the finite values (None and non-finite ones are left out).

        Examples
        --------
        >>> Distribution.of([3.0, 1.0, None, 2.0]).median
        2.0
        """
        x = np.sort([float(v) for v in values if v is not None and math.isfinite(v)])
        if x.size == 0:
            return cls(0, *([None] * 9))
        low, high = median_interval(x)
        q = np.quantile(x, [0.05, 0.25, 0.5, 0.75, 0.95])
        return cls(
            int(x.size), float(q[2]), low, high, float(q[0]), float(q[1]), float(q[3]),
            float(q[4]), float(x[0]), float(x[-1]),
        )


def median_interval(values: Sequence[float] | FloatArray, alpha: float = 0.05) -> tuple[
    float | None, float | None
]:
    """Distribution-free confidence interval of the median from order statistics.

    ``[x_(r), x_(n−r+1)]`` with ``r`` the largest rank such that
    ``P(Binomial(n, ½) ≤ r − 1) ≤ α/2``: its coverage is ``1 − 2 P(B ≤ r − 1) ≥ 1 − α`` for any
    continuous distribution. None below 6 values (``2 · 0.5ⁿ > 5 %``).

    Examples
    --------
    >>> median_interval(np.arange(1.0, 21.0))   # n = 20: ranks 6 and 15
    (6.0, 15.0)
    """
    from scipy.stats import binom

    x = np.sort(np.asarray(values, dtype=float))
    n = x.size
    if n == 0:
        return None, None
    cdf = binom.cdf(np.arange(n), n, 0.5)  # P(B <= k), k = 0 .. n-1
    ok = np.flatnonzero(cdf <= alpha / 2)
    if ok.size == 0:
        return None, None
    r = int(ok[-1]) + 1  # P(B <= r - 1) <= alpha / 2
    return float(x[r - 1]), float(x[n - r])


def summarize(result: SweepResult) -> dict[str, Any]:
    """Rates, distributions and counts of a sweep (JSON-ready; see the module docstring).

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> from plant.sweep import SweepPlan, run_sweep
    >>> plan = SweepPlan.create(Scenario(name="x"), samples=2, seed=0, duration=0.02)
    >>> summarize(run_sweep(plan, workers=1))["success"]["count"]
    0
    """
    rows = result.rows
    ran = [r for r in rows if r["status"] != "error"]
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    has_obstacles = bool(result.plan.scenario.obstacles)
    plan = result.plan
    return {
        "scenario": plan.scenario.name,
        "controller": plan.scenario.controller.kind,
        "samples": plan.samples,
        "seed": plan.seed,
        "chunk_size": plan.chunk_size,
        "duration_s": plan.duration or plan.scenario.simulation.duration,
        "vary": [f"{v.name}={v.spec}" for v in plan.vary],
        "statuses": counts,
        "success": _as_dict(wilson_interval(sum(bool(r["success"]) for r in ran), len(ran))),
        "collision": _as_dict(wilson_interval(sum(bool(r["collided"]) for r in ran), len(ran))),
        "min_clearance_m": _as_dict(
            Distribution.of(r["min_clearance_m"] for r in ran if has_obstacles)
        ),
        "time_to_goal_s": _as_dict(
            Distribution.of(r["time_to_goal_s"] for r in ran if r["status"] == "goal")
        ),
        "final_error_deg": _as_dict(Distribution.of(r["final_error_deg"] for r in ran)),
        "intervals": "95 %: Wilson score for rates; order statistics for medians",
    }


def _as_dict(obj: Rate | Distribution) -> dict[str, Any]:
    return {k: getattr(obj, k) for k in obj.__dataclass_fields__}


# ------------------------------------------------------------------------------ files and plots


def _csv_value(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.10g}"
    text = str(v)
    return '"' + text.replace('"', '""') + '"' if any(c in text for c in ',"\n') else text


def write_report(
    result: SweepResult, out: str | os.PathLike[str], *, plots: bool = True
) -> list[Path]:
    """Write ``samples.csv``, ``samples.json``, ``summary.json`` (and the PNG figures).

    Returns
    -------
    list of Path
        The files written.
    """
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    rows = result.rows
    names = list(rows[0]) if rows else ["index"]
    lines = [",".join(names)] + [",".join(_csv_value(r.get(k)) for k in names) for r in rows]
    written = [folder / "samples.csv", folder / "samples.json", folder / "summary.json"]
    from fuzzyrled.io.atomic import write_text

    write_text(written[0], "\n".join(lines) + "\n")
    write_text(written[1], json.dumps(rows, indent=1) + "\n")
    summary = summarize(result)
    summary["timing"] = {"chunks_wall_time_s": result.wall_time_s, "resumed_chunks": result.resumed}
    write_text(written[2], json.dumps(summary, indent=2) + "\n")
    if plots:
        written += _write_figures(result, folder)
    return written


def _write_figures(result: SweepResult, folder: Path) -> list[Path]:
    import matplotlib

    from fuzzyrled.io.atomic import replacing

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), layout="constrained")
    plot_distributions(result, axes=list(axes))
    fig.suptitle(_title(result))
    paths = [folder / "histograms.png", folder / "clearance_vs_speed.png"]
    with replacing(paths[0], binary=True) as handle:
        fig.savefig(handle, dpi=110, format="png")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4.2), layout="constrained")
    plot_clearance_vs_speed(result, ax=ax)
    ax.set_title(_title(result), fontsize=9)
    with replacing(paths[1], binary=True) as handle:
        fig.savefig(handle, dpi=110, format="png")
    plt.close(fig)
    return paths


def _title(result: SweepResult) -> str:
    s = summarize(result)
    success = s["success"]
    rate = "-" if success["rate"] is None else f"{100 * success['rate']:.0f} %"
    return (
        f"{s['scenario']} · {s['controller']} · {s['samples']} samples, seed {s['seed']} · "
        f"success {rate}"
    )


_STATUS_COLOURS = {
    "goal": "tab:green",
    "collision": "tab:red",
    "timeout": "tab:orange",
    "diverged": "tab:purple",
    "error": "black",
}


def _bins(values: FloatArray) -> list[float]:
    """Histogram edges; a narrow bin around the value when every sample has the same."""
    low, high = float(values.min()), float(values.max())
    if high - low <= 1e-9 * max(1.0, abs(high)):
        half = 0.05 * max(abs(high), 1e-3)
        return [low - half, high + half]
    return [float(b) for b in np.histogram_bin_edges(values, bins="auto")]


def plot_distributions(result: SweepResult, axes: Sequence[Axes] | None = None) -> list[Axes]:
    """Histograms of minimum clearance, time to goal and final error, stacked by status.

    Each panel marks the median (line) and its 95 % interval (band). Returns the three axes.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        _, made = plt.subplots(1, 3, figsize=(13, 3.8))
        axes = list(made)
    panels = (
        ("min_clearance_m", "minimum clearance [m]", None),
        ("time_to_goal_s", "time to goal [s]", "goal"),
        ("final_error_deg", "final error max|q − q_d| [deg]", None),
    )
    for ax, (key, label, only) in zip(axes, panels, strict=True):
        rows = [
            r
            for r in result.rows
            if r.get(key) is not None and (only is None or r["status"] == only)
        ]
        values = np.array([r[key] for r in rows], dtype=float)
        if values.size == 0:
            ax.text(0.5, 0.5, "no values", ha="center", va="center", transform=ax.transAxes)
        else:
            bins = _bins(values)
            stacks = [[r[key] for r in rows if r["status"] == s] for s in STATUSES]
            kept = [(s, v) for s, v in zip(STATUSES, stacks, strict=True) if v]
            ax.hist(
                [v for _, v in kept], bins=bins, stacked=True,
                color=[_STATUS_COLOURS[s] for s, _ in kept], label=[s for s, _ in kept],
            )
            dist = Distribution.of(values.tolist())
            if dist.median is not None:
                ax.axvline(dist.median, color="k", lw=1.2, label=f"median {dist.median:.3g}")
            if dist.median_low is not None and dist.median_high is not None:
                ax.axvspan(dist.median_low, dist.median_high, color="k", alpha=0.12, zorder=0,
                           label="95 % interval of the median")
            ax.legend(fontsize=7)
        ax.set_xlabel(label)
        ax.set_ylabel("samples")
    return list(axes)


def plot_clearance_vs_speed(result: SweepResult, ax: Axes | None = None) -> Axes:
    """Minimum clearance against the fastest obstacle's speed, one dot per sample by status."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.2))
    for status in STATUSES:
        rows = [
            r for r in result.rows if r["status"] == status and r["min_clearance_m"] is not None
        ]
        if rows:
            ax.scatter(
                [r["obstacle_speed_mps"] for r in rows], [r["min_clearance_m"] for r in rows],
                s=18, color=_STATUS_COLOURS[status], label=f"{status} ({len(rows)})",
            )
    ax.axhline(0.0, color="tab:red", lw=0.8, ls="--")
    ax.set_xlabel("obstacle speed [m/s] (fastest obstacle)")
    ax.set_ylabel("minimum clearance [m]")
    if ax.has_data():
        ax.legend(fontsize=8)
    return ax
