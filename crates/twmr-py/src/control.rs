//! Bindings of the controllers and the simulator.

use crate::{core, params_from_py, raise, vector, Error, Kind, Res};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::atomic::Ordering;
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::{Interpolation, Trajectory};
use twmr_core::constraints::ConstraintMode;
use twmr_core::control::{Controller, Status, TickInfo};
use twmr_core::lqr::{AugmentedModel, LqrController, LqrOptions, LqrWeights};
use twmr_core::mpc::{MpcController, MpcOptions, MpcSolver};
use twmr_core::observers::ObserverGain;
use twmr_core::pfc::{CoincidenceRounding, EmSign, OffsetFree, PfcController, PfcOptions};
use twmr_core::plant::{Integrator, State, Torque};
use twmr_core::shared::{B3Source, LatchSource, LoadEstimation, PitchCommand, SharedOptions};
use twmr_core::sim::{
    simulate_with as run_sim, Event, EventKind, Scenario, SensorFault, SensorModel, SimConfig,
    SimLog, MAX_BATCH_TICKS,
};
use twmr_core::{CoreError, RobotParams};

fn f64_of(v: &Bound<'_, PyAny>, key: &str) -> Res<f64> {
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(raise(
            Kind::InputType,
            format!("option `{key}` must be a number, got bool"),
        ));
    }
    v.extract::<f64>().map_err(|_| {
        raise(
            Kind::InputType,
            format!(
                "option `{key}` must be a number, got {}",
                crate::type_name(v)
            ),
        )
    })
}

fn bool_of(v: &Bound<'_, PyAny>, key: &str) -> Res<bool> {
    v.extract::<bool>().map_err(|_| {
        raise(
            Kind::InputType,
            format!(
                "option `{key}` must be True or False, got {}",
                crate::type_name(v)
            ),
        )
    })
}

fn str_of(v: &Bound<'_, PyAny>, key: &str) -> Res<String> {
    v.extract::<String>().map_err(|_| {
        raise(
            Kind::InputType,
            format!(
                "option `{key}` must be a string, got {}",
                crate::type_name(v)
            ),
        )
    })
}

fn usize_of(v: &Bound<'_, PyAny>, key: &str) -> Res<usize> {
    v.extract::<usize>().map_err(|_| {
        raise(
            Kind::InputType,
            format!(
                "option `{key}` must be a whole number >= 0, got {}",
                crate::type_name(v)
            ),
        )
    })
}

fn unknown(what: &'static str, name: String, expected: &'static str) -> PyErr {
    PyErr::from(Error(CoreError::UnknownName {
        what,
        name,
        expected,
    }))
}

/// The options both controllers accept.
macro_rules! shared_keys {
    () => {
        "ts, spado_cutoff, rtob_cutoff_pitch, rtob_cutoff_arm, rtob_coriolis, rtob_friction, \
         rtob_inertia_rate, \
         a1_guard, arm_kp, arm_kd, arm_cutoff, yaw_kp, yaw_kd, yaw_cutoff, load_estimation, \
         load_update_period, update_inertias, load_from_initial_posture, nominal_theta_p, \
         nominal_theta_a, spado_m_n11, spado_m_n31, spado_m_n33, hold_tracking_period, \
         fault_hold_ticks, latch_source, posture_average_time, observer_gain, pitch_command, \
         shaping, shaping_force_fraction, shaping_friction, shaping_pitch_limit, \
         shaping_max_accel, shaping_max_speed, shaping_min_phase_time, stale_ticks, \
         rotation_rate, dead_reckoning, traction_limit, slip_speed, \
         slip_time_constant, slip_force_factor, max_slip_time"
    };
}
const PFC_KEYS: &str = concat!(
    "preset, n_h, n_b, t_clrt, rounding, preview, affine, output_weights, constraint, b3, b3_scale, \
     realign, e_m_sign, offset_free, offset_time_constant, ",
    shared_keys!()
);
const CASCADE_KEYS: &str = concat!(
    "kpp, kdp, kpt, kit, lead_alpha, lead_t1, limit_reference, ",
    shared_keys!()
);
macro_rules! lqr_keys {
    () => {
        "q_position, q_pitch, q_velocity, q_pitch_rate, q_integral, r, b3, b3_scale, "
    };
}
const LQR_KEYS: &str = concat!(lqr_keys!(), shared_keys!());
const MPC_KEYS: &str = concat!(
    lqr_keys!(),
    "horizon, block, solver, max_iter, ",
    shared_keys!()
);

/// Set one shared option; `Ok(false)` if `key` is not a shared option.
fn set_shared(o: &mut SharedOptions, key: &str, v: &Bound<'_, PyAny>) -> Res<bool> {
    match key {
        "ts" => o.ts = f64_of(v, key)?,
        "spado_cutoff" => o.spado_cutoff = f64_of(v, key)?,
        "rtob_cutoff_pitch" => o.rtob.cutoff_pitch = f64_of(v, key)?,
        "rtob_cutoff_arm" => o.rtob.cutoff_arm = f64_of(v, key)?,
        "rtob_coriolis" => o.rtob.coriolis = bool_of(v, key)?,
        "rtob_friction" => o.rtob.friction = bool_of(v, key)?,
        "rtob_inertia_rate" => o.rtob.inertia_rate = bool_of(v, key)?,
        "a1_guard" => o.rtob.a1_guard = f64_of(v, key)?,
        "arm_kp" => o.arm.kp = f64_of(v, key)?,
        "arm_kd" => o.arm.kd = f64_of(v, key)?,
        "arm_cutoff" => o.arm.cutoff = f64_of(v, key)?,
        "yaw_kp" => o.yaw.kp = f64_of(v, key)?,
        "yaw_kd" => o.yaw.kd = f64_of(v, key)?,
        "yaw_cutoff" => o.yaw.cutoff = f64_of(v, key)?,
        "load_estimation" => {
            let (period, inertias) = match o.load_estimation {
                LoadEstimation::Continuous {
                    period,
                    update_inertias,
                } => (period, update_inertias),
                _ => (10, false),
            };
            o.load_estimation = match str_of(v, key)?.as_str() {
                "off" => LoadEstimation::Off,
                "latch_at_start" => LoadEstimation::LatchAtStart,
                "continuous" => LoadEstimation::Continuous {
                    period,
                    update_inertias: inertias,
                },
                other => {
                    return Err(unknown(
                        "load_estimation",
                        other.into(),
                        "off, latch_at_start, continuous",
                    ))
                }
            }
        }
        "load_update_period" | "update_inertias" => {
            if let LoadEstimation::Continuous {
                period,
                update_inertias,
            } = &mut o.load_estimation
            {
                if key == "load_update_period" {
                    *period = u32::try_from(usize_of(v, key)?).unwrap_or(u32::MAX);
                } else {
                    *update_inertias = bool_of(v, key)?;
                }
            } else {
                return Err(raise(
                    Kind::Config,
                    format!("option `{key}` needs load_estimation=\"continuous\""),
                ));
            }
        }
        "load_from_initial_posture" => o.load_from_initial_posture = bool_of(v, key)?,
        "latch_source" => {
            o.latch_source = match str_of(v, key)?.as_str() {
                "rtob" => LatchSource::Rtob,
                "rtob_average" => LatchSource::RtobAverage,
                "average_posture" => LatchSource::AveragePosture,
                other => {
                    return Err(unknown(
                        "latch_source",
                        other.into(),
                        "rtob, rtob_average, average_posture",
                    ))
                }
            }
        }
        "posture_average_time" => o.posture_average_time = f64_of(v, key)?,
        "observer_gain" => {
            o.observer_gain = match str_of(v, key)?.as_str() {
                "exact" => ObserverGain::Exact,
                "printed" => ObserverGain::Printed,
                other => return Err(unknown("observer_gain", other.into(), "exact, printed")),
            }
        }
        "pitch_command" => {
            o.pitch_command = match str_of(v, key)?.as_str() {
                "balanced" => PitchCommand::Balanced,
                "paper_49" => PitchCommand::Paper49,
                other => return Err(unknown("pitch_command", other.into(), "balanced, paper_49")),
            }
        }
        "hold_tracking_period" => {
            o.hold_tracking_period = u32::try_from(usize_of(v, key)?).unwrap_or(u32::MAX)
        }
        "fault_hold_ticks" => {
            o.fault_hold_ticks = u32::try_from(usize_of(v, key)?).unwrap_or(u32::MAX)
        }
        "stale_ticks" => {
            o.monitor.stale_ticks = u32::try_from(usize_of(v, key)?).unwrap_or(u32::MAX)
        }
        "rotation_rate" => o.monitor.rotation_rate = f64_of(v, key)?,
        "dead_reckoning" => o.monitor.dead_reckoning = bool_of(v, key)?,
        "traction_limit" => o.traction_limit = f64_of(v, key)?,
        "slip_speed" => o.monitor.slip_speed = f64_of(v, key)?,
        "slip_time_constant" => o.monitor.slip_time_constant = f64_of(v, key)?,
        "slip_force_factor" => o.monitor.slip_force_factor = f64_of(v, key)?,
        "max_slip_time" => o.monitor.max_slip_time = f64_of(v, key)?,
        "shaping" => o.shaping.enabled = bool_of(v, key)?,
        "shaping_force_fraction" => o.shaping.force_fraction = f64_of(v, key)?,
        "shaping_friction" => o.shaping.friction = f64_of(v, key)?,
        "shaping_pitch_limit" => o.shaping.pitch_limit = f64_of(v, key)?,
        "shaping_max_accel" => o.shaping.max_accel = f64_of(v, key)?,
        "shaping_max_speed" => o.shaping.max_speed = f64_of(v, key)?,
        "shaping_min_phase_time" => o.shaping.min_phase_time = f64_of(v, key)?,
        "nominal_theta_p" => o.nominal_posture.0 = f64_of(v, key)?,
        "nominal_theta_a" => o.nominal_posture.1 = f64_of(v, key)?,
        "spado_m_n11" | "spado_m_n31" | "spado_m_n33" => {
            let i = match key {
                "spado_m_n11" => 0,
                "spado_m_n31" => 1,
                _ => 2,
            };
            o.spado_nominal[i] = Some(f64_of(v, key)?);
        }
        _ => return Ok(false),
    }
    Ok(true)
}

/// Options are applied in a fixed order so that `load_estimation` is set
/// before the options that depend on it.
fn ordered<'py>(options: &Bound<'py, PyDict>) -> Res<Vec<(String, Bound<'py, PyAny>)>> {
    let mut items: Vec<(String, Bound<'py, PyAny>)> = Vec::new();
    for (k, v) in options.iter() {
        items.push((k.extract()?, v));
    }
    items.sort_by_key(|(k, _)| k != "load_estimation" && k != "preset");
    Ok(items)
}

pub(crate) fn pfc_options(options: &Bound<'_, PyDict>) -> Res<PfcOptions> {
    let mut o = PfcOptions::default();
    for (key, v) in ordered(options)? {
        match key.as_str() {
            "preset" => match str_of(&v, &key)?.as_str() {
                "paper" => o = PfcOptions::paper(),
                "default" => o = PfcOptions::default(),
                "offset_free" => o = PfcOptions::offset_free(),
                other => {
                    return Err(unknown(
                        "preset",
                        other.into(),
                        "default, paper, offset_free",
                    ))
                }
            },
            "n_h" => o.design.n_h = usize_of(&v, &key)?,
            "n_b" => o.design.n_b = usize_of(&v, &key)?,
            "t_clrt" => o.design.t_clrt = f64_of(&v, &key)?,
            "rounding" => {
                o.design.rounding = match str_of(&v, &key)?.as_str() {
                    "round" => CoincidenceRounding::Round,
                    "floor" => CoincidenceRounding::Floor,
                    "ceil" => CoincidenceRounding::Ceil,
                    other => return Err(unknown("rounding", other.into(), "round, floor, ceil")),
                }
            }
            "preview" => o.design.preview = bool_of(&v, &key)?,
            "affine" => o.design.affine = bool_of(&v, &key)?,
            "output_weights" => {
                let w: Vec<f64> = v.extract().map_err(|_| {
                    raise(
                        Kind::InputType,
                        "option `output_weights` must be two numbers".into(),
                    )
                })?;
                match w.as_slice() {
                    [a, b] => o.design.output_weights = [*a, *b],
                    _ => {
                        return Err(raise(
                            Kind::Input,
                            format!(
                                "option `output_weights` must be two numbers, got {}",
                                w.len()
                            ),
                        ))
                    }
                }
            }
            "constraint" => {
                let name = str_of(&v, &key)?;
                o.constraint = ConstraintMode::from_name(&name)
                    .ok_or_else(|| unknown("constraint", name, ConstraintMode::NAMES))?;
            }
            "realign" => o.realign = bool_of(&v, &key)?,
            "e_m_sign" => {
                o.e_m_sign = match str_of(&v, &key)?.as_str() {
                    "consistent" => EmSign::Consistent,
                    "paper_24" => EmSign::Paper24,
                    other => return Err(unknown("e_m_sign", other.into(), "consistent, paper_24")),
                }
            }
            "b3_scale" => o.b3_scale = f64_of(&v, &key)?,
            "offset_free" => {
                let name = str_of(&v, &key)?;
                o.offset_free = OffsetFree::from_name(&name)
                    .ok_or_else(|| unknown("offset_free", name, OffsetFree::NAMES))?;
            }
            "offset_time_constant" => o.offset_time_constant = f64_of(&v, &key)?,
            "b3" => {
                o.b3 = match str_of(&v, &key)?.as_str() {
                    "linearized" => B3Source::Linearized,
                    "paper_45" => B3Source::Paper45,
                    other => return Err(unknown("b3", other.into(), "linearized, paper_45")),
                }
            }
            k => {
                if !set_shared(&mut o.shared, k, &v)? {
                    return Err(unknown("PfcController option", k.into(), PFC_KEYS));
                }
            }
        }
    }
    Ok(o)
}

pub(crate) fn cascade_options(options: &Bound<'_, PyDict>) -> Res<CascadeOptions> {
    let mut o = CascadeOptions::default();
    for (key, v) in ordered(options)? {
        match key.as_str() {
            "kpp" => o.kpp = f64_of(&v, &key)?,
            "kdp" => o.kdp = f64_of(&v, &key)?,
            "kpt" => o.kpt = f64_of(&v, &key)?,
            "kit" => o.kit = f64_of(&v, &key)?,
            "lead_alpha" => o.lead_alpha = f64_of(&v, &key)?,
            "lead_t1" => o.lead_t1 = f64_of(&v, &key)?,
            "limit_reference" => o.limit_reference = bool_of(&v, &key)?,
            k => {
                if !set_shared(&mut o.shared, k, &v)? {
                    return Err(unknown("CascadeController option", k.into(), CASCADE_KEYS));
                }
            }
        }
    }
    Ok(o)
}

/// Set one option of the LQR's cost or model; `Ok(false)` if `key` is none.
fn set_lqr(
    w: &mut LqrWeights,
    b3: &mut B3Source,
    b3_scale: &mut f64,
    key: &str,
    v: &Bound<'_, PyAny>,
) -> Res<bool> {
    match key {
        "q_position" => w.q_position = f64_of(v, key)?,
        "q_pitch" => w.q_pitch = f64_of(v, key)?,
        "q_velocity" => w.q_velocity = f64_of(v, key)?,
        "q_pitch_rate" => w.q_pitch_rate = f64_of(v, key)?,
        "q_integral" => w.q_integral = f64_of(v, key)?,
        "r" => w.r = f64_of(v, key)?,
        "b3_scale" => *b3_scale = f64_of(v, key)?,
        "b3" => {
            *b3 = match str_of(v, key)?.as_str() {
                "linearized" => B3Source::Linearized,
                "paper_45" => B3Source::Paper45,
                other => return Err(unknown("b3", other.into(), "linearized, paper_45")),
            }
        }
        _ => return Ok(false),
    }
    Ok(true)
}

pub(crate) fn lqr_options(options: &Bound<'_, PyDict>) -> Res<LqrOptions> {
    let mut o = LqrOptions::default();
    for (key, v) in ordered(options)? {
        if !set_lqr(&mut o.weights, &mut o.b3, &mut o.b3_scale, &key, &v)?
            && !set_shared(&mut o.shared, &key, &v)?
        {
            return Err(unknown("LqrController option", key, LQR_KEYS));
        }
    }
    Ok(o)
}

pub(crate) fn mpc_options(options: &Bound<'_, PyDict>) -> Res<MpcOptions> {
    let mut o = MpcOptions::default();
    for (key, v) in ordered(options)? {
        match key.as_str() {
            "horizon" => o.horizon = usize_of(&v, &key)?,
            "block" => o.block = usize_of(&v, &key)?,
            "max_iter" => o.max_iter = u32::try_from(usize_of(&v, &key)?).unwrap_or(u32::MAX),
            "solver" => {
                let name = str_of(&v, &key)?;
                o.solver = MpcSolver::from_name(&name)
                    .ok_or_else(|| unknown("solver", name, MpcSolver::NAMES))?;
            }
            k => {
                if !set_lqr(&mut o.weights, &mut o.b3, &mut o.b3_scale, k, &v)?
                    && !set_shared(&mut o.shared, k, &v)?
                {
                    return Err(unknown("MpcController option", k.into(), MPC_KEYS));
                }
            }
        }
    }
    Ok(o)
}

fn model_dict<'py>(py: Python<'py>, m: &AugmentedModel) -> Res<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("a", crate::array2(py, &m.a))?;
    d.set_item("b", PyArray1::from_slice(py, m.b.as_slice()))?;
    d.set_item("e", PyArray1::from_slice(py, m.e.as_slice()))?;
    d.set_item("dt", m.dt)?;
    Ok(d)
}

fn num(d: &Bound<'_, PyDict>, key: &str) -> Res<f64> {
    match d.get_item(key)? {
        Some(v) => f64_of(&v, key),
        None => Err(raise(Kind::Config, format!("missing field `{key}`"))),
    }
}

pub(crate) fn trajectory(d: &Bound<'_, PyDict>) -> Res<Trajectory> {
    let kind: String = match d.get_item("kind")? {
        Some(v) => str_of(&v, "kind")?,
        None => return Err(raise(Kind::Config, "command needs a `kind`".into())),
    };
    let t = match kind.as_str() {
        "hold" => Trajectory::Hold,
        "step" => Trajectory::Step {
            start: num(d, "start")?,
            distance: num(d, "distance")?,
        },
        "trapezoid" => Trajectory::Trapezoid {
            start: num(d, "start")?,
            accel: num(d, "accel")?,
            t_accel: num(d, "t_accel")?,
            t_cruise: num(d, "t_cruise")?,
        },
        "samples" => {
            let numbers = |key: &str| -> Res<Vec<f64>> {
                let v = d
                    .get_item(key)?
                    .ok_or_else(|| raise(Kind::Config, format!("missing field `{key}`")))?;
                v.extract::<Vec<f64>>().map_err(|_| {
                    raise(
                        Kind::InputType,
                        format!(
                            "command `{key}` must be a sequence of numbers, got {}",
                            crate::type_name(&v)
                        ),
                    )
                })
            };
            let name = match d.get_item("interpolation")? {
                Some(v) => str_of(&v, "interpolation")?,
                None => "pchip".into(),
            };
            let mode = Interpolation::from_name(&name)
                .ok_or_else(|| unknown("interpolation", name, Interpolation::NAMES))?;
            let (t, dd) = (numbers("t")?, numbers("d")?);
            match d.get_item("phi")? {
                Some(v) if !v.is_none() => core(Trajectory::samples_with_yaw(
                    &t,
                    &dd,
                    &numbers("phi")?,
                    mode,
                ))?,
                _ => core(Trajectory::samples(&t, &dd, mode))?,
            }
        }
        other => {
            return Err(unknown(
                "command kind",
                other.into(),
                "hold, step, trapezoid, samples",
            ))
        }
    };
    core(t.validate())?;
    Ok(t)
}

pub(crate) fn scenario(d: &Bound<'_, PyDict>) -> Res<Scenario> {
    let get = |k: &str| -> Res<Bound<'_, PyAny>> {
        d.get_item(k)?
            .ok_or_else(|| raise(Kind::Config, format!("scenario is missing `{k}`")))
    };
    let params = params_from_py(&get("params")?)?;
    let command = get("command")?;
    let command = trajectory(
        command
            .cast::<PyDict>()
            .map_err(|_| raise(Kind::InputType, "scenario `command` must be a dict".into()))?,
    )?;
    let initial_state: State = vector::<8>(&get("initial_state")?, "initial_state")?;
    let mut events = Vec::new();
    let list = get("events")?;
    let list = list
        .cast::<PyList>()
        .map_err(|_| raise(Kind::InputType, "scenario `events` must be a list".into()))?;
    for e in list.iter() {
        let e = e
            .cast::<PyDict>()
            .map_err(|_| raise(Kind::InputType, "each event must be a dict".into()))?;
        let kind: String = str_of(&num_or(e, "kind")?, "kind")?;
        let time = num(e, "time")?;
        let kind = match kind.as_str() {
            "push" => EventKind::Push {
                force: num(e, "force")?,
                duration: num(e, "duration")?,
                height: num(e, "height")?,
            },
            "load" => EventKind::LoadChange {
                mass: num(e, "mass")?,
            },
            "sensor" => {
                let fault = match str_of(&num_or(e, "fault")?, "fault")?.as_str() {
                    "freeze" => SensorFault::Freeze,
                    "nan" => SensorFault::NotANumber,
                    "encoder_dropout" => SensorFault::EncoderDropout,
                    "imu_dropout" => SensorFault::ImuDropout,
                    "gyro_bias" => SensorFault::GyroBias {
                        bias: num(e, "bias")?,
                    },
                    other => {
                        return Err(unknown(
                            "sensor fault",
                            other.into(),
                            "freeze, nan, encoder_dropout, imu_dropout, gyro_bias",
                        ))
                    }
                };
                EventKind::SensorFault {
                    fault,
                    duration: num(e, "duration")?,
                }
            }
            "actuator" => EventKind::ActuatorLimit {
                factor: num(e, "factor")?,
                duration: num(e, "duration")?,
            },
            other => {
                return Err(unknown(
                    "event kind",
                    other.into(),
                    "push, load, sensor, actuator",
                ))
            }
        };
        events.push(Event { time, kind });
    }
    let method = str_of(&get("method")?, "method")?;
    let method = Integrator::from_name(&method)
        .ok_or_else(|| unknown("integrator", method, Integrator::NAMES))?;
    let counts = usize_of(&get("encoder_counts")?, "encoder_counts")?;
    let seed = usize_of(&get("sensor_seed")?, "sensor_seed")?;
    let mut sc = Scenario {
        params,
        initial_state,
        command,
        duration: num(d, "duration")?,
        events,
        config: SimConfig {
            physics_dt: num(d, "physics_dt")?,
            method,
            fall_angle: num(d, "fall_angle")?,
            sensor: SensorModel {
                encoder_counts: u32::try_from(counts).map_err(|_| {
                    raise(
                        Kind::Input,
                        format!("`encoder_counts` = {counts}: expected at most {}", u32::MAX),
                    )
                })?,
                gyro_noise: num(d, "gyro_noise")?,
                pitch_noise: num(d, "pitch_noise")?,
                one_tick_delay: bool_of(&get("one_tick_delay")?, "one_tick_delay")?,
                seed: seed as u64,
                ..SensorModel::default()
            },
            ..SimConfig::default()
        },
    };
    crate::sensing::extras(d, &mut sc.config)?;
    Ok(sc)
}

fn num_or<'py>(d: &Bound<'py, PyDict>, key: &str) -> Res<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| raise(Kind::Config, format!("event is missing `{key}`")))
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
    d.set_item("bad_measurement", s.bad_measurement)?;
    d.set_item("numerical_fault", s.numerical_fault)?;
    d.set_item("model_update_failed", s.model_update_failed)?;
    d.set_item("not_reset", s.not_reset)?;
    d.set_item("frozen", s.frozen)?;
    d.set_item("imu_stale", s.imu_stale)?;
    d.set_item("encoders_stale", s.encoders_stale)?;
    d.set_item("wheel_slip", s.wheel_slip)?;
    d.set_item("ok", !s.any())?;
    Ok(d)
}

fn info_dict<'py>(py: Python<'py>, i: &TickInfo) -> Res<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [
        ("d_cmd", i.d_cmd),
        ("theta_p_cmd", i.theta_p_cmd),
        ("f_d", i.f_d),
        ("u_pfc", i.u_pfc),
        ("u_limited", i.u_limited),
        ("tau_s", i.tau_s),
        ("a1", i.a1),
        ("b1", i.b1),
        ("load_mass", i.load_mass),
    ] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// Any controller, for the simulator.
#[derive(Clone)]
pub(crate) enum AnyController {
    Pfc(Box<PfcController>),
    Cascade(Box<CascadeController>),
    Lqr(Box<LqrController>),
    Mpc(Box<MpcController>),
}

impl AnyController {
    fn get(&mut self) -> &mut dyn Controller {
        match self {
            AnyController::Pfc(c) => c.as_mut(),
            AnyController::Cascade(c) => c.as_mut(),
            AnyController::Lqr(c) => c.as_mut(),
            AnyController::Mpc(c) => c.as_mut(),
        }
    }
}

/// A controller usable from Python: `reset`, `tick`, `status`.
#[pyclass(name = "Controller", module = "twmr._core", subclass)]
pub(crate) struct PyController {
    pub(crate) inner: AnyController,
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
        let model = model_of(model)?;
        let inner = match kind {
            "pfc" => AnyController::Pfc(Box::new(core(PfcController::new(
                model,
                pfc_options(options)?,
            ))?)),
            "cascade" => AnyController::Cascade(Box::new(core(CascadeController::new(
                model,
                cascade_options(options)?,
            ))?)),
            "lqr" => AnyController::Lqr(Box::new(core(LqrController::new(
                model,
                lqr_options(options)?,
            ))?)),
            "mpc" => AnyController::Mpc(Box::new(core(MpcController::new(
                model,
                mpc_options(options)?,
            ))?)),
            other => {
                return Err(unknown(
                    "controller kind",
                    other.into(),
                    "pfc, cascade, lqr, mpc",
                ))
            }
        };
        Ok(Self { inner })
    }

    /// Start following `command` (a dict from `twmr.Trapezoid(...).to_dict()`)
    /// from `initial_state`.
    fn reset(&mut self, command: &Bound<'_, PyDict>, initial_state: &Bound<'_, PyAny>) -> Res<()> {
        let c = trajectory(command)?;
        let x = vector::<8>(initial_state, "initial_state")?;
        self.inner.get().reset(&c, &x);
        Ok(())
    }

    /// One tick at time `t` (s): motor torques `[tau_r, tau_l, tau_a]` (N m).
    /// A non-finite measurement latches a fault (see `status`) and returns
    /// zero torque instead of raising.
    fn tick<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        measured: &Bound<'py, PyAny>,
    ) -> Res<Bound<'py, PyArray1<f64>>> {
        let x: State = match measured.extract::<numpy::PyReadonlyArray1<'py, f64>>() {
            Ok(a) if a.len()? == 8 => {
                let v = a.as_array();
                State::from_iterator(v.iter().copied())
            }
            _ => {
                // Shape and type problems are caller errors; only values are
                // allowed to be non-finite (the controller handles those).
                let arr = measured
                    .extract::<numpy::PyArrayLike1<'py, f64, numpy::AllowTypeChange>>()
                    .map_err(|_| {
                        raise(
                            Kind::InputType,
                            "`measured` must be a sequence of 8 numbers".into(),
                        )
                    })?;
                let v = arr.as_array();
                if v.len() != 8 {
                    return Err(PyErr::from(Error(CoreError::Shape {
                        name: "measured",
                        expected: 8,
                        got: v.len(),
                    })));
                }
                State::from_iterator(v.iter().copied())
            }
        };
        let tau: Torque = self.inner.get().tick(t, &x);
        Ok(PyArray1::from_slice(py, tau.as_slice()))
    }

    /// Latched faults.
    #[getter]
    fn status<'py>(&mut self, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        let s = self.inner.get().status();
        status_dict(py, &s)
    }

    /// What command shaping did to the command of the last `reset`: a dict
    /// with `reason`, `applied`, `accel_limit`, `speed_limit`, `peak_accel`,
    /// `peak_speed`, `delay` (see `twmr.SimResult.shaping`).
    fn shaping<'py>(&mut self, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        let r = self.inner.get().shaping();
        shaping_dict(py, &r)
    }

    /// The internal signals of the last tick.
    fn info<'py>(&mut self, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        let i = self.inner.get().info();
        info_dict(py, &i)
    }

    /// The sampling period (s).
    #[getter]
    fn ts(&mut self) -> f64 {
        self.inner.get().ts()
    }

    /// For the LQR: the gain `k` (the law `u = -k e`), the Riccati solution
    /// `riccati` and the discrete model (`a`, `b`, `e`, `dt`); for the MPC:
    /// its blocked prediction model (`a`, `b`, `e`, `dt`), `solver_failures`
    /// and `last_iterations`; `None` for the others.
    fn baseline_design<'py>(&mut self, py: Python<'py>) -> Res<Option<Bound<'py, PyDict>>> {
        match &self.inner {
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
                d.set_item("horizon", c.options().horizon)?;
                d.set_item("block", c.options().block)?;
                Ok(Some(d))
            }
            _ => Ok(None),
        }
    }

    /// For the PFC: the gains in use (`kx`, `ky`, `g`, `u_aff`,
    /// `coincidence_points`); `None` for the cascade.
    fn pfc_gains<'py>(&mut self, py: Python<'py>) -> Res<Option<Bound<'py, PyDict>>> {
        let AnyController::Pfc(c) = &mut self.inner else {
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
    d.set_item(
        "state",
        flat(8, &|i, v| v.extend_from_slice(log.state[i].as_slice()))?,
    )?;
    d.set_item(
        "measured",
        flat(8, &|i, v| v.extend_from_slice(log.measured[i].as_slice()))?,
    )?;
    d.set_item(
        "pose",
        flat(2, &|i, v| v.extend_from_slice(log.pose[i].as_slice()))?,
    )?;
    d.set_item(
        "tau",
        flat(3, &|i, v| v.extend_from_slice(log.tau[i].as_slice()))?,
    )?;
    d.set_item(
        "tau_command",
        flat(3, &|i, v| {
            v.extend_from_slice(log.tau_command[i].as_slice())
        })?,
    )?;
    let col = |f: &dyn Fn(&TickInfo) -> f64| -> Vec<f64> { info.iter().map(f).collect() };
    d.set_item(
        "command",
        flat(2, &|i, v| v.extend([info[i].d_cmd, info[i].theta_p_cmd]))?,
    )?;
    d.set_item("f_d", PyArray1::from_vec(py, col(&|i| i.f_d)))?;
    d.set_item("u_pfc", PyArray1::from_vec(py, col(&|i| i.u_pfc)))?;
    d.set_item("u_limited", PyArray1::from_vec(py, col(&|i| i.u_limited)))?;
    d.set_item(
        "estimates",
        flat(3, &|i, v| v.extend([info[i].a1, info[i].b1, info[i].tau_s]))?,
    )?;
    d.set_item(
        "load_estimate",
        PyArray1::from_vec(py, col(&|i| i.load_mass)),
    )?;
    d.set_item("fallen", log.fall_time.is_some())?;
    d.set_item("fall_time", log.fall_time)?;
    d.set_item("status", status_dict(py, &log.status)?)?;
    d.set_item("shaping", shaping_dict(py, &log.shaping)?)?;
    crate::sensing::wheels_item(py, &d, log)?;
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
    let mut ctrl = controller.borrow().inner.clone();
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
    threads: Option<usize>,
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
    let mut ctrls: Vec<AnyController> = controllers
        .iter()
        .map(|c| c.borrow().inner.clone())
        .collect();
    if threads == Some(0) {
        return Err(raise(Kind::Input, "`threads` must be at least 1".into()));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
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
    let mut ctrl = controller.borrow().inner.clone();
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
