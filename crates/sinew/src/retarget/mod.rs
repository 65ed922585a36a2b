//! Retargeting: a human motion clip onto a humanoid robot or another skeleton.
//!
//! [`retarget`] takes a source clip (a BVH character with its [`HumanoidMap`]) and a [`Target`]
//! (a robot with a floating base, [`Target::robot`], or a BVH character,
//! [`Target::character`]) and solves every frame on the differential engine:
//!
//! 1. **Mapping** ([`mapping`]): key bodies (pelvis, torso, head, hips, knees, ankles, shoulders,
//!    elbows, wrists) on both sides; a missing one is an error naming it.
//! 2. **Scale** ([`scale`]): target over source segment lengths, legs, arms and torso separately
//!    (or one factor for all).
//! 3. **Targets** ([`plan`]): the source's key bodies put in the target's world (its up axis
//!    and forward direction), the pelvis and feet scaled by the legs' factor about the world
//!    origin (so the root's travel scales with the legs), the arms by the arms' factor from the
//!    target's own shoulders, the head by the torso's; rotations of the pelvis, torso and feet
//!    as the source's turns from its rest pose applied to the target's rest pose. Contacts of the
//!    source's feet ([`detect_contacts`](crate::motion::contacts::detect_contacts)) hold the
//!    target's foot where it landed, flat, on the ground; between contacts the foot follows the
//!    source with the corrections blended, never below the ground.
//! 4. **Solve** ([`solve`]): one [`Problem`](crate::solver::Problem) built once and reused, each
//!    frame warm-started from the previous one: the pelvis pose and both feet's poses at
//!    priority 0; the torso's orientation, wrists, elbows, knees and head at priority 1 (in the
//!    null space of the first), with damping toward the previous frame; configuration limits and
//!    the model's velocity limits (dt = 1 / fps) hard. After a solve, a foot whose sole points
//!    dip below the ground is raised and the frame solved again. Where the pelvis lagged its
//!    target (the feet's constraints held it back), the lag is spread over a window of the
//!    clip and the clip solved again from the first such frame ([`settle`]), so the pelvis pops
//!    back less when a foot lets go.
//! 5. **Report** ([`report`]): tracking error, foot slide in contact, ground penetration, limit
//!    and velocity-limit violations, largest per-frame joint change and jerk, speed.
//!
//! Outputs ([`output`]): CSV (root position, root quaternion x y z w, joint values), NumPy
//! `.npz`, and BVH for a character target.
//!
//! Self-collision: a robot's capsules ([`crate::collision`], from its URDF's link offsets and
//! primitive shapes) kept apart in each stage: the legs' pairs (a leg against anything but an
//! arm) and the
//! feet above the ground in the first, the arms' and torso's pairs in the second. A pair near
//! contact (closer than 0.005 leg lengths) is a hard inequality constraint of the stage's step
//! ([`HardPairs`](crate::collision::HardPairs), kept by the engine with the box of the limits;
//! a trial pose that leaves a pair overlapping is shortened, never accepted), and one-sided
//! [`Clearance`](crate::collision::Clearance) penalty rows (20 times the wrist goal) keep a
//! soft margin of 0.01 leg lengths above it ([`RetargetOptions::hard_self_collision`] false:
//! the rows alone). The report measures the smallest distance over every pair on every frame.

#[cfg(all(feature = "urdf", feature = "serde"))]
pub mod load;
pub mod mapping;
pub mod output;
pub mod plan;
pub mod report;
pub mod scale;
pub mod settle;
pub mod solve;

#[cfg(all(feature = "urdf", feature = "serde"))]
pub use load::{TargetFormat, TargetLoad};
pub use mapping::{BodyMap, KeyBody};
pub use report::RetargetReport;
pub use scale::{Scale, Segments};

use crate::humanoid::{HumanoidMap, Role, Side};
use crate::io::bvh::{Bvh, Clip};
use crate::kinematics::{Workspace, fk_trusted};
use crate::math::{Iso3, Real, Vec3};
use crate::model::{FrameId, JointKind, Model};

/// Why a retarget cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RetargetError {
    /// Required key bodies are missing.
    #[error(
        "{what}: no key bodies found for {} (give them in a mapping file)",
        .missing.join(", ")
    )]
    MissingBodies {
        /// Which skeleton.
        what: String,
        /// The missing key bodies' names.
        missing: Vec<String>,
    },
    /// The source has no recognisable humanoid.
    #[error("source: {0}")]
    Source(String),
    /// The target robot has no floating base.
    #[error(
        "target '{0}' has no floating base (its root is fixed in the world): give --floating-base, or a URDF with a floating joint"
    )]
    NoFloatingBase(String),
    /// A mapping file that cannot be used.
    #[error("mapping file: {0}")]
    MapFile(String),
    /// An option out of range.
    #[error("{name}: {what}")]
    BadOption {
        /// The option.
        name: &'static str,
        /// What is wrong.
        what: String,
    },
    /// The self-collision capsules cannot be made.
    #[error("self-collision: {0}")]
    Collision(String),
    /// The solver refused the problem.
    #[error(transparent)]
    Solve(#[from] crate::solver::SolveError),
    /// The model refused a change.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// A configuration (a frame, a rest pose) of the wrong length for its model.
    #[error(transparent)]
    Config(#[from] crate::model::config::ConfigError),
    /// A humanoid map of another model.
    #[error(transparent)]
    Humanoid(#[from] crate::humanoid::HumanoidError),
    /// A frame index past the plan's end.
    #[error("frame {frame} of a plan of {frames} frames")]
    FrameOutOfRange {
        /// The frame asked for.
        frame: usize,
        /// The plan's frames.
        frames: usize,
    },
    /// The target's document could not be read.
    #[error("target '{target}': {message}")]
    Load {
        /// The target's name or file.
        target: String,
        /// The reader's message (with the line).
        message: String,
    },
}

/// What a target is.
#[derive(Clone, Debug)]
pub enum TargetKind {
    /// A robot (Z up, X forward); written as CSV or NPZ.
    Robot,
    /// A BVH character; written as BVH in its own channel layout.
    Character(Box<Bvh>),
}

/// A sole point of a foot: a sphere (centre in the ankle key body's frame, radius) that must stay
/// above the ground.
pub type SolePoint = (Vec3, Real);

/// A retarget target: the model (with a world frame added), its key bodies, its world axes, rest
/// pose and feet.
#[derive(Clone, Debug)]
pub struct Target {
    /// The model, with a frame fixed in the world (the solve's base).
    pub model: Model,
    /// Its key bodies.
    pub map: BodyMap,
    /// Robot or character.
    pub kind: TargetKind,
    /// World up (unit).
    pub up: Vec3,
    /// World forward of the rest pose (unit, horizontal).
    pub forward: Vec3,
    /// The rest configuration.
    pub rest: Vec<Real>,
    /// Sole points of the left and right foot.
    pub soles: [Vec<SolePoint>; 2],
    /// Metres per model unit (1 for robots), for the report.
    pub metres_per_unit: Real,
    /// Self-collision capsules and the pairs kept apart (a robot's, from its URDF:
    /// [`CapsuleSet::from_urdf`](crate::collision::CapsuleSet::from_urdf)); `None`: no
    /// self-collision handling (a character).
    pub capsules: Option<crate::collision::CapsuleSet>,
    pub(crate) world: FrameId,
}

fn add_world_frame(model: &Model) -> Result<(Model, FrameId), RetargetError> {
    let mut name = "world".to_string();
    while model.frame(&name).is_ok() {
        name.push('_');
    }
    let m = model.with_frame(&name, None, Iso3::identity())?;
    let f = m.frame(&name)?;
    Ok((m, f))
}

impl Target {
    /// A robot target: `model` must have a floating base ([`Model::with_floating_base`]); key
    /// bodies found by [`BodyMap::detect_robot`] unless `map` is given; `soles` are the sole
    /// points of the ankle links (from the URDF's primitive collision shapes,
    /// [`sole_points_from_urdf`]); a foot without any uses its ankle frame's origin, at the
    /// lowest point of the robot at rest.
    pub fn robot(
        model: &Model,
        map: Option<BodyMap>,
        soles: Option<[Vec<SolePoint>; 2]>,
    ) -> Result<Target, RetargetError> {
        if !model.has_floating_base() {
            return Err(RetargetError::NoFloatingBase(model.name().to_string()));
        }
        let map = map.unwrap_or_else(|| BodyMap::detect_robot(model));
        map.check(&format!("target '{}'", model.name()))?;
        let (model, world) = add_world_frame(model)?;
        let soles = soles.unwrap_or_default();
        let soles = [0, 1].map(|i| {
            if soles[i].is_empty() {
                vec![(Vec3::zeros(), 0.0)]
            } else {
                soles[i].clone()
            }
        });
        Ok(Target {
            rest: model.neutral(),
            model,
            map,
            kind: TargetKind::Robot,
            up: Vec3::z(),
            forward: Vec3::x(),
            soles,
            metres_per_unit: 1.0,
            capsules: None,
            world,
        })
    }

    /// A robot target from a URDF document: a free root added when the file has no floating
    /// joint, key bodies found by [`BodyMap::detect_robot`] and overridden by the mapping file
    /// `map_json` (see [`mapping`]), sole points from its collision primitives. The built-in
    /// `g1` is `Target::from_urdf(sinew::io::builtin::builtin("g1").unwrap().text, None)`.
    #[cfg(all(feature = "urdf", feature = "serde"))]
    pub fn from_urdf(urdf: &str, map_json: Option<&str>) -> Result<Target, RetargetError> {
        let opts = crate::io::urdf::UrdfOptions {
            floating_base: true,
            ..Default::default()
        };
        let model = crate::io::urdf::parse_urdf(urdf, &opts)
            .map_err(|e| RetargetError::BadOption {
                name: "target",
                what: e.to_string(),
            })?
            .model;
        Target::from_urdf_model(urdf, &model, map_json)
    }

    /// [`Target::from_urdf`] on a model already loaded from the URDF document `urdf` (which must
    /// have a floating base).
    #[cfg(all(feature = "urdf", feature = "serde"))]
    pub fn from_urdf_model(
        urdf: &str,
        model: &Model,
        map_json: Option<&str>,
    ) -> Result<Target, RetargetError> {
        if !model.has_floating_base() {
            return Err(RetargetError::NoFloatingBase(model.name().to_string()));
        }
        let mut map = BodyMap::detect_robot(model);
        if let Some(t) = map_json {
            map.apply_json(model, t)?;
        }
        map.check(&format!("target '{}'", model.name()))?;
        let soles = sole_points_from_urdf(urdf, &map, model);
        let mut target = Target::robot(model, Some(map), Some(soles))?;
        // Capsules on the model with its world frame (links found by name), default pairs.
        let set = crate::collision::CapsuleSet::from_urdf(&target.model, urdf)
            .map_err(|e| RetargetError::Collision(e.to_string()))?;
        target.capsules = Some(set);
        Ok(target)
    }

    /// A character target from a BVH file: key bodies from its humanoid map (`map` overrides the
    /// detected one); up and forward from its rest pose; sole points at the foot's joints and
    /// End Sites.
    pub fn character(bvh: Bvh, map: Option<HumanoidMap>) -> Result<Target, RetargetError> {
        let model = &bvh.model;
        let hm = match map {
            Some(m) => m,
            None => HumanoidMap::detect(model)
                .map_err(|e| RetargetError::Source(format!("target: {e}")))?,
        };
        let body = BodyMap::from_humanoid(model, &hm)?;
        body.check(&format!("target '{}'", model.name()))?;
        let bf = hm.body_frame_at(model);
        let up = crate::humanoid::nearest_axis(&bf.up);
        let fwd = bf.forward - up * up.dot(&bf.forward);
        let forward = if fwd.norm() > 1e-9 {
            fwd.normalize()
        } else {
            crate::solver::analytic::any_perpendicular(&up)
        };
        let rest = model.neutral();
        let soles = character_soles(model, &hm, &body, &rest);
        let metres_per_unit = hm.length_unit().unwrap_or(1.0);
        let (m, world) = add_world_frame(model)?;
        Ok(Target {
            model: m,
            map: body,
            kind: TargetKind::Character(Box::new(bvh)),
            up,
            forward,
            rest,
            soles,
            metres_per_unit,
            capsules: None,
            world,
        })
    }

    /// True for a robot target.
    pub fn is_robot(&self) -> bool {
        matches!(self.kind, TargetKind::Robot)
    }

    /// The joints whose values are written as the robot's degrees of freedom: every one-DOF
    /// joint, in model order (a URDF's depth-first order).
    pub fn dof_joints(&self) -> Vec<usize> {
        self.model
            .joints()
            .iter()
            .enumerate()
            .filter(|(_, j)| j.kind.nq() == 1)
            .map(|(i, _)| i)
            .collect()
    }

    /// Checks that `plan` can be solved and measured on this target: the target's key bodies
    /// are its model's, and every per-frame target of the plan has one entry per frame.
    pub fn check_plan(&self, plan: &plan::Plan) -> Result<(), RetargetError> {
        self.map.check_for(&self.model, "target")?;
        self.model.check_q(&self.rest)?;
        plan.check_lengths()
    }

    /// The free root joint (the floating base).
    pub fn root_joint(&self) -> Option<usize> {
        self.model
            .joints()
            .iter()
            .position(|j| j.parent.is_none() && j.kind == JointKind::Free)
    }

    /// The bodies written with their positions (`body_names`, `body_pos`): a robot's links, a
    /// character's joints.
    pub fn bodies(&self) -> Vec<FrameId> {
        let nj = self.model.joints().len();
        let n = self.model.frames().len();
        match self.kind {
            TargetKind::Robot => (nj..n)
                .filter(|&i| FrameId(i) != self.world)
                .map(FrameId)
                .collect(),
            TargetKind::Character(_) => (0..nj).map(FrameId).collect(),
        }
    }
}

/// Sole points of a character's feet: every joint and End Site of each foot's sub-tree, in the
/// foot's frame, radius 0.
fn character_soles(
    model: &Model,
    hm: &HumanoidMap,
    body: &BodyMap,
    rest: &[Real],
) -> [Vec<SolePoint>; 2] {
    let mut ws = Workspace::new(model);
    fk_trusted(model, rest, &mut ws);
    Side::BOTH.map(|s| {
        let mut out = Vec::new();
        let (Some(foot), Some(ankle)) = (hm.get(Role::Foot(s)), body.get(KeyBody::Ankle(s))) else {
            return vec![(Vec3::zeros(), 0.0)];
        };
        let x_ankle = ws.frame_pose_at(model, ankle);
        let end = model.subtree_end_at(foot);
        for (i, f) in model.frames().iter().enumerate() {
            if let Some(j) = f.joint
                && j.0 >= foot.0
                && j.0 < end
            {
                let p = ws.frame_position_at(model, FrameId(i));
                out.push((x_ankle.inverse_transform_point(&p.into()).coords, 0.0));
            }
        }
        if out.is_empty() {
            out.push((Vec3::zeros(), 0.0));
        }
        out
    })
}

/// The sole points of a URDF robot's feet: the spheres (and the corners of the boxes) of the
/// `<collision>` elements of each ankle key body's link, in the link's frame. Mesh shapes are
/// skipped (their files are not read). Empty for a foot whose link has none.
#[cfg(feature = "urdf")]
pub fn sole_points_from_urdf(
    urdf: &str,
    target_map: &BodyMap,
    model: &Model,
) -> [Vec<SolePoint>; 2] {
    let Ok(robot) = urdf_rs::read_from_string(urdf) else {
        return [Vec::new(), Vec::new()];
    };
    Side::BOTH.map(|s| {
        let mut out = Vec::new();
        let Some(f) = target_map.get(KeyBody::Ankle(s)) else {
            return out;
        };
        let name = &model.frame_at(f).name;
        let Some(link) = robot.links.iter().find(|l| &l.name == name) else {
            return out;
        };
        for c in &link.collision {
            let o = Vec3::new(c.origin.xyz[0], c.origin.xyz[1], c.origin.xyz[2]);
            let [roll, pitch, yaw] = *c.origin.rpy;
            let r = crate::math::Quat::from_euler_angles(roll, pitch, yaw);
            match &c.geometry {
                urdf_rs::Geometry::Sphere { radius } if radius.is_finite() && *radius >= 0.0 => {
                    out.push((o, *radius))
                }
                urdf_rs::Geometry::Box { size } => {
                    for sx in [-0.5, 0.5] {
                        for sy in [-0.5, 0.5] {
                            for sz in [-0.5, 0.5] {
                                let p = Vec3::new(sx * size[0], sy * size[1], sz * size[2]);
                                out.push((o + r * p, 0.0));
                            }
                        }
                    }
                }
                _ => {}
            }
        }
        out.retain(|(p, _)| p.iter().all(|x| x.is_finite()));
        out
    })
}

/// Options of a retarget.
#[derive(Clone, Debug, PartialEq)]
pub struct RetargetOptions {
    /// One scale factor for every part instead of the measured ones.
    pub scale: Option<Real>,
    /// Height of the ground along the target's up axis [target units]. Default 0.
    pub ground: Real,
    /// Output frame rate [frames/s]; the source's when `None`.
    pub fps: Option<Real>,
    /// Most solver iterations per frame (the first frame gets ten times as many). Default 12.
    pub iterations: usize,
    /// Weight of the damping toward the previous frame (priority 1) [1/rad]. Default 0.1.
    pub damping: Real,
    /// Keep the model's velocity limits (dt = 1/fps). Default true.
    pub velocity_limits: bool,
    /// Keep a robot's capsule pairs apart as hard constraints of each step (true, the default),
    /// or only by the penalty rows (false; pairs may then overlap).
    pub hard_self_collision: bool,
    /// Half-width of the window over which the pelvis' lag behind its targets is settled in a
    /// second pass ([`settle`]) [s]; 0 turns the second pass off. Default 0.15.
    pub settle: Real,
}

impl Default for RetargetOptions {
    fn default() -> Self {
        RetargetOptions {
            scale: None,
            ground: 0.0,
            fps: None,
            iterations: 12,
            damping: 0.1,
            velocity_limits: true,
            hard_self_collision: true,
            settle: 0.15,
        }
    }
}

impl RetargetOptions {
    /// Checks the numbers.
    pub fn validate(&self) -> Result<(), RetargetError> {
        if let Some(s) = self.scale
            && !(s.is_finite() && s > 0.0)
        {
            return Err(RetargetError::BadOption {
                name: "scale",
                what: format!("must be a positive number, got {s}"),
            });
        }
        if let Some(f) = self.fps
            && !(f.is_finite() && f > 0.0 && f <= 10_000.0)
        {
            return Err(RetargetError::BadOption {
                name: "fps",
                what: format!("must be a number of frames per second in (0, 10000], got {f}"),
            });
        }
        if !self.ground.is_finite() {
            return Err(RetargetError::BadOption {
                name: "ground",
                what: format!("must be a finite height, got {}", self.ground),
            });
        }
        if !(self.damping.is_finite() && self.damping >= 0.0) {
            return Err(RetargetError::BadOption {
                name: "damping",
                what: format!("must be finite and >= 0, got {}", self.damping),
            });
        }
        if !(self.settle.is_finite() && (0.0..=10.0).contains(&self.settle)) {
            return Err(RetargetError::BadOption {
                name: "settle",
                what: format!(
                    "must be a number of seconds in [0, 10], got {}",
                    self.settle
                ),
            });
        }
        if self.iterations == 0 || self.iterations > 10_000 {
            return Err(RetargetError::BadOption {
                name: "iterations",
                what: format!("must be in 1..=10000, got {}", self.iterations),
            });
        }
        Ok(())
    }
}

/// The source of a retarget: a character, its clip and its humanoid map.
#[derive(Clone, Copy, Debug)]
pub struct Source<'a> {
    /// The character.
    pub model: &'a Model,
    /// Its motion.
    pub clip: &'a Clip,
    /// Its humanoid map.
    pub map: &'a HumanoidMap,
}

/// A retargeted clip.
#[derive(Clone, Debug)]
pub struct Retargeted {
    /// Frame rate [frames/s].
    pub fps: Real,
    /// The target's configuration on each frame.
    pub frames: Vec<Vec<Real>>,
    /// The report.
    pub report: RetargetReport,
    /// Whether each foot (left, right) was held planted on each frame.
    pub planted: [Vec<bool>; 2],
    /// The per-frame targets the frames were solved for, with the source's placement in the
    /// target's world ([`plan::Plan::place`]) and the frames each foot is planted on.
    pub plan: plan::Plan,
}

/// Resamples a clip to `fps` frames per second: each output frame interpolates the two nearest
/// source frames (translations linearly, rotations along the shortest arc).
pub fn resample(model: &Model, clip: &Clip, fps: Real) -> Clip {
    let dt = clip.frame_time;
    let n = clip.len();
    if n < 2 || dt.is_nan() || dt <= 0.0 {
        return Clip {
            frame_time: 1.0 / fps,
            frames: clip.frames.clone(),
        };
    }
    let duration = dt * (n - 1) as Real;
    let m = (duration * fps + 1e-9).floor() as usize + 1;
    let mut v = vec![0.0; model.nv()];
    let frames = (0..m)
        .map(|k| {
            let t = (k as Real / fps / dt).min((n - 1) as Real);
            let i = (t.floor() as usize).min(n - 2);
            let a = t - i as Real;
            model.difference_at(&clip.frames[i], &clip.frames[i + 1], &mut v);
            v.iter_mut().for_each(|x| *x *= a);
            let mut q = vec![0.0; model.nq()];
            model.integrate_at(&clip.frames[i], &v, &mut q);
            q
        })
        .collect();
    Clip {
        frame_time: 1.0 / fps,
        frames,
    }
}

/// Retargets `source` onto `target` (see the [module docs](self)).
pub fn retarget(
    source: Source<'_>,
    target: &Target,
    opts: &RetargetOptions,
) -> Result<Retargeted, RetargetError> {
    opts.validate()?;
    let src_map = BodyMap::from_humanoid(source.model, source.map)?;
    src_map.check(&format!("source '{}'", source.model.name()))?;
    let resampled;
    let clip = match opts.fps {
        Some(f) if (1.0 / f - source.clip.frame_time).abs() > 1e-12 => {
            resampled = resample(source.model, source.clip, f);
            &resampled
        }
        _ => source.clip,
    };
    let fps = opts.fps.unwrap_or(1.0 / source.clip.frame_time.max(1e-9));
    let start = std::time::Instant::now();
    let plan = plan::Plan::new(source.model, source.map, &src_map, clip, target, opts)?;
    let mut solver = solve::FrameSolver::new(target, &plan, opts, fps)?;
    let frames = solver.run(&plan)?;
    let solve_time = start.elapsed();
    let mut report = report::RetargetReport::measure_at(
        source.model,
        &src_map,
        target,
        &plan,
        &frames,
        fps,
        solve_time,
    );
    report.raised_frames = solver.raised.iter().filter(|&&r| r).count();
    report.settled_frames = solver.settled;
    Ok(Retargeted {
        fps,
        frames,
        report,
        planted: plan.planted.clone(),
        plan,
    })
}
