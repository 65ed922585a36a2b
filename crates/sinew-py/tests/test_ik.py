"""ik on every built-in model, checked by forward kinematics of the returned configuration."""

import numpy as np
import pytest
import sinew
from conftest import rotation_angle

TOOLS = {"panda": "panda_hand_tcp", "ur5": "tool0", "iiwa": "lbr_iiwa_link_7"}


def test_builtins_are_listed():
    assert [n for n, _ in sinew.builtins()] == ["humanoid", "panda", "ur5", "iiwa", "g1"]


@pytest.mark.parametrize("robot", sorted(TOOLS))
@pytest.mark.parametrize("method", ["auto", "lm", "dls"])
def test_ik_pose_goals_on_each_builtin_robot(robot, method):
    model = sinew.load(robot)
    tool = TOOLS[robot]
    tol = 1e-4
    for seed in range(8):
        # A reachable target: the tool pose of a random configuration within the limits.
        goal = model.fk(model.random(100 + seed), tool)
        r = model.ik({tool: goal}, method=method, max_iters=500, tol=tol, time_budget=10.0)
        reached = model.fk(r.q, tool)
        if r.status == "converged":
            assert np.linalg.norm(reached[:3, 3] - goal[:3, 3]) <= tol
            assert rotation_angle(reached[:3, :3], goal[:3, :3]) <= 1e-4
        # Whatever the status, the reported error is the error of the returned pose.
        assert abs(np.linalg.norm(reached[:3, 3] - goal[:3, 3]) - r.position_error) < 1e-9
        assert model.within_limits(r.q, 1e-9)
        assert np.all(r.q >= model.lower - 1e-12) and np.all(r.q <= model.upper + 1e-12)
        # An arm the closed form recognises may be solved by its analytic seed: no iteration.
        assert 0 <= r.iterations <= 500 and r.time_us > 0
        if method != "auto":
            assert r.iterations >= 1
    # The robot-arm path (auto picks the arm solver for a pose goal) converges on every target
    # (its restarts given 10 s instead of 5 ms, so that a loaded machine cannot cut them short).
    if method == "auto":
        for seed in range(8):
            goal = model.fk(model.random(100 + seed), tool)
            r = model.ik({tool: goal}, time_budget=10.0)
            assert r.status == "converged", (robot, seed, r)
            assert r.method == "arm"


@pytest.mark.parametrize("robot", sorted(TOOLS))
def test_ik_position_goals_on_each_builtin_robot(robot):
    model = sinew.load(robot)
    tool = TOOLS[robot]
    for seed in range(5):
        p = model.fk(model.random(200 + seed), tool)[:3, 3]
        r = model.ik({tool: p}, q0=model.random(seed))
        assert r.status == "converged", r
        assert np.linalg.norm(model.fk(r.q, tool)[:3, 3] - p) <= 1e-4


def test_humanoid_games105_tasks():
    human = sinew.load("humanoid")
    rest = human.neutral()
    # Part 1: the left hand to a point, the root's position held (its rotation free).
    target = np.array([0.5, 0.75, 0.5])
    r = human.ik({"lWrist_end": target})
    assert r.status == "converged"
    assert np.linalg.norm(human.fk(r.q, "lWrist_end")[:3, 3] - target) <= 1e-4
    np.testing.assert_allclose(human.fk(r.q, "RootJoint")[:3, 3], human.fk(rest, "RootJoint")[:3, 3], atol=1e-12)
    # Part 2: the left toe planted, one hand and then both hands.
    toe = human.fk(rest, "lToeJoint_end")
    goals = {"lWrist_end": [0.5, 0.5, 0.5]}
    for extra in ({}, {"rWrist_end": [0.0, 0.5, 0.5]}):
        goals.update(extra)
        r = human.ik(goals, base="lToeJoint_end", method="lm")
        assert r.status == "converged", r
        for frame, p in goals.items():
            assert np.linalg.norm(human.fk(r.q, frame)[:3, 3] - p) <= 1e-4
        # The planted toe keeps its whole pose.
        np.testing.assert_allclose(human.fk(r.q, "lToeJoint_end"), toe, atol=1e-9)


def test_humanoid_several_goals_from_a_clip_pose():
    clip = sinew.load_clip("humanoid")
    human = clip.model
    frames = ["lWrist_end", "rWrist_end", "lToeJoint_end", "rToeJoint_end", "torso_head_end"]
    for f in (10, 90, 170):
        # The effectors of another frame of the walk: a pose the body can take.
        truth = clip.q[(f + 40) % len(clip)]
        goals = {n: human.fk(truth, n)[:3, 3] for n in frames}
        r = human.ik(goals, q0=clip.q[f], base="RootJoint", method="lm", max_iters=300)
        worst = max(np.linalg.norm(human.fk(r.q, n)[:3, 3] - p) for n, p in goals.items())
        assert abs(worst - r.position_error) < 1e-9
        if r.status == "converged":
            assert worst <= 1e-4


def test_pose_goal_on_the_humanoid_hand():
    human = sinew.load("humanoid")
    goal = human.fk(human.random(5), "lWrist")
    goal[:3, 3] = human.fk(human.neutral(), "lWrist")[:3, 3] + [0.05, -0.1, 0.1]
    r = human.ik({"lWrist": goal}, base="lShoulder", hold="pose", method="lm", max_iters=300)
    reached = human.fk(r.q, "lWrist")
    if r.status == "converged":
        assert np.linalg.norm(reached[:3, 3] - goal[:3, 3]) <= 1e-4
        assert rotation_angle(reached[:3, :3], goal[:3, :3]) <= 1e-4
    assert abs(rotation_angle(reached[:3, :3], goal[:3, :3]) - r.orientation_error) < 1e-7


def test_unreachable_is_a_status_with_the_closest_pose():
    panda = sinew.load("panda")
    r = panda.ik({"panda_hand_tcp": [5.0, 0.0, 0.5]})
    assert r.status == "unreachable"
    assert np.all(np.isfinite(r.q)) and panda.within_limits(r.q)


def test_posture_task_pulls_the_free_joints_toward_the_reference():
    human = sinew.load("humanoid")
    target = [0.3, 0.5, 0.35]
    ref = human.random(9)
    free = human.ik({"lWrist_end": target}, method="lm")
    pulled = human.ik({"lWrist_end": target}, method="lm", tasks=[sinew.Posture(ref, 1.0)], max_iters=300)
    for r in (free, pulled):
        assert np.linalg.norm(human.fk(r.q, "lWrist_end")[:3, 3] - target) <= 1e-4
    # The posture task acts in the goals' null space: the redundant joints of the chain turn
    # toward the reference, so the summed rotation angle to it shrinks.
    def distance(q):
        total = 0.0
        for j in human.joint_names:
            i = human.q_index(j) + (3 if j == "RootJoint" else 0)
            total += 2 * np.arccos(min(1.0, abs(float(np.dot(q[i : i + 4], ref[i : i + 4])))))
        return total

    assert distance(pulled.q) < distance(free.q)


def test_attach_holds_the_right_hand_on_the_bar():
    human = sinew.load("humanoid")
    target = [0.3, 0.5, 0.35]
    bar = np.array([-0.4, 0.0, 0.0])
    r = human.ik(
        {"lWrist_end": target},
        method="lm",
        tasks=[sinew.Attach("rWrist_end", "lWrist_end", bar), sinew.Posture(human.neutral(), 0.1)],
        limits=[sinew.VelocityLimit(20.0, 0.1)],
    )
    assert r.status == "converged", r
    left = human.fk(r.q, "lWrist_end")
    assert np.linalg.norm(left[:3, 3] - target) <= 1e-4
    on_bar = (left @ np.array([*bar, 1.0]))[:3]
    assert np.linalg.norm(human.fk(r.q, "rWrist_end")[:3, 3] - on_bar) <= 1e-4


def test_velocity_limit_bounds_each_step():
    panda = sinew.load("panda")
    q0 = (panda.lower + panda.upper) / 2
    v, dt = 0.5, 0.05
    for limit in (sinew.VelocityLimit(v, dt), sinew.VelocityLimit(np.full(panda.nv, v), dt)):
        r = panda.ik({"panda_hand_tcp": [0.4, 0.2, 0.5]}, q0=q0, method="lm", limits=[limit])
        assert np.all(np.abs(r.q - q0) <= v * dt + 1e-12)
    # The file's own joint speeds.
    r = panda.ik({"panda_hand_tcp": [0.4, 0.2, 0.5]}, q0=q0, method="lm", limits=[sinew.VelocityLimit("model", dt)])
    assert np.all(np.isfinite(r.q))


def test_prior_reconstruction_meets_the_goals():
    clip = sinew.load_clip("humanoid")
    human = clip.model
    prior = sinew.Prior.load("humanoid")
    truth = clip.q[60]
    effectors = ["lWrist_end", "rWrist_end", "lToeJoint_end", "rToeJoint_end", "torso_head_end"]
    goals = {n: human.fk(truth, n)[:3, 3] for n in effectors}
    r = human.ik(goals, base="RootJoint", q0=clip.q[59], prior=prior, max_iters=300)
    worst = max(np.linalg.norm(human.fk(r.q, n)[:3, 3] - p) for n, p in goals.items())
    assert abs(worst - r.position_error) < 1e-9
    assert r.status == "converged", r
    assert prior.nll(human, r.q) < prior.nll(human, human.random(1))
