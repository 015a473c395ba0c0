"""Compile a ruleset into the plain arrays its evaluation reads.

:func:`compile_rules` turns a validated :class:`~fuzzyrled.model.Ruleset` into a
:class:`CompiledRules`, what the reference path (:mod:`fuzzyrled.inference`) reads: rule
antecedents become index arrays over a table of propositions, consequents become arrays of rule
and term indices (:class:`CompiledOutput`), Mamdani output terms are sampled once on their
universe. What can be decided once (which terms are read, which assignments are hedged, the term
groups of an aggregated weighted output, whether weights are all 1) is decided here.

:func:`table_ineligibility` decides, once, whether a ruleset qualifies for the table path
(:mod:`fuzzyrled.table`) and :func:`output_tables` builds its tables.
:func:`fuzzyrled.engine.compile` puts the pieces into a :class:`~fuzzyrled.engine.Controller`.

Examples
--------
>>> import fuzzyrled
>>> rules = compile_rules(fuzzyrled.load_builtin("tipper"))
>>> len(rules.weights), [out.kind for out in rules.outs]
(3, ['mamdani'])
>>> table_ineligibility(fuzzyrled.load_builtin("tipper"))
"operators.and is 'min' (the table needs 'product')"
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final, Literal, NamedTuple

import numpy as np

from fuzzyrled.defuzzify import universe
from fuzzyrled.errors import NonFiniteWarning
from fuzzyrled.model import Activation, InputVariable, OutputVariable, Ruleset, Variable
from fuzzyrled.piecewise import MAX_CELLS, PiecewiseLinearTable
from fuzzyrled.rules import And, Expr, Not, Or, Proposition, Rule, simple_conjunction
from fuzzyrled.terms import Constant, Function, Linear, MembershipTerm
from fuzzyrled.types import FloatArray, IntArray

if TYPE_CHECKING:
    from fuzzyrled.table import Table

__all__ = [
    "CompiledOutput",
    "CompiledRules",
    "InputPlan",
    "OutputKind",
    "Program",
    "compile_rules",
    "output_tables",
    "table_ineligibility",
]

# An antecedent program: ("p", k) | ("not", prog) | ("and", progs) | ("or", progs)
Program = tuple[Any, ...]
OutputKind = Literal["sugeno", "tsukamoto", "mamdani"]
PropKey = tuple[int, int, int, tuple[str, ...]]  # (source 0 input / 1 output, var, term, hedges)
MAX_TABLE_CELLS: Final[int] = 1_000_000
"""Most cells (row terms x column terms) of an output table: 8 MB per array. A larger ruleset
takes the reference path, whose memory grows with its rules, not with the product of its terms."""


@dataclass(frozen=True, eq=False)
class CompiledOutput:
    """One output's compiled consequents and defuzzification settings.

    ``A`` assignments (rule consequents on this output), ``T`` output terms, ``R`` samples of a
    Mamdani universe. The fields after ``term_mu`` are derived from the others when compiling.
    """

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
    x: FloatArray  # (R,) Mamdani universe (empty for weighted outputs)
    term_mu: FloatArray  # (T, R) Mamdani term memberships on x
    unit_weight: bool  # every assignment weight is 1
    hedged: tuple[int, ...]  # assignments with hedges
    group_terms: IntArray  # (G,) distinct assignment terms, sorted
    group_cols: tuple[IntArray, ...]  # assignments of each of those terms
    distinct_terms: bool  # no two assignments share a term: nothing to group
    linear_inputs: tuple[int, ...]  # inputs some linear term reads
    constant_levels: bool  # Sugeno output whose terms are all constants
    unit_mu: bool  # Mamdani term memberships all in [0, 1] (not NaN)

    @property
    def read_aggregation(self) -> str:
        """The s-norm an antecedent reading this output aggregates degrees with."""
        if self.aggregation is not None:
            return self.aggregation
        return "max" if self.kind == "mamdani" else "unbounded_sum"


@dataclass(frozen=True, eq=False)
class InputPlan:
    """How the strength kernel evaluates the propositions on one input variable.

    ``props`` lists ``(proposition, term, hedges)`` (term ``-1``: the ``any`` hedge). ``table``
    is the variable's :class:`~fuzzyrled.piecewise.PiecewiseLinearTable` when every term of it is
    piecewise linear and at least two are read: one cell look-up then gives all memberships
    (equal to the terms' formulas to a few ulps); otherwise each term read is evaluated once.
    """

    terms: tuple[MembershipTerm | Any, ...]
    props: tuple[tuple[int, int, tuple[str, ...]], ...]
    table: PiecewiseLinearTable | None
    name: str  # the input's name, for messages
    term_names: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class CompiledRules:
    """What the reference path needs, extracted from a ruleset (see :func:`compile_rules`)."""

    in_vars: tuple[InputVariable, ...]
    props: tuple[PropKey, ...]
    groups: tuple[tuple[IntArray, IntArray], ...]  # flat conjunctions: (rules, props (R, K))
    others: tuple[tuple[int, Program], ...]
    chained: tuple[tuple[int, Program, tuple[int, ...]], ...]  # rules reading outputs
    weights: FloatArray
    and_: str
    or_: str
    activation: Activation
    outs: tuple[CompiledOutput, ...]
    plans: tuple[InputPlan, ...]
    unit_weights: bool  # every rule weight is 1
    single_group: bool  # one flat group holds every rule, in order


def compile_rules(ruleset: Ruleset) -> CompiledRules:
    """The arrays of the reference path for ``ruleset``.

    Parameters
    ----------
    ruleset : Ruleset
        A validated ruleset.

    Returns
    -------
    CompiledRules
    """
    rules = [s.rule for s in ruleset.parsed_rules]
    props: dict[PropKey, int] = {}
    lookup = _Lookup.of(ruleset)
    programs = [_program(lookup, rule.antecedent, props) for rule in rules]
    keys = tuple(props)
    flat, others, chained = _sort_programs(programs, keys)
    groups = tuple(
        (
            np.array([r for r, _ in members], dtype=np.intp),
            np.array([i for _, i in members], dtype=np.intp),
        )
        for members in flat.values()
    )
    in_vars = tuple(ruleset.inputs.values())
    weights = np.array([rule.weight for rule in rules], dtype=float)
    ops = ruleset.operators
    return CompiledRules(
        in_vars=in_vars,
        props=keys,
        groups=groups,
        others=tuple(others),
        chained=tuple(chained),
        weights=weights,
        and_=ops.and_,
        or_=ops.or_,
        activation=ops.activation,
        outs=tuple(
            _compile_output(ruleset, name, rules, tuple(ruleset.inputs)) for name in ruleset.outputs
        ),
        plans=_plans(ruleset, keys),
        unit_weights=bool(np.all(weights == 1.0)),
        single_group=len(groups) == 1
        and not others
        and not chained
        and np.array_equal(groups[0][0], np.arange(len(rules))),
    )


class _Lookup(NamedTuple):
    """Positions by name, so that compiling is linear in rules + terms (no list searches)."""

    variables: dict[str, tuple[int, int]]  # variable -> (0 input / 1 output, its position)
    terms: dict[str, dict[str, int]]  # variable -> term -> its position

    @classmethod
    def of(cls, ruleset: Ruleset) -> _Lookup:
        variables: dict[str, tuple[int, int]] = {}
        terms: dict[str, dict[str, int]] = {}
        groups: tuple[Mapping[str, Variable], ...] = (ruleset.inputs, ruleset.outputs)
        for source, group in enumerate(groups):
            for position, (name, var) in enumerate(group.items()):
                variables.setdefault(name, (source, position))
                terms.setdefault(name, {t: i for i, t in enumerate(var.terms)})
        return cls(variables, terms)


def _program(lookup: _Lookup, e: Expr, props: dict[PropKey, int]) -> Program:
    """The program of an antecedent; new propositions are numbered into ``props``."""
    if isinstance(e, Proposition):
        source, position = lookup.variables[e.variable]
        t = -1 if "any" in e.hedges else lookup.terms[e.variable][e.term]
        key = (source, position, t, tuple(h for h in e.hedges if h != "any"))
        return ("p", props.setdefault(key, len(props)))
    if isinstance(e, Not):
        return ("not", _program(lookup, e.operand, props))
    assert isinstance(e, (And, Or))
    kind = "and" if isinstance(e, And) else "or"
    return (kind, tuple(_program(lookup, o, props) for o in e.operands))


def _sort_programs(
    programs: list[Program], keys: tuple[PropKey, ...]
) -> tuple[
    dict[int, list[tuple[int, list[int]]]],
    list[tuple[int, Program]],
    list[tuple[int, Program, tuple[int, ...]]],
]:
    """Rules by shape: flat conjunctions grouped by length, other programs, chained rules."""
    flat: dict[int, list[tuple[int, list[int]]]] = {}
    others: list[tuple[int, Program]] = []
    chained: list[tuple[int, Program, tuple[int, ...]]] = []
    for r, prog in enumerate(programs):
        reads = tuple(sorted({k for k in _leaves(prog) if keys[k][0] == 1}))
        leaves = [prog] if prog[0] == "p" else list(prog[1]) if prog[0] == "and" else []
        if reads:
            chained.append((r, prog, reads))
        elif leaves and all(leaf[0] == "p" for leaf in leaves):
            flat.setdefault(len(leaves), []).append((r, [leaf[1] for leaf in leaves]))
        else:
            others.append((r, prog))
    return flat, others, chained


def _leaves(prog: Program) -> list[int]:
    if prog[0] == "p":
        return [int(prog[1])]
    if prog[0] == "not":
        return _leaves(prog[1])
    return [k for p in prog[1] for k in _leaves(p)]


def _plans(ruleset: Ruleset, keys: tuple[PropKey, ...]) -> tuple[InputPlan, ...]:
    in_vars = tuple(ruleset.inputs.values())
    by_input: list[list[tuple[int, int, tuple[str, ...]]]] = [[] for _ in in_vars]
    for k, (source, i, t, hedges) in enumerate(keys):
        if source == 0:
            by_input[i].append((k, t, hedges))
    plans = []
    for (name, var), props in zip(ruleset.inputs.items(), by_input, strict=True):
        terms = tuple(var.terms.values())
        read = {t for _, t, _ in props if t >= 0}
        table = PiecewiseLinearTable.from_terms(terms) if len(read) >= 2 else None
        plans.append(
            InputPlan(
                terms=terms, props=tuple(props), table=table, name=name, term_names=var.term_names
            )
        )
    return tuple(plans)


def _kind(ruleset: Ruleset, name: str) -> OutputKind:
    var = ruleset.outputs[name]
    if not ruleset.output_defuzzifier(name).is_weighted:
        return "mamdani"
    levels_ = all(isinstance(t, (Constant, Linear, Function)) for t in var.terms.values())
    return "sugeno" if levels_ else "tsukamoto"


def _assignments(
    rules: Sequence[Rule], name: str, term_names: Sequence[str]
) -> tuple[IntArray, IntArray, FloatArray, tuple[tuple[str, ...], ...]]:
    """Rule index, term index, weight and hedges of every consequent on output ``name``."""
    index = {t: i for i, t in enumerate(term_names)}
    found = [
        (r, index[a.term], a.weight, tuple(a.hedges))
        for r, rule in enumerate(rules)
        for a in rule.consequents
        if a.variable == name
    ]
    return (
        np.array([f[0] for f in found], dtype=np.intp),
        np.array([f[1] for f in found], dtype=np.intp),
        np.array([f[2] for f in found], dtype=float),
        tuple(f[3] for f in found),
    )


def _levels(
    var: OutputVariable, inputs: tuple[str, ...]
) -> tuple[FloatArray, FloatArray, FloatArray, list[tuple[int, Function]]]:
    """Per output term its constant (NaN if none), linear coefficients and intercept.

    Also the formula terms, by term index.
    """
    n_terms = len(var.terms)
    positions = {name: i for i, name in enumerate(inputs)}
    z_const = np.full(n_terms, np.nan)
    z_coef = np.zeros((n_terms, len(inputs)))
    z_intercept = np.zeros(n_terms)
    functions: list[tuple[int, Function]] = []
    for t, term in enumerate(var.terms.values()):
        if isinstance(term, Constant):
            z_const[t] = z_intercept[t] = term.value
        elif isinstance(term, Linear):
            z_intercept[t] = term.constant
            for input_name, coef in term.coefficients.items():
                z_coef[t, positions[input_name]] = coef
        elif isinstance(term, Function):
            functions.append((t, term))
    return z_const, z_coef, z_intercept, functions


def _compile_output(
    ruleset: Ruleset, name: str, rules: Sequence[Rule], inputs: tuple[str, ...]
) -> CompiledOutput:
    var = ruleset.outputs[name]
    rule_a, term_a, weight_a, hedges = _assignments(rules, name, var.term_names)
    z_const, z_coef, z_intercept, functions = _levels(var, inputs)
    n_terms = len(var.terms)
    kind = _kind(ruleset, name)
    x, term_mu = np.empty(0), np.empty((n_terms, 0))
    if kind == "mamdani":
        resolution = ruleset.output_defuzzifier(name).resolution
        x = universe(var.range[0], var.range[1], resolution)
        term_mu = np.stack([term.membership(x) for term in var.terms.values()])
        _check_output_memberships(name, var, x, term_mu)
        functions = []
    group_terms = np.unique(term_a)
    return CompiledOutput(
        name=name,
        variable=var,
        kind=kind,
        defuzzifier=ruleset.output_defuzzifier(name).type,
        aggregation=ruleset.output_aggregation(name),
        implication=ruleset.operators.implication,
        rule=rule_a,
        term=term_a,
        weight=weight_a,
        hedges=hedges,
        z_const=z_const,
        z_coef=z_coef,
        z_intercept=z_intercept,
        functions=tuple(functions),
        terms=tuple(t for t in var.terms.values() if isinstance(t, MembershipTerm))
        if kind == "tsukamoto"
        else (),
        x=x,
        term_mu=term_mu,
        unit_weight=bool(np.all(weight_a == 1.0)),
        hedged=tuple(a for a, h in enumerate(hedges) if h),
        group_terms=group_terms,
        group_cols=tuple(np.flatnonzero(term_a == t) for t in group_terms),
        distinct_terms=len(group_terms) == len(term_a),
        linear_inputs=tuple(int(i) for i in np.flatnonzero(np.any(z_coef != 0, 0))),
        constant_levels=kind == "sugeno"
        and not functions
        and bool(np.all(np.isfinite(z_const[term_a]))),
        unit_mu=bool(np.all((term_mu >= 0.0) & (term_mu <= 1.0))),
    )


# -------------------------------------------------------------------- the table path


def _check_output_memberships(
    name: str, var: OutputVariable, x: FloatArray, term_mu: FloatArray
) -> None:
    """Warn of output terms whose memberships over the universe leave [0, 1] or are not finite.

    Only formula terms can: the other families are in [0, 1] by construction. The values are
    kept (fuzzylite does not clip a ``Function`` either); the warning names the term's path.
    """
    with np.errstate(invalid="ignore"):
        bad = ~((term_mu >= 0.0) & (term_mu <= 1.0))
    for t, term_name in enumerate(var.terms):
        if bad[t].any():
            k = int(np.argmax(bad[t]))
            formula = getattr(var.terms[term_name], "formula", None)
            what = f"formula '{formula}'" if formula else "the term"
            warnings.warn(
                f"outputs.{name}.terms.{term_name}: {what} gives {float(term_mu[t, k])!r} at "
                f"{name} = {float(x[k])!r} ({int(bad[t].sum())} of {x.size} points of the "
                "universe; a membership should be a finite number in [0, 1])",
                NonFiniteWarning,
                stacklevel=4,
            )


def table_ineligibility(ruleset: Ruleset) -> str | None:
    """Why ``ruleset`` does not qualify for the table path, or None when it does.

    See :mod:`fuzzyrled.table` for what qualifies.

    Parameters
    ----------
    ruleset : Ruleset
        A validated ruleset.

    Returns
    -------
    str or None
        The first reason found, as a phrase (``"expected 2 inputs, got 3"``).

    Examples
    --------
    >>> import fuzzyrled
    >>> table_ineligibility(fuzzyrled.load_builtin("rled_avoidance")) is None
    True
    """
    ops = ruleset.operators
    if len(ruleset.inputs) != 2:
        return f"expected 2 inputs, got {len(ruleset.inputs)}"

    if ops.and_ != "product":
        return f"operators.and is {ops.and_!r} (the table needs 'product')"
    if ops.activation.type != "general":
        return f"the activation is {ops.activation.type!r} (the table needs 'general')"
    for name, var in ruleset.inputs.items():
        curved = [k for k, t in var.terms.items() if t.piecewise_linear() is None]
        if curved or not var.terms:
            return f"input {name!r} has terms that are not piecewise linear ({', '.join(curved)})"
        points = sum(len(pl[0]) for t in var.terms.values() if (pl := t.piecewise_linear()))
        if (1 + points) * len(var.terms) > MAX_CELLS:
            return f"input {name!r} has too many terms for a table ({len(var.terms):,})"
    cells = math.prod(len(var.terms) for var in ruleset.inputs.values())
    if cells > MAX_TABLE_CELLS:
        return f"its table would have {cells:,} cells (more than {MAX_TABLE_CELLS:,})"
    for name, out_var in ruleset.outputs.items():
        defuzzifier = ruleset.output_defuzzifier(name).type
        if defuzzifier not in ("weighted_average", "weighted_sum"):
            return f"output {name!r} is defuzzified by {defuzzifier} (the table needs weighted_*)"
        if ruleset.output_aggregation(name):
            return f"output {name!r} aggregates its consequents (the table needs none)"
        if not all(isinstance(t, Constant) for t in out_var.terms.values()):
            return f"output {name!r} has terms that are not constants"
    return _rules_ineligibility(ruleset)


def _rules_ineligibility(ruleset: Ruleset) -> str | None:
    names = set(ruleset.inputs)
    rules = [s.rule for s in ruleset.parsed_rules]
    if not rules:
        return "it has no rules"
    for number, rule in enumerate(rules, start=1):
        terms = simple_conjunction(rule)
        if terms is None or set(terms) != names:
            return f"rule {number} is not a conjunction of one term of each input"
        if any(a.hedges for a in rule.consequents):
            return f"rule {number} has a hedged consequent"
    return None


def _rule_tables(ruleset: Ruleset, output: str) -> tuple[FloatArray, FloatArray]:
    """``W`` and ``F`` of one output, shapes (T_row, T_col): rule weights and weighted levels."""
    row_name, col_name = tuple(ruleset.inputs)
    row_terms = ruleset.inputs[row_name].term_names
    col_terms = ruleset.inputs[col_name].term_names
    var = ruleset.outputs[output]
    row_index = {t: i for i, t in enumerate(row_terms)}
    col_index = {t: i for i, t in enumerate(col_terms)}
    w = np.zeros((len(row_terms), len(col_terms)))
    f = np.zeros_like(w)
    for sourced in ruleset.parsed_rules:
        terms = simple_conjunction(sourced.rule)
        assert terms is not None  # checked by table_ineligibility
        i, j = row_index[terms[row_name]], col_index[terms[col_name]]
        for a in sourced.rule.consequents:
            if a.variable == output:
                term = var.terms[a.term]
                assert isinstance(term, Constant)  # checked by table_ineligibility
                weight = sourced.rule.weight * a.weight
                w[i, j] += weight
                f[i, j] += weight * term.value
    return w, f


def _clamp_range(var: InputVariable) -> tuple[float, float]:
    if var.out_of_range == "clamp":
        return float(var.range[0]), float(var.range[1])
    return -math.inf, math.inf


def output_tables(ruleset: Ruleset) -> tuple[Table, ...]:
    """One :class:`~fuzzyrled.table.Table` per output of a qualifying ruleset, in order.

    The rows are the ruleset's first input, the columns its second.

    Parameters
    ----------
    ruleset : Ruleset
        A ruleset for which :func:`table_ineligibility` is None.

    Returns
    -------
    tuple of Table
    """
    from fuzzyrled import table

    row_var, col_var = ruleset.inputs.values()
    rows = PiecewiseLinearTable.from_terms(list(row_var.terms.values()))
    cols = PiecewiseLinearTable.from_terms(list(col_var.terms.values()))
    assert rows is not None and cols is not None  # checked by table_ineligibility
    out = []
    for name, out_var in ruleset.outputs.items():
        w, f = _rule_tables(ruleset, name)
        out.append(
            table.build(
                rows,
                cols,
                weights=w,
                levels=f,
                average=ruleset.output_defuzzifier(name).type == "weighted_average",
                row_clamp=_clamp_range(row_var),
                col_clamp=_clamp_range(col_var),
                fill=float(out_var.default) if out_var.no_fire in ("default", "hold") else math.nan,
                no_fire_hold=out_var.no_fire == "hold",
                no_fire_error=out_var.no_fire == "error",
                clip=(float(out_var.range[0]), float(out_var.range[1]))
                if out_var.clip
                else (-math.inf, math.inf),
            )
        )
    return tuple(out)
