"""The paper's printed forms from Python: each option reaches the Rust
controller under its name (through the binding and scenario files), and bad
values are refused by name."""

from pathlib import Path

import pytest

import twmr
from twmr import config
from twmr.exceptions import ConfigError

ROOT = Path(__file__).resolve().parents[1]

# A robot other than the reference one, holding its own load.
OTHER = twmr.RobotParams(body_mass=12.0, arm_mass=1.5, load_mass=2.0, load_distance=0.35)


@pytest.mark.parametrize(
    ("key", "good", "bad"),
    [
        ("e_m_sign", ("consistent", "paper_24"), "plus"),
        ("pitch_command", ("balanced", "paper_49"), "minus"),
        ("observer_gain", ("exact", "printed"), "g"),
    ],
)
def test_printed_form_options_are_named_and_checked(key, good, bad):
    for value in good:
        twmr.PfcController(**{key: value})
    with pytest.raises(ConfigError, match=key):
        twmr.PfcController(**{key: bad})


def test_pitch_command_49_mirrors_the_balanced_lean():
    # (49) at rest, d''cmd = 0: theta_p^cmd = +-b1/a1. The controller reads
    # the load of OTHER from its balanced posture, so the default command is
    # sin(theta_p) of that posture (a1 sin theta_p = b1) and the printed one
    # its negative.
    x0, _ = twmr.Plant(OTHER).equilibrium()
    cmds = {}
    for value in ("balanced", "paper_49"):
        c = twmr.PfcController(OTHER, pitch_command=value)
        c.reset(twmr.commands.Hold(), x0)
        c.tick(0.0, x0)
        cmds[value] = c.info()["theta_p_cmd"]
    import math

    assert cmds["balanced"] == pytest.approx(math.sin(x0[2]), abs=1e-9)
    assert cmds["paper_49"] == pytest.approx(-cmds["balanced"], abs=1e-12)


def test_scenario_file_carries_the_printed_forms(tmp_path):
    # A scenario file's [pfc] table (the PFC's own options) and [controller]
    # table (those every kind has) pass the options through; the run with
    # them differs from the default one (the (24) sign acts through E_M in
    # the prediction, which the default design uses).
    text = (
        'duration = 3.0\n[pfc]\ne_m_sign = "paper_24"\n'
        '[controller]\npitch_command = "paper_49"\nobserver_gain = "printed"\n'
    )
    f = config.loads(text)
    c = f.make_controller()
    assert c.options == {
        "e_m_sign": "paper_24",
        "pitch_command": "paper_49",
        "observer_gain": "printed",
    }
    a = twmr.simulate(f.scenario, c)
    b = twmr.simulate(f.scenario, twmr.PfcController())
    n = min(len(a.t), len(b.t))
    assert (a.command[:n] != b.command[:n]).any()
    with pytest.raises(ConfigError, match="pitch_command"):
        config.loads('[controller]\npitch_command = "sideways"\n')


def test_paper_preset_falls_on_another_robot_too():
    # The printed design is linearly unstable whatever the robot: on OTHER,
    # load unknown to the model, it falls too.
    sc = twmr.scenarios.paper().replace(params=OTHER, duration=10.0)
    model = twmr.RobotParams(body_mass=12.0, arm_mass=1.5, load_mass=0.0, load_distance=0.35)
    assert twmr.simulate(sc, twmr.PfcController.paper(model)).fallen
    assert not twmr.simulate(sc, twmr.PfcController(model)).fallen
