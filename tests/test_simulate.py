"""The closed loop: goal reaching, the paper's case, integrator order, stops, files, metrics."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from plant import params
from plant.digital import _etd_coefficients, check_digital
from plant.kernels import loop as k_loop
from plant.kernels.control import control
from plant.loop import ClosedLoop, SimulationConfigError, initial_state
from plant.obstacles import Disc
from plant.results import Metrics, SimResult, compute_metrics, time_to_goal
from plant.scenario import Scenario, load_scenario
from plant.simulate import simulate, simulate_batch


def near_goal(**sections: Any) -> Scenario:
    """The paper's goal, started 12° and 8° away, nothing in the way (fast to simulate)."""
    base: dict[str, Any] = {
        "name": "near_goal",
        "start": {"q_deg": (-61.5, 19.5)},
        "controller": {"eps1": 2.0},
        "simulation": {"duration": 8.0},
    }
    base.update(sections)
    return Scenario.model_validate(base)


def every_series(result: SimResult) -> list[np.ndarray]:
    return [
        result.time,
        result.q,
        result.qd,
        result.current,
        result.i_d,
        result.voltage,
        result.f_art,
        result.d,
        result.e,
        result.lyapunov,
        result.obstacles,
    ]


# ------------------------------------------------------------------------- goal reaching


@pytest.fixture(scope="module")
def short_run() -> SimResult:
    return simulate(near_goal())


def test_a_short_run_without_obstacles_reaches_the_goal(short_run: SimResult) -> None:
    assert short_run.status == "goal"
    assert short_run.metrics.reached_goal
    assert max(abs(v) for v in short_run.metrics.final_error_deg) < 1.0
    assert short_run.time[-1] < 8.0  # stopped early, once settled
    t_goal = short_run.metrics.time_to_goal_s
    assert t_goal is not None and short_run.time[-1] == pytest.approx(t_goal + 0.5, abs=0.011)


def test_results_never_contain_nan_and_v_is_non_negative(short_run: SimResult) -> None:
    for series in every_series(short_run):
        assert np.all(np.isfinite(series))
    assert np.all(short_run.lyapunov >= 0.0)
    assert np.all(np.isinf(short_run.clearance))  # no obstacle: +inf, never NaN


def test_the_run_starts_held_with_no_current_error(short_run: SimResult) -> None:
    # I(0) = I_d(0) and q̇(0) = 0, so a = 0, η = 0 and V(0) = 0
    np.testing.assert_allclose(short_run.current[0], short_run.i_d[0], atol=1e-12)
    assert short_run.lyapunov[0] == pytest.approx(0.0, abs=1e-15)


def test_series_are_sampled_at_the_output_rate(short_run: SimResult) -> None:
    np.testing.assert_allclose(np.diff(short_run.time), 0.01, atol=1e-9)
    assert short_run.q.shape == (len(short_run.time), 2)
    assert short_run.obstacles.shape == (len(short_run.time), 0, 2)


# ------------------------------------------------------------------------- the paper's case


@pytest.fixture(scope="module")
def paper_run() -> SimResult:
    return simulate(load_scenario("paper_case1"))


@pytest.fixture(scope="module")
def free_run() -> SimResult:
    return simulate(load_scenario("no_obstacle"))


@pytest.mark.slow
def test_paper_case_reaches_the_goal_without_collision(paper_run: SimResult) -> None:
    m = paper_run.metrics
    assert paper_run.status == "goal", paper_run.message
    assert max(abs(v) for v in m.final_error_deg) < 1.0
    assert not m.collided
    assert m.min_clearance_m > 0.0  # clearance already includes the half-width d_a
    for series in every_series(paper_run):
        assert np.all(np.isfinite(series))


@pytest.mark.slow
def test_paper_case_slows_down_for_the_moving_disc(
    paper_run: SimResult, free_run: SimResult
) -> None:
    free_speed = np.linalg.norm(free_run.qd, axis=1).max()
    engaged = (paper_run.obstacle_clearance[:, 0] >= 0.4) & (
        paper_run.obstacle_clearance[:, 0] <= 1.8
    )  # the moving disc within the band where the table's obstacle terms act
    assert engaged.sum() * 0.01 > 3.0  # for seconds, not a glance
    slowdown = paper_run.metrics.slowdown
    assert slowdown is not None
    assert slowdown == pytest.approx(np.median(np.linalg.norm(paper_run.qd, axis=1)[engaged]))
    assert slowdown < 0.2 * free_speed


@pytest.mark.slow
def test_without_obstacles_the_same_case_reaches_the_goal_faster(
    paper_run: SimResult, free_run: SimResult
) -> None:
    assert free_run.status == "goal"
    t_free, t_paper = free_run.metrics.time_to_goal_s, paper_run.metrics.time_to_goal_s
    assert t_free is not None and t_paper is not None
    assert t_free < t_paper - 5.0


def test_the_reference_run_on_its_thread_gives_the_numbers_of_the_two_runs_in_turn() -> None:
    # simulate() runs the obstacle-free reference of a moving-obstacle scenario on a second
    # thread at the same time; the oracle: the two runs one after the other, by simulate_batch
    from plant.results import slowdown_ratio

    paper = load_scenario("paper_case1")
    both = simulate(paper, duration=6.0)
    alone = simulate_batch(paper, duration=6.0)[0]
    free = simulate_batch(paper.model_copy(update={"obstacles": []}), duration=6.0)[0]
    assert np.array_equal(both.q, alone.q) and np.array_equal(both.current, alone.current)
    ratio = both.metrics.slowdown_ratio
    assert ratio is not None and 0.0 < ratio < 1.0  # the arm slows down near the disc
    assert ratio == slowdown_ratio(alone, free, paper)


# ------------------------------------------------------------------------- digital mode


def low_gain_digital(rate: float, **simulation: Any) -> Scenario:
    """Low gains so that 500 Hz is a stable sampling rate; no friction kink, no disturbance."""
    return Scenario.model_validate(
        {
            "name": "digital",
            "controller": {"kp": (0.5, 0.5), "rho1": (0.0, 0.0), "rho2": 0.0, "rate": rate},
            "simulation": {"output_rate": rate, "stop_at_goal": False, **simulation},
        }
    )


def plant_states(result: SimResult) -> np.ndarray:
    return np.concatenate([result.q, result.qd, result.current], axis=1)


def _sampled_loop_by_scipy(scenario: Scenario, duration: float) -> np.ndarray:
    """The digital loop with each sample's plant integrated by scipy's Radau at rtol 1e-10."""
    from scipy.integrate import solve_ivp

    loop = ClosedLoop.from_scenario(scenario)
    row = params.row(loop)
    rate = float(scenario.controller.rate)  # type: ignore[arg-type]
    ts, decay = 1.0 / rate, math.exp(-1.0 / rate / scenario.controller.id_filter)
    x = initial_state(loop, scenario)[0]
    out = [x[:6].copy()]
    for k in range(int(round(duration * rate))):
        f1, f2 = 0.0, 0.0
        from plant.kernels.planner import forces

        f1, f2 = forces(row, x[0], x[1], k * ts)[:2]
        u1, u2, id1, id2 = control(row.dynamics.controller, x, f1, f2)[:4]

        def rhs(t: float, y: np.ndarray, u1: float = u1, u2: float = u2) -> np.ndarray:
            dyn = row.dynamics
            return np.array(k_loop.plant_rate(dyn.arm, dyn.motor, dyn.disturbance, t, y, u1, u2))

        sol = solve_ivp(rhs, (k * ts, (k + 1) * ts), x[:6], method="Radau", rtol=1e-10,
                        atol=1e-12)  # fmt: skip
        x = np.concatenate([sol.y[:, -1], [id1 + (x[6] - id1) * decay, id2 + (x[7] - id2) * decay]])
        out.append(x[:6].copy())
    return np.array(out)


def test_digital_substeps_converge_at_fourth_order() -> None:
    # error over the whole record against a tight Radau integration of the same sampled loop
    reference = _sampled_loop_by_scipy(low_gain_digital(500.0), 0.04)
    errors = [
        np.abs(
            plant_states(simulate(low_gain_digital(500.0, substeps=n), duration=0.04))
            - reference
        ).max()
        for n in (2, 4, 8)
    ]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 13.0) & (ratios < 20.0)), (errors, ratios)  # halving h: 2^4 = 16


def test_a_sampled_current_loop_at_1khz_with_kp_20_is_refused_naming_a_rate() -> None:
    scenario = Scenario(name="x", controller={"rate": 1000.0})
    # (R + K_P + ρ2²/ε2) / L = (1.6 + 20 + 3²/0.5) / 4.8e-3 = 8250 1/s: needs T_s below 1/8250
    with pytest.raises(
        SimulationConfigError, match=r"joint 1.*got 8\.25; use a controller rate above 8250 Hz"
    ):
        simulate(scenario, duration=0.01)
    assert check_digital(Scenario(name="x", controller={"rate": 9000.0})) == 1


def test_too_few_substeps_are_refused_naming_the_minimum() -> None:
    # h R / L = (1/500) (1.6 / 4.8e-3) = 0.667 >= 0.5 with one substep: two are needed
    with pytest.raises(SimulationConfigError, match="use at least 2 substeps"):
        check_digital(low_gain_digital(500.0, substeps=1))
    assert check_digital(low_gain_digital(500.0)) == 2


def test_a_fast_digital_controller_follows_the_continuous_one() -> None:
    def scenario(rate: float | None) -> Scenario:
        return Scenario.model_validate(
            {
                "name": "x",
                "controller": {"kp": (2.0, 2.0), "rho2": 0.5, "rate": rate},
                "simulation": {"stop_at_goal": False},
            }
        )

    digital = simulate(scenario(4000.0), duration=0.2)
    continuous = simulate(scenario(None), duration=0.2)
    np.testing.assert_allclose(digital.time, continuous.time, atol=1e-9)
    # the hold of 0.25 ms against the planner's goal stiffness (issue 13): within 1e-3 rad
    np.testing.assert_allclose(digital.q, continuous.q, atol=1e-3)
    np.testing.assert_allclose(digital.qd, continuous.qd, rtol=0.05, atol=5e-3)


def test_etd_coefficients_reduce_to_rk4_weights_and_match_the_closed_forms() -> None:
    h = 1e-3
    e, e2, q, f1, f2, f3 = _etd_coefficients(np.array([0.0, -0.5]), h)
    np.testing.assert_allclose(
        [e[0], e2[0], q[0], f1[0], f2[0], f3[0]], [1.0, 1.0, h / 2, h / 6, h / 6, h / 6], rtol=1e-13
    )
    z = -0.5  # Cox & Matthews (2002), eq. (26), direct evaluation is accurate at |z| = 0.5
    exact = [
        math.exp(z),
        math.exp(z / 2),
        h * (math.exp(z / 2) - 1) / z,
        h * (-4 - z + math.exp(z) * (4 - 3 * z + z * z)) / z**3,
        h * (2 + z + math.exp(z) * (z - 2)) / z**3,
        h * (-4 - 3 * z - z * z + math.exp(z) * (4 - z)) / z**3,
    ]
    np.testing.assert_allclose([e[1], e2[1], q[1], f1[1], f2[1], f3[1]], exact, rtol=1e-12)


# ------------------------------------------------------------------------- stops and status


def test_a_sampled_planner_holds_its_force_between_samples() -> None:
    result = simulate(
        near_goal(planner={"rate": 100.0}, simulation={"output_rate": 1000.0}), duration=0.05
    )
    blocks = result.f_art[:50].reshape(5, 10, 2)
    np.testing.assert_array_equal(blocks, np.repeat(blocks[:, :1], 10, axis=1))
    assert np.all(np.abs(np.diff(blocks[:, 0, 0])) > 0)  # and it does change at each sample


def test_an_obstacle_appearing_on_a_link_stops_the_run_with_a_collision() -> None:
    # link 1 points up at the start: a disc appears on it at t = 0.05 s
    obstacle = {"shape": "disc", "center": (0.0, 0.6), "radius": 0.1, "appear_at": 0.05}
    result = simulate(near_goal(start={"q_deg": (90.0, 0.0)}, obstacles=[obstacle]))
    assert result.status == "collision"
    assert result.time[-1] == pytest.approx(0.05)
    assert np.all(np.isinf(result.clearance[:-1])) and result.clearance[-1] <= 0.0
    assert result.metrics.collided and result.metrics.min_clearance_m <= 0.0
    assert "collision at t = 0.0500 s" in result.message


def test_without_stop_on_collision_the_run_goes_on() -> None:
    obstacle = {"shape": "disc", "center": (0.0, 0.6), "radius": 0.1, "appear_at": 0.02}
    result = simulate(
        near_goal(
            start={"q_deg": (90.0, 0.0)},
            obstacles=[obstacle],
            simulation={"stop_on_collision": False},
        ),
        duration=0.05,
    )
    assert result.status == "timeout"
    assert result.metrics.collided


def test_a_state_beyond_the_absurdity_limits_is_reported_as_diverged_without_nan(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # limits that the run's own currents exceed: the divergence path, not a real blow-up
    monkeypatch.setattr("plant.runner.STATE_LIMITS", (1e3, 1e3, 1e3, 1e3, 0.5, 0.5, 1e5, 1e5))
    result = simulate(near_goal(), duration=1.0)
    assert result.status == "diverged"
    assert result.message.startswith("diverged at t = ")
    assert "I[" in result.message and "exceeds 0.5 A" in result.message
    assert result.time[-1] < 1.0
    for series in every_series(result):
        assert np.all(np.isfinite(series))


def test_a_short_duration_times_out_at_exactly_that_time() -> None:
    result = simulate(near_goal(), duration=0.05)
    assert result.status == "timeout"
    assert result.metrics.simulated_time_s == pytest.approx(0.05)
    assert len(result.time) == 6


def test_progress_reports_increasing_simulated_times() -> None:
    seen: list[float] = []
    simulate(near_goal(), duration=0.05, progress=seen.append)
    assert seen == sorted(seen) and seen[-1] == pytest.approx(0.05)


def test_an_invalid_duration_is_refused() -> None:
    with pytest.raises(SimulationConfigError, match="duration"):
        simulate(near_goal(), duration=-1.0)


# ------------------------------------------------------------------------- batched closed loop


def test_at_rest_held_against_gravity_only_the_planner_force_accelerates() -> None:
    # q̇ = 0, I = I_d and an exact nominal model: q̈ = M⁻¹ F_art (the sign convention)
    scenario = near_goal()
    loop = ClosedLoop.from_scenario(scenario)
    row = params.row(loop)
    x = np.zeros(8)
    x[:2] = (0.4, -0.3)
    f = np.array([3.0, -1.0])
    i_d = np.array(control(row.dynamics.controller, x, f[0], f[1])[2:4])
    x[4:6] = x[6:8] = i_d
    out = np.empty((1, 8))
    k_loop.rates(row.dynamics, None, f, np.zeros(1), x[None], out)
    l1, l2 = loop.arm.lengths
    m1, m2 = loop.arm.masses
    c2 = math.cos(x[1])  # point masses at the link ends (Spong et al. §7.4)
    m = np.array([
        [m1 * l1**2 + m2 * (l1**2 + 2 * l1 * l2 * c2 + l2**2), m2 * (l1 * l2 * c2 + l2**2)],
        [m2 * (l1 * l2 * c2 + l2**2), m2 * l2**2],
    ])  # fmt: skip
    np.testing.assert_allclose(out[0, 2:4], np.linalg.solve(m, f), rtol=1e-9)


# ------------------------------------------------------------------------- files and metrics


@pytest.fixture(scope="module")
def tiny_run() -> SimResult:
    moving = {"shape": "disc", "center": (2.0, 0.5), "radius": 0.2, "velocity": (0.1, 0.0)}
    return simulate(near_goal(obstacles=[moving]), duration=0.05)


def test_results_round_trip_through_npz(tiny_run: SimResult, tmp_path: Path) -> None:
    path = tmp_path / "run.npz"
    tiny_run.save_npz(path)
    back = SimResult.load_npz(path)
    for name in (
        "time",
        "q",
        "qd",
        "current",
        "i_d",
        "voltage",
        "f_art",
        "d",
        "e",
        "lyapunov",
        "clearance",
        "obstacles",
        "obstacle_clearance",
    ):
        np.testing.assert_array_equal(getattr(back, name), getattr(tiny_run, name))
    assert (back.status, back.scenario_name, back.message) == (
        tiny_run.status,
        tiny_run.scenario_name,
        tiny_run.message,
    )
    assert back.metrics == tiny_run.metrics


def test_csv_has_a_header_and_one_row_per_sample(tiny_run: SimResult, tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    tiny_run.save_csv(path)
    header = path.read_text().splitlines()[0].split(",")
    assert header == (
        ["t", "q1", "q2", "qdot1", "qdot2", "I1", "I2", "Id1", "Id2", "u1", "u2", "F1", "F2"]
        + ["d1", "d2", "e1", "e2", "V", "clearance", "obs0_x", "obs0_y"]
    )
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    assert table.shape == (len(tiny_run.time), len(header))
    np.testing.assert_allclose(table[:, 1:3], tiny_run.q, rtol=1e-9)
    np.testing.assert_allclose(table[:, 3:5], tiny_run.qd, rtol=1e-9, atol=1e-12)


def test_metrics_are_json_ready(tiny_run: SimResult) -> None:
    data = tiny_run.metrics.to_dict()
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    assert Metrics.from_dict(data) == tiny_run.metrics


def test_time_to_goal_is_the_entry_of_the_first_stretch_long_enough() -> None:
    t = np.arange(10) * 0.5
    inside = np.array([0, 1, 0, 1, 1, 1, 0, 1, 1, 1], dtype=bool)
    assert time_to_goal(t, inside, settle=1.0) == 1.5  # [1.5, 2.5] lasts 1 s; [0.5] does not
    assert time_to_goal(t, inside, settle=2.0) is None
    assert time_to_goal(t, np.zeros(10, dtype=bool), settle=0.0) is None


def test_slowdown_is_the_median_speed_near_a_moving_obstacle_only() -> None:
    n = 6
    qd = np.array([[1.0, 0.0], [0.6, 0.8], [0.3, 0.4], [0.0, 0.1], [2.0, 0.0], [0.0, 0.0]])
    # columns: a moving disc, a static disc (always 0.5 m away: inside the band, but static)
    clearance = np.array([[3.0, 0.5], [0.9, 0.5], [0.5, 0.5], [0.3, 0.5], [0.45, 0.5], [2.0, 0.5]])
    zeros = np.zeros((n, 2))
    result = SimResult(
        time=np.arange(n) * 0.1,
        q=zeros,
        qd=qd,
        current=zeros,
        i_d=zeros,
        voltage=zeros,
        f_art=zeros,
        d=zeros,
        e=zeros,
        lyapunov=np.zeros(n),
        clearance=clearance.min(axis=1),
        obstacles=np.zeros((n, 2, 2)),
        obstacle_clearance=clearance,
        status="timeout",
        metrics=Metrics(False, (0.0, 0.0), None, 0.0, False, None, 0.0, 0.0, 0.0, 0.0, 0, ""),
        scenario_name="synthetic",
    )
    obstacles = [
        Disc(center=(0, 0), radius=0.1, velocity=(0.1, 0.0)),
        Disc(center=(1, 1), radius=0.1),
    ]
    metrics = compute_metrics(result, Scenario(name="x"), obstacles)
    # inside [ζ = 0.4, reaction_distance = 1.8] for the moving disc: samples 1, 2, 4 with
    # speeds 1.0, 0.5, 2.0 (sample 0 at 3.0 m and 5 at 2.0 m are outside, 3 at 0.3 m too close)
    assert metrics.slowdown == pytest.approx(1.0)
    assert compute_metrics(result, Scenario(name="x"), obstacles[1:] * 2).slowdown is None
    assert metrics.min_clearance_m == pytest.approx(0.3)


# ------------------------------------------------------------------------- batches and solvers


def test_a_batch_member_gives_the_bits_it_gives_alone() -> None:
    base = near_goal(simulation={"stop_at_goal": False})
    moved = base.model_copy(
        update={"start": base.start.model_copy(update={"q_deg": (-50.0, 30.0)})}
    )
    x0 = np.concatenate([initial_state(ClosedLoop.from_scenario(s), s) for s in (base, moved)])
    batch = simulate_batch(base, x0, duration=0.15)
    alone = [simulate(base, duration=0.15), simulate(moved, duration=0.15)]
    for together, single in zip(batch, alone, strict=True):  # the same bits, by construction
        np.testing.assert_array_equal(together.q, single.q)
        np.testing.assert_array_equal(together.current, single.current)
        np.testing.assert_array_equal(together.voltage, single.voltage)


def test_a_stopped_member_is_frozen_while_the_others_go_on() -> None:
    obstacle = {"shape": "disc", "center": (0.0, 0.6), "radius": 0.1, "appear_at": 0.05}
    upright = near_goal(start={"q_deg": (90.0, 0.0)}, obstacles=[obstacle])
    elsewhere = upright.model_copy(
        update={"start": upright.start.model_copy(update={"q_deg": (-61.5, 19.5)})}
    )
    x0 = np.concatenate(
        [initial_state(ClosedLoop.from_scenario(s), s) for s in (upright, elsewhere)]
    )
    hit, free = simulate_batch(upright, x0, duration=0.1)
    assert (hit.status, free.status) == ("collision", "timeout")
    assert hit.time[-1] == pytest.approx(0.05) and free.time[-1] == pytest.approx(0.1)


def test_badly_shaped_initial_states_are_refused() -> None:
    with pytest.raises(SimulationConfigError, match=r"shape \(B, 8\), got shape \(2, 6\)"):
        simulate_batch(near_goal(), np.zeros((2, 6)), duration=0.1)


def test_radau5_agrees_with_scipys_radau_on_the_closed_loop() -> None:
    # the oracle: scipy's Radau at rtol 1e-10 on the same (compiled) right-hand side
    from scipy.integrate import solve_ivp

    scenario = near_goal(
        obstacles=[{"shape": "disc", "center": (2.0, 0.5), "radius": 0.2, "velocity": (0.1, 0.0)}],
        simulation={"stop_at_goal": False, "rtol": 1e-8, "atol": 1e-10},
    )
    ours = simulate(scenario, duration=0.3)
    loop = ClosedLoop.from_scenario(scenario)
    row = params.row(loop)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        out = np.empty((1, 8))
        k_loop.rates(row.dynamics, row, np.full(2, np.nan), np.array([t]), y[None], out)
        return out[0]

    ref = solve_ivp(rhs, (0.0, 0.3), initial_state(loop, scenario)[0], method="Radau",
                    t_eval=ours.time, rtol=1e-10, atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(ours.q, ref.y[0:2].T, atol=2e-7)
    np.testing.assert_allclose(ours.current, ref.y[4:6].T, atol=2e-5)


def test_a_planner_sampled_at_1khz_agrees_with_scipys_radau_between_its_samples() -> None:
    # the oracle: scipy's Radau at rtol 1e-10 over each hold, the force read at each sample; ours
    # at the paper's rtol 1e-5, with its restart step, equal splits and reused LU decompositions
    from scipy.integrate import solve_ivp

    from plant.kernels.planner import forces

    paper = load_scenario("paper_case1")
    scenario = paper.model_copy(update={
        "planner": paper.planner.model_copy(update={"rate": 1000.0}),
        "simulation": paper.simulation.model_copy(update={"output_rate": 1000.0}),
    })  # fmt: skip
    ours = simulate(scenario, duration=0.1)
    loop = ClosedLoop.from_scenario(scenario)
    row = params.row(loop)
    x = initial_state(loop, scenario)[0]
    reference = [x.copy()]
    for k in range(100):
        held = np.array(forces(row, x[0], x[1], k * 1e-3)[:2])

        def rhs(t: float, y: np.ndarray, held: np.ndarray = held) -> np.ndarray:
            out = np.empty((1, 8))
            k_loop.rates(row.dynamics, None, held, np.array([t]), y[None], out)
            return out[0]

        x = solve_ivp(rhs, (k * 1e-3, (k + 1) * 1e-3), x, method="Radau", rtol=1e-10,
                      atol=1e-12).y[:, -1]  # fmt: skip
        reference.append(x.copy())
    ref = np.array(reference)
    assert np.abs(np.diff(ref[:, 0])).max() > 1e-4  # the arm moves, the force changes
    np.testing.assert_allclose(ours.q, ref[:, 0:2], atol=5e-9)  # measured 6e-10
    np.testing.assert_allclose(ours.current, ref[:, 4:6], atol=1e-6)  # measured 1.2e-7 (of 2.8 A)


def test_radau5_error_falls_with_the_tolerance() -> None:
    base = near_goal(simulation={"stop_at_goal": False, "rtol": 1e-11, "atol": 1e-13})
    reference = simulate(base, duration=0.3)

    def error(rtol: float) -> float:
        sim = {"stop_at_goal": False, "rtol": rtol, "atol": rtol / 100}
        run = simulate(near_goal(simulation=sim), duration=0.3)
        return float(np.abs(run.q - reference.q).max())

    coarse, fine = error(1e-4), error(1e-7)
    assert fine < coarse / 30.0, (coarse, fine)


# ------------------------------------------------- safety from the integration, not the samples


def test_a_fast_disc_crossing_a_link_between_samples_is_a_collision() -> None:
    # 10 m/s across link 1, recorded at 1 Hz: the samples at t = 0 and 1 s both miss it
    disc = {"shape": "disc", "center": (3.0, -0.5), "radius": 0.15, "velocity": (-10.0, 0.0)}
    result = simulate(
        near_goal(obstacles=[disc], simulation={"duration": 2.0, "output_rate": 1.0}), duration=2.0
    )
    assert result.status == "collision", result.message
    assert result.metrics.collided and result.metrics.min_clearance_m <= 0.0
    assert result.message.startswith("collision at t = 0.2")
    assert result.time[-1] == pytest.approx(float(result.message.split()[4]), abs=1e-4)


def test_a_disc_that_passes_between_two_integrator_steps_is_caught_by_the_swept_test() -> None:
    # 1000 m/s, appearing late: the solver's steps are long, the disc crosses the arm inside one
    disc = {
        "shape": "disc", "center": (3.0, -0.5), "radius": 0.15, "velocity": (-1000.0, 0.0),
        "appear_at": 6.0,
    }  # fmt: skip
    scenario = near_goal(
        controller={"eps1": 2.0, "kind": "attraction_only"},  # the planner ignores it
        obstacles=[disc],
        simulation={"duration": 12.0, "stop_at_goal": False},
    )
    result = simulate(scenario)
    assert result.status == "collision", result.message
    contact = float(result.message.split()[4])
    assert 6.0 < contact < 6.004  # the disc is over the arm for about 0.3 ms around 6.0027 s


def test_the_safety_metrics_do_not_depend_on_the_output_rate() -> None:
    paper = load_scenario("paper_case1")

    def at(rate: float) -> Metrics:
        sim = paper.simulation.model_copy(update={"output_rate": rate})
        return simulate(paper.model_copy(update={"simulation": sim})).metrics

    dense, sparse = at(100.0), at(0.5)
    assert sparse.min_clearance_m == pytest.approx(dense.min_clearance_m, abs=1e-4)
    # the extrema are read at the integrator's step ends, placed by the output times too
    assert sparse.peak_voltage_V == pytest.approx(dense.peak_voltage_V, rel=1e-4)
    assert sparse.peak_current_A == pytest.approx(dense.peak_current_A, rel=1e-4)
    assert not sparse.collided and not dense.collided


def test_a_planner_without_a_table_runs_between_kernel_calls_and_gives_the_same_run() -> None:
    import fuzzyrled
    from plant.planner import FuzzyPlanner
    from plant.simulate import simulate_members

    ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))

    class StandIn:  # the same controller, but not one the kernels can read a table from
        inputs, outputs = ctl.inputs, ctl.outputs

        def __call__(self, inputs: Any) -> Any:
            return ctl(inputs)

    scenario = near_goal(
        planner={"rate": 100.0},
        obstacles=[{"shape": "disc", "center": (2.0, 0.5), "radius": 0.2}],
        simulation={"stop_at_goal": False},
    )
    stand_in = StandIn()
    python = FuzzyPlanner(controllers=(stand_in, stand_in), f_max=scenario.planner.f_max)
    assert python.table(0) is None
    [outside] = simulate_members([scenario], duration=0.3, planner=python)
    inside = simulate(scenario, duration=0.3)
    np.testing.assert_allclose(outside.q, inside.q, atol=1e-12)
    np.testing.assert_allclose(outside.f_art, inside.f_art, atol=1e-9)
    without_rate = near_goal(planner={"rate": None})
    with pytest.raises(SimulationConfigError, match="needs planner.rate"):
        simulate_members([without_rate], duration=0.1, planner=python)


def test_a_record_too_long_for_memory_is_refused_before_the_run_naming_the_count() -> None:
    with pytest.raises(SimulationConfigError, match=r"would record 1,000,000,002 samples; at most"):
        simulate(near_goal(), duration=1e7)
    fast = near_goal(simulation={"output_rate": 1e9})
    with pytest.raises(SimulationConfigError, match="lower the duration or simulation.output_rate"):
        simulate(fast, duration=1.0)


def test_a_fast_digital_controller_records_only_its_outputs() -> None:
    # 100 kHz for 0.05 s: 5,000 controller samples, 6 recorded outputs at 100 Hz
    scenario = Scenario.model_validate(
        {"name": "x", "controller": {"kp": (0.5, 0.5), "rho1": (0.0, 0.0), "rho2": 0.0,
                                     "rate": 100000.0}}  # fmt: skip
    )
    result = simulate(scenario, duration=0.05)
    assert len(result.time) == 6 and result.status == "timeout"
