"""The design analysis behind docs/design.md: the design map figure, the linear
figures of named designs, the recommendation per load, and (``--validate``)
the closed-loop check of the candidates on the robustness cases of
docs/reliability.md.

Run: python scripts/design_study.py --out docs/figures --validate > /tmp/design.md
Seeded; about two minutes with ``--validate``, a few seconds without.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

import twmr
from twmr import analysis

sys.path.insert(0, os.path.dirname(__file__))
from reliability_study import case  # noqa: E402

DESIGNS: dict[str, dict[str, object]] = {
    "printed (n_h 3, T_CLRT 0.2 s), B3 margin": {"n_h": 3, "t_clrt": 0.2},
    "n_h 3, T_CLRT 0.4 s": {"n_h": 3, "t_clrt": 0.4},
    "n_h 2, n_B 2, T_CLRT 0.4 s": {"n_b": 2, "t_clrt": 0.4},
    "n_h 1, n_B 2, T_CLRT 0.4 s": {"n_h": 1, "n_b": 2, "t_clrt": 0.4},
    "n_h 2, T_CLRT 0.2 s": {"t_clrt": 0.2},
    "n_h 2, T_CLRT 0.3 s": {"t_clrt": 0.3},
    "default (n_h 2, n_B 3, T_CLRT 0.4 s, margin 1.15)": {},
    "default without the B3 margin": {"b3_scale": 1.0},
    "n_h 2, T_CLRT 0.6 s": {"t_clrt": 0.6},
    "n_h 2, T_CLRT 0.6 s, weights (1, 0.1)": {"t_clrt": 0.6, "output_weights": (1.0, 0.1)},
    "n_h 2, T_CLRT 0.8 s": {"t_clrt": 0.8},
}


def linear_table(params: twmr.RobotParams) -> str:
    rows = [
        "| design | decay on its model (1/s) | on the robot (1/s) "
        "| worst, B3 +-10 % (1/s) | worst, B3 +-20 % (1/s) | offset (m per m/s^2) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, o in DESIGNS.items():
        o = {"n_h": 2, "n_b": 3, "t_clrt": 0.4, "output_weights": (1.0, 1.0), "b3_scale": 1.15, **o}
        dm = {
            e: analysis.design_map(
                params,
                n_h=(o["n_h"],),
                n_b=(o["n_b"],),
                t_clrt=[o["t_clrt"]],
                output_weights=[o["output_weights"]],
                b3_scale=o["b3_scale"],
                b3_errors=np.linspace(-e, e, int(round(e / 0.025)) * 2 + 1),
            )
            for e in (0.1, 0.2)
        }
        d10, d20 = dm[0.1], dm[0.2]

        def f(v: float) -> str:
            return "no gains" if math.isnan(v) else ("> +10" if v > 10 else f"{v:+.2f}")

        rows.append(
            f"| {name} | {f(d10.decay_rate('model').item())} | {f(d10.decay_rate('plant').item())} "
            f"| {f(d10.decay_rate('worst').item())} | {f(d20.decay_rate('worst').item())} "
            f"| {d10.offset.item():.3f} |"
        )
    return "\n".join(rows) + "\n"


def recommendations() -> str:
    rows = [
        "| load (kg) | rule | n_h | n_B | T_CLRT (s) | weights | B3 margin "
        "| decay (1/s) | worst (1/s) | offset (m per m/s^2) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for load in (0.0, 1.0, 3.0, 5.0):
        for objective, err in (("offset", 0.1), ("speed", 0.2)):
            r = analysis.recommend_design(load_mass=load, objective=objective, b3_error=err)
            o = r["options"]
            rows.append(
                f"| {load:g} | {objective}, B3 +-{100 * err:.0f} % | {o['n_h']} | {o['n_b']} "
                f"| {o['t_clrt']:.1f} | {o['output_weights']} | {o['b3_scale']} "
                f"| {r['decay_rate']:+.2f} | {r['worst_decay_rate']:+.2f} | {r['offset']:.3f} |"
            )
    return "\n".join(rows) + "\n"


def validation(n: int = 40) -> str:
    cands = {
        "default (T_CLRT 0.4 s)": {},
        "T_CLRT 0.6 s": {"t_clrt": 0.6},
        "T_CLRT 0.6 s, weights (1, 0.1)": {"t_clrt": 0.6, "output_weights": (1.0, 0.1)},
    }
    rows = [
        "| design | paper: RMS / final error (m) | noisy sensors: final error (m) "
        "| tracked, model error 10 % | 20 % | 20 %, pitch offset +-10 deg | stayed up, all cases "
        "| largest load (kg, of 0-12) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    noisy = twmr.scenarios.paper().replace(encoder_counts=1024, gyro_noise=0.01, pitch_noise=0.002)
    for name, o in cands.items():
        m = twmr.simulate(twmr.scenarios.paper(), twmr.PfcController(**o)).metrics()
        mn = twmr.simulate(noisy, twmr.PfcController(**o)).metrics()
        cells, up_all, total = [], 0, 0
        for err, pitch in ((0.1, 0.0), (0.2, 0.0), (0.2, 10.0)):
            rng = np.random.default_rng(1)
            ok = 0
            for _ in range(n):
                sc, model = case(rng, err, pitch)
                r = twmr.simulate(sc, twmr.PfcController(model, **o))
                up_all += not r.fallen
                total += 1
                ok += (not r.fallen) and r.metrics()["final_position_error"] <= 0.05
            cells.append(f"{ok}/{n}")
        best = 0.0
        for load in np.arange(0.0, 12.01, 0.5):
            if twmr.simulate(
                twmr.scenarios.paper(load_mass=float(load)), twmr.PfcController(**o)
            ).fallen:
                break
            best = float(load)
        rows.append(
            f"| {name} | {m['rms_position_error']:.4f} / {m['final_position_error']:.4f} "
            f"| {mn['final_position_error']:.3f} | {' | '.join(cells)} | {up_all}/{total} "
            f"| {best:g} |"
        )
    return "\n".join(rows) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="docs/figures")
    ap.add_argument("--validate", action="store_true", help="closed-loop check (minutes)")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    params = twmr.RobotParams()
    dm = analysis.design_map(params)
    rec = analysis.recommend_design(params)
    analysis.plot_design_map(
        dm,
        os.path.join(args.out, "design_map.png"),
        marks={
            "printed": {"n_h": 3, "n_b": 3, "t_clrt": 0.2},
            "default": {"n_h": 2, "n_b": 3, "t_clrt": 0.4},
            "0.6 s": {"n_h": 2, "n_b": 3, "t_clrt": 0.6, "output_weights": (1.0, 0.1)},
        },
    )
    print("## Named designs (3 kg load known to the model)\n")
    print(linear_table(params))
    print("## Recommendations\n")
    print(recommendations())
    print(f"recommended for 3 kg: {rec}\n")
    if args.validate:
        print("## Closed-loop check\n")
        print(validation())


if __name__ == "__main__":
    main()
