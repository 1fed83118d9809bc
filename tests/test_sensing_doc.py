"""docs/sensing.md's table and quoted numbers match a fresh run, and its
claims hold.

The table is written by studies/sensing.py; every row is rerun here
(60 paper-scenario runs, a few seconds) and compared as text, so a change of
any controller or of the sensor model that moves a figure fails until the doc
is regenerated.
"""

from __future__ import annotations

import _docs
import pytest

from studies import markers

DOC = markers.ROOT / "docs" / "sensing.md"
# The inputs the page's sentences quote (designs, sensors, time constants).
INPUTS = [
    "n_h = 2",
    "n_h = 1",
    "n_B = 2",
    "T_CLRT = 0.4 s",
    "T_CLRT = 0.6 s",
    "0.6 s",
    "1024-count",
    "2^31",
    "65536",
    "5 rad/s",
    "N = 1 to 16",
    "N = 1",
    "3 kg",
    "b3_error=0.2",
    "n_h=1, n_b=2",
]


def _study():
    return _docs.study("sensing")


@pytest.fixture(scope="module")
def data():
    return _study().runs()


def _rows() -> dict[tuple[str, str], tuple[float, float, float]]:
    out = {}
    for line in _docs.between("sensing.md", "sensing.table").splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        out[(cells[0], cells[1])] = (
            float(cells[2]),
            float(cells[3].rstrip(" %")),
            float(cells[4]),
        )
    return out


def test_table_and_numbers_match_a_fresh_run(data):
    assert _docs.between("sensing.md", "sensing.table") == _study().table(data)
    text = DOC.read_text(encoding="utf-8")
    fresh = _study().prose_values(data)
    marked = {m.key.removeprefix("sensing."): m.text for m in markers.find(text) if not m.block}
    assert set(marked) == set(fresh)
    for key, value in marked.items():
        assert value == fresh[key], f"{key}: the doc says {value!r}, a fresh run {fresh[key]!r}"
    # No measured figure of a sentence escapes the check.
    assert markers.unmarked_numbers(text, INPUTS) == []


def test_the_claims_of_the_text():
    # The former default PFC saturates on most ticks with encoder rates, as
    # much without quantization (2^31 counts); every other configuration
    # (the defaults, the slower designs, the LQR and the MPC) stays below
    # 1 % on every sensing.
    rows = _rows()
    ideal = "PFC ideal (former default)"
    assert rows[("1024-count encoders", ideal)][1] > 50
    assert rows[("rates differenced over a tick, 2^31-count encoders", ideal)][1] > 50
    others = [k for k in rows if k[1] != ideal]
    assert others and all(rows[k][1] < 1.0 for k in others), [k for k in others if rows[k][1] >= 1]


def test_the_defaults_claims():
    # "What the defaults do": the default PFC tracks within 0.011 m on every
    # sensing and its torque changes sign at most half as often as the
    # same design on the encoders' differenced speed; the LQR's and the
    # MPC's defaults chatter less than their former defaults.
    rows = _rows()
    sensings = {k[0] for k in rows}
    assert all(rows[(s, "PFC (default)")][0] <= 0.011 for s in sensings)
    for s in ("1024-count encoders", "1024-count encoders, gyro 0.01 rad/s"):
        assert rows[(s, "PFC (default)")][2] <= 0.5 * rows[(s, "PFC offset_free")][2], s
    noisy = "1024-count encoders, gyro 0.01 rad/s"
    for kind in ("LQR", "MPC"):
        former = rows[(noisy, f"{kind} ideal (former default)")][2]
        assert rows[(noisy, f"{kind} (default)")][2] < former, kind


def test_the_fused_speed_claims():
    # "The fused speed": with 1024-count encoders (and the noisy gyro) it at
    # least halves the offset-free PFC's torque sign changes, with no tick
    # at the limit and the RMS within 0.02 m; on exact measurements it costs
    # RMS on the balance model, and the default (the force model) does not
    # pay it.
    rows = _rows()
    plain, fused = "PFC offset_free", "PFC offset_free, fused speed (balance model)"
    for sensing in ("1024-count encoders", "1024-count encoders, gyro 0.01 rad/s"):
        assert rows[(sensing, fused)][2] <= 0.5 * rows[(sensing, plain)][2], sensing
        assert rows[(sensing, fused)][1] == 0.0 and rows[(sensing, fused)][0] <= 0.02
    ideal = "ideal (exact state)"
    assert rows[(ideal, fused)][0] > rows[(ideal, plain)][0]
    assert rows[(ideal, "PFC (default)")][0] < rows[(ideal, fused)][0]
