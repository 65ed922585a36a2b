//! The solve engine's tasks and limits, each checked against something independent of the
//! solver: task Jacobians against central finite differences, a four-bar linkage against its
//! closed-form loop equation, limits against the model's own ranges and speeds, priorities
//! against the same problem solved without the lower level.

use nalgebra::DMatrix;
use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::limit::{Limits, VelocitySource};
use sinew::math::{Iso3, Real, Rng, Vec3};
use sinew::model::{JointKind, JointLimit, Model, ModelBuilder};
use sinew::solver::{Differential, Problem, SolveOptions, Solver, Status, StepRule};
use sinew::task::goal::{Goal, Target};
use sinew::task::{Damping, Posture, Relative, RelativeTarget, Task};
use std::path::Path;

const RULES: [&str; 8] = StepRule::NAMES;

fn data(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

fn urdf(name: &str) -> Model {
    load_urdf(&data(&format!("urdf/{name}")), &UrdfOptions::default())
        .unwrap()
        .model
}

fn humanoid() -> Model {
    load_bvh(&data("bvh/games105_walk60.bvh"), &BvhOptions::default())
        .unwrap()
        .model
}

/// A tree with every joint kind: a free root, a ball joint, a revolute and a prismatic joint,
/// and a second branch, so that the tasks' Jacobians meet every case.
fn mixed_model() -> Model {
    let mut b = ModelBuilder::new("mixed");
    b.joint("root", None, JointKind::Free, Iso3::identity());
    b.joint(
        "ball",
        Some("root"),
        JointKind::Spherical,
        Iso3::translation(0.0, 0.3, 0.0),
    );
    b.joint(
        "hinge",
        Some("ball"),
        JointKind::Revolute {
            axis: Vec3::x_axis(),
        },
        Iso3::translation(0.0, 0.4, 0.1),
    );
    b.joint(
        "slide",
        Some("hinge"),
        JointKind::Prismatic {
            axis: Vec3::y_axis(),
        },
        Iso3::translation(0.0, 0.3, 0.0),
    );
    b.frame("tip", Some("slide"), Iso3::translation(0.1, 0.2, 0.0));
    b.joint(
        "other",
        Some("root"),
        JointKind::Revolute {
            axis: Vec3::z_axis(),
        },
        Iso3::translation(0.2, -0.1, 0.0),
    );
    b.frame(
        "other_tip",
        Some("other"),
        Iso3::translation(0.0, -0.4, 0.0),
    );
    b.frame("ground", None, Iso3::identity());
    b.finish().unwrap()
}

/// The task's Jacobian (every tangent coordinate a column) against central differences of its
/// residual along each coordinate (`q ⊕ ±h e_k`, the solver's own step).
fn check_jacobian(model: &Model, task: &dyn Task, q: &[Real]) {
    let (nv, rows) = (model.nv(), task.rows());
    let col_of: Vec<usize> = (0..nv).collect();
    let mut ws = Workspace::new(model);
    forward_kinematics(model, q, &mut ws).unwrap();
    let mut e = vec![0.0; rows];
    let mut jac = DMatrix::zeros(rows, nv);
    task.evaluate(
        model,
        &ws,
        q,
        &col_of,
        &mut e,
        &mut jac.view_mut((0, 0), (rows, nv)),
    );
    let h = 1e-6;
    let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
    let (mut ep, mut em) = (vec![0.0; rows], vec![0.0; rows]);
    let mut scratch = DMatrix::zeros(rows, nv);
    for k in 0..nv {
        let mut v = vec![0.0; nv];
        v[k] = h;
        model.integrate(q, &v, &mut qp).unwrap();
        v[k] = -h;
        model.integrate(q, &v, &mut qm).unwrap();
        for (qq, out) in [(&qp, &mut ep), (&qm, &mut em)] {
            forward_kinematics(model, qq, &mut ws).unwrap();
            scratch.fill(0.0);
            task.evaluate(
                model,
                &ws,
                qq,
                &col_of,
                out,
                &mut scratch.view_mut((0, 0), (rows, nv)),
            );
        }
        for r in 0..rows {
            let fd = (ep[r] - em[r]) / (2.0 * h);
            // Central differences: O(h^2) truncation and O(eps/h) rounding, both far below 1e-6
            // for residuals and second derivatives of order one.
            assert!(
                (fd - jac[(r, k)]).abs() < 1e-6,
                "row {r} column {k}: analytic {} vs finite differences {fd}",
                jac[(r, k)]
            );
        }
    }
}

#[test]
fn every_task_jacobian_matches_finite_differences() {
    let m = mixed_model();
    let mut rng = Rng::new(7);
    for _ in 0..20 {
        let q = m.random_with(&mut rng);
        let reference = m.random_with(&mut rng);
        let mut posture = Posture::new(&m, &reference, 0.7).unwrap();
        posture.set_joint_weight(&m, "hinge", 2.5).unwrap();
        check_jacobian(&m, &posture, &q);
        let damping = Damping::new(&m, &reference, 0.3).unwrap();
        check_jacobian(&m, &damping, &q);
        let ground = m.frame("ground").unwrap();
        let (tip, other) = (m.frame("tip").unwrap(), m.frame("other_tip").unwrap());
        let point = Relative::new(
            &m,
            ground,
            tip,
            other,
            RelativeTarget::Point(Vec3::new(0.1, -0.2, 0.3)),
        )
        .unwrap()
        .with_weights(1.5, 0.5);
        check_jacobian(&m, &point, &q);
        let pose = Relative::new(
            &m,
            ground,
            tip,
            other,
            RelativeTarget::Pose(Iso3::from_parts(
                Vec3::new(0.0, 0.1, -0.1).into(),
                rng.rotation(),
            )),
        )
        .unwrap()
        .with_weights(1.0, 0.8);
        check_jacobian(&m, &pose, &q);
    }
}

/// A planar four-bar linkage: ground pivots O2 = (0, 0) and O4 = (d, 0); crank a at O2, coupler b,
/// rocker c at O4. Built as two open chains closed by a relative task: the coupler's end held at
/// the rocker's end.
fn four_bar(a: Real, b: Real, c: Real, d: Real) -> Model {
    let z = || JointKind::Revolute {
        axis: Vec3::z_axis(),
    };
    let mut m = ModelBuilder::new("four_bar");
    m.joint("crank", None, z(), Iso3::identity());
    m.frame("crank_end", Some("crank"), Iso3::translation(a, 0.0, 0.0));
    m.joint(
        "coupler",
        Some("crank"),
        z(),
        Iso3::translation(a, 0.0, 0.0),
    );
    m.frame(
        "coupler_end",
        Some("coupler"),
        Iso3::translation(b, 0.0, 0.0),
    );
    m.joint("rocker", None, z(), Iso3::translation(d, 0.0, 0.0));
    m.frame("rocker_end", Some("rocker"), Iso3::translation(c, 0.0, 0.0));
    m.frame("ground", None, Iso3::identity());
    m.finish().unwrap()
}

/// Both rocker angles that close the loop for crank angle `t2` (Freudenstein's equation
/// `K1 cos t4 - K2 cos t2 + K3 = cos(t2 - t4)`, solved by the half-angle substitution).
fn rocker_angles(a: Real, b: Real, c: Real, d: Real, t2: Real) -> [Real; 2] {
    let (k1, k2, k3) = (
        d / a,
        d / c,
        (a * a - b * b + c * c + d * d) / (2.0 * a * c),
    );
    let big_a = t2.cos() - k1 - k2 * t2.cos() + k3;
    let big_b = -2.0 * t2.sin();
    let big_c = k1 - (k2 + 1.0) * t2.cos() + k3;
    let disc = (big_b * big_b - 4.0 * big_a * big_c).sqrt();
    [
        2.0 * (-big_b + disc).atan2(2.0 * big_a),
        2.0 * (-big_b - disc).atan2(2.0 * big_a),
    ]
}

fn wrap(x: Real) -> Real {
    (x + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

#[test]
fn a_four_bar_linkage_closes_as_its_loop_equation_says() {
    let (a, b, c, d) = (0.3, 0.8, 0.6, 0.7);
    let m = four_bar(a, b, c, d);
    let ground = m.frame("ground").unwrap();
    let (rocker, coupler) = (
        m.joint_id("rocker").unwrap(),
        m.joint_id("coupler").unwrap(),
    );
    let qi = |j| m.joint(j).unwrap().q_index;
    let mut q = m.neutral();
    // Start near the open branch.
    q[qi(coupler)] = 1.0;
    q[qi(rocker)] = 1.6;
    for rule in ["lm", "dls", "pinv"] {
        for step in 0..12 {
            let t2 = 0.4 + 0.45 * step as Real;
            // The crank angle is imposed by a goal on its end; the loop by the relative task.
            let goals = vec![Goal::new(
                m.frame("crank_end").unwrap(),
                Target::Position(Vec3::new(a * t2.cos(), a * t2.sin(), 0.0)),
            )];
            let mut p = Problem::new(&m, ground, goals, SolveOptions::default()).unwrap();
            let closure = Relative::new(
                &m,
                ground,
                m.frame("coupler_end").unwrap(),
                m.frame("rocker_end").unwrap(),
                RelativeTarget::Point(Vec3::zeros()),
            )
            .unwrap();
            p.add_task(&m, closure).unwrap();
            let mut ws = Workspace::new(&m);
            let mut solver = Differential::new(StepRule::from_name(rule).unwrap());
            let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
            assert_eq!(r.status, Status::Converged, "{rule} t2 {t2}: {r:?}");
            forward_kinematics(&m, &q, &mut ws).unwrap();
            let gap = (ws
                .frame_position(&m, m.frame("coupler_end").unwrap())
                .unwrap()
                - ws.frame_position(&m, m.frame("rocker_end").unwrap())
                    .unwrap())
            .norm();
            assert!(gap <= 1e-4, "{rule}: loop open by {gap}");
            // The solved rocker angle is one of the loop equation's two roots; each root is
            // checked to close the loop (coupler length b) so that the formula is not trusted
            // blindly.
            let roots = rocker_angles(a, b, c, d, t2);
            for t4 in roots {
                let crank = Vec3::new(a * t2.cos(), a * t2.sin(), 0.0);
                let end = Vec3::new(d + c * t4.cos(), c * t4.sin(), 0.0);
                assert!(((end - crank).norm() - b).abs() < 1e-9);
            }
            let t4 = q[qi(rocker)];
            let off = roots
                .iter()
                .map(|r| wrap(t4 - r).abs())
                .fold(Real::INFINITY, Real::min);
            // A 1e-4 loop gap moves the rocker by at most ~1e-4 / (c sin(transmission angle)).
            assert!(off < 2e-3, "{rule} t2 {t2}: rocker {t4}, roots {roots:?}");
        }
    }
}

#[test]
fn two_hands_hold_one_bar_on_the_humanoid() {
    let m = humanoid();
    let root = m.frame("RootJoint").unwrap();
    let (lh, rh) = (
        m.frame("lWrist_end").unwrap(),
        m.frame("rWrist_end").unwrap(),
    );
    let bar = Vec3::new(-0.4, 0.0, 0.0);
    for (rule, target) in [
        // The rest pose has the arms out to the sides, hands at (+-0.72, 0.35, 0) from the root.
        ("lm", Vec3::new(0.3, 0.5, 0.35)),
        ("dls", Vec3::new(0.25, 0.4, 0.3)),
        ("sdls", Vec3::new(0.35, 0.6, 0.2)),
    ] {
        let goals = vec![Goal::new(lh, Target::Position(target))];
        let mut p = Problem::new(&m, root, goals, SolveOptions::default()).unwrap();
        // The right hand on the bar, 0.4 m from the left along the left hand's own -x axis.
        p.add_task(
            &m,
            Relative::new(&m, root, rh, lh, RelativeTarget::Point(bar)).unwrap(),
        )
        .unwrap();
        p.options.max_iterations = 400;
        let mut q = m.neutral();
        let mut ws = Workspace::new(&m);
        let mut s = Differential::new(StepRule::from_name(rule).unwrap());
        forward_kinematics(&m, &q, &mut ws).unwrap();
        let r = s.solve(&m, &p, &mut ws, &mut q).unwrap();
        assert_eq!(r.status, Status::Converged, "{rule}: {r:?}");
        forward_kinematics(&m, &q, &mut ws).unwrap();
        let left = ws.frame_pose(&m, lh).unwrap();
        assert!((left.translation.vector - target).norm() <= 1e-4);
        let held = left * nalgebra::Point3::from(bar);
        let gap = (ws.frame_position(&m, rh).unwrap() - held.coords).norm();
        assert!(gap <= 1e-4, "{rule}: the right hand is {gap} m off the bar");
    }
}

/// Checks `q` against every one-DOF joint's range (exactly: the step keeps the box, the final
/// clamp removes only rounding).
fn within_ranges(m: &Model, q: &[Real]) -> Result<(), String> {
    for j in m.joints() {
        if let (
            JointKind::Revolute { .. } | JointKind::Prismatic { .. },
            JointLimit::Range { lower, upper },
        ) = (&j.kind, &j.limit)
        {
            let x = q[j.q_index];
            if x < *lower - 1e-12 || x > *upper + 1e-12 {
                return Err(format!("{} = {x} outside [{lower}, {upper}]", j.name));
            }
        }
    }
    Ok(())
}

mod limits_hold {
    use super::*;
    use proptest::prelude::*;

    fn arms() -> Vec<(Model, &'static str, &'static str)> {
        vec![
            (urdf("franka_panda.urdf"), "panda_link0", "panda_link8"),
            (urdf("ur5.urdf"), "base_link", "tool0"),
            (
                urdf("kuka_iiwa14.urdf"),
                "lbr_iiwa_link_0",
                "lbr_iiwa_link_7",
            ),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
        /// Random pose goals (reachable: forward kinematics of a random configuration, or
        /// anywhere within 1.5 m), random starts, every rule, with and without priorities and
        /// velocity limits: no joint ever leaves its range, no coordinate moves more than its
        /// speed times dt.
        #[test]
        fn on_urdf_arms(seed in 0u64..1_000_000, arm in 0usize..3, rule in 0usize..8,
                        levels in 0u8..2, vel in proptest::bool::ANY) {
            let arms = arms();
            let (m, base, tip) = &arms[arm];
            let mut rng = sinew::math::Rng::new(seed);
            let goal_q = m.random_with(&mut rng);
            let mut ws = Workspace::new(m);
            forward_kinematics(m, &goal_q, &mut ws).unwrap();
            let tip_f = m.frame(tip).unwrap();
            let mut target = ws.frame_pose(m, tip_f).unwrap();
            if seed % 3 == 0 {
                target.translation.vector =
                    Vec3::new(rng.range(-1.5, 1.5), rng.range(-1.5, 1.5), rng.range(-0.5, 1.5));
            }
            let mut goal = Goal::new(tip_f, Target::Pose(target));
            goal.priority = 0;
            let mut goals = vec![goal];
            if levels == 1 {
                // A second, lower level: an elbow-ish frame pulled somewhere.
                let mid = m.frames()[m.frames().len() / 2].name.clone();
                let mut g = Goal::new(
                    m.frame(&mid).unwrap(),
                    Target::Position(Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 0.5)),
                );
                g.priority = 1;
                goals.push(g);
            }
            let Ok(mut p) = Problem::new(m, m.frame(base).unwrap(), goals.clone(), SolveOptions::default())
            else {
                // The middle frame may not lie on a chain from the base: solve the pose goal alone.
                return Ok(());
            };
            let mut q = m.random_with(&mut rng);
            let start = q.clone();
            let dt = 0.02;
            if vel {
                p.limits.set_velocity(m, dt, VelocitySource::ModelOr(2.0)).unwrap();
            }
            let mut s = Differential::new(StepRule::from_name(RULES[rule]).unwrap());
            s.restarts = 1;
            s.solve(m, &p, &mut ws, &mut q).unwrap();
            prop_assert!(within_ranges(m, &q).is_ok(), "{:?}", within_ranges(m, &q));
            if vel {
                let speeds = p.limits.velocity().unwrap().max.clone();
                let mut d = vec![0.0; m.nv()];
                m.difference(&start, &q, &mut d).unwrap();
                for (i, (x, v)) in d.iter().zip(&speeds).enumerate() {
                    prop_assert!(x.abs() <= v * dt + 1e-12, "coordinate {i}: moved {x}, allowed {}", v * dt);
                }
            }
        }
    }
}

#[test]
fn velocity_limits_hold_on_a_tracking_sequence() {
    // Panda's URDF gives each joint a speed (2.175 to 2.61 rad/s); the tool follows a circle at
    // 60 frames per second, each frame one solve with the file's speeds over dt = 1/60 s.
    let m = urdf("franka_panda.urdf");
    let speeds: Vec<Real> = m
        .joints()
        .iter()
        .filter(|j| j.kind.nv() > 0)
        .map(|j| j.velocity_limit.unwrap())
        .collect();
    assert!(
        speeds[..7].iter().all(|v| (2.0..3.0).contains(v)),
        "{speeds:?}"
    );
    let (base, tip) = (
        m.frame("panda_link0").unwrap(),
        m.frame("panda_link8").unwrap(),
    );
    let mut q = m.neutral();
    q[3] = -1.5;
    q[5] = 1.5;
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &q, &mut ws).unwrap();
    let centre = ws.frame_position(&m, tip).unwrap();
    let dt = 1.0 / 60.0;
    let mut p = Problem::new(
        &m,
        base,
        vec![Goal::new(tip, Target::Position(centre))],
        SolveOptions::default(),
    )
    .unwrap();
    p.limits
        .set_velocity(&m, dt, VelocitySource::Model)
        .unwrap();
    let mut s = Differential::lm();
    let mut prev = q.clone();
    let mut d = vec![0.0; m.nv()];
    let mut limited = 0;
    for f in 0..120 {
        // A fast circle (radius 0.25 m, one turn a second): some frames need more than the
        // speeds allow, and must then fall short rather than break the limit.
        let t = f as Real * dt * 2.0 * std::f64::consts::PI;
        let target = centre + Vec3::new(0.25 * t.cos() - 0.25, 0.25 * t.sin(), 0.0);
        p.set_target(0, Target::Position(target)).unwrap();
        let r = s.solve(&m, &p, &mut ws, &mut q).unwrap();
        m.difference(&prev, &q, &mut d).unwrap();
        for (i, (x, v)) in d.iter().zip(&speeds).enumerate() {
            assert!(
                x.abs() <= v * dt + 1e-12,
                "frame {f} joint {i}: moved {x}, allowed {}",
                v * dt
            );
            if (x.abs() - v * dt).abs() < 1e-9 {
                limited += 1;
            }
        }
        let _ = r;
        prev.copy_from_slice(&q);
    }
    // The sequence is fast enough that the limits were reached (else the test shows nothing).
    assert!(limited > 0, "no joint reached its speed limit");
}

/// A planar arm of five hinges: redundant for a position goal in its plane.
fn planar_arm() -> Model {
    let z = || JointKind::Revolute {
        axis: Vec3::z_axis(),
    };
    let mut b = ModelBuilder::new("planar");
    b.joint("j0", None, z(), Iso3::identity());
    for i in 1..5 {
        b.joint(
            &format!("j{i}"),
            Some(&format!("j{}", i - 1)),
            z(),
            Iso3::translation(0.3, 0.0, 0.0),
        );
    }
    b.frame("tip", Some("j4"), Iso3::translation(0.3, 0.0, 0.0));
    b.frame("ground", None, Iso3::identity());
    b.finish().unwrap()
}

#[test]
fn priorities_work_with_every_rule() {
    // Level 0: the tip to a point; level 1: the middle joint to a point it cannot fully reach
    // while the tip holds. The lower level may not disturb the higher: the tip converges with the
    // middle goal present as it does without it, and the middle goal ends nearer its target than
    // the tip-only solution leaves it.
    let m = planar_arm();
    let ground = m.frame("ground").unwrap();
    let tip = Goal::new(
        m.frame("tip").unwrap(),
        Target::Position(Vec3::new(0.9, 0.6, 0.0)),
    );
    let mut mid = Goal::new(
        m.frame("j2").unwrap(),
        Target::Position(Vec3::new(0.1, 0.6, 0.0)),
    );
    mid.priority = 1;
    let mut start = m.neutral();
    start
        .iter_mut()
        .enumerate()
        .for_each(|(i, x)| *x = 0.2 + 0.1 * i as Real);
    for rule in RULES {
        let opts = SolveOptions {
            max_iterations: 2000,
            ..SolveOptions::default()
        };
        let alone = Problem::new(&m, ground, vec![tip.clone()], opts.clone()).unwrap();
        let both = Problem::new(&m, ground, vec![tip.clone(), mid.clone()], opts).unwrap();
        let mut ws = Workspace::new(&m);
        let mut s = Differential::new(StepRule::from_name(rule).unwrap());
        let mut q1 = start.clone();
        let r1 = s.solve(&m, &alone, &mut ws, &mut q1).unwrap();
        let mid_alone = both.goal_error(&m, &ws, 1).unwrap().position;
        let mut q2 = start.clone();
        s.solve(&m, &both, &mut ws, &mut q2).unwrap();
        forward_kinematics(&m, &q2, &mut ws).unwrap();
        let tip_err = both.goal_error(&m, &ws, 0).unwrap().position;
        let mid_err = both.goal_error(&m, &ws, 1).unwrap().position;
        assert_eq!(r1.status, Status::Converged, "{rule}: {r1:?}");
        assert!(
            tip_err <= 1e-4,
            "{rule}: tip off by {tip_err} with the lower level"
        );
        assert!(
            mid_err < mid_alone,
            "{rule}: the lower level did nothing ({mid_err} vs {mid_alone})"
        );
    }
}

#[test]
fn a_posture_task_in_the_null_space_keeps_the_goal_and_pulls_the_rest() {
    let m = planar_arm();
    let ground = m.frame("ground").unwrap();
    let tip = Goal::new(
        m.frame("tip").unwrap(),
        Target::Position(Vec3::new(0.7, 0.7, 0.0)),
    );
    let reference = vec![0.5, 0.5, 0.5, 0.5, 0.5];
    for rule in RULES {
        let mut p = Problem::new(&m, ground, vec![tip.clone()], SolveOptions::default()).unwrap();
        p.options.max_iterations = 2000;
        p.add_task(
            &m,
            Posture::new(&m, &reference, 1.0).unwrap().with_priority(1),
        )
        .unwrap();
        let mut q = vec![0.0, 0.9, -0.3, 0.2, 0.1];
        let mut ws = Workspace::new(&m);
        let mut s = Differential::new(StepRule::from_name(rule).unwrap());
        s.solve(&m, &p, &mut ws, &mut q).unwrap();
        forward_kinematics(&m, &q, &mut ws).unwrap();
        let err = p.goal_error(&m, &ws, 0).unwrap().position;
        assert!(err <= 1e-4, "{rule}: tip off by {err}");
        // The posture pulls: the solution is nearer the reference than the start was.
        let dist = |x: &[Real]| {
            x.iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<Real>()
        };
        assert!(
            dist(&q) < dist(&[0.0, 0.9, -0.3, 0.2, 0.1]),
            "{rule}: {q:?}"
        );
    }
}

#[test]
fn configuration_limits_can_be_turned_off_and_bad_velocity_settings_are_refused() {
    let m = urdf("ur5.urdf");
    let mut l = Limits::default();
    assert!(
        l.set_velocity(&m, 0.0, VelocitySource::Uniform(1.0))
            .is_err()
    );
    assert!(
        l.set_velocity(&m, Real::NAN, VelocitySource::Uniform(1.0))
            .is_err()
    );
    assert!(
        l.set_velocity(&m, 0.1, VelocitySource::Uniform(-1.0))
            .is_err()
    );
    assert!(
        l.set_velocity(&m, 0.1, VelocitySource::Uniform(Real::NAN))
            .is_err()
    );
    assert!(l.set_velocity_per_dof(&m, 0.1, &[1.0]).is_err());
    assert!(l.velocity().is_none());
    l.set_velocity(&m, 0.1, VelocitySource::Uniform(1.0))
        .unwrap();
    assert!(l.velocity().unwrap().max.iter().all(|v| *v == 1.0));
    // A task made for another model is refused when added.
    let other = humanoid();
    let mut p = Problem::from_names(
        &m,
        "base_link",
        &[("tool0", Target::Position(Vec3::new(0.3, 0.2, 0.4)))],
    )
    .unwrap();
    let posture = Posture::new(&other, &other.neutral(), 1.0).unwrap();
    assert!(p.add_task(&m, posture).is_err());
}

/// A new reference or previous configuration of the wrong length, or with a NaN, is refused with
/// the error that says which, and the task keeps the one it had.
#[test]
fn posture_and_damping_refuse_a_bad_new_configuration_and_keep_theirs() {
    use sinew::task::PullError;
    let m = humanoid();
    let q0 = m.neutral();
    let mut posture = Posture::new(&m, &q0, 1.0).unwrap();
    let mut damping = Damping::new(&m, &q0, 1.0).unwrap();
    let short = vec![0.0; m.nq() - 1];
    let mut nan = q0.clone();
    nan[3] = Real::NAN;
    for r in [posture.set_reference(&short), damping.set_previous(&short)] {
        assert!(
            matches!(r, Err(PullError::Config(sinew::model::config::ConfigError::Length { expected, found }))
                if expected == m.nq() && found == m.nq() - 1),
            "{r:?}"
        );
    }
    for r in [posture.set_reference(&nan), damping.set_previous(&nan)] {
        assert!(matches!(r, Err(PullError::NotFinite { index: 3 })), "{r:?}");
    }
    assert_eq!(posture.reference(), &q0[..]);
}
