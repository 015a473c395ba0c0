"""Input/output data for fitting: reading a CSV file, and the training / checking splits.

A data file is a CSV table with a header row naming its columns; fitting a ruleset reads the
columns named like its inputs and its output (:func:`read_csv`), ``fuzzyrled new --from-data``
takes every column but the last as an input and the last as the output. Splits keep the file's
order, as the ANFIS literature does for time series (Mackey–Glass: the first 500 samples train,
the last 500 check): :func:`holdout` puts the last fraction aside, :func:`k_folds` cuts the rows
into ``k`` contiguous folds.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fuzzyrled.errors import FuzzyError
from fuzzyrled.types import FloatArray, IntArray

__all__ = ["DataError", "Dataset", "holdout", "k_folds", "read_csv"]


class DataError(FuzzyError, ValueError):
    """A data file or split that cannot be used (the message names the file and the field)."""


@dataclass(frozen=True)
class Dataset:
    """Named numeric columns of equal length.

    Attributes
    ----------
    columns : dict of str to ndarray, each shape (N,)
    source : str
        Where the data came from (a file name), for messages.
    """

    columns: dict[str, FloatArray]
    source: str = "<data>"

    @property
    def names(self) -> tuple[str, ...]:
        """Column names in file order."""
        return tuple(self.columns)

    @property
    def rows(self) -> int:
        """Number of rows N."""
        return len(next(iter(self.columns.values())))

    def matrix(self, names: tuple[str, ...]) -> FloatArray:
        """Columns ``names`` as an array of shape (N, len(names)).

        Raises
        ------
        DataError
            A name that is not a column (listing the columns).
        """
        missing = [n for n in names if n not in self.columns]
        if missing:
            raise DataError(
                f"{self.source}: no column {', '.join(map(repr, missing))} "
                f"(expected the ruleset's variables among the columns {list(self.columns)})"
            )
        return np.stack([self.columns[n] for n in names], axis=1)

    def take(self, rows: IntArray) -> Dataset:
        """The rows ``rows`` (indices) of every column."""
        return Dataset({k: v[rows] for k, v in self.columns.items()}, self.source)


def read_csv(path: str | os.PathLike[str]) -> Dataset:
    r"""Read a CSV file with a header row into a :class:`Dataset`.

    Raises
    ------
    DataError
        No header, fewer than two rows, a row of the wrong length or a cell that is not a
        finite number (naming file:line, column and value).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "d.csv"
    >>> _ = p.write_text("x,y\n0,1\n1,3\n")
    >>> read_csv(p).columns["y"].tolist()
    [1.0, 3.0]
    """
    name = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise DataError(f"{name}: cannot read ({exc.strerror})") from exc
    rows = list(csv.reader(text.splitlines()))
    if not rows or not rows[0]:
        raise DataError(f"{name}:1: expected a header row naming the columns")
    header = [h.strip() for h in rows[0]]
    values: list[list[float]] = []
    for line, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != len(header):
            raise DataError(f"{name}:{line}: expected {len(header)} cells, got {len(row)}")
        values.append([_number(name, line, header[j], cell) for j, cell in enumerate(row)])
    if len(values) < 2:
        raise DataError(f"{name}: expected at least 2 data rows, got {len(values)}")
    table = np.array(values, float)
    return Dataset({h: table[:, j].copy() for j, h in enumerate(header)}, name)


def _number(name: str, line: int, column: str, cell: str) -> float:
    try:
        value = float(cell)
    except ValueError:
        raise DataError(
            f"{name}:{line}: column {column}: expected a number, got {cell!r}"
        ) from None
    if not math.isfinite(value):
        raise DataError(f"{name}:{line}: column {column}: expected a finite number, got {cell!r}")
    return value


def holdout(n: int, fraction: float) -> tuple[IntArray, IntArray]:
    """Training and checking row indices: the last ``fraction`` of the rows checks.

    Examples
    --------
    >>> [a.tolist() for a in holdout(4, 0.5)]
    [[0, 1], [2, 3]]
    """
    if not 0.0 <= fraction < 1.0:
        raise DataError(f"--holdout: expected a fraction in [0, 1), got {fraction}")
    n_check = round(n * fraction)
    if n - n_check < 1:
        raise DataError(f"--holdout {fraction}: leaves no training row of {n}")
    rows = np.arange(n)
    return rows[: n - n_check], rows[n - n_check :]


def k_folds(n: int, k: int) -> list[tuple[IntArray, IntArray]]:
    """``k`` (training, checking) splits; fold ``i`` checks the ``i``-th contiguous block.

    Examples
    --------
    >>> [c.tolist() for _, c in k_folds(5, 2)]
    [[0, 1, 2], [3, 4]]
    """
    if not (isinstance(k, int) and 2 <= k <= n):
        raise DataError(f"--k-fold: expected a whole number in [2, {n}] (the rows), got {k}")
    blocks = np.array_split(np.arange(n), k)
    return [(np.concatenate(blocks[:i] + blocks[i + 1 :]), blocks[i]) for i in range(k)]
