//! The ε trials of the bisection path on `SynthesisSettings::threads` threads.
//!
//! The sequential ε search tries the grid's values in order, each one below the best γ so far
//! (one solve when it is not better), then refines around the best ε: per step two candidates,
//! the second only when the first did not improve. A trial depends on the ones before it only
//! through the best γ, which changes only when a trial improves. So the next trials of the
//! sequential schedule can run at once on the assumption that none of them improves, each on
//! its own fork of the search (its own compiled problem): their outcomes are then taken in
//! schedule order up to and including the first improvement, and the ones after it are
//! discarded (their solves counted in `SearchStats::discarded`) and tried again from the new
//! best. The result (γ, ε, gain, ε trace, evaluations) is the sequential one whatever the thread
//! count and timing; with one thread the trials run in the sequential order on the search
//! itself, as before.
//!
//! A trial without a best γ yet (a full bracket from below) runs alone: the one before it almost
//! always certifies a γ, which would discard everything run beside it.

use super::{Certificate, Search};
use crate::error::LmiError;

/// Where the sequential ε schedule stands: the grid in the caller's order, then the
/// refinement's candidates around the best ε.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Schedule {
    /// `values[next]` is tried next; then `refine` refinement steps, the first of log-width
    /// `step`.
    Grid {
        values: Vec<f64>,
        next: usize,
        refine: usize,
        step: f64,
    },
    /// Candidate `centre·e^step` (or `centre/e^step` when `second`), `steps_left` steps to go
    /// including this one.
    Refine {
        centre: f64,
        step: f64,
        steps_left: usize,
        second: bool,
    },
    /// Nothing left to try.
    Done,
}

impl Schedule {
    /// One ε, no refinement.
    pub(super) fn single(eps: f64) -> Self {
        Self::grid(&[eps], 0)
    }

    /// The grid `values` in their order, then `refine` steps of the local search in log ε; the
    /// first step is half the smallest log-ratio of neighbouring grid values (0.5 for one value).
    pub(super) fn grid(values: &[f64], refine: usize) -> Self {
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let ratio = sorted
            .windows(2)
            .map(|w| (w[1] / w[0]).ln())
            .fold(f64::INFINITY, f64::min);
        let step = if ratio.is_finite() { ratio / 2.0 } else { 0.5 };
        if values.is_empty() {
            return Self::Done;
        }
        Self::Grid {
            values: values.to_vec(),
            next: 0,
            refine,
            step,
        }
    }

    /// The ε of the next trial.
    fn current(&self) -> Option<f64> {
        match self {
            Self::Grid { values, next, .. } => values.get(*next).copied(),
            Self::Refine {
                centre,
                step,
                second,
                ..
            } => Some(if *second {
                centre / step.exp()
            } else {
                centre * step.exp()
            }),
            Self::Done => None,
        }
    }

    /// Moves past the current trial: `improved` when it certified a γ below the best, whose ε
    /// (`best_eps`, after the trial) centres the refinement.
    fn advance(&mut self, improved: bool, best_eps: Option<f64>) {
        let Some(tried) = self.current() else {
            return;
        };
        *self = match std::mem::replace(self, Self::Done) {
            Self::Grid {
                values,
                next,
                refine,
                step,
            } => {
                if next + 1 < values.len() {
                    Self::Grid {
                        values,
                        next: next + 1,
                        refine,
                        step,
                    }
                } else {
                    match best_eps {
                        Some(centre) if refine > 0 => Self::Refine {
                            centre,
                            step,
                            steps_left: refine,
                            second: false,
                        },
                        _ => Self::Done,
                    }
                }
            }
            Self::Refine {
                centre,
                step,
                steps_left,
                second,
            } => {
                if !improved && !second {
                    Self::Refine {
                        centre,
                        step,
                        steps_left,
                        second: true,
                    }
                } else if steps_left > 1 {
                    Self::Refine {
                        centre: if improved { tried } else { centre },
                        step: step / 2.0,
                        steps_left: steps_left - 1,
                        second: false,
                    }
                } else {
                    Self::Done
                }
            }
            Self::Done => Self::Done,
        };
    }

    /// The next `n` (at most) trials if none of them improves on the best (ε `best_eps`).
    fn ahead(&self, n: usize, best_eps: Option<f64>) -> Vec<f64> {
        let mut s = self.clone();
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            let Some(e) = s.current() else { break };
            out.push(e);
            s.advance(false, best_eps);
        }
        out
    }
}

/// The outcome of the ε trials so far, kept in the sequential order.
pub(super) struct EpsTrials {
    /// The best certificate (smallest γ; a later trial replaces it only when strictly below).
    pub(super) best: Option<Certificate>,
    /// `(ε, certified γ in physical units or None)` per trial taken.
    pub(super) trace: Vec<(f64, Option<f64>)>,
    /// No certificate yet and every trial so far ended in a proven infeasibility.
    pub(super) all_proven_infeasible: bool,
    /// The disturbance scale (γ physical = γ scaled / sw).
    sw: f64,
}

impl EpsTrials {
    pub(super) fn new(sw: f64) -> Self {
        Self {
            best: None,
            trace: Vec::new(),
            all_proven_infeasible: true,
            sw,
        }
    }

    /// Takes one trial's outcome; `true` when it improved on the best.
    fn take(&mut self, eps: f64, (c, proven): (Option<Certificate>, bool)) -> bool {
        self.trace
            .push((eps, c.as_ref().map(|c| c.gamma_s / self.sw)));
        if self.best.is_none() && !proven {
            self.all_proven_infeasible = false;
        }
        let improved = c.is_some();
        if c.is_some() {
            self.best = c;
        }
        improved
    }

    /// Runs every trial of `schedule` on `search` (and, with more than one thread, on forks of
    /// it), as described in the module docs.
    pub(super) fn run(
        &mut self,
        search: &mut Search,
        mut schedule: Schedule,
    ) -> Result<(), LmiError> {
        let threads = search.settings.thread_count().max(1);
        loop {
            let below = self.best.as_ref().map(|b| b.gamma_s);
            let best_eps = self.best.as_ref().map(|b| b.eps);
            let width = if below.is_some() { threads } else { 1 };
            let mut batch = schedule.ahead(width, best_eps);
            // Consecutive trials at the same ε share the compiled problem in the sequential
            // search; a fork would set it up anew, so such a trial waits for the next batch.
            if let Some(i) = batch.windows(2).position(|w| w[0] == w[1]) {
                batch.truncate(i + 1);
            }
            let Some((&first, rest)) = batch.split_first() else {
                return Ok(());
            };
            if rest.is_empty() {
                let outcome = search.gamma_for_eps(first, below)?;
                let improved = self.take(first, outcome);
                schedule.advance(improved, self.best.as_ref().map(|b| b.eps));
                continue;
            }
            let forks: Vec<Search> = rest.iter().map(|_| search.fork()).collect();
            let (first_outcome, others) = std::thread::scope(|scope| {
                let handles: Vec<_> = forks
                    .into_iter()
                    .zip(rest)
                    .map(|(mut fork, &eps)| {
                        scope.spawn(move || {
                            let outcome = fork.gamma_for_eps(eps, below);
                            (fork, outcome)
                        })
                    })
                    .collect();
                let first_outcome = search.gamma_for_eps(first, below);
                let others: Vec<_> = handles.into_iter().map(|h| h.join()).collect();
                (first_outcome, others)
            });
            let improved = self.take(first, first_outcome?);
            schedule.advance(improved, self.best.as_ref().map(|b| b.eps));
            let mut discarding = improved;
            for (joined, &eps) in others.into_iter().zip(rest) {
                let (fork, outcome) = joined
                    .map_err(|_| LmiError::Solver(format!("the ε trial at ε = {eps} panicked")))?;
                if discarding {
                    // The sequential search would not have made this trial (an earlier one
                    // improved): its solves were spent, its outcome is not used.
                    let mut spent = fork.stats;
                    spent.discarded = spent.solves;
                    search.stats.absorb(&spent);
                    continue;
                }
                search.stats.absorb(&fork.stats);
                search.evaluations.extend(fork.evaluations);
                // The sequential search continues from the state this trial left.
                search.last_tangent = fork.last_tangent;
                search.fixed = fork.fixed;
                let improved = self.take(eps, outcome?);
                schedule.advance(improved, self.best.as_ref().map(|b| b.eps));
                discarding = improved;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Schedule;

    /// The ε tried by the sequential loop the schedule replaces (grid in order, then per step
    /// `centre·e^step` and, when that did not improve, `centre/e^step`; the step halves), with
    /// trial `i` improving when `improves[i]` (false past its end).
    fn nested_loop(values: &[f64], refine: usize, improves: &[bool]) -> Vec<f64> {
        let mut tried = Vec::new();
        let mut best = None;
        let mut attempt = |e: f64, best: &mut Option<f64>| {
            let up = improves.get(tried.len()).copied().unwrap_or(false);
            tried.push(e);
            if up {
                *best = Some(e);
            }
            up
        };
        for &e in values {
            attempt(e, &mut best);
        }
        if let Some(b) = best {
            let mut centre = b;
            let mut sorted = values.to_vec();
            sorted.sort_by(f64::total_cmp);
            let ratio = sorted
                .windows(2)
                .map(|w| (w[1] / w[0]).ln())
                .fold(f64::INFINITY, f64::min);
            let mut step = if ratio.is_finite() { ratio / 2.0 } else { 0.5 };
            for _ in 0..refine {
                for e in [centre * step.exp(), centre / step.exp()] {
                    if attempt(e, &mut best) {
                        centre = e;
                        break;
                    }
                }
                step /= 2.0;
            }
        }
        tried
    }

    /// The same through the schedule; also checks that `ahead` foresees the trials up to the
    /// next improvement.
    fn scheduled(values: &[f64], refine: usize, improves: &[bool]) -> Vec<f64> {
        let mut s = Schedule::grid(values, refine);
        let mut tried: Vec<f64> = Vec::new();
        let mut best = None;
        while let Some(e) = s.current() {
            let ahead = s.ahead(3, best);
            assert_eq!(ahead[0], e);
            let up = improves.get(tried.len()).copied().unwrap_or(false);
            tried.push(e);
            if up {
                best = Some(e);
            }
            s.advance(up, best);
            // Without an improvement the next trial is the one foreseen.
            if !up {
                assert_eq!(s.current(), ahead.get(1).copied(), "after {e}");
            }
        }
        tried
    }

    #[test]
    fn the_schedule_tries_what_the_sequential_loop_tries() {
        let grids: [(&[f64], usize); 4] = [
            (&[1.0, 3.0, 10.0, 30.0], 3),
            (&[10.0, 1.0, 30.0], 2),
            (&[0.7], 2),
            (&[0.3, 0.7, 1.5, 3.0], 0),
        ];
        for (values, refine) in grids {
            // Every improvement pattern over the first 10 trials.
            for pattern in 0u32..1 << 10 {
                let improves: Vec<bool> = (0..10).map(|i| pattern >> i & 1 == 1).collect();
                let reference = nested_loop(values, refine, &improves);
                assert_eq!(
                    scheduled(values, refine, &improves),
                    reference,
                    "{values:?} refine {refine}, improvements {improves:?}"
                );
                // Bit-identical ε values (the refinement's products and quotients).
                assert!(reference.iter().all(|e| e.is_finite() && *e > 0.0));
            }
        }
    }

    #[test]
    fn one_value_without_refinement_is_one_trial() {
        let s = Schedule::single(0.5);
        assert_eq!(s.ahead(4, Some(0.5)), vec![0.5]);
        assert_eq!(s.ahead(4, None), vec![0.5]);
    }
}
