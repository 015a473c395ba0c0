"""The planner's sonar: signed distances per joint, the nearest obstacles, the clearance.

Joint 1 moves both links (its lever is taken from the base), joint 2 link 2 (from the elbow).
Each (link, obstacle) pair that joint moves gives a distance and a side: negative on the left
(the side the links sweep when ``q_i`` increases). With ``sweep`` the distance is the one along
the links' motion (the clearance over ``|sin|`` of the angle between the lever and the obstacle
direction; a pair changes side only where that distance is infinite), else the clearance.

The reading ``d_i`` is built from the nearest pair on each side, ``a`` the nearer and ``b`` the
farther distance (ours; the paper says only "the distance to the nearest obstacle")::

    d_i = ±(a + (δ − a) s(a / b)),   s(r) = smoothstep((r − BALANCE) / (1 − BALANCE)),

signed by the nearer side, ``+δ`` when nothing is within the range ``δ``. With obstacles on one
side only (``b = ∞``) this is the nearest distance itself; as both sides become equally near it
moves to ``±δ`` ("nothing to avoid on balance"), where the two far columns of the planner's table
agree, so ``d_i`` never jumps from one side to the other at a distance where the planner acts.
"""

from __future__ import annotations

import math

from fuzzyrled.jit import inline_kernel, kernel
from plant.kernels.geometry import CONTACT, clearance, link_obstacle, links

BALANCE = 0.0
"""Ratio nearer / farther side distance above which the reading moves towards ``±δ`` (ours)."""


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


@inline_kernel
def _keep(best, k, left, right, along, side, i):
    """One joint's nearest reading and nearest per side after obstacle ``i`` at ``along``."""
    if along < best:
        best, k = along, i
    if side > 0.0:
        left = min(left, along)
    else:
        right = min(right, along)
    return best, k, left, right


@kernel
def balanced(left, right, delta):
    """The signed reading ``d`` [m] from the nearest distances on the left and on the right."""
    if left < right:
        near, far, sign = left, right, -1.0
    else:
        near, far, sign = right, left, 1.0
    if not near <= delta:  # nothing in range (or NaN: read as nothing, the watch stops the run)
        return delta
    if near <= 0.0:  # in contact: the watch stops the run
        return sign * 0.0
    ratio = near / far if far < math.inf else 0.0
    x = (ratio - BALANCE) / (1.0 - BALANCE)
    x = min(max(x, 0.0), 1.0)
    s = x * x * (3.0 - 2.0 * x)
    return sign * (near + (delta - near) * s)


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
        ``d_i`` [m] in ``[-δ, δ]``, the index of the nearest obstacle each joint reads (``-1``:
        none within range), and the least clearance of both links to every obstacle [m].
    """
    u1x, u1y, u2x, u2y = links(sensor.l1, sensor.l2, q1, q2)
    left1, right1, left2, right2 = math.inf, math.inf, math.inf, math.inf
    best1, best2 = math.inf, math.inf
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
                    best1, k1, left1, right1 = _keep(best1, k1, left1, right1, along, side, i)
                else:
                    best2, k2, left2, right2 = _keep(best2, k2, left2, right2, along, side, i)
    delta = sensor.range
    if not best1 <= delta:
        k1 = -1
    if not best2 <= delta:
        k2 = -1
    d1 = balanced(left1, right1, delta)
    d2 = balanced(left2, right2, delta)
    return d1, d2, k1, k2, least
