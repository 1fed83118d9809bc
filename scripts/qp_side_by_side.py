"""The MPC's QP solved side by side by twmr's active set, Clarabel and OSQP, on
the same QPs, in one run (the table of BENCHMARKS.md, "MPC QP solvers").

1. Builds and runs ``benches/src/bin/mpc_qps.rs`` (release): it replays the
   MPC's paper run, and the same with a 0.1 N m wheel torque limit, collects
   the QPs of the motion (every 10th tick and every tick with a bound active)
   and times in Rust, per QP, the unconstrained step, the active set (warm
   start along the sequence, and cold) and Clarabel (as the controller's
   ``solver="clarabel"`` runs it). Thread CPU time.
2. Solves the same QPs with OSQP (PyPI ``osqp``), set up once per run and
   warm-started along the sequence (only ``q`` and the bounds updated), at
   its default tolerances and at 1e-9 with polishing; times the Python call
   (thread CPU time) and reads OSQP's own solve time.
3. Prints a markdown table: median and 99th percentile per solver, over all
   QPs and over those with a bound active, and each solver's largest
   difference from the active set's solution.

Run: CARGO_TARGET_DIR=... python scripts/qp_side_by_side.py (about a minute;
needs ``pip install osqp``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import osqp
import scipy.sparse as sp

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def rust_qps(path: str) -> dict:  # type: ignore[type-arg]
    subprocess.run(
        ["cargo", "run", "--release", "-q", "-p", "twmr-benches", "--bin", "mpc_qps", "--", path],
        cwd=ROOT,
        check=True,
    )
    with open(path) as f:
        return json.load(f)  # type: ignore[no-any-return]


def run_osqp(h: np.ndarray, qps: list[dict], tight: bool) -> tuple[np.ndarray, np.ndarray, float]:  # type: ignore[type-arg]
    """Per-QP thread CPU time of ``solve()`` (ns), OSQP's own solve time (ns)
    and the largest difference from the active set's solution."""
    n = h.shape[0]
    first = qps[0]
    m = osqp.OSQP()
    settings = {"verbose": False, "warm_starting": True}
    if tight:
        settings.update(eps_abs=1e-9, eps_rel=1e-9, polishing=True, max_iter=100000)
    m.setup(
        sp.csc_matrix(np.triu(h)),
        np.array(first["q"]),
        sp.identity(n, format="csc"),
        np.full(n, first["lo"]),
        np.full(n, first["hi"]),
        **settings,
    )
    call, inner, err = [], [], 0.0
    # OSQP's C code prints "Polishing not needed" on stdout even when not
    # verbose: silence file descriptor 1 while it runs.
    sys.stdout.flush()
    saved, null = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    try:
        for p in qps:
            m.update(q=np.array(p["q"]), l=np.full(n, p["lo"]), u=np.full(n, p["hi"]))
            t0 = time.thread_time_ns()
            r = m.solve()
            call.append(time.thread_time_ns() - t0)
            inner.append(r.info.solve_time * 1e9)
            err = max(err, float(np.max(np.abs(np.asarray(r.x) - np.array(p["x"])))))
    finally:
        os.dup2(saved, 1)
        os.close(null)
        os.close(saved)
    return np.array(call, float), np.array(inner, float), err


def fmt(ns: np.ndarray) -> str:
    if len(ns) == 0:
        return "-"
    med, p99 = np.median(ns), np.percentile(ns, 99)
    unit, f = ("us", 1e-3) if med >= 1e3 else ("ns", 1.0)
    return f"{med * f:.3g} / {p99 * f:.3g} {unit}"


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        data = rust_qps(os.path.join(d, "qps.json"))
    print(
        "| run | solver | all QPs: median / p99 | QPs with a bound active: median / p99 "
        "| largest difference from the active set |"
    )
    print("| --- | --- | --- | --- | --- |")
    for run in data["runs"]:
        qps = run["qps"]
        h = np.array(run["H"])
        active = np.array([p["active"] for p in qps])
        name = f"{run['name']} ({len(qps)} QPs, {int(active.sum())} with a bound active)"

        def row(
            solver: str, ns: np.ndarray, err: str, name: str = name, active: np.ndarray = active
        ) -> None:
            print(f"| {name} | {solver} | {fmt(ns)} | {fmt(ns[active])} | {err} |")

        col = {k: np.array([p[k] for p in qps]) for k in qps[0] if k.startswith("ns_")}
        row(
            "unconstrained step only (Rust)",
            col["ns_unconstrained"],
            "(not the solution when a bound is active)",
        )
        row("twmr active set, warm (Rust)", col["ns_active_set_warm"], "0 (reference)")
        row("twmr active set, cold (Rust)", col["ns_active_set_cold"], "0")
        row(
            "Clarabel 0.11, default settings (Rust)",
            col["ns_clarabel"],
            "see `tests/mpc.rs`: <= 1e-9 at tight tolerances",
        )
        for tight, label in ((False, "default tolerances (1e-3)"), (True, "eps 1e-9, polished")):
            call, inner, err = run_osqp(h, qps, tight)
            row(f"OSQP {osqp.__version__}, warm, {label}: call from Python", call, f"{err:.1e}")
            row(
                f"OSQP {osqp.__version__}, warm, {label}: its own solve time (wall)",
                inner,
                f"{err:.1e}",
            )
    print(
        f"\nClock: {data['runs'][0]['clock']} (Rust), thread CPU time (the OSQP call), "
        "wall time (OSQP's own solve time)."
    )


if __name__ == "__main__":
    main()
