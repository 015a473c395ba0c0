"""The numeric kernels of a compiled controller: strengths, activation, defuzzification.

:mod:`fuzzyrled.engine` compiles a ruleset into the plain arrays of :class:`CompiledOutput` and
the proposition / program tables used here; every function takes a batch of N rows and works on
whole arrays (loops run over rules, terms and assignments, never over rows).

Semantics are fuzzylite 8's where fuzzylite defines them:

- activation degrees of consequents are ``strength * weight``, hedged, then NaN and ``-inf`` taken
  as 0 and ``+inf`` as 1 (``fuzzylite.term.Activated.degree``);
- an output named in an antecedent reads the activation degree of that output term aggregated
  over the rules *before* the reading rule (``Aggregated.activation_degree``: the output's
  aggregation, else ``max`` for Mamdani and the unbounded sum for weighted outputs);
- weighted outputs whose terms are monotonic use Tsukamoto: each consequent's level is the
  abscissa where its term reaches its degree;
- activation methods (first, last, highest, lowest, proportional, threshold) keep or rescale the
  rule strengths of each row; a rule left out contributes nothing (degree 0).
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from fuzzyrled._types import BoolArray, FloatArray, IntArray
from fuzzyrled.defuzzify import INTEGRAL_DEFUZZIFIERS, WEIGHTED_DEFUZZIFIERS
from fuzzyrled.errors import NoRuleFiredError
from fuzzyrled.model import Activation, InputVariable, OutputVariable
from fuzzyrled.norms import HEDGES, SNORMS, TNORMS, reduce_snorm, reduce_tnorm
from fuzzyrled.terms import Function, MembershipTerm

# An antecedent program: ("p", k) | ("not", prog) | ("and", progs) | ("or", progs)
Program = tuple[Any, ...]
OutputKind = Literal["sugeno", "tsukamoto", "mamdani"]

_COMPARE: dict[str, Callable[[Any, Any], Any]] = {
    "<": operator.lt,
    "<=": operator.le,
    "==": operator.eq,
    "!=": operator.ne,
    ">=": operator.ge,
    ">": operator.gt,
}


@dataclass(frozen=True, eq=False)
class CompiledOutput:
    """One output's compiled consequents and defuzzification settings."""

    name: str
    variable: OutputVariable
    kind: OutputKind
    defuzzifier: str
    aggregation: str | None  # None: textbook weighted average over assignments (weighted only)
    implication: str
    rule: IntArray  # (A,) rule index of each assignment
    term: IntArray  # (A,) term index of each assignment
    weight: FloatArray  # (A,) per-assignment weight
    hedges: tuple[tuple[str, ...], ...]  # (A,) consequent hedges, applied to the degree
    z_const: FloatArray  # (T,) constant term values (NaN for other terms)
    z_coef: FloatArray  # (T, n_in) linear coefficients (0 for others)
    z_intercept: FloatArray  # (T,) linear intercepts, constants' values
    functions: tuple[tuple[int, Function], ...]  # Sugeno formula terms by term index
    terms: tuple[MembershipTerm, ...]  # Tsukamoto: the monotonic terms, in order (else empty)
    x: FloatArray  # (res,) Mamdani universe (empty for weighted outputs)
    term_mu: FloatArray  # (T, res) Mamdani term memberships on x
    bilinear: tuple[FloatArray, FloatArray] | None  # (W, F), shapes (T_rows, T_cols)

    @property
    def read_aggregation(self) -> str:
        """The s-norm an antecedent reading this output aggregates degrees with."""
        if self.aggregation is not None:
            return self.aggregation
        return "max" if self.kind == "mamdani" else "unbounded_sum"


@dataclass(frozen=True)
class Tables:
    """What the strength kernel needs, extracted from a controller."""

    in_vars: tuple[InputVariable, ...]
    props: tuple[tuple[int, int, int, tuple[str, ...]], ...]  # (source, var, term, hedges)
    groups: tuple[tuple[IntArray, IntArray], ...]
    others: tuple[tuple[int, Program], ...]
    chained: tuple[tuple[int, Program, tuple[int, ...]], ...]
    weights: FloatArray
    and_: str
    or_: str
    activation: Activation
    outs: tuple[CompiledOutput, ...]


def memberships(var: InputVariable | OutputVariable, column: FloatArray) -> FloatArray:
    """Membership of every term of ``var``: shape (N, n_terms)."""
    if not var.terms:
        return np.empty((len(column), 0))
    return np.stack([term.membership(column) for term in var.terms.values()], axis=-1)


def _hedged(column: FloatArray, hedges: tuple[str, ...]) -> FloatArray:
    for hedge in reversed(hedges):
        column = HEDGES[hedge](column)
    return column


def strengths(tab: Tables, x: FloatArray) -> FloatArray:
    """Activation degree of every rule (strength times rule weight), shape (N, n_rules)."""
    n = len(x)
    mus = [memberships(var, x[:, i]) for i, var in enumerate(tab.in_vars)]
    props = np.zeros((n, len(tab.props)))
    for k, (source, i, t, hedges) in enumerate(tab.props):
        if source == 0:
            col = mus[i][:, t] if t >= 0 else np.ones(n)
            props[:, k] = _hedged(col, hedges)
    out = np.zeros((n, len(tab.weights)))
    for rules, index in tab.groups:
        out[:, rules] = reduce_tnorm(tab.and_, props[:, index], axis=-1)
    for rule, program in tab.others:
        out[:, rule] = _run(program, props, tab.and_, tab.or_)
    out *= tab.weights
    for rule, program, reads in tab.chained:
        for k in reads:
            _, o, t, hedges = tab.props[k]
            props[:, k] = _hedged(_output_degree(tab.outs[o], t, out, rule), hedges)
        out[:, rule] = _run(program, props, tab.and_, tab.or_) * tab.weights[rule]
    return activate(tab.activation, out)


def _output_degree(out: CompiledOutput, term: int, s: FloatArray, before: int) -> FloatArray:
    """Aggregated degree of ``out`` is ``term`` over the rules before rule ``before``."""
    picked = np.flatnonzero((out.rule < before) & (out.term == term))
    deg = consequent_degrees(out, s, picked)
    return reduce_snorm(out.read_aggregation, deg, axis=-1)


def _run(program: Program, props: FloatArray, and_: str, or_: str) -> FloatArray:
    kind = program[0]
    if kind == "p":
        return props[:, program[1]]
    if kind == "not":
        return 1.0 - _run(program[1], props, and_, or_)
    values = np.stack([_run(p, props, and_, or_) for p in program[1]], axis=-1)
    if kind == "and":
        return reduce_tnorm(and_, values, axis=-1)
    return reduce_snorm(or_, values, axis=-1)


def activate(method: Activation, s: FloatArray) -> FloatArray:
    """Apply an activation method to rule strengths (N, R); rules left out get 0.

    Examples
    --------
    >>> s = np.array([[0.2, 0.9, 0.5]])
    >>> activate(Activation(type="highest", rules=2), s)
    array([[0. , 0.9, 0.5]])
    >>> activate(Activation(type="first", rules=1, threshold=0.3), s)
    array([[0. , 0.9, 0. ]])
    """
    kind = method.type
    if kind == "general":
        return s
    positive = s > 0.0
    if kind == "proportional":
        total = np.where(positive, s, 0.0).sum(axis=-1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(positive, s / total, 0.0)
    if kind == "threshold":
        keep = np.asarray(_COMPARE[method.comparator](s, method.threshold))
    elif kind in ("first", "last"):
        eligible = positive & (s >= method.threshold)
        counted = eligible if kind == "first" else eligible[:, ::-1]
        rank = np.cumsum(counted, axis=-1)
        keep = counted & (rank <= method.rules)
        keep = keep if kind == "first" else keep[:, ::-1]
    else:  # highest, lowest: ties go to the earlier rule
        key = np.where(positive, -s if kind == "highest" else s, np.inf)
        order = np.argsort(key, axis=-1, kind="stable")
        ranks = np.empty_like(order)
        np.put_along_axis(ranks, order, np.arange(s.shape[-1])[None, :], axis=-1)
        keep = positive & (ranks < method.rules)
    return np.where(keep, s, 0.0)


def consequent_degrees(
    out: CompiledOutput, s: FloatArray, picked: IntArray | None = None
) -> FloatArray:
    """Activation degree of the (picked) assignments of an output, shape (N, A).

    ``strength * weight``, hedged, then NaN and ``-inf`` as 0, ``+inf`` as 1 (fuzzylite).
    """
    index = np.arange(len(out.rule)) if picked is None else picked
    deg = s[:, out.rule[index]] * out.weight[index]
    for col, a in enumerate(index):
        if out.hedges[a]:
            deg[:, col] = _hedged(deg[:, col], out.hedges[a])
    out_deg: FloatArray = np.nan_to_num(deg, nan=0.0, neginf=0.0, posinf=1.0)
    return out_deg


def group_by_term(
    out: CompiledOutput, deg: FloatArray, aggregation: str
) -> tuple[FloatArray, IntArray]:
    """Fuzzylite's weighted aggregation: one degree per distinct consequent term, (N, G), (G,)."""
    terms = np.unique(out.term)
    w = np.stack(
        [reduce_snorm(aggregation, deg[:, out.term == t], axis=-1) for t in terms], axis=-1
    )
    return w.reshape(len(deg), len(terms)), terms


def levels(
    out: CompiledOutput,
    x: FloatArray,
    cols: IntArray,
    w: FloatArray,
    env: Mapping[str, FloatArray],
) -> FloatArray:
    """Output level of each consequent column, (N, C), for the column terms ``cols``.

    Constants and linear terms from the inputs ``x``; formula terms from ``env`` (inputs and
    earlier outputs, (N,) each) with ``x`` bound to the column's degree ``w``; Tsukamoto terms
    by inverting the term at ``w``.
    """
    if out.kind == "tsukamoto":
        z = np.empty_like(w)
        for j, t in enumerate(cols):
            z[:, j] = out.terms[t].tsukamoto(w[:, j])
        return z
    z = out.z_intercept[cols] + x @ out.z_coef[cols].T
    for t, term in out.functions:
        mask = cols == t
        if mask.any():
            bound = {k: v[:, None] for k, v in env.items()}
            bound["x"] = w[:, mask]
            z[:, mask] = np.broadcast_to(term.evaluate(bound), w[:, mask].shape)
    return z


def aggregate(out: CompiledOutput, deg: FloatArray, keep: list[FloatArray] | None = None) -> Any:
    """Aggregated implied sets of a Mamdani output, (N, R); ``keep`` collects each (N, R)."""
    implication = TNORMS[out.implication]
    aggregation = out.aggregation or "max"
    total = np.zeros((len(deg), out.x.size))
    for a, t in enumerate(out.term):
        implied = implication(deg[:, a : a + 1], out.term_mu[t][None, :])
        if keep is not None:
            keep.append(implied)
        if aggregation == "max":
            np.maximum(total, implied, out=total)
        else:
            total = SNORMS[aggregation](total, implied)
    return total


def defuzzify(
    out: CompiledOutput, x: FloatArray, s: FloatArray, env: Mapping[str, FloatArray]
) -> tuple[FloatArray, BoolArray]:
    """Crisp value of one output for rows ``x`` with rule strengths ``s``: (N,), fired (N,)."""
    deg = consequent_degrees(out, s)
    alive: BoolArray = np.asarray((deg > 0.0).any(axis=1))
    if out.kind == "mamdani":
        total = aggregate(out, deg)
        value = np.full(len(deg), np.nan)
        if alive.any():
            value[alive] = INTEGRAL_DEFUZZIFIERS[out.defuzzifier](out.x, total[alive])
    else:
        cols = out.term
        if out.aggregation is not None:
            deg, cols = group_by_term(out, deg, out.aggregation)
        z = levels(out, x, cols, deg, env)
        with np.errstate(invalid="ignore", over="ignore"):
            value = WEIGHTED_DEFUZZIFIERS[out.defuzzifier](deg, z)
    return np.where(alive, value, np.nan), alive


def finish_output(
    out: CompiledOutput,
    value: FloatArray,
    fired: BoolArray,
    shape: tuple[int, ...],
    previous: Mapping[str, ArrayLike] | None,
    sequence: bool,
) -> FloatArray:
    """Apply the no-fire policy (where no rule fired, or the value is NaN) and the clip."""
    var = out.variable
    if var.no_fire == "error" and not fired.all():
        row = int(np.flatnonzero(~fired)[0])
        raise NoRuleFiredError(f"no rule fired for output '{out.name}' at row {row}")
    dead = ~fired | np.isnan(value)
    if dead.any() and var.no_fire != "nan":
        value = _fill(out.name, var, value, dead, shape, previous, sequence)
    if var.clip:
        value = np.clip(value, *var.range)
    return value


def _fill(
    name: str,
    var: OutputVariable,
    value: FloatArray,
    dead: BoolArray,
    shape: tuple[int, ...],
    previous: Mapping[str, ArrayLike] | None,
    sequence: bool,
) -> FloatArray:
    value = np.where(dead, np.nan, value)
    held = previous is not None and name in previous and var.no_fire == "hold"
    if var.no_fire == "hold" and sequence:
        start = np.nan
        if held:
            assert previous is not None
            start = float(np.asarray(previous[name], dtype=float).reshape(-1)[-1])
        last = np.maximum.accumulate(np.where(dead, -1, np.arange(len(value))))
        carried = np.where(last >= 0, value[np.maximum(last, 0)], start)
        value = np.where(dead, carried, value)
    elif held:
        assert previous is not None
        before = np.broadcast_to(np.asarray(previous[name], dtype=float), shape).reshape(-1)
        value = np.where(dead, before, value)
    filled: FloatArray = np.where(np.isnan(value), var.default, value)
    return filled


def bilinear_form(left: FloatArray, table: FloatArray, right: FloatArray) -> FloatArray:
    """Row-wise ``left[n] @ table @ right[n]``, shapes (N, I), (I, J), (N, J) -> (N,).

    Elementwise products summed in a fixed order (not BLAS, whose blocking depends on N), so a
    row gives the same bits alone as inside any batch.
    """
    acc = left[:, :1] * table[0]
    for i in range(1, table.shape[0]):
        acc += left[:, i : i + 1] * table[i]
    acc *= right
    out = acc[:, 0].copy()
    for j in range(1, table.shape[1]):
        out += acc[:, j]
    return out
