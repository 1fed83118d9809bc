"""The design map (twmr.analysis) and the python-control interop."""

import math

import numpy as np
import pytest

import twmr
from twmr import analysis


@pytest.fixture(scope="module")
def dmap():
    return analysis.design_map(
        t_clrt=[0.2, 0.4, 0.6], output_weights=[(1.0, 1.0), (1.0, 0.1)], n_b=(1, 2, 3)
    )


def test_design_map_agrees_with_the_single_design_analysis(dmap):
    for o in ({"n_h": 2, "n_b": 3, "t_clrt": 0.4}, {"n_h": 3, "n_b": 3, "t_clrt": 0.2}):
        ref = analysis.pfc_closed_loop_poles(o)
        idx = dmap.index(o["n_h"], o["n_b"], o["t_clrt"], (1.0, 1.0))
        assert dmap.radius_model[idx] == pytest.approx(ref["spectral_radius_model"], rel=1e-12)
        assert dmap.radius_plant[idx] == pytest.approx(ref["spectral_radius_plant"], rel=1e-12)
    # n_B > 2 n_h has no gains.
    assert np.isnan(dmap.radius_plant[dmap.index(1, 3, 0.4, (1.0, 1.0))])


def test_printed_design_is_unstable_and_the_others_stable_in_the_map(dmap):
    printed = dmap.index(3, 3, 0.2, (1.0, 1.0))
    assert dmap.radius_model[printed] == pytest.approx(1.0018, abs=1e-4)
    # The eigenvalue of 1.0017-1.0018 per tick is a growth of about 1.8 /s.
    assert dmap.decay_rate("model")[printed] == pytest.approx(1.8, abs=0.1)
    # The design of preset="ideal" (the former default) is stable ...
    ideal = dmap.index(2, 3, 0.4, (1.0, 1.0))
    assert dmap.radius_plant[ideal] < 1 and dmap.radius_plant_no_margin[ideal] < 1
    # ... but a model B3 20 % low makes it unstable; T_CLRT = 0.6 s, the
    # design of twmr's default (either weights), is not.
    assert dmap.radius_worst[ideal] > 1
    for w in ((1.0, 1.0), (1.0, 0.1)):
        assert dmap.radius_worst[dmap.index(2, 3, 0.6, w)] < 1, w
    # The worst case includes the nominal one.
    ok = ~np.isnan(dmap.radius_worst)
    assert np.all(dmap.radius_worst[ok] >= dmap.radius_plant[ok])


def test_recommendation_for_the_paper_load_is_the_ideal_preset():
    # Without integral action the rule takes the smallest static offset over
    # the designs robust to B3 errors of +-10 %: the design of
    # preset="ideal" (twmr's default before the robot-ready one).
    rec = analysis.recommend_design(load_mass=3.0)
    assert rec["options"] == {
        "n_h": 2,
        "n_b": 3,
        "t_clrt": 0.4,
        "output_weights": (1.0, 1.0),
        "b3_scale": 1.15,
    }
    assert rec["worst_decay_rate"] <= -1.0 and rec["decay_rate"] <= rec["worst_decay_rate"]
    # ... which is what PfcController(preset="ideal") builds.
    ideal, chosen = (
        twmr.PfcController(twmr.RobotParams(), preset="ideal"),
        twmr.PfcController(twmr.RobotParams(), preset="ideal", **rec["options"]),
    )
    np.testing.assert_array_equal(ideal.gains()["kx"], chosen.gains()["kx"])
    # With the disturbance state (offset_free=True) the offset is gone
    # for every design, so the rule asks for robustness to B3 errors of
    # +-20 % and takes the fastest: the slower reference trajectory of
    # T_CLRT = 0.6 s, that of preset="offset_free" and of the default.
    fast = analysis.recommend_design(load_mass=3.0, offset_free=True, t_clrt=[0.4, 0.5, 0.6, 0.7])
    assert fast["options"]["t_clrt"] == 0.6 and fast["worst_decay_rate"] <= -1.0
    assert fast["options"]["offset_free"] == "disturbance"
    for preset in ("offset_free", "default"):
        c = twmr.PfcController(twmr.RobotParams(), preset=preset)
        assert c.gains()["coincidence_points"] == [300, 600]
    with pytest.raises(twmr.exceptions.InputError):
        analysis.recommend_design(min_worst_decay=1e3, t_clrt=[0.4])
    with pytest.raises(twmr.exceptions.InputError):
        analysis.recommend_design(objective="cheap")


def test_design_map_figure(tmp_path, dmap):
    path = tmp_path / "map.png"
    analysis.plot_design_map(dmap, str(path), marks={"printed": {"n_h": 3, "t_clrt": 0.2}})
    assert path.stat().st_size > 10_000


def test_plant_converts_to_a_python_control_statespace():
    control = pytest.importorskip("control")
    plant = twmr.Plant()
    x0, tau0 = plant.equilibrium()
    a, b = plant.linearize(x0, tau0)
    sys = analysis.to_statespace(a, b)
    assert isinstance(sys, control.StateSpace)
    assert (sys.nstates, sys.ninputs, sys.noutputs) == (8, 3, 8)
    assert sys.isctime()
    np.testing.assert_allclose(
        np.sort_complex(sys.poles()), np.sort_complex(np.linalg.eigvals(a)), atol=1e-9
    )
    # The balanced robot is open-loop unstable: one real pole in the right half plane.
    assert max(p.real for p in sys.poles()) > 1.0
    # Named signals: the pitch response to the right wheel motor.
    sub = sys["theta_p", "tau_r"]
    assert (sub.ninputs, sub.noutputs) == (1, 1)
    assert analysis.plant_statespace().nstates == 8


def test_margins_of_the_cascade_pitch_loop_with_python_control():
    control = pytest.importorskip("control")
    # With SPADO the pitch is a double integrator, theta_p'' = u; the cascade's
    # PD (K_pp = 100, K_dp = 20) closes it. Loop L(s) = (K_dp s + K_pp) / s^2.
    pitch = analysis.to_statespace([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], [[1.0, 0.0]])
    loop = control.tf([20.0, 100.0], [1.0]) * control.ss2tf(pitch)
    gm, pm, _, wc = control.margin(loop)
    w2 = (400 + math.sqrt(400**2 + 4 * 100**2)) / 2  # |K_pp + j K_dp w| = w^2
    assert wc == pytest.approx(math.sqrt(w2), rel=1e-4)
    assert pm == pytest.approx(math.degrees(math.atan2(20 * math.sqrt(w2), 100)), rel=1e-4)
    # The LQR's discrete loop from its own model: the closed loop is stable.
    d = twmr.LqrController().design()
    ol = analysis.to_statespace(d["a"], d["b"], np.atleast_2d(d["k"]), dt=d["dt"])
    assert ol.isdtime()
    cl = control.feedback(ol, 1)
    assert np.abs(cl.poles()).max() < 1.0


def test_to_statespace_checks_shapes():
    with pytest.raises(twmr.exceptions.InputError):
        analysis.to_statespace(np.eye(3), np.ones((2, 1)))


def test_design_doc_table_matches_a_fresh_run():
    from pathlib import Path

    import _docs

    root = Path(__file__).resolve().parents[1]
    design_study = _docs.study("design")
    doc = (root / "docs" / "design.md").read_text(encoding="utf-8")
    assert design_study.linear_table(twmr.RobotParams()).strip() in doc
    for fig in ("design_map.png",):
        assert (root / "docs" / "figures" / fig).stat().st_size > 10_000
