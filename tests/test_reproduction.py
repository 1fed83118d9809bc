"""The reproduction report says what the code does: its tables are those of a
fresh run, and ``twmr reproduce`` writes the files it promises."""

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from twmr import reproduce

DOC = Path(__file__).resolve().parents[1] / "docs" / "reproduction.md"


@pytest.fixture(scope="module")
def results():
    return reproduce.run()


def test_doc_tables_are_a_fresh_run(results):
    # Simulations are deterministic, so the rounded tables must match exactly;
    # a change of behaviour shows up here until the doc is regenerated with
    # `twmr reproduce --out docs/figures --doc docs/reproduction.md`.
    tables = reproduce.doc_tables(DOC)
    assert tables["metrics"] == reproduce.metrics_table(results)
    assert tables["analysis"] == reproduce.analysis_table()


def test_reproduce_command_writes_figures_and_tables(tmp_path):
    pytest.importorskip("matplotlib")
    out = subprocess.run(
        [sys.executable, "-m", "twmr", "reproduce", "--out", str(tmp_path), "--quiet"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    for name in [
        "fig7_position.png",
        "fig8_pitch.png",
        "fig9_force.png",
        "fig10_relay51.png",
        "pfc_as_printed.png",
    ]:
        png = (tmp_path / name).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000, name
    rows = list(csv.DictReader((tmp_path / "metrics.csv").open(encoding="utf-8")))
    assert {r["run"] for r in rows} == {e.key for e in reproduce.EXPERIMENTS}
    pfc = next(r for r in rows if r["run"] == "pfc")
    assert float(pfc["rms_position_error"]) <= 0.10
    assert "| PFC (default) |" in (tmp_path / "summary.md").read_text(encoding="utf-8")
