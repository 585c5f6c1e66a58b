//! Time-varying collector parameters (`SimConfig::collector_variation`) against independent
//! references: the run with the parameters built into the model, a dense second implementation
//! of the HHT step for a free pantograph, the exact discrete energy balance of Newmark average
//! acceleration, and the analytic response of a one-stage pantograph whose parameters switch.

use dpcs_core::analysis::passage::train_on_catenary;
use dpcs_core::catenary::single_wire::SingleWire;
use dpcs_core::catenary::CatenaryParams;
use dpcs_core::model::collector::{CollectorBox, CollectorParams, CollectorSchedule};
use dpcs_core::pantograph::{AeroUplift, PantographParams, Stage};
use dpcs_core::{
    step, ActiveSetSolver, BuildError, ConfigError, InitialCondition, Integrator, Model,
    PantographSetup, SimConfig, State, StepError, Workspace,
};
use nalgebra::{Matrix3, Vector3};

const EXAMPLE_II: CollectorParams = CollectorParams {
    mass: 5.80,
    damping: 9.81,
    stiffness: 10368.02,
};
const EXAMPLE_III: CollectorParams = CollectorParams {
    mass: 6.25,
    damping: 10.27,
    stiffness: 9898.33,
};

/// Contact forces of both pantographs over a 0.6 s double-pantograph run at 300 km/h.
fn double_run(cfg: &SimConfig) -> Vec<[f64; 2]> {
    let model = Model::build(cfg).unwrap();
    let mut state = State::new(&model);
    let mut ws = Workspace::new(&model);
    let mut out = vec![[state.contacts[0].force, state.contacts[1].force]];
    while state.step < model.n_steps() {
        step(&model, &mut state, &mut ws, &[5.0, -5.0]).unwrap();
        out.push([state.contacts[0].force, state.contacts[1].force]);
    }
    out
}

fn passage_config(p: &PantographParams) -> SimConfig {
    let mut params = CatenaryParams::wuhan_guangzhou();
    params.n_spans = 10;
    let cat = params.build().unwrap();
    let (mut cfg, _) = train_on_catenary(&cat, p, &[0.0, 150.0], 2, 300.0).unwrap();
    cfg.duration = 0.6;
    cfg
}

#[test]
fn a_constant_variation_reproduces_the_preset_built_in() {
    let nominal = PantographParams::sss400plus();
    // Reference: example II on the leading, example III on the trailing pantograph, built in.
    let mut reference = passage_config(&nominal);
    reference.pantographs[0].params = EXAMPLE_II.apply_to(&nominal);
    reference.pantographs[1].params = EXAMPLE_III.apply_to(&nominal);
    let expected = double_run(&reference);
    let n_steps = (reference.duration / reference.dt).round() as usize;
    for solver in [ActiveSetSolver::LowRank, ActiveSetSolver::Refactor] {
        // The nominal model with the same collectors as a "variation": a sequence on one
        // pantograph, a degenerate uniform box on the other.
        let mut varied = passage_config(&nominal);
        varied.solver = solver;
        varied.collector_variation = vec![
            Some(CollectorSchedule::Sequence {
                values: vec![EXAMPLE_II; n_steps + 1],
            }),
            Some(CollectorSchedule::Uniform {
                bounds: CollectorBox::point(EXAMPLE_III),
                seed: 1,
            }),
        ];
        let got = double_run(&varied);
        assert_eq!(got.len(), expected.len());
        let scale = expected
            .iter()
            .flatten()
            .fold(0.0f64, |m, f| m.max(f.abs()));
        let worst = got
            .iter()
            .zip(&expected)
            .flat_map(|(a, b)| [(a[0] - b[0]).abs(), (a[1] - b[1]).abs()])
            .fold(0.0f64, f64::max);
        println!("{solver:?}: max |ΔF| = {worst:.3e} N of {scale:.1} N");
        assert!(worst < 1e-7 * scale, "{solver:?}: {worst} N");
    }
    // And the variation is not a no-op: the nominal run differs by far more.
    let nominal_run = double_run(&passage_config(&nominal));
    let diff = nominal_run
        .iter()
        .zip(&expected)
        .map(|(a, b)| (a[1] - b[1]).abs())
        .fold(0.0f64, f64::max);
    assert!(diff > 0.1, "nominal vs example run differ by only {diff} N");
}

fn wire() -> dpcs_core::catenary::CatenaryMesh {
    SingleWire {
        length: 60.0,
        n_elements: 120,
        ei: 195.0,
        tension: 20e3,
        density: 1.35,
    }
    .build()
    .unwrap()
}

/// A three-stage chain on a stiff roof spring, without lift: it hangs below the wire.
fn hanging_chain() -> PantographParams {
    PantographParams {
        name: "hanging".into(),
        stages: vec![
            Stage {
                mass: 6.0,
                stiffness: 10_000.0,
                damping: 10.0,
            },
            Stage {
                mass: 6.0,
                stiffness: 14_100.0,
                damping: 2.0,
            },
            Stage {
                mass: 5.8,
                stiffness: 5_000.0,
                damping: 70.0,
            },
        ],
        static_lift: 0.0,
        aero: AeroUplift::NONE,
        aero_stage: 1,
    }
}

/// A standing (speed 0) model of `p` under the single wire, undeformed start.
fn standing(p: PantographParams, schedule: CollectorSchedule, integrator: Integrator) -> Model {
    let mut cfg = SimConfig::new(
        wire(),
        vec![PantographSetup {
            params: p,
            x0: 30.0,
        }],
        0.0,
        0.5,
    );
    cfg.initial = InitialCondition::Undeformed;
    cfg.integrator = integrator;
    cfg.collector_variation = vec![Some(schedule)];
    Model::build(&cfg).unwrap()
}

/// The pantograph displaced by `q0` (per stage), at rest, with the constant actuator force
/// `u` [N] already acting (state and consistent acceleration).
fn hanging_state(model: &Model, q0: &[f64], u: f64) -> State {
    let mut q = model.initial_displacement().to_vec();
    for (k, v) in q0.iter().enumerate() {
        q[model.pantograph_dof(0, k)] = *v;
    }
    let n = model.n_dof();
    let mut s = State::with_displacement(model, &q, &vec![0.0; n]).unwrap();
    let last = q0.len() - 1;
    let m_last = model.config().pantographs[0].params.stages[last].mass;
    let m_last = if last == 0 {
        s.collector[0].mass
    } else {
        m_last
    };
    s.qdd[model.pantograph_dof(0, last)] += u / m_last;
    s.actuator[0] = u;
    s
}

/// Chain matrices (head first) with collector `c` and the other stages of `p`.
fn chain(p: &PantographParams, c: CollectorParams) -> (Matrix3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let m = [c.mass, p.stages[1].mass, p.stages[2].mass];
    let k = [c.stiffness, p.stages[1].stiffness, p.stages[2].stiffness];
    let cd = [c.damping, p.stages[1].damping, p.stages[2].damping];
    let band = |v: [f64; 3]| {
        Matrix3::new(
            v[0],
            -v[0],
            0.0,
            -v[0],
            v[0] + v[1],
            -v[1],
            0.0,
            -v[1],
            v[1] + v[2],
        )
    };
    (Matrix3::from_diagonal(&Vector3::from(m)), band(cd), band(k))
}

#[test]
fn a_free_pantograph_with_redrawn_collector_matches_a_dense_hht_step() {
    let p = hanging_chain();
    // A wide box (±20 %) so that the variation matters.
    let schedule = CollectorSchedule::Uniform {
        bounds: CollectorBox::relative(&p, 0.2).unwrap(),
        seed: 11,
    };
    let alpha = -0.05;
    let model = standing(p.clone(), schedule.clone(), Integrator::Hht { alpha });
    let u = -100.0;
    let q0 = [-0.025, -0.018, -0.02];
    let mut state = hanging_state(&model, &q0, u);
    let mut ws = Workspace::new(&model);

    // Independent dense HHT-α on the 3-DOF chain.
    let dt = model.dt();
    let beta = (1.0 - alpha) * (1.0 - alpha) / 4.0;
    let gamma = 0.5 - alpha;
    let w = 1.0 + alpha;
    let force = Vector3::new(0.0, 0.0, u);
    let mut th = schedule.at(0).unwrap();
    let (m0, c0, k0) = chain(&p, th);
    let mut x = Vector3::from(q0);
    let mut v = Vector3::zeros();
    let mut a = m0.try_inverse().unwrap() * (force - c0 * v - k0 * x);
    let mut worst: f64 = 0.0;
    let mut scale: f64 = 0.0;
    for k in 1..=400u64 {
        step(&model, &mut state, &mut ws, &[u]).unwrap();
        let th1 = schedule.at(k).unwrap();
        let (_, cn, kn) = chain(&p, th);
        let (m1, c1, k1) = chain(&p, th1);
        // Predictors of the Newmark relations q_{n+1} = x + dt v + dt²((½−β) a + β a_{n+1}),
        // v_{n+1} = v + dt((1−γ) a + γ a_{n+1}), written in q_{n+1}.
        let xp = x + v * dt + a * (dt * dt * (0.5 - beta));
        let vp = v + a * (dt * (1.0 - gamma));
        // a_{n+1} = (q − xp)/(β dt²), v_{n+1} = vp + γ dt a_{n+1}.
        let ia = 1.0 / (beta * dt * dt);
        let iv = gamma / (beta * dt);
        let lhs = m1 * ia + (c1 * iv + k1) * w;
        let rhs = m1 * (xp * ia) + (c1 * (xp * iv - vp) * w) + (cn * v + kn * x) * alpha + force;
        let x1 = lhs.try_inverse().unwrap() * rhs;
        let a1 = (x1 - xp) * ia;
        v = vp + a1 * (gamma * dt);
        a = a1;
        x = x1;
        th = th1;
        for s in 0..3 {
            let got = state.stage_displacement(&model, 0, s);
            worst = worst.max((got - x[s]).abs());
            scale = scale.max(x[s].abs());
        }
        assert!(state.contacts[0].force == 0.0, "the chain touched the wire");
        assert_eq!(state.collector[0], th1);
    }
    println!("max |Δq| = {worst:.3e} m of {scale:.3e} m");
    assert!(worst < 1e-10 * scale, "{worst}");
}

#[test]
fn newmark_energy_balance_holds_with_varying_stiffness_and_damping() {
    let p = hanging_chain();
    let mut bounds = CollectorBox::relative(&p, 0.3).unwrap();
    bounds.mass = [6.0, 6.0];
    let schedule = CollectorSchedule::Uniform { bounds, seed: 5 };
    let model = standing(p.clone(), schedule, Integrator::Newmark);
    let u = -100.0;
    let mut state = hanging_state(&model, &[-0.03, -0.015, -0.02], u);
    let mut ws = Workspace::new(&model);
    let dofs: Vec<usize> = (0..3).map(|s| model.pantograph_dof(0, s)).collect();
    let take = |x: &[f64]| Vector3::new(x[dofs[0]], x[dofs[1]], x[dofs[2]]);
    let force = Vector3::new(0.0, 0.0, u);
    let energy = |s: &State| {
        let (m, _, k) = chain(&p, s.collector[0]);
        let (q, v) = (take(&s.q), take(&s.qd));
        0.5 * v.dot(&(m * v)) + 0.5 * q.dot(&(k * q))
    };
    let e0 = energy(&state);
    // E_{n+1} − E_n = ½Δqᵀ(F_n + F_{n+1}) − ½Δqᵀ(C_n v_n + C_{n+1} v_{n+1})
    //                 + ½ (k1_{n+1} − k1_n)(dᵀq_n)(dᵀq_{n+1})   (exact for average acceleration).
    let mut predicted = e0;
    let mut parametric = 0.0;
    for _ in 0..2000 {
        let (q0, v0, th0) = (take(&state.q), take(&state.qd), state.collector[0]);
        step(&model, &mut state, &mut ws, &[u]).unwrap();
        let (q1, v1, th1) = (take(&state.q), take(&state.qd), state.collector[0]);
        let (_, c0, _) = chain(&p, th0);
        let (_, c1, _) = chain(&p, th1);
        let dq = q1 - q0;
        let work = 0.5 * dq.dot(&(force * 2.0)) - 0.5 * dq.dot(&(c0 * v0 + c1 * v1));
        let par = 0.5 * (th1.stiffness - th0.stiffness) * (q0[0] - q0[1]) * (q1[0] - q1[1]);
        predicted += work + par;
        parametric += par.abs();
        assert!(state.contacts[0].force == 0.0);
    }
    let e = energy(&state);
    println!("E0 {e0:.6e} J, E {e:.6e} J, predicted {predicted:.6e} J, Σ|parametric work| {parametric:.3e} J");
    assert!(parametric > 1e-3 * e0, "the variation did no work");
    assert!((e - predicted).abs() < 1e-9 * e0, "{e} vs {predicted}");
}

#[test]
fn a_one_stage_pantograph_follows_the_analytic_response_when_its_parameters_switch() {
    let p = PantographParams {
        name: "one stage".into(),
        stages: vec![Stage {
            mass: 6.0,
            stiffness: 10_000.0,
            damping: 0.0,
        }],
        static_lift: 0.0,
        aero: AeroUplift::NONE,
        aero_stage: 0,
    };
    let before = CollectorParams::of(&p).unwrap();
    let after = CollectorParams {
        mass: 5.5,
        damping: 0.0,
        stiffness: 13_000.0,
    };
    let dt = 1e-4;
    let n_steps = 4000usize;
    let switch = 1500usize; // steps >= switch use `after`
    let values: Vec<_> = (0..=n_steps)
        .map(|k| if k < switch { before } else { after })
        .collect();
    let mut cfg = SimConfig::new(
        wire(),
        vec![PantographSetup {
            params: p,
            x0: 30.0,
        }],
        0.0,
        n_steps as f64 * dt,
    );
    cfg.dt = dt;
    cfg.initial = InitialCondition::Undeformed;
    cfg.integrator = Integrator::Newmark;
    cfg.collector_variation = vec![Some(CollectorSchedule::Sequence { values })];
    let model = Model::build(&cfg).unwrap();
    let u = -200.0;
    let q0 = -0.025;
    let mut state = hanging_state(&model, &[q0], u);
    let mut ws = Workspace::new(&model);

    // m ÿ = −k y + u, piecewise; average acceleration averages the two sides of the switch over
    // its step, i.e. switches at the step's midpoint.
    let ts = (switch as f64 - 0.5) * dt;
    let (w1, e1) = (
        (before.stiffness / before.mass).sqrt(),
        u / before.stiffness,
    );
    let (w2, e2) = ((after.stiffness / after.mass).sqrt(), u / after.stiffness);
    let ys = e1 + (q0 - e1) * (w1 * ts).cos();
    let vs = -(q0 - e1) * w1 * (w1 * ts).sin();
    let exact = |t: f64| {
        if t <= ts {
            e1 + (q0 - e1) * (w1 * t).cos()
        } else {
            let s = t - ts;
            e2 + (ys - e2) * (w2 * s).cos() + vs / w2 * (w2 * s).sin()
        }
    };
    let mut worst: f64 = 0.0;
    let mut amp: f64 = 0.0;
    for k in 1..=n_steps {
        step(&model, &mut state, &mut ws, &[u]).unwrap();
        let t = k as f64 * dt;
        let y = state.stage_displacement(&model, 0, 0);
        worst = worst.max((y - exact(t)).abs());
        amp = amp.max((exact(t) - if t <= ts { e1 } else { e2 }).abs());
        assert!(state.contacts[0].force == 0.0);
    }
    // Error budget: the trapezoidal rule's period error (ω dt)²/12 per radian over the run, and
    // an O(dt²) error from the switch (half the acceleration jump times dt²), doubled.
    let t_end = n_steps as f64 * dt;
    let wmax = w1.max(w2);
    let jump =
        ((after.stiffness * ys - u) / after.mass - (before.stiffness * ys - u) / before.mass).abs();
    let budget = 2.0 * (amp * wmax * t_end * (wmax * dt).powi(2) / 12.0 + 0.5 * jump * dt * dt);
    println!("max |y − y_exact| = {worst:.3e} m, budget {budget:.3e} m, amplitude {amp:.3e} m");
    assert!(worst < budget, "{worst} > {budget}");
    // The switch matters: the unswitched response is far off by the end.
    let unswitched = e1 + (q0 - e1) * (w1 * t_end).cos();
    assert!((state.stage_displacement(&model, 0, 0) - unswitched).abs() > 100.0 * budget);
}

fn base_config(n: usize) -> SimConfig {
    let p = PantographParams::sss400plus();
    let pantos = (0..n)
        .map(|i| PantographSetup {
            params: p.clone(),
            x0: 10.0 + 5.0 * i as f64,
        })
        .collect();
    SimConfig::new(wire(), pantos, 100.0, 0.2)
}

fn field_of(e: BuildError) -> String {
    match e {
        BuildError::Config(
            ConfigError::OutOfRange { field, .. } | ConfigError::Invalid { field, .. },
        ) => field,
        other => panic!("expected an input error, got {other}"),
    }
}

#[test]
fn bad_collector_variations_are_typed_errors_naming_the_field() {
    let p = PantographParams::sss400plus();
    let good = CollectorSchedule::Uniform {
        bounds: CollectorBox::relative(&p, 0.05).unwrap(),
        seed: 1,
    };
    // One entry for two pantographs.
    let mut cfg = base_config(2);
    cfg.collector_variation = vec![Some(good.clone())];
    assert_eq!(
        field_of(Model::build(&cfg).unwrap_err()),
        "collector_variation"
    );
    // NaN bound, non-positive mass, inverted bounds.
    for (edit, field) in [
        (
            (|b: &mut CollectorBox| b.stiffness[0] = f64::NAN) as fn(&mut CollectorBox),
            "collector_variation[1].bounds.stiffness[0]",
        ),
        (
            |b: &mut CollectorBox| b.mass[0] = -1.0,
            "collector_variation[1].bounds.mass[0]",
        ),
        (
            |b: &mut CollectorBox| b.damping = [12.0, 8.0],
            "collector_variation[1].bounds.damping[1]",
        ),
    ] {
        let mut b = CollectorBox::relative(&p, 0.05).unwrap();
        edit(&mut b);
        cfg.collector_variation = vec![
            None,
            Some(CollectorSchedule::Uniform { bounds: b, seed: 2 }),
        ];
        let e = Model::build(&cfg).unwrap_err();
        assert!(
            matches!(e, BuildError::Config(ConfigError::OutOfRange { .. })),
            "{e}"
        );
        assert_eq!(field_of(e), field);
    }
    // A sequence shorter than the run, and one with an infinite entry.
    let c = CollectorParams::of(&p).unwrap();
    let n = 200;
    cfg.collector_variation = vec![
        Some(CollectorSchedule::Sequence { values: vec![c; n] }),
        None,
    ];
    assert_eq!(
        field_of(Model::build(&cfg).unwrap_err()),
        "collector_variation[0].values"
    );
    let mut values = vec![c; n + 1];
    values[17].stiffness = f64::INFINITY;
    cfg.collector_variation = vec![Some(CollectorSchedule::Sequence { values }), None];
    assert_eq!(
        field_of(Model::build(&cfg).unwrap_err()),
        "collector_variation[0].values[17].stiffness"
    );
    // Stepping past the end of a sequence stops with an error saying where.
    cfg.collector_variation = vec![
        Some(CollectorSchedule::Sequence {
            values: vec![c; n + 1],
        }),
        None,
    ];
    let model = Model::build(&cfg).unwrap();
    let mut state = State::new(&model);
    let mut ws = Workspace::new(&model);
    for _ in 0..n {
        step(&model, &mut state, &mut ws, &[0.0, 0.0]).unwrap();
    }
    let e = step(&model, &mut state, &mut ws, &[0.0, 0.0]).unwrap_err();
    assert_eq!(
        e,
        StepError::CollectorScheduleEnded {
            pantograph: 0,
            step: n as u64 + 1
        }
    );
    assert_eq!(state.step, n as u64);
}

#[test]
fn a_collector_variation_round_trips_through_json() {
    let p = PantographParams::sss400plus();
    let mut cfg = base_config(1);
    cfg.collector_variation = vec![Some(CollectorSchedule::Uniform {
        bounds: CollectorBox::relative(&p, 0.05).unwrap(),
        seed: 9,
    })];
    let text = serde_json::to_string(&cfg).unwrap();
    let back: SimConfig = serde_json::from_str(&text).unwrap();
    assert_eq!(back, cfg);
    // A config written without the field still reads (no variation).
    let plain = serde_json::to_string(&base_config(1)).unwrap();
    assert!(!plain.contains("collector_variation"));
    let back: SimConfig = serde_json::from_str(&plain).unwrap();
    assert!(back.collector_variation.is_empty());
}
