r"""The FuzzyLite Dataset (FLD): tables of input values and the outputs an engine gives.

An FLD file is a header line of variable names (inputs first, then outputs) and one row of
numbers per evaluation, separated by spaces; ``#`` starts a comment; ``nan``, ``inf`` and
``-inf`` are numbers. fuzzylite ships one with each example engine as reference data.

:func:`evaluate` runs a controller over the input columns of a dataset the way fuzzylite runs an
engine over a batch: rows are successive time steps (``no_fire: hold`` outputs carry the previous
row's value) and NaN inputs activate nothing.

Examples
--------
>>> data = loads("x y\n0.0 1.5\n1.0 nan\n")
>>> data.names, data.values.shape
(('x', 'y'), (2, 2))
>>> print(dumps(data, decimals=3), end="")
x y
0.000 1.500
1.000 nan
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np

from fuzzyrled.engine import Controller
from fuzzyrled.errors import InputError, Issue, RulesetError, expected_one_of
from fuzzyrled.io.foreign import number_text
from fuzzyrled.io.reading import read_text_file
from fuzzyrled.types import FloatArray

__all__ = ["Dataset", "compare", "dump", "dumps", "evaluate", "load", "loads"]


@dataclass(frozen=True)
class Dataset:
    """A table of named columns.

    Attributes
    ----------
    names : tuple of str
        Column names, in order.
    values : ndarray, shape (N, len(names))
        One row per evaluation.
    """

    names: tuple[str, ...]
    values: FloatArray

    def column(self, name: str) -> FloatArray:
        """The column called ``name``, shape (N,).

        Raises
        ------
        fuzzyrled.errors.InputError
            For an unknown name, listing the columns.
        """
        if name not in self.names:
            raise InputError(expected_one_of("column", name, self.names))
        out: FloatArray = self.values[:, self.names.index(name)]
        return out

    def head(self, rows: int) -> Dataset:
        """The first ``rows`` rows."""
        return Dataset(self.names, self.values[:rows])


def loads(text: str, filename: str | None = None) -> Dataset:
    """Read a dataset from FLD text.

    Raises
    ------
    fuzzyrled.errors.RulesetError
        For a missing header, a row of the wrong length or a value that is not a number, each
        with ``file:line:column``.
    """
    names: tuple[str, ...] | None = None
    rows: list[list[float]] = []
    issues: list[Issue] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0]
        words = line.split()
        if not words:
            continue
        if names is None:
            names = tuple(words)
            continue
        if len(words) != len(names):
            issues.append(
                Issue(
                    f"expected {len(names)} values ({' '.join(names)}), got {len(words)}",
                    file=filename,
                    line=number,
                    column=1,
                )
            )
            continue
        try:
            rows.append([float(w) for w in words])
        except ValueError:
            bad = next(w for w in words if not _is_number(w))
            issues.append(
                Issue(
                    f"expected a number, got {bad!r}",
                    file=filename,
                    line=number,
                    column=line.index(bad) + 1,
                )
            )
    if names is None:
        issues.append(Issue("expected a header line of variable names", file=filename, line=1))
    if issues:
        raise RulesetError(issues)
    assert names is not None
    return Dataset(names, np.array(rows, dtype=float).reshape(len(rows), len(names)))


def _is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def load(path: str | os.PathLike[str]) -> Dataset:
    """Read a dataset from an FLD file (see :func:`loads`)."""
    return loads(read_text_file(path), os.fspath(path))


def dumps(dataset: Dataset, *, decimals: int | None = None) -> str:
    """Write a dataset as FLD text.

    Parameters
    ----------
    dataset : Dataset
    decimals : int or None
        Fixed decimals (fuzzylite writes 9); ``None`` writes every number exactly (shortest
        round-trip form), so :func:`loads` reads back the same bits.
    """

    def word(v: float) -> str:
        if decimals is None or not np.isfinite(v):
            return number_text(float(v))
        return f"{v:.{decimals}f}"

    lines = [" ".join(dataset.names)]
    lines += [" ".join(word(v) for v in row) for row in dataset.values]
    return "\n".join(lines) + "\n"


def dump(dataset: Dataset, path: str | os.PathLike[str], *, decimals: int | None = None) -> None:
    """Write a dataset to an FLD file (see :func:`dumps`)."""
    FilePath(path).write_text(dumps(dataset, decimals=decimals), encoding="utf-8")


def evaluate(controller: Controller, dataset: Dataset, *, sequence: bool = True) -> Dataset:
    r"""Evaluate a controller on the input columns of a dataset.

    Parameters
    ----------
    controller : Controller
    dataset : Dataset
        Must have a column for every input (other columns are ignored).
    sequence : bool
        Rows are successive time steps (fuzzylite's batch semantics; see
        :meth:`~fuzzyrled.engine.Controller.__call__`).

    Returns
    -------
    Dataset
        The input columns, then one column per output.

    Examples
    --------
    >>> import fuzzyrled
    >>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("tipper"))
    >>> out = evaluate(ctl, loads("service food\n5 5\n"))
    >>> out.names
    ('service', 'food', 'tip')
    """
    inputs = {name: dataset.column(name) for name in controller.inputs}
    outputs = controller(inputs, sequence=sequence, allow_nan=True)
    columns = [inputs[n] for n in controller.inputs] + [outputs[n] for n in controller.outputs]
    values = np.stack(columns, axis=-1) if columns else np.empty((0, 0))
    return Dataset(controller.inputs + controller.outputs, values)


def compare(expected: Dataset, actual: Dataset, names: tuple[str, ...]) -> dict[str, float]:
    r"""Largest absolute difference per column; equal NaNs and equal infinities count as 0.

    A NaN or an infinity against anything else counts as ``inf``.

    Examples
    --------
    >>> a = loads("y\n1\nnan\ninf\n")
    >>> b = loads("y\n1.5\nnan\ninf\n")
    >>> compare(a, b, ("y",))
    {'y': 0.5}
    """
    result = {}
    for name in names:
        e, a = expected.column(name), actual.column(name)
        same = (e == a) | (np.isnan(e) & np.isnan(a))
        with np.errstate(invalid="ignore"):
            diff = np.where(same, 0.0, np.abs(e - a))
        diff = np.where(np.isnan(diff), np.inf, diff)
        result[name] = float(diff.max()) if diff.size else 0.0
    return result
