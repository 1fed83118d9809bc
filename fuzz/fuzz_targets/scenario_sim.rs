//! `Scenario::validate` and `simulate` (sim.rs): the Rust side of a
//! scenario file, with every field arbitrary or drawn from a plausible
//! range, events of every kind and the sensor model.
//!
//! Asserted: no panic; a scenario that validates is sized within the
//! documented limits (`MAX_TICKS`, `MAX_SUBSTEPS`, `MAX_PHYSICS_STEPS`:
//! what would exhaust memory or time is refused before anything is
//! allocated); a small one (at most 20,000 physics steps) runs with the
//! PFC or the cascade and logs one entry per tick with every commanded
//! torque finite and within the controller's limits and every applied one
//! within the true robot's.
#![no_main]
// `..Default::default()` on structs whose fields are all given: the sensor
// model and the simulation settings are growing, and a new field
// should keep its default here rather than break the build.
#![allow(clippy::needless_update)]

#[path = "../common/mod.rs"]
mod common;

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::Trajectory;
use twmr_core::control::Controller;
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::plant::{Integrator, Plant, State};
use twmr_core::sim::{
    simulate, Event, EventKind, Scenario, SensorFault, SensorModel, SimConfig, MAX_PHYSICS_STEPS,
    MAX_SUBSTEPS, MAX_TICKS,
};

/// A value either raw (any `f64`) or plausible (`i16` times a unit).
#[derive(Arbitrary, Debug, Clone, Copy)]
enum Num {
    Raw(f64),
    Small(i16),
}

impl Num {
    fn get(self, unit: f64) -> f64 {
        match self {
            Num::Raw(x) => x,
            Num::Small(k) => f64::from(k) * unit,
        }
    }
    fn pos(self, unit: f64) -> f64 {
        match self {
            Num::Raw(x) => x,
            Num::Small(k) => f64::from(k).abs() * unit,
        }
    }
}

#[derive(Arbitrary, Debug)]
enum Fault {
    Freeze,
    Nan,
    EncoderDropout,
    GyroBias(Num),
}

#[derive(Arbitrary, Debug)]
enum Ev {
    Push {
        force: Num,
        duration: Num,
        height: Num,
    },
    Load(Num),
    Sensor {
        fault: Fault,
        duration: Num,
    },
    Actuator {
        factor: Num,
        duration: Num,
    },
}

#[derive(Arbitrary, Debug)]
struct Input {
    robot: common::RobotSpec,
    pfc: bool,
    duration: Num,
    /// Physics substep: `ts / (n + 1)` or raw.
    substeps: Result<u8, f64>,
    semi_implicit: bool,
    fall_angle: Num,
    encoder_counts: u16,
    gyro_noise: Num,
    pitch_noise: Num,
    one_tick_delay: bool,
    seed: u64,
    start: Num,
    distance: Num,
    initial: Option<[Num; 8]>,
    events: Vec<(Num, Ev)>,
}

fn event(time: Num, e: &Ev) -> Event {
    let kind = match *e {
        Ev::Push {
            force,
            duration,
            height,
        } => EventKind::Push {
            force: force.get(0.1),
            duration: duration.pos(1e-3),
            height: height.get(1e-3),
        },
        Ev::Load(m) => EventKind::LoadChange { mass: m.pos(1e-3) },
        Ev::Sensor {
            ref fault,
            duration,
        } => EventKind::SensorFault {
            fault: match *fault {
                Fault::Freeze => SensorFault::Freeze,
                Fault::Nan => SensorFault::NotANumber,
                Fault::EncoderDropout => SensorFault::EncoderDropout,
                Fault::GyroBias(b) => SensorFault::GyroBias { bias: b.get(1e-3) },
            },
            duration: duration.pos(1e-3),
        },
        Ev::Actuator { factor, duration } => EventKind::ActuatorLimit {
            factor: factor.pos(1.0 / 32767.0),
            duration: duration.pos(1e-3),
        },
    };
    Event {
        time: time.pos(1e-3),
        kind,
    }
}

fuzz_target!(|input: Input| {
    let params = input.robot.params();
    let model = twmr_core::RobotParams {
        load_mass: 0.0,
        ..params
    };
    let mut c: Box<dyn Controller> = if input.pfc {
        match PfcController::new(model, PfcOptions::default()) {
            Ok(c) => Box::new(c),
            Err(_) => return,
        }
    } else {
        match CascadeController::new(model, CascadeOptions::default()) {
            Ok(c) => Box::new(c),
            Err(_) => return,
        }
    };
    let ts = c.ts();
    let initial = match input.initial {
        Some(v) => State::from(v.map(|x| x.get(1e-3))),
        None => match Plant::new(params)
            .and_then(|p| p.equilibrium(None, core::f64::consts::FRAC_PI_2))
        {
            Ok((x, _)) => x,
            Err(_) => return,
        },
    };
    let scenario = Scenario {
        params,
        initial_state: initial,
        command: Trajectory::Step {
            start: input.start.pos(1e-3),
            distance: input.distance.get(1e-3),
        },
        duration: input.duration.get(1e-3),
        events: input
            .events
            .iter()
            .take(16)
            .map(|(t, e)| event(*t, e))
            .collect(),
        config: SimConfig {
            physics_dt: match input.substeps {
                Ok(n) => ts / f64::from(n % 16 + 1),
                Err(x) => x,
            },
            method: if input.semi_implicit {
                Integrator::SemiImplicitEuler
            } else {
                Integrator::Rk4
            },
            fall_angle: input.fall_angle.pos(1e-3),
            sensor: SensorModel {
                encoder_counts: u32::from(input.encoder_counts),
                gyro_noise: input.gyro_noise.pos(1e-4),
                pitch_noise: input.pitch_noise.pos(1e-5),
                one_tick_delay: input.one_tick_delay,
                seed: input.seed,
                ..SensorModel::default()
            },
            ..SimConfig::default()
        },
    };
    let Ok(size) = scenario.validate(ts) else {
        return;
    };
    assert!(size.ticks >= 1 && size.ticks <= MAX_TICKS, "{size:?}");
    assert!(
        size.substeps >= 1 && size.substeps <= MAX_SUBSTEPS,
        "{size:?}"
    );
    assert!(size.ticks * size.substeps <= MAX_PHYSICS_STEPS, "{size:?}");
    if size.ticks * size.substeps > 20_000 {
        return;
    }
    let log = match simulate(&scenario, c.as_mut()) {
        Ok(log) => log,
        Err(e) => panic!("validated scenario refused by simulate: {e:?}"),
    };
    assert!(
        !log.t.is_empty() && log.t.len() <= size.ticks,
        "{} ticks of {size:?}",
        log.t.len()
    );
    assert_eq!(log.tau.len(), log.t.len());
    for (cmd, tau) in log.tau_command.iter().zip(&log.tau) {
        assert!(cmd.iter().all(|v| v.is_finite()), "commanded {cmd:?}");
        assert!(
            cmd[0].abs() <= model.wheel_torque_limit
                && cmd[1].abs() <= model.wheel_torque_limit
                && cmd[2].abs() <= model.arm_torque_limit,
            "commanded {cmd:?} over the controller's limits"
        );
        assert!(
            tau[0].abs() <= params.wheel_torque_limit
                && tau[1].abs() <= params.wheel_torque_limit
                && tau[2].abs() <= params.arm_torque_limit,
            "applied {tau:?} over the robot's limits"
        );
    }
});
