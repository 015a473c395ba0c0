"""Run figures render headless into real PNG files and show what a reader needs to see."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import math
import re
from dataclasses import replace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgba
from matplotlib.image import imread
from matplotlib.patches import Circle
from PIL import Image

from plant import figures
from plant.drawing import arm_points, run_outcome
from plant.results import SimResult, status_words
from plant.scenario import load_scenario
from plant.simulate import simulate

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run() -> tuple[SimResult, object]:
    scenario = load_scenario("paper_case1")
    return simulate(scenario, duration=1.0), scenario


def assert_real_png(path: Path, min_size: tuple[int, int]) -> None:
    assert path.read_bytes()[:8] == PNG_MAGIC
    pixels = imread(path)
    height, width = pixels.shape[:2]
    assert width >= min_size[0] and height >= min_size[1]
    assert pixels[..., :3].std() > 0.05, "image looks blank"


def test_write_all_writes_three_figures_and_a_gif(
    run: tuple[SimResult, object], tmp_path: Path
) -> None:
    result, scenario = run
    written = figures.write_all(result, scenario, tmp_path, animate=True, max_frames=20)  # type: ignore[arg-type]
    names = sorted(p.name for p in written)
    assert names == ["energy.png", "run.gif", "time_series.png", "workspace.png"]
    for name in ("workspace.png", "time_series.png", "energy.png"):
        assert_real_png(tmp_path / name, (500, 500))
    gif = Image.open(tmp_path / "run.gif")
    assert gif.format == "GIF" and gif.n_frames > 10
    first = np.asarray(gif.convert("RGB"), dtype=float)
    gif.seek(gif.n_frames - 1)
    last = np.asarray(gif.convert("RGB"), dtype=float)
    assert np.abs(first - last).sum() > 0, "the animation does not move"


def test_no_animation_writes_no_gif(run: tuple[SimResult, object], tmp_path: Path) -> None:
    result, scenario = run
    written = figures.write_all(result, scenario, tmp_path, animate=False)  # type: ignore[arg-type]
    assert not (tmp_path / "run.gif").exists() and len(written) == 3


def test_workspace_draws_one_arm_line_per_snapshot(run: tuple[SimResult, object]) -> None:
    result, scenario = run
    ax = figures.plot_workspace(result, scenario, snapshots=5)  # type: ignore[arg-type]
    arm_lines = [line for line in ax.get_lines() if line.get_marker() == "o"]
    assert len(arm_lines) == 5
    # the first snapshot is the start pose: base, elbow, tip
    x, y = arm_lines[0].get_data()
    q = result.q[0]
    lengths = scenario.arm.lengths  # type: ignore[attr-defined]
    assert x[1] == pytest.approx(lengths[0] * np.cos(q[0]))
    assert y[2] == pytest.approx(lengths[0] * np.sin(q[0]) + lengths[1] * np.sin(q.sum()))


def test_time_series_panels_hold_the_recorded_data(run: tuple[SimResult, object]) -> None:
    result, _ = run
    fig = figures.plot_time_series(result)
    axes = fig.get_axes()
    assert len(axes) == 4
    line = axes[0].get_lines()[0]
    np.testing.assert_allclose(line.get_ydata(), np.degrees(result.q[:, 0]))
    assert axes[3].get_ylabel() == "$d$ [m]"


# -- what the figures show ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def whole_run() -> tuple[SimResult, object]:
    """The paper's case to the goal (about 16.8 s simulated)."""
    scenario = load_scenario("paper_case1")
    return simulate(scenario), scenario


@pytest.fixture(scope="module")
def appearing_run() -> tuple[SimResult, object]:
    """A disc that appears at 3 s near the goal (the run ends at the goal)."""
    scenario = load_scenario("appearing")
    return simulate(scenario), scenario


def rendered(fig: object) -> object:
    FigureCanvasAgg(fig).draw()  # type: ignore[arg-type]
    return fig


def legend_texts(ax: object) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]  # type: ignore[attr-defined]


def test_workspace_title_gives_time_to_goal_not_the_end_of_the_run(
    whole_run: tuple[SimResult, object], tmp_path: Path
) -> None:
    result, scenario = whole_run
    goal = result.metrics.time_to_goal_s
    assert result.status == "goal" and goal is not None
    assert result.time[-1] - goal == pytest.approx(0.5)  # the run ends after the settle time
    ax = figures.plot_workspace(result, scenario)  # type: ignore[arg-type]
    title = ax.get_title()
    assert title == f"paper_case1: goal reached at {goal:.2f} s"
    assert float(re.findall(r"(\d+\.\d+) s", title)[0]) == round(goal, 2)
    path = tmp_path / "workspace.png"
    ax.figure.savefig(path)
    assert_real_png(path, (600, 600))


def test_workspace_colours_each_moving_disc_like_the_arm_pose_of_its_instant(
    whole_run: tuple[SimResult, object],
) -> None:
    result, scenario = whole_run
    ax = figures.plot_workspace(result, scenario, snapshots=12)  # type: ignore[arg-type]
    arms = [line for line in ax.get_lines() if line.get_marker() == "o"]
    picks = np.unique(np.linspace(0, len(result.time) - 1, 12).round().astype(int))
    assert len(arms) == len(picks) == 12
    discs = [p for p in ax.patches if isinstance(p, Circle) and p.get_radius() == 0.15]
    moving = {tuple(np.round(p.center, 9)): p for p in discs if p.get_hatch() is None}
    assert len(moving) == 12  # the moving disc once per pose; the static one apart, hatched
    colours = set()
    for line, k in zip(arms, picks, strict=True):
        disc = moving[tuple(np.round(result.obstacles[k, 0], 9))]
        assert disc.get_facecolor()[:3] == pytest.approx(to_rgba(line.get_color())[:3])
        colours.add(to_rgba(line.get_color()))
    assert len(colours) == 12, "every instant has its own colour"
    assert sum(p.get_hatch() == "///" for p in discs) == 1  # the static disc, drawn once


def test_workspace_time_labels_are_distinct_well_spaced_and_inside_the_axes(
    whole_run: tuple[SimResult, object],
) -> None:
    result, scenario = whole_run
    ax = figures.plot_workspace(result, scenario)  # type: ignore[arg-type]
    renderer = rendered(ax.figure).canvas.get_renderer()  # type: ignore[attr-defined]
    labels = [t for t in ax.texts if re.fullmatch(r"\d+\.\d s", t.get_text())]
    texts = [t.get_text() for t in labels]
    assert 3 <= len(texts) <= 5 and len(set(texts)) == len(texts)
    assert "0.0 s" in texts and f"{result.time[-1]:.1f} s" in texts
    box = ax.get_window_extent(renderer)
    for label in labels:
        extent = label.get_window_extent(renderer)
        assert box.x0 <= extent.x0 and extent.x1 <= box.x1, label.get_text()
        assert box.y0 <= extent.y0 and extent.y1 <= box.y1, label.get_text()
    tips = [np.asarray(t.xy) for t in labels]
    gaps = [np.hypot(*(a - b)) for i, a in enumerate(tips) for b in tips[i + 1 :]]
    assert min(gaps) >= 0.45  # [m]: no pile of labels where the arm dwells


def test_workspace_draws_the_sonar_range_and_marks_where_the_unknown_disc_appears(
    appearing_run: tuple[SimResult, object],
) -> None:
    result, scenario = appearing_run
    ax = figures.plot_workspace(result, scenario)  # type: ignore[arg-type]
    assert "sonar range δ = 2.8 m\n(links at 3.0 s)" in legend_texts(ax)
    assert "unknown obstacle appears" in legend_texts(ax)
    assert any(t.get_text() == "appears at 3.0 s" for t in ax.texts)
    (star,) = [line for line in ax.get_lines() if line.get_marker() == "*"]
    k = int(np.searchsorted(result.time, 3.0))
    np.testing.assert_allclose(np.ravel(star.get_data()), result.obstacles[k, 0])
    # the range line is delta + half-width from the links at 3.0 s: check its vertices against
    # points sampled densely along both links (the grid's spacing bounds the error)
    (contour,) = [c for c in ax.collections if hasattr(c, "get_paths") and hasattr(c, "levels")]
    vertices = np.concatenate([p.vertices for p in contour.get_paths()])
    joints = arm_points(scenario.arm.lengths, result.q[k])  # type: ignore[attr-defined]
    s = np.linspace(0.0, 1.0, 4001)[:, None]
    links = np.concatenate(
        [joints[0] + s * (joints[1] - joints[0]), joints[1] + s * (joints[2] - joints[1])]
    )
    distance = np.min(np.linalg.norm(vertices[:, None, :] - links[None], axis=-1), axis=1)
    spacing = np.diff(ax.get_xlim())[0] / 299
    np.testing.assert_allclose(distance, 2.8 + 0.02, atol=spacing)


def test_time_series_shows_angles_and_velocities_in_degrees(
    whole_run: tuple[SimResult, object],
) -> None:
    result, scenario = whole_run
    axes = figures.plot_time_series(result, scenario).get_axes()  # type: ignore[arg-type]
    assert axes[0].get_ylabel() == "$q$ [deg]" and axes[1].get_ylabel() == r"$\dot q$ [deg/s]"
    for i in range(2):
        np.testing.assert_allclose(axes[1].get_lines()[i].get_ydata(), np.degrees(result.qd[:, i]))


def test_time_series_leaves_a_gap_where_nothing_is_sensed_and_explains_it(
    whole_run: tuple[SimResult, object], tmp_path: Path
) -> None:
    result, scenario = whole_run
    fig = figures.plot_time_series(result, scenario)  # type: ignore[arg-type]
    distances = fig.get_axes()[3]
    texts = legend_texts(distances)
    assert "d = 0 (contact)" in texts and "nothing sensed (d = +δ = 2.8 m)" in texts
    unsensed = result.d[:, 0] == 2.8  # the sonar reads +delta when nothing is in range
    assert unsensed.any() and not unsensed.all()
    line = next(ln for ln in distances.get_lines() if ln.get_label() == "joint 1")
    y = np.asarray(line.get_ydata(), dtype=float)
    np.testing.assert_array_equal(np.isnan(y), unsensed)
    np.testing.assert_array_equal(y[~unsensed], result.d[~unsensed, 0])
    fig.savefig(tmp_path / "time_series.png")
    assert_real_png(tmp_path / "time_series.png", (800, 700))


def vertical_lines(ax: object) -> dict[float, str]:
    """x of every vertical line of ``ax`` (axvline) and its colour."""
    found = {}
    for line in ax.get_lines():  # type: ignore[attr-defined]
        x = np.asarray(line.get_xdata(), dtype=float)
        if len(x) == 2 and x[0] == x[1] and line.get_transform() != ax.transData:  # type: ignore[attr-defined]
            found[round(float(x[0]), 6)] = line.get_color()
    return found


def test_time_series_and_energy_mark_the_goal_time_and_the_appearance(
    appearing_run: tuple[SimResult, object],
) -> None:
    result, scenario = appearing_run
    goal = result.metrics.time_to_goal_s
    assert goal is not None
    for fig in (
        figures.plot_time_series(result, scenario),  # type: ignore[arg-type]
        figures.plot_energy(result, scenario),  # type: ignore[arg-type]
    ):
        axes = fig.get_axes()
        for ax in axes:
            assert set(vertical_lines(ax)) == {3.0, round(goal, 6)}
        texts = legend_texts(axes[0])
        assert f"goal reached, {goal:.2f} s" in texts
        assert "appearing disc appears, 3.0 s" in texts
    title = figures.plot_time_series(result, scenario).get_suptitle()  # type: ignore[arg-type]
    assert title == f"appearing: joint motion and obstacle distances — goal reached at {goal:.2f} s"


def test_energy_log_axis_starts_below_the_least_positive_v_not_at_a_floor(
    whole_run: tuple[SimResult, object], tmp_path: Path
) -> None:
    result, scenario = whole_run
    assert result.lyapunov[0] == 0.0  # V(0) = 0: at rest on the desired current
    fig = figures.plot_energy(result, scenario)  # type: ignore[arg-type]
    v_axis = fig.get_axes()[0]
    least = result.lyapunov[result.lyapunov > 0].min()
    bottom = v_axis.get_ylim()[0]
    assert bottom == 10.0 ** math.floor(math.log10(least)) and bottom > 1e-12
    assert bottom <= least < 10 * bottom
    assert v_axis.get_ylabel() == "$V$ [J]"
    assert {t.get_text() for t in fig.get_axes()[1].get_legend().get_texts()} == {  # type: ignore[union-attr]
        "$I_1$",
        "$I_2$",
        "$I_{d,1}$",
        "$I_{d,2}$",
    }
    fig.savefig(tmp_path / "energy.png")
    assert_real_png(tmp_path / "energy.png", (800, 600))


def test_titles_say_how_a_run_that_missed_the_goal_ended(
    whole_run: tuple[SimResult, object],
) -> None:
    result, scenario = whole_run
    missed = replace(result.metrics, time_to_goal_s=None)
    end = result.time[-1]
    cases = {
        "timeout": f"goal not reached (run ended at {end:.1f} s)",
        "stalled": f"goal not reached (stalled at {end:.2f} s)",  # a status this module never saw
        "diverged": f"goal not reached (diverged at {end:.2f} s)",
    }
    for status, words in cases.items():
        run = replace(result, status=status, metrics=missed)
        assert run_outcome(run) == words
        ax = figures.plot_workspace(run, scenario)  # type: ignore[arg-type]
        assert ax.get_title() == f"paper_case1: {words}"
    stalled = replace(result, status="stalled", metrics=missed)
    axes = figures.plot_time_series(stalled, scenario).get_axes()  # type: ignore[arg-type]
    assert round(end, 6) in vertical_lines(axes[2])
    assert f"stalled, {end:.2f} s" in legend_texts(axes[0])


def test_status_words_read_timeout_as_stopped_short_of_the_goal() -> None:
    assert status_words("timeout") == "still moving at the end"
    assert status_words("goal") == "goal reached"
    assert status_words("actuator_saturated") == "actuator saturated"


@pytest.fixture(scope="module")
def collision_run() -> tuple[SimResult, object]:
    """The arm swung into a static rock without avoidance (it hits it at about 1.2 s)."""
    from plant.scenario import Scenario

    base = load_scenario("no_obstacle").model_dump()
    base["obstacles"] = [{"shape": "disc", "name": "rock", "center": (1.5, 0.5), "radius": 0.2}]
    base["controller"]["kind"] = "attraction_only"
    scenario = Scenario.model_validate(base)
    return simulate(scenario), scenario


def test_a_collision_is_marked_on_the_obstacle_and_on_the_time_axes(
    collision_run: tuple[SimResult, object],
) -> None:
    result, scenario = collision_run
    assert result.status == "collision" and result.metrics.time_to_goal_s is None
    end = result.time[-1]
    ax = figures.plot_workspace(result, scenario)  # type: ignore[arg-type]
    assert ax.get_title() == f"no_obstacle: goal not reached (collision at {end:.2f} s)"
    (cross,) = [line for line in ax.get_lines() if line.get_marker() == "X"]
    np.testing.assert_allclose(np.ravel(cross.get_data()), [1.5, 0.5])  # on the rock
    assert f"collision, {end:.2f} s" in legend_texts(ax)
    labels = [t.get_text() for t in ax.texts if re.fullmatch(r"\d+\.\d s", t.get_text())]
    assert labels[:2] == [f"{end:.1f} s", "0.0 s"]  # where the run ends and starts, always
    fig = figures.plot_time_series(result, scenario)  # type: ignore[arg-type]
    touch = float(result.time[np.flatnonzero(result.clearance <= 0)[0]])
    for panel in fig.get_axes():
        assert vertical_lines(panel) == {round(touch, 6): "tab:red"}
        assert panel.get_xlim()[1] > end  # the mark at the last sample is inside the axes
    assert f"collision, {touch:.2f} s" in legend_texts(fig.get_axes()[0])
    assert "nothing sensed (d = +δ = 2.8 m)" not in legend_texts(fig.get_axes()[3])  # always sensed
