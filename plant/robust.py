"""The robust two-step controller of the RLED arm: a desired current, then a voltage.

Eqs. 18–27 of Wei, Mbede & Huang, in the notation of DESIGN.md §3. With ``K_1 = N K_T`` (nominal,
diagonal) and hats for what the controller believes (:class:`NominalModel`)::

    a     = −q̇ + Λ (q_d − q)            (Λ = 0 unless ``RobustGains.tracking`` is set)
    q̇_r   = a + q̇ = Λ (q_d − q),   q̈_r = −Λ q̇
    f̂_1   = M̂ q̈_r + Ĉ(q, q̇) q̇_r + Ĝ + F̂(q̇)          (= Ĝ + F̂(q̇) without tracking)
    I_d   = K_1⁻¹ (f̂_1 + K_D a + F_art + γ_1),        γ_1 = robust_term(a, ρ_1, ε_1)
    η     = I_d − I
    u_e   = R̂ I + L̂ İ_d + N K̂_e q̇ + K_P η + γ_2 [+ K_1ᵀ a],   γ_2 = robust_term(η, ρ_2, ε_2)

``İ_d`` comes from a first-order filter ``ż = (I_d − z)/τ_f``, ``İ_d := ż`` (the filter state
``z`` is part of the closed-loop state); ``[+ K_1ᵀ a]`` is the optional coupling term.

Lyapunov function ``V = ½ aᵀ M a + ½ ηᵀ L η``. Along the closed loop, with an exact model, the
coupling term on and İ_d exact (no filter lag)::

    V̇ = −aᵀ K_D a − ηᵀ K_P η − aᵀ γ_1 − ηᵀ γ_2 − aᵀ F_art + aᵀ Δ_1 + ηᵀ u_d

where ``Δ_1 = f_1 − f̂_1 + τ_d`` is the mechanical uncertainty (``M ȧ + C a = −K_D a − F_art −
γ_1 + K_1 η + Δ_1``; the ``Ṁ − 2C`` skew symmetry removes ``C``). Whenever the uncertainty lies in
the ellipsoid ``‖Δ_1 / ρ_1‖ ≤ 1`` the robust term gives ``aᵀ Δ_1 − aᵀ γ_1 < ε_1`` (see
:func:`robust_term`), hence ``V̇ ≤ −aᵀ K_D a − ηᵀ K_P η − aᵀ F_art + ε_1 + …``
(:func:`plant.analysis.lyapunov` evaluates V).

The arithmetic is the kernels' (:mod:`plant.kernels.control`, the simulator's controller): the
functions here convert their arguments at the boundary and call
:func:`plant.kernels.batch.control` over the rows.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import numpy.typing as npt

from fuzzyrled.errors import InputError, Issue
from fuzzyrled.types import FloatArray
from plant.arm import (
    TwoLinkArm,
    _pair_issues,
    _scalar_issues,
    as_joint_array,
    check_parameters,
    joint_rows,
)
from plant.motor import Motors
from plant.params import ControllerRecord, controller_record

__all__ = [
    "ControlOutput",
    "NominalModel",
    "RobustController",
    "RobustGains",
    "control",
    "robust_term",
]


@dataclass(frozen=True)
class RobustGains:
    """Gains of the robust controller (ours: the paper publishes none).

    Parameters
    ----------
    kd : tuple of float
        ``K_D`` [N m s/rad], positive.
    kp : tuple of float
        ``K_P`` [V/A], positive.
    rho1 : tuple of float
        ``ρ_1``, per-joint bound of the mechanical uncertainty [N m] (ellipsoidal, see
        :func:`robust_term`), non-negative.
    rho2 : float
        ``ρ_2``, bound of the electrical uncertainty [V], non-negative.
    eps1, eps2 : float
        ``ε_1`` [N m s/rad · rad/s = N m], ``ε_2`` [V]: boundary-layer widths, positive.
    tracking : tuple of float or None
        ``Λ`` [1/s]: ``a = −q̇ + Λ (q_d − q)`` when set; off (``a = −q̇``) by default, the goal
        being reached through the fuzzy force.
    coupling : bool
        Add ``K_1ᵀ a`` to ``u_e`` (cancels the cross term of the Lyapunov derivative).
    id_filter : float
        Time constant ``τ_f`` of the filter giving ``İ_d`` [s], positive.

    Examples
    --------
    >>> RobustGains(tracking=(2.0, 2.0)).tracking
    (2.0, 2.0)
    """

    kd: tuple[float, float] = (20.0, 10.0)
    kp: tuple[float, float] = (20.0, 20.0)
    rho1: tuple[float, float] = (10.0, 10.0)
    rho2: float = 3.0
    eps1: float = 0.5
    eps2: float = 0.5
    tracking: tuple[float, float] | None = None
    coupling: bool = True
    id_filter: float = 2e-3

    def __post_init__(self) -> None:
        issues = _pair_issues("kd", self.kd, positive=True)
        issues += _pair_issues("kp", self.kp, positive=True)
        issues += _pair_issues("rho1", self.rho1, positive=False)
        issues += _scalar_issues("rho2", self.rho2, positive=False)
        issues += _scalar_issues("eps1", self.eps1, positive=True)
        issues += _scalar_issues("eps2", self.eps2, positive=True)
        issues += _pair_issues("tracking", self.tracking, positive=False, optional=True)
        issues += _scalar_issues("id_filter", self.id_filter, positive=True)
        if not isinstance(self.coupling, bool):
            issues.append(
                Issue(f"expected true or false, got {self.coupling!r}", ("coupling",))
            )
        check_parameters(issues)


@dataclass(frozen=True)
class NominalModel:
    """What the controller believes about the plant.

    Parameters
    ----------
    arm : TwoLinkArm
        Nominal arm (typically without the unknown payload, masses off by some per cent).
    motors : Motors
        Nominal motors (``R``, ``L``, ``K_e`` off by some per cent); its ``voltage_limit`` and
        ``current_limit`` are the limits the controller applies.

    Examples
    --------
    >>> nominal = NominalModel.from_plant(TwoLinkArm(payload=1.0), Motors(), mass_factor=0.5)
    >>> nominal.arm.masses, nominal.arm.payload
    ((0.4, 1.15), 0.0)
    """

    arm: TwoLinkArm
    motors: Motors

    @classmethod
    def from_plant(
        cls,
        arm: TwoLinkArm,
        motors: Motors,
        *,
        mass_factor: float = 1.0,
        payload: float = 0.0,
        friction_factor: float = 1.0,
        resistance: float = 1.0,
        inductance: float = 1.0,
        ke: float = 1.0,
        kt: float = 1.0,
    ) -> NominalModel:
        """Build a nominal model from the true plant by scaling its parameters.

        Parameters
        ----------
        arm, motors
            The true plant.
        mass_factor : float
            Factor on link masses and inertias [-].
        payload : float
            Payload the controller assumes [kg] (replaces the true one; 0 = unknown payload).
        friction_factor : float
            Factor on viscous and Coulomb friction [-].
        resistance, inductance, ke, kt : float
            Factors on the motor constants [-] (see :meth:`Motors.scaled`).

        Returns
        -------
        NominalModel

        Examples
        --------
        >>> NominalModel.from_plant(TwoLinkArm(), Motors(), resistance=2.0).motors.resistance
        (3.2, 3.2)
        """
        masses = (arm.masses[0] * mass_factor, arm.masses[1] * mass_factor)
        inertias = (
            None
            if arm.inertias is None
            else (arm.inertias[0] * mass_factor, arm.inertias[1] * mass_factor)
        )
        nominal_arm = replace(
            arm,
            masses=masses,
            inertias=inertias,
            payload=payload,
            viscous=(arm.viscous[0] * friction_factor, arm.viscous[1] * friction_factor),
            coulomb=(arm.coulomb[0] * friction_factor, arm.coulomb[1] * friction_factor),
        )
        nominal_motors = motors.scaled(resistance=resistance, inductance=inductance, ke=ke, kt=kt)
        return cls(arm=nominal_arm, motors=nominal_motors)


def robust_term(x: npt.ArrayLike, rho: npt.ArrayLike, eps: float) -> FloatArray:
    """Smooth robust term ``γ = ρ² x / (‖ρ x‖ + ε)`` (products per component).

    For a scalar ``ρ`` this is the paper's ``x ρ² / (‖x‖ ρ + ε)``. With a per-joint ``ρ`` it is
    the same construction for the ellipsoidal uncertainty set ``‖Δ / ρ‖ ≤ 1``: with
    ``w = ρ x``, ``xᵀ γ = ‖w‖² / (‖w‖ + ε) ≥ 0`` and ``xᵀ Δ ≤ ‖w‖``, so
    ``xᵀ Δ − xᵀ γ ≤ ε ‖w‖ / (‖w‖ + ε) < ε``. Its size is bounded:
    ``‖γ‖ ≤ max ρ · ‖w‖ / (‖w‖ + ε) < max ρ`` (equality for scalar ``ρ``); γ is smooth, 0 at 0.
    The kernel :func:`plant.kernels.control.robust_term`, the controller's.

    Parameters
    ----------
    x : array_like, shape (..., 2)
        The error it acts on (``a`` [rad/s] or ``η`` [A]); the norm runs over the last axis.
    rho : array_like, scalar or shape (2,)
        Uncertainty bound (per component), non-negative [units of the result].
    eps : float
        Boundary-layer width, positive [units of the result].

    Returns
    -------
    ndarray, shape (..., 2)

    Raises
    ------
    InputError
        When ``eps`` is not positive, ``rho`` is negative or ``x`` is not of shape ``(..., 2)``.

    Examples
    --------
    >>> robust_term([3.0, 4.0], 2.0, 1.0)   # 4 (3, 4) / (2·5 + 1)
    array([1.09090909, 1.45454545])
    >>> robust_term([0.0, 0.0], 2.0, 1.0)
    array([0., 0.])
    """
    from plant.kernels import batch

    x = as_joint_array(x, "robust_term: x")
    rho_arr = np.broadcast_to(np.asarray(rho, dtype=np.float64), (2,))
    if not float(eps) > 0.0:
        raise InputError(f"robust_term: expected a positive eps, got {eps!r}")
    if np.any(rho_arr < 0.0) or not np.all(np.isfinite(rho_arr)):
        raise InputError(f"robust_term: expected a non-negative rho, got {rho!r}")
    shape, (x_rows,) = joint_rows(x)
    out = np.empty((len(x_rows), 2))
    batch.robust_term(x_rows, float(rho_arr[0]), float(rho_arr[1]), float(eps), out)
    return out.reshape(*shape, 2)


@dataclass(frozen=True)
class ControlOutput:
    """What the robust controller computes at one state (all fields shape (..., 2)).

    Attributes
    ----------
    a : ndarray
        ``a = −q̇ + Λ (q_d − q)`` [rad/s].
    i_d : ndarray
        Desired current ``I_d`` (after the current limit) [A].
    i_d_rate : ndarray
        ``İ_d = (I_d − z) / τ_f``, also the derivative of the filter state ``z`` [A/s].
    eta : ndarray
        Current error ``η = I_d − I`` [A].
    voltage : ndarray
        ``u_e`` after the amplifier limit of the nominal motors [V].
    gamma1 : ndarray
        Mechanical robust term ``γ_1`` [N m].
    gamma2 : ndarray
        Electrical robust term ``γ_2`` [V].
    """

    a: FloatArray
    i_d: FloatArray
    i_d_rate: FloatArray
    eta: FloatArray
    voltage: FloatArray
    gamma1: FloatArray
    gamma2: FloatArray


def control(
    q: npt.ArrayLike,
    qd: npt.ArrayLike,
    current: npt.ArrayLike,
    i_d_filter_state: npt.ArrayLike,
    f_art: npt.ArrayLike,
    *,
    nominal: NominalModel,
    gains: RobustGains,
    q_goal: npt.ArrayLike | None = None,
) -> ControlOutput:
    """Evaluate the robust two-step controller (see the module docstring for the equations).

    Sign convention: with ``τ = K_1 I`` and ``I ≈ I_d`` the closed loop reads
    ``M q̈ ≈ −C q̇ − K_D q̇ + F_art − γ_1 + (f̂_1 − f_1)`` (``a = −q̇``), so at rest at a
    gravity-compensated pose ``q̈ = M⁻¹ F_art``: a positive ``F_art,i`` accelerates joint ``i``
    counter-clockwise ("left"), and ``F_artᵀ q̈ > 0``.

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Joint angles [rad].
    qd : array_like, shape (..., 2)
        Joint velocities [rad/s].
    current : array_like, shape (..., 2)
        Armature currents ``I`` [A].
    i_d_filter_state : array_like, shape (..., 2)
        State ``z`` of the ``İ_d`` filter [A]; its derivative is ``ControlOutput.i_d_rate``.
        Initialise it with ``I_d`` at the initial state to start without a transient.
    f_art : array_like, shape (..., 2)
        Artificial (fuzzy planner) joint torque ``F_art`` [N m].
    nominal : NominalModel
        The controller's model of the plant.
    gains : RobustGains
        Gains.
    q_goal : array_like, shape (2,), optional
        Goal ``q_d`` [rad]; required when ``gains.tracking`` is set, ignored otherwise.

    Returns
    -------
    ControlOutput
        Every field of the broadcast batch shape ``(..., 2)``.

    Raises
    ------
    InputError
        When an array is not of shape ``(..., 2)``, or ``gains.tracking`` is set without
        ``q_goal``.

    Examples
    --------
    At rest, without artificial force, the desired current holds the arm against gravity:

    >>> arm, motors = TwoLinkArm(), Motors()
    >>> q = np.array([0.3, 0.2])
    >>> out = control(q, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
    ...               nominal=NominalModel(arm, motors), gains=RobustGains())
    >>> bool(np.allclose(motors.torque(out.i_d), arm.gravity(q)))
    True
    """
    return _controller(nominal, gains, "paper")(
        q, qd, current, i_d_filter_state, f_art, q_goal=q_goal
    )


@functools.lru_cache(maxsize=16)
def _controller(nominal: NominalModel, gains: RobustGains, kind: str) -> RobustController:
    return RobustController(nominal, gains, kind=kind)


_KINDS = ("paper", "torque_only")


@dataclass(frozen=True)
class RobustController:
    """The controller of one nominal model and set of gains, its kernel record built once.

    ``controller(q, qd, current, i_d_filter_state, f_art)`` is :func:`control` with this
    ``nominal`` and ``gains``: a thin layer over :func:`plant.kernels.control.control`, the
    simulator's controller, called row by row (:func:`plant.kernels.batch.control`).

    Parameters
    ----------
    nominal : NominalModel
        The controller's model of the plant.
    gains : RobustGains
        Gains.
    kind : str
        ``"paper"`` (the robust two-step controller) or ``"torque_only"`` (the baseline of
        :func:`plant.baselines.torque_only_control`).

    Raises
    ------
    InputError
        An unknown ``kind``.

    Examples
    --------
    >>> arm, motors = TwoLinkArm(), Motors()
    >>> controller = RobustController(NominalModel(arm, motors), RobustGains())
    >>> out = controller([0.3, 0.2], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    >>> bool(np.allclose(motors.torque(out.i_d), arm.gravity([0.3, 0.2])))
    True
    """

    nominal: NominalModel
    gains: RobustGains
    kind: str = "paper"

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise InputError(
                f"controller kind: expected one of {', '.join(_KINDS)}, got {self.kind!r}"
            )

    @cached_property
    def record(self) -> ControllerRecord:
        """The kernels' record (:func:`plant.params.controller_record`), goal ``(0, 0)``."""
        return controller_record(self.kind, self.gains, self.nominal, (0.0, 0.0))

    def __call__(
        self,
        q: npt.ArrayLike,
        qd: npt.ArrayLike,
        current: npt.ArrayLike,
        i_d_filter_state: npt.ArrayLike,
        f_art: npt.ArrayLike,
        *,
        q_goal: npt.ArrayLike | None = None,
    ) -> ControlOutput:
        """Evaluate the controller; arguments and result as :func:`control`."""
        from plant.kernels import batch

        shape, (q_rows, qd_rows, current_rows, z_rows, f_rows) = joint_rows(
            as_joint_array(q, "q"), as_joint_array(qd, "qd"),
            as_joint_array(current, "current"),
            as_joint_array(i_d_filter_state, "i_d_filter_state"), as_joint_array(f_art, "f_art"),
        )  # fmt: skip
        record = self.record
        if self.gains.tracking is not None:
            record = record._replace(goal=_goal(q_goal))
        states = np.concatenate([q_rows, qd_rows, current_rows, z_rows], axis=1)
        out = np.empty((len(states), 14))
        batch.control(record, states, f_rows, out)

        def column(j: int) -> FloatArray:
            return out[:, j : j + 2].reshape(*shape, 2)

        return ControlOutput(
            a=column(6), i_d=column(2), i_d_rate=column(4), eta=column(8), voltage=column(0),
            gamma1=column(12), gamma2=column(10),
        )  # fmt: skip


def _goal(q_goal: npt.ArrayLike | None) -> tuple[float, float]:
    """The tracking goal ``q_d`` as a pair [rad]."""
    if q_goal is None:
        raise InputError(
            "control: gains.tracking is set, so q_goal (the goal joint angles [rad]) is "
            "required; pass q_goal=... or set tracking=None"
        )
    goal = as_joint_array(q_goal, "q_goal")
    if goal.shape != (2,):
        raise InputError(f"q_goal: expected one goal of shape (2,) [rad], got shape {goal.shape}")
    return float(goal[0]), float(goal[1])
