"""DC joint motors (the kernels, through Motors): the armature equation, hand values, steady
state, electro-mechanical power balance."""

from __future__ import annotations

import numpy as np
import oracles
import pytest
from scipy.integrate import solve_ivp

from fuzzyrled.errors import InputError, RulesetError
from plant.arm import TwoLinkArm
from plant.motor import Motors

SMALL = Motors(gear=(10.0, 20.0), kt=(0.5, 0.25), ke=(0.4, 0.2), resistance=(2.0, 4.0),
               inductance=(0.5, 0.25))


def test_torque_is_gear_times_torque_constant_times_current() -> None:
    np.testing.assert_allclose(SMALL.torque([2.0, -4.0]), [10.0, -20.0])
    np.testing.assert_allclose(Motors().torque([1.0, 1.0]), [107.815 * 0.26, 53.7063 * 0.26])


def test_current_rate_matches_hand_values() -> None:
    # joint 1: (12 − 0.5 − 2·1 − 10·0.4·2) / 0.5 = (12 − 0.5 − 2 − 8) / 0.5 = 3
    # joint 2: (−3 − 0 − 4·(−0.5) − 20·0.2·(−1)) / 0.25 = (−3 + 2 + 4) / 0.25 = 12
    rate = SMALL.current_rate([1.0, -0.5], [2.0, -1.0], [12.0, -3.0], u_d=[0.5, 0.0])
    np.testing.assert_allclose(rate, [3.0, 12.0])


def test_current_rate_vanishes_at_the_steady_state_current() -> None:
    rng = np.random.default_rng(0)
    qd = rng.normal(size=(100, 2))
    u = rng.uniform(-50.0, 50.0, size=(100, 2))
    for motors in (SMALL, Motors()):
        gear, ke, r = (np.asarray(v) for v in (motors.gear, motors.ke, motors.resistance))
        steady = (u - gear * ke * qd) / r
        np.testing.assert_allclose(motors.current_rate(steady, qd, u), 0.0, atol=1e-9)


def test_current_relaxes_to_steady_state_with_the_electrical_pole() -> None:
    # With q̇ and u frozen, I(t) = I_ss + (I_0 − I_ss) exp(−R t / L) solves the circuit.
    motors = Motors()
    qd, u, i0 = np.array([0.2, -0.1]), np.array([10.0, -4.0]), np.array([0.0, 1.0])
    i_ss = (u - np.asarray(motors.gear) * np.asarray(motors.ke) * qd) / np.asarray(
        motors.resistance)
    t = np.linspace(0.0, 0.02, 7)[:, None]
    pole = motors.electrical_pole
    current = i_ss + (i0 - i_ss) * np.exp(-pole * t)
    expected_rate = -pole * (i0 - i_ss) * np.exp(-pole * t)
    np.testing.assert_allclose(motors.current_rate(current, qd, u), expected_rate, atol=1e-9)
    np.testing.assert_allclose(pole, [1.6 / 4.8e-3] * 2)


def test_torque_and_current_rate_match_the_armature_equation_at_random_states() -> None:
    rng = np.random.default_rng(3)
    current, qd = rng.normal(0, 10, (100, 2)), rng.normal(0, 2, (100, 2))
    u, u_d = rng.normal(0, 40, (100, 2)), rng.normal(0, 1, (100, 2))
    for motors in (SMALL, Motors(), Motors(ke=(0.2, 0.3), resistance=(1.5, 1.7))):
        np.testing.assert_allclose(
            motors.torque(current), oracles.motor_torque(motors, current), rtol=1e-15
        )
        np.testing.assert_allclose(
            motors.current_rate(current, qd, u, u_d=u_d),
            oracles.current_rate(motors, current, qd, u, u_d), rtol=1e-12, atol=1e-9,
        )


def test_scaled_multiplies_the_electrical_constants_and_keeps_gear_and_limits() -> None:
    base = Motors(voltage_limit=48.0, current_limit=20.0)
    nominal = base.scaled(resistance=1.1, inductance=0.9, ke=1.2, kt=0.8)
    assert nominal.resistance == pytest.approx((1.76, 1.76))
    assert nominal.inductance == pytest.approx((4.32e-3, 4.32e-3))
    assert nominal.ke == pytest.approx((0.312, 0.312))
    assert nominal.kt == pytest.approx((0.208, 0.208))
    assert (nominal.gear, nominal.voltage_limit, nominal.current_limit) == (
        base.gear, 48.0, 20.0)
    assert base.scaled() == base


def test_batch_axes_broadcast_and_scalar_disturbance_is_accepted() -> None:
    rate = Motors().current_rate(np.zeros((3, 4, 2)), [0.1, 0.2], [1.0, 2.0], u_d=0.5)
    assert rate.shape == (3, 4, 2)
    np.testing.assert_allclose(rate[1, 2], Motors().current_rate([0, 0], [0.1, 0.2], [1.0, 2.0],
                                                                 u_d=[0.5, 0.5]))


def test_invalid_motor_parameters_are_reported_with_their_field() -> None:
    with pytest.raises(RulesetError, match=r"resistance\[1\]: expected a positive number") as info:
        Motors(resistance=(1.0, 0.0), voltage_limit=-1.0)
    assert [i.path for i in info.value.issues] == [("resistance", 1), ("voltage_limit",)]
    with pytest.raises(InputError, match="voltage"):
        Motors().current_rate([0.0, 0.0], [0.0, 0.0], [1.0, 2.0, 3.0])


# --------------------------------------------------------------------------- power balance
# Total energy E = T + P + ½ Iᵀ L I. Along the dynamics
#   dE/dt = u·I − R‖I‖² − q̇ᵀF(q̇) − q̇ᵀτ_d − u_d·I + q̇ᵀ N (K_T − K_e) I,
# so the motor's back-EMF power N K_e q̇·I equals its mechanical power τ·q̇ = N K_T I·q̇ only when
# K_e = K_T (SI units): the balance tests use K_e = K_T; the last test checks the mismatch term.

ARM = TwoLinkArm(payload=0.6, viscous=(0.8, 0.4), coulomb=(0.5, 0.3), coulomb_velocity=0.05)
MOTORS = Motors(gear=(107.815, 53.7063), kt=(0.26, 0.26), ke=(0.26, 0.26))


def _voltage(t: np.ndarray | float) -> np.ndarray:
    t = np.asarray(t, dtype=float)[..., None]
    return np.concatenate([20.0 * np.sin(3.0 * t), -12.0 * np.cos(2.0 * t) + 4.0], -1)


def _tau_d(t: np.ndarray | float) -> np.ndarray:
    t = np.asarray(t, dtype=float)[..., None]
    return np.concatenate([2.0 * np.sin(t), -1.5 * np.cos(5.0 * t)], -1)


def _state_derivative(arm: TwoLinkArm, motors: Motors, t: np.ndarray | float,
                      x: np.ndarray) -> np.ndarray:
    q, qd, current = x[..., 0:2], x[..., 2:4], x[..., 4:6]
    qdd = arm.forward_dynamics(q, qd, motors.torque(current), _tau_d(t))
    di = motors.current_rate(current, qd, _voltage(t))
    return np.concatenate([qd, qdd, di], -1)


def _energy(arm: TwoLinkArm, motors: Motors, x: np.ndarray) -> np.ndarray:
    q, qd, current = x[..., 0:2], x[..., 2:4], x[..., 4:6]
    magnetic = 0.5 * np.sum(np.asarray(motors.inductance) * current**2, -1)
    return arm.kinetic_energy(q, qd) + arm.potential_energy(q) + magnetic


def _supplied_power(arm: TwoLinkArm, motors: Motors, t: np.ndarray | float,
                    x: np.ndarray) -> np.ndarray:
    qd, current = x[..., 2:4], x[..., 4:6]
    u = _voltage(t)
    return (np.sum(u * current, -1) - np.sum(np.asarray(motors.resistance) * current**2, -1)
            - np.sum(qd * arm.friction(qd), -1) - np.sum(qd * _tau_d(t), -1))


def _random_states(n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    t = rng.uniform(0.0, 5.0, size=n)
    x = np.concatenate([rng.uniform(-np.pi, np.pi, (n, 2)), rng.uniform(-2.0, 2.0, (n, 2)),
                        rng.uniform(-20.0, 20.0, (n, 2))], -1)
    return t, x


def test_power_balance_holds_pointwise_along_the_state_derivative() -> None:
    t, x = _random_states(300)
    xdot = _state_derivative(ARM, MOTORS, t, x)
    h = 1e-7  # central difference of E along ẋ (t frozen: E has no explicit time dependence)
    de_dt = (_energy(ARM, MOTORS, x + h * xdot) - _energy(ARM, MOTORS, x - h * xdot)) / (2 * h)
    supplied = _supplied_power(ARM, MOTORS, t, x)
    scale = np.abs(supplied) + np.sum(np.abs(_voltage(t) * x[:, 4:6]), -1)
    np.testing.assert_array_less(np.abs(de_dt - supplied), 1e-6 * scale)


def test_power_balance_holds_integrated_over_a_driven_trajectory() -> None:
    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        x = y[:6]
        return np.concatenate([_state_derivative(ARM, MOTORS, t, x),
                               [_supplied_power(ARM, MOTORS, t, x)]])

    y0 = np.array([1.6, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
    # The armature circuit is mildly stiff (R/L ≈ 333 1/s): LSODA at a tight tolerance.
    sol = solve_ivp(rhs, (0.0, 1.5), y0, method="LSODA", rtol=1e-11, atol=1e-11)
    assert sol.success
    x, work = sol.y[:6].T, sol.y[6]
    energy = _energy(ARM, MOTORS, x)
    # Relative to the energy that flowed through the system (the integral of |u·I| is larger).
    flow = np.max(np.abs(energy - energy[0])) + np.max(np.abs(work))
    assert np.max(np.abs(energy - energy[0] - work)) < 1e-7 * flow
    assert np.ptp(x[:, 0]) > 0.1 and np.max(np.abs(x[:, 4:6])) > 1.0  # arm moved, current flowed


def test_back_emf_constant_different_from_torque_constant_breaks_the_balance_by_the_gear_term(
) -> None:
    skewed = Motors(kt=(0.26, 0.26), ke=(0.2, 0.3))
    t, x = _random_states(100)
    xdot = _state_derivative(ARM, skewed, t, x)
    h = 1e-7
    de_dt = (_energy(ARM, skewed, x + h * xdot) - _energy(ARM, skewed, x - h * xdot)) / (2 * h)
    gear = np.asarray(skewed.gear)
    mismatch = np.sum(x[:, 2:4] * gear * (np.asarray(skewed.kt) - np.asarray(skewed.ke))
                      * x[:, 4:6], -1)
    supplied = _supplied_power(ARM, skewed, t, x)
    scale = np.abs(supplied) + np.abs(mismatch) + np.sum(np.abs(_voltage(t) * x[:, 4:6]), -1)
    np.testing.assert_array_less(np.abs(de_dt - supplied - mismatch), 1e-6 * scale)
    assert np.max(np.abs(mismatch)) > 1.0  # the term is not negligible


def test_current_rate_of_differently_shaped_arguments_broadcasts_elementwise() -> None:
    m = Motors(resistance=(1.5, 1.7), inductance=(4e-3, 5e-3))
    rng = np.random.default_rng(0)
    current, voltage = rng.normal(size=(6, 2)), rng.normal(size=(2,))
    qd = rng.normal(size=(3, 1, 2))
    got = m.current_rate(current, qd, voltage, u_d=0.25)
    assert got.shape == (3, 6, 2)
    want = oracles.current_rate(m, current, qd, voltage, np.full(2, 0.25))
    np.testing.assert_allclose(got, want, rtol=1e-13)
    # and the torque of a batch is that of each state, whatever shapes came before
    np.testing.assert_array_equal(m.torque(current)[4], m.torque(current[4]))
