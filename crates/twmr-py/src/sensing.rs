//! Bindings of the slip contact model (`twmr_core::slip`) and of the sensor
//! model (`twmr_core::sim::Sensor`). The scenario keys they add are read by
//! the core's wire form (`twmr_core::wire::scenario`); `control.rs` only
//! calls [`wheels_item`] and [`imu_item`].

use crate::convert::{self, Finite};
use crate::{core, integrator, params_from_py, raise, rollout_states, vector, Kind, Res};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use twmr_core::plant::{check_step, External, State};
use twmr_core::sim::{Scenario, Sensor, SimLog};
use twmr_core::slip::{SlipContact, SlipPlant, SlipState};
use twmr_core::CoreError;

/// `wheels` of a run's log: the true wheel angles and rates (n x 4) with the
/// slip contact, `None` with rolling contact.
pub(crate) fn wheels_item<'py>(py: Python<'py>, d: &Bound<'py, PyDict>, log: &SimLog) -> Res<()> {
    if log.wheels.is_empty() {
        d.set_item("wheels", py.None())?;
        return Ok(());
    }
    let flat: Vec<f64> = log.wheels.iter().flatten().copied().collect();
    let a = numpy::ndarray::Array2::from_shape_vec((log.wheels.len(), 4), flat)
        .map_err(|e| raise(Kind::Input, e.to_string()))?;
    d.set_item("wheels", numpy::IntoPyArray::into_pyarray(a, py))?;
    Ok(())
}

/// `imu` of a run's log: the raw IMU samples `[gyro, accel_x, accel_z]`
/// (n x 3) the controller was given, and `attitude`, the estimator's
/// `[theta_p, gyro_bias]` (n x 2); both `None` without an IMU of raw output.
pub(crate) fn imu_item<'py>(py: Python<'py>, d: &Bound<'py, PyDict>, log: &SimLog) -> Res<()> {
    if log.imu.is_empty() {
        d.set_item("imu", py.None())?;
        d.set_item("attitude", py.None())?;
        return Ok(());
    }
    let flat: Vec<f64> = log.imu.iter().flat_map(|s| s.channels()).collect();
    let a = numpy::ndarray::Array2::from_shape_vec((log.imu.len(), 3), flat)
        .map_err(|e| raise(Kind::Input, e.to_string()))?;
    d.set_item("imu", numpy::IntoPyArray::into_pyarray(a, py))?;
    // What the attitude estimator made of them: the pitch acted on and the
    // gyro-bias estimate, per tick.
    let flat: Vec<f64> = log
        .info
        .iter()
        .flat_map(|i| [i.theta_p, i.gyro_bias])
        .collect();
    let a = numpy::ndarray::Array2::from_shape_vec((log.info.len(), 2), flat)
        .map_err(|e| raise(Kind::Input, e.to_string()))?;
    d.set_item("attitude", numpy::IntoPyArray::into_pyarray(a, py))?;
    Ok(())
}

/// What `Sensor.read` returns: the measured state and the raw IMU sample.
type Read<'py> = (Bound<'py, PyArray1<f64>>, Option<Bound<'py, PyArray1<f64>>>);

/// The simulator's sensor model as an object, for loops outside
/// `simulate` (the MuJoCo check): `read(state, wheels, ts)` once per tick.
#[pyclass(name = "Sensor", module = "twmr._core")]
pub(crate) struct PySensor {
    inner: Sensor,
}

#[pymethods]
impl PySensor {
    /// The sensors of a scenario (a dict from `twmr.Scenario.to_dict()`).
    #[new]
    fn new(scenario: &Bound<'_, PyDict>) -> Res<Self> {
        let sc: Scenario = crate::control::scenario(scenario)?;
        Ok(Self {
            inner: Sensor::new(sc.config.sensor, &sc.params),
        })
    }

    /// What the controller is given for the true state (8) and the true
    /// wheel angles and rates relative to the body (4): `(measured, imu)`,
    /// the measured state (8) and, with an IMU of raw output, its sample
    /// `[gyro, accel_x, accel_z]` (3), else `None`.
    fn read<'py>(
        &mut self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
        wheels: &Bound<'py, PyAny>,
        ts: &Bound<'py, PyAny>,
    ) -> Res<Read<'py>> {
        let ts = convert::number(ts, "`ts`", Finite::Any)?;
        let x: State = vector::<8>(state, "state")?;
        let w = vector::<4>(wheels, "wheels")?;
        if !(ts.is_finite() && ts > 0.0) {
            return core(Err(CoreError::InvalidArgument {
                name: "ts",
                value: ts,
                expected: "a finite sampling period > 0 s",
            }));
        }
        let m = self.inner.read(&x, &[w[0], w[1], w[2], w[3]], ts);
        Ok((
            PyArray1::from_slice(py, m.state.as_slice()),
            m.imu.map(|s| PyArray1::from_slice(py, &s.channels())),
        ))
    }
}

/// Integrate the slip model `n_steps` fixed steps with constant torque from
/// the slip state `state` (12); returns the states `(n_steps + 1, 12)`.
/// The default `slip_velocity` is `SlipContact::DEFAULT_SLIP_VELOCITY`
/// (tested in tests/test_slip.py).
#[pyfunction]
#[pyo3(
    signature = (params, friction, state, tau, dt, n_steps, *, slip_velocity=None, method="rk4"),
    text_signature = "(params, friction, state, tau, dt, n_steps, *, slip_velocity=0.1, method='rk4')"
)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn slip_rollout<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyAny>,
    friction: &Bound<'py, PyAny>,
    state: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
    dt: &Bound<'py, PyAny>,
    n_steps: &Bound<'py, PyAny>,
    slip_velocity: Option<&Bound<'py, PyAny>>,
    method: &str,
) -> Res<Bound<'py, PyArray2<f64>>> {
    // The contact's and the step's own checks refuse what is out of range.
    let friction = convert::number(friction, "`friction`", Finite::Any)?;
    let slip_velocity = match slip_velocity {
        Some(v) if !v.is_none() => convert::number(v, "`slip_velocity`", Finite::Any)?,
        _ => SlipContact::DEFAULT_SLIP_VELOCITY,
    };
    let dt = convert::number(dt, "`dt`", Finite::Any)?;
    let n_steps = crate::n_steps_of(n_steps)?;
    let p = params_from_py(params)?;
    let sp = core(SlipPlant::new(
        p,
        SlipContact {
            friction,
            slip_velocity,
        },
    ))?;
    let x0: SlipState = vector::<12>(state, "state")?;
    let tau = vector::<3>(tau, "tau")?;
    let m = integrator(method)?;
    core(check_step(x0.as_slice(), &tau, &External::NONE, dt))?;
    let hint = "10^7 steps in one call; call slip_rollout again from the last state";
    rollout_states(py, hint, x0, n_steps, |x| {
        sp.step(x, &tau, &External::NONE, dt, m)
    })
}

/// The slip state (12) of a rolling state (8): the wheels turning as rolling
/// asks, their angles relative to the body.
#[pyfunction]
pub(crate) fn slip_state<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyAny>,
    state: &Bound<'py, PyAny>,
) -> Res<Bound<'py, PyArray1<f64>>> {
    let p = params_from_py(params)?;
    let sp = core(SlipPlant::new(p, SlipContact::new(1.0)))?;
    let x: State = vector::<8>(state, "state")?;
    Ok(PyArray1::from_slice(py, sp.from_rolling(&x).as_slice()))
}
