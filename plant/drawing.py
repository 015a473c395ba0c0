"""Shared drawing pieces of the run figures (:mod:`plant.figures`) and the animation.

The arm's joint points, an obstacle's patch, the reach circle, the workspace limits and a
headless figure (no pyplot state): what :mod:`plant.figures` and :mod:`plant.animation` both draw.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.types import FloatArray
from plant.obstacles import Box, Disc, Obstacle, Segment

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from plant.results import SimResult

__all__ = [
    "JOINT_COLOURS",
    "OBSTACLE_COLOUR",
    "arm_points",
    "frame_limits",
    "new_figure",
    "obstacle_patch",
    "reach_outline",
    "run_outcome",
    "set_frame",
]

#: Colours of joint 1 and joint 2 in every figure.
JOINT_COLOURS = ("tab:blue", "tab:orange")
#: Colour of obstacles (where they are not coloured by time).
OBSTACLE_COLOUR = "tab:red"


def new_figure(width: float, height: float) -> Figure:
    """A constrained-layout figure of ``width`` x ``height`` inches, not attached to pyplot."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def arm_points(lengths: Sequence[float], q: FloatArray) -> FloatArray:
    """Base, elbow and tip: shape (..., 3, 2) for q of shape (..., 2)."""
    q = np.asarray(q, dtype=float)
    elbow = lengths[0] * np.stack([np.cos(q[..., 0]), np.sin(q[..., 0])], axis=-1)
    tip = elbow + lengths[1] * np.stack(
        [np.cos(q[..., 0] + q[..., 1]), np.sin(q[..., 0] + q[..., 1])], axis=-1
    )
    return np.stack([np.zeros_like(elbow), elbow, tip], axis=-2)


def obstacle_patch(obstacle: Obstacle, reference: FloatArray, **style: Any) -> Any:
    """A matplotlib patch of ``obstacle`` with its reference point at ``reference``."""
    from matplotlib.patches import Circle, Polygon, Rectangle

    if isinstance(obstacle, Disc):
        return Circle(tuple(reference), obstacle.radius, **style)
    if isinstance(obstacle, Segment):
        offset = np.subtract(obstacle.end, obstacle.start)
        points = np.array([reference, reference + offset])
        width = max(obstacle.thickness, 0.04)
        direction = offset / np.linalg.norm(offset)
        normal = np.array([-direction[1], direction[0]]) * width / 2
        corners = [points[0] + normal, points[1] + normal, points[1] - normal, points[0] - normal]
        return Polygon(corners, closed=True, **style)
    assert isinstance(obstacle, Box)
    w, h = obstacle.size
    angle = obstacle.angle
    c, s = math.cos(angle), math.sin(angle)
    corner = np.asarray(reference) - np.array([c * w / 2 - s * h / 2, s * w / 2 + c * h / 2])
    return Rectangle(tuple(corner), w, h, angle=math.degrees(angle), **style)


def frame_limits(
    reach: float, obstacles: FloatArray, *, margin: float = 0.3
) -> tuple[FloatArray, FloatArray]:
    """Lower-left and upper-right corners [m] holding the reach circle and the obstacles' paths.

    Obstacle positions farther than two reaches from the base are left out (a far static
    obstacle would shrink the arm to a dot); ``margin`` [m] is added on every side.
    """
    lo = np.array([-reach, -reach])
    hi = np.array([reach, reach])
    if obstacles.size:
        pts = obstacles.reshape(-1, 2)
        pts = pts[np.all(np.abs(pts) < 2 * reach, axis=1)]
        if len(pts):
            lo = np.minimum(lo, pts.min(axis=0))
            hi = np.maximum(hi, pts.max(axis=0))
    return lo - margin, hi + margin


def set_frame(ax: Axes, reach: float, obstacles: FloatArray, *, margin: float = 0.3) -> None:
    """Equal-aspect limits of :func:`frame_limits`."""
    lo, hi = frame_limits(reach, obstacles, margin=margin)
    ax.set_aspect("equal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])


def reach_outline(radius: float) -> Any:
    """The circle of the arm's reach (a grey outline labelled "reach")."""
    from matplotlib.patches import Circle

    return Circle((0, 0), radius, fill=False, ls="-", lw=0.6, color="0.75", label="reach")


def run_outcome(result: SimResult) -> str:
    """How a run ended, for its figures' titles, with ``time_to_goal_s`` when it got there.

    E.g. ``"goal reached at 16.28 s"``, ``"goal not reached (collision at 3.41 s)"``, ``"goal not
    reached (run ended at 3.0 s)"`` (a run still moving at its end: status ``"timeout"``).
    """
    from plant.results import status_words

    goal = result.metrics.time_to_goal_s
    end = float(result.time[-1]) if len(result.time) else 0.0
    if goal is not None:
        text = f"goal reached at {goal:.2f} s"
        if result.status not in ("goal", "timeout"):
            text += f", then {status_words(result.status)} at {end:.2f} s"
    elif result.status == "timeout":
        text = f"goal not reached (run ended at {end:.1f} s)"
    else:
        text = f"goal not reached ({status_words(result.status)} at {end:.2f} s)"
    return text
