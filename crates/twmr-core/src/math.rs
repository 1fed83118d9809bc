//! The one place where twmr reaches transcendental functions.
//!
//! Everything in the plant, the observers, the controllers and the
//! simulator calls `sin`, `cos`, `tanh`, `exp`, ... through this module, and
//! they are the `libm` crate's portable implementations (a port of musl's) on
//! every platform and with or without `std`: the platform's own libm is not
//! the same on every machine (glibc picks FMA or plain variants of `sin`,
//! `cos` and `exp` by CPU, which differ in the last bit), so a run would not
//! be bit-identical across machines, and a closed loop with quantized
//! sensors turns a last-bit difference into another run within a second.
//! With this module a run gives the same bits on any machine
//! (`tests/test_robot_ready.py` runs the simulator with glibc's FMA variants
//! switched off and compares). `sqrt` and `floor` are exact (correctly
//! rounded by IEEE 754) everywhere and stay the platform's.
//!
//! [`Real`] abstracts over the scalar type of the dynamics so the same code
//! evaluates in `f64` (simulation) and in [`Dual`] numbers (exact forward-mode
//! derivatives for [`crate::plant::Plant::linearize`]).

use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// Sine of `x` (radians).
#[inline(always)]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// Cosine of `x` (radians).
#[inline(always)]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// `(sin x, cos x)` in one call.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// Square root; `NaN` for negative input.
#[inline(always)]
pub fn sqrt(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.sqrt()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::sqrt(x)
    }
}

/// Hyperbolic tangent.
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    libm::tanh(x)
}

/// Natural exponential.
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// Natural logarithm; `NaN` for negative input.
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// Arc sine (radians); `NaN` outside `[-1, 1]`.
#[inline(always)]
pub fn asin(x: f64) -> f64 {
    libm::asin(x)
}

/// The largest whole number `<= x` (exact on every platform).
#[inline(always)]
pub fn floor(x: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        x.floor()
    }
    #[cfg(not(feature = "std"))]
    {
        libm::floor(x)
    }
}

/// Four-quadrant arc tangent of `y / x` (radians, in `[-pi, pi]`).
#[inline(always)]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

/// The scalar operations the dynamics need.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// A constant (its derivative part, if any, is zero).
    fn cst(x: f64) -> Self;
    /// The value part.
    fn re(self) -> f64;
    /// `(sin x, cos x)`.
    fn sin_cos(self) -> (Self, Self);
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// Multiply by a plain constant.
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        self * Self::cst(k)
    }
}

impl Real for f64 {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn re(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        sin_cos(self)
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        tanh(self)
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        self * k
    }
}

/// A dual number `re + du * eps` with `eps^2 = 0`: evaluating a function on
/// `Dual { re: x, du: 1 }` gives its value and its exact derivative.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Dual {
    /// Value.
    pub re: f64,
    /// Derivative along the seeded direction.
    pub du: f64,
}

impl Dual {
    /// A variable seeded with derivative `du`.
    pub const fn new(re: f64, du: f64) -> Self {
        Self { re, du }
    }
}

impl Add for Dual {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self::new(self.re + o.re, self.du + o.du)
    }
}
impl Sub for Dual {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self::new(self.re - o.re, self.du - o.du)
    }
}
impl Mul for Dual {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Self::new(self.re * o.re, self.du * o.re + self.re * o.du)
    }
}
impl Div for Dual {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let inv = 1.0 / o.re;
        Self::new(self.re * inv, (self.du * o.re - self.re * o.du) * inv * inv)
    }
}
impl Neg for Dual {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self::new(-self.re, -self.du)
    }
}
impl AddAssign for Dual {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}
impl SubAssign for Dual {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}
impl MulAssign for Dual {
    #[inline(always)]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

impl Real for Dual {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Self::new(x, 0.0)
    }
    #[inline(always)]
    fn re(self) -> f64 {
        self.re
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = sin_cos(self.re);
        (Self::new(s, c * self.du), Self::new(c, -s * self.du))
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        let t = tanh(self.re);
        Self::new(t, (1.0 - t * t) * self.du)
    }
    #[inline(always)]
    fn scale(self, k: f64) -> Self {
        Self::new(self.re * k, self.du * k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_derivatives_match_calculus() {
        // d/dx [sin(x) * x / (1 + tanh x)] evaluated with duals against the
        // hand-derived derivative at x = 0.7.
        let x0 = 0.7_f64;
        let x = Dual::new(x0, 1.0);
        let (s, _) = x.sin_cos();
        let f = s * x / (Dual::cst(1.0) + x.tanh());
        let g = 1.0 + tanh(x0);
        let dg = 1.0 - tanh(x0) * tanh(x0);
        let num = sin(x0) * x0;
        let dnum = cos(x0) * x0 + sin(x0);
        let expected = (dnum * g - num * dg) / (g * g);
        assert!((f.re - num / g).abs() < 1e-15);
        assert!((f.du - expected).abs() < 1e-14);
    }
}
