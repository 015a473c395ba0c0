"""Figures of a simulation run: workspace snapshots, time series, energy, and an animation.

Compute and draw apart: every function takes a finished :class:`~plant.results.SimResult` and the
:class:`~plant.scenario.Scenario` it came from (for the arm's lengths and the obstacles' shapes),
draws on an ``ax``/``fig`` it is given or creates a :class:`matplotlib.figure.Figure` of its own
(no pyplot state, so everything renders headless), and returns what it drew.

- :func:`plot_workspace` — like the paper's Fig. 3: the arm at regular instants, obstacles where
  they were at those instants and their trails, the start and goal poses.
- :func:`plot_time_series` — like Fig. 4: joint angles, velocities, position errors and the
  signed obstacle distances.
- :func:`plot_energy` — V(t), currents and voltages.
- :func:`write_animation` — an animated GIF of the run.
- :func:`write_all` — all of them into a folder.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.types import BoolArray, FloatArray, IntArray
from plant.obstacles import Box, Disc, Obstacle, Segment

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from PIL import Image

    from plant.results import SimResult
    from plant.scenario import Scenario

JOINT_COLOURS = ("tab:blue", "tab:orange")
OBSTACLE_COLOUR = "tab:red"


def _figure(width: float, height: float) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _arm_points(lengths: Sequence[float], q: FloatArray) -> FloatArray:
    """Base, elbow and tip: shape (..., 3, 2) for q of shape (..., 2)."""
    q = np.asarray(q, dtype=float)
    elbow = lengths[0] * np.stack([np.cos(q[..., 0]), np.sin(q[..., 0])], axis=-1)
    tip = elbow + lengths[1] * np.stack(
        [np.cos(q[..., 0] + q[..., 1]), np.sin(q[..., 0] + q[..., 1])], axis=-1
    )
    return np.stack([np.zeros_like(elbow), elbow, tip], axis=-2)


def _obstacle_patch(obstacle: Obstacle, reference: FloatArray, **style: Any) -> Any:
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


def _visible(result: SimResult, k: int, j: int) -> bool:
    """Whether obstacle j exists (has appeared) at sample k."""
    oc = result.obstacle_clearance
    if oc.size == 0:
        return True
    return bool(np.isfinite(oc[k, j]))


def plot_workspace(
    result: SimResult,
    scenario: Scenario,
    *,
    ax: Axes | None = None,
    snapshots: int = 12,
) -> Axes:
    """Draw the arm at regular instants among the obstacles (the paper's Fig. 3).

    Parameters
    ----------
    result : SimResult
    scenario : Scenario
        The run's scenario (arm lengths, obstacle shapes, start and goal).
    ax : Axes, optional
        Where to draw; a new figure when omitted.
    snapshots : int
        Number of arm poses drawn, evenly spaced in time, light (early) to dark (late).

    Returns
    -------
    Axes
    """
    from matplotlib import colormaps

    if ax is None:
        ax = _figure(6.4, 6.0).add_subplot()
    lengths = scenario.arm.lengths
    obstacles = scenario.build_obstacles()
    n = len(result.time)
    picks = np.unique(np.linspace(0, n - 1, max(2, snapshots)).round().astype(int))
    cmap = colormaps["Blues"]
    labelled: list[FloatArray] = []
    for rank, k in enumerate(picks):
        shade = 0.3 + 0.7 * rank / max(1, len(picks) - 1)
        pts = _arm_points(lengths, result.q[k])
        ax.plot(pts[:, 0], pts[:, 1], "-o", color=cmap(shade), lw=2.2, ms=3.5, zorder=3)
        if all(np.hypot(*(pts[2] - tip)) > 0.25 for tip in labelled):  # no piles of labels
            labelled.append(pts[2])
            ax.annotate(
                f"{result.time[k]:.0f} s",
                pts[2],
                fontsize=7,
                color=cmap(shade),
                xytext=(3, 3),
                textcoords="offset points",
            )
        for j, obstacle in enumerate(obstacles):
            if _visible(result, k, j):
                ax.add_patch(
                    _obstacle_patch(
                        obstacle,
                        result.obstacles[k, j],
                        facecolor=OBSTACLE_COLOUR,
                        alpha=0.08 + 0.25 * shade,
                        edgecolor="none",
                        zorder=2,
                    )
                )
    for j, obstacle in enumerate(obstacles):
        trail = result.obstacles[:, j]
        ax.plot(
            trail[:, 0],
            trail[:, 1],
            ":",
            color=OBSTACLE_COLOUR,
            lw=1.2,
            label="obstacle trail" if j == 0 else None,
        )
        name = obstacle.name or f"obstacle {j + 1}"
        ax.annotate(
            name,
            trail[-1],
            fontsize=8,
            color=OBSTACLE_COLOUR,
            xytext=(4, -10),
            textcoords="offset points",
        )
    start = _arm_points(lengths, np.radians(scenario.start.q_deg))
    goal = _arm_points(lengths, np.radians(scenario.goal.q_deg))
    ax.plot(start[:, 0], start[:, 1], "--", color="0.4", lw=1.5, label="start")
    ax.plot(goal[:, 0], goal[:, 1], "--", color="tab:green", lw=2, label="goal")
    reach = sum(lengths)
    ax.add_patch(_circle_outline(reach))
    ax.plot([0], [0], "ks", ms=7, zorder=4)
    _frame(ax, reach, result.obstacles)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{result.scenario_name}: {result.status} at {result.time[-1]:.1f} s")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    return ax


def _frame(ax: Axes, reach: float, obstacles: FloatArray) -> None:
    """Equal-aspect limits holding the reach circle and the obstacles' paths (within 2 reaches)."""
    lo = np.array([-reach, -reach])
    hi = np.array([reach, reach])
    if obstacles.size:
        pts = obstacles.reshape(-1, 2)
        pts = pts[np.all(np.abs(pts) < 2 * reach, axis=1)]
        if len(pts):
            lo = np.minimum(lo, pts.min(axis=0))
            hi = np.maximum(hi, pts.max(axis=0))
    margin = 0.3
    ax.set_aspect("equal")
    ax.set_xlim(lo[0] - margin, hi[0] + margin)
    ax.set_ylim(lo[1] - margin, hi[1] + margin)


def _circle_outline(radius: float) -> Any:
    from matplotlib.patches import Circle

    return Circle((0, 0), radius, fill=False, ls="-", lw=0.6, color="0.75", label="reach")


def plot_time_series(result: SimResult, *, fig: Figure | None = None) -> Figure:
    """Joint angles, velocities, position errors and obstacle distances (the paper's Fig. 4).

    Returns
    -------
    Figure
        Four stacked panels sharing the time axis.
    """
    fig = fig if fig is not None else _figure(7.0, 8.0)
    axes = fig.subplots(4, 1, sharex=True)
    t = result.time
    for i in range(2):
        style = {"color": JOINT_COLOURS[i], "label": f"joint {i + 1}"}
        axes[0].plot(t, np.degrees(result.q[:, i]), **style)
        axes[0].axhline(
            np.degrees(result.q[-1, i] - result.e[-1, i]), color=JOINT_COLOURS[i], ls="--", lw=0.8
        )
        axes[1].plot(t, result.qd[:, i], **style)
        axes[2].plot(t, np.degrees(result.e[:, i]), **style)
        axes[3].plot(t, result.d[:, i], **style)
    clearance = np.where(np.isfinite(result.clearance), result.clearance, np.nan)
    axes[3].plot(t, clearance, color="k", lw=1, ls=":", label="min clearance")
    axes[3].axhline(0, color=OBSTACLE_COLOUR, lw=0.8)
    labels = ["q [deg]\n(dashed: goal)", "q̇ [rad/s]", "e = q − q_d [deg]", "d [m]"]
    for ax, label in zip(axes, labels, strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[3].legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{result.scenario_name}: joint motion and obstacle distances")
    return fig


def plot_energy(result: SimResult, *, fig: Figure | None = None) -> Figure:
    """The Lyapunov function V(t), armature currents and voltages.

    Returns
    -------
    Figure
        Three stacked panels sharing the time axis.
    """
    fig = fig if fig is not None else _figure(7.0, 6.5)
    axes = fig.subplots(3, 1, sharex=True)
    t = result.time
    axes[0].semilogy(t, np.maximum(result.lyapunov, 1e-12), color="tab:purple")
    axes[0].set_ylabel("V [J]")
    for i in range(2):
        axes[1].plot(t, result.current[:, i], color=JOINT_COLOURS[i], label=f"I{i + 1}")
        axes[1].plot(
            t, result.i_d[:, i], color=JOINT_COLOURS[i], ls="--", lw=0.9, label=f"I_d{i + 1}"
        )
        axes[2].plot(t, result.voltage[:, i], color=JOINT_COLOURS[i], label=f"u{i + 1}")
    axes[1].set_ylabel("current [A]")
    axes[2].set_ylabel("voltage u_e [V]")
    axes[1].legend(fontsize=8, ncol=4, loc="upper right")
    axes[2].legend(fontsize=8, ncol=2, loc="upper right")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("V = ½ aᵀMa + ½ ηᵀLη, currents and voltages")
    return fig


#: Colours of the animation's palette; one shared palette keeps the GIF flicker-free.
_GIF_COLOURS = 255
#: The palette's last index: transparent, "as in the previous frame" (most pixels of most frames).
_UNCHANGED = 255
#: Frames sampled to build that palette (evenly in time, the first and last included).
_PALETTE_SAMPLES = 6
#: How long the GIF rests on the final pose before it loops [ms].
_FINAL_HOLD_MS = 1200


def _frame_ms(fps: float) -> int:
    """The GIF's frame delay [ms] for ``fps``: whole centiseconds (what GIF stores), at least 20."""
    return 10 * max(2, round(100 / fps))


def _animation_samples(time: FloatArray, *, frame_ms: int, max_frames: int) -> IntArray:
    """Sample indices of the frames: one every ``frame_ms`` of simulated time, capped.

    Frames are spread evenly over the run, its first and last samples included (the recorded sample
    nearest each frame's instant); a run longer than ``max_frames`` frames plays faster than real
    time.
    """
    span = float(time[-1] - time[0])
    count = max(2, min(max_frames, math.floor(span * 1000 / frame_ms) + 1))
    instants = np.linspace(time[0], time[-1], count)
    after = np.clip(np.searchsorted(time, instants), 0, len(time) - 1)
    before = np.maximum(after - 1, 0)
    nearer = np.where(time[after] - instants < instants - time[before], after, before)
    return np.unique(nearer)


@dataclass(frozen=True)
class _Scene:
    """The animation's figure: the static parts rendered once, the moving artists updated per frame.

    ``arms``, shape (T, 3, 2), holds base, elbow and tip of every sample [m]; ``obstacle_paths``,
    shape (T, n_obs, 2), the obstacles' reference points [m], NaN before an obstacle appears (so its
    trail starts there); ``visible``, shape (T, n_obs), whether it has appeared.
    """

    canvas: Any
    background: Any
    arm: Any
    clock: Any
    tip_trail: Any
    obstacle_trails: list[Any]
    patches: list[Any]
    shifts: list[Any]
    arms: FloatArray
    obstacle_paths: FloatArray
    visible: BoolArray


def _moving_patch(ax: Axes, obstacle: Obstacle) -> tuple[Any, Any]:
    """An obstacle patch drawn at its reference point by a translation, updated per frame."""
    from matplotlib.transforms import Affine2D

    shift = Affine2D()
    patch = _obstacle_patch(
        obstacle, np.zeros(2), facecolor=OBSTACLE_COLOUR, alpha=0.6, edgecolor="none", zorder=3
    )
    patch.set_transform(shift + ax.transData)
    patch.set_animated(True)
    ax.add_patch(patch)
    return patch, shift


def _draw_static(ax: Axes, result: SimResult, scenario: Scenario) -> None:
    """Goal pose, reach circle, limits, labels and grid: the parts that never move."""
    lengths = scenario.arm.lengths
    reach = sum(lengths)
    goal = _arm_points(lengths, np.radians(scenario.goal.q_deg))
    ax.plot(goal[:, 0], goal[:, 1], "--", color="tab:green", lw=1.5, label="goal")
    ax.add_patch(_circle_outline(reach))
    _frame(ax, reach, result.obstacles)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)


def _build_scene(result: SimResult, scenario: Scenario, *, dpi: float) -> _Scene:
    """Lay the figure out and render its static parts once (the moving artists are animated)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = _figure(4.8, 4.6)
    fig.set_dpi(dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    _draw_static(ax, result, scenario)
    obstacles = scenario.build_obstacles()
    oc = result.obstacle_clearance
    visible = np.isfinite(oc) if oc.size else np.ones(result.obstacles.shape[:2], dtype=bool)
    paths = np.where(visible[..., None], result.obstacles, np.nan)
    moving = [_moving_patch(ax, o) for o in obstacles]
    (tip_trail,) = ax.plot([], [], "-", color="tab:blue", lw=1, alpha=0.45, label="tip path")
    label = "obstacle path" if np.any(np.diff(result.obstacles, axis=0)) else None  # any moving?
    trails = [
        ax.plot([], [], ":", color=OBSTACLE_COLOUR, lw=1.2, label=None if j else label)[0]
        for j in range(len(obstacles))
    ]
    (arm,) = ax.plot([], [], "-o", color="tab:blue", lw=3, ms=5, zorder=4)
    ax.legend(loc="lower left", fontsize=7)
    ax.set_title(f"{result.scenario_name}: {result.status} at {result.time[-1]:.1f} s")
    clock = ax.text(0.03, 0.97, "", transform=ax.transAxes, va="top", fontsize=10, zorder=6)
    for artist in (arm, clock, tip_trail, *trails):
        artist.set_animated(True)
    canvas.draw()  # lays the figure out and renders everything that is not animated
    return _Scene(
        canvas=canvas,
        background=canvas.copy_from_bbox(fig.bbox),
        arm=arm,
        clock=clock,
        tip_trail=tip_trail,
        obstacle_trails=trails,
        patches=[patch for patch, _ in moving],
        shifts=[shift for _, shift in moving],
        arms=_arm_points(scenario.arm.lengths, result.q),
        obstacle_paths=paths,
        visible=visible,
    )


def _render(scene: _Scene, result: SimResult, k: int) -> Image.Image:
    """Frame ``k``: restore the static background, draw the moving artists, return an RGB image."""
    from PIL import Image

    pose = scene.arms[k]
    scene.arm.set_data(pose[:, 0], pose[:, 1])
    tips = scene.arms[: k + 1, 2]
    scene.tip_trail.set_data(tips[:, 0], tips[:, 1])
    for j, (patch, shift, trail) in enumerate(
        zip(scene.patches, scene.shifts, scene.obstacle_trails, strict=True)
    ):
        shift.clear().translate(*result.obstacles[k, j])
        patch.set_visible(bool(scene.visible[k, j]))
        trail.set_data(scene.obstacle_paths[: k + 1, j, 0], scene.obstacle_paths[: k + 1, j, 1])
    scene.clock.set_text(f"t = {result.time[k]:.1f} s")
    canvas = scene.canvas
    canvas.restore_region(scene.background)
    for artist in (scene.tip_trail, *scene.obstacle_trails, *scene.patches, scene.arm, scene.clock):
        canvas.figure.draw_artist(artist)
    size = canvas.get_width_height()
    return Image.frombuffer("RGBA", size, canvas.buffer_rgba(), "raw", "RGBA", 0, 1).convert("RGB")


def _gif_palette(samples: Sequence[Image.Image]) -> Image.Image:
    """One adaptive palette (a ``P`` image) for all frames, from a few sample frames stacked."""
    from PIL import Image

    width, height = samples[0].size
    sheet = Image.new("RGB", (width, height * len(samples)))
    for i, frame in enumerate(samples):
        sheet.paste(frame, (0, i * height))
    return sheet.quantize(colors=_GIF_COLOURS, method=Image.Quantize.FASTOCTREE)


def _gif_frames(rgb_frames: Iterable[Image.Image], palette: Image.Image) -> list[Image.Image]:
    """Frames in the shared palette; pixels as in the previous frame become :data:`_UNCHANGED`.

    GIF shows a transparent pixel as the frame before left it (disposal 1), so the animation looks
    the same while each frame compresses to little more than what moved.
    """
    from PIL import Image

    colours = palette.getpalette() or []
    colours += [0] * (3 * _UNCHANGED - len(colours)) + [255, 0, 255]  # index 255: unchanged
    frames: list[Image.Image] = []
    previous = None
    for rgb in rgb_frames:
        frame = rgb.quantize(palette=palette, dither=Image.Dither.NONE)
        indices = np.asarray(frame)
        if previous is not None:
            frame.paste(_UNCHANGED, mask=Image.fromarray(indices == previous))
        frame.putpalette(colours)
        frames.append(frame)
        previous = indices
    return frames


def write_animation(
    result: SimResult,
    scenario: Scenario,
    path: str | Path,
    *,
    fps: float = 15.0,
    max_frames: int = 240,
    dpi: float = 100.0,
) -> Path:
    """Write an animated GIF of the arm and the obstacles moving.

    Each frame shows the arm, the obstacles where they are (once they have appeared), the paths the
    tip and the obstacles have travelled so far, the goal pose, the arm's reach and the time; the
    title names the scenario and how the run ended. The last frame is held for a moment before the
    GIF loops.

    The static parts are rendered once; every frame only restores them and redraws the moving
    artists (blitting on the Agg canvas); all frames share one adaptive palette, and pixels that did
    not change since the frame before are stored as transparent.

    Parameters
    ----------
    result, scenario
        The run and its scenario.
    path : str or Path
        Output ``.gif`` file.
    fps : float
        Frames per second of the GIF, and of simulated time sampled: the GIF plays in real time
        unless the run needs more than ``max_frames`` frames, in which case it plays faster. The
        frame delay is rounded to whole centiseconds (what GIF stores).
    max_frames : int
        At most this many frames, sampled evenly in time (the first and last sample included).
    dpi : float
        Resolution; the figure is 4.8 x 4.6 in (480 x 460 pixels at the default 100 dpi).

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from PIL import Image
    >>> from plant.scenario import load_scenario
    >>> from plant.simulate import simulate
    >>> scenario = load_scenario("paper_case1")
    >>> result = simulate(scenario, duration=0.5)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     out = write_animation(result, scenario, pathlib.Path(folder) / "run.gif")
    ...     with Image.open(out) as gif:
    ...         print(gif.n_frames, gif.size)
    8 (480, 460)
    """
    scene = _build_scene(result, scenario, dpi=dpi)
    delay = _frame_ms(fps)
    samples = _animation_samples(result.time, frame_ms=delay, max_frames=max_frames)
    spread = np.linspace(0, len(samples) - 1, _PALETTE_SAMPLES).round().astype(int)
    palette = _gif_palette([_render(scene, result, int(k)) for k in samples[np.unique(spread)]])
    frames = _gif_frames((_render(scene, result, int(k)) for k in samples), palette)
    from fuzzyrled.io.atomic import replacing

    out = Path(path)
    with replacing(out, binary=True) as handle:
        _save_gif(frames, handle, delay)
    return out


def _save_gif(frames: list[Any], handle: Any, delay: int) -> None:
    """The frames as an animated GIF into ``handle``."""
    frames[0].save(
        handle,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=[delay] * (len(frames) - 1) + [delay + _FINAL_HOLD_MS],
        loop=0,
        optimize=False,
        transparency=_UNCHANGED,
        disposal=1,
    )


def write_all(
    result: SimResult,
    scenario: Scenario,
    folder: str | Path,
    *,
    animate: bool = True,
    max_frames: int = 240,
) -> list[Path]:
    """Write workspace.png, time_series.png, energy.png (and run.gif) into ``folder``."""
    from fuzzyrled.io.atomic import replacing

    out = Path(folder)
    written = []
    for name, draw in (
        ("workspace.png", lambda: plot_workspace(result, scenario).get_figure(root=True)),
        ("time_series.png", lambda: plot_time_series(result)),
        ("energy.png", lambda: plot_energy(result)),
    ):
        with replacing(out / name, binary=True) as handle:
            draw().savefig(handle, dpi=110, format="png")  # type: ignore[union-attr]
        written.append(out / name)
    if animate:
        written.append(write_animation(result, scenario, out / "run.gif", max_frames=max_frames))
    return written
