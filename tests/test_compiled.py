"""The compiled closed loop (plant.compiled, plant._jit) against the numpy loop it transcribes."""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plant.compiled import CompiledRadau, compiled_loop, jit_enabled, unsupported
from plant.integrate import StackedRadau
from plant.monitor import _Monitor
from plant.scenario import Scenario, load_scenario
from plant.simulate import ClosedLoop, initial_state, simulate

pytestmark = pytest.mark.skipif(not jit_enabled(), reason="numba is not installed or switched off")

SPREAD = np.array([0.6, 0.6, 0.8, 0.8, 3.0, 3.0, 3.0, 3.0])


def variant(**changes: object) -> Scenario:
    """The paper's case with some sections replaced (dicts are merged into the section)."""
    base = load_scenario("paper_case1").model_dump()
    for section, value in changes.items():
        if isinstance(value, dict):
            base[section] = {**base[section], **value}
        else:
            base[section] = value
    return Scenario.model_validate(base)


# obstacles around the sampled states (the arm upright, ±0.6 rad): crossing the links,
# containing parts of them, beside them, moving and appearing
SEGMENTS: list[dict[str, object]] = [
    {"shape": "segment", "start": [-1.2, 0.3], "end": [-0.4, 2.2], "thickness": 0.1},
    {"shape": "segment", "start": [0.4, 2.6], "end": [1.6, 1.6], "velocity": [-0.1, -0.05]},
    {"shape": "segment", "start": [-0.6, 0.7], "end": [0.6, 0.8], "thickness": 0.04,
     "appear_at": 8.0},
]  # fmt: skip
BOXES: list[dict[str, object]] = [
    {"shape": "box", "center": [0.9, 1.3], "size": [0.4, 0.6], "angle_deg": 35.0},
    {"shape": "box", "center": [-1.6, 2.4], "size": [0.3, 0.5], "angle_deg": -10.0,
     "velocity": [0.08, -0.1]},
    {"shape": "box", "center": [0.0, 0.8], "size": [0.5, 0.3], "angle_deg": 60.0,
     "appear_at": 6.0},
    {"shape": "box", "center": [-0.3, 2.0], "size": [0.9, 0.8], "angle_deg": 15.0,
     "appear_at": 12.0},
]  # fmt: skip
DISCS: list[dict[str, object]] = [
    {"shape": "disc", "center": [1.2, 2.0], "radius": 0.2},
    {"shape": "disc", "center": [-1.0, 2.6], "radius": 0.15, "velocity": [0.1, -0.12]},
]
MIXED = [BOXES[1], DISCS[0], SEGMENTS[0], BOXES[2], DISCS[1], SEGMENTS[2], BOXES[0]]

VARIANTS = {
    "paper_case1": load_scenario("paper_case1"),
    "appearing": load_scenario("appearing"),
    "crossing": load_scenario("crossing"),
    "no_obstacle": load_scenario("no_obstacle"),
    "static_only": load_scenario("static_only"),
    "segments": variant(obstacles=SEGMENTS),
    "boxes": variant(obstacles=BOXES),
    "mixed": variant(obstacles=MIXED),
    "mixed_nearest": variant(obstacles=MIXED, planner={"distance": "nearest"}),
    "sweep_distance": variant(planner={"distance": "sweep"}),
    "limits": variant(motors={"voltage_limit": 30.0, "current_limit": 2.0}),
    "no_coupling": variant(controller={"coupling": False}),
    "disturbed": variant(
        disturbances={
            "torque_amplitude": [3.0, 1.0],
            "torque_frequency": [0.5, 1.5],
            "voltage_amplitude": [0.4, 0.2],
            "voltage_frequency": [2.0, 0.3],
        }
    ),
    "attraction_only": variant(controller={"kind": "attraction_only"}),
    "torque_only": variant(controller={"kind": "torque_only"}),
    "torque_only_limited": variant(
        controller={"kind": "torque_only"}, motors={"voltage_limit": 30.0}
    ),
}


def assert_rounding_close(actual: np.ndarray, expected: np.ndarray) -> None:
    """Equal but for rounding: numpy's SIMD sin, cos and tanh and libm's differ by an ulp at
    times, and the controller's differences (I_d − z) / 2 ms can magnify that relative to the
    result, never relative to the column's scale."""
    scale = np.abs(expected).max(axis=0, keepdims=True) + 1.0
    np.testing.assert_allclose(actual, expected, rtol=1e-13, atol=0.0 + 1e-13 * scale.max())
    assert np.all(np.abs(actual - expected) <= 1e-13 * scale)


def assert_same_reading(fast: Any, loop: ClosedLoop, t: np.ndarray, x: np.ndarray) -> None:
    """The compiled readings and forces at ``(t, x)`` are numpy's, d's signed zeros included."""
    d, nearest, clearance, forces = fast.observe(t, x)
    reading = loop.sense(t, x)
    np.testing.assert_allclose(d, reading.d, rtol=0, atol=1e-12)
    # in contact d is ±0 by the side of the obstacle's centre: the same zero
    np.testing.assert_array_equal(np.signbit(d), np.signbit(reading.d))
    np.testing.assert_array_equal(nearest, reading.nearest)
    np.testing.assert_allclose(clearance, reading.clearance, rtol=0, atol=1e-12)
    np.testing.assert_allclose(forces, loop.forces(t, x), rtol=0, atol=1e-9)


def states_and_times(loop: ClosedLoop, scenario: Scenario, n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    x = initial_state(loop, scenario) + rng.normal(0.0, SPREAD, (n, 8))
    return x, rng.uniform(0.0, 20.0, n)


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_compiled_right_hand_side_is_the_numpy_loops_to_rounding(name: str) -> None:
    scenario = VARIANTS[name]
    loop = ClosedLoop.from_scenario(scenario)
    fast = compiled_loop(loop)
    assert fast is not None
    x, t = states_and_times(loop, scenario, 300)
    expected = np.stack(
        [loop.rate(t[i], x[i : i + 1], loop.forces(t[i], x[i : i + 1]))[0] for i in range(len(t))]
    )
    out = fast.rates(t, x)
    assert_rounding_close(out, expected)
    # (the share of bit-identical values depends on libm against numpy's SIMD; not asserted)


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_compiled_readings_and_forces_are_the_numpy_loops_to_rounding(name: str) -> None:
    scenario = VARIANTS[name]
    loop = ClosedLoop.from_scenario(scenario)
    fast = compiled_loop(loop)
    assert fast is not None
    x, t = states_and_times(loop, scenario, 300)
    assert_same_reading(fast, loop, t, x)


@settings(max_examples=100, deadline=None)
@given(
    q=st.tuples(*[st.floats(-2 * np.pi, 2 * np.pi)] * 2),
    centre=st.tuples(*[st.floats(-2.5, 2.5)] * 2),
    radius=st.floats(0.01, 0.8),
    t=st.floats(0.0, 30.0),
)
def test_compiled_sonar_matches_numpy_anywhere(
    q: tuple[float, float], centre: tuple[float, float], radius: float, t: float
) -> None:
    # discs anywhere, touching and overlapping the links included; a moving and a late one
    obstacles = [
        {"shape": "disc", "center": list(centre), "radius": radius},
        {"shape": "disc", "center": [centre[1], -centre[0]], "radius": 0.1,
         "velocity": [0.2, -0.1], "appear_at": 5.0},
    ]  # fmt: skip
    scenario = variant(obstacles=obstacles)
    loop = ClosedLoop.from_scenario(scenario)
    fast = compiled_loop(loop)
    assert fast is not None
    x = np.array([[q[0], q[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    assert_same_reading(fast, loop, np.array([t]), x)


def on_the_arm(q: tuple[float, float], where: float) -> np.ndarray:
    """The point of the links' centre line at ``where`` in [0, 2] (link 1, then link 2) [m]."""
    l1, l2 = VARIANTS["paper_case1"].arm.lengths
    elbow = l1 * np.array([np.cos(q[0]), np.sin(q[0])])
    if where <= 1.0:
        return where * elbow
    return elbow + (where - 1.0) * l2 * np.array([np.cos(q[0] + q[1]), np.sin(q[0] + q[1])])


@functools.cache
def paper_loop() -> ClosedLoop:
    return ClosedLoop.from_scenario(VARIANTS["paper_case1"])


def assert_sonar_agrees(obstacles: list[dict[str, object]], q: tuple[float, float], t: float,
                        *, distance: str = "sweep") -> None:  # fmt: skip
    """The compiled readings and forces are numpy's among ``obstacles`` at ``q``, ``t``."""
    built = Scenario.model_validate({"name": "x", "obstacles": obstacles}).build_obstacles()
    loop = dataclasses.replace(paper_loop(), obstacles=built, sweep=distance == "sweep")
    fast = compiled_loop(loop)
    assert fast is not None
    x = np.array([[q[0], q[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    assert_same_reading(fast, loop, np.array([t]), x)


@settings(max_examples=150, deadline=None)
@given(
    q=st.tuples(*[st.floats(-2 * np.pi, 2 * np.pi)] * 2),
    at=st.tuples(*[st.floats(0.0, 2.0)] * 2),
    offset=st.tuples(*[st.floats(-0.6, 0.6)] * 4),
    span=st.tuples(st.floats(0.01, 3.0), st.floats(-np.pi, np.pi)),
    thickness=st.floats(0.0, 0.3),
    size=st.tuples(*[st.floats(0.01, 3.0)] * 2),
    angle=st.floats(-360.0, 360.0),
    t=st.floats(0.0, 30.0),
    distance=st.sampled_from(["sweep", "nearest"]),
)
def test_compiled_sonar_matches_numpy_for_segments_and_boxes_anywhere(
    q: tuple[float, float],
    at: tuple[float, float],
    offset: tuple[float, float, float, float],
    span: tuple[float, float],
    thickness: float,
    size: tuple[float, float],
    angle: float,
    t: float,
    distance: str,
) -> None:
    # a segment and a rotated box placed about points of the links: crossing them, touching
    # them, containing them (sides up to 3 m), or beside them; a moving disc that appears late
    # between the two, so that the obstacle order and the kinds interleave
    start = on_the_arm(q, at[0]) + np.array(offset[:2])
    end = start + span[0] * np.array([np.cos(span[1]), np.sin(span[1])])
    centre = on_the_arm(q, at[1]) + np.array(offset[2:])
    obstacles = [
        {"shape": "segment", "start": start.tolist(), "end": end.tolist(),
         "thickness": thickness},
        {"shape": "disc", "center": [centre[1], -centre[0]], "radius": 0.1,
         "velocity": [0.2, -0.1], "appear_at": 5.0},
        {"shape": "box", "center": centre.tolist(), "size": list(size), "angle_deg": angle,
         "velocity": [-0.05, 0.03]},
    ]  # fmt: skip
    assert_sonar_agrees(obstacles, q, t, distance=distance)


@pytest.mark.parametrize(
    ("obstacle", "q"),
    [
        # a wall straight across link 1 (a proper crossing), and across the elbow
        ({"shape": "segment", "start": [0.6, -1.0], "end": [0.6, 1.0]}, (0.0, 0.0)),
        ({"shape": "segment", "start": [1.2, -1.0], "end": [1.2, 1.0]}, (0.0, 0.5)),
        # a segment along a link (collinear overlap), and one ending on it
        ({"shape": "segment", "start": [0.2, 0.0], "end": [0.9, 0.0]}, (0.0, 0.0)),
        ({"shape": "segment", "start": [0.5, 0.0], "end": [0.5, 0.7]}, (0.0, 0.0)),
        # a box holding the whole arm, one holding link 2 (turned half a turn), one the arm
        # passes through
        ({"shape": "box", "center": [1.1, 0.0], "size": [3.0, 0.5], "angle_deg": 0.0}, (0.0, 0.0)),
        (
            {"shape": "box", "center": [1.75, 0.0], "size": [1.3, 0.2], "angle_deg": 180.0},
            (0.0, 0.0),
        ),
        (
            {"shape": "box", "center": [0.6, 0.6], "size": [0.4, 0.4], "angle_deg": 45.0},
            (0.7853981633974483, 0.0),
        ),
        # a box with an edge on link 1's centre line, one with a corner on it
        ({"shape": "box", "center": [0.6, 0.2], "size": [0.4, 0.4], "angle_deg": 0.0}, (0.0, 0.0)),
        (
            {"shape": "box", "center": [0.6, 0.28284271247461906], "size": [0.4, 0.4],
             "angle_deg": 45.0},
            (0.0, 0.0),
        ),  # fmt: skip
    ],
)
def test_compiled_sonar_matches_numpy_in_contact_cases(
    obstacle: dict[str, object], q: tuple[float, float]
) -> None:
    loop = dataclasses.replace(paper_loop(), obstacles=Scenario.model_validate(
        {"name": "x", "obstacles": [obstacle]}).build_obstacles())  # fmt: skip
    x = np.array([[q[0], q[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    assert loop.sense(0.0, x).clearance[0] + loop.half_width <= 1e-12  # the centre line touches
    for distance in ("sweep", "nearest"):
        assert_sonar_agrees([obstacle], q, 0.0, distance=distance)
        # first in a mixed set too: the other kinds ahead of it in the order
        assert_sonar_agrees([DISCS[0], SEGMENTS[0], BOXES[0], obstacle], q, 0.0, distance=distance)


def test_numpy_general_probes_give_the_disc_probes_numbers_to_the_bit() -> None:
    # the kernel's one disc core stands for both numpy paths: an all-disc set takes
    # _Plan.disc_probes, any other _Plan.general_probes (discs included) -- the same numbers
    from plant.sensing import _probe_reading

    late: dict[str, object] = {"shape": "disc", "center": [1.9, 1.4], "radius": 0.15,
                               "velocity": [0.0, -0.3], "appear_at": 2.0}  # fmt: skip
    loop = ClosedLoop.from_scenario(variant(obstacles=[*DISCS, late]))
    sonar = loop._sonars[0]
    plan = sonar._plan  # type: ignore[attr-defined]
    assert plan.discs
    rng = np.random.default_rng(0)
    q, t = rng.uniform(-7.0, 7.0, (500, 2)), rng.uniform(0.0, 20.0, 500)
    fast = plan.disc_probes(q, t)
    general = plan.general_probes(sonar._lengths, sonar._packed, q, t)  # type: ignore[attr-defined]
    for name, a, b in zip(fast._fields, fast, general, strict=True):
        np.testing.assert_array_equal(a, b, err_msg=name)
    for sweep in (True, False):
        np.testing.assert_array_equal(
            _probe_reading(fast, plan, sweep).d, _probe_reading(general, plan, sweep).d
        )


def test_a_row_with_a_non_finite_entry_gets_nan_and_the_others_are_untouched() -> None:
    scenario = VARIANTS["paper_case1"]
    loop = ClosedLoop.from_scenario(scenario)
    fast = compiled_loop(loop)
    assert fast is not None
    x, t = states_and_times(loop, scenario, 3)
    x[1, 4] = np.inf
    out = fast.rates(t, x)
    assert np.isnan(out[1]).all()
    np.testing.assert_array_equal(out[[0, 2]], fast.rates(t[[0, 2]], x[[0, 2]]))


def test_held_force_replaces_the_planner() -> None:
    scenario = VARIANTS["paper_case1"]
    loop = ClosedLoop.from_scenario(scenario)
    fast = compiled_loop(loop)
    assert fast is not None
    x, t = states_and_times(loop, scenario, 5)
    held = np.array([12.5, -3.0])
    expected = loop.rate(t, x, np.broadcast_to(held, (5, 2)))
    assert_rounding_close(fast.rates(t, x, held), expected)


def test_compiled_radau_takes_the_steps_of_stacked_radau() -> None:
    scenario = VARIANTS["paper_case1"]
    loop = ClosedLoop.from_scenario(scenario)
    fast = compiled_loop(loop)
    assert fast is not None
    x0 = initial_state(loop, scenario)

    def fun(t: np.ndarray, y: np.ndarray) -> np.ndarray:
        return fast.rates(t.reshape(-1), y.reshape(-1, 8)).reshape(y.shape)

    reference = StackedRadau(fun, 0.0, x0, 3.0, rtol=1e-6, atol=1e-8)
    compiled = CompiledRadau(fast, 0.0, x0, 3.0, rtol=1e-6, atol=1e-8)
    steps = [0, 0]
    for k, solver in enumerate((reference, compiled)):
        while solver.status == "running":
            solver.step()
            steps[k] += 1
    assert compiled.status == "finished" and compiled.t == 3.0
    # the same scheme: the same steps but for rounding in the linear algebra
    assert abs(steps[0] - steps[1]) <= 0.04 * steps[0]
    assert abs(reference.calls - compiled.calls) <= 0.04 * reference.calls
    np.testing.assert_allclose(compiled.y, reference.y, rtol=0, atol=1e-6)
    # the dense output interpolates the last step: its ends are the step's ends
    sol = compiled.dense_output()
    np.testing.assert_allclose(sol(compiled.t), compiled.y, rtol=0, atol=1e-12)
    assert sol([2.99, 3.0]).shape == (8, 2)


def test_compiled_radau_error_falls_with_the_tolerance() -> None:
    scenario = VARIANTS["no_obstacle"]
    loop = ClosedLoop.from_scenario(scenario)
    fast = compiled_loop(loop)
    assert fast is not None
    x0 = initial_state(loop, scenario)
    finals = {}
    for rtol in (1e-4, 1e-6, 1e-9):
        solver = CompiledRadau(fast, 0.0, x0, 2.0, rtol=rtol, atol=rtol * 1e-2)
        while solver.status == "running":
            solver.step()
        finals[rtol] = solver.y[:4].copy()
    coarse = np.abs(finals[1e-4] - finals[1e-9]).max()
    fine = np.abs(finals[1e-6] - finals[1e-9]).max()
    assert fine < coarse / 10


def test_simulate_compiled_and_numpy_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = VARIANTS["crossing"]
    fast = simulate(scenario)
    monkeypatch.setenv("FUZZYRLED_JIT", "0")
    slow = simulate(scenario)
    assert fast.status == slow.status == "goal"
    assert fast.metrics.time_to_goal_s == slow.metrics.time_to_goal_s
    errors = fast.metrics.final_error_deg, slow.metrics.final_error_deg
    np.testing.assert_allclose(*errors, rtol=0, atol=1e-4)
    assert fast.metrics.min_clearance_m == pytest.approx(slow.metrics.min_clearance_m, abs=1e-6)
    np.testing.assert_array_equal(fast.time, slow.time)
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-5)


def test_simulate_with_a_sampled_planner_agrees(monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = variant(planner={"rate": 100.0})
    fast = simulate(scenario, duration=1.0)
    monkeypatch.setenv("FUZZYRLED_JIT", "0")
    slow = simulate(scenario, duration=1.0)
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-7)
    np.testing.assert_allclose(fast.f_art, slow.f_art, rtol=0, atol=1e-6)


def test_the_scipy_methods_run_on_the_compiled_right_hand_side(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    scenario = variant(simulation={"method": "LSODA"})
    fast = simulate(scenario, duration=1.0)
    monkeypatch.setenv("FUZZYRLED_JIT", "0")
    slow = simulate(scenario, duration=1.0)
    # an ulp apart at times, so the step sequences part: the same run to the solver's tolerance
    assert fast.metrics.rhs_calls == pytest.approx(slow.metrics.rhs_calls, rel=0.05)
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=10 * scenario.simulation.rtol)


@pytest.mark.parametrize(
    ("changes", "reason"),
    [
        ({"controller": {"kind": "apf"}}, "controller kind 'apf'"),
        ({"controller": {"tracking": [1.0, 1.0]}}, "tracking gains"),
        # obstacles of every shape no longer keep a run on numpy; the other reasons still do
        ({"controller": {"kind": "apf"}, "obstacles": MIXED}, "controller kind 'apf'"),
    ],
)
def test_configurations_the_kernels_do_not_cover_stay_on_numpy(
    changes: dict[str, object], reason: str
) -> None:
    loop = ClosedLoop.from_scenario(variant(**changes))
    assert unsupported(loop) == reason
    assert compiled_loop(loop) is None


@pytest.mark.parametrize("obstacles", [SEGMENTS, BOXES, MIXED, [BOXES[0]], [SEGMENTS[0]]])
def test_segments_and_boxes_run_compiled(obstacles: list[dict[str, object]]) -> None:
    loop = ClosedLoop.from_scenario(variant(obstacles=obstacles))
    assert unsupported(loop) is None
    assert compiled_loop(loop) is not None


def test_simulate_compiled_and_numpy_agree_among_segments_and_boxes(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    scenario = VARIANTS["mixed"]  # obstacles a few cm from the links: a stiff stretch
    fast = simulate(scenario, duration=0.5)
    monkeypatch.setenv("FUZZYRLED_JIT", "0")
    slow = simulate(scenario, duration=0.5)
    assert fast.status == slow.status
    np.testing.assert_array_equal(fast.time, slow.time)
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-5)
    np.testing.assert_allclose(fast.d, slow.d, rtol=0, atol=1e-5)
    assert fast.metrics.min_clearance_m == pytest.approx(slow.metrics.min_clearance_m, abs=1e-6)


def test_batch_members_stay_on_numpy() -> None:
    pair = [Scenario(name="a"), Scenario(name="b", arm={"payload": 1.0})]
    assert unsupported(ClosedLoop.from_scenarios(pair)) == "batch members"


def test_the_environment_switch_turns_it_off(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FUZZYRLED_JIT", "0")
    assert not jit_enabled()
    assert compiled_loop(ClosedLoop.from_scenario(Scenario(name="x"))) is None


def test_quiet_blocks_are_recorded_as_sample_by_sample() -> None:
    # a block that runs into the goal and settles: the quiet prefix plus per-sample observe
    # must give what per-sample observe gives alone
    scenario = variant(goal={"settle_time": 0.03})
    loop = ClosedLoop.from_scenario(scenario)
    goal = np.array(scenario.goal.q)
    times = np.arange(12) * 0.01
    states = np.zeros((12, 1, 8))
    states[:, 0, 0:2] = goal + np.where(np.arange(12) < 4, 0.5, 0.0)[:, None]
    forces = np.ones((12, 1, 2))
    reading = loop.sense(times[:, None], states)
    one = _Monitor(loop, scenario, batch=1)
    for k in range(12):
        one.observe(float(times[k]), states[k], forces[k], None)
    block = _Monitor(loop, scenario, batch=1)
    from plant.sensing import SensorReading

    m = block.observe_quiet(times, states, forces, reading)
    assert 0 < m < 12
    for k in range(m, 12):
        part = SensorReading(
            d=reading.d[k], clearance=reading.clearance[k], nearest=reading.nearest[k],
            collided=reading.collided[k],
        )  # fmt: skip
        block.observe(float(times[k]), states[k], forces[k], part)
    assert block.times == one.times
    assert block.status == one.status == ["goal"]
    assert block.message == one.message
    assert block.stop_index.tolist() == one.stop_index.tolist()
    np.testing.assert_array_equal(np.stack(block.states), np.stack(one.states))


def _paper_solver(t_end: float) -> tuple[CompiledRadau, np.ndarray]:
    scenario = VARIANTS["paper_case1"]
    loop = ClosedLoop.from_scenario(scenario)
    fast = compiled_loop(loop)
    assert fast is not None
    solver = CompiledRadau(fast, 0.0, initial_state(loop, scenario), t_end, rtol=1e-5, atol=1e-7)
    return solver, np.arange(0, 101) * 0.01


def test_advance_takes_the_steps_of_step_and_samples_them_as_the_dense_output() -> None:
    limits = np.full(8, 1e9)
    stepped, outputs = _paper_solver(1.0)
    expected = np.empty((len(outputs), 8))
    expected[0] = stepped.y
    k = 1
    while stepped.status == "running":
        stepped.step()
        sol = stepped.dense_output()
        while k < len(outputs) and outputs[k] <= stepped.t + 1e-9:
            at_end = abs(outputs[k] - stepped.t) <= 1e-9
            expected[k] = stepped.y if at_end else sol(outputs[k])
            k += 1
    advanced, _ = _paper_solver(1.0)
    first, events, got = 1, [], [expected[:1]]
    while advanced.status == "running":
        stop, event, samples = advanced.advance(
            outputs, first, 1.0, last=True, block=8, limits=limits, tol=1e-9
        )
        assert event == "finished" or stop - first >= 8
        events.append(event)
        got.append(samples.copy())
        first = stop
    assert events[-1] == "finished" and set(events[:-1]) == {"block"}
    assert advanced.calls == stepped.calls and advanced.t == stepped.t == 1.0
    np.testing.assert_array_equal(np.concatenate(got), expected)
    assert advanced.last_step_sizes[0] == stepped.step_size


def test_advance_stops_at_a_state_outside_the_limits() -> None:
    solver, outputs = _paper_solver(1.0)
    limits = np.full(8, 1e9)
    limits[6:8] = 1e-6  # the I_d filter state is far above this from the start
    stop, event, samples = solver.advance(
        outputs, 1, 1.0, last=True, block=8, limits=limits, tol=1e-9
    )
    assert event == "unhealthy" and solver.status == "running"
    assert samples.shape == (stop - 1, 8) and stop - 1 < 8


def test_a_compiled_run_outside_the_state_limits_diverges_as_the_numpy_run(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import plant.loop

    # q̇1 reaches 0.5 rad/s some 35 ms in: "absurd" by these limits (read there at call time)
    limits = np.array([1e3, 1e3, 0.5, 1e3, 1e5, 1e5, 1e5, 1e5])
    monkeypatch.setattr(plant.loop, "_STATE_LIMITS", limits)
    fast = simulate(VARIANTS["paper_case1"], duration=2.0)
    monkeypatch.setenv("FUZZYRLED_JIT", "0")
    slow = simulate(VARIANTS["paper_case1"], duration=2.0)
    assert fast.status == slow.status == "diverged"
    assert "state qd[0]" in fast.message and "exceeds 0.5 rad/s" in fast.message
    assert fast.message.split(":")[0] == slow.message.split(":")[0]  # "diverged at t = …"
    assert len(fast.time) == len(slow.time) > 1
    assert np.isfinite(fast.q).all()


def test_a_numba_that_does_not_import_means_the_numpy_path(monkeypatch: pytest.MonkeyPatch) -> None:
    import plant.compiled

    monkeypatch.setattr(plant.compiled, "_numba_imports", lambda: False)
    assert not jit_enabled()
    assert compiled_loop(ClosedLoop.from_scenario(VARIANTS["no_obstacle"])) is None
    result = simulate(VARIANTS["no_obstacle"], duration=0.05)
    assert result.status == "timeout" and np.isfinite(result.q).all()


def test_the_compile_note_appears_only_when_a_compiled_run_must_compile_first(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import plant.compiled
    from plant.compiled import compile_note, kernels_cached

    simulate(VARIANTS["no_obstacle"], duration=0.05)  # compiled, so now cached on disk
    assert kernels_cached()
    assert compile_note(VARIANTS["paper_case1"]) is None
    monkeypatch.setattr(plant.compiled, "kernels_cached", lambda: False)
    note = compile_note(VARIANTS["paper_case1"])
    assert note is not None and "once" in note
    assert compile_note(variant(controller={"kind": "apf"})) is None  # numpy path
    assert compile_note(variant(controller={"rate": 10000.0})) is None  # digital mode


def test_the_simulate_command_prints_the_compile_note_on_stderr(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Any
) -> None:
    from typer.testing import CliRunner

    import plant.compiled
    from cli.main import app

    monkeypatch.setattr(plant.compiled, "kernels_cached", lambda: False)
    args = ["simulate", "no_obstacle", "--duration", "0.05", "--out", str(tmp_path),
            "--no-figures", "--no-animation", "--json"]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "compiling the simulator's kernels" in result.stderr
    assert "compiling" not in result.stdout  # the JSON stays clean


@pytest.mark.parametrize("kind", ["attraction_only", "torque_only"])
def test_the_baselines_the_kernels_cover_run_compiled_as_on_numpy(
    kind: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    scenario = variant(controller={"kind": kind})
    assert unsupported(ClosedLoop.from_scenario(scenario)) is None
    fast = simulate(scenario, duration=2.0)
    monkeypatch.setenv("FUZZYRLED_JIT", "0")
    slow = simulate(scenario, duration=2.0)
    assert fast.status == slow.status
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-5)
    np.testing.assert_allclose(fast.voltage, slow.voltage, rtol=0, atol=1e-3)


def test_kernels_that_fail_to_import_mean_the_numpy_path(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    import plant.compiled

    # e.g. numba finds nowhere to cache them; a None entry makes the import raise ImportError
    monkeypatch.setitem(sys.modules, "plant._jit", None)
    plant.compiled._numba_imports.cache_clear()
    try:
        assert not jit_enabled()
        assert compiled_loop(ClosedLoop.from_scenario(VARIANTS["no_obstacle"])) is None
    finally:
        monkeypatch.undo()
        plant.compiled._numba_imports.cache_clear()
    assert jit_enabled()
