//! The XML scan before `urdf-rs`: nesting depth, the line of every `<joint>` and `<link>`, text
//! outside the root element.

use super::Fail;
use std::collections::HashMap;

/// Deepest element nesting passed on to `urdf-rs`, whose XML tree is built, printed, converted
/// and dropped by functions that recurse once per level: deeper input would overflow the stack.
/// URDF itself needs 5 levels (`robot`, `link`, `visual`, `geometry`, `mesh`).
pub const MAX_NESTING: usize = 100;

/// What the XML scan before `urdf-rs` found: the line of each `<joint>` and `<link>` of the
/// root, by name (the first one of each name).
#[derive(Default)]
pub(super) struct Lines {
    joints: HashMap<String, usize>,
    links: HashMap<String, usize>,
}

impl Lines {
    /// `"line N: "` for the joint (else link) of that name, or nothing.
    pub(super) fn of(&self, name: &str) -> String {
        match self.joints.get(name).or_else(|| self.links.get(name)) {
            Some(line) => format!("line {line}: "),
            None => String::new(),
        }
    }
    /// `"line N: "` for the joint of that name, or nothing.
    pub(super) fn joint(&self, name: &str) -> String {
        match self.joints.get(name) {
            Some(line) => format!("line {line}: "),
            None => String::new(),
        }
    }
}

/// Reads `xml` with the XML reader `urdf-rs` uses, without building a tree (so without
/// recursion), before `urdf-rs` sees it, and refuses what `urdf-rs` would accept wrongly or could
/// not survive, naming the line: XML syntax errors, end tags that do not match, elements nested
/// more than [`MAX_NESTING`] deep (the reader looks namespaces up through every open element, so
/// the scan stops there), a root element other than `<robot>` (an SDF or MJCF file says so),
/// a second root element or text outside the root, and a document that ends inside an element.
/// The text is fed a line at a time, so each element is known by the line its start tag ends on.
pub(super) fn scan(xml: &str) -> Result<Lines, Fail> {
    let mut parser = ::xml::Parser::new();
    let mut lines = Lines::default();
    // Open elements: name and line.
    let mut open: Vec<(String, usize)> = Vec::new();
    let mut root_seen = false;
    let fail = |line: usize, message: String| Fail::Parse(format!("line {line}: {message}"));
    for (i, text) in xml.split_inclusive('\n').enumerate() {
        let line = i + 1;
        parser.feed_str(text);
        for event in parser.by_ref() {
            match event {
                Ok(::xml::Event::ElementStart(tag)) => {
                    if open.is_empty() {
                        if root_seen {
                            return Err(fail(
                                line,
                                format!(
                                    "a second root element <{}>: an XML document has one root \
                                     element, a URDF file one <robot>",
                                    tag.name
                                ),
                            ));
                        }
                        root_seen = true;
                        let kind = match tag.name.as_str() {
                            "robot" => None,
                            "sdf" | "model" | "world" => Some("an SDF file"),
                            "mujoco" => Some("an MJCF (MuJoCo) file"),
                            _ => Some(""),
                        };
                        match kind {
                            None => {}
                            Some("") => {
                                return Err(fail(
                                    line,
                                    format!(
                                        "expected the root element <robot>, found <{}>",
                                        tag.name
                                    ),
                                ));
                            }
                            Some(what) => {
                                return Err(fail(
                                    line,
                                    format!(
                                        "the root element is <{}>: this is {what}, not URDF \
                                         (sinew reads URDF files, whose root is <robot>; \
                                         convert the file to URDF first)",
                                        tag.name
                                    ),
                                ));
                            }
                        }
                    }
                    if open.len() == 1 && (tag.name == "joint" || tag.name == "link") {
                        let name = tag.attributes.get(&("name".to_string(), None));
                        if let Some(name) = name {
                            let map = if tag.name == "joint" {
                                &mut lines.joints
                            } else {
                                &mut lines.links
                            };
                            map.entry(name.clone()).or_insert(line);
                        }
                    }
                    open.push((tag.name, line));
                    if open.len() > MAX_NESTING {
                        return Err(fail(
                            line,
                            format!("elements are nested more than {MAX_NESTING} deep"),
                        ));
                    }
                }
                Ok(::xml::Event::ElementEnd(tag)) => match open.pop() {
                    Some((name, _)) if name == tag.name => {}
                    Some((name, at)) => {
                        return Err(fail(
                            line,
                            format!(
                                "expected </{name}> (closing the element opened on line {at}), \
                                 found </{}>",
                                tag.name
                            ),
                        ));
                    }
                    None => {
                        return Err(fail(line, format!("</{}> closes no element", tag.name)));
                    }
                },
                Ok(::xml::Event::Characters(t) | ::xml::Event::CDATA(t))
                    if open.is_empty() && !t.trim().is_empty() =>
                {
                    let shown: String = t.trim().chars().take(40).collect();
                    return Err(fail(
                        line,
                        format!("text outside the root element: {shown:?}"),
                    ));
                }
                Ok(_) => {}
                Err(e) => {
                    return Err(fail(
                        e.line as usize,
                        format!("column {}: ill-formed XML: {}", e.col, e.msg),
                    ));
                }
            }
        }
    }
    // The line of the last character that is not white space.
    let last = 1 + xml.trim_end().bytes().filter(|&b| b == b'\n').count();
    if let Some((name, at)) = open.last() {
        return Err(fail(
            last,
            format!("the document ends inside <{name}> (opened on line {at})"),
        ));
    }
    if !root_seen {
        return Err(fail(last, "no root element <robot>".to_string()));
    }
    // Text after the root with no markup after it is never reported as characters.
    if !xml.trim_end().ends_with('>') {
        let tail = xml.trim_end();
        let start = tail.rfind('>').map_or(0, |i| i + 1);
        let shown: String = tail[start..].trim().chars().take(40).collect();
        return Err(fail(
            last,
            format!("text outside the root element: {shown:?}"),
        ));
    }
    Ok(lines)
}
