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

/// Largest number of values decoded from the accessors of one file (each accessor is decoded
/// once): far beyond any character's keys and matrices, small enough to bound the memory and
/// time a file of many accessors over the same bytes can take.
pub const MAX_DECODED: usize = 64_000_000;

/// Accessors decoded so far, by index and whether normalized integers were allowed.
type Cache = std::cell::RefCell<std::collections::HashMap<(usize, bool), std::rc::Rc<Vec<f32>>>>;

/// Reads one normalized integer component.
type Normalize = fn(&[u8]) -> f32;

/// The buffers of a document, and the accessors decoded from them so far.
pub(crate) struct Data {
    pub buffers: Vec<Vec<u8>>,
    cache: Cache,
    decoded: std::cell::Cell<usize>,
}

impl Data {
    pub fn new(buffers: Vec<Vec<u8>>) -> Data {
        Data {
            buffers,
            cache: Default::default(),
            decoded: std::cell::Cell::new(0),
        }
    }
}

/// [`read_values`], each accessor decoded once, and at most [`MAX_DECODED`] values in all.
pub(crate) fn read_floats(
    file: &Path,
    acc: &gltf::Accessor<'_>,
    want: Dimensions,
    normalized_ok: bool,
    data: &Data,
) -> Result<std::rc::Rc<Vec<f32>>, GltfError> {
    let key = (acc.index(), normalized_ok);
    if acc.dimensions() == want
        && let Some(v) = data.cache.borrow().get(&key)
    {
        return Ok(v.clone());
    }
    let left = MAX_DECODED.saturating_sub(data.decoded.get());
    let need = acc.count().saturating_mul(components(want));
    if acc.dimensions() == want && need > left {
        return Err(GltfError::invalid(
            file.to_path_buf(),
            &format!("accessors[{}]", acc.index()),
            format!("would take the values decoded from the file's accessors past {MAX_DECODED}"),
        ));
    }
    let v = std::rc::Rc::new(read_values(file, acc, want, normalized_ok, &data.buffers)?);
    data.decoded.set(data.decoded.get() + v.len());
    data.cache.borrow_mut().insert(key, v.clone());
    Ok(v)
}

/// The bytes of `count` elements of `elem` bytes, `stride` apart, from `offset` in `view`:
/// every byte checked to lie inside the view and its buffer (`what` begins the errors).
fn view_bytes<'b>(
    view: &gltf::buffer::View<'_>,
    offset: usize,
    count: usize,
    elem: usize,
    buffers: &'b [Vec<u8>],
    what: &str,
) -> Result<(&'b [u8], usize), String> {
    let buffer = &buffers[view.buffer().index()];
    let declared = view.buffer().length().min(buffer.len());
    let view_end = view
        .offset()
        .checked_add(view.length())
        .filter(|&e| e <= declared)
        .ok_or_else(|| {
            format!(
                "{what}its bufferViews[{}] (bytes {} + {}) lies beyond its buffer of {} bytes",
                view.index(),
                view.offset(),
                view.length(),
                declared
            )
        })?;
    let stride = view.stride().unwrap_or(elem);
    if stride < elem {
        return Err(format!(
            "{what}its bufferView's byteStride {stride} is smaller than one element ({elem} bytes)"
        ));
    }
    // Last byte needed, checked for overflow before anything is allocated.
    count
        .checked_sub(1)
        .and_then(|c| c.checked_mul(stride))
        .and_then(|x| x.checked_add(elem))
        .and_then(|x| x.checked_add(offset))
        .filter(|&n| n <= view.length())
        .ok_or_else(|| {
            format!(
                "{what}{count} elements of {elem} bytes (stride {stride}, offset {offset}) do not fit in its bufferViews[{}] of {} bytes",
                view.index(),
                view.length()
            )
        })?;
    Ok((&buffer[view.offset()..view_end], stride))
}

/// Reads an accessor of type `want` as `f32` values (count × components, row by row). Float
/// components are read as they are; with `normalized_ok`, normalized integer components too
/// (as glTF defines for rotations). A sparse accessor (glTF 2.0 §3.6.2.3) is its base (the
/// buffer view's elements, or zeros without one) with the listed elements replaced. Every byte
/// read is checked to lie inside its buffer view and buffer; every value is checked finite.
fn read_values(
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
    let (size, norm): (usize, Option<Normalize>) = match acc.data_type() {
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
    let count = acc.count();
    if count == 0 {
        return Err(bad("has count 0".into()));
    }
    let elem = comps * size;
    // One element's components from its bytes.
    let decode = |b: &[u8], out: &mut Vec<f32>| {
        for c in 0..comps {
            let b = &b[c * size..(c + 1) * size];
            out.push(match norm {
                None => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                Some(f) => f(b),
            });
        }
    };
    let mut out = Vec::with_capacity(count * comps);
    match acc.view() {
        Some(view) => {
            let (data, stride) =
                view_bytes(&view, acc.offset(), count, elem, buffers, "").map_err(bad)?;
            for i in 0..count {
                let start = acc.offset() + i * stride;
                decode(&data[start..start + elem], &mut out);
            }
        }
        None if acc.sparse().is_some() => out.resize(count * comps, 0.0),
        None => {
            return Err(bad(
                "has no bufferView (an all-zero accessor), which animations and skins cannot use"
                    .into(),
            ));
        }
    }
    if let Some(sparse) = acc.sparse() {
        apply_sparse(&sparse, count, elem, &decode, &mut out, buffers).map_err(bad)?;
    }
    if let Some(k) = out.iter().position(|v| !v.is_finite()) {
        return Err(bad(format!(
            "element {} has a value that is not finite ({})",
            k / comps,
            out[k]
        )));
    }
    Ok(out)
}

/// Replaces the elements a sparse accessor lists (`count` elements of `elem` bytes in all):
/// its indices strictly increasing and below `count`, its values tightly packed.
fn apply_sparse(
    sparse: &gltf::accessor::sparse::Sparse<'_>,
    count: usize,
    elem: usize,
    decode: &dyn Fn(&[u8], &mut Vec<f32>),
    out: &mut [f32],
    buffers: &[Vec<u8>],
) -> Result<(), String> {
    use gltf::accessor::sparse::IndexType;
    let n = sparse.count();
    if n == 0 || n > count {
        return Err(format!(
            "is sparse with {n} replaced elements, where 1 to {count} (its count) are allowed"
        ));
    }
    let indices = sparse.indices();
    let isize = match indices.index_type() {
        IndexType::U8 => 1,
        IndexType::U16 => 2,
        IndexType::U32 => 4,
    };
    let iview = indices.view();
    let vview = sparse.values().view();
    for (v, size) in [(&iview, isize), (&vview, elem)] {
        if v.stride().is_some_and(|s| s != size) {
            return Err(format!(
                "is sparse over bufferViews[{}], which has a byteStride (sparse data is tightly packed)",
                v.index()
            ));
        }
    }
    let (idata, _) = view_bytes(
        &iview,
        indices.offset(),
        n,
        isize,
        buffers,
        "its sparse indices: ",
    )?;
    let (vdata, _) = view_bytes(
        &vview,
        sparse.values().offset(),
        n,
        elem,
        buffers,
        "its sparse values: ",
    )?;
    let comps = out.len() / count;
    let mut prev: Option<usize> = None;
    let mut value = Vec::with_capacity(comps);
    for k in 0..n {
        let b = &idata[indices.offset() + k * isize..indices.offset() + (k + 1) * isize];
        let i = match isize {
            1 => b[0] as usize,
            2 => u16::from_le_bytes([b[0], b[1]]) as usize,
            _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
        };
        if i >= count || prev.is_some_and(|p| i <= p) {
            return Err(format!(
                "has sparse index {i} (entry {k}); the indices must strictly increase and stay below its count {count}"
            ));
        }
        prev = Some(i);
        let start = sparse.values().offset() + k * elem;
        value.clear();
        decode(&vdata[start..start + elem], &mut value);
        out[i * comps..(i + 1) * comps].copy_from_slice(&value);
    }
    Ok(())
}
