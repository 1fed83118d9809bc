"""Reliability: stability over model error, load and pushes; faults survived;
the output contract from Python; thread safety; docs/reliability.md's claims
(its tables and numbers: ``python -m studies --write reliability``)."""

import concurrent.futures
import math
from pathlib import Path

import _docs
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import twmr
from twmr.exceptions import TwmrError

# Every mass, length and inertia of the controller's model carries its own
# relative error (the load mass is not in the model at all).
N_ERRORS = twmr.analysis.N_MODEL_ERRORS


@given(
    load=st.floats(0.0, 5.0),
    errors=st.lists(st.floats(-0.10, 0.10), min_size=N_ERRORS, max_size=N_ERRORS),
    impulse=st.floats(-5.0, 5.0),
    push_time=st.floats(1.0, 16.0),
)
def test_default_pfc_is_robust_to_load_model_error_and_pushes(load, errors, impulse, push_time):
    # The reliability property where it holds: the robot balanced at rest with
    # a load of 0-5 kg its model does not contain, every mass, length and
    # inertia of the model wrong by up to 10 percent, and a push of up to
    # 5 N s during the motion. The default PFC must not fall and must end
    # within 0.05 m of the target. (docs/reliability.md's seeded cases go
    # further, to 20 percent and +-10 degrees of initial pitch offset, where
    # preset="ideal", without integral action, misses some.)
    truth = twmr.RobotParams(load_mass=load)
    sc = twmr.scenarios.paper(load_mass=load).replace(
        events=(twmr.Push(time=push_time, force=impulse / 0.1, duration=0.1),)
    )
    r = twmr.simulate(sc, twmr.PfcController(twmr.analysis.perturbed_model(truth, errors)))
    assert not r.fallen, r
    assert r.metrics()["final_position_error"] <= 0.05, r


SURVIVED = {
    "NaN burst 50 ms": twmr.SensorFault(time=5.0, duration=0.05, fault="nan"),
    "sensor freeze 20 ms": twmr.SensorFault(time=5.0, duration=0.02, fault="freeze"),
    "gyro bias 0.2 rad/s": twmr.SensorFault(time=0.0, duration=30.0, fault="gyro_bias", bias=0.2),
    "actuators at half the limit": twmr.ActuatorLimit(time=0.0, duration=30.0, factor=0.5),
    "load dropped": twmr.LoadChange(time=8.0, mass=0.0),
    "2 kg more grabbed": twmr.LoadChange(time=8.0, mass=5.0),
}


@pytest.mark.parametrize("preset", ["default", "ideal"])
@pytest.mark.parametrize("name", list(SURVIVED))
def test_faults_both_pfcs_survive(name, preset):
    r = twmr.simulate(
        twmr.scenarios.paper().replace(events=(SURVIVED[name],)),
        twmr.PfcController(preset=preset),
    )
    assert not r.fallen, r
    assert np.all(np.isfinite(r.tau)) and np.all(np.abs(r.tau[:, :2]) <= 1.25)
    if name.startswith("NaN"):
        assert not r.status["ok"] and r.status["bad_measurement"]


def test_one_tick_delay_is_survived():
    r = twmr.simulate(twmr.scenarios.paper().replace(one_tick_delay=True), twmr.PfcController())
    assert not r.fallen and r.metrics()["final_position_error"] <= 0.05


def test_a_freeze_it_does_not_survive_is_reported_not_hidden():
    # A frozen sensor gives finite, plausible values; at 7.5 m/s the
    # controller acts on a stale state for 200 ms and falls, but the channel
    # monitor names the freeze (docs/faults.md).
    fault = twmr.SensorFault(time=5.0, duration=0.2, fault="freeze")
    r = twmr.simulate(twmr.scenarios.paper().replace(events=(fault,)), twmr.PfcController())
    assert r.fallen and r.status["frozen"] and not r.status["ok"]


def test_an_encoder_dropout_is_dead_reckoned_through():
    # 100 ms of encoders holding their last value with zero rates: flagged,
    # and survived on dead reckoning from the IMU; without it the PFC for
    # exact measurements (preset="ideal") falls. The default's slip
    # detection bridges the stop even without dead reckoning (the encoders'
    # speed falls to 0 at once, a locked wheel to it: d and d' come from its
    # estimate).
    fault = twmr.SensorFault(time=5.0, duration=0.1, fault="encoder_dropout")
    sc = twmr.scenarios.paper().replace(events=(fault,))
    for o in ({"preset": "ideal"}, {}, {"dead_reckoning": False}):
        r = twmr.simulate(sc, twmr.PfcController(**o))
        assert not r.fallen and r.status["encoders_stale"], o
        assert r.metrics()["final_position_error"] <= 0.05, o
    off = twmr.simulate(sc, twmr.PfcController(preset="ideal", dead_reckoning=False))
    assert off.fallen and off.status["encoders_stale"]


@given(
    measured=st.lists(
        st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=8, max_size=8
    ),
    t=st.floats(allow_nan=True, allow_infinity=True),
)
def test_tick_output_contract_from_python(measured, t):
    for c in (
        twmr.PfcController(),
        twmr.PfcController(constraint="relay_51"),
        twmr.CascadeController(),
    ):
        c.reset(twmr.Trapezoid(start=0.5), np.zeros(8))
        tau = c.tick(t, measured)
        assert np.all(np.isfinite(tau))
        assert np.all(np.abs(tau[:2]) <= 1.25) and abs(tau[2]) <= 2.0
        if not (all(math.isfinite(v) for v in measured) and math.isfinite(t)):
            assert c.status["bad_measurement"]


@pytest.mark.parametrize(
    "call",
    [
        lambda: twmr.PfcController(n_h=0),
        lambda: twmr.PfcController(n_b=9),
        lambda: twmr.PfcController(ts=0.0),
        lambda: twmr.PfcController(ts=-1e-3),
        lambda: twmr.PfcController(t_clrt=math.nan),
        lambda: twmr.PfcController(output_weights=(1.0, -1.0)),
        lambda: twmr.PfcController(spado_m_n31=0.0),
        lambda: twmr.PfcController(twmr.RobotParams(load_mass=0.0), arm_kp=-1.0),
        lambda: twmr.PfcController(load_estimation="continuous", load_update_period=0),
        lambda: twmr.CascadeController(kpt=math.inf),
        lambda: twmr.Plant(twmr.RobotParams()).step(np.zeros(8), [0, 0, 0], 1e-3, "rk5"),
    ],
)
def test_configuration_errors_raise_at_construction(call):
    with pytest.raises(TwmrError) as info:
        call()
    assert isinstance(info.value, (ValueError, TypeError))
    assert type(info.value).__name__ != "PanicException"


def test_threads_give_bit_identical_results():
    # simulate releases the GIL; runs from several threads at once must not
    # interfere: each result equals the serial one to the bit.
    sc = twmr.scenarios.paper().replace(duration=5.0)
    c = twmr.PfcController()
    serial = twmr.simulate(sc, c)
    with concurrent.futures.ThreadPoolExecutor(max_workers=4) as pool:
        results = list(pool.map(lambda _: twmr.simulate(sc, c), range(8)))
    for r in results:
        assert r.state.tobytes() == serial.state.tobytes()
        assert r.tau.tobytes() == serial.tau.tobytes()


DOC = Path(__file__).resolve().parents[1] / "docs" / "reliability.md"
reliability_study = _docs.study("reliability")
markers = _docs.markers


def _rows(table):
    return [[c.strip() for c in line.strip("|").split("|")] for line in table.splitlines()[2:]]


def _n(cell):
    return int(cell.split("/")[0])


def test_reliability_doc_faults_and_loads_are_a_fresh_run():
    # The cheaper parts of the study (the grid and the ablations are checked
    # by `python -m studies --check reliability`): every text they write is
    # the page's.
    doc = markers.read(DOC)
    for part in reliability_study.PARTS:
        if part.name in ("faults", "largest"):
            for key, value in part.make(None).items():
                assert doc[f"reliability.{key}"] == markers.block_text(value), key


def test_reliability_doc_claims_hold():
    # The claims of the page about its own tables. The default tracks every
    # case of the grid, preset="ideal" every one at 10 % model error with
    # offsets up to 5 degrees, no PFC case falls, the cascade tracks none
    # and stays up in all; each change undone costs preset="ideal" cases at
    # its level and the default none.
    doc = markers.read(DOC)
    grid = {(r[0], r[1], r[2]): (_n(r[3]), _n(r[4])) for r in _rows(doc["reliability.grid"])}
    n = reliability_study.N
    for (name, err, pitch), (ok, up) in grid.items():
        if name == "PFC (default)":
            assert ok == n, (err, pitch)
        elif name.startswith("PFC ideal"):
            assert ok == n or (err, pitch) not in {
                (e, p) for e in ("+-0 %", "+-10 %") for p in ("+-0 deg", "+-5 deg")
            }
        else:
            assert ok == 0 and up == n, (name, err, pitch)
        assert up == n, (name, err, pitch)
    for label, err, pitch, default, ideal in _rows(doc["reliability.ablations"]):
        assert _n(default) == n, label
        assert _n(ideal) < grid["PFC ideal (former default)", err, pitch][0], label
    # Faults: both PFCs survive every fault but the 200 ms freeze, at which
    # every controller falls; the default ends closer than preset="ideal"
    # after a load change mid-run.
    faults = {r[0]: r[1:] for r in _rows(doc["reliability.faults"])}
    for fault, cells in faults.items():
        fell = [c.startswith("falls") for c in cells]
        assert fell == [fault == "sensor freeze, 200 ms"] * 3, fault
    for change in ("drop", "grab"):
        assert float(doc[f"reliability.{change}_default"]) < float(
            doc[f"reliability.{change}_ideal"]
        )
    # Pushes: the cascade absorbs larger ones than either PFC, the default
    # larger than preset="ideal" (the shares of the cascade's impulse).
    largest = {r[0]: [float(x) for x in r[1:]] for r in _rows(doc["reliability.largest"])}
    for name in ("PFC (default)", "PFC ideal (former default)"):
        assert all(p < c for p, c in zip(largest[name][2:], largest["cascade"][2:], strict=True))
    lo_default = float(doc["reliability.push_default"].split("-")[0])
    hi_ideal = float(doc["reliability.push_ideal"].split("-")[1])
    assert lo_default > hi_ideal
