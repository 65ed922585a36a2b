//! The rig section: a humanoid rig following a clip's own effector positions.

use super::*;

/// The full-body rig (two-bone arms and legs with anatomical hinges, head look-at) tracking the
/// humanoid's walk frame by frame. Targets the rig can reach are made first: for each frame, the
/// rig solves from the clip pose toward the clip's hand and foot positions, and the effector
/// positions it reaches become that frame's targets (the anatomical hinges cannot always
/// reproduce mocap exactly). Then, timed, each frame is solved again: the body follows the clip,
/// and the limbs start either where the previous frame left them (`warm`) or at the clip pose.
/// A success is every effector within 1e-4 m.
pub(super) fn run_rig(
    bvh: &sinew::io::bvh::Bvh,
    warm: bool,
    bar: &ProgressBar,
) -> Result<Row, CliError> {
    use sinew::humanoid::{HumanoidMap, Role, Side};
    use sinew::limit::anatomical::{AnatomicalLimits, LimitPreset};
    use sinew::rig::{EffectorGoal, Rig, RigDesc};
    let m = &bvh.model;
    let err = |e: String| CliError::other(e);
    let map = HumanoidMap::detect(m).map_err(|e| err(e.to_string()))?;
    let limits =
        AnatomicalLimits::new(m, &map, &LimitPreset::humanoid()).map_err(|e| err(e.to_string()))?;
    let mut rig =
        Rig::new(m, map.clone(), limits, RigDesc::humanoid()).map_err(|e| err(e.to_string()))?;
    let sides = [Side::Left, Side::Right];
    let effectors = [
        Role::Hand(Side::Left),
        Role::Hand(Side::Right),
        Role::Foot(Side::Left),
        Role::Foot(Side::Right),
    ];
    let tips: Vec<_> = effectors
        .iter()
        .map(|r| map.require(*r))
        .collect::<Result<_, _>>()
        .map_err(|e| err(e.to_string()))?;
    let head = map.require(Role::Head).map_err(|e| err(e.to_string()))?;
    let mut limb_joints = Vec::new();
    for side in sides {
        for r in [
            Role::UpperArm(side),
            Role::Forearm(side),
            Role::Hand(side),
            Role::Thigh(side),
            Role::Shin(side),
            Role::Foot(side),
        ] {
            limb_joints.push(map.require(r).map_err(|e| err(e.to_string()))?);
        }
    }
    let mut ws = Workspace::new(m);
    let mut q = bvh.clip.frames[0].clone();
    let set_goals = |rig: &mut Rig, targets: &[Vec3], look: Vec3| -> Result<(), CliError> {
        for (r, t) in effectors.iter().zip(targets) {
            *rig.goal_mut(*r)
                .ok_or_else(|| err(format!("the rig has no {r:?} goal")))? = EffectorGoal::at(*t);
        }
        rig.set_look_at(Some(look), 1.0);
        Ok(())
    };
    // Reachable targets, and the look-at point ahead of the head, per frame.
    let mut frames = Vec::with_capacity(bvh.clip.len());
    for frame in &bvh.clip.frames {
        forward_kinematics(m, frame, &mut ws)?;
        let body = map.body_frame(m).map_err(|e| err(e.to_string()))?;
        let look = ws.joint_pose(head)?.translation.vector + body.forward + body.left * 0.3;
        let clip_targets: Vec<Vec3> = tips
            .iter()
            .map(|&j| Ok(ws.joint_pose(j)?.translation.vector))
            .collect::<Result<_, CliError>>()?;
        set_goals(&mut rig, &clip_targets, look)?;
        q.copy_from_slice(frame);
        rig.solve(&mut ws, &mut q).map_err(|e| err(e.to_string()))?;
        forward_kinematics(m, &q, &mut ws)?;
        let reached: Vec<Vec3> = tips
            .iter()
            .map(|&j| Ok(ws.joint_pose(j)?.translation.vector))
            .collect::<Result<_, CliError>>()?;
        frames.push((reached, look));
        bar.inc(1);
    }
    let mut row = Row::new(
        "full-body rig: hands, feet, head look-at (walk frames)",
        if warm {
            "rig, limbs warm from last frame"
        } else {
            "rig, limbs from the clip pose"
        },
    );
    let mut prev = bvh.clip.frames[0].clone();
    for (frame, (targets, look)) in bvh.clip.frames.iter().zip(&frames) {
        set_goals(&mut rig, targets, *look)?;
        q.copy_from_slice(frame);
        for &j in limb_joints.iter().filter(|_| warm) {
            let jt = m.joint(j)?;
            q[jt.q_index..jt.q_index + jt.kind.nq()]
                .copy_from_slice(&prev[jt.q_index..jt.q_index + jt.kind.nq()]);
        }
        let clock = Instant::now();
        let r = rig.solve(&mut ws, &mut q).map_err(|e| err(e.to_string()))?;
        let dt = clock.elapsed();
        // Checked by forward kinematics of the pose the rig returns.
        forward_kinematics(m, &q, &mut ws)?;
        let ok = tips.iter().zip(targets).all(|(&j, t)| {
            ws.joint_pose(j)
                .is_ok_and(|x| (x.translation.vector - t).norm() <= 1e-4)
        });
        row.add(ok, r.position_error <= 1e-4, 1, dt);
        prev.copy_from_slice(&q);
        bar.inc(1);
    }
    Ok(row)
}
