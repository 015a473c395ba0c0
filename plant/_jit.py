"""numba kernels of the closed loop and of RADAU5 for one run (see :mod:`plant.compiled`).

Importing this module imports numba; :mod:`plant.compiled` does so only when a run uses it.
Every kernel is a transcription of the numpy code it stands for, operation by operation and in
the same order (no ``fastmath``: IEEE arithmetic as written). The results agree with the numpy
path to rounding, and mostly to the bit: sin, cos and tanh are libm's here and numpy's own SIMD
versions there, which differ by an ulp now and then. The kernels:

- the sonar: :meth:`plant.sensing._Plan.disc_probes` (discs) and
  :meth:`plant.sensing._Plan.general_probes` (any other set: :func:`plant.geometry._segment_core`,
  :func:`plant.geometry._box_core`), then :func:`plant.sensing._probe_reading`;
- the fuzzy planner: :func:`fuzzyrled.kernels._few` with the ruleset's policies, times ``F_max``;
- the robust controller without tracking: :class:`plant.robust.RobustController`, and the
  ``attraction_only`` and ``torque_only`` baselines of :mod:`plant.baselines`;
- the plant: :meth:`plant.arm.TwoLinkArm.forward_dynamics`, :meth:`plant.motor.Motors.current_rate`,
  :class:`plant.loop.Disturbance`;
- the integrator: :class:`plant.integrate.StackedRadau` for one member.

The parameters travel as a tuple of float64 arrays laid out by :mod:`plant.compiled`; the index
constants below name their entries.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from plant.integrate import _MU_REAL as _MU_REAL_EIGEN
from plant.integrate import _RADAU_A, _RADAU_C, _RADAU_E, _RADAU_P

# ------------------------------------------------------------------ layout of the parameters
# geo: link lengths, half-width, sonar range, sweep (1.0 / 0.0), number of obstacles
G_L1, G_L2, G_HW, G_RANGE, G_SWEEP, G_N = range(6)
# obs (n, 11), one row per obstacle in the caller's order: reference point at appearance (disc
# or box centre, segment start), velocity, appear_at, inflation (radius, half thickness, 0 for a
# box), kind, extent (segment end - start, box half sides, 0 for a disc), cos and sin of the
# box's angle (1 and 0 otherwise)
O_RX, O_RY, O_VX, O_VY, O_APPEAR, O_INFL, O_KIND, O_EX, O_EY, O_COS, O_SIN = range(11)
O_SIZE = 11
K_DISC, K_SEGMENT, K_BOX = 0.0, 1.0, 2.0
# fuzzy meta (per joint): which input is the table's row, the clamps (NaN: none), the no-fire
# value, the output clip (NaN: none), den bilinear, weighted average, F_max
(
    F_D_IS_ROW, F_CLAMP_R, F_CLAMP_R_HI, F_CLAMP_C, F_CLAMP_C_HI, F_HAS_CLAMP_R, F_HAS_CLAMP_C,
    F_FILL, F_CLIP_LO, F_CLIP_HI, F_HAS_CLIP, F_DEN_BILINEAR, F_AVERAGE, F_FMAX, F_NCOLS,
) = range(15)  # fmt: skip
F_SIZE = 15
# robust controller: per-joint pairs at 2 j, 2 j + 1, then scalars
(
    C_KD, C_K1, C_RHO1, C_R, C_L, C_EMF, C_KP, C_G, C_VISC, C_COUL, C_GOAL,
) = range(0, 22, 2)  # fmt: skip
C_EPS1, C_RHO2, C_EPS2, C_FILTER, C_COUPLING, C_ILIM, C_ULIM, C_VCOUL, C_KIND = range(22, 31)
C_SIZE = 31
# controller kinds (``controller.kind``): the paper's, and two baselines of plant.baselines
KIND_PAPER, KIND_ATTRACTION_ONLY, KIND_TORQUE_ONLY = 0.0, 1.0, 2.0
# plant: per-joint pairs, then the arm's scalars
(
    P_KT, P_EMF, P_R, P_L, P_VISC, P_COUL, P_TAU_A, P_TAU_F, P_U_A, P_U_F,
) = range(0, 20, 2)  # fmt: skip
P_ALPHA, P_BETA, P_DELTA, P_G1, P_G2, P_VCOUL = range(20, 26)
P_SIZE = 26

_CONTACT = 1e-12
_TWO_PI = 2.0 * np.pi

_kernel = njit(cache=True, nogil=True)  # IEEE arithmetic as written (no fastmath), cached on disk


# ----------------------------------------------------------------------------------- the sonar
#
# The numpy sonar computes the discs of an all-disc set by ``_Plan.disc_probes`` and every other
# set by ``_Plan.general_probes`` (``_geometry``), discs included. For a disc both take the same
# operations in the same order (the closest point of the link to the centre; the tests check
# that the two numpy paths agree to the bit), so one disc core serves both here.


@_kernel
def _point_segment(px, py, ax, ay, abx, aby, ab_square):
    """``_point_segment``: the point of ``a + s ab`` closest to ``p`` and its distance."""
    s = ((px - ax) * abx + (py - ay) * aby) / ab_square
    s = max(s, 0.0)
    s = min(s, 1.0)
    cx, cy = ax + s * abx, ay + s * aby
    ox, oy = px - cx, py - cy
    return cx, cy, math.sqrt(ox * ox + oy * oy)


@_kernel
def _segment_segment(a0x, a0y, a1x, a1y, b0x, b0y, b1x, b1y):
    """``_segment_segment``: closest points on ``[a0, a1]`` and ``[b0, b1]``, their distance."""
    dax, day = a1x - a0x, a1y - a0y
    dbx, dby = b1x - b0x, b1y - b0y
    da_square = dax * dax + day * day
    if da_square == 0.0:
        da_square = math.inf
    db_square = dbx * dbx + dby * dby
    if db_square == 0.0:
        db_square = math.inf
    on_a0x, on_a0y, dist = _point_segment(b0x, b0y, a0x, a0y, dax, day, da_square)
    pax, pay, pbx, pby = on_a0x, on_a0y, b0x, b0y
    on_a1x, on_a1y, dist1 = _point_segment(b1x, b1y, a0x, a0y, dax, day, da_square)
    on_b0x, on_b0y, dist2 = _point_segment(a0x, a0y, b0x, b0y, dbx, dby, db_square)
    on_b1x, on_b1y, dist3 = _point_segment(a1x, a1y, b0x, b0y, dbx, dby, db_square)
    # np.argmin over the four: the first of the least
    if dist1 < dist:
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


@_kernel
def _segment_core(sx, sy, ex, ey, bx, by, extent_x, extent_y):
    """``_segment_core``: link ``[s, e]`` against the segment from ``b`` along ``extent``.

    Returns ``(dist, on_link x, y, towards x, y, reach)``.
    """
    px, py, ox, oy, dist = _segment_segment(sx, sy, ex, ey, bx, by, bx + extent_x, by + extent_y)
    if dist <= _CONTACT:  # touching: the side is taken on the midpoint
        ox, oy = bx + 0.5 * extent_x, by + 0.5 * extent_y
    tx, ty = ox - px, oy - py
    return dist, px, py, tx, ty, math.sqrt(tx * tx + ty * ty)


@_kernel
def _inside_depth(u0, v0, du, dv, hx, hy):
    """``_box_inside_depth``: min of ``max(|u| - hx, |v| - hy)`` along the link, and where."""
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
            s = s if s > 0.0 else 0.0  # np.clip(s, 0, 1)
            s = s if s < 1.0 else 1.0
        u = u0 + s * du
        v = v0 + s * dv
        g = max(abs(u) - hx, abs(v) - hy)
        if k == 0 or g < best:  # np.argmin: the first of the least
            best, where = g, s
    return best, where


@_kernel
def _box_core(sx, sy, ex, ey, vx, vy, cx, cy, hx, hy, cos, sin):
    """``_box_core``: link ``[s, e]`` (vector ``v``) against the box at ``c``.

    Returns ``(dist, on_link x, y, towards x, y, reach)``; ``dist < 0`` inside.
    """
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
        epx, epy, eox, eoy, d = _segment_segment(sx, sy, ex, ey, ax, ay, bx, by)
        if e == 0 or d < dist:  # np.argmin over the edges: the first of the least
            dist, px, py, ox, oy = d, epx, epy, eox, eoy
        ax, ay = bx, by
    # the link in the box's frame: rotate by -angle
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


@_kernel
def sense(geo, obs, q1, q2, t):
    """Signed distances, nearest obstacles and clearance at angles ``(q1, q2)``, time ``t``.

    Returns ``(d1, d2, nearest1, nearest2, clearance)``.
    """
    l1, l2 = geo[G_L1], geo[G_L2]
    hw, delta, sweep = geo[G_HW], geo[G_RANGE], geo[G_SWEEP] != 0.0
    a2 = q1 + q2
    u1x, u1y = math.cos(q1) * l1, math.sin(q1) * l1
    u2x, u2y = math.cos(a2) * l2, math.sin(a2) * l2
    ex, ey = u1x + u2x, u1y + u2y  # the tip
    best1, best2 = math.inf, math.inf
    side1, side2 = 0.0, 0.0
    k1, k2 = -1, -1
    clearance = math.inf
    n = obs.shape[0]
    for link in range(2):
        if link == 0:
            sx, sy, vx, vy = 0.0, 0.0, u1x, u1y
            fx, fy = u1x, u1y
        else:
            sx, sy, vx, vy = u1x, u1y, ex - u1x, ey - u1y
            fx, fy = ex, ey
        square = vx * vx + vy * vy
        safe = math.inf if square == 0.0 else square
        for i in range(n):
            elapsed = t - obs[i, O_APPEAR]
            cx = obs[i, O_RX] + obs[i, O_VX] * elapsed
            cy = obs[i, O_RY] + obs[i, O_VY] * elapsed
            kind = obs[i, O_KIND]
            if kind == K_DISC:
                s = ((cx - sx) * vx + (cy - sy) * vy) / safe
                s = max(s, 0.0)
                s = min(s, 1.0)
                px, py = sx + s * vx, sy + s * vy
                tx, ty = cx - px, cy - py
                reach = math.sqrt(tx * tx + ty * ty)
                dist = reach
            elif kind == K_SEGMENT:
                dist, px, py, tx, ty, reach = _segment_core(
                    sx, sy, fx, fy, cx, cy, obs[i, O_EX], obs[i, O_EY]
                )
            else:
                dist, px, py, tx, ty, reach = _box_core(
                    sx, sy, fx, fy, vx, vy, cx, cy, obs[i, O_EX], obs[i, O_EY], obs[i, O_COS],
                    obs[i, O_SIN],
                )  # fmt: skip
            c = dist - obs[i, O_INFL]
            c -= hw
            if t < obs[i, O_APPEAR]:
                c = math.inf
            clearance = min(clearance, c)
            # joint 1 sees both links (lever from the base), joint 2 link 2 (from the elbow)
            for joint in range(2):
                if joint == 1 and link == 0:
                    continue
                lx, ly = (px, py) if joint == 0 else (px - u1x, py - u1y)
                length = math.sqrt(lx * lx + ly * ly)
                if length <= _CONTACT:
                    lx, ly, length = vx, vy, math.sqrt(square)
                cross = lx * ty
                cross -= ly * tx
                scale = length * reach
                if scale > _CONTACT:
                    side = cross / scale
                elif cross > 0.0:
                    side = 1.0
                elif cross < 0.0:
                    side = -1.0
                else:
                    side = cross  # 0 or NaN, as np.sign
                along = c
                if sweep:
                    cosine = abs(side)
                    along = c / cosine if cosine > 0.0 else math.inf
                    if c <= 0.0:
                        along = c
                if joint == 0:
                    if along < best1:
                        best1, side1, k1 = along, side, i
                elif along < best2:
                    best2, side2, k2 = along, side, i
    if best1 > delta:
        d1, k1 = delta, -1
    else:
        d1 = math.copysign(max(best1, 0.0), 0.0 - side1)
    if best2 > delta:
        d2, k2 = delta, -1
    else:
        d2 = math.copysign(max(best2, 0.0), 0.0 - side2)
    return d1, d2, k1, k2, clearance


# ----------------------------------------------------------------------------- fuzzy planner


@_kernel
def _count(breakpoints, x):
    """``bisect_right``: how many breakpoints are ``<= x``."""
    k = 0
    for v in breakpoints:
        if v <= x:
            k += 1
        else:
            break
    return k


@_kernel
def fuzzy(meta, rows, cols, cells, d, e):
    """One joint's ``F_art`` [N m] for distance ``d`` and error ``e`` (the ``_few`` kernel)."""
    a, b = (d, e) if meta[F_D_IS_ROW] != 0.0 else (e, d)
    if meta[F_HAS_CLAMP_R] != 0.0:
        a = a if a > meta[F_CLAMP_R] or a != a else meta[F_CLAMP_R]
        a = a if a < meta[F_CLAMP_R_HI] or a != a else meta[F_CLAMP_R_HI]
    if meta[F_HAS_CLAMP_C] != 0.0:
        b = b if b > meta[F_CLAMP_C] or b != b else meta[F_CLAMP_C]
        b = b if b < meta[F_CLAMP_C_HI] or b != b else meta[F_CLAMP_C_HI]
    k = _count(rows, a) * int(meta[F_NCOLS]) + _count(cols, b)
    g = cells[k]
    s = (a - g[0]) * g[2]
    t = (b - g[1]) * g[3]
    s1 = 1.0 - s
    t1 = 1.0 - t
    num = (g[4] * t1 + g[5] * t) * s1 + (g[6] * t1 + g[7] * t) * s
    if meta[F_DEN_BILINEAR] != 0.0:
        den = (g[8] * t1 + g[9] * t) * s1 + (g[10] * t1 + g[11] * t) * s
    else:
        den = g[8]
    den = den + num * 0.0
    ok = den > 0.0
    value = math.nan
    if ok:
        value = num / den if meta[F_AVERAGE] != 0.0 else num
    elif meta[F_FILL] == meta[F_FILL]:
        value = meta[F_FILL]
    if meta[F_HAS_CLIP] != 0.0:
        if value < meta[F_CLIP_LO]:
            value = meta[F_CLIP_LO]
        elif value > meta[F_CLIP_HI]:
            value = meta[F_CLIP_HI]
    return value * meta[F_FMAX]


@_kernel
def forces(P, q1, q2, d1, d2):
    """Both joints' ``F_art`` for distances ``(d1, d2)`` at angles ``(q1, q2)``.

    The ``attraction_only`` baseline senses nothing: ``d = +δ`` for both joints.
    """
    ctl = P[10]
    if ctl[C_KIND] == KIND_ATTRACTION_ONLY:
        d1 = d2 = P[0][G_RANGE]
    e1, e2 = q1 - ctl[C_GOAL], q2 - ctl[C_GOAL + 1]
    f1 = fuzzy(P[2], P[3], P[4], P[5], d1, e1)
    f2 = fuzzy(P[6], P[7], P[8], P[9], d2, e2)
    return f1, f2


# ------------------------------------------------------------------- controller and plant


@_kernel
def _robust(x1, x2, rho1, rho2, eps):
    w1, w2 = rho1 * x1, rho2 * x2
    norm = math.sqrt(w1 * w1 + w2 * w2)
    norm += eps
    return (w1 * rho1) / norm, (w2 * rho2) / norm


@_kernel
def rate(P, t, x, f1, f2, out):
    """Closed-loop derivative ``out (8,)`` of state ``x (8,)`` at ``t`` with forces ``f``."""
    c, p = P[10], P[11]
    q1, q2, qd1, qd2 = x[0], x[1], x[2], x[3]
    i1, i2, z1, z2 = x[4], x[5], x[6], x[7]
    # robust controller, a = -q̇: f̂_1 = Ĝ(q) + F̂(q̇)
    a1, a2 = -qd1, -qd2
    cg1 = math.cos(q1) * c[C_G]
    cg2 = math.cos(q1 + q2) * c[C_G + 1]
    fr1 = math.tanh(qd1 / c[C_VCOUL]) * c[C_COUL] + c[C_VISC] * qd1
    fr2 = math.tanh(qd2 / c[C_VCOUL]) * c[C_COUL + 1] + c[C_VISC + 1] * qd2
    g11, g12 = _robust(a1, a2, c[C_RHO1], c[C_RHO1 + 1], c[C_EPS1])
    id1 = (cg1 + cg2) + fr1 + c[C_KD] * a1
    id2 = cg2 + fr2 + c[C_KD + 1] * a2
    id1 = (id1 + f1 + g11) / c[C_K1]
    id2 = (id2 + f2 + g12) / c[C_K1 + 1]
    lim = c[C_ILIM]
    id1 = min(max(id1, -lim), lim)
    id2 = min(max(id2, -lim), lim)
    idr1 = (id1 - z1) / c[C_FILTER]
    idr2 = (id2 - z2) / c[C_FILTER]
    eta1, eta2 = id1 - i1, id2 - i2
    g21, g22 = _robust(eta1, eta2, c[C_RHO2], c[C_RHO2], c[C_EPS2])
    u1 = c[C_R] * i1 + c[C_L] * idr1 + c[C_EMF] * qd1 + c[C_KP] * eta1 + g21
    u2 = c[C_R + 1] * i2 + c[C_L + 1] * idr2 + c[C_EMF + 1] * qd2 + c[C_KP + 1] * eta2 + g22
    if c[C_COUPLING] != 0.0:
        u1 += c[C_K1] * a1
        u2 += c[C_K1 + 1] * a2
    if c[C_KIND] == KIND_TORQUE_ONLY:  # the current command as the torque: u = R̂ I_d + N K̂_e q̇
        u1 = c[C_R] * id1 + c[C_EMF] * qd1
        u2 = c[C_R + 1] * id2 + c[C_EMF + 1] * qd2
    ulim = c[C_ULIM]
    u1 = min(max(u1, -ulim), ulim)
    u2 = min(max(u2, -ulim), ulim)
    # plant: M q̈ = τ − C q̇ − G − F − τ_d, L İ = u − u_d − R I − N K_e q̇
    tau_d1 = p[P_TAU_A] * math.sin(_TWO_PI * p[P_TAU_F] * t)
    tau_d2 = p[P_TAU_A + 1] * math.sin(_TWO_PI * p[P_TAU_F + 1] * t)
    u_d1 = p[P_U_A] * math.sin(_TWO_PI * p[P_U_F] * t)
    u_d2 = p[P_U_A + 1] * math.sin(_TWO_PI * p[P_U_F + 1] * t)
    c2, c12 = math.cos(q2), math.cos(q1 + q2)
    h = math.sin(q2) * p[P_BETA]
    rest1 = p[P_KT] * i1 - (math.tanh(qd1 / p[P_VCOUL]) * p[P_COUL] + p[P_VISC] * qd1) - tau_d1
    rest2 = (
        p[P_KT + 1] * i2
        - (math.tanh(qd2 / p[P_VCOUL]) * p[P_COUL + 1] + p[P_VISC + 1] * qd2)
        - tau_d2
    )
    r1 = h * qd2 * (2.0 * qd1 + qd2) + rest1
    r2 = h * qd1 * (-qd1) + rest2
    r1 -= math.cos(q1) * p[P_G1]
    r2 -= c2 * 0.0
    g2c = c12 * p[P_G2]
    r1 -= g2c
    r2 -= g2c
    m11 = p[P_BETA] * 2.0 * c2 + p[P_ALPHA]
    m12 = p[P_BETA] * c2 + p[P_DELTA]
    m22 = 0.0 * c2 + p[P_DELTA]
    det = m11 * m22 - m12 * m12
    out[0], out[1] = qd1, qd2
    out[2] = (r1 * m22 - m12 * r2) / det
    out[3] = (r2 * m11 - m12 * r1) / det
    out[4] = (u1 - u_d1 - p[P_R] * i1 - p[P_EMF] * qd1) / p[P_L]
    out[5] = (u2 - u_d2 - p[P_R + 1] * i2 - p[P_EMF + 1] * qd2) / p[P_L + 1]
    out[6], out[7] = idr1, idr2


@_kernel
def rates(P, held, times, rows, out):
    """``rate`` of every row of ``rows (R, 8)`` at ``times (R,)`` into ``out (R, 8)``.

    The planner's forces are sensed at each row, or ``held (2,)`` when it holds NaN-free
    values (a sampled planner: pass NaN to sense). A row with a non-finite entry gets NaN.
    """
    geo, obs = P[0], P[1]
    for r in range(rows.shape[0]):
        x = rows[r]
        finite = True
        for k in range(8):
            if not math.isfinite(x[k]):
                finite = False
        if not finite:
            out[r, :] = math.nan
            continue
        if held[0] == held[0]:
            f1, f2 = held[0], held[1]
        else:
            d1, d2, _, _, _ = sense(geo, obs, x[0], x[1], times[r])
            f1, f2 = forces(P, x[0], x[1], d1, d2)
        rate(P, times[r], x, f1, f2, out[r])


@_kernel
def observe(P, held, times, states, d, nearest, clearance, force):
    """Readings and forces of output samples ``states (K, 8)`` at ``times (K,)``."""
    geo, obs = P[0], P[1]
    for k in range(states.shape[0]):
        x = states[k]
        d1, d2, n1, n2, c = sense(geo, obs, x[0], x[1], times[k])
        d[k, 0], d[k, 1], nearest[k, 0], nearest[k, 1], clearance[k] = d1, d2, n1, n2, c
        if held[0] == held[0]:
            force[k, 0], force[k, 1] = held[0], held[1]
        else:
            force[k, 0], force[k, 1] = forces(P, x[0], x[1], d1, d2)


# ----------------------------------------------------------------------------------- RADAU5

# the scheme's constants are StackedRadau's own (numba freezes them into the kernels)
_C, _A, _E, _MU_REAL, _POLY = _RADAU_C, _RADAU_A, _RADAU_E, _MU_REAL_EIGEN, _RADAU_P
_MAXITER = 6
_SQRT_EPS = 1.4901161193847656e-08

# solver scalars (one float64 array): see plant.compiled.CompiledRadau
(
    S_T, S_TB, S_H, S_HOLD, S_ERROLD, S_INVH, S_TOLD, S_HASF, S_JACCUR, S_HASQ, S_RTOL, S_ATOL,
    S_NTOL, S_CALLS, S_STEP, S_STATUS,
) = range(16)  # fmt: skip
S_SIZE = 16
STATUS_RUNNING, STATUS_FINISHED, STATUS_FAILED = 0.0, 1.0, 2.0


@_kernel
def _call(P, held, st, times, rows, out):
    st[S_CALLS] += 1.0
    rates(P, held, times, rows, out)


@_kernel
def linearise(P, held, st, y, f, jac):
    """``f`` (unless held) and ``∂f/∂y`` by forward differences, in one stacked call."""
    n = y.shape[0]
    rows = np.empty((n + 1, n))
    dy = np.empty(n)
    for k in range(n):
        dy[k] = _SQRT_EPS * max(abs(y[k]), 1.0)
    for r in range(n + 1):
        rows[r] = y
    for k in range(n):
        rows[1 + k, k] += dy[k]
    times = np.full(n + 1, st[S_T])
    out = np.empty((n + 1, n))
    _call(P, held, st, times, rows, out)
    if st[S_HASF] == 0.0:
        f[:] = out[0]
        st[S_HASF] = 1.0
    for i in range(n):
        for k in range(n):
            jac[i, k] = (out[1 + k, i] - out[0, i]) / dy[k]
    st[S_JACCUR] = 1.0
    st[S_INVH] = math.nan


@_kernel
def _invert(a, out):
    """``out = a⁻¹`` by Gauss--Jordan elimination with partial pivoting (``a`` is overwritten).

    What LAPACK's getrf + getri do for these small matrices, without numba's LAPACK bindings
    (which take longer to compile than everything else here). A singular matrix gives NaN:
    the Newton iteration then fails and the step is cut, as for any non-finite value.
    """
    n = a.shape[0]
    out[:, :] = 0.0
    for k in range(n):
        out[k, k] = 1.0
    for col in range(n):
        pivot, best = col, abs(a[col, col])
        for r in range(col + 1, n):
            if abs(a[r, col]) > best:
                pivot, best = r, abs(a[r, col])
        if not best > 0.0:
            out[:, :] = math.nan
            return
        if pivot != col:
            for c in range(n):
                a[col, c], a[pivot, c] = a[pivot, c], a[col, c]
                out[col, c], out[pivot, c] = out[pivot, c], out[col, c]
        d = a[col, col]
        for c in range(n):
            a[col, c] /= d
            out[col, c] /= d
        for r in range(n):
            if r != col:
                factor = a[r, col]
                if factor != 0.0:
                    for c in range(n):
                        a[r, c] -= factor * a[col, c]
                        out[r, c] -= factor * out[col, c]


@_kernel
def _matrices(st, jac, h, big_inv, real_inv):
    if st[S_INVH] == h:
        return
    n = jac.shape[0]
    big = np.empty((3 * n, 3 * n))
    for i in range(3):
        for j in range(3):
            for k in range(n):
                for m in range(n):
                    big[i * n + k, j * n + m] = (1.0 if i == j and k == m else 0.0) - h * (
                        _A[i, j] * jac[k, m]
                    )
    _invert(big, big_inv)
    real = np.empty((n, n))
    mu = _MU_REAL / h
    for k in range(n):
        for m in range(n):
            real[k, m] = (mu if k == m else 0.0) - jac[k, m]
    _invert(real, real_inv)
    st[S_INVH] = h


@_kernel
def _rms(v, scale):
    """RMS of ``v (m, n) / scale (n,)`` over every entry; inf if it is not finite."""
    total = 0.0
    m, n = v.shape
    for i in range(m):
        for k in range(n):
            w = v[i, k] / scale[k]
            total += w * w
    out = math.sqrt(total / (m * n))
    return out if math.isfinite(out) else math.inf


@_kernel
def _newton(P, held, st, h, y0, f, z, need_f, big_inv):
    """Simplified Newton iterations on ``z (3, n)``; returns (converged, iterations, rate)."""
    n = y0.shape[0]
    t = st[S_T]
    scale = np.empty(n)
    for k in range(n):
        scale[k] = st[S_ATOL] + abs(y0[k]) * st[S_RTOL]
    times = np.empty(4)
    for i in range(3):
        times[i] = t + _C[i] * h
    times[3] = t
    rows = np.empty((4, n))
    out = np.empty((4, n))
    residual = np.empty(3 * n)
    dz = np.empty((3, n))
    rate = math.nan
    old = math.nan
    ntol = st[S_NTOL]
    for it in range(_MAXITER):
        for i in range(3):
            for k in range(n):
                rows[i, k] = y0[k] + z[i, k]
        if need_f:
            rows[3] = y0
            _call(P, held, st, times, rows, out)
            f[:] = out[3]
            st[S_HASF] = 1.0
            need_f = False
        else:
            _call(P, held, st, times[:3], rows[:3], out[:3])
        for i in range(3):
            for k in range(n):
                if not math.isfinite(out[i, k]):
                    return False, it + 1, rate
        for i in range(3):
            for k in range(n):
                acc = _A[i, 0] * out[0, k] + _A[i, 1] * out[1, k] + _A[i, 2] * out[2, k]
                residual[i * n + k] = h * acc - z[i, k]
        _matvec(big_inv, residual, dz.reshape(3 * n))  # stage-major, as the residual
        norm = _rms(dz, scale)
        if old == old:
            rate = norm / old
            if rate >= 1.0 or rate ** (_MAXITER - it) / (1.0 - rate) * norm > ntol:
                return False, it + 1, rate
        for i in range(3):
            for k in range(n):
                z[i, k] += dz[i, k]
        if norm == 0.0 or (rate == rate and rate / (1.0 - rate) * norm < ntol):
            return True, it + 1, rate
        old = norm
    return False, _MAXITER, rate


@_kernel
def _matvec(a, v, out):
    """``out = a v``, each entry summed left to right."""
    for i in range(a.shape[0]):
        acc = 0.0
        for k in range(a.shape[1]):
            acc += a[i, k] * v[k]
        out[i] = acc


@_kernel
def _collocation(q, y_old, x, out):
    """The collocation polynomial ``y_old + Σ_k q_k x^k`` at ``x`` (in step units) into ``out``."""
    x2, x3 = x * x, math.pow(x, 3.0)
    for k in range(y_old.shape[0]):
        out[k] = q[0, k] * x + q[1, k] * x2 + q[2, k] * x3 + y_old[k]


@_kernel
def _factor(st, h, err):
    if st[S_ERROLD] != st[S_ERROLD] or st[S_HOLD] != st[S_HOLD] or err == 0.0:
        multiplier = 1.0
    else:
        multiplier = h / st[S_HOLD] * (st[S_ERROLD] / err) ** 0.25
    return min(1.0, multiplier) * err**-0.25 if err > 0.0 else math.inf


@_kernel
def step(P, held, st, y, f, jac, big_inv, real_inv, q, y_old):
    """One accepted RADAU5 step of ``y (n,)`` (or status failed), as StackedRadau.step."""
    n = y.shape[0]
    t = st[S_T]
    h = min(st[S_H], st[S_TB] - t)
    need_f = st[S_HASF] == 0.0
    rejected = False
    z = np.empty((3, n))
    y0 = y.copy()
    y1 = np.empty(n)
    g = np.empty((1, n))
    error = np.empty((1, n))
    scale = np.empty(n)
    ze = np.empty(n)
    row = np.empty((1, n))
    f_e = np.empty((1, n))
    tt = np.empty(1)
    n_iter = 0
    rate = math.nan
    err = 0.0
    safety = 0.0
    while True:
        if h < 16.0 * np.spacing(max(abs(t), 1.0)):
            st[S_STATUS] = STATUS_FAILED
            st[S_STEP] = h
            return
        if st[S_HASQ] == 0.0 or st[S_HOLD] != st[S_HOLD]:
            z[:, :] = 0.0
        else:
            for c in range(3):
                _collocation(q, y_old, (t + h * _C[c] - st[S_TOLD]) / st[S_HOLD], z[c])
                for k in range(n):
                    z[c, k] -= y0[k]
        _matrices(st, jac, h, big_inv, real_inv)
        converged, n_iter, rate = _newton(P, held, st, h, y0, f, z, need_f, big_inv)
        need_f = st[S_HASF] == 0.0
        if not converged:
            if st[S_JACCUR] == 0.0:
                linearise(P, held, st, y0, f, jac)
            else:
                h *= 0.5
                st[S_INVH] = math.nan
            continue
        _matrices(st, jac, h, big_inv, real_inv)
        for k in range(n):
            y1[k] = y0[k] + z[2, k]
            ze[k] = (_E[0] * z[0, k] + _E[1] * z[1, k] + _E[2] * z[2, k]) / h
            g[0, k] = f[k] + ze[k]
            scale[k] = st[S_ATOL] + max(abs(y0[k]), abs(y1[k])) * st[S_RTOL]
        _matvec(real_inv, g[0], error[0])
        err = _rms(error, scale)
        safety = 0.9 * (2 * _MAXITER + 1) / (2 * _MAXITER + n_iter)
        if rejected and err > 1.0:
            for k in range(n):
                row[0, k] = y0[k] + error[0, k]
            tt[0] = t
            _call(P, held, st, tt, row, f_e)
            for k in range(n):
                g[0, k] = f_e[0, k] + ze[k]
            _matvec(real_inv, g[0], error[0])
            err = _rms(error, scale)
        if err <= 1.0:
            break
        h *= max(0.2, safety * _factor(st, h, err))
        st[S_INVH] = math.nan
        rejected = True
    recompute = n_iter > 2 and rate == rate and rate > 1e-3
    factor = min(10.0, safety * _factor(st, h, err))
    if not recompute and factor < 1.2:
        factor = 1.0
    st[S_HOLD], st[S_ERROLD] = h, err
    st[S_TOLD] = t
    y_old[:] = y0
    for j in range(3):
        for k in range(n):
            q[j, k] = z[0, k] * _POLY[0, j] + z[1, k] * _POLY[1, j] + z[2, k] * _POLY[2, j]
    st[S_HASQ] = 1.0
    st[S_T] = t + h if h < st[S_TB] - t else st[S_TB]
    y[:] = y1
    st[S_STEP] = h
    st[S_H] = h * factor
    if recompute:
        st[S_HASF] = 0.0
        linearise(P, held, st, y, f, jac)
    else:
        st[S_JACCUR] = 0.0
        st[S_HASF] = 0.0
    if st[S_T] >= st[S_TB]:
        st[S_STATUS] = STATUS_FINISHED


@_kernel
def dense(q, t_old, h_old, y_old, times, out):
    """The last step's collocation polynomial at ``times (K,)`` into ``out (K, n)``."""
    for c in range(times.shape[0]):
        _collocation(q, y_old, (times[c] - t_old) / h_old, out[c])


# event codes of ``advance``
EVENT_BLOCK, EVENT_FINISHED, EVENT_FAILED, EVENT_UNHEALTHY = 0.0, 1.0, 2.0, 3.0


@_kernel
def advance(P, held, st, y, f, jac, big_inv, real_inv, q, y_old, work, info):
    """Steps until a block of output samples is covered, the end, a failure or an absurd state.

    ``work`` is ``(limits (8,), outputs (M,), samples (M, 8))`` and ``info`` holds ``(event,
    last step size, the one before, next output index, tb, last (0/1), block, time tolerance)``:
    output ``k`` (at ``outputs[k] <= t + tol``, before ``tb - tol`` unless ``last``) is written to
    ``samples[k]`` from the step that covers it (the step's end itself within ``tol``, else the
    step's collocation polynomial), as :meth:`plant.continuous._ContinuousRun.emit` does. Returns
    after the step that brings the count of new samples to ``block``, finishes, or leaves a
    state outside ``±limits`` (NaN included); or at a failed step (nothing recorded for it).
    """
    limits, outputs, samples = work
    n = y.shape[0]
    first = int(info[3])
    nxt = first
    tb, last, block, tol = info[4], info[5] != 0.0, int(info[6]), info[7]
    while True:
        step(P, held, st, y, f, jac, big_inv, real_inv, q, y_old)
        if st[S_STATUS] == STATUS_FAILED:
            info[0] = EVENT_FAILED
            break
        info[2], info[1] = info[1], st[S_STEP]
        t = st[S_T]
        while (
            nxt < outputs.shape[0]
            and outputs[nxt] <= t + tol
            and (outputs[nxt] < tb - tol or last)
        ):
            if abs(outputs[nxt] - t) <= tol:
                samples[nxt] = y
            else:
                _collocation(q, y_old, (outputs[nxt] - st[S_TOLD]) / st[S_HOLD], samples[nxt])
            nxt += 1
        healthy = True
        for k in range(n):
            if not abs(y[k]) <= limits[k]:
                healthy = False
        if not healthy:
            info[0] = EVENT_UNHEALTHY
            break
        if st[S_STATUS] == STATUS_FINISHED:
            info[0] = EVENT_FINISHED
            break
        if nxt - first >= block:
            info[0] = EVENT_BLOCK
            break
    info[3] = nxt
