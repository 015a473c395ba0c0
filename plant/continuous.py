"""The continuous mode's runs: a solver driven step by step, its samples handed to the monitor.

:class:`_ContinuousRun` drives one solver over the whole batch (RADAU5 -- compiled for one member
when :mod:`plant.compiled` covers the loop --, or one of scipy's), restarted at every planner
sample when the planner is sampled; :class:`_MemberRun` drives RODAS4 on per-member steps
(:class:`plant.integrate.MemberRosenbrock`). Both record output samples through the
:class:`plant.monitor._Monitor`. :mod:`plant.simulate` holds the entry points that choose them;
its docstring says which runs when, and what each costs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

import plant.loop
from fuzzyrled._types import BoolArray, FloatArray
from plant.compiled import CompiledLoop, CompiledRadau, compiled_loop
from plant.loop import _TIME_TOL, ClosedLoop
from plant.monitor import _Counter, _healthy, _Monitor

if TYPE_CHECKING:
    from plant.scenario import Scenario

_SOLVERS_WITH_JAC = ("LSODA", "BDF", "Radau")
_DENSE_BATCH = 16
"""Up to this batch size the solvers get a dense Jacobian (a sparse LU of a few 8x8 blocks costs
more than the dense one), above it a sparse block-diagonal one."""
_RECORD_BLOCK = 8
"""Output samples sensed together (at 100 Hz: 80 ms)."""
_RING = 64
"""Output samples a per-member run holds between the slowest and the fastest member."""


def _batched_jacobian(
    rows_fun: Callable[[FloatArray], FloatArray],
    y: FloatArray,
    batch: int,
    sparse: bool,
) -> Any:
    """Forward-difference Jacobian of a batch of independent 8-state systems, in one call.

    ``rows_fun`` evaluates stacked rows ``(R, B, 8)`` at once: the unperturbed batch and the 8
    perturbed copies go through the closed loop together, so the Jacobian costs about one
    right-hand-side call, whatever ``B``.
    """
    from plant.integrate import jacobian_from_rows, perturbed_rows

    rows, h = perturbed_rows(y.reshape(batch, 8))
    blocks = jacobian_from_rows(rows_fun(rows), h)  # blocks[b, i, k] = ∂ẋ_i/∂x_k of member b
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
        self, rows_fun: Callable[[float, FloatArray], FloatArray], batch: int, *, sparse: bool
    ) -> None:
        self.rows_fun = rows_fun
        self.batch = batch
        self.sparse = sparse
        self.cached: Any = None
        self.reuse = False

    def restart(self) -> None:
        self.reuse = self.cached is not None

    def __call__(self, t: float, y: FloatArray) -> Any:
        if not self.reuse:
            self.cached = _batched_jacobian(
                lambda rows: self.rows_fun(t, rows), y, self.batch, self.sparse
            )
        self.reuse = False
        return self.cached


def _sample_times(rate: float, t_end: float) -> FloatArray:
    n = int(math.floor(t_end * rate + 1e-9))
    times = np.arange(n + 1) / rate
    if t_end - times[-1] > _TIME_TOL:
        times = np.append(times, t_end)
    return times


class _Run:
    """What every continuous-mode run holds: the loop, the monitor, the output times."""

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
        self.loop, self.monitor, self.counter, self.progress = loop, monitor, counter, progress
        self.sim = scenario.simulation
        self.batch = x0.shape[0]
        self.t_end = t_end
        self.planner_rate = scenario.planner.rate
        self.outputs = _sample_times(self.sim.output_rate, t_end)
        # one member of a configuration the kernels cover: its right-hand side and readings
        # compiled (the same numbers as the numpy loop's), RADAU5 too
        self.fast: CompiledLoop | None = None
        if self.batch == 1:
            self.fast = compiled_loop(loop)
        self._setup(x0)

    def _setup(self, x0: FloatArray) -> None:
        """The run's own state, from the initial states ``x0 (B, 8)``."""
        raise NotImplementedError

    def before_sample(self, t: float) -> None:
        """Called before the monitor sees the sample at ``t``."""

    def observe(self, times: FloatArray, states: FloatArray, held: FloatArray | None) -> None:
        """Hand output samples ``states (K, B, 8)`` at ``times (K,)`` to the monitor in order.

        They are sensed in one call; the forces in effect are ``held (K, B, 2)`` for a sampled
        planner, else computed from the readings.
        """
        from plant.sensing import SensorReading

        safe = np.where(_healthy(states)[..., None], states, 0.0)
        if self.fast is not None:  # one member
            d, nearest, clearance, forces = self.fast.observe(
                times, safe, None if held is None else held[0]
            )
            reading = SensorReading(
                d=d[:, None], clearance=clearance[:, None], nearest=nearest[:, None],
                collided=clearance[:, None] <= 0.0,
            )  # fmt: skip
            forces = forces[:, None]
        else:
            reading = self.loop.sense(times[:, None], safe)
            forces = held if held is not None else self.loop.forces(times[:, None], safe, reading)
        quiet = type(self).before_sample is _Run.before_sample  # no per-sample hook
        k, listed = 0, times.tolist()
        while k < len(listed):
            if quiet:
                sl = slice(k, None)
                part = SensorReading(
                    d=reading.d[sl], clearance=reading.clearance[sl],
                    nearest=reading.nearest[sl], collided=reading.collided[sl],
                )  # fmt: skip
                m = self.monitor.observe_quiet(times[sl], states[sl], forces[sl], part)
                if self.progress is not None:
                    for t in listed[k : k + m]:
                        self.progress(t)
                k += m
                if k == len(listed):
                    break
            t = listed[k]
            self.before_sample(t)
            part = SensorReading(
                d=reading.d[k],
                clearance=reading.clearance[k],
                nearest=reading.nearest[k],
                collided=reading.collided[k],
            )
            self.monitor.observe(t, states[k], forces[k].copy(), part)
            if self.progress is not None:
                self.progress(t)
            k += 1


class _ContinuousRun(_Run):
    """The continuous mode: one stiff-solver run per planner interval (or one in all)."""

    def _setup(self, x0: FloatArray) -> None:
        self.x0, self.x = x0, x0.copy()
        self.next_output = 0
        self.held = np.zeros((self.batch, 2))
        self.frozen = np.zeros(self.batch, dtype=bool)
        self.pending: list[tuple[FloatArray, FloatArray]] = []
        self.step: float | None = None
        tol = {"rtol": self.sim.rtol, "atol": self.sim.atol}
        self.jac: _JacobianCache | None = None
        self.make_solver: Callable[[float, float, float | None], Any]
        fast = self.fast
        if self.sim.method == "RADAU5" and fast is not None:  # the whole step compiled
            self.make_solver = lambda t0, tb, first: CompiledRadau(
                fast, t0, self.x, tb, first_step=first,
                held=self.held if self.planner_rate is not None else None, **tol,
            )  # fmt: skip
            return
        if self.sim.method == "RADAU5":  # ours: takes the stacked rows and the (B, 8) states
            from plant.integrate import StackedRadau

            self.make_solver = lambda t0, tb, first: StackedRadau(
                self.rhs_times, t0, self.x, tb, first_step=first, **tol
            )
            return
        import scipy.integrate as si

        method = getattr(si, self.sim.method)
        options: dict[str, Any] = dict(tol)
        if self.sim.method in _SOLVERS_WITH_JAC:
            self.jac = _JacobianCache(
                self.rhs_rows,
                self.batch,
                sparse=self.sim.method != "LSODA" and self.batch > _DENSE_BATCH,
            )
            options["jac"] = self.jac
        self.make_solver = lambda t0, tb, first: method(
            self.rhs, t0, self.x.reshape(-1), tb, first_step=first, **options
        )

    def rhs(self, t: float, y: FloatArray) -> FloatArray:
        """Flattened closed-loop derivative; stopped members are frozen."""
        return self.rhs_rows(t, y.reshape(self.batch, 8)).reshape(-1)

    def rhs_times(self, t: FloatArray, state: FloatArray) -> FloatArray:
        """Closed-loop derivative of rows ``state (R, B, 8)`` at times ``t (R, 1)``.

        Rows with a non-finite state get NaN derivatives; the others are evaluated as usual.
        """
        self.counter.calls += 1
        finite = np.isfinite(state)
        if finite.all():
            return self._rate(t, state)
        bad: BoolArray = ~np.all(finite, axis=-1)
        dx = self._rate(t, np.where(bad[..., None], 0.0, state))
        return np.where(bad[..., None], np.nan, dx)

    def rhs_rows(self, t: float | FloatArray, state: FloatArray) -> FloatArray:
        """Closed-loop derivative of states ``(..., B, 8)`` (rows evaluated together)."""
        self.counter.calls += 1
        if not np.isfinite(state).all():
            return np.full_like(state, np.nan)
        return self._rate(t, state)

    def _rate(self, t: float | FloatArray, state: FloatArray) -> FloatArray:
        if self.fast is not None:  # one member, not frozen while it runs
            held = self.held[0] if self.planner_rate is not None else None
            times = np.broadcast_to(np.asarray(t, dtype=float), state.shape[:-1])
            return self.fast.rates(times.reshape(-1), state, held).reshape(state.shape)
        f = self.held if self.planner_rate is not None else self.loop.forces(t, state)
        dx: FloatArray = self.loop.rate(t, state, f)
        if self.frozen.any():
            dx = np.where(self.frozen[:, None], 0.0, dx)
        return dx

    def record(self, times: FloatArray, states: FloatArray) -> None:
        """Hand output samples ``states (K, B, 8)`` at ``times (K,)`` to the monitor."""
        held = None
        if self.planner_rate is not None:
            held = np.broadcast_to(self.held, (len(times), *self.held.shape))
        self.observe(times, states, held)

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
                self.queue(self.outputs[self.next_output : self.next_output + 1], self.x[None])
                self.next_output += 1
            t0 = float(ta)
            while self.monitor.active.any() and t0 < tb - _TIME_TOL:
                t0 = self.solve(t0, float(tb), last=tb >= self.t_end - _TIME_TOL)
            self.flush()  # the held force changes at the next sample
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
        solver = self.make_solver(t0, tb, first)
        try:
            if isinstance(solver, CompiledRadau):
                return self._drive_compiled(solver, tb, last)
            return self._drive(solver, tb, last)
        finally:
            if isinstance(solver, CompiledRadau):  # its calls never pass through rhs_times
                self.counter.calls += solver.calls

    def _drive_compiled(self, solver: CompiledRadau, tb: float, last: bool) -> float:
        """:meth:`_drive` for the compiled solver of one member: many steps per call.

        The same decisions at the same points: the output samples each step covers, queued;
        a failed step or an absurd state reported as :meth:`_drive` reports it; the monitor
        consulted whenever a block of samples has been handed over (it cannot decide sooner).
        """
        while solver.status == "running":
            first = self.next_output
            stop, event, samples = solver.advance(
                self.outputs, first, tb, last=last, block=_RECORD_BLOCK,
                limits=plant.loop._STATE_LIMITS, tol=_TIME_TOL,
            )  # fmt: skip
            sizes = solver.last_step_sizes
            if sizes:
                self.step = max(sizes)
            if stop > first:
                self.next_output = stop
                self.queue(self.outputs[first:stop], samples[:, None, :].copy())
            y_now = solver.y.reshape(1, 8)
            if event == "failed":
                self.flush()
                if self.monitor.active[0]:
                    self.monitor.diverge(0, solver.t, y_now[0], f"RADAU5 failed: {solver.message}")
                return tb
            if event == "unhealthy":
                self.flush()
                self.monitor.diverge(0, solver.t, y_now[0])
                return tb
            if not self.monitor.active.any():
                return tb
        self.x = solver.y.reshape(1, 8).copy()
        return tb

    def _drive(self, solver: Any, tb: float, last: bool) -> float:
        """Step ``solver`` towards ``tb``: the body of :meth:`solve`."""
        sizes: list[float] = []
        while solver.status == "running":
            solver.step()
            y_now = solver.y.reshape(self.batch, 8)
            if solver.status == "failed":
                self.flush()
                for b in np.flatnonzero(self.monitor.active):
                    reason = f"{self.sim.method} failed: {solver.message}"
                    self.monitor.diverge(int(b), solver.t, y_now[b], reason)
                return tb
            sizes.append(solver.step_size)
            self.step = max(sizes[-2:])
            self.emit(solver, tb, last)
            bad = ~self.frozen & ~_healthy(y_now)
            if bad.any():
                self.flush()
            for b in np.flatnonzero(bad & self.monitor.active):
                self.monitor.diverge(int(b), solver.t, y_now[b])
            if not self.monitor.active.any():
                return tb
            if bad.any():  # freeze the diverged at their last recorded state and restart
                self.x = y_now.copy()
                states = self.monitor.states
                self.x[bad] = states[-1][bad] if states else self.x0[bad]
                self.frozen |= bad
                return float(solver.t)
        self.x = solver.y.reshape(self.batch, 8).copy()
        return tb

    def emit(self, solver: Any, tb: float, last: bool) -> None:
        """Record the output samples the last step covered (dense output between steps)."""
        outputs, first = self.outputs, self.next_output
        stop = first
        while (
            stop < len(outputs)
            and outputs[stop] <= solver.t + _TIME_TOL
            and (outputs[stop] < tb - _TIME_TOL or last)
        ):
            stop += 1
        if stop == first:
            return
        times = outputs[first:stop]
        at_step = np.abs(times - solver.t) <= _TIME_TOL
        states = np.empty((len(times), self.batch, 8))
        if not at_step.all():
            dense = solver.dense_output()
            states[~at_step] = np.asarray(dense(times[~at_step])).T.reshape(-1, self.batch, 8)
        states[at_step] = solver.y.reshape(self.batch, 8)
        self.next_output = stop
        self.queue(times, states)

    def queue(self, times: FloatArray, states: FloatArray) -> None:
        """Record output samples in blocks of :data:`_RECORD_BLOCK` (sensed in one call).

        The solver runs at most one block past a stop before the monitor sees it: a few dozen
        milliseconds of simulated time whose samples are not recorded.
        """
        self.pending.append((times, states))
        if sum(len(t) for t, _ in self.pending) >= _RECORD_BLOCK:
            self.flush()

    def flush(self) -> None:
        """Hand the queued output samples to the monitor."""
        if self.pending:
            times = np.concatenate([t for t, _ in self.pending])
            states = np.concatenate([x for _, x in self.pending])
            self.pending = []
            self.record(times, states)


class _MemberRun(_Run):
    """The continuous mode on per-member steps (:class:`plant.integrate.MemberRosenbrock`).

    Each member has its own time and step size; every right-hand-side call evaluates all of them.
    Output samples are interpolated into a ring of :data:`_RING` slots as each member passes
    them, and handed to the monitor (sensed in one call) once every running member has passed
    them; no member steps past the last free slot, so none runs far ahead of the slowest.
    """

    def _setup(self, x0: FloatArray) -> None:
        from plant.integrate import MemberRosenbrock

        b = self.batch
        self.samples = np.full((_RING, b, 8), np.nan)
        self.held_at = np.zeros((_RING, b, 2))
        self.filled = np.zeros(b, dtype=np.intp)  # outputs interpolated so far, per member
        self.recorded = 0  # outputs handed to the monitor
        self.failed: dict[int, tuple[float, FloatArray, str]] = {}
        self.period = math.inf if self.planner_rate is None else 1.0 / self.planner_rate
        self.held = np.zeros((b, 2))
        self.next_sample = np.full(b, self.period)
        if self.planner_rate is not None:
            self.held = self.loop.forces(0.0, x0)
        # copies of one plant with a planner sensed at every call: the compiled right-hand side
        self.fast_rows = compiled_loop(self.loop) if self.planner_rate is None else None
        self.ros = MemberRosenbrock(self.rhs, 0.0, x0, rtol=self.sim.rtol, atol=self.sim.atol)
        self.samples[0], self.held_at[0] = x0, self.held
        self.filled[:] = 1

    def rhs(self, t: FloatArray, y: FloatArray) -> FloatArray:
        """Closed-loop derivative of rows ``y (R, B, 8)`` at times ``t (R, B)``."""
        self.counter.calls += 1
        if self.fast_rows is not None:  # rows with a non-finite entry get NaN there too
            times = np.broadcast_to(t, y.shape[:-1]).reshape(-1)
            return self.fast_rows.rates(times, y).reshape(y.shape)
        bad: BoolArray = ~np.all(np.isfinite(y), axis=-1)
        if bad.any():
            y = np.where(bad[..., None], 0.0, y)
        f = self.held if self.planner_rate is not None else self.loop.forces(t, y)
        dx: FloatArray = self.loop.rate(t, y, f)
        if bad.any():
            dx[bad] = np.nan
        return dx

    def run(self) -> None:
        """Integrate every member to the end, or until it stops."""
        ros, outputs = self.ros, self.outputs
        while True:
            last_slot = outputs[min(self.recorded + _RING - 1, len(outputs) - 1)]
            bound = np.minimum(np.minimum(self.next_sample, self.t_end), last_slot)
            running = self.monitor.active & (ros.t < bound - _TIME_TOL)
            running[list(self.failed)] = False
            if not running.any():
                if not self.flush(final=True):
                    break
                continue
            accept = ros.step(bound, running)
            for b in np.flatnonzero(running & ros.stalled):
                self.failed[int(b)] = (float(ros.t[b]), ros.y[b].copy(), "step size underflow")
            if accept.any():
                healthy = _healthy(ros.y)
                for b in np.flatnonzero(accept & ~healthy):
                    self.failed[int(b)] = (float(ros.t[b]), ros.y[b].copy(), "")
                self.fill(accept & healthy)
                if self.planner_rate is not None:
                    self.resample(accept & healthy)
            self.flush(final=False)
        for member, (t, x, reason) in sorted(self.failed.items()):
            self.monitor.diverge(member, t, x, f"RODAS4: {reason}" if reason else "")

    def fill(self, members: BoolArray) -> None:
        """Interpolate the output samples the members' last steps passed."""
        ros, outputs = self.ros, self.outputs
        last = np.searchsorted(outputs, ros.t + _TIME_TOL, side="right")
        count = np.where(members, last - self.filled, 0)
        for j in range(int(count.max(initial=0))):
            m = np.flatnonzero(count > j)
            k = self.filled[m] + j
            states = ros.interpolate(m, outputs[k])
            exact = np.abs(outputs[k] - ros.t[m]) <= _TIME_TOL
            states[exact] = ros.y[m[exact]]
            self.samples[k % _RING, m] = states
            self.held_at[k % _RING, m] = self.held[m]
        self.filled = np.where(members, last, self.filled)

    def resample(self, members: BoolArray) -> None:
        """New held planner forces for the members that reached a planner sample."""
        ros = self.ros
        hit = members & (np.abs(ros.t - self.next_sample) <= _TIME_TOL)
        if not hit.any():
            return
        fresh = self.loop.forces(ros.t, ros.y)
        self.held = np.where(hit[:, None], fresh, self.held)
        self.next_sample = np.where(hit, self.next_sample + self.period, self.next_sample)
        # a sample at the planner instant sees the new force, as in the restarted solver
        k = self.filled - 1
        at = hit & (np.abs(self.outputs[k] - ros.t) <= _TIME_TOL)
        self.held_at[k[at] % _RING, np.flatnonzero(at)] = self.held[at]
        ros.relinearise()

    def _complete(self) -> int:
        """Outputs that every member still running has passed (and that someone needs)."""
        need = self.monitor.active.copy()
        failed = list(self.failed)
        need[failed] = False
        if need.any():
            return int(self.filled[need].min())
        # only members that failed are left: their samples up to the failure
        return max([self.recorded, *(int(self.filled[b]) for b in failed)])

    def flush(self, *, final: bool) -> bool:
        """Hand the completed output samples to the monitor; whether any were handed."""
        complete = min(self._complete(), len(self.outputs))
        first = self.recorded
        if complete <= first or (not final and complete - first < _RECORD_BLOCK):
            return False
        for k0 in range(first, complete, _RING // 2):
            k1 = min(k0 + _RING // 2, complete)
            self.record(np.arange(k0, k1))
        return True

    def record(self, ks: np.ndarray) -> None:
        """Hand the samples ``ks`` to the monitor in order."""
        held = self.held_at[ks % _RING] if self.planner_rate is not None else None
        self.observe(self.outputs[ks], self.samples[ks % _RING], held)
        self.recorded = int(ks[-1]) + 1

    def before_sample(self, t: float) -> None:
        """Report the failures that happened before the sample at ``t``."""
        for b, (t_fail, x, reason) in list(self.failed.items()):
            if t_fail < t - _TIME_TOL:
                self.monitor.diverge(b, t_fail, x, f"RODAS4: {reason}" if reason else "")
                del self.failed[b]
