"""Warnings for values a controller call moved or let through outside a declared range.

One :class:`~fuzzyrled.errors.RangeWarning` per call and per kind, with the counts: inputs
clamped to their range (policy ``clamp``), outputs beyond their declared range (a first-order
Sugeno output, a ``weighted_sum``). Each check is two reductions over the batch (its least and
greatest value, NaN ignored; Python comparisons for a scalar call); values are counted only
when one of them is out of range.

Examples
--------
>>> import warnings, fuzzyrled
>>> ctl = fuzzyrled.compile(fuzzyrled.load("tipper"))
>>> with warnings.catch_warnings(record=True) as caught:
...     warnings.simplefilter("always")
...     _ = ctl(service=[3.0, 12.0, 15.0], food=8.0)
>>> print(caught[0].message)
ruleset 'tipper': 2 input values clamped to the input's range (service 2 of 3 outside [0, 10])
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np

from fuzzyrled.errors import RangeWarning
from fuzzyrled.model import Ruleset
from fuzzyrled.types import FloatArray

__all__ = ["warn_beyond", "warn_clamped"]


def _outside(values: FloatArray, lo: FloatArray, hi: FloatArray) -> bool:
    """Whether any value (NaN aside) of row ``i`` of ``values`` is out of ``[lo[i], hi[i]]``.

    ``values`` has shape (k, N), ``lo`` and ``hi`` shape (k,). One value per row (a scalar call)
    is compared in Python (about 1.5 µs); otherwise each row's least and greatest value
    (``min``/``max``; ``nanmin``/``nanmax`` only when a NaN came back).
    """
    lows, highs = lo.tolist(), hi.tolist()
    if values.shape[1] == 1:
        column = values[:, 0].tolist()
        return not all(
            v != v or low <= v <= high for v, low, high in zip(column, lows, highs, strict=True)
        )
    for row, low, high in zip(values, lows, highs, strict=True):
        least, greatest = row.min(), row.max()
        if least != least:  # NaN let through (allow_nan): compare the others
            least, greatest = np.nanmin(row), np.nanmax(row)
        if least < low or greatest > high:
            return True
    return False


def warn_clamped(
    ruleset: Ruleset, x: FloatArray, lo: FloatArray, hi: FloatArray, *, stacklevel: int
) -> None:
    """Warn once for the inputs ``x`` that the range policy clamps.

    Parameters
    ----------
    ruleset : Ruleset
        Names the inputs (in order) and their ranges in the message.
    x : ndarray, shape (n_inputs, N)
        The inputs of one call, before clamping.
    lo, hi : ndarray, shape (n_inputs, 1)
        The clamp bounds (``-inf`` / ``inf`` for an input not clamped).
    stacklevel : int
        Where the warning points, counted from the caller of this function (1: that caller).
    """
    if x.shape[1] == 0 or not _outside(x, lo[:, 0], hi[:, 0]):
        return
    counts = np.count_nonzero((x < lo) | (x > hi), axis=1)
    parts = [
        f"{name} {count} of {x.shape[1]} outside [{var.range[0]:g}, {var.range[1]:g}]"
        for (name, var), count in zip(ruleset.inputs.items(), counts, strict=True)
        if count
    ]
    total = int(counts.sum())
    warnings.warn(
        f"ruleset '{ruleset.name}': {total} input value{'s' * (total > 1)} clamped to the "
        f"input's range ({'; '.join(parts)})",
        RangeWarning,
        stacklevel=stacklevel + 1,
    )


def warn_beyond(ruleset: Ruleset, outputs: Mapping[str, FloatArray], *, stacklevel: int) -> None:
    """Warn once for the output values beyond their declared range (NaN is not counted).

    Parameters
    ----------
    ruleset : Ruleset
        The outputs' ranges.
    outputs : mapping of str to ndarray
        The crisp outputs of one call.
    stacklevel : int
        Where the warning points, counted from the caller of this function (1: that caller).
    """
    parts, total = [], 0
    for name, value in outputs.items():
        lo, hi = ruleset.outputs[name].range
        flat = value.reshape(-1)
        if flat.size == 1:  # a scalar call: one comparison in Python
            v = float(flat[0])
            if v != v or lo <= v <= hi:
                continue
        elif flat.size == 0 or not _outside(flat[None, :], np.array([lo]), np.array([hi])):
            continue
        count = int(np.count_nonzero((flat < lo) | (flat > hi)))
        total += count
        parts.append(f"{name} {count} of {flat.size} outside [{lo:g}, {hi:g}]")
    if parts:
        warnings.warn(
            f"ruleset '{ruleset.name}': {total} output value{'s' * (total > 1)} beyond the "
            f"output's declared range ({'; '.join(parts)}; 'clip: true' clips them)",
            RangeWarning,
            stacklevel=stacklevel + 1,
        )
