//! What a robot runs, without std or alloc: the controllers of `twmr-core`
//! built with `default-features = false`, driven in closed loop on the plant,
//! following the paper's trapezoid (50) or the same motion given as samples
//! (knots fitted at compile time into a `static`, with a yaw profile: a
//! sampled command without a heap), or the trapezoid with the pitch from a
//! raw IMU (`Controller::tick_imu`), plus two probes for BENCHMARKS.md's "on
//! the robot" table: the size of each controller's state and the stack
//! high-water mark of one tick.
//!
//! The library is `#![no_std]` whatever the features of `twmr-core`, so the
//! same code measures the default (std) build (from `twmr-benches`) and the
//! no_std one (the `twmr-nostd-check` binary built with `--profile nostd`).
#![no_std]

use core::f64::consts::FRAC_PI_2;
use twmr_core::attitude::ImuSample;
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::{knots, Interpolation, Knot, Trajectory};
use twmr_core::control::Controller;
use twmr_core::lqr::{LqrController, LqrOptions};
use twmr_core::mpc::{MpcController, MpcOptions};
use twmr_core::options::Named;
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::plant::{External, Integrator, Plant, State, Torque};
use twmr_core::{CoreError, RobotParams};

/// The controllers a robot runs: every kind of the core
/// ([`ControllerKind::ALL`], in its order, by its names), each with its
/// default options; the MPC with the active-set QP (its default solver, the
/// one without a heap).
pub use twmr_core::options::ControllerKind as Kind;

/// Every kind, in table order (the core's list).
pub fn kinds() -> impl Iterator<Item = Kind> {
    <Kind as Named>::ALL.iter().copied()
}

/// `core::mem::size_of` of the controller's state (bytes).
pub const fn state_size(kind: Kind) -> usize {
    match kind {
        Kind::Pfc => core::mem::size_of::<PfcController>(),
        Kind::Cascade => core::mem::size_of::<CascadeController>(),
        Kind::Lqr => core::mem::size_of::<LqrController>(),
        Kind::Mpc => core::mem::size_of::<MpcController>(),
    }
}

/// The kind named `name` (`pfc`, ...), if any.
pub fn kind_named(name: &[u8]) -> Option<Kind> {
    core::str::from_utf8(name).ok().and_then(Kind::lookup)
}

/// What the controller follows, and how it measures the pitch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// The paper's trapezoid (50) after a 1 s hold.
    Paper,
    /// The same trapezoid with the pitch from an IMU's raw channels: the
    /// controller is ticked by [`Controller::tick_imu`] with the encoders'
    /// channels and a gyro and an accelerometer on the axle (the
    /// simulator's raw IMU, written here without std), and estimates the
    /// pitch itself ([`twmr_core::attitude`]).
    Imu,
    /// The same motion as [`SAMPLES`] samples (one per second, a cubic
    /// spline) with a yaw profile, from [`SAMPLED_KNOTS`] (a `static` fitted
    /// at compile time). The spline, because its `d''` is continuous: PCHIP
    /// through samples this sparse bends sharply at the trapezoid's corners
    /// and the PFC tracks it to 8 cm RMS instead of 0.7 cm.
    Samples,
}

impl Command {
    /// All, in table order.
    pub const ALL: [Command; 3] = [Command::Paper, Command::Samples, Command::Imu];

    /// The suffix of a run's name (`pfc`, `pfc/samples`, `pfc/imu`).
    pub const fn suffix(self) -> &'static str {
        match self {
            Command::Paper => "",
            Command::Samples => "/samples",
            Command::Imu => "/imu",
        }
    }

    /// The trajectory.
    ///
    /// # Errors
    /// [`Trajectory::from_knots`]'s, if the compile-time fit refused the
    /// samples (then [`SAMPLED_KNOTS`] is all zeros).
    pub fn trajectory(self) -> Result<Trajectory, CoreError> {
        match self {
            Command::Paper | Command::Imu => Ok(Trajectory::paper(1.0)),
            Command::Samples => Trajectory::from_knots(&SAMPLED_KNOTS),
        }
    }
}

/// Number of samples of [`Command::Samples`]: one per second, 0 to 21 s.
pub const SAMPLES: usize = 22;

/// The paper's position (50) after a 1 s hold at `t` (s), in a `const fn`.
const fn paper_position(t: f64) -> f64 {
    let tau = t - 1.0;
    if tau <= 0.0 {
        0.0
    } else if tau <= 5.0 {
        0.75 * tau * tau
    } else if tau <= 10.0 {
        18.75 + 7.5 * (tau - 5.0)
    } else if tau <= 15.0 {
        let s = tau - 10.0;
        56.25 + 7.5 * s - 0.75 * s * s
    } else {
        75.0
    }
}

/// The sample times (s), positions (m) and yaw (rad: a turn to 0.4 rad
/// during the cruise and back), computed at compile time.
const SAMPLE_T: [f64; SAMPLES] = {
    let mut t = [0.0; SAMPLES];
    let mut i = 0;
    while i < SAMPLES {
        t[i] = i as f64;
        i += 1;
    }
    t
};
const SAMPLE_D: [f64; SAMPLES] = {
    let mut d = [0.0; SAMPLES];
    let mut i = 0;
    while i < SAMPLES {
        d[i] = paper_position(SAMPLE_T[i]);
        i += 1;
    }
    d
};
const SAMPLE_PHI: [f64; SAMPLES] = {
    let mut phi = [0.0; SAMPLES];
    let mut i = 0;
    while i < SAMPLES {
        phi[i] = if i >= 7 && i <= 11 { 0.4 } else { 0.0 };
        i += 1;
    }
    phi
};

/// The knots of [`Command::Samples`]: fitted by the compiler (a `const fn`),
/// in read-only memory (flash on a microcontroller); no fit at run time, no
/// heap. All zeros if the fit refused the samples, which
/// [`Trajectory::from_knots`] then refuses.
pub static SAMPLED_KNOTS: [Knot; SAMPLES] = match knots(
    &SAMPLE_T,
    &SAMPLE_D,
    Some(&SAMPLE_PHI),
    Interpolation::Spline,
) {
    Some(k) => k,
    None => [Knot::ZERO; SAMPLES],
};

/// One of the controllers, on the stack (no `Box<dyn Controller>`: no heap;
/// the size of the largest is what a robot reserves anyway).
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum AnyController {
    /// See [`Kind::Pfc`].
    Pfc(PfcController),
    /// See [`Kind::Cascade`].
    Cascade(CascadeController),
    /// See [`Kind::Lqr`].
    Lqr(LqrController),
    /// See [`Kind::Mpc`].
    Mpc(MpcController),
}

impl AnyController {
    /// The controller of `kind` with default options believing the robot is
    /// `model` (exhaustive: a kind the core adds fails to compile here until
    /// it is listed).
    ///
    /// # Errors
    /// As the controllers' constructors.
    pub fn new(kind: Kind, model: RobotParams) -> Result<Self, CoreError> {
        Ok(match kind {
            Kind::Pfc => Self::Pfc(PfcController::new(model, PfcOptions::default())?),
            Kind::Cascade => {
                Self::Cascade(CascadeController::new(model, CascadeOptions::default())?)
            }
            Kind::Lqr => Self::Lqr(LqrController::new(model, LqrOptions::default())?),
            Kind::Mpc => Self::Mpc(MpcController::new(model, MpcOptions::default())?),
        })
    }

    /// The controller as the trait object.
    pub fn get(&mut self) -> &mut dyn Controller {
        match self {
            Self::Pfc(c) => c,
            Self::Cascade(c) => c,
            Self::Lqr(c) => c,
            Self::Mpc(c) => c,
        }
    }
}

/// What a raw IMU and the encoders give at one tick ([`Command::Imu`]).
#[derive(Clone, Copy, Debug)]
pub struct ImuReading {
    /// The encoders' channels of [`Controller::tick_imu`].
    pub encoders: State,
    /// The IMU's raw sample.
    pub imu: ImuSample,
}

/// The paper's scenario (IV-B) for `ticks` controller ticks: the robot with
/// its 3 kg load, balanced at rest, the controller's model without the load,
/// the trapezoid (50) after a 1 s hold (or [`Command::Samples`]), RK4 at a
/// quarter of the period.
pub struct PaperRun {
    /// What the controller follows (the position error is measured from it).
    pub command: Trajectory,
    /// The real robot.
    pub plant: Plant,
    /// Its state.
    pub x: State,
    /// The controller.
    pub controller: AnyController,
    /// Substeps per tick.
    pub n_sub: usize,
    /// The controller's period (s).
    pub ts: f64,
    /// Ticks done.
    pub k: usize,
    /// Sum of the squared position errors so far (m^2).
    pub sq_err: f64,
    /// With [`Command::Imu`]: what the sensors give for the current state
    /// (read after each advance, outside the tick), and the axle's speed at
    /// the last reading (its change is the acceleration the accelerometer
    /// feels).
    pub reading: Option<ImuReading>,
    last_speed: Option<f64>,
}

impl PaperRun {
    /// Set up the run.
    ///
    /// # Errors
    /// As [`Plant::new`], [`Plant::equilibrium`] and the controllers.
    pub fn new(kind: Kind, command: Command) -> Result<Self, CoreError> {
        let robot = RobotParams::default();
        let model = RobotParams {
            load_mass: 0.0,
            ..robot
        };
        let plant = Plant::new(robot)?;
        let (x, _) = plant.equilibrium(None, FRAC_PI_2)?;
        let imu = command == Command::Imu;
        let command = command.trajectory()?;
        let mut controller = AnyController::new(kind, model)?;
        let c = controller.get();
        c.reset(&command, &x);
        let ts = c.ts();
        let mut run = Self {
            command,
            plant,
            x,
            controller,
            n_sub: 4,
            ts,
            k: 0,
            sq_err: 0.0,
            reading: None,
            last_speed: None,
        };
        if imu {
            run.read_imu();
        }
        Ok(run)
    }

    /// The sensors of [`Command::Imu`] for the current state: the gyro, the
    /// specific force in body axes of an accelerometer on the axle (the
    /// axle's acceleration over the last tick, gravity), and the encoders'
    /// channels (the wheels' travel relative to the body, no pitch).
    fn read_imu(&mut self) {
        let x = self.x;
        let a = match self.last_speed {
            Some(v) => (x[4] - v) / self.ts,
            None => 0.0,
        };
        self.last_speed = Some(x[4]);
        let g = self.plant.params().gravity;
        let r = self.plant.params().wheel_radius;
        let (sp, cp) = twmr_core::math::sin_cos(x[2]);
        let mut encoders = x;
        encoders[0] = x[0] - r * x[2];
        encoders[4] = x[4] - r * x[6];
        encoders[2] = f64::NAN;
        self.reading = Some(ImuReading {
            encoders,
            imu: ImuSample {
                gyro: x[6],
                accel_x: a * cp - g * sp,
                accel_z: a * sp + g * cp,
            },
        });
    }

    /// One tick of the controller (timed or probed by the caller): from the
    /// state, or with [`Command::Imu`] from the encoders and the IMU.
    #[inline(never)]
    pub fn tick(&mut self) -> Torque {
        let t = self.k as f64 * self.ts;
        match &self.reading {
            Some(r) => self.controller.get().tick_imu(t, &r.encoders, &r.imu),
            None => self.controller.get().tick(t, &self.x),
        }
    }

    /// The plant over one period with `tau` held; accumulates the error.
    pub fn advance(&mut self, tau: &Torque) {
        let t = self.k as f64 * self.ts;
        let e = self.x[0] - self.command.sample(t).d;
        self.sq_err += e * e;
        let dt = self.ts / self.n_sub as f64;
        for _ in 0..self.n_sub {
            self.x = self
                .plant
                .step(&self.x, tau, &External::NONE, dt, Integrator::Rk4);
        }
        self.k += 1;
        if self.reading.is_some() {
            self.read_imu();
        }
    }

    /// RMS position error so far (m).
    pub fn rms(&self) -> f64 {
        twmr_core::math::sqrt(self.sq_err / self.k.max(1) as f64)
    }
}

/// The byte painted below the stack pointer by [`stack_high_water`].
const PAINT: u8 = 0xA5;

/// Bytes of stack painted below the caller's frame: more than any tick uses
/// (the MPC's most is about 82 KiB, at a model update); a probe that reaches
/// it is reported as a failure by the binary, not as a figure.
pub const PAINT_BYTES: usize = 128 * 1024;

/// The stack pointer (x86_64 only; elsewhere the address of a local).
#[inline(always)]
fn stack_pointer() -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        let sp: usize;
        // SAFETY: reads the stack pointer into a register; no memory access.
        unsafe { core::arch::asm!("mov {}, rsp", out(reg) sp, options(nomem, nostack)) };
        sp
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let marker = 0u8;
        core::hint::black_box(&marker) as *const u8 as usize
    }
}

#[inline(never)]
fn paint() {
    // A local buffer of the paint: the stack pointer moves below it (so the
    // pages are mapped, even under valgrind) and the bytes are an ordinary
    // object while they are written. It is dead once this returns, and the
    // probed call reuses that stack.
    let mut buf = [PAINT; PAINT_BYTES];
    core::hint::black_box(&mut buf);
}

#[inline(never)]
fn lowest_touched(top: usize) -> usize {
    const WORD: usize = core::mem::size_of::<u64>();
    const PAINT_WORD: u64 = u64::from_ne_bytes([PAINT; WORD]);
    // Eight bytes at a time from an aligned address, then byte by byte: the
    // same first changed byte as a byte-wise scan (the few bytes below the
    // first aligned word are the paint's, unless the probe saturated).
    let mut p = (top - PAINT_BYTES).next_multiple_of(WORD);
    // SAFETY (both loops): stack memory just below the live frames, within
    // the thread's stack (PAINT_BYTES is far below the 8 MiB main-thread
    // stack), written by `paint` and then by the probe; no Rust object lives
    // there now; `p` is aligned for the u64 reads. A host-only measurement.
    while p + WORD <= top && unsafe { core::ptr::read_volatile(p as *const u64) } == PAINT_WORD {
        p += WORD;
    }
    while p < top && unsafe { core::ptr::read_volatile(p as *const u8) } == PAINT {
        p += 1;
    }
    p
}

/// The stack high-water mark of `f` in bytes: paint `PAINT_BYTES` below the
/// current stack pointer (a local buffer of a callee), run `f`, and find the
/// lowest byte it changed. It
/// counts `f`'s frame, every call below it and the call itself (return
/// address); a byte that `f` happened to write with the paint value would be
/// missed, so the figure is exact to within the few bytes of such a frame
/// edge. Host measurement only (it reads below the stack pointer).
#[inline(never)]
pub fn stack_high_water<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let top = stack_pointer();
    paint();
    let r = core::hint::black_box(f());
    (top - lowest_touched(top), r)
}
