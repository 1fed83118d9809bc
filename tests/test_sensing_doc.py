"""docs/sensing.md's table matches a fresh run, and its claims hold.

The table is written by scripts/sensing_study.py; every row is rerun here
(30 paper-scenario runs, a few seconds) and compared as text, so a change of
any controller or of the sensor model that moves a figure fails until the doc
is regenerated.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _study():
    spec = importlib.util.spec_from_file_location(
        "sensing_study", ROOT / "scripts" / "sensing_study.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _documented() -> str:
    doc = (ROOT / "docs" / "sensing.md").read_text(encoding="utf-8")
    m = re.search(r"<!-- sensing table: begin -->\n(.*?)\n<!-- sensing table: end -->", doc, re.S)
    assert m is not None
    return m.group(1)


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
