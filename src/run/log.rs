//! The MCAP run log of a simulation: an [`Observer`] that writes the simulator's topics every
//! `decimation` steps into a [`Recorder`].
//!
//! Topics: per pantograph (prefix `/lp`, `/tp`, then `/p2`, `/p3`, …) `<prefix>/contact_force`
//! ([`ContactForce`]) and `<prefix>/state` ([`PantographState`], the true stage states, head
//! first); `/catenary/uplift` ([`CatenaryUplift`], contact wire at every support); `/run/metrics`
//! once at the end ([`RunLog::finish`]). Samples are taken at steps `0, d, 2d, …` (the initial
//! state included), so a run of `n` steps has `n / d + 1` messages per signal topic.
//!
//! A controlled run ([`RunLog::add_loop_channels`]) adds per pantograph `<prefix>/estimate`
//! ([`Estimate`]: `[x̂; ξ]`), `<prefix>/measurement` ([`Measurement`], with the arrival
//! flags) and `<prefix>/control` ([`Control`]: command, saturated, applied, delay), written
//! by [`RunLog::observe_loop`] when the loop acts, before each step `k = 0, d, 2d, … < n`:
//! `⌈n / d⌉` messages each, stamped with the time of the state the loop read (between control
//! instants, when `control_period_ms` exceeds the time step, the latest instant's values, held).
//!
//! The recorder completes its file whatever happens: [`RunLog::finish`] gives it the requested
//! name, [`RunLog::abort`] (or dropping the log) leaves a readable `*.partial.mcap`.

use std::path::{Path, PathBuf};

use dpcs_core::record::{
    CatenaryUplift, ChannelId, ContactForce, Control, Estimate, Measurement, PantographState,
    RecordError, Recorder, RunMetrics, LEADING_PREFIX, TRAILING_PREFIX, UPLIFT_TOPIC,
};
use dpcs_core::{Model, Observer, State};

use dpcs_core::control::closed_loop::ClosedLoop;

struct LoopTopics {
    estimate: ChannelId,
    measurement: ChannelId,
    control: ChannelId,
    reference_force: f64,
}

/// Topic prefix of pantograph `index` (leading first): `/lp`, `/tp`, `/p2`, `/p3`, …
pub fn pantograph_prefix(index: usize) -> String {
    match index {
        0 => LEADING_PREFIX.to_string(),
        1 => TRAILING_PREFIX.to_string(),
        n => format!("/p{n}"),
    }
}

struct PantographTopics {
    contact_force: ChannelId,
    state: ChannelId,
}

/// An MCAP recording of one run; see the module doc for its topics.
pub struct RunLog {
    recorder: Recorder,
    pantographs: Vec<PantographTopics>,
    uplift: ChannelId,
    loops: Vec<LoopTopics>,
    decimation: u64,
    /// Reused message buffers (no allocation per step).
    state_msg: PantographState,
    uplift_msg: CatenaryUplift,
    estimate_msg: Estimate,
    measurement_msg: Measurement,
    /// The first write error; writing stops after it.
    error: Option<RecordError>,
}

impl RunLog {
    /// Starts a log at `path` (written under a temporary name until finished) for `model`,
    /// sampling every `decimation` steps (≥ 1; 0 is treated as 1), with `scenario_json` as the
    /// `dpcs.scenario` metadata record.
    pub fn create(
        path: &Path,
        scenario_json: &str,
        model: &Model,
        decimation: usize,
    ) -> Result<Self, RecordError> {
        let mut recorder = Recorder::create(path, scenario_json)?;
        let pantographs = (0..model.n_pantographs())
            .map(|p| {
                let prefix = pantograph_prefix(p);
                Ok(PantographTopics {
                    contact_force: recorder
                        .channel_for::<ContactForce>(&format!("{prefix}/contact_force"))?,
                    state: recorder.channel_for::<PantographState>(&format!("{prefix}/state"))?,
                })
            })
            .collect::<Result<Vec<_>, RecordError>>()?;
        let uplift = recorder.channel_for::<CatenaryUplift>(UPLIFT_TOPIC)?;
        Ok(Self {
            recorder,
            pantographs,
            uplift,
            loops: Vec::new(),
            decimation: decimation.max(1) as u64,
            state_msg: PantographState {
                displacement_m: Vec::new(),
                velocity_m_s: Vec::new(),
            },
            uplift_msg: CatenaryUplift {
                uplift_m: Vec::with_capacity(model.mesh().supports.len()),
            },
            estimate_msg: Estimate {
                state: Vec::with_capacity(7),
            },
            measurement_msg: Measurement {
                y: Vec::with_capacity(6),
                arrived: Vec::with_capacity(6),
                force_n: 0.0,
                force_arrived: false,
            },
            error: None,
        })
    }

    /// Registers the closed-loop topics of every pantograph; `reference_force[p]` is pantograph
    /// `p`'s `F_r` \[N\] (the loop measures `F − F_r`; the log stores `F`).
    pub fn add_loop_channels(&mut self, reference_force: &[f64]) -> Result<(), RecordError> {
        for (p, fr) in reference_force.iter().enumerate() {
            let prefix = pantograph_prefix(p);
            self.loops.push(LoopTopics {
                estimate: self
                    .recorder
                    .channel_for::<Estimate>(&format!("{prefix}/estimate"))?,
                measurement: self
                    .recorder
                    .channel_for::<Measurement>(&format!("{prefix}/measurement"))?,
                control: self
                    .recorder
                    .channel_for::<Control>(&format!("{prefix}/control"))?,
                reference_force: *fr,
            });
        }
        Ok(())
    }

    /// Writes the loop topics for `state` (the state the loop just acted on) every
    /// `decimation` steps.
    pub fn observe_loop(&mut self, state: &State, closed_loop: &ClosedLoop) {
        if self.error.is_none() && state.step.is_multiple_of(self.decimation) {
            if let Err(e) = self.write_loop(state.time, closed_loop) {
                self.error = Some(e);
            }
        }
    }

    fn write_loop(&mut self, t: f64, closed_loop: &ClosedLoop) -> Result<(), RecordError> {
        for (p, topics) in self.loops.iter().enumerate() {
            let Some(s) = closed_loop.snapshot(p) else {
                continue;
            };
            self.estimate_msg.state.clear();
            self.estimate_msg.state.extend_from_slice(&s.estimate);
            self.estimate_msg.state.push(s.xi);
            self.recorder
                .write(topics.estimate, t, &self.estimate_msg)?;
            let m = &mut self.measurement_msg;
            m.y.clear();
            m.y.extend_from_slice(&s.y);
            m.arrived.clear();
            m.arrived.extend_from_slice(&s.arrived);
            m.force_n = topics.reference_force + s.force_y;
            m.force_arrived = s.force_arrived;
            self.recorder
                .write(topics.measurement, t, &self.measurement_msg)?;
            self.recorder.write(
                topics.control,
                t,
                &Control {
                    command_n: s.command,
                    saturated_n: s.command_saturated,
                    applied_n: s.applied,
                    delay_s: s.delay,
                    feedforward_n: s.feedforward,
                },
            )?;
        }
        Ok(())
    }

    fn write_sample(&mut self, model: &Model, state: &State) -> Result<(), RecordError> {
        let t = state.time;
        for (p, topics) in self.pantographs.iter().enumerate() {
            let c = &state.contacts[p];
            self.recorder.write(
                topics.contact_force,
                t,
                &ContactForce {
                    force_n: c.force,
                    x_m: c.x,
                },
            )?;
            let k = model.config().pantographs[p].params.n_stages();
            self.state_msg.displacement_m.clear();
            self.state_msg.velocity_m_s.clear();
            for s in 0..k {
                let dof = model.pantograph_dof(p, s);
                self.state_msg.displacement_m.push(state.q[dof]);
                self.state_msg.velocity_m_s.push(state.qd[dof]);
            }
            self.recorder.write(topics.state, t, &self.state_msg)?;
        }
        self.uplift_msg.uplift_m.clear();
        self.uplift_msg.uplift_m.extend(
            model
                .mesh()
                .supports
                .iter()
                .map(|s| s.dof_contact.map_or(0.0, |d| state.q[d])),
        );
        self.recorder.write(self.uplift, t, &self.uplift_msg)
    }

    /// The first write error, if any (writing stopped there).
    pub fn error(&self) -> Option<&RecordError> {
        self.error.as_ref()
    }

    /// Writes `/run/metrics` at `time_s` and completes the file under its requested name.
    /// After an earlier write error it returns [`RecordError::Incomplete`] instead: the file is
    /// then completed under the partial name if that still works, else removed.
    pub fn finish(mut self, time_s: f64, metrics: &RunMetrics) -> Result<PathBuf, RecordError> {
        if let Some(e) = self.error.take() {
            let path = self.recorder.final_path().to_path_buf();
            let kept = self.recorder.abort(&format!("write failed: {e}")).ok();
            return Err(RecordError::Incomplete {
                path,
                kept,
                source: Box::new(e),
            });
        }
        self.recorder.write_run_metrics(time_s, metrics)?;
        self.recorder.finish()
    }

    /// Completes the file as aborted with `reason`, under the partial name, which it returns.
    pub fn abort(self, reason: &str) -> Result<PathBuf, RecordError> {
        self.recorder.abort(reason)
    }

    /// The name the file gets on [`abort`](Self::abort) or drop.
    pub fn partial_path(&self) -> &Path {
        self.recorder.partial_path()
    }
}

impl Observer for RunLog {
    fn observe(&mut self, model: &Model, state: &State) {
        if self.error.is_none() && state.step.is_multiple_of(self.decimation) {
            if let Err(e) = self.write_sample(model, state) {
                self.error = Some(e);
            }
        }
    }
}
