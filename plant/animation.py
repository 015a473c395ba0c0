"""An animated GIF of a simulation run: the arm and the obstacles moving (:func:`write_animation`).

The static parts are rendered once; every frame restores them and redraws the moving artists
(blitting on the Agg canvas); all frames share one palette, and unchanged pixels are transparent.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fuzzyrled.types import BoolArray, FloatArray, IntArray
from plant.drawing import (
    OBSTACLE_COLOUR,
    arm_points,
    new_figure,
    obstacle_patch,
    reach_outline,
    run_outcome,
    set_frame,
)
from plant.obstacles import Obstacle

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from PIL import Image

    from plant.results import SimResult
    from plant.scenario import Scenario

__all__ = ["write_animation"]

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
    patch = obstacle_patch(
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
    goal = arm_points(lengths, np.radians(scenario.goal.q_deg))
    ax.plot(goal[:, 0], goal[:, 1], "--", color="tab:green", lw=1.5, label="goal")
    ax.add_patch(reach_outline(reach))
    set_frame(ax, reach, result.obstacles)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)


def _build_scene(result: SimResult, scenario: Scenario, *, dpi: float) -> _Scene:
    """Lay the figure out and render its static parts once (the moving artists are animated)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = new_figure(4.8, 4.6)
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
    ax.set_title(f"{result.scenario_name}: {run_outcome(result)}", fontsize=10)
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
        arms=arm_points(scenario.arm.lengths, result.q),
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
