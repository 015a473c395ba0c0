"""Rigid-link dynamics and kinematics of the 2-link planar arm in the vertical plane.

Conventions (used everywhere in :mod:`plant`): SI units, angles in rad; the arm moves in the
vertical x–y plane with x to the right, y up and gravity along −y; the base (joint 1) sits at the
origin; ``q1`` is measured from the horizontal (x axis), ``q2`` relative to link 1, both
counter-clockwise positive. Every function takes leading batch axes that broadcast:
``q : ndarray, shape (..., 2)``; a single state is a batch of shape ``(2,)``.

The arithmetic is that of the kernels of :mod:`plant.kernels.arm`, the ones the simulator runs:
each method converts its arguments at the boundary, calls one batch kernel of
:mod:`plant.kernels.batch` over the flattened rows with the arm's :attr:`TwoLinkArm.record`,
and reshapes the result back.

The equations of motion are those of the standard 2-link arm (Spong, Hutchinson & Vidyasagar,
*Robot Modeling and Control*, §7.4; Craig, *Introduction to Robotics*, §6.7)::

    M(q) q̈ + C(q, q̇) q̇ + G(q) + F(q̇) + τ_d = τ

Link 2 (with the payload at its tip) has total mass ``m2' = m2 + m_p``, first moment about
joint 2 ``s2 = m2 r2 + m_p l2`` and inertia about joint 2 ``J2 = I2 + m2 r2² + m_p l2²``; link 1
has inertia about joint 1 ``J1 = I1 + m1 r1²`` (``r_i`` joint-to-CoM distance, ``I_i`` inertia
about the CoM). With ``α = J1 + J2 + m2' l1²``, ``β = l1 s2``, ``δ = J2``::

    M = [[α + 2β cos q2, δ + β cos q2],
         [δ + β cos q2,  δ          ]]
    C = β sin q2 [[−q̇2, −(q̇1 + q̇2)],
                  [ q̇1,  0         ]]        (Christoffel form: Ṁ − 2C is skew-symmetric)
    P = g (m1 r1 + m2' l1) sin q1 + g s2 sin(q1 + q2),     G = ∂P/∂q

The default numbers (``l = (1.2, 1.1)`` m, point masses ``(0.8, 2.3)`` kg, ``g = 9.8``) are ours:
the paper (Wei, Mbede, Huang) fixes only ``l1 + l2 = 2.3`` m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from fuzzyrled.errors import InputError, Issue, RulesetError
from fuzzyrled.types import FloatArray
from plant.params import ArmRecord, arm_record

__all__ = ["TwoLinkArm", "as_joint_array", "joint_rows"]



def as_joint_array(x: npt.ArrayLike, name: str, *, allow_scalar: bool = False) -> FloatArray:
    """Convert a per-joint argument to a float array whose last axis has length 2.

    Parameters
    ----------
    x : array_like, shape (..., 2)
        The value (a scalar too when ``allow_scalar``; it then broadcasts to both joints).
    name : str
        Argument name used in the error message.
    allow_scalar : bool
        Accept a 0-d value (e.g. ``tau_d=0.0``) and return it as shape ``(2,)``.

    Returns
    -------
    ndarray, shape (..., 2)

    Raises
    ------
    InputError
        When the last axis is not of length 2.

    Examples
    --------
    >>> as_joint_array([0.1, 0.2], "q").shape
    (2,)
    >>> as_joint_array(0.0, "tau_d", allow_scalar=True)
    array([0., 0.])
    """
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape[-1:] != (2,):
        if arr.ndim == 0 and allow_scalar:
            return np.broadcast_to(arr, (2,)).copy()
        raise InputError(
            f"{name}: expected an array of shape (..., 2) (one value per joint), "
            f"got shape {arr.shape}"
        )
    return arr



def joint_rows(*arrays: FloatArray) -> tuple[tuple[int, ...], list[FloatArray]]:
    """Broadcast per-joint arrays ``(..., 2)`` together, as the kernels' rows.

    Parameters
    ----------
    *arrays : ndarray, shape (..., 2)
        Checked per-joint arrays (:func:`as_joint_array`) whose batch axes broadcast.

    Returns
    -------
    batch : tuple of int
        The broadcast batch shape ``(...)``.
    rows : list of ndarray, shape (N, 2)
        Each array broadcast to it and flattened to C-contiguous float rows, ``N = prod(batch)``.

    Examples
    --------
    >>> batch, (q, tau) = joint_rows(np.zeros((3, 1, 2)), np.ones((4, 2)))
    >>> batch, q.shape, tau.flags.c_contiguous
    ((3, 4), (12, 2), True)
    """
    shape = np.broadcast_shapes(*(a.shape for a in arrays))
    n = math.prod(shape[:-1])
    rows = [
        np.ascontiguousarray(np.broadcast_to(a, shape).reshape(n, 2), dtype=np.float64)
        for a in arrays
    ]
    return shape[:-1], rows


class _Coefficients(NamedTuple):
    """Lumped constants of the equations of motion (see the module docstring)."""

    alpha: float  # [kg m^2]
    beta: float  # [kg m^2]
    delta: float  # [kg m^2]
    g1: float  # [N m]
    g2: float  # [N m]


def _pair_issues(
    name: str, value: object, *, positive: bool, optional: bool = False
) -> list[Issue]:
    """Check a per-joint parameter: two finite numbers, > 0 or >= 0."""
    if value is None and optional:
        return []
    try:
        items = [float(v) for v in value]  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        return [Issue(f"expected two numbers (one per joint), got {value!r}", (name,), value=value)]
    if len(items) != 2:
        return [
            Issue(f"expected two numbers (one per joint), got {len(items)}", (name,), value=value)
        ]
    issues = []
    for i, v in enumerate(items):
        bad = not math.isfinite(v) or (v <= 0.0 if positive else v < 0.0)
        if bad:
            want = "a positive number" if positive else "a non-negative number"
            issues.append(Issue(f"expected {want}, got {v!r}", (name, i), value=v))
    return issues


def _scalar_issues(name: str, value: float, *, positive: bool) -> list[Issue]:
    """Check a scalar parameter: finite, > 0 or >= 0."""
    v = float(value)
    if not math.isfinite(v) or (v <= 0.0 if positive else v < 0.0):
        want = "a positive number" if positive else "a non-negative number"
        return [Issue(f"expected {want}, got {value!r}", (name,), value=value)]
    return []


def check_parameters(issues: list[Issue]) -> None:
    """Raise a :class:`~fuzzyrled.errors.RulesetError` carrying ``issues`` if there are any.

    Examples
    --------
    >>> check_parameters([])
    """
    if issues:
        raise RulesetError(issues)


@dataclass(frozen=True)
class TwoLinkArm:
    """Parameters of the rigid 2-link arm and its dynamics as pure functions.

    Parameters
    ----------
    lengths : tuple of float
        Link lengths ``(l1, l2)`` [m]. Ours: ``(1.2, 1.1)`` (the paper fixes ``l1 + l2 = 2.3``).
    masses : tuple of float
        Link masses ``(m1, m2)`` [kg], positive. Ours: ``(0.8, 2.3)``.
    com : tuple of float or None
        Joint-to-CoM distances ``(r1, r2)`` [m]; ``None`` puts point masses at the link ends.
    inertias : tuple of float or None
        Inertias about the CoM ``(I1, I2)`` [kg m²]; ``None`` means 0 (point masses).
    payload : float
        Point mass at the tip of link 2 [kg] (unknown to the controller).
    g : float
        Gravitational acceleration [m/s²], acting along −y.
    viscous : tuple of float
        Viscous friction coefficients [N m s/rad].
    coulomb : tuple of float
        Coulomb friction levels [N m].
    coulomb_velocity : float
        Smoothing velocity ``v`` of the Coulomb term ``F_c tanh(q̇ / v)`` [rad/s].

    Raises
    ------
    fuzzyrled.errors.RulesetError
        Listing every invalid field (path = field name, index per joint).

    Examples
    --------
    >>> arm = TwoLinkArm()
    >>> arm.forward_kinematics([np.pi / 2, 0.0])[1].round(6)
    array([0. , 2.3])
    >>> arm.mass_matrix([0.0, 0.0]).round(3)
    array([[13.319,  5.819],
           [ 5.819,  2.783]])
    """

    lengths: tuple[float, float] = (1.2, 1.1)
    masses: tuple[float, float] = (0.8, 2.3)
    com: tuple[float, float] | None = None
    inertias: tuple[float, float] | None = None
    payload: float = 0.0
    g: float = 9.8
    viscous: tuple[float, float] = (0.0, 0.0)
    coulomb: tuple[float, float] = (0.0, 0.0)
    coulomb_velocity: float = 1e-2

    def __post_init__(self) -> None:
        issues = _pair_issues("lengths", self.lengths, positive=True)
        issues += _pair_issues("masses", self.masses, positive=True)
        issues += _pair_issues("com", self.com, positive=False, optional=True)
        issues += _pair_issues("inertias", self.inertias, positive=False, optional=True)
        issues += _scalar_issues("payload", self.payload, positive=False)
        issues += _pair_issues("viscous", self.viscous, positive=False)
        issues += _pair_issues("coulomb", self.coulomb, positive=False)
        issues += _scalar_issues("coulomb_velocity", self.coulomb_velocity, positive=True)
        if not math.isfinite(float(self.g)):
            issues.append(Issue(f"expected a finite number, got {self.g!r}", ("g",), value=self.g))
        check_parameters(issues)
        for i, name in enumerate(("link 1 about joint 1", "link 2 about joint 2")):
            if self._joint_inertias()[i] <= 0.0:
                check_parameters(
                    [
                        Issue(
                            f"the inertia of {name} is zero (its mass sits on the joint and it "
                            "has no inertia of its own), which makes M(q) singular; expected "
                            "com > 0 or inertias > 0",
                            ("com", i),
                            value=self.com,
                        )
                    ]
                )

    @classmethod
    def uniform_rods(
        cls,
        *,
        lengths: tuple[float, float] = (1.2, 1.1),
        masses: tuple[float, float] = (0.8, 2.3),
        payload: float = 0.0,
        g: float = 9.8,
        viscous: tuple[float, float] = (0.0, 0.0),
        coulomb: tuple[float, float] = (0.0, 0.0),
        coulomb_velocity: float = 1e-2,
    ) -> TwoLinkArm:
        """Arm of two uniform thin rods: CoM at mid-length, ``I = m l² / 12`` about the CoM.

        Parameters
        ----------
        lengths, masses, payload, g, viscous, coulomb, coulomb_velocity
            As for :class:`TwoLinkArm`.

        Returns
        -------
        TwoLinkArm

        Examples
        --------
        >>> rods = TwoLinkArm.uniform_rods(lengths=(1.0, 1.0), masses=(3.0, 3.0))
        >>> rods.com, rods.inertias
        ((0.5, 0.5), (0.25, 0.25))
        """
        l1, l2 = (float(v) for v in lengths)
        m1, m2 = (float(v) for v in masses)
        return cls(
            lengths=(l1, l2),
            masses=(m1, m2),
            com=(l1 / 2.0, l2 / 2.0),
            inertias=(m1 * l1**2 / 12.0, m2 * l2**2 / 12.0),
            payload=payload,
            g=g,
            viscous=viscous,
            coulomb=coulomb,
            coulomb_velocity=coulomb_velocity,
        )

    def with_payload(self, payload: float) -> TwoLinkArm:
        """Return a copy carrying ``payload`` [kg] at the tip (replacing the current one).

        Examples
        --------
        >>> TwoLinkArm().with_payload(1.5).payload
        1.5
        """
        return replace(self, payload=float(payload))

    def _joint_inertias(self) -> tuple[float, float]:
        """``(J1, J2)``: link 1 about joint 1, link 2 with payload about joint 2 [kg m²]."""
        l1, l2 = (float(v) for v in self.lengths)
        m1, m2 = (float(v) for v in self.masses)
        r1, r2 = (l1, l2) if self.com is None else (float(v) for v in self.com)
        i1, i2 = (0.0, 0.0) if self.inertias is None else (float(v) for v in self.inertias)
        return i1 + m1 * r1**2, i2 + m2 * r2**2 + float(self.payload) * l2**2

    @cached_property
    def coefficients(self) -> _Coefficients:
        """Lumped constants ``(α, β, δ, g1, g2)`` of the equations of motion (module docstring).

        Examples
        --------
        >>> round(TwoLinkArm().coefficients.delta, 3)
        2.783
        """
        l1, l2 = (float(v) for v in self.lengths)
        m1, m2 = (float(v) for v in self.masses)
        r1, r2 = (l1, l2) if self.com is None else (float(v) for v in self.com)
        mp = float(self.payload)
        s2 = m2 * r2 + mp * l2
        j1, j2 = self._joint_inertias()
        g = float(self.g)
        return _Coefficients(
            alpha=j1 + j2 + (m2 + mp) * l1**2,
            beta=l1 * s2,
            delta=j2,
            g1=g * (m1 * r1 + (m2 + mp) * l1),
            g2=g * s2,
        )

    @cached_property
    def record(self) -> ArmRecord:
        """The kernels' record of this arm (:func:`plant.params.arm_record`), built once.

        Examples
        --------
        >>> TwoLinkArm().record.delta == TwoLinkArm().coefficients.delta
        True
        """
        return arm_record(self)

    def mass_matrix(self, q: npt.ArrayLike) -> FloatArray:
        """Inertia matrix ``M(q)``, symmetric positive definite.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles [rad].

        Returns
        -------
        ndarray, shape (..., 2, 2)
            [kg m²].

        Examples
        --------
        >>> TwoLinkArm(lengths=(1.0, 1.0), masses=(1.0, 1.0)).mass_matrix([0.0, np.pi / 2])
        array([[3., 1.],
               [1., 1.]])
        """
        from plant.kernels import batch

        shape, (q_rows,) = joint_rows(as_joint_array(q, "q"))
        out = np.empty((len(q_rows), 2, 2))
        batch.mass(self.record, q_rows, out)
        return out.reshape(*shape, 2, 2)

    def coriolis(self, q: npt.ArrayLike, qd: npt.ArrayLike) -> FloatArray:
        """Coriolis/centrifugal matrix ``C(q, q̇)`` in Christoffel form (``Ṁ − 2C`` skew).

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles [rad].
        qd : array_like, shape (..., 2)
            Joint velocities [rad/s].

        Returns
        -------
        ndarray, shape (..., 2, 2)
            [kg m²/s]; ``C(q, q̇) q̇`` is the velocity-product torque [N m].

        Examples
        --------
        >>> arm = TwoLinkArm(lengths=(1.0, 1.0), masses=(1.0, 1.0))
        >>> arm.coriolis([0.0, np.pi / 2], [1.0, 0.0])
        array([[-0., -1.],
               [ 1.,  0.]])
        """
        from plant.kernels import batch

        shape, (q_rows, qd_rows) = joint_rows(as_joint_array(q, "q"), as_joint_array(qd, "qd"))
        out = np.empty((len(q_rows), 2, 2))
        batch.coriolis(self.record, q_rows, qd_rows, out)
        return out.reshape(*shape, 2, 2)

    def gravity(self, q: npt.ArrayLike) -> FloatArray:
        """Gravity torque ``G(q) = ∂P/∂q``: what the motors must supply to hold the arm still.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles [rad].

        Returns
        -------
        ndarray, shape (..., 2)
            [N m].

        Examples
        --------
        >>> TwoLinkArm(lengths=(1.0, 1.0), masses=(1.0, 1.0), g=10.0).gravity([0.0, 0.0])
        array([30., 10.])
        """
        from plant.kernels import batch

        shape, (q_rows,) = joint_rows(as_joint_array(q, "q"))
        out = np.empty((len(q_rows), 2))
        batch.gravity(self.record, q_rows, out)
        return out.reshape(*shape, 2)

    def friction(self, qd: npt.ArrayLike) -> FloatArray:
        """Joint friction ``F(q̇) = F_v q̇ + F_c tanh(q̇ / v)`` (smoothed Coulomb).

        Parameters
        ----------
        qd : array_like, shape (..., 2)
            Joint velocities [rad/s].

        Returns
        -------
        ndarray, shape (..., 2)
            [N m], opposing motion when it appears on the left of ``M q̈ + … + F = τ``.

        Examples
        --------
        >>> TwoLinkArm(viscous=(2.0, 1.0), coulomb=(0.5, 0.0)).friction([1.0, -1.0])
        array([ 2.5, -1. ])
        """
        from plant.kernels import batch

        shape, (qd_rows,) = joint_rows(as_joint_array(qd, "qd"))
        out = np.empty((len(qd_rows), 2))
        batch.friction(self.record, qd_rows, out)
        return out.reshape(*shape, 2)

    def forward_kinematics(self, q: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Positions of the elbow (joint 2) and the tip; the base is at the origin.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles [rad].

        Returns
        -------
        elbow : ndarray, shape (..., 2)
            ``l1 (cos q1, sin q1)`` [m].
        tip : ndarray, shape (..., 2)
            ``elbow + l2 (cos(q1 + q2), sin(q1 + q2))`` [m].

        Examples
        --------
        >>> elbow, tip = TwoLinkArm().forward_kinematics([np.pi / 2, -np.pi / 2])
        >>> elbow.round(6), tip.round(6)
        (array([0. , 1.2]), array([1.1, 1.2]))
        """
        from plant.kernels import batch

        shape, (q_rows,) = joint_rows(as_joint_array(q, "q"))
        out = np.empty((len(q_rows), 2, 2))
        l1, l2 = (float(v) for v in self.lengths)
        batch.kinematics(l1, l2, q_rows, out)
        return out[:, 0].reshape(*shape, 2), out[:, 1].reshape(*shape, 2)

    def kinetic_energy(self, q: npt.ArrayLike, qd: npt.ArrayLike) -> FloatArray:
        """Kinetic energy ``T = ½ q̇ᵀ M(q) q̇``.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles [rad].
        qd : array_like, shape (..., 2)
            Joint velocities [rad/s].

        Returns
        -------
        ndarray, shape (...)
            [J].

        Examples
        --------
        >>> TwoLinkArm(lengths=(1.0, 1.0), masses=(1.0, 1.0)).kinetic_energy([0, 0], [1, 0])
        array(2.5)
        """
        from plant.kernels import batch

        shape, (q_rows, qd_rows) = joint_rows(as_joint_array(q, "q"), as_joint_array(qd, "qd"))
        out = np.empty(len(q_rows))
        batch.kinetic_energy(self.record, q_rows, qd_rows, out)
        return out.reshape(shape)

    def potential_energy(self, q: npt.ArrayLike) -> FloatArray:
        """Gravitational potential energy, zero when every mass is at height ``y = 0``.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles [rad].

        Returns
        -------
        ndarray, shape (...)
            [J].

        Examples
        --------
        >>> TwoLinkArm(lengths=(1.0, 1.0), masses=(1.0, 1.0), g=10.0).potential_energy(
        ...     [np.pi / 2, 0.0])
        array(30.)
        """
        from plant.kernels import batch

        shape, (q_rows,) = joint_rows(as_joint_array(q, "q"))
        out = np.empty(len(q_rows))
        batch.potential_energy(self.record, q_rows, out)
        return out.reshape(shape)

    def inverse_dynamics(
        self,
        q: npt.ArrayLike,
        qd: npt.ArrayLike,
        qdd: npt.ArrayLike,
        tau_d: npt.ArrayLike = 0.0,
    ) -> FloatArray:
        """Joint torque ``τ = M q̈ + C q̇ + G + F(q̇) + τ_d`` that produces ``q̈``.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (..., 2)
            Joint angles [rad], velocities [rad/s], accelerations [rad/s²].
        tau_d : array_like, shape (..., 2) or scalar
            Disturbance torque [N m].

        Returns
        -------
        ndarray, shape (..., 2)
            [N m].

        Examples
        --------
        >>> arm = TwoLinkArm()
        >>> bool(np.allclose(arm.inverse_dynamics([0.3, 0.2], [0, 0], [0, 0]),
        ...                  arm.gravity([0.3, 0.2])))
        True
        """
        from plant.kernels import batch

        shape, (q_rows, qd_rows, qdd_rows, tau_d_rows) = joint_rows(
            as_joint_array(q, "q"), as_joint_array(qd, "qd"), as_joint_array(qdd, "qdd"),
            as_joint_array(tau_d, "tau_d", allow_scalar=True),
        )  # fmt: skip
        out = np.empty((len(q_rows), 2))
        batch.inverse_dynamics(self.record, q_rows, qd_rows, qdd_rows, tau_d_rows, out)
        return out.reshape(*shape, 2)

    def forward_dynamics(
        self,
        q: npt.ArrayLike,
        qd: npt.ArrayLike,
        tau: npt.ArrayLike,
        tau_d: npt.ArrayLike = 0.0,
    ) -> FloatArray:
        """Joint accelerations from ``M q̈ = τ − C q̇ − G − F(q̇) − τ_d`` (closed-form 2×2 solve).

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles [rad].
        qd : array_like, shape (..., 2)
            Joint velocities [rad/s].
        tau : array_like, shape (..., 2)
            Joint (motor-side, after the gear) torques [N m].
        tau_d : array_like, shape (..., 2) or scalar
            Disturbance torque [N m] (enters with the sign of a load).

        Returns
        -------
        ndarray, shape (..., 2)
            ``q̈`` [rad/s²].

        Examples
        --------
        >>> arm = TwoLinkArm()
        >>> q = [0.4, -0.3]
        >>> bool(np.allclose(arm.forward_dynamics(q, [0, 0], arm.gravity(q)), 0.0))
        True
        """
        from plant.kernels import batch

        shape, (q_rows, qd_rows, tau_rows, tau_d_rows) = joint_rows(
            as_joint_array(q, "q"), as_joint_array(qd, "qd"), as_joint_array(tau, "tau"),
            as_joint_array(tau_d, "tau_d", allow_scalar=True),
        )  # fmt: skip
        out = np.empty((len(q_rows), 2))
        batch.forward_dynamics(self.record, q_rows, qd_rows, tau_rows, tau_d_rows, out)
        return out.reshape(*shape, 2)
