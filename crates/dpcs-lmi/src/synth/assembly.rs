//! The pieces every synthesis LMI is assembled from, Jensen ([`super::lmis`]) and Wirtinger
//! ([`super::wirtinger`]) alike: what to build ([`BuildSpec`]: the delay structure, how γ
//! enters, ε, the force bound), the γ blocks, the gain `Y` or `K X`, the positivity and
//! force-bound constraints, and the vertex entries of the descriptor identity that every
//! delayed form shares ([`Descriptor`]).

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

impl Built {
    /// The built problem `problem` with the handles of X, Y and g.
    pub fn new(problem: Problem, x: Variable, y: Option<Variable>, g: Option<Variable>) -> Self {
        Self { problem, x, y, g }
    }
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

/// A constant matrix as an expression.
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

/// The force-bound LMIs `[−1  √ρ Y_i; *  −u_max,i² Lyap] ⪯ 0`, one per bounded input.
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

/// `V ⪰ δ I` for the square variable `v`.
pub(super) fn positive(
    p: &mut Problem,
    name: &str,
    v: &Variable,
    delta: f64,
) -> Result<(), LmiError> {
    let n = v.kind.shape().0;
    p.positive_semidefinite(name, &(v.expr() - Expr::identity(n).scale(delta)))
}

/// Block indices of a delay LMI's vertex matrix that the descriptor identity and the H∞
/// performance fill: `x`, `ẋ`, the delayed state `x(t−τ)` the input acts through, `w`, `z`.
#[derive(Debug, Clone, Copy)]
struct DescriptorBlocks {
    x: usize,
    d: usize,
    t: usize,
    w: usize,
    z: usize,
}

/// The entries every delayed form (Controllers II and III, Jensen and Wirtinger alike) shares at
/// a vertex: the descriptor identity `0 = 2[x'P2' + ẋ'εP2'](A x + B2 K x(t−τ) + B1 w − ẋ)` of
/// §C.2 after the congruence with `X = P2⁻¹`, and the H∞ performance blocks of w and z. Each
/// form sets its own entries between these calls, in the order the block matrix is assembled.
pub(super) struct Descriptor<'a> {
    blocks: DescriptorBlocks,
    x: &'a Expr,
    /// `Y`: the gain variable, or `K X` for a fixed gain.
    pub y: Expr,
    /// `B2 Y`.
    pub b2y: Expr,
    eps: f64,
    gam: &'a GammaBlocks,
    plant: &'a PolytopicPlant,
}

impl<'a> Descriptor<'a> {
    /// The shared entries of `plant`'s delayed LMI with `X = x`, laid in the blocks
    /// `[x, ẋ, x(t−τ), w, z]`; declares `Y` in `p` now ([`gain_expr`]) and returns its variable.
    pub fn new(
        p: &mut Problem,
        spec: &BuildSpec,
        plant: &'a PolytopicPlant,
        gam: &'a GammaBlocks,
        x: &'a Expr,
        [bx, bd, bt, bw, bz]: [usize; 5],
    ) -> (Option<Variable>, Self) {
        let (yv, y) = gain_expr(p, x, spec.gain, plant.n_inputs(), plant.n_states());
        let b2y = y.left_mul(plant.b2());
        let blocks = DescriptorBlocks {
            x: bx,
            d: bd,
            t: bt,
            w: bw,
            z: bz,
        };
        let desc = Self {
            blocks,
            x,
            y,
            b2y,
            eps: spec.eps,
            gam,
            plant,
        };
        (yv, desc)
    }

    /// At vertex `j`: `(x, x) = He(A X) + q [− r]` and `(x, ẋ) = [P] − X + ε X'A'`.
    pub fn head(&self, s: &mut SymBlocks, j: usize, q: &Expr, r: Option<&Expr>, p: Option<&Expr>) {
        let (b, a) = (self.blocks, &self.plant.a()[j]);
        let xx = self.x.left_mul(a).he() + q;
        s.set(b.x, b.x, if let Some(r) = r { xx - r } else { xx });
        let xd = if let Some(p) = p { p - self.x } else { -self.x };
        s.set(
            b.x,
            b.d,
            xd + self.x.t().right_mul(&a.transpose()).scale(self.eps),
        );
    }

    /// At vertex `j`: `(x, w) = B1`, `(x, z) = X'C1'`, `(ẋ, ẋ) = −ε He(X) + Σ weights`,
    /// `(ẋ, t) = ε B2 Y` and `(ẋ, w) = ε B1`.
    pub fn middle(&self, s: &mut SymBlocks, j: usize, weights: &[Expr]) {
        let (b, b1, c1) = (self.blocks, &self.plant.b1()[j], &self.plant.c1()[j]);
        s.set(b.x, b.w, c(b1));
        s.set(b.x, b.z, self.x.t().right_mul(&c1.transpose()));
        let dd = weights
            .iter()
            .fold(self.x.he().scale(-self.eps), |acc, w| acc + w);
        s.set(b.d, b.d, dd);
        s.set(b.d, b.t, self.b2y.scale(self.eps));
        s.set(b.d, b.w, c(b1).scale(self.eps));
    }

    /// `(t, z) = Y'D12'`.
    pub fn delayed_output(&self, s: &mut SymBlocks) {
        let b = self.blocks;
        s.set(
            b.t,
            b.z,
            self.y.t().right_mul(&self.plant.d12().transpose()),
        );
    }

    /// `(w, w)`, `(w, z) = D11'` and `(z, z)`: the H∞ performance.
    pub fn performance(&self, s: &mut SymBlocks) {
        let (b, plant) = (self.blocks, self.plant);
        s.set(b.w, b.w, self.gam.w_block(plant.n_disturbances()));
        s.set(b.w, b.z, c(&plant.d11().transpose()));
        s.set(b.z, b.z, self.gam.z_block(plant.n_outputs()));
    }
}
