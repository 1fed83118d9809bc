"""docs/design.md says what a fresh run of studies/design.py gives: its
tables and every number its sentences quote (about a minute: the closed-loop
check simulates 360 seeded cases)."""

from pathlib import Path

import _docs
import pytest

import twmr

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "design.md"
design_study = _docs.study("design")
markers = _docs.markers

# The numbers docs/design.md quotes that are inputs: the grid and the rule
# of the recommendation, the designs' options, the error ranges asked for,
# the case set of docs/reliability.md, and the illustration of a decay rate.
DESIGN_INPUTS = [
    "n_h = 3",
    "n_h = 2",
    "n_h = 1",
    "n_B = 3",
    "n_B = 2",
    "n_B = 1",
    "n_B > 2 n_h",
    "T_CLRT = 0.2 s",
    "T_CLRT = 0.4 s",
    "T_CLRT = 0.6 s",
    "(0.2-1.0 s)",
    "0.2-1.0 s in 0.1 s steps",
    "n_h 1-3, n_B 1-3",
    "(1, 1), (1, 0.3), (1, 0.1)",
    "weights (1, 1)",
    "weights (1, 0.3)",
    "margins 1.0, 1.15, 1.3",
    "margin 1.15",
    "1.15",
    "-2 means errors shrink by e every 0.5 s",
    "-10..+10 % or -20..+20 %",
    "up to 10 %",
    "up to 20 %",
    "2000 seeded draws",
    "+-10 %",
    "+-20 %",
    "20 % error",
    "20 % off",
    "at 20 %",
    "10 % model error",
    "1 m/s^2",
    "1/s",
    "m per m/s^2",
    "6 output conditions",
    "two outputs at three points",
    "by 3 parameters",
    "2 conditions, 2 parameters",
    "4 conditions, 3 parameters",
    "3 kg load",
    "3 kg",
    "(and 5 kg)",
    "40 seeded cases",
    "0-5 kg",
    "5 N s",
    "<= 0.05 m",
    "0.05 m",
    "120 cases",
    "0.6 s designs",
    "margin 1.15 (1.3",
    "+-10 deg",
    "at 10 %",
    "weights (1, 0.1)",
    "Weights (1, 0.1)",
    "B3",
]


@pytest.fixture(scope="module")
def fresh():
    params = twmr.RobotParams()
    data = design_study.validation_data()
    return params, data, design_study.prose_values(params, data)


def test_design_doc_tables_are_a_fresh_run(fresh):
    # The studies are seeded and deterministic: the rounded tables must match
    # exactly until the doc is regenerated with
    # `python -m studies --write design`.
    params, data, _ = fresh
    doc = markers.read(DOC)
    block = markers.block_text
    assert doc["design.named"] == block(design_study.linear_table(params))
    assert doc["design.recommend"] == block(design_study.recommendations())
    assert doc["design.check"] == block(design_study.validation(data))


def test_design_doc_sentences_quote_a_fresh_run(fresh):
    _, _, values = fresh
    text = DOC.read_text(encoding="utf-8")
    marked = {m.key.removeprefix("design."): m.text for m in markers.find(text) if not m.block}
    assert set(marked) == set(values)
    for key, value in marked.items():
        assert value == values[key], f"{key}: the doc says {value!r}, a fresh run {values[key]!r}"
    assert markers.unmarked_numbers(text, DESIGN_INPUTS) == []


def test_design_doc_claims_hold(fresh):
    # The qualitative claims around the numbers. The printed family (n_h 3,
    # n_B 3, unit weights) is unstable for every T_CLRT; the stable n_h = 3
    # designs are slower than the design without margin; the default (the
    # first candidate, with the disturbance state) has the most tracked cases
    # at 20 % model error and all of them at 10 %, and tracks the paper
    # scenario closer than the default before it.
    import numpy as np

    params, data, values = fresh
    dm = twmr.analysis.design_map(params)
    i, j, w = dm.n_h.index(3), dm.n_b.index(3), dm.output_weights.index((1.0, 1.0))
    assert np.all(dm.radius_model[i, j, :, w] > 1.0)
    assert float(values["n_h_3_best"]) > float(values["no_margin_model"])
    tracked = [sum(design_study._tracked(d["cases"][1])) for d in data.values()]
    assert tracked[0] == max(tracked)
    assert values["chk_d10"] == "40/40"
    assert float(values["chk_rms_default"]) < float(values["chk_rms_plain"])
    assert float(values["chk_load_default"]) >= float(values["chk_load_plain"])
