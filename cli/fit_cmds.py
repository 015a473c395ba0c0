"""``fuzzyrled fit``: fit a ruleset's numbers to input/output data (:mod:`fuzzyrled.fitting`)."""

from pathlib import Path
from typing import Annotated

import typer

from cli._common import EXIT_USAGE, fail, load_ruleset, user_errors


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("fit")(fit)


def fit(
    ruleset: Annotated[str, typer.Argument(help="Ruleset file or built-in name (the start).")],
    data: Annotated[
        Path, typer.Argument(help="CSV file with a header naming the ruleset's variables.")
    ],
    out: Annotated[Path, typer.Option("--out", help="Folder for the results.")],
    holdout: Annotated[
        float | None,
        typer.Option("--holdout", help="Fraction of the rows, the last ones, kept for checking."),
    ] = None,
    k_fold: Annotated[
        int | None, typer.Option("--k-fold", min=2, help="K contiguous folds instead.")
    ] = None,
    method: Annotated[
        str, typer.Option("--method", help="auto (hybrid when it applies), hybrid, cmaes or de.")
    ] = "auto",
    epochs: Annotated[int, typer.Option("--epochs", min=1, help="Hybrid-rule epochs.")] = 200,
    premise_step: Annotated[
        str,
        typer.Option(
            "--premise-step",
            help="Hybrid rule's premise step: lm (Levenberg-Marquardt) or gd (Jang's gradient "
            "descent with his step-length heuristic).",
        ),
    ] = "lm",
    step_size: Annotated[
        float, typer.Option("--step-size", help="Initial gd step length (> 0).")
    ] = 0.01,
    generations: Annotated[
        int, typer.Option("--generations", min=1, help="Derivative-free generations.")
    ] = 100,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed (derivative-free).")] = 0,
) -> None:
    """Fit a ruleset to data: the hybrid rule of ANFIS for Sugeno, CMA-ES or DE otherwise.

    Writes OUT/ruleset.yaml, report.json, predicted.png and error.png; prints the training and
    checking RMSE (computed by the engine on the fitted ruleset).
    """
    from fuzzyrled.fitting.api import fit as fit_ruleset
    from fuzzyrled.fitting.api import write_fit
    from fuzzyrled.fitting.data import read_csv

    if holdout is not None and k_fold is not None:
        fail("--holdout and --k-fold: expected one of them, got both", EXIT_USAGE)
    if method not in ("auto", "hybrid", "cmaes", "de"):
        fail(f"--method: expected auto, hybrid, cmaes or de, got {method!r}", EXIT_USAGE)
    if premise_step not in ("lm", "gd"):
        fail(f"--premise-step: expected lm or gd, got {premise_step!r}", EXIT_USAGE)
    if not step_size > 0:
        fail(f"--step-size: expected a number > 0, got {step_size:g}", EXIT_USAGE)
    with user_errors():
        start = load_ruleset(ruleset)
        table = read_csv(data)
        try:
            result = fit_ruleset(
                start, table, holdout_fraction=holdout or 0.0, folds=k_fold,
                method=method,  # type: ignore[arg-type]
                epochs=epochs, premise_step=premise_step,  # type: ignore[arg-type]
                step_size=step_size, generations=generations, seed=seed,
            )
        except ValueError as exc:
            fail(str(exc))
        files = write_fit(result, out)
    check = "-" if result.check_rows.size == 0 and k_fold is None else f"{result.check_rmse:.4g}"
    typer.echo(
        f"fit {start.name} to {data} ({len(result.target)} rows) by {result.method}: "
        f"training RMSE {result.train_rmse:.4g}, checking RMSE {check}"
        + (f" (mean of {k_fold} folds)" if k_fold else "")
        + f", {result.seconds:.2f} s"
    )
    typer.echo("wrote " + ", ".join(str(f) for f in files))
