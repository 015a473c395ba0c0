"""Rule tables: rows and columns are the terms of two inputs, cells the output levels."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from fuzzyrled.errors import InputError
from fuzzyrled.plots.style import axis_label, format_number, level_norm, new_figure
from fuzzyrled.types import FloatArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from fuzzyrled.model import Ruleset, Variable
    from fuzzyrled.terms_base import TermBase

__all__ = ["consequent_text", "output_levels", "plot_rule_table"]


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
        else:  # + 0.0: a centroid that rounds to -0.0 is 0
            levels[name] = round(float(centroid(x, term.membership(x)[None, :])[0]), 9) + 0.0
    return levels


def consequent_text(term: TermBase) -> str:
    """A Sugeno consequent as text: ``"= 0.5"`` (a constant), ``"= x + 0.5·v − 2"`` (linear).

    Coefficients of 1 are left out, signs are minus signs, and ``-0`` reads ``0``; other terms
    (fuzzy sets) give ``""``.

    Examples
    --------
    >>> from fuzzyrled.terms import Constant, Linear
    >>> consequent_text(Linear(coefficients={"x": 1.0, "v": -0.5}, constant=2.0))
    '= x − 0.5·v + 2'
    >>> consequent_text(Constant(value=-0.0))
    '= 0'
    """
    from fuzzyrled.terms import Constant, Linear

    if isinstance(term, Constant):
        return f"= {format_number(term.value)}"
    if not isinstance(term, Linear):
        return ""
    parts = []
    for name, c in term.coefficients.items():
        if c == 0:
            continue
        size = "" if abs(c) == 1 else f"{format_number(abs(c))}·"
        parts.append(("− " if c < 0 else "+ ") + size + name)
    if term.constant != 0 or not parts:
        parts.append(("− " if term.constant < 0 else "+ ") + format_number(abs(term.constant)))
    text = " ".join(parts)
    return "= " + (text[2:] if text.startswith("+ ") else "−" + text[2:])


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
    from fuzzyrled.terms import Linear

    out = ruleset.outputs[table.output]
    first_order = any(isinstance(t, Linear) for t in out.terms.values())
    if ax is None:
        width = (1.7 if first_order else 0.9) * len(columns) + 2.8
        ax = new_figure(width, (0.8 if first_order else 0.6) * len(rows) + 1.6).add_subplot()
    if first_order:
        _formula_cells(ax, table.cells, out.terms, len(columns), table.output)
    else:
        _level_cells(ax, table.cells, output_levels(out), len(columns), table.output, out)
    _grid_axes(ax, columns, rows)
    ax.set_xlabel(axis_label(table.columns, ruleset.inputs[table.columns].units))
    ax.set_ylabel(axis_label(table.rows, ruleset.inputs[table.rows].units))
    kind = " (first-order Sugeno: each cell's consequent)" if first_order else ""
    ax.set_title(
        f"{ruleset.name}: {table.output} by {table.rows} × {table.columns}{kind}",
        fontsize=10,
        pad=8,
    )
    return ax


def _cell_text(cell: str | None) -> str:
    return "~" if cell is None or cell in ("", "-") else cell


def _level_cells(
    ax: Axes,
    cells: Mapping[str, Sequence[str | None]],
    levels: Mapping[str, float],
    n_columns: int,
    name: str,
    out: Variable,
) -> None:
    """Cells coloured by their output level, named, and a colour bar of the named levels."""
    grid = _level_grid(cells, levels, n_columns)
    cmap, norm = level_norm(*out.range, list(levels.values()))
    cmap = cmap.with_extremes(bad="white")
    image = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, norm=norm, aspect="auto")
    for i, (row, names) in enumerate(cells.items()):
        for j, cell in enumerate(names):
            empty = cell is None or cell not in levels or math.isnan(grid[i, j])
            color = "0.6" if empty else _text_color(cmap(norm(grid[i, j])))
            ax.text(j, i, _cell_text(cell), ha="center", va="center", color=color, fontsize=10,
                    fontweight="bold", gid=f"cell {row} {j}")  # fmt: skip
    bar = ax.figure.colorbar(image, ax=ax, shrink=0.95, pad=0.03)
    named = sorted((v, k) for k, v in levels.items() if math.isfinite(v))
    bar.set_ticks([v for v, _ in named], labels=[f"{k} ({format_number(v)})" for v, k in named])
    bar.ax.tick_params(labelsize=8)
    bar.set_label(axis_label(name, out.units))


def _formula_cells(
    ax: Axes,
    cells: Mapping[str, Sequence[str | None]],
    terms: Mapping[str, TermBase],
    n_columns: int,
    output: str,
) -> None:
    """First-order Sugeno cells: the term's name and its consequent formula; no colours."""
    from matplotlib.colors import ListedColormap

    grid = np.full((len(cells), n_columns), np.nan)
    for i, (row, names) in enumerate(cells.items()):
        for j, cell in enumerate(names):
            term = terms.get(cell) if cell is not None else None
            if term is not None:
                grid[i, j] = 0.0
            ax.text(j, i - 0.12, _cell_text(cell), ha="center", va="center", fontsize=10,
                    fontweight="bold", color="black" if term else "0.6",
                    gid=f"cell {row} {j}")  # fmt: skip
            if term is not None:
                formula = f"{output} {consequent_text(term)}"
                ax.text(j, i + 0.2, formula, ha="center", va="center", fontsize=8, color="0.2",
                        gid=f"formula {row} {j}")  # fmt: skip
    cmap = ListedColormap(["#eef2f7"]).with_extremes(bad="white")
    ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto")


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
