"""Rulesets in YAML: load with located errors, dump readable files.

Loading is safe (no tags beyond YAML's standard types, nothing is ever evaluated), rejects
duplicate keys, and bounds the size, depth and alias expansion of a document (see
:mod:`fuzzyrled.io.yamlreader`). Every error names ``file:line:column`` and the field path.

Examples
--------
>>> from fuzzyrled.io import yaml as fyaml
>>> rs = fyaml.load_builtin("rled_avoidance")
>>> fyaml.loads(fyaml.dumps(rs)) == rs
True
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import yaml

from fuzzyrled.errors import Issue, RulesetError
from fuzzyrled.io.issues import validate
from fuzzyrled.io.located import YamlDocument
from fuzzyrled.io.yamlreader import read_yaml, read_yaml_file
from fuzzyrled.model import Ruleset


def from_document(doc: YamlDocument) -> Ruleset:
    """Validate a read YAML document as a ruleset (errors located in the document)."""
    if not isinstance(doc.data, dict):
        found = "an empty document" if doc.data is None else type(doc.data).__name__
        raise RulesetError(
            [
                Issue(
                    f"expected a mapping with name, inputs, outputs and rules, got {found}",
                    file=doc.filename,
                    line=1,
                    column=1,
                )
            ]
        )
    return validate(Ruleset, doc)


def loads(text: str, filename: str | None = None) -> Ruleset:
    """Parse a ruleset from YAML text.

    Parameters
    ----------
    text : str
        The YAML document.
    filename : str, optional
        Name used in error messages.

    Returns
    -------
    Ruleset

    Raises
    ------
    fuzzyrled.errors.RulesetError
        Every problem found, each with line, column and field path.
    """
    return from_document(read_yaml(text, filename))


def load(path: str | os.PathLike[str]) -> Ruleset:
    """Load a ruleset from a YAML file (see :func:`loads`)."""
    return from_document(read_yaml_file(path))


def builtin_names() -> list[str]:
    """Names of the rulesets shipped with the package."""
    import rulesets

    return rulesets.names()


def builtin_path(name: str) -> Path:
    """Path of a built-in ruleset file."""
    import rulesets

    return rulesets.path(name)


def load_builtin(name: str) -> Ruleset:
    """Load a ruleset shipped with the package by name (e.g. ``"rled_avoidance"``)."""
    return load(builtin_path(name))


class _Dumper(yaml.SafeDumper):
    """Block mappings, flow-style lists of scalars (ranges, table rows stay on one line)."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any] | tuple[Any, ...]) -> yaml.Node:
    scalars = all(not isinstance(v, (dict, list, tuple)) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=scalars)


_NUMBER_LIKE = re.compile(r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?")


def _represent_str(dumper: yaml.SafeDumper, data: str) -> yaml.Node:
    # '1e3' would be written plain (a string in YAML 1.1) and read back as a number (YAML 1.2)
    style = "|" if "\n" in data else ("'" if _NUMBER_LIKE.fullmatch(data) else None)
    return dumper.represent_scalar("tag:yaml.org,2002:str", data, style=style)


_Dumper.add_representer(list, _represent_list)
_Dumper.add_representer(tuple, _represent_list)
_Dumper.add_representer(str, _represent_str)


def dumps(ruleset: Ruleset) -> str:
    """Render a ruleset as YAML text that :func:`loads` reads back to an equal model."""
    text: str = yaml.dump(
        ruleset.to_data(), Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=100
    )
    return text


def dump(ruleset: Ruleset, path: str | os.PathLike[str]) -> None:
    """Write a ruleset to a YAML file."""
    Path(path).write_text(dumps(ruleset), encoding="utf-8")
