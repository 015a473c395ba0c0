"""One run's closed loop as its parts: plant, controller, planner, obstacles, settings.

State (one run, ``x`` of shape ``(8,)``; ``(B, 8)`` for B runs)::

    x = [q1, q2, q̇1, q̇2, I1, I2, z1, z2]
        q [rad], q̇ [rad/s], armature currents I [A], z = state of the İ_d filter [A]

:class:`ClosedLoop` gathers the validated parameter objects of one run (the true arm and motors,
the controller's gains and nominal model, the planner, the obstacles, the disturbances, the
sonar); :func:`plant.params.row` packs them into the record the kernels of
:mod:`plant.kernels` compute with (the equations are in :mod:`plant.kernels.loop`). The
controller is chosen by ``kind`` (``paper``, or a baseline of :mod:`plant.baselines`). The runs
are started by :mod:`plant.simulate`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fuzzyrled.errors import FuzzyError
from fuzzyrled.types import FloatArray

if TYPE_CHECKING:
    from plant.arm import TwoLinkArm
    from plant.baselines import PotentialField
    from plant.motor import Motors
    from plant.obstacles import Obstacle
    from plant.planner import FuzzyPlanner
    from plant.robust import NominalModel, RobustGains
    from plant.scenario import Scenario

__all__ = [
    "STATE_LIMITS",
    "STATE_NAMES",
    "STATE_UNITS",
    "TIME_TOL",
    "ClosedLoop",
    "Disturbance",
    "SimulationConfigError",
    "initial_state",
    "initial_states",
]

STATE_NAMES = ("q[0]", "q[1]", "qd[0]", "qd[1]", "I[0]", "I[1]", "z[0]", "z[1]")
"""Names of the 8 state components, in order."""
STATE_UNITS = ("rad", "rad", "rad/s", "rad/s", "A", "A", "A", "A")
STATE_LIMITS = (1e3, 1e3, 1e3, 1e3, 1e5, 1e5, 1e5, 1e5)
"""Beyond these magnitudes a state is "absurd" and the run has diverged."""
TIME_TOL = 1e-9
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
    >>> Disturbance(torque_amplitude=(2.0, 0.0), torque_frequency=(0.25, 0.0)).torque_amplitude
    (2.0, 0.0)
    """

    torque_amplitude: tuple[float, float] = (0.0, 0.0)
    torque_frequency: tuple[float, float] = (0.0, 0.0)
    voltage_amplitude: tuple[float, float] = (0.0, 0.0)
    voltage_frequency: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class ClosedLoop:
    """Plant, controller, planner and obstacles of one run.

    ``kind`` selects the controller (:mod:`plant.baselines`): ``"paper"`` (fuzzy planner, robust
    two-step controller), ``"attraction_only"`` (the planner sees nothing), ``"apf"`` (the
    potential field ``potential`` replaces the planner), ``"torque_only"`` (voltage
    ``R̂ I_d + N K̂_e q̇``).

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> loop = ClosedLoop.from_scenario(Scenario(name="demo"))
    >>> loop.kind, len(loop.obstacles)
    ('paper', 0)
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

    def __post_init__(self) -> None:
        from plant.sections import CONTROLLER_KINDS

        if self.kind not in CONTROLLER_KINDS:
            raise SimulationConfigError(
                f"controller kind: expected one of {', '.join(CONTROLLER_KINDS)}, "
                f"got {self.kind!r}"
            )
        if self.kind == "apf" and self.potential is None:
            raise SimulationConfigError("controller kind 'apf' needs a potential field")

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
        ctl = row.dynamics.controller
        x[b, 6:8] = desired_current(ctl, x[b, 0], x[b, 1], x[b, 2], x[b, 3], f1, f2)[:2]
        x[b, 4:6] = x[b, 6:8] if s.start.current is None else s.start.current
    return x
