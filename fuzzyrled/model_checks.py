"""Semantic checks of a ruleset: every naming and consistency problem, each with its path.

:func:`semantic_issues` runs after pydantic has validated the fields of a
:class:`~fuzzyrled.model.Ruleset` (each term family checks its own numbers) and finds what only
the whole ruleset can tell: unknown names, rule-table shape, terms that do not suit their output's
defuzzifier, ranges, formulas that read unknown variables, outputs read before any rule assigns
them. :func:`check_names` does the same for one parsed rule sentence.

The checks read the ruleset's parts through the small protocols below, so this module imports
nothing from :mod:`fuzzyrled.model` (the model imports it). Every name look-up is a dict or set
look-up: checking is linear in the number of rules and terms.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator, Mapping, Sequence
from typing import Any, NamedTuple, Protocol

from fuzzyrled.defuzzify import WEIGHTED_DEFUZZIFIERS
from fuzzyrled.errors import Issue, Path, RuleSyntaxError, TextOffset, expected_one_of, suggest
from fuzzyrled.rule_parser import parse_rule
from fuzzyrled.rules import RESERVED, Assignment, Proposition, Rule, is_identifier, propositions
from fuzzyrled.terms import Constant, Function, Linear

__all__ = ["NO_RULE", "RulesetParts", "check_names", "semantic_issues"]

NO_RULE = ("~", "-", "")
"""Cell values of a rule table that mean "no rule here" (besides YAML null)."""


class VariableLike(Protocol):
    """What the checks read of an input or output variable (:class:`~fuzzyrled.model.Variable`)."""

    @property
    def range(self) -> tuple[float, float]:
        """``(low, high)`` of the universe."""

    @property
    def terms(self) -> Mapping[str, Any]:
        """Term name -> term, in order."""


class TableLike(Protocol):
    """What the checks read of a rule table (:class:`~fuzzyrled.model.RuleTable`)."""

    @property
    def rows(self) -> str:
        """Input whose terms index the rows."""

    @property
    def columns(self) -> str:
        """Input whose terms index the columns."""

    @property
    def output(self) -> str:
        """Output the cells assign."""

    @property
    def column_terms(self) -> tuple[str, ...] | None:
        """Order of the columns, when not the column input's term order."""

    @property
    def cells(self) -> Mapping[str, Sequence[str | None]]:
        """Row term -> one output term (or a no-rule mark) per column."""


class RulesetParts(NamedTuple):
    """What the checks read of a ruleset; :class:`~fuzzyrled.model.Ruleset` fills it in.

    Attributes
    ----------
    inputs, outputs : mapping of str to variable
        Variable name -> variable, in order.
    defuzzifiers : mapping of str to str
        Output name -> the name of its defuzzifier (its own, else the ruleset's).
    table : TableLike or None
        The rule table, if any.
    sentences : sequence of str
        The rule sentences.
    """

    inputs: Mapping[str, VariableLike]
    outputs: Mapping[str, VariableLike]
    defuzzifiers: Mapping[str, str]
    table: TableLike | None
    sentences: Sequence[str]


def semantic_issues(rs: RulesetParts) -> Iterator[Issue]:
    """Every naming and consistency problem of a structurally valid ruleset.

    Parameters
    ----------
    rs : RulesetParts
        The parts of a ruleset whose fields already passed pydantic validation.

    Yields
    ------
    Issue
        With ``path`` set; rule-sentence problems carry a :class:`~fuzzyrled.errors.TextOffset`
        as ``value``.
    """
    yield from _name_issues(rs)
    yield from _range_issues(rs)
    yield from _term_issues(rs)
    yield from _table_issues(rs)
    yield from _sentence_issues(rs)


def _weighted(rs: RulesetParts, output: str) -> bool:
    return rs.defuzzifiers[output] in WEIGHTED_DEFUZZIFIERS


def _name_problem(name: str) -> str | None:
    """Why ``name`` cannot name a variable or a term, or None."""
    if is_identifier(name):
        return None
    if name.lower() in RESERVED:
        return f"{name!r} is a keyword of the rule language and cannot be a name"
    return (
        "expected a name of letters, digits, '_' or '.', not starting with a digit, "
        f"got {name!r}"
    )


def _name_issues(rs: RulesetParts) -> Iterator[Issue]:
    for group in ("inputs", "outputs"):
        variables: Mapping[str, VariableLike] = getattr(rs, group)
        for name, var in variables.items():
            problem = _name_problem(name)
            if problem:
                yield Issue(problem, (group, name), value=name)
            for term in var.terms:
                problem = _name_problem(term)
                if problem:
                    yield Issue(problem, (group, name, "terms", term), value=term)
    for name in set(rs.inputs) & set(rs.outputs):
        yield Issue(f"'{name}' is both an input and an output", ("outputs", name), value=name)


def _range_issues(rs: RulesetParts) -> Iterator[Issue]:
    for group in ("inputs", "outputs"):
        variables: Mapping[str, VariableLike] = getattr(rs, group)
        for name, var in variables.items():
            lo, hi = var.range
            if lo < hi or (group == "outputs" and _weighted(rs, name)):
                continue
            yield Issue(f"expected low < high, got [{lo}, {hi}]", (group, name, "range"))


def _term_issues(rs: RulesetParts) -> Iterator[Issue]:
    for vname, var in rs.inputs.items():
        for tname, term in var.terms.items():
            yield from _one_term_issues(rs, term, var, ("inputs", vname, "terms", tname), None)
    for index, (vname, out_var) in enumerate(rs.outputs.items()):
        defuzzifier = rs.defuzzifiers[vname]
        weighted = _weighted(rs, vname)
        readable = (*rs.inputs, *list(rs.outputs)[:index]) if weighted else ()
        if weighted:
            yield from _weighted_term_issues(defuzzifier, vname, out_var)
        for tname, term in out_var.terms.items():
            path: Path = ("outputs", vname, "terms", tname)
            if not weighted and isinstance(term, Linear):
                yield Issue(
                    f"a 'linear' term needs a weighted defuzzifier, got '{defuzzifier}'",
                    (*path, "type"),
                    value=term.type,
                )
            yield from _one_term_issues(rs, term, out_var, path, readable)
        if weighted:
            yield from _mixed_kinds(vname, out_var)


def _is_level(term: Any) -> bool:
    """A Takagi–Sugeno level: constant, linear or formula."""
    return isinstance(term, (Constant, Linear, Function))


def _weighted_term_issues(defuzzifier: str, vname: str, var: VariableLike) -> Iterator[Issue]:
    """One issue for every output term a weighted defuzzifier cannot read, at the first one."""
    bad = [
        (tname, term)
        for tname, term in var.terms.items()
        if not (_is_level(term) or getattr(term, "monotonic", False))
    ]
    if bad:
        shown = ", ".join(f"{tname} ({term.type})" for tname, term in bad[:6])
        shown += f" and {len(bad) - 6} more" if len(bad) > 6 else ""
        yield Issue(
            f"defuzzifier '{defuzzifier}' needs output terms of type 'constant', 'linear' or "
            f"'function' (Takagi–Sugeno), or monotonic terms (Tsukamoto), got {shown} "
            "(use an integral defuzzifier such as 'centroid' for Mamdani terms)",
            ("outputs", vname, "terms", bad[0][0], "type"),
            value=bad[0][1].type,
        )


def _mixed_kinds(vname: str, var: VariableLike) -> Iterator[Issue]:
    kinds = {"Takagi–Sugeno" if _is_level(t) else "Tsukamoto" for t in var.terms.values()}
    if len(kinds) > 1:
        yield Issue(
            "expected the terms of a weighted output to be all Takagi–Sugeno levels "
            "(constant, linear, function) or all monotonic (Tsukamoto), got both",
            ("outputs", vname, "terms"),
        )


def _one_term_issues(
    rs: RulesetParts, term: Any, var: VariableLike, path: Path, readable: tuple[str, ...] | None
) -> Iterator[Issue]:
    """Checks every term gets; ``readable`` is None for inputs, else what a formula may read."""
    if readable is None and isinstance(term, Linear):
        yield Issue("a 'linear' term can only be a term of an output", path)
        return
    if isinstance(term, Linear):
        for name in term.coefficients:
            if name not in rs.inputs:
                yield Issue(
                    f"unknown input '{name}' in coefficients (expected one of "
                    f"{', '.join(rs.inputs)}{suggest(name, rs.inputs)})",
                    (*path, "coefficients", name),
                    value=name,
                )
    if isinstance(term, Function):
        allowed = ("x", *(readable or ()))
        for name in sorted(term.variables - set(allowed)):
            yield Issue(
                f"unknown variable '{name}' in formula (expected one of {', '.join(allowed)}"
                f"{suggest(name, allowed)}; a formula of an input or a Mamdani output reads only "
                "x, one of a weighted output reads x, the inputs and the outputs before it)",
                (*path, "formula"),
                value=name,
            )
        return
    if not isinstance(term, (Constant, Linear)):
        lo, hi = var.range
        s_lo, s_hi = term.support()
        if s_hi < lo or s_lo > hi:
            yield Issue(
                f"term lies outside its variable's range [{lo:g}, {hi:g}] "
                f"(support [{s_lo:g}, {s_hi:g}])",
                path,
            )


def _table_issues(rs: RulesetParts) -> Iterator[Issue]:
    table = rs.table
    if table is None:
        return
    base: Path = ("rules", "table")
    ok = True
    for key, names, kind in (
        ("rows", rs.inputs, "input"),
        ("columns", rs.inputs, "input"),
        ("output", rs.outputs, "output"),
    ):
        value = getattr(table, key)
        if value not in names:
            ok = False
            yield Issue(_unknown(kind, value, list(names)), (*base, key), value=value)
    if not ok:
        return
    if table.rows == table.columns:
        yield Issue(f"rows and columns are the same input '{table.rows}'", (*base, "columns"))
    col_terms: Collection[str] = rs.inputs[table.columns].terms  # dicts: constant-time look-ups
    if table.column_terms is not None:
        for j, name in enumerate(table.column_terms):
            if name not in col_terms:
                yield Issue(
                    _unknown(f"term of input '{table.columns}'", name, col_terms),
                    (*base, "column_terms", j),
                    value=name,
                )
        col_terms = table.column_terms
    yield from _cell_issues(rs, table, col_terms)


def _cell_issues(rs: RulesetParts, table: TableLike, col_terms: Collection[str]) -> Iterator[Issue]:
    """Each row names a term of the row input and has one known output term per column."""
    row_terms = rs.inputs[table.rows].terms
    out_terms = rs.outputs[table.output].terms
    for row, cells in table.cells.items():
        path: Path = ("rules", "table", "cells", row)
        if row not in row_terms:
            yield Issue(_unknown(f"term of input '{table.rows}'", row, row_terms), path, value=row)
        if len(cells) != len(col_terms):
            yield Issue(
                f"expected {len(col_terms)} cells (one per term of '{table.columns}': "
                f"{', '.join(col_terms)}), got {len(cells)}",
                path,
                value=list(cells),
            )
        for j, cell in enumerate(cells):
            if cell is not None and cell not in NO_RULE and cell not in out_terms:
                yield Issue(
                    _unknown(f"term of output '{table.output}'", cell, out_terms),
                    (*path, j),
                    value=cell,
                )


def _unknown(kind: str, name: str, choices: Any) -> str:
    shown = ", ".join(choices)
    return f"unknown {kind} '{name}' (expected one of {shown}{suggest(name, choices)})"


def _sentence_issues(rs: RulesetParts) -> Iterator[Issue]:
    """Rule sentences: syntax, names; an output may be read once an earlier rule assigns it."""
    outputs = {name: var.terms for name, var in rs.outputs.items()}
    readable: dict[str, Collection[str]] = {name: var.terms for name, var in rs.inputs.items()}
    table = rs.table
    if table is not None and table.output in outputs:
        readable.setdefault(table.output, outputs[table.output])
    for i, text in enumerate(rs.sentences):
        path: Path = ("rules", "list", i)
        try:
            rule = parse_rule(text)
        except RuleSyntaxError as exc:
            yield Issue(exc.reason, path, value=TextOffset(exc.offset))
            continue
        for offset, message in check_names(rule, readable, outputs):
            yield Issue(message, path, value=TextOffset(offset))
        for a in rule.consequents:
            if a.variable in outputs:
                readable.setdefault(a.variable, outputs[a.variable])


# --------------------------------------------------------------------------- names in one rule


def _unknown_in_rule(kind: str, name: str, choices: Collection[str]) -> str:
    if not choices:
        return f"unknown {kind} '{name}' (there are none)"
    return expected_one_of(kind, name, list(choices))


def _check_proposition(
    p: Proposition,
    inputs: Mapping[str, Collection[str]],
    outputs: Mapping[str, Collection[str]],
) -> list[tuple[int, str]]:
    if p.variable in inputs:
        terms = inputs[p.variable]
        if p.term and p.term not in terms:
            kind = f"term of input '{p.variable}'"
            return [(p.term_offset, _unknown_in_rule(kind, p.term, terms))]
        return []
    if p.variable in outputs:
        return [
            (
                p.variable_offset,
                f"output variable '{p.variable}' used in the antecedent "
                f"(expected one of the inputs {', '.join(inputs)})",
            )
        ]
    return [(p.variable_offset, _unknown_in_rule("input variable", p.variable, inputs))]


def _check_assignment(
    a: Assignment,
    inputs: Mapping[str, Collection[str]],
    outputs: Mapping[str, Collection[str]],
) -> list[tuple[int, str]]:
    if a.variable in outputs:
        terms = outputs[a.variable]
        if a.term not in terms:
            kind = f"term of output '{a.variable}'"
            return [(a.term_offset, _unknown_in_rule(kind, a.term, terms))]
        return []
    if a.variable in inputs:
        return [
            (
                a.variable_offset,
                f"input variable '{a.variable}' assigned in the consequent "
                f"(expected one of the outputs {', '.join(outputs)})",
            )
        ]
    return [(a.variable_offset, _unknown_in_rule("output variable", a.variable, outputs))]


def check_names(
    rule: Rule,
    inputs: Mapping[str, Collection[str]],
    outputs: Mapping[str, Collection[str]],
) -> list[tuple[int, str]]:
    """Find every name in a rule that the variables do not define.

    Parameters
    ----------
    rule : Rule
        A parsed rule (offsets point into ``rule.text``).
    inputs, outputs : mapping of str to collection of str
        Variable name -> its term names, in the order messages should list them. Pass dicts
        or sets (a variable's ``terms`` dict will do) for look-ups in constant time; a list
        works too but costs time in proportion to its length.

    Returns
    -------
    list of (int, str)
        ``(offset, message)`` per problem, in reading order: unknown input or output variables,
        unknown terms, an output in the antecedent, an input in a consequent, an output assigned
        twice. Empty when the rule is consistent.

    Examples
    --------
    >>> from fuzzyrled.rule_parser import parse_rule
    >>> r = parse_rule("if d is CLL then F is Z")
    >>> check_names(r, {"d": ["FL", "L", "CL"]}, {"F": ["Z"]})
    [(8, "unknown term of input 'd' 'CLL' (expected one of FL, L, CL; did you mean 'CL'?)")]
    """
    problems: list[tuple[int, str]] = []
    for p in propositions(rule.antecedent):
        problems += _check_proposition(p, inputs, outputs)
    first: dict[str, int] = {}
    for a in rule.consequents:
        problems += _check_assignment(a, inputs, outputs)
        if a.variable in first and a.variable in outputs:
            problems.append(
                (
                    a.variable_offset,
                    f"output '{a.variable}' assigned more than once "
                    f"in one rule (first at offset {first[a.variable]})",
                )
            )
        first.setdefault(a.variable, a.variable_offset)
    return problems
