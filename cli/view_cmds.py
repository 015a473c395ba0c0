"""Commands that draw a ruleset: ``plot`` (membership functions), ``surface`` (control surface).

The figures' default names and how they are written: :mod:`cli._figures`.
"""

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any

import typer

from cli._common import (
    DEFAULT_DPI,
    Dpi,
    load_ruleset,
    parse_point,
    stdout_is_terminal,
    user_errors,
)
from cli._figures import save_figure, stem
from cli._output import Force, refuse_existing

PROGRESS_POINTS = 250_000
"""Grids of at least this many points show a progress bar (on a terminal)."""


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("plot")(plot)
    app.command("surface")(surface)


def plot(
    file: Annotated[str, typer.Argument(help="Ruleset file (or built-in name).")],
    var: Annotated[
        list[str] | None,
        typer.Option("--var", help="Variable to draw (repeatable); all by default."),
    ] = None,
    out: Annotated[Path, typer.Option("--out", help="Directory to write the PNG files to.")] = Path(
        "."
    ),
    each: Annotated[
        bool, typer.Option("--each", help="One PNG per variable instead of one with all.")
    ] = False,
    dpi: Dpi = DEFAULT_DPI,
    force: Force = False,
) -> None:
    """Draw membership functions: one PNG with a panel per variable (or one PNG each)."""
    from fuzzyrled import plots

    with user_errors():
        rs = load_ruleset(file)
        names = list(var or [*rs.inputs, *rs.outputs])
        out.mkdir(parents=True, exist_ok=True)
        if each:
            figures = [(f"{stem(rs)}_{n}.png", plots.plot_variables(rs, [n])) for n in names]
        else:
            figures = [(f"{stem(rs)}_variables.png", plots.plot_variables(rs, names))]
    refuse_existing([out / name for name, _ in figures], force)
    for name, fig in figures:
        typer.echo(str(save_figure(fig, out / name, dpi, force=True)))


def surface(
    file: Annotated[str, typer.Argument(help="Ruleset file (or built-in name).")],
    x: Annotated[str | None, typer.Option("--x", help="Input on the horizontal axis.")] = None,
    y: Annotated[str | None, typer.Option("--y", help="Input on the vertical axis.")] = None,
    output: Annotated[str | None, typer.Option("--output", help="Output to draw.")] = None,
    fix: Annotated[
        list[str] | None,
        typer.Option(
            "--fix",
            help="Value of another input, name=value (repeatable); default: "
            "the middle of its range.",
        ),
    ] = None,
    n: Annotated[int, typer.Option("--n", min=2, max=4001, help="Grid points per axis.")] = 101,
    out: Annotated[
        Path | None, typer.Option("--out", help="PNG file (default <name>_surface_<output>.png).")
    ] = None,
    dpi: Dpi = DEFAULT_DPI,
    force: Force = False,
) -> None:
    """Draw a control surface: heatmap with contours (left) and 3-D view (right), one PNG."""
    from fuzzyrled import plots
    from fuzzyrled.engine import compile

    fixed: dict[str, float] = {}
    for item in fix or []:
        fixed.update(parse_point(item, option="--fix"))
    with user_errors():
        ctl = compile(load_ruleset(file))
        with _progress(n) as step:
            s = plots.surface(ctl, x=x, y=y, output=output, fixed=fixed, n=n, progress=step)
        fig = plots.plot_surface(s)
    path = out or Path(f"{stem(ctl.ruleset)}_surface_{s.z_name}.png")
    typer.echo(str(save_figure(fig, path, dpi, force)))


@contextlib.contextmanager
def _progress(n: int) -> Iterator[Any]:
    """A ``progress(rows_done)`` callback drawing a bar on a terminal for big grids, else None."""
    if n * n < PROGRESS_POINTS or not stdout_is_terminal():
        yield None
        return
    with typer.progressbar(length=n, label="surface") as bar:
        done = [0]

        def step(rows: int) -> None:
            bar.update(rows - done[0])
            done[0] = rows

        yield step
