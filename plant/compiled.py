"""The closed loop of one run, compiled: the same model, one machine-code call per step.

At one batch member a right-hand-side call of the numpy closed loop is ~200 numpy operations on
arrays of a few numbers, each costing a microsecond or two of dispatch: ~0.4 ms per call,
whatever the arithmetic. For a single run of the configurations the paper studies (the fuzzy
planner with the robust controller, any obstacles; also the ``attraction_only`` and
``torque_only`` baselines), :mod:`plant._jit` holds the closed loop and RADAU5 as numba kernels
that follow the numpy code operation by operation; the simulator uses them when it can
(:func:`compiled_loop`) and the numpy path otherwise. Both give the same results to rounding
(the tests compare them), the compiled one in a few microseconds per call.

When numba is not installed, or ``FUZZYRLED_JIT=0`` is set in the environment, every run takes
the numpy path. The kernels are compiled on first use and cached on disk by numba (the first
run after an install or an update pays ~25 s once; :func:`compile_note` tells when).
"""

from __future__ import annotations

import functools
import importlib.util
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from fuzzyrled._types import FloatArray, IntArray

if TYPE_CHECKING:
    from plant.loop import ClosedLoop
    from plant.scenario import Scenario

__all__ = [
    "CompiledLoop",
    "CompiledRadau",
    "compile_note",
    "compiled_loop",
    "jit_enabled",
    "kernels_cached",
    "unsupported",
]

ENV_VAR = "FUZZYRLED_JIT"
"""Set to ``0`` to keep every run on the numpy path."""


_KINDS = {"paper": 0.0, "attraction_only": 1.0, "torque_only": 2.0}
"""Controller kinds the kernels cover, as ``plant._jit``'s ``KIND_*`` codes."""


def jit_enabled() -> bool:
    """Whether compiled runs are possible here: numba imports and is not switched off."""
    if os.environ.get(ENV_VAR, "1").strip().lower() in ("0", "false", "no", "off"):
        return False
    return _numba_imports()


@functools.cache
def _numba_imports() -> bool:
    """Whether numba and the kernels import.

    Not when numba is missing, does not support this numpy, or finds no place to cache the
    kernels (a read-only install and no writable user cache folder): then every run takes the
    numpy path.
    """
    if importlib.util.find_spec("numba") is None:
        return False
    try:
        import plant._jit  # noqa: F401
    except Exception:  # noqa: BLE001 - any failure to import means: run on numpy
        return False
    return True


def unsupported(loop: ClosedLoop) -> str | None:
    """Why ``loop`` cannot run compiled, or None when it can.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> from plant.simulate import ClosedLoop
    >>> print(unsupported(ClosedLoop.from_scenario(Scenario(name="x"))))
    None
    >>> s = Scenario(name="x", controller={"kind": "apf"})
    >>> unsupported(ClosedLoop.from_scenario(s))
    "controller kind 'apf'"
    """
    from plant.planner import FuzzyPlanner

    if loop.members is not None:
        return "batch members"
    if loop.kind not in _KINDS:
        return f"controller kind {loop.kind!r}"
    if loop.gains.tracking is not None:
        return "tracking gains"
    planner = loop.planner
    if not isinstance(planner, FuzzyPlanner) or any(
        lean is None for lean in planner._lean  # type: ignore[attr-defined]
    ):
        return "a ruleset without a factorised kernel"
    return None


def _array(values: Any) -> FloatArray:
    out: FloatArray = np.ascontiguousarray(values, dtype=np.float64)
    return out


def _pair(x: Any) -> list[float]:
    return [float(v) for v in np.broadcast_to(np.asarray(x, dtype=float), (2,))]


def _fuzzy_part(lean: Any, f_max: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(meta, rows, cols, cells)`` of one joint's factorised kernel (see :mod:`plant._jit`)."""
    from plant import _jit as j

    kernel, o = lean.kernel, lean.output
    few = kernel.table.few
    meta = np.zeros(j.F_SIZE)
    meta[j.F_D_IS_ROW] = 1.0 if lean.d_is_row else 0.0
    clamp_r, clamp_c = kernel.clamp
    if clamp_r is not None:
        meta[j.F_HAS_CLAMP_R] = 1.0
        meta[j.F_CLAMP_R], meta[j.F_CLAMP_R_HI] = clamp_r
    if clamp_c is not None:
        meta[j.F_HAS_CLAMP_C] = 1.0
        meta[j.F_CLAMP_C], meta[j.F_CLAMP_C_HI] = clamp_c
    meta[j.F_FILL] = kernel.fill[o]
    clip = kernel.clip[o]
    if clip is not None:
        meta[j.F_HAS_CLIP] = 1.0
        meta[j.F_CLIP_LO], meta[j.F_CLIP_HI] = clip
    meta[j.F_DEN_BILINEAR] = 1.0 if few.den_bilinear[o] else 0.0
    meta[j.F_AVERAGE] = 1.0 if few.average[o] else 0.0
    meta[j.F_FMAX] = f_max
    meta[j.F_NCOLS] = few.n_cols
    return meta, _array(few.rows), _array(few.cols), _array(kernel.table.packed[o].T)


def _obstacles(loop: ClosedLoop) -> FloatArray:
    """The obstacles as rows ``(n, O_SIZE)`` in the loop's order (see :mod:`plant._jit`).

    The numbers are the numpy sonar's own: its packed arrays (``plant.sensing._pack``, reference
    points already ``+ 0.0``), and each box's cos and sin as ``_box_core`` takes them (numpy's
    cos and sin of the boxes' angles, which libm's may miss by an ulp).
    """
    from plant import _jit as j
    from plant.sensing import _pack

    packed = _pack(loop.obstacles)
    every = packed.everything
    obs = np.zeros((len(loop.obstacles), j.O_SIZE))
    obs[:, [j.O_RX, j.O_RY]] = every.ref
    obs[:, [j.O_VX, j.O_VY]] = every.velocity
    obs[:, j.O_APPEAR] = every.appear_at
    obs[:, j.O_INFL] = every.inflation
    obs[:, [j.O_EX, j.O_EY]] = every.extent
    obs[:, j.O_KIND] = j.K_DISC
    obs[:, j.O_COS] = 1.0
    for group, kind in ((packed.segments, j.K_SEGMENT), (packed.boxes, j.K_BOX)):
        if group is not None:
            obs[group.index, j.O_KIND] = kind
    if packed.boxes is not None:
        obs[packed.boxes.index, j.O_COS] = np.cos(packed.boxes.angle)
        obs[packed.boxes.index, j.O_SIN] = np.sin(packed.boxes.angle)
    return obs


def _parameters(loop: ClosedLoop) -> tuple[FloatArray, ...]:
    """The loop's constants laid out as :mod:`plant._jit` reads them."""
    from plant import _jit as j

    geo = _array([
        loop.arm.lengths[0], loop.arm.lengths[1], loop.half_width, loop.sonar_range,
        1.0 if loop.sweep else 0.0, len(loop.obstacles),
    ])  # fmt: skip
    obs = _obstacles(loop)
    planner = loop.planner
    lean = planner._lean  # type: ignore[attr-defined]
    joint1 = _fuzzy_part(lean[0], planner.f_max[0])
    joint2 = _fuzzy_part(lean[1], planner.f_max[1])

    gains, nominal = loop.gains, loop.nominal
    kd, kp, rho1, _ = gains._arrays
    nm, na = nominal.motors, nominal.arm
    ctl = np.zeros(j.C_SIZE)
    for index, values in (
        (j.C_KD, kd), (j.C_K1, nm.torque_constant), (j.C_RHO1, rho1), (j.C_R, nm.resistance),
        (j.C_L, nm.inductance), (j.C_EMF, nm.emf_constant), (j.C_KP, kp),
        (j.C_G, (na.coefficients.g1, na.coefficients.g2)), (j.C_VISC, na.viscous), (j.C_COUL, na.coulomb),
        (j.C_GOAL, loop.q_goal),
    ):  # fmt: skip
        ctl[index : index + 2] = _pair(values)
    ctl[j.C_EPS1], ctl[j.C_RHO2], ctl[j.C_EPS2] = gains.eps1, gains.rho2, gains.eps2
    ctl[j.C_FILTER] = gains.id_filter
    ctl[j.C_COUPLING] = 1.0 if gains.coupling else 0.0
    ctl[j.C_ILIM] = math.inf if nm.current_limit is None else float(nm.current_limit)
    ctl[j.C_ULIM] = math.inf if nm.voltage_limit is None else float(nm.voltage_limit)
    ctl[j.C_VCOUL] = na.coulomb_velocity
    ctl[j.C_KIND] = _KINDS[loop.kind]

    arm, motors, dist = loop.arm, loop.motors, loop.disturbance
    plant = np.zeros(j.P_SIZE)
    for index, values in (
        (j.P_KT, motors.torque_constant), (j.P_EMF, motors.emf_constant),
        (j.P_R, motors.resistance), (j.P_L, motors.inductance), (j.P_VISC, arm.viscous),
        (j.P_COUL, arm.coulomb), (j.P_TAU_A, dist.torque_amplitude),
        (j.P_TAU_F, dist.torque_frequency), (j.P_U_A, dist.voltage_amplitude),
        (j.P_U_F, dist.voltage_frequency),
    ):  # fmt: skip
        plant[index : index + 2] = _pair(values)
    k = arm.coefficients
    plant[j.P_ALPHA], plant[j.P_BETA], plant[j.P_DELTA] = k.alpha, k.beta, k.delta
    plant[j.P_G1], plant[j.P_G2], plant[j.P_VCOUL] = k.g1, k.g2, arm.coulomb_velocity
    return (geo, _array(obs), *joint1, *joint2, ctl, plant)


def _held(held: npt.ArrayLike | None) -> FloatArray:
    """The held force as the kernels take it: a fresh writable (2,) array, NaN for none.

    (numba compiles a separate version for read-only arrays: every array handed to a kernel
    is writable and C-contiguous, so one compiled version serves all calls.)
    """
    if held is None:
        return np.full(2, np.nan)
    return np.array(held, dtype=np.float64).reshape(2)


def _writable(x: npt.ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    out: FloatArray = np.require(np.asarray(x, dtype=np.float64), requirements=["C", "W"])
    return out.reshape(shape)


@dataclass(frozen=True, eq=False)
class CompiledLoop:
    """A :class:`~plant.loop.ClosedLoop` of one member as the arrays the kernels read.

    Build it with :func:`compiled_loop` (None when the loop does not qualify or numba is off).

    Attributes
    ----------
    params : tuple of ndarray
        The constants, laid out as :mod:`plant._jit` documents.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> from plant.simulate import ClosedLoop
    >>> loop = ClosedLoop.from_scenario(Scenario(name="x"))
    >>> fast = compiled_loop(loop)
    >>> x = np.array([[1.6, 0.1, 0.0, 0.0, 1.0, 0.5, 1.0, 0.5]])
    >>> numpy_path = loop.rate(0.0, x, loop.forces(0.0, x))
    >>> fast is None or bool(np.array_equal(fast.rates(0.0, x), numpy_path))
    True
    """

    params: tuple[FloatArray, ...]

    def rates(
        self, t: npt.ArrayLike, x: npt.ArrayLike, held: npt.ArrayLike | None = None
    ) -> FloatArray:
        """Closed-loop derivatives ``(R, 8)`` of states ``x (R, 8)`` at times ``t`` (R or scalar).

        ``held (2,)`` is the planner's force when it is sampled (None: sensed at every row).
        """
        from plant import _jit

        rows = _writable(x, (-1, 8))
        times = np.broadcast_to(np.asarray(t, dtype=float), rows.shape[:1]).copy()
        out = np.empty_like(rows)
        _jit.rates(self.params, _held(held), times, rows, out)
        return out

    def observe(
        self, t: FloatArray, x: FloatArray, held: npt.ArrayLike | None = None
    ) -> tuple[FloatArray, IntArray, FloatArray, FloatArray]:
        """``(d (K, 2), nearest (K, 2), clearance (K,), forces (K, 2))`` at samples ``x (K, 8)``."""
        from plant import _jit

        states = _writable(x, (-1, 8))
        k = states.shape[0]
        times = np.broadcast_to(np.asarray(t, dtype=float), (k,)).copy()
        d, force = np.empty((k, 2)), np.empty((k, 2))
        nearest, clearance = np.empty((k, 2), dtype=np.intp), np.empty(k)
        _jit.observe(self.params, _held(held), times, states, d, nearest, clearance, force)
        return d, nearest, clearance, force


_EVENTS = ("block", "finished", "failed", "unhealthy")


def kernels_cached() -> bool:
    """Whether numba's disk cache holds the kernels of a compiled run for this source.

    False after an install or an update of :mod:`plant._jit`: the next compiled run compiles
    them first (~25 s here), then they are cached. True when it cannot be told (numba's cache
    layout is not public API).
    """
    from plant import _jit

    try:
        kernels: tuple[Any, ...] = (_jit.linearise, _jit.advance, _jit.observe)
        return all(bool(kernel._cache._cache_file._load_index()) for kernel in kernels)
    except Exception:  # noqa: BLE001 - a numba whose cache looks otherwise: do not guess
        return True


def compile_note(scenario: Scenario) -> str | None:
    """A line for the user when running ``scenario`` will compile the kernels first, else None.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> compile_note(Scenario(name="x", controller={"kind": "apf"})) is None  # numpy path
    True
    """
    from plant.loop import ClosedLoop

    if scenario.controller.rate is not None:
        return None
    if compiled_loop(ClosedLoop.from_scenario(scenario)) is None or kernels_cached():
        return None
    return (
        "compiling the simulator's kernels first: once after an install or an update "
        "(about 25 s), then they are cached"
    )


def compiled_loop(loop: ClosedLoop) -> CompiledLoop | None:
    """The compiled form of ``loop``, or None (numba off or missing, or :func:`unsupported`)."""
    if unsupported(loop) is not None or not jit_enabled():  # numba imported only if needed
        return None
    return CompiledLoop(_parameters(loop))


class CompiledRadau:
    """:class:`plant.integrate.StackedRadau` for one member of a :class:`CompiledLoop`.

    The same scheme, step-size control and cost model (stacked stages, one stacked Jacobian
    call), each step one call of :func:`plant._jit.step`. The interface is StackedRadau's:
    :meth:`step`, ``t``, ``y`` (``(8,)``), ``status``, ``message``, ``step_size``, ``calls``,
    :meth:`dense_output`.

    Parameters
    ----------
    loop : CompiledLoop
    t0, t_bound : float
        Start and end [s].
    y0 : ndarray, shape (1, 8)
    rtol, atol : float
    first_step : float, optional
    held : array_like, shape (2,), optional
        The planner's force when it is sampled (None: sensed at every evaluation).
    """

    def __init__(
        self,
        loop: CompiledLoop,
        t0: float,
        y0: FloatArray,
        t_bound: float,
        *,
        rtol: float,
        atol: float,
        first_step: float | None = None,
        held: npt.ArrayLike | None = None,
    ) -> None:
        from plant import _jit as j

        self._j = j
        self._params = loop.params
        self._held = _held(held)
        self._y = np.array(y0, dtype=np.float64).reshape(8)
        n = self._y.shape[0]
        st = np.zeros(j.S_SIZE)
        st[j.S_T], st[j.S_TB] = float(t0), float(t_bound)
        st[j.S_HOLD] = st[j.S_ERROLD] = st[j.S_INVH] = math.nan
        st[j.S_RTOL], st[j.S_ATOL] = float(rtol), float(atol)
        st[j.S_NTOL] = max(10 * np.finfo(float).eps / float(rtol), min(0.03, float(rtol) ** 0.5))
        self._st = st
        self._f = np.zeros(n)
        self._jac = np.zeros((n, n))
        self._big_inv = np.zeros((3 * n, 3 * n))
        self._real_inv = np.zeros((n, n))
        self._q = np.zeros((3, n))
        self._y_old = self._y.copy()
        j.linearise(self._params, self._held, st, self._y, self._f, self._jac)
        st[j.S_H] = min(1e-5 if first_step is None else float(first_step), t_bound - t0)
        st[j.S_TOLD] = float(t0)
        self.message = ""
        self._samples: FloatArray | None = None
        self._work: tuple[FloatArray, FloatArray, FloatArray] | None = None
        self._info = np.full(8, np.nan)

    @property
    def t(self) -> float:
        """Current time [s]."""
        return float(self._st[self._j.S_T])

    @property
    def y(self) -> FloatArray:
        """Current state ``(8,)`` (a view: copy it to keep it)."""
        return self._y

    @property
    def calls(self) -> int:
        """Right-hand-side calls so far (a stacked call counts once)."""
        return int(self._st[self._j.S_CALLS])

    @property
    def step_size(self) -> float | None:
        """Size of the last accepted step [s] (None before the first)."""
        return None if self._st[self._j.S_HASQ] == 0.0 else float(self._st[self._j.S_STEP])

    @property
    def status(self) -> str:
        """``"running"``, ``"finished"`` or ``"failed"``."""
        code = self._st[self._j.S_STATUS]
        return "running" if code == 0.0 else "finished" if code == 1.0 else "failed"

    def step(self) -> None:
        """Advance by one accepted step (or set ``status`` to ``"failed"``)."""
        j = self._j
        j.step(
            self._params, self._held, self._st, self._y, self._f, self._jac, self._big_inv,
            self._real_inv, self._q, self._y_old,
        )  # fmt: skip
        if self._st[j.S_STATUS] == j.STATUS_FAILED:
            self.message = f"step size {self._st[j.S_STEP]:.3g} s below round-off"

    def advance(
        self,
        outputs: FloatArray,
        first: int,
        tb: float,
        *,
        last: bool,
        block: int,
        limits: FloatArray,
        tol: float,
    ) -> tuple[int, str, FloatArray]:
        """Step until ``block`` new output samples are covered, or the end, or trouble.

        Many steps in one call (:func:`plant._jit.advance`): output ``k >= first`` of
        ``outputs (M,)`` is sampled from the step that covers it (up to ``tb``, which is
        included only when ``last``).

        Returns
        -------
        stop : int
            One past the last output sampled.
        event : {"block", "finished", "failed", "unhealthy"}
            Why it returned ("unhealthy": the state left ``±limits (8,)`` or is not finite).
        samples : ndarray, shape (stop - first, 8)
            The sampled states (a view, valid until the next call).
        """
        j = self._j
        if self._samples is None or self._samples.shape[0] != outputs.shape[0]:
            self._samples = np.empty((outputs.shape[0], 8))
            self._work = (_writable(limits, (8,)), _writable(outputs, (-1,)), self._samples)
        info = self._info
        info[3], info[4], info[5], info[6], info[7] = first, tb, float(last), block, tol
        j.advance(
            self._params, self._held, self._st, self._y, self._f, self._jac, self._big_inv,
            self._real_inv, self._q, self._y_old, self._work, info,
        )  # fmt: skip
        if self._st[j.S_STATUS] == j.STATUS_FAILED:
            self.message = f"step size {self._st[j.S_STEP]:.3g} s below round-off"
        stop = int(info[3])
        return stop, _EVENTS[int(info[0])], self._samples[first:stop]

    @property
    def last_step_sizes(self) -> tuple[float, ...]:
        """The sizes of the last two accepted steps of :meth:`advance` (fewer at the start)."""
        return tuple(float(h) for h in self._info[1:3] if h == h)

    def dense_output(self) -> Callable[[npt.ArrayLike], FloatArray]:
        """The last step's collocation polynomial: ``sol(t)`` of shape (8,) or (8, K)."""
        j, st = self._j, self._st
        if st[j.S_HASQ] == 0.0:
            raise RuntimeError("no step taken yet")
        q, y_old = self._q.copy(), self._y_old.copy()
        t_old, h = float(st[j.S_TOLD]), float(st[j.S_HOLD])

        def sol(t: npt.ArrayLike) -> FloatArray:
            tt = np.asarray(t, dtype=float)
            times = np.ascontiguousarray(tt.reshape(-1))
            out = np.empty((times.shape[0], y_old.shape[0]))
            j.dense(q, t_old, h, y_old, times, out)
            result: FloatArray = out[0] if tt.ndim == 0 else out.T
            return result

        return sol
