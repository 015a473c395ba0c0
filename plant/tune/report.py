"""What a tuning run writes: the holdout comparison, its table, ``report.json`` and the figures.

:func:`holdout` runs the original and the tuned ruleset on a fresh seed the tuner never saw
(the same samples for both) through :func:`plant.sweep.run_sweep`; :func:`markdown_table` turns
the two summaries into a README-ready table (success and collision with Wilson 95 % intervals,
medians); :func:`plot_convergence` and :func:`plot_terms` draw the run; :func:`write_tune` writes
everything.
"""

from __future__ import annotations

import json
import os
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.fitting.tuner import TuneResult
from plant.tune.run import TuneSettings

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from plant.scenario import Scenario
    from plant.sweep.vary import Vary

__all__ = ["holdout", "markdown_table", "plot_convergence", "plot_terms", "write_tune"]


def holdout(
    result: TuneResult[TuneSettings],
    original: str,
    scenario: Scenario,
    *,
    vary: tuple[Vary, ...] = (),
    samples: int = 256,
    seed: int = 1,
    workers: int = 1,
    scheduler: str | None = None,
) -> dict[str, dict[str, Any]]:
    """Summaries (:func:`plant.sweep.report.summarize`) of the original and the tuned ruleset.

    Parameters
    ----------
    result : TuneResult
    original : str
        The original ruleset's text.
    scenario : Scenario
    vary : tuple of Vary
    samples, seed : int
        The holdout sweep (choose a seed the tuning did not use).
    workers : int
    scheduler : str, optional
        As :func:`plant.sweep.run_sweep`'s.
    """
    from plant.sweep import SweepPlan, run_sweep
    from plant.sweep.report import summarize

    plan = SweepPlan.create(
        scenario, vary=vary, samples=samples, seed=seed, duration=result.settings.duration
    )
    out = {}
    for name, text in (("before", original), ("after", result.text)):
        out[name] = summarize(
            run_sweep(replace(plan, ruleset=text), workers=workers, scheduler=scheduler)
        )
    return out


def _rate(rate: dict[str, Any]) -> str:
    if rate["rate"] is None:
        return "-"
    return f"{100 * rate['rate']:.0f} % [{100 * rate['low']:.0f}, {100 * rate['high']:.0f}]"


def _median(dist: dict[str, Any], unit: str, digits: int = 2) -> str:
    return "-" if dist["median"] is None else f"{dist['median']:.{digits}f} {unit}"


def markdown_table(summaries: dict[str, dict[str, Any]], names: tuple[str, str]) -> str:
    """A README-ready table of the holdout summaries (``names``: labels of before and after)."""
    first = summaries["before"]
    lines = [
        f"Holdout: {first['samples']} samples of {first['scenario']} (seed {first['seed']}), "
        f"vary {', '.join(first['vary']) or '-'}.",
        "",
        "| ruleset | success (95 % CI) | collision (95 % CI) | median time to goal "
        "| median min clearance | median final error |",
        "|---|---|---|---|---|---|",
    ]
    for key, label in zip(("before", "after"), names, strict=True):
        s = summaries[key]
        lines.append(
            f"| {label} | {_rate(s['success'])} | {_rate(s['collision'])} | "
            f"{_median(s['time_to_goal_s'], 's', 1)} | {_median(s['min_clearance_m'], 'm')} | "
            f"{_median(s['final_error_deg'], '°')} |"
        )
    return "\n".join(lines) + "\n"


def plot_convergence(result: TuneResult[TuneSettings], ax: Axes | None = None) -> Axes:
    """Every candidate's value against the evaluation count, and the best so far."""
    import matplotlib.pyplot as plt

    ax = ax or plt.gca()
    values = np.array(result.trace.values)
    n = np.arange(1, len(values) + 1)
    ax.scatter(n, values, s=10, color="tab:blue", alpha=0.5, label="candidates")
    ax.step(n, np.minimum.accumulate(values), where="post", color="tab:red", label="best so far")
    ax.axhline(result.start.value, color="0.4", ls="--", lw=1, label="start")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("failures / N + cost term")
    ax.set_title(
        f"{result.settings.method}: {result.start.failures}/{result.start.samples} failures "
        f"-> {result.best.failures}/{result.best.samples} on the tuning samples"
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_terms(result: TuneResult[TuneSettings], fig: Figure | None = None) -> Figure:
    """Each tuned variable's terms before (dashed) and after (solid), one panel each."""
    import matplotlib.pyplot as plt

    names = [spec.split(".")[1] for spec in result.settings.tune or ()
             if spec.split(".")[0] in ("inputs", "outputs")]
    fig = fig or plt.figure(figsize=(8, 2.6 * max(len(names), 1)), layout="constrained")
    if not names:  # only rule weights were tuned
        ax = fig.subplots()
        ax.text(0.5, 0.5, "no term was tuned (rule weights only: see report.json)",
                ha="center", va="center")
        ax.set_axis_off()
        return fig
    axes = fig.subplots(len(names), 1, squeeze=False)[:, 0]
    before = result.params.base
    for ax, name in zip(axes, names, strict=True):
        _draw_variable(ax, before.variable(name), result.ruleset.variable(name), name)
    return fig


def _draw_variable(ax: Axes, old: Any, new: Any, name: str) -> None:
    lo, hi = old.range
    xs = np.linspace(lo, hi, 801)
    colors = plt_colors(len(old.terms))
    for color, (term_name, term) in zip(colors, old.terms.items(), strict=True):
        after = new.terms[term_name]
        if term.type == "constant":
            ax.vlines(term.value, 0, 0.9, color=color, ls="--", lw=1)
            ax.vlines(after.value, 0, 1, color=color, lw=2)
            ax.text(after.value, 1.02, term_name, ha="center", va="bottom", fontsize=7,
                    color=color, rotation=90)
            continue
        ax.plot(xs, term.membership(xs), color=color, ls="--", lw=1)
        ax.plot(xs, after.membership(xs), color=color, lw=2, label=term_name)
    ax.set_xlim(lo, hi)
    ax.set_ylim(0, 1.1 if any(t.type != "constant" for t in old.terms.values()) else 1.3)
    ax.set_ylabel(name)
    ax.set_title(f"{name}: before (dashed) and after (solid)", fontsize=9)
    if any(t.type != "constant" for t in old.terms.values()):
        ax.legend(fontsize=7, ncol=min(len(old.terms), 6), loc="lower right")


def plt_colors(n: int) -> list[Any]:
    """``n`` distinct colours of matplotlib's default cycle."""
    import matplotlib.pyplot as plt

    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    return [cycle[i % len(cycle)] for i in range(n)]


def write_tune(
    result: TuneResult[TuneSettings],
    out: str | os.PathLike[str],
    *,
    stem: str,
    summaries: dict[str, dict[str, Any]] | None = None,
) -> list[Path]:
    """Write ``STEM.tuned.yaml``, ``report.json``, ``table.md``, ``convergence.png``, ``terms.png``.

    Returns
    -------
    list of Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    files = [folder / f"{stem}.tuned.yaml", folder / "report.json"]
    files[0].write_text(result.text, encoding="utf-8")
    report = {
        "settings": result.settings.to_dict()
        | {"budget_s": result.settings.budget_s, "generations": result.settings.generations},
        "start": result.start.to_dict(),
        "best": result.best.to_dict(),
        "evaluations": len(result.trace.values),
        "generations": result.trace.generations,
        "stopped": result.trace.stopped,
        "elapsed_s": result.elapsed_s,
        "changed": {k: {"old": a, "new": b} for k, (a, b) in result.changed.items()},
        "holdout": summaries,
    }
    files[1].write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    if summaries is not None:
        files.append(folder / "table.md")
        files[-1].write_text(markdown_table(summaries, (stem, f"{stem}.tuned")), encoding="utf-8")
    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    plot_convergence(result, ax=ax)
    fig.savefig(folder / "convergence.png", dpi=110)
    plt.close(fig)
    fig = plot_terms(result)
    fig.savefig(folder / "terms.png", dpi=110)
    plt.close(fig)
    return [*files, folder / "convergence.png", folder / "terms.png"]
