"""Scenario model: built-ins, the paper's numbers, located errors, plant objects."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pydantic
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzyrled.errors import FuzzyError, RulesetError
from plant.obstacles import Box, Disc, Segment
from plant.scenario import Scenario, builtin_scenarios, load_scenario, scenario_path

BUILTINS = [
    "paper_case1", "paper_combined", "appearing", "crossing", "no_obstacle", "parked_near_goal",
    "static_near", "static_only", "two_moving",
]  # fmt: skip


def write(tmp_path: Path, text: str, name: str = "case.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_builtin_scenarios_are_listed_with_the_paper_case_first() -> None:
    assert builtin_scenarios() == BUILTINS


@pytest.mark.parametrize("name", BUILTINS)
def test_every_builtin_loads_and_builds_its_plant(name: str) -> None:
    scenario = load_scenario(name)
    assert scenario.name == name
    assert scenario.source == scenario_path(name).resolve()
    arm = scenario.build_arm()
    assert sum(arm.lengths) == pytest.approx(2.3)  # paper: l1 + l2 = 2.3 m
    scenario.build_motors()
    scenario.build_nominal()
    scenario.build_gains()
    assert len(scenario.build_obstacles()) == len(scenario.obstacles)
    assert scenario.build_planner().shared


def test_paper_case_carries_the_papers_numbers() -> None:
    s = load_scenario("paper_case1")
    np.testing.assert_allclose(s.start.q, (1.6, 0.1), atol=1e-6)  # q(0) [rad]
    np.testing.assert_allclose(s.goal.q, (-1.2832, 0.2), atol=1e-4)  # q_d [rad]
    assert (s.planner.sonar_range, s.planner.zeta, s.arm.half_width) == (2.8, 0.4, 0.02)
    moving = s.obstacles[0]
    assert isinstance(moving.center, tuple)
    assert (moving.center, moving.velocity) == ((1.9, 1.4), (0.0, -0.3))
    assert any(o.velocity == (0.0, 0.0) for o in s.obstacles)  # plus a static one


def test_a_builtin_is_found_by_name_and_with_the_yaml_suffix() -> None:
    assert scenario_path("crossing") == scenario_path("crossing.yaml")
    assert scenario_path("crossing").is_file()
    assert load_scenario("crossing.yaml").name == "crossing"


def test_an_unknown_builtin_names_the_valid_ones_and_the_nearest() -> None:
    with pytest.raises(FuzzyError, match=r"unknown built-in scenario 'paper_case'.*paper_case1"):
        load_scenario("paper_case")
    with pytest.raises(FuzzyError, match=r"no scenario file 'nowhere/x.yaml'"):
        load_scenario("nowhere/x.yaml")


def test_errors_name_file_line_column_and_field(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "name: bad\n"
        "obstacles:\n"
        "  - shape: disc\n"
        "    center: [1.9, 1.4]\n"
        "    radius: -0.1\n"
        "  - {shape: circle, center: [0, 0]}\n"
        "arm:\n"
        "  masess: [1, 2]\n",
    )
    with pytest.raises(RulesetError) as info:
        load_scenario(path)
    text = str(info.value)
    assert f"{path}:5:13: obstacles[0].radius: Input should be greater than 0" in text
    assert "obstacles[1].shape: unknown shape 'circle' (expected one of disc, segment, box)" in text
    assert f"{path}:8:3: arm.masess: unknown field 'masess'" in text
    assert "did you mean 'masses'?" in text
    assert len(info.value.issues) == 3  # every problem in one pass


@pytest.mark.parametrize(
    ("yaml_text", "match"),
    [
        ("planner: {zeta: 3.0}", r"zeta \(3 m\) must be smaller than sonar_range"),
        (
            "motors: {inductance: [0.0, 0.1]}",
            r"motors.inductance\[0\]: Input should be greater than 0",
        ),
        ("planner: {rate: 0}", r"planner.rate: Input should be greater than 0"),
        ("controller: {rate: -5}", r"controller.rate: Input should be greater than 0"),
        ("arm: {lengths: [1.2]}", r"arm.lengths"),
        ("obstacles: [{shape: segment, start: [0, 0], end: [0, 0]}]", "start and end must differ"),
        ("simulation: {method: Euler}", r"simulation.method"),
        ("goal: {tolerance_deg: .nan}", r"goal.tolerance_deg"),
        ("simulation: {substeps: 0}", r"simulation.substeps"),
    ],
)
def test_invalid_values_are_refused_with_their_field_path(
    tmp_path: Path, yaml_text: str, match: str
) -> None:
    path = write(tmp_path, f"name: x\n{yaml_text}\n")
    with pytest.raises(RulesetError, match=match):
        load_scenario(path)


def test_an_unknown_ruleset_is_reported_at_its_line_with_the_builtins(tmp_path: Path) -> None:
    path = write(tmp_path, "name: x\nplanner:\n  ruleset: rled_avoidence\n")
    with pytest.raises(RulesetError) as info:
        load_scenario(path)
    message = str(info.value)
    assert message.startswith(f"{path}:3:12: planner.ruleset: no ruleset file")
    assert "did you mean 'rled_avoidance'?" in message


def test_a_relative_ruleset_path_is_taken_from_the_scenarios_folder(tmp_path: Path) -> None:
    import rulesets

    (tmp_path / "rules").mkdir()
    shutil.copy(rulesets.path("rled_avoidance"), tmp_path / "rules" / "mine.yaml")
    path = write(tmp_path, "name: x\nplanner: {ruleset: rules/mine.yaml}\n")
    scenario = load_scenario(path)
    assert scenario.ruleset_path() == tmp_path / "rules" / "mine.yaml"
    assert scenario.build_planner().f_max == (150.0, 60.0)


def test_an_empty_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(RulesetError, match="empty scenario file"):
        load_scenario(write(tmp_path, "# nothing\n"))


def test_scenarios_are_frozen() -> None:
    s = Scenario(name="x")
    with pytest.raises(pydantic.ValidationError):
        s.name = "y"  # type: ignore[misc]


def test_degrees_in_the_file_become_radians_in_the_plant() -> None:
    s = Scenario(
        name="x",
        start={"q_deg": (90.0, -45.0)},
        goal={"q_deg": (180.0, 30.0), "tolerance_deg": 2.0},
        obstacles=[{"shape": "box", "center": (1, 1), "size": (0.2, 0.4), "angle_deg": 90.0}],
    )
    np.testing.assert_allclose(s.start.q, (math.pi / 2, -math.pi / 4))
    np.testing.assert_allclose(s.goal.q, (math.pi, math.pi / 6))
    assert s.goal.tolerance == pytest.approx(math.radians(2.0))
    box = s.build_obstacles()[0]
    assert isinstance(box, Box)
    assert box.angle == pytest.approx(math.pi / 2)


def test_the_nominal_model_scales_the_true_plant() -> None:
    s = Scenario(
        name="x",
        arm={"masses": (1.0, 2.0), "payload": 0.5, "viscous": (2.0, 1.0)},
        nominal={
            "mass_scale": 0.5,
            "payload": 0.25,
            "resistance_scale": 2.0,
            "inductance_scale": 0.5,
            "ke_scale": 1.5,
            "friction_scale": 0.0,
        },
    )
    true_arm, nominal = s.build_arm(), s.build_nominal()
    assert true_arm.masses == (1.0, 2.0) and true_arm.payload == 0.5
    assert nominal.arm.masses == (0.5, 1.0) and nominal.arm.payload == 0.25
    assert nominal.arm.viscous == (0.0, 0.0)
    assert nominal.motors.resistance == (3.2, 3.2)
    assert nominal.motors.inductance == pytest.approx((2.4e-3, 2.4e-3))
    assert nominal.motors.ke == pytest.approx((0.39, 0.39))


def test_uniform_rods_put_the_centre_of_mass_mid_link() -> None:
    arm = Scenario(name="x", arm={"model": "uniform_rods", "lengths": (1.0, 0.8)}).build_arm()
    assert arm.com == (0.5, 0.4)
    # I = m l² / 12 about the CoM
    assert arm.inertias == pytest.approx((0.8 * 1.0 / 12, 2.3 * 0.64 / 12))


def test_gains_and_limits_reach_the_plant_objects() -> None:
    s = Scenario(
        name="x",
        motors={"voltage_limit": 24.0, "current_limit": 5.0},
        controller={"kd": (5.0, 6.0), "rho2": 1.5, "tracking": (2.0, 3.0), "coupling": False},
    )
    gains, motors = s.build_gains(), s.build_motors()
    assert (gains.kd, gains.rho2, gains.tracking, gains.coupling) == (
        (5.0, 6.0),
        1.5,
        (2.0, 3.0),
        False,
    )
    assert (motors.voltage_limit, motors.current_limit) == (24.0, 5.0)


point = st.tuples(st.floats(-3, 3), st.floats(-3, 3))
disc = st.builds(
    lambda c, r, v, t: {"shape": "disc", "center": c, "radius": r, "velocity": v, "appear_at": t},
    point,
    st.floats(0.01, 1.0),
    point,
    st.floats(0.0, 10.0),
)
segment = st.builds(
    lambda a, b, w: {
        "shape": "segment",
        "start": a,
        "end": (a[0] + b[0], a[1] + b[1]),
        "thickness": w,
    },
    point,
    st.tuples(st.floats(0.1, 1.0), st.floats(-1, 1)),
    st.floats(0.0, 0.1),
)


@settings(deadline=None, max_examples=50)
@given(specs=st.lists(st.one_of(disc, segment), max_size=4))
def test_obstacles_keep_their_kind_order_and_numbers(specs: list[dict[str, object]]) -> None:
    built = Scenario(name="x", obstacles=specs).build_obstacles()  # type: ignore[arg-type]
    assert len(built) == len(specs)
    for spec, obstacle in zip(specs, built, strict=True):
        if spec["shape"] == "disc":
            assert isinstance(obstacle, Disc)
            assert obstacle.center == spec["center"] and obstacle.radius == spec["radius"]
            assert obstacle.appear_at == spec["appear_at"]
        else:
            assert isinstance(obstacle, Segment)
            assert obstacle.end == spec["end"] and obstacle.thickness == spec["thickness"]
