//! glTF documents written by the test: the three interpolations against their closed forms, and
//! hostile files (truncated, malformed, buffer URIs leaving the folder, accessors beyond their
//! buffers, non-finite values, cycles, huge counts), each an error naming the file and the place.

mod gltf_common;

use gltf_common::{about_z, bytes, data_uri, two_joint};
use serde_json::{Value, json};
use sinew::io::gltf::{GltfError, GltfOptions, from_slice, load_gltf};
use sinew::kinematics::{Workspace, forward_kinematics};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sinew-gltf-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn read(doc: &Value, frame_time: Option<f64>) -> Result<sinew::io::gltf::GltfFile, GltfError> {
    let text = serde_json::to_vec(doc).unwrap();
    from_slice(
        &text,
        Path::new("test.gltf"),
        "test",
        &GltfOptions {
            frame_time,
            ..GltfOptions::default()
        },
    )
}

/// The world position of `tip` on every frame.
fn tip_path(doc: &Value, frame_time: f64) -> Vec<[f64; 3]> {
    let g = read(doc, Some(frame_time)).unwrap();
    let tip = g.model.joint_id("tip").unwrap();
    g.clip
        .frames
        .iter()
        .map(|q| {
            let mut ws = Workspace::new(&g.model);
            forward_kinematics(&g.model, q, &mut ws).unwrap();
            let p = ws.world_from_joint[tip.0].translation.vector;
            [p.x, p.y, p.z]
        })
        .collect()
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() <= tol)
}

/// f32 keys: values agree to a few f32 steps.
const TOL: f64 = 1e-6;

#[test]
fn step_holds_each_key_until_the_next() {
    let (a, b) = (about_z(0.0), about_z(90.0));
    let doc = two_joint(0, "rotation", "STEP", &[0.0, 1.0], &[a, b].concat());
    let p = tip_path(&doc, 0.25);
    assert_eq!(p.len(), 5);
    for (k, want) in [[1.0, 1.0, 0.0]; 4]
        .into_iter()
        .chain([[0.0, 2.0, 0.0]])
        .enumerate()
    {
        assert!(close(p[k], want, TOL), "frame {k}: {:?}", p[k]);
    }
}

#[test]
fn linear_rotations_are_slerped() {
    let (a, b) = (about_z(0.0), about_z(90.0));
    let doc = two_joint(0, "rotation", "LINEAR", &[0.0, 1.0], &[a, b].concat());
    let p = tip_path(&doc, 0.25);
    for (k, q) in p.iter().enumerate() {
        let ang = (90.0 * k as f64 / 4.0).to_radians();
        assert!(
            close(*q, [ang.cos(), 1.0 + ang.sin(), 0.0], TOL),
            "frame {k}: {q:?}"
        );
    }
}

#[test]
fn cubic_spline_follows_the_hermite_curve_of_its_tangents() {
    // Keys at t = 0 and 2: x = 1 with out-tangent 4, x = 2 with in-tangent -1 (per second).
    let keys = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [4.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
    ]
    .concat();
    let doc = two_joint(1, "translation", "CUBICSPLINE", &[0.0, 2.0], &keys);
    let p = tip_path(&doc, 0.25);
    assert_eq!(p.len(), 9);
    for (k, q) in p.iter().enumerate() {
        let u = k as f64 / 8.0;
        let td = 2.0;
        let x = (2.0 * u.powi(3) - 3.0 * u * u + 1.0) * 1.0
            + (u.powi(3) - 2.0 * u * u + u) * td * 4.0
            + (-2.0 * u.powi(3) + 3.0 * u * u) * 2.0
            - (u.powi(3) - u * u) * td;
        assert!(close(*q, [x, 1.0, 0.0], TOL), "frame {k}: {q:?} vs x = {x}");
    }
}

#[test]
fn channels_off_one_grid_are_resampled_and_keys_on_one_are_the_frames() {
    let (a, b, c) = (about_z(0.0), about_z(30.0), about_z(60.0));
    let on = two_joint(
        0,
        "rotation",
        "LINEAR",
        &[0.5, 1.0, 1.5],
        &[a, b, c].concat(),
    );
    let g = read(&on, None).unwrap();
    assert_eq!(g.clip.len(), 3);
    assert_eq!(g.start_time, 0.5);
    assert!((g.clip.frame_time - 0.5).abs() < 1e-9);
    let off = two_joint(
        0,
        "rotation",
        "LINEAR",
        &[0.0, 0.4, 1.0],
        &[a, b, c].concat(),
    );
    let g = read(&off, None).unwrap();
    // Resampled at the smallest key spacing (0.4 s) until the last key is reached: 0, 0.4,
    // 0.8 and 1.2 (the last key's value).
    assert!((g.clip.frame_time - 0.4).abs() < 1e-6);
    assert_eq!(g.clip.len(), 4);
    assert!(
        g.notes.iter().any(|n| n.contains("resampled")),
        "{:?}",
        g.notes
    );
}

/// The error of reading `doc`, as text; must name the file.
fn error_of(doc: &Value) -> String {
    let e = read(doc, None).unwrap_err().to_string();
    assert!(e.contains("test.gltf"), "no file in: {e}");
    e
}

fn base() -> Value {
    two_joint(
        0,
        "rotation",
        "LINEAR",
        &[0.0, 1.0],
        &[about_z(0.0), about_z(90.0)].concat(),
    )
}

#[test]
fn truncated_and_malformed_files_are_errors_naming_the_file() {
    let text = serde_json::to_vec(&base()).unwrap();
    for cut in [0, 1, text.len() / 3, text.len() - 1] {
        let e = from_slice(
            &text[..cut],
            Path::new("test.gltf"),
            "t",
            &GltfOptions::default(),
        )
        .unwrap_err();
        assert!(matches!(e, GltfError::Parse { .. }), "{e}");
        assert!(e.to_string().contains("test.gltf"));
    }
    // A GLB whose header promises more than there is, and one with a bad chunk.
    let mut glb = b"glTF".to_vec();
    glb.extend(2u32.to_le_bytes());
    glb.extend(1000u32.to_le_bytes());
    glb.extend(500u32.to_le_bytes());
    glb.extend(b"JSON{}");
    for b in [&glb[..], &glb[..10]] {
        let e = from_slice(b, Path::new("test.glb"), "t", &GltfOptions::default()).unwrap_err();
        assert!(e.to_string().contains("test.glb"), "{e}");
    }
    let mut doc = base();
    doc["nodes"][0]["children"] = json!([7]);
    assert!(error_of(&doc).contains("not a valid glTF file"));
    let mut doc = base();
    doc.as_object_mut().unwrap().remove("skins");
    assert!(error_of(&doc).contains("no skin"));
}

#[test]
fn buffer_uris_outside_the_folder_are_refused() {
    let dir = scratch("uri");
    let inner = dir.join("model");
    std::fs::create_dir_all(&inner).unwrap();
    std::fs::write(dir.join("secret.bin"), vec![0u8; 4096]).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(dir.join("secret.bin"), inner.join("link.bin")).unwrap();
    for uri in [
        "../secret.bin",
        "/etc/passwd",
        "file:///etc/passwd",
        "sub/../../secret.bin",
        "%2E%2E/secret.bin",
        "link.bin",
        "missing.bin",
    ] {
        let mut doc = base();
        doc["buffers"][0]["uri"] = json!(uri);
        let path = inner.join("m.gltf");
        std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
        let e = load_gltf(&path, &GltfOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.gltf") && e.contains("buffers[0]"),
            "{uri}: {e}"
        );
        eprintln!("{uri}: {e}");
    }
    // A buffer file beside the document is read.
    let doc = base();
    let uri = doc["buffers"][0]["uri"].as_str().unwrap();
    let bin = base64_payload(uri);
    std::fs::write(inner.join("ok.bin"), &bin).unwrap();
    let mut doc = base();
    doc["buffers"][0]["uri"] = json!("ok.bin");
    let path = inner.join("ok.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    assert_eq!(
        load_gltf(&path, &GltfOptions::default())
            .unwrap()
            .clip
            .len(),
        2
    );
}

fn base64_payload(uri: &str) -> Vec<u8> {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD
        .decode(&uri[uri.find(',').unwrap() + 1..])
        .unwrap()
}

#[test]
fn accessors_and_views_beyond_their_buffers_are_refused() {
    let mut doc = base();
    doc["accessors"][2]["count"] = json!(100_000u64);
    let e = error_of(&doc);
    assert!(
        e.contains("accessors[2]") && e.contains("do not fit"),
        "{e}"
    );
    let mut doc = base();
    doc["bufferViews"][2]["byteLength"] = json!(1u64 << 40);
    let e = error_of(&doc);
    assert!(e.contains("beyond its buffer"), "{e}");
    let mut doc = base();
    doc["buffers"][0]["byteLength"] = json!(1u64 << 40);
    let e = error_of(&doc);
    assert!(e.contains("buffers[0]") && e.contains("byteLength"), "{e}");
    let mut doc = base();
    doc["accessors"][0]["byteOffset"] = json!(4_000_000_000u64);
    let e = error_of(&doc);
    assert!(e.contains("inverseBindMatrices"), "{e}");
}

#[test]
fn non_finite_values_are_refused_where_they_are() {
    // NaN in an inverse bind matrix.
    let mut doc = base();
    let mut bin = base64_payload(doc["buffers"][0]["uri"].as_str().unwrap());
    bin[12..16].copy_from_slice(&f32::NAN.to_le_bytes());
    doc["buffers"][0]["uri"] = json!(data_uri(&bin));
    let e = error_of(&doc);
    assert!(
        e.contains("inverseBindMatrices") && e.contains("not finite"),
        "{e}"
    );
    // NaN in a rotation key.
    let doc = two_joint(
        0,
        "rotation",
        "LINEAR",
        &[0.0, 1.0],
        &[0.0, 0.0, f32::NAN, 1.0, 0.0, 0.0, 0.0, 1.0],
    );
    let e = error_of(&doc);
    assert!(
        e.contains("animations[0].channels[0]") && e.contains("not finite"),
        "{e}"
    );
    // A matrix beyond f32 (infinite), one with shear, one that is singular.
    for (m, what) in [
        (
            json!([1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]),
            "shear",
        ),
        (
            json!([0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1]),
            "scale",
        ),
    ] {
        let mut doc = base();
        doc["nodes"][0]
            .as_object_mut()
            .unwrap()
            .remove("translation");
        doc["nodes"][0]["matrix"] = m;
        let e = error_of(&doc);
        assert!(e.contains("nodes[0]") && e.contains(what), "{e}");
    }
    // A matrix beyond f32 is refused by the JSON reader, with the line and column.
    let mut doc = base();
    doc["nodes"][0]
        .as_object_mut()
        .unwrap()
        .remove("translation");
    doc["nodes"][0]["matrix"] = json!([1e39, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
    let e = error_of(&doc);
    assert!(e.contains("out of range") && e.contains("column"), "{e}");
    // Key times that go back.
    let doc = two_joint(
        0,
        "rotation",
        "LINEAR",
        &[1.0, 0.5],
        &[about_z(0.0), about_z(9.0)].concat(),
    );
    assert!(error_of(&doc).contains("strictly increasing"));
}

#[test]
fn cycles_shared_children_and_deep_trees_are_refused() {
    let mut doc = base();
    doc["nodes"][1]["children"] = json!([0]);
    let e = error_of(&doc);
    assert!(e.contains("cycle") || e.contains("not a valid glTF"), "{e}");
    let mut doc = base();
    doc["nodes"][1]["children"] = json!([1]);
    let e = error_of(&doc);
    assert!(e.contains("cycle") || e.contains("not a valid glTF"), "{e}");
    let mut doc = base();
    doc["nodes"]
        .as_array_mut()
        .unwrap()
        .push(json!({"name": "other", "children": [1]}));
    let e = error_of(&doc);
    assert!(e.contains("nodes[1]") && e.contains("one parent"), "{e}");
    // A chain of 600 nodes, every one a joint.
    let mut doc = base();
    let n = 600;
    let nodes: Vec<Value> = (0..n)
        .map(|i| {
            if i + 1 < n {
                json!({"name": format!("j{i}"), "translation": [0.0, 0.1, 0.0], "children": [i + 1]})
            } else {
                json!({"name": format!("j{i}")})
            }
        })
        .collect();
    doc["nodes"] = json!(nodes);
    doc["skins"][0]["joints"] = json!((0..n).collect::<Vec<_>>());
    doc["skins"][0]
        .as_object_mut()
        .unwrap()
        .remove("inverseBindMatrices");
    let e = error_of(&doc);
    assert!(e.contains("levels deep"), "{e}");
}

#[test]
fn huge_counts_are_refused_before_memory_is_taken() {
    // Two keys a thousand years apart at a microsecond spacing elsewhere: too many frames.
    let doc = two_joint(
        0,
        "rotation",
        "LINEAR",
        &[0.0, 1e-6, 3e10],
        &[about_z(0.0), about_z(1.0), about_z(2.0)].concat(),
    );
    let e = error_of(&doc);
    assert!(e.contains("animations[0]") && e.contains("frames"), "{e}");
    let e = read(&base(), Some(1e-9)).unwrap_err().to_string();
    assert!(e.contains("frames"), "{e}");
    // Counts that claim more data than the buffer has.
    let mut doc = base();
    doc["accessors"][1]["count"] = json!(u32::MAX);
    let e = error_of(&doc);
    assert!(e.contains("accessors[1]"), "{e}");
    // A tiny file claiming huge arrays is refused by size: reading a file above the limit.
    let dir = scratch("size");
    let p = dir.join("big.gltf");
    std::fs::write(&p, serde_json::to_vec(&base()).unwrap()).unwrap();
    let e = load_gltf(
        &p,
        &GltfOptions {
            max_file_size: 100,
            ..GltfOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("big.gltf") && e.contains("larger"), "{e}");
    let _ = bytes(&[]);
}
