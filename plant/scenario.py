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
plant objects (:class:`~plant.arm.TwoLinkArm`, :class:`~plant.motor.Motors`, ...); the
sections themselves are :mod:`plant.sections`.
"""

from __future__ import annotations

import math
import os
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import Field, PrivateAttr

from fuzzyrled.errors import FuzzyError, Issue, RulesetError, suggest
from plant.sections import (
    ArmSpec,
    ControllerSpec,
    DiscSpec,
    DisturbanceSpec,
    GoalSpec,
    MotorSpec,
    NominalSpec,
    ObstacleSpec,
    PlannerSpec,
    SegmentSpec,
    SimulationSpec,
    StartSpec,
    _Spec,
)

if TYPE_CHECKING:
    from fuzzyrled.model import Ruleset
    from plant.arm import TwoLinkArm
    from plant.motor import Motors
    from plant.obstacles import Obstacle
    from plant.planner import FuzzyPlanner
    from plant.robust import NominalModel, RobustGains

__all__ = ["Scenario", "builtin_scenarios", "load_scenario", "scenario_path"]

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

    def with_source(self, source: Path | None) -> Scenario:
        """A copy that resolves relative paths (its ruleset) against ``source``'s folder.

        Examples
        --------
        >>> Scenario(name="x").with_source(Path("/tmp/x.yaml")).source
        PosixPath('/tmp/x.yaml')
        """
        out = self.model_copy()
        out._source = source
        return out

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
        from plant.obstacles import Box, Disc, Segment

        out: list[Obstacle] = []
        for spec in self.obstacles:
            if isinstance(spec, DiscSpec):
                out.append(
                    Disc(
                        center=spec.center,
                        radius=spec.radius,
                        velocity=spec.velocity,
                        appear_at=spec.appear_at,
                        stop_at=math.inf if spec.stop_at is None else spec.stop_at,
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
                        stop_at=math.inf if spec.stop_at is None else spec.stop_at,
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
                        stop_at=math.inf if spec.stop_at is None else spec.stop_at,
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
        import fuzzyrled
        from plant.planner import FuzzyPlanner

        ruleset = fuzzyrled.load(self.ruleset_path())  # read once: checked, then compiled
        self.check_planner(ruleset)
        return FuzzyPlanner.from_ruleset(ruleset, f_max=self.planner.f_max)

    def check_planner(self, ruleset: Ruleset | str | os.PathLike[str]) -> None:
        """Refuse a ``sonar_range`` or ``zeta`` that contradicts the ruleset's own.

        ``ruleset``: the ruleset, or its file (read here).

        Raises
        ------
        plant.loop.SimulationConfigError
            Naming the setting, its value and the ruleset's
            (:func:`plant.bounds.planner_contradictions`).
        """
        import fuzzyrled
        from fuzzyrled.model import Ruleset
        from plant.bounds import planner_contradictions
        from plant.loop import SimulationConfigError

        model = ruleset if isinstance(ruleset, Ruleset) else fuzzyrled.load(ruleset)
        problems = planner_contradictions(self, model)
        if problems:
            raise SimulationConfigError("\n".join(problems))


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


def check_ruleset_inside(ruleset: str, folder: Path) -> None:
    """Refuse a scenario file's ``planner.ruleset`` that names a file outside its folder.

    A scenario file is data a user may have been sent: its ruleset must be a built-in name or a
    file in the scenario's folder (or below it), so that ``../../etc/passwd`` or ``/dev/zero``
    is never opened on its say. (A ruleset given on the command line, ``--ruleset``, is the
    user's own choice and may be anywhere.)

    Raises
    ------
    fuzzyrled.errors.RulesetError
        With the field path ``planner.ruleset``.

    Examples
    --------
    >>> check_ruleset_inside("rled_avoidance", Path("/tmp"))
    >>> check_ruleset_inside("../x.fis", Path("/tmp/s"))
    Traceback (most recent call last):
    ...
    fuzzyrled.errors.RulesetError: planner.ruleset: '../x.fis' is outside the scenario's folder ...
    """
    import rulesets

    candidate = Path(ruleset).expanduser()
    target = (folder / candidate).resolve()
    stem = ruleset[: -len(".yaml")] if ruleset.endswith(".yaml") else ruleset
    if target.is_relative_to(folder.resolve()) or (
        stem in rulesets.names() and not target.exists()
    ):
        return
    raise RulesetError(
        [
            Issue(
                f"{ruleset!r} is outside the scenario's folder {str(folder)!r} (a scenario's "
                "ruleset must be a file in its folder or below it, or a built-in name: "
                f"{', '.join(rulesets.names())}; or give the file with --ruleset)",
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
    scenario = validate(Scenario, doc).with_source(path.resolve())
    try:
        check_ruleset_inside(scenario.planner.ruleset, path.resolve().parent)
        scenario.ruleset_path()
    except RulesetError as exc:
        raise RulesetError(locate_issues(exc.issues, doc)) from None
    return scenario
