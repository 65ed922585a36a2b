//! Arms built from published kinematic parameters, for the closed-form tests.
#![allow(dead_code)]

use sinew::math::Real;

/// A URDF of six revolute joints from the product-of-exponentials parameters `h` (axes) and
/// `p` (the offsets from each joint to the next at zero, the last to the tool), all in the base
/// frame, as the IK-Geo papers write them; every joint limited to `limit` [rad].
pub fn urdf_from_hp(name: &str, h: &[[Real; 3]; 6], p: &[[Real; 3]; 7], limit: Real) -> String {
    let mut s = format!("<robot name=\"{name}\">\n<link name=\"base\"/>\n");
    let mut parent = "base".to_string();
    for k in 0..6 {
        let child = format!("l{}", k + 1);
        s += &format!(
            "<link name=\"{child}\"/>\n<joint name=\"j{}\" type=\"revolute\"><parent link=\"{parent}\"/><child link=\"{child}\"/><origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/><axis xyz=\"{} {} {}\"/><limit lower=\"{}\" upper=\"{}\" effort=\"1\" velocity=\"1\"/></joint>\n",
            k + 1,
            p[k][0],
            p[k][1],
            p[k][2],
            h[k][0],
            h[k][1],
            h[k][2],
            -limit,
            limit
        );
        parent = child;
    }
    s += &format!(
        "<link name=\"tool\"/>\n<joint name=\"jt\" type=\"fixed\"><parent link=\"{parent}\"/><child link=\"tool\"/><origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/></joint>\n</robot>\n",
        p[6][0], p[6][1], p[6][2]
    );
    s
}

/// ABB IRB 6640-185/2.8 with the parameters of the IK-Geo test suite (Elias and Wen, "IK-Geo:
/// Unified robot inverse kinematics using subproblem decomposition", 2024; the `irb6640` robot
/// of the ik-geo package): axes z, y, y, x, y, x; links 0.32 m out and 0.78 m up to joint 2,
/// 1.075 m up to joint 3, 1.1425 m forward and 0.2 m up to the wrist, 0.2 m to the flange.
pub const IRB6640_H: [[Real; 3]; 6] = [
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [1.0, 0.0, 0.0],
];
/// See [`IRB6640_H`].
pub const IRB6640_P: [[Real; 3]; 7] = [
    [0.0, 0.0, 0.0],
    [0.32, 0.0, 0.78],
    [0.0, 0.0, 1.075],
    [1.1425, 0.0, 0.2],
    [0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0],
    [0.2, 0.0, 0.0],
];

/// KUKA KR 6 R700 sixx from its ortho-parallel parameters (Brandstötter, Angerer and Hofbaur,
/// "An analytical solution of the inverse kinematics problem of industrial serial manipulators
/// with an ortho-parallel basis and a spherical wrist", Austrian Robotics Workshop 2014, table
/// 2: a1 = 0.025, a2 = -0.035, b = 0, c1 = 0.400, c2 = 0.315, c3 = 0.365, c4 = 0.080 m), at
/// zero the arm pointing up: axes z, y, y, z, y, z.
pub const KR6_H: [[Real; 3]; 6] = [
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];
/// See [`KR6_H`].
pub const KR6_P: [[Real; 3]; 7] = [
    [0.0, 0.0, 0.0],
    [0.025, 0.0, 0.400],
    [0.0, 0.0, 0.315],
    [-0.035, 0.0, 0.365],
    [0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0],
    [0.0, 0.0, 0.080],
];
