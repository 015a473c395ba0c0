"""The sections of a scenario file (arm, motors, controller, planner, obstacles, the run, ...).

Each is a frozen, validated pydantic model (unknown keys are errors) with defaults: the paper's
numbers where the paper fixes them, ours otherwise. :class:`plant.scenario.Scenario` gathers
them; the field descriptions double as the documentation of the format (``fuzzyrled schema
--scenario``).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

PAPER_Q0_DEG = (91.6732, 5.7296)
"""Initial joint angles of the paper's case [deg] (1.6 rad and 0.1 rad)."""
PAPER_QD_DEG = (-73.5211, 11.4592)
"""Goal joint angles of the paper's case [deg] (−1.2832 rad and 0.2 rad)."""

Positive = Annotated[float, Field(gt=0.0)]
NonNegative = Annotated[float, Field(ge=0.0)]
Pair = tuple[float, float]
PositivePair = tuple[Positive, Positive]
NonNegativePair = tuple[NonNegative, NonNegative]
Point = tuple[float, float]


class _Spec(BaseModel):
    """Common configuration: frozen, unknown keys rejected, numbers finite."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class ArmSpec(_Spec):
    """The rigid arm (true plant). Defaults are ours; the paper fixes only ``l1 + l2 = 2.3`` m."""

    lengths: PositivePair = Field((1.2, 1.1), description="link lengths (l1, l2) [m]")
    masses: PositivePair = Field((0.8, 2.3), description="link masses (m1, m2) [kg]")
    model: Literal["point_masses", "uniform_rods"] = Field(
        "point_masses",
        description="point masses at the link ends, or uniform thin rods (I = m l²/12)",
    )
    payload: NonNegative = Field(
        0.0, description="point mass at the tip, unknown to the controller [kg]"
    )
    g: NonNegative = Field(9.8, description="gravitational acceleration along −y [m/s²]")
    viscous: NonNegativePair = Field((0.0, 0.0), description="viscous friction [N m s/rad]")
    coulomb: NonNegativePair = Field((0.0, 0.0), description="Coulomb friction level [N m]")
    coulomb_velocity: Positive = Field(
        1e-2, description="smoothing velocity v of F_c tanh(q̇/v) [rad/s]"
    )
    half_width: NonNegative = Field(
        0.02, description="half-width d_a of the links for clearances [m] (the paper: 20 mm)"
    )


class MotorSpec(_Spec):
    """The DC motors (true plant). Defaults are ours (PUMA 560 gears, joints 2 and 3)."""

    gear: PositivePair = Field((107.815, 53.7063), description="gear ratio N [-]")
    kt: PositivePair = Field((0.26, 0.26), description="torque constant K_T [N m/A]")
    ke: PositivePair = Field((0.26, 0.26), description="back-EMF constant K_e [V s/rad]")
    resistance: PositivePair = Field((1.6, 1.6), description="armature resistance R [ohm]")
    inductance: PositivePair = Field((4.8e-3, 4.8e-3), description="armature inductance L [H]")
    voltage_limit: Positive | None = Field(
        48.0,
        description="amplifier limit |u| [V] (ours: a 48 V supply for an AMC 12A8-class brush PWM "
        "amplifier, 20-80 V); null = none",
    )
    current_limit: Positive | None = Field(
        12.0,
        description="limit on the desired current |I_d| [A] (that amplifier's 12 A peak); "
        "null = none",
    )


class NominalSpec(_Spec):
    """What the controller believes, as factors on the true plant (1 = known exactly)."""

    mass_scale: Positive = Field(1.0, description="nominal link masses = scale × true [-]")
    payload: NonNegative = Field(0.0, description="payload the nominal model assumes [kg]")
    resistance_scale: Positive = Field(1.0, description="R̂ = scale × R [-]")
    inductance_scale: Positive = Field(1.0, description="L̂ = scale × L [-]")
    ke_scale: Positive = Field(1.0, description="K̂_e = scale × K_e [-]")
    kt_scale: Positive = Field(1.0, description="K̂_T = scale × K_T [-]")
    friction_scale: NonNegative = Field(1.0, description="nominal friction = scale × true [-]")
    masses: PositivePair | None = Field(
        None,
        description="nominal link masses [kg] (inertias follow in proportion); null = "
        "mass_scale × true. Set, the controller's belief no longer follows the true arm (what "
        "a sweep over the true masses needs)",
    )
    resistance: PositivePair | None = Field(
        None, description="nominal R̂ [ohm]; null = resistance_scale × true"
    )
    inductance: PositivePair | None = Field(
        None, description="nominal L̂ [H]; null = inductance_scale × true"
    )


ControllerKind = Literal["paper", "attraction_only", "apf", "torque_only"]
"""The controllers a scenario can run (see :mod:`plant.baselines`)."""

CONTROLLER_KINDS: tuple[str, ...] = ("paper", "attraction_only", "apf", "torque_only")
"""Valid values of ``controller.kind``, the paper's first."""


class PotentialSpec(_Spec):
    """Gains of the artificial-potential-field baseline (``controller.kind: apf``); ours.

    ``U = ½ Σ_i k_att,i (q_i − q_d,i)² + Σ_links,obstacles ½ k_rep (1/ρ − 1/ρ_0)²`` for
    ``ρ < ρ_0`` (Khatib 1986), ``ρ`` the clearance of a link's closest point; ``F_art = −∇U``
    clipped to ``±planner.f_max``. See :class:`plant.baselines.PotentialField`.
    """

    k_att: PositivePair = Field(
        (60.0, 25.0), description="attractive stiffness k_att [N m/rad] (ours)"
    )
    k_rep: Positive = Field(8.0, description="repulsive gain k_rep (Khatib's η) [N m³] (ours)")
    influence: Positive = Field(
        1.0, description="distance of influence ρ_0 of the repulsion [m] (ours)"
    )
    min_clearance: Positive = Field(
        1e-3, description="clearances below this count as this [m]: keeps U finite in contact"
    )


class ControllerSpec(_Spec):
    """Gains of the robust two-step controller (eqs. 18–27 of the paper); defaults are ours.

    ``kind`` selects the controller (:mod:`plant.baselines`): ``paper`` (the fuzzy planner and
    the robust two-step controller), ``attraction_only`` (the same with the planner's obstacle
    input forced to ``+δ``: no avoidance), ``apf`` (an analytic potential field replaces the
    fuzzy planner; gains in ``apf``), ``torque_only`` (the fuzzy planner, but the voltage
    ignores the motor dynamics: ``u_e = R̂ I_d + N K̂_e q̇``).
    """

    kind: ControllerKind = Field(
        "paper", description="paper | attraction_only | apf | torque_only (see plant.baselines)"
    )
    apf: PotentialSpec = Field(
        PotentialSpec(), description="gains of the potential-field baseline (kind: apf)"
    )
    kd: PositivePair = Field(
        (60.0, 20.0), description="K_D [N m s/rad] (ours: damping ratio >= 0.7 at the goal)"
    )
    kp: PositivePair = Field((20.0, 20.0), description="K_P [V/A]")
    rho1: NonNegativePair = Field(
        (30.0, 13.0), description="ρ_1, mechanical uncertainty bound [N m] (ours)"
    )
    rho2: NonNegative = Field(3.0, description="ρ_2, electrical uncertainty bound [V]")
    eps1: Positive = Field(2.0, description="ε_1 of the mechanical robust term")
    eps2: Positive = Field(0.5, description="ε_2 of the electrical robust term")
    coupling: bool = Field(
        False,
        description="add K_1ᵀ a to u_e (a Lyapunov cross-term; ours: the paper's eq. 23 has none)",
    )
    tracking: PositivePair | None = Field(
        None, description="Λ [1/s]: a = −q̇ + Λ(q_d − q) when set; null = a = −q̇ (the paper)"
    )
    id_filter: Positive = Field(2e-3, description="time constant τ_f of the İ_d filter [s]")
    rate: Positive | None = Field(
        None, description="null = continuous controller; a number = digital, sampled (ZOH) [Hz]"
    )


class PlannerSpec(_Spec):
    """The fuzzy planner and its sensor."""

    ruleset: str = Field(
        "rled_avoidance",
        min_length=1,
        description="a built-in ruleset name, or a path relative to the scenario file",
    )
    f_max: NonNegativePair = Field((150.0, 60.0), description="output scale F_max [N m] (ours)")
    rate: Positive | None = Field(
        None,
        description="sensor / planner rate [Hz] (zero-order hold); null = evaluated inside the "
        "right-hand side (continuous, the default: each held sample restarts the stiff solver, "
        "which costs about 10x more right-hand-side calls at 100 Hz)",
    )
    sonar_range: Positive = Field(2.8, description="sensor range δ [m] (the paper: 2.8)")
    zeta: Positive = Field(0.4, description="safety distance ζ [m] (the paper: 0.4)")
    distance: Literal["sweep", "nearest"] = Field(
        "sweep",
        description="how d is measured: 'sweep' = each obstacle's clearance along the direction "
        "the link sweeps (clearance / |cos θ|: continuous when an obstacle passes the link's "
        "line; ours), 'nearest' = the literal nearest clearance, signed by side",
    )
    reaction_distance: Positive = Field(
        1.8,
        description="clearance [m] below which the ruleset's obstacle terms act (outer edge of "
        "L and R); the slowdown metric looks at the band [zeta, reaction_distance]",
    )

    @model_validator(mode="after")
    def _zeta_inside_range(self) -> PlannerSpec:
        if self.zeta >= self.sonar_range:
            raise ValueError(
                f"zeta ({self.zeta:g} m) must be smaller than sonar_range ({self.sonar_range:g} m)"
            )
        return self


class StartSpec(_Spec):
    """Initial state."""

    q_deg: Pair = Field(PAPER_Q0_DEG, description="initial joint angles [deg] (the paper's)")
    qd: Pair = Field((0.0, 0.0), description="initial joint velocities [rad/s]")
    current: Pair | None = Field(
        None,
        description="initial armature currents [A]; null = the controller's desired current "
        "at t = 0 (the arm is held at rest before the run)",
    )

    @property
    def q(self) -> tuple[float, float]:
        """Initial joint angles [rad]."""
        return (math.radians(self.q_deg[0]), math.radians(self.q_deg[1]))


class GoalSpec(_Spec):
    """Goal configuration and when it counts as reached."""

    q_deg: Pair = Field(PAPER_QD_DEG, description="goal joint angles q_d [deg] (the paper's)")
    tolerance_deg: Positive = Field(
        1.0, description="|q_i − q_d,i| below this on both joints [deg]"
    )
    speed_tolerance: Positive = Field(0.02, description="‖q̇‖ below this [rad/s]")
    settle_time: NonNegative = Field(0.5, description="both conditions held this long [s]")

    @property
    def q(self) -> tuple[float, float]:
        """Goal joint angles [rad]."""
        return (math.radians(self.q_deg[0]), math.radians(self.q_deg[1]))

    @property
    def tolerance(self) -> float:
        """Angle tolerance [rad]."""
        return math.radians(self.tolerance_deg)


class _ObstacleBase(_Spec):
    velocity: Pair = Field((0.0, 0.0), description="constant velocity [m/s]")
    appear_at: NonNegative = Field(
        0.0, description="time it appears [s]; before it is neither sensed nor collidable"
    )
    stop_at: NonNegative | None = Field(
        None, description="time it stops moving and parks [s]; null = it never stops"
    )
    name: str = Field("", description="label for figures")

    @model_validator(mode="after")
    def _stops_after_appearing(self) -> _ObstacleBase:
        if self.stop_at is not None and self.stop_at < self.appear_at:
            raise ValueError(
                f"stop_at ({self.stop_at:g} s) must not come before appear_at "
                f"({self.appear_at:g} s)"
            )
        return self


class DiscSpec(_ObstacleBase):
    """A disc (a round obstacle)."""

    shape: Literal["disc"]
    center: Point = Field(description="centre when it appears (t = appear_at) [m]")
    radius: Positive = Field(description="radius [m]")


class SegmentSpec(_ObstacleBase):
    """A wall or bar from ``start`` to ``end``."""

    shape: Literal["segment"]
    start: Point = Field(description="first end point when it appears [m]")
    end: Point = Field(description="second end point when it appears [m]")
    thickness: NonNegative = Field(0.0, description="full thickness [m]")

    @model_validator(mode="after")
    def _distinct_ends(self) -> SegmentSpec:
        if self.start == self.end:
            raise ValueError(f"start and end must differ, got both {list(self.start)}")
        return self


class BoxSpec(_ObstacleBase):
    """A rectangle."""

    shape: Literal["box"]
    center: Point = Field(description="centre when it appears (t = appear_at) [m]")
    size: PositivePair = Field(description="width and height before rotation [m]")
    angle_deg: float = Field(0.0, description="rotation, counter-clockwise [deg]")


ObstacleSpec = Annotated[DiscSpec | SegmentSpec | BoxSpec, Field(discriminator="shape")]


class DisturbanceSpec(_Spec):
    """Sinusoidal disturbances ``τ_d = A sin(2π f t)`` on the links, ``u_d`` on the armatures."""

    torque_amplitude: NonNegativePair = Field((0.0, 0.0), description="τ_d amplitude [N m]")
    torque_frequency: NonNegativePair = Field((0.0, 0.0), description="τ_d frequency [Hz]")
    voltage_amplitude: NonNegativePair = Field((0.0, 0.0), description="u_d amplitude [V]")
    voltage_frequency: NonNegativePair = Field((0.0, 0.0), description="u_d frequency [Hz]")


class SimulationSpec(_Spec):
    """How the closed loop is integrated and when it stops."""

    duration: Positive = Field(30.0, description="simulated time [s]")
    method: Literal["RADAU5"] = Field(
        "RADAU5",
        description="the integrator of the continuous mode: RADAU5 (Radau IIA of order 5, "
        "compiled with the closed loop, plant.kernels.radau); scipy's solvers are its test "
        "oracles",
    )
    rtol: Positive = Field(1e-6, description="relative tolerance")
    atol: Positive = Field(1e-8, description="absolute tolerance")
    output_rate: Positive = Field(100.0, description="recording rate [Hz]")
    stop_on_collision: bool = Field(True, description="stop when a clearance reaches 0")
    stop_at_goal: bool = Field(True, description="stop once the goal is reached and settled")
    substeps: Annotated[int, Field(ge=1)] | None = Field(
        None, description="digital mode: plant substeps per controller sample; null = automatic"
    )
