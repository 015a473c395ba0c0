"""Exact distances between the arm's links and the obstacles of :mod:`plant.obstacles`.

Geometry is exact: every distance is a closed-form point--segment or segment--segment distance
between the links' centre lines and the obstacle's *core* (the disc's centre point, the
segment's centre line, the box itself), with the closest points on both, from which the side of
the obstacle (left or right of the link) follows (:mod:`plant.sensing`). The clearance of a link
to an obstacle is the surface-to-surface distance::

    clearance = core distance - inflation - half_width

where the inflation is the disc's radius, half the segment's thickness, or 0 for a box, and
``half_width`` is the links' half-width ``d_a`` (20 mm in the paper). A link whose centre line
enters a box gets the negative signed distance (minus the penetration depth) as its core distance.
An obstacle that has not appeared yet (``t < appear_at``) has clearance ``+inf``.

The obstacles are packed once into arrays, one group per kind (:func:`_pack`, memoised), and every
function broadcasts over leading batch axes.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from fuzzyrled._types import FloatArray, IntArray
from fuzzyrled.errors import InputError
from plant.obstacles import Box, Disc, Obstacle, Segment, _number

__all__ = ["ArmLike", "clearances", "link_segments", "obstacle_positions"]

#: Core distances at or below this [m] count as contact when choosing the side's reference point.
_CONTACT = 1e-12


class ArmLike(Protocol):
    """Anything with the two link lengths [m] (``plant.arm.TwoLinkArm`` qualifies)."""

    @property
    def lengths(self) -> tuple[float, float]:
        """Link lengths ``(l1, l2)`` [m]."""
        ...


# ----------------------------------------------------------------------------------------------
# Vector helpers (broadcast over leading axes; the last axis holds x, y)
# ----------------------------------------------------------------------------------------------


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    out: FloatArray = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    out: FloatArray = np.vecdot(a, b)
    return out


def _norm(a: FloatArray) -> FloatArray:
    # sqrt of the dot product: a few times faster than np.hypot on batches; lengths here are
    # far from overflow, and the result is within an ulp or two of hypot's
    out: FloatArray = np.sqrt(np.vecdot(a, a))
    return out


def _divide(num: FloatArray, den: FloatArray) -> FloatArray:
    """``num / den`` with 0 where ``den == 0``."""
    out: FloatArray = num / np.where(den == 0.0, np.inf, den)
    return out


def _dot_rows(a: FloatArray, b: FloatArray) -> FloatArray:
    """Dot products of x, y-first vectors ``(2, ...)``: ``a[0] b[0] + a[1] b[1]``, shape (...)."""
    out: FloatArray = np.vecdot(a, b, axis=0)  # type: ignore[call-overload]
    return out


def _safe_square(v: FloatArray) -> FloatArray:
    """``|v|²`` with ``inf`` where it is 0, so that ``x / _safe_square(v)`` is 0 there."""
    square = np.vecdot(v, v)
    out: FloatArray = np.where(square == 0.0, np.inf, square)
    return out


def _point_segment(
    p: FloatArray, a: FloatArray, ab: FloatArray, ab_square: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Closest point of the segment ``a + s ab`` (``s`` in [0, 1]) to ``p``; shapes broadcast.

    ``ab_square`` is :func:`_safe_square` of ``ab``. Returns the closest point, the offset
    ``p - closest`` and its length (the distance).
    """
    s = np.minimum(np.maximum(np.vecdot(p - a, ab) / ab_square, 0.0), 1.0)
    closest: FloatArray = a + s[..., None] * ab
    offset: FloatArray = p - closest
    return closest, offset, np.sqrt(np.vecdot(offset, offset))


def _segment_segment(
    a0: FloatArray, a1: FloatArray, b0: FloatArray, b1: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Closest points on ``[a0, a1]`` and ``[b0, b1]`` and their distance; shapes broadcast.

    In the plane two segments that do not cross are closest at an end point of one of them, so the
    distance is the least of four point--segment distances; a proper crossing gives 0 at the
    intersection point (touching and collinear overlaps are already 0 among the four).
    """
    da, db = a1 - a0, b1 - b0
    da_square, db_square = _safe_square(da), _safe_square(db)
    on_a0, _, dist0 = _point_segment(b0, a0, da, da_square)
    on_a1, _, dist1 = _point_segment(b1, a0, da, da_square)
    on_b0, _, dist2 = _point_segment(a0, b0, db, db_square)
    on_b1, _, dist3 = _point_segment(a1, b0, db, db_square)
    dists = (dist0, dist1, dist2, dist3)
    k = np.argmin(np.stack(dists), axis=0)
    dist = np.choose(k, dists)
    pa = np.choose(k[..., None], (on_a0, on_a1, a0, a1))
    pb = np.choose(k[..., None], (b0, b1, on_b0, on_b1))

    crossing = (_cross(da, b0 - a0) * _cross(da, b1 - a0) < 0.0) & (
        _cross(db, a0 - b0) * _cross(db, a1 - b0) < 0.0
    )
    meet = a0 + _divide(_cross(b0 - a0, db), _cross(da, db))[..., None] * da
    pa = np.where(crossing[..., None], meet, pa)
    pb = np.where(crossing[..., None], meet, pb)
    return pa, pb, np.where(crossing, 0.0, dist)


def _rotate(v: FloatArray, cos: FloatArray, sin: FloatArray) -> FloatArray:
    """Rotate vectors ``v (..., 2)`` counter-clockwise by the angle with ``cos``, ``sin`` (...)."""
    return np.stack([cos * v[..., 0] - sin * v[..., 1], sin * v[..., 0] + cos * v[..., 1]], axis=-1)


def _box_inside_depth(
    start: FloatArray, delta: FloatArray, half: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Minimum over ``s in [0, 1]`` of ``g(start + s delta) = max(|u| - hx, |v| - hy)``.

    ``g`` is the box's signed distance wherever it is <= 0. It is convex and piecewise linear with
    kinks on ``u = 0``, ``v = 0`` and ``u +- v = +-(hx - hy)``, so its minimum along a segment is at
    an end point or where the segment crosses one of those lines: eight candidates. Coordinates are
    in the box's frame, ``half (..., 2)`` the half sides; returns (the minimum, the parameter ``s``
    where it is reached).
    """
    u0, v0, du, dv = start[..., 0], start[..., 1], delta[..., 0], delta[..., 1]
    hx, hy = half[..., 0], half[..., 1]
    c = hx - hy
    candidates = (
        np.zeros_like(u0),
        np.ones_like(u0),
        _divide(-u0, du),
        _divide(-v0, dv),
        _divide(c - u0 - v0, du + dv),
        _divide(-c - u0 - v0, du + dv),
        _divide(c - u0 + v0, du - dv),
        _divide(-c - u0 + v0, du - dv),
    )
    s = np.clip(np.stack(np.broadcast_arrays(*candidates), axis=-1), 0.0, 1.0)
    u = u0[..., None] + s * du[..., None]
    v = v0[..., None] + s * dv[..., None]
    g = np.maximum(np.abs(u) - hx[..., None], np.abs(v) - hy[..., None])
    k = np.argmin(g, axis=-1)[..., None]
    return np.take_along_axis(g, k, axis=-1)[..., 0], np.take_along_axis(s, k, axis=-1)[..., 0]



# ----------------------------------------------------------------------------------------------
# Obstacles as arrays, one group per kind
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Group:
    """Obstacles of one kind as arrays (read-only; cached between calls).

    ``index (n_k,)`` positions in the caller's sequence; ``ref (n_k, 2)`` reference points at
    appearance [m]; ``velocity (n_k, 2)`` [m/s]; ``appear_at (n_k,)`` [s]; ``inflation (n_k,)``
    [m] (radius, half thickness, 0); ``extent`` the kind's geometry: nothing for a disc, the span
    ``end - start (n_k, 2)`` for a segment, the half sides ``(n_k, 2)`` for a box; ``angle (n_k,)``
    the box rotation [rad] (0 otherwise).
    """

    index: IntArray
    ref: FloatArray
    velocity: FloatArray
    appear_at: FloatArray
    inflation: FloatArray
    extent: FloatArray
    angle: FloatArray

    def at(self, t: FloatArray) -> FloatArray:
        """Return the reference points ``(..., n_k, 2)`` [m] at times ``t (...)``."""
        out: FloatArray = self.ref + self.velocity * (t[..., None] - self.appear_at)[..., None]
        return out

    @functools.cached_property
    def _per_link(self) -> tuple[FloatArray, FloatArray, FloatArray, bool]:
        """``ref``, ``velocity`` and ``appear_at`` shaped (1, n_k, 2), (1, n_k, 2), (1, n_k, 1)."""
        static = not bool(np.any(self.velocity))
        return (
            _readonly(self.ref[None]),
            _readonly(self.velocity[None]),
            _readonly(self.appear_at[None, :, None]),
            static,
        )

    def at_links(self, t: FloatArray) -> FloatArray:
        """:meth:`at` with an axis for the links: ``(..., 1, n_k, 2)`` [m] at times ``t (...)``.

        A group that does not move gives its reference points, shape (1, n_k, 2): ``ref + 0``.
        """
        ref, velocity, appear_at, static = self._per_link
        if static:
            return ref
        out: FloatArray = ref + velocity * (t[..., None, None, None] - appear_at)
        return out


@dataclass(frozen=True, eq=False)
class _Packed:
    """A sequence of obstacles as arrays: all of them in order, and one :class:`_Group` per kind.

    ``kinds`` pairs each non-empty group with its core function; ``last_appearance`` is the
    latest ``appear_at`` [s] (before it, a time mask is needed).
    """

    everything: _Group
    discs: _Group | None
    segments: _Group | None
    boxes: _Group | None

    @functools.cached_property
    def kinds(self) -> tuple[tuple[_Group, _CoreFunction], ...]:
        cores = {"discs": _disc_core, "segments": _segment_core, "boxes": _box_core}
        return tuple(
            (group, cores[name])
            for name in ("discs", "segments", "boxes")
            if (group := getattr(self, name)) is not None
        )

    @functools.cached_property
    def last_appearance(self) -> float:
        return float(np.max(self.everything.appear_at, initial=-np.inf))


def _readonly(x: npt.ArrayLike) -> FloatArray:
    arr: FloatArray = np.array(x, dtype=float)
    arr.flags.writeable = False
    return arr


def _row(o: Obstacle) -> tuple[tuple[float, float], float, tuple[float, float], float]:
    """Return reference point, inflation, extent and angle of one obstacle (see :class:`_Group`)."""
    if isinstance(o, Disc):
        return o.center, o.radius, (0.0, 0.0), 0.0
    if isinstance(o, Segment):
        return o.start, 0.5 * o.thickness, (o.end[0] - o.start[0], o.end[1] - o.start[1]), 0.0
    return o.center, 0.0, (0.5 * o.size[0], 0.5 * o.size[1]), o.angle


def _group(members: Sequence[tuple[int, Obstacle]]) -> _Group:
    rows = [_row(o) for _, o in members]
    index: IntArray = np.array([i for i, _ in members], dtype=np.intp)
    index.flags.writeable = False
    return _Group(
        index=index,
        # + 0.0 turns a -0.0 coordinate into +0.0, so a static point is exactly ``ref + 0 v``
        ref=_readonly(np.array([r[0] for r in rows], dtype=float).reshape(-1, 2) + 0.0),
        velocity=_readonly([o.velocity for _, o in members]).reshape(-1, 2),
        appear_at=_readonly([o.appear_at for _, o in members]),
        inflation=_readonly([r[1] for r in rows]),
        extent=_readonly([r[2] for r in rows]).reshape(-1, 2),
        angle=_readonly([r[3] for r in rows]),
    )


@functools.lru_cache(maxsize=64)
def _pack_cached(obstacles: tuple[Obstacle, ...]) -> _Packed:
    def of_kind(kind: type) -> _Group | None:
        members = [(i, o) for i, o in enumerate(obstacles) if isinstance(o, kind)]
        return _group(members) if members else None

    return _Packed(
        everything=_group(list(enumerate(obstacles))),
        discs=of_kind(Disc),
        segments=of_kind(Segment),
        boxes=of_kind(Box),
    )


def _pack(obstacles: Sequence[Obstacle]) -> _Packed:
    """Validate the obstacle kinds and return them as arrays (memoised: obstacles are frozen)."""
    for i, o in enumerate(obstacles):
        if not isinstance(o, (Disc, Segment, Box)):
            raise InputError(f"obstacles[{i}]: expected Disc, Segment or Box, got {o!r}")
    return _pack_cached(tuple(obstacles))


class _Frame(NamedTuple):
    """The links of a batch of configurations, shaped to broadcast against ``n`` obstacles.

    ``links (..., 2, 2, 2)`` as :func:`link_segments`; ``start``, ``end`` and ``span = end -
    start`` of shape ``(..., 2, 1, 2)`` [m]; ``span_square`` its :func:`_safe_square`
    ``(..., 2, 1)`` [m²].
    """

    links: FloatArray
    start: FloatArray
    end: FloatArray
    span: FloatArray
    span_square: FloatArray


class _Core(NamedTuple):
    """Core distance and closest points of the links to one kind of obstacle.

    ``dist (..., 2, n_k)`` [m] (negative inside a box); ``on_link (..., 2, n_k, 2)`` the closest
    link point; ``towards`` the vector from it to the obstacle point used for the side, and
    ``reach`` its length ``(..., 2, n_k)`` [m].
    """

    dist: FloatArray
    on_link: FloatArray
    towards: FloatArray
    reach: FloatArray


_CoreFunction = Callable[[_Group, _Frame, FloatArray], _Core]


def _core(dist: FloatArray, on_link: FloatArray, on_obstacle: FloatArray) -> _Core:
    towards = on_obstacle - on_link
    return _Core(dist, on_link, towards, _norm(towards))


def _disc_core(group: _Group, frame: _Frame, t: FloatArray) -> _Core:
    # the offset from the closest link point to the centre is the vector the side is taken on
    on_link, towards, dist = _point_segment(
        group.at_links(t), frame.start, frame.span, frame.span_square
    )
    return _Core(dist, on_link, towards, dist)


def _segment_core(group: _Group, frame: _Frame, t: FloatArray) -> _Core:
    s0 = group.at_links(t)
    # near-parallel lines give huge (even inf) line parameters: every one is clipped to [0, 1]
    # or discarded by a mask, so the overflow is harmless
    with np.errstate(over="ignore", invalid="ignore"):
        on_link, on_obstacle, dist = _segment_segment(
            frame.start, frame.end, s0, s0 + group.extent
        )
    touching = (dist <= _CONTACT)[..., None]
    on_obstacle = np.where(touching, s0 + 0.5 * group.extent, on_obstacle)
    return _core(dist, on_link, on_obstacle)


def _box_core(group: _Group, frame: _Frame, t: FloatArray) -> _Core:
    a, b = frame.start, frame.end
    centre = group.at_links(t)  # (..., 1, n, 2)
    half, cos, sin = group.extent, np.cos(group.angle), np.sin(group.angle)
    signs = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    corners = centre[..., None, :] + _rotate(signs * half[:, None, :], cos[:, None], sin[:, None])
    with np.errstate(over="ignore", invalid="ignore"):  # see _segment_core
        on_link, on_box, dists = _segment_segment(  # one row per edge: (..., 2, n, 4)
            a[..., None, :], b[..., None, :], corners, np.roll(corners, -1, axis=-2)
        )
        k = np.argmin(dists, axis=-1)
        dist = np.min(dists, axis=-1)
        on_link = np.choose(k[..., None], [on_link[..., e, :] for e in range(4)])
        on_box = np.choose(k[..., None], [on_box[..., e, :] for e in range(4)])

        local_start = _rotate(a - centre, cos, -sin)
        local_delta = _rotate(frame.span, cos, -sin)
        depth, s = _box_inside_depth(local_start, local_delta, half)
    inside = depth < 0.0
    dist = np.where(inside, depth, dist)
    on_link = np.where(inside[..., None], a + s[..., None] * frame.span, on_link)
    on_box = np.where(inside[..., None], centre, on_box)
    return _core(dist, on_link, on_box)


# ----------------------------------------------------------------------------------------------
# Public functions
# ----------------------------------------------------------------------------------------------


def _as_q(q: npt.ArrayLike) -> FloatArray:
    arr = np.asarray(q, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise InputError(f"q: expected joint angles of shape (..., 2) [rad], got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError(f"q: expected finite joint angles [rad], got {arr[~np.isfinite(arr)][0]}")
    return arr


def _as_t(t: npt.ArrayLike) -> FloatArray:
    arr = np.asarray(t, dtype=float)
    if not np.isfinite(arr).all():
        raise InputError(f"t: expected finite times [s], got {arr[~np.isfinite(arr)][0]}")
    return arr


def obstacle_positions(obstacles: Sequence[Obstacle], t: npt.ArrayLike) -> FloatArray:
    """Return the obstacles' reference points at time ``t``.

    Parameters
    ----------
    obstacles : sequence of Disc, Segment or Box, length n_obs
    t : array_like, shape (...)
        Times [s].

    Returns
    -------
    ndarray, shape (..., n_obs, 2)
        Disc and box centres, segment start points [m]:
        ``reference + velocity * (t - appear_at)`` (also before the obstacle appears).

    Examples
    --------
    >>> moving = Disc(center=(1.9, 1.4), radius=0.15, velocity=(0.0, -0.3))
    >>> obstacle_positions([moving], [0.0, 2.0]).round(3).tolist()
    [[[1.9, 1.4]], [[1.9, 0.8]]]
    """
    return _pack(obstacles).everything.at(_as_t(t))


def _column_lengths(arm: ArmLike) -> FloatArray:
    """The link lengths ``(l1, l2)`` [m] as a read-only column, shape (2, 1)."""
    return _readonly([[float(x)] for x in arm.lengths])


def link_segments(arm: ArmLike, q: npt.ArrayLike) -> FloatArray:
    """End points of the two links' centre lines.

    Base at the origin, ``elbow = l1 (cos q1, sin q1)``,
    ``tip = elbow + l2 (cos(q1 + q2), sin(q1 + q2))``.

    Parameters
    ----------
    arm : ArmLike
        Provides ``lengths = (l1, l2)`` [m].
    q : array_like, shape (..., 2)
        Joint angles [rad]: q1 from the x axis, q2 relative to link 1, counter-clockwise.

    Returns
    -------
    ndarray, shape (..., 2, 2, 2)
        ``[..., link, endpoint, xy]``: link 1 from the base to the elbow, link 2 from the elbow to
        the tip [m].

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> arm = SimpleNamespace(lengths=(1.2, 1.1))
    >>> link_segments(arm, [0.0, 0.0]).tolist()
    [[[0.0, 0.0], [1.2, 0.0]], [[1.2, 0.0], [2.3, 0.0]]]
    """
    return _links(_column_lengths(arm), _as_q(q))


def _links(lengths: FloatArray, q: FloatArray) -> FloatArray:
    """:func:`link_segments` of checked angles ``q (..., 2)``; ``lengths (2, 1)`` [m]."""
    angles = np.cumsum(q, axis=-1)  # (q1, q1 + q2): the links' absolute directions
    out = np.zeros((*q.shape[:-1], 2, 2, 2))  # the base stays at the origin
    span = out[..., :, 1, :]  # (..., link, xy): each link's vector, then its end point
    np.cos(angles, out=span[..., 0])
    np.sin(angles, out=span[..., 1])
    span *= lengths
    elbow, tip = out[..., 0, 1, :], out[..., 1, 1, :]
    np.add(tip, elbow, out=tip)
    out[..., 1, 0, :] = elbow
    return out


class _Geometry(NamedTuple):
    """:class:`_Core` fields of all obstacles (in the caller's order) and the clearance.

    ``clearance (..., 2, n)`` [m] (``+inf`` before an obstacle appears); ``on_link``,
    ``towards (..., 2, n, 2)``; ``reach (..., 2, n)``; ``links (..., 2, 2, 2)``.
    """

    links: FloatArray
    clearance: FloatArray
    on_link: FloatArray
    towards: FloatArray
    reach: FloatArray


def _frame(lengths: FloatArray, angles: FloatArray) -> _Frame:
    links = _links(lengths, angles)
    start, end = links[..., :, None, 0, :], links[..., :, None, 1, :]  # (..., 2, 1, 2)
    span = end - start
    return _Frame(links, start, end, span, _safe_square(span))


def _geometry(
    lengths: FloatArray,
    angles: FloatArray,
    packed: _Packed,
    times: FloatArray,
    hw: float,
) -> _Geometry:
    """Clearances and closest points of checked angles ``(..., 2)`` and times (broadcasting)."""
    batch = angles.shape[:-1]
    if times.ndim and times.shape != batch:  # a single time broadcasts by itself
        batch = np.broadcast_shapes(batch, times.shape)
        angles = np.broadcast_to(angles, (*batch, 2))
        times = np.broadcast_to(times, batch)
    frame = _frame(lengths, angles)
    groups = packed.kinds
    if len(groups) == 1:  # one kind: its core is already in the caller's order
        group, core_of = groups[0]
        dist, on_link, towards, reach = core_of(group, frame, times)
    else:
        n = packed.everything.index.shape[0]
        dist = np.empty((*batch, 2, n))
        reach = np.empty((*batch, 2, n))
        on_link = np.empty((*batch, 2, n, 2))
        towards = np.empty((*batch, 2, n, 2))
        for group, core_of in groups:
            core = core_of(group, frame, times)
            dist[..., group.index] = core.dist
            reach[..., group.index] = core.reach
            on_link[..., group.index, :] = core.on_link
            towards[..., group.index, :] = core.towards
    clearance = dist - packed.everything.inflation
    clearance -= hw
    if packed.last_appearance > np.minimum.reduce(times, axis=None, initial=np.inf):
        appeared = (times[..., None] >= packed.everything.appear_at)[..., None, :]
        clearance = np.where(appeared, clearance, np.inf)
    return _Geometry(frame.links, clearance, on_link, towards, reach)


def clearances(
    arm: ArmLike,
    q: npt.ArrayLike,
    obstacles: Sequence[Obstacle],
    t: npt.ArrayLike,
    *,
    half_width: float = 0.02,
) -> FloatArray:
    """Surface-to-surface distance of each link to each obstacle.

    ``clearance = core distance - inflation - half_width`` (see the module docstring): the centre
    line's distance to the disc's centre minus its radius, to the segment minus half its
    thickness, to the box (minus the penetration depth when the centre line enters it).

    Parameters
    ----------
    arm : ArmLike
        Provides ``lengths = (l1, l2)`` [m].
    q : array_like, shape (..., 2)
        Joint angles [rad].
    obstacles : sequence of Disc, Segment or Box, length n_obs
    t : array_like, shape (...)
        Times [s]; broadcasts with ``q``'s leading axes.
    half_width : float
        The links' half-width ``d_a`` [m] (20 mm in the paper).

    Returns
    -------
    ndarray, shape (..., 2, n_obs)
        ``[..., link, obstacle]`` clearance [m]; ``<= 0`` in contact; ``+inf`` for an obstacle that
        has not appeared yet (``t < appear_at``).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> arm = SimpleNamespace(lengths=(1.2, 1.1))
    >>> rock = Disc(center=(0.6, 0.5), radius=0.1)
    >>> clearances(arm, [0.0, 0.0], [rock], 0.0).round(4).tolist()
    [[0.38], [0.661]]
    """
    hw = _number("sensing", "half_width", half_width, lower=0.0, strict=False)
    angles, times = _as_q(q), _as_t(t)
    packed = _pack(obstacles)
    if not packed.kinds:
        batch = np.broadcast_shapes(angles.shape[:-1], times.shape)
        return np.empty((*batch, 2, 0))
    return _geometry(_column_lengths(arm), angles, packed, times, hw).clearance


