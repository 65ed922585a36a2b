//! Settling the pelvis' lag over the whole clip.
//!
//! Each frame is solved from the previous one, so where the robot cannot follow the scaled
//! source (a wide stance whose feet its ankles cannot hold flat, a crouch below its knees'
//! range), the planted feet win and the pelvis lags its target; when the constraint lets go (a
//! foot lifts) the pelvis catches up within a few frames: a pop. The plan knows the whole clip,
//! so a second pass moves the pelvis' targets by the lag the first pass measured, spread in
//! time: the robot starts to give way before the constraint and catches up slowly after it.
//!
//! The lag (position in the world, rotation as a vector in the target's own frame) is given a
//! dead zone, so that a pelvis that follows its target leaves the plan unchanged, then smoothed
//! with a Gaussian kernel of support `±w` frames (standard deviation `w/2`). The settled lag is
//! a weighted mean of the lags around each frame, so it changes by at most
//! `max |lag| · 2 g(0)` per frame (`g` the normalised kernel: a unimodal kernel's total variation
//! is twice its peak), where the first pass' lag could change by all of it in one frame.
//!
//! The solve ([`FrameSolver::run`](super::solve::FrameSolver::run)) solves again every frame
//! from the first whose target moved, and keeps them only when they make the pelvis' largest
//! catch-up smaller and lets no planted foot slide
//! more than the first pass did (or than half the retarget's 1 mm bound). What it does not do:
//! where the robot cannot hold the source's pose at all (the feet's constraints bind), the
//! second pass lags its settled target too, so the pops are made smaller, not removed.

use crate::math::{Iso3, Quat, Real, Vec3};

/// The lag below which a pelvis is taken to follow its target: per leg length (position) and in
/// radians (orientation).
pub const DEAD_ZONE: (Real, Real) = (0.03, 0.25);

/// The pelvis' lag on each frame: achieved position minus target position (world), and the
/// rotation from the target's orientation to the achieved one as a vector in the target frame.
pub fn lag(targets: &[Iso3], achieved: &[Iso3]) -> (Vec<Vec3>, Vec<Vec3>) {
    targets
        .iter()
        .zip(achieved)
        .map(|(t, a)| {
            (
                a.translation.vector - t.translation.vector,
                (t.rotation.inverse() * a.rotation).scaled_axis(),
            )
        })
        .unzip()
}

/// Shrinks each vector's length by `zone` (to zero below it).
fn dead_zone(v: &mut [Vec3], zone: Real) {
    for x in v {
        let n = x.norm();
        *x = if n > zone {
            *x * ((n - zone) / n)
        } else {
            Vec3::zeros()
        };
    }
}

/// The kernel: a Gaussian of standard deviation `w/2` on `-w..=w`, normalised to sum 1.
pub fn kernel(w: usize) -> Vec<Real> {
    let s = (w as Real / 2.0).max(1e-9);
    let g: Vec<Real> = (-(w as isize)..=w as isize)
        .map(|k| (-0.5 * (k as Real / s).powi(2)).exp())
        .collect();
    let sum: Real = g.iter().sum();
    g.into_iter().map(|x| x / sum).collect()
}

/// `v` smoothed with [`kernel`]`(w)`; at the clip's ends, the kernel's part inside the clip,
/// normalised again.
fn smooth(v: &[Vec3], w: usize) -> Vec<Vec3> {
    let g = kernel(w);
    let n = v.len() as isize;
    (0..n)
        .map(|f| {
            let (mut sum, mut weight) = (Vec3::zeros(), 0.0);
            for (k, gk) in g.iter().enumerate() {
                let i = f + k as isize - w as isize;
                if (0..n).contains(&i) {
                    sum += v[i as usize] * *gk;
                    weight += gk;
                }
            }
            sum / weight
        })
        .collect()
}

/// The settled lag of one signal: dead zone, then smoothing.
fn settle(mut v: Vec<Vec3>, zone: Real, w: usize) -> Vec<Vec3> {
    dead_zone(&mut v, zone);
    if v.iter().all(|x| *x == Vec3::zeros()) {
        return v;
    }
    smooth(&v, w)
}

/// The pelvis targets of a second pass: `targets` moved by the settled lag of `achieved` over
/// `±w` frames (`leg`: the target's leg length, the unit of the position dead zone), and whether
/// each frame's target moved.
pub fn settled_targets(
    targets: &[Iso3],
    achieved: &[Iso3],
    leg: Real,
    w: usize,
) -> (Vec<Iso3>, Vec<bool>) {
    let (pos, rot) = lag(targets, achieved);
    let pos = settle(pos, DEAD_ZONE.0 * leg, w);
    let rot = settle(rot, DEAD_ZONE.1, w);
    targets
        .iter()
        .enumerate()
        .map(|(f, t)| {
            let moved = pos[f] != Vec3::zeros() || rot[f] != Vec3::zeros();
            let x = Iso3::from_parts(
                (t.translation.vector + pos[f]).into(),
                t.rotation * Quat::from_scaled_axis(rot[f]),
            );
            (x, moved)
        })
        .unzip()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_settled_lag_is_the_smoothed_lag_and_changes_by_at_most_its_bound() {
        // A 20 cm lag on frames 30..70 that ends in one frame (the pop), along x, and a smaller
        // one of the other sign along y.
        let n = 120;
        let mut v = vec![Vec3::zeros(); n];
        for (f, x) in v.iter_mut().enumerate() {
            if (30..70).contains(&f) {
                x.x = 0.2;
            }
            if (85..90).contains(&f) {
                x.y = -0.05;
            }
        }
        let w = 12;
        let s = settle(v.clone(), 0.0, w);
        let g = kernel(w);
        let bound = 0.2 * 2.0 * g[w];
        for f in 1..n {
            let step = (s[f] - s[f - 1]).amax();
            assert!(step <= bound + 1e-12, "frame {f}: step {step} > {bound}");
        }
        // Away from the clip's ends, the kernel keeps each event's area (sum over frames).
        let area = |c: usize, v: &[Vec3]| v.iter().map(|x| x[c]).sum::<Real>();
        assert!((area(0, &s) - area(0, &v)).abs() < 1e-12);
        assert!((area(1, &s) - area(1, &v)).abs() < 1e-12);
        // The middle of the long event is untouched; far from the events, nothing moves.
        assert!((s[50].x - 0.2).abs() < 1e-12);
        assert_eq!(s[10], Vec3::zeros());
        assert_eq!(s[110], Vec3::zeros());
        // The kernel is the normalised Gaussian of standard deviation w/2.
        assert!((g.iter().sum::<Real>() - 1.0).abs() < 1e-12);
        let ratio = g[w + 6] / g[w];
        assert!((ratio - (-0.5f64).exp()).abs() < 1e-12);
    }

    #[test]
    fn a_lag_inside_the_dead_zone_leaves_the_targets_as_they_are() {
        let t: Vec<Iso3> = (0..30)
            .map(|f| Iso3::translation(0.01 * f as Real, 0.0, 0.9))
            .collect();
        let a: Vec<Iso3> = t
            .iter()
            .map(|x| Iso3::translation(0.004, 0.0, 0.0) * x)
            .collect();
        let (s, moved) = settled_targets(&t, &a, 1.0, 5);
        assert!(moved.iter().all(|m| !m));
        assert_eq!(s, t);
    }

    #[test]
    fn the_lag_is_the_achieved_pose_relative_to_the_target() {
        let t = Iso3::from_parts(
            Vec3::new(1.0, 2.0, 3.0).into(),
            Quat::from_scaled_axis(Vec3::new(0.0, 0.0, 1.0)),
        );
        let turn = Vec3::new(0.3, 0.0, 0.0);
        let a = Iso3::from_parts(
            Vec3::new(1.1, 2.0, 3.0).into(),
            t.rotation * Quat::from_scaled_axis(turn),
        );
        let (p, r) = lag(&[t], &[a]);
        assert!((p[0] - Vec3::new(0.1, 0.0, 0.0)).norm() < 1e-12);
        assert!((r[0] - turn).norm() < 1e-12);
    }
}
