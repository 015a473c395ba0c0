"""The per-member Rosenbrock stepper (plant.integrate) and the runs built on it."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from plant.integrate import RODAS4, MemberRosenbrock, StackedRadau
from plant.scenario import Scenario
from plant.simulate import ClosedLoop, initial_state, simulate, simulate_batch

# ------------------------------------------------------------------------- the stepper


def _run(ros: MemberRosenbrock, t_end: float) -> None:
    bound = np.full(ros.batch, t_end)
    while (ros.t < t_end).any():
        ros.step(bound, ros.t < t_end)


def test_rodas4_coefficients_satisfy_the_order_conditions_up_to_order_three() -> None:
    # Hairer & Wanner IV.7, with beta_ij = a_ij + gamma_ij: sum m = 1, sum m_j beta_j = 1/2 - gamma
    tab = RODAS4
    gamma_matrix = tab.c * 0.0  # recover gamma_ij from c_ij: c = diag(1/gamma) - inv(Gamma)
    del gamma_matrix
    gam = tab.gamma[0]
    inv_g = np.eye(6) / gam - tab.c  # Sandu: C = diag(1/gamma) - Gamma^-1
    g = np.linalg.inv(inv_g)  # the full Gamma matrix (lower triangular, diagonal gamma)
    b = g.T @ tab.m  # the classical weights: y1 = y0 + sum b_j k_j(classic)
    alpha_matrix = tab.a @ g  # classical alpha_ij = sum a_ik gamma_kj
    beta = alpha_matrix + g
    np.testing.assert_allclose(np.diag(g), gam, atol=1e-12)
    assert b.sum() == pytest.approx(1.0, abs=1e-9)
    assert b @ beta.sum(axis=1) == pytest.approx(0.5, abs=1e-9)
    assert b @ alpha_matrix.sum(axis=1) ** 2 == pytest.approx(1 / 3, abs=1e-9)
    assert b @ beta @ beta.sum(axis=1) == pytest.approx(1 / 6, abs=1e-9)
    np.testing.assert_allclose(alpha_matrix.sum(axis=1), tab.alpha, atol=1e-9)


def test_one_step_has_local_error_of_fifth_order_on_a_linear_system() -> None:
    a = np.array([[-0.5, 2.0], [-2.0, -0.5]])

    def fun(t: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.einsum("ij,...j->...i", a, y)

    errors = []
    for h in (0.2, 0.1, 0.05):
        ros = MemberRosenbrock(fun, 0.0, np.array([[1.0, 0.0]]), rtol=1e10, atol=1e10,
                               first_step=1.0)  # fmt: skip
        ros.step(np.array([h]), np.array([True]))
        errors.append(np.abs(ros.y[0] - expm(a * h) @ [1.0, 0.0]).max())
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(ratios > 2**4.6) and np.all(ratios < 2**5.4)


def test_a_very_stiff_prothero_robinson_problem_is_followed_to_the_tolerance() -> None:
    lam = -1e6

    def fun(t: np.ndarray, y: np.ndarray) -> np.ndarray:
        return lam * (y - np.sin(t)[..., None]) + np.cos(t)[..., None]

    ros = MemberRosenbrock(fun, 0.0, np.zeros((1, 1)), rtol=1e-6, atol=1e-9)
    _run(ros, 2.0)
    assert abs(ros.y[0, 0] - np.sin(2.0)) < 1e-6
    assert ros.steps[0] < 200  # the stiff mode does not limit the step


def test_a_stiff_nonlinear_problem_agrees_with_scipy_radau() -> None:
    mu = 100.0

    def vdp(y: np.ndarray) -> np.ndarray:
        return np.stack([y[..., 1], mu * ((1 - y[..., 0] ** 2) * y[..., 1]) - y[..., 0]], axis=-1)

    ros = MemberRosenbrock(lambda t, y: vdp(y), 0.0, np.array([[2.0, 0.0]]), rtol=1e-8,
                           atol=1e-10)  # fmt: skip
    _run(ros, 50.0)
    ref = solve_ivp(lambda t, y: vdp(y), (0, 50.0), [2.0, 0.0], method="Radau", rtol=1e-11,
                    atol=1e-13)  # fmt: skip
    assert abs(ros.y[0, 0] - ref.y[0, -1]) < 1e-5


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-1e4, -0.1), min_size=2, max_size=4))
def test_each_member_takes_the_steps_it_would_take_alone(rates: list[float]) -> None:
    lam = np.array(rates)

    def make(lams: np.ndarray) -> MemberRosenbrock:
        def fun(t: np.ndarray, y: np.ndarray) -> np.ndarray:
            return lams[:, None] * (y - np.cos(t)[..., None])

        return MemberRosenbrock(fun, 0.0, np.ones((len(lams), 1)), rtol=1e-6, atol=1e-9)

    together = make(lam)
    _run(together, 0.5)
    for b in range(len(lam)):
        alone = make(lam[b : b + 1])
        _run(alone, 0.5)
        assert together.steps[b] == alone.steps[0]
        assert together.y[b, 0] == alone.y[0, 0]


def test_a_member_whose_derivative_is_nan_stalls_without_stopping_the_others() -> None:
    def fun(t: np.ndarray, y: np.ndarray) -> np.ndarray:
        out = -y.copy()
        out[..., 1, :] = np.nan
        return out

    ros = MemberRosenbrock(fun, 0.0, np.ones((2, 1)), rtol=1e-6, atol=1e-9)
    bound = np.ones(2)
    for _ in range(400):
        active = (ros.t < 1.0) & ~ros.stalled
        if not active.any():
            break
        ros.step(bound, active)
    assert ros.stalled.tolist() == [False, True]
    assert ros.y[0, 0] == pytest.approx(np.exp(-1.0), abs=1e-6)


def test_interpolation_is_exact_for_a_cubic_solution() -> None:
    def fun(t: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.broadcast_to(3 * t[..., None] ** 2, y.shape).copy()

    ros = MemberRosenbrock(fun, 0.0, np.zeros((1, 1)), rtol=1e10, atol=1e10, first_step=1.0)
    ros.step(np.array([1.0]), np.array([True]))
    mid = ros.interpolate(np.array([0]), np.array([0.5]))
    assert mid[0, 0] == pytest.approx(0.125, abs=1e-9)


# ------------------------------------------------------------------------- closed-loop runs


def near_goal(**sections: Any) -> Scenario:
    base: dict[str, Any] = {
        "name": "near_goal",
        "start": {"q_deg": (-61.5, 19.5)},
        "controller": {"eps1": 2.0},
        "simulation": {"duration": 8.0, "stop_at_goal": False},
    }
    base.update(sections)
    return Scenario.model_validate(base)


def _moved(s: Scenario, q_deg: tuple[float, float]) -> Scenario:
    return s.model_copy(update={"start": s.start.model_copy(update={"q_deg": q_deg})})


def _states(scenarios: list[Scenario]) -> np.ndarray:
    return np.concatenate([initial_state(ClosedLoop.from_scenario(s), s) for s in scenarios])


def test_rodas4_runs_agree_with_bdf() -> None:
    base = near_goal(simulation={"method": "BDF", "stop_at_goal": False})
    rodas = simulate(near_goal(simulation={"method": "RODAS4", "stop_at_goal": False}),
                     duration=0.3)  # fmt: skip
    bdf = simulate(base, duration=0.3)
    np.testing.assert_allclose(rodas.q, bdf.q, atol=1e-5)
    np.testing.assert_allclose(rodas.current, bdf.current, atol=1e-3)


def test_a_batch_member_gets_exactly_its_separate_rodas4_result() -> None:
    base = near_goal(simulation={"method": "RODAS4", "stop_at_goal": False})
    members = [base, _moved(base, (-50.0, 30.0)), _moved(base, (-70.0, 5.0))]
    batch = simulate_batch(base, _states(members), duration=0.2)
    for together, scenario in zip(batch, members, strict=True):
        alone = simulate(scenario, duration=0.2)
        np.testing.assert_array_equal(together.q, alone.q)
        np.testing.assert_array_equal(together.voltage, alone.voltage)
        assert together.status == alone.status


def test_batches_default_to_per_member_steps_and_can_share_one() -> None:
    base = near_goal()
    members = [base, _moved(base, (-50.0, 30.0))]
    own = simulate_batch(base, _states(members), duration=0.15)
    shared = simulate_batch(
        near_goal(simulation={"batch_method": "method", "stop_at_goal": False}),
        _states(members),
        duration=0.15,
    )
    for a, b in zip(own, shared, strict=True):
        np.testing.assert_allclose(a.q, b.q, atol=1e-5)
    assert own[0].metrics.rhs_calls != shared[0].metrics.rhs_calls


def test_a_member_that_collides_stops_while_the_others_go_on_per_member() -> None:
    obstacle = {"shape": "disc", "center": (0.0, 0.6), "radius": 0.1, "appear_at": 0.05}
    upright = near_goal(start={"q_deg": (90.0, 0.0)}, obstacles=[obstacle])
    members = [upright, _moved(upright, (-61.5, 19.5))]
    hit, free = simulate_batch(upright, _states(members), duration=0.1)
    assert (hit.status, free.status) == ("collision", "timeout")
    assert hit.time[-1] == pytest.approx(0.05) and free.time[-1] == pytest.approx(0.1)
    alone = simulate(_moved(upright, (-61.5, 19.5)).model_copy(
        update={"simulation": upright.simulation.model_copy(update={"method": "RODAS4"})}
    ), duration=0.1)  # fmt: skip
    np.testing.assert_array_equal(free.q, alone.q)


def test_a_sampled_planner_on_per_member_steps_matches_the_restarted_solver() -> None:
    sim = {"output_rate": 1000.0, "stop_at_goal": False}
    sampled = near_goal(planner={"rate": 100.0}, simulation=sim)
    members = [sampled, _moved(sampled, (-50.0, 30.0))]
    own = simulate_batch(sampled, _states(members), duration=0.05)
    shared = simulate_batch(
        near_goal(planner={"rate": 100.0}, simulation={**sim, "batch_method": "method"}),
        _states(members),
        duration=0.05,
    )
    # (the restarted solver shows the previous force at the very last sample, t = 0.05 s, which is
    # a planner instant too; per-member runs show the fresh one there as at every other instant)
    for a, b in zip(own, shared, strict=True):
        np.testing.assert_allclose(a.f_art[:-1], b.f_art[:-1], atol=1e-6)
        np.testing.assert_allclose(a.q, b.q, atol=1e-6)
    # the force is held between planner samples and changes at them
    assert np.all(own[0].f_art[1:10] == own[0].f_art[0])
    assert np.all(own[0].f_art[10] != own[0].f_art[9])


# ------------------------------------------------------------------------- stacked Radau IIA


def _radau_run(fun: Any, y0: np.ndarray, t_end: float, **tol: float) -> StackedRadau:
    solver = StackedRadau(fun, 0.0, y0, t_end, **tol)
    while solver.status == "running":
        solver.step()
    assert solver.status == "finished", solver.message
    return solver


def test_stacked_radau_agrees_with_scipy_radau_on_a_stiff_van_der_pol() -> None:
    mu = 100.0

    def vdp(y: np.ndarray) -> np.ndarray:
        return np.stack([y[..., 1], mu * ((1 - y[..., 0] ** 2) * y[..., 1]) - y[..., 0]], axis=-1)

    ours = _radau_run(lambda t, y: vdp(y), np.array([[2.0, 0.0]]), 50.0, rtol=1e-8, atol=1e-10)
    ref = solve_ivp(lambda t, y: vdp(y), (0, 50.0), [2.0, 0.0], method="Radau", rtol=1e-11,
                    atol=1e-13)  # fmt: skip
    assert abs(ours.y[0] - ref.y[0, -1]) < 1e-5
    scipy_run = solve_ivp(lambda t, y: vdp(y), (0, 50.0), [2.0, 0.0], method="Radau", rtol=1e-8,
                          atol=1e-10)  # fmt: skip
    assert ours.calls < scipy_run.nfev / 2  # three stages per call


def test_stacked_radau_error_falls_with_the_tolerance_and_dense_output_follows() -> None:
    a = np.array([[-0.5, 20.0], [-20.0, -0.5]])

    def fun(t: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.einsum("ij,...j->...i", a, y)

    errors = []
    for rtol in (1e-4, 1e-6, 1e-8):
        s = _radau_run(fun, np.array([[1.0, 0.0]]), 2.0, rtol=rtol, atol=rtol * 1e-2)
        errors.append(np.abs(s.y - expm(a * 2.0) @ [1.0, 0.0]).max())
        t_mid = s.t - 0.5 * s.step_size
        dense = s.dense_output()(t_mid)
        assert np.abs(dense - expm(a * t_mid) @ [1.0, 0.0]).max() < 50 * rtol
    assert errors[0] > 10 * errors[1] > 100 * errors[2]
    assert errors[2] < 1e-7


def test_stacked_radau_closed_loop_agrees_with_bdf_in_fewer_calls() -> None:
    radau = simulate(near_goal(simulation={"method": "RADAU5", "stop_at_goal": False}),
                     duration=0.3)  # fmt: skip
    bdf = simulate(near_goal(simulation={"method": "BDF", "stop_at_goal": False}), duration=0.3)
    np.testing.assert_allclose(radau.q, bdf.q, atol=1e-5)
    np.testing.assert_allclose(radau.current, bdf.current, atol=1e-3)
    assert radau.metrics.rhs_calls < bdf.metrics.rhs_calls


def test_a_member_that_blows_up_diverges_alone_and_the_other_is_untouched(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    base = near_goal(simulation={"method": "RODAS4", "stop_at_goal": False})
    members = [base, _moved(base, (-50.0, 30.0))]
    states = _states(members)
    monkeypatch.setenv("FUZZYRLED_JIT", "0")  # the patch lives on the numpy path
    alone = simulate(base, duration=0.5)
    original = ClosedLoop.plant_rate

    def unstable(self: ClosedLoop, t: Any, y: np.ndarray, voltage: np.ndarray) -> np.ndarray:
        out = original(self, t, y, voltage)
        if y.shape[-2] == 2:  # the batch: violent negative damping of member 1 only
            out[..., 1, 2:4] += 5000.0 * y[..., 1, 2:4] + 1.0
        return out

    monkeypatch.setattr(ClosedLoop, "plant_rate", unstable)
    good, bad = simulate_batch(base, states, duration=0.5)
    assert (good.status, bad.status) == ("timeout", "diverged")
    assert bad.message.startswith("diverged at t = ") and bad.time[-1] < 0.5
    assert all(np.all(np.isfinite(s)) for s in (bad.q, bad.qd, bad.current, bad.voltage))
    np.testing.assert_array_equal(good.q, alone.q)
