//! The controller tick of every kind over arbitrary measurement sequences.
//!
//! A robot and a controller model are drawn from a plausible range
//! (`common::RobotSpec`), the controller (PFC default, PFC as printed,
//! cascade, LQR, MPC with the active set or Clarabel) with some of its named
//! options varied, and a command (hold, step, trapezoid, the paper's, or a
//! step with raw `f64` fields that passes `Trajectory::validate`). The plant
//! runs in closed loop so that the controller sees realistic states, and
//! each tick the fuzzer chooses what the controller measures: the true
//! state, the state plus noise, one entry replaced by NaN, an infinity, a
//! huge or tiny number or any `f64`, or a wholly arbitrary vector; and when:
//! the regular time, any `f64` time, or a jump backwards or forwards. It may
//! also reset the controller (from the measured state, finite or not), push
//! the robot, or tick before the first reset.
//!
//! Asserted on every tick (the `Controller` contract, control.rs):
//! - no panic (libFuzzer reports one as a crash);
//! - every torque finite and within the controller's motor limits,
//!   `|tau_r|, |tau_l| <= wheel_torque_limit`, `|tau_a| <= arm_torque_limit`;
//! - no heap allocation in `tick` (except the Clarabel MPC, documented to
//!   allocate);
//! - before the first reset: zero torque and `not_reset` latched;
//! - `bad_measurement` latched from a tick with a non-finite entry or time
//!   until the next reset, and never set after a reset without one;
//! - right after a reset, neither `bad_measurement` nor `not_reset`.
#![no_main]

#[path = "../common/mod.rs"]
mod common;

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::Trajectory;
use twmr_core::constraints::ConstraintMode;
use twmr_core::control::Controller;
use twmr_core::lqr::{LqrController, LqrOptions};
use twmr_core::mpc::{MpcController, MpcOptions, MpcSolver};
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::plant::{External, Integrator, Plant, State, Torque};
use twmr_core::shared::{LoadEstimation, SharedOptions};

#[global_allocator]
static ALLOC: common::Counting = common::Counting;

/// The most ticks one input runs (about 5 s of robot time).
const MAX_TICKS: usize = 5000;
/// Clarabel builds a solver per tick: fewer ticks keep the rate up.
const MAX_TICKS_CLARABEL: usize = 300;

#[derive(Arbitrary, Debug, Clone, Copy, PartialEq)]
enum Kind {
    Pfc,
    PfcPaper,
    Cascade,
    Lqr,
    Mpc,
    MpcClarabel,
}

#[derive(Arbitrary, Debug)]
enum Load {
    LatchAtStart,
    Off,
    Continuous { period: u8, update_inertias: bool },
}

#[derive(Arbitrary, Debug)]
struct Options {
    /// Leave the kind's defaults untouched.
    defaults: bool,
    constraint: u8,
    realign: bool,
    load: Load,
    load_from_initial_posture: bool,
    fault_hold_ticks: u8,
    horizon: u8,
    block: u8,
    max_iter: u8,
}

#[derive(Arbitrary, Debug)]
enum Command {
    Hold,
    Paper,
    Step {
        start: u8,
        distance: i8,
    },
    Trapezoid {
        start: u8,
        accel: i8,
        t_accel: u8,
        t_cruise: u8,
    },
    /// Raw fields: anything `Trajectory::validate` accepts (1e300 m ...).
    RawStep {
        start: f64,
        distance: f64,
    },
}

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Special {
    Nan,
    Inf,
    NegInf,
    Huge,
    NegHuge,
    Tiny,
    Raw(f64),
}

impl Special {
    fn value(self) -> f64 {
        match self {
            Special::Nan => f64::NAN,
            Special::Inf => f64::INFINITY,
            Special::NegInf => f64::NEG_INFINITY,
            Special::Huge => 1e300,
            Special::NegHuge => -f64::MAX,
            Special::Tiny => f64::MIN_POSITIVE / 4.0,
            Special::Raw(x) => x,
        }
    }
}

#[derive(Arbitrary, Debug)]
enum Op {
    /// `n + 1` ticks on the true state.
    Clean(u8),
    /// The true state plus noise (`i8 / 128` times 0.1 rad or m per entry).
    Noisy([i8; 8]),
    /// One entry replaced.
    Corrupt { index: u8, value: Special },
    /// `n + 1` ticks with one entry replaced (a dropout, a stuck NaN).
    CorruptRun { index: u8, value: Special, n: u8 },
    /// The whole measurement arbitrary.
    Raw([f64; 8]),
    /// An arbitrary time for this tick, the true state.
    Time(f64),
    /// The clock jumps by `k` ticks (back or forward) and stays there.
    Jump(i16),
    /// Reset from the current measurement (the true state, or with an entry
    /// replaced).
    Reset(Option<(u8, Special)>),
    /// A push on the body for the next tick (N).
    Push(i8),
}

#[derive(Arbitrary, Debug)]
struct Input {
    kind: Kind,
    model: common::RobotSpec,
    /// The real robot's load (kg, 0 to 10) and whether the first tick comes
    /// before any reset.
    real_load: u8,
    tick_before_reset: bool,
    options: Options,
    command: Command,
    ops: Vec<Op>,
}

fn shared_options(o: &Options, mut s: SharedOptions) -> SharedOptions {
    if o.defaults {
        return s;
    }
    s.load_estimation = match o.load {
        Load::LatchAtStart => LoadEstimation::LatchAtStart,
        Load::Off => LoadEstimation::Off,
        Load::Continuous {
            period,
            update_inertias,
        } => LoadEstimation::Continuous {
            period: u32::from(period % 50) + 1,
            update_inertias,
        },
    };
    s.load_from_initial_posture = o.load_from_initial_posture;
    s.fault_hold_ticks = u32::from(o.fault_hold_ticks % 64);
    s
}

fn controller(
    kind: Kind,
    model: twmr_core::RobotParams,
    o: &Options,
) -> Option<Box<dyn Controller>> {
    let constraint = ConstraintMode::ALL[usize::from(o.constraint % 3)];
    let c: Box<dyn Controller> = match kind {
        Kind::Pfc | Kind::PfcPaper => {
            let mut opts = if kind == Kind::Pfc {
                PfcOptions::default()
            } else {
                PfcOptions::paper()
            };
            if !o.defaults {
                opts.constraint = constraint;
                opts.realign = o.realign;
                opts.shared = shared_options(o, opts.shared);
            }
            Box::new(PfcController::new(model, opts).ok()?)
        }
        Kind::Cascade => {
            let mut opts = CascadeOptions::default();
            opts.shared = shared_options(o, opts.shared);
            Box::new(CascadeController::new(model, opts).ok()?)
        }
        Kind::Lqr => {
            let mut opts = LqrOptions::default();
            opts.shared = shared_options(o, opts.shared);
            Box::new(LqrController::new(model, opts).ok()?)
        }
        Kind::Mpc | Kind::MpcClarabel => {
            let mut opts = MpcOptions::default();
            if kind == Kind::MpcClarabel {
                opts.solver = MpcSolver::Clarabel;
            }
            if !o.defaults {
                opts.horizon = usize::from(o.horizon % 32) + 1;
                opts.block = usize::from(o.block % 60) + 1;
                opts.max_iter = u32::from(o.max_iter % 60) + 1;
                opts.shared = shared_options(o, opts.shared);
            }
            Box::new(MpcController::new(model, opts).ok()?)
        }
    };
    Some(c)
}

fn command(c: &Command) -> Option<Trajectory> {
    let t = match *c {
        Command::Hold => Trajectory::Hold,
        Command::Paper => Trajectory::paper(1.0),
        Command::Step { start, distance } => Trajectory::Step {
            start: f64::from(start) / 50.0,
            distance: f64::from(distance) / 10.0,
        },
        Command::Trapezoid {
            start,
            accel,
            t_accel,
            t_cruise,
        } => Trajectory::Trapezoid {
            start: f64::from(start) / 50.0,
            accel: f64::from(accel) / 20.0,
            t_accel: f64::from(t_accel) / 20.0,
            t_cruise: f64::from(t_cruise) / 20.0,
        },
        Command::RawStep { start, distance } => Trajectory::Step { start, distance },
    };
    // What a caller may pass: every binding validates its command first.
    t.validate().ok()?;
    Some(t)
}

/// Where the run is: what the fuzz loop keeps between ticks.
struct Run {
    c: Box<dyn Controller>,
    limits: (f64, f64),
    allocation_free: bool,
    was_reset: bool,
    saw_bad: bool,
    ticks: usize,
}

impl Run {
    fn reset(&mut self, cmd: &Trajectory, initial: &State) {
        self.c.reset(cmd, initial);
        self.was_reset = true;
        self.saw_bad = false;
        let s = self.c.status();
        assert!(
            !s.bad_measurement && !s.not_reset,
            "status after reset: {s:?}"
        );
    }

    fn tick(&mut self, t: f64, y: &State) -> Torque {
        self.ticks += 1;
        let (tau, allocations) = common::count_allocations(|| self.c.tick(t, y));
        if self.allocation_free {
            assert_eq!(allocations, 0, "tick allocated (t = {t}, y = {y:?})");
        }
        let (wheel, arm) = self.limits;
        assert!(
            tau.iter().all(|v| v.is_finite())
                && tau[0].abs() <= wheel
                && tau[1].abs() <= wheel
                && tau[2].abs() <= arm,
            "torque {tau:?} outside +-{wheel} / +-{arm} (t = {t}, y = {y:?})"
        );
        let s = self.c.status();
        if !self.was_reset {
            assert!(s.not_reset, "tick before reset without not_reset: {s:?}");
            assert_eq!(tau, Torque::zeros(), "torque before reset");
            return tau;
        }
        let bad = !t.is_finite() || y.iter().any(|v| !v.is_finite());
        self.saw_bad |= bad;
        assert_eq!(
            s.bad_measurement,
            self.saw_bad,
            "bad_measurement {} after {} non-finite input since reset (t = {t}, y = {y:?})",
            s.bad_measurement,
            if self.saw_bad { "a" } else { "no" }
        );
        tau
    }
}

fn run(input: Input) {
    let model = input.model.params();
    let Some(cmd) = command(&input.command) else {
        return;
    };
    let Some(c) = controller(input.kind, model, &input.options) else {
        return;
    };
    let real = twmr_core::RobotParams {
        load_mass: 10.0 * f64::from(input.real_load) / 255.0,
        ..model
    };
    let Ok(plant) = Plant::new(real) else {
        return;
    };
    let x0 = match plant.equilibrium(None, core::f64::consts::FRAC_PI_2) {
        Ok((x, _)) => x,
        Err(_) => State::from([
            0.0,
            0.0,
            0.0,
            core::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
            0.0,
            0.0,
        ]),
    };
    let ts = c.ts();
    let mut r = Run {
        c,
        limits: (model.wheel_torque_limit, model.arm_torque_limit),
        allocation_free: input.kind != Kind::MpcClarabel,
        was_reset: false,
        saw_bad: false,
        ticks: 0,
    };
    let max_ticks = if input.kind == Kind::MpcClarabel {
        MAX_TICKS_CLARABEL
    } else {
        MAX_TICKS
    };
    let mut x = x0;
    let mut k: i64 = 0;
    let mut push = 0.0;
    if input.tick_before_reset {
        r.tick(0.0, &x);
    }
    r.reset(&cmd, &x);
    for op in &input.ops {
        if r.ticks >= max_ticks {
            break;
        }
        // Per op: how many ticks, the entries replaced (the others follow
        // the plant each tick), added noise and a time of its own.
        let mut replaced = [None::<f64>; 8];
        let mut noise = [0.0; 8];
        let mut time = None;
        let n = match *op {
            Op::Clean(n) => usize::from(n) + 1,
            Op::Noisy(e) => {
                noise = e.map(|e| 0.1 * f64::from(e) / 128.0);
                1
            }
            Op::Corrupt { index, value } => {
                replaced[usize::from(index % 8)] = Some(value.value());
                1
            }
            Op::CorruptRun { index, value, n } => {
                replaced[usize::from(index % 8)] = Some(value.value());
                usize::from(n) + 1
            }
            Op::Raw(v) => {
                replaced = v.map(Some);
                1
            }
            Op::Time(t) => {
                time = Some(t);
                1
            }
            Op::Jump(j) => {
                k = k.saturating_add(i64::from(j));
                continue;
            }
            Op::Reset(e) => {
                let mut y = x;
                if let Some((i, v)) = e {
                    y[usize::from(i % 8)] = v.value();
                }
                r.reset(&cmd, &y);
                continue;
            }
            Op::Push(f) => {
                push = f64::from(f);
                continue;
            }
        };
        for _ in 0..n {
            let mut y = x;
            for i in 0..8 {
                y[i] = replaced[i].unwrap_or(y[i] + noise[i]);
            }
            let t = time.unwrap_or(k as f64 * ts);
            let tau = r.tick(t, &y);
            let ext = External {
                push_force: push,
                push_height: 0.3,
            };
            for _ in 0..2 {
                x = plant.step(&x, &tau, &ext, 0.5 * ts, Integrator::Rk4);
            }
            push = 0.0;
            if !x.iter().all(|v| v.is_finite() && v.abs() < 1e6) {
                // The robot fell and spun up: stand it up again (the
                // controller is not told; that is one more disturbance).
                x = x0;
            }
            k = k.saturating_add(1);
            if r.ticks >= max_ticks {
                break;
            }
        }
    }
}

fuzz_target!(|input: Input| run(input));
