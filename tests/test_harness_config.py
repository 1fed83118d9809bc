"""Scenario files (twmr.config) and the commands they describe: every example
runs, mistakes give the promised one-line messages, files round-trip."""

import math
from pathlib import Path

import numpy as np
import pytest

import twmr
from twmr import config
from twmr.exceptions import ConfigError, InputError, InputTypeError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCENARIO_FILES = sorted(
    p for p in EXAMPLES.glob("*.toml") if p.name not in ("robot.toml", "sweep.toml")
)


def test_there_is_an_example_for_every_feature():
    text = "\n".join(p.read_text(encoding="utf-8") for p in SCENARIO_FILES)
    for feature in [
        'kind = "trapezoid"',
        'kind = "step"',
        'kind = "waypoints"',
        'kind = "csv"',
        'kind = "push"',
        'kind = "load"',
        "[load]",
        "[model]",
        'file = "robot.toml"',
        "[pfc]",
        "[cascade]",
        "[simulation]",
        "[sensors]",
        "[sensors.imu]",
        "odometry = true",
        "[contact]",
        'initial_state = "upright"',
    ]:
        assert feature in text, feature


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=lambda p: p.name)
def test_every_example_runs(path):
    spec = twmr.load_scenario(path)
    r = spec.run()
    assert len(r.t) == round(spec.scenario.duration / 1e-3) or r.fallen
    assert not r.fallen, path.name


def test_paper_files_are_the_paper_scenarios():
    assert config.load(EXAMPLES / "paper.toml").scenario == twmr.scenarios.paper()
    assert config.load(EXAMPLES / "paper_grab.toml").scenario == twmr.scenarios.paper_grab()


def test_robot_file_overrides_and_model():
    spec = config.load(EXAMPLES / "custom_robot.toml")
    base = twmr.RobotParams.from_toml(EXAMPLES / "robot.toml")
    assert spec.scenario.params == base.replace(load_mass=1.5, wheel_torque_limit=1.5)
    assert spec.model == spec.scenario.params.replace(load_mass=0.0, body_mass=6.0)
    assert spec.make_controller().model == spec.model
    assert spec.make_controller("cascade").options == {}


def test_csv_command_matches_its_file():
    spec = config.load(EXAMPLES / "csv_command.toml")
    c = spec.scenario.command
    assert isinstance(c, twmr.Samples) and c.interpolation == "spline"
    rows = np.loadtxt(EXAMPLES / "command.csv", delimiter=",", skiprows=2)
    np.testing.assert_array_equal(c.t, rows[:, 0])
    np.testing.assert_allclose(c.position(rows[:, 0]), rows[:, 1], atol=1e-12)


def _err(text, tmp_path=None):
    with pytest.raises(ConfigError) as e:
        config.loads(text, source="run.toml", base_dir=tmp_path)
    return str(e.value)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('duration = "x"', 'run.toml: duration: expected a number, got a string ("x")'),
        ("duration = -1", "run.toml: duration: expected a number > 0, got -1.0"),
        ("durration = 3", "run.toml: durration: unknown field (did you mean `duration`?)"),
        (
            'controller = "pid"',
            'run.toml: controller: expected one of pfc, cascade, lqr, mpc, got "pid"',
        ),
        (
            '[command]\nkind = "trapezoid"\naccel = "fast"',
            'run.toml: command.accel: expected a number, got a string ("fast")',
        ),
        (
            '[command]\nkind = "ramp"',
            "run.toml: command.kind: expected one of hold, step, trapezoid, waypoints, csv, "
            'path, excitation, got "ramp"',
        ),
        ("[command]\nstart = 1", "run.toml: command.kind: missing (expected one of hold, step,"),
        (
            '[command]\nkind = "step"\nt_accel = 1',
            "run.toml: command.t_accel: unknown field; expected one of kind, start, distance",
        ),
        (
            '[command]\nkind = "trapezoid"\nstart = -1',
            "run.toml: command.start: expected a number >= 0, got -1.0",
        ),
        (
            '[command]\nkind = "waypoints"\npoints = [[0, 0], [1]]',
            "run.toml: command.points[1]: expected a pair [t, d] of finite numbers, got [1]",
        ),
        (
            '[command]\nkind = "waypoints"\npoints = [[0, 0], [0, 1]]',
            "run.toml: command.points: Samples `t` must increase strictly: t[1] = 0.0",
        ),
        (
            '[command]\nkind = "waypoints"\npoints = [[0, 0], [1, 1]]\ninterpolation = "cubic"',
            'run.toml: command.interpolation: expected one of linear, pchip, spline, got "cubic"',
        ),
        (
            "[robot]\nbody_mass = -1",
            "run.toml: robot.body_mass: invalid parameter `body_mass` = -1",
        ),
        (
            "[robot]\nbody_mas = 1",
            "run.toml: robot.body_mas: unknown field (did you mean `body_mass`?)",
        ),
        ("[robot]\nbody_inertia = 1", "run.toml: robot.body_inertia: "),
        ("[load]\nmass = -2", "run.toml: load.mass: expected a number >= 0, got -2.0"),
        (
            "[load]\nmass = 40\ndistance = 2",
            "run.toml: initial_state: no equilibrium for load_mass = 40 kg",
        ),
        (
            "[model]\nload_mas = 1",
            "run.toml: model.load_mas: unknown field (did you mean `load_mass`?)",
        ),
        (
            '[pfc]\nn_h = "two"',
            "run.toml: pfc.n_h: option `n_h` must be a whole number >= 0, got str",
        ),
        (
            "[pfc]\nnh = 2",
            "run.toml: pfc.nh: unknown PfcController option `nh` (did you mean `n_h`?): "
            "expected one of",
        ),
        ('[pfc]\nconstraint = "clip"', "run.toml: pfc.constraint: unknown constraint `clip`"),
        ("[cascade]\nn_h = 2", "run.toml: cascade.n_h: unknown CascadeController option `n_h`"),
        ("[controller]\nload_update_period = 5", "run.toml: controller.load_update_period: option"),
        (
            '[[events]]\nkind = "push"\ntime = 1',
            "run.toml: events[0].force: missing (expected a number)",
        ),
        (
            '[[events]]\nkind = "kick"',
            'run.toml: events[0].kind: expected one of push, load, sensor, actuator, got "kick"',
        ),
        ('[[events]]\nkind = "load"\ntime = 1\nmass = 1\nforce = 2', "run.toml: events[0].force:"),
        ("events = 3", "run.toml: events: expected [[events]] tables"),
        (
            "initial_state = [0, 0]",
            'run.toml: initial_state: expected "balanced", "upright" or an array',
        ),
        ('[simulation]\nmethod = "euler"', "run.toml: simulation.method: expected one of rk4,"),
        (
            "[simulation]\nfall_angle_deg = 200",
            "run.toml: simulation.fall_angle_deg: expected an angle",
        ),
        (
            "[sensors]\nencoder_counts = -5",
            "run.toml: sensors.encoder_counts: expected a whole number",
        ),
        (
            "[sensors]\none_tick_delay = 1",
            "run.toml: sensors.one_tick_delay: expected true or false",
        ),
        ("robot = 3", "run.toml: robot: expected a table, got a number (3)"),
        ("x = [", "run.toml: TOML syntax error: "),
    ],
)
def test_mistakes_name_the_file_and_the_field(text, message):
    got = _err(text)
    assert got.startswith(message), got
    assert "\n" not in got


def test_file_references_and_csv_errors(tmp_path):
    assert _err('[robot]\nfile = "nope.toml"', tmp_path).startswith(
        f"{tmp_path / 'nope.toml'}: cannot read parameters"
    )
    (tmp_path / "bad.toml").write_text("body_mass = -2\n", encoding="utf-8")
    assert _err('[robot]\nfile = "bad.toml"', tmp_path).startswith(
        f"{tmp_path / 'bad.toml'}: invalid parameter `body_mass`"
    )
    csv = tmp_path / "c.csv"
    csv.write_text("t,d\n0,0\n1,x\n", encoding="utf-8")
    text = '[command]\nkind = "csv"\nfile = "c.csv"'
    assert _err(text, tmp_path) == f"{csv}: line 3: expected numbers in columns 1 and 2, got '1,x'"
    assert _err(text + '\nposition_column = "pos"', tmp_path) == (
        f"{csv}: no column 'pos' for the position; columns: t, d"
    )
    csv.write_text("0,0\n0.5,1\n0.2,2\n", encoding="utf-8")
    assert "t[2] = 0.2 after t[1] = 0.5" in _err(text, tmp_path)
    with pytest.raises(ConfigError, match="cannot read the scenario file"):
        config.load(tmp_path / "missing.toml")
    assert issubclass(ConfigError, ValueError)


def test_dumps_round_trips_exactly():
    sc = twmr.Scenario(
        command=twmr.Samples.from_points(
            [(0, 0), (0.5, 0.1), (2, 1.0 / 3)], interpolation="spline"
        ),
        # 0.3 > 0.25 + 0.04 breaks the triangle inequality: the override is
        # written to the file and read back with the rest.
        params=twmr.RobotParams(
            body_mass=8.5, body_inertia=(0.25, 0.3, 0.04), allow_implausible=True
        ),
        duration=3.25,
        initial_state=(0.1, 0.0, -0.2, 1.7, 0.0, 0.0, 0.0, 0.0),
        events=[twmr.Push(time=1, force=-20, height=0.3), twmr.LoadChange(time=2, mass=1.5)],
        physics_dt=1e-4,
        method="semi_implicit_euler",
        fall_angle=1.0,
        encoder_counts=1024,
        gyro_noise=0.01,
        one_tick_delay=True,
        sensor_seed=3,
        name='odd "name"',
    )
    model = sc.params.replace(load_mass=0.5)
    text = config.dumps(sc, controller="cascade", options={"cascade": {"kpt": 0.4}}, model=model)
    back = config.loads(text)
    assert back.scenario == sc
    assert back.controller == "cascade" and back.options["cascade"] == {"kpt": 0.4}
    assert back.model == model
    assert back.scenario.params.allow_implausible and back.model.allow_implausible
    assert config.loads(twmr.scenarios.paper().to_toml()).scenario == twmr.scenarios.paper()


def test_commands_check_their_fields_and_sample_like_the_core():
    with pytest.raises(InputError, match="Trapezoid `start` must be >= 0"):
        twmr.Trapezoid(start=-1)
    with pytest.raises(InputTypeError, match="Step `distance` must be a number"):
        twmr.Step(distance="far")
    with pytest.raises(InputError, match="at least 2 samples"):
        twmr.Samples(t=(0.0,), d=(0.0,))
    with pytest.raises(InputError, match="must have length 8"):
        twmr.Scenario(initial_state=[0.0] * 7)
    with pytest.raises(InputTypeError, match="events\\[0\\]"):
        twmr.Scenario(events=[3])
    trap = twmr.Trapezoid(start=1.0)
    t = np.linspace(0, 22, 2201)
    s = trap.sample(t)
    assert s["d"][-1] == 75.0 and np.max(s["d_dot"]) == pytest.approx(7.5)
    # Waypoints through the trapezoid at its phase boundaries (PCHIP: no
    # overshoot, at rest where the values repeat).
    w = twmr.Samples.from_points([(0, 0), (1, 0), (6, 18.75), (11, 56.25), (16, 75), (22, 75)])
    ws = w.sample(t)
    assert np.all(np.diff(ws["d"]) >= -1e-12) and ws["d"][-1] == 75.0
    assert np.all(ws["d"][t <= 1] == 0.0) and math.isclose(w.position(11.0)[0], 56.25)
    assert repr(w).startswith("Samples(6 samples")
