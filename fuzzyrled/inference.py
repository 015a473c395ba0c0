"""The reference inference path: rule strengths, activation, defuzzification, no-fire policy.

Any terms, operators, hedges, activation methods and defuzzifiers, Takagi–Sugeno (zero- and
first-order), Tsukamoto and Mamdani: what every :class:`~fuzzyrled.engine.Controller` uses for
its explanations, and for its calls when the ruleset does not qualify for the table path
(:mod:`fuzzyrled.table`). The functions read the arrays of :mod:`fuzzyrled.compiler` and take a
batch of N rows as whole arrays (loops run over rules, terms and assignments, never over rows).

**Layout.** Everything is kept one row per input, proposition, rule, assignment or level, with
the batch along the last axis: inputs ``x`` (n_inputs, N), propositions (P, N), rule strengths
(R, N), consequent degrees (A, N), levels (A, N). Every operation then runs over N contiguous
numbers (numpy's cost for an (N, few) array is per row, a few times more), gathers copy whole
rows, and a sum over rules or assignments is a left-to-right loop of row additions: never a
numpy reduction along the short axis, whose order (pairwise or not) could change with N. So a
row gives the same bits alone as inside any batch. The public shapes of
:class:`~fuzzyrled.engine.Evaluation` and :class:`~fuzzyrled.engine.Aggregate` stay (N, ...).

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

import math
import operator
import warnings
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from fuzzyrled.compiler import CompiledOutput, CompiledRules, Program
from fuzzyrled.defuzzify import INTEGRAL_DEFUZZIFIERS, WEIGHTED_DEFUZZIFIERS
from fuzzyrled.errors import NonFiniteWarning, NoRuleFiredError
from fuzzyrled.model import Activation, OutputVariable
from fuzzyrled.norms import HEDGES, SNORMS, TNORMS, reduce_snorm, reduce_tnorm
from fuzzyrled.terms import Function
from fuzzyrled.types import BoolArray, FloatArray, IntArray

__all__ = [
    "activate",
    "aggregate",
    "consequent_degrees",
    "defuzzify",
    "finish_output",
    "group_by_term",
    "levels",
    "strengths",
    "weighted",
]

_COMPARE: dict[str, Callable[[Any, Any], Any]] = {
    "<": operator.lt,
    "<=": operator.le,
    "==": operator.eq,
    "!=": operator.ne,
    ">=": operator.ge,
    ">": operator.gt,
}


def _hedged(column: FloatArray, hedges: tuple[str, ...]) -> FloatArray:
    for hedge in reversed(hedges):
        column = HEDGES[hedge](column)
    return column


def strengths(tab: CompiledRules, x: FloatArray) -> FloatArray:
    """Activation degree of every rule (strength times rule weight), shape (R, N).

    ``x`` holds the inputs, shape (n_inputs, N).
    """
    n = x.shape[1]
    props = np.empty((len(tab.props), n))  # output propositions are set by the chained rules
    for i, plan in enumerate(tab.plans):
        if not plan.props:
            continue
        column = x[i]
        table = plan.table.term_memberships(column) if plan.table is not None else None
        cache: dict[int, FloatArray] = {}
        for k, t, hedges in plan.props:
            if t < 0:
                mu = np.ones(n)
            elif table is not None:
                mu = table[t]
            else:
                if t not in cache:
                    cache[t] = plan.terms[t].membership(column)
                    if isinstance(plan.terms[t], Function):
                        label = f"term '{plan.term_names[t]}' of input '{plan.name}'"
                        check_memberships(cache[t], plan.terms[t], label, plan.name, column)
                mu = cache[t]
            props[k] = _hedged(mu, hedges) if hedges else mu
    if tab.single_group:  # every rule a flat conjunction, in order: no scatter
        out = _conjunction(tab.and_, props, tab.groups[0][1])
    else:
        out = np.zeros((len(tab.weights), n)) if tab.chained else np.empty((len(tab.weights), n))
        for rules, index in tab.groups:
            out[rules] = _conjunction(tab.and_, props, index)
        for rule, program in tab.others:
            out[rule] = _run(program, props, tab.and_, tab.or_)
    if not tab.unit_weights:
        out *= tab.weights[:, None]
    for rule, program, reads in tab.chained:
        for k in reads:
            _, o, t, hedges = tab.props[k]
            props[k] = _hedged(_output_degree(tab.outs[o], t, out, rule), hedges)
        out[rule] = _run(program, props, tab.and_, tab.or_) * tab.weights[rule]
    if tab.activation.type == "general":
        return out
    # the activation methods work along the rules of each row: on (N, R), C-ordered as always
    active = activate(tab.activation, np.ascontiguousarray(out.T))
    return np.ascontiguousarray(active.T)


def _conjunction(and_: str, props: FloatArray, index: IntArray) -> FloatArray:
    """``and`` of the propositions ``index`` (R, K) of each rule: (R, N); folded left to right."""
    k = index.shape[1]
    if k == 1:
        single: FloatArray = props[index[:, 0]]
        return single
    if k == 2:  # what the fold does for two operands, without stacking them
        return TNORMS[and_](props[index[:, 0]], props[index[:, 1]])
    return reduce_tnorm(and_, props[index], axis=1)


def _output_degree(out: CompiledOutput, term: int, s: FloatArray, before: int) -> FloatArray:
    """Aggregated degree of ``out`` is ``term`` over the rules before rule ``before``: (N,)."""
    picked = np.flatnonzero((out.rule < before) & (out.term == term))
    deg = consequent_degrees(out, s, picked)
    return reduce_snorm(out.read_aggregation, deg, axis=0)


def _run(program: Program, props: FloatArray, and_: str, or_: str) -> FloatArray:
    kind = program[0]
    if kind == "p":
        return props[program[1]]
    if kind == "not":
        return 1.0 - _run(program[1], props, and_, or_)
    norm = TNORMS[and_] if kind == "and" else SNORMS[or_]
    first, *rest = (_run(p, props, and_, or_) for p in program[1])
    for value in rest:  # left to right, as reduce_tnorm / reduce_snorm fold
        first = norm(first, value)
    return first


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
    """Activation degree of the (picked) assignments of an output, shape (A, N).

    ``s`` the rule strengths (R, N). ``strength * weight``, hedged, then NaN and ``-inf`` as 0,
    ``+inf`` as 1 (fuzzylite).
    """
    if picked is None:
        deg: FloatArray = s[out.rule]
        if not out.unit_weight:
            deg *= out.weight[:, None]
        for a in out.hedged:
            deg[a] = _hedged(deg[a], out.hedges[a])
    else:
        deg = s[out.rule[picked]] * out.weight[picked][:, None]
        for row, a in enumerate(picked):
            if out.hedges[a]:
                deg[row] = _hedged(deg[row], out.hedges[a])
    if not math.isfinite(np.add.reduce(deg, axis=None)):  # NaN or inf poisons the sum
        np.nan_to_num(deg, copy=False, nan=0.0, neginf=0.0, posinf=1.0)
    return deg


def group_by_term(
    out: CompiledOutput, deg: FloatArray, aggregation: str
) -> tuple[FloatArray, IntArray]:
    """Fuzzylite's weighted aggregation: one degree per distinct consequent term, (G, N), (G,)."""
    w = np.empty((len(out.group_cols), deg.shape[1]))
    for j, rows in enumerate(out.group_cols):
        w[j] = deg[rows[0]] if rows.size == 1 else reduce_snorm(aggregation, deg[rows], axis=0)
    return w, out.group_terms


def levels(
    out: CompiledOutput,
    x: FloatArray,
    cols: IntArray,
    w: FloatArray,
    env: Mapping[str, FloatArray],
) -> FloatArray:
    """Output level of each consequent row, (C, N), for the terms ``cols`` (C,).

    Constants and linear terms from the inputs ``x`` (n_inputs, N): ``sum_i c_i x_i +
    constant``, summed in input order; formula terms from ``env`` (inputs and earlier outputs,
    (N,) each) with ``x`` bound to the row's degree ``w`` (C, N); Tsukamoto terms by inverting
    the term at ``w``.
    """
    if out.kind == "tsukamoto":
        z = np.empty_like(w)
        for j, t in enumerate(cols):
            z[j] = out.terms[t].tsukamoto(w[j])
        return z
    intercept = out.z_intercept[cols][:, None]
    if out.linear_inputs:
        coef = out.z_coef[cols]
        first, *rest = out.linear_inputs
        z = coef[:, first][:, None] * x[first]
        for i in rest:
            z += coef[:, i][:, None] * x[i]
        z += intercept
    else:
        z = np.empty(w.shape)
        z[...] = intercept
    for t, term in out.functions:
        mask = cols == t
        if mask.any():
            bound = dict(env)
            bound["x"] = w[mask]
            z[mask] = np.broadcast_to(term.evaluate(bound), w[mask].shape)
            _check_levels(z[mask], w[mask], out, t, env)
    return z


def check_memberships(mu: FloatArray, term: Any, label: str, name: str, x: FloatArray) -> None:
    """Warn of memberships of a formula term that are not finite numbers in [0, 1].

    Parameters
    ----------
    mu : ndarray, shape (N,)
        The term's memberships at ``x``.
    term : Function
        The term (its formula is quoted).
    label : str
        Names the term and its variable: ``"term 'X' of input 'd'"``.
    name : str
        The variable's name.
    x : ndarray, shape (N,)
        The points (NaN points, which activate nothing, are not checked).

    Warns
    -----
    fuzzyrled.errors.NonFiniteWarning
        Naming the term, the formula, the first bad point and value, and how many are bad.
    """
    with np.errstate(invalid="ignore"):
        bad = ~((mu >= 0.0) & (mu <= 1.0)) & ~np.isnan(x)
    if bad.any():
        first = int(np.argmax(bad))
        warnings.warn(
            f"{label}: formula '{term.formula}' gives {float(mu[first])!r} at {name} = "
            f"{float(x[first])!r} ({int(bad.sum())} of {bad.size} points; a membership should "
            "be a finite number in [0, 1]; a non-finite one makes its rules fire with strength 0)",
            NonFiniteWarning,
            stacklevel=2,
        )


def _check_levels(
    z: FloatArray, w: FloatArray, out: CompiledOutput, t: int, env: Mapping[str, FloatArray]
) -> None:
    """Warn of non-finite levels of a Sugeno formula term where its rule fires."""
    bad = ~np.isfinite(z) & (w > 0.0)
    if bad.any():
        row, col = (int(i[0]) for i in np.nonzero(bad))
        term_name = out.variable.term_names[t]
        formula = getattr(out.variable.terms[term_name], "formula", "?")
        point = ", ".join(f"{k}={float(np.asarray(v)[col])!r}" for k, v in env.items())
        warnings.warn(
            f"term '{term_name}' of output '{out.name}': formula "
            f"'{formula}' gives {float(z[row, col])!r} at {point} "
            f"({int(bad.sum())} firing rule-points; the output is NaN there)",
            NonFiniteWarning,
            stacklevel=2,
        )


_IMPLICATIONS: dict[str, np.ufunc] = {"min": np.minimum, "product": np.multiply}
"""Implication t-norms that are single ufuncs (``TNORMS`` gives the same functions)."""

Work = tuple[FloatArray, FloatArray, FloatArray]
"""Three scratch arrays of (rows, resolution) for :func:`aggregate`."""


def _max_into(total: FloatArray, implied: FloatArray, spare: FloatArray) -> None:
    np.maximum(total, implied, out=total)


def _probabilistic_into(total: FloatArray, implied: FloatArray, spare: FloatArray) -> None:
    np.multiply(total, implied, out=spare)  # (a + b) - a b, as norms.algebraic_sum
    total += implied
    total -= spare


def _bounded_into(total: FloatArray, implied: FloatArray, spare: FloatArray) -> None:
    total += implied  # min(1, a + b), as norms.bounded_sum
    np.minimum(total, 1.0, out=total)


def _sum_into(total: FloatArray, implied: FloatArray, spare: FloatArray) -> None:
    total += implied


_AGGREGATE_INTO: dict[str, Callable[[FloatArray, FloatArray, FloatArray], None]] = {
    "max": _max_into,
    "probabilistic_sum": _probabilistic_into,
    "bounded_sum": _bounded_into,
    "unbounded_sum": _sum_into,
}
"""S-norms computed in place: the same operations as :data:`~fuzzyrled.norms.SNORMS`, in the
same order, into the accumulator (no temporaries of rows × resolution)."""


def aggregate(
    out: CompiledOutput,
    deg: FloatArray,
    keep: list[FloatArray] | None = None,
    work: Work | None = None,
) -> Any:
    """Aggregated implied sets of a Mamdani output, (N, R); ``keep`` collects each (N, R).

    ``deg`` the consequent degrees (A, N). ``work``: scratch arrays of at least (N, R), reused
    across chunks; with the min or product implication and the max, probabilistic, bounded or
    unbounded sum, nothing else is allocated (the result is then ``work[0]``). Each of those
    s-norms gives ``S(0, v) = v`` for a degree ``v`` in [0, 1], so when every implied set is
    one (degrees and term memberships in [0, 1]) the accumulator starts from the first
    implied set instead of from zeros.
    """
    n, r = deg.shape[1], out.x.size
    aggregation = out.aggregation or "max"
    ufunc = _IMPLICATIONS.get(out.implication)
    into = _AGGREGATE_INTO.get(aggregation)
    if keep is None and ufunc is not None and into is not None and out.term.size:
        if work is None:
            work = (np.empty((n, r)), np.empty((n, r)), np.empty((n, r)))
        total, implied, spare = (w[:n] for w in work)
        direct = bool(
            out.unit_mu
            and deg.size
            and np.minimum.reduce(deg, axis=None) >= 0.0
            and np.maximum.reduce(deg, axis=None) <= 1.0
        )
        if not direct:
            total.fill(0.0)
        for a, t in enumerate(out.term):
            if a == 0 and direct:
                ufunc(deg[0][:, None], out.term_mu[t], out=total)
                continue
            ufunc(deg[a][:, None], out.term_mu[t], out=implied)
            into(total, implied, spare)
        return total
    implication = TNORMS[out.implication]
    total = np.zeros((n, r))
    for a, t in enumerate(out.term):
        implied = implication(deg[a][:, None], out.term_mu[t][None, :])
        if keep is not None:
            keep.append(implied)
        if aggregation == "max":
            np.maximum(total, implied, out=total)
        else:
            total = SNORMS[aggregation](total, implied)
    return total


def defuzzify(
    out: CompiledOutput,
    x: FloatArray,
    s: FloatArray,
    env: Mapping[str, FloatArray],
    work: Work | None = None,
) -> tuple[FloatArray, BoolArray]:
    """Crisp value of one output: (N,), NaN where nothing fired, and fired (N,).

    ``x`` (n_inputs, N) the inputs, ``s`` (R, N) the rule strengths, ``env`` the inputs and
    earlier outputs by name, ``work`` scratch for a Mamdani output (see :func:`aggregate`).
    """
    deg = consequent_degrees(out, s)
    alive = _any_positive(deg)
    if out.kind == "mamdani":
        if not alive.any():
            return np.full(deg.shape[1], np.nan), alive
        total = aggregate(out, deg, work=work)
        # every row at once (a row's result does not depend on the others); dead rows -> NaN
        value = INTEGRAL_DEFUZZIFIERS[out.defuzzifier](out.x, total)
    else:
        cols = out.term
        if out.aggregation is not None and not out.distinct_terms:  # else one term per row
            deg, cols = group_by_term(out, deg, out.aggregation)
        if out.constant_levels:  # (C, 1): broadcast along the rows
            z = out.z_const[cols][:, None]
        else:
            z = levels(out, x, cols, deg, env)
        value = weighted(out.defuzzifier, deg, z)
    return np.where(alive, value, np.nan), alive


def _sum_rows(m: FloatArray) -> FloatArray:
    """``m[0] + m[1] + ...`` of ``m`` (K, N), left to right (0 for K = 0)."""
    if m.shape[0] == 0:
        return np.zeros(m.shape[1])
    acc = m[0].copy()
    for row in m[1:]:
        acc += row
    return acc


def _any_positive(m: FloatArray) -> BoolArray:
    """Whether some row of ``m`` (K, N) is positive in each column (``m`` without NaN)."""
    if m.shape[0] == 0:
        return np.zeros(m.shape[1], dtype=bool)
    top: FloatArray = np.maximum.reduce(m, axis=0)  # exact in any order
    return top > 0.0


def weighted(kind: str, w: FloatArray, z: FloatArray) -> FloatArray:
    """The weighted defuzzifiers of :mod:`fuzzyrled.defuzzify` for a batch, (N,).

    ``weighted_average``: ``sum(w z) / sum(w)`` (NaN where every weight is 0);
    ``weighted_sum``: ``sum(w z)`` (NaN where ``sum(w) == 0``), with ``w`` (K, N) the degrees
    and ``z`` (K, N) or (K, 1) the levels. The formulas of
    :func:`~fuzzyrled.defuzzify.weighted_average` / :func:`~fuzzyrled.defuzzify.weighted_sum`
    on rows (one per consequent), summed left to right.

    Examples
    --------
    >>> w = np.array([[0.5, 0.0], [0.25, 0.0]])
    >>> weighted("weighted_average", w, np.array([[1.0], [4.0]]))
    array([ 2., nan])
    """
    if kind not in WEIGHTED_DEFUZZIFIERS:
        raise ValueError(f"not a weighted defuzzifier: {kind!r}")
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        num = _sum_rows(w * z)
        den = _sum_rows(w)
        if kind == "weighted_average":
            out: FloatArray = num / den
            return out
    return np.where(den != 0.0, num, np.nan)


def finish_output(
    out: CompiledOutput,
    value: FloatArray,
    fired: BoolArray,
    shape: tuple[int, ...],
    previous: Mapping[str, ArrayLike] | None,
    sequence: bool,
) -> FloatArray:
    """Apply the no-fire policy (where no rule fired) and the clip.

    ``value`` is NaN wherever ``fired`` is False (as :func:`defuzzify` returns it). A NaN where
    rules fired (a formula level that is not finite) is not a no-fire: it stays NaN, and a
    :class:`~fuzzyrled.errors.NonFiniteWarning` counts it, instead of the default hiding it.
    """
    var = out.variable
    if var.no_fire == "error" and not fired.all():
        row = int(np.flatnonzero(~fired)[0])
        raise NoRuleFiredError(f"no rule fired for output '{out.name}' at row {row}")
    broken = fired & ~np.isfinite(value)
    if broken.any():
        warnings.warn(
            f"output '{out.name}' is {float(value[np.argmax(broken)])!r} at {int(broken.sum())} "
            f"of {value.size} points where rules fired (kept, not replaced by the default)",
            NonFiniteWarning,
            stacklevel=3,
        )
    if var.no_fire != "nan":
        dead = np.isnan(value) & ~fired
        if dead.any():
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
    filled: FloatArray = np.where(dead & np.isnan(value), var.default, value)
    return filled
