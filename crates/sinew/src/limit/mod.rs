//! Joint limits, in one module:
//!
//! - [`config`]: a joint's own limits (the model's [`JointLimit`](crate::model::JointLimit)s, from
//!   URDF `<limit>`s, MJCF ranges or a joint-limit file): projecting a joint's local motion onto
//!   its range, swing-twist or rotation-angle limit, and writing a local rotation into `q` within limits (the analytic and
//!   heuristic solvers);
//! - [`problem`]: [`Limits`], the limits of a [`Problem`](crate::solver::Problem), kept as hard
//!   constraints in every differential step (configuration ranges, velocity, cones);
//! - [`cone`]: [`Cone`], a swing-twist cone on a ball joint that the model itself does not carry;
//! - [`velocity`]: [`VelocityLimits`], speeds over one step of `dt` seconds;
//! - [`anatomical`]: [`AnatomicalLimits`](anatomical::AnatomicalLimits), a humanoid's cones and
//!   hinges from a preset keyed by body part and the [humanoid map](crate::humanoid).
//!
//! The solver's input type is also at its old path, `sinew::limit::Limits` (and
//! `sinew::limit::…`); the rig's anatomical limits at `sinew::limit::anatomical::…`.

pub mod anatomical;
pub mod cone;
pub mod config;
pub mod problem;
pub mod velocity;

pub use cone::Cone;
pub(crate) use config::{local_rotation, set_ball_rotation, set_coordinate};
pub use problem::{LimitError, Limits};
pub use velocity::{VelocityLimits, VelocitySource};
