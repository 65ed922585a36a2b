#!/usr/bin/env python3
"""Solution counts of the ik-geo package (PyPI `ik-geo==1.0.3`, Elias and Wen's subproblem
decomposition, Rust inside) for fixed random configurations of the UR5 (data/urdf/ur5.urdf,
base_link to tool0), the ABB IRB 6640 and the KUKA KR 6 R700 (the parameters of
crates/sinew/tests/closed_form.rs), written to data/closed_form/ik_geo_counts.csv.

    python3 -m venv target/ikgeo-venv && target/ikgeo-venv/bin/pip install ik-geo==1.0.3
    target/ikgeo-venv/bin/python bench/peers/ik_geo_counts.py

Each row: the arm, the configuration q1..q6 (rad), the tip pose it gives by this script's own
forward kinematics (position x y z [m], rotation as the quaternion w x y z), and `count`, the
number of distinct exact solutions ik-geo returns (least-squares answers dropped, solutions
closer than 1e-6 rad in every joint counted once, each checked against the pose by this
script's forward kinematics to 1e-8). crates/sinew/tests/closed_form_peer.rs compares sinew's
counts with these. Plain Python: the UR5's axes and offsets are read from its URDF here.
"""

import math
import random
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from ik_geo import Robot

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "data" / "closed_form" / "ik_geo_counts.csv"
POSES = 400
SEED = 20261217


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def matvec(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


def transpose(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def add(a, b):
    return [x + y for x, y in zip(a, b)]


def rot(k, t):
    c, s = math.cos(t), math.sin(t)
    x, y, z = k
    v = 1.0 - c
    return [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]


def rpy(r, p, y):
    # URDF: R = Rz(yaw) Ry(pitch) Rx(roll).
    return matmul(rot([0, 0, 1], y), matmul(rot([0, 1, 0], p), rot([1, 0, 0], r)))


def urdf_hp(path, base, tip):
    """Axes H, offsets P (ik-geo's layout) and the tip's rotation at zero of a URDF chain."""
    joints = {}
    for j in ET.parse(path).getroot().findall("joint"):
        joints[j.find("child").get("link")] = j
    chain = []
    link = tip
    while link != base:
        j = joints[link]
        chain.append(j)
        link = j.find("parent").get("link")
    chain.reverse()
    r = [[1.0 if i == k else 0.0 for k in range(3)] for i in range(3)]
    t = [0.0, 0.0, 0.0]
    h, points = [], []
    for j in chain:
        o = j.find("origin")
        xyz = [float(v) for v in o.get("xyz", "0 0 0").split()]
        ang = [float(v) for v in o.get("rpy", "0 0 0").split()]
        t = add(t, matvec(r, xyz))
        r = matmul(r, rpy(*ang))
        if j.get("type") in ("revolute", "continuous"):
            a = [float(v) for v in j.find("axis").get("xyz").split()]
            h.append(matvec(r, a))
            points.append(t)
    p = [points[0]] + [[b - a for a, b in zip(points[i - 1], points[i])] for i in range(1, 6)]
    p.append([b - a for a, b in zip(points[5], t)])
    return h, p, r


def fk(h, p, r0, q):
    r = [[1.0 if i == k else 0.0 for k in range(3)] for i in range(3)]
    t = list(p[0])
    for i in range(6):
        r = matmul(r, rot(h[i], q[i]))
        t = add(t, matvec(r, p[i + 1]))
    return matmul(r, r0), t


def quat(r):
    w = math.sqrt(max(0.0, 1.0 + r[0][0] + r[1][1] + r[2][2])) / 2.0
    x = math.copysign(math.sqrt(max(0.0, 1.0 + r[0][0] - r[1][1] - r[2][2])) / 2.0, r[2][1] - r[1][2])
    y = math.copysign(math.sqrt(max(0.0, 1.0 - r[0][0] + r[1][1] - r[2][2])) / 2.0, r[0][2] - r[2][0])
    z = math.copysign(math.sqrt(max(0.0, 1.0 - r[0][0] - r[1][1] + r[2][2])) / 2.0, r[1][0] - r[0][1])
    return [w, x, y, z]


def wrap(x):
    return (x + math.pi) % (2.0 * math.pi) - math.pi


IRB6640_H = [[0, 0, 1], [0, 1, 0], [0, 1, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0]]
IRB6640_P = [[0, 0, 0], [0.32, 0, 0.78], [0, 0, 1.075], [1.1425, 0, 0.2], [0, 0, 0], [0, 0, 0], [0.2, 0, 0]]
KR6_H = [[0, 0, 1], [0, 1, 0], [0, 1, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1]]
KR6_P = [[0, 0, 0], [0.025, 0, 0.4], [0, 0, 0.315], [-0.035, 0, 0.365], [0, 0, 0], [0, 0, 0], [0, 0, 0.08]]
IDENTITY = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]


def main():
    ur5_h, ur5_p, ur5_r0 = urdf_hp(ROOT / "data" / "urdf" / "ur5.urdf", "base_link", "tool0")
    arms = [
        ("ur5", ur5_h, ur5_p, ur5_r0, Robot.three_parallel_two_intersecting(ur5_h, ur5_p)),
        ("irb6640", IRB6640_H, IRB6640_P, IDENTITY, Robot.spherical_two_parallel(IRB6640_H, IRB6640_P)),
        ("kr6", KR6_H, KR6_P, IDENTITY, Robot.spherical_two_parallel(KR6_H, KR6_P)),
    ]
    rng = random.Random(SEED)
    rows = []
    for name, h, p, r0, robot in arms:
        for _ in range(POSES):
            q = [rng.uniform(-math.pi, math.pi) for _ in range(6)]
            r, t = fk(h, p, r0, q)
            # ik-geo's tip has the base's rotation at zero: ask for the rotation relative to it.
            # The binding reads the nested lists column by column (its own forward_kinematics
            # returns the transpose of R), so R goes in transposed.
            rel = matmul(r, transpose(r0))
            distinct = []
            for sol, least_squares in robot.get_ik(transpose(rel), t):
                if least_squares:
                    continue
                rs, ts = fk(h, p, r0, sol)
                err = max(max(abs(a - b) for a, b in zip(ts, t)),
                          max(abs(rs[i][j] - r[i][j]) for i in range(3) for j in range(3)))
                if err > 1e-8:
                    continue
                if any(all(abs(wrap(a - b)) < 1e-6 for a, b in zip(sol, d)) for d in distinct):
                    continue
                distinct.append(sol)
            found = any(all(abs(wrap(a - b)) < 1e-6 for a, b in zip(q, d)) for d in distinct)
            if not found:
                print(f"{name}: ik-geo misses the configuration {q}", file=sys.stderr)
            rows.append((name, q, t, quat(r), len(distinct)))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    with OUT.open("w") as f:
        f.write("arm,q1,q2,q3,q4,q5,q6,px,py,pz,qw,qx,qy,qz,count\n")
        for name, q, t, qu, n in rows:
            f.write(",".join([name] + [repr(v) for v in q + t + qu] + [str(n)]) + "\n")
    print(f"{len(rows)} rows to {OUT}")


if __name__ == "__main__":
    main()
