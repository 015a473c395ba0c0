"""What the studio's page draws, computed by the library: term curves, the surface, the rule viewer.

Every function takes a validated ruleset (or its compiled controller) and returns plain,
JSON-ready data; large arrays travel as base64 of little-endian float32 (or uint8) bytes, which the
page decodes into typed arrays without parsing numbers.

- :func:`term_curves`: each variable's terms sampled over its range (Sugeno terms as levels);
- :func:`surface`: one output over a grid of two inputs, by the controller's batch call (the
  table path when the ruleset qualifies), with the map of points where no rule assigning the
  output fired (from the rule strengths of the reference path) and its no-fire policy;
- :func:`rule_viewer`: the fired rules at one point, each proposition's degree, each consequent's
  degree and level, and each output's aggregate (the reference path ``eval --explain`` uses).
"""

from __future__ import annotations

import base64
from collections.abc import Mapping
from typing import Any

import numpy as np

from fuzzyrled.engine import Controller
from fuzzyrled.errors import FuzzyError, NoRuleFiredError
from fuzzyrled.model import Ruleset
from fuzzyrled.rules import Proposition, literals
from fuzzyrled.terms import is_sugeno_term
from fuzzyrled.types import FloatArray

__all__ = ["MAX_GRID", "b64", "rule_viewer", "surface", "term_curves"]

MAX_GRID = 401
"""Largest grid side the page may ask for (a request for more is refused)."""

REFERENCE_GRID = 61
"""Grid side used instead of a larger one when the ruleset does not qualify for the table path:
the reference path costs about 3 ms per thousand points for the paper's 30 rules (measured with
``benchmarks/bench_studio.py``), so 201 x 201 points would take a tenth of a second a drag."""

CURVE_SAMPLES = 201
"""Samples of each term curve over its variable's range."""


def b64(array: Any, dtype: str = "<f4") -> str:
    """Base64 of an array's bytes as ``dtype`` (little-endian float32 by default).

    Examples
    --------
    >>> b64([1.0, 2.0])
    'AACAPwAAAEA='
    """
    return base64.b64encode(np.ascontiguousarray(array, dtype=dtype).tobytes()).decode("ascii")


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def term_curves(rs: Ruleset, samples: int = CURVE_SAMPLES) -> dict[str, Any]:
    """Each variable's terms over its range.

    Returns
    -------
    dict
        Per variable name: ``range``, ``units``, ``role`` (``input`` / ``output``), ``x``
        (base64 float32, shape (samples,)) and ``terms``: per term ``kind`` (``membership``,
        ``constant``, ``linear`` or another Sugeno family), ``y`` (base64 float32 membership)
        for a fuzzy set, ``level`` for a constant.
    """
    result: dict[str, Any] = {}
    for role, group in (("input", rs.inputs), ("output", rs.outputs)):
        for name, var in group.items():
            lo, hi = var.range
            x = np.linspace(lo, hi, samples)
            terms: dict[str, Any] = {}
            for term_name, term in var.terms.items():
                if is_sugeno_term(term):
                    level = getattr(term, "value", None)
                    terms[term_name] = {"kind": term.type, "level": level}
                else:
                    y = np.nan_to_num(term.membership(x), nan=0.0)
                    terms[term_name] = {"kind": "membership", "y": b64(y)}
            result[name] = {
                "role": role,
                "range": [lo, hi],
                "units": var.units,
                "x": b64(x),
                "terms": terms,
            }
    return result


def surface(
    ctl: Controller,
    x_name: str,
    y_name: str,
    output: str,
    n: int,
    fixed: Mapping[str, float],
) -> dict[str, Any]:
    """One output over an ``n`` x ``n`` grid of two inputs (the others held at ``fixed``).

    Parameters
    ----------
    ctl : Controller
    x_name, y_name : str
        The inputs along the columns and the rows of the grid (the same name twice for a
        one-input ruleset: one row).
    output : str
    n : int
        Grid side, 2 .. :data:`MAX_GRID`; at most :data:`REFERENCE_GRID` off the table path.
    fixed : mapping of str to float
        Values of the other inputs.

    Returns
    -------
    dict
        ``n`` (the grid side used), ``x``, ``y`` (lists of the grid lines), ``z`` (base64
        float32, shape (ny, n), row-major, row ``i`` at ``y[i]``), ``zmin``, ``zmax``, ``nofire``
        (base64 uint8, 1 where no rule assigning the output fired; empty when some rule fires
        everywhere), ``nofire_count``, ``policy`` (the output's no-fire policy and its value).
    """
    rs = ctl.ruleset
    for name in (x_name, y_name):
        if name not in rs.inputs:
            raise FuzzyError(f"surface: unknown input '{name}'")
    if output not in rs.outputs:
        raise FuzzyError(f"surface: unknown output '{output}'")
    if not 2 <= n <= MAX_GRID:
        raise FuzzyError(f"surface: expected a grid side in 2 .. {MAX_GRID}, got {n}")
    if not ctl.factorised:
        n = min(n, REFERENCE_GRID)
    xs = np.linspace(*rs.inputs[x_name].range, n)
    ys = xs[:1] if y_name == x_name else np.linspace(*rs.inputs[y_name].range, n)
    gx, gy = np.meshgrid(xs, ys)
    inputs: dict[str, Any] = {}
    for name, var in rs.inputs.items():
        if name == x_name:
            inputs[name] = gx
        elif name == y_name:
            inputs[name] = gy
        else:
            inputs[name] = np.full(gx.shape, fixed.get(name, 0.5 * sum(var.range)))
    nofire = _no_fire(ctl, inputs, output, x_name, y_name)
    try:
        z = ctl(inputs)[output]
    except NoRuleFiredError:  # the policy is "error": the points where a rule fired only
        z = np.full(gx.shape, np.nan)
        where = nofire == 0
        z[where] = ctl({k: v[where] for k, v in inputs.items()})[output]
    finite = z[np.isfinite(z)]
    out_var = rs.outputs[output]
    return {
        "n": n,
        "x": xs.tolist(),
        "y": ys.tolist(),
        "z": b64(np.nan_to_num(z, nan=0.0)),
        "zmin": float(finite.min()) if finite.size else 0.0,
        "zmax": float(finite.max()) if finite.size else 0.0,
        "nofire": b64(nofire, "u1") if nofire.any() else "",
        "nofire_count": int(nofire.sum()),
        "policy": {"no_fire": out_var.no_fire, "default": _finite(out_var.default)},
    }


def _no_fire(
    ctl: Controller, inputs: Mapping[str, Any], output: str, x_name: str, y_name: str
) -> Any:
    """1 where no rule assigning ``output`` fires: the table's kernel, else the rule strengths."""
    shape = np.shape(inputs[x_name])
    if ctl.factorised and x_name != y_name:
        from fuzzyrled.table import lookup_batch

        rows, columns = (np.ascontiguousarray(inputs[k], float).ravel() for k in (x_name, y_name))
        value, fired = np.empty(rows.size), np.empty(rows.size, dtype=np.bool_)
        lookup_batch(ctl.table(output, row=x_name), rows, columns, value, fired)
        return (~fired).reshape(shape).astype(np.uint8)
    rules = [
        i
        for i, sourced in enumerate(ctl.ruleset.parsed_rules)
        if any(c.variable == output for c in sourced.rule.consequents)
    ]
    strengths = ctl.firing_strengths(inputs)
    fired = np.any(strengths[:, rules] > 0.0, axis=1)  # no rule at all: none fired anywhere
    return (~fired).reshape(shape).astype(np.uint8)


def _degree(rs: Ruleset, prop: Proposition, value: float) -> float:
    """The membership of the input value in the proposition's term (no hedges, no ``not``)."""
    var = rs.inputs[prop.variable]
    term = var.terms.get(prop.term)
    if term is None:  # "x is any"
        return 1.0
    return float(term.membership(value)[0])


def rule_viewer(ctl: Controller, point: Mapping[str, float]) -> dict[str, Any]:
    """The rules that fire at one point and what each contributes.

    Parameters
    ----------
    ctl : Controller
    point : mapping of str to float
        A value per input (missing ones: the middle of their range).

    Returns
    -------
    dict
        ``point``; ``outputs`` (crisp value per output, None where none); ``rules``: the fired
        rules in order, each with ``index`` (0-based), ``text``, ``strength``, ``props`` (per
        proposition ``variable``, ``term``, ``hedges``, ``negated`` and ``degree``, the
        un-hedged membership) and ``consequents`` (``output``, ``term``, ``degree``, ``level``);
        ``n_rules``; ``aggregate``: per Mamdani output ``x`` and ``mu`` (lists).
    """
    rs = ctl.ruleset
    values = {name: float(point.get(name, 0.5 * sum(var.range))) for name, var in rs.inputs.items()}
    inputs = {name: np.array([v]) for name, v in values.items()}
    strengths = ctl.firing_strengths(inputs)[0]
    aggregates = ctl.aggregate(inputs)
    consequents: dict[int, list[dict[str, Any]]] = {}
    outputs: dict[str, float | None] = {}
    mamdani: dict[str, Any] = {}
    for name, agg in aggregates.items():
        outputs[name] = _finite(agg.value[0])
        for k, (rule, term) in enumerate(zip(agg.rule, agg.term, strict=True)):
            consequents.setdefault(int(rule), []).append(
                {
                    "output": name,
                    "term": rs.outputs[name].term_names[int(term)],
                    "degree": float(agg.degree[0, k]),
                    "level": _finite(agg.level[0, k]),
                }
            )
        if agg.x.size:
            mamdani[name] = {"x": _rounded(agg.x), "mu": _rounded(agg.mu[0])}
    rules = []
    for index, sourced in enumerate(rs.parsed_rules):
        if strengths[index] <= 0.0:
            continue
        props = [
            {
                "variable": prop.variable,
                "term": prop.term,
                "hedges": list(prop.hedges),
                "negated": negated,
                "degree": _degree(rs, prop, values[prop.variable]),
            }
            for prop, negated in literals(sourced.rule.antecedent)
        ]
        rules.append(
            {
                "index": index,
                "text": sourced.rule.text,
                "strength": float(strengths[index]),
                "props": props,
                "consequents": consequents.get(index, []),
            }
        )
    return {
        "point": values,
        "outputs": outputs,
        "rules": rules,
        "n_rules": len(rs.parsed_rules),
        "aggregate": mamdani,
    }


def _rounded(values: FloatArray) -> list[float]:
    return [round(float(v), 6) for v in np.nan_to_num(values, nan=0.0)]
