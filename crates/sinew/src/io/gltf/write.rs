//! Writing glTF: an edited clip back into the file it came from, or any model and clip as a new
//! GLB.

use super::GltfFile;
use crate::kinematics::{Workspace, fk_trusted, joint_motion_at};
use crate::math::{Iso3, Quat, Real, Vec3};
use crate::model::config::quat_at;
use crate::model::{JointKind, Model};
use base64::Engine as _;
use serde_json::{Value, json};
use std::collections::HashSet;

/// Why frames could not be written as glTF.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GltfWriteError {
    /// A frame of the wrong length.
    #[error("frame {frame} has {len} values where the model has {nq}")]
    FrameLength {
        /// The frame.
        frame: usize,
        /// Its length.
        len: usize,
        /// The model's configuration length.
        nq: usize,
    },
    /// A value that is not finite (or beyond what 32-bit floats hold).
    #[error("frame {frame}: joint '{joint}' has a value that is not finite as a 32-bit float")]
    NotFinite {
        /// The frame.
        frame: usize,
        /// The joint.
        joint: String,
    },
    /// The frame time is not a positive finite number.
    #[error("the frame time must be a positive number of seconds, got {0}")]
    FrameTime(Real),
    /// The data would not fit a GLB file (4 GB).
    #[error("the file would be larger than the 4 GB a GLB file can hold")]
    TooLarge,
}

/// Binary data being assembled: 4-byte aligned float arrays, with their buffer views and
/// accessors.
struct Bin {
    bytes: Vec<u8>,
    /// Offset of `bytes` in its buffer.
    base: usize,
    buffer: usize,
    views: Vec<Value>,
    accessors: Vec<Value>,
    /// Index of the first new view and accessor in the document.
    first_view: usize,
    first_accessor: usize,
}

impl Bin {
    fn new(buffer: usize, base: usize, first_view: usize, first_accessor: usize) -> Bin {
        Bin {
            bytes: Vec::new(),
            base,
            buffer,
            views: Vec::new(),
            accessors: Vec::new(),
            first_view,
            first_accessor,
        }
    }

    /// Adds `values` (`count` elements of type `ty`) and returns the accessor index.
    fn floats(&mut self, values: &[f32], ty: &str, minmax: bool) -> usize {
        let comps = match ty {
            "SCALAR" => 1,
            "VEC3" => 3,
            "VEC4" => 4,
            _ => 16,
        };
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let offset = self.base + self.bytes.len();
        for v in values {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
        self.views.push(json!({
            "buffer": self.buffer,
            "byteOffset": offset,
            "byteLength": values.len() * 4,
        }));
        let mut acc = json!({
            "bufferView": self.first_view + self.views.len() - 1,
            "componentType": 5126,
            "count": values.len() / comps,
            "type": ty,
        });
        if minmax {
            let mut lo = vec![f32::INFINITY; comps];
            let mut hi = vec![f32::NEG_INFINITY; comps];
            for e in values.chunks_exact(comps) {
                for c in 0..comps {
                    lo[c] = lo[c].min(e[c]);
                    hi[c] = hi[c].max(e[c]);
                }
            }
            acc["min"] = json!(lo);
            acc["max"] = json!(hi);
        }
        self.accessors.push(acc);
        self.first_accessor + self.accessors.len() - 1
    }
}

fn check_frames(model: &Model, frames: &[Vec<Real>], dt: Real) -> Result<(), GltfWriteError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(GltfWriteError::FrameTime(dt));
    }
    for (f, q) in frames.iter().enumerate() {
        if q.len() != model.nq() {
            return Err(GltfWriteError::FrameLength {
                frame: f,
                len: q.len(),
                nq: model.nq(),
            });
        }
        for j in model.joints() {
            let vals = &q[j.q_index..j.q_index + j.kind.nq()];
            if vals
                .iter()
                .any(|v| !(v.is_finite() && v.abs() < f32::MAX as Real))
            {
                return Err(GltfWriteError::NotFinite {
                    frame: f,
                    joint: j.name.clone(),
                });
            }
        }
    }
    Ok(())
}

fn f3(v: &Vec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn f4(r: &Quat) -> [f32; 4] {
    let c = r.coords;
    [c.x as f32, c.y as f32, c.z as f32, c.w as f32]
}

/// Key times `start + k dt`.
fn times(n: usize, start: Real, dt: Real) -> Vec<f32> {
    (0..n).map(|k| (start + k as Real * dt) as f32).collect()
}

/// Rotation keys with each quaternion on the side of the one before (continuous).
fn continuous(keys: impl Iterator<Item = Quat>) -> Vec<f32> {
    let mut out = Vec::new();
    let mut prev: Option<[f32; 4]> = None;
    for r in keys {
        let mut q = f4(&r);
        if let Some(p) = prev
            && (0..4).map(|i| p[i] * q[i]).sum::<f32>() < 0.0
        {
            q = q.map(|v| -v);
        }
        out.extend_from_slice(&q);
        prev = Some(q);
    }
    out
}

/// The GLB container of a JSON chunk and an optional binary chunk.
fn glb(json: &[u8], bin: Option<&[u8]>) -> Result<Vec<u8>, GltfWriteError> {
    let pad = |n: usize| (4 - n % 4) % 4;
    let jlen = json.len() + pad(json.len());
    let blen = bin.map_or(0, |b| b.len() + pad(b.len()));
    let total = 12 + 8 + jlen + if bin.is_some() { 8 + blen } else { 0 };
    let total32 = u32::try_from(total).map_err(|_| GltfWriteError::TooLarge)?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(jlen as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json);
    out.extend(std::iter::repeat_n(b' ', pad(json.len())));
    if let Some(b) = bin {
        out.extend_from_slice(&(blen as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(b);
        out.extend(std::iter::repeat_n(0u8, pad(b.len())));
    }
    Ok(out)
}

fn data_uri(bytes: &[u8]) -> String {
    format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

/// Writes `model` and its `frames` (seconds per frame `frame_time`) as a new GLB file: one node
/// per joint (its rest placement as translation and rotation) and per frame of the model (a
/// child node of its joint), a skin of the joint nodes (inverse bind matrices of the rest pose),
/// and, when there are frames, one animation named `name` of `LINEAR` samplers: a rotation
/// channel for every joint that turns and a translation channel for every joint that
/// translates, one key per frame. No mesh.
pub fn write_new(
    model: &Model,
    frames: &[Vec<Real>],
    frame_time: Real,
    name: &str,
) -> Result<Vec<u8>, GltfWriteError> {
    check_frames(model, frames, frame_time)?;
    let nj = model.joints().len();
    let own: HashSet<usize> = (0..nj)
        .map(|j| model.joint_frame_at(crate::model::JointId(j)).0)
        .collect();
    let mut nodes: Vec<Value> = Vec::new();
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); nj];
    let mut roots = Vec::new();
    let node_of = |p: &Iso3, name: &str| {
        json!({
            "name": name,
            "translation": f3(&p.translation.vector),
            "rotation": f4(&p.rotation),
        })
    };
    for (j, joint) in model.joints().iter().enumerate() {
        nodes.push(node_of(&joint.parent_from_joint, &joint.name));
        match joint.parent {
            Some(p) => children[p.0].push(j),
            None => roots.push(j),
        }
    }
    for (f, fr) in model.frames().iter().enumerate() {
        if own.contains(&f) {
            continue;
        }
        let k = nodes.len();
        nodes.push(node_of(&fr.joint_from_frame, &fr.name));
        match fr.joint {
            Some(j) => children[j.0].push(k),
            None => roots.push(k),
        }
    }
    for (j, c) in children.iter().enumerate() {
        if !c.is_empty() {
            nodes[j]["children"] = json!(c);
        }
    }
    let mut bin = Bin::new(0, 0, 0, 0);
    // Inverse bind matrices of the rest (neutral) pose.
    let mut ws = Workspace::new(model);
    fk_trusted(model, &model.neutral(), &mut ws);
    let mut ibm = Vec::with_capacity(16 * nj);
    for j in 0..nj {
        let m = ws.world_from_joint[j].inverse().to_homogeneous();
        ibm.extend(m.as_slice().iter().map(|v| *v as f32));
    }
    let ibm_acc = bin.floats(&ibm, "MAT4", false);
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "sinew"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "skins": [{
            "joints": (0..nj).collect::<Vec<_>>(),
            "inverseBindMatrices": ibm_acc,
            "skeleton": roots[0],
        }],
    });
    if !frames.is_empty() {
        let input = bin.floats(&times(frames.len(), 0.0, frame_time), "SCALAR", true);
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        for (j, joint) in model.joints().iter().enumerate() {
            let (turns, moves) = match joint.kind {
                JointKind::Fixed => (false, false),
                JointKind::Revolute { .. } | JointKind::Spherical => (true, false),
                JointKind::Prismatic { .. } => (false, true),
                JointKind::Free => (true, true),
            };
            let local = |q: &Vec<Real>| {
                joint.parent_from_joint * joint_motion_at(&joint.kind, &q[joint.q_index..])
            };
            if moves {
                let out: Vec<f32> = frames
                    .iter()
                    .flat_map(|q| f3(&local(q).translation.vector))
                    .collect();
                let acc = bin.floats(&out, "VEC3", false);
                channels.push(json!({"sampler": samplers.len(), "target": {"node": j, "path": "translation"}}));
                samplers.push(json!({"input": input, "output": acc, "interpolation": "LINEAR"}));
            }
            if turns {
                let out = continuous(frames.iter().map(|q| local(q).rotation));
                let acc = bin.floats(&out, "VEC4", false);
                channels.push(
                    json!({"sampler": samplers.len(), "target": {"node": j, "path": "rotation"}}),
                );
                samplers.push(json!({"input": input, "output": acc, "interpolation": "LINEAR"}));
            }
        }
        if !channels.is_empty() {
            doc["animations"] = json!([{"name": name, "channels": channels, "samplers": samplers}]);
        }
    }
    doc["buffers"] = json!([{"byteLength": bin.bytes.len()}]);
    doc["bufferViews"] = Value::Array(bin.views);
    doc["accessors"] = Value::Array(bin.accessors);
    let text = serde_json::to_vec(&doc).expect("a JSON value encodes");
    glb(&text, Some(&bin.bytes))
}

impl GltfFile {
    /// The file as read, with the clip's animation replaced by `frames` (added, named
    /// `sinew`, when the file had no animation); `glb` picks the container written. Everything
    /// else is kept: other animations, meshes, skins, materials, the JSON of every other object,
    /// and every buffer's bytes (a buffer that was a file beside the document is embedded as a
    /// `data:` URI, so the written file stands alone; image URIs are kept as they are). The
    /// replaced animation's scale, weight and non-joint channels are kept; its old keys stay in
    /// their buffers, unused. Keys start at the clip's start time, one per frame. One repair is
    /// made: a `byteStride` that glTF forbids (on buffer views of animation keys or inverse
    /// bind matrices) is removed where it equals the element size (so no data moves).
    pub fn write_edited(
        &self,
        frames: &[Vec<Real>],
        frame_time: Real,
        glb_out: bool,
    ) -> Result<Vec<u8>, GltfWriteError> {
        let model = &self.model;
        check_frames(model, frames, frame_time)?;
        let mut doc = self.original.json.clone();
        let orig = &self.original;
        let arr_len =
            |doc: &Value, k: &str| doc.get(k).and_then(Value::as_array).map_or(0, Vec::len);
        let (n_views, n_acc, n_buf) = (
            arr_len(&doc, "bufferViews"),
            arr_len(&doc, "accessors"),
            arr_len(&doc, "buffers"),
        );
        let declared_len: Vec<usize> = (0..n_buf)
            .map(|i| {
                doc["buffers"][i]["byteLength"]
                    .as_u64()
                    .map_or(0, |v| v as usize)
                    .min(orig.buffers[i].len())
            })
            .collect();
        let declared = |i: usize| declared_len[i];
        let into_bin = glb_out && orig.glb_bin;
        let mut bin = if into_bin {
            let base = declared(0).next_multiple_of(4);
            Bin::new(0, base, n_views, n_acc)
        } else {
            Bin::new(n_buf, 0, n_views, n_acc)
        };
        let start = self.start_time;
        let input = bin.floats(&times(frames.len(), start, frame_time), "SCALAR", true);
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        let mut written: HashSet<(usize, &'static str)> = HashSet::new();
        for (j, joint) in model.joints().iter().enumerate() {
            let jn = &self.joints[j];
            // Where the joint's rotation is in q, and whether it translates.
            let (ri, qt) = match joint.kind {
                JointKind::Spherical => (joint.q_index, false),
                JointKind::Free => (joint.q_index + 3, true),
                _ => continue,
            };
            let qr = |q: &Vec<Real>| quat_at(q, ri);
            if qt {
                let out: Vec<f32> = frames
                    .iter()
                    .flat_map(|q| {
                        let d =
                            Vec3::new(q[joint.q_index], q[joint.q_index + 1], q[joint.q_index + 2]);
                        f3(&(jn.rest_t + jn.rest_r * d / jn.scale_above))
                    })
                    .collect();
                let acc = bin.floats(&out, "VEC3", false);
                channels.push(json!({"sampler": samplers.len(), "target": {"node": jn.node, "path": "translation"}}));
                samplers.push(json!({"input": input, "output": acc, "interpolation": "LINEAR"}));
                written.insert((jn.node, "translation"));
            }
            let out = continuous(frames.iter().map(|q| jn.rest_r * qr(q)));
            let acc = bin.floats(&out, "VEC4", false);
            channels.push(
                json!({"sampler": samplers.len(), "target": {"node": jn.node, "path": "rotation"}}),
            );
            samplers.push(json!({"input": input, "output": acc, "interpolation": "LINEAR"}));
            written.insert((jn.node, "rotation"));
        }
        let skin_nodes: HashSet<usize> = self.joints.iter().map(|j| j.node).collect();
        let mut anim = json!({"name": "sinew"});
        if let Some(ai) = self.animation {
            let old = doc["animations"][ai].clone();
            // Keep the old animation's other properties and the channels not rewritten.
            if let Value::Object(m) = &old {
                for (k, v) in m {
                    if k != "channels" && k != "samplers" {
                        anim[k] = v.clone();
                    }
                }
            }
            if let (Some(chs), Some(sms)) = (old["channels"].as_array(), old["samplers"].as_array())
            {
                for ch in chs {
                    let node = ch["target"]["node"].as_u64().map(|v| v as usize);
                    let path = ch["target"]["path"].as_str().unwrap_or("");
                    // Rotations and translations of the skin's joints are the new keys.
                    let rewritten = node.is_some_and(|n| skin_nodes.contains(&n))
                        && (path == "rotation" || path == "translation");
                    if rewritten {
                        continue;
                    }
                    let Some(s) = ch["sampler"].as_u64().and_then(|s| sms.get(s as usize)) else {
                        continue;
                    };
                    let mut c = ch.clone();
                    c["sampler"] = json!(samplers.len());
                    channels.push(c);
                    samplers.push(s.clone());
                }
            }
        }
        anim["channels"] = Value::Array(channels);
        anim["samplers"] = Value::Array(samplers);
        // glTF forbids animating the TRS of a node given by a `matrix`: such a node's rest is
        // written as TRS instead (the same transform).
        let mut animated: Vec<usize> = written.iter().map(|(n, _)| *n).collect();
        animated.sort_unstable();
        animated.dedup();
        for n in animated {
            if let Some(node) = doc.get_mut("nodes").and_then(|v| v.get_mut(n)) {
                matrix_to_trs(node);
            }
        }
        match self.animation {
            Some(ai) => doc["animations"][ai] = anim,
            None => match doc.get_mut("animations").and_then(Value::as_array_mut) {
                Some(a) => a.push(anim),
                None => doc["animations"] = json!([anim]),
            },
        }
        drop_packed_strides(&mut doc);
        for v in std::mem::take(&mut bin.views) {
            push(&mut doc, "bufferViews", v);
        }
        for a in std::mem::take(&mut bin.accessors) {
            push(&mut doc, "accessors", a);
        }
        // Buffers: every old one's bytes kept; external files embedded.
        for i in 0..n_buf {
            let is_bin = i == 0 && orig.glb_bin;
            let uri = doc["buffers"][i]["uri"].as_str().map(str::to_string);
            let embed = match (&uri, is_bin) {
                (Some(u), _) if u.starts_with("data:") => false,
                (Some(_), _) => true,
                (None, true) => !glb_out,
                (None, false) => false,
            };
            if embed {
                doc["buffers"][i]["uri"] = json!(data_uri(&orig.buffers[i][..declared(i)]));
            }
        }
        let mut bin_chunk: Option<Vec<u8>> = None;
        if into_bin {
            let mut b = orig.buffers[0][..declared(0)].to_vec();
            b.resize(bin.base, 0);
            b.extend_from_slice(&bin.bytes);
            doc["buffers"][0]["byteLength"] = json!(b.len());
            bin_chunk = Some(b);
        } else {
            let mut b = json!({"byteLength": bin.bytes.len()});
            b["uri"] = json!(data_uri(&bin.bytes));
            push(&mut doc, "buffers", b);
        }
        if glb_out {
            let text = serde_json::to_vec(&doc).expect("a JSON value encodes");
            glb(&text, bin_chunk.as_deref())
        } else {
            let mut text = serde_json::to_vec_pretty(&doc).expect("a JSON value encodes");
            text.push(b'\n');
            Ok(text)
        }
    }
}

/// Replaces a node's `matrix` by the same transform as `translation`, `rotation` and `scale`
/// (the reader refuses shear and mirroring above a joint, so a joint's matrix has this form).
fn matrix_to_trs(node: &mut Value) {
    let Some(v) = node.get("matrix").and_then(Value::as_array) else {
        return;
    };
    let v: Vec<Real> = v.iter().filter_map(Value::as_f64).collect();
    if v.len() != 16 {
        return;
    }
    let Ok(trs) = super::trs::decompose(&nalgebra::Matrix4::from_column_slice(&v)) else {
        return;
    };
    if let Value::Object(m) = node {
        m.remove("matrix");
    }
    let (t, q, s) = (trs.t, trs.r, trs.s);
    node["translation"] = json!([t.x, t.y, t.z]);
    node["rotation"] = json!([q.i, q.j, q.k, q.w]);
    node["scale"] = json!([s.x, s.y, s.z]);
}

/// Removes `byteStride` from buffer views read by animation samplers or inverse bind matrices
/// when it equals the element size of every accessor on the view (the data is tightly packed,
/// so the stride changes nothing): glTF forbids a stride there, and some exporters write one.
fn drop_packed_strides(doc: &mut Value) {
    let elem = |a: &Value| -> Option<u64> {
        let size = match a["componentType"].as_u64()? {
            5120 | 5121 => 1,
            5122 | 5123 => 2,
            5125 | 5126 => 4,
            _ => return None,
        };
        let n = match a["type"].as_str()? {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" => 4,
            "MAT2" => 4,
            "MAT3" => 9,
            "MAT4" => 16,
            _ => return None,
        };
        Some(size * n)
    };
    let mut used: HashSet<u64> = HashSet::new();
    for a in doc["animations"].as_array().into_iter().flatten() {
        for s in a["samplers"].as_array().into_iter().flatten() {
            used.extend(s["input"].as_u64());
            used.extend(s["output"].as_u64());
        }
    }
    for s in doc["skins"].as_array().into_iter().flatten() {
        used.extend(s["inverseBindMatrices"].as_u64());
    }
    let accessors = doc["accessors"].as_array().cloned().unwrap_or_default();
    let Some(views) = doc.get_mut("bufferViews").and_then(Value::as_array_mut) else {
        return;
    };
    for (vi, view) in views.iter_mut().enumerate() {
        let Some(stride) = view["byteStride"].as_u64() else {
            continue;
        };
        let on_view: Vec<(usize, &Value)> = accessors
            .iter()
            .enumerate()
            .filter(|(_, a)| a["bufferView"].as_u64() == Some(vi as u64))
            .collect();
        let needed = on_view.iter().any(|(i, _)| used.contains(&(*i as u64)));
        if needed
            && on_view.iter().all(|(_, a)| elem(a) == Some(stride))
            && let Some(m) = view.as_object_mut()
        {
            m.remove("byteStride");
        }
    }
}

fn push(doc: &mut Value, key: &str, v: Value) {
    match doc.get_mut(key).and_then(Value::as_array_mut) {
        Some(a) => a.push(v),
        None => doc[key] = json!([v]),
    }
}
