//! Bindings of the controllers and the simulator.
//!
//! Conversion only: the controllers' option names, kinds and defaults are
//! the core's tables ([`twmr_core::options`]), the wire form of scenarios,
//! commands and events is the core's [`twmr_core::wire`]; this file reads
//! Python values of the kinds they ask for. A controller kind is one line of
//! [`kinds!`].

use crate::convert::{self, Finite};
use crate::{core, params_from_py, raise, type_name, vector, Error, Kind, Res};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyList, PyString, PyTuple};
use std::sync::atomic::Ordering;
use twmr_core::attitude::ImuSample;
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::Trajectory;
use twmr_core::control::{Controller, Status, TickInfo};
use twmr_core::lqr::{AugmentedModel, LqrController};
use twmr_core::mpc::{MpcController, MpcOptions};
use twmr_core::options::{Configured, ControllerKind, Named, OptionKind, OptionValue, Options};
use twmr_core::pfc::PfcController;
use twmr_core::plant::{State, Torque};
use twmr_core::sim::{simulate_with as run_sim, Scenario, SimLog, MAX_BATCH_TICKS};
use twmr_core::wire::{self, Record};
use twmr_core::{CoreError, RobotParams};

/// The value of the option `name`, of the kind the core's table asks for
/// (numbers, counts and flags by the one converter, [`crate::convert`]).
fn option_value<'a>(name: &str, kind: OptionKind, v: &'a Bound<'_, PyAny>) -> Res<OptionValue<'a>> {
    let what = format!("option `{name}`");
    let bad = |expected: &str| {
        raise(
            Kind::InputType,
            format!("{what} must be {expected}, got {}", type_name(v)),
        )
    };
    // An option's own range check decides about infinities (`inf` switches
    // some off); NaN is never an option's value.
    let number = |v: &Bound<'_, PyAny>, what: &str| convert::number(v, what, Finite::OrInf);
    Ok(match kind {
        OptionKind::Number => OptionValue::Number(number(v, &what)?),
        OptionKind::Flag => OptionValue::Flag(convert::flag(v, &what)?),
        OptionKind::Count { max } => OptionValue::Count(convert::count(v, &what, max)?),
        OptionKind::Name { .. } => OptionValue::Name(
            v.cast::<PyString>()
                .map_err(|_| bad("a string"))?
                .to_str()?,
        ),
        OptionKind::Pair => {
            let text = v.is_instance_of::<PyString>() || v.is_instance_of::<PyBytes>();
            let items = match v.try_iter() {
                Ok(items) if !text => items,
                _ => return Err(bad("two numbers")),
            };
            let mut w = Vec::with_capacity(2);
            for item in items {
                if w.len() == 2 {
                    return Err(raise(
                        Kind::Input,
                        format!("{what} must be two numbers, got more"),
                    ));
                }
                w.push(number(&item?, &format!("{what}[{}]", w.len()))?);
            }
            match w.as_slice() {
                [a, b] => OptionValue::Pair([*a, *b]),
                _ => {
                    return Err(raise(
                        Kind::Input,
                        format!("{what} must be two numbers, got {}", w.len()),
                    ))
                }
            }
        }
    })
}

/// The options `O` from a dict: unknown names are refused first, then each
/// option given is set in the order of the core's table (`preset` and
/// `load_estimation` before the options they change).
fn options<O: Options>(d: &Bound<'_, PyDict>) -> Res<O> {
    for k in d.keys() {
        let name = k.cast::<PyString>().map_err(|_| {
            raise(
                Kind::InputType,
                format!("option names must be strings, got {}", type_name(&k)),
            )
        })?;
        core(O::option(name.to_str()?))?;
    }
    let mut o = O::default();
    for info in O::OPTIONS {
        if let Some(v) = d.get_item(info.name)? {
            core(info.set(&mut o, option_value(info.name, info.kind, &v)?))?;
        }
    }
    Ok(o)
}

fn build<C: Configured>(model: RobotParams, options: &Bound<'_, PyDict>) -> Res<C> {
    C::configure(model, self::options(options)?).map_err(|e| blame::<C>(model, options, e))
}

/// The options others depend on: tried with each option when one is blamed.
const CONTEXT: [&str; 2] = ["preset", "load_estimation"];

/// The error of a controller that cannot be built, naming the option to
/// blame where the core's message names another (`spado_cutoff = -1` said
/// "invalid argument `cutoff`") or none (a design without gains): the first
/// option given that cannot be built alone (with [`CONTEXT`]), with the
/// message of the options together (`n_h = 3, t_clrt = 0.002`: their
/// coincidence points coincide, which `t_clrt` alone does not say).
fn blame<C: Configured>(model: RobotParams, given: &Bound<'_, PyDict>, whole: CoreError) -> PyErr {
    let py = given.py();
    for (k, v) in given.iter() {
        let Ok(name) = k.extract::<String>() else {
            continue;
        };
        let alone = PyDict::new(py);
        for c in CONTEXT {
            if let Ok(Some(x)) = given.get_item(c) {
                let _ = alone.set_item(c, x);
            }
        }
        if alone.set_item(&k, v).is_err() {
            continue;
        }
        let Ok(o) = self::options::<C::Options>(&alone) else {
            continue;
        };
        if C::configure(model, o).is_err() {
            let named = whole.to_string().contains(&format!("`{name}`"));
            let prefix = if named {
                String::new()
            } else {
                format!("option `{name}`: ")
            };
            return crate::error_with(whole, &prefix);
        }
    }
    PyErr::from(Error(whole))
}

fn py_value<'py>(py: Python<'py>, v: OptionValue<'_>) -> Res<Bound<'py, PyAny>> {
    Ok(match v {
        OptionValue::Number(x) => x.into_pyobject(py)?.into_any(),
        OptionValue::Flag(b) => PyBool::new(py, b).to_owned().into_any(),
        OptionValue::Count(n) => n.into_pyobject(py)?.into_any(),
        OptionValue::Name(s) => s.into_pyobject(py)?.into_any(),
        OptionValue::Pair(p) => PyTuple::new(py, p)?.into_any(),
        OptionValue::Unset => py.None().into_bound(py),
    })
}

/// Every option of `O` with its value once the options `d` are applied.
fn values_of<'py, O: Options>(py: Python<'py>, d: &Bound<'py, PyDict>) -> Res<Bound<'py, PyDict>> {
    let o: O = options(d)?;
    let out = PyDict::new(py);
    for i in O::OPTIONS {
        out.set_item(i.name, py_value(py, i.get(&o))?)?;
    }
    Ok(out)
}

/// The rows of [`option_schema`] for the options `O`.
fn schema_of<O: Options>(py: Python<'_>) -> Res<Bound<'_, PyList>> {
    let mut rows = Vec::with_capacity(O::OPTIONS.len());
    for i in O::OPTIONS {
        let choices = match i.kind {
            OptionKind::Name { names } => names.split(", ").collect(),
            _ => Vec::new(),
        };
        let default = py_value(py, i.default_value())?;
        let choices = PyTuple::new(py, choices)?;
        rows.push((i.name, i.kind.name(), default, i.unit, i.doc(), choices));
    }
    PyList::new(py, rows)
}

/// The one registration of each controller kind: its [`ControllerKind`] and
/// its core type. A kind the core adds does not build until it is listed.
macro_rules! kinds {
    ($($kind:ident => $ty:ty),+ $(,)?) => {
        /// Any controller, for the simulator.
        #[derive(Clone)]
        pub(crate) enum AnyController {
            $($kind(Box<$ty>),)+
        }

        impl AnyController {
            fn new(kind: ControllerKind, model: RobotParams, o: &Bound<'_, PyDict>) -> Res<Self> {
                Ok(match kind {
                    $(ControllerKind::$kind => Self::$kind(Box::new(build::<$ty>(model, o)?)),)+
                })
            }

            fn get(&mut self) -> &mut dyn Controller {
                match self {
                    $(Self::$kind(c) => c.as_mut(),)+
                }
            }
        }

        fn schema(py: Python<'_>, kind: ControllerKind) -> Res<Bound<'_, PyList>> {
            match kind {
                $(ControllerKind::$kind => schema_of::<<$ty as Configured>::Options>(py),)+
            }
        }

        fn values<'py>(
            py: Python<'py>,
            kind: ControllerKind,
            d: &Bound<'py, PyDict>,
        ) -> Res<Bound<'py, PyDict>> {
            match kind {
                $(ControllerKind::$kind => values_of::<<$ty as Configured>::Options>(py, d),)+
            }
        }
    };
}

kinds!(
    Pfc => PfcController,
    Cascade => CascadeController,
    Lqr => LqrController,
    Mpc => MpcController,
);

/// `(name, kind, default, unit, doc, choices)` of every option of the
/// controller `kind` ("pfc", "cascade", "lqr", "mpc"), in the order they are
/// applied. `kind` is "number", "flag", "count", "name" (one of `choices`) or
/// "pair"; `default` is `None` where the value is derived from others.
#[pyfunction]
pub(crate) fn option_schema<'py>(py: Python<'py>, kind: &str) -> Res<Bound<'py, PyList>> {
    schema(py, core(ControllerKind::parse(kind))?)
}

/// Every option of the controller `kind` with its value once `options` are
/// applied (the defaults for `{}`); `None` where a value is derived from
/// others or does not apply.
#[pyfunction]
pub(crate) fn option_values<'py>(
    py: Python<'py>,
    kind: &str,
    options: &Bound<'py, PyDict>,
) -> Res<Bound<'py, PyDict>> {
    values(py, core(ControllerKind::parse(kind))?, options)
}

fn model_dict<'py>(py: Python<'py>, m: &AugmentedModel) -> Res<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("a", crate::array2(py, &m.a))?;
    d.set_item("b", PyArray1::from_slice(py, m.b.as_slice()))?;
    d.set_item("e", PyArray1::from_slice(py, m.e.as_slice()))?;
    d.set_item("dt", m.dt)?;
    Ok(d)
}

/// A Python dict read as a [`Record`] of the wire form; `what` names it in
/// messages ("scenario", "command", "event").
struct Dict<'py> {
    d: Bound<'py, PyDict>,
    what: &'static str,
}

/// The error of [`Dict`]: a Python error, or the core's mapped onto one.
struct WireError(PyErr);

impl From<PyErr> for WireError {
    fn from(e: PyErr) -> Self {
        Self(e)
    }
}

impl From<CoreError> for WireError {
    fn from(e: CoreError) -> Self {
        Self(PyErr::from(Error(e)))
    }
}

impl<'py> Dict<'py> {
    fn get(&self, key: &str) -> Res<Bound<'py, PyAny>> {
        self.d
            .get_item(key)?
            .ok_or_else(|| raise(Kind::Config, format!("{} is missing `{key}`", self.what)))
    }

    fn bad(&self, key: &str, expected: &str, v: &Bound<'_, PyAny>) -> PyErr {
        let (what, got) = (self.what, type_name(v));
        raise(
            Kind::InputType,
            format!("{what} `{key}` must be {expected}, got {got}"),
        )
    }

    /// The field `key` extracted as `T`, else an error saying it must be `expected`.
    fn typed<T: for<'a> FromPyObject<'a, 'py>>(&self, key: &str, expected: &str) -> Res<T> {
        let v = self.get(key)?;
        v.extract::<T>().map_err(|_| self.bad(key, expected, &v))
    }
}

impl Record for Dict<'_> {
    type Error = WireError;
    fn number(&self, key: &'static str) -> Result<f64, WireError> {
        // The core's wire reader checks each field's range (infinities and
        // NaN among them, naming the field); the converter the type.
        let what = format!("{} `{key}`", self.what);
        Ok(convert::number(&self.get(key)?, &what, Finite::Any)?)
    }
    fn count(&self, key: &'static str) -> Result<u64, WireError> {
        let what = format!("{} `{key}`", self.what);
        Ok(convert::count(&self.get(key)?, &what, u64::MAX)?)
    }
    fn flag(&self, key: &'static str) -> Result<bool, WireError> {
        let what = format!("{} `{key}`", self.what);
        Ok(convert::flag(&self.get(key)?, &what)?)
    }
    fn text(&self, key: &'static str) -> Result<String, WireError> {
        Ok(self.typed(key, "a string")?)
    }
    fn has(&self, key: &'static str) -> Result<bool, WireError> {
        Ok(self.d.get_item(key)?.is_some_and(|v| !v.is_none()))
    }
    fn numbers(&self, key: &'static str) -> Result<Vec<f64>, WireError> {
        let v = self.get(key)?;
        let arr = crate::floats(&v, key, "a sequence of numbers")?;
        Ok(arr.as_array().to_vec())
    }
    fn state(&self, key: &'static str) -> Result<State, WireError> {
        Ok(vector::<8>(&self.get(key)?, key)?)
    }
    fn params(&self, key: &'static str) -> Result<RobotParams, WireError> {
        Ok(params_from_py(&self.get(key)?)?)
    }
    fn record(&self, key: &'static str) -> Result<Self, WireError> {
        let v = self.get(key)?;
        let d = v.cast_into::<PyDict>().map_err(|_| {
            let what = self.what;
            raise(Kind::InputType, format!("{what} `{key}` must be a dict"))
        })?;
        Ok(Self { d, what: key })
    }
    fn records(&self, key: &'static str, item: &'static str) -> Result<Vec<Self>, WireError> {
        let v = self.get(key)?;
        let list = v.cast::<PyList>().map_err(|_| {
            raise(
                Kind::InputType,
                format!("{} `{key}` must be a list", self.what),
            )
        })?;
        let items = list.iter().map(|e| {
            let d = e
                .cast_into::<PyDict>()
                .map_err(|_| raise(Kind::InputType, format!("each {item} must be a dict")))?;
            Ok(Self { d, what: item })
        });
        Ok(items.collect::<Res<_>>()?)
    }
}

/// A command from its dict (`twmr.Trapezoid(...).to_dict()` and the like).
pub(crate) fn trajectory(d: &Bound<'_, PyDict>) -> Res<Trajectory> {
    let d = Dict {
        d: d.clone(),
        what: "command",
    };
    wire::trajectory(&d).map_err(|e| e.0)
}

pub(crate) fn scenario(d: &Bound<'_, PyDict>) -> Res<Scenario> {
    let d = Dict {
        d: d.clone(),
        what: "scenario",
    };
    wire::scenario(&d).map_err(|e| e.0)
}

/// What command shaping did, as a dict (`twmr.SimResult.shaping`).
pub(crate) fn shaping_dict<'py>(
    py: Python<'py>,
    r: &twmr_core::shaping::ShapingReport,
) -> Res<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("reason", r.reason.name())?;
    d.set_item("applied", r.applied)?;
    d.set_item("accel_limit", r.accel_limit)?;
    d.set_item("speed_limit", r.speed_limit)?;
    d.set_item("peak_accel", r.peak_accel)?;
    d.set_item("peak_speed", r.peak_speed)?;
    d.set_item("delay", r.delay)?;
    Ok(d)
}

fn status_dict<'py>(py: Python<'py>, s: &Status) -> Res<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in s.flags() {
        d.set_item(k, v)?;
    }
    d.set_item("ok", !s.any())?;
    Ok(d)
}

fn info_dict<'py>(py: Python<'py>, i: &TickInfo) -> Res<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in i.signals() {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// A measurement of `N` numbers: shape and type problems are caller errors;
/// only values may be non-finite (the controller handles those).
fn measurement<const N: usize>(
    v: &Bound<'_, PyAny>,
    name: &'static str,
) -> Res<nalgebra::SVector<f64, N>> {
    if let Ok(a) = v.extract::<numpy::PyReadonlyArray1<'_, f64>>() {
        if a.len()? == N {
            return Ok(nalgebra::SVector::from_iterator(
                a.as_array().iter().copied(),
            ));
        }
    }
    let arr = crate::floats(v, name, &format!("a sequence of {N} numbers"))?;
    let a = arr.as_array();
    if a.len() != N {
        return Err(PyErr::from(Error(CoreError::Shape {
            name,
            expected: N,
            got: a.len(),
        })));
    }
    Ok(nalgebra::SVector::from_iterator(a.iter().copied()))
}

/// A controller usable from Python: `reset`, `tick`, `status`.
#[pyclass(name = "Controller", module = "twmr._core", subclass)]
pub(crate) struct PyController {
    pub(crate) inner: AnyController,
}

/// What a thread is told when another holds the controller. No method holds
/// it while the GIL is released (`simulate` runs a copy), so with the GIL
/// this does not happen; it is the clear error for what pyo3 would call
/// "Already borrowed".
const BUSY: &str = "this controller is in use by another thread (a controller's state \
                    changes every tick: give each thread its own controller)";

/// A copy of the controller `c`'s state (for a run), refused with a clear
/// error while another thread holds it.
pub(crate) fn copy_of(c: &Bound<'_, PyController>) -> Res<AnyController> {
    let r = c
        .try_borrow()
        .map_err(|_| raise(Kind::Input, BUSY.into()))?;
    Ok(r.inner.clone())
}

/// The controller `slf`, mutably, or the clear error of [`BUSY`].
fn held<'py>(slf: &Bound<'py, PyController>) -> Res<PyRefMut<'py, PyController>> {
    slf.try_borrow_mut()
        .map_err(|_| raise(Kind::Input, BUSY.into()))
}

fn model_of(model: Option<&Bound<'_, PyAny>>) -> Res<RobotParams> {
    match model {
        Some(m) if !m.is_none() => params_from_py(m),
        _ => Ok(RobotParams {
            load_mass: 0.0,
            ..RobotParams::default()
        }),
    }
}

#[pymethods]
impl PyController {
    /// `kind` is "pfc", "cascade", "lqr" or "mpc"; `model` the robot the controller
    /// believes; `options` a dict of named options.
    #[new]
    #[pyo3(signature = (kind, model, options))]
    fn new(kind: &str, model: Option<&Bound<'_, PyAny>>, options: &Bound<'_, PyDict>) -> Res<Self> {
        let kind = core(ControllerKind::parse(kind))?;
        let inner = AnyController::new(kind, model_of(model)?, options)?;
        Ok(Self { inner })
    }

    /// Start following `command` (a dict from `twmr.Trapezoid(...).to_dict()`)
    /// from `initial_state`.
    fn reset(
        slf: &Bound<'_, Self>,
        command: &Bound<'_, PyAny>,
        initial_state: &Bound<'_, PyAny>,
    ) -> Res<()> {
        let command = command.cast::<PyDict>().map_err(|_| {
            raise(
                Kind::InputType,
                format!(
                    "`command` must be a command's dict, got {}",
                    type_name(command)
                ),
            )
        })?;
        let c = trajectory(command)?;
        let x = vector::<8>(initial_state, "initial_state")?;
        held(slf)?.inner.get().reset(&c, &x);
        Ok(())
    }

    /// One tick at time `t` (s): motor torques `[tau_r, tau_l, tau_a]` (N m).
    /// A non-finite measurement latches a fault (see `status`) and returns
    /// zero torque instead of raising. With `imu` (`[gyro, accel_x,
    /// accel_z]`), `measured` holds the encoders' channels and the controller
    /// estimates the pitch (`twmr_core::control::Controller::tick_imu`).
    #[pyo3(signature = (t, measured, imu=None))]
    fn tick<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        measured: &Bound<'py, PyAny>,
        imu: Option<&Bound<'py, PyAny>>,
    ) -> Res<Bound<'py, PyArray1<f64>>> {
        // A non-finite time is a fault the controller latches, not an error.
        let t = convert::number(t, "`t`", Finite::Any)?;
        let x: State = measurement::<8>(measured, "measured")?;
        let tau: Torque = match imu {
            None => held(slf)?.inner.get().tick(t, &x),
            Some(imu) => {
                let s = measurement::<3>(imu, "imu")?;
                let sample = ImuSample {
                    gyro: s[0],
                    accel_x: s[1],
                    accel_z: s[2],
                };
                held(slf)?.inner.get().tick_imu(t, &x, &sample)
            }
        };
        Ok(PyArray1::from_slice(py, tau.as_slice()))
    }

    /// Latched faults.
    #[getter]
    fn status<'py>(slf: &Bound<'py, Self>, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        let s = held(slf)?.inner.get().status();
        status_dict(py, &s)
    }

    /// What command shaping did to the command of the last `reset`: a dict
    /// with `reason`, `applied`, `accel_limit`, `speed_limit`, `peak_accel`,
    /// `peak_speed`, `delay` (see `twmr.SimResult.shaping`).
    fn shaping<'py>(slf: &Bound<'py, Self>, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        let r = held(slf)?.inner.get().shaping();
        shaping_dict(py, &r)
    }

    /// The internal signals of the last tick.
    fn info<'py>(slf: &Bound<'py, Self>, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        let i = held(slf)?.inner.get().info();
        info_dict(py, &i)
    }

    /// The sampling period (s).
    #[getter]
    fn ts(slf: &Bound<'_, Self>) -> Res<f64> {
        Ok(held(slf)?.inner.get().ts())
    }

    /// For the LQR: the gain `k` (the law `u = -k e`), the Riccati solution
    /// `riccati` and the discrete model (`a`, `b`, `e`, `dt`); for the MPC:
    /// its blocked prediction model (`a`, `b`, `e`, `dt`), `solver_failures`,
    /// `last_iterations` and its options (`horizon`, `block`, ...; `None`
    /// where unset); for the cascade: its options in use (`kpt`, ...,
    /// `preset` `None` unless they are one unchanged); `None` for the PFC.
    fn baseline_design<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
    ) -> Res<Option<Bound<'py, PyDict>>> {
        match &held(slf)?.inner {
            AnyController::Lqr(c) => {
                let d = model_dict(py, c.model())?;
                d.set_item("k", PyArray1::from_slice(py, c.gain().as_slice()))?;
                d.set_item("riccati", crate::array2(py, &c.riccati()))?;
                Ok(Some(d))
            }
            AnyController::Mpc(c) => {
                let d = model_dict(py, c.model())?;
                d.set_item("solver_failures", c.solver_failures())?;
                d.set_item("last_iterations", c.last_iterations())?;
                // The options it was built with (`horizon`, `block`, ...).
                for info in <MpcOptions as Options>::OPTIONS {
                    d.set_item(info.name, py_value(py, info.get(c.options()))?)?;
                }
                Ok(Some(d))
            }
            AnyController::Cascade(c) => {
                // The gains and flags in use (a preset's included).
                let d = PyDict::new(py);
                for info in <CascadeOptions as Options>::OPTIONS {
                    d.set_item(info.name, py_value(py, info.get(c.options()))?)?;
                }
                Ok(Some(d))
            }
            _ => Ok(None),
        }
    }

    /// For the PFC: the gains in use (`kx`, `ky`, `g`, `u_aff`,
    /// `coincidence_points`); `None` for the cascade.
    fn pfc_gains<'py>(slf: &Bound<'py, Self>, py: Python<'py>) -> Res<Option<Bound<'py, PyDict>>> {
        let mut this = held(slf)?;
        let AnyController::Pfc(c) = &mut this.inner else {
            return Ok(None);
        };
        let g = c.gains_in_use();
        let d = PyDict::new(py);
        d.set_item("kx", PyArray1::from_slice(py, g.kx().as_slice()))?;
        d.set_item("ky", PyArray1::from_slice(py, g.ky().as_slice()))?;
        let rows: Vec<Vec<f64>> = g.g().iter().map(|v| vec![v[0], v[1]]).collect();
        d.set_item(
            "g",
            PyArray2::from_vec2(py, &rows).map_err(|e| raise(Kind::Input, e.to_string()))?,
        )?;
        d.set_item("u_aff", g.u_aff())?;
        d.set_item("coincidence_points", g.coincidence_points().to_vec())?;
        d.set_item("alpha", g.alpha())?;
        let m = c.internal_model();
        let dm = core(m.discretize(c.ts()).map_err(CoreError::from))?;
        d.set_item("a", crate::array2(py, &dm.a()))?;
        d.set_item("b", PyArray1::from_slice(py, dm.b().as_slice()))?;
        d.set_item("e", PyArray1::from_slice(py, dm.e().as_slice()))?;
        d.set_item("a1", m.a1)?;
        d.set_item("den", m.den)?;
        d.set_item("b3", m.b3)?;
        Ok(Some(d))
    }
}

/// The log of a run as a dict of numpy arrays.
fn log_dict<'py>(py: Python<'py>, log: &SimLog, sc: &Scenario) -> Res<Bound<'py, PyDict>> {
    let n = log.t.len();
    // Each log field goes into one flat buffer that numpy adopts without a
    // copy: no per-row allocation.
    let flat =
        |cols: usize, row: &dyn Fn(usize, &mut Vec<f64>)| -> Res<Bound<'py, PyArray2<f64>>> {
            let mut v = Vec::with_capacity(n * cols);
            for i in 0..n {
                row(i, &mut v);
            }
            let a = numpy::ndarray::Array2::from_shape_vec((n, cols), v)
                .map_err(|e| raise(Kind::Input, e.to_string()))?;
            Ok(numpy::IntoPyArray::into_pyarray(a, py))
        };
    let info = &log.info;
    let d = PyDict::new(py);
    d.set_item("t", PyArray1::from_slice(py, &log.t))?;
    type Row<'a> = &'a dyn Fn(usize, &mut Vec<f64>);
    let tables: [(&str, usize, Row<'_>); 7] = [
        ("state", 8, &|i, v| {
            v.extend_from_slice(log.state[i].as_slice())
        }),
        ("measured", 8, &|i, v| {
            v.extend_from_slice(log.measured[i].as_slice())
        }),
        ("pose", 2, &|i, v| {
            v.extend_from_slice(log.pose[i].as_slice())
        }),
        ("tau", 3, &|i, v| v.extend_from_slice(log.tau[i].as_slice())),
        ("tau_command", 3, &|i, v| {
            v.extend_from_slice(log.tau_command[i].as_slice())
        }),
        ("command", 2, &|i, v| {
            v.extend([info[i].d_cmd, info[i].theta_p_cmd])
        }),
        ("estimates", 3, &|i, v| {
            v.extend([info[i].a1, info[i].b1, info[i].tau_s])
        }),
    ];
    for (key, cols, row) in tables {
        d.set_item(key, flat(cols, row)?)?;
    }
    type Column = fn(&TickInfo) -> f64;
    let columns: [(&str, Column); 4] = [
        ("f_d", |i| i.f_d),
        ("u_pfc", |i| i.u_pfc),
        ("u_limited", |i| i.u_limited),
        ("load_estimate", |i| i.load_mass),
    ];
    for (key, f) in columns {
        d.set_item(key, PyArray1::from_vec(py, info.iter().map(f).collect()))?;
    }
    d.set_item("fallen", log.fall_time.is_some())?;
    d.set_item("fall_time", log.fall_time)?;
    d.set_item("status", status_dict(py, &log.status)?)?;
    d.set_item("shaping", shaping_dict(py, &log.shaping)?)?;
    crate::sensing::wheels_item(py, &d, log)?;
    crate::sensing::imu_item(py, &d, log)?;
    let p = &sc.params;
    d.set_item(
        "f_limit",
        twmr_core::constraints::force_limit(
            p.wheel_gear_ratio,
            p.wheel_torque_limit,
            p.wheel_radius,
        ),
    )?;
    Ok(d)
}

/// Run a scenario (a dict from `twmr.Scenario.to_dict()`) in closed loop with
/// a copy of `controller` (it is reset first; the caller's object is left as
/// it was). Releases the GIL. Returns a dict of numpy arrays (`state`: the true
/// states; `measured`: what the controller was given, after the sensor model).
#[pyfunction]
pub(crate) fn simulate<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyDict>,
    controller: &Bound<'py, PyController>,
) -> Res<Bound<'py, PyDict>> {
    let sc = self::scenario(scenario)?;
    // A copy: the caller's controller is free (for other threads) while this runs.
    let mut ctrl = copy_of(controller)?;
    let log = crate::detached(py, |stop| {
        run_sim(&sc, ctrl.get(), &mut || stop.load(Ordering::Relaxed))
    })?;
    log_dict(py, &log, &sc)
}

/// Run many scenarios, each with (a copy of) its controller, on `threads`
/// worker threads (`None`: one per core) with the GIL released. The results
/// are in the order of the inputs and bit-identical to `simulate` one by one,
/// whatever the thread count: each run is independent and deterministic.
#[pyfunction]
#[pyo3(signature = (scenarios, controllers, threads=None))]
pub(crate) fn simulate_batch<'py>(
    py: Python<'py>,
    scenarios: Vec<Bound<'py, PyDict>>,
    controllers: Vec<Bound<'py, PyController>>,
    threads: Option<Bound<'py, PyAny>>,
) -> Res<Vec<Bound<'py, PyDict>>> {
    use rayon::prelude::*;
    if controllers.len() != scenarios.len() {
        return Err(PyErr::from(Error(CoreError::Shape {
            name: "controllers",
            expected: scenarios.len(),
            got: controllers.len(),
        })));
    }
    let scs: Vec<Scenario> = scenarios
        .iter()
        .map(|d| self::scenario(d))
        .collect::<Res<_>>()?;
    let mut ctrls: Vec<AnyController> = controllers.iter().map(copy_of).collect::<Res<_>>()?;
    let threads = crate::threads_of(threads)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| raise(Kind::Config, format!("cannot start worker threads: {e}")))?;
    // The logs of a batch are all held at once: bound their total before
    // running anything (each run is bounded by its own validation too).
    let mut total = 0usize;
    for (sc, c) in scs.iter().zip(ctrls.iter_mut()) {
        total = total.saturating_add(core(sc.validate(c.get().ts()))?.ticks);
    }
    if total > MAX_BATCH_TICKS {
        return core(Err(CoreError::TooLarge {
            name: "scenarios",
            value: scs.len() as f64,
            requested: total as f64,
            what: "controller ticks in all",
            limit: MAX_BATCH_TICKS as f64,
            hint: "twmr_core::sim::MAX_BATCH_TICKS; run the batch in parts",
        }));
    }
    let logs: Vec<Result<SimLog, CoreError>> = crate::detached(py, |stop| {
        Ok(pool.install(|| {
            scs.par_iter()
                .zip(ctrls.par_iter_mut())
                .map(|(sc, c)| run_sim(sc, c.get(), &mut || stop.load(Ordering::Relaxed)))
                .collect()
        }))
    })?;
    logs.into_iter()
        .zip(&scs)
        .map(|(log, sc)| log_dict(py, &core(log)?, sc))
        .collect()
}

/// Wall-clock time of each tick (ns) of a copy of `controller`, reset to
/// `command` at `states[0]` and fed the rows of `states` at the times `t`
/// (e.g. the log of a closed-loop run, which it then repeats exactly: the
/// controller is deterministic). Releases the GIL.
#[pyfunction]
pub(crate) fn time_ticks<'py>(
    py: Python<'py>,
    controller: &Bound<'py, PyController>,
    command: &Bound<'py, PyDict>,
    t: numpy::PyReadonlyArray1<'py, f64>,
    states: numpy::PyReadonlyArray2<'py, f64>,
) -> Res<Bound<'py, PyArray1<f64>>> {
    let cmd = trajectory(command)?;
    let t = t.as_array().to_vec();
    let s = states.as_array();
    if s.ncols() != 8 || s.nrows() != t.len() || t.is_empty() {
        return Err(raise(
            Kind::Input,
            format!(
                "`states` must be ({}, 8) for {} times, got {:?}",
                t.len(),
                t.len(),
                s.shape()
            ),
        ));
    }
    let xs: Vec<State> = s
        .rows()
        .into_iter()
        .map(|r| State::from_iterator(r.iter().copied()))
        .collect();
    let mut ctrl = copy_of(controller)?;
    let ns = py.detach(move || {
        let c = ctrl.get();
        c.reset(&cmd, &xs[0]);
        let mut out = Vec::with_capacity(t.len());
        for (ti, x) in t.iter().zip(&xs) {
            let start = std::time::Instant::now();
            let tau = c.tick(*ti, x);
            let el = start.elapsed();
            std::hint::black_box(tau);
            out.push(el.as_nanos() as f64);
        }
        out
    });
    Ok(PyArray1::from_vec(py, ns))
}
