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
from typing import NamedTuple, Protocol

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


# ----------------------------------------------------------------------------------------------
# The sonar: per-probe geometry of a flat batch, then one side and one nearest pass
# ----------------------------------------------------------------------------------------------
#
# A probe is a (joint, link, obstacle) triple. For n obstacles the P = 4 n probes are laid out in
# four blocks of n: (joint 1, link 1), (joint 1, link 2), (joint 2, link 1), (joint 2, link 2);
# joint 2 does not move link 1, so its block is a placeholder whose clearance is +inf (its
# inflation is -inf). The first 2 n probes are every (link, obstacle) pair once, link-major as
# the ``(2, n)`` of :func:`clearances`. Vectors are stored x, y first: (2, N, P). Every array of
# a call has one shape, so each step is one numpy operation on the whole batch, and the numbers
# are those of the point--segment geometry above, operation by operation.


class _Probes(NamedTuple):
    """Geometry of ``N`` configurations at their ``P`` probes.

    ``clearance (N, P)`` [m] (``+inf`` before an obstacle appears and for placeholders);
    ``lever (2, N, P)`` the closest link point's offset from the probe's joint [m]; ``towards
    (2, N, P)`` the vector from that point to the obstacle point used for the side and ``reach
    (N, P)`` its length [m]; ``span (2, N, P)`` the link's vector [m] and ``span_square (N, P)``
    its squared length [m²].
    """

    clearance: FloatArray
    lever: FloatArray
    towards: FloatArray
    reach: FloatArray
    span: FloatArray
    span_square: FloatArray


def _zero_d(x: float) -> FloatArray:
    """A read-only 0-d array: as an operand, cheaper than a Python float on small arrays."""
    return _readonly(x)


_ZERO = _zero_d(0.0)
_ONE = _zero_d(1.0)
_INF = _zero_d(np.inf)
_CONTACT_0D = _zero_d(_CONTACT)


def _probe_blocks(n: int) -> tuple[IntArray, IntArray]:
    """Per probe: its obstacle and its (joint, link) block (0..3), shape (4 n,) each."""
    return np.tile(np.arange(n, dtype=np.intp), 4), np.repeat(np.arange(4, dtype=np.intp), n)


@dataclass(frozen=True, eq=False)
class _Plan:
    """Everything a reading needs that does not depend on the state, as ready-shaped arrays.

    ``lengths (2, 1, 2)`` ``[xy, ., link]`` [m]; ``ends (2, 3 P)``: with ``u (2, N, 2)`` the
    links' vectors, ``u @ ends`` is each probe's link start, link end and joint position (sums
    of ``u`` with weights 0 and 1: exact); ``ref``, ``velocity (2, 1, P)``, ``appear_at``,
    ``inflation (1, P)`` of each probe's obstacle (discs only; ``static``: none moves;
    ``appearing``: some ``appear_at`` is not 0); ``guard``: link spans may round to zero
    length (absurdly short links), so their squared length needs the zero guard of
    :func:`_safe_square`.
    """

    n: int
    lengths: FloatArray
    ends: FloatArray
    discs: bool
    static: bool
    appearing: bool
    guard: bool
    ref: FloatArray
    velocity: FloatArray
    appear_at: FloatArray
    inflation: FloatArray
    last_appearance: float
    half_width: FloatArray
    sonar_range: FloatArray
    obstacle_count: IntArray

    @classmethod
    def build(cls, lengths: tuple[float, float], packed: _Packed, hw: float, delta: float) -> _Plan:
        everything = packed.everything
        n = everything.index.shape[0]
        obstacle, block = _probe_blocks(n)
        link = block % 2
        ends = np.zeros((2, 3, 4 * n))  # [link, (start, end, joint), probe]
        ends[0, 0] = link  # link 2 starts at the elbow, the end of link 1
        ends[0, 1] = 1.0  # every link's end: link 1's at u1, link 2's at u1 + u2
        ends[1, 1] = link
        ends[0, 2] = block >= 2  # joint 2 sits at the elbow
        inflation = everything.inflation[None, obstacle].copy()
        inflation[:, 2 * n : 3 * n] = -np.inf  # placeholders: clearance +inf
        l1, l2 = lengths
        return cls(
            n=n,
            lengths=_readonly(np.broadcast_to(np.array(lengths), (2, 1, 2))),
            ends=_readonly(ends.reshape(2, 12 * n)),
            discs=len(packed.kinds) == 1 and packed.discs is not None,
            static=not bool(np.any(everything.velocity)),
            appearing=bool(np.any(everything.appear_at)),
            # (elbow + u2) - elbow and |u|^2 cannot round to 0 for links of these proportions
            guard=not (min(l1, l2) >= 1e-140 and l2 >= l1 * 2.0**-50),
            ref=_readonly(everything.ref.T[:, None, obstacle]),
            velocity=_readonly(everything.velocity.T[:, None, obstacle]),
            appear_at=_readonly(everything.appear_at[None, obstacle]),
            inflation=_readonly(inflation),
            last_appearance=packed.last_appearance,
            half_width=_zero_d(hw),
            sonar_range=_zero_d(delta),
            obstacle_count=np.asarray(n, dtype=np.intp),
        )

    def disc_probes(self, q: FloatArray, t: FloatArray) -> _Probes:
        """Probes of angles ``q (N, 2)`` at times ``t`` (0-d or ``(N,)``) among discs only."""
        probes = 4 * self.n
        u = np.empty((2, q.shape[0], 2))  # [xy, state, link]: each link's vector l (cos, sin)
        angles = np.add.accumulate(q, 1)  # (q1, q1 + q2)
        np.cos(angles, out=u[0])
        np.sin(angles, out=u[1])
        u *= self.lengths
        ends = np.matmul(u, self.ends)
        start, joint = ends[:, :, :probes], ends[:, :, 2 * probes :]
        span = ends[:, :, probes : 2 * probes] - start
        square = _dot_rows(span, span)
        safe_square = np.where(square == 0.0, np.inf, square) if self.guard else square
        times = t.reshape(-1, 1) if t.ndim else t  # (N, 1) against (1, P), or one time
        centre = self.ref
        if not self.static:
            elapsed = times - self.appear_at if self.appearing else times  # t - 0 is t
            centre = centre + self.velocity * elapsed
        s = _dot_rows(centre - start, span)
        s /= safe_square
        np.maximum(s, _ZERO, out=s)
        np.minimum(s, _ONE, out=s)
        on_link = start + s * span
        towards = centre - on_link
        reach = np.sqrt(_dot_rows(towards, towards))
        clearance = reach - self.inflation
        clearance -= self.half_width
        if self.last_appearance > times.ravel()[times.argmin()]:
            np.copyto(clearance, _INF, where=times < self.appear_at)
        on_link -= joint  # the lever
        return _Probes(clearance, on_link, towards, reach, span, square)

    def general_probes(
        self, lengths: FloatArray, packed: _Packed, q: FloatArray, t: FloatArray
    ) -> _Probes:
        """:meth:`disc_probes` for any obstacles, from the cores of :func:`_geometry`."""
        n, batch = self.n, q.shape[0]
        geo = _geometry(lengths, q, packed, t, float(self.half_width))
        obstacle, block = _probe_blocks(n)
        pair = (block % 2) * n + obstacle  # (link, obstacle) pair of each probe

        def scalars(x: FloatArray) -> FloatArray:  # (N, 2, n) -> (N, P)
            out: FloatArray = x.reshape(batch, 2 * n).take(pair, axis=1)
            return out

        def vectors(x: FloatArray) -> FloatArray:  # (N, 2, n, 2) -> (2, N, P)
            out: FloatArray = x.reshape(batch, 2 * n, 2).transpose(2, 0, 1).take(pair, axis=2)
            return out

        links = geo.links  # (N, link, end, xy)
        span = (links[:, :, 1, :] - links[:, :, 0, :]).transpose(2, 0, 1).take(block % 2, axis=2)
        joint = np.zeros((2, batch, 4 * n))
        joint[:, :, 2 * n :] = links[:, 1, 0, :].T[:, :, None]
        clearance = scalars(geo.clearance)
        clearance[:, 2 * n : 3 * n] = np.inf
        lever = vectors(geo.on_link) - joint
        square = _dot_rows(span, span)
        return _Probes(clearance, lever, vectors(geo.towards), scalars(geo.reach), span, square)


@functools.lru_cache(maxsize=32)
def _offsets(batch: int, probes: int) -> IntArray:
    """Flat index offsets ``(N, 2)`` of state ``r``'s joint-1 and joint-2 blocks in ``(N, P)``."""
    out: IntArray = np.arange(batch, dtype=np.intp)[:, None] * probes + np.array([0, probes // 2])
    out.flags.writeable = False
    return out


_NONE = np.asarray(-1, dtype=np.intp)


class _Readout(NamedTuple):
    d: FloatArray  # (N, 2)
    nearest: IntArray  # (N, 2)
    clearance: FloatArray  # (N,)


def _probe_reading(p: _Probes, plan: _Plan, sweep: bool) -> _Readout:
    """Both joints' signed distances, nearest obstacles and the clearance from the probes.

    The side of a probe is the cosine between the closest point's motion ``z x lever`` and the
    direction to the obstacle, ``cross(lever, towards) / (|lever| |towards|)``: > 0 when the
    obstacle lies on the left of the moving link; where the closest point is the joint itself
    the lever is the link's direction; where the link touches the obstacle it is ``±1`` by the
    side the obstacle's core lies on, or 0 on a tie. With ``sweep`` each obstacle's distance is
    its clearance divided by ``|cosine|`` (the distance along the way the link sweeps: one
    straight ahead of the lever is out of range on both sides, so ``d`` does not jump when it
    crosses from one side to the other). Each joint's nearest is the least of its block of
    2 n candidates (ties to the first); ``d`` is its distance, negative on the left.
    """
    clearance, lever, towards, reach, span, span_square = p
    batch, probes = clearance.shape
    length = np.sqrt(_dot_rows(lever, lever))
    joint = length <= _CONTACT_0D  # the closest point is the joint: the lever is the link
    np.copyto(lever, span, where=joint)
    np.copyto(length, np.sqrt(span_square), where=joint)
    cross = lever[0] * towards[1]
    cross -= lever[1] * towards[0]
    scale = length * reach
    side = np.divide(cross, scale, out=np.sign(cross), where=scale > _CONTACT_0D)
    if sweep:
        cosine = np.abs(side)
        # clearance / |cos|: +inf where the cosine is 0; the clearance itself where it is <= 0
        along = np.empty((batch, probes))
        along.fill(np.inf)
        with np.errstate(over="ignore"):  # a cosine of ~1e-300: inf, as meant
            np.divide(clearance, cosine, out=along, where=cosine > _ZERO)
        np.copyto(along, clearance, where=clearance <= _ZERO)
    else:
        along = clearance
    k = along.reshape(batch, 2, probes // 2).argmin(axis=2)
    k += _offsets(batch, probes)
    c_min = along.take(k)
    d = np.maximum(c_min, _ZERO)
    d = np.copysign(d, _ZERO - side.take(k), out=d)  # negative on the left (side > 0)
    beyond = c_min > plan.sonar_range
    np.copyto(d, plan.sonar_range, where=beyond)  # nothing sensed: +sonar_range
    nearest: IntArray = k % plan.obstacle_count
    np.copyto(nearest, _NONE, where=beyond)
    return _Readout(d, nearest, np.minimum.reduce(clearance, 1))


@dataclass(frozen=True, eq=False)
class Sonar:
    """The arm's sonar for fixed link lengths, obstacles and options, checked once.

    Built once (:meth:`from_arm`), then called per state: ``sonar(t, q)`` gives the
    :class:`SensorReading` of :func:`sense` -- the same numbers, to the bit -- without re-checking
    the obstacles and options or re-packing them into arrays: every per-obstacle parameter is laid
    out once in the shape the reading uses. :func:`sense` builds one (memoised) per call; a
    simulator that reads the sonar many times holds one.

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
    >>> from types import SimpleNamespace
    >>> arm = SimpleNamespace(lengths=(1.2, 1.1))
    >>> sonar = Sonar.from_arm(arm, [Disc(center=(0.6, 0.5), radius=0.1)], sweep=False)
    >>> sonar(0.0, [0.0, 0.0]).d.round(4).tolist()
    [-0.38, -0.661]
    >>> sonar(0.0, [[0.0, 0.0], [0.5, 0.0]]).nearest.tolist()
    [[0, 0], [0, 0]]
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
        object.__setattr__(self, "sweep", bool(self.sweep))
        object.__setattr__(self, "sonar_range", delta)
        object.__setattr__(self, "half_width", hw)
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        packed = _pack(self.obstacles)
        object.__setattr__(self, "_packed", packed)
        object.__setattr__(self, "_lengths", _readonly([[v] for v in lengths]))
        object.__setattr__(self, "_plan", _Plan.build((lengths[0], lengths[1]), packed, hw, delta))

    @classmethod
    def from_arm(
        cls,
        arm: ArmLike,
        obstacles: Sequence[Obstacle],
        *,
        sonar_range: float = 2.8,
        half_width: float = 0.02,
        sweep: bool = True,
    ) -> Sonar:
        """The sonar of ``arm`` (its link lengths) among ``obstacles``; options as :func:`sense`.

        Examples
        --------
        >>> from types import SimpleNamespace
        >>> Sonar.from_arm(SimpleNamespace(lengths=(1.2, 1.1)), []).sonar_range
        2.8
        """
        return cls(
            (arm.lengths[0], arm.lengths[1]),
            tuple(obstacles),
            sonar_range=sonar_range,
            half_width=half_width,
            sweep=sweep,
        )

    def __call__(self, t: npt.ArrayLike, q: npt.ArrayLike) -> SensorReading:
        """The reading at times ``t`` and joint angles ``q`` (see :func:`sense` for the fields).

        Parameters
        ----------
        t : array_like, shape (...)
            Times [s], finite; broadcasts with ``q``'s leading axes.
        q : array_like, shape (..., 2)
            Joint angles [rad], finite.

        Returns
        -------
        SensorReading

        Raises
        ------
        fuzzyrled.errors.InputError
            ``q`` not of shape (..., 2), or a non-finite angle or time.
        """
        return self.read(_as_q(q), _as_t(t))

    def read(self, q: FloatArray, t: FloatArray) -> SensorReading:
        """The reading at finite angles ``q (..., 2)`` [rad] and times ``t`` (broadcasting) [s].

        Unchecked: ``sonar(t, q)`` is the checked entry point. See :func:`sense` for the
        meaning of the fields.
        """
        batch = q.shape[:-1]
        if t.ndim and t.shape != batch:  # a single time broadcasts by itself
            batch = np.broadcast_shapes(batch, t.shape)
            q = np.broadcast_to(q, (*batch, 2))
            t = np.broadcast_to(t, batch)
        size = math.prod(batch)
        plan: _Plan = self._plan  # type: ignore[attr-defined]
        if plan.n == 0 or size == 0:
            return SensorReading(
                d=np.full((*batch, 2), self.sonar_range),
                clearance=np.full(batch, np.inf),
                nearest=np.full((*batch, 2), -1, dtype=np.intp),
                collided=np.zeros(batch, dtype=bool),
            )
        flat_q = q.reshape(size, 2)
        flat_t = t.reshape(size) if t.ndim else t
        if plan.discs:
            probes = plan.disc_probes(flat_q, flat_t)
        else:
            probes = plan.general_probes(self._lengths, self._packed, flat_q, flat_t)  # type: ignore[attr-defined]
        d, nearest, clearance = _probe_reading(probes, plan, self.sweep)
        collided = clearance <= _ZERO
        return SensorReading(
            d=d.reshape(*batch, 2),
            clearance=clearance.reshape(batch),
            nearest=nearest.reshape(*batch, 2),
            collided=collided.reshape(batch),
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
