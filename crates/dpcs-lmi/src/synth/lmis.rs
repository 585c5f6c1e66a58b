//! The synthesis LMIs of Controllers I (§B.2), II (§C.2) and III (§D.3, §D.4), built at a fixed
//! tuning scalar ε and either a fixed γ or γ² as a decision variable.
//!
//! Every vertex LMI is strict (margin), the positivity constraints are `⪰ δ I`, and the
//! control-force constraint and the reciprocally-convex coupling `[R̄ S̄12; * R̄] ⪰ 0` are
//! non-strict (they are active at the optimum, errata 4).
//!
//! The delay LMIs here use Jensen's inequality; [`super::wirtinger`] holds the Wirtinger-based
//! forms, selected by [`super::DelayBound`].

use super::plant::PolytopicPlant;
use super::DelayBound;
use crate::error::LmiError;
use crate::expr::{Expr, SymBlocks};
use crate::problem::{Problem, Variable};
use nalgebra::DMatrix;

/// Which delay structure the LMI certifies (delays in the LMI's time unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Structure {
    /// Controller I: no delay.
    NoDelay,
    /// Controller II: constant delay h.
    Constant { h: f64 },
    /// Controller III: τ(t) ∈ [h1, h2], non-differentiable; h1 = 0 uses the [0, h] form.
    Interval { h1: f64, h2: f64 },
}

/// How γ enters the LMI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum GammaSpec {
    /// A fixed value (feasibility or margin maximisation): blocks `−γ² I` (w) and `−I` (z).
    Fixed(f64),
    /// γ is a decision variable (direct minimisation), in the form where it enters linearly:
    /// blocks `−γ I` (w) and `−γ I` (z), every Lyapunov variable and Y scaled by γ
    /// (docs/control-estimation.md §B.2, "γ linear").
    Variable,
}

/// The blocks through which γ enters every synthesis LMI: the w and z diagonal blocks and the
/// corner of the force-bound LMI. For a fixed γ they are `−γ² I`, `−I` and `−1`; for γ as a
/// variable g, the congruence diag(√γ I_x, I_w/√γ, √γ I_z) with every variable scaled by γ
/// turns them into `−g I`, `−g I` and `−g`, so that γ itself is minimised: with γ² as the
/// variable Clarabel stalled far below the optimum (`NumericalError`) even on Controller I.
/// The positivity floors `⪰ δ I` then bind the γ-scaled variables (δ/γ on the others); the
/// certificate at a fixed γ is in the first form.
pub(super) enum GammaBlocks {
    /// γ fixed: its square.
    Fixed { gamma_sq: f64 },
    /// γ minimised: the variable g.
    Variable(Variable),
}

impl GammaBlocks {
    /// Declares g in `p` when `gamma` is [`GammaSpec::Variable`].
    pub fn new(p: &mut Problem, gamma: &GammaSpec) -> Self {
        match gamma {
            GammaSpec::Fixed(v) => Self::Fixed { gamma_sq: v * v },
            GammaSpec::Variable => Self::Variable(p.scalar("gamma")),
        }
    }

    /// The variable g, when γ is minimised (for [`Built::g`]).
    pub fn variable(&self) -> Option<Variable> {
        match self {
            Self::Fixed { .. } => None,
            Self::Variable(g) => Some(g.clone()),
        }
    }

    /// `−g I` of size `k`, or `−c I` for a fixed γ.
    fn minus(&self, k: usize, fixed: f64) -> Expr {
        match self {
            Self::Fixed { .. } => Expr::identity(k).scale(-fixed),
            Self::Variable(g) => {
                Expr::scalar_times(&g.expr(), &DMatrix::identity(k, k)).scale(-1.0)
            }
        }
    }

    /// The w block: `−γ² I` or `−g I`.
    pub fn w_block(&self, nw: usize) -> Expr {
        match self {
            Self::Fixed { gamma_sq } => self.minus(nw, *gamma_sq),
            Self::Variable(_) => self.minus(nw, 1.0),
        }
    }

    /// The z block: `−I` or `−g I`.
    pub fn z_block(&self, nz: usize) -> Expr {
        self.minus(nz, 1.0)
    }

    /// The corner of the force-bound LMI: `−1` or `−g`.
    fn force_corner(&self) -> Expr {
        self.minus(1, 1.0)
    }
}

/// The |u_i| ≤ u_max,i constraint with its ρ (LMI units).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ForceBound {
    pub u_max: Vec<f64>,
    pub rho: f64,
}

/// A built problem and the handles needed to read the gain.
pub(crate) struct Built {
    pub problem: Problem,
    /// X (symmetric for Controller I, full otherwise); K = Y X⁻¹.
    pub x: Variable,
    /// Y, absent when the gain is fixed (analysis of a given K).
    pub y: Option<Variable>,
    /// γ when it is a variable (the γ-linear form of [`GammaSpec::Variable`]).
    pub g: Option<Variable>,
}

/// What to build: the structure, how γ enters, ε, the force bound and the delay bound.
pub(crate) struct BuildSpec<'a> {
    pub structure: Structure,
    pub gamma: GammaSpec,
    pub eps: f64,
    pub bound: &'a Option<ForceBound>,
    pub delta_pos: f64,
    pub delay_bound: DelayBound,
    /// A fixed gain K (LMI units): `Y = K X` is then affine in X and the LMI certifies that K.
    pub gain: Option<&'a DMatrix<f64>>,
}

pub(super) fn c(m: &DMatrix<f64>) -> Expr {
    Expr::constant(m.clone())
}

/// `Y` as a variable (synthesis) or `K X` for a fixed gain (analysis).
pub(super) fn gain_expr(
    p: &mut Problem,
    x: &Expr,
    gain: Option<&DMatrix<f64>>,
    nu: usize,
    n: usize,
) -> (Option<Variable>, Expr) {
    match gain {
        Some(k) => (None, x.left_mul(k)),
        None => {
            let yv = p.full("Y", nu, n);
            let y = yv.expr();
            (Some(yv), y)
        }
    }
}

pub(super) fn force_constraints(
    p: &mut Problem,
    gam: &GammaBlocks,
    bound: &Option<ForceBound>,
    y: &Expr,
    lyap: &Expr,
    n: usize,
) -> Result<(), LmiError> {
    if let Some(b) = bound {
        for (i, umax) in b.u_max.iter().enumerate() {
            // [ −1  √ρ Y_i ; *  −u_max² P ] ⪯ 0   (energy-to-peak bound of input i; −g for
            // the γ-scaled variables of the direct form)
            let yi = y.left_mul(&DMatrix::from_fn(1, y.nrows(), |_, k| {
                if k == i {
                    1.0
                } else {
                    0.0
                }
            }));
            let mut blk = SymBlocks::new(&[1, n]);
            blk.set(0, 0, gam.force_corner());
            blk.set(0, 1, yi.scale(b.rho.sqrt()));
            blk.set(1, 1, lyap.scale(-umax * umax));
            p.negative_semidefinite(&format!("force bound u[{i}]"), &blk.build())?;
        }
    }
    Ok(())
}

pub(super) fn positive(
    p: &mut Problem,
    name: &str,
    v: &Variable,
    delta: f64,
) -> Result<(), LmiError> {
    let n = v.kind.shape().0;
    p.positive_semidefinite(name, &(v.expr() - Expr::identity(n).scale(delta)))
}

/// Builds the LMI problem of the requested structure.
pub(crate) fn build(plant: &PolytopicPlant, spec: &BuildSpec) -> Result<Built, LmiError> {
    if spec.delay_bound == DelayBound::Wirtinger && spec.structure != Structure::NoDelay {
        return super::wirtinger::build(plant, spec);
    }
    let BuildSpec {
        structure,
        gamma,
        eps,
        bound,
        delta_pos,
        gain,
        ..
    } = *spec;
    let n = plant.n_states();
    let nu = plant.n_inputs();
    let nw = plant.n_disturbances();
    let nz = plant.n_outputs();
    let b2 = plant.b2();
    let d11 = plant.d11();
    let d12 = plant.d12();
    let mut p = Problem::new();
    let gam = GammaBlocks::new(&mut p, &gamma);
    let g = gam.variable();

    match structure {
        Structure::NoDelay => {
            let xv = p.symmetric("X", n);
            let x = xv.expr();
            let (yv, y) = gain_expr(&mut p, &x, gain, nu, n);
            for j in 0..plant.n_vertices() {
                let (a, b1, c1) = (&plant.a()[j], &plant.b1()[j], &plant.c1()[j]);
                let mut s = SymBlocks::new(&[n, nw, nz]);
                s.set(0, 0, (x.left_mul(a) + y.left_mul(b2)).he());
                s.set(0, 1, c(b1));
                s.set(
                    0,
                    2,
                    x.right_mul(&c1.transpose()) + y.t().right_mul(&d12.transpose()),
                );
                s.set(1, 1, gam.w_block(nw));
                s.set(1, 2, c(&d11.transpose()));
                s.set(2, 2, gam.z_block(nz));
                p.negative_definite(&format!("H-inf vertex {j}"), &s.build())?;
            }
            positive(&mut p, "X > 0", &xv, delta_pos)?;
            force_constraints(&mut p, &gam, bound, &y, &x, n)?;
            Ok(Built {
                problem: p,
                x: xv,
                y: yv,
                g,
            })
        }
        Structure::Constant { h } => {
            let xv = p.full("X", n, n);
            let pv = p.symmetric("P", n);
            let qv = p.symmetric("Q", n);
            let rv = p.symmetric("R", n);
            let (x, pb, qb, rb) = (xv.expr(), pv.expr(), qv.expr(), rv.expr());
            let (yv, y) = gain_expr(&mut p, &x, gain, nu, n);
            let b2y = y.left_mul(b2);
            for j in 0..plant.n_vertices() {
                let (a, b1, c1) = (&plant.a()[j], &plant.b1()[j], &plant.c1()[j]);
                // blocks (x, ẋ, x(t−h), w, z)
                let mut s = SymBlocks::new(&[n, n, n, nw, nz]);
                s.set(0, 0, x.left_mul(a).he() + &qb - &rb);
                s.set(0, 1, &pb - &x + x.t().right_mul(&a.transpose()).scale(eps));
                s.set(0, 2, &b2y + &rb);
                s.set(0, 3, c(b1));
                s.set(0, 4, x.t().right_mul(&c1.transpose()));
                s.set(1, 1, x.he().scale(-eps) + rb.scale(h * h));
                s.set(1, 2, b2y.scale(eps));
                s.set(1, 3, c(b1).scale(eps));
                s.set(2, 2, -(&qb + &rb));
                s.set(2, 4, y.t().right_mul(&d12.transpose()));
                s.set(3, 3, gam.w_block(nw));
                s.set(3, 4, c(&d11.transpose()));
                s.set(4, 4, gam.z_block(nz));
                p.negative_definite(&format!("delay vertex {j}"), &s.build())?;
            }
            positive(&mut p, "P > 0", &pv, delta_pos)?;
            positive(&mut p, "Q > 0", &qv, delta_pos)?;
            positive(&mut p, "R > 0", &rv, delta_pos)?;
            force_constraints(&mut p, &gam, bound, &y, &pb, n)?;
            Ok(Built {
                problem: p,
                x: xv,
                y: yv,
                g,
            })
        }
        Structure::Interval { h1: 0.0, h2 } => {
            // Fridman's [0, h] form (§D.4), blocks (x, ẋ, x(t−h), x(t−τ), w, z).
            let h = h2;
            let xv = p.full("X", n, n);
            let pv = p.symmetric("P", n);
            let sv = p.symmetric("S", n);
            let rv = p.symmetric("R", n);
            let s12v = p.full("S12", n, n);
            let (x, pb, sb, rb, s12) = (xv.expr(), pv.expr(), sv.expr(), rv.expr(), s12v.expr());
            let (yv, y) = gain_expr(&mut p, &x, gain, nu, n);
            let b2y = y.left_mul(b2);
            for j in 0..plant.n_vertices() {
                let (a, b1, c1) = (&plant.a()[j], &plant.b1()[j], &plant.c1()[j]);
                let mut s = SymBlocks::new(&[n, n, n, n, nw, nz]);
                s.set(0, 0, x.left_mul(a).he() + &sb - &rb);
                s.set(0, 1, &pb - &x + x.t().right_mul(&a.transpose()).scale(eps));
                s.set(0, 2, s12.clone());
                s.set(0, 3, &b2y + &rb - &s12);
                s.set(0, 4, c(b1));
                s.set(0, 5, x.t().right_mul(&c1.transpose()));
                s.set(1, 1, x.he().scale(-eps) + rb.scale(h * h));
                s.set(1, 3, b2y.scale(eps));
                s.set(1, 4, c(b1).scale(eps));
                s.set(2, 2, -(&sb + &rb));
                s.set(2, 3, &rb - &s12.t());
                s.set(3, 3, rb.scale(-2.0) + s12.he());
                s.set(3, 5, y.t().right_mul(&d12.transpose()));
                s.set(4, 4, gam.w_block(nw));
                s.set(4, 5, c(&d11.transpose()));
                s.set(5, 5, gam.z_block(nz));
                p.negative_definite(&format!("interval-delay vertex {j}"), &s.build())?;
            }
            let mut rc = SymBlocks::new(&[n, n]);
            rc.set(0, 0, rb.clone());
            rc.set(0, 1, s12.clone());
            rc.set(1, 1, rb.clone());
            p.positive_semidefinite("[R S12; * R] >= 0", &rc.build())?;
            positive(&mut p, "P > 0", &pv, delta_pos)?;
            positive(&mut p, "S > 0", &sv, delta_pos)?;
            positive(&mut p, "R > 0", &rv, delta_pos)?;
            force_constraints(&mut p, &gam, bound, &y, &pb, n)?;
            Ok(Built {
                problem: p,
                x: xv,
                y: yv,
                g,
            })
        }
        Structure::Interval { h1, h2 } => {
            // §D.3, blocks (x, ẋ, x(t−h1), x(t−τ), x(t−h2), w, z).
            let h12 = h2 - h1;
            let xv = p.full("X", n, n);
            let pv = p.symmetric("P", n);
            let s0v = p.symmetric("S0", n);
            let s1v = p.symmetric("S1", n);
            let r0v = p.symmetric("R0", n);
            let r1v = p.symmetric("R1", n);
            let s12v = p.full("S12", n, n);
            let (x, pb, s0, s1, r0, r1, s12) = (
                xv.expr(),
                pv.expr(),
                s0v.expr(),
                s1v.expr(),
                r0v.expr(),
                r1v.expr(),
                s12v.expr(),
            );
            let (yv, y) = gain_expr(&mut p, &x, gain, nu, n);
            let b2y = y.left_mul(b2);
            for j in 0..plant.n_vertices() {
                let (a, b1, c1) = (&plant.a()[j], &plant.b1()[j], &plant.c1()[j]);
                let mut s = SymBlocks::new(&[n, n, n, n, n, nw, nz]);
                s.set(0, 0, x.left_mul(a).he() + &s0 - &r0);
                s.set(0, 1, &pb - &x + x.t().right_mul(&a.transpose()).scale(eps));
                s.set(0, 2, r0.clone());
                s.set(0, 3, b2y.clone());
                s.set(0, 5, c(b1));
                s.set(0, 6, x.t().right_mul(&c1.transpose()));
                s.set(
                    1,
                    1,
                    x.he().scale(-eps) + r0.scale(h1 * h1) + r1.scale(h12 * h12),
                );
                s.set(1, 3, b2y.scale(eps));
                s.set(1, 5, c(b1).scale(eps));
                s.set(2, 2, &s1 - &s0 - &r0 - &r1);
                s.set(2, 3, &r1 - &s12);
                s.set(2, 4, s12.clone());
                s.set(3, 3, r1.scale(-2.0) + s12.he());
                s.set(3, 4, &r1 - &s12);
                s.set(3, 6, y.t().right_mul(&d12.transpose()));
                s.set(4, 4, -(&s1 + &r1));
                s.set(5, 5, gam.w_block(nw));
                s.set(5, 6, c(&d11.transpose()));
                s.set(6, 6, gam.z_block(nz));
                p.negative_definite(&format!("interval-delay vertex {j}"), &s.build())?;
            }
            let mut rc = SymBlocks::new(&[n, n]);
            rc.set(0, 0, r1.clone());
            rc.set(0, 1, s12.clone());
            rc.set(1, 1, r1.clone());
            p.positive_semidefinite("[R1 S12; * R1] >= 0", &rc.build())?;
            for (name, v) in [
                ("P > 0", &pv),
                ("S0 > 0", &s0v),
                ("S1 > 0", &s1v),
                ("R0 > 0", &r0v),
                ("R1 > 0", &r1v),
            ] {
                positive(&mut p, name, v, delta_pos)?;
            }
            force_constraints(&mut p, &gam, bound, &y, &pb, n)?;
            Ok(Built {
                problem: p,
                x: xv,
                y: yv,
                g,
            })
        }
    }
}
