"""The digital mode of the closed loop (``controller.rate`` set): a sampled controller.

The controller runs at its rate with a zero-order hold on ``u_e``; ``z`` is then the
controller's discrete filter state, advanced by the exact discretisation
``z ← I_d + (z − I_d) e^{−T_s/τ_f}``. Between samples the plant ``[q, q̇, I]`` is integrated
with fixed substeps of the exponential Runge–Kutta scheme ETDRK4 (Cox & Matthews 2002,
coefficients by the contour integral of Kassam & Trefethen 2005): the stiff linear part
``−(R/L) I`` of the armature circuit is integrated exactly (so the current is exact for held
``u`` and frozen ``q̇``), the rest with fourth-order accuracy. Before running, the rates are
checked (:func:`check_digital`): the sampled current loop needs ``(R + K_P + ρ₂²/ε₂)·T_s/L < 1``
(``ρ₂²/ε₂`` is the small-signal gain of the robust term γ₂ — the brief's ``(R + K_P)·T_s/L``
made honest), the sampled damping ``T_s · λ_max(M⁻¹(K_D + ρ₁²/ε₁)) < 1`` and the substep
``h·R/L < 0.5``; an unstable configuration raises
:class:`~plant.loop.SimulationConfigError` naming the rate that would work.

Runs start from :func:`plant.simulate.simulate` and its batch forms.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fuzzyrled.types import FloatArray
from plant.loop import ClosedLoop, SimulationConfigError

if TYPE_CHECKING:
    from plant.arm import TwoLinkArm
    from plant.params import Row
    from plant.scenario import Scenario

__all__ = ["check_digital", "etd_coefficients"]

_CURRENT_LOOP_LIMIT = 1.0
"""Accept limit of ``(R + K_P + ρ₂²/ε₂)·T_s/L`` (the sampled loop is unstable at 2)."""
_DAMPING_LIMIT = 1.0
"""Accept limit of ``T_s λ_max(M⁻¹ D)`` for the sampled damping (unstable at 2)."""
_SUBSTEP_LIMIT = 0.5
"""Accept limit of ``h R / L`` for a plant substep."""


def etd_coefficients(row: Row, h: float) -> tuple[FloatArray, ...]:
    """ETDRK4's coefficients for a plant substep ``h`` [s] of ``row``'s true plant.

    The stiff linear part is ``λ = (0, 0, 0, 0, −R₁/L₁, −R₂/L₂)`` (the armature circuits).
    Returns ``(e^{λh}, e^{λh/2}, Q, f1, f2, f3, λ)``, each of shape (6,), as
    :func:`plant.kernels.digital.etdrk4_step` takes them.

    Examples
    --------
    >>> from plant.loop import ClosedLoop
    >>> from plant.params import row
    >>> from plant.scenario import Scenario
    >>> c = etd_coefficients(row(ClosedLoop.from_scenario(Scenario(name="x"))), 1e-4)
    >>> [round(float(v), 6) for v in (c[0][0], c[0][4], c[1][4])]
    [1.0, 0.967216, 0.983471]
    """
    m = row.dynamics.motor
    lam = np.array([0.0, 0.0, 0.0, 0.0, -m.resistance[0] / m.inductance[0],
                    -m.resistance[1] / m.inductance[1]])  # fmt: skip
    coeffs = _etd_coefficients(lam * h, h)
    return tuple(np.ascontiguousarray(c, dtype=np.float64) for c in coeffs) + (lam,)


def _etd_coefficients(z: FloatArray, h: float) -> tuple[FloatArray, ...]:
    """ETDRK4 coefficients for ``y' = λ y + N``, ``z = λ h`` per component (Kassam–Trefethen).

    ``z`` of any shape; every coefficient has its shape.
    """
    shape = np.shape(z)
    coeffs = _etd_coefficients_flat(np.asarray(z, dtype=float).reshape(-1), h)
    return tuple(c.reshape(shape) for c in coeffs)


def _etd_coefficients_flat(z: FloatArray, h: float) -> tuple[FloatArray, ...]:
    roots = np.exp(1j * np.pi * (np.arange(1, 33) - 0.5) / 32)
    lr = z[:, None].astype(np.complex128) + roots[None, :]
    e_lr = np.exp(lr)

    def mean(values: npt.NDArray[np.complex128]) -> FloatArray:
        return np.real(np.mean(values, axis=1)).astype(np.float64)

    q = h * mean((np.exp(lr / 2) - 1) / lr)
    f1 = h * mean((-4 - lr + e_lr * (4 - 3 * lr + lr**2)) / lr**3)
    f2 = h * mean((2 + lr + e_lr * (lr - 2)) / lr**3)
    f3 = h * mean((-4 - 3 * lr - lr**2 + e_lr * (4 - lr)) / lr**3)
    return np.exp(z), np.exp(z / 2), q, f1, f2, f3


def check_digital(scenario: Scenario, loop: ClosedLoop | None = None) -> int:
    """Check a digital-controller configuration; return the number of plant substeps.

    Conditions (accept limits, half the stability limits of the sampled loops):

    - current loop: ``(R + K_P + ρ₂²/ε₂) T_s / L < 1`` per joint;
    - damping: ``T_s λ_max(M(q)⁻¹ (K_D + ρ₁²/ε₁)) < 1`` over all elbow angles;
    - substep: ``h R / L < 0.5`` with ``h = T_s / substeps``.

    Parameters
    ----------
    scenario : Scenario
        With ``controller.rate`` set.
    loop : ClosedLoop, optional
        Its plant objects (built from the scenario when omitted).

    Returns
    -------
    int
        Substeps per controller sample (``simulation.substeps`` or the smallest that passes).

    Raises
    ------
    SimulationConfigError
        Naming the minimum controller rate (or substeps) that would work.

    Examples
    --------
    >>> from plant.scenario import Scenario
    >>> check_digital(Scenario(name="x", controller={"rate": 1000.0}))
    Traceback (most recent call last):
    ...
    plant.loop.SimulationConfigError: digital controller at 1000 Hz: ...
    """
    rate = scenario.controller.rate
    if rate is None:
        raise SimulationConfigError("check_digital: controller.rate is null (continuous mode)")
    loop = loop or ClosedLoop.from_scenario(scenario)
    ts = 1.0 / rate
    c = scenario.controller
    r = np.asarray(loop.motors.resistance)
    ell = np.asarray(loop.motors.inductance)
    pole = (r + np.asarray(c.kp) + c.rho2**2 / c.eps2) / ell
    worst = int(np.argmax(pole))
    if pole[worst] * ts >= _CURRENT_LOOP_LIMIT:
        need = pole[worst] / _CURRENT_LOOP_LIMIT
        raise SimulationConfigError(
            f"digital controller at {rate:g} Hz: the sampled current loop of joint {worst + 1} "
            f"needs (R + K_P + rho2^2/eps2)*T_s/L < {_CURRENT_LOOP_LIMIT:g}, got "
            f"{pole[worst] * ts:.3g}; use a controller rate above {_round_up(need)} Hz "
            "(or lower K_P / rho2, or the continuous mode: controller.rate: null)"
        )
    damping = _max_damping_rate(loop.arm, np.asarray(c.kd) + np.asarray(c.rho1) ** 2 / c.eps1)
    if damping * ts >= _DAMPING_LIMIT:
        raise SimulationConfigError(
            f"digital controller at {rate:g} Hz: the sampled damping needs "
            f"T_s*lambda_max(M^-1 (K_D + rho1^2/eps1)) < {_DAMPING_LIMIT:g}, "
            f"got {damping * ts:.3g}; "
            f"use a controller rate above {_round_up(damping / _DAMPING_LIMIT)} Hz"
        )
    electrical = float(np.max(r / ell))
    minimum = math.floor(ts * electrical / _SUBSTEP_LIMIT) + 1
    substeps = scenario.simulation.substeps
    if substeps is None:
        return minimum
    if ts / substeps * electrical >= _SUBSTEP_LIMIT:
        raise SimulationConfigError(
            f"digital mode: {substeps} substeps per sample at {rate:g} Hz give h*R/L = "
            f"{ts / substeps * electrical:.3g} >= {_SUBSTEP_LIMIT:g}; "
            f"use at least {minimum} substeps"
        )
    return substeps


def _round_up(rate: float) -> int:
    """Smallest integer rate [Hz] at or above ``rate`` (ignoring float noise)."""
    return math.ceil(rate * (1.0 - 1e-12))


def _max_damping_rate(arm: TwoLinkArm, damping: FloatArray) -> float:
    """``max over q2 of λ_max(M(q)⁻¹ D)`` for ``D = diag(damping)`` (closed-form 2×2)."""
    q2 = np.linspace(-np.pi, np.pi, 361)
    m = arm.mass_matrix(np.stack([np.zeros_like(q2), q2], axis=-1))
    a, b, d = m[:, 0, 0], m[:, 0, 1], m[:, 1, 1]
    # det(D − λM) = 0:  det(M) λ² − (a D2 + d D1) λ + D1 D2 = 0
    det = a * d - b * b
    trace = a * damping[1] + d * damping[0]
    disc = np.sqrt(np.maximum(trace**2 - 4.0 * det * damping[0] * damping[1], 0.0))
    return float(np.max((trace + disc) / (2.0 * det)))
