//! BVH motion capture files (Biovision Hierarchy).
//!
//! A BVH file has two parts. `HIERARCHY` describes a tree of joints, each with an `OFFSET`
//! from its parent, the list of `CHANNELS` it animates and optional `End Site` markers;
//! `MOTION` gives the frame count, the frame time in seconds and then one row of values per
//! frame, one value per channel, in the order the channels appear in the hierarchy.
//!
//! [`parse`] reads such a text into a [`BvhDocument`] that keeps the file's own layout
//! (joint order, channel order per joint, raw values), and [`write`] / [`to_string`] write a
//! document back so that parsing the output gives an identical document.

mod text;

pub use text::*;
