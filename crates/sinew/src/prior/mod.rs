//! Statistical pose priors learned from motion capture, for natural full-body IK.
//!
//! IK on a character is under-constrained: many poses put the hands where asked, most of them
//! unnatural. A prior `p(x | D)` over pose features `x(q)`, fitted to mocap data `D`, is added to
//! the objective (Wei and Chai 2011):
//!
//! `argmin_q 0.5 |f(q) - p_d|^2 + w_D (-log p(x(q) | D))`
//!
//! with `p` a full-covariance Gaussian or a Gaussian mixture. The pieces:
//!
//! - [`features`]: per joint, the rotation vector of its local rotation (rest = identity); the
//!   root's heading and translation left out (its tilt kept), so the prior does not care where the
//!   character stands or faces; exact Jacobians.
//! - [`mirror`]: left/right mirror augmentation (joint pairs found from their names).
//! - [`mixture`]: the Gaussian (with shrinkage) and the mixture (EM with a MAP covariance
//!   update), implemented on nalgebra.
//! - [`task`]: the negative log-likelihood as a [`Task`](crate::task::Task) for the differential
//!   solvers, with its exact gradient.
//! - [`solve`]: [`PriorSolver`], Levenberg-Marquardt on goals plus the prior formed as normal
//!   equations (the fast path for full-body solves).
//! - [`eval`]: the held-out evaluation (reconstruct whole poses from a few effectors).
//!
//! A [`PosePrior`] joins a mixture to the skeleton it was fitted on (joint names and parents,
//! the features' joints) and is saved to / loaded from a versioned JSON file (feature `serde`).
//! Binding it to a model of another skeleton fails with [`PriorError::Skeleton`], which names the
//! missing or different joints.
//!
//! ```
//! use sinew::io::bvh::{BvhOptions, load_bvh};
//! use sinew::prior::{FitOptions, PosePrior, TrainingClip};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/bvh/games105_idle.bvh");
//! let bvh = load_bvh(std::path::Path::new(path), &BvhOptions::default())?;
//! let clip = TrainingClip::new("idle", &bvh.model, &bvh.clip.frames);
//! let opts = FitOptions { components: 2, mirror: true, ..Default::default() };
//! let (prior, report) = PosePrior::fit(&[clip], &opts, &mut |_, _| {})?;
//! assert_eq!(prior.name(), "gmm-2");
//! assert!(report.iterations.len() >= 2);
//! let nll = prior.nll(&bvh.model, &bvh.clip.frames[0])?;
//! assert!(nll.is_finite());
//! # Ok(()) }
//! ```

pub mod eval;
pub mod features;
#[cfg(feature = "serde")]
mod io;
pub mod mirror;
pub mod mixture;
pub mod solve;
pub mod task;
mod then_goals;

pub use features::{BoundFeatures, FeatureError, FeatureKind, FeatureLayout, FeatureSpec};
pub use mirror::MirrorMap;
pub use mixture::{EmIteration, FitOptions, FitReport, Mixture, Shrinkage};
pub use solve::PriorSolver;
pub use task::PriorTask;
pub use then_goals::PriorThenGoals;

use crate::math::Real;
use crate::model::Model;
use nalgebra as na;

/// Version of the prior file format written by [`PosePrior::save`].
pub const FORMAT_VERSION: u32 = 1;

/// Errors in fitting, loading or using a pose prior.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PriorError {
    /// The prior does not fit the model's skeleton; `problems` names every mismatch.
    #[error(
        "the prior was fitted on skeleton '{prior}' and does not fit model '{model}': {}",
        .problems.join("; ")
    )]
    Skeleton {
        /// Name of the skeleton the prior was fitted on.
        prior: String,
        /// Name of the model it was used on.
        model: String,
        /// What differs (missing joints, other kinds, other parents).
        problems: Vec<String>,
    },
    /// Too little data to fit.
    #[error("{frames} training frames, at least {needed} needed")]
    TooFewFrames {
        /// Frames given.
        frames: usize,
        /// Frames needed.
        needed: usize,
    },
    /// Mirror augmentation is not possible on this skeleton.
    #[error("cannot mirror: {0}")]
    Mirror(String),
    /// A prior file or mixture that is not valid.
    #[error("bad prior: {0}")]
    Format(String),
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The system's message.
        message: String,
    },
    /// The path is not a regular file, or the file is larger than the size limit.
    #[error("{0}")]
    File(#[source] crate::io::FileError),
    /// An option out of range.
    #[error("option {name}: {what}")]
    BadOption {
        /// Option name.
        name: &'static str,
        /// What is wrong.
        what: String,
    },
    /// Something this module does not handle.
    #[error("{0}")]
    Unsupported(String),
    /// A name lookup failed.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// A solve could not be set up.
    #[error(transparent)]
    Solve(#[from] crate::solver::SolveError),
    /// A configuration or feature vector of the wrong length.
    #[error(transparent)]
    Features(#[from] features::FeatureError),
}

/// The skeleton a prior was fitted on.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    /// The model's name (the file stem of the first training clip).
    pub name: String,
    /// Every joint name, in the model's order.
    pub joints: Vec<String>,
    /// Each joint's parent name (`None` for the root).
    pub parents: Vec<Option<String>>,
}

impl Skeleton {
    /// The skeleton of `model`.
    pub fn of(model: &Model) -> Skeleton {
        Skeleton {
            name: model.name().to_string(),
            joints: model.joints().iter().map(|j| j.name.clone()).collect(),
            parents: model
                .joints()
                .iter()
                .map(|j| j.parent.map(|p| model.joint_at(p).name.clone()))
                .collect(),
        }
    }
}

/// How a prior was fitted (kept in the file, for information).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct FitInfo {
    /// `gaussian-shrinkage` or `gmm-em`.
    pub method: String,
    /// Names of the training clips.
    pub clips: Vec<String>,
    /// Frames fitted (after stride and mirroring).
    pub frames: usize,
    /// True when mirrored poses were added.
    pub mirrored: bool,
    /// The single Gaussian's shrinkage intensity.
    pub shrinkage: Option<Real>,
    /// Mean log-likelihood per frame at each EM iteration [nats].
    pub log_likelihood: Vec<Real>,
    /// EM's penalised objective per frame at each iteration [nats].
    pub objective: Vec<Real>,
}

/// One training clip: a name, the model it was read with, and its configurations.
#[derive(Clone, Copy, Debug)]
pub struct TrainingClip<'a> {
    /// Name (for the record in the prior file).
    pub name: &'a str,
    /// The clip's model (same skeleton for every clip, joint order may differ).
    pub model: &'a Model,
    /// Configurations, one per frame.
    pub frames: &'a [Vec<Real>],
}

impl<'a> TrainingClip<'a> {
    /// A training clip.
    pub fn new(name: &'a str, model: &'a Model, frames: &'a [Vec<Real>]) -> Self {
        TrainingClip {
            name,
            model,
            frames,
        }
    }
}

/// A pose prior: a Gaussian mixture over pose features, and the skeleton it belongs to.
#[derive(Clone, Debug, PartialEq)]
pub struct PosePrior {
    skeleton: Skeleton,
    layout: FeatureLayout,
    mixture: Mixture,
    info: FitInfo,
}

impl PosePrior {
    /// A prior from its parts; the layout and mixture dimensions must agree.
    pub fn from_parts(
        skeleton: Skeleton,
        layout: FeatureLayout,
        mixture: Mixture,
        info: FitInfo,
    ) -> Result<PosePrior, PriorError> {
        if layout.dim() != mixture.dim() {
            return Err(PriorError::Format(format!(
                "the feature layout has {} values but the mixture {}",
                layout.dim(),
                mixture.dim()
            )));
        }
        Ok(PosePrior {
            skeleton,
            layout,
            mixture,
            info,
        })
    }

    /// Fits a prior to the frames of `clips` (all of one skeleton; the features are those of
    /// [`FeatureLayout::from_model`] on the first clip's model). With `opts.components == 1` a
    /// single Gaussian with shrinkage, otherwise a mixture by EM; `progress` is called after each
    /// EM iteration.
    pub fn fit(
        clips: &[TrainingClip],
        opts: &FitOptions,
        progress: &mut dyn FnMut(usize, &EmIteration),
    ) -> Result<(PosePrior, FitReport), PriorError> {
        let first = clips.first().ok_or(PriorError::TooFewFrames {
            frames: 0,
            needed: 2,
        })?;
        let skeleton = Skeleton::of(first.model);
        let layout = FeatureLayout::from_model(first.model)?;
        let data = training_data(&layout, &skeleton.name, clips, opts)?;
        let (mixture, report) = if opts.components == 1 {
            mixture::fit_gaussian(&data, opts)?
        } else {
            mixture::fit_mixture(&data, opts, progress)?
        };
        let info = FitInfo {
            method: if opts.components == 1 {
                "gaussian-shrinkage".into()
            } else {
                "gmm-em".into()
            },
            clips: clips.iter().map(|c| c.name.to_string()).collect(),
            frames: data.ncols(),
            mirrored: opts.mirror,
            shrinkage: report.shrinkage,
            log_likelihood: report.iterations.iter().map(|i| i.log_likelihood).collect(),
            objective: report.iterations.iter().map(|i| i.objective).collect(),
        };
        Ok((
            PosePrior {
                skeleton,
                layout,
                mixture,
                info,
            },
            report,
        ))
    }

    /// `gaussian` for one component, `gmm-K` for `K`.
    pub fn name(&self) -> String {
        if self.mixture.len() == 1 {
            "gaussian".into()
        } else {
            format!("gmm-{}", self.mixture.len())
        }
    }
    /// The skeleton it was fitted on.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }
    /// The feature layout.
    pub fn layout(&self) -> &FeatureLayout {
        &self.layout
    }
    /// The mixture.
    pub fn mixture(&self) -> &Mixture {
        &self.mixture
    }
    /// How it was fitted.
    pub fn info(&self) -> &FitInfo {
        &self.info
    }
    /// Binds the features to `model`, or fails with [`PriorError::Skeleton`] naming every joint
    /// that is missing or different.
    pub fn bind(&self, model: &Model) -> Result<BoundFeatures, PriorError> {
        self.layout.bind(model, &self.skeleton.name)
    }
    /// The configuration of `model` whose features are component `k`'s mean: ball joints at the
    /// rotation `exp(mu)`, the root tilted by its mean tilt with heading 0 and translation 0, the
    /// joints without features at rest.
    pub fn mean_pose(&self, model: &Model, k: usize) -> Result<Vec<Real>, PriorError> {
        let f = self.bind(model)?;
        let c = self
            .mixture
            .components()
            .get(k)
            .ok_or_else(|| PriorError::BadOption {
                name: "component",
                what: format!("{k} is not below {}", self.mixture.len()),
            })?;
        let mut q = model.neutral();
        f.set_features(c.mean().as_slice(), &mut q)?;
        Ok(q)
    }

    /// The negative log-likelihood `-log p(x(q))` [nats] of configuration `q` of `model`. A `q`
    /// of the wrong length is refused ([`PriorError::Features`]).
    pub fn nll(&self, model: &Model, q: &[Real]) -> Result<Real, PriorError> {
        let f = self.bind(model)?;
        let mut x = vec![0.0; f.dim()];
        f.features(q, &mut x)?;
        Ok(self.mixture.nll(&x))
    }
}

/// The feature matrix (`dim x N`) of the clips' frames (every `opts.frame_stride`-th), with
/// mirrored copies when `opts.mirror`.
pub fn training_data(
    layout: &FeatureLayout,
    skeleton: &str,
    clips: &[TrainingClip],
    opts: &FitOptions,
) -> Result<na::DMatrix<Real>, PriorError> {
    if opts.frame_stride == 0 {
        return Err(PriorError::BadOption {
            name: "frame_stride",
            what: "must be at least 1".into(),
        });
    }
    let d = layout.dim();
    let mut cols: Vec<Real> = Vec::new();
    let mut x = vec![0.0; d];
    let mut xm = vec![0.0; d];
    for c in clips {
        let bound = layout.bind(c.model, skeleton)?;
        let mirror = if opts.mirror {
            Some(MirrorMap::new(layout, c.model)?)
        } else {
            None
        };
        for q in c.frames.iter().step_by(opts.frame_stride) {
            if q.len() != c.model.nq() {
                return Err(PriorError::Format(format!(
                    "clip '{}': a frame has {} values, the model needs {}",
                    c.name,
                    q.len(),
                    c.model.nq()
                )));
            }
            bound.features_at(q, &mut x);
            cols.extend_from_slice(&x);
            if let Some(m) = &mirror {
                m.apply_at(&x, &mut xm);
                cols.extend_from_slice(&xm);
            }
        }
    }
    let n = cols.len() / d;
    Ok(na::DMatrix::from_vec(d, n, cols))
}
