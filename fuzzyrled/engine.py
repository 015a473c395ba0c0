"""Compile a ruleset into plain arrays and evaluate it on batches.

:func:`compile` turns a validated :class:`~fuzzyrled.model.Ruleset` into a :class:`Controller`:
rule antecedents become index arrays over a table of propositions, consequents become arrays of
rule and term indices, Mamdani output terms are sampled once on their universe. Evaluation touches
only those arrays and is vectorised over the batch: the Python loops run over terms, rule groups
and output assignments, never over samples (the kernels are in :mod:`fuzzyrled.inference`).
Inputs are checked once per call (names, finite values, the range policy), cheaply for Python
floats and for arrays of one shape.

A zero-order Takagi–Sugeno rule base whose rules are all un-hedged product conjunctions of one
term of each of two inputs (the paper's 6 × 5 table) is evaluated in factorised form: with
membership vectors ``μ_r`` and ``μ_c`` of the two inputs, per-cell weight sums ``W`` and weighted
consequents ``F``, the weighted average is ``(μ_rᵀ F μ_c) / (μ_rᵀ W μ_c)``: no rule-strength
matrix at all. The general path computes the same numbers and is used for explanations. A call
on a few points (a scalar is a batch of one) runs the kernel's few-point form: the same
operations on Python floats, hence the same bits as that point inside any batch
(:mod:`fuzzyrled.kernels`).

Outputs are finished one after the other, in declaration order: a formula term of a weighted
output may read the final value of an output declared before it (fuzzylite's semantics).

Examples
--------
>>> import fuzzyrled
>>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
>>> out = ctl({"d": [-2.8, 0.2], "e": [-2.0, 0.0]})
>>> out["F"].shape
(2,)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from fuzzyrled._types import BoolArray, FloatArray, IntArray
from fuzzyrled.defuzzify import universe
from fuzzyrled.errors import InputError, suggest
from fuzzyrled.factorised import FactorisedRuleset
from fuzzyrled.inference import (
    CompiledOutput,
    OutputKind,
    Program,
    Tables,
    aggregate,
    bilinear_form,
    consequent_degrees,
    defuzzify,
    finish_output,
    levels,
    memberships,
    strengths,
)
from fuzzyrled.model import InputVariable, Ruleset
from fuzzyrled.rules import And, Expr, Not, Or, Proposition, simple_conjunction
from fuzzyrled.terms import Constant, Function, Linear, MembershipTerm

__all__ = ["CHUNK", "Aggregate", "Controller", "Evaluation", "compile"]

CHUNK = 32_768
"""Rows evaluated at a time: bounds memory (N × rules temporaries) and stays in cache."""

MAMDANI_CHUNK = 131_072
"""Rows × resolution samples of a Mamdani output evaluated at a time (1 MiB per scratch array:
measured the quickest of 32 Ki .. 1 Mi on the conformance engines)."""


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


@dataclass(frozen=True, eq=False)
class Controller:
    """A compiled ruleset. Call it with a mapping of input names to scalars or arrays.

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
    >>> float(ctl({"d": -2.8, "e": -2.0})["F"][0])   # rule 1: FL and BN -> LS
    0.5
    """

    ruleset: Ruleset
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    rule_texts: tuple[str, ...]
    _tables: Tables = field(repr=False)
    _bilinear_inputs: tuple[int, int] | None = field(repr=False)
    _kernel: FactorisedRuleset | None = field(repr=False, default=None)
    _clamp: tuple[FloatArray, FloatArray] | None = field(init=False, repr=False)  # (n_in, 1)
    _strict: tuple[int, ...] = field(init=False, repr=False)
    _lean: tuple[FactorisedRuleset, int, int] | None = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # the kernel gives the whole call (clamp, no-fire default / NaN, clip) when lean
        lean = None
        if self._bilinear_inputs is not None and self._kernel is not None:
            if self._kernel.policy_lean:
                lean = (self._kernel, *self._bilinear_inputs)
        object.__setattr__(self, "_lean", lean)
        in_vars = self._tables.in_vars
        clamped = [v.out_of_range == "clamp" for v in in_vars]
        bounds = None
        if any(clamped):  # -inf / inf: the column is left as it is
            lo = [v.range[0] if c else -math.inf for v, c in zip(in_vars, clamped, strict=True)]
            hi = [v.range[1] if c else math.inf for v, c in zip(in_vars, clamped, strict=True)]
            bounds = (np.array(lo, dtype=float)[:, None], np.array(hi, dtype=float)[:, None])
        object.__setattr__(self, "_clamp", bounds)
        strict = tuple(i for i, v in enumerate(in_vars) if v.out_of_range == "error")
        object.__setattr__(self, "_strict", strict)

    @property
    def n_rules(self) -> int:
        """Number of rules."""
        return len(self.rule_texts)

    @property
    def factorised(self) -> bool:
        """Whether calls use the factorised two-input fast path."""
        return self._bilinear_inputs is not None

    @property
    def _outs(self) -> tuple[CompiledOutput, ...]:
        return self._tables.outs

    def __call__(
        self,
        inputs: Mapping[str, ArrayLike],
        *,
        previous: Mapping[str, ArrayLike] | None = None,
        sequence: bool = False,
        allow_nan: bool = False,
    ) -> dict[str, FloatArray]:
        """Evaluate the controller.

        Parameters
        ----------
        inputs : mapping of str to array_like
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

        Returns
        -------
        dict of str to ndarray
            One array per output, with the broadcast shape of the inputs (at least 1-D).

        Raises
        ------
        fuzzyrled.errors.InputError
            Missing or unknown inputs, non-finite values, values out of range under the
            ``error`` policy.
        fuzzyrled.errors.NoRuleFiredError
            No rule fired for an output whose policy is ``error``.
        """
        if self._lean is not None:  # the kernel clamps and applies the no-fire policies itself
            kernel, r, c = self._lean
            values = self._values(inputs)
            if all(isinstance(v, float) and math.isfinite(v) for v in values):  # a scalar call
                row, col = float(values[r]), float(values[c])  # type: ignore[arg-type]
                few = kernel.few_outputs([row], [col])
                return {name: np.array(v) for name, v in zip(self.outputs, few, strict=True)}
            x, shape = self._checked(values, allow_nan, clamp=True)  # in place: no copies
            lean = kernel.with_policies(x[r], x[c])
            return {name: lean[o].reshape(shape) for o, name in enumerate(self.outputs)}
        x, shape = self._prepare(inputs, allow_nan)
        if self._bilinear_inputs is None:
            return self._general(x, shape, previous, sequence)[0]
        raw, fired = self._bilinear(x)
        result = {}
        for out in self._outs:
            value = finish_output(out, raw[out.name], fired[out.name], shape, previous, sequence)
            result[out.name] = value.reshape(shape)
        return result

    def evaluate(
        self,
        inputs: Mapping[str, ArrayLike],
        *,
        previous: Mapping[str, ArrayLike] | None = None,
        sequence: bool = False,
        allow_nan: bool = False,
    ) -> Evaluation:
        """Evaluate by the general path and keep the rules' firing strengths.

        Parameters and errors as :meth:`__call__`.
        """
        x, shape = self._prepare(inputs, allow_nan)
        outputs, s, fired = self._general(x, shape, previous, sequence)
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
        return self._checked(self._values(inputs), allow_nan, clamp=clamp)

    def _checked(
        self, values: list[ArrayLike], allow_nan: bool, *, clamp: bool
    ) -> tuple[FloatArray, tuple[int, ...]]:
        """:meth:`_prepare` after the names are checked: ``values`` in input order."""
        names = self.inputs
        if all(isinstance(v, float) for v in values):
            x = np.array(values, dtype=np.float64).reshape(len(values), 1)
            shape: tuple[int, ...] = (1,)
            clean = all(math.isfinite(v) for v in values)  # type: ignore[arg-type]
        else:
            x, shape = self._matrix(values)
            clean = math.isfinite(np.add.reduce(x, axis=None))  # NaN or inf poisons the sum
        in_vars = self._tables.in_vars
        if not clean:  # find the first problem, input by input (or let NaN through)
            for i, (name, var) in enumerate(zip(names, in_vars, strict=True)):
                _check_column(name, var, x[i], allow_nan)
        else:
            for i in self._strict:
                _check_column(names[i], in_vars[i], x[i], allow_nan)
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

    # ---------------------------------------------------------------- evaluation paths

    def _strengths(self, x: FloatArray) -> FloatArray:
        """Rule strengths, one row per rule: (n_rules, N)."""
        n = x.shape[1]
        if n <= CHUNK:
            return strengths(self._tables, x)
        out = np.empty((self.n_rules, n))
        for start in range(0, n, CHUNK):
            rows = slice(start, start + CHUNK)
            out[:, rows] = strengths(self._tables, x[:, rows])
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
        s = self._strengths(x)
        env = self._env(x)
        n = x.shape[1]
        result: dict[str, FloatArray] = {}
        fired: dict[str, BoolArray] = {}
        for out in self._outs:
            work = None
            # a Mamdani output holds rows × resolution temporaries: keep them near 1 MiB
            step = CHUNK if out.kind != "mamdani" else max(8, MAMDANI_CHUNK // max(out.x.size, 1))
            if out.kind == "mamdani":  # scratch reused by every chunk
                size = (min(n, step), out.x.size)
                work = (np.empty(size), np.empty(size), np.empty(size))
            if n <= step:
                value, alive = defuzzify(out, x, s, env, work)
            else:
                value = np.empty(n)
                alive = np.empty(n, dtype=bool)
                for start in range(0, n, step):
                    rows = slice(start, start + step)
                    chunk_env = {k: v[rows] for k, v in env.items()}
                    value[rows], alive[rows] = defuzzify(
                        out, x[:, rows], s[:, rows], chunk_env, work
                    )
            final = finish_output(out, value, alive, shape, previous, sequence)
            env[out.name] = final
            result[out.name], fired[out.name] = final.reshape(shape), alive
        return result, s, fired

    def _bilinear(self, x: FloatArray) -> tuple[dict[str, FloatArray], dict[str, BoolArray]]:
        assert self._bilinear_inputs is not None  # guarded by the caller
        r, c = self._bilinear_inputs
        if self._kernel is not None:  # piecewise-linear terms: cell look-up, no memberships
            value, alive = self._kernel.evaluate(x[r], x[c])
            names = self._kernel.outputs
            return (
                {name: value[o] for o, name in enumerate(names)},
                {name: alive[o] for o, name in enumerate(names)},
            )
        in_vars = self._tables.in_vars
        mu_r = memberships(in_vars[r], x[r])
        mu_c = memberships(in_vars[c], x[c])
        raw: dict[str, FloatArray] = {}
        fired: dict[str, BoolArray] = {}
        for out in self._outs:
            assert out.bilinear is not None
            w, f = out.bilinear
            num = bilinear_form(mu_r, f, mu_c)
            den = bilinear_form(mu_r, w, mu_c)
            alive = den > 0.0
            if out.defuzzifier == "weighted_sum":
                raw[out.name] = np.where(alive, num, np.nan)
            else:
                with np.errstate(invalid="ignore", divide="ignore"):
                    raw[out.name] = np.where(alive, num / den, np.nan)
            fired[out.name] = alive
        return raw, fired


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


# -------------------------------------------------------------------- compilation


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
    inputs = tuple(ruleset.inputs)
    outputs = tuple(ruleset.outputs)
    in_vars = tuple(ruleset.inputs.values())
    rules = [s.rule for s in ruleset.parsed_rules]
    props: dict[tuple[int, int, int, tuple[str, ...]], int] = {}

    def prop(p: Proposition) -> int:
        source, names = (0, inputs) if p.variable in ruleset.inputs else (1, outputs)
        i = names.index(p.variable)
        var = ruleset.variable(p.variable)
        t = -1 if "any" in p.hedges else var.term_names.index(p.term)
        hedges = tuple(h for h in p.hedges if h != "any")
        return props.setdefault((source, i, t, hedges), len(props))

    def program(e: Expr) -> Program:
        if isinstance(e, Proposition):
            return ("p", prop(e))
        if isinstance(e, Not):
            return ("not", program(e.operand))
        if isinstance(e, And):
            return ("and", tuple(program(o) for o in e.operands))
        assert isinstance(e, Or)
        return ("or", tuple(program(o) for o in e.operands))

    flat: dict[int, list[tuple[int, list[int]]]] = {}
    others: list[tuple[int, Program]] = []
    chained: list[tuple[int, Program, tuple[int, ...]]] = []
    for r, rule in enumerate(rules):
        prog = program(rule.antecedent)
        reads = tuple(sorted({k for k in _leaves(prog) if _source(props, k) == 1}))
        leaves = [prog] if prog[0] == "p" else list(prog[1]) if prog[0] == "and" else []
        if reads:
            chained.append((r, prog, reads))
        elif leaves and all(leaf[0] == "p" for leaf in leaves):
            flat.setdefault(len(leaves), []).append((r, [leaf[1] for leaf in leaves]))
        else:
            others.append((r, prog))
    groups = tuple(
        (
            np.array([r for r, _ in members], dtype=np.intp),
            np.array([i for _, i in members], dtype=np.intp),
        )
        for members in flat.values()
    )
    pair = _bilinear_pair(ruleset, rules)
    outs = tuple(_compile_output(ruleset, name, rules, inputs, pair) for name in outputs)
    ops = ruleset.operators
    tables = Tables(
        in_vars=in_vars,
        props=tuple(props),
        groups=groups,
        others=tuple(others),
        chained=tuple(chained),
        weights=np.array([rule.weight for rule in rules], dtype=float),
        and_=ops.and_,
        or_=ops.or_,
        activation=ops.activation,
        outs=outs,
    )
    return Controller(
        ruleset=ruleset,
        inputs=inputs,
        outputs=outputs,
        rule_texts=tuple(rule.text for rule in rules),
        _tables=tables,
        _bilinear_inputs=pair,
        _kernel=FactorisedRuleset.from_ruleset(ruleset) if pair is not None else None,
    )


def _source(props: dict[tuple[int, int, int, tuple[str, ...]], int], k: int) -> int:
    return next(key[0] for key, index in props.items() if index == k)


def _leaves(prog: Program) -> list[int]:
    if prog[0] == "p":
        return [int(prog[1])]
    if prog[0] == "not":
        return _leaves(prog[1])
    return [k for p in prog[1] for k in _leaves(p)]


def _bilinear_pair(ruleset: Ruleset, rules: Sequence[Any]) -> tuple[int, int] | None:
    """The two inputs of the factorised path, or None when it does not apply."""
    if (
        len(ruleset.inputs) != 2
        or not rules
        or ruleset.operators.and_ != "product"
        or ruleset.operators.activation.type != "general"
    ):
        return None
    for name, var in ruleset.outputs.items():
        if not ruleset.output_defuzzifier(name).is_weighted or ruleset.output_aggregation(name):
            return None
        if not all(isinstance(t, Constant) for t in var.terms.values()):
            return None
    names = tuple(ruleset.inputs)
    for rule in rules:
        terms = simple_conjunction(rule)
        if terms is None or set(terms) != set(names):
            return None
        if any(a.hedges for a in rule.consequents):
            return None
    return (0, 1)


def _kind(ruleset: Ruleset, name: str) -> OutputKind:
    var = ruleset.outputs[name]
    if not ruleset.output_defuzzifier(name).is_weighted:
        return "mamdani"
    levels_ = all(isinstance(t, (Constant, Linear, Function)) for t in var.terms.values())
    return "sugeno" if levels_ else "tsukamoto"


def _compile_output(
    ruleset: Ruleset,
    name: str,
    rules: Sequence[Any],
    inputs: tuple[str, ...],
    pair: tuple[int, int] | None,
) -> CompiledOutput:
    var = ruleset.outputs[name]
    term_names = var.term_names
    rule_idx, term_idx, weights, hedges = [], [], [], []
    for r, rule in enumerate(rules):
        for a in rule.consequents:
            if a.variable == name:
                rule_idx.append(r)
                term_idx.append(term_names.index(a.term))
                weights.append(a.weight)
                hedges.append(tuple(a.hedges))
    n_terms, n_in = len(term_names), len(inputs)
    z_const = np.full(n_terms, np.nan)
    z_coef = np.zeros((n_terms, n_in))
    z_intercept = np.zeros(n_terms)
    functions: list[tuple[int, Function]] = []
    for t, term in enumerate(var.terms.values()):
        if isinstance(term, Constant):
            z_const[t] = z_intercept[t] = term.value
        elif isinstance(term, Linear):
            z_intercept[t] = term.constant
            for input_name, coef in term.coefficients.items():
                z_coef[t, inputs.index(input_name)] = coef
        elif isinstance(term, Function):
            functions.append((t, term))
    kind = _kind(ruleset, name)
    defuzzifier = ruleset.output_defuzzifier(name)
    if kind == "mamdani":
        x = universe(var.range[0], var.range[1], defuzzifier.resolution)
        term_mu = np.stack([term.membership(x) for term in var.terms.values()])
        functions = []
    else:
        x = np.empty(0)
        term_mu = np.empty((n_terms, 0))
    monotonic = tuple(t for t in var.terms.values() if isinstance(t, MembershipTerm))
    rule_a = np.array(rule_idx, dtype=np.intp)
    term_a = np.array(term_idx, dtype=np.intp)
    weight_a = np.array(weights, dtype=float)
    bilinear = None
    if pair is not None:
        bilinear = _bilinear_tables(ruleset, rules, rule_a, term_a, weight_a, z_const)
    return CompiledOutput(
        name=name,
        variable=var,
        kind=kind,
        defuzzifier=defuzzifier.type,
        aggregation=ruleset.output_aggregation(name),
        implication=ruleset.operators.implication,
        rule=rule_a,
        term=term_a,
        weight=weight_a,
        hedges=tuple(hedges),
        z_const=z_const,
        z_coef=z_coef,
        z_intercept=z_intercept,
        functions=tuple(functions),
        terms=monotonic if kind == "tsukamoto" else (),
        x=x,
        term_mu=term_mu,
        bilinear=bilinear,
    )


def _bilinear_tables(
    ruleset: Ruleset,
    rules: Sequence[Any],
    rule_a: IntArray,
    term_a: IntArray,
    weight_a: FloatArray,
    z_const: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    row_name, col_name = tuple(ruleset.inputs)
    row_terms = ruleset.inputs[row_name].term_names
    col_terms = ruleset.inputs[col_name].term_names
    w = np.zeros((len(row_terms), len(col_terms)))
    f = np.zeros_like(w)
    for r, t, wa in zip(rule_a, term_a, weight_a, strict=True):
        terms = simple_conjunction(rules[r])
        assert terms is not None
        i, j = row_terms.index(terms[row_name]), col_terms.index(terms[col_name])
        weight = rules[r].weight * wa
        w[i, j] += weight
        f[i, j] += weight * z_const[t]
    return w, f
