//! The targets of every frame: the source's key bodies in the target's world, scaled, with the
//! feet held where the source's contacts plant them.

use super::mapping::{BodyMap, KeyBody};
use super::scale::{Scale, Segments};
use super::{RetargetError, RetargetOptions, Target};
use crate::humanoid::{HumanoidMap, Side};
use crate::io::bvh::Clip;
use crate::kinematics::{Workspace, fk_trusted};
use crate::math::{Iso3, Quat, Real, Vec3};
use crate::model::Model;
use crate::motion::contacts::{ContactParams, detect_contacts_at, point_clearance_at};
use crate::solver::analytic::rotation_between;

/// Per-frame targets of a retarget, in the target's world and units.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Frames.
    pub n: usize,
    /// The scale used.
    pub scale: Scale,
    /// Source and target segment lengths.
    pub segments: (Segments, Segments),
    /// Ground height along up [target units].
    pub ground: Real,
    /// The ankle key body's height above the ground when the foot stands flat [target units].
    pub ankle_clearance: Real,
    /// Pelvis pose per frame.
    pub pelvis: Vec<Iso3>,
    /// Torso orientation per frame.
    pub torso: Vec<Quat>,
    /// Foot (ankle key body) pose per frame, left and right.
    pub feet: [Vec<Iso3>; 2],
    /// Whether the foot is planted on each frame, left and right.
    pub planted: [Vec<bool>; 2],
    /// How firmly each foot's pose is held on each frame, left and right: 1 while planted,
    /// easing to 0 over [`Plan::HOLD_RAMP`] seconds before a landing and after a lift-off, 0 in
    /// mid-swing. A held foot outweighs the pelvis (a planted foot must not slide); a swinging
    /// one gives way to it (a swing target out of the leg's reach must not drag the pelvis).
    pub hold: [Vec<Real>; 2],
    /// Position targets of the secondary key bodies per frame, in [`Plan::SECONDARY`] order
    /// (a `None` body, such as a missing head, has no column).
    pub secondary: Vec<(KeyBody, Vec<Vec3>)>,
    /// The rotation from the source's world (its up and rest forward) onto the target's.
    pub world: Quat,
    /// The target's up direction (unit).
    pub up: Vec3,
    /// The source's floor height along its up axis per frame [source units].
    pub floor: Vec<Real>,
}

impl Plan {
    /// The secondary key bodies with a position target, in order.
    pub const SECONDARY: [KeyBody; 7] = [
        KeyBody::Wrist(Side::Left),
        KeyBody::Wrist(Side::Right),
        KeyBody::Elbow(Side::Left),
        KeyBody::Elbow(Side::Right),
        KeyBody::Knee(Side::Left),
        KeyBody::Knee(Side::Right),
        KeyBody::Head,
    ];

    /// Seconds over which a foot's hold eases between planted and swinging.
    pub const HOLD_RAMP: Real = 0.1;

    /// Plans `clip` of the source character (`model`, `hm`, its key bodies `src`) onto `target`.
    pub fn new(
        model: &Model,
        hm: &HumanoidMap,
        src: &BodyMap,
        clip: &Clip,
        target: &Target,
        opts: &RetargetOptions,
    ) -> Result<Plan, RetargetError> {
        let n = clip.len();
        if n == 0 {
            return Err(RetargetError::Source("the clip has no frames".into()));
        }
        // Maps, frames and rest poses of these models: refused as errors, never a panic below.
        hm.check_joints(model)?;
        for q in &clip.frames {
            model.check_q(q)?;
        }
        let src_rest = model.neutral();
        let src_seg = Segments::measure(model, src, &src_rest)?;
        let tgt_seg = Segments::measure(&target.model, &target.map, &target.rest)?;
        let scale = match opts.scale {
            Some(s) => Scale::uniform(s),
            None => Scale::from_segments(&src_seg, &tgt_seg),
        };
        if !scale.is_valid() {
            return Err(RetargetError::BadOption {
                name: "scale",
                what: format!("the measured scale {scale:?} is not usable"),
            });
        }
        // The world: the source's up and rest forward onto the target's.
        let up_s = crate::motion::estimate_up_at(model, hm, clip);
        let bf = hm.body_frame_at(model);
        let mut fwd_s = bf.forward - up_s * up_s.dot(&bf.forward);
        if fwd_s.norm() < 1e-9 {
            fwd_s = crate::solver::analytic::any_perpendicular(&up_s);
        }
        let fwd_s = fwd_s.normalize();
        let (up, fwd_t) = (target.up, target.forward);
        let w = frame_rotation(&up_s, &fwd_s, &up, &fwd_t);
        // Rest poses.
        let mut ws_s = Workspace::new(model);
        fk_trusted(model, &src_rest, &mut ws_s);
        let tm = &target.model;
        let mut ws_t = Workspace::new(tm);
        fk_trusted(tm, &target.rest, &mut ws_t);
        let rest_rot = |k: KeyBody| -> (Quat, Quat) {
            (
                ws_s.frame_pose_at(model, src.frame(k)).rotation,
                ws_t.frame_pose_at(tm, target.map.frame(k)).rotation,
            )
        };
        let tgt_pos0 = |k: KeyBody| ws_t.frame_position_at(tm, target.map.frame(k));
        let src_pos0 = |k: KeyBody| ws_s.frame_position_at(model, src.frame(k));
        // Ankle clearances: the source's from its rest pose, the target's from its sole points.
        let c_src = point_clearance_at(model, hm)[0];
        let c_tgt = Side::BOTH
            .map(|s| {
                let x = ws_t.frame_pose_at(tm, target.map.frame(KeyBody::Ankle(s)));
                let lowest = target.soles[s as usize]
                    .iter()
                    .map(|(p, r)| (x * nalgebra::Point3::from(*p)).coords.dot(&up) - r)
                    .fold(Real::INFINITY, Real::min);
                x.translation.vector.dot(&up) - lowest
            })
            .iter()
            .sum::<Real>()
            * 0.5;
        // Source contacts and floor.
        let contacts = detect_contacts_at(model, hm, clip, &up_s, &ContactParams::default());
        let mut floor = vec![Real::INFINITY; n];
        let mut planted = [vec![false; n], vec![false; n]];
        for c in &contacts {
            if c.point == crate::motion::contacts::FootPoint::Heel {
                for (f, v) in c.floor.iter().enumerate().take(n) {
                    floor[f] = floor[f].min(*v);
                }
            }
            for r in &c.intervals {
                for f in r.clone().take_while(|&f| f < n) {
                    planted[c.side as usize][f] = true;
                }
            }
        }
        let floor: Vec<Real> = floor
            .iter()
            .map(|&v| if v.is_finite() { v - c_src } else { 0.0 })
            .collect();
        // Source key bodies over the clip, in the target's world and units before scaling.
        let mut ws = Workspace::new(model);
        let keys: Vec<KeyBody> = KeyBody::ALL
            .into_iter()
            .filter(|k| src.get(*k).is_some())
            .collect();
        let mut pos: Vec<Vec<Vec3>> = vec![Vec::with_capacity(n); KeyBody::ALL.len()];
        let mut rot: Vec<Vec<Quat>> = vec![Vec::with_capacity(n); KeyBody::ALL.len()];
        for (f, q) in clip.frames.iter().enumerate() {
            fk_trusted(model, q, &mut ws);
            for &k in &keys {
                let x = ws.frame_pose_at(model, src.frame(k));
                pos[k.index()].push(w * x.translation.vector - up * floor[f]);
                rot[k.index()].push(x.rotation);
            }
        }
        // A source rotation onto the target: its turn from rest, in the target's world, applied
        // to the target's rest rotation.
        let map_rot = |k: KeyBody, f: usize| -> Quat {
            let (r_s0, r_t0) = rest_rot(k);
            w * rot[k.index()][f] * r_s0.inverse() * w.inverse() * r_t0
        };
        let p = |k: KeyBody, f: usize| pos[k.index()][f];
        let g = up * opts.ground;
        let mut pelvis = Vec::with_capacity(n);
        let mut torso = Vec::with_capacity(n);
        let mut feet_free = [Vec::with_capacity(n), Vec::with_capacity(n)];
        let mut secondary: Vec<(KeyBody, Vec<Vec3>)> = Plan::SECONDARY
            .into_iter()
            .filter(|k| src.get(*k).is_some() && target.map.get(*k).is_some())
            .map(|k| (k, Vec::with_capacity(n)))
            .collect();
        let (t0_rot, pelvis0) = (rest_rot(KeyBody::Torso).1, tgt_pos0(KeyBody::Pelvis));
        // The target's feet at rest: their distance apart, and the direction from the right
        // foot to the left (horizontal, world).
        let lateral0 = {
            let d = tgt_pos0(KeyBody::Ankle(Side::Left)) - tgt_pos0(KeyBody::Ankle(Side::Right));
            d - up * up.dot(&d)
        };
        let min_apart = lateral0.norm();
        let lateral0 = if min_apart > 1e-9 {
            lateral0 / min_apart
        } else {
            up.cross(&fwd_t)
        };
        let pelvis_rot0 = rest_rot(KeyBody::Pelvis).1;
        for f in 0..n {
            let pp = p(KeyBody::Pelvis, f) * scale.leg + g;
            pelvis.push(Iso3::from_parts(pp.into(), map_rot(KeyBody::Pelvis, f)));
            let tr = map_rot(KeyBody::Torso, f);
            torso.push(tr);
            let mut ankles = Side::BOTH.map(|s| {
                let k = KeyBody::Ankle(s);
                (p(k, f) - up * c_src) * scale.leg + g + up * c_tgt
            });
            // Feet at least the target's own rest distance apart across the pelvis' heading (a
            // source that walks on a line would cross a robot's legs): both moved out alike.
            let side = plan_left(
                &pelvis[f].rotation,
                &(pelvis_rot0.inverse() * lateral0),
                &up,
            );
            let across = (ankles[0] - ankles[1]).dot(&side);
            if across < min_apart {
                let push = 0.5 * (min_apart - across);
                ankles[0] += side * push;
                ankles[1] -= side * push;
            }
            for s in Side::BOTH {
                let k = KeyBody::Ankle(s);
                let a = ankles[s as usize];
                feet_free[s as usize].push(Iso3::from_parts(a.into(), map_rot(k, f)));
            }
            // The target's own shoulders, turned with its torso.
            let turn = tr * t0_rot.inverse();
            for (k, out) in secondary.iter_mut() {
                let v = match *k {
                    KeyBody::Wrist(s) | KeyBody::Elbow(s) => {
                        let sh = KeyBody::Shoulder(s);
                        let shoulder = pp + turn * (tgt_pos0(sh) - pelvis0);
                        shoulder + (p(*k, f) - p(sh, f)) * scale.arm
                    }
                    KeyBody::Knee(_) => p(*k, f) * scale.leg + g,
                    // The head (whose frame may sit anywhere on the robot's head): the target's
                    // own rest offset from the pelvis turned with the torso, plus the source's
                    // departure from its rest offset (turned alike), scaled.
                    _ => {
                        let rest_src = w * (src_pos0(*k) - src_pos0(KeyBody::Pelvis));
                        let moved = p(*k, f) - p(KeyBody::Pelvis, f);
                        pp + turn * (tgt_pos0(*k) - pelvis0)
                            + (moved - turn * rest_src) * scale.torso
                    }
                };
                out.push(v);
            }
        }
        let ground = opts.ground;
        // Planted soles sit this far above the ground (0.13 mm on the G1), above the
        // clearance rows' margin (half of it), so that a converged foot is never below it.
        let margin = 2e-4 * tgt_seg.leg;
        let feet = Side::BOTH.map(|s| {
            let i = s as usize;
            let (_, r0) = rest_rot(KeyBody::Ankle(s));
            let mut x = hold_feet(
                &feet_free[i],
                &planted[i],
                &up,
                &fwd_t,
                &r0,
                ground + c_tgt + margin,
            );
            // A foot turned (toes down, heel down) whose sole points would go below the ground
            // is lifted until its lowest one is on it.
            for x in &mut x {
                let h = super::solve::sole_height(x, &target.soles[i], &up, ground + margin);
                if h < 0.0 {
                    x.translation.vector -= up * h;
                }
            }
            x
        });
        let ramp = Plan::HOLD_RAMP / clip.frame_time.max(1e-9);
        let hold = [
            hold_weights(&planted[0], ramp),
            hold_weights(&planted[1], ramp),
        ];
        Ok(Plan {
            n,
            scale,
            segments: (src_seg, tgt_seg),
            ground,
            ankle_clearance: c_tgt,
            pelvis,
            torso,
            feet,
            planted,
            hold,
            secondary,
            world: w,
            up,
            floor,
        })
    }

    /// Checks that every per-frame target has one entry per frame ([`RetargetError::BadOption`]
    /// `plan` otherwise).
    pub fn check_lengths(&self) -> Result<(), RetargetError> {
        let n = self.n;
        let lengths = [
            self.pelvis.len(),
            self.torso.len(),
            self.feet[0].len(),
            self.feet[1].len(),
            self.planted[0].len(),
            self.planted[1].len(),
            self.hold[0].len(),
            self.hold[1].len(),
        ];
        let short = lengths
            .into_iter()
            .chain(self.secondary.iter().map(|s| s.1.len()))
            .find(|&l| l != n);
        match short {
            None => Ok(()),
            Some(l) => Err(RetargetError::BadOption {
                name: "plan",
                what: format!("{l} per-frame targets for {n} frames"),
            }),
        }
    }

    /// A point of the source's world on frame `f` (`p`, source units) where the plan puts it
    /// in the target's world: turned onto the target's up and forward, its floor moved to the
    /// ground, and scaled by the legs' factor about the world origin, as the pelvis and feet
    /// are. Drawing the source's skeleton through this shows the motion the targets come from.
    pub fn place(&self, f: usize, p: &Vec3) -> Vec3 {
        let floor = self.floor.get(f.min(self.n.saturating_sub(1))).copied();
        (self.world * p - self.up * floor.unwrap_or(0.0)) * self.scale.leg + self.up * self.ground
    }
}

/// The rotation taking the frame (up `a`, forward `b`) onto (up `c`, forward `d`); forward
/// vectors horizontal and unit.
fn frame_rotation(a: &Vec3, b: &Vec3, c: &Vec3, d: &Vec3) -> Quat {
    let m_src = nalgebra::Matrix3::from_columns(&[*b, a.cross(b), *a]);
    let m_tgt = nalgebra::Matrix3::from_columns(&[*d, c.cross(d), *c]);
    Quat::from_matrix(&(m_tgt * m_src.transpose()))
}

/// The pelvis' left direction, horizontal: `left0` (in the pelvis' own frame) turned by the
/// pelvis' world rotation `r`, flattened and made unit.
fn plan_left(r: &Quat, left0: &Vec3, up: &Vec3) -> Vec3 {
    let l = r * left0;
    let l = l - up * up.dot(&l);
    if l.norm() > 1e-9 {
        l.normalize()
    } else {
        crate::solver::analytic::any_perpendicular(up)
    }
}

/// The yaw-only part (about `up`) of a world rotation `r`, measured on `forward`.
fn yaw_of(r: &Quat, up: &Vec3, forward: &Vec3) -> Quat {
    let f = r * forward;
    let fh = f - up * up.dot(&f);
    if fh.norm() < 1e-9 {
        return Quat::identity();
    }
    rotation_between(forward, &fh.normalize())
}

/// Per frame, how firmly a foot is held: `1` on a planted frame, and off contact a smooth step
/// from 1 down to 0 over `ramp` frames of distance to the nearest planted frame.
fn hold_weights(planted: &[bool], ramp: Real) -> Vec<Real> {
    let n = planted.len();
    // Frames to the nearest planted frame, by a forward and a backward pass.
    let mut dist = vec![Real::INFINITY; n];
    let mut last = Real::INFINITY;
    for f in 0..n {
        last = if planted[f] { 0.0 } else { last + 1.0 };
        dist[f] = last;
    }
    last = Real::INFINITY;
    for f in (0..n).rev() {
        last = if planted[f] { 0.0 } else { last + 1.0 };
        dist[f] = dist[f].min(last);
    }
    dist.iter()
        .map(|&d| {
            let t = (1.0 - d / ramp.max(1.0)).clamp(0.0, 1.0);
            t * t * (3.0 - 2.0 * t)
        })
        .collect()
}

/// Foot poses over a clip: held where each contact segment landed (flat: the rest rotation
/// turned about `up` only, at `height`), and between segments the free pose shifted and turned
/// by corrections blended from one segment's end to the next one's start; never below `height`.
fn hold_feet(
    free: &[Iso3],
    planted: &[bool],
    up: &Vec3,
    forward: &Vec3,
    rest: &Quat,
    height: Real,
) -> Vec<Iso3> {
    let n = free.len();
    let mut out = free.to_vec();
    // Segments of contact and the held pose of each.
    let mut segs: Vec<(usize, usize, Iso3)> = Vec::new();
    let mut f = 0;
    while f < n {
        if !planted[f] {
            f += 1;
            continue;
        }
        let s = f;
        while f < n && planted[f] {
            f += 1;
        }
        let x = free[s];
        let mut p = x.translation.vector;
        p += up * (height - up.dot(&p));
        let yaw = yaw_of(&(x.rotation * rest.inverse()), up, forward);
        segs.push((s, f, Iso3::from_parts(p.into(), yaw * rest)));
    }
    // Correction at a frame: (shift, turn) taking the free pose to the held one.
    let corr = |held: &Iso3, x: &Iso3| -> (Vec3, Quat) {
        (
            held.translation.vector - x.translation.vector,
            held.rotation * x.rotation.inverse(),
        )
    };
    let apply = |x: &Iso3, (d, r): (Vec3, Quat)| -> Iso3 {
        Iso3::from_parts((x.translation.vector + d).into(), r * x.rotation)
    };
    for (i, &(s, e, held)) in segs.iter().enumerate() {
        for x in out.iter_mut().take(e).skip(s) {
            *x = held;
        }
        let c_end = corr(&held, &free[e - 1]);
        match segs.get(i + 1) {
            Some(&(s2, _, held2)) => {
                let c_next = corr(&held2, &free[s2]);
                let span = (s2 - (e - 1)) as Real;
                for k in e..s2 {
                    let t = (k - (e - 1)) as Real / span;
                    let t = t * t * (3.0 - 2.0 * t);
                    let d = c_end.0 * (1.0 - t) + c_next.0 * t;
                    let r = c_end.1.slerp(&c_next.1, t);
                    out[k] = apply(&free[k], (d, r));
                }
            }
            None => {
                for k in e..n {
                    out[k] = apply(&free[k], c_end);
                }
            }
        }
        if i == 0 {
            let c0 = corr(&held, &free[s]);
            for k in 0..s {
                out[k] = apply(&free[k], c0);
            }
        }
    }
    for (x, &pl) in out.iter_mut().zip(planted) {
        if !pl {
            let p = x.translation.vector;
            let h = up.dot(&p);
            if h < height {
                x.translation.vector = p + up * (height - h);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::hold_weights;

    #[test]
    fn a_foot_is_held_fully_on_contact_and_eases_off_over_the_ramp() {
        // Planted on 0..3 and 20..24, swinging between; a ramp of 4 frames.
        let planted: Vec<bool> = (0..24).map(|f| !(3..20).contains(&f)).collect();
        let h = hold_weights(&planted, 4.0);
        for (f, (&p, &w)) in planted.iter().zip(&h).enumerate() {
            assert!((0.0..=1.0).contains(&w), "frame {f}: {w}");
            assert_eq!(p, w == 1.0, "frame {f}: planted {p}, hold {w}");
        }
        // Four frames or more from any contact: mid-swing.
        assert!(h[6..=16].iter().all(|&w| w == 0.0), "{h:?}");
        // Falling after the lift-off, rising before the landing, strictly.
        assert!(h[2..=6].windows(2).all(|w| w[1] < w[0]), "{h:?}");
        assert!(h[16..=20].windows(2).all(|w| w[1] > w[0]), "{h:?}");
        // The smooth step's value one frame from contact: 1 - 3 (1/4)^2 + 2 (1/4)^3.
        let t: f64 = 0.75;
        assert!((h[3] - t * t * (3.0 - 2.0 * t)).abs() < 1e-15);
        assert!((h[19] - h[3]).abs() < 1e-15);
    }
}
