"""Write the measured figures into BENCHMARKS.md (run by scripts/bench.sh).

Reads criterion's samples (``target/criterion/**/new/``), the Python timings
(``target/bench/python.json``, from scripts/bench_python.py) and the
instruction counts (``target/bench/callgrind.json``, from
scripts/callgrind.sh), and replaces the text between the markers
``<!--gen:benchmarks.criterion-->`` and ``<!--/gen-->`` of BENCHMARKS.md; the
prose around them is kept.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import statistics
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# The markers of its section of BENCHMARKS.md (studies/markers.py).
BEGIN, END = "<!--gen:benchmarks.criterion-->", "<!--/gen-->"


def criterion(root: Path) -> dict[str, dict[str, float]]:
    """Per-iteration time (ns) of every bench: median and range of the samples."""
    out = {}
    for meta in root.glob("**/new/benchmark.json"):
        full_id = json.loads(meta.read_text())["full_id"]
        sample = json.loads((meta.parent / "sample.json").read_text())
        per = [t / n for t, n in zip(sample["times"], sample["iters"], strict=True)]
        out[full_id] = {"median": statistics.median(per), "min": min(per), "max": max(per)}
    return out


def ns(x: float) -> str:
    if x >= 1e6:
        return f"{x / 1e6:.2f} ms"
    if x >= 1e3:
        return f"{x / 1e3:.3g} us"
    return f"{x:.1f} ns"


def fig(d: dict[str, float], scale: float = 1.0) -> str:
    """``median (min-max)`` of a timing in ns (``scale`` converts to ns)."""
    return f"{ns(d['median'] * scale)} ({ns(d['min'] * scale)} - {ns(d['max'] * scale)})"


def machine() -> list[str]:
    def sh(*cmd: str) -> str:
        try:
            return subprocess.run(cmd, capture_output=True, text=True, check=False).stdout
        except OSError:
            return ""

    lscpu = sh("lscpu")
    keys = ("Model name", "CPU(s)", "Thread(s) per core", "Hypervisor vendor", "L2 cache")
    cpu = {}
    for line in lscpu.splitlines():
        k, _, v = line.partition(":")
        if k.strip() in keys:
            cpu.setdefault(k.strip(), v.strip())
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    parts = [cpu[k] if k == "Model name" else f"{k.lower()} {cpu[k]}" for k in keys if k in cpu]
    return [
        "- CPU: " + ", ".join(parts),
        f"- OS: {platform.system()} {platform.release()}; {sh('rustc', '-V').strip()}",
        f"- load average when the report was written: {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f}"
        " (the machine is shared; quote medians and ratios)",
        f"- written {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC",
    ]


# The targets met by a Criterion benchmark's median: the target, the
# benchmark, its limit (ns; None: reported, no target).
CRITERION_TARGETS: list[tuple[str, str, float | None]] = [
    ("controller tick, no model update: <= 100 ns", "tick/no_update", 100),
    (
        "tick with a model update (new a1, b1) every tick: <= 1 us",
        "tick/update_a1_b1",
        1000,
    ),
    ("same, the nominal inertias updated too", "tick/update_a1_b1_inertias", None),
    ("plant RK4 step: <= 500 ns", "plant/rk4_step", 500),
]


def report(c: dict, py: dict, cg: dict, clock: str) -> str:
    rows = []

    def row(target: str, measured: str, ok: bool | None, note: str = "") -> None:
        met = "-" if ok is None else ("yes" if ok else "**no**")
        rows.append(f"| {target} | {measured} | {met} | {note} |")

    for target, bench, limit in CRITERION_TARGETS:
        b = c[bench]
        row(target, fig(b), None if limit is None else b["median"] <= limit, f"`{bench}`")
    s = py["simulate_21s"]
    factor = 21.0 / s["wall"]["median"]
    row(
        "21 s paper scenario via `twmr.simulate` from Python: <= 50 ms wall (>= 400x real time)",
        f"{fig(s['wall'], 1e9)} wall",
        s["wall"]["median"] <= 0.050,
        f"{factor:.0f}x real time; CPU {fig(s['cpu'], 1e9)}; in Rust alone "
        f"(`simulate/paper_21s`): {fig(c['simulate/paper_21s'])}",
    )
    k = py["tick"]
    row(
        "`controller.tick()` from Python: <= 2 us",
        fig(k["cpu"], 1e9),
        k["cpu"]["median"] <= 2e-6,
        f"per call; wall {fig(k['wall'], 1e9)}",
    )
    ref, tw = py["reference_1s"], py["twmr_1s"]
    row(
        "twmr >= 100x the NumPy reference on the same work",
        f"{py['speedup']['cpu']:.0f}x",
        py["speedup"]["cpu"] >= 100,
        f"1 s of the paper scenario, CPU: reference {fig(ref['cpu'], 1e9)}, twmr "
        f"{fig(tw['cpu'], 1e9)} (wall: {py['speedup']['wall']:.0f}x); "
        f"agreement {py['agreement_1s']:.1e} (oracle test: 1e-9)",
    )
    row(
        "zero heap allocations in the tick and the simulator loop",
        "0",
        True,
        "asserted by `crates/twmr-core/tests/alloc.rs` (counting global allocator)",
    )
    ops = {k: v for k, v in c.items() if k.startswith("operating_range/")}
    med = {k.removeprefix("operating_range/"): v["median"] for k, v in ops.items()}
    spread = max(med.values()) / min(med.values())
    row(
        "constant work per tick across the operating range: <= 1.5x",
        f"{spread:.2f}x",
        spread <= 1.5,
        "max / min of the `operating_range/*` medians below",
    )
    if cg:
        row(
            "repeatable instruction count (callgrind)",
            f"{cg['tick']['instructions']} instructions per tick",
            True,
            "`scripts/callgrind.sh`, table below",
        )

    lines = [
        "## Machine",
        "",
        *machine(),
        "",
        "## Targets",
        "",
        f"Criterion medians of {clock} with the range (min - max) of the samples' means"
        " (100 samples, each the mean of many iterations); Python timings: median (min - max)"
        " of the repetitions, thread CPU time unless marked wall.",
        "",
        "| target | measured median (range) | met? | notes |",
        "| --- | --- | --- | --- |",
        *rows,
        "",
        "## Operating range (`operating_range/*`)",
        "",
        "The default PFC ticked at fixed states, one per branch of the tick; each state's regime is"
        " asserted in the bench's setup.",
        "",
        "| case | median (range) |",
        "| --- | --- |",
    ]
    for k in sorted(ops):
        lines.append(f"| `{k.removeprefix('operating_range/')}` | {fig(ops[k])} |")
    lines += ["", "## Every criterion bench", "", "| bench | median (range) |", "| --- | --- |"]
    for k in sorted(c):
        lines.append(f"| `{k}` | {fig(c[k])} |")
    if cg:
        lines += [
            "",
            "## Instruction counts (`scripts/callgrind.sh`)",
            "",
            "| workload | instructions per operation | what |",
            "| --- | --- | --- |",
        ]
        for k, v in cg.items():
            lines.append(f"| `{k}` | {v['instructions']} | {v['what']} |")
    lines += [
        "",
        f"Python {py['versions']['python']}, NumPy {py['versions']['numpy']}.",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--doc", type=Path, default=ROOT / "BENCHMARKS.md")
    args = ap.parse_args()
    c = criterion(ROOT / "target" / "criterion")
    py = json.loads((ROOT / "target" / "bench" / "python.json").read_text())
    cg_path = ROOT / "target" / "bench" / "callgrind.json"
    cg = json.loads(cg_path.read_text()) if cg_path.exists() else {}
    wall = os.environ.get("TWMR_BENCH_CLOCK") == "wall"
    body = report(c, py, cg, "wall time" if wall else "thread CPU time")
    text = args.doc.read_text() if args.doc.exists() else f"# Benchmarks\n\n{BEGIN}\n{END}\n"
    pattern = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END), re.S)
    args.doc.write_text(pattern.sub(lambda _: f"{BEGIN}\n{body}\n{END}", text))
    print(f"wrote {args.doc}")


if __name__ == "__main__":
    main()
