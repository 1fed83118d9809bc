"""docs/sensing.md's table matches a fresh run, and its claims hold.

The table is written by studies/sensing.py; every row is rerun here
(42 paper-scenario runs, a few seconds) and compared as text, so a change of
any controller or of the sensor model that moves a figure fails until the doc
is regenerated.
"""

from __future__ import annotations

from pathlib import Path

import _docs

ROOT = Path(__file__).resolve().parent.parent


def _study():
    return _docs.study("sensing")


def _documented() -> str:
    return _docs.between("sensing.md", "sensing.table")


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


def test_the_fused_speed_claims():
    # docs/sensing.md, "The fused speed": with 1024-count encoders (and the
    # noisy gyro) it at least halves the offset-free PFC's torque sign
    # changes, with no tick at the limit and the RMS within 0.02 m; on exact
    # measurements it costs RMS (the bias of the model's acceleration).
    rows = {}
    for line in _documented().splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[(cells[0], cells[1])] = (
            float(cells[2]),
            float(cells[3].rstrip(" %")),
            float(cells[4]),
        )
    plain, fused = "PFC offset_free", "PFC offset_free, fused speed"
    for sensing in ("1024-count encoders", "1024-count encoders, gyro 0.01 rad/s"):
        assert rows[(sensing, fused)][2] <= 0.5 * rows[(sensing, plain)][2], sensing
        assert rows[(sensing, fused)][1] == 0.0 and rows[(sensing, fused)][0] <= 0.02
    ideal = "ideal (exact state)"
    assert rows[(ideal, fused)][0] > rows[(ideal, plain)][0]
