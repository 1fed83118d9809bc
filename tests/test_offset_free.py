"""The offset-free PFC through the binding: preset="offset_free" and the
options offset_free / offset_time_constant (crates/twmr-core/src/pfc/controller.rs)."""

import pytest

import twmr

# A robot other than the reference one: heavier body, shorter arm.
OTHER = twmr.RobotParams(
    body_mass=14.0,
    body_com_height=0.3,
    arm_mass=1.5,
    arm_com_length=0.15,
    load_mass=2.0,
    load_distance=0.3,
)


def test_a_wrong_body_mass_leaves_an_offset_only_without_integral_action():
    # The model believes a body 30 % heavier than it is and no load: the
    # balance pitch it predicts is wrong, so the plain PFC's fixed point is
    # off the command (its static offset); the disturbance state absorbs the
    # model's acceleration error, so its fixed point is on the command. (The
    # plain PFC is preset="ideal", the design without integral action; the
    # default has the disturbance state.)
    sc = twmr.scenarios.paper().replace(params=OTHER, duration=30.0)
    belief = OTHER.replace(body_mass=OTHER.body_mass * 1.3, load_mass=0.0)
    plain = twmr.simulate(sc, twmr.PfcController(belief, preset="ideal"))
    free = twmr.simulate(sc, twmr.PfcController(belief, preset="ideal", offset_free="disturbance"))
    preset = twmr.simulate(sc, twmr.PfcController(belief, preset="offset_free"))
    default = twmr.simulate(sc, twmr.PfcController(belief))
    assert not (plain.fallen or free.fallen or preset.fallen or default.fallen)
    off = plain.metrics()["final_position_error"]
    assert off > 0.01
    for r in (free, preset, default):
        assert r.metrics()["final_position_error"] < min(2e-3, 0.1 * off)


def test_options_are_checked():
    with pytest.raises(twmr.exceptions.ConfigError, match="offset_free"):
        twmr.PfcController(offset_free="integral")
    with pytest.raises(ValueError, match="offset_time_constant"):
        twmr.PfcController(offset_time_constant=0.0)
    # The preset is the default design with T_CLRT = 0.6 s.
    c = twmr.PfcController(preset="offset_free")
    assert c.gains()["coincidence_points"] == [300, 600]
    assert twmr.PfcController(preset="offset_free", t_clrt=0.4).gains()["coincidence_points"] == [
        200,
        400,
    ]
