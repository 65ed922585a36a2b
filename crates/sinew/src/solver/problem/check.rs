//! The checks a solve starts with: the configuration, the workspace and the problem against
//! the model (a problem made for another model is refused), the cones and the options.

use super::super::{SolveError, SolveOptions};
use super::Problem;
use crate::kinematics::{KinematicsError, Workspace};
use crate::math::Real;
use crate::model::{Model, ModelError};

impl Problem {
    /// Checks `q` against the model (length, finite, unit quaternions to 1e-6), `ws` and the
    /// problem against the model (a workspace of another model, or goal frames, chain pivots or
    /// relative tasks' frames that are not `model`'s, are refused as [`SolveError::Kinematics`],
    /// like [`Problem::errors`] refuses them), the cones of [`Problem::limits`] (a cone on a
    /// joint that is not `model`'s ball or free joint: [`SolveError::Limit`]) and the options, then renormalises the quaternions
    /// of the joints the problem moves ([`Problem::dofs`]). Every other coordinate is left bit
    /// for bit as it is: a solver writes only the problem's degrees of freedom (and the anchor,
    /// when a chain runs up through the hierarchy). Allocates nothing unless it fails.
    pub fn validate(
        &self,
        model: &Model,
        ws: &Workspace,
        q: &mut [Real],
    ) -> Result<(), SolveError> {
        model.check_config_exact(q)?;
        self.check_fk(model, ws)?;
        self.limits.check_cones(model)?;
        check_options(&self.options)?;
        model.renormalize_dofs(q, &self.dofs);
        Ok(())
    }

    /// The first checks of a solver that serves goals within the model's ranges only (`ccd`,
    /// `fabrik`, `two-bone`, `arm`): [`Problem::validate`], then [`Problem::served_by`].
    pub(crate) fn validate_for(
        &self,
        solver: &'static str,
        model: &Model,
        ws: &Workspace,
        q: &mut [Real],
    ) -> Result<(), SolveError> {
        self.validate(model, ws, q)?;
        self.served_by(solver)
    }

    /// Checks that `ws` is sized for `model` and that every id the problem reads from it (goal
    /// frames, chain joints and pivots, the anchor, the degrees of freedom moved, relative tasks'
    /// frames) is `model`'s: the one check of a foreign workspace or a problem made for another
    /// model. Allocates nothing unless it fails.
    pub(crate) fn check_fk(&self, model: &Model, ws: &Workspace) -> Result<(), KinematicsError> {
        ws.check(model)?;
        for g in &self.goals {
            model.frame_info(g.frame)?;
        }
        for &(first, _, _) in &self.span {
            model.joint(first)?;
        }
        for c in self.chains.iter().chain(&self.loop_chains) {
            for cj in &c.joints {
                model.joint(cj.joint)?;
            }
        }
        if let Some(a) = self.anchor {
            model.joint(a)?;
        }
        // The tangent indices are sorted: the last is the largest.
        if let Some(&v) = self.dofs.last()
            && v >= model.nv()
        {
            return Err(ModelError::OutOfRange {
                what: "degree of freedom",
                index: v,
                count: model.nv(),
            }
            .into());
        }
        for t in &self.tasks {
            if let crate::task::AnyTask::Relative(r) = t {
                for f in r.frames() {
                    model.frame_info(f)?;
                }
            }
        }
        Ok(())
    }
}

pub(super) fn check_options(o: &SolveOptions) -> Result<(), SolveError> {
    let pos = |name: &'static str, v: Real| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(SolveError::BadOption {
                name,
                what: format!("must be a positive number, got {v}"),
            })
        }
    };
    pos("position_tolerance", o.position_tolerance)?;
    pos("orientation_tolerance", o.orientation_tolerance)?;
    if o.max_iterations == 0 || o.max_iterations > 10_000_000 {
        return Err(SolveError::BadOption {
            name: "max_iterations",
            what: format!("must be in 1..=10000000, got {}", o.max_iterations),
        });
    }
    if !(o.stall_ratio.is_finite() && o.stall_ratio >= 0.0) {
        return Err(SolveError::BadOption {
            name: "stall_ratio",
            what: "must be finite and >= 0".into(),
        });
    }
    Ok(())
}
