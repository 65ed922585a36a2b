//! The XML reading the MJCF and SDF loaders share: `roxmltree` parses (it refuses a DTD, so
//! entity expansion bombs and external entities never get in), with a bound on the number of
//! nodes and on the nesting depth; the document becomes a small owned tree of elements, each
//! with its line, that the loaders walk. The loaders' errors ([`XmlModelError`]) and the
//! helpers that make them live here too.

use crate::math::{Iso3, Quat, Real, UnitVec3, Vec3};
use crate::model::ModelError;
use nalgebra as na;
use std::path::PathBuf;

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

/// The XML model formats, named in errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum XmlFormat {
    /// MuJoCo's MJCF.
    Mjcf,
    /// Gazebo's SDF.
    Sdf,
}

impl std::fmt::Display for XmlFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            XmlFormat::Mjcf => "MJCF",
            XmlFormat::Sdf => "SDF",
        })
    }
}

/// Errors in loading an MJCF or SDF model (the type of both
/// [`MjcfError`](crate::io::mjcf::MjcfError) and [`SdfError`](crate::io::sdf::SdfError)). Each
/// names the file (or the format, for a string) and, where there is one, the line.
#[derive(Debug, thiserror::Error)]
pub enum XmlModelError {
    /// The file or an included file could not be read, is not a regular file, or the files
    /// are larger than the size limit.
    #[error("cannot read {format} file: {source}")]
    File {
        /// The format read.
        format: XmlFormat,
        /// Why.
        #[source]
        source: crate::io::FileError,
    },
    /// Not UTF-8, not XML, or not a document of the format.
    #[error("{}: not a valid {format} document: {message}", origin(.format, .path))]
    Parse {
        /// The format read.
        format: XmlFormat,
        /// The file (the included one, for an error in it); `None` for a string.
        path: Option<PathBuf>,
        /// What is wrong, with the line.
        message: String,
    },
    /// A description sinew cannot load.
    #[error("{}: {message}", origin(.format, .path))]
    Structure {
        /// The format read.
        format: XmlFormat,
        /// The file; `None` for a string.
        path: Option<PathBuf>,
        /// What is wrong, with the line and the element's name.
        message: String,
    },
    /// The model builder refused the result.
    #[error("{}: {source}", origin(.format, .path))]
    Model {
        /// The format read.
        format: XmlFormat,
        /// The main file; `None` for a string.
        path: Option<PathBuf>,
        /// The builder's error.
        #[source]
        source: ModelError,
    },
}

fn origin(format: &XmlFormat, path: &Option<PathBuf>) -> String {
    match path {
        Some(p) => format!("{format} file '{}'", p.display()),
        None => format.to_string(),
    }
}

/// An error before the file name is attached: the index of the file it is in (the loader's
/// list of files; 0 is the main file).
pub(crate) enum Fail {
    Parse(usize, String),
    Structure(usize, String),
    Model(ModelError),
    File(crate::io::FileError),
}

impl Fail {
    /// The error, with the file of its index in `names` (none for a string).
    pub(crate) fn attach(self, format: XmlFormat, names: &[PathBuf]) -> XmlModelError {
        let path = |i: usize| names.get(i).cloned();
        match self {
            Fail::Parse(i, message) => XmlModelError::Parse {
                format,
                path: path(i),
                message,
            },
            Fail::Structure(i, message) => XmlModelError::Structure {
                format,
                path: path(i),
                message,
            },
            Fail::Model(source) => XmlModelError::Model {
                format,
                path: path(0),
                source,
            },
            Fail::File(source) => XmlModelError::File { format, source },
        }
    }
}

/// A malformed value of element `el`: the line and the tag.
pub(crate) fn parse_at(el: &Element, m: impl std::fmt::Display) -> Fail {
    Fail::Parse(el.file, format!("line {}: <{}>: {m}", el.line, el.tag))
}

/// A description sinew cannot load, at element `el`'s line.
pub(crate) fn structure_at(el: &Element, m: impl std::fmt::Display) -> Fail {
    Fail::Structure(el.file, format!("line {}: {m}", el.line))
}

/// Joint `name`'s axis `v` (of element `el`) as a unit vector; a zero or NaN axis is refused.
pub(crate) fn unit_axis(el: &Element, name: &str, v: Vec3) -> Result<UnitVec3, Fail> {
    let n = v.norm();
    if n.is_nan() || n <= 1e-12 {
        return Err(structure_at(
            el,
            format!("joint '{name}': the axis has zero length"),
        ));
    }
    Ok(UnitVec3::new_normalize(v / v.amax()))
}

/// The text of file `index`'s bytes: UTF-16 (by its byte order mark) and invalid UTF-8 are
/// refused.
pub(crate) fn decode_text(bytes: Vec<u8>, index: usize) -> Result<String, Fail> {
    if bytes.starts_with(&[0xff, 0xfe]) || bytes.starts_with(&[0xfe, 0xff]) {
        return Err(Fail::Parse(
            index,
            "line 1: the file is UTF-16 text (it starts with a UTF-16 byte order mark); save \
             it as UTF-8"
                .into(),
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        Fail::Parse(
            index,
            format!(
                "the file is not valid UTF-8 (at byte {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}
