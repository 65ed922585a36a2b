#!/usr/bin/env python3
"""A folder of BVH clips edited in a process pool, one clip per task: the feet locked (and the
contacts put on a ground height), each clip written under its own name.

The work is one plain function of picklable arguments, edit_one(src, dst, ground), so the same
function farms a data set out across machines with a cluster scheduler: with Ray, for example,
``ray.get([ray.remote(edit_one).remote(s, d, g) for s, d, g in jobs])`` (Ray is not needed
here). Each process loads sinew once and each clip runs on one core.

    python convert_clips.py IN_FOLDER OUT_FOLDER [--ground H] [--workers N]
"""

import argparse
import concurrent.futures
import os
import pathlib

import sinew


def edit_one(src, dst, ground=None):
    """Edits one clip and writes it; returns (name, frames)."""
    clip = sinew.load_clip(src)
    edited = clip.edit(lock_feet=True, ground=ground)
    edited.save(dst, overwrite=True)
    return pathlib.Path(src).name, len(edited)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("--ground", type=float, default=None)
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    a = ap.parse_args()
    out = pathlib.Path(a.output)
    out.mkdir(exist_ok=True)
    jobs = [(str(p), str(out / p.name), a.ground) for p in sorted(pathlib.Path(a.input).glob("*.bvh"))]
    with concurrent.futures.ProcessPoolExecutor(max_workers=a.workers) as pool:
        futures = [pool.submit(edit_one, *j) for j in jobs]
        for f in concurrent.futures.as_completed(futures):
            name, frames = f.result()
            print(f"{name}: {frames} frames")


if __name__ == "__main__":
    main()
