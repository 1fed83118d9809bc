//! Sampled commands for the tests of twmr-core and of the C ABI
//! (`crates/twmr-ffi/tests/abi.rs` includes this file).

use twmr_core::command::Trajectory;

/// The paper's trapezoid (50) after a 1 s hold, sampled at
/// `t_i = i * step` for `i = 0..=n` (s), with the yaw profile
/// `phi_i = amplitude * sin(rate * t_i)` (rad): `(t, d, phi)`.
pub fn paper_samples(
    n: u32,
    step: f64,
    (amplitude, rate): (f64, f64),
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let analytic = Trajectory::paper(1.0);
    let t: Vec<f64> = (0..=n).map(|i| f64::from(i) * step).collect();
    let d = t.iter().map(|&ti| analytic.sample(ti).d).collect();
    let phi = t.iter().map(|&ti| amplitude * (rate * ti).sin()).collect();
    (t, d, phi)
}
