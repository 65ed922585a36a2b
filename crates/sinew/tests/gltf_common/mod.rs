//! Small glTF documents written by the tests: a two-joint skin (`root` at (0, 1, 0), `tip` one
//! unit along x from it) and one animation channel, buffers as a `data:` URI.

#![allow(dead_code)]

use base64::Engine as _;
use serde_json::{Value, json};

/// The little-endian bytes of `v`.
pub fn bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

pub fn data_uri(b: &[u8]) -> String {
    format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(b)
    )
}

const IDENTITY: [f32; 16] = [
    1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.,
];

/// A two-joint document whose one animation channel drives `path` of node `node` with
/// `interp` keys at `times` (`values` flat: 3 or 4 per key, three times that for CUBICSPLINE).
pub fn two_joint(node: usize, path: &str, interp: &str, times: &[f32], values: &[f32]) -> Value {
    let mut bin = bytes(&IDENTITY);
    bin.extend(bytes(&IDENTITY));
    let t_off = bin.len();
    bin.extend(bytes(times));
    let v_off = bin.len();
    bin.extend(bytes(values));
    let comps = if path == "rotation" { 4 } else { 3 };
    let per_key = if interp == "CUBICSPLINE" { 3 } else { 1 };
    let tmin = times.iter().copied().fold(f32::INFINITY, f32::min);
    let tmax = times.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [
            {"name": "root", "translation": [0.0, 1.0, 0.0], "children": [1]},
            {"name": "tip", "translation": [1.0, 0.0, 0.0]}
        ],
        "skins": [{"joints": [0, 1], "inverseBindMatrices": 0}],
        "animations": [{
            "name": "move",
            "channels": [{"sampler": 0, "target": {"node": node, "path": path}}],
            "samplers": [{"input": 1, "output": 2, "interpolation": interp}]
        }],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 2, "type": "MAT4"},
            {"bufferView": 1, "componentType": 5126, "count": times.len(), "type": "SCALAR",
             "min": [tmin], "max": [tmax]},
            {"bufferView": 2, "componentType": 5126, "count": times.len() * per_key,
             "type": if comps == 4 { "VEC4" } else { "VEC3" }}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 128},
            {"buffer": 0, "byteOffset": t_off, "byteLength": times.len() * 4},
            {"buffer": 0, "byteOffset": v_off, "byteLength": values.len() * 4}
        ],
        "buffers": [{"byteLength": bin.len(), "uri": data_uri(&bin)}]
    })
}

/// A rotation of `deg` degrees about z as x, y, z, w.
pub fn about_z(deg: f32) -> [f32; 4] {
    let h = deg.to_radians() / 2.0;
    [0.0, 0.0, h.sin(), h.cos()]
}
