"""Arithmetic formulas of ``function`` terms: a safe parser and a vectorised evaluator.

A formula is the body of fuzzylite's ``Function`` term, e.g. ``sin(x) / x`` or
``lt(x, 0.333) * x / 0.333 + eq(x, 0.333)``. It is parsed into a small tree of whitelisted
operations and evaluated with numpy over whole arrays; nothing is ever passed to ``eval``.

Grammar (lowest precedence first; as fuzzylite's ``FunctionFactory``)::

    expr    := and_expr ('or' and_expr)*
    and_expr:= sum ('and' sum)*
    sum     := product (('+' | '-') product)*
    product := unary (('*' | '/' | '%') unary)*
    unary   := ('-' | '+' | '!' | '~') unary | power
    power   := atom (('^' | '**') unary)?            # right-associative
    atom    := NUMBER | NAME | NAME '(' [expr (',' expr)*] ')' | '(' expr ')'

Functions: the comparisons ``gt ge eq neq le lt`` (1 or 0, NaN equal to NaN as in fuzzylite),
``min max pow atan2 fmod`` (two arguments), ``pi`` (none) and the one-argument ``acos asin atan
ceil cos cosh exp abs fabs floor log log10 log1p round sin sinh sqrt tan tanh acosh asinh atanh``.
Any other name is a variable, bound at evaluation time (``x`` for the point of a membership
function, or the name of an input or output variable).
"""

from __future__ import annotations

import string
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Final

from fuzzyrled.errors import RuleSyntaxError, expected_one_of

if TYPE_CHECKING:
    from fuzzyrled.types import FloatArray

    Unary = Callable[[FloatArray], FloatArray]
    Binary = Callable[[FloatArray, FloatArray], FloatArray]

__all__ = ["FUNCTIONS", "Formula", "parse_formula"]

MAX_DEPTH: Final[int] = 40
"""Deepest nesting of parentheses, calls and unary operators a formula may have."""

MAX_LENGTH: Final[int] = 10_000
"""Longest formula text accepted."""


def _as_float(ufunc: str) -> Callable[..., FloatArray]:
    """The numpy function ``ufunc`` (e.g. a comparison) with its result as floats (1.0 / 0.0)."""

    def wrapped(*args: FloatArray) -> FloatArray:
        import numpy as np

        return np.asarray(getattr(np, ufunc)(*args), dtype=float)

    return wrapped


def _eq(a: FloatArray, b: FloatArray) -> FloatArray:
    import numpy as np

    return np.asarray(np.isclose(a, b, rtol=0.0, atol=0.0, equal_nan=True), dtype=float)


def _neq(a: FloatArray, b: FloatArray) -> FloatArray:
    return 1.0 - _eq(a, b)


def _ge(a: FloatArray, b: FloatArray) -> FloatArray:
    import numpy as np

    return np.maximum(np.asarray(a >= b, dtype=float), _eq(a, b))


def _le(a: FloatArray, b: FloatArray) -> FloatArray:
    import numpy as np

    return np.maximum(np.asarray(a <= b, dtype=float), _eq(a, b))


# The operations by name. A string is the name of a numpy function, looked up when a formula is
# evaluated (parsing needs only the names, and does not import numpy); a callable is our own.
_UNARY: Final[dict[str, str]] = {
    "acos": "arccos",
    "asin": "arcsin",
    "atan": "arctan",
    "ceil": "ceil",
    "cos": "cos",
    "cosh": "cosh",
    "exp": "exp",
    "abs": "fabs",
    "fabs": "fabs",
    "floor": "floor",
    "log": "log",
    "log10": "log10",
    "log1p": "log1p",
    "round": "round",
    "sin": "sin",
    "sinh": "sinh",
    "sqrt": "sqrt",
    "tan": "tan",
    "tanh": "tanh",
    "acosh": "arccosh",
    "asinh": "arcsinh",
    "atanh": "arctanh",
}
_BINARY_FUNCTIONS: Final[dict[str, str | Binary]] = {
    "gt": _as_float("greater"),
    "ge": _ge,
    "eq": _eq,
    "neq": _neq,
    "le": _le,
    "lt": _as_float("less"),
    "min": "minimum",
    "max": "maximum",
    "pow": "float_power",
    "atan2": "arctan2",
    "fmod": "fmod",
}
_OPERATORS: Final[dict[str, str | Binary]] = {
    "+": "add",
    "-": "subtract",
    "*": "multiply",
    "/": "true_divide",
    "%": "remainder",
    "^": "float_power",
    "**": "float_power",
    "and": _as_float("logical_and"),
    "or": _as_float("logical_or"),
}
_PREFIX: Final[dict[str, str | Unary]] = {
    "-": "negative",
    "+": "positive",
    "~": "negative",
    "!": _as_float("logical_not"),
}


def _operation(
    table: Mapping[str, str | Callable[..., FloatArray]], key: str
) -> Callable[..., FloatArray]:
    """The function ``table[key]`` (a numpy function named by a string is looked up)."""
    import numpy as np

    op = table[key]
    fn: Callable[..., FloatArray] = getattr(np, op) if isinstance(op, str) else op
    return fn


FUNCTIONS: Final[tuple[str, ...]] = ("pi", *_UNARY, *_BINARY_FUNCTIONS)
"""Every function name a formula may call."""

# A node: ("num", value) | ("var", name) | ("call", name, args) | ("op", symbol, left, right)
# | ("prefix", symbol, operand)
Node = tuple[object, ...]

_NAME_START = frozenset(string.ascii_letters + "_")
_NAME_CHARS = _NAME_START | frozenset(string.digits + ".")
_SYMBOLS = ("**", "+", "-", "*", "/", "%", "^", "!", "~", "(", ")", ",")


@dataclass(frozen=True)
class _Token:
    kind: str  # "num", "name", "sym", "end"
    text: str
    offset: int


def _number_end(text: str, i: int) -> int:
    j = i
    while j < len(text) and (text[j].isdigit() or text[j] == "."):
        j += 1
    if j < len(text) and text[j] in "eE":
        k = j + 1
        if k < len(text) and text[k] in "+-":
            k += 1
        if k < len(text) and text[k].isdigit():
            j = k
            while j < len(text) and text[j].isdigit():
                j += 1
    return j


def _tokens(text: str) -> Iterator[_Token]:
    i = 0
    while i < len(text):
        c = text[i]
        if c.isspace():
            i += 1
        elif c.isdigit() or (c == "." and i + 1 < len(text) and text[i + 1].isdigit()):
            j = _number_end(text, i)
            try:
                float(text[i:j])
            except ValueError:
                raise RuleSyntaxError(f"malformed number '{text[i:j]}'", text, i) from None
            yield _Token("num", text[i:j], i)
            i = j
        elif c in _NAME_START:
            j = i + 1
            while j < len(text) and text[j] in _NAME_CHARS:
                j += 1
            yield _Token("name", text[i:j], i)
            i = j
        else:
            symbol = next((s for s in _SYMBOLS if text.startswith(s, i)), None)
            if symbol is None:
                raise RuleSyntaxError(f"unexpected character {c!r} in formula", text, i)
            yield _Token("sym", symbol, i)
            i += len(symbol)
    yield _Token("end", "", len(text))


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = list(_tokens(text))
        self.pos = 0
        self.depth = 0

    def peek(self) -> _Token:
        return self.tokens[self.pos]

    def take(self) -> _Token:
        tok = self.tokens[self.pos]
        self.pos = min(self.pos + 1, len(self.tokens) - 1)
        return tok

    def error(self, message: str, tok: _Token) -> RuleSyntaxError:
        return RuleSyntaxError(message, self.text, tok.offset)

    def is_(self, *texts: str) -> bool:
        tok = self.peek()
        return tok.kind in ("sym", "name") and tok.text in texts

    def binary(self, operators: tuple[str, ...], operand: Callable[[], Node]) -> Node:
        node = operand()
        while self.is_(*operators):
            symbol = self.take().text
            node = ("op", symbol, node, operand())
        return node

    def expr(self) -> Node:
        return self.binary(("or",), lambda: self.binary(("and",), self.sum))

    def sum(self) -> Node:
        return self.binary(("+", "-"), lambda: self.binary(("*", "/", "%"), self.unary))

    def deeper(self, tok: _Token) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.error(f"formula nested too deeply (more than {MAX_DEPTH} levels)", tok)

    def unary(self) -> Node:
        tok = self.peek()
        if tok.kind == "sym" and tok.text in _PREFIX:
            self.deeper(self.take())
            node: Node = ("prefix", tok.text, self.unary())
            self.depth -= 1
            return node
        base = self.atom()
        if self.is_("^", "**"):
            symbol = self.take().text
            self.deeper(tok)
            base = ("op", symbol, base, self.unary())
            self.depth -= 1
        return base

    def atom(self) -> Node:
        tok = self.take()
        if tok.kind == "num":
            return ("num", float(tok.text))
        if tok.kind == "name" and tok.text not in ("and", "or"):
            if self.is_("("):
                return self.call(tok)
            if tok.text in FUNCTIONS and tok.text != "pi":
                raise self.error(f"function '{tok.text}' needs arguments in parentheses", tok)
            return ("call", "pi", ()) if tok.text == "pi" else ("var", tok.text)
        if tok.kind == "sym" and tok.text == "(":
            self.deeper(tok)
            node = self.expr()
            self.close(tok)
            self.depth -= 1
            return node
        found = "end of formula" if tok.kind == "end" else f"'{tok.text}'"
        raise self.error(f"expected a number, a name or '(', got {found}", tok)

    def close(self, opening: _Token) -> None:
        tok = self.peek()
        if not self.is_(")"):
            found = "end of formula" if tok.kind == "end" else f"'{tok.text}'"
            raise self.error(f"expected ')' to close the '(' at {opening.offset}, got {found}", tok)
        self.take()

    def call(self, name: _Token) -> Node:
        if name.text not in FUNCTIONS:
            raise self.error(expected_one_of("function", name.text, FUNCTIONS), name)
        opening = self.take()
        self.deeper(opening)
        args: list[Node] = []
        if not self.is_(")"):
            args.append(self.expr())
            while self.is_(","):
                self.take()
                args.append(self.expr())
        self.close(opening)
        self.depth -= 1
        wanted = 0 if name.text == "pi" else 1 if name.text in _UNARY else 2
        if len(args) != wanted:
            raise self.error(
                f"function '{name.text}' takes {wanted} argument(s), got {len(args)}", name
            )
        return ("call", name.text, tuple(args))


def parse_formula(text: str) -> Formula:
    """Parse a formula.

    Parameters
    ----------
    text : str
        The formula, e.g. ``"sin(x) / x"``.

    Returns
    -------
    Formula

    Raises
    ------
    fuzzyrled.errors.RuleSyntaxError
        For a malformed formula, with the 0-based offset of the problem.

    Examples
    --------
    >>> import numpy as np
    >>> f = parse_formula("2 * x ^ 2 + max(x, y)")
    >>> sorted(f.variables)
    ['x', 'y']
    >>> f.evaluate({"x": np.array([1.0, 2.0]), "y": np.array([5.0, 0.0])})
    array([ 7., 10.])
    """
    if len(text) > MAX_LENGTH:
        raise RuleSyntaxError(f"formula longer than {MAX_LENGTH} characters", text[:80], 0)
    parser = _Parser(text)
    if parser.peek().kind == "end":
        raise RuleSyntaxError("empty formula", text, 0)
    tree = parser.expr()
    tok = parser.peek()
    if tok.kind != "end":
        raise parser.error(f"unexpected '{tok.text}' after the end of the formula", tok)
    return Formula(text, tree)


def _names(node: Node) -> Iterator[str]:
    stack = [node]
    while stack:
        n = stack.pop()
        if n[0] == "var":
            yield str(n[1])
        elif n[0] == "call":
            stack.extend(n[2])  # type: ignore[arg-type]
        elif n[0] == "op":
            stack.extend((n[2], n[3]))  # type: ignore[arg-type]
        elif n[0] == "prefix":
            stack.append(n[2])  # type: ignore[arg-type]


@dataclass(frozen=True)
class Formula:
    """A parsed formula.

    Attributes
    ----------
    text : str
        The source text.
    tree : tuple
        The syntax tree (nested tuples of whitelisted operations).
    """

    text: str
    tree: Node

    @property
    def variables(self) -> frozenset[str]:
        """The names the formula reads."""
        return frozenset(_names(self.tree))

    def evaluate(self, env: Mapping[str, FloatArray]) -> FloatArray:
        """Evaluate over arrays.

        Parameters
        ----------
        env : mapping of str to ndarray
            A value (array, all broadcastable together) for every name in :attr:`variables`.

        Returns
        -------
        ndarray
            The broadcast result (NaN or infinities where the arithmetic gives them; no warnings).

        Raises
        ------
        KeyError
            For a variable missing from ``env``.
        """
        import numpy as np

        with np.errstate(all="ignore"):
            return np.asarray(_evaluate(self.tree, env), dtype=float)


def _evaluate(node: Node, env: Mapping[str, FloatArray]) -> FloatArray:
    import numpy as np

    kind = node[0]
    if kind == "num":
        return np.asarray(node[1], dtype=float)
    if kind == "var":
        return np.asarray(env[str(node[1])], dtype=float)
    if kind == "prefix":
        operand = _evaluate(node[2], env)  # type: ignore[arg-type]
        return _operation(_PREFIX, str(node[1]))(operand)
    if kind == "op":
        left = _evaluate(node[2], env)  # type: ignore[arg-type]
        right = _evaluate(node[3], env)  # type: ignore[arg-type]
        return _operation(_OPERATORS, str(node[1]))(left, right)
    name = str(node[1])
    args = [_evaluate(a, env) for a in node[2]]  # type: ignore[attr-defined]
    if name == "pi":
        return np.asarray(np.pi)
    if name in _UNARY:
        return _operation(_UNARY, name)(args[0])
    return _operation(_BINARY_FUNCTIONS, name)(args[0], args[1])
