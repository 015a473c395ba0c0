"""The armature-controlled DC motors: ``L İ + R I + N K_e q̇ + u_d = u_e``, ``τ = N K_T I``.

Kernels on floats over a :class:`plant.params.MotorRecord` (per joint, gear ratio folded into
the constants: ``torque = N K_T``, ``emf = N K_e``).
"""

from __future__ import annotations

from fuzzyrled.jit import inline_kernel


@inline_kernel
def torque(motor, i1, i2):
    """``τ = N K_T I`` [N m]."""
    return motor.torque[0] * i1, motor.torque[1] * i2


@inline_kernel
def current_rate(motor, i1, i2, qd1, qd2, u1, u2, ud1, ud2):
    """``İ = (u_e − u_d − R I − N K_e q̇) / L`` [A/s]."""
    r, ell, emf = motor.resistance, motor.inductance, motor.emf
    return (
        (u1 - ud1 - r[0] * i1 - emf[0] * qd1) / ell[0],
        (u2 - ud2 - r[1] * i2 - emf[1] * qd2) / ell[1],
    )


@inline_kernel
def clip(x, limit):
    """``x`` clipped to ``[−limit, limit]`` (``limit = inf``: no limit)."""
    return min(max(x, -limit), limit)
