"""The LQR and MPC baselines (twmr.baselines)."""

import numpy as np
import pytest
import scipy.linalg

import twmr
from twmr.exceptions import ConfigError


def test_lqr_gain_solves_the_riccati_equation():
    # Our doubling algorithm against scipy's DARE, on the same model.
    d = twmr.LqrController().design()
    a, b, k = d["a"], d["b"][:, None], d["k"]
    c = twmr.LqrController()
    # The default weights.
    w = {"q_position": 1000, "q_pitch": 10, "q_velocity": 10, "q_pitch_rate": 1, "q_integral": 100}
    q = np.diag(list(w.values())).astype(float)
    x = scipy.linalg.solve_discrete_are(a, b, q, np.array([[0.01]]))
    np.testing.assert_allclose(d["riccati"], x, rtol=1e-6)
    k_ref = (b.T @ x @ a) / (0.01 + b.T @ x @ b)
    np.testing.assert_allclose(k, k_ref.ravel(), rtol=1e-6)
    assert np.abs(c.closed_loop_poles()).max() < 1.0


def test_lqr_tracks_the_paper_scenario_within_the_limits():
    r = twmr.simulate(twmr.scenarios.paper(), twmr.LqrController())
    m = r.metrics()
    assert not r.fallen and r.status["ok"]
    assert m["rms_position_error"] <= 0.10
    assert m["final_position_error"] <= 0.02
    assert np.all(np.abs(r.tau[:, :2]) <= twmr.RobotParams().wheel_torque_limit)
    # The same load estimate as the PFC reaches its model.
    assert abs(r.load_estimate[-1] - 3.0) < 0.3


def test_mpc_tracks_the_start_of_the_paper_scenario():
    # The first 3 s (hold and 2 s of acceleration), to keep CI fast: the MPC
    # solves a QP per tick.
    sc = twmr.scenarios.paper().replace(duration=3.0)
    c = twmr.MpcController(horizon=10, block=50)
    r = twmr.simulate(sc, c)
    m = r.metrics()
    assert not r.fallen and r.status["ok"]
    assert m["max_position_error"] <= 0.1
    f_lim = r.f_limit
    assert np.all(np.abs(r.f_d) <= f_lim * (1 + 1e-12))
    d = c.design()
    assert d["horizon"] == 10 and d["block"] == 50
    assert d["dt"] == pytest.approx(0.05)


def test_mpc_handles_a_tight_force_limit_that_makes_the_lqr_fall():
    # With 0.1 N m per wheel motor (f_d^limit = 40 N) the constraint binds
    # during the start of the command as given (shaping off): the MPC plans
    # within it and stays up; the LQR on the balanced reference (its former
    # default, preset="ideal"), saturated, falls, and on the stable inversion
    # of the previewed command (its default) it stays up.
    truth = twmr.RobotParams(wheel_torque_limit=0.1)
    sc = twmr.scenarios.paper().replace(params=truth, duration=2.0)
    model = truth.replace(load_mass=0.0)
    r = twmr.simulate(sc, twmr.MpcController(model, horizon=8, block=50, shaping=False))
    assert not r.fallen
    assert np.all(np.abs(r.f_d) <= r.f_limit * (1 + 1e-12))
    assert np.any(np.abs(r.f_d) >= r.f_limit * (1 - 1e-4))
    assert twmr.simulate(sc, twmr.LqrController(model, preset="ideal", shaping=False)).fallen
    assert not twmr.simulate(sc, twmr.LqrController(model, shaping=False)).fallen
    # Shaping slows the paper's 1.5 m/s^2 down to what 40 N allows
    # (docs/shaping.md), and the LQR stays up too.
    shaped = twmr.simulate(sc, twmr.LqrController(model))
    assert shaped.shaping["applied"] and shaped.shaping["accel_limit"] < 1.5
    assert not shaped.fallen


def test_unknown_options_and_bad_weights_are_config_errors():
    with pytest.raises(ConfigError, match="q_position"):
        twmr.LqrController(q_postion=1.0)
    with pytest.raises(ConfigError, match="horizon"):
        twmr.MpcController(horizont=3)
    with pytest.raises(ValueError, match="r"):
        twmr.LqrController(r=0.0)
    with pytest.raises(ValueError, match="horizon"):
        twmr.MpcController(horizon=0)
    # The QP's storage is fixed-size (32 variables): a longer horizon is
    # refused before any work, with the bound in the message.
    with pytest.raises(ValueError, match="1 to 32"):
        twmr.MpcController(horizon=33)
    assert twmr.PfcController().baseline_design() is None


def test_tick_times_replays_a_run():
    sc = twmr.scenarios.paper().replace(duration=0.2)
    c = twmr.LqrController()
    r = twmr.simulate(sc, c)
    ns = twmr.baselines.tick_times(c, r)
    assert ns.shape == r.t.shape
    assert np.all(ns > 0) and np.median(ns) < 1e6


def test_mpc_solvers_solve_the_same_qp():
    # The active set (default) and Clarabel solve the same strictly convex QP,
    # whose minimizer is unique, so the closed loops coincide up to
    # Clarabel's tolerance (1e-8): the first 2 s of the paper scenario on a
    # robot heavier than the reference one, with a torque limit at which the
    # bounds become active.
    p = twmr.RobotParams(body_mass=1.3 * twmr.RobotParams().body_mass, wheel_torque_limit=0.1)
    sc = twmr.scenarios.paper().replace(params=p, duration=2.0)
    model = p.replace(load_mass=0.0)
    a = twmr.simulate(sc, twmr.MpcController(model, horizon=8, block=50))
    b = twmr.simulate(sc, twmr.MpcController(model, horizon=8, block=50, solver="clarabel"))
    assert not a.fallen
    assert np.max(np.abs(a.state[:, 0] - b.state[:, 0])) < 1e-6
    with pytest.raises(ValueError, match="active_set, clarabel"):
        twmr.MpcController(solver="osqp")


def test_comparison_doc_shows_its_tables_and_figures():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    doc = (root / "docs" / "comparison.md").read_text(encoding="utf-8")
    for fig in ("comparison.png", "robustness_map.png"):
        assert f"figures/{fig}" in doc
        assert (root / "docs" / "figures" / fig).stat().st_size > 10_000
    # Each kind's default and its former default (preset="ideal") are rows.
    for name in ("PFC (default)", "LQR (default)", "MPC (default)", "cascade"):
        assert f"| {name} |" in doc, name
    for kind in ("PFC", "LQR", "MPC"):
        assert f"| {kind} ideal (former default) |" in doc, kind
