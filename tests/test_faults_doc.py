"""docs/faults.md's latency table and the figures its sentences quote match
a fresh run, and its claims hold; no figure of its sentences escapes a
marker.

The table is written by studies/faults.py (the paper scenario with one
sensor fault, for the default controllers; about 15 s); it is rerun here and
compared as text. The page's other studies (traction, baselines, sensing)
are compared by ``python -m studies --check`` and, in part, by
tests/test_odometry.py, tests/test_mujoco.py and tests/test_sensing_doc.py.
"""

from __future__ import annotations

import _docs
import pytest

from studies import markers

DOC = markers.ROOT / "docs" / "faults.md"
# The inputs the page's sentences quote: options and their defaults, the
# scenario's times, the targets, the sensors.
INPUTS = [
    "a 200 ms freeze or a 100 ms encoder dropout",
    "default 10",
    "default 0.05 rad/s",
    "1024-count",
    "a 20 s hold",
    "3 kg",
    "(0.5 s)",
    "(3 s)",
    "7.5 m/s (8 s)",
    "a 200 ms fault",
    "friction 2.0, 1.0 or 0.6",
    "friction 0.6",
    "at 0.3 m/s",
    "(0.1 s; 0.2 s with",
    "(0.5)",
    "(0.3 by default for the PFC, 0.5 for the LQR and the MPC",
    "its 0.1 s pull",
    "(0.5 s)",
    "(5 rad/s)",
    "within 2 mm",
    "0.01 rad/s",
    "at most 5 %",
    "0.025 m",
    "0.02 s",
    "t = 0",
    "within 10 ms",
    "within 0.03 m RMS and 0.03 m",
    "at 13 points",
    "and 12 later",
    "The 12 samples",
    "friction 2.0 and 0.6",
    "and 0.6 in",
    "exactly 0",
    "fell to 0",
    "near 0",
    "14 kg",
]


def _study():
    return _docs.study("faults")


@pytest.fixture(scope="module")
def rows():
    return _study().runs()


def _documented() -> str:
    return _docs.between("faults.md", "faults.table")


def test_table_and_figures_match_a_fresh_run(rows) -> None:
    assert _documented() == _study().table(rows)
    fresh = {**_study().prose_values(rows), **_study().without_dead_reckoning()}
    text = DOC.read_text(encoding="utf-8")
    marked = {m.key.removeprefix("faults."): m.text for m in markers.find(text) if not m.block}
    marked = {k: v for k, v in marked.items() if "." not in k}
    assert set(marked) == set(fresh)
    for key, value in marked.items():
        assert value == fresh[key], f"{key}: the doc says {value!r}, a fresh run {fresh[key]!r}"


def test_no_figure_of_a_sentence_escapes_a_marker() -> None:
    text = DOC.read_text(encoding="utf-8")
    assert markers.unmarked_numbers(text, INPUTS) == []


def test_the_claims_of_the_text() -> None:
    rows = [
        [c.strip() for c in line.strip("|").split("|")] for line in _documented().splitlines()[2:]
    ]
    # The defaults are in the table, and every fault is detected within
    # 20 ms (no fall is silent).
    assert {r[2] for r in rows} == {"PFC (default)", "LQR (default)", "MPC (default)"}
    assert all(r[3] != "never" and float(r[3].removesuffix(" ms")) < 20 for r in rows)
    for r in rows:
        fault, outcomes = (
            r[0],
            dict(zip(("20", "50", "100", "200", "500", "1000"), r[4:], strict=True)),
        )
        # A 50 ms fault of any kind is survived; a 500 ms loss of the IMU or
        # of everything is not.
        assert outcomes["20"] == "ok" and outcomes["50"] == "ok", r
        if fault in ("freeze", "imu_dropout"):
            assert outcomes["500"] == "fell", r
        # Dead reckoning carries every default through a 500 ms encoder
        # dropout.
        if fault == "encoder_dropout":
            assert outcomes["500"] == "ok", r


def test_dead_reckoning_is_what_carries_the_former_default() -> None:
    # "Without dead reckoning ... the former default PFC on one of 100 ms":
    # it falls on a shorter loss at cruise than any default.
    fresh = _study().without_dead_reckoning()
    ideal = float(fresh["no_reckoning_ideal"])
    assert all(float(v) > ideal for k, v in fresh.items() if k != "no_reckoning_ideal" and v != "-")
