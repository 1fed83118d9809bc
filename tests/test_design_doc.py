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
    # designs are slower than the design without margin.
    import numpy as np

    params, data, values = fresh
    dm = twmr.analysis.design_map(params)
    i, j, w = dm.n_h.index(3), dm.n_b.index(3), dm.output_weights.index((1.0, 1.0))
    assert np.all(dm.radius_model[i, j, :, w] > 1.0)
    assert float(values["n_h_3_best"]) > float(values["no_margin_model"])


def test_design_doc_claims_about_the_candidates_hold(fresh):
    # The closed-loop check: every offset-free design tracks at least as many
    # cases as preset="ideal" at each level, and all of them at 10 %;
    # preset="ideal"'s misses at 20 % are offsets, not falls; T_CLRT 0.6 s
    # without integral action tracks fewer than 0.4 s at 20 % (the larger
    # offset); the offset-free design tracks the paper scenario closer and
    # carries at least as much; with noisy sensors the default ends closer
    # and saturates less than preset="ideal", and weights (1, 1) saturate
    # less than (1, 0.1); nothing falls.
    _, data, values = fresh
    n = design_study._tracked
    for level in range(3):
        ideal = sum(n(data["ideal"]["cases"][level]))
        for k in ("default", "of", "of_w01"):
            assert sum(n(data[k]["cases"][level])) >= ideal, (k, level)
            assert level > 0 or all(n(data[k]["cases"][level])), k
    cases = data["ideal"]["cases"][1]
    fails = [c for c, ok in zip(cases, n(cases), strict=True) if not ok]
    assert fails and not any(fell for _, fell, _ in fails)
    assert sum(n(data["ideal06"]["cases"][1])) < sum(n(data["ideal"]["cases"][1]))
    numbers = "of_rms default_rms ideal_rms of_load ideal_load default_noisy ideal_noisy"
    f = {f"chk_{k}": float(values[f"chk_{k}"]) for k in numbers.split()}
    f.update(
        {f"chk_{k}_sat": float(values[f"chk_{k}_sat"]) for k in ("default", "ideal", "of_w01")}
    )
    assert f["chk_of_rms"] < f["chk_ideal_rms"] and f["chk_default_rms"] < f["chk_ideal_rms"]
    assert f["chk_of_load"] >= f["chk_ideal_load"]
    assert f["chk_default_noisy"] < f["chk_ideal_noisy"]
    assert f["chk_default_sat"] < f["chk_ideal_sat"]
    assert data["of"]["noisy"]["saturation_fraction"] < f["chk_of_w01_sat"] / 100
    assert set(values["chk_fell"].split(", ")) == {"0"}


def test_design_doc_claims_about_the_defaults_hold():
    # "twmr's default and preset="offset_free" are that design with weights
    # (1, 1)": the rule with the disturbance state, but for the weights; and
    # the rule without it gives options that do not name offset_free, so the
    # controller's default (the disturbance state) is added unless
    # offset_free="off" is given with them. preset="ideal" is the rule's
    # design without integral action.
    from twmr._core import option_values

    free = twmr.analysis.recommend_design(load_mass=3.0, offset_free=True)["options"]
    rec = twmr.analysis.recommend_design(load_mass=3.0)["options"]
    for preset in ("default", "offset_free"):
        o = option_values("pfc", {"preset": preset})
        assert {k: o[k] for k in free if k != "output_weights"} == {
            k: v for k, v in free.items() if k != "output_weights"
        }, preset
        assert tuple(o["output_weights"]) == (1.0, 1.0)
    assert "offset_free" not in rec
    assert option_values("pfc", rec)["offset_free"] == "disturbance"
    ideal = option_values("pfc", {"preset": "ideal"})
    assert {k: ideal[k] for k in rec} == {k: v for k, v in rec.items()}
    assert ideal["offset_free"] == "off"
