"""Reproduce the paper's experiments (section IV) and the variants that show
where the paper is inconsistent.

:func:`run` simulates every experiment, and :func:`write` saves the figures
(Fig. 7-10 of the paper, plus the PFC as printed), ``metrics.csv``,
``summary.md`` and the linear analysis. ``twmr reproduce --out DIR`` calls it.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from twmr import analysis, kinds, presets
from twmr._checks import read_text
from twmr.commands import Trapezoid
from twmr.controllers import CascadeController, PfcController
from twmr.exceptions import ConfigError
from twmr.params import RobotParams
from twmr.result import SimResult
from twmr.scenario import Scenario
from twmr.sim import simulate


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One run of the report: a name, what it shows, a scenario and a controller."""

    key: str
    title: str
    what: str
    scenario: Callable[[], Scenario]
    controller: Callable[[], PfcController | CascadeController]
    options: dict[str, Any] = dataclasses.field(default_factory=dict)


def _pfc(**o: Any) -> Callable[[], PfcController]:
    return lambda: PfcController(**o)


_P = presets.paper
_G = presets.paper_grab


def _variant(key: str, title: str, what: str, **options: Any) -> Experiment:
    """A PFC variant on the paper scenario: ``PfcController(**options)``, its
    options recorded as given."""
    return Experiment(key, title, what, _P, _pfc(**options), dict(options))


# The preset's printed forms replaced by twmr's readings (the preset before
# issue 19 had these, and the RTOB's inertia-rate term too).
_READINGS: dict[str, Any] = {
    "e_m_sign": "consistent",
    "pitch_command": "balanced",
    "observer_gain": "exact",
    "a1_guard": 0.05,
}

EXPERIMENTS: list[Experiment] = [
    Experiment("pfc", "PFC (default)", "the proposed method, twmr's defaults", _P, _pfc()),
    Experiment(
        "cascade", "Cascade PI/PD", "the conventional method, Table II gains", _P, CascadeController
    ),
    Experiment(
        "pfc_printed",
        "PFC as printed",
        "n_h = 3, T_CLRT = 0.2 s, (32), (40), (45), (24), (49), RTOB (41)-(44) every tick",
        _P,
        PfcController.paper,
        {"preset": "paper"},
    ),
    Experiment(
        "pfc_printed_readings",
        "PFC as printed, twmr's readings",
        "the preset with twmr's signs of (24), (49), exact observer gain, (43) guarded",
        _P,
        lambda: PfcController.paper(**_READINGS),
        {"preset": "paper", **_READINGS},
    ),
    Experiment(
        "pfc_printed_inertia_rate",
        "PFC as printed, twmr's readings, RTOB M' q'",
        "the same with the RTOB's inertia-rate term: the preset before issue 19",
        _P,
        lambda: PfcController.paper(**_READINGS, rtob_inertia_rate=True),
        {"preset": "paper", **_READINGS, "rtob_inertia_rate": True},
    ),
    _variant(
        "e_m_paper_24",
        "PFC, E_M sign of (24)",
        "item 1: E3 = +Ts b1 / den as printed",
        e_m_sign="paper_24",
    ),
    _variant(
        "pitch_paper_49",
        "PFC, (49) as printed",
        "item 1: theta_p^cmd with -b1/a1",
        pitch_command="paper_49",
    ),
    _variant(
        "gain_printed",
        "PFC, observer gain g",
        "the printed g in place of (1 - e^(-g Ts))/Ts",
        observer_gain="printed",
    ),
    _variant(
        "paper_40",
        "PFC, condition (40)",
        "item 6: the literal (40), a relay",
        constraint="paper_40",
    ),
    _variant(
        "relay_51",
        "PFC, condition (51)",
        "item 6: the alternative (51), bang-bang",
        constraint="relay_51",
    ),
    _variant(
        "no_preview",
        "PFC, no preview",
        "item 4: s[k] in place of s[k+h] as (32) prints",
        preview=False,
    ),
    _variant(
        "no_affine",
        "PFC, no E_M",
        "item 4: E_M left out of the prediction as in (32)",
        affine=False,
    ),
    _variant(
        "b3_paper",
        "PFC, B3 of (45)",
        "section III-E: B3 = -Ts m_n33 / den, no margin",
        b3="paper_45",
        b3_scale=1.0,
    ),
    _variant(
        "no_margin",
        "PFC, no B3 margin",
        "b3_scale = 1: the linearized B3 exactly",
        b3_scale=1.0,
    ),
    _variant(
        "n_h_3",
        "PFC, n_h = 3",
        "the printed number of coincidence points",
        n_h=3,
        t_clrt=0.2,
    ),
    _variant(
        "n_h_3_alone",
        "PFC, n_h = 3 alone",
        "the printed n_h, everything else at twmr's defaults",
        n_h=3,
    ),
    _variant(
        "t_clrt_02",
        "PFC, T_CLRT = 0.2 s",
        "Table II's response time with n_h = 2",
        t_clrt=0.2,
    ),
    _variant(
        "floor",
        "PFC, points floored",
        "item 5: coincidence points floored",
        rounding="floor",
    ),
    _variant(
        "independent",
        "PFC, independent model",
        "item 8: internal model not realigned",
        realign=False,
    ),
    _variant(
        "continuous",
        "PFC, RTOB into the model",
        "item 7, (43)-(44) read literally, every 10 ticks",
        load_estimation="continuous",
        load_update_period=10,
    ),
    _variant(
        "rtob_printed",
        "PFC, RTOB as printed",
        "(41)-(42) without the M' q' term",
        rtob_inertia_rate=False,
    ),
    _variant(
        "continuous_printed",
        "PFC, RTOB as printed into the model",
        "(41)-(44) as printed, every 10 ticks",
        load_estimation="continuous",
        load_update_period=10,
        rtob_inertia_rate=False,
    ),
    _variant(
        "no_estimation",
        "PFC, no load estimation",
        "load unknown and never estimated",
        load_estimation="off",
    ),
    Experiment(
        "grab_pfc", "PFC, load grabbed at t = 0", "harsher variant: upright, no hold", _G, _pfc()
    ),
    Experiment(
        "grab_cascade",
        "Cascade, load grabbed at t = 0",
        "the harsher variant",
        _G,
        CascadeController,
    ),
]

COLUMNS = [
    "rms_position_error",
    "max_position_error",
    "final_position_error",
    "pitch_min_deg",
    "pitch_max_deg",
    "max_abs_wheel_torque",
    "saturation_fraction",
    "fall_time",
]


def run(
    experiments: list[Experiment] | None = None,
    *,
    progress: Callable[[str], object] | None = None,
) -> dict[str, SimResult]:
    """Simulate every experiment; results by key. ``progress(key)`` is called
    after each run (``twmr reproduce`` shows a progress bar with it)."""
    out = {}
    for e in experiments or EXPERIMENTS:
        out[e.key] = simulate(e.scenario(), e.controller())
        if progress is not None:
            progress(e.key)
    return out


def linear_analysis() -> list[tuple[str, dict[str, Any], float, float]]:
    """Closed-loop spectral radii (per tick) of the main designs, load known:
    ``(name, options, on the internal model, on the plant's linearization)``."""
    designs: list[tuple[str, dict[str, Any]]] = [
        ("default (n_h 2, T_CLRT 0.4 s)", {}),
        ("n_h 2, T_CLRT 0.2 s", {"t_clrt": 0.2}),
        ("n_h 3, T_CLRT 0.2 s (printed)", {"n_h": 3, "t_clrt": 0.2}),
        ("printed, B3 of (45)", {"preset": "paper"}),
        ("default without the B3 margin", {"b3_scale": 1.0}),
        ("default, B3 of (45), no margin", {"b3": "paper_45", "b3_scale": 1.0}),
        ("n_h 1, n_B 2", {"n_h": 1, "n_b": 2}),
    ]
    out = []
    for name, o in designs:
        r = analysis.pfc_closed_loop_poles(o)
        out.append((name, o, r["spectral_radius_model"], r["spectral_radius_plant"]))
    return out


def _fmt(v: float) -> str:
    return "-" if isinstance(v, float) and math.isnan(v) else f"{v:.4g}"


def metrics_table(results: dict[str, SimResult]) -> str:
    """The metrics of every run as a Markdown table."""
    head = (
        "| run | what | RMS error (m) | max error (m) | final error (m) | pitch (deg) "
        "| max wheel torque (N m) | saturated | fell at (s) |"
    )
    rows = [head, "|" + " --- |" * 9]
    for e in EXPERIMENTS:
        if e.key not in results:
            continue
        m = results[e.key].metrics()
        cells = [
            e.title,
            e.what,
            f"{m['rms_position_error']:.4f}",
            f"{m['max_position_error']:.3f}",
            f"{m['final_position_error']:.4f}",
            f"{m['pitch_min_deg']:.1f} to {m['pitch_max_deg']:.1f}",
            f"{m['max_abs_wheel_torque']:.3f}",
            f"{100 * m['saturation_fraction']:.1f} %",
            _fmt(m["fall_time"]),
        ]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def analysis_table() -> str:
    """The linear analysis as a Markdown table."""
    rows = [
        "| design | radius, internal model | radius, plant | stable |",
        "| --- | --- | --- | --- |",
    ]
    for name, _, rm, rp in linear_analysis():
        rows.append(f"| {name} | {rm:.5f} | {rp:.5f} | {'yes' if max(rm, rp) < 1 else 'no'} |")
    return "\n".join(rows) + "\n"


def _figures(results: dict[str, SimResult], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from twmr import plotting

    paths: list[Path] = []
    label = {k: kinds.get(k).label for k in ("pfc", "cascade")}

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        paths.append(plotting.save(fig, out / name))

    def compared(signal: str, title: str, name: str, legend: dict[str, Any], **plot: Any) -> None:
        # ``signal`` of the cascade (a) and the PFC (b) side by side.
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
        for ax, key, tag in zip(
            axes, ("cascade", "pfc"), ("(a) conventional", "(b) proposed"), strict=True
        ):
            plotting.plot_signal(ax, results[key], signal, **plot)
            ax.set(xlabel="time (s)", title=f"{title} {tag}")
            ax.legend(**legend)
        axes[1].set_ylabel("")
        save(fig, name)

    def position_and_pitch(
        r: SimResult, color: str, d_label: str, titles: tuple[str, str], name: str, **pitch: Any
    ) -> None:
        # The position (a) and the pitch (b) of one run.
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
        plotting.plot_signal(axes[0], r, "position", color=color, label=d_label)
        axes[0].set(xlabel="time (s)", title=titles[0])
        plotting.plot_signal(axes[1], r, "pitch", color=color, **pitch)
        axes[1].set(xlabel="time (s)", title=titles[1])
        for ax in axes:
            ax.legend()
        save(fig, name)

    with plotting.style():
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for key in ("cascade", "pfc"):
            plotting.plot_signal(
                ax,
                results[key],
                "position",
                label=label[key],
                command="command (50)" if key == "pfc" else False,
            )
        ax.set(xlabel="time (s)", title="Fig. 7: translational position")
        ax.legend()
        save(fig, "fig7_position.png")
        compared("pitch", "Fig. 8", "fig8_pitch.png", {}, command="theta_p command (49)")
        compared("force", "Fig. 9", "fig9_force.png", {"loc": "lower right", "ncol": 2})
        position_and_pitch(
            results["relay_51"],
            plotting.CYCLE[0],
            "d, condition (51)",
            ("Fig. 10 (a) position, (51)", "Fig. 10 (b) pitch, (51)"),
            "fig10_relay51.png",
            label="theta_p, (51)",
        )
        r = results["pfc_printed"]
        fall = f" (falls at {r.fall_time:.2f} s)" if r.fallen else ""
        position_and_pitch(
            r,
            plotting.CYCLE[1],
            "d, PFC as printed",
            ("PFC as printed: position", f"PFC as printed: pitch{fall}"),
            "pfc_as_printed.png",
            command=False,
        )
    return paths


def write(
    out: str | Path, results: dict[str, SimResult] | None = None, *, figures: bool = True
) -> list[Path]:
    """Run (unless ``results`` are given) and write figures, ``metrics.csv``
    and ``summary.md`` into ``out``; returns the files written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = run() if results is None else results
    paths = _figures(results, out) if figures else []
    csv_path = out / "metrics.csv"
    with csv_path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["run", *COLUMNS])
        for key, r in results.items():
            m = r.metrics()
            w.writerow([key, *(repr(m[c]) for c in COLUMNS)])
    md = out / "summary.md"
    md.write_text(
        "# twmr reproduction summary\n\n## Closed-loop runs\n\n"
        + metrics_table(results)
        + "\n## Linear analysis (closed-loop spectral radius per tick, load known)\n\n"
        + analysis_table(),
        encoding="utf-8",
    )
    return [*paths, csv_path, md]


_VALUE = re.compile(r"<!--v:([a-z0-9_]+)-->(.*?)<!--/v-->", re.S)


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
    formatted as the text shows it, from ``results`` (keys ``v`` of the
    ``<!--v:KEY-->...<!--/v-->`` markers)."""
    m = {k: r.metrics() for k, r in results.items()}
    pfc, printed = results["pfc"], results["pfc_printed"]
    readings, old = results["pfc_printed_readings"], results["pfc_printed_inertia_rate"]
    radius = {name: rm for name, _, rm, _ in linear_analysis()}
    pts = PfcController().gains()["coincidence_points"]
    printed_pts = PfcController.paper().gains()["coincidence_points"]
    ts = PfcController().ts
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
    v: dict[str, float | str] = {
        "f_limit": f"{pfc.f_limit:.0f}",
        "initial_lean": f"{-math.degrees(pfc.state[0, 2]):.1f}",
        "load_at_reset": f"{pfc.load_estimate[0]:.4f}",
        "load_latched": f"{pfc.load_estimate[-1]:.4f}",
        "preview_points": " s and ".join(f"{h * ts:g}" for h in pts) + " s",
        "printed_points": ", ".join(str(int(h)) for h in printed_pts),
        "default_points": ", ".join(str(int(h)) for h in pts),
        "gain_diff_rtob": f"{100 * (1 - exact_gain / g_rtob):.1f}",
        "pfc_rms": f"{m['pfc']['rms_position_error']:.3f}",
        "pfc_final": f"{m['pfc']['final_position_error']:.3f}",
        "pfc_pitch": f"{m['pfc']['pitch_min_deg']:.1f} to {m['pfc']['pitch_max_deg']:.1f}",
        "margin_cost": f"{cost:.4f}",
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
        "printed_radius": f"{radius['printed, B3 of (45)']:.4f}",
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
        "b3_paper_radius": f"{radius['default, B3 of (45), no margin']:.3f}",
        "continuous_printed_fall": f"{results['continuous_printed'].fall_time:.1f}",
        "continuous_rms": f"{m['continuous']['rms_position_error']:.3f}",
        "e_m_final": f"{m['e_m_paper_24']['final_position_error']:.3f}",
        "pitch49_final": f"{m['pitch_paper_49']['final_position_error']:.3f}",
        "gain_final": f"{m['gain_printed']['final_position_error']:.4f}",
        "default_final": f"{m['pfc']['final_position_error']:.4f}",
    }
    return {k: str(x) for k, x in v.items()}


def fill_values(text: str, values: dict[str, str]) -> str:
    """Replace the text of every ``<!--v:KEY-->...<!--/v-->`` marker with
    ``values[KEY]``; a key without a value raises ``KeyError``."""
    return _VALUE.sub(lambda mt: f"<!--v:{mt[1]}-->{values[mt[1]]}<!--/v-->", text)


def marked_values(text: str) -> list[tuple[str, str]]:
    """``(key, text)`` of every value marker in ``text``, in order."""
    return [(mt[1], mt[2]) for mt in _VALUE.finditer(text)]


def unmarked_numbers(text: str, allowed: list[str]) -> list[str]:
    """The numbers of ``text``'s prose that no marker produced: outside
    generated tables (``<!-- x:begin -->`` .. ``<!-- x:end -->``), value
    markers, code and headings, after removing equation, figure, section and
    item references and the phrases in ``allowed`` (the inputs the docs
    quote: parameters, options, targets). Each is returned with its context."""
    text = re.sub(r"<!-- (\w+):begin -->.*?<!-- \1:end -->", " ", text, flags=re.S)
    text = _VALUE.sub(" ", text)
    text = re.sub(r"```.*?```", " ", text, flags=re.S)
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"^#.*$", " ", text, flags=re.M)
    text = re.sub(r"\]\([^)]*\)", "]", text)  # link targets
    text = re.sub(
        r"\(\d+\)|\b(Fig|Figs|section|item|items|issue|Table)\.? ?\d+(\(\w\))?", " ", text
    )
    text = re.sub(r"\(\d+\)-\(\d+\)|\d+\)-\(\d+|\(\d+\)", " ", text)
    text = re.sub(r"\| \d+ \|", "|", " ".join(text.split()))  # table row numbers
    for phrase in sorted(allowed, key=len, reverse=True):
        text = text.replace(phrase, " ")
    out = []
    for mt in re.finditer(r"\d", text):
        out.append(text[max(0, mt.start() - 30) : mt.end() + 30].replace("\n", " "))
    return out


MARKERS = {
    "metrics": ("<!-- metrics:begin -->", "<!-- metrics:end -->"),
    "analysis": ("<!-- analysis:begin -->", "<!-- analysis:end -->"),
}


def update_doc(path: str | Path, results: dict[str, SimResult]) -> None:
    """Rewrite the tables between the markers of a Markdown file (the docs'
    ``reproduction.md``) and every value marker of its sentences
    (:func:`prose_values`) with the figures of ``results``."""
    path = Path(path)
    text = read_text(path, "the document")
    tables = {"metrics": metrics_table(results), "analysis": analysis_table()}
    for key, (begin, end) in MARKERS.items():
        if begin not in text or end not in text.split(begin, 1)[1]:
            raise ConfigError(f"{path}: no {begin} ... {end} markers to rewrite the {key} table")
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        text = f"{head}{begin}\n{tables[key]}{end}{tail}"
    text = fill_values(text, prose_values(results))
    path.write_text(text, encoding="utf-8")


def doc_tables(path: str | Path) -> dict[str, str]:
    """The tables currently between the markers of ``path``."""
    text = read_text(Path(path), "the document")
    out = {}
    for key, (begin, end) in MARKERS.items():
        out[key] = text.split(begin, 1)[1].split(end, 1)[0].lstrip("\n")
    return out
