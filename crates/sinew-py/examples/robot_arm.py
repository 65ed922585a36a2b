#!/usr/bin/env python3
"""A robot arm from its URDF: one pose goal, then a circle swept by the tool at the arm's own
joint speeds (velocity limits from the file, one step per 10 ms, damped toward the last pose).

    python robot_arm.py [URDF] [--tool FRAME] [--out q.npy]
"""

import argparse
import pathlib

import numpy as np
import sinew

REPO = pathlib.Path(__file__).resolve().parents[3]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("urdf", nargs="?", default=str(REPO / "data" / "urdf" / "franka_panda.urdf"))
    ap.add_argument("--tool", default="panda_hand_tcp")
    ap.add_argument("--out", help="write the swept configurations (steps x nq) as .npy")
    a = ap.parse_args()
    arm = sinew.load(a.urdf)

    # One pose: the tool 0.5 m up, pointing down.
    goal = np.eye(4)
    goal[:3, :3] = np.diag([1.0, -1.0, -1.0])
    goal[:3, 3] = [0.45, 0.0, 0.5]
    r = arm.ik({a.tool: goal})
    print(f"pose goal: {r.status} by {r.method} in {r.time_us:.0f} µs")

    # A circle of radius 0.1 m in 2 s, tracked at 100 Hz within the joint speeds of the URDF.
    dt, steps = 0.01, 200
    q = r.q
    path, errors = [], []
    for k in range(steps):
        t = 2 * np.pi * (k + 1) / steps
        target = goal.copy()
        target[:3, 3] += [0.1 * (np.cos(t) - 1), 0.1 * np.sin(t), 0.0]
        step = arm.ik(
            {a.tool: target},
            q0=q,
            method="lm",
            tasks=[sinew.Damping(q, 1e-3)],
            limits=[sinew.VelocityLimit("model", dt)],
        )
        q = step.q
        path.append(q)
        errors.append(np.linalg.norm(arm.fk(q, a.tool)[:3, 3] - target[:3, 3]))
    path = np.array(path)
    print(f"circle: {steps} steps of {dt * 1e3:.0f} ms, largest tool error {max(errors):.1e} m, "
          f"largest joint step {np.abs(np.diff(path, axis=0)).max():.4f} rad")
    if a.out:
        np.save(a.out, path)


if __name__ == "__main__":
    main()
