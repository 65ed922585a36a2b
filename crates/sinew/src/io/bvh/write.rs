//! Writing the BVH text format: a document is checked first, so that [`parse`](super::parse)
//! reads the written text back unchanged.

use super::text::{BvhDocument, MAX_DEPTH, MAX_VALUE, first_overreach, is_space, quote};
use std::collections::HashMap;
use std::io;

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

fn check_finite(values: &[f64], what: impl Fn() -> String) -> io::Result<()> {
    match values.iter().find(|v| v.is_nan() || v.abs() > MAX_VALUE) {
        Some(v) => Err(invalid(format!(
            "{} is {v}, not a finite number of magnitude at most 1e12",
            what()
        ))),
        None => Ok(()),
    }
}

/// Checks that `doc` can be written so that [`parse`](super::parse) reads it back unchanged.
fn validate(doc: &BvhDocument) -> io::Result<()> {
    if doc.joints.is_empty() {
        return Err(invalid("the document has no joints".to_string()));
    }
    let mut names = HashMap::new();
    let mut ancestors: Vec<usize> = Vec::new();
    for (i, joint) in doc.joints.iter().enumerate() {
        let shown = quote(&joint.name);
        let words: Vec<&str> = joint
            .name
            .split(|c: char| c.is_ascii() && is_space(c as u8))
            .filter(|w| !w.is_empty())
            .collect();
        if words.is_empty() || words.join(" ") != joint.name || words.contains(&"{") {
            return Err(invalid(format!(
                "joint {i} has the name {shown}, which cannot be written: names must be \
                 non-empty words separated by single spaces, none of them '{{'"
            )));
        }
        if let Some(first) = names.insert(joint.name.as_str(), i) {
            return Err(invalid(format!(
                "joints {first} and {i} are both named {shown}"
            )));
        }
        match (i, joint.parent) {
            (0, None) => {}
            (0, Some(_)) => return Err(invalid("joint 0 (the root) has a parent".to_string())),
            (_, None) => {
                return Err(invalid(format!(
                    "joint {i} ({shown}) has no parent: only one root is supported"
                )));
            }
            (_, Some(p)) => {
                while ancestors.last().is_some_and(|&a| a != p) {
                    ancestors.pop();
                }
                if ancestors.is_empty() {
                    return Err(invalid(format!(
                        "joint {i} ({shown}) has parent {p}, but joints must be listed \
                         depth-first with each parent before its children"
                    )));
                }
            }
        }
        ancestors.push(i);
        if ancestors.len() > MAX_DEPTH {
            return Err(invalid(format!(
                "joint {i} ({shown}) is nested deeper than {MAX_DEPTH} levels"
            )));
        }
        if joint.channels.len() > 6 {
            return Err(invalid(format!("joint {shown} has more than 6 channels")));
        }
        for (k, c) in joint.channels.iter().enumerate() {
            if joint.channels[..k].contains(c) {
                return Err(invalid(format!("joint {shown} has the channel {c} twice")));
            }
        }
        check_finite(&joint.offset, || format!("the offset of joint {shown}"))?;
        for site in &joint.end_sites {
            check_finite(site, || format!("an End Site offset of joint {shown}"))?;
        }
    }
    if !(doc.frame_time.is_finite() && doc.frame_time > 0.0) {
        return Err(invalid(format!(
            "the frame time is {}, not a positive number",
            doc.frame_time
        )));
    }
    let num_channels = doc.num_channels();
    if num_channels == 0 && doc.num_frames > 0 {
        return Err(invalid(format!(
            "the document has {} frames but no channels",
            doc.num_frames
        )));
    }
    if doc.num_frames.checked_mul(num_channels) != Some(doc.motion.len()) {
        return Err(invalid(format!(
            "the document has {} motion values, but {} frames of {num_channels} channels",
            doc.motion.len(),
            doc.num_frames
        )));
    }
    check_finite(&doc.motion, || "a motion value".to_string())?;
    let mut reach = Vec::new();
    let rows = (0..doc.num_frames).map(|i| Some(doc.frame_at(i)));
    for (i, row) in std::iter::once(None).chain(rows).enumerate() {
        if let Some((j, _, r)) = first_overreach(&doc.joints, row, MAX_VALUE, &mut reach) {
            let when = match i {
                0 => "at rest".to_string(),
                i => format!("in frame {i}"),
            };
            return Err(invalid(format!(
                "joint {} lies {r:.3e} from the root {when}, more than 1e12",
                quote(&doc.joints[j].name)
            )));
        }
    }
    Ok(())
}

/// Writes `doc` as BVH text: LF line endings, tab indentation, the document's own joint
/// and channel layout, and numbers in the shortest form that reads back exactly, so that
/// `parse` of the output equals `doc`.
///
/// # Errors
///
/// Errors from `out`, and [`io::ErrorKind::InvalidInput`] if the document cannot be
/// written faithfully: no joints, joints not in depth-first order or with several roots,
/// empty, duplicate or unwritable names (names are words separated by single spaces),
/// more than 6 or repeated channels on a joint, non-finite numbers, a frame time that is
/// not positive, frames without channels, or a `motion` length other than
/// `num_frames * num_channels()`.
pub fn write(doc: &BvhDocument, out: &mut impl io::Write) -> io::Result<()> {
    use std::fmt::Write as _;
    validate(doc)?;
    let mut text = String::from("HIERARCHY\n");
    // Joints whose blocks are open, innermost last.
    let mut open: Vec<usize> = Vec::new();
    let close = |text: &mut String, joint: usize, depth: usize| {
        let inner = "\t".repeat(depth + 1);
        for site in &doc.joints[joint].end_sites {
            let _ = write!(
                text,
                "{inner}End Site\n{inner}{{\n{inner}\tOFFSET {} {} {}\n{inner}}}\n",
                site[0], site[1], site[2]
            );
        }
        let _ = writeln!(text, "{}}}", "\t".repeat(depth));
    };
    for (i, joint) in doc.joints.iter().enumerate() {
        while let Some(&top) = open.last() {
            if Some(top) == joint.parent {
                break;
            }
            open.pop();
            close(&mut text, top, open.len());
        }
        let indent = "\t".repeat(open.len());
        let keyword = if i == 0 { "ROOT" } else { "JOINT" };
        let [x, y, z] = joint.offset;
        let _ = write!(
            text,
            "{indent}{keyword} {}\n{indent}{{\n{indent}\tOFFSET {x} {y} {z}\n{indent}\tCHANNELS {}",
            joint.name,
            joint.channels.len()
        );
        for c in &joint.channels {
            let _ = write!(text, " {c}");
        }
        text.push('\n');
        open.push(i);
    }
    while let Some(top) = open.pop() {
        close(&mut text, top, open.len());
    }
    let _ = write!(
        text,
        "MOTION\nFrames: {}\nFrame Time: {}\n",
        doc.num_frames, doc.frame_time
    );
    out.write_all(text.as_bytes())?;

    let num_channels = doc.num_channels();
    if num_channels > 0 {
        for row in doc.motion.chunks(num_channels) {
            text.clear();
            for (k, v) in row.iter().enumerate() {
                if k > 0 {
                    text.push(' ');
                }
                let _ = write!(text, "{v}");
            }
            text.push('\n');
            out.write_all(text.as_bytes())?;
        }
    }
    Ok(())
}

/// Writes `doc` as BVH text into a string; fails, as [`write()`] does, with
/// [`io::ErrorKind::InvalidInput`] when `doc` cannot be written faithfully. Documents returned
/// by [`parse`](super::parse) can always be written.
pub fn to_string(doc: &BvhDocument) -> io::Result<String> {
    let mut out = Vec::new();
    write(doc, &mut out)?;
    String::from_utf8(out).map_err(|e| invalid(format!("the written text is not UTF-8: {e}")))
}
