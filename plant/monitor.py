"""Watching a run: its recorded samples, its status and the reason it stopped.

Runs stop early with a status (data, not an exception): ``"goal"`` (both ``|e_i|`` below the
tolerance and ``‖q̇‖`` below ``goal.speed_tolerance`` for ``goal.settle_time``; with
``stop_at_goal: false`` the run goes on and ends ``"goal"`` if it is still settled at the end),
``"collision"`` (a clearance ``≤ 0``, with ``stop_on_collision``), ``"diverged"`` (a non-finite
or absurd state, or a failed solver step; :attr:`plant.results.SimResult.message` says which),
else ``"timeout"``. :class:`Monitor` takes the samples a block at a time (as the kernels hand
them over) and decides with array operations, no Python loop per sample. The checks run at the
recording rate (``output_rate``), so a contact shorter than one output period can be missed.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from fuzzyrled.types import BoolArray, FloatArray
from plant.loop import STATE_LIMITS, STATE_NAMES, STATE_UNITS, TIME_TOL

if TYPE_CHECKING:
    from plant.scenario import Scenario

__all__ = ["Monitor", "divergence_reason", "healthy"]


class Monitor:
    """The recorded samples of one run and the decision when it stops.

    Parameters
    ----------
    scenario : Scenario
        For the goal (angles, tolerances, settle time) and the stop settings.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.goal = scenario.goal
        self.q_goal = np.asarray(scenario.goal.q, dtype=float)
        self.sim = scenario.simulation
        self.blocks: list[tuple[FloatArray, ...]] = []
        self.status = "running"
        self.message = ""
        self.goal_since = math.nan
        self.last_time: float | None = None

    @property
    def running(self) -> bool:
        """Whether the run goes on."""
        return self.status == "running"

    def diverge(self, t: float, reason: str) -> None:
        """Stop the run as diverged at time ``t`` [s] for ``reason``."""
        if self.running:
            self.status = "diverged"
            self.message = f"diverged at t = {t:.4f} s: {reason}"

    def observe(
        self,
        times: FloatArray,
        states: FloatArray,
        forces: FloatArray,
        d: FloatArray,
        clearance: FloatArray,
    ) -> None:
        """Record a block of output samples up to the first at which the run stops; decide it.

        The block: ``states (K, 8)`` at ``times (K,)``, the forces in effect ``(K, 2)``, the
        planner's distances ``(K, 2)`` and the clearances ``(K,)``. A non-finite or absurd
        state stops the run before its sample (diverged); a clearance ``≤ 0`` (with
        ``stop_on_collision``) or a settled goal (with ``stop_at_goal``) after it.
        """
        if not self.running or len(times) == 0:
            return
        k = len(times)
        bad = ~healthy(states)
        with np.errstate(invalid="ignore"):
            in_goal = self._in_goal(states) & ~bad
        index = np.arange(k)
        start = np.maximum.accumulate(np.where(in_goal, -1, index)) + 1
        first = self.goal_since if not math.isnan(self.goal_since) else times[0]
        since = np.where(start == 0, first, times[np.minimum(start, k - 1)])
        since = np.where(in_goal, since, np.nan)
        settled = in_goal & (times - since >= self.goal.settle_time - TIME_TOL)
        collided = (clearance <= 0.0) & self.sim.stop_on_collision & ~bad
        stops = collided | (settled & self.sim.stop_at_goal)
        events = np.flatnonzero(bad | stops)
        m = int(events[0]) if events.size else k
        keep = m + 1 if events.size and not bad[m] else m
        if keep:
            self.blocks.append((times[:keep], states[:keep], forces[:keep], d[:keep],
                                clearance[:keep]))  # fmt: skip
            self.last_time = float(times[keep - 1])
            self.goal_since = float(since[keep - 1])
        if not events.size:
            return
        t = float(times[m])
        if bad[m]:
            self.diverge(t, divergence_reason(states[m]))
        elif collided[m]:
            self.status = "collision"
            self.message = f"collision at t = {t:.4f} s (clearance {clearance[m]:.4g} m)"
        else:
            self.status = "goal"
            self.message = f"goal reached at t = {self.goal_since:.4f} s, settled at t = {t:.4f} s"

    def _in_goal(self, x: FloatArray) -> BoolArray:
        """Rows of states ``x (K, 8)`` within the goal's angle and speed tolerances."""
        err = np.abs(x[:, 0:2] - self.q_goal)
        in_goal: BoolArray = np.all(err < self.goal.tolerance, axis=-1) & (
            np.hypot(x[:, 2], x[:, 3]) < self.goal.speed_tolerance
        )
        return in_goal

    def finish(self) -> None:
        """End of the run: a run still going times out (or sits at the goal)."""
        if not self.running:
            return
        t = self.last_time if self.last_time is not None else 0.0
        settled = not math.isnan(self.goal_since) and (
            t - self.goal_since >= self.goal.settle_time - TIME_TOL
        )
        self.status = "goal" if settled else "timeout"
        self.message = (
            f"at the goal at the end (t = {t:.4f} s)" if settled else f"time out at t = {t:.4f} s"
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
