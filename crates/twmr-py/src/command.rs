//! Sampling a command from Python (for plots and checks): the same
//! `Trajectory` the controllers follow.

use crate::control::trajectory;
use crate::{raise, Kind, Res};
use numpy::{AllowTypeChange, PyArray1, PyArrayLike1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The command (a dict from `twmr.Trapezoid(...).to_dict()` and the like) at
/// the times `t` (s): a dict of arrays `d` (m), `d_dot` (m/s), `d_ddot`
/// (m/s^2).
#[pyfunction]
pub(crate) fn sample_command<'py>(
    py: Python<'py>,
    command: &Bound<'py, PyDict>,
    t: &Bound<'py, PyAny>,
) -> Res<Bound<'py, PyDict>> {
    let c = trajectory(command)?;
    let t = t
        .extract::<PyArrayLike1<'py, f64, AllowTypeChange>>()
        .map_err(|_| {
            raise(
                Kind::InputType,
                "`t` must be a 1-D sequence of times".into(),
            )
        })?;
    let t = t.as_array();
    let (mut d, mut v, mut a) = (
        Vec::with_capacity(t.len()),
        Vec::with_capacity(t.len()),
        Vec::with_capacity(t.len()),
    );
    for &ti in t {
        let s = c.sample(ti);
        d.push(s.d);
        v.push(s.d_dot);
        a.push(s.d_ddot);
    }
    let out = PyDict::new(py);
    out.set_item("d", PyArray1::from_vec(py, d))?;
    out.set_item("d_dot", PyArray1::from_vec(py, v))?;
    out.set_item("d_ddot", PyArray1::from_vec(py, a))?;
    Ok(out)
}
