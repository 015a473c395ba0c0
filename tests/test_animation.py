"""The run's animated GIF (:mod:`plant.animation`): real frames, real time, obstacles moving."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from PIL import Image

from plant.animation import write_animation
from plant.results import SimResult
from plant.scenario import load_scenario
from plant.simulate import simulate


@pytest.fixture(scope="module")
def run() -> tuple[SimResult, object]:
    scenario = load_scenario("paper_case1")
    return simulate(scenario, duration=1.0), scenario


def gif_frames(path: Path) -> tuple[list[np.ndarray], list[int]]:
    """Every frame of a GIF as an RGB array, and each frame's delay [ms]."""
    frames, delays = [], []
    with Image.open(path) as gif:
        for k in range(gif.n_frames):
            gif.seek(k)
            frames.append(np.asarray(gif.convert("RGB"), dtype=int))
            delays.append(gif.info["duration"])
    return frames, delays


def obstacle_pixels(frame: np.ndarray) -> np.ndarray:
    """Pixels inside an obstacle's face: red (tab:red at alpha 0.6 over white), not grey or blue,
    and so are their neighbours 2 pixels away in all four directions -- which the thin dotted
    obstacle trails and the legend's sample line are not."""
    r, g, b = frame[..., 0], frame[..., 1], frame[..., 2]
    red = (r > 190) & (r - g > 70) & (r - b > 70)
    solid = np.zeros_like(red)
    solid[2:-2, 2:-2] = (
        red[2:-2, 2:-2] & red[:-4, 2:-2] & red[4:, 2:-2] & red[2:-2, :-4] & red[2:-2, 4:]
    )
    return solid


def test_animation_is_a_real_gif_of_the_expected_size_that_moves(
    run: tuple[SimResult, object], tmp_path: Path
) -> None:
    result, scenario = run
    out = write_animation(result, scenario, tmp_path / "run.gif")  # type: ignore[arg-type]
    assert out == tmp_path / "run.gif" and out.read_bytes()[:6] == b"GIF89a"
    with Image.open(out) as gif:
        assert gif.format == "GIF" and gif.n_frames > 1
        assert gif.size == (480, 460)  # 4.8 x 4.6 in at 100 dpi
        assert gif.info["loop"] == 0
    frames, _ = gif_frames(out)
    assert all(f.shape == (460, 480, 3) for f in frames)
    assert frames[0].std() > 10, "first frame looks blank"
    assert np.abs(frames[0] - frames[-1]).sum() > 0, "the animation does not move"


def test_animation_plays_in_real_time_and_holds_the_last_frame(
    run: tuple[SimResult, object], tmp_path: Path
) -> None:
    result, scenario = run
    span_ms = 1000 * (result.time[-1] - result.time[0])  # 1 s run
    out = write_animation(result, scenario, tmp_path / "run.gif", fps=20)  # type: ignore[arg-type]
    _, delays = gif_frames(out)
    assert len(delays) == 21  # a frame every 50 ms over 1 s, both ends included
    assert set(delays[:-1]) == {50}
    assert delays[-1] > 500, "the final pose should rest before the GIF loops"
    assert sum(delays[:-1]) == pytest.approx(span_ms, abs=50)


def test_animation_frame_count_is_capped_and_spans_the_whole_run(
    run: tuple[SimResult, object], tmp_path: Path
) -> None:
    result, scenario = run
    capped = write_animation(result, scenario, tmp_path / "a.gif", max_frames=6)  # type: ignore[arg-type]
    full = write_animation(result, scenario, tmp_path / "b.gif", fps=10)  # type: ignore[arg-type]
    capped_frames, _ = gif_frames(capped)
    full_frames, _ = gif_frames(full)
    assert len(capped_frames) == 6 and len(full_frames) == 11
    # same first and last instants whatever the sampling (same renderer, same palette source)
    assert np.abs(capped_frames[0] - full_frames[0]).mean() < 1.0
    assert np.abs(capped_frames[-1] - full_frames[-1]).mean() < 1.0


def test_animation_moves_the_moving_obstacle_down_and_keeps_the_static_one(
    run: tuple[SimResult, object], tmp_path: Path
) -> None:
    # paper_case1: disc 1 (r 0.15 m) starts at (1.9, 1.4) m and moves at (0, -0.3) m/s, so 0.3 m
    # down in this 1 s run (about 17 pixels at this scale); disc 2 stays at (3.4, 0.2) m, lower.
    result, scenario = run
    frames, _ = gif_frames(write_animation(result, scenario, tmp_path / "run.gif"))  # type: ignore[arg-type]
    first, last = obstacle_pixels(frames[0]), obstacle_pixels(frames[-1])
    assert first.sum() > 200 and last.sum() > 200  # two discs of about 9 pixels' radius
    rows_first, rows_last = np.nonzero(first)[0], np.nonzero(last)[0]
    assert rows_last.min() - rows_first.min() > 10, "disc 1 (the top of the red) should move down"
    assert abs(int(rows_last.max()) - int(rows_first.max())) <= 1, "disc 2 should stay"


def test_animation_hides_an_obstacle_until_it_appears(tmp_path: Path) -> None:
    scenario = load_scenario("appearing")  # one disc, appearing at t = 3 s
    result = simulate(scenario, duration=3.3)
    frames, _ = gif_frames(write_animation(result, scenario, tmp_path / "run.gif"))
    assert obstacle_pixels(frames[0]).sum() == 0
    assert obstacle_pixels(frames[-1]).sum() > 100
