//! The hard pairs along a step's path: a capsule that passes through another within one step,
//! clear of it at both ends, is caught.
//!
//! # Why it is sound
//!
//! A pair's signed distance `d = |seg_i, seg_j| - r_i - r_j` changes by at most the largest
//! displacement of a point of either segment (the segments' distance is a minimum over pairs
//! of points, each of which moves by at most that much; the radii are fixed), and it is the
//! same in any frame, so displacements are measured in the body of the pair's nearest common
//! moving ancestor (the joints above it move both capsules alike). Along the step's path
//! `q(s) = q0 ⊕ s v` ([`StepPath`]) each joint `k` below that body turns at the constant rate
//! `w_k = |v_k|` (a ball or free joint's rotation vector's length) about an axis through its
//! origin `o_k`, and a prismatic or free joint translates at `t_k = |v_k|`; so, relative to
//! the body above `k`, a point `p` below `k` moves at most at `sum (w_k |p - o_k| + t_k)` per
//! unit of `s` over the joints from `k` down. `|p - o_k|` itself changes only by the motion
//! below `k`, so, the capsule's farthest end at the start taken for `p` (a segment's farthest
//! point from a point is an end), from the frame up:
//!
//! `M_0 = 0`, `M_{l+1} = M_l + w_k (max(|a - o_k|, |b - o_k|) + M_l) + t_k`
//!
//! bounds the motion of every point of the capsule relative to the body above its `l`-th
//! moving joint over the whole step, and `mu = M_i + M_j` (each over the joints not shared)
//! bounds `|d(s) - d(s')| <= mu |s - s'|`. Between two points of the path with distances
//! `d_a`, `d_b`, `|s_b - s_a| = h`, then `d >= (d_a + d_b - h mu) / 2` all along, so
//! `d_a + d_b - 2 f >= h mu` proves that the pair never went below `f` there.
//!
//! # What it checks
//!
//! Each pair is held above its floor `f = min(d0, d1, 0) - tol` over the whole step (`d0`,
//! `d1` its distances at the two ends): a pair clear at both ends never deeper than `tol`, a
//! pair overlapping at an end (the end check's to allow: no deeper than the deepest pair at the
//! start) never deeper on the way than at its deeper end by more than `tol`, so that a capsule
//! already in another cannot pass through its axis and out again in one step. A pair is proved
//! from its two ends' distances when it can be (most pairs: by their bounding spheres alone, or
//! by `mu <= 2 tol` before any distance is taken); the few left (at most [`MAX_SWEPT`]; more
//! make the check fail) are measured at `N` evenly spaced points between (`N = ceil(mu / tol)`,
//! 2 to [`MAX_SAMPLES`]) and proved interval by interval. A point of the path where a pair is
//! below its floor, or an interval the bound cannot prove, fails the check: the engine halves
//! the step. `tol` is half
//! the thinner capsule's radius, at least the hard pairs' buffer: a pass through the other
//! capsule's axis goes `r_i + r_j` deep, far below it; grazing a capsule's surface between two
//! clear ends by less than `tol` is let through (so that a hand sliding along the chest at
//! the buffer's distance is not stopped by a bound that cannot tell sliding from entering).

use super::{Clearance, closest_segments};
use crate::kinematics::Workspace;
use crate::math::{Real, Vec3};
use crate::model::{JointKind, Model};
use crate::task::StepPath;

/// Most pairs measured between the ends of one step; a step that leaves more unproved fails.
const MAX_SWEPT: usize = 16;
/// Most points measured between the ends of one step.
const MAX_SAMPLES: usize = 16;

/// A pair the ends did not prove: its index, motion bound, the depth it may not go below, and
/// the distance at the last point measured.
#[derive(Clone, Copy)]
struct Swept {
    pair: usize,
    mu: Real,
    floor: Real,
    last: Real,
}

impl Clearance {
    /// [`Inequalities::path_clear`](crate::task::Inequalities::path_clear) for the hard pairs
    /// (see the [module docs](self)).
    pub(super) fn sweep_clear(&self, model: &Model, path: &mut StepPath<'_>) -> bool {
        let Some(hard) = self.hard else {
            return true;
        };
        // Every capsule's motion bounds, from its frame up, into the path's scratch.
        let total = self.caps.last().map_or(0, |c| c.at + c.chain.len());
        let v = path.v;
        let start = path.start;
        let work = &mut *path.work;
        work.clear();
        work.resize(total, 0.0);
        // The largest bound, and the smallest tolerance any pair can have.
        let (mut most, mut thinnest): (Real, Real) = (0.0, Real::INFINITY);
        for &c in &self.paired {
            let cap = &self.caps[c];
            thinnest = thinnest.min(cap.radius);
            let mut ends = None;
            let mut m: Real = 0.0;
            for (l, &j) in cap.chain.iter().enumerate() {
                let joint = model.joint_at(j);
                let k = joint.v_index;
                let norm3 = |i: usize| Vec3::new(v[i], v[i + 1], v[i + 2]).norm();
                let (w, t) = match joint.kind {
                    JointKind::Revolute { .. } => (v[k].abs(), 0.0),
                    JointKind::Prismatic { .. } => (0.0, v[k].abs()),
                    JointKind::Spherical => (norm3(k), 0.0),
                    JointKind::Free => (norm3(k + 3), norm3(k)),
                    JointKind::Fixed => (0.0, 0.0),
                };
                if w > 0.0 {
                    let (a, b) = *ends.get_or_insert_with(|| self.world(model, start, c));
                    let o = start.world_from_joint[j.0].translation.vector;
                    let r = (a - o).norm().max((b - o).norm());
                    m += w * (r + m);
                }
                m += t;
                work[cap.at + l] = m;
            }
            most = most.max(m);
        }
        // Every pair's mu is at most 2 most, and its tolerance at least the floor: all proved
        // (d >= (d0 + d1 - mu) / 2 >= min(d0, d1) - tol all along).
        if most <= (0.5 * thinnest).max(hard.buffer) {
            return true;
        }
        let ends0 = self.paired_ends(model, start);
        let motion = |c: usize, joints: usize| {
            if joints == 0 {
                0.0
            } else {
                work[self.caps[c].at + joints - 1]
            }
        };
        let end = path.end;
        let mut ends1 = None;
        let mut swept = [Swept {
            pair: 0,
            mu: 0.0,
            floor: 0.0,
            last: 0.0,
        }; MAX_SWEPT];
        let mut count = 0;
        let mut samples = 2;
        for (k, p) in self.pairs.iter().enumerate() {
            let (ci, cj) = (&self.caps[p.i], &self.caps[p.j]);
            let mu = motion(p.i, p.joints_i.len()) + motion(p.j, p.joints_j.len());
            let tol = (0.5 * ci.radius.min(cj.radius)).max(hard.buffer);
            // mu <= 2 tol: proved, as above.
            if mu <= 2.0 * tol {
                continue;
            }
            let ends1 = ends1.get_or_insert_with(|| self.paired_ends(model, end));
            let (a0, b0) = (ends0[p.i], ends0[p.j]);
            let (a1, b1) = (ends1[p.i], ends1[p.j]);
            // The bounding spheres' distances are lower bounds of the pair's: this proves the
            // pair no deeper than tol, at most its floor.
            let reach = ci.bound + cj.bound;
            let sphere =
                |x: (Vec3, Vec3), y: (Vec3, Vec3)| (0.5 * (x.0 + x.1 - y.0 - y.1)).norm() - reach;
            if sphere(a0, b0) + sphere(a1, b1) + 2.0 * tol >= mu {
                continue;
            }
            let dist = |x: (Vec3, Vec3), y: (Vec3, Vec3)| {
                closest_segments(&x.0, &x.1, &y.0, &y.1).distance - ci.radius - cj.radius
            };
            let (d0, d1) = (dist(a0, b0), dist(a1, b1));
            // A pair overlapping at an end (the end check's to allow) may not go deeper on the
            // way than at its deeper end, by more than the tolerance.
            let floor = d0.min(d1).min(0.0) - tol;
            if d0 + d1 - 2.0 * floor >= mu {
                continue;
            }
            if count == MAX_SWEPT {
                return false;
            }
            swept[count] = Swept {
                pair: k,
                mu,
                floor,
                last: d0,
            };
            count += 1;
            samples = samples.max((mu / tol).ceil().min(MAX_SAMPLES as Real) as usize);
        }
        if count == 0 {
            return true;
        }
        let h = 1.0 / samples as Real;
        for i in 1..=samples {
            let ws: &Workspace = if i < samples {
                path.pose_at(i as Real * h)
            } else {
                end
            };
            for sw in &mut swept[..count] {
                let d = self.pair_distance(model, ws, sw.pair).0;
                if d < sw.floor || sw.last + d - 2.0 * sw.floor < h * sw.mu {
                    return false;
                }
                sw.last = d;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::{Capsule, CapsuleSet, ClearanceOptions, HardPairs};
    use crate::io::urdf::{UrdfOptions, parse_urdf};
    use crate::kinematics::forward_kinematics;
    use crate::math::Rng;
    use crate::solver::{Problem, SolveOptions};
    use crate::task::goal::{Goal, Target};

    /// Two revolute joints about z (the second 0.5 along the first link) and a post standing
    /// on the base at `post` (radius 0.03), with a capsule along each link (radius 0.02).
    fn arm(post: Vec3) -> (Model, Clearance) {
        let joint = |name: &str, parent: &str, child: &str, x: f64| {
            format!(
                r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
                <origin xyz="{x} 0 0"/><axis xyz="0 0 1"/>
                <limit lower="-3.1" upper="3.1" effort="1" velocity="1"/></joint>"#
            )
        };
        let xml = format!(
            r#"<robot name="post"><link name="base"/><link name="l1"/><link name="l2"/>{}{}</robot>"#,
            joint("j1", "base", "l1", 0.0),
            joint("j2", "l1", "l2", 0.5)
        );
        let model = parse_urdf(&xml, &UrdfOptions::default()).unwrap().model;
        let f = |n: &str| model.frame(n).unwrap();
        let cap = |name: &str, frame: &str, a: Vec3, b: Vec3, radius: Real| Capsule {
            name: name.into(),
            frame: f(frame),
            a,
            b,
            radius,
        };
        let set = CapsuleSet {
            capsules: vec![
                cap("post", "base", post - Vec3::z(), post + Vec3::z(), 0.03),
                cap(
                    "upper",
                    "l1",
                    Vec3::new(0.1, 0.0, 0.0),
                    Vec3::new(0.5, 0.0, 0.0),
                    0.02,
                ),
                cap("fore", "l2", Vec3::zeros(), Vec3::new(0.4, 0.0, 0.0), 0.02),
            ],
            pairs: vec![(0, 1), (0, 2)],
            left_out: Vec::new(),
        };
        let goal = Goal::new(f("l2"), Target::Position(Vec3::new(0.9, 0.0, 0.0)));
        let problem = Problem::new(&model, f("base"), vec![goal], SolveOptions::default()).unwrap();
        let c = Clearance::new(&model, &problem, &set, &[], ClearanceOptions::default())
            .and_then(|c| {
                c.with_hard_pairs(Some(HardPairs {
                    near: 0.01,
                    buffer: 0.001,
                }))
            })
            .unwrap();
        (model, c)
    }

    /// The path check of the step from `q0` to `q1`, and the deepest the pairs go along it by
    /// dense sampling (the capsule distances at 2000 points of the path).
    fn check(model: &Model, c: &Clearance, q0: &[Real], q1: &[Real]) -> (bool, Real) {
        let (mut w0, mut w1) = (Workspace::new(model), Workspace::new(model));
        forward_kinematics(model, q0, &mut w0).unwrap();
        forward_kinematics(model, q1, &mut w1).unwrap();
        let mut v = vec![0.0; model.nv()];
        model.difference_at(q0, q1, &mut v);
        let (mut q, mut ws, mut work) = (q0.to_vec(), Workspace::new(model), Vec::new());
        let mut path = StepPath {
            model,
            start: &w0,
            end: &w1,
            q_start: q0,
            v: &v,
            q: &mut q,
            ws: &mut ws,
            work: &mut work,
        };
        let clear = c.sweep_clear(model, &mut path);
        let mut deepest = Real::INFINITY;
        for i in 0..=2000 {
            let w = path.pose_at(i as Real / 2000.0);
            deepest = deepest.min(c.min_pair_distance(model, w));
        }
        (clear, deepest)
    }

    #[test]
    fn a_link_swept_through_a_post_between_two_clear_poses_is_caught() {
        // The post at 15 degrees, 0.3 from the first joint; the arm turns from 0 to 40 degrees,
        // the upper link's capsule through the post's axis. Both ends are clear.
        let a = 15f64.to_radians();
        let (model, c) = arm(Vec3::new(0.3 * a.cos(), 0.3 * a.sin(), 0.0));
        let (q0, q1) = ([0.0, 0.0], [40f64.to_radians(), 0.0]);
        let mut ws = Workspace::new(&model);
        for q in [&q0, &q1] {
            forward_kinematics(&model, q, &mut ws).unwrap();
            assert!(c.min_pair_distance(&model, &ws) > 0.0);
        }
        let (clear, deepest) = check(&model, &c, &q0, &q1);
        assert!(deepest < -0.04, "the path goes {deepest} deep");
        assert!(!clear);
        // A step away from the post, as long: clear.
        let (clear, deepest) = check(&model, &c, &q0, &[-40f64.to_radians(), 0.0]);
        assert!(deepest > 0.0 && clear);
    }

    #[test]
    fn a_pair_overlapping_at_the_start_may_not_pass_deeper_along_the_step() {
        // The post on the first link's line, 0.3 out: the upper link's capsule (0.1 to 0.5 out,
        // radius 0.02) overlaps the post (radius 0.03) at every small angle, its signed
        // distance at angle t being 0.3 |sin t| - 0.05 (plane geometry: the post's axis is
        // 0.3 |sin t| from the link's axis, within its ends).
        let (model, c) = arm(Vec3::new(0.3, 0.0, 0.0));
        let d = |t: Real| 0.3 * t.sin().abs() - 0.05;
        let t = 0.1;
        let mut ws = Workspace::new(&model);
        for q in [[-t, 0.0], [t, 0.0]] {
            forward_kinematics(&model, &q, &mut ws).unwrap();
            assert!((c.min_pair_distance(&model, &ws) - d(q[0])).abs() < 1e-12);
        }
        // From -0.1 to 0.1 rad: as deep at both ends (0.02), 0.05 deep on the way, deeper than
        // the ends by more than the tolerance (half the thinner radius, 0.01).
        let (clear, deepest) = check(&model, &c, &[-t, 0.0], &[t, 0.0]);
        assert!((deepest - d(0.0)).abs() < 1e-6, "{deepest}");
        assert!(deepest < d(t) - 0.01);
        assert!(
            !clear,
            "a step through the post from an overlap was let through"
        );
        // Out of the post from the same start, as far: clear.
        let (clear, deepest) = check(&model, &c, &[-t, 0.0], &[-3.0 * t, 0.0]);
        assert!(deepest >= d(-t) - 1e-9, "{deepest}");
        assert!(clear, "a step out of the post was refused");
    }

    #[test]
    fn a_path_called_clear_never_goes_deeper_than_the_tolerance() {
        // Random steps of both joints around a post; whenever the check passes a step, the
        // pairs along its whole path are no deeper than half the thinner radius (0.01) below
        // the deeper end (or zero, when both ends are clear).
        let mut rng = Rng::new(5);
        let mut passed = [(0, 0); 2];
        for trial in 0..400 {
            let a = rng.range(-1.0, 1.0);
            let r = rng.range(0.15, 0.8);
            let (model, c) = arm(Vec3::new(r * a.cos(), r * a.sin(), 0.0));
            let q0 = [rng.range(-3.0, 3.0), rng.range(-3.0, 3.0)];
            let s = if trial % 2 == 0 { 0.2 } else { 1.5 };
            let q1 = [q0[0] + rng.range(-s, s), q0[1] + rng.range(-s, s)];
            let mut ws = Workspace::new(&model);
            let [e0, e1] = [&q0, &q1].map(|q| {
                forward_kinematics(&model, &q[..], &mut ws).unwrap();
                c.min_pair_distance(&model, &ws)
            });
            let (clear, deepest) = check(&model, &c, &q0, &q1);
            // Each pair no deeper than its deeper end (or zero) less the tolerance: over the
            // pairs, no deeper than the deepest end.
            let floor = e0.min(e1).min(0.0) - 0.01 - 1e-9;
            let overlapping = e0.min(e1) < 0.0;
            if clear {
                passed[overlapping as usize].0 += 1;
                assert!(
                    deepest >= floor,
                    "trial {trial}: {deepest} deep, ends {e0}, {e1}"
                );
            } else {
                passed[overlapping as usize].1 += 1;
            }
        }
        // Both outcomes came up often enough, from clear ends and from overlapping ones, for
        // the check to mean something.
        assert!(passed.iter().all(|p| p.0 > 5 && p.1 > 5), "{passed:?}");
        assert!(passed[0].0 > 50, "{passed:?}");
    }
}
