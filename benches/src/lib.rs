//! Fixtures shared by the criterion benches (`benches/benches`) and the
//! instruction-count binary (`src/bin/tick_count.rs`): the paper scenario,
//! the controllers as configured in the targets of `BENCHMARKS.md`, and a
//! recorded closed-loop trajectory to tick along.
//!
//! Everything here panics on error: these are measurement programs, not
//! library code.
#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{Criterion, Throughput};
use std::time::{Duration, Instant};
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::Trajectory;
use twmr_core::control::Controller;
use twmr_core::mpc::{MpcController, MpcOptions};
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::shared::LoadEstimation;
use twmr_core::sim::{simulate, Scenario};
use twmr_core::{RobotParams, State};

/// The paper scenario (IV-B): the real robot holds the 3 kg load, balanced at
/// rest, the trapezoid (50) starts after `hold` seconds and runs 20 s.
pub fn paper_scenario(hold: f64) -> Scenario {
    Scenario::balanced(RobotParams::default(), Trajectory::paper(hold), 20.0 + hold)
        .expect("reference robot")
}

/// What the controller believes a priori: the reference robot without load.
pub fn belief() -> RobotParams {
    RobotParams {
        load_mass: 0.0,
        ..RobotParams::default()
    }
}

/// The default PFC (no model update after the latch at the motion start).
pub fn pfc(opts: PfcOptions) -> PfcController {
    PfcController::new(belief(), opts).expect("valid PFC")
}

/// The default options.
pub fn default_options() -> PfcOptions {
    PfcOptions::default()
}

/// The default PFC with a model update every tick: the RTOB's `a1`, `b1`
/// (and, with `update_inertias`, the load's nominal inertias) go into the
/// model and the gains are recomputed in closed form each tick.
pub fn update_every_tick(update_inertias: bool) -> PfcOptions {
    let mut o = PfcOptions::default();
    o.shared.load_estimation = LoadEstimation::Continuous {
        period: 1,
        update_inertias,
    };
    o
}

/// The cascade PI/PD baseline.
pub fn cascade() -> CascadeController {
    CascadeController::new(belief(), CascadeOptions::default()).expect("valid cascade")
}

/// The MPC baseline (default: the active-set QP) with the default PFC's
/// belief.
pub fn mpc(opts: MpcOptions) -> MpcController {
    MpcController::new(belief(), opts).expect("valid MPC")
}

/// The paper scenario run by `c` (its own closed loop), recorded.
pub fn record_with<C: Controller>(c: &mut C) -> Recording {
    let sc = paper_scenario(1.0);
    let log = simulate(&sc, c).expect("paper scenario runs");
    assert!(log.fall_time.is_none(), "the controller does not fall");
    Recording {
        command: sc.command,
        t: log.t,
        x: log.state,
    }
}

/// The time of each tick of `c` replaying `rec` from its start, `rounds`
/// times (reset before each), with `clock`: every tick of the run, so the
/// tail (the latch, ticks with bounds active) is in it. Nanoseconds.
pub fn tick_times<C: Controller>(
    c: &mut C,
    rec: &Recording,
    rounds: usize,
    clock: &Clock,
) -> Vec<f64> {
    let mut out = Vec::with_capacity(rounds * rec.t.len());
    for _ in 0..rounds {
        c.reset(&rec.command, &rec.x[0]);
        for (t, x) in rec.t.iter().zip(&rec.x) {
            let start = clock.now();
            std::hint::black_box(c.tick(std::hint::black_box(*t), std::hint::black_box(x)));
            out.push(clock.now().saturating_sub(start).as_nanos() as f64);
        }
    }
    out
}

/// The `p`-th percentile (0 to 100) of `v` (nearest rank; sorts `v`).
pub fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = ((p / 100.0) * (v.len() as f64 - 1.0)).round() as usize;
    v[k.min(v.len() - 1)]
}

/// A recorded closed-loop run of the default PFC on the paper scenario:
/// times and true states, one per tick.
pub struct Recording {
    /// The command the run followed.
    pub command: Trajectory,
    /// Tick times (s).
    pub t: Vec<f64>,
    /// States at the tick times.
    pub x: Vec<State>,
}

/// Record the paper scenario (1 s hold) with the default PFC.
pub fn record() -> Recording {
    let sc = paper_scenario(1.0);
    let mut c = pfc(default_options());
    let log = simulate(&sc, &mut c).expect("paper scenario runs");
    assert!(log.fall_time.is_none(), "the default PFC does not fall");
    Recording {
        command: sc.command,
        t: log.t,
        x: log.state,
    }
}

/// A controller reset for `rec` and ticked along it up to tick `from`, so
/// that its observers are in the state of the run at that point (and the
/// load latched when `from` is past the hold).
pub fn warmed_up<C: Controller>(mut c: C, rec: &Recording, from: usize) -> C {
    c.reset(&rec.command, &rec.x[0]);
    for k in 0..from {
        c.tick(rec.t[k], &rec.x[k]);
    }
    c
}

/// The clock of the criterion benches: the benchmark thread's CPU time by
/// default, so that other processes on the shared 2-core machine do not
/// count (time spent descheduled is not the code's cost), or wall time
/// with `TWMR_BENCH_CLOCK=wall`.
pub struct Clock {
    thread_cpu: bool,
    epoch: Instant,
}

impl Clock {
    /// From `TWMR_BENCH_CLOCK` (`cpu`, the default, or `wall`).
    pub fn from_env() -> Self {
        let wall = std::env::var("TWMR_BENCH_CLOCK").is_ok_and(|v| v == "wall");
        Self {
            thread_cpu: !wall,
            epoch: Instant::now(),
        }
    }

    /// Which clock this is, for the report.
    pub fn name(&self) -> &'static str {
        if self.thread_cpu {
            "thread CPU time"
        } else {
            "wall time"
        }
    }

    /// The current reading of this clock (from an arbitrary origin).
    pub fn now(&self) -> Duration {
        if self.thread_cpu {
            let mut ts = libc::timespec {
                tv_sec: 0,
                tv_nsec: 0,
            };
            // SAFETY: clock_gettime writes one timespec through a valid
            // pointer; CLOCK_THREAD_CPUTIME_ID exists on Linux.
            let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
            assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
            Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
        } else {
            self.epoch.elapsed()
        }
    }
}

impl Measurement for Clock {
    type Intermediate = Duration;
    type Value = Duration;
    fn start(&self) -> Duration {
        self.now()
    }
    fn end(&self, start: Duration) -> Duration {
        self.now().saturating_sub(start)
    }
    fn add(&self, a: &Duration, b: &Duration) -> Duration {
        *a + *b
    }
    fn zero(&self) -> Duration {
        Duration::ZERO
    }
    fn to_f64(&self, v: &Duration) -> f64 {
        v.as_nanos() as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &Nanoseconds
    }
}

/// Formats nanoseconds as ns, us, ms or s.
struct Nanoseconds;

impl ValueFormatter for Nanoseconds {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (factor, unit) = if typical < 1e3 {
            (1.0, "ns")
        } else if typical < 1e6 {
            (1e-3, "us")
        } else if typical < 1e9 {
            (1e-6, "ms")
        } else {
            (1e-9, "s")
        };
        for v in values {
            *v *= factor;
        }
        unit
    }
    fn scale_throughputs(&self, _: f64, _: &Throughput, _: &mut [f64]) -> &'static str {
        "(no throughput)"
    }
    fn scale_for_machines(&self, _: &mut [f64]) -> &'static str {
        "ns"
    }
}

/// The criterion configuration of every bench: [`Clock::from_env`].
pub fn criterion() -> Criterion<Clock> {
    let clock = Clock::from_env();
    eprintln!("twmr benches: measuring {}", clock.name());
    Criterion::default().with_measurement(clock)
}
