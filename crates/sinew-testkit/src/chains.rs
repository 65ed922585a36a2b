//! Test chains and the measurements shared by the CCD, FABRIK and allocation tests.

use sinew::kinematics::{Workspace, anchor_base, forward_kinematics};
use sinew::math::{Iso3, Quat, Real, Rng, Vec3, angle_of};
use sinew::model::{Chain, JointKind, JointLimit, Model, ModelBuilder};
use sinew::solver::{Problem, SolveOptions, Solver, Status};
use sinew::task::goal::{Goal, Target};

/// The joints of a [`random_chain`].
#[derive(Clone, Copy, Debug)]
pub enum Kinds {
    /// Ball joints only.
    Ball,
    /// Ball and hinge joints alternating (a ball first), hinge axes random.
    Mixed,
    /// Ball and hinge joints alternating (a ball first), hinge axes random but perpendicular to
    /// the bone they turn, as elbows and knees are.
    Limb,
    /// Hinges only, axes random.
    Revolute,
}

/// A serial chain of `n` joints from the world frame `base` to the frame `tip`: bone lengths in
/// [0.2, 1), placements tilted at random so the neutral pose is bent.
pub fn random_chain(n: usize, seed: u64, kinds: Kinds, limits: bool) -> Model {
    let mut rng = Rng::new(seed);
    let mut b = ModelBuilder::new("chain");
    b.frame("base", None, Iso3::identity());
    let mut prev_len = 0.0;
    for i in 0..n {
        let parent = (i > 0).then(|| format!("j{}", i - 1));
        let tilt = Vec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.3;
        let place = if i == 0 {
            Iso3::identity()
        } else {
            Iso3::from_parts(
                nalgebra::Translation3::new(prev_len, 0.0, 0.0),
                Quat::from_scaled_axis(tilt),
            )
        };
        let ball = match kinds {
            Kinds::Ball => true,
            Kinds::Mixed | Kinds::Limb => i % 2 == 0,
            Kinds::Revolute => false,
        };
        let (kind, limit) = if ball {
            let limit = if limits {
                JointLimit::SwingTwist {
                    axis: Vec3::x_axis(),
                    swing: rng.range(0.3, 1.2),
                    twist_min: -rng.range(0.1, 0.8),
                    twist_max: rng.range(0.1, 0.8),
                }
            } else {
                JointLimit::None
            };
            (JointKind::Spherical, limit)
        } else {
            let mut a = Vec3::new(rng.normal(), rng.normal(), rng.normal());
            if let Kinds::Limb = kinds {
                a.x = 0.0;
            }
            let limit = if limits {
                JointLimit::Range {
                    lower: -rng.range(0.2, 2.0),
                    upper: rng.range(0.2, 2.0),
                }
            } else {
                JointLimit::None
            };
            (
                JointKind::Revolute {
                    axis: nalgebra::Unit::new_normalize(a),
                },
                limit,
            )
        };
        b.joint_with_limit(&format!("j{i}"), parent.as_deref(), kind, place, limit);
        prev_len = rng.range(0.2, 1.0);
    }
    b.frame(
        "tip",
        Some(&format!("j{}", n - 1)),
        Iso3::translation(prev_len, 0.0, 0.0),
    );
    b.finish().unwrap()
}

/// Success rate and mean iterations (of the successes) on FK targets of random configurations,
/// each solve starting from the neutral configuration.
pub fn success_rate(solver: &mut dyn Solver, kinds: Kinds) -> (f64, f64, usize) {
    let sizes = [3usize, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30];
    let (mut ok, mut total, mut iters) = (0, 0, 0usize);
    for (si, &n) in sizes.iter().enumerate() {
        for c in 0..3u64 {
            let m = random_chain(n, 1000 * si as u64 + c, kinds, false);
            let mut ws = Workspace::new(&m);
            let tip = m.frame("tip").unwrap();
            let mut p =
                Problem::from_names(&m, "base", &[("tip", Target::Position(Vec3::x()))]).unwrap();
            for t in 0..30u64 {
                forward_kinematics(&m, &m.random(77 + 100 * c + t), &mut ws).unwrap();
                p.set_target(0, Target::Position(ws.frame_position(&m, tip).unwrap()))
                    .unwrap();
                let mut q = m.neutral();
                forward_kinematics(&m, &q, &mut ws).unwrap();
                let start = p.errors(&m, &ws).unwrap().0;
                let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
                // Every solve keeps the best pose it met: never worse than the start.
                assert!(r.position_error <= start, "{} > {start}", r.position_error);
                total += 1;
                if r.status == Status::Converged {
                    assert!(r.position_error <= 1e-4 && r.iterations <= 100);
                    ok += 1;
                    iters += r.iterations;
                }
            }
        }
    }
    (
        ok as f64 / total as f64,
        iters as f64 / ok.max(1) as f64,
        total,
    )
}

/// Every chain pivot on the ray from the base toward `target`, within `tol`.
pub fn on_ray(m: &Model, ws: &Workspace, target: &Vec3, tol: Real) -> bool {
    let dir = target.normalize();
    m.joints().iter().enumerate().all(|(i, _)| {
        let p = ws.world_from_joint[i].translation.vector;
        (p - dir * p.dot(&dir)).norm() < tol && p.dot(&dir) >= -tol
    })
}

/// A small body: free root, left leg (ball hip, hinge knee, ball ankle, `ltoe`), spine (two balls)
/// and two arms (ball shoulder, hinge elbow, ball wrist, `lhand` / `rhand`).
pub fn body(limits: bool) -> Model {
    let mut b = ModelBuilder::new("body");
    let lim = |l: JointLimit| if limits { l } else { JointLimit::None };
    let cone = |s: Real| JointLimit::SwingTwist {
        axis: Vec3::y_axis(),
        swing: s,
        twist_min: -0.5,
        twist_max: 0.5,
    };
    b.joint(
        "root",
        None,
        JointKind::Free,
        Iso3::translation(0.0, 1.0, 0.0),
    );
    b.joint_with_limit(
        "lhip",
        Some("root"),
        JointKind::Spherical,
        Iso3::translation(0.1, -0.05, 0.0),
        lim(cone(1.5)),
    );
    b.joint_with_limit(
        "lknee",
        Some("lhip"),
        JointKind::Revolute {
            axis: Vec3::x_axis(),
        },
        Iso3::translation(0.0, -0.42, 0.0),
        lim(JointLimit::Range {
            lower: 0.0,
            upper: 2.5,
        }),
    );
    b.joint_with_limit(
        "lankle",
        Some("lknee"),
        JointKind::Spherical,
        Iso3::translation(0.0, -0.4, 0.0),
        lim(cone(0.8)),
    );
    b.frame("ltoe", Some("lankle"), Iso3::translation(0.0, -0.06, 0.14));
    b.joint_with_limit(
        "spine",
        Some("root"),
        JointKind::Spherical,
        Iso3::translation(0.0, 0.1, 0.0),
        lim(cone(0.6)),
    );
    b.joint_with_limit(
        "chest",
        Some("spine"),
        JointKind::Spherical,
        Iso3::translation(0.0, 0.25, 0.0),
        lim(cone(0.6)),
    );
    for (side, x) in [("l", 1.0), ("r", -1.0)] {
        b.joint_with_limit(
            &format!("{side}shoulder"),
            Some("chest"),
            JointKind::Spherical,
            Iso3::translation(0.17 * x, 0.15, 0.0),
            lim(cone(2.0)),
        );
        b.joint_with_limit(
            &format!("{side}elbow"),
            Some(&format!("{side}shoulder")),
            JointKind::Revolute {
                axis: Vec3::z_axis(),
            },
            Iso3::translation(0.27 * x, 0.0, 0.0),
            lim(JointLimit::Range {
                lower: -2.5 * x.max(0.0),
                upper: 2.5 * (-x).max(0.0),
            }),
        );
        b.joint_with_limit(
            &format!("{side}wrist"),
            Some(&format!("{side}elbow")),
            JointKind::Spherical,
            Iso3::translation(0.25 * x, 0.0, 0.0),
            lim(cone(1.0)),
        );
        b.frame(
            &format!("{side}hand"),
            Some(&format!("{side}wrist")),
            Iso3::translation(0.08 * x, 0.0, 0.0),
        );
    }
    b.finish().unwrap()
}

/// A configuration `q` of the body with the base frame where it is in `q_base`, and the world
/// positions of `effectors` in it.
pub fn anchored_targets(
    m: &Model,
    base: &str,
    effectors: &[&str],
    q_base: &[Real],
    seed: u64,
) -> Vec<Vec3> {
    let mut ws = Workspace::new(m);
    forward_kinematics(m, q_base, &mut ws).unwrap();
    let base_pose = ws.frame_pose(m, m.frame(base).unwrap()).unwrap();
    let mut q = m.random(seed);
    forward_kinematics(m, &q, &mut ws).unwrap();
    let c = Chain::by_name(m, base, effectors[0]).unwrap();
    anchor_base(m, &mut q, &mut ws, &c, &base_pose).unwrap();
    effectors
        .iter()
        .map(|e| ws.frame_position(m, m.frame(e).unwrap()).unwrap())
        .collect()
}

/// Solves the [`body`] for the effectors `goals` on reachable targets (one set per seed in
/// `seeds`), with at most `max_iterations`, checking every solve (the error never rises, the toe
/// base stays put, limits hold); returns `(solves that ended converged, solves)`.
pub fn solve_body(
    solver: &mut dyn Solver,
    limits: bool,
    goals: &[&str],
    seeds: std::ops::Range<u64>,
    max_iterations: usize,
) -> (usize, usize) {
    let m = body(limits);
    let mut ws = Workspace::new(&m);
    let q0 = m.neutral();
    forward_kinematics(&m, &q0, &mut ws).unwrap();
    let toe = m.frame("ltoe").unwrap();
    let toe_pose = ws.frame_pose(&m, toe).unwrap();
    let gs: Vec<Goal> = goals
        .iter()
        .map(|g| Goal::new(m.frame(g).unwrap(), Target::Position(Vec3::zeros())))
        .collect();
    let mut p = Problem::new(&m, toe, gs, SolveOptions::default()).unwrap();
    p.options.max_iterations = max_iterations;
    let (mut ok, mut total) = (0, 0);
    for seed in seeds {
        for (i, t) in anchored_targets(&m, "ltoe", goals, &q0, seed)
            .into_iter()
            .enumerate()
        {
            p.set_target(i, Target::Position(t)).unwrap();
        }
        let mut q = q0.clone();
        forward_kinematics(&m, &q, &mut ws).unwrap();
        let (_, _, cost0) = p.errors(&m, &ws).unwrap();
        let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
        let mut fresh = Workspace::new(&m);
        forward_kinematics(&m, &q, &mut fresh).unwrap();
        let (_, _, cost) = p.errors(&m, &fresh).unwrap();
        assert!(
            cost <= cost0,
            "seed {seed}: the error rose from {cost0} to {cost}"
        );
        let after = fresh.frame_pose(&m, toe).unwrap();
        assert!(
            (after.translation.vector - toe_pose.translation.vector).norm() < 1e-9
                && angle_of(&(after.rotation * toe_pose.rotation.inverse())) < 1e-9,
            "seed {seed}: the toe moved"
        );
        assert!(m.within_limits(&q, 1e-9).unwrap(), "seed {seed}");
        total += 1;
        ok += usize::from(r.status == Status::Converged);
    }
    (ok, total)
}

/// A chain of ball joints with zero-length bones in it (joints placed at their parent's origin,
/// as BVH files have), from the world frame `base` to `tip`.
pub fn chain_with_zero_bones() -> Model {
    let mut b = ModelBuilder::new("zero");
    b.frame("base", None, Iso3::identity());
    let offsets = [0.0, 0.4, 0.0, 0.0, 0.35, 0.0, 0.3];
    for (i, &l) in offsets.iter().enumerate() {
        let parent = (i > 0).then(|| format!("j{}", i - 1));
        b.joint(
            &format!("j{i}"),
            parent.as_deref(),
            JointKind::Spherical,
            Iso3::translation(0.0, l, 0.0),
        );
    }
    b.frame("tip", Some("j6"), Iso3::translation(0.0, 0.0, 0.0));
    b.finish().unwrap()
}

/// Solves degenerate problems on the zero-bone chain: reachable FK targets (must converge),
/// targets at the base, at a pivot and beyond reach (must stay finite); returns how many of the
/// reachable ones converged.
pub fn degenerate_chain_cases(solver: &mut dyn Solver) -> (usize, usize) {
    let m = chain_with_zero_bones();
    let tip = m.frame("tip").unwrap();
    let mut ws = Workspace::new(&m);
    let mut p = Problem::from_names(&m, "base", &[("tip", Target::Position(Vec3::x()))]).unwrap();
    let (mut ok, mut total) = (0, 0);
    for seed in 0..50 {
        forward_kinematics(&m, &m.random(seed), &mut ws).unwrap();
        let t = ws.frame_position(&m, tip).unwrap();
        for (target, reachable) in [
            (t, true),
            (Vec3::zeros(), false),
            (Vec3::new(0.0, 0.4, 0.0), false),
            (t * 10.0, false),
        ] {
            p.set_target(0, Target::Position(target)).unwrap();
            for start in [m.neutral(), m.random(seed + 100)] {
                let mut q = start;
                let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
                assert!(q.iter().all(|x| x.is_finite()), "seed {seed}: {q:?}");
                assert!(r.position_error.is_finite());
                if reachable {
                    total += 1;
                    ok += usize::from(r.status == Status::Converged);
                }
            }
        }
    }
    (ok, total)
}

/// A serial chain of `n` ball joints from the world frame `base` (its root joint the chain's
/// first joint), bones `len` along y, no limits, ending at the frame `tip`.
pub fn uniform_chain(n: usize, len: Real) -> Model {
    let mut b = ModelBuilder::new("long");
    b.frame("base", None, Iso3::identity());
    for i in 0..n {
        let parent = (i > 0).then(|| format!("j{}", i - 1));
        let offset = if i == 0 { 0.0 } else { len };
        b.joint(
            &format!("j{i}"),
            parent.as_deref(),
            JointKind::Spherical,
            Iso3::translation(0.0, offset, 0.0),
        );
    }
    b.frame(
        "tip",
        Some(&format!("j{}", n - 1)),
        Iso3::translation(0.0, len, 0.0),
    );
    b.finish().unwrap()
}

/// Every joint of a ball chain turned by the same small rotation: a gentle helix.
pub fn bent(m: &Model) -> Vec<Real> {
    let mut q = m.neutral();
    let r = Quat::from_scaled_axis(Vec3::new(0.05, 0.0, 0.03));
    for j in m.joints() {
        q[j.q_index..j.q_index + 4].copy_from_slice(r.coords.as_slice());
    }
    q
}

/// Reachable points of the 100-bone, 10 m chain of [`uniform_chain`].
pub const LONG_CHAIN_TARGETS: [[Real; 3]; 3] =
    [[3.0, 4.0, 2.0], [-5.0, 3.0, 1.0], [2.0, -6.0, 3.0]];

/// Solves the 100-bone chain for each of [`LONG_CHAIN_TARGETS`] from a straight and a bent
/// start with `max_iterations`, and checks by forward kinematics of the returned pose that the
/// tip is within the default tolerance.
pub fn long_chain_converges(solver: &mut dyn Solver, max_iterations: usize) {
    let m = uniform_chain(100, 0.1);
    let tip = m.frame("tip").unwrap();
    let mut ws = Workspace::new(&m);
    for t in LONG_CHAIN_TARGETS {
        let target = Vec3::new(t[0], t[1], t[2]);
        let mut p = Problem::from_names(&m, "base", &[("tip", Target::Position(target))]).unwrap();
        p.options.max_iterations = max_iterations;
        for (name, start) in [("straight", m.neutral()), ("bent", bent(&m))] {
            let mut q = start;
            let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
            let mut fresh = Workspace::new(&m);
            forward_kinematics(&m, &q, &mut fresh).unwrap();
            let e = (fresh.frame_position(&m, tip).unwrap() - target).norm();
            println!(
                "{target:?} from {name}: {:?} in {} iterations, {e:.1e}",
                r.status, r.iterations
            );
            assert!(
                e <= p.options.position_tolerance,
                "{target:?} from {name}: {r:?}, {e}"
            );
            assert_eq!(r.status, Status::Converged, "{target:?} from {name}");
        }
    }
}

/// A serial chain of `n` ball joints with random bone lengths (the FABRIK paper's setting), from the
/// world frame `base` to the frame `tip`: the random chains of `sinew bench`.
pub fn ball_chain(n: usize, seed: u64) -> Model {
    let mut rng = Rng::new(seed);
    let mut b = ModelBuilder::new(format!("chain{n}"));
    b.frame("base", None, Iso3::identity());
    let mut parent: Option<String> = None;
    for i in 0..n {
        let name = format!("j{i}");
        let len = if i == 0 { 0.0 } else { rng.range(0.5, 1.5) };
        b.joint(
            &name,
            parent.as_deref(),
            JointKind::Spherical,
            Iso3::translation(0.0, len, 0.0),
        );
        parent = Some(name);
    }
    b.frame("tip", parent.as_deref(), Iso3::translation(0.0, 1.0, 0.0));
    b.finish().expect("a valid chain")
}

/// Orientation goals (a whole pose, then the rotation alone) for the tip of 20 random 7-joint
/// ball chains, each solved from the neutral pose with at most `max_iterations`; every solve
/// reported converged is checked by forward kinematics (within 1e-4 rad, within the iteration
/// limit). Returns `(converged, solves)`.
pub fn orientation_goals(solver: &mut dyn Solver, max_iterations: usize) -> (usize, usize) {
    let (mut ok, mut total) = (0, 0);
    for seed in 0..20 {
        let m = random_chain(7, 500 + seed, Kinds::Ball, false);
        let tip = m.frame("tip").unwrap();
        let mut ws = Workspace::new(&m);
        forward_kinematics(&m, &m.random(seed), &mut ws).unwrap();
        let pose = ws.frame_pose(&m, tip).unwrap();
        for target in [Target::Pose(pose), Target::Orientation(pose.rotation)] {
            let mut p = Problem::from_names(&m, "base", &[("tip", target)]).unwrap();
            p.options.max_iterations = max_iterations;
            let mut q = m.neutral();
            let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
            total += 1;
            if r.status == Status::Converged {
                ok += 1;
                let x = ws.frame_pose(&m, tip).unwrap();
                assert!(angle_of(&(x.rotation * pose.rotation.inverse())) <= 1e-4);
                assert!(r.iterations <= max_iterations);
            }
        }
    }
    (ok, total)
}

/// One solve toward `target` on a random limited chain of `n` joints (`mixed`: hinges among
/// the balls) from a random start: the result must be within the limits and finite. `Err` says
/// what failed.
pub fn limits_hold(
    solver: &mut dyn Solver,
    seed: u64,
    n: usize,
    target: Vec3,
    mixed: bool,
) -> Result<(), String> {
    let kinds = if mixed { Kinds::Mixed } else { Kinds::Ball };
    let m = random_chain(n, seed, kinds, true);
    let p = Problem::from_names(&m, "base", &[("tip", Target::Position(target))]).unwrap();
    let mut ws = Workspace::new(&m);
    let mut q = m.random(seed + 1);
    let r = solver.solve(&m, &p, &mut ws, &mut q).unwrap();
    if !m.within_limits(&q, 1e-9).unwrap() {
        return Err(format!("limits broken: {q:?}"));
    }
    if !q.iter().all(|v| v.is_finite()) || !r.position_error.is_finite() {
        return Err(format!("not finite: {q:?}, error {}", r.position_error));
    }
    Ok(())
}

/// `n` revolute joints about z in a row, each link 1 long (the first at the origin), and a
/// `tip` frame one link past the last joint. Frames: the joints' own (ids 0..n), then `tip`.
pub fn planar(n: usize) -> Model {
    let mut b = ModelBuilder::new("planar");
    let z = JointKind::Revolute {
        axis: Vec3::z_axis(),
    };
    for i in 0..n {
        let parent = (i > 0).then(|| format!("j{}", i - 1));
        let at = if i == 0 {
            Iso3::identity()
        } else {
            Iso3::translation(1.0, 0.0, 0.0)
        };
        b.joint(&format!("j{i}"), parent.as_deref(), z.clone(), at);
    }
    b.frame(
        "tip",
        Some(&format!("j{}", n - 1)),
        Iso3::translation(1.0, 0.0, 0.0),
    );
    b.finish().unwrap()
}

/// A free root, a ball joint (`ball`) one unit up the y axis from it and a hinge about x
/// (`hinge`) one unit above that: nq = 7 + 4 + 1.
pub fn root_ball_hinge() -> Model {
    let mut b = ModelBuilder::new("root-ball-hinge");
    b.joint("root", None, JointKind::Free, Iso3::identity());
    b.joint(
        "ball",
        Some("root"),
        JointKind::Spherical,
        Iso3::translation(0.0, 1.0, 0.0),
    );
    b.joint(
        "hinge",
        Some("ball"),
        JointKind::Revolute {
            axis: Vec3::x_axis(),
        },
        Iso3::translation(0.0, 1.0, 0.0),
    );
    b.finish().unwrap()
}
