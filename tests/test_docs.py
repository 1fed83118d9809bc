"""The README says what the code does: its tour runs, the parameter table of
docs/model.md is the core's, and CI runs exactly its test command."""

import os
import re
from pathlib import Path

import pytest

import twmr

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


@pytest.mark.skipif(
    os.environ.get("TWMR_README_TOUR_RAN") == "1",
    reason="CI ran the tour already, on a fresh `pip install .` (scripts/readme_tour.py)",
)
def test_tour_runs():
    block = re.search(r"## A short tour \(Python\)\n\n```python\n(.*?)```", README, re.S)
    assert block is not None
    exec(compile(block.group(1), "README tour", "exec"), {})


def test_parameter_table_matches_the_core():
    # docs/model.md's table of RobotParams (studies/model.py), against the
    # core's symbols and units and the defaults.
    import _docs

    page = _docs.between("model.md", "model.parameters")
    rows = re.findall(r"^\| `(\w+)` \| ([^|]+) \| ([^|]+) \| ([^|]+) \|$", page, re.M)
    table = {name: (sym.strip(), unit.strip()) for name, sym, _, unit in rows}
    expected = {n: (s, u) for n, s, u in twmr.RobotParams.symbols()}
    assert table == expected
    assert page == _docs.study("model").parameter_table()


def test_ci_runs_the_readme_test_command():
    command = re.search(r"The whole test suite.*?```sh\n(.*?)\n```", README, re.S)
    assert command is not None
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert command.group(1).strip() in [line.strip() for line in ci]
