"""A ruleset in factorised form: its two-input rule table as corner values, with its policies.

:class:`FactorisedRuleset` decides whether a ruleset qualifies for the factorised weighted
average of :mod:`fuzzyrled.kernels` (the method, its accuracy and its batch sizes are explained
there), builds its :class:`~fuzzyrled.kernels.BilinearTable` and applies the ruleset's input
clamping, no-fire defaults and output clipping around the kernel. :mod:`fuzzyrled.engine` builds
one per compiled controller whose ruleset qualifies, :mod:`plant.planner` one per planner.

Examples
--------
>>> import fuzzyrled
>>> fr = FactorisedRuleset.from_ruleset(fuzzyrled.load_builtin("rled_avoidance"))
>>> fr.inputs, fr.outputs, fr.policy_lean
(('d', 'e'), ('F',), True)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fuzzyrled import kernels
from fuzzyrled._types import BoolArray, FloatArray
from fuzzyrled.kernels import (
    CHUNK,
    BilinearTable,
    Kind,
    _few,
    _Policies,
    bilinear_weighted_average,
)
from fuzzyrled.piecewise import PiecewiseLinearTable

if TYPE_CHECKING:
    from fuzzyrled.model import Ruleset

__all__ = ["FactorisedRuleset"]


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

        The same bits as :meth:`__call__` on arrays (see :mod:`fuzzyrled.kernels`), for callers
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
        if n <= kernels.FEW and xc.shape == xr.shape:  # tunable there, read at call time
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
        """Raw outputs before the no-fire policy, straight from the kernel.

        See :func:`~fuzzyrled.kernels.bilinear_weighted_average`.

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
