//! The rig description: which stages run in which order, read from a JSON file or built in code.
//!
//! # File format (JSON)
//!
//! ```json
//! {
//!   "root": "floating",
//!   "pull_axes": "all",
//!   "stages": [
//!     { "stage": "spine", "solver": "dls", "iterations": 20 },
//!     { "stage": "limb", "name": "left_leg", "upper": "left_thigh", "mid": "left_shin",
//!       "tip": "left_foot", "pole": "auto" },
//!     { "stage": "limb", "name": "left_arm", "upper": "left_upper_arm", "mid": "left_forearm",
//!       "tip": "left_hand", "pole": { "direction": [0, 0, -1] } },
//!     { "stage": "look_at", "joints": ["neck", "head"], "shares": [0.4, 0.6],
//!       "max_angle": 75, "eyes": true, "eye_max_angle": 30 },
//!     { "stage": "whole_body", "lambda": 0.05, "iterations": 20 }
//!   ]
//! }
//! ```
//!
//! - `root`: `"floating"` (default; the hips may be moved by a goal's pull) or `"fixed"` (the
//!   hips never move; a goal with pull > 0 is then an error).
//! - `pull_axes`: `"all"` (default; a pulling goal drags the hips toward it) or `"vertical"` (the
//!   hips only rise or sink along the up axis, e.g. to lower the hips when a leg cannot reach).
//! - `pull_keep_flex` [deg] (default 15): a pulling limb moves the hips before it straightens
//!   past this flexion, or past its input flexion when that is smaller;
//!   `pull_max_extension` [deg] (default 3): nor by more than this beyond its input flexion;
//!   `pull_min_flex` [deg] (default 3): nor past this flexion even when its input is straighter.
//! - `stages`, run in the listed order; each moves only its own joints and updates only their
//!   sub-trees:
//!   - `spine`: the chain from the `spine` role up to the `chest` role, driven by the chest goal;
//!     `solver` is `"dls"` (default), `"ccd"` or `"fabrik"`; `iterations` (default 20).
//!   - `limb`: a two-bone limb from role `upper` through `mid` to `tip` (the tip joint takes the
//!     goal's rotation); `pole` is `"auto"` (default: the middle joint keeps pointing where it
//!     points in the input pose, so a knee keeps pointing forward), `{"point": [x, y, z]}` (a
//!     world point the middle joint bends toward) or `{"direction": [x, y, z]}` (a world
//!     direction); `soften` in [0, 1] (default 1: off; see
//!     [`TwoBoneInput::soften`](crate::solver::analytic::TwoBoneInput)).
//!   - `look_at`: turns the `joints` (roles, from the neck down to the head, default
//!     `["neck", "head"]` or just the head when there is no neck) so that the head's forward axis
//!     points at the look-at target; `shares` splits the turn (default: the head takes half, the
//!     other joints share the rest); `max_angle` [deg] (default 75) limits the head's angle from
//!     the chest's forward direction; `eyes` (default true) also aims the eye joints when the map
//!     has them, within `eye_max_angle` [deg] (default 30) of the head's forward direction.
//!   - `whole_body`: a damped-least-squares pass over every goal at once (all joints from the
//!     hips out to each effector; the hips themselves move only by the pull), `lambda` the damping (default 0.05, in the residual's units),
//!     `iterations` (default 20); `prior` (default false) adds the pose prior as an extra task
//!     when one is given to the rig. It must be the last stage.
//!
//! `iterations` of either stage must be from 1 to [`MAX_ITERATIONS`] (10,000).
//!
//! A rig that contradicts itself (two stages moving one joint, a stage listed after one whose
//! effector it moves, a limb whose joints are not a chain, a whole-body pass that is not last)
//! is refused with [`RigError::Contradiction`](super::RigError::Contradiction).

use crate::math::Real;

/// Most iterations a `spine` or `whole_body` stage may ask for: a solve runs at most this many
/// per stage, so a description cannot make one solve run for hours. Real rigs use tens.
pub const MAX_ITERATIONS: usize = 10_000;

/// Whether the hips may move (by the pull stage).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum RootMode {
    /// The hips may be dragged by pulling goals.
    #[default]
    Floating,
    /// The hips stay where the input pose has them.
    Fixed,
}

/// Which way a pulling goal may move the hips.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum PullAxes {
    /// In any direction.
    #[default]
    All,
    /// Only along the up axis.
    Vertical,
}

/// The solver of a spine stage.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum SpineSolver {
    /// Damped least squares.
    #[default]
    Dls,
    /// Cyclic coordinate descent.
    Ccd,
    /// FABRIK.
    Fabrik,
}

/// Where a limb's middle joint bends toward.
#[derive(Clone, Debug, PartialEq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum PoleDesc {
    /// From the input pose: the middle joint keeps its current bend direction (for a hinged knee
    /// or elbow, the hinge's flexion axis keeps its direction about the root–target line, so a
    /// limb already on its target stays as it is).
    #[default]
    Auto,
    /// A world point [model units].
    Point([Real; 3]),
    /// A world direction.
    Direction([Real; 3]),
}

/// One stage of a rig.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(tag = "stage", rename_all = "snake_case", deny_unknown_fields)
)]
pub enum StageDesc {
    /// The spine chain, driven by the chest goal.
    Spine {
        /// Solver.
        #[cfg_attr(feature = "serde", serde(default))]
        solver: SpineSolver,
        /// Most iterations per solve.
        #[cfg_attr(feature = "serde", serde(default = "default_iterations"))]
        iterations: usize,
    },
    /// A two-bone limb.
    Limb {
        /// Stage name (unique).
        name: String,
        /// Role of the upper joint (shoulder or hip).
        upper: String,
        /// Role of the middle joint (elbow or knee).
        mid: String,
        /// Role of the tip joint (wrist or ankle).
        tip: String,
        /// Pole.
        #[cfg_attr(feature = "serde", serde(default))]
        pole: PoleDesc,
        /// Softening ratio in [0, 1] (1: off).
        #[cfg_attr(feature = "serde", serde(default = "one"))]
        soften: Real,
    },
    /// Head (and eye) look-at.
    LookAt {
        /// Roles of the joints that turn, from the neck down to the head (empty: the default).
        #[cfg_attr(feature = "serde", serde(default))]
        joints: Vec<String>,
        /// Share of the turn for each joint (empty: the default).
        #[cfg_attr(feature = "serde", serde(default))]
        shares: Vec<Real>,
        /// Largest angle of the head's forward axis from the chest's [deg].
        #[cfg_attr(feature = "serde", serde(default = "default_max_angle"))]
        max_angle: Real,
        /// Also aim the eyes.
        #[cfg_attr(feature = "serde", serde(default = "yes"))]
        eyes: bool,
        /// Largest angle of an eye from the head's forward axis [deg].
        #[cfg_attr(feature = "serde", serde(default = "default_eye_angle"))]
        eye_max_angle: Real,
    },
    /// The whole-body damped-least-squares pass (last).
    WholeBody {
        /// Damping.
        #[cfg_attr(feature = "serde", serde(default = "default_lambda"))]
        lambda: Real,
        /// Most iterations.
        #[cfg_attr(feature = "serde", serde(default = "default_iterations"))]
        iterations: usize,
        /// Add the pose prior given to the rig as an extra task.
        #[cfg_attr(feature = "serde", serde(default))]
        prior: bool,
    },
}

#[cfg(feature = "serde")]
fn default_iterations() -> usize {
    20
}
#[cfg(feature = "serde")]
fn one() -> Real {
    1.0
}
#[cfg(feature = "serde")]
fn yes() -> bool {
    true
}
#[cfg(feature = "serde")]
fn default_max_angle() -> Real {
    75.0
}
#[cfg(feature = "serde")]
fn default_eye_angle() -> Real {
    30.0
}
#[cfg(feature = "serde")]
fn default_keep_flex() -> Real {
    15.0
}
#[cfg(feature = "serde")]
fn default_max_extension() -> Real {
    3.0
}
#[cfg(feature = "serde")]
fn default_min_flex() -> Real {
    3.0
}
#[cfg(feature = "serde")]
fn default_lambda() -> Real {
    0.05
}

/// A rig description (see the [module docs](self)).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct RigDesc {
    /// Floating or fixed hips.
    #[cfg_attr(feature = "serde", serde(default))]
    pub root: RootMode,
    /// How pulling goals move the hips.
    #[cfg_attr(feature = "serde", serde(default))]
    pub pull_axes: PullAxes,
    /// A pulling limb moves the hips before it straightens past this flexion (or past its
    /// input flexion, when that is smaller) [deg]. Default 15. The hips take up the reach while
    /// the knee or elbow keeps a bend, so the limb never snaps through the straight, singular
    /// pose where the flexion changes fastest.
    #[cfg_attr(feature = "serde", serde(default = "default_keep_flex"))]
    pub pull_keep_flex: Real,
    /// A pulling limb also moves the hips before it straightens more than this beyond its input
    /// flexion [deg]. Default 3. Together with `pull_keep_flex`, the middle joint stays within
    /// this much of the input pose's bend, so it never has to catch up quickly.
    #[cfg_attr(feature = "serde", serde(default = "default_max_extension"))]
    pub pull_max_extension: Real,
    /// A pulling limb moves the hips before it straightens past this flexion, even when its
    /// input is straighter [deg]. Default 3. Near straight the flexion needed for a distance
    /// changes without bound (the singular pose); keeping this bend keeps it smooth.
    #[cfg_attr(feature = "serde", serde(default = "default_min_flex"))]
    pub pull_min_flex: Real,
    /// The stages, in order.
    pub stages: Vec<StageDesc>,
}

impl RigDesc {
    /// The default full-body rig: spine (DLS), both legs, both arms (automatic poles), and a
    /// head look-at with eyes; floating hips pulled in any direction; no whole-body pass.
    pub fn humanoid() -> RigDesc {
        let limb = |name: &str, upper: &str, mid: &str, tip: &str| StageDesc::Limb {
            name: name.into(),
            upper: upper.into(),
            mid: mid.into(),
            tip: tip.into(),
            pole: PoleDesc::Auto,
            soften: 1.0,
        };
        RigDesc {
            root: RootMode::Floating,
            pull_axes: PullAxes::All,
            pull_keep_flex: 15.0,
            pull_max_extension: 3.0,
            pull_min_flex: 3.0,
            stages: vec![
                StageDesc::Spine {
                    solver: SpineSolver::Dls,
                    iterations: 20,
                },
                limb("left_leg", "left_thigh", "left_shin", "left_foot"),
                limb("right_leg", "right_thigh", "right_shin", "right_foot"),
                limb("left_arm", "left_upper_arm", "left_forearm", "left_hand"),
                limb(
                    "right_arm",
                    "right_upper_arm",
                    "right_forearm",
                    "right_hand",
                ),
                StageDesc::LookAt {
                    joints: Vec::new(),
                    shares: Vec::new(),
                    max_angle: 75.0,
                    eyes: true,
                    eye_max_angle: 30.0,
                },
            ],
        }
    }

    /// The same rig with a whole-body pass appended (when it has none).
    pub fn with_whole_body(mut self, lambda: Real, iterations: usize) -> RigDesc {
        if !self
            .stages
            .iter()
            .any(|s| matches!(s, StageDesc::WholeBody { .. }))
        {
            self.stages.push(StageDesc::WholeBody {
                lambda,
                iterations,
                prior: false,
            });
        }
        self
    }

    /// Reads a description from JSON (see the [module docs](self)).
    #[cfg(feature = "serde")]
    pub fn from_json(text: &str) -> Result<RigDesc, super::RigError> {
        serde_json::from_str(text)
            .map_err(|e| super::RigError::File(format!("rig description: {e}")))
    }

    /// Writes the description as JSON.
    #[cfg(feature = "serde")]
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a rig description always serialises")
    }
}
