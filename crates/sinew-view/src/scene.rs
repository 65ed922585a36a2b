//! What the server shows: the model being solved, and the clips played beside it, each with
//! its foot contacts found once at load time.

use crate::protocol::{ClipInfo, ContactRule, FrameInfo, JointInfo, Pose, Refusal, Skeleton};
use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::{Bvh, BvhOptions, Clip, load_bvh};
use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::{Workspace, forward_kinematics, joint_motion};
use sinew::math::{Iso3, Real, Vec3};
use sinew::model::{FrameId, JointKind, JointLimit, Model, ModelError};
use sinew::motion::contacts::{ContactParams, detect_contacts, leg_length};
use sinew::motion::estimate_up;
use sinew::prior::PosePrior;
use std::path::Path;
use std::sync::Arc;

pub use sinew::io::builtin::BUILTINS;
use sinew::io::builtin::HUMANOID_PRIOR;

/// An error loading what the viewer shows.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadError(pub String);

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for LoadError {}

/// Which kind of file a model came from.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    /// A BVH character (Y up).
    Bvh,
    /// A URDF robot, or an MJCF or SDF model (Z up).
    Urdf,
}

/// A loaded model with the pose to start from.
#[derive(Clone, Debug)]
pub(crate) struct Character {
    pub label: String,
    pub kind: Kind,
    pub model: Model,
    /// The pose a session starts from (the clip's first frame, or the neutral pose).
    pub start: Vec<Real>,
    /// The frame held fixed by default.
    pub base: FrameId,
    /// Size of the start pose (largest extent of its joints) [model units].
    pub size: Real,
}

/// A clip with the model it animates and its contacts.
#[derive(Clone, Debug)]
pub(crate) struct ClipTrack {
    pub role: &'static str,
    pub character: Character,
    pub frames: Vec<Vec<Real>>,
    pub frame_time: Real,
    pub same_model: bool,
    pub feet: Vec<FrameId>,
    /// `contacts[frame][k]`: foot point `feet[k]` in contact.
    pub contacts: Vec<Vec<bool>>,
    /// The thresholds the contacts were found with.
    pub rule: Option<ContactRule>,
    /// Pairs (a frame of this clip's model, the frame of the first clip's model it maps to),
    /// drawn as lines (a retarget's key bodies).
    pub mapping: Vec<(FrameId, FrameId)>,
    /// Where this clip is drawn in the first clip's world (a retarget's source), or as it is.
    pub place: Option<Arc<sinew::retarget::plan::Plan>>,
}

/// A pose prior bound to the model being solved.
#[derive(Clone, Debug)]
pub(crate) struct PriorSetup {
    /// Where it came from (`humanoid` for the built-in one, or the file) and its kind.
    pub label: String,
    /// The prior (checked to bind to the model); the library binds it for each solve.
    pub prior: Arc<PosePrior>,
}

/// The model being solved and the clips shown with it.
#[derive(Clone, Debug)]
pub struct Scene {
    pub(crate) main: Character,
    pub(crate) clips: Vec<ClipTrack>,
    /// The pose prior for the `prior` method, or why there is none.
    pub(crate) prior: Result<PriorSetup, String>,
    /// The workspace cloud of the `workspace` request, when one was sampled
    /// ([`Scene::with_workspace`]).
    pub(crate) workspace: Option<Arc<crate::protocol::WorkspaceCloud>>,
}

fn bind_prior(label: &str, prior: &PosePrior, model: &Model) -> Result<PriorSetup, String> {
    prior.bind(model).map_err(|e| e.to_string())?;
    Ok(PriorSetup {
        label: format!("{label} ({})", prior.name()),
        prior: Arc::new(prior.clone()),
    })
}

/// Where a model or clip comes from: a file, else a built-in name (a path that exists wins,
/// [`sinew::io::builtin::resolve`]).
fn load_source(spec: &str) -> Result<(Character, Option<Bvh>), LoadError> {
    if let Some(b) = sinew::io::builtin::resolve(spec) {
        use sinew::io::builtin::BuiltinModel;
        return match b.load().map_err(|e| LoadError(e.to_string()))? {
            BuiltinModel::Bvh(bvh) => Ok((character_of_bvh_file(spec, &bvh), Some(*bvh))),
            BuiltinModel::Urdf(load) => Ok((character_of_robot(spec, load.model), None)),
        };
    }
    let path = Path::new(spec);
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    if !path.exists() {
        return Err(LoadError(format!(
            "unknown model '{spec}': no such file, and not a built-in (built-ins: {})",
            sinew::io::builtin::names()
        )));
    }
    match ext.as_str() {
        "bvh" => {
            let bvh =
                load_bvh(path, &BvhOptions::default()).map_err(|e| LoadError(e.to_string()))?;
            Ok((character_of_bvh_file(spec, &bvh), Some(bvh)))
        }
        "urdf" => {
            let load =
                load_urdf(path, &UrdfOptions::default()).map_err(|e| LoadError(e.to_string()))?;
            Ok((character_of_robot(spec, load.model), None))
        }
        "gltf" | "glb" => {
            let bvh = gltf_as_bvh(path)?;
            Ok((character_of_bvh_file(spec, &bvh), Some(bvh)))
        }
        "xml" | "mjcf" => {
            let load = sinew::io::mjcf::load_mjcf(path, &Default::default())
                .map_err(|e| LoadError(e.to_string()))?;
            no_loops(spec, load.closures.len())?;
            Ok((character_of_robot(spec, load.model), None))
        }
        "sdf" => {
            let load = sinew::io::sdf::load_sdf(path, &Default::default())
                .map_err(|e| LoadError(e.to_string()))?;
            no_loops(spec, load.closures.len())?;
            Ok((character_of_robot(spec, load.model), None))
        }
        _ => Err(LoadError(format!(
            "{spec}: not a .bvh, .urdf, .xml (MJCF), .mjcf, .sdf, .gltf or .glb file (the extension decides the format)"
        ))),
    }
}

/// The viewer solves without holding a model's closed loops: a model with some is refused
/// rather than shown with its loops open.
fn no_loops(spec: &str, loops: usize) -> Result<(), LoadError> {
    if loops == 0 {
        return Ok(());
    }
    Err(LoadError(format!(
        "{spec}: the model has {loops} closed loop(s) (SDF loop joints, MJCF connect/weld), which the viewer does not hold; use `sinew solve`, which does"
    )))
}

fn character_of_bvh_file(label: &str, bvh: &Bvh) -> Character {
    let start = bvh
        .clip
        .frames
        .first()
        .cloned()
        .unwrap_or_else(|| bvh.model.neutral());
    character_of_bvh(label, &bvh.model, &start)
}

/// A BVH character starting at `start`, based at its root joint.
pub(crate) fn character_of_bvh(label: &str, model: &Model, start: &[Real]) -> Character {
    let (model, start) = (model.clone(), start.to_vec());
    let base = model
        .roots()
        .next()
        .and_then(|r| model.joint_frame(r).ok())
        .unwrap_or(FrameId(0));
    let size = pose_size(&model, &start);
    Character {
        label: label.to_string(),
        kind: Kind::Bvh,
        model,
        start,
        base,
        size,
    }
}

/// A URDF robot as a character: every limited joint at the middle of its range (away from the
/// limits and, for most arms, from the stretched-out singularity), base at the root link.
pub(crate) fn character_of_robot(label: &str, model: Model) -> Character {
    let mut start = model.neutral();
    for j in model.joints() {
        if let JointLimit::Range { lower, upper } = j.limit {
            start[j.q_index] = 0.5 * (lower + upper);
        }
    }
    model
        .clamp_to_limits(&mut start)
        .expect("neutral() has the model's length");
    let base = model
        .frames()
        .iter()
        .position(|f| f.joint.is_none())
        .map(FrameId)
        .or_else(|| model.roots().next().and_then(|r| model.joint_frame(r).ok()))
        .unwrap_or(FrameId(0));
    let size = pose_size(&model, &start);
    Character {
        label: label.to_string(),
        kind: Kind::Urdf,
        model,
        start,
        base,
        size,
    }
}

/// Largest extent of the joints and frames of a pose, at least 1e-3 (1 when `q` is not a
/// configuration of `model`, or its pose is not finite).
fn pose_size(model: &Model, q: &[Real]) -> Real {
    let mut ws = Workspace::new(model);
    if forward_kinematics(model, q, &mut ws).is_err() {
        return 1.0;
    }
    let mut lo = Vec3::repeat(Real::INFINITY);
    let mut hi = Vec3::repeat(Real::NEG_INFINITY);
    for f in 0..model.frames().len() {
        let Ok(p) = ws.frame_position(model, FrameId(f)) else {
            return 1.0;
        };
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    let d = hi - lo;
    let s = d.x.max(d.y).max(d.z);
    if s.is_finite() { s.max(1e-3) } else { 1.0 }
}

fn same_skeleton(a: &Model, b: &Model) -> bool {
    a.nq() == b.nq()
        && a.joints().len() == b.joints().len()
        && a.joints()
            .iter()
            .zip(b.joints())
            .all(|(x, y)| x.name == y.name && x.kind.nq() == y.kind.nq())
}

/// The heel and toe points of both feet and `contacts[frame][k]` of each point `k`, by the
/// library's detector ([`sinew::motion::contacts`]) on the skeleton's humanoid map, with the
/// thresholds it used; no points when the skeleton has no recognisable humanoid.
fn clip_contacts(
    model: &Model,
    clip: &Clip,
) -> (Vec<FrameId>, Vec<Vec<bool>>, Option<ContactRule>) {
    let Ok(map) = HumanoidMap::detect(model) else {
        return (Vec::new(), vec![Vec::new(); clip.len()], None);
    };
    let Ok(up) = estimate_up(model, &map, clip) else {
        return (Vec::new(), vec![Vec::new(); clip.len()], None);
    };
    let params = ContactParams::default();
    let Ok(points) = detect_contacts(model, &map, clip, &up, &params) else {
        return (Vec::new(), vec![Vec::new(); clip.len()], None);
    };
    let feet = points.iter().map(|p| p.frame).collect();
    let contacts = (0..clip.len())
        .map(|f| points.iter().map(|p| p.contains(f)).collect())
        .collect();
    let Ok(leg) = leg_length(model, &map) else {
        return (Vec::new(), vec![Vec::new(); clip.len()], None);
    };
    let rule = ContactRule {
        height: params.height_on * leg,
        speed: params.speed_on * leg,
        drift_gain: params.drift_gain,
    };
    (feet, contacts, Some(rule))
}

impl Scene {
    /// Loads the model to solve (`model`: a built-in name or a `.bvh` / `.urdf` path; default
    /// the built-in humanoid, or the clip's own skeleton when only `clip` is given), the clip to
    /// play (default: the model's own clip) and a clip to compare with it.
    pub fn load(
        model: Option<&str>,
        clip: Option<&Path>,
        compare: Option<&Path>,
    ) -> Result<Scene, LoadError> {
        let clip_src = match clip {
            Some(p) => Some(load_clip_file(p)?),
            None => None,
        };
        let (main, own) = match (model, &clip_src) {
            (Some(spec), _) => load_source(spec)?,
            (None, Some((c, _))) => (c.clone(), None),
            (None, None) => load_source("humanoid")?,
        };
        let mut clips = Vec::new();
        let first = match (clip_src, own) {
            (Some((c, bvh)), _) => Some((c, bvh)),
            (None, Some(bvh)) if !bvh.clip.frames.is_empty() => Some((main.clone(), bvh)),
            _ => None,
        };
        if let Some((c, bvh)) = first {
            clips.push(track("clip", &main, c, bvh));
        }
        if let Some(p) = compare {
            let (c, bvh) = load_clip_file(p)?;
            clips.push(track("compare", &main, c, bvh));
        }
        let prior = match PosePrior::from_json(HUMANOID_PRIOR) {
            Ok(p) => bind_prior("humanoid", &p, &main.model).map_err(|e| {
                format!("the built-in prior does not fit this model ({e}); give one with --prior")
            }),
            Err(e) => Err(format!("the built-in prior could not be read: {e}")),
        };
        Ok(Scene {
            main,
            clips,
            prior,
            workspace: None,
        })
    }

    /// Uses the pose prior `spec` (`humanoid` for the built-in one, or a prior file from
    /// `sinew prior fit`) for the `prior` method; fails when it cannot be read or was fitted on
    /// another skeleton.
    pub fn with_prior(mut self, spec: &str) -> Result<Scene, LoadError> {
        let prior = if spec == "humanoid" {
            PosePrior::from_json(HUMANOID_PRIOR)
        } else {
            PosePrior::load(Path::new(spec))
        }
        .map_err(|e| LoadError(format!("prior {spec}: {e}")))?;
        self.prior = Ok(bind_prior(spec, &prior, &self.main.model)
            .map_err(|e| LoadError(format!("prior {spec}: {e}")))?);
        Ok(self)
    }

    /// Like [`Scene::load`], with an already loaded robot model as the model to solve.
    pub fn with_robot(label: &str, model: Model) -> Scene {
        Scene {
            main: character_of_robot(label, model),
            clips: Vec::new(),
            prior: Err("no pose prior is loaded for this robot".into()),
            workspace: None,
        }
    }

    /// The model being solved.
    pub fn model(&self) -> &Model {
        &self.main.model
    }

    /// What the user named: the built-in name or the path.
    pub fn label(&self) -> &str {
        &self.main.label
    }

    /// Number of clips (the main clip, then a compared one).
    pub fn clip_count(&self) -> usize {
        self.clips.len()
    }

    /// The contact thresholds of the main clip (none without a clip or a humanoid).
    pub(crate) fn contact_rule(&self) -> Option<ContactRule> {
        self.clips.first().and_then(|c| c.rule.clone())
    }

    /// The up axis of the main model: `y` for BVH, `z` for URDF.
    pub(crate) fn up(&self) -> &'static str {
        match self.main.kind {
            Kind::Bvh => "y",
            Kind::Urdf => "z",
        }
    }

    /// The clip descriptions of the `model` reply.
    pub(crate) fn clip_infos(&self) -> Result<Vec<ClipInfo>, ModelError> {
        self.clips
            .iter()
            .map(|c| {
                Ok(ClipInfo {
                    role: c.role.to_string(),
                    label: c.character.label.clone(),
                    frames: c.frames.len(),
                    frame_time: c.frame_time,
                    skeleton: skeleton(&c.character.model),
                    same_model: c.same_model,
                    feet: c
                        .feet
                        .iter()
                        .map(|&f| Ok(c.character.model.frame_info(f)?.name.clone()))
                        .collect::<Result<_, ModelError>>()?,
                    mapping: c
                        .mapping
                        .iter()
                        .map(|&(a, b)| {
                            Ok([
                                c.character.model.frame_info(a)?.name.clone(),
                                self.clips[0].character.model.frame_info(b)?.name.clone(),
                            ])
                        })
                        .collect::<Result<_, ModelError>>()?,
                })
            })
            .collect()
    }
}

/// A glTF file's skin and first animation as their BVH equivalent (same joint names and world
/// positions).
fn gltf_as_bvh(path: &Path) -> Result<Bvh, LoadError> {
    use sinew::io::gltf::{GltfOptions, load_gltf};
    let g = load_gltf(path, &GltfOptions::default()).map_err(|e| LoadError(e.to_string()))?;
    let frames = if g.clip.is_empty() {
        vec![g.model.neutral()]
    } else {
        g.clip.frames.clone()
    };
    sinew::io::bvh::bvh_of_model(
        &g.model,
        &frames,
        g.clip.frame_time,
        g.model.name(),
        [2, 0, 1],
    )
    .map_err(|e| LoadError(format!("{}: {e}", path.display())))
}

fn load_clip_file(p: &Path) -> Result<(Character, Bvh), LoadError> {
    let ext = sinew::io::lowercase_extension(p).unwrap_or_default();
    if !matches!(ext.as_str(), "bvh" | "gltf" | "glb") {
        return Err(LoadError(format!(
            "{}: a clip must be a .bvh, .gltf or .glb file",
            p.display()
        )));
    }
    let bvh = if ext == "bvh" {
        load_bvh(p, &BvhOptions::default()).map_err(|e| LoadError(e.to_string()))?
    } else {
        gltf_as_bvh(p)?
    };
    if bvh.clip.frames.is_empty() {
        return Err(LoadError(format!(
            "{}: the clip has no frames",
            p.display()
        )));
    }
    let label = p
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string());
    Ok((character_of_bvh_file(&label, &bvh), bvh))
}

fn track(role: &'static str, main: &Character, c: Character, bvh: Bvh) -> ClipTrack {
    let (feet, contacts, rule) = clip_contacts(&c.model, &bvh.clip);
    ClipTrack {
        role,
        same_model: same_skeleton(&main.model, &c.model),
        frames: bvh.clip.frames,
        frame_time: bvh.clip.frame_time,
        feet,
        contacts,
        rule,
        mapping: Vec::new(),
        place: None,
        character: c,
    }
}

fn v3(v: &Vec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

pub(crate) fn iso7(x: &Iso3) -> [f64; 7] {
    let t = x.translation.vector;
    let r = x.rotation.coords;
    [t.x, t.y, t.z, r[0], r[1], r[2], r[3]]
}

/// The skeleton description of a model.
pub(crate) fn skeleton(model: &Model) -> Skeleton {
    let joints = model
        .joints()
        .iter()
        .map(|j| JointInfo {
            name: j.name.clone(),
            parent: j.parent.map(|p| p.0),
            kind: j.kind.name().to_string(),
            axis: match &j.kind {
                JointKind::Revolute { axis } | JointKind::Prismatic { axis } => {
                    Some(v3(&axis.into_inner()))
                }
                _ => None,
            },
            q_index: j.q_index,
            limit: j.limit.summary(),
        })
        .collect();
    let nj = model.joints().len();
    let frames = model.frames()[nj..]
        .iter()
        .map(|f| FrameInfo {
            name: f.name.clone(),
            joint: f.joint.map(|j| j.0),
        })
        .collect();
    Skeleton {
        name: model.name().to_string(),
        joints,
        frames,
    }
}

/// The pose of `q` (forward kinematics into `ws`), or the refusal of a `q` that is not a
/// configuration of `model`.
pub(crate) fn pose(model: &Model, q: &[Real], ws: &mut Workspace) -> Result<Pose, Refusal> {
    forward_kinematics(model, q, ws)?;
    let nj = model.joints().len();
    let joints = ws.world_from_joint.iter().map(iso7).collect();
    let frames = (nj..model.frames().len())
        .map(|f| Ok(iso7(&ws.frame_pose(model, FrameId(f))?)))
        .collect::<Result<_, Refusal>>()?;
    let placements = model
        .joints()
        .iter()
        .enumerate()
        .map(|(i, j)| {
            if j.limit == JointLimit::None {
                return Ok(None);
            }
            let motion = joint_motion(&j.kind, &q[j.q_index..])?;
            Ok(Some(iso7(&(ws.world_from_joint[i] * motion.inverse()))))
        })
        .collect::<Result<_, Refusal>>()?;
    Ok(Pose {
        joints,
        frames,
        placements,
        q: q.to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn humanoid_has_feet_with_contacts_in_its_walk() {
        let scene = Scene::load(None, None, None).unwrap();
        assert_eq!(scene.clips.len(), 1);
        let c = &scene.clips[0];
        assert!(c.same_model);
        let names: Vec<&str> = c
            .feet
            .iter()
            .map(|&f| c.character.model.frame_info(f).unwrap().name.as_str())
            .collect();
        assert_eq!(
            names,
            ["lAnkle", "lToeJoint", "rAnkle", "rToeJoint"],
            "{names:?}"
        );
        // A walk plants each foot for a good part of the clip, and not always.
        for k in 0..4 {
            let n = c.contacts.iter().filter(|f| f[k]).count();
            assert!(
                n > c.frames.len() / 5 && n < c.frames.len() * 4 / 5,
                "{k}: {n}"
            );
        }
        assert!((scene.main.size - 1.7).abs() < 0.5, "{}", scene.main.size);
    }

    #[test]
    fn a_ball_joints_rotation_angle_limit_is_in_the_skeleton() {
        let xml = r#"<mujoco><worldbody><body name="b">
            <joint name="ball" type="ball" range="0 30"/><site name="tip" pos="1 0 0"/>
            </body></worldbody></mujoco>"#;
        let l = sinew::io::mjcf::parse_mjcf(xml, &Default::default()).unwrap();
        let sk = skeleton(&l.model);
        let j = sk.joints.iter().find(|j| j.name == "ball").unwrap();
        let v = serde_json::to_value(j.limit).unwrap();
        // What the page's limit drawing reads: kind and the largest angle [rad].
        assert_eq!(v["kind"], "rotation_angle");
        assert!((v["max"].as_f64().unwrap() - 30f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn unknown_model_lists_builtins() {
        let e = Scene::load(Some("nope"), None, None).unwrap_err();
        assert!(e.0.contains("humanoid"), "{e}");
    }
}
