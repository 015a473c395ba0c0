"""Results of a closed-loop run: the recorded series (:class:`SimResult`) and their metrics.

A :class:`SimResult` holds the time series of one batch member at ``simulation.output_rate``
(states, controller and planner outputs, distances, Lyapunov function, clearances), its status
(``"goal" | "collision" | "diverged" | "stalled" | "timeout"``, data, not an exception; see
:mod:`plant.monitor`) and its :class:`Metrics`; it is written as ``.npz`` (no pickles) or CSV.
The runs that produce them are in :mod:`plant.simulate`.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.types import BoolArray, FloatArray
from plant.loop import TIME_TOL

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from plant.loop import ClosedLoop
    from plant.monitor import Monitor
    from plant.obstacles import Obstacle
    from plant.params import Row
    from plant.scenario import Scenario

__all__ = [
    "STATUS_WORDS",
    "Metrics",
    "SimResult",
    "assemble",
    "compute_metrics",
    "status_words",
    "time_to_goal",
]

#: How a run's status reads in figures and summaries (the status values themselves stay as data).
STATUS_WORDS = {
    "goal": "goal reached",
    "collision": "collision",
    "diverged": "diverged",
    "stalled": "stalled",
    "timeout": "still moving at the end",
}


def status_words(status: str) -> str:
    """A status in words: :data:`STATUS_WORDS`, or any other status with ``_`` as spaces.

    Examples
    --------
    >>> status_words("timeout"), status_words("stalled"), status_words("input_limit")
    ('still moving at the end', 'stalled', 'input limit')
    """
    return STATUS_WORDS.get(status, status.replace("_", " "))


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
        ``"goal" | "collision" | "diverged" | "stalled" | "timeout"``.
    saturated_s : float
        Time [s] an amplifier spent at its voltage limit or a desired current at its limit (from
        the integration's steps).
    force_step : tuple of float
        Largest ``|ΔF_art|`` between consecutive output samples per joint, as a fraction of
        ``F_max`` (the intervals in which an obstacle appears left out).
    slowdown_ratio : float or None
        Median of the arm's speed while a moving obstacle is near (``slowdown``'s band) over
        the free run's speed at the same progress ``1 − ‖e‖/‖e(0)‖`` (below 1: the arm slows
        down for it); computed by :func:`plant.simulate.simulate` when there is a moving
        obstacle, else None.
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
    saturated_s: float = 0.0
    force_step: tuple[float, float] = (0.0, 0.0)
    slowdown_ratio: float | None = None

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
        if "force_step" in values:
            values["force_step"] = tuple(float(v) for v in values["force_step"])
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
        ``"goal" | "collision" | "diverged" | "stalled" | "timeout"``.
    metrics : Metrics
    scenario_name : str
    message : str
        Why the run stopped, in words (which state diverged, ...).
    scenario : Scenario or None
        The scenario that ran (set by :mod:`plant.simulate`; None when read from a file): the
        workspace figure needs its arm and obstacles.

    In a notebook a result shows its metrics and its workspace figure (:mod:`plant.display`);
    :meth:`plot` draws any of its figures.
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
    scenario: Scenario | None = field(default=None, compare=False, repr=False)

    def __repr__(self) -> str:
        from plant.display import result_summary

        return f"SimResult({result_summary(self)})"

    def _repr_html_(self) -> str:
        from plant.display import result_html

        return result_html(self)

    def _repr_png_(self) -> bytes:
        from plant.display import result_png

        return result_png(self)

    def plot(self, kind: str = "workspace") -> Figure:
        """One of the run's figures, as a new matplotlib Figure (see :func:`plant.display.plot`).

        ``kind``: ``"workspace"`` (needs :attr:`scenario`), ``"time_series"`` or ``"energy"``.
        """
        from plant.display import plot

        return plot(self, kind)

    def view(self) -> Figure:
        """The workspace figure (the time series when the scenario is not known)."""
        return self.plot("workspace" if self.scenario is not None else "time_series")

    def save_npz(self, path: str | os.PathLike[str]) -> None:
        """Write every series, the status and the metrics to a compressed ``.npz`` file."""
        from fuzzyrled.io.atomic import replacing

        arrays: dict[str, Any] = {name: getattr(self, name) for name in _SERIES}
        arrays |= {
            "status": np.array(self.status),
            "scenario_name": np.array(self.scenario_name),
            "message": np.array(self.message),
            "metrics": np.array(json.dumps(self.metrics.to_dict())),
        }
        with replacing(path, binary=True) as handle:
            np.savez_compressed(handle, **arrays)

    @classmethod
    def load_npz(cls, path: str | os.PathLike[str]) -> SimResult:
        """Read a file written by :meth:`save_npz` (no pickles)."""
        with np.load(Path(path), allow_pickle=False) as data:
            arrays: dict[str, Any] = {n: np.asarray(data[n], dtype=float) for n in _SERIES}
            return cls(
                **arrays,
                status=str(data["status"]),
                scenario_name=str(data["scenario_name"]),
                message=str(data["message"]),
                metrics=Metrics.from_dict(json.loads(str(data["metrics"]))),
            )

    def columns(self) -> tuple[list[str], FloatArray]:
        """Column names and the (T, n_columns) table written by :meth:`save_csv`.

        ``t`` [s]; ``q1, q2`` [rad]; ``qdot1, qdot2`` (q̇) [rad/s]; ``I1, I2``, ``Id1, Id2`` [A];
        ``u1, u2`` [V]; ``F1, F2`` (F_art) [N m]; ``d1, d2`` [m]; ``e1, e2`` (q − q_d) [rad];
        ``V`` [J]; ``clearance`` [m]; ``obs<k>_x, obs<k>_y`` [m] per obstacle ``k`` (from 0).
        """
        names = ["t"]
        blocks: list[FloatArray] = [self.time[:, None]]
        for label, arr in (
            ("q", self.q),
            ("qdot", self.qd),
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
        from fuzzyrled.io.atomic import replacing

        names, table = self.columns()
        with replacing(path) as handle:
            np.savetxt(
                handle, table, delimiter=",", header=",".join(names), comments="", fmt="%.10g"
            )


def assemble(
    row: Row,
    loop: ClosedLoop,
    scenario: Scenario,
    monitor: Monitor,
    rhs_calls: int,
    wall: float,
    extrema: tuple[float, float, float, float] | None = None,
) -> SimResult:
    """Derived series and metrics of one member, from its recorded states (by the kernels)."""
    from plant.analysis import obstacle_positions
    from plant.kernels import batch
    from plant.kernels import loop as k_loop

    t, x, f, d, clearance = monitor.recorded()
    k, n_obs = len(t), len(loop.obstacles)
    signals = np.empty((k, 12))  # u, I_d, İ_d, a, η, γ_2 per joint
    k_loop.record(row, x, f, signals)
    per_link = np.empty((k, 2, n_obs))
    batch.clearances(row.sensor, row.obstacles, x, t, per_link)
    lyapunov = np.empty(k)
    a, eta = np.ascontiguousarray(signals[:, 6:8]), np.ascontiguousarray(signals[:, 8:10])
    batch.lyapunov(row.dynamics.arm, row.dynamics.motor, x, a, eta, lyapunov)
    result = SimResult(
        time=t,
        q=x[:, 0:2].copy(),
        qd=x[:, 2:4].copy(),
        current=x[:, 4:6].copy(),
        i_d=signals[:, 2:4].copy(),
        voltage=signals[:, 0:2].copy(),
        f_art=f,
        d=d,
        e=x[:, 0:2] - np.asarray(loop.q_goal),
        lyapunov=lyapunov,
        clearance=clearance,
        obstacles=obstacle_positions(loop.obstacles, t).reshape(k, n_obs, 2),
        obstacle_clearance=per_link.min(axis=1) if n_obs else np.zeros((k, 0)),
        status=monitor.status,
        message=monitor.message,
        scenario_name=scenario.name,
        metrics=_placeholder_metrics(),
    )
    metrics = compute_metrics(
        result, scenario, loop.obstacles, rhs_calls=rhs_calls, wall_time=wall, extrema=extrema
    )
    return _with_metrics(result, metrics)


def _placeholder_metrics() -> Metrics:
    return Metrics(False, (0.0, 0.0), None, math.inf, False, None, 0.0, 0.0, 0.0, 0.0, 0, "")


def _with_metrics(result: SimResult, metrics: Metrics) -> SimResult:
    from dataclasses import replace

    return replace(result, metrics=metrics)


def time_to_goal(t: FloatArray, in_goal: BoolArray, settle: float) -> float | None:
    """Entry time of the first in-goal stretch lasting ``settle`` [s] (or None)."""
    if not in_goal.any():
        return None
    edges = np.diff(np.concatenate([[False], in_goal, [False]]).astype(int))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    long_enough = t[ends] - t[starts] >= settle - TIME_TOL
    return float(t[starts[long_enough][0]]) if long_enough.any() else None


def compute_metrics(
    result: SimResult,
    scenario: Scenario,
    obstacles: Sequence[Obstacle],
    *,
    rhs_calls: int = 0,
    wall_time: float = 0.0,
    extrema: tuple[float, float, float, float] | None = None,
) -> Metrics:
    """Summary numbers of a run (see :class:`Metrics`).

    ``extrema``: the least clearance [m], the peak ``|u_e|`` [V] and ``|I|`` [A] and the
    saturated time [s] the integration saw at every step (:mod:`plant.kernels.watch`); the
    safety metrics are then the worst of those and the recorded samples, whatever the output
    rate.
    """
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
    least = float(finite_c.min()) if finite_c.size else math.inf
    peak_u, peak_i = float(np.abs(result.voltage).max()), float(np.abs(result.current).max())
    saturated = 0.0
    if extrema is not None:
        least = min(least, extrema[0])
        peak_u, peak_i = max(peak_u, extrema[1]), max(peak_i, extrema[2])
        saturated = extrema[3]
    return Metrics(
        reached_goal=result.status == "goal",
        final_error_deg=(math.degrees(result.e[-1, 0]), math.degrees(result.e[-1, 1])),
        time_to_goal_s=time_to_goal(result.time, in_goal, goal.settle_time),
        min_clearance_m=least,
        collided=least <= 0.0,
        slowdown=slowdown,
        peak_voltage_V=peak_u,
        peak_current_A=peak_i,
        simulated_time_s=float(result.time[-1]),
        wall_time_s=wall_time,
        rhs_calls=rhs_calls,
        status=result.status,
        saturated_s=saturated,
        force_step=force_step(result, scenario),
    )


def force_step(result: SimResult, scenario: Scenario) -> tuple[float, float]:
    """Largest ``|ΔF_art|`` between consecutive samples per joint over ``F_max`` (see Metrics).

    Intervals in which an obstacle appears are left out (its appearance is a jump by design).
    """
    f = result.f_art
    if len(f) < 2:
        return (0.0, 0.0)
    step = np.abs(np.diff(f, axis=0))
    t = result.time
    for o in scenario.obstacles:
        if o.appear_at > 0.0:
            step[(t[:-1] < o.appear_at) & (o.appear_at <= t[1:])] = 0.0
    scale = np.asarray(scenario.planner.f_max, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(scale > 0.0, step.max(axis=0) / scale, 0.0)
    return float(rel[0]), float(rel[1])


def slowdown_ratio(result: SimResult, free: SimResult, scenario: Scenario) -> float | None:
    """How fast the arm moves near a moving obstacle against the free run at the same progress.

    Progress is ``p = 1 − ‖e‖ / ‖e(0)‖`` (0 at the start, 1 at the goal). For every sample at
    which a moving obstacle's clearance lies in ``[ζ, planner.reaction_distance]`` the arm's
    ``‖q̇‖`` is divided by the free run's at the first time it reached the same progress (its
    running maximum); the median of those ratios, or None when no obstacle comes that near (or
    the free run never moves).

    Examples
    --------
    >>> from plant.scenario import load_scenario
    >>> from plant.simulate import simulate
    >>> r = simulate(load_scenario("paper_case1"))
    >>> r.metrics.slowdown_ratio < 1.0  # the arm slows down for the disc
    True
    """
    moving = np.array([o.velocity != (0.0, 0.0) for o in scenario.obstacles], dtype=bool)
    if not moving.any() or len(result.time) == 0 or len(free.time) < 2:
        return None
    c = result.obstacle_clearance[:, moving]
    near = np.any((c >= scenario.planner.zeta) & (c <= scenario.planner.reaction_distance), 1)

    def progress(r: SimResult) -> FloatArray:
        norm = np.linalg.norm(r.e, axis=1)
        p: FloatArray = 1.0 - norm / norm[0] if norm[0] > 0 else np.ones_like(norm)
        return p

    p_free = np.maximum.accumulate(progress(free))
    speed_free = np.linalg.norm(free.qd, axis=1)
    # the free run's speed when it first reached each progress (p_free is non-decreasing)
    first = np.searchsorted(p_free, progress(result)[near], side="left").clip(0, len(p_free) - 1)
    reference = speed_free[first]
    ok = reference > scenario.goal.speed_tolerance
    if not ok.any():
        return None
    ratio = np.linalg.norm(result.qd[near], axis=1)[ok] / reference[ok]
    return float(np.median(ratio))
