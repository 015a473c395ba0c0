"""Compile a ruleset into plain arrays and evaluate it on batches.

:func:`compile` turns a validated :class:`~fuzzyrled.model.Ruleset` into a :class:`Controller`:
rule antecedents become index arrays over a table of propositions, consequents become arrays of
rule and term indices, Mamdani output terms are sampled once on their universe. Evaluation touches
only those arrays and is vectorised over the batch: the Python loops run over terms, rule groups
and output assignments, never over samples.

A zero-order Takagi–Sugeno rule base whose rules are all un-hedged product conjunctions of one
term of each of two inputs (the paper's 6 × 5 table) is evaluated in factorised form: with
membership vectors ``μ_r`` and ``μ_c`` of the two inputs, per-cell weight sums ``W`` and weighted
consequents ``F``, the weighted average is ``(μ_rᵀ F μ_c) / (μ_rᵀ W μ_c)``: no rule-strength
matrix at all. The general path computes the same numbers and is used for explanations.

Examples
--------
>>> import fuzzyrled
>>> ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
>>> out = ctl({"d": [-2.8, 0.2], "e": [-2.0, 0.0]})
>>> out["F"].shape
(2,)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from fuzzyrled._types import BoolArray, FloatArray, IntArray
from fuzzyrled.defuzzify import INTEGRAL_DEFUZZIFIERS, WEIGHTED_DEFUZZIFIERS, universe
from fuzzyrled.errors import InputError, NoRuleFiredError, suggest
from fuzzyrled.model import InputVariable, OutputVariable, Ruleset
from fuzzyrled.norms import HEDGES, SNORMS, TNORMS, reduce_snorm, reduce_tnorm
from fuzzyrled.rules import And, Expr, Not, Or, Proposition, simple_conjunction
from fuzzyrled.terms import Constant, Linear

CHUNK = 32_768
"""Rows evaluated at a time: bounds memory (N × rules temporaries) and stays in cache."""

# An antecedent program: ("p", k) | ("not", prog) | ("and", progs) | ("or", progs)
Program = tuple[Any, ...]


@dataclass(frozen=True, eq=False)
class _Output:
    """One output's compiled consequents."""

    name: str
    variable: OutputVariable
    rule: IntArray  # (A,) rule index of each assignment
    term: IntArray  # (A,) term index of each assignment
    weight: FloatArray  # (A,) per-assignment weight
    hedges: tuple[tuple[str, ...], ...]  # (A,) consequent hedges, applied to the degree
    z_const: FloatArray  # (T,) constant term values (NaN for linear terms)
    z_coef: FloatArray  # (T, n_in) linear coefficients (0 for constants)
    z_intercept: FloatArray  # (T,) linear intercepts, constants' values
    x: FloatArray  # (res,) Mamdani universe (empty for weighted outputs)
    term_mu: FloatArray  # (T, res) Mamdani term memberships on x
    bilinear: tuple[FloatArray, FloatArray] | None  # (W, F), shapes (T_rows, T_cols)


@dataclass(frozen=True)
class Evaluation:
    """Outputs of one evaluation, with the rules' firing strengths.

    Attributes
    ----------
    outputs : dict of str to ndarray
        Crisp output per name, shape of the broadcast inputs (at least 1-D).
    strengths : ndarray, shape (N, n_rules)
        Activation degree of each rule (antecedent value times rule weight), N = rows.
    fired : dict of str to ndarray of bool
        Per output, shape (N,): whether any rule assigning it fired.
    """

    outputs: dict[str, FloatArray]
    strengths: FloatArray
    fired: dict[str, BoolArray]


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
    _in_vars: tuple[InputVariable, ...] = field(repr=False)
    _props: tuple[tuple[int, int, tuple[str, ...]], ...] = field(repr=False)
    _groups: tuple[tuple[IntArray, IntArray], ...] = field(repr=False)
    _others: tuple[tuple[int, Program], ...] = field(repr=False)
    _weights: FloatArray = field(repr=False)
    _outs: tuple[_Output, ...] = field(repr=False)
    _bilinear_inputs: tuple[int, int] | None = field(repr=False)

    @property
    def n_rules(self) -> int:
        """Number of rules."""
        return len(self.rule_texts)

    @property
    def factorised(self) -> bool:
        """Whether calls use the factorised two-input fast path."""
        return self._bilinear_inputs is not None

    def __call__(
        self,
        inputs: Mapping[str, ArrayLike],
        *,
        previous: Mapping[str, ArrayLike] | None = None,
    ) -> dict[str, FloatArray]:
        """Evaluate the controller.

        Parameters
        ----------
        inputs : mapping of str to array_like
            One value or array per input name; arrays broadcast against each other.
        previous : mapping of str to array_like, optional
            Last outputs, used by outputs whose ``no_fire`` policy is ``hold``.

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
        x, shape = self._prepare(inputs)
        if self._bilinear_inputs is not None:
            raw, fired = self._bilinear(x)
        else:
            raw, fired = self._general(x)[1:]
        return self._finish(raw, fired, shape, previous)

    def evaluate(
        self,
        inputs: Mapping[str, ArrayLike],
        *,
        previous: Mapping[str, ArrayLike] | None = None,
    ) -> Evaluation:
        """Evaluate by the general path and keep the rules' firing strengths.

        Parameters and errors as :meth:`__call__`.
        """
        x, shape = self._prepare(inputs)
        strengths, raw, fired = self._general(x)
        return Evaluation(self._finish(raw, fired, shape, previous), strengths, fired)

    def firing_strengths(self, inputs: Mapping[str, ArrayLike]) -> FloatArray:
        """Activation degree of every rule, shape (N, n_rules), N = broadcast input size."""
        x, _ = self._prepare(inputs)
        return _chunked_strengths(self, x)

    # ---------------------------------------------------------------- input and output policy

    def _prepare(self, inputs: Mapping[str, ArrayLike]) -> tuple[FloatArray, tuple[int, ...]]:
        unknown = [name for name in inputs if name not in self.inputs]
        if unknown:
            raise InputError(
                f"unknown input '{unknown[0]}' (expected one of {', '.join(self.inputs)}"
                f"{suggest(str(unknown[0]), self.inputs)})"
            )
        missing = [name for name in self.inputs if name not in inputs]
        if missing:
            raise InputError(
                f"missing input(s) {', '.join(repr(m) for m in missing)} "
                f"(expected {', '.join(self.inputs)})"
            )
        arrays = []
        for name in self.inputs:
            try:
                arrays.append(np.asarray(inputs[name], dtype=float))
            except (TypeError, ValueError) as exc:
                raise InputError(f"input '{name}': expected numbers, got {inputs[name]!r}") from exc
        try:
            broadcast = np.broadcast_arrays(*arrays)
        except ValueError as exc:
            shapes = ", ".join(f"{n}: {a.shape}" for n, a in zip(self.inputs, arrays, strict=True))
            raise InputError(f"input shapes do not broadcast ({shapes})") from exc
        shape = broadcast[0].shape or (1,)
        x = np.empty((int(np.prod(shape)), len(self.inputs)))
        for i, (name, var, arr) in enumerate(
            zip(self.inputs, self._in_vars, broadcast, strict=True)
        ):
            col = arr.reshape(-1)
            bad = ~np.isfinite(col)
            if bad.any():
                row = int(np.flatnonzero(bad)[0])
                raise InputError(
                    f"input '{name}' row {row}: expected a finite number, got {col[row]}"
                )
            lo, hi = var.range
            if var.out_of_range == "clamp":
                x[:, i] = np.clip(col, lo, hi)
            else:
                if var.out_of_range == "error":
                    out = (col < lo) | (col > hi)
                    if out.any():
                        row = int(np.flatnonzero(out)[0])
                        raise InputError(
                            f"input '{name}' row {row}: {col[row]:g} is outside its range "
                            f"[{lo:g}, {hi:g}]"
                        )
                x[:, i] = col
        return x, shape

    def _finish(
        self,
        raw: dict[str, FloatArray],
        fired: dict[str, BoolArray],
        shape: tuple[int, ...],
        previous: Mapping[str, ArrayLike] | None,
    ) -> dict[str, FloatArray]:
        result = {}
        for out in self._outs:
            var = out.variable
            name = out.name
            value = raw[name]
            dead = ~fired[name]
            if dead.any():
                value = _no_fire(name, var, value, dead, shape, previous)
            if var.clip:
                value = np.clip(value, *var.range)
            result[name] = value.reshape(shape)
        return result

    # ---------------------------------------------------------------- evaluation paths

    def _general(
        self, x: FloatArray
    ) -> tuple[FloatArray, dict[str, FloatArray], dict[str, BoolArray]]:
        strengths = _chunked_strengths(self, x)
        raw: dict[str, FloatArray] = {}
        fired: dict[str, BoolArray] = {}
        for out in self._outs:
            name = out.name
            value = np.empty(len(x))
            alive = np.empty(len(x), dtype=bool)
            for start in range(0, len(x), CHUNK):
                rows = slice(start, start + CHUNK)
                value[rows], alive[rows] = _defuzzify(self, out, x[rows], strengths[rows])
            raw[name], fired[name] = value, alive
        return strengths, raw, fired

    def _bilinear(self, x: FloatArray) -> tuple[dict[str, FloatArray], dict[str, BoolArray]]:
        assert self._bilinear_inputs is not None  # guarded by the caller
        r, c = self._bilinear_inputs
        mu_r = _memberships(self._in_vars[r], x[:, r])
        mu_c = _memberships(self._in_vars[c], x[:, c])
        raw: dict[str, FloatArray] = {}
        fired: dict[str, BoolArray] = {}
        weighted_sum = self.ruleset.defuzzifier.type == "weighted_sum"
        for out in self._outs:
            assert out.bilinear is not None
            w, f = out.bilinear
            num = _bilinear_form(mu_r, f, mu_c)
            den = _bilinear_form(mu_r, w, mu_c)
            alive = den > 0.0
            name = out.name
            if weighted_sum:
                raw[name] = np.where(alive, num, np.nan)
            else:
                with np.errstate(invalid="ignore", divide="ignore"):
                    raw[name] = np.where(alive, num / den, np.nan)
            fired[name] = alive
        return raw, fired


def _bilinear_form(left: FloatArray, table: FloatArray, right: FloatArray) -> FloatArray:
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


def _no_fire(
    name: str,
    var: OutputVariable,
    value: FloatArray,
    dead: BoolArray,
    shape: tuple[int, ...],
    previous: Mapping[str, ArrayLike] | None,
) -> FloatArray:
    policy = var.no_fire
    if policy == "error":
        row = int(np.flatnonzero(dead)[0])
        raise NoRuleFiredError(f"no rule fired for output '{name}' at row {row}")
    value = value.copy()
    if policy == "nan":
        value[dead] = np.nan
        return value
    fill = np.full(value.shape, var.default)
    if policy == "hold" and previous is not None and name in previous:
        held = np.broadcast_to(np.asarray(previous[name], dtype=float), shape).reshape(-1)
        fill = np.where(np.isfinite(held), held, var.default)
    value[dead] = fill[dead]
    return value


# -------------------------------------------------------------------- strengths


def _memberships(var: InputVariable | OutputVariable, column: FloatArray) -> FloatArray:
    """Membership of every term of ``var``: shape (N, n_terms)."""
    return np.stack([term.membership(column) for term in var.terms.values()], axis=-1)


def _chunked_strengths(ctl: Controller, x: FloatArray) -> FloatArray:
    out = np.empty((len(x), ctl.n_rules))
    for start in range(0, len(x), CHUNK):
        rows = slice(start, start + CHUNK)
        out[rows] = _strengths(ctl, x[rows])
    return out


def _strengths(ctl: Controller, x: FloatArray) -> FloatArray:
    ops = ctl.ruleset.operators
    mus = [_memberships(var, x[:, i]) for i, var in enumerate(ctl._in_vars)]
    props = np.empty((len(x), len(ctl._props)))
    for k, (i, t, hedges) in enumerate(ctl._props):
        col = mus[i][:, t] if t >= 0 else np.ones(len(x))
        for hedge in reversed(hedges):
            col = HEDGES[hedge](col)
        props[:, k] = col
    strengths = np.empty((len(x), ctl.n_rules))
    for rules, index in ctl._groups:
        strengths[:, rules] = reduce_tnorm(ops.and_, props[:, index], axis=-1)
    for rule, program in ctl._others:
        strengths[:, rule] = _run(program, props, ops.and_, ops.or_)
    strengths *= ctl._weights
    return strengths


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


# -------------------------------------------------------------------- defuzzification


def _degrees(out: _Output, strengths: FloatArray) -> FloatArray:
    """Activation degree of each assignment: (N, A)."""
    deg = strengths[:, out.rule] * out.weight
    for a, hedges in enumerate(out.hedges):
        for hedge in reversed(hedges):
            deg[:, a] = HEDGES[hedge](deg[:, a])
    return deg


def _defuzzify(
    ctl: Controller, out: _Output, x: FloatArray, strengths: FloatArray
) -> tuple[FloatArray, BoolArray]:
    deg = _degrees(out, strengths)
    alive: BoolArray = np.asarray((deg > 0.0).any(axis=1))
    defuzzifier = ctl.ruleset.defuzzifier
    if defuzzifier.is_weighted:
        z = out.z_intercept[out.term] + x @ out.z_coef[out.term].T  # (N, A)
        aggregation = ctl.ruleset.operators.aggregation
        if aggregation is not None:
            deg, z = _group_by_term(out, deg, z, aggregation)
        value = WEIGHTED_DEFUZZIFIERS[defuzzifier.type](deg, z)
    else:
        value = _mamdani(ctl, out, deg, alive)
    return np.where(alive, value, np.nan), alive


def _group_by_term(
    out: _Output, deg: FloatArray, z: FloatArray, aggregation: str
) -> tuple[FloatArray, FloatArray]:
    """Fuzzylite's Sugeno aggregation: one degree per distinct consequent term."""
    terms = np.unique(out.term)
    w = np.stack(
        [reduce_snorm(aggregation, deg[:, out.term == t], axis=-1) for t in terms], axis=-1
    )
    first = np.array([int(np.flatnonzero(out.term == t)[0]) for t in terms], dtype=np.intp)
    return w, z[:, first]


def _mamdani(ctl: Controller, out: _Output, deg: FloatArray, alive: BoolArray) -> FloatArray:
    ops = ctl.ruleset.operators
    implication = TNORMS[ops.implication]
    aggregation = ops.aggregation or "max"
    aggregate = np.zeros((len(deg), out.x.size))
    for a, t in enumerate(out.term):
        implied = implication(deg[:, a : a + 1], out.term_mu[t][None, :])
        if aggregation == "max":
            np.maximum(aggregate, implied, out=aggregate)
        else:
            aggregate = SNORMS[aggregation](aggregate, implied)
    value = np.full(len(deg), np.nan)
    if alive.any():
        method = INTEGRAL_DEFUZZIFIERS[ctl.ruleset.defuzzifier.type]
        value[alive] = method(out.x, aggregate[alive])
    return value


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
    in_vars = tuple(ruleset.inputs.values())
    rules = [s.rule for s in ruleset.parsed_rules]
    props: dict[tuple[int, int, tuple[str, ...]], int] = {}

    def prop(p: Proposition) -> int:
        i = inputs.index(p.variable)
        t = -1 if "any" in p.hedges else in_vars[i].term_names.index(p.term)
        hedges = tuple(h for h in p.hedges if h != "any")
        return props.setdefault((i, t, hedges), len(props))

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
    for r, rule in enumerate(rules):
        prog = program(rule.antecedent)
        leaves = [prog] if prog[0] == "p" else list(prog[1]) if prog[0] == "and" else []
        if leaves and all(leaf[0] == "p" for leaf in leaves):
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
    weights = np.array([rule.weight for rule in rules], dtype=float)
    pair = _bilinear_pair(ruleset, rules)
    outs = tuple(_compile_output(ruleset, name, rules, inputs, pair) for name in ruleset.outputs)
    return Controller(
        ruleset=ruleset,
        inputs=inputs,
        outputs=tuple(ruleset.outputs),
        rule_texts=tuple(rule.text for rule in rules),
        _in_vars=in_vars,
        _props=tuple(props),
        _groups=groups,
        _others=tuple(others),
        _weights=weights,
        _outs=outs,
        _bilinear_inputs=pair,
    )


def _bilinear_pair(ruleset: Ruleset, rules: Sequence[Any]) -> tuple[int, int] | None:
    """The two inputs of the factorised path, or None when it does not apply."""
    if (
        len(ruleset.inputs) != 2
        or not rules
        or ruleset.operators.and_ != "product"
        or not ruleset.defuzzifier.is_weighted
        or ruleset.operators.aggregation is not None
    ):
        return None
    names = tuple(ruleset.inputs)
    for rule in rules:
        terms = simple_conjunction(rule)
        if terms is None or set(terms) != set(names):
            return None
        for a in rule.consequents:
            term = ruleset.outputs[a.variable].terms[a.term]
            if a.hedges or not isinstance(term, Constant):
                return None
    return (0, 1)


def _compile_output(
    ruleset: Ruleset,
    name: str,
    rules: Sequence[Any],
    inputs: tuple[str, ...],
    pair: tuple[int, int] | None,
) -> _Output:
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
    for t, term in enumerate(var.terms.values()):
        if isinstance(term, Constant):
            z_const[t] = z_intercept[t] = term.value
        elif isinstance(term, Linear):
            z_intercept[t] = term.constant
            for input_name, coef in term.coefficients.items():
                z_coef[t, inputs.index(input_name)] = coef
    if ruleset.defuzzifier.is_weighted:
        x = np.empty(0)
        term_mu = np.empty((n_terms, 0))
    else:
        x = universe(var.range[0], var.range[1], ruleset.defuzzifier.resolution)
        term_mu = np.stack([term.membership(x) for term in var.terms.values()])
    rule_a = np.array(rule_idx, dtype=np.intp)
    term_a = np.array(term_idx, dtype=np.intp)
    weight_a = np.array(weights, dtype=float)
    bilinear = None
    if pair is not None:
        bilinear = _bilinear_tables(ruleset, rules, rule_a, term_a, weight_a, z_const)
    return _Output(
        name=name,
        variable=var,
        rule=rule_a,
        term=term_a,
        weight=weight_a,
        hedges=tuple(hedges),
        z_const=z_const,
        z_coef=z_coef,
        z_intercept=z_intercept,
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
