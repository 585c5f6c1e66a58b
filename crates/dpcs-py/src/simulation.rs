//! `Simulation` (one scenario, run whole or step by step) and `run_many` (a batch in Rust
//! threads), both with the GIL released while stepping and Ctrl-C honoured between chunks.
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

use numpy::{IntoPyArray, PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use dpcs::scenario::Scenario;

use crate::errors::{scenario_err, Failure};
use crate::runner::Runner;

/// Steps per GIL-free chunk: long enough that the hand-over costs nothing measurable, short
/// enough (tens of ms) that Ctrl-C and progress callbacks respond at once.
const CHUNK: u64 = 200;

/// A compiled scenario and its running state.
#[pyclass(module = "dpcs._dpcs")]
pub struct Simulation {
    runner: Runner,
}

fn parse(py: Python<'_>, scenario_json: &str) -> PyResult<Scenario> {
    crate::scenario::parse(scenario_json).map_err(|e| scenario_err(py, e))
}

/// Rows of equal length as one C-contiguous 2-D array.
fn matrix<'py>(py: Python<'py>, rows: &[Vec<f64>], ncols: usize) -> PyResult<Bound<'py, PyAny>> {
    let mut flat = Vec::with_capacity(rows.len() * ncols);
    for r in rows {
        flat.extend_from_slice(r);
    }
    Ok(flat
        .into_pyarray(py)
        .reshape([rows.len(), ncols])?
        .into_any())
}

#[pymethods]
impl Simulation {
    /// Builds the catenary (shape-finding) and the model of the scenario JSON.
    #[new]
    fn new(py: Python<'_>, scenario_json: &str) -> PyResult<Self> {
        let scenario = parse(py, scenario_json)?;
        let runner = py
            .detach(|| Runner::new(scenario))
            .map_err(|e| e.into_py(py))?;
        Ok(Self { runner })
    }

    /// Runs to the end of the passage, writing the MCAP run log to `mcap` (else to the
    /// scenario's `recording.mcap`, if set) and returning its path. `progress(done_steps,
    /// total_steps)` is called between chunks (with the GIL); Ctrl-C raises `KeyboardInterrupt`
    /// and leaves the simulation where it stopped, so `run` can be called again to continue. A
    /// run that stops early (error, Ctrl-C, a raising callback) leaves the log as
    /// `*.partial.mcap`, named by the exception's `mcap` attribute.
    #[pyo3(signature = (progress=None, mcap=None))]
    fn run(
        &mut self,
        py: Python<'_>,
        progress: Option<Bound<'_, PyAny>>,
        mcap: Option<PathBuf>,
    ) -> PyResult<Option<PathBuf>> {
        if let Some(path) = self.runner.log_path(mcap) {
            self.runner.start_log(&path).map_err(|e| e.into_py(py))?;
        }
        while self.runner.remaining() > 0 {
            let runner = &mut self.runner;
            if let Err(e) = py.detach(|| runner.advance(CHUNK)) {
                return Err(self.runner.fail(e.into()).into_py(py));
            }
            if let Err(e) = self.runner.check_loop() {
                return Err(self.runner.fail(e).into_py(py));
            }
            let between = py.check_signals().and_then(|()| match &progress {
                Some(cb) => cb
                    .call1((self.runner.state.step, self.runner.model.n_steps()))
                    .map(|_| ()),
                None => Ok(()),
            });
            if let Err(err) = between {
                let reason = format!("stopped at step {}: {err}", self.runner.state.step);
                match self.runner.abort_log(&reason) {
                    Ok(Some(path)) => {
                        let _ = err.value(py).setattr("mcap", path);
                    }
                    Ok(None) => {}
                    Err(record) => return Err(record.into_py(py)),
                }
                return Err(err);
            }
        }
        self.runner.finish_log().map_err(|e| e.into_py(py))
    }

    /// Takes `n` steps (at most to the end). With `actuator_forces` (one per pantograph [N]) those
    /// forces are applied on every step (instead of the closed loop's, which does not see these
    /// steps); otherwise the scenario's actuation (closed loop or passive). Returns the time [s].
    #[pyo3(signature = (n=1, actuator_forces=None))]
    fn step(&mut self, py: Python<'_>, n: u64, actuator_forces: Option<Vec<f64>>) -> PyResult<f64> {
        let runner = &mut self.runner;
        let r = py.detach(|| match &actuator_forces {
            Some(f) => {
                for _ in 0..n.min(runner.remaining()) {
                    runner.step_with(f)?;
                }
                Ok(())
            }
            None => runner.advance(n).map(|_| ()),
        });
        r.map_err(|e| Failure::from(e).into_py(py))?;
        self.runner.check_loop().map_err(|e| e.into_py(py))?;
        Ok(self.runner.state.time)
    }

    /// Whether the scenario runs in closed loop (it has a `control` section).
    #[getter]
    fn is_controlled(&self) -> bool {
        self.runner.is_controlled()
    }

    /// The actuator force bound [N] of a controlled scenario.
    #[getter]
    fn u_max_n(&self) -> Option<f64> {
        self.runner.u_max_n()
    }

    /// The closed loop's report as JSON (`dpcs::run::ControlReport`: per pantograph the design,
    /// |u|max, saturated/issued commands, estimation RMSE; loop time; warnings), or `None` for
    /// a passive scenario.
    fn control_json(&mut self, py: Python<'_>) -> PyResult<Option<String>> {
        match self.runner.control_report() {
            Some(r) => Ok(Some(crate::errors::to_json(py, &r)?)),
            None => Ok(None),
        }
    }

    /// Current time [s].
    #[getter]
    fn time(&self) -> f64 {
        self.runner.state.time
    }

    /// Steps taken so far.
    #[getter]
    fn step_index(&self) -> u64 {
        self.runner.state.step
    }

    /// Steps of the whole passage.
    #[getter]
    fn n_steps(&self) -> u64 {
        self.runner.model.n_steps()
    }

    /// Number of unknowns of the model.
    #[getter]
    fn n_dof(&self) -> usize {
        self.runner.model.n_dof()
    }

    /// Seconds spent building the catenary and the model.
    #[getter]
    fn build_s(&self) -> f64 {
        self.runner.build_s
    }

    /// Current contact force of each pantograph [N].
    #[getter]
    fn contact_force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let f: Vec<f64> = self.runner.state.contacts.iter().map(|c| c.force).collect();
        f.into_pyarray(py)
    }

    /// The scenario JSON this simulation was built from.
    fn scenario_json(&self) -> String {
        self.runner.scenario.to_json()
    }

    /// Analysed section `(x_a, x_b)` [m] and each pantograph's time window over it `[(t_a, t_b)]`.
    fn passage(&self) -> ((f64, f64), Vec<(f64, f64)>) {
        let plan = &self.runner.built.plan;
        (plan.section, plan.windows.clone())
    }

    /// The record so far as numpy arrays (copies).
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.runner.result;
        let n = r.time.len();
        let d = PyDict::new(py);
        d.set_item("time", r.time.clone().into_pyarray(py))?;
        let per = |f: fn(&dpcs::core::PantographTrace) -> &Vec<f64>| -> Vec<Vec<f64>> {
            r.pantographs.iter().map(|t| f(t).clone()).collect()
        };
        d.set_item("x", matrix(py, &per(|t| &t.x), n)?)?;
        d.set_item("contact_force", matrix(py, &per(|t| &t.contact_force), n)?)?;
        d.set_item("actuator_force", matrix(py, &per(|t| &t.actuator), n)?)?;
        // Stage states: (pantograph, stage, sample); all pantographs share the parameters.
        let stages = r.pantographs.first().map_or(0, |t| t.displacement.len());
        let stack = |pick: fn(&dpcs::core::PantographTrace) -> &Vec<Vec<f64>>| {
            let rows: Vec<Vec<f64>> = r.pantographs.iter().flat_map(|t| pick(t).clone()).collect();
            matrix(py, &rows, n)?
                .cast_into::<numpy::PyArray2<f64>>()?
                .reshape([r.pantographs.len(), stages, n])
        };
        d.set_item("displacement", stack(|t| &t.displacement)?)?;
        d.set_item("velocity", stack(|t| &t.velocity)?)?;
        d.set_item("field_time", r.field_time.clone().into_pyarray(py))?;
        d.set_item("support_x", r.support_x.clone().into_pyarray(py))?;
        d.set_item(
            "support_uplift",
            matrix(py, &r.support_uplift, r.field_time.len())?,
        )?;
        d.set_item(
            "dropper_force",
            matrix(py, &r.dropper_force, r.field_time.len())?,
        )?;
        d.set_item("steps", r.steps)?;
        d.set_item("unsettled_steps", r.unsettled_steps)?;
        d.set_item("wall_s", r.wall_s)?;
        Ok(d)
    }

    /// EN 50318 metrics of each pantograph over its own passage (JSON list of `En50318Metrics`).
    fn metrics_json(&self, py: Python<'_>) -> PyResult<String> {
        let m = self.runner.metrics().map_err(|e| e.into_py(py))?;
        crate::errors::to_json(py, &m)
    }
}

/// Runs every scenario (JSON) to the end on `threads` Rust threads (default: available cores)
/// with the GIL released, each writing the run log of its `recording.mcap` if set; returns the
/// finished simulations in input order. Ctrl-C cancels all.
#[pyfunction]
#[pyo3(signature = (scenarios, threads=None))]
pub(crate) fn run_many(
    py: Python<'_>,
    scenarios: Vec<String>,
    threads: Option<usize>,
) -> PyResult<Vec<Simulation>> {
    let parsed: Vec<Scenario> = scenarios
        .iter()
        .map(|s| parse(py, s))
        .collect::<PyResult<_>>()?;
    let n = parsed.len();
    let threads = threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, n.max(1));
    let next = AtomicUsize::new(0);
    let cancel = AtomicBool::new(false);
    let slots: Vec<Mutex<Option<Result<Runner, Failure>>>> =
        (0..n).map(|_| Mutex::new(None)).collect();
    let work = || loop {
        let i = next.fetch_add(1, Ordering::Relaxed);
        if i >= n || cancel.load(Ordering::Relaxed) {
            break;
        }
        let out = Runner::new(parsed[i].clone()).and_then(|mut r| {
            r.run_to_end(CHUNK, None, |_, _| !cancel.load(Ordering::Relaxed))?;
            Ok(r)
        });
        if let Ok(mut slot) = slots[i].lock() {
            *slot = Some(out);
        }
    };
    let interrupted = std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads).map(|_| s.spawn(work)).collect();
        // The calling thread waits without the GIL and looks for Ctrl-C every 50 ms. (A worker
        // that panicked counts as finished; the scope re-raises its panic.)
        loop {
            let done = py.detach(|| {
                std::thread::sleep(std::time::Duration::from_millis(50));
                workers.iter().all(|w| w.is_finished())
            });
            if let Err(e) = py.check_signals() {
                cancel.store(true, Ordering::Relaxed);
                return Some(e);
            }
            if done {
                return None;
            }
        }
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    slots
        .into_iter()
        .map(|m| {
            let r =
                m.into_inner().ok().flatten().ok_or_else(|| {
                    pyo3::exceptions::PyRuntimeError::new_err("a worker panicked")
                })?;
            r.map(|runner| Simulation { runner })
                .map_err(|e| e.into_py(py))
        })
        .collect()
}
