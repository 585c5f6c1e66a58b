//! The synthesis LMIs of Controllers I (§B.2), II (§C.2) and III (§D.3, §D.4), built at a fixed
//! tuning scalar ε and either a fixed γ or γ² as a decision variable.
//!
//! Every vertex LMI is strict (margin), the positivity constraints are `⪰ δ I`, and the
//! control-force constraint and the reciprocally-convex coupling `[R̄ S̄12; * R̄] ⪰ 0` are
//! non-strict (they are active at the optimum, errata 4).
//!
//! The delay LMIs here use Jensen's inequality; [`super::wirtinger`] holds the Wirtinger-based
//! forms, selected by [`super::DelayBound`].

use super::assembly::{
    c, force_constraints, gain_expr, positive, BuildSpec, Built, Descriptor, GammaBlocks, Structure,
};
use super::plant::PolytopicPlant;
use super::DelayBound;
use crate::error::LmiError;
use crate::expr::SymBlocks;
use crate::problem::Problem;

/// Builds the LMI problem of the requested structure.
pub(crate) fn build(plant: &PolytopicPlant, spec: &BuildSpec) -> Result<Built, LmiError> {
    if spec.delay_bound == DelayBound::Wirtinger && spec.structure != Structure::NoDelay {
        return super::wirtinger::build(plant, spec);
    }
    let BuildSpec {
        structure,
        gamma,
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
            Ok(Built::new(p, xv, yv, g))
        }
        Structure::Constant { h } => {
            let xv = p.full("X", n, n);
            let pv = p.symmetric("P", n);
            let qv = p.symmetric("Q", n);
            let rv = p.symmetric("R", n);
            let (x, pb, qb, rb) = (xv.expr(), pv.expr(), qv.expr(), rv.expr());
            // blocks (x, ẋ, x(t−h), w, z)
            let (yv, desc) = Descriptor::new(&mut p, spec, plant, &gam, &x, [0, 1, 2, 3, 4]);
            for j in 0..plant.n_vertices() {
                let mut s = SymBlocks::new(&[n, n, n, nw, nz]);
                desc.head(&mut s, j, &qb, Some(&rb), Some(&pb));
                s.set(0, 2, &desc.b2y + &rb);
                desc.middle(&mut s, j, &[rb.scale(h * h)]);
                s.set(2, 2, -(&qb + &rb));
                desc.delayed_output(&mut s);
                desc.performance(&mut s);
                p.negative_definite(&format!("delay vertex {j}"), &s.build())?;
            }
            positive(&mut p, "P > 0", &pv, delta_pos)?;
            positive(&mut p, "Q > 0", &qv, delta_pos)?;
            positive(&mut p, "R > 0", &rv, delta_pos)?;
            force_constraints(&mut p, &gam, bound, &desc.y, &pb, n)?;
            Ok(Built::new(p, xv, yv, g))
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
            let (yv, desc) = Descriptor::new(&mut p, spec, plant, &gam, &x, [0, 1, 3, 4, 5]);
            for j in 0..plant.n_vertices() {
                let mut s = SymBlocks::new(&[n, n, n, n, nw, nz]);
                desc.head(&mut s, j, &sb, Some(&rb), Some(&pb));
                s.set(0, 2, s12.clone());
                s.set(0, 3, &desc.b2y + &rb - &s12);
                desc.middle(&mut s, j, &[rb.scale(h * h)]);
                s.set(2, 2, -(&sb + &rb));
                s.set(2, 3, &rb - &s12.t());
                s.set(3, 3, rb.scale(-2.0) + s12.he());
                desc.delayed_output(&mut s);
                desc.performance(&mut s);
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
            force_constraints(&mut p, &gam, bound, &desc.y, &pb, n)?;
            Ok(Built::new(p, xv, yv, g))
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
            let (yv, desc) = Descriptor::new(&mut p, spec, plant, &gam, &x, [0, 1, 3, 5, 6]);
            for j in 0..plant.n_vertices() {
                let mut s = SymBlocks::new(&[n, n, n, n, n, nw, nz]);
                desc.head(&mut s, j, &s0, Some(&r0), Some(&pb));
                s.set(0, 2, r0.clone());
                s.set(0, 3, desc.b2y.clone());
                let weights = [r0.scale(h1 * h1), r1.scale(h12 * h12)];
                desc.middle(&mut s, j, &weights);
                s.set(2, 2, &s1 - &s0 - &r0 - &r1);
                s.set(2, 3, &r1 - &s12);
                s.set(2, 4, s12.clone());
                s.set(3, 3, r1.scale(-2.0) + s12.he());
                s.set(3, 4, &r1 - &s12);
                desc.delayed_output(&mut s);
                s.set(4, 4, -(&s1 + &r1));
                desc.performance(&mut s);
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
            force_constraints(&mut p, &gam, bound, &desc.y, &pb, n)?;
            Ok(Built::new(p, xv, yv, g))
        }
    }
}
