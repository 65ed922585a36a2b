//! The clearance constraints as a task of the solve engine: one-sided rows on capsule distances
//! and heights, kept by an active set.

use super::{CapsuleSet, CollisionError, closest_segments, finite_nonneg};
use crate::kinematics::{Workspace, joint_columns_at};
use crate::math::{Real, Vec3};
use crate::model::{Chain, Direction, FrameId, JointId, Model};
use crate::solver::Problem;
use crate::task::{Inequalities, NO_COLUMN, Task};
use nalgebra as na;

mod sweep;

/// Largest [`ClearanceOptions::max_active`].
pub const MAX_ACTIVE: usize = 32;
/// Most capsules a [`Clearance`] takes (their world ends are kept on the stack while rows are
/// evaluated).
pub const MAX_CAPSULES: usize = 128;

/// Options of [`Clearance`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClearanceOptions {
    /// Capsule pairs are held at least this far apart [model units] (default 0.01).
    pub pair_margin: Real,
    /// Feet are held at least this far above the ground (default 0.001).
    pub ground_margin: Real,
    /// The ground's height along `up` (default 0).
    pub ground: Real,
    /// The world's up direction (unit; default +z).
    pub up: Vec3,
    /// Weight of a row [1/model unit] (default 10).
    pub weight: Real,
    /// Priority level of the rows (default 0: before goals of level 1 and later).
    pub priority: u8,
    /// Most rows active at once (1..=32, default 12): the task has this many rows, filled with
    /// the constraints that are most violated.
    pub max_active: usize,
}

impl Default for ClearanceOptions {
    fn default() -> Self {
        ClearanceOptions {
            pair_margin: 0.01,
            ground_margin: 0.001,
            ground: 0.0,
            up: Vec3::z(),
            weight: 10.0,
            priority: 0,
            max_active: 12,
        }
    }
}

#[derive(Clone, Debug)]
struct Cap {
    frame: FrameId,
    a: Vec3,
    b: Vec3,
    radius: Real,
    /// The radius of the sphere about the capsule's midpoint that holds it.
    bound: Real,
    /// The moving joints above its frame, the nearest first, up to the last one some pair does
    /// not share, and where their motion bounds start in the path check's scratch ([`sweep`]).
    chain: Vec<JointId>,
    at: usize,
}

#[derive(Clone, Debug)]
struct PairRow {
    i: usize,
    j: usize,
    /// The moving joints above `i`'s frame and not above `j`'s, and the other way round (their
    /// common ancestors move both alike and leave the distance as it is).
    joints_i: Vec<JointId>,
    joints_j: Vec<JointId>,
}

#[derive(Clone, Debug)]
struct FootRow {
    cap: usize,
    /// From the problem's base to the capsule's frame.
    chain: Chain,
}

/// Self-collision and ground clearance as one-sided constraints of a solve: "capsules `a`, `b`
/// at least `pair_margin` apart" for each pair of a [`CapsuleSet`], and "the lowest point of each
/// foot capsule at least `ground_margin` above the ground".
///
/// # How the solver keeps them
///
/// The task has `max_active` rows. At each linearisation (kinematics current) every constraint
/// is measured (pairs first by their bounding spheres, the exact segment distance only for
/// those that could be within the margin); a constraint is *active* when its value is below its
/// margin, and the most violated active ones fill the rows, each with the residual
/// `w (value - margin)` (negative) and the exact gradient of the value (the capsule distance's
/// from the geometric Jacobians of its two closest points, `n · (J_a - J_b)`, `n` the unit
/// vector between them; a height's from the chain from the problem's base). Rows not filled
/// are zero. So a constraint enters when violated or within its margin, is pushed back to its
/// margin, and leaves once it is met: it never pulls a body toward another.
///
/// At priority level 0 with the goals at level 1 or later (the default `priority` is 0, so set
/// the goals' [`Goal::priority`](crate::task::goal::Goal::priority) to 1), the differential engine
/// serves the active rows first and the goals only in their null space, and its cost weights
/// level 0 by 1e4 over the next, so a Levenberg-Marquardt step that would cut into a capsule is
/// rejected and shortened: the margins are what keep a step from reaching zero distance. On
/// one level with the goals they are a penalty of weight `weight`, not a hard bound.
///
/// With [`Clearance::with_hard_pairs`] the pairs are also hard constraints of the step
/// ([`HardPairs`], [`Inequalities`]): every step is kept within the box and the linearised
/// distances of the pairs near contact (the damped least-squares rules on one level minimise
/// their model there, the other rules and levels take the nearest step there), and a
/// trial pose that leaves a pair overlapping (deeper than the start) is shortened, never taken;
/// the rows are then a soft margin above the hard zero.
///
/// With hard pairs, a trial is also checked along the straight path from the step's start
/// (`sweep`, [`Inequalities::path_clear`]): a capsule that would pass through another within
/// one step, clear of it at both ends, is caught (proved clear, or found deeper than half the
/// thinner capsule's radius, from a bound on how fast each capsule can move along the path),
/// and the step is shortened.
///
/// What it cannot do: without hard pairs, a step so long that a capsule passes wholly through
/// another in one iteration is not seen (the rows see only the pose they are linearised at);
/// the engine's per-step limit and the acceptance test make that rare, not impossible (with
/// hard pairs, the engine's escapes from a stall go through the same end and path checks as a
/// step). More than `max_active`
/// violated constraints at once: the least violated wait for a later iteration.
#[derive(Clone, Debug)]
pub struct Clearance {
    caps: Vec<Cap>,
    pairs: Vec<PairRow>,
    /// The capsules some pair uses (each once).
    paired: Vec<usize>,
    feet: Vec<FootRow>,
    options: ClearanceOptions,
    /// The pairs as hard constraints too ([`Clearance::with_hard_pairs`]).
    hard: Option<HardPairs>,
    model_name: String,
    nv: usize,
    frames: usize,
}

/// The capsule pairs of a [`Clearance`] as hard inequality constraints of the step
/// ([`Inequalities`]): a pair closer than `near` at the pose a step starts from enters the step
/// as `d + grad d . dq >= buffer`, `d` the pair's signed distance and `grad d` its gradient
/// (the unit vector between the closest points times the difference of their Jacobians).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HardPairs {
    /// Pairs closer than this enter the step [model units].
    pub near: Real,
    /// The linearised distance is held at least this far above zero (at most `near`), so that
    /// the curvature the linearisation misses rarely takes the true distance below zero
    /// [model units].
    pub buffer: Real,
}

/// One candidate row: its violation (value - margin, negative) and which constraint.
#[derive(Clone, Copy)]
enum Which {
    Pair(usize),
    Foot(usize),
}

impl Clearance {
    /// The constraints of `set`'s pairs, and of its capsules on the `feet` frames against the
    /// ground, for `problem` on `model` (the feet's heights are differentiated along the chains
    /// from the problem's base, as its goals are). Errors: a bad option, a foot frame without a
    /// capsule, a chain the problem's base cannot hold.
    pub fn new(
        model: &Model,
        problem: &Problem,
        set: &CapsuleSet,
        feet: &[FrameId],
        options: ClearanceOptions,
    ) -> Result<Clearance, CollisionError> {
        finite_nonneg("pair_margin", options.pair_margin)?;
        finite_nonneg("ground_margin", options.ground_margin)?;
        finite_nonneg("weight", options.weight)?;
        if !options.ground.is_finite() {
            return Err(CollisionError::BadValue {
                what: "ground".into(),
                value: options.ground,
            });
        }
        let n = options.up.norm();
        if !(n.is_finite() && n > 1e-12) {
            return Err(CollisionError::BadValue {
                what: "up (a non-zero vector)".into(),
                value: n,
            });
        }
        if !(1..=MAX_ACTIVE).contains(&options.max_active) {
            return Err(CollisionError::BadValue {
                what: format!("max_active (1..={MAX_ACTIVE})"),
                value: options.max_active as Real,
            });
        }
        set.check(model)?;
        if set.capsules.len() > MAX_CAPSULES {
            return Err(CollisionError::BadValue {
                what: format!("the number of capsules (at most {MAX_CAPSULES})"),
                value: set.capsules.len() as Real,
            });
        }
        let options = ClearanceOptions {
            up: options.up / n,
            ..options
        };
        let ancestors = |f: FrameId| {
            let mut out = Vec::new();
            let mut j = model.frame_at(f).joint;
            while let Some(id) = j {
                if model.joint_at(id).kind.nv() > 0 {
                    out.push(id);
                }
                j = model.joint_at(id).parent;
            }
            out
        };
        let mut caps: Vec<Cap> = set
            .capsules
            .iter()
            .map(|c| Cap {
                frame: c.frame,
                a: c.a,
                b: c.b,
                radius: c.radius,
                bound: 0.5 * (c.b - c.a).norm() + c.radius,
                chain: ancestors(c.frame),
                at: 0,
            })
            .collect();
        let pairs: Vec<PairRow> = set
            .pairs
            .iter()
            .map(|&(i, j)| {
                let ai = ancestors(set.capsules[i].frame);
                let aj = ancestors(set.capsules[j].frame);
                PairRow {
                    i,
                    j,
                    joints_i: ai.iter().filter(|x| !aj.contains(x)).copied().collect(),
                    joints_j: aj.iter().filter(|x| !ai.contains(x)).copied().collect(),
                }
            })
            .collect();
        // Each capsule's chain up to the last joint some pair does not share (the joints above
        // move every pair of it alike), and its place in the path check's scratch.
        let mut need = vec![0; caps.len()];
        for p in &pairs {
            need[p.i] = need[p.i].max(p.joints_i.len());
            need[p.j] = need[p.j].max(p.joints_j.len());
        }
        let mut at = 0;
        for (c, n) in caps.iter_mut().zip(need) {
            c.chain.truncate(n);
            c.at = at;
            at += n;
        }
        let mut foot_rows = Vec::new();
        for &f in feet {
            if f.0 >= model.frames().len() {
                return Err(CollisionError::NoFootCapsule(format!("#{}", f.0)));
            }
            let caps: Vec<usize> = set.on_frame(f).collect();
            if caps.is_empty() {
                return Err(CollisionError::NoFootCapsule(
                    model.frame_at(f).name.clone(),
                ));
            }
            let chain = Chain::with_hold(model, problem.base(), f, problem.base_hold())?;
            for cap in caps {
                foot_rows.push(FootRow {
                    cap,
                    chain: chain.clone(),
                });
            }
        }
        let mut paired: Vec<usize> = set.pairs.iter().flat_map(|&(i, j)| [i, j]).collect();
        paired.sort_unstable();
        paired.dedup();
        Ok(Clearance {
            caps,
            pairs,
            paired,
            feet: foot_rows,
            options,
            hard: None,
            model_name: model.name().to_string(),
            nv: model.nv(),
            frames: model.frames().len(),
        })
    }

    /// The options (with `up` made unit).
    pub fn options(&self) -> &ClearanceOptions {
        &self.options
    }

    #[inline]
    fn world(&self, model: &Model, ws: &Workspace, c: usize) -> (Vec3, Vec3) {
        let cap = &self.caps[c];
        super::ends_at(model, ws, cap.frame, &cap.a, &cap.b)
    }

    /// Signed distance of pair `k` and its two closest points (kinematics current).
    fn pair_distance(&self, model: &Model, ws: &Workspace, k: usize) -> (Real, Vec3, Vec3) {
        let p = &self.pairs[k];
        let (a1, b1) = self.world(model, ws, p.i);
        let (a2, b2) = self.world(model, ws, p.j);
        let c = closest_segments(&a1, &b1, &a2, &b2);
        (
            c.distance - self.caps[p.i].radius - self.caps[p.j].radius,
            c.c1,
            c.c2,
        )
    }

    /// Height of foot row `k`'s lowest point above the ground, and the capsule end it is at.
    fn foot_height(&self, model: &Model, ws: &Workspace, k: usize) -> (Real, Vec3) {
        let c = self.feet[k].cap;
        let (a, b) = self.world(model, ws, c);
        let up = self.options.up;
        let p = if up.dot(&a) <= up.dot(&b) { a } else { b };
        (up.dot(&p) - self.caps[c].radius - self.options.ground, p)
    }

    /// The smallest signed distance over the pairs (kinematics current), `INFINITY` without
    /// pairs.
    pub fn min_pair_distance(&self, model: &Model, ws: &Workspace) -> Real {
        (0..self.pairs.len())
            .map(|k| self.pair_distance(model, ws, k).0)
            .fold(Real::INFINITY, Real::min)
    }

    /// The deepest overlap over the pairs (kinematics current): the most negative signed pair
    /// distance, or 0 when no pair overlaps. Pairs whose bounding spheres are apart are not
    /// measured exactly.
    pub fn deepest_overlap(&self, model: &Model, ws: &Workspace) -> Real {
        let mut worst: Real = 0.0;
        self.for_each_near_pair(model, ws, 0.0, |_, _, d| worst = worst.min(d));
        worst
    }

    /// Calls `f(pair, closest points, signed distance)` for every pair whose bounding spheres
    /// come within `margin` (kinematics current); the others are not measured.
    fn for_each_near_pair(
        &self,
        model: &Model,
        ws: &Workspace,
        margin: Real,
        mut f: impl FnMut(usize, &crate::collision::geometry::Closest, Real),
    ) {
        let ends = self.paired_ends(model, ws);
        for (k, p) in self.pairs.iter().enumerate() {
            if !self.may_be_within(&ends, k, margin) {
                continue;
            }
            let ((a1, b1), (a2, b2)) = (ends[p.i], ends[p.j]);
            let c = closest_segments(&a1, &b1, &a2, &b2);
            let d = c.distance - self.caps[p.i].radius - self.caps[p.j].radius;
            f(k, &c, d);
        }
    }

    /// The same constraints with another row weight (checked like [`ClearanceOptions::weight`]).
    pub fn with_weight(&self, weight: Real) -> Result<Clearance, CollisionError> {
        finite_nonneg("weight", weight)?;
        let mut c = self.clone();
        c.options.weight = weight;
        Ok(c)
    }

    /// The same constraints with the pairs also kept as hard constraints of the step (see
    /// [`HardPairs`]; `None`: rows only). Errors: `near` or `buffer` not finite and >= 0, or
    /// `buffer > near`.
    pub fn with_hard_pairs(&self, hard: Option<HardPairs>) -> Result<Clearance, CollisionError> {
        if let Some(h) = hard {
            finite_nonneg("near", h.near)?;
            finite_nonneg("buffer", h.buffer)?;
            if h.buffer > h.near {
                return Err(CollisionError::BadValue {
                    what: "buffer (at most near)".into(),
                    value: h.buffer,
                });
            }
        }
        let mut c = self.clone();
        c.hard = hard;
        Ok(c)
    }

    /// The hard pairs, if any.
    pub fn hard_pairs(&self) -> Option<HardPairs> {
        self.hard
    }

    /// Whether pair `k` may be closer than `margin` (kinematics current, world ends given): its
    /// bounding spheres, then the shorter one's bounding sphere against the longer one's segment.
    #[inline]
    fn may_be_within(&self, ends: &[(Vec3, Vec3)], k: usize, margin: Real) -> bool {
        let p = &self.pairs[k];
        let (ci, cj) = (&self.caps[p.i], &self.caps[p.j]);
        let ((a1, b1), (a2, b2)) = (ends[p.i], ends[p.j]);
        let reach = ci.bound + cj.bound + margin;
        if (0.5 * (a1 + b1 - a2 - b2)).norm_squared() >= reach * reach {
            return false;
        }
        let (long, short) = if ci.bound >= cj.bound {
            ((a1, b1, ci.radius), (0.5 * (a2 + b2), cj.bound))
        } else {
            ((a2, b2, cj.radius), (0.5 * (a1 + b1), ci.bound))
        };
        let ab = long.1 - long.0;
        let t = ((short.0 - long.0).dot(&ab) / ab.norm_squared().max(1e-300)).clamp(0.0, 1.0);
        (long.0 + ab * t - short.0).norm() - long.2 - short.1 < margin
    }

    /// The world ends of the capsules the pairs use (kinematics current).
    #[inline]
    fn paired_ends(&self, model: &Model, ws: &Workspace) -> [(Vec3, Vec3); MAX_CAPSULES] {
        let mut ends = [(Vec3::zeros(), Vec3::zeros()); MAX_CAPSULES];
        for &c in &self.paired {
            ends[c] = self.world(model, ws, c);
        }
        ends
    }

    /// The gradient of pair `k`'s signed distance (kinematics current, `c1`, `c2` its closest
    /// points) times `scale`: `put(column, value)` for each column it touches (a column may come
    /// more than once: add).
    #[allow(clippy::too_many_arguments)]
    fn pair_gradient(
        &self,
        model: &Model,
        ws: &Workspace,
        q: &[Real],
        k: usize,
        c1: Vec3,
        c2: Vec3,
        col_of: &[usize],
        scale: Real,
        mut put: impl FnMut(usize, Real),
    ) {
        let p = &self.pairs[k];
        let d = c1 - c2;
        let n = d.norm();
        // Axes that cross have no direction between their closest points: push along the line
        // between the capsules' centres (or up, when they coincide).
        let dir = if n > 1e-9 {
            d / n
        } else {
            let (a1, b1) = self.world(model, ws, p.i);
            let (a2, b2) = self.world(model, ws, p.j);
            let m = 0.5 * (a1 + b1 - a2 - b2);
            if m.norm() > 1e-9 {
                m.normalize()
            } else {
                self.options.up
            }
        };
        for (joints, point, sign) in [(&p.joints_i, c1, 1.0), (&p.joints_j, c2, -1.0)] {
            for &j in joints.iter() {
                let v0 = model.joint_at(j).v_index;
                joint_columns_at(model, ws, q, j, &point, |kk, lin, _| {
                    let c = col_of[v0 + kk];
                    if c != NO_COLUMN {
                        put(c, sign * scale * dir.dot(&lin));
                    }
                });
            }
        }
    }

    /// The lowest foot point's height above the ground (kinematics current), `INFINITY`
    /// without feet.
    pub fn min_foot_height(&self, model: &Model, ws: &Workspace) -> Real {
        (0..self.feet.len())
            .map(|k| self.foot_height(model, ws, k).0)
            .fold(Real::INFINITY, Real::min)
    }
}

impl Task for Clearance {
    fn rows(&self) -> usize {
        self.options.max_active
    }
    fn inequalities(&self) -> Option<&dyn Inequalities> {
        self.hard.map(|_| self as &dyn Inequalities)
    }
    fn priority(&self) -> u8 {
        self.options.priority
    }
    fn fits(&self, model: &Model) -> bool {
        model.name() == self.model_name
            && model.nv() == self.nv
            && model.frames().len() == self.frames
    }
    fn evaluate(
        &self,
        model: &Model,
        ws: &Workspace,
        q: &[Real],
        col_of: &[usize],
        e: &mut [Real],
        jac: &mut na::DMatrixViewMut<Real>,
    ) {
        let o = &self.options;
        let k_max = o.max_active;
        // The most violated constraints, sorted by violation (most negative first).
        let mut picked = [(0.0 as Real, Which::Pair(0)); MAX_ACTIVE];
        let mut count = 0;
        let mut offer = |v: Real, w: Which, picked: &mut [(Real, Which); MAX_ACTIVE]| {
            if count == k_max && v >= picked[count - 1].0 {
                return;
            }
            let mut at = count.min(k_max - 1);
            if count < k_max {
                count += 1;
            }
            while at > 0 && picked[at - 1].0 > v {
                picked[at] = picked[at - 1];
                at -= 1;
            }
            picked[at] = (v, w);
        };
        // World ends of the capsules the pairs use, once.
        let ends = self.paired_ends(model, ws);
        let rows_weigh = o.weight > 0.0;
        for (k, p) in self.pairs.iter().enumerate() {
            // Bounding spheres first (squared, no root): most pairs are far apart.
            if !rows_weigh || !self.may_be_within(&ends, k, o.pair_margin) {
                continue;
            }
            let (ci, cj) = (&self.caps[p.i], &self.caps[p.j]);
            let ((a1, b1), (a2, b2)) = (ends[p.i], ends[p.j]);
            let c = closest_segments(&a1, &b1, &a2, &b2);
            let d = c.distance - ci.radius - cj.radius - o.pair_margin;
            if d < 0.0 {
                offer(d, Which::Pair(k), &mut picked);
            }
        }
        for k in 0..self.feet.len() {
            let h = self.foot_height(model, ws, k).0 - o.ground_margin;
            if h < 0.0 {
                offer(h, Which::Foot(k), &mut picked);
            }
        }
        e[..k_max].fill(0.0);
        let w = o.weight;
        for (row, &(v, which)) in picked[..count].iter().enumerate() {
            e[row] = w * v;
            match which {
                Which::Pair(k) => {
                    let (_, c1, c2) = self.pair_distance(model, ws, k);
                    self.pair_gradient(model, ws, q, k, c1, c2, col_of, w, |c, v| {
                        jac[(row, c)] += v;
                    });
                }
                Which::Foot(k) => {
                    let (_, p) = self.foot_height(model, ws, k);
                    let f = &self.feet[k];
                    for cj in &f.chain.joints {
                        let s = if cj.dir == Direction::Up { -1.0 } else { 1.0 };
                        let v0 = model.joint_at(cj.joint).v_index;
                        joint_columns_at(model, ws, q, cj.joint, &p, |kk, lin, _| {
                            let c = col_of[v0 + kk];
                            if c != NO_COLUMN {
                                jac[(row, c)] += s * w * o.up.dot(&lin);
                            }
                        });
                    }
                }
            }
        }
    }
}

impl Inequalities for Clearance {
    fn linearise(
        &self,
        model: &Model,
        ws: &Workspace,
        q: &[Real],
        col_of: &[usize],
        n: usize,
        bounds: &mut Vec<Real>,
        grads: &mut Vec<Real>,
    ) -> Real {
        let Some(h) = self.hard else {
            return 0.0;
        };
        let mut worst: Real = 0.0;
        self.for_each_near_pair(model, ws, h.near, |k, c, d| {
            if d >= h.near {
                return;
            }
            worst = worst.min(d);
            // d + g . dq >= buffer (a pair already closer, or overlapping, is pushed out to it).
            bounds.push(h.buffer - d);
            let at = grads.len();
            grads.resize(at + n, 0.0);
            let row = &mut grads[at..];
            self.pair_gradient(model, ws, q, k, c.c1, c.c2, col_of, 1.0, |c, v| {
                row[c] += v;
            });
        });
        worst
    }

    fn probe(&self, model: &Model, ws: &Workspace) -> (Real, bool) {
        let near = self.hard.map_or(0.0, |h| h.near);
        let (mut worst, mut any): (Real, bool) = (0.0, false);
        self.for_each_near_pair(model, ws, near, |_, _, d| {
            worst = worst.min(d);
            any |= d < near;
        });
        (worst, any)
    }

    fn max_count(&self) -> usize {
        self.pairs.len()
    }

    fn path_clear(&self, model: &Model, path: &mut crate::task::StepPath<'_>) -> bool {
        self.sweep_clear(model, path)
    }
}
