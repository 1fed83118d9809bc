"""docs/sensing.md's table matches a fresh run, and its claims hold.

The table is written by scripts/sensing_study.py; every row is rerun here
(30 paper-scenario runs, a few seconds) and compared as text, so a change of
any controller or of the sensor model that moves a figure fails until the doc
is regenerated.
"""

from __future__ import annotations

from pathlib import Path

import _docs

ROOT = Path(__file__).resolve().parent.parent


def _study():
    return _docs.script("sensing_study")


def _documented() -> str:
    return _docs.between("sensing.md", "sensing table")


def test_table_matches_a_fresh_run():
    assert _documented() == _study().table()


def test_the_claims_of_the_text():
    # Parse the documented table and check the sentences' claims on it: the
    # default PFC saturates on most ticks with encoder rates, as much without
    # quantization (2^31 counts), and the slower designs, the LQR and the MPC
    # stay below 1 %.
    rows = {}
    for line in _documented().splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[(cells[0], cells[1])] = float(cells[3].rstrip(" %"))
    assert rows[("1024-count encoders", "PFC (default)")] > 50
    assert rows[("rates differenced over a tick, 2^31-count encoders", "PFC (default)")] > 50
    for sensing in ("1024-count encoders", "1024-count encoders, gyro 0.01 rad/s"):
        for c in ("PFC t_clrt=0.6", "PFC n_h=1, n_b=2", "LQR", "MPC"):
            assert rows[(sensing, c)] < 1.0, (sensing, c)
