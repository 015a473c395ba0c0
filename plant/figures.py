"""Figures of a simulation run: workspace snapshots, time series and energy (:func:`write_all`).

Compute and draw apart: every function takes a finished :class:`~plant.results.SimResult` and the
:class:`~plant.scenario.Scenario` it came from (for the arm's lengths, the obstacles' shapes and
when they appear, the sonar's range), draws on an ``ax``/``fig`` it is given or creates a
:class:`matplotlib.figure.Figure` of its own (no pyplot state, so everything renders headless),
and returns what it drew.

- :func:`plot_workspace` — like the paper's Fig. 3: the arm at regular instants and the moving
  obstacles where they were at those instants, both coloured by time on one colour bar; the tip's
  path, the sonar's range around the links, where and when an unknown obstacle appears.
- :func:`plot_time_series` — like Fig. 4: joint angles and velocities [deg, deg/s], position
  errors and the signed obstacle distances, with the goal time and the run's events marked.
- :func:`plot_energy` — V(t) on a log axis, currents and voltages.
- :func:`write_all` — all of them (and the animation, :mod:`plant.animation`) into a folder.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.types import BoolArray, FloatArray
from plant.drawing import (
    JOINT_COLOURS,
    OBSTACLE_COLOUR,
    arm_points,
    frame_limits,
    new_figure,
    obstacle_patch,
    reach_outline,
    run_outcome,
    set_frame,
)
from plant.obstacles import Obstacle
from plant.results import status_words

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.colors import Colormap, Normalize
    from matplotlib.figure import Figure

    from plant.results import SimResult
    from plant.scenario import Scenario

__all__ = ["TIME_COLOURS", "plot_energy", "plot_time_series", "plot_workspace", "write_all"]

#: The colour map of time in the workspace figure (arm poses, moving obstacles, tip path): light
#: early, dark late (viridis from yellow-green to purple).
TIME_COLOURS = "viridis_r"
#: The part of :data:`TIME_COLOURS` used: its lightest yellow is too pale on white.
_TIME_SPAN = (0.12, 1.0)
#: Space around the reach and the obstacles' paths in the workspace [m] (room for time labels).
_MARGIN = 0.45
#: Line styles of the events marked on the time axes.
_EVENT_STYLE: dict[str, dict[str, Any]] = {
    "goal": {"color": "tab:green", "ls": "--", "lw": 1.2},
    "appear": {"color": "tab:purple", "ls": "-.", "lw": 1.2},
    "collision": {"color": OBSTACLE_COLOUR, "ls": "-", "lw": 1.5},
    "end": {"color": "0.3", "ls": ":", "lw": 1.5},
}


@dataclass(frozen=True)
class _Event:
    """Something that happened at ``time`` [s]: ``kind`` (a key of ``_EVENT_STYLE``), in words."""

    time: float
    kind: str
    label: str


def _events(result: SimResult, obstacles: Sequence[Obstacle]) -> list[_Event]:
    """The goal time, unknown obstacles appearing, a collision, or another early end."""
    t = result.time
    events = []
    goal = result.metrics.time_to_goal_s
    if goal is not None:
        events.append(_Event(goal, "goal", f"goal reached, {goal:.2f} s"))
    for j, obstacle in enumerate(obstacles):
        if t[0] < obstacle.appear_at <= t[-1]:
            name = obstacle.name or f"obstacle {j + 1}"
            events.append(
                _Event(obstacle.appear_at, "appear", f"{name} appears, {obstacle.appear_at:.1f} s")
            )
    if result.status == "collision":
        touching = np.flatnonzero(result.clearance <= 0.0)
        when = float(t[touching[0]]) if touching.size else float(t[-1])
        events.append(_Event(when, "collision", f"collision, {when:.2f} s"))
    elif result.status not in ("goal", "timeout"):
        end = float(t[-1])
        events.append(_Event(end, "end", f"{status_words(result.status)}, {end:.2f} s"))
    return sorted(events, key=lambda e: e.time)


def _appeared(result: SimResult, j: int) -> BoolArray:
    """Whether obstacle j exists (has appeared) at each sample: shape (T,)."""
    oc = result.obstacle_clearance
    if oc.size == 0:
        return np.ones(len(result.time), dtype=bool)
    return np.isfinite(oc[:, j])


def _time_colours(result: SimResult) -> tuple[Colormap, Normalize]:
    from matplotlib import colormaps
    from matplotlib.colors import ListedColormap, Normalize

    base = colormaps[TIME_COLOURS]
    cmap = ListedColormap(base(np.linspace(*_TIME_SPAN, 256)), name="time")
    end = float(result.time[-1])
    return cmap, Normalize(float(result.time[0]), end if end > result.time[0] else end + 1.0)


def _link_distance(lengths: tuple[float, float], q: FloatArray, points: FloatArray) -> FloatArray:
    """Distance [m] from ``points (..., 2)`` to the nearer link centre line of the arm at ``q``."""
    joints = arm_points(lengths, q)
    best = np.full(points.shape[:-1], np.inf)
    for a, b in ((joints[0], joints[1]), (joints[1], joints[2])):
        ab = b - a
        s = np.clip(((points - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(points - (a + s[..., None] * ab), axis=-1))
    return best


def _draw_sonar_range(ax: Axes, result: SimResult, scenario: Scenario, k: int, colour: Any) -> Any:
    """The line within δ (+ the links' half-width) of the links at sample ``k``; its legend line."""
    from matplotlib.lines import Line2D

    delta = scenario.planner.sonar_range
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    xs, ys = np.meshgrid(np.linspace(x0, x1, 300), np.linspace(y0, y1, 300))
    reach = _link_distance(scenario.arm.lengths, result.q[k], np.stack([xs, ys], axis=-1))
    level = delta + scenario.arm.half_width
    ax.contour(xs, ys, reach, levels=[level], colors=[colour], linestyles="--", linewidths=1.0)
    return Line2D(
        [], [], color=colour, ls="--", lw=1.0,
        label=f"sonar range δ = {delta:g} m\n(links at {result.time[k]:.1f} s)",
    )  # fmt: skip


def _label_poses(ax: Axes, result: SimResult, tips: FloatArray, picks: Any, colours: Any) -> None:
    """Time labels (one decimal) at a few well-spaced tips, none repeated, none piled up."""
    count = min(5, len(picks))
    chosen = np.unique(np.linspace(0, len(picks) - 1, count).round().astype(int))
    chosen = np.concatenate([chosen[[-1, 0]], chosen[1:-1]]) if len(chosen) > 1 else chosen
    placed: list[FloatArray] = []
    texts: set[str] = set()
    for rank in chosen:  # the last and the first pose first: where the run ends and starts
        k = picks[rank]
        text = f"{result.time[k]:.1f} s"
        tip = tips[rank]
        if text in texts or any(np.hypot(*(tip - p)) < 0.45 for p in placed):
            continue
        texts.add(text)
        placed.append(tip)
        outward = tip / max(float(np.hypot(*tip)), 1e-9)
        ax.annotate(
            text, (float(tip[0]), float(tip[1])), xytext=tuple(9 * outward),
            textcoords="offset points",
            ha="left" if outward[0] >= 0 else "right", va="bottom" if outward[1] >= 0 else "top",
            fontsize=8, color=colours[rank], fontweight="bold", annotation_clip=True,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.75},
            zorder=6,
        )  # fmt: skip


def _draw_obstacles(
    ax: Axes, result: SimResult, obstacles: Sequence[Obstacle], picks: Any, cmap: Any, norm: Any
) -> list[Any]:
    """Moving obstacles at the snapshots (coloured by time), static ones once; legend entries."""
    from matplotlib.patches import Patch

    handles = []
    for j, obstacle in enumerate(obstacles):
        name = obstacle.name or f"obstacle {j + 1}"
        moving = obstacle.velocity != (0.0, 0.0)
        shown = [k for k in picks if _appeared(result, j)[k]]
        if moving:
            for k in shown:
                colour = cmap(norm(result.time[k]))
                ax.add_patch(
                    obstacle_patch(
                        obstacle, result.obstacles[k, j], facecolor=colour, alpha=0.55,
                        edgecolor=colour, lw=1.0, zorder=2,
                    )
                )  # fmt: skip
            path = np.where(_appeared(result, j)[:, None], result.obstacles[:, j], np.nan)
            ax.plot(path[:, 0], path[:, 1], ":", color="0.45", lw=1.0, zorder=1)
            handles.append(Patch(fc=cmap(0.5), alpha=0.55, label=f"{name} (coloured by t)"))
        elif shown:
            ax.add_patch(
                obstacle_patch(
                    obstacle, result.obstacles[shown[0], j], facecolor="0.35", alpha=0.8,
                    edgecolor="0.2", hatch="///", zorder=2,
                )
            )  # fmt: skip
            handles.append(Patch(fc="0.35", ec="0.2", hatch="///", alpha=0.8, label=name))
    return handles


def _mark_appearances(
    ax: Axes, result: SimResult, obstacles: Sequence[Obstacle], cmap: Any, norm: Any
) -> list[Any]:
    """A star where each unknown obstacle appears, labelled with the time; its legend entry."""
    from matplotlib.lines import Line2D

    t = result.time
    marked = False
    for j, obstacle in enumerate(obstacles):
        if not t[0] < obstacle.appear_at <= t[-1]:
            continue
        k = int(np.searchsorted(t, obstacle.appear_at))
        where = result.obstacles[min(k, len(t) - 1), j]
        colour = cmap(norm(obstacle.appear_at))
        ax.plot(*where, marker="*", ms=15, color=colour, mec="k", mew=0.8, zorder=5)
        ax.annotate(
            f"appears at {obstacle.appear_at:.1f} s", where, xytext=(10, -4),
            textcoords="offset points", fontsize=8, va="top", zorder=6,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.75},
        )  # fmt: skip
        marked = True
    if not marked:
        return []
    return [Line2D([], [], ls="none", marker="*", ms=11, color="0.6", mec="k",
                   label="unknown obstacle appears")]  # fmt: skip


def _mark_collision(ax: Axes, result: SimResult) -> list[Any]:
    """A red cross on the obstacle the arm ran into (the least clearance at the last sample)."""
    from matplotlib.lines import Line2D

    oc = result.obstacle_clearance
    if result.status != "collision" or oc.size == 0:
        return []
    j = int(np.nanargmin(np.where(np.isfinite(oc[-1]), oc[-1], np.inf)))
    where = result.obstacles[-1, j]
    style: dict[str, Any] = {"marker": "X", "ms": 13, "color": OBSTACLE_COLOUR, "mec": "white"}
    ax.plot(*where, ls="none", zorder=6, **style)
    return [Line2D([], [], ls="none", label=f"collision, {result.time[-1]:.2f} s", **style)]


def plot_workspace(
    result: SimResult,
    scenario: Scenario,
    *,
    ax: Axes | None = None,
    snapshots: int = 12,
) -> Axes:
    """Draw the arm at regular instants among the obstacles (the paper's Fig. 3).

    The arm poses, the moving obstacles at the same instants and the tip's path share one colour
    map of time (the colour bar); a few well-spaced poses carry their time. Static obstacles are
    grey and hatched; an obstacle that appears during the run is drawn from then on, a star where
    it appeared. The dashed outline is the sonar's range δ around the links at one instant (when
    the first unknown obstacle appears, else the start). The title gives ``time_to_goal_s`` or
    says that the goal was not reached and how the run ended.

    Parameters
    ----------
    result : SimResult
    scenario : Scenario
        The run's scenario (arm lengths, obstacle shapes, start and goal, sonar range).
    ax : Axes, optional
        Where to draw; a new figure when omitted.
    snapshots : int
        Number of arm poses drawn, evenly spaced in time.

    Returns
    -------
    Axes
    """
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    lengths = scenario.arm.lengths
    reach = sum(lengths)
    if ax is None:
        lo, hi = frame_limits(reach, result.obstacles, margin=_MARGIN)
        aspect = (hi[0] - lo[0]) / (hi[1] - lo[1])
        ax = new_figure(float(np.clip(2.2 + 4.6 * aspect, 6.4, 10.0)), 6.6).add_subplot()
    obstacles = scenario.build_obstacles()
    t = result.time
    cmap, norm = _time_colours(result)
    picks = np.unique(np.linspace(0, len(t) - 1, max(2, snapshots)).round().astype(int))
    colours = [cmap(norm(t[k])) for k in picks]
    poses = arm_points(lengths, result.q[picks])
    for pts, colour in zip(poses, colours, strict=True):
        ax.plot(pts[:, 0], pts[:, 1], "-o", color=colour, lw=2.2, ms=3.5, zorder=3)
    tips = arm_points(lengths, result.q)[:, 2]
    segments = np.stack([tips[:-1], tips[1:]], axis=1)
    trail = LineCollection(list(segments), cmap=cmap, norm=norm, lw=0.9, alpha=0.8, zorder=2)
    trail.set_array(0.5 * (t[:-1] + t[1:]))
    ax.add_collection(trail)
    handles: list[Any] = [Line2D([], [], color=cmap(0.5), lw=0.9, label="tip path")]
    handles += _draw_obstacles(ax, result, obstacles, picks, cmap, norm)
    start = arm_points(lengths, np.radians(scenario.start.q_deg))
    goal = arm_points(lengths, np.radians(scenario.goal.q_deg))
    handles += ax.plot(start[:, 0], start[:, 1], "--", color="0.4", lw=1.5, label="start")
    handles += ax.plot(goal[:, 0], goal[:, 1], "--", color="tab:green", lw=2, label="goal $q_d$")
    handles.append(ax.add_patch(reach_outline(reach)))
    ax.plot([0], [0], "ks", ms=7, zorder=4)
    set_frame(ax, reach, result.obstacles, margin=_MARGIN)
    appear = [o.appear_at for o in obstacles if t[0] < o.appear_at <= t[-1]]
    k_range = int(np.searchsorted(t, min(appear))) if appear else 0
    handles.append(_draw_sonar_range(ax, result, scenario, min(k_range, len(t) - 1), "0.35"))
    handles += _mark_appearances(ax, result, obstacles, cmap, norm)
    handles += _mark_collision(ax, result)
    _label_poses(ax, result, poses[:, 2], picks, colours)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{result.scenario_name}: {run_outcome(result)}")
    ax.grid(alpha=0.3)
    fig = ax.get_figure(root=True)
    assert fig is not None  # an Axes always belongs to a figure
    bar = ax.inset_axes((1.03, 0.1, 0.035, 0.8))  # beside the axes as drawn (equal aspect)
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=bar, label="t [s]")
    ax.legend(
        handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=3, fontsize=8,
        frameon=False,
    )  # fmt: skip
    return ax


def _mark_events(axes: Any, events: list[_Event]) -> list[Any]:
    """Vertical lines at the events on every panel; one legend line per kind."""
    from matplotlib.lines import Line2D

    handles: dict[str, Any] = {}
    for event in events:
        style = _EVENT_STYLE[event.kind]
        for ax in axes:
            ax.axvline(event.time, **style, zorder=1)
        handles.setdefault(event.kind, Line2D([], [], **style, label=event.label))
    return list(handles.values())


def _plot_distances(ax: Axes, result: SimResult, delta: float | None) -> None:
    """The signed distances, a gap where nothing is sensed (``d = +δ``, marked at +δ), d = 0."""
    t = result.time
    top = delta if delta is not None else np.nan
    for i in range(2):
        d = result.d[:, i]
        unsensed = np.isclose(d, top)
        ax.plot(t, np.where(unsensed, np.nan, d), color=JOINT_COLOURS[i], label=f"joint {i + 1}")
        ax.plot(
            t, np.where(unsensed, top, np.nan), color=JOINT_COLOURS[i], lw=4, alpha=0.3,
            solid_capstyle="butt",
        )  # fmt: skip
    if delta is not None and np.isclose(result.d, delta).any():
        label = f"nothing sensed (d = +δ = {delta:g} m)"
        ax.plot([], [], color="0.5", lw=4, alpha=0.3, label=label)
    clearance = np.where(np.isfinite(result.clearance), result.clearance, np.nan)
    ax.plot(t, clearance, color="k", lw=1, ls=":", label="min clearance")
    ax.axhline(0, color=OBSTACLE_COLOUR, lw=0.8, label="d = 0 (contact)")


def plot_time_series(
    result: SimResult, scenario: Scenario | None = None, *, fig: Figure | None = None
) -> Figure:
    """Joint angles, velocities, position errors and obstacle distances (the paper's Fig. 4).

    Angles in degrees and velocities in deg/s. In the distance panel a joint that senses nothing
    (the sonar reads ``d = +δ``) shows a gap in its line and a pale band at ``+δ``. Vertical lines
    mark the goal time (``time_to_goal_s``) and the run's events: an unknown obstacle appearing
    (needs ``scenario``), a collision, another early end.

    Parameters
    ----------
    result : SimResult
    scenario : Scenario, optional
        The run's scenario: the sonar range δ and when obstacles appear. Without it, ``d`` is
        drawn as recorded and no appearances are marked.
    fig : Figure, optional
        Where to draw; a new figure when omitted.

    Returns
    -------
    Figure
        Four stacked panels sharing the time axis.
    """
    from matplotlib.lines import Line2D

    fig = fig if fig is not None else new_figure(8.6, 8.0)
    axes = fig.subplots(4, 1, sharex=True)
    t = result.time
    obstacles = scenario.build_obstacles() if scenario is not None else []
    for i in range(2):
        style = {"color": JOINT_COLOURS[i], "label": f"joint {i + 1}"}
        axes[0].plot(t, np.degrees(result.q[:, i]), **style)
        goal = np.degrees(result.q[-1, i] - result.e[-1, i])
        axes[0].axhline(goal, color=JOINT_COLOURS[i], ls="--", lw=0.8)
        axes[1].plot(t, np.degrees(result.qd[:, i]), **style)
        axes[2].plot(t, np.degrees(result.e[:, i]), **style)
    axes[0].plot([], [], color="0.4", ls="--", lw=0.8, label="goal $q_d$")
    _plot_distances(axes[3], result, scenario.planner.sonar_range if scenario else None)
    events = _mark_events(axes, _events(result, obstacles))
    labels = [r"$q$ [deg]", r"$\dot q$ [deg/s]", r"$e = q - q_d$ [deg]", r"$d$ [m]"]
    for ax, label in zip(axes, labels, strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    legend = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "fontsize": 8}
    handles, _ = axes[0].get_legend_handles_labels()
    axes[0].legend(handles=[*handles, *events], **legend)
    axes[3].legend(**legend)
    if not events:
        axes[1].legend(handles=[Line2D([], [], ls="none", label="no events")], **legend)
    axes[-1].set_xlabel("$t$ [s]")
    axes[-1].set_xlim(*_time_limits(t))
    if scenario is not None:
        delta = scenario.planner.sonar_range
        axes[3].set_ylim(-1.15 * delta, 1.15 * delta)
    name = result.scenario_name
    fig.suptitle(f"{name}: joint motion and obstacle distances — {run_outcome(result)}")
    return fig


def _time_limits(t: FloatArray) -> tuple[float, float]:
    """The run's span [s], 1 % wider on the right: a mark at the last sample stays visible."""
    span = float(t[-1] - t[0]) if len(t) > 1 else 1.0
    return float(t[0]), float(t[-1]) + 0.01 * span


def _log_floor(values: FloatArray) -> float | None:
    """A power of ten at or below the least positive value (None if none is positive)."""
    positive = values[np.isfinite(values) & (values > 0)]
    if not positive.size:
        return None
    return float(10.0 ** np.floor(np.log10(positive.min())))


def plot_energy(
    result: SimResult, scenario: Scenario | None = None, *, fig: Figure | None = None
) -> Figure:
    """The Lyapunov function V(t) (log axis), armature currents and voltages.

    ``V(0) = 0`` when the run starts at rest on its desired current; the log axis starts at the
    power of ten below the least positive value, not at a floor of our own. Events are marked
    as in :func:`plot_time_series`.

    Returns
    -------
    Figure
        Three stacked panels sharing the time axis.
    """
    fig = fig if fig is not None else new_figure(8.6, 6.5)
    axes = fig.subplots(3, 1, sharex=True)
    t = result.time
    v = np.where(result.lyapunov > 0, result.lyapunov, np.nan)
    axes[0].semilogy(t, v, color="tab:purple", label="$V$")
    floor = _log_floor(result.lyapunov)
    if floor is not None:
        axes[0].set_ylim(bottom=floor)
    axes[0].set_ylabel("$V$ [J]")
    for i in range(2):
        colour = JOINT_COLOURS[i]
        axes[1].plot(t, result.current[:, i], color=colour, label=f"$I_{i + 1}$")
        axes[1].plot(t, result.i_d[:, i], color=colour, ls="--", lw=0.9, label=f"$I_{{d,{i + 1}}}$")
        axes[2].plot(t, result.voltage[:, i], color=colour, label=f"$u_{{e,{i + 1}}}$")
    obstacles = scenario.build_obstacles() if scenario is not None else []
    events = _mark_events(axes, _events(result, obstacles))
    axes[1].set_ylabel("current [A]")
    axes[2].set_ylabel("voltage $u_e$ [V]")
    legend = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "fontsize": 8}
    axes[0].legend(handles=[*axes[0].get_legend_handles_labels()[0], *events], **legend)
    axes[1].legend(**legend)
    axes[2].legend(**legend)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("$t$ [s]")
    axes[-1].set_xlim(*_time_limits(t))
    fig.suptitle(
        r"$V = \frac{1}{2}\,a^{\top} M a + \frac{1}{2}\,\eta^{\top} L \eta$, currents and voltages"
    )
    return fig


def write_all(
    result: SimResult,
    scenario: Scenario,
    folder: str | Path,
    *,
    animate: bool = True,
    max_frames: int = 240,
    dpi: float = 110,
) -> list[Path]:
    """Write workspace.png, time_series.png, energy.png (and run.gif) into ``folder``."""
    from fuzzyrled.io.atomic import replacing
    from plant.animation import write_animation

    out = Path(folder)
    written = []
    fig = plot_workspace(result, scenario).get_figure(root=True)
    assert fig is not None  # an Axes always belongs to a figure
    for name, figure in (
        ("workspace.png", fig),
        ("time_series.png", plot_time_series(result, scenario)),
        ("energy.png", plot_energy(result, scenario)),
    ):
        with replacing(out / name, binary=True) as handle:
            figure.savefig(handle, dpi=dpi, format="png")
        written.append(out / name)
    if animate:
        written.append(write_animation(result, scenario, out / "run.gif", max_frames=max_frames))
    return written
