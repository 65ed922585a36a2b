//! The WebSocket protocol between the page and the server: JSON text messages, one object each,
//! with a `"type"` field.
//!
//! Every request may carry a `"seq"` number (an unsigned integer) that the reply repeats.
//! Unknown fields, wrong types, numbers that are not finite (`1e999`, or strings such as
//! `"NaN"`), arrays of the wrong length and oversized lists are refused with an
//! [`error`](Reply::Error) reply; the connection stays open. A message larger than
//! [`MAX_MESSAGE_BYTES`] closes the connection.
//!
//! # Requests (page to server)
//!
//! | `type` | fields | reply |
//! |---|---|---|
//! | `load` | | `model`, then `pose` |
//! | `solve` | `method`, `base`, `hold_base?: "position"\|"pose"`, `targets: [{frame, position: [x,y,z], orientation?: [x,y,z,w]}]`, `options?: {tolerance, angle_tolerance, max_iterations, damping, prior_weight}`, `trace?` | `solved` |
//! | `set_joint` | `joint`, `value` (clamped to the joint's limits) | `pose` |
//! | `reset` | | `pose` (the start pose) |
//! | `clip_frame` | `frame` | `clip_frame` (every clip's pose at that frame, with foot contacts) |
//! | `use_clip_frame` | `frame` | `pose` (the main clip's frame as the pose to solve from) |
//! | `workspace` | | `workspace` (the cloud the viewer was started with, `sinew view --workspace`) |
//! | `heartbeat` | | none: it only keeps the connection open |
//!
//! # Idle connections
//!
//! The server closes a connection that sends no message for 30 s (close code
//! [`IDLE_CLOSE_CODE`](crate::IDLE_CLOSE_CODE); the library's [`Limits`](crate::Limits) set the
//! time). The page sends a `heartbeat` every 10 s while it is open. A `heartbeat` does not
//! interrupt coalescing: it does not run a pending solve early.
//!
//! # Replies (server to page)
//!
//! `model` (the skeleton, the methods with their availability, the default options, the clips),
//! `pose`, `solved`, `clip_frame`, `workspace` ([`WorkspaceCloud`]), `error` (`message`, and
//! `near`: existing names close to an unknown one). See [`Reply`].
//!
//! # Coalescing
//!
//! The server reads every message already waiting on the socket before it solves. Consecutive
//! `solve` requests replace each other (each carries the whole target state), so a drag that
//! sends a thousand updates a second costs one solve per round trip, and the last reply always
//! answers the last request. Consecutive `set_joint` requests are applied in order and answered
//! by one `pose`. Every reply carries [`Stats`] counting messages and solves.

use serde::{Deserialize, Serialize};

/// Largest message (and frame) the server reads [bytes]; a larger one closes the connection.
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024;
/// Most targets in one `solve`.
pub const MAX_TARGETS: usize = 32;
/// Longest joint, frame or method name accepted [bytes].
pub const MAX_NAME_BYTES: usize = 256;
/// Largest absolute coordinate accepted [model units].
pub const MAX_COORDINATE: f64 = 1e6;
/// Most iterations one solve may ask for.
pub const MAX_ITERATIONS: u64 = 10_000;
/// Most iterations the error-per-iteration trace replays.
pub const MAX_TRACE: usize = 50;

/// A request from the page.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Request {
    /// Asks for the model description and the current pose.
    Load(Plain),
    /// Solves for the given targets from the current pose.
    Solve(SolveRequest),
    /// Sets one one-DOF joint (clamped to its limits).
    SetJoint(SetJoint),
    /// Goes back to the start pose.
    Reset(Plain),
    /// Asks for every clip's pose at a frame.
    ClipFrame(FrameRequest),
    /// Takes a frame of the main clip as the pose to solve from.
    UseClipFrame(FrameRequest),
    /// Keeps the connection from being closed as idle; not answered.
    Heartbeat(Plain),
    /// Asks for the workspace cloud.
    Workspace(Plain),
}

impl Request {
    /// The request's `seq`, if any.
    pub fn seq(&self) -> Option<u64> {
        match self {
            Request::Load(p)
            | Request::Reset(p)
            | Request::Heartbeat(p)
            | Request::Workspace(p) => p.seq,
            Request::Solve(s) => s.seq,
            Request::SetJoint(s) => s.seq,
            Request::ClipFrame(f) | Request::UseClipFrame(f) => f.seq,
        }
    }
}

/// A request without fields but `seq`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plain {
    /// Echoed in the reply.
    pub seq: Option<u64>,
}

/// `set_joint`: one joint's coordinate.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetJoint {
    /// Echoed in the reply.
    pub seq: Option<u64>,
    /// A revolute or prismatic joint.
    pub joint: String,
    /// Angle [rad] or displacement [model units].
    pub value: f64,
}

/// `clip_frame` and `use_clip_frame`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRequest {
    /// Echoed in the reply.
    pub seq: Option<u64>,
    /// Frame index in the main clip (other clips are sampled at the same time).
    pub frame: u64,
}

/// `solve`: the whole target state.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolveRequest {
    /// Echoed in the reply.
    pub seq: Option<u64>,
    /// A method id from the `model` reply's `methods`.
    pub method: String,
    /// The frame held fixed (default: the model's root, or the robot's base link).
    pub base: Option<String>,
    /// What a joint base holds: `"position"` (default; its own rotation turns with the chain) or
    /// `"pose"` (its whole frame), as `sinew solve --hold-base`.
    pub hold_base: Option<String>,
    /// The goals.
    pub targets: Vec<TargetSpec>,
    /// Solve options (each defaults when absent).
    #[serde(default)]
    pub options: OptionsSpec,
    /// Also report the error after each of the first iterations (up to [`MAX_TRACE`]).
    #[serde(default)]
    pub trace: bool,
}

/// One goal of a `solve`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// The frame to move (a joint, an end site, a link).
    pub frame: String,
    /// Where [model units], in the model's world frame.
    pub position: [f64; 3],
    /// The orientation as a quaternion `x, y, z, w` (normalised by the server); without it the
    /// goal is a position goal.
    pub orientation: Option<[f64; 4]>,
}

/// Solve options of a `solve`; absent ones take the defaults that the `model` reply lists.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptionsSpec {
    /// Position tolerance [model units].
    pub tolerance: Option<f64>,
    /// Orientation tolerance [rad].
    pub angle_tolerance: Option<f64>,
    /// Most iterations, 1 to [`MAX_ITERATIONS`].
    pub max_iterations: Option<u64>,
    /// Damping of the damped methods (DLS: `lambda`; adaptive DLS: its largest `lambda`;
    /// LM: the starting `lambda`) [1].
    pub damping: Option<f64>,
    /// Weight of the pose prior [m² per nat] (the command line's `--prior-weight`), for the
    /// methods that use one.
    pub prior_weight: Option<f64>,
}

/// Message and solve counts of one connection, sent with every reply.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stats {
    /// Messages received.
    pub messages: u64,
    /// Solves run.
    pub solves: u64,
    /// `solve` requests replaced by a later one before they ran.
    pub coalesced: u64,
}

/// A pose: every joint's and every other frame's world pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Per joint, `[x, y, z, qx, qy, qz, qw]` in the world.
    pub joints: Vec<[f64; 7]>,
    /// Per frame that is not a joint's own frame (end sites, links, tools), in model order.
    pub frames: Vec<[f64; 7]>,
    /// Per joint with a limit, the world pose of its placement (the joint at zero motion), for
    /// drawing limit arcs and cones; `null` for joints without limits.
    pub placements: Vec<Option<[f64; 7]>>,
    /// The configuration (length `nq`).
    pub q: Vec<f64>,
}

/// The outcome of one goal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetResult {
    /// The goal's frame.
    pub frame: String,
    /// Distance to the target [model units].
    pub position_error: f64,
    /// Angle to the target orientation [rad] (0 for a position goal).
    pub orientation_error: f64,
    /// Within tolerance.
    pub reached: bool,
    /// Beyond the reach of its chain from the base.
    pub unreachable: bool,
    /// Where the frame ended, `[x, y, z]`.
    pub position: [f64; 3],
}

/// One entry of the method list.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodInfo {
    /// Id used in `solve`.
    pub id: String,
    /// Label for people.
    pub label: String,
    /// Whether this build has it.
    pub available: bool,
    /// What it needs (goal kinds, chain shape), or why it is unavailable.
    pub note: String,
    /// The options it reads.
    pub options: Vec<String>,
}

/// The default solve options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DefaultOptions {
    /// Position tolerance [model units].
    pub tolerance: f64,
    /// Orientation tolerance [rad].
    pub angle_tolerance: f64,
    /// Most iterations.
    pub max_iterations: u64,
    /// Damping [1].
    pub damping: f64,
    /// Pose prior weight [m² per nat], converted to the model's units by its guessed unit.
    pub prior_weight: f64,
}

/// A joint in the `model` reply.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointInfo {
    /// Name.
    pub name: String,
    /// Parent joint index.
    pub parent: Option<usize>,
    /// `fixed`, `revolute`, `prismatic`, `spherical` or `free`.
    pub kind: String,
    /// Axis of a revolute or prismatic joint, in its placement frame.
    pub axis: Option<[f64; 3]>,
    /// First index in `q`.
    pub q_index: usize,
    /// Its limit, if any.
    pub limit: Option<LimitInfo>,
}

/// A joint limit in the `model` reply: an object tagged by `kind` (`range` with `lower`,
/// `upper`; `swing_twist` with `axis`, `swing`, `twist_min`, `twist_max`; `rotation_angle` with
/// `max`), the library's own form of a limit.
pub use sinew::model::LimitSummary as LimitInfo;

/// A frame that is not a joint's own frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameInfo {
    /// Name.
    pub name: String,
    /// The joint it moves with.
    pub joint: Option<usize>,
}

/// A skeleton: joints and other frames.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    /// The model's name.
    pub name: String,
    /// Joints, parents first.
    pub joints: Vec<JointInfo>,
    /// Other frames (end sites, links, tools).
    pub frames: Vec<FrameInfo>,
}

/// A clip in the `model` reply.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClipInfo {
    /// `clip` (the main clip) or `compare`.
    pub role: String,
    /// File name or built-in name.
    pub label: String,
    /// Number of frames.
    pub frames: usize,
    /// Seconds per frame, from the file.
    pub frame_time: f64,
    /// Its skeleton.
    pub skeleton: Skeleton,
    /// True when it animates the model being solved (its frames can be taken as start poses).
    pub same_model: bool,
    /// Frames whose contacts are detected: the heel (ankle joint) and toe points of both feet,
    /// from the humanoid map ([`sinew::humanoid`]); none for a skeleton without one.
    pub feet: Vec<String>,
    /// Pairs `[a frame of this clip, the frame of the first clip it maps to]`, drawn as lines
    /// (a retarget's key bodies); empty otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mapping: Vec<[String; 2]>,
}

/// How foot contacts are detected: by the library's detector ([`sinew::motion::contacts`]),
/// whose thresholds these are for the clip's skeleton.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactRule {
    /// A contact starts below this height above the clip's own floor [model units].
    pub height: f64,
    /// ... and slower than this plus `drift_gain` times the clip's drift [model units / s].
    pub speed: f64,
    /// How much the clip's drift (the windowed median speed of its slowest foot point) raises
    /// the speed threshold.
    pub drift_gain: f64,
}

/// A reply from the server.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Reply {
    /// The model, methods and clips.
    Model {
        /// Echo of the request.
        seq: Option<u64>,
        /// `bvh` or `urdf`.
        kind: String,
        /// The axis that points up in the model's coordinates: `y` (BVH) or `z` (URDF).
        up: String,
        /// The model's size (height of the rest pose, or reach) [model units], for the camera
        /// and the default tolerances.
        size: f64,
        /// The skeleton.
        skeleton: Skeleton,
        /// The default base frame (held fixed).
        base: String,
        /// Methods, available or not.
        methods: Vec<MethodInfo>,
        /// The method the page starts with.
        default_method: String,
        /// Default options.
        options: DefaultOptions,
        /// Clips, the main one first.
        clips: Vec<ClipInfo>,
        /// How contacts are detected (none without a clip or a humanoid skeleton).
        contact_rule: Option<ContactRule>,
        /// True when a workspace cloud was sampled (ask for it with `workspace`).
        #[serde(default)]
        workspace: bool,
        /// Counts.
        stats: Stats,
    },
    /// The workspace cloud.
    Workspace {
        /// Echo of the request.
        seq: Option<u64>,
        /// The cloud.
        cloud: WorkspaceCloud,
        /// Counts.
        stats: Stats,
    },
    /// The current pose.
    Pose {
        /// Echo of the request.
        seq: Option<u64>,
        /// The pose.
        pose: Pose,
        /// Counts.
        stats: Stats,
    },
    /// A solve's outcome and the pose it found.
    Solved {
        /// Echo of the request.
        seq: Option<u64>,
        /// The method asked for.
        method: String,
        /// The solver that ran: the method, or for `auto` what it chose (`two-bone`, `arm`,
        /// `lm`).
        solver: String,
        /// The base frame.
        base: String,
        /// `converged`, `unreachable`, `max_iterations`, `stalled` or `timed_out`.
        status: String,
        /// Iterations run.
        iterations: usize,
        /// Largest position error [model units].
        position_error: f64,
        /// Largest orientation error [rad].
        orientation_error: f64,
        /// Wall time of the solve [µs].
        time_us: f64,
        /// Per goal.
        targets: Vec<TargetResult>,
        /// Largest position error before the solve (iteration 0), then after each iteration
        /// `1..=k`, from replays of the same solve from the same start with `max_iterations = k`
        /// (`k` up to [`MAX_TRACE`], fewer when the replays would take more than 150 ms); empty
        /// unless asked for.
        trace: Vec<f64>,
        /// Largest orientation error, as `trace`.
        trace_orientation: Vec<f64>,
        /// The pose found.
        pose: Pose,
        /// Counts.
        stats: Stats,
    },
    /// Every clip's pose at one time.
    ClipFrame {
        /// Echo of the request.
        seq: Option<u64>,
        /// Frame index of the main clip.
        frame: usize,
        /// Time [s].
        time: f64,
        /// Per clip: its frame index, pose, and the foot frames in contact.
        clips: Vec<ClipPose>,
        /// Counts.
        stats: Stats,
    },
    /// A refused request.
    Error {
        /// Echo of the request, when it could be read.
        seq: Option<u64>,
        /// What is wrong.
        message: String,
        /// For an unknown name: the closest existing names.
        near: Vec<String>,
        /// Counts.
        stats: Stats,
    },
}

/// The sampled workspace of a chain's tip ([`sinew::workspace::sample`], as `sinew workspace`
/// samples it), in the model's world frame: one entry per sampled configuration in every list.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorkspaceCloud {
    /// The chain's base frame.
    pub base: String,
    /// The chain's tip frame.
    pub tip: String,
    /// Configurations sampled within the joint limits.
    pub samples: usize,
    /// The sampler's seed.
    pub seed: u64,
    /// The base frame's world pose at the start pose, `[x, y, z, qx, qy, qz, qw]`, which
    /// carries the samples from the base frame into the world.
    pub base_pose: [f64; 7],
    /// The tip's position of each sample in the world [model units].
    pub points: Vec<[f64; 3]>,
    /// The manipulability of each sample (the product of the tip Jacobian's singular values).
    pub manipulability: Vec<f64>,
    /// The largest of them.
    pub manipulability_max: f64,
    /// The closed form's geometry, when the chain has one.
    pub method: Option<String>,
    /// With a closed form: the number of its solutions for each sample's tip pose (a 7R arm at
    /// the sample's own swivel angle or held joint's value).
    pub solutions: Option<Vec<u8>>,
    /// With a closed form: how many of them are within the joint limits.
    pub within_limits: Option<Vec<u8>>,
    /// The largest distance of a sample from the base frame's origin [model units].
    pub reach: f64,
    /// The voxel estimate of the volume [model units^3].
    pub volume: f64,
}

/// One clip's pose in a `clip_frame` reply.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClipPose {
    /// `clip` or `compare`.
    pub role: String,
    /// Frame index in this clip.
    pub frame: usize,
    /// The pose (`q` included).
    pub pose: Pose,
    /// Foot frames in contact at this frame.
    pub contacts: Vec<String>,
}

/// A refused request: the message and, for an unknown name, near names.
#[derive(Clone, Debug, PartialEq)]
pub struct Refusal {
    /// What is wrong.
    pub message: String,
    /// Closest existing names.
    pub near: Vec<String>,
}

impl Refusal {
    /// A refusal without near names.
    pub fn new(message: impl Into<String>) -> Self {
        Refusal {
            message: message.into(),
            near: Vec::new(),
        }
    }
}

impl From<sinew::model::ModelError> for Refusal {
    fn from(e: sinew::model::ModelError) -> Self {
        Refusal::new(e.to_string())
    }
}

impl From<sinew::kinematics::KinematicsError> for Refusal {
    fn from(e: sinew::kinematics::KinematicsError) -> Self {
        Refusal::new(e.to_string())
    }
}

/// Reads one text message: JSON, a known `type`, fields of the right types. Numbers are checked
/// later, by the handler of each request.
pub fn parse_request(text: &str) -> Result<Request, (Option<u64>, Refusal)> {
    let value: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| (None, Refusal::new(format!("not valid JSON: {e}"))))?;
    let seq = value.get("seq").and_then(|s| s.as_u64());
    if !value.is_object() {
        return Err((seq, Refusal::new("a message must be a JSON object")));
    }
    match value.get("type") {
        Some(serde_json::Value::String(_)) => {}
        Some(_) => return Err((seq, Refusal::new("the field 'type' must be a string"))),
        None => return Err((seq, Refusal::new("the message has no 'type' field"))),
    }
    serde_json::from_value(value).map_err(|e| (seq, Refusal::new(format!("bad message: {e}"))))
}

/// Checks a name's length.
pub(crate) fn check_name(what: &str, name: &str) -> Result<(), Refusal> {
    if name.len() > MAX_NAME_BYTES {
        return Err(Refusal::new(format!(
            "{what} name is {} bytes long; at most {MAX_NAME_BYTES}",
            name.len()
        )));
    }
    Ok(())
}

/// Checks that a number is finite and within `[-limit, limit]`.
pub(crate) fn check_number(what: &str, x: f64, limit: f64) -> Result<f64, Refusal> {
    if !x.is_finite() {
        return Err(Refusal::new(format!("{what} is not a finite number")));
    }
    if x.abs() > limit {
        return Err(Refusal::new(format!(
            "{what} = {x} is out of range (at most {limit} in size)"
        )));
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_solve() {
        let r = parse_request(
            r#"{"type":"solve","seq":3,"method":"dls","base":null,
                "targets":[{"frame":"lWrist","position":[0.1,1,0.2]}],"options":{"tolerance":1e-3}}"#,
        )
        .unwrap();
        let Request::Solve(s) = r else { panic!() };
        assert_eq!(s.seq, Some(3));
        assert_eq!(s.targets[0].position, [0.1, 1.0, 0.2]);
        assert_eq!(s.options.tolerance, Some(1e-3));
        assert!(!s.trace);
    }

    #[test]
    fn refuses_bad_messages() {
        for (text, needle) in [
            ("not json", "not valid JSON"),
            ("[1,2]", "JSON object"),
            (r#"{"seq":1}"#, "no 'type'"),
            (r#"{"type":5}"#, "must be a string"),
            (r#"{"type":"fly"}"#, "unknown variant"),
            (r#"{"type":"load","extra":1}"#, "unknown field"),
            (
                r#"{"type":"set_joint","joint":"a","value":"NaN"}"#,
                "invalid type",
            ),
            (r#"{"type":"set_joint","joint":"a","value":1e999}"#, "JSON"),
            (
                r#"{"type":"solve","method":"dls","targets":[{"frame":"a","position":[1,2]}]}"#,
                "length",
            ),
        ] {
            let e = parse_request(text).unwrap_err().1.message;
            assert!(e.contains(needle), "{text}: {e}");
        }
        let (seq, _) = parse_request(r#"{"type":"fly","seq":9}"#).unwrap_err();
        assert_eq!(seq, Some(9));
    }
}
