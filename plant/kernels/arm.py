"""The rigid two-link arm in the vertical plane: ``M(q) q̈ + C(q, q̇) q̇ + G(q) + F(q̇) = τ``.

Kernels on floats over an :class:`plant.params.ArmRecord` (lumped constants of
:meth:`plant.arm.TwoLinkArm.coefficients`)::

    M = [[α + 2β cos q2, δ + β cos q2], [δ + β cos q2, δ]]
    C q̇ = β sin q2 [−q̇2 (2 q̇1 + q̇2), q̇1²]
    G = [g1 cos q1 + g2 cos(q1 + q2), g2 cos(q1 + q2)]
    F = F_v q̇ + F_c tanh(q̇ / v_c)

(Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*, §7.4; q1 from the horizontal,
q2 relative, angles counter-clockwise, gravity along −y.)
"""

from __future__ import annotations

import math

from fuzzyrled.jit import inline_kernel, kernel


@inline_kernel
def mass(arm, q2):
    """``(M11, M12, M22)`` [kg m²] at elbow angle ``q2`` [rad]."""
    c2 = math.cos(q2)
    return arm.alpha + 2.0 * arm.beta * c2, arm.delta + arm.beta * c2, arm.delta


@inline_kernel
def gravity(arm, q1, q2):
    """``G(q)`` [N m]."""
    g2 = math.cos(q1 + q2) * arm.g2
    return math.cos(q1) * arm.g1 + g2, g2


@inline_kernel
def friction(arm, qd1, qd2):
    """``F(q̇) = F_v q̇ + F_c tanh(q̇ / v_c)`` [N m]."""
    v = arm.coulomb_velocity
    f1 = math.tanh(qd1 / v) * arm.coulomb[0] + arm.viscous[0] * qd1
    f2 = math.tanh(qd2 / v) * arm.coulomb[1] + arm.viscous[1] * qd2
    return f1, f2


@inline_kernel
def coriolis_times(arm, q2, qd1, qd2, v1, v2):
    """``C(q, q̇) v`` [N m] (with ``v = q̇`` the Coriolis and centrifugal torques)."""
    h = math.sin(q2) * arm.beta
    return -h * (qd2 * v1 + (qd1 + qd2) * v2), h * qd1 * v1


@inline_kernel
def forward_dynamics(arm, q1, q2, qd1, qd2, tau1, tau2):
    """``q̈ = M⁻¹ (τ − C q̇ − G − F)`` [rad/s²]."""
    c1, c2 = coriolis_times(arm, q2, qd1, qd2, qd1, qd2)
    g1, g2 = gravity(arm, q1, q2)
    f1, f2 = friction(arm, qd1, qd2)
    r1 = tau1 - c1 - g1 - f1
    r2 = tau2 - c2 - g2 - f2
    m11, m12, m22 = mass(arm, q2)
    det = m11 * m22 - m12 * m12
    return (r1 * m22 - m12 * r2) / det, (r2 * m11 - m12 * r1) / det


@kernel
def kinetic_energy(arm, q2, v1, v2):
    """``½ vᵀ M(q) v`` [J] (``v = q̇`` for the kinetic energy)."""
    m11, m12, m22 = mass(arm, q2)
    return 0.5 * (m11 * v1 * v1 + 2.0 * m12 * v1 * v2 + m22 * v2 * v2)


@kernel
def potential_energy(arm, q1, q2):
    """Gravitational potential energy [J], zero with both links horizontal.

    ``∂P/∂q = G(q)``: ``P = g1 sin q1 + g2 sin(q1 + q2)``.
    """
    return arm.g1 * math.sin(q1) + arm.g2 * math.sin(q1 + q2)
