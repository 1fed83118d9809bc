"""Type stubs of the Rust extension module ``twmr._core`` (hand-written;
checked against the module by ``python -m mypy.stubtest twmr._core``)."""

from typing import Any, Final, Self, final

import numpy as np
import numpy.typing as npt
from typing_extensions import disjoint_base

__version__: Final[str]
CONTROLLER_KINDS: Final[tuple[str, ...]]
"""The controller kinds the core knows (`twmr_core::options::ControllerKind`), in order."""
MAX_THREADS_PER_CORE: Final[int]
"""The most worker threads per core of `simulate_batch` and `VecPlant`."""
__all__ = [
    "CONTROLLER_KINDS",
    "ConfigError",
    "Controller",
    "InputError",
    "InputTypeError",
    "MAX_THREADS_PER_CORE",
    "NumericalError",
    "ParameterError",
    "Plant",
    "Sensor",
    "TwmrError",
    "VecPlant",
    "__version__",
    "check_physical",
    "default_params",
    "option_schema",
    "option_values",
    "param_fields",
    "params_from_toml",
    "params_to_toml",
    "sample_command",
    "simulate",
    "simulate_batch",
    "slip_rollout",
    "slip_state",
    "max_threads",
    "time_ticks",
    "to_count",
    "to_flag",
    "to_number",
    "validate_params",
]

_ArrayLike = npt.ArrayLike
_F64Array = npt.NDArray[np.float64]

class TwmrError(Exception): ...
class ParameterError(TwmrError, ValueError): ...
class InputError(TwmrError, ValueError): ...
class InputTypeError(TwmrError, TypeError): ...
class ConfigError(TwmrError, ValueError): ...
class NumericalError(TwmrError, ValueError): ...

@disjoint_base
class Plant:
    """The nonlinear model of the robot, eq. (5)-(10)."""

    def __new__(cls, params: Any) -> Self: ...
    def params_dict(self) -> dict[str, Any]:
        """The parameters as a plain dict (`twmr.Plant.params` wraps it)."""
    @property
    def a1(self) -> float:
        """`a1` of eq. (25) (N m)."""
    def b1(self, theta_p: float, theta_a: float) -> float:
        """`b1` of eq. (26) at the given angles (N m)."""
    def mass_matrix(self, q: _ArrayLike) -> _F64Array: ...
    def bias(self, q: _ArrayLike, q_dot: _ArrayLike) -> _F64Array: ...
    def coriolis(self, q: _ArrayLike, q_dot: _ArrayLike) -> _F64Array: ...
    def gravity(self, q: _ArrayLike) -> _F64Array: ...
    def friction(self, q: _ArrayLike, q_dot: _ArrayLike) -> _F64Array: ...
    def input_matrix(self) -> _F64Array: ...
    def dynamics(
        self,
        state: _ArrayLike,
        tau: _ArrayLike,
        *,
        push_force: float = 0.0,
        push_height: float | None = None,
    ) -> _F64Array: ...
    def step(
        self,
        state: _ArrayLike,
        tau: _ArrayLike,
        dt: float,
        method: str = "rk4",
        *,
        push_force: float = 0.0,
        push_height: float | None = None,
    ) -> _F64Array: ...
    def step_with_pose(
        self,
        state: _ArrayLike,
        pose: _ArrayLike,
        tau: _ArrayLike,
        dt: float,
        method: str = "rk4",
        *,
        push_force: float = 0.0,
        push_height: float | None = None,
    ) -> tuple[_F64Array, _F64Array]: ...
    def rollout(
        self, state: _ArrayLike, tau: _ArrayLike, dt: float, n_steps: int, method: str = "rk4"
    ) -> _F64Array:
        """Integrate `n_steps` fixed steps with constant torque (GIL released);
        returns the states, shape `(n_steps + 1, 8)`, the first being `state`."""
    def energy(self, state: _ArrayLike) -> float: ...
    def equilibrium(
        self, load_mass: float | None = None, arm_angle: float = ...
    ) -> tuple[_F64Array, _F64Array]: ...
    def linearize(self, state: _ArrayLike, tau: _ArrayLike) -> tuple[_F64Array, _F64Array]: ...

def max_threads() -> int:
    """The most worker threads of `simulate_batch` and `VecPlant`:
    `MAX_THREADS_PER_CORE` times the cores this process may use."""

def to_number(value: Any, what: str, finite: str = "yes") -> float:
    """The binding's one converter of numbers (`twmr._checks.number`): `value`
    as a float, `bool`, complex numbers and arrays other than a 0-d real one
    refused, naming `what`; `finite` is "yes", "or_inf" or "any"."""

def to_count(value: Any, what: str, max: int = 18446744073709551615) -> int:
    """`value` as a whole number from 0 to `max` (`twmr._checks.count`)."""

def to_flag(value: Any, what: str) -> bool:
    """`value` as True or False (`twmr._checks.flag`)."""

def param_fields() -> list[tuple[str, str, str, bool, str]]:
    """`(name, symbol, unit, is_vector, constraint)` of every robot parameter."""

def default_params() -> dict[str, Any]:
    """The reference robot's parameters as a dict."""

def validate_params(params: Any) -> dict[str, Any]:
    """Validate parameters (a dict or a `RobotParams`) and return them as a dict."""

def check_physical(params: Any) -> None:
    """Raise `ParameterError` unless the parameters describe rigid bodies that can exist."""

def params_to_toml(params: Any) -> str:
    """Parameters as TOML text (exact round trip)."""

def params_from_toml(text: str) -> dict[str, Any]:
    """Parameters (as a dict) from TOML text."""

@disjoint_base
class Controller:
    """A controller usable from Python: `reset`, `tick`, `status`."""

    def __new__(cls, kind: str, model: Any, options: dict[str, Any]) -> Self: ...
    def reset(self, command: dict[str, Any], initial_state: _ArrayLike) -> None:
        """Start following `command` (a dict from `twmr.Trapezoid(...).to_dict()`)
        from `initial_state`."""
    def tick(self, t: float, measured: _ArrayLike, imu: _ArrayLike | None = None) -> _F64Array:
        """One tick at time `t` (s): motor torques `[tau_r, tau_l, tau_a]` (N m).
        A non-finite measurement latches a fault (see `status`) and returns
        zero torque instead of raising. With `imu` (`[gyro, accel_x,
        accel_z]`), `measured` holds the encoders' channels and the controller
        estimates the pitch (`twmr_core::control::Controller::tick_imu`)."""
    @property
    def status(self) -> dict[str, bool]:
        """Latched faults."""
    def shaping(self) -> dict[str, Any]:
        """What command shaping did to the command of the last `reset`."""
    def info(self) -> dict[str, float]:
        """The internal signals of the last tick."""
    @property
    def ts(self) -> float:
        """The sampling period (s)."""
    def baseline_design(self) -> dict[str, Any] | None:
        """For the LQR: the gain `k` (the law `u = -k e`), the Riccati solution
        `riccati` and the discrete model (`a`, `b`, `e`, `dt`); for the MPC:
        its blocked prediction model (`a`, `b`, `e`, `dt`), `solver_failures`,
        `last_iterations` and its options (`horizon`, `block`, ...; `None`
        where unset); for the cascade: its options in use (`kpt`, ...,
        `preset` `None` unless they are one unchanged); `None` for the PFC."""
    def pfc_gains(self) -> dict[str, Any] | None:
        """For the PFC: the gains in use (`kx`, `ky`, `g`, `u_aff`,
        `coincidence_points`); `None` for the cascade."""

def option_schema(
    kind: str,
) -> list[
    tuple[
        str, str, float | int | bool | str | tuple[float, float] | None, str, str, tuple[str, ...]
    ]
]:
    """`(name, kind, default, unit, doc, choices)` of every option of the
    controller `kind` ("pfc", "cascade", "lqr", "mpc"), in the order they are
    applied. `kind` is "number", "flag", "count", "name" (one of `choices`) or
    "pair"; `default` is `None` where the value is derived from others."""

def option_values(kind: str, options: dict[str, Any]) -> dict[str, Any]:
    """Every option of the controller `kind` with its value once `options` are
    applied (the defaults for `{}`); `None` where a value is derived from
    others or does not apply."""

def time_ticks(
    controller: Controller, command: dict[str, Any], t: _F64Array, states: _F64Array
) -> _F64Array:
    """Wall-clock time of each tick (ns) of a copy of `controller`, reset to
    `command` at `states[0]` and fed the rows of `states` at the times `t`
    (e.g. the log of a closed-loop run, which it then repeats exactly: the
    controller is deterministic). Releases the GIL."""

def simulate(scenario: dict[str, Any], controller: Controller) -> dict[str, Any]:
    """Run a scenario (a dict from `twmr.Scenario.to_dict()`) in closed loop with
    a copy of `controller` (it is reset first; the caller's object is left as
    it was). Releases the GIL. Returns a dict of numpy arrays (`state`: the true
    states; `measured`: what the controller was given, after the sensor model;
    `wheels`: the true wheel angles and rates with the slip contact, else None)."""

def simulate_batch(
    scenarios: list[dict[str, Any]], controllers: list[Controller], threads: int | None = None
) -> list[dict[str, Any]]:
    """Run many scenarios, each with (a copy of) its controller, on `threads`
    worker threads (`None`: one per core) with the GIL released. The results
    are in the order of the inputs and bit-identical to `simulate` one by one,
    whatever the thread count: each run is independent and deterministic."""

def sample_command(command: dict[str, Any], t: _ArrayLike) -> dict[str, _F64Array]:
    """The command (a dict from `twmr.Trapezoid(...).to_dict()` and the like) at
    the times `t` (s): a dict of arrays `d` (m), `d_dot` (m/s), `d_ddot`
    (m/s^2), `phi` (rad) and `phi_dot` (rad/s) (the yaw command; zero unless
    the samples have a yaw profile)."""

@final
class VecPlant:
    """`N` plants stepped together (`twmr.envs`): `params` one per robot,
    `substeps` integrator steps of `dt` (s) per `step`, on `threads` worker
    threads (`None`: one per core)."""

    def __new__(
        cls,
        params: list[Any],
        dt: float,
        substeps: int,
        method: str = "rk4",
        threads: int | None = None,
    ) -> Self: ...
    def __len__(self) -> int: ...
    @property
    def period(self) -> float:
        """`dt * substeps` (s)."""
    def set_params(self, index: int, params: Any) -> None:
        """Give robot `index` new parameters."""
    def step(self, states: _F64Array, tau: _F64Array) -> None:
        """Advance every robot by `period`, `states` (N, 8) in place, the
        torques `tau` (N, 3) held; GIL released."""

@final
class Sensor:
    """The simulator's sensor model of a scenario (a dict from
    `twmr.Scenario.to_dict()`), for loops outside `simulate`."""

    def __new__(cls, scenario: dict[str, Any]) -> Sensor: ...
    def read(
        self, state: _ArrayLike, wheels: _ArrayLike, ts: float
    ) -> tuple[_F64Array, _F64Array | None]:
        """What the controller is given for the true state (8) and the true
        wheel angles and rates relative to the body (4): `(measured, imu)`,
        the measured state (8) and, with an IMU of raw output, its sample
        `[gyro, accel_x, accel_z]` (3), else `None`."""

def slip_rollout(
    params: Any,
    friction: float,
    state: _ArrayLike,
    tau: _ArrayLike,
    dt: float,
    n_steps: int,
    *,
    slip_velocity: float = 0.1,
    method: str = "rk4",
) -> _F64Array:
    """Integrate the slip model `n_steps` fixed steps with constant torque
    from the slip state `state` (12); returns the states `(n_steps + 1, 12)`."""

def slip_state(params: Any, state: _ArrayLike) -> _F64Array:
    """The slip state (12) of a rolling state (8)."""
