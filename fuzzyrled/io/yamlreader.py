"""Located, safe YAML reading: plain Python data plus the file position of every value.

PyYAML alone cannot say where a value came from once it is loaded, and it silently keeps the last
of two duplicate keys. This module builds plain Python data (``dict`` / ``list`` / ``str`` /
``int`` / ``float`` / ``bool`` / ``None``) from PyYAML's *event stream* with an explicit stack (no
recursion: deep nesting cannot exhaust the Python stack) and records, for every value, the
1-based line and column it starts at, keyed by its field path (a
:class:`~fuzzyrled.io.located.YamlDocument`). :func:`fuzzyrled.io.issues.validate` then runs a
pydantic model over the data and turns every validation error into an
:class:`~fuzzyrled.errors.Issue` that names ``file:line:column`` and the field path.

Conventions
-----------
- Paths are tuples of ``str`` (mapping keys) and ``int`` (list indices), outermost first. A
  mapping key that is not a string (``1``, ``true``, ``1.5``) stays as it is in the data, but its
  path part is ``str(key)`` (``"1"``, ``"True"``, ``"1.5"``), so an ``int`` in a path always means a
  list index. Two keys of one mapping that are equal in Python (``1`` and ``1.0``) or have the same
  path part (``1`` and ``"1"``) are duplicates.
- Plain scalars are typed by PyYAML's YAML 1.1 resolver and ``SafeConstructor``: ``yes``/``on``
  are booleans, ``.inf``/``.nan`` floats, ``~``/empty null. A plain scalar that is a float in
  YAML 1.2 but text in YAML 1.1 (``1e-3``, ``2E5``: no dot or no exponent sign) is a float too, as
  every user means it. Plain dates and the ``=`` value indicator stay strings. Quoted scalars are
  always strings.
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

import os
import re
import typing
from collections import Counter
from collections.abc import Callable
from typing import Any, NamedTuple

import yaml
from yaml.constructor import SafeConstructor
from yaml.reader import Reader
from yaml.resolver import Resolver

from fuzzyrled.errors import Issue, Path, RulesetError, short_repr
from fuzzyrled.io.located import (
    DEFAULT_LIMITS,
    MISSING,
    Limits,
    Mark,
    MarkMap,
    Missing,
    ScalarSpan,
    YamlDocument,
    children,
    copy_tree,
    path_part,
)
from fuzzyrled.io.reading import check_text_size, read_text_file

__all__ = ["read_yaml", "read_yaml_file"]

_LOADER: type[Any] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_Y = "tag:yaml.org,2002:"
_STR, _MAP, _SEQ, _MERGE = _Y + "str", _Y + "map", _Y + "seq", _Y + "merge"
_SCALAR_TAGS = frozenset(_Y + t for t in ("str", "int", "float", "bool", "null"))
_KEEP_AS_TEXT = frozenset({_Y + "timestamp", _Y + "value", _MERGE})  # implicit, stays a string
_MERGE_PART = "\x00<<"  # path part of a merge value while it is built (NUL never occurs in YAML)
_FLOAT_12 = re.compile(r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?")
"""YAML 1.2's float, for plain scalars YAML 1.1 leaves as text (``1e-3``, ``2E5``, ``1.0e3``)."""
_MAX_ISSUES = 100
_BREAK = re.compile("\r\n|[\r\n\x85\u2028\u2029]")
_NO_KEY: Any = Missing()  # a mapping frame waits for a key
_INVALID: Any = Missing()  # the pending key was rejected: drop its value
_MERGE_KEY: Any = Missing()  # the pending key is ``<<``


def _mark(mark: Any) -> Mark:
    """1-based :class:`Mark` from a PyYAML mark."""
    return Mark(mark.line + 1, mark.column + 1) if mark is not None else Mark(1, 1)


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
        self.merge: Any = MISSING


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
        self.spans: dict[Path, ScalarSpan] = {}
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
            container[key] = copy_tree(container[key])
        return YamlDocument(
            self.root,
            MarkMap(self.marks, self.aliases, self.root, keys=False),
            MarkMap(self.key_marks, self.aliases, self.root, keys=True),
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
        return (*frame.path, path_part(frame.key))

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
            if not event.style and event.implicit[0] and _FLOAT_12.fullmatch(event.value):
                return float(event.value), _Y + "float"  # 1e-3: a float in YAML 1.2
            return event.value, tag
        node = yaml.ScalarNode(tag, event.value, style=event.style)
        try:
            return self.constructor.yaml_constructors[tag](self.constructor, node), tag
        except (ValueError, KeyError, TypeError, yaml.YAMLError):
            self.issue(f"invalid {_tag_name(tag)} value {event.value!r}", path, mark, event.value)
            return event.value, _STR

    def span(self, event: yaml.ScalarEvent, value: str) -> ScalarSpan | None:
        start, end = event.start_mark, event.end_mark
        if start is None or end is None or start.line != end.line:
            return None
        width, line = end.column - start.column, start.line + 1
        if not event.style and width == len(value):
            return ScalarSpan(line, start.column + 1, "exact", None)
        if event.style == "'" and width == len(value) + 2 + value.count("'"):
            return ScalarSpan(line, start.column + 2, "single", None)
        if event.style == '"':
            if width == len(value) + 2:
                return ScalarSpan(line, start.column + 2, "exact", None)
            return ScalarSpan(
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
        if frame.merge is not MISSING:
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
        name = "<<" if merge else path_part(key)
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
            got = "a list with non-mappings" if isinstance(value, list) else short_repr(value)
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
                name = path_part(key)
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
                stack.extend(children(node, path))


# -- reading ---------------------------------------------------------------------------------


def _line_column(text: str, index: int) -> tuple[int, int]:
    """1-based line and column of character ``index`` (YAML line breaks)."""
    line, start = 1, 0
    for match in _BREAK.finditer(text, 0, index):
        line, start = line + 1, match.end()
    return line, index - start + 1


def _check_text(text: str, filename: str | None, limits: Limits) -> None:
    """Refuse an over-long text and characters YAML does not allow."""
    check_text_size(text, filename, limits)
    bad = Reader.NON_PRINTABLE.search(text)
    if bad is not None:
        line, column = _line_column(text, bad.start())
        char = ord(bad.group())
        message = f"special character U+{char:04X} is not allowed in YAML text"
        raise RulesetError([Issue(message, (), filename, line, column, value=bad.group())])


def _char_at(text: str, mark: Any) -> str:
    """The character at a PyYAML mark (``""`` past the end)."""
    lines = _BREAK.split(text, maxsplit=mark.line + 1)
    line = lines[mark.line] if mark.line < len(lines) else ""
    return line[mark.column : mark.column + 1]


def _marked_issue(exc: yaml.MarkedYAMLError, text: str, filename: str | None) -> Issue:
    """Issue from a PyYAML scanner/parser error, at the problem's position."""
    mark = exc.problem_mark or exc.context_mark
    message = exc.problem or exc.context or "invalid YAML"
    if mark is not None and _char_at(text, mark) == "\t":
        return Issue(
            "a tab character here: YAML indents with spaces only (replace the tab by spaces)",
            (),
            filename,
            mark.line + 1,
            mark.column + 1,
        )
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
        raise builder.failure(_marked_issue(exc, text, filename)) from exc
    except yaml.YAMLError as exc:
        raise builder.failure(Issue(f"invalid YAML: {exc}", file=filename)) from exc
    finally:
        events.close()
    return builder.document()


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
        If the file cannot be read, is not a regular file (a FIFO, a device), is too large, is
        not UTF-8 (the issue names line and column of the first bad byte), or its YAML is
        invalid (see :func:`fuzzyrled.io.reading.read_text_file`).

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
    return read_yaml(read_text_file(filename, limits=limits), filename, limits=limits)
