//! A synthesis whose solves fail (an iteration limit injected through the solver settings)
//! ends with a status that proves nothing — never `Infeasible`, never a gain — and records every
//! failed solve with the γ and ε it was tried at.

mod common;
use common::fridman_plant;

use dpcs_lmi::synth::{synthesise, Controller, EpsSearch, SynthesisSettings, SynthesisStatus};
use dpcs_lmi::SolveStatus;

#[test]
fn failed_solves_give_unknown_with_every_failure_recorded() {
    let controller = Controller::IntervalDelay { h1: 0.0, h2: 0.3 };
    let mut settings = SynthesisSettings {
        eps: EpsSearch::Fixed(0.7),
        ..Default::default()
    };
    // The reference: the same search with working solves certifies γ ≈ 1.069.
    let ok = synthesise(&fridman_plant(), controller, None, &settings).unwrap();
    assert_eq!(ok.status, SynthesisStatus::Feasible);
    assert!((ok.gamma.unwrap() - 1.06887).abs() < 1e-3);

    settings.solver.max_iter = 1;
    let s = synthesise(&fridman_plant(), controller, None, &settings).unwrap();
    assert_eq!(s.status, SynthesisStatus::Unknown);
    assert!(s.gain.is_none() && s.gamma.is_none() && s.path.is_none());
    assert!(s.stats.solves > 0);
    assert!(!s.evaluations.is_empty());
    for e in &s.evaluations {
        // Where the search was when the solve failed: ε and γ of the trial, Clarabel's status.
        assert_eq!(e.eps, 0.7);
        assert!(e.gamma.is_finite() && e.gamma > 0.0, "{e:?}");
        assert_ne!(e.status, SolveStatus::Solved, "{e:?}");
        assert_ne!(e.verdict, SynthesisStatus::Feasible, "{e:?}");
        assert_ne!(e.verdict, SynthesisStatus::Infeasible, "{e:?}");
    }
}
