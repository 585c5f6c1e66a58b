//! The γ search's paths and the compile-once solver: a re-solve after an in-place update equals
//! a fresh solve, a direct γ is certified by the closed loop's frequency response,
//! infeasibility stays infeasibility on every path, and the thread count changes nothing.

mod common;

use dpcs_lmi::synth::{
    synthesise, verify, Controller, EpsSearch, GammaMethod, GammaPath, PolytopicPlant,
    SynthesisSettings, SynthesisStatus, VerifySettings,
};
use dpcs_lmi::{Expr, LmiError, Margin, Problem, SolveSettings, SolveStatus, SolverSession};
use nalgebra::{dmatrix, DMatrix};

/// min tr(P) s.t. A'P + PA + c·I ⪯ 0, P ⪰ 0: the optimum is c times the Lyapunov solution, so
/// the constant c sits in `b` only.
fn lyapunov_problem(c: f64) -> (Problem, dpcs_lmi::Variable) {
    let a = dmatrix![-1.0, 0.5, 0.0; 0.0, -2.0, 1.0; 0.3, 0.0, -3.0];
    let mut p = Problem::new();
    let pv = p.symmetric("P", 3);
    let lyap = pv.expr().left_mul(&a.transpose()).he() + Expr::identity(3).scale(c);
    p.negative_semidefinite("lyapunov", &lyap).unwrap();
    p.positive_semidefinite("P >= 0", &pv.expr()).unwrap();
    p.minimise(&pv.expr().trace()).unwrap();
    (p, pv)
}

fn no_chordal() -> SolveSettings {
    SolveSettings {
        chordal_decomposition: false,
        ..SolveSettings::default()
    }
}

#[test]
fn a_resolve_after_a_b_update_equals_a_fresh_solve() {
    let (p1, _) = lyapunov_problem(1.0);
    let (p3, _) = lyapunov_problem(3.0);
    let c1 = p1.compile(Margin::Fixed(0.0)).unwrap();
    let c3 = p3.compile(Margin::Fixed(0.0)).unwrap();
    assert_eq!(c1.a_nzval, c3.a_nzval, "c enters b only");
    let mut session = SolverSession::new(&p1, &c1, &no_chordal()).unwrap();
    assert!(session.can_update());
    let first = session.solve();
    assert_eq!(first.status, SolveStatus::Solved);
    session.update_b(&c3.b).unwrap();
    let updated = session.solve();
    let fresh = p3.solve_compiled(&c3, &no_chordal()).unwrap();
    assert_eq!(updated.status, SolveStatus::Solved);
    assert_eq!(fresh.status, SolveStatus::Solved);
    let (xu, xf) = (
        &updated.point.as_ref().unwrap().x,
        &fresh.point.as_ref().unwrap().x,
    );
    let scale = xf.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (u, f) in xu.iter().zip(xf) {
        assert!((u - f).abs() <= 1e-6 * scale, "updated {u} vs fresh {f}");
    }
    // The optimum scales with c: tr(P*(3)) = 3 tr(P*(1)).
    let tr = |s: &dpcs_lmi::Solution| s.stats.objective;
    assert!((tr(&updated) - 3.0 * tr(&first)).abs() < 1e-6 * tr(&updated));
    // A wrong length is a typed error, not a silent truncation.
    assert!(matches!(
        session.update_b(&c3.b[1..]),
        Err(LmiError::Shape { .. })
    ));
}

/// An LMI with an arrow pattern (zeros off the first row and column and the diagonal): chordal
/// decomposition splits it, and Clarabel then refuses in-place updates.
#[test]
fn an_update_refused_under_chordal_decomposition_is_a_typed_error() {
    let n = 12;
    let mut p = Problem::new();
    let d = p.symmetric("D", n);
    // D ⪰ I (dense) and a constant arrow-pattern LMI in the diagonal of D only.
    p.positive_semidefinite("D - I >= 0", &(d.expr() - Expr::identity(n)))
        .unwrap();
    let mut arrow_expr = Expr::zeros(n, n);
    for i in 1..n {
        let mut e = DMatrix::zeros(n, n);
        e[(0, i)] = 0.5;
        e[(i, 0)] = 0.5;
        arrow_expr = arrow_expr + Expr::constant(e);
    }
    let sparse_lmi = arrow_expr + Expr::identity(n).scale(2.0);
    p.positive_semidefinite("arrow >= 0", &sparse_lmi).unwrap();
    p.minimise(&d.expr().trace()).unwrap();
    let conic = p.compile(Margin::Fixed(0.0)).unwrap();
    let mut session = SolverSession::new(&p, &conic, &SolveSettings::default()).unwrap();
    assert!(
        !session.can_update(),
        "Clarabel did not decompose the arrow LMI"
    );
    assert!(matches!(
        session.update_b(&conic.b),
        Err(LmiError::UpdateRefused(_))
    ));
    // The session still solves its original data; without chordal decomposition the same
    // update is accepted.
    assert_eq!(session.solve().status, SolveStatus::Solved);
    let mut plain = SolverSession::new(&p, &conic, &no_chordal()).unwrap();
    plain.update_b(&conic.b).unwrap();
    assert_eq!(plain.solve().status, SolveStatus::Solved);
}

/// The Riccati test plant of `tests/synthesis.rs` (γ* ≈ 3.03): direct minimisation works here.
fn riccati_plant() -> PolytopicPlant {
    PolytopicPlant::new(
        vec![dmatrix![0.5, 1.0, 0.0; 0.0, -1.0, 1.0; 1.0, 0.0, -2.0]],
        vec![dmatrix![1.0; 0.0; 0.5]],
        vec![dmatrix![1.0, 0.0, 0.0; 0.0, 1.0, 0.0; 0.0, 0.0, 0.0]],
        dmatrix![0.0; 0.0; 1.0],
        DMatrix::zeros(3, 1),
        dmatrix![0.0; 0.0; 0.5],
    )
    .unwrap()
}

#[test]
fn a_direct_gamma_is_certified_and_its_closed_loop_peaks_below_it() {
    let plant = riccati_plant();
    let direct = synthesise(
        &plant,
        Controller::NoDelay,
        None,
        &SynthesisSettings {
            method: GammaMethod::Direct,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(direct.status, SynthesisStatus::Feasible);
    assert_eq!(direct.path, Some(GammaPath::Direct));
    // One direct solve and one certifying solve.
    assert_eq!(direct.stats.solves, 2, "{:?}", direct.stats);
    let gamma = direct.gamma.unwrap();
    let k = direct.gain.clone().unwrap();
    // Independent: the frequency response of the closed loop peaks below γ and the loop is
    // stable (no LMI involved).
    let v = verify(
        &plant,
        &k,
        gamma,
        [0.0, 0.0],
        None,
        None,
        &VerifySettings::default(),
    );
    assert!(v.spectral_abscissa[0] < 0.0 && v.peak_below_gamma, "{v:?}");
    // And the bisection synthesis finds the same optimum.
    let bis = synthesise(
        &plant,
        Controller::NoDelay,
        None,
        &SynthesisSettings {
            method: GammaMethod::Bisection,
            ..Default::default()
        },
    )
    .unwrap();
    let g_bis = bis.gamma.unwrap();
    assert_eq!(bis.path, Some(GammaPath::Bisection));
    assert!(
        (gamma - g_bis).abs() <= 2e-5 * g_bis,
        "direct {gamma} vs bisection {g_bis}"
    );
}

#[test]
fn auto_is_the_direct_path_for_controller_i_and_the_bisection_for_ii() {
    // The default method: Direct for Controller I (on the Riccati plant one direct solve and one
    // certificate), Bisection for the delay controllers (no direct solve at all): solve for
    // solve the same synthesis as the method it resolves to.
    let plant = riccati_plant();
    let run = |controller, method| {
        synthesise(
            &plant,
            controller,
            None,
            &SynthesisSettings {
                method,
                eps: EpsSearch::Fixed(0.5),
                ..Default::default()
            },
        )
        .unwrap()
    };
    assert_eq!(SynthesisSettings::default().method, GammaMethod::Auto);
    let i = Controller::NoDelay;
    let (auto, direct) = (run(i, GammaMethod::Auto), run(i, GammaMethod::Direct));
    assert_eq!(auto.path, Some(GammaPath::Direct));
    assert_eq!(
        (auto.stats.solves, auto.stats.direct),
        (2, 1),
        "{:?}",
        auto.stats
    );
    assert_eq!(auto.gamma, direct.gamma);
    assert_eq!(auto.gain, direct.gain);
    let ii = Controller::ConstantDelay { h: 0.1 };
    let (auto, bis) = (run(ii, GammaMethod::Auto), run(ii, GammaMethod::Bisection));
    assert_eq!(auto.status, SynthesisStatus::Feasible, "{:?}", auto.stats);
    assert_eq!(auto.path, Some(GammaPath::Bisection));
    assert_eq!(auto.stats.direct, 0, "{:?}", auto.stats);
    assert_eq!(auto.stats.solves, bis.stats.solves);
    assert_eq!(auto.gamma, bis.gamma);
    assert_eq!(auto.gain, bis.gain);
}

#[test]
fn an_unstabilisable_plant_gets_no_gain_on_any_path() {
    // Unstable and B2 = 0: no state feedback stabilises it, whatever γ.
    let plant = common::unstabilisable_plant();
    for method in [
        GammaMethod::Bisection,
        GammaMethod::Direct,
        GammaMethod::Auto,
    ] {
        for controller in [
            Controller::NoDelay,
            Controller::ConstantDelay { h: 0.1 },
            Controller::IntervalDelay { h1: 0.0, h2: 0.1 },
        ] {
            let s = synthesise(
                &plant,
                controller,
                None,
                &SynthesisSettings {
                    method,
                    eps: EpsSearch::Fixed(0.5),
                    ..Default::default()
                },
            )
            .unwrap();
            assert_ne!(
                s.status,
                SynthesisStatus::Feasible,
                "{method:?} {controller:?}"
            );
            assert!(s.gain.is_none() && s.gamma.is_none() && s.path.is_none());
        }
    }
}

#[test]
fn the_direct_grid_gives_the_same_result_on_one_and_two_threads() {
    // Fridman's interval-delay example (see the crate docs), ε from a grid.
    let plant = common::fridman_plant();
    let run = |threads| {
        synthesise(
            &plant,
            Controller::IntervalDelay { h1: 0.0, h2: 0.3 },
            None,
            &SynthesisSettings {
                method: GammaMethod::Direct,
                threads,
                eps: EpsSearch::Grid {
                    values: vec![0.3, 0.7, 1.5, 3.0],
                    refine: 4,
                },
                ..Default::default()
            },
        )
        .unwrap()
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.status, SynthesisStatus::Feasible);
    assert_eq!(one.gamma, two.gamma);
    assert_eq!(one.gain, two.gain);
    assert_eq!(one.eps_trace, two.eps_trace);
    // Fridman's γ at ε = 0.7 is 1.06887; the searched ε can only do as well or better.
    assert!(
        one.gamma.unwrap() <= 1.06887 * (1.0 + 1e-3),
        "{:?}",
        one.gamma
    );
}

#[test]
fn a_gamma_hint_moves_the_trials_but_not_the_certified_gamma() {
    // Fridman's interval-delay example at ε = 0.7 (published γ ≈ 1.06887).
    let plant = common::fridman_plant();
    let controller = Controller::IntervalDelay { h1: 0.0, h2: 0.3 };
    let run = |gamma_hint| {
        synthesise(
            &plant,
            controller,
            None,
            &SynthesisSettings {
                method: GammaMethod::Bisection,
                eps: EpsSearch::Fixed(0.7),
                gamma_hint,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let plain = run(None);
    assert_eq!(plain.status, SynthesisStatus::Feasible);
    let g0 = plain.gamma.unwrap();
    assert!((g0 - 1.06887).abs() < 1e-3, "γ = {g0}");
    // g0 lies within rel_tol = 1e-5 above the optimum; hints at it and 2e-6 below it lie within
    // rel_tol of the optimum.
    for factor in [1.0 - 2e-6, 1.0, 1.0 + 1e-4, 0.5, 2.0] {
        let s = run(Some(g0 * factor));
        assert_eq!(s.status, SynthesisStatus::Feasible, "hint ×{factor}");
        let g = s.gamma.unwrap();
        // Both are certified and within rel_tol = 1e-5 of the optimum at this ε.
        assert!(
            (g - g0).abs() / g0 < 3e-5,
            "hint ×{factor}: γ = {g}, without a hint {g0}"
        );
        // A hint within rel_tol of the optimum ends the search in the bracket's two solves, or
        // three when the optimum lies below the bracket (its third trial steps 1e-3 down and the
        // tangent there closes the gap); one 10·rel_tol above costs no more than no hint.
        let most = match factor {
            f if (1.0 - 2e-6..=1.0).contains(&f) => 3.min(plain.stats.solves - 1),
            f if f == 1.0 + 1e-4 => plain.stats.solves,
            _ => usize::MAX,
        };
        assert!(
            s.stats.solves <= most,
            "hint ×{factor}: {} solves, without a hint {}",
            s.stats.solves,
            plain.stats.solves
        );
    }
}

#[test]
fn a_gamma_hint_does_not_make_an_unstabilisable_plant_feasible() {
    // The plant of `an_unstabilisable_plant_gets_no_gain_on_any_path`, with a hint at γ = 1.
    let plant = common::unstabilisable_plant();
    let s = synthesise(
        &plant,
        Controller::ConstantDelay { h: 0.1 },
        None,
        &SynthesisSettings {
            method: GammaMethod::Bisection,
            eps: EpsSearch::Fixed(0.5),
            gamma_hint: Some(1.0),
            ..Default::default()
        },
    )
    .unwrap();
    assert_ne!(s.status, SynthesisStatus::Feasible, "{:?}", s.evaluations);
    assert!(s.gain.is_none() && s.gamma.is_none() && s.path.is_none());
}

/// Fridman's interval-delay example on the bisection path with an ε grid and its refinement, on
/// `threads` threads.
fn fridman_grid(threads: usize) -> dpcs_lmi::synth::Synthesis {
    synthesise(
        &common::fridman_plant(),
        Controller::IntervalDelay { h1: 0.0, h2: 0.3 },
        None,
        &SynthesisSettings {
            method: GammaMethod::Bisection,
            threads,
            eps: EpsSearch::Grid {
                values: vec![0.3, 0.7, 1.5, 3.0],
                refine: 4,
            },
            ..Default::default()
        },
    )
    .unwrap()
}

#[test]
fn the_bisection_grid_gives_the_same_result_on_one_and_two_threads() {
    let (one, two) = (fridman_grid(1), fridman_grid(2));
    assert_eq!(one.status, SynthesisStatus::Feasible);
    assert_eq!(one.path, Some(GammaPath::Bisection));
    // Bit for bit: the concurrent trials reproduce the sequential search.
    assert_eq!(one.gamma, two.gamma);
    assert_eq!(one.eps, two.eps);
    assert_eq!(one.gain, two.gain);
    assert_eq!(one.eps_trace, two.eps_trace);
    assert_eq!(one.evaluations, two.evaluations);
    // Some trials did run beside an improving one (else this test would not test the threads).
    assert!(two.stats.discarded > 0, "{:?}", two.stats);
    // Fridman's γ at ε = 0.7 is 1.06887; the searched ε can only do as well or better.
    assert!(
        one.gamma.unwrap() <= 1.06887 * (1.0 + 1e-3),
        "{:?}",
        one.gamma
    );
    // The certified gain passes the independent frequency-domain check at the delay bound.
    let v = verify(
        &common::fridman_plant(),
        two.gain.as_ref().unwrap(),
        two.gamma.unwrap(),
        [0.0, 0.3],
        None,
        None,
        &VerifySettings::default(),
    );
    assert!(v.peak_below_gamma, "{v:?}");
}

#[test]
fn concurrent_trials_count_every_solve_once() {
    let (one, two) = (fridman_grid(1), fridman_grid(2));
    let (s1, s2) = (one.stats, two.stats);
    assert_eq!(s1.discarded, 0, "one thread discards nothing: {s1:?}");
    // Every solve of the sequential search is in its evaluations, once.
    assert_eq!(s1.solves, one.evaluations.len(), "{s1:?}");
    // With two threads: the sequential search's solves plus the discarded ones, no more, no
    // less; the evaluations are the sequential ones.
    assert_eq!(s2.solves, s1.solves + s2.discarded, "{s1:?} / {s2:?}");
    assert_eq!(s2.solves - s2.discarded, two.evaluations.len(), "{s2:?}");
    for s in [s1, s2] {
        assert_eq!(s.feasible + s.infeasible + s.unknown, s.solves, "{s:?}");
        assert_eq!(s.setups + s.updates, s.solves, "{s:?}");
        assert_eq!(s.direct, 0, "{s:?}");
    }
    assert!(s2.iterations > s1.iterations, "{s1:?} / {s2:?}");
    // The verdicts of the used solves are the sequential ones.
    let count = |e: &[dpcs_lmi::synth::Evaluation], v| e.iter().filter(|e| e.verdict == v).count();
    for v in [
        SynthesisStatus::Feasible,
        SynthesisStatus::Infeasible,
        SynthesisStatus::Unknown,
    ] {
        assert_eq!(
            count(&one.evaluations, v),
            count(&two.evaluations, v),
            "{v:?}"
        );
    }
    assert_eq!(
        count(&one.evaluations, SynthesisStatus::Feasible),
        s1.feasible
    );
}

#[test]
fn an_unstabilisable_plant_stays_infeasible_on_two_threads() {
    let plant = common::unstabilisable_plant();
    let run = |threads| {
        synthesise(
            &plant,
            Controller::ConstantDelay { h: 0.1 },
            None,
            &SynthesisSettings {
                method: GammaMethod::Bisection,
                threads,
                eps: EpsSearch::Grid {
                    values: vec![0.3, 1.0, 3.0],
                    refine: 2,
                },
                ..Default::default()
            },
        )
        .unwrap()
    };
    let (one, two) = (run(1), run(2));
    for s in [&one, &two] {
        assert_eq!(s.status, SynthesisStatus::Infeasible, "{:?}", s.evaluations);
        assert!(s.gain.is_none() && s.gamma.is_none() && s.eps.is_none() && s.path.is_none());
        // Every grid value was tried (no refinement without a certificate), none certified.
        assert_eq!(s.eps_trace, vec![(0.3, None), (1.0, None), (3.0, None)]);
        assert!(s
            .evaluations
            .iter()
            .all(|e| e.verdict == SynthesisStatus::Infeasible));
    }
    assert_eq!(one.evaluations, two.evaluations);
    assert_eq!(two.stats.solves, one.stats.solves);
}

/// The grid search's final refinement at its best ε reaches the γ a search at that ε alone
/// reaches, to the search's accuracy. (On this plant it held also while the final bisection
/// still took the last trial's tangent from another ε as a lower bound; the pantograph plant of
/// `design_controllers` is where that stopped III early, see the README.)
#[test]
fn the_grid_search_ends_at_the_optimum_of_its_best_eps() {
    let grid = fridman_grid(1);
    let eps = grid.eps.expect("an ε");
    let alone = synthesise(
        &common::fridman_plant(),
        Controller::IntervalDelay { h1: 0.0, h2: 0.3 },
        None,
        &SynthesisSettings {
            method: GammaMethod::Bisection,
            eps: EpsSearch::Fixed(eps),
            ..Default::default()
        },
    )
    .unwrap();
    let (g, a) = (grid.gamma.unwrap(), alone.gamma.unwrap());
    let tol = SynthesisSettings::default().rel_tol;
    assert!(
        (g - a).abs() <= 2.0 * tol * a,
        "grid γ {g} vs γ at ε = {eps} alone {a}"
    );
}
