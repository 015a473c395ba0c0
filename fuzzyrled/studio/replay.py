"""The studio's replay: run a scenario of the arm with the edited planner, and a quick sweep.

The edited ruleset (valid, not necessarily saved) is written to a temporary file and the
scenario's ``planner.ruleset`` pointed at it; the simulator (:mod:`plant`) is imported here, when
a replay is asked for, never by :mod:`fuzzyrled` itself.
"""

from __future__ import annotations

import base64
import io
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.model import Ruleset

if TYPE_CHECKING:
    from plant.scenario import Scenario

__all__ = [
    "MAX_SWEEP_SAMPLES",
    "SERIES_POINTS",
    "SWEEP_SAMPLES",
    "SWEEP_VARY",
    "quick_sweep",
    "run",
    "scenario_names",
]

SERIES_POINTS = 400
"""Most samples of each time series sent to the page."""

SWEEP_SAMPLES = 16
"""Samples of the quick sweep."""

MAX_SWEEP_SAMPLES = 256
"""Most samples a sweep from the page may ask for."""

SWEEP_VARY = ["payload=0:1", "mass=±20%", "R=±10%", "L=±10%"]
"""What the quick sweep varies (the README's robustness sweep)."""

ANIMATION_FRAMES = 60
"""Frames of the replay's animated GIF."""


def scenario_names() -> list[str]:
    """The built-in scenarios, the paper's case first."""
    from plant.scenario import builtin_scenarios

    return builtin_scenarios()


def _with_planner(ruleset: Ruleset, source: str | Path, folder: Path) -> Scenario:
    """The scenario ``source`` with its planner's ruleset replaced by ``ruleset``."""
    from fuzzyrled.io.yaml import dumps
    from plant.scenario import load_scenario

    spec = load_scenario(source)
    path = folder / "edited.yaml"
    path.write_text(dumps(ruleset), encoding="utf-8")
    planner = spec.planner.model_copy(update={"ruleset": str(path)})
    return spec.model_copy(update={"planner": planner})


def _png(fig: Any) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _series(result: Any) -> dict[str, Any]:
    """Time series thinned to at most :data:`SERIES_POINTS` samples, angles in degrees."""
    step = max(1, -(-result.time.size // SERIES_POINTS))
    picked = slice(None, None, step)
    clearance = np.where(np.isfinite(result.clearance), result.clearance, np.nan)[picked]
    return {
        "t": result.time[picked].tolist(),
        "q_deg": np.degrees(result.q[picked]).T.tolist(),
        "e_deg": np.degrees(result.e[picked]).T.tolist(),
        "d_m": result.d[picked].T.tolist(),
        "f_art": result.f_art[picked].T.tolist(),
        "clearance_m": [None if np.isnan(c) else float(c) for c in clearance],
    }


def run(
    ruleset: Ruleset, source: str | Path, duration: float | None, *, animation: bool = True
) -> dict[str, Any]:
    """Simulate scenario ``source`` with ``ruleset`` as the planner.

    Returns
    -------
    dict
        ``scenario``, ``status``, ``message``, ``metrics`` (:meth:`plant.results.Metrics.to_dict`),
        ``workspace`` (PNG, base64), ``animation`` (GIF, base64, or None), ``series``.
    """
    from plant.animation import write_animation
    from plant.figures import plot_workspace
    from plant.simulate import simulate

    with tempfile.TemporaryDirectory(prefix="fuzzyrled-studio-") as tmp:
        folder = Path(tmp)
        spec = _with_planner(ruleset, source, folder)
        result = simulate(spec, duration=duration)
        ax = plot_workspace(result, spec)
        workspace = _png(ax.get_figure(root=True))
        gif = None
        if animation:
            path = write_animation(
                result, spec, folder / "run.gif", max_frames=ANIMATION_FRAMES, dpi=60
            )
            gif = base64.b64encode(path.read_bytes()).decode("ascii")
    return {
        "scenario": spec.name,
        "status": result.status,
        "message": result.message,
        "metrics": result.metrics.to_dict(),
        "workspace": workspace,
        "animation": gif,
        "series": _series(result),
    }


def quick_sweep(
    ruleset: Ruleset,
    source: str | Path,
    samples: int = SWEEP_SAMPLES,
    duration: float | None = None,
) -> dict[str, Any]:
    """A seeded sweep of ``samples`` perturbed copies of the scenario (:data:`SWEEP_VARY`).

    Returns
    -------
    dict
        :func:`plant.sweep.summarize` of the sweep, plus ``statuses`` per sample (``rows``).
    """
    from plant.sweep import SweepPlan, parse_vary, run_sweep, summarize

    with tempfile.TemporaryDirectory(prefix="fuzzyrled-studio-") as tmp:
        spec = _with_planner(ruleset, source, Path(tmp))
        vary = parse_vary(SWEEP_VARY, spec)
        plan = SweepPlan.create(spec, vary=vary, samples=samples, seed=0, duration=duration)
        result = run_sweep(plan, workers=1)
    summary: dict[str, Any] = summarize(result)
    summary["rows"] = [
        {"status": row["status"], "success": bool(row["success"])} for row in result.rows
    ]
    return summary
