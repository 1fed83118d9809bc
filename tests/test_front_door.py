"""What a new user meets first, each checked where it used to go wrong: the
example sweep on the plain install, Ctrl-C during a sweep, plots that tell
runs apart, one-line errors (a missing extra, a closed pipe, an unwritable
output folder), ``--set`` with did-you-mean, the help and example texts,
progress for long renders, and the vector environment's ``info`` and frames.
"""

from __future__ import annotations

import csv
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import matplotlib
import numpy as np
import pytest

import twmr
from twmr import cli
from twmr.exceptions import ConfigError

matplotlib.use("Agg")
ROOT = Path(__file__).resolve().parents[1]
SHORT = 'name = "short"\nduration = 0.3\n[command]\nkind = "hold"\n'


def _twmr(*args: str, cwd: Path, block_pyarrow: bool = False):
    """``twmr ARGS`` in a fresh interpreter; with ``block_pyarrow`` as the plain
    ``pip install .`` has it: pyarrow (the ``sweep`` extra) cannot be imported."""
    block = "sys.modules['pyarrow'] = None; " if block_pyarrow else ""
    code = f"import sys; {block}from twmr.cli import main; sys.exit(main({list(args)!r}))"
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def _rows(path: Path) -> int:
    with path.open(encoding="utf-8") as f:
        return sum(1 for _ in csv.DictReader(f))


def test_the_example_sweep_runs_without_pyarrow(tmp_path):
    # The example's store needs no extra; the sweep runs and writes it.
    shutil.copy(ROOT / "examples" / "sweep.toml", tmp_path / "sweep.toml")
    out = _twmr(
        "sweep", "sweep.toml", "--samples", "3", "--workers", "1", "--quiet",
        cwd=tmp_path, block_pyarrow=True,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    stores = list(tmp_path.glob("sweep-results.*"))
    assert [p.suffix for p in stores] == [".csv"] and _rows(stores[0]) == 3


def test_a_parquet_store_without_pyarrow_is_refused_before_any_run(tmp_path):
    text = (ROOT / "examples" / "sweep.toml").read_text(encoding="utf-8")
    text = re.sub(r'store = "[^"]*"', 'store = "runs.parquet"', text)
    (tmp_path / "sweep.toml").write_text(text, encoding="utf-8")
    t0 = time.monotonic()
    out = _twmr("sweep", "sweep.toml", "--quiet", cwd=tmp_path, block_pyarrow=True)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert out.stderr.count("\n") == 1, out.stderr
    assert "sweep.toml: sweep.store:" in out.stderr and "runs.parquet" in out.stderr
    assert "pyarrow" in out.stderr and ".csv" in out.stderr
    assert not (tmp_path / "runs.parquet").exists()
    assert time.monotonic() - t0 < 30  # 10,000 runs would take minutes
    # The same for --store.
    out = _twmr("sweep", "sweep.toml", "--store", "x.parquet", cwd=tmp_path, block_pyarrow=True)
    assert out.returncode == 2 and out.stderr.startswith("twmr sweep: error: --store: x.parquet")


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_ctrl_c_stops_a_sweep_within_two_seconds_and_keeps_the_finished_runs(tmp_path):
    store = tmp_path / "runs.csv"
    cmd = [sys.executable, "-m", "twmr", "sweep", str(ROOT / "examples" / "sweep.toml")]
    cmd += ["--store", str(store), "--workers", "2", "--samples", "5000", "--quiet"]
    # Its own process group, as a terminal's Ctrl-C reaches every process.
    p = subprocess.Popen(
        cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    deadline = time.monotonic() + 120
    while not store.exists() and time.monotonic() < deadline:
        time.sleep(0.2)  # the store is written every 2 s while runs complete
    assert store.exists(), "no run finished"
    os.killpg(p.pid, signal.SIGINT)
    t0 = time.monotonic()
    try:
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    took = time.monotonic() - t0
    assert took < 2.0, f"{took:.1f} s after Ctrl-C"
    assert p.returncode == 130
    assert b"Traceback" not in err and b"interrupted" in err
    kept = _rows(store)
    assert 0 < kept < 5000
    # No worker is left running.
    time.sleep(0.5)
    ps = subprocess.run(["ps", "-o", "pid=", "--ppid", str(p.pid)], capture_output=True, text=True)
    assert ps.stdout.strip() == ""


def _runs():
    sc = twmr.Scenario(command=twmr.Step(start=0.2, distance=0.2), duration=1.0)
    return [twmr.simulate(sc, twmr.PfcController(t_clrt=t)) for t in (0.4, 0.6)]


def test_plots_tell_runs_of_one_kind_apart_and_keep_legends_off_the_data():
    import matplotlib.pyplot as plt

    runs = _runs()
    fig = twmr.plotting.plot(runs, ["position", "pitch"])
    fig.canvas.draw()
    for ax in fig.axes:
        legend = ax.get_legend()
        texts = [t.get_text() for t in legend.get_texts()]
        mine = [t for t in texts if t.startswith("PfcController") and "command" not in t]
        assert len(set(mine)) == 2, texts  # one label per run, told apart
        # The legend lies outside the axes' data area.
        box, area = legend.get_window_extent(), ax.get_window_extent()
        assert box.x0 >= area.x1 - 1 or box.y0 >= area.y1 - 1, (box, area)
    colors = [line.get_color() for line in fig.axes[0].get_lines()[:3:2]]
    assert len(set(colors)) == 2
    plt.close(fig)
    assert twmr.plotting.labels_of(runs) == [r.controller for r in runs]
    # Runs of one kind on different scenarios are named by their scenarios.
    other = twmr.simulate(runs[0].scenario.replace(name="other"), twmr.PfcController())
    assert twmr.plotting.labels_of([runs[0], other])[1] == "pfc, other"


def test_a_parquet_log_without_pyarrow_is_one_line_naming_the_file(tmp_path):
    log = tmp_path / "run.parquet"
    log.write_bytes(b"PAR1")
    out = _twmr("replay", str(log), "--controller", "pfc", cwd=tmp_path, block_pyarrow=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert f"{log}: Parquet logs need pyarrow" in out.stderr
    # Writing one is refused before the run.
    (tmp_path / "s.toml").write_text(SHORT, encoding="utf-8")
    out = _twmr("simulate", "s.toml", "--log", "l.parquet", cwd=tmp_path, block_pyarrow=True)
    assert out.returncode == 2 and "--log l.parquet" in out.stderr
    assert "RMS" not in out.stdout


def test_a_closed_pipe_is_not_a_traceback():
    # `twmr params | head`: the reader is gone before twmr writes.
    p = subprocess.Popen(
        [sys.executable, "-m", "twmr", "params"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()
    err = p.stderr.read()
    p.wait(timeout=120)
    assert err == b"" and p.returncode == 141


def test_reproduce_checks_its_output_folder_before_running(tmp_path, monkeypatch, capsys):
    from twmr import reproduce

    def ran(**_):
        raise AssertionError("the experiments ran before the folder was checked")

    monkeypatch.setattr(reproduce, "run", ran)
    blocker = tmp_path / "a_file"
    blocker.write_text("x", encoding="utf-8")
    assert cli.main(["reproduce", "--out", str(blocker / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{blocker / 'out'}: cannot write the figures and tables there" in err
    assert cli.main(["reproduce", "--out", str(blocker), "--quiet"]) == 2
    assert "it is a file" in capsys.readouterr().err


def test_simulate_set_changes_an_option_and_suggests_a_name(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text(SHORT + "[pfc]\nn_h = 2\n", encoding="utf-8")
    assert cli.main(["simulate", str(f), "--set", "t_clrt=0.6", "--set", "preview=false"]) == 0
    out = capsys.readouterr().out
    assert "PfcController(n_h=2, t_clrt=0.6, preview=False)" in out
    assert cli.main(["simulate", str(f), "--set", "t_clrtt=0.6"]) == 2
    err = capsys.readouterr().err
    assert "--set t_clrtt=0.6: unknown PfcController option `t_clrtt`" in err
    assert "(did you mean `t_clrt`?)" in err
    assert cli.main(["simulate", str(f), "--set", "preset=ofset_free"]) == 2
    assert "(did you mean `offset_free`?)" in capsys.readouterr().err
    assert cli.main(["simulate", str(f), "--set", "t_clrt"]) == 2
    assert "--set t_clrt: expected KEY=VALUE" in capsys.readouterr().err
    # The same suggestion everywhere a name is read: Python, scenario files.
    with pytest.raises(ConfigError, match=r"did you mean `n_h`"):
        twmr.PfcController(n_hh=2)
    with pytest.raises(ConfigError, match=r"pfc\.t_clrtt: .*did you mean `t_clrt`"):
        twmr.config.loads("[pfc]\nt_clrtt = 0.6\n")


def test_the_help_and_example_texts_are_current():
    # Every preset is in the preset option's help, as the core lists it.
    for kind in twmr.kinds.NAMES:
        rows = {r[0]: r for r in twmr._core.option_schema(kind)}
        if "preset" in rows:
            for name in rows["preset"][5]:
                assert f'"{name}"' in rows["preset"][4], (kind, name)
    # examples/step.toml says what it runs.
    step = (ROOT / "examples" / "step.toml").read_text(encoding="utf-8")
    f = twmr.config.load(ROOT / "examples" / "step.toml")
    assert f.scenario.command.distance == 0.1 and f.scenario.name == "10 cm step"
    assert step.startswith("# A 10 cm step") and "falls on steps" not in step
    # The docs install from the repository, and call nothing an open issue.
    assert 'pip install "twmr[' not in (ROOT / "docs" / "envs.md").read_text(encoding="utf-8")
    assert "open issue" not in (ROOT / "docs" / "sensing.md").read_text(encoding="utf-8")


def test_no_product_file_speaks_of_numbered_issues():
    files = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    pattern = re.compile(r"\bissues?[ _]?#?\d+", re.I)
    found = []
    for name in files:
        path = ROOT / name
        if path.suffix in (".png", ".npz", ".lock", ".a") or not path.is_file():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        found += [f"{name}: {m.group(0)}" for m in pattern.finditer(text)]
    assert found == []


def test_a_long_render_shows_its_progress(tmp_path, capsys):
    r = _runs()[0]
    out = twmr.animation.animate(r, tmp_path / "a.gif", max_frames=5, progress=True)
    assert out.stat().st_size > 0
    err = capsys.readouterr().err
    assert "drawing a.gif" in err and "5/5" in err
    twmr.animation.animate(r, tmp_path / "b.gif", max_frames=5)
    assert capsys.readouterr().err == ""


def test_the_vector_env_reports_info_and_draws_every_robot():
    pytest.importorskip("gymnasium")
    from twmr.envs.core import TwmrVectorEnv

    env = TwmrVectorEnv(3, "load_unknown", render_mode="rgb_array")
    _, info = env.reset(seed=1)
    assert info["load_mass"].shape == (3,) and info["_load_mass"].all()
    assert len(set(info["load_mass"].tolist())) == 3  # drawn per robot
    _, _, _, _, info = env.step(np.zeros((3, 3), dtype=np.float32))
    np.testing.assert_allclose(info["t"], 0.01)
    frames = env.render()
    assert frames is not None and len(frames) == 3
    assert all(f.dtype == np.uint8 and f.ndim == 3 for f in frames)
    assert not np.array_equal(frames[0], frames[1])
    two = TwmrVectorEnv(3, "balance", render_mode="rgb_array", render_envs=2)
    two.reset(seed=0)
    assert len(two.render() or ()) == 2
