//! BVH motion capture files (Biovision Hierarchy).
//!
//! A BVH file has two parts. `HIERARCHY` describes a tree of joints, each with an `OFFSET`
//! from its parent, the list of `CHANNELS` it animates and optional `End Site` markers;
//! `MOTION` gives the frame count, the frame time in seconds and then one row of values per
//! frame, one value per channel, in the order the channels appear in the hierarchy.
//!
//! [`parse`] reads such a text into a [`BvhDocument`] that keeps the file's own layout
//! (joint order, channel order per joint, raw values), and [`write()`] / [`to_string`] write a
//! document back so that parsing the output gives an identical document.
//!
//! Rotation channels are in degrees in BVH files. A joint's rotation is the product of its
//! rotation channels in the order they are listed (for `Zrotation Xrotation Yrotation`,
//! `R = Rz * Rx * Ry`); [`euler_to_rotation`] and [`rotation_to_euler`] convert between such
//! angles (in radians) and quaternions.

mod euler;
mod from_model;
mod model;
mod preserve;
mod text;
mod write;

pub use euler::*;
pub use from_model::{FromModelError, bvh_of_model, document_from_model, transfer_frames};
pub use model::*;
pub use preserve::document_preserving;
pub use text::*;
pub use write::{to_string, write};
