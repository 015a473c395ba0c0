"""Watching a run: recorded samples, per-member statuses and the reasons a run stopped.

Runs stop early with a status (data, not an exception): ``"goal"`` (both ``|e_i|`` below the
tolerance and ``‖q̇‖`` below ``goal.speed_tolerance`` for ``goal.settle_time``; with
``stop_at_goal: false`` the run goes on and ends ``"goal"`` if it is still settled at the end),
``"collision"`` (a clearance ``≤ 0``, with ``stop_on_collision``), ``"diverged"`` (a non-finite
or absurd state, or a failed solver step; :attr:`plant.results.SimResult.message` says which),
else ``"timeout"``. The checks run at the recording rate (``output_rate``), so a contact shorter
than one output period can be missed.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from fuzzyrled._types import BoolArray, FloatArray
from plant.loop import STATE_LIMITS, STATE_NAMES, STATE_UNITS, TIME_TOL

__all__ = ["Monitor", "divergence_reason", "healthy"]

if TYPE_CHECKING:
    from plant.loop import ClosedLoop
    from plant.scenario import Scenario
    from plant.sensing import SensorReading


class Monitor:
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
            reason = divergence_reason(x) or reason
        self._set(b, "diverged")
        self.message[b] = f"diverged at t = {t:.4f} s: {reason}"
        self.stop_index[b] = len(self.times) - 1

    def observe(self, t: float, x: FloatArray, f_art: FloatArray, reading: SensorReading) -> None:
        """Record an output sample ``x (B, 8)`` with the force in effect; update statuses.

        ``reading`` is the sensor reading at ``(t, x)``.
        """
        bad = ~healthy(x)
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
        in_goal = self._in_goal(x_rec)
        self.goal_since = np.where(
            in_goal, np.where(np.isnan(self.goal_since), t, self.goal_since), np.nan
        )
        settled = in_goal & (t - self.goal_since >= self.goal.settle_time - TIME_TOL)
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

    def _in_goal(self, x: FloatArray) -> BoolArray:
        """Rows of states ``x (..., 8)`` within the goal's angle and speed tolerances."""
        err = np.abs(x[..., 0:2] - np.asarray(self.loop.q_goal))
        in_goal: BoolArray = np.all(err < self.goal.tolerance, axis=-1) & (
            np.linalg.norm(x[..., 2:4], axis=-1) < self.goal.speed_tolerance
        )
        return in_goal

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
            bad = ~healthy(states)
            in_goal = self._in_goal(states)
        index = np.arange(k_all)[:, None]
        start = np.maximum.accumulate(np.where(in_goal, -1, index), axis=0) + 1
        first = np.where(np.isnan(self.goal_since), times[0], self.goal_since)
        since = np.where(start == 0, first, times[np.minimum(start, k_all - 1)])
        since = np.where(in_goal, since, np.nan)
        settled = in_goal & (times[:, None] - since >= self.goal.settle_time - TIME_TOL)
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
                    t - self.goal_since[b] >= self.goal.settle_time - TIME_TOL
                )
                self._set(b, "goal" if settled else "timeout")
                self.message[b] = (
                    f"at the goal at the end (t = {t:.4f} s)"
                    if settled
                    else f"time out at t = {t:.4f} s"
                )
                self.stop_index[b] = last


def healthy(x: FloatArray) -> BoolArray:
    """Rows of ``x (B, 8)`` that are finite and within the absurdity limits."""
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


class _Counter:
    """Right-hand-side evaluations of one run, Jacobian columns included."""

    def __init__(self) -> None:
        self.calls = 0
