#!/usr/bin/env python3
"""MuJoCo's own forward kinematics of the MJCF models in data/mjcf, recorded for
crates/sinew/tests/mjcf.rs (which compares sinew's forward kinematics with them to 1e-9).

    python3 -m venv target/mujoco-venv && target/mujoco-venv/bin/pip install mujoco==4.0.0
    target/mujoco-venv/bin/python bench/peers/mujoco_fk.py

For each model, data/mjcf/<model>.fk.json holds MuJoCo's version and, for the file's own pose
(qpos0) and SAMPLES random configurations (fixed seed), the configuration `qpos` (MuJoCo's order
and layout: hinge and slide one number, ball `w x y z`, free `x y z w x y z`) and the world pose
of every body and every site as `[x, y, z, qw, qx, qy, qz]`. Hinge and slide joints take uniform
values within their range (within [-pi, pi] or [-0.5, 0.5] when unlimited), ball and free joints
uniform random rotations, free joints positions in [-1, 1]^3. Bodies and sites are named by their
MuJoCo names (unnamed ones as `body<i>`, `site<i>`).
"""

import json
import math
import random
from pathlib import Path

import mujoco
import numpy

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data" / "mjcf"
MODELS = ["dm_control_humanoid.xml", "dm_control_humanoid_CMU_V2020.xml", "features.xml"]
SAMPLES = 6
SEED = 20261217


def unit_quat(rng):
    # Shoemake's uniform random rotation.
    u1, u2, u3 = rng.random(), rng.random(), rng.random()
    a, b = math.sqrt(1 - u1), math.sqrt(u1)
    return [a * math.sin(2 * math.pi * u2), a * math.cos(2 * math.pi * u2),
            b * math.sin(2 * math.pi * u3), b * math.cos(2 * math.pi * u3)]


def sample(m, rng):
    q = list(m.qpos0)
    for j in range(m.njnt):
        a = m.jnt_qposadr[j]
        t = m.jnt_type[j]
        if t == mujoco.mjtJoint.mjJNT_FREE:
            q[a:a + 3] = [rng.uniform(-1, 1) for _ in range(3)]
            q[a + 3:a + 7] = unit_quat(rng)
        elif t == mujoco.mjtJoint.mjJNT_BALL:
            q[a:a + 4] = unit_quat(rng)
        else:
            if m.jnt_limited[j]:
                lo, hi = m.jnt_range[j]
            elif t == mujoco.mjtJoint.mjJNT_HINGE:
                lo, hi = -math.pi, math.pi
            else:
                lo, hi = -0.5, 0.5
            q[a] = rng.uniform(lo, hi)
    return q


def poses(m, d):
    def quat_of(mat):
        out = numpy.zeros(4)
        mujoco.mju_mat2Quat(out, mat)
        return list(map(float, out))

    bodies = {}
    for b in range(m.nbody):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        bodies[name] = list(map(float, d.xpos[b])) + list(map(float, d.xquat[b]))
    sites = {}
    for s in range(m.nsite):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, s) or f"site{s}"
        sites[name] = list(map(float, d.site_xpos[s])) + quat_of(d.site_xmat[s])
    return bodies, sites


def main():
    rng = random.Random(SEED)
    for name in MODELS:
        m = mujoco.MjModel.from_xml_path(str(DATA / name))
        d = mujoco.MjData(m)
        configs = []
        for k in range(SAMPLES + 1):
            q = list(map(float, m.qpos0)) if k == 0 else sample(m, rng)
            d.qpos[:] = q
            mujoco.mj_kinematics(m, d)
            bodies, sites = poses(m, d)
            configs.append({"qpos": q, "bodies": bodies, "sites": sites})
        out = {
            "model": name,
            "mujoco": mujoco.__version__,
            "nq": m.nq,
            "configs": configs,
        }
        path = DATA / (Path(name).stem + ".fk.json")
        path.write_text(json.dumps(out, indent=1) + "\n")
        print(f"{path.relative_to(ROOT)}: {len(configs)} configurations, {m.nbody} bodies, {m.nsite} sites")


if __name__ == "__main__":
    main()
