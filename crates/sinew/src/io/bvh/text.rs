//! Reading the BVH text format (writing it: [`write`](super::write())).

use std::collections::HashMap;
use std::fmt;

/// Deepest joint nesting [`parse`] accepts; the `ROOT` is at depth 1.
pub const MAX_DEPTH: usize = crate::model::MAX_DEPTH;

/// Largest magnitude of any number [`parse`] accepts (offsets, the frame time, motion values),
/// and the largest distance from the root that the offsets and position channels along a chain
/// may add up to, at rest and in every frame: [`MAX_REACH`](crate::model::MAX_REACH), which
/// says why 1e12 (forward kinematics and the solvers stay far from overflow).
pub const MAX_VALUE: f64 = crate::model::MAX_REACH;

/// One animated degree of freedom of a joint, as named on a `CHANNELS` line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along X.
    Xposition,
    /// Translation along Y.
    Yposition,
    /// Translation along Z.
    Zposition,
    /// Rotation about X, in degrees.
    Xrotation,
    /// Rotation about Y, in degrees.
    Yrotation,
    /// Rotation about Z, in degrees.
    Zrotation,
}

impl Channel {
    /// All six channels, positions first.
    pub const ALL: [Channel; 6] = [
        Channel::Xposition,
        Channel::Yposition,
        Channel::Zposition,
        Channel::Xrotation,
        Channel::Yrotation,
        Channel::Zrotation,
    ];

    /// The name used in BVH files, e.g. `"Xrotation"`.
    pub fn name(&self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// The channel with this name, ignoring ASCII case (`"Xrotation"`, `"XROTATION"`).
    pub fn from_name(name: &str) -> Option<Channel> {
        Channel::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(name))
    }

    /// Whether this is a rotation channel (as opposed to a position channel).
    pub fn is_rotation(&self) -> bool {
        matches!(
            self,
            Channel::Xrotation | Channel::Yrotation | Channel::Zrotation
        )
    }

    /// The axis of the channel: 0 for X, 1 for Y, 2 for Z.
    pub fn axis(&self) -> usize {
        match self {
            Channel::Xposition | Channel::Xrotation => 0,
            Channel::Yposition | Channel::Yrotation => 1,
            Channel::Zposition | Channel::Zrotation => 2,
        }
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A `ROOT` or `JOINT` of the hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhJoint {
    /// The joint name (unique in the document). A name written with several words in the
    /// file is kept with single spaces between the words.
    pub name: String,
    /// Index of the parent joint in [`BvhDocument::joints`]; `None` for the root.
    pub parent: Option<usize>,
    /// Position of the joint in its parent's frame (`OFFSET`).
    pub offset: [f64; 3],
    /// The joint's channels, in file order.
    pub channels: Vec<Channel>,
    /// Offsets of the joint's `End Site` blocks, in its own frame.
    pub end_sites: Vec<[f64; 3]>,
}

/// A whole BVH file: the hierarchy and the motion values, in the file's own layout.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhDocument {
    /// Joints in file order: depth-first, each parent before its children; index 0 is the
    /// root.
    pub joints: Vec<BvhJoint>,
    /// Seconds per frame (`Frame Time`).
    pub frame_time: f64,
    /// Number of frames (`Frames`).
    pub num_frames: usize,
    /// All motion values, row-major: `num_frames` rows of [`num_channels`] values each.
    /// A row lists the joints' channels in joint order.
    ///
    /// [`num_channels`]: BvhDocument::num_channels
    pub motion: Vec<f64>,
}

impl BvhDocument {
    /// Number of values in one frame: the total channel count of all joints.
    pub fn num_channels(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// The values of frame `i`, one per channel; `None` when `i >= num_frames` or `motion` is
    /// shorter than the frame count says.
    pub fn frame(&self, i: usize) -> Option<&[f64]> {
        let n = self.num_channels();
        let start = i.checked_mul(n).filter(|_| i < self.num_frames)?;
        self.motion.get(start..start.checked_add(n)?)
    }

    /// [`BvhDocument::frame`] for `i < num_frames` of a parsed document (whose motion holds
    /// every frame).
    pub(crate) fn frame_at(&self, i: usize) -> &[f64] {
        let n = self.num_channels();
        &self.motion[i * n..(i + 1) * n]
    }

    /// Index within a frame row of the first channel of joint `joint`. For
    /// `joint == joints.len()` this is [`num_channels`](BvhDocument::num_channels); `None` for
    /// `joint > joints.len()`.
    pub fn channel_offset(&self, joint: usize) -> Option<usize> {
        let joints = self.joints.get(..joint)?;
        Some(joints.iter().map(|j| j.channels.len()).sum())
    }

    /// [`BvhDocument::channel_offset`] for `joint < joints.len()`.
    pub(crate) fn channel_offset_at(&self, joint: usize) -> usize {
        self.joints[..joint].iter().map(|j| j.channels.len()).sum()
    }
}

/// A syntax or consistency error in a BVH text.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct BvhError {
    /// The 1-based line of the text where the problem was found.
    pub line: usize,
    /// What was expected and what was found instead.
    pub message: String,
}

pub(super) fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r' | 0x0b | 0x0c)
}

#[derive(Clone, Copy, Debug)]
struct Token<'a> {
    text: &'a str,
    line: usize,
}

impl Token<'_> {
    fn is(&self, keyword: &str) -> bool {
        self.text.eq_ignore_ascii_case(keyword)
    }
}

/// Splits a text into whitespace-separated tokens, keeping their line numbers.
struct Lexer<'a> {
    src: &'a str,
    /// Byte position just after the peeked token.
    pos: usize,
    line: usize,
    peeked: Option<Token<'a>>,
    /// Byte position where the peeked token starts (or `src.len()`).
    peeked_start: usize,
    /// Line of the last token handed out (1 before the first one).
    last_line: usize,
}

impl<'a> Lexer<'a> {
    fn new(src: &'a str) -> Self {
        let mut lexer = Lexer {
            src,
            pos: 0,
            line: 1,
            peeked: None,
            peeked_start: 0,
            last_line: 1,
        };
        lexer.advance();
        lexer
    }

    fn advance(&mut self) {
        let bytes = self.src.as_bytes();
        let mut i = self.pos;
        while i < bytes.len() && is_space(bytes[i]) {
            if bytes[i] == b'\n' {
                self.line += 1;
            }
            i += 1;
        }
        self.peeked_start = i;
        if i == bytes.len() {
            self.pos = i;
            self.peeked = None;
            return;
        }
        let start = i;
        while i < bytes.len() && !is_space(bytes[i]) {
            i += 1;
        }
        self.pos = i;
        // Token boundaries are ASCII bytes, so they are character boundaries.
        self.peeked = Some(Token {
            text: &self.src[start..i],
            line: self.line,
        });
    }

    fn peek(&self) -> Option<Token<'a>> {
        self.peeked
    }

    fn next(&mut self) -> Option<Token<'a>> {
        let token = self.peeked?;
        self.last_line = token.line;
        self.advance();
        Some(token)
    }

    /// Bytes left, starting at the next token.
    fn remaining(&self) -> usize {
        self.src.len() - self.peeked_start
    }
}

/// Shows a token in a message: quoted, escaped and shortened if long.
pub(super) fn quote(text: &str) -> String {
    const MAX: usize = 40;
    match text.char_indices().nth(MAX) {
        Some((cut, _)) => format!("{:?}...", &text[..cut]),
        None => format!("{text:?}"),
    }
}

/// Parses a finite number; on failure says what kind of number was expected.
fn parse_number(text: &str) -> std::result::Result<f64, &'static str> {
    match text.parse::<f64>() {
        Ok(v) if v.abs() <= MAX_VALUE => Ok(v),
        Ok(v) if v.is_finite() => Err("a number of magnitude at most 1e12"),
        Ok(_) => Err("a finite number"),
        Err(_) => Err("a number"),
    }
}

/// Where a chain of `joints` (parents first) first reaches further than `limit` from the root:
/// each joint adds the length of its offset plus, with a frame `row`, its position channels;
/// each End Site adds the length of its offset. Returns the joint and, for an End Site, its
/// index, with the distance. `reach` is scratch space.
pub(crate) fn first_overreach(
    joints: &[BvhJoint],
    row: Option<&[f64]>,
    limit: f64,
    reach: &mut Vec<f64>,
) -> Option<(usize, Option<usize>, f64)> {
    let norm = |v: [f64; 3]| v[0].hypot(v[1]).hypot(v[2]);
    reach.clear();
    let mut channel = 0;
    for (j, joint) in joints.iter().enumerate() {
        let mut t = joint.offset;
        if let Some(row) = row {
            for c in &joint.channels {
                if !c.is_rotation() {
                    t[c.axis()] += row[channel];
                }
                channel += 1;
            }
        }
        let r = joint.parent.map_or(0.0, |p| reach[p]) + norm(t);
        // NaN counts as too far.
        if r.is_nan() || r > limit {
            return Some((j, None, r));
        }
        reach.push(r);
        for (k, site) in joint.end_sites.iter().enumerate() {
            let rs = r + norm(*site);
            if rs.is_nan() || rs > limit {
                return Some((j, Some(k), rs));
            }
        }
    }
    None
}

fn describe(token: Option<Token<'_>>) -> String {
    match token {
        Some(t) => quote(t.text),
        None => "end of file".to_string(),
    }
}

struct Parser<'a> {
    lex: Lexer<'a>,
    joints: Vec<BvhJoint>,
    /// Joint name to the line where it was defined.
    names: HashMap<String, usize>,
    /// Line of each joint's `OFFSET`, and of each of its End Sites' `OFFSET`s.
    offset_lines: Vec<(usize, Vec<usize>)>,
}

type Result<T> = std::result::Result<T, BvhError>;

impl<'a> Parser<'a> {
    fn error(&self, line: usize, message: String) -> BvhError {
        BvhError { line, message }
    }

    /// An error for an unexpected `found` token (or the end of the text).
    fn unexpected(&self, found: Option<Token<'_>>, expected: &str) -> BvhError {
        let line = found.map_or(self.lex.last_line, |t| t.line);
        self.error(
            line,
            format!("expected {expected}, found {}", describe(found)),
        )
    }

    fn expect_keyword(&mut self, keyword: &str, expected: &str) -> Result<Token<'a>> {
        match self.lex.next() {
            Some(t) if t.is(keyword) => Ok(t),
            other => Err(self.unexpected(other, expected)),
        }
    }

    fn number(&mut self, what: impl FnOnce() -> String) -> Result<f64> {
        let token = self.lex.next();
        let result = token.map(|t| parse_number(t.text));
        match result {
            Some(Ok(v)) => Ok(v),
            Some(Err(kind)) => Err(self.unexpected(token, &format!("{kind} ({})", what()))),
            None => Err(self.unexpected(token, &format!("a number ({})", what()))),
        }
    }

    fn vector(&mut self, what: &str) -> Result<[f64; 3]> {
        let mut v = [0.0; 3];
        for (k, slot) in v.iter_mut().enumerate() {
            let axis = ["X", "Y", "Z"][k];
            *slot = self.number(|| format!("{axis} of the OFFSET of {what}"))?;
        }
        Ok(v)
    }

    /// Reads the joint name after `keyword`: the words on the same line, up to a `{`.
    fn name(&mut self, keyword: Token<'a>) -> Result<String> {
        let mut words: Vec<&str> = Vec::new();
        while let Some(t) = self.lex.peek() {
            if t.line != keyword.line || t.text == "{" {
                break;
            }
            words.push(t.text);
            self.lex.next();
        }
        if words.is_empty() {
            let found = match self.lex.peek() {
                Some(t) if t.line == keyword.line => quote(t.text),
                _ => "end of line".to_string(),
            };
            return Err(self.error(
                keyword.line,
                format!(
                    "expected a joint name after {} on the same line, found {found}",
                    keyword.text
                ),
            ));
        }
        let name = words.join(" ");
        if let Some(&first) = self.names.get(&name) {
            return Err(self.error(
                keyword.line,
                format!(
                    "expected unique joint names, found {} again (first defined on line {first})",
                    quote(&name)
                ),
            ));
        }
        self.names.insert(name.clone(), keyword.line);
        Ok(name)
    }

    /// Reads a joint from its name up to and including its `CHANNELS` line, and returns
    /// its index and the line of its `{`.
    fn joint_header(
        &mut self,
        keyword: Token<'a>,
        parent: Option<usize>,
    ) -> Result<(usize, usize)> {
        let name = self.name(keyword)?;
        let shown = quote(&name);
        let open = self.expect_keyword(
            "{",
            &format!("'{{' after {} {shown}", keyword.text.to_ascii_uppercase()),
        )?;
        let offset_line = self
            .expect_keyword("OFFSET", &format!("OFFSET in joint {shown}"))?
            .line;
        let offset = self.vector(&format!("joint {shown}"))?;
        let mut channels = Vec::new();
        {
            self.expect_keyword(
                "CHANNELS",
                &format!(
                    "CHANNELS after the OFFSET of joint {shown} (CHANNELS 0 for a joint that \
                     does not move)"
                ),
            )?;
            let token = self.lex.next();
            let count = match token.map(|t| t.text.parse::<usize>()) {
                Some(Ok(n)) if n <= 6 => n,
                _ => {
                    return Err(self.unexpected(
                        token,
                        &format!("a channel count from 0 to 6 after CHANNELS in joint {shown}"),
                    ));
                }
            };
            for k in 0..count {
                let token = self.lex.next();
                let channel = token.and_then(|t| Channel::from_name(t.text));
                let Some(channel) = channel else {
                    return Err(self.unexpected(
                        token,
                        &format!(
                            "channel name {} of {count} in joint {shown} (Xposition, Yposition, \
                             Zposition, Xrotation, Yrotation or Zrotation)",
                            k + 1
                        ),
                    ));
                };
                if channels.contains(&channel) {
                    return Err(self.unexpected(
                        token,
                        &format!("each channel at most once in joint {shown}"),
                    ));
                }
                channels.push(channel);
            }
        }
        self.joints.push(BvhJoint {
            name,
            parent,
            offset,
            channels,
            end_sites: Vec::new(),
        });
        self.offset_lines.push((offset_line, Vec::new()));
        Ok((self.joints.len() - 1, open.line))
    }

    fn end_site(&mut self, joint: usize) -> Result<()> {
        self.expect_keyword("Site", "Site after End")?;
        let open = self.expect_keyword("{", "'{' after End Site")?;
        let what = format!("an End Site of joint {}", quote(&self.joints[joint].name));
        let offset_line = self
            .expect_keyword("OFFSET", &format!("OFFSET in {what}"))?
            .line;
        let offset = self.vector(&what)?;
        self.offset_lines[joint].1.push(offset_line);
        self.expect_keyword(
            "}",
            &format!("'}}' closing {what} (opened on line {})", open.line),
        )?;
        self.joints[joint].end_sites.push(offset);
        Ok(())
    }

    fn hierarchy(&mut self) -> Result<()> {
        self.expect_keyword("HIERARCHY", "HIERARCHY at the start of the file")?;
        let root = self.expect_keyword("ROOT", "ROOT after HIERARCHY")?;
        let mut stack = vec![self.joint_header(root, None)?];
        while let Some(&(current, open_line)) = stack.last() {
            let token = self.lex.next();
            match token {
                Some(t) if t.is("JOINT") => {
                    if stack.len() >= MAX_DEPTH {
                        return Err(self.error(
                            t.line,
                            format!(
                                "expected at most {MAX_DEPTH} levels of nested joints, found a \
                                 JOINT at level {}",
                                stack.len() + 1
                            ),
                        ));
                    }
                    stack.push(self.joint_header(t, Some(current))?);
                }
                Some(t) if t.is("End") => self.end_site(current)?,
                Some(t) if t.text == "}" => {
                    stack.pop();
                }
                _ => return Err(self.block_error(token, current, open_line)),
            }
        }
        if let Some((j, site, r)) = first_overreach(&self.joints, None, MAX_VALUE, &mut Vec::new())
        {
            let shown = quote(&self.joints[j].name);
            let (line, what) = match site {
                None => (self.offset_lines[j].0, format!("joint {shown}")),
                Some(k) => (
                    self.offset_lines[j].1[k],
                    format!("an End Site of joint {shown}"),
                ),
            };
            return Err(self.error(
                line,
                format!(
                    "expected offsets that place every joint within 1e12 units of the root, \
                     found {what} at {r:.3e} (the lengths of the offsets along its chain \
                     summed)"
                ),
            ));
        }
        Ok(())
    }

    /// The error for an unexpected token inside the block of joint `joint`.
    fn block_error(&self, found: Option<Token<'_>>, joint: usize, open_line: usize) -> BvhError {
        let shown = quote(&self.joints[joint].name);
        let closing = format!("'}}' closing joint {shown} (opened on line {open_line})");
        let Some(t) = found else {
            return self.unexpected(found, &closing);
        };
        let expected = format!("JOINT, End Site or '}}' in joint {shown}");
        let message = if ["MOTION", "ROOT", "HIERARCHY", "Frames:"]
            .iter()
            .any(|k| t.is(k))
        {
            format!("expected {closing}, found {}", quote(t.text))
        } else if Channel::from_name(t.text).is_some() {
            format!(
                "expected {expected}, found channel name {} (the CHANNELS line lists more \
                 names than its count)",
                quote(t.text)
            )
        } else if t.is("OFFSET") || t.is("CHANNELS") {
            format!("expected {expected}, found a second {}", t.text)
        } else {
            format!("expected {expected}, found {}", quote(t.text))
        };
        self.error(t.line, message)
    }

    /// Reads a whole-number header value such as the frame count.
    fn count(&mut self, expected: &str) -> Result<(usize, usize)> {
        let token = self.lex.next();
        match token.map(|t| (t.text.parse::<usize>(), t.line)) {
            Some((Ok(n), line)) => Ok((n, line)),
            _ => Err(self.unexpected(token, expected)),
        }
    }

    fn motion(&mut self) -> Result<(usize, f64, Vec<f64>)> {
        match self.lex.next() {
            Some(t) if t.is("MOTION") => {}
            Some(t) if t.is("ROOT") => {
                return Err(self.error(
                    t.line,
                    "expected MOTION after the hierarchy, found a second ROOT (files with more \
                     than one ROOT are not supported)"
                        .to_string(),
                ));
            }
            Some(t) if t.text == "}" => {
                return Err(self.error(
                    t.line,
                    "expected MOTION after the hierarchy, found '}' (more closing braces than \
                     opened joints)"
                        .to_string(),
                ));
            }
            other => return Err(self.unexpected(other, "MOTION after the hierarchy")),
        }
        self.expect_keyword("Frames:", "Frames: after MOTION")?;
        let (num_frames, frames_line) =
            self.count("a frame count (a whole number) after Frames:")?;
        self.expect_keyword("Frame", "Frame Time: after the frame count")?;
        let time_keyword = self.expect_keyword("Time:", "Frame Time: after the frame count")?;
        let time_token = self.lex.peek();
        if time_token.is_none_or(|t| t.line != time_keyword.line) {
            return Err(self.error(
                time_keyword.line,
                "expected the frame time in seconds after Frame Time: on the same line, found \
                 end of line"
                    .to_string(),
            ));
        }
        let frame_time = self.number(|| "the frame time in seconds".to_string())?;
        if frame_time <= 0.0 {
            return Err(self.unexpected(time_token, "a positive frame time"));
        }

        let layout: Vec<(usize, Channel)> = self
            .joints
            .iter()
            .enumerate()
            .flat_map(|(j, joint)| joint.channels.iter().map(move |&c| (j, c)))
            .collect();
        let num_channels = layout.len();
        if num_channels == 0 && num_frames > 0 {
            return Err(self.error(
                frames_line,
                format!(
                    "expected Frames: 0 for a hierarchy without channels, found Frames: \
                     {num_frames}"
                ),
            ));
        }
        let Some(total) = num_frames.checked_mul(num_channels) else {
            return Err(self.error(
                frames_line,
                format!(
                    "expected a frame count whose values fit in memory, found Frames: \
                     {num_frames} with {num_channels} channels per frame"
                ),
            ));
        };
        // Each value takes at least one character and a separator, so the rest of the text
        // bounds how many values can follow whatever the header claims.
        let mut motion = Vec::with_capacity(total.min(self.lex.remaining() / 2 + 1));
        // The line of each value of the current frame, and whether any channel moves a joint.
        let mut value_lines = vec![0usize; num_channels];
        let has_positions = layout.iter().any(|(_, c)| !c.is_rotation());
        let mut reach = Vec::new();
        for k in 0..total {
            let (frame, channel) = (k / num_channels, k % num_channels);
            let Some(token) = self.lex.peek() else {
                return Err(self.error(
                    self.lex.last_line,
                    format!(
                        "expected {total} motion values ({num_frames} frames of {num_channels} \
                         channels), found {k}: the text ends in frame {}",
                        frame + 1
                    ),
                ));
            };
            self.lex.next();
            value_lines[channel] = token.line;
            match parse_number(token.text) {
                Ok(v) => motion.push(v),
                Err(kind) => {
                    let (joint, c) = layout[channel];
                    let mut message = format!(
                        "expected {kind} (value {} of frame {}, {c} of joint {}), found {}",
                        channel + 1,
                        frame + 1,
                        quote(&self.joints[joint].name),
                        quote(token.text)
                    );
                    if channel == 0 && kind == "a number" {
                        // A word where a frame should start: most likely the values ran
                        // out and something else follows, so give the count as well.
                        message.push_str(&format!("; {k} of {total} motion values were read"));
                    }
                    return Err(self.error(token.line, message));
                }
            }
            if has_positions && channel + 1 == num_channels {
                let row = &motion[k + 1 - num_channels..];
                if let Some((j, site, r)) =
                    first_overreach(&self.joints, Some(row), MAX_VALUE, &mut reach)
                {
                    return Err(self.frame_overreach(j, site, r, frame, &layout, &value_lines));
                }
            }
        }
        if let Some(t) = self.lex.peek() {
            return Err(self.error(
                t.line,
                format!(
                    "expected end of file after {num_frames} frames of {num_channels} values, \
                     found more text: {}",
                    quote(t.text)
                ),
            ));
        }
        Ok((num_frames, frame_time, motion))
    }
}

impl Parser<'_> {
    /// The error for frame `frame` placing joint `j` (or its End Site `site`) `r` from the root:
    /// at the line of the first position value of the joint or of an ancestor, else of the
    /// frame's last value.
    fn frame_overreach(
        &self,
        j: usize,
        site: Option<usize>,
        r: f64,
        frame: usize,
        layout: &[(usize, Channel)],
        value_lines: &[usize],
    ) -> BvhError {
        let shown = quote(&self.joints[j].name);
        let what = match site {
            None => format!("joint {shown}"),
            Some(_) => format!("an End Site of joint {shown}"),
        };
        let mut chain = vec![j];
        while let Some(p) = self.joints[*chain.last().expect("not empty")].parent {
            chain.push(p);
        }
        let line = chain
            .iter()
            .find_map(|&a| {
                layout
                    .iter()
                    .position(|&(owner, c)| owner == a && !c.is_rotation())
            })
            .map_or(value_lines[value_lines.len() - 1], |i| value_lines[i]);
        self.error(
            line,
            format!(
                "expected position values that keep every joint within 1e12 units of the root, \
                 found {what} at {r:.3e} in frame {} (offsets and position channels along its \
                 chain summed)",
                frame + 1
            ),
        )
    }
}

/// Parses a BVH text.
///
/// Accepts LF, CRLF or mixed line endings, tabs or spaces, empty lines, keywords in any
/// ASCII case, any number (0 to 6) and order of channels per joint, and motion values laid
/// out over lines in any way: exactly `Frames` times the channel count values must follow
/// `Frame Time`. A leading UTF-8 byte order mark is skipped.
///
/// Refuses, with the line and what was expected: anything out of place, missing or extra
/// braces, a joint without a `CHANNELS` line (`CHANNELS 0` is a joint that does not move),
/// unknown channel names, channel counts that do not match, non-finite numbers and numbers
/// beyond [`MAX_VALUE`], offsets and position channels that place a joint or End Site further
/// than [`MAX_VALUE`] from the root (at rest or in a frame), a `Frame Time:` without its value
/// on the same line, a frame time that is not positive, empty or duplicate joint names,
/// nesting deeper than [`MAX_DEPTH`], more than one `ROOT`, too few or too many motion values,
/// and NUL characters (UTF-16 text).
pub fn parse(text: &str) -> std::result::Result<BvhDocument, BvhError> {
    parse_located(text).map(|(doc, _)| doc)
}

/// [`parse`], with the line of each joint's `ROOT` or `JOINT` keyword.
pub(crate) fn parse_located(
    text: &str,
) -> std::result::Result<(BvhDocument, Vec<usize>), BvhError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if let Some(at) = text.find('\0') {
        let line = 1 + text[..at].bytes().filter(|&b| b == b'\n').count();
        return Err(BvhError {
            line,
            message: "expected text, found a NUL character: the file looks like UTF-16 (save it \
                      as UTF-8 or ASCII)"
                .to_string(),
        });
    }
    let mut parser = Parser {
        lex: Lexer::new(text),
        joints: Vec::new(),
        names: HashMap::new(),
        offset_lines: Vec::new(),
    };
    parser.hierarchy()?;
    let (num_frames, frame_time, motion) = parser.motion()?;
    let lines = parser
        .joints
        .iter()
        .map(|j| parser.names[&j.name])
        .collect();
    let doc = BvhDocument {
        joints: parser.joints,
        frame_time,
        num_frames,
        motion,
    };
    Ok((doc, lines))
}
