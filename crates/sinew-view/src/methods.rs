//! The solve methods the page can choose, and which of them this build of sinew has.

use crate::protocol::{MethodInfo, Refusal};
use sinew::math::Real;
use sinew::solver::analytic::TwoBone;
use sinew::solver::arm::ArmSolver;
use sinew::solver::ccd::Ccd;
use sinew::solver::fabrik::Fabrik;
use sinew::solver::{Differential, Solver, StepRule};

/// Solver options after validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Resolved {
    pub tolerance: Real,
    pub angle_tolerance: Real,
    pub max_iterations: usize,
    pub damping: Real,
    #[allow(dead_code)]
    pub prior_weight: Real,
}

/// How a method is made.
#[derive(Copy, Clone, Debug, PartialEq)]
enum Make {
    /// A differential solver with this step rule name.
    Differential(&'static str),
    /// The robot-arm pose solver.
    Arm,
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
        id: "two-bone",
        label: "Two-bone (analytic)",
        make: Make::TwoBone,
        note: "one position goal on a limb of two bones: put the base on the joint above the limb (clavicle, pelvis)",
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
        label: "DLS with pose prior",
        make: Make::Missing,
        note: "not in this build: needs sinew::prior",
        options: &[],
    },
    Entry {
        id: "rig",
        label: "Full-body rig",
        make: Make::Missing,
        note: "not in this build: needs sinew::rig",
        options: &[],
    },
];

/// The method list for the `model` reply.
pub(crate) fn list() -> Vec<MethodInfo> {
    METHODS
        .iter()
        .map(|m| MethodInfo {
            id: m.id.to_string(),
            label: m.label.to_string(),
            available: m.make != Make::Missing,
            note: m.note.to_string(),
            options: m.options.iter().map(|s| s.to_string()).collect(),
        })
        .collect()
}

/// True when the method's iterations can be replayed one count at a time (it honours
/// `max_iterations` exactly and restarts nothing on a clock).
pub(crate) fn replayable(id: &str) -> bool {
    METHODS.iter().any(|m| {
        m.id == id
            && matches!(
                m.make,
                Make::Differential(_) | Make::TwoBone | Make::Ccd | Make::Fabrik
            )
    })
}

/// A fresh solver for `id` with the options applied.
pub(crate) fn make(id: &str, opts: &Resolved) -> Result<Box<dyn Solver>, Refusal> {
    let Some(m) = METHODS.iter().find(|m| m.id == id) else {
        let mut near: Vec<(usize, &str)> =
            METHODS.iter().map(|m| (distance(id, m.id), m.id)).collect();
        near.sort();
        return Err(Refusal {
            message: format!("unknown method '{id}'"),
            near: near
                .into_iter()
                .take(3)
                .map(|(_, n)| n.to_string())
                .collect(),
        });
    };
    match m.make {
        Make::Missing => Err(Refusal::new(format!(
            "method '{id}' is not available: {}",
            m.note
        ))),
        Make::Arm => Ok(Box::new(ArmSolver::default())),
        Make::TwoBone => Ok(Box::new(TwoBone::new())),
        Make::Ccd => Ok(Box::new(Ccd::new())),
        Make::Fabrik => Ok(Box::new(Fabrik::new())),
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
            Ok(Box::new(Differential::new(rule)))
        }
    }
}

/// Levenshtein distance, for near names.
fn distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for i in 1..=a.len() {
        let mut cur = vec![i; b.len() + 1];
        for j in 1..=b.len() {
            cur[j] = (prev[j - 1] + usize::from(a[i - 1] != b[j - 1]))
                .min(prev[j] + 1)
                .min(cur[j - 1] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}
