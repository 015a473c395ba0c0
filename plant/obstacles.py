"""The obstacles the arm moves among, and the checks of their parameters.

Three obstacle shapes, each static, moving at a constant velocity, or appearing at a given time:

* :class:`Disc` -- a circle (centre, radius);
* :class:`Segment` -- a wall or bar between two points, optionally thick;
* :class:`Box` -- a rectangle (centre, size, rotation).

Time. An obstacle's reference point (disc or box centre, segment start) is given at the moment it
appears, ``t = appear_at`` (``0`` by default, the start of a run), and moves with its constant
velocity until it parks at ``stop_at`` (``inf`` by default):
``position(t) = reference + velocity * (min(t, stop_at) - appear_at)``. Before ``appear_at``
an obstacle does not exist for the arm: it is neither sensed nor collidable (clearance ``+inf``).

The kernels read them as one array of :data:`plant.params.OBSTACLE` records
(:func:`plant.params.obstacle_array`); their distances to the links are
:mod:`plant.kernels.geometry`'s (numpy: :func:`plant.analysis.clearances`), the sonar reading
:mod:`plant.sensing`'s (which re-exports the names here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fuzzyrled.errors import InputError

__all__ = ["Box", "Disc", "Obstacle", "Segment", "finite_number"]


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


def finite_number(
    owner: str, field: str, value: object, *, lower: float | None, strict: bool
) -> float:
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
        obj, "appear_at", finite_number(owner, "appear_at", obj.appear_at, lower=None, strict=False)
    )
    stop = obj.stop_at
    if not (isinstance(stop, (int, float)) and not isinstance(stop, bool) and stop == stop):
        raise InputError(f"{owner}: stop_at: expected a time [s] or inf, got {stop!r}")
    if stop < obj.appear_at:
        raise InputError(
            f"{owner}: stop_at: {stop:g} s comes before appear_at {obj.appear_at:g} s"
        )
    object.__setattr__(obj, "stop_at", float(stop))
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
    stop_at : float
        Time it stops moving and parks [s] (``inf``: never).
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
    stop_at: float = math.inf
    name: str = ""

    def __post_init__(self) -> None:
        owner = _motion(self, "Disc")
        object.__setattr__(self, "center", _pair(owner, "center", self.center))
        object.__setattr__(
            self, "radius", finite_number(owner, "radius", self.radius, lower=0.0, strict=True)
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
    stop_at: float = math.inf
    name: str = ""

    def __post_init__(self) -> None:
        owner = _motion(self, "Segment")
        start = _pair(owner, "start", self.start)
        end = _pair(owner, "end", self.end)
        if start == end:
            raise InputError(f"{owner}: end: expected a point distinct from start, got {end!r}")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)
        thickness = finite_number(owner, "thickness", self.thickness, lower=0.0, strict=False)
        object.__setattr__(self, "thickness", thickness)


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
    stop_at: float = math.inf
    name: str = ""

    def __post_init__(self) -> None:
        owner = _motion(self, "Box")
        object.__setattr__(self, "center", _pair(owner, "center", self.center))
        size = _pair(owner, "size", self.size)
        if not (size[0] > 0.0 and size[1] > 0.0):
            raise InputError(f"{owner}: size: expected two sides > 0 [m], got {self.size!r}")
        object.__setattr__(self, "size", size)
        angle = finite_number(owner, "angle", self.angle, lower=None, strict=False)
        object.__setattr__(self, "angle", angle)


Obstacle = Disc | Segment | Box
