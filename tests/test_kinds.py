"""Every controller kind everywhere, from the one registry (twmr.kinds), and
the scenario's robot as the belief of a controller given no model."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import twmr
from twmr import config, kinds
from twmr.batch import SerialExecutor, load_sweep
from twmr.exceptions import ConfigError

# A robot other than the reference: heavier, taller, other wheels (its
# inertias plausible: the triangle inequality holds for body, arm and wheel).
OTHER = dict(
    body_mass=25.0,
    body_com_height=0.32,
    body_inertia=(1.1, 1.0, 0.3),
    wheel_radius=0.12,
    wheel_mass=1.5,
    wheel_spin_inertia=0.0108,
    wheel_diametral_inertia=0.0054,
    wheel_torque_limit=3.0,
)


def _file(kind: str, *, duration: float = 0.4, robot: bool = True) -> str:
    rob = "".join(f"{k} = {list(v) if isinstance(v, tuple) else v}\n" for k, v in OTHER.items())
    return (
        f'name = "kinds"\nduration = {duration}\ncontroller = "{kind}"\n'
        + (f"[robot]\n{rob}" if robot else "")
        + '[load]\nmass = 1.0\n[command]\nkind = "step"\nstart = 0.1\ndistance = 0.05\n'
    )


def test_the_registry_names_every_kind_once():
    assert kinds.NAMES == ("pfc", "cascade", "lqr", "mpc")
    assert config.CONTROLLERS == kinds.NAMES
    assert twmr.plotting.COLORS.keys() == set(kinds.NAMES)
    assert len(set(twmr.plotting.COLORS.values())) == len(kinds.NAMES)
    for k in kinds.KINDS.values():
        assert k.cls()._kind == k.name
    with pytest.raises(ConfigError, match="expected one of pfc, cascade, lqr, mpc"):
        kinds.get("pid")


@pytest.mark.parametrize("kind", kinds.NAMES)
def test_every_kind_runs_from_a_file_and_saves_and_loads(tmp_path, kind):
    spec = config.loads(_file(kind))
    c = spec.make_controller()
    assert isinstance(c, kinds.KINDS[kind].cls)
    r = spec.run()
    assert r.controller_kind == kind and not r.fallen
    back = twmr.SimResult.load(r.save(tmp_path / f"{kind}.npz"))
    assert back == r
    # The stored scenario file names the kind and runs it again, identically.
    again = config.loads(back.scenario.to_toml())
    assert again.scenario == spec.scenario


@pytest.mark.parametrize("kind", ["lqr", "mpc"])
def test_options_tables_of_the_baselines_are_checked(kind):
    good = "q_position = 500.0\n" if kind == "lqr" else "horizon = 6\n"
    spec = config.loads(_file(kind) + f"[{kind}]\n{good}")
    assert spec.options[kind]
    with pytest.raises(ConfigError, match="q_postion"):
        config.loads(_file(kind) + f"[{kind}]\nq_postion = 1.0\n")


@pytest.mark.parametrize("kind", ["lqr", "mpc"])
def test_cli_runs_every_kind(tmp_path, kind):
    f = tmp_path / "k.toml"
    f.write_text(_file("pfc"), encoding="utf-8")
    out = subprocess.run(
        [sys.executable, "-m", "twmr", "simulate", str(f), "--controller", kind, "-q"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    assert ("Lqr" if kind == "lqr" else "Mpc") + "Controller" in out.stdout


def test_python_and_the_cli_agree_on_another_robot(tmp_path):
    # A controller given no model believes the scenario's robot without its
    # load in simulate(), as the file's controller believes the file's robot:
    # the same scenario gives the same run, bit for bit, from Python and from
    # the CLI. On the 25 kg robot the reference belief would be a different
    # controller altogether.
    f = tmp_path / "other.toml"
    f.write_text(_file("pfc", duration=1.0), encoding="utf-8")
    spec = config.load(f)
    py = twmr.simulate(spec.scenario, twmr.PfcController())
    npz = tmp_path / "cli.npz"
    out = subprocess.run(
        [sys.executable, "-m", "twmr", "simulate", str(f), "--npz", str(npz), "-q"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    cli = twmr.SimResult.load(npz)
    for name in ("state", "tau", "tau_command", "load_estimate"):
        np.testing.assert_array_equal(getattr(py, name), getattr(cli, name))
    assert py.controller_model == spec.scenario.params.replace(load_mass=0.0)
    assert "model=RobotParams(load_mass=0.0, wheel_radius=0.12" in py.controller
    # Believing the reference robot instead is a different run.
    ref = twmr.simulate(spec.scenario, twmr.PfcController(twmr.RobotParams(load_mass=0.0)))
    assert not np.array_equal(ref.tau, py.tau)


def test_an_explicit_model_is_kept():
    sc = twmr.Scenario(
        command=twmr.Hold(), params=twmr.RobotParams(**OTHER, load_mass=0.5), duration=0.2
    )
    model = twmr.RobotParams(load_mass=0.0)
    r = twmr.simulate(sc, twmr.CascadeController(model))
    assert r.controller_model == model and "model=" not in r.controller
    batch = twmr.simulate_batch([sc], twmr.CascadeController(), threads=1)
    assert batch[0].controller_model == sc.params.replace(load_mass=0.0)


def test_sweeps_over_kinds_and_robot_parameters(tmp_path, monkeypatch):
    # The baselines and a robot field in [space], a fixed [robot] table: each
    # run's true robot is the one its row asks for.
    f = tmp_path / "s.toml"
    f.write_text(
        '[space]\ncontroller = ["lqr", "mpc"]\nbody_mass = [8.0, 12.0]\nduration = 2.0\n'
        "[robot]\nwheel_torque_limit = 2.0\n",
        encoding="utf-8",
    )
    space, _ = load_sweep(f)
    assert space["wheel_torque_limit"] == 2.0
    seen = []
    real = twmr.simulate

    def spy(sc, c):
        seen.append((sc.params.body_mass, sc.params.wheel_torque_limit, c._kind, sc.duration))
        return real(sc, c)

    monkeypatch.setattr(twmr, "simulate", spy)
    df = twmr.sweep(space, executor=SerialExecutor(), progress=False)
    assert sorted(seen) == [
        (8.0, 2.0, "lqr", 2.0),
        (8.0, 2.0, "mpc", 2.0),
        (12.0, 2.0, "lqr", 2.0),
        (12.0, 2.0, "mpc", 2.0),
    ]
    assert sorted(df["controller"]) == ["lqr", "lqr", "mpc", "mpc"]
    assert (df["fallen"] == 0).all()
    bad = tmp_path / "bad.toml"
    bad.write_text("[space]\nload_mass = [1.0]\n[robot]\nbody_mas = 3.0\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="robot.body_mas"):
        load_sweep(bad)
