"""Figures of rulesets and controllers: membership functions, control surfaces, rule tables, rules.

Computing and drawing are apart: :func:`surface` evaluates a controller on a grid (one vectorised
call) and returns a :class:`Surface`; the ``plot_*`` functions draw. Every drawing function takes
an ``ax`` (or ``fig``) to draw into and returns what it drew; without one it makes a new
:class:`matplotlib.figure.Figure` (no pyplot, no global state, so it works headless). Nothing here
calls ``show()``; save with ``fig.savefig("out.png")``.

matplotlib is imported inside the functions: importing :mod:`fuzzyrled.plots` costs nothing.

Colours: output levels (rule-table cells, control surfaces) use a diverging map centred at 0 when
the output range spans 0 (``RdBu_r``: positive red, negative blue) and ``viridis`` otherwise.

Examples
--------
>>> import fuzzyrled
>>> from fuzzyrled import plots
>>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
>>> s = plots.surface(ctl, x="d", y="e", output="F", n=21)
>>> s.z.shape
(21, 21)
>>> ax = plots.plot_surface_heatmap(s)
>>> ax.figure.savefig("/tmp/fuzzyrled-surface-doctest.png", dpi=50)
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from fuzzyrled._types import FloatArray
from fuzzyrled.errors import InputError, suggest

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.colors import Colormap, Normalize
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.axes3d import Axes3D  # type: ignore[import-untyped]

    from fuzzyrled.engine import Aggregate, Controller
    from fuzzyrled.model import Ruleset, Variable
    from fuzzyrled.rules import Expr, Proposition
    from fuzzyrled.terms import TermBase

__all__ = [
    "Surface",
    "level_norm",
    "output_levels",
    "plot_rule_table",
    "plot_rules",
    "plot_surface",
    "plot_surface_3d",
    "plot_surface_heatmap",
    "plot_variable",
    "plot_variables",
    "surface",
]

RESOLUTION = 501
"""Sample points of a membership curve across its variable's range."""

_RANGE_SHADE = "0.94"
_FIRE = "#f2b705"  # fill of fired antecedents and implied consequents
_MARK = "#c0392b"  # input and crisp-output markers
_VIEWER_KEY = (
    "red line: input value / crisp output\nyellow: fired part of each term\n"
    "w: rule strength (Sugeno: stem height at level z)"
)


def _figure(width: float, height: float) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _label(name: str, units: str) -> str:
    return f"{name} [{units}]" if units else name


def _colors(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


# ------------------------------------------------------------------------------------- variables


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
        ax = _figure(6.4, 2.8).add_subplot()
    lo, hi = var.range
    margin = 0.03 * (hi - lo)
    ax.axvspan(lo, hi, color=_RANGE_SHADE, zorder=0, lw=0)
    xs = np.linspace(lo, hi, max(int(resolution), 2))
    formulas = []
    for (tname, term), color in zip(var.terms.items(), _colors(len(var.terms)), strict=True):
        if isinstance(term, Linear):
            formulas.append(_linear_text(tname, term))
            continue
        if isinstance(term, Constant):
            ax.vlines(term.value, 0.0, 1.0, color=color, lw=2.0)
            ax.plot([term.value], [1.0], "o", color=color, ms=6)
            px, py = term.value, 1.0
            lo, hi = min(lo, term.value), max(hi, term.value)
        else:
            ys = term.membership(xs)
            ax.plot(xs, ys, color=color, lw=1.8)
            ax.fill_between(xs, ys, color=color, alpha=0.12, lw=0)
            px, py = _peak(xs, ys)
        ax.annotate(
            tname,
            (px, py),
            xytext=(0, 3),
            textcoords="offset points",
            ha="center",
            va="bottom",
            color=color,
            fontweight="bold",
            fontsize=9,
        )
    if formulas:
        ax.text(
            0.01,
            0.97,
            "\n".join(formulas),
            transform=ax.transAxes,
            va="top",
            ha="left",
            fontsize=8,
            family="monospace",
            bbox={"boxstyle": "round", "fc": "white", "ec": "0.7"},
        )
    ax.set_xlim(lo - margin, hi + margin)
    ax.set_ylim(0.0, 1.18)
    ax.set_yticks([0.0, 0.5, 1.0])
    ax.set_xlabel(_label(name, var.units))
    singletons = all(isinstance(t, Constant | Linear) for t in var.terms.values())
    ax.set_ylabel("singleton" if singletons else "membership μ")
    if var.description:
        ax.set_title(textwrap.shorten(var.description, 90), fontsize=9, loc="left")
    ax.grid(True, axis="y", color="0.85", lw=0.6)
    return ax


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
        _require(name, every, "variable")
    if fig is None:
        fig = _figure(6.4, 0.4 + 2.3 * len(chosen))
    axes = fig.subplots(len(chosen), 1, squeeze=False)[:, 0]
    for ax, name in zip(axes, chosen, strict=True):
        kind = "input" if name in ruleset.inputs else "output"
        plot_variable(ruleset.variable(name), name, ax=ax)
        ax.set_ylabel(f"{kind} {ax.get_ylabel().split()[-1]}")
    fig.suptitle(f"{ruleset.name}: membership functions", fontsize=11)
    return fig


def _require(name: str, choices: Sequence[str], what: str) -> None:
    if name not in choices:
        raise InputError(
            f"unknown {what} '{name}' (expected one of {', '.join(choices)}"
            f"{suggest(name, choices)})"
        )


# ------------------------------------------------------------------------------------- surfaces


@dataclass(frozen=True)
class Surface:
    """A controller output sampled on a grid of two inputs, the others held fixed.

    Attributes
    ----------
    x, y : ndarray, shape (n, n)
        The grid (``numpy.meshgrid`` order: ``x[i, j]`` varies with ``j``), in the inputs' units.
    z : ndarray, shape (n, n)
        The output at each grid point, in the output's unit.
    x_name, y_name, z_name : str
        Input and output names.
    x_units, y_units, z_units : str
        Their units.
    z_range : (float, float)
        The output variable's range (colour limits).
    fixed : dict of str to float
        Values of the other inputs.
    """

    x: FloatArray
    y: FloatArray
    z: FloatArray
    x_name: str
    y_name: str
    z_name: str
    x_units: str = ""
    y_units: str = ""
    z_units: str = ""
    z_range: tuple[float, float] = (0.0, 1.0)
    fixed: dict[str, float] = field(default_factory=dict)

    @property
    def title(self) -> str:
        """``F(d, e)``, with the fixed inputs: ``tip(service, food) | x = 1``."""
        text = f"{self.z_name}({self.x_name}, {self.y_name})"
        if self.fixed:
            text += " | " + ", ".join(f"{k} = {v:g}" for k, v in self.fixed.items())
        return text


def surface(
    ctl: Controller,
    *,
    x: str | None = None,
    y: str | None = None,
    output: str | None = None,
    fixed: Mapping[str, float] | None = None,
    n: int = 101,
    progress: Callable[[int], None] | None = None,
) -> Surface:
    """Sample a controller output on an ``n × n`` grid over the ranges of two inputs.

    The whole grid is one vectorised call of the controller. With ``progress`` the grid is
    evaluated in blocks of rows (same numbers: the controller evaluates rows independently) and
    ``progress(rows_done)`` is called after each block.

    Parameters
    ----------
    ctl : Controller
    x, y : str, optional
        The inputs along the horizontal and vertical axes; the first two inputs by default.
    output : str, optional
        The output to sample; the first by default.
    fixed : mapping of str to float, optional
        Values of the other inputs; an input not given is held at the middle of its range.
    n : int
        Grid points per axis, at least 2.
    progress : callable, optional
        Called with the number of grid rows evaluated so far.

    Returns
    -------
    Surface

    Raises
    ------
    fuzzyrled.errors.InputError
        Unknown or repeated names, fewer than two inputs, ``n < 2``, bad fixed values.

    Examples
    --------
    >>> import fuzzyrled
    >>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("tipper"))
    >>> s = surface(ctl, n=3)
    >>> s.x[0].tolist(), s.y[:, 0].tolist()
    ([0.0, 5.0, 10.0], [0.0, 5.0, 10.0])
    """
    inputs = list(ctl.inputs)
    if len(inputs) < 2:
        raise InputError(
            f"a control surface needs two inputs; ruleset '{ctl.ruleset.name}' has "
            f"{len(inputs)} ({', '.join(inputs)})"
        )
    x = inputs[0] if x is None else x
    y = (inputs[1] if x != inputs[1] else inputs[0]) if y is None else y
    output = ctl.outputs[0] if output is None else output
    _require(x, inputs, "input")
    _require(y, inputs, "input")
    _require(output, list(ctl.outputs), "output")
    if x == y:
        raise InputError(f"x and y are both '{x}': expected two different inputs")
    if int(n) < 2:
        raise InputError(f"expected at least 2 grid points per axis, got n={n}")
    held = _fixed_values(ctl, x, y, fixed or {})
    xv, yv = (ctl.ruleset.inputs[name] for name in (x, y))
    xs = np.linspace(*xv.range, int(n))
    ys = np.linspace(*yv.range, int(n))
    gx, gy = np.meshgrid(xs, ys)
    block = len(ys) if progress is None else max(1, 65_536 // len(xs))
    z = np.empty_like(gx)
    for start in range(0, len(ys), block):
        rows = slice(start, start + block)
        z[rows] = ctl({x: gx[rows], y: gy[rows], **held})[output]
        if progress is not None:
            progress(min(start + block, len(ys)))
    out = ctl.ruleset.outputs[output]
    return Surface(
        x=gx,
        y=gy,
        z=z,
        x_name=x,
        y_name=y,
        z_name=output,
        x_units=xv.units,
        y_units=yv.units,
        z_units=out.units,
        z_range=out.range,
        fixed=held,
    )


def _fixed_values(ctl: Controller, x: str, y: str, fixed: Mapping[str, float]) -> dict[str, float]:
    others = [name for name in ctl.inputs if name not in (x, y)]
    for name in fixed:
        if name in (x, y):
            raise InputError(f"input '{name}' is an axis of the surface; it cannot be fixed")
        _require(name, others, "input to fix")
    held = {}
    for name in others:
        lo, hi = ctl.ruleset.inputs[name].range
        value = float(fixed.get(name, 0.5 * (lo + hi)))
        if not math.isfinite(value):
            raise InputError(f"fixed input '{name}': expected a finite number, got {value}")
        held[name] = value
    return held


def level_norm(lo: float, hi: float, values: ArrayLike = ()) -> tuple[Colormap, Normalize]:
    """Colour map and normalisation of output levels over ``[lo, hi]`` (widened to ``values``).

    Diverging (``RdBu_r``) and symmetric about 0 when the interval spans 0, ``viridis``
    otherwise.

    Examples
    --------
    >>> cmap, norm = level_norm(-1.0, 0.5)
    >>> cmap.name, norm.vmin, norm.vmax
    ('RdBu_r', -1.0, 1.0)
    """
    from matplotlib import colormaps
    from matplotlib.colors import Normalize

    finite = np.asarray(values, dtype=float).reshape(-1)
    finite = finite[np.isfinite(finite)]
    if finite.size:
        lo, hi = min(lo, float(finite.min())), max(hi, float(finite.max()))
    if lo < 0.0 < hi:
        top = max(-lo, hi)
        return colormaps["RdBu_r"], Normalize(-top, top)
    if lo == hi:
        lo, hi = lo - 0.5, hi + 0.5
    return colormaps["viridis"], Normalize(lo, hi)


def _jumps(z: FloatArray, step: float) -> np.ndarray[Any, np.dtype[np.bool_]]:
    """Grid points beside a jump of more than ``step`` (contours would pile up there)."""
    mask = ~np.isfinite(z)
    across = np.abs(np.diff(z, axis=1)) > step
    down = np.abs(np.diff(z, axis=0)) > step
    mask[:, 1:] |= across
    mask[:, :-1] |= across
    mask[1:] |= down
    mask[:-1] |= down
    return mask


def plot_surface_heatmap(s: Surface, *, ax: Axes | None = None, levels: int = 9) -> Axes:
    """Draw a surface as a heatmap with labelled contour lines and a colour bar.

    Parameters
    ----------
    s : Surface
    ax : matplotlib.axes.Axes, optional
        Where to draw; a new figure when omitted.
    levels : int
        Approximate number of contour lines.

    Returns
    -------
    matplotlib.axes.Axes

    Examples
    --------
    >>> import fuzzyrled
    >>> s = surface(fuzzyrled.compile(fuzzyrled.load_builtin("tipper")), n=11)
    >>> plot_surface_heatmap(s).get_xlabel()
    'service [score]'
    """
    from matplotlib.ticker import MaxNLocator

    if ax is None:
        ax = _figure(5.6, 4.4).add_subplot()
    cmap, norm = level_norm(*s.z_range, s.z)
    mesh = ax.pcolormesh(s.x, s.y, s.z, cmap=cmap, norm=norm, shading="nearest", rasterized=True)
    finite = s.z[np.isfinite(s.z)]
    if finite.size and np.ptp(finite) > 0.0:
        ticks = MaxNLocator(levels).tick_values(float(finite.min()), float(finite.max()))
        inner = ticks[(ticks > finite.min()) & (ticks < finite.max())]
        if inner.size:
            z = np.ma.masked_array(s.z, mask=_jumps(s.z, 0.25 * float(np.ptp(finite))))
            lines = ax.contour(s.x, s.y, z, levels=inner, colors="k", linewidths=0.7)
            ax.clabel(lines, fontsize=7, fmt="%g", inline=True)
    bar = ax.figure.colorbar(mesh, ax=ax, shrink=0.9)
    bar.set_label(_label(s.z_name, s.z_units))
    ax.set_xlabel(_label(s.x_name, s.x_units))
    ax.set_ylabel(_label(s.y_name, s.y_units))
    ax.set_title(s.title, fontsize=10)
    return ax


def plot_surface_3d(s: Surface, *, ax: Axes3D | None = None) -> Axes3D:
    """Draw a surface in 3-D.

    Parameters
    ----------
    s : Surface
    ax : mpl_toolkits.mplot3d.axes3d.Axes3D, optional
        A 3-D axes (``fig.add_subplot(projection="3d")``); a new figure when omitted.

    Returns
    -------
    mpl_toolkits.mplot3d.axes3d.Axes3D

    Examples
    --------
    >>> import fuzzyrled
    >>> s = surface(fuzzyrled.compile(fuzzyrled.load_builtin("tipper")), n=11)
    >>> plot_surface_3d(s).get_zlabel()
    'tip [%]'
    """
    if ax is None:
        ax = _figure(5.6, 4.4).add_subplot(projection="3d")
    cmap, norm = level_norm(*s.z_range, s.z)
    count = min(s.z.shape[0], 60)
    ax.plot_surface(
        s.x,
        s.y,
        s.z,
        cmap=cmap,
        norm=norm,
        rcount=count,
        ccount=count,
        lw=0.15,
        edgecolor="0.25",
        antialiased=True,
    )
    ax.set_xlabel(_label(s.x_name, s.x_units))
    ax.set_ylabel(_label(s.y_name, s.y_units))
    ax.set_zlabel(_label(s.z_name, s.z_units), labelpad=4)
    ax.tick_params(labelsize=8)
    ax.view_init(elev=30, azim=-60)
    ax.set_box_aspect(None, zoom=0.95)
    ax.set_title(s.title, fontsize=10)
    return ax


def plot_surface(s: Surface, *, fig: Figure | None = None) -> Figure:
    """Draw a surface as a heatmap (left) and in 3-D (right), side by side.

    Examples
    --------
    >>> import fuzzyrled
    >>> s = surface(fuzzyrled.compile(fuzzyrled.load_builtin("tipper")), n=11)
    >>> len(plot_surface(s).axes)   # heatmap, colour bar, 3-D
    3
    """
    if fig is None:
        fig = _figure(11.0, 4.4)
    plot_surface_heatmap(s, ax=fig.add_subplot(1, 2, 1))
    plot_surface_3d(s, ax=fig.add_subplot(1, 2, 2, projection="3d"))
    return fig


# ------------------------------------------------------------------------------------- rule table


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
    grid = np.full((len(rows), len(columns)), np.nan)
    for i, row in enumerate(rows):
        for j, cell in enumerate(table.cells[row]):
            if cell in levels:
                grid[i, j] = levels[cell]
    if ax is None:
        ax = _figure(0.9 * len(columns) + 2.8, 0.6 * len(rows) + 1.6).add_subplot()
    cmap, norm = level_norm(*out.range, list(levels.values()))
    cmap = cmap.with_extremes(bad="white")
    image = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, norm=norm, aspect="auto")
    for i, row in enumerate(rows):
        for j, cell in enumerate(table.cells[row]):
            empty = cell is None or cell not in levels
            text = "~" if cell is None or cell in ("", "-") else cell
            color = (
                "0.6" if empty or math.isnan(grid[i, j]) else _text_color(cmap(norm(grid[i, j])))
            )
            ax.text(
                j,
                i,
                text,
                ha="center",
                va="center",
                color=color,
                fontsize=10,
                fontweight="bold",
                gid=f"cell {row} {j}",
            )
    ax.set_xticks(range(len(columns)), columns)
    ax.set_yticks(range(len(rows)), rows)
    ax.xaxis.tick_top()
    ax.xaxis.set_label_position("top")
    ax.set_xlabel(_label(table.columns, ruleset.inputs[table.columns].units))
    ax.set_ylabel(_label(table.rows, ruleset.inputs[table.rows].units))
    ax.set_xticks(np.arange(len(columns) + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(len(rows) + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="white", lw=2)
    ax.tick_params(which="minor", length=0)
    ax.tick_params(which="major", length=0)
    for spine in ax.spines.values():
        spine.set_visible(False)
    bar = ax.figure.colorbar(image, ax=ax, shrink=0.95, pad=0.03)
    named = sorted((v, k) for k, v in levels.items() if math.isfinite(v))
    bar.set_ticks([v for v, _ in named], labels=[f"{k} ({v:g})" for v, k in named])
    bar.ax.tick_params(labelsize=8)
    bar.set_label(_label(table.output, out.units))
    ax.set_title(
        f"{ruleset.name}: {table.output} by {table.rows} × {table.columns}", fontsize=10, pad=8
    )
    return ax


# ------------------------------------------------------------------------------------- rule viewer


def _literals(expr: Expr, negated: bool = False) -> Iterator[tuple[Proposition, bool]]:
    """Propositions of an antecedent with whether an odd number of ``not`` encloses each."""
    from fuzzyrled.rules import Not, Proposition

    if isinstance(expr, Proposition):
        yield expr, negated
    elif isinstance(expr, Not):
        yield from _literals(expr.operand, not negated)
    else:
        for operand in expr.operands:
            yield from _literals(operand, negated)


def _proposition_curve(
    term: TermBase | None, prop: Proposition, negated: bool, x: FloatArray
) -> FloatArray:
    """Membership of ``x`` in a proposition, hedges applied as the engine applies them."""
    from fuzzyrled.norms import HEDGES

    if "any" in prop.hedges or term is None:
        mu: FloatArray = np.ones_like(x)
    else:
        mu = term.membership(x)
    for hedge in reversed([h for h in prop.hedges if h != "any"]):
        mu = HEDGES[hedge](mu)
    return 1.0 - mu if negated else mu


def _point(ctl: Controller, point: Mapping[str, ArrayLike]) -> dict[str, float]:
    values = {}
    for name, value in point.items():
        arr = np.asarray(value, dtype=float).reshape(-1)
        if arr.size != 1:
            raise InputError(
                f"input '{name}': expected one value for the rule viewer, got {arr.size}"
            )
        values[name] = float(arr[0])
    return values


def plot_rules(
    ctl: Controller,
    point: Mapping[str, ArrayLike],
    *,
    fig: Figure | None = None,
    max_rules: int = 12,
) -> Figure:
    """Draw the rules fired at one point, in the style of MATLAB's ``plotrule``.

    One row per fired rule (its number and sentence above it): each antecedent's membership
    function with the input marked and the fired part filled, then for each output the rule's
    consequent (Mamdani: the term shaped by the rule's strength; Sugeno: a stem at the level
    ``z`` with the strength ``w`` as height). The last row shows each output's aggregate
    (Mamdani: the aggregated set; Sugeno: every stem) with the crisp value marked.

    Parameters
    ----------
    ctl : Controller
    point : mapping of str to float
        One value per input.
    fig : matplotlib.figure.Figure, optional
        An empty figure to draw into.
    max_rules : int
        Most rules drawn; when more fire, the strongest are drawn (in rule order) and the title
        says how many were left out.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    fuzzyrled.errors.InputError
        As the controller, or when an input has more than one value.

    Examples
    --------
    >>> import fuzzyrled
    >>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("tipper"))
    >>> fig = plot_rules(ctl, {"service": 3.0, "food": 8.0})
    >>> fig.get_suptitle()
    'tipper at service = 3 score, food = 8 score: tip = 18.01 %'
    """
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    values = _point(ctl, point)
    aggregates = ctl.aggregate(values)
    strengths = ctl.firing_strengths(values)[0]
    fired = np.flatnonzero(strengths > 0.0)
    shown = np.sort(fired[np.argsort(-strengths[fired], kind="stable")[: max(int(max_rules), 1)]])
    rs = ctl.ruleset
    n_cols = len(ctl.inputs) + len(ctl.outputs)
    n_rows = len(shown) + 1
    if fig is None:
        fig = _figure(max(6.4, 2.3 * n_cols), 0.5 + 1.05 * n_rows)
    engine = fig.get_layout_engine()
    if isinstance(engine, ConstrainedLayoutEngine):
        engine.set(h_pad=0.12, hspace=0.08)
    axes = fig.subplots(n_rows, n_cols, squeeze=False, sharex="col", sharey=True)
    rules = [s.rule for s in rs.parsed_rules]
    for row, r in enumerate(shown):
        for col, name in enumerate(ctl.inputs):
            _antecedent_panel(axes[row, col], rs, rules[r].antecedent, name, values[name])
        for k, name in enumerate(ctl.outputs):
            _consequent_panel(axes[row, len(ctl.inputs) + k], rs, aggregates[name], name, int(r))
        axes[row, 0].set_ylabel(f"rule {r + 1}", rotation=0, ha="right", va="center")
        axes[row, 0].text(
            0.0,
            1.04,
            textwrap.shorten(ctl.rule_texts[r], 110),
            fontsize=7.5,
            transform=axes[row, 0].transAxes,
            color="0.25",
            in_layout=False,
        )
    for col, name in enumerate(ctl.inputs):
        axes[-1, col].set_axis_off()
        last = axes[max(len(shown) - 1, 0), col]
        last.tick_params(labelbottom=True)
        last.set_xlabel(_label(name, rs.inputs[name].units))
        axes[0, col].set_title(f"{name} = {values[name]:.4g}", fontsize=9, pad=14)
    axes[-1, 0].text(
        0.0,
        0.5,
        _VIEWER_KEY,
        transform=axes[-1, 0].transAxes,
        fontsize=7.5,
        va="center",
        color="0.3",
        in_layout=False,
    )
    for k, name in enumerate(ctl.outputs):
        ax = axes[-1, len(ctl.inputs) + k]
        _aggregate_panel(ax, rs, aggregates[name], name)
        axes[0, len(ctl.inputs) + k].set_title(name, fontsize=9, pad=14)
    if not len(shown):
        axes[-1, 1].text(0.5, 0.5, "no rule fired", ha="center", transform=axes[-1, 1].transAxes)
    fig.suptitle(_viewer_title(ctl, values, aggregates, len(fired) - len(shown)), fontsize=10)
    return fig


def _viewer_title(
    ctl: Controller, values: Mapping[str, float], aggregates: Mapping[str, Aggregate], hidden: int
) -> str:
    rs = ctl.ruleset
    where = ", ".join(
        f"{n} = {values[n]:g}" + (f" {rs.inputs[n].units}" if rs.inputs[n].units else "")
        for n in ctl.inputs
    )
    results = ", ".join(
        f"{n} = {aggregates[n].value[0]:.4g}"
        + (f" {rs.outputs[n].units}" if rs.outputs[n].units else "")
        for n in ctl.outputs
    )
    more = f" ({hidden} more fired rules not shown)" if hidden else ""
    return f"{rs.name} at {where}: {results}{more}"


def _antecedent_panel(ax: Axes, rs: Ruleset, antecedent: Expr, name: str, value: float) -> None:
    var = rs.inputs[name]
    literals = [(p, neg) for p, neg in _literals(antecedent) if p.variable == name]
    _light_axes(ax)
    if not literals:
        ax.set_facecolor("0.97")
        return
    lo, hi = var.range
    ax.set_xlim(lo, hi)
    x = np.linspace(lo, hi, RESOLUTION)
    at = np.array([min(max(value, lo), hi) if var.out_of_range == "clamp" else value])
    labels, ink = [], np.zeros_like(x)
    for prop, negated in literals:
        term = var.terms.get(prop.term)
        mu = _proposition_curve(term, prop, negated, x)
        degree = float(_proposition_curve(term, prop, negated, at)[0])
        ax.plot(x, mu, color="0.2", lw=1.2)
        ax.fill_between(x, np.minimum(mu, degree), color=_FIRE, alpha=0.8, lw=0)
        ink = np.maximum(ink, mu)
        words = " ".join([*prop.hedges, prop.term]).strip()
        labels.append(f"{'not ' if negated else ''}{words}: {degree:.2f}")
    ax.axvline(value, color=_MARK, lw=1.2)
    _corner_text(ax, np.append(x, value), np.append(ink, 1.0), "\n".join(labels))


def _corner_text(ax: Axes, x: FloatArray, y: FloatArray, text: str, **kw: Any) -> None:
    """Write ``text`` in the upper corner (left or right) where the curve ``y(x)`` is lower."""
    lo, hi = ax.get_xlim()
    frac = (np.asarray(x) - lo) / (hi - lo)
    y = np.asarray(y, dtype=float)
    left = float(np.nanmax(y[frac < 0.45], initial=0.0))
    right = float(np.nanmax(y[frac > 0.55], initial=0.0))
    at, ha = (0.98, "right") if right <= left else (0.02, "left")
    ax.text(
        at,
        0.95,
        text,
        transform=ax.transAxes,
        ha=ha,
        va="top",
        fontsize=7.5,
        bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.9},
        **kw,
    )


def _light_axes(ax: Axes) -> None:
    ax.set_ylim(0.0, 1.1)
    ax.set_yticks([0.0, 1.0])
    ax.tick_params(labelsize=7)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)


def _output_limits(rs: Ruleset, name: str, levels: FloatArray) -> tuple[float, float]:
    lo, hi = rs.outputs[name].range
    finite = levels[np.isfinite(levels)]
    if finite.size:
        lo, hi = min(lo, float(finite.min())), max(hi, float(finite.max()))
    pad = 0.04 * (hi - lo)
    return lo - pad, hi + pad


def _consequent_panel(ax: Axes, rs: Ruleset, agg: Aggregate, name: str, rule: int) -> None:
    _light_axes(ax)
    mine = np.flatnonzero(agg.rule == rule)
    if not mine.size:
        ax.set_facecolor("0.97")
        return
    var = rs.outputs[name]
    terms = list(var.terms.items())
    ax.set_xlim(*_output_limits(rs, name, agg.level[0]))
    labels = []
    xs, ys = [np.empty(0)], [np.empty(0)]
    for a in mine:
        tname, term = terms[int(agg.term[a])]
        w = float(agg.degree[0, a])
        if agg.mu.shape[-1]:
            ax.plot(agg.x, term.membership(agg.x), color="0.55", lw=1.0)
            ax.fill_between(agg.x, agg.implied[0, a], color=_FIRE, alpha=0.85, lw=0)
            labels.append(f"{tname}  w = {w:.2f}")
            xs.append(agg.x)
            ys.append(term.membership(agg.x))
        else:
            z = float(agg.level[0, a])
            ax.vlines(z, 0.0, w, color="C0", lw=2.0)
            ax.plot([z], [w], "o", color="C0", ms=5)
            labels.append(f"{tname}  z = {z:.3g}, w = {w:.2f}")
            xs.append(np.array([z]))
            ys.append(np.array([1.0]))
    _corner_text(ax, np.concatenate(xs), np.concatenate(ys), "\n".join(labels))


def _aggregate_panel(ax: Axes, rs: Ruleset, agg: Aggregate, name: str) -> None:
    _light_axes(ax)
    var = rs.outputs[name]
    crisp = float(agg.value[0])
    lo, hi = _output_limits(rs, name, agg.level[0])
    ax.set_xlim(lo, hi)
    if agg.mu.shape[-1]:
        ax.fill_between(agg.x, agg.mu[0], color=_FIRE, alpha=0.85, lw=0)
        ax.plot(agg.x, agg.mu[0], color="0.2", lw=1.0)
    else:
        alive = agg.degree[0] > 0.0
        ax.vlines(agg.level[0, alive], 0.0, agg.degree[0, alive], color="C0", lw=2.0)
        ax.plot(agg.level[0, alive], agg.degree[0, alive], "o", color="C0", ms=5)
    if math.isfinite(crisp):
        ax.axvline(crisp, color=_MARK, lw=2.0)
        right = crisp < 0.5 * (lo + hi)
        ax.annotate(
            f"{name} = {crisp:.4g}",
            (crisp, 1.0),
            xytext=(4 if right else -4, 0),
            textcoords="offset points",
            ha="left" if right else "right",
            va="top",
            fontsize=8,
            color=_MARK,
            fontweight="bold",
        )
    ax.set_xlabel(_label(name, var.units))
    ax.set_title("aggregated", fontsize=8, loc="left")
