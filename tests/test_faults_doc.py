"""docs/faults.md's table matches a fresh run, and its claims hold.

The table is written by studies/faults.py (the paper scenario with one
sensor fault; about 10 s); it is rerun here and compared as text.
"""

from __future__ import annotations

from pathlib import Path

import _docs

ROOT = Path(__file__).resolve().parent.parent


def _study():
    return _docs.study("faults")


def _documented() -> str:
    return _docs.between("faults.md", "faults.table")


def test_table_matches_a_fresh_run() -> None:
    assert _documented() == _study().table()


def test_the_claims_of_the_text() -> None:
    rows = [
        [c.strip() for c in line.strip("|").split("|")] for line in _documented().splitlines()[2:]
    ]
    # Every fault is detected within 20 ms (no fall is silent).
    assert all(r[3] == "10 ms" for r in rows)
    for r in rows:
        fault, outcomes = (
            r[0],
            dict(zip(("20", "50", "100", "200", "500", "1000"), r[4:], strict=True)),
        )
        # A 20 ms fault of any kind is survived; a 1 s loss of the IMU or of
        # everything is not.
        assert outcomes["20"] == "ok"
        if fault in ("freeze", "imu_dropout"):
            assert outcomes["1000"] == "fell"
        # Dead reckoning carries every controller through a 200 ms encoder
        # dropout.
        if fault == "encoder_dropout":
            assert outcomes["200"] == "ok", r
