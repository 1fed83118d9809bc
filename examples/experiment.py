"""A scripted experiment: how much unknown load can each controller carry?

Sweeps the load mass on the paper scenario for the PFC and the cascade PI/PD,
prints a metrics table, plots the heaviest run that both survive, and saves the
results. Run it from anywhere:

    python examples/experiment.py [OUT_DIR]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no window; remove to show figures interactively

import twmr  # noqa: E402

out = Path(sys.argv[1] if len(sys.argv) > 1 else "experiment")
out.mkdir(parents=True, exist_ok=True)

controllers = {"pfc": twmr.PfcController(), "cascade": twmr.CascadeController()}
head = ("load (kg)", "controller", "RMS error (m)", "pitch (deg)", "fell at (s)")
print(" ".join(f"{h:>{w}}" for h, w in zip(head, (9, 10, 14, 16, 11), strict=True)))
survived = {}
for load in (0.0, 1.0, 2.0, 3.0, 4.0, 5.0):
    scenario = twmr.presets.paper(load_mass=load)  # the controllers' model has no load
    for name, controller in controllers.items():
        r = twmr.simulate(scenario, controller)
        m = r.metrics()
        fell = f"{r.fall_time:.2f}" if r.fallen else "-"
        pitch = f"{m['pitch_min_deg']:.1f} to {m['pitch_max_deg']:.1f}"
        print(f"{load:9.1f} {name:>10} {m['rms_position_error']:14.4f} {pitch:>16} {fell:>11}")
        if not r.fallen:
            survived.setdefault(load, {})[name] = r

# The heaviest load both controllers carried, side by side.
load = max(k for k, v in survived.items() if len(v) == 2)
runs = survived[load]
fig = twmr.plotting.plot(
    list(runs.values()),
    ["position", "error", "pitch", "force"],
    labels=["PFC", "cascade PI/PD"],
    title=f"paper scenario, {load:g} kg unknown load",
)
print(twmr.plotting.save(fig, out / "comparison.png"))

# Keep the PFC run: the npz has every signal, the scenario and the version.
path = runs["pfc"].save(out / f"pfc_{load:g}kg.npz")
again = twmr.SimResult.load(path)
assert again == runs["pfc"]
print(path, again)
