#!/usr/bin/env python3
"""The GAMES-105 IK lab in Python: the course's character (data/bvh/games105_walk60.bvh).

Part 1: the left hand to a point with the root held (its position; its rotation free, as in
the course's path from the root to the hand). Part 2: the left toe planted, the left hand to a
point, then both hands. Each pose is written as a one-frame BVH file.

    python games105_lab.py [BVH] --out FOLDER
"""

import argparse
import pathlib

import numpy as np
import sinew

REPO = pathlib.Path(__file__).resolve().parents[3]


def solve(model, goals, base):
    r = model.ik(goals, base=base, method="lm", max_iters=200)
    errors = {f: float(np.linalg.norm(model.fk(r.q, f)[:3, 3] - np.asarray(p))) for f, p in goals.items()}
    return r, errors


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bvh", nargs="?", default=str(REPO / "data" / "bvh" / "games105_walk60.bvh"))
    ap.add_argument("--out", required=True, help="folder for the BVH files (must exist)")
    a = ap.parse_args()
    clip = sinew.load_clip(a.bvh)
    model = clip.model
    rest = clip.with_q([model.neutral()])  # the rest pose, root at the origin
    out = pathlib.Path(a.out)
    parts = [
        ("part1_hand", "RootJoint", {"lWrist_end": [0.5, 0.75, 0.5]}),
        ("part2_one_hand", "lToeJoint_end", {"lWrist_end": [0.5, 0.5, 0.5]}),
        ("part2_two_hands", "lToeJoint_end", {"lWrist_end": [0.5, 0.5, 0.5], "rWrist_end": [0.0, 0.5, 0.5]}),
    ]
    for name, base, goals in parts:
        r, errors = solve(model, goals, base)
        path = out / f"{name}.bvh"
        rest.with_q([r.q]).save(path, overwrite=True)
        worst = max(errors.values())
        print(f"{name}: base {base}, {r.status} ({r.method}, {r.iterations} iterations, {r.time_us:.0f} µs), "
              f"largest goal error {worst:.1e} m -> {path}")


if __name__ == "__main__":
    main()
