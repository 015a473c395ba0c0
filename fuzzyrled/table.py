"""The table path: a two-input zero-order Takagi–Sugeno rule table evaluated by cell look-up.

A ruleset *qualifies* (:func:`fuzzyrled.compiler.table_ineligibility` says why one does not)
when it has two inputs whose terms are all piecewise linear, the ``product`` conjunction, the
``general`` activation, and only rules that are un-hedged conjunctions of one term of each input,
with un-hedged consequents on outputs whose terms are constants, defuzzified by a weighted average
or sum without an aggregation operator: the paper's 6 × 5 table. One :class:`Table` per output
then holds everything an evaluation reads, as plain arrays and numbers, and :func:`lookup`
evaluates one point; :func:`lookup_batch` loops over a batch calling it, so a point gives the
same bits alone as inside any batch, by construction.

**The method.** With membership vectors ``μ_r``, ``μ_c`` of the row and the column input, the
rule-weight table ``W`` (``W[i, j]``: summed weights of the rules ``row term i and column term
j``) and the weighted-level table ``F`` (the same weights times the rules' constant levels), the
output is ``(μ_rᵀ F μ_c) / (μ_rᵀ W μ_c)``. Piecewise-linear memberships are linear inside the
cells between the merged breakpoints of each input
(:class:`~fuzzyrled.piecewise.PiecewiseLinearTable`),
so inside a pair of cells both forms are bilinear in the positions ``s, t ∈ [0, 1)`` and
equal the interpolation of their four corner values::

    num = (1 − s)[(1 − t) N00 + t N01] + s[(1 − t) N10 + t N11]

with ``N_ab`` = (left or right end of the row cell)ᵀ F (left or right end of the column cell),
precomputed for every cell pair. A point costs two cell counts, eight gathers and about twenty
flops. The denominator corners are non-negative, so it is accurate to a few ulps relative;
where its four corners are equal (a partition of unity, as in the paper) it is that number
exactly. IEEE-754 arithmetic as written (no fused multiply-add, no reordering).

**From other kernels.** :meth:`fuzzyrled.engine.Controller.table` gives the record, oriented
by input name (``row=``), and a kernel anywhere calls ``value, fired = lookup(table, x_row,
x_col)``: :func:`lookup` is inlined into its caller, so a kernel in another file must list this
file among the sources of its :func:`fuzzyrled.jit.guard_cache` (numba's cache sees only the
caller's file). The record holds numbers only: a string field would cost tens of microseconds
per kernel call (numba unboxes it), so the names stay with the controller.

Importing this module imports numba (see :mod:`fuzzyrled.jit`): only building or evaluating a
table controller does.

Examples
--------
>>> import fuzzyrled
>>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
>>> table = ctl.table("F")
>>> lookup(table, -2.5, -2.0)        # rule 1, FL and BN: LS = 0.5, and some rule fired
(0.5, True)
>>> table.num.shape, table.average     # 8 breakpoints of d, 5 of e: 9 × 6 cell pairs
((9, 6, 2, 2), True)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from fuzzyrled.jit import inline_kernel, kernel
from fuzzyrled.piecewise import PiecewiseLinearTable
from fuzzyrled.types import BoolArray, FloatArray

__all__ = ["Table", "build", "lookup", "lookup_batch", "transposed"]


class Table(NamedTuple):
    """One output of a qualifying ruleset as the kernels read it (see the module docstring).

    ``P`` and ``Q`` are the numbers of distinct breakpoints of the row input's and the column
    input's terms; their cells are ``(-inf, b_0), [b_0, b_1), …, [b_{P−1}, inf)``. Which input
    is the row is chosen by :meth:`fuzzyrled.engine.Controller.table` (``row=``; by default the
    ruleset's first input). Arrays are read-only float64, C-contiguous.

    Attributes
    ----------
    row_breakpoints : ndarray, shape (P,)
        Sorted distinct breakpoints of the row input, in its unit.
    row_origin : ndarray, shape (P + 1,)
        Left end of each row cell (``row_breakpoints[0]`` for the unbounded first one).
    row_inv_width : ndarray, shape (P + 1,)
        ``1 / width`` of each row cell; 0 for the two unbounded cells and for one-point cells
        (a vertical side), whose position ``s`` is then 0.
    col_breakpoints, col_origin, col_inv_width : ndarray, shapes (Q,), (Q + 1,), (Q + 1,)
        The same for the column input.
    num : ndarray, shape (P + 1, Q + 1, 2, 2)
        ``num[i, j, a, b]``: ``μ_rᵀ F μ_c`` at end ``a`` of row cell ``i`` and end ``b`` of
        column cell ``j`` (0: left end, 1: limit at the right end), in the output's unit times
        the rule weights.
    den : ndarray, shape (P + 1, Q + 1, 2, 2)
        The same corners of ``μ_rᵀ W μ_c`` (rule weights only, ``>= 0``).
    average : bool
        True: the weighted average ``num / den``; False: the weighted sum ``num``.
    row_lo, row_hi : float
        Range the row input is clamped to (its ``out_of_range: clamp``); ``-inf, inf`` when it
        is not clamped.
    col_lo, col_hi : float
        The same for the column input.
    fill : float
        The value where no rule fires: the output's ``default`` under ``no_fire: default`` and
        ``hold`` (what a hold gives without a previous value), NaN under ``nan`` and ``error``.
    no_fire_hold : bool
        ``no_fire: hold``: a caller with a previous value keeps it where nothing fired.
    no_fire_error : bool
        ``no_fire: error``: a caller raises where nothing fired (the controller raises
        :class:`~fuzzyrled.errors.NoRuleFiredError`).
    clip_lo, clip_hi : float
        The output's range when it clips (``clip: true``), else ``-inf, inf``.
    """

    row_breakpoints: FloatArray
    row_origin: FloatArray
    row_inv_width: FloatArray
    col_breakpoints: FloatArray
    col_origin: FloatArray
    col_inv_width: FloatArray
    num: FloatArray
    den: FloatArray
    average: bool
    row_lo: float
    row_hi: float
    col_lo: float
    col_hi: float
    fill: float
    no_fire_hold: bool
    no_fire_error: bool
    clip_lo: float
    clip_hi: float


def _frozen(a: npt.ArrayLike) -> FloatArray:
    out: FloatArray = np.ascontiguousarray(a, dtype=np.float64)
    out.flags.writeable = False
    return out


def _corners(
    rows: PiecewiseLinearTable, cols: PiecewiseLinearTable, table: FloatArray
) -> FloatArray:
    """``endᵀ table end`` at the four corners of every cell pair: shape (P + 1, Q + 1, 2, 2)."""
    ends_r = np.stack([rows.left, rows.right], axis=1)  # (P + 1, 2, T_r)
    ends_c = np.stack([cols.left, cols.right], axis=1)  # (Q + 1, 2, T_c)
    return np.einsum("iat,tu,jbu->ijab", ends_r, table, ends_c)


def build(
    rows: PiecewiseLinearTable,
    cols: PiecewiseLinearTable,
    *,
    weights: npt.ArrayLike,
    levels: npt.ArrayLike,
    average: bool = True,
    row_clamp: tuple[float, float] = (-math.inf, math.inf),
    col_clamp: tuple[float, float] = (-math.inf, math.inf),
    fill: float = math.nan,
    no_fire_hold: bool = False,
    no_fire_error: bool = False,
    clip: tuple[float, float] = (-math.inf, math.inf),
) -> Table:
    """The :class:`Table` of one output from its rule tables.

    Parameters
    ----------
    rows, cols : PiecewiseLinearTable
        Membership tables of the row input (T_r terms) and the column input (T_c terms).
    weights : array_like, shape (T_r, T_c)
        ``W``: summed weights of the rules on each (row term, column term), ``>= 0``.
    levels : array_like, shape (T_r, T_c)
        ``F``: summed weights times the rules' constant output levels [output unit].
    average : bool
        Weighted average (True) or weighted sum (False).
    row_clamp, col_clamp : (float, float)
        Clamp range of each input; ``(-inf, inf)``: none.
    fill, no_fire_hold, no_fire_error, clip
        As the fields of :class:`Table` (``clip`` gives ``clip_lo, clip_hi``).

    Returns
    -------
    Table

    Examples
    --------
    >>> from fuzzyrled.terms import Trapezoid
    >>> t = PiecewiseLinearTable.from_terms([Trapezoid(a="-inf", b="-inf", c=0, d=1),
    ...                                      Trapezoid(a=0, b=1, c="inf", d="inf")])
    >>> table = build(t, t, weights=np.ones((2, 2)), levels=[[0.0, 1.0], [1.0, 2.0]])
    >>> table.num.shape, lookup(table, 0.5, 0.25)
    ((3, 3, 2, 2), (0.75, True))
    """
    w = np.asarray(weights, dtype=float)
    f = np.asarray(levels, dtype=float)
    return Table(
        row_breakpoints=rows.breakpoints,
        row_origin=rows.origin,
        row_inv_width=rows.inv_width,
        col_breakpoints=cols.breakpoints,
        col_origin=cols.origin,
        col_inv_width=cols.inv_width,
        num=_frozen(_corners(rows, cols, f)),
        den=_frozen(_corners(rows, cols, w)),
        average=bool(average),
        row_lo=float(row_clamp[0]),
        row_hi=float(row_clamp[1]),
        col_lo=float(col_clamp[0]),
        col_hi=float(col_clamp[1]),
        fill=float(fill),
        no_fire_hold=bool(no_fire_hold),
        no_fire_error=bool(no_fire_error),
        clip_lo=float(clip[0]),
        clip_hi=float(clip[1]),
    )


def transposed(table: Table) -> Table:
    """The same table with the row and the column input swapped.

    Mathematically the same function of the swapped arguments; the interpolation then runs
    in the other order, so results may differ from the original's by an ulp.

    Examples
    --------
    >>> import fuzzyrled
    >>> table = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance")).table("F")
    >>> lookup(transposed(table), -2.0, -2.5)    # (e, d) now
    (0.5, True)
    """
    return table._replace(
        row_breakpoints=table.col_breakpoints,
        row_origin=table.col_origin,
        row_inv_width=table.col_inv_width,
        col_breakpoints=table.row_breakpoints,
        col_origin=table.row_origin,
        col_inv_width=table.row_inv_width,
        num=_frozen(table.num.transpose(1, 0, 3, 2)),
        den=_frozen(table.den.transpose(1, 0, 3, 2)),
        row_lo=table.col_lo,
        row_hi=table.col_hi,
        col_lo=table.row_lo,
        col_hi=table.row_hi,
    )


# -------------------------------------------------------------------- kernels


@inline_kernel
def _clamp(x: float, lo: float, hi: float) -> float:
    """``np.minimum(np.maximum(x, lo), hi)``: NaN stays NaN, a bound replaces a signed zero."""
    x = x if x > lo or x != x else lo
    return x if x < hi or x != x else hi


@inline_kernel
def _cell(breakpoints: FloatArray, x: float) -> int:
    """How many ``breakpoints`` are ``<= x`` (``bisect_right``; NaN: none).

    Counted, one comparison each with no branch: a few times faster than a binary search on
    the paper's 8 breakpoints, whose branches a batch of scattered points mispredicts.
    """
    count = 0
    for k in range(breakpoints.shape[0]):
        count += breakpoints[k] <= x
    return count


@inline_kernel
def _bilinear(corners: FloatArray, i: int, j: int, s: float, t: float) -> float:
    """``(1 − s)[(1 − t) c00 + t c01] + s[(1 − t) c10 + t c11]`` of ``corners[i, j]``."""
    t1 = 1.0 - t
    left = corners[i, j, 0, 0] * t1 + corners[i, j, 0, 1] * t
    right = corners[i, j, 1, 0] * t1 + corners[i, j, 1, 1] * t
    return left * (1.0 - s) + right * s


@inline_kernel
def lookup(table: Table, x_row: float, x_col: float) -> tuple[float, bool]:
    """The output of one point, with the ruleset's clamp, no-fire value and clip.

    Callable from Python and from other numba kernels, into which it is inlined (pass the
    :class:`Table` as it is).

    Parameters
    ----------
    table : Table
        One output of a qualifying ruleset (:meth:`fuzzyrled.engine.Controller.table`).
    x_row, x_col : float
        Values of the row and the column input, in their units. Clamped to ``row_lo..row_hi``
        and ``col_lo..col_hi`` first (a no-op where an input does not clamp). A NaN (or an
        infinity that is not clamped) fires no rule.

    Returns
    -------
    value : float
        Where some rule fired, ``num / den`` (``average``) or ``num``; else ``table.fill`` (the
        default under ``no_fire: default`` and ``hold``, NaN under ``nan`` and ``error``). Then
        clipped to ``clip_lo..clip_hi``. What :class:`~fuzzyrled.engine.Controller` returns for
        the point when called without ``previous``.
    fired : bool
        Whether some rule fired (``den > 0``). Where it is False a ``hold`` caller keeps its
        previous value (already clipped) and an ``error`` caller raises.

    Examples
    --------
    >>> import fuzzyrled
    >>> table = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance")).table("F")
    >>> lookup(table, 9.0, -2.0)       # d clamped to 2.8 (FR), e in BN: LS = 0.5
    (0.5, True)
    >>> lookup(table, float("nan"), 0.0)   # nothing fires: the default
    (0.0, False)
    """
    # every field read once, before any loop: numba then counts no references per point
    row_breakpoints, row_origin = table.row_breakpoints, table.row_origin
    col_breakpoints, col_origin = table.col_breakpoints, table.col_origin
    row_inv_width, col_inv_width = table.row_inv_width, table.col_inv_width
    num, den, average, fill = table.num, table.den, table.average, table.fill
    row_lo, row_hi, col_lo, col_hi = table.row_lo, table.row_hi, table.col_lo, table.col_hi
    clip_lo, clip_hi = table.clip_lo, table.clip_hi
    a = _clamp(x_row, row_lo, row_hi)
    b = _clamp(x_col, col_lo, col_hi)
    i = _cell(row_breakpoints, a)
    j = _cell(col_breakpoints, b)
    s = (a - row_origin[i]) * row_inv_width[i]
    t = (b - col_origin[j]) * col_inv_width[j]
    value_num = _bilinear(num, i, j, s, t)
    d00 = den[i, j, 0, 0]
    if d00 == den[i, j, 0, 1] and d00 == den[i, j, 1, 0] and d00 == den[i, j, 1, 1]:
        value_den = d00  # constant over the cell pair: exactly that number
    else:
        value_den = _bilinear(den, i, j, s, t)
    fired = value_den > 0.0 and value_num == value_num  # a NaN input makes num NaN
    value = fill
    if fired:
        value = value_num / value_den if average else value_num
    if value < clip_lo:
        value = clip_lo
    elif value > clip_hi:
        value = clip_hi
    return value, fired


@kernel
def lookup_batch(
    table: Table, x_row: FloatArray, x_col: FloatArray, value: FloatArray, fired: BoolArray
) -> None:
    """:func:`lookup` at every point of a batch, into ``value`` and ``fired``.

    Parameters
    ----------
    table : Table
    x_row, x_col : ndarray, shape (N,)
        Values of the row and the column input.
    value : ndarray, shape (N,)
        Receives the values (written).
    fired : ndarray of bool, shape (N,)
        Receives whether some rule fired at each point (written).

    Examples
    --------
    >>> import fuzzyrled
    >>> table = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance")).table("F")
    >>> value, fired = np.empty(2), np.empty(2, dtype=bool)
    >>> lookup_batch(table, np.array([-2.5, 2.8]), np.array([-2.0, 0.5]), value, fired)
    >>> value.round(6).tolist(), fired.tolist()
    ([0.5, -0.372449], [True, True])
    """
    for n in range(x_row.shape[0]):
        value[n], fired[n] = lookup(table, x_row[n], x_col[n])
