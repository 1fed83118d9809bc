//! Sampling a command from Python (for plots and checks): the same
//! `Trajectory` the controllers follow.

use crate::control::trajectory;
use crate::Res;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The command (a dict from `twmr.Trapezoid(...).to_dict()` and the like) at
/// the times `t` (s): a dict of arrays `d` (m), `d_dot` (m/s), `d_ddot`
/// (m/s^2), `phi` (rad) and `phi_dot` (rad/s) (the yaw command; zero unless
/// the samples have a yaw profile).
#[pyfunction]
pub(crate) fn sample_command<'py>(
    py: Python<'py>,
    command: &Bound<'py, PyDict>,
    t: &Bound<'py, PyAny>,
) -> Res<Bound<'py, PyDict>> {
    let c = trajectory(command)?;
    let t = crate::floats(t, "t", "a 1-D sequence of times")?;
    let t = t.as_array();
    let n = t.len();
    let (mut d, mut v, mut a) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let (mut phi, mut phi_dot) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for &ti in t {
        let s = c.sample(ti);
        d.push(s.d);
        v.push(s.d_dot);
        a.push(s.d_ddot);
        phi.push(s.phi);
        phi_dot.push(s.phi_dot);
    }
    let out = PyDict::new(py);
    out.set_item("d", PyArray1::from_vec(py, d))?;
    out.set_item("d_dot", PyArray1::from_vec(py, v))?;
    out.set_item("d_ddot", PyArray1::from_vec(py, a))?;
    out.set_item("phi", PyArray1::from_vec(py, phi))?;
    out.set_item("phi_dot", PyArray1::from_vec(py, phi_dot))?;
    Ok(out)
}
