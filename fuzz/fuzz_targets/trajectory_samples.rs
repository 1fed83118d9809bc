//! `Trajectory::samples` / `samples_with_yaw` (command.rs): the fit of a
//! command through samples `(t_i, d_i[, phi_i])`, the numbers behind a
//! command CSV file or a waypoint list, and sampling the result.
//!
//! Inputs: up to 64 samples, either raw `f64` triples (any value) or
//! structured ones (increasing times from positive steps of 1 us to 65 s,
//! positions and yaw from `i16`, a scale from 1e-6 to 1e12); up to 64 query
//! times (raw `f64`, or within the samples' span).
//!
//! Asserted: no panic; a refusal is a `Shape` or `InvalidArgument` error;
//! an accepted command, sampled at every finite time, gives a finite
//! position, velocity, acceleration, yaw and yaw rate (the controller
//! samples it every tick and divides nothing by it); it passes through its
//! samples; before the first and after the last sample it is at rest at the
//! first and last sample; linear and PCHIP (monotone) never leave the range
//! of the samples.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use twmr_core::command::{Interpolation, Trajectory};
use twmr_core::CoreError;

#[derive(Arbitrary, Debug)]
enum Samples {
    Raw(Vec<(f64, f64, f64)>),
    /// `(dt in us, d, phi)`; `t_0 = first dt`.
    Structured {
        scale: u8,
        points: Vec<(u32, i16, i16)>,
    },
}

#[derive(Arbitrary, Debug)]
struct Input {
    interpolation: u8,
    with_yaw: bool,
    samples: Samples,
    /// Raw query times, and fractions of the span.
    raw_times: Vec<f64>,
    span_times: Vec<u16>,
}

fn check_range(what: &str, v: f64, lo: f64, hi: f64, tol: f64) {
    assert!(
        v >= lo - tol && v <= hi + tol,
        "{what} = {v} outside the samples' range [{lo}, {hi}]"
    );
}

fuzz_target!(|input: Input| {
    let mode = [
        Interpolation::Linear,
        Interpolation::Pchip,
        Interpolation::Spline,
    ][usize::from(input.interpolation % 3)];
    let (mut t, mut d, mut phi) = (Vec::new(), Vec::new(), Vec::new());
    match &input.samples {
        Samples::Raw(v) => {
            for &(a, b, c) in v.iter().take(64) {
                t.push(a);
                d.push(b);
                phi.push(c);
            }
        }
        Samples::Structured { scale, points } => {
            let s = 10f64.powi(i32::from(scale % 19) - 6);
            let mut now = 0.0;
            for &(dt, a, b) in points.iter().take(64) {
                now += f64::from(dt % 65_000_000 + 1) * 1e-6;
                t.push(now);
                d.push(f64::from(a) * s);
                phi.push(f64::from(b) * 1e-3);
            }
        }
    }
    let made = if input.with_yaw {
        Trajectory::samples_with_yaw(&t, &d, &phi, mode)
    } else {
        Trajectory::samples(&t, &d, mode)
    };
    let c = match made {
        Ok(c) => c,
        Err(CoreError::Shape { .. } | CoreError::InvalidArgument { .. }) => return,
        Err(e) => panic!("unexpected error kind: {e:?}"),
    };
    assert_eq!(c.validate(), Ok(()));
    let n = t.len();
    let range = |v: &[f64]| {
        v.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            })
    };
    let (d_lo, d_hi) = range(&d);
    let (p_lo, p_hi) = range(&phi);
    // Rounding: a few ulps of the largest sample for linear and PCHIP
    // (their slopes are bounded by the samples' own) and at the spline's
    // ends (Trajectory::samples refuses a fit that does not end within
    // FIT_END_TOLERANCE, 1e-9 of the largest sample plus 1e-12, of its last
    // sample). The 1e-12 (a picometre or picoradian, far below anything
    // physical) covers underflow: with samples near 1e-262 the cubic's
    // terms are subnormal.
    let (rel, abs) = twmr_core::command::FIT_END_TOLERANCE;
    let d_tol = rel * d_lo.abs().max(d_hi.abs()) + abs;
    let p_tol = rel * p_lo.abs().max(p_hi.abs()) + abs;
    let span = t[n - 1] - t[0];
    let times = input
        .raw_times
        .iter()
        .copied()
        .take(64)
        .chain(
            input
                .span_times
                .iter()
                .take(64)
                .map(|&f| t[0] + span * f64::from(f) / 65535.0),
        )
        .chain(t.iter().copied())
        .filter(|x| x.is_finite());
    for x in times {
        let s = c.sample(x);
        assert!(
            [s.d, s.d_dot, s.d_ddot, s.phi, s.phi_dot]
                .iter()
                .all(|v| v.is_finite()),
            "non-finite command at t = {x}: {s:?}"
        );
        if x <= t[0] || x >= t[n - 1] {
            let (d_end, p_end) = if x <= t[0] {
                (d[0], phi[0])
            } else {
                (d[n - 1], phi[n - 1])
            };
            assert!((s.d - d_end).abs() <= d_tol, "{} at rest off {d_end}", s.d);
            assert_eq!((s.d_dot, s.d_ddot, s.phi_dot), (0.0, 0.0, 0.0));
            if input.with_yaw {
                assert!(
                    (s.phi - p_end).abs() <= p_tol,
                    "yaw {} at rest off {p_end}",
                    s.phi
                );
            }
        }
        if let Some(i) = t.iter().position(|&ti| ti == x) {
            assert!(
                (s.d - d[i]).abs() <= d_tol,
                "{} at sample {i} is not {}",
                s.d,
                d[i]
            );
        }
        if mode != Interpolation::Spline {
            check_range("d", s.d, d_lo, d_hi, d_tol);
            if input.with_yaw {
                check_range("phi", s.phi, p_lo, p_hi, p_tol);
            }
        }
    }
});
