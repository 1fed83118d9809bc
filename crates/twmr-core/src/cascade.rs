//! The conventional method (Fig. 6): cascade PI/PD with a phase-lead
//! compensator and SPADO.
//!
//! The paper gives the gains (Table II) but not the exact PI form or the lead
//! transfer function (docs/model.md, section 2 item 9). The choices, each
//! documented here:
//! - position error `e = d^cmd - d` through the lead
//!   `L(s) = (1 + alpha T1 s) / (1 + T1 s)`, alpha = 2.04, T1 = 1.75 s; written
//!   as `L = alpha - (alpha - 1) / (1 + T1 s)`, so it uses the same exact
//!   zero-order-hold low-pass discretization as the observers;
//! - PI: `d''^ref = K_pt (e_L + K_it integral(e_L) dt)`, so `K_it` (listed as
//!   dimensionless in Table II) is the integral rate in 1/s; no anti-windup;
//! - pitch command from (49) with `d''^ref` in place of `d''^cmd` (the paper:
//!   "the cascade PI/PD derives theta_p^acc from d''^ref");
//! - PD on the pitch: `theta_p''^ref = K_pp (theta_p^cmd - theta_p) - K_dp theta_p'`
//!   (derivative on the measurement);
//! - SPADO turns it into `f_d` by (16), clamped to `+-f_d^limit` (37).
//!
//! Two option sets ([`CascadePreset`]): `"paper"` (the default), Table II
//! as printed, and `"tuned"` ([`CascadeOptions::tuned`]), the same structure
//! with gains designed for this robot model, the command's acceleration fed
//! forward and the reference limit on. With Table II gains the position loop
//! has no phase margin on this model (about -1 deg at 0.98 rad/s: the
//! closed-loop poles `0.008 +- 0.98j` 1/s on the linearized robot, for every
//! robot and load of docs/shaping.md), so it oscillates and, bounded by the
//! nonlinearities, settles into a limit cycle; docs/shaping.md, "The
//! cascade", has the analysis.

use crate::balancer::{Balancer, LawInput, LawOutput, PitchLaw};
use crate::error::CoreError;
use crate::math;
use crate::params::RobotParams;
use crate::plant::State;
use crate::shared::{Shared, SharedOptions};

/// Options of [`CascadeController`] (Table II defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CascadeOptions {
    /// `K_pp`, P-gain for theta_p (1/s^2).
    pub kpp: f64,
    /// `K_dp`, D-gain for theta_p (1/s).
    pub kdp: f64,
    /// `K_pt`, P-gain for d (1/s^2).
    pub kpt: f64,
    /// `K_it`, I-gain for d (1/s in this PI form).
    pub kit: f64,
    /// `alpha`, ratio of the phase-lead compensator.
    pub lead_alpha: f64,
    /// `T1`, time constant of the phase-lead compensator (s).
    pub lead_t1: f64,
    /// Clamp the PI's output `d''^ref` to the acceleration limit of command
    /// shaping ([`crate::shaping::ShapingOptions::limits`]), and hold the
    /// integral while it is clamped. Not in the paper (Fig. 6 has no limit);
    /// default off, so the paper's baseline is as printed. The cascade
    /// follows no acceleration feedforward: a large position error gives a
    /// large `d''^ref` and, by (49), a lean beyond what the robot recovers
    /// from (docs/shaping.md).
    pub limit_reference: bool,
    /// Add the command's acceleration `d''^cmd` to the PI's output:
    /// `d''^ref = d''^cmd + K_pt (e_L + K_it integral(e_L) dt)`, so the pitch
    /// command (49) holds the lean of the command's acceleration and the PI
    /// corrects only the error. Not in the paper (Fig. 6 feeds the position
    /// error alone); default off.
    pub feedforward: bool,
    /// Observers, arm and yaw loops, load estimation.
    pub shared: SharedOptions,
}

impl Default for CascadeOptions {
    /// [`CascadeOptions::paper`].
    fn default() -> Self {
        Self::paper()
    }
}

impl CascadeOptions {
    /// Fig. 6 with Table II gains as printed: no feedforward, no reference
    /// limit (the default).
    pub fn paper() -> Self {
        Self {
            kpp: 100.0,
            kdp: 20.0,
            kpt: 0.50,
            kit: 0.065,
            lead_alpha: 2.04,
            lead_t1: 1.75,
            limit_reference: false,
            feedforward: false,
            shared: SharedOptions::ideal(),
        }
    }

    /// The same structure (Fig. 6) designed for this robot model
    /// (docs/shaping.md, "The cascade"): the pitch PD of Table II (closed
    /// pitch loop `100 / (s + 10)^2`), the position loop's crossover near
    /// `omega_c = 1.2 rad/s` with a lead of ratio `alpha = 25` centred there
    /// (`T1 = 1 / (omega_c sqrt(alpha))`, 67 deg at most), `K_pt =
    /// omega_c^2 / sqrt(alpha)` and the PI's zero at `K_it = omega_c / 5`: on
    /// the linearized robot a phase margin of 42 deg, gain margins of +7 dB
    /// and -18 dB, and every closed-loop pole left of -0.17 1/s, for every
    /// robot and load of docs/shaping.md. With the command's acceleration fed
    /// forward ([`CascadeOptions::feedforward`]) and the reference limit on
    /// ([`CascadeOptions::limit_reference`], its conditional integration the
    /// anti-windup).
    pub fn tuned() -> Self {
        let wc = 1.2;
        let alpha: f64 = 25.0;
        let sqrt_alpha = math::sqrt(alpha);
        Self {
            kpt: wc * wc / sqrt_alpha,
            kit: wc / 5.0,
            lead_alpha: alpha,
            lead_t1: 1.0 / (wc * sqrt_alpha),
            limit_reference: true,
            feedforward: true,
            ..Self::paper()
        }
    }
}

/// The cascade's option sets: the value of the option `preset`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CascadePreset {
    /// [`CascadeOptions::paper`], Table II as printed (the default).
    Paper,
    /// [`CascadeOptions::tuned`], gains designed for this model, feedforward
    /// and the reference limit.
    Tuned,
}

impl CascadePreset {
    /// The options of the preset.
    pub fn options(self) -> CascadeOptions {
        match self {
            Self::Paper => CascadeOptions::paper(),
            Self::Tuned => CascadeOptions::tuned(),
        }
    }
}

/// The cascade's pitch law: lead + PI on the position, the pitch command
/// (49) from its output, PD on the pitch. No limits on `u` (the force is
/// clamped by the common tick, (37)).
#[derive(Clone, Debug)]
pub struct CascadeLaw {
    opts: CascadeOptions,
    lead_state: f64,
    lead_a: f64,
    integral: f64,
    /// `|d''^ref|` bound (m/s^2), `inf` unless `limit_reference`.
    accel_limit: f64,
}

/// The cascade PI/PD baseline (Fig. 6): [`CascadeLaw`] in the common tick
/// of [`Balancer`].
pub type CascadeController = Balancer<CascadeLaw>;

impl CascadeLaw {
    /// The options.
    pub fn options(&self) -> &CascadeOptions {
        &self.opts
    }
}

impl PitchLaw for CascadeLaw {
    /// The gains are fixed (Table II), and the model's `a1`, `b1` enter
    /// through the pitch command (49) each tick; only the bound of
    /// `limit_reference` follows the model.
    fn design(&mut self, shared: &Shared) -> Result<(), CoreError> {
        self.accel_limit = if self.opts.limit_reference {
            shared.options().shaping.limits(shared).accel
        } else {
            f64::INFINITY
        };
        Ok(())
    }

    fn reset(&mut self, _initial: &State) {
        self.lead_state = 0.0;
        self.integral = 0.0;
    }

    fn law(&mut self, shared: &Shared, input: &LawInput<'_>) -> LawOutput {
        let (c, x) = (&input.sample, input.x);
        let e = c.d - x[0];
        // Lead: alpha e - (alpha - 1) LPF_{1/T1}(e), the LPF discretized like
        // the observers' (exact zero-order hold).
        self.lead_state = self.lead_a * self.lead_state + (1.0 - self.lead_a) * e;
        let e_lead = self.opts.lead_alpha * e - (self.opts.lead_alpha - 1.0) * self.lead_state;
        let ts = self.opts.shared.ts;
        let integral = self.integral + ts * e_lead;
        let ff = if self.opts.feedforward { c.d_ddot } else { 0.0 };
        let raw = ff + self.opts.kpt * (e_lead + self.opts.kit * integral);
        // NaN passes (and is flagged by the tick), unlike `control::clamp`.
        let d_ddot_ref = if raw.abs() > self.accel_limit {
            self.accel_limit.copysign(raw)
        } else {
            raw
        };
        let theta_cmd = shared.theta_p_cmd(d_ddot_ref);
        let u = self.opts.kpp * (theta_cmd - x[2]) - self.opts.kdp * x[6];
        // Conditional integration while clamped (always open without
        // `limit_reference`: the bound is then infinite).
        if integral.is_finite() && raw == d_ddot_ref {
            self.integral = integral;
        }
        LawOutput::new(u, u, c.d, theta_cmd)
    }
}

impl CascadeController {
    /// A controller that believes the robot is `model`.
    ///
    /// # Errors
    /// [`CoreError`] for invalid parameters or options (named).
    pub fn new(model: RobotParams, opts: CascadeOptions) -> Result<Self, CoreError> {
        let shared = Shared::new(model, opts.shared)?;
        for (name, v, ok) in [
            ("kpp", opts.kpp, opts.kpp >= 0.0),
            ("kdp", opts.kdp, opts.kdp >= 0.0),
            ("kpt", opts.kpt, opts.kpt >= 0.0),
            ("kit", opts.kit, opts.kit >= 0.0),
            ("lead_alpha", opts.lead_alpha, opts.lead_alpha > 0.0),
            ("lead_t1", opts.lead_t1, opts.lead_t1 > 0.0),
        ] {
            if !(v.is_finite() && ok) {
                return Err(CoreError::InvalidArgument {
                    name,
                    value: v,
                    expected: "a finite gain in range (> 0 for the lead, >= 0 otherwise)",
                });
            }
        }
        let law = CascadeLaw {
            lead_a: math::exp(-opts.shared.ts / opts.lead_t1),
            opts,
            lead_state: 0.0,
            integral: 0.0,
            accel_limit: f64::INFINITY,
        };
        Ok(Balancer::from_parts(shared, law))
    }

    /// The options.
    pub fn options(&self) -> &CascadeOptions {
        &self.law().opts
    }
}
