"""Semantic checks of a ruleset: every naming and consistency problem, each with its path.

:func:`semantic_issues` runs after pydantic has validated the fields of a
:class:`~fuzzyrled.model.Ruleset` (each term family checks its own numbers) and finds what only
the whole ruleset can tell: unknown names, rule-table shape, terms that do not suit their output's
defuzzifier, ranges, formulas that read unknown variables, outputs read before any rule assigns
them.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any

from fuzzyrled.errors import Issue, Path, RuleSyntaxError, TextOffset, suggest
from fuzzyrled.rules import check_names, parse_rule
from fuzzyrled.terms import Constant, Function, Linear

if TYPE_CHECKING:
    from fuzzyrled.model import Ruleset, Variable

__all__ = ["semantic_issues"]


def semantic_issues(rs: Ruleset) -> Iterator[Issue]:
    """Every naming and consistency problem of a structurally valid ruleset.

    Parameters
    ----------
    rs : Ruleset
        A ruleset whose fields already passed pydantic validation.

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


def _name_issues(rs: Ruleset) -> Iterator[Issue]:
    from fuzzyrled.model import _check_name  # the model imports this module lazily

    for group in ("inputs", "outputs"):
        variables: Mapping[str, Variable] = getattr(rs, group)
        for name, var in variables.items():
            problem = _check_name(name)
            if problem:
                yield Issue(problem, (group, name), value=name)
            for term in var.terms:
                problem = _check_name(term)
                if problem:
                    yield Issue(problem, (group, name, "terms", term), value=term)
    for name in set(rs.inputs) & set(rs.outputs):
        yield Issue(f"'{name}' is both an input and an output", ("outputs", name), value=name)


def _range_issues(rs: Ruleset) -> Iterator[Issue]:
    for group in ("inputs", "outputs"):
        variables: Mapping[str, Variable] = getattr(rs, group)
        for name, var in variables.items():
            lo, hi = var.range
            if lo < hi or (group == "outputs" and rs.output_defuzzifier(name).is_weighted):
                continue
            yield Issue(f"expected low < high, got [{lo}, {hi}]", (group, name, "range"))


def _term_issues(rs: Ruleset) -> Iterator[Issue]:
    for vname, var in rs.inputs.items():
        for tname, term in var.terms.items():
            yield from _one_term_issues(rs, term, var, ("inputs", vname, "terms", tname), None)
    for index, (vname, out_var) in enumerate(rs.outputs.items()):
        defuzzifier = rs.output_defuzzifier(vname).type
        weighted = rs.output_defuzzifier(vname).is_weighted
        readable = (*rs.inputs, *list(rs.outputs)[:index]) if weighted else ()
        for tname, term in out_var.terms.items():
            path: Path = ("outputs", vname, "terms", tname)
            if weighted:
                yield from _weighted_term_issues(defuzzifier, term, path)
            elif isinstance(term, Linear):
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


def _weighted_term_issues(defuzzifier: str, term: Any, path: Path) -> Iterator[Issue]:
    if not (_is_level(term) or getattr(term, "monotonic", False)):
        yield Issue(
            f"defuzzifier '{defuzzifier}' needs output terms of type 'constant', 'linear' or "
            f"'function' (Takagi–Sugeno), or monotonic terms (Tsukamoto: ramp, sigmoid, "
            f"s_shape, z_shape, concave, arc), got '{term.type}' (use an integral defuzzifier "
            "such as 'centroid' for Mamdani terms)",
            (*path, "type"),
            value=term.type,
        )


def _mixed_kinds(vname: str, var: Variable) -> Iterator[Issue]:
    kinds = {"Takagi–Sugeno" if _is_level(t) else "Tsukamoto" for t in var.terms.values()}
    if len(kinds) > 1:
        yield Issue(
            "expected the terms of a weighted output to be all Takagi–Sugeno levels "
            "(constant, linear, function) or all monotonic (Tsukamoto), got both",
            ("outputs", vname, "terms"),
        )


def _one_term_issues(
    rs: Ruleset, term: Any, var: Variable, path: Path, readable: tuple[str, ...] | None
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


def _table_issues(rs: Ruleset) -> Iterator[Issue]:
    table = rs.rules.table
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
    row_terms = rs.inputs[table.rows].term_names
    col_terms = rs.inputs[table.columns].term_names
    if table.column_terms is not None:
        for j, name in enumerate(table.column_terms):
            if name not in col_terms:
                yield Issue(
                    _unknown(f"term of input '{table.columns}'", name, col_terms),
                    (*base, "column_terms", j),
                    value=name,
                )
        col_terms = table.column_terms
    out_terms = rs.outputs[table.output].term_names
    for row, cells in table.cells.items():
        path: Path = (*base, "cells", row)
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
            if cell is not None and cell not in ("~", "-", "") and cell not in out_terms:
                yield Issue(
                    _unknown(f"term of output '{table.output}'", cell, out_terms),
                    (*path, j),
                    value=cell,
                )


def _unknown(kind: str, name: str, choices: Any) -> str:
    shown = ", ".join(choices)
    return f"unknown {kind} '{name}' (expected one of {shown}{suggest(name, choices)})"


def _sentence_issues(rs: Ruleset) -> Iterator[Issue]:
    """Rule sentences: syntax, names; an output may be read once an earlier rule assigns it."""
    inputs = {name: var.term_names for name, var in rs.inputs.items()}
    outputs = {name: var.term_names for name, var in rs.outputs.items()}
    assigned: dict[str, tuple[str, ...]] = {}
    if rs.rules.table is not None and rs.rules.table.output in outputs:
        assigned[rs.rules.table.output] = outputs[rs.rules.table.output]
    for i, text in enumerate(rs.rules.sentences):
        path: Path = ("rules", "list", i)
        try:
            rule = parse_rule(text)
        except RuleSyntaxError as exc:
            yield Issue(exc.reason, path, value=TextOffset(exc.offset))
            continue
        readable = {**inputs, **{k: v for k, v in assigned.items() if k not in inputs}}
        for offset, message in check_names(rule, readable, outputs):
            yield Issue(message, path, value=TextOffset(offset))
        for a in rule.consequents:
            if a.variable in outputs:
                assigned[a.variable] = outputs[a.variable]
