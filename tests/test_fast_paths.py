"""Every fast path gives the numbers of the general one (exactness, not speed).

- the factorised kernel against the engine's general (rule-strength) path, on the paper's table;
- the planner's direct kernel call against the planner calling the compiled controller;
- piecewise-linear membership tables against the terms of pyfuzzylite's example engines;
- the lean robust controller (no tracking) against its general branch (tracking with Λ = 0);
- the inlined forward dynamics against M, C, G, F assembled from their own functions;
- the sonar read once per batch against single-state reads.
"""

from __future__ import annotations

import importlib.util
import math
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

import fuzzyrled
from fuzzyrled import InputError
from fuzzyrled.kernels import FactorisedRuleset, PiecewiseLinearTable
from plant.arm import TwoLinkArm, solve2
from plant.motor import Motors
from plant.planner import FuzzyPlanner
from plant.robust import NominalModel, RobustGains, control
from plant.sensing import Disc, Segment, Sonar, sense

PAPER = fuzzyrled.load_builtin("rled_avoidance")
CTL = fuzzyrled.compile(PAPER)
KERNEL = FactorisedRuleset.from_ruleset(PAPER)


def _paper_points(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Random points over (and beyond) both ranges, plus every pair of breakpoints."""
    assert KERNEL is not None
    rng = np.random.default_rng(seed)
    bd, be = KERNEL.table.rows.breakpoints, KERNEL.table.cols.breakpoints
    grid_d, grid_e = (g.ravel() for g in np.meshgrid(bd, be))
    d = np.concatenate([rng.uniform(-3.0, 3.0, n), grid_d, np.nextafter(grid_d, 9.0)])
    e = np.concatenate([rng.uniform(-3.3, 3.3, n), grid_e, np.nextafter(grid_e, -9.0)])
    return d, e


# ------------------------------------------------------------------ engine kernel


def test_paper_kernel_equals_the_general_path_to_1e_12() -> None:
    assert KERNEL is not None and KERNEL.inputs == ("d", "e") and KERNEL.policy_lean
    d, e = _paper_points(100_000)
    general = CTL.evaluate({"d": d, "e": e}).outputs["F"]
    fast = KERNEL(d, e)[0]
    np.testing.assert_allclose(fast, general, rtol=0, atol=1e-12)


def test_paper_kernel_equals_the_controller_call() -> None:
    assert KERNEL is not None
    d, e = _paper_points(20_000, seed=1)
    np.testing.assert_allclose(KERNEL(d, e)[0], CTL({"d": d, "e": e})["F"], rtol=0, atol=1e-12)


def test_paper_kernel_keeps_the_table_antisymmetry() -> None:
    assert KERNEL is not None
    d, e = _paper_points(5_000, seed=2)
    np.testing.assert_allclose(KERNEL(-d, -e)[0], -KERNEL(d, e)[0], rtol=0, atol=1e-15)


def _fll_examples() -> list[Path]:
    spec = importlib.util.find_spec("fuzzylite")
    if spec is None or spec.origin is None:
        return []
    return sorted((Path(spec.origin).parent / "examples").rglob("*.fll"))


def test_membership_tables_match_the_terms_of_the_conformance_engines() -> None:
    files = _fll_examples()
    if not files:
        pytest.skip("pyfuzzylite's example engines are not installed")
    from fuzzyrled.io import fll

    checked = 0
    rng = np.random.default_rng(0)
    for path in files:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ruleset = fll.load(path)
        for var in ruleset.inputs.values():
            terms = list(var.terms.values())
            table = PiecewiseLinearTable.from_terms(terms)
            if table is None:
                continue
            lo, hi = var.range
            x = np.concatenate([rng.uniform(lo, hi, 500), table.breakpoints, [lo, hi]])
            want = np.stack([t.membership(x) for t in terms], axis=-1)
            np.testing.assert_allclose(table.memberships(x), want, rtol=0, atol=1e-12)
            checked += 1
    assert checked >= 20  # 46 piecewise-linear input variables in pyfuzzylite 8.0.6


# ------------------------------------------------------------------ the planner


class _Through:
    """Stand-in that forwards to the compiled controller (so the planner cannot bypass it)."""

    def __init__(self) -> None:
        self.inputs, self.outputs = CTL.inputs, CTL.outputs

    def __call__(self, inputs: Mapping[str, npt.ArrayLike]) -> Mapping[str, np.ndarray]:
        return CTL(inputs)


def test_planner_direct_kernel_equals_the_planner_through_the_controller() -> None:
    fast = FuzzyPlanner.from_ruleset("rled_avoidance", f_max=(150.0, 60.0))
    slow_ctl = _Through()
    slow = FuzzyPlanner(controllers=(slow_ctl, slow_ctl), f_max=(150.0, 60.0))
    assert fast._lean[0] is not None and slow._lean[0] is None  # type: ignore[attr-defined]
    rng = np.random.default_rng(0)
    d = rng.uniform(-2.8, 2.8, (300, 2))
    e = rng.uniform(-3.5, 3.5, (300, 2))  # beyond e's range too: clamped the same way
    np.testing.assert_allclose(fast(d, e), slow(d, e), rtol=0, atol=1e-10)
    np.testing.assert_allclose(fast(d[0], e[0]), slow(d[0], e[0]), rtol=0, atol=1e-10)


def test_planner_still_refuses_non_finite_inputs_through_the_controller() -> None:
    planner = FuzzyPlanner.from_ruleset("rled_avoidance", f_max=(150.0, 60.0))
    with pytest.raises(InputError, match="finite"):
        planner([math.nan, 0.0], [0.0, 0.0])


# ------------------------------------------------------------------ robust controller


def test_lean_control_without_tracking_equals_the_general_branch_with_zero_gain() -> None:
    arm, motors = TwoLinkArm(viscous=(2.0, 1.0), coulomb=(1.0, 0.5)), Motors()
    nominal = NominalModel.from_plant(arm, motors, mass_factor=0.9)
    rng = np.random.default_rng(0)
    q, qd = rng.uniform(-3, 3, (64, 2)), rng.uniform(-2, 2, (64, 2))
    current, z, f = rng.uniform(-5, 5, (3, 64, 2))
    lean = control(q, qd, current, z, f, nominal=nominal, gains=RobustGains())
    general = control(
        q, qd, current, z, f, nominal=nominal, gains=RobustGains(tracking=(0.0, 0.0)),
        q_goal=np.zeros(2),
    )
    for name in ("a", "i_d", "i_d_rate", "eta", "voltage", "gamma1", "gamma2"):
        np.testing.assert_allclose(
            getattr(lean, name), getattr(general, name), rtol=1e-12, atol=1e-12, err_msg=name
        )


def test_control_fields_take_the_broadcast_shape_of_all_inputs() -> None:
    nominal = NominalModel(TwoLinkArm(), Motors())
    out = control(np.zeros((4, 2)), [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
                  nominal=nominal, gains=RobustGains())
    assert all(getattr(out, k).shape == (4, 2) for k in ("a", "eta", "voltage", "gamma1"))


# ------------------------------------------------------------------ plant dynamics


def test_inlined_forward_dynamics_equals_the_assembled_equation_of_motion() -> None:
    arm = TwoLinkArm(payload=0.5, viscous=(2.0, 1.0), coulomb=(1.0, 0.5))
    rng = np.random.default_rng(0)
    q, qd, tau, tau_d = rng.uniform(-3, 3, (4, 128, 2))
    rhs = tau - np.einsum("...ij,...j->...i", arm.coriolis(q, qd), qd) - arm.gravity(q)
    rhs = rhs - arm.friction(qd) - tau_d
    expected = solve2(arm.mass_matrix(q), rhs)
    got = arm.forward_dynamics(q, qd, tau, tau_d=tau_d)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-10)
    # and a single state is a batch of one with the same numbers
    np.testing.assert_allclose(
        arm.forward_dynamics(q[3], qd[3], tau[3], tau_d=tau_d[3]), got[3], rtol=1e-15, atol=0
    )


# ------------------------------------------------------------------ sonar


OBSTACLES = (
    Disc(center=(1.9, 1.4), radius=0.15, velocity=(0.0, -0.3)),
    Disc(center=(3.4, 0.2), radius=0.15),
    Segment(start=(-1.0, -1.0), end=(-1.0, 1.0), thickness=0.05, appear_at=1.0),
)


class _Arm:
    lengths = (1.2, 1.1)


def test_a_batch_reading_equals_the_single_readings() -> None:
    rng = np.random.default_rng(0)
    q = rng.uniform(-math.pi, math.pi, (50, 2))
    t = rng.uniform(0.0, 3.0, 50)
    batch = sense(_Arm(), q, OBSTACLES, t)
    for b in range(0, 50, 7):
        one = sense(_Arm(), q[b], OBSTACLES, t[b])
        np.testing.assert_array_equal(batch.d[b], one.d)
        np.testing.assert_array_equal(batch.nearest[b], one.nearest)
        assert batch.clearance[b] == one.clearance


def test_sonar_read_equals_the_checked_sense_call() -> None:
    sonar = Sonar((1.2, 1.1), OBSTACLES, sonar_range=2.5, half_width=0.03, sweep=False)
    rng = np.random.default_rng(1)
    q = rng.uniform(-math.pi, math.pi, (20, 2))
    got = sonar.read(q, np.array(2.0))
    want = sense(_Arm(), q, OBSTACLES, 2.0, sonar_range=2.5, half_width=0.03, sweep=False)
    for name in ("d", "clearance", "nearest", "collided"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
