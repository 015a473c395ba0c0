r"""Comment-preserving YAML edits: write a changed document back into the text it came from.

The studio edits a ruleset as plain data (what :func:`fuzzyrled.io.yamlreader.read_yaml` read
from the file). To save it, :func:`apply_edits` compares the edited data with the data read and
changes the text only where they differ:

- a changed scalar (a breakpoint, a term type, a rule cell) is replaced in place, at the
  character span PyYAML's event stream gives for it: the comments, the layout and every other
  byte stay as they were;
- a block mapping whose keys changed (a term added, removed, renamed or moved) is reassembled
  from its entries: each kept entry keeps its lines and comments (a renamed one at the same
  place gets its new key), a new entry is written at the mapping's indentation;
- any other structural change (a list that grew or shrank, a value of another kind) re-emits only
  the node that changed: a flow collection (``{type: triangle, a: 0, ...}``, ``[LS, Z, RS]``) on
  its one line, a block collection at its own indentation, with mappings and lists of scalars in
  flow style as the built-in rulesets write them (comments inside that node are lost);
- where a change falls inside an alias or a merge key (``*anchor``, ``<<:``) there is no text of
  its own to change: the whole document is written again (:attr:`Edit.preserved` is False).

Examples
--------
>>> text = "a: 1   # one\nb: [x, y]  # letters\n"
>>> print(apply_edits(text, {"a": 1, "b": ["x", "y"]}, {"a": 2, "b": ["x", "y"]}).text, end="")
a: 2   # one
b: [x, y]  # letters
>>> print(apply_edits(text, {"a": 1, "b": ["x", "y"]}, {"a": 1, "b": ["x"]}).text, end="")
a: 1   # one
b: [x]  # letters
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import yaml

from fuzzyrled.errors import Path
from fuzzyrled.io.located import path_part

__all__ = ["Edit", "Span", "Spans", "apply_edits", "dump_block", "scalar_text", "spans"]

_LOADER: type[Any] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_FLOW_INDICATORS = frozenset(",[]{}#&*!|>'\"%@`:")
_RESOLVER = yaml.resolver.Resolver()
_CONSTRUCTOR = yaml.constructor.SafeConstructor()
_TYPED = frozenset(f"tag:yaml.org,2002:{t}" for t in ("int", "float", "bool", "null"))


class Span(NamedTuple):
    """Where a node's text sits: character offsets ``[start, end)``, its column and style."""

    start: int
    end: int
    column: int  # 0-based column of ``start``
    flow: bool  # inside (or itself) a flow collection: one line, flow indicators are special
    collection: bool


@dataclass(frozen=True)
class Edit:
    """The edited text and whether it kept every untouched byte of the original.

    Attributes
    ----------
    text : str
        The new document.
    preserved : bool
        False when the whole document had to be written again (an edit inside an alias or a
        merge key): its comments are then lost.
    changed : tuple of tuple
        Field paths of the nodes written anew (scalars replaced, blocks re-emitted).
    """

    text: str
    preserved: bool
    changed: tuple[Path, ...]


class _Open:
    """A collection whose end event has not come yet."""

    __slots__ = ("column", "count", "flow", "is_map", "key", "last_end", "merge", "path", "start")

    def __init__(self, path: Path, start: int, column: int, flow: bool, is_map: bool) -> None:
        self.path, self.start, self.column = path, start, column
        self.flow, self.is_map = flow, is_map
        self.key: str | None = None  # the pending key of a mapping
        self.count = 0  # items of a sequence so far
        self.last_end = start
        self.merge = False


class Spans(NamedTuple):
    """Where the nodes of a document sit.

    Attributes
    ----------
    values : dict of path to Span
        Every node's text, by field path.
    keys : dict of path to Span
        Every mapping key's text, by the field path of its value.
    opaque : set of path
        Paths whose text is not their own: aliases, and mappings with a merge key ``<<``.
    """

    values: dict[Path, Span]
    keys: dict[Path, Span]
    opaque: set[Path]


def spans(text: str) -> Spans:
    r"""The span of every node and key of a one-document YAML text, by field path.

    Examples
    --------
    >>> found = spans("a: {b: 1}\n").values
    >>> found[("a", "b")].start, found[("a", "b")].end, found[("a",)].flow
    (7, 8, True)
    """
    found: dict[Path, Span] = {}
    keys: dict[Path, Span] = {}
    opaque: set[Path] = set()
    stack: list[_Open] = []
    for event in yaml.parse(text, Loader=_LOADER):
        top = stack[-1] if stack else None
        if isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            frame = stack.pop()
            end = _end(event) if frame.flow else frame.last_end
            found[frame.path] = Span(frame.start, end, frame.column, frame.flow, True)
            if frame.merge:
                opaque.add(frame.path)
            _child_done(stack, end)
        elif not isinstance(event, (yaml.NodeEvent, yaml.CollectionStartEvent)):
            continue  # stream and document events
        elif top is not None and top.is_map and top.key is None:  # this node is a key
            _take_key(top, event, keys)
            if isinstance(event, yaml.CollectionStartEvent):  # refused by the reader anyway
                raise ValueError("a collection used as a mapping key")
        else:
            _take_node(event, top, stack, found, opaque)
    return Spans(found, keys, opaque)


def _start(event: yaml.Event) -> Any:
    """The start mark of a parsed event (PyYAML's parser always sets it)."""
    return event.start_mark


def _end(event: yaml.Event) -> int:
    """Character offset where a parsed event's text ends."""
    mark: Any = event.end_mark
    return int(mark.index)


def _take_key(frame: _Open, event: yaml.Event, keys: dict[Path, Span]) -> None:
    if isinstance(event, yaml.ScalarEvent):
        frame.key = path_part(_key_value(event))
        start = _start(event)
        key_path = (*frame.path, frame.key)
        keys[key_path] = Span(start.index, _end(event), start.column, frame.flow, False)
        frame.merge = frame.merge or (event.value == "<<" and event.style is None)
    else:
        frame.key = "\x00"


def _take_node(
    event: yaml.Event,
    top: _Open | None,
    stack: list[_Open],
    found: dict[Path, Span],
    opaque: set[Path],
) -> None:
    path = _child_path(top)
    mark = _start(event)
    start, column = mark.index, mark.column
    inside_flow = top is not None and top.flow
    if isinstance(event, yaml.AliasEvent):
        opaque.add(path)
        _child_done(stack, _end(event))
    elif isinstance(event, yaml.ScalarEvent):
        found[path] = Span(start, _end(event), column, inside_flow, False)
        _child_done(stack, _end(event))
    elif isinstance(event, yaml.CollectionStartEvent):
        flow = inside_flow or bool(event.flow_style)
        is_map = isinstance(event, yaml.MappingStartEvent)
        stack.append(_Open(path, start, column, flow, is_map))


def _key_value(event: yaml.ScalarEvent) -> Any:
    """A mapping key as the located reader keys it (a plain ``1`` is the int 1)."""
    if event.style is not None:
        return event.value
    tag = _RESOLVER.resolve(yaml.ScalarNode, event.value, (True, False))
    if tag not in _TYPED:  # strings, and what the reader keeps as text (dates, ``=``, ``<<``)
        return event.value
    return _CONSTRUCTOR.construct_object(yaml.ScalarNode(tag, event.value))


def _child_path(top: _Open | None) -> Path:
    if top is None:
        return ()
    if top.is_map:
        return (*top.path, top.key or "")
    return (*top.path, top.count)


def _child_done(stack: list[_Open], end: int) -> None:
    if not stack:
        return
    top = stack[-1]
    top.last_end = end
    if top.is_map:
        top.key = None
    else:
        top.count += 1


# -- writing values ---------------------------------------------------------------------------


class _Dumper(yaml.SafeDumper):
    """Block mappings; mappings and lists of scalars in flow style (one term, one table row)."""


def _scalars_only(values: Any) -> bool:
    return all(not isinstance(v, (dict, list)) for v in values)


def _represent_dict(dumper: yaml.SafeDumper, data: dict[Any, Any]) -> yaml.Node:
    flow = _scalars_only(data.values())
    return dumper.represent_mapping("tag:yaml.org,2002:map", data, flow_style=flow)


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=_scalars_only(data))


_Dumper.add_representer(dict, _represent_dict)
_Dumper.add_representer(list, _represent_list)


def scalar_text(value: Any, *, flow: bool) -> str:
    """YAML text of one scalar: ``-.inf``, ``0.35``, ``~``, a quoted string when it must be.

    Examples
    --------
    >>> scalar_text(-math.inf, flow=True), scalar_text(0.35, flow=True), scalar_text(2.0, flow=True)
    ('-.inf', '0.35', '2.0')
    >>> scalar_text("a, b", flow=True), scalar_text("no", flow=False)
    ('"a, b"', "'no'")
    """
    if value is None:
        return "~"
    if isinstance(value, str) and ("\n" in value or (flow and set(value) & _FLOW_INDICATORS)):
        return json.dumps(value, ensure_ascii=False)  # a JSON string is a double-quoted scalar
    text = yaml.dump(value, Dumper=_Dumper, width=10**9, allow_unicode=True)
    return text.removesuffix("\n").removesuffix("\n...").strip()


def dump_block(value: Any, column: int, *, flow: bool) -> str:
    """YAML text of a collection that starts at ``column``: one flow line, or a block.

    The first line has no indentation (it replaces text that starts at ``column``); the others
    are indented by ``column`` spaces; no line break at the end.

    Examples
    --------
    >>> print(dump_block({"Z": {"type": "constant", "value": 0.0}, "P": {"a": 1}}, 4, flow=False))
    Z: {type: constant, value: 0.0}
        P: {a: 1}
    """
    if not isinstance(value, (dict, list)):
        return scalar_text(value, flow=flow)
    if flow or not value:
        text = yaml.dump(
            value, Dumper=yaml.SafeDumper, default_flow_style=True, width=10**9, allow_unicode=True
        )
        return text.strip()
    text = yaml.dump(value, Dumper=_Dumper, sort_keys=False, width=100, allow_unicode=True)
    lines = text.rstrip("\n").split("\n")
    return "\n".join([lines[0], *(" " * column + line for line in lines[1:])])


# -- comparing and applying -------------------------------------------------------------------


def _same_scalar(old: Any, new: Any) -> bool:
    if isinstance(old, bool) or isinstance(new, bool):
        return type(old) is type(new) and old == new
    if isinstance(old, (int, float)) and isinstance(new, (int, float)):
        return old == new or (math.isnan(old) and math.isnan(new))
    return type(old) is type(new) and old == new


def _same(old: Any, new: Any) -> bool:
    if isinstance(old, dict) and isinstance(new, dict):
        return [path_part(k) for k in old] == [path_part(k) for k in new] and all(
            _same(a, b) for a, b in zip(old.values(), new.values(), strict=True)
        )
    if isinstance(old, list) and isinstance(new, list):
        return len(old) == len(new) and all(_same(a, b) for a, b in zip(old, new, strict=True))
    if isinstance(old, (dict, list)) or isinstance(new, (dict, list)):
        return False
    return _same_scalar(old, new)


class _Opaque(Exception):
    """An edit falls where the text is not the node's own (an alias, a merge key)."""


class _Writer:
    """Rewrites the nodes of one text recursively; :meth:`node` returns a node's new text."""

    def __init__(self, text: str, located: Spans | None) -> None:
        self.text = text
        self.found, self.keys, self.opaque = located if located is not None else spans(text)
        self.changed: list[Path] = []

    def span(self, path: Path) -> Span:
        if path in self.opaque or path not in self.found:
            raise _Opaque(path)
        return self.found[path]

    def node(self, path: Path, old: Any, new: Any) -> tuple[str, int]:
        """The new text of the node at ``path`` and where the original text it replaces ends.

        The replaced text starts at the node's span; it ends at the node's end, or, for a block
        mapping whose entries were reassembled, at the end of its last line.
        """
        span = self.span(path)
        end = self.end(span)
        same_keys = (
            isinstance(old, dict)
            and isinstance(new, dict)
            and [path_part(k) for k in old] == [path_part(k) for k in new]
        )
        same_length = isinstance(old, list) and isinstance(new, list) and len(old) == len(new)
        if same_keys or same_length:
            return self.children(path, span, old, new)
        if isinstance(old, dict) and isinstance(new, dict) and not span.flow and old:
            return self.entries(path, span, old, new)
        self.changed.append(path)
        if span.collection or isinstance(new, (dict, list)):
            return dump_block(new, span.column, flow=span.flow or not span.collection), end
        return scalar_text(new, flow=span.flow), end

    def children(self, path: Path, span: Span, old: Any, new: Any) -> tuple[str, int]:
        """A collection whose keys (or length) did not change: its children rewritten."""
        parts: list[tuple[str | int, Any]]
        if isinstance(old, dict):
            parts = [(path_part(k), v) for k, v in old.items()]
        else:
            parts = list(enumerate(old))
        values = list(new.values()) if isinstance(new, dict) else list(new)
        out, at = [], span.start
        for (part, a), b in zip(parts, values, strict=True):
            child = (*path, part)
            if _same(a, b):
                continue
            child_span = self.span(child)
            piece, child_end = self.node(child, a, b)
            out += [self.text[at : child_span.start], piece]
            at = child_end
        end = max(at, self.end(span))
        out.append(self.text[at:end])
        return "".join(out), end

    def end(self, span: Span) -> int:
        """End of a node's own text (a block scalar's final line breaks are not its own)."""
        return span.start + len(self.text[span.start : span.end].rstrip())

    def entries(
        self, path: Path, span: Span, old: dict[Any, Any], new: dict[Any, Any]
    ) -> tuple[str, int]:
        """A block mapping whose keys changed: its entries, with their comments, reassembled.

        Each old entry owns its lines (and the comment lines above it); an entry kept (or
        renamed at the same position) is rewritten inside its lines, a new entry is dumped.
        """
        old_parts = [path_part(k) for k in old]
        new_parts = [path_part(k) for k in new]
        chunks = self.chunks(path, span, old_parts)
        pieces = []
        for j, (part, value) in enumerate(zip(new_parts, new.values(), strict=True)):
            if part in old_parts:
                source, renamed = old_parts.index(part), None
            elif j < len(old_parts) and old_parts[j] not in new_parts:
                source, renamed = j, part
            else:
                self.changed.append((*path, part))
                pieces.append(dump_block({_key(new, part): value}, span.column, flow=False))
                continue
            old_part = old_parts[source]
            old_value = old[_key(old, old_part)]
            pieces.append(self.entry(path, old_part, chunks[source], old_value, value, renamed))
        indent = " " * span.column
        body = "\n".join(
            p if k == 0 else indent + p
            for k, p in enumerate(_unindent(piece, span.column) for piece in pieces)
        )
        return body, chunks[-1][1]

    def chunks(self, path: Path, span: Span, parts: list[str]) -> list[tuple[int, int]]:
        """``[start, end)`` of each entry's lines: comment lines above it, up to its line end."""
        bounds = []
        start = span.start
        for part in parts:
            value_end = self.end(self.span((*path, part)))
            line_end = self.text.find("\n", value_end)
            line_end = len(self.text) if line_end < 0 else line_end
            bounds.append((start, line_end))
            start = line_end + 1
        return bounds

    def entry(
        self,
        path: Path,
        part: str,
        chunk: tuple[int, int],
        old: Any,
        new: Any,
        renamed: str | None,
    ) -> str:
        entry_path = (*path, part)
        key_span, value_span = self.keys[entry_path], self.span(entry_path)
        head = self.text[chunk[0] : key_span.start]
        key_text = self.text[key_span.start : key_span.end]
        if renamed is not None:
            self.changed.append((*path, renamed))
            key_text = scalar_text(renamed, flow=False)
        between = self.text[key_span.end : value_span.start]
        value_text, value_end = self.node((*path, part), old, new)
        tail = self.text[value_end : chunk[1]]
        return head + key_text + between + value_text + tail


def _key(mapping: dict[Any, Any], part: str) -> Any:
    return next(k for k in mapping if path_part(k) == part)


def _unindent(piece: str, column: int) -> str:
    """A chunk's text with the indentation of its first line taken off (``column`` spaces)."""
    lines = piece.split("\n")
    first = lines[0]
    if first[:column].strip() == "":
        first = first[column:] if len(first) >= column else first.lstrip(" ")
    return "\n".join([first, *lines[1:]])


def apply_edits(text: str, old: Any, new: Any, located: Spans | None = None) -> Edit:
    """Write ``new`` into ``text`` (which holds ``old``), changing only what differs.

    Parameters
    ----------
    text : str
        The original YAML document.
    old : Any
        Its data, as :func:`fuzzyrled.io.yamlreader.read_yaml` read it.
    new : Any
        The edited data (plain dicts, lists and scalars).
    located : Spans, optional
        ``spans(text)``, when the caller keeps it for many edits of one text.

    Returns
    -------
    Edit
    """
    if _same(old, new):
        return Edit(text, True, ())
    writer = _Writer(text, located)
    try:
        root = writer.span(())
        body, end = writer.node((), old, new)
    except _Opaque:
        whole = yaml.dump(new, Dumper=_Dumper, sort_keys=False, width=100, allow_unicode=True)
        return Edit(whole, False, ((),))
    return Edit(text[: root.start] + body + text[end:], True, tuple(writer.changed))
