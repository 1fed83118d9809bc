"""docs/faults.md's table matches a fresh run, and its claims hold.

The table is written by scripts/fault_study.py (the paper scenario with one
sensor fault; about 10 s); it is rerun here and compared as text.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _study():
    spec = importlib.util.spec_from_file_location(
        "fault_study", ROOT / "scripts" / "fault_study.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _documented() -> str:
    doc = (ROOT / "docs" / "faults.md").read_text(encoding="utf-8")
    m = re.search(r"<!-- fault table: begin -->\n(.*?)\n<!-- fault table: end -->", doc, re.S)
    assert m is not None
    return m.group(1)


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
