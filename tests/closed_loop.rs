//! Closed-loop checks on a short FEM double-pantograph passage (10 spans, 2 analysed).

use dpcs::core::catenary::{Catenary, CatenaryParams};
use dpcs::core::control::actuator::DelayModel;
use dpcs::core::control::closed_loop::LoopSettings;
use dpcs::core::control::oriented_model::ControlOrientedModel;
use dpcs::core::model::collector::{CollectorBox, CollectorParams};
use dpcs::core::pantograph::PantographParams;
use dpcs::design::{gain_design, DesignSettings, Designer};
use dpcs::lmi::synth::Controller;
use dpcs::run::cases::{run_passage, CollectorRedraw, Passage, PassageControl, SEED_OFFSETS_M};

fn short_catenary() -> Catenary {
    let mut p = CatenaryParams::wuhan_guangzhou();
    p.n_spans = 10;
    p.build().unwrap()
}

fn passage(speed_kmh: f64, control: Option<PassageControl>) -> Passage {
    Passage {
        speed_kmh,
        plant: PantographParams::sss400plus(),
        nominal: PantographParams::sss400plus(),
        analysed_spans: 2,
        offsets_m: SEED_OFFSETS_M.to_vec(),
        control,
        collector_redraw: None,
    }
}

#[test]
fn force_stays_bounded_and_the_mean_stays_under_control() {
    let cat = short_catenary();
    let com = ControlOrientedModel::from_catenary(&cat, 2, 0.05).unwrap();
    // The polytope comes from the FEM: a stitched 50 m span at ~30 kN is a few kN/m (errata 6).
    assert!(
        com.k_sampled[0] > 1500.0 && com.k_sampled[1] < 8000.0,
        "{:?}",
        com.k_sampled
    );
    assert!(
        com.fit.rms_rel_residual < 0.05,
        "fit residual {}",
        com.fit.rms_rel_residual
    );
    let mut d = Designer::new(
        PantographParams::sss400plus(),
        com.clone(),
        DesignSettings::default(),
    )
    .unwrap();
    let i = d.design(Controller::NoDelay, None).unwrap();
    let passive = run_passage(&cat, &passage(300.0, None)).unwrap();
    // A tiny force bound makes saturation certain: the bound must still hold.
    for (u_max, delay) in [
        (
            100.0,
            DelayModel::Networked {
                min: 0.0,
                max: 0.03,
            },
        ),
        (5.0, DelayModel::Constant { tau: 0.03 }),
    ] {
        let ctl = PassageControl {
            gain: i.gain,
            design: gain_design(i.controller),
            settings: LoopSettings {
                delay,
                u_max,
                model_stiffness: com.k_mean,
                ..Default::default()
            },
        };
        let o = run_passage(&cat, &passage(300.0, Some(ctl))).unwrap();
        for p in 0..2 {
            assert!(
                o.u_max_abs[p] <= u_max && o.u_applied_max_abs[p] <= u_max + 1e-12,
                "{:?}",
                o.u_applied_max_abs
            );
            assert!(o.u_max_abs[p] > 0.0);
            let shift = (o.force[p].mean - passive.force[p].mean).abs() / passive.force[p].mean;
            assert!(
                shift < 0.02,
                "pantograph {p}: mean moved {:.2} %",
                100.0 * shift
            );
        }
        if u_max == 5.0 {
            assert!(
                o.u_max_abs.iter().all(|&u| (u - 5.0).abs() < 1e-12),
                "saturation expected"
            );
        }
    }
}

#[test]
fn zero_gain_loop_reproduces_the_passive_run() {
    let cat = short_catenary();
    let passive = run_passage(&cat, &passage(300.0, None)).unwrap();
    let ctl = PassageControl {
        gain: [0.0; 7],
        design: gain_design(Controller::NoDelay),
        settings: LoopSettings {
            delay: DelayModel::None,
            ..Default::default()
        },
    };
    let o = run_passage(&cat, &passage(300.0, Some(ctl))).unwrap();
    assert_eq!(o.force, passive.force);
    // The estimator ran and tracked the FEM pantograph: RMSE of the head displacement below 1 mm.
    for e in &o.estimation {
        assert!(e.n > 100 && e.rmse()[0] < 1e-3, "{:?}", e.rmse());
    }
}

/// Designs for the delay comparisons, CI-sized: the descriptor ε is fixed (3·√3, where the
/// earlier default grid 0.1–3 settled for this plant), so each delay-aware synthesis is one γ
/// bisection.
fn fixed_eps_designer(cat: &Catenary) -> (Designer, f64) {
    let com = ControlOrientedModel::from_catenary(cat, 2, 0.05).unwrap();
    let k_mean = com.k_mean;
    let settings = DesignSettings {
        eps_grid: vec![3.0 * 3f64.sqrt()],
        eps_refine: 0,
        ..DesignSettings::default()
    };
    (
        Designer::new(PantographParams::sss400plus(), com, settings).unwrap(),
        k_mean,
    )
}

/// SD reduction [%] against the passive run of both pantographs at 360 km/h under `delay`, for
/// I and for `proposed`, and the proposed loop's |u|max (the three passages on three threads).
fn reduction_i_vs(
    cat: &Catenary,
    k_mean: f64,
    i: &dpcs::design::Design,
    proposed: &dpcs::design::Design,
    delay: DelayModel,
) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let run = |des: Option<&dpcs::design::Design>| {
        let ctl = des.map(|des| PassageControl {
            gain: des.gain,
            design: gain_design(des.controller),
            settings: LoopSettings {
                delay,
                model_stiffness: k_mean,
                ..Default::default()
            },
        });
        run_passage(cat, &passage(360.0, ctl)).unwrap()
    };
    let (passive, a, b) = std::thread::scope(|s| {
        let passive = s.spawn(|| run(None));
        let a = s.spawn(|| run(Some(i)));
        (
            passive.join().unwrap(),
            a.join().unwrap(),
            run(Some(proposed)),
        )
    });
    let reduction = |o: &dpcs::run::cases::PassageOutcome| {
        [0, 1].map(|p| 100.0 * (1.0 - o.force[p].std / passive.force[p].std))
    };
    (
        reduction(&a),
        reduction(&b),
        [b.u_max_abs[0], b.u_max_abs[1]],
    )
}

/// Case-2 style condition on the short passage: II (designed for 30 ms) beats I (designed for no
/// delay) under a fixed 30 ms delay on both pantographs, within |u| ≤ 100 N, by the measured
/// reduction (±0.5 points for other machines' round-off). (I's sampled loop on the COM is
/// unstable beyond ≈ 13 ms of delay: `examples/weight_study.rs`.)
#[test]
fn controller_ii_beats_controller_i_under_a_fixed_30_ms_delay() {
    let cat = short_catenary();
    let (mut d, k_mean) = fixed_eps_designer(&cat);
    let i = d.design(Controller::NoDelay, None).unwrap();
    let ii = d
        .design(Controller::ConstantDelay { h: 0.03 }, None)
        .unwrap();
    let (ri, rii, u) = reduction_i_vs(&cat, k_mean, &i, &ii, DelayModel::Constant { tau: 0.03 });
    println!("SD reduction I {ri:?}, II {rii:?} %, |u|max {u:?} N");
    for p in 0..2 {
        assert!(rii[p] > ri[p], "pantograph {p}: II {rii:?} vs I {ri:?}");
        assert!(u[p] <= 100.0, "{u:?}");
    }
    assert_close(rii, MEASURED_II);
}

/// Case-3 style condition on the short passage: III (designed for [0, 30] ms) beats I under the
/// seed's random 0–30 ms delay — time-varying, redrawn at every control step — on both
/// pantographs, by the measured reduction.
#[test]
fn controller_iii_beats_controller_i_under_a_random_0_30_ms_delay() {
    let cat = short_catenary();
    let (mut d, k_mean) = fixed_eps_designer(&cat);
    let i = d.design(Controller::NoDelay, None).unwrap();
    let iii = d
        .design(Controller::IntervalDelay { h1: 0.0, h2: 0.03 }, None)
        .unwrap();
    let delay = DelayModel::TimeVarying {
        min: 0.0,
        max: 0.03,
    };
    let (ri, riii, u) = reduction_i_vs(&cat, k_mean, &i, &iii, delay);
    println!("SD reduction I {ri:?}, III {riii:?} %, |u|max {u:?} N");
    for p in 0..2 {
        assert!(riii[p] > ri[p], "pantograph {p}: III {riii:?} vs I {ri:?}");
        assert!(u[p] <= 100.0, "{u:?}");
    }
    assert_close(riii, MEASURED_III);
}

/// Measured SD reductions [%] LP/TP of the two tests above.
const MEASURED_II: [f64; 2] = [14.32, 15.76];
const MEASURED_III: [f64; 2] = [10.38, 17.19];

fn assert_close(got: [f64; 2], measured: [f64; 2]) {
    for p in 0..2 {
        assert!(
            (got[p] - measured[p]).abs() < 0.5,
            "pantograph {p}: SD reduction {got:?} %, measured {measured:?} %"
        );
    }
}

/// The seed's uncertainty example I (collectors redrawn in a ±5 % box at every step) on the short
/// passage: a degenerate box at the nominal collector reproduces the nominal run, the real box
/// changes it, and under Controller I with a random 0–40 ms delay |u| ≤ u_max and the mean force
/// stays within 2 % of the passive run with the same draws.
#[test]
fn redrawn_collectors_reach_the_plant_and_keep_the_loop_bounded() {
    let cat = short_catenary();
    let nominal = PantographParams::sss400plus();
    let passive = run_passage(&cat, &passage(300.0, None)).unwrap();
    let with = |redraw: CollectorRedraw, control: Option<PassageControl>| {
        let mut p = passage(300.0, control);
        p.collector_redraw = Some(redraw);
        run_passage(&cat, &p).unwrap()
    };
    let point = CollectorRedraw {
        bounds: CollectorBox::point(CollectorParams::of(&nominal).unwrap()),
        seed: 1,
    };
    let same = with(point, None);
    for p in 0..2 {
        let d = (same.force[p].std - passive.force[p].std).abs();
        assert!(
            d < 1e-9 * passive.force[p].std,
            "pantograph {p}: σ moved {d} N"
        );
    }
    let box5 = CollectorRedraw::relative(&nominal, 0.05, 7).unwrap();
    let varied = with(box5, None);
    assert!(
        (0..2).any(|p| (varied.force[p].std - passive.force[p].std).abs() > 1e-3),
        "redraws left σ unchanged: {:?} vs {:?}",
        varied.force,
        passive.force
    );
    let com = ControlOrientedModel::from_catenary(&cat, 2, 0.05).unwrap();
    let mut d = Designer::new(nominal.clone(), com.clone(), DesignSettings::default()).unwrap();
    let i = d.design(Controller::NoDelay, None).unwrap();
    let ctl = PassageControl {
        gain: i.gain,
        design: gain_design(i.controller),
        settings: LoopSettings {
            delay: DelayModel::Networked {
                min: 0.0,
                max: 0.04,
            },
            model_stiffness: com.k_mean,
            ..Default::default()
        },
    };
    let o = with(box5, Some(ctl));
    for p in 0..2 {
        assert!(o.u_applied_max_abs[p] <= 100.0 + 1e-12 && o.u_max_abs[p] > 0.0);
        let shift = (o.force[p].mean - varied.force[p].mean).abs() / varied.force[p].mean;
        assert!(
            shift < 0.02,
            "pantograph {p}: mean moved {:.2} %",
            100.0 * shift
        );
    }
}

/// The cases' statistics are the core's EN 50318 metrics: a passive passage through
/// `run_passage` and the same train through `train_on_catenary` + `simulate` +
/// `passage_metrics` give the same mean, σ, max, min and loss of contact, bit for bit.
#[test]
fn passage_statistics_are_the_en50318_metrics_of_the_same_run() {
    use dpcs::core::analysis::passage::{passage_metrics, train_on_catenary};
    let cat = short_catenary();
    let p = passage(320.0, None);
    let o = run_passage(&cat, &p).unwrap();
    let (cfg, plan) =
        train_on_catenary(&cat, &p.plant, &p.offsets_m, p.analysed_spans, p.speed_kmh).unwrap();
    let model = dpcs::core::Model::build(&cfg).unwrap();
    let result = dpcs::core::step::simulation::simulate(&model).unwrap();
    let metrics = passage_metrics(&model, &plan, &result).unwrap();
    assert_eq!(o.force.len(), 2);
    for (f, m) in o.force.iter().zip(&metrics) {
        assert_eq!(
            [f.mean, f.std, f.max, f.min, f.loss_pct],
            [m.mean, m.std, m.max, m.min, m.loss_pct]
        );
        // The quartiles sit inside the range and around the mean of a near-symmetric force.
        assert!(f.min < f.q1 && f.q1 < f.median && f.median < f.q3 && f.q3 < f.max);
        assert!((f.median - f.mean).abs() < f.std, "{f:?}");
    }
}
