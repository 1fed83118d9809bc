//! The robust presets and the sensing options through the C ABI
//! (`TWMR_PRESET_ROBUST`, `slip_speed`, `speed_estimate`, `traction_limit`):
//! what a firmware gets is the controller Python builds with the same
//! options, tick for tick.

use core::ptr::null_mut;
use twmr::*;
use twmr_core::cascade::{CascadeController, CascadeOptions};
use twmr_core::command::Trajectory;
use twmr_core::control::Controller;
use twmr_core::lqr::{LqrController, LqrOptions, LqrReference};
use twmr_core::monitor::SpeedEstimate;
use twmr_core::pfc::{PfcController, PfcOptions};
use twmr_core::shared::SharedOptions;
use twmr_core::sim::{simulate, Scenario, SimConfig};
use twmr_core::{Plant, RobotParams};

#[repr(C, align(8))]
struct Storage([u8; TWMR_CONTROLLER_STORAGE_SIZE]);

fn options_default() -> TwmrControllerOptions {
    let mut o = core::mem::MaybeUninit::<TwmrControllerOptions>::uninit();
    // SAFETY: a valid out-pointer.
    assert_eq!(
        unsafe { twmr_controller_options_default(o.as_mut_ptr()) },
        TwmrStatus::Ok
    );
    // SAFETY: written by the call above.
    unsafe { o.assume_init() }
}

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
    // A robot other than the reference one (a heavier body), 2 kg unknown to
    // the model: the core's simulator runs the core's controller; the ABI's
    // controller, built from the preset and the three options, is ticked on
    // the same measurements and must give the same torques to the bit (the
    // same options make the same floating-point operations).
    let truth = RobotParams {
        body_mass: 12.0,
        load_mass: 2.0,
        ..RobotParams::default()
    };
    let model = RobotParams {
        load_mass: 0.0,
        ..truth
    };
    let (x0, _) = Plant::new(truth)
        .expect("plant")
        .equilibrium(None, core::f64::consts::FRAC_PI_2)
        .expect("equilibrium");
    let ticks = 4000; // the hold, the latch, the first corner of the trapezoid
    let scenario = Scenario {
        params: truth,
        initial_state: x0,
        command: Trajectory::paper(1.0),
        duration: ticks as f64 * 1e-3,
        events: Vec::new(),
        config: SimConfig::default(),
    };
    let c_model = TwmrRobotParams::from(&model);
    let mut command = core::mem::MaybeUninit::<TwmrCommand>::uninit();
    // SAFETY: a valid out-pointer.
    assert_eq!(
        unsafe { twmr_command_paper(1.0, command.as_mut_ptr()) },
        TwmrStatus::Ok
    );
    // SAFETY: written by the call above.
    let command = unsafe { command.assume_init() };
    for kind in [
        TwmrControllerKind::Pfc,
        TwmrControllerKind::Cascade,
        TwmrControllerKind::Lqr,
    ] {
        let mut core = core_controller(kind, model);
        let log = simulate(&scenario, core.as_mut()).expect("simulate");
        assert!(log.fall_time.is_none(), "{kind:?}");
        let opts = TwmrControllerOptions {
            kind: kind as u32,
            preset: TwmrPreset::Robust as u32,
            slip_speed: 0.3,
            speed_estimate: TwmrSpeedEstimate::Fused as u32,
            traction_limit: 1.0,
            ..options_default()
        };
        let mut storage = Storage([0; TWMR_CONTROLLER_STORAGE_SIZE]);
        let mut c = null_mut();
        // SAFETY: storage, options and pointers valid for the sizes given.
        unsafe {
            let sp = storage.0.as_mut_ptr().cast();
            let n = TWMR_CONTROLLER_STORAGE_SIZE;
            assert_eq!(
                twmr_controller_init(sp, n, &c_model, &opts, &mut c),
                TwmrStatus::Ok
            );
            assert_eq!(
                twmr_controller_reset(c, &command, x0.as_ptr()),
                TwmrStatus::Ok
            );
            for k in 0..ticks {
                let mut tau = [0.0; 3];
                let t = log.t[k];
                let x = log.measured[k];
                assert_eq!(
                    twmr_controller_tick(c, t, x.as_ptr(), tau.as_mut_ptr()),
                    TwmrStatus::Ok
                );
                let b = log.tau[k];
                assert_eq!(
                    tau.map(f64::to_bits),
                    [b[0].to_bits(), b[1].to_bits(), b[2].to_bits()],
                    "{kind:?} tick {k}"
                );
            }
            twmr_controller_drop(c);
        }
    }
}

#[test]
fn bad_sensing_options_are_refused() {
    let mut storage = Storage([0; TWMR_CONTROLLER_STORAGE_SIZE]);
    let model = TwmrRobotParams::from(&RobotParams::default());
    let base = options_default();
    // The defaults: no slip detection, the measured speed, no traction
    // bound, as in Python.
    assert!(base.slip_speed.is_infinite() && base.traction_limit.is_infinite());
    assert_eq!(base.speed_estimate, TwmrSpeedEstimate::Encoders as u32);
    let bad = [
        TwmrControllerOptions {
            speed_estimate: 2,
            ..base
        },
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
