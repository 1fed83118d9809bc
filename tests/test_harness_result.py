"""SimResult: metrics, export, plots, and save/load that round-trips exactly."""

import csv
import sys

import numpy as np
import pytest

import twmr
from twmr.exceptions import ConfigError, InputError
from twmr.result import COLUMNS


@pytest.fixture(scope="module")
def run():
    sc = twmr.Scenario(
        command=twmr.Samples.from_points([(0, 0), (0.5, 0), (2, 0.5)]),
        duration=2.5,
        events=[twmr.Push(time=1.0, force=20.0), twmr.LoadChange(time=2.0, mass=1.0)],
        name="short",
    )
    return twmr.simulate(sc, twmr.PfcController(n_h=2, t_clrt=0.4))


def test_repr_shows_the_headline_metrics(run):
    m = run.metrics()
    text = repr(run)
    assert text.startswith("SimResult(short, PfcController(n_h=2, t_clrt=0.4): 2500 ticks")
    assert f"rms error {m['rms_position_error']:.4f} m" in text
    assert run.controller_kind == "pfc" and run.controller_options == {"n_h": 2, "t_clrt": 0.4}
    assert run.version == twmr.__version__


def test_save_load_round_trips_exactly(run, tmp_path):
    path = run.save(tmp_path / "run.npz")
    back = twmr.SimResult.load(path)
    assert back == run
    for name in ("t", "state", "tau", "f_d", "estimates", "load_estimate"):
        assert getattr(back, name).tobytes() == getattr(run, name).tobytes()
    assert back.scenario == run.scenario
    assert repr(back.metrics()) == repr(run.metrics())  # fall_time NaN
    assert back.controller_model == run.controller_model
    # The stored scenario file reproduces the run bit for bit.
    again = twmr.simulate(
        back.scenario, twmr.PfcController(back.controller_model, **back.controller_options)
    )
    assert again == run
    changed = twmr.SimResult(**{**run.__dict__, "fallen": True})
    assert changed != run


def test_load_rejects_other_files(tmp_path):
    (tmp_path / "x.npz").write_text("not a zip", encoding="utf-8")
    with pytest.raises(ConfigError, match="x.npz: cannot read the result"):
        twmr.SimResult.load(tmp_path / "x.npz")
    np.savez(tmp_path / "y.npz", a=np.zeros(3))
    with pytest.raises(ConfigError, match="not a twmr result"):
        twmr.SimResult.load(tmp_path / "y.npz")
    with pytest.raises(ConfigError, match="cannot read the result"):
        twmr.SimResult.load(tmp_path / "missing.npz")


def test_csv_and_columns(run, tmp_path):
    cols = run.columns()
    assert list(cols) == [n for n, _ in COLUMNS]
    np.testing.assert_array_equal(cols["theta_p"], run.state[:, 2])
    np.testing.assert_array_equal(cols["d_cmd"], run.command[:, 0])
    path = run.to_csv(tmp_path / "run.csv")
    with path.open(encoding="utf-8") as f:
        rows = list(csv.reader(f))
    assert rows[0] == list(cols)
    table = np.array(rows[1:], dtype=float)
    for i, name in enumerate(cols):
        np.testing.assert_array_equal(table[:, i], cols[name])


def test_to_pandas(run, monkeypatch):
    pd = pytest.importorskip("pandas")
    df = run.to_pandas()
    assert isinstance(df, pd.DataFrame) and df.index.name == "t"
    assert list(df.columns) == [n for n, _ in COLUMNS[1:]]
    np.testing.assert_array_equal(df["d"].to_numpy(), run.state[:, 0])
    assert df.attrs["rms_position_error"] == run.metrics()["rms_position_error"]
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match="needs pandas.*pip install pandas"):
        run.to_pandas()


def test_plot(run, tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = run.plot(signals=("position", "pitch", "force", "load", "torque", "velocity"))
    assert len(fig.axes) == 6
    assert [a.get_ylabel() for a in fig.axes[:3]] == ["d (m)", "theta_p (deg)", "f_d (N)"]
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert {"d", "command", "push", "load change"} <= set(labels)
    p = twmr.plotting.save(fig, tmp_path / "run.png")
    assert p.stat().st_size > 10_000
    fig, ax = plt.subplots()
    assert run.plot(ax=ax, signals="error") is fig
    with pytest.raises(InputError, match="unknown signal 'speed'"):
        run.plot(signals=["speed"])
    with pytest.raises(InputError, match="2 signals but 1 axes"):
        run.plot(ax=[ax], signals=["position", "pitch"])
    plt.close("all")
