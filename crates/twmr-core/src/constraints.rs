//! Torque constraint conditions, eq. (37)-(40) and (51).
//!
//! The PFC input `u_pfc` is a pitch-acceleration command (rad/s^2). Through
//! SPADO's model (16), `m_n33 u + tau_s^dis = -(m_n31 / m_n11) f_d`, so the
//! force that realises it is
//! `f_d(u) = -(m_n11 / m_n31) (m_n33 u + tau_s^dis)`, decreasing in `u` when
//! `m_n31 > 0`. The force limit (37), `|f_d| <= f_d^limit = 2 n_w tau^limit / R_w`,
//! is then an interval on `u` whose ends the paper calls (38) `u_min` (where
//! `f_d = -f_d^limit`) and (39) `u_max` (where `f_d = +f_d^limit`). With
//! `m_n31 > 0`, `u_max < u_min` numerically (docs/model.md, section 2 item 6),
//! so (40) as printed has an empty middle case.
//!
//! Whatever the mode, [`ConstraintMode::apply`] returns a `u` whose force lies
//! within `+-f_d^limit`, and the caller clamps the force once more before
//! splitting it into wheel torques, so the motor torque limit holds in every
//! mode.

/// How the PFC input is limited (a named option; see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ConstraintMode {
    /// Saturation (default): clamp `u_pfc` into the interval between (38) and
    /// (39), i.e. clamp `f_d` to `+-f_d^limit`. The plain reading of the
    /// paper's intent.
    #[default]
    Saturate,
    /// Eq. (40) exactly as printed: `u_max` if `u < u_min`, `u` if
    /// `u_min <= u <= u_max`, `u_min` if `u > u_max`. With `u_max < u_min` the
    /// middle case is empty and this is a relay that switches between the
    /// bounds at the wrong ends.
    Paper40,
    /// Eq. (51), the paper's alternative: `u_max` if `u <= u_max`, else
    /// `u_min` (a relay, bang-bang between the bounds).
    Relay51,
}

impl ConstraintMode {
    /// Every mode, in the order of [`ConstraintMode::NAMES`].
    pub const ALL: [Self; 3] = [Self::Saturate, Self::Paper40, Self::Relay51];

    /// The accepted names, as used in Python and TOML.
    pub const NAMES: &'static str = "saturate, paper_40, relay_51";

    /// Parse `"saturate"`, `"paper_40"` or `"relay_51"`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "saturate" => Some(Self::Saturate),
            "paper_40" => Some(Self::Paper40),
            "relay_51" => Some(Self::Relay51),
            _ => None,
        }
    }

    /// The name of this mode.
    pub fn name(self) -> &'static str {
        match self {
            Self::Saturate => "saturate",
            Self::Paper40 => "paper_40",
            Self::Relay51 => "relay_51",
        }
    }

    /// The limited input `u~_pfc` for the bounds of eq. (38)-(39).
    ///
    /// `bounds` comes from [`InputBounds::new`]. A non-finite `u` gives the
    /// bound nearer zero force, a finite value in every case.
    #[inline]
    pub fn apply(self, u: f64, bounds: &InputBounds) -> f64 {
        let (u_min, u_max) = (bounds.u_min, bounds.u_max);
        if !u.is_finite() {
            return bounds.zero_force;
        }
        match self {
            Self::Saturate => {
                let (lo, hi) = if u_max <= u_min {
                    (u_max, u_min)
                } else {
                    (u_min, u_max)
                };
                if u < lo {
                    lo
                } else if u > hi {
                    hi
                } else {
                    u
                }
            }
            Self::Paper40 => {
                if u < u_min {
                    u_max
                } else if u <= u_max {
                    u
                } else {
                    u_min
                }
            }
            Self::Relay51 => {
                if u <= u_max {
                    u_max
                } else {
                    u_min
                }
            }
        }
    }
}

/// The bounds (38)-(39) on the PFC input at one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputBounds {
    /// (38): `(1/m_n33) ((m_n31/m_n11) f_d^limit - tau_s^dis)`, where
    /// `f_d = -f_d^limit` (rad/s^2).
    pub u_min: f64,
    /// (39): `(1/m_n33) (-(m_n31/m_n11) f_d^limit - tau_s^dis)`, where
    /// `f_d = +f_d^limit` (rad/s^2).
    pub u_max: f64,
    /// The input that asks for zero force, `-tau_s^dis / m_n33` (rad/s^2).
    pub zero_force: f64,
}

impl InputBounds {
    /// Bounds for the force limit `f_limit` (N, eq. 37), the nominal inertias
    /// `m_n11` (kg), `m_n31` (kg m), `m_n33` (kg m^2) and the SPADO estimate
    /// `tau_s` (N m).
    #[inline]
    pub fn new(f_limit: f64, m_n11: f64, m_n31: f64, m_n33: f64, tau_s: f64) -> Self {
        let k = m_n31 / m_n11 * f_limit;
        Self {
            u_min: (k - tau_s) / m_n33,
            u_max: (-k - tau_s) / m_n33,
            zero_force: -tau_s / m_n33,
        }
    }
}

/// `f_d^limit = 2 n_w tau^limit / R_w` (N), eq. (37).
pub fn force_limit(wheel_gear_ratio: f64, wheel_torque_limit: f64, wheel_radius: f64) -> f64 {
    2.0 * wheel_gear_ratio * wheel_torque_limit / wheel_radius
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference robot: f_limit = 500 N, m_n11 = 18, m_n31 = 5, m_n33 = 2.765.
    fn bounds(tau_s: f64) -> InputBounds {
        InputBounds::new(force_limit(20.0, 1.25, 0.1), 18.0, 5.0, 2.765, tau_s)
    }
    fn force(u: f64, tau_s: f64) -> f64 {
        -(18.0 / 5.0) * (2.765 * u + tau_s)
    }

    #[test]
    fn bounds_are_the_force_limits() {
        // u_min and u_max are where the force reaches -limit and +limit.
        for tau_s in [-30.0, 0.0, 12.5] {
            let b = bounds(tau_s);
            assert!((force(b.u_min, tau_s) + 500.0).abs() < 1e-9);
            assert!((force(b.u_max, tau_s) - 500.0).abs() < 1e-9);
            assert!(force(b.zero_force, tau_s).abs() < 1e-12);
            assert!(b.u_max < b.u_min, "m_n31 > 0 puts u_max below u_min");
        }
    }

    #[test]
    fn every_mode_keeps_the_force_within_the_limit() {
        for tau_s in [-40.0, -3.0, 0.0, 7.0] {
            let b = bounds(tau_s);
            for i in -400..=400 {
                let u = f64::from(i) * 0.5;
                for m in ConstraintMode::ALL {
                    let f = force(m.apply(u, &b), tau_s);
                    assert!(f.abs() <= 500.0 + 1e-9, "{m:?} u={u} f={f}");
                }
            }
            for m in ConstraintMode::ALL {
                for u in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    assert!(force(m.apply(u, &b), tau_s).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn saturation_passes_feasible_inputs_and_paper_40_is_a_relay() {
        let b = bounds(0.0);
        let mid = 0.5 * (b.u_min + b.u_max);
        assert_eq!(ConstraintMode::Saturate.apply(mid, &b), mid);
        // As printed, (40) never passes u through when u_max < u_min.
        for u in [b.u_max - 1.0, mid, b.u_min + 1.0] {
            let out = ConstraintMode::Paper40.apply(u, &b);
            assert!(out == b.u_max || out == b.u_min);
        }
        assert_eq!(ConstraintMode::Relay51.apply(b.u_max - 1.0, &b), b.u_max);
        assert_eq!(ConstraintMode::Relay51.apply(mid, &b), b.u_min);
        for m in ConstraintMode::ALL {
            assert_eq!(ConstraintMode::from_name(m.name()), Some(m));
        }
    }
}
