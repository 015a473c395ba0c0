"""Rules: the syntax tree of a rule sentence, its canonical printer and queries over it.

A rule sentence reads ``if d is CL and e is not Z then F is RB with 0.5``;
:func:`fuzzyrled.rule_parser.parse_rule` turns it into a :class:`Rule` of the classes here
(the grammar is written down there), :func:`format_rule` writes one back.

``and`` binds tighter than ``or``; ``not`` before a proposition or a parenthesis is the logical
complement of what follows (:class:`Not`), while ``not`` after ``is`` is a hedge of that one
proposition (``Proposition.hedges``). Hedges apply from the one next to the term outwards
(``very not CL`` is very(not(CL))), as in fuzzylite. ``any`` ignores the membership and gives 1
(fuzzylite's ``Any``); as in fuzzylite, ``x is any`` needs no term (the term is then ``""``).
Keywords and hedge names are reserved (:data:`RESERVED`): no variable or term may be spelt like
one, in any case.

Weights
-------
A rule weight scales the firing strength, a consequent weight scales that consequent only, so the
effective weight of a consequent is their product. Weights are finite numbers in [0, 1].
"""

from __future__ import annotations

import math
import string
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import TypeAlias

from fuzzyrled.errors import expected_one_of

__all__ = [
    "HEDGES",
    "IDENT_CHARS",
    "IDENT_START",
    "KEYWORDS",
    "RESERVED",
    "And",
    "Assignment",
    "Expr",
    "Not",
    "Or",
    "Proposition",
    "Rule",
    "format_rule",
    "is_identifier",
    "literals",
    "propositions",
    "simple_conjunction",
    "variables",
]

HEDGES: tuple[str, ...] = ("not", "very", "somewhat", "extremely", "seldom", "any")
"""Hedge names, in the order error messages list them."""

KEYWORDS: frozenset[str] = frozenset({"if", "then", "and", "or", "not", "is", "with"})
"""Structural keywords; with :data:`HEDGES` they cannot name a variable or a term."""

RESERVED: frozenset[str] = KEYWORDS | frozenset(HEDGES)
"""Words no variable or term may be spelt like, compared in lower case."""

IDENT_START: frozenset[str] = frozenset(string.ascii_letters + "_")
"""Characters a name may start with."""

IDENT_CHARS: frozenset[str] = IDENT_START | frozenset(string.digits + ".")
"""Characters a name is made of."""


def is_identifier(name: str) -> bool:
    """Tell whether ``name`` can name a variable or a term in a rule sentence.

    Parameters
    ----------
    name : str
        Candidate name.

    Returns
    -------
    bool
        True when ``name`` matches ``[A-Za-z_][A-Za-z0-9_.]*`` and is not a keyword or a hedge
        (compared case-insensitively).

    Examples
    --------
    >>> is_identifier("CL"), is_identifier("x_1.a"), is_identifier("Then"), is_identifier("1x")
    (True, True, False, False)
    """
    return (
        bool(name)
        and name[0] in IDENT_START
        and all(c in IDENT_CHARS for c in name)
        and name.lower() not in RESERVED
    )


def _require_name(name: str, what: str) -> None:
    if not is_identifier(name):
        raise ValueError(
            f"{what} {name!r} is not a valid name (letters, digits, '_', '.'; not a keyword)"
        )


def _normal_hedges(hedges: Iterable[str]) -> tuple[str, ...]:
    out = tuple(h.lower() for h in hedges)
    for h in out:
        if h not in HEDGES:
            raise ValueError(expected_one_of("hedge", h, HEDGES))
    return out


def _weight_ok(weight: float, what: str) -> float:
    w = float(weight)
    if not (math.isfinite(w) and 0.0 <= w <= 1.0):
        raise ValueError(f"{what} must be a finite number in [0, 1], got {weight!r}")
    return w


@dataclass(frozen=True)
class Proposition:
    """``variable is [hedges] term`` in an antecedent.

    Attributes
    ----------
    variable : str
        Input variable name.
    term : str
        Term name; ``""`` only when the last hedge is ``any`` (``x is any``).
    hedges : tuple of str
        Hedges in reading order, lower case (``("very", "not")`` for ``very not CL``); the one
        written next to the term applies first.
    variable_offset, term_offset : int
        0-based character offsets of the names in the parsed sentence (not compared). For
        ``x is any`` the term offset is that of ``any``.

    Examples
    --------
    >>> Proposition("d", "CL", ("very",)) == Proposition("d", "CL", ("VERY",), variable_offset=3)
    True
    """

    variable: str
    term: str
    hedges: tuple[str, ...] = ()
    variable_offset: int = field(default=0, compare=False, kw_only=True)
    term_offset: int = field(default=0, compare=False, kw_only=True)

    def __post_init__(self) -> None:
        object.__setattr__(self, "hedges", _normal_hedges(self.hedges))
        _require_name(self.variable, "variable")
        if self.term or not (self.hedges and self.hedges[-1] == "any"):
            _require_name(self.term, "term")


@dataclass(frozen=True)
class Not:
    """Logical complement of an expression (prefix ``not``).

    Examples
    --------
    >>> format_rule(Rule(Not(Proposition("e", "Z")), (Assignment("F", "Z"),)))
    'if not e is Z then F is Z'
    """

    operand: Expr

    def __post_init__(self) -> None:
        if not isinstance(self.operand, (Proposition, Not, And, Or)):
            raise TypeError(f"operand of Not must be an expression, got {self.operand!r}")


def _flatten(kind: type[And] | type[Or], operands: Iterable[Expr]) -> tuple[Expr, ...]:
    flat: list[Expr] = []
    for op in operands:
        if isinstance(op, kind):
            flat.extend(op.operands)
        elif isinstance(op, (Proposition, Not, And, Or)):
            flat.append(op)
        else:
            raise TypeError(f"operand of {kind.__name__} must be an expression, got {op!r}")
    if len(flat) < 2:
        raise ValueError(f"{kind.__name__} needs at least 2 operands, got {len(flat)}")
    return tuple(flat)


@dataclass(frozen=True)
class And:
    """Conjunction of two or more expressions; nested conjunctions are flattened.

    Examples
    --------
    >>> a, b, c = (Proposition(v, "Z") for v in "abc")
    >>> And((And((a, b)), c)) == And((a, b, c))
    True
    """

    operands: tuple[Expr, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "operands", _flatten(And, self.operands))


@dataclass(frozen=True)
class Or:
    """Disjunction of two or more expressions; nested disjunctions are flattened.

    Examples
    --------
    >>> a, b = Proposition("a", "Z"), Proposition("b", "Z")
    >>> len(Or([a, b]).operands)
    2
    """

    operands: tuple[Expr, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "operands", _flatten(Or, self.operands))


Expr: TypeAlias = Proposition | Not | And | Or


def literals(expr: Expr, negated: bool = False) -> Iterator[tuple[Proposition, bool]]:
    """The propositions of an antecedent, each with whether an odd number of ``not`` encloses it.

    Examples
    --------
    >>> p, q = Proposition("a", "lo"), Proposition("b", "hi")
    >>> [(x.variable, n) for x, n in literals(And((p, Not(q))))]
    [('a', False), ('b', True)]
    """
    if isinstance(expr, Proposition):
        yield expr, negated
    elif isinstance(expr, Not):
        yield from literals(expr.operand, not negated)
    else:
        for operand in expr.operands:
            yield from literals(operand, negated)


@dataclass(frozen=True)
class Assignment:
    """``variable is [hedges] term [with weight]`` in a consequent.

    Attributes
    ----------
    variable : str
        Output variable name.
    term : str
        Output term name.
    hedges : tuple of str
        Hedges in reading order, lower case.
    weight : float
        Weight of this consequent in [0, 1] (multiplies the rule's firing strength).
    variable_offset, term_offset : int
        0-based character offsets of the names in the parsed sentence (not compared).

    Examples
    --------
    >>> Assignment("F", "RB", weight=0.5).weight
    0.5
    """

    variable: str
    term: str
    hedges: tuple[str, ...] = ()
    weight: float = field(default=1.0, kw_only=True)
    variable_offset: int = field(default=0, compare=False, kw_only=True)
    term_offset: int = field(default=0, compare=False, kw_only=True)

    def __post_init__(self) -> None:
        object.__setattr__(self, "hedges", _normal_hedges(self.hedges))
        object.__setattr__(self, "weight", _weight_ok(self.weight, "consequent weight"))
        _require_name(self.variable, "variable")
        _require_name(self.term, "term")


@dataclass(frozen=True)
class Rule:
    """A parsed rule: antecedent, consequents and weight.

    Attributes
    ----------
    antecedent : Expr
        Condition over the inputs.
    consequents : tuple of Assignment
        One or more output assignments.
    weight : float
        Rule weight in [0, 1] (multiplies the firing strength).
    text : str
        The sentence it was parsed from (not compared).

    Examples
    --------
    >>> from fuzzyrled.rule_parser import parse_rule
    >>> r = Rule(Proposition("d", "FL"), (Assignment("F", "LS"),), weight=0.5)
    >>> r == parse_rule("if d is FL then F is LS with 0.5")
    True
    """

    antecedent: Expr
    consequents: tuple[Assignment, ...]
    weight: float = field(default=1.0, kw_only=True)
    text: str = field(default="", compare=False, kw_only=True)

    def __post_init__(self) -> None:
        if not isinstance(self.antecedent, (Proposition, Not, And, Or)):
            raise TypeError(f"antecedent must be an expression, got {self.antecedent!r}")
        consequents = tuple(self.consequents)
        if not consequents or not all(isinstance(c, Assignment) for c in consequents):
            raise ValueError(f"a rule needs one or more Assignment consequents, got {consequents}")
        object.__setattr__(self, "consequents", consequents)
        object.__setattr__(self, "weight", _weight_ok(self.weight, "rule weight"))


# --------------------------------------------------------------------------- printer


def _format_number(value: float) -> str:
    s = repr(float(value))
    return s[:-2] if s.endswith(".0") else s


def _format_expr(expr: Expr) -> str:
    if isinstance(expr, Proposition):
        words = [expr.variable, "is", *expr.hedges] + ([expr.term] if expr.term else [])
        return " ".join(words)
    if isinstance(expr, Not):
        inner = _format_expr(expr.operand)
        return f"not ({inner})" if isinstance(expr.operand, (And, Or)) else f"not {inner}"
    if isinstance(expr, And):
        parts = (
            f"({_format_expr(op)})" if isinstance(op, Or) else _format_expr(op)
            for op in expr.operands
        )
        return " and ".join(parts)
    return " or ".join(_format_expr(op) for op in expr.operands)


def format_rule(rule: Rule) -> str:
    """Write a rule as its canonical sentence.

    Keywords and hedges are lower case, parentheses appear only where precedence needs them, and
    weights equal to 1 are left out. ``parse_rule(format_rule(r)) == r`` for every rule
    (:func:`fuzzyrled.rule_parser.parse_rule`).

    Parameters
    ----------
    rule : Rule
        The syntax tree.

    Returns
    -------
    str
        The sentence.

    Examples
    --------
    >>> from fuzzyrled.rule_parser import parse_rule
    >>> format_rule(parse_rule("IF (d IS L OR d IS CL) AND e IS Z THEN F IS RB WITH 0.50"))
    'if (d is L or d is CL) and e is Z then F is RB with 0.5'
    """
    parts = []
    last = len(rule.consequents) - 1
    for i, a in enumerate(rule.consequents):
        s = " ".join([a.variable, "is", *a.hedges, a.term])
        if a.weight != 1.0:
            s += f" with {_format_number(a.weight)}"
        if i == last and (rule.weight != 1.0 or a.weight != 1.0):
            s += f" with {_format_number(rule.weight)}"
        parts.append(s)
    return f"if {_format_expr(rule.antecedent)} then {' and '.join(parts)}"


# --------------------------------------------------------------------------- queries


def propositions(expr: Expr) -> Iterator[Proposition]:
    """Yield the propositions of an expression from left to right.

    Parameters
    ----------
    expr : Expr
        An antecedent or part of one.

    Yields
    ------
    Proposition
        Each proposition once, in reading order.

    Examples
    --------
    >>> from fuzzyrled.rule_parser import parse_rule
    >>> [p.variable for p in propositions(parse_rule("if a is X or not (b is Y) then F is Z")
    ...     .antecedent)]
    ['a', 'b']
    """
    stack: list[Expr] = [expr]
    while stack:
        node = stack.pop()
        if isinstance(node, Proposition):
            yield node
        elif isinstance(node, Not):
            stack.append(node.operand)
        else:
            stack.extend(reversed(node.operands))


def variables(rule: Rule) -> set[str]:
    """Names of every variable a rule mentions, inputs and outputs.

    Examples
    --------
    >>> from fuzzyrled.rule_parser import parse_rule
    >>> sorted(variables(parse_rule("if d is L and e is Z then F is LS")))
    ['F', 'd', 'e']
    """
    return {p.variable for p in propositions(rule.antecedent)} | {
        a.variable for a in rule.consequents
    }


def simple_conjunction(rule: Rule) -> dict[str, str] | None:
    """Variable -> term when the antecedent is a plain conjunction, else None.

    A plain conjunction is one un-hedged proposition, or an ``and`` of un-hedged propositions on
    distinct variables: the shape a rule table produces, which the engine evaluates by indexing.

    Parameters
    ----------
    rule : Rule
        A parsed rule.

    Returns
    -------
    dict of str to str or None
        The mapping in reading order, or None for any other antecedent (``or``, ``not``, hedges,
        a variable named twice).

    Examples
    --------
    >>> from fuzzyrled.rule_parser import parse_rule
    >>> simple_conjunction(parse_rule("if d is FL and e is BN then F is LS"))
    {'d': 'FL', 'e': 'BN'}
    >>> simple_conjunction(parse_rule("if d is FL or e is BN then F is LS")) is None
    True
    """
    ante = rule.antecedent
    operands = ante.operands if isinstance(ante, And) else (ante,)
    props = [p for p in operands if isinstance(p, Proposition) and not p.hedges]
    if len(props) < len(operands):
        return None
    mapping = {p.variable: p.term for p in props}
    return mapping if len(mapping) == len(props) else None
