"""Numpy-facing wrappers over the kernels: clearances, obstacle positions, the Lyapunov V.

Figures, result assembly, checks and users call these on arrays of samples; each converts its
arguments at the boundary (angles ``q (..., 2)`` and times ``t (...)`` broadcast together, then
flattened to C-contiguous rows), calls one batch kernel of :mod:`plant.kernels.batch` -- the
simulator's own arithmetic, row by row -- and reshapes the result. The geometry is
:mod:`plant.kernels.geometry`'s: a link's clearance to an obstacle is the surface-to-surface
distance ``core distance − inflation − half_width`` (the disc's radius, half the segment's
thickness, 0 for a box; the links' half-width ``d_a``), negative inside a box by the penetration
depth, ``+inf`` before the obstacle appears.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np
import numpy.typing as npt

from fuzzyrled.errors import InputError
from fuzzyrled.types import FloatArray
from plant.obstacles import Box, Disc, Segment, finite_number
from plant.params import SensorRecord, obstacle_array

if TYPE_CHECKING:
    from plant.arm import TwoLinkArm
    from plant.motor import Motors
    from plant.obstacles import Obstacle

__all__ = [
    "ArmLike",
    "as_angles",
    "as_times",
    "clearances",
    "lyapunov",
    "obstacle_positions",
    "obstacle_table",
    "rows_of",
    "sensor_record",
]


class ArmLike(Protocol):
    """Anything with the two link lengths [m] (``plant.arm.TwoLinkArm`` qualifies)."""

    @property
    def lengths(self) -> tuple[float, float]:
        """Link lengths ``(l1, l2)`` [m]."""
        ...


def as_angles(q: npt.ArrayLike) -> FloatArray:
    """Joint angles as a float array of shape ``(..., 2)``, checked finite.

    Raises
    ------
    InputError
        A shape other than ``(..., 2)``, or a non-finite angle.

    Examples
    --------
    >>> as_angles([0.0, 1.0]).shape
    (2,)
    """
    arr = np.asarray(q, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise InputError(f"q: expected joint angles of shape (..., 2) [rad], got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError(f"q: expected finite joint angles [rad], got {arr[~np.isfinite(arr)][0]}")
    return arr


def as_times(t: npt.ArrayLike) -> FloatArray:
    """Times as a float array, checked finite.

    Examples
    --------
    >>> as_times(0.5).shape
    ()
    """
    arr = np.asarray(t, dtype=float)
    if not np.isfinite(arr).all():
        raise InputError(f"t: expected finite times [s], got {arr[~np.isfinite(arr)][0]}")
    return arr


def rows_of(q: FloatArray, t: FloatArray) -> tuple[tuple[int, ...], FloatArray, FloatArray]:
    """Angles ``(..., 2)`` and times broadcast together, as rows ``(N, 2)`` and ``(N,)``.

    Returns
    -------
    batch : tuple of int
        The broadcast batch shape ``(...)`` of ``q``'s leading axes and ``t``.
    q_rows : ndarray, shape (N, 2)
    t_rows : ndarray, shape (N,)

    Examples
    --------
    >>> batch, q, t = rows_of(np.zeros((4, 1, 2)), np.arange(3.0))
    >>> batch, q.shape, t.tolist()[:4]
    ((4, 3), (12, 2), [0.0, 1.0, 2.0, 0.0])
    """
    batch = np.broadcast_shapes(q.shape[:-1], t.shape)
    n = math.prod(batch)
    q_rows = np.ascontiguousarray(np.broadcast_to(q, (*batch, 2)).reshape(n, 2), dtype=float)
    t_rows = np.ascontiguousarray(np.broadcast_to(t, batch).reshape(n), dtype=float)
    return batch, q_rows, t_rows


def obstacle_table(obstacles: Sequence[Obstacle]) -> np.ndarray:
    """The obstacles as the kernels' array (:func:`plant.params.obstacle_array`), kinds checked.

    Raises
    ------
    InputError
        An entry that is not a Disc, Segment or Box.

    Examples
    --------
    >>> from plant.obstacles import Disc
    >>> obstacle_table([Disc(center=(1.0, 2.0), radius=0.1)]).shape
    (1,)
    """
    for i, o in enumerate(obstacles):
        if not isinstance(o, (Disc, Segment, Box)):
            raise InputError(f"obstacles[{i}]: expected Disc, Segment or Box, got {o!r}")
    return obstacle_array(obstacles)


def sensor_record(
    arm: ArmLike, half_width: float, *, sonar_range: float = math.inf, sweep: bool = False
) -> SensorRecord:
    """The kernels' sensor record: the links of ``arm``, their half-width ``d_a`` [m], options.

    Raises
    ------
    InputError
        A negative or non-finite ``half_width``.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> sensor_record(SimpleNamespace(lengths=(1.2, 1.1)), 0.02).l2
    1.1
    """
    hw = finite_number("sensing", "half_width", half_width, lower=0.0, strict=False)
    l1, l2 = (float(v) for v in arm.lengths)
    return SensorRecord(l1=l1, l2=l2, half_width=hw, range=float(sonar_range), sweep=bool(sweep))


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
    >>> from plant.obstacles import Disc
    >>> arm = SimpleNamespace(lengths=(1.2, 1.1))
    >>> rock = Disc(center=(0.6, 0.5), radius=0.1)
    >>> clearances(arm, [0.0, 0.0], [rock], 0.0).round(4).tolist()
    [[0.38], [0.661]]
    """
    from plant.kernels import batch

    sensor = sensor_record(arm, half_width)
    shape, q_rows, t_rows = rows_of(as_angles(q), as_times(t))
    table = obstacle_table(obstacles)
    out = np.empty((len(q_rows), 2, len(table)))
    batch.clearances(sensor, table, q_rows, t_rows, out)
    return out.reshape(*shape, 2, len(table))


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
        ``reference + velocity * (min(t, stop_at) - appear_at)`` (also before it appears).

    Examples
    --------
    >>> from plant.obstacles import Disc
    >>> moving = Disc(center=(1.9, 1.4), radius=0.15, velocity=(0.0, -0.3))
    >>> obstacle_positions([moving], [0.0, 2.0]).round(3).tolist()
    [[[1.9, 1.4]], [[1.9, 0.8]]]
    """
    from plant.kernels import batch

    times = as_times(t)
    table = obstacle_table(obstacles)
    t_rows = np.ascontiguousarray(times.reshape(-1), dtype=float)
    out = np.empty((len(t_rows), len(table), 2))
    batch.positions(table, t_rows, out)
    return out.reshape(*times.shape, len(table), 2)


def lyapunov(
    q: npt.ArrayLike,
    a: npt.ArrayLike,
    eta: npt.ArrayLike,
    *,
    arm: TwoLinkArm,
    motors: Motors,
) -> FloatArray:
    """Lyapunov function ``V = ½ aᵀ M(q) a + ½ ηᵀ L η`` of the closed loop.

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Joint angles [rad].
    a : array_like, shape (..., 2)
        ``a`` of :func:`plant.robust.control` [rad/s].
    eta : array_like, shape (..., 2)
        Current error ``η`` [A].
    arm : TwoLinkArm
        Arm whose inertia weighs ``a`` (the true one, to check the theory).
    motors : Motors
        Motors whose inductance weighs ``η``.

    Returns
    -------
    ndarray, shape (...)
        [J].

    Examples
    --------
    With ``a = −q̇`` and ``η = 0``, V is the kinetic energy:

    >>> from plant.arm import TwoLinkArm
    >>> from plant.motor import Motors
    >>> arm = TwoLinkArm()
    >>> v = lyapunov([0.1, 0.2], [-1.0, 0.5], [0.0, 0.0], arm=arm, motors=Motors())
    >>> bool(np.isclose(v, arm.kinetic_energy([0.1, 0.2], [1.0, -0.5])))
    True
    """
    from plant.arm import as_joint_array, joint_rows
    from plant.kernels import batch

    shape, (q_rows, a_rows, eta_rows) = joint_rows(
        as_joint_array(q, "q"), as_joint_array(a, "a"), as_joint_array(eta, "eta")
    )
    out = np.empty(len(q_rows))
    batch.lyapunov(arm.record, motors.record, q_rows, a_rows, eta_rows, out)
    return out.reshape(shape)
