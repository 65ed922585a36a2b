//! A retarget shown side by side: the target (a robot or a BVH character) playing the motion
//! that `sinew::retarget` solved for it, and the source skeleton placed where the retarget put
//! its motion (turned onto the target's up and forward, scaled by the legs' factor), with lines
//! between the key bodies each maps and the feet marked on the frames the retarget plants them.

use crate::scene::{Character, ClipTrack, LoadError, Scene, character_of_bvh, character_of_robot};
use sinew::humanoid::HumanoidMap;
use sinew::io::bvh::{BvhOptions, load_bvh};
use sinew::math::Vec3;
use sinew::model::FrameId;
use sinew::retarget::plan::Plan;
use sinew::retarget::{
    BodyMap, KeyBody, RetargetOptions, Source, Target, TargetFormat, TargetLoad, retarget,
};
use std::path::Path;
use std::sync::Arc;

/// Places a pose given as `[x, y, z, qx, qy, qz, qw]` world transforms of frame `f` of the source
/// into the target's world.
pub(crate) fn place(plan: &Plan, f: usize, x: &mut [f64; 7]) {
    let p = plan.place(f, &Vec3::new(x[0], x[1], x[2]));
    let r = plan.world
        * sinew::math::Quat::from_quaternion(nalgebra::Quaternion::new(x[6], x[3], x[4], x[5]));
    let c = r.coords;
    *x = [p.x, p.y, p.z, c[0], c[1], c[2], c[3]];
}

/// The target of a retarget, from a built-in name or a file (`.urdf` or `.bvh`): a path that
/// exists wins over a built-in name, as everywhere else.
fn load_target(to: &str) -> Result<(Target, Character), LoadError> {
    let bad = |e: &dyn std::fmt::Display| LoadError(format!("--to {to}: {e}"));
    let target = match sinew::io::builtin::resolve(to) {
        Some(b) => Target::from_builtin(b, None).map_err(|e| bad(&e))?,
        None => {
            let path = Path::new(to);
            if std::fs::symlink_metadata(path).is_err() {
                return Err(LoadError(format!(
                    "--to {to}: no such file, and not a built-in (built-ins: {})",
                    sinew::io::builtin::names()
                )));
            }
            let ext = path.extension().map(|e| e.to_string_lossy().into_owned());
            let format = ext
                .as_deref()
                .and_then(TargetFormat::of_extension)
                .ok_or_else(|| {
                    bad(&"not a .urdf or .bvh file (the extension decides the format)")
                })?;
            let text = sinew::io::file::read_text(path, sinew::io::file::DEFAULT_MAX_FILE_SIZE)
                .map_err(|e| bad(&e))?;
            let opts = TargetLoad {
                label: to,
                ..TargetLoad::default()
            };
            Target::from_document(&text, format, &opts).map_err(|e| bad(&e))?
        }
    };
    let c = if target.is_robot() {
        character_of_robot(to, target.model.clone())
    } else {
        character_of_bvh(to, &target.model, &target.rest)
    };
    Ok((target, c))
}

/// The frames of the key bodies `map` names, in [`KeyBody::ALL`] order with their names.
fn key_frames(map: &BodyMap, other: &BodyMap) -> Vec<(FrameId, FrameId)> {
    KeyBody::ALL
        .into_iter()
        .filter_map(|k| Some((map.get(k)?, other.get(k)?)))
        .collect()
}

/// The frames of both feet (the ankle key bodies), left then right.
fn feet(map: &BodyMap) -> Vec<FrameId> {
    sinew::humanoid::Side::BOTH
        .into_iter()
        .filter_map(|s| map.get(KeyBody::Ankle(s)))
        .collect()
}

impl Scene {
    /// Retargets the BVH clip `source` onto `to` (a robot or BVH character, built-in or file)
    /// and shows both: the target's retargeted motion as the first clip (and the model to solve),
    /// the source placed in the target's world as the second, with the mapping drawn between
    /// them.
    pub fn retarget(source: &Path, to: &str) -> Result<Scene, LoadError> {
        let bvh = load_bvh(source, &BvhOptions::default())
            .map_err(|e| LoadError(format!("--retarget: {e}")))?;
        if bvh.clip.frames.is_empty() {
            return Err(LoadError(format!(
                "--retarget {}: the clip has no frames",
                source.display()
            )));
        }
        let map = HumanoidMap::detect(&bvh.model)
            .map_err(|e| LoadError(format!("--retarget {}: {e}", source.display())))?;
        let (target, main) = load_target(to)?;
        let out = retarget(
            Source {
                model: &bvh.model,
                clip: &bvh.clip,
                map: &map,
            },
            &target,
            &RetargetOptions::default(),
        )
        .map_err(|e| LoadError(format!("retarget onto {to}: {e}")))?;
        let src_map = BodyMap::from_humanoid(&bvh.model, &map)
            .map_err(|e| LoadError(format!("retarget onto {to}: {e}")))?;
        let label = source
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| source.display().to_string());
        let source_character = character_of_bvh(&label, &bvh.model, &bvh.clip.frames[0]);
        let frame_time = 1.0 / out.fps;
        let plan = Arc::new(out.plan);
        let planted = |f: usize| -> Vec<bool> { plan.planted.iter().map(|p| p[f]).collect() };
        let n = out.frames.len();
        let robot = ClipTrack {
            role: "retarget",
            same_model: true,
            frames: out.frames,
            frame_time,
            feet: feet(&target.map),
            contacts: (0..n).map(planted).collect(),
            mapping: Vec::new(),
            place: None,
            rule: None,
            character: main.clone(),
        };
        // The source's frames at the retarget's rate (its own when no --fps was asked for).
        let src_frames = bvh.clip.frames.clone();
        let m = src_frames.len();
        let src_track = ClipTrack {
            role: "source",
            same_model: false,
            frames: src_frames,
            frame_time: bvh.clip.frame_time,
            feet: feet(&src_map),
            contacts: (0..m).map(|f| planted(f.min(n - 1))).collect(),
            mapping: key_frames(&src_map, &target.map),
            place: Some(Arc::clone(&plan)),
            rule: None,
            character: source_character,
        };
        Ok(Scene {
            main,
            clips: vec![robot, src_track],
            prior: Err("no pose prior is loaded for a retarget target".into()),
            workspace: None,
        })
    }
}
