"""The rulesets shipped with fuzzyrled (package data: found from a checkout and from a wheel)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from fuzzyrled.errors import FuzzyError, suggest


def names() -> list[str]:
    """Names of the built-in rulesets (file stems), sorted."""
    root = resources.files(__name__)
    return sorted(p.name[: -len(".yaml")] for p in root.iterdir() if p.name.endswith(".yaml"))


def path(name: str) -> Path:
    """File of the built-in ruleset ``name`` (with or without ``.yaml``).

    Raises
    ------
    fuzzyrled.errors.FuzzyError
        For an unknown name, listing the valid ones.
    """
    stem = name[: -len(".yaml")] if name.endswith(".yaml") else name
    available = names()
    if stem not in available:
        raise FuzzyError(
            f"unknown built-in ruleset '{name}' (expected one of {', '.join(available)}"
            f"{suggest(stem, available)})"
        )
    return Path(str(resources.files(__name__).joinpath(f"{stem}.yaml")))
