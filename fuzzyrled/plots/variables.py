"""Membership functions of a ruleset's variables: one axes per variable, one curve per term.

Examples
--------
>>> import fuzzyrled
>>> from fuzzyrled.plots import plot_variables
>>> fig = plot_variables(fuzzyrled.load_builtin("rled_avoidance"))
>>> len(fig.axes)
3
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.plots.style import (
    RANGE_SHADE,
    RESOLUTION,
    axis_label,
    new_figure,
    require_name,
    term_colors,
)
from fuzzyrled.types import FloatArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from fuzzyrled.model import Ruleset, Variable

__all__ = ["plot_variable", "plot_variables"]


def _peak(xs: FloatArray, ys: FloatArray) -> tuple[float, float]:
    """Middle of the highest plateau of a sampled curve (where its label goes)."""
    top = float(np.nanmax(ys))
    where = np.flatnonzero(ys >= top - 1e-9)
    return float(xs[where].mean()), top


def _linear_text(name: str, term: Any) -> str:
    parts = [f"{c:+g}·{v}" for v, c in term.coefficients.items()]
    parts.append(f"{term.constant:+g}")
    return f"{name} = " + " ".join(parts).lstrip("+")


def plot_variable(
    var: Variable,
    name: str = "",
    *,
    ax: Axes | None = None,
    resolution: int = RESOLUTION,
) -> Axes:
    """Draw the terms of one variable over its range.

    Membership terms are curves (filled lightly) labelled at their peak; Sugeno constants are
    stems of height 1 at their value; linear (first-order Sugeno) terms, which have no shape on
    this axis, are listed as formulas. The range of the variable is shaded.

    Parameters
    ----------
    var : Variable
        An input or output variable of a ruleset.
    name : str
        Its name, for the axis label.
    ax : matplotlib.axes.Axes, optional
        Where to draw; a new figure when omitted.
    resolution : int
        Sample points of each curve across the range.

    Returns
    -------
    matplotlib.axes.Axes

    Examples
    --------
    >>> import fuzzyrled
    >>> rs = fuzzyrled.load_builtin("rled_avoidance")
    >>> ax = plot_variable(rs.inputs["d"], "d")
    >>> ax.get_xlabel()
    'd [m]'
    """
    from fuzzyrled.terms import Constant, Linear

    if ax is None:
        ax = new_figure(6.4, 2.8).add_subplot()
    lo, hi = var.range
    margin = 0.03 * (hi - lo)
    ax.axvspan(lo, hi, color=RANGE_SHADE, zorder=0, lw=0)
    xs = np.linspace(lo, hi, max(int(resolution), 2))
    formulas = []
    for (tname, term), color in zip(var.terms.items(), term_colors(len(var.terms)), strict=True):
        if isinstance(term, Linear):
            formulas.append(_linear_text(tname, term))
            continue
        if isinstance(term, Constant):
            lo, hi = min(lo, term.value), max(hi, term.value)
        _draw_term(ax, tname, term, xs, color)
    if formulas:
        ax.text(0.01, 0.97, "\n".join(formulas), transform=ax.transAxes, va="top", ha="left",
                fontsize=8, family="monospace",
                bbox={"boxstyle": "round", "fc": "white", "ec": "0.7"})  # fmt: skip
    ax.set_xlim(lo - margin, hi + margin)
    ax.set_ylim(0.0, 1.18)
    ax.set_yticks([0.0, 0.5, 1.0])
    ax.set_xlabel(axis_label(name, var.units))
    singletons = all(isinstance(t, Constant | Linear) for t in var.terms.values())
    ax.set_ylabel("singleton" if singletons else "membership μ")
    if var.description:
        ax.set_title(textwrap.shorten(var.description, 90), fontsize=9, loc="left")
    ax.grid(True, axis="y", color="0.85", lw=0.6)
    return ax


def _draw_term(ax: Axes, name: str, term: Any, xs: FloatArray, color: Any) -> None:
    """Draw one term: a constant as a stem, a membership term as a curve; its name at its peak."""
    from fuzzyrled.terms import Constant

    if isinstance(term, Constant):
        ax.vlines(term.value, 0.0, 1.0, color=color, lw=2.0)
        ax.plot([term.value], [1.0], "o", color=color, ms=6)
        px, py = term.value, 1.0
    else:
        ys = term.membership(xs)
        ax.plot(xs, ys, color=color, lw=1.8)
        ax.fill_between(xs, ys, color=color, alpha=0.12, lw=0)
        px, py = _peak(xs, ys)
    ax.annotate(name, (px, py), xytext=(0, 3), textcoords="offset points", ha="center",
                va="bottom", color=color, fontweight="bold", fontsize=9)  # fmt: skip


def plot_variables(
    ruleset: Ruleset, names: Sequence[str] | None = None, *, fig: Figure | None = None
) -> Figure:
    """Draw every variable (or the named ones) of a ruleset, one panel each, stacked.

    Parameters
    ----------
    ruleset : Ruleset
    names : sequence of str, optional
        Variables to draw, in this order; all inputs then all outputs by default.
    fig : matplotlib.figure.Figure, optional
        An empty figure to draw into.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    fuzzyrled.errors.InputError
        For an unknown variable name.

    Examples
    --------
    >>> import fuzzyrled
    >>> fig = plot_variables(fuzzyrled.load_builtin("tipper"))
    >>> len(fig.axes)
    3
    """
    every = [*ruleset.inputs, *ruleset.outputs]
    chosen = list(names) if names else every
    for name in chosen:
        require_name(name, every, "variable")
    if fig is None:
        fig = new_figure(6.4, 0.4 + 2.3 * len(chosen))
    axes = fig.subplots(len(chosen), 1, squeeze=False)[:, 0]
    for ax, name in zip(axes, chosen, strict=True):
        kind = "input" if name in ruleset.inputs else "output"
        plot_variable(ruleset.variable(name), name, ax=ax)
        ax.set_ylabel(f"{kind} {ax.get_ylabel().split()[-1]}")
    fig.suptitle(f"{ruleset.name}: membership functions", fontsize=11)
    return fig
