"""Wheel slip on encoder odometry: docs/faults.md's slip table (friction 0.6
column) against a fresh run, and the same on a robot with a 14 kg body.

The slip model (scripts/slip_study.py's setup, 25 us steps) takes about a
second per run.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

import twmr

ROOT = Path(__file__).resolve().parent.parent


def _study():
    spec = importlib.util.spec_from_file_location(
        "traction_study", ROOT / "scripts" / "traction_study.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _documented_column(name: str, col: int) -> list[str]:
    doc = (ROOT / "docs" / "faults.md").read_text(encoding="utf-8")
    m = re.search(
        rf"<!-- odometry table: {name}: begin -->\n(.*?)\n<!-- odometry table: {name}: end -->",
        doc,
        re.S,
    )
    assert m is not None
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in m.group(1).splitlines()[2:]]
    return [r[col] for r in rows]


def test_the_slip_tables_friction_06_column_is_a_fresh_run() -> None:
    study = _study()
    fresh = [study.cell(make, 0.6) for make in study.SLIP.values()]
    assert _documented_column("slip", 3) == fresh
    # No controller falls with slip detection (the plain ones do: the
    # traction table's first column of falls).
    assert not any(c.startswith("fell") for c in fresh)
    assert all(c.startswith("fell") for c in _documented_column("traction", 3)[::2])


@pytest.mark.parametrize("mu", [1.0, 0.6])
def test_slip_detection_keeps_another_robot_up(mu: float) -> None:
    # A robot with a 14 kg body, 3 kg unknown, odometry on the slip model:
    # the default PFC falls in the first second; the offset-free PFC with
    # slip detection sees the slip and stays within 3 cm.
    study = _study()
    p = twmr.RobotParams(body_mass=14.0, body_inertia=(0.42, 0.42, 0.07))
    sc = study.ss.slip_scenario(mu).replace(params=p)
    plain = twmr.simulate(sc, twmr.PfcController())
    assert plain.fallen and plain.fall_time < 1.0
    r = twmr.simulate(sc, twmr.PfcController(preset="offset_free", slip_speed=0.3))
    assert not r.fallen and r.status["wheel_slip"]
    m = study.ss._summary(np.asarray(r.t), np.asarray(r.state), sc)
    assert m["rms"] <= 0.03 and m["final"] <= 0.03
