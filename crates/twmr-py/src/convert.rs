//! The one converter of Python values into numbers, counts and flags.
//!
//! Every number, count and flag the binding reads from Python goes through
//! here: controller options, the scenario's wire form, the plant's and the
//! simulator's arguments, and (through [`to_number`], [`to_count`]) the
//! Python-side checks of `twmr._checks` used by `Scenario`, the scenario
//! files and the sweep. The rules, the same everywhere:
//!
//! - `bool` (and `numpy.bool_`) is never a number or a count;
//! - complex numbers are refused, never truncated to their real part;
//! - a numpy scalar or 0-d array counts as its value when its dtype is of
//!   the right kind (integer or float for a number, integer for a count);
//!   other arrays are refused;
//! - NaN is never a number; an infinity only where the field allows it;
//! - an integer too large for a float (`10**400`) is refused as too large,
//!   not as "not a number"; a count is refused above its field's maximum;
//! - every message names the field (`what`, e.g. ``option `n_h` ``).

use crate::{raise, type_name, Kind, Res};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyComplex, PyFloat, PyInt};

/// Which non-finite values a number may take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Finite {
    /// Finite only.
    Yes,
    /// Finite or an infinity (a field whose `inf` switches something off);
    /// its own range check comes after.
    OrInf,
    /// Any value: NaN and infinities are the caller's to handle (a
    /// controller's tick time, which latches a fault).
    Any,
}

fn type_error(what: &str, expected: &str, got: &str) -> PyErr {
    raise(
        Kind::InputType,
        format!("{what} must be {expected}, got {got}"),
    )
}

/// `(dtype kind, ndim, dtype name)` of a numpy scalar or array, `None` for
/// other objects.
fn numpy_kind(v: &Bound<'_, PyAny>) -> Option<(char, usize, String)> {
    let dtype = v.getattr("dtype").ok()?;
    let kind: String = dtype.getattr("kind").ok()?.extract().ok()?;
    let name = dtype
        .getattr("name")
        .and_then(|n| n.extract::<String>())
        .unwrap_or_else(|_| "?".into());
    let ndim: usize = v.getattr("ndim").ok()?.extract().ok()?;
    Some((kind.chars().next()?, ndim, name))
}

/// A description of a huge Python integer for messages, without
/// converting it to text (which Python refuses beyond 4300 digits).
fn big_int(v: &Bound<'_, PyInt>) -> String {
    match v.extract::<i128>() {
        Ok(i) => i.to_string(),
        Err(_) => {
            let bits: u64 = v
                .call_method0("bit_length")
                .and_then(|b| b.extract())
                .unwrap_or(0);
            // digits = floor(bits log10 2) + 1 (to within one).
            let digits = (bits as f64 * std::f64::consts::LOG10_2).floor() as u64 + 1;
            let sign = if v.lt(0i32).unwrap_or(false) {
                "a negative"
            } else {
                "an"
            };
            format!("{sign} integer of about {digits} digits")
        }
    }
}

fn checked(x: f64, what: &str, finite: Finite) -> Res<f64> {
    let ok = match finite {
        Finite::Yes => x.is_finite(),
        Finite::OrInf => !x.is_nan(),
        Finite::Any => true,
    };
    if ok {
        return Ok(x);
    }
    let expected = if finite == Finite::OrInf {
        "a number (not NaN)"
    } else {
        "a finite number"
    };
    Err(raise(
        Kind::Input,
        format!("{what} must be {expected}, got {x}"),
    ))
}

fn from_int(v: &Bound<'_, PyInt>, what: &str, finite: Finite) -> Res<f64> {
    match v.extract::<f64>() {
        Ok(x) => checked(x, what, finite),
        Err(_) => Err(raise(
            Kind::Input,
            format!(
                "{what} must be a finite number, got {} (too large for a float)",
                big_int(v)
            ),
        )),
    }
}

/// `v` as a float: see the module's rules. `what` names the field in
/// messages (``option `t_clrt` ``, ``scenario `duration` ``, ``` `dt` ```).
pub(crate) fn number(v: &Bound<'_, PyAny>, what: &str, finite: Finite) -> Res<f64> {
    // `float` and its subclasses (numpy.float64 among them): the common case.
    if let Ok(f) = v.cast::<PyFloat>() {
        return checked(f.value(), what, finite);
    }
    if v.is_instance_of::<PyBool>() {
        return Err(type_error(what, "a number", "bool"));
    }
    if let Ok(i) = v.cast::<PyInt>() {
        return from_int(i, what, finite);
    }
    if v.is_instance_of::<PyComplex>() {
        return Err(type_error(what, "a real number", "complex"));
    }
    if let Some((kind, ndim, dtype)) = numpy_kind(v) {
        if ndim != 0 {
            return Err(type_error(
                what,
                "a number",
                &format!("an array of {ndim} dimension(s)"),
            ));
        }
        return match kind {
            'f' | 'i' | 'u' => {
                let x = v.call_method0("item")?;
                match x.cast::<PyInt>() {
                    Ok(i) => from_int(i, what, finite),
                    Err(_) => checked(x.extract::<f64>()?, what, finite),
                }
            }
            'b' => Err(type_error(what, "a number", "bool")),
            'c' => Err(type_error(
                what,
                "a real number",
                &format!("{dtype} (complex)"),
            )),
            _ => Err(type_error(what, "a number", &format!("numpy {dtype}"))),
        };
    }
    if v.is_instance_of::<pyo3::types::PyString>() || v.is_instance_of::<pyo3::types::PyBytes>() {
        return Err(type_error(what, "a number", &type_name(v)));
    }
    // Other real numbers (fractions.Fraction, decimal.Decimal): their float.
    match v.extract::<f64>() {
        Ok(x) => checked(x, what, finite),
        Err(_) => Err(type_error(what, "a number", &type_name(v))),
    }
}

fn count_of_int(v: &Bound<'_, PyInt>, what: &str, max: u64) -> Res<u64> {
    if v.lt(0i32)? {
        return Err(raise(
            Kind::Input,
            format!("{what} must be a whole number >= 0, got {}", big_int(v)),
        ));
    }
    match v.extract::<u64>() {
        Ok(n) if n <= max => Ok(n),
        _ => Err(raise(
            Kind::Input,
            format!("{what} must be at most {max}, got {}", big_int(v)),
        )),
    }
}

/// `v` as a whole number from 0 to `max`: a Python or numpy integer (a 0-d
/// integer array too), never a bool, a float or a complex number.
pub(crate) fn count(v: &Bound<'_, PyAny>, what: &str, max: u64) -> Res<u64> {
    const EXPECTED: &str = "a whole number >= 0";
    if v.is_instance_of::<PyBool>() {
        return Err(type_error(what, EXPECTED, "bool"));
    }
    if let Ok(i) = v.cast::<PyInt>() {
        return count_of_int(i, what, max);
    }
    if let Some((kind, ndim, dtype)) = numpy_kind(v) {
        if ndim == 0 && matches!(kind, 'i' | 'u') {
            let i = v.call_method0("item")?;
            if let Ok(i) = i.cast::<PyInt>() {
                return count_of_int(i, what, max);
            }
        }
        let got = match (ndim, kind) {
            (0, 'b') => "bool".to_string(),
            (0, _) => format!("numpy {dtype}"),
            _ => format!("an array of {ndim} dimension(s)"),
        };
        return Err(type_error(what, EXPECTED, &got));
    }
    Err(type_error(what, EXPECTED, &type_name(v)))
}

/// `v` as `True` or `False` (a Python or numpy bool).
pub(crate) fn flag(v: &Bound<'_, PyAny>, what: &str) -> Res<bool> {
    if let Ok(b) = v.cast::<PyBool>() {
        return Ok(b.is_true());
    }
    if let Some(('b', 0, _)) = numpy_kind(v) {
        return v.call_method0("item")?.extract::<bool>();
    }
    Err(type_error(what, "True or False", &type_name(v)))
}

/// The converter for Python code (`twmr._checks.number`): `value` as a
/// float. `finite` is "yes", "or_inf" or "any".
#[pyfunction]
#[pyo3(signature = (value, what, finite="yes"))]
pub(crate) fn to_number(value: &Bound<'_, PyAny>, what: &str, finite: &str) -> Res<f64> {
    let finite = match finite {
        "yes" => Finite::Yes,
        "or_inf" => Finite::OrInf,
        "any" => Finite::Any,
        _ => {
            return Err(raise(
                Kind::Config,
                format!("unknown `finite` {finite:?}: expected yes, or_inf, any"),
            ))
        }
    };
    number(value, what, finite)
}

/// The converter for Python code (`twmr._checks.count`): `value` as a whole
/// number from 0 to `max`.
#[pyfunction]
#[pyo3(
    signature = (value, what, max=u64::MAX),
    text_signature = "(value, what, max=18446744073709551615)"
)]
pub(crate) fn to_count(value: &Bound<'_, PyAny>, what: &str, max: u64) -> Res<u64> {
    count(value, what, max)
}

/// The converter for Python code (`twmr._checks.flag`).
#[pyfunction]
pub(crate) fn to_flag(value: &Bound<'_, PyAny>, what: &str) -> Res<bool> {
    flag(value, what)
}
