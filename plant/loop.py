"""The closed loop of the RLED arm as pure functions of ``(t, x)``: plant, controller, planner.

State (one row per batch member, ``x`` of shape ``(B, 8)``; a scenario run is ``B = 1``)::

    x = [q1, q2, q̇1, q̇2, I1, I2, z1, z2]
        q [rad], q̇ [rad/s], armature currents I [A], z = state of the İ_d filter [A]

In the continuous mode (``controller.rate: null``, the paper's analysis) the robust controller
(:func:`plant.robust.control`) is part of the right-hand side (:meth:`ClosedLoop.rate`)::

    q̈ = M⁻¹(τ − C q̇ − G − F − τ_d),  τ = N K_T I        (plant.arm)
    İ = (u_e − u_d − R I − N K_e q̇)/L                    (plant.motor)
    ż = İ_d = (I_d − z)/τ_f                               (plant.robust)

In the digital mode (:mod:`plant.digital`) ``z`` is the controller's discrete filter state and
only the plant part ``[q, q̇, I]`` (:meth:`ClosedLoop.plant_rate`) is integrated.

Batches of different plants (:meth:`ClosedLoop.from_scenarios`): members may differ in their true
link masses and payload, motor ``R`` and ``L``, obstacles and start, with one shared controller;
the arm's dynamics stay one vectorised evaluation through the linear parametrisation of ``M``,
``C``, ``G`` in the inertial parameters (:class:`Members`). The controller is chosen by
``controller.kind`` (``paper``, or a baseline of :mod:`plant.baselines`).

The integrators and the entry points are in :mod:`plant.simulate`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from fuzzyrled._types import FloatArray
from fuzzyrled.errors import FuzzyError

if TYPE_CHECKING:
    from plant.arm import TwoLinkArm
    from plant.baselines import PotentialField
    from plant.motor import Motors
    from plant.planner import FuzzyPlanner
    from plant.robust import ControlOutput, NominalModel, RobustController, RobustGains
    from plant.scenario import Scenario
    from plant.sensing import Obstacle, SensorReading, Sonar

__all__ = [
    "STATE_NAMES",
    "ClosedLoop",
    "Disturbance",
    "Members",
    "SimulationConfigError",
    "initial_state",
    "initial_states",
]

STATE_NAMES = ("q[0]", "q[1]", "qd[0]", "qd[1]", "I[0]", "I[1]", "z[0]", "z[1]")
"""Names of the 8 state components, in order."""
_STATE_UNITS = ("rad", "rad", "rad/s", "rad/s", "A", "A", "A", "A")
_STATE_LIMITS = np.array([1e3, 1e3, 1e3, 1e3, 1e5, 1e5, 1e5, 1e5])
"""Beyond these magnitudes a state is "absurd" and the run has diverged (its readers look it up
here at call time: one name to patch)."""
_TIME_TOL = 1e-9
"""Tolerance [s] when matching sample times."""


class SimulationConfigError(FuzzyError, ValueError):
    """A simulation configuration that cannot work (e.g. an unstable sampled current loop)."""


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
"""Scenario fields in which batch members may differ (see :meth:`ClosedLoop.from_scenarios`)."""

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
    ``L``, their obstacles and their start (see :func:`plant.simulate.simulate_members`). The
    true dynamics stay one vectorised evaluation for the whole batch: ``M``, ``C`` and ``G`` of
    the arm are linear in its inertial parameters for a fixed geometry (the linear
    parametrisation of robot dynamics, Spong, Hutchinson & Vidyasagar §7.6; Slotine & Li 1987),
    here ``θ = (m1 with I1, m2 with I2, m_p)``; so with basis arms ``A_k`` that each step one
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
    """Initial states ``(B, 8)`` of ``loop`` started as each of ``scenarios`` says.

    As :func:`initial_state`, for several starts of one closed loop at once.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> pair = [Scenario(name="a"), Scenario(name="b", start={"q_deg": [0.0, 0.0]})]
    >>> initial_states(ClosedLoop.from_scenario(pair[0]), pair)[:, 0].round(4).tolist()
    [1.6, 0.0]
    """
    from plant import params
    from plant.kernels.control import desired_current
    from plant.runner import RowRun, needs_python_planner

    row = params.row(loop)
    x = np.zeros((len(scenarios), 8))
    for b, s in enumerate(scenarios):
        x[b, 0:2], x[b, 2:4] = s.start.q, s.start.qd
        if needs_python_planner(loop):
            f1, f2 = RowRun.force_of(loop, row, 0.0, x[b])
        else:
            from plant.kernels.planner import forces

            f1, f2 = forces(row, x[b, 0], x[b, 1], 0.0)[:2]
        x[b, 6:8] = desired_current(row.controller, x[b, 0], x[b, 1], x[b, 2], x[b, 3], f1, f2)[:2]
        x[b, 4:6] = x[b, 6:8] if s.start.current is None else s.start.current
    return x
