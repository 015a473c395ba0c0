"""FuzzyPlanner: joint routing, scaling, batching and the built-in ruleset's hand values."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzyrled.errors import InputError
from plant.planner import FuzzyPlanner


class Recorder:
    """Stand-in controller: F = 0.1 d − 0.5 e (clipped), remembers each call's inputs."""

    inputs = ("d", "e")
    outputs = ("F",)

    def __init__(self) -> None:
        self.calls: list[dict[str, np.ndarray]] = []

    def __call__(self, inputs: Mapping[str, npt.ArrayLike]) -> dict[str, np.ndarray]:
        d = np.asarray(inputs["d"], dtype=float)
        e = np.asarray(inputs["e"], dtype=float)
        self.calls.append({"d": d.copy(), "e": e.copy()})
        return {"F": np.clip(0.1 * d - 0.5 * e, -1.0, 1.0)}


def test_shared_controller_is_called_once_with_both_joints_stacked() -> None:
    ctl = Recorder()
    planner = FuzzyPlanner(controllers=(ctl, ctl), f_max=(100.0, 10.0))
    d = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    e = np.zeros((3, 2))
    planner(d, e)
    assert len(ctl.calls) == 1
    assert ctl.calls[0]["d"].tolist() == [1.0, 3.0, 5.0, 2.0, 4.0, 6.0]


def test_distinct_controllers_each_see_only_their_joint() -> None:
    first, second = Recorder(), Recorder()
    planner = FuzzyPlanner(controllers=(first, second), f_max=(1.0, 1.0))
    planner([[1.0, 2.0], [3.0, 4.0]], [[0.1, 0.2], [0.3, 0.4]])
    assert [len(first.calls), len(second.calls)] == [1, 1]
    assert first.calls[0]["d"].tolist() == [1.0, 3.0]
    assert second.calls[0]["e"].tolist() == [0.2, 0.4]


def test_output_is_scaled_by_each_joints_f_max() -> None:
    ctl = Recorder()
    planner = FuzzyPlanner(controllers=(ctl, ctl), f_max=(150.0, 60.0))
    # F = 0.1 d - 0.5 e: joint 1 -> 0.1*2 - 0.5*0.2 = 0.1; joint 2 -> 0.1*0 - 0.5*(-1) = 0.5
    out = planner([2.0, 0.0], [0.2, -1.0])
    np.testing.assert_allclose(out, [15.0, 30.0])


def test_batch_shape_is_kept_and_a_single_state_is_a_batch_of_one() -> None:
    ctl = Recorder()
    planner = FuzzyPlanner(controllers=(ctl, ctl), f_max=(1.0, 1.0))
    assert planner(np.zeros((3, 4, 2)), np.zeros((3, 4, 2))).shape == (3, 4, 2)
    assert planner([0.0, 0.0], [0.0, 0.0]).shape == (2,)
    assert planner(np.zeros((5, 2)), [0.1, 0.2]).shape == (5, 2)  # e broadcasts


@pytest.mark.parametrize(
    ("d", "e", "match"),
    [
        (np.zeros(3), np.zeros(3), r"shape \(\.\.\., 2\)"),
        (np.zeros((3, 2)), np.zeros((4, 2)), "do not broadcast"),
        (1.0, 1.0, r"shape \(\.\.\., 2\)"),
    ],
)
def test_bad_shapes_are_refused(d: object, e: object, match: str) -> None:
    planner = FuzzyPlanner(controllers=(Recorder(), Recorder()), f_max=(1.0, 1.0))
    with pytest.raises(InputError, match=match):
        planner(d, e)  # type: ignore[arg-type]


@pytest.mark.parametrize("f_max", [(1.0, -2.0), (1.0, float("nan")), (1.0,), ("a", 1.0)])
def test_invalid_f_max_is_refused(f_max: object) -> None:
    with pytest.raises(InputError, match="f_max"):
        FuzzyPlanner(controllers=(Recorder(), Recorder()), f_max=f_max)  # type: ignore[arg-type]


def test_a_controller_without_the_distance_input_is_refused_with_a_suggestion() -> None:
    ctl = Recorder()
    with pytest.raises(InputError, match=r"needs inputs dd .* lacks input dd; did you mean 'd'"):
        FuzzyPlanner(controllers=(ctl, ctl), f_max=(1.0, 1.0), d_input="dd")


def test_a_ruleset_of_other_variables_is_refused_naming_what_the_planner_needs() -> None:
    from fuzzyrled import dsl

    theta = dsl.Antecedent("theta", (-1, 1))
    theta["neg"] = dsl.triangle(-1, -1, 1)
    omega = dsl.Antecedent("omega", (-1, 1))
    omega["neg"] = dsl.triangle(-1, -1, 1)
    torque = dsl.Consequent("torque", (-1, 1))
    torque["low"] = dsl.constant(-1.0)
    rule = dsl.Rule(theta["neg"] & omega["neg"], torque["low"])
    ctl = dsl.ControlSystem("pendulum", [rule], defuzzifier="weighted_average").compile()
    message = (
        "planner: ruleset 'pendulum' cannot be the planner: the planner needs inputs d "
        r"\(signed obstacle distance \[m\]\) and e \(goal error \[rad\]\) and an output F "
        r"\(joint force, scaled by f_max\); it has inputs theta, omega and outputs torque, so it "
        "lacks inputs d and e and output F$"
    )
    with pytest.raises(InputError, match=message):
        FuzzyPlanner(controllers=(ctl, ctl), f_max=(1.0, 1.0))


# ----------------------------------------------------------------- the built-in ruleset


@pytest.fixture(scope="module")
def paper() -> FuzzyPlanner:
    return FuzzyPlanner.from_ruleset("rled_avoidance", f_max=(150.0, 60.0))


def test_rule_one_far_left_and_big_negative_gives_left_small(paper: FuzzyPlanner) -> None:
    # d FL (−2.8 m) and e BN (−2 rad) fire only rule 1 -> LS = 0.5 of F_max
    np.testing.assert_allclose(paper([-2.8, -2.8], [-2.0, -2.0]), [75.0, 30.0])


def test_close_obstacle_on_the_right_pushes_left_at_the_goal(paper: FuzzyPlanner) -> None:
    # d = +0.2 is fully CR, e = 0 fully Z: cell (Z, CR) = LVB = +1
    np.testing.assert_allclose(paper([0.2, 0.2], [0.0, 0.0]), [150.0, 60.0])


def test_planner_from_a_path_or_a_model_is_shared_and_agrees(paper: FuzzyPlanner) -> None:
    import fuzzyrled
    import rulesets

    path = rulesets.path("rled_avoidance")
    from_path = FuzzyPlanner.from_ruleset(path, f_max=(150.0, 60.0))
    from_model = FuzzyPlanner.from_ruleset(fuzzyrled.load(path), f_max=(150.0, 60.0))
    assert from_path.shared and from_model.shared
    d = np.array([[0.5, -1.2], [2.8, 0.1]])
    e = np.array([[0.3, -0.4], [1.5, 0.0]])
    np.testing.assert_array_equal(from_path(d, e), paper(d, e))
    np.testing.assert_array_equal(from_model(d, e), paper(d, e))


pair = st.tuples(st.floats(-2.8, 2.8), st.floats(-2.8, 2.8))
err_pair = st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))


@settings(deadline=None, max_examples=60)
@given(d=st.lists(pair, min_size=1, max_size=6), e=st.lists(err_pair, min_size=1, max_size=6))
def test_batch_call_equals_one_call_per_state(
    paper: FuzzyPlanner, d: list[tuple[float, float]], e: list[tuple[float, float]]
) -> None:
    n = min(len(d), len(e))
    dd, ee = np.array(d[:n]), np.array(e[:n])
    batch = paper(dd, ee)
    single = np.stack([paper(dd[i], ee[i]) for i in range(n)])
    np.testing.assert_allclose(batch, single, rtol=0, atol=1e-12)


@settings(deadline=None, max_examples=60)
@given(d=pair, e=err_pair)
def test_mirroring_the_scene_flips_the_force(
    paper: FuzzyPlanner, d: tuple[float, float], e: tuple[float, float]
) -> None:
    # the paper's table is antisymmetric: obstacle and goal on the other side -> opposite force
    dd, ee = np.array(d), np.array(e)
    np.testing.assert_allclose(paper(-dd, -ee), -paper(dd, ee), atol=1e-12)


# ------------------------------------------------------------------ the direct kernel call


def test_direct_kernel_call_gives_each_joint_the_controllers_own_value(
    paper: FuzzyPlanner,
) -> None:
    import fuzzyrled

    ctl = fuzzyrled.compile(fuzzyrled.load_builtin("rled_avoidance"))
    rng = np.random.default_rng(0)
    d, e = rng.uniform(-3.0, 3.0, (3, 5, 2)), rng.uniform(-3.5, 3.5, (3, 5, 2))
    got = paper(d, e)
    assert got.shape == (3, 5, 2)
    want = ctl({"d": d.reshape(-1), "e": e.reshape(-1)})["F"].reshape(3, 5, 2)
    np.testing.assert_allclose(got, want * np.array([150.0, 60.0]), rtol=0, atol=1e-10)


def test_huge_but_finite_inputs_take_the_kernel_and_are_clamped(paper: FuzzyPlanner) -> None:
    np.testing.assert_array_equal(
        paper([1e300, -1e300], [1e300, -1e300]), paper([2.8, -2.8], [3.3, -3.3])
    )


@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan])
def test_a_non_finite_input_anywhere_in_a_batch_is_refused(
    paper: FuzzyPlanner, bad: float
) -> None:
    d = np.zeros((4, 2))
    e = np.zeros((4, 2))
    e[2, 1] = bad
    with pytest.raises(InputError, match="finite"):
        paper(d, e)


def test_an_empty_batch_gives_an_empty_force(paper: FuzzyPlanner) -> None:
    assert paper(np.zeros((0, 2)), np.zeros((0, 2))).shape == (0, 2)
