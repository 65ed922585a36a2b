//! The XML reading the MJCF and SDF loaders share: `roxmltree` parses (it refuses a DTD, so
//! entity expansion bombs and external entities never get in), with a bound on the number of
//! nodes and on the nesting depth; the document becomes a small owned tree of elements, each
//! with its line, that the loaders walk.

use crate::math::{Iso3, Quat, Real, Vec3};
use nalgebra as na;

/// Deepest element nesting the MJCF and SDF readers accept; deeper documents are refused with
/// an error naming the line.
pub const MAX_XML_NESTING: usize = 1024;

/// Most XML nodes (elements, text, comments) one MJCF or SDF file may hold.
pub const MAX_XML_NODES: u32 = 4_000_000;

/// One element: its tag, its attributes in file order, its child elements and its text.
#[derive(Clone, Debug)]
pub(crate) struct Element {
    pub tag: String,
    pub attrs: Vec<(String, String)>,
    pub children: Vec<Element>,
    pub text: String,
    /// Line of the start tag (1-based).
    pub line: u32,
    /// Index of the file it came from (the loader's list of files).
    pub file: usize,
}

impl Element {
    /// The value of attribute `name`.
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
    /// The first child element of that tag.
    pub fn child(&self, tag: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.tag == tag)
    }
    /// The trimmed text of the first child of that tag.
    pub fn child_text(&self, tag: &str) -> Option<&str> {
        self.child(tag).map(|c| c.text.trim())
    }
}

/// Why a text is not an XML document the readers take: the message, with the line where known.
pub(crate) fn parse(text: &str, file: usize) -> Result<Element, String> {
    if let Some(at) = text.find('\0') {
        let line = 1 + text[..at].bytes().filter(|&b| b == b'\n').count();
        return Err(format!(
            "line {line}: a NUL character: the text looks like UTF-16 (save it as UTF-8)"
        ));
    }
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.trim().is_empty() {
        return Err("the document is empty".into());
    }
    let opts = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: MAX_XML_NODES,
        ..roxmltree::ParsingOptions::default()
    };
    let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| match e {
        roxmltree::Error::DtdDetected => {
            "line 1: the document has a DTD (<!DOCTYPE ...>); DTDs and entity declarations are \
             not read (they could expand without bound or name outside files)"
                .to_string()
        }
        roxmltree::Error::NodesLimitReached => {
            format!("the document has more than {MAX_XML_NODES} XML nodes")
        }
        e => {
            let p = e.pos();
            format!("line {}, column {}: not well-formed XML: {e}", p.row, p.col)
        }
    })?;
    let newlines: Vec<usize> = text
        .bytes()
        .enumerate()
        .filter(|(_, b)| *b == b'\n')
        .map(|(i, _)| i)
        .collect();
    let line_of = |at: usize| (1 + newlines.partition_point(|&n| n < at)) as u32;
    convert(doc.root_element(), file, &line_of)
}

/// The owned tree of `root`, depth first without recursion.
fn convert(
    root: roxmltree::Node<'_, '_>,
    file: usize,
    line_of: &dyn Fn(usize) -> u32,
) -> Result<Element, String> {
    let make = |n: roxmltree::Node<'_, '_>| Element {
        tag: n.tag_name().name().to_string(),
        attrs: n
            .attributes()
            .map(|a| (a.name().to_string(), a.value().to_string()))
            .collect(),
        children: Vec::new(),
        text: n
            .children()
            .filter(|c| c.is_text())
            .filter_map(|c| c.text())
            .collect(),
        line: line_of(n.range().start),
        file,
    };
    // An explicit stack of open elements; each is attached to its parent when it closes.
    let mut stack: Vec<(Element, roxmltree::Children<'_, '_>)> =
        vec![(make(root), root.children())];
    loop {
        let depth = stack.len();
        let (_, it) = stack.last_mut().expect("the root stays on the stack");
        match it.find(|c| c.is_element()) {
            Some(c) => {
                if depth >= MAX_XML_NESTING {
                    return Err(format!(
                        "line {}: elements are nested more than {MAX_XML_NESTING} deep",
                        line_of(c.range().start)
                    ));
                }
                stack.push((make(c), c.children()));
            }
            None => {
                let (done, _) = stack.pop().expect("non-empty");
                match stack.last_mut() {
                    Some((parent, _)) => parent.children.push(done),
                    None => return Ok(done),
                }
            }
        }
    }
}

/// Parses `n` finite numbers separated by white space.
pub(crate) fn numbers(text: &str, n: usize) -> Result<Vec<Real>, String> {
    let v = numbers_any(text)?;
    if v.len() != n {
        return Err(format!(
            "expected {n} numbers, got {} ('{}')",
            v.len(),
            clip(text)
        ));
    }
    Ok(v)
}

/// Parses finite numbers separated by white space, any count.
pub(crate) fn numbers_any(text: &str) -> Result<Vec<Real>, String> {
    let mut out = Vec::new();
    for t in text.split_ascii_whitespace() {
        let x: Real = t
            .parse()
            .map_err(|_| format!("'{}' is not a number", clip(t)))?;
        if !x.is_finite() {
            return Err(format!("'{}' is not a finite number", clip(t)));
        }
        out.push(x);
        if out.len() > 64 {
            return Err(format!("too many numbers in '{}'", clip(text)));
        }
    }
    Ok(out)
}

/// A value cut to 40 characters for a message.
pub(crate) fn clip(s: &str) -> String {
    let mut out: String = s.chars().take(40).collect();
    if s.chars().count() > 40 {
        out.push_str("...");
    }
    out
}

/// `v` as a 3-vector.
pub(crate) fn vec3(v: &[Real]) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

/// The rotation about `axis` (any length but zero) by `angle`.
pub(crate) fn axis_angle(axis: &Vec3, angle: Real) -> Option<Quat> {
    let n = axis.norm();
    if !(n.is_finite() && n > 1e-12) {
        return None;
    }
    Some(Quat::from_axis_angle(
        &na::Unit::new_unchecked(axis / n),
        angle,
    ))
}

/// The placement `t`, `r`.
pub(crate) fn iso(t: Vec3, r: Quat) -> Iso3 {
    Iso3::from_parts(na::Translation3::from(t), r)
}

/// Quotes and joins names: `'a', 'b', 'c'`.
pub(crate) fn quoted<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    names
        .into_iter()
        .map(|n| format!("'{}'", clip(n)))
        .collect::<Vec<_>>()
        .join(", ")
}
