"""The twmr command end to end in a subprocess: `reproduce` and `simulate`
write what they promise, their numbers are those of `simulate`, and user
mistakes are one line with exit status 2."""

import csv
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import twmr
from twmr import cli, config, plotting

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def twmr_cmd(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "twmr", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
    )


def png_size(path):
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    return struct.unpack(">II", data[16:24])


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    pytest.importorskip("matplotlib")
    out = tmp_path_factory.mktemp("results")
    done = twmr_cmd("reproduce", "--out", out, "--quiet")
    assert done.returncode == 0, done.stderr
    return out, done


def test_reproduce_writes_the_figures_at_their_size(reproduced):
    out, done = reproduced
    assert done.stderr == ""  # --quiet
    sizes = {
        "fig7_position.png": (880, 495),
        "fig8_pitch.png": (1210, 462),
        "fig9_force.png": (1210, 462),
        "fig10_relay51.png": (1210, 462),
        "pfc_as_printed.png": (1210, 462),
    }
    for name, size in sizes.items():
        assert png_size(out / name) == size, name
        assert (out / name).stat().st_size > 20_000, name
    listed = [Path(line).name for line in done.stdout.split()]
    assert listed == [*sizes, "metrics.csv", "summary.md"]


def test_reproduce_metrics_are_those_of_simulate(reproduced):
    out, _ = reproduced
    rows = {r["run"]: r for r in csv.DictReader((out / "metrics.csv").open(encoding="utf-8"))}
    # The reproduction's PFC is preset="ideal" (its figures do not move with
    # the robot-ready defaults), and the defaults' run is reported beside it.
    pfc = twmr.simulate(twmr.scenarios.paper(), twmr.PfcController(preset="ideal")).metrics()
    default = twmr.simulate(twmr.scenarios.paper(), twmr.PfcController()).metrics()
    cascade = twmr.simulate(twmr.scenarios.paper(), twmr.CascadeController()).metrics()
    for key, m in (("pfc", pfc), ("pfc_default", default), ("cascade", cascade)):
        for name, value in m.items():
            if name in rows[key]:
                got = float(rows[key][name])
                assert got == value or (np.isnan(got) and np.isnan(value)), (key, name)
    summary = (out / "summary.md").read_text(encoding="utf-8")
    rms = pfc["rms_position_error"]
    assert '| PFC (preset="ideal") | ' in summary and f"| {rms:.4f} |" in summary


def test_simulate_writes_plot_csv_and_npz(tmp_path):
    scenario = EXAMPLES / "push_and_drop.toml"
    done = twmr_cmd(
        "simulate",
        scenario,
        "--plot",
        tmp_path / "a.png",
        "--csv",
        tmp_path / "a.csv",
        "--npz",
        tmp_path / "a.npz",
        "--signals",
        "position,pitch,force,load",
    )
    assert done.returncode == 0, done.stderr
    expected = config.load(scenario).run()
    m = expected.metrics()
    assert f"RMS position error     {m['rms_position_error']:.4f} m" in done.stdout
    assert "push, drop the load, push" in done.stderr  # progress line (no --quiet)
    assert twmr.SimResult.load(tmp_path / "a.npz") == expected
    table = np.loadtxt(tmp_path / "a.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, 1], expected.state[:, 0])
    h = round((plotting.PANEL[1] * 4 + 0.6) * plotting.DPI)
    assert png_size(tmp_path / "a.png") == (round(plotting.PANEL[0] * plotting.DPI), h)


def test_simulate_controller_override(tmp_path):
    done = twmr_cmd("simulate", EXAMPLES / "waypoints.toml", "--controller", "cascade", "-q")
    assert done.returncode == 0 and done.stderr == ""
    assert "CascadeController()" in done.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["simulate", "nope.toml"],
            "twmr simulate: error: nope.toml: cannot read the scenario file",
        ),
        (["simulate"], "twmr simulate: error: the following arguments are required: SCENARIO.toml"),
        (
            ["simulate", "x.toml", "--controller", "pid"],
            "twmr simulate: error: argument --controller",
        ),
        (["simulate", EXAMPLES / "paper.toml", "--signals", "speed"], "unknown signal 'speed'"),
        (
            ["simulate", EXAMPLES / "paper.toml", "--plot", "/nonexistent/a.png"],
            "folder /nonexistent",
        ),
        (["reproduce", "--bogus"], "twmr: error: unrecognized arguments: --bogus"),
        (["fly"], "twmr: error: argument command: invalid choice: 'fly'"),
    ],
)
def test_user_mistakes_are_one_line_exit_2(args, message, capsys):
    # In process (fast); the subprocess test below checks the real command.
    assert cli.main([str(a) for a in args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_bad_scenario_field_is_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[command]\nkind = "trapezoid"\naccel = "fast"\n', encoding="utf-8")
    done = twmr_cmd("simulate", bad)
    assert done.returncode == 2
    assert done.stderr == (
        f'twmr simulate: error: {bad}: command.accel: expected a number, got a string ("fast")\n'
    )


def test_scripted_experiment_example_runs(tmp_path):
    pytest.importorskip("matplotlib")
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / "experiment.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "comparison.png").stat().st_size > 20_000
    assert twmr.SimResult.load(next(tmp_path.glob("pfc_*kg.npz"))).controller_kind == "pfc"
