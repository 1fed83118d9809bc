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
from collections.abc import Callable
from pathlib import Path
from typing import Any

from twmr import analysis, scenarios
from twmr.control import CascadeController, PfcController, SimResult, simulate
from twmr.scenario import Scenario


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


_P = scenarios.paper
_G = scenarios.paper_grab

EXPERIMENTS: list[Experiment] = [
    Experiment("pfc", "PFC (default)", "the proposed method, twmr's defaults", _P, _pfc()),
    Experiment(
        "cascade", "Cascade PI/PD", "the conventional method, Table II gains", _P, CascadeController
    ),
    Experiment(
        "pfc_printed",
        "PFC as printed",
        "n_h = 3, T_CLRT = 0.2 s, (32), (40), (45), RTOB every tick",
        _P,
        PfcController.paper,
        {"preset": "paper"},
    ),
    Experiment(
        "paper_40",
        "PFC, condition (40)",
        "item 6: the literal (40), a relay",
        _P,
        _pfc(constraint="paper_40"),
        {"constraint": "paper_40"},
    ),
    Experiment(
        "relay_51",
        "PFC, condition (51)",
        "item 6: the alternative (51), bang-bang",
        _P,
        _pfc(constraint="relay_51"),
        {"constraint": "relay_51"},
    ),
    Experiment(
        "no_preview",
        "PFC, no preview",
        "item 4: s[k] in place of s[k+h] as (32) prints",
        _P,
        _pfc(preview=False),
        {"preview": False},
    ),
    Experiment(
        "no_affine",
        "PFC, no E_M",
        "item 4: E_M left out of the prediction as in (32)",
        _P,
        _pfc(affine=False),
        {"affine": False},
    ),
    Experiment(
        "b3_paper",
        "PFC, B3 of (45)",
        "section III-E: B3 = -Ts m_n33 / den, no margin",
        _P,
        _pfc(b3="paper_45", b3_scale=1.0),
        {"b3": "paper_45", "b3_scale": 1.0},
    ),
    Experiment(
        "no_margin",
        "PFC, no B3 margin",
        "b3_scale = 1: the linearized B3 exactly",
        _P,
        _pfc(b3_scale=1.0),
        {"b3_scale": 1.0},
    ),
    Experiment(
        "n_h_3",
        "PFC, n_h = 3",
        "the printed number of coincidence points",
        _P,
        _pfc(n_h=3, t_clrt=0.2),
        {"n_h": 3, "t_clrt": 0.2},
    ),
    Experiment(
        "t_clrt_02",
        "PFC, T_CLRT = 0.2 s",
        "Table II's response time with n_h = 2",
        _P,
        _pfc(t_clrt=0.2),
        {"t_clrt": 0.2},
    ),
    Experiment(
        "floor",
        "PFC, points floored",
        "item 5: coincidence points floored",
        _P,
        _pfc(rounding="floor"),
        {"rounding": "floor"},
    ),
    Experiment(
        "independent",
        "PFC, independent model",
        "item 8: internal model not realigned",
        _P,
        _pfc(realign=False),
        {"realign": False},
    ),
    Experiment(
        "continuous",
        "PFC, RTOB into the model",
        "item 7, (43)-(44) read literally, every 10 ticks",
        _P,
        _pfc(load_estimation="continuous", load_update_period=10),
        {"load_estimation": "continuous", "load_update_period": 10},
    ),
    Experiment(
        "rtob_printed",
        "PFC, RTOB as printed",
        "(41)-(42) without the M' q' term",
        _P,
        _pfc(rtob_inertia_rate=False),
        {"rtob_inertia_rate": False},
    ),
    Experiment(
        "continuous_printed",
        "PFC, RTOB as printed into the model",
        "(41)-(44) as printed, every 10 ticks",
        _P,
        _pfc(load_estimation="continuous", load_update_period=10, rtob_inertia_rate=False),
        {"load_estimation": "continuous", "load_update_period": 10, "rtob_inertia_rate": False},
    ),
    Experiment(
        "no_estimation",
        "PFC, no load estimation",
        "load unknown and never estimated",
        _P,
        _pfc(load_estimation="off"),
        {"load_estimation": "off"},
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
    label = {"pfc": "PFC (proposed)", "cascade": "cascade PI/PD"}

    def pair() -> tuple[Any, Any]:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
        return fig, axes

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        paths.append(plotting.save(fig, out / name))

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

        fig, axes = pair()
        for ax, key, tag in zip(
            axes, ("cascade", "pfc"), ("(a) conventional", "(b) proposed"), strict=True
        ):
            plotting.plot_signal(ax, results[key], "pitch", command="theta_p command (49)")
            ax.set(xlabel="time (s)", title=f"Fig. 8 {tag}")
            ax.legend()
        axes[1].set_ylabel("")
        save(fig, "fig8_pitch.png")

        fig, axes = pair()
        for ax, key, tag in zip(
            axes, ("cascade", "pfc"), ("(a) conventional", "(b) proposed"), strict=True
        ):
            plotting.plot_signal(ax, results[key], "force")
            ax.set(xlabel="time (s)", title=f"Fig. 9 {tag}")
            ax.legend(loc="lower right", ncol=2)
        axes[1].set_ylabel("")
        save(fig, "fig9_force.png")

        r = results["relay_51"]
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
        green = plotting.CYCLE[0]
        plotting.plot_signal(axes[0], r, "position", color=green, label="d, condition (51)")
        axes[0].set(xlabel="time (s)", title="Fig. 10 (a) position, (51)")
        plotting.plot_signal(axes[1], r, "pitch", color=green, label="theta_p, (51)")
        axes[1].set(xlabel="time (s)", title="Fig. 10 (b) pitch, (51)")
        for ax in axes:
            ax.legend()
        save(fig, "fig10_relay51.png")

        r = results["pfc_printed"]
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
        purple = plotting.CYCLE[1]
        plotting.plot_signal(axes[0], r, "position", color=purple, label="d, PFC as printed")
        axes[0].set(xlabel="time (s)", title="PFC as printed: position")
        plotting.plot_signal(axes[1], r, "pitch", color=purple, command=False)
        fall = f" (falls at {r.fall_time:.2f} s)" if r.fallen else ""
        axes[1].set(xlabel="time (s)", title=f"PFC as printed: pitch{fall}")
        for ax in axes:
            ax.legend()
        save(fig, "pfc_as_printed.png")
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


MARKERS = {
    "metrics": ("<!-- metrics:begin -->", "<!-- metrics:end -->"),
    "analysis": ("<!-- analysis:begin -->", "<!-- analysis:end -->"),
}


def update_doc(path: str | Path, results: dict[str, SimResult]) -> None:
    """Rewrite the tables between the markers of a Markdown file (the docs'
    ``reproduction.md``) with the figures of ``results``."""
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    tables = {"metrics": metrics_table(results), "analysis": analysis_table()}
    for key, (begin, end) in MARKERS.items():
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        text = f"{head}{begin}\n{tables[key]}{end}{tail}"
    path.write_text(text, encoding="utf-8")


def doc_tables(path: str | Path) -> dict[str, str]:
    """The tables currently between the markers of ``path``."""
    text = Path(path).read_text(encoding="utf-8")
    out = {}
    for key, (begin, end) in MARKERS.items():
        out[key] = text.split(begin, 1)[1].split(end, 1)[0].lstrip("\n")
    return out
