"""The robust two-step controller (the kernels, through plant.robust): DESIGN.md §3 as an oracle,
robust term, sign convention, Lyapunov identities."""

from __future__ import annotations

import numpy as np
import oracles
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.integrate import solve_ivp

from fuzzyrled.errors import InputError, RulesetError
from plant.analysis import lyapunov
from plant.arm import TwoLinkArm
from plant.motor import Motors
from plant.robust import (
    ControlOutput,
    NominalModel,
    RobustController,
    RobustGains,
    control,
    robust_term,
)

ARM = TwoLinkArm(payload=0.5, viscous=(0.6, 0.3), coulomb=(0.4, 0.2), coulomb_velocity=0.05)
MOTORS = Motors(ke=(0.24, 0.28))  # K_e ≠ K_T on purpose: the identities here do not need K_e = K_T
EXACT = NominalModel(arm=ARM, motors=MOTORS)
GOAL = np.array([-1.2832, 0.2])  # the paper's q_d in rad, roughly


def states(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (n, 2))
    qd = rng.uniform(-2.0, 2.0, (n, 2))
    current = rng.uniform(-10.0, 10.0, (n, 2))
    f_art = rng.uniform(-50.0, 50.0, (n, 2))
    return q, qd, current, f_art


# --------------------------------------------------------------------------- robust term


def test_robust_term_matches_hand_values() -> None:
    # ρ² x / (‖x‖ ρ + ε) = 4 (3, 4) / (2·5 + 1)
    np.testing.assert_allclose(robust_term([3.0, 4.0], 2.0, 1.0), [12.0 / 11.0, 16.0 / 11.0])
    # per joint: w = ρ x = (2, 0), γ = ρ w / (‖w‖ + ε) = (2·2, 0) / 3
    np.testing.assert_allclose(robust_term([1.0, 0.0], [2.0, 5.0], 1.0), [4.0 / 3.0, 0.0])
    np.testing.assert_array_equal(robust_term(np.zeros((3, 2)), [2.0, 5.0], 0.5), 0.0)


def test_robust_term_matches_its_formula_at_random_errors() -> None:
    rng = np.random.default_rng(1)
    x = rng.normal(0, 5, (50, 2))
    for rho in (np.array([3.0, 0.5]), np.array([2.0, 2.0]), np.zeros(2)):
        got = robust_term(x, rho, 0.3)
        for k in range(len(x)):
            np.testing.assert_allclose(got[k], oracles.robust_term(x[k], rho, 0.3), rtol=1e-14)


def test_robust_term_with_equal_per_joint_bounds_is_the_scalar_form() -> None:
    x = np.random.default_rng(0).normal(size=(50, 2))
    np.testing.assert_allclose(robust_term(x, [3.0, 3.0], 0.2), robust_term(x, 3.0, 0.2))


finite = st.floats(-1e3, 1e3, allow_nan=False)


@settings(deadline=None, max_examples=200)
@given(
    x=arrays(np.float64, (2,), elements=finite),
    rho=arrays(np.float64, (2,), elements=st.floats(0.0, 100.0)),
    eps=st.floats(1e-3, 10.0),
)
def test_robust_term_is_bounded_by_rho_and_points_along_x(
    x: np.ndarray, rho: np.ndarray, eps: float
) -> None:
    gamma = robust_term(x, rho, eps)
    # hypot, not linalg.norm: the squares of tiny vectors underflow (regression: x = (3e-162, 0)
    # made the oracle's norm 3 % short of the true one)
    w_norm = float(np.hypot(*(rho * x)))
    gamma_norm = float(np.hypot(*gamma))
    assert gamma_norm <= rho.max() * w_norm / (w_norm + eps) * (1 + 1e-12) + 1e-300
    assert gamma_norm < rho.max() or rho.max() == 0.0
    assert float(gamma @ x) >= 0.0
    # worst-case uncertainty in the ellipsoid ‖Δ/ρ‖ ≤ 1 gains less than ε:
    if w_norm > 0:
        delta = rho * (rho * x) / w_norm
        # the difference of two large dot products: allow their rounding error
        slack = 1e-12 * (abs(float(x @ delta)) + abs(float(x @ gamma)))
        assert float(x @ delta - x @ gamma) <= eps * (1 + 1e-9) + slack


@settings(deadline=None, max_examples=200)
@given(
    x=arrays(np.float64, (2,), elements=finite),
    rho=st.floats(0.0, 100.0),
    eps=st.floats(1e-3, 10.0),
)
def test_scalar_robust_term_norm_is_rho_times_a_saturating_ratio(
    x: np.ndarray, rho: float, eps: float
) -> None:
    n = np.linalg.norm(x)
    expected = rho * (n * rho) / (n * rho + eps)  # ‖γ‖ = ρ · ‖x‖ρ / (‖x‖ρ + ε) < ρ
    gamma_norm = np.linalg.norm(robust_term(x, rho, eps))
    assert gamma_norm == pytest.approx(expected, rel=1e-12, abs=1e-100)  # abs: underflow of ‖ρx‖²


def test_robust_term_rejects_a_non_positive_boundary_layer() -> None:
    with pytest.raises(InputError, match="positive eps"):
        robust_term([1.0, 0.0], 1.0, 0.0)
    with pytest.raises(InputError, match="non-negative rho"):
        robust_term([1.0, 0.0], [-1.0, 1.0], 0.1)


# --------------------------------------------------------------------------- the control law


def test_desired_torque_without_tracking_is_gravity_plus_friction_plus_damping_and_force() -> None:
    q, qd, current, f_art = states(100)
    gains = RobustGains()
    out = control(q, qd, current, np.zeros(2), f_art, nominal=EXACT, gains=gains)
    np.testing.assert_allclose(out.a, -qd)
    desired_torque = MOTORS.torque(out.i_d)
    f1_hat = desired_torque - np.asarray(gains.kd) * out.a - f_art - out.gamma1
    np.testing.assert_allclose(f1_hat, ARM.gravity(q) + ARM.friction(qd), atol=1e-10)


def test_at_rest_the_desired_current_holds_the_nominal_arm_against_gravity() -> None:
    q, _, current, _ = states(50, seed=1)
    nominal = NominalModel.from_plant(ARM, MOTORS, mass_factor=0.9)
    out = control(
        q, np.zeros(2), current, np.zeros(2), np.zeros(2), nominal=nominal, gains=RobustGains()
    )
    np.testing.assert_allclose(nominal.motors.torque(out.i_d), nominal.arm.gravity(q), atol=1e-10)
    np.testing.assert_array_equal(out.gamma1, 0.0)


@pytest.mark.parametrize("joint", [0, 1])
def test_positive_artificial_force_accelerates_the_joint_counter_clockwise(joint: int) -> None:
    q, _, _, _ = states(200, seed=2)
    qd = np.zeros(2)
    f_art = np.zeros(2)
    f_art[joint] = 40.0
    probe = control(q, qd, np.zeros(2), np.zeros(2), f_art, nominal=EXACT, gains=RobustGains())
    qdd = ARM.forward_dynamics(q, qd, MOTORS.torque(probe.i_d))  # I = I_d
    assert np.all(qdd[:, joint] > 0.0)
    assert np.all(np.sum(f_art * qdd, -1) > 0.0)
    # exactly M q̈ = F_art: gravity is compensated, every other term vanishes at rest
    np.testing.assert_allclose(
        np.einsum("nij,nj->ni", ARM.mass_matrix(q), qdd),
        np.broadcast_to(f_art, qdd.shape),
        atol=1e-9,
    )


def test_filter_state_equal_to_the_desired_current_gives_zero_current_rate() -> None:
    q, qd, current, f_art = states(20, seed=3)
    first = control(q, qd, current, np.zeros(2), f_art, nominal=EXACT, gains=RobustGains())
    settled = control(q, qd, current, first.i_d, f_art, nominal=EXACT, gains=RobustGains())
    np.testing.assert_allclose(settled.i_d_rate, 0.0, atol=1e-12)
    np.testing.assert_allclose(first.i_d_rate, first.i_d / 2e-3)


def test_voltage_hand_value_at_a_single_state() -> None:
    arm = TwoLinkArm(lengths=(1.0, 1.0), masses=(1.0, 1.0), g=10.0)
    motors = Motors(
        gear=(10.0, 10.0),
        kt=(1.0, 1.0),
        ke=(0.5, 0.5),
        resistance=(2.0, 2.0),
        inductance=(0.1, 0.1),
    )
    gains = RobustGains(
        kd=(1.0, 1.0), kp=(3.0, 3.0), rho1=(0.0, 0.0), rho2=0.0, coupling=False, id_filter=0.5
    )
    # q = 0, q̇ = 0: f̂_1 = G = (30, 10), I_d = G / 10 = (3, 1); with I = (1, 1): η = (2, 0);
    # z = (2, 1): İ_d = (1, 0) / 0.5 = (2, 0); u = R I + L İ_d + K_P η = (2 + 0.2 + 6, 2).
    out = control(
        [0.0, 0.0],
        [0.0, 0.0],
        [1.0, 1.0],
        [2.0, 1.0],
        [0.0, 0.0],
        nominal=NominalModel(arm, motors),
        gains=gains,
    )
    np.testing.assert_allclose(out.i_d, [3.0, 1.0])
    np.testing.assert_allclose(out.eta, [2.0, 0.0])
    np.testing.assert_allclose(out.i_d_rate, [2.0, 0.0])
    np.testing.assert_allclose(out.voltage, [8.2, 2.0])
    # moving at q̇ = (1, 0) adds back-EMF N K_e q̇ = 5 V and friction-free damping K_D a = −1 N m
    moving = control(
        [0.0, 0.0],
        [1.0, 0.0],
        [1.0, 1.0],
        [2.0, 1.0],
        [0.0, 0.0],
        nominal=NominalModel(arm, motors),
        gains=gains,
    )
    np.testing.assert_allclose(moving.i_d - out.i_d, [-0.1, 0.0], atol=1e-12)


def test_limits_clip_the_desired_current_and_the_voltage() -> None:
    motors = Motors(voltage_limit=30.0, current_limit=5.0)
    q, qd, current, f_art = states(100, seed=4)
    out = control(
        q,
        qd,
        current,
        np.zeros(2),
        20.0 * f_art,
        nominal=NominalModel(ARM, motors),
        gains=RobustGains(),
    )
    assert np.max(np.abs(out.i_d)) == pytest.approx(5.0)
    assert np.max(np.abs(out.voltage)) == pytest.approx(30.0)
    np.testing.assert_allclose(out.eta, out.i_d - current)


def test_tracking_requires_a_goal_and_steers_towards_it() -> None:
    gains = RobustGains(tracking=(2.0, 3.0))
    with pytest.raises(InputError, match="q_goal"):
        control(
            [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], nominal=EXACT, gains=gains
        )
    out = control(
        [0.0, 0.0],
        [0.5, 0.0],
        [0.0, 0.0],
        [0.0, 0.0],
        [0.0, 0.0],
        nominal=EXACT,
        gains=gains,
        q_goal=[1.0, -1.0],
    )
    np.testing.assert_allclose(out.a, [-0.5 + 2.0, -3.0])


def test_outputs_broadcast_over_batch_axes() -> None:
    out = control(
        np.zeros((4, 3, 2)),
        [0.1, 0.0],
        [1.0, 1.0],
        [0.0, 0.0],
        [5.0, 0.0],
        nominal=EXACT,
        gains=RobustGains(),
    )
    assert isinstance(out, ControlOutput)
    for field in ("a", "i_d", "i_d_rate", "eta", "voltage", "gamma1", "gamma2"):
        assert getattr(out, field).shape == (4, 3, 2), field


def test_invalid_gains_are_reported_with_their_field() -> None:
    with pytest.raises(RulesetError, match=r"kd\[1\]: expected a positive number") as info:
        RobustGains(kd=(1.0, -1.0), eps2=0.0, id_filter=-1.0)
    assert [i.path for i in info.value.issues] == [("kd", 1), ("eps2",), ("id_filter",)]


def test_nominal_model_from_plant_scales_masses_and_drops_the_payload() -> None:
    arm = TwoLinkArm.uniform_rods(payload=2.0, viscous=(1.0, 2.0))
    nominal = NominalModel.from_plant(
        arm, MOTORS, mass_factor=0.5, friction_factor=2.0, resistance=1.1
    )
    assert nominal.arm.masses == pytest.approx((0.4, 1.15))
    assert nominal.arm.inertias == pytest.approx((arm.inertias[0] / 2, arm.inertias[1] / 2))
    assert nominal.arm.payload == 0.0 and nominal.arm.viscous == (2.0, 4.0)
    assert nominal.motors.resistance == pytest.approx((1.76, 1.76))


# --------------------------------------------------------------------------- Lyapunov


def test_lyapunov_function_matches_hand_value() -> None:
    arm = TwoLinkArm(lengths=(1.0, 1.0), masses=(1.0, 1.0))
    motors = Motors(inductance=(0.01, 0.02))
    # M(0, π/2) = [[3, 1], [1, 1]]: ½ aᵀ M a = 1.5 for a = (1, 0); ½ ηᵀ L η = ½ (0.01 + 0.08)
    v = lyapunov([0.0, np.pi / 2], [1.0, 0.0], [1.0, 2.0], arm=arm, motors=motors)
    assert float(v) == pytest.approx(1.545)
    assert lyapunov(np.zeros((5, 2)), [1.0, 0.0], [0.0, 0.0], arm=arm, motors=motors).shape == (5,)


def test_lyapunov_function_matches_its_formula_at_random_states() -> None:
    q, qd, current, _ = states(40, seed=11)
    v = lyapunov(q, -qd, current, arm=ARM, motors=MOTORS)
    for k in range(len(q)):
        assert v[k] == pytest.approx(
            oracles.lyapunov(ARM, MOTORS, q[k], -qd[k], current[k]), rel=1e-12
        )


def _kinetic_rate(arm: TwoLinkArm, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    h = 1e-6  # central difference of T = ½ q̇ᵀ M q̇ along (q̇, q̈)
    return (
        arm.kinetic_energy(q + h * qd, qd + h * qdd) - arm.kinetic_energy(q - h * qd, qd - h * qdd)
    ) / (2 * h)


def test_lyapunov_derivative_is_negative_with_exact_model_and_perfect_current() -> None:
    q, qd, _, _ = states(300, seed=5)
    gains = RobustGains()
    out = control(q, qd, np.zeros(2), np.zeros(2), np.zeros(2), nominal=EXACT, gains=gains)
    qdd = ARM.forward_dynamics(q, qd, MOTORS.torque(out.i_d))  # I = I_d: η = 0
    a = out.a
    v_dot = _kinetic_rate(ARM, q, qd, qdd)  # V = ½ aᵀ M a = T for a = −q̇
    expected = -np.sum(np.asarray(gains.kd) * a * a, -1) - np.sum(a * out.gamma1, -1)
    np.testing.assert_allclose(v_dot, expected, rtol=1e-7, atol=1e-7)
    assert np.all(v_dot <= 0.0)


def test_robust_term_bounds_the_lyapunov_derivative_under_model_error_and_disturbance() -> None:
    q, qd, _, _ = states(300, seed=6)
    true_arm = ARM.with_payload(1.5)
    nominal = NominalModel.from_plant(true_arm, MOTORS, mass_factor=0.9, friction_factor=0.8)
    tau_d = np.random.default_rng(7).uniform(-3.0, 3.0, (300, 2))
    uncertainty = (
        true_arm.gravity(q)
        + true_arm.friction(qd)
        - nominal.arm.gravity(q)
        - nominal.arm.friction(qd)
        + tau_d
    )
    rho = 1.05 * np.max(np.abs(uncertainty), axis=0) * np.sqrt(2.0)  # ‖Δ/ρ‖ ≤ 1 everywhere
    gains = RobustGains(rho1=(float(rho[0]), float(rho[1])), eps1=0.5)
    out = control(q, qd, np.zeros(2), np.zeros(2), np.zeros(2), nominal=nominal, gains=gains)
    qdd = true_arm.forward_dynamics(q, qd, MOTORS.torque(out.i_d), tau_d)
    a = out.a
    v_dot = _kinetic_rate(true_arm, q, qd, qdd)
    damping = np.sum(np.asarray(gains.kd) * a * a, -1)
    np.testing.assert_allclose(
        v_dot,
        -damping - np.sum(a * out.gamma1, -1) + np.sum(a * uncertainty, -1),
        rtol=1e-7,
        atol=1e-6,
    )
    assert np.all(v_dot <= -damping + gains.eps1 + 1e-9)


def _closed_loop_rate(
    q: np.ndarray, qd: np.ndarray, current: np.ndarray, f_art: np.ndarray, gains: RobustGains
) -> tuple[np.ndarray, np.ndarray, ControlOutput]:
    """V̇ by a central difference along the closed-loop ẋ, x = (q, q̇, I), İ_d exact.

    The filter state z is chosen so that the filter's İ_d = (I_d − z)/τ_f equals the exact
    derivative of I_d(q, q̇) along the trajectory (no filter lag); I_d does not depend on I or z,
    so that derivative follows from q̈ alone.
    """

    def run(q_: np.ndarray, qd_: np.ndarray, i_: np.ndarray, z_: np.ndarray) -> ControlOutput:
        return control(q_, qd_, i_, z_, f_art, nominal=EXACT, gains=gains, q_goal=GOAL)

    base = run(q, qd, current, np.zeros(2))
    qdd = ARM.forward_dynamics(q, qd, MOTORS.torque(current))
    h = 1e-7
    i_d_rate = (
        run(q + h * qd, qd + h * qdd, current, np.zeros(2)).i_d
        - run(q - h * qd, qd - h * qdd, current, np.zeros(2)).i_d
    ) / (2 * h)
    z = base.i_d - gains.id_filter * i_d_rate
    out = run(q, qd, current, z)
    np.testing.assert_allclose(out.i_d_rate, i_d_rate, rtol=1e-6, atol=1e-6)
    di = MOTORS.current_rate(current, qd, out.voltage)

    def v(s: float) -> np.ndarray:
        o = run(q + s * qd, qd + s * qdd, current + s * di, z)
        return lyapunov(q + s * qd, o.a, o.eta, arm=ARM, motors=MOTORS)

    v_dot = (v(h) - v(-h)) / (2 * h)
    a, eta = out.a, out.eta
    kd, kp = np.asarray(gains.kd), np.asarray(gains.kp)
    expected = (
        -np.sum(kd * a * a, -1)
        - np.sum(kp * eta * eta, -1)
        - np.sum(a * out.gamma1, -1)
        - np.sum(eta * out.gamma2, -1)
        - np.sum(a * f_art, -1)
    )
    return v_dot, expected, out


@pytest.mark.parametrize("tracking", [None, (1.5, 2.5)])
def test_lyapunov_derivative_of_the_full_loop_with_coupling_matches_the_theory(
    tracking: tuple[float, float] | None,
) -> None:
    q, qd, current, f_art = states(200, seed=8)
    current = current / 5.0  # keep η moderate so the difference quotient is well conditioned
    gains = RobustGains(tracking=tracking, coupling=True)
    v_dot, expected, _ = _closed_loop_rate(q, qd, current, f_art, gains)
    scale = np.abs(expected) + 1.0
    np.testing.assert_array_less(np.abs(v_dot - expected), 1e-6 * scale)


def test_without_coupling_the_lyapunov_derivative_keeps_the_cross_term() -> None:
    q, qd, current, f_art = states(200, seed=9)
    current = current / 5.0
    gains = RobustGains(coupling=False)
    v_dot, expected, out = _closed_loop_rate(q, qd, current, f_art, gains)
    cross = np.sum(out.a * MOTORS.torque(out.eta), -1)  # aᵀ K_1 η, no longer cancelled
    scale = np.abs(expected) + np.abs(cross) + 1.0
    np.testing.assert_array_less(np.abs(v_dot - expected - cross), 1e-6 * scale)
    assert np.max(np.abs(cross)) > 1.0


def test_closed_loop_with_exact_model_and_no_force_brings_the_arm_to_rest() -> None:
    gains = RobustGains()

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        q, qd, current, z = x[0:2], x[2:4], x[4:6], x[6:8]
        out = control(q, qd, current, z, np.zeros(2), nominal=EXACT, gains=gains)
        qdd = ARM.forward_dynamics(q, qd, MOTORS.torque(current))
        di = MOTORS.current_rate(current, qd, out.voltage)
        return np.concatenate([qd, qdd, di, out.i_d_rate])

    q0, qd0 = np.array([1.6, 0.1]), np.array([0.8, -1.0])
    i0 = control(q0, qd0, np.zeros(2), np.zeros(2), np.zeros(2), nominal=EXACT, gains=gains).i_d
    x0 = np.concatenate([q0, qd0, i0, i0])
    sol = solve_ivp(rhs, (0.0, 3.0), x0, method="LSODA", rtol=1e-8, atol=1e-9)
    assert sol.success
    q, qd, current = sol.y[0:2].T, sol.y[2:4].T, sol.y[4:6].T
    i_d = control(q, qd, current, sol.y[6:8].T, np.zeros(2), nominal=EXACT, gains=gains).i_d
    v = lyapunov(q, -qd, i_d - current, arm=ARM, motors=MOTORS)
    assert v[-1] < 1e-3 * v[0]
    assert np.linalg.norm(qd[-1]) < 0.05


# --------------------------------------------------------------------------- the lean controller

FIELDS = ("a", "i_d", "i_d_rate", "eta", "voltage", "gamma1", "gamma2")
GAIN_SETS = {
    "default": RobustGains(),
    "no coupling": RobustGains(coupling=False, rho1=(0.0, 4.0), rho2=0.0),
    "tracking": RobustGains(tracking=(2.0, 1.5), eps1=2.0),
}


@pytest.mark.parametrize("torque_only", [False, True])
@pytest.mark.parametrize("limits", [False, True])
@pytest.mark.parametrize("name", sorted(GAIN_SETS))
def test_controller_matches_the_equations_of_design_section_3(
    name: str, limits: bool, torque_only: bool
) -> None:
    motors = Motors(voltage_limit=40.0, current_limit=8.0) if limits else MOTORS
    arm = TwoLinkArm.uniform_rods(payload=0.3, viscous=(0.6, 0.3), coulomb=(0.4, 0.2))
    nominal = NominalModel.from_plant(arm, motors, mass_factor=0.9, resistance=1.1, ke=1.05)
    gains = GAIN_SETS[name]
    controller = RobustController(nominal, gains, kind="torque_only" if torque_only else "paper")
    q, qd, current, f_art = states(40, seed=5)
    z = current[::-1].copy()
    got = controller(q, qd, current, z, f_art, q_goal=GOAL)
    clipped = 0
    for k in range(len(q)):
        x = np.concatenate([q[k], qd[k], current[k], z[k]])
        want = oracles.control(nominal, gains, x, f_art[k], GOAL, torque_only=torque_only)
        for field in FIELDS:
            np.testing.assert_allclose(
                getattr(got, field)[k], want[field], rtol=1e-11, atol=1e-9, err_msg=field
            )
        clipped += int(np.any(np.abs(want["voltage"]) == 40.0))
    assert clipped > 0 or not limits  # the limits were reached


@pytest.mark.parametrize("name", sorted(GAIN_SETS))
def test_each_state_of_a_batch_gets_the_numbers_it_gets_alone(name: str) -> None:
    q, qd, current, f_art = states(24, seed=6)
    z = 0.5 * current
    shaped = [x.reshape(2, 3, 4, 2) for x in (q, qd, current, z, f_art)]
    batch = control(*shaped, nominal=EXACT, gains=GAIN_SETS[name], q_goal=GOAL)
    for b in (0, 5, 23):
        one = control(
            q[b], qd[b], current[b], z[b], f_art[b], nominal=EXACT, gains=GAIN_SETS[name],
            q_goal=GOAL,
        )
        for field in FIELDS:
            got = getattr(batch, field).reshape(24, 2)[b]
            np.testing.assert_array_equal(got, getattr(one, field), field)
