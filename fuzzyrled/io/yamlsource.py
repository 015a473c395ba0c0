"""Located, safe YAML reading: plain Python data plus the file position of every value.

PyYAML alone cannot say where a value came from once it is loaded, and it silently keeps the last
of two duplicate keys. This module builds plain Python data (``dict`` / ``list`` / ``str`` /
``int`` / ``float`` / ``bool`` / ``None``) from PyYAML's *event stream* with an explicit stack (no
recursion: deep nesting cannot exhaust the Python stack) and records, for every value, the
1-based line and column it starts at, keyed by its field path. :func:`validate` then runs a pydantic
model over the data and turns every validation error into an :class:`~fuzzyrled.errors.Issue`
that names ``file:line:column`` and the field path.

Conventions
-----------
- Paths are tuples of ``str`` (mapping keys) and ``int`` (list indices), outermost first. A
  mapping key that is not a string (``1``, ``true``, ``1.5``) stays as it is in the data, but its
  path part is ``str(key)`` (``"1"``, ``"True"``, ``"1.5"``), so an ``int`` in a path always means a
  list index. Two keys of one mapping that are equal in Python (``1`` and ``1.0``) or have the same
  path part (``1`` and ``"1"``) are duplicates.
- Plain scalars are typed by PyYAML's YAML 1.1 resolver and ``SafeConstructor``: ``yes``/``on``
  are booleans, ``.inf``/``.nan`` floats, ``~``/empty null; note that ``1e-3`` (no dot, YAML 1.1)
  stays the *string* ``'1e-3'`` (pydantic's lax mode still turns it into a float). Plain dates and
  the ``=`` value indicator stay strings. Quoted scalars are always strings.
- Explicit tags: ``!!str``, ``!!int``, ``!!float``, ``!!bool``, ``!!null``, ``!!map``, ``!!seq``
  and the non-specific ``!``; anything else (``!!python/object``, ``!!binary``, ``!!set``, local
  ``!tags``) is an ``unsupported tag`` error. Nothing is ever executed or imported.
- Merge keys (``<<: *base`` or ``<<: [*a, *b]``) are supported with YAML 1.1 semantics: explicit
  keys win over merged ones, earlier sources over later ones.
- Aliases are deep copies of their anchor (no shared mutable objects); each expansion counts the
  anchored subtree's nodes against :attr:`Limits.max_nodes`, and every path inside an aliased
  subtree is located at the alias.
"""

from __future__ import annotations

import codecs
import os
import re
import reprlib
import types
import typing
from collections import Counter
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple, TypeVar, Union

import pydantic
import yaml
from yaml.constructor import SafeConstructor
from yaml.reader import Reader
from yaml.resolver import Resolver

from fuzzyrled.errors import (
    Issue,
    Path,
    PathPart,
    RulesetError,
    RuleSyntaxError,
    TextOffset,
    expected_one_of,
)

__all__ = [
    "DEFAULT_LIMITS",
    "Limits",
    "Mark",
    "TextOffset",
    "YamlDocument",
    "issues_from_validation_error",
    "locate_issues",
    "read_yaml",
    "read_yaml_file",
    "validate",
]

M = TypeVar("M", bound=pydantic.BaseModel)

_LOADER: type[Any] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_Y = "tag:yaml.org,2002:"
_STR, _MAP, _SEQ, _MERGE = _Y + "str", _Y + "map", _Y + "seq", _Y + "merge"
_SCALAR_TAGS = frozenset(_Y + t for t in ("str", "int", "float", "bool", "null"))
_KEEP_AS_TEXT = frozenset({_Y + "timestamp", _Y + "value", _MERGE})  # implicit, stays a string
_MERGE_PART = "\x00<<"  # path part of a merge value while it is built (NUL never occurs in YAML)
_MAX_ISSUES = 100
_BREAK = re.compile("\r\n|[\r\n\x85\u2028\u2029]")


class _Missing:
    """Sentinel type: no value here."""


_MISSING: Any = _Missing()
_NO_KEY: Any = _Missing()  # a mapping frame waits for a key
_INVALID: Any = _Missing()  # the pending key was rejected: drop its value
_MERGE_KEY: Any = _Missing()  # the pending key is ``<<``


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


class _Span(NamedTuple):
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
    _spans: Mapping[Path, _Span] = field(default_factory=dict, repr=False, compare=False)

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
        >>> doc = read_yaml("r: 'it''s bad'\n")
        >>> doc.scalar_offset_mark(("r",), 5)  # the 'b', after the doubled quote
        Mark(line=1, column=11)
        """
        parts = tuple(path)
        span = self._spans.get(parts)
        value = _get(self.data, parts)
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


def _part(key: Any) -> str:
    """Path part of a mapping key."""
    return key if isinstance(key, str) else str(key)


def _step(node: Any, part: PathPart) -> tuple[Any, PathPart]:
    """Child of ``node`` named by ``part`` and its path part, or ``_MISSING``."""
    if isinstance(node, list):
        if isinstance(part, int) and not isinstance(part, bool) and 0 <= part < len(node):
            return node[part], part
    elif isinstance(node, dict):
        if isinstance(part, str) and part in node:
            return node[part], part
        for key, child in node.items():
            if not isinstance(key, str) and (key == part or str(key) == part):
                return child, str(key)
    return _MISSING, part


def _get(node: Any, path: Path) -> Any:
    """Value at ``path`` inside ``node``, or ``_MISSING``."""
    for part in path:
        node, _ = _step(node, part)
        if node is _MISSING:
            break
    return node


def _children(node: Any, path: Path) -> list[tuple[Path, Any]]:
    """Paths and values of the direct children of a collection."""
    if isinstance(node, dict):
        return [((*path, _part(k)), v) for k, v in node.items()]
    if isinstance(node, list):
        return [((*path, i), v) for i, v in enumerate(node)]
    return []


def _copy_tree(value: Any) -> Any:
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


class _MarkMap(Mapping[Path, Mark]):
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
                parent = _get(self._root, path[:-1])
                if (not self._keys or isinstance(parent, dict)) and (
                    _step(parent, path[-1])[0] is not _MISSING
                ):
                    return alias_mark
                break
        raise KeyError(path)

    def __iter__(self) -> Iterator[Path]:
        yield from self._direct
        for alias_path in self._aliases:
            stack = [(alias_path, _get(self._root, alias_path))]
            while stack:
                path, node = stack.pop()
                if path != alias_path and (not self._keys or isinstance(path[-1], str)):
                    yield path
                stack.extend(_children(node, path))

    def __len__(self) -> int:
        return sum(1 for _ in self)


# -- building data from events ---------------------------------------------------------------


def _mark(mark: Any) -> Mark:
    """1-based :class:`Mark` from a PyYAML mark."""
    return Mark(mark.line + 1, mark.column + 1) if mark is not None else Mark(1, 1)


def _short(value: Any, limit: int = 60) -> str:
    """``repr`` of a value, cut to ``limit`` characters and three levels of nesting."""
    shortener = reprlib.Repr()
    shortener.maxlevel, shortener.maxstring, shortener.maxother = 3, limit, limit
    text = shortener.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _tag_name(tag: str) -> str:
    """``!!int`` for ``tag:yaml.org,2002:int``."""
    return "!!" + tag[len(_Y) :] if tag.startswith(_Y) else tag


class _Frame:
    """An open mapping or sequence (a plain class: a dataclass costs ~1 ms to define)."""

    __slots__ = (
        "anchor",
        "container",
        "first_node",
        "height",
        "key",
        "mark",
        "merge",
        "path",
        "seen_keys",
        "seen_names",
    )

    def __init__(
        self, container: Any, path: Path | None, mark: Mark, anchor: str | None, first_node: int
    ) -> None:
        self.container = container
        self.path = path  # None inside a mapping key: such nodes are not located
        self.mark = mark
        self.anchor = anchor
        self.first_node = first_node
        self.height = 1
        self.key: Any = _NO_KEY
        self.seen_names: dict[str, Mark] = {}
        self.seen_keys: dict[Any, Mark] = {}
        self.merge: Any = _MISSING


class _Anchor(NamedTuple):
    value: Any
    nodes: int
    height: int


class _Builder:
    """Turns PyYAML events into plain data and marks; collects issues."""

    def __init__(self, text: str, filename: str | None, limits: Limits) -> None:
        self.text, self.filename, self.limits = text, filename, limits
        self.resolver = Resolver()
        self.constructor = SafeConstructor()
        self.stack: list[_Frame] = []
        self.root: Any = None
        self.nodes = 0
        self.documents = 0
        self.marks: dict[Path, Mark] = {}
        self.key_marks: dict[Path, Mark] = {}
        self.aliases: dict[Path, Mark] = {}
        self.spans: dict[Path, _Span] = {}
        self.anchors: dict[str, _Anchor] = {}
        self.open_anchors: Counter[str] = Counter()
        self.issues: list[Issue] = []
        # (container, key) holding an object that is also held elsewhere (an alias's anchor, a
        # merge source): copied once the document is complete, so a bomb fails before copying.
        self.shared: list[tuple[Any, Any]] = []
        self.handlers: dict[type[Any], Callable[[Any], None]] = {
            yaml.ScalarEvent: self.on_scalar,
            yaml.MappingStartEvent: lambda ev: self.on_start(ev, {}, _MAP, "mapping"),
            yaml.SequenceStartEvent: lambda ev: self.on_start(ev, [], _SEQ, "sequence"),
            yaml.MappingEndEvent: self.on_end,
            yaml.SequenceEndEvent: self.on_end,
            yaml.AliasEvent: self.on_alias,
            yaml.DocumentStartEvent: self.on_document,
        }

    # issues
    def issue(self, message: str, path: Path | None, mark: Mark, value: Any = None) -> None:
        self.issues.append(
            Issue(message, path or (), self.filename, mark.line, mark.column, value=value)
        )
        if len(self.issues) >= _MAX_ISSUES:
            self.fatal(f"too many problems ({_MAX_ISSUES}); stopping here", path, mark)

    def failure(self, issue: Issue) -> RulesetError:
        return RulesetError([*self.issues, issue])

    def fatal(self, message: str, path: Path | None, mark: Mark) -> typing.NoReturn:
        raise self.failure(Issue(message, path or (), self.filename, mark.line, mark.column))

    def count(self, nodes: int, path: Path | None, mark: Mark) -> None:
        self.nodes += nodes
        if self.nodes > self.limits.max_nodes:
            self.fatal(
                f"document has more than {self.limits.max_nodes} nodes (Limits.max_nodes)",
                path,
                mark,
            )

    def document(self) -> YamlDocument:
        if self.issues:
            raise RulesetError(self.issues)
        for container, key in self.shared:
            container[key] = _copy_tree(container[key])
        return YamlDocument(
            self.root,
            _MarkMap(self.marks, self.aliases, self.root, keys=False),
            _MarkMap(self.key_marks, self.aliases, self.root, keys=True),
            self.filename,
            self.spans,
        )

    # events
    def feed(self, event: yaml.Event) -> None:
        handler = self.handlers.get(type(event))
        if handler is not None:
            handler(event)

    def on_document(self, event: yaml.DocumentStartEvent) -> None:
        self.documents += 1
        if self.documents > 1:
            self.fatal(
                "expected a single YAML document, found a second one here "
                "(split it into separate files)",
                (),
                _mark(event.start_mark),
            )

    def child_path(self) -> Path | None:
        if not self.stack:
            return ()
        frame = self.stack[-1]
        if frame.path is None:
            return None
        if isinstance(frame.container, list):
            return (*frame.path, len(frame.container))
        if frame.key is _NO_KEY or frame.key is _INVALID:
            return None
        if frame.key is _MERGE_KEY:
            return (*frame.path, _MERGE_PART)
        return (*frame.path, _part(frame.key))

    def on_scalar(self, event: yaml.ScalarEvent) -> None:
        path, mark = self.child_path(), _mark(event.start_mark)
        self.count(1, path, mark)
        value, tag = self.scalar_value(event, path, mark)
        if path is not None:
            self.marks[path] = mark
            span = self.span(event, value) if isinstance(value, str) else None
            if span is not None:
                self.spans[path] = span
        if event.anchor is not None:
            self.anchors[event.anchor] = _Anchor(value, 1, 0)
        self.complete(value, mark, 0, event.value, merge=tag == _MERGE)

    def scalar_value(
        self, event: yaml.ScalarEvent, path: Path | None, mark: Mark
    ) -> tuple[Any, str]:
        tag = event.tag
        if tag is None or tag == "!":
            tag = self.resolver.resolve(yaml.ScalarNode, event.value, event.implicit)
            if tag in _KEEP_AS_TEXT:
                return event.value, tag
        elif tag not in _SCALAR_TAGS:
            self.bad_tag(tag, "scalar", path, mark)
            return event.value, _STR
        if tag == _STR:
            return event.value, tag
        node = yaml.ScalarNode(tag, event.value, style=event.style)
        try:
            return self.constructor.yaml_constructors[tag](self.constructor, node), tag
        except (ValueError, KeyError, TypeError, yaml.YAMLError):
            self.issue(f"invalid {_tag_name(tag)} value {event.value!r}", path, mark, event.value)
            return event.value, _STR

    def span(self, event: yaml.ScalarEvent, value: str) -> _Span | None:
        start, end = event.start_mark, event.end_mark
        if start is None or end is None or start.line != end.line:
            return None
        width, line = end.column - start.column, start.line + 1
        if not event.style and width == len(value):
            return _Span(line, start.column + 1, "exact", None)
        if event.style == "'" and width == len(value) + 2 + value.count("'"):
            return _Span(line, start.column + 2, "single", None)
        if event.style == '"':
            if width == len(value) + 2:
                return _Span(line, start.column + 2, "exact", None)
            return _Span(
                line, start.column + 2, "escaped", self.text[start.index + 1 : end.index - 1]
            )
        return None

    def bad_tag(self, tag: str, kind: str, path: Path | None, mark: Mark) -> None:
        allowed = "!!str, !!int, !!float, !!bool, !!null" if kind == "scalar" else f"!!{kind[:3]}"
        self.issue(
            f"unsupported tag '{_tag_name(tag)}' on a {kind} (expected none or {allowed})",
            path,
            mark,
            tag,
        )

    def on_start(
        self, event: yaml.CollectionStartEvent, container: Any, tag: str, kind: str
    ) -> None:
        path, mark = self.child_path(), _mark(event.start_mark)
        if len(self.stack) >= self.limits.max_depth:
            message = f"nesting deeper than {self.limits.max_depth} levels (Limits.max_depth)"
            self.fatal(message, None, mark)
        first = self.nodes
        self.count(1, path, mark)
        if event.tag not in (None, "!", tag):
            self.bad_tag(event.tag, kind, path, mark)
        if path is not None:
            self.marks[path] = mark
        if event.anchor is not None:
            self.open_anchors[event.anchor] += 1
        self.stack.append(_Frame(container, path, mark, event.anchor, first))

    def on_end(self, event: yaml.CollectionEndEvent) -> None:
        frame = self.stack.pop()
        value = frame.container
        if frame.merge is not _MISSING:
            value = self.apply_merge(frame)
        if frame.anchor is not None:
            self.open_anchors[frame.anchor] -= 1
            self.anchors[frame.anchor] = _Anchor(value, self.nodes - frame.first_node, frame.height)
        self.complete(value, frame.mark, frame.height, None)

    def on_alias(self, event: yaml.AliasEvent) -> None:
        path, mark, name = self.child_path(), _mark(event.start_mark), event.anchor or ""
        if not self.limits.allow_aliases:
            self.fatal(f"alias '*{name}' not allowed (Limits.allow_aliases is off)", path, mark)
        anchor = self.anchors.get(name)
        value, height = None, 0
        if self.open_anchors[name] > 0:
            self.issue(f"alias '*{name}' refers to a node that contains it", path, mark)
        elif anchor is None:
            self.issue(f"undefined alias '*{name}' (no anchor '&{name}' before it)", path, mark)
        else:
            if self.nodes + anchor.nodes > self.limits.max_nodes:
                self.fatal(
                    f"document expands to more than {self.limits.max_nodes} nodes (alias bomb?)",
                    path,
                    mark,
                )
            if len(self.stack) + anchor.height > self.limits.max_depth:
                self.fatal(
                    f"alias '*{name}' nests deeper than {self.limits.max_depth} levels "
                    "(Limits.max_depth)",
                    None,
                    mark,
                )
            self.nodes += anchor.nodes
            value, height = anchor.value, anchor.height  # shared until document() copies it
        if path is not None:
            self.marks[path] = mark
            if isinstance(value, (dict, list)):
                self.aliases[path] = mark
        self.complete(value, mark, height, None, shared=isinstance(value, (dict, list)))

    # attaching a finished node to its parent
    def complete(
        self,
        value: Any,
        mark: Mark,
        height: int,
        text: str | None,
        *,
        merge: bool = False,
        shared: bool = False,
    ) -> None:
        if not self.stack:
            self.root = value
            return
        frame = self.stack[-1]
        frame.height = max(frame.height, height + 1)
        if isinstance(frame.container, list):
            frame.container.append(value)
            if shared:
                self.shared.append((frame.container, len(frame.container) - 1))
        elif frame.key is _NO_KEY:
            self.take_key(frame, value, mark, text, merge)
        else:
            self.take_value(frame, value, mark, shared)

    def take_key(self, frame: _Frame, key: Any, mark: Mark, text: str | None, merge: bool) -> None:
        if key is None or isinstance(key, (dict, list)):
            found = "null" if key is None else f"a {'mapping' if isinstance(key, dict) else 'list'}"
            hint = " (quote it, e.g. 'null', to mean the word)" if key is None else ""
            self.issue(f"expected a scalar mapping key, got {found}{hint}", frame.path, mark, key)
            frame.key = _INVALID
            return
        name = "<<" if merge else _part(key)
        first = frame.seen_names.get(name) or frame.seen_keys.get(_MERGE_KEY if merge else key)
        if first is not None:
            shown = text if text is not None else name
            path = None if frame.path is None else (*frame.path, name)
            self.issue(f"duplicate key '{shown}' (first defined at {first})", path, mark, key)
            frame.key = _INVALID
            return
        frame.seen_names[name] = mark
        frame.seen_keys[_MERGE_KEY if merge else key] = mark
        frame.key = _MERGE_KEY if merge else key
        if frame.path is not None and not merge:
            value_path = (*frame.path, name)
            self.key_marks[value_path] = mark

    def take_value(self, frame: _Frame, value: Any, mark: Mark, shared: bool) -> None:
        key, frame.key = frame.key, _NO_KEY
        if key is _INVALID:
            return
        if key is not _MERGE_KEY:
            frame.container[key] = value
            if shared:
                self.shared.append((frame.container, key))
        elif isinstance(value, dict) or (
            isinstance(value, list) and all(isinstance(v, dict) for v in value)
        ):
            frame.merge = value
        else:
            got = "a list with non-mappings" if isinstance(value, list) else _short(value)
            self.issue(
                f"merge key '<<' expects a mapping or a list of mappings, got {got}",
                frame.path,
                mark,
                value,
            )

    def apply_merge(self, frame: _Frame) -> dict[Any, Any]:
        explicit: dict[Any, Any] = frame.container
        sources = [frame.merge] if isinstance(frame.merge, dict) else frame.merge
        base = frame.path
        merge_path = None if base is None else (*base, _MERGE_PART)
        merged: dict[Any, Any] = {}
        merged_names: set[str] = set()
        for i, source in enumerate(sources):
            source_path = (
                merge_path
                if isinstance(frame.merge, dict)
                else (*merge_path, i)
                if merge_path
                else None
            )
            for key, value in source.items():
                name = _part(key)
                new = name not in frame.seen_names and name not in merged_names
                new = new and key not in explicit and key not in merged
                if new:
                    merged[key] = value
                    merged_names.add(name)
                    if isinstance(value, (dict, list)):  # also held by the merge source
                        self.shared.append((merged, key))
                if base is not None and source_path is not None and merge_path is not None:
                    target = (*base, name) if new else None
                    inherited = self.aliases.get(source_path) or self.aliases.get(merge_path)
                    self.move((*source_path, name), target, value, inherited)
        if merge_path is not None:
            self.move(merge_path, None, frame.merge, None)
        merged.update(explicit)
        return merged

    def move(self, old: Path, new: Path | None, value: Any, inherited: Mark | None) -> None:
        """Re-key (or, with ``new=None``, drop) the marks of a subtree."""
        if inherited is not None:
            if new is not None:
                self.marks[new] = self.key_marks[new] = self.aliases[new] = inherited
            return
        stack = [(old, value)]
        while stack:
            path, node = stack.pop()
            target = None if new is None else (*new, *path[len(old) :])
            for table in (self.marks, self.key_marks, self.spans, self.aliases):
                entry: Any = table.pop(path, None)
                if entry is not None and target is not None:
                    table[target] = entry
                if table is self.aliases and entry is not None:
                    break
            else:
                stack.extend(_children(node, path))


# -- reading ---------------------------------------------------------------------------------


def _line_column(text: str, index: int) -> tuple[int, int]:
    """1-based line and column of character ``index`` (YAML line breaks)."""
    line, start = 1, 0
    for match in _BREAK.finditer(text, 0, index):
        line, start = line + 1, match.end()
    return line, index - start + 1


def _too_big(size: int, limits: Limits, what: str, filename: str | None) -> RulesetError:
    return RulesetError(
        [
            Issue(
                f"{what} is {size:,} bytes, more than the limit of {limits.max_bytes:,} bytes "
                "(Limits.max_bytes)",
                file=filename,
            )
        ]
    )


def _check_text(text: str, filename: str | None, limits: Limits) -> None:
    """Refuse an over-long text and characters YAML does not allow."""
    size = len(text)
    if limits.max_bytes // 4 < size <= limits.max_bytes:  # only then can the UTF-8 size matter
        size = len(text.encode("utf-8", "surrogatepass"))
    if size > limits.max_bytes:
        raise _too_big(size, limits, "document", filename)
    bad = Reader.NON_PRINTABLE.search(text)
    if bad is not None:
        line, column = _line_column(text, bad.start())
        char = ord(bad.group())
        message = f"special character U+{char:04X} is not allowed in YAML text"
        raise RulesetError([Issue(message, (), filename, line, column, value=bad.group())])


def _marked_issue(exc: yaml.MarkedYAMLError, filename: str | None) -> Issue:
    """Issue from a PyYAML scanner/parser error, at the problem's position."""
    mark = exc.problem_mark or exc.context_mark
    message = exc.problem or exc.context or "invalid YAML"
    if exc.problem and exc.context and exc.context_mark is not None:
        where = _mark(exc.context_mark)
        message += f" ({exc.context} at {where})"
    line, column = (None, None) if mark is None else (mark.line + 1, mark.column + 1)
    return Issue(message, (), filename, line, column)


def read_yaml(
    text: str, filename: str | None = None, *, limits: Limits = DEFAULT_LIMITS
) -> YamlDocument:
    r"""Read one YAML document safely, recording the position of every value.

    Parameters
    ----------
    text : str
        The YAML source.
    filename : str or None
        Name used in error messages.
    limits : Limits
        Size, depth, node-count and alias limits.

    Returns
    -------
    YamlDocument
        Plain data (``None`` for an empty document) and the marks of its values and keys.

    Raises
    ------
    RulesetError
        With one located issue per problem: YAML syntax, duplicate or non-scalar keys,
        unsupported tags, undefined aliases, several documents, or an exceeded limit.

    Examples
    --------
    >>> doc = read_yaml("d: [-2.8, 2.8]\nname: 'x'\n", "a.yaml")
    >>> doc.data
    {'d': [-2.8, 2.8], 'name': 'x'}
    >>> doc.marks[("name",)]
    Mark(line=2, column=7)
    >>> read_yaml("a: 1\na: 2\n", "a.yaml")
    Traceback (most recent call last):
    ...
    fuzzyrled.errors.RulesetError: a.yaml:2:1: a: duplicate key 'a' (first defined at line 1, ...
    """
    _check_text(text, filename, limits)
    builder = _Builder(text, filename, limits)
    events = typing.cast(typing.Generator[yaml.Event, None, None], yaml.parse(text, Loader=_LOADER))
    try:
        for event in events:
            builder.feed(event)
    except yaml.MarkedYAMLError as exc:
        raise builder.failure(_marked_issue(exc, filename)) from exc
    except yaml.YAMLError as exc:
        raise builder.failure(Issue(f"invalid YAML: {exc}", file=filename)) from exc
    finally:
        events.close()
    return builder.document()


def _decode(raw: bytes, filename: str) -> str:
    """UTF-8 (optionally with a BOM) or BOM-marked UTF-16 text; a located error otherwise."""
    if raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        try:
            return raw.decode("utf-16")
        except UnicodeDecodeError as exc:
            message = f"invalid UTF-16 text ({exc.reason})"
            raise RulesetError([Issue(message, file=filename)]) from exc
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        before = raw[: exc.start]
        line_start = before.rfind(b"\n") + 1
        column = len(before[line_start:].decode("utf-8-sig", "replace")) + 1
        message = f"invalid UTF-8 byte 0x{raw[exc.start]:02x} (save the file as UTF-8)"
        issue = Issue(message, (), filename, before.count(b"\n") + 1, column, value=raw[exc.start])
        raise RulesetError([issue]) from exc


def read_yaml_file(
    path: str | os.PathLike[str], *, limits: Limits = DEFAULT_LIMITS
) -> YamlDocument:
    r"""Read one YAML file with :func:`read_yaml`; the size is checked before any byte is read.

    Parameters
    ----------
    path : str or path-like
        The file; its name as given is used in error messages.
    limits : Limits
        As for :func:`read_yaml`; ``max_bytes`` is compared with ``os.stat`` first.

    Returns
    -------
    YamlDocument

    Raises
    ------
    RulesetError
        If the file cannot be read, is too large, is not UTF-8 (the issue names line and
        column of the first bad byte), or its YAML is invalid.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     file = pathlib.Path(tmp, "r.yaml")
    ...     _ = file.write_text("name: r\n", encoding="utf-8")
    ...     read_yaml_file(file).data
    {'name': 'r'}
    """
    filename = os.fspath(path)
    try:
        size = os.stat(filename).st_size
        if size > limits.max_bytes:
            raise _too_big(size, limits, "file", filename)
        with open(filename, "rb") as handle:
            raw = handle.read(limits.max_bytes + 1)
    except OSError as exc:
        message = f"cannot read the file: {exc.strerror or exc}"
        raise RulesetError([Issue(message, file=filename)]) from exc
    if len(raw) > limits.max_bytes:
        raise _too_big(len(raw), limits, "file", filename)
    return read_yaml(_decode(raw, filename), filename, limits=limits)


# -- validation ------------------------------------------------------------------------------


def _loc_to_path(loc: Sequence[PathPart], data: Any, *, keep_last: bool) -> Path:
    """Document path of a pydantic ``loc``: union labels and ``[key]`` markers are dropped."""
    path: list[PathPart] = []
    node = data
    for i, part in enumerate(loc):
        child, name = _step(node, part)
        if child is not _MISSING:
            path.append(name)
            node = child
        elif keep_last and i == len(loc) - 1:
            path.append(part if isinstance(part, int) else str(part))
    return tuple(path)


def _strip(tp: Any) -> Any:
    """``X`` for ``Annotated[X, ...]``."""
    while typing.get_origin(tp) is typing.Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def _labelled(member: Any, label: PathPart) -> bool:
    """Whether pydantic labels errors in union member ``member`` with ``label``."""
    if getattr(member, "__name__", None) == label:
        return True
    if isinstance(member, type) and issubclass(member, pydantic.BaseModel):
        for info in member.model_fields.values():
            if typing.get_origin(info.annotation) is typing.Literal:
                if label in typing.get_args(info.annotation):
                    return True
    return False


def _inner_type(tp: Any, part: PathPart) -> tuple[Any, bool]:
    """Type reached from ``tp`` through loc ``part``; whether ``part`` was consumed."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if isinstance(tp, type) and issubclass(tp, pydantic.BaseModel):
        for name, info in tp.model_fields.items():
            if part in (name, info.alias):
                return info.annotation, True
        return None, True
    if origin in (Union, types.UnionType):
        members = [m for m in args if m is not type(None)]
        labelled = [m for m in members if _labelled(_strip(m), part)]
        if labelled:
            return labelled[0], True
        return (members[0] if len(members) == 1 else None), False
    if origin is tuple and args and args[-1] is not Ellipsis and isinstance(part, int):
        return (args[part] if part < len(args) else None), True
    if origin in (list, tuple, set, frozenset, Sequence) and args:
        return args[0], True
    if origin in (dict, Mapping) and len(args) == 2:
        return args[1], True
    return None, True


def _fields_at(model: type[pydantic.BaseModel], loc: Sequence[PathPart]) -> list[str] | None:
    """Field names of the model that a pydantic ``loc`` points into, when that is clear."""
    tp: Any = model
    parts = list(loc)
    while tp is not None:
        tp = _strip(tp)
        if not parts and typing.get_origin(tp) not in (Union, types.UnionType):
            break
        tp, consumed = _inner_type(tp, parts[0] if parts else "")
        if consumed and parts:
            parts.pop(0)
    if isinstance(tp, type) and issubclass(tp, pydantic.BaseModel):
        return [info.alias or name for name, info in tp.model_fields.items()]
    return None


def _quoted_choices(text: Any) -> list[str] | None:
    """``['a', 'b']`` from pydantic's ``"'a' or 'b'"`` / ``"'a', 'b'"``; ``None`` otherwise."""
    parts = re.split(r", | or ", str(text))
    if parts and all(len(p) >= 2 and p[0] == p[-1] == "'" for p in parts):
        return [p[1:-1] for p in parts]
    return None


def _unknown_name(err: Any) -> tuple[str, Path] | None:
    """Message and path suffix for a bad discriminator tag or a string not among the literals."""
    kind, ctx, found = err["type"], err.get("ctx") or {}, err["input"]
    if kind in ("union_tag_invalid", "union_tag_not_found") and isinstance(found, dict):
        field = str(ctx.get("discriminator", "")).strip("'")
        choices = _quoted_choices(ctx.get("expected_tags"))
        if not field.isidentifier():
            return None
        if kind == "union_tag_not_found":
            return f"missing required field '{field}'", (field,)
        if choices:
            return expected_one_of(field, str(ctx.get("tag")), choices), (field,)
    if kind == "literal_error" and isinstance(found, str):
        choices = _quoted_choices(ctx.get("expected"))
        if choices:
            return expected_one_of("value", found, choices), ()
    return None


def _describe(err: Any, model: type[pydantic.BaseModel] | None) -> tuple[str, Path]:
    """User-facing message of one pydantic error, and a path suffix below its ``loc``."""
    kind, loc = err["type"], err["loc"]
    if kind == "missing" and loc:
        name = loc[-1]
        if isinstance(name, int):
            return f"missing item {name}", ()
        return f"missing required field '{name}'", ()
    if kind == "extra_forbidden" and loc:
        name = str(loc[-1])
        choices = _fields_at(model, loc[:-1]) if model is not None else None
        if choices:
            return expected_one_of("field", name, choices), ()
        return f"unknown field '{name}'", ()
    unknown = _unknown_name(err)
    if unknown is not None:
        return unknown
    text: str = err["msg"]
    for prefix in ("Value error, ", "Assertion failed, "):
        if text.startswith(prefix):
            return text[len(prefix) :], ()
    return f"{text} (got {_short(err['input'])})", ()


def issues_from_validation_error(
    exc: pydantic.ValidationError,
    doc: YamlDocument | None,
    *,
    model: type[pydantic.BaseModel] | None = None,
) -> list[Issue]:
    r"""Turn a pydantic ``ValidationError`` into located issues, one per error.

    The error's ``loc`` is mapped to a document path (union labels such as ``'int'`` or a
    discriminator tag, and ``'[key]'`` markers, are dropped); the position is the value's mark,
    the key's mark for an unknown field or a bad key, and the parent's mark for a missing field.
    An unknown field, discriminator tag (located at the tag's value) or string literal gets an
    "expected one of ...; did you mean ...?" message.
    A :class:`~fuzzyrled.errors.RuleSyntaxError` raised by a validator (pydantic wraps it as a
    ``value_error``) is located at its character offset inside the string being validated.

    Parameters
    ----------
    exc : pydantic.ValidationError
        The error.
    doc : YamlDocument or None
        The document that was validated; without it the issues have paths but no positions.
    model : type of BaseModel, optional
        The validated model: lets an unknown field's message list the valid names.

    Returns
    -------
    list of Issue

    Examples
    --------
    >>> class P(pydantic.BaseModel):
    ...     n: list[int]
    >>> doc = read_yaml("n: [1, x]\n", "p")
    >>> try:
    ...     P.model_validate(doc.data)
    ... except pydantic.ValidationError as exc:
    ...     print(issues_from_validation_error(exc, doc)[0])
    p:1:8: n[1]: Input should be a valid integer, unable to parse string as an integer (got 'x')
    """
    data = doc.data if doc is not None else _MISSING
    issues: list[Issue] = []
    for err in exc.errors(include_url=False):
        loc: tuple[PathPart, ...] = tuple(err["loc"])
        if doc is None:
            base: Path = tuple(p for p in loc if p != "[key]")
        else:
            base = _loc_to_path(loc, data, keep_last=err["type"] == "missing")
        inner = (err.get("ctx") or {}).get("error")
        if isinstance(inner, RuleSyntaxError):  # raised by a validator of a rule sentence
            issue = Issue(inner.reason, base, value=TextOffset(inner.offset))
            issues.extend(locate_issues([issue], doc) if doc is not None else [issue])
            continue
        message, suffix = _describe(err, model)
        value = None if err["type"] == "missing" else _get(err["input"], suffix)
        base = (*base, *suffix)
        issue = Issue(message, base, value=None if value is _MISSING else value)
        if doc is not None:
            key = err["type"] == "extra_forbidden" or loc[-1:] == ("[key]",)
            mark = doc.locate(base, key=key)
            issue = issue.located(
                doc.filename, *((mark.line, mark.column) if mark else (None, None))
            )
        issues.append(issue)
    return issues


def locate_issues(issues: Sequence[Issue], doc: YamlDocument) -> list[Issue]:
    r"""Give issues without a position the position of their path in ``doc``.

    An issue whose ``value`` is a :class:`TextOffset` is placed at that character of the string
    at its path (:meth:`YamlDocument.scalar_offset_mark`); others at :meth:`YamlDocument.locate`.
    A position an issue already has is kept.

    Examples
    --------
    >>> doc = read_yaml("a:\n  b: 1\nrules:\n  - if d is XX then F is Z\n", "f.yaml")
    >>> str(locate_issues([Issue("too small", ("a", "b"))], doc)[0])
    'f.yaml:2:6: a.b: too small'
    >>> issue = Issue("unknown term 'XX'", ("rules", 0), value=TextOffset(8))
    >>> str(locate_issues([issue], doc)[0])
    "f.yaml:4:13: rules[0]: unknown term 'XX'"
    """
    located = []
    for issue in issues:
        if isinstance(issue.value, TextOffset):
            mark = doc.scalar_offset_mark(issue.path, issue.value.offset)
        else:
            mark = doc.locate(issue.path)
        file = issue.file or doc.filename
        if issue.line is not None:
            same_line = mark is not None and mark.line == issue.line
            column = (
                issue.column
                if issue.column is not None
                else (mark.column if same_line and mark else None)
            )
            located.append(replace(issue, file=file, column=column))
        elif mark is None:
            located.append(replace(issue, file=file))
        else:
            located.append(replace(issue, file=file, line=mark.line, column=mark.column))
    return located


def validate(model: type[M], doc: YamlDocument, *, context: Mapping[str, Any] | None = None) -> M:
    r"""Validate a document's data with a pydantic model; errors name file, line and column.

    Parameters
    ----------
    model : type of BaseModel
        The model; ``model.model_validate(doc.data, context=context)`` is called.
    doc : YamlDocument
        The document read by :func:`read_yaml`.
    context : mapping, optional
        Passed to pydantic's validators.

    Returns
    -------
    M
        The validated model instance.

    Raises
    ------
    RulesetError
        With one located issue per validation error (see :func:`issues_from_validation_error`).
        A :class:`~fuzzyrled.errors.RulesetError` raised by a validator (it is not a
        ``ValueError``, so pydantic lets it through) has its issues located by
        :func:`locate_issues`: their paths must be relative to the document root.

    Examples
    --------
    >>> class Range(pydantic.BaseModel, extra="forbid"):
    ...     low: float
    ...     high: float
    >>> doc = read_yaml("low: 0\nhigth: 1\n", "r.yaml")
    >>> validate(Range, doc)
    Traceback (most recent call last):
    ...
    fuzzyrled.errors.RulesetError: r.yaml:1:1: high: missing required field 'high'
    r.yaml:2:1: higth: unknown field 'higth' (expected one of low, high; did you mean 'high'?)
    """
    try:
        return model.model_validate(
            doc.data, context=dict(context) if context is not None else None
        )
    except pydantic.ValidationError as exc:
        raise RulesetError(issues_from_validation_error(exc, doc, model=model)) from exc
    except RulesetError as exc:
        raise RulesetError(locate_issues(exc.issues, doc)) from exc
