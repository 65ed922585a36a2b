//! The retarget's public functions refuse foreign input (a map of another model, a frame past
//! the plan, a configuration of the wrong length, a plan of another length) with a typed error
//! and write nothing; the valid calls are checked against values computed another way.

use sinew::humanoid::{HumanoidMap, Side};
use sinew::io::bvh::{Bvh, BvhOptions, load_bvh};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::model::ModelError;
use sinew::model::config::ConfigError;
use sinew::retarget::mapping::BodyMap;
use sinew::retarget::plan::Plan;
use sinew::retarget::scale::Segments;
use sinew::retarget::solve::FrameSolver;
use sinew::retarget::{KeyBody, RetargetError, RetargetOptions, Target, output};
use std::path::Path;

fn g1() -> Target {
    Target::from_urdf(sinew::io::builtin::builtin("g1").unwrap().text, None).unwrap()
}

fn clip(name: &str) -> Bvh {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/bvh")
        .join(name);
    load_bvh(&path, &BvhOptions::default()).unwrap()
}

#[test]
fn maps_and_segments_refuse_other_models_and_short_configurations() {
    let walk = clip("games105_walk60.bvh");
    let hm = HumanoidMap::detect(&walk.model).unwrap();
    // A humanoid map of the walk's skeleton given with a two-joint arm: its joints are not
    // the arm's.
    let arm = sinew_testkit::chains::planar(2);
    let e = BodyMap::from_humanoid(&arm, &hm).unwrap_err();
    assert!(matches!(e, RetargetError::Humanoid(_)), "{e:?}");
    let t = g1();
    let src = BodyMap::from_humanoid(&walk.model, &hm).unwrap();
    // Segments: a configuration of the wrong length, and the source's map on the G1.
    let nq = t.model.nq();
    let e = Segments::measure(&t.model, &t.map, &vec![0.0; nq - 1]).unwrap_err();
    assert_eq!(
        e,
        RetargetError::Config(ConfigError::Length {
            expected: nq,
            found: nq - 1
        })
    );
    let mut foreign = t.map.clone();
    let count = t.model.frames().len();
    foreign.set(KeyBody::Pelvis, Some(sinew::model::FrameId(count + 3)));
    let e = Segments::measure(&t.model, &foreign, &t.rest).unwrap_err();
    assert_eq!(
        e,
        RetargetError::Model(ModelError::OutOfRange {
            what: "frame",
            index: count + 3,
            count
        })
    );
    let mut missing = t.map.clone();
    missing.set(KeyBody::Hip(Side::Left), None);
    let e = Segments::measure(&t.model, &missing, &t.rest).unwrap_err();
    assert!(matches!(e, RetargetError::MissingBodies { .. }), "{e:?}");
    // The valid call: leg = hip-knee + knee-ankle, from the forward kinematics' frame positions.
    let s = Segments::measure(&t.model, &t.map, &t.rest).unwrap();
    let mut ws = Workspace::new(&t.model);
    forward_kinematics(&t.model, &t.rest, &mut ws).unwrap();
    let p = |k| ws.frame_position(&t.model, t.map.get(k).unwrap()).unwrap();
    let leg = |s| {
        (p(KeyBody::Hip(s)) - p(KeyBody::Knee(s))).norm()
            + (p(KeyBody::Knee(s)) - p(KeyBody::Ankle(s))).norm()
    };
    let expected = 0.5 * (leg(Side::Left) + leg(Side::Right));
    assert!((s.leg - expected).abs() < 1e-12, "{} vs {expected}", s.leg);
    // A plan of the walk's clip with a frame of another skeleton's length is refused.
    let mut short = walk.clip.clone();
    short.frames[3].pop();
    let opts = RetargetOptions::default();
    let e = Plan::new(&walk.model, &hm, &src, &short, &t, &opts).unwrap_err();
    assert!(
        matches!(e, RetargetError::Config(ConfigError::Length { .. })),
        "{e:?}"
    );
}

#[test]
fn the_frame_solver_and_the_writers_refuse_frames_past_the_plan_and_short_configurations() {
    let walk = clip("games105_walk60.bvh");
    let hm = HumanoidMap::detect(&walk.model).unwrap();
    let src = BodyMap::from_humanoid(&walk.model, &hm).unwrap();
    let t = g1();
    let opts = RetargetOptions::default();
    let plan = Plan::new(&walk.model, &hm, &src, &walk.clip, &t, &opts).unwrap();
    // A plan whose per-frame targets are not all of its length.
    let mut cut = plan.clone();
    cut.pelvis.pop();
    let e = FrameSolver::new(&t, &cut, &opts, 60.0).err().unwrap();
    assert!(
        matches!(e, RetargetError::BadOption { name: "plan", .. }),
        "{e:?}"
    );
    let mut solver = FrameSolver::new(&t, &plan, &opts, 60.0).unwrap();
    let mut q = t.rest.clone();
    solver.start(&plan, &mut q).unwrap();
    solver.frame(&plan, 0, &mut q).unwrap();
    let before = q.clone();
    let e = solver.frame(&plan, plan.n, &mut q).unwrap_err();
    assert_eq!(
        e,
        RetargetError::FrameOutOfRange {
            frame: plan.n,
            frames: plan.n
        }
    );
    assert_eq!(q, before);
    let mut long = q.clone();
    long.push(0.0);
    let e = solver.frame(&plan, 1, &mut long).unwrap_err();
    assert!(
        matches!(e, RetargetError::Config(ConfigError::Length { .. })),
        "{e:?}"
    );
    // A plan of another length than the solver's.
    let mut shorter = plan.clone();
    shorter.n -= 1;
    shorter.pelvis.pop();
    let e = solver.frame(&shorter, 1, &mut q).unwrap_err();
    assert!(
        matches!(e, RetargetError::BadOption { name: "plan", .. }),
        "{e:?}"
    );
    assert_eq!(q, before);
    // The writers: a frame of the wrong length is invalid input and nothing is written.
    let frames = vec![before.clone(), before[..before.len() - 2].to_vec()];
    let mut buf = Vec::new();
    let e = output::write_csv(&t, &frames, true, &mut buf).unwrap_err();
    assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
    assert!(buf.is_empty());
    assert!(output::arrays(&t, &frames, 60.0).is_err());
    assert!(output::body_positions(&t, &frames).is_err());
    // The valid frame: each body position is the forward kinematics' own.
    let (names, pos) = output::body_positions(&t, &frames[..1]).unwrap();
    let mut ws = Workspace::new(&t.model);
    forward_kinematics(&t.model, &before, &mut ws).unwrap();
    for (k, n) in names.iter().enumerate() {
        let f = t.model.frame(n).unwrap();
        let p = ws.frame_position(&t.model, f).unwrap();
        assert!(
            (p - nalgebra::Vector3::from(pos[0][k])).norm() < 1e-12,
            "{n}"
        );
    }
}
