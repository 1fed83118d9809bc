//! Many plants stepped in one call, for the Gymnasium environments of
//! `twmr.envs`: `N` robots (each with its own parameters, e.g. its own load),
//! states in one `(N, 8)` array updated in place, torques from one `(N, 3)`
//! array held over `substeps` fixed integrator steps, with the GIL released
//! and the robots split over a rayon pool.

use numpy::{PyReadonlyArray2, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use rayon::prelude::*;
use twmr_core::plant::{External, Integrator, Plant, State, Torque};

use crate::convert::{self, Finite};
use crate::{core, integrator, params_from_py, raise, Kind, Res};
use std::sync::atomic::{AtomicBool, Ordering};

/// Below this many robots a step runs on the calling thread (the pool's
/// hand-off costs more than it saves).
const PARALLEL_FROM: usize = 256;

/// `N` plants stepped together (`twmr.envs` uses it; see `VecPlant.step`).
#[pyclass(name = "VecPlant", module = "twmr._core")]
pub struct PyVecPlant {
    plants: Vec<Plant>,
    dt: f64,
    substeps: usize,
    method: Integrator,
    pool: rayon::ThreadPool,
}

impl PyVecPlant {
    fn check_shape(&self, shape: &[usize], cols: usize, name: &str) -> Res<()> {
        if shape != [self.plants.len(), cols] {
            return Err(raise(
                Kind::Input,
                format!(
                    "`{name}` must have shape ({}, {cols}), got {shape:?}",
                    self.plants.len()
                ),
            ));
        }
        Ok(())
    }
}

/// Physics steps between two looks at the stop flag (Ctrl-C) in [`advance`].
const STOP_POLL: usize = 1024;

/// Advance one robot by `substeps` steps of `dt` with the torque held; `false`
/// (the robot left as it was) when `stop` is set.
fn advance(
    plant: &Plant,
    x: &mut [f64],
    tau: &[f64],
    dt: f64,
    substeps: usize,
    m: Integrator,
    stop: &AtomicBool,
) -> bool {
    let mut s = State::from_column_slice(x);
    let t = Torque::from_column_slice(tau);
    for k in 0..substeps {
        if k % STOP_POLL == STOP_POLL - 1 && stop.load(Ordering::Relaxed) {
            return false;
        }
        s = plant.step(&s, &t, &External::NONE, dt, m);
    }
    x.copy_from_slice(s.as_slice());
    true
}

#[pymethods]
impl PyVecPlant {
    /// `params`: a list of robot parameters (a `twmr.RobotParams` or dict each),
    /// one per robot; `dt` the integrator step (s), `substeps` the steps per
    /// call; `threads` the worker threads (`None`: one per core).
    #[new]
    #[pyo3(signature = (params, dt, substeps, method="rk4", threads=None))]
    fn new(
        params: Vec<Bound<'_, PyAny>>,
        dt: &Bound<'_, PyAny>,
        substeps: &Bound<'_, PyAny>,
        method: &str,
        threads: Option<Bound<'_, PyAny>>,
    ) -> Res<Self> {
        let dt = convert::number(dt, "`dt`", Finite::Any)?;
        let substeps = convert::count(substeps, "`substeps`", u64::MAX)?;
        let threads = crate::threads_of(threads)?;
        if params.is_empty() {
            return Err(raise(
                Kind::Input,
                "`params` must name at least one robot".into(),
            ));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(raise(Kind::Input, format!("`dt` must be > 0 s, got {dt}")));
        }
        if substeps == 0 || substeps > 100_000 {
            return Err(raise(
                Kind::Input,
                format!("`substeps` must be in 1..=100000, got {substeps}"),
            ));
        }
        let substeps = substeps as usize;
        let plants = params
            .iter()
            .map(|p| core(Plant::new(params_from_py(p)?)))
            .collect::<Res<Vec<Plant>>>()?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| raise(Kind::Config, format!("cannot start worker threads: {e}")))?;
        Ok(Self {
            plants,
            dt,
            substeps,
            method: integrator(method)?,
            pool,
        })
    }

    /// The number of robots.
    fn __len__(&self) -> usize {
        self.plants.len()
    }

    /// The time one `step` advances (s): `dt * substeps`.
    #[getter]
    fn period(&self) -> f64 {
        self.dt * self.substeps as f64
    }

    /// Give robot `index` new parameters (e.g. a new load at an episode's reset).
    fn set_params(
        slf: &Bound<'_, Self>,
        index: &Bound<'_, PyAny>,
        params: &Bound<'_, PyAny>,
    ) -> Res<()> {
        let mut this = slf.try_borrow_mut().map_err(|_| {
            raise(
                Kind::Input,
                "this VecPlant is being stepped by another thread: set its parameters \
                 between steps"
                    .into(),
            )
        })?;
        let index = convert::count(index, "`index`", u64::MAX)?;
        let index = usize::try_from(index).unwrap_or(usize::MAX);
        let n = this.plants.len();
        let slot = this.plants.get_mut(index).ok_or_else(|| {
            raise(
                Kind::Input,
                format!("`index` {index} out of range for {n} robots"),
            )
        })?;
        *slot = core(Plant::new(params_from_py(params)?))?;
        Ok(())
    }

    /// Advance every robot by `period`: `states` (N, 8, float64, C-contiguous)
    /// is updated in place with the torques `tau` (N, 3) held. Torques must be
    /// finite; they are applied as given (clip them to the limits first).
    fn step(
        &self,
        py: Python<'_>,
        mut states: PyReadwriteArray2<'_, f64>,
        tau: PyReadonlyArray2<'_, f64>,
    ) -> Res<()> {
        self.check_shape(states.shape(), 8, "states")?;
        self.check_shape(tau.shape(), 3, "tau")?;
        let tau = tau
            .as_slice()
            .map_err(|_| raise(Kind::Input, "`tau` must be C-contiguous".into()))?;
        if tau.iter().any(|v| !v.is_finite()) {
            return Err(raise(Kind::Input, "`tau` must be finite".into()));
        }
        let xs = states
            .as_slice_mut()
            .map_err(|_| raise(Kind::Input, "`states` must be C-contiguous".into()))?;
        let (dt, n, m, plants) = (self.dt, self.substeps, self.method, &self.plants);
        // Ctrl-C stops the step between two physics steps; the robots not
        // finished then keep their old state.
        crate::detached(py, |stop| {
            let done = if plants.len() < PARALLEL_FROM {
                let mut all = true;
                for ((x, t), p) in xs.chunks_mut(8).zip(tau.chunks(3)).zip(plants) {
                    all = all && advance(p, x, t, dt, n, m, stop);
                }
                all
            } else {
                self.pool.install(|| {
                    xs.par_chunks_mut(8)
                        .zip(tau.par_chunks(3))
                        .zip(plants.par_iter())
                        .with_min_len(64)
                        .map(|((x, t), p)| advance(p, x, t, dt, n, m, stop))
                        .reduce(|| true, |a, b| a && b)
                })
            };
            if done {
                Ok(())
            } else {
                Err(twmr_core::CoreError::Interrupted)
            }
        })
    }
}
