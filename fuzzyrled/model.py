"""The ruleset model: variables, terms, operators, defuzzifier and rules, validated.

A :class:`Ruleset` is a frozen pydantic model. Building one (from YAML, from the Python DSL or from
a foreign format) validates it completely: parameter checks come from pydantic (each term family
checks its own numbers), name checks (unknown terms and variables in rules, table shape, Sugeno
versus Mamdani outputs) from :func:`semantic_issues`, which reports every problem at once as a
:class:`~fuzzyrled.errors.RulesetError` whose issues carry field paths.

The YAML form, field by field, is described in the README ("The ruleset format") and, for
editors, by the JSON Schema of this model (``Ruleset.model_json_schema()``).

Examples
--------
>>> rs = Ruleset.model_validate({
...     "name": "demo",
...     "inputs": {"x": {"range": [0, 1], "terms": {
...         "lo": {"type": "triangle", "a": 0, "b": 0, "c": 1},
...         "hi": {"type": "triangle", "a": 0, "b": 1, "c": 1}}}},
...     "outputs": {"y": {"range": [0, 1], "terms": {
...         "off": {"type": "constant", "value": 0}, "on": {"type": "constant", "value": 1}}}},
...     "defuzzifier": "weighted_average",
...     "rules": {"list": ["if x is lo then y is off", "if x is hi then y is on"]},
... })
>>> len(rs.parsed_rules)
2
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from fuzzyrled.defuzzify import INTEGRAL_DEFUZZIFIERS, WEIGHTED_DEFUZZIFIERS
from fuzzyrled.errors import Issue, Path, RulesetError, RuleSyntaxError, TextOffset, suggest
from fuzzyrled.norms import SNormName, TNormName
from fuzzyrled.rules import And, Assignment, Proposition, Rule, check_names, parse_rule
from fuzzyrled.terms import Constant, Linear, Term

NAME_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
NO_RULE = ("~", "-", "")
"""Cell values of a rule table that mean "no rule here" (besides YAML null)."""

WEIGHTED = tuple(WEIGHTED_DEFUZZIFIERS)
INTEGRAL = tuple(INTEGRAL_DEFUZZIFIERS)

_FROZEN = ConfigDict(frozen=True, extra="forbid", populate_by_name=True)


def _check_name(name: str) -> str | None:
    if NAME_PATTERN.match(name) is None:
        return (
            "expected a name of letters, digits, '_' or '.', not starting with a digit, "
            f"got {name!r}"
        )
    if name.lower() in RESERVED:
        return f"{name!r} is a keyword of the rule language and cannot be a name"
    return None


RESERVED = frozenset(
    {
        "if",
        "then",
        "and",
        "or",
        "is",
        "with",
        "not",
        "very",
        "somewhat",
        "extremely",
        "seldom",
        "any",
    }
)


class Variable(BaseModel):
    """What inputs and outputs share: a range, units and named terms.

    Attributes
    ----------
    range : (float, float)
        ``[low, high]`` of the universe of discourse, in ``units``.
    units : str
        Free text, shown on plots (``"m"``, ``"rad"``, ``"N m"``).
    terms : dict of str to Term
        The linguistic terms, in order (the order is the order of rule-table rows and columns).
    """

    model_config = _FROZEN

    description: str = ""
    units: str = ""
    range: tuple[float, float]
    terms: dict[str, Term] = Field(min_length=1)

    @field_validator("range")
    @classmethod
    def _range_ordered(cls, value: tuple[float, float]) -> tuple[float, float]:
        lo, hi = value
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"expected finite bounds, got [{lo}, {hi}]")
        if not lo < hi:
            raise ValueError(f"expected low < high, got [{lo}, {hi}]")
        return value

    @property
    def term_names(self) -> tuple[str, ...]:
        """The term names in order."""
        return tuple(self.terms)


class InputVariable(Variable):
    """An input variable.

    Attributes
    ----------
    out_of_range : {"clamp", "error", "ignore"}
        What the compiled controller does with a value outside ``range``: clamp it to the range
        (default), raise :class:`~fuzzyrled.errors.InputError`, or evaluate the terms there.
    """

    out_of_range: Literal["clamp", "error", "ignore"] = "clamp"


class OutputVariable(Variable):
    """An output variable.

    Attributes
    ----------
    no_fire : {"default", "hold", "nan", "error"}
        What the output is where no rule fires: ``default`` (the value below), ``hold`` (the
        previous value of that batch row, passed to the controller as ``previous``; ``default``
        when there is none), ``nan``, or ``error`` (raise
        :class:`~fuzzyrled.errors.NoRuleFiredError`).
    default : float
        Value for ``no_fire: default`` (and ``hold`` without a previous value).
    clip : bool
        Clip the crisp value to ``range`` (first-order Sugeno outputs can leave it).
    """

    no_fire: Literal["default", "hold", "nan", "error"] = "default"
    default: float = 0.0
    clip: bool = False


class Operators(BaseModel):
    """The fuzzy operators.

    Attributes
    ----------
    and_ : str
        T-norm of ``and`` (YAML key ``and``).
    or_ : str
        S-norm of ``or`` (YAML key ``or``).
    implication : str
        T-norm that shapes a Mamdani consequent by its rule's strength.
    aggregation : str or None
        S-norm that combines the implied consequents of a Mamdani output (``None`` means
        ``max``). For weighted (Sugeno) outputs ``None`` is the textbook Takagi–Sugeno average
        over rules; a name groups the rules of one consequent term first, as fuzzylite does.
    """

    model_config = _FROZEN

    and_: TNormName = Field("min", alias="and")
    or_: SNormName = Field("max", alias="or")
    implication: TNormName = "min"
    aggregation: SNormName | None = None


DefuzzifierName = Literal[
    "centroid", "bisector", "mom", "som", "lom", "weighted_average", "weighted_sum"
]


class Defuzzifier(BaseModel):
    """How a crisp output is obtained.

    Attributes
    ----------
    type : str
        ``weighted_average`` or ``weighted_sum`` (Takagi–Sugeno: output terms are constants or
        linear functions) or an integral method over the output universe (Mamdani):
        ``centroid``, ``bisector``, ``mom`` (mean of maximum), ``som``, ``lom``.
    resolution : int
        Number of sample points of the output universe for integral methods.
    """

    model_config = _FROZEN

    type: DefuzzifierName = "centroid"
    resolution: int = Field(100, ge=2, le=1_000_000)

    @property
    def is_weighted(self) -> bool:
        """Whether this is a Takagi–Sugeno (weighted) defuzzifier."""
        return self.type in WEIGHTED


class RuleTable(BaseModel):
    """Rules as a table over two inputs.

    ``cells[row_term][j]`` is the output term of the rule
    ``if <rows> is row_term and <columns> is column_terms[j] then <output> is cell``.

    Attributes
    ----------
    rows, columns : str
        Names of the inputs whose terms index the rows and the columns.
    output : str
        Name of the output the cells assign.
    column_terms : list of str or None
        Order of the columns; defaults to the column input's term order.
    cells : dict of str to list
        One list per row term, one entry per column: an output term name, or ``~`` / null for
        no rule.
    weight : float
        Weight of every rule of the table.
    """

    model_config = _FROZEN

    rows: str
    columns: str
    output: str
    column_terms: tuple[str, ...] | None = None
    cells: dict[str, tuple[str | None, ...]]
    weight: float = Field(1.0, ge=0.0, le=1.0)


class Rules(BaseModel):
    """The rule base: a table, a list of sentences, or both (table rules first).

    Attributes
    ----------
    table : RuleTable or None
    sentences : list of str
        Rule sentences (YAML key ``list``), e.g.
        ``if d is CL and (e is SP or e is BP) then F is RB with 0.5``.
    """

    model_config = _FROZEN

    table: RuleTable | None = None
    sentences: tuple[str, ...] = Field((), alias="list")


@dataclass(frozen=True)
class SourcedRule:
    """A parsed rule and where it came from.

    Attributes
    ----------
    rule : Rule
    path : tuple
        Field path of its source (``("rules", "table", "cells", "SN", 2)`` or
        ``("rules", "list", 4)``).
    """

    rule: Rule
    path: Path


class Ruleset(BaseModel):
    """A complete, validated fuzzy rule base.

    Attributes
    ----------
    name, description : str
    inputs, outputs : dict of str to variable
    operators : Operators
    defuzzifier : Defuzzifier (a bare string is shorthand for its ``type``)
    rules : Rules

    Raises
    ------
    pydantic.ValidationError
        For malformed fields (types, term parameters).
    fuzzyrled.errors.RulesetError
        For inconsistent names and rules; every issue carries its field path.
    """

    model_config = ConfigDict(
        frozen=True, extra="forbid", populate_by_name=True, ignored_types=(cached_property,)
    )

    name: str = Field(min_length=1)
    description: str = ""
    inputs: dict[str, InputVariable] = Field(min_length=1)
    outputs: dict[str, OutputVariable] = Field(min_length=1)
    operators: Operators = Operators()
    defuzzifier: Defuzzifier = Defuzzifier()
    rules: Rules = Rules()

    @field_validator("defuzzifier", mode="before")
    @classmethod
    def _defuzzifier_shorthand(cls, value: Any) -> Any:
        return {"type": value} if isinstance(value, str) else value

    @model_validator(mode="after")
    def _consistent(self) -> Ruleset:
        issues = list(semantic_issues(self))
        if issues:
            raise RulesetError(issues)
        return self

    @cached_property
    def parsed_rules(self) -> tuple[SourcedRule, ...]:
        """Every rule, table rules first, parsed, with its source path."""
        return tuple(_table_rules(self)) + tuple(
            SourcedRule(parse_rule(text), ("rules", "list", i))
            for i, text in enumerate(self.rules.sentences)
        )

    def variable(self, name: str) -> InputVariable | OutputVariable:
        """The input or output called ``name``."""
        if name in self.inputs:
            return self.inputs[name]
        return self.outputs[name]

    def to_data(self) -> dict[str, Any]:
        """The plain-data form (what YAML holds), without fields left at their defaults."""
        data: dict[str, Any] = _plain(self.model_dump(by_alias=True, exclude_defaults=True))
        data["name"] = self.name
        for group in ("inputs", "outputs"):
            for name, var in getattr(self, group).items():
                data[group][name]["range"] = list(var.range)
                data[group][name]["terms"] = {t: term.to_params() for t, term in var.terms.items()}
        return data


def _plain(value: Any) -> Any:
    """Tuples to lists, recursively (YAML and JSON want lists)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _table_rules(rs: Ruleset) -> Iterator[SourcedRule]:
    table = rs.rules.table
    if table is None:
        return
    columns = table.column_terms or rs.inputs[table.columns].term_names
    for row_term, cells in table.cells.items():
        for j, cell in enumerate(cells):
            if cell is None or cell in NO_RULE:
                continue
            antecedent = And(
                (Proposition(table.rows, row_term), Proposition(table.columns, columns[j]))
            )
            text = (
                f"if {table.rows} is {row_term} and {table.columns} is {columns[j]} "
                f"then {table.output} is {cell}"
            )
            yield SourcedRule(
                Rule(antecedent, (Assignment(table.output, cell),), weight=table.weight, text=text),
                ("rules", "table", "cells", row_term, j),
            )


# --------------------------------------------------------------------------------------------
# Semantic checks: every problem, each with its path.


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
    yield from _term_issues(rs)
    yield from _table_issues(rs)
    yield from _sentence_issues(rs)


def _name_issues(rs: Ruleset) -> Iterator[Issue]:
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


def _term_issues(rs: Ruleset) -> Iterator[Issue]:
    weighted = rs.defuzzifier.is_weighted
    for group in ("inputs", "outputs"):
        variables: Mapping[str, Variable] = getattr(rs, group)
        for vname, var in variables.items():
            for tname, term in var.terms.items():
                path: Path = (group, vname, "terms", tname)
                yield from _one_term_issues(rs, term, var, path, group == "outputs" and weighted)


def _one_term_issues(
    rs: Ruleset, term: Any, var: Variable, path: Path, weighted_output: bool
) -> Iterator[Issue]:
    sugeno = isinstance(term, (Constant, Linear))
    if path[0] == "inputs" and isinstance(term, Linear):
        yield Issue("a 'linear' term can only be a term of an output", path)
        return
    if weighted_output and not sugeno:
        yield Issue(
            f"defuzzifier '{rs.defuzzifier.type}' needs output terms of type 'constant' or "
            f"'linear', got '{term.type}' (use an integral defuzzifier such as 'centroid' for "
            "Mamdani terms)",
            (*path, "type"),
            value=term.type,
        )
    if path[0] == "outputs" and not weighted_output and isinstance(term, Linear):
        yield Issue(
            f"a 'linear' term needs a weighted defuzzifier, got '{rs.defuzzifier.type}'",
            (*path, "type"),
            value=term.type,
        )
    if isinstance(term, Linear):
        for name in term.coefficients:
            if name not in rs.inputs:
                yield Issue(
                    f"unknown input '{name}' in coefficients (expected one of "
                    f"{', '.join(rs.inputs)}{suggest(name, rs.inputs)})",
                    (*path, "coefficients", name),
                    value=name,
                )
    if not sugeno:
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
            if cell is not None and cell not in NO_RULE and cell not in out_terms:
                yield Issue(
                    _unknown(f"term of output '{table.output}'", cell, out_terms),
                    (*path, j),
                    value=cell,
                )


def _unknown(kind: str, name: str, choices: Any) -> str:
    shown = ", ".join(choices)
    return f"unknown {kind} '{name}' (expected one of {shown}{suggest(name, choices)})"


def _sentence_issues(rs: Ruleset) -> Iterator[Issue]:
    inputs = {name: var.term_names for name, var in rs.inputs.items()}
    outputs = {name: var.term_names for name, var in rs.outputs.items()}
    for i, text in enumerate(rs.rules.sentences):
        path: Path = ("rules", "list", i)
        try:
            rule = parse_rule(text)
        except RuleSyntaxError as exc:
            yield Issue(exc.reason, path, value=TextOffset(exc.offset))
            continue
        for offset, message in check_names(rule, inputs, outputs):
            yield Issue(message, path, value=TextOffset(offset))
