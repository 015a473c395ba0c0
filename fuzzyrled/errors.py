"""Error types that carry the location of a user's mistake.

Every problem a user can cause is reported as an :class:`Issue`: the file, line and column it
comes from (when known), the path of the field inside the document (``rules.table.cells.SN[2]``),
a message that says what was expected and what was found, and the offending value. A
:class:`RulesetError` carries all the issues found in one pass, so a user fixes a file in one go.
"""

from __future__ import annotations

import difflib
import reprlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

PathPart = str | int
Path = tuple[PathPart, ...]


def format_path(path: Sequence[PathPart]) -> str:
    """Render a field path the way a user reads it.

    Parameters
    ----------
    path : sequence of str or int
        Mapping keys (str) and list indices (int), outermost first.

    Returns
    -------
    str
        Keys joined by dots, indices in brackets.

    Examples
    --------
    >>> format_path(("rules", "table", "cells", "SN", 2))
    'rules.table.cells.SN[2]'
    """
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def suggest(name: str, choices: Iterable[str]) -> str:
    """Return a ``"; did you mean 'X'?"`` suffix for the closest valid name, or ``""``.

    Examples
    --------
    >>> suggest("CLL", ["FL", "L", "CL"])
    "; did you mean 'CL'?"
    """
    pool = [str(c) for c in choices]
    close = difflib.get_close_matches(name, pool, n=1, cutoff=0.5)
    if not close:
        lowered = {c.lower(): c for c in pool}
        if name.lower() in lowered:
            close = [lowered[name.lower()]]
    return f"; did you mean '{close[0]}'?" if close else ""


def short_repr(value: Any, limit: int = 60) -> str:
    """``repr`` of a value, cut to ``limit`` characters and three levels of nesting.

    Examples
    --------
    >>> short_repr({"a": [1, [2, [3, [4]]]]})
    "{'a': [1, [2, [...]]]}"
    """
    shortener = reprlib.Repr()
    shortener.maxlevel, shortener.maxstring, shortener.maxother = 3, limit, limit
    text = shortener.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def expected_one_of(kind: str, name: str, choices: Sequence[str], limit: int = 12) -> str:
    """Message for an unknown name: what it is, the valid names and the nearest one.

    Examples
    --------
    >>> expected_one_of("term of input 'd'", "CLL", ["FL", "CL"])
    "unknown term of input 'd' 'CLL' (expected one of FL, CL; did you mean 'CL'?)"
    """
    shown = ", ".join(choices[:limit]) + (", ..." if len(choices) > limit else "")
    return f"unknown {kind} '{name}' (expected one of {shown}{suggest(name, choices)})"


@dataclass(frozen=True)
class Issue:
    """One problem found in a user's input.

    Attributes
    ----------
    message : str
        What was expected and what was found.
    path : tuple of str or int
        Field path inside the document, outermost first; empty for the whole document.
    file : str or None
        File name, when the input came from a file.
    line, column : int or None
        1-based position in the file, when known.
    value : Any
        The offending value, when there is one.
    """

    message: str
    path: Path = ()
    file: str | None = None
    line: int | None = None
    column: int | None = None
    value: Any = field(default=None, compare=False)

    def located(self, file: str | None, line: int | None, column: int | None) -> Issue:
        """Return a copy with a file position (keeps an existing finer position)."""
        return replace(
            self,
            file=self.file or file,
            line=self.line if self.line is not None else line,
            column=self.column if self.column is not None else column,
        )

    def prefixed(self, prefix: Sequence[PathPart]) -> Issue:
        """Return a copy whose path is nested under ``prefix``."""
        return replace(self, path=tuple(prefix) + self.path)

    def __str__(self) -> str:
        where = ""
        if self.file is not None:
            where = self.file
            if self.line is not None:
                where += f":{self.line}"
                if self.column is not None:
                    where += f":{self.column}"
            where += ": "
        field_path = format_path(self.path)
        return f"{where}{field_path + ': ' if field_path else ''}{self.message}"


class TextOffset(NamedTuple):  # cheaper to define than a dataclass (start-up time)
    """An :attr:`Issue.value` meaning "character ``offset`` inside the string at the issue's path".

    Rule sentences are strings inside a YAML file; a parse error deep inside one is located by
    adding this offset to the string's own position.
    """

    offset: int


class FuzzyError(Exception):
    """Base class of every error this package raises on purpose."""


class RulesetError(FuzzyError):
    """A ruleset (or scenario) is invalid; carries every :class:`Issue` found.

    Examples
    --------
    >>> err = RulesetError([Issue("expected a number, got 'x'", ("inputs", "d", "range", 0))])
    >>> str(err)
    "inputs.d.range[0]: expected a number, got 'x'"
    """

    def __init__(self, issues: Sequence[Issue]) -> None:
        self.issues: tuple[Issue, ...] = tuple(issues)
        super().__init__("\n".join(str(i) for i in self.issues))

    def located(self, file: str | None, line: int | None, column: int | None) -> RulesetError:
        """Return a copy whose issues without a position get this one."""
        return type(self)([i.located(file, line, column) for i in self.issues])


class RuleSyntaxError(FuzzyError, ValueError):
    """A rule sentence does not parse.

    Attributes
    ----------
    text : str
        The sentence.
    offset : int
        0-based character offset of the problem inside ``text``.
    """

    def __init__(self, message: str, text: str, offset: int) -> None:
        self.text = text
        self.offset = offset
        self.reason = message
        caret = " " * offset + "^"
        super().__init__(f"{message}\n  {text}\n  {caret}")


class InputError(FuzzyError, ValueError):
    """Bad values passed to a compiled controller (NaN, infinite, out of range, missing)."""


class NoRuleFiredError(FuzzyError, RuntimeError):
    """No rule fired for an output whose no-fire policy is ``error``."""


class RangeWarning(UserWarning):
    """Inputs were clamped to their range, or outputs left their declared range.

    Issued once per controller call, with the counts; silence it with
    ``warnings.simplefilter("ignore", fuzzyrled.errors.RangeWarning)``.
    """


class NonFiniteWarning(UserWarning):
    """A formula term gave a membership outside [0, 1], or a non-finite membership or level.

    The value is kept, never replaced by a default: a non-finite level makes the output NaN where
    its rule fires, as in fuzzylite. The message names the term, its variable, the formula, the
    first input point where it happened and how many points did.
    """
