"""docs/comparison.md's sentences against its own generated tables: every
number a sentence quotes is a marker (``python -m studies --check comparison``
reruns them, about five minutes, not in CI), and the claims around them hold
for the tables and markers as written."""

from pathlib import Path

import _docs

DOC = Path(__file__).resolve().parents[1] / "docs" / "comparison.md"
markers = _docs.markers
study = _docs.study("comparison")

# The numbers the page quotes that are inputs: the designs' options, the
# scenarios, the map's grid and thresholds, the timing set-up.
COMPARISON_INPUTS = [
    "1 ms controller period",
    "12 blocks of 40 ticks (0.48 s",
    "(12 variables",
    "20 blocks of 25 ticks",
    "n_h = 2, n_B = 3, T_CLRT = 0.6 s",
    "T_CLRT = 0.4 s",
    "T_CLRT = 0.6 s",
    "T_CLRT 0.4 s",
    "T_CLRT 0.6 s",
    "0.1 N m",
    "21,000 ticks",
    "105,000 ticks",
    "2-core",
    "<= 0.05 m",
    "0.05 m",
    "4 seeded models",
    "+-10 %",
    "+-20 %",
    "+-50 %",
    "beyond 30 %",
    "worse than 0.4 s",
    "with 1 s",
    "with 3 s",
    "at 0.6 s 1 s",
    "2 s",
    "3 s",
    "5 s",
    "1.25 N m",
    "t = 0",
    "= 40 N",
    "1.5 m/s^2",
    "m/s^2",
    "21 s",
    "1024-count",
    "15 N s",
    "1 ms period",
]


def _rows(key):
    table = markers.read(DOC)[f"comparison.{key}"]
    return [[c.strip() for c in line.strip("|").split("|")] for line in table.splitlines()[2:]]


def _pct(cell):
    return float(cell.split(" %")[0])


def test_comparison_doc_quotes_only_markers():
    text = DOC.read_text(encoding="utf-8")
    assert markers.unmarked_numbers(text, COMPARISON_INPUTS) == []
    # Every controller of the study is in the scenarios table and the map.
    names = {r[1] for r in _rows("scenarios")}
    assert names == set(study.CONTROLLERS) == {r[0] for r in _rows("robustness")}


def test_comparison_doc_claims_hold():
    doc = {k.removeprefix("comparison."): v for k, v in markers.read(DOC).items()}
    runs = {(r[0], r[1]): r for r in _rows("scenarios")}
    paper, grab, noisy, push, limit = study.PAPER, study.GRAB, study.NOISY, study.PUSH, study.LIMIT
    rms = {c: float(runs[paper, c][2]) for s, c in runs if s == paper}
    tags = study.TAGS
    # "On the paper scenario the LQR and the MPC track best" (their defaults),
    # with the least torque of the controllers that track.
    best = sorted(rms, key=rms.get)[:2]
    assert set(best) == {tags["lqr"], tags["mpc"]}
    tau = {c: float(runs[paper, c][6]) for c in rms}
    assert max(tau[tags["lqr"]], tau[tags["mpc"]]) < min(
        tau[tags[t]] for t in ("pfc", "pfc_ideal", "of", "lqr_ideal")
    )
    # The torque limit: with shaping nothing falls; without it some do, some not.
    assert all(runs[limit, c][8] == "-" for c in rms)
    assert doc["s_unshaped_fell"] != "none" and doc["s_unshaped_up"] != "none"
    # The grab: the defaults and the offset-free PFC closer than preset="ideal".
    finals = {c: float(runs[grab, c][4]) for c in rms}
    within = max(finals[tags[t]] for t in (*study.DEFAULTS, "of"))
    assert within == float(doc["s_grab_defaults"]) < finals[tags["pfc_ideal"]]
    # Noise: the defaults' force stays off its limit, preset="ideal"'s does not.
    sat = {c: _pct(runs[noisy, c][7]) for c in rms}
    assert max(sat[tags[t]] for t in study.DEFAULTS) < sat[tags["pfc_ideal"]]
    # The push: no default takes it for a slip, and every one ends as close
    # as the controllers for exact measurements (within the farthest of them).
    assert doc["s_push_slip"] == "none"
    pushed = {c: float(runs[push, c][4]) for c in rms}
    exact = [tags[t] for t in ("pfc_ideal", "of", "lqr_ideal", "mpc_ideal")]
    assert max(pushed[tags[t]] for t in study.DEFAULTS) <= max(pushed[c] for c in exact)
    # The map: preset="ideal" tracks every case up to +-10 %, and fewer
    # overall than every other controller with integral action; the cascade
    # none; the tuned cascade every case without model error.
    rmap = {r[0]: [_pct(x) for x in r[1:7]] for r in _rows("robustness")}
    assert rmap[tags["pfc_ideal"]][:2] == [100.0, 100.0]
    for t in ("pfc", "of", "lqr", "lqr_ideal", "mpc", "mpc_ideal"):
        assert sum(rmap[tags[t]]) > sum(rmap[tags["pfc_ideal"]]), t
    assert sum(rmap[tags["cascade"]]) == 0 and rmap[tags["tuned"]][0] == 100.0
    # The variants: every one with integral action tracks all the cases up
    # to +-20 %; T_CLRT 0.6 s without it is worse than 0.4 s; too fast a
    # filter is worse at T_CLRT 0.4 s.
    variants = {r[0]: r for r in _rows("variants")}
    for name, row in variants.items():
        if "no integral action" not in name:
            assert [_pct(x) for x in row[2:5]] == [100.0] * 3, name
    assert float(doc["v_ideal06_all"]) < float(doc["v_ideal_all"])
    assert float(doc["v_tau1_04"]) < float(doc["v_tau3_04"])
    assert float(doc["v_tau1"]) <= float(doc["v_tau2"])
