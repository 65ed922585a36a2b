//! Goal Jacobians three ways: analytic (`task::goal_jacobian`), central finite differences and
//! dual numbers (`autodiff`), on the humanoid of a BVH file (ball joints and the revolute Euler
//! view, chains down from the root and up through it) and on a tree with every joint kind.

use nalgebra::{DMatrix, SVD};
use sinew::autodiff::{
    self, FD_STEP, goal_jacobian_analytic, goal_jacobian_autodiff, goal_jacobian_fd,
    max_jacobian_difference,
};
use sinew::io::bvh::{Bvh, BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Real, Rng, Vec3};
use sinew::model::{Chain, ChainError, FrameId, JointKind, Model, ModelBuilder};
use sinew::solver::{Problem, SolveOptions};
use sinew::task::goal::{Goal, Target};
use sinew::task::goal_residual;
use std::path::PathBuf;

#[path = "kinematics.rs"]
#[allow(dead_code)]
mod kin;

const TOL: Real = 1e-6;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

fn humanoid(euler_as_revolute: bool) -> Bvh {
    load_bvh(
        &data("bvh/games105_walk60.bvh"),
        &BvhOptions {
            euler_as_revolute,
            ..BvhOptions::default()
        },
    )
    .expect("the walk clip loads")
}

/// The largest pairwise differences seen: (analytic - fd, analytic - dual, fd - dual).
#[derive(Default, Debug, Clone, Copy)]
struct Seen([Real; 3]);

/// Asserts that the three Jacobians of every goal agree to [`TOL`] at `q`, that the dual-number
/// Jacobian is not trivially zero, and that `max_jacobian_difference` reports the same worst
/// case.
fn check(model: &Model, p: &Problem, q: &[Real], label: &str, seen: &mut Seen) {
    let mut worst: Real = 0.0;
    for gi in 0..p.goals().len() {
        let a = goal_jacobian_analytic(model, p, gi, q).unwrap();
        let f = goal_jacobian_fd(model, p, gi, q, FD_STEP).unwrap();
        let d = goal_jacobian_autodiff(model, p, gi, q).unwrap();
        assert_eq!(d.shape(), (p.goals()[gi].rows(), p.dofs().len()));
        assert!(
            d.abs().max() > 1e-3,
            "{label} goal {gi}: dual Jacobian is zero"
        );
        let diffs = [(&a - &f), (&a - &d), (&f - &d)].map(|m| m.abs().max());
        for (k, &x) in diffs.iter().enumerate() {
            seen.0[k] = seen.0[k].max(x);
            worst = worst.max(x);
        }
        assert!(
            diffs.iter().all(|&x| x < TOL),
            "{label} goal {gi} {:?}: |a-fd| {:e} |a-dual| {:e} |fd-dual| {:e}\nanalytic {a}\nfd {f}\ndual {d}",
            p.goals()[gi].target,
            diffs[0],
            diffs[1],
            diffs[2],
        );
    }
    let reported = max_jacobian_difference(model, p, q).unwrap();
    assert!(
        (reported - worst).abs() <= 1e-12,
        "{label}: max_jacobian_difference {reported:e}, seen {worst:e}"
    );
}

fn random_point(rng: &mut Rng, scale: Real) -> Vec3 {
    Vec3::new(rng.normal(), rng.normal(), rng.normal()) * scale
}

fn random_unit(rng: &mut Rng) -> Vec3 {
    Vec3::new(rng.normal(), rng.normal(), rng.normal()).normalize()
}

fn world_position(model: &Model, q: &[Real], f: FrameId) -> Vec3 {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, q, &mut ws).unwrap();
    ws.frame_position(model, f).unwrap()
}

/// The four humanoid goals with random targets; the aim point is 1.5-3 units from the head in a
/// random direction. `orient` names the frame of the orientation goal.
fn humanoid_goals(model: &Model, q: &[Real], rng: &mut Rng, orient: &str) -> Vec<Goal> {
    let f = |n: &str| model.frame(n).unwrap();
    let head = world_position(model, q, f("torso_head_end"));
    let mut goals = vec![
        Goal::new(f("lWrist_end"), Target::Position(random_point(rng, 1.0))),
        Goal::new(
            f("rWrist_end"),
            Target::Pose(Iso3::from_parts(
                random_point(rng, 1.0).into(),
                rng.rotation(),
            )),
        ),
        Goal::new(
            f("torso_head_end"),
            Target::Aim {
                axis: Vec3::z(),
                point: head + random_unit(rng) * rng.range(1.5, 3.0),
            },
        ),
        Goal::new(f(orient), Target::Orientation(rng.rotation())),
    ];
    goals[1].position_weight = 0.7;
    goals[1].orientation_weight = 1.3;
    goals[2].orientation_weight = 0.5;
    goals
}

#[test]
fn humanoid_from_the_root() {
    let bvh = humanoid(false);
    let m = &bvh.model;
    let base = m.frame("RootJoint").unwrap();
    let mut rng = Rng::new(105);
    let mut seen = Seen::default();
    for seed in 0..24 {
        let q = m.random(seed);
        let goals = humanoid_goals(m, &q, &mut rng, "lToeJoint_end");
        let p = Problem::new(m, base, goals, SolveOptions::default()).unwrap();
        assert!(p.chains().iter().all(|c| c.anchor.is_none()));
        check(m, &p, &q, &format!("root seed {seed}"), &mut seen);
    }
    println!("humanoid, base RootJoint: {seen:?}");
}

#[test]
fn humanoid_from_the_left_toe() {
    let bvh = humanoid(false);
    let m = &bvh.model;
    let toe = m.frame("lToeJoint_end").unwrap();
    // The base frame itself cannot be a goal (no joint moves it relative to itself).
    let own = Goal::new(toe, Target::Orientation(sinew::math::Quat::identity()));
    assert!(Problem::new(m, toe, vec![own], SolveOptions::default()).is_err());
    let mut rng = Rng::new(106);
    let mut seen = Seen::default();
    for seed in 100..124 {
        let q = m.random(seed);
        let goals = humanoid_goals(m, &q, &mut rng, "rToeJoint_end");
        let p = Problem::new(m, toe, goals, SolveOptions::default()).unwrap();
        assert_eq!(p.anchor(), Some(m.joint_id("RootJoint").unwrap()));
        assert!(p.chains().iter().all(|c| c.anchor.is_some()));
        check(m, &p, &q, &format!("toe seed {seed}"), &mut seen);
    }
    println!("humanoid, base lToeJoint_end: {seen:?}");
}

/// The revolute Euler view of the same file: three ways agree, and at the same pose each
/// expanded joint's three columns span the same 3-dimensional space of pose velocities (linear
/// and angular rows) as the ball joint's three columns.
#[test]
fn euler_view_spans_the_ball_joint_columns() {
    let ball = humanoid(false);
    let euler = humanoid(true);
    let (mb, me) = (&ball.model, &euler.model);
    let mut rng = Rng::new(107);
    let mut seen = Seen::default();
    let mut worst_projection: Real = 0.0;
    for seed in 0..24 {
        // One BVH row, read by both models: the same pose. Middle Euler angles stay within
        // +-80 degrees, away from gimbal lock.
        let mut row = Vec::with_capacity(ball.num_channels());
        for j in &ball.header.joints {
            let mut rot = 0;
            for c in &j.channels {
                row.push(if c.is_rotation() {
                    rot += 1;
                    if rot == 2 {
                        rng.range(-80.0, 80.0)
                    } else {
                        rng.range(-180.0, 180.0)
                    }
                } else {
                    rng.range(-1.0, 1.0)
                });
            }
        }
        let mut qb = mb.neutral();
        let mut qe = me.neutral();
        ball.row_to_q(&row, &mut qb).unwrap();
        euler.row_to_q(&row, &mut qe).unwrap();
        let target = Target::Pose(Iso3::from_parts(
            random_point(&mut rng, 1.0).into(),
            rng.rotation(),
        ));
        let problem = |m: &Model, eff: &str| {
            let g = Goal::new(m.frame(eff).unwrap(), target);
            Problem::new(
                m,
                m.frame("RootJoint").unwrap(),
                vec![g],
                SolveOptions::default(),
            )
            .unwrap()
        };
        for (eff, joints) in [
            (
                "rWrist_end",
                &[
                    "pelvis_lowerback",
                    "lowerback_torso",
                    "rTorso_Clavicle",
                    "rShoulder",
                    "rElbow",
                    "rWrist",
                ][..],
            ),
            (
                "lToeJoint_end",
                &["lHip", "lKnee", "lAnkle", "lToeJoint"][..],
            ),
        ] {
            let (pb, pe) = (problem(mb, eff), problem(me, eff));
            check(me, &pe, &qe, &format!("euler seed {seed} {eff}"), &mut seen);
            let eb = world_position(mb, &qb, mb.frame(eff).unwrap());
            let ee = world_position(me, &qe, me.frame(eff).unwrap());
            assert!((eb - ee).norm() < 1e-12, "same pose: {eb} vs {ee}");
            let jb = goal_jacobian_autodiff(mb, &pb, 0, &qb).unwrap();
            let je = goal_jacobian_autodiff(me, &pe, 0, &qe).unwrap();
            for name in joints {
                let block = |m: &Model, p: &Problem, j: &DMatrix<Real>, first: &str| {
                    let v = m.joint(m.joint_id(first).unwrap()).unwrap().v_index;
                    let c = p.dofs().iter().position(|&d| d == v).unwrap();
                    j.columns(c, 3).into_owned()
                };
                let bb = block(mb, &pb, &jb, name);
                let be = block(me, &pe, &je, &format!("{name}.Xrotation"));
                // The expanded joint is X, Y, then the joint's own name for Z.
                let z = me.joint(me.joint_id(name).unwrap()).unwrap().v_index;
                let x = me
                    .joint(me.joint_id(&format!("{name}.Xrotation")).unwrap())
                    .unwrap()
                    .v_index;
                assert_eq!(z, x + 2);
                let residual = projection_residual(&bb, &be).max(projection_residual(&be, &bb));
                worst_projection = worst_projection.max(residual);
                assert!(
                    residual < 1e-9,
                    "seed {seed} {name}: column spaces differ by {residual:e}\nball {bb}\neuler {be}"
                );
            }
        }
    }
    println!("euler view: {seen:?}, column-space residual {worst_projection:e}");
}

/// `|b - P_a b|` (largest entry) with `P_a` the orthogonal projector onto the column space of
/// `a`, after checking that `a` has full column rank.
fn projection_residual(a: &DMatrix<Real>, b: &DMatrix<Real>) -> Real {
    let svd = SVD::new(a.clone(), true, false);
    let smallest = svd.singular_values.min();
    assert!(
        smallest > 1e-2,
        "rank-deficient block: {}",
        svd.singular_values
    );
    let u = svd.u.unwrap();
    let proj = &u * (u.transpose() * b);
    (b - proj).abs().max()
}

/// Every joint kind (free root, ball, revolute, prismatic, fixed, offset frames), chains from
/// the root and from the toe up through the root.
#[test]
fn mixed_tree_every_joint_kind() {
    let m = kin::mixed_tree();
    let mut rng = Rng::new(108);
    let mut seen = Seen::default();
    for seed in 0..40 {
        let q = m.random(seed);
        for base in ["root", "toe"] {
            let hand = m.frame("hand").unwrap();
            let mut goals = vec![
                Goal::new(hand, Target::Position(random_point(&mut rng, 1.0))),
                Goal::new(
                    hand,
                    Target::Pose(Iso3::from_parts(
                        random_point(&mut rng, 1.0).into(),
                        rng.rotation(),
                    )),
                ),
                Goal::new(hand, Target::Orientation(rng.rotation())),
                Goal::new(
                    hand,
                    Target::Aim {
                        axis: Vec3::new(0.2, 0.0, 1.0),
                        point: world_position(&m, &q, hand) + random_unit(&mut rng) * 2.0,
                    },
                ),
            ];
            goals[1].position_weight = 0.7;
            goals[1].orientation_weight = 1.3;
            let p =
                Problem::new(&m, m.frame(base).unwrap(), goals, SolveOptions::default()).unwrap();
            check(
                &m,
                &p,
                &q,
                &format!("mixed seed {seed} base {base}"),
                &mut seen,
            );
        }
    }
    println!("mixed tree: {seen:?}");
}

/// Free joints inside the chains: a world frame as base (the floating root's six columns, its
/// placement rotated), a second free joint below a revolute and a prismatic joint, and a chain
/// from a foot up to that inner free joint, which is the anchor and has a parent.
fn floating_tree() -> Model {
    let place = |x: Real, y: Real, z: Real, r: Vec3| {
        Iso3::from_parts(
            nalgebra::Translation3::new(x, y, z),
            sinew::math::Quat::from_scaled_axis(r),
        )
    };
    let revolute = |x: Real, y: Real, z: Real| JointKind::Revolute {
        axis: nalgebra::Unit::new_normalize(Vec3::new(x, y, z)),
    };
    let mut b = ModelBuilder::new("floating");
    b.frame(
        "world",
        None,
        place(0.3, -0.2, 0.1, Vec3::new(0.2, 0.5, -0.1)),
    );
    b.joint(
        "base",
        None,
        JointKind::Free,
        place(0.1, 0.8, -0.2, Vec3::new(0.4, -0.3, 0.7)),
    );
    b.joint(
        "turn",
        Some("base"),
        revolute(0.3, 1.0, 0.2),
        place(0.0, 0.3, 0.1, Vec3::new(0.0, 0.2, 0.0)),
    );
    b.joint(
        "slide",
        Some("turn"),
        JointKind::Prismatic {
            axis: nalgebra::Unit::new_normalize(Vec3::new(0.0, 1.0, 0.4)),
        },
        place(0.2, 0.0, 0.0, Vec3::new(0.1, 0.0, 0.3)),
    );
    b.joint(
        "float",
        Some("slide"),
        JointKind::Free,
        place(0.0, 0.1, 0.3, Vec3::new(-0.6, 0.2, 0.1)),
    );
    b.joint(
        "spine",
        Some("float"),
        JointKind::Spherical,
        place(0.0, 0.25, 0.0, Vec3::new(0.1, 0.1, 0.0)),
    );
    b.joint(
        "arm",
        Some("spine"),
        revolute(1.0, 0.0, 0.5),
        place(0.3, 0.1, 0.0, Vec3::zeros()),
    );
    b.frame(
        "hand",
        Some("arm"),
        place(0.25, 0.0, 0.05, Vec3::new(0.0, 0.3, 0.0)),
    );
    b.joint(
        "leg",
        Some("float"),
        JointKind::Spherical,
        place(0.1, -0.1, 0.0, Vec3::new(0.0, 0.0, 0.2)),
    );
    b.joint(
        "shin",
        Some("leg"),
        revolute(1.0, 0.2, 0.0),
        place(0.0, -0.4, 0.0, Vec3::zeros()),
    );
    b.frame("foot", Some("shin"), place(0.0, -0.4, 0.1, Vec3::zeros()));
    b.finish().unwrap()
}

#[test]
fn free_joints_in_the_chain_and_an_anchor_with_a_parent() {
    let m = floating_tree();
    let mut rng = Rng::new(110);
    let mut seen = Seen::default();
    for seed in 0..30 {
        let q = m.random(seed);
        for base in ["world", "turn", "foot"] {
            let hand = m.frame("hand").unwrap();
            let mut goals = vec![
                Goal::new(
                    hand,
                    Target::Pose(Iso3::from_parts(
                        random_point(&mut rng, 1.0).into(),
                        rng.rotation(),
                    )),
                ),
                Goal::new(
                    hand,
                    Target::Aim {
                        axis: Vec3::new(0.0, 1.0, 0.3),
                        point: world_position(&m, &q, hand) + random_unit(&mut rng) * 2.0,
                    },
                ),
            ];
            goals[0].position_weight = 1.4;
            let p =
                Problem::new(&m, m.frame(base).unwrap(), goals, SolveOptions::default()).unwrap();
            let free_columns = ["base", "float"]
                .iter()
                .filter(|n| {
                    let v = m.joint(m.joint_id(n).unwrap()).unwrap().v_index;
                    p.dofs().contains(&v)
                })
                .count();
            match base {
                "world" => assert_eq!((free_columns, p.anchor()), (2, None)),
                "turn" => assert_eq!((free_columns, p.anchor()), (1, None)),
                _ => assert_eq!(
                    (free_columns, p.anchor()),
                    (0, Some(m.joint_id("float").unwrap()))
                ),
            }
            check(
                &m,
                &p,
                &q,
                &format!("floating seed {seed} base {base}"),
                &mut seen,
            );
        }
    }
    println!("floating tree: {seen:?}");
}

/// The generic kinematics in `f64` reproduce `kinematics::forward_kinematics` after
/// `Model::integrate`, and the generic residuals reproduce `task::goal_residual`.
#[test]
fn generic_kinematics_match_the_library() {
    let bvh = humanoid(false);
    for m in [&bvh.model, &kin::mixed_tree()] {
        let mut rng = Rng::new(109);
        for seed in 0..20 {
            let q = m.random(seed);
            let v: Vec<Real> = (0..m.nv()).map(|_| rng.normal() * 0.5).collect();
            let mut q1 = q.clone();
            m.integrate(&q, &v, &mut q1).unwrap();
            let mut ws = Workspace::new(m);
            forward_kinematics(m, &q1, &mut ws).unwrap();
            let world =
                autodiff::forward_kinematics(m, &autodiff::integrate_motions(m, &q, &v).unwrap())
                    .unwrap();
            for (i, x) in world.iter().enumerate() {
                let y = &ws.world_from_joint[i];
                let x = x.to_iso();
                assert!(
                    (x.translation.vector - y.translation.vector).norm() < 1e-10
                        && x.rotation.angle_to(&y.rotation) < 1e-10,
                    "joint {i}: {x} vs {y}"
                );
            }
            for f in 0..m.frames().len() {
                let target = match f % 4 {
                    0 => Target::Position(random_point(&mut rng, 1.0)),
                    1 => Target::Orientation(rng.rotation()),
                    2 => Target::Pose(Iso3::from_parts(
                        random_point(&mut rng, 1.0).into(),
                        rng.rotation(),
                    )),
                    _ => Target::Aim {
                        axis: random_unit(&mut rng),
                        point: random_point(&mut rng, 3.0),
                    },
                };
                let mut g = Goal::new(FrameId(f), target);
                g.position_weight = 0.9;
                g.orientation_weight = 1.1;
                let mut expected = [0.0; 6];
                goal_residual(m, &ws, &g, &mut expected).unwrap();
                let got = autodiff::goal_residual(m, &world, &g).unwrap();
                assert_eq!(got.len(), g.rows());
                for r in 0..g.rows() {
                    assert!(
                        (got[r] - expected[r]).abs() < 1e-9,
                        "frame {f} {target:?} row {r}: {} vs {}",
                        got[r],
                        expected[r]
                    );
                }
            }
        }
    }
}

fn urdf_model(file: &str) -> Model {
    sinew::io::urdf::load_urdf(
        &data(&format!("urdf/{file}")),
        &sinew::io::urdf::UrdfOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{file}: {e}"))
    .model
}

/// A pose goal on `tool` and an aim of its local z axis, from `base`, three ways on random
/// configurations within the limits.
fn arm_three_ways(file: &str, base: &str, tool: &str, dofs: usize, seed0: u64) {
    let m = urdf_model(file);
    let tool_id = m.frame(tool).unwrap();
    let mut rng = Rng::new(seed0);
    let mut seen = Seen::default();
    for seed in seed0..seed0 + 24 {
        let q = m.random(seed);
        let mut pose = Goal::new(
            tool_id,
            Target::Pose(Iso3::from_parts(
                random_point(&mut rng, 0.5).into(),
                rng.rotation(),
            )),
        );
        pose.orientation_weight = 0.5;
        let aim = Goal::new(
            tool_id,
            Target::Aim {
                axis: Vec3::z(),
                point: world_position(&m, &q, tool_id) + random_unit(&mut rng) * 1.5,
            },
        );
        let p = Problem::new(
            &m,
            m.frame(base).unwrap(),
            vec![pose, aim],
            SolveOptions::default(),
        )
        .unwrap();
        assert_eq!(p.dofs().len(), dofs, "{file}: {base} -> {tool}");
        check(&m, &p, &q, &format!("{file} seed {seed}"), &mut seen);
    }
    println!("{file} {base} -> {tool}: {seen:?}");
}

#[test]
fn panda_link0_to_link8() {
    arm_three_ways("franka_panda.urdf", "panda_link0", "panda_link8", 7, 200);
}

#[test]
fn ur5_base_link_to_tool0() {
    arm_three_ways("ur5.urdf", "base_link", "tool0", 6, 300);
}

#[test]
fn iiwa_link0_to_link7() {
    arm_three_ways(
        "kuka_iiwa14.urdf",
        "lbr_iiwa_link_0",
        "lbr_iiwa_link_7",
        7,
        400,
    );
}

/// The G1's URDF has its floating base joint commented out and the loader adds none, so the
/// pelvis is fixed in the world: the chains run down from the pelvis (to the left hand: waist
/// and left arm; to the right ankle: the right leg), and a chain from the foot up through the
/// pelvis is refused for want of an anchor.
#[test]
fn unitree_g1_from_the_pelvis() {
    let m = urdf_model("unitree_g1_29dof.urdf");
    assert!(m.joints().iter().all(|j| j.kind != JointKind::Free));
    assert!(matches!(
        Chain::by_name(&m, "right_ankle_roll_link", "left_rubber_hand"),
        Err(ChainError::NoAnchor { .. })
    ));
    let f = |n: &str| m.frame(n).unwrap();
    let (hand, ankle) = (f("left_rubber_hand"), f("right_ankle_roll_link"));
    let mut rng = Rng::new(500);
    let mut seen = Seen::default();
    for seed in 500..524 {
        let q = m.random(seed);
        let mut goals = vec![
            Goal::new(
                hand,
                Target::Pose(Iso3::from_parts(
                    random_point(&mut rng, 0.5).into(),
                    rng.rotation(),
                )),
            ),
            Goal::new(ankle, Target::Position(random_point(&mut rng, 0.5))),
            Goal::new(ankle, Target::Orientation(rng.rotation())),
            Goal::new(
                hand,
                Target::Aim {
                    axis: Vec3::x(),
                    point: world_position(&m, &q, hand) + random_unit(&mut rng) * 1.5,
                },
            ),
        ];
        goals[0].orientation_weight = 0.5;
        let p = Problem::new(&m, f("pelvis"), goals, SolveOptions::default()).unwrap();
        // Waist (3) and left arm (7) to the hand, right leg (6) to the ankle.
        assert_eq!(p.dofs().len(), 16);
        assert!(p.chains().iter().all(|c| c.anchor.is_none()));
        check(&m, &p, &q, &format!("g1 seed {seed}"), &mut seen);
    }
    println!("unitree_g1_29dof pelvis -> left hand, right ankle: {seen:?}");
}
