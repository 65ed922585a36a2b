//! From the SDF element tree to a [`Model`](crate::model::Model): links, joints and frames, poses relative to frames,
//! and the joints that close loops.

use super::SdfLoad;
use crate::io::xml::{
    self, Element, Fail, clip, iso, numbers, numbers_any, parse_at, structure_at, unit_axis, vec3,
};
use crate::math::{Iso3, Quat, Real, Vec3};
use crate::model::{JointKind, JointLimit, MAX_DEPTH, ModelBuilder};
use crate::task::{Closure, ClosureKind, ClosurePart, RelativeTarget};
use std::collections::{HashMap, HashSet, VecDeque};

/// A `<link>`, `<joint>` or `<frame>`: a named frame of the model.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    Link,
    Joint,
    Frame,
}

struct Named<'a> {
    kind: Kind,
    el: &'a Element,
}

const MODEL: &str = "__model__";

pub(super) fn load(text: &str, stem: Option<String>) -> Result<SdfLoad, Fail> {
    let root = xml::parse(text, 0).map_err(|m| Fail::Parse(0, m))?;
    if root.tag != "sdf" {
        let hint = match root.tag.as_str() {
            "robot" => " (this looks like a URDF file)",
            "mujoco" => " (this looks like an MJCF file)",
            _ => "",
        };
        return Err(Fail::Parse(
            0,
            format!(
                "line {}: the root element is <{}>, not <sdf>{hint}",
                root.line,
                clip(&root.tag)
            ),
        ));
    }
    let mut models: Vec<&Element> = root.children.iter().filter(|c| c.tag == "model").collect();
    for w in root.children.iter().filter(|c| c.tag == "world") {
        models.extend(w.children.iter().filter(|c| c.tag == "model"));
    }
    let model = match models.as_slice() {
        [m] => *m,
        [] => {
            return Err(Fail::Structure(
                0,
                format!("line {}: the document has no <model>", root.line),
            ));
        }
        [_, second, ..] => {
            return Err(structure_at(
                second,
                "the document has several <model>s; sinew loads one model per file",
            ));
        }
    };
    Builder::new(model, stem)?.build()
}

struct Builder<'a> {
    model: &'a Element,
    name: String,
    /// Links, joints and frames by name.
    named: HashMap<&'a str, Named<'a>>,
    links: Vec<&'a Element>,
    joints: Vec<&'a Element>,
    frames: Vec<&'a Element>,
    /// The model frame in the world (the model's own pose).
    model_pose: Iso3,
    ignored: HashMap<String, usize>,
}

/// A `<pose>`'s numbers as a placement.
fn pose_value(el: &Element) -> Result<Iso3, Fail> {
    let v = numbers_any(&el.text).map_err(|m| parse_at(el, m))?;
    let degrees = match el.attr("degrees") {
        None | Some("false") | Some("0") => false,
        Some("true") | Some("1") => true,
        Some(o) => {
            return Err(parse_at(
                el,
                format!("degrees must be true or false, got '{}'", clip(o)),
            ));
        }
    };
    let quat = match el.attr("rotation_format") {
        None | Some("euler_rpy") => false,
        Some("quat_xyzw") => true,
        Some(o) => {
            return Err(parse_at(
                el,
                format!("unknown rotation_format '{}'", clip(o)),
            ));
        }
    };
    match (v.len(), quat) {
        (0, false) => Ok(Iso3::identity()),
        (6, false) => {
            let k = if degrees {
                std::f64::consts::PI / 180.0
            } else {
                1.0
            };
            let r = Quat::from_axis_angle(&Vec3::z_axis(), v[5] * k)
                * Quat::from_axis_angle(&Vec3::y_axis(), v[4] * k)
                * Quat::from_axis_angle(&Vec3::x_axis(), v[3] * k);
            Ok(iso(vec3(&v), r))
        }
        (7, true) => {
            let q = nalgebra::Quaternion::new(v[6], v[3], v[4], v[5]);
            if q.norm() < 1e-12 {
                return Err(parse_at(el, "the quaternion is zero"));
            }
            Ok(iso(vec3(&v), Quat::from_quaternion(q)))
        }
        (n, q) => Err(parse_at(
            el,
            format!(
                "expected {} numbers, got {n}",
                if q {
                    "7 (x y z and a quaternion x y z w)"
                } else {
                    "6 (x y z roll pitch yaw)"
                }
            ),
        )),
    }
}

/// The `<pose>` of an element and the frame it is relative to (`None`: the default).
fn pose_of(el: &Element) -> Result<(Iso3, Option<&str>), Fail> {
    match el.children.iter().find(|c| c.tag == "pose") {
        None => Ok((Iso3::identity(), None)),
        Some(p) => {
            let rel = p
                .attr("relative_to")
                .or_else(|| p.attr("frame"))
                .filter(|s| !s.is_empty());
            Ok((pose_value(p)?, rel))
        }
    }
}

impl<'a> Builder<'a> {
    fn new(model: &'a Element, stem: Option<String>) -> Result<Builder<'a>, Fail> {
        let name = model
            .attr("name")
            .filter(|n| !n.is_empty())
            .map(str::to_string)
            .or(stem)
            .unwrap_or_else(|| "sdf".into());
        let mut b = Builder {
            model,
            name,
            named: HashMap::new(),
            links: Vec::new(),
            joints: Vec::new(),
            frames: Vec::new(),
            model_pose: pose_of(model)?.0,
            ignored: HashMap::new(),
        };
        for c in &model.children {
            let kind = match c.tag.as_str() {
                "link" => Kind::Link,
                "joint" => Kind::Joint,
                "frame" => Kind::Frame,
                "model" => return Err(structure_at(c, "nested models are not supported")),
                "include" => {
                    return Err(structure_at(
                        c,
                        "<include> (a model from a URI) is not supported; merge it into the file",
                    ));
                }
                "pose" => continue,
                other => {
                    *b.ignored.entry(format!("<{other}> elements")).or_default() += 1;
                    continue;
                }
            };
            let Some(n) = c.attr("name").filter(|n| !n.is_empty()) else {
                return Err(parse_at(c, "needs a name"));
            };
            if n == MODEL || n == "world" {
                return Err(structure_at(c, format!("the name '{n}' is reserved")));
            }
            if let Some(other) = b.named.get(n) {
                if other.kind == kind {
                    return Err(structure_at(
                        c,
                        format!("two {}s are named '{}'", c.tag, clip(n)),
                    ));
                }
                if kind == Kind::Link || other.kind == Kind::Link {
                    // Renamed later; links win the name. Keep the link in the map.
                    if kind != Kind::Link {
                        match kind {
                            Kind::Joint => b.joints.push(c),
                            _ => b.frames.push(c),
                        }
                        continue;
                    }
                } else {
                    return Err(structure_at(
                        c,
                        format!("a joint and a frame are both named '{}'", clip(n)),
                    ));
                }
            }
            match kind {
                Kind::Link => {
                    b.links.push(c);
                    for g in &c.children {
                        let what = match g.tag.as_str() {
                            "inertial" => "inertial properties",
                            "visual" => "visual geometry",
                            "collision" => "collision geometry",
                            "sensor" => "sensors",
                            "pose" => continue,
                            _ => "other link elements",
                        };
                        *b.ignored.entry(what.to_string()).or_default() += 1;
                    }
                }
                Kind::Joint => b.joints.push(c),
                Kind::Frame => b.frames.push(c),
            }
            b.named.insert(n, Named { kind, el: c });
        }
        if b.links.is_empty() {
            return Err(structure_at(model, "the model has no links"));
        }
        Ok(b)
    }

    /// The model-frame pose at rest of every link, joint and frame (by element), resolving
    /// `relative_to` chains without recursion.
    fn element_poses(&self) -> Result<HashMap<usize, Iso3>, Fail> {
        let default_of = |el: &'a Element, kind: Kind| -> Result<Option<&'a str>, Fail> {
            Ok(match kind {
                Kind::Link => None,
                Kind::Joint => Some(child_of(el)?),
                Kind::Frame => el.attr("attached_to").filter(|s| !s.is_empty()),
            })
        };
        let mut done: HashMap<usize, Iso3> = HashMap::new();
        let all = self
            .links
            .iter()
            .map(|e| (*e, Kind::Link))
            .chain(self.joints.iter().map(|e| (*e, Kind::Joint)))
            .chain(self.frames.iter().map(|e| (*e, Kind::Frame)));
        for (el, kind) in all {
            if done.contains_key(&key(el)) {
                continue;
            }
            let mut chain: Vec<(&Element, Iso3)> = Vec::new();
            let mut seen: HashSet<usize> = HashSet::new();
            let mut cur = (el, kind);
            let base = loop {
                seen.insert(key(cur.0));
                let (p, rel) = pose_of(cur.0)?;
                let rel = match rel {
                    Some(r) => Some(r),
                    None => default_of(cur.0, cur.1)?,
                };
                chain.push((cur.0, p));
                match rel {
                    None => break Iso3::identity(),
                    Some(MODEL) => break Iso3::identity(),
                    Some(r) => {
                        let Some(n) = self.named.get(r) else {
                            return Err(structure_at(
                                cur.0,
                                format!(
                                    "a pose is relative to '{}', which is not a link, joint or \
                                     frame of the model",
                                    clip(r)
                                ),
                            ));
                        };
                        if let Some(x) = done.get(&key(n.el)) {
                            break *x;
                        }
                        if seen.contains(&key(n.el)) {
                            return Err(structure_at(
                                n.el,
                                format!("the poses relative to '{}' go round a cycle", clip(r)),
                            ));
                        }
                        cur = (n.el, n.kind);
                    }
                }
            };
            let mut x = base;
            for (e, p) in chain.into_iter().rev() {
                x *= p;
                done.insert(key(e), x);
            }
        }
        Ok(done)
    }

    /// The link a `<frame>` moves with (`None`: the world), following `attached_to`.
    fn frame_link(&self, f: &'a Element) -> Result<Option<&'a str>, Fail> {
        let canonical = self
            .model
            .attr("canonical_link")
            .or_else(|| self.links.first().and_then(|l| l.attr("name")));
        let mut cur = f;
        for _ in 0..=self.named.len() {
            let to = cur.attr("attached_to").filter(|s| !s.is_empty());
            let Some(to) = to.filter(|t| *t != MODEL) else {
                return Ok(canonical);
            };
            let Some(n) = self.named.get(to) else {
                return Err(structure_at(
                    cur,
                    format!(
                        "attached_to '{}' is not a link, joint or frame of the model",
                        clip(to)
                    ),
                ));
            };
            match n.kind {
                Kind::Link => return Ok(Some(to)),
                Kind::Joint => return Ok(Some(child_of(n.el)?)),
                Kind::Frame => cur = n.el,
            }
        }
        Err(structure_at(f, "the frames' attached_to go round a cycle"))
    }

    /// A joint's axis (`axis` or `axis2`) in the joint's frame (`xj`: the joint's pose).
    fn axis(
        &self,
        j: &Element,
        tag: &str,
        xj: &Iso3,
        poses: &HashMap<usize, Iso3>,
    ) -> Result<Vec3, Fail> {
        let Some(a) = j.children.iter().find(|c| c.tag == tag) else {
            return Ok(Vec3::z());
        };
        let Some(xyz) = a.children.iter().find(|c| c.tag == "xyz") else {
            return Ok(Vec3::z());
        };
        let v = vec3(&numbers(&xyz.text, 3).map_err(|m| parse_at(xyz, m))?);
        if let Some(e) = xyz.attr("expressed_in").filter(|s| !s.is_empty()) {
            let xe = if e == MODEL {
                self.model_pose
            } else {
                match self.named.get(e) {
                    Some(n) => self.model_pose * poses[&key(n.el)],
                    None => {
                        return Err(structure_at(
                            xyz,
                            format!(
                                "expressed_in '{}' is not a link, joint or frame of the model",
                                clip(e)
                            ),
                        ));
                    }
                }
            };
            return Ok(xj.rotation.inverse() * (xe.rotation * v));
        }
        if matches!(
            a.child_text("use_parent_model_frame"),
            Some("true") | Some("1")
        ) {
            return Ok(xj.rotation.inverse() * (self.model_pose.rotation * v));
        }
        Ok(v)
    }

    fn build(self) -> Result<SdfLoad, Fail> {
        let poses = self.element_poses()?;
        let pose = |el: &Element| -> Iso3 { self.model_pose * poses[&key(el)] };
        let lname = |i: usize| self.links[i].attr("name").unwrap_or("");
        let link_index: HashMap<&str, usize> =
            (0..self.links.len()).map(|i| (lname(i), i)).collect();
        let jname_raw = |el: &Element| clip(el.attr("name").unwrap_or(""));
        let link_of = |el: &Element, tag: &str| -> Result<Option<usize>, Fail> {
            let Some(n) = el.child_text(tag).filter(|s| !s.is_empty()) else {
                return Err(parse_at(
                    el,
                    format!("joint '{}' needs a <{tag}>", jname_raw(el)),
                ));
            };
            if n == "world" && tag == "parent" {
                return Ok(None);
            }
            match link_index.get(n) {
                Some(&i) => Ok(Some(i)),
                None => Err(structure_at(
                    el,
                    format!(
                        "joint '{}': the {tag} '{}' is not a link of the model",
                        jname_raw(el),
                        clip(n)
                    ),
                )),
            }
        };
        // The spanning tree, in file order; a joint whose child has a parent closes a loop.
        let mut parent_joint: Vec<Option<usize>> = vec![None; self.links.len()];
        let mut loops = Vec::new();
        let mut children: Vec<Vec<(usize, usize)>> = vec![Vec::new(); self.links.len()];
        let mut world_children = Vec::new();
        for (k, j) in self.joints.iter().enumerate() {
            let (p, c) = (link_of(j, "parent")?, link_of(j, "child")?);
            let Some(c) = c else {
                return Err(structure_at(
                    j,
                    format!("joint '{}': the child cannot be the world", jname_raw(j)),
                ));
            };
            if p == Some(c) {
                return Err(structure_at(
                    j,
                    format!(
                        "joint '{}' joins link '{}' to itself",
                        jname_raw(j),
                        clip(lname(c))
                    ),
                ));
            }
            if parent_joint[c].is_some() {
                loops.push((k, p, c));
            } else {
                parent_joint[c] = Some(k);
                match p {
                    Some(p) => children[p].push((k, c)),
                    None => world_children.push((k, c)),
                }
            }
        }
        let mut names = Names {
            used: link_index.keys().map(|s| s.to_string()).collect(),
            renamed: Vec::new(),
        };
        let joint_names: Vec<String> = self
            .joints
            .iter()
            .map(|j| names.unique(j.attr("name").unwrap_or(""), "joint"))
            .collect();
        let mut b = ModelBuilder::new(self.name.clone());
        // Each link: the sinew joint it moves with and that joint's rest pose in the world.
        let mut attach: Vec<Option<(Option<String>, Iso3)>> = vec![None; self.links.len()];
        let mut depth = vec![0usize; self.links.len()];
        let mut queue: VecDeque<usize> = VecDeque::new();
        let mut world_used = false;
        for (i, l) in self.links.iter().enumerate() {
            if parent_joint[i].is_none() {
                b.frame(lname(i), None, pose(l));
                attach[i] = Some((None, Iso3::identity()));
                queue.push_back(i);
            }
        }
        let add_joint = |b: &mut ModelBuilder,
                         k: usize,
                         from: &(Option<String>, Iso3)|
         -> Result<(Option<String>, Iso3), Fail> {
            let j = self.joints[k];
            let name = &joint_names[k];
            let xj = pose(j);
            let place = from.1.inverse() * xj;
            let ty = j.attr("type").unwrap_or("");
            let parent = from.0.as_deref();
            match ty {
                "revolute" | "continuous" | "prismatic" => {
                    let a = unit_axis(j, name, self.axis(j, "axis", &xj, &poses)?)?;
                    let kind = if ty == "prismatic" {
                        JointKind::Prismatic { axis: a }
                    } else {
                        JointKind::Revolute { axis: a }
                    };
                    let lim = if ty == "continuous" {
                        JointLimit::None
                    } else {
                        limit_of(j, "axis")?
                    };
                    b.joint_with_limit(name, parent, kind, place, lim);
                }
                "ball" => {
                    b.joint(name, parent, JointKind::Spherical, place);
                }
                "fixed" => {
                    b.joint(name, parent, JointKind::Fixed, place);
                }
                "universal" | "revolute2" => {
                    let a1 = unit_axis(j, name, self.axis(j, "axis", &xj, &poses)?)?;
                    let a2 = unit_axis(j, name, self.axis(j, "axis2", &xj, &poses)?)?;
                    b.joint_with_limit(
                        name,
                        parent,
                        JointKind::Revolute { axis: a1 },
                        place,
                        limit_of(j, "axis")?,
                    );
                    let second = format!("{name}_axis2");
                    b.joint_with_limit(
                        &second,
                        Some(name),
                        JointKind::Revolute { axis: a2 },
                        Iso3::identity(),
                        limit_of(j, "axis2")?,
                    );
                    return Ok((Some(second), xj));
                }
                "" => return Err(parse_at(j, format!("joint '{name}' needs a type"))),
                other => {
                    return Err(structure_at(
                        j,
                        format!(
                            "joint '{name}' has the type '{}', which sinew does not model \
                             (revolute, continuous, prismatic, ball, fixed, universal, revolute2)",
                            clip(other)
                        ),
                    ));
                }
            }
            Ok((Some(name.clone()), xj))
        };
        if !world_children.is_empty() {
            world_used = true;
        }
        let mut pending: VecDeque<(usize, usize, Option<usize>)> =
            world_children.iter().map(|&(k, c)| (k, c, None)).collect();
        loop {
            let (k, c, p) = match pending.pop_front() {
                Some(x) => x,
                None => match queue.pop_front() {
                    Some(p) => {
                        pending.extend(children[p].iter().map(|&(k, c)| (k, c, Some(p))));
                        continue;
                    }
                    None => break,
                },
            };
            let from = match p {
                Some(p) => attach[p].clone().expect("attached before its children"),
                None => (None, Iso3::identity()),
            };
            let d = p.map_or(0, |p| depth[p]) + 1;
            if d > MAX_DEPTH {
                return Err(structure_at(
                    self.joints[k],
                    format!(
                        "joint '{}' is more than {MAX_DEPTH} joints deep from the root link",
                        joint_names[k]
                    ),
                ));
            }
            let at = add_joint(&mut b, k, &from)?;
            b.frame(
                lname(c),
                at.0.as_deref(),
                at.1.inverse() * pose(self.links[c]),
            );
            attach[c] = Some(at);
            depth[c] = d;
            queue.push_back(c);
        }
        if let Some(i) = attach.iter().position(Option::is_none) {
            let cycle: Vec<&str> = (0..self.links.len())
                .filter(|&i| attach[i].is_none())
                .map(lname)
                .take(8)
                .collect();
            return Err(structure_at(
                self.links[i],
                format!(
                    "the links {} are joined in a cycle with no root link (each of them is the \
                     child of a joint)",
                    xml::quoted(cycle)
                ),
            ));
        }
        // Loops: the closing joint's frame on its child link.
        let mut closing = Vec::new();
        let mut notes = Vec::new();
        for &(k, p, c) in &loops {
            let j = self.joints[k];
            let name = joint_names[k].clone();
            let ty = j.attr("type").unwrap_or("");
            let xj = pose(j);
            let (cj, cw) = attach[c].clone().expect("every link attached");
            let kind = match ty {
                "ball" => ClosureKind::Point,
                "revolute" | "continuous" => ClosureKind::Axis,
                "fixed" => ClosureKind::Weld,
                other => {
                    return Err(structure_at(
                        j,
                        format!(
                            "joint '{name}' closes a loop (its child '{}' already has a parent \
                             joint), and a loop closed by a '{}' joint is not supported (ball, \
                             revolute, continuous or fixed)",
                            clip(lname(c)),
                            clip(other)
                        ),
                    ));
                }
            };
            b.frame(&name, cj.as_deref(), cw.inverse() * xj);
            let mut frames = vec![(name.clone(), xj)];
            if kind == ClosureKind::Axis {
                let a = unit_axis(j, &name, self.axis(j, "axis", &xj, &poses)?)?;
                let tip = xj * Iso3::translation(a.x, a.y, a.z);
                let n2 = names.unique(&format!("{name}_axis"), "frame");
                b.frame(&n2, cj.as_deref(), cw.inverse() * tip);
                frames.push((n2, tip));
                if ty == "revolute"
                    && j.children
                        .iter()
                        .any(|a| a.tag == "axis" && a.children.iter().any(|l| l.tag == "limit"))
                {
                    notes.push(format!("the limits of the loop-closing joint '{name}'"));
                }
            }
            let (pname, xp) = match p {
                Some(p) => (lname(p).to_string(), pose(self.links[p])),
                None => {
                    world_used = true;
                    ("world".to_string(), Iso3::identity())
                }
            };
            closing.push((name, kind, lname(c).to_string(), pname, frames, xp));
        }
        if world_used {
            let w = names.unique("world", "frame");
            if w != "world" {
                return Err(Fail::Structure(
                    0,
                    "a link named 'world' and a joint to the world".into(),
                ));
            }
            b.frame("world", None, Iso3::identity());
        }
        for f in &self.frames {
            let name = names.unique(f.attr("name").unwrap_or(""), "frame");
            let x = pose(f);
            match self.frame_link(f)?.and_then(|l| link_index.get(l).copied()) {
                Some(l) => {
                    let (j, w) = attach[l].clone().expect("attached");
                    b.frame(&name, j.as_deref(), w.inverse() * x);
                }
                None => {
                    b.frame(&name, None, x);
                }
            }
        }
        let model = b.finish().map_err(Fail::Model)?;
        let id = |n: &str| model.frame(n).expect("a frame added above");
        let closures = closing
            .into_iter()
            .map(|(name, kind, child, parent, frames, xp)| {
                let rel = id(&parent);
                let parts = frames
                    .iter()
                    .map(|(f, x)| {
                        let local = xp.inverse() * x;
                        ClosurePart {
                            frame: id(f),
                            relative_to: rel,
                            target: if kind == ClosureKind::Weld {
                                RelativeTarget::Pose(local)
                            } else {
                                RelativeTarget::Point(local.translation.vector)
                            },
                        }
                    })
                    .collect();
                Closure {
                    name,
                    kind,
                    bodies: [child, parent],
                    parts,
                }
            })
            .collect();
        let mut ignored: Vec<String> = self
            .ignored
            .iter()
            .map(|(k, n)| format!("{n} {k}"))
            .collect();
        ignored.sort();
        ignored.extend(notes);
        Ok(SdfLoad {
            model,
            closures,
            renamed: names.renamed,
            ignored,
        })
    }
}

fn key(e: &Element) -> usize {
    std::ptr::from_ref(e) as usize
}

fn child_of(el: &Element) -> Result<&str, Fail> {
    el.child_text("child")
        .filter(|s| !s.is_empty())
        .ok_or_else(|| {
            parse_at(
                el,
                format!(
                    "joint '{}' needs a <child>",
                    clip(el.attr("name").unwrap_or(""))
                ),
            )
        })
}

/// Names taken in the model, and the renamed elements.
struct Names {
    used: HashSet<String>,
    renamed: Vec<(String, String)>,
}

impl Names {
    fn unique(&mut self, base: &str, kind: &str) -> String {
        let mut n = base.to_string();
        while self.used.contains(&n) {
            n.push('_');
            n.push_str(kind);
        }
        self.used.insert(n.clone());
        if n != base {
            self.renamed.push((format!("{kind} '{base}'"), n.clone()));
        }
        n
    }
}

/// The `<limit>` of a joint's `<axis>` (or `<axis2>`): a range when both bounds are given and
/// below 1e16 in size (SDF's default bounds, which mean none), else none.
fn limit_of(j: &Element, tag: &str) -> Result<JointLimit, Fail> {
    let Some(l) = j
        .children
        .iter()
        .find(|c| c.tag == tag)
        .and_then(|a| a.children.iter().find(|c| c.tag == "limit"))
    else {
        return Ok(JointLimit::None);
    };
    let bound = |tag: &str| -> Result<Option<Real>, Fail> {
        match l.children.iter().find(|c| c.tag == tag) {
            None => Ok(None),
            Some(e) => {
                let v = numbers(&e.text, 1).map_err(|m| parse_at(e, m))?[0];
                Ok((v.abs() < 1e16).then_some(v))
            }
        }
    };
    Ok(match (bound("lower")?, bound("upper")?) {
        (Some(lower), Some(upper)) => JointLimit::Range { lower, upper },
        _ => JointLimit::None,
    })
}
