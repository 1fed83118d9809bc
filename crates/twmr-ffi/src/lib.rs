//! The C ABI of twmr: the same controller tick that the Python package
//! validates, callable from firmware or any language with a C FFI.
//!
//! The header `include/twmr.h` is generated from this file by cbindgen
//! (`cbindgen.toml` beside it) and committed; CI fails when it is stale.
//!
//! Design:
//! - **No heap.** Controllers and plants live in storage the caller provides
//!   (static, stack or its own allocator): query the size and alignment with
//!   `twmr_controller_size` / `twmr_controller_align` (or use the constants
//!   [`TWMR_CONTROLLER_STORAGE_SIZE`], [`TWMR_STORAGE_ALIGN`], checked at
//!   compile time), then `twmr_controller_init` constructs the object there.
//!   `twmr_controller_drop` ends its life; the storage is the caller's again.
//! - **Errors are codes** ([`TwmrStatus`]), never panics: with `std` every
//!   function catches a panic (`catch_unwind`) and returns
//!   [`TwmrStatus::Panic`] instead (none is known to occur: twmr-core denies
//!   unwrap/expect/panic). Without `std` (firmware, `panic = "abort"`) a
//!   panic cannot be caught: the panic handler below halts the core, for the
//!   watchdog to reset it.
//!   A null pointer or a misaligned or too small storage is refused.
//! - Enumerated options are `uint32_t` fields (a Rust enum read from C memory
//!   with an unknown value would be undefined behaviour); the enums of the
//!   header name the values.
//! - **Thread safety**: no global state. Distinct objects may be used from
//!   different threads at once; one object must not be used from two threads
//!   at once.
#![warn(missing_docs)]
#![cfg_attr(not(feature = "std"), no_std)]

use core::ffi::c_void;
use core::mem::{align_of, size_of};
#[cfg(feature = "std")]
use std::panic::{catch_unwind, AssertUnwindSafe};
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::{fit_knots, validate_samples, Interpolation, Knot, Trajectory};
use twmr_core::control::Controller;
use twmr_core::lqr::{LqrController, LqrOptions, LqrReference};
use twmr_core::monitor::SpeedEstimate;
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::plant::{External, Integrator, Plant, State, Torque};
use twmr_core::shared::SharedOptions;
use twmr_core::{CoreError, RobotParams};

/// What a call returned. `TWMR_STATUS_OK` is 0; every other value is an
/// error and the call changed nothing the caller can see (outputs unwritten).
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TwmrStatus {
    /// Success.
    Ok = 0,
    /// A pointer argument was NULL.
    NullPointer = 1,
    /// The storage is smaller than the object's size.
    StorageTooSmall = 2,
    /// The storage is not aligned to the object's alignment.
    StorageMisaligned = 3,
    /// A robot parameter is out of its physical range (e.g. a mass <= 0).
    InvalidParameter = 4,
    /// An input has a non-finite entry.
    NonFinite = 5,
    /// An option or argument is out of range (unknown kind, ts <= 0, ...).
    InvalidArgument = 6,
    /// No balanced posture exists for the load and arm angle.
    NoEquilibrium = 7,
    /// The PFC design has no gains (e.g. coinciding coincidence points).
    PfcDesign = 8,
    /// A panic was caught at the boundary (a bug in twmr: please report).
    Panic = 9,
    /// Finite inputs gave a non-finite result (a plant step with a torque
    /// far beyond the model's range): the output is left unwritten.
    NonFiniteResult = 10,
}

impl From<CoreError> for TwmrStatus {
    fn from(e: CoreError) -> Self {
        match e {
            CoreError::InvalidParameter { .. } => Self::InvalidParameter,
            CoreError::NonFinite { .. } => Self::NonFinite,
            CoreError::NoEquilibrium { .. } => Self::NoEquilibrium,
            CoreError::NonFiniteResult { .. } => Self::NonFiniteResult,
            CoreError::Pfc(_) => Self::PfcDesign,
            _ => Self::InvalidArgument,
        }
    }
}

/// Run `f`, turning a panic into [`TwmrStatus::Panic`].
#[cfg(feature = "std")]
fn guard(f: impl FnOnce() -> Result<(), TwmrStatus>) -> TwmrStatus {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => TwmrStatus::Ok,
        Ok(Err(e)) => e,
        Err(_) => TwmrStatus::Panic,
    }
}

/// Run `f` (no_std: a panic goes to the panic handler, which halts).
#[cfg(not(feature = "std"))]
fn guard(f: impl FnOnce() -> Result<(), TwmrStatus>) -> TwmrStatus {
    match f() {
        Ok(()) => TwmrStatus::Ok,
        Err(e) => e,
    }
}

/// The no_std build's panic handler: halt (spin) so that the robot's
/// watchdog resets it. twmr-core has no `unwrap`, `expect` or `panic!`
/// (denied by lint), so only a bug (an index out of range) could get here.
#[cfg(all(not(feature = "std"), not(test)))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {
        core::hint::spin_loop();
    }
}

/// A static, NUL-terminated English description of `status` (never NULL).
#[no_mangle]
pub extern "C" fn twmr_status_message(status: i32) -> *const core::ffi::c_char {
    let s: &'static core::ffi::CStr = match status {
        0 => c"ok",
        1 => c"a pointer argument was NULL",
        2 => c"the storage is smaller than the object",
        3 => c"the storage is not aligned for the object",
        4 => c"a robot parameter is out of its physical range",
        5 => c"an input has a non-finite entry",
        6 => c"an option or argument is out of range",
        7 => c"no balanced posture exists for this load and arm angle",
        8 => c"the PFC design has no gains",
        9 => c"a panic was caught at the C boundary (a bug in twmr)",
        _ => c"unknown status code",
    };
    s.as_ptr()
}

// ---------------------------------------------------------------------------
// Robot parameters

/// Physical parameters of the robot (SI units), as in twmr-core's
/// `RobotParams` (the Python `twmr.RobotParams`). Fill it with
/// `twmr_robot_params_default`, then change fields.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwmrRobotParams {
    /// g: gravitational acceleration (m/s^2).
    pub gravity: f64,
    /// R_w: wheel radius (m).
    pub wheel_radius: f64,
    /// L_t: tread, the distance between the wheel contact points (m).
    pub tread: f64,
    /// m_w: mass of each wheel (kg).
    pub wheel_mass: f64,
    /// I_ws: spin inertia of each wheel about its axle (kg m^2).
    pub wheel_spin_inertia: f64,
    /// I_wd: diametral inertia of each wheel about its centre (kg m^2).
    pub wheel_diametral_inertia: f64,
    /// m_b: body mass (kg).
    pub body_mass: f64,
    /// l_p: distance from the wheel axle to the body's centre of gravity (m).
    pub body_com_height: f64,
    /// (I_bx, I_by, I_bz): body principal inertias at its centre of gravity
    /// (kg m^2).
    pub body_inertia: [f64; 3],
    /// L_p: distance from the wheel axle to the arm joint (m).
    pub arm_joint_height: f64,
    /// m_a: arm mass (kg).
    pub arm_mass: f64,
    /// l_a: distance from the arm joint to the arm's centre of gravity (m).
    pub arm_com_length: f64,
    /// (I_ax, I_ay, I_az): arm principal inertias at its centre of gravity
    /// (kg m^2); I_ay is about the joint axis.
    pub arm_inertia: [f64; 3],
    /// m_l: load mass, a point mass on the arm (kg); default 3 kg, the paper
    /// scenario's load.
    pub load_mass: f64,
    /// l_l: distance from the arm joint to the load (m).
    pub load_distance: f64,
    /// n_w: wheel motor gear ratio (-).
    pub wheel_gear_ratio: f64,
    /// n_a: arm motor gear ratio (-).
    pub arm_gear_ratio: f64,
    /// J_mw: rotor inertia of each wheel motor, motor side (kg m^2).
    pub wheel_rotor_inertia: f64,
    /// J_ma: rotor inertia of the arm motor, motor side (kg m^2).
    pub arm_rotor_inertia: f64,
    /// tau_limit: wheel motor torque limit, motor side (N m).
    pub wheel_torque_limit: f64,
    /// tau_a^limit: arm motor torque limit, motor side (N m).
    pub arm_torque_limit: f64,
    /// b_w: viscous friction at each wheel axle (N m s/rad).
    pub wheel_viscous_friction: f64,
    /// c_w: Coulomb friction at each wheel axle (N m).
    pub wheel_coulomb_friction: f64,
    /// b_a: viscous friction at the arm joint (N m s/rad).
    pub arm_viscous_friction: f64,
    /// c_a: Coulomb friction at the arm joint (N m).
    pub arm_coulomb_friction: f64,
    /// omega_c: Coulomb friction is `c tanh(omega / omega_c)` (rad/s).
    pub friction_smoothing_velocity: f64,
}

/// Convert both ways field by field: a field added to `RobotParams` and not
/// here fails to compile (the struct literals are exhaustive).
macro_rules! params_fields {
    ($mac:ident) => {
        $mac!(
            gravity,
            wheel_radius,
            tread,
            wheel_mass,
            wheel_spin_inertia,
            wheel_diametral_inertia,
            body_mass,
            body_com_height,
            body_inertia,
            arm_joint_height,
            arm_mass,
            arm_com_length,
            arm_inertia,
            load_mass,
            load_distance,
            wheel_gear_ratio,
            arm_gear_ratio,
            wheel_rotor_inertia,
            arm_rotor_inertia,
            wheel_torque_limit,
            arm_torque_limit,
            wheel_viscous_friction,
            wheel_coulomb_friction,
            arm_viscous_friction,
            arm_coulomb_friction,
            friction_smoothing_velocity
        )
    };
}

impl From<&TwmrRobotParams> for RobotParams {
    fn from(p: &TwmrRobotParams) -> Self {
        macro_rules! conv { ($($f:ident),*) => { RobotParams { $($f: p.$f),* } } }
        params_fields!(conv)
    }
}

impl From<&RobotParams> for TwmrRobotParams {
    fn from(p: &RobotParams) -> Self {
        macro_rules! conv { ($($f:ident),*) => { TwmrRobotParams { $($f: p.$f),* } } }
        params_fields!(conv)
    }
}

/// Write the reference robot's parameters (with its 3 kg load) to `out`.
///
/// Returns `TWMR_STATUS_NULL_POINTER` if `out` is NULL.
///
/// # Safety
/// `out` is NULL or points to writable memory for one `TwmrRobotParams`.
#[no_mangle]
pub unsafe extern "C" fn twmr_robot_params_default(out: *mut TwmrRobotParams) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a valid pointer.
        let out = unsafe { out.as_mut() }.ok_or(TwmrStatus::NullPointer)?;
        *out = TwmrRobotParams::from(&RobotParams::default());
        Ok(())
    })
}

/// Check every parameter against its physical range.
///
/// Returns `TWMR_STATUS_INVALID_PARAMETER` for the first field out of range.
///
/// # Safety
/// `params` is NULL or points to a readable `TwmrRobotParams`.
#[no_mangle]
pub unsafe extern "C" fn twmr_robot_params_validate(params: *const TwmrRobotParams) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a valid pointer.
        let p = unsafe { params.as_ref() }.ok_or(TwmrStatus::NullPointer)?;
        Ok(RobotParams::from(p).validate()?)
    })
}

// ---------------------------------------------------------------------------
// Commands

/// Values of `TwmrCommand::kind`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TwmrCommandKind {
    /// Stand still at d = 0.
    Hold = 0,
    /// A step to `distance` (m) at `start` (s).
    Step = 1,
    /// The trapezoidal velocity profile of the paper's eq. (50): accelerate
    /// at `accel` (m/s^2) for `t_accel` (s), cruise `t_cruise` (s),
    /// decelerate for `t_accel`, then stand; the motion begins at `start` (s).
    Trapezoid = 2,
    /// Interpolated samples: the `n_knots` knots at `knots`, written by
    /// `twmr_samples_fit` (see `twmr_command_samples`).
    Samples = 3,
}

/// A position command for the controller (the yaw command is zero, except for
/// samples with a yaw profile). Fields a kind does not use are ignored.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwmrCommand {
    /// One of `TwmrCommandKind`.
    pub kind: u32,
    /// Start of the motion (s), >= 0.
    pub start: f64,
    /// Step target (m), for `TWMR_COMMAND_KIND_STEP`.
    pub distance: f64,
    /// Acceleration (m/s^2), for `TWMR_COMMAND_KIND_TRAPEZOID`.
    pub accel: f64,
    /// Duration of the acceleration and of the deceleration (s), >= 0.
    pub t_accel: f64,
    /// Duration of the cruise (s), >= 0.
    pub t_cruise: f64,
    /// The knots of `TWMR_COMMAND_KIND_SAMPLES` (caller storage, written by
    /// `twmr_samples_fit`). A controller reset with this command reads them
    /// at every tick, without copying: they must stay valid and unchanged
    /// until the controller is reset with another command or dropped.
    pub knots: *const TwmrKnot,
    /// Number of knots at `knots` (>= 2).
    pub n_knots: usize,
}

impl TwmrCommand {
    /// # Safety
    /// For `TWMR_COMMAND_KIND_SAMPLES`, `knots` is NULL or points to
    /// `n_knots` readable knots that outlive every use of the trajectory
    /// (the caller's promise, documented on `TwmrCommand::knots`).
    unsafe fn to_core(self) -> Result<Trajectory, TwmrStatus> {
        let t = match self.kind {
            0 => Trajectory::Hold,
            1 => Trajectory::Step {
                start: self.start,
                distance: self.distance,
            },
            2 => Trajectory::Trapezoid {
                start: self.start,
                accel: self.accel,
                t_accel: self.t_accel,
                t_cruise: self.t_cruise,
            },
            // SAFETY: forwarded (the caller's promise on `knots`).
            3 => Trajectory::from_knots(unsafe { knots_of(self.knots, self.n_knots) }?)?,
            _ => return Err(TwmrStatus::InvalidArgument),
        };
        t.validate()?;
        Ok(t)
    }
}

/// The most knots a command may have: their bytes must fit an `isize` (a
/// Rust slice's limit).
const MAX_KNOTS: usize = isize::MAX as usize / size_of::<TwmrKnot>();

/// The caller's knots as twmr-core's (the same `#[repr(C)]` layout).
///
/// # Safety
/// `p` is NULL or points to `n` initialized knots that stay valid and
/// unchanged while the returned slice is used (the contract of
/// `TwmrCommand::knots`: until the controller's next reset or its drop).
unsafe fn knots_of(p: *const TwmrKnot, n: usize) -> Result<&'static [Knot], TwmrStatus> {
    if p.is_null() {
        return Err(TwmrStatus::NullPointer);
    }
    if !p.is_aligned() {
        return Err(TwmrStatus::StorageMisaligned);
    }
    if n > MAX_KNOTS {
        return Err(TwmrStatus::InvalidArgument);
    }
    // SAFETY: non-null, aligned, `n` knots by the caller's promise, and
    // `TwmrKnot` and `Knot` have the same layout (asserted below). The
    // `'static` is the caller's promise on the knots' lifetime.
    Ok(unsafe { core::slice::from_raw_parts(p.cast::<Knot>(), n) })
}

/// One knot of a sampled command: a sample time and the piecewise cubic's
/// coefficients from there to the next sample, for the position and the yaw
/// (72 bytes). Written by `twmr_samples_fit`; read-only to the caller (and
/// read at every tick by the controllers that follow it).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TwmrKnot {
    /// Sample time t_i (s).
    pub t: f64,
    /// Position on [t_i, t_{i+1}]: d = d[0] + d[1] s + d[2] s^2 + d[3] s^3,
    /// s = t - t_i (m, m/s, m/s^2, m/s^3); d[0] is the sample d_i.
    pub d: [f64; 4],
    /// Yaw phi_v on the same segment, likewise (rad, rad/s, ...); zero
    /// without a yaw profile.
    pub phi: [f64; 4],
}

// The layout of twmr-core's `Knot` (`#[repr(C)]`, the same fields in the
// same order; the order is checked by the tests through its accessors).
const _: () = assert!(size_of::<TwmrKnot>() == size_of::<Knot>());
const _: () = assert!(align_of::<TwmrKnot>() == align_of::<Knot>());
const _: () = assert!(size_of::<TwmrKnot>() == 72);

/// Values of the `interpolation` argument of `twmr_samples_fit`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TwmrInterpolation {
    /// Straight lines: d' piecewise constant, d'' zero (no acceleration
    /// feedforward in the pitch command (49)).
    Linear = 0,
    /// Monotone piecewise cubic (PCHIP): no overshoot between samples, d'
    /// continuous, at rest at the first and last sample (the Python
    /// package's default).
    Pchip = 1,
    /// Cubic spline: d'' continuous too (it may overshoot between sparse
    /// samples), at rest at both ends.
    Spline = 2,
}

/// Fit the command through the `n` samples `(t[i], d[i])` (s, m; `t[0] >= 0`,
/// strictly increasing, `n >= 2`) and, if `phi` is not NULL, the yaw profile
/// `phi[i]` (rad), interpolated by `interpolation` (one of
/// `TwmrInterpolation`), into the caller's `knots` (room for `capacity`
/// knots, `capacity >= n`): writes `knots[0..n]`. Then
/// `twmr_command_samples(knots, n, &command)`.
///
/// The same fit as the Python package's `twmr.Samples`, so the controller's
/// torques are bit-identical to `twmr.simulate`'s for the same samples. No
/// allocation; O(n) time, for set-up rather than the control loop.
/// Errors: `TWMR_STATUS_NULL_POINTER`, `TWMR_STATUS_INVALID_ARGUMENT` (too
/// few samples, a non-finite value, times not increasing, an unknown
/// interpolation, `capacity < n`); nothing is written then.
///
/// # Safety
/// `t`, `d` are NULL or point to `n` readable doubles, `phi` is NULL or
/// points to `n` readable doubles; `knots` is NULL or points to `capacity`
/// writable knots, not overlapping the samples.
#[no_mangle]
pub unsafe extern "C" fn twmr_samples_fit(
    t: *const f64,
    d: *const f64,
    phi: *const f64,
    n: usize,
    interpolation: u32,
    knots: *mut TwmrKnot,
    capacity: usize,
) -> TwmrStatus {
    guard(|| {
        if t.is_null() || d.is_null() || knots.is_null() {
            return Err(TwmrStatus::NullPointer);
        }
        let mode = match interpolation {
            0 => Interpolation::Linear,
            1 => Interpolation::Pchip,
            2 => Interpolation::Spline,
            _ => return Err(TwmrStatus::InvalidArgument),
        };
        if n > MAX_KNOTS || capacity < n {
            return Err(TwmrStatus::InvalidArgument);
        }
        if !knots.is_aligned() {
            return Err(TwmrStatus::StorageMisaligned);
        }
        // SAFETY: non-null, `n` doubles each by the caller's promise (n is
        // small enough for a slice: checked against MAX_KNOTS).
        let (t, d) = unsafe {
            (
                core::slice::from_raw_parts(t, n),
                core::slice::from_raw_parts(d, n),
            )
        };
        // SAFETY: likewise, when not NULL.
        let phi = (!phi.is_null()).then(|| unsafe { core::slice::from_raw_parts(phi, n) });
        // Refuse bad samples before writing anything.
        validate_samples(t, d, phi)?;
        let out = knots.cast::<Knot>();
        for i in 0..n {
            // SAFETY: `i < n <= capacity` writable knots; initializes them
            // before the slice below exists (the storage may be
            // uninitialized C memory).
            unsafe { out.add(i).write(Knot::ZERO) };
        }
        // SAFETY: `n` knots, initialized just above, exclusively ours for
        // this call (they do not overlap the samples: the caller's promise).
        let out = unsafe { core::slice::from_raw_parts_mut(out, n) };
        fit_knots(t, d, phi, mode, out)?;
        Ok(())
    })
}

/// Write the command that follows the `n` knots at `knots` (written by
/// `twmr_samples_fit`) to `out`, after checking them (>= 2 knots, finite,
/// times increasing). The controller reset with it reads the knots at every
/// tick: keep them valid and unchanged until it is reset with another command
/// or dropped. Several controllers (on several threads) may follow the same
/// knots: they only read them.
///
/// Errors: `TWMR_STATUS_NULL_POINTER`, `TWMR_STATUS_INVALID_ARGUMENT`.
///
/// # Safety
/// `knots` is NULL or points to `n` readable knots; `out` is NULL or points
/// to writable memory for one `TwmrCommand`.
#[no_mangle]
pub unsafe extern "C" fn twmr_command_samples(
    knots: *const TwmrKnot,
    n: usize,
    out: *mut TwmrCommand,
) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a valid pointer.
        let out = unsafe { out.as_mut() }.ok_or(TwmrStatus::NullPointer)?;
        let command = TwmrCommand {
            kind: TwmrCommandKind::Samples as u32,
            start: 0.0,
            distance: 0.0,
            accel: 0.0,
            t_accel: 0.0,
            t_cruise: 0.0,
            knots,
            n_knots: n,
        };
        // SAFETY: `knots` as the caller promises; the slice is dropped here.
        unsafe { command.to_core() }?;
        *out = command;
        Ok(())
    })
}

/// Write the paper's command (50) starting at `start` (s) to `out`:
/// 1.5 m/s^2 for 5 s, cruise 7.5 m/s for 5 s, decelerate 5 s, stand at 75 m.
///
/// # Safety
/// `out` is NULL or points to writable memory for one `TwmrCommand`.
#[no_mangle]
pub unsafe extern "C" fn twmr_command_paper(start: f64, out: *mut TwmrCommand) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a valid pointer.
        let out = unsafe { out.as_mut() }.ok_or(TwmrStatus::NullPointer)?;
        let Trajectory::Trapezoid {
            start,
            accel,
            t_accel,
            t_cruise,
        } = Trajectory::paper(start)
        else {
            return Err(TwmrStatus::Panic);
        };
        *out = TwmrCommand {
            kind: TwmrCommandKind::Trapezoid as u32,
            start,
            distance: 0.0,
            accel,
            t_accel,
            t_cruise,
            knots: core::ptr::null(),
            n_knots: 0,
        };
        Ok(())
    })
}

// ---------------------------------------------------------------------------
// Controllers

/// Values of `TwmrControllerOptions::kind`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TwmrControllerKind {
    /// The proposed method: SPADO + PFC + torque constraint conditions +
    /// RTOB, with the arm and yaw DOB + PD (the Python `PfcController`).
    Pfc = 0,
    /// The conventional cascade PI/PD (Table II; `CascadeController`).
    Cascade = 1,
    /// Discrete LQR with integral action and SPADO (`LqrController`).
    Lqr = 2,
}

/// Values of `TwmrControllerOptions::preset`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TwmrPreset {
    /// The library's defaults (those of the Python classes).
    Default = 0,
    /// The PFC exactly as printed in the paper (`preset="paper"` in Python);
    /// only for `TWMR_CONTROLLER_KIND_PFC`.
    Paper = 1,
    /// The robust design of each kind, not in the paper: the offset-free
    /// PFC (`PfcController(preset="offset_free")`), the cascade with gains
    /// designed for the model (`CascadeController(preset="tuned")`), the LQR
    /// following the model's stable inversion of the command
    /// (`LqrController(reference="inversion")`).
    Robust = 2,
}

/// How to build a controller. Fill with `twmr_controller_options_default`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwmrControllerOptions {
    /// One of `TwmrControllerKind`.
    pub kind: u32,
    /// One of `TwmrPreset`.
    pub preset: u32,
    /// Sampling period (s), > 0; the default is 0.001 (1 kHz).
    pub ts: f64,
    /// Slip detection and traction control (m/s, > 0; `INFINITY`, the
    /// default, for none): `slip_speed` in Python. 0.3 on a robot whose
    /// position comes from wheel encoders.
    pub slip_speed: f64,
    /// `d'` from the complementary filter of the encoders' speed and the
    /// linearized balance's acceleration (`speed_estimate="fused"` in
    /// Python) instead of as measured (`false`, the default).
    pub fused_speed: bool,
    /// The friction coefficient of a traction bound `|f_d| <= mu N` added to
    /// the force limit (37) (`INFINITY`, the default, for none):
    /// `traction_limit` in Python.
    pub traction_limit: f64,
}

/// Default options: the PFC with the library's defaults at 1 kHz.
///
/// # Safety
/// `out` is NULL or points to writable memory for one
/// `TwmrControllerOptions`.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_options_default(
    out: *mut TwmrControllerOptions,
) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a valid pointer.
        let out = unsafe { out.as_mut() }.ok_or(TwmrStatus::NullPointer)?;
        let shared = PfcOptions::default().shared;
        *out = TwmrControllerOptions {
            kind: TwmrControllerKind::Pfc as u32,
            preset: TwmrPreset::Default as u32,
            ts: shared.ts,
            slip_speed: shared.monitor.slip_speed,
            fused_speed: false,
            traction_limit: shared.traction_limit,
        };
        Ok(())
    })
}

/// One of the controllers, in place (no heap).
#[allow(clippy::large_enum_variant)] // the storage is sized for the largest anyway
enum AnyController {
    Pfc(PfcController),
    Cascade(CascadeController),
    Lqr(LqrController),
}

impl AnyController {
    fn new(model: RobotParams, o: &TwmrControllerOptions) -> Result<Self, TwmrStatus> {
        let ts = o.ts;
        if !(ts.is_finite() && ts > 0.0) {
            return Err(TwmrStatus::InvalidArgument);
        }
        let speed_estimate = if o.fused_speed {
            SpeedEstimate::Fused
        } else {
            SpeedEstimate::Encoders
        };
        // The options every kind shares (the core validates them).
        let shared = |mut s: SharedOptions| {
            s.ts = ts;
            s.monitor.slip_speed = o.slip_speed;
            s.monitor.speed_estimate = speed_estimate;
            s.traction_limit = o.traction_limit;
            s
        };
        const DEFAULT: u32 = TwmrPreset::Default as u32;
        const PAPER: u32 = TwmrPreset::Paper as u32;
        const ROBUST: u32 = TwmrPreset::Robust as u32;
        Ok(match (o.kind, o.preset) {
            (0, DEFAULT | PAPER | ROBUST) => {
                let mut opts = match o.preset {
                    PAPER => PfcOptions::paper(),
                    ROBUST => PfcOptions::offset_free(),
                    _ => PfcOptions::default(),
                };
                opts.shared = shared(opts.shared);
                Self::Pfc(PfcController::new(model, opts)?)
            }
            (1, DEFAULT | ROBUST) => {
                let mut opts = if o.preset == ROBUST {
                    CascadeOptions::tuned()
                } else {
                    CascadeOptions::default()
                };
                opts.shared = shared(opts.shared);
                Self::Cascade(CascadeController::new(model, opts)?)
            }
            (2, DEFAULT | ROBUST) => {
                let mut opts = LqrOptions::default();
                if o.preset == ROBUST {
                    opts.reference = LqrReference::Inversion;
                }
                opts.shared = shared(opts.shared);
                Self::Lqr(LqrController::new(model, opts)?)
            }
            _ => return Err(TwmrStatus::InvalidArgument),
        })
    }

    fn get(&mut self) -> &mut dyn Controller {
        match self {
            Self::Pfc(c) => c,
            Self::Cascade(c) => c,
            Self::Lqr(c) => c,
        }
    }

    fn get_ref(&self) -> &dyn Controller {
        match self {
            Self::Pfc(c) => c,
            Self::Cascade(c) => c,
            Self::Lqr(c) => c,
        }
    }
}

/// A controller (opaque), constructed by `twmr_controller_init` in storage
/// the caller owns.
pub struct TwmrController {
    inner: AnyController,
}

/// Alignment (bytes) that suffices for every twmr object's storage; e.g. a
/// union with a `double` in C99, `_Alignas(8)` in C11.
pub const TWMR_STORAGE_ALIGN: usize = 8;
/// Bytes that suffice for any controller's storage (the 4 KiB budget of a
/// controller's state; checked at compile time). `twmr_controller_size`
/// gives the exact figure.
pub const TWMR_CONTROLLER_STORAGE_SIZE: usize = 4096;
/// Bytes that suffice for a plant's storage (checked at compile time).
pub const TWMR_PLANT_STORAGE_SIZE: usize = 512;
/// The arm held horizontal (rad): pi/2, the paper's posture (a literal so
/// that cbindgen can write it; equal to `FRAC_PI_2`, checked below).
#[allow(clippy::approx_constant)]
pub const TWMR_ARM_HORIZONTAL: f64 = 1.570_796_326_794_896_6;

const _: () = assert!(TWMR_ARM_HORIZONTAL == core::f64::consts::FRAC_PI_2);

const _: () = assert!(size_of::<TwmrController>() <= TWMR_CONTROLLER_STORAGE_SIZE);
const _: () = assert!(align_of::<TwmrController>() <= TWMR_STORAGE_ALIGN);
const _: () = assert!(size_of::<TwmrPlant>() <= TWMR_PLANT_STORAGE_SIZE);
const _: () = assert!(align_of::<TwmrPlant>() <= TWMR_STORAGE_ALIGN);

/// Size in bytes of a controller's storage (any kind).
#[no_mangle]
pub extern "C" fn twmr_controller_size() -> usize {
    size_of::<TwmrController>()
}

/// Alignment in bytes of a controller's storage.
#[no_mangle]
pub extern "C" fn twmr_controller_align() -> usize {
    align_of::<TwmrController>()
}

/// Check caller storage for a `T` and return it typed.
fn checked_storage<T>(p: *mut c_void, size: usize) -> Result<*mut T, TwmrStatus> {
    if p.is_null() {
        return Err(TwmrStatus::NullPointer);
    }
    if size < size_of::<T>() {
        return Err(TwmrStatus::StorageTooSmall);
    }
    let p = p.cast::<T>();
    if !p.is_aligned() {
        return Err(TwmrStatus::StorageMisaligned);
    }
    Ok(p)
}

/// Construct a controller in `storage` (`storage_size` bytes, aligned to
/// `twmr_controller_align()`) that believes the robot is `model` (usually
/// without the load: the observers find it), and write its handle (the
/// storage's address) to `out`. Then call `twmr_controller_reset`.
///
/// Computes the gains (a few microseconds); not for the control loop.
/// Errors: `TWMR_STATUS_NULL_POINTER`, `TWMR_STATUS_STORAGE_TOO_SMALL`,
/// `TWMR_STATUS_STORAGE_MISALIGNED`, `TWMR_STATUS_INVALID_PARAMETER` (model),
/// `TWMR_STATUS_INVALID_ARGUMENT` (options), `TWMR_STATUS_PFC_DESIGN`.
///
/// # Safety
/// `storage` is NULL or points to `storage_size` writable bytes not in use by
/// another live object; `model`, `options`, `out` are NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_init(
    storage: *mut c_void,
    storage_size: usize,
    model: *const TwmrRobotParams,
    options: *const TwmrControllerOptions,
    out: *mut *mut TwmrController,
) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or valid pointers.
        let (model, options, out) = unsafe { (model.as_ref(), options.as_ref(), out.as_mut()) };
        let (Some(model), Some(options), Some(out)) = (model, options, out) else {
            return Err(TwmrStatus::NullPointer);
        };
        let dst = checked_storage::<TwmrController>(storage, storage_size)?;
        let inner = AnyController::new(RobotParams::from(model), options)?;
        // SAFETY: `dst` is non-null, large enough and aligned (checked).
        unsafe { dst.write(TwmrController { inner }) };
        *out = dst;
        Ok(())
    })
}

/// Start a run: forget all internal state and follow `command` from the
/// robot's `initial` state (8 doubles, see the header's preamble). A
/// `TWMR_COMMAND_KIND_SAMPLES` command's knots are not copied: they must stay
/// valid and unchanged until the next reset or `twmr_controller_drop`.
///
/// Errors: `TWMR_STATUS_NULL_POINTER`, `TWMR_STATUS_INVALID_ARGUMENT` (an
/// invalid command), `TWMR_STATUS_NON_FINITE` (initial state); the
/// controller is unchanged then.
///
/// # Safety
/// `controller` is NULL or a live handle; `command` is NULL or valid (for
/// samples: `knots` NULL or `n_knots` readable knots, kept as said above);
/// `initial` is NULL or points to 8 readable doubles.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_reset(
    controller: *mut TwmrController,
    command: *const TwmrCommand,
    initial: *const f64,
) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or valid pointers.
        let (c, cmd) = unsafe { (controller.as_mut(), command.as_ref()) };
        let (Some(c), Some(cmd)) = (c, cmd) else {
            return Err(TwmrStatus::NullPointer);
        };
        // SAFETY: as above, 8 doubles.
        let x = unsafe { read_state(initial) }?;
        twmr_core::error::check_finite("initial", x.as_slice())?;
        // SAFETY: for samples, the knots as the caller promises (see
        // `TwmrCommand::knots`).
        let traj = unsafe { cmd.to_core() }?;
        c.inner.get().reset(&traj, &x);
        Ok(())
    })
}

/// # Safety
/// `p` is NULL or points to `N` readable doubles.
unsafe fn read<const N: usize>(p: *const f64) -> Result<[f64; N], TwmrStatus> {
    if p.is_null() {
        return Err(TwmrStatus::NullPointer);
    }
    // SAFETY: non-null, and the caller promises N doubles; no alignment
    // assumption beyond a double's, which C guarantees for `double*`.
    Ok(unsafe { p.cast::<[f64; N]>().read_unaligned() })
}

/// # Safety
/// As [`read`] with 8 doubles.
unsafe fn read_state(p: *const f64) -> Result<State, TwmrStatus> {
    // SAFETY: forwarded.
    Ok(State::from(unsafe { read::<8>(p) }?))
}

/// # Safety
/// `p` is NULL or points to `N` writable doubles.
unsafe fn write<const N: usize>(p: *mut f64, v: [f64; N]) -> Result<(), TwmrStatus> {
    if p.is_null() {
        return Err(TwmrStatus::NullPointer);
    }
    // SAFETY: non-null, N writable doubles by the caller's promise.
    unsafe { p.cast::<[f64; N]>().write_unaligned(v) };
    Ok(())
}

/// One tick at time `t` (s; the k-th tick is at `k * ts`) from the
/// `measured` state (8 doubles): writes the motor torques to `tau_out`
/// (3 doubles, N m, motor side), within the robot model's torque limits and
/// finite in every case. A non-finite measurement is not an error: the tick
/// outputs the fallback torque and latches `bad_measurement` (see
/// `twmr_controller_status`).
///
/// Real-time safe: no allocation, no lock, no system call; bounded time
/// (about 1,300 instructions for the default PFC on x86_64; a tick that
/// recomputes the gains after a load update about 6,700).
/// Errors: only `TWMR_STATUS_NULL_POINTER` (and `TWMR_STATUS_PANIC`, with
/// zero torques written, if twmr has a bug).
///
/// # Safety
/// `controller` is NULL or a live handle; `measured` is NULL or points to 8
/// readable doubles; `tau_out` is NULL or points to 3 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_tick(
    controller: *mut TwmrController,
    t: f64,
    measured: *const f64,
    tau_out: *mut f64,
) -> TwmrStatus {
    if controller.is_null() || measured.is_null() || tau_out.is_null() {
        return TwmrStatus::NullPointer;
    }
    let status = guard(|| {
        // SAFETY: non-null (checked), live by the caller's promise.
        let c = unsafe { &mut *controller };
        // SAFETY: 8 readable doubles.
        let x = unsafe { read_state(measured) }?;
        let tau: Torque = c.inner.get().tick(t, &x);
        // SAFETY: 3 writable doubles.
        unsafe { write::<3>(tau_out, [tau[0], tau[1], tau[2]]) }
    });
    if status == TwmrStatus::Panic {
        // SAFETY: non-null, 3 writable doubles.
        let _ = unsafe { write::<3>(tau_out, [0.0; 3]) };
    }
    status
}

/// Latched faults of a controller (cleared by `twmr_controller_reset`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TwmrControllerStatus {
    /// A measurement (or the tick time) had a non-finite entry.
    pub bad_measurement: bool,
    /// An internal computation became non-finite; the fallback torque was
    /// output.
    pub numerical_fault: bool,
    /// A model update (new gains) failed; the previous gains were kept.
    pub model_update_failed: bool,
    /// A tick came before the first `twmr_controller_reset` (zero torque).
    pub not_reset: bool,
    /// Every measured channel repeated for 10 ticks (a frozen sensor path).
    pub frozen: bool,
    /// The pitch and its rate repeated while the encoders changed.
    pub imu_stale: bool,
    /// The encoders repeated with zero rates while the body rotated (their
    /// `d` and `d'` were then dead-reckoned).
    pub encoders_stale: bool,
    /// A wheel slipped (with slip detection on).
    pub wheel_slip: bool,
}

/// Write the controller's latched faults to `out`.
///
/// # Safety
/// `controller` is NULL or a live handle; `out` is NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_status(
    controller: *const TwmrController,
    out: *mut TwmrControllerStatus,
) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or valid pointers.
        let (Some(c), Some(out)) = (unsafe { controller.as_ref() }, unsafe { out.as_mut() }) else {
            return Err(TwmrStatus::NullPointer);
        };
        let s = c.inner.get_ref().status();
        *out = TwmrControllerStatus {
            bad_measurement: s.bad_measurement,
            numerical_fault: s.numerical_fault,
            model_update_failed: s.model_update_failed,
            not_reset: s.not_reset,
            frozen: s.frozen,
            imu_stale: s.imu_stale,
            encoders_stale: s.encoders_stale,
            wheel_slip: s.wheel_slip,
        };
        Ok(())
    })
}

/// Internal signals of the last tick (NaN where a controller has none).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwmrTickInfo {
    /// d^cmd (m).
    pub d_cmd: f64,
    /// theta_p^cmd, eq. (49) (rad).
    pub theta_p_cmd: f64,
    /// f_d applied, eq. (11) (N).
    pub f_d: f64,
    /// u_pfc before the constraint conditions (rad/s^2).
    pub u_pfc: f64,
    /// u~_pfc after them (rad/s^2).
    pub u_limited: f64,
    /// SPADO's disturbance estimate, eq. (17) (N m).
    pub tau_s: f64,
    /// a1 of the model this tick (N m).
    pub a1: f64,
    /// b1 of the model this tick (N m).
    pub b1: f64,
    /// The load mass the controller believes (kg).
    pub load_mass: f64,
}

/// Write the internal signals of the last tick to `out`.
///
/// # Safety
/// `controller` is NULL or a live handle; `out` is NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_info(
    controller: *const TwmrController,
    out: *mut TwmrTickInfo,
) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or valid pointers.
        let (Some(c), Some(out)) = (unsafe { controller.as_ref() }, unsafe { out.as_mut() }) else {
            return Err(TwmrStatus::NullPointer);
        };
        let i = c.inner.get_ref().info();
        *out = TwmrTickInfo {
            d_cmd: i.d_cmd,
            theta_p_cmd: i.theta_p_cmd,
            f_d: i.f_d,
            u_pfc: i.u_pfc,
            u_limited: i.u_limited,
            tau_s: i.tau_s,
            a1: i.a1,
            b1: i.b1,
            load_mass: i.load_mass,
        };
        Ok(())
    })
}

/// The controller's sampling period (s), or NaN for a NULL handle.
///
/// # Safety
/// `controller` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_ts(controller: *const TwmrController) -> f64 {
    // SAFETY: the caller passes NULL or a valid pointer.
    match unsafe { controller.as_ref() } {
        Some(c) => c.inner.get_ref().ts(),
        None => f64::NAN,
    }
}

/// End the controller's life (its storage is the caller's again). NULL is
/// accepted and ignored. The handle must not be used afterwards.
///
/// # Safety
/// `controller` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_drop(controller: *mut TwmrController) {
    if !controller.is_null() {
        // SAFETY: a live handle, constructed by `twmr_controller_init`.
        let _ = guard(|| {
            unsafe { core::ptr::drop_in_place(controller) };
            Ok(())
        });
    }
}

// ---------------------------------------------------------------------------
// Plant

/// Values of the integrator argument of `twmr_plant_step`.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TwmrIntegrator {
    /// Classical fourth-order Runge-Kutta (the simulator's default).
    Rk4 = 0,
    /// Semi-implicit (symplectic) Euler.
    SemiImplicitEuler = 1,
}

/// The full nonlinear model of the robot, eq. (5)-(10) (opaque), in storage
/// the caller owns: for simulation, tests and model-based monitoring.
pub struct TwmrPlant {
    inner: Plant,
}

/// Size in bytes of a plant's storage.
#[no_mangle]
pub extern "C" fn twmr_plant_size() -> usize {
    size_of::<TwmrPlant>()
}

/// Alignment in bytes of a plant's storage.
#[no_mangle]
pub extern "C" fn twmr_plant_align() -> usize {
    align_of::<TwmrPlant>()
}

/// Construct the plant of robot `params` (its load included) in `storage`
/// and write its handle to `out`.
///
/// Errors: `TWMR_STATUS_NULL_POINTER`, `TWMR_STATUS_STORAGE_TOO_SMALL`,
/// `TWMR_STATUS_STORAGE_MISALIGNED`, `TWMR_STATUS_INVALID_PARAMETER`.
///
/// # Safety
/// As `twmr_controller_init`.
#[no_mangle]
pub unsafe extern "C" fn twmr_plant_init(
    storage: *mut c_void,
    storage_size: usize,
    params: *const TwmrRobotParams,
    out: *mut *mut TwmrPlant,
) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or valid pointers.
        let (Some(params), Some(out)) = (unsafe { params.as_ref() }, unsafe { out.as_mut() })
        else {
            return Err(TwmrStatus::NullPointer);
        };
        let dst = checked_storage::<TwmrPlant>(storage, storage_size)?;
        let inner = Plant::new(RobotParams::from(params))?;
        // SAFETY: `dst` is non-null, large enough and aligned (checked).
        unsafe { dst.write(TwmrPlant { inner }) };
        *out = dst;
        Ok(())
    })
}

/// Change the plant's load mass (kg, >= 0), e.g. a load grabbed.
///
/// # Safety
/// `plant` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn twmr_plant_set_load_mass(
    plant: *mut TwmrPlant,
    load_mass: f64,
) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a valid pointer.
        let p = unsafe { plant.as_mut() }.ok_or(TwmrStatus::NullPointer)?;
        Ok(p.inner.set_load_mass(load_mass)?)
    })
}

/// The balanced posture at rest with the arm at absolute angle `arm_angle`
/// (rad; `TWMR_ARM_HORIZONTAL` for the paper's) for the plant's load: writes
/// the state (8 doubles) to `state_out` and the motor torques that hold it
/// (3 doubles, N m) to `tau_out`.
///
/// Errors: `TWMR_STATUS_NO_EQUILIBRIUM` if the load's moment exceeds what
/// leaning can cancel, `TWMR_STATUS_NON_FINITE`, `TWMR_STATUS_NULL_POINTER`.
///
/// # Safety
/// `plant` is NULL or a live handle; `state_out` is NULL or 8 writable
/// doubles; `tau_out` is NULL or 3 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn twmr_plant_equilibrium(
    plant: *const TwmrPlant,
    arm_angle: f64,
    state_out: *mut f64,
    tau_out: *mut f64,
) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a valid pointer.
        let p = unsafe { plant.as_ref() }.ok_or(TwmrStatus::NullPointer)?;
        if state_out.is_null() || tau_out.is_null() {
            return Err(TwmrStatus::NullPointer);
        }
        let (x, tau) = p.inner.equilibrium(None, arm_angle)?;
        let mut xs = [0.0; 8];
        xs.copy_from_slice(x.as_slice());
        // SAFETY: non-null (checked), sizes by the caller's promise.
        unsafe {
            write::<8>(state_out, xs)?;
            write::<3>(tau_out, [tau[0], tau[1], tau[2]])
        }
    })
}

/// One fixed step of length `dt` (s, > 0) of the plant from `state` (8
/// doubles) with the motor torques `tau` (3 doubles, N m, held) and a
/// horizontal push `push_force` (N) on the body at `push_height` (m along the
/// body axis from the axle), by `integrator` (one of `TwmrIntegrator`).
/// Writes the new state to `state_out` (which may be `state`).
///
/// The same arithmetic as the Rust simulator's substep, so a loop of these
/// reproduces `twmr.simulate` bit for bit.
/// Errors: `TWMR_STATUS_NON_FINITE` (state, torque, push),
/// `TWMR_STATUS_NON_FINITE_RESULT` (finite inputs the model cannot integrate,
/// e.g. a torque of 1e308 N m: `state_out` is left as it was),
/// `TWMR_STATUS_INVALID_ARGUMENT` (dt, integrator), `TWMR_STATUS_NULL_POINTER`.
///
/// # Safety
/// `plant` is NULL or a live handle; `state`, `state_out` are NULL or 8
/// doubles; `tau` is NULL or 3 readable doubles.
#[no_mangle]
pub unsafe extern "C" fn twmr_plant_step(
    plant: *const TwmrPlant,
    state: *const f64,
    tau: *const f64,
    push_force: f64,
    push_height: f64,
    dt: f64,
    integrator: u32,
    state_out: *mut f64,
) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a valid pointer.
        let p = unsafe { plant.as_ref() }.ok_or(TwmrStatus::NullPointer)?;
        // SAFETY: sizes by the caller's promise; NULL is refused.
        let (x, u) = unsafe { (read_state(state)?, read::<3>(tau)?) };
        if state_out.is_null() {
            return Err(TwmrStatus::NullPointer);
        }
        let method = match integrator {
            0 => Integrator::Rk4,
            1 => Integrator::SemiImplicitEuler,
            _ => return Err(TwmrStatus::InvalidArgument),
        };
        let ext = External {
            push_force,
            push_height,
        };
        let tau = Torque::from(u);
        twmr_core::plant::check_step(x.as_slice(), &tau, &ext, dt)?;
        let xn = p.inner.step(&x, &tau, &ext, dt, method);
        twmr_core::plant::check_result(xn.as_slice())?;
        let mut out = [0.0; 8];
        out.copy_from_slice(xn.as_slice());
        // SAFETY: non-null (checked), 8 writable doubles.
        unsafe { write::<8>(state_out, out) }
    })
}

/// End the plant's life. NULL is accepted and ignored.
///
/// # Safety
/// `plant` is NULL or a live handle.
#[no_mangle]
pub unsafe extern "C" fn twmr_plant_drop(plant: *mut TwmrPlant) {
    if !plant.is_null() {
        // SAFETY: a live handle, constructed by `twmr_plant_init`.
        let _ = guard(|| {
            unsafe { core::ptr::drop_in_place(plant) };
            Ok(())
        });
    }
}
