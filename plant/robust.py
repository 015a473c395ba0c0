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
:func:`robust_term`), hence ``V̇ ≤ −aᵀ K_D a − ηᵀ K_P η − aᵀ F_art + ε_1 + …``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from fuzzyrled._types import FloatArray
from fuzzyrled.errors import InputError, Issue

from .arm import (
    ShapeCache,
    TwoLinkArm,
    _pair_issues,
    _scalar_issues,
    as_joint_array,
    check_parameters,
    matvec,
    spread,
)
from .motor import Motors

__all__ = [
    "ControlOutput",
    "NominalModel",
    "RobustController",
    "RobustGains",
    "control",
    "lyapunov",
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

    @cached_property
    def _arrays(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
        """``(K_D, K_P, ρ_1, Λ or None)`` as read-only arrays, built once."""
        out = [
            np.asarray(v, dtype=np.float64) for v in (self.kd, self.kp, self.rho1)
        ] + [None if self.tracking is None else np.asarray(self.tracking, dtype=np.float64)]
        for arr in out:
            if arr is not None:
                arr.flags.writeable = False
        return out[0], out[1], out[2], out[3]  # type: ignore[return-value]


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

    Parameters
    ----------
    x : array_like, shape (..., n)
        The error it acts on (``a`` [rad/s] or ``η`` [A]); the norm runs over the last axis.
    rho : array_like, scalar or shape (n,)
        Uncertainty bound (per component), non-negative [units of the result].
    eps : float
        Boundary-layer width, positive [units of the result].

    Returns
    -------
    ndarray, shape (..., n)

    Raises
    ------
    InputError
        When ``eps`` is not positive, ``rho`` is negative or ``x`` is 0-d.

    Examples
    --------
    >>> robust_term([3.0, 4.0], 2.0, 1.0)   # 4 (3, 4) / (2·5 + 1)
    array([1.09090909, 1.45454545])
    >>> robust_term([0.0, 0.0], 2.0, 1.0)
    array([0., 0.])
    """
    x = np.asarray(x, dtype=np.float64)
    rho_arr = np.asarray(rho, dtype=np.float64)
    if x.ndim == 0:
        raise InputError(f"robust_term: expected x of shape (..., n), got shape {x.shape}")
    if not float(eps) > 0.0:
        raise InputError(f"robust_term: expected a positive eps, got {eps!r}")
    if np.any(rho_arr < 0.0) or not np.all(np.isfinite(rho_arr)):
        raise InputError(f"robust_term: expected a non-negative rho, got {rho!r}")
    return _robust_term(x, rho_arr, float(eps))


def _robust_term(
    x: FloatArray, rho: FloatArray | float, eps: FloatArray | float, out: FloatArray | None = None
) -> FloatArray:
    """:func:`robust_term` of checked arguments (into ``out``, a new array by default)."""
    w = rho * x
    norm = np.sqrt(np.vecdot(w, w))
    norm += eps
    w *= rho
    result: FloatArray = np.divide(w, norm[..., np.newaxis], out=out)
    return result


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
    q_goal : array_like, shape (..., 2), optional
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
    return _controller(nominal, gains)(
        q, qd, current, i_d_filter_state, f_art, q_goal=q_goal
    )


@functools.lru_cache(maxsize=16)
def _controller(nominal: NominalModel, gains: RobustGains) -> RobustController:
    return RobustController(nominal, gains)


@dataclass(frozen=True, eq=False)
class RobustController:
    """The robust controller of one nominal model and set of gains, its constants laid out once.

    ``controller(q, qd, current, i_d_filter_state, f_art)`` is :func:`control` with this
    ``nominal`` and ``gains`` (the same numbers, to the bit); a simulator that evaluates the
    controller many times holds one instead of calling :func:`control`, which looks one up.

    Parameters
    ----------
    nominal : NominalModel
        The controller's model of the plant.
    gains : RobustGains
        Gains.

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

    def __post_init__(self) -> None:
        motors, gains = self.nominal.motors, self.gains
        kd, kp, rho1, lam = gains._arrays
        per_joint = (
            kd,
            motors.torque_constant,
            rho1,
            motors._resistance,
            motors._inductance,
            motors.emf_constant,
            kp,
        )

        def make(shape: tuple[int, ...]) -> _PerJoint:
            return _PerJoint(*(spread(x, shape) for x in per_joint))

        object.__setattr__(self, "_per_joint", ShapeCache(make))
        constants = {
            "lam": lam,
            "eps1": _zero_d(gains.eps1),
            "rho2": _zero_d(gains.rho2),
            "eps2": _zero_d(gains.eps2),
            "id_filter": _zero_d(gains.id_filter),
        }
        object.__setattr__(self, "_c", constants)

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
        q = as_joint_array(q, "q")
        qd = np.ascontiguousarray(as_joint_array(qd, "qd"))  # used thrice: once contiguous
        current = np.ascontiguousarray(as_joint_array(current, "current"))
        z = as_joint_array(i_d_filter_state, "i_d_filter_state")
        f_art = as_joint_array(f_art, "f_art")
        shape = q.shape
        if not shape == qd.shape == current.shape == z.shape == f_art.shape:
            shape = np.broadcast_shapes(q.shape, qd.shape, current.shape, z.shape, f_art.shape)
        c = self._c  # type: ignore[attr-defined]
        k: _PerJoint = self._per_joint(shape)  # type: ignore[attr-defined]
        arm, motors = self.nominal.arm, self.nominal.motors
        out = np.empty((4, *shape))  # a, I_d, İ_d, γ_1
        a = out[0]
        if c["lam"] is None:
            # a = −q̇, q̇_r = q̈_r = 0: f̂_1 = Ĝ + F̂(q̇) (the inertia terms vanish)
            np.negative(qd, out=a)
            f1_hat = arm._gravity(q) + arm._friction(qd)
        else:
            if q_goal is None:
                raise InputError(
                    "control: gains.tracking is set, so q_goal (the goal joint angles [rad]) is "
                    "required; pass q_goal=... or set tracking=None"
                )
            lam = c["lam"]
            qd_r = lam * (as_joint_array(q_goal, "q_goal") - q)
            np.subtract(qd_r, qd, out=a)
            qdd_r = -lam * qd
            f1_hat = (
                matvec(arm.mass_matrix(q), qdd_r)
                + matvec(arm.coriolis(q, qd), qd_r)
                + arm._gravity(q)
                + arm._friction(qd)
            )
        gamma1 = _robust_term(a, k.rho1, c["eps1"], out=out[3])
        i_d = f1_hat + k.kd * a  # a has the batch's full shape, and so has i_d
        i_d += f_art
        i_d += gamma1
        i_d = np.divide(i_d, k.k1, out=out[1])
        if motors.current_limit is not None:
            limit = float(motors.current_limit)
            np.clip(i_d, -limit, limit, out=i_d)
        i_d_rate = np.subtract(i_d, z, out=out[2])
        i_d_rate /= c["id_filter"]
        eta = i_d - current
        # u_e = R̂ I + L̂ İ_d + N K̂_e q̇ + K_P η + γ_2 [+ K_1 a], its terms summed in this order
        terms = np.empty((6 if self.gains.coupling else 5, *shape))
        np.multiply(k.resistance, current, out=terms[0])
        np.multiply(k.inductance, i_d_rate, out=terms[1])
        np.multiply(k.emf, qd, out=terms[2])
        np.multiply(k.kp, eta, out=terms[3])
        gamma2 = _robust_term(eta, c["rho2"], c["eps2"], out=terms[4])
        if self.gains.coupling:
            np.multiply(k.k1, a, out=terms[5])
        u = np.add.reduce(terms, axis=0)
        if motors.voltage_limit is not None:
            u = motors.saturate(u)
        return ControlOutput(
            a=a, i_d=i_d, i_d_rate=i_d_rate, eta=eta, voltage=u, gamma1=gamma1, gamma2=gamma2
        )


class _PerJoint(NamedTuple):
    """Per-joint gains and nominal motor constants spread to one batch shape (..., 2)."""

    kd: FloatArray
    k1: FloatArray
    rho1: FloatArray
    resistance: FloatArray
    inductance: FloatArray
    emf: FloatArray
    kp: FloatArray


def _zero_d(x: float) -> FloatArray:
    out: FloatArray = np.array(float(x))
    out.flags.writeable = False
    return out


def _readonly(x: npt.ArrayLike) -> FloatArray:
    out: FloatArray = np.array(x, dtype=np.float64)
    out.flags.writeable = False
    return out


def lyapunov(
    q: npt.ArrayLike,
    a: npt.ArrayLike,
    eta: npt.ArrayLike,
    *,
    arm: TwoLinkArm,
    motors: Motors,
) -> FloatArray:
    """Lyapunov function ``V = ½ aᵀ M(q) a + ½ ηᵀ L η`` of the closed loop.

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Joint angles [rad].
    a : array_like, shape (..., 2)
        ``a`` of :func:`control` [rad/s].
    eta : array_like, shape (..., 2)
        Current error ``η`` [A].
    arm : TwoLinkArm
        Arm whose inertia weighs ``a`` (the true one, to check the theory).
    motors : Motors
        Motors whose inductance weighs ``η``.

    Returns
    -------
    ndarray, shape (...)
        [J].

    Examples
    --------
    With ``a = −q̇`` and ``η = 0``, V is the kinetic energy:

    >>> arm = TwoLinkArm()
    >>> v = lyapunov([0.1, 0.2], [-1.0, 0.5], [0.0, 0.0], arm=arm, motors=Motors())
    >>> bool(np.isclose(v, arm.kinetic_energy([0.1, 0.2], [1.0, -0.5])))
    True
    """
    eta = as_joint_array(eta, "eta")
    inductance = np.asarray(motors.inductance, dtype=np.float64)
    electrical = 0.5 * np.einsum("...i,...i->...", inductance * eta, eta)
    return np.asarray(arm.kinetic_energy(q, a) + electrical, dtype=np.float64)
