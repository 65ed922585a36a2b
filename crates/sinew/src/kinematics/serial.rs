//! Forward kinematics of a serial chain of one-DOF joints, precomputed: the backend of the
//! robot-arm solver ([`crate::solver::arm::ArmIk`]).
//!
//! [`SerialChain::new`] walks a [`Chain`] of a [`Model`] once, from its base frame down to its
//! effector, and keeps one rigid placement per moving joint (the fixed joints between two moving
//! joints folded into it) and the placement of the effector after the last one. Each joint frame
//! is turned so that its axis is its own z axis (the turn folded into the placements on both
//! sides), so a revolute joint's motion is a rotation about z, which mixes two columns of the
//! accumulated rotation, and a prismatic joint's a translation along the third column.
//!
//! [`SerialChain::forward`] computes, in one pass and without allocating, the effector's pose in
//! the chain's base frame and every joint's origin and axis, from which
//! [`SerialChain::column`] gives the geometric Jacobian's columns: the same numbers as
//! [`forward_kinematics`](super::forward_kinematics) and
//! [`chain_jacobian`](super::chain_jacobian) on the model, expressed in the base frame
//! (`tests/serial.rs` checks it on the benchmark robots).

use super::KinematicsError;
use crate::math::{Iso3, Mat3, Quat, Real, Vec3};
use crate::model::config::ConfigError;
use crate::model::{Chain, Direction, JointId, JointKind, JointLimit, Model};
use nalgebra as na;

/// Most moving joints a [`SerialChain`] may have.
pub const MAX_SERIAL_DOF: usize = 16;

/// Why a chain cannot be made a [`SerialChain`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SerialChainError {
    /// The chain climbs up the tree from its base (its base is not an ancestor of its effector).
    #[error("the chain must run down the tree from its base; joint '{joint}' is passed upward")]
    Upward {
        /// The first joint passed upward.
        joint: String,
    },
    /// No moving joint, or more than [`MAX_SERIAL_DOF`].
    #[error("the chain must have 1 to {MAX_SERIAL_DOF} moving joints, this one has {0}")]
    JointCount(usize),
    /// A moving joint with more than one degree of freedom.
    #[error("the chain may have only revolute and prismatic joints; '{joint}' is {kind}")]
    Kind {
        /// The joint's name.
        joint: String,
        /// Its kind ([`JointKind::name`]).
        kind: &'static str,
    },
    /// The chain's joints do not descend from one another as listed.
    #[error("joint '{joint}' does not descend from the chain's previous joint")]
    Broken {
        /// The joint's name.
        joint: String,
    },
    /// A chain that is not the model's (an id out of range: a chain made for another model).
    #[error(transparent)]
    Chain(#[from] crate::model::ChainError),
}

/// One moving joint: its placement after the previous moving joint (fixed joints folded in,
/// turned so that its axis is z), its kind and its limits.
#[derive(Clone, Debug)]
struct Link {
    rot: Mat3,
    trans: Vec3,
    prismatic: bool,
    lower: Real,
    upper: Real,
    joint: JointId,
    q_index: usize,
}

/// A precomputed serial chain (see the [module docs](self)).
#[derive(Clone, Debug)]
pub struct SerialChain {
    links: Vec<Link>,
    /// The model's configuration length (what [`SerialChain::gather`] and
    /// [`SerialChain::scatter`] index).
    nq: usize,
    tip_rot: Mat3,
    tip_trans: Vec3,
}

/// What [`SerialChain::forward`] writes, sized for [`MAX_SERIAL_DOF`] joints on the stack: the
/// effector's pose and each joint's origin and axis, all in the chain's base frame.
#[derive(Clone, Debug)]
pub struct SerialState {
    /// Origin of joint `k`'s frame before its own motion (for a revolute joint a point of its
    /// axis; a prismatic joint's frame then travels along the axis).
    pub origin: [Vec3; MAX_SERIAL_DOF],
    /// Unit axis of joint `k`.
    pub axis: [Vec3; MAX_SERIAL_DOF],
    /// Rotation of the effector frame.
    pub tip_rotation: Mat3,
    /// Position of the effector frame.
    pub tip_position: Vec3,
}

impl Default for SerialState {
    fn default() -> Self {
        SerialState {
            origin: [Vec3::zeros(); MAX_SERIAL_DOF],
            axis: [Vec3::zeros(); MAX_SERIAL_DOF],
            tip_rotation: Mat3::identity(),
            tip_position: Vec3::zeros(),
        }
    }
}

impl SerialState {
    /// The effector's pose in the chain's base frame.
    pub fn tip_pose(&self) -> Iso3 {
        let r = na::Rotation3::from_matrix_unchecked(self.tip_rotation);
        Iso3::from_parts(
            na::Translation3::from(self.tip_position),
            Quat::from_rotation_matrix(&r),
        )
    }
}

/// A rotation whose third column is the unit vector `a` (so it turns z onto `a`): the identity
/// for z itself, else a right-handed frame built on `a`.
fn frame_on_axis(a: &Vec3) -> Mat3 {
    if *a == Vec3::z() {
        return Mat3::identity();
    }
    // The coordinate axis least aligned with `a`, so the cross product is well away from zero.
    let w = if a.x.abs() <= a.y.abs() && a.x.abs() <= a.z.abs() {
        Vec3::x()
    } else if a.y.abs() <= a.z.abs() {
        Vec3::y()
    } else {
        Vec3::z()
    };
    let c0 = w.cross(a).normalize();
    let c1 = a.cross(&c0);
    Mat3::from_columns(&[c0, c1, *a])
}

impl SerialChain {
    /// Precomputes `chain`. It must run down from its base (no [`Direction::Up`] joints) and have
    /// 1 to [`MAX_SERIAL_DOF`] moving joints, each revolute or prismatic.
    pub fn new(model: &Model, chain: &Chain) -> Result<SerialChain, SerialChainError> {
        let mut out = SerialChain {
            links: Vec::with_capacity(chain.joints.len()),
            nq: model.nq(),
            tip_rot: Mat3::identity(),
            tip_trans: Vec3::zeros(),
        };
        out.rebuild(model, chain)?;
        Ok(out)
    }

    /// Precomputes `chain` in place of this one (as [`new`](Self::new) does), reusing the
    /// storage: no allocation when this chain had at least as many joints. On an error the
    /// chain is left without joints.
    pub fn rebuild(&mut self, model: &Model, chain: &Chain) -> Result<(), SerialChainError> {
        self.links.clear();
        self.nq = model.nq();
        let r = self.fill(model, chain);
        if r.is_err() {
            self.links.clear();
        }
        r
    }

    fn fill(&mut self, model: &Model, chain: &Chain) -> Result<(), SerialChainError> {
        chain.check(model)?;
        if let Some(c) = chain.joints.iter().find(|c| c.dir == Direction::Up) {
            return Err(SerialChainError::Upward {
                joint: model.joint_at(c.joint).name.clone(),
            });
        }
        if chain.joints.is_empty() || chain.joints.len() > MAX_SERIAL_DOF {
            return Err(SerialChainError::JointCount(chain.joints.len()));
        }
        // The placement of `to` (a joint, or the world for None) below `from`, through the
        // fixed joints between them; None when `to` does not descend from `from` through fixed
        // joints only.
        let fixed_path = |from: Option<JointId>, to: Option<JointId>| -> Option<Iso3> {
            let mut acc = Iso3::identity();
            let mut j = to;
            while j != from {
                let joint = model.joint_at(j?);
                if joint.kind.nv() > 0 {
                    return None;
                }
                acc = joint.parent_from_joint * acc;
                j = joint.parent;
            }
            Some(acc)
        };
        let base = model.frame_at(chain.base);
        // Placement of the previous link's turned frame in its joint frame's terms: each step
        // starts from the previous turned frame.
        let mut acc = base.joint_from_frame.inverse();
        let mut prev = base.joint;
        let mut prev_turn = Mat3::identity();
        for cj in &chain.joints {
            let jt = model.joint_at(cj.joint);
            let broken = || SerialChainError::Broken {
                joint: jt.name.clone(),
            };
            let above = fixed_path(prev, jt.parent).ok_or_else(broken)?;
            let (axis, prismatic) = match &jt.kind {
                JointKind::Revolute { axis } => (axis.into_inner(), false),
                JointKind::Prismatic { axis } => (axis.into_inner(), true),
                k => {
                    return Err(SerialChainError::Kind {
                        joint: jt.name.clone(),
                        kind: k.name(),
                    });
                }
            };
            let turn = frame_on_axis(&axis);
            // From the previous turned frame to this joint's turned frame, at zero motion.
            let place = acc * above * jt.parent_from_joint;
            let rot = prev_turn.transpose() * place.rotation.to_rotation_matrix().matrix() * turn;
            let trans = prev_turn.transpose() * place.translation.vector;
            let (lower, upper) = match jt.limit {
                JointLimit::Range { lower, upper } => (lower, upper),
                _ => (Real::NEG_INFINITY, Real::INFINITY),
            };
            self.links.push(Link {
                rot,
                trans,
                prismatic,
                lower,
                upper,
                joint: cj.joint,
                q_index: jt.q_index,
            });
            acc = Iso3::identity();
            prev = Some(cj.joint);
            prev_turn = turn;
        }
        let tip = model.frame_at(chain.effector);
        let Some(below) = fixed_path(prev, tip.joint) else {
            return Err(SerialChainError::Broken {
                joint: tip.name.clone(),
            });
        };
        let place = below * tip.joint_from_frame;
        self.tip_rot = prev_turn.transpose() * place.rotation.to_rotation_matrix().matrix();
        self.tip_trans = prev_turn.transpose() * place.translation.vector;
        Ok(())
    }

    /// Number of moving joints.
    pub fn dof(&self) -> usize {
        self.links.len()
    }

    /// Chain joint `k`'s link, or [`KinematicsError::ChainJoint`] past the chain's joints.
    #[inline]
    fn link(&self, k: usize) -> Result<&Link, KinematicsError> {
        self.links.get(k).ok_or(KinematicsError::ChainJoint {
            index: k,
            count: self.links.len(),
        })
    }

    /// Refuses chain coordinates other than one per joint.
    #[inline]
    fn check_x(&self, x: &[Real]) -> Result<(), KinematicsError> {
        if x.len() == self.links.len() {
            Ok(())
        } else {
            Err(KinematicsError::ChainCoordinates {
                expected: self.links.len(),
                found: x.len(),
            })
        }
    }

    /// Refuses a model configuration of other than the model's length.
    #[inline]
    fn check_q(&self, q: &[Real]) -> Result<(), KinematicsError> {
        Ok(ConfigError::check_length(self.nq, q.len())?)
    }

    /// Lower and upper limit of joint `k` (infinite when the joint has none), or
    /// [`KinematicsError::ChainJoint`] when the chain has no joint `k`.
    pub fn limits(&self, k: usize) -> Result<(Real, Real), KinematicsError> {
        self.link(k).map(|l| (l.lower, l.upper))
    }

    /// [`SerialChain::limits`] for `k < dof` (the library's own loops).
    #[inline]
    pub(crate) fn limits_at(&self, k: usize) -> (Real, Real) {
        (self.links[k].lower, self.links[k].upper)
    }

    /// True when joint `k` is prismatic (else revolute); an error like [`SerialChain::limits`]'s.
    pub fn is_prismatic(&self, k: usize) -> Result<bool, KinematicsError> {
        self.link(k).map(|l| l.prismatic)
    }

    /// [`SerialChain::is_prismatic`] for `k < dof`.
    #[inline]
    pub(crate) fn is_prismatic_at(&self, k: usize) -> bool {
        self.links[k].prismatic
    }

    /// The model joint of chain joint `k`; an error like [`SerialChain::limits`]'s.
    pub fn joint(&self, k: usize) -> Result<JointId, KinematicsError> {
        self.link(k).map(|l| l.joint)
    }

    /// Copies the chain's coordinates out of the model configuration `q` into `out`
    /// (length [`dof`](Self::dof)). A `q` other than the model's length
    /// ([`KinematicsError::Config`]) or an `out` of other than `dof` values
    /// ([`KinematicsError::ChainCoordinates`]) is refused (nothing is written).
    pub fn gather(&self, q: &[Real], out: &mut [Real]) -> Result<(), KinematicsError> {
        self.check_q(q)?;
        self.check_x(out)?;
        self.gather_at(q, out);
        Ok(())
    }

    /// [`SerialChain::gather`] for a `q` of the model (the library's own loops).
    #[inline]
    pub(crate) fn gather_at(&self, q: &[Real], out: &mut [Real]) {
        for (o, l) in out.iter_mut().zip(&self.links) {
            *o = q[l.q_index];
        }
    }

    /// Writes the chain's coordinates `x` (length [`dof`](Self::dof)) into the model
    /// configuration `q`; refuses what [`SerialChain::gather`] refuses.
    pub fn scatter(&self, x: &[Real], q: &mut [Real]) -> Result<(), KinematicsError> {
        self.check_x(x)?;
        self.check_q(q)?;
        self.scatter_at(x, q);
        Ok(())
    }

    /// [`SerialChain::scatter`] for a `q` of the model (the library's own loops).
    #[inline]
    pub(crate) fn scatter_at(&self, x: &[Real], q: &mut [Real]) {
        for (v, l) in x.iter().zip(&self.links) {
            q[l.q_index] = *v;
        }
    }

    /// Forward kinematics for the chain coordinates `x` (length [`dof`](Self::dof)): the
    /// effector's pose and each joint's origin and axis, in the base frame, in one pass.
    /// Allocates nothing. An `x` of another length is refused
    /// ([`KinematicsError::ChainCoordinates`]; `st` is left as it is).
    #[inline]
    pub fn forward(&self, x: &[Real], st: &mut SerialState) -> Result<(), KinematicsError> {
        self.check_x(x)?;
        self.forward_at(x, st);
        Ok(())
    }

    /// [`SerialChain::forward`] for `dof` coordinates (the library's own loops).
    #[inline]
    pub(crate) fn forward_at(&self, x: &[Real], st: &mut SerialState) {
        let mut r = Mat3::identity();
        let mut p = Vec3::zeros();
        for (k, l) in self.links.iter().enumerate() {
            p += r * l.trans;
            r *= l.rot;
            let axis: Vec3 = r.column(2).into();
            st.origin[k] = p;
            st.axis[k] = axis;
            if l.prismatic {
                p += axis * x[k];
            } else {
                // A turn about the local z axis mixes the first two columns.
                let (s, c) = x[k].sin_cos();
                let (c0, c1): (Vec3, Vec3) = (r.column(0).into(), r.column(1).into());
                r.set_column(0, &(c0 * c + c1 * s));
                r.set_column(1, &(c1 * c - c0 * s));
            }
        }
        st.tip_position = p + r * self.tip_trans;
        st.tip_rotation = r * self.tip_rot;
    }

    /// The effector's pose in the base frame for the chain coordinates `x`; refuses what
    /// [`SerialChain::forward`] refuses.
    pub fn tip_pose(&self, x: &[Real]) -> Result<Iso3, KinematicsError> {
        self.check_x(x)?;
        Ok(self.tip_pose_at(x))
    }

    /// [`SerialChain::tip_pose`] for `dof` coordinates.
    pub(crate) fn tip_pose_at(&self, x: &[Real]) -> Iso3 {
        let mut st = SerialState::default();
        self.forward_at(x, &mut st);
        st.tip_pose()
    }

    /// Column `k` of the effector's geometric Jacobian after [`forward`](Self::forward): the
    /// linear and angular velocity of the effector frame, in the base frame, per unit of joint
    /// `k`'s coordinate (`(a x (p - o), a)` for a revolute joint, `(a, 0)` for a prismatic one).
    /// [`KinematicsError::ChainJoint`] when the chain has no joint `k`.
    #[inline]
    pub fn column(&self, st: &SerialState, k: usize) -> Result<(Vec3, Vec3), KinematicsError> {
        self.link(k)?;
        Ok(self.column_at(st, k))
    }

    /// [`SerialChain::column`] for `k < dof` (the library's own loops).
    #[inline]
    pub(crate) fn column_at(&self, st: &SerialState, k: usize) -> (Vec3, Vec3) {
        let a = st.axis[k];
        if self.links[k].prismatic {
            (a, Vec3::zeros())
        } else {
            (a.cross(&(st.tip_position - st.origin[k])), a)
        }
    }
}
