"""Fast kernels of a compiled controller: piecewise-linear tables and the factorised form.

Piecewise-linear membership tables, and the factorised weighted average of a two-input rule table.

Pure functions and frozen tables over plain arrays; :mod:`fuzzyrled.engine` builds them once per
compiled controller and calls them on batches (:mod:`plant.planner` calls them too).

**Piecewise-linear memberships.** Triangles, trapezoids and point lists are linear between their
breakpoints. A :class:`PiecewiseLinearTable` merges the breakpoints ``b_0 < … < b_{P-1}`` of all
terms of one variable into ``P + 1`` cells (``(-inf, b_0)``, ``[b_0, b_1)``, …,
``[b_{P-1}, inf)``) and stores, per cell ``k`` and term ``t``, the membership at the cell's left
end (``left``) and its limit at the right end (``right``). A batch of inputs is located by
counting the breakpoints at or below each value (one comparison per breakpoint, or one
``searchsorted``), and every membership is the convex combination
``μ_t(x) = (1 − s) left[k, t] + s right[k, t]`` with ``s = (x − b_{k−1}) / (b_k − b_{k−1})``:
no cancellation, so each membership keeps its relative accuracy. A vertical side (a breakpoint
and its ``nextafter``) gives a one-point cell, handled exactly.

**The factorised weighted average.** For two inputs with membership vectors ``μ_r``, ``μ_c``,
rule-weight table ``W`` and weighted-level table ``F`` (``W[i, j]`` = summed weights of the rules
``row term i and column term j``, ``F[i, j]`` = the same weights times the rules' constant output
levels), the zero-order Takagi–Sugeno output is ``(μ_rᵀ F μ_c) / (μ_rᵀ W μ_c)``. Inside one pair
of cells both forms are bilinear in ``(s, t)``, so each is the bilinear interpolation of its four
corner values::

    num = (1 − s)[(1 − t) N00 + t N01] + s[(1 − t) N10 + t N11]

with ``N_ab = left/rightᵀ F left/right`` precomputed for every cell pair
(:class:`BilinearTable`). A point costs two cell look-ups, a handful of gathers and about twenty
flops, with no temporary of size N × rules. The denominator corners are non-negative, so the
denominator is computed to a few ulps relative (the general path's accuracy); where every
denominator corner is the same number (a partition of unity, as in the paper's ruleset) it is
that number exactly and is not computed at all.

**Batch sizes.** One formula, three ways to run it: up to :data:`FEW` points numpy's per-call
overhead (about a microsecond per ufunc call, twenty-odd calls per batch) would be the whole
cost, so the same operations are done on Python floats, point by point, from the same table
(the compiled controller's scalar call and the planner's two-point call land here); up to a few
thousand points, on fresh numpy temporaries with one gather per output; beyond, in chunks over
reused scratch buffers. IEEE-754 double arithmetic every way (each ``+``, ``-``, ``*``, ``/``
correctly rounded, no fused multiply-add), the same cell (``bisect`` is
``searchsorted(..., side="right")``), the same operations in the same order, hence the same
bits: a point gives the same result alone as inside any batch (the tests check it bit for bit).

Examples
--------
>>> from fuzzyrled.terms import Triangle
>>> table = PiecewiseLinearTable.from_terms([Triangle(a=0, b=1, c=2), Triangle(a=1, b=2, c=3)])
>>> table.memberships(np.array([0.5, 1.5, 2.0])).tolist()
[[0.5, 0.0], [0.5, 0.5], [0.0, 1.0]]
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from fuzzyrled._types import BoolArray, FloatArray, IntArray

if TYPE_CHECKING:
    from fuzzyrled.model import Ruleset
    from fuzzyrled.terms_base import TermBase

__all__ = [
    "CHUNK",
    "FEW",
    "BilinearTable",
    "FactorisedRuleset",
    "PiecewiseLinearTable",
    "bilinear_weighted_average",
    "locate",
]

CHUNK = 32_768
"""Points evaluated at a time by :func:`bilinear_weighted_average`: about twenty live arrays of
this length (256 KiB each) stay within the second- and third-level caches."""

_COMPARE_MAX = 24
"""Up to this many breakpoints a cell is found by one comparison per breakpoint (cheaper than a
binary search per point); beyond it, by :func:`numpy.searchsorted`."""

_SMALL = 2048
"""Below this many points, :func:`numpy.searchsorted` (one call) beats the comparisons (2 calls
per breakpoint; measured crossover near 2,000 points for the paper's 8 breakpoints): the choice
changes the cost, never the cell."""

FEW = 8
"""Up to this many points, :func:`bilinear_weighted_average` and :class:`FactorisedRuleset` work on
Python floats (see the module docstring): the same bits, without numpy's per-call overhead."""

_FRESH = 4096
"""Below this many points (and above :data:`FEW`), :func:`bilinear_weighted_average` works on
fresh temporaries with one gather per output (fewer numpy calls than the scratch-buffer passes,
which pay off on long batches; measured crossover near 4,000 points)."""

Int8Array = npt.NDArray[np.int8]


# ------------------------------------------------------------------ piecewise-linear tables


def _value_right(xs: FloatArray, ys: FloatArray, p: FloatArray) -> FloatArray:
    """Right-continuous value at ``p`` of the piecewise-linear function through ``(xs, ys)``.

    End values hold outside ``[xs[0], xs[-1]]``; at a repeated ``x`` (a vertical step) the value
    after the step.
    """
    j = np.searchsorted(xs, p, side="right") - 1
    inner = (j >= 0) & (j < len(xs) - 1)
    jj = np.clip(j, 0, len(xs) - 2)
    x0, x1, y0, y1 = xs[jj], xs[jj + 1], ys[jj], ys[jj + 1]
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        on = y0 + (y1 - y0) * ((p - x0) / (x1 - x0))
    out: FloatArray = np.where(inner, on, np.where(j < 0, ys[0], ys[-1]))
    return out


def _value_left(xs: FloatArray, ys: FloatArray, p: FloatArray) -> FloatArray:
    """Left limit at ``p`` of the piecewise-linear function through ``(xs, ys)``."""
    j = np.searchsorted(xs, p, side="left") - 1
    inner = (j >= 0) & (j < len(xs) - 1)
    jj = np.clip(j, 0, len(xs) - 2)
    x0, x1, y0, y1 = xs[jj], xs[jj + 1], ys[jj], ys[jj + 1]
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        on = np.where(p == x1, y1, y0 + (y1 - y0) * ((p - x0) / (x1 - x0)))
    out: FloatArray = np.where(inner, on, np.where(j < 0, ys[0], ys[-1]))
    return out


def _readonly(a: npt.ArrayLike) -> FloatArray:
    arr: FloatArray = np.ascontiguousarray(a, dtype=np.float64)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class PiecewiseLinearTable:
    """All memberships of one variable's piecewise-linear terms as a table over cells.

    Build it with :meth:`from_terms` (or :meth:`from_points`); see the module docstring.

    Attributes
    ----------
    breakpoints : ndarray, shape (P,)
        Sorted distinct breakpoints of all terms, in the variable's unit.
    origin : ndarray, shape (P + 1,)
        Left end of each cell (``breakpoints[0]`` for the first, unbounded one).
    inv_width : ndarray, shape (P + 1,)
        ``1 / width`` of each cell, 0 for the two unbounded cells and for one-point cells.
    left, right : ndarray, shape (P + 1, T)
        Membership of each term at the left end of each cell and its limit at the right end.

    Examples
    --------
    >>> from fuzzyrled.terms import Trapezoid, Triangle
    >>> table = PiecewiseLinearTable.from_terms(
    ...     [Trapezoid(a="-inf", b="-inf", c=0, d=1), Triangle(a=0, b=1, c=2)])
    >>> table.breakpoints.tolist(), table.n_cells, table.n_terms
    ([0.0, 1.0, 2.0], 4, 2)
    >>> table.memberships(np.array([-5.0, 0.25, 1.5, 9.0])).tolist()
    [[1.0, 0.0], [0.75, 0.25], [0.0, 0.5], [0.0, 0.0]]
    """

    breakpoints: FloatArray
    origin: FloatArray
    inv_width: FloatArray
    left: FloatArray
    right: FloatArray
    _left_t: FloatArray = field(init=False, repr=False)  # (T, P + 1): rows per term
    _right_t: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_left_t", _readonly(self.left.T))
        object.__setattr__(self, "_right_t", _readonly(self.right.T))

    @property
    def n_cells(self) -> int:
        """Number of cells, ``P + 1``."""
        return int(self.origin.shape[0])

    @property
    def n_terms(self) -> int:
        """Number of terms T."""
        return int(self.left.shape[1])

    @classmethod
    def from_terms(cls, terms: Sequence[TermBase]) -> PiecewiseLinearTable | None:
        """Table of ``terms`` (in order), or None when one of them is not piecewise linear.

        Parameters
        ----------
        terms : sequence of TermBase
            The terms of one variable; each must give :meth:`~TermBase.piecewise_linear`.

        Returns
        -------
        PiecewiseLinearTable or None
            None for an empty sequence or a curved / Sugeno term.

        Examples
        --------
        >>> from fuzzyrled.terms import Gaussian, Triangle
        >>> PiecewiseLinearTable.from_terms([Gaussian(mean=0, sigma=1)]) is None
        True
        >>> PiecewiseLinearTable.from_terms([Triangle(a=0, b=1, c=2)]).n_cells
        4
        """
        points = []
        for term in terms:
            pl = term.piecewise_linear()
            if pl is None:
                return None
            points.append(pl)
        if not points:
            return None
        return cls.from_points(points)

    @classmethod
    def from_points(cls, points: Sequence[tuple[FloatArray, FloatArray]]) -> PiecewiseLinearTable:
        """Table of piecewise-linear functions given by their breakpoints.

        Parameters
        ----------
        points : sequence of (xs, ys), each ndarray of shape (P_t,)
            Non-decreasing finite ``xs`` (a repeated x is a vertical step) and the values there;
            end values hold outside. At least one function, each with at least one point.

        Returns
        -------
        PiecewiseLinearTable

        Examples
        --------
        >>> t = PiecewiseLinearTable.from_points([(np.array([0.0, 0.0, 1.0]),
        ...                                        np.array([0.0, 1.0, 0.0]))])
        >>> t.memberships(np.array([-0.5, 0.0, 0.5])).ravel().tolist()
        [0.0, 1.0, 0.5]
        """
        curves = [(np.asarray(x, dtype=float), np.asarray(y, dtype=float)) for x, y in points]
        bp = np.unique(np.concatenate([x for x, _ in curves]))
        n = bp.shape[0]
        starts = np.concatenate([bp[:1], bp])  # left end of each cell; cell 0 is (-inf, bp[0])
        ends = np.concatenate([bp, bp[-1:]])
        with np.errstate(divide="ignore", over="ignore"):
            inv = 1.0 / (ends - starts)
        inv[0] = inv[-1] = 0.0
        inv[~np.isfinite(inv)] = 0.0  # one-point cells [p, nextafter(p)) hold only x == p
        left = np.empty((n + 1, len(curves)))
        right = np.empty_like(left)
        for t, (xs, ys) in enumerate(curves):
            left[0, t] = right[0, t] = ys[0]
            left[1:, t] = _value_right(xs, ys, bp)
            right[1:n, t] = _value_left(xs, ys, bp[1:])
            right[n, t] = left[n, t]
        one_point = inv == 0.0
        right[one_point] = left[one_point]  # s = 0 there: the cell's value is its left end
        return cls(
            breakpoints=_readonly(bp),
            origin=_readonly(starts),
            inv_width=_readonly(inv),
            left=_readonly(left),
            right=_readonly(right),
        )

    def locate(self, x: FloatArray) -> tuple[IntArray, FloatArray]:
        """Cell of each point and its position inside the cell.

        Parameters
        ----------
        x : ndarray, shape (N,)
            Crisp values (finite, or NaN: a NaN lands in some cell with a NaN position).

        Returns
        -------
        cell : ndarray of int, shape (N,)
            Number of breakpoints ``<= x``, in ``[0, P]``.
        s : ndarray, shape (N,)
            ``(x − origin[cell]) · inv_width[cell]``, in ``[0, 1)`` (0 in the unbounded and
            one-point cells).

        Examples
        --------
        >>> from fuzzyrled.terms import Triangle
        >>> table = PiecewiseLinearTable.from_terms([Triangle(a=0, b=1, c=2)])
        >>> cell, s = table.locate(np.array([-1.0, 0.5, 1.0, 7.0]))
        >>> cell.tolist(), (s + 0.0).tolist()
        ([0, 1, 2, 3], [0.0, 0.5, 0.0, 0.0])
        """
        cell = locate(self.breakpoints, x)
        s = x - self.origin.take(cell)  # take: the same gather, faster than fancy indexing
        s *= self.inv_width.take(cell)
        return cell, s

    def term_memberships(self, x: FloatArray) -> FloatArray:
        """Membership of every term at every point, one row per term: shape (T, N).

        The numbers of :meth:`memberships` (the same operations), transposed.

        Examples
        --------
        >>> from fuzzyrled.terms import Triangle
        >>> table = PiecewiseLinearTable.from_terms([Triangle(a=0, b=1, c=2)])
        >>> table.term_memberships(np.array([0.25, 1.0])).tolist()
        [[0.25, 1.0]]
        """
        cell, s = self.locate(np.asarray(x, dtype=float).reshape(-1))
        mu: FloatArray = self._left_t.take(cell, axis=1) * (1.0 - s)
        mu += self._right_t.take(cell, axis=1) * s
        return mu

    def memberships(self, x: FloatArray) -> FloatArray:
        """Membership of every term at every point, shape (N, T).

        Parameters
        ----------
        x : ndarray, shape (N,)
            Crisp values in the variable's unit (NaN gives NaN memberships).

        Returns
        -------
        ndarray, shape (N, T)
            Equal to ``term.membership(x)`` of each term to a few ulps.

        Examples
        --------
        >>> from fuzzyrled.terms import Triangle
        >>> table = PiecewiseLinearTable.from_terms([Triangle(a=0, b=1, c=2)])
        >>> table.memberships(np.array([0.25, 1.0])).tolist()
        [[0.25], [1.0]]
        """
        cell, s = self.locate(np.asarray(x, dtype=float).reshape(-1))
        s2 = s[:, None]
        mu: FloatArray = self.left.take(cell, axis=0) * (1.0 - s2)
        mu += self.right.take(cell, axis=0) * s2
        return mu


def locate(breakpoints: FloatArray, x: FloatArray) -> IntArray:
    """Number of ``breakpoints`` at or below each ``x`` (``searchsorted(..., side="right")``).

    Parameters
    ----------
    breakpoints : ndarray, shape (P,)
        Sorted, distinct.
    x : ndarray, shape (N,)
        Values; a NaN gets some cell in ``[0, P]`` (its position in the cell is NaN anyway).

    Returns
    -------
    ndarray of int, shape (N,)
        In ``[0, P]``.

    Examples
    --------
    >>> locate(np.array([0.0, 1.0, 2.0]), np.array([-1.0, 0.0, 1.5, 2.0])).tolist()
    [0, 1, 2, 3]
    """
    n, p = x.shape[0], breakpoints.shape[0]
    if n < _SMALL or p > _COMPARE_MAX:
        cell: IntArray = breakpoints.searchsorted(x, side="right")
        return cell
    acc = np.empty(n, dtype=np.int8)
    flag = np.empty(n, dtype=np.bool_)
    _count(breakpoints, x, acc, flag)
    return acc.astype(np.intp)


def _count(breakpoints: FloatArray, x: FloatArray, acc: Int8Array, flag: BoolArray) -> None:
    """``acc = #(breakpoints <= x)`` by one comparison per breakpoint (``P < 128``)."""
    np.greater_equal(x, breakpoints[0], out=acc.view(np.bool_))
    counts = flag.view(np.int8)
    for p in breakpoints[1:]:
        np.greater_equal(x, p, out=flag)
        np.add(acc, counts, out=acc)


# ------------------------------------------------------------------ the factorised form

Kind = Literal["average", "sum"]
DenKind = Literal["constant", "cell", "bilinear"]


@dataclass(frozen=True, eq=False)
class _FewTable:
    """A :class:`BilinearTable` as Python floats: what the few-point path reads.

    ``cells[o][k]`` is column ``k`` of ``packed[o]``: ``(origin_r, origin_c, inv_r, inv_c,
    N00, N01, N10, N11, D00, D01, D10, D11)``.
    """

    rows: tuple[float, ...]
    cols: tuple[float, ...]
    n_cols: int
    cells: tuple[tuple[tuple[float, ...], ...], ...]
    den_bilinear: tuple[bool, ...]
    average: tuple[bool, ...]


@dataclass(frozen=True, eq=False)
class BilinearTable:
    """Corner values of ``μ_rᵀ F μ_c`` and ``μ_rᵀ W μ_c`` for every pair of cells.

    Build it with :meth:`from_arrays`; evaluate with :func:`bilinear_weighted_average`.
    ``K = n_cells(rows) · n_cells(cols)``; cell pair ``(i, j)`` is entry ``i · n_cells(cols) + j``.

    Attributes
    ----------
    rows, cols : PiecewiseLinearTable
        Tables of the row input and the column input.
    num : ndarray, shape (O, 4, K)
        Corners ``(N00, N01, N10, N11)`` of the numerator of each of the O outputs (first index:
        row cell end, left 0 / right 1; second: column cell end).
    den : ndarray, shape (O, 4, K)
        Corners of the denominator (rule weights only, non-negative).
    den_cell : ndarray, shape (O, K)
        The denominator of each cell pair where it is constant there (its four corners equal).
    den_kinds : tuple of {"constant", "cell", "bilinear"}
        Per output, how the denominator is found: one number everywhere, one gather from
        ``den_cell`` (constant on every cell pair), or interpolated from its corners.
    kinds : tuple of {"average", "sum"}
        Per output: weighted average ``num / den`` or weighted sum ``num``.
    position : ndarray, shape (4, K)
        ``(origin_r, origin_c, inv_width_r, inv_width_c)`` of the rows' and columns' cells spread
        over the cell pairs: one gather per point gives both positions.
    packed : ndarray, shape (O, 12, K)
        Per output, ``position``, ``num[o]`` and ``den[o]`` stacked.
    few : _FewTable
        The same numbers as Python floats, for the few-point path (see the module docstring).
    """

    rows: PiecewiseLinearTable
    cols: PiecewiseLinearTable
    num: FloatArray
    den: FloatArray
    den_cell: FloatArray
    den_kinds: tuple[DenKind, ...]
    kinds: tuple[Kind, ...]
    position: FloatArray
    packed: FloatArray
    few: _FewTable

    @property
    def n_outputs(self) -> int:
        """Number of outputs O."""
        return int(self.num.shape[0])

    @classmethod
    def from_arrays(
        cls,
        rows: PiecewiseLinearTable,
        cols: PiecewiseLinearTable,
        *,
        weights: npt.ArrayLike,
        levels: npt.ArrayLike,
        kinds: Sequence[Kind] | None = None,
    ) -> BilinearTable:
        """Precompute the corner values.

        Parameters
        ----------
        rows, cols : PiecewiseLinearTable
            Tables of the row input (T_r terms) and the column input (T_c terms).
        weights : array_like, shape (O, T_r, T_c) or (T_r, T_c)
            ``W``: summed weights of the rules on each (row term, column term), ``>= 0``.
        levels : array_like, shape like ``weights``
            ``F``: summed weights times constant output levels, in the output's unit.
        kinds : sequence of {"average", "sum"}, optional
            Per output; all ``"average"`` by default.

        Returns
        -------
        BilinearTable

        Examples
        --------
        >>> from fuzzyrled.terms import Triangle
        >>> from fuzzyrled.terms import Trapezoid
        >>> t = PiecewiseLinearTable.from_terms([Trapezoid(a="-inf", b="-inf", c=0, d=1),
        ...                                      Trapezoid(a=0, b=1, c="inf", d="inf")])
        >>> table = BilinearTable.from_arrays(t, t, weights=np.ones((2, 2)),
        ...                                   levels=np.array([[0.0, 1.0], [1.0, 2.0]]))
        >>> table.den_kinds, table.num.shape
        (('constant',), (1, 4, 9))
        """
        w = np.asarray(weights, dtype=float)
        f = np.asarray(levels, dtype=float)
        if w.ndim == 2:
            w, f = w[None], f[None]
        n_out = w.shape[0]
        ends_r = (rows.left, rows.right)
        ends_c = (cols.left, cols.right)
        k = rows.n_cells * cols.n_cells
        num = np.empty((n_out, 4, k))
        den = np.empty((n_out, 4, k))
        for corner, (a, b) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
            num[:, corner] = np.einsum("ri,oij,cj->orc", ends_r[a], f, ends_c[b]).reshape(n_out, k)
            den[:, corner] = np.einsum("ri,oij,cj->orc", ends_r[a], w, ends_c[b]).reshape(n_out, k)
        den_kinds: list[DenKind] = []
        for o in range(n_out):
            if bool(np.all(den[o] == den[o, 0, 0])):
                den_kinds.append("constant")
            elif bool(np.all(den[o] == den[o, :1])):
                den_kinds.append("cell")
            else:
                den_kinds.append("bilinear")
        spread_r = np.repeat(np.arange(rows.n_cells), cols.n_cells)
        spread_c = np.tile(np.arange(cols.n_cells), rows.n_cells)
        position = np.stack(
            [
                rows.origin[spread_r],
                cols.origin[spread_c],
                rows.inv_width[spread_r],
                cols.inv_width[spread_c],
            ]
        )
        packed = np.concatenate([np.broadcast_to(position, (n_out, 4, k)), num, den], axis=1)
        kinds_ = tuple(kinds) if kinds is not None else ("average",) * n_out
        few = _FewTable(
            rows=tuple(rows.breakpoints.tolist()),
            cols=tuple(cols.breakpoints.tolist()),
            n_cols=cols.n_cells,
            cells=tuple(tuple(map(tuple, packed[o].T.tolist())) for o in range(n_out)),
            den_bilinear=tuple(kind == "bilinear" for kind in den_kinds),
            average=tuple(kind == "average" for kind in kinds_),
        )
        return cls(
            rows=rows,
            cols=cols,
            num=_readonly(num),
            den=_readonly(den),
            den_cell=_readonly(den[:, 0, :]),
            den_kinds=tuple(den_kinds),
            kinds=kinds_,
            position=_readonly(position),
            packed=_readonly(packed),
            few=few,
        )


class _Work:
    """Scratch buffers for chunks of up to ``n`` points (reused across the chunks of one call)."""

    def __init__(self, n: int) -> None:
        block = np.empty((15, n))
        self.x = block[0:2]  # the two inputs
        self.pos = block[2:6]  # gathered origins and inverse widths
        self.z = block[6:10]  # (1 - s, s, 1 - t, t)
        self.corners = block[10:14]
        self.den = block[14]
        self.cell = np.empty(n, dtype=np.intp)
        small = np.empty(4 * n, dtype=np.int8)
        self.acc = small[: 2 * n].view(np.int16)
        self.acc8 = small[2 * n : 3 * n]
        self.flag = small[3 * n :].view(np.bool_)


def _cells(table: BilinearTable, x: FloatArray, work: _Work) -> IntArray:
    """Cell-pair index ``i · n_cells(cols) + j`` of each point ``x (2, n)``."""
    n = x.shape[1]
    rows, cols = table.rows.breakpoints, table.cols.breakpoints
    n_cols = table.cols.n_cells
    if n < _SMALL or max(rows.shape[0], cols.shape[0]) > _COMPARE_MAX or n_cols > 1000:
        cell = locate(rows, x[0])
        cell *= n_cols
        cell += locate(cols, x[1])
        return cell
    acc, acc8, flag = work.acc[:n], work.acc8[:n], work.flag[:n]
    _count(rows, x[0], acc8, flag)
    np.multiply(acc8, n_cols, out=acc, dtype=np.int16)
    _count(cols, x[1], acc8, flag)
    np.add(acc, acc8, out=acc, dtype=np.int16)
    out = work.cell[:n]
    out[...] = acc
    return out


def _interpolate(corners: FloatArray, cell: IntArray, z: FloatArray, work: _Work) -> FloatArray:
    """``(1 − s)[(1 − t) C00 + t C01] + s[(1 − t) C10 + t C11]``, shape (n,).

    ``corners (4, K)`` in the order of :attr:`BilinearTable.num`, ``z (4, n)`` holds
    ``(1 − s, s, 1 − t, t)``. The same operations in the same order for any chunk length, so a
    point gives the same bits alone as inside any batch.
    """
    c = work.corners[:, : cell.shape[0]]
    np.take(corners, cell, axis=1, out=c, mode="wrap")
    c00, c01, c10, c11 = c
    s1, s, t1, t = z
    c00 *= t1
    c01 *= t
    c00 += c01
    c00 *= s1
    c10 *= t1
    c11 *= t
    c10 += c11
    c10 *= s
    c00 += c10
    return c00


def bilinear_weighted_average(
    table: BilinearTable,
    x_row: npt.ArrayLike,
    x_col: npt.ArrayLike,
    *,
    chunk: int = CHUNK,
) -> tuple[FloatArray, BoolArray]:
    """Factorised zero-order Takagi–Sugeno outputs of a two-input rule table.

    Parameters
    ----------
    table : BilinearTable
        The compiled corners.
    x_row, x_col : array_like, shape (N,)
        Values of the row input and the column input (finite, or NaN: no rule fires); they
        broadcast against each other.
    chunk : int
        Points per pass (bounds the scratch memory to about ``16 · chunk`` floats). Up to
        :data:`FEW` points the work is done on Python floats, up to a few thousand on fresh
        temporaries, beyond (or beyond ``chunk``) in passes over scratch buffers: the same
        operations in the same order every way, so the same bits.

    Returns
    -------
    value : ndarray, shape (O, N)
        Per output, ``num / den`` (``"average"``) or ``num`` (``"sum"``); NaN where no rule fired.
    fired : ndarray of bool, shape (O, N)
        ``den > 0``: some rule of that output fired.

    Examples
    --------
    >>> from fuzzyrled.terms import Triangle
    >>> t = PiecewiseLinearTable.from_terms([Triangle(a=0, b=0, c=1), Triangle(a=0, b=1, c=1)])
    >>> table = BilinearTable.from_arrays(t, t, weights=np.ones((2, 2)),
    ...                                   levels=np.array([[0.0, 1.0], [1.0, 2.0]]))
    >>> value, fired = bilinear_weighted_average(table, [0.25, 1.0], [0.5, 1.0])
    >>> value.tolist(), fired.tolist()
    ([[0.75, 2.0]], [[True, True]])
    """
    xr = np.asarray(x_row, dtype=np.float64).reshape(-1)
    xc = np.asarray(x_col, dtype=np.float64).reshape(-1)
    if xr.shape != xc.shape:
        xr, xc = np.broadcast_arrays(xr, xc)
    n, n_out = xr.shape[0], table.n_outputs
    if n <= FEW:
        values, fired_ = _few(table.few, xr.tolist(), xc.tolist())
        return (
            np.array(values, dtype=np.float64).reshape(n_out, n),
            np.array(fired_, dtype=np.bool_).reshape(n_out, n),
        )
    if n < _FRESH and n <= chunk:
        return _fresh(table, xr, xc)
    value = np.empty((n_out, n))
    fired = np.empty((n_out, n), dtype=np.bool_)
    work = _Work(min(n, chunk))
    for start in range(0, n, chunk):
        stop = min(start + chunk, n)
        x = work.x[:, : stop - start]
        x[0] = xr[start:stop]
        x[1] = xc[start:stop]
        _chunk(table, x, value[:, start:stop], fired[:, start:stop], work)
    return value, fired


def _fresh(table: BilinearTable, xr: FloatArray, xc: FloatArray) -> tuple[FloatArray, BoolArray]:
    """:func:`_chunk` on fresh temporaries: the same operations in the same order."""
    cell = locate(table.rows.breakpoints, xr)
    cell *= table.cols.n_cells
    cell += locate(table.cols.breakpoints, xc)
    n_out, n = table.n_outputs, xr.shape[0]
    value = np.empty((n_out, n))
    fired = np.empty((n_out, n), dtype=np.bool_)
    for o in range(n_out):
        g = table.packed[o].take(cell, axis=1)
        s = xr - g[0]
        s *= g[2]
        t = xc - g[1]
        t *= g[3]
        s1, t1 = 1.0 - s, 1.0 - t
        num = _bilinear(g[4:8], s1, s, t1, t)
        den = _bilinear(g[8:12], s1, s, t1, t) if table.den_kinds[o] == "bilinear" else g[8]
        den = den + num * 0.0  # NaN where a NaN input made num NaN
        np.greater(den, 0.0, out=fired[o])
        if table.kinds[o] == "average":
            np.divide(num, np.where(fired[o], den, np.nan), out=value[o])
        else:
            np.copyto(value[o], np.where(fired[o], num, np.nan))
    return value, fired


def _bilinear(
    c: FloatArray, s1: FloatArray, s: FloatArray, t1: FloatArray, t: FloatArray
) -> FloatArray:
    """``(c00 t1 + c01 t) s1 + (c10 t1 + c11 t) s`` of gathered corners ``c`` (4, n)."""
    a = c[0] * t1
    a += c[1] * t
    a *= s1
    b = c[2] * t1
    b += c[3] * t
    b *= s
    a += b
    return a


@dataclass(frozen=True)
class _Policies:
    """What :meth:`FactorisedRuleset.__call__` applies around the kernel, per input / output."""

    clamp: tuple[tuple[float, float] | None, tuple[float, float] | None]
    fill: tuple[float, ...]
    clip: tuple[tuple[float, float] | None, ...]


def _few(
    few: _FewTable,
    rows: Sequence[float],
    cols: Sequence[float],
    policies: _Policies | None = None,
) -> tuple[list[list[float]], list[list[bool]]]:
    """:func:`_chunk` on Python floats, point by point: the same operations in the same order.

    Returns per output the values (NaN where nothing fired) and whether something fired. With
    ``policies``, the inputs are clamped first (as ``np.minimum(np.maximum(x, lo), hi)``) and
    the values get the default where nothing fired and the clip (as ``np.clip``), bit for bit
    what the numpy path does.
    """
    n_out = len(few.cells)
    values: list[list[float]] = [[] for _ in range(n_out)]
    fired: list[list[bool]] = [[] for _ in range(n_out)]
    clamp_r, clamp_c = policies.clamp if policies is not None else (None, None)
    for a, b in zip(rows, cols, strict=True):
        if clamp_r is not None:  # np.maximum keeps a unless lo is larger (or a is NaN) ...
            a = a if a > clamp_r[0] or a != a else clamp_r[0]
            a = a if a < clamp_r[1] or a != a else clamp_r[1]  # ... np.minimum likewise
        if clamp_c is not None:
            b = b if b > clamp_c[0] or b != b else clamp_c[0]
            b = b if b < clamp_c[1] or b != b else clamp_c[1]
        k = bisect_right(few.rows, a) * few.n_cols + bisect_right(few.cols, b)
        for o in range(n_out):
            g = few.cells[o][k]
            s = (a - g[0]) * g[2]
            t = (b - g[1]) * g[3]
            s1 = 1.0 - s
            t1 = 1.0 - t
            num = (g[4] * t1 + g[5] * t) * s1 + (g[6] * t1 + g[7] * t) * s
            if few.den_bilinear[o]:
                den = (g[8] * t1 + g[9] * t) * s1 + (g[10] * t1 + g[11] * t) * s
            else:  # constant over the cell: every corner is the value
                den = g[8]
            den = den + num * 0.0  # NaN where a NaN input made num NaN
            ok = den > 0.0
            value = (num / den if few.average[o] else num) if ok else math.nan
            if policies is not None:
                if not ok and policies.fill[o] == policies.fill[o]:
                    value = policies.fill[o]
                clip = policies.clip[o]
                if clip is not None:  # np.clip: value unless strictly outside
                    value = clip[0] if value < clip[0] else clip[1] if value > clip[1] else value
            values[o].append(value)
            fired[o].append(ok)
    return values, fired


def _chunk(
    table: BilinearTable, x: FloatArray, value: FloatArray, fired: BoolArray, work: _Work
) -> None:
    """Evaluate the points ``x (2, n)`` into ``value (O, n)`` and ``fired (O, n)``."""
    n = x.shape[1]
    cell = _cells(table, x, work)
    pos, z = work.pos[:, :n], work.z[:, :n]
    np.take(table.position, cell, axis=1, out=pos, mode="wrap")
    origin_r, origin_c, inv_r, inv_c = pos
    s1, s, t1, t = z
    np.subtract(x[0], origin_r, out=s)
    s *= inv_r
    np.subtract(x[1], origin_c, out=t)
    t *= inv_c
    np.subtract(1.0, s, out=s1)
    np.subtract(1.0, t, out=t1)
    scratch = pos[0]  # the positions are used up
    for o in range(table.n_outputs):
        out = value[o]
        np.copyto(out, _interpolate(table.num[o], cell, z, work))  # the numerator
        den_kind = table.den_kinds[o]
        den = work.den[:n]
        if den_kind == "bilinear":
            np.copyto(den, _interpolate(table.den[o], cell, z, work))
        elif den_kind == "cell":
            np.take(table.den_cell[o], cell, out=den, mode="wrap")
        else:
            den.fill(table.den_cell[o, 0])
        # num * 0 + den: the denominator, made NaN where a NaN input made num NaN
        np.multiply(out, 0.0, out=scratch)
        den += scratch
        np.greater(den, 0.0, out=fired[o])
        np.logical_not(fired[o], out=work.flag[:n])
        if table.kinds[o] == "average":
            np.divide(out, den, out=out, where=fired[o])
        np.copyto(out, np.nan, where=work.flag[:n])


# ------------------------------------------------------------------ from a ruleset


@dataclass(frozen=True, eq=False)
class FactorisedRuleset:
    """The factorised form of a ruleset that qualifies for it.

    A ruleset qualifies when it has two inputs whose terms are all piecewise linear, the
    ``product`` conjunction, the ``general`` activation, and only rules that are un-hedged
    conjunctions of one term of each input with un-hedged consequents on outputs whose terms are
    all constants, defuzzified by a weighted average or sum without an aggregation operator.

    Attributes
    ----------
    inputs : tuple of str
        ``(row input, column input)``: the ruleset's inputs in order.
    outputs : tuple of str
        Output names in order (the rows of :attr:`table`).
    table : BilinearTable
    clamp : tuple of (float, float) or None
        Per input, the range its values are clamped to (``out_of_range: clamp``), else None.
    fill : tuple of float
        Per output, what :meth:`__call__` returns where no rule fired: the ``default`` (policy
        ``default``) or NaN (policy ``nan``).
    clip : tuple of (float, float) or None
        Per output, its range when ``clip`` is set, else None.
    policy_lean : bool
        Whether :meth:`__call__` gives exactly what the compiled controller's call gives for
        finite inputs: every input clamps or ignores its range (no ``error``), every output's
        no-fire policy is ``default`` or ``nan`` (no ``hold``, no ``error``).

    Examples
    --------
    >>> import fuzzyrled
    >>> fr = FactorisedRuleset.from_ruleset(fuzzyrled.load_builtin("rled_avoidance"))
    >>> value, fired = fr.evaluate(np.array([-2.8, 0.2]), np.array([-2.0, 0.1]))
    >>> value.round(3).tolist()
    [[0.5, 0.917]]
    """

    inputs: tuple[str, str]
    outputs: tuple[str, ...]
    table: BilinearTable
    clamp: tuple[tuple[float, float] | None, tuple[float, float] | None] = (None, None)
    fill: tuple[float, ...] = ()
    clip: tuple[tuple[float, float] | None, ...] = ()
    policy_lean: bool = False
    _policies: _Policies = field(init=False, repr=False)
    _policies_unclamped: _Policies = field(init=False, repr=False)

    def __post_init__(self) -> None:
        policies = _Policies(clamp=self.clamp, fill=self.fill, clip=self.clip)
        object.__setattr__(self, "_policies", policies)
        unclamped = _Policies(clamp=(None, None), fill=self.fill, clip=self.clip)
        object.__setattr__(self, "_policies_unclamped", unclamped)

    @classmethod
    def from_ruleset(cls, ruleset: Ruleset) -> FactorisedRuleset | None:
        """Factorised form of ``ruleset``, or None when it does not qualify (see the class).

        Parameters
        ----------
        ruleset : Ruleset
            A validated ruleset.

        Returns
        -------
        FactorisedRuleset or None

        Examples
        --------
        >>> import fuzzyrled
        >>> FactorisedRuleset.from_ruleset(fuzzyrled.load_builtin("tipper")) is None
        True
        """
        from fuzzyrled.rules import simple_conjunction
        from fuzzyrled.terms import Constant

        ops = ruleset.operators
        rules = [s.rule for s in ruleset.parsed_rules]
        if (
            len(ruleset.inputs) != 2
            or not rules
            or ops.and_ != "product"
            or ops.activation.type != "general"
        ):
            return None
        row_name, col_name = tuple(ruleset.inputs)
        names = {row_name, col_name}
        cells: list[tuple[int, int]] = []
        row_terms = ruleset.inputs[row_name].term_names
        col_terms = ruleset.inputs[col_name].term_names
        for rule in rules:
            terms = simple_conjunction(rule)
            if terms is None or set(terms) != names or any(a.hedges for a in rule.consequents):
                return None
            cells.append((row_terms.index(terms[row_name]), col_terms.index(terms[col_name])))
        kinds: list[Kind] = []
        for name, var in ruleset.outputs.items():
            defuzzifier = ruleset.output_defuzzifier(name)
            if defuzzifier.type not in ("weighted_average", "weighted_sum"):
                return None
            if ruleset.output_aggregation(name) or not all(
                isinstance(t, Constant) for t in var.terms.values()
            ):
                return None
            kinds.append("sum" if defuzzifier.type == "weighted_sum" else "average")
        rows = PiecewiseLinearTable.from_terms(list(ruleset.inputs[row_name].terms.values()))
        cols = PiecewiseLinearTable.from_terms(list(ruleset.inputs[col_name].terms.values()))
        if rows is None or cols is None:
            return None
        outputs = tuple(ruleset.outputs)
        w = np.zeros((len(outputs), len(row_terms), len(col_terms)))
        f = np.zeros_like(w)
        for (i, j), rule in zip(cells, rules, strict=True):
            for a in rule.consequents:
                o = outputs.index(a.variable)
                term = ruleset.outputs[a.variable].terms[a.term]
                assert isinstance(term, Constant)  # checked above
                weight = rule.weight * a.weight
                w[o, i, j] += weight
                f[o, i, j] += weight * term.value
        table = BilinearTable.from_arrays(rows, cols, weights=w, levels=f, kinds=kinds)
        in_vars = [ruleset.inputs[row_name], ruleset.inputs[col_name]]
        out_vars = [ruleset.outputs[name] for name in outputs]
        clamp = tuple(
            (float(v.range[0]), float(v.range[1])) if v.out_of_range == "clamp" else None
            for v in in_vars
        )
        return cls(
            inputs=(row_name, col_name),
            outputs=outputs,
            table=table,
            clamp=(clamp[0], clamp[1]),
            fill=tuple(
                float(v.default) if v.no_fire == "default" else math.nan for v in out_vars
            ),
            clip=tuple(
                (float(v.range[0]), float(v.range[1])) if v.clip else None for v in out_vars
            ),
            policy_lean=all(v.out_of_range != "error" for v in in_vars)
            and all(v.no_fire in ("default", "nan") for v in out_vars),
        )

    def __call__(self, x_row: npt.ArrayLike, x_col: npt.ArrayLike) -> FloatArray:
        """Outputs with the ruleset's input and no-fire policies, shape (O, N).

        Meant for callers that checked :attr:`policy_lean` once and pass finite values: then the
        result is the compiled controller's (clamped inputs, the default where no rule fired,
        clipped outputs), without its per-call checks.

        Parameters
        ----------
        x_row, x_col : array_like, shape (N,)
            Finite values of the row and the column input.

        Returns
        -------
        ndarray, shape (O, N)

        Examples
        --------
        >>> import fuzzyrled
        >>> fr = FactorisedRuleset.from_ruleset(fuzzyrled.load_builtin("rled_avoidance"))
        >>> fr(np.array([-9.0]), np.array([-2.0])).tolist()   # d clamped to -2.8: rule 1
        [[0.5]]
        """
        return self._outputs(x_row, x_col, clamp=True)

    def with_policies(self, x_row: npt.ArrayLike, x_col: npt.ArrayLike) -> FloatArray:
        """Outputs with the no-fire and clip policies, for inputs already clamped: (O, N).

        What :meth:`__call__` does after clamping; the compiled controller calls it on the
        inputs it has checked and clamped itself.

        Parameters
        ----------
        x_row, x_col : array_like, shape (N,)
            Values of the row and the column input, within their ranges where those clamp
            (NaN: no rule fires, the output takes its ``no_fire`` value).

        Returns
        -------
        ndarray, shape (O, N)

        Examples
        --------
        >>> import fuzzyrled
        >>> fr = FactorisedRuleset.from_ruleset(fuzzyrled.load_builtin("rled_avoidance"))
        >>> fr.with_policies([np.nan], [0.0]).tolist()   # nothing fires: the default
        [[0.0]]
        """
        return self._outputs(x_row, x_col, clamp=False)

    def few_outputs(
        self, x_row: Sequence[float], x_col: Sequence[float], *, clamp: bool = True
    ) -> list[list[float]]:
        """:meth:`__call__` for a few points given as Python floats: per output, a list.

        The same bits as :meth:`__call__` on arrays (see the module docstring), for callers
        that hold Python floats (the compiled controller called with scalars).

        Parameters
        ----------
        x_row, x_col : sequence of float, length N
            Values of the row and the column input (finite, or NaN: nothing fires).
        clamp : bool
            Clamp them first (as :meth:`__call__`); False when they are clamped already.

        Returns
        -------
        list of list of float
            ``O`` lists of ``N`` values.

        Examples
        --------
        >>> import fuzzyrled
        >>> fr = FactorisedRuleset.from_ruleset(fuzzyrled.load_builtin("rled_avoidance"))
        >>> fr.few_outputs([-9.0], [-2.0])
        [[0.5]]
        """
        policies = self._policies if clamp else self._policies_unclamped
        return _few(self.table.few, x_row, x_col, policies)[0]

    def _outputs(self, x_row: npt.ArrayLike, x_col: npt.ArrayLike, *, clamp: bool) -> FloatArray:
        xr = np.asarray(x_row, dtype=np.float64).reshape(-1)
        xc = np.asarray(x_col, dtype=np.float64).reshape(-1)
        n = xr.shape[0]
        if n <= FEW and xc.shape == xr.shape:
            values = self.few_outputs(xr.tolist(), xc.tolist(), clamp=clamp)
            return np.array(values, dtype=np.float64).reshape(len(values), n)
        xs = [xr, xc]
        for i, bounds in enumerate(self.clamp):
            if clamp and bounds is not None:
                xs[i] = np.minimum(np.maximum(xs[i], bounds[0]), bounds[1])
        value, fired = bilinear_weighted_average(self.table, xs[0], xs[1])
        for o, (fill, clip) in enumerate(zip(self.fill, self.clip, strict=True)):
            if fill == fill:  # not NaN: the default where nothing fired
                np.copyto(value[o], fill, where=~fired[o])
            if clip is not None:
                np.clip(value[o], clip[0], clip[1], out=value[o])
        return value

    def evaluate(
        self, x_row: npt.ArrayLike, x_col: npt.ArrayLike, *, chunk: int = CHUNK
    ) -> tuple[FloatArray, BoolArray]:
        """Raw outputs before the no-fire policy: see :func:`bilinear_weighted_average`.

        Parameters
        ----------
        x_row, x_col : array_like, shape (N,)
            Values of the two inputs, already checked and clamped as the ruleset says.
        chunk : int
            Points per pass.

        Returns
        -------
        value : ndarray, shape (O, N)
            NaN where no rule of that output fired.
        fired : ndarray of bool, shape (O, N)
        """
        return bilinear_weighted_average(self.table, x_row, x_col, chunk=chunk)

