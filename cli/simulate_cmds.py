"""``fuzzyrled simulate``: run a scenario's closed loop, write data, figures and metrics."""

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from cli._common import (
    EXIT_GOAL_NOT_REACHED,
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    Quiet,
    fail,
    progress,
    tell_compiling,
    user_errors,
)
from cli._output import Force, refuse_existing, run_folder

if TYPE_CHECKING:
    from plant.results import SimResult
    from plant.scenario import Scenario


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("simulate")(simulate)


DATA_FILES = ("result.npz", "result.csv", "metrics.json")
FIGURE_FILES = ("workspace.png", "time_series.png", "energy.png")


def _outputs(folder: Path, figures: bool, animation: bool) -> list[Path]:
    """The files a run writes into ``folder``."""
    names = list(DATA_FILES)
    if figures:
        names += [*FIGURE_FILES, *(["run.gif"] if animation else [])]
    return [folder / n for n in names]


def _format_metrics(metrics: dict[str, Any]) -> str:
    from plant.display import format_value

    width = max(len(k) for k in metrics)
    return "\n".join(f"  {k:<{width}}  {format_value(v)}" for k, v in metrics.items())


def _run(spec: "Scenario", duration: float | None, *, quiet: bool) -> "SimResult":
    """Simulate ``spec``, reporting the simulated time on stderr unless ``quiet``."""
    from plant.simulate import simulate as run

    total = float(duration if duration is not None else spec.simulation.duration)
    with progress(total, f"simulating {spec.name}", unit="s", quiet=quiet) as bar:
        result = run(spec, duration=duration, progress=bar.update_to)
        bar.finish()  # a run that stopped at its goal is complete, not 40 % done
        return result


def _write_data(result: "SimResult", folder: Path) -> dict[str, Any]:
    """Write ``result.npz``, ``result.csv`` and ``metrics.json`` to ``folder``; the metrics."""
    import json

    from fuzzyrled.io.atomic import write_text

    folder.mkdir(parents=True, exist_ok=True)
    result.save_npz(folder / "result.npz")
    result.save_csv(folder / "result.csv")
    metrics: dict[str, Any] = result.metrics.to_dict()
    write_text(folder / "metrics.json", json.dumps(metrics, indent=2) + "\n")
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
    force: Force = False,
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

    if out is not None:  # before the run: an hour of simulation must not end in a refusal
        refuse_existing(_outputs(out, figures, animation), force)
    with user_errors():
        spec = load_scenario(scenario)
        if ruleset is not None:
            planner = spec.planner.model_copy(update={"ruleset": _ruleset_source(ruleset)})
            spec = spec.model_copy(update={"planner": planner})
        from plant.bounds import robust_bound_warnings

        for message in robust_bound_warnings([spec]):
            typer.echo(f"warning: {message}", err=True)
        tell_compiling(spec)
        try:
            result = _run(spec, duration, quiet=quiet)
        except KeyboardInterrupt:
            fail("\ninterrupted: the run stopped, nothing was written", EXIT_INTERRUPTED)
        folder = out if out is not None else run_folder(spec.name)
        metrics = _write_data(result, folder)
        written = _write_figures(result, spec, folder, animation) if figures else []
    if as_json:
        typer.echo(json.dumps(metrics, indent=2))
    else:
        typer.echo(f"scenario {spec.name}: {result.status}")
        if result.status in ("diverged", "stalled") and result.message:
            typer.echo(f"  {result.message}")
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
