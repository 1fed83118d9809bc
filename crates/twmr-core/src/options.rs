//! The controllers' options by name: one declaration per controller.
//!
//! As [`crate::params`] does for the robot's parameters, this module is the
//! one place where the names of the controllers' options (the Python keyword
//! and TOML names), their documentation, unit and kind are written. Each
//! options struct ([`PfcOptions`], [`CascadeOptions`], [`LqrOptions`],
//! `MpcOptions`) implements [`Options`]: a static table of [`OptionInfo`], in
//! the order options are applied, each with a getter and a setter into the
//! struct. The defaults are the struct's `Default` (read through the getter),
//! the ranges are checked where they always were, by the controller's `new`;
//! the setters check the kind of the value, whole numbers against their type,
//! enumerated names ([`Named`]) and options that depend on another one.
//!
//! A binding (Python, a configuration file) needs no option name of its own:
//! it reads a value of the [`OptionKind`] each [`OptionInfo`] asks for, in
//! the table's order, and hands it to [`OptionInfo::set`]. No heap: names are
//! `&'static str`, values [`OptionValue`], and the tables are `static`.
//!
//! The options shared by every controller (observers, arm and yaw loops,
//! load estimation), the `B3` of the PFC, LQR and MPC models and the LQR's
//! cost weights (LQR and MPC) are each declared once and included in the
//! tables of the controllers that have them.
//!
//! ## Adding a controller kind
//!
//! 1. Its options struct (with `Default`) and controller in a module of
//!    their own, the controller implementing [`crate::control::Controller`].
//! 2. Here: its table, `options!([groups..., options] { TheOptions, "TheController
//!    option"; ... })` with the groups it shares (`shared_options`,
//!    `b3_options`, `weight_options`) and its own options, one `/// doc` and
//!    one `name: Type, "unit" = |o| o.field;` each; `configured!(TheController
//!    => TheOptions)`; and a variant of [`ControllerKind`] with its name.
//! 3. The Python binding (`crates/twmr-py/src/control.rs`): one line of its
//!    `kinds!` registration (it does not build until then: it matches on
//!    [`ControllerKind`]). Option names, kinds, defaults and errors come from
//!    the table; `twmr._core.option_schema(kind)` lists them.
//! 4. The Python package: its class (`_kind = "..."`) and one entry of
//!    `twmr.kinds.KINDS`.

use crate::cascade::{CascadeController, CascadeOptions, CascadePreset};
use crate::command::Interpolation;
use crate::constraints::ConstraintMode;
use crate::error::CoreError;
use crate::lqr::{LqrController, LqrOptions, LqrReference};
use crate::monitor::{AccelerationModel, SpeedEstimate};
use crate::observers::ObserverGain;
use crate::params::RobotParams;
use crate::pfc::{CoincidenceRounding, EmSign, OffsetFree, PfcController, PfcOptions};
use crate::plant::Integrator;
use crate::shared::{B3Source, LatchSource, LoadEstimation, PitchCommand};

/// What kind of value an option takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OptionKind {
    /// A real number ([`OptionValue::Number`]).
    Number,
    /// `true` or `false` ([`OptionValue::Flag`]).
    Flag,
    /// A whole number from 0 to `max` ([`OptionValue::Count`]).
    Count {
        /// The largest value the field holds.
        max: u64,
    },
    /// One of the names `names` (comma separated) ([`OptionValue::Name`]).
    Name {
        /// The accepted names, as [`Named::NAMES`].
        names: &'static str,
    },
    /// Two real numbers ([`OptionValue::Pair`]).
    Pair,
}

impl OptionKind {
    /// A short name of the kind (`"number"`, `"flag"`, `"count"`, `"name"`,
    /// `"pair"`), for schemas.
    pub fn name(self) -> &'static str {
        match self {
            Self::Number => "number",
            Self::Flag => "flag",
            Self::Count { .. } => "count",
            Self::Name { .. } => "name",
            Self::Pair => "pair",
        }
    }

    /// What a value of this kind is, in words.
    pub fn expected(self) -> &'static str {
        match self {
            Self::Number => "a number",
            Self::Flag => "true or false",
            Self::Count { .. } => "a whole number >= 0",
            Self::Name { .. } => "a name",
            Self::Pair => "two numbers",
        }
    }
}

/// The value of one option, borrowed from the caller for names.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OptionValue<'a> {
    /// A real number.
    Number(f64),
    /// A flag.
    Flag(bool),
    /// A whole number.
    Count(u64),
    /// A name (of a [`Named`] enum).
    Name(&'a str),
    /// Two numbers.
    Pair([f64; 2]),
    /// No value: the option is derived from others (e.g. SPADO's nominal
    /// inertias from the model) or does not apply (e.g. `load_update_period`
    /// without continuous load estimation). Only getters return it.
    Unset,
}

/// A Rust type an option field has, and its conversion from and to
/// [`OptionValue`].
pub trait OptionType: Sized + Copy {
    /// The kind of value.
    const KIND: OptionKind;
    /// The value of `self`.
    fn to_value(self) -> OptionValue<'static>;
    /// `self` from `v`, the value given for the option `name`.
    ///
    /// # Errors
    /// [`CoreError::InvalidArgument`] if `v` is of another kind or out of the
    /// type's range; [`CoreError::UnknownName`] for an unknown name.
    fn from_value(name: &'static str, v: OptionValue<'_>) -> Result<Self, CoreError>;
}

pub(crate) fn wrong_kind(name: &'static str, kind: OptionKind) -> CoreError {
    CoreError::InvalidArgument {
        name,
        value: f64::NAN,
        expected: kind.expected(),
    }
}

macro_rules! plain_type {
    ($($t:ty => $kind:ident, $variant:ident);+) => {$(
        impl OptionType for $t {
            const KIND: OptionKind = OptionKind::$kind;
            fn to_value(self) -> OptionValue<'static> {
                OptionValue::$variant(self)
            }
            fn from_value(name: &'static str, v: OptionValue<'_>) -> Result<Self, CoreError> {
                match v {
                    OptionValue::$variant(x) => Ok(x),
                    _ => Err(wrong_kind(name, Self::KIND)),
                }
            }
        }
    )+};
}
plain_type!(f64 => Number, Number; bool => Flag, Flag; [f64; 2] => Pair, Pair);

macro_rules! count_type {
    ($($t:ty, $expected:literal);+) => {$(
        impl OptionType for $t {
            const KIND: OptionKind = OptionKind::Count { max: <$t>::MAX as u64 };
            fn to_value(self) -> OptionValue<'static> {
                OptionValue::Count(self as u64)
            }
            fn from_value(name: &'static str, v: OptionValue<'_>) -> Result<Self, CoreError> {
                match v {
                    OptionValue::Count(n) => <$t>::try_from(n).map_err(|_| {
                        CoreError::InvalidArgument { name, value: n as f64, expected: $expected }
                    }),
                    _ => Err(wrong_kind(name, Self::KIND)),
                }
            }
        }
    )+};
}
count_type!(u32, "a whole number < 2^32"; usize, "a whole number that fits in usize");

/// `None` is [`OptionValue::Unset`] (a value derived from others, or an
/// option that does not apply); a value given is always `Some`.
impl<T: OptionType> OptionType for Option<T> {
    const KIND: OptionKind = T::KIND;
    fn to_value(self) -> OptionValue<'static> {
        match self {
            Some(x) => x.to_value(),
            None => OptionValue::Unset,
        }
    }
    fn from_value(name: &'static str, v: OptionValue<'_>) -> Result<Self, CoreError> {
        T::from_value(name, v).map(Some)
    }
}

/// An enum whose values have names (the Python/TOML names).
pub trait Named: Copy + PartialEq + 'static {
    /// What the names are names of, for messages (`"rounding"`).
    const WHAT: &'static str;
    /// Every value, in order.
    const ALL: &'static [Self];
    /// Every name, comma separated, in the order of [`Named::ALL`].
    const NAMES: &'static str;
    /// The name of `self`.
    fn name(self) -> &'static str;
    /// The value named `name`, if any.
    fn lookup(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|v| v.name() == name)
    }
    /// The value named `name`.
    ///
    /// # Errors
    /// [`CoreError::UnknownName`] listing [`Named::NAMES`].
    fn parse(name: &str) -> Result<Self, CoreError> {
        Self::lookup(name).ok_or_else(|| CoreError::UnknownName {
            what: Self::WHAT,
            name: name.into(),
            expected: Self::NAMES,
        })
    }
}

/// `impl Named` (and [`OptionType`]) for an enum: either from a list of
/// `Variant => "name"` (which also gives the enum inherent `NAMES`, `name`
/// and `from_name`, as the older enums have), or, with `inherent`, from the
/// enum's own `NAMES` and `name` (the enums that had them before this module).
macro_rules! named {
    ($t:ty, $what:literal, { $v0:ident => $n0:literal $(, $v:ident => $n:literal)* $(,)? }) => {
        impl $t {
            /// The accepted names, comma separated (as used in Python and TOML).
            pub const NAMES: &'static str = concat!($n0 $(, ", ", $n)*);

            /// The value named `name` (see [`Named::parse`] for an error
            /// that lists the names).
            pub fn from_name(name: &str) -> Option<Self> {
                <Self as $crate::options::Named>::lookup(name)
            }

            /// The name of this value.
            pub const fn name(self) -> &'static str {
                match self {
                    Self::$v0 => $n0,
                    $(Self::$v => $n,)*
                }
            }
        }
        named!($t, $what, inherent [$v0 $(, $v)*]);
    };
    ($t:ty, $what:literal, inherent [$($v:ident),+]) => {
        impl $crate::options::Named for $t {
            const WHAT: &'static str = $what;
            const ALL: &'static [Self] = &[$(Self::$v),+];
            const NAMES: &'static str = <$t>::NAMES;
            fn name(self) -> &'static str {
                <$t>::name(self)
            }
        }
        impl $crate::options::OptionType for $t {
            const KIND: $crate::options::OptionKind = $crate::options::OptionKind::Name { names: <$t>::NAMES };
            fn to_value(self) -> $crate::options::OptionValue<'static> {
                $crate::options::OptionValue::Name(<$t>::name(self))
            }
            fn from_value(name: &'static str, v: $crate::options::OptionValue<'_>,
            ) -> Result<Self, $crate::CoreError> {
                match v {
                    $crate::options::OptionValue::Name(s) => <Self as $crate::options::Named>::parse(s),
                    _ => Err($crate::options::wrong_kind(name, Self::KIND)),
                }
            }
        }
    };
}

#[cfg(feature = "std")]
pub(crate) use named;

named!(Integrator, "integrator", inherent [Rk4, SemiImplicitEuler]);
named!(Interpolation, "interpolation", inherent [Linear, Pchip, Spline]);
named!(ConstraintMode, "constraint", inherent [Saturate, Paper40, Relay51]);
#[cfg(feature = "std")]
named!(crate::mpc::MpcSolver, "solver", inherent [ActiveSet, Clarabel]);
#[cfg(not(feature = "std"))]
named!(crate::mpc::MpcSolver, "solver", inherent[ActiveSet]);
impl OffsetFree {
    /// The name of this mode (the names of [`OffsetFree::NAMES`]).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Off => "off",
            Self::Disturbance => "disturbance",
            Self::DisturbanceAtRest => "disturbance_at_rest",
            Self::PositionIntegral => "position_integral",
        }
    }
}
named!(SpeedEstimate, "speed_estimate", { Encoders => "encoders", Fused => "fused" });
named!(AccelerationModel, "acceleration_model", { Balance => "balance", Force => "force" });
named!(OffsetFree, "offset_free", inherent [Off, Disturbance, DisturbanceAtRest, PositionIntegral]);
named!(CoincidenceRounding, "rounding", { Round => "round", Floor => "floor", Ceil => "ceil" });
named!(B3Source, "b3", { Linearized => "linearized", Paper45 => "paper_45" });
named!(EmSign, "e_m_sign", { Consistent => "consistent", Paper24 => "paper_24" });
named!(PitchCommand, "pitch_command", { Balanced => "balanced", Paper49 => "paper_49" });
named!(ObserverGain, "observer_gain", { Exact => "exact", Printed => "printed" });
named!(LatchSource, "latch_source", {
    Rtob => "rtob",
    RtobAverage => "rtob_average",
    AveragePosture => "average_posture",
});

/// The mode of [`LoadEstimation`] without its data: the value of the option
/// `load_estimation`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoadMode {
    /// [`LoadEstimation::Off`].
    Off,
    /// [`LoadEstimation::LatchAtStart`].
    LatchAtStart,
    /// [`LoadEstimation::Continuous`] (period and `update_inertias` are the
    /// options `load_update_period`, `update_inertias`).
    Continuous,
}
named!(LoadMode, "load_estimation", {
    Off => "off",
    LatchAtStart => "latch_at_start",
    Continuous => "continuous",
});

impl LoadMode {
    /// The `load_update_period` and `update_inertias` a switch to
    /// [`LoadMode::Continuous`] starts from when the estimation was not
    /// continuous before: every 10 ticks, inertias fixed.
    pub const CONTINUOUS: LoadEstimation = LoadEstimation::Continuous {
        period: 10,
        update_inertias: false,
    };

    /// The mode of `e`.
    pub fn of(e: LoadEstimation) -> Self {
        match e {
            LoadEstimation::Off => Self::Off,
            LoadEstimation::LatchAtStart => Self::LatchAtStart,
            LoadEstimation::Continuous { .. } => Self::Continuous,
        }
    }

    /// `e` switched to this mode, keeping its period and `update_inertias`
    /// if it was continuous already.
    pub fn apply(self, e: LoadEstimation) -> LoadEstimation {
        match (self, e) {
            (Self::Off, _) => LoadEstimation::Off,
            (Self::LatchAtStart, _) => LoadEstimation::LatchAtStart,
            (Self::Continuous, c @ LoadEstimation::Continuous { .. }) => c,
            (Self::Continuous, _) => Self::CONTINUOUS,
        }
    }
}

/// The `(period, update_inertias)` of [`LoadEstimation::Continuous`],
/// `None` for the other modes.
fn continuous(e: LoadEstimation) -> Option<(u32, bool)> {
    match e {
        LoadEstimation::Continuous {
            period,
            update_inertias,
        } => Some((period, update_inertias)),
        _ => None,
    }
}

/// Change the data of [`LoadEstimation::Continuous`] with `write`; for the
/// other modes [`CoreError::OptionNeeds`] naming the option `name`.
fn in_continuous(
    e: &mut LoadEstimation,
    name: &'static str,
    write: impl FnOnce(&mut u32, &mut bool),
) -> Result<(), CoreError> {
    match e {
        LoadEstimation::Continuous {
            period,
            update_inertias,
        } => {
            write(period, update_inertias);
            Ok(())
        }
        _ => Err(CoreError::OptionNeeds {
            name,
            needs: NEEDS_CONTINUOUS,
        }),
    }
}

const NEEDS_CONTINUOUS: &str = "load_estimation=\"continuous\"";

/// The PFC's presets: the value of the option `preset`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// [`PfcOptions::default`], robot-ready.
    Default,
    /// [`PfcOptions::paper`], the method as printed.
    Paper,
    /// [`PfcOptions::offset_free`]: the default's design for exact
    /// measurements.
    OffsetFree,
    /// [`PfcOptions::ideal`]: the defaults before the robot-ready ones, for
    /// exact measurements (the paper reproduction's PFC).
    Ideal,
}
named!(Preset, "preset", {
    Default => "default",
    Paper => "paper",
    OffsetFree => "offset_free",
    Ideal => "ideal",
});

impl Preset {
    /// The options of the preset.
    pub fn options(self) -> PfcOptions {
        match self {
            Self::Default => PfcOptions::default(),
            Self::Paper => PfcOptions::paper(),
            Self::OffsetFree => PfcOptions::offset_free(),
            Self::Ideal => PfcOptions::ideal(),
        }
    }

    /// The preset `o` is, if it is one unchanged.
    pub fn of(o: &PfcOptions) -> Option<Self> {
        Self::ALL.iter().copied().find(|p| p.options() == *o)
    }
}

/// The presets of the LQR and the MPC: the value of their option `preset`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaselinePreset {
    /// The robot-ready defaults ([`LqrOptions::default`],
    /// `MpcOptions::default`).
    Default,
    /// The defaults before the robot-ready ones, for exact measurements
    /// ([`LqrOptions::ideal`], `MpcOptions::ideal`).
    Ideal,
}
named!(BaselinePreset, "preset", { Default => "default", Ideal => "ideal" });

/// An options struct with an [`BaselinePreset::Ideal`] form.
pub trait Ideal: Options + PartialEq {
    /// The options for exact measurements.
    fn ideal() -> Self;
}

impl Ideal for LqrOptions {
    fn ideal() -> Self {
        LqrOptions::ideal()
    }
}

impl Ideal for crate::mpc::MpcOptions {
    fn ideal() -> Self {
        crate::mpc::MpcOptions::ideal()
    }
}

impl BaselinePreset {
    /// The options of the preset.
    pub fn options<O: Ideal>(self) -> O {
        match self {
            Self::Default => O::default(),
            Self::Ideal => O::ideal(),
        }
    }

    /// The preset `o` is, if it is one unchanged.
    pub fn of<O: Ideal>(o: &O) -> Option<Self> {
        Self::ALL.iter().copied().find(|p| p.options::<O>() == *o)
    }
}

named!(LqrReference, "reference", { Balanced => "balanced", Inversion => "inversion" });
named!(CascadePreset, "cascade preset", { Paper => "paper", Tuned => "tuned" });

impl CascadePreset {
    /// The preset `o` is, if it is one unchanged.
    pub fn of(o: &CascadeOptions) -> Option<Self> {
        Self::ALL.iter().copied().find(|p| p.options() == *o)
    }
}

/// One option of the options struct `O`: its name, documentation, unit,
/// kind, and how to read and write it.
pub struct OptionInfo<O: 'static> {
    /// The Python/TOML name.
    pub name: &'static str,
    /// Its doc comment (see [`OptionInfo::doc`]).
    doc: &'static str,
    /// SI unit, `""` for none.
    pub unit: &'static str,
    /// The kind of value it takes.
    pub kind: OptionKind,
    get: fn(&O) -> OptionValue<'static>,
    set: fn(&mut O, OptionValue<'_>) -> Result<(), CoreError>,
}

impl<O> core::fmt::Debug for OptionInfo<O> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("OptionInfo")
            .field("name", &self.name)
            .field("unit", &self.unit)
            .field("kind", &self.kind)
            .finish_non_exhaustive()
    }
}

impl<O> OptionInfo<O> {
    /// What it does, with the paper's equation numbers (its doc comment in
    /// the table, one line).
    pub fn doc(&self) -> &'static str {
        self.doc.trim_start()
    }

    /// The option's value in `o`.
    pub fn get(&self, o: &O) -> OptionValue<'static> {
        (self.get)(o)
    }

    /// Set the option in `o` to `v`.
    ///
    /// # Errors
    /// As [`OptionType::from_value`], and [`CoreError::OptionNeeds`] for an
    /// option that does not apply with the others' values.
    pub fn set(&self, o: &mut O, v: OptionValue<'_>) -> Result<(), CoreError> {
        (self.set)(o, v)
    }
}

impl<O: Default> OptionInfo<O> {
    /// The option's default (its value in `O::default()`).
    pub fn default_value(&self) -> OptionValue<'static> {
        (self.get)(&O::default())
    }
}

/// An options struct whose options have names.
pub trait Options: Copy + Default + 'static {
    /// What an option of this struct is called in messages
    /// (`"PfcController option"`).
    const WHAT: &'static str;
    /// Every option's name, comma separated, in the order of
    /// [`Options::OPTIONS`].
    const NAMES: &'static str;
    /// Every option, in the order they are applied: an option that resets
    /// others (`preset`) or that others depend on (`load_estimation`) comes
    /// before them.
    const OPTIONS: &'static [OptionInfo<Self>];

    /// The option called `name`.
    ///
    /// # Errors
    /// [`CoreError::UnknownName`] listing [`Options::NAMES`].
    fn option(name: &str) -> Result<&'static OptionInfo<Self>, CoreError> {
        Self::OPTIONS
            .iter()
            .find(|o| o.name == name)
            .ok_or_else(|| CoreError::UnknownName {
                what: Self::WHAT,
                name: name.into(),
                expected: Self::NAMES,
            })
    }

    /// Set the option called `name` to `v`.
    ///
    /// # Errors
    /// As [`Options::option`] and [`OptionInfo::set`].
    fn set(&mut self, name: &str, v: OptionValue<'_>) -> Result<(), CoreError> {
        Self::option(name)?.set(self, v)
    }

    /// The value of the option called `name`.
    ///
    /// # Errors
    /// As [`Options::option`].
    fn get(&self, name: &str) -> Result<OptionValue<'static>, CoreError> {
        Ok(Self::option(name)?.get(self))
    }
}

/// A controller built from a robot model and an [`Options`] struct.
pub trait Configured: Sized {
    /// Its options.
    type Options: Options;
    /// The controller believing `model`, with `options`.
    ///
    /// # Errors
    /// The controller's `new`: options out of range, a design without gains.
    fn configure(model: RobotParams, options: Self::Options) -> Result<Self, CoreError>;
}

macro_rules! configured {
    ($($c:ty => $o:ty),+) => {$(
        impl Configured for $c {
            type Options = $o;
            fn configure(model: RobotParams, options: $o) -> Result<Self, CoreError> {
                <$c>::new(model, options)
            }
        }
    )+};
}
configured!(PfcController => PfcOptions, CascadeController => CascadeOptions,
    LqrController => LqrOptions);
configured!(crate::mpc::MpcController => crate::mpc::MpcOptions);

/// The controller kinds, by the name Python, TOML files and the command
/// line use (the `kind` of `twmr._core.Controller`). A binding matches on it,
/// so a kind added here does not build until each binding registers it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerKind {
    /// [`PfcController`], the proposed method.
    Pfc,
    /// [`CascadeController`], the conventional cascade PI/PD.
    Cascade,
    /// [`LqrController`].
    Lqr,
    /// [`crate::mpc::MpcController`].
    Mpc,
}
named!(ControllerKind, "controller kind", {
    Pfc => "pfc",
    Cascade => "cascade",
    Lqr => "lqr",
    Mpc => "mpc",
});

/// The table of an options struct, from `[groups...] { Struct, "what"; own
/// options }`: each group macro appends its options and hands on to the next;
/// the last, `options!`, writes the `impl Options`. An option is
/// `/// doc` then `name: Type, "unit" = |o| place;` (read and written at `place`) or
/// `... = |o| value, set |o, v| result;` (a getter expression and a setter
/// returning `Result<(), CoreError>`, for options that are not one field).
macro_rules! options {
    ([] { $o_ty:ty, $what:literal;
        $( $(#[doc = $doc:literal])+ $name:ident : $ty:ty, $unit:literal
            = |$o:ident| $get:expr $(, set |$so:ident, $v:ident| $set:expr)? ; )+
    }) => {
        impl Options for $o_ty {
            const WHAT: &'static str = $what;
            const NAMES: &'static str = options!(@join $(stringify!($name)),+);
            const OPTIONS: &'static [OptionInfo<Self>] = &[$(
                OptionInfo {
                    name: stringify!($name),
                    doc: concat!($($doc),+),
                    unit: $unit,
                    kind: <$ty as OptionType>::KIND,
                    get: |$o: &$o_ty| <$ty as OptionType>::to_value($get),
                    set: |$o: &mut $o_ty, value: OptionValue<'_>| {
                        let value = <$ty as OptionType>::from_value(stringify!($name), value)?;
                        options!(@set $o, value, $get $(, |$so, $v| $set)?)
                    },
                },
            )+];
        }
    };
    ([$next:ident $(, $rest:ident)*] { $($acc:tt)* }) => {
        $next! { [$($rest),*] { $($acc)* } }
    };
    (@join $first:expr $(, $rest:expr)*) => { concat!($first $(, ", ", $rest)*) };
    (@set $o:ident, $value:ident, $place:expr) => {{
        $place = $value;
        Ok(())
    }};
    (@set $o:ident, $value:ident, $place:expr, |$so:ident, $v:ident| $set:expr) => {{
        let ($so, $v) = ($o, $value);
        $set
    }};
}

/// The options of [`crate::shared::SharedOptions`], in every controller's `shared` field.
macro_rules! shared_options {
    ([$next:ident $(, $rest:ident)*] { $($acc:tt)* }) => { $next! { [$($rest),*] { $($acc)*
        /// Controller sampling period Ts (Table II: 1 ms).
        ts: f64, "s" = |o| o.shared.ts;
        /// SPADO cut-off g_sp (17) (Table II: 2 pi 4).
        spado_cutoff: f64, "rad/s" = |o| o.shared.spado_cutoff;
        /// Cut-off g_rp of the pitch RTOB (41) (Table II: 2 pi 15).
        rtob_cutoff_pitch: f64, "rad/s" = |o| o.shared.rtob.cutoff_pitch;
        /// Cut-off g_ra of the arm RTOB (42) (Table II: 2 pi 15).
        rtob_cutoff_arm: f64, "rad/s" = |o| o.shared.rtob.cutoff_arm;
        /// Remove the model's Coriolis terms from the RTOB's input (41)-(42).
        rtob_coriolis: bool, "" = |o| o.shared.rtob.coriolis;
        /// Remove the model's friction torques from the RTOB's input (41)-(42).
        rtob_friction: bool, "" = |o| o.shared.rtob.friction;
        /// Add the rate of the inertia matrix (M' q')_i to the RTOB's input, which makes it an
        /// exact momentum observer (not in (41)-(42); off as printed).
        rtob_inertia_rate: bool, "" = |o| o.shared.rtob.inertia_rate;
        /// Update a1 by (43) only when |sin theta_p| > a1_guard, in [0, 1).
        a1_guard: f64, "" = |o| o.shared.rtob.a1_guard;
        /// Arm PD (47): K_pf (Table II: 100).
        arm_kp: f64, "1/s^2" = |o| o.shared.arm.kp;
        /// Arm PD (47): K_df (Table II: 20).
        arm_kd: f64, "1/s" = |o| o.shared.arm.kd;
        /// Arm DOB cut-off g_ad (47) (Table II: 2 pi 5).
        arm_cutoff: f64, "rad/s" = |o| o.shared.arm.cutoff;
        /// Yaw PD (48): K_pr (Table II: 100).
        yaw_kp: f64, "1/s^2" = |o| o.shared.yaw.kp;
        /// Yaw PD (48): K_dr (Table II: 20).
        yaw_kd: f64, "1/s" = |o| o.shared.yaw.kd;
        /// Yaw DOB cut-off g_rd (48) (Table II: 2 pi 4).
        yaw_cutoff: f64, "rad/s" = |o| o.shared.yaw.cutoff;
        /// How the RTOB's estimates (43)-(44) reach the model: latched at the motion start,
        /// continuously (the paper's literal reading) or never.
        load_estimation: LoadMode, "" = |o| LoadMode::of(o.shared.load_estimation),
            set |o, v| {
                o.shared.load_estimation = v.apply(o.shared.load_estimation);
                Ok(())
            };
        /// With load_estimation="continuous": ticks between model updates (43)-(44), >= 1.
        load_update_period: Option<u32>, "ticks" = |o| continuous(o.shared.load_estimation).map(|(period, _)| period),
            set |o, v| in_continuous(&mut o.shared.load_estimation, "load_update_period",
                |period, _| *period = v.unwrap_or(*period));
        /// With load_estimation="continuous": the internal model's nominal inertias follow the
        /// load implied by b1 (44) too.
        update_inertias: Option<bool>, "" = |o| continuous(o.shared.load_estimation).map(|(_, inertias)| inertias),
            set |o, v| in_continuous(&mut o.shared.load_estimation, "update_inertias",
                |_, inertias| *inertias = v.unwrap_or(*inertias));
        /// At reset, take the load implied by the measured posture read as balanced (G3 = 0,
        /// (8)); not in the paper.
        load_from_initial_posture: bool, "" = |o| o.shared.load_from_initial_posture;
        /// Pitch of the posture of the nominal inertias (12) (section III-E: 0).
        nominal_theta_p: f64, "rad" = |o| o.shared.nominal_posture.0;
        /// Arm angle of the posture of the nominal inertias (12) (section III-E: pi/2).
        nominal_theta_a: f64, "rad" = |o| o.shared.nominal_posture.1;
        /// SPADO's nominal inertia m_n11 (12), (16)-(17); unset: the a priori model's at the
        /// nominal posture.
        spado_m_n11: Option<f64>, "kg" = |o| o.shared.spado_nominal[0];
        /// SPADO's nominal inertia m_n31 (12), (16)-(17); unset: the a priori model's at the
        /// nominal posture.
        spado_m_n31: Option<f64>, "kg m" = |o| o.shared.spado_nominal[1];
        /// SPADO's nominal inertia m_n33 (12), (16)-(17); unset: the a priori model's at the
        /// nominal posture.
        spado_m_n33: Option<f64>, "kg m^2" = |o| o.shared.spado_nominal[2];
        /// With load_estimation="latch_at_start", also follow the RTOB's load estimate every
        /// this many ticks while the command holds; 0: only latch.
        hold_tracking_period: u32, "ticks" = |o| o.shared.hold_tracking_period;
        /// While measurements are bad, hold the last good torque this many ticks, then output
        /// zero torque; not in the paper.
        fault_hold_ticks: u32, "ticks" = |o| o.shared.fault_hold_ticks;
        /// What the latch at the motion start reads: the RTOB's b1 (44), its average over the
        /// hold, or the averaged posture.
        latch_source: LatchSource, "" = |o| o.shared.latch_source;
        /// Time constant of the averages over the hold (latch_source).
        posture_average_time: f64, "s" = |o| o.shared.posture_average_time;
        /// The rate gain of every observer, (17), (41)-(42), (47)-(48): exact for a held input,
        /// or the printed cut-off g.
        observer_gain: ObserverGain, "" = |o| o.shared.observer_gain;
        /// The sign of b1 in the pitch command (49): the balanced lean +b1/a1, or the printed
        /// -b1/a1.
        pitch_command: PitchCommand, "" = |o| o.shared.pitch_command;
        /// Command shaping (not in the paper): make infeasible commands feasible for the
        /// believed robot; off, every command passes through and the report still says which
        /// would have been shaped.
        shaping: bool, "" = |o| o.shared.shaping.enabled;
        /// Shaping: the fraction of the force-limited acceleration f_d^limit / m_n11 (37) a
        /// command may ask for (> 0).
        shaping_force_fraction: f64, "" = |o| o.shared.shaping.force_fraction;
        /// Shaping: the friction coefficient of the ground assumed (> 0, inf for none);
        /// traction bounds the acceleration by mu g.
        shaping_friction: f64, "" = |o| o.shared.shaping.friction;
        /// Shaping: the largest steady lean |theta_p^cmd| a command may ask for by (49), in
        /// (0, pi/2].
        shaping_pitch_limit: f64, "rad" = |o| o.shared.shaping.pitch_limit;
        /// Shaping: an acceleration limit of the user's (> 0, inf for none).
        shaping_max_accel: f64, "m/s^2" = |o| o.shared.shaping.max_accel;
        /// Shaping: a speed limit (> 0, inf for none).
        shaping_max_speed: f64, "m/s" = |o| o.shared.shaping.max_speed;
        /// Shaping: the shortest acceleration phase of a profile shaping builds (> 0).
        shaping_min_phase_time: f64, "s" = |o| o.shared.shaping.min_phase_time;
        /// Channel monitor (not in the paper): ticks a rule must hold before its flag (frozen,
        /// imu_stale, encoders_stale) is raised (>= 1).
        stale_ticks: u32, "ticks" = |o| o.shared.monitor.stale_ticks;
        /// Channel monitor: |theta_p'| above which the body counts as rotating.
        rotation_rate: f64, "rad/s" = |o| o.shared.monitor.rotation_rate;
        /// Channel monitor: while the encoders are stale, d and d' by dead reckoning from the
        /// IMU through (49) read backwards; off: detection only.
        dead_reckoning: bool, "" = |o| o.shared.monitor.dead_reckoning;
        /// Channel monitor: the gap between the encoders' speed and the IMU's estimate above
        /// which a wheel counts as spinning (or locked); inf: no slip detection. Not in the paper.
        slip_speed: f64, "m/s" = |o| o.shared.monitor.slip_speed;
        /// Channel monitor: time constant of the pull of the speed estimate to the encoders.
        slip_time_constant: f64, "s" = |o| o.shared.monitor.slip_time_constant;
        /// Channel monitor: the factor on the wheel force while a slip lasts.
        slip_force_factor: f64, "" = |o| o.shared.monitor.slip_force_factor;
        /// Channel monitor: while a slip lasts, also bound |f_d| by slip_traction times the believed
        /// weight (a friction coefficient > 0; inf: the factor alone).
        slip_traction: f64, "" = |o| o.shared.monitor.slip_traction;
        /// Channel monitor: the longest slip; then the encoders are believed again.
        max_slip_time: f64, "s" = |o| o.shared.monitor.max_slip_time;
        /// Channel monitor: where d' comes from: "encoders" (as measured) or "fused" (the
        /// encoders' speed below 1/slip_time_constant, the linearized balance's acceleration
        /// integrated above it; no lag for a right model). Not in the paper.
        speed_estimate: SpeedEstimate, "" = |o| o.shared.monitor.speed_estimate;
        /// Channel monitor: a slip starts only if an estimate pulled to the encoders with this
        /// time constant is also more than half of slip_speed off (a spinning wheel parts from
        /// the model at once, a wrong model slowly); inf: the gap alone.
        slip_onset_time: f64, "s" = |o| o.shared.monitor.slip_onset_time;
        /// Channel monitor: the model of the axle's acceleration that dead reckoning, slip
        /// detection and the fused speed integrate: "balance", the linearized balance (the d and
        /// theta_p rows of (5) with f_d eliminated; biased by a load not yet known), or "force",
        /// the d row with the applied wheel force (unbiased at rest and cruise).
        acceleration_model: AccelerationModel, "" = |o| o.shared.monitor.acceleration_model;
        /// Channel monitor: the time constant T_b of an acceleration-bias state of the speed
        /// estimate, which takes out a constant error of the acceleration model (wheel friction,
        /// a load not yet known); > 0, inf: none.
        acceleration_bias_time_constant: f64, "s" = |o| o.shared.monitor.acceleration_bias_time_constant;
        /// The friction coefficient mu_hat of a traction bound added to the force limit (37),
        /// |f_d| <= min(f_d^limit, mu_hat N_hat); inf: (37) alone. Not in the paper.
        traction_limit: f64, "" = |o| o.shared.traction_limit;
        /// Time constant T of the fused pitch rate the law and the arm loop act on: the gyro below
        /// 1/T, the last tick's limited pitch acceleration (16) integrated above it (>= 0; 0: the
        /// gyro as measured). Not in the paper.
        pitch_rate_time_constant: f64, "s" = |o| o.shared.pitch_rate_time_constant;
        /// Attitude estimator (ticks given raw IMU channels; not in the paper): the crossover T
        /// of its complementary filter (> 0); faster than it the gyro counts, slower the
        /// accelerometer's tilt.
        attitude_time_constant: f64, "s" = |o| o.shared.attitude.time_constant;
        /// Attitude estimator: the time constant T_b of its gyro-bias state (> 0; inf: no bias
        /// estimation, a pitch error of the bias times T).
        gyro_bias_time_constant: f64, "s" = |o| o.shared.attitude.bias_time_constant;
        /// Attitude estimator: subtract the robot's own acceleration (the rate of change of the
        /// speed acted on, and the body's swing at imu_height) from the accelerometer; off: the
        /// plain tilt, about -d''/g wrong while accelerating.
        attitude_compensation: bool, "" = |o| o.shared.attitude.compensation;
        /// Attitude estimator: the time constant of the dirty derivatives of the acceleration
        /// estimate (> 0).
        accel_time_constant: f64, "s" = |o| o.shared.attitude.accel_time_constant;
        /// Attitude estimator: the accelerometer's height along the body axis, up from the axle.
        imu_height: f64, "m" = |o| o.shared.attitude.height;
    } } };
}

/// `B3` of the internal model, PFC, LQR and MPC.
macro_rules! b3_options {
    ([$next:ident $(, $rest:ident)*] { $($acc:tt)* }) => { $next! { [$($rest),*] { $($acc)*
        /// B3 of the internal model (22): the linearized robot's ratio, or (45) as printed.
        b3: B3Source, "" = |o| o.b3;
        /// Multiply the model's B3 (22), (45) by this factor (> 0); not in the paper.
        b3_scale: f64, "" = |o| o.b3_scale;
    } } };
}

/// The LQR's cost weights, LQR and MPC.
macro_rules! weight_options {
    ([$next:ident $(, $rest:ident)*] { $($acc:tt)* }) => { $next! { [$($rest),*] { $($acc)*
        /// Cost weight of the position error (not in the paper).
        q_position: f64, "1/m^2" = |o| o.weights.q_position;
        /// Cost weight of the pitch error.
        q_pitch: f64, "1/rad^2" = |o| o.weights.q_pitch;
        /// Cost weight of the velocity error.
        q_velocity: f64, "s^2/m^2" = |o| o.weights.q_velocity;
        /// Cost weight of the pitch rate.
        q_pitch_rate: f64, "s^2/rad^2" = |o| o.weights.q_pitch_rate;
        /// Cost weight of the integral of the position error; 0: no integral action.
        q_integral: f64, "1/(m s)^2" = |o| o.weights.q_integral;
        /// Cost weight of the input, the pitch acceleration (> 0).
        r: f64, "s^4/rad^2" = |o| o.weights.r;
    } } };
}

options!([b3_options, shared_options, options] { PfcOptions, "PfcController option";
    /// "default": the robot-ready defaults; "paper": the method as printed (PfcOptions::paper);
    /// "offset_free": the default's design with the options for exact measurements; "ideal": the
    /// defaults before the robot-ready ones (exact measurements, no integral action). Applied
    /// first: options given with it override it.
    preset: Option<Preset>, "" = |o| Preset::of(o),
        set |o, v| {
            if let Some(p) = v {
                *o = p.options();
            }
            Ok(())
        };
    /// Number of coincidence points n_h (30)-(31).
    n_h: usize, "" = |o| o.design.n_h;
    /// Number of basis functions n_B (27).
    n_b: usize, "" = |o| o.design.n_b;
    /// Closed-loop response time T_CLRT (29)-(30).
    t_clrt: f64, "s" = |o| o.design.t_clrt;
    /// How the coincidence points (30) become ticks.
    rounding: CoincidenceRounding, "" = |o| o.design.rounding;
    /// Use the future command at the coincidence points in (28), or the current one as (32)
    /// does.
    preview: bool, "" = |o| o.design.preview;
    /// Include E_M (24) in the prediction, or drop it as (32) does.
    affine: bool, "" = |o| o.design.affine;
    /// Weights of the position and pitch errors in (31).
    output_weights: [f64; 2], "" = |o| o.design.output_weights;
    /// Torque constraint conditions (38)-(40), (51).
    constraint: ConstraintMode, "" = |o| o.constraint;
    /// Realign the internal model to the measured state each tick, or run it independently
    /// (18).
    realign: bool, "" = |o| o.realign;
    /// The sign of b1 in E_M (24): consistent with (8), or as printed.
    e_m_sign: EmSign, "" = |o| o.e_m_sign;
    /// Integral action (not in the paper): off, a disturbance state of the internal model
    /// (always or at rest only), or the integral of the position error.
    offset_free: OffsetFree, "" = |o| o.offset_free;
    /// Time constant of the disturbance filter of offset_free="disturbance" (> 0); unused
    /// when it is off.
    offset_time_constant: f64, "s" = |o| o.offset_time_constant;
});

options!([shared_options, options] { CascadeOptions, "CascadeController option";
    /// "paper": Fig. 6 with Table II as printed (the default), "tuned": gains designed for the
    /// model, feedforward and the reference limit (CascadeOptions::tuned). Applied first:
    /// options given with it override it.
    preset: Option<CascadePreset>, "" = |o| CascadePreset::of(o),
        set |o, v| {
            if let Some(p) = v {
                *o = p.options();
            }
            Ok(())
        };
    /// Pitch PD of the cascade (Fig. 6): K_pp (Table II: 100).
    kpp: f64, "1/s^2" = |o| o.kpp;
    /// Pitch PD of the cascade (Fig. 6): K_dp (Table II: 20).
    kdp: f64, "1/s" = |o| o.kdp;
    /// Position PI of the cascade (Fig. 6): K_pt (Table II: 0.5).
    kpt: f64, "1/s^2" = |o| o.kpt;
    /// Position PI of the cascade (Fig. 6): K_it (Table II: 0.065).
    kit: f64, "1/s" = |o| o.kit;
    /// Phase lead (1 + alpha T1 s) / (1 + T1 s) (Fig. 6): alpha (2.04).
    lead_alpha: f64, "" = |o| o.lead_alpha;
    /// Phase lead (Fig. 6): T1 (1.75 s).
    lead_t1: f64, "s" = |o| o.lead_t1;
    /// Clamp the PI's output d''^ref to the acceleration limit of command shaping and hold
    /// the integral while clamped; not in the paper (Fig. 6 has no limit).
    limit_reference: bool, "" = |o| o.limit_reference;
    /// Add the command's acceleration d''^cmd to the PI's output before the pitch command
    /// (49); not in the paper (Fig. 6 feeds the position error alone).
    feedforward: bool, "" = |o| o.feedforward;
});

options!([weight_options, b3_options, shared_options, options] {
    LqrOptions, "LqrController option";
    /// "default": the robot-ready defaults; "ideal": the defaults before them, for exact
    /// measurements. Applied first: options given with it override it.
    preset: Option<BaselinePreset>, "" = |o| BaselinePreset::of(o),
        set |o, v| {
            if let Some(p) = v {
                *o = p.options();
            }
            Ok(())
        };
    /// The state reference (not in the paper): "balanced", the lean (49) of d''^cmd with
    /// u^ref = 0, or "inversion", the model's stable inversion of the previewed command.
    reference: LqrReference, "" = |o| o.reference;
});

options!([weight_options, b3_options, shared_options, options] {
    crate::mpc::MpcOptions, "MpcController option";
    /// "default": the robot-ready defaults; "ideal": the defaults before them, for exact
    /// measurements. Applied first: options given with it override it.
    preset: Option<BaselinePreset>, "" = |o| BaselinePreset::of(o),
        set |o, v| {
            if let Some(p) = v {
                *o = p.options();
            }
            Ok(())
        };
    /// Blocks in the horizon (decision variables), 1 to MAX_HORIZON.
    horizon: usize, "blocks" = |o| o.horizon;
    /// Ticks per block, 1 to 1000.
    block: usize, "ticks" = |o| o.block;
    /// The QP solver: the allocation-free active set or Clarabel (allocates).
    solver: crate::mpc::MpcSolver, "" = |o| o.solver;
    /// Iterations allowed per solve (>= 1).
    max_iter: u32, "" = |o| o.max_iter;
});
