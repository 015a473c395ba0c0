"""The tests' independent oracles: pyfuzzylite (when installed) and textbook formulas.

**pyfuzzylite.** Only the tests that compare with pyfuzzylite (or read the example engines its
wheel ships) carry :data:`requires_fuzzylite`; every test of our own code runs without it.

**Textbook formulas**, written for clarity (not speed), to test the kernels against. Nothing
here imports the arithmetic under test: the arm's dynamics come from the point Jacobians of its
bodies (Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*, §7.4:
``M = Σ m J_vᵀ J_v + I J_ωᵀ J_ω``, ``C`` from the Christoffel symbols of ``M``,
``G = Σ m g J_v,yᵀ``), the motors and the controller from DESIGN.md §3 written out per term, the
distances by dense sampling of the link and the obstacle's boundary. Parameter objects
(:class:`plant.arm.TwoLinkArm`, ...) are read only for their fields.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from plant.arm import TwoLinkArm
from plant.motor import Motors
from plant.obstacles import Disc, Obstacle, Segment
from plant.robust import NominalModel, RobustGains

fuzzylite: ModuleType | None
try:
    import fuzzylite
except ModuleNotFoundError:
    fuzzylite = None

requires_fuzzylite = pytest.mark.skipif(
    fuzzylite is None, reason="needs pyfuzzylite (the oracle and its example engines)"
)


def example_engines() -> list[Path]:
    """pyfuzzylite's example engines (``.fll`` beside ``.fld``); none without pyfuzzylite."""
    if fuzzylite is None:
        return []
    return sorted((Path(fuzzylite.__file__ or "").parent / "examples").rglob("*.fll"))


# ------------------------------------------------------------------------------------ the arm


def _bodies(arm: TwoLinkArm) -> list[tuple[int, float, float, float]]:
    """``(link, distance from its joint, mass, inertia about the CoM)`` of each body."""
    l1, l2 = arm.lengths
    r1, r2 = arm.com if arm.com is not None else arm.lengths
    i1, i2 = arm.inertias if arm.inertias is not None else (0.0, 0.0)
    return [(1, r1, arm.masses[0], i1), (2, r2, arm.masses[1], i2), (2, l2, arm.payload, 0.0)]


def _point_jacobian(arm: TwoLinkArm, q: Any, link: int, r: float) -> Any:
    """``J_v (2, 2)`` of the point at distance ``r`` along ``link`` (complex ``q`` allowed)."""
    l1 = arm.lengths[0]
    q1, q12 = q[0], q[0] + q[1]
    if link == 1:
        return np.array([[-r * np.sin(q1), 0.0 * q1], [r * np.cos(q1), 0.0 * q1]])
    return np.array(
        [
            [-l1 * np.sin(q1) - r * np.sin(q12), -r * np.sin(q12)],
            [l1 * np.cos(q1) + r * np.cos(q12), r * np.cos(q12)],
        ]
    )


def mass_matrix(arm: TwoLinkArm, q: Any) -> Any:
    """``M(q) (2, 2) = Σ m J_vᵀ J_v + I J_ωᵀ J_ω`` at one ``q (2,)`` (complex allowed)."""
    m = np.zeros((2, 2), dtype=np.asarray(q).dtype)
    for link, r, mass, inertia in _bodies(arm):
        jv = _point_jacobian(arm, q, link, r)
        jw = np.array([1.0, 0.0]) if link == 1 else np.array([1.0, 1.0])
        m = m + mass * jv.T @ jv + inertia * np.outer(jw, jw)
    return m


def _mass_derivatives(arm: TwoLinkArm, q: np.ndarray) -> np.ndarray:
    """``∂M/∂q_k (k, 2, 2)`` by the complex step (exact to rounding: M is analytic in q)."""
    h = 1e-30
    return np.stack([mass_matrix(arm, q + 1j * h * e).imag / h for e in np.eye(2)])


def coriolis(arm: TwoLinkArm, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """``C (2, 2)`` from the Christoffel symbols of ``M``.

    ``c_ij = Σ_k ½ (∂_k m_ij + ∂_j m_ik − ∂_i m_jk) q̇_k`` (``∂_k = ∂/∂q_k``).
    """
    dm = _mass_derivatives(arm, q)  # dm[k, i, j] = ∂m_ij/∂q_k
    c = np.zeros((2, 2))
    for i in range(2):
        for j in range(2):
            c[i, j] = sum(0.5 * (dm[k, i, j] + dm[j, i, k] - dm[i, j, k]) * qd[k] for k in range(2))
    return c


def gravity(arm: TwoLinkArm, q: np.ndarray) -> np.ndarray:
    """``G = Σ m g J_v,yᵀ``: the weight of each body through its point Jacobian's y row."""
    g = np.zeros(2)
    for link, r, mass, _ in _bodies(arm):
        g = g + mass * arm.g * _point_jacobian(arm, q, link, r)[1]
    return g


def friction(arm: TwoLinkArm, qd: np.ndarray) -> np.ndarray:
    """``F = F_v q̇ + F_c tanh(q̇ / v_c)``."""
    viscous, coulomb = np.asarray(arm.viscous), np.asarray(arm.coulomb)
    return viscous * qd + coulomb * np.tanh(qd / arm.coulomb_velocity)


def kinetic_energy(arm: TwoLinkArm, q: np.ndarray, qd: np.ndarray) -> float:
    """``T = Σ ½ m |v|² + ½ I ω²`` of the bodies."""
    energy = 0.0
    for link, r, mass, inertia in _bodies(arm):
        v = _point_jacobian(arm, q, link, r) @ qd
        omega = qd[0] if link == 1 else qd[0] + qd[1]
        energy += 0.5 * mass * float(v @ v) + 0.5 * inertia * omega**2
    return energy


def potential_energy(arm: TwoLinkArm, q: np.ndarray) -> float:
    """``P = Σ m g y`` of the bodies (heights from the base)."""
    l1 = arm.lengths[0]
    energy = 0.0
    for link, r, mass, _ in _bodies(arm):
        y = r * math.sin(q[0]) if link == 1 else l1 * math.sin(q[0]) + r * math.sin(q[0] + q[1])
        energy += mass * arm.g * y
    return energy


def forward_dynamics(
    arm: TwoLinkArm, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, tau_d: np.ndarray
) -> np.ndarray:
    """``q̈ = M⁻¹ (τ − τ_d − C q̇ − G − F)`` by a general linear solve."""
    rhs = tau - tau_d - coriolis(arm, q, qd) @ qd - gravity(arm, q) - friction(arm, qd)
    return np.linalg.solve(mass_matrix(arm, q).real, rhs)


def kinematics(arm: TwoLinkArm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and tip [m]."""
    l1, l2 = arm.lengths
    elbow = np.array([l1 * math.cos(q[0]), l1 * math.sin(q[0])])
    return elbow, elbow + l2 * np.array([math.cos(q[0] + q[1]), math.sin(q[0] + q[1])])


# ------------------------------------------------------------------------------ the motors


def motor_torque(motors: Motors, current: np.ndarray) -> np.ndarray:
    """``τ = N K_T I``."""
    return np.asarray(motors.gear) * np.asarray(motors.kt) * current


def current_rate(
    motors: Motors, current: np.ndarray, qd: np.ndarray, u: np.ndarray, u_d: np.ndarray
) -> np.ndarray:
    """``L İ + R I + N K_e q̇ + u_d = u`` solved for ``İ``."""
    gear, ke = np.asarray(motors.gear), np.asarray(motors.ke)
    r, ell = np.asarray(motors.resistance), np.asarray(motors.inductance)
    return (u - u_d - r * current - gear * ke * qd) / ell


# -------------------------------------------------------------------------- the controller


def robust_term(x: np.ndarray, rho: np.ndarray, eps: float) -> np.ndarray:
    """``γ = ρ (ρ x) / (‖ρ x‖ + ε)`` (DESIGN.md §3; ``ρ`` per component)."""
    w = rho * x
    return rho * w / (math.hypot(w[0], w[1]) + eps)


def control(
    nominal: NominalModel,
    gains: RobustGains,
    x: np.ndarray,
    f_art: np.ndarray,
    goal: np.ndarray,
    *,
    torque_only: bool = False,
) -> dict[str, np.ndarray]:
    """DESIGN.md §3, eqs. 18-27, at one state ``x (8,) = [q, q̇, I, z]``.

    Returns ``a``, ``i_d``, ``i_d_rate``, ``eta``, ``voltage``, ``gamma1``, ``gamma2``.
    """
    arm, motors = nominal.arm, nominal.motors
    q, qd, current, z = x[0:2], x[2:4], x[4:6], x[6:8]
    if gains.tracking is None:
        lam = np.zeros(2)
    else:
        lam = np.asarray(gains.tracking)
    qd_r = lam * (goal - q)
    qdd_r = -lam * qd
    a = qd_r - qd
    f1_hat = (
        mass_matrix(arm, q).real @ qdd_r + coriolis(arm, q, qd) @ qd_r + gravity(arm, q)
        + friction(arm, qd)
    )  # fmt: skip
    gamma1 = robust_term(a, np.asarray(gains.rho1), gains.eps1)
    k1 = np.asarray(motors.gear) * np.asarray(motors.kt)
    i_d = (f1_hat + np.asarray(gains.kd) * a + f_art + gamma1) / k1
    if motors.current_limit is not None:
        i_d = np.clip(i_d, -motors.current_limit, motors.current_limit)
    i_d_rate = (i_d - z) / gains.id_filter
    eta = i_d - current
    r, ell = np.asarray(motors.resistance), np.asarray(motors.inductance)
    emf = np.asarray(motors.gear) * np.asarray(motors.ke)
    if torque_only:
        u = r * i_d + emf * qd
        gamma2 = np.zeros(2)
    else:
        gamma2 = robust_term(eta, np.array([gains.rho2, gains.rho2]), gains.eps2)
        u = r * current + ell * i_d_rate + emf * qd + np.asarray(gains.kp) * eta + gamma2
        if gains.coupling:
            u = u + k1 * a
    if motors.voltage_limit is not None:
        u = np.clip(u, -motors.voltage_limit, motors.voltage_limit)
    return {
        "a": a, "i_d": i_d, "i_d_rate": i_d_rate, "eta": eta, "voltage": u, "gamma1": gamma1,
        "gamma2": gamma2,
    }  # fmt: skip


def lyapunov(
    arm: TwoLinkArm, motors: Motors, q: np.ndarray, a: np.ndarray, eta: np.ndarray
) -> float:
    """``V = ½ aᵀ M a + ½ ηᵀ L η``."""
    m = mass_matrix(arm, q).real
    return 0.5 * float(a @ m @ a) + 0.5 * float(eta @ (np.asarray(motors.inductance) * eta))


def khatib_potential(
    k_att: np.ndarray, k_rep: float, influence: float, q: np.ndarray, goal: np.ndarray,
    rho: np.ndarray,
) -> float:
    """``U = ½ Σ k_att (q − q_d)² + Σ_{ρ < ρ_0} ½ k_rep (1/ρ − 1/ρ_0)²`` (Khatib 1986)."""
    inside = rho[rho < influence]
    repulsive = 0.5 * k_rep * float(np.sum((1.0 / inside - 1.0 / influence) ** 2))
    return 0.5 * float(np.sum(k_att * (q - goal) ** 2)) + repulsive


# ------------------------------------------------------------------------- the distances


def _samples(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)[:, None]
    return a + s * (b - a)


def _at(o: Obstacle, point: tuple[float, float], t: float) -> np.ndarray:
    return np.array(point) + np.array(o.velocity) * (t - o.appear_at)


def _boundary(o: Obstacle, t: float, n: int) -> tuple[np.ndarray, float, float]:
    """Samples of the obstacle's core boundary, its inflation and the samples' spacing."""
    if isinstance(o, Disc):
        angles = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        c = _at(o, o.center, t)
        points = c + o.radius * np.stack([np.cos(angles), np.sin(angles)], -1)
        return points, 0.0, 2.0 * math.pi * o.radius / n
    if isinstance(o, Segment):
        start, end = _at(o, o.start, t), _at(o, o.end, t)
        return _samples(start, end, n), 0.5 * o.thickness, float(np.linalg.norm(end - start)) / (
            n - 1
        )
    c, s = math.cos(o.angle), math.sin(o.angle)
    hx, hy = 0.5 * o.size[0], 0.5 * o.size[1]
    corners = [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
    centre = _at(o, o.center, t)
    world = [centre + np.array([c * u - s * v, s * u + c * v]) for u, v in corners]
    per_edge = n // 4
    edges = [_samples(world[e], world[(e + 1) % 4], per_edge) for e in range(4)]
    return np.concatenate(edges), 0.0, max(o.size) / (per_edge - 1)


def _inside(o: Obstacle, points: np.ndarray, t: float) -> np.ndarray:
    """Which points lie strictly inside the obstacle's core (a segment has no inside)."""
    if isinstance(o, Disc):
        return np.linalg.norm(points - _at(o, o.center, t), axis=-1) < o.radius
    if isinstance(o, Segment):
        return np.zeros(len(points), dtype=bool)
    c, s = math.cos(o.angle), math.sin(o.angle)
    rel = points - _at(o, o.center, t)
    u, v = c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]
    return (np.abs(u) < 0.5 * o.size[0]) & (np.abs(v) < 0.5 * o.size[1])


def brute_clearance(
    lengths: tuple[float, float],
    q: np.ndarray,
    obstacle: Obstacle,
    t: float,
    half_width: float,
    *,
    n_link: int = 2001,
    n_boundary: int = 4000,
) -> tuple[np.ndarray, np.ndarray]:
    """Both links' clearance (2,) by dense sampling, and the sampling's error bound (2,).

    Each link's centre line is sampled, and so is the obstacle's core boundary (circle, centre
    line, rectangle). A link point's signed distance is its distance to the nearest boundary
    sample, negative inside the core; the link's clearance is the least over its samples minus
    the inflation and ``half_width`` (``+inf`` before the obstacle appears). Sampling moves it by
    at most half a link step plus half a boundary step.
    """
    if t < obstacle.appear_at:
        return np.full(2, np.inf), np.zeros(2)
    l1, l2 = lengths
    elbow = np.array([l1 * math.cos(q[0]), l1 * math.sin(q[0])])
    tip = elbow + l2 * np.array([math.cos(q[0] + q[1]), math.sin(q[0] + q[1])])
    boundary, inflation, spacing = _boundary(obstacle, t, n_boundary)
    out, err = np.empty(2), np.empty(2)
    for k, (a, b) in enumerate(((np.zeros(2), elbow), (elbow, tip))):
        points = _samples(a, b, n_link)
        dist = np.concatenate([  # in blocks of link points: the pair distances fit in memory
            np.min(np.linalg.norm(block[:, None, :] - boundary[None, :, :], axis=-1), axis=1)
            for block in np.array_split(points, max(1, n_link // 200))
        ])  # fmt: skip
        signed = np.where(_inside(obstacle, points, t), -dist, dist)
        out[k] = signed.min() - inflation - half_width
        err[k] = 0.5 * np.linalg.norm(b - a) / (n_link - 1) + 0.5 * spacing
    return out, err


def sonar_reading_discs(
    lengths: tuple[float, float],
    q: tuple[float, float],
    discs: tuple[Disc, ...],
    t: float,
    *,
    half_width: float,
    sonar_range: float,
    sweep: bool,
) -> tuple[list[float], list[int], float]:
    """The documented reading (:mod:`plant.sensing`) of one state among discs, in plain Python.

    Returns the signed distances per joint, the nearest disc per joint (-1: none) and the
    least clearance.
    """
    l1, l2 = lengths
    elbow = (l1 * math.cos(q[0]), l1 * math.sin(q[0]))
    tip = (elbow[0] + l2 * math.cos(q[0] + q[1]), elbow[1] + l2 * math.sin(q[0] + q[1]))
    links = [((0.0, 0.0), elbow), (elbow, tip)]
    joints = [(0.0, 0.0), elbow]
    clear_min = math.inf
    d_out, nearest_out = [], []
    for j in (0, 1):
        best: tuple[float, int] | None = None  # (along, obstacle)
        nearest_side = {True: math.inf, False: math.inf}  # left (side > 0), right
        for link in (0, 1) if j == 0 else (1,):
            a, b = links[link]
            for k, disc in enumerate(discs):
                c = (
                    disc.center[0] + disc.velocity[0] * (t - disc.appear_at),
                    disc.center[1] + disc.velocity[1] * (t - disc.appear_at),
                )
                ab = (b[0] - a[0], b[1] - a[1])
                s = ((c[0] - a[0]) * ab[0] + (c[1] - a[1]) * ab[1]) / (ab[0] ** 2 + ab[1] ** 2)
                s = min(max(s, 0.0), 1.0)
                p = (a[0] + s * ab[0], a[1] + s * ab[1])
                towards = (c[0] - p[0], c[1] - p[1])
                dist = math.hypot(*towards)
                clearance = dist - disc.radius - half_width if t >= disc.appear_at else math.inf
                clear_min = min(clear_min, clearance)
                lever = (p[0] - joints[j][0], p[1] - joints[j][1])
                if math.hypot(*lever) <= 1e-12:
                    lever = ab
                cross = lever[0] * towards[1] - lever[1] * towards[0]
                scale = math.hypot(*lever) * dist
                side = cross / scale if scale > 1e-12 else float(np.sign(cross))
                along = clearance
                if sweep and clearance > 0.0:
                    along = clearance / abs(side) if side != 0.0 else math.inf
                if best is None or along < best[0]:
                    best = (along, k)
                nearest_side[side > 0.0] = min(nearest_side[side > 0.0], along)
        assert best is not None
        nearest_out.append(best[1] if best[0] <= sonar_range else -1)
        left, right = nearest_side[True], nearest_side[False]
        near, far = min(left, right), max(left, right)
        if near > sonar_range:
            d_out.append(sonar_range)
            continue
        # the documented balance (BALANCE = 0): towards the far reading as both sides near alike
        if near <= 0.0:
            d_out.append(-0.0 if left < right else 0.0)
            continue
        x = near / far if far < math.inf else 0.0
        magnitude = near + (sonar_range - near) * x * x * (3.0 - 2.0 * x)
        d_out.append(-magnitude if left < right else magnitude)
    return d_out, nearest_out, clear_min
