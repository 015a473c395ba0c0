"""Fast kernel of a compiled controller: the factorised weighted average of a two-input table.

Pure functions and frozen tables over plain arrays, built on the piecewise-linear membership
tables of :mod:`fuzzyrled.piecewise` (cells, their ends ``left`` and ``right``, the position
``s`` inside a cell). :class:`~fuzzyrled.factorised.FactorisedRuleset` builds them from a ruleset
that qualifies; :mod:`fuzzyrled.engine` builds that once per compiled controller and calls it on
batches (:mod:`plant.planner` calls it too). :class:`PiecewiseLinearTable`, :func:`locate` and
:class:`FactorisedRuleset` are re-exported here, where they lived before they had modules of
their own.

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
>>> from fuzzyrled.terms import Trapezoid
>>> t = PiecewiseLinearTable.from_terms([Trapezoid(a="-inf", b="-inf", c=0, d=1),
...                                      Trapezoid(a=0, b=1, c="inf", d="inf")])
>>> table = BilinearTable.from_arrays(t, t, weights=np.ones((2, 2)),
...                                   levels=np.array([[0.0, 1.0], [1.0, 2.0]]))
>>> value, fired = bilinear_weighted_average(table, [0.5, 2.0], [0.25, -1.0])
>>> value.tolist(), fired.tolist()
([[0.75, 1.0]], [[True, True]])
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from fuzzyrled import piecewise
from fuzzyrled._types import BoolArray, FloatArray, IntArray
from fuzzyrled.piecewise import PiecewiseLinearTable, _count, _readonly, locate

if TYPE_CHECKING:
    from fuzzyrled.factorised import FactorisedRuleset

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

FEW = 8
"""Up to this many points, :func:`bilinear_weighted_average` and
:class:`~fuzzyrled.factorised.FactorisedRuleset` work on Python floats (see the module docstring):
the same bits, without numpy's per-call overhead."""

_FRESH = 4096
"""Below this many points (and above :data:`FEW`), :func:`bilinear_weighted_average` works on
fresh temporaries with one gather per output (fewer numpy calls than the scratch-buffer passes,
which pay off on long batches; measured crossover near 4,000 points)."""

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
    small, compare_max = piecewise._SMALL, piecewise._COMPARE_MAX  # tunable there, at call time
    if n < small or max(rows.shape[0], cols.shape[0]) > compare_max or n_cols > 1000:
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
    """What :meth:`~fuzzyrled.factorised.FactorisedRuleset.__call__` applies around the kernel."""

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


def __getattr__(name: str) -> Any:
    """:class:`~fuzzyrled.factorised.FactorisedRuleset`, re-exported on first use.

    Lazily, since :mod:`fuzzyrled.factorised` imports this module.
    """
    if name == "FactorisedRuleset":
        from fuzzyrled.factorised import FactorisedRuleset

        globals()[name] = FactorisedRuleset
        return FactorisedRuleset
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
