//! Hostile files for the readers, each written by the test itself: very long names, very deep
//! chains, numbers whose kinematics would overflow, files of another format, ill-formed XML,
//! BVH structure errors. Every one gives a model whose forward kinematics is finite, or an error
//! that names the line.

use sinew::io::bvh::{self, BvhLoadError, BvhOptions, from_document, from_text, load_bvh};
use sinew::io::urdf::{UrdfError, UrdfOptions, load_urdf, parse_urdf};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::Iso3;
use sinew::model::{JointKind, MAX_DEPTH, MAX_REACH, Model, ModelBuilder, ModelError};
use std::path::PathBuf;

/// A fresh, empty scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sinew-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A two-joint BVH: a free root `Hips` and a ball joint `joint` at `offset`, with an End Site,
/// and one frame of nine values.
fn two_joint_bvh(joint: &str, offset: &str, frame: &str) -> String {
    format!(
        "HIERARCHY\nROOT Hips\n{{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition \
         Zrotation Xrotation Yrotation\nJOINT {joint}\n{{\nOFFSET {offset}\nCHANNELS 3 Zrotation \
         Xrotation Yrotation\nEnd Site\n{{\nOFFSET 0 1 0\n}}\n}}\n}}\nMOTION\nFrames: 1\n\
         Frame Time: 0.033\n{frame}\n"
    )
}

const REST: &str = "0 0 0 0 0 0 0 0 0";

/// Every frame's world position after forward kinematics of `q`.
fn world_positions(m: &Model, q: &[f64]) -> Vec<[f64; 3]> {
    let mut ws = Workspace::new(m);
    forward_kinematics(m, q, &mut ws).unwrap();
    (0..m.frames().len())
        .map(|i| {
            let t = ws
                .frame_pose(m, sinew::model::FrameId(i))
                .unwrap()
                .translation
                .vector;
            [t.x, t.y, t.z]
        })
        .collect()
}

fn assert_finite_fk(m: &Model, q: &[f64]) {
    for p in world_positions(m, q) {
        assert!(p.iter().all(|c| c.is_finite()), "{p:?}");
    }
}

/// The BVH text's error: its line and message.
fn bvh_error(text: &str) -> (usize, String) {
    match from_text(text, "t", &BvhOptions::default()) {
        Ok(_) => panic!("a hostile BVH text loaded"),
        Err(BvhLoadError::Parse { error, .. }) => (error.line, error.message),
        Err(e) => panic!("expected a parse error with a line, got {e}"),
    }
}

fn urdf_error(xml: &str) -> String {
    match parse_urdf(xml, &UrdfOptions::default()) {
        Ok(_) => panic!("a hostile URDF loaded"),
        Err(e) => e.to_string(),
    }
}

/// A URDF of links `l0..=ln` and joints `j{i}` from `l{i}` to `l{i+1}`, one element per line
/// after the `<robot>` line: links on lines 2 ..= n + 2, joint `j{i}` on line n + 3 + i.
fn chain_urdf(n: usize, kind: &str, origin: impl Fn(usize) -> String) -> String {
    let mut s = String::from("<robot name=\"chain\">\n");
    for i in 0..=n {
        s.push_str(&format!("<link name=\"l{i}\"/>\n"));
    }
    for i in 0..n {
        s.push_str(&format!(
            "<joint name=\"j{i}\" type=\"{kind}\"><parent link=\"l{i}\"/><child link=\"l{}\"/>\
             <origin xyz=\"{}\"/><axis xyz=\"0 0 1\"/></joint>\n",
            i + 1,
            origin(i)
        ));
    }
    s.push_str("</robot>\n");
    s
}

// ---------------------------------------------------------------------------------------------
// Long names

#[test]
fn a_65536_character_joint_name_loads_whole() {
    let name = "J".repeat(65_536);
    let bvh = from_text(
        &two_joint_bvh(&name, "0 1 0", REST),
        "long",
        &BvhOptions::default(),
    )
    .unwrap();
    let m = &bvh.model;
    assert_eq!(m.joints()[1].name, name);
    assert!(m.frame(&format!("{name}_end")).is_ok());
    // The End Site sits 1 + 1 above the root (the file's offsets).
    let end = m.frame(&format!("{name}_end")).unwrap().0;
    assert_eq!(
        world_positions(m, &bvh.clip.frames[0])[end],
        [0.0, 2.0, 0.0]
    );
}

#[test]
fn a_million_character_link_name_loads_whole() {
    let link = "L".repeat(1_000_000);
    let xml = format!(
        "<robot name=\"r\"><link name=\"base\"/><link name=\"{link}\"/>\n<joint name=\"j\" \
         type=\"continuous\"><parent link=\"base\"/><child link=\"{link}\"/><origin xyz=\"0 0 \
         1\"/><axis xyz=\"0 0 1\"/></joint></robot>"
    );
    let load = parse_urdf(&xml, &UrdfOptions::default()).unwrap();
    let f = load.model.frame(&link).unwrap();
    assert_eq!(
        world_positions(&load.model, &load.model.neutral())[f.0],
        [0.0, 0.0, 1.0]
    );
}

// ---------------------------------------------------------------------------------------------
// Deep chains

#[test]
fn a_urdf_chain_100000_joints_deep_is_refused_at_the_limit() {
    let n = 100_000;
    let err = urdf_error(&chain_urdf(n, "fixed", |_| "0 0 0.01".into()));
    // Joint j{MAX_DEPTH} is the first one too deep; it is on line n + 3 + MAX_DEPTH.
    let line = n + 3 + MAX_DEPTH;
    assert!(
        err.contains(&format!(
            "line {line}: joint 'j{MAX_DEPTH}' is {} joints deep",
            MAX_DEPTH + 1
        )) && err.contains(&format!("at most {MAX_DEPTH} levels")),
        "{err}"
    );
}

#[test]
fn a_urdf_chain_at_the_depth_limit_loads() {
    let load = parse_urdf(
        &chain_urdf(MAX_DEPTH, "fixed", |_| "0 0 0.5".into()),
        &UrdfOptions::default(),
    )
    .unwrap();
    let m = &load.model;
    assert_eq!(m.joints().len(), MAX_DEPTH);
    // The tip link lies at the sum of the origins.
    let tip = m.frame(&format!("l{MAX_DEPTH}")).unwrap();
    assert_eq!(
        world_positions(m, &m.neutral())[tip.0],
        [0.0, 0.0, 0.5 * MAX_DEPTH as f64]
    );
}

// ---------------------------------------------------------------------------------------------
// Near names

#[test]
fn a_20000_character_unknown_name_on_a_20000_joint_bvh_lists_near_names() {
    let n = 20_000;
    let mut text = String::from(
        "HIERARCHY\nROOT root\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n",
    );
    for i in 0..n {
        text.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 0\n}}\n"));
    }
    text.push_str("}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n");
    let bvh = from_text(&text, "wide", &BvhOptions::default()).unwrap();
    let query = format!("j1234{}", "x".repeat(20_000));
    let near = match bvh.model.joint_id(&query) {
        Err(ModelError::UnknownName { near, .. }) => near,
        other => panic!("{other:?}"),
    };
    // Names the query starts with come first, the longest (fewest edits) first.
    assert_eq!(&near[..4], ["j1234", "j123", "j12", "j1"]);
    assert_eq!(near.len(), 5);
    let frames = bvh.model.near_names(&query, 3);
    assert_eq!(frames, ["j1234", "j123", "j12"]);
}

// ---------------------------------------------------------------------------------------------
// Numbers whose kinematics overflow

#[test]
fn bvh_offsets_of_1e160_and_minus_1e308_are_refused_at_their_line() {
    for bad in ["0 1e160 0", "0 -1e308 0"] {
        let (line, msg) = bvh_error(&two_joint_bvh("Hand", bad, REST));
        assert_eq!(line, 8, "{msg}");
        assert!(
            msg.contains("magnitude at most 1e12 (Y of the OFFSET of joint \"Hand\")"),
            "{msg}"
        );
    }
}

#[test]
fn bvh_offsets_that_add_up_past_the_bound_are_refused_at_the_joint() {
    // Each offset is allowed alone; the End Site of Hand is 0.6e12 + 0.6e12 + 1 from the root.
    let mut text = two_joint_bvh("Hand", "0 6e11 0", REST);
    text = text.replacen("OFFSET 0 0 0", "OFFSET 0 6e11 0", 1);
    let (line, msg) = bvh_error(&text);
    assert_eq!(line, 8, "{msg}");
    assert!(
        msg.contains("joint \"Hand\" at 1.200e12") && msg.contains("within 1e12"),
        "{msg}"
    );
    // Just within the bound, it loads and its forward kinematics is finite and exact.
    let text =
        two_joint_bvh("Hand", "0 4e11 0", REST).replacen("OFFSET 0 0 0", "OFFSET 0 4e11 0", 1);
    let bvh = from_text(&text, "t", &BvhOptions::default()).unwrap();
    let end = bvh.model.frame("Hand_end").unwrap().0;
    assert_eq!(
        world_positions(&bvh.model, &bvh.clip.frames[0])[end],
        [0.0, 8e11 + 1.0, 0.0]
    );
}

#[test]
fn bvh_motion_values_beyond_the_bound_are_refused_at_their_line() {
    // A position channel of 1e308, and a rotation channel of 1e308 degrees.
    let (line, msg) = bvh_error(&two_joint_bvh("Hand", "0 1 0", "0 1e308 0 0 0 0 0 0 0"));
    assert_eq!(line, 19, "{msg}");
    assert!(
        msg.contains("value 2 of frame 1, Yposition of joint \"Hips\""),
        "{msg}"
    );
    let (line, msg) = bvh_error(&two_joint_bvh("Hand", "0 1 0", "0 0 0 0 0 0 0 0\n1e308"));
    assert_eq!(line, 20, "{msg}");
    assert!(
        msg.contains("value 9 of frame 1, Yrotation of joint \"Hand\""),
        "{msg}"
    );
    // Position channels whose sum with the offsets passes the bound: the root at 9e11 and the
    // joint 2e11 further, in frame 1.
    let text = two_joint_bvh("Hand", "0 2e11 0", "0 9e11 0 0 0 0 0 0 0");
    let (line, msg) = bvh_error(&text);
    assert_eq!(line, 19, "{msg}");
    assert!(
        msg.contains("joint \"Hand\" at 1.100e12 in frame 1"),
        "{msg}"
    );
}

#[test]
fn bvh_documents_scaled_past_the_bound_are_refused() {
    let doc = bvh::parse(&two_joint_bvh("Hand", "0 100 0", "0 50 0 0 0 0 0 0 0")).unwrap();
    // At rest the End Site is 101 from the root, in frame 1 151: times 1e10 both pass 1e12.
    let opts = BvhOptions {
        scale: 1e10,
        ..BvhOptions::default()
    };
    let err = from_document(doc.clone(), "t", &opts)
        .unwrap_err()
        .to_string();
    assert!(err.contains("'Hand'") && err.contains("1e12"), "{err}");
    // Scaled so that the rest pose fits (101 * 8e9 < 1e12) but frame 1 does not (151 * 8e9).
    let opts = BvhOptions {
        scale: 8e9,
        ..BvhOptions::default()
    };
    let err = from_document(doc, "t", &opts).unwrap_err().to_string();
    assert!(err.contains("frame 1"), "{err}");
}

#[test]
fn urdf_origins_whose_kinematics_overflow_are_refused_at_the_joint_line() {
    let err = urdf_error(&chain_urdf(3, "continuous", |i| {
        if i == 1 {
            "0 1e308 0".into()
        } else {
            "0 0 1".into()
        }
    }));
    // Joint j1 is on line 3 + 3 + 1.
    assert!(
        err.contains("line 7: joint or frame 'j1'") && err.contains("1e12"),
        "{err}"
    );
    // Origins that are each allowed but add up past the bound: the third one passes it.
    let err = urdf_error(&chain_urdf(3, "continuous", |_| "4e11 0 0".into()));
    assert!(err.contains("line 8: joint or frame 'j2'"), "{err}");
    // The travel of a prismatic joint counts.
    let xml = "<robot name=\"p\"><link name=\"a\"/><link name=\"b\"/>\n<joint name=\"slide\" \
               type=\"prismatic\"><parent link=\"a\"/><child link=\"b\"/><axis xyz=\"1 0 0\"/>\
               <limit lower=\"0\" upper=\"1e300\" effort=\"1\" velocity=\"1\"/></joint></robot>";
    let err = urdf_error(xml);
    assert!(err.contains("line 2: joint or frame 'slide'"), "{err}");
}

#[test]
fn models_beyond_the_reach_bound_are_refused_by_the_builder() {
    let mut b = ModelBuilder::new("far");
    b.joint(
        "a",
        None,
        JointKind::Spherical,
        Iso3::translation(0.0, 0.0, 0.0),
    );
    b.frame(
        "tip",
        Some("a"),
        Iso3::translation(2.0 * MAX_REACH, 0.0, 0.0),
    );
    let err = b.finish().unwrap_err();
    assert!(
        matches!(&err, ModelError::BadValue { name, .. } if name == "tip"),
        "{err:?}"
    );
    // Scaling a model past the bound is refused too.
    let mut b = ModelBuilder::new("near");
    b.joint(
        "a",
        None,
        JointKind::Spherical,
        Iso3::translation(1.0, 0.0, 0.0),
    );
    let m = b.finish().unwrap();
    assert!(m.scaled(1e6).is_ok());
    assert!(matches!(
        m.scaled(10.0 * MAX_REACH),
        Err(ModelError::BadValue { .. })
    ));
}

// ---------------------------------------------------------------------------------------------
// Files of another kind, ill-formed XML

#[test]
fn sdf_and_mjcf_roots_are_named() {
    let err = urdf_error("<?xml version=\"1.0\"?>\n<model name=\"x\"><link name=\"a\"/></model>");
    assert!(
        err.contains("line 2: the root element is <model>: this is an SDF file"),
        "{err}"
    );
    let err = urdf_error("<sdf version=\"1.6\"><model name=\"x\"/></sdf>");
    assert!(
        err.contains("line 1: the root element is <sdf>: this is an SDF file"),
        "{err}"
    );
    let err = urdf_error("<!-- a MuJoCo model -->\n\n<mujoco model=\"x\"><worldbody/></mujoco>");
    assert!(
        err.contains("line 3: the root element is <mujoco>: this is an MJCF (MuJoCo) file"),
        "{err}"
    );
    let err = urdf_error("<robots><robot name=\"r\"/></robots>");
    assert!(
        err.contains("expected the root element <robot>, found <robots>"),
        "{err}"
    );
}

#[test]
fn ill_formed_xml_is_refused_at_its_line() {
    let one = "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>\n<joint name=\"j\" \
               type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint></robot>\n";
    assert!(parse_urdf(one, &UrdfOptions::default()).is_ok());
    let err = urdf_error(&format!("{one}{one}"));
    assert!(
        err.contains("line 3: a second root element <robot>"),
        "{err}"
    );
    let err = urdf_error(&format!("{one}trailing words"));
    assert!(
        err.contains("line 3: text outside the root element"),
        "{err}"
    );
    let err = urdf_error(&one.replace("</joint>", "</jiont>"));
    assert!(
        err.contains(
            "line 2: expected </joint> (closing the element opened on line 2), found </jiont>"
        ),
        "{err}"
    );
    let err = urdf_error(&one.replace("</robot>\n", "\n\n"));
    assert!(
        err.contains("line 2: the document ends inside <robot> (opened on line 1)"),
        "{err}"
    );
    let err = urdf_error(&one.replace("name=\"j\"", "name=\"j\" =\"x\""));
    assert!(
        err.contains("line 2: column") && err.contains("ill-formed XML"),
        "{err}"
    );
}

#[test]
fn a_utf16_urdf_file_is_named() {
    let dir = scratch("utf16_urdf");
    let path = dir.join("robot.urdf");
    let xml = "<robot name=\"r\"><link name=\"a\"/></robot>";
    let mut bytes = vec![0xff, 0xfe];
    bytes.extend(xml.encode_utf16().flat_map(u16::to_le_bytes));
    std::fs::write(&path, bytes).unwrap();
    let err = load_urdf(&path, &UrdfOptions::default()).unwrap_err();
    assert!(matches!(err, UrdfError::Parse { .. }), "{err:?}");
    assert!(
        err.to_string().contains("line 1: the file is UTF-16 text"),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------
// BVH structure

#[test]
fn a_joint_without_channels_is_refused_at_its_line() {
    let text = two_joint_bvh("Hand", "0 1 0", "0 0 0 0 0 0")
        .replace("CHANNELS 3 Zrotation Xrotation Yrotation\n", "");
    let (line, msg) = bvh_error(&text);
    assert_eq!(line, 9, "{msg}");
    assert!(
        msg.contains("expected CHANNELS after the OFFSET of joint \"Hand\" (CHANNELS 0"),
        "{msg}"
    );
}

#[test]
fn frame_time_without_a_value_is_refused_at_its_line() {
    // Without the check, the first motion value would be read as the frame time.
    let text = two_joint_bvh("Hand", "0 1 0", REST).replace("Frame Time: 0.033", "Frame Time:");
    let (line, msg) = bvh_error(&text);
    assert_eq!(line, 18, "{msg}");
    assert!(
        msg.contains("expected the frame time in seconds after Frame Time: on the same line"),
        "{msg}"
    );
}

#[test]
fn a_utf16_bvh_file_is_named() {
    let dir = scratch("utf16_bvh");
    let path = dir.join("clip.bvh");
    let mut bytes = vec![0xff, 0xfe];
    bytes.extend(
        two_joint_bvh("Hand", "0 1 0", REST)
            .encode_utf16()
            .flat_map(u16::to_le_bytes),
    );
    std::fs::write(&path, bytes).unwrap();
    let err = load_bvh(&path, &BvhOptions::default()).unwrap_err();
    match err {
        BvhLoadError::Parse { error, .. } => {
            assert_eq!(error.line, 1);
            assert!(
                error.message.contains("looks like UTF-16"),
                "{}",
                error.message
            );
        }
        e => panic!("{e}"),
    }
}

#[test]
fn a_joint_named_like_an_end_site_is_refused_at_its_line() {
    // Joint `Hand_end` beside the End Site of `Hand`, whose frame the model names `Hand_end`.
    let text = two_joint_bvh("Hand", "0 1 0", REST).replace(
        "}\n}\n}\nMOTION",
        "}\n}\nJOINT Hand_end\n{\nOFFSET 1 0 0\nCHANNELS 0\n}\n}\nMOTION",
    );
    let (line, msg) = bvh_error(&text);
    assert_eq!(line, 15, "{msg}");
    assert!(msg.contains("found joint \"Hand_end\""), "{msg}");
    // A joint named like one of the joints a joint is split into: two rotation channels make
    // `Hand.Zrotation` and `Hand`.
    let text = two_joint_bvh("Hand", "0 1 0", "0 0 0 0 0 0 0 0")
        .replace(
            "CHANNELS 3 Zrotation Xrotation Yrotation",
            "CHANNELS 2 Zrotation Xrotation",
        )
        .replace(
            "}\n}\n}\nMOTION",
            "}\n}\nJOINT Hand.Zrotation\n{\nOFFSET 1 0 0\nCHANNELS 0\n}\n}\nMOTION",
        );
    let (line, msg) = bvh_error(&text);
    assert_eq!(line, 15, "{msg}");
    assert!(msg.contains("found joint \"Hand.Zrotation\""), "{msg}");
}

#[test]
fn what_loads_has_finite_forward_kinematics() {
    for text in [
        two_joint_bvh("Hand", "0 9e11 0", REST),
        two_joint_bvh(
            "Hand",
            "0 1 0",
            "1e11 -1e11 1e11 1e12 -1e12 1e12 1e12 1e12 1e12",
        ),
    ] {
        let bvh = from_text(&text, "t", &BvhOptions::default()).unwrap();
        for q in &bvh.clip.frames {
            assert_finite_fk(&bvh.model, q);
        }
        assert_finite_fk(&bvh.model, &bvh.model.random(3));
    }
}

#[test]
fn a_utf16_urdf_text_without_byte_order_mark_is_named() {
    let xml: String = "<robot name=\"r\"/>"
        .chars()
        .flat_map(|c| [c, '\0'])
        .collect();
    let err = urdf_error(&xml);
    assert!(
        err.contains("line 1: a NUL character: the text looks like UTF-16"),
        "{err}"
    );
}

#[test]
fn rig_stages_asking_for_more_than_the_iteration_cap_are_refused() {
    use sinew::humanoid::HumanoidMap;
    use sinew::limit::anatomical::{AnatomicalLimits, LimitPreset};
    use sinew::rig::desc::MAX_ITERATIONS;
    use sinew::rig::{Rig, RigDesc};
    let walk = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/bvh/games105_walk60.bvh"
    );
    let bvh = load_bvh(walk.as_ref(), &BvhOptions::default()).unwrap();
    let m = &bvh.model;
    let map = HumanoidMap::detect(m).unwrap();
    // The built-in rig, its spine stage or a whole-body pass after it asking for `iterations`,
    // read back from its JSON text.
    let rig = |stage: &str, iterations: usize| {
        let mut desc = RigDesc::humanoid();
        match stage {
            "spine" => {
                desc.stages[0] = sinew::rig::StageDesc::Spine {
                    solver: sinew::rig::SpineSolver::Dls,
                    iterations,
                }
            }
            _ => desc = desc.with_whole_body(0.05, iterations),
        }
        let desc = RigDesc::from_json(&desc.to_json()).unwrap();
        let limits = AnatomicalLimits::new(m, &map, &LimitPreset::humanoid()).unwrap();
        Rig::new(m, map.clone(), limits, desc)
    };
    for stage in ["spine", "whole_body"] {
        if let Err(e) = rig(stage, MAX_ITERATIONS) {
            panic!("{stage}: {e}");
        }
        for n in [MAX_ITERATIONS + 1, usize::MAX] {
            let Err(err) = rig(stage, n) else {
                panic!("{stage} with {n} iterations was accepted");
            };
            let err = err.to_string();
            assert!(
                err.contains(&format!("from 1 to {MAX_ITERATIONS}")),
                "{err}"
            );
        }
    }
}

#[test]
fn urdf_tree_errors_name_the_joint_line() {
    let doc = |joints: &str| {
        format!(
            "<robot name=\"r\">\n<link name=\"a\"/>\n<link name=\"b\"/>\n<link name=\"c\"/>\n\
             {joints}</robot>\n"
        )
    };
    let err = urdf_error(&doc(
        "<joint name=\"j\" type=\"fixed\"><parent link=\"nowhere\"/><child link=\"b\"/></joint>\n",
    ));
    assert!(
        err.contains("line 5: joint 'j' names parent link 'nowhere'"),
        "{err}"
    );
    let err = urdf_error(&doc(
        "<joint name=\"ab\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>\n\
         <joint name=\"cb\" type=\"fixed\"><parent link=\"c\"/><child link=\"b\"/></joint>\n",
    ));
    assert!(
        err.contains("line 6: link 'b' is the child of two joints, 'ab' and 'cb'"),
        "{err}"
    );
    let err = urdf_error(&doc(
        "<joint name=\"ab\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>\n\
         <joint name=\"bc\" type=\"fixed\"><parent link=\"b\"/><child link=\"c\"/>\
         <origin xyz=\"nan 0 0\"/></joint>\n",
    ));
    assert!(err.contains("line 6: joint 'bc': <origin>"), "{err}");
}
