"""The closed loop of the RLED arm: right-hand side, integrators, results and metrics.

State (one row per batch member, ``x`` of shape ``(B, 8)``; a scenario run is ``B = 1``)::

    x = [q1, q2, q̇1, q̇2, I1, I2, z1, z2]
        q [rad], q̇ [rad/s], armature currents I [A], z = state of the İ_d filter [A]

Continuous mode (``controller.rate: null``, the paper's analysis): the robust controller
(:func:`plant.robust.control`) is part of the right-hand side::

    q̈ = M⁻¹(τ − C q̇ − G − F − τ_d),  τ = N K_T I        (plant.arm)
    İ = (u_e − u_d − R I − N K_e q̇)/L                    (plant.motor)
    ż = İ_d = (I_d − z)/τ_f                               (plant.robust)

The fuzzy planner is sampled at ``planner.rate`` (zero-order hold): each planner interval is
integrated by the solver ``simulation.method`` — RADAU5 by default (:class:`plant.integrate.
StackedRadau`: Radau IIA of order 5 whose three stages go through the closed loop as three rows
of one call), RODAS4 (:class:`plant.integrate.MemberRosenbrock`), or one of scipy's
:class:`~scipy.integrate.OdeSolver` classes (BDF, LSODA, Radau, ...) — driven step by step so
that each restart gets the previous interval's step size as ``first_step``. With
``planner.rate: null`` the planner is evaluated inside the right-hand side too. The Jacobian is a
forward difference whose 9 rows (the state and its 8 perturbations, for the whole batch) go
through the closed loop in one call.

Digital mode (``controller.rate`` set): the controller runs at its rate with a zero-order hold on
``u_e``; ``z`` is then the controller's discrete filter state, advanced by the exact
discretisation ``z ← I_d + (z − I_d) e^{−T_s/τ_f}``. Between samples the plant ``[q, q̇, I]`` is
integrated with fixed substeps of the exponential Runge–Kutta scheme ETDRK4 (Cox & Matthews
2002, coefficients by the contour integral of Kassam & Trefethen 2005): the stiff linear part
``−(R/L) I`` of the armature circuit is integrated exactly (so the current is exact for held
``u`` and frozen ``q̇``), the rest with fourth-order accuracy. Before running, the rates are
checked: the sampled current loop needs ``(R + K_P + ρ₂²/ε₂)·T_s/L < 1`` (``ρ₂²/ε₂`` is the
small-signal gain of the robust term γ₂ — the brief's ``(R + K_P)·T_s/L`` made honest), the
sampled damping ``T_s · λ_max(M⁻¹(K_D + ρ₁²/ε₁)) < 1`` and the substep ``h·R/L < 0.5``; an
unstable configuration raises :class:`SimulationConfigError` naming the rate that would work.

Runs stop early with a status (data, not an exception): ``"goal"`` (both ``|e_i|`` below the
tolerance and ``‖q̇‖`` below ``goal.speed_tolerance`` for ``goal.settle_time``; with
``stop_at_goal: false`` the run goes on and ends ``"goal"`` if it is still settled at the end),
``"collision"`` (a clearance ``≤ 0``, with ``stop_on_collision``), ``"diverged"`` (a non-finite
or absurd state, or a failed solver step; :attr:`SimResult.message` says which), else
``"timeout"``. The checks run at the recording rate (``output_rate``), so a contact shorter
than one output period can be missed. In a batch (:func:`simulate_batch`) a member that stops
at the goal or in a collision is no longer recorded but goes on being integrated, so that the
solver keeps its history (a restart costs a stiff solver dozens of small steps); a diverged
member is frozen and the solver restarted without it; a failed solver step stops every member.

Batches (``simulation.batch_method``): by default a batch of two or more members is integrated
by RODAS4 on per-member steps (:mod:`plant.integrate`): each member keeps its own time, step
size and error control while every right-hand-side call evaluates all of them, so a member's
result is bit for bit the one it has alone with ``method: RODAS4``, and one member's kinks do not
cut the others' steps. ``batch_method: method`` integrates the flattened batch with ``method``
on one shared step instead (what the members' results then depend on: the whole batch).

Batches of different plants (:func:`simulate_members`): members may differ in their true link
masses and payload, motor ``R`` and ``L``, obstacles and start, with one shared controller;
the arm's dynamics stay one vectorised evaluation through the linear parametrisation of ``M``,
``C``, ``G`` in the inertial parameters (:class:`Members`). The controller is chosen by
``controller.kind`` (``paper``, or a baseline of :mod:`plant.baselines`).

Cost: the stiff modes (current loop ``(R + K_P + ρ₂²/ε₂)/L`` ≈ 8,000 1/s, the robust damping
``M⁻¹ρ₁²/ε₁`` up to ≈ 1,000 1/s) make an explicit method useless. Right-hand-side calls per
simulated second on the paper's case with the planner inside the right-hand side, and the
largest joint-angle deviation from a reference run (BDF at rtol 1e-9), at ``atol = rtol/100``
(``benchmarks/tolerance_study.py``): RADAU5 240 calls/s at rtol 1e-5 (4e-7 rad), 390 at 1e-6
(3e-8 rad); BDF 660 at 1e-6 (1.4e-6 rad); RODAS4 840 at 1e-5 (9e-8 rad) — but for a batch they
are calls for every member at once, each on its own steps. A 100-Hz zero-order-held planner
costs ~10x more: each sample restarts the solver and its force step excites the current loop,
which must be resolved again.
"""

from __future__ import annotations

import json
import math
import os
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from fuzzyrled._types import BoolArray, FloatArray
from fuzzyrled.errors import FuzzyError
from plant.compiled import CompiledLoop, CompiledRadau, compiled_loop

if TYPE_CHECKING:
    from plant.arm import TwoLinkArm
    from plant.baselines import PotentialField
    from plant.motor import Motors
    from plant.planner import FuzzyPlanner
    from plant.robust import ControlOutput, NominalModel, RobustController, RobustGains
    from plant.scenario import Scenario
    from plant.sensing import Obstacle, SensorReading, Sonar

__all__ = [
    "ClosedLoop",
    "Disturbance",
    "Members",
    "Metrics",
    "SimResult",
    "SimulationConfigError",
    "check_digital",
    "initial_state",
    "initial_states",
    "simulate",
    "simulate_batch",
    "simulate_members",
]

STATE_NAMES = ("q[0]", "q[1]", "qd[0]", "qd[1]", "I[0]", "I[1]", "z[0]", "z[1]")
"""Names of the 8 state components, in order."""
_STATE_UNITS = ("rad", "rad", "rad/s", "rad/s", "A", "A", "A", "A")
_STATE_LIMITS = np.array([1e3, 1e3, 1e3, 1e3, 1e5, 1e5, 1e5, 1e5])
"""Beyond these magnitudes a state is "absurd" and the run has diverged."""
_CURRENT_LOOP_LIMIT = 1.0
"""Accept limit of ``(R + K_P + ρ₂²/ε₂)·T_s/L`` (the sampled loop is unstable at 2)."""
_DAMPING_LIMIT = 1.0
"""Accept limit of ``T_s λ_max(M⁻¹ D)`` for the sampled damping (unstable at 2)."""
_SUBSTEP_LIMIT = 0.5
"""Accept limit of ``h R / L`` for a plant substep."""
_TIME_TOL = 1e-9
"""Tolerance [s] when matching sample times."""


class SimulationConfigError(FuzzyError, ValueError):
    """A simulation configuration that cannot work (e.g. an unstable sampled current loop)."""


# ---------------------------------------------------------------------------------- the loop


@dataclass(frozen=True)
class Disturbance:
    """Sinusoidal disturbances ``τ_d = A_τ sin(2π f_τ t)`` and ``u_d = A_u sin(2π f_u t)``.

    Parameters
    ----------
    torque_amplitude, torque_frequency : tuple of float
        Per joint [N m] and [Hz].
    voltage_amplitude, voltage_frequency : tuple of float
        Per joint [V] and [Hz].

    Examples
    --------
    >>> Disturbance(torque_amplitude=(2.0, 0.0), torque_frequency=(0.25, 0.0)).torque(1.0)
    array([2., 0.])
    """

    torque_amplitude: tuple[float, float] = (0.0, 0.0)
    torque_frequency: tuple[float, float] = (0.0, 0.0)
    voltage_amplitude: tuple[float, float] = (0.0, 0.0)
    voltage_frequency: tuple[float, float] = (0.0, 0.0)

    @staticmethod
    def _wave(
        t: npt.ArrayLike, amplitude: tuple[float, float], freq: tuple[float, float]
    ) -> FloatArray:
        tt = np.asarray(t, dtype=float)[..., None]
        out: FloatArray = np.asarray(amplitude) * np.sin(2.0 * np.pi * np.asarray(freq) * tt)
        return out

    def torque(self, t: npt.ArrayLike) -> FloatArray:
        """``τ_d(t)``, shape ``(*t.shape, 2)`` [N m]."""
        return self._wave(t, self.torque_amplitude, self.torque_frequency)

    def voltage(self, t: npt.ArrayLike) -> FloatArray:
        """``u_d(t)``, shape ``(*t.shape, 2)`` [V]."""
        return self._wave(t, self.voltage_amplitude, self.voltage_frequency)


_MEMBER_FIELDS: tuple[tuple[str, ...], ...] = (
    ("name",),
    ("description",),
    ("arm", "masses"),
    ("arm", "payload"),
    ("motors", "resistance"),
    ("motors", "inductance"),
    ("start",),
    ("obstacles",),
)
"""Scenario fields in which the members of one batch may differ (see :func:`simulate_members`)."""

_CONTROLLER_KINDS = ("paper", "attraction_only", "apf", "torque_only")


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Dotted paths at which two ``model_dump()`` trees differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for key in sorted(set(a) | set(b), key=str):
            out += _differences(a.get(key), b.get(key), f"{path}.{key}" if path else str(key))
        return out
    return [] if a == b else [path or "<root>"]


def _shared_part(scenario: Scenario) -> dict[str, Any]:
    """The scenario as a tree without the fields batch members may differ in."""
    tree: dict[str, Any] = scenario.model_dump()
    for field_path in _MEMBER_FIELDS:
        node = tree
        for key in field_path[:-1]:
            node = node[key]
        node.pop(field_path[-1], None)
    return tree


@dataclass(frozen=True, eq=False)
class Members:
    """True-plant parameters that differ between the B members of one batch.

    Members share everything but their true link masses and payload, their motors' ``R`` and
    ``L``, their obstacles and their start (see :func:`simulate_members`). The true dynamics stay
    one vectorised evaluation for the whole batch: ``M``, ``C`` and ``G`` of the arm are linear
    in its inertial parameters for a fixed geometry (the linear parametrisation of robot
    dynamics, Spong, Hutchinson & Vidyasagar §7.6; Slotine & Li 1987), here
    ``θ = (m1 with I1, m2 with I2, m_p)``; so with basis arms ``A_k`` that each step one
    varying parameter of member 0's arm ``A_0`` by ``Δ_k``::

        M_b(q) = M_0(q) + Σ_k w_bk (M_k(q) − M_0(q)),   w_bk = (θ_b,k − θ_0,k) / Δ_k

    and likewise ``C q̇ + G + F`` (friction does not depend on θ and cancels in the
    differences). The armature equation ``L İ = u − u_d − R I − N K_e q̇`` (:mod:`plant.motor`)
    takes ``R`` and ``L`` of shape (B, 2). Obstacles are sensed once per distinct obstacle set
    (:attr:`groups`): a batch whose members share their obstacles senses in one call, one whose
    obstacles all differ makes B calls of :func:`plant.sensing.sense`.

    Use :meth:`build`; a batch axis of length B must be the last leading axis of every state.

    Attributes
    ----------
    arms, motors : tuple, length B
        Each member's true arm and motors.
    obstacles : tuple of tuples of Obstacle, length B
        Each member's obstacles.
    basis : tuple of TwoLinkArm
        ``A_0`` then one arm per varying inertial parameter.
    weights : ndarray, shape (B, len(basis) − 1)
        ``w_bk`` [-].
    resistance, inductance : ndarray, shape (B, 2)
        Per-member ``R`` [Ω] and ``L`` [H].
    groups : tuple of (obstacles, member indices)
        Members sharing one obstacle set.
    """

    arms: tuple[TwoLinkArm, ...]
    motors: tuple[Motors, ...]
    obstacles: tuple[tuple[Obstacle, ...], ...]
    basis: tuple[TwoLinkArm, ...]
    weights: FloatArray
    resistance: FloatArray
    inductance: FloatArray
    groups: tuple[tuple[tuple[Obstacle, ...], npt.NDArray[np.intp]], ...]

    @classmethod
    def build(
        cls,
        arms: Sequence[TwoLinkArm],
        motors: Sequence[Motors],
        obstacles: Sequence[tuple[Obstacle, ...]],
    ) -> Members:
        """Check that the members differ only where they may, and precompute the basis.

        Raises
        ------
        SimulationConfigError
            When the arms differ in more than masses and payload (or their inertias do not
            follow their masses), or the motors in more than ``R`` and ``L``.

        Examples
        --------
        >>> from plant.arm import TwoLinkArm
        >>> from plant.motor import Motors
        >>> m = Members.build([TwoLinkArm(), TwoLinkArm(payload=1.0)], [Motors()] * 2, [(), ()])
        >>> m.weights.tolist()
        [[0.0], [1.0]]
        """
        arm0, motor0 = arms[0], motors[0]
        for b, (arm, motor) in enumerate(zip(arms, motors, strict=True)):
            same_arm = replace(arm, masses=arm0.masses, payload=arm0.payload, inertias=None)
            if same_arm != replace(arm0, inertias=None):
                raise SimulationConfigError(
                    f"batch member {b}: its arm differs from member 0's in more than its masses "
                    "and payload; run it in its own batch"
                )
            if replace(motor, resistance=motor0.resistance, inductance=motor0.inductance) != motor0:
                raise SimulationConfigError(
                    f"batch member {b}: its motors differ from member 0's in more than R and L; "
                    "run it in its own batch"
                )
        theta = np.array([[a.masses[0], a.masses[1], a.payload] for a in arms], dtype=float)
        basis: list[TwoLinkArm] = [arm0]
        columns: list[FloatArray] = []
        for k in np.flatnonzero(np.ptp(theta, axis=0) > 0.0):
            step = theta[0, k] if theta[0, k] > 0.0 else 1.0
            basis.append(_step_arm(arm0, int(k), step))
            columns.append((theta[:, k] - theta[0, k]) / step)
        weights = np.stack(columns, axis=-1) if columns else np.zeros((len(arms), 0))
        members = cls(
            arms=tuple(arms),
            motors=tuple(motors),
            obstacles=tuple(tuple(o) for o in obstacles),
            basis=tuple(basis),
            weights=weights,
            resistance=np.array([m.resistance for m in motors], dtype=float),
            inductance=np.array([m.inductance for m in motors], dtype=float),
            groups=_obstacle_groups(obstacles),
        )
        members._check_linear()
        return members

    def _check_linear(self) -> None:
        """Each member's ``M`` and ``G`` at probe angles must be the basis combination's."""
        probes = np.array([[0.3, -1.1], [2.0, 0.7], [-0.4, 2.9]])
        q = np.broadcast_to(probes[:, None, :], (3, len(self.arms), 2))
        combined = self._mass_and_bias(q, np.zeros_like(q))
        for b, arm in enumerate(self.arms):
            own = arm.mass_matrix(probes), arm.inverse_dynamics(probes, np.zeros(2), np.zeros(2))
            for mine, theirs in zip(own, combined, strict=True):
                if not np.allclose(mine, theirs[:, b], rtol=1e-10, atol=1e-12):
                    raise SimulationConfigError(
                        f"batch member {b}: its arm's inertias do not scale with its masses, so "
                        "its dynamics are not the linear combination of the batch's basis arms; "
                        "run it in its own batch"
                    )

    def _mass_and_bias(self, q: FloatArray, qd: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``M (..., B, 2, 2)`` and ``C q̇ + G + F (..., B, 2)`` of every member."""
        arm0 = self.basis[0]
        zero = np.zeros(q.shape)
        m0 = arm0.mass_matrix(q)
        h0 = arm0.inverse_dynamics(q, qd, zero)
        m, h = m0, h0
        for k, arm in enumerate(self.basis[1:]):
            w = self.weights[:, k]
            m = m + w[:, None, None] * (arm.mass_matrix(q) - m0)
            h = h + w[:, None] * (arm.inverse_dynamics(q, qd, zero) - h0)
        return m, h

    def forward_dynamics(
        self, q: FloatArray, qd: FloatArray, tau: FloatArray, tau_d: FloatArray
    ) -> FloatArray:
        """``q̈ (..., B, 2)`` of every member (see :meth:`plant.arm.TwoLinkArm.forward_dynamics`)."""
        from plant.arm import solve2

        if len(self.basis) == 1:
            return self.basis[0].forward_dynamics(q, qd, tau, tau_d=tau_d)
        m, h = self._mass_and_bias(q, qd)
        return solve2(m, tau - tau_d - h)

    def current_rate(
        self, current: FloatArray, qd: FloatArray, voltage: FloatArray, u_d: FloatArray
    ) -> FloatArray:
        """``İ = (u − u_d − R I − N K_e q̇) / L`` (..., B, 2) with every member's R and L."""
        emf = self.motors[0].emf_constant
        out: FloatArray = (
            voltage - u_d - self.resistance * current - emf * qd
        ) / self.inductance
        return out


def _step_arm(arm: TwoLinkArm, k: int, step: float) -> TwoLinkArm:
    """``arm`` with inertial parameter ``k`` (0: m1 with I1, 1: m2 with I2, 2: m_p) + ``step``."""
    if k == 2:
        return replace(arm, payload=arm.payload + step)
    masses = list(arm.masses)
    factor = (masses[k] + step) / masses[k]
    masses[k] += step
    inertias = None
    if arm.inertias is not None:
        scaled = list(arm.inertias)
        scaled[k] *= factor
        inertias = (scaled[0], scaled[1])
    return replace(arm, masses=(masses[0], masses[1]), inertias=inertias)


def _obstacle_groups(
    obstacles: Sequence[tuple[Obstacle, ...]],
) -> tuple[tuple[tuple[Obstacle, ...], npt.NDArray[np.intp]], ...]:
    """Members that share an obstacle set, in order of first appearance."""
    index: dict[tuple[Obstacle, ...], list[int]] = {}
    for b, obs in enumerate(obstacles):
        index.setdefault(tuple(obs), []).append(b)
    return tuple((obs, np.array(rows, dtype=np.intp)) for obs, rows in index.items())


@dataclass(frozen=True)
class ClosedLoop:
    """Plant, controller and planner of one scenario (or a batch), as pure functions of ``(t, x)``.

    Every method takes ``x`` of shape ``(..., 8)`` (see the module docstring) and a time that
    broadcasts with its leading axes. With :attr:`members` set (a batch whose members differ in
    their true plant, :meth:`from_scenarios`), the last leading axis of ``x`` is the member axis
    of length B; ``arm``, ``motors`` and ``obstacles`` are then member 0's.

    ``kind`` selects the controller (:mod:`plant.baselines`): ``"paper"`` (fuzzy planner, robust
    two-step controller), ``"attraction_only"`` (the planner sees nothing), ``"apf"`` (the
    potential field ``potential`` replaces the planner), ``"torque_only"`` (voltage
    ``R̂ I_d + N K̂_e q̇``).

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> loop = ClosedLoop.from_scenario(Scenario(name="demo"))
    >>> x0 = initial_state(loop, Scenario(name="demo"))
    >>> loop.rate(0.0, x0, loop.forces(0.0, x0)).shape
    (1, 8)
    """

    arm: TwoLinkArm
    motors: Motors
    nominal: NominalModel
    gains: RobustGains
    planner: FuzzyPlanner
    obstacles: tuple[Obstacle, ...]
    q_goal: tuple[float, float]
    disturbance: Disturbance = Disturbance()
    sonar_range: float = 2.8
    half_width: float = 0.02
    sweep: bool = True
    kind: str = "paper"
    potential: PotentialField | None = None
    members: Members | None = None
    _sonars: tuple[Sonar, ...] = field(init=False, repr=False, compare=False)
    _controller: RobustController = field(init=False, repr=False, compare=False)
    _goal: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in _CONTROLLER_KINDS:
            raise SimulationConfigError(
                f"controller kind: expected one of {', '.join(_CONTROLLER_KINDS)}, "
                f"got {self.kind!r}"
            )
        if self.kind == "apf" and self.potential is None:
            raise SimulationConfigError("controller kind 'apf' needs a potential field")
        from plant.robust import RobustController
        from plant.sensing import Sonar

        # built once: the sonar of each obstacle set, the controller, the goal as an array
        sonars = tuple(
            Sonar.from_arm(
                self.arm,
                obstacles,
                sonar_range=self.sonar_range,
                half_width=self.half_width,
                sweep=self.sweep,
            )
            for obstacles, _ in self._obstacle_groups()
        )
        object.__setattr__(self, "_sonars", sonars)
        object.__setattr__(self, "_controller", RobustController(self.nominal, self.gains))
        goal = np.array(self.q_goal, dtype=float)
        goal.flags.writeable = False
        object.__setattr__(self, "_goal", goal)

    @classmethod
    def from_scenario(
        cls, scenario: Scenario, *, planner: FuzzyPlanner | None = None
    ) -> ClosedLoop:
        """Build the plant objects of ``scenario`` (compiles its ruleset unless ``planner``)."""
        from plant.baselines import PotentialField

        d = scenario.disturbances
        c = scenario.controller
        return cls(
            arm=scenario.build_arm(),
            motors=scenario.build_motors(),
            nominal=scenario.build_nominal(),
            gains=scenario.build_gains(),
            planner=planner if planner is not None else scenario.build_planner(),
            obstacles=scenario.build_obstacles(),
            q_goal=scenario.goal.q,
            disturbance=Disturbance(
                torque_amplitude=d.torque_amplitude,
                torque_frequency=d.torque_frequency,
                voltage_amplitude=d.voltage_amplitude,
                voltage_frequency=d.voltage_frequency,
            ),
            sonar_range=scenario.planner.sonar_range,
            sweep=scenario.planner.distance == "sweep",
            half_width=scenario.arm.half_width,
            kind=c.kind,
            potential=PotentialField.from_spec(
                c.apf, f_max=scenario.planner.f_max, half_width=scenario.arm.half_width
            )
            if c.kind == "apf"
            else None,
        )

    @classmethod
    def from_scenarios(
        cls, scenarios: Sequence[Scenario], *, planner: FuzzyPlanner | None = None
    ) -> ClosedLoop:
        """One loop for a batch of scenarios that differ only in their members' fields.

        Members may differ in ``name``, ``description``, ``arm.masses``, ``arm.payload``,
        ``motors.resistance``, ``motors.inductance``, ``start`` and ``obstacles``; everything
        else, the built nominal model included, must be equal (set ``nominal.masses``,
        ``nominal.resistance``, ``nominal.inductance`` to keep the controller's belief fixed
        while the true values vary).

        Raises
        ------
        SimulationConfigError
            No scenarios, or members that differ elsewhere (naming the fields).

        Examples
        --------
        >>> from plant.scenario import Scenario
        >>> pair = [Scenario(name="a"), Scenario(name="b", arm={"payload": 1.0})]
        >>> ClosedLoop.from_scenarios(pair).members.weights.tolist()
        [[0.0], [1.0]]
        """
        if not scenarios:
            raise SimulationConfigError("a batch needs at least one scenario, got none")
        base = scenarios[0]
        loop = cls.from_scenario(base, planner=planner)
        if len(scenarios) == 1:
            return loop
        shared, nominal = _shared_part(base), loop.nominal
        for b, scenario in enumerate(scenarios[1:], start=1):
            differ = _differences(shared, _shared_part(scenario))
            if differ:
                raise SimulationConfigError(
                    f"batch member {b} ({scenario.name!r}) differs from member 0 "
                    f"({base.name!r}) in {', '.join(differ)}; a batch may differ only in "
                    + ", ".join(".".join(f) for f in _MEMBER_FIELDS)
                )
            if scenario.build_nominal() != nominal:
                raise SimulationConfigError(
                    f"batch member {b} ({scenario.name!r}): its nominal model differs from "
                    "member 0's (the nominal masses, R and L follow the true ones by their "
                    "scales); set nominal.masses, nominal.resistance, nominal.inductance"
                )
        members = Members.build(
            [s.build_arm() for s in scenarios],
            [s.build_motors() for s in scenarios],
            [s.build_obstacles() for s in scenarios],
        )
        return replace(loop, members=members)

    def member(self, b: int) -> ClosedLoop:
        """The loop of batch member ``b`` alone (itself when the members share their plant)."""
        if self.members is None:
            return self
        m = self.members
        return replace(
            self, arm=m.arms[b], motors=m.motors[b], obstacles=m.obstacles[b], members=None
        )

    @property
    def electrical_pole(self) -> FloatArray:
        """``R / L`` [1/s]: shape (2,), or (B, 2) per member."""
        if self.members is None:
            return self.motors.electrical_pole
        out: FloatArray = self.members.resistance / self.members.inductance
        return out

    def _obstacle_groups(self) -> tuple[tuple[tuple[Obstacle, ...], Any], ...]:
        if self.members is None:
            return ((self.obstacles, slice(None)),)
        return self.members.groups

    def sense(self, t: npt.ArrayLike, x: FloatArray) -> SensorReading:
        """Sensor reading at state ``x`` (..., 8) and time ``t`` [s]."""
        from plant.sensing import SensorReading

        groups = self._obstacle_groups()
        sonars = self._sonars
        q = x[..., 0:2]
        if len(groups) == 1:
            return sonars[0](t, q)
        times = np.broadcast_to(np.asarray(t, dtype=float), q.shape[:-1])
        d, nearest = np.empty(q.shape), np.empty(q.shape, dtype=np.intp)
        clearance, collided = np.empty(q.shape[:-1]), np.empty(q.shape[:-1], dtype=bool)
        for (_, rows), sonar in zip(groups, sonars, strict=True):
            part = sonar(times[..., rows], q[..., rows, :])
            d[..., rows, :], nearest[..., rows, :] = part.d, part.nearest
            clearance[..., rows], collided[..., rows] = part.clearance, part.collided
        return SensorReading(d=d, clearance=clearance, nearest=nearest, collided=collided)

    def forces(
        self, t: npt.ArrayLike, x: FloatArray, reading: SensorReading | None = None
    ) -> FloatArray:
        """Planner output ``F_art`` (..., 2) [N m] at state ``x`` and time ``t``.

        ``reading`` is the sensor reading at ``(t, x)`` when the caller already has it.
        """
        q = x[..., 0:2]
        if self.kind == "attraction_only":
            from plant.baselines import attraction_only_force

            return attraction_only_force(self.planner, q, self.q_goal, sonar_range=self.sonar_range)
        if self.kind == "apf":
            return self._potential_force(t, q)
        return self.planner_force(reading if reading is not None else self.sense(t, x), x)

    def _potential_force(self, t: npt.ArrayLike, q: FloatArray) -> FloatArray:
        field = self.potential
        if field is None:  # guarded by __post_init__
            raise SimulationConfigError("controller kind 'apf' needs a potential field")
        groups = self._obstacle_groups()
        if len(groups) == 1:
            return field.force(self.arm, q, self.q_goal, groups[0][0], t)
        times = np.broadcast_to(np.asarray(t, dtype=float), q.shape[:-1])
        out = np.empty(q.shape)
        for obstacles, rows in groups:
            out[..., rows, :] = field.force(
                self.arm, q[..., rows, :], self.q_goal, obstacles, times[..., rows]
            )
        return out

    def planner_force(self, reading: SensorReading, x: FloatArray) -> FloatArray:
        """The fuzzy planner's ``F_art`` (..., 2) [N m] for a reading already taken at ``x``."""
        return self.planner(reading.d, x[..., 0:2] - self._goal)

    def control(self, x: FloatArray, f_art: FloatArray) -> ControlOutput:
        """Controller output at state ``x`` (..., 8) with artificial force ``f_art``."""
        goal = self._goal
        if self.kind == "torque_only":
            from plant.baselines import torque_only_control

            return torque_only_control(
                x[..., 0:2], x[..., 2:4], x[..., 4:6], x[..., 6:8], f_art,
                nominal=self.nominal, gains=self.gains, q_goal=goal,
            )
        return self._controller(
            x[..., 0:2], x[..., 2:4], x[..., 4:6], x[..., 6:8], f_art, q_goal=goal
        )

    def plant_rate(self, t: npt.ArrayLike, y: FloatArray, voltage: FloatArray) -> FloatArray:
        """Derivative of the plant state ``y = [q, q̇, I]`` (..., 6) under ``voltage`` (..., 2)."""
        q, qd, current = y[..., 0:2], y[..., 2:4], y[..., 4:6]
        tau = self.motors.torque(current)
        tau_d, u_d = self.disturbance.torque(t), self.disturbance.voltage(t)
        if self.members is None:
            qdd = self.arm.forward_dynamics(q, qd, tau, tau_d=tau_d)
            di = self.motors.current_rate(current, qd, voltage, u_d=u_d)
        else:
            qdd = self.members.forward_dynamics(q, qd, tau, tau_d)
            di = self.members.current_rate(current, qd, voltage, u_d)
        return np.concatenate([qd, qdd, di], axis=-1)

    def rate(self, t: npt.ArrayLike, x: FloatArray, f_art: FloatArray) -> FloatArray:
        """Continuous closed-loop derivative ``ẋ`` (..., 8) with the planner force held."""
        out = self.control(x, f_art)
        return np.concatenate([self.plant_rate(t, x[..., 0:6], out.voltage), out.i_d_rate], axis=-1)


def initial_state(loop: ClosedLoop, scenario: Scenario) -> FloatArray:
    """Initial state ``x0`` of shape (1, 8).

    The filter state starts at the desired current ``I_d(0)`` (no İ_d transient); the current
    starts at ``start.current`` or, when that is null, at ``I_d(0)`` too (the arm held at rest).

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> s = Scenario(name="demo")
    >>> initial_state(ClosedLoop.from_scenario(s), s)[0, :2].round(4).tolist()
    [1.6, 0.1]
    """
    return initial_states(loop, [scenario])


def initial_states(loop: ClosedLoop, scenarios: Sequence[Scenario]) -> FloatArray:
    """Initial states of a batch, shape (B, 8): member ``b`` starts as ``scenarios[b]`` says.

    As :func:`initial_state`, for every member at once (``loop`` from
    :meth:`ClosedLoop.from_scenarios` of the same scenarios).

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> pair = [Scenario(name="a"), Scenario(name="b", start={"q_deg": [0.0, 0.0]})]
    >>> initial_states(ClosedLoop.from_scenarios(pair), pair)[:, 0].round(4).tolist()
    [1.6, 0.0]
    """
    x = np.zeros((len(scenarios), 8))
    x[:, 0:2] = [s.start.q for s in scenarios]
    x[:, 2:4] = [s.start.qd for s in scenarios]
    i_d = loop.control(x, loop.forces(0.0, x)).i_d
    x[:, 6:8] = i_d
    given = np.array([s.start.current is not None for s in scenarios])
    current = np.array([s.start.current or (0.0, 0.0) for s in scenarios], dtype=float)
    x[:, 4:6] = np.where(given[:, None], current, i_d)
    return x


# ---------------------------------------------------------------------------- results


@dataclass(frozen=True)
class Metrics:
    """Summary numbers of one run.

    Attributes
    ----------
    reached_goal : bool
        The run ended with status ``"goal"``.
    final_error_deg : tuple of float
        ``q − q_d`` at the last sample, per joint [deg] (signed).
    time_to_goal_s : float or None
        Time the arm entered the goal region for the first stretch that lasted ``settle_time``.
    min_clearance_m : float
        Smallest clearance over the run [m]; ``inf`` without obstacles.
    collided : bool
        Some clearance ``≤ 0``.
    slowdown : float or None
        Median ``‖q̇‖`` [rad/s] while a moving obstacle's clearance is within
        ``[ζ, planner.reaction_distance]`` (where the ruleset's obstacle terms act); None if that
        never happens. Compare with the same run without obstacles (the median speed there is
        that of a free run).
    peak_voltage_V, peak_current_A : float
        Largest ``|u_e|`` [V] and ``|I|`` [A] on either joint.
    simulated_time_s, wall_time_s : float
        Simulated and elapsed time [s].
    rhs_calls : int
        Evaluations of the (batched) right-hand side, Jacobian columns included.
    status : str
        ``"goal" | "collision" | "diverged" | "timeout"``.
    """

    reached_goal: bool
    final_error_deg: tuple[float, float]
    time_to_goal_s: float | None
    min_clearance_m: float
    collided: bool
    slowdown: float | None
    peak_voltage_V: float  # noqa: N815 - unit suffix
    peak_current_A: float  # noqa: N815 - unit suffix
    simulated_time_s: float
    wall_time_s: float
    rhs_calls: int
    status: str

    @property
    def realtime_factor(self) -> float:
        """How many times faster than real time the run was."""
        return self.simulated_time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (non-finite numbers become None).

        Examples
        --------
        >>> m = Metrics(True, (0.1, -0.2), 12.0, math.inf, False, None,
        ...             30.0, 9.0, 13.0, 1.0, 900, "goal")
        >>> m.to_dict()["min_clearance_m"] is None
        True
        """

        def clean(v: Any) -> Any:
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, tuple):
                return [clean(i) for i in v]
            return v

        return {k: clean(getattr(self, k)) for k in self.__dataclass_fields__}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Metrics:
        """Inverse of :meth:`to_dict` (None clearance = ``inf``)."""
        values = dict(data)
        values["final_error_deg"] = tuple(float(v) for v in values["final_error_deg"])
        if values["min_clearance_m"] is None:
            values["min_clearance_m"] = math.inf
        return cls(**values)


_SERIES = (
    "time",
    "q",
    "qd",
    "current",
    "i_d",
    "voltage",
    "f_art",
    "d",
    "e",
    "lyapunov",
    "clearance",
    "obstacles",
    "obstacle_clearance",
)


@dataclass(frozen=True)
class SimResult:
    """Time series and metrics of one run (recorded at ``simulation.output_rate``).

    Attributes
    ----------
    time : ndarray, shape (T,)
        [s].
    q, qd : ndarray, shape (T, 2)
        Joint angles [rad] and velocities [rad/s].
    current, i_d : ndarray, shape (T, 2)
        Armature current and desired current [A].
    voltage : ndarray, shape (T, 2)
        Controller output ``u_e`` [V] (in digital mode the value held from that sample on).
    f_art : ndarray, shape (T, 2)
        Planner force in effect at ``t`` (zero-order held) [N m].
    d : ndarray, shape (T, 2)
        Signed obstacle distance per joint at ``t`` [m].
    e : ndarray, shape (T, 2)
        Goal error ``q − q_d`` [rad].
    lyapunov : ndarray, shape (T,)
        ``V = ½ aᵀ M a + ½ ηᵀ L η`` with the true ``M`` and ``L`` [J].
    clearance : ndarray, shape (T,)
        Smallest clearance over links and obstacles [m] (``inf`` when none has appeared).
    obstacles : ndarray, shape (T, n_obs, 2)
        Obstacle reference points [m].
    obstacle_clearance : ndarray, shape (T, n_obs)
        Clearance of each obstacle to the nearer link [m].
    status : str
        ``"goal" | "collision" | "diverged" | "timeout"``.
    metrics : Metrics
    scenario_name : str
    message : str
        Why the run stopped, in words (which state diverged, ...).
    """

    time: FloatArray
    q: FloatArray
    qd: FloatArray
    current: FloatArray
    i_d: FloatArray
    voltage: FloatArray
    f_art: FloatArray
    d: FloatArray
    e: FloatArray
    lyapunov: FloatArray
    clearance: FloatArray
    obstacles: FloatArray
    status: str
    metrics: Metrics
    scenario_name: str
    obstacle_clearance: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    message: str = ""

    def save_npz(self, path: str | os.PathLike[str]) -> None:
        """Write every series, the status and the metrics to a compressed ``.npz`` file."""
        arrays = {name: getattr(self, name) for name in _SERIES}
        np.savez_compressed(
            Path(path),
            **arrays,
            status=np.array(self.status),
            scenario_name=np.array(self.scenario_name),
            message=np.array(self.message),
            metrics=np.array(json.dumps(self.metrics.to_dict())),
        )

    @classmethod
    def load_npz(cls, path: str | os.PathLike[str]) -> SimResult:
        """Read a file written by :meth:`save_npz` (no pickles)."""
        with np.load(Path(path), allow_pickle=False) as data:
            arrays = {name: np.asarray(data[name], dtype=float) for name in _SERIES}
            return cls(
                **arrays,
                status=str(data["status"]),
                scenario_name=str(data["scenario_name"]),
                message=str(data["message"]),
                metrics=Metrics.from_dict(json.loads(str(data["metrics"]))),
            )

    def columns(self) -> tuple[list[str], FloatArray]:
        """Column names and the (T, n_columns) table written by :meth:`save_csv`."""
        names = ["t"]
        blocks: list[FloatArray] = [self.time[:, None]]
        for label, arr in (
            ("q", self.q),
            ("qd", self.qd),
            ("I", self.current),
            ("Id", self.i_d),
            ("u", self.voltage),
            ("F", self.f_art),
            ("d", self.d),
            ("e", self.e),
        ):
            names += [f"{label}1", f"{label}2"]
            blocks.append(arr)
        names += ["V", "clearance"]
        blocks += [self.lyapunov[:, None], self.clearance[:, None]]
        for k in range(self.obstacles.shape[1]):
            names += [f"obs{k}_x", f"obs{k}_y"]
            blocks.append(self.obstacles[:, k, :])
        return names, np.concatenate(blocks, axis=1)

    def save_csv(self, path: str | os.PathLike[str]) -> None:
        """Write the time series as CSV with a header row (SI units, angles in rad)."""
        names, table = self.columns()
        np.savetxt(
            Path(path), table, delimiter=",", header=",".join(names), comments="", fmt="%.10g"
        )


# ------------------------------------------------------------------------- monitoring


class _Monitor:
    """Collects output samples of a batch and decides, per member, when to stop."""

    def __init__(self, loop: ClosedLoop, scenario: Scenario, batch: int) -> None:
        self.loop = loop
        self.goal = scenario.goal
        self.sim = scenario.simulation
        self.times: list[float] = []
        self.states: list[FloatArray] = []
        self.forces: list[FloatArray] = []
        self.status = ["running"] * batch
        self.message = [""] * batch
        self.stop_index = np.full(batch, -1)
        self.goal_since = np.full(batch, np.nan)
        self._active = np.ones(batch, dtype=bool)

    @property
    def active(self) -> BoolArray:
        """Members still running (a fresh array after every change: do not modify it)."""
        return self._active

    def _set(self, b: int, status: str) -> None:
        self.status[b] = status
        self._active = np.array([s == "running" for s in self.status])

    def _stop(self, b: int, status: str, message: str) -> None:
        self._set(b, status)
        self.message[b] = message
        self.stop_index[b] = len(self.times) - 1

    def diverge(self, b: int, t: float, x: FloatArray | None, reason: str = "") -> None:
        """Mark member ``b`` diverged at time ``t`` (naming the state that blew up)."""
        if self.status[b] != "running":
            return
        if x is not None:
            reason = _divergence_reason(x) or reason
        self._set(b, "diverged")
        self.message[b] = f"diverged at t = {t:.4f} s: {reason}"
        self.stop_index[b] = len(self.times) - 1

    def observe(
        self, t: float, x: FloatArray, f_art: FloatArray, reading: SensorReading | None = None
    ) -> None:
        """Record an output sample ``x (B, 8)`` with the force in effect; update statuses.

        ``reading`` is the sensor reading at ``(t, x)`` when the caller already has it.
        """
        bad = ~_healthy(x)
        for b in np.flatnonzero(bad & self.active):
            self.diverge(int(b), t, x[b])
        active = self.active & ~bad
        if not active.any():
            return
        self.times.append(t)
        previous = self.states[-1] if self.states else np.where(bad[:, None], 0.0, x)
        x_rec = np.where(active[:, None], x, previous)
        self.states.append(x_rec)
        self.forces.append(np.where(active[:, None], f_art, 0.0))
        if reading is None or not active.all():
            reading = self.loop.sense(t, x_rec)
        err = np.abs(x_rec[:, 0:2] - np.asarray(self.loop.q_goal))
        in_goal = np.all(err < self.goal.tolerance, axis=1) & (
            np.linalg.norm(x_rec[:, 2:4], axis=1) < self.goal.speed_tolerance
        )
        self.goal_since = np.where(
            in_goal, np.where(np.isnan(self.goal_since), t, self.goal_since), np.nan
        )
        settled = in_goal & (t - self.goal_since >= self.goal.settle_time - _TIME_TOL)
        for b in np.flatnonzero(active):
            if reading.collided[b] and self.sim.stop_on_collision:
                self._stop(
                    int(b),
                    "collision",
                    f"collision at t = {t:.4f} s (clearance {reading.clearance[b]:.4g} m)",
                )
            elif settled[b] and self.sim.stop_at_goal:
                self._stop(
                    int(b),
                    "goal",
                    f"goal reached at t = {self.goal_since[b]:.4f} s, settled at t = {t:.4f} s",
                )

    def observe_quiet(
        self, times: FloatArray, states: FloatArray, forces: FloatArray, reading: SensorReading
    ) -> int:
        """Record the leading samples of a block in which nothing happens; return how many.

        ``states (K, B, 8)``, ``forces (K, B, 2)`` and ``reading`` (fields ``(K, B, ...)``) at
        ``times (K,)``. While every member runs, samples before the first one at which a member
        diverges, collides (when that stops it) or settles at the goal (when that stops it)
        change nothing but the records and the goal clocks: they are taken in one go, with the
        numbers :meth:`observe` gives one by one. The sample where something happens and those
        after it are left to :meth:`observe`.
        """
        if not self._active.all():
            return 0
        k_all = times.shape[0]
        with np.errstate(invalid="ignore"):
            bad = ~_healthy(states)
            err = np.abs(states[..., 0:2] - np.asarray(self.loop.q_goal))
            in_goal = np.all(err < self.goal.tolerance, axis=-1) & (
                np.linalg.norm(states[..., 2:4], axis=-1) < self.goal.speed_tolerance
            )
        index = np.arange(k_all)[:, None]
        start = np.maximum.accumulate(np.where(in_goal, -1, index), axis=0) + 1
        first = np.where(np.isnan(self.goal_since), times[0], self.goal_since)
        since = np.where(start == 0, first, times[np.minimum(start, k_all - 1)])
        since = np.where(in_goal, since, np.nan)
        settled = in_goal & (times[:, None] - since >= self.goal.settle_time - _TIME_TOL)
        event = bad.copy()
        if self.sim.stop_on_collision:
            event |= reading.collided
        if self.sim.stop_at_goal:
            event |= settled
        hit = np.flatnonzero(event.any(axis=1))
        m = int(hit[0]) if hit.size else k_all
        if m:
            self.times.extend(times[:m].tolist())
            self.states.extend(states[:m])
            self.forces.extend(forces[:m])
            self.goal_since = since[m - 1]
        return m

    def finish(self, t: float) -> None:
        """End of the run: members still running time out (or sit at the goal)."""
        last = len(self.times) - 1
        for b, status in enumerate(self.status):
            if status == "running":
                settled = not np.isnan(self.goal_since[b]) and (
                    t - self.goal_since[b] >= self.goal.settle_time - _TIME_TOL
                )
                self._set(b, "goal" if settled else "timeout")
                self.message[b] = (
                    f"at the goal at the end (t = {t:.4f} s)"
                    if settled
                    else f"time out at t = {t:.4f} s"
                )
                self.stop_index[b] = last


def _healthy(x: FloatArray) -> BoolArray:
    """Rows of ``x (B, 8)`` that are finite and within the absurdity limits."""
    # NaN and ±inf fail the comparison: finite and within the limits in one test
    ok: BoolArray = np.all(np.abs(x) <= _STATE_LIMITS, axis=-1)
    return ok


def _divergence_reason(x: FloatArray) -> str:
    """Which component of one state ``x (8,)`` is non-finite or absurd."""
    for k in range(8):
        v = float(x[k])
        if not math.isfinite(v):
            return f"state {STATE_NAMES[k]} is {v}"
        if abs(v) > _STATE_LIMITS[k]:
            return (
                f"state {STATE_NAMES[k]} = {v:.4g} {_STATE_UNITS[k]} exceeds "
                f"{_STATE_LIMITS[k]:g} {_STATE_UNITS[k]}"
            )
    return ""


# ------------------------------------------------------------------- continuous mode


class _Counter:
    def __init__(self) -> None:
        self.calls = 0


_SOLVERS_WITH_JAC = ("LSODA", "BDF", "Radau")
_DENSE_BATCH = 16
"""Up to this batch size the solvers get a dense Jacobian (a sparse LU of a few 8x8 blocks costs
more than the dense one), above it a sparse block-diagonal one."""
_RECORD_BLOCK = 8
"""Output samples sensed together (at 100 Hz: 80 ms)."""
_RING = 64
"""Output samples a per-member run holds between the slowest and the fastest member."""


def _batched_jacobian(
    rows_fun: Callable[[FloatArray], FloatArray],
    y: FloatArray,
    batch: int,
    sparse: bool,
) -> Any:
    """Forward-difference Jacobian of a batch of independent 8-state systems, in one call.

    ``rows_fun`` evaluates stacked rows ``(R, B, 8)`` at once: the unperturbed batch and the 8
    perturbed copies go through the closed loop together, so the Jacobian costs about one
    right-hand-side call, whatever ``B``.
    """
    from plant.integrate import jacobian_from_rows, perturbed_rows

    rows, h = perturbed_rows(y.reshape(batch, 8))
    blocks = jacobian_from_rows(rows_fun(rows), h)  # blocks[b, i, k] = ∂ẋ_i/∂x_k of member b
    if sparse:
        from scipy.sparse import block_diag

        return block_diag(list(blocks), format="csc")
    jac = np.zeros((batch * 8, batch * 8))
    for b in range(batch):
        jac[8 * b : 8 * b + 8, 8 * b : 8 * b + 8] = blocks[b]
    return jac


class _JacobianCache:
    """Batched finite-difference Jacobian that a restarted solver may reuse once.

    A solver restarted at a planner sample asks for the Jacobian first thing; the one of the
    previous interval (10 ms old) serves the Newton iterations as well. Any later request (the
    solver saw slow convergence) gets a fresh one.
    """

    def __init__(
        self, rows_fun: Callable[[float, FloatArray], FloatArray], batch: int, *, sparse: bool
    ) -> None:
        self.rows_fun = rows_fun
        self.batch = batch
        self.sparse = sparse
        self.cached: Any = None
        self.reuse = False

    def restart(self) -> None:
        self.reuse = self.cached is not None

    def __call__(self, t: float, y: FloatArray) -> Any:
        if not self.reuse:
            self.cached = _batched_jacobian(
                lambda rows: self.rows_fun(t, rows), y, self.batch, self.sparse
            )
        self.reuse = False
        return self.cached


def _sample_times(rate: float, t_end: float) -> FloatArray:
    n = int(math.floor(t_end * rate + 1e-9))
    times = np.arange(n + 1) / rate
    if t_end - times[-1] > _TIME_TOL:
        times = np.append(times, t_end)
    return times


class _Run:
    """What every continuous-mode run holds: the loop, the monitor, the output times."""

    def __init__(
        self,
        loop: ClosedLoop,
        scenario: Scenario,
        x0: FloatArray,
        t_end: float,
        monitor: _Monitor,
        counter: _Counter,
        progress: Callable[[float], None] | None,
    ) -> None:
        self.loop, self.monitor, self.counter, self.progress = loop, monitor, counter, progress
        self.sim = scenario.simulation
        self.batch = x0.shape[0]
        self.t_end = t_end
        self.planner_rate = scenario.planner.rate
        self.outputs = _sample_times(self.sim.output_rate, t_end)
        # one member of a configuration the kernels cover: its right-hand side and readings
        # compiled (the same numbers as the numpy loop's), RADAU5 too
        self.fast: CompiledLoop | None = None
        if self.batch == 1:
            self.fast = compiled_loop(loop)
        self._setup(x0)

    def _setup(self, x0: FloatArray) -> None:
        """The run's own state, from the initial states ``x0 (B, 8)``."""
        raise NotImplementedError

    def before_sample(self, t: float) -> None:
        """Called before the monitor sees the sample at ``t``."""

    def observe(self, times: FloatArray, states: FloatArray, held: FloatArray | None) -> None:
        """Hand output samples ``states (K, B, 8)`` at ``times (K,)`` to the monitor in order.

        They are sensed in one call; the forces in effect are ``held (K, B, 2)`` for a sampled
        planner, else computed from the readings.
        """
        from plant.sensing import SensorReading

        safe = np.where(_healthy(states)[..., None], states, 0.0)
        if self.fast is not None:  # one member
            d, nearest, clearance, forces = self.fast.observe(
                times, safe, None if held is None else held[0]
            )
            reading = SensorReading(
                d=d[:, None], clearance=clearance[:, None], nearest=nearest[:, None],
                collided=clearance[:, None] <= 0.0,
            )  # fmt: skip
            forces = forces[:, None]
        else:
            reading = self.loop.sense(times[:, None], safe)
            forces = held if held is not None else self.loop.forces(times[:, None], safe, reading)
        quiet = type(self).before_sample is _Run.before_sample  # no per-sample hook
        k, listed = 0, times.tolist()
        while k < len(listed):
            if quiet:
                sl = slice(k, None)
                part = SensorReading(
                    d=reading.d[sl], clearance=reading.clearance[sl],
                    nearest=reading.nearest[sl], collided=reading.collided[sl],
                )  # fmt: skip
                m = self.monitor.observe_quiet(times[sl], states[sl], forces[sl], part)
                if self.progress is not None:
                    for t in listed[k : k + m]:
                        self.progress(t)
                k += m
                if k == len(listed):
                    break
            t = listed[k]
            self.before_sample(t)
            part = SensorReading(
                d=reading.d[k],
                clearance=reading.clearance[k],
                nearest=reading.nearest[k],
                collided=reading.collided[k],
            )
            self.monitor.observe(t, states[k], forces[k].copy(), part)
            if self.progress is not None:
                self.progress(t)
            k += 1


class _ContinuousRun(_Run):
    """The continuous mode: one stiff-solver run per planner interval (or one in all)."""

    def _setup(self, x0: FloatArray) -> None:
        self.x0, self.x = x0, x0.copy()
        self.next_output = 0
        self.held = np.zeros((self.batch, 2))
        self.frozen = np.zeros(self.batch, dtype=bool)
        self.pending: list[tuple[FloatArray, FloatArray]] = []
        self.step: float | None = None
        tol = {"rtol": self.sim.rtol, "atol": self.sim.atol}
        self.jac: _JacobianCache | None = None
        self.make_solver: Callable[[float, float, float | None], Any]
        fast = self.fast
        if self.sim.method == "RADAU5" and fast is not None:  # the whole step compiled
            self.make_solver = lambda t0, tb, first: CompiledRadau(
                fast, t0, self.x, tb, first_step=first,
                held=self.held if self.planner_rate is not None else None, **tol,
            )  # fmt: skip
            return
        if self.sim.method == "RADAU5":  # ours: takes the stacked rows and the (B, 8) states
            from plant.integrate import StackedRadau

            self.make_solver = lambda t0, tb, first: StackedRadau(
                self.rhs_times, t0, self.x, tb, first_step=first, **tol
            )
            return
        import scipy.integrate as si

        method = getattr(si, self.sim.method)
        options: dict[str, Any] = dict(tol)
        if self.sim.method in _SOLVERS_WITH_JAC:
            self.jac = _JacobianCache(
                self.rhs_rows,
                self.batch,
                sparse=self.sim.method != "LSODA" and self.batch > _DENSE_BATCH,
            )
            options["jac"] = self.jac
        self.make_solver = lambda t0, tb, first: method(
            self.rhs, t0, self.x.reshape(-1), tb, first_step=first, **options
        )

    def rhs(self, t: float, y: FloatArray) -> FloatArray:
        """Flattened closed-loop derivative; stopped members are frozen."""
        return self.rhs_rows(t, y.reshape(self.batch, 8)).reshape(-1)

    def rhs_times(self, t: FloatArray, state: FloatArray) -> FloatArray:
        """Closed-loop derivative of rows ``state (R, B, 8)`` at times ``t (R, 1)``.

        Rows with a non-finite state get NaN derivatives; the others are evaluated as usual.
        """
        self.counter.calls += 1
        finite = np.isfinite(state)
        if finite.all():
            return self._rate(t, state)
        bad: BoolArray = ~np.all(finite, axis=-1)
        dx = self._rate(t, np.where(bad[..., None], 0.0, state))
        return np.where(bad[..., None], np.nan, dx)

    def rhs_rows(self, t: float | FloatArray, state: FloatArray) -> FloatArray:
        """Closed-loop derivative of states ``(..., B, 8)`` (rows evaluated together)."""
        self.counter.calls += 1
        if not np.isfinite(state).all():
            return np.full_like(state, np.nan)
        return self._rate(t, state)

    def _rate(self, t: float | FloatArray, state: FloatArray) -> FloatArray:
        if self.fast is not None:  # one member, not frozen while it runs
            held = self.held[0] if self.planner_rate is not None else None
            times = np.broadcast_to(np.asarray(t, dtype=float), state.shape[:-1])
            return self.fast.rates(times.reshape(-1), state, held).reshape(state.shape)
        f = self.held if self.planner_rate is not None else self.loop.forces(t, state)
        dx: FloatArray = self.loop.rate(t, state, f)
        if self.frozen.any():
            dx = np.where(self.frozen[:, None], 0.0, dx)
        return dx

    def record(self, times: FloatArray, states: FloatArray) -> None:
        """Hand output samples ``states (K, B, 8)`` at ``times (K,)`` to the monitor."""
        held = None
        if self.planner_rate is not None:
            held = np.broadcast_to(self.held, (len(times), *self.held.shape))
        self.observe(times, states, held)

    def run(self) -> None:
        """Integrate to the end, or until every member has stopped."""
        if self.planner_rate is not None:  # the held force jumps at every planner sample
            bounds = _sample_times(self.planner_rate, self.t_end)
        else:
            bounds = np.array([0.0, self.t_end])
        for ta, tb in zip(bounds[:-1], bounds[1:], strict=True):
            if self.planner_rate is not None:
                self.held = self.loop.forces(ta, self.x)
            if (
                self.next_output < len(self.outputs)
                and abs(self.outputs[self.next_output] - ta) <= _TIME_TOL
            ):
                self.queue(self.outputs[self.next_output : self.next_output + 1], self.x[None])
                self.next_output += 1
            t0 = float(ta)
            while self.monitor.active.any() and t0 < tb - _TIME_TOL:
                t0 = self.solve(t0, float(tb), last=tb >= self.t_end - _TIME_TOL)
            self.flush()  # the held force changes at the next sample
            if not self.monitor.active.any():
                return
            if self.step is not None:
                self.step = min(self.step, float(tb - ta))

    def solve(self, t0: float, tb: float, *, last: bool) -> float:
        """One solver run from ``t0`` towards ``tb``; returns where it stopped.

        It stops early when a member stops (the right-hand side changes: restart) or when the
        solver fails (every member still running is then marked diverged).
        """
        if self.jac is not None:
            self.jac.restart()
        first = None if self.step is None else min(self.step, tb - t0)
        solver = self.make_solver(t0, tb, first)
        try:
            if isinstance(solver, CompiledRadau):
                return self._drive_compiled(solver, tb, last)
            return self._drive(solver, tb, last)
        finally:
            if isinstance(solver, CompiledRadau):  # its calls never pass through rhs_times
                self.counter.calls += solver.calls

    def _drive_compiled(self, solver: CompiledRadau, tb: float, last: bool) -> float:
        """:meth:`_drive` for the compiled solver of one member: many steps per call.

        The same decisions at the same points: the output samples each step covers, queued;
        a failed step or an absurd state reported as :meth:`_drive` reports it; the monitor
        consulted whenever a block of samples has been handed over (it cannot decide sooner).
        """
        while solver.status == "running":
            first = self.next_output
            stop, event, samples = solver.advance(
                self.outputs, first, tb, last=last, block=_RECORD_BLOCK,
                limits=_STATE_LIMITS, tol=_TIME_TOL,
            )  # fmt: skip
            sizes = solver.last_step_sizes
            if sizes:
                self.step = max(sizes)
            if stop > first:
                self.next_output = stop
                self.queue(self.outputs[first:stop], samples[:, None, :].copy())
            y_now = solver.y.reshape(1, 8)
            if event == "failed":
                self.flush()
                if self.monitor.active[0]:
                    self.monitor.diverge(0, solver.t, y_now[0], f"RADAU5 failed: {solver.message}")
                return tb
            if event == "unhealthy":
                self.flush()
                self.monitor.diverge(0, solver.t, y_now[0])
                return tb
            if not self.monitor.active.any():
                return tb
        self.x = solver.y.reshape(1, 8).copy()
        return tb

    def _drive(self, solver: Any, tb: float, last: bool) -> float:
        """Step ``solver`` towards ``tb``: the body of :meth:`solve`."""
        sizes: list[float] = []
        while solver.status == "running":
            solver.step()
            y_now = solver.y.reshape(self.batch, 8)
            if solver.status == "failed":
                self.flush()
                for b in np.flatnonzero(self.monitor.active):
                    reason = f"{self.sim.method} failed: {solver.message}"
                    self.monitor.diverge(int(b), solver.t, y_now[b], reason)
                return tb
            sizes.append(solver.step_size)
            self.step = max(sizes[-2:])
            self.emit(solver, tb, last)
            bad = ~self.frozen & ~_healthy(y_now)
            if bad.any():
                self.flush()
            for b in np.flatnonzero(bad & self.monitor.active):
                self.monitor.diverge(int(b), solver.t, y_now[b])
            if not self.monitor.active.any():
                return tb
            if bad.any():  # freeze the diverged at their last recorded state and restart
                self.x = y_now.copy()
                states = self.monitor.states
                self.x[bad] = states[-1][bad] if states else self.x0[bad]
                self.frozen |= bad
                return float(solver.t)
        self.x = solver.y.reshape(self.batch, 8).copy()
        return tb

    def emit(self, solver: Any, tb: float, last: bool) -> None:
        """Record the output samples the last step covered (dense output between steps)."""
        outputs, first = self.outputs, self.next_output
        stop = first
        while (
            stop < len(outputs)
            and outputs[stop] <= solver.t + _TIME_TOL
            and (outputs[stop] < tb - _TIME_TOL or last)
        ):
            stop += 1
        if stop == first:
            return
        times = outputs[first:stop]
        at_step = np.abs(times - solver.t) <= _TIME_TOL
        states = np.empty((len(times), self.batch, 8))
        if not at_step.all():
            dense = solver.dense_output()
            states[~at_step] = np.asarray(dense(times[~at_step])).T.reshape(-1, self.batch, 8)
        states[at_step] = solver.y.reshape(self.batch, 8)
        self.next_output = stop
        self.queue(times, states)

    def queue(self, times: FloatArray, states: FloatArray) -> None:
        """Record output samples in blocks of :data:`_RECORD_BLOCK` (sensed in one call).

        The solver runs at most one block past a stop before the monitor sees it: a few dozen
        milliseconds of simulated time whose samples are not recorded.
        """
        self.pending.append((times, states))
        if sum(len(t) for t, _ in self.pending) >= _RECORD_BLOCK:
            self.flush()

    def flush(self) -> None:
        """Hand the queued output samples to the monitor."""
        if self.pending:
            times = np.concatenate([t for t, _ in self.pending])
            states = np.concatenate([x for _, x in self.pending])
            self.pending = []
            self.record(times, states)


class _MemberRun(_Run):
    """The continuous mode on per-member steps (:class:`plant.integrate.MemberRosenbrock`).

    Each member has its own time and step size; every right-hand-side call evaluates all of them.
    Output samples are interpolated into a ring of :data:`_RING` slots as each member passes
    them, and handed to the monitor (sensed in one call) once every running member has passed
    them; no member steps past the last free slot, so none runs far ahead of the slowest.
    """

    def _setup(self, x0: FloatArray) -> None:
        from plant.integrate import MemberRosenbrock

        b = self.batch
        self.samples = np.full((_RING, b, 8), np.nan)
        self.held_at = np.zeros((_RING, b, 2))
        self.filled = np.zeros(b, dtype=np.intp)  # outputs interpolated so far, per member
        self.recorded = 0  # outputs handed to the monitor
        self.failed: dict[int, tuple[float, FloatArray, str]] = {}
        self.period = math.inf if self.planner_rate is None else 1.0 / self.planner_rate
        self.held = np.zeros((b, 2))
        self.next_sample = np.full(b, self.period)
        if self.planner_rate is not None:
            self.held = self.loop.forces(0.0, x0)
        # copies of one plant with a planner sensed at every call: the compiled right-hand side
        self.fast_rows = compiled_loop(self.loop) if self.planner_rate is None else None
        self.ros = MemberRosenbrock(self.rhs, 0.0, x0, rtol=self.sim.rtol, atol=self.sim.atol)
        self.samples[0], self.held_at[0] = x0, self.held
        self.filled[:] = 1

    def rhs(self, t: FloatArray, y: FloatArray) -> FloatArray:
        """Closed-loop derivative of rows ``y (R, B, 8)`` at times ``t (R, B)``."""
        self.counter.calls += 1
        if self.fast_rows is not None:  # rows with a non-finite entry get NaN there too
            times = np.broadcast_to(t, y.shape[:-1]).reshape(-1)
            return self.fast_rows.rates(times, y).reshape(y.shape)
        bad: BoolArray = ~np.all(np.isfinite(y), axis=-1)
        if bad.any():
            y = np.where(bad[..., None], 0.0, y)
        f = self.held if self.planner_rate is not None else self.loop.forces(t, y)
        dx: FloatArray = self.loop.rate(t, y, f)
        if bad.any():
            dx[bad] = np.nan
        return dx

    def run(self) -> None:
        """Integrate every member to the end, or until it stops."""
        ros, outputs = self.ros, self.outputs
        while True:
            last_slot = outputs[min(self.recorded + _RING - 1, len(outputs) - 1)]
            bound = np.minimum(np.minimum(self.next_sample, self.t_end), last_slot)
            running = self.monitor.active & (ros.t < bound - _TIME_TOL)
            running[list(self.failed)] = False
            if not running.any():
                if not self.flush(final=True):
                    break
                continue
            accept = ros.step(bound, running)
            for b in np.flatnonzero(running & ros.stalled):
                self.failed[int(b)] = (float(ros.t[b]), ros.y[b].copy(), "step size underflow")
            if accept.any():
                healthy = _healthy(ros.y)
                for b in np.flatnonzero(accept & ~healthy):
                    self.failed[int(b)] = (float(ros.t[b]), ros.y[b].copy(), "")
                self.fill(accept & healthy)
                if self.planner_rate is not None:
                    self.resample(accept & healthy)
            self.flush(final=False)
        for member, (t, x, reason) in sorted(self.failed.items()):
            self.monitor.diverge(member, t, x, f"RODAS4: {reason}" if reason else "")

    def fill(self, members: BoolArray) -> None:
        """Interpolate the output samples the members' last steps passed."""
        ros, outputs = self.ros, self.outputs
        last = np.searchsorted(outputs, ros.t + _TIME_TOL, side="right")
        count = np.where(members, last - self.filled, 0)
        for j in range(int(count.max(initial=0))):
            m = np.flatnonzero(count > j)
            k = self.filled[m] + j
            states = ros.interpolate(m, outputs[k])
            exact = np.abs(outputs[k] - ros.t[m]) <= _TIME_TOL
            states[exact] = ros.y[m[exact]]
            self.samples[k % _RING, m] = states
            self.held_at[k % _RING, m] = self.held[m]
        self.filled = np.where(members, last, self.filled)

    def resample(self, members: BoolArray) -> None:
        """New held planner forces for the members that reached a planner sample."""
        ros = self.ros
        hit = members & (np.abs(ros.t - self.next_sample) <= _TIME_TOL)
        if not hit.any():
            return
        fresh = self.loop.forces(ros.t, ros.y)
        self.held = np.where(hit[:, None], fresh, self.held)
        self.next_sample = np.where(hit, self.next_sample + self.period, self.next_sample)
        # a sample at the planner instant sees the new force, as in the restarted solver
        k = self.filled - 1
        at = hit & (np.abs(self.outputs[k] - ros.t) <= _TIME_TOL)
        self.held_at[k[at] % _RING, np.flatnonzero(at)] = self.held[at]
        ros.relinearise()

    def _complete(self) -> int:
        """Outputs that every member still running has passed (and that someone needs)."""
        need = self.monitor.active.copy()
        failed = list(self.failed)
        need[failed] = False
        if need.any():
            return int(self.filled[need].min())
        # only members that failed are left: their samples up to the failure
        return max([self.recorded, *(int(self.filled[b]) for b in failed)])

    def flush(self, *, final: bool) -> bool:
        """Hand the completed output samples to the monitor; whether any were handed."""
        complete = min(self._complete(), len(self.outputs))
        first = self.recorded
        if complete <= first or (not final and complete - first < _RECORD_BLOCK):
            return False
        for k0 in range(first, complete, _RING // 2):
            k1 = min(k0 + _RING // 2, complete)
            self.record(np.arange(k0, k1))
        return True

    def record(self, ks: np.ndarray) -> None:
        """Hand the samples ``ks`` to the monitor in order."""
        held = self.held_at[ks % _RING] if self.planner_rate is not None else None
        self.observe(self.outputs[ks], self.samples[ks % _RING], held)
        self.recorded = int(ks[-1]) + 1

    def before_sample(self, t: float) -> None:
        """Report the failures that happened before the sample at ``t``."""
        for b, (t_fail, x, reason) in list(self.failed.items()):
            if t_fail < t - _TIME_TOL:
                self.monitor.diverge(b, t_fail, x, f"RODAS4: {reason}" if reason else "")
                del self.failed[b]


# ---------------------------------------------------------------------- digital mode


def _etd_coefficients(z: FloatArray, h: float) -> tuple[FloatArray, ...]:
    """ETDRK4 coefficients for ``y' = λ y + N``, ``z = λ h`` per component (Kassam–Trefethen).

    ``z`` of any shape; every coefficient has its shape.
    """
    shape = np.shape(z)
    coeffs = _etd_coefficients_flat(np.asarray(z, dtype=float).reshape(-1), h)
    return tuple(c.reshape(shape) for c in coeffs)


def _etd_coefficients_flat(z: FloatArray, h: float) -> tuple[FloatArray, ...]:
    roots = np.exp(1j * np.pi * (np.arange(1, 33) - 0.5) / 32)
    lr = z[:, None] + roots[None, :]
    e_lr = np.exp(lr)

    def mean(values: npt.NDArray[np.complex128]) -> FloatArray:
        return np.asarray(np.real(np.mean(values, axis=1)), dtype=float)

    q = h * mean((np.exp(lr / 2) - 1) / lr)
    f1 = h * mean((-4 - lr + e_lr * (4 - 3 * lr + lr**2)) / lr**3)
    f2 = h * mean((2 + lr + e_lr * (lr - 2)) / lr**3)
    f3 = h * mean((-4 - 3 * lr - lr**2 + e_lr * (4 - lr)) / lr**3)
    return np.exp(z), np.exp(z / 2), q, f1, f2, f3


def check_digital(scenario: Scenario, loop: ClosedLoop | None = None) -> int:
    """Check a digital-controller configuration; return the number of plant substeps.

    Conditions (accept limits, half the stability limits of the sampled loops):

    - current loop: ``(R + K_P + ρ₂²/ε₂) T_s / L < 1`` per joint;
    - damping: ``T_s λ_max(M(q)⁻¹ (K_D + ρ₁²/ε₁)) < 1`` over all elbow angles;
    - substep: ``h R / L < 0.5`` with ``h = T_s / substeps``.

    Parameters
    ----------
    scenario : Scenario
        With ``controller.rate`` set.
    loop : ClosedLoop, optional
        Its plant objects (built from the scenario when omitted).

    Returns
    -------
    int
        Substeps per controller sample (``simulation.substeps`` or the smallest that passes).

    Raises
    ------
    SimulationConfigError
        Naming the minimum controller rate (or substeps) that would work.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> check_digital(Scenario(name="x", controller={"rate": 1000.0}))
    Traceback (most recent call last):
    ...
    plant.simulate.SimulationConfigError: digital controller at 1000 Hz: ...
    """
    rate = scenario.controller.rate
    if rate is None:
        raise SimulationConfigError("check_digital: controller.rate is null (continuous mode)")
    loop = loop or ClosedLoop.from_scenario(scenario)
    ts = 1.0 / rate
    c = scenario.controller
    r = np.asarray(loop.motors.resistance)
    ell = np.asarray(loop.motors.inductance)
    pole = (r + np.asarray(c.kp) + c.rho2**2 / c.eps2) / ell
    worst = int(np.argmax(pole))
    if pole[worst] * ts >= _CURRENT_LOOP_LIMIT:
        need = pole[worst] / _CURRENT_LOOP_LIMIT
        raise SimulationConfigError(
            f"digital controller at {rate:g} Hz: the sampled current loop of joint {worst + 1} "
            f"needs (R + K_P + rho2^2/eps2)*T_s/L < {_CURRENT_LOOP_LIMIT:g}, got "
            f"{pole[worst] * ts:.3g}; use a controller rate above {_round_up(need)} Hz "
            "(or lower K_P / rho2, or the continuous mode: controller.rate: null)"
        )
    damping = _max_damping_rate(loop.arm, np.asarray(c.kd) + np.asarray(c.rho1) ** 2 / c.eps1)
    if damping * ts >= _DAMPING_LIMIT:
        raise SimulationConfigError(
            f"digital controller at {rate:g} Hz: the sampled damping needs "
            f"T_s*lambda_max(M^-1 (K_D + rho1^2/eps1)) < {_DAMPING_LIMIT:g}, "
            f"got {damping * ts:.3g}; "
            f"use a controller rate above {_round_up(damping / _DAMPING_LIMIT)} Hz"
        )
    electrical = float(np.max(r / ell))
    minimum = math.floor(ts * electrical / _SUBSTEP_LIMIT) + 1
    substeps = scenario.simulation.substeps
    if substeps is None:
        return minimum
    if ts / substeps * electrical >= _SUBSTEP_LIMIT:
        raise SimulationConfigError(
            f"digital mode: {substeps} substeps per sample at {rate:g} Hz give h*R/L = "
            f"{ts / substeps * electrical:.3g} >= {_SUBSTEP_LIMIT:g}; "
            f"use at least {minimum} substeps"
        )
    return substeps


def _round_up(rate: float) -> int:
    """Smallest integer rate [Hz] at or above ``rate`` (ignoring float noise)."""
    return math.ceil(rate * (1.0 - 1e-12))


def _max_damping_rate(arm: TwoLinkArm, damping: FloatArray) -> float:
    """``max over q2 of λ_max(M(q)⁻¹ D)`` for ``D = diag(damping)`` (closed-form 2×2)."""
    q2 = np.linspace(-np.pi, np.pi, 361)
    m = arm.mass_matrix(np.stack([np.zeros_like(q2), q2], axis=-1))
    a, b, d = m[:, 0, 0], m[:, 0, 1], m[:, 1, 1]
    # det(D − λM) = 0:  det(M) λ² − (a D2 + d D1) λ + D1 D2 = 0
    det = a * d - b * b
    trace = a * damping[1] + d * damping[0]
    disc = np.sqrt(np.maximum(trace**2 - 4.0 * det * damping[0] * damping[1], 0.0))
    return float(np.max((trace + disc) / (2.0 * det)))


def _run_digital(
    loop: ClosedLoop,
    scenario: Scenario,
    x0: FloatArray,
    t_end: float,
    monitor: _Monitor,
    counter: _Counter,
    progress: Callable[[float], None] | None,
    substeps: int,
) -> None:
    rate = float(scenario.controller.rate)  # type: ignore[arg-type]
    ts = 1.0 / rate
    h = ts / substeps
    batch = x0.shape[0]
    pole = loop.electrical_pole  # (2,) or (B, 2) per member
    lam = np.concatenate([np.zeros((*pole.shape[:-1], 4)), -pole], axis=-1)
    coeffs = _etd_coefficients(lam * h, h)
    decay = math.exp(-ts / scenario.controller.id_filter)
    planner_rate = scenario.planner.rate
    n_samples = int(round(t_end * rate))
    out_period = 1.0 / scenario.simulation.output_rate
    plan_period = 1.0 / planner_rate if planner_rate is not None else 0.0
    next_out, next_plan = 0.0, 0.0
    x = x0.copy()
    force = np.zeros((batch, 2))
    for k in range(n_samples + 1):
        t = k * ts
        if t >= next_plan - _TIME_TOL:  # every sample when the planner has no rate of its own
            force = loop.forces(t, x)
            while next_plan <= t + _TIME_TOL and plan_period > 0.0:
                next_plan += plan_period
        if t >= next_out - _TIME_TOL or k == n_samples:
            monitor.observe(t, x, force)
            while next_out <= t + _TIME_TOL:
                next_out += out_period
            if progress is not None:
                progress(t)
        active = monitor.active
        if k == n_samples or not active.any():
            return
        ctl = loop.control(x, force)
        y = x[:, 0:6]
        if scenario.simulation.digital_integrator == "etdrk4":
            for s in range(substeps):
                y = _etdrk4_step(loop, t + s * h, h, y, ctl.voltage, lam, coeffs, counter)
        else:
            y = _reference_step(loop, scenario, t, ts, y, ctl.voltage, counter)
        z = ctl.i_d + (x[:, 6:8] - ctl.i_d) * decay
        x_new = np.concatenate([y, z], axis=-1)
        bad = ~_healthy(x_new) & active
        for b in np.flatnonzero(bad):
            monitor.diverge(int(b), t + ts, x_new[b])
        x = np.where((active & ~bad)[:, None], x_new, x)


def _etdrk4_step(
    loop: ClosedLoop,
    t: float,
    h: float,
    y: FloatArray,
    voltage: FloatArray,
    lam: FloatArray,
    coeffs: tuple[FloatArray, ...],
    counter: _Counter,
) -> FloatArray:
    """One ETDRK4 substep of the plant ``y' = λ y + N(t, y)`` with the voltage held."""
    e, e2, q, f1, f2, f3 = coeffs

    def nonlinear(tt: float, yy: FloatArray) -> FloatArray:
        counter.calls += 1
        out: FloatArray = loop.plant_rate(tt, yy, voltage) - lam * yy
        return out

    nv = nonlinear(t, y)
    a = e2 * y + q * nv
    na = nonlinear(t + h / 2, a)
    b = e2 * y + q * na
    nb = nonlinear(t + h / 2, b)
    c = e2 * a + q * (2 * nb - nv)
    nc = nonlinear(t + h, c)
    out: FloatArray = e * y + f1 * nv + 2 * f2 * (na + nb) + f3 * nc
    return out


def _reference_step(
    loop: ClosedLoop,
    scenario: Scenario,
    t: float,
    ts: float,
    y: FloatArray,
    voltage: FloatArray,
    counter: _Counter,
) -> FloatArray:
    """Plant over one sample with ``solve_ivp`` (``simulation.method``, rtol, atol): a reference.

    Our methods (RADAU5, RODAS4) are replaced by scipy's Radau here.
    """
    from scipy.integrate import solve_ivp

    shape = y.shape

    def rhs(tt: float, yy: FloatArray) -> FloatArray:
        counter.calls += 1
        return loop.plant_rate(tt, yy.reshape(shape), voltage).reshape(-1)

    sim = scenario.simulation
    method = "Radau" if sim.method in ("RADAU5", "RODAS4") else sim.method  # ours: scipy's kin
    sol = solve_ivp(rhs, (t, t + ts), y.reshape(-1), method=method, rtol=sim.rtol, atol=sim.atol)
    out: FloatArray = np.asarray(sol.y[:, -1]).reshape(shape)
    return out


# --------------------------------------------------------------------- the entry point


def simulate(
    scenario: Scenario,
    *,
    duration: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimResult:
    """Run the closed loop of a scenario.

    Parameters
    ----------
    scenario : Scenario
        The experiment (see :mod:`plant.scenario`).
    duration : float, optional
        Simulated time [s]; overrides ``simulation.duration``.
    progress : callable, optional
        Called with the simulated time [s] at every recorded sample.

    Returns
    -------
    SimResult
        With ``status`` one of ``"goal" | "collision" | "diverged" | "timeout"``; never NaN.

    Raises
    ------
    SimulationConfigError
        A digital configuration that cannot be stable (checked before running).

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> result = simulate(Scenario(name="demo"), duration=0.05)
    >>> result.status, result.q.shape
    ('timeout', (6, 2))
    """
    return simulate_batch(scenario, duration=duration, progress=progress)[0]


def simulate_batch(
    scenario: Scenario,
    initial_states: npt.ArrayLike | None = None,
    *,
    duration: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> list[SimResult]:
    """Run B copies of a scenario's closed loop together, from different initial states.

    The copies share one integrator (one step-size sequence, a block-diagonal Jacobian): each
    right-hand-side call evaluates the whole batch at once. A member that stops (goal,
    collision, divergence) is frozen while the others go on.

    Parameters
    ----------
    scenario : Scenario
        The experiment.
    initial_states : array_like, shape (B, 8), optional
        ``[q, q̇, I, z]`` per member (see the module docstring); default: the scenario's own
        initial state (:func:`initial_state`), a batch of one.
    duration : float, optional
        Simulated time [s]; overrides ``simulation.duration``.
    progress : callable, optional
        Called with the simulated time [s] at every recorded sample.

    Returns
    -------
    list of SimResult
        One per member; ``rhs_calls`` and ``wall_time_s`` are those of the whole batch.

    Raises
    ------
    SimulationConfigError
        A bad duration, badly shaped initial states, an unstable digital configuration.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> s = Scenario(name="demo")
    >>> x0 = initial_state(ClosedLoop.from_scenario(s), s)
    >>> pair = simulate_batch(s, np.concatenate([x0, x0 + 0.01]), duration=0.02)
    >>> [r.status for r in pair]
    ['timeout', 'timeout']
    """
    t_end = _end_time(scenario, duration)
    started = _time.perf_counter()
    loop = ClosedLoop.from_scenario(scenario)
    if initial_states is None:
        x0 = initial_state(loop, scenario)
    else:
        x0 = np.array(initial_states, dtype=float)
        if x0.ndim != 2 or x0.shape[1] != 8 or x0.shape[0] == 0 or not np.all(_healthy(x0)):
            raise SimulationConfigError(
                f"initial_states: expected finite states of shape (B, 8), got shape {x0.shape}"
            )
    return _run(loop, [scenario] * x0.shape[0], x0, t_end, progress, started)


def simulate_members(
    scenarios: Sequence[Scenario],
    *,
    duration: float | None = None,
    progress: Callable[[float], None] | None = None,
    planner: FuzzyPlanner | None = None,
) -> list[SimResult]:
    """Run B scenarios that differ in their true plant, obstacles or start, as one batch.

    The members may differ in their true link masses and payload, their motors' ``R`` and
    ``L``, their obstacles and their start (:meth:`ClosedLoop.from_scenarios` lists the
    fields); the controller, its nominal model, the planner, the goal and the simulation
    settings are shared. As in :func:`simulate_batch`, one stiff solver integrates the batch
    (one step-size sequence, the error norm taken over the whole batch), so a member's result
    agrees with its own run to the solver's tolerance, not bit for bit, and depends on its
    batch mates at that level.

    Parameters
    ----------
    scenarios : sequence of Scenario, length B
        The members.
    duration : float, optional
        Simulated time [s]; overrides ``simulation.duration``.
    progress : callable, optional
        Called with the simulated time [s] at every recorded sample.
    planner : FuzzyPlanner, optional
        An already compiled planner for the shared ruleset (default: compile the first
        scenario's).

    Returns
    -------
    list of SimResult
        One per member, in order; ``rhs_calls`` and ``wall_time_s`` are those of the batch.

    Raises
    ------
    SimulationConfigError
        Members that differ in a shared field, a bad duration, an unstable digital setting.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> light, heavy = Scenario(name="light"), Scenario(name="heavy", arm={"payload": 2.0})
    >>> [r.scenario_name for r in simulate_members([light, heavy], duration=0.02)]
    ['light', 'heavy']
    """
    if not scenarios:
        raise SimulationConfigError("simulate_members: expected at least one scenario, got none")
    t_end = _end_time(scenarios[0], duration)
    started = _time.perf_counter()
    loop = ClosedLoop.from_scenarios(scenarios, planner=planner)
    return _run(loop, scenarios, initial_states(loop, scenarios), t_end, progress, started)


def _end_time(scenario: Scenario, duration: float | None) -> float:
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise SimulationConfigError(f"duration: expected a positive number [s], got {duration!r}")
    return float(duration if duration is not None else scenario.simulation.duration)


def _run(
    loop: ClosedLoop,
    scenarios: Sequence[Scenario],
    x0: FloatArray,
    t_end: float,
    progress: Callable[[float], None] | None,
    started: float,
) -> list[SimResult]:
    """Integrate a batch (member ``b`` described by ``scenarios[b]``) and assemble results."""
    scenario = scenarios[0]
    monitor = _Monitor(loop, scenario, batch=x0.shape[0])
    counter = _Counter()
    if scenario.controller.rate is not None:
        if loop.members is None:
            substeps = check_digital(scenario, loop)
        else:
            substeps = max(check_digital(s, loop.member(b)) for b, s in enumerate(scenarios))
        _run_digital(loop, scenario, x0, t_end, monitor, counter, progress, substeps)
    elif _per_member(scenario, x0.shape[0]):
        _MemberRun(loop, scenario, x0, t_end, monitor, counter, progress).run()
    else:
        _ContinuousRun(loop, scenario, x0, t_end, monitor, counter, progress).run()
    monitor.finish(monitor.times[-1] if monitor.times else 0.0)
    wall = _time.perf_counter() - started
    return [
        _assemble(loop.member(b), scenarios[b], monitor, counter.calls, wall, member=b)
        for b in range(x0.shape[0])
    ]


def _per_member(scenario: Scenario, batch: int) -> bool:
    """Whether the continuous mode runs on per-member RODAS4 steps."""
    sim = scenario.simulation
    return sim.method == "RODAS4" or (batch > 1 and sim.batch_method == "RODAS4")


def _assemble(
    loop: ClosedLoop,
    scenario: Scenario,
    monitor: _Monitor,
    rhs_calls: int,
    wall: float,
    member: int,
) -> SimResult:
    """Derived series and metrics of one batch member, from the recorded states."""
    from plant.robust import lyapunov
    from plant.sensing import clearances, obstacle_positions

    stop = int(monitor.stop_index[member]) + 1
    t = np.asarray(monitor.times[:stop], dtype=float)
    x = np.stack([s[member] for s in monitor.states[:stop]]) if stop else np.zeros((0, 8))
    f = np.stack([s[member] for s in monitor.forces[:stop]]) if stop else np.zeros((0, 2))
    ctl = loop.control(x, f)
    reading = loop.sense(t, x)
    n_obs = len(loop.obstacles)
    per_obstacle = (
        clearances(loop.arm, x[:, 0:2], loop.obstacles, t, half_width=loop.half_width).min(axis=-2)
        if n_obs
        else np.zeros((len(t), 0))
    )
    e = x[:, 0:2] - np.asarray(loop.q_goal)
    result = SimResult(
        time=t,
        q=x[:, 0:2].copy(),
        qd=x[:, 2:4].copy(),
        current=x[:, 4:6].copy(),
        i_d=ctl.i_d,
        voltage=ctl.voltage,
        f_art=f,
        d=reading.d,
        e=e,
        lyapunov=lyapunov(x[:, 0:2], ctl.a, ctl.eta, arm=loop.arm, motors=loop.motors),
        clearance=reading.clearance,
        obstacles=obstacle_positions(loop.obstacles, t).reshape(len(t), n_obs, 2),
        obstacle_clearance=per_obstacle,
        status=monitor.status[member],
        message=monitor.message[member],
        scenario_name=scenario.name,
        metrics=_placeholder_metrics(),
    )
    metrics = compute_metrics(result, scenario, loop.obstacles, rhs_calls=rhs_calls, wall_time=wall)
    return _with_metrics(result, metrics)


def _placeholder_metrics() -> Metrics:
    return Metrics(False, (0.0, 0.0), None, math.inf, False, None, 0.0, 0.0, 0.0, 0.0, 0, "")


def _with_metrics(result: SimResult, metrics: Metrics) -> SimResult:
    from dataclasses import replace

    return replace(result, metrics=metrics)


def _time_to_goal(t: FloatArray, in_goal: BoolArray, settle: float) -> float | None:
    """Entry time of the first in-goal stretch lasting ``settle`` [s] (or None)."""
    if not in_goal.any():
        return None
    edges = np.diff(np.concatenate([[False], in_goal, [False]]).astype(int))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    long_enough = t[ends] - t[starts] >= settle - _TIME_TOL
    return float(t[starts[long_enough][0]]) if long_enough.any() else None


def compute_metrics(
    result: SimResult,
    scenario: Scenario,
    obstacles: Sequence[Obstacle],
    *,
    rhs_calls: int = 0,
    wall_time: float = 0.0,
) -> Metrics:
    """Summary numbers of a run (see :class:`Metrics`)."""
    goal = scenario.goal
    if len(result.time) == 0:
        return Metrics(
            False,
            (math.nan, math.nan),
            None,
            math.inf,
            False,
            None,
            0.0,
            0.0,
            0.0,
            wall_time,
            rhs_calls,
            result.status,
        )
    speed = np.linalg.norm(result.qd, axis=1)
    in_goal = np.all(np.abs(result.e) < goal.tolerance, axis=1) & (speed < goal.speed_tolerance)
    moving = np.array([o.velocity != (0.0, 0.0) for o in obstacles], dtype=bool)
    slowdown = None
    if moving.any():
        c = result.obstacle_clearance[:, moving]
        band = (scenario.planner.zeta, scenario.planner.reaction_distance)
        near = np.any((c >= band[0]) & (c <= band[1]), axis=1)
        if near.any():
            slowdown = float(np.median(speed[near]))
    finite_c = result.clearance[np.isfinite(result.clearance)]
    return Metrics(
        reached_goal=result.status == "goal",
        final_error_deg=(math.degrees(result.e[-1, 0]), math.degrees(result.e[-1, 1])),
        time_to_goal_s=_time_to_goal(result.time, in_goal, goal.settle_time),
        min_clearance_m=float(finite_c.min()) if finite_c.size else math.inf,
        collided=bool(np.any(result.clearance <= 0.0)),
        slowdown=slowdown,
        peak_voltage_V=float(np.abs(result.voltage).max()),
        peak_current_A=float(np.abs(result.current).max()),
        simulated_time_s=float(result.time[-1]),
        wall_time_s=wall_time,
        rhs_calls=rhs_calls,
        status=result.status,
    )
