"""Rigid-link dynamics of the 2-link arm (the kernels, through TwoLinkArm): textbook oracles,
invariants, hand values, finite differences, MuJoCo."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import oracles
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from fuzzyrled.errors import InputError, RulesetError
from plant.arm import TwoLinkArm

ARMS = {
    "point_masses": TwoLinkArm(),
    "point_masses_payload": TwoLinkArm(payload=1.7),
    "uniform_rods": TwoLinkArm.uniform_rods(),
    "uniform_rods_payload": TwoLinkArm.uniform_rods(lengths=(1.0, 1.3), masses=(4.0, 1.5),
                                                    payload=0.9),
    "general": TwoLinkArm(lengths=(0.9, 1.4), masses=(2.0, 1.0), com=(0.3, 0.8),
                          inertias=(0.05, 0.2), payload=0.4, g=9.81),
}


def random_states(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, size=(n, 2))
    qd = rng.uniform(-3.0, 3.0, size=(n, 2))
    return q, qd


# --------------------------------------------------------------------------- textbook oracles


@pytest.mark.parametrize("name", sorted(ARMS))
def test_mass_coriolis_gravity_and_friction_match_the_point_jacobian_formulas(name: str) -> None:
    arm = replace(ARMS[name], viscous=(0.7, 0.2), coulomb=(0.4, 0.9))
    q, qd = random_states(60, seed=20)
    m, c = arm.mass_matrix(q), arm.coriolis(q, qd)
    g, f = arm.gravity(q), arm.friction(qd)
    for k in range(len(q)):
        np.testing.assert_allclose(m[k], oracles.mass_matrix(arm, q[k]).real, rtol=1e-13,
                                   atol=1e-13)
        np.testing.assert_allclose(c[k], oracles.coriolis(arm, q[k], qd[k]), rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(g[k], oracles.gravity(arm, q[k]), rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(f[k], oracles.friction(arm, qd[k]), rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_energies_match_the_sums_over_the_bodies(name: str) -> None:
    arm = ARMS[name]
    q, qd = random_states(60, seed=21)
    kinetic, potential = arm.kinetic_energy(q, qd), arm.potential_energy(q)
    for k in range(len(q)):
        assert kinetic[k] == pytest.approx(oracles.kinetic_energy(arm, q[k], qd[k]), rel=1e-12)
        assert potential[k] == pytest.approx(
            oracles.potential_energy(arm, q[k]), rel=1e-12, abs=1e-12
        )


@pytest.mark.parametrize("name", sorted(ARMS))
def test_forward_and_inverse_dynamics_match_the_general_linear_solve(name: str) -> None:
    arm = replace(ARMS[name], viscous=(0.3, 0.2), coulomb=(0.5, 0.1))
    rng = np.random.default_rng(11)
    q, qd = random_states(60, seed=11)
    tau = rng.normal(scale=30.0, size=(60, 2))
    tau_d = rng.normal(size=(60, 2))
    qdd = arm.forward_dynamics(q, qd, tau, tau_d)
    for k in range(len(q)):
        np.testing.assert_allclose(
            qdd[k], oracles.forward_dynamics(arm, q[k], qd[k], tau[k], tau_d[k]), rtol=1e-10,
            atol=1e-10,
        )
    np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd, tau_d), tau, atol=1e-9)


def test_forward_kinematics_matches_the_oracle() -> None:
    arm = ARMS["general"]
    q, _ = random_states(50, seed=22)
    elbow, tip = arm.forward_kinematics(q)
    for k in range(len(q)):
        want_elbow, want_tip = oracles.kinematics(arm, q[k])
        np.testing.assert_allclose(elbow[k], want_elbow, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(tip[k], want_tip, rtol=1e-14, atol=1e-14)


# --------------------------------------------------------------------------- mass matrix


@pytest.mark.parametrize("name", sorted(ARMS))
def test_mass_matrix_is_symmetric_positive_definite_at_random_states(name: str) -> None:
    arm = ARMS[name]
    q, _ = random_states(500)
    m = arm.mass_matrix(q)
    assert m.shape == (500, 2, 2)
    np.testing.assert_array_equal(m, np.swapaxes(m, -1, -2))
    assert np.all(np.linalg.eigvalsh(m) > 0.0)


@settings(deadline=None, max_examples=200)
@given(
    q1=st.floats(-10.0, 10.0),
    q2=st.floats(-10.0, 10.0),
    payload=st.floats(0.0, 20.0),
    m1=st.floats(0.01, 10.0),
    m2=st.floats(0.01, 10.0),
)
def test_mass_matrix_is_positive_definite_for_any_masses_and_payload(
    q1: float, q2: float, payload: float, m1: float, m2: float
) -> None:
    for arm in (
        TwoLinkArm(masses=(m1, m2), payload=payload),
        TwoLinkArm.uniform_rods(masses=(m1, m2), payload=payload),
    ):
        m = arm.mass_matrix([q1, q2])
        assert m[0, 0] > 0.0
        assert m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0] > 0.0


def test_mass_matrix_of_unit_point_masses_matches_hand_values() -> None:
    arm = TwoLinkArm(lengths=(1.0, 1.0), masses=(1.0, 1.0))
    # Straight arm: M11 = m1 l1² + m2 (l1 + l2)² = 5, M12 = m2 l2² + m2 l1 l2 = 2, M22 = m2 l2² = 1.
    np.testing.assert_allclose(arm.mass_matrix([0.3, 0.0]), [[5.0, 2.0], [2.0, 1.0]])
    # Elbow at 90°: the tip is at distance √2 from the base: M11 = 1 + 2 = 3, M12 = 1.
    np.testing.assert_allclose(arm.mass_matrix([0.3, np.pi / 2]), [[3.0, 1.0], [1.0, 1.0]],
                               atol=1e-15)


def test_mass_matrix_of_straight_uniform_rods_is_their_inertia_about_the_base() -> None:
    arm = TwoLinkArm.uniform_rods(lengths=(1.0, 1.0), masses=(3.0, 3.0))
    # Rod 1 about its end: m l²/3 = 1. Rod 2 spanning [1, 2] about the base: m (2³ − 1³)/3 = 7.
    # Rod 2 about joint 2: 1; coupling: J2 + l1 m2 l2/2 = 1 + 1.5.
    np.testing.assert_allclose(arm.mass_matrix([0.0, 0.0]), [[8.0, 2.5], [2.5, 1.0]])


def test_payload_adds_a_point_mass_at_the_tip() -> None:
    bare = TwoLinkArm(lengths=(1.0, 1.0), masses=(1.0, 1.0))
    loaded = bare.with_payload(2.0)
    assert loaded.payload == 2.0 and bare.payload == 0.0
    np.testing.assert_allclose(
        loaded.mass_matrix([0.0, 0.0]), TwoLinkArm(lengths=(1.0, 1.0), masses=(1.0, 3.0))
        .mass_matrix([0.0, 0.0])
    )


def test_uniform_rods_put_the_centre_of_mass_at_mid_length() -> None:
    rods = TwoLinkArm.uniform_rods(lengths=(1.2, 1.1), masses=(0.8, 2.3))
    assert rods.com == (0.6, 0.55)
    assert rods.inertias == pytest.approx((0.8 * 1.44 / 12, 2.3 * 1.21 / 12))


@pytest.mark.parametrize("name", ["point_masses", "point_masses_payload"])
def test_kinetic_energy_equals_that_of_the_point_masses_moving_along_the_kinematics(
    name: str,
) -> None:
    arm = ARMS[name]
    q, qd = random_states(200, seed=1)
    h = 1e-6
    elbow_p, tip_p = arm.forward_kinematics(q + h * qd)
    elbow_m, tip_m = arm.forward_kinematics(q - h * qd)
    v_elbow = (elbow_p - elbow_m) / (2 * h)
    v_tip = (tip_p - tip_m) / (2 * h)
    m1, m2 = arm.masses
    expected = 0.5 * m1 * np.sum(v_elbow**2, -1) + 0.5 * (m2 + arm.payload) * np.sum(v_tip**2, -1)
    np.testing.assert_allclose(arm.kinetic_energy(q, qd), expected, rtol=1e-8)


# --------------------------------------------------------------------------- Coriolis, gravity


@pytest.mark.parametrize("name", sorted(ARMS))
def test_mdot_minus_two_c_is_skew_symmetric(name: str) -> None:
    arm = ARMS[name]
    q, qd = random_states(300, seed=2)
    x = np.random.default_rng(3).normal(size=(300, 2))
    h = 1e-5  # central difference along q̇: truncation O(h²) ~ 1e-10, rounding ~ 1e-11
    mdot = (arm.mass_matrix(q + h * qd) - arm.mass_matrix(q - h * qd)) / (2 * h)
    n = mdot - 2.0 * arm.coriolis(q, qd)
    quad = np.einsum("ni,nij,nj->n", x, n, x)
    np.testing.assert_allclose(quad, 0.0, atol=1e-7)
    np.testing.assert_allclose(n + np.swapaxes(n, -1, -2), 0.0, atol=1e-7)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_coriolis_torque_follows_from_lagrange_equations(name: str) -> None:
    # d/dt(M q̇) − ∂T/∂q = M q̈ + (Ṁ q̇ − ∂T/∂q), so C q̇ = Ṁ q̇ − ∇_q T (finite differences).
    arm = ARMS[name]
    q, qd = random_states(300, seed=4)
    h = 1e-5
    mdot = (arm.mass_matrix(q + h * qd) - arm.mass_matrix(q - h * qd)) / (2 * h)
    grad_t = np.stack(
        [
            (arm.kinetic_energy(q + h * e, qd) - arm.kinetic_energy(q - h * e, qd)) / (2 * h)
            for e in np.eye(2)
        ],
        -1,
    )
    expected = np.einsum("nij,nj->ni", mdot, qd) - grad_t
    actual = np.einsum("nij,nj->ni", arm.coriolis(q, qd), qd)
    np.testing.assert_allclose(actual, expected, atol=1e-6)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_gravity_is_the_gradient_of_the_potential_energy(name: str) -> None:
    arm = ARMS[name]
    q, _ = random_states(300, seed=5)
    h = 1e-6
    grad_p = np.stack(
        [(arm.potential_energy(q + h * e) - arm.potential_energy(q - h * e)) / (2 * h)
         for e in np.eye(2)],
        -1,
    )
    np.testing.assert_allclose(arm.gravity(q), grad_p, atol=1e-7)


def test_potential_energy_is_weight_times_height_of_the_point_masses() -> None:
    arm = ARMS["point_masses_payload"]
    q, _ = random_states(100, seed=6)
    elbow, tip = arm.forward_kinematics(q)
    m1, m2 = arm.masses
    expected = arm.g * (m1 * elbow[:, 1] + (m2 + arm.payload) * tip[:, 1])
    np.testing.assert_allclose(arm.potential_energy(q), expected, rtol=1e-12, atol=1e-12)


def test_gravity_and_potential_match_hand_values_for_the_default_arm() -> None:
    arm = TwoLinkArm()
    # Arm pointing up: P = g (m1 l1 + m2 (l1 + l2)) = 9.8 (0.96 + 5.29), no torque.
    assert float(arm.potential_energy([np.pi / 2, 0.0])) == pytest.approx(9.8 * 6.25)
    np.testing.assert_allclose(arm.gravity([np.pi / 2, 0.0]), 0.0, atol=1e-12)
    # Horizontal: G1 = g (m1 l1 + m2 (l1 + l2)) = 61.25, G2 = g m2 l2 = 24.794.
    np.testing.assert_allclose(arm.gravity([0.0, 0.0]), [61.25, 24.794])
    assert float(arm.potential_energy([0.0, 0.0])) == 0.0


def test_friction_is_viscous_plus_smoothed_coulomb() -> None:
    arm = TwoLinkArm(viscous=(2.0, 0.5), coulomb=(1.0, 3.0), coulomb_velocity=0.01)
    np.testing.assert_allclose(arm.friction([0.0, 0.0]), [0.0, 0.0])
    np.testing.assert_allclose(arm.friction([1.0, -2.0]), [3.0, -4.0])  # tanh(100) = 1
    np.testing.assert_allclose(arm.friction([0.01, 0.0]), [0.02 + np.tanh(1.0), 0.0])
    qd = np.random.default_rng(7).normal(size=(50, 2))
    np.testing.assert_allclose(arm.friction(-qd), -arm.friction(qd))
    assert np.all(qd * arm.friction(qd) >= 0.0)  # friction dissipates


# --------------------------------------------------------------------------- kinematics


def test_forward_kinematics_matches_hand_values() -> None:
    arm = TwoLinkArm()
    elbow, tip = arm.forward_kinematics(np.array([[0.0, 0.0], [np.pi / 2, 0.0],
                                                  [np.pi / 2, -np.pi / 2], [np.pi, np.pi]]))
    np.testing.assert_allclose(elbow, [[1.2, 0.0], [0.0, 1.2], [0.0, 1.2], [-1.2, 0.0]],
                               atol=1e-12)
    np.testing.assert_allclose(tip, [[2.3, 0.0], [0.0, 2.3], [1.1, 1.2], [-0.1, 0.0]],
                               atol=1e-12)


def test_forward_kinematics_keeps_link_lengths() -> None:
    arm = ARMS["general"]
    q, _ = random_states(100, seed=8)
    elbow, tip = arm.forward_kinematics(q)
    np.testing.assert_allclose(np.linalg.norm(elbow, axis=-1), 0.9)
    np.testing.assert_allclose(np.linalg.norm(tip - elbow, axis=-1), 1.4)


# --------------------------------------------------------------------------- dynamics


def test_gravity_torque_holds_the_arm_still() -> None:
    arm = ARMS["general"]
    q, _ = random_states(100, seed=10)
    np.testing.assert_allclose(arm.forward_dynamics(q, np.zeros(2), arm.gravity(q)), 0.0,
                               atol=1e-12)


def test_batch_axes_broadcast_and_a_single_state_keeps_its_shape() -> None:
    arm = TwoLinkArm()
    q = np.zeros((4, 3, 2))
    assert arm.mass_matrix(q).shape == (4, 3, 2, 2)
    assert arm.coriolis(q, [1.0, 0.5]).shape == (4, 3, 2, 2)
    assert arm.forward_dynamics(q, [1.0, 0.5], [0.0, 0.0]).shape == (4, 3, 2)
    assert arm.kinetic_energy(q, [1.0, 0.5]).shape == (4, 3)
    assert arm.forward_dynamics([0.1, 0.2], [0.0, 0.0], [1.0, 1.0]).shape == (2,)
    assert arm.kinetic_energy([0.1, 0.2], [1.0, 0.0]).shape == ()
    assert arm.forward_kinematics(q)[1].shape == (4, 3, 2)
    one = arm.forward_dynamics([[0.1, 0.2]], [[0.3, 0.4]], [[1.0, 1.0]])
    many = arm.forward_dynamics(np.tile([0.1, 0.2], (5, 1)), [0.3, 0.4], [1.0, 1.0])
    assert one.shape == (1, 2)
    np.testing.assert_allclose(many, np.broadcast_to(one, (5, 2)))


def _arm_rhs(arm: TwoLinkArm):  # type: ignore[no-untyped-def]
    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        qdd = arm.forward_dynamics(x[:2], x[2:], [0.0, 0.0])
        return np.concatenate([x[2:], qdd])

    return rhs


@pytest.mark.parametrize("name", ["point_masses_payload", "uniform_rods", "general"])
def test_unforced_frictionless_arm_conserves_energy(name: str) -> None:
    arm = ARMS[name]
    x0 = np.array([0.3, 1.0, 1.5, -2.0])
    sol = solve_ivp(_arm_rhs(arm), (0.0, 3.0), x0, method="DOP853", rtol=1e-10, atol=1e-12,
                    dense_output=False)
    assert sol.success
    q, qd = sol.y[:2].T, sol.y[2:].T
    energy = arm.kinetic_energy(q, qd) + arm.potential_energy(q)
    # Scale: initial kinetic energy plus the half-range of the potential, Σ m g r.
    scale = float(arm.kinetic_energy(x0[:2], x0[2:])) + float(
        np.max(np.abs(arm.potential_energy(np.array([[np.pi / 2, 0.0]]))))
    )
    assert np.max(np.abs(energy - energy[0])) / scale < 1e-7
    assert np.ptp(q[:, 1]) > 0.5  # it really moved


# --------------------------------------------------------------------------- MuJoCo


def _mjcf(arm: TwoLinkArm) -> str:
    l1, l2 = arm.lengths
    m1, m2 = arm.masses
    r1, r2 = arm.com if arm.com is not None else arm.lengths
    i1, i2 = arm.inertias if arm.inertias is not None else (0.0, 0.0)
    tiny = 1e-12  # MuJoCo needs a positive inertia; its effect on M is ~1e-12
    payload = ""
    if arm.payload > 0:
        payload = (f'<body pos="{l2!r} 0 0"><inertial pos="0 0 0" mass="{arm.payload!r}" '
                   f'diaginertia="{tiny} {tiny} {tiny}"/></body>')
    return f"""
<mujoco>
  <option gravity="0 {-arm.g!r} 0"/>
  <worldbody>
    <body pos="0 0 0">
      <joint type="hinge" axis="0 0 1" pos="0 0 0"/>
      <inertial pos="{r1!r} 0 0" mass="{m1!r}" diaginertia="{tiny} {i1 + tiny!r} {i1 + tiny!r}"/>
      <body pos="{l1!r} 0 0">
        <joint type="hinge" axis="0 0 1" pos="0 0 0"/>
        <inertial pos="{r2!r} 0 0" mass="{m2!r}"
                  diaginertia="{tiny} {i2 + tiny!r} {i2 + tiny!r}"/>
        {payload}
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.mark.parametrize("name", sorted(ARMS))
def test_mass_matrix_and_bias_forces_agree_with_mujoco(name: str) -> None:
    mujoco = pytest.importorskip("mujoco")
    arm = ARMS[name]
    model = mujoco.MjModel.from_xml_string(_mjcf(arm))
    data = mujoco.MjData(model)
    q, qd = random_states(50, seed=13)
    m_ours = arm.mass_matrix(q)
    bias_ours = np.einsum("nij,nj->ni", arm.coriolis(q, qd), qd) + arm.gravity(q)
    full = np.zeros((2, 2))
    column = np.zeros(2)
    for k in range(len(q)):
        data.qpos[:] = q[k]
        data.qvel[:] = qd[k]
        mujoco.mj_forward(model, data)
        for j, unit in enumerate(np.eye(2)):  # M e_j (mj_mulM is stable across MuJoCo versions)
            mujoco.mj_mulM(model, data, column, unit)
            full[:, j] = column
        np.testing.assert_allclose(m_ours[k], full, rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(bias_ours[k], data.qfrc_bias, rtol=1e-8, atol=1e-8)


# --------------------------------------------------------------------------- errors


def test_invalid_parameters_are_all_reported_with_their_field() -> None:
    with pytest.raises(RulesetError, match=r"lengths\[0\]: expected a positive number") as info:
        TwoLinkArm(lengths=(-1.0, 1.0), masses=(0.0, 1.0), coulomb_velocity=0.0)
    paths = [issue.path for issue in info.value.issues]
    assert paths == [("lengths", 0), ("masses", 0), ("coulomb_velocity",)]


def test_a_link_without_inertia_about_its_joint_is_rejected() -> None:
    with pytest.raises(RulesetError, match="singular"):
        TwoLinkArm(com=(0.0, 0.5))


def test_a_joint_array_of_the_wrong_shape_is_rejected() -> None:
    with pytest.raises(InputError, match=r"q: expected an array of shape \(\.\.\., 2\)"):
        TwoLinkArm().mass_matrix([0.1, 0.2, 0.3])
    with pytest.raises(InputError, match="tau"):
        TwoLinkArm().forward_dynamics([0.1, 0.2], [0.0, 0.0], 1.0)


# --------------------------------------------------------------------------- lean hot paths


def test_forward_dynamics_of_a_batch_equals_each_state_alone_to_the_bit() -> None:
    arm = TwoLinkArm(payload=0.5, viscous=(2.0, 1.0), coulomb=(1.0, 0.5))
    rng = np.random.default_rng(3)
    q, qd, tau, tau_d = rng.uniform(-3.0, 3.0, (4, 64, 2))
    batch = arm.forward_dynamics(q, qd, tau, tau_d=tau_d)
    for b in range(0, 64, 9):
        np.testing.assert_array_equal(
            arm.forward_dynamics(q[b], qd[b], tau[b], tau_d=tau_d[b]), batch[b]
        )
    # the state slices a simulator passes (views of one (N, 8) array) give the same numbers
    x = np.concatenate([q, qd, tau, tau_d], axis=-1)
    sliced = arm.forward_dynamics(x[:, 0:2], x[:, 2:4], x[:, 4:6], tau_d=x[:, 6:8])
    np.testing.assert_array_equal(sliced, batch)


@pytest.mark.parametrize(
    ("q_shape", "qd_shape", "tau_d"),
    [((5, 2), (2,), 0.3), ((2,), (5, 2), [0.3, -0.1]), ((3, 1, 2), (4, 2), 0.0)],
)
def test_forward_dynamics_broadcasts_its_arguments_elementwise(
    q_shape: tuple[int, ...], qd_shape: tuple[int, ...], tau_d: object
) -> None:
    arm = ARMS["general"]
    rng = np.random.default_rng(4)
    q, qd = rng.uniform(-2.0, 2.0, q_shape), rng.uniform(-2.0, 2.0, qd_shape)
    tau = np.array([3.0, -1.0])
    got = arm.forward_dynamics(q, qd, tau, tau_d=tau_d)
    qb, qdb = np.broadcast_arrays(q, qd)
    assert got.shape == qb.shape
    tau_db = np.broadcast_to(np.asarray(tau_d, dtype=float), (2,))
    for index in np.ndindex(qb.shape[:-1]):
        want = oracles.forward_dynamics(arm, qb[index], qdb[index], tau, tau_db)
        np.testing.assert_allclose(got[index], want, rtol=1e-12, atol=1e-12)


def test_gravity_and_friction_of_any_batch_shape_match_single_states() -> None:
    arm = ARMS["general"]
    rng = np.random.default_rng(5)
    q = rng.uniform(-3.0, 3.0, (3, 4, 2))
    gravity, friction = arm.gravity(q), TwoLinkArm(viscous=(2.0, 1.0), coulomb=(1.0, 0.5))
    for index in [(0, 0), (2, 3), (1, 2)]:
        np.testing.assert_array_equal(arm.gravity(q[index]), gravity[index])
        np.testing.assert_array_equal(friction.friction(q[index]), friction.friction(q)[index])


