//! `sinew info MODEL`: the joint tree, degrees of freedom, limits, bone lengths, frames, clip.

use crate::models::{self, Loaded};
use crate::output::{CUT_NOTE, is_cut, pad, quat_wxyz, table_name, vec3, write_json};
use crate::{CmdResult, Outcome};
use serde::Serialize;
use sinew::math::Real;
use sinew::model::{FrameId, JointKind, JointLimit, LimitSummary, Model};
use std::io::Write;

/// Show a model's joint tree: kinds, degrees of freedom, limits, bone lengths, frames, clip.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A built-in model (humanoid, panda, ur5, iiwa, g1) or a path to a .bvh or .urdf file.
    #[arg(value_name = "MODEL")]
    pub model: String,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// The `info --json` object.
#[derive(Serialize, Debug)]
pub struct InfoJson {
    /// The model's name (robot name, or the BVH file stem).
    pub name: String,
    /// `bvh`, `urdf`, `mjcf` or `sdf`.
    pub format: &'static str,
    /// Length of a configuration vector.
    pub nq: usize,
    /// Degrees of freedom.
    pub nv: usize,
    /// Every joint, parents first.
    pub joints: Vec<JointJson>,
    /// The frames that are not a joint's own frame (End Sites, URDF links, tool frames).
    pub frames: Vec<FrameJson>,
    /// The motion clip (BVH), or null.
    pub clip: Option<ClipJson>,
    /// The closed loops (SDF, MJCF), each held by every solve.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub loops: Vec<crate::cmd::loops::LoopJson>,
}

/// One joint in `info --json`.
#[derive(Serialize, Debug)]
pub struct JointJson {
    /// Joint name.
    pub name: String,
    /// Parent joint name, null for a root.
    pub parent: Option<String>,
    /// `fixed`, `revolute`, `prismatic`, `spherical` or `free`.
    pub kind: &'static str,
    /// Degrees of freedom.
    pub dof: usize,
    /// Motion axis of a revolute or prismatic joint (placement frame), else null.
    pub axis: Option<[Real; 3]>,
    /// Limits (radians for angles, model units for lengths), null when unlimited.
    #[serde(serialize_with = "write_limit")]
    pub limit: Option<LimitSummary>,
    /// Placement translation in the parent's frame [model units]; its norm is the bone length.
    pub offset: [Real; 3],
    /// Placement rotation in the parent's frame `[w, x, y, z]`.
    pub rotation: [Real; 4],
}

/// How `info --json` writes a joint limit ([`LimitSummary`], whose fields it names): untagged,
/// the variant told by its keys, a rotation-angle limit's bound as `max_angle`.
#[derive(Serialize)]
#[serde(remote = "LimitSummary", untagged)]
pub enum LimitJson {
    /// `{"lower", "upper"}`: a range of a one-DOF joint [rad] or [model units].
    Range { lower: Real, upper: Real },
    /// `{"axis", "swing", "twist_min", "twist_max"}`: a swing-twist cone of a ball joint [rad].
    SwingTwist {
        axis: [Real; 3],
        swing: Real,
        twist_min: Real,
        twist_max: Real,
    },
    /// `{"max_angle"}`: a limit on a ball joint's total rotation angle, about any axis [rad].
    RotationAngle {
        #[serde(rename = "max_angle")]
        max: Real,
    },
}

/// Writes an optional limit in the form of [`LimitJson`], null when unlimited.
fn write_limit<S: serde::Serializer>(l: &Option<LimitSummary>, s: S) -> Result<S::Ok, S::Error> {
    #[derive(Serialize)]
    struct Json<'a>(#[serde(with = "LimitJson")] &'a LimitSummary);
    l.as_ref().map(Json).serialize(s)
}

/// A frame in `info --json`.
#[derive(Serialize, Debug)]
pub struct FrameJson {
    /// Frame name.
    pub name: String,
    /// The joint it moves with, null when fixed in the world.
    pub joint: Option<String>,
    /// Placement translation in that joint's frame [model units].
    pub offset: [Real; 3],
}

/// The clip in `info --json`.
#[derive(Serialize, Debug)]
pub struct ClipJson {
    /// Number of frames.
    pub frames: usize,
    /// Seconds per frame.
    pub frame_time: Real,
}

fn axis_of(kind: &JointKind) -> Option<[Real; 3]> {
    match kind {
        JointKind::Revolute { axis } | JointKind::Prismatic { axis } => Some(vec3(axis)),
        _ => None,
    }
}

/// The `info --json` object of a loaded model.
pub fn info_json(loaded: &Loaded) -> InfoJson {
    let m = loaded.model();
    let joints = m
        .joints()
        .iter()
        .map(|j| JointJson {
            name: j.name.clone(),
            parent: j.parent.map(|p| m.joints()[p.0].name.clone()),
            kind: j.kind.name(),
            dof: j.kind.nv(),
            axis: axis_of(&j.kind),
            limit: j.limit.summary(),
            offset: vec3(&j.parent_from_joint.translation.vector),
            rotation: quat_wxyz(&j.parent_from_joint.rotation),
        })
        .collect();
    let frames = extra_frames(m)
        .map(|f| {
            let fr = &m.frames()[f.0];
            FrameJson {
                name: fr.name.clone(),
                joint: fr.joint.map(|j| m.joints()[j.0].name.clone()),
                offset: vec3(&fr.joint_from_frame.translation.vector),
            }
        })
        .collect();
    InfoJson {
        name: m.name().to_string(),
        format: loaded.format(),
        nq: m.nq(),
        nv: m.nv(),
        joints,
        frames,
        clip: loaded.clip().map(|c| ClipJson {
            frames: c.len(),
            frame_time: c.frame_time,
        }),
        loops: crate::cmd::loops::list(loaded),
    }
}

/// The frames that are not a joint's own frame.
fn extra_frames(m: &Model) -> impl Iterator<Item = FrameId> + '_ {
    (m.joints().len()..m.frames().len()).map(FrameId)
}

fn limit_text(kind: &JointKind, l: &JointLimit) -> String {
    match (kind, l) {
        (_, JointLimit::None) => match kind {
            JointKind::Fixed => String::new(),
            _ => "none".to_string(),
        },
        (JointKind::Revolute { .. }, JointLimit::Range { lower, upper }) => {
            format!("[{:.1}°, {:.1}°]", lower.to_degrees(), upper.to_degrees())
        }
        (_, JointLimit::Range { lower, upper }) => format!("[{lower:.4}, {upper:.4}]"),
        (
            _,
            JointLimit::SwingTwist {
                swing,
                twist_min,
                twist_max,
                ..
            },
        ) => format!(
            "swing {:.1}°, twist [{:.1}°, {:.1}°]",
            swing.to_degrees(),
            twist_min.to_degrees(),
            twist_max.to_degrees()
        ),
        (_, JointLimit::RotationAngle { max }) => {
            format!("rotation angle <= {:.1}°", max.to_degrees())
        }
    }
}

/// Runs `sinew info`.
pub fn run(args: Args, out: &mut dyn Write) -> CmdResult {
    let loaded = models::resolve(&args.model)?;
    if args.json {
        write_json(out, &info_json(&loaded))?;
        return Ok(Outcome::Done);
    }
    write_human(&loaded, out)?;
    Ok(Outcome::Done)
}

fn write_human(loaded: &Loaded, out: &mut dyn Write) -> Result<(), crate::CliError> {
    let m = loaded.model();
    let format = match loaded.format() {
        "gltf" => "glTF".to_string(),
        f => f.to_ascii_uppercase(),
    };
    let frame_word = if loaded.format() == "gltf" {
        "frames (nodes below joints)"
    } else if loaded.is_robot() {
        "links and frames"
    } else {
        "End Sites"
    };
    writeln!(
        out,
        "model   {} ({format}, from {})",
        m.name(),
        loaded.label
    )?;
    let mut kinds: Vec<(&str, usize)> = Vec::new();
    for j in m.joints() {
        match kinds.iter_mut().find(|(k, _)| *k == j.kind.name()) {
            Some((_, n)) => *n += 1,
            None => kinds.push((j.kind.name(), 1)),
        }
    }
    let kinds = kinds
        .iter()
        .map(|(k, n)| format!("{n} {k}"))
        .collect::<Vec<_>>()
        .join(", ");
    writeln!(out, "joints  {} ({kinds})", m.joints().len())?;
    writeln!(
        out,
        "frames  {} {frame_word}",
        m.frames().len() - m.joints().len()
    )?;
    writeln!(
        out,
        "dof     nq {} (configuration values), nv {} (degrees of freedom)",
        m.nq(),
        m.nv()
    )?;
    match loaded.clip() {
        Some(c) => {
            let fps = if c.frame_time > 0.0 {
                format!(", {:.1} fps", 1.0 / c.frame_time)
            } else {
                String::new()
            };
            writeln!(
                out,
                "clip    {} frames, frame time {} s{fps}, {:.2} s long",
                c.len(),
                c.frame_time,
                c.frame_time * c.len() as Real
            )?;
        }
        None => writeln!(out, "clip    none")?,
    }
    for l in crate::cmd::loops::list(loaded) {
        writeln!(
            out,
            "loop    {} ({}) closes {} to {}",
            l.name, l.kind, l.joins[0], l.joins[1]
        )?;
    }
    for n in &loaded.notes {
        writeln!(out, "note    {n}")?;
    }
    writeln!(out)?;

    // Rows: (indented name, kind, dof, bone length, limit).
    let mut rows: Vec<(String, String, String, String, String)> = Vec::new();
    let mut depth = vec![0usize; m.joints().len()];
    let mut cut = false;
    let mut deep = false;
    let mut label = |d: usize, name: &str| {
        cut |= is_cut(name);
        deep |= d > MAX_INDENT;
        tree_label(d, name)
    };
    let frame_row = |f: FrameId, d: usize, label: &mut dyn FnMut(usize, &str) -> String| {
        let fr = &m.frames()[f.0];
        let kind = match loaded.format() {
            "urdf" => "link",
            "gltf" => "frame",
            _ => "end site",
        };
        (
            label(d, &fr.name),
            kind.to_string(),
            String::new(),
            format!("{:.4}", fr.joint_from_frame.translation.vector.norm()),
            String::new(),
        )
    };
    // The extra frames of each joint (in model order), gathered once so that the printout is
    // linear in the number of joints and frames.
    let mut frames_of: Vec<Vec<FrameId>> = vec![Vec::new(); m.joints().len()];
    for f in extra_frames(m) {
        match m.frames()[f.0].joint {
            Some(j) => frames_of[j.0].push(f),
            None => rows.push(frame_row(f, 0, &mut label)),
        }
    }
    for (i, j) in m.joints().iter().enumerate() {
        depth[i] = j.parent.map_or(0, |p| depth[p.0] + 1);
        let d = depth[i];
        rows.push((
            label(d, &j.name),
            j.kind.name().to_string(),
            j.kind.nv().to_string(),
            format!("{:.4}", j.parent_from_joint.translation.vector.norm()),
            limit_text(&j.kind, &j.limit),
        ));
        for &f in &frames_of[i] {
            rows.push(frame_row(f, d + 1, &mut label));
        }
    }
    let w = rows
        .iter()
        .map(|r| r.0.chars().count())
        .max()
        .unwrap_or(0)
        .max(10);
    writeln!(
        out,
        "{}  {:<9}  {:>3}  {:>8}  limit",
        pad("joint tree", w),
        "kind",
        "dof",
        "bone"
    )?;
    for (name, kind, dof, bone, limit) in rows {
        writeln!(
            out,
            "{}  {kind:<9}  {dof:>3}  {bone:>8}  {limit}",
            pad(&name, w)
        )?;
    }
    writeln!(
        out,
        "\nbone: length of the offset from the parent [file units]; limits in degrees for revolute joints and rotation angles"
    )?;
    if deep {
        writeln!(
            out,
            "tree: joints more than {MAX_INDENT} levels deep are shown at that indentation with \
             their level, as in '[17] name'"
        )?;
    }
    if cut {
        writeln!(out, "{CUT_NOTE}")?;
    }
    Ok(())
}

/// Deepest level of the tree printout that is shown by indentation; deeper rows show their level
/// instead, so the printout stays linear in the number of joints.
const MAX_INDENT: usize = 16;

/// A row label of the tree: the name, indented two spaces per level up to [`MAX_INDENT`], then
/// `[level]` before the name; long names are cut ([`table_name`]).
fn tree_label(depth: usize, name: &str) -> String {
    let name = table_name(name);
    if depth <= MAX_INDENT {
        format!("{}{name}", "  ".repeat(depth))
    } else {
        format!("{}[{depth}] {name}", "  ".repeat(MAX_INDENT))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sinew::math::{UnitVec3, Vec3};

    /// Each kind of limit writes the keys README.md's `info --json` section names, in its order.
    #[test]
    fn limits_write_in_the_documented_form() {
        #[derive(Serialize)]
        struct Joint {
            #[serde(serialize_with = "write_limit")]
            limit: Option<LimitSummary>,
        }
        let cases = [
            (JointLimit::None, r#"{"limit":null}"#),
            (
                JointLimit::Range {
                    lower: -1.0,
                    upper: 0.5,
                },
                r#"{"limit":{"lower":-1.0,"upper":0.5}}"#,
            ),
            (
                JointLimit::SwingTwist {
                    axis: UnitVec3::new_normalize(Vec3::new(0.0, 0.0, 2.0)),
                    swing: 0.5,
                    twist_min: -0.25,
                    twist_max: 0.75,
                },
                r#"{"limit":{"axis":[0.0,0.0,1.0],"swing":0.5,"twist_min":-0.25,"twist_max":0.75}}"#,
            ),
            (
                JointLimit::RotationAngle { max: 1.5 },
                r#"{"limit":{"max_angle":1.5}}"#,
            ),
        ];
        for (limit, want) in cases {
            let got = serde_json::to_string(&Joint {
                limit: limit.summary(),
            })
            .unwrap();
            assert_eq!(got, want, "{limit:?}");
        }
    }
}
