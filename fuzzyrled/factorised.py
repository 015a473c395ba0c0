"""Transitional: the table path in the shape :mod:`plant.planner` and :mod:`plant.compiled` read.

Kept only until the planner takes its tables from :meth:`fuzzyrled.engine.Controller.table`
and evaluates them with :func:`fuzzyrled.table.lookup` (issue 12); then delete this module.
It computes nothing of its own: :class:`FactorisedRuleset` holds a compiled controller's
tables, evaluates them with :func:`fuzzyrled.table.lookup_batch`, and lays them out as
``plant.compiled`` packs them for ``plant._jit.fuzzy``.

Examples
--------
>>> import fuzzyrled
>>> fr = FactorisedRuleset.from_ruleset(fuzzyrled.load_builtin("rled_avoidance"))
>>> fr.inputs, fr.outputs, fr.policy_lean
(('d', 'e'), ('F',), True)
>>> fr(np.array([-9.0]), np.array([-2.0])).tolist()   # d clamped to -2.8: rule 1
[[0.5]]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fuzzyrled._types import FloatArray
from fuzzyrled.model import Ruleset
from fuzzyrled.table import Table, lookup_batch

__all__ = ["FactorisedRuleset"]


@dataclass(frozen=True, eq=False)
class PlantLayout:
    """``plant.compiled``'s view of the tables: Python floats and cell-pair rows.

    Attributes
    ----------
    rows, cols : tuple of float
        Breakpoints of the row and the column input.
    n_cols : int
        Number of column cells ``Q + 1``.
    den_bilinear : tuple of bool
        Per output, whether some cell pair's denominator corners differ.
    average : tuple of bool
        Per output, weighted average (True) or sum.
    """

    rows: tuple[float, ...]
    cols: tuple[float, ...]
    n_cols: int
    den_bilinear: tuple[bool, ...]
    average: tuple[bool, ...]


@dataclass(frozen=True, eq=False)
class PackedTables:
    """What ``plant.compiled`` reads as ``kernel.table``.

    Attributes
    ----------
    few : PlantLayout
    packed : ndarray, shape (O, 12, K)
        Per output and cell pair ``k = i · n_cols + j``: origins and inverse widths of row
        cell ``i`` and column cell ``j``, then the four numerator and the four denominator
        corners (``00, 01, 10, 11``).
    """

    few: PlantLayout
    packed: FloatArray


def _packed(tables: tuple[Table, ...]) -> PackedTables:
    first = tables[0]
    n_r, n_c = first.row_origin.shape[0], first.col_origin.shape[0]
    position = [
        np.repeat(first.row_origin, n_c),
        np.tile(first.col_origin, n_r),
        np.repeat(first.row_inv_width, n_c),
        np.tile(first.col_inv_width, n_r),
    ]
    packed = np.stack(
        [
            np.stack([*position, *t.num.reshape(-1, 4).T, *t.den.reshape(-1, 4).T])
            for t in tables
        ]
    )
    layout = PlantLayout(
        rows=tuple(first.row_breakpoints.tolist()),
        cols=tuple(first.col_breakpoints.tolist()),
        n_cols=n_c,
        den_bilinear=tuple(bool(np.any(t.den != t.den[:, :, :1, :1])) for t in tables),
        average=tuple(t.average for t in tables),
    )
    return PackedTables(few=layout, packed=packed)


def _bounds(lo: float, hi: float) -> tuple[float, float] | None:
    return None if math.isinf(lo) and math.isinf(hi) else (lo, hi)


@dataclass(frozen=True, eq=False)
class FactorisedRuleset:
    """A qualifying ruleset's tables, called on arrays (see the module docstring).

    Attributes
    ----------
    inputs : tuple of str
        ``(row input, column input)``: the ruleset's inputs in order.
    outputs : tuple of str
        Output names in order.
    tables : tuple of Table
        One per output (:meth:`fuzzyrled.engine.Controller.table`).
    table : PackedTables
        The same numbers as ``plant.compiled`` packs them.
    clamp : tuple of (float, float) or None
        Per input, the range its values are clamped to, else None.
    fill : tuple of float
        Per output, the value where no rule fired (:attr:`fuzzyrled.table.Table.fill`).
    clip : tuple of (float, float) or None
        Per output, its range when it clips, else None.
    policy_lean : bool
        Whether :meth:`__call__` gives the controller's call for finite inputs: no input
        under ``out_of_range: error``, no output under ``no_fire: hold`` or ``error``.
    """

    inputs: tuple[str, str]
    outputs: tuple[str, ...]
    tables: tuple[Table, ...]
    table: PackedTables
    clamp: tuple[tuple[float, float] | None, tuple[float, float] | None]
    fill: tuple[float, ...]
    clip: tuple[tuple[float, float] | None, ...]
    policy_lean: bool

    @classmethod
    def from_ruleset(cls, ruleset: Ruleset) -> FactorisedRuleset | None:
        """The tables of ``ruleset``, or None when it does not qualify for the table path."""
        import fuzzyrled

        ctl = fuzzyrled.compile(ruleset)
        if not ctl.factorised:
            return None
        tables = tuple(ctl.table(name) for name in ctl.outputs)
        first = tables[0]
        return cls(
            inputs=(ctl.inputs[0], ctl.inputs[1]),
            outputs=ctl.outputs,
            tables=tables,
            table=_packed(tables),
            clamp=(_bounds(first.row_lo, first.row_hi), _bounds(first.col_lo, first.col_hi)),
            fill=tuple(t.fill for t in tables),
            clip=tuple(_bounds(t.clip_lo, t.clip_hi) for t in tables),
            policy_lean=all(v.out_of_range != "error" for v in ruleset.inputs.values())
            and not any(t.no_fire_hold or t.no_fire_error for t in tables),
        )

    def __call__(self, x_row: npt.ArrayLike, x_col: npt.ArrayLike) -> FloatArray:
        """Outputs at the points ``(x_row, x_col)`` (shape (N,) each): shape (O, N).

        The controller's numbers where :attr:`policy_lean` holds: clamped inputs, the
        no-fire value, clipped outputs.
        """
        xr = np.ascontiguousarray(x_row, dtype=np.float64).reshape(-1)
        xc = np.ascontiguousarray(x_col, dtype=np.float64).reshape(-1)
        if xr.shape != xc.shape:
            xr, xc = (np.ascontiguousarray(a) for a in np.broadcast_arrays(xr, xc))
        value = np.empty((len(self.tables), xr.shape[0]))
        fired = np.empty(xr.shape[0], dtype=np.bool_)
        for o, table in enumerate(self.tables):
            lookup_batch(table, xr, xc, value[o], fired)
        return value
