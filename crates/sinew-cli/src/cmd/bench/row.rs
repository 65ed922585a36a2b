//! One row of a table (counts and timings), the progress bar, and the independent check of a
//! solve: every goal met by forward kinematics of the returned configuration.

use super::*;

/// Results of one row.
#[derive(Clone, Debug, Default)]
pub(super) struct Row {
    pub(super) problem: String,
    pub(super) method: String,
    pub(super) n: usize,
    pub(super) success: usize,
    pub(super) converged: usize,
    pub(super) iterations: Vec<usize>,
    pub(super) times_us: Vec<f64>,
}

impl Row {
    pub(super) fn new(problem: &str, method: &str) -> Self {
        Row {
            problem: problem.into(),
            method: method.into(),
            ..Default::default()
        }
    }
    /// One target: `ok` as checked independently, `converged` as the solver reported.
    pub(super) fn add(&mut self, ok: bool, converged: bool, iterations: usize, t: Duration) {
        self.n += 1;
        self.success += usize::from(ok);
        self.converged += usize::from(converged);
        self.iterations.push(iterations);
        self.times_us.push(t.as_secs_f64() * 1e6);
    }
    pub(super) fn success_pct(&self) -> f64 {
        100.0 * self.success as f64 / self.n.max(1) as f64
    }
    pub(super) fn converged_pct(&self) -> f64 {
        100.0 * self.converged as f64 / self.n.max(1) as f64
    }
    pub(super) fn median_us(&self) -> f64 {
        let mut t = self.times_us.clone();
        t.sort_by(|a, b| a.total_cmp(b));
        if t.is_empty() {
            return 0.0;
        }
        let m = t.len() / 2;
        if t.len().is_multiple_of(2) {
            0.5 * (t[m - 1] + t[m])
        } else {
            t[m]
        }
    }
    pub(super) fn mean_us(&self) -> f64 {
        self.times_us.iter().sum::<f64>() / self.times_us.len().max(1) as f64
    }
    pub(super) fn mean_iterations(&self) -> f64 {
        self.iterations.iter().sum::<usize>() as f64 / self.iterations.len().max(1) as f64
    }
    pub(super) fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "problem": self.problem, "method": self.method, "n": self.n,
            "success_pct": tidy(self.success_pct(), 3),
            "converged_pct": tidy(self.converged_pct(), 3), "mean_iterations": tidy(self.mean_iterations(), 3),
            "median_us": tidy_us(self.median_us()), "mean_us": tidy_us(self.mean_us()),
        })
    }
}

/// A progress bar on standard error, drawn only when that is a terminal, and never in `--json`
/// mode; the time shown goes on while a slow target runs.
pub(super) fn progress(total: u64, json: bool) -> ProgressBar {
    if json {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total);
    bar.enable_steady_tick(Duration::from_millis(500));
    bar.set_style(
        ProgressStyle::with_template("{prefix:>24} [{bar:30}] {pos}/{len} {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

/// The independent check of a character or chain row: forward kinematics of `q` on the model,
/// every goal within the problem's tolerances of its target (position goals by distance,
/// orientations by the angle between the rotations), the base frame where it was in the start
/// configuration `start` (within the same tolerances) and every joint within its limits.
pub(super) fn goals_met(
    model: &Model,
    p: &Problem,
    start: &[Real],
    q: &[Real],
    ws: &mut Workspace,
) -> bool {
    let (tol_p, tol_o) = (
        p.options.position_tolerance,
        p.options.orientation_tolerance,
    );
    if forward_kinematics(model, start, ws).is_err() {
        return false;
    }
    let Ok(base_before) = ws.frame_pose(model, p.base()) else {
        return false;
    };
    if forward_kinematics(model, q, ws).is_err() {
        return false;
    }
    let Ok(base) = ws.frame_pose(model, p.base()) else {
        return false;
    };
    let held = (base.translation.vector - base_before.translation.vector).norm() <= tol_p
        && base.rotation.angle_to(&base_before.rotation) <= tol_o;
    let met = p.goals().iter().all(|g| {
        let Ok(x) = ws.frame_pose(model, g.frame) else {
            return false;
        };
        let near = |t: &Vec3| (x.translation.vector - t).norm() <= tol_p;
        let turned = |r: &Quat| x.rotation.angle_to(r) <= tol_o;
        match &g.target {
            Target::Position(t) => near(t),
            Target::Orientation(r) => turned(r),
            Target::Pose(t) => near(&t.translation.vector) && turned(&t.rotation),
            Target::Aim { axis, point } => {
                let d = point - x.translation.vector;
                let a = x.rotation * axis.normalize();
                d.norm() < 1e-12 || a.angle(&d) <= tol_o
            }
        }
    });
    held && met && model.within_limits(q, 1e-9).unwrap_or(false)
}
