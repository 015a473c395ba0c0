r"""Change numbers of a YAML text in place, keeping every comment, key order and layout.

:func:`patch_numbers` finds each number by its field path with the located reader
(:func:`fuzzyrled.io.yamlreader.read_yaml` records where every value starts) and replaces the
characters of that plain scalar only, so a tuned ruleset differs from its original exactly in the
numbers that changed (a trailing comment keeps its column where it can). A number is written in
the shortest form that reads back within a relative ``1e-6`` of the value (``repr`` of the float
rounded to ``digits`` significant digits).

Examples
--------
>>> text = "a: {b: 1.0, c: 2}   # keep me\nd: [3, 4]\n"
>>> print(patch_numbers(text, {("a", "c"): 2.5, ("d", 1): -0.125}), end="")
a: {b: 1.0, c: 2.5} # keep me
d: [3, -0.125]
"""

from __future__ import annotations

import re
from collections.abc import Mapping

from fuzzyrled.errors import Path
from fuzzyrled.io.located import Mark, YamlDocument
from fuzzyrled.io.yamlreader import read_yaml

__all__ = ["WEIGHT", "format_number", "patch_numbers", "sentence_weight"]

WEIGHT = "with"
"""Last part of the path of a rule sentence's trailing weight: ``("rules", "list", 3, WEIGHT)``
(the number after the sentence's final ``with``)."""

_TRAILING_WEIGHT = re.compile(r"\bwith\s+([-+0-9.eE]+)\s*$")


def sentence_weight(sentence: str) -> re.Match[str] | None:
    """Where the trailing ``with WEIGHT`` of a rule sentence is (group 1: the number)."""
    return _TRAILING_WEIGHT.search(sentence)

_ENDS = frozenset(",]}#\n\r\t \"'")


def format_number(value: float, digits: int = 6) -> str:
    """``value`` with ``digits`` significant digits, as short as possible (``0.3``, ``-1.25``).

    Examples
    --------
    >>> format_number(0.30000000000000004), format_number(2.0), format_number(1234567.0)
    ('0.3', '2.0', '1234570.0')
    """
    text = repr(float(f"{value:.{digits}g}"))
    return text


def patch_numbers(
    text: str, values: Mapping[Path, float], *, filename: str | None = None, digits: int = 6
) -> str:
    """Return ``text`` with the plain numeric scalar at each path replaced by its new value.

    Parameters
    ----------
    text : str
        A YAML document.
    values : mapping of path to float
        Field paths (str keys, int list indices) and their new values.
    filename : str, optional
        For error messages.
    digits : int
        Significant digits written.

    Raises
    ------
    ValueError
        A path with no value in the document, or whose value is not a plain number.
    """
    doc = read_yaml(text, filename)
    lines = text.splitlines(keepends=True)
    edits: list[tuple[int, int, int, str]] = []  # (line, start column, end column, new text)
    for path, value in values.items():
        where = f"{filename or '<text>'}: {'.'.join(map(str, path))}"
        mark = _mark(doc, tuple(path), where)
        line = lines[mark.line - 1]
        start = mark.column - 1
        end = start
        while end < len(line) and line[end] not in _ENDS:
            end += 1
        token = line[start:end]
        try:
            float(token)
        except ValueError:
            raise ValueError(f"{where}: expected a plain number, got {token!r}") from None
        edits.append((mark.line - 1, start, end, format_number(value, digits)))
    original = list(lines)
    for row, start, end, new in sorted(edits, reverse=True):
        lines[row] = lines[row][:start] + new + lines[row][end:]
    for row in {e[0] for e in edits}:
        lines[row] = _align_comment(original[row], lines[row])
    return "".join(lines)


def _mark(doc: YamlDocument, path: Path, where: str) -> Mark:
    """Where the number at ``path`` starts (a path ending in ``"with"``: a sentence's weight)."""
    if path and path[-1] == WEIGHT:
        sentence = doc.data
        for part in path[:-1]:
            sentence = sentence[part]
        match = sentence_weight(sentence) if isinstance(sentence, str) else None
        mark = None if match is None else doc.scalar_offset_mark(path[:-1], match.start(1))
    else:
        mark = doc.marks.get(path)
    if mark is None:
        raise ValueError(f"{where}: no such value in the document")
    return mark


def _align_comment(before: str, after: str) -> str:
    """Move a trailing ``  # comment`` of ``after`` back to its column in ``before``."""
    old, new = before.find(" #"), after.find(" #")
    if old < 0 or new < 0:
        return after
    code = after[: new + 1].rstrip()
    pad = max(old + 1 - len(code), 1)
    return code + " " * pad + after[new + 1 :]
