"""pydantic's validation errors as located issues: file, line, column, field path, message.

:func:`validate` runs a pydantic model over the data of a
:class:`~fuzzyrled.io.located.YamlDocument`; :func:`issues_from_validation_error` turns each
error into an :class:`~fuzzyrled.errors.Issue` whose message says what was expected (with the
nearest valid name) and whose position is that of the offending value; :func:`locate_issues`
places issues that a validator raised with a path only.
"""

from __future__ import annotations

import re
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any, TypeVar, Union

import pydantic

from fuzzyrled.errors import (
    Issue,
    Path,
    PathPart,
    RulesetError,
    RuleSyntaxError,
    TextOffset,
    expected_one_of,
    short_repr,
)
from fuzzyrled.io.located import MISSING, YamlDocument, child_at, value_at

__all__ = ["issues_from_validation_error", "locate_issues", "validate"]

M = TypeVar("M", bound=pydantic.BaseModel)


def _loc_to_path(loc: Sequence[PathPart], data: Any, *, keep_last: bool) -> Path:
    """Document path of a pydantic ``loc``: union labels and ``[key]`` markers are dropped."""
    path: list[PathPart] = []
    node = data
    for i, part in enumerate(loc):
        child, name = child_at(node, part)
        if child is not MISSING:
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
    if kind == "too_short" and isinstance(err.get("input"), dict | list):
        least = (err.get("ctx") or {}).get("min_length", 1)
        return f"expected at least {least} item{'s' * (least != 1)}, got {len(err['input'])}", ()
    text: str = err["msg"]
    for prefix in ("Value error, ", "Assertion failed, "):
        if text.startswith(prefix):
            return text[len(prefix) :], ()
    return f"{text} (got {short_repr(err['input'])})", ()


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
    >>> from fuzzyrled.io.yamlreader import read_yaml
    >>> doc = read_yaml("n: [1, x]\n", "p")
    >>> try:
    ...     P.model_validate(doc.data)
    ... except pydantic.ValidationError as exc:
    ...     print(issues_from_validation_error(exc, doc)[0])
    p:1:8: n[1]: Input should be a valid integer, unable to parse string as an integer (got 'x')
    """
    data = doc.data if doc is not None else MISSING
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
        value = None if err["type"] == "missing" else value_at(err["input"], suffix)
        base = (*base, *suffix)
        issue = Issue(message, base, value=None if value is MISSING else value)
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

    An issue whose ``value`` is a :class:`~fuzzyrled.errors.TextOffset` is placed at that
    character of the string at its path
    (:meth:`~fuzzyrled.io.located.YamlDocument.scalar_offset_mark`); others at
    :meth:`~fuzzyrled.io.located.YamlDocument.locate`.
    A position an issue already has is kept.

    Examples
    --------
    >>> from fuzzyrled.io.yamlreader import read_yaml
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
        The document read by :func:`~fuzzyrled.io.yamlreader.read_yaml`.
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
    >>> from fuzzyrled.io.yamlreader import read_yaml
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
