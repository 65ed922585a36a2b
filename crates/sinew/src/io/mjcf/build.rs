//! From the MJCF element tree to a [`Model`]: includes, compiler settings, default classes,
//! bodies, joints, sites and equality constraints.

use super::{Fail, MAX_INCLUDES, MjcfJoint, MjcfLoad};
use crate::io::xml::{self, Element, axis_angle, clip, iso, numbers, vec3};
use crate::kinematics::{Workspace, fk_trusted};
use crate::math::{Iso3, Quat, Real, UnitVec3, Vec3};
use crate::model::{JointKind, JointLimit, MAX_DEPTH, ModelBuilder};
use crate::task::{Closure, ClosureKind, ClosurePart, RelativeTarget};
use nalgebra as na;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// The files of one model: the main file and its includes, read within one byte budget.
pub(crate) struct Files {
    main: Option<PathBuf>,
    paths: Vec<PathBuf>,
    seen: HashSet<PathBuf>,
    budget: u64,
    limit: u64,
    includes: usize,
}

impl Files {
    pub(crate) fn new(main: Option<&Path>, limit: u64) -> Files {
        Files {
            main: main.map(Path::to_path_buf),
            paths: main.map(|p| vec![p.to_path_buf()]).unwrap_or_default(),
            seen: HashSet::new(),
            budget: limit,
            limit,
            includes: 0,
        }
    }

    pub(crate) fn paths(&self) -> Vec<PathBuf> {
        self.paths.clone()
    }

    /// Reads file `path` (index `index`) as text within the budget.
    fn text(&mut self, path: &Path, index: usize) -> Result<String, Fail> {
        let bytes = crate::io::read_file(path, self.budget).map_err(|e| match e {
            crate::io::FileError::TooLarge { path, .. } => {
                Fail::File(crate::io::FileError::TooLarge {
                    path,
                    limit: self.limit,
                })
            }
            e => Fail::File(e),
        })?;
        self.budget -= bytes.len() as u64;
        if bytes.starts_with(&[0xff, 0xfe]) || bytes.starts_with(&[0xfe, 0xff]) {
            return Err(Fail::Parse(
                index,
                "line 1: the file is UTF-16 text (it starts with a UTF-16 byte order mark); save \
                 it as UTF-8"
                    .into(),
            ));
        }
        String::from_utf8(bytes).map_err(|e| {
            Fail::Parse(
                index,
                format!(
                    "the file is not valid UTF-8 (at byte {})",
                    e.utf8_error().valid_up_to()
                ),
            )
        })
    }

    pub(crate) fn read_main(&mut self) -> Result<Element, Fail> {
        let path = self.main.clone().expect("a main file");
        if let Ok(c) = std::fs::canonicalize(&path) {
            self.seen.insert(c);
        }
        let text = self.text(&path, 0)?;
        xml::parse(&text, 0).map_err(|m| Fail::Parse(0, m))
    }

    /// The root `<mujoco>` element of the file an `<include file>` in file `from` names.
    fn include(&mut self, from: usize, line: u32, file: &str) -> Result<Element, Fail> {
        let at = |m: String| {
            Fail::Parse(
                from,
                format!("line {line}: <include file=\"{}\">: {m}", clip(file)),
            )
        };
        let Some(main) = self.main.clone() else {
            return Err(at("a model read from a string cannot include files".into()));
        };
        self.includes += 1;
        if self.includes > MAX_INCLUDES {
            return Err(at(format!("more than {MAX_INCLUDES} includes")));
        }
        let folder = match main.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let canon_folder = std::fs::canonicalize(&folder).map_err(|e| {
            at(format!(
                "cannot resolve the folder '{}': {e}",
                folder.display()
            ))
        })?;
        let target = folder.join(file);
        let canon = std::fs::canonicalize(&target)
            .map_err(|e| at(format!("cannot open '{}': {e}", target.display())))?;
        if !canon.starts_with(&canon_folder) {
            return Err(at(format!(
                "'{}' is outside the folder of the model ('{}'); includes must stay within it",
                canon.display(),
                canon_folder.display()
            )));
        }
        if !self.seen.insert(canon) {
            return Err(at(format!(
                "'{}' is included a second time (or includes itself)",
                target.display()
            )));
        }
        let index = self.paths.len();
        self.paths.push(target.clone());
        let text = self.text(&target, index)?;
        let root = xml::parse(&text, index).map_err(|m| Fail::Parse(index, m))?;
        if root.tag != "mujoco" {
            return Err(Fail::Parse(
                index,
                format!(
                    "line {}: an included file's root element must be <mujoco>, not <{}>",
                    root.line,
                    clip(&root.tag)
                ),
            ));
        }
        Ok(root)
    }
}

/// Replaces every `<include>` in `el`'s subtree with the children of the file's `<mujoco>`.
fn expand(el: &mut Element, files: &mut Files) -> Result<(), Fail> {
    if !el.children.iter().any(|c| c.tag == "include") {
        for c in &mut el.children {
            expand(c, files)?;
        }
        return Ok(());
    }
    let old = std::mem::take(&mut el.children);
    for mut c in old {
        if c.tag == "include" {
            let Some(file) = c.attr("file") else {
                return Err(Fail::Parse(
                    c.file,
                    format!("line {}: <include> needs a file attribute", c.line),
                ));
            };
            let mut root = files.include(c.file, c.line, file)?;
            expand(&mut root, files)?;
            el.children.extend(root.children);
        } else {
            expand(&mut c, files)?;
            el.children.push(c);
        }
    }
    Ok(())
}

/// `<compiler>` settings.
struct Compiler {
    degree: bool,
    eulerseq: [u8; 3],
    autolimits: bool,
}

fn fail_at(el: &Element, m: impl std::fmt::Display) -> Fail {
    Fail::Parse(el.file, format!("line {}: <{}>: {m}", el.line, el.tag))
}

fn structure_at(el: &Element, m: impl std::fmt::Display) -> Fail {
    Fail::Structure(el.file, format!("line {}: {m}", el.line))
}

fn compiler(root: &Element) -> Result<Compiler, Fail> {
    let mut c = Compiler {
        degree: true,
        eulerseq: *b"xyz",
        autolimits: true,
    };
    for el in root.children.iter().filter(|e| e.tag == "compiler") {
        if let Some(a) = el.attr("angle") {
            c.degree = match a {
                "degree" => true,
                "radian" => false,
                _ => {
                    return Err(fail_at(
                        el,
                        format!("angle must be 'degree' or 'radian', got '{}'", clip(a)),
                    ));
                }
            };
        }
        if let Some(s) = el.attr("eulerseq") {
            let b = s.as_bytes();
            if b.len() != 3 || !b.iter().all(|c| b"xyzXYZ".contains(c)) {
                return Err(fail_at(
                    el,
                    format!(
                        "eulerseq must be three of x, y, z, X, Y, Z, got '{}'",
                        clip(s)
                    ),
                ));
            }
            c.eulerseq = [b[0], b[1], b[2]];
        }
        if let Some(a) = el.attr("autolimits") {
            c.autolimits = boolean(el, "autolimits", a)?;
        }
        if let Some(a) = el.attr("coordinate")
            && a != "local"
        {
            return Err(fail_at(
                el,
                "coordinate=\"global\" is not supported (MuJoCo removed it too)",
            ));
        }
    }
    Ok(c)
}

fn boolean(el: &Element, name: &str, v: &str) -> Result<bool, Fail> {
    match v {
        "true" => Ok(true),
        "false" => Ok(false),
        _ => Err(fail_at(
            el,
            format!("{name} must be 'true' or 'false', got '{}'", clip(v)),
        )),
    }
}

/// Attributes that set an orientation: an element takes at most one.
const ORIENTATIONS: [&str; 5] = ["quat", "axisangle", "euler", "xyaxes", "zaxis"];

/// Attributes of one kind of element in a default class.
type TagDefaults = HashMap<String, Vec<(String, String)>>;

/// The default classes, each with its attributes resolved through its parents.
struct Defaults {
    classes: HashMap<String, TagDefaults>,
    /// Attribute values held by all classes together (bounded by [`MAX_DEFAULT_VALUES`]).
    held: usize,
}

/// Most attribute values the default classes may hold together, each class with those it
/// inherits (nested classes copy their parents').
const MAX_DEFAULT_VALUES: usize = 1_000_000;

/// `own` laid over `base`: own attributes replace the base's; an own orientation replaces every
/// orientation of the base.
fn overlay(base: &[(String, String)], own: &[(String, String)]) -> Vec<(String, String)> {
    let own_orients = own.iter().any(|(k, _)| ORIENTATIONS.contains(&k.as_str()));
    let own_keys: HashSet<&str> = own.iter().map(|(k, _)| k.as_str()).collect();
    let mut out: Vec<(String, String)> = base
        .iter()
        .filter(|(k, _)| !(own_orients && ORIENTATIONS.contains(&k.as_str())))
        .filter(|(k, _)| !own_keys.contains(k.as_str()))
        .cloned()
        .collect();
    out.extend(own.iter().cloned());
    out
}

impl Defaults {
    fn read(root: &Element) -> Result<Defaults, Fail> {
        let mut d = Defaults {
            classes: HashMap::new(),
            held: 0,
        };
        d.classes.insert("main".into(), TagDefaults::new());
        for el in root.children.iter().filter(|e| e.tag == "default") {
            let name = el.attr("class").unwrap_or("main");
            if name != "main" {
                return Err(fail_at(el, "a top-level <default> is the class 'main'"));
            }
            d.class(el, "main", None, 0)?;
        }
        Ok(d)
    }

    fn class(
        &mut self,
        el: &Element,
        name: &str,
        parent: Option<&str>,
        depth: usize,
    ) -> Result<(), Fail> {
        if depth > MAX_DEPTH {
            return Err(fail_at(
                el,
                format!("default classes nested more than {MAX_DEPTH} deep"),
            ));
        }
        let mut tags = match parent {
            Some(p) => self.classes[p].clone(),
            None => self.classes.remove(name).unwrap_or_default(),
        };
        for c in el.children.iter().filter(|c| c.tag != "default") {
            let base = tags.remove(&c.tag).unwrap_or_default();
            tags.insert(c.tag.clone(), overlay(&base, &c.attrs));
        }
        self.held += tags.values().map(Vec::len).sum::<usize>() + tags.len();
        if self.held > MAX_DEFAULT_VALUES {
            return Err(fail_at(
                el,
                format!("the default classes hold more than {MAX_DEFAULT_VALUES} attribute values"),
            ));
        }
        self.classes.insert(name.to_string(), tags);
        for c in el.children.iter().filter(|c| c.tag == "default") {
            let Some(child) = c.attr("class") else {
                return Err(fail_at(c, "a nested <default> needs a class name"));
            };
            if self.classes.contains_key(child) {
                return Err(structure_at(
                    c,
                    format!("the default class '{}' is defined twice", clip(child)),
                ));
            }
            self.class(c, child, Some(name), depth + 1)?;
        }
        Ok(())
    }

    /// The attributes of `el` with its class's defaults under them (`class` attribute, else the
    /// active `childclass`, else `main`).
    fn resolve(&self, el: &Element, childclass: &str) -> Result<Vec<(String, String)>, Fail> {
        let class = el.attr("class").unwrap_or(childclass);
        let Some(tags) = self.classes.get(class) else {
            return Err(structure_at(
                el,
                format!(
                    "<{}> names the default class '{}', which does not exist",
                    el.tag,
                    clip(class)
                ),
            ));
        };
        let own: Vec<(String, String)> = el
            .attrs
            .iter()
            .filter(|(k, _)| k != "class")
            .cloned()
            .collect();
        Ok(match tags.get(&el.tag) {
            Some(base) => overlay(base, &own),
            None => own,
        })
    }
}

/// Resolved attributes of one element, with the element for messages.
struct Attrs<'a> {
    el: &'a Element,
    list: Vec<(String, String)>,
}

impl Attrs<'_> {
    fn get(&self, name: &str) -> Option<&str> {
        self.list
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
    fn nums(&self, name: &str, n: usize) -> Result<Option<Vec<Real>>, Fail> {
        match self.get(name) {
            None => Ok(None),
            Some(v) => numbers(v, n)
                .map(Some)
                .map_err(|m| fail_at(self.el, format!("{name}: {m}"))),
        }
    }
    fn vec(&self, name: &str) -> Result<Option<Vec3>, Fail> {
        Ok(self.nums(name, 3)?.map(|v| vec3(&v)))
    }
}

/// The placement `pos` + orientation of an element (MuJoCo's conversions).
fn placement(a: &Attrs, c: &Compiler) -> Result<Iso3, Fail> {
    let pos = a.vec("pos")?.unwrap_or_else(Vec3::zeros);
    Ok(iso(pos, orientation(a, c)?))
}

fn orientation(a: &Attrs, c: &Compiler) -> Result<Quat, Fail> {
    let given: Vec<&str> = ORIENTATIONS
        .iter()
        .copied()
        .filter(|k| a.get(k).is_some())
        .collect();
    if given.len() > 1 {
        return Err(Fail::Structure(
            a.el.file,
            format!(
                "line {}: <{}> has several orientations ({}); MuJoCo takes one",
                a.el.line,
                a.el.tag,
                given.join(", ")
            ),
        ));
    }
    let angle = |x: Real| {
        if c.degree {
            x * std::f64::consts::PI / 180.0
        } else {
            x
        }
    };
    let bad = |what: &str| fail_at(a.el, format!("{what} has zero length"));
    Ok(match given.first().copied() {
        None => Quat::identity(),
        Some("quat") => {
            let v = a.nums("quat", 4)?.expect("present");
            let q = na::Quaternion::new(v[0], v[1], v[2], v[3]);
            if q.norm() < 1e-12 {
                return Err(bad("quat"));
            }
            Quat::from_quaternion(q)
        }
        Some("axisangle") => {
            let v = a.nums("axisangle", 4)?.expect("present");
            axis_angle(&vec3(&v), angle(v[3])).ok_or_else(|| bad("the axis of axisangle"))?
        }
        Some("euler") => {
            let v = a.nums("euler", 3)?.expect("present");
            let mut q = Quat::identity();
            for (i, &s) in c.eulerseq.iter().enumerate() {
                let axis = match s.to_ascii_lowercase() {
                    b'x' => Vec3::x_axis(),
                    b'y' => Vec3::y_axis(),
                    _ => Vec3::z_axis(),
                };
                let r = Quat::from_axis_angle(&axis, angle(v[i]));
                // Lower case: axes that move with the frame; upper case: fixed axes.
                q = if s.is_ascii_lowercase() { q * r } else { r * q };
            }
            q
        }
        Some("xyaxes") => {
            let v = a.nums("xyaxes", 6)?.expect("present");
            let x = vec3(&v[..3]);
            let y = vec3(&v[3..]);
            let xn = x.norm();
            if xn < 1e-12 {
                return Err(bad("the x axis of xyaxes"));
            }
            let x = x / xn;
            let y = y - x * x.dot(&y);
            let yn = y.norm();
            if yn < 1e-12 {
                return Err(fail_at(
                    a.el,
                    "xyaxes: the y axis is zero or parallel to the x axis",
                ));
            }
            let y = y / yn;
            let z = x.cross(&y);
            let m = na::Matrix3::from_columns(&[x, y, z]);
            Quat::from_rotation_matrix(&na::Rotation3::from_matrix_unchecked(m))
        }
        Some(_) => {
            let v = a.vec("zaxis")?.expect("present");
            z_to(&v).ok_or_else(|| bad("zaxis"))?
        }
    })
}

/// The smallest rotation taking the z axis to `v` (MuJoCo's `zaxis`).
fn z_to(v: &Vec3) -> Option<Quat> {
    let n = v.norm();
    if n.is_nan() || n <= 1e-12 {
        return None;
    }
    let v = v / n;
    let axis = Vec3::z().cross(&v);
    let s = axis.norm();
    let ang = s.atan2(v.z);
    let axis = if s < 1e-10 { Vec3::x() } else { axis / s };
    Some(Quat::from_axis_angle(&na::Unit::new_unchecked(axis), ang))
}

/// Where a body's frame is: moving with a sinew joint (or fixed in the world) at an offset.
#[derive(Clone)]
struct Anchor {
    joint: Option<String>,
    offset: Iso3,
}

/// Counts of what the model ignores.
#[derive(Default)]
struct Ignored {
    counts: HashMap<String, usize>,
    notes: Vec<String>,
}

impl Ignored {
    fn count(&mut self, what: &str) {
        *self.counts.entry(what.to_string()).or_default() += 1;
    }
}

/// The walk over the bodies.
struct Walk {
    c: Compiler,
    d: Defaults,
    b: ModelBuilder,
    /// Names taken in the model.
    used: HashSet<String>,
    /// Names reserved for bodies and explicitly named joints.
    bodies: HashSet<String>,
    joint_names: HashSet<String>,
    anchors: HashMap<String, Anchor>,
    joints: Vec<(String, String, Real)>,
    renamed: Vec<(String, String)>,
    ignored: Ignored,
    counter: [usize; 3],
    /// Site name in the file -> its frame.
    sites: HashMap<String, String>,
}

const BODY_MAKERS: [&str; 5] = ["replicate", "attach", "composite", "flexcomp", "flex"];

impl Walk {
    /// A free name for an element of kind `kind` named `name` (or unnamed: `kind<i>`).
    fn name(&mut self, kind: &str, name: Option<&str>, index: usize) -> String {
        let (base, generated) = match name {
            Some(n) if !n.is_empty() => (n.to_string(), false),
            _ => (format!("{kind}{index}"), true),
        };
        // Bodies keep their names, then named joints; generated names avoid both.
        let clash = |s: &Self, n: &str| {
            s.used.contains(n)
                || ((kind != "body" || generated) && s.bodies.contains(n))
                || ((kind != "body" && kind != "joint" || generated) && s.joint_names.contains(n))
        };
        let mut out = base.clone();
        while clash(self, &out) {
            out.push('_');
            out.push_str(kind);
        }
        if out != base {
            self.renamed.push((format!("{kind} '{base}'"), out.clone()));
        }
        self.used.insert(out.clone());
        out
    }

    fn attrs<'e>(&self, el: &'e Element, class: &str) -> Result<Attrs<'e>, Fail> {
        Ok(Attrs {
            el,
            list: self.d.resolve(el, class)?,
        })
    }

    /// The children of a body (or of a `<frame>` in it, `within` its placement in the body).
    #[allow(clippy::too_many_arguments)]
    fn contents(
        &mut self,
        el: &Element,
        anchor: &Anchor,
        within: Iso3,
        world: Option<Iso3>,
        class: &str,
        depth: usize,
    ) -> Result<(), Fail> {
        let in_body = el.tag == "body";
        for c in &el.children {
            match c.tag.as_str() {
                "joint" | "freejoint" if in_body => {}
                "body" => {
                    let local = placement(&self.attrs(c, class)?, &self.c)?;
                    let here = Anchor {
                        joint: anchor.joint.clone(),
                        offset: anchor.offset * within * local,
                    };
                    self.body(c, here, world.map(|w| w * within * local), class, depth + 1)?;
                }
                "frame" => {
                    let f = placement(&self.attrs(c, class)?, &self.c)?;
                    let cls = c.attr("childclass").unwrap_or(class).to_string();
                    if !self.d.classes.contains_key(&cls) {
                        return Err(structure_at(
                            c,
                            format!("childclass '{}' does not exist", clip(&cls)),
                        ));
                    }
                    if depth > MAX_DEPTH {
                        return Err(structure_at(
                            c,
                            format!("bodies and frames nested more than {MAX_DEPTH} deep"),
                        ));
                    }
                    self.contents(c, anchor, within * f, world, &cls, depth + 1)?;
                }
                "site" => {
                    let a = self.attrs(c, class)?;
                    let local = match a.nums("fromto", 6)? {
                        Some(v) => {
                            let (p, q) = (vec3(&v[..3]), vec3(&v[3..]));
                            let r = z_to(&(q - p)).unwrap_or_else(Quat::identity);
                            iso((p + q) / 2.0, r)
                        }
                        None => placement(&a, &self.c)?,
                    };
                    self.counter[2] += 1;
                    let name = self.name("site", c.attr("name"), self.counter[2] - 1);
                    if let Some(n) = c.attr("name") {
                        self.sites.insert(n.to_string(), name.clone());
                    }
                    self.b.frame(
                        &name,
                        anchor.joint.as_deref(),
                        anchor.offset * within * local,
                    );
                }
                "joint" | "freejoint" => {
                    return Err(structure_at(
                        c,
                        "a joint must be in a <body> (not in a <frame> or the world body)",
                    ));
                }
                t if BODY_MAKERS.contains(&t) => {
                    return Err(structure_at(
                        c,
                        format!(
                            "<{t}> (which makes bodies) is not supported; expand the model with MuJoCo first"
                        ),
                    ));
                }
                "geom" => self.ignored.count("geoms (geometry)"),
                "inertial" => self.ignored.count("inertial elements"),
                "camera" => self.ignored.count("cameras"),
                "light" => self.ignored.count("lights"),
                other => self.ignored.count(&format!("<{other}> elements in bodies")),
            }
        }
        Ok(())
    }

    fn body(
        &mut self,
        el: &Element,
        before: Anchor,
        world: Option<Iso3>,
        class: &str,
        depth: usize,
    ) -> Result<(), Fail> {
        if depth > MAX_DEPTH {
            return Err(structure_at(
                el,
                format!("bodies nested more than {MAX_DEPTH} deep"),
            ));
        }
        let class = el.attr("childclass").unwrap_or(class).to_string();
        if !self.d.classes.contains_key(&class) {
            return Err(structure_at(
                el,
                format!("childclass '{}' does not exist", clip(&class)),
            ));
        }
        self.counter[0] += 1;
        let name = self.name("body", el.attr("name"), self.counter[0]);
        if el.attr("mocap") == Some("true") {
            self.ignored.notes.push(format!(
                "body '{name}' is a mocap body: fixed where the file places it"
            ));
        }
        let mut cur = before;
        let joints: Vec<&Element> = el
            .children
            .iter()
            .filter(|c| c.tag == "joint" || c.tag == "freejoint")
            .collect();
        for j in &joints {
            let a = if j.tag == "freejoint" {
                Attrs {
                    el: j,
                    list: j.attrs.clone(),
                }
            } else {
                self.attrs(j, &class)?
            };
            let ty = if j.tag == "freejoint" {
                "free"
            } else {
                a.get("type").unwrap_or("hinge")
            };
            self.counter[1] += 1;
            let jname = self.name("joint", j.attr("name"), self.counter[1] - 1);
            let file_name = j.attr("name").unwrap_or("").to_string();
            match ty {
                "free" => {
                    let Some(w) = world else {
                        return Err(structure_at(
                            j,
                            format!(
                                "the free joint '{jname}' is in a body that moves with its parent; a free joint must be at the top of the tree"
                            ),
                        ));
                    };
                    if joints.len() > 1 {
                        return Err(structure_at(
                            j,
                            format!(
                                "body '{name}' has a free joint and other joints; a free joint must be its body's only joint"
                            ),
                        ));
                    }
                    self.b.joint(&jname, None, JointKind::Free, w);
                    self.joints.push((file_name, jname.clone(), 0.0));
                    cur = Anchor {
                        joint: Some(jname),
                        offset: Iso3::identity(),
                    };
                }
                "hinge" | "slide" | "ball" => {
                    let pos = a.vec("pos")?.unwrap_or_else(Vec3::zeros);
                    let axis = a.vec("axis")?.unwrap_or_else(Vec3::z);
                    let to_rad = |x: Real| {
                        if self.c.degree && ty == "hinge" {
                            x * std::f64::consts::PI / 180.0
                        } else {
                            x
                        }
                    };
                    let reference = if ty == "ball" {
                        0.0
                    } else {
                        to_rad(a.nums("ref", 1)?.map_or(0.0, |v| v[0]))
                    };
                    let range = a.nums("range", 2)?;
                    let limited = match a.get("limited").unwrap_or("auto") {
                        "true" => true,
                        "false" => false,
                        "auto" => {
                            if !self.c.autolimits && range.is_some() {
                                return Err(structure_at(
                                    j,
                                    format!(
                                        "joint '{jname}' has a range but limited=\"auto\" while <compiler autolimits=\"false\">; say limited=\"true\" or \"false\""
                                    ),
                                ));
                            }
                            range.is_some()
                        }
                        v => {
                            return Err(fail_at(
                                j,
                                format!(
                                    "limited must be 'true', 'false' or 'auto', got '{}'",
                                    clip(v)
                                ),
                            ));
                        }
                    };
                    let kind = match ty {
                        "hinge" => JointKind::Revolute {
                            axis: unit(j, &jname, axis)?,
                        },
                        "slide" => JointKind::Prismatic {
                            axis: unit(j, &jname, axis)?,
                        },
                        _ => JointKind::Spherical,
                    };
                    let limit = if !limited {
                        JointLimit::None
                    } else if ty == "ball" {
                        self.ignored.notes.push(format!("the range of ball joint '{jname}' (a cone; sinew's limits cannot express it)"));
                        JointLimit::None
                    } else {
                        let r = range.unwrap_or_else(|| vec![0.0, 0.0]);
                        let (lo, hi) = (to_rad(r[0]) - reference, to_rad(r[1]) - reference);
                        if lo > hi {
                            return Err(structure_at(
                                j,
                                format!("joint '{jname}': range {} {} is not ordered", r[0], r[1]),
                            ));
                        }
                        JointLimit::Range {
                            lower: lo,
                            upper: hi,
                        }
                    };
                    let place = cur.offset * Iso3::translation(pos.x, pos.y, pos.z);
                    self.b
                        .joint_with_limit(&jname, cur.joint.as_deref(), kind, place, limit);
                    self.joints.push((file_name, jname.clone(), reference));
                    cur = Anchor {
                        joint: Some(jname),
                        offset: Iso3::translation(-pos.x, -pos.y, -pos.z),
                    };
                }
                other => {
                    return Err(structure_at(
                        j,
                        format!(
                            "joint '{jname}' has the unknown type '{}' (hinge, slide, ball or free)",
                            clip(other)
                        ),
                    ));
                }
            }
        }
        self.b.frame(&name, cur.joint.as_deref(), cur.offset);
        self.anchors.insert(name.clone(), cur.clone());
        let world = if cur.joint.is_none() { world } else { None };
        self.contents(el, &cur, Iso3::identity(), world, &class, depth)
    }
}

fn unit(el: &Element, name: &str, v: Vec3) -> Result<UnitVec3, Fail> {
    let n = v.norm();
    if n.is_nan() || n <= 1e-12 {
        return Err(structure_at(
            el,
            format!("joint '{name}': the axis has zero length"),
        ));
    }
    Ok(UnitVec3::new_normalize(v / v.amax()))
}

/// Collects the body and explicit joint and site names (bodies must be unique).
fn collect_names(
    el: &Element,
    bodies: &mut HashSet<String>,
    joints: &mut HashSet<String>,
    depth: usize,
) -> Result<(), Fail> {
    if depth > MAX_DEPTH + 8 {
        return Err(structure_at(
            el,
            format!("bodies nested more than {MAX_DEPTH} deep"),
        ));
    }
    for c in &el.children {
        match c.tag.as_str() {
            "body" => {
                if let Some(n) = c.attr("name")
                    && !bodies.insert(n.to_string())
                {
                    return Err(structure_at(
                        c,
                        format!("two bodies are named '{}'", clip(n)),
                    ));
                }
                collect_names(c, bodies, joints, depth + 1)?;
            }
            "frame" => collect_names(c, bodies, joints, depth + 1)?,
            "joint" | "freejoint" => {
                if let Some(n) = c.attr("name")
                    && !joints.insert(n.to_string())
                {
                    return Err(structure_at(
                        c,
                        format!("two joints are named '{}'", clip(n)),
                    ));
                }
            }
            _ => {}
        }
    }
    Ok(())
}

pub(crate) fn build(
    mut root: Element,
    files: &mut Files,
    stem: Option<String>,
) -> Result<MjcfLoad, Fail> {
    if root.tag != "mujoco" {
        let hint = match root.tag.as_str() {
            "robot" => " (this looks like a URDF file)",
            "sdf" => " (this looks like an SDF file)",
            _ => "",
        };
        return Err(Fail::Parse(
            0,
            format!(
                "line {}: the root element is <{}>, not <mujoco>{hint}",
                root.line,
                clip(&root.tag)
            ),
        ));
    }
    expand(&mut root, files)?;
    let c = compiler(&root)?;
    let d = Defaults::read(&root)?;
    let mut bodies = HashSet::new();
    let mut joint_names = HashSet::new();
    bodies.insert("world".to_string());
    for wb in root.children.iter().filter(|e| e.tag == "worldbody") {
        collect_names(wb, &mut bodies, &mut joint_names, 0)?;
    }
    let name = root
        .attr("model")
        .filter(|n| !n.is_empty())
        .map(str::to_string)
        .or(stem)
        .unwrap_or_else(|| "mjcf".into());
    let mut w = Walk {
        c,
        d,
        b: ModelBuilder::new(name),
        used: HashSet::new(),
        bodies,
        joint_names,
        anchors: HashMap::new(),
        joints: Vec::new(),
        renamed: Vec::new(),
        ignored: Ignored::default(),
        counter: [0; 3],
        sites: HashMap::new(),
    };
    w.used.insert("world".into());
    w.b.frame("world", None, Iso3::identity());
    let world_anchor = Anchor {
        joint: None,
        offset: Iso3::identity(),
    };
    w.anchors.insert("world".into(), world_anchor.clone());
    for wb in root.children.iter().filter(|e| e.tag == "worldbody") {
        w.contents(
            wb,
            &world_anchor,
            Iso3::identity(),
            Some(Iso3::identity()),
            "main",
            0,
        )?;
    }
    // Equality constraints: frames now, targets after the model is built.
    let mut pending = Vec::new();
    let mut eq_index = 0;
    for sec in root.children.iter().filter(|e| e.tag == "equality") {
        for e in &sec.children {
            eq_index += 1;
            let a = w.attrs(e, "main")?;
            match e.tag.as_str() {
                "connect" | "weld" => {}
                other => {
                    w.ignored.count(&format!("<equality> {other} constraints"));
                    continue;
                }
            }
            if let Some(v) = a.get("active")
                && !boolean(e, "active", v)?
            {
                w.ignored
                    .notes
                    .push(format!("the inactive {} at line {}", e.tag, e.line));
                continue;
            }
            let cname = match e.attr("name") {
                Some(n) if !n.is_empty() => n.to_string(),
                _ => format!("{}{}", e.tag, eq_index - 1),
            };
            pending.push(equality(&mut w, e, &a, &cname)?);
        }
    }
    for (tag, what) in [
        ("actuator", "actuators"),
        ("sensor", "sensors"),
        ("tendon", "tendons"),
        ("contact", "contact pairs and exclusions"),
        ("keyframe", "keyframes"),
        ("asset", "assets"),
    ] {
        let n: usize = root
            .children
            .iter()
            .filter(|e| e.tag == tag)
            .map(|e| e.children.len())
            .sum();
        if n > 0 {
            w.ignored.counts.insert(what.to_string(), n);
        }
    }
    for e in &root.children {
        if !matches!(
            e.tag.as_str(),
            "worldbody"
                | "default"
                | "compiler"
                | "equality"
                | "actuator"
                | "sensor"
                | "tendon"
                | "contact"
                | "keyframe"
                | "asset"
        ) {
            w.ignored.count(&format!("<{}> sections", e.tag));
        }
    }
    let Walk {
        b,
        joints,
        renamed,
        ignored,
        ..
    } = w;
    let model = b.finish().map_err(Fail::Model)?;
    let mut ws = Workspace::new(&model);
    fk_trusted(&model, &model.neutral(), &mut ws);
    let id = |n: &str| model.frame(n).expect("a frame added above");
    let closures = pending
        .into_iter()
        .map(|p| {
            let (a, b) = (id(&p.a), id(&p.b));
            let rel = ws.frame_pose(&model, b).inverse() * ws.frame_pose(&model, a);
            let target = match (p.kind, p.relpose) {
                (ClosureKind::Point, _) => RelativeTarget::Point(rel.translation.vector),
                (_, Some(x)) => RelativeTarget::Pose(x),
                _ => RelativeTarget::Pose(rel),
            };
            Closure {
                name: p.name,
                kind: p.kind,
                bodies: p.bodies,
                parts: vec![ClosurePart {
                    frame: a,
                    relative_to: b,
                    target,
                }],
            }
        })
        .collect();
    let joints = joints
        .into_iter()
        .map(|(name, sinew, reference)| MjcfJoint {
            name,
            joint: model.joint_id(&sinew).expect("a joint added above"),
            reference,
        })
        .collect();
    let mut notes: Vec<String> = ignored
        .counts
        .iter()
        .map(|(k, n)| format!("{n} {k}"))
        .collect();
    notes.sort();
    notes.extend(ignored.notes);
    Ok(MjcfLoad {
        model,
        closures,
        joints,
        renamed,
        ignored: notes,
        files: files.paths(),
    })
}

/// An equality constraint before the model is built: frame `a` held on frame `b`.
struct Pending {
    name: String,
    kind: ClosureKind,
    bodies: [String; 2],
    a: String,
    b: String,
    relpose: Option<Iso3>,
}

fn equality(w: &mut Walk, e: &Element, a: &Attrs, cname: &str) -> Result<Pending, Fail> {
    let kind = if e.tag == "connect" {
        ClosureKind::Point
    } else {
        ClosureKind::Weld
    };
    let frame_of = |w: &Walk, attr: &str, what: &str| -> Result<Option<String>, Fail> {
        match a.get(attr) {
            None => Ok(None),
            Some(n) => {
                let known = if what == "body" {
                    w.anchors.contains_key(n)
                } else {
                    true
                };
                if !known {
                    return Err(structure_at(
                        e,
                        format!("{} '{cname}': {attr} '{}' is not a body", e.tag, clip(n)),
                    ));
                }
                Ok(Some(n.to_string()))
            }
        }
    };
    if let (Some(s1), Some(s2)) = (a.get("site1"), a.get("site2")) {
        let find = |s: &str| -> Result<String, Fail> {
            w.sites.get(s).cloned().ok_or_else(|| {
                structure_at(
                    e,
                    format!("{} '{cname}': '{}' is not a site", e.tag, clip(s)),
                )
            })
        };
        let (f1, f2) = (find(s1)?, find(s2)?);
        let target = if kind == ClosureKind::Point {
            None
        } else {
            Some(Iso3::identity())
        };
        return Ok(Pending {
            name: cname.into(),
            kind,
            bodies: [s1.into(), s2.into()],
            a: f1,
            b: f2,
            relpose: target,
        });
    }
    let Some(b1) = frame_of(w, "body1", "body")? else {
        return Err(structure_at(
            e,
            format!("{} '{cname}' needs body1 (or site1 and site2)", e.tag),
        ));
    };
    let b2 = frame_of(w, "body2", "body")?.unwrap_or_else(|| "world".into());
    if kind == ClosureKind::Point {
        let Some(anchor) = a.vec("anchor")? else {
            return Err(structure_at(
                e,
                format!("connect '{cname}' needs an anchor"),
            ));
        };
        let an = w.anchors[&b1].clone();
        let fname = w.name("connect", Some(cname), 0);
        w.b.frame(
            &fname,
            an.joint.as_deref(),
            an.offset * Iso3::translation(anchor.x, anchor.y, anchor.z),
        );
        return Ok(Pending {
            name: cname.into(),
            kind,
            bodies: [b1, b2.clone()],
            a: fname,
            b: b2,
            relpose: None,
        });
    }
    let relpose = match a.nums("relpose", 7)? {
        Some(v) if v[3..].iter().any(|x| *x != 0.0) => {
            let q = na::Quaternion::new(v[3], v[4], v[5], v[6]);
            Some(iso(vec3(&v), Quat::from_quaternion(q)))
        }
        _ => None,
    };
    // body2 held at relpose in body1's frame.
    Ok(Pending {
        name: cname.into(),
        kind,
        bodies: [b1.clone(), b2.clone()],
        a: b2,
        b: b1,
        relpose,
    })
}
