//! Every loader reads through one bounded reader: a file one byte over its size limit is refused
//! with the limit named, exactly at the limit it loads, and a link to /dev/zero is refused as not
//! a regular file (instead of read until memory runs out).

use sinew::humanoid::HumanoidError;
use sinew::io::FileError;
use sinew::io::bvh::{BvhLoadError, BvhOptions, load_bvh};
use sinew::io::urdf::{UrdfError, UrdfOptions, load_urdf};
use sinew::limit::anatomical::LimitPreset;
use sinew::prior::{PosePrior, PriorError};
use std::path::{Path, PathBuf};

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(rel)
}

fn size(p: &Path) -> u64 {
    std::fs::metadata(p).unwrap().len()
}

fn zero_link(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("file-limits-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let link = dir.join(name);
    std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
    link
}

fn too_large(e: &FileError, limit: u64) -> bool {
    matches!(e, FileError::TooLarge { limit: l, .. } if *l == limit)
}

fn not_regular(e: &FileError) -> bool {
    matches!(e, FileError::NotRegular { .. })
}

#[test]
fn bvh_loading_is_bounded() {
    let p = data("bvh/games105_walk60.bvh");
    let n = size(&p);
    let opts = |max_file_size| BvhOptions {
        max_file_size,
        ..BvhOptions::default()
    };
    match load_bvh(&p, &opts(n - 1)).unwrap_err() {
        BvhLoadError::File(e) => assert!(too_large(&e, n - 1), "{e:?}"),
        e => panic!("{e:?}"),
    }
    assert_eq!(load_bvh(&p, &opts(n)).unwrap().clip.len(), 182);
    match load_bvh(&zero_link("zero.bvh"), &BvhOptions::default()).unwrap_err() {
        BvhLoadError::File(e) => assert!(not_regular(&e), "{e:?}"),
        e => panic!("{e:?}"),
    }
}

#[test]
fn urdf_loading_is_bounded() {
    let p = data("urdf/franka_panda.urdf");
    let n = size(&p);
    let opts = |max_file_size| UrdfOptions {
        max_file_size,
        ..UrdfOptions::default()
    };
    match load_urdf(&p, &opts(n - 1)).unwrap_err() {
        UrdfError::File(e) => assert!(too_large(&e, n - 1), "{e:?}"),
        e => panic!("{e:?}"),
    }
    assert!(load_urdf(&p, &opts(n)).is_ok());
    match load_urdf(&zero_link("zero.urdf"), &UrdfOptions::default()).unwrap_err() {
        UrdfError::File(e) => assert!(not_regular(&e), "{e:?}"),
        e => panic!("{e:?}"),
    }
}

#[test]
fn prior_and_limit_loading_are_bounded() {
    let p = data("priors/humanoid_gmm.json");
    let n = size(&p);
    match PosePrior::load_limited(&p, n - 1).unwrap_err() {
        PriorError::File(e) => assert!(too_large(&e, n - 1), "{e:?}"),
        e => panic!("{e:?}"),
    }
    assert!(PosePrior::load_limited(&p, n).is_ok());
    match PosePrior::load(&zero_link("zero.json")).unwrap_err() {
        PriorError::File(e) => assert!(not_regular(&e), "{e:?}"),
        e => panic!("{e:?}"),
    }
    let l = data("rig/limits_humanoid.json");
    let n = size(&l);
    match LimitPreset::load_limited(&l, n - 1).unwrap_err() {
        HumanoidError::Read(e) => assert!(too_large(&e, n - 1), "{e:?}"),
        e => panic!("{e:?}"),
    }
    assert!(LimitPreset::load_limited(&l, n).is_ok());
    match LimitPreset::load(&zero_link("limits.json")).unwrap_err() {
        HumanoidError::Read(e) => assert!(not_regular(&e), "{e:?}"),
        e => panic!("{e:?}"),
    }
}
