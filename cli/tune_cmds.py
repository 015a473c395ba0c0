"""``fuzzyrled tune``: tune a planner ruleset against closed-loop Monte Carlo runs (plant.tune)."""

import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from cli._common import EXIT_USAGE, Scheduler, Workers, fail, tell_compiling, user_errors

if TYPE_CHECKING:
    from collections.abc import Callable

    from fuzzyrled.fitting.tuner import Progress

EXIT_INTERRUPTED = 130


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("tune")(tune)


def _ruleset_file(source: str) -> Path:
    from fuzzyrled.io.yaml import builtin_names, builtin_path

    path = Path(source)
    if not path.exists() and source in builtin_names():
        return builtin_path(source)
    if not path.exists():
        fail(f"{source}: no such ruleset file (built-in names: {', '.join(builtin_names())})")
    return path


def _weights(text: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in filter(None, (i.strip() for i in text.split(","))):
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value) if sep else 1.0
        except ValueError:
            fail(f"--weights: {name}: expected a number, got {value!r}", EXIT_USAGE)
    return out


def tune(
    ruleset: Annotated[str, typer.Argument(help="Planner ruleset file or built-in name.")],
    out: Annotated[Path, typer.Option("--out", help="Folder for the results.")],
    scenario: Annotated[
        str, typer.Option("--scenario", help="Scenario file or built-in name.")
    ] = "paper_case1",
    samples: Annotated[
        int, typer.Option("--samples", min=1, help="Monte Carlo samples per candidate.")
    ] = 32,
    vary: Annotated[
        list[str] | None, typer.Option("--vary", help="What the samples vary (as sweep --vary).")
    ] = None,
    budget: Annotated[
        str, typer.Option("--budget", help="Wall-time budget: 90s, 10m, 1h.")
    ] = "10m",
    generations: Annotated[
        int, typer.Option("--generations", min=1, help="Most generations.")
    ] = 1000,
    workers: Workers = None,
    scheduler: Scheduler = None,
    tune_specs: Annotated[
        str | None,
        typer.Option(
            "--tune",
            help="What changes, e.g. 'inputs.e.terms,outputs.F.terms,rules.weights' (default: "
            "the ruleset's tuning.tune, else every variable's terms; rules.weights: sentences "
            "ending in 'with W').",
        ),
    ] = None,
    freeze: Annotated[
        list[str] | None,
        typer.Option(
            "--freeze",
            help="A term that stays, e.g. inputs.d.terms.CL (repeatable; default: the ruleset's "
            "tuning.freeze).",
        ),
    ] = None,
    symmetric: Annotated[
        bool | None,
        typer.Option(
            "--symmetric/--asymmetric",
            help="Mirror symmetric variables (keeps an antisymmetric table antisymmetric; "
            "default: the ruleset's tuning.symmetric, else symmetric).",
            show_default=False,
        ),
    ] = None,
    method: Annotated[
        str | None,
        typer.Option("--method", help="cmaes or de (default: tuning.method, else cmaes)."),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of samples and optimiser.")] = 0,
    race: Annotated[
        int, typer.Option("--race", min=1, help="Samples after which a worse candidate stops.")
    ] = 8,
    population: Annotated[
        int | None, typer.Option("--population", min=2, help="Candidates per generation.")
    ] = None,
    sigma: Annotated[
        float, typer.Option("--sigma", min=1e-6, help="Initial step (encoded space).")
    ] = 0.3,
    weights: Annotated[
        str | None,
        typer.Option(
            "--weights",
            help="Cost weights: time, error, clearance, current, energy (a=w,...; default: "
            "tuning.weights, else time=1).",
        ),
    ] = None,
    duration: Annotated[
        float | None, typer.Option("--duration", help="Simulated time per sample [s].")
    ] = None,
    holdout_samples: Annotated[
        int, typer.Option("--holdout-samples", min=0, help="Holdout samples (0: no holdout).")
    ] = 256,
    holdout_seed: Annotated[
        int | None, typer.Option("--holdout-seed", min=0, help="Holdout seed (default seed+1).")
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue the run in --out.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress lines.")] = False,
) -> None:
    """Tune term breakpoints and output levels for success rate, then cost, on seeded samples.

    Writes OUT/NAME.tuned.yaml (the original text, changed numbers replaced in place),
    report.json, table.md (holdout before / after), convergence.png and terms.png.
    """
    import fuzzyrled
    from fuzzyrled.fitting.tuner import parse_budget
    from plant.scenario import load_scenario
    from plant.sweep.vary import parse_vary
    from plant.tune.report import holdout, markdown_table, write_tune
    from plant.tune.run import TuneSettings
    from plant.tune.run import tune as run_tune

    if method is not None and method not in ("cmaes", "de"):
        fail(f"--method: expected cmaes or de, got {method!r}", EXIT_USAGE)
    path = _ruleset_file(ruleset)
    with user_errors():
        fuzzyrled.load(path)  # a located error before anything else runs
        spec = load_scenario(scenario)
        spec = spec.model_copy(
            update={"planner": spec.planner.model_copy(update={"ruleset": str(path.resolve())})}
        )
        variations = parse_vary(vary or [], spec)
        specs = [s.strip() for s in tune_specs.split(",") if s.strip()] if tune_specs else None
        settings = TuneSettings(
            tune=tuple(specs) if specs else None, freeze=tuple(freeze) if freeze else None,
            symmetric=symmetric, method=method, seed=seed, samples=samples, race=race,
            generations=generations, budget_s=parse_budget(budget), population=population,
            sigma=sigma, weights=_weights(weights) if weights is not None else None,
            workers=workers or os.cpu_count() or 1, scheduler=scheduler, duration=duration,
        )
        tell_compiling(spec)
        try:
            result = run_tune(
                path, spec, settings, vary=variations, out=out, resume=resume,
                progress=None if quiet else _printer(),
            )
        except KeyboardInterrupt:
            typer.echo(f"\ninterrupted: continue with --resume --out {out}", err=True)
            raise typer.Exit(EXIT_INTERRUPTED) from None
        if not quiet and sys.stderr.isatty():
            typer.echo("", err=True)  # end the progress line
        summaries = None
        if holdout_samples:
            summaries = holdout(
                result, path.read_text(encoding="utf-8"), spec, vary=variations,
                samples=holdout_samples, seed=seed + 1 if holdout_seed is None else holdout_seed,
                workers=settings.workers, scheduler=scheduler,
            )
        files = write_tune(result, out, stem=path.stem, summaries=summaries)
    s, b = result.start, result.best
    typer.echo(
        f"tuned {path.name} on {samples} samples of {spec.name}: "
        f"failures {s.failures}/{s.samples} -> {b.failures}/{b.samples}, "
        f"{len(result.trace.values)} candidates in {result.elapsed_s:.0f} s "
        f"({result.trace.stopped}), {len(result.changed)} numbers changed"
    )
    if summaries is not None:
        typer.echo(markdown_table(summaries, (path.stem, f"{path.stem}.tuned")))
    typer.echo("wrote " + ", ".join(str(f) for f in files))


def _printer() -> "Callable[[Progress], None]":
    terminal = sys.stderr.isatty()

    def show(p: "Progress") -> None:
        left = "-" if p.left_s is None else f"{p.left_s / 60:.1f} min"
        line = (
            f"generation {p.generation}: {p.evaluations} candidates, best "
            f"{p.best.failures}/{p.best.samples} failures (cost {p.best.cost:.3g}), "
            f"{p.per_minute:.1f} candidates/min, {left} left"
        )
        typer.echo(("\r" + line + "   ") if terminal else line, err=True, nl=not terminal)

    return show
