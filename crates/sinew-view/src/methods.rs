//! The solve methods the page can choose, and which of them this build of sinew has.

use crate::protocol::{MethodInfo, Refusal};
use crate::scene::{PriorSetup, Scene};
use sinew::kinematics::Workspace;
use sinew::math::Real;
use sinew::method::{Method, solve_by, solve_with_prior};
use sinew::solver::{Problem, SolveReport, StepRule};

/// Solver options after validation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Resolved {
    pub tolerance: Real,
    pub angle_tolerance: Real,
    pub max_iterations: usize,
    pub damping: Real,
    /// The pose prior's weight [m² per nat], converted to the model's units by the library.
    pub prior_weight: Real,
}

/// What runs a method: the library's method of that name ([`Method::from_name`]), the
/// library's pose-prior policy ([`sinew::method::solve_with_prior`]) on Levenberg-Marquardt, or
/// nothing in this build.
#[derive(Copy, Clone, Debug, PartialEq)]
enum Kind {
    Library,
    Prior,
    Missing,
}

struct Entry {
    id: &'static str,
    label: &'static str,
    kind: Kind,
    note: &'static str,
    options: &'static [&'static str],
}

const TOL: &[&str] = &["tolerance", "angle_tolerance", "max_iterations"];
const TOL_DAMP: &[&str] = &["tolerance", "angle_tolerance", "max_iterations", "damping"];

const METHODS: &[Entry] = &[
    Entry {
        id: "auto",
        label: "Auto (as sinew solve)",
        kind: Kind::Library,
        note: "two-bone for one position goal on a limb of two bones, the arm solver for one pose \
               goal on a chain of one-DOF joints, else Levenberg-Marquardt (with a pull toward the \
               rest pose for a character); two-bone or arm falls back to Levenberg-Marquardt when \
               it refuses or misses, as `sinew solve --method auto` does",
        options: &["tolerance", "angle_tolerance", "max_iterations"],
    },
    Entry {
        id: "two-bone",
        label: "Two-bone (analytic)",
        kind: Kind::Library,
        note: "one position goal on a limb of two bones: put the base on the limb's upper joint (shoulder, hip), which turns",
        options: &["tolerance"],
    },
    Entry {
        id: "ccd",
        label: "CCD",
        kind: Kind::Library,
        note: "position and pose goals; one joint at a time",
        options: TOL,
    },
    Entry {
        id: "fabrik",
        label: "FABRIK",
        kind: Kind::Library,
        note: "position goals; joint positions moved along the chain, then turned into angles",
        options: TOL,
    },
    Entry {
        id: "jt",
        label: "Jacobian transpose",
        kind: Kind::Library,
        note: "any goals; slow near the target",
        options: TOL,
    },
    Entry {
        id: "pinv",
        label: "Pseudoinverse",
        kind: Kind::Library,
        note: "any goals; unstable near singularities",
        options: TOL,
    },
    Entry {
        id: "dls",
        label: "Damped least squares",
        kind: Kind::Library,
        note: "any goals; damping = lambda",
        options: TOL_DAMP,
    },
    Entry {
        id: "dls-adaptive",
        label: "DLS, adaptive damping",
        kind: Kind::Library,
        note: "any goals; damping = largest lambda",
        options: TOL_DAMP,
    },
    Entry {
        id: "sdls",
        label: "Selectively damped LS",
        kind: Kind::Library,
        note: "any goals",
        options: TOL,
    },
    Entry {
        id: "lm",
        label: "Levenberg-Marquardt",
        kind: Kind::Library,
        note: "any goals; damping = starting lambda",
        options: TOL_DAMP,
    },
    Entry {
        id: "gn",
        label: "Gauss-Newton",
        kind: Kind::Library,
        note: "any goals",
        options: TOL,
    },
    Entry {
        id: "gd",
        label: "Gradient descent",
        kind: Kind::Library,
        note: "any goals",
        options: TOL,
    },
    Entry {
        id: "arm",
        label: "Arm (LM with restarts)",
        kind: Kind::Library,
        note: "one pose goal (position and rotation) on a serial chain of one-DOF joints",
        options: &["tolerance", "angle_tolerance"],
    },
    Entry {
        id: "prior",
        label: "LM with pose prior",
        kind: Kind::Prior,
        note: "Levenberg-Marquardt plus the pose prior's negative log-likelihood, weighted by the \
               prior weight [m^2 per nat, converted by the model's guessed unit], on every joint the prior covers, for 3/4 of \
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
        kind: Kind::Missing,
        note: "not in this build: needs sinew::rig",
        options: &[],
    },
];

/// Whether `m` can run on `scene`, and what the page should say about it.
fn availability(m: &Entry, scene: &Scene) -> (bool, String) {
    match (m.kind, &scene.prior) {
        (Kind::Missing, _) => (false, m.note.to_string()),
        (Kind::Prior, Err(why)) => (false, format!("no pose prior: {why}")),
        (Kind::Prior, Ok(p)) => (true, format!("{}; prior: {}", m.note, p.label)),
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

/// True when the method's iterations can be replayed one count at a time (it honours
/// `max_iterations` exactly and restarts nothing on a clock): every library method but `auto`
/// and `arm`, and the prior.
pub(crate) fn replayable(id: &str) -> bool {
    METHODS.iter().any(|m| {
        m.id == id
            && match m.kind {
                Kind::Prior => true,
                Kind::Library => !matches!(
                    Method::from_name(id),
                    Ok(Method::Auto | Method::Arm) | Err(_)
                ),
                Kind::Missing => false,
            }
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

/// Solves `problem` from `q` (updated in place) with the method `id` and the options, through
/// the library ([`sinew::method::solve_by`], [`sinew::method::solve_with_prior`]); returns the
/// report and, for `auto`, the solver it chose.
pub(crate) fn solve(
    id: &str,
    opts: &Resolved,
    scene: &Scene,
    problem: &Problem,
    ws: &mut Workspace,
    q: &mut [Real],
) -> Result<(SolveReport, Option<&'static str>), Refusal> {
    let m = entry(id, scene)?;
    let model = &scene.main.model;
    let refuse = |e: &dyn std::fmt::Display| Refusal::new(e.to_string());
    match m.kind {
        Kind::Missing => Err(Refusal::new(format!(
            "method '{id}' is not available: {}",
            m.note
        ))),
        Kind::Prior => {
            let p: &PriorSetup = scene
                .prior
                .as_ref()
                .map_err(|why| Refusal::new(format!("no pose prior: {why}")))?;
            let lm = Method::Differential(StepRule::LevenbergMarquardt {
                lambda0: opts.damping,
            });
            let ran = solve_with_prior(lm, model, problem, &p.prior, opts.prior_weight, ws, q)
                .map_err(|e| refuse(&e))?;
            Ok((ran.report, None))
        }
        Kind::Library => {
            let method = match Method::from_name(id).map_err(|e| refuse(&e))? {
                Method::Differential(rule) => Method::Differential(rule.with_damping(opts.damping)),
                other => other,
            };
            let ran = solve_by(method, model, problem, ws, q).map_err(|e| refuse(&e))?;
            let chose = (method == Method::Auto).then(|| ran.method.name());
            Ok((ran.report, chose))
        }
    }
}
