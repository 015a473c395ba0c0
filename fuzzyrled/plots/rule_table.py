"""Rule tables: rows and columns are the terms of two inputs, cells the output levels."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from fuzzyrled.errors import InputError
from fuzzyrled.plots.style import axis_label, level_norm, new_figure
from fuzzyrled.types import FloatArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from fuzzyrled.model import Ruleset, Variable

__all__ = ["output_levels", "plot_rule_table"]


def output_levels(var: Variable) -> dict[str, float]:
    """The level each output term stands for: a constant's value, a fuzzy set's centroid.

    Linear (first-order Sugeno) terms have no single level: NaN.

    Examples
    --------
    >>> import fuzzyrled
    >>> output_levels(fuzzyrled.load_builtin("tipper").outputs["tip"])["average"]
    15.0
    """
    from fuzzyrled.defuzzify import centroid, universe
    from fuzzyrled.terms import Constant, Linear

    x = universe(*var.range, 2000)
    levels = {}
    for name, term in var.terms.items():
        if isinstance(term, Constant):
            levels[name] = term.value
        elif isinstance(term, Linear):
            levels[name] = math.nan
        else:
            levels[name] = round(float(centroid(x, term.membership(x)[None, :])[0]), 9)
    return levels


def _text_color(rgba: Sequence[float]) -> str:
    luminance = 0.299 * rgba[0] + 0.587 * rgba[1] + 0.114 * rgba[2]
    return "white" if luminance < 0.5 else "black"


def plot_rule_table(ruleset: Ruleset, *, ax: Axes | None = None) -> Axes:
    """Draw the rule table as a grid of cells named and coloured by output level.

    A cell's colour is the level of its output term (see :func:`output_levels`); empty cells
    (no rule) are white and marked ``~``. Each cell text carries the gid ``"cell ROW J"``
    (row term, column index).

    Parameters
    ----------
    ruleset : Ruleset
        A ruleset with a rule table.
    ax : matplotlib.axes.Axes, optional
        Where to draw; a new figure when omitted.

    Returns
    -------
    matplotlib.axes.Axes

    Raises
    ------
    fuzzyrled.errors.InputError
        When the ruleset has no rule table.

    Examples
    --------
    >>> import fuzzyrled
    >>> ax = plot_rule_table(fuzzyrled.load_builtin("rled_avoidance"))
    >>> next(t.get_text() for t in ax.texts if t.get_gid() == "cell BN 0")
    'LS'
    """
    table = ruleset.rules.table
    if table is None:
        raise InputError(
            f"ruleset '{ruleset.name}' has no rule table (its rules are a list); "
            "nothing to draw as a table"
        )
    rows = list(table.cells)
    columns = list(table.column_terms or ruleset.inputs[table.columns].term_names)
    out = ruleset.outputs[table.output]
    levels = output_levels(out)
    grid = _level_grid(table.cells, levels, len(columns))
    if ax is None:
        ax = new_figure(0.9 * len(columns) + 2.8, 0.6 * len(rows) + 1.6).add_subplot()
    cmap, norm = level_norm(*out.range, list(levels.values()))
    cmap = cmap.with_extremes(bad="white")
    image = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, norm=norm, aspect="auto")
    for i, row in enumerate(rows):
        for j, cell in enumerate(table.cells[row]):
            empty = cell is None or cell not in levels or math.isnan(grid[i, j])
            text = "~" if cell is None or cell in ("", "-") else cell
            color = "0.6" if empty else _text_color(cmap(norm(grid[i, j])))
            ax.text(j, i, text, ha="center", va="center", color=color, fontsize=10,
                    fontweight="bold", gid=f"cell {row} {j}")  # fmt: skip
    _grid_axes(ax, columns, rows)
    ax.set_xlabel(axis_label(table.columns, ruleset.inputs[table.columns].units))
    ax.set_ylabel(axis_label(table.rows, ruleset.inputs[table.rows].units))
    bar = ax.figure.colorbar(image, ax=ax, shrink=0.95, pad=0.03)
    named = sorted((v, k) for k, v in levels.items() if math.isfinite(v))
    bar.set_ticks([v for v, _ in named], labels=[f"{k} ({v:g})" for v, k in named])
    bar.ax.tick_params(labelsize=8)
    bar.set_label(axis_label(table.output, out.units))
    ax.set_title(
        f"{ruleset.name}: {table.output} by {table.rows} × {table.columns}", fontsize=10, pad=8
    )
    return ax


def _level_grid(
    cells: Mapping[str, Sequence[str | None]], levels: Mapping[str, float], n_columns: int
) -> FloatArray:
    """Output level of each cell, shape (rows, columns); NaN where no rule or no level."""
    grid = np.full((len(cells), n_columns), np.nan)
    for i, row in enumerate(cells.values()):
        for j, cell in enumerate(row):
            if cell is not None and cell in levels:
                grid[i, j] = levels[cell]
    return grid


def _grid_axes(ax: Axes, columns: Sequence[str], rows: Sequence[str]) -> None:
    """Term names as ticks (columns on top), white lines between the cells, no frame."""
    ax.set_xticks(range(len(columns)), columns)
    ax.set_yticks(range(len(rows)), rows)
    ax.xaxis.tick_top()
    ax.xaxis.set_label_position("top")
    ax.set_xticks(np.arange(len(columns) + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(len(rows) + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="white", lw=2)
    ax.tick_params(which="minor", length=0)
    ax.tick_params(which="major", length=0)
    for spine in ax.spines.values():
        spine.set_visible(False)
