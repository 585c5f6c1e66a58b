//! Closed-loop checks on a short FEM double-pantograph passage (10 spans, 2 analysed).

use dpcs::cases::{run_passage, CollectorRedraw, Passage, PassageControl};
use dpcs::closed_loop::LoopSettings;
use dpcs::core::actuator::DelayModel;
use dpcs::core::catenary::{Catenary, CatenaryParams};
use dpcs::core::collector::{CollectorBox, CollectorParams};
use dpcs::core::pantograph::PantographParams;
use dpcs::design::{ControlOrientedModel, DesignSettings, Designer};
use dpcs::lmi::synth::Controller;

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
            DelayModel::Interval {
                min: 0.0,
                max: 0.03,
            },
        ),
        (5.0, DelayModel::Constant { tau: 0.03 }),
    ] {
        let ctl = PassageControl {
            gain: i.gain,
            controller: i.controller,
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
        controller: Controller::NoDelay,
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

/// Case-2 and case-3 style conditions on the short passage: II beats I under a fixed 30 ms delay,
/// III beats I under a random 0–30 ms delay, on both pantographs.
#[test]
#[ignore = "slow: the LMI syntheses of II and III take 40–400 s on the shared 2-core machine; the paper example shows the same comparison on the full line"]
fn delay_aware_controllers_beat_controller_i() {
    let cat = short_catenary();
    let com = ControlOrientedModel::from_catenary(&cat, 2, 0.05).unwrap();
    let k_mean = com.k_mean;
    let mut d = Designer::new(
        PantographParams::sss400plus(),
        com,
        DesignSettings::default(),
    )
    .unwrap();
    let i = d.design(Controller::NoDelay, None).unwrap();
    let ii = d
        .design(Controller::ConstantDelay { h: 0.03 }, None)
        .unwrap();
    let iii = d
        .design(Controller::IntervalDelay { h1: 0.0, h2: 0.03 }, None)
        .unwrap();
    for (delay, proposed) in [
        (DelayModel::Constant { tau: 0.03 }, &ii),
        (
            DelayModel::Interval {
                min: 0.0,
                max: 0.03,
            },
            &iii,
        ),
    ] {
        let run = |des: &dpcs::design::Design| {
            let ctl = PassageControl {
                gain: des.gain,
                controller: des.controller,
                settings: LoopSettings {
                    delay,
                    model_stiffness: k_mean,
                    ..Default::default()
                },
            };
            run_passage(&cat, &passage(360.0, Some(ctl))).unwrap()
        };
        let (a, b) = (run(&i), run(proposed));
        for p in 0..2 {
            assert!(
                b.force[p].std < a.force[p].std,
                "{delay:?} pantograph {p}: {} vs I {}",
                b.force[p].std,
                a.force[p].std
            );
        }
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
        controller: i.controller,
        settings: LoopSettings {
            delay: DelayModel::Interval {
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
