"""The closed-loop simulator: :func:`simulate` and :func:`simulate_batch`.

The runs are in Rust with the GIL released; each returns a
:class:`twmr.SimResult`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from twmr._rust import core as _core
from twmr.controllers import PfcController, _Controller
from twmr.exceptions import InputError, InputTypeError
from twmr.result import SimResult
from twmr.scenario import Scenario


def simulate(scenario: Scenario, controller: _Controller | None = None) -> SimResult:
    """Run ``scenario`` in closed loop with (a copy of) ``controller``
    (default: ``PfcController()``).

    The whole run is in Rust with the GIL released: the plant at
    ``scenario.physics_dt`` (RK4 by default), the controller at its period
    with zero-order hold, logging every tick. The controller object you pass
    is not changed. A controller built without a model believes the
    scenario's robot without its load (:meth:`PfcController.for_robot`), as a
    scenario file's controller believes the file's robot; the belief is in the
    result's ``controller`` (its repr) and ``controller_model``.

    Raises
    ------
    twmr.exceptions.InputError, twmr.exceptions.ConfigError
        An invalid scenario (the message names the field).
    twmr.exceptions.InputTypeError
        ``scenario`` is not a :class:`Scenario`, or ``controller`` not a twmr
        controller (a name such as ``"pfc"`` is not one).
    """
    if controller is None:
        controller = PfcController()
    if not isinstance(scenario, Scenario):
        raise InputTypeError(f"`scenario` must be a twmr.Scenario, got {type(scenario).__name__}")
    if not isinstance(controller, _Controller):
        raise InputTypeError(
            "`controller` must be a twmr controller (e.g. twmr.PfcController() or "
            f"twmr.CascadeController()), got {type(controller).__name__} {controller!r}"
        )
    controller = controller.for_robot(scenario.params)
    return _result(_core.simulate(scenario.to_dict(), controller), scenario, controller)


def simulate_with_wheels(scenario: Scenario, controller: Any) -> tuple[SimResult, Any]:
    """:func:`simulate` and the true wheel angles and rates of each tick
    (n x 4 ndarray, ``[alpha_r, alpha_l, alpha_r', alpha_l']``) with the slip
    contact (``scenario.friction``; :mod:`twmr.sensing`), ``None`` with rolling
    contact, where they follow from the state."""
    ctrl = controller.for_robot(scenario.params)
    out = _core.simulate(scenario.to_dict(), ctrl)
    return _result(out, scenario, ctrl), out["wheels"]


def _result(out: dict[str, Any], scenario: Scenario, controller: Any) -> SimResult:
    """A :class:`SimResult` from the simulator's dict of arrays."""
    return SimResult(
        t=out["t"],
        command=out["command"],
        state=out["state"],
        pose=out["pose"],
        tau=out["tau"],
        tau_command=out["tau_command"],
        f_d=out["f_d"],
        u_pfc=out["u_pfc"],
        u_limited=out["u_limited"],
        estimates=out["estimates"],
        load_estimate=out["load_estimate"],
        fallen=bool(out["fallen"]),
        fall_time=out["fall_time"],
        status=dict(out["status"]),
        shaping=dict(out["shaping"]),
        f_limit=float(out["f_limit"]),
        scenario=scenario,
        controller=repr(controller),
        controller_kind=controller._kind,
        controller_options=controller.options,
        controller_model=controller.model,
    )


def simulate_batch(
    scenarios: Sequence[Scenario], controllers: Any, *, threads: int | None = None
) -> list[SimResult]:
    """Run many scenarios in Rust on ``threads`` threads (default: all cores)
    with the GIL released. ``controllers`` is one controller for every
    scenario, or one per scenario. The results (:class:`twmr.SimResult`) are
    bit-identical to calling :func:`twmr.simulate` on each, whatever the
    thread count. A controller built without a model believes each
    scenario's robot without its load, as in :func:`twmr.simulate`.
    """
    if isinstance(scenarios, (str, bytes)) or not isinstance(scenarios, Iterable):
        raise InputTypeError(
            f"`scenarios` must be a sequence of twmr.Scenario, got {type(scenarios).__name__}"
        )
    scs = list(scenarios)
    for i, s in enumerate(scs):
        if not isinstance(s, Scenario):
            raise InputTypeError(
                f"`scenarios[{i}]` must be a twmr.Scenario, got {type(s).__name__}"
            )
    one = isinstance(controllers, str) or not isinstance(controllers, Iterable)
    ctrls = [controllers] * len(scs) if one else list(controllers)
    for c in ctrls:
        if not isinstance(c, _Controller):
            raise InputTypeError(
                "`controllers` must be a twmr controller (e.g. twmr.PfcController()) or one "
                f"per scenario, got {type(c).__name__} {c!r}"
            )
    if len(ctrls) != len(scs):
        raise InputError(
            f"`controllers` must be one controller or one per scenario ({len(scs)}), "
            f"got {len(ctrls)}"
        )
    # As simulate: a controller without a model believes each scenario's robot.
    ctrls = [c.for_robot(s.params) for c, s in zip(ctrls, scs, strict=True)]
    outs = _core.simulate_batch([s.to_dict() for s in scs], ctrls, threads)
    return [_result(o, s, c) for o, s, c in zip(outs, scs, ctrls, strict=True)]
