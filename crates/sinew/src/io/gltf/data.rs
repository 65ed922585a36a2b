//! The bytes of a glTF file: buffers (GLB chunk, `data:` URIs, files beside the document) and
//! accessors, read with every offset and count checked against the data it points into.

use super::GltfError;
use base64::Engine as _;
use gltf::accessor::{DataType, Dimensions};
use std::path::{Component, Path};

/// Where a document was read from, for errors and for resolving relative buffer URIs.
pub(crate) struct Origin<'a> {
    /// The file (or a label) named in errors.
    pub file: &'a Path,
    /// The folder relative URIs are resolved in; `None` refuses them.
    pub folder: Option<&'a Path>,
    /// Bytes left of the size limit for buffer files.
    pub budget: u64,
}

/// Decodes a `data:` URI's payload (`data:[type];base64,...`).
fn decode_data_uri(uri: &str) -> Result<Vec<u8>, String> {
    let Some(comma) = uri.find(',') else {
        return Err("a data: URI without a ','".into());
    };
    let (head, payload) = (&uri[..comma], &uri[comma + 1..]);
    if !head.ends_with(";base64") {
        return Err("a data: URI that is not base64 (only ';base64,' data URIs are read)".into());
    }
    base64::engine::general_purpose::STANDARD
        .decode(payload.trim())
        .map_err(|e| format!("the base64 of its data: URI does not decode: {e}"))
}

/// Percent-decodes a relative URI into a path string.
fn percent_decode(uri: &str) -> Result<String, String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("the URI '{uri}' has a bad %-escape"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| format!("the URI '{uri}' is not UTF-8 once decoded"))
}

/// Reads a buffer file named by a relative URI: only a file inside the document's folder
/// (no absolute path, no `..`, no scheme, and, once links are followed, still inside it).
fn read_relative(uri: &str, origin: &mut Origin<'_>) -> Result<Vec<u8>, String> {
    if uri.contains("://") || uri.contains(':') {
        return Err(format!(
            "the URI '{uri}' names a scheme or a drive; only data: URIs and files beside the document are read"
        ));
    }
    let decoded = percent_decode(uri)?;
    let rel = Path::new(&decoded);
    if decoded.contains('\\')
        || rel
            .components()
            .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir))
    {
        return Err(format!(
            "the URI '{uri}' points outside the document's folder; only files in it (or below) are read"
        ));
    }
    let Some(folder) = origin.folder else {
        return Err(format!(
            "the URI '{uri}' names a file, but the document was not read from a folder"
        ));
    };
    let path = folder.join(rel);
    let canon_folder = folder
        .canonicalize()
        .map_err(|e| format!("cannot resolve the folder '{}': {e}", folder.display()))?;
    let canon = path
        .canonicalize()
        .map_err(|e| format!("cannot open '{}': {e}", path.display()))?;
    if !canon.starts_with(&canon_folder) {
        return Err(format!(
            "the URI '{uri}' leads (through a link) outside the document's folder"
        ));
    }
    let bytes = crate::io::read_file(&canon, origin.budget).map_err(|e| e.to_string())?;
    origin.budget = origin.budget.saturating_sub(bytes.len() as u64);
    Ok(bytes)
}

/// The data of every buffer, in order, each at least its declared `byteLength` long.
pub(crate) fn load_buffers(
    doc: &gltf::Document,
    blob: Option<&[u8]>,
    origin: &mut Origin<'_>,
) -> Result<Vec<Vec<u8>>, GltfError> {
    let mut out = Vec::new();
    for b in doc.buffers() {
        let place = format!("buffers[{}]", b.index());
        let file = origin_file(origin);
        let bad = |message: String| GltfError::invalid(file.clone(), &place, message);
        let data = match b.source() {
            gltf::buffer::Source::Bin => match blob {
                Some(bin) => bin.to_vec(),
                None => {
                    return Err(bad(
                        "has no uri, but the file has no GLB binary chunk".into()
                    ));
                }
            },
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                decode_data_uri(uri).map_err(&bad)?
            }
            gltf::buffer::Source::Uri(uri) => read_relative(uri, origin).map_err(&bad)?,
        };
        if data.len() < b.length() {
            return Err(bad(format!(
                "declares {} bytes (byteLength) but its data has {}",
                b.length(),
                data.len()
            )));
        }
        out.push(data);
    }
    Ok(out)
}

fn origin_file(o: &Origin<'_>) -> std::path::PathBuf {
    o.file.to_path_buf()
}

/// Number of components of an accessor type.
fn components(d: Dimensions) -> usize {
    match d {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 => 4,
        Dimensions::Mat2 => 4,
        Dimensions::Mat3 => 9,
        Dimensions::Mat4 => 16,
    }
}

fn type_name(d: Dimensions) -> &'static str {
    match d {
        Dimensions::Scalar => "SCALAR",
        Dimensions::Vec2 => "VEC2",
        Dimensions::Vec3 => "VEC3",
        Dimensions::Vec4 => "VEC4",
        Dimensions::Mat2 => "MAT2",
        Dimensions::Mat3 => "MAT3",
        Dimensions::Mat4 => "MAT4",
    }
}

/// Reads an accessor of type `want` as `f32` values (count × components, row by row). Float
/// components are read as they are; with `normalized_ok`, normalized integer components too
/// (as glTF defines for rotations). Every byte read is checked to lie inside the buffer view
/// and the buffer; every value is checked finite.
pub(crate) fn read_floats(
    file: &Path,
    acc: &gltf::Accessor<'_>,
    want: Dimensions,
    normalized_ok: bool,
    buffers: &[Vec<u8>],
) -> Result<Vec<f32>, GltfError> {
    let place = format!("accessors[{}]", acc.index());
    let bad = |m: String| GltfError::invalid(file.to_path_buf(), &place, m);
    if acc.dimensions() != want {
        return Err(bad(format!(
            "is {} where {} is expected",
            type_name(acc.dimensions()),
            type_name(want)
        )));
    }
    let comps = components(want);
    let (size, norm): (usize, Option<fn(&[u8]) -> f32>) = match acc.data_type() {
        DataType::F32 => (4, None),
        t if normalized_ok && acc.normalized() => match t {
            DataType::I8 => (1, Some(|b| (b[0] as i8 as f32 / 127.0).max(-1.0))),
            DataType::U8 => (1, Some(|b| b[0] as f32 / 255.0)),
            DataType::I16 => (
                2,
                Some(|b| (i16::from_le_bytes([b[0], b[1]]) as f32 / 32767.0).max(-1.0)),
            ),
            DataType::U16 => (
                2,
                Some(|b| u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0),
            ),
            _ => return Err(bad("has a component type glTF does not allow here".into())),
        },
        _ => {
            return Err(bad(
                "has integer components where floats (or, for rotations, normalized integers) are expected"
                    .into(),
            ));
        }
    };
    if acc.sparse().is_some() {
        return Err(bad(
            "is sparse; sparse animation and skin accessors are not supported".into(),
        ));
    }
    let count = acc.count();
    let elem = comps * size;
    let Some(view) = acc.view() else {
        return Err(bad(
            "has no bufferView (an all-zero accessor), which animations and skins cannot use"
                .into(),
        ));
    };
    let buffer = &buffers[view.buffer().index()];
    let declared = view.buffer().length().min(buffer.len());
    let view_end = view
        .offset()
        .checked_add(view.length())
        .filter(|&e| e <= declared)
        .ok_or_else(|| {
            bad(format!(
                "its bufferViews[{}] (bytes {} + {}) lies beyond its buffer of {} bytes",
                view.index(),
                view.offset(),
                view.length(),
                declared
            ))
        })?;
    let stride = view.stride().unwrap_or(elem);
    if stride < elem {
        return Err(bad(format!(
            "its bufferView's byteStride {stride} is smaller than one element ({elem} bytes)"
        )));
    }
    if count == 0 {
        return Err(bad("has count 0".into()));
    }
    // Last byte needed, checked for overflow before anything is allocated.
    let need = (count - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(elem))
        .and_then(|x| x.checked_add(acc.offset()))
        .filter(|&n| n <= view.length())
        .ok_or_else(|| {
            bad(format!(
                "{count} elements of {elem} bytes (stride {stride}, offset {}) do not fit in its bufferViews[{}] of {} bytes",
                acc.offset(),
                view.index(),
                view.length()
            ))
        })?;
    let data = &buffer[view.offset()..view_end];
    debug_assert!(need <= data.len());
    let mut out = Vec::with_capacity(count * comps);
    for i in 0..count {
        let start = acc.offset() + i * stride;
        for c in 0..comps {
            let b = &data[start + c * size..start + (c + 1) * size];
            let v = match norm {
                None => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                Some(f) => f(b),
            };
            if !v.is_finite() {
                return Err(bad(format!(
                    "element {i} has a value that is not finite ({v})"
                )));
            }
            out.push(v);
        }
    }
    Ok(out)
}
