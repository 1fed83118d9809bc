"""The defaults are the candidates the study chose (docs/defaults.md), and
the study's figures of the defaults hold on a fresh run.

Runs are bit-identical on any machine (every transcendental function through
the libm crate; tests/test_robot_ready.py), so twmr's own cells are compared
as the text the doc shows; the MuJoCo cells within 2 mm (another engine's
arithmetic)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from studies import defaults as ds
from studies import markers
from twmr._rust import core

ROOT = Path(__file__).resolve().parents[1]


def _between(name: str) -> str:
    return markers.between("defaults.md", f"defaults.{name}") + "\n"


def _chosen() -> dict[str, tuple[str, dict[str, object]]]:
    out = {}
    for line in _between("chosen").splitlines():
        m = re.match(r"- (\w+): (.*): `(.*)`$", line)
        assert m, line
        kind = {v: k for k, v in ds.LABEL.items()}[m.group(1)]
        opts = {k: (math.inf if v == "inf" else v) for k, v in json.loads(m.group(3)).items()}
        out[kind] = (m.group(2), opts)
    return out


def _cells_table() -> dict[str, list[str]]:
    rows = _between("cells").splitlines()[2:]
    out = {}
    for r in rows:
        cells = [c.strip() for c in r.strip("|").split("|")]
        out[cells[0]] = cells[1:]
    return out


def test_the_code_defaults_are_the_chosen_candidates() -> None:
    """Every option of each kind, resolved, is the same with no options as with
    the study's chosen candidate."""
    chosen = _chosen()
    assert set(chosen) == set(ds.KINDS)
    for kind, (name, opts) in chosen.items():
        assert core.option_values(kind, {}) == core.option_values(kind, opts), (kind, name)


def test_the_chosen_candidates_are_the_studys_rule_on_the_doc_table() -> None:
    """The doc marks as default the candidates its own table says meet every
    target with the least torque noise."""
    table = _between("candidates").splitlines()[2:]
    chosen = _chosen()
    for kind, (name, _) in chosen.items():
        rows = [r for r in table if r.startswith(f"| {ds.LABEL[kind]} |")]
        passing = [r for r in rows if r.rstrip().endswith("| none |")]
        marked = [r for r in rows if "**(default)**" in r]
        assert passing, kind
        assert len(marked) == 1 and name in marked[0], kind
        noise = lambda r: float(r.split("|")[3])  # noqa: E731
        assert marked[0] in passing
        assert noise(marked[0]) == min(noise(r) for r in passing)


def _fresh_row(key: str, cell: ds.Cell) -> list[str]:
    chosen = _chosen()
    out = []
    for kind in ds.KINDS:
        m = ds.run_cell(kind, chosen[kind][1], cell)
        out.append(ds.format_cell(m))
    return out


TWMR_GROUPS = ("ideal", "noisy", "slip")


@pytest.mark.parametrize(
    "cell", [c for c in ds.cells(mujoco=False) if c.group in TWMR_GROUPS], ids=lambda c: c.name
)
def test_the_doc_figures_of_the_defaults_are_a_fresh_run(cell: ds.Cell) -> None:
    """The ideal, noisy and slip-model cells (the issue's targets) of every
    kind's default, rerun and formatted as the doc formats them."""
    key = f"{cell.group}/{cell.name}"
    assert _fresh_row(key, cell) == _cells_table()[key]


def test_the_targets_hold_for_the_defaults_on_a_fresh_run() -> None:
    """The done-when targets on the rerun cells, checked on numbers (not on
    the doc's text): no fall, slip-model RMS <= 0.03 m and saturation <= 5 %,
    noisy RMS <= 0.025 m and saturation <= 5 %, and the default PFC's paper
    RMS <= 0.02 m and paper_grab RMS <= 0.05 m."""
    for cell in ds.cells(mujoco=False):
        if cell.group not in TWMR_GROUPS:
            continue
        for kind, m in zip(ds.KINDS, [ds.run_cell(k, {}, cell) for k in ds.KINDS], strict=True):
            assert m["fall"] is None, (kind, cell.name)
            if cell.group == "slip":
                assert m["rms"] <= 0.03 and m["sat"] <= 0.05, (kind, cell.name, m)
            if cell.group == "noisy":
                assert m["rms"] <= 0.025 and m["sat"] <= 0.05, (kind, cell.name, m)
            if cell.group == "ideal" and kind == "pfc":
                limit = 0.02 if cell.name == "paper" else 0.05
                assert m["rms"] <= limit, (cell.name, m)


def test_the_robustness_map_row_at_30_percent() -> None:
    """The map's row at 30 % model error (24 cases) for every kind's default:
    none fails (the doc's >= 99 % over the rows up to 30 %)."""
    from studies import comparison as cs

    for i, _, _, sc, model in cs.robustness_cases():
        if abs(cs.ERRORS[i] - 0.3) > 1e-9:
            continue
        for kind in ds.KINDS:
            assert ds.run_map_case(kind, {}, sc, model), (kind, model)


def test_a_mujoco_cell_of_the_default_pfc() -> None:
    """The independent plant with encoder odometry and the raw IMU: within
    2 mm of the doc's figures (MuJoCo's arithmetic is its own)."""
    pytest.importorskip("mujoco")
    cell = next(c for c in ds.cells(mujoco=True) if c.group == "mujoco" and "mu 0.6" in c.name)
    m = ds.run_cell("pfc", {}, cell)
    doc = _cells_table()[f"{cell.group}/{cell.name}"][0]
    rms, final = (float(x) for x in doc.split(",")[0].split(" / "))
    assert m["fall"] is None
    assert abs(m["rms"] - rms) < 2e-3 and abs(m["final"] - final) < 2e-3, (m, doc)
    assert m["rms"] <= 0.03 and m["final"] <= 0.03


def test_the_limits_table_is_a_fresh_run_and_says_what_the_page_says():
    # docs/defaults.md, "Limits": the light robot's 10 m step under the PFC
    # on slip.toml's sensors (about 5 s). Shaping's acceleration bound is a
    # tenth of the motors' force, which on this strong, light robot is
    # within a floor of friction 1.0 only with the PFC's slip_traction 0.3:
    # 0.5 falls there, every slip variant falls at 0.8, a lower
    # shaping_friction changes nothing (the force fraction's bound is the
    # lower one), and a smaller force fraction or an acceleration limit
    # hold on every floor.
    fresh = ds.limits_table()
    assert _between("limits") == fresh
    rows = {r.split(" | ")[0].lstrip("| "): r.split(" | ")[1:] for r in fresh.splitlines()[2:]}
    fell = {name: [c.startswith("fell") for c in cells] for name, cells in rows.items()}
    assert fell["default"] == [True, False, False, False]
    assert fell["slip_traction 0.5 (the LQR's and the MPC's)"][:2] == [True, True]
    assert all(f[0] for name, f in fell.items() if name.startswith("slip_"))
    assert rows["shaping_friction 0.6"] == rows["default"]
    assert not any(fell["shaping_force_fraction 0.05"] + fell["shaping_max_accel 1 m/s^2"])
