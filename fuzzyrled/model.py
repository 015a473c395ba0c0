"""The ruleset model: variables, terms, operators, defuzzifier and rules, validated.

A :class:`Ruleset` is a frozen pydantic model. Building one (from YAML, from the Python DSL or from
a foreign format) validates it completely: parameter checks come from pydantic (each term family
checks its own numbers), name checks (unknown terms and variables in rules, table shape, Sugeno
versus Mamdani outputs) from :func:`fuzzyrled.model_checks.semantic_issues`, which reports every
problem at once as a :class:`~fuzzyrled.errors.RulesetError` whose issues carry field paths.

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

import math
import re
from collections.abc import Iterator, Sequence
from functools import cached_property
from typing import TYPE_CHECKING, Annotated, Any, Literal, NamedTuple

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from fuzzyrled.defuzzify import INTEGRAL_DEFUZZIFIERS, WEIGHTED_DEFUZZIFIERS
from fuzzyrled.errors import Issue, Path, RulesetError
from fuzzyrled.model_checks import NO_RULE, RulesetParts, semantic_issues
from fuzzyrled.norms import SNormName, TNormName
from fuzzyrled.rule_parser import parse_rule
from fuzzyrled.rules import And, Assignment, Proposition, Rule
from fuzzyrled.terms import Term
from fuzzyrled.terms_base import Real
from fuzzyrled.tuning_specs import tuning_issues

if TYPE_CHECKING:
    from matplotlib.figure import Figure

NAME_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
"""What a variable or term name looks like (the JSON Schema's pattern; the checks also refuse
the keywords and hedges of the rule language, :data:`fuzzyrled.rules.RESERVED`)."""

MAX_BOUND = 1e300
"""Largest magnitude of a range bound: sums of a million samples of x stay finite."""

MAX_SAMPLES = 20_000_000
"""Most samples (terms x resolution) of an integral output's compiled memberships: 160 MB."""

WEIGHTED = tuple(WEIGHTED_DEFUZZIFIERS)
INTEGRAL = tuple(INTEGRAL_DEFUZZIFIERS)

_FROZEN = ConfigDict(frozen=True, extra="forbid", populate_by_name=True, defer_build=True)
"""Shared configuration. ``defer_build``: a model's validator is built when it is first used,
not when its class is defined; validating a :class:`Ruleset` builds one validator for the whole
tree instead of one per model class, which keeps ``fuzzyrled validate`` quick to start. (For the
same reason the model modules do not use ``from __future__ import annotations``: pydantic would
evaluate every field annotation again from its string when a class is defined.)"""


class Variable(BaseModel):
    """What inputs and outputs share: a range, units and named terms.

    Attributes
    ----------
    range : (float, float)
        ``[low, high]`` of the universe of discourse, in ``units``; ``low < high``, except that a
        weighted (Sugeno) output may have ``low == high`` (its range is then not used).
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
        if lo > hi:
            raise ValueError(f"expected low < high, got [{lo}, {hi}]")
        if max(abs(lo), abs(hi)) > MAX_BOUND:  # sums over the universe would overflow
            raise ValueError(
                f"expected bounds within ±{MAX_BOUND:g}, got [{lo}, {hi}] (a universe that "
                "wide overflows its sums and its plots)"
            )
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
    terms : dict of str to Term
        May be empty for an input that only first-order (linear) outputs read.
    """

    out_of_range: Literal["clamp", "error", "ignore"] = "clamp"
    terms: dict[str, Term] = Field(default_factory=dict)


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
    defuzzifier : Defuzzifier or None
        This output's own defuzzifier (a bare string is shorthand for its ``type``); ``None``
        (default) uses the ruleset's. Lets one ruleset mix Mamdani and Takagi–Sugeno outputs,
        as fuzzylite's hybrid engines do.
    aggregation : str or None
        This output's own aggregation s-norm; ``None`` (default) uses ``operators.aggregation``.
    """

    no_fire: Literal["default", "hold", "nan", "error"] = "default"
    default: float = 0.0
    clip: bool = False
    defuzzifier: Defuzzifier | None = None
    aggregation: SNormName | None = None

    @field_validator("default")
    @classmethod
    def _default_not_infinite(cls, value: float) -> float:
        if math.isinf(value):
            raise ValueError(
                f"expected a finite number (or .nan for no value), got {value} "
                "(an infinite output cannot be defuzzified, plotted or written as JSON)"
            )
        return value

    @field_validator("defuzzifier", mode="before")
    @classmethod
    def _defuzzifier_shorthand(cls, value: Any) -> Any:
        return {"type": value} if isinstance(value, str) else value


ActivationName = Literal[
    "general", "first", "last", "highest", "lowest", "proportional", "threshold"
]
Comparator = Literal["<", "<=", "==", "!=", ">=", ">"]


class Activation(BaseModel):
    """Which rules fire, per batch row (fuzzylite's activation methods).

    Attributes
    ----------
    type : str
        ``general`` (every rule), ``first`` / ``last`` (the first / last ``rules`` rules, in
        rule order, whose strength is positive and at least ``threshold``), ``highest`` /
        ``lowest`` (the ``rules`` strongest / weakest rules with positive strength; ties go to
        the earlier rule), ``proportional`` (every rule, strengths divided by their sum),
        ``threshold`` (the rules whose strength compares true with ``threshold``).
    rules : int
        How many rules ``first``, ``last``, ``highest`` and ``lowest`` keep.
    threshold : float
        The strength ``first``, ``last`` and ``threshold`` compare with.
    comparator : str
        ``threshold``'s comparison: one of ``< <= == != >= >``.
    """

    model_config = _FROZEN

    type: ActivationName = "general"
    rules: int = Field(1, ge=0)
    threshold: Real = 0.0
    comparator: Comparator = ">"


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
        over rules; a name groups the rules of one consequent term first, as fuzzylite does
        (``unbounded_sum`` is fuzzylite's ``aggregation: none``, which matters for Tsukamoto).
    activation : Activation
        Which rules take part (fuzzylite's activation methods); default ``general``: all of
        them. A bare string is shorthand for its ``type``.
    """

    model_config = _FROZEN

    and_: TNormName = Field("min", alias="and")
    or_: SNormName = Field("max", alias="or")
    implication: TNormName = "min"
    aggregation: SNormName | None = None
    activation: Activation = Field(default_factory=lambda: Activation.model_construct())
    # Defaults here and in Ruleset are built with ``model_construct`` (no validation: their
    # values are the fields' defaults), so that importing this module builds no validator.

    @field_validator("activation", mode="before")
    @classmethod
    def _activation_shorthand(cls, value: Any) -> Any:
        return {"type": value} if isinstance(value, str) else value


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


class Tuning(BaseModel):
    """What ``fuzzyrled tune`` changes by default (inference ignores this block).

    Command-line options (``--tune``, ``--freeze``, ``--symmetric/--asymmetric``, ``--method``,
    ``--weights``) and the Python API's settings override each field.

    Attributes
    ----------
    tune : list of str
        What changes: ``inputs.NAME.terms`` / ``outputs.NAME.terms`` (term breakpoints, widths,
        output levels) and ``rules.weights`` (the weight of every sentence ending in
        ``with W``); empty: every variable's terms.
    freeze : list of str
        Terms whose numbers stay: ``inputs.NAME.terms.TERM`` / ``outputs.NAME.terms.TERM``.
    symmetric : bool
        Mirror each variable symmetric about the centre of its range (keeps an antisymmetric
        rule table antisymmetric).
    method : str
        The optimiser: ``cmaes`` or ``de`` (differential evolution).
    weights : dict of str to float
        Cost weights by metric name, each >= 0 (``fuzzyrled tune``: ``time``, ``error``,
        ``clearance``, ``current``, ``energy``); empty: the tuner's default.
    """

    model_config = _FROZEN

    tune: tuple[str, ...] = ()
    freeze: tuple[str, ...] = ()
    symmetric: bool = True
    method: Literal["cmaes", "de"] = "cmaes"
    weights: dict[str, Annotated[float, Field(ge=0.0, allow_inf_nan=False)]] = Field(
        default_factory=dict
    )


class SourcedRule(NamedTuple):  # cheaper to define than a dataclass (start-up time)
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
    tuning : Tuning or None
        Defaults of ``fuzzyrled tune`` (ignored by inference).

    Raises
    ------
    pydantic.ValidationError
        For malformed fields (types, term parameters).
    fuzzyrled.errors.RulesetError
        For inconsistent names and rules; every issue carries its field path.
    """

    model_config = ConfigDict(**_FROZEN, ignored_types=(cached_property,))

    name: str = Field(min_length=1)
    description: str = ""
    inputs: dict[str, InputVariable] = Field(min_length=1)
    outputs: dict[str, OutputVariable] = Field(min_length=1)
    operators: Operators = Operators.model_construct()
    defuzzifier: Defuzzifier = Defuzzifier.model_construct()
    rules: Rules = Rules.model_construct()
    tuning: Tuning | None = None

    @field_validator("defuzzifier", mode="before")
    @classmethod
    def _defuzzifier_shorthand(cls, value: Any) -> Any:
        return {"type": value} if isinstance(value, str) else value

    @model_validator(mode="after")
    def _consistent(self) -> "Ruleset":
        defuzzifiers = {name: self.output_defuzzifier(name).type for name in self.outputs}
        parts = RulesetParts(
            self.inputs, self.outputs, defuzzifiers, self.rules.table, self.rules.sentences
        )
        issues = list(semantic_issues(parts)) + self._sample_issues() + self._tuning_issues()
        if issues:
            raise RulesetError(issues)
        return self

    def _tuning_issues(self) -> list[Issue]:
        """Unknown variables and terms in the ``tuning:`` block."""
        if self.tuning is None:
            return []
        variables = {g: {n: v.terms for n, v in getattr(self, g).items()}
                     for g in ("inputs", "outputs")}
        return list(tuning_issues(self.tuning.tune, self.tuning.freeze, variables,
                                  self.rules.sentences))

    def _sample_issues(self) -> list[Issue]:
        """Refuse integral outputs whose terms x resolution samples would not fit in memory."""
        issues = []
        for name, var in self.outputs.items():
            defuzz = self.output_defuzzifier(name)
            samples = len(var.terms) * defuzz.resolution
            if not defuzz.is_weighted and samples > MAX_SAMPLES:
                own = var.defuzzifier is not None
                path: Path = ("outputs", name, "defuzzifier") if own else ("defuzzifier",)
                issues.append(
                    Issue(
                        f"output '{name}' has {len(var.terms):,} terms sampled at "
                        f"{defuzz.resolution:,} points: {samples:,} samples, more than "
                        f"{MAX_SAMPLES:,} (lower the resolution)",
                        (*path, "resolution"),
                        value=defuzz.resolution,
                    )
                )
        return issues

    @cached_property
    def parsed_rules(self) -> tuple[SourcedRule, ...]:
        """Every rule, table rules first, parsed, with its source path."""
        return tuple(_table_rules(self)) + tuple(
            SourcedRule(parse_rule(text), ("rules", "list", i))
            for i, text in enumerate(self.rules.sentences)
        )

    def output_defuzzifier(self, name: str) -> Defuzzifier:
        """The defuzzifier of output ``name`` (its own, else the ruleset's)."""
        return self.outputs[name].defuzzifier or self.defuzzifier

    def output_aggregation(self, name: str) -> str | None:
        """The aggregation s-norm of output ``name`` (its own, else ``operators.aggregation``)."""
        return self.outputs[name].aggregation or self.operators.aggregation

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

    # ------------------------------------------------------------ display (fuzzyrled.display)

    def __repr__(self) -> str:
        from fuzzyrled.display import ruleset_summary

        return f"Ruleset({ruleset_summary(self)})"

    def _repr_html_(self) -> str:
        from fuzzyrled.display import ruleset_html

        return ruleset_html(self)

    def _repr_png_(self) -> bytes:
        from fuzzyrled.display import variables_png

        return variables_png(self)

    def plot(self, names: Sequence[str] | None = None) -> "Figure":
        """The membership functions (:func:`fuzzyrled.plots.plot_variables`); a new Figure."""
        from fuzzyrled.display import inline_figures
        from fuzzyrled.plots import plot_variables

        inline_figures()
        return plot_variables(self, names)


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
