"""A scikit-fuzzy-style Python API that builds the same :class:`~fuzzyrled.model.Ruleset` as YAML.

Variables are created with a range, terms are assigned by item, rules are written with ``&``
(and), ``|`` (or) and ``~`` (not) over ``variable[term]`` references, and the result is the
validated model (which :func:`fuzzyrled.dump` writes as YAML and :func:`fuzzyrled.compile`
turns into a controller).

Examples
--------
>>> from fuzzyrled import dsl
>>> service = dsl.Antecedent("service", (0, 10))
>>> service["poor"] = dsl.triangle(0, 0, 5)
>>> service["good"] = dsl.triangle(0, 10, 10)
>>> tip = dsl.Consequent("tip", (0, 30), units="%")
>>> tip["low"] = dsl.triangle(0, 5, 15)
>>> tip["high"] = dsl.triangle(15, 25, 30)
>>> system = dsl.ControlSystem(
...     "tipping",
...     [dsl.Rule(service["poor"], tip["low"]), dsl.Rule(~service["poor"], tip["high"])],
... )
>>> ruleset = system.ruleset
>>> ruleset.rules.sentences[1]
'if not service is poor then tip is high'
>>> round(system.compile()(service=2.0)["tip"], 2)
13.82

A universe as scikit-fuzzy writes it (``np.arange(0, 11, 1)``) gives the range ``[0, 10]``
(and, for a consequent, the resolution of the defuzzifier: one sample per point). Every
mistake is a :class:`~fuzzyrled.errors.RulesetError` that names the variable or term:

>>> import numpy as np
>>> dsl.Antecedent("x", np.arange(0, 11, 1)).range
(0.0, 10.0)
>>> dsl.triangle(5, 0, 10)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
fuzzyrled.errors.RulesetError: triangle(5, 0, 10): expected a <= b <= c ..., got a=5.0, ...c=10.0
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
import pydantic
from numpy.typing import ArrayLike

from fuzzyrled.engine import Controller, compile
from fuzzyrled.errors import Issue, RulesetError, short_repr
from fuzzyrled.model import Ruleset
from fuzzyrled.rules import And, Assignment, Expr, Not, Or, Proposition, format_rule
from fuzzyrled.rules import Rule as _ParsedRule
from fuzzyrled.terms import (
    Bell,
    Constant,
    Gaussian,
    Linear,
    Points,
    Sigmoid,
    TermBase,
    Trapezoid,
    Triangle,
)

# ------------------------------------------------------------------ term constructors

T = TypeVar("T")


def _checked(call: str, build: Callable[[], T]) -> T:
    """``build()``, with a validation error turned into a :class:`RulesetError` naming ``call``."""
    from fuzzyrled.io.issues import issues_from_validation_error

    try:
        return build()
    except pydantic.ValidationError as exc:
        issues = issues_from_validation_error(exc, None)
        raise RulesetError([Issue(i.message, (call, *i.path)) for i in issues]) from None


def _call(name: str, *args: Any) -> str:
    return f"{name}({', '.join(short_repr(a) for a in args)})"


def triangle(a: float, b: float, c: float) -> Triangle:
    """Triangular term with feet ``a``, ``c`` and peak ``b``."""
    return _checked(_call("triangle", a, b, c), lambda: Triangle(a=a, b=b, c=c))


def trapezoid(a: float, b: float, c: float, d: float) -> Trapezoid:
    """Trapezoidal term; ``a = b = -inf`` or ``c = d = inf`` make an open shoulder."""
    return _checked(_call("trapezoid", a, b, c, d), lambda: Trapezoid(a=a, b=b, c=c, d=d))


def gaussian(mean: float, sigma: float) -> Gaussian:
    """Gaussian term."""
    return _checked(_call("gaussian", mean, sigma), lambda: Gaussian(mean=mean, sigma=sigma))


def bell(center: float, width: float, slope: float) -> Bell:
    """Generalised bell term ``1 / (1 + |(x - center) / width|^(2 slope))``."""
    return _checked(
        _call("bell", center, width, slope),
        lambda: Bell(center=center, width=width, slope=slope),
    )


def sigmoid(center: float, slope: float) -> Sigmoid:
    """Sigmoid term ``1 / (1 + exp(-slope (x - center)))``."""
    return _checked(_call("sigmoid", center, slope), lambda: Sigmoid(center=center, slope=slope))


def constant(value: float) -> Constant:
    """Zero-order Sugeno output level."""
    return _checked(_call("constant", value), lambda: Constant(value=value))


def linear(coefficients: dict[str, float], constant: float = 0.0) -> Linear:
    """First-order Sugeno output ``Σ coefficients[input] · input + constant``."""
    return _checked(
        _call("linear", coefficients, constant),
        lambda: Linear(coefficients=coefficients, constant=constant),
    )


def points(xy: Sequence[tuple[float, float]]) -> Points:
    """Piecewise-linear term through ``(x, membership)`` points."""
    return _checked(
        _call("points", xy), lambda: Points(points=tuple((float(x), float(y)) for x, y in xy))
    )


def _universe(name: str, universe: ArrayLike) -> tuple[tuple[float, float], int | None]:
    """The range of a variable, and the number of points of a sampled universe.

    ``(low, high)`` is a range; an array of three or more increasing numbers
    (``np.arange(0, 11, 1)``, ``np.linspace(0, 1, 101)``) is a scikit-fuzzy universe: its first
    and last points are the range, its length the resolution.
    """
    try:
        values = np.asarray(universe, dtype=float)
    except (TypeError, ValueError):
        values = np.empty(0)
    if values.ndim != 1 or values.size < 2 or not np.isfinite(values).all():
        raise RulesetError([Issue(
            "expected a range (low, high) or a universe of increasing numbers "
            f"(np.arange(0, 11, 1)), got {short_repr(universe)}",
            (name, "range"),
        )])
    if not (np.diff(values) > 0).all():
        raise RulesetError([Issue(
            f"expected increasing numbers, got {short_repr(values.tolist())}", (name, "range")
        )])
    size = int(values.size) if values.size > 2 else None
    return (float(values[0]), float(values[-1])), size


# ------------------------------------------------------------------ expressions


@dataclass(frozen=True)
class Condition:
    """A rule condition under construction: combine with ``&``, ``|`` and ``~``.

    Attributes
    ----------
    expr : Expr
        The condition as a rule AST.
    variables : tuple
        The variable objects it mentions (to collect them into the ruleset).
    """

    expr: Expr
    variables: tuple[_Variable, ...] = field(default=(), compare=False)

    def __and__(self, other: Condition) -> Condition:
        return Condition(And((self.expr, other.expr)), _merge(self.variables, other.variables))

    def __or__(self, other: Condition) -> Condition:
        return Condition(Or((self.expr, other.expr)), _merge(self.variables, other.variables))

    def __invert__(self) -> Condition:
        return Condition(Not(self.expr), self.variables)


def _merge(a: tuple[_Variable, ...], b: tuple[_Variable, ...]) -> tuple[_Variable, ...]:
    return a + tuple(v for v in b if all(v is not w for w in a))


@dataclass(frozen=True)
class TermRef(Condition):
    """``variable[term]``: a proposition in a condition, an assignment as a consequent."""

    term: str = ""
    hedges: tuple[str, ...] = ()

    @property
    def variable(self) -> _Variable:
        """The variable object referred to."""
        return self.variables[0]

    @property
    def very(self) -> TermRef:
        """The hedged reference ``variable is very term``."""
        return self.hedged("very")

    @property
    def somewhat(self) -> TermRef:
        """The hedged reference ``variable is somewhat term``."""
        return self.hedged("somewhat")

    def hedged(self, hedge: str) -> TermRef:
        """Return this reference with one more hedge in front (``not``, ``very``, ...)."""
        hedges = (hedge, *self.hedges)
        try:
            prop = Proposition(self.variable.name, self.term, hedges)
        except ValueError as exc:  # an unknown hedge
            where = f"{self.variable.name}[{self.term!r}].hedged({hedge!r})"
            raise RulesetError([Issue(str(exc), (where,))]) from None
        return TermRef(prop, self.variables, self.term, hedges)


class _Variable:
    """An input or output under construction; terms are assigned by item.

    ``range`` is ``(low, high)`` or a scikit-fuzzy universe (see :func:`_universe`).
    """

    kind = ""

    def __init__(
        self,
        name: str,
        range: ArrayLike,  # noqa: A002 - matches the YAML field
        *,
        units: str = "",
        description: str = "",
        **options: Any,
    ) -> None:
        self.name = name
        self.range, self.points = _universe(name, range)
        self.units = units
        self.description = description
        self.options = options
        self.terms: dict[str, TermBase] = {}

    def __setitem__(self, term: str, value: TermBase) -> None:
        if not isinstance(value, TermBase):
            raise RulesetError([Issue(
                f"expected a term (e.g. dsl.triangle(...)), got {short_repr(value)}",
                (f"{self.name}[{term!r}]",),
            )])
        self.terms[term] = value

    def __getitem__(self, term: str) -> TermRef:
        try:
            return TermRef(Proposition(self.name, term), (self,), term)
        except ValueError as exc:  # not a name the rule language can hold
            raise RulesetError([Issue(str(exc), (f"{self.name}[{term!r}]",))]) from None

    def to_data(self) -> dict[str, Any]:
        return {
            "description": self.description,
            "units": self.units,
            "range": list(self.range),
            "terms": {name: t.to_params() for name, t in self.terms.items()},
            **self.options,
        }


class Antecedent(_Variable):
    """An input variable (``out_of_range=`` as in the YAML field)."""

    kind = "inputs"


class Consequent(_Variable):
    """An output variable (``no_fire=``, ``default=``, ``clip=`` as in the YAML fields)."""

    kind = "outputs"


@dataclass(frozen=True)
class Rule:
    """``if antecedent then consequent(s) [with weight]``.

    Parameters
    ----------
    antecedent : expression of ``variable[term]`` references
    consequent : TermRef or sequence of TermRef
    weight : float
        Rule weight in [0, 1].
    """

    antecedent: Condition
    consequent: TermRef | Sequence[TermRef]
    weight: float = 1.0

    @property
    def consequents(self) -> list[TermRef]:
        """The consequent references as a list."""
        if isinstance(self.consequent, TermRef):
            return [self.consequent]
        return list(self.consequent)

    def sentence(self) -> str:
        """The rule as the sentence the YAML form holds."""
        assignments = tuple(Assignment(r.variable.name, r.term, r.hedges) for r in self.consequents)
        return format_rule(_ParsedRule(self.antecedent.expr, assignments, weight=self.weight))


class ControlSystem:
    """A set of rules over the variables they mention, as a validated ruleset.

    Parameters
    ----------
    name : str
    rules : sequence of Rule
    variables : sequence of Antecedent or Consequent, optional
        Variables to include even if no rule mentions them (defaults: those the rules use).
    and_, or_, implication, aggregation : str, optional
        Operators (YAML ``operators``).
    defuzzifier : str
        Defuzzifier type; ``resolution`` for integral ones (default: the most points of a
        consequent's universe, if one was given as an array, else 100).
    """

    def __init__(
        self,
        name: str,
        rules: Sequence[Rule],
        *,
        variables: Sequence[_Variable] = (),
        description: str = "",
        and_: str = "min",
        or_: str = "max",
        implication: str = "min",
        aggregation: str | None = None,
        defuzzifier: str = "centroid",
        resolution: int | None = None,
    ) -> None:
        self.name = name
        self.rules = list(rules)
        self.variables = list(variables)
        self.description = description
        self.operators = {"and": and_, "or": or_, "implication": implication}
        if aggregation is not None:
            self.operators["aggregation"] = aggregation
        self.defuzzifier: dict[str, Any] = {"type": defuzzifier, "resolution": resolution}

    def to_data(self) -> dict[str, Any]:
        """The plain-data form (as YAML would hold it)."""
        variables = self._collect()
        defuzzifier = dict(self.defuzzifier)
        if defuzzifier["resolution"] is None:
            sampled = [v.points for v in variables if v.kind == "outputs" and v.points]
            defuzzifier["resolution"] = max(sampled, default=100)
        data: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "inputs": {},
            "outputs": {},
            "operators": self.operators,
            "defuzzifier": defuzzifier,
            "rules": {"list": [rule.sentence() for rule in self.rules]},
        }
        for var in variables:
            data[var.kind][var.name] = var.to_data()
        return data

    def _collect(self) -> list[_Variable]:
        seen: dict[str, _Variable] = {v.name: v for v in self.variables}
        for rule in self.rules:
            for var in rule.antecedent.variables + tuple(r.variable for r in rule.consequents):
                seen.setdefault(var.name, var)
        return list(seen.values())

    @property
    def ruleset(self) -> Ruleset:
        """The validated model (raises :class:`~fuzzyrled.errors.RulesetError` if invalid)."""
        from fuzzyrled.io.issues import issues_from_validation_error

        try:
            return Ruleset.model_validate(self.to_data())
        except pydantic.ValidationError as exc:
            issues = issues_from_validation_error(exc, None, model=Ruleset)
            raise RulesetError([Issue(i.message, (self.name, *i.path)) for i in issues]) from None

    def compile(self) -> Controller:
        """Compile the ruleset."""
        return compile(self.ruleset)
