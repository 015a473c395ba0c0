"""Baselines beside the paper's controller (potential field, attraction only, torque only) and
the Lyapunov evidence of the robust controller."""

from __future__ import annotations

from typing import Any

import numpy as np
import oracles
import pydantic
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from plant import params
from plant.analysis import clearances
from plant.arm import TwoLinkArm
from plant.baselines import PotentialField, torque_only_control
from plant.kernels.planner import forces
from plant.loop import ClosedLoop, initial_state
from plant.motor import Motors
from plant.obstacles import Box, Disc, Obstacle, Segment
from plant.robust import NominalModel, RobustGains, control
from plant.scenario import Scenario
from plant.simulate import simulate

ARM = TwoLinkArm()  # l = (1.2, 1.1) m


def field(**overrides: Any) -> PotentialField:
    params: dict[str, Any] = {
        "k_att": (60.0, 25.0),
        "k_rep": 1.0,
        "influence": 0.5,
        "f_max": (1e6, 1e6),
        "half_width": 0.02,
    } | overrides
    return PotentialField(**params)


# -------------------------------------------------------------------------- potential field


def test_repulsion_of_a_disc_above_link_1_is_khatibs_force_through_the_point_jacobian() -> None:
    # Arm along +x; a disc of radius 0.1 centred 0.5 m above x = 0.6: the closest point of
    # link 1 is (0.6, 0), clearance ρ = 0.5 − 0.1 − 0.02 = 0.38 m. That point moves with q1 at
    # J_c = (0, 0.6) m/rad and not with q2; the unit normal from the disc to it is (0, −1), so
    # ∇ρ = (−0.6, 0). Link 2 is 0.66 m away, beyond ρ_0 = 0.5 m.
    rock = Disc(center=(0.6, 0.5), radius=0.1)
    force = field().force(ARM, [0.0, 0.0], [0.0, 0.0], [rock], 0.0)
    rho, rho0 = 0.38, 0.5
    expected = 1.0 * (1 / rho - 1 / rho0) / rho**2 * np.array([-0.6, 0.0])
    np.testing.assert_allclose(force, expected, rtol=1e-6, atol=1e-6)
    assert force[0] < 0.0  # turning clockwise moves link 1 away from the disc


def test_attraction_is_the_gradient_of_a_quadratic_potential_in_joint_space() -> None:
    f = field().force(ARM, [[0.5, -0.2], [-1.0, 0.3]], [0.2, 0.1], [], 0.0)
    np.testing.assert_allclose(f, [[-18.0, 7.5], [72.0, -5.0]])


@settings(max_examples=40, deadline=None)
@given(q1=st.floats(-1.2, 0.2), q2=st.floats(-0.8, 0.8))
def test_the_force_is_minus_the_gradient_of_the_potential(q1: float, q2: float) -> None:
    obstacles: list[Obstacle] = [
        Disc(center=(1.3, -0.9), radius=0.15),
        Segment(start=(0.2, -1.6), end=(0.9, -1.8), thickness=0.05),
        Box(center=(2.0, 0.4), size=(0.3, 0.2), angle=0.3),
    ]
    pf = field(k_rep=0.5, influence=1.0)
    q, goal = np.array([q1, q2]), np.array([-1.28, 0.2])
    assume(clearances(ARM, q, obstacles, 0.0).min() > 0.02)  # U is floored in contact
    h = 1e-6

    def u(at: np.ndarray) -> float:  # Khatib's potential of the exact clearances
        rho = clearances(ARM, at, obstacles, 0.0, half_width=pf.half_width).ravel()
        return oracles.khatib_potential(np.asarray(pf.k_att), pf.k_rep, pf.influence, at, goal, rho)

    grad = [(u(q + e) - u(q - e)) / (2 * h) for e in (np.array([h, 0.0]), np.array([0.0, h]))]
    force = pf.force(ARM, q, goal, obstacles, 0.0)
    np.testing.assert_allclose(force, -np.array(grad), rtol=1e-4, atol=1e-3)


def test_far_and_not_yet_appeared_obstacles_do_not_push() -> None:
    far = Disc(center=(0.6, 2.0), radius=0.1)
    later = Disc(center=(0.6, 0.3), radius=0.1, appear_at=5.0)
    f = field().force(ARM, [0.0, 0.0], [0.0, 0.0], [far, later], 1.0)
    np.testing.assert_array_equal(f, [0.0, 0.0])
    assert np.all(np.isfinite(f))


def test_the_force_is_clipped_to_the_planners_budget_even_in_contact() -> None:
    touching = Disc(center=(0.6, 0.05), radius=0.1)  # overlaps link 1
    pf = field(f_max=(150.0, 60.0))
    f = pf.force(ARM, [[0.0, 0.0], [3.0, 0.0]], [0.0, 0.0], [touching], 0.0)
    assert np.all(np.isfinite(f)) and np.all(np.abs(f) <= [150.0, 60.0])
    assert f[0, 0] == -150.0  # the disc's centre is above link 1: pushed clockwise, saturated


def test_bad_potential_gains_are_refused() -> None:
    with pytest.raises(ValueError, match="k_rep: expected positive numbers"):
        field(k_rep=0.0)
    with pytest.raises(ValueError, match="f_max: expected two numbers"):
        field(f_max=(1.0,))


# ------------------------------------------------------------------- the other two baselines


def test_attraction_only_ignores_the_obstacles() -> None:
    rock = {"shape": "disc", "center": (0.6, 0.3), "radius": 0.1}

    def planner_forces(scenario: Scenario) -> np.ndarray:
        row = params.row(ClosedLoop.from_scenario(scenario))
        q = [(0.0, 0.0), (0.3, -0.2), (-1.0, 0.5)]
        return np.array([forces(row, q1, q2, 0.0)[:2] for q1, q2 in q])

    blind = planner_forces(
        Scenario(name="a", controller={"kind": "attraction_only"}, obstacles=[rock])
    )
    free = planner_forces(Scenario(name="b"))
    np.testing.assert_array_equal(blind, free)
    assert not np.array_equal(planner_forces(Scenario(name="c", obstacles=[rock])), free)


def test_torque_only_applies_the_static_armature_voltage_without_current_feedback() -> None:
    nominal = NominalModel.from_plant(ARM, Motors(), resistance=1.1, ke=1.05)
    gains = RobustGains()
    rng = np.random.default_rng(0)
    q, qd, z, f = (rng.normal(0, 0.5, (4, 2)) for _ in range(4))
    outs = [
        torque_only_control(q, qd, current, z, f, nominal=nominal, gains=gains)
        for current in (np.zeros((4, 2)), rng.normal(0, 3, (4, 2)))
    ]
    paper = control(q, qd, np.zeros((4, 2)), z, f, nominal=nominal, gains=gains)
    np.testing.assert_allclose(outs[0].i_d, paper.i_d)  # the same desired current
    expected = 1.6 * 1.1 * paper.i_d + nominal.motors.emf_constant * qd  # R̂ I_d + N K̂_e q̇
    np.testing.assert_allclose(outs[0].voltage, expected)
    np.testing.assert_array_equal(outs[1].voltage, outs[0].voltage)  # no η feedback
    assert not np.allclose(paper.voltage, expected)


def test_the_controller_kind_is_chosen_in_the_scenario() -> None:
    apf = ClosedLoop.from_scenario(
        Scenario(name="x", controller={"kind": "apf", "apf": {"k_rep": 3.0}})
    )
    assert apf.kind == "apf" and apf.potential is not None and apf.potential.k_rep == 3.0
    assert apf.potential.f_max == (150.0, 60.0)
    assert ClosedLoop.from_scenario(Scenario(name="y")).kind == "paper"
    with pytest.raises(pydantic.ValidationError, match="'paper', 'attraction_only', 'apf'"):
        Scenario(name="z", controller={"kind": "pid"})


@pytest.fixture(scope="module")
def disc_on_the_way() -> dict[str, Scenario]:
    """The arm swings from (−30°, 10°) towards the paper's goal; a static disc stands in the way."""
    return {
        kind: Scenario.model_validate(
            {
                "name": kind,
                "start": {"q_deg": (-30.0, 10.0)},
                "controller": {"kind": kind, "eps1": 2.0},
                "obstacles": [{"shape": "disc", "center": (1.5, -1.3), "radius": 0.15}],
            }
        )
        for kind in ("paper", "attraction_only", "apf", "torque_only")
    }


def test_without_avoidance_the_arm_hits_a_disc_the_papers_controller_keeps_clear_of(
    disc_on_the_way: dict[str, Scenario],
) -> None:
    blind = simulate(disc_on_the_way["attraction_only"], duration=1.0)
    assert blind.status == "collision" and blind.time[-1] < 1.0
    for kind in ("paper", "apf", "torque_only"):
        run = simulate(disc_on_the_way[kind], duration=1.0)
        assert run.status == "timeout", kind
        assert run.metrics.min_clearance_m > 0.25, kind  # started 0.33 m away, turned away


# ---------------------------------------------------------------------- Lyapunov evidence


def free_swing(eps: float) -> Scenario:
    """F_art = 0 (f_max = 0), no obstacles, a moving start; uncertainty inside ρ."""
    return Scenario.model_validate(
        {
            "name": f"eps{eps}",
            "start": {"q_deg": (30.0, 20.0), "qd": (1.0, -1.0)},
            "arm": {"payload": 0.2},
            "nominal": {"mass_scale": 0.95, "resistance_scale": 1.1, "inductance_scale": 0.9},
            "controller": {"eps1": eps, "eps2": eps},
            "planner": {"f_max": (0.0, 0.0)},
            "disturbances": {
                "torque_amplitude": (1.0, 0.5),
                "torque_frequency": (1.0, 1.5),
                "voltage_amplitude": (0.5, 0.5),
                "voltage_frequency": (2.0, 3.0),
            },
            "simulation": {"duration": 3.0, "stop_at_goal": False},
        }
    )


def test_v_decays_into_a_ball_that_shrinks_with_epsilon() -> None:
    bounds = {}
    for eps in (2.0, 0.2):
        run = simulate(free_swing(eps))
        assert np.all(run.f_art == 0.0)
        v0 = run.lyapunov[0]
        late = run.lyapunov[run.time >= 1.5]  # the ultimate bound: sup V after the transient
        bounds[eps] = float(late.max())
        assert bounds[eps] < 0.05 * v0, eps  # decayed from ½ q̇ᵀ M q̇ ≈ 2.4 J
    assert bounds[0.2] < 0.5 * bounds[2.0]


def test_the_initial_v_is_the_kinetic_energy_of_the_start() -> None:
    scenario = free_swing(2.0)
    loop = ClosedLoop.from_scenario(scenario)
    x0 = initial_state(loop, scenario)
    run = simulate(scenario, duration=0.01)
    expected = loop.arm.kinetic_energy(x0[0, 0:2], x0[0, 2:4])
    assert run.lyapunov[0] == pytest.approx(float(expected), rel=1e-9)
