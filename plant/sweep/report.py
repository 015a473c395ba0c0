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
:func:`plot_clearance_vs_speed` (``clearance_vs_speed.png`` when the obstacles' speed varies,
else ``clearance_vs_<drawn value>.png`` against the drawn value that goes most with the clearance,
or none: :func:`clearance_axis`; its reason is in ``summary.json``). Statuses keep their values
in the files; the figures say them in words ("timeout": still moving at the end).
"""

from __future__ import annotations

import json
import math
import os
import re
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
    "ClearanceAxis",
    "Distribution",
    "Rate",
    "clearance_axis",
    "median_interval",
    "plot_clearance_vs_speed",
    "plot_distributions",
    "statuses_of",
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
            int(x.size),
            float(q[2]),
            low,
            high,
            float(q[0]),
            float(q[1]),
            float(q[3]),
            float(q[4]),
            float(x[0]),
            float(x[-1]),
        )


def median_interval(
    values: Sequence[float] | FloatArray, alpha: float = 0.05
) -> tuple[float | None, float | None]:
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
    counts = {s: sum(r["status"] == s for r in rows) for s in statuses_of(rows)}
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
        "clearance_figure": _as_dict(clearance_axis(result)),
    }


def statuses_of(rows: Sequence[dict[str, Any]]) -> list[str]:
    """:data:`~plant.sweep.run.STATUSES` in their order, then any other status found in ``rows``.

    Examples
    --------
    >>> statuses_of([{"status": "input_limit"}, {"status": "goal"}])[-1]
    'input_limit'
    """
    extra = sorted({str(r["status"]) for r in rows} - set(STATUSES))
    return [*STATUSES, *extra]


@dataclass(frozen=True)
class ClearanceAxis:
    """What the clearance figure draws the minimum clearance against (or why there is none).

    Attributes
    ----------
    column : str or None
        A key of the sample rows: ``"obstacle_speed_mps"`` when the obstacles' speed differs
        between samples, else the drawn value whose ranks go most with the clearance's; None when
        no figure is drawn.
    file : str or None
        ``clearance_vs_speed.png``, ``clearance_vs_<column>.png``, or None.
    note : str
        Why that axis, or why no figure, in words.
    """

    column: str | None
    file: str | None
    note: str


def _rank_correlation(x: FloatArray, y: FloatArray) -> float:
    """Spearman's ρ (Pearson's correlation of the ranks; ties broken by order): 0 if constant."""
    rx, ry = np.argsort(np.argsort(x)).astype(float), np.argsort(np.argsort(y)).astype(float)
    if np.ptp(x) == 0.0 or np.ptp(y) == 0.0:
        return 0.0
    return float(np.corrcoef(rx, ry)[0, 1])


def clearance_axis(result: SweepResult) -> ClearanceAxis:
    """Choose the clearance figure's horizontal axis (see :class:`ClearanceAxis`).

    Against the obstacle speed when it varies; otherwise against the drawn value with the largest
    ``|ρ|`` (Spearman) with the minimum clearance; no figure without obstacles, with fewer than
    three samples that ran, or when nothing that varies changes between samples.
    """
    rows = [r for r in result.rows if r["status"] != "error" and r["min_clearance_m"] is not None]
    if not result.plan.scenario.obstacles:
        return ClearanceAxis(None, None, "no clearance figure: the scenario has no obstacles")
    if len(rows) < 3:
        return ClearanceAxis(None, None, "no clearance figure: fewer than 3 samples ran")
    clearance = np.array([r["min_clearance_m"] for r in rows], dtype=float)
    speed = np.array([r["obstacle_speed_mps"] for r in rows], dtype=float)
    if np.ptp(speed) > 1e-12 * max(1.0, float(np.abs(speed).max())):
        return ClearanceAxis(
            "obstacle_speed_mps", "clearance_vs_speed.png", "against the obstacle speed"
        )
    drawn = [c for v in result.plan.vary for c in v.columns()]
    scores = {
        c: abs(_rank_correlation(np.array([r[c] for r in rows], dtype=float), clearance))
        for c in drawn
    }
    moving = {c: rho for c, rho in scores.items() if np.ptp([r[c] for r in rows]) > 0.0}
    if not moving:
        return ClearanceAxis(
            None,
            None,
            "no clearance figure: the obstacle speed is the same in every sample and nothing "
            "drawn varies",
        )
    best = max(moving, key=lambda c: moving[c])
    stem = re.sub(r"[^A-Za-z0-9]+", "_", best).strip("_")
    return ClearanceAxis(
        best,
        f"clearance_vs_{stem}.png",
        f"against {best} (|Spearman ρ| {moving[best]:.2f} with the clearance, the largest of the "
        "drawn values); the obstacle speed is the same in every sample",
    )


def _as_dict(obj: Rate | Distribution | ClearanceAxis) -> dict[str, Any]:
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
    paths = [folder / "histograms.png"]
    with replacing(paths[0], binary=True) as handle:
        fig.savefig(handle, dpi=110, format="png")
    plt.close(fig)
    axis = clearance_axis(result)
    if axis.file is not None:
        fig, ax = plt.subplots(figsize=(6, 4.2), layout="constrained")
        plot_clearance_vs_speed(result, ax=ax)
        ax.set_title(_title(result), fontsize=9)
        paths.append(folder / axis.file)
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
    "stalled": "tab:brown",
    "timeout": "tab:orange",
    "diverged": "tab:purple",
    "error": "black",
}
#: Colours of statuses :data:`_STATUS_COLOURS` does not know, in the order they are met.
_OTHER_COLOURS = ("tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray", "tab:blue")


def _status_colours(statuses: Sequence[str]) -> dict[str, str]:
    others = iter(_OTHER_COLOURS * (1 + len(statuses) // len(_OTHER_COLOURS)))
    return {s: _STATUS_COLOURS[s] if s in _STATUS_COLOURS else next(others) for s in statuses}


def _status_label(status: str) -> str:
    """A status in the words of :func:`plant.results.status_words` ("error": the run raised)."""
    from plant.results import status_words

    return "run raised an error" if status == "error" else status_words(status)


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
    from matplotlib.ticker import MaxNLocator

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
            statuses = statuses_of(result.rows)
            colours = _status_colours(statuses)
            stacks = [[r[key] for r in rows if r["status"] == s] for s in statuses]
            kept = [(s, v) for s, v in zip(statuses, stacks, strict=True) if v]
            ax.hist(
                [v for _, v in kept],
                bins=bins,
                stacked=True,
                color=[colours[s] for s, _ in kept],
                label=[_status_label(s) for s, _ in kept],
            )
            dist = Distribution.of(values.tolist())
            if dist.median is not None:
                ax.axvline(dist.median, color="k", lw=1.2, label=f"median {dist.median:.3g}")
            if dist.median_low is not None and dist.median_high is not None:
                ax.axvspan(
                    dist.median_low,
                    dist.median_high,
                    color="k",
                    alpha=0.12,
                    zorder=0,
                    label="95 % interval of the median",
                )
            ax.legend(fontsize=7)
        ax.set_xlabel(label)
        ax.set_ylabel("samples")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # counts: whole numbers
    return list(axes)


def plot_clearance_vs_speed(result: SweepResult, ax: Axes | None = None) -> Axes:
    """Minimum clearance against what varies (:func:`clearance_axis`), a dot per sample by status.

    Against the fastest obstacle's speed when it varies, else against the drawn value that goes
    most with the clearance; an empty axes with the reason when neither varies.
    """
    import matplotlib.pyplot as plt

    from plant.sweep.vary import PARAMETERS

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.2))
    axis = clearance_axis(result)
    if axis.column is None:
        ax.text(0.5, 0.5, axis.note, ha="center", va="center", wrap=True, transform=ax.transAxes)
        return ax
    statuses = statuses_of(result.rows)
    colours = _status_colours(statuses)
    for status in statuses:
        rows = [
            r for r in result.rows if r["status"] == status and r["min_clearance_m"] is not None
        ]
        if rows:
            ax.scatter(
                [r[axis.column] for r in rows],
                [r["min_clearance_m"] for r in rows],
                s=18,
                color=colours[status],
                label=f"{_status_label(status)} ({len(rows)})",
            )
    ax.axhline(0.0, color="tab:red", lw=0.8, ls="--", label="contact")
    if axis.column == "obstacle_speed_mps":
        ax.set_xlabel("obstacle speed [m/s] (fastest obstacle)")
    else:
        vary = next(v for v in result.plan.vary if axis.column in v.columns())
        ax.set_xlabel(f"{axis.column} [{PARAMETERS[vary.parameter].unit}] (drawn)")
    ax.set_ylabel("minimum clearance [m]")
    ax.legend(fontsize=8)
    return ax
