"""What the foreign-format readers and writers share: located validation and name tables.

A reader (FLL, FIS, FCL) builds the plain data of a :class:`~fuzzyrled.model.Ruleset` (what YAML
would hold) and a :class:`Locations` map from field paths to the ``line`` and ``column`` they came
from; :func:`validate_located` validates the data and turns every problem into an
:class:`~fuzzyrled.errors.Issue` that names ``file:line:column``. Writers warn with
:class:`ConversionWarning` when they map a construct the target format has no word for.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import pydantic

from fuzzyrled.errors import Issue, Path, RulesetError, TextOffset, short_repr
from fuzzyrled.model import Ruleset, Variable

__all__ = [
    "MAX_COUNT",
    "ConversionWarning",
    "Locations",
    "canonical",
    "fail",
    "number_text",
    "parse_number",
    "validate_located",
    "whole_number",
]


MAX_COUNT = 1_000_000
"""Largest count (FIS ``NumMFs``, a defuzzifier's resolution) or index a reader accepts; a larger
one is refused, unread, naming the number, before anything is allocated for it."""


class ConversionWarning(UserWarning):
    """A construct was mapped to the target format in a documented, not word-for-word, way."""


@dataclass
class Locations:
    """Field path -> (line, column) of where it was read (1-based), for error messages.

    Attributes
    ----------
    filename : str or None
        Shown in messages.
    marks : dict
        Recorded positions; a path without one takes its nearest recorded ancestor's.
    issues : list of Issue
        Problems found while reading (before validation).
    offsets : bool
        Whether a rule sentence is the file's own text, so that an offset inside it is a column
        offset (False when the reader composed the sentence, as from FIS index rows).
    """

    filename: str | None
    marks: dict[Path, tuple[int, int]] = field(default_factory=dict)
    issues: list[Issue] = field(default_factory=list)
    offsets: bool = True

    def mark(self, path: Path, line: int, column: int = 1) -> None:
        """Record where ``path`` was read."""
        self.marks.setdefault(path, (line, column))

    def problem(self, message: str, line: int, column: int = 1, path: Path = ()) -> None:
        """Record a reading problem at ``line:column``."""
        self.issues.append(Issue(message, path, file=self.filename, line=line, column=column))

    def locate(self, issue: Issue) -> Issue:
        """Give ``issue`` the position of its path (plus a text offset inside a rule)."""
        path = issue.path
        for cut in range(len(path), -1, -1):
            if path[:cut] in self.marks:
                line, column = self.marks[path[:cut]]
                if self.offsets and isinstance(issue.value, TextOffset) and cut == len(path):
                    column += issue.value.offset
                return issue.located(self.filename, line, column)
        return issue.located(self.filename, 1, 1)


def fail(locations: Locations) -> None:
    """Raise the reading problems found so far, if any."""
    if locations.issues:
        raise RulesetError(locations.issues)


def _clean(path: Path) -> Path:
    """Drop pydantic's union labels (a term family's tag after the term name)."""
    from fuzzyrled.terms import TERM_TYPES

    if len(path) > 4 and path[2] == "terms" and path[4] in TERM_TYPES:
        return path[:4] + path[5:]
    return path


def validate_located(data: Mapping[str, Any], locations: Locations) -> Ruleset:
    """Validate plain ruleset data; every problem located through ``locations``.

    Raises
    ------
    fuzzyrled.errors.RulesetError
        The reading problems recorded in ``locations`` and every validation problem.
    """
    from fuzzyrled.io.issues import issues_from_validation_error

    fail(locations)
    try:
        return Ruleset.model_validate(data)
    except pydantic.ValidationError as exc:
        issues = issues_from_validation_error(exc, None, model=Ruleset)
        raw = [Issue(i.message, _clean(i.path), value=i.value) for i in issues]
    except RulesetError as exc:
        raw = list(exc.issues)
    raise RulesetError([locations.locate(i) for i in raw])


def parse_number(text: str) -> float:
    """Read a number as foreign formats write it (``inf``, ``-inf``, ``nan`` included).

    Raises
    ------
    ValueError
        For anything else.

    Examples
    --------
    >>> parse_number("-inf"), parse_number("0.5")
    (-inf, 0.5)
    """
    return float(text.strip())


def whole_number(text: str, what: str, largest: int) -> int:
    """Read a count or an index as foreign formats write it (digits, an optional sign).

    The text is checked before it is converted, so a count of 5,000 digits costs nothing and a
    count above ``largest`` is refused before anything is allocated for it.

    Raises
    ------
    ValueError
        With a message that names ``what`` and the text (cut short when long).

    Examples
    --------
    >>> whole_number("12", "NumMFs", 100)
    12
    >>> whole_number("3.5", "NumMFs", 100)
    Traceback (most recent call last):
    ...
    ValueError: NumMFs: expected a whole number, got '3.5'
    >>> whole_number("9" * 400, "NumMFs", 100)
    Traceback (most recent call last):
    ...
    ValueError: NumMFs: expected a whole number of at most 100, got a 400-digit number
    """
    body = text.strip()
    digits = body[1:] if body[:1] in "+-" else body
    if not (digits.isascii() and digits.isdigit()):
        raise ValueError(f"{what}: expected a whole number, got {short_repr(body, 40)}")
    significant = len(digits.lstrip("0"))
    if significant > len(str(largest)):
        shown = f"a {significant}-digit number" if significant > 30 else f"{int(body):,}"
        raise ValueError(f"{what}: expected a whole number of at most {largest:,}, got {shown}")
    value = int(body)
    if abs(value) > largest:
        raise ValueError(f"{what}: expected a whole number of at most {largest:,}, got {value:,}")
    return value


def number_text(value: float) -> str:
    """Write a number exactly (shortest round-trip form), ``inf``/``-inf``/``nan`` as words.

    Examples
    --------
    >>> number_text(0.1), number_text(2.0), number_text(float("-inf"))
    ('0.1', '2', '-inf')
    """
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def canonical(ruleset: Ruleset) -> Ruleset:
    """The same ruleset with every rule written as its canonical sentence (table rules first).

    Foreign formats have no rule tables, and write rules in their own spelling; two rulesets that
    differ only in that form compare equal after this.

    Examples
    --------
    >>> import fuzzyrled
    >>> rs = canonical(fuzzyrled.load_builtin("rled_avoidance"))
    >>> rs.rules.table is None, len(rs.rules.sentences)
    (True, 30)
    """
    from fuzzyrled.rules import format_rule

    data = ruleset.to_data()
    data["rules"] = {"list": [format_rule(s.rule) for s in ruleset.parsed_rules]}
    return Ruleset.model_validate(data)


def term_lines(variable: Variable) -> Iterable[tuple[str, Any]]:
    """``(name, term)`` pairs of a variable, in order."""
    return variable.terms.items()


def duplicates(names: Sequence[str]) -> list[str]:
    """Names that occur more than once, in first-occurrence order."""
    seen: set[str] = set()
    dup: list[str] = []
    for n in names:
        if n in seen and n not in dup:
            dup.append(n)
        seen.add(n)
    return dup
