"""The compiled controller: evaluate a ruleset on batches, by the table path or the reference path.

:func:`compile` turns a validated :class:`~fuzzyrled.model.Ruleset` into a :class:`Controller`
(the arrays are built by :mod:`fuzzyrled.compiler`). A call checks its inputs once (names,
finite values, the range policy; cheaply for Python floats and for arrays of one shape) and takes
one of two paths, for every batch size (a scalar is a batch of one):

- the **table path** (:mod:`fuzzyrled.table`) when the ruleset is a two-input zero-order
  Takagi–Sugeno table of piecewise-linear terms (the paper's 6 × 5 table): one numba kernel,
  a cell look-up and a bilinear interpolation per point;
- the **reference path** (:mod:`fuzzyrled.inference`) otherwise: any terms, operators, hedges,
  Mamdani; vectorised over the batch. It also gives the explanations (:meth:`Controller.evaluate`,
  :meth:`Controller.firing_strengths`, :meth:`Controller.aggregate`) for every ruleset.

Outputs are finished one after the other, in declaration order: a formula term of a weighted
output may read the final value of an output declared before it (fuzzylite's semantics).

Examples
--------
>>> import fuzzyrled
>>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
>>> out = ctl({"d": [-2.8, 0.2], "e": [-2.0, 0.0]})
>>> out["F"].shape, ctl.factorised
((2,), True)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from fuzzyrled.compiler import (
    CompiledOutput,
    CompiledRules,
    compile_rules,
    output_tables,
    table_ineligibility,
)
from fuzzyrled.errors import FuzzyError, InputError, expected_one_of, suggest
from fuzzyrled.inference import (
    aggregate,
    consequent_degrees,
    defuzzify,
    finish_output,
    levels,
    strengths,
)
from fuzzyrled.model import InputVariable, Ruleset
from fuzzyrled.range_warnings import warn_beyond, warn_clamped
from fuzzyrled.types import BoolArray, FloatArray, IntArray

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from fuzzyrled.table import Table

__all__ = ["CHUNK", "Aggregate", "Controller", "Evaluation", "NotFactorisedError", "compile"]

CHUNK = 32_768
"""Rows the reference path evaluates at a time: bounds memory (N × rules temporaries)."""

MAMDANI_CHUNK = 131_072
"""Rows × resolution samples of a Mamdani output evaluated at a time (1 MiB per scratch array:
measured the quickest of 32 Ki .. 1 Mi on the conformance engines)."""


class NotFactorisedError(FuzzyError, ValueError):
    """A table was asked of a controller whose ruleset does not qualify for the table path."""


@dataclass(frozen=True)
class Evaluation:
    """Outputs of one evaluation, with the rules' firing strengths.

    Attributes
    ----------
    outputs : dict of str to ndarray
        Crisp output per name, shape of the broadcast inputs (at least 1-D).
    strengths : ndarray, shape (N, n_rules)
        Activation degree of each rule (antecedent value times rule weight, after the
        activation method), N = rows.
    fired : dict of str to ndarray of bool
        Per output, shape (N,): whether any rule assigning it fired.
    """

    outputs: dict[str, FloatArray]
    strengths: FloatArray
    fired: dict[str, BoolArray]


@dataclass(frozen=True)
class Aggregate:
    """What the rules of one output contribute at each point, before defuzzification.

    Built by :meth:`Controller.aggregate` with the same code as the crisp value, for plots
    (the rule viewer) and explanations. ``A`` is the number of rule consequents assigning this
    output, ``R`` the resolution of a Mamdani output universe.

    Attributes
    ----------
    rule, term : ndarray of int, shape (A,)
        Rule index and output-term index of each consequent.
    degree : ndarray, shape (N, A)
        Activation degree of each consequent: rule strength times the weights, hedged.
    level : ndarray, shape (N, A)
        Takagi–Sugeno (or Tsukamoto) output level ``z`` of each consequent, in the output's unit
        (NaN for a Mamdani output).
    x : ndarray, shape (R,)
        Sample points of a Mamdani output universe (empty for a Sugeno output).
    implied : ndarray, shape (N, A, R)
        Each consequent's term shaped by its degree through the implication t-norm.
    mu : ndarray, shape (N, R)
        The implied sets aggregated by the aggregation s-norm (what is defuzzified).
    value : ndarray, shape (N,)
        The crisp output, as the controller returns it.
    """

    rule: IntArray
    term: IntArray
    degree: FloatArray
    level: FloatArray
    x: FloatArray
    implied: FloatArray
    mu: FloatArray
    value: FloatArray


@dataclass(frozen=True, eq=False, repr=False)
class Controller:
    """A compiled ruleset. Call it with input names to scalars or arrays, or with keywords.

    On scalars a call returns Python floats, on arrays arrays (of the inputs' broadcast shape,
    at least 1-D). Inputs clamped to their range and outputs beyond their declared range are
    reported by one :class:`~fuzzyrled.errors.RangeWarning` per call, with a count.

    Build it with :func:`compile`. A call takes the table path when :attr:`factorised` (its
    tables: :meth:`table`), the reference path otherwise; :meth:`evaluate`,
    :meth:`firing_strengths` and :meth:`aggregate` always take the reference path.

    Attributes
    ----------
    ruleset : Ruleset
        The source model.
    inputs, outputs : tuple of str
        Variable names in order.
    rule_texts : tuple of str
        One sentence per rule, in evaluation order (table rules first).

    Examples
    --------
    >>> import fuzzyrled
    >>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
    >>> ctl(d=-2.8, e=-2.0)                  # rule 1: FL and BN -> LS
    {'F': 0.5}
    >>> ctl({"d": [-2.8, 0.2], "e": [-2.0, 0.1]})["F"].round(3)
    array([0.5 , 0.73])
    >>> ctl
    Controller('rled_avoidance': inputs d (6 terms), e (5 terms); outputs F (9 terms); 30 rules)
    """

    ruleset: Ruleset
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    rule_texts: tuple[str, ...]
    _rules: CompiledRules
    _tables: tuple[Table, ...] | None  # one per output on the table path, else None
    _lookup_batch: Callable[..., None] | None  # fuzzyrled.table.lookup_batch on the table path
    _not_factorised: str | None  # why there are no tables
    _clamp: tuple[FloatArray, FloatArray] | None  # (n_in, 1) bounds, -inf / inf: not clamped
    _strict: tuple[int, ...]  # inputs whose out_of_range policy is error

    @property
    def n_rules(self) -> int:
        """Number of rules."""
        return len(self.rule_texts)

    @property
    def factorised(self) -> bool:
        """Whether calls take the table path (see :meth:`table`)."""
        return self._tables is not None

    @property
    def _outs(self) -> tuple[CompiledOutput, ...]:
        return self._rules.outs

    def table(self, output: str, *, row: str | None = None) -> Table:
        """The table the table path evaluates for ``output``: the record its kernels read.

        For callers that evaluate the controller inside their own numba kernels with
        :func:`fuzzyrled.table.lookup` (``lookup(table, x_row, x_col) -> (value, fired)``).

        Parameters
        ----------
        output : str
            An output name.
        row : str, optional
            The input that is the table's row (the first argument of ``lookup``); the other is
            the column. By default the ruleset's first input, ``inputs[0]``.

        Returns
        -------
        fuzzyrled.table.Table

        Raises
        ------
        NotFactorisedError
            The ruleset does not qualify for the table path (the message says why).
        fuzzyrled.errors.InputError
            ``output`` or ``row`` is not a variable of the ruleset.

        Examples
        --------
        >>> import fuzzyrled
        >>> from fuzzyrled.table import lookup
        >>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
        >>> lookup(ctl.table("F", row="e"), -2.0, -2.5)
        (0.5, True)
        """
        if output not in self.outputs:
            raise InputError(expected_one_of("output", output, list(self.outputs)))
        if row is not None and row not in self.inputs:
            raise InputError(expected_one_of("input", row, list(self.inputs)))
        if self._tables is None:
            raise NotFactorisedError(
                f"ruleset '{self.ruleset.name}' has no table for output '{output}': "
                f"{self._not_factorised}"
            )
        table = self._tables[self.outputs.index(output)]
        if row is None or row == self.inputs[0]:
            return table
        from fuzzyrled.table import transposed

        return transposed(table)

    def __call__(
        self,
        inputs: Mapping[str, ArrayLike] | None = None,
        /,
        *,
        previous: Mapping[str, ArrayLike] | None = None,
        sequence: bool = False,
        allow_nan: bool = False,
        **values: ArrayLike,
    ) -> dict[str, Any]:
        """Evaluate the controller.

        Parameters
        ----------
        inputs : mapping of str to array_like, optional
            One value or array per input name; arrays broadcast against each other.
        previous : mapping of str to array_like, optional
            Last outputs, used by outputs whose ``no_fire`` policy is ``hold``: one value per
            batch row, or (with ``sequence``) the value before the first row.
        sequence : bool
            Treat the (flattened) rows as successive time steps, as fuzzylite does with a batch:
            a ``hold`` output takes the value of the last row before it that had one.
        allow_nan : bool
            Let NaN inputs through, as fuzzylite does: a NaN membership activates nothing, so
            the outputs of such a row follow their ``no_fire`` policy. Otherwise a NaN input is an
            :class:`~fuzzyrled.errors.InputError`.
        **values : array_like
            The inputs as keywords, ``ctl(d=0.1, e=0)`` (instead of, or added to, ``inputs``;
            an input named like one of the options above goes in ``inputs``).

        Returns
        -------
        dict of str to float or ndarray
            One Python float per output when every input is a number (``int``, ``float`` or a
            numpy scalar); otherwise one array per output, with the broadcast shape of the
            inputs (at least 1-D).

        Raises
        ------
        fuzzyrled.errors.InputError
            Missing or unknown inputs, non-finite values, values out of range under the
            ``error`` policy.
        fuzzyrled.errors.NoRuleFiredError
            No rule fired for an output whose policy is ``error``.

        Warns
        -----
        fuzzyrled.errors.RangeWarning
            Inputs clamped to their range, outputs beyond their declared range (one warning
            per call, with the counts).
        """
        given: Mapping[str, ArrayLike] = (
            values if inputs is None else {**inputs, **values} if values else inputs
        )
        if self._tables is None:
            x, shape = self._prepare(given, allow_nan)
            result = self._general(x, shape, previous, sequence)[0]
        else:
            x, shape = self._prepare(given, allow_nan, clamp=False)  # the kernel clamps
            result = self._lookup(x, shape, previous, sequence)
        warn_beyond(self.ruleset, result, stacklevel=2)
        if all(isinstance(v, _NUMBERS) for v in given.values()):
            return {name: float(value[0]) for name, value in result.items()}
        return result

    def evaluate(
        self,
        inputs: Mapping[str, ArrayLike],
        *,
        previous: Mapping[str, ArrayLike] | None = None,
        sequence: bool = False,
        allow_nan: bool = False,
    ) -> Evaluation:
        """Evaluate by the reference path and keep the rules' firing strengths.

        Parameters and errors as :meth:`__call__`.
        """
        x, shape = self._prepare(inputs, allow_nan)
        outputs, s, fired = self._general(x, shape, previous, sequence)
        warn_beyond(self.ruleset, outputs, stacklevel=2)
        return Evaluation(outputs, s.T, fired)

    def firing_strengths(self, inputs: Mapping[str, ArrayLike]) -> FloatArray:
        """Activation degree of every rule, shape (N, n_rules), N = broadcast input size."""
        x, _ = self._prepare(inputs)
        return self._strengths(x).T

    def aggregate(self, inputs: Mapping[str, ArrayLike]) -> dict[str, Aggregate]:
        """Per output, each rule's consequent and their aggregate at every point.

        Meant for a few points (plots, explanations): ``implied`` holds N × A × R numbers.

        Parameters
        ----------
        inputs : mapping of str to array_like
            As for :meth:`__call__`; the broadcast inputs are flattened to N rows.

        Returns
        -------
        dict of str to Aggregate
            One entry per output, in order.

        Examples
        --------
        >>> import fuzzyrled
        >>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("tipper"))
        >>> agg = ctl.aggregate({"service": 3.0, "food": 8.0})["tip"]
        >>> agg.mu.shape, agg.implied.shape
        ((1, 200), (1, 3, 200))
        """
        x, shape = self._prepare(inputs)
        values, s, _ = self._general(x, shape, None, False)
        env = self._env(x)
        result = {}
        for out in self._outs:
            deg = consequent_degrees(out, s)
            n, a, r = x.shape[1], len(out.term), out.x.size
            implied: list[FloatArray] = []
            if out.kind == "mamdani":
                level, mu = np.full((n, a), np.nan), aggregate(out, deg, implied)
            else:
                level, mu = levels(out, x, out.term, deg, env).T, np.empty((n, 0))
            env[out.name] = values[out.name].reshape(-1)
            result[out.name] = Aggregate(
                rule=out.rule,
                term=out.term,
                degree=deg.T,
                level=level,
                x=out.x,
                implied=np.stack(implied, axis=1) if implied else np.empty((n, a, r)),
                mu=mu,
                value=values[out.name].reshape(-1),
            )
        return result

    # ---------------------------------------------------------------- input and output policy

    def _prepare(
        self, inputs: Mapping[str, ArrayLike], allow_nan: bool = False, *, clamp: bool = True
    ) -> tuple[FloatArray, tuple[int, ...]]:
        """Checked inputs, one row per input ``(n_inputs, N)``, and their broadcast shape.

        Python floats take a short way (no broadcasting, ``math.isfinite``); arrays of one
        shape are stacked in one call. Any problem found is reported by the column-by-column
        check, so the message is the same whichever way the values came in. With ``clamp``,
        inputs whose policy is ``clamp`` are clamped to their range.
        """
        values = self._values(inputs)
        names = self.inputs
        if all(isinstance(v, float) for v in values):
            x = np.array(values, dtype=np.float64).reshape(len(values), 1)
            shape: tuple[int, ...] = (1,)
            clean = all(math.isfinite(v) for v in values)  # type: ignore[arg-type]
        else:
            x, shape = self._matrix(values)
            clean = math.isfinite(np.add.reduce(x, axis=None))  # NaN or inf poisons the sum
        in_vars = self._rules.in_vars
        if not clean:  # find the first problem, input by input (or let NaN through)
            for i, (name, var) in enumerate(zip(names, in_vars, strict=True)):
                _check_column(name, var, x[i], allow_nan)
        else:
            for i in self._strict:
                _check_column(names[i], in_vars[i], x[i], allow_nan)
        if self._clamp is not None:
            warn_clamped(self.ruleset, x, *self._clamp, stacklevel=3)
        if clamp and self._clamp is not None:
            np.maximum(x, self._clamp[0], out=x)
            np.minimum(x, self._clamp[1], out=x)
        return x, shape

    def _values(self, inputs: Mapping[str, ArrayLike]) -> list[ArrayLike]:
        """The input values in input order; an error for an unknown or a missing name."""
        try:
            values = [inputs[name] for name in self.inputs]
        except KeyError:
            values = []
        if len(values) != len(self.inputs) or len(inputs) != len(self.inputs):
            self._raise_for_names(inputs)
        return values

    def _raise_for_names(self, inputs: Mapping[str, ArrayLike]) -> None:
        unknown = [name for name in inputs if name not in self.inputs]
        if unknown:
            raise InputError(
                f"unknown input '{unknown[0]}' (expected one of {', '.join(self.inputs)}"
                f"{suggest(str(unknown[0]), self.inputs)})"
            )
        missing = [name for name in self.inputs if name not in inputs]
        raise InputError(
            f"missing input(s) {', '.join(repr(m) for m in missing)} "
            f"(expected {', '.join(self.inputs)})"
        )

    def _matrix(self, values: list[ArrayLike]) -> tuple[FloatArray, tuple[int, ...]]:
        """The inputs as rows of a new ``(n_inputs, N)`` array, and their broadcast shape."""
        try:  # inputs of one shape: one call
            stacked = np.array(values, dtype=np.float64)
        except (TypeError, ValueError):  # different shapes, or not numbers: see below
            stacked = None
        if stacked is not None and stacked.ndim >= 1 and stacked.shape[0] == len(values) > 0:
            return stacked.reshape(len(values), -1), stacked.shape[1:] or (1,)
        arrays = []
        for name, value in zip(self.inputs, values, strict=True):
            try:
                arrays.append(np.asarray(value, dtype=float))
            except (TypeError, ValueError) as exc:
                raise InputError(f"input '{name}': expected numbers, got {value!r}") from exc
        try:
            broadcast = np.broadcast_arrays(*arrays)
        except ValueError as exc:
            shapes = ", ".join(f"{n}: {a.shape}" for n, a in zip(self.inputs, arrays, strict=True))
            raise InputError(f"input shapes do not broadcast ({shapes})") from exc
        shape = broadcast[0].shape or (1,)
        x = np.empty((len(arrays), math.prod(shape)))
        for i, arr in enumerate(broadcast):
            x[i] = arr.reshape(-1)
        return x, shape

    # ---------------------------------------------------------------- display (Jupyter, plots)

    def __repr__(self) -> str:
        from fuzzyrled.display import ruleset_summary

        return f"Controller({ruleset_summary(self.ruleset)})"

    def _repr_html_(self) -> str:
        from fuzzyrled.display import ruleset_html

        path = "table path (numba kernel)" if self.factorised else "reference path"
        return ruleset_html(self.ruleset, kind="controller", note=path)

    def _repr_png_(self) -> bytes:
        from fuzzyrled.display import variables_png

        return variables_png(self.ruleset)

    def plot(self) -> Figure:
        """The membership functions of every variable (:func:`fuzzyrled.plots.plot_variables`)."""
        return self.ruleset.plot()

    def view(self, inputs: Mapping[str, float] | None = None, /, **values: float) -> Figure:
        """The rules fired at one point (:func:`fuzzyrled.plots.plot_rules`); a new Figure.

        ``ctl.view(service=3, food=8)`` or ``ctl.view({"service": 3, "food": 8})``.
        """
        from fuzzyrled.display import inline_figures
        from fuzzyrled.plots import plot_rules

        inline_figures()
        return plot_rules(self, values if inputs is None else {**inputs, **values})

    # ---------------------------------------------------------------- evaluation paths

    def _lookup(
        self,
        x: FloatArray,
        shape: tuple[int, ...],
        previous: Mapping[str, ArrayLike] | None,
        sequence: bool,
    ) -> dict[str, FloatArray]:
        """The table path: the kernel per output, then ``hold`` / ``error`` where none fired."""
        lookup_batch, tables = self._lookup_batch, self._tables
        assert lookup_batch is not None and tables is not None  # the table path
        n = x.shape[1]
        result: dict[str, FloatArray] = {}
        for out, table in zip(self._outs, tables, strict=True):
            value = np.empty(n)
            fired = np.empty(n, dtype=np.bool_)
            lookup_batch(table, x[0], x[1], value, fired)
            if table.no_fire_error or (table.no_fire_hold and (previous or sequence)):
                raw = np.where(fired, value, np.nan)  # the policy's own fill, as the reference's
                value = finish_output(out, raw, fired, shape, previous, sequence)
            result[out.name] = value.reshape(shape)
        return result

    def _strengths(self, x: FloatArray) -> FloatArray:
        """Rule strengths, one row per rule: (n_rules, N)."""
        n = x.shape[1]
        if n <= CHUNK:
            return strengths(self._rules, x)
        out = np.empty((self.n_rules, n))
        for start in range(0, n, CHUNK):
            rows = slice(start, start + CHUNK)
            out[:, rows] = strengths(self._rules, x[:, rows])
        return out

    def _env(self, x: FloatArray) -> dict[str, FloatArray]:
        return {name: x[i] for i, name in enumerate(self.inputs)}

    def _general(
        self,
        x: FloatArray,
        shape: tuple[int, ...],
        previous: Mapping[str, ArrayLike] | None,
        sequence: bool,
    ) -> tuple[dict[str, FloatArray], FloatArray, dict[str, BoolArray]]:
        """The reference path: outputs, rule strengths (R, N) and per output where it fired."""
        s = self._strengths(x)
        env = self._env(x)
        result: dict[str, FloatArray] = {}
        fired: dict[str, BoolArray] = {}
        for out in self._outs:
            value, alive = _defuzzify_chunked(out, x, s, env)
            final = finish_output(out, value, alive, shape, previous, sequence)
            env[out.name] = final
            result[out.name], fired[out.name] = final.reshape(shape), alive
        return result, s, fired


_NUMBERS = (int, float, np.number)
"""Input values that make a call return Python floats (``bool`` is an ``int``, as in numpy)."""


def _defuzzify_chunked(
    out: CompiledOutput, x: FloatArray, s: FloatArray, env: dict[str, FloatArray]
) -> tuple[FloatArray, BoolArray]:
    """:func:`~fuzzyrled.inference.defuzzify` over chunks of rows.

    A Mamdani output's temporaries hold rows × resolution numbers: kept near 1 MiB, in scratch
    reused by every chunk.
    """
    n = x.shape[1]
    work = None
    step = CHUNK
    if out.kind == "mamdani":
        step = max(8, MAMDANI_CHUNK // max(out.x.size, 1))
        size = (min(n, step), out.x.size)
        work = (np.empty(size), np.empty(size), np.empty(size))
    if n <= step:
        return defuzzify(out, x, s, env, work)
    value = np.empty(n)
    alive = np.empty(n, dtype=bool)
    for start in range(0, n, step):
        rows = slice(start, start + step)
        chunk_env = {k: v[rows] for k, v in env.items()}
        value[rows], alive[rows] = defuzzify(out, x[:, rows], s[:, rows], chunk_env, work)
    return value, alive


def _check_column(name: str, var: InputVariable, col: FloatArray, allow_nan: bool) -> None:
    """Raise for the first non-finite value, then for the first value out of its range.

    NaN passes with ``allow_nan``; the range is checked under the ``error`` policy only.
    """
    finite = np.isfinite(col)
    if not finite.all():
        bad = ~finite & ~(allow_nan & np.isnan(col))
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise InputError(f"input '{name}' row {row}: expected a finite number, got {col[row]}")
    if var.out_of_range == "error":
        lo, hi = var.range
        out = (col < lo) | (col > hi)
        if out.any():
            row = int(np.flatnonzero(out)[0])
            raise InputError(
                f"input '{name}' row {row}: {col[row]:g} is outside its range [{lo:g}, {hi:g}]"
            )


def compile(ruleset: Ruleset) -> Controller:  # noqa: A001 - the public name mirrors the design
    """Compile a ruleset into a :class:`Controller`.

    Parameters
    ----------
    ruleset : Ruleset
        A validated ruleset.

    Returns
    -------
    Controller

    Examples
    --------
    >>> import fuzzyrled
    >>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
    >>> ctl.inputs, ctl.outputs, ctl.n_rules
    (('d', 'e'), ('F',), 30)
    """
    in_vars = tuple(ruleset.inputs.values())
    clamped = [v.out_of_range == "clamp" for v in in_vars]
    bounds = None
    if any(clamped):  # -inf / inf: the column is left as it is
        lo = [v.range[0] if c else -math.inf for v, c in zip(in_vars, clamped, strict=True)]
        hi = [v.range[1] if c else math.inf for v, c in zip(in_vars, clamped, strict=True)]
        bounds = (np.array(lo, dtype=float)[:, None], np.array(hi, dtype=float)[:, None])
    why_not = table_ineligibility(ruleset)
    tables, kernel = None, None
    if why_not is None:  # numba is imported here, and only here
        from fuzzyrled.table import lookup_batch

        tables, kernel = output_tables(ruleset), lookup_batch
    return Controller(
        ruleset=ruleset,
        inputs=tuple(ruleset.inputs),
        outputs=tuple(ruleset.outputs),
        rule_texts=tuple(s.rule.text for s in ruleset.parsed_rules),
        _rules=compile_rules(ruleset),
        _tables=tables,
        _lookup_batch=kernel,
        _not_factorised=why_not,
        _clamp=bounds,
        _strict=tuple(i for i, v in enumerate(in_vars) if v.out_of_range == "error"),
    )
