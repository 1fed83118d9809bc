"""Linear analysis of PFC designs, the design map, and python-control interop.

With the internal model realigned to the measured state every tick and a
constant command, the PFC law (32)/(36) is ``u = K x + const`` with
``K = kx - C^T ky``, so the closed loop is ``x[k+1] = (A + B K) x[k] + const``.
Its eigenvalues (per tick, in the z-plane) decide stability: every magnitude
must be below 1.

- :func:`pfc_closed_loop_poles`: the eigenvalues of one design.
- :func:`design_map`, :func:`recommend_design`, :func:`plot_design_map`:
  which designs stabilize a robot over ``n_h``, ``n_B``, ``T_CLRT`` and the
  output weights, with and without the ``B3`` margin and under ``B3`` errors,
  and the design chosen from it (``docs/design.md``).
- :func:`to_statespace`, :func:`plant_statespace`: ``control.StateSpace``
  objects for python-control (optional dependency).
- :func:`steady_turn_pitch`: the balance pitch of a steady turn, with or
  without the nonholonomic terms of the model (``docs/turning.md``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from twmr._checks import optional_module
from twmr.controllers import PfcController
from twmr.exceptions import InputError
from twmr.params import RobotParams
from twmr.plant import Plant


def _pitch_translation_model(
    params: RobotParams, ts: float, theta_p: float, theta_a: float
) -> tuple[np.ndarray, np.ndarray]:
    # The (d, theta_p) pair of the plant linearized at (theta_p, theta_a), with
    # the pitch acceleration as input: eliminating f_d between the d and
    # theta_p rows of (5) gives
    # (R m11 + m31) d'' = a1 theta_p - b1 - (m33 + R m13) theta_p''.
    plant = Plant(params)
    m = plant.mass_matrix([0.0, 0.0, theta_p, theta_a])
    r = params.wheel_radius
    den = r * m[0, 0] + m[2, 0]
    a = np.eye(4)
    a[0, 2] = a[1, 3] = ts
    a[2, 1] = ts * plant.a1 / den
    b = np.array([0.0, 0.0, -ts * (m[2, 2] + r * m[0, 2]) / den, ts])
    return a, b


def pfc_closed_loop_poles(
    controller_or_options: PfcController | dict[str, Any] | None = None,
    params: RobotParams | None = None,
) -> dict[str, Any]:
    """Closed-loop eigenvalues of a PFC configuration.

    Parameters
    ----------
    controller_or_options : PfcController or dict, optional
        A controller (its gains as they are now), or PfcController options; a
        controller is then built whose model is ``params`` (load known).
    params : RobotParams, optional
        The plant (default: the reference robot with the 3 kg load).

    Returns
    -------
    dict
        ``internal_model``: eigenvalues of ``A_M + B_M K`` on the controller's
        internal model; ``plant``: the same law on the plant's (d, theta_p)
        linearization at the nominal posture; ``spectral_radius_model`` and
        ``spectral_radius_plant``; ``stable`` (both radii below 1).
    """
    params = RobotParams() if params is None else params
    if isinstance(controller_or_options, PfcController):
        controller = controller_or_options
    else:
        controller = PfcController(params, **(controller_or_options or {}))
    g = controller.gains()
    c = np.zeros((2, 4))
    c[0, 0] = c[1, 1] = 1.0
    k = g["kx"] - c.T @ g["ky"]
    ts = controller.ts
    opts = controller.options
    posture = (opts.get("nominal_theta_p", 0.0), opts.get("nominal_theta_a", math.pi / 2))
    a_p, b_p = _pitch_translation_model(params, ts, *posture)
    eig_m = np.linalg.eigvals(g["a"] + np.outer(g["b"], k))
    eig_p = np.linalg.eigvals(a_p + np.outer(b_p, k))
    rho_m, rho_p = float(np.abs(eig_m).max()), float(np.abs(eig_p).max())
    return {
        "internal_model": eig_m,
        "plant": eig_p,
        "spectral_radius_model": rho_m,
        "spectral_radius_plant": rho_p,
        "stable": rho_m < 1.0 and rho_p < 1.0,
    }


#: The masses, lengths and inertias of a model that robustness studies perturb
#: (gravity, gear ratios, limits and friction are taken as known; the load mass
#: is what the observers must find).
MODEL_FIELDS: tuple[str, ...] = (
    "wheel_radius", "wheel_mass", "wheel_spin_inertia", "wheel_diametral_inertia",
    "body_mass", "body_com_height", "body_inertia", "arm_joint_height", "arm_mass",
    "arm_com_length", "arm_inertia", "load_distance",
)  # fmt: skip
#: How many relative errors :func:`perturbed_model` takes (inertias count 3).
N_MODEL_ERRORS = len(MODEL_FIELDS) + 4


def perturbed_model(
    truth: RobotParams, errors: Sequence[float] | np.ndarray, *, load_mass: float = 0.0
) -> RobotParams:
    """The model a controller believes: every field of :data:`MODEL_FIELDS`
    scaled by ``1 + e`` with its own relative error ``e`` (each inertia
    component too, in order), and the load replaced by ``load_mass``. The
    result is built with ``allow_implausible=True``: independent errors need
    not keep the inertias physically consistent, and a belief need not be.

    Raises
    ------
    twmr.exceptions.InputError
        ``errors`` does not have :data:`N_MODEL_ERRORS` entries.
    """
    if len(errors) != N_MODEL_ERRORS:
        raise InputError(f"`errors` must have {N_MODEL_ERRORS} entries, got {len(errors)}")
    it = iter(errors)
    changes: dict[str, Any] = {}
    for f in MODEL_FIELDS:
        v = getattr(truth, f)
        if isinstance(v, tuple):
            changes[f] = tuple(x * (1 + next(it)) for x in v)
        else:
            changes[f] = v * (1 + next(it))
    # Independent errors can break the plausibility check (the reference
    # wheel is a thin disc, I_ws = 2 I_wd exactly): a belief need not be a
    # robot that exists, so the check is off for it.
    return truth.replace(load_mass=load_mass, allow_implausible=True, **changes)


# --- Design analysis: which PFC designs stabilize, and a recommendation ------

_C_OUT = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


@dataclasses.dataclass(frozen=True)
class DesignMap:
    """Closed-loop spectral radii (per tick) of a grid of PFC designs.

    Every radius array has the shape
    ``(len(n_h), len(n_b), len(t_clrt), len(output_weights))``; ``NaN`` marks a
    design whose gains do not exist (``n_B > 2 n_h``, coincidence points that
    coincide). Radii below 1 are stable; :meth:`decay_rate` turns them into
    the slowest decay rate ``ln(radius) / Ts`` (1/s, negative when stable).

    Attributes
    ----------
    radius_model : ndarray
        The law on the controller's own internal model (its ``B3`` carries the
        margin ``b3_scale``).
    radius_plant : ndarray
        The same law on the robot's ``(d, theta_p)`` linearization.
    radius_plant_no_margin : ndarray
        As ``radius_plant`` for ``b3_scale = 1`` (the model's ``B3`` exactly
        the robot's).
    radius_worst : ndarray
        The largest ``radius_plant`` over the model ``B3`` errors
        ``b3_errors`` (the model's ``B3`` is ``b3_scale (1 + e)`` times the
        robot's).
    offset : ndarray
        The steady position offset (m) the law leaves on the robot for a
        constant unit error (1 m/s^2) in the translational acceleration, the
        kind of error a wrong model leaves, without integral action
        (``offset_free="off"``): this static sensitivity then sets the final
        error under model error (the default). With the disturbance state
        (``offset_free="disturbance"``) the fixed point has no offset.
    """

    n_h: tuple[int, ...]
    n_b: tuple[int, ...]
    t_clrt: np.ndarray
    output_weights: tuple[tuple[float, float], ...]
    b3_scale: float
    b3_errors: np.ndarray
    ts: float
    radius_model: np.ndarray
    radius_plant: np.ndarray
    radius_plant_no_margin: np.ndarray
    radius_worst: np.ndarray
    offset: np.ndarray

    def decay_rate(self, which: str = "plant") -> np.ndarray:
        """``ln(radius) / Ts`` (1/s) of ``radius_<which>``: ``"model"``,
        ``"plant"``, ``"plant_no_margin"`` or ``"worst"``."""
        r = getattr(self, f"radius_{which}")
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.asarray(np.log(r) / self.ts)

    def index(
        self, n_h: int, n_b: int, t_clrt: float, output_weights: Sequence[float]
    ) -> tuple[int, int, int, int]:
        """The array index of a design on the grid (``t_clrt`` nearest)."""
        w = tuple(float(v) for v in output_weights)
        return (
            self.n_h.index(n_h),
            self.n_b.index(n_b),
            int(np.argmin(np.abs(self.t_clrt - t_clrt))),
            self.output_weights.index(w),
        )


def _law_radii(
    params: RobotParams, a_p: np.ndarray, b_p: np.ndarray, options: dict[str, Any]
) -> tuple[float, float, float]:
    # (radius on the internal model, radius on the plant, static offset).
    try:
        controller = PfcController(params, **options)
    except ValueError:
        return math.nan, math.nan, math.nan
    g = controller.gains()
    k = g["kx"] - _C_OUT.T @ g["ky"]
    rho_m = float(np.abs(np.linalg.eigvals(g["a"] + np.outer(g["b"], k))).max())
    a_cl = a_p + np.outer(b_p, k)
    rho_p = float(np.abs(np.linalg.eigvals(a_cl)).max())
    # x = A_cl x + w with w a unit acceleration error in d' per tick.
    w = np.array([0.0, 0.0, controller.ts, 0.0])
    try:
        offset = abs(float(np.linalg.solve(np.eye(4) - a_cl, w)[0]))
    except np.linalg.LinAlgError:
        offset = math.inf
    return rho_m, rho_p, offset


def design_map(
    params: RobotParams | None = None,
    n_h: Sequence[int] = (1, 2, 3),
    n_b: Sequence[int] = (1, 2, 3),
    t_clrt: Sequence[float] | np.ndarray | None = None,
    output_weights: Sequence[Sequence[float]] = ((1.0, 1.0), (1.0, 0.3), (1.0, 0.1)),
    *,
    b3_scale: float = 1.15,
    b3_errors: Sequence[float] | np.ndarray | None = None,
    **options: Any,
) -> DesignMap:
    """Map which PFC designs stabilize ``params`` (the robot with its load,
    known to the controller's model): the closed-loop radius over the number
    of coincidence points ``n_h``, basis functions ``n_b``, the response time
    ``t_clrt`` (s) and the output weights of (31), on the internal model and
    on the robot, with the ``B3`` margin ``b3_scale`` and without, and at its
    worst over model ``B3`` errors ``b3_errors`` (relative; default -20 % to
    +20 % in 5 % steps). ``options`` go to every :class:`PfcController` (e.g.
    ``ts``). About a second for the default grid.
    """
    params = RobotParams() if params is None else params
    t_grid = np.round(np.arange(0.2, 1.0001, 0.05), 6) if t_clrt is None else np.asarray(t_clrt)
    errors = np.linspace(-0.2, 0.2, 9) if b3_errors is None else np.asarray(b3_errors)
    weights = tuple((float(w[0]), float(w[1])) for w in output_weights)
    ts = float(options.get("ts", 1e-3))
    posture = (options.get("nominal_theta_p", 0.0), options.get("nominal_theta_a", math.pi / 2))
    a_p, b_p = _pitch_translation_model(params, ts, *posture)
    shape = (len(n_h), len(n_b), len(t_grid), len(weights))
    out = {k: np.full(shape, np.nan) for k in ("model", "plant", "no_margin", "worst", "offset")}
    for i, nh in enumerate(n_h):
        for j, nb in enumerate(n_b):
            for k, t in enumerate(t_grid):
                for m, w in enumerate(weights):
                    design = {**options, "n_h": nh, "n_b": nb, "t_clrt": float(t)}
                    design["output_weights"] = w
                    idx = (i, j, k, m)
                    rho_m, rho_p, offset = _law_radii(
                        params, a_p, b_p, {**design, "b3_scale": b3_scale}
                    )
                    out["model"][idx], out["plant"][idx] = rho_m, rho_p
                    out["offset"][idx] = offset
                    if math.isnan(rho_p):
                        continue
                    out["no_margin"][idx] = _law_radii(
                        params, a_p, b_p, {**design, "b3_scale": 1.0}
                    )[1]
                    worst = [
                        _law_radii(params, a_p, b_p, {**design, "b3_scale": b3_scale * (1 + e)})[1]
                        for e in errors
                    ]
                    out["worst"][idx] = max(worst + [rho_p])
    return DesignMap(
        n_h=tuple(int(v) for v in n_h),
        n_b=tuple(int(v) for v in n_b),
        t_clrt=t_grid,
        output_weights=weights,
        b3_scale=float(b3_scale),
        b3_errors=errors,
        ts=ts,
        radius_model=out["model"],
        radius_plant=out["plant"],
        radius_plant_no_margin=out["no_margin"],
        radius_worst=out["worst"],
        offset=out["offset"],
    )


def recommend_design(
    params: RobotParams | None = None,
    load_mass: float | None = None,
    *,
    offset_free: bool = False,
    objective: str | None = None,
    b3_error: float | None = None,
    b3_scales: Sequence[float] = (1.0, 1.15, 1.3),
    min_worst_decay: float = 1.0,
    t_clrt: Sequence[float] | np.ndarray | None = None,
    **map_options: Any,
) -> dict[str, Any]:
    """A robust PFC design for a robot carrying ``load_mass`` (kg; default:
    the load of ``params``).

    The rule: over the grid of :func:`design_map` (``T_CLRT`` from 0.2 s to
    1 s in 0.1 s steps unless ``t_clrt`` is given) and the ``B3`` margins
    ``b3_scales``, keep the designs whose closed loop on the robot decays at
    ``min_worst_decay`` (1/s) or faster for every model ``B3`` error within
    ``+-b3_error``; of those take

    - ``objective="offset"``: the smallest steady position offset under a
      constant model error (:attr:`DesignMap.offset`), i.e. the best final
      accuracy of a PFC without integral action;
    - ``objective="speed"``: the fastest nominal closed loop.

    With ``offset_free=True`` the design is for the PFC with its
    disturbance state (``offset_free="disturbance"`` of
    :class:`PfcController`, which the options then ask for), which removes
    the offset whatever the design, so only robustness and speed are left:
    the defaults are then ``objective="speed"`` and ``b3_error=0.2`` (what
    20 % errors on every mass, length and inertia of the model give, -20 %
    to +22 %). Without it (``offset_free=False``, the default: the PFC of the
    paper and twmr's default PFC) they are ``objective="offset"`` and
    ``b3_error=0.1`` (10 % errors: -11 % to +10 %).

    Returns
    -------
    dict
        ``options`` (for :class:`PfcController`: ``n_h``, ``n_b``,
        ``t_clrt``, ``output_weights``, ``b3_scale``, and
        ``offset_free="disturbance"`` with ``offset_free``), ``decay_rate`` and
        ``worst_decay_rate`` (1/s), ``radius_plant`` and ``radius_worst``
        (per tick), ``offset`` (m per m/s^2, of the law without its disturbance
        state), and ``candidates``, the number
        of designs that met the margin.

    Raises
    ------
    twmr.exceptions.InputError
        No design on the grid meets the margin, or an unknown ``objective``.
    """
    if objective is None:
        objective = "speed" if offset_free else "offset"
    if b3_error is None:
        b3_error = 0.2 if offset_free else 0.1
    if objective not in ("offset", "speed"):
        raise InputError(f"`objective` must be 'offset' or 'speed', got {objective!r}")
    params = RobotParams() if params is None else params
    if load_mass is not None:
        params = params.replace(load_mass=load_mass)
    steps = max(1, int(round(b3_error / 0.025)))
    errors = np.linspace(-b3_error, b3_error, 2 * steps + 1)
    grid = np.round(np.arange(0.2, 1.0001, 0.1), 6) if t_clrt is None else np.asarray(t_clrt)
    best: dict[str, Any] | None = None
    candidates = 0
    for scale in b3_scales:
        dm = design_map(params, t_clrt=grid, b3_scale=scale, b3_errors=errors, **map_options)
        worst = dm.decay_rate("worst")
        ok = np.nan_to_num(worst, nan=np.inf) <= -min_worst_decay
        candidates += int(ok.sum())
        if not ok.any():
            continue
        score = dm.offset if objective == "offset" else dm.decay_rate("plant")
        masked = np.where(ok, score, np.inf)
        idx = np.unravel_index(int(np.argmin(masked)), masked.shape)
        if best is None or masked[idx] < best["_score"]:
            best = {
                "options": {
                    "n_h": dm.n_h[idx[0]],
                    "n_b": dm.n_b[idx[1]],
                    "t_clrt": float(dm.t_clrt[idx[2]]),
                    "output_weights": dm.output_weights[idx[3]],
                    "b3_scale": float(scale),
                    **({"offset_free": "disturbance"} if offset_free else {}),
                },
                "decay_rate": float(dm.decay_rate("plant")[idx]),
                "worst_decay_rate": float(worst[idx]),
                "radius_plant": float(dm.radius_plant[idx]),
                "radius_worst": float(dm.radius_worst[idx]),
                "offset": float(dm.offset[idx]),
                "_score": float(masked[idx]),
            }
    if best is None:
        raise InputError(
            f"no PFC design on the grid decays at {min_worst_decay} 1/s over B3 errors "
            f"of +-{100 * b3_error:.0f} %"
        )
    del best["_score"]
    best["candidates"] = candidates
    return best


def plot_design_map(
    dm: DesignMap, path: str | None = None, *, marks: dict[str, dict[str, Any]] | None = None
) -> Any:
    """The design map as a figure: the slowest decay rate on the robot
    (``ln(radius)/Ts``, 1/s; below zero is stable) over ``T_CLRT`` for each
    ``n_h`` (panels) and ``n_B`` (colours), nominal (solid) and at its worst
    over the ``B3`` errors (dashed), for the first output weights; the last
    panel compares the output weights for ``n_h = 2, n_B = 3``. ``marks``
    names designs (PfcController options) to mark. Saved to ``path`` if
    given; returns the matplotlib figure.
    """
    import matplotlib

    if path is not None:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lo, hi = -8.0, 4.0
    nominal = np.clip(dm.decay_rate("plant"), lo, hi)
    worst = np.clip(dm.decay_rate("worst"), lo, hi)
    fig, axes = plt.subplots(1, len(dm.n_h) + 1, figsize=(4.0 * (len(dm.n_h) + 1), 3.6))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, nh in enumerate(dm.n_h):
        ax = axes[i]
        for j, nb in enumerate(dm.n_b):
            c = colours[j % len(colours)]
            ax.plot(dm.t_clrt, nominal[i, j, :, 0], color=c, label=f"n_B = {nb}")
            ax.plot(dm.t_clrt, worst[i, j, :, 0], color=c, ls="--")
        ax.set_title(f"n_h = {nh}, weights {dm.output_weights[0]}")
    ax = axes[-1]
    if 2 in dm.n_h and 3 in dm.n_b:
        i, j = dm.n_h.index(2), dm.n_b.index(3)
        for m, w in enumerate(dm.output_weights):
            c = colours[m % len(colours)]
            ax.plot(dm.t_clrt, nominal[i, j, :, m], color=c, label=f"weights {w}")
            ax.plot(dm.t_clrt, worst[i, j, :, m], color=c, ls="--")
        ax.set_title("n_h = 2, n_B = 3")
    for name, o in (marks or {}).items():
        nh, nb = o.get("n_h", 2), o.get("n_b", 3)
        if nh not in dm.n_h or nb not in dm.n_b:
            continue
        w = tuple(o.get("output_weights", (1.0, 1.0)))
        idx = dm.index(nh, nb, o.get("t_clrt", 0.4), w)
        panel = axes[dm.n_h.index(nh)] if idx[3] == 0 else axes[-1]
        panel.plot(dm.t_clrt[idx[2]], nominal[idx], "ko", ms=5)
        panel.annotate(name, (dm.t_clrt[idx[2]], nominal[idx]), textcoords="offset points",
                       xytext=(4, 6), fontsize=8)  # fmt: skip
    for ax in axes:
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_ylim(lo - 0.5, hi + 0.5)
        ax.set_xlabel("T_CLRT (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    axes[0].set_ylabel("slowest decay ln(radius)/Ts (1/s)")
    errs = 100 * np.abs(dm.b3_errors).max()
    fig.suptitle(
        f"PFC closed loop on the robot: solid nominal (B3 margin {dm.b3_scale}), dashed worst "
        f"over model B3 errors of +-{errs:.0f} % (clipped to [{lo:.0f}, {hi:.0f}]; "
        "above 0 unstable)",
        fontsize=9,
    )
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


# --- python-control interop ---------------------------------------------------

#: Names of the plant's states and inputs, in order.
STATE_NAMES: tuple[str, ...] = (
    "d", "phi_v", "theta_p", "theta_a", "d_dot", "phi_v_dot", "theta_p_dot", "theta_a_dot",
)  # fmt: skip
INPUT_NAMES: tuple[str, ...] = ("tau_r", "tau_l", "tau_a")


def _control() -> Any:
    return optional_module(
        "control",
        "twmr.analysis.to_statespace needs python-control: `pip install control` "
        "(or `pip install twmr[control]`)",
    )


def to_statespace(
    a: npt.ArrayLike,
    b: npt.ArrayLike,
    c: npt.ArrayLike | None = None,
    d: npt.ArrayLike | None = None,
    dt: float | None = 0,
    *,
    states: Sequence[str] | None = None,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    name: str | None = None,
) -> Any:
    """A ``control.StateSpace`` from ``(A, B)`` (e.g. ``Plant.linearize``) or a
    discrete model (``dt`` the period, s; 0 for continuous time, the
    default). ``C`` defaults to the identity (every state an output), ``D``
    to zero. For the plant's 8 states and 3 inputs, the names default to
    :data:`STATE_NAMES` and :data:`INPUT_NAMES`, so signals can be picked by
    name (``sys["theta_p", "tau_r"]``).

    Raises
    ------
    ImportError
        python-control is not installed (it is optional: ``pip install control``).
    twmr.exceptions.InputError
        The shapes do not fit.
    """
    ct = _control()
    a_ = np.atleast_2d(np.asarray(a, dtype=float))
    b_ = np.asarray(b, dtype=float)
    b_ = b_.reshape(-1, 1) if b_.ndim == 1 else b_
    n = a_.shape[0]
    if a_.shape != (n, n) or b_.shape[0] != n:
        raise InputError(f"A must be square and B have as many rows: got {a_.shape}, {b_.shape}")
    c_ = np.eye(n) if c is None else np.atleast_2d(np.asarray(c, dtype=float))
    if c_.shape[1] != n:
        raise InputError(f"C must have {n} columns, got {c_.shape}")
    d_ = np.zeros((c_.shape[0], b_.shape[1])) if d is None else np.asarray(d, dtype=float)
    d_ = np.atleast_2d(d_)
    if d_.shape != (c_.shape[0], b_.shape[1]):
        raise InputError(f"D must be {(c_.shape[0], b_.shape[1])}, got {d_.shape}")
    if states is None and n == len(STATE_NAMES):
        states = STATE_NAMES
    if inputs is None and b_.shape[1] == len(INPUT_NAMES) and n == len(STATE_NAMES):
        inputs = INPUT_NAMES
    if outputs is None and c is None and states is not None:
        outputs = states
    kw: dict[str, Any] = {}
    for key, v in (("states", states), ("inputs", inputs), ("outputs", outputs), ("name", name)):
        if v is not None:
            kw[key] = list(v) if key != "name" else v
    return ct.ss(a_, b_, c_, d_, dt, **kw)


def plant_statespace(
    params: RobotParams | None = None,
    state: npt.ArrayLike | None = None,
    tau: npt.ArrayLike | None = None,
    **kwargs: Any,
) -> Any:
    """The robot linearized at ``(state, tau)`` (default: balanced at rest,
    :meth:`Plant.equilibrium`) as a continuous-time ``control.StateSpace``
    with named states and inputs; ``kwargs`` go to :func:`to_statespace`."""
    plant = Plant(RobotParams() if params is None else params)
    if state is None or tau is None:
        x0, tau0 = plant.equilibrium()
        state = x0 if state is None else state
        tau = tau0 if tau is None else tau
    a, b = plant.linearize(state, tau)
    return to_statespace(a, b, name="twmr plant", **kwargs)


def steady_turn_pitch(
    params: RobotParams | None = None,
    yaw_rate: float = 0.0,
    psi: float = math.pi / 2,
    *,
    nonholonomic: bool = True,
) -> float:
    """The balance pitch ``theta_p`` (rad) of a steady turn at ``yaw_rate``
    (rad/s) with the arm at the absolute angle ``psi`` (rad; horizontal by
    default), at any constant speed.

    With every acceleration zero, the d row of the model gives the wheels'
    total axle torque ``tau_sum = -R_w s w^2`` (the nonholonomic ``-s phi'^2``,
    ``s = A sin theta_p + B sin psi``) and the pitch row
    ``-1/2 dm22/dtheta_p w^2 - g s = -tau_sum``, so ``theta_p`` solves
    ``s (g + R_w w^2) + 1/2 w^2 dm22/dtheta_p = 0``. ``nonholonomic=False``
    drops the ``R_w w^2`` (a naive Lagrangian of ``(d, phi_v)`` as holonomic
    coordinates, ``tau_sum = 0``). Derivation: ``tests/test_turning.py``.
    """
    p = RobotParams() if params is None else params
    a = p.body_mass * p.body_com_height + (p.arm_mass + p.load_mass) * p.arm_joint_height
    b = p.arm_mass * p.arm_com_length + p.load_mass * p.load_distance
    ibx, _, ibz = p.body_inertia
    iax, _, iaz = p.arm_inertia
    p22 = (
        ibx
        - ibz
        + p.body_mass * p.body_com_height**2
        + (p.arm_mass + p.load_mass) * p.arm_joint_height**2
    )
    q22 = iax - iaz + p.arm_mass * p.arm_com_length**2 + p.load_mass * p.load_distance**2
    bl = b * p.arm_joint_height
    w2 = float(yaw_rate) ** 2
    extra = p.wheel_radius * w2 if nonholonomic else 0.0

    def f(tp: float) -> float:
        s = a * math.sin(tp) + b * math.sin(psi)
        dm22 = p22 * math.sin(2 * tp) + q22 * math.sin(2 * psi) + 2 * bl * math.sin(tp + psi)
        return s * (p.gravity + extra) + 0.5 * dm22 * w2

    lo, hi = -1.4, 1.4
    if not f(lo) < 0.0 < f(hi):
        raise InputError(f"no balance pitch within +-{math.degrees(hi):.0f} deg")
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(mid) < 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-15:
            break
    return 0.5 * (lo + hi)
