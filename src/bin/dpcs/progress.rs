//! The progress bar of the subcommands that step a model.

use dpcs::core::{Model, Observer, State};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How `dpcs run` shows its progress.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum ProgressMode {
    /// A bar when stderr is a terminal, nothing otherwise.
    Auto,
    /// One line per chunk on stderr.
    Lines,
    /// Nothing.
    None,
}

/// A progress bar over the steps, drawn only when stderr is a terminal.
pub(crate) struct Progress(ProgressBar);

impl Progress {
    pub(crate) fn new(steps: u64, label: &str) -> Self {
        Self::drawn_to(steps, label, ProgressDrawTarget::stderr())
    }

    pub(crate) fn drawn_to(steps: u64, label: &str, target: ProgressDrawTarget) -> Self {
        let bar = ProgressBar::with_draw_target(Some(steps), target);
        if let Ok(style) =
            ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} steps, eta {eta}")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(label.to_string());
        Self(bar)
    }
}

impl Observer for Progress {
    fn observe(&mut self, _: &Model, state: &State) {
        // Updating every step is cheap (indicatif rate-limits drawing), but not free.
        if state.step.is_multiple_of(64) {
            self.0.set_position(state.step);
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

/// Sets the bar's length from the model on the first call (the case builds its own model).
pub(crate) struct SizedProgress<'a>(pub(crate) &'a mut Progress, pub(crate) bool);

impl Observer for SizedProgress<'_> {
    fn observe(&mut self, model: &Model, state: &State) {
        if !self.1 {
            self.0 .0.set_length(model.n_steps());
            self.1 = true;
        }
        self.0.observe(model, state);
    }
}
