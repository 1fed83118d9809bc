"""The measured comparison behind docs/comparison.md: PFC, cascade PI/PD, LQR and
MPC on the same scenarios, compute time per tick side by side, and the
robustness map over load mass and model error.

Run: python -m studies --write comparison --figures
Seeded, so the tables are reproducible (the compute times vary with the
machine: ``--check`` does not compare them). About six minutes, most of it
the MPC's QPs in the robustness map and the map of the PFC variants; not run
in CI (tests/test_baselines.py checks the controllers).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import twmr  # noqa: E402
from studies import Part  # noqa: E402

# The offset-free PFC: ways of adding integral action to the PFC,
# each on the same robustness grid as the controllers. Options of
# twmr.PfcController; preset="offset_free" is the design of twmr's default
# (offset_free="disturbance", tau 2 s, T_CLRT 0.6 s) with the sensing
# options for exact measurements, preset="ideal" the former default (no
# integral action, T_CLRT 0.4 s), so that only the integral action differs.
OF = {"preset": "offset_free"}
IDEAL = {"preset": "ideal"}
PFC_VARIANTS: dict[str, dict[str, object]] = {
    'preset="ideal" (former default): no integral action, T_CLRT 0.4 s': IDEAL,
    "no integral action, T_CLRT 0.6 s": {**IDEAL, "t_clrt": 0.6},
    "disturbance, tau 1 s, T_CLRT 0.4 s": {**OF, "t_clrt": 0.4, "offset_time_constant": 1.0},
    "disturbance, tau 3 s, T_CLRT 0.4 s": {**OF, "t_clrt": 0.4, "offset_time_constant": 3.0},
    "disturbance at rest, tau 3 s, T_CLRT 0.4 s": {
        **OF,
        "t_clrt": 0.4,
        "offset_free": "disturbance_at_rest",
        "offset_time_constant": 3.0,
    },
    "position integral, tau 3 s, T_CLRT 0.4 s": {
        **OF,
        "t_clrt": 0.4,
        "offset_free": "position_integral",
        "offset_time_constant": 3.0,
    },
    "disturbance, tau 1 s": {**OF, "offset_time_constant": 1.0},
    "disturbance, tau 2 s (preset offset_free)": OF,
    "disturbance, tau 3 s": {**OF, "offset_time_constant": 3.0},
    "disturbance, tau 5 s": {**OF, "offset_time_constant": 5.0},
    "disturbance, tau 2 s, weights (1, 0.1)": {**OF, "output_weights": (1.0, 0.1)},
    "disturbance at rest, tau 2 s": {**OF, "offset_free": "disturbance_at_rest"},
    "position integral, tau 2 s": {**OF, "offset_free": "position_integral"},
    "disturbance, tau 2 s, B3 margin 1.3": {**OF, "b3_scale": 1.3},
}
# Each kind's default (robot-ready, docs/defaults.md) beside its former
# default (preset="ideal", for exact measurements), the offset-free PFC with
# exact sensing (the default's design), and the cascade as printed and tuned.
CONTROLLERS: dict[str, Callable[[twmr.RobotParams], Any]] = {
    "PFC (default)": twmr.PfcController,
    "PFC ideal (former default)": lambda model: twmr.PfcController(model, preset="ideal"),
    "PFC offset-free": lambda model: twmr.PfcController(model, preset="offset_free"),
    "cascade": twmr.CascadeController,
    "cascade tuned": lambda model: twmr.CascadeController(model, preset="tuned"),
    "LQR (default)": twmr.LqrController,
    "LQR ideal (former default)": lambda model: twmr.LqrController(model, preset="ideal"),
    "MPC (default)": twmr.MpcController,
    "MPC ideal (former default)": lambda model: twmr.MpcController(model, preset="ideal"),
}
LOADS = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
ERRORS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5)
SEEDS = 4


def scenarios() -> dict[str, twmr.Scenario]:
    base = twmr.presets.paper()
    return {
        "paper (3 kg unknown, 1 s hold)": base,
        "load grabbed at t = 0": twmr.presets.paper_grab(),
        "sensor noise (1024-count encoders, gyro 0.01 rad/s)": base.replace(
            encoder_counts=1024, gyro_noise=0.01, pitch_noise=0.002
        ),
        "push 15 N s at 8 s": base.replace(
            events=(twmr.Push(time=8.0, force=150.0, duration=0.1),)
        ),
        "torque limit 0.1 N m": base.replace(params=base.params.replace(wheel_torque_limit=0.1)),
    }


def model_for(sc: twmr.Scenario) -> twmr.RobotParams:
    # The controller's a priori model: the robot without its load.
    return sc.params.replace(load_mass=0.0)


def table() -> tuple[str, dict[str, twmr.SimResult]]:
    rows = [
        "| scenario | controller | RMS error (m) | max error (m) | final error (m) "
        "| pitch (deg) | max wheel torque (N m) | saturated | fell at (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    paper_runs: dict[str, twmr.SimResult] = {}
    for i, (sname, sc) in enumerate(scenarios().items()):
        for cname, ctor in CONTROLLERS.items():
            r = twmr.simulate(sc, ctor(model_for(sc)))
            if i == 0:
                paper_runs[cname] = r
            m = r.metrics()
            fell = f"{r.fall_time:.2f}" if r.fallen else "-"
            rows.append(
                f"| {sname} | {cname} | {m['rms_position_error']:.4f} "
                f"| {m['max_position_error']:.3f} | {m['final_position_error']:.4f} "
                f"| {m['pitch_min_deg']:.1f} to {m['pitch_max_deg']:.1f} "
                f"| {m['max_abs_wheel_torque']:.3f} | {100 * m['saturation_fraction']:.1f} % "
                f"| {fell} |"
            )
    return "\n".join(rows) + "\n", paper_runs


def compute_times(runs: dict[str, twmr.SimResult], rounds: int = 5) -> str:
    # Side by side: each round replays every controller's own paper run once,
    # in turn, so machine load affects all alike; median and 99th percentile
    # over all ticks of all rounds.
    samples: dict[str, list[np.ndarray]] = {k: [] for k in runs}
    for _ in range(rounds):
        for name, r in runs.items():
            c = CONTROLLERS[name](model_for(r.scenario))
            samples[name].append(twmr.baselines.tick_times(c, r))
    rows = [
        "| controller | median (us) | 99th percentile (us) | max (us) | ticks timed |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, s in samples.items():
        ns = np.concatenate(s) / 1e3
        rows.append(
            f"| {name} | {np.median(ns):.2f} | {np.percentile(ns, 99):.2f} "
            f"| {ns.max():.0f} | {len(ns)} |"
        )
    return "\n".join(rows) + "\n"


def figure(runs: dict[str, twmr.SimResult], path: str) -> None:
    fig, axes = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    for name, r in runs.items():
        err = r.state[:, 0] - r.command[:, 0]
        axes[0].plot(r.t, err, label=name, lw=1)
        axes[1].plot(r.t, np.degrees(r.state[:, 2]), label=name, lw=1)
        axes[2].plot(r.t, r.f_d, label=name, lw=0.8)
    lim = next(iter(runs.values())).f_limit
    axes[2].axhline(lim, color="k", ls=":", lw=0.8)
    axes[2].axhline(-lim, color="k", ls=":", lw=0.8)
    axes[0].set_ylabel("d - d^cmd (m)")
    axes[0].set_ylim(-0.3, 0.3)
    axes[1].set_ylabel("theta_p (deg)")
    axes[2].set_ylabel("f_d (N)")
    axes[2].set_xlabel("t (s)")
    axes[0].set_title(
        "Paper scenario (3 kg load unknown to every model): cascade error off scale (metres)"
    )
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def robustness_cases() -> Iterator[tuple[int, int, int, twmr.Scenario, twmr.RobotParams]]:
    """The cases of the robustness map: ``(i, j, seed, scenario, model)`` for
    the model error ``ERRORS[i]`` and the load ``LOADS[j]``, SEEDS seeded
    random models per cell (every field of the model off by up to the error)
    on the paper scenario with that load."""
    for i, err in enumerate(ERRORS):
        for j, load in enumerate(LOADS):
            rng = np.random.default_rng(1000 * i + j)
            for seed in range(SEEDS):
                truth = twmr.RobotParams(load_mass=load)
                errors = rng.uniform(-err, err, twmr.analysis.N_MODEL_ERRORS)
                model = twmr.analysis.perturbed_model(truth, errors)
                yield i, j, seed, twmr.presets.paper(load_mass=load), model


def robustness_grid(
    controllers: dict[str, Callable[[twmr.RobotParams], Any]],
) -> dict[str, np.ndarray]:
    """Success (no fall, final error <= 0.05 m) over model error (rows) and
    load mass (columns), SEEDS random models per cell, the same models for
    every controller."""
    grid = {name: np.zeros((len(ERRORS), len(LOADS))) for name in controllers}
    for i, j, _, sc, model in robustness_cases():
        for name, ctor in controllers.items():
            r = twmr.simulate(sc, ctor(model))
            ok = (not r.fallen) and r.metrics()["final_position_error"] <= 0.05
            grid[name][i, j] += ok / SEEDS
    return grid


def variant_map() -> str:
    """The PFC variants of PFC_VARIANTS on the robustness grid, with the paper
    scenario's RMS and final errors and the cases that failed."""
    ctors = {
        name: (lambda model, o=o: twmr.PfcController(model, **o))
        for name, o in PFC_VARIANTS.items()
    }
    grid = robustness_grid(ctors)
    paper = twmr.scenarios.paper()
    rows = [
        "| PFC variant | paper: RMS / final error (m) | "
        + " | ".join(f"+-{100 * e:.0f} %" for e in ERRORS)
        + " | all cases | failed |",
        "| --- | --- | " + " | ".join("---" for _ in ERRORS) + " | --- | --- |",
    ]
    for name, g in grid.items():
        m = twmr.simulate(paper, ctors[name](model_for(paper))).metrics()
        cells = " | ".join(f"{100 * g[i].mean():.0f} %" for i in range(len(ERRORS)))
        failed = int(round((1 - g).sum() * SEEDS))
        rows.append(
            f"| {name} | {m['rms_position_error']:.4f} / {m['final_position_error']:.4f} "
            f"| {cells} | {100 * g.mean():.1f} % | {failed} of {g.size * SEEDS} |"
        )
    return "\n".join(rows) + "\n"


def robustness_map(path: str | None) -> str:
    """The robustness grid of the controllers, as a table (and a figure at
    ``path``)."""
    grid = robustness_grid(CONTROLLERS)
    if path is not None:
        _map_figure(grid, path)
    return _map_table(grid)


def _map_figure(grid: dict[str, np.ndarray], path: str) -> None:
    cols = 3
    rows = -(-len(grid) // cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(4 * cols, 3.2 * rows), sharex=True, sharey=True, squeeze=False
    )
    for ax, (name, g) in zip(axes.flat, grid.items(), strict=False):
        im = ax.imshow(g, origin="lower", vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
        ax.set_xticks(range(len(LOADS)), [f"{v:g}" for v in LOADS])
        ax.set_yticks(range(len(ERRORS)), [f"{100 * v:.0f}" for v in ERRORS])
        ax.set_title(f"{name}: {100 * g.mean():.0f} % of cases", fontsize=10)
        for (a, b), v in np.ndenumerate(g):
            ax.text(b, a, f"{v:.2f}", ha="center", va="center", fontsize=7)
    for ax in axes.flat[len(grid) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("load mass (kg)")
    for ax in axes[:, 0]:
        ax.set_ylabel("model error bound (%)")
    fig.suptitle(
        f"Paper scenario, load unknown to the model, every model field off by up to the bound; "
        f"{SEEDS} seeded models per cell"
    )
    fig.colorbar(im, ax=axes, shrink=0.6, label="success (no fall, final error <= 0.05 m)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def _map_table(grid: dict[str, np.ndarray]) -> str:
    rows = [
        "| controller | " + " | ".join(f"+-{100 * e:.0f} %" for e in ERRORS) + " | all cases |",
        "| --- | " + " | ".join("---" for _ in ERRORS) + " | --- |",
    ]
    for name, g in grid.items():
        cells = " | ".join(f"{100 * g[i].mean():.0f} %" for i in range(len(ERRORS)))
        failed = int(round((1 - g).sum() * SEEDS))
        rows.append(
            f"| {name} | {cells} | {100 * g.mean():.0f} % ({failed} of {g.size * SEEDS} failed) |"
        )
    return "\n".join(rows) + "\n"


def _scenarios(figures: Path | None) -> dict[str, str]:
    rows, runs = table()
    if figures is not None:
        figure(runs, str(figures / "comparison.png"))
    return {"scenarios": rows, "compute-times": compute_times(runs)}


def _robustness(figures: Path | None) -> dict[str, str]:
    path = figures / "robustness_map.png" if figures is not None else None
    return {"robustness": robustness_map(None if path is None else str(path))}


# The compute time table's median, 99th percentile and maximum: the machine's.
TIMES = r"(?m)\| [0-9.]+ \| [0-9.]+ \| [0-9]+ \| (?=[0-9]+ \|$)"
PARTS = (
    Part("scenarios", _scenarios, ("scenarios", "compute-times"), seconds=3, volatile=TIMES),
    Part("robustness", _robustness, ("robustness",), seconds=25),
    Part("variants", lambda _f: {"variants": variant_map()}, ("variants",), seconds=60),
)
