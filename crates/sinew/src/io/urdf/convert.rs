//! From the `urdf-rs` tree to a [`Model`]: names, the link tree, joints, limits, mimic joints and
//! what the model ignores.

use super::scan::Lines;
use super::{Fail, LinkNameClash, MimicPolicy, UrdfLoad, UrdfOptions, quoted, structure};
use crate::kinematics::joint_motion_at;
use crate::math::{Iso3, Quat, Real, UnitVec3, Vec3};
use crate::model::{JointKind, JointLimit, MAX_DEPTH, ModelBuilder, ModelError};
use nalgebra as na;
use std::collections::{HashMap, HashSet};

/// The placement of a URDF `<origin>`.
pub(crate) fn placement(xyz: &[f64; 3], rpy: &[f64; 3]) -> Iso3 {
    let [roll, pitch, yaw] = *rpy;
    let r = Quat::from_axis_angle(&Vec3::z_axis(), yaw)
        * Quat::from_axis_angle(&Vec3::y_axis(), pitch)
        * Quat::from_axis_angle(&Vec3::x_axis(), roll);
    Iso3::from_parts(na::Translation3::new(xyz[0], xyz[1], xyz[2]), r)
}

/// The unit axis of a joint, or `None` when it has zero length. The vector is scaled by its
/// largest component first so that very small and very large (finite) axes normalise exactly.
fn unit_axis(xyz: &[f64; 3]) -> Option<UnitVec3> {
    let v = Vec3::new(xyz[0], xyz[1], xyz[2]);
    let m = v.amax();
    if m == 0.0 {
        return None;
    }
    Some(UnitVec3::new_normalize(v / m))
}

/// True when the `<limit>` has the values `urdf-rs` gives a missing element.
fn limit_missing(l: &urdf_rs::JointLimit) -> bool {
    l.lower == 0.0 && l.upper == 0.0 && l.effort == 0.0 && l.velocity == 0.0
}

/// Counts for the notes in [`UrdfLoad::ignored`].
#[derive(Default)]
struct Ignored {
    inertial: usize,
    visual: usize,
    collision: usize,
    materials: usize,
    dynamics: usize,
    effort: usize,
    safety: usize,
    calibration: usize,
    continuous_limits: Vec<String>,
    spherical: Vec<String>,
    fixed_mimic: Vec<String>,
    unlimited: Vec<String>,
}

impl Ignored {
    fn notes(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut count = |n: usize, what: &str, of: &str| {
            if n > 0 {
                let s = if n == 1 { "" } else { "s" };
                out.push(format!("{what} of {n} {of}{s}"));
            }
        };
        count(self.inertial, "inertial properties (mass, inertia)", "link");
        count(self.visual, "visual geometry", "link");
        count(self.collision, "collision geometry", "link");
        count(self.dynamics, "dynamics (damping, friction)", "joint");
        count(self.effort, "effort limits", "joint");
        count(self.safety, "safety controllers", "joint");
        count(self.calibration, "calibration", "joint");
        if self.materials > 0 {
            out.push(format!("{} materials", self.materials));
        }
        if !self.continuous_limits.is_empty() {
            out.push(format!(
                "position limits of continuous joints {}",
                quoted(self.continuous_limits.iter().map(String::as_str))
            ));
        }
        if !self.spherical.is_empty() {
            out.push(format!(
                "axis and limits of spherical joints {} (loaded as unlimited ball joints)",
                quoted(self.spherical.iter().map(String::as_str))
            ));
        }
        if !self.fixed_mimic.is_empty() {
            out.push(format!(
                "<mimic> of fixed joints {}",
                quoted(self.fixed_mimic.iter().map(String::as_str))
            ));
        }
        if !self.unlimited.is_empty() {
            out.push(format!(
                "no <limit> on joints {}: loaded without limits",
                quoted(self.unlimited.iter().map(String::as_str))
            ));
        }
        out.push(
            "elements other than <link>, <joint> and <material> (such as <transmission> and \
             <gazebo>) are not read"
                .to_string(),
        );
        out
    }
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Checks one joint's type and numbers.
fn check_joint(j: &urdf_rs::Joint) -> Result<(), Fail> {
    use urdf_rs::JointType as T;
    let name = &j.name;
    if j.joint_type == T::Planar {
        return structure(format!(
            "joint '{name}' is a planar joint, which is not supported (only revolute, \
             continuous, prismatic, fixed, floating and spherical joints are)"
        ));
    }
    if !finite(&*j.origin.xyz) || !finite(&*j.origin.rpy) {
        return structure(format!(
            "joint '{name}': <origin> has a number that is not finite (xyz {:?}, rpy {:?})",
            *j.origin.xyz, *j.origin.rpy
        ));
    }
    let moving_1dof = matches!(j.joint_type, T::Revolute | T::Continuous | T::Prismatic);
    if moving_1dof {
        if !finite(&*j.axis.xyz) {
            return structure(format!(
                "joint '{name}': <axis> has a number that is not finite ({:?})",
                *j.axis.xyz
            ));
        }
        if unit_axis(&j.axis.xyz).is_none() {
            return structure(format!("joint '{name}': <axis> has zero length"));
        }
    }
    if matches!(j.joint_type, T::Revolute | T::Prismatic)
        && !(j.limit.lower.is_finite() && j.limit.upper.is_finite())
    {
        return structure(format!(
            "joint '{name}': <limit> lower {} / upper {} is not finite",
            j.limit.lower, j.limit.upper
        ));
    }
    if let Some(m) = &j.mimic
        && moving_1dof
    {
        let (mul, off) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
        if !(mul.is_finite() && off.is_finite()) {
            return structure(format!(
                "joint '{name}': <mimic> multiplier {mul} / offset {off} is not finite"
            ));
        }
    }
    if j.mimic.is_some() && j.joint_type == T::Spherical {
        return structure(format!(
            "joint '{name}': a spherical joint cannot mimic another joint"
        ));
    }
    Ok(())
}

/// Follows parent joints up from link `start` (which does not reach the root) until a link
/// repeats, and describes that cycle.
fn describe_cycle(
    robot: &urdf_rs::Robot,
    link_index: &HashMap<&str, usize>,
    parent_joint: &[Option<usize>],
    start: usize,
) -> String {
    let mut seen: HashMap<usize, usize> = HashMap::new();
    let mut path: Vec<usize> = Vec::new(); // joints, child to parent
    let mut link = start;
    let mut links = Vec::new();
    while let Some(ji) = parent_joint[link] {
        if let Some(&at) = seen.get(&link) {
            let cyc_links: Vec<&str> = links[at..]
                .iter()
                .map(|&l: &usize| robot.links[l].name.as_str())
                .collect();
            let cyc_joints: Vec<&str> = path[at..]
                .iter()
                .map(|&j: &usize| robot.joints[j].name.as_str())
                .collect();
            return format!(
                "the joints form a cycle through links {} (joints {})",
                quoted(cyc_links),
                quoted(cyc_joints)
            );
        }
        seen.insert(link, links.len());
        links.push(link);
        path.push(ji);
        link = link_index[robot.joints[ji].parent.link.as_str()];
    }
    // Unreachable for a link below a cycle, but say something sensible anyway.
    format!(
        "link '{}' is not connected to the root link",
        robot.links[start].name
    )
}

pub(super) fn convert(
    robot: &urdf_rs::Robot,
    opts: &UrdfOptions,
    stem: Option<&str>,
    lines: &Lines,
) -> Result<UrdfLoad, Fail> {
    use urdf_rs::JointType as T;
    let rname = &robot.name;
    let links = &robot.links;
    let joints = &robot.joints;
    if links.is_empty() {
        return structure(format!("robot '{rname}' has no <link> elements"));
    }

    // Names: unique within links, within joints, and (unless renamed) across both.
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (i, l) in links.iter().enumerate() {
        if l.name.is_empty() {
            return structure(format!("link number {} has an empty name", i + 1));
        }
        if link_index.insert(l.name.as_str(), i).is_some() {
            return structure(format!("link '{}' is defined twice", l.name));
        }
    }
    let mut joint_index: HashMap<&str, usize> = HashMap::new();
    for (i, j) in joints.iter().enumerate() {
        if j.name.is_empty() {
            return structure(format!("joint number {} has an empty name", i + 1));
        }
        if joint_index.insert(j.name.as_str(), i).is_some() {
            return structure(format!("joint '{}' is defined twice", j.name));
        }
    }
    let clashes: Vec<&str> = links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| joint_index.contains_key(n))
        .collect();
    let mut frame_name: Vec<String> = links.iter().map(|l| l.name.clone()).collect();
    let mut renamed_links = Vec::new();
    if !clashes.is_empty() {
        match opts.link_name_clash {
            LinkNameClash::Refuse => {
                return structure(format!(
                    "{} {} the same name as a joint, and sinew frames and joints share one name \
                     space (set UrdfOptions::link_name_clash to LinkNameClash::RenameLink to \
                     load the links as '<name>_link')",
                    if clashes.len() == 1 { "link" } else { "links" },
                    if clashes.len() == 1 {
                        format!("{} has", quoted(clashes.iter().copied()))
                    } else {
                        format!("{} have", quoted(clashes.iter().copied()))
                    }
                ));
            }
            LinkNameClash::RenameLink => {
                let mut taken: HashSet<String> = link_index
                    .keys()
                    .chain(joint_index.keys())
                    .map(|s| s.to_string())
                    .collect();
                for (i, l) in links.iter().enumerate() {
                    if !joint_index.contains_key(l.name.as_str()) {
                        continue;
                    }
                    let mut new = format!("{}_link", l.name);
                    while taken.contains(&new) {
                        new.push_str("_link");
                    }
                    taken.insert(new.clone());
                    renamed_links.push((l.name.clone(), new.clone()));
                    frame_name[i] = new;
                }
            }
        }
    }

    // The tree: each link has at most one parent joint.
    let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
    let mut child_joints: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
    let mut child_link: Vec<usize> = Vec::with_capacity(joints.len());
    for (ji, j) in joints.iter().enumerate() {
        check_joint(j).map_err(|e| match e {
            Fail::Structure(m) => Fail::Structure(format!("{}{m}", lines.joint(&j.name))),
            e => e,
        })?;
        let find = |which: &str, link: &str| -> Result<usize, Fail> {
            link_index.get(link).copied().ok_or_else(|| {
                Fail::Structure(format!(
                    "{}joint '{}' names {which} link '{link}', which does not exist",
                    lines.joint(&j.name),
                    j.name
                ))
            })
        };
        let p = find("parent", &j.parent.link)?;
        let c = find("child", &j.child.link)?;
        if p == c {
            return structure(format!(
                "{}joint '{}' has link '{}' as both parent and child (a cycle)",
                lines.joint(&j.name),
                j.name,
                j.parent.link
            ));
        }
        if let Some(other) = parent_joint[c] {
            return structure(format!(
                "{}link '{}' is the child of two joints, '{}' and '{}' (a URDF must be a tree)",
                lines.joint(&j.name),
                j.child.link,
                joints[other].name,
                j.name
            ));
        }
        parent_joint[c] = Some(ji);
        child_joints[p].push(ji);
        child_link.push(c);
    }
    let roots: Vec<usize> = (0..links.len())
        .filter(|&l| parent_joint[l].is_none())
        .collect();
    let root = match roots.as_slice() {
        [] => {
            return structure(describe_cycle(robot, &link_index, &parent_joint, 0));
        }
        [r] => *r,
        many => {
            return structure(format!(
                "there are {} root links (links that are no joint's child): {}; a URDF must \
                 have exactly one",
                many.len(),
                quoted(many.iter().map(|&l| links[l].name.as_str()))
            ));
        }
    };
    if joints.is_empty() {
        return structure(format!(
            "robot '{rname}' has only the link '{}' and no joints; a model needs at least one \
             joint",
            links[root].name
        ));
    }
    // Depth-first from the root link.
    let mut order: Vec<usize> = Vec::with_capacity(joints.len());
    let mut reached = vec![false; links.len()];
    reached[root] = true;
    // Joints with their depth (the root link's joints are at depth 1).
    let mut stack: Vec<(usize, usize)> = child_joints[root].iter().rev().map(|&j| (j, 1)).collect();
    while let Some((ji, depth)) = stack.pop() {
        if depth > MAX_DEPTH {
            let name = &joints[ji].name;
            return structure(format!(
                "{}joint '{name}' is {depth} joints deep from the root link; at most {MAX_DEPTH} \
                 levels of joints are supported",
                lines.joint(name)
            ));
        }
        order.push(ji);
        let c = child_link[ji];
        reached[c] = true;
        stack.extend(child_joints[c].iter().rev().map(|&j| (j, depth + 1)));
    }
    if let Some(l) = reached.iter().position(|&r| !r) {
        return structure(describe_cycle(robot, &link_index, &parent_joint, l));
    }

    // Mimic joints.
    let is_mimic = |j: &urdf_rs::Joint| {
        j.mimic.is_some() && matches!(j.joint_type, T::Revolute | T::Continuous | T::Prismatic)
    };
    let mut frozen: HashMap<usize, Real> = HashMap::new();
    let mut frozen_mimic = Vec::new();
    for (ji, j) in joints.iter().enumerate() {
        if !is_mimic(j) {
            continue;
        }
        if opts.mimic == MimicPolicy::Refuse {
            let master = &j.mimic.as_ref().expect("is_mimic").joint;
            return structure(format!(
                "joint '{}' mimics joint '{master}', and mimic joints are refused \
                 (MimicPolicy::Refuse)",
                j.name
            ));
        }
        frozen_mimic.push(j.name.clone());
        if frozen.contains_key(&ji) {
            continue;
        }
        // Walk up the masters to one that is not a mimic joint (value 0) or one already
        // frozen, then fold the values back down, freezing every joint on the way.
        let mut line = vec![ji];
        let mut on_line = HashSet::from([ji]);
        let mut value = 0.0;
        loop {
            let cur = *line.last().expect("not empty");
            let m = &joints[cur].mimic.as_ref().expect("on the line").joint;
            let Some(&mi) = joint_index.get(m.as_str()) else {
                return structure(format!(
                    "joint '{}' mimics joint '{m}', which does not exist",
                    joints[cur].name
                ));
            };
            if on_line.contains(&mi) {
                let from = line.iter().position(|&k| k == mi).expect("on the line");
                return structure(format!(
                    "mimic joints form a cycle: {}",
                    quoted(line[from..].iter().map(|&k| joints[k].name.as_str()))
                ));
            }
            if let Some(&v) = frozen.get(&mi) {
                value = v;
                break;
            }
            if !is_mimic(&joints[mi]) {
                break;
            }
            line.push(mi);
            on_line.insert(mi);
        }
        for &k in line.iter().rev() {
            let m = joints[k].mimic.as_ref().expect("on the line");
            value = m.multiplier.unwrap_or(1.0) * value + m.offset.unwrap_or(0.0);
            frozen.insert(k, value);
        }
    }

    // Notes on what is left out.
    let mut ig = Ignored::default();
    for l in links {
        let i = &l.inertial;
        let m = &i.inertia;
        if i.mass.value != 0.0 || [m.ixx, m.ixy, m.ixz, m.iyy, m.iyz, m.izz] != [0.0; 6] {
            ig.inertial += 1;
        }
        ig.visual += usize::from(!l.visual.is_empty());
        ig.collision += usize::from(!l.collision.is_empty());
        ig.materials += l.visual.iter().filter(|v| v.material.is_some()).count();
    }
    ig.materials += robot.materials.len();
    for j in joints {
        ig.dynamics += usize::from(j.dynamics.is_some());
        ig.safety += usize::from(j.safety_controller.is_some());
        ig.calibration += usize::from(j.calibration.is_some());
        ig.effort += usize::from(j.limit.effort != 0.0);
        match j.joint_type {
            T::Continuous if j.limit.lower != 0.0 || j.limit.upper != 0.0 => {
                ig.continuous_limits.push(j.name.clone())
            }
            T::Spherical => ig.spherical.push(j.name.clone()),
            T::Fixed if j.mimic.is_some() => ig.fixed_mimic.push(j.name.clone()),
            T::Revolute | T::Prismatic if !is_mimic(j) && limit_missing(&j.limit) => {
                ig.unlimited.push(j.name.clone())
            }
            _ => {}
        }
    }

    // The model.
    let name = match (rname.is_empty(), stem) {
        (true, Some(s)) => s,
        _ => rname.as_str(),
    };
    let mut b = ModelBuilder::new(name);
    let joint_of_link =
        |l: usize| -> Option<&str> { parent_joint[l].map(|ji| joints[ji].name.as_str()) };
    for &ji in &order {
        let j = &joints[ji];
        let parent = joint_of_link(link_index[j.parent.link.as_str()]);
        let origin = placement(&j.origin.xyz, &j.origin.rpy);
        let axis = || unit_axis(&j.axis.xyz).expect("checked");
        let range = || {
            if limit_missing(&j.limit) {
                JointLimit::None
            } else {
                JointLimit::Range {
                    lower: j.limit.lower,
                    upper: j.limit.upper,
                }
            }
        };
        let (kind, limit) = match j.joint_type {
            T::Revolute => (JointKind::Revolute { axis: axis() }, range()),
            T::Continuous => (JointKind::Revolute { axis: axis() }, JointLimit::None),
            T::Prismatic => (JointKind::Prismatic { axis: axis() }, range()),
            T::Spherical => (JointKind::Spherical, JointLimit::None),
            T::Floating => (JointKind::Free, JointLimit::None),
            T::Fixed | T::Planar => (JointKind::Fixed, JointLimit::None),
        };
        match frozen.get(&ji) {
            Some(&value) => {
                let at = origin * joint_motion_at(&kind, &[value]);
                b.joint(&j.name, parent, JointKind::Fixed, at);
            }
            None => {
                let moving = kind.nv() > 0;
                b.joint_with_limit(&j.name, parent, kind, origin, limit);
                if moving && j.limit.velocity.is_finite() && j.limit.velocity > 0.0 {
                    b.set_velocity_limit(&j.name, j.limit.velocity);
                }
            }
        }
    }
    b.frame(&frame_name[root], None, Iso3::identity());
    for &ji in &order {
        let c = child_link[ji];
        b.frame(&frame_name[c], Some(&joints[ji].name), Iso3::identity());
    }
    let model = b.finish().map_err(|e| {
        let line = match &e {
            ModelError::BadValue { name, .. } | ModelError::DuplicateName(name) => lines.of(name),
            ModelError::BadParent { joint, .. } => lines.of(joint),
            _ => String::new(),
        };
        Fail::Model(line, e)
    })?;
    Ok(UrdfLoad {
        model,
        frozen_mimic,
        renamed_links,
        ignored: ig.notes(),
    })
}
