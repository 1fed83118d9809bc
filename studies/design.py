"""The design analysis behind docs/design.md: the design map figure, the linear
figures of named designs, the recommendation per load (part ``linear``), and
the closed-loop check of the candidates on the robustness cases of
docs/reliability.md (part ``check``).

Run: python -m studies --write design --figures
It rewrites the tables of docs/design.md and every number of its sentences
(:func:`prose_values`); tests/test_design_doc.py checks the doc against a
fresh run. Seeded; under a minute with the check, a few seconds without.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

import twmr
from studies import Part
from studies.reliability import case
from twmr import analysis

DESIGNS: dict[str, dict[str, object]] = {
    "printed (n_h 3, T_CLRT 0.2 s), B3 margin": {"n_h": 3, "t_clrt": 0.2},
    "n_h 3, T_CLRT 0.4 s": {"n_h": 3, "t_clrt": 0.4},
    "n_h 2, n_B 2, T_CLRT 0.4 s": {"n_b": 2, "t_clrt": 0.4},
    "n_h 1, n_B 2, T_CLRT 0.4 s": {"n_h": 1, "n_b": 2, "t_clrt": 0.4},
    "n_h 2, T_CLRT 0.2 s": {"t_clrt": 0.2},
    "n_h 2, T_CLRT 0.3 s": {"t_clrt": 0.3},
    'preset="ideal", the former default (n_h 2, n_B 3, T_CLRT 0.4 s, margin 1.15)': {},
    'preset="ideal" without the B3 margin': {"b3_scale": 1.0},
    'twmr\'s default and preset="offset_free" (n_h 2, n_B 3, T_CLRT 0.6 s, margin 1.15)': {
        "t_clrt": 0.6
    },
    "n_h 2, T_CLRT 0.6 s, weights (1, 0.1)": {"t_clrt": 0.6, "output_weights": (1.0, 0.1)},
    "n_h 2, T_CLRT 0.8 s": {"t_clrt": 0.8},
}


# The design that DESIGNS and the prose's named designs change: that of
# preset="ideal" (twmr's default before the robot-ready one, whose design is
# this one with T_CLRT 0.6 s and the disturbance state).
IDEAL_DESIGN: dict[str, Any] = {
    "n_h": 2,
    "n_b": 3,
    "t_clrt": 0.4,
    "output_weights": (1.0, 1.0),
    "b3_scale": 1.15,
}


def _one_design(params: twmr.RobotParams, o: dict[str, Any], b3_errors: Any) -> Any:
    """:func:`twmr.analysis.design_map` of the one design ``o`` (the rest of
    :data:`IDEAL_DESIGN` for what it leaves out) over the B3 errors."""
    o = {**IDEAL_DESIGN, **o}
    return analysis.design_map(
        params,
        n_h=(o["n_h"],),
        n_b=(o["n_b"],),
        t_clrt=[o["t_clrt"]],
        output_weights=[o["output_weights"]],
        b3_scale=o["b3_scale"],
        b3_errors=b3_errors,
    )


def _b3_within(e: float) -> np.ndarray:
    """B3 errors from ``-e`` to ``+e`` in steps of 2.5 %."""
    return np.linspace(-e, e, int(round(e / 0.025)) * 2 + 1)


def _linear_figures(params: twmr.RobotParams, o: dict[str, Any]) -> dict[str, float]:
    """The linear figures of the design ``o``: decay rates (1/s) on its model,
    on the robot and the worst with B3 off by up to 10 % and 20 %, and the
    offset (m per m/s^2)."""
    d10, d20 = (_one_design(params, o, _b3_within(e)) for e in (0.1, 0.2))
    return {
        "model": d10.decay_rate("model").item(),
        "plant": d10.decay_rate("plant").item(),
        "worst10": d10.decay_rate("worst").item(),
        "worst20": d20.decay_rate("worst").item(),
        "offset": d10.offset.item(),
    }


def linear_table(params: twmr.RobotParams) -> str:
    rows = [
        "| design | decay on its model (1/s) | on the robot (1/s) "
        "| worst, B3 +-10 % (1/s) | worst, B3 +-20 % (1/s) | offset (m per m/s^2) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, o in DESIGNS.items():
        lin = _linear_figures(params, o)

        def f(v: float) -> str:
            return "no gains" if math.isnan(v) else ("> +10" if v > 10 else f"{v:+.2f}")

        rows.append(
            f"| {name} | {f(lin['model'])} | {f(lin['plant'])} "
            f"| {f(lin['worst10'])} | {f(lin['worst20'])} | {lin['offset']:.3f} |"
        )
    return "\n".join(rows) + "\n"


# recommend_design's two rules: (offset_free, objective, b3_error).
RULES = ((False, "offset", 0.1), (True, "speed", 0.2))


def recommendations() -> str:
    rows = [
        "| load (kg) | rule | n_h | n_B | T_CLRT (s) | weights | B3 margin "
        "| decay (1/s) | worst (1/s) | offset (m per m/s^2) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for load in (0.0, 1.0, 3.0, 5.0):
        for offset_free, objective, err in RULES:
            r = analysis.recommend_design(load_mass=load, offset_free=offset_free)
            o = r["options"]
            rule = f"{objective}, B3 +-{100 * err:.0f} %" + (
                ", disturbance state" if offset_free else ", no integral action"
            )
            rows.append(
                f"| {load:g} | {rule} | {o['n_h']} | {o['n_b']} "
                f"| {o['t_clrt']:.1f} | {o['output_weights']} | {o['b3_scale']} "
                f"| {r['decay_rate']:+.2f} | {r['worst_decay_rate']:+.2f} | {r['offset']:.3f} |"
            )
    return "\n".join(rows) + "\n"


# The candidates of the closed-loop check, by the short names the prose's
# values use: twmr's default (the offset-free design with a robot's sensing
# options), that design with the options for exact measurements, with
# weights (1, 0.1), and the design without integral action at T_CLRT 0.4 s
# (preset="ideal", the former default) and 0.6 s.
CANDIDATES: dict[str, tuple[str, dict[str, Any]]] = {
    "default": ("twmr's default (offset-free design, a robot's sensing)", {}),
    "of": ('preset="offset_free" (T_CLRT 0.6 s, disturbance state)', {"preset": "offset_free"}),
    "of_w01": (
        'preset="offset_free", weights (1, 0.1)',
        {"preset": "offset_free", "output_weights": (1.0, 0.1)},
    ),
    "ideal": (
        'preset="ideal", the former default (T_CLRT 0.4 s, no integral action)',
        {"preset": "ideal"},
    ),
    "ideal06": ('preset="ideal", T_CLRT 0.6 s', {"preset": "ideal", "t_clrt": 0.6}),
}
LEVELS = ((0.1, 0.0), (0.2, 0.0), (0.2, 10.0))  # (model error, initial pitch offset deg)


def validation_data(n: int = 40) -> dict[str, dict[str, Any]]:
    """The closed-loop check of :data:`CANDIDATES`, per design (by short
    name; ``name`` the table's): the paper scenario's metrics, the
    noisy-sensor run, and per level of :data:`LEVELS` the ``(load, fallen,
    final error)`` of each seeded case; ``best_load`` the largest load (kg,
    0-12 in 0.5 kg steps) carried."""
    noisy = twmr.presets.paper().replace(encoder_counts=1024, gyro_noise=0.01, pitch_noise=0.002)
    out: dict[str, dict[str, Any]] = {}
    for short, (name, o) in CANDIDATES.items():
        d: dict[str, Any] = {
            "name": name,
            "paper": twmr.simulate(twmr.presets.paper(), twmr.PfcController(**o)).metrics(),
            "noisy": twmr.simulate(noisy, twmr.PfcController(**o)).metrics(),
            "cases": [],
        }
        for err, pitch in LEVELS:
            rng = np.random.default_rng(1)
            cases = []
            for _ in range(n):
                sc, model = case(rng, err, pitch)
                r = twmr.simulate(sc, twmr.PfcController(model, **o))
                cases.append((sc.params.load_mass, r.fallen, r.metrics()["final_position_error"]))
            d["cases"].append(cases)
        best = 0.0
        for load in np.arange(0.0, 12.01, 0.5):
            if twmr.simulate(
                twmr.presets.paper(load_mass=float(load)), twmr.PfcController(**o)
            ).fallen:
                break
            best = float(load)
        d["best_load"] = best
        out[short] = d
    return out


def _tracked(cases: list[tuple[float, bool, float]]) -> list[bool]:
    return [(not fell) and err <= 0.05 for _, fell, err in cases]


def validation(data: dict[str, dict[str, Any]]) -> str:
    rows = [
        "| design | paper: RMS / final error (m) | noisy sensors: final error (m), saturated "
        "| tracked, model error 10 % | 20 % | 20 %, pitch offset +-10 deg | stayed up, all cases "
        "| largest load (kg, of 0-12) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for d in data.values():
        name, m, mn = d["name"], d["paper"], d["noisy"]
        cells = [f"{sum(_tracked(c))}/{len(c)}" for c in d["cases"]]
        up = sum(not fell for c in d["cases"] for _, fell, _ in c)
        total = sum(len(c) for c in d["cases"])
        rows.append(
            f"| {name} | {m['rms_position_error']:.4f} / {m['final_position_error']:.4f} "
            f"| {mn['final_position_error']:.3f}, {100 * mn['saturation_fraction']:.1f} % "
            f"| {' | '.join(cells)} | {up}/{total} "
            f"| {d['best_load']:g} |"
        )
    return "\n".join(rows) + "\n"


def b3_error_range(err: float, n: int = 2000) -> tuple[float, float]:
    """The range of the model's relative ``B3`` error (22) when every field of
    :data:`twmr.analysis.MODEL_FIELDS` is off by up to ``err`` (uniform,
    seeded), the 3 kg load known: ``B3`` is proportional to
    ``(m33 + R_w m13) / (R_w m11 + m31)`` at ``theta_p = 0, theta_a = pi/2``."""

    def ratio(p: twmr.RobotParams) -> float:
        m = twmr.Plant(p).mass_matrix([0.0, 0.0, 0.0, math.pi / 2])
        r = p.wheel_radius
        return float((m[2, 2] + r * m[0, 2]) / (r * m[0, 0] + m[2, 0]))

    truth = twmr.RobotParams()
    rng = np.random.default_rng(1)
    e = [
        ratio(
            analysis.perturbed_model(
                truth, rng.uniform(-err, err, analysis.N_MODEL_ERRORS), load_mass=3.0
            )
        )
        / ratio(truth)
        - 1
        for _ in range(n)
    ]
    return min(e), max(e)


def _unstable_below(params: twmr.RobotParams, o: dict[str, Any]) -> float:
    """The smallest B3 error (relative, negative, 0.5 % steps) at which the
    design ``o`` (with ``b3_scale``) is unstable on the robot."""
    for e in np.arange(0.0, -0.3001, -0.005):
        if _one_design(params, o, [float(e)]).radius_worst.item() >= 1.0:
            return float(e)
    return math.nan


def prose_values(
    params: twmr.RobotParams, data: dict[str, dict[str, Any]] | None
) -> dict[str, str]:
    """Every number quoted in the sentences of docs/design.md (the closed-loop
    ones only with ``data`` from :func:`validation_data`)."""
    dm = analysis.design_map(params)
    ih3, ih2 = dm.n_h.index(3), dm.n_h.index(2)
    w0 = dm.output_weights.index((1.0, 1.0))
    # The printed family: n_h = 3, n_B = 3, unit weights, over T_CLRT.
    rm3 = dm.radius_model[ih3, dm.n_b.index(3), :, w0]
    decay3 = dm.decay_rate("model")[ih3, dm.n_b.index(3), :, w0]
    both3 = np.fmax(dm.radius_model[ih3], dm.radius_plant[ih3])
    stable3 = both3 < 1.0
    t3 = np.broadcast_to(dm.t_clrt[None, :, None], both3.shape)
    t = dm.t_clrt

    def first_t(mask: np.ndarray) -> str:
        return f"{t[np.argmax(mask)]:.1f}" if mask.any() else "never"

    robust = dm.radius_worst[ih2, dm.n_b.index(3), :, w0] < 1.0
    stable22 = dm.radius_plant[ih2, dm.n_b.index(2), :, w0] < 1.0
    lin: dict[str, dict[str, float]] = {}
    for name, o in {
        "t02": {"t_clrt": 0.2},
        "ideal": {},
        "no_margin": {"b3_scale": 1.0},
    }.items():
        lin[name] = {**_linear_figures(params, o), "unstable_below": _unstable_below(params, o)}
    recs = {
        (load, obj): analysis.recommend_design(load_mass=load, offset_free=free)
        for load in (0.0, 3.0, 5.0, 1.0)
        for free, obj, _ in RULES
    }
    speed_t = sorted({r["options"]["t_clrt"] for (_, obj), r in recs.items() if obj == "speed"})
    speed_off = [r["offset"] for (_, obj), r in recs.items() if obj == "speed"]
    printed = twmr.simulate(twmr.presets.paper(), twmr.PfcController.paper())
    # The printed n_h = 3 and T_CLRT = 0.2 s in preset="ideal" (no integral
    # action, T_CLRT 0.4 s otherwise), as the sentences compare them.
    plain = {"preset": "ideal"}
    n_h_3 = twmr.simulate(twmr.presets.paper(), twmr.PfcController(**plain, n_h=3))
    start = twmr.presets.paper().command.start  # type: ignore[attr-defined]
    t02 = twmr.simulate(
        twmr.presets.paper(), twmr.PfcController(**{**plain, "t_clrt": 0.2})
    ).metrics()
    b10, b20 = b3_error_range(0.1), b3_error_range(0.2)

    def pct(lo_hi: tuple[float, float]) -> str:
        return f"{100 * lo_hi[0]:+.0f} % to {100 * lo_hi[1]:+.0f} %"

    v: dict[str, str] = {
        "b3_err_10": pct(b10),
        "b3_err_20": pct(b20),
        "n_h_3_radius": f"{np.nanmin(rm3):.5f}-{np.nanmax(rm3):.5f}",
        "n_h_3_growth": f"{np.nanmin(decay3):+.2f} to {np.nanmax(decay3):+.2f}",
        "n_h_3_stable": f"{int(stable3.sum())}",
        "n_h_3_total": f"{int(np.isfinite(both3).sum())}",
        "n_h_3_stable_t": f"{t3[stable3].min():.1f}",
        "n_h_3_best": f"{np.log(both3[stable3].min()) / dm.ts:+.2f}",
        "printed_after_start": f"{printed.fall_time - start:.2f}",
        "printed_fall": f"{printed.fall_time:.3f}",
        "n_h_3_fall": f"{n_h_3.fall_time:.2f}",
        "robust_from": first_t(robust),
        "n_b_2_stable_from": first_t(stable22),
        "t02_plant": f"{lin['t02']['plant']:+.2f}",
        "t02_worst10": f"{lin['t02']['worst10']:+.2f}",
        "t02_sat": f"{100 * t02['saturation_fraction']:.0f}",
        "no_margin_model": f"{lin['no_margin']['model']:+.1f}",
        "no_margin_unstable": f"{-100 * lin['no_margin']['unstable_below']:.1f}",
        "ideal_unstable": f"{-100 * lin['ideal']['unstable_below']:.1f}",
        "ideal_worst10": f"{lin['ideal']['worst10']:+.2f}",
        "rec_no_load_t": f"{recs[(0.0, 'offset')]['options']['t_clrt']:.1f}",
        "rec_speed_t": " and ".join(f"{x:.1f}" for x in speed_t),
        "rec_speed_offset": f"{min(speed_off):.2f}-{max(speed_off):.2f}",
        "rec_ideal_offset": f"{recs[(3.0, 'offset')]['offset']:.2f}",
        "rec_speed_w": str(recs[(3.0, "speed")]["options"]["output_weights"]),
    }
    if data is not None:

        def tracked(d: dict[str, Any], level: int) -> str:
            return f"{sum(_tracked(d['cases'][level]))}/{len(d['cases'][level])}"

        ideal = data["ideal"]
        fails20 = [
            err
            for (_, fell, err), ok in zip(
                ideal["cases"][1], _tracked(ideal["cases"][1]), strict=True
            )
            if not ok and not fell
        ]
        fell = [sum(fell for c in d["cases"] for _, fell, _ in c) for d in data.values()]
        # The offset-free designs (the default, and preset="offset_free" with
        # either weights): their least tracked at each level.
        free = [data[k] for k in ("default", "of", "of_w01")]

        def least(level: int) -> str:
            return min((tracked(d, level) for d in free), key=lambda x: int(x.split("/")[0]))

        def sat(short: str) -> str:
            return f"{100 * data[short]['noisy']['saturation_fraction']:.1f}"

        v.update(
            {
                "chk_free_10": least(0),
                "chk_free_20": least(1),
                "chk_free_20p": least(2),
                "chk_ideal_20": tracked(ideal, 1),
                "chk_ideal06_20": tracked(data["ideal06"], 1),
                "chk_ideal06_10": tracked(data["ideal06"], 0),
                "chk_fail20": f"{min(fails20):.2f}-{max(fails20):.2f}" if fails20 else "none",
                "chk_of_rms": f"{data['of']['paper']['rms_position_error']:.4f}",
                "chk_default_rms": f"{data['default']['paper']['rms_position_error']:.4f}",
                "chk_ideal_rms": f"{ideal['paper']['rms_position_error']:.4f}",
                "chk_default_noisy": f"{data['default']['noisy']['final_position_error']:.4f}",
                "chk_ideal_noisy": f"{ideal['noisy']['final_position_error']:.4f}",
                "chk_default_sat": sat("default"),
                "chk_of_w01_sat": sat("of_w01"),
                "chk_ideal_sat": sat("ideal"),
                "chk_of_load": f"{data['of']['best_load']:g}",
                "chk_ideal_load": f"{ideal['best_load']:g}",
                "chk_fell": ", ".join(str(x) for x in fell),
            }
        )
    return v


def design_map_figure(path: Path) -> None:
    analysis.plot_design_map(
        analysis.design_map(twmr.RobotParams()),
        path,
        marks={
            "printed": {"n_h": 3, "n_b": 3, "t_clrt": 0.2},
            'preset="ideal"': {"n_h": 2, "n_b": 3, "t_clrt": 0.4},
            "default": {"n_h": 2, "n_b": 3, "t_clrt": 0.6},
        },
    )


def _linear(figures: Path | None) -> dict[str, str]:
    params = twmr.RobotParams()
    if figures is not None:
        design_map_figure(figures / "design_map.png")
    return {
        "named": linear_table(params),
        "recommend": recommendations(),
        **prose_values(params, None),
    }


def _check(_figures: Path | None) -> dict[str, str]:
    params = twmr.RobotParams()
    data = validation_data()
    values = prose_values(params, data)
    return {"check": validation(data), **{k: v for k, v in values.items() if k.startswith("chk_")}}


PARTS = (
    Part("linear", _linear, ("*", "!check", "!chk_*"), seconds=6),
    Part("check", _check, ("check", "chk_*"), seconds=25),
)
