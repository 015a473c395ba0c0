"""Watching a run: its recorded samples, its status and the reason it stopped.

Runs stop early with a status (data, not an exception): ``"goal"`` (both ``|e_i|`` below the
tolerance and ``‖q̇‖`` below ``goal.speed_tolerance`` for ``goal.settle_time``; with
``stop_at_goal: false`` the run goes on and ends ``"goal"`` if it is still settled at the end),
``"collision"`` (a clearance ``≤ 0``, with ``stop_on_collision``), ``"diverged"`` (a non-finite
or absurd state, or a failed solver step; :attr:`plant.results.SimResult.message` says which),
``"stalled"`` (at the end, the arm has been at rest short of the goal for the last
:data:`STALL_TIME`: a local minimum of the planner, the message says where and why), else
``"timeout"`` (still moving at the end). The kernels decide (:mod:`plant.kernels.watch`: the
goal at the output samples, a contact at every output sample and every integrator step);
:class:`Monitor` keeps the samples they hand over and words the outcome.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from fuzzyrled.types import BoolArray, FloatArray
from plant.loop import STATE_LIMITS, STATE_NAMES, STATE_UNITS, TIME_TOL

if TYPE_CHECKING:
    from plant.scenario import Scenario

__all__ = ["STALL_TIME", "Monitor", "divergence_reason", "healthy"]

STALL_TIME = 2.0
"""Rest [s] (``‖q̇‖`` below the goal's speed tolerance) short of the goal that ends ``stalled``."""


class Monitor:
    """The recorded samples of one run, its status and the message that says why it stopped.

    The kernels decide (:mod:`plant.kernels.watch`); the monitor keeps what they hand over, a
    block of samples at a time, and words the outcome.

    Parameters
    ----------
    scenario : Scenario
        For the goal's settle time.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.settle_time = scenario.goal.settle_time
        self.speed_tolerance = scenario.goal.speed_tolerance
        self.goal_q = np.radians(np.asarray(scenario.goal.q_deg, dtype=float))
        self.blocks: list[tuple[FloatArray, ...]] = []
        self.status = "running"
        self.message = ""

    @property
    def running(self) -> bool:
        """Whether the run goes on."""
        return self.status == "running"

    @property
    def last_time(self) -> float | None:
        """Time of the last recorded sample [s] (None before the first)."""
        return float(self.blocks[-1][0][-1]) if self.blocks else None

    def record(
        self,
        times: FloatArray,
        states: FloatArray,
        forces: FloatArray,
        d: FloatArray,
        clearance: FloatArray,
    ) -> None:
        """Keep a block of output samples.

        ``states (K, 8)`` at ``times (K,)``, the forces in effect ``(K, 2)``, the planner's
        distances ``(K, 2)`` and the clearances ``(K,)``.
        """
        if len(times):
            self.blocks.append(tuple(np.array(a) for a in (times, states, forces, d, clearance)))

    def diverge(self, t: float, reason: str) -> None:
        """Stop the run as diverged at time ``t`` [s] for ``reason``."""
        if self.running:
            self.status = "diverged"
            self.message = f"diverged at t = {t:.4f} s: {reason}"

    def collide(self, t: float, clearance: float) -> None:
        """Stop the run at a contact at ``t`` [s] (its clearance [m], ``≤ 0``)."""
        self.status = "collision"
        self.message = f"collision at t = {t:.4f} s (clearance {clearance:.4g} m)"

    def settle(self, since: float, t: float) -> None:
        """Stop the run at the goal, reached at ``since`` and settled at ``t`` [s]."""
        self.status = "goal"
        self.message = f"goal reached at t = {since:.4f} s, settled at t = {t:.4f} s"

    def finish(self, goal_since: float) -> None:
        """End of the run: one still going times out, or ends at the goal.

        At the goal when it has been in the goal region since ``goal_since`` (NaN: it is not)
        for the settle time.
        """
        if not self.running:
            return
        t = self.last_time if self.last_time is not None else 0.0
        settled = not math.isnan(goal_since) and (
            t - goal_since >= self.settle_time - TIME_TOL
        )
        if settled:
            self.status, self.message = "goal", f"at the goal at the end (t = {t:.4f} s)"
            return
        stall = self._stall(t)
        if stall:
            self.status, self.message = "stalled", stall
        else:
            self.status, self.message = "timeout", f"time out at t = {t:.4f} s"

    def _stall(self, t: float) -> str:
        """Why the arm rests short of the goal at the end, in words ("" if it does not)."""
        if t < STALL_TIME:
            return ""
        times, states, forces, d, clearance = self.recorded()
        last = times >= t - STALL_TIME
        speed = np.hypot(states[last, 2], states[last, 3])
        if not np.all(speed < self.speed_tolerance):
            return ""
        since = float(times[last][0])
        rest = ~(np.hypot(states[:, 2], states[:, 3]) < self.speed_tolerance)
        moving = np.flatnonzero(rest & (times < since))
        if moving.size:
            since = float(times[moving[-1] + 1])
        e = np.degrees(states[-1, :2] - self.goal_q)
        f, dist, c = forces[-1], d[-1], float(clearance[-1])
        near = f"least clearance {c:.3g} m" if math.isfinite(c) else "no obstacle sensed"
        return (
            f"stalled at rest from t = {since:.2f} s, short of the goal: e = ({e[0]:.2f}, "
            f"{e[1]:.2f}) deg, d = ({dist[0]:.3g}, {dist[1]:.3g}) m, {near}, F_art = "
            f"({f[0]:.3g}, {f[1]:.3g}) N m (at rest where the planner's force balances the model "
            "error or an obstacle's push: a local minimum)"
        )

    def recorded(self) -> tuple[FloatArray, ...]:
        """``(times (K,), states (K, 8), forces (K, 2), d (K, 2), clearance (K,))`` recorded."""
        if not self.blocks:
            return (np.zeros(0), np.zeros((0, 8)), np.zeros((0, 2)), np.zeros((0, 2)),
                    np.zeros(0))  # fmt: skip
        parts = zip(*self.blocks, strict=True)
        return tuple(np.ascontiguousarray(np.concatenate(part)) for part in parts)


def healthy(x: FloatArray) -> BoolArray:
    """Rows of ``x (..., 8)`` that are finite and within the absurdity limits."""
    # NaN and ±inf fail the comparison: finite and within the limits in one test
    ok: BoolArray = np.all(np.abs(x) <= STATE_LIMITS, axis=-1)
    return ok


def divergence_reason(x: FloatArray, limits: tuple[float, ...] = STATE_LIMITS) -> str:
    """Which component of one state ``x (8,)`` is non-finite or beyond ``limits``."""
    for k in range(8):
        v = float(x[k])
        if not math.isfinite(v):
            return f"state {STATE_NAMES[k]} is {v}"
        if abs(v) > limits[k]:
            return (
                f"state {STATE_NAMES[k]} = {v:.4g} {STATE_UNITS[k]} exceeds "
                f"{limits[k]:g} {STATE_UNITS[k]}"
            )
    return ""
