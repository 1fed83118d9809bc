//! The C ABI called as C would call it, checked against twmr-core directly.
#![allow(clippy::expect_used, clippy::panic)] // test helpers: a failed step fails the test

use core::ffi::{c_char, c_void};
use core::ptr::{null, null_mut};
use std::ffi::{CStr, CString};
use twmr::*;
#[path = "../../twmr-core/tests/common/samples.rs"]
mod samples;
use samples::paper_samples;
use twmr_core::cascade::CascadeController;
use twmr_core::command::{Interpolation, Trajectory};
use twmr_core::control::{clamp, Controller};
use twmr_core::lqr::LqrController;
use twmr_core::mpc::MpcController;
use twmr_core::options::{
    Configured, ControllerKind, Named, OptionInfo, OptionKind, OptionValue, Options,
};
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::sim::{
    rolling_wheels, simulate, ImuModel, Scenario, Sensor, SensorModel, SimConfig,
};
use twmr_core::{RobotParams, State, Torque};

/// Storage aligned for a double, like the C example's union; on the heap
/// (a test's stack need not hold the MPC's 30 KiB twice).
#[repr(C, align(8))]
struct Storage<const N: usize>([u8; N]);

fn controller_storage() -> Box<Storage<TWMR_CONTROLLER_STORAGE_SIZE>> {
    Box::new(Storage([0; TWMR_CONTROLLER_STORAGE_SIZE]))
}

fn params_default() -> TwmrRobotParams {
    let mut p = core::mem::MaybeUninit::<TwmrRobotParams>::uninit();
    // SAFETY: a valid out-pointer.
    assert_eq!(
        unsafe { twmr_robot_params_default(p.as_mut_ptr()) },
        TwmrStatus::Ok
    );
    // SAFETY: written by the call above.
    unsafe { p.assume_init() }
}

fn c(s: &str) -> CString {
    CString::new(s).expect("no NUL")
}

/// `twmr_controller_init` of the kind `kind` into `storage`.
fn init(
    storage: &mut Storage<TWMR_CONTROLLER_STORAGE_SIZE>,
    model: &TwmrRobotParams,
    kind: &str,
) -> Result<*mut TwmrController, TwmrStatus> {
    let mut h = null_mut();
    let name = c(kind);
    // SAFETY: valid storage of the size given, valid pointers.
    let status = unsafe {
        twmr_controller_init(
            storage.0.as_mut_ptr().cast(),
            TWMR_CONTROLLER_STORAGE_SIZE,
            model,
            name.as_ptr(),
            &mut h,
        )
    };
    match status {
        TwmrStatus::Ok => Ok(h),
        e => Err(e),
    }
}

/// `twmr_controller_init` of the kind `kind` into storage of exactly
/// `twmr_controller_size_for(kind)` bytes (8-aligned words on the heap),
/// returned with the handle: it must outlive it.
fn init_exact(model: &TwmrRobotParams, kind: &str) -> (Vec<u64>, *mut TwmrController) {
    let name = c(kind);
    // SAFETY: a NUL-terminated string.
    let size = unsafe { twmr_controller_size_for(name.as_ptr()) };
    assert!(size > 0, "{kind}");
    let mut words = vec![0u64; size.div_ceil(8)];
    let mut h = null_mut();
    // SAFETY: `size` writable, aligned bytes (at least), valid pointers.
    let status = unsafe {
        twmr_controller_init(
            words.as_mut_ptr().cast(),
            size,
            model,
            name.as_ptr(),
            &mut h,
        )
    };
    assert_eq!(status, TwmrStatus::Ok, "{kind}");
    (words, h)
}

/// Set one option through the ABI's setter for the kind of `value`.
fn set(h: *mut TwmrController, name: &str, value: OptionValue<'_>) -> TwmrStatus {
    let n = c(name);
    // SAFETY: a live handle (the callers'), NUL-terminated strings.
    unsafe {
        match value {
            OptionValue::Number(x) => twmr_controller_set_option(h, n.as_ptr(), x),
            OptionValue::Flag(b) => twmr_controller_set_option_flag(h, n.as_ptr(), b),
            OptionValue::Count(k) => twmr_controller_set_option_count(h, n.as_ptr(), k),
            OptionValue::Name(s) => {
                let v = c(s);
                twmr_controller_set_option_name(h, n.as_ptr(), v.as_ptr())
            }
            OptionValue::Pair([a, b]) => twmr_controller_set_option_pair(h, n.as_ptr(), a, b),
            OptionValue::Unset => panic!("no setter for an unset value"),
        }
    }
}

/// The options as Python builds them from keywords
/// (`crates/twmr-py/src/control.rs`): the defaults, then each option given
/// in the order of the core's table.
fn python_options<O: Options>(settings: &[(&str, OptionValue<'_>)]) -> O {
    let mut o = O::default();
    for info in O::OPTIONS {
        if let Some((_, v)) = settings.iter().find(|(n, _)| *n == info.name) {
            info.set(&mut o, *v).expect("a valid option");
        }
    }
    o
}

/// What each test does with one controller type, for any kind: the one
/// dispatch from [`ControllerKind`] to the core's types (exhaustive: a kind
/// the core adds fails to compile here until it is listed).
trait PerKind {
    type Out;
    fn run<C: Configured + Controller + 'static>(self) -> Self::Out;
}

fn per_kind<P: PerKind>(kind: ControllerKind, p: P) -> P::Out {
    match kind {
        ControllerKind::Pfc => p.run::<PfcController>(),
        ControllerKind::Cascade => p.run::<CascadeController>(),
        ControllerKind::Lqr => p.run::<LqrController>(),
        ControllerKind::Mpc => p.run::<MpcController>(),
    }
}

/// The core's controller of a kind built as Python builds it.
struct CoreController<'a> {
    model: RobotParams,
    settings: &'a [(&'a str, OptionValue<'a>)],
}

impl PerKind for CoreController<'_> {
    type Out = Box<dyn Controller>;
    fn run<C: Configured + Controller + 'static>(self) -> Box<dyn Controller> {
        let o = python_options::<C::Options>(self.settings);
        Box::new(C::configure(self.model, o).expect("the core's controller"))
    }
}

fn core_controller(
    kind: ControllerKind,
    model: RobotParams,
    settings: &[(&str, OptionValue<'_>)],
) -> Box<dyn Controller> {
    per_kind(kind, CoreController { model, settings })
}

/// The names the option `preset` of a kind accepts (the core's table).
struct Presets;

impl PerKind for Presets {
    type Out = Vec<&'static str>;
    fn run<C: Configured + Controller + 'static>(self) -> Vec<&'static str> {
        match C::Options::option("preset").map(|i| i.kind) {
            Ok(OptionKind::Name { names }) => names.split(", ").collect(),
            _ => panic!("every kind has a named option `preset`"),
        }
    }
}

/// Each option of a kind: its name, kind and default value.
struct Table;

impl PerKind for Table {
    type Out = Vec<(&'static str, OptionKind, OptionValue<'static>)>;
    fn run<C: Configured + Controller + 'static>(self) -> Self::Out {
        C::Options::OPTIONS
            .iter()
            .map(|i: &OptionInfo<C::Options>| (i.name, i.kind, i.default_value()))
            .collect()
    }
}

/// `core::mem::size_of` of a kind's controller.
struct Size;

impl PerKind for Size {
    type Out = usize;
    fn run<C: Configured + Controller + 'static>(self) -> usize {
        core::mem::size_of::<C>()
    }
}

fn kinds() -> impl Iterator<Item = ControllerKind> {
    <ControllerKind as Named>::ALL.iter().copied()
}

#[test]
fn params_round_trip_every_field_of_the_core() {
    // The C struct carries every field of RobotParams: the default written
    // through the ABI is the core's default, and a changed field survives.
    let p = params_default();
    assert_eq!(RobotParams::from(&p), RobotParams::default());
    let mut q = p;
    q.body_mass = 12.5;
    q.arm_inertia[1] = 0.04;
    let r = RobotParams::from(&q);
    assert_eq!((r.body_mass, r.arm_inertia[1]), (12.5, 0.04));
    assert_eq!(TwmrRobotParams::from(&r), q);
    // As many doubles as the core has parameters (vectors count 3).
    let n: usize = twmr_core::params::FIELDS
        .iter()
        .map(|f| if f.is_vector { 3 } else { 1 })
        .sum();
    assert_eq!(core::mem::size_of::<TwmrRobotParams>(), 8 * n);
    // SAFETY: valid pointers.
    assert_eq!(unsafe { twmr_robot_params_validate(&q) }, TwmrStatus::Ok);
    q.wheel_radius = -1.0;
    // SAFETY: valid pointer.
    assert_eq!(
        unsafe { twmr_robot_params_validate(&q) },
        TwmrStatus::InvalidParameter
    );
}

#[test]
fn every_kind_of_the_core_is_listed_constructible_and_fits_the_storage() {
    // twmr_controller_kind_name lists the core's kinds in its order, then
    // NULL; each is constructible by that name, and the storage constant
    // holds the largest (the MPC's).
    let model = params_default();
    let mut st = controller_storage();
    let mut sizes = Vec::new();
    let mut n = 0;
    while !twmr_controller_kind_name(n).is_null() {
        n += 1;
    }
    assert_eq!(n, <ControllerKind as Named>::ALL.len());
    for (i, kind) in kinds().enumerate() {
        // SAFETY: a static NUL-terminated string (not NULL: i < n).
        let name = unsafe { CStr::from_ptr(twmr_controller_kind_name(i)) };
        assert_eq!(name.to_str(), Ok(kind.name()));
        let h = init(&mut st, &model, kind.name()).expect("init");
        let size = per_kind(kind, Size);
        // The kind's own storage: the controller and a head (the model and
        // the options), no more than any kind's.
        let own = c(kind.name());
        // SAFETY: a NUL-terminated string.
        let own_size = unsafe { twmr_controller_size_for(own.as_ptr()) };
        assert!(
            size < own_size && own_size <= size + 2048,
            "{kind:?}: {size} {own_size}"
        );
        assert!(own_size <= twmr_controller_size(), "{kind:?}");
        // One byte less is refused; exactly that size is enough.
        let mut words = vec![0u64; own_size.div_ceil(8)];
        let mut small = null_mut();
        // SAFETY: at least `own_size` writable aligned bytes, valid pointers.
        unsafe {
            let p = words.as_mut_ptr().cast();
            assert_eq!(
                twmr_controller_init(p, own_size - 1, &model, own.as_ptr(), &mut small),
                TwmrStatus::StorageTooSmall
            );
            assert_eq!(
                twmr_controller_init(p, own_size, &model, own.as_ptr(), &mut small),
                TwmrStatus::Ok
            );
            assert_eq!(twmr_controller_ts(small), 1e-3);
            twmr_controller_drop(small);
        }
        sizes.push((kind, own_size));
        // SAFETY: a live handle.
        unsafe {
            assert_eq!(twmr_controller_ts(h), 1e-3);
            twmr_controller_drop(h);
        }
    }
    assert!(twmr_controller_size() <= TWMR_CONTROLLER_STORAGE_SIZE);
    assert!(
        per_kind(ControllerKind::Mpc, Size) > 16 * 1024,
        "the MPC is the large one"
    );
    // The size for any kind is the largest kind's.
    assert_eq!(
        sizes.iter().map(|&(_, s)| s).max(),
        Some(twmr_controller_size())
    );
    eprintln!("storage per kind (bytes): {sizes:?}");
    // SAFETY: NULL and a NUL-terminated string.
    unsafe {
        assert_eq!(twmr_controller_size_for(null()), 0);
        assert_eq!(twmr_controller_size_for(c("robust").as_ptr()), 0);
    }
    for bad in ["", "PFC", "robust", "pfc "] {
        assert_eq!(init(&mut st, &model, bad), Err(TwmrStatus::UnknownName));
    }
    // Not UTF-8: no kind has that name.
    let mut h = null_mut();
    let bytes = [0xffu8, 0];
    // SAFETY: valid storage and pointers, a NUL-terminated string.
    let s = unsafe {
        twmr_controller_init(
            st.0.as_mut_ptr().cast(),
            TWMR_CONTROLLER_STORAGE_SIZE,
            &model,
            bytes.as_ptr().cast::<c_char>(),
            &mut h,
        )
    };
    assert_eq!(s, TwmrStatus::UnknownName);
    assert!(h.is_null());
}

#[test]
fn bad_pointers_and_storage_are_refused_with_codes() {
    let model = params_default();
    let mut st = controller_storage();
    let base = st.0.as_mut_ptr().cast::<c_void>();
    let mut h: *mut TwmrController = null_mut();
    let pfc = c("pfc");
    let k = pfc.as_ptr();
    // SAFETY: a NUL-terminated string.
    let size = unsafe { twmr_controller_size_for(k) };
    assert!(size <= TWMR_CONTROLLER_STORAGE_SIZE && twmr_controller_align() <= TWMR_STORAGE_ALIGN);
    // SAFETY (all calls below): pointers are NULL or valid for the sizes given.
    unsafe {
        assert_eq!(
            twmr_controller_init(null_mut(), size, &model, k, &mut h),
            TwmrStatus::NullPointer
        );
        assert_eq!(
            twmr_controller_init(base, size, null(), k, &mut h),
            TwmrStatus::NullPointer
        );
        assert_eq!(
            twmr_controller_init(base, size, &model, null(), &mut h),
            TwmrStatus::NullPointer
        );
        assert_eq!(
            twmr_controller_init(base, size - 1, &model, k, &mut h),
            TwmrStatus::StorageTooSmall
        );
        assert_eq!(
            twmr_controller_init(base.cast::<u8>().add(1).cast(), size, &model, k, &mut h),
            TwmrStatus::StorageMisaligned
        );
        let bad_model = TwmrRobotParams {
            body_mass: f64::NAN,
            ..model
        };
        assert_eq!(
            twmr_controller_init(base, size, &bad_model, k, &mut h),
            TwmrStatus::InvalidParameter
        );
        assert!(h.is_null(), "no handle after a failure");
        assert_eq!(
            twmr_controller_init(base, size, &model, k, &mut h),
            TwmrStatus::Ok
        );
        assert_eq!(h.cast::<c_void>(), base);
        let x = [0.0; 8];
        let imu = [0.0, 0.0, 9.81];
        let mut tau = [7.0; 3];
        assert_eq!(
            twmr_controller_tick(h, 0.0, null(), tau.as_mut_ptr()),
            TwmrStatus::NullPointer
        );
        assert_eq!(
            twmr_controller_tick_imu(h, 0.0, x.as_ptr(), null(), tau.as_mut_ptr()),
            TwmrStatus::NullPointer
        );
        assert_eq!(
            twmr_controller_tick_imu(null_mut(), 0.0, x.as_ptr(), imu.as_ptr(), tau.as_mut_ptr()),
            TwmrStatus::NullPointer
        );
        assert_eq!(tau, [7.0; 3], "outputs untouched on error");
        let bad_cmd = TwmrCommand {
            kind: 9,
            start: 0.0,
            distance: 0.0,
            accel: 0.0,
            t_accel: 0.0,
            t_cruise: 0.0,
            knots: null(),
            n_knots: 0,
        };
        assert_eq!(
            twmr_controller_reset(h, &bad_cmd, x.as_ptr()),
            TwmrStatus::InvalidArgument
        );
        let neg = TwmrCommand {
            kind: TwmrCommandKind::Step as u32,
            start: -1.0,
            ..bad_cmd
        };
        assert_eq!(
            twmr_controller_reset(h, &neg, x.as_ptr()),
            TwmrStatus::InvalidArgument
        );
        // A NaN measurement is no error: a finite fallback torque within the
        // limits and a latched fault.
        let hold = TwmrCommand {
            kind: TwmrCommandKind::Hold as u32,
            ..bad_cmd
        };
        assert_eq!(twmr_controller_reset(h, &hold, x.as_ptr()), TwmrStatus::Ok);
        let nan = [f64::NAN; 8];
        assert_eq!(
            twmr_controller_tick(h, 0.0, nan.as_ptr(), tau.as_mut_ptr()),
            TwmrStatus::Ok
        );
        assert!(tau.iter().all(|t| t.is_finite()));
        assert!(tau[0].abs() <= model.wheel_torque_limit && tau[2].abs() <= model.arm_torque_limit);
        let mut s = TwmrControllerStatus::default();
        assert_eq!(twmr_controller_status(h, &mut s), TwmrStatus::Ok);
        assert!(s.bad_measurement && !s.frozen);
        // The same finite measurement 12 ticks running: a frozen sensor path
        // (twmr_core::monitor), latched after 10 repeats.
        for k in 1..=12 {
            let t = f64::from(k) * 1e-3;
            assert_eq!(
                twmr_controller_tick(h, t, x.as_ptr(), tau.as_mut_ptr()),
                TwmrStatus::Ok
            );
        }
        assert_eq!(twmr_controller_status(h, &mut s), TwmrStatus::Ok);
        assert!(
            s.frozen && !s.imu_stale && !s.encoders_stale && !s.not_reset,
            "{s:?}"
        );
        // A NaN IMU channel: the same contract through tick_imu.
        assert_eq!(twmr_controller_reset(h, &hold, x.as_ptr()), TwmrStatus::Ok);
        let bad_imu = [f64::NAN, 0.0, 9.81];
        assert_eq!(
            twmr_controller_tick_imu(h, 0.0, x.as_ptr(), bad_imu.as_ptr(), tau.as_mut_ptr()),
            TwmrStatus::Ok
        );
        assert!(tau.iter().all(|t| t.is_finite()));
        assert_eq!(twmr_controller_status(h, &mut s), TwmrStatus::Ok);
        assert!(s.bad_measurement, "{s:?}");
        twmr_controller_drop(h);
        twmr_controller_drop(null_mut());
        // Every code has a message.
        for code in 0..=12 {
            let m = CStr::from_ptr(twmr_status_message(code));
            assert!(!m.to_bytes().is_empty() && m.to_bytes() != b"unknown status code");
        }
        let m = CStr::from_ptr(twmr_status_message(13));
        assert_eq!(m.to_bytes(), b"unknown status code");
    }
}

/// The paper's command (50) after a 1 s hold, through the ABI.
fn paper_command() -> TwmrCommand {
    let mut cmd = core::mem::MaybeUninit::<TwmrCommand>::uninit();
    // SAFETY: a valid out-pointer; written by the call when it returns Ok.
    unsafe {
        assert_eq!(twmr_command_paper(1.0, cmd.as_mut_ptr()), TwmrStatus::Ok);
        cmd.assume_init()
    }
}

/// `n` ticks of the controller `h`, reset to hold at rest balanced (the
/// reference robot's posture), fed a small tilt that grows each tick (the torques stay off their limits): a cheap
/// fingerprint of a controller's design (gains, observers) for "unchanged"
/// checks.
fn fingerprint(h: *mut TwmrController, n: u32) -> Vec<[u64; 7]> {
    let hold = TwmrCommand {
        kind: TwmrCommandKind::Hold as u32,
        start: 0.0,
        distance: 0.0,
        accel: 0.0,
        t_accel: 0.0,
        t_cruise: 0.0,
        knots: null(),
        n_knots: 0,
    };
    // The balanced posture of the reference robot (every caller's model).
    let (x0, _) = twmr_core::Plant::new(RobotParams::default())
        .expect("plant")
        .equilibrium(None, core::f64::consts::FRAC_PI_2)
        .expect("equilibrium");
    let mut x: [f64; 8] = x0.into();
    let pitch = x[2];
    // SAFETY: a live handle, valid pointers.
    unsafe {
        assert_eq!(twmr_controller_reset(h, &hold, x.as_ptr()), TwmrStatus::Ok);
        (0..n)
            .map(|k| {
                x[2] = pitch + 1e-5 * f64::from(k);
                let mut tau = [0.0; 3];
                let t = f64::from(k) * 1e-3;
                assert_eq!(
                    twmr_controller_tick(h, t, x.as_ptr(), tau.as_mut_ptr()),
                    TwmrStatus::Ok
                );
                let mut i = core::mem::MaybeUninit::<TwmrTickInfo>::uninit();
                assert_eq!(twmr_controller_info(h, i.as_mut_ptr()), TwmrStatus::Ok);
                let i = i.assume_init();
                [
                    tau[0],
                    tau[1],
                    tau[2],
                    i.f_d,
                    i.u_pfc,
                    i.tau_s,
                    i.theta_p_cmd,
                ]
                .map(f64::to_bits)
            })
            .collect()
    }
}

#[test]
fn options_are_set_by_name_from_the_core_tables_and_failures_are_named_by_code() {
    let model = params_default();
    let mut st = controller_storage();
    let mut fresh = controller_storage();
    let h = init(&mut st, &model, "pfc").expect("pfc");
    let reference = init(&mut fresh, &model, "pfc").expect("pfc");
    let untouched = fingerprint(reference, 30);
    use OptionValue::{Count, Flag, Name, Number, Pair};
    for (name, value, want) in [
        ("no_such_option", Number(1.0), TwmrStatus::UnknownName),
        ("horizon", Count(3), TwmrStatus::UnknownName), // the MPC's, not the PFC's
        ("t_clrt", Flag(true), TwmrStatus::WrongValueKind),
        ("preview", Number(1.0), TwmrStatus::WrongValueKind),
        ("n_h", Number(2.0), TwmrStatus::WrongValueKind),
        ("preset", Number(0.0), TwmrStatus::WrongValueKind),
        ("output_weights", Number(1.0), TwmrStatus::WrongValueKind),
        ("t_clrt", Pair([0.4, 0.4]), TwmrStatus::WrongValueKind),
        ("ts", Number(0.0), TwmrStatus::InvalidArgument),
        ("ts", Number(f64::NAN), TwmrStatus::InvalidArgument),
        ("slip_speed", Number(0.0), TwmrStatus::InvalidArgument),
        ("traction_limit", Number(-1.0), TwmrStatus::InvalidArgument),
        ("preset", Name("robust"), TwmrStatus::InvalidArgument),
        ("speed_estimate", Name("imu"), TwmrStatus::InvalidArgument),
        (
            "fault_hold_ticks",
            Count(1 << 40),
            TwmrStatus::InvalidArgument,
        ),
        ("n_h", Count(0), TwmrStatus::PfcDesign),
        ("load_update_period", Count(5), TwmrStatus::OptionNeeds),
    ] {
        assert_eq!(set(h, name, value), want, "{name} = {value:?}");
        // The controller is unchanged: its ticks are a fresh one's.
        assert_eq!(fingerprint(h, 30), untouched, "{name} = {value:?}");
    }
    // NULL arguments, and names that are not UTF-8.
    let t_clrt = c("t_clrt");
    let not_utf8 = [0xffu8, 0];
    // SAFETY: a live handle or NULL, NUL-terminated strings or NULL.
    unsafe {
        assert_eq!(
            twmr_controller_set_option(null_mut(), t_clrt.as_ptr(), 0.4),
            TwmrStatus::NullPointer
        );
        assert_eq!(
            twmr_controller_set_option(h, null(), 0.4),
            TwmrStatus::NullPointer
        );
        let preset = c("preset");
        assert_eq!(
            twmr_controller_set_option_name(h, preset.as_ptr(), null()),
            TwmrStatus::NullPointer
        );
        assert_eq!(
            twmr_controller_set_option(h, not_utf8.as_ptr().cast(), 0.4),
            TwmrStatus::UnknownName
        );
        assert_eq!(
            twmr_controller_set_option_name(h, preset.as_ptr(), not_utf8.as_ptr().cast()),
            TwmrStatus::InvalidArgument
        );
    }
    assert_eq!(fingerprint(h, 30), untouched);
    // A design the core refuses (the PFC's coincidence points beyond what
    // it supports) is refused the same way, and leaves the controller as it
    // was.
    assert_ne!(set(h, "n_h", Count(1000)), TwmrStatus::Ok);
    assert_eq!(fingerprint(h, 30), untouched);
    // Options that apply: each changes the ticks; dependent options after
    // the option they need.
    for (name, value) in [
        ("t_clrt", Number(0.8)),
        ("preview", Flag(false)),
        ("n_h", Count(3)),
        ("output_weights", Pair([1.0, 0.3])),
        ("preset", Name("paper")),
    ] {
        let before = fingerprint(h, 30);
        assert_eq!(set(h, name, value), TwmrStatus::Ok, "{name}");
        assert_ne!(
            fingerprint(h, 30),
            before,
            "{name} = {value:?} changed nothing"
        );
    }
    assert_eq!(
        set(h, "load_estimation", Name("continuous")),
        TwmrStatus::Ok
    );
    assert_eq!(set(h, "load_update_period", Count(5)), TwmrStatus::Ok);
    // The preset replaces every option: back to the defaults, the ticks of
    // a fresh controller again.
    assert_eq!(set(h, "preset", Name("default")), TwmrStatus::Ok);
    assert_eq!(fingerprint(h, 30), untouched);
    // SAFETY: live handles.
    unsafe {
        twmr_controller_drop(h);
        twmr_controller_drop(reference);
    }
    // The MPC's Clarabel solver allocates: refused; its active set is fine.
    let h = init(&mut st, &model, "mpc").expect("mpc");
    assert_eq!(
        set(h, "solver", Name("clarabel")),
        TwmrStatus::InvalidArgument
    );
    assert_eq!(set(h, "solver", Name("active_set")), TwmrStatus::Ok);
    assert_eq!(set(h, "horizon", Count(8)), TwmrStatus::Ok);
    assert_eq!(set(h, "horizon", Count(0)), TwmrStatus::InvalidArgument);
    // SAFETY: a live handle.
    unsafe { twmr_controller_drop(h) };
}

#[test]
fn every_option_of_every_kind_is_reachable_by_its_setter() {
    // Each option of each kind's table set to its default through the
    // setter of its kind succeeds and leaves the controller a default one
    // (the options that are derived or apply only with another option's
    // value excepted); the setters of the other kinds of value are refused.
    let model = params_default();
    let mut st = controller_storage();
    let mut fresh = controller_storage();
    for kind in kinds() {
        let h = init(&mut st, &model, kind.name()).expect("init");
        let reference = init(&mut fresh, &model, kind.name()).expect("init");
        let want = fingerprint(reference, 5);
        let others = [
            OptionValue::Number(1.0),
            OptionValue::Flag(true),
            OptionValue::Count(1),
            OptionValue::Name("x"),
            OptionValue::Pair([1.0, 1.0]),
        ];
        let table = per_kind(kind, Table);
        assert!(table.len() > 40, "{kind:?}");
        for (name, option_kind, default) in table {
            let fits = |v: &OptionValue<'_>| {
                matches!(
                    (option_kind, v),
                    (OptionKind::Number, OptionValue::Number(_))
                        | (OptionKind::Flag, OptionValue::Flag(_))
                        | (OptionKind::Count { .. }, OptionValue::Count(_))
                        | (OptionKind::Name { .. }, OptionValue::Name(_))
                        | (OptionKind::Pair, OptionValue::Pair(_))
                )
            };
            // twmr_controller_option_kind names the setter to use.
            let mut k = 99;
            let n = c(name);
            // SAFETY: a live handle, a NUL-terminated name, a valid out-pointer.
            assert_eq!(
                unsafe { twmr_controller_option_kind(h, n.as_ptr(), &mut k) },
                TwmrStatus::Ok
            );
            let setter = match option_kind {
                OptionKind::Number => TwmrOptionKind::Number,
                OptionKind::Flag => TwmrOptionKind::Flag,
                OptionKind::Count { .. } => TwmrOptionKind::Count,
                OptionKind::Name { .. } => TwmrOptionKind::Name,
                OptionKind::Pair => TwmrOptionKind::Pair,
            };
            assert_eq!(k, setter as u32, "{kind:?} {name}");
            for v in others.iter().filter(|v| !fits(v)) {
                assert_eq!(
                    set(h, name, *v),
                    TwmrStatus::WrongValueKind,
                    "{kind:?} {name}"
                );
            }
            if default != OptionValue::Unset {
                assert_eq!(set(h, name, default), TwmrStatus::Ok, "{kind:?} {name}");
            }
        }
        assert_eq!(fingerprint(h, 5), want, "{kind:?}");
        let (mut k, unknown) = (99, c("no_such_option"));
        // SAFETY: a live handle or NULL, NUL-terminated names, valid out-pointers.
        unsafe {
            assert_eq!(
                twmr_controller_option_kind(h, unknown.as_ptr(), &mut k),
                TwmrStatus::UnknownName
            );
            assert_eq!(
                twmr_controller_option_kind(null(), unknown.as_ptr(), &mut k),
                TwmrStatus::NullPointer
            );
            assert_eq!(
                twmr_controller_option_kind(h, unknown.as_ptr(), null_mut()),
                TwmrStatus::NullPointer
            );
        }
        assert_eq!(k, 99, "unwritten on error");
        // SAFETY: live handles.
        unsafe {
            twmr_controller_drop(h);
            twmr_controller_drop(reference);
        }
    }
}

/// Robots other than the reference one, each with a load its controller's
/// model lacks, and that model (the robot without the load): a heavier,
/// taller robot with 2 kg, and a heavier one on smaller wheels with 2.5 kg.
fn other_robots() -> [(TwmrRobotParams, TwmrRobotParams); 2] {
    let taller = TwmrRobotParams {
        body_mass: 12.0,
        arm_joint_height: 0.55,
        load_mass: 2.0,
        ..params_default()
    };
    let small_wheels = TwmrRobotParams {
        body_mass: 11.0,
        wheel_radius: 0.09,
        load_mass: 2.5,
        ..params_default()
    };
    [taller, small_wheels].map(|robot| {
        let model = TwmrRobotParams {
            load_mass: 0.0,
            ..robot
        };
        (robot, model)
    })
}

/// How the ABI loop measures the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Sensing {
    /// The true state, `twmr_controller_tick`.
    Exact,
    /// The encoders and a raw IMU (the core's sensor model with
    /// [`ImuModel::default`], the raw channels), `twmr_controller_tick_imu`.
    RawImu,
}

impl Sensing {
    fn model(self) -> SensorModel {
        match self {
            Self::Exact => SensorModel::default(),
            Self::RawImu => SensorModel {
                imu: Some(ImuModel::default()),
                ..SensorModel::default()
            },
        }
    }
}

/// The closed loop of the C example, in Rust through the ABI: the
/// controller of `kind` in storage of its kind's size with the options
/// `settings` (set in that order),
/// the plant's RK4 substeps (four per tick) through the ABI, the true
/// robot's motors clamping the torques, as the core's simulator does; with
/// [`Sensing::RawImu`] the core's sensor model reads the plant (the sensor
/// is the robot's hardware, not the controller). Returns the commanded
/// torques of every tick, to the fall if the robot falls.
fn abi_run(
    robot: &TwmrRobotParams,
    model: &TwmrRobotParams,
    kind: ControllerKind,
    settings: &[(&str, OptionValue<'_>)],
    command: &TwmrCommand,
    sensing: Sensing,
    ticks: usize,
) -> Vec<[f64; 3]> {
    let mut ps = Storage::<TWMR_PLANT_STORAGE_SIZE>([0; TWMR_PLANT_STORAGE_SIZE]);
    // The kind's own storage, no larger (options rebuild within it).
    let (_storage, c) = init_exact(model, kind.name());
    for (name, value) in settings {
        assert_eq!(set(c, name, *value), TwmrStatus::Ok, "{name}");
    }
    let core_robot = RobotParams::from(robot);
    let mut sensor = Sensor::new(sensing.model(), &core_robot);
    let mut p = null_mut();
    let (mut x, mut hold) = ([0.0; 8], [0.0; 3]);
    let mut out = Vec::with_capacity(ticks);
    let limit = [
        robot.wheel_torque_limit,
        robot.wheel_torque_limit,
        robot.arm_torque_limit,
    ];
    // SAFETY: storage and pointers valid for the sizes given.
    unsafe {
        let pp = ps.0.as_mut_ptr().cast();
        assert_eq!(
            twmr_plant_init(pp, TWMR_PLANT_STORAGE_SIZE, robot, &mut p),
            TwmrStatus::Ok
        );
        assert_eq!(
            twmr_plant_equilibrium(p, TWMR_ARM_HORIZONTAL, x.as_mut_ptr(), hold.as_mut_ptr()),
            TwmrStatus::Ok
        );
        assert_eq!(
            twmr_controller_reset(c, command, x.as_ptr()),
            TwmrStatus::Ok
        );
        let ts = twmr_controller_ts(c);
        for k in 0..ticks {
            let mut tau = [0.0; 3];
            let t = k as f64 * ts;
            let state = State::from(x);
            let wheels = rolling_wheels(&state, robot.wheel_radius, robot.tread);
            let reading = sensor.read(&state, &wheels, ts);
            let status = match (sensing, reading.imu) {
                (Sensing::Exact, None) => {
                    twmr_controller_tick(c, t, reading.state.as_ptr(), tau.as_mut_ptr())
                }
                (Sensing::RawImu, Some(imu)) => {
                    let channels = imu.channels();
                    twmr_controller_tick_imu(
                        c,
                        t,
                        reading.state.as_ptr(),
                        channels.as_ptr(),
                        tau.as_mut_ptr(),
                    )
                }
                _ => panic!("the sensor model hands what {sensing:?} reads"),
            };
            assert_eq!(status, TwmrStatus::Ok);
            out.push(tau);
            let applied = [0, 1, 2].map(|i| clamp(tau[i], limit[i]));
            for _ in 0..4 {
                let xp = x.as_mut_ptr();
                assert_eq!(
                    twmr_plant_step(p, xp, applied.as_ptr(), 0.0, 0.0, ts / 4.0, 0, xp),
                    TwmrStatus::Ok
                );
            }
            // The simulator's fall test ends the run there too.
            if x[2].is_nan() || x[2].abs() > SimConfig::default().fall_angle {
                break;
            }
        }
        twmr_controller_drop(c);
        twmr_plant_drop(p);
    }
    out
}

/// The commanded torques of twmr-core's simulator (what twmr.simulate runs)
/// for `robot` balanced at rest following `command` for `ticks` ticks of
/// 1 ms with `controller`, measured by `sensing`'s sensor model (to the
/// fall if the robot falls).
fn core_run(
    robot: &TwmrRobotParams,
    command: Trajectory,
    sensing: Sensing,
    ticks: usize,
    controller: &mut dyn Controller,
) -> Vec<Torque> {
    let duration = ticks as f64 * 1e-3;
    let mut scenario =
        Scenario::balanced(RobotParams::from(robot), command, duration).expect("scenario");
    scenario.config.sensor = sensing.model();
    let log = simulate(&scenario, controller).expect("simulate");
    let n = log.tau.len();
    assert!(n == ticks || log.fall_time.is_some());
    assert_eq!(
        log.imu.len(),
        if sensing == Sensing::RawImu { n } else { 0 }
    );
    log.tau_command
}

/// Every tick's torques equal to the bit.
fn assert_bit_identical(abi: &[[f64; 3]], core: &[Torque], what: &str) {
    assert_eq!(abi.len(), core.len(), "{what}");
    for (k, (a, b)) in abi.iter().zip(core).enumerate() {
        assert_eq!(
            a.map(f64::to_bits),
            [b[0].to_bits(), b[1].to_bits(), b[2].to_bits()],
            "{what} tick {k}"
        );
    }
}

#[test]
fn every_kind_defaults_and_presets_reproduce_the_core_simulator_bit_for_bit() {
    // For every kind of the core, its defaults and each of its presets (the
    // core's `preset` names), on robots other than the reference one with a
    // load the controller does not know, measured exactly and by a raw IMU:
    // the loop of controller ticks and RK4 plant substeps through the C ABI
    // computes the same torques, to the bit, as twmr-core's simulator (which
    // twmr.simulate runs) with the controller Python builds from the same
    // keywords, because both do the same floating-point operations in the
    // same order. One thread per kind (two cores; a large stack for the
    // MPC's design in a debug build).
    let ticks = 2500; // the hold, the load latch and 1.5 s of the trapezoid
    std::thread::scope(|scope| {
        let runs: Vec<_> = kinds()
            .map(|kind| {
                std::thread::Builder::new()
                    .stack_size(64 << 20)
                    .spawn_scoped(scope, move || {
                        let command = paper_command();
                        let presets = per_kind(kind, Presets);
                        let mut configs = vec![None];
                        configs.extend(presets.iter().copied().map(Some));
                        let (mut n, mut falls) = (0, Vec::new());
                        for preset in configs {
                            let settings: Vec<(&str, OptionValue<'_>)> = preset
                                .map(|p| ("preset", OptionValue::Name(p)))
                                .into_iter()
                                .collect();
                            for (robot, model) in other_robots() {
                                for sensing in [Sensing::Exact, Sensing::RawImu] {
                                    let what = format!(
                                        "{kind:?} preset {preset:?} {sensing:?} body {} kg",
                                        robot.body_mass
                                    );
                                    let core_model = RobotParams::from(&model);
                                    let mut controller =
                                        core_controller(kind, core_model, &settings);
                                    let core = core_run(
                                        &robot,
                                        Trajectory::paper(1.0),
                                        sensing,
                                        ticks,
                                        controller.as_mut(),
                                    );
                                    let abi = abi_run(
                                        &robot, &model, kind, &settings, &command, sensing, ticks,
                                    );
                                    assert_bit_identical(&abi, &core, &what);
                                    // The torques changed (it moved).
                                    assert!(abi.iter().any(|t| t[0] != abi[0][0]), "{what}");
                                    if abi.len() < ticks {
                                        falls.push(what);
                                    }
                                    n += 1;
                                }
                            }
                        }
                        (kind, presets.len(), n, falls)
                    })
                    .expect("thread")
            })
            .collect();
        let mut falls = Vec::new();
        for r in runs {
            let (kind, presets, n, fell) = r.join().expect("a kind's runs passed");
            assert!(presets >= 2, "{kind:?}");
            assert_eq!(n, (presets + 1) * 2 * 2, "{kind:?}");
            falls.extend(fell);
        }
        // Only the PFC as printed falls (on both robots, at the first
        // corner: the method as printed is the paper robot's).
        assert!(
            falls
                .iter()
                .all(|w| w.starts_with("Pfc preset Some(\"paper\")")),
            "{falls:?}"
        );
    });
}

#[test]
fn plant_step_refuses_bad_input_and_matches_the_core() {
    let robot = params_default();
    let mut ps = Storage::<TWMR_PLANT_STORAGE_SIZE>([0; TWMR_PLANT_STORAGE_SIZE]);
    let mut p = null_mut();
    assert!(twmr_plant_size() <= TWMR_PLANT_STORAGE_SIZE);
    // SAFETY: valid storage and pointers.
    unsafe {
        assert_eq!(
            twmr_plant_init(
                ps.0.as_mut_ptr().cast(),
                TWMR_PLANT_STORAGE_SIZE,
                &robot,
                &mut p
            ),
            TwmrStatus::Ok
        );
        let x = [0.0, 0.0, 0.1, 1.5, 0.2, 0.0, 0.0, 0.0];
        let tau = [0.3, -0.1, 0.5];
        let mut out = [0.0; 8];
        for (dt, integ, want) in [
            (0.0, 0, TwmrStatus::InvalidArgument),
            (1e-3, 2, TwmrStatus::InvalidArgument),
            (f64::NAN, 0, TwmrStatus::InvalidArgument),
        ] {
            assert_eq!(
                twmr_plant_step(
                    p,
                    x.as_ptr(),
                    tau.as_ptr(),
                    0.0,
                    0.0,
                    dt,
                    integ,
                    out.as_mut_ptr()
                ),
                want
            );
        }
        // Finite inputs the model cannot integrate: a torque of 1e308 N m
        // gives a non-finite state; it is an error, and `state_out` is left
        // as it was (it used to be all NaN with TWMR_STATUS_OK).
        let huge = [1e308, 1e308, 1e308];
        let mut kept = [7.0; 8];
        for integ in [0, 1] {
            assert_eq!(
                twmr_plant_step(
                    p,
                    x.as_ptr(),
                    huge.as_ptr(),
                    0.0,
                    0.0,
                    1e-3,
                    integ,
                    kept.as_mut_ptr()
                ),
                TwmrStatus::NonFiniteResult
            );
            assert_eq!(kept, [7.0; 8]);
        }
        let nan_tau = [f64::NAN, 0.0, 0.0];
        assert_eq!(
            twmr_plant_step(
                p,
                x.as_ptr(),
                nan_tau.as_ptr(),
                0.0,
                0.0,
                1e-3,
                0,
                out.as_mut_ptr()
            ),
            TwmrStatus::NonFinite
        );
        assert_eq!(
            twmr_plant_step(
                p,
                x.as_ptr(),
                tau.as_ptr(),
                5.0,
                0.3,
                1e-3,
                1,
                out.as_mut_ptr()
            ),
            TwmrStatus::Ok
        );
        let core = twmr_core::Plant::new(RobotParams::default()).expect("plant");
        let want = core.step(
            &x.into(),
            &tau.into(),
            &twmr_core::External {
                push_force: 5.0,
                push_height: 0.3,
            },
            1e-3,
            twmr_core::Integrator::SemiImplicitEuler,
        );
        assert_eq!(out.as_slice(), want.as_slice());
        // A load that cannot be balanced: 10 kg at 1 m from the joint,
        // b1 = (2 * 0.2 + 10 * 1) g exceeds a1 = (10 * 0.25 + 12 * 0.5) g, and
        // leaning cannot cancel the moment (|sin theta_p| = b1 / a1 > 1).
        let far = TwmrRobotParams {
            load_distance: 1.0,
            ..robot
        };
        twmr_plant_drop(p);
        assert_eq!(
            twmr_plant_init(
                ps.0.as_mut_ptr().cast(),
                TWMR_PLANT_STORAGE_SIZE,
                &far,
                &mut p
            ),
            TwmrStatus::Ok
        );
        assert_eq!(twmr_plant_set_load_mass(p, 10.0), TwmrStatus::Ok);
        let (mut xs, mut ts) = ([0.0; 8], [0.0; 3]);
        assert_eq!(
            twmr_plant_equilibrium(p, TWMR_ARM_HORIZONTAL, xs.as_mut_ptr(), ts.as_mut_ptr()),
            TwmrStatus::NoEquilibrium
        );
        assert_eq!(
            twmr_plant_set_load_mass(p, -1.0),
            TwmrStatus::InvalidParameter
        );
        twmr_plant_drop(p);
    }
}

/// Samples of the paper's trapezoid every 0.25 s to 21 s (from the core's
/// command) and a yaw turn.
fn samples() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    paper_samples(84, 0.25, (0.2, 0.5))
}

#[test]
fn sampled_commands_through_the_abi_are_bit_identical_to_the_heap_samples_on_another_robot() {
    // The C caller fits the samples into its own knot array and the
    // controller follows it from there (no heap); twmr-core's simulator with
    // the heap command of the same samples (what twmr.simulate runs for a
    // `twmr.Samples`) must give the same torques to the bit: the fit and the
    // evaluation are the same code, and the loop the same operations. On
    // robots other than the reference one, with a load their model lacks.
    let (t, d, phi) = samples();
    let n = t.len();
    let ticks = 3000;
    let modes = [
        (TwmrInterpolation::Spline, Interpolation::Spline),
        (TwmrInterpolation::Pchip, Interpolation::Pchip),
    ];
    for ((robot, model), (mode, interp)) in other_robots()
        .into_iter()
        .flat_map(|r| modes.map(|m| (r, m)))
    {
        // Spare capacity, as a fixed-size firmware array would have.
        let mut knots = vec![TwmrKnot::default(); n + 10];
        let mut cmd = paper_command();
        // SAFETY: n doubles each, capacity knots, a valid out-pointer; the
        // knots outlive the runs below.
        unsafe {
            assert_eq!(
                twmr_samples_fit(
                    t.as_ptr(),
                    d.as_ptr(),
                    phi.as_ptr(),
                    n,
                    mode as u32,
                    knots.as_mut_ptr(),
                    knots.len()
                ),
                TwmrStatus::Ok
            );
            assert_eq!(
                twmr_command_samples(knots.as_ptr(), n, &mut cmd),
                TwmrStatus::Ok
            );
        }
        assert_eq!(cmd.kind, TwmrCommandKind::Samples as u32);
        // The C struct's fields are the core knot's, in its order.
        let heap = Trajectory::samples_with_yaw(&t, &d, &phi, interp).expect("samples");
        let Trajectory::Samples(h) = &heap else {
            panic!("a heap command")
        };
        for (a, b) in knots.iter().zip(h.knots()) {
            assert_eq!((a.t, a.d[0], a.phi[0]), (b.time(), b.position(), b.yaw()));
        }
        assert!(knots[n..].iter().all(|k| *k == TwmrKnot::default()));
        let mut c =
            PfcController::new(RobotParams::from(&model), PfcOptions::default()).expect("pfc");
        let core = core_run(&robot, heap.clone(), Sensing::Exact, ticks, &mut c);
        let abi = abi_run(
            &robot,
            &model,
            ControllerKind::Pfc,
            &[],
            &cmd,
            Sensing::Exact,
            ticks,
        );
        assert_bit_identical(&abi, &core, &format!("{mode:?}, {robot:?}"));
        // It moved and turned: the wheels' torques differ (the yaw loop).
        assert!(abi.iter().any(|t| (t[0] - t[1]).abs() > 1e-3));
    }
}

#[test]
fn bad_samples_and_knots_are_refused_through_the_abi() {
    let (t, d, _) = samples();
    let n = t.len();
    let mut knots = vec![TwmrKnot::default(); n];
    let fit = |t: &[f64], d: &[f64], phi: *const f64, mode: u32, knots: &mut [TwmrKnot]| {
        // SAFETY: the slices' lengths bound what is read and written.
        unsafe {
            twmr_samples_fit(
                t.as_ptr(),
                d.as_ptr(),
                phi,
                t.len().min(d.len()),
                mode,
                knots.as_mut_ptr(),
                knots.len(),
            )
        }
    };
    // Too little room, an unknown interpolation, times not increasing, a
    // non-finite sample, a single sample: refused, nothing written.
    let mut bad_t = t.clone();
    bad_t[5] = bad_t[4];
    let mut bad_d = d.clone();
    bad_d[3] = f64::INFINITY;
    for (tt, dd, mode, room) in [
        (&t, &d, 1, n - 1),
        (&t, &d, 3, n),
        (&bad_t, &d, 1, n),
        (&t, &bad_d, 1, n),
        (&t[..1].to_vec(), &d[..1].to_vec(), 1, n),
    ] {
        assert_eq!(
            fit(tt, dd, null(), mode, &mut knots[..room]),
            TwmrStatus::InvalidArgument
        );
        assert!(knots.iter().all(|k| *k == TwmrKnot::default()));
    }
    // SAFETY: NULL pointers are refused before anything is read.
    unsafe {
        assert_eq!(
            twmr_samples_fit(null(), d.as_ptr(), null(), n, 1, knots.as_mut_ptr(), n),
            TwmrStatus::NullPointer
        );
        assert_eq!(
            twmr_samples_fit(t.as_ptr(), d.as_ptr(), null(), n, 1, null_mut(), n),
            TwmrStatus::NullPointer
        );
    }
    // Knots the fit did not write (all zero times), NULL knots, one knot.
    let mut cmd = paper_command();
    let before = cmd;
    // SAFETY: valid pointers and lengths (or NULL).
    unsafe {
        assert_eq!(
            twmr_command_samples(knots.as_ptr(), n, &mut cmd),
            TwmrStatus::InvalidArgument
        );
        assert_eq!(
            twmr_command_samples(null(), n, &mut cmd),
            TwmrStatus::NullPointer
        );
        assert_eq!(fit(&t, &d, null(), 1, &mut knots), TwmrStatus::Ok);
        assert_eq!(
            twmr_command_samples(knots.as_ptr(), 1, &mut cmd),
            TwmrStatus::InvalidArgument
        );
        assert_eq!(cmd, before, "the command is untouched on error");
        // A reset with a samples command whose knots are NULL is refused too.
        let raw = TwmrCommand {
            kind: TwmrCommandKind::Samples as u32,
            knots: null(),
            n_knots: n,
            ..before
        };
        let mut cs = controller_storage();
        let h = init(&mut cs, &params_default(), "pfc").expect("pfc");
        let x = [0.0; 8];
        assert_eq!(
            twmr_controller_reset(h, &raw, x.as_ptr()),
            TwmrStatus::NullPointer
        );
        twmr_controller_drop(h);
    }
}

#[test]
fn options_set_by_name_are_the_cores_controller_with_pythons_keywords_bit_for_bit() {
    // What a robot with encoders runs, and designs away from the defaults,
    // for each kind, set through the ABI's setters of every kind of value
    // (in an order other than the table's where it does not matter): the
    // core's simulator runs the controller Python builds from the same
    // keywords; the ABI's controller is ticked on the same measurements and
    // must give the same torques to the bit. On the robots other than the
    // reference one, their loads unknown to the models.
    use OptionValue::{Count, Flag, Name, Number, Pair};
    let sensing = [
        ("traction_limit", Number(1.0)),
        ("slip_speed", Number(0.4)),
        ("speed_estimate", Name("fused")),
    ];
    let cases: Vec<(ControllerKind, Vec<(&str, OptionValue<'_>)>)> = vec![
        (
            ControllerKind::Pfc,
            vec![
                ("preset", Name("offset_free")),
                ("t_clrt", Number(0.5)),
                ("n_h", Count(2)),
                ("output_weights", Pair([1.0, 0.3])),
                ("preview", Flag(true)),
            ],
        ),
        (ControllerKind::Cascade, vec![("preset", Name("tuned"))]),
        (
            ControllerKind::Lqr,
            vec![("q_integral", Number(2.0)), ("reference", Name("balanced"))],
        ),
        (
            ControllerKind::Mpc,
            vec![("horizon", Count(10)), ("block", Count(30))],
        ),
    ];
    let command = paper_command();
    let ticks = 3000;
    for (robot, model) in other_robots() {
        let scenario = Scenario::balanced(RobotParams::from(&robot), Trajectory::paper(1.0), 3.0)
            .expect("scenario");
        for (kind, own) in &cases {
            let mut settings = own.clone();
            settings.extend(sensing);
            let mut core = core_controller(*kind, RobotParams::from(&model), &settings);
            let log = simulate(&scenario, core.as_mut()).expect("simulate");
            assert!(
                log.fall_time.is_none() && log.tau.len() == ticks,
                "{kind:?}"
            );
            let mut storage = controller_storage();
            let c = init(&mut storage, &model, kind.name()).expect("init");
            for (name, value) in &settings {
                assert_eq!(set(c, name, *value), TwmrStatus::Ok, "{kind:?} {name}");
            }
            let mut abi = Vec::with_capacity(ticks);
            // SAFETY: a live handle, pointers valid for the sizes given.
            unsafe {
                let x0 = log.measured[0];
                assert_eq!(
                    twmr_controller_reset(c, &command, x0.as_ptr()),
                    TwmrStatus::Ok
                );
                for (t, x) in log.t.iter().zip(&log.measured) {
                    let mut tau = [0.0; 3];
                    assert_eq!(
                        twmr_controller_tick(c, *t, x.as_ptr(), tau.as_mut_ptr()),
                        TwmrStatus::Ok
                    );
                    abi.push(tau);
                }
                let mut info = core::mem::MaybeUninit::<TwmrTickInfo>::uninit();
                assert_eq!(twmr_controller_info(c, info.as_mut_ptr()), TwmrStatus::Ok);
                let info = info.assume_init();
                let last = log.info.last().expect("ticks");
                assert_eq!(
                    (info.load_mass, info.d, info.theta_p, info.gyro_bias),
                    (last.load_mass, last.d, last.theta_p, last.gyro_bias)
                );
                twmr_controller_drop(c);
            }
            assert_bit_identical(&abi, &log.tau_command, &format!("{kind:?}"));
            // The options made a difference: not the defaults' torques.
            let mut default = core_controller(*kind, RobotParams::from(&model), &[]);
            let base = simulate(&scenario, default.as_mut()).expect("simulate");
            assert_ne!(base.tau_command, log.tau_command, "{kind:?}");
        }
    }
}
