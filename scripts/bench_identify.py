"""How long ``twmr.identify`` takes on a 30 s log: the median of N runs.

    python scripts/bench_identify.py            # 15 runs per log
    python scripts/bench_identify.py --runs 31

The logs are 30 s of the shipped identification experiment (1 kHz, 30000
rows; ``twmr.presets.excitation``, balanced by
``twmr.identification.excitation_controller``), as
``scripts/identification_study.py`` records them: the robot of other
geometry with the default prior, the reference robot with the default
prior, and the other robot with a prior 20 % off. Each is identified
``--runs`` times after one warm-up run; printed are the median, the
fastest and the slowest wall time, the median CPU time of the process
(``time.process_time``: numpy may use more than one thread), and the same
for reading the log from CSV and identifying it (``twmr identify LOG``'s
work). The machine's load moves wall times (``docs/identification.md``
quotes a run and the load average it ran at).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import twmr

sys.path.insert(0, str(Path(__file__).resolve().parent))
import identification_study as st  # noqa: E402


def _time(fn, runs: int) -> tuple[list[float], list[float]]:
    fn()  # warm-up
    wall, cpu = [], []
    for _ in range(runs):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return wall, cpu


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=15, help="timed runs per log (15)")
    args = ap.parse_args(argv)
    geometry = st.other_geometry()
    cases = {
        "other geometry, default prior": (geometry, st.default_model(geometry), None),
        "reference robot, default prior": (
            st.reference_robot(),
            st.default_model(st.reference_robot()),
            None,
        ),
        "other robot, prior 20 % off": (
            st.other_robot(),
            st.prior_of(st.other_robot()),
            st.stated_prior(st.other_robot()),
        ),
    }
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"# twmr {twmr.__version__}, {os.cpu_count()} CPUs, load average {load:.2f}")
    print(f"# {args.runs} runs per log after one warm-up; wall and process CPU time")
    print("| log | rows | identify: median | fastest | slowest | CPU median | read + identify |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as tmp:
        for name, (true, model, prior) in cases.items():
            log = twmr.log.result_log(st.record(true, model))
            path = log.write(Path(tmp) / "run.csv")

            def ident(log=log, prior=prior) -> None:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    twmr.identify(log, prior=prior)

            def read_and_ident(path=path, prior=prior) -> None:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    twmr.identify(twmr.read_log(path), prior=prior)

            wall, cpu = _time(ident, args.runs)
            wall_r, _ = _time(read_and_ident, max(3, args.runs // 3))
            print(
                f"| {name} | {len(log)} | {1000 * statistics.median(wall):.0f} ms "
                f"| {1000 * min(wall):.0f} ms | {1000 * max(wall):.0f} ms "
                f"| {1000 * statistics.median(cpu):.0f} ms "
                f"| {1000 * statistics.median(wall_r):.0f} ms |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
