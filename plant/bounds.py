"""What a scenario's settings promise: the robust bound ``ρ_1`` and the planner's distances.

The robust term ``γ_1`` absorbs the mechanical model error only while ``|f̃_1,i| ≤ ρ_1,i`` (the
paper's Lyapunov argument). With ``a = −q̇`` (no tracking gains) that error is

    f̃_1 = (G − Ĝ)(q) + (F − F̂)(q̇) + τ_d,

which :func:`mechanical_bound` bounds over the whole workspace (a grid of ``q``), joint speeds up
to :data:`SPEED`, the disturbance's amplitude and every scenario given (a sweep's samples: the
declared uncertainty). :func:`robust_bound_warnings` says, per joint, where ``ρ_1`` is below it.
With tracking gains ``Λ`` the error also holds inertial terms, which this bound leaves out.

:func:`planner_contradictions` refuses a scenario whose sonar range ``δ`` or safety distance
``ζ`` differ from the ones its ruleset was written for (the range of ``d``; the core edge of the
``CR`` and ``CL`` terms): those numbers live in the ruleset, so a scenario can only repeat them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from fuzzyrled.model import Ruleset
    from plant.scenario import Scenario

SPEED = 2.5
"""Joint speed [rad/s] up to which the friction error is bounded (above every built-in run's)."""

GRID = 37
"""Grid points per joint angle over ``[−π, π]`` (10° apart; 0 and ±π, where the gravity error
peaks, among them)."""


class MechanicalBound(NamedTuple):
    """A bound of ``|f̃_1|`` per joint [N m] and its parts."""

    total: tuple[float, float]
    gravity: tuple[float, float]
    friction: tuple[float, float]
    disturbance: tuple[float, float]


def mechanical_bound(scenarios: Sequence[Scenario]) -> MechanicalBound:
    """Bound ``|f̃_1,i|`` over the workspace, ``|q̇| ≤ SPEED`` and every scenario given.

    Examples
    --------
    >>> from plant.scenario import load_scenario
    >>> b = mechanical_bound([load_scenario("paper_case1")])
    >>> [round(v, 1) for v in b.gravity]
    [3.1, 1.2]
    """
    angles = np.linspace(-math.pi, math.pi, GRID)
    q = np.stack(np.meshgrid(angles, angles, indexing="ij"), axis=-1).reshape(-1, 2)
    speeds = np.linspace(-SPEED, SPEED, 201)
    qd = np.stack([speeds, speeds], axis=-1)
    gravity, friction, disturbance = np.zeros(2), np.zeros(2), np.zeros(2)
    for s in scenarios:
        true_arm, nominal = s.build_arm(), s.build_nominal().arm
        gravity = np.maximum(gravity, np.abs(true_arm.gravity(q) - nominal.gravity(q)).max(0))
        friction = np.maximum(
            friction, np.abs(true_arm.friction(qd) - nominal.friction(qd)).max(0)
        )
        disturbance = np.maximum(disturbance, np.abs(s.disturbances.torque_amplitude))
    total = gravity + friction + disturbance

    def pair(v: np.ndarray) -> tuple[float, float]:
        return float(v[0]), float(v[1])

    return MechanicalBound(pair(total), pair(gravity), pair(friction), pair(disturbance))


def robust_bound_warnings(scenarios: Sequence[Scenario]) -> list[str]:
    """One message per joint whose ``controller.rho1`` is below :func:`mechanical_bound`.

    ``scenarios``: one scenario, or a sweep's samples (their common ``rho1`` is the first's).

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> s = Scenario(name="x", arm={"payload": 3.0}, controller={"rho1": [10.0, 10.0]})
    >>> print(robust_bound_warnings([s])[0])  # doctest: +ELLIPSIS
    controller.rho1[0] = 10 N m is below the bound of |f~_1| ... 67.6 N m (gravity 67.6, ...
    """
    if not scenarios:
        return []
    bound = mechanical_bound(scenarios)
    rho = scenarios[0].controller.rho1
    out = []
    for i in (0, 1):
        if rho[i] < bound.total[i]:
            out.append(
                f"controller.rho1[{i}] = {rho[i]:g} N m is below the bound of |f~_1| the "
                f"declared uncertainty gives on joint {i + 1}, {bound.total[i]:.1f} N m "
                f"(gravity {bound.gravity[i]:.1f}, friction {bound.friction[i]:.1f}, "
                f"tau_d {bound.disturbance[i]:.1f}; over the workspace, |qdot| <= {SPEED:g} "
                "rad/s): the robust term's guarantee does not hold there"
            )
    return out


def planner_contradictions(scenario: Scenario, ruleset: Ruleset, d_input: str = "d") -> list[str]:
    """Where the scenario's ``sonar_range`` or ``zeta`` differ from its ruleset's.

    ``δ`` is the upper end of the ruleset's ``d`` range; ``ζ`` the core edge of its ``CR``
    term (``c``) and of ``CL`` (``−b``), when it has such trapezoids (the paper's names).

    Examples
    --------
    >>> import fuzzyrled
    >>> from plant.scenario import Scenario
    >>> rules = fuzzyrled.load(Scenario(name="x").ruleset_path())
    >>> planner_contradictions(Scenario(name="x"), rules)
    []
    >>> print(planner_contradictions(Scenario(name="x", planner={"zeta": 0.5}), rules)[0])
    ... # doctest: +NORMALIZE_WHITESPACE
    planner.zeta = 0.5 m, but ruleset 'rled_avoidance' has zeta = 0.4 m (its CR core ends
    there): set zeta to 0.4 or edit the ruleset's CL and CR terms
    """
    variable = ruleset.inputs.get(d_input)
    if variable is None:
        return []
    spec = scenario.planner
    out = []
    delta = float(variable.range[1])
    if not math.isclose(spec.sonar_range, delta, rel_tol=1e-9):
        out.append(
            f"planner.sonar_range = {spec.sonar_range:g} m, but ruleset '{ruleset.name}' reads "
            f"d over [{variable.range[0]:g}, {delta:g}] m: set sonar_range to {delta:g} or "
            "edit the ruleset's d range and far terms"
        )
    right, left = variable.terms.get("CR"), variable.terms.get("CL")
    edges = [getattr(right, "c", None), None if left is None else -getattr(left, "b", math.nan)]
    zeta = next((float(z) for z in edges if z is not None and math.isfinite(z)), None)
    if zeta is not None and not math.isclose(spec.zeta, zeta, rel_tol=1e-9):
        out.append(
            f"planner.zeta = {spec.zeta:g} m, but ruleset '{ruleset.name}' has zeta = {zeta:g} m "
            f"(its CR core ends there): set zeta to {zeta:g} or edit the ruleset's CL and CR terms"
        )
    return out
