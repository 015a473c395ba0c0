"""The paper's claims as the simulator now makes them (issue 13): each built-in reaches its goal,
the planner's distance does not jump between sides, the actuators saturate visibly, a run that
rests short of its goal says where and why, a parked obstacle parks, and the settings a
scenario holds either act or are refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

import fuzzyrled
from plant.bounds import mechanical_bound, planner_contradictions, robust_bound_warnings
from plant.loop import SimulationConfigError
from plant.obstacles import Disc
from plant.scenario import Scenario, builtin_scenarios, load_scenario
from plant.sensing import sense
from plant.simulate import simulate


def _with(scenario: Scenario, section: str, **values: object) -> Scenario:
    part = getattr(scenario, section).model_copy(update=values)
    return scenario.model_copy(update={section: part})


@pytest.mark.parametrize("name", builtin_scenarios())
def test_every_builtin_reaches_its_goal_within_a_degree_without_collision(name: str) -> None:
    result = simulate(load_scenario(name))
    m = result.metrics
    assert m.status == "goal", result.message
    assert not m.collided and m.min_clearance_m > 0.3
    assert max(abs(e) for e in m.final_error_deg) < 1.0
    assert m.saturated_s == 0.0  # the built-ins stay inside the amplifiers' limits


def test_the_paper_case_slows_down_for_the_moving_disc() -> None:
    # near the disc the arm moves at a fraction of the free run's speed at the same progress
    m = simulate(load_scenario("paper_case1")).metrics
    assert m.slowdown_ratio is not None and m.slowdown_ratio < 0.6


def test_the_planner_distance_is_continuous_as_an_obstacle_passes_between_the_links() -> None:
    # a disc inside the elbow's angle is on the left of link 1 and the right of link 2 for
    # joint 1: the old reading (the nearer pair's side) flipped sign at a finite distance
    arm = load_scenario("paper_case1").build_arm()
    disc = [Disc(center=(0.9, 1.3), radius=0.15)]
    q1 = np.linspace(0.2, 1.2, 4001)
    q = np.stack([q1, np.full_like(q1, 1.6)], axis=-1)
    reading = sense(arm, q, disc, np.zeros_like(q1))
    apart = np.minimum(reading.clearance[:-1], reading.clearance[1:]) > 0.05  # not in contact
    d = reading.d[:, 0]
    step = np.abs(np.diff(d))[apart]
    # a change of sign only between the far terms' cores (|d| >= 1.8), whose columns agree
    far = (np.minimum(np.abs(d[:-1]), np.abs(d[1:])) >= 1.8)[apart]
    assert step[~far].max() < 0.05
    assert d.min() < -1.0 and d.max() > 1.0  # it is read on both sides, at distances that act
    # so the planner's force moves by little per step, whatever the error
    planner = load_scenario("paper_case1").build_planner()
    for e in (-0.5, 0.0, 0.01, 0.5):
        f = planner(np.stack([d, d], axis=-1), np.full((len(d), 2), e))[:, 0]
        assert np.abs(np.diff(f))[apart].max() < 0.01 * planner.f_max[0]


def test_both_sides_equally_near_read_as_nothing_to_avoid() -> None:
    from plant.kernels.sonar import balanced

    assert balanced(0.5, math.inf, 2.8) == -0.5  # one side only: the distance itself
    assert balanced(math.inf, 0.5, 2.8) == 0.5
    assert balanced(0.5, 0.5, 2.8) == 2.8  # balanced: the far reading
    assert 0.5 < -balanced(0.5, 1.0, 2.8) < 2.8
    assert balanced(math.inf, math.inf, 2.8) == 2.8


def test_a_saturated_amplifier_is_timed() -> None:
    scenario = _with(load_scenario("no_obstacle"), "motors", voltage_limit=8.0)
    m = simulate(scenario, duration=3.0).metrics
    assert m.peak_voltage_V == pytest.approx(8.0)
    assert 0.0 < m.saturated_s <= 3.0


def test_a_run_at_rest_short_of_its_goal_ends_stalled_with_where_and_why() -> None:
    # a box the planner's close terms will not pass, right on the way
    tree = load_scenario("no_obstacle").model_dump()
    tree["obstacles"] = [{"shape": "box", "center": [1.7, 0.0], "size": [0.6, 3.0]}]
    scenario = Scenario.model_validate(tree)
    result = simulate(scenario, duration=25.0)
    assert result.status == "stalled", result.message
    assert "short of the goal" in result.message and "F_art" in result.message
    assert "least clearance" in result.message
    assert not result.metrics.collided


def test_a_parked_obstacle_stops_where_it_parks() -> None:
    from plant.analysis import obstacle_positions

    disc = Disc(center=(0.0, 0.0), radius=0.1, velocity=(1.0, 0.0), stop_at=2.0)
    assert obstacle_positions([disc], [1.0, 2.0, 5.0])[:, 0, 0].tolist() == [1.0, 2.0, 2.0]
    with pytest.raises(ValueError, match="stop_at"):
        Scenario(name="x", obstacles=[
            {"shape": "disc", "center": [1, 1], "radius": 0.1, "appear_at": 3.0, "stop_at": 1.0}
        ])  # fmt: skip


def test_rho1_below_the_declared_uncertainty_is_named() -> None:
    base = load_scenario("paper_case1")
    assert robust_bound_warnings([base]) == []
    low = _with(base, "controller", rho1=(10.0, 10.0))
    heavy = _with(low, "arm", payload=2.0)
    messages = robust_bound_warnings([low, heavy])
    assert [m.split(" ")[0] for m in messages] == ["controller.rho1[0]", "controller.rho1[1]"]
    # the bound is the textbook gravity error at the worst pose plus friction and tau_d
    bound = mechanical_bound([heavy])
    g = heavy.arm.g
    extra = heavy.arm.payload - heavy.nominal.payload  # masses 5 % high in the nominal model
    m1, m2 = heavy.arm.masses
    dm1, dm2 = 0.05 * m1, 0.05 * m2
    l1, l2 = heavy.arm.lengths
    expected = g * ((dm1 + dm2 + extra) * l1 + (dm2 + extra) * l2)
    assert bound.gravity[0] == pytest.approx(expected, rel=1e-9)
    assert f"{bound.total[0]:.1f} N m" in messages[0]


def test_a_scenario_that_contradicts_its_ruleset_is_refused() -> None:
    base = load_scenario("paper_case1")
    rules = fuzzyrled.load(base.ruleset_path())
    assert planner_contradictions(base, rules) == []
    with pytest.raises(SimulationConfigError, match="planner.zeta = 0.5 m"):
        _with(base, "planner", zeta=0.5).build_planner()
    with pytest.raises(SimulationConfigError, match="planner.sonar_range = 2 m"):
        _with(base, "planner", sonar_range=2.0).build_planner()


def test_the_coupling_term_is_off_by_default_as_in_eq_23() -> None:
    assert Scenario(name="x").controller.coupling is False
    for name in builtin_scenarios():
        assert load_scenario(name).controller.coupling is False
