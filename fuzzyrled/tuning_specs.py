"""What a tuning may change, as text: ``inputs.NAME.terms``, ``rules.weights``, frozen terms.

The same items are read from ``fuzzyrled tune --tune/--freeze`` and from a ruleset's ``tuning:``
block (:class:`fuzzyrled.model.Tuning`); :func:`tune_target` and :func:`freeze_target` read one
item (a ValueError says what is wrong, without naming the option, which the caller adds) and
:func:`tuning_issues` checks a block's items against the ruleset, each issue at its field path.
This module reads variables through plain mappings, so the model can import it.

Examples
--------
>>> variables = {"inputs": {"d": {"CL": None, "CR": None}}, "outputs": {"F": {"LS": None}}}
>>> tune_target("inputs.d.terms", variables), freeze_target("inputs.d.terms.CL", variables)
(('inputs', 'd'), ('inputs', 'd', 'CL'))
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from fuzzyrled.errors import Issue, expected_one_of

__all__ = ["WEIGHTS", "freeze_target", "tune_target", "tuning_issues"]

WEIGHTS = "rules.weights"
"""The item that frees the trailing ``with W`` weight of every rule sentence."""

Variables = Mapping[str, Mapping[str, Mapping[str, Any]]]
"""``{"inputs": {name: terms}, "outputs": {name: terms}}`` (terms: name -> term)."""


def tune_target(spec: str, variables: Variables) -> tuple[str, str]:
    """``(group, variable)`` of an ``inputs.NAME.terms`` / ``outputs.NAME.terms`` item.

    Raises
    ------
    ValueError
        Not of that form, or an unknown variable (with the valid names).
    """
    parts = spec.strip().split(".")
    if len(parts) != 3 or parts[0] not in ("inputs", "outputs") or parts[2] != "terms":
        raise ValueError(
            f"expected inputs.NAME.terms, outputs.NAME.terms or {WEIGHTS}, got {spec!r}"
        )
    names = list(variables[parts[0]])
    if parts[1] not in names:
        raise ValueError(expected_one_of(parts[0][:-1], parts[1], names))
    return parts[0], parts[1]


def freeze_target(spec: str, variables: Variables) -> tuple[str, str, str]:
    """``(group, variable, term)`` of an ``inputs.NAME.terms.TERM`` item.

    Raises
    ------
    ValueError
        Not of that form, or an unknown variable or term (with the valid names).
    """
    parts = spec.strip().split(".")
    if len(parts) != 4 or parts[2] != "terms":
        raise ValueError(f"expected inputs.NAME.terms.TERM, got {spec!r}")
    group, name = tune_target(".".join(parts[:3]), variables)
    terms = list(variables[group][name])
    if parts[3] not in terms:
        raise ValueError(expected_one_of("term", parts[3], terms))
    return group, name, parts[3]


def tuning_issues(
    tune: Sequence[str], freeze: Sequence[str], variables: Variables, sentences: Sequence[str]
) -> Iterator[Issue]:
    """Every unknown or malformed item of a ``tuning:`` block, at ``tuning.tune[i]`` etc."""
    from fuzzyrled.io.patch import sentence_weight

    for i, spec in enumerate(tune):
        if spec.strip() == WEIGHTS:
            if not any(sentence_weight(s) for s in sentences):
                yield Issue(f"{WEIGHTS}: no rule sentence ends in 'with WEIGHT'",
                            ("tuning", "tune", i), value=spec)
            continue
        try:
            tune_target(spec, variables)
        except ValueError as exc:
            yield Issue(str(exc), ("tuning", "tune", i), value=spec)
    for i, spec in enumerate(freeze):
        try:
            freeze_target(spec, variables)
        except ValueError as exc:
            yield Issue(str(exc), ("tuning", "freeze", i), value=spec)
