"""The robust two-step controller (the paper's eqs. 18-27) and the torque-only baseline.

Kernels on floats over a :class:`plant.params.ControllerRecord`. With ``a = −q̇`` (or, with the
optional tracking gains ``Λ``, ``a = q̇_r − q̇``, ``q̇_r = Λ (q_d − q)``)::

    f̂_1 = M̂(q) q̈_r + Ĉ(q, q̇) q̇_r + Ĝ(q) + F̂(q̇)            (q̇_r = q̈_r = 0 without Λ)
    γ_1 = W a ρ_1 / (‖W a‖ + ε_1),  W = diag(ρ_1)               (ellipsoidal robust term)
    I_d = K̂_1⁻¹ (f̂_1 + K_D a + F_art + γ_1),  clipped to the current limit
    İ_d = (I_d − z) / τ_f                                         (z: the filter state)
    η = I_d − I
    u_e = R̂ I + L̂ İ_d + N K̂_e q̇ + K_P η + γ_2 [+ K̂_1 a],  γ_2 = η ρ_2² / (‖η‖ ρ_2 + ε_2)

then the voltage limit. The coupling term ``K̂_1 a`` is an option (off in the paper). The
``torque_only`` baseline keeps ``I_d`` and applies ``u_e = R̂ I_d + N K̂_e q̇``.
"""

from __future__ import annotations

import math

from fuzzyrled.jit import inline_kernel
from plant.kernels import arm as arm_k
from plant.kernels.motor import clip

PAPER, ATTRACTION_ONLY, APF, TORQUE_ONLY = 0, 1, 2, 3
"""Controller kinds (``controller.kind``), as :class:`plant.params.ControllerRecord` holds them."""


@inline_kernel
def robust_term(x1, x2, rho1, rho2, eps):
    """``γ = W x ρ / (‖W x‖ + ε)`` with ``W = diag(ρ)`` (``ρ x ρ/(‖x‖ρ + ε)`` for equal ρ)."""
    w1, w2 = rho1 * x1, rho2 * x2
    norm = math.sqrt(w1 * w1 + w2 * w2)
    norm += eps
    return (w1 * rho1) / norm, (w2 * rho2) / norm


@inline_kernel
def desired_current(ctl, q1, q2, qd1, qd2, f1, f2):
    """``(I_d, a, γ_1)`` per joint: ``(id1, id2, a1, a2, g1, g2)``."""
    nom = ctl.nominal_arm
    if ctl.tracking_on:
        lam1, lam2 = ctl.tracking
        r1, r2 = lam1 * (ctl.goal[0] - q1), lam2 * (ctl.goal[1] - q2)
        a1, a2 = r1 - qd1, r2 - qd2
        acc1, acc2 = -lam1 * qd1, -lam2 * qd2
        m11, m12, m22 = arm_k.mass(nom, q2)
        c1, c2 = arm_k.coriolis_times(nom, q2, qd1, qd2, r1, r2)
        h1 = m11 * acc1 + m12 * acc2 + c1
        h2 = m12 * acc1 + m22 * acc2 + c2
    else:
        a1, a2 = -qd1, -qd2
        h1, h2 = 0.0, 0.0
    g1, g2 = arm_k.gravity(nom, q1, q2)
    fr1, fr2 = arm_k.friction(nom, qd1, qd2)
    gam1, gam2 = robust_term(a1, a2, ctl.rho1[0], ctl.rho1[1], ctl.eps1)
    k1 = ctl.nominal_motor.torque
    id1 = (h1 + g1 + fr1 + ctl.kd[0] * a1 + f1 + gam1) / k1[0]
    id2 = (h2 + g2 + fr2 + ctl.kd[1] * a2 + f2 + gam2) / k1[1]
    limit = ctl.nominal_motor.current_limit
    return clip(id1, limit), clip(id2, limit), a1, a2, gam1, gam2


@inline_kernel
def control(ctl, x, f1, f2):
    """The controller's output at state ``x (8,)`` with planner force ``(f1, f2)`` [N m].

    Returns
    -------
    (u1, u2, id1, id2, idr1, idr2, a1, a2, eta1, eta2, gamma2_1, gamma2_2)
        Voltage ``u_e`` [V], desired current ``I_d`` [A] and its rate [A/s], ``a`` [rad/s],
        ``η`` [A], ``γ_2`` [V].
    """
    qd1, qd2, i1, i2 = x[2], x[3], x[4], x[5]
    id1, id2, a1, a2, _, _ = desired_current(ctl, x[0], x[1], qd1, qd2, f1, f2)
    idr1 = (id1 - x[6]) / ctl.id_filter
    idr2 = (id2 - x[7]) / ctl.id_filter
    eta1, eta2 = id1 - i1, id2 - i2
    nm = ctl.nominal_motor
    if ctl.kind == TORQUE_ONLY:
        u1 = nm.resistance[0] * id1 + nm.emf[0] * qd1
        u2 = nm.resistance[1] * id2 + nm.emf[1] * qd2
        g21, g22 = 0.0, 0.0
    else:
        g21, g22 = robust_term(eta1, eta2, ctl.rho2, ctl.rho2, ctl.eps2)
        u1 = nm.resistance[0] * i1 + nm.inductance[0] * idr1 + nm.emf[0] * qd1
        u2 = nm.resistance[1] * i2 + nm.inductance[1] * idr2 + nm.emf[1] * qd2
        u1 += ctl.kp[0] * eta1 + g21
        u2 += ctl.kp[1] * eta2 + g22
        if ctl.coupling:
            u1 += nm.torque[0] * a1
            u2 += nm.torque[1] * a2
    limit = nm.voltage_limit
    return (
        clip(u1, limit), clip(u2, limit), id1, id2, idr1, idr2, a1, a2, eta1, eta2, g21, g22,
    )  # fmt: skip
