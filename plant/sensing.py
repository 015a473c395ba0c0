"""The signed link-to-obstacle distances the arm's sonar reports.

The reading of the sonar (:class:`Sonar`, :func:`sense`): a signed distance per joint from the
clearances and the closest points of the geometry (:mod:`plant.kernels.geometry`). The numbers
are the kernel :func:`plant.kernels.sonar.sense`'s, the one the simulator's planner reads, called
row by row (:func:`plant.kernels.batch.sense`). The obstacles (:class:`Disc`, :class:`Segment`,
:class:`Box`) live in :mod:`plant.obstacles`, their clearances and positions
(:func:`plant.analysis.clearances`, :func:`plant.analysis.obstacle_positions`) in
:mod:`plant.analysis`.

Sign convention (DESIGN.md section 3). Joint ``i`` at ``o_i`` (the base for joint 1, the elbow
for joint 2) moves the links downstream of it (joint 1: links 1 and 2; joint 2: link 2). A point
``x`` of those links moves along ``z x (x - o_i)`` when ``q_i`` increases (counter-clockwise).
The obstacle lies on the LEFT of joint ``i`` -- and ``d_i < 0`` -- when it lies on that side of
the link's closest point ``x_c``::

    s = (p - x_c) . (z x (x_c - o_i)) = cross(x_c - o_i, p - x_c) > 0   =>   left, d_i < 0

with ``p`` the closest point of the obstacle's core (see :mod:`plant.kernels.geometry`). So
``d_i < 0`` exactly when increasing ``q_i`` brings the link closer to the obstacle. When ``x_c``
is the joint itself (the obstacle is behind the joint) the lever ``x_c - o_i`` is replaced by the
link's direction, its limit. When the centre line touches a segment or enters a box, ``p`` is the
obstacle's centre (segment midpoint, box centre). Ties (``s == 0``: the obstacle dead ahead along
the lever) count as right, ``d >= 0``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt

from fuzzyrled.errors import InputError
from fuzzyrled.types import BoolArray, FloatArray, IntArray
from plant.analysis import (
    ArmLike,
    as_angles,
    as_times,
    obstacle_table,
    rows_of,
)
from plant.obstacles import Obstacle, finite_number
from plant.params import SensorRecord

__all__ = ["SensorReading", "Sonar", "sense"]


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


@dataclass(frozen=True)
class Sonar:
    """The arm's sonar for fixed link lengths, obstacles and options, checked once.

    Built once (:meth:`from_arm`), then called per state: ``sonar(t, q)`` gives the
    :class:`SensorReading` of :func:`sense` with the kernels' records (the sensor and the
    obstacle array) built once.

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
    >>> from plant.obstacles import Disc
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
        _ = self._records  # checks the options and the obstacles now

    @cached_property
    def _records(self) -> tuple[SensorRecord, np.ndarray]:
        """The kernels' sensor record and obstacle array (checked)."""
        delta = finite_number("sense", "sonar_range", self.sonar_range, lower=0.0, strict=True)
        hw = finite_number("sensing", "half_width", self.half_width, lower=0.0, strict=False)
        lengths = [
            finite_number("sense", "lengths", v, lower=0.0, strict=True) for v in self.lengths
        ]
        if len(lengths) != 2:
            raise InputError(f"sense: lengths: expected two link lengths [m], got {self.lengths!r}")
        sensor = SensorRecord(
            l1=lengths[0], l2=lengths[1], half_width=hw, range=delta, sweep=bool(self.sweep)
        )
        return sensor, obstacle_table(self.obstacles)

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
        return self.read(as_angles(q), as_times(t))

    def read(self, q: FloatArray, t: FloatArray) -> SensorReading:
        """The reading at finite angles ``q (..., 2)`` [rad] and times ``t`` (broadcasting) [s].

        Unchecked: ``sonar(t, q)`` is the checked entry point. See :func:`sense` for the
        meaning of the fields.
        """
        from plant.kernels import batch

        sensor, table = self._records
        shape, q_rows, t_rows = rows_of(q, t)
        n = len(q_rows)
        d, nearest, clearance = np.empty((n, 2)), np.empty((n, 2), dtype=np.intp), np.empty(n)
        batch.sense(sensor, table, q_rows, t_rows, d, nearest, clearance)
        return SensorReading(
            d=d.reshape(*shape, 2),
            clearance=clearance.reshape(shape),
            nearest=nearest.reshape(*shape, 2),
            collided=(clearance <= 0.0).reshape(shape),
        )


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
    >>> from plant.obstacles import Disc
    >>> rock = Disc(center=(0.6, 0.5), radius=0.1)
    >>> reading = sense(arm, [0.0, 0.0], [rock], 0.0, sweep=False)
    >>> reading.d.round(4).tolist(), reading.nearest.tolist(), bool(reading.collided)
    ([-0.38, -0.661], [0, 0], False)

    Measured along the sweep (the default), joint 2's lever sees the disc at an angle, so its
    distance reads longer (clearance / |cos θ|):

    >>> sense(arm, [0.0, 0.0], [rock], 0.0).d.round(4).tolist()
    [-0.38, -1.0326]
    """
    sonar = Sonar(
        (arm.lengths[0], arm.lengths[1]), tuple(obstacles), sonar_range, half_width, sweep
    )
    return sonar(t, q)
