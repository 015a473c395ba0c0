"""Writing FLL: the :func:`dumps` behind :func:`fuzzyrled.io.fll.dumps`.

Numbers are written in shortest round-trip form, units as ``# units:`` comments (fuzzylite
ignores comments; :func:`fuzzyrled.io.fll.loads` reads them back). A construct FLL cannot express
is a :class:`~fuzzyrled.errors.RulesetError` naming it: a consequent weight, ``not`` before a
parenthesis. A policy it has no word for is written as the nearest FLL with a
:class:`~fuzzyrled.io.foreign.ConversionWarning`: ``out_of_range: error`` (as
``lock-range: false``), ``no_fire: error`` (as ``default: nan``); a rule whose hedged consequent
is followed by others is written as one rule per consequent, since fuzzylite would apply the
hedges to the later consequents too.

Examples
--------
>>> import fuzzyrled
>>> text = dumps(fuzzyrled.load_builtin("tipper"))
>>> text.splitlines()[0]
'Engine: tipper'
"""

from __future__ import annotations

import math
import warnings
from typing import Any

from fuzzyrled.errors import Issue, RulesetError
from fuzzyrled.io.fll_names import ACTIVATIONS, DEFUZZIFIERS, FAMILIES, SNORMS, TNORMS
from fuzzyrled.io.foreign import ConversionWarning, number_text
from fuzzyrled.model import Ruleset
from fuzzyrled.rules import (
    And,
    Assignment,
    Expr,
    Not,
    Or,
    Proposition,
    Rule,
    format_rule,
    propositions,
)

__all__ = ["dumps"]

_LEVELS = ("constant", "linear", "function")


_FLL_NAME = {kind: name for name, (kind, _) in FAMILIES.items()}
_TNORM_NAME = {v: k for k, v in TNORMS.items()}
_SNORM_NAME = {v: k for k, v in SNORMS.items()}
_DEFUZZ_NAME = {v: k for k, v in DEFUZZIFIERS.items()}
_ACTIVATION_NAME = {v: k for k, v in ACTIVATIONS.items()}


def _term_text(name: str, term: Any, inputs: tuple[str, ...]) -> str:
    kind = term.type
    family = _FLL_NAME[kind]
    if kind == "function":
        return f"{name} Function {term.formula}" + _height(term)
    if kind == "linear":
        values = [term.coefficients.get(i, 0.0) for i in inputs] + [term.constant]
    elif kind == "points":
        values = [v for point in term.points for v in point]
    else:
        values = [getattr(term, f) for f in FAMILIES[family][1]]
    return " ".join([name, family, *map(number_text, values)]) + _height(term)


def _height(term: Any) -> str:
    height = getattr(term, "height", 1.0)
    return "" if height == 1.0 else f" {number_text(height)}"


def _one_line(text: str, what: str) -> str:
    if "\n" in text:
        warnings.warn(f"{what}: FLL descriptions are one line", ConversionWarning, stacklevel=4)
    return " ".join(text.split())


def _variable_lines(kind: str, name: str, var: Any, lock: bool) -> list[str]:
    lines = [f"{kind}: {name}"]
    if var.description:
        lines.append(f"  description: {_one_line(var.description, name)}")
    if var.units:
        lines.append(f"  # units: {var.units}")
    lo, hi = var.range
    lines += ["  enabled: true", f"  range: {number_text(lo)} {number_text(hi)}"]
    lines.append(f"  lock-range: {'true' if lock else 'false'}")
    return lines


def _output_lines(rs: Ruleset, name: str) -> list[str]:
    var = rs.outputs[name]
    lines = _variable_lines("OutputVariable", name, var, var.clip)
    defuzz = rs.output_defuzzifier(name)
    aggregation = rs.output_aggregation(name)
    if not defuzz.is_weighted:
        aggregation = aggregation or "max"
        text = f"{_DEFUZZ_NAME[defuzz.type]} {defuzz.resolution}"
    else:
        monotonic = not all(t.type in _LEVELS for t in var.terms.values())
        text = f"{_DEFUZZ_NAME[defuzz.type]} {'Tsukamoto' if monotonic else 'TakagiSugeno'}"
    lines.append(f"  aggregation: {_SNORM_NAME[aggregation] if aggregation else 'none'}")
    lines.append(f"  defuzzifier: {text}")
    if var.no_fire == "error":
        warnings.warn(
            f"output '{name}': FLL has no 'no_fire: error'; written as default nan",
            ConversionWarning,
            stacklevel=3,
        )
    default = var.default if var.no_fire in ("default", "hold") else math.nan
    lines.append(f"  default: {number_text(default)}")
    lines.append(f"  lock-previous: {'true' if var.no_fire == 'hold' else 'false'}")
    return lines


def _fll_expr(expr: Expr, path: tuple[str | int, ...]) -> Expr:
    """The antecedent with ``not P`` as the hedge form ``x is not T`` (FLL has no prefix not)."""
    if isinstance(expr, Proposition):
        return expr
    if isinstance(expr, Not):
        inner = expr.operand
        if isinstance(inner, Proposition):
            return Proposition(inner.variable, inner.term, ("not", *inner.hedges))
        raise RulesetError(
            [Issue("FLL cannot express 'not' before a parenthesis (only 'x is not T')", path)]
        )
    operands = tuple(_fll_expr(o, path) for o in expr.operands)
    return And(operands) if isinstance(expr, And) else Or(operands)


def _rule_lines(rule: Rule, path: tuple[str | int, ...], general: bool) -> list[str]:
    """FLL rule texts of one rule (more than one when fuzzylite would leak hedges)."""
    if any(a.weight != 1.0 for a in rule.consequents):
        raise RulesetError(
            [Issue("FLL cannot express a consequent weight (only a rule weight)", path)]
        )
    antecedent = _fll_expr(rule.antecedent, path)
    for p in propositions(antecedent):
        if "any" in p.hedges and p.hedges[-1] != "any":
            raise RulesetError([Issue("FLL needs 'any' as the last hedge", path)])
    unleaked = _unleak(rule.consequents)
    groups = [unleaked] if unleaked is not None else [rule.consequents]
    if unleaked is None:
        if not general:
            raise RulesetError(
                [Issue("FLL cannot express hedged consequents before others in one rule "
                       "(fuzzylite applies them to the later ones too) with this activation",
                       path)]
            )  # fmt: skip
        warnings.warn(
            f"{'.'.join(map(str, path))}: written as one FLL rule per consequent, since "
            "fuzzylite applies a consequent's hedges to the consequents after it",
            ConversionWarning,
            stacklevel=4,
        )
        groups = [(a,) for a in rule.consequents]
    return [format_rule(Rule(antecedent, g, weight=rule.weight)) for g in groups]


def _unleak(consequents: tuple[Assignment, ...]) -> tuple[Assignment, ...] | None:
    """Consequents whose hedges fuzzylite's in-place hedging turns back into these, or None.

    fuzzylite hedges the degree in place, so consequent ``k`` receives the hedges written on
    consequents ``0..k``. That reproduces our (independent) hedges exactly when each
    consequent's hedges end with the previous one's: then only the new ones are written.
    """
    out: list[Assignment] = []
    before: tuple[str, ...] = ()
    for a in consequents:
        cut = len(a.hedges) - len(before)
        if cut < 0 or a.hedges[cut:] != before:
            return None
        out.append(Assignment(a.variable, a.term, a.hedges[:cut], weight=a.weight))
        before = a.hedges
    return tuple(out)


def _activation_text(rs: Ruleset) -> str:
    act = rs.operators.activation
    name = _ACTIVATION_NAME[act.type]
    if act.type in ("first", "last"):
        return f"{name} {act.rules} {number_text(act.threshold)}"
    if act.type in ("highest", "lowest"):
        return f"{name} {act.rules}"
    if act.type == "threshold":
        return f"{name} {act.comparator} {number_text(act.threshold)}"
    return name


def dumps(ruleset: Ruleset) -> str:
    """Write a ruleset as FLL text that fuzzylite (and :func:`loads`) read with the same meaning.

    Raises
    ------
    fuzzyrled.errors.RulesetError
        For a construct FLL cannot express, naming it and the rule's path.

    Warns
    -----
    ConversionWarning
        For ``out_of_range: error`` (written as ``lock-range: false``) and ``no_fire: error``
        (written as ``default: nan``).
    """
    rs = ruleset
    inputs = tuple(rs.inputs)
    lines = [f"Engine: {rs.name}"]
    if rs.description:
        lines.append(f"  description: {_one_line(rs.description, 'ruleset')}")
    for name, var in rs.inputs.items():
        if var.out_of_range == "error":
            warnings.warn(
                f"input '{name}': FLL has no 'out_of_range: error'; written as lock-range: false",
                ConversionWarning,
                stacklevel=2,
            )
        lines += _variable_lines("InputVariable", name, var, var.out_of_range == "clamp")
        lines += [f"  term: {_term_text(t, term, inputs)}" for t, term in var.terms.items()]
    for name, out_var in rs.outputs.items():
        lines += _output_lines(rs, name)
        lines += [f"  term: {_term_text(t, term, inputs)}" for t, term in out_var.terms.items()]
    ops = rs.operators
    lines += [
        "RuleBlock: rules",
        "  enabled: true",
        f"  conjunction: {_TNORM_NAME[ops.and_]}",
        f"  disjunction: {_SNORM_NAME[ops.or_]}",
        f"  implication: {_TNORM_NAME[ops.implication]}",
        f"  activation: {_activation_text(rs)}",
    ]
    general = ops.activation.type == "general"
    for sourced in rs.parsed_rules:
        path = tuple(sourced.path)
        lines += [f"  rule: {text}" for text in _rule_lines(sourced.rule, path, general)]
    return "\n".join(lines) + "\n"
