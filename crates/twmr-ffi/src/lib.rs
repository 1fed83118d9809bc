//! The C ABI of twmr: the same controller tick that the Python package
//! validates, callable from firmware or any language with a C FFI.
//!
//! The header `include/twmr.h` is generated from this file by cbindgen
//! (`cbindgen.toml` beside it) and committed; CI fails when it is stale.
//!
//! Design:
//! - **No heap.** Controllers and plants live in storage the caller provides
//!   (static, stack or its own allocator): query the size and alignment with
//!   `twmr_controller_size_for(kind)` (a kind's own: 4,784 bytes for the
//!   PFC on x86_64) or `twmr_controller_size` (any kind's, the MPC's) and
//!   `twmr_controller_align` (or use the constants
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
//! - **Controllers by name, options by name**, from twmr-core's tables
//!   ([`twmr_core::options`]): `twmr_controller_init` takes a kind's name
//!   (`"pfc"`, `"cascade"`, `"lqr"`, `"mpc"`; [`ControllerKind`]) and builds
//!   it with its defaults (Python's); `twmr_controller_set_option` and its
//!   siblings for flags, counts, names and pairs set one option by its
//!   Python name (`preset` included) and rebuild the controller from the
//!   model and the options it keeps (one construction per option set, in
//!   its own storage: no heap, and nothing of it in the tick). No option
//!   name, default or preset is written here.
//! - Enumerated arguments of plain functions are `uint32_t` (a Rust enum
//!   read from C memory with an unknown value would be undefined
//!   behaviour); the enums of the header name the values.
//! - **Thread safety**: no global state. Distinct objects may be used from
//!   different threads at once; one object must not be used from two threads
//!   at once.
#![warn(missing_docs)]
#![cfg_attr(not(feature = "std"), no_std)]

use core::ffi::c_void;
use core::mem::{align_of, size_of};
#[cfg(feature = "std")]
use std::panic::{catch_unwind, AssertUnwindSafe};
use twmr_core::attitude::ImuSample;
use twmr_core::cascade::CascadeController;
use twmr_core::command::{fit_knots, validate_samples, Interpolation, Knot, Trajectory};
use twmr_core::control::{Controller, Status, TickInfo};
use twmr_core::lqr::LqrController;
use twmr_core::mpc::{MpcController, MpcSolver};
use twmr_core::options::{Configured, ControllerKind, Named, OptionKind, OptionValue, Options};
use twmr_core::pfc::PfcController;
use twmr_core::plant::{External, Integrator, Plant, State, Torque};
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
    /// An option or argument is out of range (ts <= 0, a name a named option
    /// does not accept, an unknown command kind, ...).
    InvalidArgument = 6,
    /// No balanced posture exists for the load and arm angle.
    NoEquilibrium = 7,
    /// The PFC design has no gains (e.g. coinciding coincidence points).
    PfcDesign = 8,
    /// A panic was caught at the boundary (a bug in twmr: please report).
    Panic = 9,
    /// No controller kind, or no option of the controller's kind, has this
    /// name.
    UnknownName = 10,
    /// The option takes another kind of value (a number, a flag, a count, a
    /// name or a pair: use its setter).
    WrongValueKind = 11,
    /// The option applies only with another option's value (e.g.
    /// `load_update_period` needs `load_estimation` = `"continuous"`).
    OptionNeeds = 12,
    /// Finite inputs gave a non-finite result (a plant step with a torque
    /// far beyond the model's range): the output is left unwritten.
    NonFiniteResult = 13,
}

impl From<CoreError> for TwmrStatus {
    fn from(e: CoreError) -> Self {
        match e {
            CoreError::InvalidParameter { .. } => Self::InvalidParameter,
            CoreError::NonFinite { .. } => Self::NonFinite,
            CoreError::NoEquilibrium { .. } => Self::NoEquilibrium,
            CoreError::NonFiniteResult { .. } => Self::NonFiniteResult,
            CoreError::Pfc(_) => Self::PfcDesign,
            CoreError::OptionNeeds { .. } => Self::OptionNeeds,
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
        10 => c"no controller kind or option has this name",
        11 => c"the option takes another kind of value",
        12 => c"the option applies only with another option's value",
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

/// The one registration of each controller kind of the core
/// ([`ControllerKind`]) with its core type: its options, and how the ABI
/// builds, reaches and drops the controller in the caller's storage. A kind the core adds does not
/// build until it is listed here (the matches on [`ControllerKind`] are
/// exhaustive); its name, options and presets then come from the core.
macro_rules! kinds {
    ($($kind:ident => $ty:ty),+ $(,)?) => {
        /// The options of one of the controllers (its kind is the variant).
        #[derive(Clone, Copy)]
        #[allow(clippy::large_enum_variant)]
        enum AnyOptions {
            $($kind(<$ty as Configured>::Options),)+
        }

        /// The largest controller's size, and the largest alignment.
        const LARGEST: usize = {
            let mut m = 0;
            $(if size_of::<$ty>() > m { m = size_of::<$ty>(); })+
            m
        };
        const CONTROLLER_ALIGN: usize = {
            let mut m = align_of::<Head>();
            $(if align_of::<$ty>() > m { m = align_of::<$ty>(); })+
            m
        };

        impl AnyOptions {
            /// The defaults of `kind` (those of the Python classes).
            fn defaults(kind: ControllerKind) -> Self {
                match kind {
                    $(ControllerKind::$kind => Self::$kind(Default::default()),)+
                }
            }

            /// Set the option `name` to `value` (see [`set_option`]).
            fn set(&mut self, name: &str, value: OptionValue<'_>) -> Result<(), TwmrStatus> {
                match self {
                    $(Self::$kind(o) => set_option(o, name, value),)+
                }
            }

            /// The kind of value the option `name` takes.
            fn kind_of(&self, name: &str) -> Result<TwmrOptionKind, TwmrStatus> {
                match self {
                    $(Self::$kind(_) => option_kind::<<$ty as Configured>::Options>(name),)+
                }
            }

            /// Bytes of the storage of a controller of this kind: the head
            /// and the controller after it.
            fn storage_size(&self) -> usize {
                match self {
                    $(Self::$kind(_) => BODY + size_of::<$ty>(),)+
                }
            }

            /// Construct the controller believing `model` with these options
            /// at `body` (nothing is written on an error).
            ///
            /// # Safety
            /// `body` is aligned and writable for this kind's controller,
            /// and holds no live controller (it is overwritten, not dropped).
            unsafe fn build_at(&self, model: RobotParams, body: *mut u8) -> Result<(), TwmrStatus> {
                match self {
                    $(Self::$kind(o) => {
                        let c = <$ty as Configured>::configure(model, *o)?;
                        // SAFETY: as the caller promises.
                        unsafe { body.cast::<$ty>().write(c) };
                        Ok(())
                    })+
                }
            }

            /// Replace the controller at `body`, of this kind, by one built
            /// with these options; on an error the old one stays.
            ///
            /// # Safety
            /// `body` holds a live controller of this kind.
            unsafe fn rebuild_at(&self, model: RobotParams, body: *mut u8) -> Result<(), TwmrStatus> {
                match self {
                    $(Self::$kind(o) => {
                        let c = <$ty as Configured>::configure(model, *o)?;
                        let body = body.cast::<$ty>();
                        // SAFETY: a live controller of this kind (the
                        // caller's promise), dropped and then overwritten.
                        unsafe {
                            core::ptr::drop_in_place(body);
                            body.write(c);
                        }
                        Ok(())
                    })+
                }
            }

            /// The controller of this kind at `body`.
            ///
            /// # Safety
            /// `body` holds a live controller of this kind, not otherwise
            /// borrowed for `'a`.
            unsafe fn get<'a>(&self, body: *mut u8) -> &'a mut dyn Controller {
                match self {
                    // SAFETY: as the caller promises.
                    $(Self::$kind(_) => unsafe { &mut *body.cast::<$ty>() },)+
                }
            }

            /// End the life of the controller of this kind at `body`.
            ///
            /// # Safety
            /// `body` holds a live controller of this kind; it is not used
            /// afterwards.
            unsafe fn drop_at(&self, body: *mut u8) {
                match self {
                    // SAFETY: as the caller promises.
                    $(Self::$kind(_) => unsafe { core::ptr::drop_in_place(body.cast::<$ty>()) },)+
                }
            }
        }
    };
}

kinds!(
    Pfc => PfcController,
    Cascade => CascadeController,
    Lqr => LqrController,
    Mpc => MpcController,
);

/// Set the option `name` of `o` to `value`, from the core's table
/// ([`Options::OPTIONS`]).
///
/// Errors: [`TwmrStatus::UnknownName`] (no such option for this kind),
/// [`TwmrStatus::WrongValueKind`] (it takes another kind of value),
/// [`TwmrStatus::OptionNeeds`] (it applies only with another option's
/// value), [`TwmrStatus::InvalidArgument`] (an unknown name for a named
/// option, a count too large for its field); `o` is unchanged then.
fn set_option<O: Options>(o: &mut O, name: &str, value: OptionValue<'_>) -> Result<(), TwmrStatus> {
    let info = O::option(name).map_err(|_| TwmrStatus::UnknownName)?;
    let same_kind = matches!(
        (info.kind, value),
        (OptionKind::Number, OptionValue::Number(_))
            | (OptionKind::Flag, OptionValue::Flag(_))
            | (OptionKind::Count { .. }, OptionValue::Count(_))
            | (OptionKind::Name { .. }, OptionValue::Name(_))
            | (OptionKind::Pair, OptionValue::Pair(_))
    );
    if !same_kind {
        return Err(TwmrStatus::WrongValueKind);
    }
    let mut changed = *o;
    info.set(&mut changed, value).map_err(|e| match e {
        CoreError::OptionNeeds { .. } => TwmrStatus::OptionNeeds,
        _ => TwmrStatus::InvalidArgument,
    })?;
    *o = changed;
    Ok(())
}

/// Values of the kind `twmr_controller_option_kind` writes: which setter an
/// option takes.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TwmrOptionKind {
    /// A real number: `twmr_controller_set_option`.
    Number = 0,
    /// `true` or `false`: `twmr_controller_set_option_flag`.
    Flag = 1,
    /// A whole number >= 0: `twmr_controller_set_option_count`.
    Count = 2,
    /// One of a list of names: `twmr_controller_set_option_name`.
    Name = 3,
    /// Two numbers: `twmr_controller_set_option_pair`.
    Pair = 4,
}

/// The kind of value the option `name` of `O` takes (the core's table).
fn option_kind<O: Options>(name: &str) -> Result<TwmrOptionKind, TwmrStatus> {
    let info = O::option(name).map_err(|_| TwmrStatus::UnknownName)?;
    Ok(match info.kind {
        OptionKind::Number => TwmrOptionKind::Number,
        OptionKind::Flag => TwmrOptionKind::Flag,
        OptionKind::Count { .. } => TwmrOptionKind::Count,
        OptionKind::Name { .. } => TwmrOptionKind::Name,
        OptionKind::Pair => TwmrOptionKind::Pair,
    })
}

impl AnyOptions {
    /// Refuse what would allocate: the MPC's Clarabel solver (a `std`
    /// option of the core) builds its solver on the heap at every solve.
    fn check_no_heap(&self) -> Result<(), TwmrStatus> {
        match self {
            Self::Mpc(o) if !matches!(o.solver, MpcSolver::ActiveSet) => {
                Err(TwmrStatus::InvalidArgument)
            }
            _ => Ok(()),
        }
    }
}

/// Longest controller kind name, with its NUL, that [`KIND_NAMES`] holds.
const KIND_NAME_CAPACITY: usize = 16;
const KIND_COUNT: usize = <ControllerKind as Named>::ALL.len();

/// The core's kind names ([`ControllerKind::ALL`]) as NUL-terminated C
/// strings, written at compile time.
static KIND_NAMES: [[u8; KIND_NAME_CAPACITY]; KIND_COUNT] = {
    let mut table = [[0u8; KIND_NAME_CAPACITY]; KIND_COUNT];
    let mut i = 0;
    while i < KIND_COUNT {
        let name = <ControllerKind as Named>::ALL[i].name().as_bytes();
        assert!(
            name.len() < KIND_NAME_CAPACITY,
            "a kind name too long for KIND_NAMES"
        );
        let mut j = 0;
        while j < name.len() {
            table[i][j] = name[j];
            j += 1;
        }
        i += 1;
    }
    table
};

/// The name of the `index`-th controller kind (`"pfc"`, `"cascade"`,
/// `"lqr"`, `"mpc"`: the names `twmr_controller_init` takes, Python's and
/// the configuration files'), a static NUL-terminated string; NULL past the
/// last kind, so that `for (i = 0; twmr_controller_kind_name(i); ++i)` visits
/// every kind this library has.
#[no_mangle]
pub extern "C" fn twmr_controller_kind_name(index: usize) -> *const core::ffi::c_char {
    match KIND_NAMES.get(index) {
        Some(name) => name.as_ptr().cast(),
        None => core::ptr::null(),
    }
}

/// A controller (opaque), constructed by `twmr_controller_init` in storage
/// the caller owns. The storage holds a head, the model and the options the
/// controller was built from (so that setting an option rebuilds it), and
/// after it the controller of its kind: a kind's storage is
/// `twmr_controller_size_for(kind)` bytes, the largest's
/// `twmr_controller_size()`.
pub struct TwmrController {
    head: Head,
}

/// The start of a controller's storage.
struct Head {
    model: RobotParams,
    options: AnyOptions,
}

/// Where the controller starts in its storage (bytes).
const BODY: usize = size_of::<Head>().next_multiple_of(TWMR_STORAGE_ALIGN);

/// The head and the controller of a live handle.
///
/// # Safety
/// `h` is a live handle (non-null); the references live no longer than the
/// call, and no other reference to the storage exists meanwhile.
unsafe fn parts<'a>(h: *mut TwmrController) -> (&'a mut Head, *mut u8) {
    // SAFETY: the head at the storage's start (the caller's promise); the
    // controller `BODY` bytes further, within the storage, from the
    // handle's own pointer (not from the head's reference).
    unsafe { (&mut (*h).head, h.cast::<u8>().add(BODY)) }
}

/// The controller of a live handle, or `None` for NULL.
///
/// # Safety
/// As [`parts`], with `h` NULL or live.
unsafe fn live<'a>(h: *mut TwmrController) -> Option<&'a mut dyn Controller> {
    if h.is_null() {
        return None;
    }
    // SAFETY: non-null and live by the caller's promise.
    let (head, body) = unsafe { parts(h) };
    let options = head.options;
    // SAFETY: a live controller of the head's kind at `body`.
    Some(unsafe { options.get(body) })
}

/// Alignment (bytes) that suffices for every twmr object's storage; e.g. a
/// union with a `double` in C99, `_Alignas(8)` in C11.
pub const TWMR_STORAGE_ALIGN: usize = 8;
/// Bytes that suffice for a controller of any kind (checked at compile
/// time): the largest's, the MPC's (its state is about 30 KiB; the PFC's,
/// the cascade's and the LQR's 2.8-4 KiB). `twmr_controller_size` gives the
/// exact figure, `twmr_controller_size_for(kind)` a kind's own.
pub const TWMR_CONTROLLER_STORAGE_SIZE: usize = 32768;
/// Bytes that suffice for a plant's storage (checked at compile time).
pub const TWMR_PLANT_STORAGE_SIZE: usize = 512;
/// The arm held horizontal (rad): pi/2, the paper's posture (a literal so
/// that cbindgen can write it; equal to `FRAC_PI_2`, checked below).
#[allow(clippy::approx_constant)]
pub const TWMR_ARM_HORIZONTAL: f64 = 1.570_796_326_794_896_6;

const _: () = assert!(TWMR_ARM_HORIZONTAL == core::f64::consts::FRAC_PI_2);

const _: () = assert!(BODY + LARGEST <= TWMR_CONTROLLER_STORAGE_SIZE);
const _: () = assert!(CONTROLLER_ALIGN <= TWMR_STORAGE_ALIGN);
const _: () = assert!(size_of::<TwmrPlant>() <= TWMR_PLANT_STORAGE_SIZE);
const _: () = assert!(align_of::<TwmrPlant>() <= TWMR_STORAGE_ALIGN);

/// Size in bytes of a controller's storage for any kind (the largest's,
/// the MPC's; at most `TWMR_CONTROLLER_STORAGE_SIZE`).
#[no_mangle]
pub extern "C" fn twmr_controller_size() -> usize {
    BODY + LARGEST
}

/// Size in bytes of the storage of a controller of the kind named `kind`
/// (`"pfc"`, ...), for a firmware that reserves only what its kind needs;
/// 0 for NULL or an unknown kind.
///
/// # Safety
/// `kind` is NULL or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_size_for(kind: *const core::ffi::c_char) -> usize {
    // SAFETY: NULL or NUL-terminated, by the caller's promise.
    match unsafe { c_str(kind, TwmrStatus::UnknownName) } {
        Ok(name) => ControllerKind::lookup(name)
            .map(|k| AnyOptions::defaults(k).storage_size())
            .unwrap_or(0),
        Err(_) => 0,
    }
}

/// Alignment in bytes of a controller's storage.
#[no_mangle]
pub extern "C" fn twmr_controller_align() -> usize {
    CONTROLLER_ALIGN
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

/// The UTF-8 text of a C string.
///
/// # Safety
/// `p` is NULL or a NUL-terminated string.
unsafe fn c_str<'a>(
    p: *const core::ffi::c_char,
    invalid: TwmrStatus,
) -> Result<&'a str, TwmrStatus> {
    if p.is_null() {
        return Err(TwmrStatus::NullPointer);
    }
    // SAFETY: non-null and NUL-terminated by the caller's promise.
    unsafe { core::ffi::CStr::from_ptr(p) }
        .to_str()
        .map_err(|_| invalid)
}

/// Construct a controller of the kind named `kind` (`"pfc"`, `"cascade"`,
/// `"lqr"`, `"mpc"`; see `twmr_controller_kind_name`) with its default
/// options (those of the Python classes: `twmr.PfcController()`, ...) in
/// `storage` (`storage_size` bytes, aligned to `twmr_controller_align()`),
/// believing the robot is `model` (usually without the load: the observers
/// find it), and write its handle (the storage's address) to `out`. Then
/// set options (`twmr_controller_set_option`, ...) and call
/// `twmr_controller_reset`.
///
/// Computes the gains (microseconds for the PFC, more for the MPC's
/// condensed QP); not for the control loop. The new controller is built on
/// the stack, then moved into the storage: the call needs stack for about
/// one controller beside the design's own (BENCHMARKS.md, "on the robot").
/// Errors: `TWMR_STATUS_NULL_POINTER`, `TWMR_STATUS_STORAGE_TOO_SMALL`,
/// `TWMR_STATUS_STORAGE_MISALIGNED`, `TWMR_STATUS_UNKNOWN_NAME` (no kind of
/// this name), `TWMR_STATUS_INVALID_PARAMETER` (model),
/// `TWMR_STATUS_PFC_DESIGN`; the storage is not a controller then.
///
/// # Safety
/// `storage` is NULL or points to `storage_size` writable bytes not in use by
/// another live object; `model`, `out` are NULL or valid; `kind` is NULL or
/// a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_init(
    storage: *mut c_void,
    storage_size: usize,
    model: *const TwmrRobotParams,
    kind: *const core::ffi::c_char,
    out: *mut *mut TwmrController,
) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or valid pointers.
        let (model, out) = unsafe { (model.as_ref(), out.as_mut()) };
        let (Some(model), Some(out)) = (model, out) else {
            return Err(TwmrStatus::NullPointer);
        };
        // SAFETY: NULL or NUL-terminated, by the caller's promise.
        let kind = unsafe { c_str(kind, TwmrStatus::UnknownName) }?;
        if storage.is_null() {
            return Err(TwmrStatus::NullPointer);
        }
        let kind = ControllerKind::lookup(kind).ok_or(TwmrStatus::UnknownName)?;
        let options = AnyOptions::defaults(kind);
        if storage_size < options.storage_size() {
            return Err(TwmrStatus::StorageTooSmall);
        }
        if !(storage as usize).is_multiple_of(CONTROLLER_ALIGN) {
            return Err(TwmrStatus::StorageMisaligned);
        }
        let model = RobotParams::from(model);
        let dst = storage.cast::<TwmrController>();
        // SAFETY: the storage holds the head and this kind's controller at
        // `BODY` (its size checked), aligned (checked; `BODY` is a multiple
        // of the alignment), writable and not in use (the caller's promise).
        unsafe {
            options.build_at(model, storage.cast::<u8>().add(BODY))?;
            dst.write(TwmrController {
                head: Head { model, options },
            });
        }
        *out = dst;
        Ok(())
    })
}

/// Set one option and rebuild the controller with it (see
/// `twmr_controller_set_option`).
///
/// # Safety
/// `controller` is NULL or a live handle; `name` is NULL or a
/// NUL-terminated string.
unsafe fn set<'v>(
    controller: *mut TwmrController,
    name: *const core::ffi::c_char,
    value: impl FnOnce() -> Result<OptionValue<'v>, TwmrStatus>,
) -> TwmrStatus {
    guard(|| {
        if controller.is_null() {
            return Err(TwmrStatus::NullPointer);
        }
        // SAFETY: NULL or NUL-terminated, by the caller's promise.
        let name = unsafe { c_str(name, TwmrStatus::UnknownName) }?;
        // SAFETY: non-null, live by the caller's promise.
        let (head, body) = unsafe { parts(controller) };
        let mut options = head.options;
        options.set(name, value()?)?;
        options.check_no_heap()?;
        // SAFETY: a live controller of the options' kind at `body` (an
        // option never changes the kind).
        unsafe { options.rebuild_at(head.model, body) }?;
        head.options = options;
        Ok(())
    })
}

/// Set the option `name` (Python's keyword and the configuration files'
/// name, e.g. `"t_clrt"`, `"slip_speed"`; `docs/api` lists each kind's) to
/// the number `value`, and rebuild the controller: a controller's design
/// (gains, observers, the MPC's condensed QP) depends on its options, so
/// every option applies by a new construction from the model and the
/// options, as `twmr_controller_init` does, in the controller's storage (no
/// heap; not in the tick). The rebuilt controller has forgotten any run: call
/// `twmr_controller_reset` after the options (a tick before it outputs zero
/// torque and latches `not_reset`).
///
/// Options apply in the order they are set: `"preset"` replaces every
/// option by the preset's (set it first), `"load_estimation"` comes before
/// `"load_update_period"`. The options as set and the model give the same
/// controller as Python's with the same keywords, to the bit.
///
/// Errors (the controller is unchanged then): `TWMR_STATUS_NULL_POINTER`,
/// `TWMR_STATUS_UNKNOWN_NAME` (no option of this name for this kind),
/// `TWMR_STATUS_WRONG_VALUE_KIND` (the option is a flag, a count, a name or a
/// pair: see the other setters), `TWMR_STATUS_INVALID_ARGUMENT` (out of
/// range, e.g. `ts` <= 0), `TWMR_STATUS_OPTION_NEEDS`,
/// `TWMR_STATUS_PFC_DESIGN` (a design without gains).
///
/// # Safety
/// `controller` is NULL or a live handle; `name` is NULL or a
/// NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_set_option(
    controller: *mut TwmrController,
    name: *const core::ffi::c_char,
    value: f64,
) -> TwmrStatus {
    // SAFETY: forwarded.
    unsafe { set(controller, name, || Ok(OptionValue::Number(value))) }
}

/// Write the kind of value the option `name` of this controller's kind
/// takes (one of `TwmrOptionKind`: which setter it needs) to `kind_out`: for
/// a caller that reads options as text (`NAME=VALUE` from a configuration
/// file or a command line, as examples/c/example.h does).
///
/// Errors: `TWMR_STATUS_NULL_POINTER`, `TWMR_STATUS_UNKNOWN_NAME` (no option
/// of this name for this kind); `kind_out` is unwritten then.
///
/// # Safety
/// `controller` is NULL or a live handle; `name` is NULL or a
/// NUL-terminated string; `kind_out` is NULL or valid for one `uint32_t`.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_option_kind(
    controller: *const TwmrController,
    name: *const core::ffi::c_char,
    kind_out: *mut u32,
) -> TwmrStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or valid pointers.
        let (Some(c), Some(out)) = (unsafe { controller.as_ref() }, unsafe { kind_out.as_mut() })
        else {
            return Err(TwmrStatus::NullPointer);
        };
        // SAFETY: NULL or NUL-terminated, by the caller's promise.
        let name = unsafe { c_str(name, TwmrStatus::UnknownName) }?;
        *out = c.head.options.kind_of(name)? as u32;
        Ok(())
    })
}

/// Set the flag option `name` (e.g. `"preview"`, `"shaping"`) to `value`,
/// as `twmr_controller_set_option` does for numbers.
///
/// # Safety
/// As `twmr_controller_set_option`.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_set_option_flag(
    controller: *mut TwmrController,
    name: *const core::ffi::c_char,
    value: bool,
) -> TwmrStatus {
    // SAFETY: forwarded.
    unsafe { set(controller, name, || Ok(OptionValue::Flag(value))) }
}

/// Set the whole-number option `name` (e.g. `"n_h"`, `"horizon"`,
/// `"fault_hold_ticks"`) to `value`, as `twmr_controller_set_option` does for
/// numbers; `TWMR_STATUS_INVALID_ARGUMENT` if `value` does not fit the
/// option's field.
///
/// # Safety
/// As `twmr_controller_set_option`.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_set_option_count(
    controller: *mut TwmrController,
    name: *const core::ffi::c_char,
    value: u64,
) -> TwmrStatus {
    // SAFETY: forwarded.
    unsafe { set(controller, name, || Ok(OptionValue::Count(value))) }
}

/// Set the named option `name` to the name `value`, e.g. `("preset",
/// "paper")`, `("speed_estimate", "fused")`, `("constraint", "relay_51")`, as
/// `twmr_controller_set_option` does for numbers;
/// `TWMR_STATUS_INVALID_ARGUMENT` for a name the option does not accept. The
/// presets are the core's (Python's `preset=`): the PFC's `"default"`,
/// `"paper"`, `"offset_free"`, `"ideal"`; the cascade's `"paper"` (its
/// default), `"tuned"`; the LQR's and the MPC's `"default"`, `"ideal"`.
/// The MPC's `("solver", "clarabel")` is refused
/// (`TWMR_STATUS_INVALID_ARGUMENT`): that solver allocates.
///
/// # Safety
/// As `twmr_controller_set_option`; `value` is NULL or a NUL-terminated
/// string.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_set_option_name(
    controller: *mut TwmrController,
    name: *const core::ffi::c_char,
    value: *const core::ffi::c_char,
) -> TwmrStatus {
    // SAFETY: forwarded; `value` is read during this call only (the core's
    // setters keep the value the name stands for, not the name).
    unsafe {
        set(controller, name, || {
            // SAFETY: NULL or NUL-terminated, by the caller's promise.
            Ok(OptionValue::Name(c_str(
                value,
                TwmrStatus::InvalidArgument,
            )?))
        })
    }
}

/// Set the option `name` that takes two numbers (the PFC's
/// `"output_weights"`) to `(first, second)`, as `twmr_controller_set_option`
/// does for numbers.
///
/// # Safety
/// As `twmr_controller_set_option`.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_set_option_pair(
    controller: *mut TwmrController,
    name: *const core::ffi::c_char,
    first: f64,
    second: f64,
) -> TwmrStatus {
    // SAFETY: forwarded.
    unsafe { set(controller, name, || Ok(OptionValue::Pair([first, second]))) }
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
        let (c, cmd) = unsafe { (live(controller), command.as_ref()) };
        let (Some(c), Some(cmd)) = (c, cmd) else {
            return Err(TwmrStatus::NullPointer);
        };
        // SAFETY: as above, 8 doubles.
        let x = unsafe { read_state(initial) }?;
        twmr_core::error::check_finite("initial", x.as_slice())?;
        // SAFETY: for samples, the knots as the caller promises (see
        // `TwmrCommand::knots`).
        let traj = unsafe { cmd.to_core() }?;
        c.reset(&traj, &x);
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
/// (per kind and build in BENCHMARKS.md, "on the robot": about 1,300
/// instructions for the PFC on x86_64, 6,400 for the MPC; a tick that
/// recomputes the gains after a load update more).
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
        let c = unsafe { live(controller) }.ok_or(TwmrStatus::NullPointer)?;
        // SAFETY: 8 readable doubles.
        let x = unsafe { read_state(measured) }?;
        let tau: Torque = c.tick(t, &x);
        // SAFETY: 3 writable doubles.
        unsafe { write::<3>(tau_out, [tau[0], tau[1], tau[2]]) }
    });
    if status == TwmrStatus::Panic {
        // SAFETY: non-null, 3 writable doubles.
        let _ = unsafe { write::<3>(tau_out, [0.0; 3]) };
    }
    status
}

/// One tick at time `t` (s) from the encoders and an IMU's raw channels,
/// as `Controller::tick_imu` of twmr-core (Python's `tick(t, encoders, imu)`): the
/// controller estimates the pitch and its rate itself from the gyro and the
/// accelerometer (a complementary filter with a gyro-bias state, the
/// accelerometer compensated for the robot's own acceleration; the options
/// `attitude_time_constant`, `gyro_bias_time_constant`,
/// `attitude_compensation`, `accel_time_constant`, `imu_height`).
///
/// `encoders` (8 doubles, in the state's places) holds what the encoders
/// give: `[R_w (alpha_r + alpha_l) / 2, phi_v, -, theta_a,` and their rates`]`,
/// with `alpha_r`, `alpha_l` the wheel angles relative to the body (rad), so
/// the first entry is the wheels' travel relative to the body (m); the pitch
/// entries (2 and 6) are not read (the controller adds `R_w theta_p` and
/// `R_w theta_p'` of its estimate to make `d` and `d'`, eq. 1). `imu` is 3
/// doubles `[gyro, accel_x, accel_z]`: the pitch rate (rad/s, positive
/// leaning forward, bias included) and the specific force (acceleration
/// minus gravity, m/s^2) along the body's forward axis and along the body
/// axis up from the axle (`-g sin theta_p`, `g cos theta_p` at rest).
/// Otherwise as `twmr_controller_tick` (torques within the limits and finite
/// in every case; a non-finite channel latches `bad_measurement`).
///
/// # Safety
/// `controller` is NULL or a live handle; `encoders` is NULL or points to 8
/// readable doubles, `imu` to 3; `tau_out` is NULL or points to 3 writable
/// doubles.
#[no_mangle]
pub unsafe extern "C" fn twmr_controller_tick_imu(
    controller: *mut TwmrController,
    t: f64,
    encoders: *const f64,
    imu: *const f64,
    tau_out: *mut f64,
) -> TwmrStatus {
    if controller.is_null() || encoders.is_null() || imu.is_null() || tau_out.is_null() {
        return TwmrStatus::NullPointer;
    }
    let status = guard(|| {
        // SAFETY: non-null (checked), live by the caller's promise.
        let c = unsafe { live(controller) }.ok_or(TwmrStatus::NullPointer)?;
        // SAFETY: 8 and 3 readable doubles.
        let (x, [gyro, accel_x, accel_z]) = unsafe { (read_state(encoders)?, read::<3>(imu)?) };
        let sample = ImuSample {
            gyro,
            accel_x,
            accel_z,
        };
        let tau: Torque = c.tick_imu(t, &x, &sample);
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
        let (Some(c), Some(out)) = (unsafe { live(controller.cast_mut()) }, unsafe {
            out.as_mut()
        }) else {
            return Err(TwmrStatus::NullPointer);
        };
        // Every field by name, both ways: a flag the core adds fails to
        // compile here until the C struct has it.
        let Status {
            bad_measurement,
            numerical_fault,
            model_update_failed,
            not_reset,
            frozen,
            imu_stale,
            encoders_stale,
            wheel_slip,
        } = c.status();
        *out = TwmrControllerStatus {
            bad_measurement,
            numerical_fault,
            model_update_failed,
            not_reset,
            frozen,
            imu_stale,
            encoders_stale,
            wheel_slip,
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
    /// The position d the tick acted on (m): measured, or corrected by slip
    /// detection and dead reckoning.
    pub d: f64,
    /// The pitch theta_p the tick acted on (rad): measured, or the attitude
    /// estimate of `twmr_controller_tick_imu`.
    pub theta_p: f64,
    /// The attitude estimator's gyro-bias estimate (rad/s); 0 after a
    /// `twmr_controller_tick` (nothing estimated).
    pub gyro_bias: f64,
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
        let (Some(c), Some(out)) = (unsafe { live(controller.cast_mut()) }, unsafe {
            out.as_mut()
        }) else {
            return Err(TwmrStatus::NullPointer);
        };
        // Every field by name, both ways: a signal the core adds fails to
        // compile here until the C struct has it.
        let TickInfo {
            d_cmd,
            theta_p_cmd,
            f_d,
            u_pfc,
            u_limited,
            tau_s,
            a1,
            b1,
            load_mass,
            d,
            theta_p,
            gyro_bias,
        } = c.info();
        *out = TwmrTickInfo {
            d_cmd,
            theta_p_cmd,
            f_d,
            u_pfc,
            u_limited,
            tau_s,
            a1,
            b1,
            load_mass,
            d,
            theta_p,
            gyro_bias,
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
    // SAFETY: the caller passes NULL or a live handle.
    match unsafe { live(controller.cast_mut()) } {
        Some(c) => c.ts(),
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
        // SAFETY: a live handle, constructed by `twmr_controller_init`; not
        // used afterwards (the caller's promise).
        let _ = guard(|| {
            let (head, body) = unsafe { parts(controller) };
            let options = head.options;
            unsafe { options.drop_at(body) };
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
