//! One plant step through the C ABI (`twmr_plant_step`), against the core,
//! over arbitrary inputs: raw `f64` states, torques, pushes and steps
//! (NaN, infinities and 1e308 included) or values near the operating range,
//! either integrator, robots of a plausible range.
//!
//! Asserted: no panic; the call returns `TWMR_STATUS_OK` exactly when the
//! core's `check_step` accepts the inputs and the step's result is finite,
//! and then writes the core's state bit for bit; `TWMR_STATUS_NON_FINITE`
//! or `TWMR_STATUS_INVALID_ARGUMENT` for what `check_step` refuses;
//! `TWMR_STATUS_NON_FINITE_RESULT` for finite inputs the model cannot
//! integrate (a torque of 1e308 N m), which before returned an all-NaN
//! state as OK. On any error the output is left as it was.
#![no_main]

#[path = "../common/mod.rs"]
mod common;

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use twmr::{
    twmr_plant_init, twmr_plant_size, TwmrIntegrator, TwmrPlant, TwmrRobotParams, TwmrStatus,
};
use twmr_core::plant::{check_result, check_step, External, Integrator, Plant, State, Torque};

#[derive(Arbitrary, Debug)]
enum Value {
    Raw(f64),
    Near(i8),
    Huge(u8),
}

impl Value {
    fn get(&self, scale: f64) -> f64 {
        match *self {
            Value::Raw(v) => v,
            Value::Near(k) => scale * f64::from(k) / 32.0,
            Value::Huge(e) => 10f64.powi(i32::from(e) + 50) * if e % 2 == 0 { 1.0 } else { -1.0 },
        }
    }
}

#[derive(Arbitrary, Debug)]
struct Input {
    robot: common::RobotSpec,
    state: [Value; 8],
    tau: [Value; 3],
    push: [Value; 2],
    dt: Value,
    euler: bool,
}

#[repr(C, align(16))]
struct Storage([u8; 4096]);

fuzz_target!(|input: Input| {
    let params = input.robot.params();
    let Ok(plant) = Plant::new(params) else {
        return;
    };
    let x: [f64; 8] = core::array::from_fn(|i| input.state[i].get(if i < 4 { 1.0 } else { 5.0 }));
    let tau: [f64; 3] = core::array::from_fn(|i| input.tau[i].get(2.0));
    let (push_force, push_height) = (input.push[0].get(50.0), input.push[1].get(0.5));
    let dt = input.dt.get(1e-3).abs();
    let (method, integrator) = if input.euler {
        (
            Integrator::SemiImplicitEuler,
            TwmrIntegrator::SemiImplicitEuler,
        )
    } else {
        (Integrator::Rk4, TwmrIntegrator::Rk4)
    };
    let ext = External {
        push_force,
        push_height,
    };
    let t = Torque::from(tau);
    let want = check_step(&x, &t, &ext, dt).and_then(|()| {
        let next = plant.step(&State::from(x), &t, &ext, dt, method);
        check_result(next.as_slice()).map(|()| next)
    });

    let mut storage = Storage([0; 4096]);
    assert!(twmr_plant_size() <= storage.0.len());
    let c_params = TwmrRobotParams::from(&params);
    let mut handle: *mut TwmrPlant = core::ptr::null_mut();
    let mut out = [7.0f64; 8];
    // SAFETY: valid storage, parameters, and arrays of the sizes the calls read and write.
    let status = unsafe {
        assert_eq!(
            twmr_plant_init(
                storage.0.as_mut_ptr().cast(),
                storage.0.len(),
                &c_params,
                &mut handle
            ),
            TwmrStatus::Ok
        );
        twmr::twmr_plant_step(
            handle,
            x.as_ptr(),
            tau.as_ptr(),
            push_force,
            push_height,
            dt,
            integrator as u32,
            out.as_mut_ptr(),
        )
    };
    match want {
        Ok(next) => {
            assert_eq!(status, TwmrStatus::Ok);
            assert!(out.iter().all(|v| v.is_finite()));
            assert_eq!(
                out.map(f64::to_bits),
                core::array::from_fn(|i| next[i].to_bits())
            );
        }
        Err(e) => {
            assert_eq!(status, TwmrStatus::from(e.clone()), "{e:?}");
            assert_ne!(status, TwmrStatus::Ok);
            assert_eq!(out, [7.0; 8], "an error wrote the output");
        }
    }
    // SAFETY: a live handle, dropped once.
    unsafe { twmr::twmr_plant_drop(handle) };
});
