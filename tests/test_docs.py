"""The README says what the code does: its tour runs, its parameter table is the
core's, and CI runs exactly its test command."""

import re
from pathlib import Path

import twmr

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_tour_runs():
    block = re.search(r"## A short tour \(Python\)\n\n```python\n(.*?)```", README, re.S)
    assert block is not None
    exec(compile(block.group(1), "README tour", "exec"), {})


def test_parameter_table_matches_the_core():
    rows = re.findall(r"^\| `(\w+)` \| ([^|]+) \| ([^|]+) \| ([^|]+) \|$", README, re.M)
    table = {name: (sym.strip(), unit.strip()) for name, sym, _, unit in rows}
    expected = {n: (s, u) for n, s, u in twmr.RobotParams.symbols()}
    assert table == expected


def test_ci_runs_the_readme_test_command():
    command = re.search(r"The whole test suite.*?```sh\n(.*?)\n```", README, re.S)
    assert command is not None
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert command.group(1).strip() in [line.strip() for line in ci]
