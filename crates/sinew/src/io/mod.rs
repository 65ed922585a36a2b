//! File formats, and the file reading and writing every loader and writer goes through.
pub mod builtin;
pub mod bvh;
pub mod file;
#[cfg(feature = "gltf")]
pub mod gltf;
#[cfg(feature = "serde")]
pub mod joint_values;
#[cfg(feature = "mjcf")]
pub mod mjcf;
#[cfg(feature = "sdf")]
pub mod sdf;
#[cfg(feature = "urdf")]
pub mod urdf;
#[cfg(any(feature = "mjcf", feature = "sdf"))]
pub mod xml;

pub use file::{DEFAULT_MAX_FILE_SIZE, FileError, read_file, read_text, write_atomic};

/// Why [`load_model`] could not load a file.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// A BVH file that failed to load.
    #[error(transparent)]
    Bvh(#[from] bvh::BvhLoadError),
    /// A URDF file that failed to load.
    #[cfg(feature = "urdf")]
    #[error(transparent)]
    Urdf(#[from] urdf::UrdfError),
    /// A glTF or GLB file that failed to load.
    #[cfg(feature = "gltf")]
    #[error(transparent)]
    Gltf(#[from] gltf::GltfError),
    /// An MJCF or SDF file that failed to load (its format named in the error).
    #[cfg(any(feature = "mjcf", feature = "sdf"))]
    #[error(transparent)]
    Xml(#[from] xml::XmlModelError),
    /// A file name whose extension names no format sinew reads.
    #[error("{0}: expected a .bvh, .urdf, .xml (MJCF), .mjcf, .sdf, .gltf or .glb file")]
    UnknownKind(String),
}

/// A path's extension in lower case (`Model.BVH` gives `bvh`), `None` without one or when it is
/// not UTF-8: what the loaders and the tools pick a file's format by.
pub fn lowercase_extension(path: &std::path::Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
}

/// Loads the kinematic model of a `.bvh`, `.urdf`, MJCF (`.xml`, `.mjcf`), `.sdf`, `.gltf` or
/// `.glb` file (by its extension, any case) with the default options: the one-line start of most
/// programs. Use [`bvh::load_bvh`], [`urdf::load_urdf`], [`mjcf::load_mjcf`], [`sdf::load_sdf`]
/// or [`gltf::load_gltf`] for the clip, the loops, the load report or other options.
pub fn load_model(path: impl AsRef<std::path::Path>) -> Result<crate::model::Model, LoadError> {
    let path = path.as_ref();
    match lowercase_extension(path).as_deref() {
        Some("bvh") => Ok(bvh::load_bvh(path, &bvh::BvhOptions::default())?.model),
        #[cfg(feature = "urdf")]
        Some("urdf") => Ok(urdf::load_urdf(path, &urdf::UrdfOptions::default())?.model),
        #[cfg(feature = "gltf")]
        Some("gltf" | "glb") => Ok(gltf::load_gltf(path, &gltf::GltfOptions::default())?.model),
        #[cfg(feature = "mjcf")]
        Some("xml" | "mjcf") => Ok(mjcf::load_mjcf(path, &mjcf::MjcfOptions::default())?.model),
        #[cfg(feature = "sdf")]
        Some("sdf") => Ok(sdf::load_sdf(path, &sdf::SdfOptions::default())?.model),
        _ => Err(LoadError::UnknownKind(path.display().to_string())),
    }
}
