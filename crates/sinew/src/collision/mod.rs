//! Self-collision and ground clearance: capsules attached to a model's frames, the pairs that
//! must stay apart, exact capsule distances, and the one-sided constraints the solve engine
//! keeps ([`Clearance`]).
//!
//! # Capsules
//!
//! A [`Capsule`] is a segment `[a, b]` in the coordinates of one model frame, swept by a
//! sphere of radius `r`. A [`CapsuleSet`] comes from:
//!
//! - **A URDF robot** ([`CapsuleSet::from_urdf`]), from what the file itself says:
//!   - *link offsets*: for each link, one capsule from the link's origin to each child joint's
//!     origin (the segment along the link), when it is at least 1 cm long; its radius is a
//!     quarter of its length, clamped to `[0.02, 0.08]` m (a heuristic: link offsets give the
//!     length of a body part, not its girth);
//!   - *primitive collision shapes*: a `<cylinder>` (or `<capsule>`) becomes the capsule along
//!     its axis with its length and radius (so a cylinder's capsule reaches `r` beyond each
//!     cap); a `<sphere>` a capsule of zero length; a `<box>` the capsule along its longest side
//!     whose radius is half the diagonal of the other two (it contains the box);
//!   - `<mesh>` collision shapes cannot be read (mesh files are not opened): such links get
//!     their link-offset capsules only.
//! - **A capsule file** ([`CapsuleSet::from_json`]), JSON:
//!
//! ```json
//! {
//!   "capsules": [
//!     { "name": "torso", "frame": "torso_link", "a": [0, 0, 0], "b": [0, 0, 0.4], "radius": 0.1 },
//!     { "name": "l_forearm", "frame": "left_elbow_link", "a": [0, 0, 0], "b": [0.1, 0, 0], "radius": 0.03 }
//!   ],
//!   "pairs": [["l_forearm", "torso"]]
//! }
//! ```
//!
//!   `a`, `b` in the frame's coordinates [model units], `radius` >= 0. `pairs` is optional: when
//!   it is missing, the default pairs below are used.
//!
//! # Default pairs
//!
//! [`CapsuleSet::default_pairs`] chooses the pairs from the tree's shape, not from names. Each
//! capsule moves with its frame's nearest moving joint (its *body*). A *branch* body has two or
//! more child subtrees with moving joints (a humanoid's pelvis: two legs and the waist; its
//! torso: two arms); a *limb* is the chain below one child of a branch, up to the next branch
//! (an arm, a leg, the waist). Two capsules are paired when they are on different limbs, or one
//! is on a limb and the other on a branch body (arms vs torso and pelvis, arms vs legs, arm vs
//! arm, leg vs leg, legs vs torso), except: capsules on the same body or on bodies at most two
//! moving joints apart along the tree (adjacent links, which touch at their joint), two branch
//! bodies (pelvis and torso, which the waist joins), spheres smaller than 1 cm in radius (a
//! foot's contact points, kept for the ground), capsules that lie inside another capsule of
//! their frame, and pairs closer than 1 cm in the model's neutral pose (they would hold the
//! robot in its neutral pose; they are listed in [`CapsuleSet::left_out`]). On the G1 (29 DoF)
//! this gives 47 capsules and 453 pairs (2 left out: each upper arm against the torso's
//! shoulder capsule; the torso's spine capsule still guards the chest).
//!
//! # Constraints
//!
//! [`Clearance`] is a [`Task`](crate::task::Task) whose rows are inequalities: "capsules `a`
//! and `b` at least `margin` apart" for each pair, and "the lowest point of capsule `c` at or
//! above the ground" for the capsules given as feet (height along `up`, the ground at `height`).
//! See its docs for how the solver keeps them.

mod constraint;
pub mod geometry;

pub use constraint::{Clearance, ClearanceOptions, HardPairs, MAX_ACTIVE, MAX_CAPSULES};
pub use geometry::{Closest, capsule_distance, closest_segments};

use crate::kinematics::{KinematicsError, Workspace, fk_trusted};
use crate::math::{Real, Vec3};
use crate::model::{FrameId, JointId, Model};

/// Why a capsule set cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CollisionError {
    /// The capsule file is not valid JSON of the documented form.
    #[error("capsule file: {0}")]
    File(String),
    /// A frame name the model does not have.
    #[error("capsule '{capsule}': {source}")]
    Frame {
        /// The capsule.
        capsule: String,
        /// The model's error (it lists near names).
        #[source]
        source: crate::model::ModelError,
    },
    /// A pair names a capsule the set does not have.
    #[error("pair names an unknown capsule '{0}'")]
    UnknownCapsule(String),
    /// Two capsules have the same name.
    #[error("two capsules are named '{0}'")]
    DuplicateCapsule(String),
    /// A number is NaN, infinite, or (a radius, a margin) negative.
    #[error("{what}: {value} is not a finite number >= 0")]
    BadValue {
        /// What the number is.
        what: String,
        /// Its value.
        value: Real,
    },
    /// The URDF text could not be read.
    #[error("URDF: {0}")]
    Urdf(String),
    /// A frame given as a foot has no capsule.
    #[error("frame '{0}' has no capsule to keep above the ground")]
    NoFootCapsule(String),
    /// The constraint's chain to a foot cannot be built from the problem's base.
    #[error(transparent)]
    Chain(#[from] crate::model::ChainError),
    /// A workspace of another model.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
}

/// A capsule: the segment `[a, b]` in `frame`'s coordinates swept by a sphere of `radius`.
#[derive(Clone, Debug, PartialEq)]
pub struct Capsule {
    /// Its name (unique in a set).
    pub name: String,
    /// The frame it moves with.
    pub frame: FrameId,
    /// One end, in the frame's coordinates.
    pub a: Vec3,
    /// The other end.
    pub b: Vec3,
    /// Radius [model units].
    pub radius: Real,
}

impl Capsule {
    /// The ends in world coordinates (kinematics current). A workspace of another model or a
    /// capsule on a frame that is not `model`'s is refused.
    pub fn world(&self, model: &Model, ws: &Workspace) -> Result<(Vec3, Vec3), KinematicsError> {
        ws.check(model)?;
        model.frame_info(self.frame)?;
        Ok(self.world_at(model, ws))
    }

    /// [`Capsule::world`] for a capsule and workspace of `model`.
    pub(crate) fn world_at(&self, model: &Model, ws: &Workspace) -> (Vec3, Vec3) {
        ends_at(model, ws, self.frame, &self.a, &self.b)
    }
}

/// World positions of the ends `a` and `b` (in `frame`'s coordinates) of a capsule on `frame`
/// of `model`, `ws` holding its forward kinematics: [`Capsule::world`] unchecked, for every
/// capsule of the library ([`Capsule`]s and the clearance rows' copies).
#[inline]
pub(crate) fn ends_at(
    model: &Model,
    ws: &Workspace,
    frame: FrameId,
    a: &Vec3,
    b: &Vec3,
) -> (Vec3, Vec3) {
    let x = ws.frame_pose_at(model, frame);
    (
        x.transform_point(&(*a).into()).coords,
        x.transform_point(&(*b).into()).coords,
    )
}

/// Capsules on a model and the pairs of them that must stay apart.
#[derive(Clone, Debug, PartialEq)]
pub struct CapsuleSet {
    /// The capsules.
    pub capsules: Vec<Capsule>,
    /// Index pairs into `capsules`.
    pub pairs: Vec<(usize, usize)>,
    /// Pairs the default rule left out because they were closer than 1 cm in the neutral pose.
    pub left_out: Vec<(usize, usize)>,
}

/// A signed distance [model units] and the pair of capsule indices it is between
/// ([`CapsuleSet::min_distance`]).
pub type PairDistance = (Real, (usize, usize));

/// Pairs closer than this in the neutral pose are left out of the default pairs [model units].
const NEUTRAL_CLEARANCE: Real = 0.01;
/// Spheres of a smaller radius are contact points, left out of the default pairs [model units].
const SMALL_SPHERE: Real = 0.01;

fn finite_nonneg(what: impl Into<String>, value: Real) -> Result<(), CollisionError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(CollisionError::BadValue {
            what: what.into(),
            value,
        })
    }
}

impl CapsuleSet {
    /// A set of these capsules with the default pairs ([module docs](self)). Refuses NaN or
    /// infinite ends, negative radii, duplicate names and frames the model does not have.
    pub fn new(model: &Model, capsules: Vec<Capsule>) -> Result<CapsuleSet, CollisionError> {
        let mut set = CapsuleSet {
            capsules,
            pairs: Vec::new(),
            left_out: Vec::new(),
        };
        set.check(model)?;
        set.default_pairs_at(model);
        Ok(set)
    }

    fn check(&self, model: &Model) -> Result<(), CollisionError> {
        let mut names = std::collections::HashSet::new();
        for c in &self.capsules {
            if !names.insert(c.name.as_str()) {
                return Err(CollisionError::DuplicateCapsule(c.name.clone()));
            }
            if c.frame.0 >= model.frames().len() {
                return Err(CollisionError::Frame {
                    capsule: c.name.clone(),
                    source: crate::model::ModelError::UnknownName {
                        name: format!("#{}", c.frame.0),
                        near: Vec::new(),
                    },
                });
            }
            finite_nonneg(format!("radius of capsule '{}'", c.name), c.radius)?;
            if !(crate::math::is_finite3(&c.a) && crate::math::is_finite3(&c.b)) {
                return Err(CollisionError::BadValue {
                    what: format!("an end of capsule '{}'", c.name),
                    value: Real::NAN,
                });
            }
        }
        for &(i, j) in &self.pairs {
            if i >= self.capsules.len() || j >= self.capsules.len() {
                return Err(CollisionError::UnknownCapsule(format!("#{}", i.max(j))));
            }
        }
        Ok(())
    }

    /// The capsule named `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.capsules.iter().position(|c| c.name == name)
    }

    /// The capsules on `frame`.
    pub fn on_frame(&self, frame: FrameId) -> impl Iterator<Item = usize> + '_ {
        (0..self.capsules.len()).filter(move |&i| self.capsules[i].frame == frame)
    }

    /// Replaces the pairs with the default rule of the [module docs](self). A set whose
    /// capsules or pairs are not valid for `model` (the checks of [`CapsuleSet::new`]) is
    /// refused, the pairs left as they were.
    pub fn default_pairs(&mut self, model: &Model) -> Result<(), CollisionError> {
        self.check(model)?;
        self.default_pairs_at(model);
        Ok(())
    }

    /// [`CapsuleSet::default_pairs`] for a set checked against `model`.
    fn default_pairs_at(&mut self, model: &Model) {
        // The body of a joint: its nearest moving ancestor-or-self.
        let body = |f: FrameId| model.moving_ancestor_at(model.frame_at(f).joint);
        let moving_parent = |j: JointId| model.moving_ancestor_at(model.joints()[j.0].parent);
        // Branch: a body with two or more moving subtrees (the root counts as one).
        let is_branch = |j: JointId| {
            // Count the moving subtrees below j, through fixed joints too.
            let mut count = 0;
            for (k, joint) in model.joints().iter().enumerate() {
                if joint.kind.nv() > 0 && moving_parent(JointId(k)) == Some(j) {
                    count += 1;
                }
            }
            count >= 2 || model.joints()[j.0].parent.is_none()
        };
        // The limb of a body: (the child of a branch it is under, or itself when it is a branch).
        let limb = |j: Option<JointId>| -> (Option<JointId>, bool) {
            let Some(mut j) = j else {
                return (None, true);
            };
            if is_branch(j) {
                return (Some(j), true);
            }
            loop {
                match moving_parent(j) {
                    Some(p) if is_branch(p) => return (Some(j), false),
                    Some(p) => j = p,
                    None => return (Some(j), false),
                }
            }
        };
        // Moving joints between two bodies along the tree.
        let depth = |mut j: Option<JointId>| {
            let mut d = 0;
            while let Some(x) = j {
                d += 1;
                j = moving_parent(x);
            }
            d
        };
        let tree_distance = |a: Option<JointId>, b: Option<JointId>| {
            let (mut a, mut b) = (a, b);
            let (mut da, mut db) = (depth(a), depth(b));
            let mut n = 0;
            while da > db {
                a = a.and_then(moving_parent);
                da -= 1;
                n += 1;
            }
            while db > da {
                b = b.and_then(moving_parent);
                db -= 1;
                n += 1;
            }
            while a != b {
                a = a.and_then(moving_parent);
                b = b.and_then(moving_parent);
                n += 2;
            }
            n
        };
        let mut ws = Workspace::new(model);
        let q0 = model.neutral();
        fk_trusted(model, &q0, &mut ws);
        self.pairs.clear();
        self.left_out.clear();
        let info: Vec<_> = self
            .capsules
            .iter()
            .map(|c| {
                let b = body(c.frame);
                (b, limb(b))
            })
            .collect();
        // Small spheres (a foot's contact points) and capsules inside another of their frame's
        // are left out of the pairs: they add nothing a pair would see.
        let paired: Vec<bool> = (0..self.capsules.len())
            .map(|i| {
                let c = &self.capsules[i];
                let small = (c.b - c.a).norm() < 1e-9 && c.radius < SMALL_SPHERE;
                !small && !self.inside_another(i)
            })
            .collect();
        for i in (0..self.capsules.len()).filter(|&i| paired[i]) {
            for j in (i + 1..self.capsules.len()).filter(|&j| paired[j]) {
                let ((bi, (li, bri)), (bj, (lj, brj))) = (info[i], info[j]);
                if bi == bj || tree_distance(bi, bj) <= 2 {
                    continue;
                }
                let pair = match (bri, brj) {
                    (true, true) => false,
                    (false, false) => li != lj,
                    _ => true,
                };
                if !pair {
                    continue;
                }
                let (ci, cj) = (&self.capsules[i], &self.capsules[j]);
                let (a1, b1) = ci.world_at(model, &ws);
                let (a2, b2) = cj.world_at(model, &ws);
                if capsule_distance(&a1, &b1, ci.radius, &a2, &b2, cj.radius) < NEUTRAL_CLEARANCE {
                    self.left_out.push((i, j));
                } else {
                    self.pairs.push((i, j));
                }
            }
        }
    }

    /// Whether capsule `i` lies inside another capsule on the same frame (ties: the later one
    /// counts as inside).
    fn inside_another(&self, i: usize) -> bool {
        let c = &self.capsules[i];
        self.capsules.iter().enumerate().any(|(k, o)| {
            if k == i || o.frame != c.frame {
                return false;
            }
            let within = |p: &Vec3| {
                let ab = o.b - o.a;
                let t = ((p - o.a).dot(&ab) / ab.norm_squared().max(1e-300)).clamp(0.0, 1.0);
                (o.a + ab * t - p).norm() + c.radius <= o.radius + 1e-12
            };
            // A capsule is convex: both ends' spheres inside means all of it is.
            within(&c.a) && within(&c.b) && (k < i || !self.capsule_inside(k, i))
        })
    }

    fn capsule_inside(&self, i: usize, k: usize) -> bool {
        let (c, o) = (&self.capsules[i], &self.capsules[k]);
        let within = |p: &Vec3| {
            let ab = o.b - o.a;
            let t = ((p - o.a).dot(&ab) / ab.norm_squared().max(1e-300)).clamp(0.0, 1.0);
            (o.a + ab * t - p).norm() + c.radius <= o.radius + 1e-12
        };
        within(&c.a) && within(&c.b)
    }

    /// Reads a capsule file (JSON, see the [module docs](self)) for `model`.
    #[cfg(feature = "serde")]
    pub fn from_json(model: &Model, text: &str) -> Result<CapsuleSet, CollisionError> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            capsules: Vec<Entry>,
            pairs: Option<Vec<(String, String)>>,
        }
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Entry {
            name: String,
            frame: String,
            a: [Real; 3],
            b: [Real; 3],
            radius: Real,
        }
        let file: File =
            serde_json::from_str(text).map_err(|e| CollisionError::File(e.to_string()))?;
        let mut capsules = Vec::with_capacity(file.capsules.len());
        for e in file.capsules {
            let frame = model
                .frame(&e.frame)
                .map_err(|source| CollisionError::Frame {
                    capsule: e.name.clone(),
                    source,
                })?;
            capsules.push(Capsule {
                name: e.name,
                frame,
                a: Vec3::from(e.a),
                b: Vec3::from(e.b),
                radius: e.radius,
            });
        }
        let mut set = CapsuleSet::new(model, capsules)?;
        if let Some(pairs) = file.pairs {
            set.pairs.clear();
            set.left_out.clear();
            for (a, b) in pairs {
                let i = set.find(&a).ok_or(CollisionError::UnknownCapsule(a))?;
                let j = set.find(&b).ok_or(CollisionError::UnknownCapsule(b))?;
                set.pairs.push((i, j));
            }
        }
        Ok(set)
    }

    /// Capsules for a URDF robot from its link offsets and primitive collision shapes (see the
    /// [module docs](self)), with the default pairs. `xml` is the URDF text `model` was loaded
    /// from; links are found by name (or by the `<link>_link` name a clash gave them).
    #[cfg(feature = "urdf")]
    pub fn from_urdf(model: &Model, xml: &str) -> Result<CapsuleSet, CollisionError> {
        let robot = crate::io::urdf::robot_tree(xml).map_err(CollisionError::Urdf)?;
        let frame_of = |link: &str| {
            model
                .frame(link)
                .or_else(|_| model.frame(&format!("{link}_link")))
                .ok()
        };
        let pose = |o: &urdf_rs::Pose| crate::io::urdf::placement(&o.xyz, &o.rpy);
        let mut capsules = Vec::new();
        for link in &robot.links {
            let Some(frame) = frame_of(&link.name) else {
                continue;
            };
            // Link offsets: to each child joint's origin.
            for j in robot.joints.iter().filter(|j| j.parent.link == link.name) {
                let end = Vec3::new(j.origin.xyz[0], j.origin.xyz[1], j.origin.xyz[2]);
                let len = end.norm();
                if len < 0.01 {
                    continue;
                }
                capsules.push(Capsule {
                    name: format!("{}>{}", link.name, j.child.link),
                    frame,
                    a: Vec3::zeros(),
                    b: end,
                    radius: (0.25 * len).clamp(0.02, 0.08),
                });
            }
            for (k, c) in link.collision.iter().enumerate() {
                let x = pose(&c.origin);
                let (half, radius) = match &c.geometry {
                    urdf_rs::Geometry::Cylinder { radius, length } => {
                        (Vec3::new(0.0, 0.0, 0.5 * length), *radius)
                    }
                    urdf_rs::Geometry::Capsule { radius, length } => {
                        (Vec3::new(0.0, 0.0, 0.5 * length), *radius)
                    }
                    urdf_rs::Geometry::Sphere { radius } => (Vec3::zeros(), *radius),
                    urdf_rs::Geometry::Box { size } => {
                        let s = [size[0], size[1], size[2]];
                        let long = (0..3).max_by(|&a, &b| s[a].total_cmp(&s[b])).unwrap_or(0);
                        let (o1, o2) = ((long + 1) % 3, (long + 2) % 3);
                        let r = 0.5 * (s[o1] * s[o1] + s[o2] * s[o2]).sqrt();
                        let mut h = Vec3::zeros();
                        h[long] = (0.5 * s[long] - r).max(0.0);
                        (h, r)
                    }
                    urdf_rs::Geometry::Mesh { .. } => continue,
                };
                capsules.push(Capsule {
                    name: format!("{}#{k}", link.name),
                    frame,
                    a: x.transform_point(&(-half).into()).coords,
                    b: x.transform_point(&half.into()).coords,
                    radius,
                });
            }
        }
        CapsuleSet::new(model, capsules)
    }

    /// The smallest signed distance over the pairs (kinematics current), and the pair; `None`
    /// without pairs. A set not valid for `model` (the checks of [`CapsuleSet::new`]) or a
    /// workspace of another model is refused.
    pub fn min_distance(
        &self,
        model: &Model,
        ws: &Workspace,
    ) -> Result<Option<PairDistance>, CollisionError> {
        self.check(model)?;
        ws.check(model)?;
        Ok(self.min_distance_at(model, ws))
    }

    /// [`CapsuleSet::min_distance`] for a set and workspace of `model`.
    fn min_distance_at(&self, model: &Model, ws: &Workspace) -> Option<PairDistance> {
        let mut best: Option<(Real, (usize, usize))> = None;
        for &(i, j) in &self.pairs {
            let (ci, cj) = (&self.capsules[i], &self.capsules[j]);
            let (a1, b1) = ci.world_at(model, ws);
            let (a2, b2) = cj.world_at(model, ws);
            let d = capsule_distance(&a1, &b1, ci.radius, &a2, &b2, cj.radius);
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, (i, j)));
            }
        }
        best
    }
}
