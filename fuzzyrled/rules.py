"""Rule sentences: a tokenizer, a recursive-descent parser, a canonical printer and name checks.

A rule sentence reads ``if d is CL and e is not Z then F is RB with 0.5``. The grammar
(keywords and hedges case-insensitive, identifiers case-sensitive and made of
``[A-Za-z_][A-Za-z0-9_.]*``)::

    rule        := 'if' or_expr 'then' consequent ('and' consequent)* ('with' NUMBER)?
    or_expr     := and_expr ('or' and_expr)*
    and_expr    := unary ('and' unary)*
    unary       := 'not' unary | '(' or_expr ')' | proposition
    proposition := IDENT 'is' hedge* IDENT         # the term may be left out after 'any'
    consequent  := IDENT 'is' hedge* IDENT ('with' NUMBER)?
    hedge       := 'not' | 'very' | 'somewhat' | 'extremely' | 'seldom' | 'any'

``and`` binds tighter than ``or``; ``not`` before a proposition or a parenthesis is the logical
complement of what follows (:class:`Not`), while ``not`` after ``is`` is a hedge of that one
proposition (``Proposition.hedges``). Hedges apply from the one next to the term outwards
(``very not CL`` is very(not(CL))), as in fuzzylite. ``any`` ignores the membership and gives 1
(fuzzylite's ``Any``); as in fuzzylite, ``x is any`` needs no term (the term is then ``""``).
Keywords and hedge names are reserved: no variable or term may be spelt like one, in any case.

Weights
-------
A ``with`` right after a consequent that is followed by ``and`` is the weight of that consequent.
The final ``with`` of the sentence is the weight of the whole rule. To give the *last* consequent a
weight of its own, write both: ``then F is Z with 0.5 with 0.8`` (consequent 0.5, rule 0.8). The
rule weight scales the firing strength, a consequent weight scales that consequent only, so the
effective weight of a consequent is their product. pyfuzzylite 8 reads the first ``with`` after
``then`` as the rule weight and knows no per-consequent weight: a sentence with one trailing
``with`` means the same in both. Weights are finite numbers in [0, 1].

Nothing here calls ``eval``; every mistake raises :class:`~fuzzyrled.errors.RuleSyntaxError` with
the 0-based character offset of the offending token.
"""

from __future__ import annotations

import difflib
import math
import string
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal, NamedTuple, TypeAlias

from fuzzyrled.errors import RuleSyntaxError, expected_one_of

__all__ = [
    "HEDGES",
    "KEYWORDS",
    "And",
    "Assignment",
    "Expr",
    "Not",
    "Or",
    "Proposition",
    "Rule",
    "check_names",
    "format_rule",
    "is_identifier",
    "parse_rule",
    "propositions",
    "simple_conjunction",
    "variables",
]

HEDGES: tuple[str, ...] = ("not", "very", "somewhat", "extremely", "seldom", "any")
"""Hedge names, in the order error messages list them."""

KEYWORDS: frozenset[str] = frozenset({"if", "then", "and", "or", "not", "is", "with"})
"""Structural keywords; with :data:`HEDGES` they cannot name a variable or a term."""

MAX_DEPTH = 100
"""Deepest nesting of ``not`` and parentheses a sentence may have."""

_RESERVED = KEYWORDS | frozenset(HEDGES)
_IDENT_START = frozenset(string.ascii_letters + "_")
_IDENT_CHARS = _IDENT_START | frozenset(string.digits + ".")
_DIGITS = frozenset(string.digits)
_NON_FINITE = frozenset({"nan", "inf", "infinity"})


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
        and name[0] in _IDENT_START
        and all(c in _IDENT_CHARS for c in name)
        and name.lower() not in _RESERVED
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


# --------------------------------------------------------------------------- tokenizer

_Kind = Literal["word", "number", "(", ")", "end"]


class _Token(NamedTuple):  # a tuple: cheaper to define than a dataclass (start-up time)
    kind: _Kind
    text: str
    offset: int

    @property
    def keyword(self) -> str | None:
        """Lower-case keyword or hedge this word spells, else None."""
        low = self.text.lower()
        return low if self.kind == "word" and low in _RESERVED else None

    @property
    def is_name(self) -> bool:
        """Whether this token can name a variable or a term."""
        return self.kind == "word" and self.keyword is None

    def describe(self) -> str:
        """Show the token as an error message quotes it."""
        return "end of text" if self.kind == "end" else f"'{self.text}'"


def _scan(text: str, i: int, chars: frozenset[str]) -> int:
    while i < len(text) and text[i] in chars:
        i += 1
    return i


def _scan_number(text: str, start: int) -> int:
    """Return the end of the number starting at ``start`` (sign, digits, fraction, exponent)."""
    i = start + 1 if text[start] in "+-" else start
    end = _scan(text, i, _DIGITS)
    if end < len(text) and text[end] == ".":
        end = _scan(text, end + 1, _DIGITS)
    if not any(c in _DIGITS for c in text[i:end]):
        raise RuleSyntaxError(f"unexpected character {text[start]!r}", text, start)
    if end < len(text) and text[end] in "eE":
        exp = end + 1
        if exp < len(text) and text[exp] in "+-":
            exp += 1
        after = _scan(text, exp, _DIGITS)
        if after == exp:
            stop = _scan(text, end, _IDENT_CHARS | {"+", "-"})
            raise RuleSyntaxError(f"malformed number '{text[start:stop]}'", text, start)
        end = after
    if end < len(text) and text[end] in _IDENT_CHARS:
        stop = _scan(text, end, _IDENT_CHARS | {"+", "-"})
        raise RuleSyntaxError(f"malformed number '{text[start:stop]}'", text, start)
    return end


def _tokenize(text: str) -> list[_Token]:
    tokens: list[_Token] = []
    i = 0
    while i < len(text):
        c = text[i]
        if c.isspace():
            i += 1
            continue
        if c in "()":
            end, kind = i + 1, c
        elif c in _IDENT_START:
            end, kind = _scan(text, i + 1, _IDENT_CHARS), "word"
        elif c in _DIGITS or c in "+-.":
            end, kind = _scan_number(text, i), "number"
        else:
            raise RuleSyntaxError(f"unexpected character {c!r}", text, i)
        tokens.append(_Token(kind, text[i:end], i))  # type: ignore[arg-type]
        i = end
    tokens.append(_Token("end", "", len(text.rstrip())))
    return tokens


# --------------------------------------------------------------------------- parser


class _Parser:
    """Recursive descent over the token list; one instance per sentence."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = _tokenize(text)
        self.pos = 0
        self.depth = 0

    def peek(self, ahead: int = 0) -> _Token:
        return self.tokens[min(self.pos + ahead, len(self.tokens) - 1)]

    def advance(self) -> _Token:
        tok = self.peek()
        self.pos = min(self.pos + 1, len(self.tokens) - 1)
        return tok

    def error(self, message: str, offset: int) -> RuleSyntaxError:
        return RuleSyntaxError(message, self.text, offset)

    def rule(self) -> Rule:
        if not self.text.strip():
            raise self.error("empty rule: expected 'if <antecedent> then <consequent>'", 0)
        tok = self.peek()
        if tok.keyword != "if":
            raise self.error(
                f"expected 'if' at the start of the rule, got {tok.describe()}", tok.offset
            )
        self.advance()
        antecedent = self.or_expr()
        tok = self.peek()
        if tok.kind == ")":
            raise self.error("unbalanced parenthesis: ')' without a matching '('", tok.offset)
        if tok.keyword != "then":
            raise self.error(f"expected 'then' (or 'and', 'or'), got {tok.describe()}", tok.offset)
        self.advance()
        consequents, weight = self.consequents()
        return Rule(antecedent, consequents, weight=weight, text=self.text)

    def or_expr(self) -> Expr:
        operands = [self.and_expr()]
        while self.peek().keyword == "or":
            self.advance()
            operands.append(self.and_expr())
        return operands[0] if len(operands) == 1 else Or(tuple(operands))

    def and_expr(self) -> Expr:
        operands = [self.unary()]
        while self.peek().keyword == "and":
            self.advance()
            operands.append(self.unary())
        return operands[0] if len(operands) == 1 else And(tuple(operands))

    def unary(self) -> Expr:
        tok = self.peek()
        if tok.keyword != "not" and tok.kind != "(":
            return self.proposition()
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.error(
                f"expression nested too deeply (more than {MAX_DEPTH} levels of "
                "'not' and parentheses)",
                tok.offset,
            )
        self.advance()
        expr: Expr
        if tok.kind == "(":
            expr = self.or_expr()
            close = self.peek()
            if close.kind != ")":
                raise self.error(
                    "unbalanced parenthesis: '(' is not closed (expected ')', got "
                    f"{close.describe()})",
                    tok.offset,
                )
            self.advance()
        else:
            expr = Not(self.unary())
        self.depth -= 1
        return expr

    def name(self, what: str) -> _Token:
        tok = self.peek()
        if tok.is_name:
            return self.advance()
        if tok.kind == "end":
            raise self.error(f"expected {what}, got end of text", tok.offset)
        raise self.error(f"unexpected {tok.describe()}, expected {what}", tok.offset)

    def head(self, what: str, *, alone_any: bool) -> tuple[_Token, tuple[str, ...], _Token, str]:
        """Parse ``IDENT 'is' hedge* IDENT``: variable token, hedges, term token, term text."""
        var = self.name(what)
        tok = self.peek()
        if tok.keyword != "is":
            raise self.error(
                f"expected 'is' after variable '{var.text}', got {tok.describe()}", tok.offset
            )
        self.advance()
        hedges: list[str] = []
        while self.peek().keyword in HEDGES:
            hedges.append(self.advance().text.lower())
        term = self.peek()
        if term.is_name:
            self.advance()
            if self.misspelt_hedge(term, in_antecedent=alone_any):
                raise self.error(expected_one_of("hedge", term.text, HEDGES), term.offset)
            return var, tuple(hedges), term, term.text
        if alone_any and hedges and hedges[-1] == "any":
            return var, tuple(hedges), self.tokens[self.pos - 1], ""
        after = f"hedge '{hedges[-1]}'" if hedges else "'is'"
        raise self.error(f"expected a term name after {after}, got {term.describe()}", term.offset)

    def misspelt_hedge(self, word: _Token, *, in_antecedent: bool) -> bool:
        """Tell whether ``word``, read as a term but followed by a name, is an unknown hedge.

        Not when the name starts a proposition (``... is CL e is Z``: a missing connective), nor
        when it ends a consequent and ``word`` looks like no hedge (``F is Z junk``: trailing
        junk).
        """
        after = self.peek(1)
        if not self.peek().is_name or after.keyword == "is":
            return False
        looks_like = bool(difflib.get_close_matches(word.text.lower(), HEDGES, n=1, cutoff=0.6))
        return in_antecedent or after.kind != "end" or looks_like

    def proposition(self) -> Proposition:
        var, hedges, term, text = self.head("a variable name", alone_any=True)
        return Proposition(
            var.text, text, hedges, variable_offset=var.offset, term_offset=term.offset
        )

    def number(self) -> _Token:
        """Consume ``'with' NUMBER`` and return the number token (not yet range-checked)."""
        self.advance()
        tok = self.peek()
        if tok.kind == "number":
            return self.advance()
        if tok.kind == "word" and tok.text.lower() in _NON_FINITE:
            raise self.error(f"weight must be a finite number, got '{tok.text}'", tok.offset)
        raise self.error(f"expected a number after 'with', got {tok.describe()}", tok.offset)

    def weight(self, tok: _Token, what: str) -> float:
        value = float(tok.text)
        if not math.isfinite(value):
            raise self.error(f"{what} must be a finite number, got {tok.text}", tok.offset)
        if not 0.0 <= value <= 1.0:
            raise self.error(f"{what} must be in [0, 1], got {tok.text}", tok.offset)
        return value

    def consequents(self) -> tuple[tuple[Assignment, ...], float]:
        out: list[Assignment] = []
        while True:
            var, hedges, term, _ = self.head("an output variable", alone_any=False)
            own, rule_w = 1.0, None
            if self.peek().keyword == "with":
                first = self.number()
                if self.peek().keyword in ("and", "with"):
                    own = self.weight(first, f"weight of consequent '{var.text}'")
                    if self.peek().keyword == "with":
                        rule_w = self.weight(self.number(), "rule weight")
                else:
                    rule_w = self.weight(first, "rule weight")
            out.append(
                Assignment(
                    var.text,
                    term.text,
                    hedges,
                    weight=own,
                    variable_offset=var.offset,
                    term_offset=term.offset,
                )
            )
            if rule_w is None and self.peek().keyword == "and":
                self.advance()
                continue
            self.end(after_weight=rule_w is not None)
            return tuple(out), 1.0 if rule_w is None else rule_w

    def end(self, *, after_weight: bool) -> None:
        tok = self.peek()
        if tok.kind == "end":
            return
        if tok.keyword == "or":
            message = "unexpected 'or' in the consequent; consequents are joined with 'and'"
        elif after_weight:
            message = f"unexpected {tok.describe()} after the rule weight, expected end of text"
        else:
            message = (
                f"unexpected {tok.describe()} after the consequent, expected 'and', "
                "'with' or end of text"
            )
        raise self.error(message, tok.offset)


def parse_rule(text: str) -> Rule:
    """Parse one rule sentence.

    Parameters
    ----------
    text : str
        The sentence, e.g. ``"if d is CL and e is not Z then F is RB with 0.5"``.

    Returns
    -------
    Rule
        Its syntax tree; ``Rule.text`` is ``text`` and the offsets of every name point into it.

    Raises
    ------
    RuleSyntaxError
        On any malformed sentence, with the 0-based offset of the offending token.

    Examples
    --------
    >>> r = parse_rule("if d is CL and e is not Z then F is RB with 0.5")
    >>> [(p.variable, p.hedges, p.term) for p in r.antecedent.operands]
    [('d', (), 'CL'), ('e', ('not',), 'Z')]
    >>> r.weight, r.consequents[0].term
    (0.5, 'RB')
    """
    return _Parser(text).rule()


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
    weights equal to 1 are left out. ``parse_rule(format_rule(r)) == r`` for every rule.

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
    >>> sorted(variables(parse_rule("if d is L and e is Z then F is LS")))
    ['F', 'd', 'e']
    """
    return {p.variable for p in propositions(rule.antecedent)} | {
        a.variable for a in rule.consequents
    }


def _unknown(kind: str, name: str, choices: Sequence[str]) -> str:
    if not choices:
        return f"unknown {kind} '{name}' (there are none)"
    return expected_one_of(kind, name, choices)


def _check_proposition(
    p: Proposition, inputs: Mapping[str, Sequence[str]], outputs: Mapping[str, Sequence[str]]
) -> list[tuple[int, str]]:
    if p.variable in inputs:
        terms = list(inputs[p.variable])
        if p.term and p.term not in terms:
            return [(p.term_offset, _unknown(f"term of input '{p.variable}'", p.term, terms))]
        return []
    if p.variable in outputs:
        return [
            (
                p.variable_offset,
                f"output variable '{p.variable}' used in the antecedent "
                f"(expected one of the inputs {', '.join(inputs)})",
            )
        ]
    return [(p.variable_offset, _unknown("input variable", p.variable, list(inputs)))]


def _check_assignment(
    a: Assignment, inputs: Mapping[str, Sequence[str]], outputs: Mapping[str, Sequence[str]]
) -> list[tuple[int, str]]:
    if a.variable in outputs:
        terms = list(outputs[a.variable])
        if a.term not in terms:
            return [(a.term_offset, _unknown(f"term of output '{a.variable}'", a.term, terms))]
        return []
    if a.variable in inputs:
        return [
            (
                a.variable_offset,
                f"input variable '{a.variable}' assigned in the consequent "
                f"(expected one of the outputs {', '.join(outputs)})",
            )
        ]
    return [(a.variable_offset, _unknown("output variable", a.variable, list(outputs)))]


def check_names(
    rule: Rule, inputs: Mapping[str, Sequence[str]], outputs: Mapping[str, Sequence[str]]
) -> list[tuple[int, str]]:
    """Find every name in a rule that the variables do not define.

    Parameters
    ----------
    rule : Rule
        A parsed rule (offsets point into ``rule.text``).
    inputs, outputs : mapping of str to sequence of str
        Variable name -> its term names, in the order messages should list them.

    Returns
    -------
    list of (int, str)
        ``(offset, message)`` per problem, in reading order: unknown input or output variables,
        unknown terms, an output in the antecedent, an input in a consequent, an output assigned
        twice. Empty when the rule is consistent.

    Examples
    --------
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
