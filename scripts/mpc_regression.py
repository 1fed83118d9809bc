"""The MPC's closed-loop results, case by case, to check that a change of its
solver leaves them unchanged.

Runs the default MPC on the scenarios of ``studies/comparison.py`` and on
every case of its robustness map (the same seeded models), and writes, per
case, the RMS, maximum and final position errors and whether it fell, as JSON.
With ``--compare OLD.json`` it prints the largest change of each figure and
every case whose success (no fall, final error <= 0.05 m) differs.

Run: python scripts/mpc_regression.py --out /tmp/mpc_after.json --compare /tmp/mpc_before.json
About as long as the MPC's part of the comparison study (a few minutes).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import twmr

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from studies.comparison import ERRORS, LOADS, model_for, robustness_cases, scenarios  # noqa: E402


def case(sc: twmr.Scenario, model: twmr.RobotParams, **options: object) -> dict[str, object]:
    r = twmr.simulate(sc, twmr.MpcController(model, **options))
    m = r.metrics()
    return {
        "rms": m["rms_position_error"],
        "max": m["max_position_error"],
        "final": m["final_position_error"],
        "fallen": bool(r.fallen),
        "success": (not r.fallen) and m["final_position_error"] <= 0.05,
    }


def run(skip_map: bool, options: dict[str, object]) -> dict[str, dict[str, object]]:
    out: dict[str, dict[str, object]] = {}
    for name, sc in scenarios().items():
        out[name] = case(sc, model_for(sc), **options)
        print(f"{name}: RMS {out[name]['rms']:.6f} m", file=sys.stderr)
    if skip_map:
        return out
    # The robustness map of studies/comparison.py, MPC only.
    for i, j, s, sc, model in robustness_cases():
        out[f"map error {ERRORS[i]:g} load {LOADS[j]:g} seed {s}"] = case(sc, model, **options)
    return out


def compare(new: dict[str, dict[str, object]], old: dict[str, dict[str, object]]) -> None:
    for key in ("rms", "max", "final"):
        diffs = [abs(float(new[k][key]) - float(old[k][key])) for k in new if k in old]  # type: ignore[arg-type]
        print(f"largest change of {key}: {max(diffs):.3e} m over {len(diffs)} cases")
    changed = [k for k in new if k in old and new[k]["success"] != old[k]["success"]]
    print(f"cases whose success changed: {len(changed)}")
    for k in changed:
        print(f"  {k}: {old[k]} -> {new[k]}")
    for name in ("paper (3 kg unknown, 1 s hold)",):
        print(f"{name}: RMS {old[name]['rms']:.10f} -> {new[name]['rms']:.10f} m")
    ok_old = sum(bool(v["success"]) for k, v in old.items() if k.startswith("map"))
    ok_new = sum(bool(v["success"]) for k, v in new.items() if k.startswith("map"))
    n = sum(k.startswith("map") for k in new)
    print(f"robustness map successes: {ok_old} -> {ok_new} of {n}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", required=True, help="JSON file to write")
    ap.add_argument("--compare", help="an earlier JSON file to compare with")
    ap.add_argument("--no-map", action="store_true", help="skip the robustness map")
    ap.add_argument("--solver", help="the MPC's solver option, if it has one")
    args = ap.parse_args()
    options: dict[str, object] = {} if args.solver is None else {"solver": args.solver}
    t0 = time.time()
    res = run(args.no_map, options)
    with open(args.out, "w") as f:
        json.dump(res, f, indent=1)
    print(f"{len(res)} cases in {time.time() - t0:.0f} s", file=sys.stderr)
    if args.compare:
        with open(args.compare) as f:
            compare(res, json.load(f))


if __name__ == "__main__":
    main()
