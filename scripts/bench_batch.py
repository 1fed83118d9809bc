"""Batch throughput: closed-loop ticks per second per core with
physics at 0.25 ms, and the speed-up of `twmr.simulate_batch` from 1 to 2
threads, measured side by side in one run. Writes the section between the
`batch:` markers of BENCHMARKS.md.

Run: python scripts/bench_batch.py --doc BENCHMARKS.md
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import statistics
import time
from pathlib import Path

import twmr

# The markers of its section of BENCHMARKS.md (studies/markers.py).
BEGIN, END = "<!--gen:benchmarks.batch-->", "<!--/gen-->"


def measure(repeats: int) -> dict[str, float]:
    scs = [twmr.presets.paper(load_mass=0.25 * i) for i in range(16)]
    c = twmr.PfcController()
    ticks = sum(len(r.t) for r in twmr.simulate_batch(scs, c, threads=1))
    out: dict[str, float] = {"runs": len(scs), "ticks": ticks}
    for threads in (1, 2):
        walls, cpus = [], []
        for _ in range(repeats):
            w0, c0 = time.perf_counter(), time.process_time()
            twmr.simulate_batch(scs, c, threads=threads)
            walls.append(time.perf_counter() - w0)
            cpus.append(time.process_time() - c0)
        out[f"wall_{threads}"] = statistics.median(walls)
        out[f"wall_{threads}_min"], out[f"wall_{threads}_max"] = min(walls), max(walls)
        out[f"cpu_{threads}"] = statistics.median(cpus)
    return out


def report(m: dict[str, float]) -> str:
    per_core = m["ticks"] / m["cpu_1"]
    speedup = m["wall_1"] / m["wall_2"]
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    met1 = "yes" if per_core >= 4e5 else "no"
    met2 = "yes" if speedup >= 1.8 else "no"
    row1 = (
        f"| closed-loop ticks per second per core: >= 4e5 | {per_core:.3g} "
        f"(CPU time, 1 thread) | {met1} |"
    )
    ranges = (
        f"{m['wall_1_min']:.3f}-{m['wall_1_max']:.3f} s, "
        f"{m['wall_2_min']:.3f}-{m['wall_2_max']:.3f} s"
    )
    row2 = (
        f"| speed-up from 1 to 2 threads: >= 1.8x | {speedup:.2f}x (wall "
        f"{m['wall_1']:.3f} s -> {m['wall_2']:.3f} s; ranges {ranges}) | {met2} |"
    )
    return f"""{BEGIN}
## Batch throughput

`python scripts/bench_batch.py --doc BENCHMARKS.md`: {int(m["runs"])} runs of the 21 s paper
scenario ({int(m["ticks"])} closed-loop ticks, physics at 0.25 ms, logging every tick)
through `twmr.simulate_batch`, median of the repetitions. Load average when
written: {load}; {platform.processor() or platform.machine()}, {os.cpu_count()} cores.

| target | measured | met? |
| --- | --- | --- |
{row1}
{row2}

The speed-up needs both cores free: on a shared machine it measures the
share of the second core the other users leave.
{END}
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--doc", type=Path)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    section = report(measure(args.repeats))
    print(section)
    if args.doc:
        text = args.doc.read_text(encoding="utf-8")
        if BEGIN in text:
            text = re.sub(
                re.escape(BEGIN) + ".*?" + re.escape(END) + "\n", section, text, flags=re.S
            )
        else:
            text = text.rstrip("\n") + "\n\n" + section
        args.doc.write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
