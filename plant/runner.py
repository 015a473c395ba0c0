"""One run of one row: the kernels driven block by block, the samples handed to the monitor.

:class:`RowRun` owns one member's record (:func:`plant.params.row`), its solver state and its
:class:`plant.monitor.Monitor`. It calls :func:`plant.kernels.advance.advance` (continuous mode)
or :func:`plant.kernels.digital.advance_digital` (digital mode) for a block of output samples at
a time, senses those samples in one kernel call, lets the monitor decide whether the member
stops, and repeats. A planner whose ruleset has no factorised table (any other ruleset the
engine runs) is evaluated here, through :class:`fuzzyrled.engine.Controller`'s reference path,
at each of its samples; such a planner needs ``planner.rate``. Every other computation happens
in the kernels, so a member gives the same numbers alone and in a batch.

The work is bounded: a kernel call takes at most :data:`STEPS_PER_CALL` solver steps (or
:data:`SAMPLES_PER_CALL` controller samples), so Ctrl-C and a ``stop`` event are seen between
two calls within a fraction of a second; a continuous run that spends its budget of
right-hand-side calls (:func:`rhs_budget`) ends as ``"diverged"``, naming the settings to look
at; a record or a digital run too long for memory or time is refused before it starts.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from fuzzyrled.types import FloatArray
from plant.kernels.watch import new_watch
from plant.loop import STATE_LIMITS, TIME_TOL, SimulationConfigError
from plant.monitor import Monitor, divergence_reason
from plant.params import Samples

if TYPE_CHECKING:
    from plant.loop import ClosedLoop
    from plant.params import Row
    from plant.scenario import Scenario

__all__ = ["Cancelled", "RowRun", "needs_python_planner", "rhs_budget", "sample_times"]

MAX_SAMPLES = 5_000_000
"""Most output samples one run records (about 0.5 GB of series); a longer record is refused
before the run starts, naming the number it would need."""

BLOCK = 128
"""Output samples per kernel call (at 100 Hz: 1.28 s). The run goes at most one block past the
sample at which the monitor stops it; those samples are not recorded."""

STEPS_PER_CALL = 2_000
"""Most RADAU5 steps per kernel call (a few ms), so that Ctrl-C and a sweep's stop are seen
within a fraction of a second however small the steps get."""

SAMPLES_PER_CALL = 200_000
"""Most controller samples per kernel call in the digital mode (about 0.3 s)."""

MAX_CONTROLLER_SAMPLES = 20_000_000
"""Most controller samples of one digital run (about 40 s of one core); more is refused before
the run, naming the number."""

RHS_BUDGET_BASE = 200_000
RHS_BUDGET_PER_SECOND = 20_000
RHS_BUDGET_PER_PLANNER_SAMPLE = 20
"""The right-hand-side calls a continuous run may take: ``BASE + t_end · (PER_SECOND +
PER_PLANNER_SAMPLE · planner.rate)``: for the paper's case (4,000 calls over 16.8 s) about 130
times what it needs, with room for the solver's restart at every planner sample (the
benchmark's 1 kHz planner: 115,000 calls, 7,000 per simulated second). A 40 s run may take
1,000,000 calls: about 25 s on a loaded core. A run that spends its budget stops as
``"diverged"``, its message naming the settings that make a loop too stiff (``kd: [1e12,
1e12]`` did 10 million calls in 170 s without it)."""


STIFF_HINT = (
    "the closed loop is too stiff or switches too fast for the solver (check controller.kd, "
    "controller.kp, controller.eps1 / eps2, planner.rate, simulation.rtol and atol)"
)
"""What a run the solver cannot finish says about the settings that cause it."""


class Cancelled(KeyboardInterrupt):
    """A run stopped from outside (a sweep's Ctrl-C), between two kernel calls."""


def sample_times(rate: float, t_end: float) -> FloatArray:
    """Output times ``k / rate`` up to ``t_end`` (and ``t_end`` itself)."""
    n = int(math.floor(t_end * rate + 1e-9))
    times = np.arange(n + 1) / rate
    if t_end - times[-1] > TIME_TOL:
        times = np.append(times, t_end)
    return times


def rhs_budget(t_end: float, planner_rate: float | None) -> int:
    """Right-hand-side calls a continuous run of ``t_end`` [s] may take (see RHS_BUDGET_BASE)."""
    per_second = RHS_BUDGET_PER_SECOND + RHS_BUDGET_PER_PLANNER_SAMPLE * (planner_rate or 0.0)
    return int(RHS_BUDGET_BASE + t_end * per_second)


def needs_python_planner(loop: ClosedLoop) -> bool:
    """Whether the planner's forces are computed outside the kernels (no factorised table)."""
    if loop.kind == "apf":
        return False
    return loop.planner.table(0) is None or loop.planner.table(1) is None


class RowRun:
    """The run of one member from ``x0 (8,)`` to ``t_end``.

    Parameters
    ----------
    loop : ClosedLoop
        The member's closed loop (one member).
    scenario : Scenario
        Its scenario (goal, simulation settings, rates).
    x0 : ndarray, shape (8,)
    t_end : float
        [s]
    progress : callable, optional
        Called with each recorded sample's time [s].
    substeps : int
        Digital mode: plant substeps per controller sample (:func:`plant.digital.check_digital`).
    stop : threading.Event, optional
        Set from another thread to end the run between two kernel calls (:class:`Cancelled`).
    """

    def __init__(
        self,
        loop: ClosedLoop,
        scenario: Scenario,
        x0: FloatArray,
        t_end: float,
        progress: Callable[[float], None] | None = None,
        substeps: int = 1,
        stop: threading.Event | None = None,
    ) -> None:
        from plant import params

        self.loop, self.scenario, self.progress = loop, scenario, progress
        self.row: Row = params.row(loop)
        self.sim = scenario.simulation
        self.t_end = float(t_end)
        self.x = np.array(x0, dtype=np.float64).reshape(8)
        self.monitor = Monitor(scenario)
        self.goal = params.goal_record(scenario)
        self.watch = new_watch()
        self.python_planner = needs_python_planner(loop)
        self.held = np.full(2, np.nan)
        self.calls = 0
        self.h_last = math.nan
        self.substeps = substeps
        self.stop = stop
        self.limits = np.array(STATE_LIMITS, dtype=np.float64)  # read here: tests may set it
        recorded = math.floor(self.t_end * self.sim.output_rate) + 2
        if recorded > MAX_SAMPLES:
            raise SimulationConfigError(
                f"simulation: {self.t_end:g} s at output_rate {self.sim.output_rate:g} Hz would "
                f"record {recorded:,} samples; at most {MAX_SAMPLES:,} (lower the duration or "
                "simulation.output_rate)"
            )
        rate = scenario.planner.rate
        control_rate = scenario.controller.rate
        if control_rate is not None and self.t_end * control_rate > MAX_CONTROLLER_SAMPLES:
            raise SimulationConfigError(
                f"controller.rate: {self.t_end:g} s at {control_rate:g} Hz would take "
                f"{self.t_end * control_rate:,.0f} controller samples; at most "
                f"{MAX_CONTROLLER_SAMPLES:,} (lower controller.rate or the duration)"
            )
        if self.python_planner and rate is None and scenario.controller.rate is None:
            raise SimulationConfigError(
                "planner: its ruleset has no two-input factorised table, so the simulator "
                "evaluates it between kernel calls and needs planner.rate (e.g. 1000 Hz); "
                "set planner.rate"
            )

    # ----------------------------------------------------------------- the planner outside

    @staticmethod
    def force_of(loop: ClosedLoop, row: Row, t: float, x: FloatArray) -> FloatArray:
        """The planner's force at ``(t, x)`` through the ruleset's reference path."""
        from plant.kernels.planner import forces

        d1, d2 = forces(row, float(x[0]), float(x[1]), float(t))[2:4]
        if loop.kind == "attraction_only":
            d1 = d2 = loop.sonar_range
        e = x[0:2] - np.asarray(loop.q_goal)
        out: FloatArray = np.asarray(loop.planner(np.array([d1, d2]), e), dtype=float)
        return out.reshape(2)

    def planner_force(self, t: float, x: FloatArray) -> FloatArray:
        """The planner's force at ``(t, x)`` through the ruleset's reference path."""
        return self.force_of(self.loop, self.row, t, x)

    @property
    def extrema(self) -> tuple[float, float, float, float]:
        """Least clearance [m], peak ``|u_e|`` [V], ``|I|`` [A], saturated time [s] of all steps."""
        w = self.watch[0]
        return (
            float(w["min_clearance"]), float(w["peak_voltage"]), float(w["peak_current"]),
            float(w["saturated_time"]),
        )  # fmt: skip

    # ------------------------------------------------------------------ recording

    def hand_over(self, times: FloatArray, out: Samples, start: int, stop: int) -> None:
        """Give the monitor the outputs ``start:stop`` the kernels recorded in ``out``."""
        if stop <= start:
            return
        sl = slice(start, stop)
        part = times[sl]
        self.monitor.record(part, out.state[sl], out.force[sl], out.d[sl], out.clearance[sl])
        if self.progress is not None:
            for t in part.tolist():
                self.progress(t)

    def stopped(self, y: FloatArray) -> None:
        """The watch stopped the run: word why; a contact between outputs adds its state."""
        from plant.kernels.watch import COLLISION

        w = self.watch[0]
        t = float(w["event_time"])
        if w["event"] != COLLISION:
            self.monitor.settle(float(w["goal_since"]), t)
            return
        last = self.monitor.last_time
        if last is None or t > last + TIME_TOL:  # between two outputs: its state is the last
            extra = Samples.empty(1)
            self.sense(np.array([t]), y.reshape(1, 8).copy(), extra)
            self.hand_over(np.array([t]), extra, 0, 1)
        self.monitor.collide(t, float(w["event_clearance"]))

    def sense(self, times: FloatArray, states: FloatArray, out: Samples) -> None:
        """Fill ``out`` with the states and their readings and forces (held, or the planner's)."""
        from plant.kernels import loop as k_loop

        k = len(times)
        out.state[:] = states
        nearest = np.empty((k, 2), dtype=np.intp)
        k_loop.observe(self.row, self.held, times, states, out.d, nearest, out.clearance,
                       out.force)  # fmt: skip

    # ------------------------------------------------------------------- the runs

    def run(self) -> Monitor:
        """Run to the end or until the kernels stop it; return the monitor."""
        if self.scenario.controller.rate is not None:
            self._run_digital()
        else:
            self._run_continuous()
        self.monitor.finish(float(self.watch[0]["goal_since"]))
        return self.monitor

    def _between_calls(self) -> None:
        """Raise :class:`Cancelled` when the run was stopped from outside."""
        if self.stop is not None and self.stop.is_set():
            raise Cancelled(f"{self.scenario.name}: stopped")

    def _over_budget(self, t: float, calls: int, budget: int) -> bool:
        """Stop the run as diverged once its right-hand-side calls exceed ``budget``."""
        if calls <= budget:
            return False
        self.monitor.diverge(
            t,
            f"the solver spent its budget of {budget:,} right-hand-side calls for "
            f"{self.t_end:g} s by t = {t:.4g} s (steps near {self.h_last:.2g} s): {STIFF_HINT}",
        )
        return True

    def _run_continuous(self) -> None:
        from plant.kernels import radau
        from plant.kernels.advance import FAILURE, PLAN, PLANNER, STOP, UNHEALTHY, advance
        from plant.params import RadauWork

        outputs = sample_times(self.sim.output_rate, self.t_end)
        out = Samples.empty(len(outputs))
        rate = self.scenario.planner.rate
        plan = np.zeros(1, dtype=PLANNER)
        plan[0]["in_kernel"] = not self.python_planner
        st = radau.new_solver(0.0, self.t_end, self.sim.rtol, self.sim.atol)
        y, work, held = self.x, RadauWork.zeros(8), self.held
        source = self.row if rate is None else None  # the planner at each state, or held
        if rate is not None:  # the first planner sample, before the first step
            period = 1.0 / rate
            plan[0]["period"], plan[0]["index"], plan[0]["next"] = period, 1, period
            held[:] = self._force(0.0, y)
            st[0]["t_bound"] = min(period, self.t_end)
        radau.linearise(self.row.dynamics, source, held, st[0], y, work)
        st[0]["h"] = min(1e-5, float(st[0]["t_bound"]))
        budget = rhs_budget(self.t_end, rate)
        nxt = 0
        while True:
            self._between_calls()
            event, stop = advance(
                self.row, source, held, st, y, work, outputs, out, self.limits, plan, self.goal,
                self.watch, self.t_end, nxt, BLOCK, TIME_TOL, STEPS_PER_CALL,
            )  # fmt: skip
            self.hand_over(outputs, out, nxt, stop)
            nxt = stop
            t = float(st[0]["t"])
            self.h_last = float(st[0]["h"])
            if event in (0, PLAN) and self._over_budget(t, int(st[0]["calls"]), budget):
                break
            if event == PLAN:
                held[:] = self._force(t, y)
                continue
            if event == STOP:
                self.stopped(y)
            elif event == FAILURE:
                step = float(st[0]["step"])
                self.monitor.diverge(
                    t, f"RADAU5 failed: step size {step:.3g} s below round-off; {STIFF_HINT}"
                )
            elif event == UNHEALTHY:
                self.monitor.diverge(t, divergence_reason(y, tuple(self.limits)))
            if event != 0:  # anything but a full block
                break
        self.calls = int(st[0]["calls"])

    def _force(self, t: float, y: FloatArray) -> FloatArray:
        if self.python_planner:
            return self.planner_force(t, y)
        from plant.kernels.planner import forces

        f1, f2 = forces(self.row, float(y[0]), float(y[1]), float(t))[:2]
        return np.array([f1, f2])

    def _run_digital(self) -> None:
        from plant.digital import etd_coefficients
        from plant.kernels.digital import DIGITAL, PLAN, STOP, UNHEALTHY, advance_digital

        rate = float(self.scenario.controller.rate)  # type: ignore[arg-type]
        ts = 1.0 / rate
        n_samples = int(round(self.t_end * rate))
        st = np.zeros(1, dtype=DIGITAL)
        s = st[0]
        s["n_samples"], s["ts"], s["substeps"] = n_samples, ts, self.substeps
        s["decay"] = math.exp(-ts / self.scenario.controller.id_filter)
        planner_rate = self.scenario.planner.rate
        s["plan_period"] = 0.0 if planner_rate is None else 1.0 / planner_rate
        s["out_period"] = 1.0 / self.sim.output_rate
        s["in_kernel"] = not self.python_planner
        coeffs = etd_coefficients(self.row, ts / self.substeps)
        m = int(self.t_end * self.sim.output_rate) + 3  # the outputs and the final sample
        times, out = np.empty(m), Samples.empty(m)
        x, held, bad = self.x, self.held, np.empty(8)
        held[:] = 0.0
        nxt = 0
        while True:
            self._between_calls()
            event, stop = advance_digital(
                self.row, held, st, x, coeffs, times, out, self.limits, self.goal, self.watch,
                nxt, BLOCK, TIME_TOL, bad, SAMPLES_PER_CALL,
            )  # fmt: skip
            self.hand_over(times, out, nxt, stop)
            nxt = stop
            if event == PLAN:
                held[:] = self.planner_force(float(st[0]["k"]) * ts, x)
                continue
            if event == STOP:
                self.stopped(x)
            elif event == UNHEALTHY:
                t_bad = (float(st[0]["k"]) + 1) * ts
                self.monitor.diverge(t_bad, divergence_reason(bad, tuple(self.limits)))
            if event != 0:
                break
        self.calls = int(st[0]["calls"])
