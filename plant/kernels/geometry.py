"""Distances between a link (a segment from the base or the elbow) and one obstacle.

Kernels on floats (:mod:`fuzzyrled.jit`). An obstacle is one row of an array of dtype
:data:`plant.params.OBSTACLE` (the obstacle kinds of :mod:`plant.obstacles`, one
representation): its reference point at appearance (disc or box centre, segment start) moves
with its velocity; a disc is inflated by its radius, a segment by half its thickness; a box has
half sides ``extent`` and the cos and sin of its angle. :func:`link_obstacle` dispatches on the
kind and returns, for one link, the core distance, the closest link point and the vector from it
to the obstacle point the side is taken on.
"""

from __future__ import annotations

import math

from fuzzyrled.jit import kernel

DISC, SEGMENT, BOX = 0, 1, 2
"""Obstacle kinds, as :data:`plant.params.OBSTACLE`'s ``kind`` field holds them."""

CONTACT = 1e-12
"""Distance [m] below which two points touch (the side is then taken elsewhere)."""


@kernel
def point_segment(px, py, ax, ay, abx, aby, ab_square):
    """The point of the segment ``a + s ab`` (``s`` in [0, 1]) closest to ``p``; its distance.

    Returns ``(cx, cy, distance)``; ``ab_square`` is ``|ab|²`` (``inf`` for a point segment).
    """
    s = ((px - ax) * abx + (py - ay) * aby) / ab_square
    s = max(s, 0.0)
    s = min(s, 1.0)
    cx, cy = ax + s * abx, ay + s * aby
    ox, oy = px - cx, py - cy
    return cx, cy, math.sqrt(ox * ox + oy * oy)


@kernel
def segment_segment(a0x, a0y, a1x, a1y, b0x, b0y, b1x, b1y):
    """Closest points on ``[a0, a1]`` and ``[b0, b1]`` and their distance (0 where they cross).

    Returns ``(pax, pay, pbx, pby, distance)``.
    """
    dax, day = a1x - a0x, a1y - a0y
    dbx, dby = b1x - b0x, b1y - b0y
    da_square = dax * dax + day * day
    if da_square == 0.0:
        da_square = math.inf
    db_square = dbx * dbx + dby * dby
    if db_square == 0.0:
        db_square = math.inf
    on_a0x, on_a0y, dist = point_segment(b0x, b0y, a0x, a0y, dax, day, da_square)
    pax, pay, pbx, pby = on_a0x, on_a0y, b0x, b0y
    on_a1x, on_a1y, dist1 = point_segment(b1x, b1y, a0x, a0y, dax, day, da_square)
    on_b0x, on_b0y, dist2 = point_segment(a0x, a0y, b0x, b0y, dbx, dby, db_square)
    on_b1x, on_b1y, dist3 = point_segment(a1x, a1y, b0x, b0y, dbx, dby, db_square)
    if dist1 < dist:  # the first of the least of the four end-point distances
        dist, pax, pay, pbx, pby = dist1, on_a1x, on_a1y, b1x, b1y
    if dist2 < dist:
        dist, pax, pay, pbx, pby = dist2, a0x, a0y, on_b0x, on_b0y
    if dist3 < dist:
        dist, pax, pay, pbx, pby = dist3, a1x, a1y, on_b1x, on_b1y
    w0x, w0y = b0x - a0x, b0y - a0y
    w1x, w1y = b1x - a0x, b1y - a0y
    cross_a0 = dax * w0y - day * w0x
    cross_a1 = dax * w1y - day * w1x
    z0x, z0y = a0x - b0x, a0y - b0y
    z1x, z1y = a1x - b0x, a1y - b0y
    cross_b0 = dbx * z0y - dby * z0x
    cross_b1 = dbx * z1y - dby * z1x
    if cross_a0 * cross_a1 < 0.0 and cross_b0 * cross_b1 < 0.0:  # a proper crossing
        num = w0x * dby - w0y * dbx
        den = dax * dby - day * dbx
        if den == 0.0:
            den = math.inf
        f = num / den
        mx, my = a0x + f * dax, a0y + f * day
        return mx, my, mx, my, 0.0
    return pax, pay, pbx, pby, dist


@kernel
def _segment_core(sx, sy, ex, ey, bx, by, extent_x, extent_y):
    """Link ``[s, e]`` against the segment from ``b`` along ``extent``."""
    px, py, ox, oy, dist = segment_segment(sx, sy, ex, ey, bx, by, bx + extent_x, by + extent_y)
    if dist <= CONTACT:  # touching: the side is taken on the segment's midpoint
        ox, oy = bx + 0.5 * extent_x, by + 0.5 * extent_y
    tx, ty = ox - px, oy - py
    return dist, px, py, tx, ty, math.sqrt(tx * tx + ty * ty)


@kernel
def _inside_depth(u0, v0, du, dv, hx, hy):
    """Least ``max(|u| − hx, |v| − hy)`` along the link ``(u0, v0) + s (du, dv)``, and its ``s``.

    The function is convex and piecewise linear in ``s``: its minimum over [0, 1] lies at an end
    or where one of the four lines ``u = 0``, ``v = 0``, ``|u| − hx = |v| − hy`` is crossed.
    """
    c = hx - hy
    best, where = math.inf, 0.0
    for k in range(8):
        if k == 0:
            s = 0.0
        elif k == 1:
            s = 1.0
        else:
            if k == 2:
                num, den = -u0, du
            elif k == 3:
                num, den = -v0, dv
            elif k == 4:
                num, den = c - u0 - v0, du + dv
            elif k == 5:
                num, den = -c - u0 - v0, du + dv
            elif k == 6:
                num, den = c - u0 + v0, du - dv
            else:
                num, den = -c - u0 + v0, du - dv
            if den == 0.0:
                den = math.inf
            s = num / den
            s = s if s > 0.0 else 0.0
            s = s if s < 1.0 else 1.0
        u = u0 + s * du
        v = v0 + s * dv
        g = max(abs(u) - hx, abs(v) - hy)
        if k == 0 or g < best:
            best, where = g, s
    return best, where


@kernel
def _box_core(sx, sy, ex, ey, vx, vy, cx, cy, hx, hy, cos, sin):
    """Link ``[s, e]`` (vector ``v``) against the box at ``c``; the distance is < 0 inside."""
    dist = math.inf
    px, py, ox, oy = 0.0, 0.0, 0.0, 0.0
    # corners centre + R (signs * half), counter-clockwise from (+, +); edge e to e + 1
    wx, wy = hx, hy
    ax, ay = cx + (cos * wx - sin * wy), cy + (sin * wx + cos * wy)
    for e in range(4):
        if e == 0:
            wx, wy = -hx, hy
        elif e == 1:
            wx, wy = -hx, -hy
        elif e == 2:
            wx, wy = hx, -hy
        else:
            wx, wy = hx, hy
        bx, by = cx + (cos * wx - sin * wy), cy + (sin * wx + cos * wy)
        epx, epy, eox, eoy, d = segment_segment(sx, sy, ex, ey, ax, ay, bx, by)
        if e == 0 or d < dist:
            dist, px, py, ox, oy = d, epx, epy, eox, eoy
        ax, ay = bx, by
    # the link in the box's frame: rotated by -angle
    nsin = -sin
    rx, ry = sx - cx, sy - cy
    u0, v0 = cos * rx - nsin * ry, nsin * rx + cos * ry
    du, dv = cos * vx - nsin * vy, nsin * vx + cos * vy
    depth, s = _inside_depth(u0, v0, du, dv, hx, hy)
    if depth < 0.0:  # the centre line enters the box: the side is taken on the centre
        dist = depth
        px, py = sx + s * vx, sy + s * vy
        ox, oy = cx, cy
    tx, ty = ox - px, oy - py
    return dist, px, py, tx, ty, math.sqrt(tx * tx + ty * ty)


@kernel
def position(obstacle, t):
    """The obstacle's reference point at time ``t`` [s], [m]: it moves until ``stop_at``.

    ``ref + vel (min(t, stop_at) − appear_at)``, also before it appears (the clearance, not the
    position, says whether it is there).
    """
    elapsed = min(t, obstacle.stop_at) - obstacle.appear_at
    return obstacle.ref_x + obstacle.vel_x * elapsed, obstacle.ref_y + obstacle.vel_y * elapsed


@kernel
def link_obstacle(obstacle, sx, sy, vx, vy, t):
    """One link ``s + [0, 1] v`` against one obstacle at time ``t``.

    Returns ``(dist, px, py, tx, ty, reach)``: the core distance [m] (centre line to the
    obstacle's core shape, negative inside a box), the closest link point ``p``, the vector
    ``t`` from it to the obstacle point the side is taken on, and ``reach = |t|``. The clearance
    is ``dist − inflation − half-width``.
    """
    cx, cy = position(obstacle, t)
    if obstacle.kind == DISC:
        square = vx * vx + vy * vy
        safe = math.inf if square == 0.0 else square
        px, py, reach = point_segment(cx, cy, sx, sy, vx, vy, safe)
        return reach, px, py, cx - px, cy - py, reach
    fx, fy = sx + vx, sy + vy
    if obstacle.kind == SEGMENT:
        return _segment_core(sx, sy, fx, fy, cx, cy, obstacle.extent_x, obstacle.extent_y)
    return _box_core(
        sx, sy, fx, fy, vx, vy, cx, cy, obstacle.extent_x, obstacle.extent_y, obstacle.cos,
        obstacle.sin,
    )  # fmt: skip


@kernel
def clearance(obstacle, dist, half_width, t):
    """Surface-to-surface clearance [m] for a core distance; ``inf`` before the obstacle appears."""
    if t < obstacle.appear_at:
        return math.inf
    return dist - obstacle.inflation - half_width


@kernel
def links(l1, l2, q1, q2):
    """The two links as ``(start, vector)``: ``(0, 0) + u1`` and ``elbow + u2``.

    Returns ``(u1x, u1y, u2x, u2y)``: the elbow is ``u1``, the tip ``u1 + u2``.
    """
    a2 = q1 + q2
    return math.cos(q1) * l1, math.sin(q1) * l1, math.cos(a2) * l2, math.sin(a2) * l2
