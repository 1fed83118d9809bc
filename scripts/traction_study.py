"""The traction bound on encoder odometry: the paragraph of docs/shaping.md.

The paper scenario on twmr's slip model (scripts/slip_study.py's setup), the
position from encoder odometry, for the PFC and the LQR with and without
`traction_limit=1.0`, at friction 2.0, 1.0 and 0.6: fall time, true-position
RMS against the command as given, final error.

    python scripts/traction_study.py
"""

import sys

import numpy as np

import twmr

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
import slip_study as ss  # noqa: E402

variants = {
    "PFC": lambda: twmr.PfcController(),
    "PFC traction 1.0": lambda: twmr.PfcController(traction_limit=1.0),
    "PFC offset_free": lambda: twmr.PfcController(preset="offset_free"),
    "PFC t_clrt 0.6": lambda: twmr.PfcController(t_clrt=0.6),
    "PFC offset_free traction": lambda: twmr.PfcController(
        preset="offset_free", traction_limit=1.0
    ),
    "LQR": lambda: twmr.LqrController(),
    "LQR traction": lambda: twmr.LqrController(traction_limit=1.0),
}
for mu in (2.0, 1.0, 0.6):
    for name, make in variants.items():
        sc = ss.slip_scenario(mu)
        r = twmr.simulate(sc, make())
        m = ss._summary(np.asarray(r.t), np.asarray(r.state), sc)
        print(
            mu,
            name,
            f"fell {r.fall_time:.3f}" if r.fallen else "ok",
            f"rms {m['rms']:.4f} final {m['final']:.4f}",
            flush=True,
        )
