#!/usr/bin/env python3
"""sinew from Python on the robot-arm pose-IK benchmark (bench/README.md, the Panda set).

In one run, on the same 1000 targets of data/bench/panda.csv (the ../shared/bench protocol):

* sinew ``Model.ik`` called in a Python loop, one target at a time;
* sinew ``Model.ik_batch`` on 1 thread and on 2 threads (the GIL released);
* the Robotics Toolbox's ``ETS.ik_LM`` (``pip install roboticstoolbox-python``), called from
  Python, as bench/peers/rtb_ik_lm.py runs it (its chain set-up and options are reused).

Every solve starts at the mid-point of the limits. Success is decided here, not by the solvers'
flags: forward kinematics of the returned configuration by bench/peers/rtb_ik_lm.py's NumPy
chain (read straight from the URDF; with ``pin`` installed, Pinocchio's FK as well) must put the
tip within 1e-5 m and 1e-4 rad of the target with every joint within its limits, in at most
5 ms. Times: microseconds per target, the loop's median and mean of per-call wall times
(perf_counter_ns around each call, Python overhead included), the batch's total wall time over
the number of targets.

    python bench/python_ik.py [--targets data/bench/panda.csv] [--limit N] [--json]

Needs the sinew package (``pip install crates/sinew-py``); the toolbox and pin rows are left
out, with a note, when those packages are not installed.
"""

import argparse
import json
import os
import pathlib
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import sinew  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE / "peers"))
import rtb_ik_lm as peer  # noqa: E402  (its NumPy FK, target reader and toolbox set-up)

BASE, TIP = "panda_link0", "panda_link8"
BUDGET_S = 5e-3


def check(chain, pin_fk, T_targets, Q, times_s):
    """Success per row: FK of Q by the independent chains, limits, budget."""
    ok = np.empty(len(Q), dtype=bool)
    for k, q in enumerate(Q):
        good = bool(np.all(q >= chain.lower) and np.all(q <= chain.upper)) and times_s[k] <= BUDGET_S
        for fk in [chain.fk] + ([pin_fk] if pin_fk else []):
            pe, ae = peer.pose_errors(T_targets[k], fk(q))
            good = good and pe < peer.POS_TOL and ae < peer.ANG_TOL
        ok[k] = good
    return ok


def row(name, ok, per_target_us, median_us=None):
    return {
        "solver": name,
        "success_pct": round(100.0 * ok.mean(), 2),
        "median_us": None if median_us is None else round(float(median_us), 1),
        "mean_us": round(float(per_target_us), 1),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--targets", default=str(ROOT / "data" / "bench" / "panda.csv"))
    ap.add_argument("--urdf", default=str(ROOT / "data" / "urdf" / "franka_panda.urdf"))
    ap.add_argument("--limit", type=int, default=0, help="use only the first N targets")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()

    chain = peer.UrdfChain(pathlib.Path(a.urdf).read_text(), BASE, TIP)
    _, _, T = peer.read_targets(a.targets, chain.n)
    if a.limit:
        T = T[: a.limit]
    m = len(T)
    mid = 0.5 * (chain.lower + chain.upper)

    pin_fk = None
    notes = []
    try:
        import pinocchio as pin

        pmodel = pin.buildModelFromUrdf(a.urdf)
        pdata = pmodel.createData()
        tip_id = pmodel.getFrameId(TIP)
        base_id = pmodel.getFrameId(BASE)
        arm_idx = [pmodel.idx_qs[pmodel.getJointId(n)] for n in chain.names]

        def pin_fk(q):
            full = pin.neutral(pmodel)
            full[arm_idx] = q
            pin.framesForwardKinematics(pmodel, pdata, full)
            return (pdata.oMf[base_id].inverse() * pdata.oMf[tip_id]).homogeneous

    except ImportError:
        notes.append("pin is not installed: success checked by the NumPy FK only")

    # sinew: the Panda with its gripper; the arm joints are set by name, the finger at mid-range.
    model = sinew.load(a.urdf)
    idx = [model.q_index(n) for n in chain.names]
    q0 = (np.clip(model.lower, -1e9, 1e9) + np.clip(model.upper, -1e9, 1e9)) / 2
    q0[idx] = mid
    opts = dict(base=BASE, tol=5e-6, rot_tol=5e-5, time_budget=BUDGET_S)
    rows = []

    for k in range(min(20, m)):  # warm-up, untimed
        model.ik({TIP: T[k]}, q0=q0, **opts)
    times = np.empty(m)
    Q = np.empty((m, chain.n))
    for k in range(m):
        t0 = time.perf_counter_ns()
        r = model.ik({TIP: T[k]}, q0=q0, **opts)
        times[k] = (time.perf_counter_ns() - t0) * 1e-9
        Q[k] = r.q[idx]
    ok = check(chain, pin_fk, T, Q, times)
    rows.append(row("sinew ik, Python loop", ok, times.mean() * 1e6, np.median(times) * 1e6))

    for threads in (1, 2):
        t0 = time.perf_counter_ns()
        b = model.ik_batch(TIP, T, q0=q0, threads=threads, **opts)
        wall = (time.perf_counter_ns() - t0) * 1e-9
        ok = check(chain, pin_fk, T, b.q[:, idx], b.time_us * 1e-6)
        rows.append(
            row(f"sinew ik_batch, {threads} thread{'s' if threads > 1 else ''}", ok, wall / m * 1e6)
        )

    try:
        _, ets = peer.load_rtb_ets(a.urdf, BASE, TIP)
        kw = dict(ilimit=30, slimit=45, tol=5e-11, joint_limits=True, k=1.0, method="chan")
        for k in range(min(20, m)):
            ets.ik_LM(T[k], q0=mid.copy(), **kw)
        for k in range(m):
            t0 = time.perf_counter_ns()
            sol = ets.ik_LM(T[k], q0=mid.copy(), **kw)
            times[k] = (time.perf_counter_ns() - t0) * 1e-9
            Q[k] = sol[0]
        ok = check(chain, pin_fk, T, Q, times)
        rows.append(row("Robotics Toolbox ik_LM, Python loop", ok, times.mean() * 1e6, np.median(times) * 1e6))
    except ImportError:
        notes.append("roboticstoolbox-python is not installed: no ik_LM row")

    rtb = next((r for r in rows if r["solver"].startswith("Robotics")), None)
    if rtb:
        for r in rows:
            r["speedup_vs_ik_LM"] = round(rtb["mean_us"] / r["mean_us"], 2)
    if a.json:
        print(json.dumps({"targets": m, "rows": rows, "notes": notes}, indent=1))
        return
    print(f"Panda pose IK from Python, {m} targets, start at mid-limits, success by independent FK")
    print(f"{'solver':40} {'success %':>10} {'median µs':>10} {'µs/target':>10} {'vs ik_LM':>9}")
    for r in rows:
        med = "" if r["median_us"] is None else f"{r['median_us']:.1f}"
        sp = f"{r['speedup_vs_ik_LM']:.1f}x" if "speedup_vs_ik_LM" in r else ""
        print(f"{r['solver']:40} {r['success_pct']:>10.1f} {med:>10} {r['mean_us']:>10.1f} {sp:>9}")
    for n in notes:
        print("note:", n)


if __name__ == "__main__":
    main()
