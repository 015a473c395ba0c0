"""Obstacles and the signed link-to-obstacle distances the arm's sonar reports.

Three obstacle shapes, each static, moving at a constant velocity, or appearing at a given time:

* :class:`Disc` -- a circle (centre, radius);
* :class:`Segment` -- a wall or bar between two points, optionally thick;
* :class:`Box` -- a rectangle (centre, size, rotation).

Geometry is exact: every distance is a closed-form point--segment or segment--segment distance
between the links' centre lines and the obstacle's *core* (the disc's centre point, the
segment's centre line, the box itself), with the closest points on both, from which the side of
the obstacle (left or right of the link) follows. The clearance of a link to an obstacle is the
surface-to-surface distance::

    clearance = core distance - inflation - half_width

where the inflation is the disc's radius, half the segment's thickness, or 0 for a box, and
``half_width`` is the links' half-width ``d_a`` (20 mm in the paper). A link whose centre line
enters a box gets the negative signed distance (minus the penetration depth) as its core distance.

Time. An obstacle's reference point (disc or box centre, segment start) is given at the moment it
appears, ``t = appear_at`` (``0`` by default, the start of a run), and moves with its constant
velocity: ``position(t) = reference + velocity * (t - appear_at)``. Before ``appear_at`` an obstacle
does not exist for the arm: it is neither sensed nor collidable (its clearance is ``+inf``).

Sign convention (DESIGN.md section 3). Joint ``i`` at ``o_i`` (the base for joint 1, the elbow
for joint 2) moves the links downstream of it (joint 1: links 1 and 2; joint 2: link 2). A point
``x`` of those links moves along ``z x (x - o_i)`` when ``q_i`` increases (counter-clockwise).
The obstacle lies on the LEFT of joint ``i`` -- and ``d_i < 0`` -- when it lies on that side of
the link's closest point ``x_c``::

    s = (p - x_c) . (z x (x_c - o_i)) = cross(x_c - o_i, p - x_c) > 0   =>   left, d_i < 0

with ``p`` the closest point of the obstacle's core. So ``d_i < 0`` exactly when increasing
``q_i`` brings the link closer to the obstacle. When ``x_c`` is the joint itself (the obstacle is
behind the joint) the lever ``x_c - o_i`` is replaced by the link's direction, its limit. When the
centre line touches a segment or enters a box, ``p`` is the obstacle's centre (segment midpoint,
box centre). Ties (``s == 0``: the obstacle dead ahead along the lever) count as right, ``d >= 0``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from fuzzyrled._types import BoolArray, FloatArray, IntArray
from fuzzyrled.errors import InputError

__all__ = [
    "ArmLike",
    "Box",
    "Disc",
    "Obstacle",
    "Segment",
    "SensorReading",
    "clearances",
    "link_segments",
    "obstacle_positions",
    "sense",
]

#: Core distances at or below this [m] count as contact when choosing the side's reference point.
_CONTACT = 1e-12


# ----------------------------------------------------------------------------------------------
# Validation of obstacle parameters
# ----------------------------------------------------------------------------------------------


def _label(kind: str, name: str) -> str:
    return f"{kind} {name!r}" if name else kind


def _pair(owner: str, field: str, value: object) -> tuple[float, float]:
    """Return ``value`` as a pair of finite floats or raise :class:`InputError`."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.full(0, np.nan)
    if arr.shape != (2,) or not bool(np.all(np.isfinite(arr))):
        raise InputError(
            f"{owner}: {field}: expected a pair of finite numbers (x, y), got {value!r}"
        )
    return (float(arr[0]), float(arr[1]))


def _number(owner: str, field: str, value: object, *, lower: float | None, strict: bool) -> float:
    """Return ``value`` as a finite float (``> lower`` or ``>= lower``) or raise InputError."""
    bound = "" if lower is None else f" {'>' if strict else '>='} {lower:g}"
    expected = f"{owner}: {field}: expected a finite number{bound}, got {value!r}"
    if isinstance(value, bool):
        raise InputError(expected)
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(expected) from None
    ok = math.isfinite(x) and (lower is None or (x > lower if strict else x >= lower))
    if not ok:
        raise InputError(expected)
    return x


def _motion(obj: Disc | Segment | Box, kind: str) -> str:
    """Validate and normalise the fields every obstacle shares; return the error label."""
    if not isinstance(obj.name, str):
        raise InputError(f"{kind}: name: expected a string, got {obj.name!r}")
    owner = _label(kind, obj.name)
    object.__setattr__(obj, "velocity", _pair(owner, "velocity", obj.velocity))
    object.__setattr__(
        obj, "appear_at", _number(owner, "appear_at", obj.appear_at, lower=None, strict=False)
    )
    return owner


# ----------------------------------------------------------------------------------------------
# Obstacles
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class Disc:
    """A circular obstacle.

    Attributes
    ----------
    center : tuple of float, shape (2,)
        Centre at ``t = appear_at`` [m].
    radius : float
        Radius [m], ``> 0``.
    velocity : tuple of float, shape (2,)
        Constant velocity [m/s]; ``(0, 0)`` for a static disc.
    appear_at : float
        Time the disc appears [s]; before it, the disc is neither sensed nor collidable.
    name : str
        Label used in messages and plots.

    Raises
    ------
    fuzzyrled.errors.InputError
        (a ``ValueError``) when a number is not finite or the radius is not positive.

    Examples
    --------
    >>> Disc(center=(1.9, 1.4), radius=0.15, velocity=(0.0, -0.3)).radius
    0.15
    """

    center: tuple[float, float]
    radius: float
    velocity: tuple[float, float] = (0.0, 0.0)
    appear_at: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        owner = _motion(self, "Disc")
        object.__setattr__(self, "center", _pair(owner, "center", self.center))
        object.__setattr__(
            self, "radius", _number(owner, "radius", self.radius, lower=0.0, strict=True)
        )


@dataclass(frozen=True, kw_only=True)
class Segment:
    """A straight wall or bar between two points.

    Attributes
    ----------
    start, end : tuple of float, shape (2,)
        End points at ``t = appear_at`` [m]; distinct. ``start`` is the reference point.
    thickness : float
        Full thickness [m], ``>= 0``; the surface lies ``thickness / 2`` from the centre line.
    velocity : tuple of float, shape (2,)
        Constant velocity of the whole segment [m/s].
    appear_at : float
        Time the segment appears [s]; before it, it is neither sensed nor collidable.
    name : str
        Label used in messages and plots.

    Raises
    ------
    fuzzyrled.errors.InputError
        (a ``ValueError``) when a number is not finite, the end points coincide or the thickness
        is negative.

    Examples
    --------
    >>> Segment(start=(0.5, -1.0), end=(0.5, 1.0), thickness=0.05).end
    (0.5, 1.0)
    """

    start: tuple[float, float]
    end: tuple[float, float]
    thickness: float = 0.0
    velocity: tuple[float, float] = (0.0, 0.0)
    appear_at: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        owner = _motion(self, "Segment")
        start = _pair(owner, "start", self.start)
        end = _pair(owner, "end", self.end)
        if start == end:
            raise InputError(f"{owner}: end: expected a point distinct from start, got {end!r}")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)
        object.__setattr__(
            self, "thickness", _number(owner, "thickness", self.thickness, lower=0.0, strict=False)
        )


@dataclass(frozen=True, kw_only=True)
class Box:
    """A rectangular obstacle.

    Attributes
    ----------
    center : tuple of float, shape (2,)
        Centre at ``t = appear_at`` [m].
    size : tuple of float, shape (2,)
        Width and height [m] before rotation, both ``> 0``.
    angle : float
        Counter-clockwise rotation about the centre [rad].
    velocity : tuple of float, shape (2,)
        Constant velocity [m/s]; the box translates, it does not spin.
    appear_at : float
        Time the box appears [s]; before it, it is neither sensed nor collidable.
    name : str
        Label used in messages and plots.

    Raises
    ------
    fuzzyrled.errors.InputError
        (a ``ValueError``) when a number is not finite or a side is not positive.

    Examples
    --------
    >>> Box(center=(1.0, 1.0), size=(0.4, 0.2), angle=0.5).size
    (0.4, 0.2)
    """

    center: tuple[float, float]
    size: tuple[float, float]
    angle: float = 0.0
    velocity: tuple[float, float] = (0.0, 0.0)
    appear_at: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        owner = _motion(self, "Box")
        object.__setattr__(self, "center", _pair(owner, "center", self.center))
        size = _pair(owner, "size", self.size)
        if not (size[0] > 0.0 and size[1] > 0.0):
            raise InputError(f"{owner}: size: expected two sides > 0 [m], got {self.size!r}")
        object.__setattr__(self, "size", size)
        angle = _number(owner, "angle", self.angle, lower=None, strict=False)
        object.__setattr__(self, "angle", angle)


Obstacle = Disc | Segment | Box


class ArmLike(Protocol):
    """Anything with the two link lengths [m] (``plant.arm.TwoLinkArm`` qualifies)."""

    @property
    def lengths(self) -> tuple[float, float]:
        """Link lengths ``(l1, l2)`` [m]."""
        ...


@dataclass(frozen=True)
class SensorReading:
    """What the arm's sonar reports at one instant (or a batch of instants).

    Attributes
    ----------
    d : ndarray, shape (..., 2)
        Signed distance per joint [m]: the clearance to the nearest sensed obstacle from the links
        joint ``i`` moves, negative when it lies on the left (the side those links move to as
        ``q_i`` increases), clipped to ``[-sonar_range, sonar_range]``; ``+sonar_range`` when
        nothing is within range; ``0`` while a link penetrates the obstacle.
    clearance : ndarray, shape (...,)
        Smallest clearance over both links and all obstacles that have appeared [m], whatever the
        range; ``+inf`` when there is none.
    nearest : ndarray of int, shape (..., 2)
        Index (into the obstacle sequence) of the obstacle giving ``d_i``; ``-1`` when none sensed.
    collided : ndarray of bool, shape (...,)
        ``clearance <= 0``: a link touches or penetrates an obstacle.
    """

    d: FloatArray
    clearance: FloatArray
    nearest: IntArray
    collided: BoolArray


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


def _point_segment(p: FloatArray, a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Closest point of segment ``[a, b]`` to ``p`` and the distance; all shapes broadcast."""
    ab = b - a
    s = np.minimum(np.maximum(_divide(_dot(p - a, ab), _dot(ab, ab)), 0.0), 1.0)
    closest: FloatArray = a + s[..., None] * ab
    return closest, _norm(p - closest)


def _segment_segment(
    a0: FloatArray, a1: FloatArray, b0: FloatArray, b1: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Closest points on ``[a0, a1]`` and ``[b0, b1]`` and their distance; shapes broadcast.

    In the plane two segments that do not cross are closest at an end point of one of them, so the
    distance is the least of four point--segment distances; a proper crossing gives 0 at the
    intersection point (touching and collinear overlaps are already 0 among the four).
    """
    on_a0, dist0 = _point_segment(b0, a0, a1)
    on_a1, dist1 = _point_segment(b1, a0, a1)
    on_b0, dist2 = _point_segment(a0, b0, b1)
    on_b1, dist3 = _point_segment(a1, b0, b1)
    dists = (dist0, dist1, dist2, dist3)
    k = np.argmin(np.stack(dists), axis=0)
    dist = np.choose(k, dists)
    pa = np.choose(k[..., None], (on_a0, on_a1, a0, a1))
    pb = np.choose(k[..., None], (b0, b1, on_b0, on_b1))

    da, db = a1 - a0, b1 - b0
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


@dataclass(frozen=True, eq=False)
class _Packed:
    """A sequence of obstacles as arrays: all of them in order, and one :class:`_Group` per kind.

    ``kinds`` pairs each non-empty group with its core function; ``appearing`` says whether some
    obstacle appears after ``t = -inf`` (then a time mask is needed).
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
    def appearing(self) -> bool:
        return bool(np.any(self.everything.appear_at > -np.inf))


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
        ref=_readonly([r[0] for r in rows]).reshape(-1, 2),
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


_CoreFunction = Callable[["_Group", FloatArray, FloatArray, FloatArray], "_Core"]


@dataclass(frozen=True)
class _Core:
    """Core distance and closest points of the links to one kind of obstacle.

    ``dist (..., 2, n_k)`` [m] (negative inside a box), ``on_link`` ``(..., 2, n_k, 2)`` and
    ``on_obstacle`` broadcastable to it [m] (the latter: the point used for the side).
    """

    dist: FloatArray
    on_link: FloatArray
    on_obstacle: FloatArray


def _disc_core(group: _Group, a: FloatArray, b: FloatArray, t: FloatArray) -> _Core:
    centre = group.at(t)[..., None, :, :]
    on_link, dist = _point_segment(centre, a, b)
    return _Core(dist, on_link, centre)


def _segment_core(group: _Group, a: FloatArray, b: FloatArray, t: FloatArray) -> _Core:
    s0 = group.at(t)[..., None, :, :]
    on_link, on_obstacle, dist = _segment_segment(a, b, s0, s0 + group.extent)
    touching = (dist <= _CONTACT)[..., None]
    on_obstacle = np.where(touching, s0 + 0.5 * group.extent, on_obstacle)
    return _Core(dist, on_link, on_obstacle)


def _box_core(group: _Group, a: FloatArray, b: FloatArray, t: FloatArray) -> _Core:
    centre = group.at(t)[..., None, :, :]  # (..., 1, n, 2)
    half, cos, sin = group.extent, np.cos(group.angle), np.sin(group.angle)
    signs = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    corners = centre[..., None, :] + _rotate(signs * half[:, None, :], cos[:, None], sin[:, None])
    on_link, on_box, dists = _segment_segment(  # one row per edge: (..., 2, n, 4)
        a[..., None, :], b[..., None, :], corners, np.roll(corners, -1, axis=-2)
    )
    k = np.argmin(dists, axis=-1)
    dist = np.min(dists, axis=-1)
    on_link = np.choose(k[..., None], [on_link[..., e, :] for e in range(4)])
    on_box = np.choose(k[..., None], [on_box[..., e, :] for e in range(4)])

    local_start = _rotate(a - centre, cos, -sin)
    local_delta = _rotate(b - a, cos, -sin)
    depth, s = _box_inside_depth(local_start, local_delta, half)
    inside = depth < 0.0
    dist = np.where(inside, depth, dist)
    on_link = np.where(inside[..., None], a + s[..., None] * (b - a), on_link)
    on_box = np.where(inside[..., None], centre, on_box)
    return _Core(dist, on_link, on_box)


# ----------------------------------------------------------------------------------------------
# Public functions
# ----------------------------------------------------------------------------------------------


def _as_q(q: npt.ArrayLike) -> FloatArray:
    arr = np.asarray(q, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise InputError(f"q: expected joint angles of shape (..., 2) [rad], got shape {arr.shape}")
    if not bool(np.isfinite(arr).all()):
        raise InputError(f"q: expected finite joint angles [rad], got {arr[~np.isfinite(arr)][0]}")
    return arr


def _as_t(t: npt.ArrayLike) -> FloatArray:
    arr = np.asarray(t, dtype=float)
    if not bool(np.isfinite(arr).all()):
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
    l1, l2 = (float(x) for x in arm.lengths)
    return _links(np.array([l1, l2]), _as_q(q))


def _links(lengths: FloatArray, q: FloatArray) -> FloatArray:
    """:func:`link_segments` of checked angles ``q (..., 2)``; ``lengths (2,)`` [m]."""
    angles = np.cumsum(q, axis=-1)  # (q1, q1 + q2): the links' absolute directions
    out = np.empty((*q.shape[:-1], 2, 2, 2))
    base = out[..., 0, 0, :]
    base.fill(0.0)
    span = out[..., :, 1, :]  # (..., link, xy): each link's vector, then its end point
    np.cos(angles, out=span[..., 0])
    np.sin(angles, out=span[..., 1])
    span *= lengths[:, None]
    out[..., 1, 1, :] += span[..., 0, :]
    out[..., 1, 0, :] = out[..., 0, 1, :]
    return out


@dataclass(frozen=True)
class _Geometry:
    links: FloatArray  # (..., 2, 2, 2)
    clearance: FloatArray  # (..., 2, n)
    on_link: FloatArray  # (..., 2, n, 2)
    on_obstacle: FloatArray  # broadcastable to (..., 2, n, 2)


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
    links = _links(lengths, angles)
    a, b = links[..., :, None, 0, :], links[..., :, None, 1, :]  # (..., 2, 1, 2)
    groups = packed.kinds
    everything = packed.everything
    n = everything.index.shape[0]
    # near-parallel lines give huge (even inf) line parameters: every one is clipped to [0, 1]
    # or discarded by a mask, so the overflow is harmless
    with np.errstate(over="ignore", invalid="ignore"):
        if len(groups) == 1:  # one kind: its core is already in the caller's order
            group, core_of = groups[0]
            core = core_of(group, a, b, times)
            dist, on_link, on_obstacle = core.dist, core.on_link, core.on_obstacle
        else:
            dist = np.empty((*batch, 2, n))
            on_link = np.empty((*batch, 2, n, 2))
            on_obstacle = np.empty((*batch, 2, n, 2))
            for group, core_of in groups:
                core = core_of(group, a, b, times)
                dist[..., group.index] = core.dist
                on_link[..., group.index, :] = core.on_link
                on_obstacle[..., group.index, :] = core.on_obstacle
    dist = dist - everything.inflation
    dist -= hw
    if packed.appearing:
        appeared = (times[..., None] >= everything.appear_at)[..., None, :]
        dist = np.where(appeared, dist, np.inf)
    return _Geometry(links, dist, on_link, on_obstacle)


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
    lengths = np.array([float(x) for x in arm.lengths])
    if not packed.kinds:
        batch = np.broadcast_shapes(angles.shape[:-1], times.shape)
        return np.empty((*batch, 2, 0))
    return _geometry(lengths, angles, packed, times, hw).clearance


def _side(
    on_link: FloatArray, on_obstacle: FloatArray, joint: FloatArray, direction: FloatArray
) -> FloatArray:
    """Cosine between the link point's motion ``z x lever`` and the direction to the obstacle.

    Its sign is that of ``cross(lever, p - x_c)``: > 0 when the obstacle lies on the left of the
    moving link. Where the link touches the obstacle (no direction) it is ``±1`` by the side the
    obstacle's core lies on, or 0 on a tie.
    """
    lever = on_link - joint
    lever = np.where((_norm(lever) <= _CONTACT)[..., None], direction, lever)
    towards = on_obstacle - on_link
    cross = _cross(lever, towards)
    scale = _norm(lever)
    scale *= _norm(towards)
    positive = scale > _CONTACT
    cosine = np.divide(cross, scale, out=np.sign(cross), where=positive)
    return cosine


def _nearest(
    clearance: FloatArray,
    side: FloatArray,
    index: IntArray,
    sonar_range: float,
    *,
    sweep: bool,
) -> tuple[FloatArray, IntArray]:
    """Signed distance and obstacle index of the nearest of ``clearance (..., m)``, ``m >= 1``.

    With ``sweep`` the distance of each obstacle is its clearance divided by the cosine between
    the link's motion and the direction to the obstacle (``side``): the distance along the way
    the link sweeps. An obstacle straight ahead of the lever, which rotation neither approaches
    nor leaves, is then "far" (``±sonar_range``) on both sides, so ``d`` does not jump when it
    crosses from one side to the other. Ties go to the first candidate.
    """
    if sweep:
        with np.errstate(divide="ignore", invalid="ignore"):
            along = np.where(clearance > 0.0, clearance / np.abs(side), clearance)
        clearance = np.where(np.isnan(along), np.inf, along)
    m = clearance.shape[-1]
    k = np.argmin(clearance, axis=-1)
    flat = k.reshape(-1) + np.arange(0, k.size * m, m)
    c_min = clearance.reshape(-1)[flat].reshape(k.shape)
    left = side.reshape(-1)[flat].reshape(k.shape) > 0.0
    within = c_min <= sonar_range
    magnitude = np.maximum(c_min, 0.0)  # <= sonar_range where it is used
    d = np.where(within, np.where(left, -magnitude, magnitude), sonar_range)
    nearest: IntArray = np.where(within, index[k], -1)
    return d, nearest


@dataclass(frozen=True, eq=False)
class Sonar:
    """The arm's sonar for fixed link lengths and obstacles, checked once: :meth:`read` is lean.

    :func:`sense` checks its arguments and uses one of these (memoised); a simulator that reads
    the sonar many times builds one and calls :meth:`read` directly.

    Parameters
    ----------
    lengths : tuple of float
        Link lengths ``(l1, l2)`` [m], positive.
    obstacles : tuple of Disc, Segment or Box
        The obstacles, length n_obs.
    sonar_range : float
        Sensor range ``delta`` [m], ``> 0``.
    half_width : float
        The links' half-width ``d_a`` [m], ``>= 0``.
    sweep : bool
        Measure along the swept direction (see :func:`sense`).

    Raises
    ------
    fuzzyrled.errors.InputError
        A bad range, half-width, length or obstacle.

    Examples
    --------
    >>> sonar = Sonar((1.2, 1.1), (Disc(center=(0.6, 0.5), radius=0.1),), sweep=False)
    >>> sonar.read(np.array([0.0, 0.0]), np.array(0.0)).d.round(4).tolist()
    [-0.38, -0.661]
    """

    lengths: tuple[float, float]
    obstacles: tuple[Obstacle, ...]
    sonar_range: float = 2.8
    half_width: float = 0.02
    sweep: bool = True

    def __post_init__(self) -> None:
        delta = _number("sense", "sonar_range", self.sonar_range, lower=0.0, strict=True)
        hw = _number("sensing", "half_width", self.half_width, lower=0.0, strict=False)
        lengths = tuple(
            _number("sense", "lengths", v, lower=0.0, strict=True) for v in self.lengths
        )
        if len(lengths) != 2:
            raise InputError(f"sense: lengths: expected two link lengths [m], got {self.lengths!r}")
        object.__setattr__(self, "sonar_range", delta)
        object.__setattr__(self, "half_width", hw)
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(self, "_packed", _pack(self.obstacles))
        object.__setattr__(self, "_lengths", _readonly(lengths))
        n = len(self.obstacles)
        object.__setattr__(self, "_index", np.tile(np.arange(n, dtype=np.intp), 2))

    def read(self, q: FloatArray, t: FloatArray) -> SensorReading:
        """The reading at finite angles ``q (..., 2)`` [rad] and times ``t`` (broadcasting) [s].

        Unchecked: :func:`sense` is the checked entry point. See it for the meaning of the
        fields.
        """
        packed: _Packed = self._packed  # type: ignore[attr-defined]
        if not packed.kinds:
            batch = np.broadcast_shapes(q.shape[:-1], np.shape(t))
            return SensorReading(
                d=np.full((*batch, 2), self.sonar_range),
                clearance=np.full(batch, np.inf),
                nearest=np.full((*batch, 2), -1, dtype=np.intp),
                collided=np.zeros(batch, dtype=bool),
            )
        geo = _geometry(self._lengths, q, packed, t, self.half_width)  # type: ignore[attr-defined]
        return _reading(geo, self._index, self.sonar_range, self.sweep)  # type: ignore[attr-defined]


def _reading(geo: _Geometry, index: IntArray, sonar_range: float, sweep: bool) -> SensorReading:
    """Both joints' signed distances from one geometry (one side and one nearest pass)."""
    links, c, on_link = geo.links, geo.clearance, geo.on_link
    batch, n = c.shape[:-2], c.shape[-1]
    # joint axis j: joint 1 (base, both links) and joint 2 (elbow, link 2 only); the lever of a
    # link point is its offset from the joint, the link direction where it is the joint itself
    lever = np.empty((*batch, 2, 2, n, 2))
    lever[..., 0, :, :, :] = on_link
    np.subtract(on_link, links[..., 1, None, None, 0, :], out=lever[..., 1, :, :, :])
    contact = _norm(lever) <= _CONTACT
    if contact.any():
        direction = links[..., 1, :] - links[..., 0, :]  # (..., link, xy)
        joint_dir = np.empty((*batch, 2, 2, 1, 2))
        joint_dir[..., 0, :, 0, :] = direction
        joint_dir[..., 1, :, 0, :] = direction[..., 1:2, :]
        lever = np.where(contact[..., None], joint_dir, lever)
    towards = geo.on_obstacle - on_link  # (..., link, n, xy), the same for both joints
    cross = _cross(lever, towards[..., None, :, :, :])
    scale = _norm(lever)
    scale *= _norm(towards)[..., None, :, :]
    side = np.divide(cross, scale, out=np.sign(cross), where=scale > _CONTACT)
    candidates = np.empty((*batch, 2, 2, n))
    candidates[..., 0, :, :] = c
    candidates[..., 1, 0, :] = np.inf  # joint 2 does not move link 1
    candidates[..., 1, 1, :] = c[..., 1, :]
    d, nearest = _nearest(
        candidates.reshape(*batch, 2, 2 * n),
        side.reshape(*batch, 2, 2 * n),
        index,
        sonar_range,
        sweep=sweep,
    )
    clearance = np.asarray(np.min(c, axis=(-2, -1)))
    return SensorReading(
        d=d, clearance=clearance, nearest=nearest, collided=np.asarray(clearance <= 0.0)
    )


@functools.lru_cache(maxsize=64)
def _sonar(
    lengths: tuple[float, ...], obstacles: tuple[Obstacle, ...], delta: float, hw: float,
    sweep: bool,
) -> Sonar:
    return Sonar((lengths[0], lengths[1]), obstacles, delta, hw, sweep)


def sense(
    arm: ArmLike,
    q: npt.ArrayLike,
    obstacles: Sequence[Obstacle],
    t: npt.ArrayLike,
    *,
    sonar_range: float = 2.8,
    half_width: float = 0.02,
    sweep: bool = True,
) -> SensorReading:
    """Signed distances per joint, minimum clearance and collision flag.

    ``d_i`` is the clearance ``c`` to the nearest obstacle (that has appeared) from the links
    joint ``i`` moves -- joint 1: links 1 and 2; joint 2: link 2 only --, sensed when
    ``c <= sonar_range``, negative when the obstacle lies on the left (increasing ``q_i`` would
    bring the link closer; see the module docstring for the exact rule). ``d_i = +sonar_range``
    when nothing is sensed; ``d_i = 0`` while the link penetrates the obstacle. Ties between
    equally near obstacles go to link 1 first, then to the lower obstacle index.

    Parameters
    ----------
    arm : ArmLike
        Provides ``lengths = (l1, l2)`` [m].
    q : array_like, shape (..., 2)
        Joint angles [rad].
    obstacles : sequence of Disc, Segment or Box, length n_obs
    t : array_like, shape (...)
        Times [s]; broadcasts with ``q``'s leading axes.
    sonar_range : float
        Sensor range ``delta`` [m] (2.8 m in the paper), ``> 0``.
    half_width : float
        The links' half-width ``d_a`` [m] (20 mm in the paper), ``>= 0``.
    sweep : bool
        Measure each obstacle along the direction the link sweeps (default): its clearance
        divided by ``|cos θ|``, θ the angle between the closest link point's motion (as ``q_i``
        increases) and the direction to the obstacle. An obstacle beside a link (θ = 0) keeps its
        clearance; one straight ahead of the lever, which turning the joint neither approaches
        nor leaves, reads as out of range, so ``d`` changes continuously when an obstacle passes
        from one side to the other (with ``sweep=False``, the literal nearest clearance, ``d``
        jumps from ``+c`` to ``-c`` there and so does the planner's force). Collisions and
        ``clearance`` always use the true clearance.

    Returns
    -------
    SensorReading
        ``d (..., 2)``, ``clearance (...)``, ``nearest (..., 2)``, ``collided (...)``.

    Examples
    --------
    Arm straight along +x, a disc above link 1 -- counter-clockwise rotation of either joint lifts
    the links towards it, so it is on the left of joint 1; joint 2 sees it from link 2:

    >>> from types import SimpleNamespace
    >>> arm = SimpleNamespace(lengths=(1.2, 1.1))
    >>> rock = Disc(center=(0.6, 0.5), radius=0.1)
    >>> reading = sense(arm, [0.0, 0.0], [rock], 0.0, sweep=False)
    >>> reading.d.round(4).tolist(), reading.nearest.tolist(), bool(reading.collided)
    ([-0.38, -0.661], [0, 0], False)

    Measured along the sweep (the default), joint 2's lever sees the disc at an angle, so its
    distance reads longer (clearance / |cos θ|):

    >>> sense(arm, [0.0, 0.0], [rock], 0.0).d.round(4).tolist()
    [-0.38, -1.0326]
    """
    delta = _number("sense", "sonar_range", sonar_range, lower=0.0, strict=True)
    hw = _number("sensing", "half_width", half_width, lower=0.0, strict=False)
    angles, times = _as_q(q), _as_t(t)
    _pack(obstacles)  # checks the obstacle kinds
    sonar = _sonar(tuple(float(x) for x in arm.lengths), tuple(obstacles), delta, hw, sweep)
    return sonar.read(angles, times)
