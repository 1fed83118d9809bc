//! The error type of twmr-core.
//!
//! Every fallible operation returns [`CoreError`]; the variants carry
//! structured fields so that bindings can map them onto their own exception
//! types and messages name the offending input.

/// What went wrong, with the field or argument it concerns.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoreError {
    /// A parameter is outside its physical range.
    #[error("invalid parameter `{field}` = {value}: expected {expected}")]
    InvalidParameter {
        /// Parameter name (the Python/TOML name).
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// What was expected, in words ("finite and > 0", ...).
        expected: &'static str,
    },
    /// An input vector has a non-finite entry.
    #[error("`{name}` has a non-finite entry at index {index} ({value})")]
    NonFinite {
        /// Argument name.
        name: &'static str,
        /// First offending index.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A computation from finite inputs gave a non-finite result: a plant
    /// step whose torque or push is far beyond what the model integrates
    /// (`tau = 1e308`), or too long a step for the motion.
    #[error(
        "`{name}` is not finite after the step (entry {index} is {value}): the torque, push \
         or step is beyond what the model integrates"
    )]
    NonFiniteResult {
        /// What is not finite (`"state"`, `"pose"`).
        name: &'static str,
        /// Its first non-finite entry.
        index: usize,
        /// That entry.
        value: f64,
    },
    /// An input vector or matrix has the wrong length.
    #[error("`{name}` must have length {expected}, got {got}")]
    Shape {
        /// Argument name.
        name: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A scalar argument is outside its range.
    #[error("invalid argument `{name}` = {value}: expected {expected}")]
    InvalidArgument {
        /// Argument name.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// No balanced posture exists: the load's gravity moment exceeds what
    /// leaning the body can cancel (`|b1 / a1| > 1`).
    #[error(
        "no equilibrium for load_mass = {load_mass} kg, arm_angle = {arm_angle} rad: \
         |b1/a1| = {ratio} > 1"
    )]
    NoEquilibrium {
        /// Load mass used (kg).
        load_mass: f64,
        /// Absolute arm angle used (rad).
        arm_angle: f64,
        /// `|b1 / a1|`.
        ratio: f64,
    },
    /// An input asks for more work or memory than a documented limit allows
    /// (e.g. a run of too many ticks); refused before anything is allocated.
    #[error(
        "`{name}` = {value} asks for {requested:e} {what}, more than the limit of {limit:e} \
         ({hint})"
    )]
    TooLarge {
        /// The input that sets the size (the Python/TOML name).
        name: &'static str,
        /// Its value.
        value: f64,
        /// The size it asks for.
        requested: f64,
        /// What is counted ("controller ticks", "physics substeps per tick", ...).
        what: &'static str,
        /// The limit.
        limit: f64,
        /// Where the limit is defined, or what to change.
        hint: &'static str,
    },
    /// The physics substep does not divide the controller's sampling period.
    #[error(
        "`physics_dt` = {physics_dt} s must divide the controller's sampling period \
         ts = {ts} s into a whole number of substeps (ts / physics_dt = {ratio})"
    )]
    StepRatio {
        /// The physics substep (s).
        physics_dt: f64,
        /// The controller's sampling period (s).
        ts: f64,
        /// `ts / physics_dt`.
        ratio: f64,
    },
    /// A long computation was stopped by its caller (Ctrl-C in Python).
    #[error("interrupted")]
    Interrupted,
    /// A PFC design or internal model that cannot be used (eq. 18-36).
    #[error(transparent)]
    Pfc(#[from] crate::pfc::PfcError),
    /// An unknown name was given for an enumerated option (or an unknown
    /// option name; see [`crate::options`]).
    #[error(
        "unknown {what} `{name}`{hint}: expected one of {expected}",
        hint = DidYouMean::new(.name.as_str(), .expected)
    )]
    UnknownName {
        /// What kind of name ("integrator", "parameter", ...).
        what: &'static str,
        /// The name given.
        name: GivenName,
        /// The accepted names, comma separated.
        expected: &'static str,
    },
    /// An option was given that only applies when another option has a
    /// certain value (e.g. `load_update_period` without
    /// `load_estimation = "continuous"`).
    #[error("option `{name}` needs {needs}")]
    OptionNeeds {
        /// The option given.
        name: &'static str,
        /// What it needs, in words (`load_estimation="continuous"`).
        needs: &'static str,
    },
    /// A configuration file could not be read.
    #[cfg(feature = "std")]
    #[error("configuration error: {message}")]
    Config {
        /// What went wrong, including the field where known.
        message: std::string::String,
    },
}

/// The name carried by [`CoreError::UnknownName`]: a `String` with `std`.
#[cfg(feature = "std")]
pub type GivenName = std::string::String;

/// The name carried by [`CoreError::UnknownName`]: without `std` (no heap),
/// its first [`GivenName::CAPACITY`] bytes, cut at a character boundary.
#[cfg(not(feature = "std"))]
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct GivenName {
    bytes: [u8; GivenName::CAPACITY],
    len: u8,
}

#[cfg(not(feature = "std"))]
impl GivenName {
    /// How many bytes of the name are kept.
    pub const CAPACITY: usize = 32;

    /// The (possibly shortened) name.
    pub fn as_str(&self) -> &str {
        core::str::from_utf8(&self.bytes[..usize::from(self.len)]).unwrap_or("")
    }
}

#[cfg(not(feature = "std"))]
impl From<&str> for GivenName {
    fn from(s: &str) -> Self {
        let mut len = s.len().min(Self::CAPACITY);
        while !s.is_char_boundary(len) {
            len -= 1;
        }
        let mut bytes = [0u8; Self::CAPACITY];
        bytes[..len].copy_from_slice(&s.as_bytes()[..len]);
        Self {
            bytes,
            len: len as u8,
        }
    }
}

#[cfg(not(feature = "std"))]
impl core::fmt::Display for GivenName {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(not(feature = "std"))]
impl core::fmt::Debug for GivenName {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        core::fmt::Debug::fmt(self.as_str(), f)
    }
}

/// What [`CoreError::UnknownName`] suggests after the name: `` (did you mean
/// `x`?)`` with the accepted name closest to the one given, when one is
/// close (at most one edit per three characters, and at least one); nothing
/// otherwise. No heap: the distance is computed in a fixed row.
pub struct DidYouMean<'a> {
    name: &'a str,
    expected: &'static str,
}

impl<'a> DidYouMean<'a> {
    /// The suggestion for `name` among `expected` (comma separated).
    pub fn new(name: &'a str, expected: &'static str) -> Self {
        Self { name, expected }
    }

    /// The closest accepted name, if it is close enough.
    pub fn closest(&self) -> Option<&'static str> {
        let limit = (self.name.len() / 3).max(1);
        let mut best: Option<(&'static str, usize)> = None;
        for candidate in self.expected.split(", ") {
            let d = edit_distance(self.name.as_bytes(), candidate.as_bytes());
            if d <= limit && best.is_none_or(|(_, b)| d < b) {
                best = Some((candidate, d));
            }
        }
        best.map(|(c, _)| c)
    }
}

impl core::fmt::Display for DidYouMean<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.closest() {
            Some(c) => write!(f, " (did you mean `{c}`?)"),
            None => Ok(()),
        }
    }
}

/// Levenshtein distance of two byte strings of at most 64 bytes
/// (`usize::MAX` for longer ones: no suggestion).
fn edit_distance(a: &[u8], b: &[u8]) -> usize {
    const N: usize = 64;
    if a.len() > N || b.len() > N {
        return usize::MAX;
    }
    let mut row = [0usize; N + 1];
    for (j, r) in row.iter_mut().enumerate().take(b.len() + 1) {
        *r = j;
    }
    for (i, &ca) in a.iter().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let above = row[j + 1];
            let cost = usize::from(ca != cb);
            row[j + 1] = (above + 1).min(row[j] + 1).min(diagonal + cost);
            diagonal = above;
        }
    }
    row[b.len()]
}

/// Check that every entry of `v` is finite.
///
/// # Errors
/// [`CoreError::NonFinite`] naming `name` and the first offending index.
pub fn check_finite(name: &'static str, v: &[f64]) -> Result<(), CoreError> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(CoreError::NonFinite {
            name,
            index,
            value: v[index],
        }),
    }
}

/// Check a scalar argument: `Ok` if `value` is finite and `ok` holds.
///
/// # Errors
/// [`CoreError::InvalidArgument`] naming `name`, with `expected` in words.
pub fn ensure(
    name: &'static str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<(), CoreError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(CoreError::InvalidArgument {
            name,
            value,
            expected,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unknown_name_suggests_the_closest_accepted_one() {
        let close = |name, expected| DidYouMean::new(name, expected).closest();
        assert_eq!(close("n_hh", "preset, n_h, n_b"), Some("n_h"));
        assert_eq!(
            close("ofset_free", "default, paper, offset_free"),
            Some("offset_free")
        );
        assert_eq!(close("nb", "preset, n_h, n_b"), Some("n_b"));
        assert_eq!(close("gravity", "preset, n_h, n_b"), None);
        assert_eq!(close("", "preset"), None);
        let e = CoreError::UnknownName {
            what: "PfcController option",
            name: "t_clrtt".into(),
            expected: "n_h, t_clrt",
        };
        assert_eq!(
            e.to_string(),
            "unknown PfcController option `t_clrtt` (did you mean `t_clrt`?): expected one of \
             n_h, t_clrt"
        );
        let e = CoreError::UnknownName {
            what: "integrator",
            name: "verlet".into(),
            expected: "rk4, euler",
        };
        assert_eq!(
            e.to_string(),
            "unknown integrator `verlet`: expected one of rk4, euler"
        );
    }
}
