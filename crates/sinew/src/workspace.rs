//! The reachable workspace of a chain's tip (the set of places it reaches; not
//! [`kinematics::Workspace`](crate::kinematics::Workspace), the buffer of forward kinematics):
//! configurations sampled uniformly from the joint limits, the tip's position of each in the
//! chain's base frame, and its dexterity.
//!
//! - **Dexterity** is Yoshikawa's manipulability of the tip's geometric Jacobian `J` (6 rows:
//!   linear velocity [m/s] over angular [rad/s], in the base frame): `sqrt(det(J J^T))` for a
//!   chain of six joints or more, and `sqrt(det(J^T J))` for fewer (where `J J^T` is singular
//!   everywhere): in both, the product of `J`'s singular values. Zero at a singular
//!   configuration.
//! - **Solutions**: where the chain has a closed form ([`crate::solver::closed_form`]: a 6R arm
//!   of a solved geometry; a 7R arm by its elbow's swivel angle or else by a held joint), the
//!   number of solutions of the sampled tip pose (a 7R arm at the sample's own swivel angle or
//!   held-joint value), and how many are within the limits.
//! - **Reach**: the largest distance of a sampled tip position from the base frame's origin,
//!   with the configuration that gave it. Sampling finds a lower bound of the true reach.
//! - **Volume**: an estimate by voxels: the base frame is cut into cubes of one edge, and the
//!   volume is the number of cubes holding at least one sample times the cube's volume. It
//!   counts the whole of each cube the boundary passes through (an over-estimate of about half
//!   the boundary's area times the edge) and misses cubes no sample fell in (an under-estimate
//!   where samples are sparse). The default edge puts about [`SAMPLES_PER_VOXEL`] samples in
//!   each occupied cube. A planar workspace has no volume, but is counted as one layer of cubes.
//!
//! Revolute joints without limits are sampled over one turn, limits wider than a turn over the
//! first turn from the lower limit; a prismatic joint without finite limits is refused.

use crate::kinematics::serial::{SerialChain, SerialState};
use crate::math::{Real, Rng, Vec3};
use crate::solver::closed_form::{ClosedForm, Solutions};
use std::collections::HashSet;
use std::f64::consts::{PI, TAU};

/// Most samples of one map (each kept: about 40 MB at most).
pub const MAX_SAMPLES: usize = 1_000_000;

/// Samples per occupied voxel that the default voxel edge aims at.
pub const SAMPLES_PER_VOXEL: Real = 8.0;

/// Why a map cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorkspaceError {
    /// Too few or too many samples.
    #[error("the number of samples must be 1 to {MAX_SAMPLES}; got {0}")]
    Samples(usize),
    /// The voxel edge is not a positive length.
    #[error("the voxel edge must be a finite length > 0; got {0}")]
    Voxel(Real),
    /// A prismatic joint without finite limits.
    #[error(
        "joint {0} of the chain is prismatic without finite limits: its travel, and the workspace, are unbounded"
    )]
    Unbounded(usize),
    /// A sampled configuration's tip is not finite.
    #[error("forward kinematics gave a non-finite tip position at a sampled configuration")]
    NonFinite,
}

/// What to sample.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspaceOptions {
    /// Configurations sampled.
    pub samples: usize,
    /// The sampler's seed (the same seed gives the same map).
    pub seed: u64,
    /// The voxel edge [m, or model units]; `None` chooses it (see the [module docs](self)).
    pub voxel: Option<Real>,
    /// Count the closed-form solutions of each sample's pose, where the chain has a closed form.
    pub solutions: bool,
}

impl Default for WorkspaceOptions {
    fn default() -> Self {
        WorkspaceOptions {
            samples: 20_000,
            seed: 1,
            voxel: None,
            solutions: true,
        }
    }
}

/// One sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The tip's position in the base frame.
    pub position: Vec3,
    /// The manipulability of the configuration.
    pub manipulability: Real,
    /// Closed-form solutions of the tip pose, and how many are within the limits (`None`
    /// without a closed form).
    pub solutions: Option<(u8, u8)>,
}

/// Smallest, largest, mean and median of a set of numbers.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    /// Smallest.
    pub min: Real,
    /// Largest.
    pub max: Real,
    /// Mean.
    pub mean: Real,
    /// Median.
    pub median: Real,
}

impl Stats {
    fn of(values: &mut [Real]) -> Stats {
        if values.is_empty() {
            return Stats::default();
        }
        values.sort_by(|a, b| a.total_cmp(b));
        let n = values.len();
        let median = if n.is_multiple_of(2) {
            0.5 * (values[n / 2 - 1] + values[n / 2])
        } else {
            values[n / 2]
        };
        Stats {
            min: values[0],
            max: values[n - 1],
            mean: values.iter().sum::<Real>() / n as Real,
            median,
        }
    }
}

/// The closed-form solution counts of a map.
#[derive(Debug, Clone, PartialEq)]
pub struct SolutionCounts {
    /// The closed form's geometry (as [`ClosedForm::method`]).
    pub method: &'static str,
    /// For a 7R arm: the held joint's index in the chain (`None`: by the swivel angle, or 6R).
    pub free_joint: Option<usize>,
    /// Samples with 0..8 solutions.
    pub histogram: [usize; 9],
    /// Samples with 0..8 solutions within the limits.
    pub within_histogram: [usize; 9],
    /// Mean solutions per sample.
    pub mean: Real,
    /// Mean solutions within the limits per sample.
    pub within_mean: Real,
}

/// A slice of the map through the base frame's origin: a grid of square cells on one of the
/// base frame's coordinate planes, each with the largest manipulability of the samples within
/// half a cell of the plane whose projection falls in it.
#[derive(Debug, Clone, PartialEq)]
pub struct Slice {
    /// The two coordinates of the plane (0 = x, 1 = y, 2 = z): `(horizontal, vertical)`.
    pub axes: (usize, usize),
    /// The cell edge.
    pub cell: Real,
    /// The lower corner of cell (0, 0), in the plane's coordinates.
    pub origin: (Real, Real),
    /// Cells across and up.
    pub width: usize,
    /// Cells up.
    pub height: usize,
    /// `width * height` cells, row by row from the bottom: the largest manipulability there,
    /// `None` where no sample fell.
    pub cells: Vec<Option<Real>>,
}

/// The sampled workspace of a chain's tip.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspaceMap {
    /// The chain's joints.
    pub dof: usize,
    /// Every sample.
    pub samples: Vec<Sample>,
    /// The largest distance of a sampled tip from the base frame's origin.
    pub reach: Real,
    /// The configuration (the chain's joint values) that gave it.
    pub reach_configuration: Vec<Real>,
    /// The voxel edge used.
    pub voxel: Real,
    /// Voxels holding a sample.
    pub voxels: usize,
    /// `voxels * voxel^3`.
    pub volume: Real,
    /// The smallest and largest coordinates of the sampled tips.
    pub bounds: (Vec3, Vec3),
    /// Manipulability over the samples.
    pub manipulability: Stats,
    /// The closed-form solution counts, where the chain has a closed form and they were asked.
    pub solutions: Option<SolutionCounts>,
}

/// The sampling range of joint `k`.
fn range(chain: &SerialChain, k: usize) -> Result<(Real, Real), WorkspaceError> {
    let (lo, hi) = chain.limits_at(k);
    if chain.is_prismatic_at(k) {
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(WorkspaceError::Unbounded(k));
        }
        return Ok((lo, hi));
    }
    Ok(match (lo.is_finite(), hi.is_finite()) {
        (true, true) if hi - lo <= TAU => (lo, hi),
        (true, _) => (lo, lo + TAU),
        (false, true) => (hi - TAU, hi),
        (false, false) => (-PI, PI),
    })
}

/// The product of the singular values of the 6 x n Jacobian at `st`.
fn manipulability(chain: &SerialChain, st: &SerialState) -> Real {
    let n = chain.dof();
    let mut j = nalgebra::DMatrix::<Real>::zeros(6, n);
    for k in 0..n {
        let (lin, ang) = chain.column_at(st, k);
        j.fixed_view_mut::<3, 1>(0, k).copy_from(&lin);
        j.fixed_view_mut::<3, 1>(3, k).copy_from(&ang);
    }
    let gram = if n >= 6 {
        &j * j.transpose()
    } else {
        j.transpose() * &j
    };
    gram.determinant().max(0.0).sqrt()
}

/// The closed form that counts solutions: 6R, or 7R by the swivel angle, else by the first
/// joint whose holding leaves a solved arm.
fn closed_form(chain: &SerialChain) -> Option<ClosedForm> {
    match chain.dof() {
        6 => ClosedForm::new(chain).ok(),
        7 => ClosedForm::with_swivel(chain)
            .ok()
            .or_else(|| (0..7).find_map(|k| ClosedForm::with_free(chain, k).ok())),
        _ => None,
    }
}

/// The voxel key of a point.
fn key(p: &Vec3, edge: Real) -> (i64, i64, i64) {
    let f = |x: Real| (x / edge).floor() as i64;
    (f(p.x), f(p.y), f(p.z))
}

fn occupied(samples: &[Sample], edge: Real) -> usize {
    let mut seen: HashSet<(i64, i64, i64)> = HashSet::with_capacity(samples.len() / 4);
    for s in samples {
        seen.insert(key(&s.position, edge));
    }
    seen.len()
}

/// Samples the workspace of `chain`'s tip (see the [module docs](self)).
pub fn sample(
    chain: &SerialChain,
    opts: &WorkspaceOptions,
) -> Result<WorkspaceMap, WorkspaceError> {
    if opts.samples == 0 || opts.samples > MAX_SAMPLES {
        return Err(WorkspaceError::Samples(opts.samples));
    }
    if let Some(v) = opts.voxel
        && !(v.is_finite() && v > 0.0)
    {
        return Err(WorkspaceError::Voxel(v));
    }
    let n = chain.dof();
    let ranges: Vec<(Real, Real)> = (0..n).map(|k| range(chain, k)).collect::<Result<_, _>>()?;
    let ik = if opts.solutions {
        closed_form(chain)
    } else {
        None
    };
    let mut rng = Rng::new(opts.seed);
    let mut st = SerialState::default();
    let mut sols = Solutions::default();
    let mut q = vec![0.0; n];
    let mut samples = Vec::with_capacity(opts.samples);
    let mut reach = -1.0;
    let mut reach_configuration = vec![0.0; n];
    for _ in 0..opts.samples {
        for (x, &(lo, hi)) in q.iter_mut().zip(&ranges) {
            *x = rng.range(lo, hi);
        }
        chain.forward_at(&q, &mut st);
        let p = st.tip_position;
        if !p.iter().all(|x| x.is_finite()) {
            return Err(WorkspaceError::NonFinite);
        }
        let solutions = ik.as_ref().map(|ik| {
            let value = match (ik.swivel_of(&q), ik.free_joint()) {
                (Some(psi), _) => psi,
                (None, Some(k)) => q[k],
                (None, None) => 0.0,
            };
            ik.solve_trusted(&st.tip_pose(), value, Some(&q), &mut sols);
            let within = sols.as_slice().iter().filter(|s| s.within_limits).count();
            (sols.len() as u8, within as u8)
        });
        let d = p.norm();
        if d > reach {
            reach = d;
            reach_configuration.copy_from_slice(&q);
        }
        samples.push(Sample {
            position: p,
            manipulability: manipulability(chain, &st),
            solutions,
        });
    }
    let mut lo = Vec3::repeat(Real::INFINITY);
    let mut hi = Vec3::repeat(Real::NEG_INFINITY);
    for s in &samples {
        lo = lo.inf(&s.position);
        hi = hi.sup(&s.position);
    }
    let voxel = match opts.voxel {
        Some(v) => v,
        None => default_voxel(&samples, lo, hi, reach),
    };
    let voxels = occupied(&samples, voxel);
    let mut m: Vec<Real> = samples.iter().map(|s| s.manipulability).collect();
    let solutions = ik.as_ref().map(|ik| {
        let mut histogram = [0; 9];
        let mut within_histogram = [0; 9];
        for s in &samples {
            let (a, b) = s.solutions.unwrap_or((0, 0));
            histogram[usize::from(a).min(8)] += 1;
            within_histogram[usize::from(b).min(8)] += 1;
        }
        let count = samples.len() as Real;
        let mean = |h: &[usize; 9]| {
            h.iter()
                .enumerate()
                .map(|(i, &c)| (i * c) as Real)
                .sum::<Real>()
                / count
        };
        SolutionCounts {
            method: ik.method(),
            free_joint: ik.free_joint(),
            mean: mean(&histogram),
            within_mean: mean(&within_histogram),
            histogram,
            within_histogram,
        }
    });
    Ok(WorkspaceMap {
        dof: n,
        reach: reach.max(0.0),
        reach_configuration,
        voxel,
        voxels,
        volume: voxels as Real * voxel.powi(3),
        bounds: (lo, hi),
        manipulability: Stats::of(&mut m),
        solutions,
        samples,
    })
}

/// The edge that puts about [`SAMPLES_PER_VOXEL`] samples in each occupied voxel: from the
/// bounding box first, then once from the occupied volume that edge gives.
fn default_voxel(samples: &[Sample], lo: Vec3, hi: Vec3, reach: Real) -> Real {
    let ext = hi - lo;
    let big = ext.max();
    // A flat or single-point cloud: its thin sides count as a thousandth of its largest.
    let floor = if big > 0.0 {
        1e-3 * big
    } else {
        1e-3 * reach.max(1e-3)
    };
    let boxed = ext.map(|x| x.max(floor));
    let n = samples.len() as Real;
    let mut edge = (boxed.x * boxed.y * boxed.z * SAMPLES_PER_VOXEL / n).cbrt();
    for _ in 0..2 {
        let vol = occupied(samples, edge) as Real * edge.powi(3);
        edge = (vol * SAMPLES_PER_VOXEL / n).cbrt().max(floor);
    }
    edge
}

impl WorkspaceMap {
    /// The slice through the base frame's origin on the plane of coordinates `axes` (0 = x,
    /// 1 = y, 2 = z), with cells of edge `cell` (`None`: the voxel edge) covering the samples'
    /// bounds.
    pub fn slice(&self, axes: (usize, usize), cell: Option<Real>) -> Slice {
        let (a, b) = (axes.0.min(2), axes.1.min(2));
        let normal = 3 - a - b;
        let cell = cell
            .filter(|c| c.is_finite() && *c > 0.0)
            .unwrap_or(self.voxel);
        let (lo, hi) = self.bounds;
        let origin = ((lo[a] / cell).floor() * cell, (lo[b] / cell).floor() * cell);
        let cells_along = |h: Real, o: Real| -> usize {
            (((h - o) / cell).floor() as i64 + 1).clamp(1, 4096) as usize
        };
        let width = cells_along(hi[a], origin.0);
        let height = cells_along(hi[b], origin.1);
        let mut cells = vec![None; width * height];
        for s in &self.samples {
            let p = s.position;
            if p[normal].abs() > 0.5 * cell {
                continue;
            }
            let i = ((p[a] - origin.0) / cell).floor();
            let j = ((p[b] - origin.1) / cell).floor();
            if i < 0.0 || j < 0.0 || i >= width as Real || j >= height as Real {
                continue;
            }
            let c = &mut cells[j as usize * width + i as usize];
            *c = Some(c.map_or(s.manipulability, |x: Real| x.max(s.manipulability)));
        }
        Slice {
            axes: (a, b),
            cell,
            origin,
            width,
            height,
            cells,
        }
    }
}
