"""The reproduction report says what the code does: its tables are those of a
fresh run, and ``twmr reproduce`` writes the files it promises."""

import csv
import subprocess
import sys
from pathlib import Path

import _docs
import pytest

from twmr import reproduce

DOC = Path(__file__).resolve().parents[1] / "docs" / "reproduction.md"
study = _docs.study("reproduction")
markers = _docs.markers


@pytest.fixture(scope="module")
def results():
    return reproduce.run()


def test_doc_tables_are_a_fresh_run(results):
    # Simulations are deterministic, so the rounded tables must match exactly;
    # a change of behaviour shows up here until the doc is regenerated with
    # `python -m studies --write reproduction --figures`.
    tables = markers.read(DOC)
    assert tables["reproduction.metrics"] == markers.block_text(reproduce.metrics_table(results))
    assert tables["reproduction.analysis"] == markers.block_text(reproduce.analysis_table())


# The numbers docs/reproduction.md quotes that are inputs, not results: the
# scenario and robot (section "Setup"), the designs' options, the paper's own
# figures and the targets it is judged by, the thresholds the text names.
# Everything else that is a digit must sit in a generated table or a value
# marker, so that it is checked against the fresh run.
REPRODUCTION_INPUTS = [
    "3 kg load 0.4 m",
    "1.25 N m",
    "0.25 ms",
    "1 s hold",
    "21 s",
    "t = 0",
    "n_h = 3",
    "n_h = 2",
    "n_B = 3",
    "T_CLRT = 0.2 s",
    "T_CLRT = 0.4 s",
    "T_CLRT = 0.6 s",
    "0.2 s",
    "1.15",
    "target 0.10",
    "target 0.02",
    "-50 to +40 degrees",
    "first 0.1 s",
    "-55 degrees",
    "1 kHz",
    "6x3",
    "near 0",
    "preset: 0,",
    "every 10 ticks",
    "0-100 kg",
    "RK4",
    "B3",
]


def test_doc_sentences_quote_a_fresh_run(results):
    # Every marked number is what the fresh run gives (formatted as the text
    # shows it), and every generated value is quoted somewhere.
    text = DOC.read_text(encoding="utf-8")
    fresh = study.prose_values(results)
    marked = {
        m.key.removeprefix("reproduction."): m.text for m in markers.find(text) if not m.block
    }
    assert set(marked) == set(fresh)
    for key, value in marked.items():
        assert value == fresh[key], f"{key}: the doc says {value!r}, a fresh run {fresh[key]!r}"
    # No number of a sentence escapes the check.
    assert markers.unmarked_numbers(text, REPRODUCTION_INPUTS) == []


def test_readme_quotes_a_fresh_run(results):
    # The figures the README quotes (the PFC's RMS error, the printed
    # design's fall) are markers of this study too.
    readme = markers.read(DOC.parents[1] / "README.md")
    quoted = {k.removeprefix("reproduction."): v for k, v in readme.items()}
    assert quoted and set(quoted) <= set(study.prose_values(results))
    fresh = study.prose_values(results)
    assert {k: fresh[k] for k in quoted} == quoted


def test_unmarked_numbers_finds_a_stray_figure():
    # The scanner itself: a measured figure typed into a sentence is found,
    # the same figure in a marker or a generated table is not.
    doc = "The robot falls at 1.60 s (49).\n<!--gen:x.table-->\n| 2.5 |\n<!--/gen-->\n"
    assert len(markers.unmarked_numbers(doc, [])) == 3  # the digits 1, 6, 0
    marked = doc.replace("1.60", "<!--gen:x.fall-->1.60<!--/gen-->")
    assert markers.unmarked_numbers(marked, []) == []
    assert (
        markers.fill("at <!--gen:x.a-->?<!--/gen--> s", {"x.a": "2"})
        == "at <!--gen:x.a-->2<!--/gen--> s"
    )


def test_the_sentences_claims_hold(results):
    # The qualitative claims around the numbers: the printed preset and each
    # of its readings fall, preset="ideal" and twmr's default do not; (40) and
    # (51) sit at the limit on every tick; (51) ends further from the target
    # than (40).
    for key in ("pfc_printed", "pfc_printed_readings", "pfc_printed_inertia_rate", "n_h_3_alone"):
        assert results[key].fallen, key
    assert not results["pfc"].fallen and not results["pfc_default"].fallen
    m = {k: r.metrics() for k, r in results.items()}
    assert m["paper_40"]["saturation_fraction"] == m["relay_51"]["saturation_fraction"] == 1.0
    assert m["relay_51"]["final_position_error"] > m["paper_40"]["final_position_error"]
    # "With the load known to the model the term hardly matters": the
    # inertia-rate term moves the fall by less than a fifth of what it does
    # with the load unknown.
    values = study.prose_values(results)
    v = {k: float(x) for k, x in values.items() if k.endswith("fall")}
    unknown = abs(v["readings_fall"] - v["old_fall"])
    assert abs(v["known_ir_fall"] - v["known_fall"]) < 0.2 * unknown


def test_the_claims_about_the_defaults_hold(results):
    # "twmr's default tracks closer" than preset="ideal": a smaller RMS and
    # final error, and fewer ticks at the force limit; "its slower reference
    # trajectory gives most of the smaller RMS error": preset="ideal" at the
    # default's T_CLRT closes more than half the gap, but ends further off
    # than preset="ideal" (the larger static offset); "its sensing options
    # cost little": preset="offset_free" within a tenth of the default's RMS;
    # on the harsher variant the default ends closer than preset="ideal".
    v = study.prose_values(results)
    numbers = (
        "pfc_rms default_rms ideal_slow_rms ideal_final ideal_slow_final offset_free_rms "
        "grab_final grab_default_final"
    )
    f = {k: float(v[k]) for k in numbers.split()}
    d, i = results["pfc_default"].metrics(), results["pfc"].metrics()
    assert d["rms_position_error"] < i["rms_position_error"]
    assert d["final_position_error"] < i["final_position_error"]
    assert d["saturation_fraction"] < i["saturation_fraction"]
    gap = f["pfc_rms"] - f["default_rms"]
    assert f["pfc_rms"] - f["ideal_slow_rms"] > 0.5 * gap
    assert f["ideal_slow_final"] > f["ideal_final"]
    assert abs(f["offset_free_rms"] - f["default_rms"]) < 0.1 * f["default_rms"]
    assert f["grab_default_final"] < f["grab_final"]
    assert v["default_points"] != v["ideal_points"]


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
    summary = (tmp_path / "summary.md").read_text(encoding="utf-8")
    assert '| PFC (preset="ideal") |' in summary and "| PFC (twmr's defaults) |" in summary
