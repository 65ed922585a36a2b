"""Forward kinematics against a second formulation: every URDF of data/ composed in NumPy from
the file's own joint origins and axes, and BVH clips composed from the file's offsets, channels
and Euler angles."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import sinew
from conftest import DATA, quat_xyzw, rot_axis, rpy, transform

URDFS = sorted(p.name for p in (DATA / "urdf").glob("*.urdf"))


def urdf_fk(path, model, q):
    """World pose of every link: T(child) = T(parent) * origin * motion(q), from the XML."""
    root = ET.parse(path).getroot()
    joints = root.findall("joint")
    children = {j.find("child").get("link") for j in joints}
    links = [l.get("name") for l in root.findall("link")]
    base = [l for l in links if l not in children]
    assert len(base) == 1
    poses = {base[0]: np.eye(4)}
    by_parent = {}
    for j in joints:
        by_parent.setdefault(j.find("parent").get("link"), []).append(j)
    stack = [base[0]]
    while stack:
        parent = stack.pop()
        for j in by_parent.get(parent, []):
            o = j.find("origin")
            xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
            r = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
            t = poses[parent] @ transform(rpy(*r), xyz)
            a = j.find("axis")
            axis = [float(v) for v in a.get("xyz").split()] if a is not None else [1, 0, 0]
            kind = j.get("type")
            mimic = j.find("mimic")
            if mimic is not None:
                # sinew freezes a mimic joint where it is with its master at zero: the offset.
                value = float(mimic.get("offset", "0"))
            elif kind in ("revolute", "continuous", "prismatic"):
                value = q[model.q_index(j.get("name"))]
            if kind in ("revolute", "continuous"):
                t = t @ transform(rot_axis(axis, value), [0, 0, 0])
            elif kind == "prismatic":
                t = t @ transform(np.eye(3), value * np.asarray(axis) / np.linalg.norm(axis))
            elif kind == "floating":
                i = model.q_index(j.get("name"))
                t = t @ transform(quat_xyzw(q[i + 3 : i + 7]), q[i : i + 3])
            else:
                assert kind == "fixed", kind
            child = j.find("child").get("link")
            poses[child] = t
            stack.append(child)
    return poses


def link_frame(model, link):
    """The frame of a link: its own name, or `<link>_link` when a joint has the link's name."""
    joints = set(model.joint_names)
    name = link
    while name in joints:
        name += "_link"
    return name


@pytest.mark.parametrize("urdf", URDFS)
def test_fk_matches_the_urdf_composed_in_numpy(urdf):
    path = DATA / "urdf" / urdf
    model = sinew.load(str(path))
    for seed in range(5):
        q = model.random(seed)
        expected = urdf_fk(path, model, q)
        every = model.fk(q)
        assert every.shape == (len(model.frame_names), 4, 4)
        for link, pose in expected.items():
            name = link_frame(model, link)
            i = model.frame_names.index(name)
            np.testing.assert_allclose(every[i], pose, atol=1e-9, err_msg=f"{urdf}: {link}")
            np.testing.assert_allclose(model.fk(q, name), pose, atol=1e-9)


def bvh_positions(path):
    """World positions of every joint and End Site on every frame, from the BVH text alone."""
    tokens = path.read_text().split()
    joints = []  # (name, parent, offset, channels)
    ends = []  # (name, parent joint, offset)
    stack = []
    i = 0
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            joints.append([tokens[i + 1], stack[-1] if stack else None, None, []])
            i += 2
        elif t == "End":
            parent = stack[-1]
            count = sum(1 for e in ends if e[1] == parent)
            name = joints[parent][0] + "_end" + ("" if count == 0 else str(count + 1))
            off = [float(v) for v in tokens[i + 4 : i + 7]]
            assert tokens[i + 2] == "{" and tokens[i + 3] == "OFFSET" and tokens[i + 7] == "}"
            ends.append((name, parent, off))
            i += 8
        elif t == "{":
            stack.append(len(joints) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[stack[-1]][2] = [float(v) for v in tokens[i + 1 : i + 4]]
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            joints[stack[-1]][3] = tokens[i + 2 : i + 2 + n]
            i += 2 + n
        else:
            i += 1  # HIERARCHY
    frames = int(tokens[i + 2])
    values = np.array([float(v) for v in tokens[i + 6 :]]).reshape(frames, -1)
    out = np.zeros((frames, len(joints) + len(ends), 3))
    axes = {"X": [1, 0, 0], "Y": [0, 1, 0], "Z": [0, 0, 1]}
    for f in range(frames):
        col = 0
        world = []
        for k, (name, parent, off, chans) in enumerate(joints):
            local = transform(np.eye(3), off)
            rot = np.eye(3)
            pos = np.zeros(3)
            for c in chans:
                v = values[f, col]
                col += 1
                if c.endswith("position"):
                    pos[{"X": 0, "Y": 1, "Z": 2}[c[0]]] = v
                else:
                    rot = rot @ rot_axis(axes[c[0]], math.radians(v))
            local = transform(rot, np.asarray(off) + pos)
            world.append(local if parent is None else world[parent] @ local)
            out[f, k] = world[k][:3, 3]
        for e, (name, parent, off) in enumerate(ends):
            out[f, len(joints) + e] = (world[parent] @ np.array([*off, 1.0]))[:3]
    names = [j[0] for j in joints] + [e[0] for e in ends]
    return names, out


@pytest.mark.parametrize("bvh", ["games105_walk60.bvh", "cmu_131_01.bvh", "games105_idle.bvh"])
def test_clip_positions_match_the_bvh_composed_in_numpy(bvh):
    path = DATA / "bvh" / bvh
    clip = sinew.load_clip(str(path))
    names, expected = bvh_positions(path)
    got = clip.positions()
    assert got.shape == (len(clip), len(clip.model.frame_names), 3)
    order = [clip.model.frame_names.index(n) for n in names]
    scale = np.abs(expected).max()
    np.testing.assert_allclose(got[:, order, :], expected, atol=1e-9 * scale)
    # The same from Model.fk on one frame.
    every = clip.model.fk(clip.q[7])
    np.testing.assert_allclose(every[order, :3, 3], expected[7], atol=1e-9 * scale)


def test_jacobian_matches_finite_differences_of_fk():
    model = sinew.load("panda")
    q = model.random(3)
    jac = model.jacobian(q, "panda_hand_tcp")
    assert jac.shape == (6, model.nv)
    h = 1e-6
    for k in range(model.nv):
        dq = np.zeros(model.nq)
        dq[k] = h
        a = model.fk(q + dq, "panda_hand_tcp")
        b = model.fk(q - dq, "panda_hand_tcp")
        np.testing.assert_allclose(jac[:3, k], (a[:3, 3] - b[:3, 3]) / (2 * h), atol=1e-6)
        # Angular column: the skew part of dR R^T.
        w = (a[:3, :3] - b[:3, :3]) / (2 * h) @ model.fk(q, "panda_hand_tcp")[:3, :3].T
        np.testing.assert_allclose(jac[3:, k], [w[2, 1], w[0, 2], w[1, 0]], atol=1e-6)
    # With the base at the tool's own link chain start, the same columns.
    np.testing.assert_allclose(model.jacobian(q, "panda_hand_tcp", base="panda_link0"), jac, atol=1e-12)


@pytest.mark.parametrize("robot", ["panda", str(DATA / "urdf" / "solo12.urdf")])
def test_floating_base_moves_every_frame_with_the_root(robot):
    fixed = sinew.load(robot)
    floating = sinew.load(robot, floating_base=True)
    assert floating.nq == fixed.nq + 7 and floating.nv == fixed.nv + 6
    assert floating.joint_names == ["root_joint", *fixed.joint_names]
    assert set(floating.frame_names) == {"root_joint", *fixed.frame_names}
    # q is the root's translation and quaternion, then the fixed model's q.
    for j in fixed.joint_names:
        assert floating.q_index(j) == fixed.q_index(j) + 7
    rng = np.random.default_rng(4)
    for seed in range(3):
        q = fixed.random(seed)
        t = rng.normal(size=3)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        qf = np.concatenate([t, quat, q])
        root = transform(quat_xyzw(quat), t)
        for name in fixed.frame_names:
            np.testing.assert_allclose(floating.fk(qf, name), root @ fixed.fk(q, name), atol=1e-9)
    with pytest.raises(ValueError, match="already has a free root"):
        sinew.load("humanoid", floating_base=True)
