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
integrated by one of scipy's ODE solvers (``simulation.method``, LSODA by default; the
:class:`scipy.integrate.OdeSolver` classes that :func:`scipy.integrate.solve_ivp` wraps, driven
step by step so that each restart gets the previous interval's step size as ``first_step``). With
``planner.rate: null`` the planner is evaluated inside the right-hand side too. The Jacobian is a
forward difference computed for the whole batch at once (8 right-hand-side calls for any ``B``).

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
than one output period can be missed. In a batch (:func:`simulate_batch`) a stopped member is
frozen and the solver restarted without it; a failed solver step stops every member.

Cost: the stiff modes (current loop ``(R + K_P + ρ₂²/ε₂)/L`` ≈ 8,000 1/s, the robust damping
``M⁻¹ρ₁²/ε₁`` up to ≈ 1,000 1/s) make an explicit method useless; BDF takes about 400
right-hand-side calls per simulated second on the paper's case with the planner inside the
right-hand side. A 100-Hz zero-order-held planner costs ~10x more: each sample restarts the
solver and its force step excites the current loop, which must be resolved again.
"""

from __future__ import annotations

import json
import math
import os
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from fuzzyrled._types import BoolArray, FloatArray
from fuzzyrled.errors import FuzzyError

if TYPE_CHECKING:
    from plant.arm import TwoLinkArm
    from plant.motor import Motors
    from plant.planner import FuzzyPlanner
    from plant.robust import ControlOutput, NominalModel, RobustGains
    from plant.scenario import Scenario
    from plant.sensing import Obstacle, SensorReading

__all__ = [
    "ClosedLoop",
    "Disturbance",
    "Metrics",
    "SimResult",
    "SimulationConfigError",
    "check_digital",
    "initial_state",
    "simulate",
    "simulate_batch",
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


@dataclass(frozen=True)
class ClosedLoop:
    """Plant, controller and planner of one scenario, as pure functions of ``(t, x)``.

    Every method takes ``x`` of shape ``(..., 8)`` (see the module docstring) and a time that
    broadcasts with its leading axes.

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

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> ClosedLoop:
        """Build the plant objects of ``scenario`` (compiles its ruleset)."""
        d = scenario.disturbances
        return cls(
            arm=scenario.build_arm(),
            motors=scenario.build_motors(),
            nominal=scenario.build_nominal(),
            gains=scenario.build_gains(),
            planner=scenario.build_planner(),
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
        )

    def sense(self, t: npt.ArrayLike, x: FloatArray) -> SensorReading:
        """Sensor reading at state ``x`` (..., 8) and time ``t`` [s]."""
        from plant.sensing import sense

        return sense(
            self.arm,
            x[..., 0:2],
            self.obstacles,
            t,
            sonar_range=self.sonar_range,
            half_width=self.half_width,
            sweep=self.sweep,
        )

    def forces(self, t: npt.ArrayLike, x: FloatArray) -> FloatArray:
        """Planner output ``F_art`` (..., 2) [N m] from the sensor reading and ``e = q − q_d``."""
        return self.planner_force(self.sense(t, x), x)

    def planner_force(self, reading: SensorReading, x: FloatArray) -> FloatArray:
        """Planner output ``F_art`` (..., 2) [N m] for a reading already taken at state ``x``."""
        return self.planner(reading.d, x[..., 0:2] - np.asarray(self.q_goal))

    def control(self, x: FloatArray, f_art: FloatArray) -> ControlOutput:
        """Robust controller output at state ``x`` (..., 8) with artificial force ``f_art``."""
        from plant.robust import control

        return control(
            x[..., 0:2],
            x[..., 2:4],
            x[..., 4:6],
            x[..., 6:8],
            f_art,
            nominal=self.nominal,
            gains=self.gains,
            q_goal=np.asarray(self.q_goal),
        )

    def plant_rate(self, t: npt.ArrayLike, y: FloatArray, voltage: FloatArray) -> FloatArray:
        """Derivative of the plant state ``y = [q, q̇, I]`` (..., 6) under ``voltage`` (..., 2)."""
        q, qd, current = y[..., 0:2], y[..., 2:4], y[..., 4:6]
        qdd = self.arm.forward_dynamics(
            q, qd, self.motors.torque(current), tau_d=self.disturbance.torque(t)
        )
        di = self.motors.current_rate(current, qd, voltage, u_d=self.disturbance.voltage(t))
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
    x = np.zeros((1, 8))
    x[0, 0:2] = scenario.start.q
    x[0, 2:4] = scenario.start.qd
    i_d = loop.control(x, loop.forces(0.0, x)).i_d
    x[:, 6:8] = i_d
    x[:, 4:6] = i_d if scenario.start.current is None else np.asarray(scenario.start.current)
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

    @property
    def active(self) -> BoolArray:
        return np.array([s == "running" for s in self.status])

    def _stop(self, b: int, status: str, message: str) -> None:
        self.status[b] = status
        self.message[b] = message
        self.stop_index[b] = len(self.times) - 1

    def diverge(self, b: int, t: float, x: FloatArray | None, reason: str = "") -> None:
        """Mark member ``b`` diverged at time ``t`` (naming the state that blew up)."""
        if self.status[b] != "running":
            return
        if x is not None:
            reason = _divergence_reason(x) or reason
        self.status[b] = "diverged"
        self.message[b] = f"diverged at t = {t:.4f} s: {reason}"
        self.stop_index[b] = len(self.times) - 1

    def observe(
        self, t: float, x: FloatArray, f_art: FloatArray, reading: SensorReading | None = None
    ) -> None:
        """Record an output sample ``x (B, 8)`` with the force in effect; update statuses.

        ``reading`` is the sensor reading at ``(t, x)`` when the caller already has it.
        """
        active = self.active
        bad = ~_healthy(x)
        for b in np.flatnonzero(bad & active):
            self.diverge(int(b), t, x[b])
        active &= ~bad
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

    def finish(self, t: float) -> None:
        """End of the run: members still running time out (or sit at the goal)."""
        last = len(self.times) - 1
        for b, status in enumerate(self.status):
            if status == "running":
                settled = not np.isnan(self.goal_since[b]) and (
                    t - self.goal_since[b] >= self.goal.settle_time - _TIME_TOL
                )
                self.status[b] = "goal" if settled else "timeout"
                self.message[b] = (
                    f"at the goal at the end (t = {t:.4f} s)"
                    if settled
                    else f"time out at t = {t:.4f} s"
                )
                self.stop_index[b] = last


def _healthy(x: FloatArray) -> BoolArray:
    """Rows of ``x (B, 8)`` that are finite and within the absurdity limits."""
    with np.errstate(invalid="ignore"):
        ok: BoolArray = np.all(np.isfinite(x) & (np.abs(x) <= _STATE_LIMITS), axis=-1)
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


def _batched_jacobian(
    fun: Callable[[float, FloatArray], FloatArray],
    t: float,
    y: FloatArray,
    batch: int,
    sparse: bool,
) -> Any:
    """Forward-difference Jacobian of a batch of independent 8-state systems (8 + 1 calls)."""
    x = y.reshape(batch, 8)
    f0 = fun(t, y).reshape(batch, 8)
    h = 1.5e-8 * np.maximum(np.abs(x), 1.0)
    blocks = np.empty((batch, 8, 8))
    for k in range(8):
        xk = x.copy()
        xk[:, k] += h[:, k]
        blocks[:, :, k] = (fun(t, xk.reshape(-1)).reshape(batch, 8) - f0) / h[:, k, None]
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
        self, fun: Callable[[float, FloatArray], FloatArray], batch: int, *, sparse: bool
    ) -> None:
        self.fun = fun
        self.batch = batch
        self.sparse = sparse
        self.cached: Any = None
        self.reuse = False

    def restart(self) -> None:
        self.reuse = self.cached is not None

    def __call__(self, t: float, y: FloatArray) -> Any:
        if not self.reuse:
            self.cached = _batched_jacobian(self.fun, t, y, self.batch, self.sparse)
        self.reuse = False
        return self.cached


def _sample_times(rate: float, t_end: float) -> FloatArray:
    n = int(math.floor(t_end * rate + 1e-9))
    times = np.arange(n + 1) / rate
    if t_end - times[-1] > _TIME_TOL:
        times = np.append(times, t_end)
    return times


class _ContinuousRun:
    """The continuous mode: one stiff-solver run per planner interval (or one in all)."""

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
        import scipy.integrate as si

        self.loop, self.monitor, self.counter, self.progress = loop, monitor, counter, progress
        self.sim = scenario.simulation
        self.batch = x0.shape[0]
        self.x0, self.x = x0, x0.copy()
        self.t_end = t_end
        self.planner_rate = scenario.planner.rate
        self.outputs = _sample_times(self.sim.output_rate, t_end)
        self.next_output = 0
        self.held = np.zeros((self.batch, 2))
        self.step: float | None = None
        self.method = getattr(si, self.sim.method)
        self.options: dict[str, Any] = {"rtol": self.sim.rtol, "atol": self.sim.atol}
        self.jac: _JacobianCache | None = None
        if self.sim.method in _SOLVERS_WITH_JAC:
            self.jac = _JacobianCache(self.rhs, self.batch, sparse=self.sim.method != "LSODA")
            self.options["jac"] = self.jac

    def rhs(self, t: float, y: FloatArray) -> FloatArray:
        """Flattened closed-loop derivative; stopped members are frozen."""
        self.counter.calls += 1
        state = y.reshape(self.batch, 8)
        if not np.all(np.isfinite(state)):
            return np.full_like(y, np.nan)
        f = self.held if self.planner_rate is not None else self.loop.forces(t, state)
        dx = np.where(self.monitor.active[:, None], self.loop.rate(t, state, f), 0.0)
        return dx.reshape(-1)

    def record(self, t: float, state: FloatArray) -> None:
        """Hand an output sample (with the force in effect and its reading) to the monitor."""
        safe = np.where(_healthy(state)[:, None], state, 0.0)
        reading = self.loop.sense(t, safe)
        if self.planner_rate is not None:
            force = self.held.copy()
        else:
            force = self.loop.planner_force(reading, safe)
        self.monitor.observe(t, state, force, reading)
        if self.progress is not None:
            self.progress(t)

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
                self.record(float(ta), self.x)
                self.next_output += 1
            t0 = float(ta)
            while self.monitor.active.any() and t0 < tb - _TIME_TOL:
                t0 = self.solve(t0, float(tb), last=tb >= self.t_end - _TIME_TOL)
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
        solver = self.method(self.rhs, t0, self.x.reshape(-1), tb, first_step=first, **self.options)
        sizes: list[float] = []
        while solver.status == "running":
            solver.step()
            y_now = solver.y.reshape(self.batch, 8)
            if solver.status == "failed":
                for b in np.flatnonzero(self.monitor.active):
                    reason = f"{self.sim.method} failed: {solver.message}"
                    self.monitor.diverge(int(b), solver.t, y_now[b], reason)
                return tb
            sizes.append(solver.step_size)
            self.step = max(sizes[-2:])
            running = self.monitor.active
            self.emit(solver, tb, last)
            bad = self.monitor.active & ~_healthy(y_now)
            for b in np.flatnonzero(bad):
                self.monitor.diverge(int(b), solver.t, y_now[b])
            if not np.array_equal(running, self.monitor.active):
                self.x = y_now.copy()  # freeze the diverged at their last recorded state
                if bad.any():
                    states = self.monitor.states
                    self.x[bad] = states[-1][bad] if states else self.x0[bad]
                return float(solver.t)
        self.x = solver.y.reshape(self.batch, 8).copy()
        return tb

    def emit(self, solver: Any, tb: float, last: bool) -> None:
        """Record the output samples the last step covered (dense output between steps)."""
        dense = None
        outputs = self.outputs
        while (
            self.next_output < len(outputs)
            and outputs[self.next_output] <= solver.t + _TIME_TOL
            and (outputs[self.next_output] < tb - _TIME_TOL or last)
        ):
            t = float(outputs[self.next_output])
            if abs(t - solver.t) <= _TIME_TOL:
                state = solver.y.reshape(self.batch, 8).copy()
            else:
                dense = dense if dense is not None else solver.dense_output()
                state = np.asarray(dense(t)).reshape(self.batch, 8)
            self.record(t, state)
            self.next_output += 1


# ---------------------------------------------------------------------- digital mode


def _etd_coefficients(z: FloatArray, h: float) -> tuple[FloatArray, ...]:
    """ETDRK4 coefficients for ``y' = λ y + N``, ``z = λ h`` per component (Kassam–Trefethen)."""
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
    lam = np.concatenate([np.zeros(4), -loop.motors.electrical_pole])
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
    """Plant over one sample with ``solve_ivp`` (``simulation.method``, rtol, atol): a reference."""
    from scipy.integrate import solve_ivp

    shape = y.shape

    def rhs(tt: float, yy: FloatArray) -> FloatArray:
        counter.calls += 1
        return loop.plant_rate(tt, yy.reshape(shape), voltage).reshape(-1)

    sim = scenario.simulation
    sol = solve_ivp(
        rhs, (t, t + ts), y.reshape(-1), method=sim.method, rtol=sim.rtol, atol=sim.atol
    )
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
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise SimulationConfigError(f"duration: expected a positive number [s], got {duration!r}")
    t_end = float(duration if duration is not None else scenario.simulation.duration)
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
    monitor = _Monitor(loop, scenario, batch=x0.shape[0])
    counter = _Counter()
    if scenario.controller.rate is not None:
        substeps = check_digital(scenario, loop)
        _run_digital(loop, scenario, x0, t_end, monitor, counter, progress, substeps)
    else:
        _ContinuousRun(loop, scenario, x0, t_end, monitor, counter, progress).run()
    monitor.finish(monitor.times[-1] if monitor.times else 0.0)
    wall = _time.perf_counter() - started
    return [
        _assemble(loop, scenario, monitor, counter.calls, wall, member=b)
        for b in range(x0.shape[0])
    ]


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
