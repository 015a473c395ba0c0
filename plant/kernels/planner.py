"""The planner's force ``F_art`` per joint: the fuzzy table, or the potential-field baseline.

The fuzzy planner is one two-input table per joint (a :class:`plant.params.JointTable`: the
ruleset's :class:`fuzzyrled.table.Table` and ``F_max``), read by the table path's own kernel
(:func:`fuzzyrled.table.lookup`) at the joint's signed distance ``d`` and position error
``e = q − q_d``.
The ``apf`` baseline replaces it by ``−∇U`` of an analytic potential (:func:`potential_force`).
"""

from __future__ import annotations

import math

from fuzzyrled.jit import inline_kernel, kernel
from fuzzyrled.table import lookup
from plant.kernels.control import APF, ATTRACTION_ONLY
from plant.kernels.geometry import clearance, link_obstacle, links
from plant.kernels.sonar import sense


@kernel
def _clamp(x, lo, hi):
    """``x`` clamped to ``[lo, hi]`` (NaN stays NaN)."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@inline_kernel
def table_force(joint, d, e):
    """One joint's ``F_art`` [N m] at distance ``d`` [m] and error ``e`` [rad].

    The ruleset's own table (:func:`fuzzyrled.table.lookup`, with its clamps, no-fire value and
    clip) times the joint's ``F_max``.
    """
    return lookup(joint.table, d, e)[0] * joint.f_max


@kernel
def _clearance_at(sensor, obstacles, i, link, q1, q2, t):
    """Clearance [m] of ``link`` (0, 1) to obstacle ``i`` at angles ``(q1, q2)``."""
    u1x, u1y, u2x, u2y = links(sensor.l1, sensor.l2, q1, q2)
    if link == 0:
        dist = link_obstacle(obstacles[i], 0.0, 0.0, u1x, u1y, t)[0]
    else:
        dist = link_obstacle(obstacles[i], u1x, u1y, u2x, u2y, t)[0]
    return clearance(obstacles[i], dist, sensor.half_width, t)


@kernel
def _repulsion(apf, rho):
    """``k_rep (1/ρ − 1/ρ_0) / ρ²`` inside the influence ``ρ_0``, 0 outside (and for ρ = inf)."""
    if not rho < apf.influence:
        return 0.0
    r = max(rho, apf.min_clearance)
    return apf.k_rep * (1.0 / r - 1.0 / apf.influence) / (r * r)


@kernel
def potential_force(apf, sensor, obstacles, goal, q1, q2, t):
    """``F_art = −∇U`` of the potential field at ``(q1, q2)``, clipped to ``±F_max``.

    ``U = ½ Σ k_att (q − q_d)² + Σ_{links, obstacles} ½ k_rep (1/ρ − 1/ρ_0)²`` (Khatib 1986);
    ``∇ρ`` by a central difference of the exact clearance (step ``apf.step`` rad), set to 0
    where it is not finite (an obstacle not yet there).
    """
    f1 = -apf.k_att[0] * (q1 - goal[0])
    f2 = -apf.k_att[1] * (q2 - goal[1])
    h = apf.step
    for i in range(obstacles.shape[0]):
        for link in range(2):
            rho = _clearance_at(sensor, obstacles, i, link, q1, q2, t)
            weight = _repulsion(apf, rho)
            if weight == 0.0:
                continue
            up1 = _clearance_at(sensor, obstacles, i, link, q1 + h, q2, t)
            down1 = _clearance_at(sensor, obstacles, i, link, q1 - h, q2, t)
            up2 = _clearance_at(sensor, obstacles, i, link, q1, q2 + h, t)
            down2 = _clearance_at(sensor, obstacles, i, link, q1, q2 - h, t)
            grad1 = (up1 - down1) / (2.0 * h)
            grad2 = (up2 - down2) / (2.0 * h)
            f1 += weight * (grad1 if math.isfinite(grad1) else 0.0)
            f2 += weight * (grad2 if math.isfinite(grad2) else 0.0)
    return _clamp(f1, -apf.f_max[0], apf.f_max[0]), _clamp(f2, -apf.f_max[1], apf.f_max[1])


@kernel
def forces(row, q1, q2, t):
    """Both joints' ``F_art`` [N m] of the row's controller kind at ``(q1, q2)``, time ``t``.

    Returns ``(f1, f2, d1, d2, nearest1, nearest2, clearance)`` (the sonar reading too).
    """
    ctl = row.dynamics.controller
    d1, d2, k1, k2, least = sense(row.sensor, row.obstacles, q1, q2, t)
    if ctl.kind == APF:
        f1, f2 = potential_force(row.apf, row.sensor, row.obstacles, ctl.goal, q1, q2, t)
        return f1, f2, d1, d2, k1, k2, least
    r1, r2 = d1, d2
    if ctl.kind == ATTRACTION_ONLY:  # the planner sees nothing
        r1 = r2 = row.sensor.range
    f1 = table_force(row.planner[0], r1, q1 - ctl.goal[0])
    f2 = table_force(row.planner[1], r2, q2 - ctl.goal[1])
    return f1, f2, d1, d2, k1, k2, least
