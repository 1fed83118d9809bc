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
import warnings
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import twmr
from twmr.exceptions import ConfigError, InputError, InputTypeError, ParameterError, TwmrError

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


def test_a_user_file_too_large_is_refused_before_it_is_read(tmp_path):
    # A samples CSV, a scenario file and a parameter file one byte over
    # twmr._checks.MAX_TEXT_BYTES (256 MiB; sparse, so nothing is written):
    # each is refused from its size, before Python reads it (reading and
    # splitting it would take gigabytes), with the file and the limit named.
    from twmr import _checks, config

    big = tmp_path / "big.txt"
    with open(big, "wb") as f:
        f.truncate(_checks.MAX_TEXT_BYTES + 1)
    readers = [
        lambda: twmr.Samples.from_csv(big),
        lambda: config.load(big),
        lambda: twmr.RobotParams.from_toml(big),
    ]
    for read in readers:
        # The message gives the size: the refusal came from the file's size.
        with pytest.raises(ConfigError, match="268435457 bytes, more than the 268435456"):
            read()


# ================================================================ files
# A user file is read by type, not by its declared size: a FIFO, a device
# or a folder is refused before it is opened (a FIFO would block the open,
# /dev/zero never end), a regular file is read through a byte limit (a
# /proc file declares a size of 0).

_SPECIAL = ["fifo", "dev_zero", "dev_null", "folder", "socket", "link_to_fifo"]


def _special(tmp_path, kind):
    """A special file of ``kind`` (its path)."""
    import socket

    if kind == "dev_zero":
        return "/dev/zero"
    if kind == "dev_null":
        return "/dev/null"
    p = tmp_path / kind
    if kind == "fifo":
        os.mkfifo(p)
    elif kind == "folder":
        p.mkdir()
    elif kind == "socket":
        s = socket.socket(socket.AF_UNIX)
        s.bind(str(p))
        # Kept bound for the test (a closed socket's file stays a socket).
        _SOCKETS.append(s)
    else:
        os.mkfifo(tmp_path / "target_fifo")
        p.symlink_to(tmp_path / "target_fifo")
    return str(p)


_SOCKETS: list = []


class _Alarm:
    """Fail (instead of hanging the test run) if the block takes over
    ``seconds``: a blocking open of a FIFO is interrupted by SIGALRM."""

    def __init__(self, seconds):
        self.seconds = seconds

    def __enter__(self):
        def fire(signum, frame):
            raise TimeoutError(f"still reading after {self.seconds} s")

        self.old = signal.signal(signal.SIGALRM, fire)
        signal.setitimer(signal.ITIMER_REAL, self.seconds)
        return self

    def __exit__(self, *exc):
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, self.old)


def _readers():
    from twmr import batch, config

    return {
        "samples CSV": twmr.Samples.from_csv,
        "scenario file": config.load,
        "parameter file": lambda p: twmr.RobotParams.from_toml(__import__("pathlib").Path(p)),
        "log": twmr.read_log,
        "result": twmr.SimResult.load,
        "sweep file": batch.load_sweep,
    }


@pytest.mark.parametrize("kind", _SPECIAL)
@pytest.mark.parametrize("reader", list(_readers()))
def test_special_files_are_refused_by_every_reader(tmp_path, kind, reader):
    path = _special(tmp_path, kind)
    with _Alarm(5.0), pytest.raises(ConfigError, match="not a regular file") as e:
        _readers()[reader](path)
    assert path in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("kind", ["fifo", "dev_zero", "folder"])
@pytest.mark.parametrize("table", ["command", "robot", "model"])
def test_a_scenario_naming_a_special_file_is_refused(tmp_path, kind, table):
    from twmr import config

    path = _special(tmp_path, kind)
    command = 'kind = "csv"\n' if table == "command" else 'kind = "hold"\n'
    text = f"duration = 0.1\n[command]\n{command}"
    if table == "command":
        text += f'file = "{path}"\n'
    else:
        text += f'[{table}]\nfile = "{path}"\n'
    with _Alarm(5.0), pytest.raises(ConfigError, match="not a regular file"):
        config.loads(text, source="run.toml", base_dir=tmp_path)


def test_a_file_with_no_declared_size_is_read_through_a_limit(tmp_path):
    # /proc files say st_size == 0; the limit holds while reading.
    from pathlib import Path

    from twmr import _checks

    proc = Path("/proc/self/status")
    assert proc.stat().st_size == 0 and len(_checks.read_text(proc, "x")) > 100
    with pytest.raises(ConfigError, match="more than the 100 bytes twmr reads"):
        _checks.read_text(proc, "x", max_bytes=100)


def _cli(*args, timeout=60, **kw):
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "twmr", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        **kw,
    )
    return out, time.perf_counter() - t0


def _one_line_error(out):
    """The CLI's way with a user error: exit 1 or 2, one line, no traceback."""
    assert out.returncode in (1, 2), (out.returncode, out.stderr)
    assert "Traceback" not in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr
    return out.stderr


@pytest.mark.parametrize("kind", ["fifo", "dev_zero"])
@pytest.mark.parametrize(
    "command",
    [
        ["design", "{f}"],
        ["identify", "{f}"],
        ["replay", "{log}", "--controller", "pfc", "--model", "{f}"],
        ["simulate", "{f}"],
        ["sweep", "{f}"],
        ["animate", "{f}", "--out", "{tmp}/a.gif"],
    ],
    ids=lambda c: c[0] if isinstance(c, list) else c,
)
def test_the_cli_refuses_special_files_in_one_line(tmp_path, kind, command):
    path = _special(tmp_path, kind)
    log = twmr.simulate(short()).to_log(tmp_path / "log.csv")
    args = [a.format(f=path, log=log, tmp=tmp_path) for a in command]
    out, took = _cli(*args, timeout=30)
    assert "not a regular file" in _one_line_error(out)
    assert took < 5.0


# ================================================================ archives
# A result never follows a file reference stored in it: SimResult.save
# writes the command's samples and the robots inline, so loading one reads
# nothing but its own file.


def _opened_during(call):
    """The paths ``open``ed (by any Python code) while ``call()`` runs, and
    its exception."""
    seen: list[str] = []
    active = [True]

    def hook(event, args):
        if active[0] and event == "open" and args and isinstance(args[0], (str, bytes)):
            seen.append(os.fsdecode(args[0]))

    sys.addaudithook(hook)
    try:
        try:
            call()
        except BaseException as e:  # noqa: BLE001 - returned to the test
            return seen, e
        return seen, None
    finally:
        active[0] = False  # audit hooks cannot be removed


def _with_stored_scenario(tmp_path, name, scenario_text):
    good = _saved(tmp_path)
    with zipfile.ZipFile(good) as z:
        meta = json.loads(str(np.load(z.open("meta.npy"))))
    meta["scenario"] = scenario_text
    return _rewrite(good, tmp_path / name, {"meta.npy": _npy(np.array(json.dumps(meta)))})


@pytest.mark.parametrize("target", ["/etc/passwd", "fifo", "/dev/zero"])
@pytest.mark.parametrize("where", ["command", "robot", "model"])
def test_a_result_naming_a_file_reads_nothing_else(tmp_path, target, where):
    if target == "fifo":
        target = str(tmp_path / "fifo")
        os.mkfifo(target)
    text = 'duration = 0.05\n[command]\nkind = "hold"\n'
    if where == "command":
        text = f'duration = 0.05\n[command]\nkind = "csv"\nfile = "{target}"\n'
    else:
        text += f'[{where}]\nfile = "{target}"\n'
    bad = _with_stored_scenario(tmp_path, "bad.npz", text)
    with _Alarm(5.0):
        opened, err = _opened_during(lambda: twmr.SimResult.load(bad))
    assert isinstance(err, ConfigError), err
    assert "names a file" in str(err) and f"{where}.file" in str(err)
    assert target not in opened and os.path.realpath(target) not in opened
    # No line of the file in the message (it used to quote /etc/passwd).
    assert "root:" not in str(err) and "\n" not in str(err)


def test_a_result_keeps_its_commands_samples(tmp_path):
    # A run of a CSV command loads (and plots) after the CSV is gone, and
    # loading opens nothing but the result.
    csv = tmp_path / "c.csv"
    csv.write_text("t,d\n0,0\n0.02,0.01\n0.05,0.02\n", encoding="utf-8")
    from twmr import config

    spec = config.loads(
        'duration = 0.05\n[command]\nkind = "csv"\nfile = "c.csv"\n', base_dir=tmp_path
    )
    r = spec.run()
    saved = r.save(tmp_path / "r.npz")
    csv.unlink()
    opened, err = _opened_during(lambda: twmr.SimResult.load(saved))
    assert err is None
    assert [p for p in opened if not p.endswith("r.npz") and "site-packages" not in p] == []
    back = twmr.SimResult.load(saved)
    assert back == r and back.scenario.command == r.scenario.command


def test_animate_refuses_a_crafted_result_in_one_line(tmp_path):
    bad = _with_stored_scenario(
        tmp_path, "bad.npz", '[command]\nkind = "csv"\nfile = "/etc/passwd"\n'
    )
    out, took = _cli("animate", bad, "--out", tmp_path / "a.gif", timeout=30)
    err = _one_line_error(out)
    assert "names a file" in err and "root:" not in err
    assert took < 5.0


# ================================================================ sizes
# Bounds before any work: a sweep's runs, an excitation's samples, a log's
# columns, TOML's nesting and keys, worker threads.


@pytest.mark.parametrize(
    ("space", "samples", "match"),
    [
        ({"a": "uniform"}, 10**12, "from 1 to 1000000"),
        ({"a": "uniform"}, 2**64, "at most"),
        ({"a": "uniform"}, True, "got bool"),
        ({"a": "uniform"}, 2.5, "got float"),
        ({"a": "uniform"}, 0, "from 1 to"),
        ({f"x{i}": list(range(100)) for i in range(8)}, None, "1e\\+16 points"),
    ],
)
def test_sweep_sizes_are_bounded_before_any_point_is_built(space, samples, match):
    from twmr import batch

    space = {k: batch.Uniform(0, 1) if v == "uniform" else v for k, v in space.items()}
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=match):
        batch.points(space, samples=samples)
    assert time.perf_counter() - start < 1.0


def test_a_sweep_file_asking_for_1e12_runs_fails_in_one_line(tmp_path):
    f = tmp_path / "sweep.toml"
    f.write_text(
        "[space]\nload_mass = {uniform = [0, 5]}\n[sweep]\nsamples = 1000000000000\n",
        encoding="utf-8",
    )
    out, took = _cli("sweep", f, "-q", timeout=30)
    assert "1000000" in _one_line_error(out) and took < 5.0
    examples = __import__("pathlib").Path(__file__).resolve().parents[1] / "examples"
    out, _ = _cli("sweep", examples / "sweep.toml", "--workers", 10**6, "-q", timeout=30)
    assert "--workers" in _one_line_error(out)


@pytest.mark.parametrize(
    ("changes", "error", "field"),
    [
        ({"duration": 1e9}, InputError, "duration"),
        ({"duration": float("inf")}, InputError, "duration"),
        ({"duration": 10**400}, InputError, "duration"),
        ({"n_sines": 10**8}, InputError, "n_sines"),
        ({"n_sines": 2**63}, InputError, "n_sines"),
        ({"n_sines": True}, InputTypeError, "n_sines"),
        ({"n_sines": 2.0}, InputTypeError, "n_sines"),
        ({"dt": -1.0}, InputError, "dt"),
        ({"dt": 0.0}, InputError, "dt"),
        ({"dt": 1e-300}, InputError, "duration"),
        ({"seed": -1}, InputError, "seed"),
        ({"amplitude": 1j}, InputTypeError, "amplitude"),
    ],
)
def test_excitation_sizes_are_bounded_before_any_array(changes, error, field):
    from twmr.identification import excitation_command

    start = time.perf_counter()
    with pytest.raises(error, match=f"`{field}`"):
        excitation_command(**changes)
    assert time.perf_counter() - start < 1.0


def test_an_excitation_error_names_its_field_in_a_scenario_file(tmp_path):
    from twmr import config

    for key, value in (("n_sines", "100000000"), ("duration", "1e9"), ("n_sines", "true")):
        text = f'[command]\nkind = "excitation"\n{key} = {value}\n'
        with pytest.raises(ConfigError) as e:
            config.loads(text, source="run.toml")
        # It named `command.duration` whatever the field was.
        assert key in str(e.value) and "command.duration" not in str(e.value)


def test_a_log_with_a_million_columns_is_refused_at_its_header(tmp_path):
    f = tmp_path / "wide.csv"
    f.write_text(",".join(f"c{i}" for i in range(1_000_000)) + "\n", encoding="utf-8")
    start = time.perf_counter()
    with pytest.raises(InputError, match="1000000 columns, more than the 10000"):
        twmr.read_log(f)
    assert time.perf_counter() - start < 5.0


def test_the_repeated_column_check_is_linear(tmp_path):
    # 10,000 columns (the most), the repeat at the end: the check used
    # `header.count` for each column (10^8 comparisons).
    from twmr import log as log_module

    n = log_module.MAX_COLUMNS
    cols = [*log_module.REQUIRED, *(f"c{i}" for i in range(n - len(log_module.REQUIRED) - 1)), "t"]
    f = tmp_path / "wide.csv"
    f.write_text(",".join(cols) + "\n", encoding="utf-8")
    start = time.perf_counter()
    with pytest.raises(ConfigError, match="repeated column"):
        twmr.read_log(f)
    assert time.perf_counter() - start < 1.0


_DEEP = "a = " + "[" * 5000 + "]" * 5000 + "\n"
_DOTTED = ".".join(f"k{i}" for i in range(60_000)) + " = 1\n"


@pytest.mark.parametrize(("text", "match"), [(_DEEP, "MAX_TOML_DEPTH"), (_DOTTED, "KEY_PARTS")])
def test_toml_depth_and_keys_are_bounded_before_parsing(tmp_path, text, match):
    # 5,000 nested arrays gave a RecursionError, a key of 60,000 parts took
    # 92 s (the parser's work grows with the square of the parts).
    from twmr import batch, config

    f = tmp_path / "x.toml"
    f.write_text(text, encoding="utf-8")
    for read in (config.load, batch.load_sweep, twmr.RobotParams.from_toml):
        start = time.perf_counter()
        with pytest.raises(ConfigError, match=match):
            read(f if read is not twmr.RobotParams.from_toml else __import__("pathlib").Path(f))
        assert time.perf_counter() - start < 1.0
    log = twmr.simulate(short()).to_log(tmp_path / "log.csv")
    # (60,000 parts are too long for a command line: 40.)
    value = text[4:] if text is _DEEP else ".".join(f"k{i}" for i in range(40))
    out, took = _cli("replay", log, "--controller", "pfc", "--set", f"n_h={value}")
    assert match in _one_line_error(out)


@pytest.mark.parametrize(
    "text",
    [
        'a = "' + "[" * 40 + " ." * 40 + '"\n',
        "a = '''\n" + "[" * 100 + "\n'''\n",
        'a = """\\"""' + "." * 100 + '"""\n',
        "# " + "[" * 100 + "." * 100 + "\n",
        ".".join(f"k{i}" for i in range(31)) + " = 1\n",
        "a = " + "[" * 32 + "]" * 32 + "\n",
        "".join(f"t{i} = 1979-05-27T07:32:00.999999Z\nx{i} = [1.5, 2.5, 3.5]\n" for i in range(50)),
    ],
)
def test_the_toml_limits_pass_valid_text(text):
    # Strings and comments are skipped; numbers' dots are not key parts;
    # the limits themselves are allowed.
    import tomllib

    from twmr import _checks

    _checks.check_toml(text, "x")
    tomllib.loads(text)


def test_every_example_passes_the_toml_limits():
    import pathlib

    from twmr import _checks

    for f in sorted(pathlib.Path(__file__).resolve().parents[1].glob("examples/*.toml")):
        _checks.check_toml(f.read_text(encoding="utf-8"), str(f))


@pytest.mark.parametrize(
    ("threads", "error"),
    [
        (2000, InputError),
        (0, InputError),
        (-1, InputError),
        (True, InputTypeError),
        (2.0, InputTypeError),
    ],
)
def test_threads_are_bounded_by_the_cores(threads, error):
    # 2000 threads were accepted (one OS thread each); -1 was an OverflowError.
    most = twmr._core.max_threads()
    assert most == twmr._core.MAX_THREADS_PER_CORE * len(os.sched_getaffinity(0))
    with pytest.raises(error, match="threads"):
        twmr.simulate_batch([short(duration=0.01)], twmr.PfcController(), threads=threads)
    with pytest.raises(error, match="threads"):
        twmr._core.VecPlant([twmr.RobotParams()], 1e-3, 1, "rk4", threads)
    assert len(twmr.simulate_batch([short(duration=0.01)], twmr.PfcController(), threads=most)) == 1


# ================================================================ crafted logs


def _log_with(tmp_path, name, meta=None, header=None, t_scale=None):
    """The log of a short run with its metadata replaced by ``meta`` (raw
    JSON text), its header by ``header``, or its times scaled."""
    f = twmr.simulate(short()).to_log(tmp_path / "good.csv")
    lines = f.read_text(encoding="utf-8").splitlines()
    i = next(k for k, line in enumerate(lines) if not line.startswith("#"))
    if meta is not None:
        lines = [f"# twmr-log: {meta}" if ln.startswith("# twmr-log:") else ln for ln in lines]
    if header is not None:
        lines = [*lines[:i], header]
    if t_scale is not None:
        col = lines[i].split(",").index("t")
        for k in range(i + 1, len(lines)):
            v = lines[k].split(",")
            v[col] = repr(float(v[col]) * t_scale + t_scale)
            lines[k] = ",".join(v)
    out = tmp_path / name
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out


_CRAFTED_LOGS = {
    "no columns": {"header": ","},
    "a header only": {"header": "t,d"},
    "t * 1e300": {"t_scale": 1e300},
    "deep metadata": {"meta": '{"a": ' + "[" * 100_000 + "]" * 100_000 + "}"},
    "a 5000-digit integer": {"meta": '{"a": ' + "9" * 5000 + "}"},
    "controller a number": {"meta": '{"controller": 5}'},
    "options a list": {"meta": '{"controller": {"kind": "pfc", "options": [1, 2]}}'},
    "robot a string": {"meta": '{"robot": "x", "sensor": 5}'},
    "reset_state of strings": {"meta": '{"reset_state": ["a", 0, 0, 0, 0, 0, 0, 0]}'},
    "command not a table": {"meta": '{"command": [1]}'},
}


@pytest.mark.parametrize("case", list(_CRAFTED_LOGS))
def test_crafted_logs_are_refused_by_read_log(tmp_path, case):
    f = _log_with(tmp_path, "bad.csv", **_CRAFTED_LOGS[case])
    with pytest.raises((ConfigError, InputError)) as e:
        twmr.read_log(f)
    assert str(f) in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("case", ["t * 1e300", "deep metadata", "controller a number"])
@pytest.mark.parametrize("command", ["identify", "replay"])
def test_identify_and_replay_refuse_crafted_logs_in_one_line(tmp_path, case, command):
    f = _log_with(tmp_path, "bad.csv", **_CRAFTED_LOGS[case])
    extra = ["--controller", "pfc"] if command == "replay" else []
    out, took = _cli(command, f, *extra)
    _one_line_error(out)
    assert took < 5.0


def test_a_huge_model_in_a_logs_metadata_names_where_it_is(tmp_path):
    meta = {"controller": {"kind": "pfc", "options": {}, "model": {"body_mass": 10**400}}}
    f = _log_with(tmp_path, "bad.csv", meta=json.dumps(meta))
    out, _ = _cli("replay", f, "--controller", "pfc")
    err = _one_line_error(out)
    # It said "`body_mass` must be a number, got int".
    assert "controller.model" in err and "too large for a float" in err


# ================================================================ bare exceptions


def _x0():
    return twmr.Plant().equilibrium()[0]


def _ticked():
    c = twmr.PfcController()
    c.reset(twmr.Hold(), _x0())
    return c


_BARE = {
    # name: (call, expected class, text the message holds)
    "0-d float array as a number": (
        lambda: twmr.PfcController(t_clrt=np.array(0.4)),
        None,
        "",
    ),
    "0-d string array as a number": (
        lambda: twmr.PfcController(t_clrt=np.array("0.4")),
        InputTypeError,
        "t_clrt",
    ),
    "0-d float array as a count": (
        lambda: twmr.PfcController(n_h=np.array(2.0)),
        InputTypeError,
        "n_h",
    ),
    "10**400 as a number": (
        lambda: twmr.PfcController(t_clrt=10**400),
        InputError,
        "too large for a float",
    ),
    "rollout of -1 steps": (
        lambda: twmr.Plant().rollout(_x0(), np.zeros(3), 1e-3, -1),
        InputError,
        "n_steps",
    ),
    "rollout of 2**64 steps": (
        lambda: twmr.Plant().rollout(_x0(), np.zeros(3), 1e-3, 2**64),
        InputError,
        "n_steps",
    ),
    'tick("0", x)': (lambda: _ticked().tick("0", _x0()), InputTypeError, "`t`"),
    "a dict as the command": (
        lambda: twmr.PfcController().reset({"kind": "hold"}, _x0()),
        InputTypeError,
        "command",
    ),
    "a dict as the model": (
        lambda: twmr.simulate(short(), twmr.PfcController({"body_mass": 10.0})),
        InputTypeError,
        "model",
    ),
    "simulate_batch([5])": (
        lambda: twmr.simulate_batch([5], twmr.PfcController()),
        InputTypeError,
        "scenarios",
    ),
    "a path with a null byte": (
        lambda: twmr.Samples.from_csv("a\0b.csv"),
        ConfigError,
        "null byte",
    ),
    "a log path with a null byte": (lambda: twmr.read_log("a\0b.csv"), ConfigError, "null byte"),
    "saving to a path with a null byte": (
        lambda: twmr.simulate(short()).save("a\0b.npz"),
        ConfigError,
        "null byte",
    ),
    "threads=-1": (
        lambda: twmr.simulate_batch([short()], twmr.PfcController(), threads=-1),
        InputError,
        "threads",
    ),
}


@pytest.mark.parametrize("case", list(_BARE))
def test_each_former_bare_exception_is_a_twmr_error(case):
    call, error, text = _BARE[case]
    if error is None:
        call()  # a 0-d array of the right kind counts as its value
        return
    with pytest.raises(error) as e:
        call()
    assert text in str(e.value)


def test_a_gymnasium_action_of_the_wrong_shape():
    gymnasium = pytest.importorskip("gymnasium")
    import twmr.envs  # noqa: F401 - registers the environments

    env = gymnasium.make("twmr/Balance-v0")
    env.reset(seed=0)
    with pytest.raises(InputError, match=r"shape \(3,\)"):
        env.step(np.zeros(7))
    with pytest.raises(InputTypeError, match="real numbers"):
        env.step(np.zeros(3) + 1j)


def test_a_controller_shared_between_threads_is_safe():
    # A long simulate on one thread and ticks of the same controller on
    # another: the simulator runs a copy (with the GIL released), so the
    # ticks are not refused with pyo3's "Already borrowed" (they were).
    import threading

    c = twmr.PfcController(twmr.RobotParams(load_mass=0.0))
    x = _x0()
    c.reset(twmr.Hold(), x)
    sc = short(duration=30.0)
    errors: list[BaseException] = []
    results = []

    def run():
        try:
            results.append(twmr.simulate(sc, c))
        except BaseException as e:  # noqa: BLE001 - collected for the assert
            errors.append(e)

    def tick():
        try:
            for _ in range(5000):
                c.tick(0.0, x)
        except BaseException as e:  # noqa: BLE001
            errors.append(e)

    threads = [threading.Thread(target=run), threading.Thread(target=tick)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    # The run is the serial one, bit for bit.
    assert results[0] == twmr.simulate(sc, twmr.PfcController(twmr.RobotParams(load_mass=0.0)))


# ================================================================ counts


@pytest.mark.parametrize("kind", ["pfc", "cascade", "lqr", "mpc"])
def test_bools_are_never_counts(kind):
    # n_b=True, horizon=True, max_iter=True were accepted as 1.
    cls = twmr.kinds.get(kind).cls
    counts = [row[0] for row in twmr._core.option_schema(kind) if row[1] == "count"]
    assert counts
    for name in counts:
        for value in (True, False, np.bool_(True), np.array(True)):
            with pytest.raises(InputTypeError, match=f"option `{name}`.*got bool"):
                cls(**{name: value})


# ================================================================ Ctrl-C


@pytest.mark.parametrize("substeps", [1, 100, 10_000])
def test_ctrl_c_stops_a_run_within_a_second_at_any_substep_count(substeps):
    # At 10,000 substeps a tick the check every 4096 ticks came every
    # 4 x 10^7 RK4 steps: 10-18 s after Ctrl-C.
    code = textwrap.dedent(
        f"""
        import sys, time, twmr
        ts = 1e-3
        # The longest run allowed (10^7 ticks, 10^9 physics steps).
        ticks = min(10**7, 10**9 // {substeps})
        sc = twmr.Scenario(command=twmr.Hold(), duration=0.99 * ticks * ts,
                           physics_dt=ts / {substeps})
        print("start", flush=True)
        try:
            twmr.simulate(sc, twmr.CascadeController(ts=ts))
        except KeyboardInterrupt:
            print("interrupted", time.perf_counter(), flush=True)
            sys.exit(7)
        """
    )
    p = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, stderr=subprocess.PIPE
    )
    assert p.stdout is not None
    assert p.stdout.readline().strip() == "start"
    time.sleep(1.5)
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    rc = p.wait(timeout=30)
    latency = time.perf_counter() - sent
    assert rc == 7, p.stderr.read() if p.stderr else ""
    assert latency < 1.0, latency


# ================================================================ numbers


@pytest.mark.parametrize(
    "call",
    [
        lambda p, x, tau: p.step(x, tau + np.array([0.1 + 5j, 0, 0]), 1e-3),
        lambda p, x, tau: p.step(x, [0.1 + 5j, 0, 0], 1e-3),
        lambda p, x, tau: p.step(x + 0j, tau, 1e-3),
        lambda p, x, tau: p.step(np.array(["1"] * 8), tau, 1e-3),
        lambda p, x, tau: p.step(x, tau, 1e-3 + 1j),
        lambda p, x, tau: p.rollout(x, tau + 1j, 1e-3, 3),
        lambda p, x, tau: p.dynamics(x, tau, push_force=1j),
        lambda p, x, tau: _ticked().tick(0.0, x + 1j),
        lambda p, x, tau: _ticked().tick(1j, x),
        lambda p, x, tau: twmr.Scenario(initial_state=x + 1j),
        lambda p, x, tau: twmr._core.sample_command({"kind": "hold"}, np.zeros(3) + 1j),
    ],
)
def test_complex_numbers_are_refused_not_truncated(call):
    # A torque of 0.1+5j was applied as 0.1; tick took a complex measurement.
    plant = twmr.Plant()
    x, tau = plant.equilibrium()
    with pytest.raises(InputTypeError, match="real|must be"):
        call(plant, x, tau)


def test_a_sensor_seed_beyond_u64_is_refused_when_the_scenario_is_built():
    with pytest.raises(InputError, match=r"Scenario `sensor_seed` must be at most 2\^64|at most"):
        twmr.Scenario(sensor_seed=2**64)
    twmr.Scenario(sensor_seed=2**64 - 1)
    with pytest.raises(InputError, match="encoder_counts"):
        twmr.Scenario(encoder_counts=2**32)


@pytest.mark.parametrize("method", ["rk4", "semi_implicit_euler"])
def test_a_step_that_overflows_is_a_numerical_error(method):
    # tau = 1e308 gave an all-NaN state and no error.
    from twmr.exceptions import NumericalError

    plant = twmr.Plant()
    x, _ = plant.equilibrium()
    huge = [1e308, 1e308, 1e308]
    with pytest.raises(NumericalError, match="not finite after the step"):
        plant.step(x, huge, 1e-3, method)
    with pytest.raises(NumericalError):
        plant.step_with_pose(x, [0.0, 0.0], huge, 1e-3, method)
    with pytest.raises(NumericalError):
        plant.rollout(x, huge, 1e-3, 10, method)


# ================================================================ properties, round 2
# Every option of every controller, every number and count of a scenario
# and of an event, and the plant's arguments, given values of the classes
# that got past the checks: bools, complex numbers, numpy scalars and 0-d
# arrays of every dtype, huge and negative integers, NaN and infinities,
# text and containers. Each either is accepted, as the value it stands for,
# or raises a twmr error naming the field; never another exception.

_DTYPES = ["bool", "int8", "int64", "uint64", "float32", "float64", "complex128", "str", "object"]


def _weird():
    return st.one_of(
        st.sampled_from(
            [
                True,
                False,
                np.bool_(True),
                1j,
                0.5 + 0j,
                np.complex128(1.0),
                "1",
                b"1",
                None,
                [1.0],
                (1.0, 2.0, 3.0),
                {},
                10**400,
                -(10**400),
                2**64,
                2**63,
                -1,
                0,
                float("nan"),
                float("inf"),
                -float("inf"),
                np.float64("nan"),
                np.float32(0.5),
                np.int8(3),
                np.uint64(2**64 - 1),
                np.array([1.0, 2.0]),
            ]
        ),
        st.tuples(st.sampled_from(_DTYPES), st.integers(0, 5)).map(
            lambda a: np.array(a[1]).astype(a[0]) if a[0] != "str" else np.array(str(a[1]))
        ),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-(2**70), 2**70),
    )


def _kind_ok(kind, value):
    """Whether ``value`` is of a kind the converter accepts for ``kind``
    ("number" or "count"): the property's prediction of a type error."""
    if isinstance(value, np.ndarray):
        if value.ndim != 0:
            return False
        value = value.dtype.type(value)
    if isinstance(value, (bool, np.bool_, complex, np.complexfloating, str, bytes)):
        return False
    if kind == "count":
        return isinstance(value, (int, np.integer))
    return isinstance(value, (int, float, np.integer, np.floating))


_OPTIONS = [
    (kind, name, k)
    for kind in ("pfc", "cascade", "lqr", "mpc")
    for name, k, *_ in twmr._core.option_schema(kind)
]
TRIED: dict[str, int] = {}


@_examples(HealthCheck.too_slow)
@given(option=st.sampled_from(_OPTIONS), value=_weird())
def test_every_option_takes_only_its_kind_of_value(option, value):
    kind, name, k = option
    TRIED["option values"] = TRIED.get("option values", 0) + 1
    cls = twmr.kinds.get(kind).cls
    try:
        cls(**{name: value})
    except TwmrError as e:
        assert name in str(e), (name, value, str(e))
        return
    # Accepted: a value of the option's kind (a number, a count, a flag).
    if k in ("number", "count"):
        assert _kind_ok(k, value), (name, value)
    elif k == "flag":
        assert isinstance(value, (bool, np.bool_)) or (
            isinstance(value, np.ndarray) and value.dtype == bool
        ), (name, value)


_SCENARIO_FIELDS = {
    "duration": "number",
    "physics_dt": "number",
    "fall_angle": "number",
    "gyro_noise": "number",
    "pitch_noise": "number",
    "gyro_bias": "number",
    "slip_velocity": "number",
    "friction": "number",
    "encoder_counts": "count",
    "sensor_seed": "count",
}
_EVENT_FIELDS = [
    (twmr.Push, "time"),
    (twmr.Push, "force"),
    (twmr.Push, "duration"),
    (twmr.Push, "height"),
    (twmr.LoadChange, "time"),
    (twmr.LoadChange, "mass"),
    (twmr.ActuatorLimit, "factor"),
    (twmr.ActuatorLimit, "duration"),
    (twmr.Trapezoid, "accel"),
    (twmr.Trapezoid, "start"),
    (twmr.Step, "distance"),
]
_EVENT_BASE = {
    twmr.Push: {"time": 0.1, "force": 1.0},
    twmr.LoadChange: {"time": 0.1, "mass": 1.0},
    twmr.ActuatorLimit: {"time": 0.1, "duration": 0.1},
    twmr.Trapezoid: {},
    twmr.Step: {},
}


@_examples(HealthCheck.too_slow)
@given(field=st.sampled_from(sorted(_SCENARIO_FIELDS)), value=_weird())
def test_every_scenario_number_takes_only_its_kind(field, value):
    TRIED["scenario values"] = TRIED.get("scenario values", 0) + 1
    try:
        sc = twmr.Scenario(**{field: value})
    except TwmrError as e:
        assert field in str(e), (field, value, str(e))
        return
    if field == "friction" and value is None:
        return
    assert _kind_ok(_SCENARIO_FIELDS[field], value), (field, value)
    assert isinstance(getattr(sc, field), int if _SCENARIO_FIELDS[field] == "count" else float)


@_examples(HealthCheck.too_slow)
@given(field=st.sampled_from(_EVENT_FIELDS), value=_weird())
def test_every_event_and_command_number_takes_only_numbers(field, value):
    TRIED["event values"] = TRIED.get("event values", 0) + 1
    cls, name = field
    try:
        cls(**{**_EVENT_BASE[cls], name: value})
    except TwmrError as e:
        assert name in str(e), (cls, name, value, str(e))
        return
    assert (name == "height" and value is None) or _kind_ok("number", value), (cls, name, value)


_PLANT_CALLS = [
    "step.dt",
    "step.push_force",
    "rollout.n_steps",
    "rollout.dt",
    "b1.theta_p",
    "equilibrium.load_mass",
    "tick.t",
    "simulate_batch.threads",
]


@_examples(HealthCheck.too_slow)
@given(call=st.sampled_from(_PLANT_CALLS), value=_weird())
def test_the_plants_and_controllers_arguments_take_only_their_kind(call, value):
    TRIED["argument values"] = TRIED.get("argument values", 0) + 1
    plant = twmr.Plant()
    x, tau = plant.equilibrium()
    f, arg = call.split(".")
    calls = {
        "step.dt": lambda v: plant.step(x, tau, v),
        "step.push_force": lambda v: plant.step(x, tau, 1e-3, push_force=v),
        "rollout.n_steps": lambda v: plant.rollout(x, tau, 1e-3, v) if _small(v) else None,
        "rollout.dt": lambda v: plant.rollout(x, tau, v, 2),
        "b1.theta_p": lambda v: plant.b1(v, 1.0),
        "equilibrium.load_mass": lambda v: plant.equilibrium(load_mass=v),
        "tick.t": lambda v: _ticked().tick(v, x),
        "simulate_batch.threads": lambda v: twmr.simulate_batch(
            [short(duration=0.002)], twmr.CascadeController(), threads=v
        ),
    }
    kind = "count" if arg in ("n_steps", "threads") else "number"
    try:
        calls[call](value)
    except TwmrError as e:
        assert (
            arg in str(e)
            or "equilibrium" in str(e)
            or "load_mass" in str(e)
            or "not finite" in str(e)
        ), (call, value, str(e))
        return
    # None is the default of the optional ones (the model's load, no push, all cores).
    assert (arg in ("load_mass", "push_force", "threads") and value is None) or _kind_ok(
        kind, value
    ), (call, value)


def _small(v):
    """Whether a rollout of ``v`` steps is quick enough for the property
    (larger counts are checked by the limit tests above)."""
    big = isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) and v > 1000
    return not big


_TOML_VALUES = [
    "true",
    "false",
    "1e999",
    "-1e999",
    "nan",
    "inf",
    "9" * 400,
    "-" + "9" * 400,
    "18446744073709551616",
    "-1",
    "0",
    '"x"',
    "[1, 2]",
    "{a = 1}",
    "1979-05-27",
    "[" * 40 + "]" * 40,
    "1.5",
    "3",
]


@_examples(HealthCheck.too_slow)
@given(option=st.sampled_from(_OPTIONS), value=st.sampled_from(_TOML_VALUES))
def test_scenario_file_options_are_refused_in_one_line_naming_the_field(option, value):
    from twmr import config

    TRIED["scenario file option values"] = TRIED.get("scenario file option values", 0) + 1
    kind, name, _ = option
    text = f'controller = "{kind}"\n[command]\nkind = "hold"\n[{kind}]\n{name} = {value}\n'
    try:
        config.loads(text, source="run.toml")
    except ConfigError as e:
        msg = str(e)
        assert "\n" not in msg and msg.startswith("run.toml: "), msg
        assert name in msg or "MAX_TOML" in msg, msg


@_examples(HealthCheck.too_slow)
@given(
    field=st.sampled_from(
        [
            "duration",
            "physics_dt",
            "sensors.encoder_counts",
            "sensors.seed",
            "simulation.fall_angle_deg",
            "load.mass",
            "initial_state",
            "command.accel",
            "robot.body_mass",
        ]
    ),
    value=st.sampled_from(_TOML_VALUES),
)
def test_scenario_file_numbers_are_refused_in_one_line(field, value):
    from twmr import config

    TRIED["scenario file values"] = TRIED.get("scenario file values", 0) + 1
    table, _, key = field.rpartition(".")
    body = (
        f"{key} = {value}\n"
        if key != "initial_state"
        else f"initial_state = [{value}, 0, 0, 0, 0, 0, 0, 0]\n"
    )
    if table == "command":
        text = f'[command]\nkind = "trapezoid"\n{body}'
    elif table:
        text = f'[command]\nkind = "hold"\n[{table}]\n{body}'
    else:
        text = body if key != "physics_dt" else f"[simulation]\n{body}"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            config.loads(text, source="run.toml")
    except ConfigError as e:
        assert "\n" not in str(e) and str(e).startswith("run.toml: "), str(e)


@_examples(HealthCheck.function_scoped_fixture, HealthCheck.too_slow)
@given(
    kind=st.sampled_from(_SPECIAL + ["proc"]),
    reader=st.sampled_from(sorted(_readers())),
)
def test_special_files_property(tmp_path_factory, kind, reader):
    TRIED["special files"] = TRIED.get("special files", 0) + 1
    folder = tmp_path_factory.mktemp("special")
    path = "/proc/self/status" if kind == "proc" else _special(folder, kind)
    with _Alarm(5.0):
        try:
            _readers()[reader](path)
        except ConfigError as e:
            assert path in str(e) and "\n" not in str(e)
            if kind != "proc":
                assert "not a regular file" in str(e)
        except TwmrError:
            assert kind == "proc"  # a regular file that is not a log, ...


_STORED = [
    'kind = "csv"\nfile = "{f}"',
    'kind = "hold"\n[robot]\nfile = "{f}"',
    'kind = "hold"\n[model]\nfile = "{f}"',
    'kind = "waypoints"\npoints = [[0, 0], [1, 1]]',
    'kind = "excitation"\nduration = {big}',
    'kind = "excitation"\nn_sines = {big}',
    'kind = "hold"\n[sensors]\nseed = {big}',
    'kind = "hold"\n[pfc]\nn_h = true',
]


@_examples(HealthCheck.function_scoped_fixture, HealthCheck.too_slow)
@given(
    template=st.sampled_from(_STORED),
    target=st.sampled_from(["/etc/passwd", "/dev/zero", "fifo", "missing.csv", "."]),
    big=st.sampled_from(["1e9", "9" * 400, "18446744073709551616", "-1", "nan"]),
)
def test_crafted_archives_read_no_other_file(tmp_path_factory, template, target, big):
    TRIED["crafted archives"] = TRIED.get("crafted archives", 0) + 1
    folder = tmp_path_factory.mktemp("archive")
    if target == "fifo":
        target = str(folder / "fifo")
        os.mkfifo(target)
    text = "duration = 0.05\n[command]\n" + template.format(f=target, big=big) + "\n"
    bad = _with_stored_scenario(folder, "bad.npz", text)
    with _Alarm(5.0):
        opened, err = _opened_during(lambda: twmr.SimResult.load(bad))
    assert err is None or isinstance(err, ConfigError), repr(err)
    assert all(p.endswith("bad.npz") for p in opened), opened
    assert err is None or "\n" not in str(err)


@_examples(HealthCheck.too_slow)
@given(
    samples=st.one_of(st.integers(-5, 2 * 10**6), st.integers(10**6, 10**30)),
    n_sines=st.integers(0, 10**9),
    duration=st.floats(1e-3, 1e12),
    dt=st.floats(1e-9, 10.0),
)
def test_huge_sizes_are_refused_as_the_limits_say(samples, n_sines, duration, dt):
    # Each size either is refused before any work (within a second) or is
    # within the documented limits; which one is fixed by those limits.
    from twmr import batch
    from twmr.commands import MAX_SAMPLES
    from twmr.identification import MAX_EXCITATION_VALUES, excitation_command

    TRIED["huge sizes"] = TRIED.get("huge sizes", 0) + 1
    refused = not 1 <= samples <= batch.MAX_RUNS
    start = time.perf_counter()
    try:
        pts = (
            batch.points({"a": batch.Uniform(0, 1)}, samples=samples)
            if refused or samples < 2000
            else None
        )
        assert not refused and (pts is None or len(pts) == samples)
    except ConfigError:
        assert refused
    n_t = duration / dt + 1
    too_big = n_t > MAX_SAMPLES or n_sines * n_t > MAX_EXCITATION_VALUES
    if too_big or n_sines == 0:
        with pytest.raises(InputError):
            excitation_command(duration, n_sines=n_sines, dt=dt)
    assert time.perf_counter() - start < 1.0


_ODD_VALUES = [
    True,
    False,
    np.bool_(True),
    np.array(True),
    1j,
    0.5 + 0j,
    np.complex128(1.0),
    np.array(1j),
    "1",
    b"1",
    None,
    [1.0],
    (1.0, 2.0, 3.0),
    {},
    10**400,
    -(10**400),
    2**64,
    -1,
    float("nan"),
    float("inf"),
    -float("inf"),
    np.float32(0.5),
    np.int8(3),
    np.uint64(2**64 - 1),
    np.array([1.0, 2.0]),
    np.array(2),
    np.array(0.5),
    np.array("x"),
    np.array(None, dtype=object),
]


def _accepts_as(k, value):
    """Whether an option of kind ``k`` may accept ``value`` (the converter's
    rules: see docs/limits.md, "Values")."""
    if k in ("number", "count"):
        return _kind_ok(k, value)
    if k == "flag":
        return isinstance(value, (bool, np.bool_)) or (
            isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype == bool
        )
    if k == "name":
        return isinstance(value, str)
    return (
        isinstance(value, (list, tuple, np.ndarray))
        and len(value) == 2
        and all(_kind_ok("number", v) for v in value)
    )


@pytest.mark.parametrize("kind", ["pfc", "cascade", "lqr", "mpc"])
def test_every_option_refuses_every_value_of_the_wrong_kind(kind):
    # Every option of the kind, each of the values above: accepted only as
    # its kind of value, else a one-line twmr error naming the option (no
    # bare TypeError, no bool taken as 1, no complex number truncated).
    cls = twmr.kinds.get(kind).cls
    tried = 0
    for name, k, *_ in twmr._core.option_schema(kind):
        for value in _ODD_VALUES:
            tried += 1
            try:
                cls(**{name: value})
            except TwmrError as e:
                assert name in str(e) and "\n" not in str(e), (name, value, str(e))
                continue
            assert _accepts_as(k, value), (name, k, value)
    assert tried == len(twmr._core.option_schema(kind)) * len(_ODD_VALUES)


def test_every_scenario_event_and_command_number_refuses_the_wrong_kind():
    # The numbers and counts of Scenario, the events and the commands (the
    # Python-side checks, through the binding's converter), each of the
    # values above.
    tried = 0
    for field, k in _SCENARIO_FIELDS.items():
        for value in _ODD_VALUES:
            tried += 1
            try:
                twmr.Scenario(**{field: value})
            except TwmrError as e:
                assert field in str(e) and "\n" not in str(e), (field, value, str(e))
                continue
            assert (field == "friction" and value is None) or _kind_ok(k, value), (field, value)
    for cls, name in _EVENT_FIELDS:
        for value in _ODD_VALUES:
            tried += 1
            try:
                cls(**{**_EVENT_BASE[cls], name: value})
            except TwmrError as e:
                assert name in str(e), (cls, name, value, str(e))
                continue
            assert (name == "height" and value is None) or _kind_ok("number", value), (name, value)
    assert tried == (len(_SCENARIO_FIELDS) + len(_EVENT_FIELDS)) * len(_ODD_VALUES)


def test_every_argument_of_the_plant_and_the_tick_refuses_the_wrong_kind():
    plant = twmr.Plant()
    x, tau = plant.equilibrium()
    c = _ticked()
    calls = {
        ("dt", "number"): lambda v: plant.step(x, tau, v),
        ("push_force", "number"): lambda v: plant.step(x, tau, 1e-3, push_force=v),
        ("push_height", "number"): lambda v: plant.dynamics(x, tau, push_height=v),
        ("n_steps", "count"): lambda v: plant.rollout(x, tau, 1e-3, v) if _small(v) else None,
        ("theta_p", "number"): lambda v: plant.b1(v, 1.0),
        ("arm_angle", "number"): lambda v: plant.equilibrium(arm_angle=v),
        ("t", "number"): lambda v: c.tick(v, x),
        ("ts", "number"): lambda v: twmr._core.Sensor(short().to_dict()).read(x, np.zeros(4), v),
        ("threads", "count"): lambda v: twmr.simulate_batch(
            [short(duration=0.002)], twmr.CascadeController(), threads=v
        ),
    }
    for (arg, k), call in calls.items():
        for value in _ODD_VALUES:
            try:
                call(value)
            except TwmrError as e:
                assert "\n" not in str(e), str(e)
                if not isinstance(e, (InputTypeError,)) and _kind_ok(k, value):
                    continue  # a value out of range (a NaN time, a huge step ...)
                assert arg in str(e), (arg, value, str(e))
                continue
            # None is the default of the optional ones (no push, the balanced arm, all cores).
            ok = value is None and arg in ("push_force", "push_height", "arm_angle", "threads")
            # A tick takes any real time (a NaN one latches a fault).
            assert ok or _kind_ok(k, value), (arg, value)


@pytest.mark.parametrize("name", ["log.parquet", "store.csv"])
def test_the_other_readers_refuse_a_fifo(tmp_path, name):
    # A Parquet log and a sweep's store read user files too (pyarrow and
    # pandas blocked on a FIFO).
    from twmr import batch

    fifo = tmp_path / name
    os.mkfifo(fifo)
    read = {
        "log.parquet": lambda: twmr.read_log(fifo),
        "store.csv": lambda: batch.sweep(
            {"a": [1]}, run=_no_run, store=fifo, executor=batch.SerialExecutor(), progress=False
        ),
    }[name]
    with _Alarm(5.0), pytest.raises(ConfigError, match="not a regular file"):
        read()


def _no_run(point, seed):
    return {}
