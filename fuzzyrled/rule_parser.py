"""Rule sentences to syntax trees: a tokenizer and a recursive-descent parser.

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

What the parts mean (precedence, hedges, ``any``) is told in :mod:`fuzzyrled.rules`, whose
classes the parser builds.

Weights
-------
A ``with`` right after a consequent that is followed by ``and`` is the weight of that consequent.
The final ``with`` of the sentence is the weight of the whole rule. To give the *last* consequent a
weight of its own, write both: ``then F is Z with 0.5 with 0.8`` (consequent 0.5, rule 0.8).
pyfuzzylite 8 reads the first ``with`` after ``then`` as the rule weight and knows no
per-consequent weight: a sentence with one trailing ``with`` means the same in both.

Nothing here calls ``eval``; every mistake raises :class:`~fuzzyrled.errors.RuleSyntaxError` with
the 0-based character offset of the offending token.
"""

from __future__ import annotations

import difflib
import math
import string
from typing import Literal, NamedTuple

from fuzzyrled.errors import RuleSyntaxError, expected_one_of
from fuzzyrled.rules import (
    HEDGES,
    IDENT_CHARS,
    IDENT_START,
    RESERVED,
    And,
    Assignment,
    Expr,
    Not,
    Or,
    Proposition,
    Rule,
)

__all__ = ["MAX_DEPTH", "parse_rule"]

MAX_DEPTH = 100
"""Deepest nesting of ``not`` and parentheses a sentence may have."""

_DIGITS = frozenset(string.digits)
_NON_FINITE = frozenset({"nan", "inf", "infinity"})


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
        return low if self.kind == "word" and low in RESERVED else None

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
            stop = _scan(text, end, IDENT_CHARS | {"+", "-"})
            raise RuleSyntaxError(f"malformed number '{text[start:stop]}'", text, start)
        end = after
    if end < len(text) and text[end] in IDENT_CHARS:
        stop = _scan(text, end, IDENT_CHARS | {"+", "-"})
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
        elif c in IDENT_START:
            end, kind = _scan(text, i + 1, IDENT_CHARS), "word"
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
