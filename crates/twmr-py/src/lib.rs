//! Python bindings of twmr-core: the extension module `twmr._core`.
//!
//! Only conversion lives here: arrays in and out, parameters from the Python
//! `twmr.RobotParams`, and the one mapping from [`CoreError`] onto the
//! exception tree of `twmr.exceptions`. The harness (scenarios, plots) is
//! Python code in `python/twmr`.

use nalgebra::{SMatrix, SVector};
use numpy::{
    AllowTypeChange, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayLike1, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyException, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList, PyTuple, PyType};
use twmr_core::params::{FieldValue, FIELDS};
use twmr_core::plant::{check_step, External, Integrator, Plant, Pose, State, Torque};
use twmr_core::{CoreError, RobotParams};

mod command;
mod control;
mod convert;
mod envs;
mod sensing;

/// The members of the exception tree below `TwmrError`, each also a subclass
/// of a builtin so that `except ValueError` catches it.
#[derive(Clone, Copy)]
enum Kind {
    Base,
    Parameter,
    Input,
    InputType,
    Config,
    Numerical,
}

impl Kind {
    const ALL: [Kind; 6] = [
        Kind::Base,
        Kind::Parameter,
        Kind::Input,
        Kind::InputType,
        Kind::Config,
        Kind::Numerical,
    ];
    fn name(self) -> &'static str {
        match self {
            Kind::Base => "TwmrError",
            Kind::Parameter => "ParameterError",
            Kind::Input => "InputError",
            Kind::InputType => "InputTypeError",
            Kind::Config => "ConfigError",
            Kind::Numerical => "NumericalError",
        }
    }
    fn doc(self) -> &'static str {
        match self {
            Kind::Base => "Base class of every error twmr raises.",
            Kind::Parameter => "A robot parameter is unknown or outside its physical range.",
            Kind::Input => "An argument has the wrong shape, a non-finite entry or a bad value.",
            Kind::InputType => "An argument has the wrong type.",
            Kind::Config => "A configuration (TOML text, option name) is invalid.",
            Kind::Numerical => "The computation asked for has no solution (e.g. no equilibrium).",
        }
    }
    fn cell(self) -> &'static PyOnceLock<Py<PyType>> {
        static CELLS: [PyOnceLock<Py<PyType>>; 6] = [
            PyOnceLock::new(),
            PyOnceLock::new(),
            PyOnceLock::new(),
            PyOnceLock::new(),
            PyOnceLock::new(),
            PyOnceLock::new(),
        ];
        &CELLS[self as usize]
    }
    /// The exception class, created on first use as
    /// `type(name, (TwmrError, builtin), {...})` (`TwmrError` itself derives
    /// from `Exception`).
    fn class(self, py: Python<'_>) -> PyResult<&Py<PyType>> {
        self.cell().get_or_try_init(py, || {
            let bases = match self {
                Kind::Base => PyTuple::new(py, [py.get_type::<PyException>()])?,
                _ => {
                    let builtin = match self {
                        Kind::InputType => py.get_type::<PyTypeError>(),
                        _ => py.get_type::<PyValueError>(),
                    };
                    PyTuple::new(py, [Kind::Base.class(py)?.bind(py).clone(), builtin])?
                }
            };
            let ns = PyDict::new(py);
            ns.set_item("__module__", "twmr.exceptions")?;
            ns.set_item("__doc__", self.doc())?;
            let ty = py
                .get_type::<PyType>()
                .call1((self.name(), bases, ns))?
                .cast_into::<PyType>()?;
            Ok(ty.unbind())
        })
    }
}

fn raise(kind: Kind, msg: String) -> PyErr {
    Python::attach(|py| match kind.class(py) {
        Ok(ty) => PyErr::from_type(ty.bind(py).clone(), msg),
        Err(e) => e,
    })
}

/// `CoreError` newtype so the one `From` mapping can live here.
struct Error(CoreError);

impl From<CoreError> for Error {
    fn from(e: CoreError) -> Self {
        Error(e)
    }
}

impl From<Error> for PyErr {
    fn from(Error(e): Error) -> PyErr {
        error_with(e, "")
    }
}

/// The Python exception of `e`, its message after `prefix`.
fn error_with(e: CoreError, prefix: &str) -> PyErr {
    {
        let kind = match &e {
            CoreError::Interrupted => {
                return pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted")
            }
            CoreError::InvalidParameter { .. } => Kind::Parameter,
            CoreError::NonFinite { .. }
            | CoreError::Shape { .. }
            | CoreError::InvalidArgument { .. }
            | CoreError::TooLarge { .. }
            | CoreError::StepRatio { .. } => Kind::Input,
            CoreError::NoEquilibrium { .. } | CoreError::NonFiniteResult { .. } => Kind::Numerical,
            CoreError::UnknownName { .. }
            | CoreError::OptionNeeds { .. }
            | CoreError::Config { .. }
            | CoreError::Pfc(_) => Kind::Config,
        };
        raise(kind, format!("{prefix}{e}"))
    }
}

type Res<T> = Result<T, PyErr>;
/// A pair of 1-D arrays (state and torque, or state and pose).
type Arrays1<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);
/// A pair of 2-D arrays (A and B of a linearization).
type Arrays2<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

fn core<T>(r: Result<T, CoreError>) -> Res<T> {
    r.map_err(|e| PyErr::from(Error(e)))
}

/// How often a long call checks for Ctrl-C while its work runs.
const SIGNAL_POLL: std::time::Duration = std::time::Duration::from_millis(20);

/// Run `work` with the GIL released, on a worker thread, while this thread
/// checks for signals (Ctrl-C) every 20 ms. On a signal the `stop` flag
/// handed to `work` is set; `work` polls it at a bounded interval and returns
/// [`CoreError::Interrupted`], and the signal's exception (`KeyboardInterrupt`)
/// is raised. A panic inside `work` (a bug) is caught and raised as
/// `TwmrError`, so no `PanicException` (a `BaseException`) reaches Python.
fn detached<R: Send>(
    py: Python<'_>,
    work: impl FnOnce(&std::sync::atomic::AtomicBool) -> Result<R, CoreError> + Send,
) -> Res<R> {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::mpsc;
    let stop = AtomicBool::new(false);
    let mut signal: Option<PyErr> = None;
    let outcome = py.detach(|| {
        std::thread::scope(|s| {
            let (tx, rx) = mpsc::channel();
            let stop = &stop;
            s.spawn(move || {
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(stop)));
                // The receiver waits for this; it cannot be gone.
                let _ = tx.send(r);
            });
            loop {
                match rx.recv_timeout(SIGNAL_POLL) {
                    Ok(r) => break Some(r),
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        if signal.is_none() {
                            if let Err(e) = Python::attach(|py| py.check_signals()) {
                                signal = Some(e);
                                stop.store(true, Ordering::Relaxed);
                            }
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Disconnected) => break None,
                }
            }
        })
    });
    if let Some(e) = signal {
        return Err(e);
    }
    match outcome {
        Some(Ok(r)) => core(r),
        Some(Err(payload)) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(raise(
                Kind::Base,
                format!("internal error in twmr (a bug, please report it): {msg}"),
            ))
        }
        None => Err(raise(
            Kind::Base,
            "internal error in twmr: worker lost".into(),
        )),
    }
}

/// The most steps a rollout ([`PyPlant::rollout`], `slip_rollout`) takes in
/// one call: its output is `(n_steps + 1) x N` floats, so this caps it at
/// 640 MB for the rolling state (8), 960 MB for the slip state (12).
const MAX_ROLLOUT_STEPS: usize = 10_000_000;

/// `n_steps` steps of `step` from `x0` with the GIL released (Ctrl-C polled
/// every 65,536 steps): the states as an `(n_steps + 1, N)` array, the first
/// `x0`; a non-finite state stops it with [`CoreError::NonFiniteResult`]. `hint` ends the message when `n_steps` exceeds
/// [`MAX_ROLLOUT_STEPS`] (what to call instead).
pub(crate) fn rollout_states<'py, const N: usize>(
    py: Python<'py>,
    hint: &'static str,
    x0: SVector<f64, N>,
    n_steps: usize,
    step: impl Fn(&SVector<f64, N>) -> SVector<f64, N> + Send,
) -> Res<Bound<'py, PyArray2<f64>>> {
    if n_steps > MAX_ROLLOUT_STEPS {
        return core(Err(CoreError::TooLarge {
            name: "n_steps",
            value: n_steps as f64,
            requested: n_steps as f64,
            what: "rollout steps",
            limit: MAX_ROLLOUT_STEPS as f64,
            hint,
        }));
    }
    let flat = detached(py, move |stop| {
        let mut out = Vec::with_capacity((n_steps + 1) * N);
        let mut x = x0;
        out.extend_from_slice(x.as_slice());
        for k in 0..n_steps {
            if k % 65_536 == 65_535 && stop.load(std::sync::atomic::Ordering::Relaxed) {
                return Err(CoreError::Interrupted);
            }
            x = step(&x);
            // A state that overflowed is an error, not a result (as `step`).
            twmr_core::plant::check_result(x.as_slice())?;
            out.extend_from_slice(x.as_slice());
        }
        Ok(out)
    })?;
    let arr = numpy::ndarray::Array2::from_shape_vec((n_steps + 1, N), flat)
        .map_err(|e| raise(Kind::Input, e.to_string()))?;
    Ok(numpy::IntoPyArray::into_pyarray(arr, py))
}

/// `obj` as a 1-D float array: a float64 array as it is, any other real
/// array-like (integers, a list of numbers) converted. Complex, boolean,
/// string and object arrays are refused (numpy would drop an imaginary part
/// or parse a string), naming `name`; `expected` says what it must be.
pub(crate) fn real_1d<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    expected: &str,
) -> Res<PyArrayLike1<'py, f64, AllowTypeChange>> {
    if obj.cast::<PyArray1<f64>>().is_ok() {
        return obj
            .extract()
            .map_err(|_| raise(Kind::InputType, format!("`{name}` must be {expected}")));
    }
    let not_numbers = || {
        raise(
            Kind::InputType,
            format!("`{name}` must be {expected}, got {}", type_name(obj)),
        )
    };
    let text = obj.is_instance_of::<pyo3::types::PyString>()
        || obj.is_instance_of::<pyo3::types::PyBytes>()
        || obj.is_instance_of::<pyo3::types::PyByteArray>();
    if text {
        return Err(not_numbers());
    }
    let arr: Bound<'py, numpy::PyUntypedArray> = match obj.cast::<numpy::PyUntypedArray>() {
        Ok(a) => a.clone(),
        Err(_) => obj
            .py()
            .import("numpy")?
            .call_method1("asarray", (obj,))
            .map_err(|_| not_numbers())?
            .cast_into()
            .map_err(|_| not_numbers())?,
    };
    let dtype = arr.dtype();
    let kind = dtype.kind();
    if !matches!(kind, b'f' | b'i' | b'u') {
        let what = match kind {
            b'c' => "complex numbers".to_string(),
            b'b' => "booleans".to_string(),
            _ => format!(
                "values of dtype {}",
                dtype.str().map(|s| s.to_string()).unwrap_or_default()
            ),
        };
        return Err(raise(
            Kind::InputType,
            format!("`{name}` must be {expected} (real), got {what}"),
        ));
    }
    if arr.ndim() != 1 {
        return Err(raise(
            Kind::Input,
            format!("`{name}` must be 1-D, got shape {:?}", arr.shape()),
        ));
    }
    arr.extract().map_err(|_| not_numbers())
}

/// A length-`N` float vector from any 1-D real array-like, checked for
/// type, shape and finiteness.
fn vector<const N: usize>(obj: &Bound<'_, PyAny>, name: &'static str) -> Res<SVector<f64, N>> {
    let expected = format!("a sequence of {N} numbers");
    let arr = real_1d(obj, name, &expected)?;
    let view = arr.as_array();
    if view.len() != N {
        return Err(PyErr::from(Error(CoreError::Shape {
            name,
            expected: N,
            got: view.len(),
        })));
    }
    let v = SVector::<f64, N>::from_iterator(view.iter().copied());
    core(twmr_core::error::check_finite(name, v.as_slice()))?;
    Ok(v)
}

/// Any 1-D real array-like of floats (converted if need be), else an
/// `InputTypeError` saying `` `name` must be `expected` ``.
fn floats<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    expected: &str,
) -> Res<PyArrayLike1<'py, f64, AllowTypeChange>> {
    real_1d(obj, name, expected)
}

fn array1<'py, const N: usize>(py: Python<'py>, v: &SVector<f64, N>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}

fn array2<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &SMatrix<f64, R, C>,
) -> Bound<'py, PyArray2<f64>> {
    let rows: Vec<Vec<f64>> = (0..R)
        .map(|i| (0..C).map(|j| m[(i, j)]).collect())
        .collect();
    // Rows all have length C, so this cannot fail.
    PyArray2::from_vec2(py, &rows).unwrap_or_else(|_| PyArray2::zeros(py, [R, C], false))
}

/// A number named `name` (see [`convert::number`]); non-finite values are
/// left to the range check of the caller (`finite`).
fn scalar(obj: &Bound<'_, PyAny>, name: &str, finite: convert::Finite) -> Res<f64> {
    convert::number(obj, &format!("`{name}`"), finite)
}

/// `value`, or the number 0 where it was not given.
fn zero_or<'py>(py: Python<'py>, value: Option<&Bound<'py, PyAny>>) -> Bound<'py, PyAny> {
    match value {
        Some(v) if !v.is_none() => v.clone(),
        _ => pyo3::types::PyFloat::new(py, 0.0).into_any(),
    }
}

/// A rollout's `n_steps` (a count; its limit is [`MAX_ROLLOUT_STEPS`],
/// checked by [`rollout_states`] with a message naming the limit).
pub(crate) fn n_steps_of(v: &Bound<'_, PyAny>) -> Res<usize> {
    let n = convert::count(v, "`n_steps`", u64::MAX)?;
    Ok(usize::try_from(n).unwrap_or(usize::MAX))
}

/// A plant step's result: finite, or [`CoreError::NotFinite`] (a torque or
/// push far beyond what the model integrates, e.g. `tau = 1e308`).
fn check_result(x: &[f64]) -> Result<(), CoreError> {
    twmr_core::plant::check_result(x)
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

fn field_value(name: &str, is_vector: bool, v: &Bound<'_, PyAny>) -> Res<FieldValue> {
    if is_vector {
        let text = v.is_instance_of::<pyo3::types::PyBytes>()
            || v.is_instance_of::<pyo3::types::PyByteArray>()
            || v.is_instance_of::<pyo3::types::PyString>();
        if text {
            return Err(raise(
                Kind::InputType,
                format!("`{name}` must be three numbers, got {}", type_name(v)),
            ));
        }
        let items = v.try_iter().map_err(|_| {
            raise(
                Kind::InputType,
                format!("`{name}` must be three numbers, got {}", type_name(v)),
            )
        })?;
        let mut xs = Vec::with_capacity(3);
        for item in items {
            if xs.len() > 3 {
                break;
            }
            let what = format!("`{name}[{}]`", xs.len());
            xs.push(convert::number(&item?, &what, convert::Finite::Any)?);
        }
        match xs.as_slice() {
            [a, b, c] => Ok(FieldValue::Vector3([*a, *b, *c])),
            _ => Err(raise(
                Kind::Parameter,
                format!("`{name}` must be three numbers, got {}", xs.len()),
            )),
        }
    } else {
        // A parameter's own range check refuses NaN (ParameterError).
        Ok(FieldValue::Scalar(scalar(v, name, convert::Finite::Any)?))
    }
}

/// Robot parameters from a mapping (unknown keys are errors, missing keys keep
/// the reference robot's values) or from any object with the field attributes
/// (`twmr.RobotParams`).
fn params_from_py(obj: &Bound<'_, PyAny>) -> Res<RobotParams> {
    let mut p = RobotParams::default();
    if let Ok(d) = obj.cast::<PyDict>() {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let info = RobotParams::field_info(&key)
                .ok_or_else(|| raise(Kind::Parameter, format!("unknown parameter `{key}`")))?;
            core(p.set(&key, field_value(&key, info.is_vector, &v)?))?;
        }
    } else {
        for f in FIELDS {
            let v = obj.getattr(f.name).map_err(|_| {
                raise(
                    Kind::InputType,
                    format!(
                        "expected twmr.RobotParams or a dict, got {} (no attribute `{}`)",
                        type_name(obj),
                        f.name
                    ),
                )
            })?;
            core(p.set(f.name, field_value(f.name, f.is_vector, &v)?))?;
        }
    }
    Ok(p)
}

fn params_to_dict<'py>(py: Python<'py>, p: &RobotParams) -> Res<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for f in FIELDS {
        match p.get(f.name) {
            Some(FieldValue::Scalar(x)) => d.set_item(f.name, x)?,
            Some(FieldValue::Vector3(v)) => d.set_item(f.name, PyTuple::new(py, v)?)?,
            None => {}
        }
    }
    Ok(d)
}

fn integrator(name: &str) -> Res<Integrator> {
    core(<Integrator as twmr_core::options::Named>::parse(name))
}

/// The nonlinear model of the robot, eq. (5)-(10).
#[pyclass(name = "Plant", module = "twmr._core", frozen, subclass)]
struct PyPlant {
    inner: Plant,
}

/// The most worker threads per core a call starts (`threads` of
/// `simulate_batch` and `VecPlant`): more only adds switching, and each is an
/// OS thread with its own stack.
pub(crate) const MAX_THREADS_PER_CORE: usize = 4;

/// The cores of this machine (1 if unknown).
fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The most worker threads a call starts: [`MAX_THREADS_PER_CORE`] times
/// the cores this process may use.
#[pyfunction]
fn max_threads() -> usize {
    MAX_THREADS_PER_CORE * cores()
}

/// A `threads` argument: `None` (0 for rayon: one per core) or a count from
/// 1 to [`MAX_THREADS_PER_CORE`] times the cores.
pub(crate) fn threads_of(threads: Option<Bound<'_, PyAny>>) -> Res<usize> {
    let Some(t) = threads.filter(|t| !t.is_none()) else {
        return Ok(0);
    };
    let most = max_threads();
    let n = convert::count(&t, "`threads`", u64::MAX)?;
    if n == 0 || n > most as u64 {
        return Err(raise(
            Kind::Input,
            format!(
                "`threads` must be from 1 to {most} ({MAX_THREADS_PER_CORE} per core on \
                 this machine's {} cores), got {n}",
                cores()
            ),
        ));
    }
    Ok(n as usize)
}

/// Any Python object (an argument to convert).
type Obj<'py> = Bound<'py, PyAny>;
/// A 1-D float array returned to Python.
type Array<'py> = Bound<'py, PyArray1<f64>>;
/// A term of the dynamics at `(q, q')`: bias, Coriolis, friction.
type MotionTerm = fn(&Plant, &SVector<f64, 4>, &SVector<f64, 4>) -> SVector<f64, 4>;

impl PyPlant {
    /// `term` of the model at the generalized coordinates `q` and rates `q_dot`.
    fn of_motion<'py>(
        &self,
        py: Python<'py>,
        q: &Obj<'py>,
        q_dot: &Obj<'py>,
        term: MotionTerm,
    ) -> Res<Array<'py>> {
        let (q, qd) = (vector::<4>(q, "q")?, vector::<4>(q_dot, "q_dot")?);
        Ok(array1(py, &term(&self.inner, &q, &qd)))
    }

    /// The state, torque and push of a call of the dynamics.
    fn inputs(
        &self,
        state: &Obj<'_>,
        tau: &Obj<'_>,
        push_force: &Obj<'_>,
        push_height: Option<&Obj<'_>>,
    ) -> Res<(State, Torque, External)> {
        let x = vector::<8>(state, "state")?;
        let tau = vector::<3>(tau, "tau")?;
        Ok((x, tau, self.external(push_force, push_height)?))
    }

    fn external(&self, push_force: &Obj<'_>, push_height: Option<&Obj<'_>>) -> Res<External> {
        let ext = External {
            push_force: scalar(push_force, "push_force", convert::Finite::Yes)?,
            push_height: match push_height {
                Some(h) if !h.is_none() => scalar(h, "push_height", convert::Finite::Yes)?,
                _ => self.inner.params().body_com_height,
            },
        };
        core(twmr_core::error::check_finite(
            "push",
            &[ext.push_force, ext.push_height],
        ))?;
        Ok(ext)
    }
}

#[pymethods]
impl PyPlant {
    #[new]
    fn new(params: &Bound<'_, PyAny>) -> Res<Self> {
        Ok(Self {
            inner: core(Plant::new(params_from_py(params)?))?,
        })
    }

    /// The parameters as a plain dict (`twmr.Plant.params` wraps it).
    fn params_dict<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        params_to_dict(py, self.inner.params())
    }

    /// `a1` of eq. (25) (N m).
    #[getter]
    fn a1(&self) -> f64 {
        self.inner.a1()
    }

    /// `b1` of eq. (26) at the given angles (N m).
    fn b1(&self, theta_p: &Obj<'_>, theta_a: &Obj<'_>) -> Res<f64> {
        let theta_p = scalar(theta_p, "theta_p", convert::Finite::Any)?;
        let theta_a = scalar(theta_a, "theta_a", convert::Finite::Any)?;
        Ok(self.inner.b1(theta_p, theta_a))
    }

    fn mass_matrix<'py>(&self, py: Python<'py>, q: &Obj<'py>) -> Res<Bound<'py, PyArray2<f64>>> {
        Ok(array2(py, &self.inner.mass_matrix(&vector::<4>(q, "q")?)))
    }

    fn bias<'py>(&self, py: Python<'py>, q: &Obj<'py>, q_dot: &Obj<'py>) -> Res<Array<'py>> {
        self.of_motion(py, q, q_dot, Plant::bias)
    }

    fn coriolis<'py>(&self, py: Python<'py>, q: &Obj<'py>, q_dot: &Obj<'py>) -> Res<Array<'py>> {
        self.of_motion(py, q, q_dot, Plant::coriolis)
    }

    fn gravity<'py>(&self, py: Python<'py>, q: &Obj<'py>) -> Res<Array<'py>> {
        Ok(array1(py, &self.inner.gravity(&vector::<4>(q, "q")?)))
    }

    fn friction<'py>(&self, py: Python<'py>, q: &Obj<'py>, q_dot: &Obj<'py>) -> Res<Array<'py>> {
        self.of_motion(py, q, q_dot, Plant::friction)
    }

    fn input_matrix<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        array2(py, &self.inner.input_matrix())
    }

    #[pyo3(
        signature = (state, tau, *, push_force=None, push_height=None),
        text_signature = "($self, state, tau, *, push_force=0.0, push_height=None)"
    )]
    fn dynamics<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        push_force: Option<&Bound<'py, PyAny>>,
        push_height: Option<&Bound<'py, PyAny>>,
    ) -> Res<Bound<'py, PyArray1<f64>>> {
        let (x, tau, ext) = self.inputs(state, tau, &zero_or(py, push_force), push_height)?;
        Ok(array1(py, &self.inner.dynamics(&x, &tau, &ext)))
    }

    #[pyo3(
        signature = (state, tau, dt, method="rk4", *, push_force=None, push_height=None),
        text_signature = "($self, state, tau, dt, method='rk4', *, push_force=0.0, push_height=None)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
        method: &str,
        push_force: Option<&Bound<'py, PyAny>>,
        push_height: Option<&Bound<'py, PyAny>>,
    ) -> Res<Bound<'py, PyArray1<f64>>> {
        let (x, tau, ext) = self.inputs(state, tau, &zero_or(py, push_force), push_height)?;
        let dt = scalar(dt, "dt", convert::Finite::Any)?;
        let m = integrator(method)?;
        core(check_step(x.as_slice(), &tau, &ext, dt))?;
        let xn = self.inner.step(&x, &tau, &ext, dt, m);
        core(check_result(xn.as_slice()))?;
        Ok(array1(py, &xn))
    }

    #[pyo3(
        signature = (state, pose, tau, dt, method="rk4", *, push_force=None, push_height=None),
        text_signature = "($self, state, pose, tau, dt, method='rk4', *, push_force=0.0, \
                          push_height=None)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn step_with_pose<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        pose: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
        method: &str,
        push_force: Option<&Bound<'py, PyAny>>,
        push_height: Option<&Bound<'py, PyAny>>,
    ) -> Res<Arrays1<'py>> {
        let (x, tau, ext) = self.inputs(state, tau, &zero_or(py, push_force), push_height)?;
        let pose: Pose = vector::<2>(pose, "pose")?;
        let dt = scalar(dt, "dt", convert::Finite::Any)?;
        let m = integrator(method)?;
        core(check_step(x.as_slice(), &tau, &ext, dt))?;
        let (xn, pn) = self.inner.step_with_pose(&x, &pose, &tau, &ext, dt, m);
        core(check_result(xn.as_slice()))?;
        core(check_result(pn.as_slice()))?;
        Ok((array1(py, &xn), array1(py, &pn)))
    }

    /// Integrate `n_steps` fixed steps with constant torque (GIL released);
    /// returns the states, shape `(n_steps + 1, 8)`, the first being `state`.
    #[pyo3(signature = (state, tau, dt, n_steps, method="rk4"))]
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        dt: &Bound<'py, PyAny>,
        n_steps: &Bound<'py, PyAny>,
        method: &str,
    ) -> Res<Bound<'py, PyArray2<f64>>> {
        let x0 = vector::<8>(state, "state")?;
        let tau = vector::<3>(tau, "tau")?;
        let dt = scalar(dt, "dt", convert::Finite::Any)?;
        let n_steps = n_steps_of(n_steps)?;
        let m = integrator(method)?;
        core(check_step(x0.as_slice(), &tau, &External::NONE, dt))?;
        let plant = &self.inner;
        let hint = "10^7 steps in one call; call rollout again from the last state";
        rollout_states(py, hint, x0, n_steps, |x| {
            plant.step(x, &tau, &External::NONE, dt, m)
        })
    }

    fn energy(&self, state: &Bound<'_, PyAny>) -> Res<f64> {
        Ok(self.inner.energy(&vector::<8>(state, "state")?))
    }

    #[pyo3(
        signature = (load_mass=None, arm_angle=None),
        text_signature = "($self, load_mass=None, arm_angle=...)"
    )]
    fn equilibrium<'py>(
        &self,
        py: Python<'py>,
        load_mass: Option<&Bound<'py, PyAny>>,
        arm_angle: Option<&Bound<'py, PyAny>>,
    ) -> Res<Arrays1<'py>> {
        let load_mass = match load_mass {
            Some(m) if !m.is_none() => Some(scalar(m, "load_mass", convert::Finite::Any)?),
            _ => None,
        };
        let arm_angle = match arm_angle {
            Some(a) if !a.is_none() => scalar(a, "arm_angle", convert::Finite::Any)?,
            _ => std::f64::consts::FRAC_PI_2,
        };
        let (x, tau) = core(self.inner.equilibrium(load_mass, arm_angle))?;
        Ok((array1(py, &x), array1(py, &tau)))
    }

    fn linearize<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> Res<Arrays2<'py>> {
        let x: State = vector::<8>(state, "state")?;
        let tau: Torque = vector::<3>(tau, "tau")?;
        let (a, b) = self.inner.linearize(&x, &tau);
        Ok((array2(py, &a), array2(py, &b)))
    }

    fn __repr__(&self) -> String {
        let p = self.inner.params();
        format!(
            "Plant(load_mass={}, a1={:.4}, wheel_torque_limit={})",
            p.load_mass,
            self.inner.a1(),
            p.wheel_torque_limit
        )
    }
}

/// `(name, symbol, unit, is_vector, constraint)` of every robot parameter.
#[pyfunction]
fn param_fields<'py>(py: Python<'py>) -> Res<Bound<'py, PyList>> {
    let rows: Vec<Bound<'py, PyTuple>> = FIELDS
        .iter()
        .map(|f| {
            let c = match f.constraint {
                twmr_core::params::Constraint::Positive => "positive",
                twmr_core::params::Constraint::NonNegative => "non-negative",
                twmr_core::params::Constraint::AtLeastNano => "at least 1e-9",
            };
            PyTuple::new(
                py,
                [
                    f.name.into_pyobject(py)?.into_any(),
                    f.symbol.into_pyobject(py)?.into_any(),
                    f.unit.into_pyobject(py)?.into_any(),
                    pyo3::types::PyBool::new(py, f.is_vector)
                        .to_owned()
                        .into_any(),
                    c.into_pyobject(py)?.into_any(),
                ],
            )
        })
        .collect::<PyResult<_>>()?;
    PyList::new(py, rows)
}

/// The reference robot's parameters as a dict.
#[pyfunction]
fn default_params(py: Python<'_>) -> Res<Bound<'_, PyDict>> {
    params_to_dict(py, &RobotParams::default())
}

/// Validate parameters (a dict or a `RobotParams`) and return them as a dict.
#[pyfunction]
fn validate_params<'py>(py: Python<'py>, params: &Bound<'py, PyAny>) -> Res<Bound<'py, PyDict>> {
    let p = params_from_py(params)?;
    core(p.validate())?;
    params_to_dict(py, &p)
}

/// Parameters as TOML text (exact round trip).
/// Check that `params` describe rigid bodies that can exist
/// (`RobotParams::check_physical`); raises `ParameterError` if not.
#[pyfunction]
fn check_physical(params: &Bound<'_, PyAny>) -> Res<()> {
    core(params_from_py(params)?.check_physical())
}

#[pyfunction]
fn params_to_toml(params: &Bound<'_, PyAny>) -> Res<String> {
    Ok(params_from_py(params)?.to_toml_string())
}

/// Parameters (as a dict) from TOML text.
#[pyfunction]
fn params_from_toml<'py>(py: Python<'py>, text: &str) -> Res<Bound<'py, PyDict>> {
    params_to_dict(py, &core(RobotParams::from_toml_str(text))?)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    for k in Kind::ALL {
        m.add(k.name(), k.class(py)?.bind(py))?;
    }
    m.add_class::<PyPlant>()?;
    m.add_class::<control::PyController>()?;
    m.add_class::<envs::PyVecPlant>()?;
    m.add_class::<sensing::PySensor>()?;
    m.add_function(wrap_pyfunction!(sensing::slip_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(sensing::slip_state, m)?)?;
    m.add_function(wrap_pyfunction!(control::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(control::simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(command::sample_command, m)?)?;
    m.add_function(wrap_pyfunction!(control::time_ticks, m)?)?;
    m.add_function(wrap_pyfunction!(control::option_schema, m)?)?;
    m.add_function(wrap_pyfunction!(control::option_values, m)?)?;
    m.add_function(wrap_pyfunction!(param_fields, m)?)?;
    m.add_function(wrap_pyfunction!(convert::to_number, m)?)?;
    m.add_function(wrap_pyfunction!(convert::to_count, m)?)?;
    m.add_function(wrap_pyfunction!(convert::to_flag, m)?)?;
    m.add("MAX_THREADS_PER_CORE", MAX_THREADS_PER_CORE)?;
    m.add_function(wrap_pyfunction!(max_threads, m)?)?;
    m.add_function(wrap_pyfunction!(default_params, m)?)?;
    m.add_function(wrap_pyfunction!(validate_params, m)?)?;
    m.add_function(wrap_pyfunction!(check_physical, m)?)?;
    m.add_function(wrap_pyfunction!(params_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(params_from_toml, m)?)?;
    let kinds = <twmr_core::options::ControllerKind as twmr_core::options::Named>::ALL;
    m.add(
        "CONTROLLER_KINDS",
        PyTuple::new(py, kinds.iter().map(|k| k.name()))?,
    )?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
