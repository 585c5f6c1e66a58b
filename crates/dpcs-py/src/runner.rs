//! A resumable run without Python: model, state, workspace, the closed loop of a controlled
//! scenario, the growing record and optionally the MCAP run log. It steps in chunks so the
//! callers can release the GIL per chunk and look for Ctrl-C in between, and does per step what
//! `dpcs::run::run_model` does (actuate, log the loop, step, record, log the state), so both
//! produce the same numbers.
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use dpcs::core::metrics::En50318Metrics;
use dpcs::core::passage::passage_metrics;
use dpcs::core::record::{PantographMetrics, RunMetrics};
use dpcs::core::{step, Actuation, Model, Observer, SimResult, State, StepError, Workspace};
use dpcs::run::{build_model, ControlReport};
use dpcs::run_log::{pantograph_prefix, RunLog};
use dpcs::scenario::{BuiltScenario, Scenario};
use dpcs::scenario_control::{closed_loop_for, ScenarioLoop};

use crate::errors::Failure;

/// One scenario's simulation, advanced chunk by chunk.
pub(crate) struct Runner {
    pub(crate) scenario: Scenario,
    pub(crate) built: BuiltScenario,
    pub(crate) model: Model,
    pub(crate) state: State,
    ws: Workspace,
    forces: Vec<f64>,
    pub(crate) result: SimResult,
    /// Seconds spent building the catenary and the model.
    pub(crate) build_s: f64,
    /// The closed loop of a scenario with a `control` section (none: passive pantographs).
    /// (Mutexes only make the runner `Sync`, as a Python class must be; both are reached
    /// through `&mut self`, so never locked.)
    control: Option<Mutex<ScenarioLoop>>,
    /// The run log being written, if any.
    log: Option<Mutex<RunLog>>,
}

impl Runner {
    /// Compiles the scenario, builds the model and, for a controlled scenario, the closed loop
    /// (designing the gains unless given: seconds to a minute) — the path of
    /// `dpcs::run::run_scenario`, so errors name scenario keys — and records the initial sample.
    pub(crate) fn new(scenario: Scenario) -> Result<Self, Failure> {
        let t0 = std::time::Instant::now();
        let built = scenario.build()?;
        let model = build_model(&built)?;
        let mut control = closed_loop_for(&scenario, &model)?;
        if let Some(c) = control.as_mut() {
            for (p, w) in built.plan.windows.iter().enumerate() {
                c.closed_loop.set_error_window(p, *w);
            }
        }
        let build_s = t0.elapsed().as_secs_f64();
        let state = State::new(&model);
        let ws = Workspace::new(&model);
        let mut result = SimResult::new(&model);
        result.record(&model, &state);
        Ok(Self {
            forces: vec![0.0; model.n_pantographs()],
            scenario,
            built,
            model,
            state,
            ws,
            result,
            build_s,
            control: control.map(Mutex::new),
            log: None,
        })
    }

    /// Steps still to go until the configured duration.
    pub(crate) fn remaining(&self) -> u64 {
        self.model.n_steps() - self.state.step
    }

    /// Up to `n` steps with the actuation's forces; returns the steps taken.
    pub(crate) fn advance(&mut self, n: u64) -> Result<u64, StepError> {
        let n = n.min(self.remaining());
        let start = std::time::Instant::now();
        let outcome = self.steps(n);
        self.result.wall_s += start.elapsed().as_secs_f64();
        outcome.map(|_| n)
    }

    fn steps(&mut self, n: u64) -> Result<(), StepError> {
        match self.control.as_mut().map(unlocked) {
            None => {
                self.forces.fill(0.0);
                for _ in 0..n {
                    step(&self.model, &mut self.state, &mut self.ws, &self.forces)?;
                    record(&self.model, &self.state, &mut self.result, &mut self.log);
                }
            }
            Some(c) => {
                for _ in 0..n {
                    c.closed_loop
                        .actuate(&self.model, &self.state, &mut self.forces);
                    if let Some(log) = self.log.as_mut() {
                        unlocked(log).observe_loop(&self.state, &c.closed_loop);
                    }
                    step(&self.model, &mut self.state, &mut self.ws, &self.forces)?;
                    record(&self.model, &self.state, &mut self.result, &mut self.log);
                }
            }
        }
        Ok(())
    }

    /// Whether the scenario runs in closed loop.
    pub(crate) fn is_controlled(&self) -> bool {
        self.control.is_some()
    }

    /// `Err` with the first failure inside the closed loop (estimator), if any.
    pub(crate) fn check_loop(&mut self) -> Result<(), Failure> {
        match self.control.as_mut().map(unlocked) {
            Some(c) => c
                .closed_loop
                .check()
                .map_err(|source| Failure::Loop { source, log: None }),
            None => Ok(()),
        }
    }

    /// The closed loop's report (what `dpcs run` prints for it), for a controlled scenario.
    pub(crate) fn control_report(&mut self) -> Option<ControlReport> {
        Some(ControlReport::of(unlocked(self.control.as_mut()?)))
    }

    /// The force bound |u| ≤ u_max [N] of each pantograph's actuator, for a controlled scenario.
    pub(crate) fn u_max_n(&self) -> Option<f64> {
        self.scenario.control.as_ref().map(|c| c.u_max_n)
    }

    /// One step with the given actuator forces (held, not asked from the actuation).
    pub(crate) fn step_with(&mut self, forces: &[f64]) -> Result<(), StepError> {
        if forces.len() != self.forces.len() {
            return Err(StepError::ActuatorCount {
                expected: self.forces.len(),
                got: forces.len(),
            });
        }
        self.forces.copy_from_slice(forces);
        let start = std::time::Instant::now();
        let r = self.step_recorded();
        self.result.wall_s += start.elapsed().as_secs_f64();
        r
    }

    fn step_recorded(&mut self) -> Result<(), StepError> {
        step(&self.model, &mut self.state, &mut self.ws, &self.forces)?;
        record(&self.model, &self.state, &mut self.result, &mut self.log);
        Ok(())
    }

    /// The run log path a run uses: `mcap` if given, else the scenario's `recording.mcap`.
    pub(crate) fn log_path(&self, mcap: Option<PathBuf>) -> Option<PathBuf> {
        mcap.or_else(|| self.scenario.recording.mcap.clone())
    }

    /// Starts the MCAP run log at `path` (written under its partial name until finished) with
    /// the current state as its first sample.
    pub(crate) fn start_log(&mut self, path: &Path) -> Result<(), Failure> {
        let mut log = RunLog::create(
            path,
            &self.scenario.to_json(),
            &self.model,
            self.scenario.recording.decimation,
        )?;
        if let Some(c) = self.control.as_mut().map(unlocked) {
            log.add_loop_channels(&c.reference_force)?;
        }
        log.observe(&self.model, &self.state);
        self.log = Some(Mutex::new(log));
        Ok(())
    }

    /// Completes the run log, if any, as aborted with `reason`; returns its `*.partial.mcap`.
    pub(crate) fn abort_log(&mut self, reason: &str) -> Result<Option<PathBuf>, Failure> {
        match self.log.take() {
            Some(log) => Ok(Some(into_unlocked(log).abort(reason)?)),
            None => Ok(None),
        }
    }

    /// `failure` with the run log aborted: a step error carries the partial file's path.
    pub(crate) fn fail(&mut self, failure: Failure) -> Failure {
        let reason = match &failure {
            Failure::Step { source, .. } => source.to_string(),
            Failure::Loop { source, .. } => format!("closed loop: {source}"),
            Failure::Interrupted => "interrupted".to_string(),
            other => format!("{other:?}"),
        };
        match (self.abort_log(&reason), failure) {
            (Ok(log), Failure::Step { source, .. }) => Failure::Step { source, log },
            (Ok(log), Failure::Loop { source, .. }) => Failure::Loop { source, log },
            (Err(record), Failure::Step { .. } | Failure::Loop { .. }) => record,
            (_, other) => other,
        }
    }

    /// At the end of a run: completes the run log, if any, with `/run/metrics` under its
    /// requested name, which is returned.
    pub(crate) fn finish_log(&mut self) -> Result<Option<PathBuf>, Failure> {
        if self.log.is_none() {
            return Ok(None);
        }
        let metrics = match self.metrics() {
            Ok(m) => m,
            Err(e) => {
                if let Failure::Metrics(m) = &e {
                    self.abort_log(&format!("metrics: {m}"))?;
                }
                return Err(e);
            }
        };
        let Some(log) = self.log.take() else {
            return Ok(None);
        };
        let sim_s = self.state.step as f64 * self.model.dt();
        let run_metrics = RunMetrics {
            sim_s,
            wall_s: self.result.wall_s,
            steps: self.result.steps,
            pantographs: metrics
                .iter()
                .enumerate()
                .map(|(i, m)| PantographMetrics {
                    pantograph: pantograph_prefix(i),
                    metrics: *m,
                })
                .collect(),
        };
        Ok(Some(into_unlocked(log).finish(sim_s, &run_metrics)?))
    }

    /// Runs to the end in chunks of `chunk` steps, logging to `mcap` (or the scenario's
    /// `recording.mcap`) if set, calling `between(done, total)` after each chunk; `between`
    /// returning false cancels. Returns the finished run log's path.
    pub(crate) fn run_to_end(
        &mut self,
        chunk: u64,
        mcap: Option<PathBuf>,
        mut between: impl FnMut(u64, u64) -> bool,
    ) -> Result<Option<PathBuf>, Failure> {
        if let Some(path) = self.log_path(mcap) {
            self.start_log(&path)?;
        }
        while self.remaining() > 0 {
            if let Err(e) = self.advance(chunk) {
                return Err(self.fail(e.into()));
            }
            if let Err(e) = self.check_loop() {
                return Err(self.fail(e));
            }
            if !between(self.state.step, self.model.n_steps()) {
                return Err(self.fail(Failure::Interrupted));
            }
        }
        self.finish_log()
    }

    /// EN 50318 metrics of each pantograph over its own passage of the analysed section (what
    /// `dpcs::run::run_scenario` reports); needs the run to have reached the end of the section.
    pub(crate) fn metrics(&self) -> Result<Vec<En50318Metrics>, Failure> {
        Ok(passage_metrics(
            &self.model,
            &self.built.plan,
            &self.result,
        )?)
    }
}

/// Records `state` in `result` and, if one is open, in the run log.
fn record(model: &Model, state: &State, result: &mut SimResult, log: &mut Option<Mutex<RunLog>>) {
    result.record(model, state);
    result.steps = state.step;
    result.unsettled_steps = state.unsettled_steps;
    if let Some(log) = log.as_mut() {
        unlocked(log).observe(model, state);
    }
}

/// The value of a mutex reached through `&mut` (a poisoned one is still consistent here: the
/// log's writes are whole messages).
fn unlocked<T>(m: &mut Mutex<T>) -> &mut T {
    m.get_mut().unwrap_or_else(|p| p.into_inner())
}

fn into_unlocked<T>(m: Mutex<T>) -> T {
    m.into_inner().unwrap_or_else(|p| p.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A short run: 12 spans, the middle 4 analysed, at 360 km/h (3.8 s simulated).
    fn short() -> Scenario {
        let mut s = Scenario::default();
        s.catenary.n_spans = Some(12);
        s.passage.analysed_spans = 4;
        s
    }

    #[test]
    fn chunked_run_records_exactly_what_run_scenario_records() {
        let mut r = Runner::new(short()).unwrap();
        r.run_to_end(97, None, |_, _| true).unwrap();
        let reference = dpcs::run::run_quiet(&short(), None).unwrap();
        let res = &reference.result;
        assert_eq!(r.result.time, res.time);
        assert_eq!(r.result.pantographs, res.pantographs);
        assert_eq!(r.result.field_time, res.field_time);
        assert_eq!(r.result.support_uplift, res.support_uplift);
        assert_eq!(r.result.steps, res.steps);
        assert_eq!(r.result.unsettled_steps, res.unsettled_steps);
        let m = r.metrics().unwrap();
        let m_ref: Vec<_> = reference.pantographs.iter().map(|p| p.metrics).collect();
        assert_eq!(m, m_ref);
    }

    /// Two pantographs 50 m apart on 6 spans of 1 m elements, Controller I (a design of about a
    /// second) against an undelayed actuator.
    fn controlled() -> Scenario {
        let mut s = Scenario::default();
        s.catenary.n_spans = Some(6);
        s.catenary.element_length_m = Some(1.0);
        s.passage.analysed_spans = 2;
        s.pantographs[1].offset_m = 50.0;
        let mut c = dpcs::scenario_control::ControlSection {
            controller: dpcs::scenario_control::ControllerKind::I,
            ..Default::default()
        };
        c.delay.kind = dpcs::scenario_control::DelayKind::None;
        s.control = Some(c);
        s
    }

    #[test]
    fn chunked_closed_loop_run_equals_run_scenario() {
        let mut r = Runner::new(controlled()).unwrap();
        assert!(r.is_controlled());
        r.run_to_end(97, None, |_, _| true).unwrap();
        let reference = dpcs::run::run_quiet(&controlled(), None).unwrap();
        assert_eq!(r.result.time, reference.result.time);
        assert_eq!(r.result.pantographs, reference.result.pantographs);
        let m: Vec<_> = reference.pantographs.iter().map(|p| p.metrics).collect();
        assert_eq!(r.metrics().unwrap(), m);
        let ours = r.control_report().unwrap();
        let theirs = reference.control.unwrap();
        for (a, b) in ours.pantographs.iter().zip(&theirs.pantographs) {
            assert_eq!(a.design.gain, b.design.gain);
            assert_eq!(a.u_max_abs_n, b.u_max_abs_n);
            assert_eq!(a.estimation_rmse, b.estimation_rmse);
            assert_eq!(
                (a.saturated_commands, a.commands),
                (b.saturated_commands, b.commands)
            );
            assert!(a.u_max_abs_n > 0.0 && a.u_max_abs_n <= 100.0);
        }
    }

    #[test]
    fn cancel_stops_between_chunks_and_the_run_resumes() {
        let mut r = Runner::new(short()).unwrap();
        let e = r.run_to_end(50, None, |done, _| done < 100).unwrap_err();
        assert!(matches!(e, Failure::Interrupted));
        assert_eq!(r.state.step, 100);
        r.run_to_end(1000, None, |_, _| true).unwrap();
        assert_eq!(r.state.step, r.model.n_steps());
        assert_eq!(r.result.time.len() as u64, r.model.n_steps() + 1);
    }
}
