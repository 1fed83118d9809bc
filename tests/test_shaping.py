"""Command shaping from Python: the report, the CLI line, save/load, and the
25 kg robot's table of docs/shaping.md against a fresh run.

The properties of the shaped commands themselves (limits kept, same end,
pass-through bit for bit) are tested in crates/twmr-core/tests/shaping.rs.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import _docs
import pytest

import twmr
from twmr import cli

ROOT = Path(__file__).resolve().parent.parent
HEAVY = twmr.RobotParams(body_mass=25.0, body_inertia=(0.75, 0.75, 0.12), load_mass=5.0)


def _study():
    return _docs.study("shaping")


def _documented(robot: str) -> str:
    return _docs.between("shaping.md", f"shaping.{_docs.study('shaping').slug(robot)}")


def test_the_25_kg_robots_table_is_a_fresh_run() -> None:
    assert _documented("25 kg body") == _study().table("25 kg body")


def test_the_tables_claims() -> None:
    # No run of the PFC, the LQR or the MPC falls, on either robot, and each
    # ends within 0.02 m of the command's final position.
    for robot in ("reference", "25 kg body"):
        for line in _documented(robot).splitlines()[2:]:
            cells = [c.strip() for c in line.strip("|").split("|")]
            for cell in cells[1:4]:
                falls, worst = re.fullmatch(r"(\d+)/3 fell, ([0-9.]+)", cell).groups()
                assert falls == "0" and float(worst) <= 0.02, (robot, cells[0], cell)


def test_a_step_is_reported_and_arrives_later() -> None:
    # 2 m step, load unknown, on the heavy robot: shaped, reported, and the
    # robot ends within 2 cm of 2 m once the shaped command has arrived.
    sc = twmr.Scenario(command=twmr.Step(start=1.0, distance=2.0), params=HEAVY, duration=15.0)
    r = twmr.simulate(sc, twmr.PfcController())
    s = r.shaping
    assert s is not None and s["reason"] == "step" and s["applied"]
    assert math.isinf(s["peak_accel"]) and 0 < s["accel_limit"] < 10
    assert 1.0 + s["delay"] + 8.0 < sc.duration
    assert not r.fallen and abs(r.state[-1, 0] - 2.0) <= 0.02
    # The followed command never asks for more than the limit: its second
    # difference over a tick is at most accel_limit.
    d = r.command[:, 0]
    dt = r.t[1] - r.t[0]
    acc = (d[2:] - 2 * d[1:-1] + d[:-2]) / dt**2
    assert abs(acc).max() <= s["accel_limit"] * (1 + 1e-6)
    # Shaping off follows the step as given: the preview sees it coming and
    # the PFC falls before it starts.
    off = twmr.simulate(sc, twmr.PfcController(shaping=False))
    assert off.shaping["reason"] == "step" and not off.shaping["applied"]
    assert off.fallen and off.fall_time < 1.0


def test_feasible_commands_are_not_touched() -> None:
    r = twmr.simulate(twmr.scenarios.paper(), twmr.PfcController())
    assert r.shaping["reason"] == "feasible" and not r.shaping["applied"]
    assert r.shaping["delay"] == 0.0
    # The run is the run with shaping off, bit for bit.
    off = twmr.simulate(twmr.scenarios.paper(), twmr.PfcController(shaping=False))
    assert r.tau.tobytes() == off.tau.tobytes()


def test_shaping_survives_save_and_load(tmp_path: Path) -> None:
    sc = twmr.Scenario(command=twmr.Step(start=0.5, distance=1.0), duration=2.0)
    r = twmr.simulate(sc, twmr.LqrController())
    back = twmr.SimResult.load(r.save(tmp_path / "r.npz"))
    assert back.shaping == r.shaping


def test_the_cli_says_when_a_command_was_shaped(tmp_path: Path, capsys) -> None:
    f = tmp_path / "step.toml"
    f.write_text(
        'name = "step"\nduration = 3.0\n[command]\nkind = "step"\nstart = 1.0\ndistance = 1.0\n',
        encoding="utf-8",
    )
    assert cli.main(["simulate", str(f)]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("command shaped"))
    assert "a step" in line and "s later" in line


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("shaping_force_fraction", 0.0),
        ("shaping_friction", -1.0),
        ("shaping_pitch_limit", 2.0),
        ("shaping_min_phase_time", math.inf),
        ("shaping_max_speed", math.nan),
    ],
)
def test_bad_shaping_options_are_refused_by_name(name: str, value: float) -> None:
    with pytest.raises(twmr.exceptions.TwmrError, match=name.replace("shaping_", "")):
        twmr.PfcController(**{name: value})
