"""JSON Schemas (draft-07) of the file formats, for editors' completion and checks.

:func:`json_schema` turns a pydantic model into the JSON Schema that editors' YAML plugins
implement (draft-07), described from the model's numpydoc docstrings; :func:`ruleset_schema` is
that of a ruleset file, with the names of variables and terms checked as the rule parser reads
them. ``fuzzyrled schema`` prints them.

Examples
--------
>>> schema = ruleset_schema()
>>> schema["title"], sorted(schema["required"])
('fuzzyrled ruleset', ['inputs', 'name', 'outputs'])
"""

from __future__ import annotations

import inspect
import re
from collections.abc import Iterator
from typing import Any, get_args

from pydantic import BaseModel

__all__ = ["DRAFT_07", "INFINITY_PATTERN", "json_schema", "ruleset_schema"]

DRAFT_07 = "http://json-schema.org/draft-07/schema#"
"""The ``$schema`` of every schema written here."""
INFINITY_PATTERN = r"^\s*[+-]?(\.?[iI][nN][fF]|[iI][nN][fF][iI][nN][iI][tT][yY])\s*$"
"""The spelled-out infinities the term parameters accept (``inf``, ``-.inf``, ``+Infinity``...)."""


def json_schema(model: type[BaseModel], *, title: str) -> dict[str, Any]:
    """The JSON Schema (draft-07) of a pydantic model, for editors.

    Descriptions come from the numpydoc docstrings (class summaries, ``Attributes`` entries);
    fields that accept infinities also accept them spelled out (``"-inf"``); every
    discriminated model requires its ``type``.

    Parameters
    ----------
    model : type of pydantic.BaseModel
        The model of a file's top level.
    title : str
        The schema's ``title``.

    Returns
    -------
    dict
        JSON-ready: ``$schema`` (:data:`DRAFT_07`), ``title``, the model's schema and its
        ``definitions``.

    Examples
    --------
    >>> from fuzzyrled.model import Ruleset
    >>> s = json_schema(Ruleset, title="ruleset")
    >>> s["$schema"], sorted(s["required"])
    ('http://json-schema.org/draft-07/schema#', ['inputs', 'name', 'outputs'])
    """
    schema = model.model_json_schema(by_alias=True)
    defs = schema.pop("$defs", {})
    classes = _model_classes(model)
    for name, sub in [*defs.items(), (model.__name__, schema)]:
        if name in classes:
            _describe(sub, classes[name])
    schema.pop("title", None)
    result = {"$schema": DRAFT_07, "title": title, **schema}
    if defs:
        result["definitions"] = defs
    converted: dict[str, Any] = _draft_07(result)
    return converted


def ruleset_schema() -> dict[str, Any]:
    """The JSON Schema of a ruleset file (see :func:`json_schema`), with names checked.

    Returns
    -------
    dict
        The schema of :class:`fuzzyrled.model.Ruleset`, whose variable, term and table-row
        names must match :data:`fuzzyrled.model.NAME_PATTERN`.

    Examples
    --------
    >>> ruleset_schema()["properties"]["defuzzifier"]["anyOf"][1]["enum"][:2]
    ['centroid', 'bisector']
    """
    from fuzzyrled.model import NAME_PATTERN, Ruleset

    schema = json_schema(Ruleset, title="fuzzyrled ruleset")
    names = {"pattern": NAME_PATTERN.pattern}
    defs = schema["definitions"]
    for props, key in [
        (schema["properties"], "inputs"),
        (schema["properties"], "outputs"),
        (defs["InputVariable"]["properties"], "terms"),
        (defs["OutputVariable"]["properties"], "terms"),
        (defs["RuleTable"]["properties"], "cells"),
    ]:
        props[key]["propertyNames"] = names
    return schema


# ------------------------------------------------------------------------------ the models


def _models_in(annotation: Any) -> Iterator[type[BaseModel]]:
    """The pydantic models an annotation names (``X | None``, ``dict[str, X]``, ...)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation
        return
    for arg in get_args(annotation):
        yield from _models_in(arg)


def _model_classes(model: type[BaseModel]) -> dict[str, type[BaseModel]]:
    """Every model reachable from ``model``'s fields, by class name (pydantic's ``$defs`` keys)."""
    found: dict[str, type[BaseModel]] = {}
    stack = [model]
    while stack:
        cls = stack.pop()
        if cls.__name__ not in found:
            found[cls.__name__] = cls
            for info in cls.model_fields.values():
                stack.extend(_models_in(info.annotation))
    return found


# ------------------------------------------------------------------------------ descriptions


def _plain_rst(text: str) -> str:
    """Docstring text without reST roles and literals, on one line."""
    text = re.sub(r":\w+:`~?(?:[\w.]*\.)?([^`]+)`", r"\1", text)
    return " ".join(text.replace("``", "").split())


def _doc_parts(cls: type) -> tuple[str, dict[str, str]]:
    """A class docstring's summary paragraph and its numpydoc ``Attributes`` entries."""
    lines = (inspect.getdoc(cls) or "").splitlines()
    blank = lines.index("") if "" in lines else len(lines)
    entries: dict[str, str] = {}
    fallback: dict[str, str] = {}
    section, names = "", list[str]()
    for i, line in enumerate(lines):
        underlined = i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}
        if underlined and line.strip():
            section, names = line.strip(), []
        elif section != "Attributes" or set(line.strip()) <= {"-"}:
            continue
        elif not line[0].isspace():
            names = [n.strip() for n in line.split(" : ")[0].split(",")]
            kind = line.partition(" : ")[2]
            if " " in kind:  # "Defuzzifier (a bare string is ...)": prose in the type
                fallback.update(dict.fromkeys(names, kind))
        else:
            for name in names:
                entries[name] = f"{entries.get(name, '')} {line.strip()}"
    summary = _plain_rst(" ".join(lines[:blank]))
    return summary, {k: _plain_rst(v) for k, v in {**fallback, **entries}.items()}


def _shorthand(cls: type[BaseModel], name: str) -> list[str]:
    """The ``type`` names a field also accepts as a bare string, if a before-validator allows it.

    A field holding a model with a ``type: Literal[...]`` field and a ``mode="before"``
    validator (``defuzzifier: centroid`` for ``defuzzifier: {type: centroid}``) accepts them.
    """
    validators = cls.__pydantic_decorators__.field_validators.values()
    if not any(name in v.info.fields and v.info.mode == "before" for v in validators):
        return []
    sub = next(_models_in(cls.model_fields[name].annotation), None)
    if sub is None or "type" not in sub.model_fields:
        return []
    return [v for v in get_args(sub.model_fields["type"].annotation) if isinstance(v, str)]


def _field_docs(cls: type[BaseModel]) -> tuple[str, dict[str, str]]:
    """The class summary and the ``Attributes`` entries of the class and its model bases."""
    summary, entries = _doc_parts(cls)
    for base in cls.__mro__[1:]:
        if isinstance(base, type) and base.__doc__ and hasattr(base, "model_fields"):
            for key, text in _doc_parts(base)[1].items():
                entries.setdefault(key, text)
    return summary, entries


def _describe(sub: dict[str, Any], cls: type[BaseModel]) -> None:
    """Add descriptions, spelled-out infinities and shorthands to one model's schema ``sub``."""
    from fuzzyrled.terms import ExtendedReal

    summary, entries = _field_docs(cls)
    if summary:
        sub["description"] = summary
    infinite = list(getattr(ExtendedReal, "__metadata__", ()))
    for name, info in cls.model_fields.items():
        prop = sub.get("properties", {}).get(info.alias or name)
        if prop is None:
            continue
        doc = info.description or entries.get(name) or entries.get(info.alias or "")
        if doc and "description" not in prop:
            prop["description"] = doc
        if infinite and all(m in info.metadata for m in infinite) and prop.get("type") == "number":
            del prop["type"]
            prop["anyOf"] = [{"type": "number"}, {"type": "string", "pattern": INFINITY_PATTERN}]
        _allow_shorthand(prop, _shorthand(cls, name))
    const_type = sub.get("properties", {}).get("type", {})
    if "const" in const_type and "type" not in sub.get("required", []):
        sub["required"] = ["type", *sub.get("required", [])]


def _allow_shorthand(prop: dict[str, Any], choices: list[str]) -> None:
    """Let a model-valued property ``prop`` also be one of the bare strings ``choices``."""
    if not choices:
        return
    string = {"type": "string", "enum": choices}
    if "$ref" in prop:
        prop["anyOf"] = [{"$ref": prop.pop("$ref")}, string]
    elif "anyOf" in prop:
        prop["anyOf"].append(string)


def _draft_07(node: Any) -> Any:
    """Rewrite pydantic's 2020-12 output as draft-07 (what editors' YAML plugins implement)."""
    if isinstance(node, list):
        return [_draft_07(v) for v in node]
    if isinstance(node, str):
        return node.replace("#/$defs/", "#/definitions/")
    if not isinstance(node, dict):
        return node
    out = {k: _draft_07(v) for k, v in node.items()}
    if "prefixItems" in out:
        rest = out.pop("items", False)
        out["items"] = out.pop("prefixItems")
        out["additionalItems"] = rest
    return out
