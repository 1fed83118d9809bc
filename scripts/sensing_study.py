"""Why the PFC chatters on encoder rates: the table of docs/sensing.md.

The paper scenario (3 kg load unknown to the model) with the sensing made
worse one step at a time, for the default PFC, two slower PFC designs, the
offset-free PFC with and without the fused speed (``speed_estimate="fused"``)
and the LQR and MPC baselines: RMS position error, the share of ticks with f_d at its
limit and the wheel torque's sign changes per second.

    python scripts/sensing_study.py            # print the table
    python scripts/sensing_study.py --doc F    # rewrite the table in F (docs/sensing.md)

``tests/test_sensing_doc.py`` checks the table in docs/sensing.md against a
fresh run.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

import twmr

SENSING: dict[str, dict[str, object]] = {
    "ideal (exact state)": {},
    "one-tick delay, exact state": {"one_tick_delay": True},
    "rates differenced over a tick, 2^31-count encoders": {"encoder_counts": 2**31 - 1},
    "65536-count encoders": {"encoder_counts": 65536},
    "1024-count encoders": {"encoder_counts": 1024},
    "1024-count encoders, gyro 0.01 rad/s": {"encoder_counts": 1024, "gyro_noise": 0.01},
}
CONTROLLERS = {
    "PFC (default)": lambda: twmr.PfcController(),
    "PFC t_clrt=0.6": lambda: twmr.PfcController(t_clrt=0.6),
    "PFC n_h=1, n_b=2": lambda: twmr.PfcController(n_h=1, n_b=2),
    "PFC offset_free": lambda: twmr.PfcController(preset="offset_free"),
    "PFC offset_free, fused speed": lambda: twmr.PfcController(
        preset="offset_free", speed_estimate="fused"
    ),
    "LQR": lambda: twmr.LqrController(),
    "MPC": lambda: twmr.MpcController(),
}
BEGIN, END = "<!-- sensing table: begin -->", "<!-- sensing table: end -->"


def row(sensing: str, controller: str) -> str:
    sc = twmr.presets.paper().replace(**SENSING[sensing])  # type: ignore[arg-type]
    r = twmr.simulate(sc, CONTROLLERS[controller]())
    m = r.metrics()
    sign = np.sign(r.tau[:, 0])
    flips = float(np.sum(sign[1:] != sign[:-1]) / r.t[-1])
    fell = f"{r.fall_time:.2f} s" if r.fallen else "-"
    return (
        f"| {sensing} | {controller} | {m['rms_position_error']:.4f} "
        f"| {100 * m['saturation_fraction']:.1f} % | {flips:.0f} | {fell} |"
    )


def table() -> str:
    lines = [
        "| sensing | controller | RMS error (m) | f_d at its limit | wheel torque sign "
        "changes per s | fell |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    lines += [row(s, c) for s in SENSING for c in CONTROLLERS]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--doc", metavar="FILE", help="rewrite the table between the markers")
    args = ap.parse_args(argv)
    text = table()
    if args.doc:
        p = Path(args.doc)
        doc = p.read_text(encoding="utf-8")
        new = re.sub(
            re.escape(BEGIN) + ".*?" + re.escape(END),
            f"{BEGIN}\n{text}\n{END}",
            doc,
            flags=re.S,
        )
        p.write_text(new, encoding="utf-8")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
