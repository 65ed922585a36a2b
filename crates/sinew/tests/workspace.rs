//! The sampled workspace (`sinew::workspace`) against bounds and closed forms the tests work out
//! themselves: the UR5 (data/urdf/ur5.urdf) within the sum of its link lengths, and a chain
//! built here, two revolute links in a plane raised by a prismatic joint, whose workspace is an
//! annular cylinder of known volume and whose manipulability is a function of the tip's
//! distance from the axis.

use sinew::io::urdf::{UrdfOptions, load_urdf};
use sinew::kinematics::serial::{SerialChain, SerialState};
use sinew::kinematics::{Workspace, forward_kinematics};
use sinew::math::{Iso3, Real, Vec3};
use sinew::model::{Chain, JointKind, JointLimit, ModelBuilder};
use sinew::workspace::{WorkspaceError, WorkspaceOptions, sample};
use std::f64::consts::PI;
use std::path::Path;

const L1: Real = 0.6;
const L2: Real = 0.4;
const H: Real = 0.5;

/// A prismatic joint along z (travel 0 to H), then two revolute joints about z with links L1
/// and L2 along x: the tip sweeps the annulus L1 - L2 <= r <= L1 + L2 at every height 0..H.
fn lift_and_two_links() -> (sinew::model::Model, Chain) {
    let mut b = ModelBuilder::new("planar");
    b.joint_with_limit(
        "lift",
        None,
        JointKind::Prismatic {
            axis: Vec3::z_axis(),
        },
        Iso3::identity(),
        JointLimit::Range {
            lower: 0.0,
            upper: H,
        },
    );
    b.joint(
        "shoulder",
        Some("lift"),
        JointKind::Revolute {
            axis: Vec3::z_axis(),
        },
        Iso3::identity(),
    );
    b.joint(
        "elbow",
        Some("shoulder"),
        JointKind::Revolute {
            axis: Vec3::z_axis(),
        },
        Iso3::translation(L1, 0.0, 0.0),
    );
    b.frame("base", None, Iso3::identity());
    b.frame("hand", Some("elbow"), Iso3::translation(L2, 0.0, 0.0));
    let m = b.finish().unwrap();
    let c = Chain::by_name(&m, "base", "hand").unwrap();
    (m, c)
}

#[test]
fn an_annular_cylinder_has_its_reach_volume_and_manipulability() {
    let (m, c) = lift_and_two_links();
    let serial = SerialChain::new(&m, &c).unwrap();
    let opts = WorkspaceOptions {
        samples: 200_000,
        ..WorkspaceOptions::default()
    };
    let map = sample(&serial, &opts).unwrap();
    let (r_out, r_in) = (L1 + L2, L1 - L2);
    // Reach: the outer rim at the top, sqrt(1 + 0.25); sampling comes within the square of
    // the elbow's smallest sampled angle, far inside 1e-3.
    let reach = (r_out * r_out + H * H).sqrt();
    assert!(
        map.reach <= reach + 1e-12 && map.reach >= reach - 1e-3,
        "{}",
        map.reach
    );
    for s in &map.samples {
        let r = s.position.xy().norm();
        assert!(r >= r_in - 1e-12 && r <= r_out + 1e-12, "{s:?}");
        assert!(s.position.z >= -1e-12 && s.position.z <= H + 1e-12);
        // J = [z 0; z x p, z; z x (p - elbow), z]: det(J^T J) depends on |p| only, through
        // cos q2 = (|p|^2 - L1^2 - L2^2) / (2 L1 L2).
        let p2 = r * r;
        let c2 = (p2 - L1 * L1 - L2 * L2) / (2.0 * L1 * L2);
        let a12 = L2 * L2 + L1 * L2 * c2;
        let det = (p2 + 1.0) * (L2 * L2 + 1.0) - (a12 + 1.0).powi(2);
        assert!(
            (s.manipulability - det.max(0.0).sqrt()).abs() < 1e-9,
            "{s:?} vs {}",
            det.sqrt()
        );
        assert_eq!(s.solutions, None, "no closed form for three joints");
    }
    assert!(map.solutions.is_none());
    // Volume: pi (r_out^2 - r_in^2) H. The voxel estimate counts whole voxels wherever the
    // boundary passes (over by up to the area of the boundary times the voxel's edge) and
    // misses voxels no sample fell in; within one voxel layer of the boundary here.
    let volume = PI * (r_out * r_out - r_in * r_in) * H;
    let area = 2.0 * PI * (r_out + r_in) * H + 2.0 * PI * (r_out * r_out - r_in * r_in);
    assert!(
        (map.volume - volume).abs() <= area * map.voxel,
        "{} vs {volume} (voxel {})",
        map.volume,
        map.voxel
    );
    assert_eq!(
        map.volume,
        map.voxels as Real * map.voxel.powi(3),
        "the volume is the voxel count times the voxel volume"
    );
    // The same seed gives the same map.
    let again = sample(&serial, &opts).unwrap();
    assert_eq!(again.samples, map.samples);
}

#[test]
fn the_ur5_reaches_within_the_sum_of_its_links_and_each_sample_has_its_solution() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/urdf/ur5.urdf");
    let model = load_urdf(&p, &UrdfOptions::default()).unwrap().model;
    let chain = Chain::by_name(&model, "base_link", "tool0").unwrap();
    let serial = SerialChain::new(&model, &chain).unwrap();
    // Each link carries the next joint's origin at a fixed distance from its own joint's:
    // the tip is never farther from the base origin than the sum of those distances.
    let links = |q: &[Real]| {
        let mut st = SerialState::default();
        serial.forward(q, &mut st).unwrap();
        let mut sum = st.origin[0].norm();
        for k in 1..6 {
            sum += (st.origin[k] - st.origin[k - 1]).norm();
        }
        sum + (st.tip_position - st.origin[5]).norm()
    };
    let bound = links(&[0.0; 6]);
    assert!((links(&[0.3, -1.0, 2.0, 0.5, -0.7, 1.1]) - bound).abs() < 1e-12);
    let opts = WorkspaceOptions {
        samples: 5000,
        seed: 3,
        ..WorkspaceOptions::default()
    };
    let map = sample(&serial, &opts).unwrap();
    assert!(map.reach <= bound, "{} > {bound}", map.reach);
    for s in &map.samples {
        assert!(s.position.norm() <= map.reach);
        // The sampled configuration itself is one of its pose's solutions.
        let (n, within) = s.solutions.unwrap();
        assert!((1..=8).contains(&n) && within <= n, "{s:?}");
        assert!(s.manipulability.is_finite() && s.manipulability >= 0.0);
    }
    // The reach is the distance of the configuration it names, by the generic kinematics.
    let mut q = model.neutral();
    serial.scatter(&map.reach_configuration, &mut q).unwrap();
    let mut ws = Workspace::new(&model);
    forward_kinematics(&model, &q, &mut ws).unwrap();
    let tip = ws.frame_pose(&model, chain.base).unwrap().inverse()
        * ws.frame_pose(&model, chain.effector).unwrap();
    assert!((tip.translation.vector.norm() - map.reach).abs() < 1e-12);
    let counts = map.solutions.unwrap();
    assert_eq!(counts.histogram.iter().sum::<usize>(), 5000);
    assert_eq!(counts.histogram[0], 0);
}

#[test]
fn bad_options_and_unbounded_chains_are_refused() {
    let (m, c) = lift_and_two_links();
    let serial = SerialChain::new(&m, &c).unwrap();
    let bad = |o: WorkspaceOptions| sample(&serial, &o).unwrap_err();
    assert_eq!(
        bad(WorkspaceOptions {
            samples: 0,
            ..Default::default()
        }),
        WorkspaceError::Samples(0)
    );
    for v in [0.0, -1.0, Real::NAN, Real::INFINITY] {
        assert!(matches!(
            bad(WorkspaceOptions {
                voxel: Some(v),
                ..Default::default()
            }),
            WorkspaceError::Voxel(_)
        ));
    }
    // A prismatic joint without limits: unbounded.
    let mut b = ModelBuilder::new("rail");
    b.joint(
        "slide",
        None,
        JointKind::Prismatic {
            axis: Vec3::x_axis(),
        },
        Iso3::identity(),
    );
    b.frame("base", None, Iso3::identity());
    b.frame("cart", Some("slide"), Iso3::identity());
    let m = b.finish().unwrap();
    let c = Chain::by_name(&m, "base", "cart").unwrap();
    let s = SerialChain::new(&m, &c).unwrap();
    assert_eq!(
        sample(&s, &WorkspaceOptions::default()).unwrap_err(),
        WorkspaceError::Unbounded(0)
    );
}
