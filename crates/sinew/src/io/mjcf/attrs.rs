//! MJCF attributes: `<compiler>` settings, `<default>` classes, and placements and
//! orientations as MuJoCo reads them.

use crate::io::xml::{Element, Fail, axis_angle, clip, iso, numbers, parse_at, structure_at, vec3};
use crate::math::{Iso3, Quat, Real, Vec3};
use crate::model::MAX_DEPTH;
use nalgebra as na;
use std::collections::{HashMap, HashSet};

/// `<compiler>` settings.
pub(super) struct Compiler {
    pub(super) degree: bool,
    pub(super) eulerseq: [u8; 3],
    pub(super) autolimits: bool,
}

pub(super) fn compiler(root: &Element) -> Result<Compiler, Fail> {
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
                    return Err(parse_at(
                        el,
                        format!("angle must be 'degree' or 'radian', got '{}'", clip(a)),
                    ));
                }
            };
        }
        if let Some(s) = el.attr("eulerseq") {
            let b = s.as_bytes();
            if b.len() != 3 || !b.iter().all(|c| b"xyzXYZ".contains(c)) {
                return Err(parse_at(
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
            return Err(parse_at(
                el,
                "coordinate=\"global\" is not supported (MuJoCo removed it too)",
            ));
        }
    }
    Ok(c)
}

pub(super) fn boolean(el: &Element, name: &str, v: &str) -> Result<bool, Fail> {
    match v {
        "true" => Ok(true),
        "false" => Ok(false),
        _ => Err(parse_at(
            el,
            format!("{name} must be 'true' or 'false', got '{}'", clip(v)),
        )),
    }
}

/// Attributes that set an orientation: an element takes at most one.
const ORIENTATIONS: [&str; 5] = ["quat", "axisangle", "euler", "xyaxes", "zaxis"];

/// Attributes of one kind of element in a default class.
pub(super) type TagDefaults = HashMap<String, Vec<(String, String)>>;

/// The default classes, each with its attributes resolved through its parents.
pub(super) struct Defaults {
    pub(super) classes: HashMap<String, TagDefaults>,
    /// Attribute values held by all classes together (bounded by [`MAX_DEFAULT_VALUES`]).
    pub(super) held: usize,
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
    pub(super) fn read(root: &Element) -> Result<Defaults, Fail> {
        let mut d = Defaults {
            classes: HashMap::new(),
            held: 0,
        };
        d.classes.insert("main".into(), TagDefaults::new());
        for el in root.children.iter().filter(|e| e.tag == "default") {
            let name = el.attr("class").unwrap_or("main");
            if name != "main" {
                return Err(parse_at(el, "a top-level <default> is the class 'main'"));
            }
            d.class(el, "main", None, 0)?;
        }
        Ok(d)
    }

    pub(super) fn class(
        &mut self,
        el: &Element,
        name: &str,
        parent: Option<&str>,
        depth: usize,
    ) -> Result<(), Fail> {
        if depth > MAX_DEPTH {
            return Err(parse_at(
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
            return Err(parse_at(
                el,
                format!("the default classes hold more than {MAX_DEFAULT_VALUES} attribute values"),
            ));
        }
        self.classes.insert(name.to_string(), tags);
        for c in el.children.iter().filter(|c| c.tag == "default") {
            let Some(child) = c.attr("class") else {
                return Err(parse_at(c, "a nested <default> needs a class name"));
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
    pub(super) fn resolve(
        &self,
        el: &Element,
        childclass: &str,
    ) -> Result<Vec<(String, String)>, Fail> {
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
pub(super) struct Attrs<'a> {
    pub(super) el: &'a Element,
    pub(super) list: Vec<(String, String)>,
}

impl Attrs<'_> {
    pub(super) fn get(&self, name: &str) -> Option<&str> {
        self.list
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
    pub(super) fn nums(&self, name: &str, n: usize) -> Result<Option<Vec<Real>>, Fail> {
        match self.get(name) {
            None => Ok(None),
            Some(v) => numbers(v, n)
                .map(Some)
                .map_err(|m| parse_at(self.el, format!("{name}: {m}"))),
        }
    }
    pub(super) fn vec(&self, name: &str) -> Result<Option<Vec3>, Fail> {
        Ok(self.nums(name, 3)?.map(|v| vec3(&v)))
    }
}

/// The placement `pos` + orientation of an element (MuJoCo's conversions).
pub(super) fn placement(a: &Attrs, c: &Compiler) -> Result<Iso3, Fail> {
    let pos = a.vec("pos")?.unwrap_or_else(Vec3::zeros);
    Ok(iso(pos, orientation(a, c)?))
}

pub(super) fn orientation(a: &Attrs, c: &Compiler) -> Result<Quat, Fail> {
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
    let bad = |what: &str| parse_at(a.el, format!("{what} has zero length"));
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
                return Err(parse_at(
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
pub(super) fn z_to(v: &Vec3) -> Option<Quat> {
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
