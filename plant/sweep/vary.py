"""The ``--vary`` grammar: what a sweep varies, and how each sample draws it.

:func:`parse_vary` reads ``--vary`` items ``NAME=SPEC`` (comma-separated) and checks them
against the base scenario. ``NAME`` is one of :data:`PARAMETERS`:

================================ ============================== ====== ===================
name                             field                          unit   per
================================ ============================== ====== ===================
``payload``                      ``arm.payload`` (true)         kg     --
``mass``                         ``arm.masses`` (true)          kg     link
``R``                            ``motors.resistance`` (true)   ohm    joint
``L``                            ``motors.inductance`` (true)   H      joint
``start.q``                      ``start.q_deg``                deg    joint
``obstacle.position``            ``obstacles[k].center``        m      x, y
``obstacle.velocity``            ``obstacles[k].velocity``      m/s    x, y
================================ ============================== ====== ===================

``obstacle.*`` applies to every obstacle, ``obstacle[k].*`` to obstacle ``k`` (file order); a
segment's position is its ``start`` (its ``end`` moves with it). ``SPEC`` is ``LOW:HIGH``
(uniform on that interval), ``±X`` or ``+-X`` (uniform within ``X`` of the base value, in the
field's unit), ``±X%`` (within ``X`` per cent of it) or a number (that value in every sample).
Every component (link, joint, coordinate) is drawn independently. A range that leaves the
field's domain (a mass at or below 0, a negative payload) is refused before anything runs.
Only the *true* plant varies: the controller's nominal model is frozen at the base scenario's
(:mod:`plant.sweep.plan`), which is what structured uncertainty means.

Each perturbation draws from its own stream, ``numpy.random.default_rng([seed, crc32(name)])``
(:meth:`Vary.draw`), all ``N`` rows at once; :func:`apply` writes one sample's values into a
scenario tree.

Examples
--------
>>> from plant.scenario import Scenario
>>> [(v.name, v.mode, v.columns()) for v in parse_vary("payload=0:2,R=±10%", Scenario(name="x"))]
[('payload', 'range', ['payload']), ('R', 'percent', ['R[0]', 'R[1]'])]
"""

from __future__ import annotations

import re
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from fuzzyrled.errors import expected_one_of
from fuzzyrled.types import FloatArray
from plant.sweep.errors import SweepError

if TYPE_CHECKING:
    from plant.scenario import Scenario

__all__ = ["PARAMETERS", "Vary", "apply", "parse_vary"]


@dataclass(frozen=True)
class _Parameter:
    """One name of the ``--vary`` grammar."""

    field: str  # where it goes (for messages and docs)
    unit: str
    components: int
    lower: float | None  # domain: values > lower (strict) or >= lower
    strict: bool
    per_obstacle: bool = False


PARAMETERS: dict[str, _Parameter] = {
    "payload": _Parameter("arm.payload", "kg", 1, 0.0, strict=False),
    "mass": _Parameter("arm.masses", "kg", 2, 0.0, strict=True),
    "R": _Parameter("motors.resistance", "ohm", 2, 0.0, strict=True),
    "L": _Parameter("motors.inductance", "H", 2, 0.0, strict=True),
    "start.q": _Parameter("start.q_deg", "deg", 2, None, strict=False),
    "obstacle.position": _Parameter("obstacles[k].center", "m", 2, None, False, True),
    "obstacle.velocity": _Parameter("obstacles[k].velocity", "m/s", 2, None, False, True),
}
"""The names ``--vary`` accepts (see the module docstring)."""

_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_PLUS_MINUS = r"(?:±|\+-|\+/-)"
_SPECS: tuple[tuple[str, re.Pattern[str]], ...] = (
    ("percent", re.compile(rf"^{_PLUS_MINUS}\s*({_NUMBER})\s*%$")),
    ("plus_minus", re.compile(rf"^{_PLUS_MINUS}\s*({_NUMBER})$")),
    ("range", re.compile(rf"^({_NUMBER})\s*:\s*({_NUMBER})$")),
    ("fixed", re.compile(rf"^({_NUMBER})$")),
)
_NAME = re.compile(r"^obstacle\[(\d+)\]\.(\w+)$")
Mode = Literal["percent", "plus_minus", "range", "fixed"]


@dataclass(frozen=True)
class Vary:
    """One perturbation, resolved against a base scenario.

    Attributes
    ----------
    name : str
        ``"mass"``, ``"obstacle[0].velocity"``, ... (``obstacle.*`` is expanded per obstacle).
    parameter : str
        Its key in :data:`PARAMETERS`.
    obstacle : int or None
        Obstacle index for ``obstacle.*``.
    mode : str
        ``"percent" | "plus_minus" | "range" | "fixed"``.
    low, high : tuple of float
        Bounds of the uniform draw per component, in the field's unit.
    spec : str
        The ``SPEC`` as written (canonical: ``±`` for ``+-``).
    """

    name: str
    parameter: str
    obstacle: int | None
    mode: Mode
    low: tuple[float, ...]
    high: tuple[float, ...]
    spec: str

    def columns(self) -> list[str]:
        """Column names of its drawn values: ``name`` or ``name[j]`` per component."""
        k = len(self.low)
        return [self.name] if k == 1 else [f"{self.name}[{j}]" for j in range(k)]

    def draw(self, samples: int, seed: int) -> FloatArray:
        """Values of ``samples`` samples, shape (samples, components), from its own stream.

        Examples
        --------
        >>> v = Vary("payload", "payload", None, "range", (0.0,), (2.0,), "0:2")
        >>> bool(np.all(v.draw(3, seed=0)[:2] == v.draw(2, seed=0)))
        True
        """
        rng = np.random.default_rng([seed, zlib.crc32(self.name.encode())])
        u = rng.random((samples, len(self.low)))
        low, high = np.asarray(self.low), np.asarray(self.high)
        out: FloatArray = low + (high - low) * u
        return out


def _base_values(scenario: Scenario, parameter: str, obstacle: int | None) -> tuple[float, ...]:
    """Value of a parameter in the base scenario (per component)."""
    if parameter == "payload":
        return (scenario.arm.payload,)
    if parameter == "mass":
        return tuple(scenario.arm.masses)
    if parameter == "R":
        return tuple(scenario.motors.resistance)
    if parameter == "L":
        return tuple(scenario.motors.inductance)
    if parameter == "start.q":
        return tuple(scenario.start.q_deg)
    from plant.sections import SegmentSpec

    spec = scenario.obstacles[obstacle or 0]
    if parameter == "obstacle.velocity":
        return tuple(spec.velocity)
    return tuple(spec.start if isinstance(spec, SegmentSpec) else spec.center)


def _split_items(text: str | Sequence[str]) -> list[str]:
    parts = [text] if isinstance(text, str) else list(text)
    return [item.strip() for part in parts for item in part.split(",") if item.strip()]


def _parse_spec(item: str, spec: str) -> tuple[Mode, float, float] | str:
    """``(mode, a, b)`` of a SPEC, or an error message."""
    for mode, pattern in _SPECS:
        match = pattern.match(spec)
        if match is None:
            continue
        numbers = [float(g) for g in match.groups()]
        a, b = numbers[0], numbers[-1]
        if mode in ("percent", "plus_minus") and a < 0:
            return f"{item}: expected a non-negative spread after ±, got {a:g}"
        if mode == "range" and a > b:
            return f"{item}: the range {spec} is empty (expected LOW:HIGH with LOW <= HIGH)"
        return mode, a, b  # type: ignore[return-value]
    return (
        f"{item}: cannot read {spec!r} (expected LOW:HIGH, ±X, ±X% or a number, e.g. "
        "payload=0:2, mass=±20%, obstacle.velocity=±0.1)"
    )


def _bounds(mode: Mode, a: float, b: float, base: tuple[float, ...]) -> tuple[FloatArray, ...]:
    v = np.asarray(base, dtype=float)
    if mode == "percent":
        return v - np.abs(v) * a / 100.0, v + np.abs(v) * a / 100.0
    if mode == "plus_minus":
        return v - a, v + a
    return np.full(v.shape, a), np.full(v.shape, b)


def _domain_issue(item: str, p: _Parameter, name: str, low: FloatArray) -> str | None:
    if p.lower is None:
        return None
    bad = bool(np.any(low <= p.lower)) if p.strict else bool(np.any(low < p.lower))
    if not bad:
        return None
    relation = ">" if p.strict else ">="
    return (
        f"{item}: gives {name} down to {float(np.min(low)):g} {p.unit}, but {name} must stay "
        f"{relation} {p.lower:g} {p.unit} (narrow the range, e.g. a relative spread below ±100%)"
    )


def _resolve(item: str, scenario: Scenario) -> tuple[list[Vary], list[str]]:
    """The perturbations one ``NAME=SPEC`` item stands for, and its problems."""
    name, sep, spec = (s.strip() for s in item.partition("="))
    if not sep or not spec:
        return [], [f"{item!r}: expected NAME=SPEC (e.g. payload=0:2, mass=±20%)"]
    targets = _targets(item, name, scenario)
    if isinstance(targets, str):
        return [], [targets]
    parameter, indices = targets
    parsed = _parse_spec(item, spec)
    if isinstance(parsed, str):
        return [], [parsed]
    mode, a, b = parsed
    out, problems = [], []
    for k in indices:
        label = parameter if k is None else parameter.replace("obstacle.", f"obstacle[{k}].")
        low, high = _bounds(mode, a, b, _base_values(scenario, parameter, k))
        issue = _domain_issue(item, PARAMETERS[parameter], label, low)
        if issue:
            problems.append(issue)
        canonical = re.sub(rf"^{_PLUS_MINUS}", "±", spec)
        out.append(Vary(label, parameter, k, mode, tuple(low), tuple(high), canonical))
    return out, problems


def _targets(item: str, name: str, scenario: Scenario) -> tuple[str, list[int | None]] | str:
    """The parameter a ``NAME`` means and its obstacle indices (None: no obstacle), or an error.

    ``obstacle.*`` stands for every obstacle of ``scenario``, ``obstacle[k].*`` for one.
    """
    parameter, indices = name, list[int | None]([None])
    match = _NAME.match(name)
    if match is not None:
        parameter, indices = f"obstacle.{match.group(2)}", [int(match.group(1))]
    if parameter not in PARAMETERS:
        valid = [*PARAMETERS, "obstacle[k].position", "obstacle[k].velocity"]
        return f"{item}: " + expected_one_of("parameter", name, valid)
    if not PARAMETERS[parameter].per_obstacle:
        return parameter, indices
    n_obs = len(scenario.obstacles)
    if n_obs == 0:
        return f"{item}: scenario {scenario.name!r} has no obstacles"
    if match is None:
        return parameter, list(range(n_obs))
    if indices[0] is not None and indices[0] >= n_obs:
        return (
            f"{item}: no obstacle {indices[0]} in scenario {scenario.name!r} "
            f"(expected an index 0..{n_obs - 1})"
        )
    return parameter, indices


def parse_vary(text: str | Sequence[str], scenario: Scenario) -> tuple[Vary, ...]:
    """Read ``--vary`` items (``NAME=SPEC``, comma-separated) against a base scenario.

    Parameters
    ----------
    text : str or sequence of str
        E.g. ``"payload=0:2,mass=±20%,R=±10%,L=±10%,obstacle.velocity=±0.1"``; several
        strings are joined.
    scenario : Scenario
        The base: ``±`` spreads are taken around its values, obstacle indices checked.

    Returns
    -------
    tuple of Vary
        In the order given, ``obstacle.*`` expanded per obstacle.

    Raises
    ------
    SweepError
        Listing every problem: an unknown name (with the valid ones and the nearest), an
        unreadable SPEC, an empty or impossible range, an obstacle that does not exist, the
        same field twice.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> [v.name for v in parse_vary("R=±10%", Scenario(name="x"))]
    ['R']
    >>> parse_vary("mas=±20%", Scenario(name="x"))
    Traceback (most recent call last):
    ...
    plant.sweep.errors.SweepError: --vary: mas=±20%: unknown parameter 'mas' (expected one of ...)
    """
    out: list[Vary] = []
    problems: list[str] = []
    for item in _split_items(text):
        found, issues = _resolve(item, scenario)
        problems += issues
        for v in found:
            if any(o.name == v.name for o in out):
                problems.append(f"{item}: {v.name} is varied twice")
            else:
                out.append(v)
    if problems:
        raise SweepError("\n".join(f"--vary: {p}" for p in problems))
    return tuple(out)


def apply(tree: dict[str, Any], vary: Vary, values: FloatArray) -> None:
    """Write one perturbation's values into a scenario tree, in place.

    Parameters
    ----------
    tree : dict
        A scenario's ``model_dump()``.
    vary : Vary
        The perturbation.
    values : ndarray, shape (components,)
        Its values for one sample, in the field's unit.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> tree = Scenario(name="x").model_dump()
    >>> apply(tree, Vary("payload", "payload", None, "fixed", (1.5,), (1.5,), "1.5"), np.ones(1))
    >>> tree["arm"]["payload"]
    1.0
    """
    v = [float(x) for x in values]
    p = vary.parameter
    if p == "payload":
        tree["arm"]["payload"] = v[0]
    elif p == "mass":
        tree["arm"]["masses"] = v
    elif p == "R":
        tree["motors"]["resistance"] = v
    elif p == "L":
        tree["motors"]["inductance"] = v
    elif p == "start.q":
        tree["start"]["q_deg"] = v
    elif p == "obstacle.velocity":
        tree["obstacles"][vary.obstacle]["velocity"] = v
    else:
        obstacle = tree["obstacles"][vary.obstacle]
        if obstacle["shape"] == "segment":
            shift = (v[0] - obstacle["start"][0], v[1] - obstacle["start"][1])
            obstacle["end"] = [obstacle["end"][0] + shift[0], obstacle["end"][1] + shift[1]]
            obstacle["start"] = v
        else:
            obstacle["center"] = v
