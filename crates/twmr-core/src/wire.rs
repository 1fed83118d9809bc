//! The wire form of a scenario, a command and an event: their field names,
//! written once.
//!
//! A binding hands its own record type (a Python dict, say) to [`scenario`],
//! [`trajectory`] or [`event`] through the [`Record`] trait, which only
//! converts one field at a time (a number, a flag, a name, a list); what the
//! fields are called, which are optional and how they become a
//! [`Scenario`], a [`Trajectory`] or an [`Event`] is here. The Python side
//! writes the same form in `twmr.Scenario.to_dict()` and
//! `twmr.Trapezoid(...).to_dict()` and the like.
//!
//! Needs the heap (`std` feature): sampled commands and the event list are
//! `Vec`s.

use crate::command::{Interpolation, Trajectory};
use crate::error::CoreError;
use crate::options::named;
use crate::options::Named;
use crate::params::RobotParams;
use crate::plant::{Integrator, State};
use crate::sim::{
    Event, EventKind, GroundContact, ImuModel, ImuOutput, Scenario, SensorFault, SensorModel,
    SimConfig,
};
use crate::slip::SlipContact;
use std::vec::Vec;

/// A record of named fields in a binding's own form. Each method reads the
/// field `key` and fails (with `Self::Error`, which names the field) if it is
/// missing or of the wrong type; `optional_numbers` alone accepts a missing
/// or null field.
pub trait Record: Sized {
    /// The binding's error.
    type Error: From<CoreError>;
    /// A real number.
    fn number(&self, key: &'static str) -> Result<f64, Self::Error>;
    /// A whole number >= 0.
    fn count(&self, key: &'static str) -> Result<u64, Self::Error>;
    /// A flag.
    fn flag(&self, key: &'static str) -> Result<bool, Self::Error>;
    /// A string.
    fn text(&self, key: &'static str) -> Result<std::string::String, Self::Error>;
    /// Whether the field is there (and not null).
    fn has(&self, key: &'static str) -> Result<bool, Self::Error>;
    /// A sequence of numbers.
    fn numbers(&self, key: &'static str) -> Result<Vec<f64>, Self::Error>;
    /// A state (8 finite numbers).
    fn state(&self, key: &'static str) -> Result<State, Self::Error>;
    /// Robot parameters.
    fn params(&self, key: &'static str) -> Result<RobotParams, Self::Error>;
    /// A nested record.
    fn record(&self, key: &'static str) -> Result<Self, Self::Error>;
    /// A list of records, each called `item` in messages.
    fn records(&self, key: &'static str, item: &'static str) -> Result<Vec<Self>, Self::Error>;

    /// A name of the enum `T`.
    ///
    /// # Errors
    /// As [`Record::text`], and [`CoreError::UnknownName`].
    fn name<T: Named>(&self, key: &'static str) -> Result<T, Self::Error> {
        Ok(T::parse(&self.text(key)?)?)
    }
}

/// The kind of a command (its field `kind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandKind {
    /// [`Trajectory::Hold`].
    Hold,
    /// [`Trajectory::Step`]: `start`, `distance`.
    Step,
    /// [`Trajectory::Trapezoid`]: `start`, `accel`, `t_accel`, `t_cruise`.
    Trapezoid,
    /// Samples: `t`, `d`, optional `interpolation` (default `pchip`) and `phi`.
    Samples,
}
named!(ImuOutput, "imu output", { Raw => "raw", Angle => "angle" });
named!(CommandKind, "command kind", {
    Hold => "hold",
    Step => "step",
    Trapezoid => "trapezoid",
    Samples => "samples",
});

/// The kind of an event (its field `kind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventTag {
    /// [`EventKind::Push`]: `force`, `duration`, `height`.
    Push,
    /// [`EventKind::LoadChange`]: `mass`.
    Load,
    /// [`EventKind::SensorFault`]: `fault`, `duration` (and `bias`).
    Sensor,
    /// [`EventKind::ActuatorLimit`]: `factor`, `duration`.
    Actuator,
}
named!(EventTag, "event kind", {
    Push => "push",
    Load => "load",
    Sensor => "sensor",
    Actuator => "actuator",
});

/// The kind of a sensor fault (the field `fault` of a sensor event).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultTag {
    /// [`SensorFault::Freeze`].
    Freeze,
    /// [`SensorFault::NotANumber`].
    Nan,
    /// [`SensorFault::EncoderDropout`].
    EncoderDropout,
    /// [`SensorFault::ImuDropout`].
    ImuDropout,
    /// [`SensorFault::GyroBias`]: `bias`.
    GyroBias,
}
named!(FaultTag, "sensor fault", {
    Freeze => "freeze",
    Nan => "nan",
    EncoderDropout => "encoder_dropout",
    ImuDropout => "imu_dropout",
    GyroBias => "gyro_bias",
});

/// A command from its wire form, validated.
///
/// # Errors
/// The record's errors, [`CoreError::UnknownName`] for an unknown kind or
/// interpolation, and the command's own validation.
pub fn trajectory<R: Record>(r: &R) -> Result<Trajectory, R::Error> {
    let t = match r.name::<CommandKind>("kind")? {
        CommandKind::Hold => Trajectory::Hold,
        CommandKind::Step => Trajectory::Step {
            start: r.number("start")?,
            distance: r.number("distance")?,
        },
        CommandKind::Trapezoid => Trajectory::Trapezoid {
            start: r.number("start")?,
            accel: r.number("accel")?,
            t_accel: r.number("t_accel")?,
            t_cruise: r.number("t_cruise")?,
        },
        CommandKind::Samples => {
            let mode = if r.has("interpolation")? {
                r.name::<Interpolation>("interpolation")?
            } else {
                Interpolation::Pchip
            };
            let (t, d) = (r.numbers("t")?, r.numbers("d")?);
            if r.has("phi")? {
                Trajectory::samples_with_yaw(&t, &d, &r.numbers("phi")?, mode)?
            } else {
                Trajectory::samples(&t, &d, mode)?
            }
        }
    };
    t.validate()?;
    Ok(t)
}

/// An event from its wire form (validated with the scenario, by
/// [`Scenario::validate`]).
///
/// # Errors
/// The record's errors, [`CoreError::UnknownName`] for an unknown kind or
/// fault.
pub fn event<R: Record>(r: &R) -> Result<Event, R::Error> {
    let tag = r.name::<EventTag>("kind")?;
    let time = r.number("time")?;
    let kind = match tag {
        EventTag::Push => EventKind::Push {
            force: r.number("force")?,
            duration: r.number("duration")?,
            height: r.number("height")?,
        },
        EventTag::Load => EventKind::LoadChange {
            mass: r.number("mass")?,
        },
        EventTag::Sensor => {
            let fault = match r.name::<FaultTag>("fault")? {
                FaultTag::Freeze => SensorFault::Freeze,
                FaultTag::Nan => SensorFault::NotANumber,
                FaultTag::EncoderDropout => SensorFault::EncoderDropout,
                FaultTag::ImuDropout => SensorFault::ImuDropout,
                FaultTag::GyroBias => SensorFault::GyroBias {
                    bias: r.number("bias")?,
                },
            };
            EventKind::SensorFault {
                fault,
                duration: r.number("duration")?,
            }
        }
        EventTag::Actuator => EventKind::ActuatorLimit {
            factor: r.number("factor")?,
            duration: r.number("duration")?,
        },
    };
    Ok(Event { time, kind })
}

/// A scenario from its wire form: `params`, `command`, `initial_state`,
/// `events`, `duration`, `physics_dt`, `method`, `fall_angle` and the sensor
/// model's `encoder_counts`, `gyro_noise`, `pitch_noise`, `one_tick_delay`,
/// `sensor_seed` (all required); optional (missing or null: the defaults):
/// `friction` (the slip contact's; rolling contact without it) and its
/// `slip_velocity`, `odometry`, `gyro_bias`, and `imu`, a record with the
/// optional `time_constant`, `accel_noise`, `height`. Validated by
/// [`Scenario::validate`] when it runs.
///
/// # Errors
/// The record's errors, [`CoreError::UnknownName`] for an unknown integrator,
/// [`CoreError::InvalidArgument`] for more than `u32::MAX` encoder counts or
/// an invalid slip contact.
pub fn scenario<R: Record>(r: &R) -> Result<Scenario, R::Error> {
    let params = r.params("params")?;
    let command = trajectory(&r.record("command")?)?;
    let initial_state = r.state("initial_state")?;
    let events = r
        .records("events", "event")?
        .iter()
        .map(event)
        .collect::<Result<Vec<_>, _>>()?;
    let method = r.name::<Integrator>("method")?;
    let counts = r.count("encoder_counts")?;
    let encoder_counts = u32::try_from(counts).map_err(|_| CoreError::InvalidArgument {
        name: "encoder_counts",
        value: counts as f64,
        expected: "a whole number < 2^32",
    })?;
    let seed = r.count("sensor_seed")?;
    let mut sc = Scenario {
        params,
        initial_state,
        command,
        duration: r.number("duration")?,
        events,
        config: SimConfig {
            physics_dt: r.number("physics_dt")?,
            method,
            fall_angle: r.number("fall_angle")?,
            sensor: SensorModel {
                encoder_counts,
                gyro_noise: r.number("gyro_noise")?,
                pitch_noise: r.number("pitch_noise")?,
                one_tick_delay: r.flag("one_tick_delay")?,
                seed,
                ..SensorModel::default()
            },
            ..SimConfig::default()
        },
    };
    let config = &mut sc.config;
    if r.has("friction")? {
        let mut c = SlipContact::new(r.number("friction")?);
        if r.has("slip_velocity")? {
            c.slip_velocity = r.number("slip_velocity")?;
        }
        c.validate()?;
        config.contact = GroundContact::Slip(c);
    }
    if r.has("odometry")? {
        config.sensor.odometry = r.flag("odometry")?;
    }
    if r.has("gyro_bias")? {
        config.sensor.gyro_bias = r.number("gyro_bias")?;
    }
    if r.has("imu")? {
        let imu = r.record("imu")?;
        let mut m = ImuModel::default();
        if imu.has("time_constant")? {
            m.time_constant = imu.number("time_constant")?;
        }
        if imu.has("accel_noise")? {
            m.accel_noise = imu.number("accel_noise")?;
        }
        if imu.has("height")? {
            m.height = imu.number("height")?;
        }
        if imu.has("output")? {
            m.output = imu.name("output")?;
        }
        config.sensor.imu = Some(m);
    }
    Ok(sc)
}
