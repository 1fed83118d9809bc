"""The controllers' options come from the core's tables ("the
binding only converts"): ``twmr._core.option_schema`` lists them with their
kinds and defaults, and the binding reads every keyword through that table."""

from __future__ import annotations

import numpy as np
import pytest

import twmr
from twmr import _core, kinds
from twmr.exceptions import ConfigError, InputError, InputTypeError

# The options each kind accepted when the binding kept their names by hand
# (crates/twmr-py/src/control.rs before the tables): the tables must accept
# exactly these, none lost and none added by the move. (`stale_ticks` was
# accepted but missing from the binding's list of names in its messages.)
_SHARED = (
    "ts, spado_cutoff, rtob_cutoff_pitch, rtob_cutoff_arm, rtob_coriolis, rtob_friction, "
    "rtob_inertia_rate, a1_guard, arm_kp, arm_kd, arm_cutoff, yaw_kp, yaw_kd, yaw_cutoff, "
    "load_estimation, load_update_period, update_inertias, load_from_initial_posture, "
    "nominal_theta_p, nominal_theta_a, spado_m_n11, spado_m_n31, spado_m_n33, "
    "hold_tracking_period, fault_hold_ticks, latch_source, posture_average_time, "
    "observer_gain, pitch_command, shaping, shaping_force_fraction, shaping_friction, "
    "shaping_pitch_limit, shaping_max_accel, shaping_max_speed, shaping_min_phase_time, "
    "rotation_rate, dead_reckoning, stale_ticks, traction_limit, slip_speed, "
    "slip_time_constant, slip_force_factor, max_slip_time"
)
_LQR = "q_position, q_pitch, q_velocity, q_pitch_rate, q_integral, r, b3, b3_scale"
BEFORE = {
    "pfc": "preset, n_h, n_b, t_clrt, rounding, preview, affine, output_weights, constraint, "
    "b3, b3_scale, realign, e_m_sign, offset_free, offset_time_constant, " + _SHARED,
    "cascade": "preset, kpp, kdp, kpt, kit, lead_alpha, lead_t1, limit_reference, feedforward, "
    + _SHARED,
    "lqr": _LQR + ", reference, " + _SHARED,
    "mpc": _LQR + ", horizon, block, solver, max_iter, " + _SHARED,
}
# Options added since, each with what it is for: every kind shares
# them.
# for a robot with encoders: the fused speed and the slip onset rule (twmr_core::monitor),
# the acceleration model it integrates, the force bound while a slip lasts and the fused
# pitch rate; for a robot with a raw IMU: the attitude estimator (twmr_core::attitude)
ADDED = {
    "speed_estimate",
    "slip_onset_time",
    "acceleration_model",
    "acceleration_bias_time_constant",
    "slip_traction",
    "pitch_rate_time_constant",
    "attitude_time_constant",
    "gyro_bias_time_constant",
    "attitude_compensation",
    "accel_time_constant",
    "imu_height",
}
# And per kind: the presets of the LQR and the MPC ("default", "ideal").
ADDED_TO = {"pfc": set(), "cascade": set(), "lqr": {"preset"}, "mpc": {"preset"}}

# A robot other than the reference one: heavier body, shorter arm.
OTHER = twmr.RobotParams(body_mass=14.0, body_com_height=0.3, arm_mass=1.5, arm_com_length=0.15)


def _names(kind: str) -> set[str]:
    return {row[0] for row in _core.option_schema(kind)}


@pytest.mark.parametrize("kind", kinds.NAMES)
def test_the_schema_lists_the_options_the_binding_accepted(kind):
    assert _names(kind) == set(BEFORE[kind].split(", ")) | ADDED | ADDED_TO[kind]
    for name, k, _default, _unit, doc, choices in _core.option_schema(kind):
        assert k in ("number", "flag", "count", "name", "pair"), name
        assert doc, name
        # Only name options have choices.
        assert (k == "name") == bool(choices), name


def test_the_python_registry_has_the_cores_kinds():
    # twmr.kinds names the kinds the core registers, in its order.
    assert kinds.NAMES == _core.CONTROLLER_KINDS


def test_an_unknown_kind_is_refused_with_the_kinds():
    with pytest.raises(ConfigError, match="expected one of pfc, cascade, lqr, mpc"):
        _core.option_schema("pid")


@pytest.mark.parametrize("kind", kinds.NAMES)
def test_the_schema_defaults_are_the_controllers_defaults(kind):
    # If every default the schema reports is the value the controller uses
    # when the option is left out, a controller given all of them explicitly
    # is the same controller: its closed-loop run on another robot (with a
    # push, so every loop acts) is bit-identical to the run without options.
    # Defaults reported as None (derived values, options that do not apply)
    # are left out.
    cls = kinds.get(kind).cls
    given = {n: d for n, _k, d, _u, _doc, _c in _core.option_schema(kind) if d is not None}
    assert "ts" in given and given["ts"] == 1e-3
    sc = twmr.Scenario(
        params=OTHER,
        command=twmr.Step(start=0.1, distance=0.05),
        duration=0.3,
        events=(twmr.Push(time=0.15, force=5.0, duration=0.05),),
    )
    a = twmr.simulate(sc, cls(OTHER.replace(load_mass=0.0)))
    b = twmr.simulate(sc, cls(OTHER.replace(load_mass=0.0), **given))
    assert not a.fallen
    np.testing.assert_array_equal(a.tau, b.tau)
    np.testing.assert_array_equal(a.state, b.state)


@pytest.mark.parametrize("kind", kinds.NAMES)
def test_every_choice_is_accepted_and_others_are_refused_with_the_choices(kind):
    cls = kinds.get(kind).cls
    for name, k, _d, _u, _doc, choices in _core.option_schema(kind):
        if k != "name":
            continue
        for choice in choices:
            cls(**{name: choice})
        with pytest.raises(ConfigError, match=f"expected one of {', '.join(choices)}"):
            cls(**{name: "bogus"})


@pytest.mark.parametrize("kind", kinds.NAMES)
def test_each_kind_of_value_is_checked(kind):
    # The binding's one converter per value kind: a wrong type is a
    # TypeError naming the option and what it takes.
    cls = kinds.get(kind).cls
    expected = {
        "number": "a number",
        "flag": "True or False",
        "count": "a whole number >= 0",
        "name": "a string",
        "pair": "two numbers",
    }
    for name, k, _d, _u, _doc, _c in _core.option_schema(kind):
        bad = 1.5 if k in ("count", "name", "flag", "pair") else "x"
        with pytest.raises(InputTypeError, match=f"option `{name}` must be {expected[k]}"):
            cls(**{name: bad})
    # A bool is never a number, and a whole number out of a field's range is
    # refused, not saturated.
    with pytest.raises(InputTypeError, match="option `ts` must be a number, got bool"):
        cls(ts=True)
    with pytest.raises(InputError, match="fault_hold_ticks"):
        cls(fault_hold_ticks=2**32)


def _wire() -> dict:
    return twmr.Scenario(params=OTHER, command=twmr.Step(start=0.1), duration=0.05).to_dict()


def test_the_scenario_wire_form_names_what_is_wrong():
    # The scenario dict is read by the core's one reader (twmr_core::wire)
    # through the binding's converters; each failure names the record and
    # the field. The complete dict runs.
    c = twmr.PfcController()
    assert len(_core.simulate(_wire(), c)["t"]) == 50
    d = _wire()
    del d["fall_angle"]
    with pytest.raises(ConfigError, match="scenario is missing `fall_angle`"):
        _core.simulate(d, c)
    with pytest.raises(InputTypeError, match="scenario `duration` must be a number, got str"):
        _core.simulate({**_wire(), "duration": "long"}, c)
    with pytest.raises(InputTypeError, match="scenario `one_tick_delay` must be True or False"):
        _core.simulate({**_wire(), "one_tick_delay": 0.5}, c)
    with pytest.raises(ConfigError, match="command is missing `distance`"):
        _core.simulate({**_wire(), "command": {"kind": "step", "start": 0.0}}, c)
    bad_event = {"kind": "kick", "time": 0.0}
    with pytest.raises(ConfigError, match="unknown event kind `kick`: expected one of push, load"):
        _core.simulate({**_wire(), "events": [bad_event]}, c)
    with pytest.raises(InputTypeError, match="each event must be a dict"):
        _core.simulate({**_wire(), "events": [1]}, c)
    with pytest.raises(InputError, match="encoder_counts"):
        _core.simulate({**_wire(), "encoder_counts": 2**32}, c)
