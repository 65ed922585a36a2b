//! Prior files: versioned JSON.
//!
//! ```text
//! {
//!   "format": "sinew-pose-prior", "version": 1,
//!   "skeleton": { "name": "...", "joints": ["RootJoint", ...], "parents": [null, "RootJoint", ...] },
//!   "up_axis": "+y",
//!   "features": [ { "joint": "RootJoint", "parent": null, "kind": "root_tilt" }, ... ],
//!   "fit": { "method": "gmm-em", "clips": [...], "frames": 884, "mirrored": true,
//!            "shrinkage": null, "log_likelihood": [...], "objective": [...] },
//!   "components": [ { "weight": 0.1, "mean": [...], "covariance_lower": [...] }, ... ]
//! }
//! ```
//!
//! `covariance_lower` is the lower triangle of the covariance [rad^2] row by row
//! (`d (d + 1) / 2` values). Numbers are written with the shortest representation that reads
//! back to the same `f64`, and read back exactly, so save -> load gives an identical prior.
//! A file of a newer version is refused.

use super::{
    FORMAT_VERSION, FeatureKind, FeatureLayout, FeatureSpec, FitInfo, Mixture, PosePrior,
    PriorError, Skeleton,
};
use crate::math::Real;
use nalgebra as na;
use serde::{Deserialize, Serialize};
use std::path::Path;

const FORMAT: &str = "sinew-pose-prior";

#[derive(Serialize, Deserialize)]
struct File {
    format: String,
    version: u32,
    skeleton: SkeletonFile,
    up_axis: String,
    features: Vec<FeatureFile>,
    fit: FitFile,
    components: Vec<ComponentFile>,
}

#[derive(Serialize, Deserialize)]
struct SkeletonFile {
    name: String,
    joints: Vec<String>,
    parents: Vec<Option<String>>,
}

#[derive(Serialize, Deserialize)]
struct FeatureFile {
    joint: String,
    parent: Option<String>,
    kind: String,
}

#[derive(Serialize, Deserialize)]
struct FitFile {
    method: String,
    clips: Vec<String>,
    frames: usize,
    mirrored: bool,
    shrinkage: Option<Real>,
    log_likelihood: Vec<Real>,
    objective: Vec<Real>,
}

#[derive(Serialize, Deserialize)]
struct ComponentFile {
    weight: Real,
    mean: Vec<Real>,
    covariance_lower: Vec<Real>,
}

impl PosePrior {
    /// The prior as JSON text (see the module docs of the file format).
    pub fn to_json(&self) -> String {
        let d = self.mixture.dim();
        let file = File {
            format: FORMAT.into(),
            version: FORMAT_VERSION,
            skeleton: SkeletonFile {
                name: self.skeleton.name.clone(),
                joints: self.skeleton.joints.clone(),
                parents: self.skeleton.parents.clone(),
            },
            up_axis: "+y".into(),
            features: self
                .layout
                .specs()
                .iter()
                .map(|s| FeatureFile {
                    joint: s.joint.clone(),
                    parent: s.parent.clone(),
                    kind: s.kind.as_str().into(),
                })
                .collect(),
            fit: FitFile {
                method: self.info.method.clone(),
                clips: self.info.clips.clone(),
                frames: self.info.frames,
                mirrored: self.info.mirrored,
                shrinkage: self.info.shrinkage,
                log_likelihood: self.info.log_likelihood.clone(),
                objective: self.info.objective.clone(),
            },
            components: self
                .mixture
                .components()
                .iter()
                .map(|c| {
                    let mut lower = Vec::with_capacity(d * (d + 1) / 2);
                    for i in 0..d {
                        for j in 0..=i {
                            lower.push(c.covariance()[(i, j)]);
                        }
                    }
                    ComponentFile {
                        weight: c.weight(),
                        mean: c.mean().iter().copied().collect(),
                        covariance_lower: lower,
                    }
                })
                .collect(),
        };
        serde_json::to_string(&file).expect("a prior always serialises")
    }

    /// A prior from JSON text. Refuses other formats, newer versions and inconsistent sizes.
    pub fn from_json(text: &str) -> Result<PosePrior, PriorError> {
        let file: File = serde_json::from_str(text)
            .map_err(|e| PriorError::Format(format!("not a prior file: {e}")))?;
        if file.format != FORMAT {
            return Err(PriorError::Format(format!(
                "format is '{}', expected '{FORMAT}'",
                file.format
            )));
        }
        if file.version == 0 || file.version > FORMAT_VERSION {
            return Err(PriorError::Format(format!(
                "file version {} is not supported (this build reads versions 1 to {FORMAT_VERSION})",
                file.version
            )));
        }
        if file.up_axis != "+y" {
            return Err(PriorError::Format(format!(
                "up axis '{}' is not supported (only +y)",
                file.up_axis
            )));
        }
        if file.skeleton.joints.len() != file.skeleton.parents.len() {
            return Err(PriorError::Format(
                "skeleton joints and parents differ in length".into(),
            ));
        }
        let mut specs = Vec::with_capacity(file.features.len());
        for f in &file.features {
            let kind = FeatureKind::from_name(&f.kind).ok_or_else(|| {
                PriorError::Format(format!(
                    "joint '{}': unknown feature kind '{}'",
                    f.joint, f.kind
                ))
            })?;
            specs.push(FeatureSpec {
                joint: f.joint.clone(),
                parent: f.parent.clone(),
                kind,
            });
        }
        let layout = FeatureLayout::new(specs);
        let d = layout.dim();
        let mut weights = Vec::new();
        let mut means = Vec::new();
        let mut covs = Vec::new();
        for (k, c) in file.components.iter().enumerate() {
            if c.mean.len() != d || c.covariance_lower.len() != d * (d + 1) / 2 {
                return Err(PriorError::Format(format!(
                    "component {k}: expected a mean of {d} values and {} covariance values, got {} and {}",
                    d * (d + 1) / 2,
                    c.mean.len(),
                    c.covariance_lower.len()
                )));
            }
            let mut cov = na::DMatrix::zeros(d, d);
            let mut it = c.covariance_lower.iter();
            for i in 0..d {
                for j in 0..=i {
                    let v = *it.next().expect("length checked");
                    cov[(i, j)] = v;
                    cov[(j, i)] = v;
                }
            }
            weights.push(c.weight);
            means.push(na::DVector::from_vec(c.mean.clone()));
            covs.push(cov);
        }
        let mixture = Mixture::new(&weights, &means, &covs)?;
        let skeleton = Skeleton {
            name: file.skeleton.name,
            joints: file.skeleton.joints,
            parents: file.skeleton.parents,
        };
        let info = FitInfo {
            method: file.fit.method,
            clips: file.fit.clips,
            frames: file.fit.frames,
            mirrored: file.fit.mirrored,
            shrinkage: file.fit.shrinkage,
            log_likelihood: file.fit.log_likelihood,
            objective: file.fit.objective,
        };
        PosePrior::from_parts(skeleton, layout, mixture, info)
    }

    /// Writes the prior to `path` as JSON, atomically (see
    /// [`write_atomic`](crate::io::write_atomic)): an existing regular file is replaced only once
    /// the new one is complete.
    pub fn save(&self, path: &Path) -> Result<(), PriorError> {
        let json = self.to_json();
        crate::io::write_atomic(path, true, |w| w.write_all(json.as_bytes()))
            .map_err(PriorError::from)
    }

    /// Reads a prior from a JSON file (a regular file of at most
    /// [`DEFAULT_MAX_FILE_SIZE`](crate::io::DEFAULT_MAX_FILE_SIZE) bytes).
    pub fn load(path: &Path) -> Result<PosePrior, PriorError> {
        PosePrior::load_limited(path, crate::io::DEFAULT_MAX_FILE_SIZE)
    }

    /// Reads a prior from a JSON file of at most `max_file_size` bytes (a regular file, links
    /// followed).
    pub fn load_limited(path: &Path, max_file_size: u64) -> Result<PosePrior, PriorError> {
        let text = crate::io::read_text(path, max_file_size)?;
        PosePrior::from_json(&text).map_err(|e| match e {
            PriorError::Format(m) => PriorError::Format(format!("{}: {m}", path.display())),
            e => e,
        })
    }
}

impl From<crate::io::FileError> for PriorError {
    fn from(e: crate::io::FileError) -> Self {
        match e {
            crate::io::FileError::Io { path, message } => PriorError::Io {
                path: path.display().to_string(),
                message,
            },
            e => PriorError::File(e),
        }
    }
}
