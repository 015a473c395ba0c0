"""Piecewise-linear membership tables: every membership of one variable from two gathers.

A frozen table over plain arrays; :mod:`fuzzyrled.compiler` builds one per input variable whose
terms are all piecewise linear, for the reference path (:mod:`fuzzyrled.inference`) and the table
path (:mod:`fuzzyrled.table`, whose cells these are).

Triangles, trapezoids and point lists are linear between their breakpoints. A
:class:`PiecewiseLinearTable` merges the breakpoints ``b_0 < … < b_{P-1}`` of all terms of one
variable into ``P + 1`` cells (``(-inf, b_0)``, ``[b_0, b_1)``, …, ``[b_{P-1}, inf)``) and stores,
per cell ``k`` and term ``t``, the membership at the cell's left end (``left``) and its limit at
the right end (``right``). A point's cell is the number of breakpoints at or below it
(``searchsorted(..., side="right")``), and every membership is the convex combination
``μ_t(x) = (1 − s) left[k, t] + s right[k, t]`` with
``s = (x − b_{k−1}) / (b_k − b_{k−1})``: no cancellation, so each membership keeps its relative
accuracy. A vertical side (a breakpoint and its ``nextafter``) gives a one-point cell, handled
exactly.

Examples
--------
>>> from fuzzyrled.terms import Triangle
>>> table = PiecewiseLinearTable.from_terms([Triangle(a=0, b=1, c=2), Triangle(a=1, b=2, c=3)])
>>> table.memberships(np.array([0.5, 1.5, 2.0])).tolist()
[[0.5, 0.0], [0.5, 0.5], [0.0, 1.0]]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fuzzyrled.types import FloatArray, IntArray

if TYPE_CHECKING:
    from fuzzyrled.terms_base import TermBase

__all__ = ["MAX_CELLS", "PiecewiseLinearTable"]

MAX_CELLS = 2_000_000
"""Most entries (cells x terms) of a :class:`PiecewiseLinearTable`: 16 MB per array. The table
grows with the product of a variable's breakpoints and terms; past this, callers evaluate the
terms one by one (memory linear in the terms)."""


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
    left_by_term, right_by_term : ndarray, shape (T, P + 1)
        The same, one row per term.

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
    left_by_term: FloatArray = field(repr=False)
    right_by_term: FloatArray = field(repr=False)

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
            None for an empty sequence, a curved / Sugeno term, or a table that could exceed
            :data:`MAX_CELLS` entries.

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
        if not points or (1 + sum(len(x) for x, _ in points)) * len(points) > MAX_CELLS:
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
            left_by_term=_readonly(left.T),
            right_by_term=_readonly(right.T),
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
        cell: IntArray = self.breakpoints.searchsorted(x, side="right")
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
        mu: FloatArray = self.left_by_term.take(cell, axis=1) * (1.0 - s)
        mu += self.right_by_term.take(cell, axis=1) * s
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
