//! Rest-pose body directions from the map.

use super::Side;
use crate::math::{Quat, Real, Vec3};

/// Rest-pose body directions in world coordinates (unit, orthogonal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyFrame {
    /// From the feet to the head.
    pub up: Vec3,
    /// The way the character faces.
    pub forward: Vec3,
    /// The character's left.
    pub left: Vec3,
}

impl BodyFrame {
    /// The rotation taking world axes (x, y, z) to (left, up, forward).
    pub fn rotation(&self) -> Quat {
        let m = crate::math::Mat3::from_columns(&[self.left, self.up, self.forward]);
        Quat::from_matrix(&m)
    }
    /// The outward direction of a side (left for the left side, right for the right).
    pub fn outward(&self, side: Side) -> Vec3 {
        match side {
            Side::Left => self.left,
            Side::Right => -self.left,
        }
    }
}

/// Rounds a direction to the nearest signed coordinate axis.
pub fn nearest_axis(v: &Vec3) -> Vec3 {
    let a = v.abs();
    let mut out = Vec3::zeros();
    let k = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    out[k] = v[k].signum();
    out
}

/// Real-valued helper: degrees to radians.
#[inline]
pub(crate) fn deg(x: Real) -> Real {
    x.to_radians()
}
