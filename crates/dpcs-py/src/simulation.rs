//! `Simulation` (one scenario, run whole or step by step) and `run_many` (a batch in Rust
//! threads), both with the GIL released while stepping and Ctrl-C honoured between chunks.
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

use numpy::{IntoPyArray, PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use dpcs::core::error::ConfigError;
use dpcs::core::NoObserver;
use dpcs::run::{Checkpoint, RunError, ScenarioRun};
use dpcs::scenario::Scenario;

use crate::errors::{scenario_err, Failure};

/// Steps per GIL-free chunk: long enough that the hand-over costs nothing measurable, short
/// enough (tens of ms) that Ctrl-C and progress callbacks respond at once.
const CHUNK: u64 = 200;

/// A compiled scenario and its running state: a thin handle on the run engine
/// ([`ScenarioRun`]), which `dpcs run`, the cases and the examples drive alike.
#[pyclass(module = "dpcs._dpcs")]
pub struct Simulation {
    /// (The mutex only makes the handle `Sync`, as a Python class must be; the methods that
    /// step reach it through `&mut self`, so it is never contended.)
    run: Mutex<ScenarioRun>,
}

impl Simulation {
    fn new_run(run: ScenarioRun) -> Self {
        Self {
            run: Mutex::new(run),
        }
    }

    /// The run, through `&mut self` (no locking).
    fn run_mut(&mut self) -> &mut ScenarioRun {
        self.run.get_mut().unwrap_or_else(|p| p.into_inner())
    }

    /// The run, for reading.
    fn lock(&self) -> std::sync::MutexGuard<'_, ScenarioRun> {
        self.run.lock().unwrap_or_else(|p| p.into_inner())
    }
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

/// The Python exception of a run failure.
fn py_err(py: Python<'_>, e: RunError) -> PyErr {
    Failure::from(e).into_py(py)
}

#[pymethods]
impl Simulation {
    /// Builds the catenary (shape-finding) and the model of the scenario JSON.
    #[new]
    fn new(py: Python<'_>, scenario_json: &str) -> PyResult<Self> {
        let scenario = parse(py, scenario_json)?;
        let run = py
            .detach(|| ScenarioRun::without_log(scenario))
            .map_err(|e| Failure::from(e).into_py(py))?;
        Ok(Self::new_run(run))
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
        let run = self.run_mut();
        if let Some(path) = run.log_path(mcap) {
            run.start_log(&path).map_err(|e| py_err(py, e))?;
        }
        while !run.run().progress().is_done() {
            let p = py
                .detach(|| run.advance(CHUNK, &mut NoObserver))
                .map_err(|e| py_err(py, e))?;
            let between = py.check_signals().and_then(|()| match &progress {
                Some(cb) => cb.call1((p.step, p.n_steps)).map(|_| ()),
                None => Ok(()),
            });
            if let Err(err) = between {
                let reason = format!("stopped at step {}: {err}", p.step);
                match run.run_mut().abort(&reason) {
                    Ok(Some(path)) => {
                        let _ = err.value(py).setattr("mcap", path);
                    }
                    Ok(None) => {}
                    Err(record) => return Err(Failure::from(record).into_py(py)),
                }
                return Err(err);
            }
        }
        run.finish_log().map_err(|e| py_err(py, e))
    }

    /// Takes `n` steps (at most to the end). With `actuator_forces` (one per pantograph [N]) those
    /// forces are applied on every step (instead of the closed loop's, which does not see these
    /// steps); otherwise the scenario's actuation (closed loop or passive). Returns the time [s].
    #[pyo3(signature = (n=1, actuator_forces=None))]
    fn step(&mut self, py: Python<'_>, n: u64, actuator_forces: Option<Vec<f64>>) -> PyResult<f64> {
        let run = self.run_mut();
        let p = py
            .detach(|| match &actuator_forces {
                Some(f) => run.run_mut().advance_with_forces(n, f),
                None => run.advance(n, &mut NoObserver),
            })
            .map_err(|e| py_err(py, e))?;
        Ok(p.time_s)
    }

    /// The run's checkpoint as JSON: the plant state, the record so far and, in closed loop,
    /// the estimators, sensor and actuator generators, delay lines and learners.
    fn checkpoint_json(&self, py: Python<'_>) -> PyResult<String> {
        let checkpoint = self.lock().checkpoint().map_err(|e| py_err(py, e))?;
        serde_json::to_string(&checkpoint)
            .map_err(|e| py_err(py, ConfigError::invalid("checkpoint", e.to_string()).into()))
    }

    /// A simulation of the scenario JSON continued from `checkpoint_json` (taken on a run of
    /// the same scenario): built again, then set to the checkpoint.
    #[staticmethod]
    fn resume(py: Python<'_>, scenario_json: &str, checkpoint_json: &str) -> PyResult<Self> {
        let scenario = parse(py, scenario_json)?;
        let checkpoint: Checkpoint = serde_json::from_str(checkpoint_json).map_err(|e| {
            py_err(
                py,
                ConfigError::invalid("checkpoint", format!("not a dpcs checkpoint: {e}")).into(),
            )
        })?;
        let run = py
            .detach(|| ScenarioRun::resume(scenario, checkpoint, None))
            .map_err(|e| py_err(py, e))?;
        Ok(Self::new_run(run))
    }

    /// Whether the scenario runs in closed loop (it has a `control` section).
    #[getter]
    fn is_controlled(&self) -> bool {
        self.lock().run().closed_loop().is_some()
    }

    /// The actuator force bound [N] of a controlled scenario.
    #[getter]
    fn u_max_n(&self) -> Option<f64> {
        self.lock().scenario().control.as_ref().map(|c| c.u_max_n)
    }

    /// The closed loop's report as JSON (`dpcs::run::ControlReport`: per pantograph the design,
    /// |u|max, saturated/issued commands, estimation RMSE; loop time; warnings), or `None` for
    /// a passive scenario.
    fn control_json(&mut self, py: Python<'_>) -> PyResult<Option<String>> {
        match self.lock().control_report() {
            Some(r) => Ok(Some(crate::errors::to_json(py, &r)?)),
            None => Ok(None),
        }
    }

    /// Current time [s].
    #[getter]
    fn time(&self) -> f64 {
        self.lock().run().state().time
    }

    /// Steps taken so far.
    #[getter]
    fn step_index(&self) -> u64 {
        self.lock().run().state().step
    }

    /// Steps of the whole passage.
    #[getter]
    fn n_steps(&self) -> u64 {
        self.lock().run().model().n_steps()
    }

    /// Number of unknowns of the model.
    #[getter]
    fn n_dof(&self) -> usize {
        self.lock().run().model().n_dof()
    }

    /// Seconds spent building the catenary and the model.
    #[getter]
    fn build_s(&self) -> f64 {
        self.lock().build_s()
    }

    /// Current contact force of each pantograph [N].
    #[getter]
    fn contact_force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let f: Vec<f64> = self
            .lock()
            .run()
            .state()
            .contacts
            .iter()
            .map(|c| c.force)
            .collect();
        f.into_pyarray(py)
    }

    /// The scenario JSON this simulation was built from.
    fn scenario_json(&self) -> String {
        self.lock().scenario().to_json()
    }

    /// Analysed section `(x_a, x_b)` [m] and each pantograph's time window over it `[(t_a, t_b)]`.
    fn passage(&self) -> ((f64, f64), Vec<(f64, f64)>) {
        let run = self.lock();
        let plan = &run.built().plan;
        (plan.section, plan.windows.clone())
    }

    /// The record so far as numpy arrays (copies).
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let run = self.lock();
        let r = run.run().result();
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
        let m = self.lock().metrics().map_err(|e| py_err(py, e))?;
        crate::errors::to_json(py, &m)
    }
}

/// Runs every scenario (JSON) to the end on `threads` Rust threads (default: available cores,
/// at most one per scenario; `threads = 0` is refused) with the GIL released, each writing the
/// run log of its `recording.mcap` if set; returns the finished simulations in input order.
/// `progress(finished_runs, total_runs)` is called once before the first run finishes and
/// again whenever a run finishes (with the GIL). Ctrl-C (or a raising `progress`) cancels all:
/// the runs under way stop at their next chunk, leaving their logs as `*.partial.mcap`, and the
/// rest never start.
#[pyfunction]
#[pyo3(signature = (scenarios, threads=None, progress=None))]
pub(crate) fn run_many(
    py: Python<'_>,
    scenarios: Vec<String>,
    threads: Option<usize>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<Vec<Simulation>> {
    if threads == Some(0) {
        return Err(crate::errors::config_err(
            py,
            ConfigError::out_of_range("threads", 0.0, ">= 1 (or None: one per core)"),
        ));
    }
    let parsed: Vec<Scenario> = scenarios
        .iter()
        .map(|s| parse(py, s))
        .collect::<PyResult<_>>()?;
    let n = parsed.len();
    let threads = threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .min(n.max(1));
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let cancel = AtomicBool::new(false);
    let slots: Vec<Mutex<Option<Result<ScenarioRun, RunError>>>> =
        (0..n).map(|_| Mutex::new(None)).collect();
    let work = || loop {
        let i = next.fetch_add(1, Ordering::Relaxed);
        if i >= n || cancel.load(Ordering::Relaxed) {
            break;
        }
        let out = ScenarioRun::new(parsed[i].clone(), None).and_then(|mut r| {
            r.run_to_end(CHUNK, &mut NoObserver, |_| !cancel.load(Ordering::Relaxed))?;
            r.finish_log()?;
            Ok(r)
        });
        if let Ok(mut slot) = slots[i].lock() {
            *slot = Some(out);
        }
        finished.fetch_add(1, Ordering::Release);
    };
    let interrupted = std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads).map(|_| s.spawn(work)).collect();
        // The calling thread reports progress, then waits without the GIL and looks for Ctrl-C
        // every 50 ms. (A worker that panicked counts as finished; the scope re-raises its
        // panic.)
        let mut reported = None;
        loop {
            // Looked at before the count, so that the last report counts every run.
            let all_done = workers.iter().all(|w| w.is_finished());
            let done_runs = finished.load(Ordering::Acquire);
            let between = py.check_signals().and_then(|()| match &progress {
                Some(cb) if reported != Some(done_runs) => {
                    reported = Some(done_runs);
                    cb.call1((done_runs, n)).map(|_| ())
                }
                _ => Ok(()),
            });
            if let Err(e) = between {
                cancel.store(true, Ordering::Relaxed);
                return Some(e);
            }
            if all_done {
                return None;
            }
            py.detach(|| std::thread::sleep(std::time::Duration::from_millis(50)));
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
            r.map(Simulation::new_run).map_err(|e| py_err(py, e))
        })
        .collect()
}
