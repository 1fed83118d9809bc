"""Batch simulation and sweeps: same results whatever runs them."""

import numpy as np
import pandas as pd
import pytest

import twmr
from twmr.batch import Choice, SerialExecutor, Uniform, points, sweep
from twmr.exceptions import ConfigError


def short(load: float) -> twmr.Scenario:
    return twmr.scenarios.paper(hold=0.5, load_mass=load).replace(duration=2.0)


def test_batch_equals_one_by_one_for_any_thread_count():
    scs = [short(m) for m in (0.0, 1.5, 3.0, 4.5)]
    ctrls = [
        twmr.PfcController(),
        twmr.CascadeController(),
        twmr.PfcController(n_h=1, n_b=2),
        twmr.PfcController(),
    ]
    ref = [twmr.simulate(s, c) for s, c in zip(scs, ctrls, strict=True)]
    for threads in (1, 2, 3):
        out = twmr.simulate_batch(scs, ctrls, threads=threads)
        for a, b in zip(out, ref, strict=True):
            assert a.state.tobytes() == b.state.tobytes()
            assert a.tau.tobytes() == b.tau.tobytes()
    one = twmr.simulate_batch(scs[:2], twmr.PfcController())
    assert one[1].state.tobytes() == twmr.simulate(scs[1], twmr.PfcController()).state.tobytes()
    with pytest.raises(ValueError, match="controllers"):
        twmr._core.simulate_batch([s.to_dict() for s in scs], ctrls[:2], None)


def test_points_grid_and_random():
    grid = points({"load_mass": [0, 1], "controller": ["pfc", "cascade"], "hold": 0.5})
    assert len(grid) == 4 and grid[0] == {"load_mass": 0, "controller": "pfc", "hold": 0.5}
    a = points({"load_mass": Uniform(0, 5), "controller": Choice(("pfc", "cascade"))}, samples=5)
    b = points({"load_mass": Uniform(0, 5), "controller": Choice(("pfc", "cascade"))}, samples=5)
    assert a == b and len({p["load_mass"] for p in a}) == 5
    with pytest.raises(ConfigError, match="samples"):
        points({"load_mass": Uniform(0, 5)})


def small_run(point, seed):
    # A cheap run for executor tests: a short simulation, so any difference
    # between executors would show in the numbers.
    r = twmr.simulate(short(point["load_mass"]), twmr.PfcController(n_h=point["n_h"], n_b=2))
    rng = np.random.default_rng(seed)
    return {"final": r.metrics()["final_position_error"], "noise": float(rng.normal())}


SPACE = {"load_mass": [0.0, 2.0, 4.0], "n_h": [1, 2]}


def test_sweep_is_the_same_serially_in_processes_and_on_dask(tmp_path):
    serial = sweep(SPACE, run=small_run, executor=SerialExecutor(), progress=False)
    assert list(serial["index"]) == list(range(6))
    procs = sweep(SPACE, run=small_run, progress=False)  # default: local processes
    pd.testing.assert_frame_equal(serial, procs)
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = sweep(SPACE, run=small_run, executor=client.get_executor(), progress=False)
    pd.testing.assert_frame_equal(serial, on_dask)


def test_interrupted_sweep_resumes(tmp_path):
    full = sweep(SPACE, run=small_run, executor=SerialExecutor(), progress=False)
    store = tmp_path / "sweep.csv"
    full.iloc[:4].to_csv(store, index=False)  # as if stopped after 4 runs
    calls = []

    def counting(point, seed):
        calls.append(point)
        return small_run(point, seed)

    resumed = sweep(SPACE, run=counting, executor=SerialExecutor(), store=store, progress=False)
    assert len(calls) == 2
    pd.testing.assert_frame_equal(resumed, full, check_dtype=False)
    pd.testing.assert_frame_equal(pd.read_csv(store), full, check_dtype=False)
    with pytest.raises(ConfigError, match="different sweep"):
        sweep(SPACE, run=small_run, executor=SerialExecutor(), store=store, seed=1, progress=False)


def test_default_run_on_the_paper_scenario():
    df = sweep(
        {"load_mass": [3.0], "controller": ["pfc", "cascade"]},
        executor=SerialExecutor(),
        progress=False,
    )
    assert list(df["success"]) == [1.0, 0.0]
    assert df.loc[0, "rms_position_error"] < 0.05 < df.loc[1, "rms_position_error"]


def test_sweep_command_end_to_end(tmp_path):
    import subprocess
    import sys

    sweep_file = tmp_path / "s.toml"
    sweep_file.write_text(
        '[sweep]\nsamples = 4\nseed = 3\nstore = "out.csv"\n'
        "[space]\nload_mass = {uniform = [0.0, 5.0]}\nmodel_error = {uniform = [0.0, 0.1]}\n",
        encoding="utf-8",
    )
    cmd = [
        sys.executable,
        "-m",
        "twmr",
        "sweep",
        str(sweep_file),
        "--plot",
        str(tmp_path / "s.png"),
        "--workers",
        "2",
        "-q",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    table = pd.read_csv(tmp_path / "out.csv")
    assert len(table) == 4 and set(table["index"]) == {0, 1, 2, 3}
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "out.csv"), table)
    sweep_file.write_text("[space]\nload_mass = {uniform = [0.0]}\n", encoding="utf-8")
    bad = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "space.load_mass" in bad.stderr and "Traceback" not in bad.stderr
