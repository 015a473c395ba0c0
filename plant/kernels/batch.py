"""Batch kernels: one scalar kernel of this package applied to each of ``N`` rows.

The numpy API of :mod:`plant` (:class:`plant.arm.TwoLinkArm`'s methods, :class:`plant.motor.Motors`,
the controller of :mod:`plant.robust`, the baselines, the sonar, :mod:`plant.analysis`) converts
its arguments at the boundary into C-contiguous float rows -- joint pairs ``(N, 2)``, states
``(N, 8)``, times ``(N,)`` -- and calls one kernel here, which loops over the rows, calls the
scalar kernel on each and writes into the caller's ``out``. So a number the figures or a user
read is the number the simulator computed, row by row, with no second transcription.

Every kernel reads the joint angles of row ``r`` as ``q[r, 0], q[r, 1]``: a state array
``(N, 8)`` may stand for ``q``.
"""

from __future__ import annotations

from fuzzyrled.jit import kernel
from plant.kernels import arm as arm_k
from plant.kernels import control as control_k
from plant.kernels import geometry as geometry_k
from plant.kernels import motor as motor_k
from plant.kernels import planner as planner_k
from plant.kernels import sonar as sonar_k

# ---------------------------------------------------------------------------------- the arm


@kernel
def mass(arm, q, out):
    """``M(q)`` of each row into ``out (N, 2, 2)`` [kg m²]."""
    for r in range(q.shape[0]):
        m11, m12, m22 = arm_k.mass(arm, q[r, 1])
        out[r, 0, 0], out[r, 0, 1], out[r, 1, 0], out[r, 1, 1] = m11, m12, m12, m22


@kernel
def coriolis(arm, q, qd, out):
    """``C(q, q̇)`` of each row into ``out (N, 2, 2)`` [kg m²/s], column ``j`` as ``C e_j``."""
    for r in range(q.shape[0]):
        c11, c21 = arm_k.coriolis_times(arm, q[r, 1], qd[r, 0], qd[r, 1], 1.0, 0.0)
        c12, c22 = arm_k.coriolis_times(arm, q[r, 1], qd[r, 0], qd[r, 1], 0.0, 1.0)
        out[r, 0, 0], out[r, 0, 1], out[r, 1, 0], out[r, 1, 1] = c11, c12, c21, c22


@kernel
def gravity(arm, q, out):
    """``G(q)`` of each row into ``out (N, 2)`` [N m]."""
    for r in range(q.shape[0]):
        out[r, 0], out[r, 1] = arm_k.gravity(arm, q[r, 0], q[r, 1])


@kernel
def friction(arm, qd, out):
    """``F(q̇)`` of each row into ``out (N, 2)`` [N m]."""
    for r in range(qd.shape[0]):
        out[r, 0], out[r, 1] = arm_k.friction(arm, qd[r, 0], qd[r, 1])


@kernel
def forward_dynamics(arm, q, qd, tau, tau_d, out):
    """``q̈ = M⁻¹ (τ − τ_d − C q̇ − G − F)`` of each row into ``out (N, 2)`` [rad/s²]."""
    for r in range(q.shape[0]):
        out[r, 0], out[r, 1] = arm_k.forward_dynamics(
            arm, q[r, 0], q[r, 1], qd[r, 0], qd[r, 1], tau[r, 0] - tau_d[r, 0],
            tau[r, 1] - tau_d[r, 1],
        )  # fmt: skip


@kernel
def inverse_dynamics(arm, q, qd, qdd, tau_d, out):
    """``τ = M q̈ + C q̇ + G + F + τ_d`` of each row into ``out (N, 2)`` [N m]."""
    for r in range(q.shape[0]):
        q1, q2, qd1, qd2 = q[r, 0], q[r, 1], qd[r, 0], qd[r, 1]
        m11, m12, m22 = arm_k.mass(arm, q2)
        c1, c2 = arm_k.coriolis_times(arm, q2, qd1, qd2, qd1, qd2)
        g1, g2 = arm_k.gravity(arm, q1, q2)
        f1, f2 = arm_k.friction(arm, qd1, qd2)
        out[r, 0] = m11 * qdd[r, 0] + m12 * qdd[r, 1] + c1 + g1 + f1 + tau_d[r, 0]
        out[r, 1] = m12 * qdd[r, 0] + m22 * qdd[r, 1] + c2 + g2 + f2 + tau_d[r, 1]


@kernel
def kinetic_energy(arm, q, v, out):
    """``½ vᵀ M(q) v`` of each row into ``out (N,)`` [J]."""
    for r in range(q.shape[0]):
        out[r] = arm_k.kinetic_energy(arm, q[r, 1], v[r, 0], v[r, 1])


@kernel
def potential_energy(arm, q, out):
    """The gravitational potential energy of each row into ``out (N,)`` [J]."""
    for r in range(q.shape[0]):
        out[r] = arm_k.potential_energy(arm, q[r, 0], q[r, 1])


@kernel
def kinematics(l1, l2, q, out):
    """Elbow and tip of each row into ``out (N, 2, 2)`` (``[r, point, xy]``) [m]."""
    for r in range(q.shape[0]):
        u1x, u1y, u2x, u2y = geometry_k.links(l1, l2, q[r, 0], q[r, 1])
        out[r, 0, 0], out[r, 0, 1] = u1x, u1y
        out[r, 1, 0], out[r, 1, 1] = u1x + u2x, u1y + u2y


# ------------------------------------------------------------------------------- the motors


@kernel
def torque(motor, current, out):
    """``τ = N K_T I`` of each row into ``out (N, 2)`` [N m]."""
    for r in range(current.shape[0]):
        out[r, 0], out[r, 1] = motor_k.torque(motor, current[r, 0], current[r, 1])


@kernel
def current_rate(motor, current, qd, voltage, u_d, out):
    """``İ = (u − u_d − R I − N K_e q̇) / L`` of each row into ``out (N, 2)`` [A/s]."""
    for r in range(current.shape[0]):
        out[r, 0], out[r, 1] = motor_k.current_rate(
            motor, current[r, 0], current[r, 1], qd[r, 0], qd[r, 1], voltage[r, 0],
            voltage[r, 1], u_d[r, 0], u_d[r, 1],
        )  # fmt: skip


# --------------------------------------------------------------------------- the controller


@kernel
def robust_term(x, rho1, rho2, eps, out):
    """``γ = W x ρ / (‖W x‖ + ε)`` of each row ``x (N, 2)`` into ``out (N, 2)``."""
    for r in range(x.shape[0]):
        out[r, 0], out[r, 1] = control_k.robust_term(x[r, 0], x[r, 1], rho1, rho2, eps)


@kernel
def control(ctl, states, forces, out):
    """The controller at each state ``(N, 8)`` with force ``(N, 2)`` into ``out (N, 14)``.

    Columns: the 12 outputs of :func:`plant.kernels.control.control` (``u``, ``I_d``, ``İ_d``,
    ``a``, ``η``, ``γ_2`` per joint), then ``γ_1`` per joint.
    """
    for r in range(states.shape[0]):
        x = states[r]
        f1, f2 = forces[r, 0], forces[r, 1]
        values = control_k.control(ctl, x, f1, f2)
        for j in range(12):
            out[r, j] = values[j]
        gamma = control_k.desired_current(ctl, x[0], x[1], x[2], x[3], f1, f2)
        out[r, 12], out[r, 13] = gamma[4], gamma[5]


@kernel
def lyapunov(arm, motor, q, a, eta, out):
    """``V = ½ aᵀ M(q) a + ½ ηᵀ L η`` of each row into ``out (N,)`` [J]."""
    ell = motor.inductance
    for r in range(q.shape[0]):
        kinetic = arm_k.kinetic_energy(arm, q[r, 1], a[r, 0], a[r, 1])
        out[r] = kinetic + 0.5 * (ell[0] * eta[r, 0] * eta[r, 0] + ell[1] * eta[r, 1] * eta[r, 1])


@kernel
def potential_force(apf, sensor, obstacles, goal, q, t, out):
    """The potential field's ``F_art`` of each row ``q (N, 2)``, ``t (N,)`` into ``out (N, 2)``."""
    for r in range(q.shape[0]):
        out[r, 0], out[r, 1] = planner_k.potential_force(
            apf, sensor, obstacles, goal, q[r, 0], q[r, 1], t[r]
        )


# ---------------------------------------------------------------------- obstacles and sonar


@kernel
def positions(obstacles, t, out):
    """Each obstacle's reference point at each time ``t (N,)`` into ``out (N, n, 2)`` [m]."""
    for r in range(t.shape[0]):
        for i in range(obstacles.shape[0]):
            out[r, i, 0], out[r, i, 1] = geometry_k.position(obstacles[i], t[r])


@kernel
def clearances(sensor, obstacles, q, t, out):
    """Clearance of each link to each obstacle at each row into ``out (N, 2, n)`` [m]."""
    for r in range(q.shape[0]):
        u1x, u1y, u2x, u2y = geometry_k.links(sensor.l1, sensor.l2, q[r, 0], q[r, 1])
        for i in range(obstacles.shape[0]):
            o = obstacles[i]
            d1 = geometry_k.link_obstacle(o, 0.0, 0.0, u1x, u1y, t[r])[0]
            d2 = geometry_k.link_obstacle(o, u1x, u1y, u2x, u2y, t[r])[0]
            out[r, 0, i] = geometry_k.clearance(o, d1, sensor.half_width, t[r])
            out[r, 1, i] = geometry_k.clearance(o, d2, sensor.half_width, t[r])


@kernel
def sense(sensor, obstacles, q, t, d, nearest, clearance):
    """The sonar at each row: ``d (N, 2)`` [m], ``nearest (N, 2)``, ``clearance (N,)`` [m]."""
    for r in range(q.shape[0]):
        d1, d2, k1, k2, least = sonar_k.sense(sensor, obstacles, q[r, 0], q[r, 1], t[r])
        d[r, 0], d[r, 1], nearest[r, 0], nearest[r, 1], clearance[r] = d1, d2, k1, k2, least
