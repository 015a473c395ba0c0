"""Located YAML documents: plain data plus the file position of every value, and paths into it.

A :class:`YamlDocument` (what :func:`fuzzyrled.io.yamlreader.read_yaml` returns) holds plain
Python data and, keyed by field path, the 1-based :class:`Mark` (line, column) of every value and
every mapping key. The helpers below walk such data by path; the reader builds documents with
them and :mod:`fuzzyrled.io.issues` locates validation errors with them.

Paths are tuples of ``str`` (mapping keys) and ``int`` (list indices), outermost first. A mapping
key that is not a string (``1``, ``true``, ``1.5``) stays as it is in the data, but its path part
is ``str(key)`` (``"1"``, ``"True"``, ``"1.5"``), so an ``int`` in a path always means a list
index.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from fuzzyrled.errors import Path, PathPart

__all__ = [
    "DEFAULT_LIMITS",
    "MISSING",
    "Limits",
    "Mark",
    "MarkMap",
    "ScalarSpan",
    "YamlDocument",
    "child_at",
    "children",
    "copy_tree",
    "path_part",
    "value_at",
]

class Missing:
    """Sentinel type: no value here."""


MISSING: Any = Missing()
"""What :func:`value_at` and :func:`child_at` return where a path leads nowhere."""


class Mark(NamedTuple):  # a tuple, ordered by (line, column); cheaper to define than a dataclass
    """A position in a YAML text.

    Attributes
    ----------
    line, column : int
        1-based line and column (columns count characters, a tab is one).

    Examples
    --------
    >>> str(Mark(3, 5))
    'line 3, column 5'
    """

    line: int
    column: int

    def __str__(self) -> str:
        return f"line {self.line}, column {self.column}"


@dataclass(frozen=True)
class Limits:
    """Resource limits for reading untrusted YAML.

    Attributes
    ----------
    max_bytes : int
        Largest accepted input, in bytes of UTF-8 (a file is checked before it is read).
    max_depth : int
        Deepest accepted nesting of mappings and sequences.
    max_nodes : int
        Most nodes (scalars and collections, alias expansions included) in one document.
    allow_aliases : bool
        Whether ``*alias`` references are accepted at all.

    Examples
    --------
    >>> Limits(max_depth=8).max_depth
    8
    """

    max_bytes: int = 10_000_000
    max_depth: int = 64
    max_nodes: int = 1_000_000
    allow_aliases: bool = True

    def __post_init__(self) -> None:
        for name in ("max_bytes", "max_depth", "max_nodes"):
            if getattr(self, name) < 1:
                raise ValueError(f"Limits.{name} must be at least 1, got {getattr(self, name)}")


DEFAULT_LIMITS = Limits()


class ScalarSpan(NamedTuple):
    """Where the characters of a one-line string scalar sit: ``kind`` says how to count."""

    line: int
    column: int  # 1-based column of the value's first character
    kind: str  # "exact" (source == value), "single" ('' escapes), "escaped" (double-quoted)
    raw: str | None  # source between the quotes, for "escaped"


@dataclass(frozen=True)
class YamlDocument:
    r"""A YAML document read by :func:`read_yaml`: plain data and the position of every value.

    Attributes
    ----------
    data : Any
        Plain Python data: ``dict`` (insertion-ordered), ``list``, ``str``, ``int``, ``float``,
        ``bool`` or ``None`` (also for an empty document). Do not mutate it: the marks of aliased
        subtrees are looked up through it.
    marks : Mapping[Path, Mark]
        Position of each value (where a collection starts: its ``{``, ``[``, first key or ``-``)
        by its path; the root value has path ``()``.
    key_marks : Mapping[Path, Mark]
        Position of each mapping key, by the path of its value.
    filename : str or None
        Name used in error messages.

    Examples
    --------
    >>> from fuzzyrled.io.yamlreader import read_yaml
    >>> doc = read_yaml("a:\n  b: [1, 2]\n", "x.yaml")
    >>> doc.marks[("a", "b", 1)], doc.key_marks[("a", "b")]
    (Mark(line=2, column=10), Mark(line=2, column=3))
    >>> doc.locate(("a", "b", 7, "c"))
    Mark(line=2, column=6)
    """

    data: Any
    marks: Mapping[Path, Mark] = field(repr=False)
    key_marks: Mapping[Path, Mark] = field(repr=False)
    filename: str | None = None
    _spans: Mapping[Path, ScalarSpan] = field(default_factory=dict, repr=False, compare=False)

    def locate(self, path: Sequence[PathPart], *, key: bool = False) -> Mark | None:
        """Position of the deepest existing prefix of ``path``.

        Parameters
        ----------
        path : sequence of str or int
            Field path (str keys, int list indices).
        key : bool
            Return the position of the mapping key instead of its value, when there is one.

        Returns
        -------
        Mark or None
            ``None`` only when not even the root has a position (an empty document).
        """
        parts = tuple(path)
        for n in range(len(parts), -1, -1):
            prefix = parts[:n]
            mark = self.marks.get(prefix)
            if mark is not None:
                key_mark = self.key_marks.get(prefix) if key else None
                return key_mark or mark
        return None

    def scalar_offset_mark(self, path: Sequence[PathPart], offset: int) -> Mark | None:
        r"""Position of character ``offset`` (0-based) inside the string scalar at ``path``.

        Exact for a plain, single- or double-quoted scalar written on one line (escapes such as
        ``''`` and ``\u00e9`` are accounted for); otherwise (block scalars, multi-line or
        aliased strings, offsets outside the string) the scalar's own position, or
        :meth:`locate` of the path when it is not a string.

        Examples
        --------
        >>> from fuzzyrled.io.yamlreader import read_yaml
        >>> doc = read_yaml("r: 'it''s bad'\n")
        >>> doc.scalar_offset_mark(("r",), 5)  # the 'b', after the doubled quote
        Mark(line=1, column=11)
        """
        parts = tuple(path)
        span = self._spans.get(parts)
        value = value_at(self.data, parts)
        if span is None or not isinstance(value, str) or not 0 <= offset <= len(value):
            return self.locate(parts)
        if span.kind == "exact":
            column = span.column + offset
        elif span.kind == "single":
            column = span.column + offset + value.count("'", 0, offset)
        else:
            column = span.column + _escaped_width(span.raw or "", offset)
        return Mark(span.line, column)


def _escaped_width(raw: str, offset: int) -> int:
    """Count the source characters of a double-quoted text that produce ``offset`` characters."""
    widths = {"x": 4, "u": 6, "U": 10}
    i = produced = 0
    while produced < offset and i < len(raw):
        i += widths.get(raw[i + 1 : i + 2], 2) if raw[i] == "\\" else 1
        produced += 1
    return i


# -- paths over plain data ------------------------------------------------------------------


def path_part(key: Any) -> str:
    """Path part of a mapping key."""
    return key if isinstance(key, str) else str(key)


def child_at(node: Any, part: PathPart) -> tuple[Any, PathPart]:
    """Child of ``node`` named by ``part`` and its path part, or ``MISSING``."""
    if isinstance(node, list):
        if isinstance(part, int) and not isinstance(part, bool) and 0 <= part < len(node):
            return node[part], part
    elif isinstance(node, dict):
        if isinstance(part, str) and part in node:
            return node[part], part
        for key, child in node.items():
            if not isinstance(key, str) and (key == part or str(key) == part):
                return child, str(key)
    return MISSING, part


def value_at(node: Any, path: Path) -> Any:
    """Value at ``path`` inside ``node``, or ``MISSING``."""
    for part in path:
        node, _ = child_at(node, part)
        if node is MISSING:
            break
    return node


def children(node: Any, path: Path) -> list[tuple[Path, Any]]:
    """Paths and values of the direct children of a collection."""
    if isinstance(node, dict):
        return [((*path, path_part(k)), v) for k, v in node.items()]
    if isinstance(node, list):
        return [((*path, i), v) for i, v in enumerate(node)]
    return []


def copy_tree(value: Any) -> Any:
    """Deep copy of plain data, iteratively (scalars are immutable and shared)."""
    if not isinstance(value, (dict, list)):
        return value
    root = value.copy()
    stack: list[Any] = [root]
    while stack:
        node = stack.pop()
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for key, child in items:
            if isinstance(child, (dict, list)):
                node[key] = copy = child.copy()
                stack.append(copy)
    return root


class MarkMap(Mapping[Path, Mark]):
    """Marks recorded per node, plus aliased subtrees located lazily at their alias."""

    def __init__(
        self, direct: dict[Path, Mark], aliases: dict[Path, Mark], root: Any, *, keys: bool
    ) -> None:
        self._direct, self._aliases, self._root, self._keys = direct, aliases, root, keys

    def __getitem__(self, path: Path) -> Mark:
        path = tuple(path)
        mark = self._direct.get(path)
        if mark is not None:
            return mark
        for n in range(len(path) - 1, -1, -1) if self._aliases else ():
            alias_mark = self._aliases.get(path[:n])
            if alias_mark is not None:
                parent = value_at(self._root, path[:-1])
                if (not self._keys or isinstance(parent, dict)) and (
                    child_at(parent, path[-1])[0] is not MISSING
                ):
                    return alias_mark
                break
        raise KeyError(path)

    def __iter__(self) -> Iterator[Path]:
        yield from self._direct
        for alias_path in self._aliases:
            stack = [(alias_path, value_at(self._root, alias_path))]
            while stack:
                path, node = stack.pop()
                if path != alias_path and (not self._keys or isinstance(path[-1], str)):
                    yield path
                stack.extend(children(node, path))

    def __len__(self) -> int:
        return sum(1 for _ in self)
