"""The paper's experiments reproduced: the tables of docs/reproduction.md and
every number its sentences quote (and the README's two figures).

    python -m studies --write reproduction --figures   # also the figures, metrics.csv, summary.md

:func:`twmr.reproduce.run` simulates the experiments (a few seconds); the
tables are :func:`twmr.reproduce.metrics_table` and ``analysis_table``, the
quoted numbers :func:`prose_values`. The reproduction's PFC is
``preset="ideal"`` (the design for exact measurements, twmr's default before
the robot-ready one); twmr's defaults (``PfcController()``) are run beside
it. ``tests/test_reproduction.py`` checks the page against a fresh run.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from studies import Part
from twmr import presets, reproduce
from twmr._core import option_values
from twmr.commands import Trapezoid
from twmr.controllers import PfcController
from twmr.params import RobotParams
from twmr.reproduce import _READINGS, B3_RADIUS, IDEAL, PRINTED_RADIUS, linear_analysis
from twmr.result import SimResult
from twmr.sim import simulate


def _first_below(r: SimResult, deg: float) -> float:
    """The first time (s) the pitch is below ``deg`` degrees (nan: never)."""
    below = np.degrees(r.state[:, 2]) < deg
    return float(r.t[np.argmax(below)]) if below.any() else math.nan


def _sign_flips(r: SimResult) -> float:
    """The share of ticks on which ``f_d`` has the opposite sign of the tick before."""
    s = np.sign(r.f_d)
    return float(np.mean(s[1:] * s[:-1] < 0))


def _fall(r: SimResult) -> float:
    return math.nan if r.fall_time is None else r.fall_time


def _before(r: SimResult, t: float) -> np.ndarray:
    return r.t < t


def prose_values(results: dict[str, SimResult]) -> dict[str, str]:
    """Every number quoted in the sentences of ``docs/reproduction.md``,
    formatted as the text shows it, from ``results`` (the names of its
    ``<!--gen:reproduction.NAME-->`` markers)."""
    m = {k: r.metrics() for k, r in results.items()}
    pfc, printed = results["pfc"], results["pfc_printed"]
    readings, old = results["pfc_printed_readings"], results["pfc_printed_inertia_rate"]
    lin = {name: (rm, rp) for name, _, rm, rp in linear_analysis()}
    pts = PfcController(**IDEAL).gains()["coincidence_points"]
    default_pts = PfcController().gains()["coincidence_points"]
    printed_pts = PfcController.paper().gains()["coincidence_points"]
    ts = PfcController(**IDEAL).ts
    g_rtob = 2 * math.pi * 15.0  # Table II
    exact_gain = (1 - math.exp(-g_rtob * ts)) / ts
    command = presets.paper().command
    assert isinstance(command, Trapezoid)
    start = command.start
    early_old, early_readings = _before(old, 0.1), _before(readings, 0.1)
    # The inertia-rate term with the load known to the model.
    known = {
        ir: simulate(
            presets.paper(),
            PfcController.paper(RobotParams(), **_READINGS, rtob_inertia_rate=ir),
        )
        for ir in (False, True)
    }
    cost = m["pfc"]["rms_position_error"] - m["no_margin"]["rms_position_error"]
    # twmr's defaults on the harsher variant (the report runs the ideal PFC
    # there), and what of the defaults' gain on the paper scenario is their
    # design: the ideal PFC at the defaults' T_CLRT, and the defaults' design
    # with the options for exact measurements.
    grab_default = simulate(presets.paper_grab(), PfcController()).metrics()
    dflt = m["pfc_default"]
    t_default = option_values("pfc", {})["t_clrt"]
    slow = simulate(presets.paper(), PfcController(**IDEAL, t_clrt=t_default)).metrics()
    exact = simulate(presets.paper(), PfcController(preset="offset_free")).metrics()
    v: dict[str, float | str] = {
        "f_limit": f"{pfc.f_limit:.0f}",
        "initial_lean": f"{-math.degrees(pfc.state[0, 2]):.1f}",
        "load_at_reset": f"{pfc.load_estimate[0]:.4f}",
        "load_latched": f"{pfc.load_estimate[-1]:.4f}",
        "preview_points": " s and ".join(f"{h * ts:g}" for h in pts) + " s",
        "printed_points": ", ".join(str(int(h)) for h in printed_pts),
        "ideal_points": ", ".join(str(int(h)) for h in pts),
        "default_points": ", ".join(str(int(h)) for h in default_pts),
        "gain_diff_rtob": f"{100 * (1 - exact_gain / g_rtob):.1f}",
        "pfc_rms": f"{m['pfc']['rms_position_error']:.3f}",
        "pfc_final": f"{m['pfc']['final_position_error']:.3f}",
        "pfc_pitch": f"{m['pfc']['pitch_min_deg']:.1f} to {m['pfc']['pitch_max_deg']:.1f}",
        "margin_cost": f"{cost:.4f}",
        "default_rms": f"{dflt['rms_position_error']:.3f}",
        "default_final": f"{dflt['final_position_error']:.4f}",
        "default_pitch": f"{dflt['pitch_min_deg']:.1f} to {dflt['pitch_max_deg']:.1f}",
        "default_sat": f"{100 * dflt['saturation_fraction']:.2f}",
        "ideal_sat": f"{100 * m['pfc']['saturation_fraction']:.2f}",
        "ideal_slow_rms": f"{slow['rms_position_error']:.4f}",
        "ideal_slow_final": f"{slow['final_position_error']:.4f}",
        "offset_free_rms": f"{exact['rms_position_error']:.4f}",
        "grab_default_final": f"{grab_default['final_position_error']:.4f}",
        "cascade_max": f"{m['cascade']['max_position_error']:.1f}",
        "cascade_pitch": f"{m['cascade']['pitch_min_deg']:.1f} to "
        f"+{m['cascade']['pitch_max_deg']:.1f}",
        "printed_fall": f"{printed.fall_time:.3f}",
        "printed_cmd0": f"{math.degrees(printed.command[0, 1]):+.1f}",
        "printed_a1_max": f"{np.max(printed.estimates[:, 0]):.0f}",
        "printed_a1_nominal": f"{printed.estimates[0, 0]:.1f}",
        "printed_fall_side": "forward" if printed.state[-1, 2] > 0 else "backward",
        "readings_fall": f"{readings.fall_time:.3f}",
        "readings_55": f"{_first_below(readings, -55.0):.3f}",
        "readings_a1_med": f"{np.median(readings.estimates[early_readings, 0]):.1f}",
        "known_fall": f"{known[False].fall_time:.3f}",
        "known_ir_fall": f"{known[True].fall_time:.3f}",
        "a1_true": f"{known[False].estimates[0, 0]:.1f}",
        "old_fall": f"{old.fall_time:.3f}",
        "old_after_start": f"{_fall(old) - start:.2f}",
        "old_55": f"{_first_below(old, -55.0):.3f}",
        "old_a1_med": f"{np.median(old.estimates[early_old, 0]):.1f}",
        "printed_radius": f"{lin[PRINTED_RADIUS][0]:.4f}",
        "n_h_3_fall": f"{results['n_h_3_alone'].fall_time:.2f}",
        "n_h_3_t02_fall": f"{results['n_h_3'].fall_time:.2f}",
        "p40_sat": f"{100 * m['paper_40']['saturation_fraction']:.1f}",
        "r51_sat": f"{100 * m['relay_51']['saturation_fraction']:.1f}",
        "p40_flips": f"{100 * _sign_flips(results['paper_40']):.1f}",
        "r51_flips": f"{100 * _sign_flips(results['relay_51']):.1f}",
        "p40_rms": f"{m['paper_40']['rms_position_error']:.3f}",
        "r51_rms": f"{m['relay_51']['rms_position_error']:.3f}",
        "p40_final": f"{m['paper_40']['final_position_error']:.3f}",
        "r51_final": f"{m['relay_51']['final_position_error']:.3f}",
        "no_estimation_final": f"{m['no_estimation']['final_position_error']:.2f}",
        "grab_final": f"{m['grab_pfc']['final_position_error']:.2f}",
        "no_preview_rms": f"{m['no_preview']['rms_position_error']:.2f}",
        "no_affine_final": f"{m['no_affine']['final_position_error']:.3f}",
        "independent_fall": f"{results['independent'].fall_time:.2f}",
        "b3_paper_radius": f"{lin[B3_RADIUS][1]:.3f}",
        "continuous_printed_fall": f"{results['continuous_printed'].fall_time:.1f}",
        "continuous_rms": f"{m['continuous']['rms_position_error']:.3f}",
        "e_m_final": f"{m['e_m_paper_24']['final_position_error']:.3f}",
        "pitch49_final": f"{m['pitch_paper_49']['final_position_error']:.3f}",
        "gain_final": f"{m['gain_printed']['final_position_error']:.4f}",
        "ideal_final": f"{m['pfc']['final_position_error']:.4f}",
    }
    return {k: str(x) for k, x in v.items()}


def _run(figures: Path | None) -> dict[str, str]:
    results = reproduce.run()
    if figures is not None:
        reproduce.write(figures, results)
    return {
        "metrics": reproduce.metrics_table(results),
        "analysis": reproduce.analysis_table(),
        **prose_values(results),
    }


PARTS = (Part("run", _run, ("*",), seconds=2),)
