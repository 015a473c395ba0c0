"""The kernels' named records: a run's parameters as numba-ready tuples of floats and arrays.

The user-facing parameter objects (:class:`plant.arm.TwoLinkArm`, :class:`plant.motor.Motors`,
:class:`plant.robust.RobustGains`, :class:`plant.robust.NominalModel`, the obstacles, the
planner) are validated frozen dataclasses; :func:`row` packs one run's worth of them into a
:class:`Row`, the one argument every kernel of :mod:`plant.kernels` reads its constants from.
Every field has a name; nothing is an index constant.

Examples
--------
>>> from plant.scenario import Scenario
>>> from plant.loop import ClosedLoop
>>> r = row(ClosedLoop.from_scenario(Scenario(name="demo")))
>>> r.dynamics.arm.g1 > 0.0, r.sensor.range, r.obstacles.dtype == OBSTACLE
(True, 2.8, True)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from fuzzyrled.types import FloatArray
from plant.obstacles import Box, Disc, Segment

if TYPE_CHECKING:
    from fuzzyrled.table import Table
    from plant.arm import TwoLinkArm
    from plant.baselines import PotentialField
    from plant.loop import ClosedLoop, Disturbance
    from plant.motor import Motors
    from plant.obstacles import Obstacle
    from plant.planner import FuzzyPlanner
    from plant.robust import NominalModel, RobustGains
    from plant.scenario import Scenario

__all__ = [
    "OBSTACLE",
    "ApfRecord",
    "ArmRecord",
    "ControllerRecord",
    "DisturbanceRecord",
    "Dynamics",
    "GoalRecord",
    "JointTable",
    "MotorRecord",
    "RadauWork",
    "Row",
    "Samples",
    "SensorRecord",
    "obstacle_array",
    "row",
]

Pair = tuple[float, float]

_KINDS = {"paper": 0, "attraction_only": 1, "apf": 2, "torque_only": 3}
"""``controller.kind`` as :mod:`plant.kernels.control` codes it."""

OBSTACLE = np.dtype([
    ("kind", np.int64), ("ref_x", "f8"), ("ref_y", "f8"), ("vel_x", "f8"), ("vel_y", "f8"),
    ("appear_at", "f8"), ("inflation", "f8"), ("extent_x", "f8"), ("extent_y", "f8"),
    ("cos", "f8"), ("sin", "f8"), ("stop_at", "f8"),
])  # fmt: skip
"""One obstacle for the kernels (:mod:`plant.kernels.geometry`): kind (0 disc, 1 segment, 2 box),
reference point at ``appear_at`` (disc or box centre, segment start) [m], velocity [m/s],
``appear_at`` [s], inflation (disc radius, half a segment's thickness, 0 for a box) [m], extent
(segment end − start, a box's half sides) [m], cos and sin of a box's angle, the time it parks
(``inf``: never) [s]."""


class ArmRecord(NamedTuple):
    """An arm's lumped constants (see :mod:`plant.kernels.arm`)."""

    alpha: float  # [kg m²]
    beta: float  # [kg m²]
    delta: float  # [kg m²]
    g1: float  # [N m]
    g2: float  # [N m]
    viscous: Pair  # [N m s/rad]
    coulomb: Pair  # [N m]
    coulomb_velocity: float  # [rad/s]


class MotorRecord(NamedTuple):
    """Both motors, gear folded in: ``torque = N K_T``, ``emf = N K_e``; limits ``inf`` for none."""

    torque: Pair  # [N m/A]
    emf: Pair  # [V s/rad]
    resistance: Pair  # [Ω]
    inductance: Pair  # [H]
    voltage_limit: float  # [V]
    current_limit: float  # [A]


class ControllerRecord(NamedTuple):
    """The controller: kind, gains, the nominal model it believes in, the goal."""

    kind: int  # 0 paper, 1 attraction_only, 2 apf, 3 torque_only
    kd: Pair  # [N m s/rad]
    kp: Pair  # [V/A]
    rho1: Pair  # [N m]
    rho2: float  # [V]
    eps1: float  # [N m]
    eps2: float  # [V]
    tracking_on: bool
    tracking: Pair  # Λ [1/s] (0 when off)
    coupling: bool
    id_filter: float  # [s]
    goal: Pair  # q_d [rad]
    nominal_arm: ArmRecord
    nominal_motor: MotorRecord


class DisturbanceRecord(NamedTuple):
    """``τ_d = A_τ sin(2π f_τ t)``, ``u_d = A_u sin(2π f_u t)`` per joint."""

    torque_amplitude: Pair  # [N m]
    torque_frequency: Pair  # [Hz]
    voltage_amplitude: Pair  # [V]
    voltage_frequency: Pair  # [Hz]


class SensorRecord(NamedTuple):
    """The sonar: link lengths, links' half-width ``d_a``, range ``δ``, kind of distance."""

    l1: float  # [m]
    l2: float  # [m]
    half_width: float  # [m]
    range: float  # [m]
    sweep: bool  # distance along the links' motion (else the clearance)


class JointTable(NamedTuple):
    """One joint's fuzzy planner: its ruleset's table (``d`` the row input) and ``F_max``."""

    table: Table  # fuzzyrled.table.Table of the planner's output
    f_max: float  # [N m]


class ApfRecord(NamedTuple):
    """The potential-field baseline (:class:`plant.baselines.PotentialField`)."""

    k_att: Pair  # [N m/rad]
    k_rep: float  # [N m³]
    influence: float  # [m]
    f_max: Pair  # [N m]
    min_clearance: float  # [m]
    step: float  # [rad]


class Dynamics(NamedTuple):
    """The closed loop's equations of one row: true arm and motors, controller, disturbances.

    Records of numbers only. The kernels called at every solver step or controller sample take
    this, not the :class:`Row`: numba counts a reference to each array of an argument at every
    call (and passes every field), which the planner's tables and the obstacles would add.
    """

    arm: ArmRecord
    motor: MotorRecord
    controller: ControllerRecord
    disturbance: DisturbanceRecord


class Row(NamedTuple):
    """Everything one closed-loop run reads: the argument of the kernels."""

    dynamics: Dynamics
    sensor: SensorRecord
    obstacles: np.ndarray  # (n,) of OBSTACLE
    planner: tuple[JointTable, JointTable]
    apf: ApfRecord


class GoalRecord(NamedTuple):
    """The goal and when a run stops (the scenario's ``goal`` and ``simulation`` sections)."""

    q: Pair  # q_d [rad]
    tolerance: float  # [rad]
    speed_tolerance: float  # [rad/s]
    settle_time: float  # [s]
    stop_at_goal: bool
    stop_on_collision: bool


class Samples(NamedTuple):
    """A run's recorded outputs, filled by the kernels: one row per output time."""

    state: FloatArray  # (M, 8)
    force: FloatArray  # (M, 2) F_art in effect [N m]
    d: FloatArray  # (M, 2) the planner's signed distances [m]
    clearance: FloatArray  # (M,) the least clearance [m]

    @classmethod
    def empty(cls, m: int) -> Samples:
        """Room for ``m`` outputs."""
        return cls(np.empty((m, 8)), np.empty((m, 2)), np.empty((m, 2)), np.empty(m))


def goal_record(scenario: Scenario) -> GoalRecord:
    """The kernels' record of a scenario's goal and stop settings."""
    g, sim = scenario.goal, scenario.simulation
    return GoalRecord(
        q=_pair(g.q), tolerance=float(g.tolerance), speed_tolerance=float(g.speed_tolerance),
        settle_time=float(g.settle_time), stop_at_goal=bool(sim.stop_at_goal),
        stop_on_collision=bool(sim.stop_on_collision),
    )  # fmt: skip


class RadauWork(NamedTuple):
    """RADAU5's arrays for an ``n``-dimensional state (see :mod:`plant.kernels.radau`)."""

    f: FloatArray  # (n,) the derivative at y
    jac: FloatArray  # (n, n)
    # two slots of LU decompositions, for the last two step sizes (a sampled planner's
    # intervals repeat theirs: see plant.kernels.radau._matrices)
    real_lu: FloatArray  # (2, n, n) LU of μ_r/h − J
    real_pivots: np.ndarray  # (2, n) int64
    complex_lu: np.ndarray  # (2, n, n) complex LU of μ_c/h − J
    complex_pivots: np.ndarray  # (2, n) int64
    q: FloatArray  # (3, n) the last step's collocation coefficients
    y_old: FloatArray  # (n,) the last step's start
    scratch: FloatArray  # (27, n) the step's and the Newton iteration's temporaries
    complex_scratch: np.ndarray  # (2, n) complex
    times: FloatArray  # (4,) stage times

    @classmethod
    def zeros(cls, n: int) -> RadauWork:
        """Fresh arrays for a state of ``n`` entries."""
        return cls(
            np.zeros(n), np.zeros((n, n)), np.zeros((2, n, n)), np.zeros((2, n), dtype=np.int64),
            np.zeros((2, n, n), dtype=complex), np.zeros((2, n), dtype=np.int64), np.zeros((3, n)),
            np.zeros(n), np.zeros((27, n)), np.zeros((2, n), dtype=complex), np.zeros(4),
        )  # fmt: skip


def _pair(x: object) -> Pair:
    values = np.broadcast_to(np.asarray(x, dtype=float), (2,))
    return (float(values[0]), float(values[1]))


def _limit(value: float | None) -> float:
    return math.inf if value is None else float(value)


def arm_record(arm: TwoLinkArm) -> ArmRecord:
    """The kernels' record of ``arm``."""
    k = arm.coefficients
    return ArmRecord(
        alpha=k.alpha, beta=k.beta, delta=k.delta, g1=k.g1, g2=k.g2,
        viscous=_pair(arm.viscous), coulomb=_pair(arm.coulomb),
        coulomb_velocity=float(arm.coulomb_velocity),
    )  # fmt: skip


def motor_record(motors: Motors) -> MotorRecord:
    """The kernels' record of ``motors``."""
    return MotorRecord(
        torque=_pair(motors.torque_constant), emf=_pair(motors.emf_constant),
        resistance=_pair(motors.resistance), inductance=_pair(motors.inductance),
        voltage_limit=_limit(motors.voltage_limit), current_limit=_limit(motors.current_limit),
    )  # fmt: skip


def controller_record(
    kind: str, gains: RobustGains, nominal: NominalModel, goal: Sequence[float]
) -> ControllerRecord:
    """The kernels' record of the controller."""
    return ControllerRecord(
        kind=_KINDS[kind], kd=_pair(gains.kd), kp=_pair(gains.kp), rho1=_pair(gains.rho1),
        rho2=float(gains.rho2), eps1=float(gains.eps1), eps2=float(gains.eps2),
        tracking_on=gains.tracking is not None,
        tracking=(0.0, 0.0) if gains.tracking is None else _pair(gains.tracking),
        coupling=bool(gains.coupling), id_filter=float(gains.id_filter), goal=_pair(goal),
        nominal_arm=arm_record(nominal.arm), nominal_motor=motor_record(nominal.motors),
    )  # fmt: skip


def disturbance_record(dist: Disturbance) -> DisturbanceRecord:
    """The kernels' record of the disturbances."""
    return DisturbanceRecord(
        _pair(dist.torque_amplitude), _pair(dist.torque_frequency),
        _pair(dist.voltage_amplitude), _pair(dist.voltage_frequency),
    )  # fmt: skip


def obstacle_array(obstacles: Sequence[Obstacle]) -> np.ndarray:
    """The obstacles as an array of :data:`OBSTACLE` records, in order.

    Examples
    --------
    >>> a = obstacle_array([Disc(center=(1.0, 2.0), radius=0.1)])
    >>> int(a[0]["kind"]), float(a[0]["inflation"])
    (0, 0.1)
    """
    out = np.zeros(len(obstacles), dtype=OBSTACLE)
    for i, o in enumerate(obstacles):
        if not isinstance(o, (Disc, Segment, Box)):
            from fuzzyrled.errors import InputError

            raise InputError(f"obstacles[{i}]: expected Disc, Segment or Box, got {o!r}")
        rec = out[i]
        rec["vel_x"], rec["vel_y"] = o.velocity
        rec["appear_at"] = o.appear_at
        rec["stop_at"] = o.stop_at
        rec["cos"] = 1.0
        if isinstance(o, Disc):
            rec["kind"], rec["inflation"] = 0, o.radius
            rec["ref_x"], rec["ref_y"] = o.center
        elif isinstance(o, Segment):
            rec["kind"], rec["inflation"] = 1, 0.5 * o.thickness
            rec["ref_x"], rec["ref_y"] = o.start
            rec["extent_x"], rec["extent_y"] = o.end[0] - o.start[0], o.end[1] - o.start[1]
        else:
            rec["kind"] = 2
            rec["ref_x"], rec["ref_y"] = o.center
            rec["extent_x"], rec["extent_y"] = 0.5 * o.size[0], 0.5 * o.size[1]
            rec["cos"], rec["sin"] = math.cos(o.angle), math.sin(o.angle)
    # + 0.0 turns a -0.0 coordinate into +0.0, so a static point is exactly ``ref + 0 v``
    out["ref_x"] += 0.0
    out["ref_y"] += 0.0
    return out


def joint_tables(planner: FuzzyPlanner) -> tuple[JointTable, JointTable] | None:
    """Each joint's table and ``F_max``, or None when a joint's controller has no table."""
    tables = [planner.table(joint) for joint in (0, 1)]
    if tables[0] is None or tables[1] is None:
        return None
    return (
        JointTable(tables[0], float(planner.f_max[0])),
        JointTable(tables[1], float(planner.f_max[1])),
    )


def _empty_table() -> JointTable:
    """A table for rows whose planner is evaluated outside the kernels: it gives NaN."""
    from fuzzyrled.table import Table

    zero = np.zeros(1)
    corners = np.zeros((1, 1, 2, 2))
    empty = Table(
        np.zeros(0), zero, zero, np.zeros(0), zero, zero, corners, corners, True,
        -math.inf, math.inf, -math.inf, math.inf, math.nan, False, False, -math.inf, math.inf,
    )  # fmt: skip
    return JointTable(empty, 0.0)


def apf_record(field: PotentialField | None) -> ApfRecord:
    """The kernels' record of the potential field (zeros when the controller is not ``apf``)."""
    if field is None:
        return ApfRecord((0.0, 0.0), 0.0, 1.0, (0.0, 0.0), 1.0, 1.0)
    return ApfRecord(
        k_att=_pair(field.k_att), k_rep=float(field.k_rep), influence=float(field.influence),
        f_max=_pair(field.f_max), min_clearance=float(field.min_clearance),
        step=float(field.step),
    )  # fmt: skip


def row(loop: ClosedLoop) -> Row:
    """The record of one run's closed loop (``loop`` of one member).

    A planner without factorised tables gets NaN tables: its forces are evaluated outside the
    kernels and held (see :func:`plant.run.needs_sampled_planner`).
    """
    tables = joint_tables(loop.planner)
    return Row(
        dynamics=Dynamics(
            arm=arm_record(loop.arm),
            motor=motor_record(loop.motors),
            controller=controller_record(loop.kind, loop.gains, loop.nominal, loop.q_goal),
            disturbance=disturbance_record(loop.disturbance),
        ),
        sensor=SensorRecord(
            l1=float(loop.arm.lengths[0]), l2=float(loop.arm.lengths[1]),
            half_width=float(loop.half_width), range=float(loop.sonar_range),
            sweep=bool(loop.sweep),
        ),  # fmt: skip
        obstacles=obstacle_array(loop.obstacles),
        planner=tables if tables is not None else (_empty_table(), _empty_table()),
        apf=apf_record(loop.potential),
    )
