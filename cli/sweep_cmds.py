"""``fuzzyrled sweep``: Monte Carlo robustness sweeps of a scenario (see :mod:`plant.sweep`)."""

import os
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from cli._common import (
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    Quiet,
    Scheduler,
    Workers,
    fail,
    progress,
    tell_compiling,
    user_errors,
)
from cli._output import Force, refuse_existing, run_folder

if TYPE_CHECKING:
    from plant.sweep import SweepPlan, SweepResult

_VARY_HELP = (
    "What varies, NAME=SPEC items separated by commas (the option may repeat). NAME: payload, "
    "mass, R, L, start.q, obstacle.position, obstacle.velocity (every obstacle; "
    "obstacle[k].position for obstacle k). "
    "SPEC: LOW:HIGH (uniform), ±X or +-X (around the scenario's value, in its unit), ±X% "
    "(relative), or a number. E.g. payload=0:2,mass=±20%,R=±10%,L=±10%,obstacle.velocity=±0.1."
)


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("sweep")(sweep)


REPORT_FILES = (
    "samples.csv", "samples.json", "summary.json", "histograms.png", "clearance_vs_speed.png",
    "chunks",
)
"""What a sweep writes into its folder (besides ``plan.json``)."""


def _check_out(out: Path, force: bool) -> None:
    """A folder without a sweep plan must not hold files the sweep would replace."""
    if not (out / "plan.json").exists():
        refuse_existing([out / name for name in REPORT_FILES], force)


def _percent(rate: dict[str, Any]) -> str:
    if rate["rate"] is None:
        return f"{rate['count']}/{rate['n']}"
    return (
        f"{rate['count']}/{rate['n']}  {100 * rate['rate']:.1f} %  "
        f"[{100 * rate['low']:.1f}, {100 * rate['high']:.1f}] %"
    )


def _median(dist: dict[str, Any]) -> str:
    if dist["median"] is None:
        return "-"
    interval = (
        f" [{dist['median_low']:.4g}, {dist['median_high']:.4g}]"
        if dist["median_low"] is not None
        else ""
    )
    return (
        f"median {dist['median']:.4g}{interval}  (5-95 %: {dist['q05']:.4g} .. "
        f"{dist['q95']:.4g}, n = {dist['n']})"
    )


def _format_summary(summary: dict[str, Any], chunks: int) -> str:
    from plant.results import status_words

    counts = ", ".join(
        f"{'run raised an error' if k == 'error' else status_words(k)} {v}"
        for k, v in summary["statuses"].items()
        if v
    )
    lines = [
        f"sweep {summary['scenario']} · controller {summary['controller']} · "
        f"{summary['samples']} samples (seed {summary['seed']}) · {chunks} chunks",
        f"  vary                 {', '.join(summary['vary']) or '-'}",
        f"  statuses             {counts}",
        f"  success              {_percent(summary['success'])}",
        f"  collision            {_percent(summary['collision'])}",
        f"  min clearance [m]    {_median(summary['min_clearance_m'])}",
        f"  time to goal [s]     {_median(summary['time_to_goal_s'])}",
        f"  final error [deg]    {_median(summary['final_error_deg'])}",
        "  (95 % intervals: Wilson for rates, order statistics for medians)",
    ]
    figure = summary.get("clearance_figure")
    if figure and figure["column"] != "obstacle_speed_mps":
        lines.append(f"  clearance figure     {figure['note']}")
    return "\n".join(lines)


def _plan(
    scenario: str,
    ruleset: str | None,
    vary: list[str],
    samples: int,
    seed: int,
    controller: str | None,
    chunk_size: int,
    duration: float | None,
) -> "SweepPlan":
    """Load, check and draw everything (raises the package's errors)."""
    from plant.scenario import load_scenario
    from plant.sweep import SweepPlan, parse_vary

    spec = load_scenario(scenario)
    if ruleset is not None:
        path = Path(ruleset)
        source = str(path.resolve()) if path.exists() else ruleset
        planner = spec.planner.model_copy(update={"ruleset": source})
        spec = spec.model_copy(update={"planner": planner})
        spec.ruleset_path()  # an unknown ruleset fails here, with the built-in names
    plan = SweepPlan.create(
        spec,
        vary=parse_vary(vary, spec),
        samples=samples,
        seed=seed,
        controller=controller,
        chunk_size=chunk_size,
        duration=duration,
    )
    plan.check()
    for message in plan.bound_warnings():
        typer.echo(f"warning: {message}", err=True)
    return plan


def sweep(
    scenario: Annotated[
        str, typer.Argument(help="Scenario file or built-in name (default: the paper's case).")
    ] = "paper_case1",
    ruleset: Annotated[
        str | None,
        typer.Option("--ruleset", help="Planner ruleset file or built-in name (overrides)."),
    ] = None,
    samples: Annotated[int, typer.Option("--samples", help="Number of samples N.")] = 64,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the draws (>= 0).")] = 0,
    vary: Annotated[list[str] | None, typer.Option("--vary", help=_VARY_HELP)] = None,
    controller: Annotated[
        str | None,
        typer.Option(
            "--controller",
            help="paper | attraction_only | apf | torque_only (default: the scenario's).",
        ),
    ] = None,
    duration: Annotated[
        float | None, typer.Option("--duration", help="Simulated time in seconds (overrides).")
    ] = None,
    chunk_size: Annotated[
        int,
        typer.Option(
            "--chunk-size",
            help="Samples per chunk: the unit of work and of --resume. Every sample is its own "
            "run, so results depend neither on the chunk size nor on --workers.",
        ),
    ] = 8,
    workers: Workers = None,
    scheduler: Scheduler = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue the sweep in --out from its chunks.")
    ] = False,
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Folder for the results (default: a new one under runs/)."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
    plots: Annotated[
        bool, typer.Option("--plots/--no-plots", help="Write the PNG figures.")
    ] = True,
    force: Force = False,
    quiet: Quiet = False,
) -> None:
    """Monte Carlo sweep: simulate N perturbed copies of a scenario, report rates and spreads."""
    if resume and out is None:
        fail("--resume: expected --out DIR, the folder of the sweep to continue", EXIT_USAGE)
    from plant.sweep import summarize, write_report

    if out is not None:
        _check_out(out, force)
    with user_errors():
        plan = _plan(
            scenario, ruleset, vary or [], samples, seed, controller, chunk_size, duration
        )
        kind = plan.scenario.controller.kind
        folder = out if out is not None else run_folder("sweep", plan.scenario.name, kind)
        tell_compiling(plan.scenario)
        result = _run(plan, folder, workers, scheduler, resume, quiet=quiet)
        for note in result.notes:
            typer.echo(note, err=True)
        written_files = write_report(result, folder, plots=plots)
    summary = summarize(result)
    if as_json:
        import json

        typer.echo(json.dumps(summary, indent=2))
        return
    typer.echo(_format_summary(summary, plan.chunks))
    if result.resumed:
        typer.echo(f"  ({result.resumed} of {plan.chunks} chunks resumed from {folder}/chunks)")
    typer.echo(
        f"results in {folder}{os.sep} ({', '.join(p.name for p in written_files)}, chunks/)"
    )


def _run(
    plan: "SweepPlan",
    folder: Path,
    workers: int | None,
    scheduler: str | None,
    resume: bool,
    *,
    quiet: bool,
) -> "SweepResult":
    """Run the sweep, its progress per sample on stderr; Ctrl-C says how to resume, code 130."""
    from plant.sweep import run_sweep

    try:
        label = f"sweep {plan.scenario.name} ({plan.scenario.controller.kind})"
        with progress(plan.samples, label, unit="samples", quiet=quiet) as bar:
            return run_sweep(
                plan, folder, workers=workers, scheduler=scheduler, resume=resume,
                sample_progress=lambda done, _total: bar.update_to(done),
            )
    except KeyboardInterrupt:
        written = len(list((folder / "chunks").glob("chunk_*.json")))
        typer.echo(
            f"\ninterrupted: {written} of {plan.chunks} chunks are in {folder}/chunks; "
            f"continue with --resume --out {folder}",
            err=True,
        )
        raise typer.Exit(EXIT_INTERRUPTED) from None
