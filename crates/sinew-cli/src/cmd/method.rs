//! The `--method` names of the command line (a clap value enum, so that `--help` lists them)
//! and the solves they run: every decision (which solver, `auto`'s choice, the iteration limit)
//! is the library's, [`sinew::method`].

use crate::CliError;
use crate::models::Loaded;
use sinew::kinematics::Workspace;
use sinew::math::Real;
use sinew::method::{Method as LibMethod, solve_by};
use sinew::solver::{Problem, SolveError, SolveReport, Solver};

/// The solvers `--method` can name.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Chosen from the problem and the model (see --help).
    Auto,
    /// Analytic two-bone solver.
    TwoBone,
    /// Cyclic coordinate descent.
    Ccd,
    /// Forward and backward reaching.
    Fabrik,
    /// Jacobian transpose.
    Jt,
    /// Jacobian pseudoinverse.
    Pinv,
    /// Damped least squares.
    Dls,
    /// Selectively damped least squares.
    Sdls,
    /// Levenberg-Marquardt.
    Lm,
    /// Gradient descent.
    Gd,
    /// Levenberg-Marquardt for robot arms with random restarts in a time budget (one pose goal
    /// on a chain of one-DOF joints).
    Arm,
}

impl Method {
    /// Every method but `auto`, in the order of the demo tables.
    pub const ALL: [Method; 10] = [
        Method::TwoBone,
        Method::Ccd,
        Method::Fabrik,
        Method::Jt,
        Method::Pinv,
        Method::Dls,
        Method::Sdls,
        Method::Lm,
        Method::Gd,
        Method::Arm,
    ];

    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::TwoBone => "two-bone",
            Method::Ccd => "ccd",
            Method::Fabrik => "fabrik",
            Method::Jt => "jt",
            Method::Pinv => "pinv",
            Method::Dls => "dls",
            Method::Sdls => "sdls",
            Method::Lm => "lm",
            Method::Gd => "gd",
            Method::Arm => "arm",
        }
    }

    /// The library's method of this name.
    pub fn library(self) -> LibMethod {
        LibMethod::from_name(self.name()).expect("every --method name is a library method")
    }

    /// The iteration limit used when none is given (the library's policy,
    /// [`LibMethod::default_max_iterations`]).
    pub fn default_max_iterations(self) -> usize {
        self.library().default_max_iterations()
    }

    /// The command-line method of a library method.
    pub fn of_library(m: LibMethod) -> Method {
        [Method::Auto]
            .into_iter()
            .chain(Method::ALL)
            .find(|c| c.name() == m.name())
            .unwrap_or(Method::Lm)
    }
}

/// The solver for `method` (not `auto`, which [`run_method`] runs as the library's `Auto`), with
/// its defaults.
pub fn make_solver(method: Method) -> Result<Box<dyn Solver>, CliError> {
    method
        .library()
        .solver()
        .ok_or_else(|| CliError::other("the auto method is run by run_method"))
}

/// A library error in setting up or running a solve: always bad input here.
pub fn solve_error(e: SolveError) -> CliError {
    CliError::input(e.to_string())
}

/// Runs one solve of `problem` from `q` (updated in place) with `method` (`auto`: the library's
/// `Auto` policy). Returns the method that ran, whether it pulled toward the rest pose, and
/// the report.
pub fn run_method(
    loaded: &Loaded,
    problem: &Problem,
    method: Method,
    q: &mut [Real],
) -> Result<(Method, bool, SolveReport), CliError> {
    let model = loaded.model();
    let mut ws = Workspace::new(model);
    let ran = solve_by(method.library(), model, problem, &mut ws, q).map_err(solve_error)?;
    if ran.method == LibMethod::Auto {
        return Err(CliError::other("auto solved without naming its solver"));
    }
    Ok((
        Method::of_library(ran.method),
        ran.pulls_posture,
        ran.report,
    ))
}
