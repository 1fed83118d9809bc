//! Command trajectories for the translational position `d` (and yaw).
//!
//! The paper's command (50) is the position of a trapezoidal velocity profile:
//! accelerate at 1.5 m/s^2 for 5 s, cruise at 7.5 m/s for 5 s, decelerate for
//! 5 s, and stand at 75 m. Here a trajectory may start after a hold phase
//! (`start`, s), during which the command stays at its initial value; the
//! paper scenario uses it to let the observers settle (documented there).
//!
//! A command can also be given by samples `(t_i, d_i)` (waypoints, or a
//! recorded trajectory): the fit computes a piecewise cubic once, one
//! [`Knot`] per sample, and sampling it is a binary search and a Horner
//! evaluation, with no allocation (the PFC samples its command at every
//! coincidence point of every tick). Samples may carry a yaw profile
//! `phi_v(t_i)` too: a turning command. Two ways to hold the knots, with the
//! same fit ([`fit_knots`]) and the same evaluation, hence bit-identical
//! commands for the same samples:
//!
//! - with `std`, [`Trajectory::samples`] / [`Trajectory::samples_with_yaw`]
//!   fit into a shared heap buffer (an `Arc`, what the Python package uses);
//! - without a heap (`no_std`, firmware, the C ABI), [`fit_knots`] fits into
//!   storage the caller provides (a `static` array of fixed capacity, or
//!   [`knots`] at compile time) and [`Trajectory::from_knots`] follows it
//!   ([`Trajectory::StaticSamples`], which borrows the `'static` knots).

use crate::error::{ensure, CoreError};
#[cfg(feature = "std")]
use std::sync::Arc;
#[cfg(feature = "std")]
use std::vec;

/// Position, velocity and acceleration of the command at one instant
/// (m, m/s, m/s^2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CommandSample {
    /// `d^cmd` (m).
    pub d: f64,
    /// `d'^cmd` (m/s).
    pub d_dot: f64,
    /// `d''^cmd` (m/s^2).
    pub d_ddot: f64,
    /// `phi_v^cmd` (rad); zero in the paper, eq. (48).
    pub phi: f64,
    /// `phi_v'^cmd` (rad/s), the derivative command of the yaw PD (48);
    /// zero in the paper. Nonzero only for samples with a yaw profile
    /// ([`Trajectory::samples_with_yaw`]).
    pub phi_dot: f64,
}

/// A command for `d` (the yaw command is zero, eq. 48, except for samples
/// with a yaw profile).
///
/// `Clone` but not `Copy`: a [`Trajectory::Samples`] command shares its
/// samples (an `Arc`), so cloning it is cheap and allocation-free; a
/// [`Trajectory::StaticSamples`] command borrows them.
#[derive(Clone, Debug, PartialEq)]
pub enum Trajectory {
    /// Stand still at `d = 0`.
    Hold,
    /// A step to `distance` (m) at `start` (s).
    Step {
        /// Step time (s).
        start: f64,
        /// Target (m).
        distance: f64,
    },
    /// A trapezoidal velocity profile, eq. (50) with the defaults of
    /// [`Trajectory::paper`]: accelerate at `accel` (m/s^2) for `t_accel`,
    /// cruise for `t_cruise`, decelerate at `accel` for `t_accel`, then stand.
    Trapezoid {
        /// Start of the motion (s); the command is 0 before it.
        start: f64,
        /// Acceleration (m/s^2).
        accel: f64,
        /// Duration of the acceleration and deceleration phases (s).
        t_accel: f64,
        /// Duration of the cruise (s).
        t_cruise: f64,
    },
    /// Interpolated samples `(t_i, d_i)` on the heap; build it with
    /// [`Trajectory::samples`].
    #[cfg(feature = "std")]
    Samples(Sampled),
    /// Interpolated samples in `'static` storage the caller owns (no heap,
    /// also without `std`); build it with [`fit_knots`] (or [`knots`]) and
    /// [`Trajectory::from_knots`]. The same command as
    /// [`Trajectory::Samples`] for the same samples, bit for bit.
    StaticSamples(StaticSamples),
}

/// How [`Trajectory::samples`] interpolates between samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Straight lines: `d'` is piecewise constant and `d''` is zero, so the
    /// pitch command (49) gets no acceleration feedforward.
    Linear,
    /// Monotone piecewise cubic Hermite (Fritsch-Carlson, as in PCHIP): `d`
    /// and `d'` continuous, no overshoot between samples (a repeated value is
    /// a standstill), `d''` piecewise linear with jumps at the samples.
    Pchip,
    /// Cubic spline: `d`, `d'` and `d''` continuous; it may overshoot
    /// between sparse waypoints.
    Spline,
}

impl Interpolation {
    /// The accepted names, for messages.
    pub const NAMES: &'static str = "linear, pchip, spline";

    /// The mode named `name` (`"linear"`, `"pchip"`, `"spline"`).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "linear" => Some(Self::Linear),
            "pchip" => Some(Self::Pchip),
            "spline" => Some(Self::Spline),
            _ => None,
        }
    }

    /// The name of the mode.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Linear => "linear",
            Self::Pchip => "pchip",
            Self::Spline => "spline",
        }
    }
}

/// One sample of a fitted piecewise cubic: the sample time and the cubic's
/// coefficients on the segment that starts there, for `d` and for the yaw.
///
/// On `[t_i, t_{i+1}]`, `d = c0 + c1 s + c2 s^2 + c3 s^3` with `s = t - t_i`
/// (and the same for `phi_v`). The last knot holds the final value at rest
/// (`[d_n, 0, 0, 0]`). Before the first sample the command is `d_0`, after
/// the last `d_n`, both at rest. With [`Interpolation::Pchip`] and
/// [`Interpolation::Spline`] the slopes at the first and last sample are
/// zero: the command starts and ends at rest.
///
/// 72 bytes, `#[repr(C)]` (the C ABI's `TwmrKnot` has the same layout).
/// Only [`fit_knots`] writes one; [`Knot::ZERO`] fills storage before.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Knot {
    t: f64,
    d: [f64; 4],
    phi: [f64; 4],
}

impl Knot {
    /// An empty knot, to initialize storage (`[Knot::ZERO; N]`).
    pub const ZERO: Self = Self {
        t: 0.0,
        d: [0.0; 4],
        phi: [0.0; 4],
    };

    /// The sample time `t_i` (s).
    pub const fn time(&self) -> f64 {
        self.t
    }

    /// The sampled position `d_i` (m).
    pub const fn position(&self) -> f64 {
        self.d[0]
    }

    /// The sampled yaw `phi_v(t_i)` (rad); 0 without a yaw profile.
    pub const fn yaw(&self) -> f64 {
        self.phi[0]
    }

    /// Whether every number in it is finite.
    fn is_finite(&self) -> bool {
        self.t.is_finite()
            && self.d.iter().all(|c| c.is_finite())
            && self.phi.iter().all(|c| c.is_finite())
    }
}

/// `t[i + 1] - t[i]`.
const fn step(t: &[f64], i: usize) -> f64 {
    t[i + 1] - t[i]
}

/// The slope of the samples on segment `i`.
const fn secant(t: &[f64], y: &[f64], i: usize) -> f64 {
    (y[i + 1] - y[i]) / step(t, i)
}

/// The coefficients of one channel of a knot (`d`, or the yaw).
const fn channel(k: &mut Knot, yaw: bool) -> &mut [f64; 4] {
    if yaw {
        &mut k.phi
    } else {
        &mut k.d
    }
}

/// Why samples were refused: the fields of a [`CoreError`], in a `Copy`
/// type (a `const fn` cannot drop a `CoreError`, which has a destructor with
/// `std`).
#[derive(Clone, Copy)]
enum Refusal {
    Shape {
        name: &'static str,
        expected: usize,
        got: usize,
    },
    Invalid {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
}

impl Refusal {
    const fn into_error(self) -> CoreError {
        match self {
            Self::Shape {
                name,
                expected,
                got,
            } => CoreError::Shape {
                name,
                expected,
                got,
            },
            Self::Invalid {
                name,
                value,
                expected,
            } => CoreError::InvalidArgument {
                name,
                value,
                expected,
            },
        }
    }
}

/// The largest sample value accepted, `|d_i|` (m) and `|phi_i|` (rad):
/// 1e9, a million kilometres. Far beyond it the monotone fit's products of
/// slopes lose the samples' range (fuzzing found a PCHIP yaw of -5.9e270 rad
/// between samples of 1e-307 and 3e267 rad,
/// fuzz/fuzz_targets/trajectory_samples.rs).
pub const MAX_SAMPLE_VALUE: f64 = 1e9;

/// [`Refusal::Shape`] unless the array `name` has `len == n` entries.
const fn check_len(name: &'static str, len: usize, n: usize) -> Result<(), Refusal> {
    if len == n {
        Ok(())
    } else {
        Err(Refusal::Shape {
            name,
            expected: n,
            got: len,
        })
    }
}

/// [`Refusal::Invalid`] for the first of `v` that is NaN or beyond
/// [`MAX_SAMPLE_VALUE`].
const fn check_values(
    name: &'static str,
    v: &[f64],
    expected: &'static str,
) -> Result<(), Refusal> {
    let mut i = 0;
    while i < v.len() {
        if v[i].is_nan() || v[i].abs() > MAX_SAMPLE_VALUE {
            return Err(Refusal::Invalid {
                name,
                value: v[i],
                expected,
            });
        }
        i += 1;
    }
    Ok(())
}

/// The checks of [`Trajectory::samples`] and [`Trajectory::samples_with_yaw`]
/// (in that order: the yaw's first).
const fn check_samples(t: &[f64], d: &[f64], phi: Option<&[f64]>) -> Result<(), Refusal> {
    let n = t.len();
    if let Some(p) = phi {
        if let Err(e) = check_len("phi", p.len(), n) {
            return Err(e);
        }
        let yaw = "finite yaw angles within +-1e9 rad (MAX_SAMPLE_VALUE)";
        if let Err(e) = check_values("phi", p, yaw) {
            return Err(e);
        }
    }
    if let Err(e) = check_len("d", d.len(), n) {
        return Err(e);
    }
    if n < 2 {
        return Err(Refusal::Invalid {
            name: "t",
            value: n as f64,
            expected: "at least 2 samples",
        });
    }
    let positions = "finite positions within +-1e9 m (MAX_SAMPLE_VALUE)";
    if let Err(e) = check_values("d", d, positions) {
        return Err(e);
    }
    if !(t[0].is_finite() && t[0] >= 0.0) {
        return Err(Refusal::Invalid {
            name: "t",
            value: t[0],
            expected: "a finite first time >= 0 s",
        });
    }
    let mut i = 1;
    while i < n {
        if !(t[i].is_finite() && t[i] > t[i - 1]) {
            return Err(Refusal::Invalid {
                name: "t",
                value: t[i],
                expected: "finite, strictly increasing times",
            });
        }
        i += 1;
    }
    Ok(())
}

/// Check samples as [`fit_knots`] does, without fitting: the errors of
/// [`Trajectory::samples_with_yaw`] (or [`Trajectory::samples`] without
/// `phi`).
///
/// # Errors
/// As [`Trajectory::samples_with_yaw`].
pub fn validate_samples(t: &[f64], d: &[f64], phi: Option<&[f64]>) -> Result<(), CoreError> {
    check_samples(t, d, phi).map_err(Refusal::into_error)
}

/// Slopes of the monotone cubic at the samples (Fritsch-Carlson with the
/// weighted harmonic mean of PCHIP; zero at the ends), into `c1`.
const fn pchip_slopes(t: &[f64], y: &[f64], out: &mut [Knot], yaw: bool) {
    let n = t.len();
    let mut i = 1;
    while i + 1 < n {
        let (d0, d1) = (secant(t, y, i - 1), secant(t, y, i));
        if d0 * d1 > 0.0 {
            let w1 = 2.0 * step(t, i) + step(t, i - 1);
            let w2 = step(t, i) + 2.0 * step(t, i - 1);
            channel(&mut out[i], yaw)[1] = (w1 + w2) / (w1 / d0 + w2 / d1);
        }
        i += 1;
    }
}

/// Slopes of the cubic spline with zero end slopes (clamped at rest), into
/// `c1`: the tridiagonal system of `d''` continuity, solved by the Thomas
/// algorithm, with the diagonal and right-hand side of interior row `j` kept
/// in `c2`, `c3` of knot `j + 1` meanwhile (no scratch memory).
const fn spline_slopes(t: &[f64], y: &[f64], out: &mut [Knot], yaw: bool) {
    let n = t.len();
    if n < 3 {
        return;
    }
    // Unknowns m_1 .. m_{n-2}; row i (1-based interior index):
    // h_i m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_{i-1} m_{i+1}
    //   = 3 (h_i delta_{i-1} + h_{i-1} delta_i), with m_0 = m_{n-1} = 0.
    let k = n - 2;
    let mut i = 1;
    while i + 1 < n {
        let c = channel(&mut out[i], yaw);
        c[2] = 2.0 * (step(t, i - 1) + step(t, i));
        c[3] = 3.0 * (step(t, i) * secant(t, y, i - 1) + step(t, i - 1) * secant(t, y, i));
        i += 1;
    }
    // Row j has lower coefficient h_{j+1} (j >= 1) and upper h_j (j < k - 1).
    let mut j = 1;
    while j < k {
        let [_, _, diag_prev, rhs_prev] = *channel(&mut out[j], yaw);
        let w = step(t, j + 1) / diag_prev;
        let c = channel(&mut out[j + 1], yaw);
        c[2] -= w * step(t, j - 1);
        c[3] -= w * rhs_prev;
        j += 1;
    }
    let c = channel(&mut out[k], yaw);
    c[1] = c[3] / c[2];
    let mut j = k - 1;
    while j > 0 {
        j -= 1;
        let m_next = channel(&mut out[j + 2], yaw)[1];
        let c = channel(&mut out[j + 1], yaw);
        c[1] = (c[3] - step(t, j) * m_next) / c[2];
    }
}

/// The piecewise cubic through `(t_i, y_i)` (checked by the caller) into one
/// channel of `out[..n]`.
const fn fit_channel(
    t: &[f64],
    y: &[f64],
    interpolation: Interpolation,
    out: &mut [Knot],
    yaw: bool,
) {
    let n = t.len();
    let mut i = 0;
    while i < n {
        *channel(&mut out[i], yaw) = [0.0; 4];
        i += 1;
    }
    match interpolation {
        Interpolation::Linear => {
            let mut i = 0;
            while i + 1 < n {
                *channel(&mut out[i], yaw) = [y[i], secant(t, y, i), 0.0, 0.0];
                i += 1;
            }
        }
        Interpolation::Pchip | Interpolation::Spline => {
            if matches!(interpolation, Interpolation::Pchip) {
                pchip_slopes(t, y, out, yaw);
            } else {
                spline_slopes(t, y, out, yaw);
            }
            let mut i = 0;
            while i + 1 < n {
                let (hi, de) = (step(t, i), secant(t, y, i));
                let m0 = channel(&mut out[i], yaw)[1];
                let m1 = channel(&mut out[i + 1], yaw)[1];
                *channel(&mut out[i], yaw) = [
                    y[i],
                    m0,
                    (3.0 * de - 2.0 * m0 - m1) / hi,
                    (m0 + m1 - 2.0 * de) / (hi * hi),
                ];
                i += 1;
            }
        }
    }
    // The value at the end of the last segment, at rest from there on.
    let [c0, c1, c2, c3] = *channel(&mut out[n - 2], yaw);
    let h = step(t, n - 2);
    *channel(&mut out[n - 1], yaw) = [((c3 * h + c2) * h + c1) * h + c0, 0.0, 0.0, 0.0];
}

/// The fit of samples that passed [`check_samples`] into `out`, which has
/// room for them (`out.len() >= t.len()`, the callers' checks): writes
/// `out[..t.len()]`.
const fn fit_checked(
    t: &[f64],
    d: &[f64],
    phi: Option<&[f64]>,
    interpolation: Interpolation,
    out: &mut [Knot],
) {
    let mut i = 0;
    while i < t.len() {
        out[i] = Knot::ZERO;
        out[i].t = t[i];
        i += 1;
    }
    fit_channel(t, d, interpolation, out, false);
    if let Some(p) = phi {
        fit_channel(t, p, interpolation, out, true);
    }
}

/// Fit the piecewise cubic through the samples `(t[i], d[i])` (s, m), and a
/// yaw profile `phi[i]` (rad) if given, interpolated by `interpolation`,
/// into the caller's storage: one [`Knot`] per sample, written to
/// `out[..t.len()]`; returns the number of knots written. No allocation (a
/// `const fn`: usable at compile time, see [`knots`]); the fit behind
/// [`Trajectory::samples`], so the knots give the same command bit for bit.
/// Follow them with [`Trajectory::from_knots`].
///
/// # Errors
/// As [`Trajectory::samples_with_yaw`] (or [`Trajectory::samples`] without
/// `phi`); [`CoreError::InvalidArgument`] if `out` has fewer knots than
/// there are samples. Nothing is written on an error.
pub const fn fit_knots(
    t: &[f64],
    d: &[f64],
    phi: Option<&[f64]>,
    interpolation: Interpolation,
    out: &mut [Knot],
) -> Result<usize, CoreError> {
    if let Err(e) = check_samples(t, d, phi) {
        return Err(e.into_error());
    }
    let n = t.len();
    if out.len() < n {
        return Err(CoreError::InvalidArgument {
            name: "knots",
            value: out.len() as f64,
            expected: "storage for at least one knot per sample",
        });
    }
    fit_checked(t, d, phi, interpolation, out);
    Ok(n)
}

/// [`fit_knots`] into an array of `N` knots, e.g. for a `static` computed at
/// compile time (the command in flash, no fit at run time); `None` where
/// [`fit_knots`] would return an error (call it for the reason). An `Option`
/// because a `static` cannot hold a `Result` with a [`CoreError`] (it has a
/// destructor with `std`).
///
/// ```
/// use twmr_core::command::{knots, Interpolation, Knot, Trajectory};
/// const T: [f64; 4] = [0.0, 1.0, 2.0, 3.0];
/// const D: [f64; 4] = [0.0, 0.5, 1.5, 2.0];
/// static KNOTS: [Knot; 4] = match knots(&T, &D, None, Interpolation::Pchip) {
///     Some(k) => k,
///     None => panic!("the samples are refused"), // a compile-time error
/// };
/// let command = Trajectory::from_knots(&KNOTS).unwrap();
/// assert_eq!(command.sample(3.5).d, 2.0);
/// ```
pub const fn knots<const N: usize>(
    t: &[f64; N],
    d: &[f64; N],
    phi: Option<&[f64; N]>,
    interpolation: Interpolation,
) -> Option<[Knot; N]> {
    let mut out = [Knot::ZERO; N];
    let phi: Option<&[f64]> = match phi {
        Some(p) => Some(p),
        None => None,
    };
    // `out` has room for the N samples; a refusal is dropped here, in a
    // `const fn`, so it is a `Refusal` (no destructor), not a `CoreError`.
    if check_samples(t, d, phi).is_err() {
        return None;
    }
    fit_checked(t, d, phi, interpolation, &mut out);
    Some(out)
}

/// How far [`Trajectory::samples`] lets its fit end from the last sample:
/// `1e-9` of the largest sample plus `1e-12` (m or rad, far below anything
/// physical). A fit of ordinary samples ends within a few ulps of it.
pub const FIT_END_TOLERANCE: (f64, f64) = (1e-9, 1e-12);

/// Where a time falls among the knots.
enum Segment<'a> {
    /// No knots (not built by this module).
    Empty,
    /// The time is NaN.
    Nan,
    /// Before the first knot or after the last: at rest at its value.
    Rest(&'a Knot),
    /// Inside the segment starting at the knot, `s` after it.
    Inside(&'a Knot, f64),
}

/// The segment of `knots` holding `x` (one binary search, for both channels).
fn locate(knots: &[Knot], x: f64) -> Segment<'_> {
    let (Some(first), Some(last)) = (knots.first(), knots.last()) else {
        return Segment::Empty;
    };
    if x.is_nan() {
        return Segment::Nan;
    }
    if x <= first.t {
        return Segment::Rest(first);
    }
    if x >= last.t {
        return Segment::Rest(last);
    }
    // First index with t_i > x, minus one: the segment holding x (>= 0,
    // since t_0 < x).
    let i = knots.partition_point(|k| k.t <= x).saturating_sub(1);
    match knots.get(i) {
        Some(k) => Segment::Inside(k, x - k.t),
        None => Segment::Rest(last),
    }
}

/// Value, first and second derivative of the cubic `c` at `s`.
#[inline(always)]
fn cubic([c0, c1, c2, c3]: [f64; 4], s: f64) -> (f64, f64, f64) {
    (
        ((c3 * s + c2) * s + c1) * s + c0,
        (3.0 * c3 * s + 2.0 * c2) * s + c1,
        6.0 * c3 * s + 2.0 * c2,
    )
}

/// The command of the knots at `t`: position, velocity, acceleration, and
/// the yaw and its rate (exactly zero without a yaw profile); constant (at
/// rest) outside the knots. Not inlined: it keeps [`Trajectory::sample`]
/// small enough to inline into the controllers' ticks for the closed-form
/// commands.
#[inline(never)]
fn sample_knots(knots: &[Knot], yaw: bool, t: f64) -> CommandSample {
    let ((d, d_dot, d_ddot), (phi, phi_dot)) = match locate(knots, t) {
        Segment::Empty => ((0.0, 0.0, 0.0), (0.0, 0.0)),
        Segment::Nan => (
            (f64::NAN, 0.0, 0.0),
            (if yaw { f64::NAN } else { 0.0 }, 0.0),
        ),
        Segment::Rest(k) => ((k.d[0], 0.0, 0.0), (if yaw { k.phi[0] } else { 0.0 }, 0.0)),
        Segment::Inside(k, s) => {
            let yaw = if yaw {
                let (phi, phi_dot, _) = cubic(k.phi, s);
                (phi, phi_dot)
            } else {
                (0.0, 0.0)
            };
            (cubic(k.d, s), yaw)
        }
    };
    CommandSample {
        d,
        d_dot,
        d_ddot,
        phi,
        phi_dot,
    }
}

/// When the knots' command leaves 0 (s).
fn start_knots(knots: &[Knot], yaw: bool) -> Option<f64> {
    let segments = knots.get(..knots.len().saturating_sub(1)).unwrap_or(&[]);
    let moving = |coef: fn(&Knot) -> [f64; 4]| -> Option<f64> {
        if coef(segments.first()?)[0] != 0.0 {
            return Some(0.0);
        }
        segments
            .iter()
            .find(|k| {
                let c = coef(k);
                c[1] != 0.0 || c[2] != 0.0 || c[3] != 0.0
            })
            .map(|k| k.t)
    };
    let d = moving(|k| k.d);
    match if yaw { moving(|k| k.phi) } else { None } {
        Some(p) => Some(d.map_or(p, |d| d.min(p))),
        None => d,
    }
}

/// Interpolated samples on the heap (shared, an `Arc`): see [`Knot`] for
/// the curve, [`Trajectory::samples`] to build one.
#[cfg(feature = "std")]
#[derive(Clone, Debug, PartialEq)]
pub struct Sampled {
    knots: Arc<[Knot]>,
    yaw: bool,
    interpolation: Interpolation,
}

#[cfg(feature = "std")]
impl Sampled {
    /// The knots (one per sample).
    pub fn knots(&self) -> &[Knot] {
        &self.knots
    }

    /// The sample times (s).
    pub fn times(&self) -> impl Iterator<Item = f64> + '_ {
        self.knots.iter().map(Knot::time)
    }

    /// The sampled positions `d_i` (m).
    pub fn positions(&self) -> impl Iterator<Item = f64> + '_ {
        self.knots.iter().map(Knot::position)
    }

    /// The interpolation in use.
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    /// The sampled yaw `phi_v(t_i)` (rad), if the samples have a yaw profile.
    pub fn yaw(&self) -> Option<impl Iterator<Item = f64> + '_> {
        self.yaw.then(|| self.knots.iter().map(Knot::yaw))
    }
}

/// Interpolated samples in `'static` storage the caller owns (no heap):
/// [`fit_knots`] then [`Trajectory::from_knots`]. `Copy`; a controller keeps
/// only the reference (16 bytes) and a flag, whatever the number of samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaticSamples {
    knots: &'static [Knot],
    yaw: bool,
}

impl StaticSamples {
    /// The knots (one per sample).
    pub const fn knots(&self) -> &'static [Knot] {
        self.knots
    }

    /// Whether the samples have a yaw profile (a nonzero yaw coefficient).
    pub const fn has_yaw(&self) -> bool {
        self.yaw
    }
}

impl Trajectory {
    /// The paper's command (50), starting at `start` (s).
    pub const fn paper(start: f64) -> Self {
        Self::Trapezoid {
            start,
            accel: 1.5,
            t_accel: 5.0,
            t_cruise: 5.0,
        }
    }

    /// A command through the samples `(t[i], d[i])` (s, m), interpolated by
    /// `interpolation` (see [`Knot`]). Fitting allocates (the knots, in an
    /// `Arc`); sampling the result does not. Without a heap: [`fit_knots`]
    /// and [`Trajectory::from_knots`], the same command bit for bit.
    ///
    /// # Errors
    /// [`CoreError::Shape`] if `t` and `d` differ in length,
    /// [`CoreError::InvalidArgument`] for fewer than 2 samples, a non-finite
    /// value, a negative first time, times that do not increase strictly, or
    /// samples whose fit double precision cannot represent (a change over a
    /// time step too short for its slope to be finite, or a fit that does not
    /// end at the last sample within [`FIT_END_TOLERANCE`]).
    #[cfg(feature = "std")]
    pub fn samples(t: &[f64], d: &[f64], interpolation: Interpolation) -> Result<Self, CoreError> {
        Self::fit_shared(t, d, None, interpolation)
    }

    /// Like [`Trajectory::samples`], with a yaw profile: `phi_v^cmd` (rad) at
    /// the same times, interpolated the same way. The yaw PD (48) then gets
    /// `phi_v^cmd` and its derivative as commands (turning; the paper's yaw
    /// command is zero). Zero yaw samples give the same command as
    /// [`Trajectory::samples`].
    ///
    /// # Errors
    /// As [`Trajectory::samples`]; [`CoreError::Shape`] if `phi` differs in
    /// length from `t`, [`CoreError::InvalidArgument`] for a non-finite yaw.
    #[cfg(feature = "std")]
    pub fn samples_with_yaw(
        t: &[f64],
        d: &[f64],
        phi: &[f64],
        interpolation: Interpolation,
    ) -> Result<Self, CoreError> {
        Self::fit_shared(t, d, Some(phi), interpolation)
    }

    #[cfg(feature = "std")]
    fn fit_shared(
        t: &[f64],
        d: &[f64],
        phi: Option<&[f64]>,
        interpolation: Interpolation,
    ) -> Result<Self, CoreError> {
        // Checked before the allocation, which is then one knot per sample.
        check_samples(t, d, phi).map_err(Refusal::into_error)?;
        let mut knots = vec![Knot::ZERO; t.len()];
        fit_knots(t, d, phi, interpolation, &mut knots)?;
        // Finite samples can still give a fit that is not: times so close
        // that a slope or its square overflows (found by fuzzing,
        // fuzz/fuzz_targets/trajectory_samples.rs: times 1e-322 s apart made
        // `h^2 = 0` and the command NaN inside the segment). The static path
        // refuses such knots in `from_knots`.
        let bad = |c: &[f64; 4]| !c.iter().all(|v| v.is_finite());
        if let Some(i) = knots.iter().position(|k| bad(&k.d) || bad(&k.phi)) {
            let (name, y) = if bad(&knots[i].d) {
                ("d", d)
            } else {
                ("phi", phi.unwrap_or(d))
            };
            return Err(CoreError::InvalidArgument {
                name,
                value: y.get(i + 1).map_or(f64::NAN, |v| v - y[i]),
                expected: "samples whose fit is finite: a change over a time step so short \
                           that its slope overflows cannot be followed",
            });
        }
        // The command after the last sample is the cubic at the end of the
        // last step (the last knot's value): with steps of 1e300 s its terms
        // underflow (the command stood at -1.3e124 m for a last sample of
        // 0), and a spline over steps whose lengths differ by 1e9 loses its
        // end; both found by the same target.
        let (rel, abs) = FIT_END_TOLERANCE;
        let channels = [(Some(d), "d", false), (phi, "phi", true)];
        for (y, name, yaw) in channels {
            let (Some(y), Some(last)) = (y, knots.last()) else {
                continue;
            };
            let end = if yaw { last.phi[0] } else { last.d[0] };
            let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let off = (end - y[y.len() - 1]).abs();
            if off.is_nan() || off > rel * scale + abs {
                return Err(CoreError::InvalidArgument {
                    name,
                    value: end,
                    expected: "samples whose fit ends at the last sample: time steps too \
                               long, too short or too uneven for double precision",
                });
            }
        }
        Ok(Self::Samples(Sampled {
            knots: knots.into(),
            yaw: phi.is_some(),
            interpolation,
        }))
    }

    /// Follow the knots written by [`fit_knots`] (or [`knots`]), in storage
    /// that lives as long as the program (a `static`): no heap, and the
    /// controller keeps only the reference. The yaw command is the knots'
    /// yaw profile if any of its coefficients is nonzero, else exactly zero.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] for fewer than 2 knots, a non-finite
    /// number in one, a negative first time or times that do not increase
    /// strictly (e.g. storage that [`fit_knots`] did not fill).
    pub fn from_knots(knots: &'static [Knot]) -> Result<Self, CoreError> {
        let bad = |value, expected| CoreError::InvalidArgument {
            name: "knots",
            value,
            expected,
        };
        let first = match knots {
            [first, _, ..] => first,
            _ => return Err(bad(knots.len() as f64, "at least 2 knots")),
        };
        if let Some(k) = knots.iter().find(|k| !k.is_finite()) {
            return Err(bad(k.t, "knots of finite numbers (written by fit_knots)"));
        }
        if first.t < 0.0 {
            return Err(bad(first.t, "a first time >= 0 s"));
        }
        if let Some(w) = knots.windows(2).find(|w| w[1].t <= w[0].t) {
            return Err(bad(
                w[1].t,
                "strictly increasing times (written by fit_knots)",
            ));
        }
        let yaw = knots.iter().any(|k| k.phi.iter().any(|&c| c != 0.0));
        Ok(Self::StaticSamples(StaticSamples { knots, yaw }))
    }

    /// Check the parameters.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] for a non-finite value, a negative
    /// duration or start.
    pub fn validate(&self) -> Result<(), CoreError> {
        match *self {
            Self::Hold => Ok(()),
            // Checked when it was built.
            #[cfg(feature = "std")]
            Self::Samples(_) => Ok(()),
            Self::StaticSamples(_) => Ok(()),
            Self::Step { start, distance } => {
                ensure("start", start, start >= 0.0, "a finite time >= 0 s")?;
                ensure("distance", distance, true, "a finite distance")
            }
            Self::Trapezoid {
                start,
                accel,
                t_accel,
                t_cruise,
            } => {
                ensure("start", start, start >= 0.0, "a finite time >= 0 s")?;
                ensure("accel", accel, true, "a finite acceleration")?;
                ensure(
                    "t_accel",
                    t_accel,
                    t_accel >= 0.0,
                    "a finite duration >= 0 s",
                )?;
                ensure(
                    "t_cruise",
                    t_cruise,
                    t_cruise >= 0.0,
                    "a finite duration >= 0 s",
                )?;
                // Finite parts can still make an infinite profile: the peak
                // speed a t_a and the distance a t_a (t_a + t_c) must be finite.
                let distance = accel * t_accel * (t_accel + t_cruise);
                ensure(
                    "accel",
                    accel,
                    (accel * t_accel).is_finite() && distance.is_finite(),
                    "an acceleration whose peak speed and distance are finite",
                )
            }
        }
    }

    /// When the command leaves 0 (s); `None` if it never does
    /// ([`Trajectory::Hold`], samples that are all 0).
    pub fn start(&self) -> Option<f64> {
        match *self {
            Self::Hold => None,
            Self::Step { start, .. } | Self::Trapezoid { start, .. } => Some(start),
            #[cfg(feature = "std")]
            Self::Samples(ref s) => start_knots(&s.knots, s.yaw),
            Self::StaticSamples(s) => start_knots(s.knots, s.yaw),
        }
    }

    /// The command at time `t` (s).
    #[inline]
    pub fn sample(&self, t: f64) -> CommandSample {
        match *self {
            Self::Hold => CommandSample::default(),
            #[cfg(feature = "std")]
            Self::Samples(ref s) => sample_knots(&s.knots, s.yaw, t),
            Self::StaticSamples(s) => sample_knots(s.knots, s.yaw, t),
            Self::Step { start, distance } => CommandSample {
                d: if t >= start { distance } else { 0.0 },
                ..CommandSample::default()
            },
            Self::Trapezoid {
                start,
                accel: a,
                t_accel: ta,
                t_cruise: tc,
            } => {
                let tau = t - start;
                let v_max = a * ta;
                let d_acc = 0.5 * a * ta * ta;
                let (d, d_dot, d_ddot) = if tau <= 0.0 {
                    (0.0, 0.0, 0.0)
                } else if tau <= ta {
                    (0.5 * a * tau * tau, a * tau, a)
                } else if tau <= ta + tc {
                    (d_acc + v_max * (tau - ta), v_max, 0.0)
                } else if tau <= 2.0 * ta + tc {
                    let s = tau - ta - tc;
                    (
                        d_acc + v_max * tc + v_max * s - 0.5 * a * s * s,
                        v_max - a * s,
                        -a,
                    )
                } else {
                    (2.0 * d_acc + v_max * tc, 0.0, 0.0)
                };
                CommandSample {
                    d,
                    d_dot,
                    d_ddot,
                    ..CommandSample::default()
                }
            }
        }
    }
}

/// The largest speed, acceleration and velocity jump of a sampled command
/// (for command shaping, [`crate::shaping`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Peaks {
    /// `max |d'|` (m/s).
    pub speed: f64,
    /// `max |d''|` within the segments (m/s^2).
    pub accel: f64,
    /// `max |d'(t_i+) - d'(t_i-)|` over the samples, the first and last
    /// included (the command is at rest outside them) (m/s).
    pub speed_jump: f64,
}

/// The peaks of the position profile of `knots`, from the cubics'
/// coefficients: `d''` is linear in each segment (its extremes at the ends),
/// `d'` quadratic (at the ends or the vertex `s = -c2 / (3 c3)`). The same
/// for the heap ([`Sampled::peaks`]) and the static samples
/// ([`StaticSamples::peaks`]).
pub fn peaks(knots: &[Knot]) -> Peaks {
    let mut p = Peaks::default();
    let mut v_prev = 0.0;
    for w in knots.windows(2) {
        v_prev = p.add_segment(w[1].t - w[0].t, w[0].d, v_prev);
    }
    p.speed_jump = p.speed_jump.max(v_prev.abs());
    p
}

impl Peaks {
    /// Take in the segment of length `h` (s) with the cubic's coefficients
    /// `c`, entered at the speed `v_prev` (m/s, the previous segment's end
    /// speed, 0 for the first): returns the speed at its end. After the
    /// last segment, the jump to rest is `|v_end|`.
    fn add_segment(&mut self, h: f64, c: [f64; 4], v_prev: f64) -> f64 {
        let [_, c1, c2, c3] = c;
        let dv = |s: f64| (3.0 * c3 * s + 2.0 * c2) * s + c1;
        let mut speed = dv(0.0).abs().max(dv(h).abs());
        if c3 != 0.0 {
            let s = -c2 / (3.0 * c3);
            if s > 0.0 && s < h {
                speed = speed.max(dv(s).abs());
            }
        }
        self.speed = self.speed.max(speed);
        self.accel = self
            .accel
            .max((2.0 * c2).abs())
            .max((2.0 * c2 + 6.0 * c3 * h).abs());
        self.speed_jump = self.speed_jump.max((c1 - v_prev).abs());
        dv(h)
    }
}

#[cfg(feature = "std")]
impl Sampled {
    /// The peaks of the position profile ([`peaks`]).
    pub fn peaks(&self) -> Peaks {
        peaks(&self.knots)
    }
}

impl StaticSamples {
    /// The peaks of the position profile ([`peaks`]).
    pub fn peaks(&self) -> Peaks {
        peaks(self.knots)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The implementation of sampled commands before the knots (kept as
    /// the oracle of `fit_is_bit_identical_to_the_former_implementation`):
    /// separate `Arc`s of times and coefficients, `Vec`s in the fit.
    #[cfg(feature = "std")]
    #[allow(dead_code, clippy::needless_range_loop)]
    mod legacy {
        use super::super::{CommandSample, Interpolation, Peaks};
        use std::sync::Arc;
        use std::vec::Vec;

        impl Sampled {
            /// The former `Sampled::peaks`, over separate times and
            /// coefficients (the per-segment arithmetic, which the knots
            /// did not change, is the current one).
            pub fn peaks(&self) -> Peaks {
                let mut p = Peaks::default();
                let mut v_prev = 0.0;
                for (i, c) in self.coef.iter().enumerate() {
                    v_prev = p.add_segment(self.t[i + 1] - self.t[i], *c, v_prev);
                }
                p.speed_jump = p.speed_jump.max(v_prev.abs());
                p
            }
        }

        /// A piecewise cubic through samples `(t_i, d_i)`: on `[t_i, t_{i+1}]`,
        /// `d = c0 + c1 s + c2 s^2 + c3 s^3` with `s = t - t_i`. Before the first
        /// sample the command is `d_0`, after the last `d_n`, both at rest. With
        /// [`Interpolation::Pchip`] and [`Interpolation::Spline`] the slopes at the
        /// first and last sample are zero: the command starts and ends at rest.
        ///
        /// An optional yaw profile `phi_v(t_i)` (rad) at the same times is
        /// interpolated the same way (turning, [`Trajectory::samples_with_yaw`]).
        #[derive(Clone, Debug, PartialEq)]
        pub struct Sampled {
            pub t: Arc<[f64]>,
            pub coef: Arc<[[f64; 4]]>,
            pub phi: Option<Arc<[[f64; 4]]>>,
            pub interpolation: Interpolation,
        }

        /// The value of the piecewise cubic `coef` at the end of its last segment.
        fn last_value(t: &[f64], coef: &[[f64; 4]]) -> f64 {
            let n = t.len();
            let c = coef[n - 2];
            let h = t[n - 1] - t[n - 2];
            ((c[3] * h + c[2]) * h + c[1]) * h + c[0]
        }

        impl Sampled {
            /// The sample times (s).
            pub fn times(&self) -> &[f64] {
                &self.t
            }

            /// The sampled positions `d_i` (m).
            pub fn positions(&self) -> impl Iterator<Item = f64> + '_ {
                self.coef
                    .iter()
                    .map(|c| c[0])
                    .chain(core::iter::once(last_value(&self.t, &self.coef)))
            }

            /// The interpolation in use.
            pub fn interpolation(&self) -> Interpolation {
                self.interpolation
            }

            /// The sampled yaw `phi_v(t_i)` (rad), if the samples have a yaw profile.
            pub fn yaw(&self) -> Option<impl Iterator<Item = f64> + '_> {
                self.phi.as_ref().map(|p| {
                    p.iter()
                        .map(|c| c[0])
                        .chain(core::iter::once(last_value(&self.t, p)))
                })
            }

            pub fn start(&self) -> Option<f64> {
                let moving = |coef: &[[f64; 4]]| -> Option<f64> {
                    if coef[0][0] != 0.0 {
                        return Some(0.0);
                    }
                    coef.iter()
                        .zip(self.t.iter())
                        .find(|(c, _)| c[1] != 0.0 || c[2] != 0.0 || c[3] != 0.0)
                        .map(|(_, &t)| t)
                };
                let d = moving(&self.coef);
                match self.phi.as_deref().and_then(moving) {
                    Some(p) => Some(d.map_or(p, |d| d.min(p))),
                    None => d,
                }
            }

            pub fn sample(&self, t: f64) -> CommandSample {
                let (d, d_dot, d_ddot) = eval(&self.t, &self.coef, t);
                let (phi, phi_dot) = match &self.phi {
                    Some(p) => {
                        let (phi, phi_dot, _) = eval(&self.t, p, t);
                        (phi, phi_dot)
                    }
                    None => (0.0, 0.0),
                };
                CommandSample {
                    d,
                    d_dot,
                    d_ddot,
                    phi,
                    phi_dot,
                }
            }
        }

        /// Value, first and second derivative of the piecewise cubic `coef` on the
        /// knots `t` at time `x`; constant (at rest) outside the knots.
        fn eval(t: &[f64], coef: &[[f64; 4]], x: f64) -> (f64, f64, f64) {
            let n = t.len();
            if x.is_nan() {
                return (f64::NAN, 0.0, 0.0);
            }
            if x <= t[0] {
                return (coef[0][0], 0.0, 0.0);
            }
            if x >= t[n - 1] {
                return (last_value(t, coef), 0.0, 0.0);
            }
            // First index with t_i > x, minus one: the segment holding x.
            let i = t.partition_point(|&ti| ti <= x) - 1;
            let [c0, c1, c2, c3] = coef[i];
            let s = x - t[i];
            (
                ((c3 * s + c2) * s + c1) * s + c0,
                (3.0 * c3 * s + 2.0 * c2) * s + c1,
                6.0 * c3 * s + 2.0 * c2,
            )
        }

        /// Slopes of the monotone cubic at the samples (Fritsch-Carlson with the
        /// weighted harmonic mean of PCHIP; zero at the ends).
        fn pchip_slopes(h: &[f64], delta: &[f64]) -> Vec<f64> {
            let n = h.len() + 1;
            let mut m = vec![0.0; n];
            for i in 1..n - 1 {
                let (d0, d1) = (delta[i - 1], delta[i]);
                if d0 * d1 > 0.0 {
                    let w1 = 2.0 * h[i] + h[i - 1];
                    let w2 = h[i] + 2.0 * h[i - 1];
                    m[i] = (w1 + w2) / (w1 / d0 + w2 / d1);
                }
            }
            m
        }

        /// Slopes of the cubic spline with zero end slopes (clamped at rest): the
        /// tridiagonal system of `d''` continuity, solved by the Thomas algorithm.
        fn spline_slopes(h: &[f64], delta: &[f64]) -> Vec<f64> {
            let n = h.len() + 1;
            let mut m = vec![0.0; n];
            if n < 3 {
                return m;
            }
            // Unknowns m_1 .. m_{n-2}; row i (1-based interior index):
            // h_i m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_{i-1} m_{i+1}
            //   = 3 (h_i delta_{i-1} + h_{i-1} delta_i), with m_0 = m_{n-1} = 0.
            let k = n - 2;
            let mut diag = Vec::with_capacity(k);
            let mut rhs = Vec::with_capacity(k);
            for i in 1..n - 1 {
                diag.push(2.0 * (h[i - 1] + h[i]));
                rhs.push(3.0 * (h[i] * delta[i - 1] + h[i - 1] * delta[i]));
            }
            // Row j has lower coefficient h_{j+1} (j >= 1) and upper h_j (j < k - 1).
            for j in 1..k {
                let w = h[j + 1] / diag[j - 1];
                diag[j] -= w * h[j - 1];
                rhs[j] -= w * rhs[j - 1];
            }
            m[k] = rhs[k - 1] / diag[k - 1];
            for j in (0..k - 1).rev() {
                m[j + 1] = (rhs[j] - h[j] * m[j + 2]) / diag[j];
            }
            m
        }

        /// The piecewise cubic through `(t_i, y_i)` (checked by the caller).
        pub fn fit(t: &[f64], y: &[f64], interpolation: Interpolation) -> Vec<[f64; 4]> {
            let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
            let delta: Vec<f64> = y
                .windows(2)
                .zip(&h)
                .map(|(w, hi)| (w[1] - w[0]) / hi)
                .collect();
            match interpolation {
                Interpolation::Linear => y
                    .iter()
                    .zip(&delta)
                    .map(|(&yi, &de)| [yi, de, 0.0, 0.0])
                    .collect(),
                Interpolation::Pchip | Interpolation::Spline => {
                    let m = if interpolation == Interpolation::Pchip {
                        pchip_slopes(&h, &delta)
                    } else {
                        spline_slopes(&h, &delta)
                    };
                    (0..h.len())
                        .map(|i| {
                            let (hi, de) = (h[i], delta[i]);
                            [
                                y[i],
                                m[i],
                                (3.0 * de - 2.0 * m[i] - m[i + 1]) / hi,
                                (m[i] + m[i + 1] - 2.0 * de) / (hi * hi),
                            ]
                        })
                        .collect()
                }
            }
        }
    }

    #[test]
    fn trapezoid_is_equation_50() {
        // (50): 0.75 t^2, 7.5 t - 18.75, -0.75 t^2 + 22.5 t - 93.75, 75.
        let c = Trajectory::paper(0.0);
        for i in 0..=2000 {
            let t = f64::from(i) * 0.01;
            let d50 = if t <= 5.0 {
                0.75 * t * t
            } else if t <= 10.0 {
                7.5 * t - 18.75
            } else if t <= 15.0 {
                -0.75 * t * t + 22.5 * t - 93.75
            } else {
                75.0
            };
            let s = c.sample(t);
            assert!((s.d - d50).abs() < 1e-12, "t = {t}: {} vs {d50}", s.d);
        }
        // Velocity and acceleration are the derivatives of the position.
        let h = 1e-6;
        for t in [1.0, 4.0, 7.0, 12.0, 14.0, 17.0] {
            let s = c.sample(t);
            let v = (c.sample(t + h).d - c.sample(t - h).d) / (2.0 * h);
            let a = (c.sample(t + h).d_dot - c.sample(t - h).d_dot) / (2.0 * h);
            assert!((s.d_dot - v).abs() < 1e-6 && (s.d_ddot - a).abs() < 1e-6);
        }
    }

    #[test]
    fn hold_phase_delays_the_motion() {
        let c = Trajectory::paper(1.0);
        assert_eq!(c.sample(0.99).d, 0.0);
        assert_eq!(c.sample(21.0).d, 75.0);
        assert!((c.sample(2.0).d - 0.75).abs() < 1e-12);
        assert!(Trajectory::paper(-1.0).validate().is_err());
    }

    #[cfg(feature = "std")]
    fn check_derivatives(c: &Trajectory, times: &[f64]) {
        let h = 1e-6;
        for &t in times {
            let s = c.sample(t);
            let v = (c.sample(t + h).d - c.sample(t - h).d) / (2.0 * h);
            let a = (c.sample(t + h).d_dot - c.sample(t - h).d_dot) / (2.0 * h);
            assert!((s.d_dot - v).abs() < 1e-5, "t = {t}: d' {} vs {v}", s.d_dot);
            assert!(
                (s.d_ddot - a).abs() < 1e-4,
                "t = {t}: d'' {} vs {a}",
                s.d_ddot
            );
        }
    }

    /// Regression (found by `fuzz/fuzz_targets/trajectory_samples.rs`):
    /// finite, strictly increasing samples whose times are so close that the
    /// cubic's coefficients overflow. With `h = 9.7e-323 s`, `h^2` underflows
    /// to 0, so `c3 = (m_0 + m_1 - 2 delta) / h^2` is infinite and the
    /// command was `NaN` inside the segment: the controller would have
    /// faulted on every tick of it. Such samples are now refused, naming the
    /// position (or the yaw); samples 1 ms apart with a 1 m change, and the
    /// same change over 1e-100 s (`c3 = 2e300`, still finite), are kept and
    /// sample finite. Steps of 1e300 s underflow the cubics' terms: refused
    /// too, since such a fit never reaches its last sample
    /// ([`FIT_END_TOLERANCE`]). Checked for every interpolation.
    #[cfg(feature = "std")]
    #[test]
    fn samples_whose_fit_overflows_are_refused() {
        let tiny = [1.24e-322, 2.2e-322];
        for mode in [
            Interpolation::Linear,
            Interpolation::Pchip,
            Interpolation::Spline,
        ] {
            // The linear fit's slope -26 /s stays finite: only the cubics
            // divide by h^2.
            let r = Trajectory::samples(&tiny, &[2.53e-321, 0.0], mode);
            if mode == Interpolation::Linear {
                assert!(r.is_ok());
            } else {
                let e = r.unwrap_err();
                assert!(
                    matches!(e, CoreError::InvalidArgument { name: "d", .. }),
                    "{mode:?}: {e}"
                );
            }
            // A slope that overflows even linearly: 1e9 m in 1e-300 s.
            let e = Trajectory::samples(&[0.0, 1e-300], &[0.0, 1e9], mode).unwrap_err();
            assert!(matches!(e, CoreError::InvalidArgument { name: "d", .. }));
            // A yaw whose fit overflows (the cubics' h^2 underflows below
            // 1e-162 s for every channel, so they get a longer step).
            let h = if mode == Interpolation::Linear {
                1e-300
            } else {
                1e-150
            };
            let e = Trajectory::samples_with_yaw(&[0.0, h], &[0.0, 0.0], &[0.0, 1e9], mode)
                .unwrap_err();
            assert!(
                matches!(e, CoreError::InvalidArgument { name: "phi", .. }),
                "{mode:?}: {e:?}"
            );
            // Values beyond MAX_SAMPLE_VALUE are refused by name.
            let e = Trajectory::samples(&[0.0, 1.0], &[0.0, 2e9], mode).unwrap_err();
            assert!(matches!(e, CoreError::InvalidArgument { name: "d", .. }));
            let e = Trajectory::samples_with_yaw(&[0.0, 1.0], &[0.0, 1.0], &[3e267, 0.0], mode)
                .unwrap_err();
            assert!(matches!(e, CoreError::InvalidArgument { name: "phi", .. }));
            for t1 in [1e-3, 1e-100] {
                let c = Trajectory::samples(&[0.0, t1], &[0.0, 1.0], mode).unwrap();
                for x in [0.25 * t1, 0.5 * t1, 0.75 * t1] {
                    let s = c.sample(x);
                    assert!(s.d.is_finite() && s.d_dot.is_finite() && s.d_ddot.is_finite());
                    assert!((0.0..=1.0).contains(&s.d), "{mode:?} {t1}: {}", s.d);
                }
            }
            // Steps of 1e300 s: the cubic's terms underflow, and the fit
            // would stand at -1e9 m after its last sample, 0 m. (Fuzzing
            // found it at -1.3e124 m, which MAX_SAMPLE_VALUE now refuses
            // first.)
            let e = Trajectory::samples(&[1.5e-303, 2e300], &[-1e9, 3.9e-310], mode);
            if mode == Interpolation::Linear {
                // The line's slope (5e-292 /s) is still a normal number.
                let c = e.unwrap();
                assert!(c.sample(3e300).d.abs() <= FIT_END_TOLERANCE.0 * 1e9);
            } else {
                assert!(matches!(
                    e.unwrap_err(),
                    CoreError::InvalidArgument { name: "d", .. }
                ));
            }
        }
    }

    #[cfg(feature = "std")]
    #[test]
    fn samples_pass_through_their_points_at_rest_at_the_ends() {
        let t = [0.0, 1.0, 2.5, 4.0, 6.0];
        let d = [0.0, 0.5, 2.0, 2.0, -1.0];
        for mode in [
            Interpolation::Linear,
            Interpolation::Pchip,
            Interpolation::Spline,
        ] {
            let c = Trajectory::samples(&t, &d, mode).unwrap();
            for (ti, di) in t.iter().zip(d) {
                assert!((c.sample(*ti).d - di).abs() < 1e-12, "{mode:?} at {ti}");
            }
            assert_eq!(c.sample(-1.0), CommandSample::default());
            assert_eq!(c.sample(7.0).d, -1.0);
            assert_eq!(c.sample(7.0).d_dot, 0.0);
            assert_eq!(c.start(), Some(0.0));
            let Trajectory::Samples(s) = &c else {
                unreachable!()
            };
            let back: Vec<f64> = s.positions().collect();
            assert!(back.iter().zip(d).all(|(a, b)| (a - b).abs() < 1e-12));
            assert_eq!(s.interpolation().name(), mode.name());
            if mode != Interpolation::Linear {
                // At rest at both ends; derivatives consistent inside segments.
                assert!(c.sample(1e-12).d_dot.abs() < 1e-9);
                assert!(c.sample(6.0 - 1e-12).d_dot.abs() < 1e-9);
                check_derivatives(&c, &[0.3, 1.7, 3.1, 4.9, 5.5]);
            }
        }
    }

    #[cfg(feature = "std")]
    #[test]
    fn pchip_does_not_overshoot_and_spline_is_twice_differentiable() {
        let t = [0.0, 2.0, 3.0, 5.0, 9.0];
        let d = [0.0, 0.0, 1.0, 1.0, 4.0];
        let p = Trajectory::samples(&t, &d, Interpolation::Pchip).unwrap();
        // A repeated value is a standstill; the motion starts at t = 2.
        assert_eq!(p.start(), Some(2.0));
        for i in 0..=900 {
            let x = f64::from(i) * 0.01;
            let s = p.sample(x);
            assert!(s.d_dot >= -1e-12, "pchip goes backwards at {x}");
            if (3.0..=5.0).contains(&x) {
                assert!((s.d - 1.0).abs() < 1e-12);
            }
        }
        let s = Trajectory::samples(&t, &d, Interpolation::Spline).unwrap();
        let e = 1e-9;
        for &k in &t[1..4] {
            let (a, b) = (s.sample(k - e), s.sample(k + e));
            assert!((a.d_dot - b.d_dot).abs() < 1e-6 && (a.d_ddot - b.d_ddot).abs() < 1e-6);
        }
        check_derivatives(&s, &[0.5, 2.5, 4.0, 7.0]);
        // Linear through a straight line is exact.
        let l = Trajectory::samples(&[1.0, 3.0], &[0.0, 4.0], Interpolation::Linear).unwrap();
        let m = l.sample(2.0);
        assert_eq!((m.d, m.d_dot, m.d_ddot), (2.0, 2.0, 0.0));
        assert_eq!(l.start(), Some(1.0));
    }

    #[cfg(feature = "std")]
    #[test]
    fn yaw_samples_are_interpolated_like_the_position() {
        let t = [0.0, 1.0, 2.5, 4.0];
        let d = [0.0, 0.5, 2.0, 3.0];
        let phi = [0.0, 0.2, 1.0, 0.5];
        let mode = Interpolation::Spline;
        let plain = Trajectory::samples(&t, &d, mode).unwrap();
        let zero = Trajectory::samples_with_yaw(&t, &d, &[0.0; 4], mode).unwrap();
        let turn = Trajectory::samples_with_yaw(&t, &d, &phi, mode).unwrap();
        let yaw_as_d = Trajectory::samples(&t, &phi, mode).unwrap();
        assert_eq!(zero.start(), plain.start());
        let h = 1e-6;
        for i in 0..=50 {
            let x = f64::from(i) * 0.1;
            // Zero yaw samples: the same command as without, bit for bit.
            assert_eq!(zero.sample(x), plain.sample(x));
            let (s, y) = (turn.sample(x), yaw_as_d.sample(x));
            assert_eq!((s.d, s.d_dot, s.d_ddot), {
                let p = plain.sample(x);
                (p.d, p.d_dot, p.d_ddot)
            });
            assert_eq!((s.phi, s.phi_dot), (y.d, y.d_dot));
            if x > 0.0 && x < 4.0 {
                let fd = (turn.sample(x + h).phi - turn.sample(x - h).phi) / (2.0 * h);
                assert!((s.phi_dot - fd).abs() < 1e-5, "t = {x}");
            }
        }
        let Trajectory::Samples(s) = &turn else {
            unreachable!()
        };
        let back: Vec<f64> = s.yaw().unwrap().collect();
        assert!(back.iter().zip(phi).all(|(a, b)| (a - b).abs() < 1e-12));
        // Only the yaw moves: the command starts when the yaw does.
        let spin = Trajectory::samples_with_yaw(&t, &[0.0; 4], &phi, mode).unwrap();
        assert_eq!(spin.start(), Some(0.0));
        assert!(Trajectory::samples_with_yaw(&t, &d, &phi[..3], mode).is_err());
        assert!(Trajectory::samples_with_yaw(&t, &d, &[0.0, f64::NAN, 0.0, 0.0], mode).is_err());
    }

    #[cfg(feature = "std")]
    #[test]
    fn bad_samples_are_rejected() {
        let p = Interpolation::Pchip;
        assert!(Trajectory::samples(&[0.0], &[0.0], p).is_err());
        assert!(Trajectory::samples(&[0.0, 1.0], &[0.0], p).is_err());
        assert!(Trajectory::samples(&[0.0, 0.0], &[0.0, 1.0], p).is_err());
        assert!(Trajectory::samples(&[-1.0, 1.0], &[0.0, 1.0], p).is_err());
        assert!(Trajectory::samples(&[0.0, f64::NAN], &[0.0, 1.0], p).is_err());
        assert!(Trajectory::samples(&[0.0, 1.0], &[0.0, f64::INFINITY], p).is_err());
        let flat = Trajectory::samples(&[0.0, 1.0, 2.0], &[0.0, 0.0, 0.0], p).unwrap();
        assert_eq!(flat.start(), None);
        assert!(flat.validate().is_ok());
        assert_eq!(Interpolation::from_name("cubic"), None);
    }

    /// The bits of every field, for comparisons that a tolerance cannot
    /// blur.
    fn bits(s: CommandSample) -> [u64; 5] {
        [s.d, s.d_dot, s.d_ddot, s.phi, s.phi_dot].map(f64::to_bits)
    }

    /// A deterministic xorshift in [0, 1).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Sample sets of every shape the fit distinguishes: 2 samples (no
    /// interior slope), 3 (one spline row), many; uneven gaps; plateaus
    /// (pchip's zero slopes), sign changes of the secant, a start at t > 0.
    #[cfg(feature = "std")]
    fn sample_sets() -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        let mut sets = vec![];
        for &n in &[2usize, 3, 4, 5, 8, 30, 211] {
            for _ in 0..4 {
                let mut t = vec![rng.next() * 2.0];
                for _ in 1..n {
                    let last = t[t.len() - 1];
                    t.push(last + 0.01 + 2.0 * rng.next());
                }
                let d: Vec<f64> = (0..n)
                    .map(|_| {
                        let u = rng.next();
                        if u < 0.2 {
                            1.0 // repeated values: plateaus
                        } else {
                            10.0 * (u - 0.5)
                        }
                    })
                    .collect();
                let phi: Vec<f64> = (0..n).map(|_| 3.0 * (rng.next() - 0.5)).collect();
                sets.push((t, d, phi));
            }
        }
        sets
    }

    /// Where to compare: every sample time, between them, outside them.
    #[cfg(feature = "std")]
    fn probe_times(t: &[f64]) -> Vec<f64> {
        let mut x = vec![t[0] - 1.0, t[t.len() - 1] + 1.0, 0.0];
        for w in t.windows(2) {
            x.extend([w[0], 0.5 * (w[0] + w[1]), w[0] + 0.1 * (w[1] - w[0]), w[1]]);
            x.push(w[1] - 1e-9 * (w[1] - w[0]));
        }
        x
    }

    const MODES: [Interpolation; 3] = [
        Interpolation::Linear,
        Interpolation::Pchip,
        Interpolation::Spline,
    ];

    #[cfg(feature = "std")]
    #[test]
    fn fit_is_bit_identical_to_the_former_implementation() {
        // The knots (one fit for the heap and the static storage, Thomas
        // algorithm in place) replaced separate Vec-based slopes and
        // coefficient arrays; the same floating-point operations in the same
        // order must give the same bits, so every command sample of the old
        // and the new implementation must be equal bit for bit.
        for (t, d, phi, mode, new) in heap_commands() {
            let old = legacy::Sampled {
                t: t.as_slice().into(),
                coef: legacy::fit(&t, &d, mode).into(),
                phi: phi.as_ref().map(|phi| legacy::fit(&t, phi, mode).into()),
                interpolation: mode,
            };
            assert_eq!(new.start(), old.start(), "{mode:?}, n = {}", t.len());
            // The peaks that command shaping scales by, bit for bit.
            let Trajectory::Samples(s) = &new else {
                unreachable!()
            };
            let (pn, po) = (s.peaks(), old.peaks());
            assert_eq!(
                [pn.speed, pn.accel, pn.speed_jump].map(f64::to_bits),
                [po.speed, po.accel, po.speed_jump].map(f64::to_bits)
            );
            for x in probe_times(&t) {
                assert_eq!(
                    bits(new.sample(x)),
                    bits(old.sample(x)),
                    "{mode:?}, yaw {}, n = {}, t = {x}",
                    phi.is_some(),
                    t.len()
                );
            }
        }
    }

    /// Every set of [`sample_sets`] in every mode, without and with its yaw
    /// profile (`phi` `None` and `Some`), and the heap command of it.
    #[cfg(feature = "std")]
    #[allow(clippy::type_complexity)]
    fn heap_commands() -> Vec<(
        Vec<f64>,
        Vec<f64>,
        Option<Vec<f64>>,
        Interpolation,
        Trajectory,
    )> {
        let mut out = Vec::new();
        for (t, d, phi) in sample_sets() {
            for mode in MODES {
                for phi in [None, Some(phi.clone())] {
                    let heap = match &phi {
                        Some(phi) => Trajectory::samples_with_yaw(&t, &d, phi, mode),
                        None => Trajectory::samples(&t, &d, mode),
                    };
                    out.push((t.clone(), d.clone(), phi, mode, heap.unwrap()));
                }
            }
        }
        out
    }

    /// `'static` storage for a test (the firmware's `static` array).
    #[cfg(feature = "std")]
    fn leak(n: usize) -> &'static mut [Knot] {
        std::vec![Knot::ZERO; n].leak()
    }

    #[cfg(feature = "std")]
    #[test]
    fn static_knots_give_the_heap_command_bit_for_bit() {
        // The same fit and the same evaluation over knots in storage the
        // caller owns: the command must equal the Arc one's bit for bit, with
        // spare capacity in the storage (only the prefix is followed).
        for (t, d, phi, mode, heap) in heap_commands() {
            let storage = leak(t.len() + 3);
            let n = fit_knots(&t, &d, phi.as_deref(), mode, storage).unwrap();
            assert_eq!(n, t.len());
            let knots: &'static [Knot] = &storage[..n];
            let fixed = Trajectory::from_knots(knots).unwrap();
            let Trajectory::Samples(h) = &heap else {
                unreachable!()
            };
            assert_eq!(h.knots(), knots);
            let Trajectory::StaticSamples(f) = &fixed else {
                unreachable!()
            };
            assert_eq!(f.peaks(), h.peaks());
            assert_eq!(fixed.start(), heap.start());
            for x in probe_times(&t) {
                assert_eq!(bits(fixed.sample(x)), bits(heap.sample(x)), "t = {x}");
            }
        }
    }

    #[test]
    fn knots_at_compile_time_equal_the_run_time_fit() {
        // `knots` is a const fn: evaluated by the compiler (IEEE arithmetic,
        // correctly rounded like the machine's), the static must hold the
        // same bits as the fit at run time.
        const T: [f64; 5] = [0.5, 1.0, 2.5, 4.0, 6.0];
        const D: [f64; 5] = [0.0, 0.5, 2.0, 2.0, -1.0];
        const PHI: [f64; 5] = [0.0, 0.1, -0.2, 0.4, 0.0];
        static SPLINE: [Knot; 5] = match knots(&T, &D, Some(&PHI), Interpolation::Spline) {
            Some(k) => k,
            None => [Knot::ZERO; 5],
        };
        let mut run_time = [Knot::ZERO; 5];
        let n = fit_knots(
            core::hint::black_box(&T),
            &D,
            Some(&PHI),
            Interpolation::Spline,
            &mut run_time,
        )
        .unwrap();
        assert_eq!(n, 5);
        assert!(SPLINE
            .iter()
            .zip(&run_time)
            .all(|(a, b)| a.t.to_bits() == b.t.to_bits()
                && a.d.map(f64::to_bits) == b.d.map(f64::to_bits)
                && a.phi.map(f64::to_bits) == b.phi.map(f64::to_bits)));
        let c = Trajectory::from_knots(&SPLINE).unwrap();
        // Through the samples, at rest outside them, the yaw followed.
        for (i, k) in SPLINE.iter().enumerate() {
            assert!((c.sample(T[i]).d - D[i]).abs() < 1e-12);
            assert!((k.yaw() - PHI[i]).abs() < 1e-12 && k.time() == T[i]);
        }
        assert_eq!(c.sample(0.0), CommandSample::default());
        assert_eq!(c.sample(7.0).d, -1.0);
        assert_eq!(c.start(), Some(0.5));
        let Trajectory::StaticSamples(s) = c else {
            unreachable!()
        };
        assert!(s.has_yaw() && s.knots().len() == 5);
    }

    #[test]
    fn bad_knots_and_small_storage_are_refused() {
        const T: [f64; 3] = [0.0, 1.0, 2.0];
        const D: [f64; 3] = [0.0, 1.0, 1.5];
        // Too small: an error, and nothing written.
        let mut small = [Knot::ZERO; 2];
        assert!(matches!(
            fit_knots(&T, &D, None, Interpolation::Pchip, &mut small),
            Err(CoreError::InvalidArgument { name: "knots", .. })
        ));
        assert_eq!(small, [Knot::ZERO; 2]);
        // The samples' own checks, as `Trajectory::samples`'s.
        let mut out = [Knot::ZERO; 3];
        assert!(fit_knots(&[0.0, 0.0, 1.0], &D, None, Interpolation::Pchip, &mut out).is_err());
        assert!(fit_knots(&T, &D[..2], None, Interpolation::Pchip, &mut out).is_err());
        assert!(fit_knots(
            &T,
            &D,
            Some(&[0.0, f64::NAN, 0.0]),
            Interpolation::Pchip,
            &mut out
        )
        .is_err());
        // Storage the fit did not fill (all times 0), or a single knot.
        static EMPTY: [Knot; 4] = [Knot::ZERO; 4];
        assert!(Trajectory::from_knots(&EMPTY).is_err());
        assert!(Trajectory::from_knots(&EMPTY[..1]).is_err());
        static NAN: [Knot; 2] = [
            Knot::ZERO,
            Knot {
                t: 1.0,
                d: [f64::NAN, 0.0, 0.0, 0.0],
                phi: [0.0; 4],
            },
        ];
        assert!(Trajectory::from_knots(&NAN).is_err());
        // Zero yaw samples: no yaw profile, the plain command exactly.
        static FLAT_YAW: [Knot; 3] = match knots(&T, &D, Some(&[0.0; 3]), Interpolation::Spline) {
            Some(k) => k,
            None => [Knot::ZERO; 3],
        };
        // Refused samples at compile time: None.
        const REFUSED: Option<[Knot; 3]> = knots(&[0.0, 0.0, 1.0], &D, None, Interpolation::Pchip);
        assert!(REFUSED.is_none());
        let Ok(Trajectory::StaticSamples(s)) = Trajectory::from_knots(&FLAT_YAW) else {
            panic!("FLAT_YAW is a fit")
        };
        assert!(!s.has_yaw());
    }
}
