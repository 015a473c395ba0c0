"""Ruleset files in any supported format, chosen by extension.

=================  ==========================================================
extension          format
=================  ==========================================================
``.yaml``, ``.yml``  fuzzyrled's YAML (:mod:`fuzzyrled.io.yaml`)
``.fll``           the FuzzyLite Language (:mod:`fuzzyrled.io.fll`)
``.fis``           MATLAB Fuzzy Logic Toolbox (:mod:`fuzzyrled.io.fis`)
``.fcl``           IEC 61131-7 Fuzzy Control Language (:mod:`fuzzyrled.io.fcl`)
=================  ==========================================================

Every format module offers ``loads(text, filename) -> Ruleset`` and ``dumps(ruleset) -> str``.

Examples
--------
>>> format_of("tipper.FLL")
'fll'
>>> import fuzzyrled
>>> text = dumps(fuzzyrled.load_builtin("tipper"), "fcl")
>>> loads(text, "fcl").name
'tipper'
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from types import ModuleType
from typing import Final

from fuzzyrled.errors import FuzzyError, RulesetError, expected_one_of
from fuzzyrled.model import Ruleset

__all__ = [
    "EXTENSIONS",
    "FORMATS",
    "convert",
    "dump",
    "dumps",
    "dumps_to",
    "format_of",
    "load",
    "loads",
]

EXTENSIONS: Final[dict[str, str]] = {
    ".yaml": "yaml",
    ".yml": "yaml",
    ".fll": "fll",
    ".fis": "fis",
    ".fcl": "fcl",
}
"""File extension (lower case) -> format name."""

FORMATS: Final[tuple[str, ...]] = ("yaml", "fll", "fis", "fcl")
"""The format names."""


def format_of(path: str | os.PathLike[str]) -> str:
    """The format of a file, from its extension (case-insensitive).

    Raises
    ------
    fuzzyrled.errors.FuzzyError
        For an extension no format has, listing the valid ones.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in EXTENSIONS:
        raise FuzzyError(
            f"{os.fspath(path)}: "
            + expected_one_of("ruleset file extension", suffix or "(none)", list(EXTENSIONS))
        )
    return EXTENSIONS[suffix]


def _module(fmt: str) -> ModuleType:
    if fmt not in FORMATS:
        raise FuzzyError(expected_one_of("format", fmt, FORMATS))
    return importlib.import_module(f"fuzzyrled.io.{fmt}")


def loads(text: str, fmt: str, filename: str | None = None) -> Ruleset:
    """Read a ruleset from text in format ``fmt`` (``yaml``, ``fll``, ``fis``, ``fcl``)."""
    ruleset: Ruleset = _module(fmt).loads(text, filename)
    return ruleset


def dumps(ruleset: Ruleset, fmt: str) -> str:
    """Write a ruleset as text in format ``fmt``."""
    text: str = _module(fmt).dumps(ruleset)
    return text


def dumps_to(ruleset: Ruleset, path: str | os.PathLike[str]) -> str:
    """The text of ``ruleset`` in the format of ``path``'s extension (nothing is written).

    Raises
    ------
    fuzzyrled.errors.RulesetError
        For a construct that format cannot express, each issue prefixed with ``path``.
    """
    try:
        return dumps(ruleset, format_of(path))
    except RulesetError as exc:
        raise exc.located(os.fspath(path), None, None) from None


def load(path: str | os.PathLike[str]) -> Ruleset:
    r"""Read a ruleset file, in the format its extension names.

    Raises
    ------
    fuzzyrled.errors.RulesetError
        Every problem in the file, with ``file:line:column``.
    fuzzyrled.errors.FuzzyError
        For an unknown extension.
        An unreadable file, a FIFO or a device, a file over the size bound or bytes that are
        not UTF-8 are :class:`~fuzzyrled.errors.RulesetError`\ s too, naming the file (see
        :func:`fuzzyrled.io.reading.read_text_file`).
    """
    ruleset: Ruleset = _module(format_of(path)).load(path)
    return ruleset


def dump(ruleset: Ruleset, path: str | os.PathLike[str]) -> None:
    """Write a ruleset to a file, in the format its extension names."""
    Path(path).write_text(dumps_to(ruleset, path), encoding="utf-8")


def convert(source: str | os.PathLike[str], target: str | os.PathLike[str]) -> Ruleset:
    """Read ``source`` and write it to ``target``, formats by extension; returns the ruleset.

    The target is written only when the whole conversion succeeded.
    """
    ruleset = load(source)
    text = dumps_to(ruleset, target)
    Path(target).write_text(text, encoding="utf-8")
    return ruleset
