"""How long ``twmr.identify`` takes on a 30 s log: the median of N runs.

    python scripts/bench_identify.py            # 15 runs per log, printed
    python scripts/bench_identify.py --write    # and written to docs/identification.md
    python scripts/bench_identify.py --runs 31

The logs are 30 s of the shipped identification experiment (1 kHz, 30000
rows; ``twmr.presets.excitation``, balanced by
``twmr.identification.excitation_controller``), as
``studies/identification.py`` records them: the robot of other
geometry with the default prior, the reference robot with the default
prior, and the other robot with a prior 20 % off. Each is identified
``--runs`` times after one warm-up run; printed are the median, the
fastest and the slowest wall time, the median CPU time of the process
(``time.process_time``: numpy may use more than one thread), and the same
for reading the log from CSV and identifying it (``twmr identify LOG``'s
work). The machine's load moves wall times (``docs/identification.md``
quotes a run and the load average it ran at, the marker
``identification.bench``, which ``python -m studies`` never reruns).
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from studies import identification as st  # noqa: E402
from studies import markers  # noqa: E402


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
    ap.add_argument(
        "--write", action="store_true", help="write the table to docs/identification.md"
    )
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
    lines = [
        f"twmr {twmr.__version__}, {os.cpu_count()} CPUs, load average {load:.2f}; "
        f"{args.runs} runs per log after one warm-up; wall and process CPU time.",
        "",
        "| log | rows | identify: median | fastest | slowest | CPU median | read + identify |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    print("\n".join(lines))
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
            lines.append(
                f"| {name} | {len(log)} | {1000 * statistics.median(wall):.0f} ms "
                f"| {1000 * min(wall):.0f} ms | {1000 * max(wall):.0f} ms "
                f"| {1000 * statistics.median(cpu):.0f} ms "
                f"| {1000 * statistics.median(wall_r):.0f} ms |"
            )
            print(lines[-1], flush=True)
    if args.write:
        page = ROOT / "docs" / "identification.md"
        text = page.read_text(encoding="utf-8")
        new = markers.fill(text, {"identification.bench": "\n".join(lines)})
        if new == text and "<!--gen:identification.bench-->" not in text:
            raise SystemExit(f"{page}: no <!--gen:identification.bench--> marker")
        page.write_text(new, encoding="utf-8")
        print(f"rewrote {page.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
