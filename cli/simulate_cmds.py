"""``fuzzyrled simulate``: run a scenario's closed loop, write data, figures and metrics."""

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from cli._common import (
    EXIT_GOAL_NOT_REACHED,
    EXIT_USAGE,
    Quiet,
    fail,
    progress,
    tell_compiling,
    user_errors,
)

if TYPE_CHECKING:
    from plant.results import SimResult
    from plant.scenario import Scenario


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("simulate")(simulate)


def _new_run_dir(base: Path, name: str) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    candidate = base / f"{name}-{stamp}"
    suffix = 1
    while candidate.exists():
        suffix += 1
        candidate = base / f"{name}-{stamp}-{suffix}"
    return candidate


def _format_metrics(metrics: dict[str, Any]) -> str:
    def fmt(value: Any) -> str:
        if value is None:
            return "-"
        if isinstance(value, bool):
            return "yes" if value else "no"
        if isinstance(value, float):
            return f"{value:.4g}"
        if isinstance(value, list):
            return "(" + ", ".join(fmt(v) for v in value) + ")"
        return str(value)

    width = max(len(k) for k in metrics)
    return "\n".join(f"  {k:<{width}}  {fmt(v)}" for k, v in metrics.items())


def _run(spec: "Scenario", duration: float | None, *, quiet: bool) -> "SimResult":
    """Simulate ``spec``, reporting the simulated time on stderr unless ``quiet``."""
    from plant.simulate import simulate as run

    total = float(duration if duration is not None else spec.simulation.duration)
    with progress(total, f"simulating {spec.name}", unit="s", quiet=quiet) as bar:
        return run(spec, duration=duration, progress=bar.update_to)


def _write_data(result: "SimResult", folder: Path) -> dict[str, Any]:
    """Write ``result.npz``, ``result.csv`` and ``metrics.json`` to ``folder``; the metrics."""
    import json

    folder.mkdir(parents=True, exist_ok=True)
    result.save_npz(folder / "result.npz")
    result.save_csv(folder / "result.csv")
    metrics: dict[str, Any] = result.metrics.to_dict()
    (folder / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    return metrics


def _write_figures(
    result: "SimResult", scenario: "Scenario", out: Path, animate: bool
) -> list[Path]:
    from plant import figures

    return figures.write_all(result, scenario, out, animate=animate)


def simulate(
    scenario: Annotated[
        str, typer.Argument(help="Scenario file or built-in name (default: the paper's case).")
    ] = "paper_case1",
    ruleset: Annotated[
        str | None,
        typer.Option(
            "--ruleset", help="Planner ruleset file or built-in name (overrides the scenario's)."
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Folder for the results (default: a new folder under runs/)."),
    ] = None,
    duration: Annotated[
        float | None,
        typer.Option("--duration", help="Simulated time [s] (overrides the scenario's)."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the metrics as JSON.")] = False,
    animation: Annotated[
        bool, typer.Option("--animation/--no-animation", help="Write the animated GIF.")
    ] = True,
    figures: Annotated[
        bool, typer.Option("--figures/--no-figures", help="Write the PNG figures.")
    ] = True,
    quiet: Quiet = False,
) -> None:
    """Simulate the RLED arm among obstacles; write data (.npz, .csv), figures and metrics.json.

    Exit status: 0 the arm reached the goal; 3 it did not (timeout, collision or divergence:
    the status is printed); 1 an error in the input (the message names file, line and field);
    2 a usage error.
    """
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        fail(f"--duration: expected a positive number of seconds, got {duration}", EXIT_USAGE)
    import json

    from plant.scenario import load_scenario

    with user_errors():
        spec = load_scenario(scenario)
        if ruleset is not None:
            planner = spec.planner.model_copy(update={"ruleset": _ruleset_source(ruleset)})
            spec = spec.model_copy(update={"planner": planner})
        tell_compiling(spec)
        result = _run(spec, duration, quiet=quiet)
        folder = out if out is not None else _new_run_dir(Path("runs"), spec.name)
        metrics = _write_data(result, folder)
        written = _write_figures(result, spec, folder, animation) if figures else []
    if as_json:
        typer.echo(json.dumps(metrics, indent=2))
    else:
        typer.echo(f"scenario {spec.name}: {result.status}")
        typer.echo(_format_metrics(metrics))
        typer.echo(
            f"results in {folder}/ (result.npz, result.csv, metrics.json"
            + "".join(f", {p.name}" for p in written)
            + ")"
        )
    if result.status != "goal":
        raise typer.Exit(EXIT_GOAL_NOT_REACHED)


def _ruleset_source(ruleset: str) -> str:
    """A path given on the command line is taken relative to the working directory."""
    path = Path(ruleset)
    return str(path.resolve()) if path.exists() else ruleset
