"""The planner's sonar: signed distances per joint, the nearest obstacles, the clearance.

Joint 1 moves both links (its lever is taken from the base), joint 2 link 2 (from the elbow).
For each joint the reading is the least distance over the links it moves and the obstacles that
have appeared, signed by the side of the link the obstacle lies on: negative on the left (the
side the links sweep when ``q_i`` increases), ``+δ`` when nothing is within the range ``δ``. With
``sweep`` the distance is the one along the links' motion (the clearance over ``|sin|`` of the
angle between the lever and the obstacle direction), else the clearance itself.
"""

from __future__ import annotations

import math

from fuzzyrled.jit import kernel
from plant.kernels.geometry import CONTACT, clearance, link_obstacle, links


@kernel
def _side(lx, ly, tx, ty, length, reach):
    """The sine of the angle from the lever ``l`` to the obstacle direction ``t`` (sign if tiny)."""
    cross = lx * ty
    cross -= ly * tx
    scale = length * reach
    if scale > CONTACT:
        return cross / scale
    if cross > 0.0:
        return 1.0
    if cross < 0.0:
        return -1.0
    return cross  # 0 or NaN, as np.sign


@kernel
def sense(sensor, obstacles, q1, q2, t):
    """Signed distances, nearest obstacles and clearance at angles ``(q1, q2)`` [rad], ``t`` [s].

    Parameters
    ----------
    sensor : plant.params.SensorRecord
    obstacles : ndarray of plant.params.OBSTACLE, shape (n,)

    Returns
    -------
    (d1, d2, nearest1, nearest2, clearance)
        ``d_i`` [m] in ``[-δ, δ]``, the index of the obstacle each joint reads (``-1``: none
        within range), and the least clearance of both links to every obstacle [m].
    """
    u1x, u1y, u2x, u2y = links(sensor.l1, sensor.l2, q1, q2)
    best1, best2 = math.inf, math.inf
    side1, side2 = 0.0, 0.0
    k1, k2 = -1, -1
    least = math.inf
    for link in range(2):
        if link == 0:
            sx, sy, vx, vy = 0.0, 0.0, u1x, u1y
        else:
            sx, sy, vx, vy = u1x, u1y, u2x, u2y
        for i in range(obstacles.shape[0]):
            obstacle = obstacles[i]
            dist, px, py, tx, ty, reach = link_obstacle(obstacle, sx, sy, vx, vy, t)
            c = clearance(obstacle, dist, sensor.half_width, t)
            least = min(least, c)
            for joint in range(2):
                if joint == 1 and link == 0:
                    continue
                lx, ly = (px, py) if joint == 0 else (px - u1x, py - u1y)
                length = math.sqrt(lx * lx + ly * ly)
                if length <= CONTACT:
                    lx, ly, length = vx, vy, math.sqrt(vx * vx + vy * vy)
                side = _side(lx, ly, tx, ty, length, reach)
                along = c
                if sensor.sweep and c > 0.0:
                    cosine = abs(side)
                    along = c / cosine if cosine > 0.0 else math.inf
                if joint == 0:
                    if along < best1:
                        best1, side1, k1 = along, side, i
                elif along < best2:
                    best2, side2, k2 = along, side, i
    delta = sensor.range
    if best1 > delta:
        d1, k1 = delta, -1
    else:
        d1 = math.copysign(max(best1, 0.0), 0.0 - side1)
    if best2 > delta:
        d2, k2 = delta, -1
    else:
        d2 = math.copysign(max(best2, 0.0), 0.0 - side2)
    return d1, d2, k1, k2, least
