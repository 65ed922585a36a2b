//! The plan of one foot over a clip: where each contact holds it, and how the correction eases
//! out around the holds.

use super::super::Plane;
use super::super::contacts::{FootPoint, PointContacts, clearance_of};
use crate::math::rotation::{rotation_between, scale_rotation};
use crate::math::{Quat, Real, Vec3};

/// The goal of one foot on every frame: `(ankle target, foot rotation, weight)`, `None` when the
/// foot is free.
///
/// A contact segment (frames where the heel or the toe, or both, rest) holds the foot by the
/// point that landed first, put on the ground when one is given; its horizontal position stays
/// where it landed and its height follows the clip's (a heel that starts to rise keeps rising).
/// Once the toe (the ball of the foot) rests it takes over the hold where it is, and the heel is
/// held where it is too, the foot turning about the ball so that it stays there (up to the heel's
/// own rise). When the holding point lifts while the other still rests, the other takes over
/// where it is, so no hand-over moves the foot; the foot's turn then eases back to the clip's
/// rotation at `max_turn` [rad/frame] at most, pivoting about the resting point.
///
/// Around a segment the foot follows the clip shifted (and turned) by the correction at the
/// segment's first or last frame, easing out over at least `blend_frames` frames, longer for a
/// large correction (easing adds at most `max_speed` [model units/frame] and `max_turn` to the
/// foot); across a gap between segments the two corrections cross-fade.
#[allow(clippy::too_many_arguments)]
pub(super) fn foot_plan(
    heel: Option<&PointContacts>,
    toe: Option<&PointContacts>,
    heel_pos: &[Vec3],
    toe_pos: &[Vec3],
    foot_rot: &[Quat],
    toe_offset: &Vec3,
    ground: Option<&Plane>,
    clearance: &[Real; 2],
    up: &Vec3,
    blend_frames: usize,
    max_speed: Real,
    max_turn: Real,
) -> Vec<Option<(Vec3, Quat, Real)>> {
    let n = heel_pos.len();
    let flags = |c: Option<&PointContacts>| -> Vec<bool> {
        let mut v = vec![false; n];
        if let Some(c) = c {
            for r in &c.intervals {
                for f in r.start..r.end.min(n) {
                    v[f] = true;
                }
            }
        }
        v
    };
    let (in_h, in_t) = (flags(heel), flags(toe));
    let resting = |k: usize, f: usize| if k == 0 { in_h[f] } else { in_t[f] };
    let floors = [heel.map(|c| &c.floor), toe.map(|c| &c.floor)];
    let clip_pos = |k: usize, f: usize| if k == 0 { heel_pos[f] } else { toe_pos[f] };
    // A landing point put on the ground: at its height above the clip's floor plus its clearance.
    let on_ground = |k: usize, p: Vec3, f: usize| -> Vec3 {
        match (ground, floors[k]) {
            (Some(g), Some(floor)) => {
                let above_floor = (p.dot(up) - floor[f]).max(0.0);
                let kind = if k == 0 {
                    FootPoint::Heel
                } else {
                    FootPoint::Toe
                };
                g.lift_to(&p, above_floor + clearance_of(clearance, kind), up)
            }
            _ => p,
        }
    };
    // Vector from point `k` to the other point for foot rotation `r`.
    let to_other = |k: usize, r: &Quat| {
        let o = r * toe_offset;
        if k == 0 { o } else { -o }
    };
    // Corrections per frame: ankle shift and foot turn (world, pre-multiplied on the clip's).
    let mut shift = vec![Vec3::zeros(); n];
    let mut turn = vec![Quat::identity(); n];
    let mut segments: Vec<(usize, usize)> = Vec::new();
    let mut f = 0;
    while f < n {
        if !(in_h[f] || in_t[f]) {
            f += 1;
            continue;
        }
        let s = f;
        let mut k = if in_h[s] { 0 } else { 1 };
        // Held point: pin and the clip height it was pinned at.
        let mut pin = on_ground(k, clip_pos(k, s), s);
        let mut h0 = clip_pos(k, s).dot(up);
        // The other point's hold, when it rests too.
        let mut other: Option<(Vec3, Real)> = None;
        let mut r = Quat::identity();
        let mut last_p = pin;
        while f < n && (in_h[f] || in_t[f]) {
            // With both points down the ball of the foot holds it: the heel rises about it, as a
            // foot does.
            if k == 0 && in_t[f] && f > s {
                let at = last_p + to_other(0, &(r * foot_rot[f - 1]));
                k = 1;
                pin = at;
                h0 = clip_pos(1, f - 1).dot(up);
                other = None;
            }
            if !resting(k, f) {
                // Hand over to the other point where it is now.
                let at = last_p + to_other(k, &(r * foot_rot[f - 1]));
                k = 1 - k;
                pin = at;
                h0 = clip_pos(k, f - 1).dot(up);
                other = None;
            }
            let p = pin + up * (clip_pos(k, f).dot(up) - h0);
            if resting(1 - k, f) {
                let (q_pin, q_h0) = *other.get_or_insert_with(|| {
                    let at = p + to_other(k, &(r * foot_rot[f]));
                    (at, clip_pos(1 - k, f).dot(up))
                });
                let q = q_pin + up * (clip_pos(1 - k, f).dot(up) - q_h0);
                r = rotation_between(&to_other(k, &foot_rot[f]), &(q - p));
            } else {
                other = None;
                let a = crate::math::angle_of(&r);
                if a > max_turn {
                    r = scale_rotation(&r, 1.0 - max_turn / a);
                } else {
                    r = Quat::identity();
                }
            }
            let rot = r * foot_rot[f];
            let ankle = if k == 0 { p } else { p - rot * toe_offset };
            shift[f] = ankle - heel_pos[f];
            turn[f] = r;
            last_p = p;
            f += 1;
        }
        segments.push((s, f));
    }
    let frames_for = |d: &Vec3, r: &Quat| -> usize {
        let need = (1.5 * d.norm() / max_speed.max(1e-300))
            .max(1.5 * crate::math::angle_of(r) / max_turn.max(1e-300))
            .ceil();
        blend_frames.max(if need.is_finite() { need as usize } else { 0 })
    };
    let ramp = |d: usize, len: usize| -> Real {
        let t = 1.0 - d as Real / (len + 1) as Real;
        t * t * (3.0 - 2.0 * t)
    };
    let mut out = vec![None; n];
    let mut next = 0;
    for f in 0..n {
        while next < segments.len() && segments[next].1 <= f {
            next += 1;
        }
        if segments.get(next).is_some_and(|seg| seg.0 <= f) {
            out[f] = Some((heel_pos[f] + shift[f], turn[f] * foot_rot[f], 1.0));
            continue;
        }
        let prev = next.checked_sub(1).map(|i| segments[i]);
        let after = segments.get(next).copied();
        let ease = |at: usize, d: usize| -> (Real, Vec3, Quat) {
            let len = frames_for(&shift[at], &turn[at]);
            if d <= len {
                (ramp(d, len), shift[at], turn[at])
            } else {
                (0.0, Vec3::zeros(), Quat::identity())
            }
        };
        let (w_out, d_out, r_out) = prev.map(|(_, e)| ease(e - 1, f + 1 - e)).unwrap_or((
            0.0,
            Vec3::zeros(),
            Quat::identity(),
        ));
        let (w_in, d_in, r_in) =
            after
                .map(|(s, _)| ease(s, s - f))
                .unwrap_or((0.0, Vec3::zeros(), Quat::identity()));
        let w = w_out.max(w_in);
        if w <= 0.0 {
            continue;
        }
        let tau = match (prev, after) {
            (Some((_, e)), Some((s, _))) => {
                let x = (f + 1 - e) as Real / (s - e + 1) as Real;
                x * x * (3.0 - 2.0 * x)
            }
            (None, _) => 1.0,
            (_, None) => 0.0,
        };
        // The target carries the eased correction at full strength; the weight eases the rig's
        // correction toward it.
        let a = (1.0 - tau) * w_out / w;
        let b = tau * w_in / w;
        let d = d_out * a + d_in * b;
        let r = scale_rotation(&r_out, a) * scale_rotation(&r_in, b);
        out[f] = Some((heel_pos[f] + d, r * foot_rot[f], w));
    }
    out
}
