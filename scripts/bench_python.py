"""Python-side timings for BENCHMARKS.md (run by scripts/bench.sh).

- ``simulate_21s``: ``twmr.simulate`` of the 21 s paper scenario (physics at
  0.25 ms, logging every tick), wall time per run.
- ``tick``: ``PfcController.tick`` called from Python with a float64 numpy
  state, per call.
- ``reference_1s`` and ``twmr_1s``: the same work, 1 s of the paper scenario
  (0.5 s hold) with the default PFC, by the NumPy reference of
  ``tests/reference`` and by ``twmr.simulate``, measured side by side; the
  two runs are checked to agree to 1e-9 first.

Writes JSON to ``--out``: for each, the wall and the thread CPU time (s;
median, min and max over the repetitions). On the shared development
machine the CPU time is the code's cost; the wall time adds whatever else
runs.
"""

from __future__ import annotations

import argparse
import gc
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import twmr

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from reference.sim import simulate as reference_simulate  # noqa: E402


def summary(times: list[float]) -> dict[str, float]:
    return {
        "median": statistics.median(times),
        "min": min(times),
        "max": max(times),
        "repeat": len(times),
    }


def timed(f: Callable[[], object], repeat: int, per: int = 1) -> dict[str, dict[str, float]]:
    """Wall and thread CPU time of ``repeat`` runs of ``f``, divided by
    ``per``: median, min and max of each. The simulation runs on the calling
    thread (the GIL released), so its CPU time is the thread's."""
    f()  # warm up
    wall, cpu = [], []
    gc.disable()
    try:
        for _ in range(repeat):
            w0, c0 = time.perf_counter(), time.thread_time()
            f()
            cpu.append((time.thread_time() - c0) / per)
            wall.append((time.perf_counter() - w0) / per)
    finally:
        gc.enable()
    return {"wall": summary(wall), "cpu": summary(cpu)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "target" / "bench" / "python.json")
    args = ap.parse_args()

    out: dict[str, object] = {}
    paper = twmr.presets.paper()
    pfc = twmr.PfcController()
    out["simulate_21s"] = timed(lambda: twmr.simulate(paper, pfc), repeat=15)
    sim = out["simulate_21s"]
    print(
        f"simulate 21 s: {sim['wall']['median'] * 1e3:.1f} ms wall, "
        f"{sim['cpu']['median'] * 1e3:.1f} ms CPU",
        flush=True,
    )

    ctrl = twmr.PfcController()
    x = np.asarray(paper.resolved_initial_state(), dtype=np.float64)
    ctrl.reset(paper.command, x)
    n = 20_000

    def ticks() -> None:
        for k in range(n):
            ctrl.tick(k * 1e-3, x)

    out["tick"] = timed(ticks, repeat=7, per=n)
    print(f"tick from Python: {out['tick']['cpu']['median'] * 1e6:.2f} us CPU", flush=True)

    short = twmr.presets.paper(hold=0.5).replace(duration=1.0)
    prior = twmr.RobotParams(load_mass=0.0)
    ref = reference_simulate(short, prior)
    got = twmr.simulate(short, twmr.PfcController(prior))
    diff = float(np.abs(ref["state"] - got.state).max())
    assert diff <= 1e-9, f"reference and twmr disagree by {diff}"
    out["agreement_1s"] = diff
    # Interleaved, so that both see the same machine load.
    runs: dict[str, dict[str, list[float]]] = {
        k: {"wall": [], "cpu": []} for k in ("reference_1s", "twmr_1s")
    }
    for _ in range(5):
        for key, f, rep in (
            ("reference_1s", lambda: reference_simulate(short, prior), 1),
            ("twmr_1s", lambda: twmr.simulate(short, twmr.PfcController(prior)), 20),
        ):
            m = timed(f, repeat=rep)
            for clock in ("wall", "cpu"):
                runs[key][clock].append(m[clock]["median"])
    for key, by_clock in runs.items():
        out[key] = {clock: summary(ts) for clock, ts in by_clock.items()}
    out["speedup"] = {
        clock: out["reference_1s"][clock]["median"] / out["twmr_1s"][clock]["median"]
        for clock in ("wall", "cpu")
    }
    print(
        f"1 s of the paper scenario (CPU): reference "
        f"{out['reference_1s']['cpu']['median']:.3f} s, "
        f"twmr {out['twmr_1s']['cpu']['median'] * 1e3:.2f} ms, "
        f"{out['speedup']['cpu']:.0f}x (agree to {diff:.1e})",
        flush=True,
    )
    out["versions"] = {
        "python": sys.version.split()[0],
        "numpy": np.__version__,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
