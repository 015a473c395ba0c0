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
from collections.abc import Mapping, Sequence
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
    """Middle of the widest stretch at a sampled curve's top (where its label goes).

    A curve highest at both ends of the range (a "U") is labelled at its first end, not in the
    middle where it is lowest.
    """
    top = float(np.nanmax(ys))
    at_top = np.concatenate([[False], ys >= top - 1e-9, [False]])
    edges = np.flatnonzero(np.diff(at_top.astype(int)))
    starts, ends = edges[::2], edges[1::2] - 1
    widest = int(np.argmax(xs[ends] - xs[starts]))
    return float(0.5 * (xs[starts[widest]] + xs[ends[widest]])), top


def _linear_range(term: Any, ranges: Mapping[str, tuple[float, float]]) -> tuple[float, float]:
    """Least and greatest value of a linear term over the box of the inputs' ranges.

    A linear function takes its extremes at the box's corners: each coefficient times the end
    of its input's range that makes the product least (greatest), plus the constant.
    """
    lo = hi = float(term.constant)
    for name, c in term.coefficients.items():
        a, b = c * ranges[name][0], c * ranges[name][1]
        lo, hi = lo + min(a, b), hi + max(a, b)
    return lo, hi


def plot_variable(
    var: Variable,
    name: str = "",
    *,
    ax: Axes | None = None,
    resolution: int = RESOLUTION,
    input_ranges: Mapping[str, tuple[float, float]] | None = None,
) -> Axes:
    """Draw the terms of one variable over its range.

    Membership terms are curves (filled lightly) labelled at their peak; Sugeno constants are
    stems of height 1 at their value. An output with linear (first-order Sugeno) terms, which
    have no shape on this axis, is drawn as one row per term: a linear term's values over the
    box of the inputs' ranges as a bar (its value at their middle as a dot), a constant as a
    dot, each row's formula on the right. The range of the variable is shaded.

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
    input_ranges : mapping of str to (float, float), optional
        The inputs' ranges, for the values of linear terms (:func:`plot_variables` passes the
        ruleset's); without them a linear term shows its formula only.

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
    from fuzzyrled.terms import Linear

    if ax is None:
        ax = new_figure(6.4, 2.8).add_subplot()
    if any(isinstance(t, Linear) for t in var.terms.values()):
        _draw_consequents(ax, var, name, input_ranges or {})
    else:
        _draw_terms(ax, var, resolution)
    ax.set_xlabel(axis_label(name, var.units))
    if var.description:
        ax.set_title(textwrap.shorten(var.description, 90), fontsize=9, loc="left")
    return ax


def _draw_terms(ax: Axes, var: Variable, resolution: int) -> None:
    """Membership curves and Sugeno constants (stems) over the shaded range."""
    from fuzzyrled.terms import Constant

    lo, hi = var.range
    margin = 0.03 * (hi - lo)
    ax.axvspan(lo, hi, color=RANGE_SHADE, zorder=0, lw=0)
    xs = np.linspace(lo, hi, max(int(resolution), 2))
    for (tname, term), color in zip(var.terms.items(), term_colors(len(var.terms)), strict=True):
        if isinstance(term, Constant):
            lo, hi = min(lo, term.value), max(hi, term.value)
        _draw_term(ax, tname, term, xs, color)
    ax.set_xlim(lo - margin, hi + margin)
    ax.set_ylim(0.0, 1.18)
    ax.set_yticks([0.0, 0.5, 1.0])
    singletons = all(isinstance(t, Constant) for t in var.terms.values())
    ax.set_ylabel("singleton" if singletons else "membership μ")
    ax.grid(True, axis="y", color="0.85", lw=0.6)


def _draw_consequents(
    ax: Axes, var: Variable, name: str, ranges: Mapping[str, tuple[float, float]]
) -> None:
    """First-order Sugeno terms, one row each, their formulas on the right.

    A linear term's values over the inputs' ranges are a bar (its value at their middle a dot), a
    constant is a dot.
    """
    from fuzzyrled.plots.rule_table import consequent_text
    from fuzzyrled.terms import Constant, Linear

    lo, hi = var.range
    ax.axvspan(lo, hi, color=RANGE_SHADE, zorder=0, lw=0)
    items = list(var.terms.items())
    rows = np.arange(len(items))
    for row, (_, term), color in zip(rows, items, term_colors(len(items)), strict=True):
        if isinstance(term, Linear) and all(v in ranges for v in term.coefficients):
            a, b = _linear_range(term, ranges)
            middle = {v: np.array([0.5 * sum(ranges[v])]) for v in term.coefficients}
            dot = float(term.evaluate(middle, 1)[0])
            ax.hlines(row, a, b, color=color, lw=7, alpha=0.45)
            lo, hi = min(lo, a), max(hi, b)
        elif isinstance(term, Constant):
            dot = float(term.value)
            lo, hi = min(lo, dot), max(hi, dot)
        else:
            continue  # a coefficient of an input not given: the formula alone says it
        ax.plot([dot], [row], "o", color=color, ms=7, mec="k", mew=0.6)
    margin = 0.03 * (hi - lo)
    ax.set_xlim(lo - margin, hi + margin)
    ax.set_ylim(len(items) - 0.5, -0.5)
    ax.set_yticks(rows, [t for t, _ in items])
    right = ax.secondary_yaxis("right")
    right.set_yticks(rows, [f"{name} {consequent_text(term)}" for _, term in items])
    right.tick_params(labelsize=8, length=0)
    ax.set_ylabel("consequent")
    ax.grid(True, axis="x", color="0.85", lw=0.6)
    ax.text(
        0.0, -0.32, "bar: values over the inputs' ranges · dot: at their middle (a constant)",
        transform=ax.transAxes, fontsize=7.5, color="0.35", va="top",
    )  # fmt: skip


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
        ranges = {n: v.range for n, v in ruleset.inputs.items()}
        plot_variable(ruleset.variable(name), name, ax=ax, input_ranges=ranges)
        ax.set_ylabel(f"{kind} {ax.get_ylabel().split()[-1]}")
    fig.suptitle(f"{ruleset.name}: membership functions", fontsize=11)
    return fig
