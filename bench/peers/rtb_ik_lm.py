#!/usr/bin/env python3
"""Robotics Toolbox for Python, ``ETS.ik_LM``, on the pose-IK benchmark (bench/README.md).

``ik_LM`` is the toolbox's C++ Levenberg-Marquardt solver (Chan damping by default). It starts from
``q0``; when a search of ``ilimit`` iterations fails to converge, or converges to a configuration that
violates a joint limit, it restarts from a uniformly random configuration inside the limits, up to
``slimit`` searches. It has no time limit of its own.

Tested with (Python 3.11, x86_64 Linux):

    pip install roboticstoolbox-python==1.5.0 numpy==2.4.6
    (pulls spatialmath-python==1.1.19, scipy, matplotlib, ...)

Usage (run on one core):

    taskset -c 0 python rtb_ik_lm.py --urdf data/urdf/franka_panda.urdf \
        --base panda_link0 --tip panda_link8 --targets bench/panda.csv [--start mid|random] [--json]

What is measured, following the protocol:

* one ``ik_LM`` call per target, wall time by ``time.perf_counter_ns`` around that call only (this
  includes the toolbox's thin Python wrapper; a call seeded at the answer, i.e. one FK and no
  iteration, takes about 5 us); model loading, target parsing and
  checking are outside the timed region; the thread CPU time of each call is printed too, as a
  diagnostic only (on a loaded machine wall time also counts time spent waiting for the core);
* start: ``mid`` = mid-point of the URDF limits (main table), ``random`` = the CSV's ``qstart`` columns;
* success is decided here, not by the solver's flag: the returned configuration is run through this
  script's own forward kinematics (numpy, straight from the URDF) and must give a position error
  < 1e-5 m and an orientation error (angle of R_target^T R_reached) < 1e-4 rad, with every joint within
  its URDF limits, and the call must have taken at most 5 ms;
* the solver's tolerance is ``tol`` on E = 0.5 * |e|^2, e = (position error, angle-axis error).
  ``tol = 5e-11`` makes E < tol imply |position error| < 1e-5 m and |angle| < 1e-5 rad, so a converged
  search always passes the protocol check;
* the solver has no time budget, so ``slimit`` is capped (default 45 searches of 30 iterations,
  ~1350 iterations, about 4-5 ms on an unloaded core at ~3-3.5 us per iteration); calls that still
  take longer than 5 ms are failures and are reported as ``over_budget``.

Restart configurations come from the C++ library's ``rand()``, which nobody seeds, so a run is
repeatable from one process to the next (same targets in the same order give the same restarts).

Chain mapping: ``robot.ets(start=BASE, end=TIP)`` begins at the *parent* frame of BASE (it includes
BASE's own incoming joint transform) and keeps the whole robot's joint indices. The script therefore
drops BASE's own transform when BASE is not the URDF root (refusing if that transform is a joint) and
renumbers the joints 0..n-1, which the C++ solver needs. It then checks, before timing anything, that
the toolbox's FK, this script's FK and the CSV's poses agree at the CSV's ``q`` to 1e-9.
"""

import argparse
import copy
import csv
import gc
import json
import math
import os
import re
import sys
import time
import xml.etree.ElementTree as ET

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np  # noqa: E402

POS_TOL = 1e-5  # m
ANG_TOL = 1e-4  # rad
FK_AGREE = 1e-9


# ----------------------------------------------------------------------------------------------
# Independent kinematics, read straight from the URDF
# ----------------------------------------------------------------------------------------------


def _floats(text, default):
    if text is None:
        return np.array(default, dtype=float)
    return np.array([float(v) for v in text.split()], dtype=float)


def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _axis_angle(axis, angle):
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


class UrdfChain:
    """Serial chain base -> tip of a URDF: fixed origins, joint axes and limits, numpy FK."""

    def __init__(self, urdf_text, base, tip):
        root = ET.fromstring(urdf_text)
        by_child = {}
        for j in root.findall("joint"):
            by_child[j.find("child").get("link")] = j
        links = {ln.get("name") for ln in root.findall("link")}
        for name in (base, tip):
            if name not in links:
                raise SystemExit(f"link {name!r} not in the URDF")
        path = []
        link = tip
        while link != base:
            j = by_child.get(link)
            if j is None:
                raise SystemExit(f"{base!r} is not an ancestor of {tip!r}")
            path.append(j)
            link = j.find("parent").get("link")
        path.reverse()

        self.steps = []  # (origin 4x4, kind, axis, joint index or -1)
        self.names, lower, upper = [], [], []
        for j in path:
            o = j.find("origin")
            T = np.eye(4)
            if o is not None:
                T[:3, :3] = _rpy(*_floats(o.get("rpy"), [0, 0, 0]))
                T[:3, 3] = _floats(o.get("xyz"), [0, 0, 0])
            kind = j.get("type")
            if kind == "fixed":
                self.steps.append((T, kind, None, -1))
                continue
            if kind not in ("revolute", "continuous", "prismatic"):
                raise SystemExit(f"joint type {kind!r} not supported")
            a = j.find("axis")
            axis = _floats(a.get("xyz") if a is not None else None, [1, 0, 0])
            axis = axis / np.linalg.norm(axis)
            lim = j.find("limit")
            if kind == "continuous" or lim is None:
                lo, hi = -math.inf, math.inf
            else:
                lo, hi = float(lim.get("lower", 0)), float(lim.get("upper", 0))
            self.steps.append((T, kind, axis, len(self.names)))
            self.names.append(j.get("name"))
            lower.append(lo)
            upper.append(hi)
        self.n = len(self.names)
        self.lower = np.array(lower)
        self.upper = np.array(upper)

    def fk(self, q):
        T = np.eye(4)
        for origin, kind, axis, i in self.steps:
            T = T @ origin
            if kind in ("revolute", "continuous"):
                M = np.eye(4)
                M[:3, :3] = _axis_angle(axis, q[i])
                T = T @ M
            elif kind == "prismatic":
                M = np.eye(4)
                M[:3, 3] = axis * q[i]
                T = T @ M
        return T


def quat_to_R(qx, qy, qz, qw):
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    x, y, z, w = qx / n, qy / n, qz / n, qw / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rot_angle(Ra, Rb):
    """Angle of Ra^T Rb, accurate for small angles."""
    E = Ra.T @ Rb
    v = np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    return math.atan2(0.5 * np.linalg.norm(v), 0.5 * (np.trace(E) - 1.0))


def pose_errors(T_target, T_reached):
    return (
        float(np.linalg.norm(T_reached[:3, 3] - T_target[:3, 3])),
        rot_angle(T_target[:3, :3], T_reached[:3, :3]),
    )


# ----------------------------------------------------------------------------------------------
# Targets
# ----------------------------------------------------------------------------------------------


def read_targets(path, n):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    q = np.array([[float(r[f"q{i}"]) for i in range(n)] for r in rows])
    qstart = np.array([[float(r[f"qstart{i}"]) for i in range(n)] for r in rows])
    T = np.empty((len(rows), 4, 4))
    for k, r in enumerate(rows):
        T[k] = np.eye(4)
        T[k, :3, :3] = quat_to_R(float(r["qx"]), float(r["qy"]), float(r["qz"]), float(r["qw"]))
        T[k, :3, 3] = [float(r["px"]), float(r["py"]), float(r["pz"])]
    return q, qstart, T


# ----------------------------------------------------------------------------------------------
# Robotics Toolbox model
# ----------------------------------------------------------------------------------------------


def _kinematics_only(text):
    # Meshes are not needed for kinematics, and their package:// URIs would have to be resolvable.
    return re.sub(r"<(visual|collision)\b.*?</\1>", "", text, flags=re.S)


def load_rtb_ets(urdf_path, base, tip):
    import roboticstoolbox as rtb
    from roboticstoolbox.models.URDF.URDFRobot import URDF_file

    elinks, name, _ = URDF_file(os.path.abspath(urdf_path), patch=_kinematics_only)
    robot = rtb.Robot(elinks, name=name)
    ets = robot.ets(start=base, end=tip)
    items = [copy.deepcopy(et) for et in ets]

    base_link = robot[base]
    if base_link.parent is not None and len(base_link.ets) > 0:
        # ets(start=base) includes base's own incoming transform: drop it (it must not be a joint).
        own = len(base_link.ets)
        if any(et.isjoint for et in items[:own]):
            raise SystemExit(f"{base!r} is moved by a joint; the chain cannot start there")
        items = items[own:]

    j = 0
    for et in items:
        if et.isjoint:
            et.jindex = j
            j += 1
    return rtb.__version__, rtb.ETS(items)


# ----------------------------------------------------------------------------------------------


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--base", required=True, help="chain base link (the targets' frame)")
    ap.add_argument("--tip", required=True, help="chain tip link")
    ap.add_argument("--targets", required=True, help="benchmark CSV (q*, px..qw, qstart*)")
    ap.add_argument("--start", choices=("mid", "random"), default="mid")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--ilimit", type=int, default=30, help="iterations per search")
    ap.add_argument("--slimit", type=int, default=45, help="searches (first from the seed, then random)")
    ap.add_argument("--tol", type=float, default=5e-11, help="solver tolerance on E = 0.5 |e|^2")
    ap.add_argument("--method", default="chan", choices=("chan", "wampler", "sugihara"))
    ap.add_argument("--k", type=float, default=1.0, help="damping gain")
    ap.add_argument("--budget-ms", type=float, default=5.0)
    ap.add_argument("--fk-check-rows", type=int, default=10,
                    help="rows on which FK of the CSV's q must reproduce its pose (0 = all)")
    ap.add_argument("--limit", type=int, default=0, help="use only the first N targets (0 = all)")
    a = ap.parse_args()

    log = sys.stderr if a.json else sys.stdout
    robot_name = os.path.splitext(os.path.basename(a.targets))[0]

    with open(a.urdf) as f:
        chain = UrdfChain(f.read(), a.base, a.tip)
    n = chain.n
    rtb_version, ets = load_rtb_ets(a.urdf, a.base, a.tip)
    if ets.n != n:
        raise SystemExit(f"toolbox chain has {ets.n} joints, URDF chain {n}")
    qlim = np.asarray(ets.qlim)
    if not (np.allclose(qlim[0], chain.lower, rtol=0, atol=1e-12)
            and np.allclose(qlim[1], chain.upper, rtol=0, atol=1e-12)):
        raise SystemExit(f"toolbox joint limits {qlim} differ from the URDF's")

    q_csv, qstart, T_targets = read_targets(a.targets, n)
    if a.limit:
        q_csv, qstart, T_targets = q_csv[: a.limit], qstart[: a.limit], T_targets[: a.limit]
    m = len(T_targets)

    # FK agreement: toolbox FK, this script's FK, CSV pose, at the CSV's q.
    rows = m if a.fk_check_rows <= 0 else min(a.fk_check_rows, m)
    worst = {"rtb_vs_csv": 0.0, "numpy_vs_csv": 0.0, "rtb_vs_numpy": 0.0}
    for k in range(rows):
        T_rtb = np.asarray(ets.fkine(q_csv[k]).A)
        T_np = chain.fk(q_csv[k])
        for key, (A, B) in (("rtb_vs_csv", (T_targets[k], T_rtb)), ("numpy_vs_csv", (T_targets[k], T_np)),
                            ("rtb_vs_numpy", (T_np, T_rtb))):
            worst[key] = max(worst[key], *pose_errors(A, B))
    print(f"FK check on {rows} rows (max of position m / angle rad): "
          + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()), file=log)
    if max(worst.values()) > FK_AGREE:
        raise SystemExit(f"FK disagreement above {FK_AGREE:g}: {worst}")
    inside = np.all((q_csv >= chain.lower) & (q_csv <= chain.upper), axis=1)
    if not inside.all():
        print(f"warning: {int((~inside).sum())} CSV rows have q outside the limits", file=log)

    if a.start == "mid":
        if not np.all(np.isfinite(chain.lower) & np.isfinite(chain.upper)):
            raise SystemExit("mid start needs finite limits on every joint")
        seeds = np.tile(0.5 * (chain.lower + chain.upper), (m, 1))
    else:
        seeds = qstart.copy()
    seeds = np.ascontiguousarray(seeds)
    targets = [np.ascontiguousarray(T) for T in T_targets]

    ik = ets.ik_LM
    kw = dict(ilimit=a.ilimit, slimit=a.slimit, tol=a.tol, joint_limits=True, k=a.k, method=a.method)

    # Warm-up, untimed: seeded at the exact answer, so no search (and no random restart) is used.
    for k in range(min(20, m)):
        ik(targets[k], q0=q_csv[k].copy(), **kw)

    times = np.empty(m, dtype=np.int64)
    cpu = np.empty(m, dtype=np.int64)
    q_out = np.empty((m, n))
    flag = np.empty(m, dtype=bool)
    searches = np.empty(m, dtype=np.int64)
    perf = time.perf_counter_ns
    cpu_clock = time.thread_time_ns
    gc.collect()
    gc.disable()
    try:
        for k in range(m):
            T, q0 = targets[k], seeds[k]
            c0 = cpu_clock()
            t0 = perf()
            sol = ik(T, q0=q0, **kw)
            t1 = perf()
            c1 = cpu_clock()
            times[k] = t1 - t0
            cpu[k] = c1 - c0
            q_out[k] = sol.q
            flag[k] = sol.success
            searches[k] = sol.searches
    finally:
        gc.enable()

    # Protocol check, independent of the solver's flag.
    budget_ns = a.budget_ms * 1e6
    pos_err = np.empty(m)
    ang_err = np.empty(m)
    for k in range(m):
        pos_err[k], ang_err[k] = pose_errors(targets[k], chain.fk(q_out[k]))
    within = np.all((q_out >= chain.lower) & (q_out <= chain.upper), axis=1)
    accurate = (pos_err < POS_TOL) & (ang_err < ANG_TOL)
    on_time = times <= budget_ns
    ok = accurate & within & on_time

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

    print(f"roboticstoolbox-python {rtb_version}, numpy {np.__version__}; ik_LM {a.method} k={a.k} "
          f"ilimit={a.ilimit} slimit={a.slimit} tol={a.tol:g}; budget {a.budget_ms:g} ms", file=log)
    print(f"solver flag success {int(flag.sum())}/{m}; pose ok {int(accurate.sum())}, limits ok "
          f"{int(within.sum())}, on time {int(on_time.sum())}; flag=True but protocol fail "
          f"{int((flag & ~(accurate & within)).sum())}, flag=False but pose+limits ok "
          f"{int((~flag & accurate & within).sum())}; over budget but otherwise ok "
          f"{int((~on_time & accurate & within).sum())}", file=log)
    print(f"searches per call: median {np.median(searches):.0f}, p99 {np.percentile(searches, 99):.0f}, "
          f"max {searches.max()}; time p99 {np.percentile(us, 99):.0f} us, max {us.max():.0f} us", file=log)
    # Thread CPU time of the same calls (not the protocol's measure): shows how much of the wall
    # time went to other processes when the machine is loaded.
    cpu_us = cpu / 1e3
    print(f"thread CPU time per call: median {np.median(cpu_us):.1f} us, mean {np.mean(cpu_us):.1f} us, "
          f"max {cpu_us.max():.0f} us; calls over budget by CPU time {int((cpu > budget_ns).sum())}", file=log)
    if a.json:
        print(json.dumps(result))
    else:
        print(f"{robot_name} start={a.start} n={m}: success {result['success_pct']:.1f} %, "
              f"median {result['median_us']:.1f} us, mean {result['mean_us']:.1f} us, "
              f"over budget {result['over_budget']}")


if __name__ == "__main__":
    main()
