"""The Python face of the plant: shapes, errors, equilibrium, linearization, energy."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import twmr
from twmr.exceptions import ConfigError, InputError, InputTypeError, NumericalError, TwmrError


@pytest.fixture(scope="module")
def plant():
    return twmr.Plant(twmr.RobotParams())


def test_outputs_are_numpy_of_the_documented_shapes(plant):
    x = np.array([0.0, 0.0, 0.1, 1.4, 0.2, 0.1, 0.0, 0.0])
    tau = [0.1, 0.1, 0.0]
    assert plant.mass_matrix(x[:4]).shape == (4, 4)
    assert plant.bias(x[:4], x[4:]).shape == (4,)
    assert plant.input_matrix().shape == (4, 3)
    assert plant.dynamics(x, tau).shape == (8,)
    assert plant.step(x, tau, 1e-3).dtype == np.float64
    a, b = plant.linearize(x, tau)
    assert a.shape == (8, 8) and b.shape == (8, 3)
    xs = plant.rollout(x, tau, 1e-3, 10)
    assert xs.shape == (11, 8) and np.array_equal(xs[0], x)
    s, pose = plant.step_with_pose(x, [0.0, 0.0], tau, 1e-3)
    assert s.shape == (8,) and pose.shape == (2,)
    assert isinstance(plant.params, twmr.RobotParams)


def test_dynamics_first_half_is_the_velocity(plant):
    x = np.arange(8.0) / 10
    assert np.array_equal(plant.dynamics(x, [0, 0, 0])[:4], x[4:])


def test_bias_is_coriolis_plus_gravity(plant):
    q, qd = np.array([0.0, 0.3, 0.2, 1.0]), np.array([0.5, -1.0, 2.0, 0.4])
    np.testing.assert_allclose(plant.bias(q, qd), plant.coriolis(q, qd) + plant.gravity(q))


BAD_ARRAYS = [
    ([0.0] * 7, InputError, "length 8"),
    (np.zeros((2, 8)), InputError, "1-D"),
    ([0.0] * 7 + [math.nan], InputError, "non-finite.*index 7"),
    ([0.0] * 7 + [math.inf], InputError, "non-finite"),
    ("abcdefgh", InputTypeError, "sequence of 8"),
    (None, InputTypeError, "state"),
    ({"a": 1}, InputTypeError, "state"),
]


@pytest.mark.parametrize(("state", "kind", "message"), BAD_ARRAYS)
def test_bad_arrays_raise_documented_exceptions(plant, state, kind, message):
    with pytest.raises(kind, match=message) as info:
        plant.step(state, [0, 0, 0], 1e-3)
    # Never a PanicException: the documented tree, under ValueError/TypeError.
    assert isinstance(info.value, TwmrError)
    assert isinstance(info.value, (ValueError, TypeError))
    assert type(info.value).__name__ != "PanicException"


def test_bad_scalars_and_options(plant):
    x = np.zeros(8)
    with pytest.raises(InputError, match="dt"):
        plant.step(x, [0, 0, 0], 0.0)
    with pytest.raises(InputError, match="dt"):
        plant.step(x, [0, 0, 0], math.nan)
    with pytest.raises(ConfigError, match="integrator.*rk4"):
        plant.step(x, [0, 0, 0], 1e-3, method="euler")
    with pytest.raises(InputError, match="push"):
        plant.dynamics(x, [0, 0, 0], push_force=math.inf)
    with pytest.raises(InputError, match="tau"):
        plant.dynamics(x, [0, 0])
    with pytest.raises(TypeError):
        twmr.Plant("not params")
    with pytest.raises(TypeError):
        plant.dynamics(x, [0, 0, 0], 1.0)  # push_force is keyword-only


def test_equilibrium_balances_the_load(plant):
    # sin(theta_p) = b1/a1: 3 kg at 0.4 m with the arm horizontal leans the
    # body back by 18.7 degrees (docs/model.md section 4); nothing moves there.
    x0, tau0 = plant.equilibrium()
    assert math.degrees(x0[2]) == pytest.approx(-18.66, abs=0.01)
    assert x0[2] + x0[3] == pytest.approx(math.pi / 2)
    assert np.abs(plant.dynamics(x0, tau0)).max() < 1e-12
    x_free, _ = plant.equilibrium(load_mass=0.0)
    assert x_free[2] < 0 and x_free[2] > x0[2]
    with pytest.raises(NumericalError, match="equilibrium"):
        twmr.Plant(twmr.RobotParams(load_distance=2.0)).equilibrium(load_mass=30.0)


def test_linearization_matches_finite_differences(plant):
    # The core differentiates the dynamics exactly with dual numbers; central
    # differences agree to their own truncation error, O(h^2).
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = rng.uniform(-1, 1, 8)
        tau = rng.uniform(-1, 1, 3)
        a, b = plant.linearize(x, tau)
        h = 1e-6
        fd_a = np.column_stack(
            [
                (plant.dynamics(x + h * e, tau) - plant.dynamics(x - h * e, tau)) / (2 * h)
                for e in np.eye(8)
            ]
        )
        fd_b = np.column_stack(
            [
                (plant.dynamics(x, tau + h * e) - plant.dynamics(x, tau - h * e)) / (2 * h)
                for e in np.eye(3)
            ]
        )
        np.testing.assert_allclose(a, fd_a, atol=1e-6)
        np.testing.assert_allclose(b, fd_b, atol=1e-6)


def test_energy_drift_tumbling_rk4(plant):
    # tau = 0, no friction: T + V is conserved by the physics; RK4 at 1 ms over
    # 10 s of a tumbling motion must keep the relative drift below 1e-6.
    x0 = np.array([0.0, 0.0, 0.3, -0.5, 1.0, 2.0, 6.0, -4.0])
    xs = plant.rollout(x0, [0, 0, 0], 1e-3, 10_000)
    e = np.array([plant.energy(x) for x in xs[::10]])
    assert np.abs(np.diff(xs[:, 2])).max() > 1e-3  # it does move
    assert np.abs(e - e[0]).max() / abs(e[0]) < 1e-6


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.floats(-3, 3), min_size=8, max_size=8),
    st.lists(st.floats(-1.25, 1.25), min_size=3, max_size=3),
    st.sampled_from(["rk4", "semi_implicit_euler"]),
)
def test_steps_are_bit_identical(x, tau, method):
    plant = twmr.Plant()
    a = plant.step(x, tau, 2.5e-4, method)
    b = plant.step(np.array(x), np.array(tau), 2.5e-4, method)
    assert a.tobytes() == b.tobytes()
    np.testing.assert_array_equal(plant.rollout(x, tau, 2.5e-4, 1, method)[1], a)


def test_load_change_changes_gravity_moment(plant):
    q = np.array([0.0, 0.0, 0.0, math.pi / 2])
    g0 = plant.with_load_mass(0.0).gravity(q)
    g3 = plant.gravity(q)
    # G4 = b1 = -(m_a l_a + m_l l_l) g: the 3 kg at 0.4 m adds -11.77 N m.
    assert g3[3] - g0[3] == pytest.approx(-3.0 * 0.4 * 9.81)
