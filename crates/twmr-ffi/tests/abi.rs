//! The C ABI called as C would call it, checked against twmr-core directly.

use core::ffi::c_void;
use core::ptr::{null, null_mut};
use twmr::*;
#[path = "../../twmr-core/tests/common/samples.rs"]
mod samples;
use samples::paper_samples;
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::{Interpolation, Trajectory};
use twmr_core::control::Controller;
use twmr_core::lqr::{LqrController, LqrOptions, LqrReference};
use twmr_core::monitor::SpeedEstimate;
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::shared::SharedOptions;
use twmr_core::sim::{simulate, Scenario};
use twmr_core::{RobotParams, Torque};

/// Storage aligned for a double, like the C example's union.
#[repr(C, align(8))]
struct Storage<const N: usize>([u8; N]);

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

fn options_default() -> TwmrControllerOptions {
    let mut o = TwmrControllerOptions {
        kind: 99,
        preset: 99,
        ts: f64::NAN,
        slip_speed: f64::NAN,
        fused_speed: true,
        traction_limit: f64::NAN,
    };
    // SAFETY: a valid out-pointer.
    assert_eq!(
        unsafe { twmr_controller_options_default(&mut o) },
        TwmrStatus::Ok
    );
    o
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
fn bad_pointers_storage_and_options_are_refused_with_codes() {
    let model = params_default();
    let opts = options_default();
    let mut st = Storage::<TWMR_CONTROLLER_STORAGE_SIZE>([0; TWMR_CONTROLLER_STORAGE_SIZE]);
    let base = st.0.as_mut_ptr().cast::<c_void>();
    let mut h: *mut TwmrController = null_mut();
    let size = twmr_controller_size();
    assert!(size <= TWMR_CONTROLLER_STORAGE_SIZE && twmr_controller_align() <= TWMR_STORAGE_ALIGN);
    // SAFETY (all calls below): pointers are NULL or valid for the sizes given.
    unsafe {
        assert_eq!(
            twmr_controller_init(null_mut(), size, &model, &opts, &mut h),
            TwmrStatus::NullPointer
        );
        assert_eq!(
            twmr_controller_init(base, size, null(), &opts, &mut h),
            TwmrStatus::NullPointer
        );
        assert_eq!(
            twmr_controller_init(base, size - 1, &model, &opts, &mut h),
            TwmrStatus::StorageTooSmall
        );
        assert_eq!(
            twmr_controller_init(base.cast::<u8>().add(1).cast(), size, &model, &opts, &mut h),
            TwmrStatus::StorageMisaligned
        );
        let bad_kind = TwmrControllerOptions { kind: 7, ..opts };
        assert_eq!(
            twmr_controller_init(base, size, &model, &bad_kind, &mut h),
            TwmrStatus::InvalidArgument
        );
        let bad_ts = TwmrControllerOptions { ts: 0.0, ..opts };
        assert_eq!(
            twmr_controller_init(base, size, &model, &bad_ts, &mut h),
            TwmrStatus::InvalidArgument
        );
        // The paper preset exists for the PFC only.
        let lqr_paper = TwmrControllerOptions {
            kind: TwmrControllerKind::Lqr as u32,
            preset: TwmrPreset::Paper as u32,
            ..opts
        };
        assert_eq!(
            twmr_controller_init(base, size, &model, &lqr_paper, &mut h),
            TwmrStatus::InvalidArgument
        );
        let bad_model = TwmrRobotParams {
            body_mass: f64::NAN,
            ..model
        };
        assert_eq!(
            twmr_controller_init(base, size, &bad_model, &opts, &mut h),
            TwmrStatus::InvalidParameter
        );
        assert!(h.is_null(), "no handle after a failure");
        assert_eq!(
            twmr_controller_init(base, size, &model, &opts, &mut h),
            TwmrStatus::Ok
        );
        assert_eq!(h.cast::<c_void>(), base);
        let x = [0.0; 8];
        let mut tau = [7.0; 3];
        assert_eq!(
            twmr_controller_tick(h, 0.0, null(), tau.as_mut_ptr()),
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
        twmr_controller_drop(h);
        twmr_controller_drop(null_mut());
        // Every code has a message.
        for code in 0..=9 {
            let m = core::ffi::CStr::from_ptr(twmr_status_message(code));
            assert!(!m.to_bytes().is_empty() && m.to_bytes() != b"unknown status code");
        }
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

/// The closed loop of the C example, in Rust through the ABI.
fn abi_run(
    robot: &TwmrRobotParams,
    model: &TwmrRobotParams,
    kind: u32,
    command: &TwmrCommand,
    ticks: usize,
) -> Vec<[f64; 3]> {
    let mut cs = Storage::<TWMR_CONTROLLER_STORAGE_SIZE>([0; TWMR_CONTROLLER_STORAGE_SIZE]);
    let mut ps = Storage::<TWMR_PLANT_STORAGE_SIZE>([0; TWMR_PLANT_STORAGE_SIZE]);
    let opts = TwmrControllerOptions {
        kind,
        ..options_default()
    };
    let (mut c, mut p) = (null_mut(), null_mut());
    let (mut x, mut hold) = ([0.0; 8], [0.0; 3]);
    let mut out = Vec::with_capacity(ticks);
    // SAFETY: storage and pointers valid for the sizes given.
    unsafe {
        let cp = cs.0.as_mut_ptr().cast();
        let pp = ps.0.as_mut_ptr().cast();
        assert_eq!(
            twmr_plant_init(pp, TWMR_PLANT_STORAGE_SIZE, robot, &mut p),
            TwmrStatus::Ok
        );
        assert_eq!(
            twmr_controller_init(cp, TWMR_CONTROLLER_STORAGE_SIZE, model, &opts, &mut c),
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
            assert_eq!(
                twmr_controller_tick(c, t, x.as_ptr(), tau.as_mut_ptr()),
                TwmrStatus::Ok
            );
            out.push(tau);
            for _ in 0..4 {
                let xp = x.as_mut_ptr();
                assert_eq!(
                    twmr_plant_step(p, xp, tau.as_ptr(), 0.0, 0.0, ts / 4.0, 0, xp),
                    TwmrStatus::Ok
                );
            }
        }
        twmr_controller_drop(c);
        twmr_plant_drop(p);
    }
    out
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

/// The torques of twmr-core's simulator (what twmr.simulate runs) for
/// `robot` balanced at rest following `command` for `ticks` ticks of 1 ms
/// with `controller`.
#[allow(clippy::expect_used)] // a test helper: its failure is the test's
fn core_run(
    robot: &TwmrRobotParams,
    command: Trajectory,
    ticks: usize,
    controller: &mut dyn Controller,
) -> Vec<Torque> {
    let duration = ticks as f64 * 1e-3;
    let scenario =
        Scenario::balanced(RobotParams::from(robot), command, duration).expect("scenario");
    let log = simulate(&scenario, controller).expect("simulate");
    assert_eq!(log.tau.len(), ticks);
    log.tau
}

/// Every tick's torques equal to the bit.
fn assert_bit_identical(abi: &[[f64; 3]], core: &[Torque], what: &str) {
    for (k, (a, b)) in abi.iter().zip(core).enumerate() {
        assert_eq!(
            a.map(f64::to_bits),
            [b[0].to_bits(), b[1].to_bits(), b[2].to_bits()],
            "{what} tick {k}"
        );
    }
}

#[test]
fn the_abi_loop_reproduces_the_core_simulator_bit_for_bit_on_another_robot() {
    // Robots other than the reference one with a load the controller does
    // not know: the loop of controller ticks and RK4 plant substeps through
    // the C ABI computes the same torques, to the bit, as twmr-core's
    // simulator (which twmr.simulate runs), because both do the same
    // floating-point operations in the same order.
    let ticks = 3000; // 3 s: the hold, the load latch and 2 s of the trapezoid
    for ((robot, model), kind) in other_robots()
        .into_iter()
        .flat_map(|r| [(r, TwmrControllerKind::Pfc), (r, TwmrControllerKind::Lqr)])
    {
        let core_model = RobotParams::from(&model);
        let abi = abi_run(&robot, &model, kind as u32, &paper_command(), ticks);
        let mut controller: Box<dyn Controller> = match kind {
            TwmrControllerKind::Pfc => {
                Box::new(PfcController::new(core_model, PfcOptions::default()).expect("pfc"))
            }
            _ => Box::new(LqrController::new(core_model, LqrOptions::default()).expect("lqr")),
        };
        let core = core_run(&robot, Trajectory::paper(1.0), ticks, controller.as_mut());
        assert_bit_identical(&abi, &core, &format!("{kind:?}, {robot:?}"));
        // And it balanced: torques moved, the load was carried.
        assert!(abi.iter().any(|t| t[0] != 0.0));
    }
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
        let core = core_run(&robot, heap.clone(), ticks, &mut c);
        let abi = abi_run(&robot, &model, TwmrControllerKind::Pfc as u32, &cmd, ticks);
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
        let mut cs = Storage::<TWMR_CONTROLLER_STORAGE_SIZE>([0; TWMR_CONTROLLER_STORAGE_SIZE]);
        let mut h = null_mut();
        let (model, opts) = (params_default(), options_default());
        assert_eq!(
            twmr_controller_init(
                cs.0.as_mut_ptr().cast(),
                TWMR_CONTROLLER_STORAGE_SIZE,
                &model,
                &opts,
                &mut h
            ),
            TwmrStatus::Ok
        );
        let x = [0.0; 8];
        assert_eq!(
            twmr_controller_reset(h, &raw, x.as_ptr()),
            TwmrStatus::NullPointer
        );
        twmr_controller_drop(h);
    }
}

// The robust presets and the sensing options (`TWMR_PRESET_ROBUST`,
// `slip_speed`, `fused_speed`, `traction_limit`): what a firmware gets is the
// controller Python builds with the same options, tick for tick.

/// What a robot with wheel encoders runs (docs/faults.md).
fn sensing(mut s: SharedOptions) -> SharedOptions {
    s.monitor.slip_speed = 0.3;
    s.monitor.speed_estimate = SpeedEstimate::Fused;
    s.traction_limit = 1.0;
    s
}

#[allow(clippy::expect_used)] // a test helper: a failed construction fails the test
fn core_controller(kind: TwmrControllerKind, model: RobotParams) -> Box<dyn Controller> {
    match kind {
        TwmrControllerKind::Pfc => {
            let mut o = PfcOptions::offset_free();
            o.shared = sensing(o.shared);
            Box::new(PfcController::new(model, o).expect("pfc"))
        }
        TwmrControllerKind::Cascade => {
            let mut o = CascadeOptions::tuned();
            o.shared = sensing(o.shared);
            Box::new(CascadeController::new(model, o).expect("cascade"))
        }
        TwmrControllerKind::Lqr => {
            let mut o = LqrOptions {
                reference: LqrReference::Inversion,
                ..LqrOptions::default()
            };
            o.shared = sensing(o.shared);
            Box::new(LqrController::new(model, o).expect("lqr"))
        }
    }
}

#[test]
fn the_robust_preset_with_sensing_options_is_the_cores_controller_bit_for_bit() {
    // The robots other than the reference one, their loads unknown to the
    // models: the core's simulator runs the core's controller; the ABI's
    // controller, built from the preset and the three options, is ticked on
    // the same measurements and must give the same torques to the bit (the
    // same options make the same floating-point operations).
    let command = paper_command();
    let ticks = 4000; // the hold, the latch, the first corner of the trapezoid
    for (robot, model) in other_robots() {
        let scenario = Scenario::balanced(RobotParams::from(&robot), Trajectory::paper(1.0), 4.0)
            .expect("scenario");
        for kind in [
            TwmrControllerKind::Pfc,
            TwmrControllerKind::Cascade,
            TwmrControllerKind::Lqr,
        ] {
            let mut core = core_controller(kind, RobotParams::from(&model));
            let log = simulate(&scenario, core.as_mut()).expect("simulate");
            assert!(
                log.fall_time.is_none() && log.tau.len() == ticks,
                "{kind:?}"
            );
            let opts = TwmrControllerOptions {
                kind: kind as u32,
                preset: TwmrPreset::Robust as u32,
                slip_speed: 0.3,
                fused_speed: true,
                traction_limit: 1.0,
                ..options_default()
            };
            let mut storage =
                Storage::<TWMR_CONTROLLER_STORAGE_SIZE>([0; TWMR_CONTROLLER_STORAGE_SIZE]);
            let (mut c, mut abi) = (null_mut(), Vec::with_capacity(ticks));
            // SAFETY: storage, options and pointers valid for the sizes given.
            unsafe {
                let sp = storage.0.as_mut_ptr().cast();
                let n = TWMR_CONTROLLER_STORAGE_SIZE;
                assert_eq!(
                    twmr_controller_init(sp, n, &model, &opts, &mut c),
                    TwmrStatus::Ok
                );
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
                twmr_controller_drop(c);
            }
            assert_bit_identical(&abi, &log.tau, &format!("{kind:?}"));
        }
    }
}

#[test]
fn bad_sensing_options_are_refused() {
    let mut storage = Storage::<TWMR_CONTROLLER_STORAGE_SIZE>([0; TWMR_CONTROLLER_STORAGE_SIZE]);
    let model = TwmrRobotParams::from(&RobotParams::default());
    let base = options_default();
    // The defaults: no slip detection, the measured speed, no traction
    // bound, as in Python.
    assert!(base.slip_speed.is_infinite() && base.traction_limit.is_infinite());
    assert!(!base.fused_speed);
    let bad = [
        TwmrControllerOptions {
            slip_speed: f64::NAN,
            ..base
        },
        TwmrControllerOptions {
            slip_speed: 0.0,
            ..base
        },
        TwmrControllerOptions {
            traction_limit: -1.0,
            ..base
        },
        TwmrControllerOptions { preset: 3, ..base },
        TwmrControllerOptions {
            kind: TwmrControllerKind::Cascade as u32,
            preset: TwmrPreset::Paper as u32,
            ..base
        },
    ];
    for o in bad {
        let mut c = null_mut();
        // SAFETY: valid storage and pointers.
        let status = unsafe {
            twmr_controller_init(
                storage.0.as_mut_ptr().cast(),
                TWMR_CONTROLLER_STORAGE_SIZE,
                &model,
                &o,
                &mut c,
            )
        };
        assert_eq!(status, TwmrStatus::InvalidArgument, "{o:?}");
        assert!(c.is_null());
    }
}
