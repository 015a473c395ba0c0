"""Simulation figures and animation render headless into real, non-blank image files."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.image import imread
from PIL import Image

from plant import figures
from plant.scenario import load_scenario
from plant.simulate import SimResult, simulate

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
    assert axes[3].get_ylabel() == "d [m]"
