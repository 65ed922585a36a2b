//! The differential solvers on built chains: convergence, limits, priorities, null space.

use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Real, Rng, Vec3};
use sinew::model::{FrameId, JointKind, JointLimit, Model, ModelBuilder};
use sinew::solver::{Differential, Problem, Secondary, SolveOptions, Solver, Status, StepRule};
use sinew::task::goal::{Goal, Target};

/// A serial chain of `n` revolute joints with alternating axes, random bone lengths.
fn chain(n: usize, seed: u64, limited: bool) -> Model {
    let mut rng = Rng::new(seed);
    let mut b = ModelBuilder::new("chain");
    let mut parent: Option<String> = None;
    for i in 0..n {
        let axis = match i % 3 {
            0 => Vec3::z_axis(),
            1 => Vec3::y_axis(),
            _ => Vec3::x_axis(),
        };
        let len = if i == 0 { 0.0 } else { rng.range(0.1, 0.4) };
        let name = format!("j{i}");
        let limit = if limited {
            JointLimit::Range {
                lower: -2.0,
                upper: 2.0,
            }
        } else {
            JointLimit::None
        };
        b.joint_with_limit(
            &name,
            parent.as_deref(),
            JointKind::Revolute { axis },
            Iso3::translation(0.0, len, 0.0),
            limit,
        );
        parent = Some(name);
    }
    b.frame("tip", parent.as_deref(), Iso3::translation(0.0, 0.2, 0.0));
    b.frame("base", None, Iso3::identity());
    b.finish().unwrap()
}

/// The problem of reaching `goals` from the chain's `base` frame.
fn from_base(m: &Model, goals: Vec<Goal>, opts: SolveOptions) -> Problem {
    Problem::new(m, m.frame("base").unwrap(), goals, opts).unwrap()
}

/// Where frame `f` is at `q` (forward kinematics into `ws`).
fn position_at(m: &Model, ws: &mut Workspace, q: &[Real], f: FrameId) -> Vec3 {
    forward_kinematics(m, q, ws).unwrap();
    ws.frame_position(m, f).unwrap()
}

fn all_rules() -> Vec<StepRule> {
    StepRule::NAMES
        .iter()
        .map(|n| StepRule::from_name(n).unwrap())
        .collect()
}

#[test]
fn every_rule_reaches_random_targets() {
    for rule in all_rules() {
        let mut ok = 0;
        let trials = 60;
        let mut iters = 0;
        for t in 0..trials {
            let m = chain(7, t, true);
            let mut ws = Workspace::new(&m);
            let tip = m.frame("tip").unwrap();
            let target = position_at(&m, &mut ws, &m.random(1000 + t), tip);
            let slow = matches!(rule, StepRule::Transpose | StepRule::GradientDescent { .. });
            let opts = SolveOptions {
                max_iterations: if slow { 2000 } else { 200 },
                stall_window: 50,
                ..Default::default()
            };
            let p = from_base(&m, vec![Goal::new(tip, Target::Position(target))], opts);
            let mut q = m.neutral();
            let mut solver = Differential::new(rule);
            let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
            assert!(
                m.within_limits(&q, 1e-9).unwrap(),
                "{}: limits",
                rule.name()
            );
            assert!(q.iter().all(|x| x.is_finite()));
            if r.status == Status::Converged {
                ok += 1;
                iters += r.iterations;
                assert!(r.position_error <= 1e-4);
            }
        }
        let rate = ok as f64 / trials as f64;
        eprintln!(
            "{}: {:.0}% converged, mean iterations {:.1}",
            rule.name(),
            rate * 100.0,
            iters as f64 / ok.max(1) as f64
        );
        // The transpose and gradient methods are known to crawl; they get a lower bar.
        let bar = if matches!(rule, StepRule::Transpose | StepRule::GradientDescent { .. }) {
            0.5
        } else {
            0.9
        };
        assert!(rate >= bar, "{} converged on only {rate}", rule.name());
    }
}

#[test]
fn pose_goal_with_lm() {
    let m = chain(7, 3, false);
    let mut ws = Workspace::new(&m);
    let tip = m.frame("tip").unwrap();
    let mut rng = Rng::new(1);
    let mut conv = 0;
    for t in 0..50 {
        let gq = m.random_with(&mut rng);
        forward_kinematics(&m, &gq, &mut ws).unwrap();
        let x = ws.frame_pose(&m, tip).unwrap();
        let p = from_base(
            &m,
            vec![Goal::new(tip, Target::Pose(x))],
            SolveOptions {
                max_iterations: 300,
                ..Default::default()
            },
        );
        let mut q = m.neutral();
        let r = Differential::lm().solve(&m, &p, &mut ws, &mut q).unwrap();
        if r.status == Status::Converged {
            conv += 1;
        }
        eprintln!(
            "{t}: {:?} {} {:.2e} {:.2e}",
            r.status, r.iterations, r.position_error, r.orientation_error
        );
    }
    assert!(conv >= 40, "{conv}/50");
}

#[test]
fn unreachable_target_is_reported_with_closest_pose() {
    let m = chain(5, 2, false);
    let tip = m.frame("tip").unwrap();
    let target = Vec3::new(10.0, 3.0, 0.0);
    let p = from_base(
        &m,
        vec![Goal::new(tip, Target::Position(target))],
        SolveOptions::default(),
    );
    for rule in all_rules() {
        let mut ws = Workspace::new(&m);
        let mut q = m.neutral();
        let r = Differential::new(rule)
            .solve(&m, &p, &mut ws, &mut q)
            .unwrap();
        assert_eq!(r.status, Status::Unreachable, "{}", rule.name());
        forward_kinematics(&m, &q, &mut ws).unwrap();
        let reach = p.reach(0).unwrap();
        let dist = (ws.frame_position(&m, tip).unwrap() - target).norm();
        // Closest possible distance is |target| - reach; the solver must get near it.
        if !matches!(
            rule,
            StepRule::Transpose
                | StepRule::GradientDescent { .. }
                | StepRule::Pseudoinverse { .. }
                | StepRule::GaussNewton
        ) {
            let slack = if matches!(rule, StepRule::Sdls { .. }) {
                5e-2
            } else {
                1e-2
            };
            assert!(
                dist < target.norm() - reach + slack,
                "{}: {dist} vs {}",
                rule.name(),
                target.norm() - reach
            );
        }
        assert!(q.iter().all(|x| x.is_finite()));
    }
}

#[test]
fn singular_stretched_arm_gives_no_nan() {
    let m = chain(6, 5, false);
    let tip = m.frame("tip").unwrap();
    let mut ws = Workspace::new(&m);
    let q0 = m.neutral(); // straight along y: singular
    let p_tip = position_at(&m, &mut ws, &q0, tip);
    // Target just past the stretched tip, along the singular direction.
    let target = p_tip * 1.0001;
    let p = from_base(
        &m,
        vec![Goal::new(tip, Target::Position(target))],
        SolveOptions::default(),
    );
    for rule in [
        StepRule::from_name("dls").unwrap(),
        StepRule::from_name("sdls").unwrap(),
        StepRule::from_name("lm").unwrap(),
    ] {
        let mut q = q0.clone();
        let mut s = Differential::new(rule);
        s.max_step = 10.0;
        let r = s.solve(&m, &p, &mut ws, &mut q).unwrap();
        assert!(q.iter().all(|x| x.is_finite()));
        let change = q.iter().map(|x| x.abs()).fold(0.0, Real::max);
        assert!(change < 1.0, "{}: huge step {change}", rule.name());
        assert!(r.position_error.is_finite());
    }
}

#[test]
fn null_space_rest_bias_keeps_the_goal_and_improves_posture() {
    let m = chain(8, 9, false);
    let tip = m.frame("tip").unwrap();
    let mut ws = Workspace::new(&m);
    let target = position_at(&m, &mut ws, &m.random(77), tip);
    let opts = SolveOptions {
        max_iterations: 300,
        stall_window: 300,
        ..Default::default()
    };
    let p = from_base(&m, vec![Goal::new(tip, Target::Position(target))], opts);
    let rest = m.neutral();
    let mut plain = Differential::new(StepRule::Dls { lambda: 0.05 });
    let mut q1 = m.random(5);
    let start = q1.clone();
    plain.solve(&m, &p, &mut ws, &mut q1).unwrap();
    let mut biased = Differential::new(StepRule::Dls { lambda: 0.05 });
    biased.secondary = Secondary {
        rest: Some((rest.clone(), 0.1)),
        ..Default::default()
    };
    let mut q2 = start.clone();
    let r2 = biased.solve(&m, &p, &mut ws, &mut q2).unwrap();
    assert_eq!(r2.status, Status::Converged);
    let dist = |q: &[Real]| {
        q.iter()
            .zip(&rest)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<Real>()
            .sqrt()
    };
    assert!(
        dist(&q2) < dist(&q1),
        "rest bias: {} vs {}",
        dist(&q2),
        dist(&q1)
    );
}

#[test]
fn strict_priority_keeps_primary_goal() {
    // Primary: tip position. Secondary (priority 1): a middle joint's position, conflicting.
    let m = chain(8, 4, false);
    let tip = m.frame("tip").unwrap();
    let mid = m.frame("j4").unwrap();
    let mut ws = Workspace::new(&m);
    let t_tip = position_at(&m, &mut ws, &m.random(8), tip);
    let t_mid = ws.frame_position(&m, mid).unwrap() + Vec3::new(0.3, 0.2, -0.1);
    let mut g2 = Goal::new(mid, Target::Position(t_mid));
    g2.priority = 1;
    let opts = SolveOptions {
        max_iterations: 200,
        stall_window: 200,
        ..Default::default()
    };
    let p = from_base(
        &m,
        vec![Goal::new(tip, Target::Position(t_tip)), g2],
        opts.clone(),
    );
    let mut q = m.neutral();
    Differential::dls(0.05)
        .solve(&m, &p, &mut ws, &mut q)
        .unwrap();
    forward_kinematics(&m, &q, &mut ws).unwrap();
    let e_tip = (ws.frame_position(&m, tip).unwrap() - t_tip).norm();
    let e_mid = (ws.frame_position(&m, mid).unwrap() - t_mid).norm();
    // Primary alone:
    let p1 = from_base(&m, vec![Goal::new(tip, Target::Position(t_tip))], opts);
    let mut q1 = m.neutral();
    Differential::dls(0.05)
        .solve(&m, &p1, &mut ws, &mut q1)
        .unwrap();
    forward_kinematics(&m, &q1, &mut ws).unwrap();
    let e_mid_alone = (ws.frame_position(&m, mid).unwrap() - t_mid).norm();
    let e_tip_alone = (ws.frame_position(&m, tip).unwrap() - t_tip).norm();
    eprintln!(
        "primary {e_tip:.2e} (alone {e_tip_alone:.2e}); secondary {e_mid:.3} (alone {e_mid_alone:.3})"
    );
    // The primary goal is met with the secondary level as without it.
    assert!(
        e_tip <= 1e-4 && e_tip_alone <= 1e-4,
        "primary error {e_tip} (alone {e_tip_alone})"
    );
    assert!(
        e_mid < e_mid_alone,
        "secondary improved: {e_mid} vs {e_mid_alone}"
    );
}

#[test]
fn swing_twist_limits_hold_for_every_rule() {
    // A chain of ball joints with swing-twist cones: targets from unlimited configurations are
    // often out of the cones' reach, so the limits are pushed.
    let mut b = ModelBuilder::new("cones");
    b.frame("base", None, Iso3::identity());
    let mut parent: Option<String> = None;
    for i in 0..6 {
        let name = format!("b{i}");
        let lim = JointLimit::SwingTwist {
            axis: Vec3::y_axis(),
            swing: 0.5,
            twist_min: -0.3,
            twist_max: 0.3,
        };
        let len = if i == 0 { 0.0 } else { 0.3 };
        b.joint_with_limit(
            &name,
            parent.as_deref(),
            JointKind::Spherical,
            Iso3::translation(0.0, len, 0.0),
            lim,
        );
        parent = Some(name);
    }
    b.frame("tip", parent.as_deref(), Iso3::translation(0.0, 0.3, 0.0));
    let m = b.finish().unwrap();
    let tip = m.frame("tip").unwrap();
    let mut ws = Workspace::new(&m);
    let mut rng = Rng::new(4);
    for rule in all_rules() {
        for _ in 0..20 {
            let t = Vec3::new(
                rng.range(-1.0, 1.0),
                rng.range(0.0, 1.8),
                rng.range(-1.0, 1.0),
            );
            let p = from_base(
                &m,
                vec![Goal::new(tip, Target::Position(t))],
                SolveOptions::default(),
            );
            let mut q = m.neutral();
            Differential::new(rule)
                .solve(&m, &p, &mut ws, &mut q)
                .unwrap();
            assert!(m.within_limits(&q, 1e-9).unwrap(), "{}: {q:?}", rule.name());
            assert!(q.iter().all(|x| x.is_finite()));
        }
    }
}
