"""RobotParams: keyword construction, validation naming the field, TOML round trip."""

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import twmr
from twmr import _core
from twmr.exceptions import ConfigError, InputTypeError, ParameterError, TwmrError


def test_fields_agree_with_the_core():
    # The dataclass is the documented Python face of the Rust struct: same
    # names, same order, same defaults.
    # (`allow_implausible` switches a check off; it is not a parameter.)
    names = [f.name for f in dataclasses.fields(twmr.RobotParams) if f.name != "allow_implausible"]
    assert names == [row[0] for row in _core.param_fields()]
    assert twmr.RobotParams().to_dict() == _core.default_params()


def test_reference_robot_defaults():
    # docs/model.md section 4 (the paper publishes no numbers).
    p = twmr.RobotParams()
    assert p.wheel_radius == 0.10 and p.load_mass == 3.0 and p.wheel_torque_limit == 1.25
    assert p.body_inertia == (0.30, 0.30, 0.05)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("wheel_radius", 0.0),
        ("body_mass", -1.0),
        ("load_mass", -0.1),
        ("gravity", math.nan),
        ("tread", math.inf),
        ("body_inertia", (0.3, -0.3, 0.05)),
        ("wheel_rotor_inertia", -1e-6),
    ],
)
def test_out_of_range_values_name_the_field(field, value):
    with pytest.raises(ParameterError, match=field) as info:
        twmr.RobotParams(**{field: value})
    assert isinstance(info.value, ValueError) and isinstance(info.value, TwmrError)


def test_wrong_types_are_type_errors():
    with pytest.raises(InputTypeError, match="wheel_radius"):
        twmr.RobotParams(wheel_radius="big")
    with pytest.raises(TypeError, match="body_inertia"):
        twmr.RobotParams(body_inertia=1.0)
    with pytest.raises(ParameterError, match="three numbers"):
        twmr.RobotParams(body_inertia=(1.0, 2.0))


def test_keyword_only_and_unknown_names():
    with pytest.raises(TypeError):
        twmr.RobotParams(9.81)  # type: ignore[misc]
    with pytest.raises(TypeError):
        twmr.RobotParams(wheel_radus=0.1)  # type: ignore[call-arg]
    with pytest.raises(ParameterError, match="wheel_radus"):
        twmr.RobotParams().replace(wheel_radus=0.1)


def test_replace_validates_and_keeps_the_rest():
    p = twmr.RobotParams().replace(load_mass=1.5)
    assert p.load_mass == 1.5 and p.body_mass == 10.0
    with pytest.raises(ParameterError, match="load_mass"):
        p.replace(load_mass=-2.0)


def test_integers_are_normalised_to_floats():
    p = twmr.RobotParams(wheel_gear_ratio=30, body_inertia=[1, 2, 3])
    assert isinstance(p.wheel_gear_ratio, float) and p.body_inertia == (1.0, 2.0, 3.0)


finite_positive = st.floats(min_value=1e-6, max_value=1e3, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(
    r=finite_positive,
    m=finite_positive,
    s=st.tuples(finite_positive, finite_positive, finite_positive),
)
def test_toml_round_trip_is_exact(r, m, s):
    # Floats are written with Rust's shortest round-trip representation, so
    # reading the text back gives the very same bits. The arm's principal
    # inertias come from second moments (sum m x^2, sum m y^2, sum m z^2) =
    # s, as I = (s_y + s_z, s_x + s_z, s_x + s_y): every rigid body's inertias
    # have this form, so these are exactly the plausible triples.
    # The wheel is a solid 1 kg disc of radius r (I_ws = r^2/2, I_wd = r^2/4).
    i = (s[1] + s[2], s[0] + s[2], s[0] + s[1])
    p = twmr.RobotParams(
        wheel_radius=r,
        wheel_spin_inertia=0.5 * r * r,
        wheel_diametral_inertia=0.25 * r * r,
        load_mass=m,
        arm_inertia=i,
    )
    assert twmr.RobotParams.from_toml(p.to_toml()) == p


def test_toml_file_and_errors(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text("[robot]\nload_mass = 1.25\n", encoding="utf-8")
    assert twmr.RobotParams.from_toml(path).load_mass == 1.25
    assert twmr.RobotParams.from_toml(str(path)).load_mass == 1.25

    path.write_text("load_mas = 1.0\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"robot\.toml.*load_mas"):
        twmr.RobotParams.from_toml(path)
    path.write_text('body_mass = "heavy"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="body_mass.*number"):
        twmr.RobotParams.from_toml(path)
    path.write_text("body_mass = \n", encoding="utf-8")
    with pytest.raises(ConfigError, match="robot.toml"):
        twmr.RobotParams.from_toml(path)
    with pytest.raises(ConfigError, match="missing.toml"):
        twmr.RobotParams.from_toml(tmp_path / "missing.toml")
    with pytest.raises(ParameterError, match="wheel_radius"):
        twmr.RobotParams.from_toml("wheel_radius = -0.1")


def test_symbols_table():
    table = dict((n, s) for n, s, _ in twmr.RobotParams.symbols())
    assert table["wheel_radius"] == "R_w" and table["arm_joint_height"] == "L_p"
