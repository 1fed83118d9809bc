"""The measured tables of BENCHMARKS.md: timings and instruction counts of
this machine, written by ``scripts/bench.sh`` (criterion, ``bench_python.py``,
``bench_batch.py``, ``bench_envs.py``, ``callgrind.sh``) and
``scripts/robot_figures.sh``, never rerun by ``python -m studies``: a timing
cannot be compared with another machine's, so these parts are listed (and
their markers checked) but neither written nor compared here.
"""

from __future__ import annotations

from pathlib import Path

from studies import Part


def _measured(_figures: Path | None) -> dict[str, str]:
    raise RuntimeError("measured by scripts/bench.sh, not by python -m studies")


PARTS = (
    Part("criterion", _measured, ("criterion",), measured=True, about="scripts/bench_report.py"),
    Part("batch", _measured, ("batch",), measured=True, about="scripts/bench_batch.py"),
    Part("envs", _measured, ("envs",), measured=True, about="scripts/bench_envs.py"),
    Part("robot", _measured, ("robot",), measured=True, about="scripts/robot_figures.sh"),
)
