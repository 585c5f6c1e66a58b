//! A resumable run without Python: model, state, workspace and the growing record. It steps in
//! chunks so the callers can release the GIL per chunk and look for Ctrl-C in between.
use dpcs::core::passage::{passage_metrics, PassagePlan};
use dpcs::core::{step, Actuation, Model, Passive, SimResult, State, StepError, Workspace};

use crate::errors::Failure;
use crate::scenario::Scenario;

/// One scenario's simulation, advanced chunk by chunk.
pub(crate) struct Runner {
    pub(crate) scenario: Scenario,
    pub(crate) model: Model,
    pub(crate) plan: PassagePlan,
    pub(crate) state: State,
    ws: Workspace,
    forces: Vec<f64>,
    pub(crate) result: SimResult,
    /// Seconds spent building the catenary and the model.
    pub(crate) build_s: f64,
    actuation: Box<dyn Actuation + Send + Sync>,
}

impl Runner {
    /// Builds the catenary and the model and records the initial sample.
    pub(crate) fn new(scenario: Scenario) -> Result<Self, Failure> {
        let t0 = std::time::Instant::now();
        let (cfg, plan) = scenario.compile()?;
        let model = Model::build(&cfg)?;
        let build_s = t0.elapsed().as_secs_f64();
        let state = State::new(&model);
        let ws = Workspace::new(&model);
        let mut result = SimResult::new(&model);
        result.record(&model, &state);
        Ok(Self {
            forces: vec![0.0; model.n_pantographs()],
            scenario,
            model,
            plan,
            state,
            ws,
            result,
            build_s,
            actuation: Box::new(Passive),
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
        for _ in 0..n {
            self.actuation
                .actuate(&self.model, &self.state, &mut self.forces);
            self.step_recorded()?;
        }
        self.result.wall_s += start.elapsed().as_secs_f64();
        Ok(n)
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
        self.result.record(&self.model, &self.state);
        self.result.steps = self.state.step;
        self.result.unsettled_steps = self.state.unsettled_steps;
        Ok(())
    }

    /// Runs to the end in chunks of `chunk` steps, calling `between(done, total)` after each;
    /// `between` returning false cancels.
    pub(crate) fn run_to_end(
        &mut self,
        chunk: u64,
        mut between: impl FnMut(u64, u64) -> bool,
    ) -> Result<(), Failure> {
        while self.remaining() > 0 {
            self.advance(chunk)?;
            if !between(self.state.step, self.model.n_steps()) {
                return Err(Failure::Interrupted);
            }
        }
        Ok(())
    }

    /// EN 50318 metrics of each pantograph over its own passage of the analysed section (the
    /// example's `passage_metrics`); needs the run to have reached the end of the section.
    pub(crate) fn metrics(&self) -> Result<Vec<dpcs::core::metrics::En50318Metrics>, Failure> {
        Ok(passage_metrics(&self.model, &self.plan, &self.result)?)
    }
}

/// An empty record with one trace per pantograph and one series per recorded support/dropper.
#[cfg(test)]
mod tests {
    use super::*;

    /// A short run: 12 spans, the middle 4 analysed, at 360 km/h (3.8 s simulated).
    fn short() -> Scenario {
        let mut s = Scenario::default();
        s.catenary.n_spans = 12;
        s.analysed_spans = 4;
        s
    }

    #[test]
    fn chunked_run_records_exactly_what_simulate_records() {
        let mut r = Runner::new(short()).unwrap();
        r.run_to_end(97, |_, _| true).unwrap();
        let reference = dpcs::core::simulate(&r.model).unwrap();
        assert_eq!(r.result.time, reference.time);
        assert_eq!(r.result.pantographs, reference.pantographs);
        assert_eq!(r.result.field_time, reference.field_time);
        assert_eq!(r.result.support_uplift, reference.support_uplift);
        assert_eq!(r.result.steps, reference.steps);
        assert_eq!(r.result.unsettled_steps, reference.unsettled_steps);
        let m = r.metrics().unwrap();
        let m_ref = passage_metrics(&r.model, &r.plan, &reference).unwrap();
        assert_eq!(m, m_ref);
    }

    #[test]
    fn cancel_stops_between_chunks_and_the_run_resumes() {
        let mut r = Runner::new(short()).unwrap();
        let e = r.run_to_end(50, |done, _| done < 100).unwrap_err();
        assert!(matches!(e, Failure::Interrupted));
        assert_eq!(r.state.step, 100);
        r.run_to_end(1000, |_, _| true).unwrap();
        assert_eq!(r.state.step, r.model.n_steps());
        assert_eq!(r.result.time.len() as u64, r.model.n_steps() + 1);
    }
}
