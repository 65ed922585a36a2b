#!/usr/bin/env python3
"""TRAC-IK (through the ``pytracik`` bindings) on the pose-IK benchmark (bench/README.md).

Tested with (Python 3.11, x86_64 Linux): ``pip install pytracik==0.0.3`` (binary wheel, bundles
orocos-kdl 1.5.1, nlopt and boost), numpy 2.4.6.

Usage (run on one core; TRAC-IK runs its KDL and SQP solvers in two threads, both then share it):

    taskset -c 0 python tracik.py --urdf data/urdf/franka_panda.urdf --base panda_link0 \
        --tip panda_link8 --targets bench/panda.csv [--start mid|random] [--eps 1e-5] [--json]

TRAC-IK has its own time limit (``--timeout-ms``, 5 ms as in the protocol) and tolerance ``eps``,
applied to each component of the twist between reached and target pose (so a per-component 1e-5
still lets the position error's norm reach 1.7e-5 m). Success is decided here, as in rtb_ik_lm.py:
this script's own numpy FK of the returned configuration must be within 1e-5 m and 1e-4 rad of the
target (angle of R_target^T R_reached), every joint within its URDF limits, in at most 5 ms of wall
time, measured with ``time.perf_counter_ns`` around the ``pytracik.ik`` call only. The target is
passed as the CSV's position and normalised quaternion.

The URDF is adjusted for pytracik's parser before it is handed over (see ``tracik_urdf``): the
``<safety_controller>`` tags are dropped and the limits are rounded inwards to float32.
"""

import argparse
import csv
import gc
import json
import os
import re
import sys
import time

import numpy as np

from rtb_ik_lm import ANG_TOL, FK_AGREE, POS_TOL, UrdfChain, pose_errors, read_targets


def _inward_float32(x, upper):
    f = np.float32(x)
    if upper and float(f) > x:
        f = np.nextafter(f, np.float32(-np.inf))
    elif not upper and float(f) < x:
        f = np.nextafter(f, np.float32(np.inf))
    return repr(float(f))


def tracik_urdf(text):
    """The URDF as handed to pytracik 0.0.3, whose parser needs two adjustments.

    * It takes <safety_controller> soft limits as 0 and intersects them with the <limit> range, which
      collapses e.g. the panda's ranges to [0, 0]; the protocol uses <limit>, so the tag is removed.
    * It stores limits as float32 (2.8973 becomes 2.8973000050), so solutions clamped to a bound can
      lie a few 1e-9 rad outside the URDF range; each bound is replaced by the nearest float32 inside
      the range (at most ~2.4e-7 rad narrower).
    """
    text = re.sub(r"<safety_controller\b[^>]*/>", "", text)

    def fix(m):
        tag = m.group(0)
        for attr, upper in (("lower", False), ("upper", True)):
            tag = re.sub(rf'\b{attr}="([^"]*)"',
                         lambda v: f'{attr}="{_inward_float32(float(v.group(1)), upper)}"', tag)
        return tag

    return re.sub(r"<limit\b[^>]*>", fix, text)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--base", required=True)
    ap.add_argument("--tip", required=True)
    ap.add_argument("--targets", required=True)
    ap.add_argument("--start", choices=("mid", "random"), default="mid")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--eps", type=float, default=1e-5, help="TRAC-IK tolerance per twist component")
    ap.add_argument("--timeout-ms", type=float, default=5.0, help="TRAC-IK's own time limit")
    ap.add_argument("--solve-type", default="Speed", choices=("Speed", "Distance", "Manip1", "Manip2"))
    ap.add_argument("--budget-ms", type=float, default=5.0)
    ap.add_argument("--fk-check-rows", type=int, default=10)
    ap.add_argument("--limit", type=int, default=0)
    a = ap.parse_args()

    import pytracik
    from importlib.metadata import version

    log = sys.stderr if a.json else sys.stdout
    robot_name = os.path.splitext(os.path.basename(a.targets))[0]
    with open(a.urdf) as f:
        urdf_text = f.read()
    chain = UrdfChain(urdf_text, a.base, a.tip)
    n = chain.n
    # The URDF/KDL parsers print warnings on the C stdout; keep stdout for the result.
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        solver = pytracik.TRAC_IK(a.base, a.tip, tracik_urdf(urdf_text), a.timeout_ms / 1e3, a.eps,
                                  getattr(pytracik.SolveType, a.solve_type))
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    if pytracik.get_num_joints(solver) != n:
        raise SystemExit("TRAC-IK chain length differs from the URDF chain")
    lo = np.array(pytracik.get_joint_lower_bounds(solver))
    hi = np.array(pytracik.get_joint_upper_bounds(solver))
    if not (np.all(lo >= chain.lower) and np.all(hi <= chain.upper)
            and np.allclose(lo, chain.lower, rtol=0, atol=1e-6) and np.allclose(hi, chain.upper, rtol=0, atol=1e-6)):
        raise SystemExit(f"TRAC-IK limits {lo} {hi} differ from the URDF's")

    q_csv, qstart, T_targets = read_targets(a.targets, n)
    if a.limit:
        q_csv, qstart, T_targets = q_csv[: a.limit], qstart[: a.limit], T_targets[: a.limit]
    m = len(T_targets)

    rows = m if a.fk_check_rows <= 0 else min(a.fk_check_rows, m)
    worst = {"kdl_vs_csv": 0.0, "numpy_vs_csv": 0.0}
    for k in range(rows):
        T_kdl = np.asarray(pytracik.fk(solver, q_csv[k]))
        worst["kdl_vs_csv"] = max(worst["kdl_vs_csv"], *pose_errors(T_targets[k], T_kdl))
        worst["numpy_vs_csv"] = max(worst["numpy_vs_csv"], *pose_errors(T_targets[k], chain.fk(q_csv[k])))
    print(f"FK check on {rows} rows (max of position m / angle rad): "
          + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()), file=log)
    if max(worst.values()) > FK_AGREE:
        raise SystemExit(f"FK disagreement above {FK_AGREE:g}: {worst}")

    if a.start == "mid":
        seeds = np.tile(0.5 * (chain.lower + chain.upper), (m, 1))
    else:
        seeds = qstart.copy()
    # The CSV's quaternions, as (x, y, z, w), normalised; positions.
    with open(a.targets, newline="") as f:
        recs = list(csv.DictReader(f))[:m]
    args = []
    for r in recs:
        qv = np.array([float(r["qx"]), float(r["qy"]), float(r["qz"]), float(r["qw"])])
        qv /= np.linalg.norm(qv)
        args.append((float(r["px"]), float(r["py"]), float(r["pz"]), *map(float, qv)))

    ik = pytracik.ik
    for k in range(min(20, m)):  # warm-up, untimed
        ik(solver, q_csv[k].copy(), *args[k])

    times = np.empty(m, dtype=np.int64)
    cpu = np.empty(m, dtype=np.int64)
    ret = np.empty(m, dtype=np.int64)
    q_out = np.empty((m, n))
    perf, cpu_clock = time.perf_counter_ns, time.process_time_ns
    gc.collect()
    gc.disable()
    try:
        for k in range(m):
            seed, tgt = seeds[k], args[k]
            c0 = cpu_clock()
            t0 = perf()
            r = ik(solver, seed, *tgt)
            t1 = perf()
            c1 = cpu_clock()
            times[k] = t1 - t0
            cpu[k] = c1 - c0
            ret[k] = int(r[0])
            q_out[k] = r[1:]
    finally:
        gc.enable()

    budget_ns = a.budget_ms * 1e6
    flag = ret >= 0
    pos_err = np.empty(m)
    ang_err = np.empty(m)
    for k in range(m):
        pos_err[k], ang_err[k] = pose_errors(T_targets[k], chain.fk(q_out[k]))
    within = np.all((q_out >= chain.lower) & (q_out <= chain.upper), axis=1)
    accurate = (pos_err < POS_TOL) & (ang_err < ANG_TOL)
    on_time = times <= budget_ns
    ok = flag & accurate & within & on_time

    us = times / 1e3
    result = {
        "robot": robot_name,
        "start": a.start,
        "n": int(m),
        "success_pct": round(100.0 * ok.mean(), 2),
        "median_us": round(float(np.median(us)), 1),
        "mean_us": round(float(np.mean(us)), 1),
        "over_budget": int((~on_time).sum()),
    }
    print(f"pytracik {version('pytracik')}, numpy {np.__version__}; {a.solve_type}, eps {a.eps:g}, "
          f"timeout {a.timeout_ms:g} ms; budget {a.budget_ms:g} ms", file=log)
    print(f"solver success {int(flag.sum())}/{m}; of those: pose ok {int((flag & accurate).sum())}, "
          f"limits ok {int((flag & within).sum())}, on time {int((flag & on_time).sum())}; "
          f"time p99 {np.percentile(us, 99):.0f} us, max {us.max():.0f} us", file=log)
    viol = np.maximum(chain.lower - q_out, q_out - chain.upper).max(axis=1)
    bad = flag & (viol > 0)
    if bad.any():
        j = np.argmax(np.maximum(chain.lower - q_out[bad], q_out[bad] - chain.upper), axis=1)
        print(f"solver successes outside the limits: {int(bad.sum())}, by up to {viol[bad].max():.3g} rad "
              f"(joints {sorted(set((j + 1).tolist()))}, 1-based)", file=log)
    cpu_us = cpu / 1e3
    print(f"process CPU time per call (both solver threads): median {np.median(cpu_us):.1f} us, "
          f"mean {np.mean(cpu_us):.1f} us", file=log)
    if a.json:
        print(json.dumps(result))
    else:
        print(f"{robot_name} start={a.start} n={m}: success {result['success_pct']:.1f} %, "
              f"median {result['median_us']:.1f} us, mean {result['mean_us']:.1f} us, "
              f"over budget {result['over_budget']}")


if __name__ == "__main__":
    main()
