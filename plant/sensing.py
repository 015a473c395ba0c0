"""The signed link-to-obstacle distances the arm's sonar reports.

The obstacles (:class:`Disc`, :class:`Segment`, :class:`Box`) live in :mod:`plant.obstacles`,
their clearances to the links (:func:`clearances`, :func:`link_segments`,
:func:`obstacle_positions`) in :mod:`plant.geometry`; this module re-exports them. Here: the
reading of the sonar (:class:`Sonar`, :func:`sense`), a signed distance per joint from the
clearances and the closest points of the geometry.

Sign convention (DESIGN.md section 3). Joint ``i`` at ``o_i`` (the base for joint 1, the elbow
for joint 2) moves the links downstream of it (joint 1: links 1 and 2; joint 2: link 2). A point
``x`` of those links moves along ``z x (x - o_i)`` when ``q_i`` increases (counter-clockwise).
The obstacle lies on the LEFT of joint ``i`` -- and ``d_i < 0`` -- when it lies on that side of
the link's closest point ``x_c``::

    s = (p - x_c) . (z x (x_c - o_i)) = cross(x_c - o_i, p - x_c) > 0   =>   left, d_i < 0

with ``p`` the closest point of the obstacle's core (see :mod:`plant.geometry`). So ``d_i < 0``
exactly when increasing ``q_i`` brings the link closer to the obstacle. When ``x_c`` is the joint
itself (the obstacle is behind the joint) the lever ``x_c - o_i`` is replaced by the link's
direction, its limit. When the centre line touches a segment or enters a box, ``p`` is the
obstacle's centre (segment midpoint, box centre). Ties (``s == 0``: the obstacle dead ahead along
the lever) count as right, ``d >= 0``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from fuzzyrled._types import BoolArray, FloatArray, IntArray
from fuzzyrled.errors import InputError
from plant.geometry import (
    _CONTACT,
    ArmLike,
    _as_q,
    _as_t,
    _dot_rows,
    _geometry,
    _pack,
    _Packed,
    _readonly,
    clearances,
    link_segments,
    obstacle_positions,
)
from plant.obstacles import Box, Disc, Obstacle, Segment, _number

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
# The sonar: per-probe geometry of a flat batch, then one side and one nearest pass
# ----------------------------------------------------------------------------------------------
#
# A probe is a (joint, link, obstacle) triple. For n obstacles the P = 4 n probes are laid out in
# four blocks of n: (joint 1, link 1), (joint 1, link 2), (joint 2, link 1), (joint 2, link 2);
# joint 2 does not move link 1, so its block is a placeholder whose clearance is +inf (its
# inflation is -inf). The first 2 n probes are every (link, obstacle) pair once, link-major as
# the ``(2, n)`` of :func:`clearances`. Vectors are stored x, y first: (2, N, P). Every array of
# a call has one shape, so each step is one numpy operation on the whole batch, and the numbers
# are those of the point--segment geometry of :mod:`plant.geometry`, operation by operation.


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
    :func:`plant.geometry._safe_square`.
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
        """:meth:`disc_probes` for any obstacles, from the cores of ``plant.geometry._geometry``."""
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
