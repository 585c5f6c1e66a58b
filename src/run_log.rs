//! The MCAP run log of a simulation: an [`Observer`] that writes the simulator's topics every
//! `decimation` steps into a [`Recorder`].
//!
//! Topics: per pantograph (prefix `/lp`, `/tp`, then `/p2`, `/p3`, …) `<prefix>/contact_force`
//! ([`ContactForce`]) and `<prefix>/state` ([`PantographState`], the true stage states, head
//! first); `/catenary/uplift` ([`CatenaryUplift`], contact wire at every support); `/run/metrics`
//! once at the end ([`RunLog::finish`]). Samples are taken at steps `0, d, 2d, …` (the initial
//! state included), so a run of `n` steps has `n / d + 1` messages per signal topic.
//!
//! The recorder completes its file whatever happens: [`RunLog::finish`] gives it the requested
//! name, [`RunLog::abort`] (or dropping the log) leaves a readable `*.partial.mcap`.

use std::path::{Path, PathBuf};

use dpcs_core::record::{
    CatenaryUplift, ChannelId, ContactForce, PantographState, RecordError, Recorder, RunMetrics,
    LEADING_PREFIX, TRAILING_PREFIX, UPLIFT_TOPIC,
};
use dpcs_core::{Model, Observer, State};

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
    decimation: u64,
    /// Reused message buffers (no allocation per step).
    state_msg: PantographState,
    uplift_msg: CatenaryUplift,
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
            decimation: decimation.max(1) as u64,
            state_msg: PantographState {
                displacement_m: Vec::new(),
                velocity_m_s: Vec::new(),
            },
            uplift_msg: CatenaryUplift {
                uplift_m: Vec::with_capacity(model.mesh().supports.len()),
            },
            error: None,
        })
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
    /// Returns the earlier write error instead if one occurred (the file is then left partial).
    pub fn finish(mut self, time_s: f64, metrics: &RunMetrics) -> Result<PathBuf, RecordError> {
        if let Some(e) = self.error.take() {
            let _ = self.recorder.abort(&format!("write failed: {e}"));
            return Err(e);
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
