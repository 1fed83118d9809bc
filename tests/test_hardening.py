"""Adversarial inputs: nothing aborts, hangs or silently mis-simulates.

Each test is a reproducer that once killed the interpreter, never returned,
or returned wrong numbers without a word; now each raises a
``twmr.exceptions`` error that names the field and the limit, or is handled.
The hypothesis properties at the end run random sizes and steps within a
bounded budget (``TWMR_HARDENING_EXAMPLES`` raises the count for a long run).
"""

from __future__ import annotations

import functools
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import twmr
from twmr.exceptions import ConfigError, InputError, InputTypeError, ParameterError

EXAMPLES = int(os.environ.get("TWMR_HARDENING_EXAMPLES", "40"))


def _examples(*checks: HealthCheck) -> settings:
    """The property tests' settings: ``EXAMPLES`` examples, no deadline, the
    health ``checks`` suppressed."""
    return settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(checks))


# Limits of twmr_core::sim (MAX_TICKS, MAX_SUBSTEPS, MAX_PHYSICS_STEPS).
MAX_TICKS, MAX_SUBSTEPS, MAX_STEPS = 10_000_000, 10_000, 1_000_000_000


def short(**kw):
    return twmr.Scenario(command=twmr.Hold(), **{"duration": 0.05, **kw})


# ---------------------------------------------------------------- critical


@pytest.mark.parametrize("duration", [1e7, 1e300])
def test_huge_duration_is_refused_before_allocating(duration):
    # 1e7 s at 1 kHz is 1e10 ticks (80 GB of state log alone): it used to
    # abort the process; 1e300 overflowed the capacity (PanicException).
    with pytest.raises(InputError, match=r"`duration`.*controller ticks.*MAX_TICKS"):
        twmr.simulate(short(duration=duration))


def test_tiny_controller_period_is_refused():
    # ts = physics_dt = 1e-9 s over 21 s: 2.1e10 ticks.
    sc = twmr.scenarios.paper().replace(physics_dt=1e-9)
    with pytest.raises(InputError, match="controller ticks"):
        twmr.simulate(sc, twmr.CascadeController(ts=1e-9))


def test_tiny_physics_step_is_refused_at_once():
    # 1e-3 / 1e-300 substeps per tick used to loop "forever" (usize::MAX
    # substeps); the ratio is now checked against MAX_SUBSTEPS first.
    start = time.perf_counter()
    with pytest.raises(InputError, match=r"physics_dt.*substeps.*MAX_SUBSTEPS"):
        twmr.simulate(short(duration=0.001, physics_dt=1e-300))
    assert time.perf_counter() - start < 5.0


def test_too_many_physics_steps_are_refused():
    # Within the tick limit (1e6 ticks) and the substep limit (1e4) but 1e10
    # physics steps in all.
    with pytest.raises(InputError, match=r"physics steps.*MAX_PHYSICS_STEPS"):
        twmr.simulate(short(duration=1000.0, physics_dt=1e-7))


@pytest.mark.parametrize("n", [10**10, 2**61, 2**64 - 1])
def test_rollout_sizes_are_checked(n):
    # (n + 1) * 8 wrapped around for 2**61 and 2**64 - 1 in release builds.
    plant = twmr.Plant(twmr.RobotParams())
    x, tau = plant.equilibrium()
    with pytest.raises(InputError, match=r"n_steps.*rollout steps"):
        plant.rollout(x, tau, 1e-3, n)


def test_batch_total_is_bounded():
    # Each run is allowed (5e6 ticks) but the batch holds all logs at once.
    scs = [short(duration=5000.0, physics_dt=1e-3)] * 5
    with pytest.raises(InputError, match="MAX_BATCH_TICKS"):
        twmr.simulate_batch(scs, twmr.CascadeController(), threads=1)


def test_scenario_file_with_tiny_step_fails_in_the_cli(tmp_path):
    f = tmp_path / "tiny.toml"
    f.write_text(
        'duration = 0.001\n[command]\nkind = "hold"\n[simulation]\nphysics_dt = 1e-300\n',
        encoding="utf-8",
    )
    out = subprocess.run(
        [sys.executable, "-m", "twmr", "simulate", str(f), "-q"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2, out.stderr
    assert str(f) in out.stderr and "MAX_SUBSTEPS" in out.stderr


def test_ctrl_c_interrupts_a_long_run():
    # A 3-hour run at 1 kHz (1e7 ticks, allowed) takes minutes; SIGINT must
    # stop it within a fraction of a second of the interrupt check (every
    # 4096 ticks in the loop, every 20 ms in the binding).
    code = textwrap.dedent(
        """
        import sys, twmr
        sc = twmr.Scenario(command=twmr.Hold(), duration=9999.0, physics_dt=1e-3)
        print("start", flush=True)
        try:
            twmr.simulate(sc, twmr.CascadeController())
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            sys.exit(7)
        """
    )
    p = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, stderr=subprocess.PIPE
    )
    assert p.stdout is not None
    assert p.stdout.readline().strip() == "start"
    time.sleep(1.0)
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    rc = p.wait(timeout=30)
    latency = time.perf_counter() - sent
    assert rc == 7, p.stderr.read() if p.stderr else ""
    assert latency < 10.0


# ------------------------------------------------------- true motor limits


def test_the_true_robots_motor_limits_always_apply():
    # The robot's motors give at most 0.3 / 0.5 N m; the controller believes
    # the reference robot (1.25 / 2.0 N m). Before, the plant took whatever
    # the controller commanded and the weak robot "balanced".
    weak = twmr.RobotParams(wheel_torque_limit=0.3, arm_torque_limit=0.5)
    sc = twmr.scenarios.paper().replace(params=weak, duration=1.5)
    r = twmr.simulate(sc, twmr.PfcController(twmr.RobotParams(load_mass=0.0)))
    applied, commanded = np.abs(r.tau), np.abs(r.tau_command)
    assert np.all(applied[:, :2] <= 0.3) and np.all(applied[:, 2] <= 0.5)
    # The controller did ask for more, and got the clamp of what it asked.
    assert commanded[:, :2].max() > 0.3
    np.testing.assert_array_equal(
        r.tau, np.clip(r.tau_command, [-0.3, -0.3, -0.5], [0.3, 0.3, 0.5])
    )


def test_limits_equal_to_the_models_change_nothing():
    # A controller never exceeds its own model's limits, so with the same
    # limits the clamp is the identity: applied == commanded, bit for bit.
    r = twmr.simulate(twmr.scenarios.paper().replace(duration=3.0))
    np.testing.assert_array_equal(r.tau, r.tau_command)


def test_actuator_limit_event_clamps_the_true_limits():
    sc = twmr.scenarios.paper().replace(
        duration=2.0, events=(twmr.ActuatorLimit(time=1.0, duration=0.5, factor=0.2),)
    )
    r = twmr.simulate(sc)
    window = (r.t >= 1.0) & (r.t < 1.5)
    assert np.all(np.abs(r.tau[window, :2]) <= 0.2 * 1.25)
    assert np.all(np.abs(r.tau[window, 2]) <= 0.2 * 2.0)


# ---------------------------------------------------------------- save/load


def test_unicode_names_and_numpy_options_round_trip(tmp_path):
    sc = short(name='robot 🤖 "q" \\ \t end')
    c = twmr.PfcController(t_clrt=np.float64(0.4), n_h=np.int64(2))
    assert repr(c) == "PfcController(t_clrt=0.4, n_h=2)"
    r = twmr.simulate(sc, c)
    back = twmr.SimResult.load(r.save(tmp_path / "r.npz"))
    assert back == r and back.scenario.name == sc.name
    assert "np.float64" not in back.scenario.to_toml()


def test_sequence_options_come_back_equal(tmp_path):
    # Tuples used to come back as lists (from JSON), so loaded != saved.
    c = twmr.PfcController(output_weights=[1.0, 0.5])
    assert c.options["output_weights"] == (1.0, 0.5)
    r = twmr.simulate(short(), c)
    assert twmr.SimResult.load(r.save(tmp_path / "r.npz")) == r


def test_sensor_fault_bias_only_for_gyro_bias():
    # The bias of a non-gyro fault was silently dropped on save.
    with pytest.raises(InputError, match="only for fault='gyro_bias'"):
        twmr.SensorFault(time=0.1, duration=0.1, fault="freeze", bias=0.5)
    with pytest.raises(InputError, match="fault"):
        twmr.SensorFault(time=0.1, duration=0.1, fault="bogus")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="time"):
        twmr.SensorFault(time=-1, duration=0.1)
    with pytest.raises(InputError, match="duration"):
        twmr.SensorFault(time=0, duration=float("nan"))
    with pytest.raises(InputError, match=r"factor.*\[0, 1\]"):
        twmr.ActuatorLimit(time=0, duration=1, factor=5)


def _saved(tmp_path):
    return twmr.simulate(short()).save(tmp_path / "ok.npz")


def _rewrite(src, dst, change):
    """Copy the npz ``src`` to ``dst`` with members changed by ``change``
    (a dict name -> bytes, or None to drop)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        members = {n: zin.read(n) for n in zin.namelist()}
        members.update(change)
        for n, data in members.items():
            if data is not None:
                zout.writestr(n, data)
    return dst


def _npy(a):
    import io

    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    return buf.getvalue()


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"meta.npy": _npy(np.array("{not json"))}, "not valid JSON"),
        ({"meta.npy": _npy(np.array("[" * 100000 + "]" * 100000))}, "JSON|table"),
        ({"meta.npy": _npy(np.array(json.dumps({"format": 2})))}, "missing or of the wrong"),
        ({"meta.npy": _npy(np.array(json.dumps([1, 2])))}, "not a table"),
        ({"meta.npy": _npy(np.arange(3.0))}, "no metadata"),
        ({"t.npy": None}, "differ"),
        ({"extra.npy": _npy(np.zeros(2))}, "differ"),
        ({"notes.txt": b"hi"}, "not a twmr result"),
        ({"state.npy": _npy(np.zeros((3, 8)))}, "shape"),
        ({"tau.npy": _npy(np.zeros((41, 3), dtype=np.float32))}, "dtype"),
        ({"f_d.npy": b"\x93NUMPY garbage"}, "corrupt|valid"),
    ],
)
def test_crafted_results_raise_config_error_only(tmp_path, change, match):
    bad = _rewrite(_saved(tmp_path), tmp_path / "bad.npz", change)
    with pytest.raises(ConfigError, match=match):
        twmr.SimResult.load(bad)


def test_not_an_npz_and_a_decompression_bomb(tmp_path, monkeypatch):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"PK\x03\x04 not really")
    with pytest.raises(ConfigError, match="not an npz"):
        twmr.SimResult.load(junk)
    # Members that declare more bytes than the cap are refused before any
    # decompression (the cap is lowered here to keep the test small: 4 MB of
    # zeros compress to a few kB).
    monkeypatch.setattr(twmr.result_io, "MAX_LOAD_BYTES", 10**6)
    bomb = _rewrite(_saved(tmp_path), tmp_path / "bomb.npz", {"f_d.npy": b"\0" * (4 * 10**6)})
    assert bomb.stat().st_size < 10**5
    with pytest.raises(ConfigError, match="MAX_LOAD_BYTES"):
        twmr.SimResult.load(bomb)


# ---------------------------------------------------------------- CSV


@pytest.mark.parametrize(
    "text",
    [
        "\ufeff0,0\n1,0.5\n2,1\n",  # a byte-order mark (spreadsheet export)
        "0,0  # start\n1,0.5\n2,1\n",  # an inline comment on the first row
        "# header comment\n\ufefft,d\n0,0\n1,0.5\n2,1\n".replace("\ufeff", ""),
    ],
)
def test_csv_keeps_the_first_sample(tmp_path, text):
    f = tmp_path / "c.csv"
    f.write_text(text, encoding="utf-8")
    s = twmr.Samples.from_csv(f)
    assert s.t == (0.0, 1.0, 2.0) and s.d == (0.0, 0.5, 1.0)


def test_csv_partly_numeric_first_row_is_an_error(tmp_path):
    # Taken as a header before, silently dropping a sample with a typo.
    f = tmp_path / "c.csv"
    f.write_text("0,0.0x\n1,0.5\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="line 1"):
        twmr.Samples.from_csv(f)


# ---------------------------------------------------------------- CLI


def test_equilibrium_uses_the_robot_with_that_load():
    out = subprocess.run(
        [sys.executable, "-m", "twmr", "equilibrium", "--load-mass", "1.5"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    plant = twmr.Plant(twmr.RobotParams(load_mass=1.5))
    x, _ = plant.equilibrium()
    line = next(s for s in out.stdout.splitlines() if s.startswith("a1, b1"))
    assert f"{plant.a1:.4f} N m, {plant.b1(x[2], x[3]):.4f} N m" in line


def test_params_option_is_always_a_file(tmp_path):
    (tmp_path / "gravity=1").write_text("body_mass = 7.5\n", encoding="utf-8")
    out = subprocess.run(
        [sys.executable, "-m", "twmr", "params", "--params", "gravity=1"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr
    line = next(s for s in out.stdout.splitlines() if s.startswith("body_mass"))
    assert " 7.5 " in line
    gravity = next(s for s in out.stdout.splitlines() if s.startswith("gravity"))
    assert " 9.81 " in gravity


# ---------------------------------------------------------------- validation


@pytest.mark.parametrize("value", [-1.0, float("nan"), 0.0])
def test_posture_average_time_must_be_positive(value):
    with pytest.raises(InputError, match="posture_average_time"):
        twmr.PfcController(posture_average_time=value)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"body_inertia": (0.1, 0.1, 0.5)}, "body_inertia"),
        ({"arm_inertia": (0.5, 0.01, 0.01)}, "arm_inertia"),
        ({"wheel_spin_inertia": 100.0, "wheel_diametral_inertia": 60.0}, "wheel_spin_inertia"),
        ({"wheel_spin_inertia": 0.006}, "wheel_spin_inertia"),  # > 2 I_wd = 0.005
    ],
)
def test_implausible_robots_are_refused_unless_allowed(changes, field):
    with pytest.raises(ParameterError, match=field):
        twmr.RobotParams(**changes)
    p = twmr.RobotParams(**changes, allow_implausible=True)
    assert p.to_dict()[field] == changes[field]
    assert p.replace(load_mass=1.0).allow_implausible


def test_plausible_robots_pass():
    # The reference robot, a solid-disc wheel, and a 25 kg robot.
    twmr.RobotParams()
    twmr.RobotParams(wheel_spin_inertia=0.005, wheel_diametral_inertia=0.0025)
    twmr.RobotParams(body_mass=25.0, body_inertia=(1.2, 1.0, 0.3))


@pytest.mark.parametrize(
    ("changes", "error"),
    [
        ({"gravity": True}, InputTypeError),
        ({"body_inertia": b"abc"}, InputTypeError),
        ({"body_inertia": "abc"}, InputTypeError),
        ({"body_inertia": (True, 0.3, 0.05)}, InputTypeError),
        ({"friction_smoothing_velocity": 1e-309}, ParameterError),
        ({"friction_smoothing_velocity": 1e-10}, ParameterError),
    ],
)
def test_nonsense_parameters_are_refused(changes, error):
    with pytest.raises(error):
        twmr.RobotParams(**changes)


def test_smallest_smoothing_velocity_stays_finite():
    # At the new floor (1e-9 rad/s) with Coulomb friction the dynamics are
    # finite (below 1e-308 they returned NaN).
    p = twmr.RobotParams(friction_smoothing_velocity=1e-9, wheel_coulomb_friction=0.1)
    plant = twmr.Plant(p)
    x, tau = plant.equilibrium()
    x = x.copy()
    x[4] = 0.3
    assert np.all(np.isfinite(plant.step(x, tau, 1e-4)))


def test_non_finite_command_profile_is_refused_for_every_controller():
    # accel = 1e308 is finite but its distance is not: the MPC used to output
    # zero force with status ok while the others latched a fault.
    sc = short().replace(command=twmr.Trapezoid(accel=1e308))
    for c in (
        twmr.PfcController(),
        twmr.CascadeController(),
        twmr.LqrController(),
        twmr.MpcController(),
    ):
        with pytest.raises(InputError, match="accel"):
            twmr.simulate(sc, c)


def test_encoder_counts_beyond_u32_are_refused():
    with pytest.raises(InputError, match="encoder_counts"):
        twmr.simulate(short(encoder_counts=2**33))


@pytest.mark.parametrize("duration", [1e-4, 4.9e-4])
def test_a_run_shorter_than_half_a_tick_is_refused(duration):
    with pytest.raises(InputError, match="duration"):
        twmr.simulate(short(duration=duration))


def test_a_run_of_one_tick_has_metrics():
    r = twmr.simulate(short(duration=5e-4))
    assert len(r.t) == 1 and math.isfinite(r.metrics()["rms_position_error"])
    assert "1 ticks" in repr(r)


def test_plant_step_length_is_bounded():
    plant = twmr.Plant(twmr.RobotParams())
    x, tau = plant.equilibrium()
    with pytest.raises(InputError, match="MAX_STEP"):
        plant.step(x, tau, 10.0)
    plant.step(x, tau, 0.1)  # the longest accepted


def test_physics_step_error_names_the_period():
    with pytest.raises(InputError, match=r"physics_dt.*0\.01 s.*ts = 0\.001 s"):
        twmr.simulate(short(physics_dt=0.01))


def test_tick_before_reset_outputs_zero_and_says_so():
    plant = twmr.Plant(twmr.RobotParams())
    x, _ = plant.equilibrium()
    x = x.copy()
    x[2] = 0.2  # leaning: a reset controller would push hard
    for c in (twmr.PfcController(), twmr.CascadeController(), twmr.LqrController()):
        tau = c.tick(0.0, x)
        assert np.all(tau == 0.0)
        assert c.status["not_reset"] and not c.status["ok"]
        c.reset(twmr.Hold(), x)
        assert not c.status["not_reset"]
        assert np.any(c.tick(0.0, x) != 0.0)


# ---------------------------------------------------------------- properties


def _predicted(duration, physics_dt, ts):
    """Whether the simulator must refuse the run, from its documented limits."""
    ratio = ts / physics_dt
    if ratio > MAX_SUBSTEPS + 0.5:
        return True
    n_sub = round(ratio)
    if n_sub < 1 or abs(ratio - n_sub) >= 1e-9 * max(ratio, 1.0):
        return True
    ticks = round(duration / ts)
    return ticks < 1 or ticks > MAX_TICKS or ticks * n_sub > MAX_STEPS


log_floats = st.floats(min_value=-14, max_value=14).map(lambda e: 10.0**e)


@_examples(HealthCheck.filter_too_much, HealthCheck.too_slow)
@given(
    duration=log_floats,
    sub=st.one_of(st.integers(1, 20_000), log_floats),
    ts=st.sampled_from([1e-3, 2e-3, 5e-4, 1e-2]),
    kind=st.sampled_from(["pfc", "cascade"]),
)
def test_random_sizes_run_within_budget_or_raise(duration, sub, ts, kind):
    # Every (duration, physics_dt, ts) either runs, with round(duration/ts)
    # ticks, or raises InputError before doing any work; which one is fixed by
    # the documented limits. Runs are kept to 2e5 physics steps so the
    # property stays bounded (the refused cases are instant).
    physics_dt = ts / sub if isinstance(sub, int) else sub
    refused = _predicted(duration, physics_dt, ts)
    if not refused and round(duration / ts) * round(ts / physics_dt) > 2e5:
        return
    cls = twmr.PfcController if kind == "pfc" else twmr.CascadeController
    sc = twmr.Scenario(command=twmr.Hold(), duration=duration, physics_dt=physics_dt)
    start = time.perf_counter()
    try:
        r = twmr.simulate(sc, cls(ts=ts))
    except InputError:
        assert refused, (duration, physics_dt, ts)
        assert time.perf_counter() - start < 1.0
        return
    assert not refused, (duration, physics_dt, ts)
    assert len(r.t) == round(duration / ts) or r.fallen


names = st.text(st.characters(exclude_categories=["Cs"]), max_size=20)
numbers = st.one_of(
    st.floats(0.2, 0.6), st.floats(0.2, 0.6).map(np.float64), st.floats(0.2, 0.6).map(float)
)


@st.composite
def events(draw):
    t = draw(st.floats(0, 0.05))
    d = draw(st.floats(0, 0.05))
    return draw(
        st.sampled_from(
            [
                twmr.Push(time=t, force=draw(st.floats(-30, 30)), duration=d),
                twmr.LoadChange(time=t, mass=draw(st.floats(0, 4))),
                twmr.SensorFault(
                    time=t, duration=d, fault=draw(st.sampled_from(["freeze", "nan"]))
                ),
                twmr.SensorFault(
                    time=t, duration=d, fault="gyro_bias", bias=draw(st.floats(-0.1, 0.1))
                ),
                twmr.ActuatorLimit(time=t, duration=d, factor=draw(st.floats(0, 1))),
            ]
        )
    )


@_examples(HealthCheck.function_scoped_fixture, HealthCheck.too_slow)
@given(
    name=names,
    evs=st.lists(events(), max_size=4),
    kind=st.sampled_from(["pfc", "cascade"]),
    value=numbers,
    n_h=st.one_of(st.integers(2, 3), st.integers(2, 3).map(np.int64)),
    load=st.floats(0, 5),
    tread=st.floats(0.3, 0.6),
)
def test_save_load_is_the_identity(tmp_path, name, evs, kind, value, n_h, load, tread):
    # SimResult.save then load gives an == result: every array bit for bit,
    # the scenario (events, robot), the controller's options (numpy scalars
    # included) and model, and the name, whatever its characters.
    robot = twmr.RobotParams(load_mass=load, tread=tread)
    sc = twmr.Scenario(
        command=twmr.Step(start=0.01, distance=0.05),
        params=robot,
        duration=0.06,
        events=evs,
        name=name,
    )
    if kind == "pfc":
        c = twmr.PfcController(robot.replace(load_mass=0.0), t_clrt=value, n_h=n_h)
    else:
        c = twmr.CascadeController(robot.replace(load_mass=0.0), kpt=value)
    r = twmr.simulate(sc, c)
    back = twmr.SimResult.load(r.save(tmp_path / "r.npz"))
    assert back == r


@functools.cache
def _good_bytes() -> bytes:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        return twmr.simulate(short(duration=0.01)).save(os.path.join(d, "g.npz")).read_bytes()


@_examples(HealthCheck.function_scoped_fixture)
@given(blob=st.binary(max_size=400), cut=st.integers(0, 4000))
def test_corrupt_bytes_raise_only_config_error(tmp_path, blob, cut):
    # Truncated or garbled files of a real result: ConfigError or a
    # successful load, never another exception.
    good = _good_bytes()
    f = tmp_path / "x.npz"
    f.write_bytes(good[:cut] + blob + good[cut + len(blob) :])
    try:
        twmr.SimResult.load(f)
    except ConfigError:
        pass
