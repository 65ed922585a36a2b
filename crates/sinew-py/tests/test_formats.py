"""sinew.load reads every model format of the library: glTF (the skin's joints at the rest pose
against the file's node transforms composed in NumPy), MJCF (every body against the poses MuJoCo
4.0.0 computed for the same qpos, recorded in data/mjcf/*.fk.json by bench/peers/mujoco_fk.py)
and SDF (Cassie's links at the zero configuration against the model-frame poses the file gives
them)."""

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import sinew
from conftest import DATA, quat_xyzw, rpy, transform


def quat_wxyz(q):
    w, x, y, z = q
    return quat_xyzw([x, y, z, w])


def gltf_node_matrix(node):
    if "matrix" in node:
        return np.asarray(node["matrix"], float).reshape(4, 4).T  # column-major in the file
    t = np.eye(4)
    t[:3, 3] = node.get("translation", [0, 0, 0])
    r = quat_xyzw(node.get("rotation", [0, 0, 0, 1]))
    s = np.diag(node.get("scale", [1, 1, 1]))
    t[:3, :3] = r @ s
    return t


@pytest.mark.parametrize("name", ["RiggedSimple.gltf", "RiggedFigure.gltf", "Fox.gltf"])
def test_gltf_joints_at_rest_are_where_the_scene_places_them(name):
    path = DATA / "gltf" / name
    doc = json.loads(path.read_text())
    nodes = doc["nodes"]
    world = {}

    def walk(i, parent):
        world[i] = parent @ gltf_node_matrix(nodes[i])
        for c in nodes[i].get("children", []):
            walk(c, world[i])

    scene = doc["scenes"][doc.get("scene", 0)]
    for root in scene["nodes"]:
        walk(root, np.eye(4))
    model = sinew.load(path)
    q = model.neutral()
    joints = doc["skins"][0]["joints"]
    size = max(np.linalg.norm(world[j][:3, 3]) for j in joints) + 1.0
    for j in joints:
        got = model.fk(q, frame=nodes[j]["name"])
        # The file holds 32-bit floats (relative precision 6e-8), which a node matrix's
        # rotation and a quaternion meet only to that precision: sinew's rest rotations are
        # orthonormal, NumPy composes the file's values as they are.
        assert np.linalg.norm(got[:3, 3] - world[j][:3, 3]) < 1e-6 * size, nodes[j]["name"]


def mujoco_joints(path):
    """The joints of an MJCF file's world body in MuJoCo's qpos order (document order), with
    their kinds ('free', 'ball' or a one-value joint) and the position of their body in its
    parent (a free joint's qpos is its body's world pose in MuJoCo; sinew's free joint moves
    the body from where the file places it)."""
    root = ET.parse(path).getroot()
    out = []

    def walk(body):
        pos = np.array([float(v) for v in body.get("pos", "0 0 0").split()])
        for child in body:
            if child.tag == "freejoint" or (child.tag == "joint" and child.get("type") == "free"):
                # The files here place free bodies without a rotation.
                assert body.get("quat") is None and body.get("euler") is None
                out.append((child.get("name"), "free", pos))
            elif child.tag == "joint":
                out.append((child.get("name"), child.get("type", "hinge"), pos))
            elif child.tag == "body":
                walk(child)

    walk(root.find("worldbody"))
    return out


@pytest.mark.parametrize("name", ["dm_control_humanoid", "dm_control_humanoid_CMU_V2020"])
def test_mjcf_bodies_match_mujoco(name):
    model = sinew.load(DATA / "mjcf" / f"{name}.xml")
    rec = json.loads((DATA / "mjcf" / f"{name}.fk.json").read_text())
    joints = mujoco_joints(DATA / "mjcf" / f"{name}.xml")
    assert sum(7 if k == "free" else 4 if k == "ball" else 1 for _, k, _ in joints) == rec["nq"]
    assert model.nq == rec["nq"]
    compared = 0
    for c in rec["configs"]:
        qpos = c["qpos"]
        q = np.zeros(model.nq)
        i = 0
        for jname, kind, body_pos in joints:
            k = model.q_index(jname)
            if kind == "free":
                # MuJoCo: x y z, then w x y z (the body's world pose); sinew: x y z, then
                # x y z w (the body moved from its place in the file).
                q[k : k + 3] = np.asarray(qpos[i : i + 3]) - body_pos
                w, x, y, z = qpos[i + 3 : i + 7]
                q[k + 3 : k + 7] = [x, y, z, w]
                i += 7
            elif kind == "ball":
                w, x, y, z = qpos[i : i + 4]
                q[k : k + 4] = [x, y, z, w]
                i += 4
            else:
                q[k] = qpos[i]
                i += 1
        for body, pose in c["bodies"].items():
            if body == "world":
                continue
            got = model.fk(q, frame=body)
            assert np.linalg.norm(got[:3, 3] - pose[:3]) < 1e-9, body
            assert np.linalg.norm(got[:3, :3] - quat_wxyz(pose[3:])) < 1e-9, body
            compared += 1
    assert compared >= 7 * 10


def test_sdf_links_at_zero_are_at_their_model_frame_poses():
    path = DATA / "sdf" / "cassie_v2.sdf"
    model = sinew.load(path)
    q = model.neutral()
    for name in model.joint_names:
        i = model.q_index(name)
        q[i] = 0.0  # every Cassie joint is revolute: zero is a valid configuration
    links = ET.parse(path).getroot().find("model").findall("link")
    assert len(links) > 10
    for link in links:
        pose = link.find("pose")
        x, y, z, r, p, yaw = (float(v) for v in pose.text.split())
        got = model.fk(q, frame=link.get("name"))
        want = transform(rpy(r, p, yaw), [x, y, z])
        assert np.linalg.norm(got[:3, 3] - want[:3, 3]) < 1e-12, link.get("name")
        assert np.linalg.norm(got[:3, :3] - want[:3, :3]) < 1e-12, link.get("name")


def test_a_malformed_mjcf_names_the_file(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body name='a'><joint type='hinge'/></body>")
    with pytest.raises(ValueError, match="bad.xml"):
        sinew.load(bad)


def test_an_unknown_extension_lists_the_formats(tmp_path):
    f = tmp_path / "robot.dae"
    f.write_text("x")
    with pytest.raises(ValueError, match=r"\.gltf.*\.sdf"):
        sinew.load(f)
