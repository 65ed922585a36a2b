//! The JSON report of `sinew solve`: per goal and per attachment, the target, what was reached
//! (forward kinematics of the returned configuration) and the errors.

use super::*;

/// The `solve --json` object.
#[derive(Serialize, Debug)]
pub struct SolveJson {
    /// `converged`, `unreachable`, `max_iterations`, `stalled` or `timed_out`.
    pub status: &'static str,
    /// The method that ran (what `auto` chose, when it was asked for).
    pub method: &'static str,
    /// The frame held fixed.
    pub base: String,
    /// Iterations run.
    pub iterations: usize,
    /// Wall time of the solve [µs].
    pub time_us: Real,
    /// One entry per --goal and per --orient, in command-line order.
    pub goals: Vec<GoalJson>,
    /// One entry per --attach: the frame, what it is held to, and the distance left [file units].
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub attachments: Vec<AttachJson>,
    /// One entry per closed loop of the model: its name and the distance left [file units].
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub closures: Vec<crate::cmd::loops::ClosureJson>,
    /// Escapes from a stall made during the solve (bent chains, joints moved off their stops).
    pub escapes: usize,
    /// The solved pose, as in `fk --json`.
    pub joints: Vec<FramePose>,
    /// The solved configuration by joint name (the form `--from FILE.json` reads).
    pub joint_values: JointValues,
    /// With `--check-jacobian`: the largest difference among the three Jacobians at the start.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jacobian_max_diff: Option<Real>,
}

/// One goal's result in `solve --json`.
#[derive(Serialize, Debug)]
#[serde(untagged)]
pub enum GoalJson {
    /// A --goal.
    Position {
        /// Joint or frame name.
        joint: String,
        /// `position`.
        kind: &'static str,
        /// Target `[x, y, z]`.
        target: [Real; 3],
        /// Where the frame ended `[x, y, z]`.
        reached: [Real; 3],
        /// Distance between the two [file units].
        error: Real,
    },
    /// An --orient.
    Orientation {
        /// Joint or frame name.
        joint: String,
        /// `orientation`.
        kind: &'static str,
        /// Target rotation `[w, x, y, z]`.
        target: [Real; 4],
        /// The frame's final rotation `[w, x, y, z]`.
        reached: [Real; 4],
        /// Angle between the two [rad].
        error_rad: Real,
    },
}

pub(super) fn goal_results(
    model: &Model,
    ws: &Workspace,
    positions: &[PositionArg],
    orients: &[OrientArg],
) -> Vec<GoalJson> {
    let mut out = Vec::new();
    for p in positions {
        let Ok(f) = model.frame(&p.joint) else {
            continue;
        };
        let Ok(reached) = ws.frame_position(model, f) else {
            continue;
        };
        let target = Vec3::new(p.target[0], p.target[1], p.target[2]);
        out.push(GoalJson::Position {
            joint: p.joint.clone(),
            kind: "position",
            target: p.target,
            reached: vec3(&reached),
            error: (target - reached).norm(),
        });
    }
    for o in orients {
        let Ok(f) = model.frame(&o.joint) else {
            continue;
        };
        let Ok(reached) = ws.frame_pose(model, f).map(|x| x.rotation) else {
            continue;
        };
        let target = quat_from_wxyz(&o.target);
        out.push(GoalJson::Orientation {
            joint: o.joint.clone(),
            kind: "orientation",
            target: o.target,
            reached: quat_wxyz(&reached),
            error_rad: angle_of(&(target * reached.inverse())),
        });
    }
    out
}

/// One `--attach` in the JSON output.
#[derive(Serialize, Debug, Clone)]
pub struct AttachJson {
    /// Frame A.
    pub frame: String,
    /// Frame B.
    pub to: String,
    /// The point of B's frame A is held at [file units].
    pub point: [Real; 3],
    /// A's distance from that point at the solved pose [file units].
    pub error: Real,
}

/// The attachments' errors at the pose in `ws`.
pub(super) fn attachment_results(
    model: &Model,
    ws: &Workspace,
    problem: &Problem,
    attach: &[AttachArg],
) -> Result<Vec<AttachJson>, KinematicsError> {
    let relatives = problem.tasks().iter().filter_map(|t| match t {
        AnyTask::Relative(r) => Some(r),
        _ => None,
    });
    attach
        .iter()
        .zip(relatives)
        .map(|(a, r)| {
            Ok(AttachJson {
                frame: a.frame.clone(),
                to: a.to.clone(),
                point: a.point,
                error: r.error(model, ws)?.0,
            })
        })
        .collect()
}
