"""The rule viewer: the rules fired at one input point, in the style of MATLAB's ``plotrule``.

One row per fired rule (antecedent terms with the fired part filled, the consequent shaped by
the rule's strength), and a last row with each output's aggregate and crisp value.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from fuzzyrled.errors import InputError
from fuzzyrled.plots.style import FIRE, MARK, RESOLUTION, axis_label, new_figure
from fuzzyrled.types import FloatArray, IntArray

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from fuzzyrled.engine import Aggregate, Controller
    from fuzzyrled.model import Ruleset
    from fuzzyrled.rules import Expr, Proposition
    from fuzzyrled.terms import TermBase

__all__ = ["plot_rules"]

#: Inches of the viewer's figure that are not panels: the title, column titles, axis labels.
_FIXED_HEIGHT = 1.5
#: Inches per row of panels: enough for a term, its labels and the rule's sentence above it,
#: however few rules fire (the figure grows with the rows, the panels do not shrink).
_ROW_HEIGHT = 1.05

_VIEWER_KEY = (
    "red line: input value / crisp output\nyellow: fired part of each term\n"
    "w: rule strength (Sugeno: stem height at level z)"
)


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
    fired, shown = _rules_to_show(ctl.firing_strengths(values)[0], max_rules)
    rs = ctl.ruleset
    n_cols = len(ctl.inputs) + len(ctl.outputs)
    n_rows = len(shown) + 1
    if fig is None:
        fig = new_figure(max(6.4, 2.3 * n_cols), _FIXED_HEIGHT + _ROW_HEIGHT * n_rows)
    engine = fig.get_layout_engine()
    if isinstance(engine, ConstrainedLayoutEngine):
        engine.set(h_pad=0.12, hspace=0.08)
    axes = fig.subplots(n_rows, n_cols, squeeze=False, sharex="col", sharey=True)
    for row, r in enumerate(shown):
        _rule_row(axes[row], ctl, int(r), values, aggregates)
    for col, name in enumerate(ctl.inputs):
        axes[-1, col].set_axis_off()
        last = axes[max(len(shown) - 1, 0), col]
        last.tick_params(labelbottom=True)
        last.set_xlabel(axis_label(name, rs.inputs[name].units))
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


def _rules_to_show(strengths: FloatArray, max_rules: int) -> tuple[IntArray, IntArray]:
    """The fired rules, and the at most ``max_rules`` strongest of them in rule order."""
    fired = np.flatnonzero(strengths > 0.0)
    strongest = np.argsort(-strengths[fired], kind="stable")[: max(int(max_rules), 1)]
    return fired, np.sort(fired[strongest])


def _rule_row(
    axes: Sequence[Axes],
    ctl: Controller,
    r: int,
    values: Mapping[str, float],
    aggregates: Mapping[str, Aggregate],
) -> None:
    """One rule: its antecedent on each input, its consequent on each output, its sentence."""
    rs = ctl.ruleset
    antecedent = rs.parsed_rules[r].rule.antecedent
    for col, name in enumerate(ctl.inputs):
        _antecedent_panel(axes[col], rs, antecedent, name, values[name])
    for k, name in enumerate(ctl.outputs):
        _consequent_panel(axes[len(ctl.inputs) + k], rs, aggregates[name], name, r)
    axes[0].set_ylabel(f"rule {r + 1}", rotation=0, ha="right", va="center")
    axes[0].text(
        0.0,
        1.04,
        textwrap.shorten(ctl.rule_texts[r], 110),
        fontsize=7.5,
        transform=axes[0].transAxes,
        color="0.25",
        in_layout=False,
    )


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
    from fuzzyrled.rules import literals as propositions_of

    literals = [(p, neg) for p, neg in propositions_of(antecedent) if p.variable == name]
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
        ax.fill_between(x, np.minimum(mu, degree), color=FIRE, alpha=0.8, lw=0)
        ink = np.maximum(ink, mu)
        words = " ".join([*prop.hedges, prop.term]).strip()
        labels.append(f"{'not ' if negated else ''}{words}: {degree:.2f}")
    ax.axvline(value, color=MARK, lw=1.2)
    _corner_text(ax, x, ink, "\n".join(labels))  # over the thin input line rather than the curve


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
            ax.fill_between(agg.x, agg.implied[0, a], color=FIRE, alpha=0.85, lw=0)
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
        ax.fill_between(agg.x, agg.mu[0], color=FIRE, alpha=0.85, lw=0)
        ax.plot(agg.x, agg.mu[0], color="0.2", lw=1.0)
    else:
        alive = agg.degree[0] > 0.0
        ax.vlines(agg.level[0, alive], 0.0, agg.degree[0, alive], color="C0", lw=2.0)
        ax.plot(agg.level[0, alive], agg.degree[0, alive], "o", color="C0", ms=5)
    if math.isfinite(crisp):
        ax.axvline(crisp, color=MARK, lw=2.0)
        right = crisp < 0.5 * (lo + hi)
        ax.annotate(
            f"{name} = {crisp:.4g}",
            (crisp, 1.0),
            xytext=(4 if right else -4, 0),
            textcoords="offset points",
            ha="left" if right else "right",
            va="top",
            fontsize=8,
            color=MARK,
            fontweight="bold",
        )
    ax.set_xlabel(axis_label(name, var.units))
    ax.set_title("aggregated", fontsize=8, loc="left")
