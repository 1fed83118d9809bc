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
CONTROLLERS: dict[str, Callable[..., Any]] = {
    "PFC (default)": twmr.PfcController,
    "PFC ideal (former default)": lambda model, **o: twmr.PfcController(model, preset="ideal", **o),
    "PFC offset-free": lambda model, **o: twmr.PfcController(model, preset="offset_free", **o),
    "cascade": twmr.CascadeController,
    "cascade tuned": lambda model, **o: twmr.CascadeController(model, preset="tuned", **o),
    "LQR (default)": twmr.LqrController,
    "LQR ideal (former default)": lambda model, **o: twmr.LqrController(model, preset="ideal", **o),
    "MPC (default)": twmr.MpcController,
    "MPC ideal (former default)": lambda model, **o: twmr.MpcController(model, preset="ideal", **o),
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


# The controllers by the short names of the prose's values.
TAGS = {
    "pfc": "PFC (default)",
    "pfc_ideal": "PFC ideal (former default)",
    "of": "PFC offset-free",
    "cascade": "cascade",
    "tuned": "cascade tuned",
    "lqr": "LQR (default)",
    "lqr_ideal": "LQR ideal (former default)",
    "mpc": "MPC (default)",
    "mpc_ideal": "MPC ideal (former default)",
}
DEFAULTS = ("pfc", "lqr", "mpc")
PAPER, GRAB, NOISY, PUSH, LIMIT = (
    "paper (3 kg unknown, 1 s hold)",
    "load grabbed at t = 0",
    "sensor noise (1024-count encoders, gyro 0.01 rad/s)",
    "push 15 N s at 8 s",
    "torque limit 0.1 N m",
)


def table() -> tuple[str, dict[str, dict[str, twmr.SimResult]]]:
    """The scenarios table and its runs, by scenario and controller."""
    rows = [
        "| scenario | controller | RMS error (m) | max error (m) | final error (m) "
        "| pitch (deg) | max wheel torque (N m) | saturated | fell at (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    runs: dict[str, dict[str, twmr.SimResult]] = {}
    for sname, sc in scenarios().items():
        for cname, ctor in CONTROLLERS.items():
            r = runs.setdefault(sname, {})[cname] = twmr.simulate(sc, ctor(model_for(sc)))
            m = r.metrics()
            fell = f"{r.fall_time:.2f}" if r.fallen else "-"
            rows.append(
                f"| {sname} | {cname} | {m['rms_position_error']:.4f} "
                f"| {m['max_position_error']:.3f} | {m['final_position_error']:.4f} "
                f"| {m['pitch_min_deg']:.1f} to {m['pitch_max_deg']:.1f} "
                f"| {m['max_abs_wheel_torque']:.3f} | {100 * m['saturation_fraction']:.1f} % "
                f"| {fell} |"
            )
    return "\n".join(rows) + "\n", runs


def scenario_values(runs: dict[str, dict[str, twmr.SimResult]]) -> dict[str, str]:
    """The numbers the sentences of docs/comparison.md quote from the
    scenarios (and the runs beside them they name: the torque limit without
    shaping, the MPC's other horizon and solver, the LQR's other cost)."""
    m = {s: {t: runs[s][n].metrics() for t, n in TAGS.items()} for s in runs}

    def f(scenario: str, tag: str, key: str, fmt: str = ".4f") -> str:
        return format(m[scenario][tag][key], fmt)

    def most(scenario: str, tags: tuple[str, ...], key: str, fmt: str = ".4f") -> str:
        return format(max(m[scenario][t][key] for t in tags), fmt)

    def pct(x: float) -> str:
        return f"{100 * x:.1f}"

    v: dict[str, str] = {}
    for tag in ("pfc", "pfc_ideal", "of", "lqr", "lqr_ideal", "mpc"):
        v[f"rms_{tag}"] = f(PAPER, tag, "rms_position_error")
        if tag != "of":
            v[f"max_{tag}"] = f(PAPER, tag, "max_position_error", ".3f")
    for tag in ("lqr", "mpc"):
        v[f"tau_{tag}"] = f(PAPER, tag, "max_abs_wheel_torque", ".2f")
        p = m[PAPER][tag]
        v[f"pitch_{tag}"] = f"{p['pitch_min_deg']:.1f} to {p['pitch_max_deg']:.1f}"
    limit = runs[PAPER][TAGS["pfc"]].scenario.params.wheel_torque_limit
    v["tau_share"] = (
        f"{100 * float(most(PAPER, ('lqr', 'mpc'), 'max_abs_wheel_torque', 'g')) / limit:.0f}"
    )
    v["grab_defaults"] = most(GRAB, (*DEFAULTS, "of"), "final_position_error")
    v["grab_pfc_ideal"] = f(GRAB, "pfc_ideal", "final_position_error", ".3f")
    v["grab_tuned"] = f(GRAB, "tuned", "final_position_error", ".2f")
    pushed = [m[PUSH][t]["final_position_error"] for t in DEFAULTS]
    v["push_defaults"] = f"{min(pushed):.4f}-{max(pushed):.4f}"
    v["push_slip"] = (
        ", ".join(
            t.split()[0] for t in (TAGS[k] for k in DEFAULTS) if runs[PUSH][t].status["wheel_slip"]
        )
        or "none"
    )
    v["push_ideal"] = most(
        PUSH, ("pfc_ideal", "of", "lqr_ideal", "mpc_ideal"), "final_position_error"
    )
    v["push_tuned"] = f(PUSH, "tuned", "final_position_error", ".3f")
    v["push_cascade"] = f(PUSH, "cascade", "final_position_error", ".1f")
    best = min(
        (t for t in TAGS if t not in ("cascade", "tuned")),
        key=lambda t: m[PUSH][t]["rms_position_error"],
    )
    v["push_best"] = TAGS[best]
    v["push_best_rms"] = f(PUSH, best, "rms_position_error", ".3f")
    for tag in ("pfc", "pfc_ideal", "lqr", "mpc"):
        v[f"noisy_{tag}"] = f(NOISY, tag, "final_position_error")
    v["noisy_sat_ideal"] = pct(m[NOISY]["pfc_ideal"]["saturation_fraction"])
    v["noisy_sat_defaults"] = pct(max(m[NOISY][t]["saturation_fraction"] for t in DEFAULTS))
    # The torque limit: shaping's acceleration, and who falls without it.
    sc = scenarios()[LIMIT]
    shaped = runs[LIMIT][TAGS["pfc"]].shaping
    v["limit_accel"] = f"{shaped['accel_limit']:.2f}"
    unshaped = {
        n: twmr.simulate(sc, ctor(model_for(sc), shaping=False)) for n, ctor in CONTROLLERS.items()
    }
    fell = [f"{n} at {r.fall_time:.2f} s" for n, r in unshaped.items() if r.fallen]
    v["unshaped_fell"] = ", ".join(fell) if fell else "none"
    v["unshaped_up"] = ", ".join(n for n, r in unshaped.items() if not r.fallen) or "none"
    # The MPC's other horizon and solver, the LQR's other cost, on the paper scenario.
    paper = scenarios()[PAPER]
    model = model_for(paper)
    mpc = m[PAPER]["mpc"]["rms_position_error"]
    long = twmr.simulate(paper, twmr.MpcController(model, horizon=20, block=25)).metrics()
    clarabel = twmr.simulate(paper, twmr.MpcController(model, solver="clarabel")).metrics()
    v["mpc_20x25_rms"] = f"{long['rms_position_error']:.4f}"
    v["clarabel_diff"] = f"{abs(clarabel['rms_position_error'] - mpc):.0e}"
    noisy = scenarios()[NOISY]
    for sname, key in ((paper, "lqr_q10"), (noisy, "lqr_q10_noisy")):
        r = twmr.simulate(sname, twmr.LqrController(model, q_position=1e4)).metrics()
        v[key] = f"{r['rms_position_error']:.4f}"
    v["noisy_lqr_rms"] = f(NOISY, "lqr", "rms_position_error")
    return v


def compute_times(runs: dict[str, twmr.SimResult], rounds: int = 5) -> tuple[str, dict[str, float]]:
    """The table of tick times and the medians (us) by controller."""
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
    medians = {}
    for name, s in samples.items():
        ns = np.concatenate(s) / 1e3
        medians[name] = float(np.median(ns))
        rows.append(
            f"| {name} | {np.median(ns):.2f} | {np.percentile(ns, 99):.2f} "
            f"| {ns.max():.0f} | {len(ns)} |"
        )
    return "\n".join(rows) + "\n", medians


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


# A case of the map a controller missed: its model error, load and seed,
# whether it fell, and whether slip detection flagged a slip.
Failure = tuple[float, float, int, bool, bool]


def robustness_grid(
    controllers: dict[str, Callable[..., Any]],
    failed: dict[str, list[Failure]] | None = None,
) -> dict[str, np.ndarray]:
    """Success (no fall, final error <= 0.05 m) over model error (rows) and
    load mass (columns), SEEDS random models per cell, the same models for
    every controller; the cases missed into ``failed`` (by controller)."""
    grid = {name: np.zeros((len(ERRORS), len(LOADS))) for name in controllers}
    for i, j, seed, sc, model in robustness_cases():
        for name, ctor in controllers.items():
            r = twmr.simulate(sc, ctor(model))
            ok = (not r.fallen) and r.metrics()["final_position_error"] <= 0.05
            grid[name][i, j] += ok / SEEDS
            if not ok and failed is not None:
                miss = (ERRORS[i], LOADS[j], seed, r.fallen, bool(r.status["wheel_slip"]))
                failed.setdefault(name, []).append(miss)
    return grid


def _cells(failures: list[Failure]) -> str:
    """The cells of these cases: ``+-40 %, 5 kg; +-50 %, 4 kg``."""
    cells = sorted({(e, m) for e, m, *_ in failures})
    return "; ".join(f"+-{100 * e:.0f} %, {m:g} kg" for e, m in cells) or "none"


def variant_map() -> dict[str, str]:
    """The PFC variants of PFC_VARIANTS on the robustness grid, with the paper
    scenario's RMS and final errors and the cases that failed; and the
    numbers the sentences quote from it."""
    ctors = {
        name: (lambda model, o=o: twmr.PfcController(model, **o))
        for name, o in PFC_VARIANTS.items()
    }
    misses: dict[str, list[Failure]] = {}
    grid = robustness_grid(ctors, misses)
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
    names = list(PFC_VARIANTS)

    def share(k: int) -> str:
        return f"{100 * grid[names[k]].mean():.1f}"

    # The case preset="offset_free" misses: how many variants fall in it.
    preset = "disturbance, tau 2 s (preset offset_free)"
    missed = {(e, m, seed) for e, m, seed, *_ in misses.get(preset, [])}
    fell = sum(any(f[3] and f[:3] in missed for f in misses.get(n, [])) for n in names)
    twenty = ERRORS.index(0.2)
    return {
        "variants": "\n".join(rows) + "\n",
        "v_ideal_all": share(0),
        "v_ideal06_all": share(1),
        "v_ideal_loss20": f"{100 * (1 - grid[names[0]][twenty].mean()):.0f}",
        "v_tau1_04": share(2),
        "v_tau3_04": share(3),
        "v_tau1": share(names.index("disturbance, tau 1 s")),
        "v_tau2": share(names.index(preset)),
        "v_tau3": share(names.index("disturbance, tau 3 s")),
        "v_tau5": share(names.index("disturbance, tau 5 s")),
        "v_rest": share(names.index("disturbance at rest, tau 2 s")),
        "v_pi": share(names.index("position integral, tau 2 s")),
        "v_common_fell": str(fell),
        "v_n": str(len(names)),
    }


def robustness_map(path: str | None) -> dict[str, str]:
    """The robustness grid of the controllers, as a table (and a figure at
    ``path``), and the numbers the sentences quote from it."""
    failed: dict[str, list[Failure]] = {}
    grid = robustness_grid(CONTROLLERS, failed)
    if path is not None:
        _map_figure(grid, path)
    g = {k: grid[n] for k, n in TAGS.items()}

    def share(tag: str) -> str:
        return f"{100 * g[tag].mean():.0f}"

    far = [100 * g["pfc_ideal"][i].mean() for i, e in enumerate(ERRORS) if e >= 0.2 - 1e-9]
    defaults = [f for t in DEFAULTS for f in failed.get(TAGS[t], [])]
    return {
        "robustness": _map_table(grid),
        **{f"r_{t}_all": share(t) for t in ("pfc_ideal", "lqr_ideal", "mpc_ideal", "of")},
        "r_defaults_all": ", ".join(f"{share(t)} %" for t in DEFAULTS[:-1])
        + f" and {share(DEFAULTS[-1])} %",
        "r_pfc_ideal_far": f"{min(far):.0f}-{max(far):.0f}",
        "r_defaults_cells": _cells(defaults),
        "r_defaults_slip": f"{sum(f[4] for f in defaults)} of their {len(defaults)}",
        "r_of_cells": _cells(failed.get(TAGS["of"], [])),
        "r_cascade_all": share("cascade"),
        "r_tuned_0": f"{100 * g['tuned'][0].mean():.0f}",
        "r_tuned_all": share("tuned"),
    }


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
        figure(runs[PAPER], str(figures / "comparison.png"))
    times, medians = compute_times(runs[PAPER])
    t = {k: medians[n] for k, n in TAGS.items()}
    cheap = ("pfc", "pfc_ideal", "of", "lqr", "lqr_ideal", "cascade", "tuned")
    fastest, slowest = min(t[k] for k in cheap), max(t[k] for k in cheap)
    return {
        "scenarios": rows,
        "compute-times": times,
        **{f"s_{k}": x for k, x in scenario_values(runs).items()},
        # The machine's, not compared by --check (TIMES).
        "t_others": f"{fastest:.2f}-{slowest:.2f} us",
        "t_mpc": f"{t['mpc']:.2f} us",
        "t_ratio": f"{t['mpc'] / t['pfc']:.0f} times",
    }


def _robustness(figures: Path | None) -> dict[str, str]:
    path = figures / "robustness_map.png" if figures is not None else None
    return robustness_map(None if path is None else str(path))


# The compute time table's median, 99th percentile and maximum, and the
# figures the sentences quote from it: the machine's.
TIMES = r"(?m)\| [0-9.]+ \| [0-9.]+ \| [0-9]+ \| (?=[0-9]+ \|$)|^[0-9.-]+ (us|times)$"
PARTS = (
    Part(
        "scenarios",
        _scenarios,
        ("scenarios", "compute-times", "s_*", "t_*"),
        seconds=20,
        volatile=TIMES,
    ),
    Part("robustness", _robustness, ("robustness", "r_*"), seconds=60),
    Part("variants", lambda _f: variant_map(), ("variants", "v_*"), seconds=150),
)
