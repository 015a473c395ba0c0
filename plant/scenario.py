"""Scenario files: the arm, its motors, the controller, the planner, obstacles and the run.

A scenario is a frozen, validated pydantic model (unknown keys are errors) that a user writes in
YAML. Units are SI, except that angles are written in degrees where the paper gives degrees
(``start.q_deg``, ``goal.q_deg``, ``goal.tolerance_deg``, a box's ``angle_deg``); every section
has defaults (the paper's numbers where the paper fixes them, ours otherwise), so the smallest
scenario is ``name: mine``. A minimal example::

    name: paper_case1
    planner: {ruleset: rled_avoidance, f_max: [150, 60]}
    start: {q_deg: [91.6732, 5.7296]}
    goal: {q_deg: [-73.5211, 11.4592], tolerance_deg: 1.0}
    obstacles:
      - {shape: disc, center: [1.9, 1.4], radius: 0.15, velocity: [0, -0.3]}

:func:`load_scenario` reads a file (or a built-in scenario by name) through
:mod:`fuzzyrled.io.yamlreader`, so every mistake is reported as
``file:line:column: field.path: message``. The ``build_*`` methods turn the description into the
plant objects (:class:`~plant.arm.TwoLinkArm`, :class:`~plant.motor.Motors`, ...).
"""

from __future__ import annotations

import math
import os
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, model_validator

from fuzzyrled.errors import FuzzyError, Issue, RulesetError, suggest

if TYPE_CHECKING:
    from plant.arm import TwoLinkArm
    from plant.motor import Motors
    from plant.planner import FuzzyPlanner
    from plant.robust import NominalModel, RobustGains
    from plant.sensing import Obstacle

__all__ = [
    "CONTROLLER_KINDS",
    "ArmSpec",
    "BoxSpec",
    "ControllerKind",
    "ControllerSpec",
    "DiscSpec",
    "DisturbanceSpec",
    "GoalSpec",
    "MotorSpec",
    "NominalSpec",
    "ObstacleSpec",
    "PlannerSpec",
    "PotentialSpec",
    "Scenario",
    "SegmentSpec",
    "SimulationSpec",
    "StartSpec",
    "builtin_scenarios",
    "load_scenario",
    "scenario_path",
]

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
    voltage_limit: Positive | None = Field(None, description="amplifier limit |u| [V]; null = none")
    current_limit: Positive | None = Field(
        None, description="limit on the desired current |I_d| [A]; null = none"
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
    kd: PositivePair = Field((20.0, 10.0), description="K_D [N m s/rad]")
    kp: PositivePair = Field((20.0, 20.0), description="K_P [V/A]")
    rho1: NonNegativePair = Field(
        (10.0, 10.0), description="ρ_1, mechanical uncertainty bound [N m]"
    )
    rho2: NonNegative = Field(3.0, description="ρ_2, electrical uncertainty bound [V]")
    eps1: Positive = Field(0.5, description="ε_1 of the mechanical robust term")
    eps2: Positive = Field(0.5, description="ε_2 of the electrical robust term")
    coupling: bool = Field(True, description="add K_1ᵀ a to u_e (Lyapunov cross-term)")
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
    name: str = Field("", description="label for figures")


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
    method: Literal[
        "BDF", "LSODA", "Radau", "RK45", "RK23", "DOP853", "RODAS4", "RADAU5"
    ] = Field(
        "RADAU5",
        description="ODE method of the continuous mode: a scipy solver (BDF: fewest "
        "right-hand-side calls of scipy's on the paper's case, LSODA 1.6x, Radau 2.4x), or "
        "ours (plant.integrate): RODAS4 (per-member steps) or RADAU5 (Radau IIA with the "
        "stages stacked in one call: the fewest calls)",
    )
    batch_method: Literal["RODAS4", "method"] = Field(
        "RODAS4",
        description="continuous mode, batches of 2 or more: RODAS4 on per-member steps (each "
        "member's result is the one it has alone), or `method` with one step for all",
    )
    rtol: Positive = Field(1e-6, description="relative tolerance")
    atol: Positive = Field(1e-8, description="absolute tolerance")
    output_rate: Positive = Field(100.0, description="recording rate [Hz]")
    stop_on_collision: bool = Field(True, description="stop when a clearance reaches 0")
    stop_at_goal: bool = Field(True, description="stop once the goal is reached and settled")
    substeps: Annotated[int, Field(ge=1)] | None = Field(
        None, description="digital mode: plant substeps per controller sample; null = automatic"
    )
    digital_integrator: Literal["etdrk4", "reference"] = Field(
        "etdrk4",
        description="digital mode: exponential RK4 substeps, or `method` with rtol/atol per sample",
    )


class Scenario(_Spec):
    """A complete closed-loop experiment.

    Attributes
    ----------
    name : str
        Identifier (used in output file names).
    description : str
        Free text.
    arm, motors, nominal, controller, planner, start, goal, disturbances, simulation
        The sections described by :class:`ArmSpec`, :class:`MotorSpec`, ...
    obstacles : tuple of DiscSpec, SegmentSpec or BoxSpec
        Discriminated by ``shape``.

    Examples
    --------
    >>> disc = {"shape": "disc", "center": [1.9, 1.4], "radius": 0.15}
    >>> s = Scenario(name="demo", obstacles=[disc])
    >>> s.build_obstacles()[0].radius
    0.15
    >>> round(s.goal.q[0], 4)
    -1.2832
    """

    name: str = Field(min_length=1, description="identifier")
    description: str = Field("", description="free text")
    arm: ArmSpec = ArmSpec()
    motors: MotorSpec = MotorSpec()
    nominal: NominalSpec = NominalSpec()
    controller: ControllerSpec = ControllerSpec()
    planner: PlannerSpec = PlannerSpec()
    start: StartSpec = StartSpec()
    goal: GoalSpec = GoalSpec()
    obstacles: tuple[ObstacleSpec, ...] = ()
    disturbances: DisturbanceSpec = DisturbanceSpec()
    simulation: SimulationSpec = SimulationSpec()

    _source: Path | None = PrivateAttr(default=None)

    @property
    def source(self) -> Path | None:
        """File the scenario was loaded from (None when built in Python)."""
        return self._source

    # ------------------------------------------------------------------ plant objects

    def build_arm(self) -> TwoLinkArm:
        """The true arm.

        Examples
        --------
        >>> Scenario(name="x").build_arm().lengths
        (1.2, 1.1)
        """
        return _arm_from(self.arm)

    def build_motors(self) -> Motors:
        """The true motors.

        Examples
        --------
        >>> Scenario(name="x").build_motors().resistance
        (1.6, 1.6)
        """
        from plant.motor import Motors

        m = self.motors
        return Motors(
            gear=m.gear,
            kt=m.kt,
            ke=m.ke,
            resistance=m.resistance,
            inductance=m.inductance,
            voltage_limit=m.voltage_limit,
            current_limit=m.current_limit,
        )

    def build_nominal(self) -> NominalModel:
        """The controller's model: scaled (or given) masses, assumed payload, motor constants.

        ``nominal.masses``, ``nominal.resistance`` and ``nominal.inductance``, when set, replace
        the scaled true values (their scales are then ignored).

        Examples
        --------
        >>> s = Scenario(name="x", nominal={"mass_scale": 0.5})
        >>> s.build_nominal().arm.masses
        (0.4, 1.15)
        >>> Scenario(name="x", nominal={"masses": [1.0, 2.0]}).build_nominal().arm.masses
        (1.0, 2.0)
        """
        from dataclasses import replace

        from plant.robust import NominalModel

        n = self.nominal
        arm = self.build_arm() if n.masses is None else _arm_from(
            self.arm.model_copy(update={"masses": n.masses})
        )
        motors = self.build_motors()
        if n.resistance is not None:
            motors = replace(motors, resistance=n.resistance)
        if n.inductance is not None:
            motors = replace(motors, inductance=n.inductance)
        return NominalModel.from_plant(
            arm,
            motors,
            mass_factor=n.mass_scale if n.masses is None else 1.0,
            payload=n.payload,
            friction_factor=n.friction_scale,
            resistance=n.resistance_scale if n.resistance is None else 1.0,
            inductance=n.inductance_scale if n.inductance is None else 1.0,
            ke=n.ke_scale,
            kt=n.kt_scale,
        )

    def build_gains(self) -> RobustGains:
        """The robust controller's gains.

        Examples
        --------
        >>> Scenario(name="x").build_gains().kp
        (20.0, 20.0)
        """
        from plant.robust import RobustGains

        c = self.controller
        return RobustGains(
            kd=c.kd,
            kp=c.kp,
            rho1=c.rho1,
            rho2=c.rho2,
            eps1=c.eps1,
            eps2=c.eps2,
            tracking=c.tracking,
            coupling=c.coupling,
            id_filter=c.id_filter,
        )

    def build_obstacles(self) -> tuple[Obstacle, ...]:
        """The obstacles as :mod:`plant.sensing` objects, in file order.

        Examples
        --------
        >>> Scenario(name="x").build_obstacles()
        ()
        """
        from plant.sensing import Box, Disc, Segment

        out: list[Obstacle] = []
        for spec in self.obstacles:
            if isinstance(spec, DiscSpec):
                out.append(
                    Disc(
                        center=spec.center,
                        radius=spec.radius,
                        velocity=spec.velocity,
                        appear_at=spec.appear_at,
                        name=spec.name,
                    )
                )
            elif isinstance(spec, SegmentSpec):
                out.append(
                    Segment(
                        start=spec.start,
                        end=spec.end,
                        thickness=spec.thickness,
                        velocity=spec.velocity,
                        appear_at=spec.appear_at,
                        name=spec.name,
                    )
                )
            else:
                out.append(
                    Box(
                        center=spec.center,
                        size=spec.size,
                        angle=math.radians(spec.angle_deg),
                        velocity=spec.velocity,
                        appear_at=spec.appear_at,
                        name=spec.name,
                    )
                )
        return tuple(out)

    def ruleset_path(self) -> Path:
        """The planner's ruleset file: a built-in name, or a path relative to the scenario file.

        Raises
        ------
        fuzzyrled.errors.RulesetError
            When neither a built-in ruleset nor an existing file has that name.

        Examples
        --------
        >>> Scenario(name="x").ruleset_path().name
        'rled_avoidance.yaml'
        """
        return resolve_ruleset(self.planner.ruleset, self._source)

    def build_planner(self) -> FuzzyPlanner:
        """Load and compile the ruleset into a :class:`~plant.planner.FuzzyPlanner`.

        Examples
        --------
        >>> Scenario(name="x").build_planner().f_max
        (150.0, 60.0)
        """
        from plant.planner import FuzzyPlanner

        return FuzzyPlanner.from_ruleset(self.ruleset_path(), f_max=self.planner.f_max)


def _arm_from(a: ArmSpec) -> TwoLinkArm:
    """The :class:`~plant.arm.TwoLinkArm` an :class:`ArmSpec` describes."""
    from plant.arm import TwoLinkArm

    if a.model == "uniform_rods":
        return TwoLinkArm.uniform_rods(
            lengths=a.lengths,
            masses=a.masses,
            payload=a.payload,
            g=a.g,
            viscous=a.viscous,
            coulomb=a.coulomb,
            coulomb_velocity=a.coulomb_velocity,
        )
    return TwoLinkArm(
        lengths=a.lengths,
        masses=a.masses,
        payload=a.payload,
        g=a.g,
        viscous=a.viscous,
        coulomb=a.coulomb,
        coulomb_velocity=a.coulomb_velocity,
    )


def resolve_ruleset(ruleset: str, scenario_file: Path | None) -> Path:
    """Find a planner ruleset: an existing file (relative to the scenario's folder) or a built-in.

    Parameters
    ----------
    ruleset : str
        Value of ``planner.ruleset``.
    scenario_file : Path or None
        The scenario file; relative paths are taken from its folder (from the working directory
        when None).

    Returns
    -------
    Path

    Raises
    ------
    fuzzyrled.errors.RulesetError
        With the field path ``planner.ruleset``.

    Examples
    --------
    >>> resolve_ruleset("rled_avoidance", None).name
    'rled_avoidance.yaml'
    """
    import rulesets

    base = scenario_file.parent if scenario_file is not None else Path.cwd()
    candidate = Path(ruleset).expanduser()
    if not candidate.is_absolute():
        candidate = base / candidate
    if candidate.is_file():
        return candidate
    builtin = rulesets.names()
    stem = ruleset[: -len(".yaml")] if ruleset.endswith(".yaml") else ruleset
    if stem in builtin:
        return rulesets.path(stem)
    raise RulesetError(
        [
            Issue(
                f"no ruleset file {str(candidate)!r} and no built-in ruleset '{ruleset}' "
                f"(built-in: {', '.join(builtin)}{suggest(stem, builtin)})",
                ("planner", "ruleset"),
                value=ruleset,
            )
        ]
    )


# ---------------------------------------------------------------------- files and built-ins


def builtin_scenarios() -> list[str]:
    """Names of the built-in scenarios, the paper's case first.

    Examples
    --------
    >>> builtin_scenarios()[0]
    'paper_case1'
    """
    root = resources.files("plant").joinpath("scenarios")
    names = sorted(p.name[: -len(".yaml")] for p in root.iterdir() if p.name.endswith(".yaml"))
    return sorted(names, key=lambda n: (not n.startswith("paper_"), n))


def scenario_path(name: str) -> Path:
    """File of the built-in scenario ``name`` (with or without ``.yaml``).

    The package data is found through :mod:`importlib.resources`, so this works from an
    installed wheel as well as from a checkout.

    Raises
    ------
    fuzzyrled.errors.FuzzyError
        For an unknown name, listing the valid ones and the nearest.

    Examples
    --------
    >>> scenario_path("paper_case1").name
    'paper_case1.yaml'
    """
    stem = name[: -len(".yaml")] if name.endswith(".yaml") else name
    available = builtin_scenarios()
    if stem not in available:
        raise FuzzyError(
            f"unknown built-in scenario '{name}' (expected one of {', '.join(available)}"
            f"{suggest(stem, available)})"
        )
    return Path(str(resources.files("plant").joinpath("scenarios").joinpath(f"{stem}.yaml")))


def load_scenario(source: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file, or a built-in scenario by name.

    Parameters
    ----------
    source : str or path-like
        An existing file, or the name of a built-in scenario (see :func:`builtin_scenarios`).

    Returns
    -------
    Scenario
        With :attr:`Scenario.source` set; the ruleset is checked to exist.

    Raises
    ------
    fuzzyrled.errors.RulesetError
        Every problem in the file, each as ``file:line:column: field.path: message``.
    fuzzyrled.errors.FuzzyError
        Neither a file nor a built-in scenario of that name.

    Examples
    --------
    >>> load_scenario("paper_case1").planner.ruleset
    'rled_avoidance'
    """
    from fuzzyrled.io.issues import locate_issues, validate
    from fuzzyrled.io.yamlreader import read_yaml_file

    path = Path(source)
    if not path.is_file():
        text = str(source)
        names = builtin_scenarios()
        stem = path.stem if path.suffix in (".yaml", ".yml") else path.name
        if path.parent != Path(".") or (path.suffix and stem not in names):
            raise FuzzyError(
                f"no scenario file '{text}' (built-in scenarios: {', '.join(names)}"
                f"{suggest(stem, names)})"
            )
        path = scenario_path(stem)
    doc = read_yaml_file(path)
    if doc.data is None:
        raise RulesetError(
            [Issue("empty scenario file (expected a mapping with at least 'name')")]
        ).located(doc.filename, 1, 1)
    scenario = validate(Scenario, doc)
    scenario._source = path.resolve()
    try:
        scenario.ruleset_path()
    except RulesetError as exc:
        raise RulesetError(locate_issues(exc.issues, doc)) from None
    return scenario
