"""Controllers and the closed-loop simulator through the Python API."""

import math

import numpy as np
import pytest

import twmr
from twmr.exceptions import ConfigError, InputError, InputTypeError


@pytest.fixture(scope="module")
def paper_run():
    return twmr.simulate(twmr.scenarios.paper(), twmr.PfcController())


def test_paper_scenario_meets_the_targets(paper_run):
    # The paper's targets: the default PFC, load unknown to it, tracks (50)
    # with RMS error <= 0.10 m and final error <= 0.02 m, never falls, torques
    # within limits.
    m = paper_run.metrics()
    assert not paper_run.fallen
    assert m["rms_position_error"] <= 0.10
    assert m["final_position_error"] <= 0.02
    p = twmr.RobotParams()
    assert np.all(np.abs(paper_run.tau[:, :2]) <= p.wheel_torque_limit)
    assert np.all(np.abs(paper_run.tau[:, 2]) <= p.arm_torque_limit)
    assert paper_run.status["ok"]


def test_result_arrays_and_metrics(paper_run):
    n = len(paper_run.t)
    assert n == 21_000
    shapes = {
        "command": (n, 2),
        "state": (n, 8),
        "tau": (n, 3),
        "pose": (n, 2),
        "estimates": (n, 3),
        "f_d": (n,),
        "u_pfc": (n,),
    }
    for name, shape in shapes.items():
        assert getattr(paper_run, name).shape == shape, name
    # Every metric is a finite number but the fall time, NaN as the robot
    # never fell.
    m = paper_run.metrics()
    assert math.isnan(m.pop("fall_time"))
    for key, value in m.items():
        assert math.isfinite(value), key
    # The command column is (50) delayed by the 1 s hold.
    np.testing.assert_allclose(
        paper_run.command[:, 0], twmr.Trapezoid(start=1.0).position(paper_run.t), atol=1e-9
    )
    assert "rms error" in repr(paper_run)


def test_tick_from_python_reproduces_simulate():
    # Stepping the controller from Python against twmr.Plant, with the same
    # zero-order hold and RK4 substeps as the simulator, gives the same
    # trajectory to the bit: the two paths run the same code.
    sc = twmr.scenarios.paper(hold=0.2).replace(duration=0.5)
    ref = twmr.simulate(sc, twmr.PfcController())
    c = twmr.PfcController()
    plant = twmr.Plant(sc.params)
    x = sc.resolved_initial_state()
    c.reset(sc.command, x)
    for k in range(len(ref.t)):
        assert np.array_equal(x, ref.state[k]), k
        tau = c.tick(k * 1e-3, x)
        assert np.array_equal(tau, ref.tau[k]), k
        for _ in range(4):
            x = plant.step(x, tau, 2.5e-4)


def test_simulate_leaves_the_controller_as_it_was():
    sc = twmr.scenarios.paper(hold=0.2).replace(duration=1.0)
    c = twmr.CascadeController()
    a, b = twmr.simulate(sc, c), twmr.simulate(sc, c)
    assert np.array_equal(a.state, b.state)


def test_faulty_measurement_latches_and_outputs_zero():
    c = twmr.PfcController()
    c.reset(twmr.Hold(), np.zeros(8))
    tau = c.tick(0.0, [0.0, 0.0, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert np.array_equal(tau, np.zeros(3))
    assert c.status["bad_measurement"] and not c.status["ok"]
    c.tick(0.001, np.zeros(8))  # a good measurement does not clear the fault
    assert not c.status["ok"]  # latched until reset
    c.reset(twmr.Hold(), np.zeros(8))
    assert c.status["ok"]
    with pytest.raises(InputError, match="length 8"):
        c.tick(0.0, np.zeros(7))
    with pytest.raises(InputTypeError):
        c.tick(0.0, "state")


def test_options_are_checked_by_name():
    with pytest.raises(ConfigError, match="n_hh"):
        twmr.PfcController(n_hh=2)
    with pytest.raises(ConfigError, match="constraint.*saturate"):
        twmr.PfcController(constraint="clamp")
    with pytest.raises(TypeError, match="t_clrt"):
        twmr.PfcController(t_clrt="fast")
    with pytest.raises(ConfigError, match="load_update_period"):
        twmr.PfcController(load_update_period=5)
    with pytest.raises(ConfigError, match="coincid"):
        twmr.PfcController(n_h=3, t_clrt=0.002)
    with pytest.raises(ConfigError, match="kpp"):
        twmr.CascadeController(kppp=1.0)
    with pytest.raises(ValueError, match="lead_t1"):
        twmr.CascadeController(lead_t1=-1.0)


def test_printed_design_is_linearly_unstable_and_default_is_not():
    # docs/model.md section 3: the printed n_h = 3 has a pole at 1.0017 per tick;
    # the default (n_h = 2, T_CLRT = 0.4 s) is inside the unit circle.
    printed = twmr.analysis.pfc_closed_loop_poles({"preset": "paper"})
    default = twmr.analysis.pfc_closed_loop_poles({})
    assert printed["spectral_radius_model"] > 1.0 and not printed["stable"]
    assert default["stable"] and default["spectral_radius_plant"] < 1.0
    r = twmr.simulate(twmr.scenarios.paper(), twmr.PfcController.paper())
    assert r.fallen


def test_events_push_and_load_change():
    # A 2 N s push during the hold is absorbed; dropping the load mid-run is
    # survived by the default controller in this short run.
    sc = twmr.scenarios.paper(hold=1.0).replace(
        duration=4.0,
        events=(twmr.Push(time=0.5, force=20.0, duration=0.1), twmr.LoadChange(time=3.0, mass=0.0)),
    )
    r = twmr.simulate(sc, twmr.PfcController())
    assert not r.fallen
    base = twmr.simulate(sc.replace(events=()), twmr.PfcController())
    assert not np.array_equal(r.state[600], base.state[600])


def test_scenario_validation():
    with pytest.raises(InputError, match="physics_dt"):
        twmr.simulate(twmr.scenarios.paper().replace(physics_dt=3e-4), twmr.PfcController())
    with pytest.raises(InputError, match="duration"):
        twmr.simulate(twmr.scenarios.paper().replace(duration=-1.0), twmr.PfcController())
    with pytest.raises(ConfigError, match="integrator"):
        twmr.simulate(twmr.scenarios.paper().replace(method="euler"), twmr.PfcController())
