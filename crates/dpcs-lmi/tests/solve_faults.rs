//! A synthesis whose solves fail (an iteration limit injected through the solver settings)
//! ends with a status that proves nothing — never `Infeasible`, never a gain — and records every
//! failed solve with the γ and ε it was tried at. Solves that fail only near the optimum, after
//! earlier ones succeeded, leave the best γ that was certified, in a bounded number of solves.

mod common;
use common::fridman_plant;

use dpcs_lmi::synth::{
    synthesise, verify, Controller, EpsSearch, GammaMethod, SynthesisSettings, SynthesisStatus,
    VerifySettings,
};
use dpcs_lmi::SolveStatus;

#[test]
fn failed_solves_give_unknown_with_every_failure_recorded() {
    let controller = Controller::IntervalDelay { h1: 0.0, h2: 0.3 };
    let mut settings = SynthesisSettings {
        method: GammaMethod::Bisection,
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

/// An iteration limit that the problems far from the boundary of the feasible set meet and the
/// nearly singular ones near the optimum do not (found by trying 6–30 iterations: below 12 every
/// solve fails, from 16 none does): the search certifies some γ, then its later trials fail.
/// Before the halving rule for unknown lower ends, 14 iterations crawled up from the last failure
/// in steps of the tolerance: about 900 solves.
#[test]
fn solves_failing_near_the_optimum_leave_the_best_certified_gamma() {
    let controller = Controller::IntervalDelay { h1: 0.0, h2: 0.3 };
    let mut settings = SynthesisSettings {
        method: GammaMethod::Bisection,
        eps: EpsSearch::Fixed(0.7),
        ..Default::default()
    };
    let ok = synthesise(&fridman_plant(), controller, None, &settings).unwrap();
    let optimum = ok.gamma.unwrap();
    // The largest γ proven infeasible: no certificate can lie below it.
    let floor = ok
        .evaluations
        .iter()
        .filter(|e| e.verdict == SynthesisStatus::Infeasible)
        .map(|e| e.gamma)
        .fold(0.0, f64::max);
    assert!(floor > 1.06 && floor < optimum, "{floor} {optimum}");

    for max_iter in [12, 14] {
        settings.solver.max_iter = max_iter;
        let s = synthesise(&fridman_plant(), controller, None, &settings).unwrap();
        let ev = &s.evaluations;
        let first_ok = ev.iter().position(|e| e.status == SolveStatus::Solved);
        let last_failed = ev.iter().rposition(|e| e.status != SolveStatus::Solved);
        assert!(
            matches!((first_ok, last_failed), (Some(a), Some(b)) if a < b),
            "{max_iter}: not a mid-search failure: {ev:?}"
        );
        assert_eq!(s.status, SynthesisStatus::Feasible, "{max_iter}");
        let gamma = s.gamma.unwrap();
        // The lowest γ any trial certified, and it is an upper bound of the true optimum.
        let best = ev
            .iter()
            .filter(|e| e.verdict == SynthesisStatus::Feasible)
            .map(|e| e.gamma)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(gamma, best, "{max_iter}");
        assert!(
            gamma > floor && gamma < 1.2 * optimum,
            "{max_iter}: γ = {gamma}"
        );
        // Failures cost solves but not many: the bracket is halved above an unknown end.
        assert!(
            s.stats.solves <= 80,
            "{max_iter}: {} solves",
            s.stats.solves
        );
        // The gain, checked apart from the LMIs: stable at every vertex, and the frequency-
        // response peak at constant delays in [0, 0.3] s below the certified γ.
        let v = verify(
            &fridman_plant(),
            s.gain.as_ref().unwrap(),
            gamma,
            [0.0, 0.3],
            None,
            None,
            &VerifySettings::default(),
        );
        assert!(
            v.spectral_abscissa.iter().all(|a| *a < 0.0),
            "{max_iter}: {v:?}"
        );
        assert!(
            v.peak_below_gamma,
            "{max_iter}: peak {} vs γ {gamma}",
            v.peak_max
        );
        println!(
            "max_iter {max_iter}: γ = {gamma:.5} (optimum {optimum:.5}), {} solves, {} unknown",
            s.stats.solves, s.stats.unknown
        );
    }
}
