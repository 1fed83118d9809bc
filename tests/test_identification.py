"""Parameter identification: the regressor against the plant, the filter,
identification from an excitation log, the excitation check, the CLI, and
the figures of docs/identification.md against a fresh run."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
import warnings
from pathlib import Path

import _doc_numbers
import _docs
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import twmr
from twmr import identification as idn

ROOT = Path(__file__).resolve().parents[1]


def _study():
    return _docs.study("identification")


# The doc's other robot (lighter, rotor inertias and friction).
OTHER = _study().other_robot()


@given(
    scale=st.floats(0.5, 2.0),
    seed=st.integers(0, 2**32 - 1),
    robot=st.sampled_from([twmr.RobotParams(), OTHER, OTHER.replace(tread=0.5, gravity=9.7)]),
)
def test_regressor_times_base_parameters_is_the_plants_equation(scale, seed, robot):
    # Y(q, q', q'') theta(p) must equal M(q) q'' + C(q, q') + G(q) - F(q')
    # (the left side of eq. 5 with the friction moved over) computed by the
    # Rust plant, for any robot with that geometry and any state: to rounding
    # (1e-12 of the largest term).
    p = robot.replace(body_mass=robot.body_mass * scale, arm_com_length=0.2 * scale)
    plant = twmr.Plant(p)
    rng = np.random.default_rng(seed)
    theta = idn.base_parameters(p)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 4)
        qd = rng.uniform(-3, 3, 4)
        qdd = rng.uniform(-10, 10, 4)
        lhs = plant.mass_matrix(q) @ qdd + plant.bias(q, qd) - plant.friction(q, qd)
        y = idn.regressor(p, q, qd, qdd)[0] @ theta
        assert np.max(np.abs(y - lhs)) <= 1e-12 * max(1.0, np.max(np.abs(lhs)))
        # And E tau is the input side: the torques that give q'' solve it.
        tau = rng.uniform(-1, 1, 3)
        acc = plant.dynamics(np.concatenate([q, qd]), tau)[4:]
        y2 = idn.regressor(p, q, qd, acc)[0] @ theta
        e_tau = idn.input_torques(p, tau)[0]
        assert np.max(np.abs(y2 - e_tau)) <= 1e-12 * max(1.0, np.max(np.abs(e_tau)))


@pytest.mark.parametrize("robot", [twmr.RobotParams(), OTHER.replace(tread=0.5)])
def test_mass_matrix_its_rate_and_the_acceleration_columns_are_the_plants(robot):
    # mass_matrix(theta(p)) is the plant's M(q) (eq. 6) to rounding; the
    # acceleration columns of the regressor times theta are M(q) q''; and
    # mass_rate_regressor(q, q') theta is dM/dt q' = (dM/dq . q') q', which
    # a central difference of M along q' gives to O(eps^2) (~1e-9 here).
    plant = twmr.Plant(robot)
    theta = idn.base_parameters(robot)
    rng = np.random.default_rng(7)
    q = rng.uniform(-np.pi, np.pi, (20, 4))
    qd = rng.uniform(-3, 3, (20, 4))
    a = rng.uniform(-10, 10, (20, 4))
    m = idn.mass_matrix(robot, theta, q)
    for i in range(len(q)):
        assert np.max(np.abs(m[i] - plant.mass_matrix(q[i]))) <= 1e-12 * np.max(np.abs(m[i]))
    zero = np.zeros_like(q)
    acc = idn.regressor(robot, q, zero, a) - idn.regressor(robot, q, zero, zero)
    assert np.max(np.abs(idn._acc_regressor(robot, q, a) - acc)) <= 1e-12
    # The closed form of regressor(q, q', 0) - mass_rate_regressor(q, q')
    # (the Coulomb columns, handled per tick, left out).
    diff = idn.regressor(robot, q, qd, zero) - idn.mass_rate_regressor(robot, q, qd)
    diff[:, :, [idn.BASE.index("c_w"), idn.BASE.index("c_a")]] = 0.0
    assert np.max(np.abs(idn._bias_less_mass_rate(robot, q, qd) - diff)) <= 1e-12 * max(
        1.0, float(np.max(np.abs(diff)))
    )
    eps = 1e-5
    dm = (
        idn.mass_matrix(robot, theta, q + eps * qd) - idn.mass_matrix(robot, theta, q - eps * qd)
    ) / (2 * eps)
    mdot_qd = np.einsum("nij,nj->ni", dm, qd)
    assert np.max(np.abs(idn.mass_rate_regressor(robot, q, qd) @ theta - mdot_qd)) <= 1e-7 * max(
        1.0, float(np.max(np.abs(mdot_qd)))
    )


def test_tick_mean_tanh_is_the_mean_along_a_linear_ramp():
    # A zero-order-hold torque makes the velocity linear along a tick; the
    # Coulomb term's mean over the tick is int tanh(v(s)/w_c) ds / dt, which
    # a fine midpoint rule (10^5 points, error ~1e-10 here) must reproduce,
    # for ramps across zero, within the smoothing band, far from it, and
    # ramps so short that the closed form's difference quotient switches to
    # its series.
    wc = 0.01
    rng = np.random.default_rng(5)
    v0 = np.concatenate([rng.uniform(-0.05, 0.05, 30), [0.3, -0.2, 0.004, 2.0]])
    v1 = np.concatenate([rng.uniform(-0.05, 0.05, 30), [-0.4, -0.2 + 1e-9, 0.004 + 5e-6, 2.1]])
    s = (np.arange(100_000) + 0.5) / 100_000
    quad = np.tanh((v0[:, None] + s[None, :] * (v1 - v0)[:, None]) / wc).mean(axis=1)
    assert np.max(np.abs(idn.tick_mean_tanh(v0, v1, wc) - quad)) <= 1e-8


def test_the_fine_state_recovers_what_the_filter_averages_away():
    # With 1024-count encoders the PFC's wheel torque chatters from tick to
    # tick, so the true wheel speed (relative to the body) ripples about the
    # filter's smooth velocity by far more than the friction smoothing
    # velocity (0.01 rad/s): a tanh of the smooth velocity misses most
    # crossings of zero, which biased the Coulomb friction 6-7 % low.
    # The model's response to the torque (fine_velocity) restores the
    # ripple: with the true robot as the model its error is below 2 % of
    # the ripple (the residual is the filter's smooth error), and with
    # the 20 %-off prior (no rotor inertia) still below a third of it,
    # which the second pass (about the first identification) removes.
    prior = _study().prior_of(OTHER)
    sc = twmr.scenarios.excitation(params=OTHER, duration=6.0)
    run = twmr.simulate(sc, twmr.PfcController(prior))
    log = twmr.log.result_log(run)
    w, step = 151, 37
    half = w // 2
    filt = idn._Filtered(log, prior, w, 3, "angle", step)
    truth = run.state[2 * half : len(run.state) - 2 * half, 4:8]
    r, h = OTHER.wheel_radius, 0.5 * OTHER.tread

    def wheel(v):
        return (v[:, 0] + h * v[:, 1]) / r - v[:, 2]

    def rms(x):
        return float(np.sqrt(np.mean(x**2)))

    ripple = rms(wheel(filt.qd[half:-half]) - wheel(truth))
    assert ripple > 10 * OTHER.friction_smoothing_velocity
    fine_true = filt.fine_velocity(idn.base_parameters(OTHER))
    fine_prior = filt.fine_velocity(idn.base_parameters(prior))
    assert rms(wheel(fine_true) - wheel(truth)) < 0.02 * ripple
    assert rms(wheel(fine_prior) - wheel(truth)) < ripple / 3
    arm_ripple = rms(filt.qd[half:-half, 3] - truth[:, 3])
    assert arm_ripple > 2 * OTHER.friction_smoothing_velocity
    assert rms(fine_true[:, 3] - truth[:, 3]) < 0.02 * arm_ripple
    # The positions likewise: the cubic smoothing misses 0.2 mrad of the
    # pitch (RMS), i.e. ~8e-3 N m of this robot's gravity torque A g
    # cos(theta_p) dtheta_p; the fine positions with the true model miss
    # under a tenth of that, with the prior under half.
    pos = run.state[2 * half : len(run.state) - 2 * half, :4]
    smooth_err = rms(filt.q[half:-half, 2] - pos[:, 2])
    assert smooth_err > 1e-4
    q_true, _ = filt.fine_state(idn.base_parameters(OTHER))
    q_prior, _ = filt.fine_state(idn.base_parameters(prior))
    assert rms(q_true[:, 2] - pos[:, 2]) < 0.1 * smooth_err
    assert rms(q_prior[:, 2] - pos[:, 2]) < 0.5 * smooth_err


def test_robot_from_base_parameters_inverts_base_parameters():
    # Changing the base parameters by a few percent and building a robot
    # from them must give back exactly those base parameters.
    theta = idn.base_parameters(OTHER) * np.linspace(0.97, 1.03, len(idn.BASE))
    robot, clamped = idn.robot_from_base(theta, prior=OTHER)
    assert clamped == []
    assert np.allclose(idn.base_parameters(robot), theta, rtol=1e-12, atol=1e-15)


def test_zoh_kernel_makes_the_filtered_acceleration_exact():
    # Positions of a zero-order-hold acceleration sequence (exact double
    # integration per tick): the Savitzky-Golay second derivative at the
    # window centre equals the kernel applied to the per-tick accelerations.
    rng = np.random.default_rng(3)
    dt, w = 1e-3, 41
    a = rng.normal(size=w - 1)
    x, v = [0.3], 0.7
    for ak in a:
        x.append(x[-1] + v * dt + 0.5 * ak * dt * dt)
        v += ak * dt
    sg = idn.savgol(np.array(x), w, 3, 2, dt)[0]
    k = idn.zoh_kernel(w, 3, dt)
    assert sg == pytest.approx(k @ a, rel=1e-9)
    assert k.sum() == pytest.approx(1.0, rel=1e-12)


@pytest.fixture(scope="module")
def other_log():
    # 30 s of the excitation command on a robot other than the reference one
    # (rotor inertias, friction), 1024-count encoders and 0.01 rad/s gyro
    # noise, with a PFC that believes a prior 20 % off and without load.
    prior = _study().prior_of(OTHER)
    run = twmr.simulate(twmr.scenarios.excitation(params=OTHER), twmr.PfcController(prior))
    assert not run.fallen
    return twmr.log.result_log(run), prior


def test_identification_recovers_the_identifiable_inertial_parameters(other_log):
    log, prior = other_log
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", idn.ExcitationWarning)
        ident = twmr.identify(log, prior=prior)
    true = idn.base_parameters(OTHER)
    # Every base parameter the log identifies, the friction included (this
    # robot has viscous and Coulomb friction at the wheels and the arm),
    # within 2 % of the true robot's (the target).
    assert ident.at_zero == []
    for i in np.flatnonzero(ident.identified):
        assert abs(ident.value[i] - true[i]) <= 0.02 * abs(true[i]), idn.BASE[i]
    inertial = [i for i, n in enumerate(idn.BASE) if n not in ("b_w", "c_w", "b_a", "c_a")]
    # The arm is held level (47), so sin(psi) ~ 1: m22c and q22 enter the
    # yaw row only as their sum, which must be reported as the one weak
    # direction, while their sum is identified.
    names = {idn.BASE[i] for i in inertial if not ident.identified[i]}
    assert names == {"m22c", "q22"}
    j, k = idn.BASE.index("m22c"), idn.BASE.index("q22")
    assert ident.value[j] + ident.value[k] == pytest.approx(true[j] + true[k], rel=0.02)
    # The robot built has the identified base parameters.
    built = idn.base_parameters(ident.robot)
    assert np.allclose(built[ident.identified], ident.value[ident.identified], rtol=1e-9)
    # Accelerations within 2 % (median) at random operating states.
    err = _study().acceleration_error(OTHER, ident.robot, n=300)
    assert err["median_vector"] < 0.02


def test_a_prior_that_disagrees_with_the_log_along_the_weak_direction_is_reported(other_log):
    # The m22c/q22 split is kept at the prior (weak in the yaw row), but q22
    # also enters the pitch and arm rows weakly: a prior 20 % off there makes
    # the fit worse, and estimating the split too lowers the residual sum of
    # squares far beyond chance (one parameter: ~1 / rows). The check must
    # say so, and estimate the split near the truth; with the true robot as
    # the prior it must not fire (nothing to gain).
    log, prior = other_log
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", idn.ExcitationWarning)
        wrong = twmr.identify(log, prior=prior)
        right = twmr.identify(log, prior=OTHER)
    note = [w for w in wrong.warnings if "disagrees" in w]
    assert len(note) == 1
    true = idn.base_parameters(OTHER)
    for name in ("m22c", "q22"):
        got = float(re.search(name + r" = ([0-9.e+-]+) ", note[0]).group(1))
        assert got == pytest.approx(true[idn.BASE.index(name)], rel=0.03), name
    assert not [w for w in right.warnings if "disagrees" in w]


def test_too_little_excitation_is_reported():
    # The paper's trapezoid never turns the robot: the yaw row is never
    # excited, and the check must name its parameters (kept at the prior).
    run = twmr.simulate(twmr.scenarios.paper().replace(duration=8.0))
    with pytest.warns(idn.ExcitationWarning, match="not excited at all.*m22c, p22, q22"):
        ident = twmr.identify(twmr.log.result_log(run))
    yaw = [idn.BASE.index(n) for n in ("m22c", "p22", "q22")]
    assert not ident.identified[yaw].any()
    # Their own fields (the roll and yaw inertias) keep the prior's values.
    prior = twmr.RobotParams()
    assert ident.robot.body_inertia[0] == prior.body_inertia[0]
    assert ident.robot.body_inertia[2] == prior.body_inertia[2]
    assert ident.robot.arm_inertia[0] == prior.arm_inertia[0]
    # Standing still with real encoders: the motion is within a few counts,
    # so what is estimated is poorly determined or not identifiable.
    hold = twmr.scenarios.paper().replace(duration=5.0, command=twmr.Hold(), encoder_counts=1024)
    with pytest.warns(idn.ExcitationWarning):
        twmr.identify(twmr.log.result_log(twmr.simulate(hold)))


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "twmr", *args], capture_output=True, text=True, timeout=300
    )


def test_cli_replay_identify_design(tmp_path, other_log):
    log, prior = other_log
    path = log.write(tmp_path / "run.csv")
    (tmp_path / "prior.toml").write_text(prior.to_toml(), encoding="utf-8")
    out = _cli("replay", str(path), "--controller", "pfc")
    assert out.returncode == 0 and "bit-identical" in out.stdout, out.stderr
    out = _cli(
        "identify",
        str(path),
        "--prior",
        str(tmp_path / "prior.toml"),
        "--out",
        str(tmp_path / "robot.toml"),
        "--compare",
    )
    assert out.returncode == 0, out.stderr
    assert "m22c" in out.stdout and "warning" in out.stdout
    # The arm's split is partly the prior's (the log cannot tell the yaw
    # inertias apart), which can break the arm's triangle inequality: the
    # identification warns and keeps the robot with allow_implausible.
    robot = twmr.RobotParams.from_toml(tmp_path / "robot.toml", allow_implausible=True)
    assert robot.body_mass > 0
    out = _cli("design", str(tmp_path / "robot.toml"))
    assert out.returncode == 0, out.stderr
    table = tomllib.loads(out.stdout)["pfc"]
    twmr.PfcController(robot, **table)  # the printed table is a valid design
    assert "decay rate" in out.stdout
    bad = _cli("identify", str(tmp_path / "nope.csv"))
    assert bad.returncode == 2 and "nope.csv" in bad.stderr


# How far a fresh run's figures may be from the documented ones
# (tests/_doc_numbers.py: the logs come from a closed loop in which the
# platform's last bits make another draw of the quantization noise, so the
# documented tables are one draw and a fresh run on another machine is
# another). Measured on one machine (AMD EPYC, glibc 2.36): the 15 tables
# of 12 runs whose true robots' body mass was moved by 1 to 12 ulps, of one
# run with glibc's non-FMA variants (GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA),
# of the plain run, and the documented ones (another machine), every pair
# compared.
#
# An estimate with a standard error (the base parameters, the errors of the
# table of two more robots): 4 standard errors of the difference of two
# independent estimates, sqrt(se_doc^2 + se_fresh^2) (a false alarm in
# 1 of 16000 cells if the standard errors are right). Measured: the spread
# over the runs is within the stated standard error (0.2 to 0.9 of it) for
# every parameter but the reference robot's `m34c`, whose spread is 2.1
# times its standard error (0.00022 stated, 0.00047 measured; the largest
# difference of two runs, 4.9 of the unit above): for it the unit is 2.2
# times the stated standard errors.
K_STDERR = 4.0
UNDERSTATED = {("Reference robot, 3 kg load", "m34c"): 2.2}
# The figures the doc gives without an uncertainty: twice the largest
# difference measured between two of those runs (in brackets).
TOLERANCE = {
    # The standard error itself (a ratio; when the same parameters are set
    # to 0 in both, else not compared) [1.5].
    "stderr_ratio": (1 / 2.25, 2.25),
    # Condition number, relative [0.27].
    "condition": 0.54,
    # Largest pitch, deg [0.2].
    "pitch": 0.4,
    # Median acceleration errors, percentage points [0.23].
    "acceleration": 0.46,
    # The weak direction's coefficients (3 decimals) [0]: one unit of the
    # last decimal, which rounding may flip.
    "coefficient": 0.001,
    # The identified combination, relative [0.0002], and its error,
    # percentage points [0.02].
    "combination": 0.0004,
    "combination_error": 0.04,
    # PFC on the paper scenario: RMS and final position error, m [0.0001].
    "position": 0.0002,
    # Window table, percentage points: the largest inertial error [0.65],
    # the wheels' friction [0.4], the arm's friction [5.4: the 0.1 s
    # window's arm Coulomb friction, -2.8 % and +2.6 %].
    "window_inertial": 1.3,
    "window_wheel": 0.8,
    "window_arm": 10.8,
    # Other noise seeds, percentage points: the largest inertial error
    # [0.33] and friction error [1.67].
    "seeds_inertial": 0.66,
    "seeds_friction": 3.4,
}
# Not compared: the timing (the machine's), and the values of the rows
# "split from the prior", which are not estimates: along the weak
# direction (0.707 m22c +- 0.707 q22) one of the two fields keeps the
# prior's value, the one with the larger share, and the two shares are
# equal to the third decimal, so a last-bit change picks the other
# (measured: m22c +3.55 % to +3.61 % in 9 of the 15 tables, +20.00 % to
# +20.65 % in the others). The identified combination's row is compared
# instead. The text must be the same but for one thing the noise decides
# too: a parameter whose true value is 0 (the reference robot's `m13c`)
# is "set to 0" when its estimate comes out on the wrong side of 0 (in 9
# of the 15), and is then compared as 0.


def _within(d: _doc_numbers.Deviation) -> bool:
    if d.kind == "time":
        return True
    if d.kind == "exact":
        return d.amount == 0
    if d.kind == "stderr_ratio":
        lo, hi = TOLERANCE["stderr_ratio"]
        return lo <= d.amount <= hi
    if d.kind == "stderr":
        return d.amount <= K_STDERR * UNDERSTATED.get((d.section, d.name), 1.0)
    return d.amount <= TOLERANCE[d.kind]


def _assert_matches(doc: str, fresh: str) -> None:
    """The same text, and every number within its tolerance."""
    bad = [d for d in _doc_numbers.deviations(doc, fresh) if not _within(d)]
    assert not bad, "\n".join(
        f"{d.where} ({d.kind}): documented {d.doc}, fresh {d.fresh}, {d.amount:.3g}" for d in bad
    )


def test_doc_tables_match_a_fresh_run():
    # docs/identification.md quotes studies/identification.py; the
    # tables must be what a fresh run gives: the same text, every figure
    # within its uncertainty (above; the timing, the machine's, not at all).
    mod = _study()
    doc = (ROOT / "docs" / "identification.md").read_text(encoding="utf-8")
    block = doc.split(mod.BEGIN)[1].split(mod.END)[0].strip()
    results = {
        "Reference robot, 3 kg load": mod.study(twmr.RobotParams(), timing_runs=1),
        "Other robot (8 kg body, 2 kg load, rotor inertia, friction)": mod.study(
            mod.other_robot(), timing_runs=1
        ),
    }
    fresh = mod.tables(results).strip()
    # And the fresh run meets the targets on both robots: every
    # identified base parameter (the other robot's friction included)
    # within 2 %, with every noise seed; accelerations within 2 % (median);
    # the PFC designed from the identified robot tracks the paper scenario
    # on the true robot with RMS <= 0.025 m without falling; the log replays
    # bit-identically.
    for r in results.values():
        for row in r["table"]:
            if row["identified"] and row["name"] not in r["ident"].at_zero:
                if np.isfinite(row["error"]):
                    assert abs(row["error"]) <= 0.02, row
        assert all(max(v, 0 if np.isnan(f) else f) <= 0.02 for v, f in r["seeds"])
        assert r["accel"]["median_vector"] < 0.02
        assert not r["paper"]["fallen"] and r["paper"]["rms_position_error"] <= 0.025
        assert all(r["replay"].values())

    _assert_matches(block, fresh)


def test_doc_more_robots_table_matches_a_fresh_run():
    # The table of the two further robots in docs/identification.md (where
    # the 2 % is not met, said there) is what a fresh run gives (four 30 s
    # logs, eight identifications: a few seconds).
    mod = _study()
    doc = (ROOT / "docs" / "identification.md").read_text(encoding="utf-8")
    block = doc.split(mod.MORE_BEGIN)[1].split(mod.MORE_END)[0].strip()
    _assert_matches(block, mod.more_table().strip())


def test_a_mujoco_log_identifies_within_5_percent():
    # MuJoCo's rigid bodies and contacts, not twmr's equations, make the log
    # (encoder counts and gyro noise applied to its trajectory): every base
    # parameter the log identifies, friction included, within 5 %, and the
    # PFC designed from it tracks the paper scenario in MuJoCo (RMS <= 0.025 m).
    pytest.importorskip("mujoco")
    r = _study().mujoco_study(OTHER)
    for row in r["table"]:
        if row["identified"] and row["name"] not in r["ident"].at_zero:
            assert abs(row["error"]) <= 0.05, row
    assert r["accel"]["median_vector"] < 0.02
    assert not r["paper"]["fallen"] and r["paper"]["rms_position_error"] <= 0.025


def test_a_noisy_pitch_estimate_needs_the_gyro(other_log):
    # 0.002 rad of white noise on the logged pitch becomes ~0.5 rad/s^2 of
    # noise in its filtered second derivative (noise gain 262 /s^2), an
    # error in the variables that wrecks the fit; the gyro's integral has
    # no such noise (0.01 rad/s, integrated), so pitch_from="gyro" keeps the
    # identified inertial parameters within 5 %.
    _, prior = other_log
    sc = twmr.scenarios.excitation(params=OTHER).replace(pitch_noise=0.002)
    log = twmr.log.result_log(twmr.simulate(sc, twmr.PfcController(prior)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", idn.ExcitationWarning)
        ident = twmr.identify(log, prior=prior, pitch_from="gyro")
        true = idn.base_parameters(OTHER)
        for i, n in enumerate(idn.BASE):
            if ident.identified[i] and n not in ("b_w", "c_w", "b_a", "c_a"):
                assert abs(ident.value[i] - true[i]) <= 0.05 * abs(true[i]), n
        with pytest.raises(twmr.exceptions.NumericalError):
            twmr.identify(log, prior=prior, pitch_from="angle")


def test_a_log_too_long_is_refused_before_work(monkeypatch, other_log):
    # The regressor holds 60 numbers per row: a log beyond MAX_ROWS is refused
    # with a clear error instead of exhausting memory.
    log, prior = other_log
    monkeypatch.setattr(idn, "MAX_ROWS", len(log) - 1)
    with pytest.raises(twmr.exceptions.InputError, match="rows, more than"):
        twmr.identify(log, prior=prior)


def test_the_excitation_scenario_file_is_the_excitation_scenario(tmp_path):
    # examples/excitation.toml (kind = "excitation") is twmr.scenarios.excitation(),
    # and `twmr simulate --log` writes a log that identify reads.
    spec = twmr.load_scenario(ROOT / "examples" / "excitation.toml")
    assert spec.scenario == twmr.scenarios.excitation()
    out = _cli(
        "simulate",
        str(ROOT / "examples" / "excitation.toml"),
        "--log",
        str(tmp_path / "run.csv"),
        "--quiet",
    )
    assert out.returncode == 0, out.stderr
    assert len(twmr.read_log(tmp_path / "run.csv")) == 30000
