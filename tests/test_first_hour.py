"""What a new user meets in the first hour: the README's tour on the
core install, clear errors for common slips, and plots that say what happened."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import _docs
import matplotlib
import numpy as np
import pytest

import twmr
from twmr import cli, config, plotting
from twmr.exceptions import ConfigError, InputTypeError

matplotlib.use("Agg")
ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
# A robot other than the reference one, and a short scenario file.
LIGHT = twmr.RobotParams(body_mass=8.0, load_mass=1.0)
SHORT = """
name = "short"
duration = 0.3
[command]
kind = "hold"
"""


@pytest.mark.skipif(
    os.environ.get("TWMR_README_TOUR_RAN") == "1",
    reason="CI ran the tour already, on a fresh `pip install .` (scripts/readme_tour.py)",
)
def test_readme_tour_runs_on_the_core_install():
    # The tour in a fresh interpreter that can import only the standard library
    # and what twmr's non-optional requirements install: if the tour needed an
    # extra (as pandas once was), the blocked import fails the run.
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "readme_tour.py"), "--core-only"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert "README tour: ok" in out.stdout


def test_the_core_install_brings_what_the_readme_uses():
    # `twmr.sweep` returns a DataFrame and `twmr sweep` prints one: pandas must
    # be a requirement without an extra marker.
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import readme_tour
    finally:
        sys.path.pop(0)
    assert {"pandas", "numpy", "matplotlib", "tqdm", "twmr"} <= readme_tour.core_modules()


def test_twmr_sweep_runs_the_example(tmp_path, capsys):
    store = tmp_path / "s.csv"
    argv = ["sweep", str(ROOT / "examples" / "sweep.toml"), "--samples", "2"]
    argv += ["--workers", "1", "--quiet", "--store", str(store)]
    assert cli.main(argv) == 0
    assert "runs" in capsys.readouterr().out and store.exists()


def test_simulate_with_a_name_is_a_twmr_type_error():
    sc = twmr.Scenario(command=twmr.Hold(), params=LIGHT, duration=0.05)
    for call in (lambda: twmr.simulate(sc, "pfc"), lambda: twmr.simulate_batch([sc], "pfc")):
        with pytest.raises(InputTypeError, match="twmr controller") as e:
            call()
        # Still a TypeError for `except TypeError`, and a TwmrError.
        assert isinstance(e.value, TypeError) and isinstance(e.value, twmr.exceptions.TwmrError)


def test_version(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"twmr {twmr.__version__}"


def test_signals_without_plot_is_refused(tmp_path, capsys):
    f = tmp_path / "short.toml"
    f.write_text(SHORT, encoding="utf-8")
    assert cli.main(["simulate", str(f), "--signals", "pitch", "--quiet"]) == 2
    assert "--plot" in capsys.readouterr().err
    # With --plot it draws.
    png = tmp_path / "p.png"
    assert cli.main(["simulate", str(f), "--signals", "pitch", "--plot", str(png), "-q"]) == 0
    assert png.stat().st_size > 0


def test_fault_events_are_labelled_and_the_lowered_limit_is_drawn():
    events = [
        twmr.SensorFault(time=0.2, duration=0.01, fault="nan"),
        twmr.ActuatorLimit(time=0.3, duration=0.4, factor=0.5),
        twmr.Push(time=0.25, force=40.0, duration=0.1),
    ]
    sc = twmr.Scenario(command=twmr.Hold(), params=LIGHT, duration=1.0, events=events)
    r = twmr.simulate(sc, twmr.PfcController(LIGHT.replace(load_mass=0.0)))
    fig = plotting.plot(r, ["torque", "arm_torque"])
    texts = {t.get_text() for a in fig.axes for t in a.get_legend().get_texts()}
    assert {"sensor fault: nan", "actuator limit x0.5", "push"} <= texts
    assert "load change" not in texts
    # The drawn limit is the one the simulator enforces: every applied torque
    # lies within it, and during the ActuatorLimit it is half the motor's.
    lim = plotting.torque_limit(r, r.t)
    arm = plotting.torque_limit(r, r.t, arm=True)
    assert np.all(np.abs(r.tau[:, :2]) <= lim[:, None] + 1e-12)
    assert np.all(np.abs(r.tau[:, 2]) <= arm + 1e-12)
    inside = (r.t >= 0.3 + 1e-9) & (r.t < 0.7 - 1e-9)
    assert np.allclose(lim[inside], 0.5 * LIGHT.wheel_torque_limit)
    assert np.allclose(lim[r.t < 0.3 - 1e-9], LIGHT.wheel_torque_limit)
    line = next(ln for ln in fig.axes[0].get_lines() if ln.get_label() == "limit")
    assert np.allclose(line.get_ydata(), lim)
    matplotlib.pyplot.close(fig)


def test_sweep_plot_axes_have_units():
    import pandas as pd

    df = pd.DataFrame({"load_mass": [0.0, 4.0], "model_error": [0.0, 0.1], "success": [1.0, 0.0]})
    ax = twmr.batch.plot_success(df)
    assert ax.get_xlabel() == "load mass (kg)"
    assert "relative" in ax.get_ylabel()
    matplotlib.pyplot.close(ax.figure)


def test_events_after_the_end_warn():
    with pytest.warns(UserWarning, match="will not happen: LoadChange at 3 s"):
        twmr.Scenario(duration=2.0, events=[twmr.LoadChange(time=3.0, mass=0.0)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an event inside the run: no warning
        twmr.Scenario(duration=4.0, events=[twmr.LoadChange(time=3.0, mass=0.0)])


def test_two_load_changes_at_one_time_warn_and_the_last_applies():
    twice = [twmr.LoadChange(time=0.1, mass=0.5), twmr.LoadChange(time=0.1, mass=2.0)]
    with pytest.warns(UserWarning, match="given twice at 0.1 s"):
        sc = twmr.Scenario(command=twmr.Hold(), params=LIGHT, duration=0.3, events=twice)
    # As the warning says, the last one listed applies: the run is the one
    # with only the 2 kg event, tick for tick, and not the one with 0.5 kg.
    c = twmr.PfcController(LIGHT.replace(load_mass=0.0))
    both = twmr.simulate(sc, c)
    last = twmr.simulate(sc.replace(events=twice[1:]), c)
    first = twmr.simulate(sc.replace(events=twice[:1]), c)
    assert np.array_equal(both.state, last.state)
    assert not np.array_equal(both.state, first.state)


def test_a_load_given_twice_is_an_error():
    text = SHORT + "[robot]\nload_mass = 2.0\n[load]\nmass = 1.0\n"
    with pytest.raises(ConfigError, match="given twice"):
        config.loads(text, source="twice.toml")
    # One of them is fine.
    assert config.loads(SHORT + "[load]\nmass = 1.0\n").scenario.params.load_mass == 1.0


def test_bad_measurement_holds_then_zero_as_the_docs_say():
    # docs/reliability.md: the last good torque for 20 ticks, then zero, the
    # fault latched.
    text = " ".join((ROOT / "docs" / "reliability.md").read_text(encoding="utf-8").split())
    assert "for up to `fault_hold_ticks` ticks (default 20, i.e. 20 ms), then zero" in text
    plant = twmr.Plant(LIGHT)
    x, _ = plant.equilibrium()
    x = x.copy()
    x[6] = 0.3  # a pitch rate, so the balancing torque is not zero
    c = twmr.PfcController(LIGHT.replace(load_mass=0.0))
    c.reset(twmr.Hold(), x)
    good = c.tick(0.0, x)
    assert np.linalg.norm(good) > 0
    bad = np.full(8, math.nan)
    held = [c.tick((k + 1) * 1e-3, bad) for k in range(21)]
    for tau in held[:20]:
        assert np.array_equal(tau, good)
    assert np.array_equal(held[20], np.zeros(3))
    assert c.status["bad_measurement"]


def test_docs_model_reference_robot_matches_the_core():
    # docs/model.md section 4 quotes figures of the reference robot: they are
    # markers of studies/model.py (f_d^limit (37), a1 (25), b1 (26), the
    # balanced lean, the inertias), and must be what the core computes.
    page = _docs.markers.read(ROOT / "docs" / "model.md")
    fresh = _docs.study("model").values()
    quoted = {k.removeprefix("model."): v for k, v in page.items() if k != "model.parameters"}
    assert quoted == fresh
    assert fresh["f_limit"] == "500" and fresh["lean"] == "-18.7"
