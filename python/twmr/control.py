"""Controllers and the closed-loop simulator.

:class:`PfcController` is the paper's proposed method (Fig. 2), and
:class:`CascadeController` the conventional cascade PI/PD (Fig. 6). Both can be
stepped from Python (:meth:`~PfcController.reset`, :meth:`~PfcController.tick`)
against any plant, or run by :func:`simulate` entirely in Rust.
"""

from __future__ import annotations

import dataclasses
import json
import os
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from twmr import _core
from twmr.exceptions import ConfigError, InputTypeError, TwmrError
from twmr.params import RobotParams
from twmr.scenario import Command, Scenario

F64 = npt.NDArray[np.float64]


def _plain(v: Any) -> Any:
    """An option value in its canonical form: numpy scalars as Python scalars,
    arrays, lists and tuples as tuples, mappings with plain values."""
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    if isinstance(v, np.ndarray):
        return tuple(_plain(x) for x in v.tolist())
    if isinstance(v, (list, tuple)):
        return tuple(_plain(x) for x in v)
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def _default_model() -> RobotParams:
    # What the controller believes a priori: the reference robot without the
    # load (the load is what the observers must find).
    return RobotParams(load_mass=0.0)


class _Controller(_core.Controller):
    _kind = ""
    _model: RobotParams
    _options: dict[str, Any]
    _explicit_model: bool

    def __new__(cls, model: RobotParams | None = None, **options: Any) -> _Controller:
        explicit = model is not None
        model = _default_model() if model is None else model
        options = {k: _plain(v) for k, v in options.items()}
        obj = super().__new__(cls, cls._kind, model, options)
        obj._model = model
        obj._options = options
        obj._explicit_model = explicit
        return obj

    def __init__(self, model: RobotParams | None = None, **options: Any) -> None:
        pass

    @property
    def model(self) -> RobotParams:
        """The robot the controller believes (a priori)."""
        return self._model

    @property
    def options(self) -> dict[str, Any]:
        """The options given at construction (the rest are defaults), as plain
        Python values: numpy scalars become ``float``/``int``/``bool`` and
        sequences tuples, so they print, save and compare as given."""
        return dict(self._options)

    def reset(  # type: ignore[override]
        self, command: Command, initial_state: npt.ArrayLike | None = None
    ) -> None:
        """Start following ``command`` from ``initial_state`` (default: balanced
        at rest for the controller's model)."""
        if initial_state is None:
            from twmr.plant import Plant

            initial_state, _ = Plant(self._model).equilibrium()
        super().reset(command.to_dict(), initial_state)

    @property
    def explicit_model(self) -> bool:
        """Whether the controller was given its model. One that was not
        believes the reference robot without its load when stepped by hand,
        and the scenario's robot without its load in :func:`simulate`."""
        return self._explicit_model

    def for_robot(self, params: RobotParams) -> _Controller:
        """The controller :func:`simulate` runs on a scenario of the robot
        ``params``: this one if its model was given, else a copy with the
        same options believing ``params`` without its load (the load is what
        the observers find)."""
        if self._explicit_model:
            return self
        return type(self)(params.replace(load_mass=0.0), **self._options)

    def __repr__(self) -> str:
        parts = [f"{k}={v!r}" for k, v in self._options.items()]
        default = _default_model().to_dict()
        belief = {k: v for k, v in self._model.to_dict().items() if v != default[k]}
        if belief:
            # The belief is part of what the controller is: show where it
            # differs from the reference robot without its load.
            fields = ", ".join(f"{k}={v!r}" for k, v in {"load_mass": 0.0, **belief}.items())
            parts.append(f"model=RobotParams({fields})")
        return f"{type(self).__name__}({', '.join(parts)})"


class PfcController(_Controller):
    """The proposed method: SPADO + PFC + torque constraint conditions + RTOB,
    with the arm (47) and yaw (48) DOB + PD.

    Parameters
    ----------
    model : RobotParams, optional
        The robot the controller believes. Default: the reference robot with
        ``load_mass=0`` (the load is left for the observers to find).
    preset : {"default", "paper", "offset_free"}
        ``"paper"``: the method exactly as printed, every term beyond the
        paper off: n_h = 3, n_B = 3, T_CLRT = 0.2 s, no preview and no E_M in
        (32), E_M with the printed sign of (24), B3 of (45) without margin,
        condition (40), the RTOB (41)-(42) without the inertia-rate term and
        (43) unguarded (``a1_guard=0``), a1 and b1 into the model every tick
        (43)-(44), no load read from the initial posture, the printed
        ``-b1/a1`` of (49) and the printed observer gain ``g``. Kept, because
        the paper is silent: the realigned internal model and the safety
        guards of the load estimate (see ``load_estimation``).
        ``"offset_free"``: the default with the disturbance state
        (``offset_free="disturbance"``) and ``t_clrt=0.6``, the robust design
        that integral action makes the better one (``docs/comparison.md``:
        robustness map 99 % against the default's 85 %). Options given with
        a preset override it.
    n_h, n_b, t_clrt : int, int, float
        Coincidence points (30), basis functions (27), closed-loop response
        time (29) (s). Default 2, 3, 0.4.
    rounding : {"round", "floor", "ceil"}
        How the non-integer coincidence points (30) become ticks.
    preview : bool
        Use the future command at the coincidence points in (28) (default) or
        the current one as (32) does.
    affine : bool
        Include E_M (24) in the prediction (default) or drop it as (32) does.
    output_weights : (float, float)
        Weights of the position and pitch errors in (31).
    constraint : {"saturate", "paper_40", "relay_51"}
        Torque constraint conditions (38)-(40), (51).
    b3 : {"linearized", "paper_45"}
        B3 of the internal model: the linearized robot's ratio (default) or (45).
    e_m_sign : {"consistent", "paper_24"}
        The sign of b1 in E_M (24): ``-Ts b1/den`` (default; the balanced lean
        ``b1/a1`` is then an equilibrium of the model) or the printed
        ``+Ts b1/den``. Acts where E_M does, i.e. with ``affine`` on.
    offset_free : {"off", "disturbance", "disturbance_at_rest", "position_integral"}
        Integral action, not in the paper. ``"off"`` (default): none, as in
        the paper. ``"disturbance"``: the one-step prediction error of the
        internal model's ``d_dot`` row, filtered with ``offset_time_constant``
        (s, default 2), is added to E_M (24) in the prediction and moves the
        pitch command (49) to the lean at which the corrected model is at
        rest, so a wrong model leaves no steady position error; with
        ``t_clrt=0.6`` it is ``preset="offset_free"``.
        ``"disturbance_at_rest"``: updated only while the command is at rest;
        ``"position_integral"``: the same state integrated from the position
        error (both worse on the robustness map, ``docs/comparison.md``).
    offset_time_constant : float
        Time constant of ``offset_free`` (s, > 0).
    pitch_command : {"balanced", "paper_49"}
        The pitch command (49): ``den/a1 d''cmd + b1/a1`` (default, the lean
        that balances the load) or the printed ``- b1/a1``.
    observer_gain : {"exact", "printed"}
        The rate gain of every observer (SPADO (17), RTOB (41)-(42), the DOBs
        of (47)-(48)): ``(1 - exp(-g Ts))/Ts`` (default, exact for a held
        input) or the printed cut-off ``g`` (a bias of about ``g Ts/2`` of the
        inertial force while accelerating).
    load_estimation : {"latch_at_start", "continuous", "off"}
        How the RTOB's estimates (43)-(44) reach the model; with
        ``"continuous"``, ``load_update_period`` (ticks) and ``update_inertias``.
        Guards, not in the paper: with ``"continuous"`` an RTOB update is
        accepted only when its a1 is finite and > 0 (a1 (25) is positive for
        every robot, and (21), (49) divide by it); every load belief is
        clamped to 0-100 kg (a transient of (44) can imply any mass); and b1
        enters the model at the horizontal arm, ``psi = pi/2`` (the posture
        the arm loop (47) holds), not at the measured arm angle.
    load_from_initial_posture : bool
        Read the load from the balanced posture at reset.
    ts, spado_cutoff, rtob_cutoff_pitch, rtob_cutoff_arm, a1_guard
        Sampling period (s), observer cut-offs (rad/s), the guard of (43) on
        ``|sin theta_p|``.
    rtob_coriolis, rtob_friction, rtob_inertia_rate : bool
        RTOB model terms of (41)-(42): Coriolis, friction, and the rate of the
        inertia matrix ``(M' q')_i``, which makes the RTOB an exact momentum
        observer (default on; ``False`` gives (41)-(42) as printed, which is
        exact only for a constant ``M``).
    spado_m_n11, spado_m_n31, spado_m_n33 : float
        SPADO's nominal inertias (12), (16)-(17) given explicitly (default: the
        a priori model's at the nominal posture).
    realign : bool
        Realign the internal model to the measured state each tick (default) or
        run it independently (18).
    arm_kp, arm_kd, arm_cutoff, yaw_kp, yaw_kd, yaw_cutoff
        The DOB + PD loops (Table II).
    nominal_theta_p, nominal_theta_a
        Posture of the nominal inertias (12) (rad; default 0 and pi/2).

    Raises
    ------
    twmr.exceptions.ConfigError
        An unknown option or option value, or a PFC design without gains.
    """

    _kind = "pfc"

    @classmethod
    def paper(cls, model: RobotParams | None = None, **options: Any) -> PfcController:
        """The controller exactly as printed (see ``preset="paper"``)."""
        return cls(model, preset="paper", **options)

    def gains(self) -> dict[str, Any]:
        """The PFC gains in use: ``kx``, ``ky``, ``g``, ``u_aff``,
        ``coincidence_points``, ``alpha``, and the internal model ``a``, ``b``."""
        g = self.pfc_gains()
        assert g is not None
        return g


class CascadeController(_Controller):
    """The conventional method: cascade PI/PD with phase lead and SPADO (Fig. 6).

    Parameters
    ----------
    model : RobotParams, optional
        As for :class:`PfcController`.
    kpp, kdp, kpt, kit : float
        Table II gains: pitch PD (100 /s^2, 20 /s), position PI (0.5 /s^2, 0.065).
    lead_alpha, lead_t1 : float
        Phase lead ``(1 + alpha T1 s) / (1 + T1 s)``: 2.04 and 1.75 s.
    **options
        The shared options of :class:`PfcController` (observers, arm and yaw
        loops, load estimation).
    """

    _kind = "cascade"


COLUMNS: list[tuple[str, str]] = [
    ("t", "s"),
    ("d", "m"),
    ("phi_v", "rad"),
    ("theta_p", "rad"),
    ("theta_a", "rad"),
    ("d_dot", "m/s"),
    ("phi_v_dot", "rad/s"),
    ("theta_p_dot", "rad/s"),
    ("theta_a_dot", "rad/s"),
    ("x", "m"),
    ("y", "m"),
    ("tau_r", "N m"),
    ("tau_l", "N m"),
    ("tau_a", "N m"),
    ("tau_r_cmd", "N m"),
    ("tau_l_cmd", "N m"),
    ("tau_a_cmd", "N m"),
    ("d_cmd", "m"),
    ("theta_p_cmd", "rad"),
    ("f_d", "N"),
    ("u_pfc", "rad/s^2"),
    ("u_limited", "rad/s^2"),
    ("a1", "N m"),
    ("b1", "N m"),
    ("tau_s_dis", "N m"),
    ("load_estimate", "kg"),
]
"""The columns of :meth:`SimResult.columns` (``to_csv``, ``to_pandas``) and their units."""

_ARRAYS = (
    "t",
    "command",
    "state",
    "pose",
    "tau",
    "tau_command",
    "f_d",
    "u_pfc",
    "u_limited",
    "estimates",
    "load_estimate",
)
_FORMAT = 2
"""Version of :meth:`SimResult.save`'s files: 2 added ``tau_command``."""
_SHAPES = {
    "t": 0,
    "command": 2,
    "state": 8,
    "pose": 2,
    "tau": 3,
    "tau_command": 3,
    "f_d": 0,
    "u_pfc": 0,
    "u_limited": 0,
    "estimates": 3,
    "load_estimate": 0,
}
MAX_LOAD_BYTES = 4 * 10**9
"""The most bytes :meth:`SimResult.load` decompresses (a run of the longest
duration the simulator allows, ``twmr_core::sim::MAX_TICKS`` ticks, takes
about 2.2 GB); a file that declares more is refused before it is read."""
_MAX_META_BYTES = 64 * 2**20


@dataclasses.dataclass(frozen=True, eq=False)
class SimResult:
    """The log of one closed-loop run, one row per controller tick.

    ``print(result)`` shows the headline metrics; :meth:`metrics` gives them
    all, :meth:`plot` draws the run, :meth:`to_pandas` / :meth:`to_csv`
    export it, :meth:`save` and :meth:`load` keep it (npz, with the
    scenario and the package version). Two results are ``==`` when every
    array and field is identical.

    Attributes
    ----------
    t : ndarray (N,)
        Tick times (s).
    command : ndarray (N, 2)
        ``d^cmd`` (m) and ``theta_p^cmd`` (rad).
    state : ndarray (N, 8)
        True states at the start of each tick.
    pose : ndarray (N, 2)
        Planar position of the axle centre (m).
    tau : ndarray (N, 3)
        Applied motor torques (N m): the commanded ones clamped to the true
        robot's motor limits (``scenario.params``), and to the reduced limits
        of an active :class:`twmr.ActuatorLimit`.
    tau_command : ndarray (N, 3)
        Motor torques the controller commanded (N m). Results saved by twmr
        before it logged them (format 1) load with NaN here.
    f_d, u_pfc, u_limited : ndarray (N,)
        Translational force (N), PFC input before and after the constraints
        (rad/s^2).
    estimates : ndarray (N, 3)
        ``a1``, ``b1`` (N m) in the model and SPADO's ``tau_s^dis`` (N m).
    load_estimate : ndarray (N,)
        The load mass the controller believes (kg).
    fallen : bool
        Whether ``|theta_p|`` exceeded the scenario's fall angle.
    fall_time : float or None
        When (s).
    status : dict
        The controller's latched faults.
    f_limit : float
        ``f_d^limit`` (N), eq. (37).
    scenario : Scenario
        What was run.
    controller : str
        The controller's repr.
    controller_kind : str
        ``"pfc"`` or ``"cascade"``.
    controller_options : dict
        The options the controller was given.
    controller_model : RobotParams or None
        The robot the controller believed.
    version : str
        The twmr version that made the run.
    """

    t: F64
    command: F64
    state: F64
    pose: F64
    tau: F64
    tau_command: F64
    f_d: F64
    u_pfc: F64
    u_limited: F64
    estimates: F64
    load_estimate: F64
    fallen: bool
    fall_time: float | None
    status: dict[str, bool]
    f_limit: float
    scenario: Scenario
    controller: str
    controller_kind: str = ""
    controller_options: dict[str, Any] = dataclasses.field(default_factory=dict)
    controller_model: RobotParams | None = None
    version: str = _core.__version__

    def metrics(self) -> dict[str, float]:
        """Headline figures of the run.

        ``rms_position_error``, ``max_position_error`` and
        ``final_position_error`` (m) compare ``d`` with ``d^cmd`` over the
        whole run (until a fall); ``pitch_min_deg``/``pitch_max_deg``;
        ``max_abs_wheel_torque`` (N m); ``saturation_fraction``, the share of
        ticks with ``|f_d|`` at its limit; ``fallen`` (0 or 1) and ``fall_time``
        (s, NaN if it did not fall).
        """
        err = self.state[:, 0] - self.command[:, 0]
        pitch = np.degrees(self.state[:, 2])
        sat = np.abs(self.f_d) >= self.f_limit * (1 - 1e-9)
        return {
            "rms_position_error": float(np.sqrt(np.mean(err**2))),
            "max_position_error": float(np.max(np.abs(err))),
            "final_position_error": float(abs(err[-1])),
            "pitch_min_deg": float(pitch.min()),
            "pitch_max_deg": float(pitch.max()),
            "max_abs_wheel_torque": float(np.max(np.abs(self.tau[:, :2]))),
            "saturation_fraction": float(np.mean(sat)),
            "fallen": float(self.fallen),
            "fall_time": float("nan") if self.fall_time is None else float(self.fall_time),
        }

    def __repr__(self) -> str:
        m = self.metrics()
        fell = f", fell at {self.fall_time:.3f} s" if self.fallen else ""
        return (
            f"SimResult({self.scenario.name}, {self.controller}: {len(self.t)} ticks, "
            f"rms error {m['rms_position_error']:.4f} m, final {m['final_position_error']:.4f} m, "
            f"pitch {m['pitch_min_deg']:.1f} to {m['pitch_max_deg']:.1f} deg{fell})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SimResult):
            return NotImplemented
        for f in dataclasses.fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if f.name in _ARRAYS:
                if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]

    # ------------------------------------------------------------ export

    def columns(self) -> dict[str, F64]:
        """The log as named 1-D columns (names and units in :data:`COLUMNS`)."""
        blocks = [
            self.t[:, None],
            self.state,
            self.pose,
            self.tau,
            self.tau_command,
            self.command,
            self.f_d[:, None],
            self.u_pfc[:, None],
            self.u_limited[:, None],
            self.estimates,
            self.load_estimate[:, None],
        ]
        table = np.hstack(blocks)
        return {name: table[:, i] for i, (name, _) in enumerate(COLUMNS)}

    def to_pandas(self) -> Any:
        """The log as a ``pandas.DataFrame`` indexed by ``t`` (s), one column
        per signal of :data:`COLUMNS`; ``df.attrs`` holds the metrics.

        Raises
        ------
        ImportError
            pandas is missing (a dependency of twmr: ``pip install pandas``).
        """
        try:
            import pandas as pd  # type: ignore[import-untyped, import-not-found, unused-ignore]
        except ImportError:
            raise ImportError(
                "SimResult.to_pandas needs pandas (a dependency of twmr, missing here): "
                "pip install pandas"
            ) from None
        cols = self.columns()
        t = cols.pop("t")
        df = pd.DataFrame(cols, index=pd.Index(t, name="t"))
        df.attrs.update(self.metrics())
        return df

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the log as CSV: a header row of the names of :data:`COLUMNS`
        (SI units, angles in rad), then one row per tick at full precision;
        returns the path."""
        p = Path(path)
        cols = self.columns()
        table = np.column_stack(list(cols.values()))
        try:
            with p.open("w", encoding="utf-8", newline="") as f:
                f.write(",".join(cols) + "\n")
                np.savetxt(f, table, delimiter=",", fmt="%.17g")
        except OSError as e:
            raise ConfigError(f"{p}: cannot write the CSV: {e.strerror}") from None
        return p

    def to_log(self, path: str | os.PathLike[str], **options: Any) -> Path:
        """Write the run as a robot log (``docs/log_format.md``): what the
        controller measured, the applied torques, the command and the
        metadata :func:`twmr.replay` needs to repeat the run exactly. Options:
        ``truth`` (add the true state), ``raw`` (encoder counts and gyro).
        See :func:`twmr.log.write_log`."""
        from twmr import log

        return log.write_log(self, path, **options)

    def plot(
        self,
        ax: Any = None,
        signals: str | Sequence[str] = ("position", "pitch", "force"),
        **kwargs: Any,
    ) -> Any:
        """Plot the run: one panel per signal (see :data:`twmr.plotting.SIGNALS`),
        with the command and the limits. With ``ax`` (one axes per signal)
        draw there. Returns the matplotlib figure. More options:
        :func:`twmr.plotting.plot`."""
        from twmr import plotting

        return plotting.plot(self, signals, ax=ax, **kwargs)

    def plot_path(self, ax: Any = None, **kwargs: Any) -> Any:
        """Plot the planar path ``(x, y)`` of the axle centre against the
        command's (turning commands, :meth:`twmr.Samples.from_path`). Returns
        the matplotlib figure. See :func:`twmr.plotting.plot_path`."""
        from twmr import plotting

        return plotting.plot_path(self, ax=ax, **kwargs)

    def animate(self, path: str | os.PathLike[str], *others: SimResult, **kwargs: Any) -> Path:
        """Write a GIF or MP4 of the run (and of ``others`` side by side):
        the robot from the side, its path from above when it turns. Returns
        the path. Options: :func:`twmr.animation.animate`."""
        from twmr import animation

        return animation.animate([self, *others], path, **kwargs)

    # ------------------------------------------------------------ keep

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save as a compressed ``.npz``: every array exactly, the scenario
        (as a scenario file, with the controller, its options and model), the
        metrics and the twmr version. :meth:`load` reads it back."""
        from twmr import config

        p = Path(path)
        model = self.controller_model
        meta = {
            "format": _FORMAT,
            "twmr_version": self.version,
            "fallen": self.fallen,
            "fall_time": self.fall_time,
            "status": self.status,
            "f_limit": self.f_limit,
            "controller": self.controller,
            "controller_kind": self.controller_kind,
            "controller_options": self.controller_options,
            "controller_model": None
            if model is None
            else {**model.to_dict(), "allow_implausible": model.allow_implausible},
            "metrics": self.metrics(),
            "scenario": config.dumps(
                self.scenario,
                controller=self.controller_kind or None,
                options={self.controller_kind: self.controller_options}
                if self.controller_kind
                else None,
                model=model,
            ),
        }
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        try:
            with p.open("wb") as f:
                np.savez_compressed(f, meta=np.array(json.dumps(meta)), **arrays)
        except OSError as e:
            raise ConfigError(f"{p}: cannot write the result: {e.strerror}") from None
        return p

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SimResult:
        """Read a result written by :meth:`save`.

        The file is treated as untrusted: its members, their declared sizes,
        dtypes and shapes and the stored metadata are checked before anything
        large is read, and at most :data:`MAX_LOAD_BYTES` are decompressed.

        Raises
        ------
        twmr.exceptions.ConfigError
            Not a file that :meth:`save` wrote, unreadable, corrupt, or too
            large; no other exception escapes for a bad file.
        """
        p = Path(path)
        try:
            return cls._load(p)
        except ConfigError:
            raise
        except Exception as e:
            # An untrusted file: whatever it makes the readers raise (zlib,
            # numpy's header parser, MemoryError, ...) is a bad file.
            raise ConfigError(f"{p}: not a valid twmr result ({type(e).__name__}: {e})") from None

    @classmethod
    def _load(cls, p: Path) -> SimResult:
        from twmr import config

        def bad(why: str) -> ConfigError:
            return ConfigError(f"{p}: {why}")

        try:
            zf = zipfile.ZipFile(p)
        except OSError as e:
            raise bad(f"cannot read the result: {e.strerror or e}") from None
        except (zipfile.BadZipFile, ValueError):
            raise bad("cannot read the result: not an npz file") from None
        with zf:
            infos = {i.filename: i for i in zf.infolist()}
            names = {n[:-4] for n in infos if n.endswith(".npy")}
            if set(infos) != {n + ".npy" for n in names} or "meta" not in names:
                raise bad("not a twmr result (SimResult.save writes those)")
            total = sum(i.file_size for i in infos.values())
            if total > MAX_LOAD_BYTES or infos["meta.npy"].file_size > _MAX_META_BYTES:
                raise bad(
                    f"the result would take {total:.3g} bytes, more than the limit of "
                    f"{MAX_LOAD_BYTES:.3g} (twmr.control.MAX_LOAD_BYTES)"
                )

            def read(name: str) -> Any:
                try:
                    with zf.open(name + ".npy") as f:
                        return np.lib.format.read_array(f, allow_pickle=False)
                except Exception as e:
                    raise bad(f"member {name!r} is corrupt ({type(e).__name__}: {e})") from None

            meta_arr = read("meta")
            if meta_arr.shape != () or meta_arr.dtype.kind != "U":
                raise bad("not a twmr result (no metadata)")
            try:
                meta = json.loads(str(meta_arr))
            except (ValueError, RecursionError):
                raise bad("the stored metadata is not valid JSON") from None
            if not isinstance(meta, dict):
                raise bad("the stored metadata is not a table")
            fmt = meta.get("format")
            if fmt not in (1, _FORMAT):
                raise bad(f"result format {fmt!r}, expected {_FORMAT}")
            expected = set(_ARRAYS) | {"meta"}
            if fmt == 1:
                expected.discard("tau_command")
            if names != expected:
                raise bad(
                    "not a twmr result: members "
                    f"{', '.join(sorted(names ^ expected))} differ from SimResult.save's"
                )
            arrays: dict[str, Any] = {}
            n: int | None = None
            for name, cols in _SHAPES.items():
                if name not in names:
                    continue
                a = read(name)
                if a.dtype != np.float64:
                    raise bad(f"array {name!r} has dtype {a.dtype}, expected float64")
                if n is None:
                    n = len(a) if a.ndim == 1 else -1
                want = (n,) if cols == 0 else (n, cols)
                if a.shape != want:
                    raise bad(f"array {name!r} has shape {a.shape}, expected {want}")
                arrays[name] = a
            if n is None or n < 1:
                raise bad("the result has no ticks")
            if "tau_command" not in arrays:
                arrays["tau_command"] = np.full((n, 3), np.nan)

        def field(key: str, kinds: type | tuple[type, ...]) -> Any:
            if key not in meta or not isinstance(meta[key], kinds):
                raise bad(f"stored metadata `{key}` is missing or of the wrong type")
            return meta[key]

        field("fallen", bool)
        fall_time = meta.get("fall_time")
        if fall_time is not None and not isinstance(fall_time, (int, float)):
            raise bad("stored metadata `fall_time` is of the wrong type")
        status = field("status", dict)
        if not all(isinstance(k, str) and isinstance(v, bool) for k, v in status.items()):
            raise bad("stored metadata `status` is of the wrong type")
        field("f_limit", (int, float))
        for key in ("controller", "controller_kind", "twmr_version", "scenario"):
            field(key, str)
        field("controller_options", dict)
        model = meta.get("controller_model")
        if model is not None and not isinstance(model, dict):
            raise bad("stored metadata `controller_model` is of the wrong type")
        stored = config.loads(meta["scenario"], source=f"{p} (stored scenario)")
        try:
            controller_model = None if model is None else RobotParams(**model)
        except TwmrError as e:
            raise bad(f"stored controller model: {e}") from None
        return cls(
            **arrays,
            fallen=bool(meta["fallen"]),
            fall_time=None if fall_time is None else float(fall_time),
            status=dict(status),
            f_limit=float(meta["f_limit"]),
            scenario=stored.scenario,
            controller=meta["controller"],
            controller_kind=meta["controller_kind"],
            controller_options={k: _plain(v) for k, v in meta["controller_options"].items()},
            controller_model=controller_model,
            version=meta["twmr_version"],
        )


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
        f_limit=float(out["f_limit"]),
        scenario=scenario,
        controller=repr(controller),
        controller_kind=controller._kind,
        controller_options=controller.options,
        controller_model=controller.model,
    )
