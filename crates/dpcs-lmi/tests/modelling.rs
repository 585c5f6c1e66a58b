//! The modelling layer against problems with known optima.

use dpcs_lmi::{Expr, LmiError, Margin, Problem, Sense, SolveSettings, SolveStatus, SymBlocks};
use nalgebra::{dmatrix, DMatrix};

/// Solves A'P + PA + Q = 0 through the Kronecker form (independent of the LMI code).
fn lyapunov_reference(a: &DMatrix<f64>, q: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let i = DMatrix::<f64>::identity(n, n);
    // vec(A'P) = (I ⊗ A') vec P, vec(PA) = (A' ⊗ I) vec P
    let m = i.kronecker(&a.transpose()) + a.transpose().kronecker(&i);
    let rhs = -DMatrix::from_column_slice(n * n, 1, q.as_slice());
    let p = m.lu().solve(&rhs).expect("A Hurwitz");
    DMatrix::from_column_slice(n, n, p.as_slice())
}

#[test]
fn lyapunov_trace_minimisation_hits_the_lyapunov_solution() {
    // min tr P s.t. A'P + PA + Q ⪯ 0: any feasible P dominates the Lyapunov solution P*
    // (A Hurwitz), so the optimum is P* itself.
    let a = dmatrix![-1.0, 2.0, 0.0; -0.5, -1.5, 1.0; 0.3, 0.0, -2.0];
    let q = dmatrix![2.0, 0.5, 0.0; 0.5, 1.0, 0.2; 0.0, 0.2, 3.0];
    let reference = lyapunov_reference(&a, &q);

    let mut p = Problem::new();
    let pv = p.symmetric("P", 3);
    let lyap = pv.expr().left_mul(&a.transpose()).he() + Expr::constant(q.clone());
    p.negative_semidefinite("lyapunov", &lyap).unwrap();
    p.minimise(&pv.expr().trace()).unwrap();
    let sol = p
        .solve(Margin::Fixed(0.0), &SolveSettings::default())
        .unwrap();
    assert_eq!(sol.status, SolveStatus::Solved);
    let point = sol.point.unwrap();
    let pstar = point.value(&pv).unwrap();
    let err = (&pstar - &reference).amax();
    assert!(err < 1e-6, "P error {err:e}\n{pstar}\n{reference}");
    assert!((sol.stats.objective - reference.trace()).abs() < 1e-6);
    // The constraint is active: its largest eigenvalue is ≈ 0.
    let checks = p.check_lmis(&point).unwrap();
    assert!(
        checks[0].max_eig.abs() < 1e-6 && checks[0].holds(1e-6),
        "{checks:?}"
    );
}

#[test]
fn block_lmi_with_scalar_variable_gives_the_schur_bound() {
    // min g s.t. [[-I, b], [b', -g]] ⪯ 0  ⇔  g ≥ b'b (Schur complement): optimum |b|².
    let bvec = dmatrix![1.0; -2.0; 0.5];
    let mut p = Problem::new();
    let g = p.scalar("g");
    let mut blocks = SymBlocks::new(&[3, 1]);
    blocks.set(0, 0, -Expr::identity(3));
    blocks.set(0, 1, Expr::constant(bvec.clone()));
    blocks.set(1, 1, -g.expr());
    p.negative_semidefinite("schur", &blocks.build()).unwrap();
    p.scalar_constraint(
        "g <= 100",
        &(g.expr() - Expr::scalar(100.0)),
        Sense::LessEqual,
    )
    .unwrap();
    p.minimise(&g.expr()).unwrap();
    let sol = p
        .solve(Margin::Fixed(0.0), &SolveSettings::default())
        .unwrap();
    let gv = sol.point.unwrap().scalar(&g).unwrap();
    assert!((gv - bvec.norm_squared()).abs() < 1e-7, "g = {gv}");
}

#[test]
fn margin_maximisation_reports_the_distance_to_infeasibility() {
    // max t s.t. diag(x - 1, 3 - x) ⪰ t I  ⇒ x = 2, t = 1 (cap 10 inactive).
    let mut p = Problem::new();
    let x = p.scalar("x");
    let m = Expr::scalar_times(&x.expr(), &dmatrix![1.0, 0.0; 0.0, -1.0])
        + Expr::constant(dmatrix![-1.0, 0.0; 0.0, 3.0]);
    p.positive_definite("box", &m).unwrap();
    let sol = p
        .solve(Margin::Maximise { cap: 10.0 }, &SolveSettings::default())
        .unwrap();
    assert_eq!(sol.status, SolveStatus::Solved);
    assert!((sol.margin.unwrap() - 1.0).abs() < 1e-7);
    assert!((sol.point.unwrap().scalar(&x).unwrap() - 2.0).abs() < 1e-6);
}

#[test]
fn infeasible_problem_returns_a_status_and_no_point() {
    let mut p = Problem::new();
    let x = p.symmetric("X", 2);
    p.positive_semidefinite("X >= I", &(x.expr() - Expr::identity(2)))
        .unwrap();
    p.negative_semidefinite("X <= -I", &(x.expr() + Expr::identity(2)))
        .unwrap();
    p.minimise(&x.expr().trace()).unwrap();
    let sol = p
        .solve(Margin::Fixed(0.0), &SolveSettings::default())
        .unwrap();
    assert!(sol.status.is_infeasible(), "{:?}", sol.status);
    assert!(sol.point.is_none());
}

#[test]
fn shape_errors_surface_as_typed_errors() {
    let mut p = Problem::new();
    let x = p.symmetric("X", 2);
    let bad = x.expr().left_mul(&DMatrix::identity(3, 3));
    let err = p.negative_semidefinite("mis-sized", &bad).unwrap_err();
    assert!(
        matches!(err, LmiError::Shape { ref context, .. } if context == "mis-sized"),
        "{err}"
    );
    let mut other = Problem::new();
    let y = other.symmetric("Y", 2);
    let err = p.negative_semidefinite("foreign", &y.expr()).unwrap_err();
    assert!(matches!(err, LmiError::ForeignVariable { .. }), "{err}");
    let nan = Expr::constant(dmatrix![f64::NAN]);
    let err = p.negative_semidefinite("nan", &nan).unwrap_err();
    assert!(matches!(err, LmiError::NonFinite { .. }), "{err}");
}

#[test]
fn json_export_contains_the_exact_conic_data() {
    let mut p = Problem::new();
    let x = p.symmetric("X", 2);
    p.positive_semidefinite("X >= I", &(x.expr() - Expr::identity(2)))
        .unwrap();
    p.minimise(&x.expr().trace()).unwrap();
    let conic = p.compile(Margin::Fixed(0.0)).unwrap();
    let v: serde_json::Value = serde_json::from_str(&conic.to_json()).unwrap();
    assert_eq!(v["n"], 3);
    assert_eq!(v["m"], 3);
    assert_eq!(v["cones"][0]["kind"], "psd_triangle");
    // b = svec(−F0) with F = −(X − I): b = svec(−I) … sign: s = svec(X − I) = b − A x ⇒ b = svec(−I).
    let b: Vec<f64> = serde_json::from_value(v["b"].clone()).unwrap();
    assert_eq!(b, vec![-1.0, 0.0, -1.0]);
    let q: Vec<f64> = serde_json::from_value(v["q"].clone()).unwrap();
    assert_eq!(q, vec![1.0, 0.0, 1.0]);
}
