//! The solve methods the page can choose, and which of them this build of sinew has.

use crate::protocol::{MethodInfo, Refusal};
use crate::scene::{PriorSetup, Scene};
use sinew::math::Real;
use sinew::model::Model;
use sinew::prior::PriorTask;
use sinew::prior::PriorThenGoals;
use sinew::solver::analytic::TwoBone;
use sinew::solver::arm::ArmSolver;
use sinew::solver::ccd::Ccd;
use sinew::solver::fabrik::Fabrik;
use sinew::solver::{Auto, Differential, Problem, Solver, StepRule};

/// Solver options after validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Resolved {
    pub tolerance: Real,
    pub angle_tolerance: Real,
    pub max_iterations: usize,
    pub damping: Real,
    pub prior_weight: Real,
}

/// How a method is made.
#[derive(Copy, Clone, Debug, PartialEq)]
enum Make {
    /// A differential solver with this step rule name.
    Differential(&'static str),
    /// The robot-arm pose solver.
    Arm,
    /// The library's choice of solver ([`Auto`]).
    Auto,
    /// The library's pose-prior policy ([`PriorThenGoals`]) on Levenberg-Marquardt.
    Prior,
    /// Analytic two-bone IK.
    TwoBone,
    /// Cyclic coordinate descent.
    Ccd,
    /// FABRIK.
    Fabrik,
    /// Not in this build.
    Missing,
}

struct Entry {
    id: &'static str,
    label: &'static str,
    make: Make,
    note: &'static str,
    options: &'static [&'static str],
}

const TOL: &[&str] = &["tolerance", "angle_tolerance", "max_iterations"];
const TOL_DAMP: &[&str] = &["tolerance", "angle_tolerance", "max_iterations", "damping"];

const METHODS: &[Entry] = &[
    Entry {
        id: "auto",
        label: "Auto (as sinew solve)",
        make: Make::Auto,
        note: "two-bone for one position goal on a limb of two bones, the arm solver for one pose \
               goal on a chain of one-DOF joints, else Levenberg-Marquardt (with a pull toward the \
               rest pose for a character); two-bone or arm falls back to Levenberg-Marquardt when \
               it refuses or misses, as `sinew solve --method auto` does",
        options: &["tolerance", "angle_tolerance", "max_iterations"],
    },
    Entry {
        id: "two-bone",
        label: "Two-bone (analytic)",
        make: Make::TwoBone,
        note: "one position goal on a limb of two bones: put the base on the limb's upper joint (shoulder, hip), which turns",
        options: &["tolerance"],
    },
    Entry {
        id: "ccd",
        label: "CCD",
        make: Make::Ccd,
        note: "position and pose goals; one joint at a time",
        options: TOL,
    },
    Entry {
        id: "fabrik",
        label: "FABRIK",
        make: Make::Fabrik,
        note: "position goals; joint positions moved along the chain, then turned into angles",
        options: TOL,
    },
    Entry {
        id: "jt",
        label: "Jacobian transpose",
        make: Make::Differential("jt"),
        note: "any goals; slow near the target",
        options: TOL,
    },
    Entry {
        id: "pinv",
        label: "Pseudoinverse",
        make: Make::Differential("pinv"),
        note: "any goals; unstable near singularities",
        options: TOL,
    },
    Entry {
        id: "dls",
        label: "Damped least squares",
        make: Make::Differential("dls"),
        note: "any goals; damping = lambda",
        options: TOL_DAMP,
    },
    Entry {
        id: "dls-adaptive",
        label: "DLS, adaptive damping",
        make: Make::Differential("dls-adaptive"),
        note: "any goals; damping = largest lambda",
        options: TOL_DAMP,
    },
    Entry {
        id: "sdls",
        label: "Selectively damped LS",
        make: Make::Differential("sdls"),
        note: "any goals",
        options: TOL,
    },
    Entry {
        id: "lm",
        label: "Levenberg-Marquardt",
        make: Make::Differential("lm"),
        note: "any goals; damping = starting lambda",
        options: TOL_DAMP,
    },
    Entry {
        id: "gn",
        label: "Gauss-Newton",
        make: Make::Differential("gn"),
        note: "any goals",
        options: TOL,
    },
    Entry {
        id: "gd",
        label: "Gradient descent",
        make: Make::Differential("gd"),
        note: "any goals",
        options: TOL,
    },
    Entry {
        id: "arm",
        label: "Arm (LM with restarts)",
        make: Make::Arm,
        note: "one pose goal (position and rotation) on a serial chain of one-DOF joints",
        options: &["tolerance", "angle_tolerance"],
    },
    Entry {
        id: "prior",
        label: "LM with pose prior",
        make: Make::Prior,
        note: "Levenberg-Marquardt plus the pose prior's negative log-likelihood, weighted by the \
               prior weight [model units^2 per nat], on every joint the prior covers, for 3/4 of \
               the iterations; then, if a goal is still missed, Levenberg-Marquardt without the \
               prior from that pose for the rest (goals first, as `sinew solve --prior` does)",
        options: &[
            "tolerance",
            "angle_tolerance",
            "max_iterations",
            "damping",
            "prior_weight",
        ],
    },
    Entry {
        id: "rig",
        label: "Full-body rig",
        make: Make::Missing,
        note: "not in this build: needs sinew::rig",
        options: &[],
    },
];

/// Whether `m` can run on `scene`, and what the page should say about it.
fn availability(m: &Entry, scene: &Scene) -> (bool, String) {
    match (m.make, &scene.prior) {
        (Make::Missing, _) => (false, m.note.to_string()),
        (Make::Prior, Err(why)) => (false, format!("no pose prior: {why}")),
        (Make::Prior, Ok(p)) => (true, format!("{}; prior: {}", m.note, p.label)),
        _ => (true, m.note.to_string()),
    }
}

/// The method list for the `model` reply.
pub(crate) fn list(scene: &Scene) -> Vec<MethodInfo> {
    METHODS
        .iter()
        .map(|m| {
            let (available, note) = availability(m, scene);
            MethodInfo {
                id: m.id.to_string(),
                label: m.label.to_string(),
                available,
                note,
                options: m.options.iter().map(|s| s.to_string()).collect(),
            }
        })
        .collect()
}

/// True for the method that uses the pose prior.
pub(crate) fn uses_prior(id: &str) -> bool {
    METHODS.iter().any(|m| m.id == id && m.make == Make::Prior)
}

/// True when the method's iterations can be replayed one count at a time (it honours
/// `max_iterations` exactly and restarts nothing on a clock).
pub(crate) fn replayable(id: &str) -> bool {
    METHODS.iter().any(|m| {
        m.id == id
            && matches!(
                m.make,
                Make::Differential(_) | Make::Prior | Make::TwoBone | Make::Ccd | Make::Fabrik
            )
    })
}

/// The method `id`, if it exists and can run on `scene`.
fn entry(id: &str, scene: &Scene) -> Result<&'static Entry, Refusal> {
    let Some(m) = METHODS.iter().find(|m| m.id == id) else {
        return Err(Refusal {
            message: format!("unknown method '{id}'"),
            near: sinew::model::nearest_names(id, METHODS.iter().map(|m| m.id), 3),
        });
    };
    match availability(m, scene) {
        (true, _) => Ok(m),
        (false, why) => Err(Refusal::new(format!(
            "method '{id}' is not available: {why}"
        ))),
    }
}

/// Checks that `id` exists and can run on `scene`.
pub(crate) fn check(id: &str, scene: &Scene) -> Result<(), Refusal> {
    entry(id, scene).map(|_| ())
}

/// A solver made for a request: [`Auto`] says afterwards which solver it ran.
pub(crate) enum Made {
    /// The `auto` method.
    Auto(Box<Auto>),
    /// Every other method.
    Other(Box<dyn Solver>),
}

impl Made {
    /// The solver to run.
    pub fn solver(&mut self) -> &mut dyn Solver {
        match self {
            Made::Auto(a) => a.as_mut(),
            Made::Other(s) => s.as_mut(),
        }
    }
    /// What `auto` ran in its last solve (`None` for the other methods).
    pub fn ran(&self) -> Option<&'static str> {
        match self {
            Made::Auto(a) => a.used().map(|c| c.name()),
            Made::Other(_) => None,
        }
    }
}

/// A fresh solver for `id` with the options applied, for `problem` on `model`.
pub(crate) fn make(
    id: &str,
    opts: &Resolved,
    scene: &Scene,
    model: &Model,
    problem: &Problem,
) -> Result<Made, Refusal> {
    let m = entry(id, scene)?;
    let other = |s: Box<dyn Solver>| Ok(Made::Other(s));
    match m.make {
        Make::Missing => Err(Refusal::new(format!(
            "method '{id}' is not available: {}",
            m.note
        ))),
        Make::Auto => Ok(Made::Auto(Box::default())),
        Make::Arm => other(Box::<ArmSolver>::default()),
        Make::TwoBone => other(Box::new(TwoBone::new())),
        Make::Ccd => other(Box::new(Ccd::new())),
        Make::Fabrik => other(Box::new(Fabrik::new())),
        Make::Prior => {
            let p: &PriorSetup = scene
                .prior
                .as_ref()
                .map_err(|why| Refusal::new(format!("no pose prior: {why}")))?;
            let task = PriorTask::from_parts(
                p.features.clone(),
                std::sync::Arc::clone(&p.mixture),
                opts.prior_weight,
            )
            .map_err(|e| Refusal::new(e.to_string()))?;
            let rule = StepRule::LevenbergMarquardt {
                lambda0: opts.damping,
            };
            other(Box::new(PriorThenGoals::new(model, problem, task, rule)))
        }
        Make::Differential(name) => {
            let rule = match StepRule::from_name(name) {
                Some(StepRule::Dls { .. }) => StepRule::Dls {
                    lambda: opts.damping,
                },
                Some(StepRule::DlsAdaptive { gain, min, .. }) => StepRule::DlsAdaptive {
                    gain,
                    min: min.min(opts.damping),
                    max: opts.damping,
                },
                Some(StepRule::LevenbergMarquardt { .. }) => StepRule::LevenbergMarquardt {
                    lambda0: opts.damping,
                },
                Some(r) => r,
                None => return Err(Refusal::new(format!("method '{id}' has no step rule"))),
            };
            other(Box::new(Differential::new(rule)))
        }
    }
}
