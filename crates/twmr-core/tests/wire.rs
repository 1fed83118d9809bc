//! The wire form of `twmr_core::wire` read through a `Record` that is not
//! Python's: a map of plain values, as another binding (a configuration
//! file, a network message) would hand it over. Each field must land in the
//! field of the same meaning, missing fields and unknown names are errors
//! that name them.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use twmr_core::command::{Interpolation, Trajectory};
use twmr_core::plant::{Integrator, State};
use twmr_core::sim::{Event, EventKind, SensorFault};
use twmr_core::wire::{self, Record};
use twmr_core::{CoreError, RobotParams};

#[derive(Clone, Debug)]
enum V {
    Num(f64),
    Count(u64),
    Flag(bool),
    Text(&'static str),
    Nums(Vec<f64>),
    Rec(Map),
    Recs(Vec<Map>),
    Robot(Box<RobotParams>),
}

#[derive(Clone, Debug, Default)]
struct Map(BTreeMap<&'static str, V>);

#[derive(Debug, PartialEq)]
enum E {
    Missing(&'static str),
    Type(&'static str),
    Core(CoreError),
}

impl From<CoreError> for E {
    fn from(e: CoreError) -> Self {
        E::Core(e)
    }
}

impl Map {
    fn with(mut self, k: &'static str, v: V) -> Self {
        self.0.insert(k, v);
        self
    }
    fn get(&self, k: &'static str) -> Result<&V, E> {
        self.0.get(k).ok_or(E::Missing(k))
    }
}

/// The field `k` of `m` if it is a `V::$variant(x)`: `$out` (of `x`).
macro_rules! field {
    ($m:ident, $k:ident, $variant:ident($x:ident) => $out:expr) => {
        match $m.get($k)? {
            V::$variant($x) => Ok($out),
            _ => Err(E::Type($k)),
        }
    };
}

impl Record for Map {
    type Error = E;
    fn number(&self, k: &'static str) -> Result<f64, E> {
        field!(self, k, Num(x) => *x)
    }
    fn count(&self, k: &'static str) -> Result<u64, E> {
        field!(self, k, Count(x) => *x)
    }
    fn flag(&self, k: &'static str) -> Result<bool, E> {
        field!(self, k, Flag(x) => *x)
    }
    fn text(&self, k: &'static str) -> Result<String, E> {
        field!(self, k, Text(x) => (*x).into())
    }
    fn has(&self, k: &'static str) -> Result<bool, E> {
        Ok(self.0.contains_key(k))
    }
    fn numbers(&self, k: &'static str) -> Result<Vec<f64>, E> {
        field!(self, k, Nums(x) => x.clone())
    }
    fn state(&self, k: &'static str) -> Result<State, E> {
        let v = self.numbers(k)?;
        if v.len() != 8 {
            return Err(E::Type(k));
        }
        Ok(State::from_column_slice(&v))
    }
    fn params(&self, k: &'static str) -> Result<RobotParams, E> {
        field!(self, k, Robot(p) => **p)
    }
    fn record(&self, k: &'static str) -> Result<Self, E> {
        field!(self, k, Rec(m) => m.clone())
    }
    fn records(&self, k: &'static str, _item: &'static str) -> Result<Vec<Self>, E> {
        field!(self, k, Recs(m) => m.clone())
    }
}

fn m() -> Map {
    Map::default()
}

/// A robot other than the reference one.
fn robot() -> RobotParams {
    RobotParams {
        body_mass: 14.0,
        load_mass: 2.0,
        ..RobotParams::default()
    }
}

/// Every field with a value of its own, so a field read into the wrong place
/// shows.
fn scenario_map() -> Map {
    let x0: Vec<f64> = (0..8).map(|i| 0.01 * f64::from(i)).collect();
    m().with("params", V::Robot(Box::new(robot())))
        .with(
            "command",
            V::Rec(
                m().with("kind", V::Text("trapezoid"))
                    .with("start", V::Num(0.5))
                    .with("accel", V::Num(1.25))
                    .with("t_accel", V::Num(2.0))
                    .with("t_cruise", V::Num(3.0)),
            ),
        )
        .with("initial_state", V::Nums(x0))
        .with(
            "events",
            V::Recs(vec![
                m().with("kind", V::Text("push"))
                    .with("time", V::Num(1.0))
                    .with("force", V::Num(20.0))
                    .with("duration", V::Num(0.1))
                    .with("height", V::Num(0.4)),
                m().with("kind", V::Text("load"))
                    .with("time", V::Num(2.0))
                    .with("mass", V::Num(1.5)),
                m().with("kind", V::Text("sensor"))
                    .with("time", V::Num(3.0))
                    .with("fault", V::Text("gyro_bias"))
                    .with("bias", V::Num(0.02))
                    .with("duration", V::Num(0.5)),
                m().with("kind", V::Text("actuator"))
                    .with("time", V::Num(4.0))
                    .with("factor", V::Num(0.5))
                    .with("duration", V::Num(0.25)),
            ]),
        )
        .with("duration", V::Num(6.0))
        .with("physics_dt", V::Num(5e-4))
        .with("method", V::Text("semi_implicit_euler"))
        .with("fall_angle", V::Num(1.2))
        .with("encoder_counts", V::Count(4096))
        .with("gyro_noise", V::Num(0.001))
        .with("pitch_noise", V::Num(0.002))
        .with("one_tick_delay", V::Flag(true))
        .with("sensor_seed", V::Count(7))
}

#[test]
fn every_field_lands_in_its_place() {
    let s = wire::scenario(&scenario_map()).unwrap();
    assert_eq!(s.params, robot());
    assert_eq!(
        s.command,
        Trajectory::Trapezoid {
            start: 0.5,
            accel: 1.25,
            t_accel: 2.0,
            t_cruise: 3.0
        }
    );
    assert_eq!(s.initial_state[7], 0.07);
    assert_eq!(s.duration, 6.0);
    assert_eq!(
        s.events,
        vec![
            Event {
                time: 1.0,
                kind: EventKind::Push {
                    force: 20.0,
                    duration: 0.1,
                    height: 0.4
                }
            },
            Event {
                time: 2.0,
                kind: EventKind::LoadChange { mass: 1.5 }
            },
            Event {
                time: 3.0,
                kind: EventKind::SensorFault {
                    fault: SensorFault::GyroBias { bias: 0.02 },
                    duration: 0.5
                }
            },
            Event {
                time: 4.0,
                kind: EventKind::ActuatorLimit {
                    factor: 0.5,
                    duration: 0.25
                }
            },
        ]
    );
    let c = s.config;
    assert_eq!(c.physics_dt, 5e-4);
    assert_eq!(c.method, Integrator::SemiImplicitEuler);
    assert_eq!(c.fall_angle, 1.2);
    assert_eq!(c.sensor.encoder_counts, 4096);
    assert_eq!(c.sensor.gyro_noise, 0.001);
    assert_eq!(c.sensor.pitch_noise, 0.002);
    assert!(c.sensor.one_tick_delay);
    assert_eq!(c.sensor.seed, 7);
}

#[test]
fn missing_fields_and_unknown_names_are_named() {
    let mut s = scenario_map();
    s.0.remove("fall_angle");
    assert_eq!(wire::scenario(&s).unwrap_err(), E::Missing("fall_angle"));
    let s = scenario_map().with("method", V::Text("euler"));
    assert_eq!(
        wire::scenario(&s).unwrap_err(),
        E::Core(CoreError::UnknownName {
            what: "integrator",
            name: "euler".into(),
            expected: "rk4, semi_implicit_euler"
        })
    );
    let s = scenario_map().with(
        "events",
        V::Recs(vec![m()
            .with("kind", V::Text("kick"))
            .with("time", V::Num(1.0))]),
    );
    assert!(matches!(
        wire::scenario(&s).unwrap_err(),
        E::Core(CoreError::UnknownName {
            what: "event kind",
            expected: "push, load, sensor, actuator",
            ..
        })
    ));
    let s = scenario_map().with("encoder_counts", V::Count(1 << 32));
    assert!(matches!(
        wire::scenario(&s).unwrap_err(),
        E::Core(CoreError::InvalidArgument {
            name: "encoder_counts",
            ..
        })
    ));
}

/// Samples: `interpolation` defaults to pchip, `phi` is optional, and the
/// command is validated (non-increasing times are refused by the core).
#[test]
fn samples_and_their_options() {
    let base = m()
        .with("kind", V::Text("samples"))
        .with("t", V::Nums(vec![0.0, 1.0, 2.0]))
        .with("d", V::Nums(vec![0.0, 0.5, 1.0]));
    let plain = wire::trajectory(&base).unwrap();
    let pchip = Trajectory::samples(&[0.0, 1.0, 2.0], &[0.0, 0.5, 1.0], Interpolation::Pchip);
    assert_eq!(plain, pchip.unwrap());
    let yawed = wire::trajectory(&base.clone().with("phi", V::Nums(vec![0.0, 0.1, 0.2]))).unwrap();
    assert!((yawed.sample(1.0).phi - 0.1).abs() < 1e-12);
    let linear = base.clone().with("interpolation", V::Text("linear"));
    assert_eq!(wire::trajectory(&linear).unwrap().sample(0.5).d_ddot, 0.0);
    let bad = base.with("t", V::Nums(vec![0.0, 2.0, 1.0]));
    assert!(matches!(wire::trajectory(&bad), Err(E::Core(_))));
}
